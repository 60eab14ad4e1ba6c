//! Running circuits: noiselessly on either representation, and exactly under a noise model on a density
//! matrix. Noise is applied moment by moment as the circuit runs.

use crate::channel::Channel;
use crate::circuit::{Circuit, Op};
use crate::density_matrix::DensityMatrix;
use crate::error::{Error, Result};
use crate::noise::NoiseModel;
use crate::state::QuantumState;
use crate::Real;

/// An override of one op's angle by `+delta`: the parameter-shift rule's shifted circuits.
pub(crate) type Shift<T> = Option<(usize, T)>;

impl<T: Real, const CAP: usize> Circuit<T, CAP> {
    /// Applies the circuit (noiselessly) to `state` as it is; call `state.reset()` first for |0…0⟩.
    pub fn run<S: QuantumState<T>>(&self, state: &mut S, params: &[T], inputs: &[T]) -> Result<()> {
        self.check_run(state.qubits(), params, inputs)?;
        for range in self.moment_ranges() {
            self.gates_raw(state, range, params, inputs, None);
        }
        Ok(())
    }

    /// Applies the circuit to `rho` with `noise` placed as it runs (exact: the density-matrix estimator).
    pub fn run_density<const D: usize>(
        &self,
        rho: &mut DensityMatrix<T, D>,
        params: &[T],
        inputs: &[T],
        noise: &NoiseModel<T>,
    ) -> Result<()> {
        self.check_run(DensityMatrix::<T, D>::QUBITS, params, inputs)?;
        noise.validate()?;
        self.run_density_raw(rho, params, inputs, noise, None);
        Ok(())
    }

    pub(crate) fn run_density_raw<const D: usize>(
        &self,
        rho: &mut DensityMatrix<T, D>,
        params: &[T],
        inputs: &[T],
        noise: &NoiseModel<T>,
        shift: Shift<T>,
    ) {
        let noisy = !noise.is_noiseless();
        for range in self.moment_ranges() {
            self.gates_raw(rho, range.clone(), params, inputs, shift);
            if noisy {
                self.for_each_noise_site(range, noise, |ch, q| rho.channel_raw(ch, q));
            }
        }
    }

    /// Checks the register size and vector lengths before a run.
    pub(crate) fn check_run(&self, state_qubits: usize, params: &[T], inputs: &[T]) -> Result<()> {
        if state_qubits != self.qubits() {
            return Err(Error::LengthMismatch { got: state_qubits, expected: self.qubits() });
        }
        self.check_lengths(params, inputs)
    }

    /// The gates of one moment.
    #[inline]
    pub(crate) fn gates_raw<S: QuantumState<T>>(
        &self,
        state: &mut S,
        range: core::ops::Range<usize>,
        params: &[T],
        inputs: &[T],
        shift: Shift<T>,
    ) {
        for (i, op) in self.ops()[range.clone()].iter().enumerate() {
            let g = self.shifted_gate(range.start + i, op, params, inputs, shift);
            state.gate_raw(&g, op.qubit_pair());
        }
    }

    #[inline]
    pub(crate) fn shifted_gate(
        &self,
        index: usize,
        op: &Op<T>,
        params: &[T],
        inputs: &[T],
        shift: Shift<T>,
    ) -> crate::gate::Gate<T> {
        match shift {
            Some((i, delta)) if i == index => {
                op.kind.resolve(self.angle_of(op, params, inputs) + delta, self.unitary_of(op))
            }
            _ => self.gate_of(op, params, inputs),
        }
    }

    /// Calls `f(channel, qubits)` for each noise site after the moment `range` under `noise`.
    #[inline]
    pub(crate) fn for_each_noise_site(
        &self,
        range: core::ops::Range<usize>,
        noise: &NoiseModel<T>,
        mut f: impl FnMut(&Channel<T>, [usize; 2]),
    ) {
        match noise {
            NoiseModel::Noiseless => {}
            NoiseModel::PerMoment(ch) => {
                for q in 0..self.qubits() {
                    f(ch, [q, q]);
                }
            }
            NoiseModel::PerGate { single, pair } => {
                for op in &self.ops()[range] {
                    let [a, b] = op.qubit_pair();
                    if op.kind.arity() == 1 {
                        f(single, [a, a]);
                    } else if let Some(p) = pair {
                        f(p, [a, b]);
                    } else {
                        f(single, [a, a]);
                        f(single, [b, b]);
                    }
                }
            }
        }
    }
}
