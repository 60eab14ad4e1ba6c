//! The reverse-mode tape of a noisy circuit on a density matrix, and its parameter-shift sweep.

use crate::error::{Error, Result};
use crate::grad::{accumulate, check_observables, generator_trace, trainable};
use crate::sim::circuit::Op;
use crate::sim::complex::{zero, C};
use crate::sim::density_matrix::DensityMatrix;
use crate::sim::gate::Generator;
use crate::sim::pauli::PauliString;
use crate::sim::problem::Problem;
use crate::sim::state::{bit, QuantumState};
use crate::Real;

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

    /// Runs the circuit from |0…0⟩ under the problem's noise, keeping checkpoints, and writes `⟨O_k⟩` to `out`.
    pub fn forward<const CAP: usize>(&mut self, problem: &Problem<'_, T, CAP>, out: &mut [T]) -> Result<()> {
        let Problem { circuit, params, inputs, ref noise, observables } = *problem;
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

    /// Adds `∂/∂params Σ_k weights[k]·⟨O_k⟩` to `grad`, for the problem of the last [`DensityTape::forward`]
    /// (pass the same one).
    pub fn backward<const CAP: usize>(
        &mut self,
        problem: &Problem<'_, T, CAP>,
        weights: &[T],
        grad: &mut [T],
    ) -> Result<()> {
        self.check_reverse(problem, weights, grad)?;
        let (params, inputs) = (problem.params, problem.inputs);
        self.sweep(problem, weights, |op, gen, rho, lambda| {
            let g = generator_trace(lambda, rho, gen, op.qubit_pair()).im;
            accumulate(op, g, params, inputs, grad);
        });
        Ok(())
    }

    /// The reverse pass from the adjoint `Λ = Σ_k w_k O_k`: for each moment, last to first, rebuilds ρ right after
    /// its gates, takes Λ back through its noise, calls `visit(op, generator, ρ, Λ)` for each trainable gate of
    /// the moment, and takes Λ back through its gates. Checked by the callers: the circuit of the last forward.
    pub(crate) fn sweep<const CAP: usize>(
        &mut self,
        problem: &Problem<'_, T, CAP>,
        weights: &[T],
        mut visit: impl FnMut(&Op<T>, Generator, &DensityMatrix<T, D>, &DensityMatrix<T, D>),
    ) {
        let Problem { circuit, params, inputs, ref noise, observables } = *problem;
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
                circuit.for_each_noise_site_rev(range.clone(), noise, |ch, q| lambda.channel_adjoint_raw(ch, q));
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
        problem: &Problem<'_, T, CAP>,
        weights: &[T],
        grad: &[T],
    ) -> Result<()> {
        let Problem { circuit, params, inputs, observables, .. } = *problem;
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

// Parameter-shift values of every gate from one reverse sweep, for shot-based gradients.
//
//
// Hardware gradients come from the shift rule: `∂⟨O⟩/∂θ = ½(⟨O⟩(θ + π/2) − ⟨O⟩(θ − π/2))`, each shifted
// expectation estimated from shots. Simulating that gate by gate costs two noisy runs per gate; but the two
// values follow from the state ρ and the Heisenberg-picture observable Λ at the gate, which the reverse pass
// of [`DensityTape`] has anyway. For a rotation `exp(−iθG/2)` with a Pauli generator `G`, shifting by
// `±π/2` maps ρ (taken after the gate) to `½(ρ + GρG) ± ½i(ρG − Gρ)`, so
//
// `⟨O⟩(θ ± π/2) = ½(⟨O⟩ + Tr ΛGρG) ± Im Tr ΛGρ`;
//
// a CPhase is diagonal and shifted directly. Gates of one moment act on distinct qubits, so shifting one
// commutes with the others. The values are exact (to rounding) and their shot estimates have the
// distribution gate-by-gate parameter shift gives them.

impl<T: Real, const D: usize, const K: usize> DensityTape<T, D, K> {
    /// Adds the parameter-shift gradient of `Σ_k weights[k]·⟨O_k⟩` to `grad` for the problem of the last
    /// [`DensityTape::forward`] (pass the same one; its observables may be any of those). Each gate's two
    /// shifted expectations of `O_k` pass through `estimate(O_k, value)` — the identity gives the exact gradient,
    /// a shot draw the hardware-faithful one — and `½·weights[k]·(est₊ − est₋)` joins that gate's parameter, as
    /// in [`crate::grad::parameter_shift_density`]. Costs one reverse pass per observable (in their order)
    /// instead of two runs per gate.
    pub fn shift_gradient<const CAP: usize>(
        &mut self,
        problem: &Problem<'_, T, CAP>,
        weights: &[T],
        grad: &mut [T],
        mut estimate: impl FnMut(&PauliString, T) -> T,
    ) -> Result<()> {
        check_observables(problem.circuit.qubits(), problem.observables, weights)?;
        for (observable, &weight) in problem.observables.iter().zip(weights) {
            let one = problem.with_observables(core::slice::from_ref(observable));
            self.shift_gradient_of(&one, weight, grad, |x| estimate(observable, x))?;
        }
        Ok(())
    }

    /// [`DensityTape::shift_gradient`] of one observable, the problem's only one.
    fn shift_gradient_of<const CAP: usize>(
        &mut self,
        problem: &Problem<'_, T, CAP>,
        weight: T,
        grad: &mut [T],
        mut estimate: impl FnMut(T) -> T,
    ) -> Result<()> {
        let one = [T::one()];
        self.check_reverse(problem, &one, grad)?;
        let (params, inputs) = (problem.params, problem.inputs);
        // ⟨O⟩ = Tr Λρ at every cut of the circuit: read it at the first gate visited.
        let mut value = None;
        self.sweep(problem, &one, |op, gen, rho, lambda| {
            let e = *value.get_or_insert_with(|| lambda.trace_product(rho).re);
            let q = op.qubit_pair();
            let (plus, minus) = match gen {
                Generator::MinusTwoP11 => {
                    let mm = bit(DensityMatrix::<T, D>::QUBITS, q[0]) | bit(DensityMatrix::<T, D>::QUBITS, q[1]);
                    (diagonal_shift_trace(lambda, rho, mm, false), diagonal_shift_trace(lambda, rho, mm, true))
                }
                _ => {
                    let mean = (e + sandwich_trace(lambda, rho, gen, q[0])) * T::of(0.5);
                    let g = generator_trace(lambda, rho, gen, q).im;
                    (mean + g, mean - g)
                }
            };
            // The shift rule of every generator here: s = π/2, c = ½.
            let d = (estimate(plus) - estimate(minus)) * T::of(0.5) * weight;
            accumulate(op, d, params, inputs, grad);
        });
        Ok(())
    }
}

/// `Tr ΛGρG` for a single-qubit Pauli `G` on qubit `q`: `(XρX)_ji = ρ_{j⊕m, i⊕m}`, `(YρY)_ji = (−1)^{j_q + i_q}
/// ρ_{j⊕m, i⊕m}`, `(ZρZ)_ji = (−1)^{j_q + i_q} ρ_ji`.
fn sandwich_trace<T: Real, const D: usize>(
    lambda: &DensityMatrix<T, D>,
    rho: &DensityMatrix<T, D>,
    gen: Generator,
    q: usize,
) -> T {
    let m = bit(DensityMatrix::<T, D>::QUBITS, q);
    let flip = if matches!(gen, Generator::Z) { 0 } else { m };
    let signed = !matches!(gen, Generator::X);
    let mut acc = T::zero();
    for (i, lrow) in lambda.m.iter().enumerate() {
        for (j, l) in lrow.iter().enumerate() {
            let v = (*l * rho.m[j ^ flip][i ^ flip]).re;
            acc = if signed && ((i ^ j) & m != 0) { acc - v } else { acc + v };
        }
    }
    acc
}

/// `Tr Λ UρU†` for the diagonal `U = exp(±iπ/2·P₁₁)` on the qubits of `mm` (`minus` picks −): a CPhase's extra
/// shift, applied to ρ taken after the gate.
fn diagonal_shift_trace<T: Real, const D: usize>(
    lambda: &DensityMatrix<T, D>,
    rho: &DensityMatrix<T, D>,
    mm: usize,
    minus: bool,
) -> T {
    let i_unit = if minus { C::new(T::zero(), -T::one()) } else { C::new(T::zero(), T::one()) };
    let u = |j: usize| if j & mm == mm { i_unit } else { C::new(T::one(), T::zero()) };
    let mut acc: C<T> = zero();
    for (i, lrow) in lambda.m.iter().enumerate() {
        for (j, l) in lrow.iter().enumerate() {
            // (UρU†)_ji = u_j ρ_ji conj(u_i).
            acc = acc + *l * u(j) * rho.m[j][i] * u(i).conj();
        }
    }
    acc.re
}
