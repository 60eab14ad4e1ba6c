//! The exact estimator's fast path for a model that evaluates one circuit many times: the noiseless
//! statevector engine or the Pauli-basis engine, with programs cached for the last two parameter vectors (a
//! DQN update alternates the target and online networks).

use super::pauli::{PauliProgram, PauliTape};
use super::statevector::{FastStateTape, StateProgram};
use crate::circuit::Circuit;
use crate::error::{Error, Result};
use crate::noise::NoiseModel;
use crate::pauli::PauliString;
use crate::Real;

/// The engine a noise model needs, with its programs and workspace.
enum Engine<T, const D: usize, const K: usize, const CAP: usize> {
    None,
    State { progs: [StateProgram<T, CAP>; 2], tape: FastStateTape<T, D, K> },
    Pauli { progs: [PauliProgram<T, CAP>; 2], tape: PauliTape<T, D, K> },
}

/// Exact expectations and gradients of one circuit by the fast engines. Results agree with the reference
/// tapes to rounding (1e-12 in f64); circuits whose program does not fit the capacities are reported as not
/// handled, for the caller's reference engine. Two compiled programs (for the last two parameter vectors)
/// and a workspace of `(K + 2)·D²` reals: about `2·600·CAP` bytes plus that in f64.
pub struct ExactEngine<T, const D: usize, const K: usize, const CAP: usize> {
    engine: Engine<T, D, K, CAP>,
    /// The slot used last (the other is replaced first).
    recent: usize,
    /// The slot of the last forward pass, for its backward pass.
    last: Option<usize>,
    /// A noise model whose program did not fit: the reference engine handles it.
    unsupported: Option<NoiseModel<T>>,
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize> ExactEngine<T, D, K, CAP> {
    /// An engine without programs (they are built on first use).
    pub fn new() -> Self {
        ExactEngine { engine: Engine::None, recent: 0, last: None, unsupported: None }
    }

    /// Writes `⟨O_k⟩` for one sample under `noise`; `Ok(false)` when the fast engines do not handle it (then
    /// nothing was written).
    #[allow(clippy::too_many_arguments)]
    pub fn forward(
        &mut self,
        circuit: &Circuit<T, CAP>,
        params: &[T],
        inputs: &[T],
        noise: &NoiseModel<T>,
        observables: &[PauliString],
        out: &mut [T],
    ) -> Result<bool> {
        self.last = None;
        if self.unsupported.as_ref() == Some(noise) {
            return Ok(false);
        }
        let noiseless = noise.is_noiseless();
        match (&self.engine, noiseless) {
            (Engine::State { .. }, true) | (Engine::Pauli { .. }, false) => {}
            (_, true) => {
                self.engine =
                    Engine::State { progs: [StateProgram::new(), StateProgram::new()], tape: FastStateTape::new() }
            }
            (_, false) => {
                self.engine =
                    Engine::Pauli { progs: [PauliProgram::new(), PauliProgram::new()], tape: PauliTape::new() }
            }
        }
        let slot = match &mut self.engine {
            Engine::State { progs, tape } => {
                let slot = match progs.iter().position(|p| p.matches(circuit, params)) {
                    Some(s) => s,
                    None => {
                        let s = 1 - self.recent;
                        if let Err(e) = progs[s].compile_into(circuit, params) {
                            return self.refuse(e, noise);
                        }
                        s
                    }
                };
                progs[slot].bind(circuit, params, inputs)?;
                tape.forward(&progs[slot], observables, out)?;
                slot
            }
            Engine::Pauli { progs, tape } => {
                let slot = match progs.iter().position(|p| p.matches(circuit, params, noise)) {
                    Some(s) => s,
                    None => {
                        let s = 1 - self.recent;
                        if let Err(e) = progs[s].compile_into(circuit, params, noise) {
                            return self.refuse(e, noise);
                        }
                        s
                    }
                };
                progs[slot].bind(circuit, params, inputs)?;
                tape.forward(&progs[slot], observables, out)?;
                slot
            }
            Engine::None => return Ok(false),
        };
        self.recent = slot;
        self.last = Some(slot);
        Ok(true)
    }

    /// Adds `∂/∂params Σ_k weights[k]·⟨O_k⟩` for the last forward pass (same circuit, parameters, inputs and
    /// observables); `Ok(false)` when that forward pass was not handled.
    #[allow(clippy::too_many_arguments)]
    pub fn backward(
        &mut self,
        circuit: &Circuit<T, CAP>,
        params: &[T],
        inputs: &[T],
        observables: &[PauliString],
        weights: &[T],
        grad: &mut [T],
    ) -> Result<bool> {
        let Some(slot) = self.last.take() else { return Ok(false) };
        match &mut self.engine {
            Engine::State { progs, tape } => {
                tape.backward(&progs[slot], circuit, params, inputs, observables, weights, grad)?
            }
            Engine::Pauli { progs, tape } => {
                tape.backward(&progs[slot], circuit, params, inputs, observables, weights, grad)?
            }
            Engine::None => return Ok(false),
        }
        Ok(true)
    }

    /// A compile failure: too big for the capacities means "use the reference"; bad values are errors.
    fn refuse(&mut self, e: Error, noise: &NoiseModel<T>) -> Result<bool> {
        match e {
            Error::CapacityExceeded { .. } | Error::UnsupportedChannel => {
                self.unsupported = Some(*noise);
                Ok(false)
            }
            e => Err(e),
        }
    }
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize> Default for ExactEngine<T, D, K, CAP> {
    fn default() -> Self {
        Self::new()
    }
}
