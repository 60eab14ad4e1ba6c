//! Parameter-shift values of every gate from one reverse sweep, for shot-based gradients.
//!
//! Hardware gradients come from the shift rule: `∂⟨O⟩/∂θ = ½(⟨O⟩(θ + π/2) − ⟨O⟩(θ − π/2))`, each shifted
//! expectation estimated from shots. Simulating that gate by gate costs two noisy runs per gate; but the two
//! values follow from the state ρ and the Heisenberg-picture observable Λ at the gate, which the reverse pass
//! of [`DensityTape`] has anyway. For a rotation `exp(−iθG/2)` with a Pauli generator `G`, shifting by
//! `±π/2` maps ρ (taken after the gate) to `½(ρ + GρG) ± ½i(ρG − Gρ)`, so
//!
//! `⟨O⟩(θ ± π/2) = ½(⟨O⟩ + Tr ΛGρG) ± Im Tr ΛGρ`;
//!
//! a CPhase is diagonal and shifted directly. Gates of one moment act on distinct qubits, so shifting one
//! commutes with the others. The values are exact (to rounding) and their shot estimates have the
//! distribution gate-by-gate parameter shift gives them.

use crate::circuit::Circuit;
use crate::complex::{zero, C};
use crate::density_matrix::DensityMatrix;
use crate::error::Result;
use crate::gate::Generator;
use crate::gradient::{accumulate, generator_trace, DensityTape};
use crate::noise::NoiseModel;
use crate::pauli::PauliString;
use crate::state::bit;
use crate::Real;

impl<T: Real, const D: usize, const K: usize> DensityTape<T, D, K> {
    /// Adds the parameter-shift gradient of `weight·⟨observable⟩` to `grad` for the circuit, parameters and noise
    /// of the last [`DensityTape::forward`] (pass the same ones). Each gate's two shifted expectations pass
    /// through `estimate` — the identity gives the exact gradient, a shot draw the hardware-faithful one — and
    /// `½·weight·(est₊ − est₋)` joins that gate's parameter, as in
    /// [`crate::gradient::parameter_shift_density`]. Costs one reverse pass instead of two runs per gate.
    #[allow(clippy::too_many_arguments)]
    pub fn shift_gradient<const CAP: usize>(
        &mut self,
        circuit: &Circuit<T, CAP>,
        params: &[T],
        inputs: &[T],
        noise: &NoiseModel<T>,
        observable: &PauliString,
        weight: T,
        grad: &mut [T],
        mut estimate: impl FnMut(T) -> T,
    ) -> Result<()> {
        let observables = core::slice::from_ref(observable);
        let one = [T::one()];
        self.check_reverse(circuit, params, inputs, observables, &one, grad)?;
        // ⟨O⟩ = Tr Λρ at every cut of the circuit: read it at the first gate visited.
        let mut value = None;
        self.sweep(circuit, params, inputs, noise, observables, &one, |op, gen, rho, lambda| {
            let e = *value.get_or_insert_with(|| lambda.trace_product(rho).re);
            let q = op.qubit_pair();
            let (plus, minus) = match gen {
                Generator::MinusTwoP11 => {
                    let mm = bit(DensityMatrix::<T, D>::QUBITS, q[0]) | bit(DensityMatrix::<T, D>::QUBITS, q[1]);
                    (diagonal_shift_trace(lambda, rho, mm, false), diagonal_shift_trace(lambda, rho, mm, true))
                }
                _ => {
                    let mean = (e + sandwich_trace(lambda, rho, gen, q[0])) * T::of(0.5);
                    let g = generator_trace(lambda, rho, gen, q).im;
                    (mean + g, mean - g)
                }
            };
            // The shift rule of every generator here: s = π/2, c = ½.
            let d = (estimate(plus) - estimate(minus)) * T::of(0.5) * weight;
            accumulate(op, d, params, inputs, grad);
        });
        Ok(())
    }
}

/// `Tr ΛGρG` for a single-qubit Pauli `G` on qubit `q`: `(XρX)_ji = ρ_{j⊕m, i⊕m}`, `(YρY)_ji = (−1)^{j_q + i_q}
/// ρ_{j⊕m, i⊕m}`, `(ZρZ)_ji = (−1)^{j_q + i_q} ρ_ji`.
fn sandwich_trace<T: Real, const D: usize>(
    lambda: &DensityMatrix<T, D>,
    rho: &DensityMatrix<T, D>,
    gen: Generator,
    q: usize,
) -> T {
    let m = bit(DensityMatrix::<T, D>::QUBITS, q);
    let flip = if matches!(gen, Generator::Z) { 0 } else { m };
    let signed = !matches!(gen, Generator::X);
    let mut acc = T::zero();
    for (i, lrow) in lambda.m.iter().enumerate() {
        for (j, l) in lrow.iter().enumerate() {
            let v = (*l * rho.m[j ^ flip][i ^ flip]).re;
            acc = if signed && ((i ^ j) & m != 0) { acc - v } else { acc + v };
        }
    }
    acc
}

/// `Tr Λ UρU†` for the diagonal `U = exp(±iπ/2·P₁₁)` on the qubits of `mm` (`minus` picks −): a CPhase's extra
/// shift, applied to ρ taken after the gate.
fn diagonal_shift_trace<T: Real, const D: usize>(
    lambda: &DensityMatrix<T, D>,
    rho: &DensityMatrix<T, D>,
    mm: usize,
    minus: bool,
) -> T {
    let i_unit = if minus { C::new(T::zero(), -T::one()) } else { C::new(T::zero(), T::one()) };
    let u = |j: usize| if j & mm == mm { i_unit } else { C::new(T::one(), T::zero()) };
    let mut acc: C<T> = zero();
    for (i, lrow) in lambda.m.iter().enumerate() {
        for (j, l) in lrow.iter().enumerate() {
            // (UρU†)_ji = u_j ρ_ji conj(u_i).
            acc = acc + *l * u(j) * rho.m[j][i] * u(i).conj();
        }
    }
    acc.re
}
