//! The exact estimator's fast path for a model that evaluates one circuit many times: the noiseless
//! statevector engine or the Pauli-basis engine, with programs cached for the last two parameter vectors (a
//! DQN update alternates the target and online networks).

use super::pauli::{PauliProgram, PauliTape};
use super::statevector::{BatchStateTape, FastStateTape, StateProgram};
use crate::error::{Error, Result};
use crate::sim::circuit::Circuit;
use crate::sim::noise::NoiseModel;
use crate::sim::pauli::PauliString;
use crate::Real;

/// How many noiseless samples the batch engine evaluates side by side.
pub const LANES: usize = 4;

/// The engine a noise model needs, with its programs and workspace.
enum Engine<T, const D: usize, const K: usize, const CAP: usize> {
    None,
    State {
        progs: [StateProgram<T, CAP>; 2],
        tape: FastStateTape<T, D, K>,
        /// Up to [`LANES`] samples at once (a DQN update's batch), bit-identical to `tape` on each.
        batch: BatchStateTape<T, D, K, CAP, LANES>,
    },
    Pauli {
        progs: [PauliProgram<T, CAP>; 2],
        tape: PauliTape<T, D, K>,
    },
}

/// Exact expectations and gradients of one circuit by the fast engines. Results agree with the reference
/// tapes to rounding (1e-12 in f64); circuits whose program does not fit the capacities are reported as not
/// handled, for the caller's reference engine. Two compiled programs (for the last two parameter vectors)
/// and a workspace of `(K + 2)·D²` reals: about `2·600·CAP` bytes plus that in f64.
pub struct ExactEngine<T, const D: usize, const K: usize, const CAP: usize> {
    engine: Engine<T, D, K, CAP>,
    /// The slot used last (the other is replaced first).
    recent: usize,
    /// The slot of the last forward pass, for its backward pass, and whether it was a batch.
    last: Option<(usize, bool)>,
    /// A noise model whose program did not fit: the reference engine handles it.
    unsupported: Option<NoiseModel<T>>,
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize> ExactEngine<T, D, K, CAP> {
    /// An engine without programs (they are built on first use).
    pub fn new() -> Self {
        ExactEngine { engine: Engine::None, recent: 0, last: None, unsupported: None }
    }

    /// The program slot for `params` under `noise`, switching engines and compiling as needed; `None` when the
    /// fast engines do not handle it.
    fn slot(&mut self, circuit: &Circuit<T, CAP>, params: &[T], noise: &NoiseModel<T>) -> Result<Option<usize>> {
        self.last = None;
        if self.unsupported.as_ref() == Some(noise) {
            return Ok(None);
        }
        let noiseless = noise.is_noiseless();
        match (&self.engine, noiseless) {
            (Engine::State { .. }, true) | (Engine::Pauli { .. }, false) => {}
            _ => self.switch(noiseless),
        }
        let fresh = 1 - self.recent;
        let compiled = match &mut self.engine {
            Engine::State { progs, .. } => match progs.iter().position(|p| p.matches(circuit, params)) {
                Some(s) => return Ok(Some(s)),
                None => progs[fresh].compile_into(circuit, params),
            },
            Engine::Pauli { progs, .. } => match progs.iter().position(|p| p.matches(circuit, params, noise)) {
                Some(s) => return Ok(Some(s)),
                None => progs[fresh].compile_into(circuit, params, noise),
            },
            Engine::None => return Ok(None),
        };
        match compiled {
            Ok(()) => Ok(Some(fresh)),
            Err(e) => self.refuse(e, noise).map(|_| None),
        }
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
        let Some(slot) = self.slot(circuit, params, noise)? else { return Ok(false) };
        match &mut self.engine {
            Engine::State { progs, tape, .. } => {
                progs[slot].bind(circuit, params, inputs)?;
                tape.forward(&progs[slot], observables, out)?;
            }
            Engine::Pauli { progs, tape } => {
                progs[slot].bind(circuit, params, inputs)?;
                tape.forward(&progs[slot], observables, out)?;
            }
            Engine::None => return Ok(false),
        }
        self.recent = slot;
        self.last = Some((slot, false));
        Ok(true)
    }

    /// [`ExactEngine::forward`] for `count ≤ LANES` noiseless samples at once (`inputs`: one after another,
    /// `stride` values each; `out`: `observables.len()` values per sample), bit-identical to one at a time;
    /// `Ok(false)` when not handled here (noisy circuits are evaluated one at a time). `keep`: keep the states
    /// for [`ExactEngine::backward_batch`].
    #[allow(clippy::too_many_arguments)]
    pub fn forward_batch(
        &mut self,
        circuit: &Circuit<T, CAP>,
        params: &[T],
        inputs: &[T],
        stride: usize,
        count: usize,
        noise: &NoiseModel<T>,
        observables: &[PauliString],
        out: &mut [T],
        keep: bool,
    ) -> Result<bool> {
        if !noise.is_noiseless() {
            self.last = None;
            return Ok(false);
        }
        let Some(slot) = self.slot(circuit, params, noise)? else { return Ok(false) };
        let Engine::State { progs, batch, .. } = &mut self.engine else { return Ok(false) };
        batch.bind(&mut progs[slot], circuit, params, inputs, stride, count)?;
        batch.forward(&progs[slot], observables, out, keep)?;
        self.recent = slot;
        self.last = if keep { Some((slot, true)) } else { None };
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
        let Some((slot, false)) = self.last.take() else { return Ok(false) };
        match &mut self.engine {
            Engine::State { progs, tape, .. } => {
                tape.backward(&progs[slot], circuit, params, inputs, observables, weights, grad)?
            }
            Engine::Pauli { progs, tape } => {
                tape.backward(&progs[slot], circuit, params, inputs, observables, weights, grad)?
            }
            Engine::None => return Ok(false),
        }
        Ok(true)
    }

    /// The gradient of the last [`ExactEngine::forward_batch`] (same inputs and observables; `weights` per
    /// sample as its `out`), added sample by sample; `Ok(false)` when that batch was not handled.
    pub fn backward_batch(
        &mut self,
        circuit: &Circuit<T, CAP>,
        inputs: &[T],
        stride: usize,
        observables: &[PauliString],
        weights: &[T],
        grad: &mut [T],
    ) -> Result<bool> {
        let Some((slot, true)) = self.last.take() else { return Ok(false) };
        let Engine::State { progs, batch, .. } = &mut self.engine else { return Ok(false) };
        batch.backward(&progs[slot], circuit, inputs, stride, observables, weights, grad)?;
        Ok(true)
    }

    /// Builds the engine a noise model needs. Out of line: a new engine is built on the stack (about
    /// `2·600·CAP` bytes plus its tape), and inlined into `slot` that frame was probed page by page on every
    /// call, a few percent of a DQN update.
    #[cold]
    #[inline(never)]
    fn switch(&mut self, noiseless: bool) {
        self.engine = if noiseless {
            Engine::State {
                progs: [StateProgram::new(), StateProgram::new()],
                tape: FastStateTape::new(),
                batch: BatchStateTape::new(),
            }
        } else {
            Engine::Pauli { progs: [PauliProgram::new(), PauliProgram::new()], tape: PauliTape::new() }
        };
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
