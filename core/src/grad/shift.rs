//! Parameter shift gate by gate: two noisy runs per trainable gate — on the density matrix (exact), or from
//! quantum trajectories (TensorFlow Quantum's noisy `ParameterShift`).

use crate::error::{Error, Result};
use crate::grad::{accumulate, trainable};
use crate::sim::circuit::Circuit;
use crate::sim::density_matrix::DensityMatrix;
use crate::sim::noise::NoiseModel;
use crate::sim::pauli::PauliString;
use crate::sim::rng::Rng;
use crate::sim::state::QuantumState;
use crate::sim::statevector::StateVector;
use crate::Real;

/// Parameter-shift gradient on a density matrix: `∂L/∂θ = ½(L(θ+π/2) − L(θ−π/2))` for each trainable gate,
/// exact for RX/RY/RZ/CPhase. `estimate` turns a final state into `Σ_k w_k ⟨O_k⟩` — exactly, or from shots for
/// hardware-faithful runs. Costs two forward passes per trainable gate.
pub fn parameter_shift_density<T: Real, const D: usize, const CAP: usize>(
    circuit: &Circuit<T, CAP>,
    params: &[T],
    inputs: &[T],
    noise: &NoiseModel<T>,
    rho: &mut DensityMatrix<T, D>,
    grad: &mut [T],
    mut estimate: impl FnMut(&DensityMatrix<T, D>) -> T,
) -> Result<()> {
    circuit.check_run(DensityMatrix::<T, D>::QUBITS, params, inputs)?;
    noise.validate()?;
    if grad.len() < circuit.param_len() {
        return Err(Error::LengthMismatch { got: grad.len(), expected: circuit.param_len() });
    }
    for (i, op) in circuit.ops().iter().enumerate() {
        let Some((s, c)) = op.kind.shift_rule::<T>() else { continue };
        if !trainable(op) {
            continue;
        }
        rho.reset();
        circuit.run_density_raw(rho, params, inputs, noise, Some((i, s)));
        let plus = estimate(rho);
        rho.reset();
        circuit.run_density_raw(rho, params, inputs, noise, Some((i, -s)));
        let minus = estimate(rho);
        accumulate(op, c * (plus - minus), params, inputs, grad);
    }
    Ok(())
}

/// Parameter-shift gradient of `Σ_k weights[k]·⟨observables[k]⟩` estimated from quantum trajectories, as
/// TensorFlow Quantum's `NoisyControlledPQC` with its `ParameterShift` differentiator computes it: for each
/// trainable gate, `trajectories` stochastic statevector runs at +shift and as many at −shift, every observable
/// averaged over them. Unbiased for Pauli noise (the trajectories' mean is the density matrix's expectation);
/// costs `2·trajectories` runs per trainable gate, against one adjoint pass per trajectory for the trajectory
/// tape's gradient of the same estimate.
#[allow(clippy::too_many_arguments)]
pub fn parameter_shift_trajectories<T: Real, const D: usize, const CAP: usize, R: Rng + ?Sized>(
    circuit: &Circuit<T, CAP>,
    params: &[T],
    inputs: &[T],
    noise: &NoiseModel<T>,
    observables: &[PauliString],
    weights: &[T],
    trajectories: u32,
    psi: &mut StateVector<T, D>,
    rng: &mut R,
    grad: &mut [T],
) -> Result<()> {
    circuit.check_run(StateVector::<T, D>::QUBITS, params, inputs)?;
    noise.validate()?;
    if trajectories == 0 {
        return Err(Error::ZeroCount);
    }
    if weights.len() != observables.len() {
        return Err(Error::LengthMismatch { got: weights.len(), expected: observables.len() });
    }
    let qubits = StateVector::<T, D>::QUBITS;
    if let Some(p) = observables.iter().find(|p| p.min_qubits() > qubits) {
        return Err(Error::QubitOutOfRange { qubit: p.min_qubits() - 1, qubits });
    }
    if grad.len() < circuit.param_len() {
        return Err(Error::LengthMismatch { got: grad.len(), expected: circuit.param_len() });
    }
    let n = T::of(f64::from(trajectories));
    let mut estimate = |shift: T, i: usize, rng: &mut R| {
        let mut sum = T::zero();
        for _ in 0..trajectories {
            circuit.run_trajectory_raw(psi, params, inputs, noise, rng, None, Some((i, shift)));
            for (p, &w) in observables.iter().zip(weights) {
                sum = sum + w * psi.expectation_raw(p);
            }
        }
        sum / n
    };
    for (i, op) in circuit.ops().iter().enumerate() {
        let Some((s, c)) = op.kind.shift_rule::<T>() else { continue };
        if !trainable(op) {
            continue;
        }
        let plus = estimate(s, i, rng);
        let minus = estimate(-s, i, rng);
        accumulate(op, c * (plus - minus), params, inputs, grad);
    }
    Ok(())
}
