//! The adjoint method on a statevector: noiseless circuits, or one Pauli trajectory replayed from its record.

use crate::error::{Error, Result};
use crate::grad::{accumulate, check_observables, generator_overlap, trainable};
use crate::sim::gate::Gate;
use crate::sim::problem::Problem;
use crate::sim::state::QuantumState;
use crate::sim::statevector::StateVector;
use crate::Real;

/// Forward and adjoint pass on a statevector: noiseless, or one Pauli trajectory replayed from its record.
/// `M` bounds the circuit's moments (the trajectory record).
pub struct StateTape<T, const D: usize, const M: usize = 256> {
    psi: StateVector<T, D>,
    lambda: StateVector<T, D>,
    scratch: StateVector<T, D>,
    record: [u32; M],
    recorded: bool,
    replayable: bool,
    /// A forward pass ran and its state has not been consumed by a backward pass.
    ready: bool,
}

impl<T: Real, const D: usize, const M: usize> StateTape<T, D, M> {
    /// An empty tape.
    pub fn new() -> Self {
        StateTape {
            psi: StateVector::new(),
            lambda: StateVector::new(),
            scratch: StateVector::new(),
            record: [0; M],
            recorded: false,
            replayable: true,
            ready: false,
        }
    }

    /// The final state of the last forward pass.
    pub fn state(&self) -> &StateVector<T, D> {
        &self.psi
    }

    /// Noiseless forward pass; writes `⟨O_k⟩`. A problem with noise is refused ([`Error::UnsupportedChannel`]):
    /// its trajectories are [`StateTape::forward_trajectory`]'s.
    pub fn forward<const CAP: usize>(&mut self, problem: &Problem<'_, T, CAP>, out: &mut [T]) -> Result<()> {
        let Problem { circuit, params, inputs, observables, .. } = *problem;
        if !problem.noise.is_noiseless() {
            return Err(Error::UnsupportedChannel);
        }
        check_observables(circuit.qubits(), observables, out)?;
        self.psi.reset();
        self.ready = false;
        circuit.run(&mut self.psi, params, inputs)?;
        self.recorded = false;
        self.ready = true;
        for (o, p) in out.iter_mut().zip(observables) {
            *o = self.psi.expectation_raw(p);
        }
        Ok(())
    }

    /// One trajectory, recorded so that [`StateTape::backward`] replays it; writes that trajectory's `⟨O_k⟩`.
    /// Only Pauli noise is replayable: after a trajectory of amplitude or phase damping, `backward` fails with
    /// [`Error::UnsupportedChannel`].
    pub fn forward_trajectory<const CAP: usize, R: rand_core::Rng + ?Sized>(
        &mut self,
        problem: &Problem<'_, T, CAP>,
        rng: &mut R,
        out: &mut [T],
    ) -> Result<()> {
        let Problem { circuit, params, inputs, ref noise, observables } = *problem;
        check_observables(circuit.qubits(), observables, out)?;
        // Quantum jumps (amplitude, phase damping) renormalise the state: not replayable, forward only.
        self.replayable = noise.is_pauli() && circuit.moments() <= M;
        let record = if self.replayable { Some(&mut self.record[..]) } else { None };
        self.ready = false;
        circuit.run_trajectory(&mut self.psi, params, inputs, noise, rng, record)?;
        self.recorded = true;
        self.ready = true;
        for (o, p) in out.iter_mut().zip(observables) {
            *o = self.psi.expectation_raw(p);
        }
        Ok(())
    }

    /// Adds `∂/∂params Σ_k weights[k]·⟨O_k⟩` for the last forward pass (of the same problem) to `grad`; a
    /// trajectory's noise is replayed from its record, not read from the problem. Consumes the stored state
    /// (it is rewound to |0…0⟩): call forward again before another backward.
    pub fn backward<const CAP: usize>(
        &mut self,
        problem: &Problem<'_, T, CAP>,
        weights: &[T],
        grad: &mut [T],
    ) -> Result<()> {
        let Problem { circuit, params, inputs, observables, .. } = *problem;
        circuit.check_run(StateVector::<T, D>::QUBITS, params, inputs)?;
        check_observables(circuit.qubits(), observables, weights)?;
        if grad.len() < circuit.param_len() {
            return Err(Error::LengthMismatch { got: grad.len(), expected: circuit.param_len() });
        }
        if !self.ready {
            return Err(Error::NoForwardPass);
        }
        if self.recorded && !self.replayable {
            return Err(Error::UnsupportedChannel);
        }
        self.ready = false;
        self.scratch.clone_from(&self.psi);
        self.lambda.set_weighted_paulis(&self.scratch, observables, weights);
        let mut m = circuit.moments();
        for range in circuit.moment_ranges().rev() {
            m -= 1;
            let word = if self.recorded { self.record[m] } else { 0 };
            adjoint_moment(problem, range, word, None, &mut self.psi, &mut self.lambda, grad);
        }
        Ok(())
    }
}

/// One moment of the adjoint method, backwards: undoes the Paulis a trajectory drew after it (`word`, two bits
/// per qubit), adds the gradients of its gates, and undoes them on `ψ` and `λ` — resolving each gate, or taking
/// it from `gates` (indexed like the circuit's ops) when they were resolved before.
pub(crate) fn adjoint_moment<T: Real, const D: usize, const CAP: usize>(
    problem: &Problem<'_, T, CAP>,
    range: core::ops::Range<usize>,
    word: u32,
    gates: Option<&[Gate<T>]>,
    psi: &mut StateVector<T, D>,
    lambda: &mut StateVector<T, D>,
    grad: &mut [T],
) {
    let Problem { circuit, params, inputs, .. } = *problem;
    if word != 0 {
        crate::sim::trajectory::apply_record_word(psi, circuit.qubits(), word);
        crate::sim::trajectory::apply_record_word(lambda, circuit.qubits(), word);
    }
    for op in &circuit.ops()[range.clone()] {
        if let (true, Some(gen)) = (trainable(op), op.kind.generator()) {
            let g = generator_overlap(lambda, psi, gen, op.qubit_pair()).im;
            accumulate(op, g, params, inputs, grad);
        }
    }
    for (i, op) in circuit.ops().iter().enumerate().take(range.end).skip(range.start) {
        let u = match gates {
            Some(g) => g[i].dagger(),
            None => circuit.gate_of(op, params, inputs).dagger(),
        };
        psi.gate_raw(&u, op.qubit_pair());
        lambda.gate_raw(&u, op.qubit_pair());
    }
}

impl<T: Real, const D: usize, const M: usize> Default for StateTape<T, D, M> {
    fn default() -> Self {
        Self::new()
    }
}
