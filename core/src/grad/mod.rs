//! Exact gradients of `L = Σ_k w_k ⟨O_k⟩` with respect to every circuit parameter: reverse-mode tapes on
//! density matrices and statevectors, parameter shift, and the trajectory tape.
//!
//! On a density matrix the adjoint `Λ = Σ_k w_k O_k` travels backwards in the Heisenberg picture
//! (`Λ ← E†(Λ)` through channels, `Λ ← U†ΛU` through gates), and each parametrised gate contributes
//! `∂L/∂θ = Im Tr(Λ G ρ)` with `ρ`, `Λ` taken right after the gate's moment and `dU/dθ = −i/2·G·U`.
//! Channels cannot be undone, so the forward pass keeps `K` checkpoints of ρ and the backward pass recomputes
//! the states between two of them: with `K ≥` moments nothing is recomputed; with fewer, memory is
//! `(K + 2)` matrices and the cost grows gently. On a statevector (noiseless, or a Pauli trajectory whose
//! drawn Paulis are replayed) gates are undone exactly and no storage is needed: the adjoint method.

mod density_tape;
mod shift;
mod state_tape;
pub mod trajectory_tape;

pub use density_tape::DensityTape;
pub use shift::{parameter_shift_density, parameter_shift_trajectories};
pub(crate) use state_tape::adjoint_moment;
pub use state_tape::StateTape;
pub use trajectory_tape::TrajectoryTape;

use crate::error::{Error, Result};
use crate::sim::circuit::{Angle, Op};
use crate::sim::complex::{zero, C};
use crate::sim::density_matrix::DensityMatrix;
use crate::sim::gate::Generator;
use crate::sim::pauli::PauliString;
use crate::sim::state::bit;
use crate::sim::statevector::StateVector;
use crate::Real;

/// Adds `g = ∂L/∂angle` of `op` to the parameter gradient (through the encoding for re-uploaded inputs).
#[inline]
pub(crate) fn accumulate<T: Real>(op: &Op<T>, g: T, params: &[T], inputs: &[T], grad: &mut [T]) {
    match op.angle {
        Angle::Fixed(_) => {}
        Angle::Param(i) => grad[i as usize] = grad[i as usize] + g,
        Angle::Encoded { input, scale, encoding } => {
            let x = inputs[input as usize];
            let u = params[scale as usize] * x;
            grad[scale as usize] = grad[scale as usize] + g * encoding.derivative(u) * x;
        }
    }
}

/// Whether an op's angle depends on parameters.
#[inline]
pub(crate) fn trainable<T>(op: &Op<T>) -> bool {
    !matches!(op.angle, Angle::Fixed(_))
}

/// `Tr(Λ G ρ) = Σ_ij Λ_ij (Gρ)_ji` for a gate generator on `qubits` of an `n`-qubit register.
pub(crate) fn generator_trace<T: Real, const D: usize>(
    lambda: &DensityMatrix<T, D>,
    rho: &DensityMatrix<T, D>,
    gen: Generator,
    qubits: [usize; 2],
) -> C<T> {
    let n = DensityMatrix::<T, D>::QUBITS;
    let m = bit(n, qubits[0]);
    let mut acc = zero();
    match gen {
        Generator::X => {
            for (i, lrow) in lambda.m.iter().enumerate() {
                for (j, l) in lrow.iter().enumerate() {
                    acc = acc + *l * rho.m[j ^ m][i];
                }
            }
        }
        Generator::Y => {
            for (i, lrow) in lambda.m.iter().enumerate() {
                for (j, l) in lrow.iter().enumerate() {
                    // Y_{j, j⊕m} = −i when bit j is 0, +i when it is 1.
                    let v = *l * rho.m[j ^ m][i];
                    acc = acc + if j & m == 0 { C::new(v.im, -v.re) } else { C::new(-v.im, v.re) };
                }
            }
        }
        Generator::Z => {
            for (i, lrow) in lambda.m.iter().enumerate() {
                for (j, l) in lrow.iter().enumerate() {
                    let v = *l * rho.m[j][i];
                    acc = if j & m == 0 { acc + v } else { acc - v };
                }
            }
        }
        Generator::MinusTwoP11 => {
            let mm = m | bit(n, qubits[1]);
            for (i, lrow) in lambda.m.iter().enumerate() {
                for (j, l) in lrow.iter().enumerate() {
                    if j & mm == mm {
                        acc = acc + *l * rho.m[j][i] * T::of(-2.0);
                    }
                }
            }
        }
    }
    acc
}

/// `⟨λ| G |ψ⟩` for a gate generator.
pub(crate) fn generator_overlap<T: Real, const D: usize>(
    lambda: &StateVector<T, D>,
    psi: &StateVector<T, D>,
    gen: Generator,
    qubits: [usize; 2],
) -> C<T> {
    let n = StateVector::<T, D>::QUBITS;
    let m = bit(n, qubits[0]);
    let (l, p) = (lambda.amplitudes(), psi.amplitudes());
    let mut acc = zero();
    for j in 0..D {
        let term = match gen {
            Generator::X => p[j ^ m],
            Generator::Y => {
                let v = p[j ^ m];
                if j & m == 0 {
                    C::new(v.im, -v.re)
                } else {
                    C::new(-v.im, v.re)
                }
            }
            Generator::Z => {
                if j & m == 0 {
                    p[j]
                } else {
                    -p[j]
                }
            }
            Generator::MinusTwoP11 => {
                let mm = m | bit(n, qubits[1]);
                if j & mm == mm {
                    p[j] * T::of(-2.0)
                } else {
                    zero()
                }
            }
        };
        acc = acc + l[j].conj() * term;
    }
    acc
}

pub(crate) fn check_observables<T: Real>(n: usize, observables: &[PauliString], out: &[T]) -> Result<()> {
    if out.len() != observables.len() {
        return Err(Error::LengthMismatch { got: out.len(), expected: observables.len() });
    }
    for o in observables {
        if o.min_qubits() > n {
            return Err(Error::QubitOutOfRange { qubit: o.min_qubits() - 1, qubits: n });
        }
    }
    Ok(())
}
