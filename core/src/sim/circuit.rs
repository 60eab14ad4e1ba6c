//! Circuits of fixed capacity: moments of gates whose angles are constants, trainable parameters, or encoded
//! inputs. Built like Cirq's `append` with `InsertStrategy.EARLIEST`, with an explicit new-moment barrier
//! (Cirq's `circuit += cirq.Circuit(…)`).

use crate::error::{Error, Result};
use crate::sim::channel::Channel;
use crate::sim::complex::{mat2_unitarity_defect, Mat2};
use crate::sim::density_matrix::DensityMatrix;
use crate::sim::encoding::Encoding;
use crate::sim::gate::{Gate, GateKind};
use crate::sim::noise::NoiseModel;
use crate::sim::rng::Rng;
use crate::sim::state::QuantumState;
use crate::sim::statevector::StateVector;
use crate::sim::trajectory::{jump, PauliRecord};
use crate::Real;
use heapless::Vec;

/// The most qubits a circuit can have (masks and per-qubit bookkeeping are sized for it).
pub const MAX_QUBITS: usize = 16;
/// The most general (`U`) gates one circuit can hold; their matrices live beside the operations.
pub const MAX_UNITARIES: usize = 32;

/// Where a gate's angle comes from when the circuit runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Angle<T> {
    /// A constant.
    Fixed(T),
    /// `params[index]`.
    Param(u16),
    /// `encoding(params[scale] · inputs[input])`: data re-uploading with a trainable input scaling λ.
    Encoded {
        /// Index into the input (observation) vector.
        input: u16,
        /// Index into the parameter vector of the scaling λ.
        scale: u16,
        /// The squashing function.
        encoding: Encoding,
    },
}

impl<T: Real> Default for Angle<T> {
    fn default() -> Self {
        Angle::Fixed(T::zero())
    }
}

/// One gate of a circuit, placed in a moment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Op<T> {
    /// The gate.
    pub kind: GateKind,
    /// Its qubits (the second is unused by one-qubit gates).
    pub qubits: [u8; 2],
    /// Its angle, for gates that take one.
    pub angle: Angle<T>,
    /// The moment it is in.
    pub moment: u16,
    /// For `U` gates, the index of its matrix.
    pub unitary: u8,
}

impl<T: Real> Default for Op<T> {
    fn default() -> Self {
        Op { kind: GateKind::Cz, qubits: [0, 1], angle: Angle::default(), moment: 0, unitary: 0 }
    }
}

impl<T: Real> Op<T> {
    /// The qubits as indices.
    #[inline(always)]
    pub fn qubit_pair(&self) -> [usize; 2] {
        [self.qubits[0] as usize, self.qubits[1] as usize]
    }
}

/// A circuit of at most `CAP` gates on `n ≤ 16` qubits. Operations are kept ordered by moment, so running is
/// a single forward scan.
#[derive(Clone, Debug)]
pub struct Circuit<T, const CAP: usize> {
    n: usize,
    ops: Vec<Op<T>, CAP>,
    moments: usize,
    floor: usize,
    /// For each qubit, one past the last moment that touches it (0: untouched).
    next_free: [u16; MAX_QUBITS],
    n_params: usize,
    n_inputs: usize,
    /// The matrices of the `U` ops, in the order they were appended (`Op::unitary` indexes it).
    unitaries: Vec<Mat2<T>, MAX_UNITARIES>,
    /// What [`Circuit::unitary_of`] lends an op that is not `U` (its `resolve` ignores the matrix).
    no_unitary: Mat2<T>,
    /// Whether some angle is `λ·s` unsquashed, which can overflow even for finite λ and s.
    unbounded_encoding: bool,
}

impl<T: Real, const CAP: usize> Circuit<T, CAP> {
    /// An empty circuit on `qubits` qubits.
    pub fn new(qubits: usize) -> Result<Self> {
        if qubits == 0 || qubits > MAX_QUBITS {
            return Err(Error::TooManyQubits { qubits, max: MAX_QUBITS });
        }
        let z = crate::sim::complex::zero();
        Ok(Circuit {
            n: qubits,
            ops: Vec::new(),
            moments: 0,
            floor: 0,
            next_free: [0; MAX_QUBITS],
            n_params: 0,
            n_inputs: 0,
            unitaries: Vec::new(),
            no_unitary: [[z; 2]; 2],
            unbounded_encoding: false,
        })
    }

    /// Number of qubits.
    pub fn qubits(&self) -> usize {
        self.n
    }
    /// Number of moments.
    pub fn moments(&self) -> usize {
        self.moments
    }
    /// The operations, ordered by moment.
    pub fn ops(&self) -> &[Op<T>] {
        &self.ops
    }
    /// Length the parameter vector must have (highest index used + 1).
    pub fn param_len(&self) -> usize {
        self.n_params
    }
    /// Length the input vector must have.
    pub fn input_len(&self) -> usize {
        self.n_inputs
    }

    /// Ends the current moment: later gates go into new moments even where their qubits are free earlier.
    pub fn new_moment(&mut self) {
        self.floor = self.moments;
    }

    /// Appends a gate in the earliest moment after the last one touching its qubits (and not before the
    /// last [`Circuit::new_moment`]).
    pub fn append(&mut self, kind: GateKind, qubits: &[usize], angle: Angle<T>) -> Result<()> {
        if kind == GateKind::U {
            return Err(Error::UnsupportedGate { gate: "U" });
        }
        self.push(kind, qubits, angle, 0)
    }

    /// Appends a general single-qubit unitary, checked to be unitary within the scalar's tolerance.
    pub fn append_unitary(&mut self, qubit: usize, u: Mat2<T>) -> Result<()> {
        if u.iter().flatten().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
            return Err(Error::NonFinite);
        }
        // A NaN defect (an overflowing product of finite entries) is refused too.
        let defect = mat2_unitarity_defect(&u);
        if defect.is_nan() || defect > T::tolerance() {
            return Err(Error::NotNormalisable);
        }
        // Checked before the op goes in, so a full matrix list never leaves a `U` op without its matrix.
        if self.unitaries.is_full() {
            return Err(Error::CapacityExceeded { capacity: MAX_UNITARIES });
        }
        let idx = self.unitaries.len();
        self.push(GateKind::U, &[qubit], Angle::Fixed(T::zero()), idx as u8)?;
        self.unitaries.push(u).map_err(|_| Error::CapacityExceeded { capacity: MAX_UNITARIES })
    }

    /// Appends every gate of a moment-closed block: `new_moment`, then the gates.
    pub fn append_moment(&mut self, gates: &[(GateKind, [usize; 2], Angle<T>)]) -> Result<()> {
        self.new_moment();
        for (k, q, a) in gates {
            self.append(*k, &q[..k.arity()], *a)?;
        }
        Ok(())
    }

    fn push(&mut self, kind: GateKind, qubits: &[usize], angle: Angle<T>, unitary: u8) -> Result<()> {
        let q = crate::sim::state::check_qubits(qubits, kind.arity(), self.n)?;
        if self.ops.is_full() {
            return Err(Error::CapacityExceeded { capacity: CAP });
        }
        let (mut np, mut ni, mut unbounded) = (self.n_params, self.n_inputs, self.unbounded_encoding);
        match angle {
            Angle::Fixed(a) => {
                if !a.is_finite() {
                    return Err(Error::NonFinite);
                }
            }
            Angle::Param(i) => np = np.max(i as usize + 1),
            Angle::Encoded { input, scale, encoding } => {
                np = np.max(scale as usize + 1);
                ni = ni.max(input as usize + 1);
                unbounded |= encoding == Encoding::Identity;
            }
        }
        let touched = &q[..kind.arity()];
        let m = touched.iter().map(|&x| self.next_free[x] as usize).max().unwrap_or(0).max(self.floor);
        if m >= u16::MAX as usize {
            return Err(Error::CapacityExceeded { capacity: u16::MAX as usize });
        }
        // Keep ops sorted by moment: insert after every op of moments ≤ m.
        let pos = self.ops.iter().position(|o| o.moment as usize > m).unwrap_or(self.ops.len());
        let op = Op { kind, qubits: [q[0] as u8, q[1] as u8], angle, moment: m as u16, unitary };
        self.ops.insert(pos, op).map_err(|_| Error::CapacityExceeded { capacity: CAP })?;
        for &x in touched {
            self.next_free[x] = (m + 1) as u16;
        }
        self.moments = self.moments.max(m + 1);
        self.n_params = np;
        self.n_inputs = ni;
        self.unbounded_encoding = unbounded;
        Ok(())
    }

    /// Checks that parameter and input vectors are long enough for this circuit and that every angle they
    /// give is finite (a NaN angle would silently turn the whole state into NaN).
    pub fn check_lengths(&self, params: &[T], inputs: &[T]) -> Result<()> {
        if params.len() < self.n_params {
            return Err(Error::LengthMismatch { got: params.len(), expected: self.n_params });
        }
        if inputs.len() < self.n_inputs {
            return Err(Error::LengthMismatch { got: inputs.len(), expected: self.n_inputs });
        }
        let finite = |v: &[T]| v.iter().all(|x| x.is_finite());
        if !finite(&params[..self.n_params]) || !finite(&inputs[..self.n_inputs]) {
            return Err(Error::NonFinite);
        }
        if self.unbounded_encoding && self.ops().iter().any(|op| !self.angle_of(op, params, inputs).is_finite()) {
            return Err(Error::NonFinite);
        }
        Ok(())
    }

    /// The numeric angle of `op`. Indices were range-checked by [`Circuit::check_lengths`].
    #[inline]
    pub fn angle_of(&self, op: &Op<T>, params: &[T], inputs: &[T]) -> T {
        match op.angle {
            Angle::Fixed(a) => a,
            Angle::Param(i) => params[i as usize],
            Angle::Encoded { input, scale, encoding } => {
                encoding.apply(params[scale as usize] * inputs[input as usize])
            }
        }
    }

    /// The matrix of a `U` op (meaningless for other kinds).
    #[inline(always)]
    pub(crate) fn unitary_of(&self, op: &Op<T>) -> &Mat2<T> {
        self.unitaries.get(op.unitary as usize).unwrap_or(&self.no_unitary)
    }

    /// The resolved gate of `op`.
    #[inline]
    pub fn gate_of(&self, op: &Op<T>, params: &[T], inputs: &[T]) -> Gate<T> {
        let a = self.angle_of(op, params, inputs);
        op.kind.resolve(a, self.unitary_of(op))
    }

    /// Index ranges of the ops of each moment, first to last.
    pub fn moment_ranges(&self) -> MomentRanges<'_, T> {
        MomentRanges { ops: self.ops(), start: 0, end: self.ops.len() }
    }
}

/// Iterator over the op-index ranges of a circuit's moments (both directions).
pub struct MomentRanges<'a, T> {
    ops: &'a [Op<T>],
    start: usize,
    end: usize,
}

impl<T> Iterator for MomentRanges<'_, T> {
    type Item = core::ops::Range<usize>;
    fn next(&mut self) -> Option<Self::Item> {
        if self.start >= self.end {
            return None;
        }
        let m = self.ops[self.start].moment;
        let s = self.start;
        while self.start < self.end && self.ops[self.start].moment == m {
            self.start += 1;
        }
        Some(s..self.start)
    }
}

impl<T> DoubleEndedIterator for MomentRanges<'_, T> {
    fn next_back(&mut self) -> Option<Self::Item> {
        if self.start >= self.end {
            return None;
        }
        let m = self.ops[self.end - 1].moment;
        let e = self.end;
        while self.end > self.start && self.ops[self.end - 1].moment == m {
            self.end -= 1;
        }
        Some(self.end..e)
    }
}

// Running circuits: noiselessly on either representation, and exactly under a noise model on a density
// matrix. Noise is applied moment by moment as the circuit runs.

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
    ) -> crate::sim::gate::Gate<T> {
        match shift {
            Some((i, delta)) if i == index => {
                op.kind.resolve(self.angle_of(op, params, inputs) + delta, self.unitary_of(op))
            }
            _ => self.gate_of(op, params, inputs),
        }
    }

    /// Calls `f(channel, qubits)` for each noise site after the moment `range` under `noise`, in the order
    /// the channels act.
    #[inline]
    pub(crate) fn for_each_noise_site(
        &self,
        range: core::ops::Range<usize>,
        noise: &NoiseModel<T>,
        mut f: impl FnMut(&Channel<T>, [usize; 2]),
    ) {
        self.noise_sites(range, noise, false, &mut f);
    }

    /// [`Circuit::for_each_noise_site`] last site first, for carrying an adjoint backwards: channels that
    /// meet on a qubit (a hardware model's gate error, then its decay) do not commute.
    #[inline]
    pub(crate) fn for_each_noise_site_rev(
        &self,
        range: core::ops::Range<usize>,
        noise: &NoiseModel<T>,
        mut f: impl FnMut(&Channel<T>, [usize; 2]),
    ) {
        self.noise_sites(range, noise, true, &mut f);
    }

    #[inline]
    fn noise_sites<F: FnMut(&Channel<T>, [usize; 2])>(
        &self,
        range: core::ops::Range<usize>,
        noise: &NoiseModel<T>,
        rev: bool,
        f: &mut F,
    ) {
        // Moments are never empty, so only the last one ends where the ops do.
        let last = range.end == self.ops().len();
        let ops = &self.ops()[range];
        let n = self.qubits();
        let at = |i: usize, len: usize| if rev { len - 1 - i } else { i };
        let every_qubit = |ch: &Channel<T>, f: &mut F| {
            for i in 0..n {
                let q = at(i, n);
                f(ch, [q, q]);
            }
        };
        let after_gates = |single: &Channel<T>, pair: Option<&Channel<T>>, f: &mut F| {
            for i in 0..ops.len() {
                let op = &ops[at(i, ops.len())];
                let [a, b] = op.qubit_pair();
                if op.kind.arity() == 1 {
                    f(single, [a, a]);
                } else if let Some(p) = pair {
                    f(p, [a, b]);
                } else {
                    // On two different qubits: the order between these two does not matter.
                    f(single, [a, a]);
                    f(single, [b, b]);
                }
            }
        };
        match noise {
            NoiseModel::Noiseless => {}
            NoiseModel::PerMoment(ch) => every_qubit(ch, f),
            NoiseModel::PerGate { single, pair } => after_gates(single, pair.as_ref(), f),
            NoiseModel::Hardware(h) if !rev => {
                after_gates(&h.single, Some(&h.pair), f);
                every_qubit(&h.idle, f);
                if last {
                    every_qubit(&h.readout, f);
                }
            }
            NoiseModel::Hardware(h) => {
                if last {
                    every_qubit(&h.readout, f);
                }
                every_qubit(&h.idle, f);
                after_gates(&h.single, Some(&h.pair), f);
            }
        }
    }
}

// Quantum trajectories (see `crate::sim::trajectory`): one stochastic statevector run.
impl<T: Real, const CAP: usize> Circuit<T, CAP> {
    /// One trajectory from |0…0⟩. If `record` is given (length ≥ moments, ≤ 16 qubits), the Paulis drawn are
    /// written into it. Fails on a record of the wrong length or an invalid noise model.
    pub fn run_trajectory<const D: usize, R: Rng + ?Sized>(
        &self,
        psi: &mut StateVector<T, D>,
        params: &[T],
        inputs: &[T],
        noise: &NoiseModel<T>,
        rng: &mut R,
        record: Option<&mut PauliRecord>,
    ) -> Result<()> {
        self.check_run(StateVector::<T, D>::QUBITS, params, inputs)?;
        noise.validate()?;
        if let Some(r) = record.as_deref() {
            if r.len() < self.moments() {
                return Err(crate::Error::LengthMismatch { got: r.len(), expected: self.moments() });
            }
        }
        self.run_trajectory_raw(psi, params, inputs, noise, rng, record, None);
        Ok(())
    }

    /// [`Circuit::run_trajectory`] after its checks, with op `shift.0`'s angle moved by `shift.1` (the
    /// parameter-shift rule's runs).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn run_trajectory_raw<const D: usize, R: Rng + ?Sized>(
        &self,
        psi: &mut StateVector<T, D>,
        params: &[T],
        inputs: &[T],
        noise: &NoiseModel<T>,
        rng: &mut R,
        mut record: Option<&mut PauliRecord>,
        shift: Shift<T>,
    ) {
        psi.reset();
        let noisy = !noise.is_noiseless();
        for (m, range) in self.moment_ranges().enumerate() {
            self.gates_raw(psi, range.clone(), params, inputs, shift);
            let mut word = 0u32;
            if noisy {
                self.for_each_noise_site(range, noise, |ch, q| {
                    jump(psi, ch, q, rng, &mut word);
                });
            }
            if let Some(r) = record.as_deref_mut() {
                r[m] = word;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::complex::{c, one, zero};

    fn identity() -> Mat2<f64> {
        [[one(), zero()], [zero(), one()]]
    }

    #[test]
    fn appending_a_unitary_by_kind_names_the_gate_and_the_way_to_append_it() {
        let mut circuit = Circuit::<f64, 4>::new(1).unwrap();
        let e = circuit.append(GateKind::U, &[0], Angle::Fixed(0.0)).unwrap_err();
        assert_eq!(e, Error::UnsupportedGate { gate: "U" });
        let mut buf = [0u8; 192];
        let msg = crate::error::display(&mut buf, &e);
        assert!(msg.starts_with("gate U cannot be appended by kind"), "{msg}");
        assert!(msg.contains("append_unitary") && !msg.contains("channel"), "{msg}");
        assert_eq!(circuit.append_moment(&[(GateKind::U, [0, 0], Angle::Fixed(0.0))]), Err(e));
        assert!(circuit.ops().is_empty());
        circuit.append_unitary(0, identity()).unwrap();
        assert_eq!(circuit.ops()[0].kind, GateKind::U);
    }

    #[test]
    fn a_full_circuit_refuses_more_and_keeps_what_it_has() {
        let mut circuit = Circuit::<f64, 3>::new(2).unwrap();
        for _ in 0..3 {
            circuit.append(GateKind::H, &[0], Angle::Fixed(0.0)).unwrap();
        }
        assert_eq!(circuit.append(GateKind::X, &[1], Angle::Fixed(0.0)), Err(Error::CapacityExceeded { capacity: 3 }));
        assert_eq!(circuit.append_unitary(1, identity()), Err(Error::CapacityExceeded { capacity: 3 }));
        assert_eq!(circuit.ops().len(), 3);
        assert_eq!(circuit.unitaries.len(), 0, "no matrix without its op");
    }

    #[test]
    fn the_unitary_list_is_bounded_and_each_op_finds_its_matrix() {
        let mut circuit = Circuit::<f64, 64>::new(2).unwrap();
        circuit.append(GateKind::Rx, &[1], Angle::Fixed(0.5)).unwrap();
        for k in 0..MAX_UNITARIES {
            let phase = c(libm::cos(k as f64), libm::sin(k as f64));
            circuit.append_unitary(k % 2, [[phase, zero()], [zero(), one()]]).unwrap();
        }
        let before = circuit.ops().len();
        assert_eq!(circuit.append_unitary(0, identity()), Err(Error::CapacityExceeded { capacity: MAX_UNITARIES }));
        assert_eq!(circuit.ops().len(), before);
        for op in circuit.ops().iter().filter(|o| o.kind == GateKind::U) {
            let k = op.unitary as usize;
            assert_eq!(circuit.unitary_of(op)[0][0], c(libm::cos(k as f64), libm::sin(k as f64)));
        }
        // A non-`U` op resolves without a matrix of its own.
        let rx = circuit.ops().iter().find(|o| o.kind == GateKind::Rx).unwrap();
        assert_eq!(circuit.gate_of(rx, &[], &[]), GateKind::Rx.resolve(0.5, &identity()));
    }

    /// Finite entries whose product overflows (∞ − ∞ in a·a†: a NaN defect) are refused, not accepted because
    /// `max` and `>` let the NaN through (found by fuzz/fuzz_targets/gate_kernels.rs).
    #[test]
    fn a_matrix_whose_product_overflows_is_not_unitary() {
        let big = f64::MAX;
        let u = [[c(6.63, big), c(-0.44, -0.09)], [c(6.63, big), c(0.76, 0.46)]];
        assert!(crate::sim::complex::mat2_unitarity_defect(&u).is_nan());
        let mut circuit = Circuit::<f64, 8>::new(3).unwrap();
        assert_eq!(circuit.append_unitary(2, u), Err(Error::NotNormalisable));
        assert!(circuit.ops().is_empty());
    }

    #[test]
    fn ops_stay_ordered_by_moment_when_a_gate_fills_an_earlier_one() {
        let mut circuit = Circuit::<f64, 8>::new(2).unwrap();
        circuit.append(GateKind::H, &[0], Angle::Fixed(0.0)).unwrap();
        circuit.append(GateKind::X, &[0], Angle::Fixed(0.0)).unwrap();
        circuit.append(GateKind::Y, &[1], Angle::Fixed(0.0)).unwrap();
        let kinds: [(GateKind, u16); 3] = core::array::from_fn(|i| (circuit.ops()[i].kind, circuit.ops()[i].moment));
        assert_eq!(kinds, [(GateKind::H, 0), (GateKind::Y, 0), (GateKind::X, 1)]);
        let ranges: [core::ops::Range<usize>; 2] = {
            let mut it = circuit.moment_ranges();
            [it.next().unwrap(), it.next().unwrap()]
        };
        assert_eq!(ranges, [0..2, 2..3]);
    }
}
