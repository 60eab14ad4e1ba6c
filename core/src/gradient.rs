//! Exact reverse-mode gradients of `L = Σ_k w_k ⟨O_k⟩` with respect to every circuit parameter.
//!
//! On a density matrix the adjoint `Λ = Σ_k w_k O_k` travels backwards in the Heisenberg picture
//! (`Λ ← E†(Λ)` through channels, `Λ ← U†ΛU` through gates), and each parametrised gate contributes
//! `∂L/∂θ = Im Tr(Λ G ρ)` with `ρ`, `Λ` taken right after the gate's moment and `dU/dθ = −i/2·G·U`.
//! Channels cannot be undone, so the forward pass keeps `K` checkpoints of ρ and the backward pass recomputes
//! the states between two of them: with `K ≥` moments nothing is recomputed; with fewer, memory is
//! `(K + 2)` matrices and the cost grows gently. On a statevector (noiseless, or a Pauli trajectory whose
//! drawn Paulis are replayed) gates are undone exactly and no storage is needed: the adjoint method.

use crate::circuit::{Angle, Circuit, Op};
use crate::complex::{zero, C};
use crate::density_matrix::DensityMatrix;
use crate::error::{Error, Result};
use crate::gate::{Gate, Generator};
use crate::noise::NoiseModel;
use crate::pauli::PauliString;
use crate::state::{bit, QuantumState};
use crate::statevector::StateVector;
use crate::Real;

/// Adds `g = ∂L/∂angle` of `op` to the parameter gradient (through the encoding for re-uploaded inputs).
#[inline]
pub(crate) fn accumulate<T: Real>(op: &Op<T>, g: T, params: &[T], inputs: &[T], grad: &mut [T]) {
    match op.angle {
        Angle::Fixed(_) => {}
        Angle::Param(i) => grad[i as usize] = grad[i as usize] + g,
        Angle::Encoded { input, scale, encoding } => {
            let x = inputs[input as usize];
            let u = params[scale as usize] * x;
            grad[scale as usize] = grad[scale as usize] + g * encoding.derivative(u) * x;
        }
    }
}

/// Whether an op's angle depends on parameters.
#[inline]
fn trainable<T>(op: &Op<T>) -> bool {
    !matches!(op.angle, Angle::Fixed(_))
}

/// `Tr(Λ G ρ) = Σ_ij Λ_ij (Gρ)_ji` for a gate generator on `qubits` of an `n`-qubit register.
pub(crate) fn generator_trace<T: Real, const D: usize>(
    lambda: &DensityMatrix<T, D>,
    rho: &DensityMatrix<T, D>,
    gen: Generator,
    qubits: [usize; 2],
) -> C<T> {
    let n = DensityMatrix::<T, D>::QUBITS;
    let m = bit(n, qubits[0]);
    let mut acc = zero();
    match gen {
        Generator::X => {
            for (i, lrow) in lambda.m.iter().enumerate() {
                for (j, l) in lrow.iter().enumerate() {
                    acc = acc + *l * rho.m[j ^ m][i];
                }
            }
        }
        Generator::Y => {
            for (i, lrow) in lambda.m.iter().enumerate() {
                for (j, l) in lrow.iter().enumerate() {
                    // Y_{j, j⊕m} = −i when bit j is 0, +i when it is 1.
                    let v = *l * rho.m[j ^ m][i];
                    acc = acc + if j & m == 0 { C::new(v.im, -v.re) } else { C::new(-v.im, v.re) };
                }
            }
        }
        Generator::Z => {
            for (i, lrow) in lambda.m.iter().enumerate() {
                for (j, l) in lrow.iter().enumerate() {
                    let v = *l * rho.m[j][i];
                    acc = if j & m == 0 { acc + v } else { acc - v };
                }
            }
        }
        Generator::MinusTwoP11 => {
            let mm = m | bit(n, qubits[1]);
            for (i, lrow) in lambda.m.iter().enumerate() {
                for (j, l) in lrow.iter().enumerate() {
                    if j & mm == mm {
                        acc = acc + *l * rho.m[j][i] * T::of(-2.0);
                    }
                }
            }
        }
    }
    acc
}

/// `⟨λ| G |ψ⟩` for a gate generator.
fn generator_overlap<T: Real, const D: usize>(
    lambda: &StateVector<T, D>,
    psi: &StateVector<T, D>,
    gen: Generator,
    qubits: [usize; 2],
) -> C<T> {
    let n = StateVector::<T, D>::QUBITS;
    let m = bit(n, qubits[0]);
    let (l, p) = (lambda.amplitudes(), psi.amplitudes());
    let mut acc = zero();
    for j in 0..D {
        let term = match gen {
            Generator::X => p[j ^ m],
            Generator::Y => {
                let v = p[j ^ m];
                if j & m == 0 {
                    C::new(v.im, -v.re)
                } else {
                    C::new(-v.im, v.re)
                }
            }
            Generator::Z => {
                if j & m == 0 {
                    p[j]
                } else {
                    -p[j]
                }
            }
            Generator::MinusTwoP11 => {
                let mm = m | bit(n, qubits[1]);
                if j & mm == mm {
                    p[j] * T::of(-2.0)
                } else {
                    zero()
                }
            }
        };
        acc = acc + l[j].conj() * term;
    }
    acc
}

pub(crate) fn check_observables<T: Real>(n: usize, observables: &[PauliString], out: &[T]) -> Result<()> {
    if out.len() != observables.len() {
        return Err(Error::LengthMismatch { got: out.len(), expected: observables.len() });
    }
    for o in observables {
        if o.min_qubits() > n {
            return Err(Error::QubitOutOfRange { qubit: o.min_qubits() - 1, qubits: n });
        }
    }
    Ok(())
}

/// Forward and reverse pass of a noisy circuit on a density matrix, with `K ≥ 1` checkpoints.
pub struct DensityTape<T, const D: usize, const K: usize> {
    checkpoints: [DensityMatrix<T, D>; K],
    rho: DensityMatrix<T, D>,
    lambda: DensityMatrix<T, D>,
    segment: usize,
    moments: usize,
}

impl<T: Real, const D: usize, const K: usize> DensityTape<T, D, K> {
    const VALID: () = assert!(K >= 1, "a density tape needs at least one checkpoint");

    /// An empty tape. Its size is `(K + 2)·D²` complex numbers: place large ones in a `Box` or a static.
    pub fn new() -> Self {
        let () = Self::VALID;
        DensityTape {
            checkpoints: core::array::from_fn(|_| DensityMatrix::zeroed()),
            rho: DensityMatrix::zeroed(),
            lambda: DensityMatrix::zeroed(),
            segment: 1,
            moments: 0,
        }
    }

    /// The final state of the last forward pass.
    pub fn state(&self) -> &DensityMatrix<T, D> {
        &self.rho
    }

    /// The working matrix, for passes that need one (parameter shift); overwrites the last forward's state.
    pub fn scratch(&mut self) -> &mut DensityMatrix<T, D> {
        &mut self.rho
    }

    /// Runs the circuit from |0…0⟩ under `noise`, keeping checkpoints, and writes `⟨O_k⟩` to `out`.
    pub fn forward<const CAP: usize>(
        &mut self,
        circuit: &Circuit<T, CAP>,
        params: &[T],
        inputs: &[T],
        noise: &NoiseModel<T>,
        observables: &[PauliString],
        out: &mut [T],
    ) -> Result<()> {
        circuit.check_run(DensityMatrix::<T, D>::QUBITS, params, inputs)?;
        noise.validate()?;
        check_observables(circuit.qubits(), observables, out)?;
        self.moments = circuit.moments();
        self.segment = self.moments.div_ceil(K).max(1);
        self.rho.reset();
        let noisy = !noise.is_noiseless();
        // With a checkpoint per moment, keep ρ right after each moment's gates: what the reverse pass reads,
        // so it rebuilds nothing. Fewer checkpoints keep ρ at segment starts.
        let every = self.segment == 1;
        for (m, range) in circuit.moment_ranges().enumerate() {
            if !every && m % self.segment == 0 {
                self.checkpoints[m / self.segment].clone_from(&self.rho);
            }
            circuit.gates_raw(&mut self.rho, range.clone(), params, inputs, None);
            if every {
                self.checkpoints[m].clone_from(&self.rho);
            }
            if noisy {
                let rho = &mut self.rho;
                circuit.for_each_noise_site(range, noise, |ch, q| rho.channel_raw(ch, q));
            }
        }
        for (o, p) in out.iter_mut().zip(observables) {
            *o = self.rho.expectation_raw(p);
        }
        Ok(())
    }

    /// Adds `∂/∂params Σ_k weights[k]·⟨O_k⟩` to `grad`, for the circuit, parameters and noise of the last
    /// [`DensityTape::forward`] (pass the same ones).
    #[allow(clippy::too_many_arguments)]
    pub fn backward<const CAP: usize>(
        &mut self,
        circuit: &Circuit<T, CAP>,
        params: &[T],
        inputs: &[T],
        noise: &NoiseModel<T>,
        observables: &[PauliString],
        weights: &[T],
        grad: &mut [T],
    ) -> Result<()> {
        self.check_reverse(circuit, params, inputs, observables, weights, grad)?;
        self.sweep(circuit, params, inputs, noise, observables, weights, |op, gen, rho, lambda| {
            let g = generator_trace(lambda, rho, gen, op.qubit_pair()).im;
            accumulate(op, g, params, inputs, grad);
        });
        Ok(())
    }

    /// The reverse pass from the adjoint `Λ = Σ_k w_k O_k`: for each moment, last to first, rebuilds ρ right after
    /// its gates, takes Λ back through its noise, calls `visit(op, generator, ρ, Λ)` for each trainable gate of
    /// the moment, and takes Λ back through its gates. Checked by the callers: the circuit of the last forward.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn sweep<const CAP: usize>(
        &mut self,
        circuit: &Circuit<T, CAP>,
        params: &[T],
        inputs: &[T],
        noise: &NoiseModel<T>,
        observables: &[PauliString],
        weights: &[T],
        mut visit: impl FnMut(&Op<T>, Generator, &DensityMatrix<T, D>, &DensityMatrix<T, D>),
    ) {
        self.lambda.set_weighted_paulis(observables, weights);
        let noisy = !noise.is_noiseless();
        let mut m = self.moments;
        for range in circuit.moment_ranges().rev() {
            m -= 1;
            // ρ right after this moment's gates: kept by the forward pass, or rebuilt from the nearest
            // checkpoint at or before it.
            let rho = if self.segment == 1 {
                &self.checkpoints[m]
            } else {
                let seg = m / self.segment;
                self.rho.clone_from(&self.checkpoints[seg]);
                for (k, r) in circuit.moment_ranges().enumerate().skip(seg * self.segment) {
                    circuit.gates_raw(&mut self.rho, r.clone(), params, inputs, None);
                    if k == m {
                        break;
                    }
                    if noisy {
                        let rho = &mut self.rho;
                        circuit.for_each_noise_site(r, noise, |ch, q| rho.channel_raw(ch, q));
                    }
                }
                &self.rho
            };
            if noisy {
                let lambda = &mut self.lambda;
                circuit.for_each_noise_site(range.clone(), noise, |ch, q| lambda.channel_adjoint_raw(ch, q));
            }
            for op in &circuit.ops()[range.clone()] {
                if let (true, Some(gen)) = (trainable(op), op.kind.generator()) {
                    visit(op, gen, rho, &self.lambda);
                }
            }
            for op in &circuit.ops()[range] {
                let u = circuit.gate_of(op, params, inputs).dagger();
                self.lambda.gate_raw(&u, op.qubit_pair());
            }
        }
    }

    /// Checks a reverse pass's arguments against the last forward.
    pub(crate) fn check_reverse<const CAP: usize>(
        &self,
        circuit: &Circuit<T, CAP>,
        params: &[T],
        inputs: &[T],
        observables: &[PauliString],
        weights: &[T],
        grad: &[T],
    ) -> Result<()> {
        circuit.check_run(DensityMatrix::<T, D>::QUBITS, params, inputs)?;
        check_observables(circuit.qubits(), observables, weights)?;
        if grad.len() < circuit.param_len() {
            return Err(Error::LengthMismatch { got: grad.len(), expected: circuit.param_len() });
        }
        if circuit.moments() != self.moments {
            return Err(Error::LengthMismatch { got: circuit.moments(), expected: self.moments });
        }
        Ok(())
    }
}

impl<T: Real, const D: usize, const K: usize> Default for DensityTape<T, D, K> {
    fn default() -> Self {
        Self::new()
    }
}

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

    /// Noiseless forward pass; writes `⟨O_k⟩`.
    pub fn forward<const CAP: usize>(
        &mut self,
        circuit: &Circuit<T, CAP>,
        params: &[T],
        inputs: &[T],
        observables: &[PauliString],
        out: &mut [T],
    ) -> Result<()> {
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
    #[allow(clippy::too_many_arguments)]
    pub fn forward_trajectory<const CAP: usize, R: rand_core::Rng + ?Sized>(
        &mut self,
        circuit: &Circuit<T, CAP>,
        params: &[T],
        inputs: &[T],
        noise: &NoiseModel<T>,
        observables: &[PauliString],
        rng: &mut R,
        out: &mut [T],
    ) -> Result<()> {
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

    /// Adds `∂/∂params Σ_k weights[k]·⟨O_k⟩` for the last forward pass to `grad`. Consumes the stored state
    /// (it is rewound to |0…0⟩): call forward again before another backward.
    pub fn backward<const CAP: usize>(
        &mut self,
        circuit: &Circuit<T, CAP>,
        params: &[T],
        inputs: &[T],
        observables: &[PauliString],
        weights: &[T],
        grad: &mut [T],
    ) -> Result<()> {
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
            adjoint_moment(circuit, range, word, None, &mut self.psi, &mut self.lambda, params, inputs, grad);
        }
        Ok(())
    }
}

/// One moment of the adjoint method, backwards: undoes the Paulis a trajectory drew after it (`word`, two bits
/// per qubit), adds the gradients of its gates, and undoes them on `ψ` and `λ` — resolving each gate, or taking
/// it from `gates` (indexed like the circuit's ops) when they were resolved before.
#[allow(clippy::too_many_arguments)]
pub(crate) fn adjoint_moment<T: Real, const D: usize, const CAP: usize>(
    circuit: &Circuit<T, CAP>,
    range: core::ops::Range<usize>,
    word: u32,
    gates: Option<&[Gate<T>]>,
    psi: &mut StateVector<T, D>,
    lambda: &mut StateVector<T, D>,
    params: &[T],
    inputs: &[T],
    grad: &mut [T],
) {
    if word != 0 {
        crate::trajectory::apply_record_word(psi, circuit.qubits(), word);
        crate::trajectory::apply_record_word(lambda, circuit.qubits(), word);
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
