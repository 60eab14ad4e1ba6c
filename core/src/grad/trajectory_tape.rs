//! The trajectory estimator's mean and its exact gradient, sharing the noiseless prefix of the trajectories.
//!
//! Under weak Pauli noise most trajectories draw no Pauli at all, and the others run noiselessly up to their
//! first one (at p = 0.3 % per site on 4 qubits × 43 moments, 60 % draw none). Pauli draws do not depend
//! on the state, so each trajectory's record is drawn before it runs: one with no Pauli is the noiseless run
//! (computed once), and one whose first Pauli falls in segment `c` starts from the noiseless state kept at the
//! start of that segment. The adjoint pass mirrors it: each trajectory is differentiated back to its segment
//! start, its adjoint is added there, and one noiseless adjoint pass carries the sum of them to the start —
//! the gradient is linear in the adjoint and the states before the segment are shared.
//!
//! The random stream is consumed exactly as trajectory-by-trajectory runs consume it
//! ([`crate::grad::StateTape::forward_trajectory`]), so the same generator gives the same trajectories;
//! only the order of the sums differs.

use crate::error::{Error, Result};
use crate::grad::{adjoint_moment, check_observables};
use crate::sim::circuit::Circuit;
use crate::sim::gate::Gate;
use crate::sim::noise::NoiseModel;
use crate::sim::pauli::MAX_OBSERVABLES;
use crate::sim::problem::Problem;
use crate::sim::rng::{threshold53, Rng};
use crate::sim::state::QuantumState;
use crate::sim::statevector::StateVector;
use crate::sim::trajectory::{apply_record_word, draw_paulis};
use crate::Real;

/// Mean and gradient of `count` Pauli-noise trajectories, with `K ≥ 1` noiseless checkpoints, for circuits of up to
/// `M` gates (resolved once per sample and shared by its trajectories). Its size is `(2K + 4)·D` complex numbers,
/// `M` gates and `M` words.
pub struct TrajectoryTape<T, const D: usize, const K: usize, const M: usize> {
    /// The noiseless state at the start of each segment.
    clean: [StateVector<T, D>; K],
    /// The adjoints of the trajectories whose first Pauli lies in each segment, at its start.
    bucket: [StateVector<T, D>; K],
    /// The noiseless final state.
    end: StateVector<T, D>,
    psi: StateVector<T, D>,
    lambda: StateVector<T, D>,
    /// The Paulis of the current trajectory, two bits per qubit per moment.
    record: [u32; M],
    /// The circuit's gates for the current parameters and inputs.
    gates: [Gate<T>; M],
    segment: usize,
}

impl<T: Real, const D: usize, const K: usize, const M: usize> TrajectoryTape<T, D, K, M> {
    const VALID: () = assert!(K >= 1, "a trajectory tape needs at least one checkpoint");

    /// An empty tape.
    pub fn new() -> Self {
        let () = Self::VALID;
        TrajectoryTape {
            clean: core::array::from_fn(|_| StateVector::new()),
            bucket: core::array::from_fn(|_| StateVector::new()),
            end: StateVector::new(),
            psi: StateVector::new(),
            lambda: StateVector::new(),
            record: [0; M],
            gates: [Gate::Cz; M],
            segment: 1,
        }
    }

    /// Writes the mean `⟨O_k⟩` of `count` trajectories of the problem drawn from `rng` to `out`.
    pub fn forward<const CAP: usize, R: Rng + ?Sized>(
        &mut self,
        problem: &Problem<'_, T, CAP>,
        count: u32,
        rng: &mut R,
        out: &mut [T],
    ) -> Result<()> {
        self.check(problem, out, count)?;
        let Problem { circuit, params, inputs, ref noise, observables } = *problem;
        self.clean_pass(circuit, params, inputs);
        out.iter_mut().for_each(|o| *o = T::zero());
        let mut clean = 0u32;
        for _ in 0..count {
            match self.draw(circuit, noise, rng) {
                None => clean += 1,
                Some(first) => {
                    self.run_from(circuit, first);
                    for (o, p) in out.iter_mut().zip(observables) {
                        *o = *o + self.psi.expectation_raw(p);
                    }
                }
            }
        }
        let (c, n) = (T::of(clean as f64), T::of(count as f64));
        for (o, p) in out.iter_mut().zip(observables) {
            *o = (*o + c * self.end.expectation_raw(p)) / n;
        }
        Ok(())
    }

    /// Adds `∂/∂params Σ_k weights[k]·mean⟨O_k⟩` to `grad` for the `count` trajectories `rng` draws: pass a copy
    /// of the generator as it was before the matching [`TrajectoryTape::forward`] (of the same problem).
    pub fn backward<const CAP: usize, R: Rng + ?Sized>(
        &mut self,
        problem: &Problem<'_, T, CAP>,
        weights: &[T],
        count: u32,
        rng: &mut R,
        grad: &mut [T],
    ) -> Result<()> {
        self.check(problem, weights, count)?;
        let Problem { circuit, params, inputs, ref noise, observables } = *problem;
        if grad.len() < circuit.param_len() {
            return Err(Error::LengthMismatch { got: grad.len(), expected: circuit.param_len() });
        }
        // Each trajectory carries weight / count.
        let mut w = [T::zero(); MAX_OBSERVABLES];
        for (w, &x) in w.iter_mut().zip(weights) {
            *w = x / T::of(count as f64);
        }
        let w = &w[..weights.len()];
        self.clean_pass(circuit, params, inputs);
        self.bucket.iter_mut().for_each(|b| b.clear());
        let moments = circuit.moments();
        let mut clean = 0u32;
        for _ in 0..count {
            let Some(first) = self.draw(circuit, noise, rng) else {
                clean += 1;
                continue;
            };
            self.run_from(circuit, first);
            self.lambda.set_weighted_paulis(&self.psi, observables, w);
            let start = first / self.segment * self.segment;
            let mut m = moments;
            for range in circuit.moment_ranges().rev() {
                m -= 1;
                if m < start {
                    break;
                }
                let (psi, lambda, gates) = (&mut self.psi, &mut self.lambda, Some(&self.gates[..]));
                adjoint_moment(problem, range, self.record[m], gates, psi, lambda, grad);
            }
            self.bucket[first / self.segment].add(&self.lambda);
        }
        // The trajectories with no Pauli, then every segment's adjoints, through the noiseless circuit.
        let mut wc = [T::zero(); MAX_OBSERVABLES];
        for (wc, &x) in wc.iter_mut().zip(w) {
            *wc = x * T::of(clean as f64);
        }
        self.psi.clone_from(&self.end);
        self.lambda.set_weighted_paulis(&self.end, observables, &wc[..w.len()]);
        let mut m = moments;
        for range in circuit.moment_ranges().rev() {
            m -= 1;
            let (psi, lambda, gates) = (&mut self.psi, &mut self.lambda, Some(&self.gates[..]));
            adjoint_moment(problem, range, 0, gates, psi, lambda, grad);
            if m % self.segment == 0 {
                self.lambda.add(&self.bucket[m / self.segment]);
            }
        }
        Ok(())
    }

    fn check<const CAP: usize>(&self, problem: &Problem<'_, T, CAP>, outputs: &[T], count: u32) -> Result<()> {
        let Problem { circuit, params, inputs, ref noise, observables } = *problem;
        circuit.check_run(StateVector::<T, D>::QUBITS, params, inputs)?;
        noise.validate()?;
        if !noise.is_pauli() {
            return Err(Error::UnsupportedChannel);
        }
        if count == 0 {
            return Err(Error::ZeroCount);
        }
        if circuit.ops().len() > M {
            return Err(Error::CapacityExceeded { capacity: M });
        }
        if observables.len() > MAX_OBSERVABLES {
            return Err(Error::CapacityExceeded { capacity: MAX_OBSERVABLES });
        }
        // A record word holds two bits per qubit.
        if StateVector::<T, D>::QUBITS > 16 {
            return Err(Error::TooManyQubits { qubits: StateVector::<T, D>::QUBITS, max: 16 });
        }
        check_observables(circuit.qubits(), observables, outputs)
    }

    /// Resolves the gates and runs the noiseless circuit, keeping the state at each segment start and at the end.
    fn clean_pass<const CAP: usize>(&mut self, circuit: &Circuit<T, CAP>, params: &[T], inputs: &[T]) {
        for (g, op) in self.gates.iter_mut().zip(circuit.ops()) {
            *g = circuit.gate_of(op, params, inputs);
        }
        self.segment = circuit.moments().div_ceil(K).max(1);
        self.psi.reset();
        for (m, range) in circuit.moment_ranges().enumerate() {
            if m % self.segment == 0 {
                self.clean[m / self.segment].clone_from(&self.psi);
            }
            apply_gates(&mut self.psi, circuit, &self.gates, range);
        }
        self.end.clone_from(&self.psi);
    }

    /// Draws one trajectory's Paulis into the record; returns the first moment with one, if any.
    fn draw<const CAP: usize, R: Rng + ?Sized>(
        &mut self,
        circuit: &Circuit<T, CAP>,
        noise: &NoiseModel<T>,
        rng: &mut R,
    ) -> Option<usize> {
        let mut first = None;
        // One Pauli channel after every moment: the same thresholds at every site, so compare directly.
        if let NoiseModel::PerMoment(ch) = noise {
            if let Some([_, px, py, pz]) = ch.pauli_probabilities() {
                // Accumulated as `draw_pauli` accumulates them, and compared as integers (`threshold53`), so
                // every comparison `uniform01 < c` has the same outcome.
                let c1 = px.as_f64();
                let (c2, c3) = (c1 + py.as_f64(), c1 + py.as_f64() + pz.as_f64());
                let (t1, t2, t3) = (threshold53(c1), threshold53(c2), threshold53(c3));
                for m in 0..circuit.moments() {
                    let mut word = 0u32;
                    for q in 0..circuit.qubits() {
                        let k = rng.next_u64() >> 11;
                        if k < t3 {
                            word |= (1 + u32::from(k >= t1) + u32::from(k >= t2)) << (2 * q);
                        }
                    }
                    self.record[m] = word;
                    if word != 0 && first.is_none() {
                        first = Some(m);
                    }
                }
                return first;
            }
        }
        for (m, range) in circuit.moment_ranges().enumerate() {
            let mut word = 0u32;
            circuit.for_each_noise_site(range, noise, |ch, q| {
                draw_paulis(ch, q, rng, &mut word);
            });
            self.record[m] = word;
            if word != 0 && first.is_none() {
                first = Some(m);
            }
        }
        first
    }

    /// Runs the recorded trajectory from the noiseless state at the start of `first`'s segment.
    fn run_from<const CAP: usize>(&mut self, circuit: &Circuit<T, CAP>, first: usize) {
        let start = first / self.segment * self.segment;
        self.psi.clone_from(&self.clean[first / self.segment]);
        for (m, range) in circuit.moment_ranges().enumerate().skip(start) {
            apply_gates(&mut self.psi, circuit, &self.gates, range);
            apply_record_word(&mut self.psi, circuit.qubits(), self.record[m]);
        }
    }
}

/// Applies the resolved gates of the ops in `range`.
#[inline]
fn apply_gates<T: Real, const D: usize, const CAP: usize>(
    psi: &mut StateVector<T, D>,
    circuit: &Circuit<T, CAP>,
    gates: &[Gate<T>],
    range: core::ops::Range<usize>,
) {
    for (g, op) in gates[range.clone()].iter().zip(&circuit.ops()[range]) {
        psi.gate_raw(g, op.qubit_pair());
    }
}

impl<T: Real, const D: usize, const K: usize, const M: usize> Default for TrajectoryTape<T, D, K, M> {
    fn default() -> Self {
        Self::new()
    }
}
