//! The noiseless engine for up to `L` samples at once: one program (one parameter vector), `L` bound
//! samples, the state stored with the sample as the innermost index (`[re/im][amplitude][lane]`).
//!
//! Why: a DQN update evaluates one parameter vector on a batch of observations. One sample at a time, a
//! block pass over 16 amplitudes is short, so its dispatch and set-up weigh, and binding a sample is one
//! dependent chain (`tanh`, polynomial, matrix) per encoded gate; across lanes every kernel line is the same
//! operation on `L` independent values (packed arithmetic, including the qubit whose pairs are adjacent),
//! steps, masks and static matrices are looked up once per batch, and the lanes' chains overlap. A DQN update
//! gets 1.2–1.3× faster with 4 lanes (criterion `dqn_update/noiseless_*`).
//!
//! This file holds only what a batch adds: the checks of its samples, its own binding of `L` lanes, and the
//! gradient contributions it collects. Binding, stepping and kernels are [`FastStateTape`](super::FastStateTape)'s own code with
//! `L` lanes instead of one, so each lane runs exactly its arithmetic (same expressions, same order, same
//! checkpoint-or-undo choice); the contributions are added to `grad` sample by sample in the one-at-a-time
//! order. Results are bit-identical to `L` single-sample runs (`core/tests/fast_equivalence.rs`), so
//! batching changes no training run.

use super::{check_shape, Binding, Lanes, Sink, StateProgram, Tape};
use crate::error::{Error, Result};
use crate::sim::circuit::Circuit;
use crate::sim::pauli::PauliString;
use crate::Real;

/// Gradient contributions in the order a single-sample pass adds them: the op, and its value per lane.
struct Contributions<T, const CAP: usize, const L: usize> {
    ops: [u16; CAP],
    values: [Lanes<T, L>; CAP],
    len: usize,
}

impl<T: Real, const CAP: usize, const L: usize> Sink<T, L> for Contributions<T, CAP, L> {
    #[inline]
    fn add(&mut self, op: u16, g: Lanes<T, L>) -> Result<()> {
        // At most one entry per op: a program has no more trainable gates than ops.
        if self.len >= CAP {
            return Err(Error::CapacityExceeded { capacity: CAP });
        }
        (self.ops[self.len], self.values[self.len]) = (op, g);
        self.len += 1;
        Ok(())
    }
}

/// Workspace for `L` samples of the fast statevector engine: `K` state slots (as [`FastStateTape`](super::FastStateTape)), the
/// samples' bound values, and their gradient contributions until they are added.
pub struct BatchStateTape<T, const D: usize, const K: usize, const CAP: usize, const L: usize> {
    tape: Tape<T, D, K, L>,
    values: Binding<T, CAP, L>,
    contrib: Contributions<T, CAP, L>,
    count: usize,
    is_bound: bool,
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize, const L: usize> BatchStateTape<T, D, K, CAP, L> {
    /// An empty tape.
    pub fn new() -> Self {
        let z = Lanes::splat(T::zero());
        BatchStateTape {
            tape: Tape::new(),
            values: Binding::new(),
            contrib: Contributions { ops: [0; CAP], values: [z; CAP], len: 0 },
            count: 0,
            is_bound: false,
        }
    }

    /// Binds `count ≤ L` samples (`inputs` holds them one after another, `stride` values each) to `prog`, with
    /// exactly the values [`StateProgram::bind`] computes for each (the same code, over all lanes at once, so
    /// independent lanes overlap instead of one sample's dependent chain of `tanh`, `sin_cos` and matrix
    /// product at a time). Unused lanes repeat the first sample, so every lane computes finite values. The
    /// values are the tape's own: `prog`'s single-sample binding is left as it was.
    pub fn bind(
        &mut self,
        prog: &mut StateProgram<T, CAP>,
        circuit: &Circuit<T, CAP>,
        params: &[T],
        inputs: &[T],
        stride: usize,
        count: usize,
    ) -> Result<()> {
        self.is_bound = false;
        self.tape.ready = false;
        if count == 0 || count > L {
            return Err(Error::LengthMismatch { got: count, expected: L });
        }
        let ni = circuit.input_len();
        if stride < ni || inputs.len() < count * stride {
            return Err(Error::LengthMismatch { got: inputs.len(), expected: count * ni });
        }
        // The checks of one sample's bind: lane 0 in full, the others' inputs.
        crate::fast::check_sample(circuit, params, &inputs[..stride])?;
        for l in 1..count {
            if inputs[l * stride..l * stride + ni].iter().fold(false, |b, x| b | !x.is_finite()) {
                return Err(Error::NonFinite);
            }
        }
        prog.plan.check_circuit(circuit)?;
        let lane = |l: usize| {
            let l = if l < count { l } else { 0 };
            &inputs[l * stride..(l + 1) * stride]
        };
        self.values.bind(&prog.plan, params, lane)?;
        self.count = count;
        self.is_bound = true;
        Ok(())
    }

    /// Runs the bound samples from |0…0⟩ and writes `⟨O_k⟩` of sample `l` to `out[l·k + k']`.
    ///
    /// `keep`: keep the states for [`BatchStateTape::backward`]. Without, the pass steps one state in place
    /// (same values), so a forward-only batch writes no checkpoint.
    pub fn forward(
        &mut self,
        prog: &StateProgram<T, CAP>,
        observables: &[PauliString],
        out: &mut [T],
        keep: bool,
    ) -> Result<()> {
        let k = observables.len();
        if !self.is_bound {
            return Err(Error::LengthMismatch { got: 0, expected: prog.plan.n_ops });
        }
        if out.len() < self.count * k {
            return Err(Error::LengthMismatch { got: out.len(), expected: self.count * k });
        }
        let observed = check_shape::<T, D, CAP>(&prog.plan, observables, k)?;
        self.tape.forward(&prog.plan, &self.values, observables, observed, out, self.count, keep);
        Ok(())
    }

    /// Adds `Σ_l ∂/∂params Σ_k weights[l·k + k']·⟨O_k⟩(sample l)` to `grad` for the last
    /// [`BatchStateTape::forward`] (the samples of the last [`BatchStateTape::bind`], `inputs` and `stride` as
    /// there), sample by sample in order. Consumes the stored states.
    #[allow(clippy::too_many_arguments)]
    pub fn backward(
        &mut self,
        prog: &StateProgram<T, CAP>,
        circuit: &Circuit<T, CAP>,
        inputs: &[T],
        stride: usize,
        observables: &[PauliString],
        weights: &[T],
        grad: &mut [T],
    ) -> Result<()> {
        let k = observables.len();
        let count = self.count;
        if weights.len() < count * k {
            return Err(Error::LengthMismatch { got: weights.len(), expected: count * k });
        }
        let observed = check_shape::<T, D, CAP>(&prog.plan, observables, k)?;
        if inputs.len() < count * stride || stride < circuit.input_len() {
            return Err(Error::LengthMismatch { got: inputs.len(), expected: count * circuit.input_len() });
        }
        if grad.len() < circuit.param_len() {
            return Err(Error::LengthMismatch { got: grad.len(), expected: circuit.param_len() });
        }
        if !self.tape.ready || observed != self.tape.observed || circuit.ops().len() != prog.plan.n_ops {
            return Err(Error::NoForwardPass);
        }
        let ops = circuit.ops();
        self.contrib.len = 0;
        self.tape.backward(&prog.plan, &self.values, observables, weights, count, ops, &mut self.contrib)?;
        // Sample by sample, in the order one sample's pass adds them.
        let c = &self.contrib;
        for l in 0..count {
            let x = &inputs[l * stride..(l + 1) * stride];
            for (v, &op) in c.values[..c.len].iter().zip(&c.ops) {
                let op = op as usize;
                crate::fast::accumulate(&ops[op], v.0[l], self.values.dfac[op].0[l], x, grad);
            }
        }
        Ok(())
    }
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize, const L: usize> Default
    for BatchStateTape<T, D, K, CAP, L>
{
    fn default() -> Self {
        Self::new()
    }
}
