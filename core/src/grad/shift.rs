//! Parameter shift gate by gate: two noisy runs per trainable gate.

use crate::error::{Error, Result};
use crate::grad::{accumulate, trainable};
use crate::sim::circuit::Circuit;
use crate::sim::density_matrix::DensityMatrix;
use crate::sim::noise::NoiseModel;
use crate::sim::state::QuantumState;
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
