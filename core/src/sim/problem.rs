//! One evaluation of a circuit: the circuit, its parameters and inputs, the noise it runs under and the
//! observables read at its end — the bundle every tape and engine takes, so their signatures say what differs
//! between them (a workspace, weights, a count) instead of repeating these five.

use crate::sim::circuit::Circuit;
use crate::sim::noise::NoiseModel;
use crate::sim::pauli::PauliString;

/// What to evaluate: `⟨O_k⟩` of `observables` after `circuit` runs with `params` and `inputs` under `noise`.
/// Borrowed and `Copy`: building one costs nothing, so callers make one per sample.
#[derive(Clone, Copy, Debug)]
pub struct Problem<'a, T, const CAP: usize> {
    /// The circuit.
    pub circuit: &'a Circuit<T, CAP>,
    /// The parameter vector its trainable angles read (at least `circuit.param_len()` values).
    pub params: &'a [T],
    /// The sample its encoded angles read (at least `circuit.input_len()` values).
    pub inputs: &'a [T],
    /// Where channels go while it runs.
    pub noise: NoiseModel<T>,
    /// The observables whose expectations are read at the end.
    pub observables: &'a [PauliString],
}

impl<'a, T: Copy, const CAP: usize> Problem<'a, T, CAP> {
    /// A problem under `noise` (copied: noise models are a few numbers).
    pub fn new(
        circuit: &'a Circuit<T, CAP>,
        params: &'a [T],
        inputs: &'a [T],
        noise: &NoiseModel<T>,
        observables: &'a [PauliString],
    ) -> Self {
        Problem { circuit, params, inputs, noise: *noise, observables }
    }

    /// A problem without noise.
    pub fn noiseless(
        circuit: &'a Circuit<T, CAP>,
        params: &'a [T],
        inputs: &'a [T],
        observables: &'a [PauliString],
    ) -> Self {
        Problem { circuit, params, inputs, noise: NoiseModel::Noiseless, observables }
    }

    /// The same problem for another sample.
    pub fn with_inputs(self, inputs: &'a [T]) -> Self {
        Problem { inputs, ..self }
    }

    /// The same problem read through other observables.
    pub fn with_observables(self, observables: &'a [PauliString]) -> Self {
        Problem { observables, ..self }
    }
}
