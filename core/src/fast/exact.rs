//! The exact estimator's fast path for a model that evaluates one circuit many times: the noiseless
//! statevector engine or the Pauli-basis engine (the caller picks which, [`Kind`]), with programs cached for
//! the last two parameter vectors (a DQN update alternates the target and online networks).

use super::pauli::{BatchPauliTape, PauliProgram, PauliTape};
use super::statevector::{BatchStateTape, FastStateTape, StateProgram};
use super::CompiledEngine;
use crate::error::{Error, Result};
use crate::sim::noise::NoiseModel;
use crate::sim::problem::Problem;
use crate::Real;

/// How many samples the batch engines evaluate side by side.
pub const LANES: usize = 4;

/// Which compiled engine an [`ExactEngine`] runs: each is the compiled twin of a reference tape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// The fused statevector ([`FastStateTape`], twin of [`crate::grad::StateTape`]): noiseless circuits only.
    Statevector,
    /// The Pauli basis ([`PauliTape`], twin of [`crate::grad::DensityTape`]): any noise.
    Pauli,
}

impl Kind {
    /// The engine for circuits under `noise`.
    pub fn for_noise<T: Real>(noise: &NoiseModel<T>) -> Self {
        // What `FastStateTape::handles` says: the statevector engine takes noiseless circuits, the Pauli one the rest.
        if noise.is_noiseless() {
            Kind::Statevector
        } else {
            Kind::Pauli
        }
    }
}

/// One compiled engine `E`'s programs `P` (for the last two parameter vectors) and the tape that runs them.
struct Programs<P, E> {
    progs: [P; 2],
    tape: E,
}

impl<P: Default, E: Default> Programs<P, E> {
    fn new() -> Self {
        Programs { progs: [P::default(), P::default()], tape: E::default() }
    }

    /// The slot whose program matches the problem, or `fresh` recompiled for it.
    fn slot<T: Real, const CAP: usize>(&mut self, problem: &Problem<'_, T, CAP>, fresh: usize) -> Result<usize>
    where
        E: CompiledEngine<T, CAP, Program = P>,
    {
        match self.progs.iter().position(|p| E::matches(p, problem)) {
            Some(s) => Ok(s),
            None => E::compile(&mut self.progs[fresh], problem).map(|()| fresh),
        }
    }

    fn forward<T: Real, const CAP: usize>(
        &mut self,
        slot: usize,
        problem: &Problem<'_, T, CAP>,
        out: &mut [T],
    ) -> Result<()>
    where
        E: CompiledEngine<T, CAP, Program = P>,
    {
        E::bind(&mut self.progs[slot], problem)?;
        self.tape.forward(&self.progs[slot], problem, out)
    }

    fn backward<T: Real, const CAP: usize>(
        &mut self,
        slot: usize,
        problem: &Problem<'_, T, CAP>,
        weights: &[T],
        grad: &mut [T],
    ) -> Result<()>
    where
        E: CompiledEngine<T, CAP, Program = P>,
    {
        self.tape.backward(&self.progs[slot], problem, weights, grad)
    }
}

/// The programs and workspace of the engine in use (built on first use).
enum Engine<T, const D: usize, const K: usize, const CAP: usize, const R: usize> {
    None,
    State {
        programs: Programs<StateProgram<T, CAP>, FastStateTape<T, D, K>>,
        /// Up to [`LANES`] samples at once (a DQN update's batch), bit-identical to `programs.tape` on each.
        batch: BatchStateTape<T, D, K, CAP, LANES>,
    },
    Pauli {
        programs: Programs<PauliProgram<T, CAP>, PauliTape<T, R, K>>,
        /// Up to [`LANES`] samples at once, bit-identical to `programs.tape` on each.
        batch: BatchPauliTape<T, R, K, CAP, LANES>,
    },
}

/// Runs `$body` with `$p` the engine's [`Programs`] (whichever engine it is); `$none` when none is built.
macro_rules! with_programs {
    ($engine:expr, $p:ident => $body:expr, $none:expr) => {
        match $engine {
            Engine::State { programs: $p, .. } => $body,
            Engine::Pauli { programs: $p, .. } => $body,
            Engine::None => $none,
        }
    };
}

/// Exact expectations and gradients of one circuit by a fast engine. Results agree with the reference
/// tapes to rounding (1e-12 in f64); circuits whose program does not fit the capacities are reported as not
/// handled, for the caller's reference engine. Two compiled programs (for the last two parameter vectors)
/// and a workspace of `(K + 2)·R²` reals: about `2·600·CAP` bytes plus that in f64.
///
/// `R` is the dimension the Pauli-basis engine is compiled for: `D` (the default), or 2 for a statevector-only
/// engine of a circuit too big for a density matrix, whose one-qubit Pauli tape refuses every program of that
/// circuit with an error (its caller should not select [`Kind::Pauli`]; [`Vqc`](crate::model::vqc::Vqc)
/// refuses the noise models that would).
pub struct ExactEngine<T, const D: usize, const K: usize, const CAP: usize, const R: usize = D> {
    kind: Kind,
    engine: Engine<T, D, K, CAP, R>,
    /// The slot used last (the other is replaced first).
    recent: usize,
    /// The slot of the last forward pass, for its backward pass, and whether it was a batch.
    last: Option<(usize, bool)>,
    /// A noise model whose program did not fit: the reference engine handles it.
    unsupported: Option<NoiseModel<T>>,
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize, const R: usize> ExactEngine<T, D, K, CAP, R> {
    /// An engine of `kind` without programs (they are built on first use).
    pub fn new(kind: Kind) -> Self {
        ExactEngine { kind, engine: Engine::None, recent: 0, last: None, unsupported: None }
    }

    /// The engine in use.
    pub fn kind(&self) -> Kind {
        self.kind
    }

    /// Runs `kind` from now on. Its programs are built on first use (the other engine's are dropped then).
    pub fn select(&mut self, kind: Kind) {
        if kind != self.kind {
            self.kind = kind;
            self.last = None;
        }
    }

    /// The program slot for the problem, building the selected engine and compiling as needed; `None` when
    /// the fast engines do not handle it.
    fn slot(&mut self, problem: &Problem<'_, T, CAP>) -> Result<Option<usize>> {
        self.last = None;
        if self.unsupported.as_ref() == Some(&problem.noise) {
            return Ok(None);
        }
        match (&self.engine, self.kind) {
            (Engine::State { .. }, Kind::Statevector) | (Engine::Pauli { .. }, Kind::Pauli) => {}
            _ => self.switch(),
        }
        let fresh = 1 - self.recent;
        let compiled = with_programs!(&mut self.engine, p => p.slot(problem, fresh), return Ok(None));
        match compiled {
            Ok(s) => Ok(Some(s)),
            Err(e) => self.refuse(e, &problem.noise).map(|_| None),
        }
    }

    /// Writes `⟨O_k⟩` of the problem (one sample) to `out`; `Ok(false)` when the fast engines do not handle it
    /// (then nothing was written).
    pub fn forward(&mut self, problem: &Problem<'_, T, CAP>, out: &mut [T]) -> Result<bool> {
        let Some(slot) = self.slot(problem)? else { return Ok(false) };
        with_programs!(&mut self.engine, p => p.forward(slot, problem, out)?, return Ok(false));
        self.recent = slot;
        self.last = Some((slot, false));
        Ok(true)
    }

    /// [`ExactEngine::forward`] for `count ≤ LANES` samples at once (the problem's `inputs`: one after another,
    /// `stride` values each; `out`: `observables.len()` values per sample) on the selected engine,
    /// bit-identical to one at a time; `Ok(false)` when not handled here. `keep`: keep the states for
    /// [`ExactEngine::backward_batch`].
    pub fn forward_batch(
        &mut self,
        problem: &Problem<'_, T, CAP>,
        stride: usize,
        count: usize,
        out: &mut [T],
        keep: bool,
    ) -> Result<bool> {
        if self.kind != Kind::for_noise(&problem.noise) {
            self.last = None;
            return Ok(false);
        }
        let Some(slot) = self.slot(problem)? else { return Ok(false) };
        let Problem { circuit, params, inputs, observables, .. } = *problem;
        match &mut self.engine {
            Engine::State { programs, batch } => {
                batch.bind(&mut programs.progs[slot], circuit, params, inputs, stride, count)?;
                batch.forward(&programs.progs[slot], observables, out, keep)?;
            }
            Engine::Pauli { programs, batch } => {
                if BatchPauliTape::<T, R, K, CAP, LANES>::CHECKPOINTS == 0 {
                    // Too few checkpoint slots to share with a batch: one at a time.
                    return Ok(false);
                }
                batch.bind(&programs.progs[slot], circuit, params, inputs, stride, count)?;
                batch.forward(&programs.progs[slot], &mut programs.tape, observables, out, keep)?;
            }
            Engine::None => return Ok(false),
        }
        self.recent = slot;
        self.last = if keep { Some((slot, true)) } else { None };
        Ok(true)
    }

    /// Adds `∂/∂params Σ_k weights[k]·⟨O_k⟩` for the last forward pass (of the same problem); `Ok(false)`
    /// when that forward pass was not handled.
    pub fn backward(&mut self, problem: &Problem<'_, T, CAP>, weights: &[T], grad: &mut [T]) -> Result<bool> {
        let Some((slot, false)) = self.last.take() else { return Ok(false) };
        with_programs!(&mut self.engine, p => p.backward(slot, problem, weights, grad)?, return Ok(false));
        Ok(true)
    }

    /// The gradient of the last [`ExactEngine::forward_batch`] (same problem and `stride`; `weights` per
    /// sample as its `out`), added sample by sample; `Ok(false)` when that batch was not handled.
    pub fn backward_batch(
        &mut self,
        problem: &Problem<'_, T, CAP>,
        stride: usize,
        weights: &[T],
        grad: &mut [T],
    ) -> Result<bool> {
        let Some((slot, true)) = self.last.take() else { return Ok(false) };
        let Problem { circuit, inputs, observables, .. } = *problem;
        match &mut self.engine {
            Engine::State { programs, batch } => {
                batch.backward(&programs.progs[slot], circuit, inputs, stride, observables, weights, grad)?
            }
            Engine::Pauli { programs, batch } => batch.backward(
                &programs.progs[slot],
                &mut programs.tape,
                circuit,
                inputs,
                stride,
                observables,
                weights,
                grad,
            )?,
            Engine::None => return Ok(false),
        }
        Ok(true)
    }

    /// Builds the selected engine. Out of line: a new engine is built on the stack (about `2·600·CAP` bytes
    /// plus its tape), and inlined into `slot` that frame was probed page by page on every call, a few percent
    /// of a DQN update.
    #[cold]
    #[inline(never)]
    fn switch(&mut self) {
        self.engine = match self.kind {
            Kind::Statevector => Engine::State { programs: Programs::new(), batch: BatchStateTape::new() },
            Kind::Pauli => Engine::Pauli { programs: Programs::new(), batch: BatchPauliTape::new() },
        };
    }

    /// A compile failure: too big for the capacities (or a channel the engine lacks) means "use the
    /// reference"; bad values are errors.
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
