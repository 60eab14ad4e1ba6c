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
//! Each lane runs exactly the arithmetic of [`FastStateTape`] (same expressions, same order, same
//! checkpoint-or-undo choice), and gradient contributions are recorded per lane and added to `grad` sample
//! by sample in the one-at-a-time order: results are bit-identical to `L` single-sample runs
//! (`core/tests/fast_equivalence.rs`), so batching changes no training run.

use super::{bit, cmul, i_power, Atom, FastStateTape, StateProgram, Step, NO_SPLIT};
use crate::error::{Error, Result};
use crate::fast::ptm;
use crate::sim::circuit::{Angle, Circuit, Op, MAX_QUBITS};
use crate::sim::complex::C;
use crate::sim::pauli::PauliString;
use crate::Real;

/// A 2×2 complex matrix per lane, entries `u00, u01, u10, u11` as (re, im).
type LaneMat<T, const L: usize> = [[[T; L]; 2]; 4];
/// A state per lane: `[re/im][amplitude][lane]`.
type Lanes<T, const D: usize, const L: usize> = [[[T; L]; D]; 2];

/// The samples' bound values: per dynamic block its matrix, per op `(cos, sin)` and the encoding's derivative,
/// each per lane, as [`StateProgram::bind`] set them.
struct Bound<T, const CAP: usize, const L: usize> {
    mats: [LaneMat<T, L>; CAP],
    cs: [[(T, T); L]; CAP],
    dfac: [[T; L]; CAP],
}

impl<T: Real, const CAP: usize, const L: usize> Bound<T, CAP, L> {
    /// A block's matrix per lane: its bound matrices, or (`splat`, filled here) its static matrix repeated.
    fn matrix<'a>(&'a self, prog: &StateProgram<T, CAP>, bi: u16, splat: &'a mut LaneMat<T, L>) -> &'a LaneMat<T, L> {
        let b = prog.block(bi);
        if b.dynamic != NO_SPLIT {
            return &self.mats[b.dynamic as usize];
        }
        for (e, x) in splat.iter_mut().zip(prog.block_matrix(b).as_flattened()) {
            *e = [[x.re; L], [x.im; L]];
        }
        splat
    }
}

/// Gradient contributions in the order a single-sample pass adds them: the op, and its value per lane.
struct Contributions<T, const CAP: usize, const L: usize> {
    ops: [u16; CAP],
    values: [[T; L]; CAP],
    len: usize,
}

impl<T: Real, const CAP: usize, const L: usize> Contributions<T, CAP, L> {
    fn push(&mut self, op: u16, g: [T; L]) -> Result<()> {
        self.slot(op)?.copy_from_slice(&g);
        Ok(())
    }

    /// The next entry (for `op`), to be filled lane by lane.
    fn slot(&mut self, op: u16) -> Result<&mut [T; L]> {
        // At most one entry per op: a program has no more trainable gates than ops.
        if self.len >= CAP {
            return Err(Error::CapacityExceeded { capacity: CAP });
        }
        self.ops[self.len] = op;
        self.len += 1;
        Ok(&mut self.values[self.len - 1])
    }
}

/// Workspace for `L` samples of the fast statevector engine: `K` state slots (as [`FastStateTape`]), the
/// samples' bound values, and their gradient contributions until they are added.
pub struct BatchStateTape<T, const D: usize, const K: usize, const CAP: usize, const L: usize> {
    slots: [Lanes<T, D, L>; K],
    psi: Lanes<T, D, L>,
    lambda: Lanes<T, D, L>,
    bound: Bound<T, CAP, L>,
    contrib: Contributions<T, CAP, L>,
    count: usize,
    observed: u32,
    executed: usize,
    stored: bool,
    is_bound: bool,
    ready: bool,
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize, const L: usize> BatchStateTape<T, D, K, CAP, L> {
    const VALID: () = assert!(K >= 1 && L >= 1, "a batch tape needs at least one slot and one lane");
    const QUBITS: usize = FastStateTape::<T, D, K>::QUBITS;

    /// An empty tape.
    pub fn new() -> Self {
        let () = Self::VALID;
        let z = T::zero();
        BatchStateTape {
            slots: [[[[z; L]; D]; 2]; K],
            psi: [[[z; L]; D]; 2],
            lambda: [[[z; L]; D]; 2],
            bound: Bound { mats: [[[[z; L]; 2]; 4]; CAP], cs: [[(T::one(), z); L]; CAP], dfac: [[z; L]; CAP] },
            contrib: Contributions { ops: [0; CAP], values: [[z; L]; CAP], len: 0 },
            count: 0,
            observed: 0,
            executed: 0,
            stored: false,
            is_bound: false,
            ready: false,
        }
    }

    /// Binds `count ≤ L` samples (`inputs` holds them one after another, `stride` values each) to `prog`, with
    /// exactly the values [`StateProgram::bind`] computes for each, lane by lane: each step over all lanes at
    /// once (the encodings, then the half-angle polynomials, then the block matrices), so independent lanes
    /// overlap instead of one sample's dependent chain of `tanh`, `sin_cos` and matrix product at a time.
    /// Unused lanes repeat the first sample, so every lane computes finite values. `prog` is left unbound.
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
        self.ready = false;
        prog.bound = false;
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
        if !prog.valid || prog.n_ops != circuit.ops().len() {
            return Err(Error::LengthMismatch { got: circuit.ops().len(), expected: prog.n_ops });
        }
        let lane = |l: usize| {
            let l = if l < count { l } else { 0 };
            &inputs[l * stride..(l + 1) * stride]
        };
        let b = &mut self.bound;
        let mut finite = true;
        for (&i, &(angle, cphase)) in prog.dynamic[..prog.n_dynamic].iter().zip(&prog.dynamic_angle) {
            let i = i as usize;
            let mut a = [T::zero(); L];
            for l in 0..L {
                (a[l], b.dfac[i][l]) = crate::fast::encoded_angle(&angle, params, lane(l));
            }
            finite &= a.iter().fold(true, |f, x| f & x.is_finite());
            if cphase {
                b.cs[i] = a.map(|x| {
                    let (s, c) = x.sin_cos();
                    (c, s)
                });
                continue;
            }
            let half = a.map(|x| x * T::of(0.5));
            // The fast path of `sin_cos` for every lane when all take it (the usual case): a loop LLVM packs.
            if half.iter().all(|x| x.abs() <= T::FRAC_PI_4()) {
                for l in 0..L {
                    let (s, c) = crate::fast::sin_cos_kernels(half[l]);
                    b.cs[i][l] = (c, s);
                }
            } else {
                for l in 0..L {
                    let (s, c) = crate::fast::sin_cos(half[l]);
                    b.cs[i][l] = (c, s);
                }
            }
        }
        if !finite {
            return Err(Error::NonFinite);
        }
        for (k, &(_, parts, simple)) in prog.dynamic_blocks[..prog.n_dynamic_blocks].iter().enumerate() {
            let mut u = [[[C::new(T::zero(), T::zero()); 2]; 2]; L];
            match simple {
                // The common block: an encoded rotation, then static gates (one axis for all lanes).
                Some((op, axis, mi)) => {
                    let m = prog.mats.as_flattened()[mi as usize];
                    let cs = &b.cs[op as usize];
                    match axis {
                        0 => u.iter_mut().zip(cs).for_each(|(u, &(c, s))| *u = super::rotate_right(&m, 0, c, s)),
                        1 => u.iter_mut().zip(cs).for_each(|(u, &(c, s))| *u = super::rotate_right(&m, 1, c, s)),
                        _ => u.iter_mut().zip(cs).for_each(|(u, &(c, s))| *u = super::rotate_right(&m, 2, c, s)),
                    }
                }
                // Anything else: the program's own product, with each lane's angles lent to it.
                None => {
                    for (l, u) in u.iter_mut().enumerate() {
                        for part in &prog.parts.as_flattened()[parts.0 as usize..parts.1 as usize] {
                            if let super::Part::Dynamic { op, .. } = *part {
                                prog.cs[op as usize] = b.cs[op as usize][l];
                            }
                        }
                        *u = prog.parts_matrix(parts);
                    }
                }
            }
            for (l, u) in u.iter().enumerate() {
                for (e, x) in b.mats[k].iter_mut().zip(u.as_flattened()) {
                    (e[0][l], e[1][l]) = (x.re, x.im);
                }
            }
        }
        self.count = count;
        self.is_bound = true;
        Ok(())
    }

    /// Runs the bound samples from |0…0⟩ and writes `⟨O_k⟩` of sample `l` to `out[l·k + k']`.
    ///
    /// `keep`: keep the states for [`BatchStateTape::backward`]. Without, the pass works in two buffers
    /// (same values), so a forward-only batch touches 2 states instead of one per step.
    pub fn forward(
        &mut self,
        prog: &StateProgram<T, CAP>,
        observables: &[PauliString],
        out: &mut [T],
        keep: bool,
    ) -> Result<()> {
        let k = observables.len();
        if !self.is_bound {
            return Err(Error::LengthMismatch { got: 0, expected: prog.n_ops });
        }
        if out.len() < self.count * k {
            return Err(Error::LengthMismatch { got: out.len(), expected: self.count * k });
        }
        let observed = FastStateTape::<T, D, K>::check_shape(prog, observables, &out[..k])?;
        self.observed = observed;
        let n = Self::QUBITS;
        let steps = &prog.steps.as_flattened()[..prog.n_steps];
        let rest = &steps[prog.initial..];
        self.executed = rest.iter().filter(|s| FastStateTape::<T, D, K>::runs(prog, **s, observed)).count();
        self.stored = keep && self.executed < K;
        // The product state of the leading blocks, lane by lane as FastStateTape::forward builds it.
        let one = C::new(T::one(), T::zero());
        let zero = C::new(T::zero(), T::zero());
        let mut cols = [[[one; L], [zero; L]]; MAX_QUBITS];
        let mut splat = [[[T::zero(); L]; 2]; 4];
        for s in &steps[..prog.initial] {
            if let Step::Block(bi) = *s {
                let q = prog.block(bi).q as usize;
                let m = self.bound.matrix(prog, bi, &mut splat);
                for l in 0..L {
                    cols[q][0][l] = C::new(m[0][0][l], m[0][1][l]);
                    cols[q][1][l] = C::new(m[2][0][l], m[2][1][l]);
                }
            }
        }
        let start = if self.stored { &mut self.slots[0] } else { &mut self.psi };
        let [re, im] = start;
        *re = [[T::zero(); L]; D];
        *im = [[T::zero(); L]; D];
        re[0] = [T::one(); L];
        let mut len = 1;
        for col in cols.iter().take(n) {
            for j in (0..len).rev() {
                for l in 0..L {
                    let (r, i) = (re[j][l], im[j][l]);
                    (re[2 * j + 1][l], im[2 * j + 1][l]) = cmul(col[1][l], r, i);
                    (re[2 * j][l], im[2 * j][l]) = cmul(col[0][l], r, i);
                }
            }
            len *= 2;
        }
        let mut j = 0;
        // Without `keep`, the state moves between `psi` and `lambda` (free until a backward pass).
        let mut in_psi = true;
        for &s in rest {
            if !FastStateTape::<T, D, K>::runs(prog, s, observed) {
                continue;
            }
            if self.stored {
                let (done, next) = self.slots.split_at_mut(j + 1);
                apply_step(&self.bound, prog, s, &done[j], &mut next[0]);
            } else if !keep {
                if in_psi {
                    apply_step(&self.bound, prog, s, &self.psi, &mut self.lambda);
                } else {
                    apply_step(&self.bound, prog, s, &self.lambda, &mut self.psi);
                }
                in_psi = !in_psi;
            } else {
                let src = self.psi;
                apply_step(&self.bound, prog, s, &src, &mut self.psi);
            }
            j += 1;
        }
        self.ready = keep;
        let state = match (self.stored, in_psi) {
            (true, _) => &self.slots[self.executed],
            (false, true) => &self.psi,
            (false, false) => &self.lambda,
        };
        for (a, p) in observables.iter().enumerate() {
            let e = expectation(state, p);
            for l in 0..self.count {
                out[l * k + a] = e[l];
            }
        }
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
        let observed = FastStateTape::<T, D, K>::check_shape(prog, observables, &weights[..k])?;
        if inputs.len() < count * stride || stride < circuit.input_len() {
            return Err(Error::LengthMismatch { got: inputs.len(), expected: count * circuit.input_len() });
        }
        if grad.len() < circuit.param_len() {
            return Err(Error::LengthMismatch { got: grad.len(), expected: circuit.param_len() });
        }
        if !self.ready || observed != self.observed || circuit.ops().len() != prog.n_ops {
            return Err(Error::NoForwardPass);
        }
        self.ready = false;
        let n = Self::QUBITS;
        // λ = Σ_k w_k P_k ψ per lane, skipping zero weights as the single-sample pass does.
        self.lambda = [[[T::zero(); L]; D]; 2];
        {
            let [pr, pi] = if self.stored { &self.slots[self.executed] } else { &self.psi };
            let [lr, li] = &mut self.lambda;
            for (a, p) in observables.iter().enumerate() {
                let (xm, zm) = p.basis_masks(n);
                let (br, bi) = i_power(p.y_count());
                let sign = crate::fast::parity_signs::<T, D>(zm);
                for l in 0..count {
                    let w = weights[l * k + a];
                    if w == T::zero() {
                        continue;
                    }
                    let base = C::new(T::of(br as f64) * w, T::of(bi as f64) * w);
                    for j in 0..D {
                        let f = base * sign[j];
                        let (r, i) = cmul(f, pr[j][l], pi[j][l]);
                        lr[j ^ xm][l] = lr[j ^ xm][l] + r;
                        li[j ^ xm][l] = li[j ^ xm][l] + i;
                    }
                }
            }
        }
        self.contrib.len = 0;
        let ops = circuit.ops();
        let steps = &prog.steps.as_flattened()[..prog.n_steps];
        let mut j = self.executed;
        for &s in steps[prog.initial..].iter().rev() {
            if !FastStateTape::<T, D, K>::runs(prog, s, observed) {
                continue;
            }
            if self.stored {
                back_step(prog, &self.bound, &mut self.contrib, s, &self.slots[j], &mut self.lambda, ops)?;
            } else {
                back_step(prog, &self.bound, &mut self.contrib, s, &self.psi, &mut self.lambda, ops)?;
                undo(prog, &self.bound, s, &mut self.psi);
            }
            j -= 1;
        }
        if self.stored {
            self.psi = self.slots[0];
        }
        for &s in steps[..prog.initial].iter().rev() {
            back_step(prog, &self.bound, &mut self.contrib, s, &self.psi, &mut self.lambda, ops)?;
            undo(prog, &self.bound, s, &mut self.psi);
        }
        // Sample by sample, in the order one sample's pass adds them.
        let c = &self.contrib;
        for l in 0..count {
            let x = &inputs[l * stride..(l + 1) * stride];
            for (v, &op) in c.values[..c.len].iter().zip(&c.ops) {
                let op = op as usize;
                crate::fast::accumulate(&ops[op], v[l], self.bound.dfac[op][l], x, grad);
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

/// `dst ← step(src)` on every lane (FastStateTape::apply_step's arithmetic).
fn apply_step<T: Real, const D: usize, const CAP: usize, const L: usize>(
    bound: &Bound<T, CAP, L>,
    prog: &StateProgram<T, CAP>,
    step: Step,
    src: &Lanes<T, D, L>,
    dst: &mut Lanes<T, D, L>,
) {
    let n = D.trailing_zeros() as usize;
    match step {
        Step::Block(bi) => {
            let mut splat = [[[T::zero(); L]; 2]; 4];
            let u = bound.matrix(prog, bi, &mut splat);
            block_apply(src, dst, bit(n, prog.block(bi).q as usize), u);
        }
        Step::Diagonal(r) => {
            let run = prog.runs[r as usize];
            if D <= 64 {
                // The CZ signs while copying, as FastStateTape::apply_step.
                for k in 0..2 {
                    for (j, (d, s)) in dst[k].iter_mut().zip(src[k].iter()).enumerate() {
                        let f = if run.2 >> j & 1 == 1 { -T::one() } else { T::one() };
                        for l in 0..L {
                            d[l] = s[l] * f;
                        }
                    }
                }
            } else {
                *dst = *src;
            }
            let [re, im] = dst;
            diagonal(prog, &bound.cs, re, im, run, false, D <= 64);
        }
        Step::Cnot(a, b) => {
            *dst = *src;
            cnot(dst, bit(n, a as usize), bit(n, b as usize));
        }
    }
}

/// `ψ ← step⁻¹ ψ` on every lane.
fn undo<T: Real, const D: usize, const CAP: usize, const L: usize>(
    prog: &StateProgram<T, CAP>,
    bound: &Bound<T, CAP, L>,
    step: Step,
    psi: &mut Lanes<T, D, L>,
) {
    let n = D.trailing_zeros() as usize;
    match step {
        Step::Block(bi) => {
            let mut splat = [[[T::zero(); L]; 2]; 4];
            let u = dagger(bound.matrix(prog, bi, &mut splat));
            let src = *psi;
            block_apply(&src, psi, bit(n, prog.block(bi).q as usize), &u);
        }
        Step::Diagonal(r) => {
            let [re, im] = psi;
            diagonal(prog, &bound.cs, re, im, prog.runs[r as usize], true, false);
        }
        Step::Cnot(a, b) => cnot(psi, bit(n, a as usize), bit(n, b as usize)),
    }
}

/// One step's gradient contributions from ψ and λ after it, then `λ ← step† λ`, on every lane
/// (FastStateTape::back_step's arithmetic, contributions recorded instead of added).
fn back_step<T: Real, const D: usize, const CAP: usize, const L: usize>(
    prog: &StateProgram<T, CAP>,
    bound: &Bound<T, CAP, L>,
    contrib: &mut Contributions<T, CAP, L>,
    step: Step,
    psi: &Lanes<T, D, L>,
    lambda: &mut Lanes<T, D, L>,
    ops: &[Op<T>],
) -> Result<()> {
    let n = D.trailing_zeros() as usize;
    match step {
        Step::Block(bi) => {
            let b = *prog.block(bi);
            let mut splat = [[[T::zero(); L]; 2]; 4];
            let v = dagger(bound.matrix(prog, bi, &mut splat));
            let w = block_backward(psi, lambda, bit(n, b.q as usize), &v, b.trainable);
            if !b.trainable {
                return Ok(());
            }
            for gr in &prog.grads[b.grads.0 as usize..b.grads.1 as usize] {
                contrib
                    .push(gr.op, core::array::from_fn(|l| gr.v[0] * w[0][l] + gr.v[1] * w[1][l] + gr.v[2] * w[2][l]))?;
            }
            if b.split == NO_SPLIT {
                return Ok(());
            }
            // The walk before the block's last encoded rotation turns by each lane's angles: one walk per
            // lane, each filling its lane of the same entries.
            let atoms = &prog.atoms.as_flattened()[b.atoms.0 as usize..b.atoms.1 as usize];
            let split = b.split as usize;
            let first = contrib.len;
            for l in 0..L {
                contrib.len = first;
                let mut cur = prog.rots[b.tail as usize];
                for (t, atom) in atoms[..=split].iter().enumerate().rev() {
                    match *atom {
                        Atom::Static(_, ri) => cur = ptm::mul(&cur, &prog.rots[ri as usize]),
                        Atom::Gate { op, axis, dynamic, c, s } => {
                            let (c, s) = if dynamic { bound.cs[op as usize][l] } else { (c, s) };
                            let a = axis as usize;
                            if t != split {
                                contrib.slot(op)?[l] = cur[0][a] * w[0][l] + cur[1][a] * w[1][l] + cur[2][a] * w[2][l];
                            }
                            ptm::rotate_columns(&mut cur, a, c * c - s * s, T::of(2.0) * s * c);
                        }
                    }
                }
            }
        }
        Step::Diagonal(r) => {
            let run = prog.runs[r as usize];
            let [pr, pi] = psi;
            for g in &prog.diags[run.0 as usize..run.1 as usize] {
                let Some(op) = g.cphase else { continue };
                if matches!(ops[op as usize].angle, Angle::Fixed(_)) {
                    continue;
                }
                let mm = bit(n, g.a as usize) | bit(n, g.b as usize);
                let mut acc = [T::zero(); L];
                for j in 0..D {
                    if j & mm == mm {
                        for l in 0..L {
                            acc[l] = acc[l] + (lambda[0][j][l] * pi[j][l] - lambda[1][j][l] * pr[j][l]);
                        }
                    }
                }
                contrib.push(op, acc.map(|a| T::of(-2.0) * a))?;
            }
            let [lr, li] = lambda;
            diagonal(prog, &bound.cs, lr, li, run, true, false);
        }
        Step::Cnot(a, b) => cnot(lambda, bit(n, a as usize), bit(n, b as usize)),
    }
    Ok(())
}

/// `U†` per lane: `[[conj u00, conj u10], [conj u01, conj u11]]` (crate::sim::complex::mat2_dagger's values).
fn dagger<T: Real, const L: usize>(u: &LaneMat<T, L>) -> LaneMat<T, L> {
    let conj = |e: [[T; L]; 2]| [e[0], e[1].map(|x| -x)];
    [conj(u[0]), conj(u[2]), conj(u[1]), conj(u[3])]
}

/// `dst ← U·src` on qubit bit `m`, lane by lane.
fn block_apply<T: Real, const D: usize, const L: usize>(
    src: &Lanes<T, D, L>,
    dst: &mut Lanes<T, D, L>,
    m: usize,
    u: &LaneMat<T, L>,
) {
    let [[u00r, u00i], [u01r, u01i], [u10r, u10i], [u11r, u11i]] = u;
    let [sr, si] = src;
    let [dr, di] = dst;
    for base in (0..D).step_by(2 * m) {
        for j in base..base + m {
            let (ar, ai, br, bi) = (&sr[j], &si[j], &sr[j + m], &si[j + m]);
            let (x_r, x_i) = (&mut dr[j], &mut di[j]);
            for l in 0..L {
                x_r[l] = u00r[l] * ar[l] - u00i[l] * ai[l] + u01r[l] * br[l] - u01i[l] * bi[l];
                x_i[l] = u00r[l] * ai[l] + u00i[l] * ar[l] + u01r[l] * bi[l] + u01i[l] * br[l];
            }
            let (y_r, y_i) = (&mut dr[j + m], &mut di[j + m]);
            for l in 0..L {
                y_r[l] = u10r[l] * ar[l] - u10i[l] * ai[l] + u11r[l] * br[l] - u11i[l] * bi[l];
                y_i[l] = u10r[l] * ai[l] + u10i[l] * ar[l] + u11r[l] * bi[l] + u11i[l] * br[l];
            }
        }
    }
}

/// `ω_j = Im Σ_pairs ⟨λ|σ_j|ψ⟩` per lane (two alternating partial sums, as the single-sample kernel), then
/// `λ ← v·λ` with `v = U†` given.
fn block_backward<T: Real, const D: usize, const L: usize>(
    psi: &Lanes<T, D, L>,
    lambda: &mut Lanes<T, D, L>,
    m: usize,
    v: &LaneMat<T, L>,
    want: bool,
) -> [[T; L]; 3] {
    let [[v00r, v00i], [v01r, v01i], [v10r, v10i], [v11r, v11i]] = v;
    let z = [T::zero(); L];
    let (mut wx, mut wy, mut wz) = ([z; 2], [z; 2], [z; 2]);
    let mut alt = 0;
    let [pr, pi] = psi;
    let [lr, li] = lambda;
    for base in (0..D).step_by(2 * m) {
        for j in base..base + m {
            let (ar, ai, br, bi) = (&pr[j], &pi[j], &pr[j + m], &pi[j + m]);
            let (cr, ci, dr, di) = (lr[j], li[j], lr[j + m], li[j + m]);
            if want {
                for l in 0..L {
                    let (s01r, s01i) = (ar[l] * dr[l] + ai[l] * di[l], ai[l] * dr[l] - ar[l] * di[l]);
                    let (s10r, s10i) = (br[l] * cr[l] + bi[l] * ci[l], bi[l] * cr[l] - br[l] * ci[l]);
                    let s00i = ai[l] * cr[l] - ar[l] * ci[l];
                    let s11i = bi[l] * dr[l] - br[l] * di[l];
                    wx[alt][l] = wx[alt][l] + (s01i + s10i);
                    wy[alt][l] = wy[alt][l] + (s01r - s10r);
                    wz[alt][l] = wz[alt][l] + (s00i - s11i);
                }
                alt ^= 1;
            }
            for l in 0..L {
                lr[j][l] = v00r[l] * cr[l] - v00i[l] * ci[l] + v01r[l] * dr[l] - v01i[l] * di[l];
                li[j][l] = v00r[l] * ci[l] + v00i[l] * cr[l] + v01r[l] * di[l] + v01i[l] * dr[l];
                lr[j + m][l] = v10r[l] * cr[l] - v10i[l] * ci[l] + v11r[l] * dr[l] - v11i[l] * di[l];
                li[j + m][l] = v10r[l] * ci[l] + v10i[l] * cr[l] + v11r[l] * di[l] + v11i[l] * dr[l];
            }
        }
    }
    let sum = |w: [[T; L]; 2]| core::array::from_fn(|l| w[0][l] + w[1][l]);
    [sum(wx), sum(wy), sum(wz)]
}

/// A run of diagonal gates per lane (`inverse`: their inverse), as the single-sample `diagonal`; `signed`:
/// the CZ signs are already applied (FastStateTape's `diagonal_phases`).
fn diagonal<T: Real, const D: usize, const CAP: usize, const L: usize>(
    prog: &StateProgram<T, CAP>,
    cs: &[[(T, T); L]; CAP],
    re: &mut [[T; L]; D],
    im: &mut [[T; L]; D],
    run: (u16, u16, u64),
    inverse: bool,
    signed: bool,
) {
    let n = D.trailing_zeros() as usize;
    let masked = D <= 64;
    if masked && !signed {
        let mask = run.2;
        for (j, (r, i)) in re.iter_mut().zip(im.iter_mut()).enumerate() {
            let f = if mask >> j & 1 == 1 { -T::one() } else { T::one() };
            for l in 0..L {
                r[l] = r[l] * f;
                i[l] = i[l] * f;
            }
        }
    }
    for g in &prog.diags[run.0 as usize..run.1 as usize] {
        let ph: [C<T>; L] = match g.cphase {
            Some(op) => cs[op as usize].map(|(c, s)| C::new(c, if inverse { -s } else { s })),
            None if masked => continue,
            None => [C::new(-T::one(), T::zero()); L],
        };
        let m = bit(n, g.a as usize) | bit(n, g.b as usize);
        for (j, (r, i)) in re.iter_mut().zip(im.iter_mut()).enumerate() {
            if j & m == m {
                for l in 0..L {
                    (r[l], i[l]) = cmul(ph[l], r[l], i[l]);
                }
            }
        }
    }
}

/// CNOT on every lane: whole rows of lanes swap.
fn cnot<T: Copy, const D: usize, const L: usize>(v: &mut Lanes<T, D, L>, cm: usize, tm: usize) {
    for part in v.iter_mut() {
        for j in 0..D {
            if j & cm != 0 && j & tm == 0 {
                part.swap(j, j | tm);
            }
        }
    }
}

/// `⟨ψ_l|P|ψ_l⟩` per lane (the single-sample `expectation`'s sums, in its order).
fn expectation<T: Real, const D: usize, const L: usize>(psi: &Lanes<T, D, L>, p: &PauliString) -> [T; L] {
    let [re, im] = psi;
    let (xm, zm) = p.basis_masks(D.trailing_zeros() as usize);
    let (br, bi) = i_power(p.y_count());
    let sign = crate::fast::parity_signs::<T, D>(zm);
    let (mut ar, mut ai) = ([T::zero(); L], [T::zero(); L]);
    for j in 0..D {
        let k = j ^ xm;
        for l in 0..L {
            ar[l] = ar[l] + (re[k][l] * re[j][l] + im[k][l] * im[j][l]) * sign[j];
            ai[l] = ai[l] + (re[k][l] * im[j][l] - im[k][l] * re[j][l]) * sign[j];
        }
    }
    core::array::from_fn(|l| T::of(br as f64) * ar[l] - T::of(bi as f64) * ai[l])
}
