//! The noisy (Pauli-basis) engine for up to `L` samples at once: one program (one parameter vector and noise
//! model), `L` bound samples, the coefficients stored with the sample as the innermost index
//! (`c[x][z][lane]`).
//!
//! Why: a DQN update evaluates one parameter vector on a batch of observations. One sample at a time, every
//! step's pass over the `D²` coefficients is short and its set-up (masks, a block's map, a two-qubit step's
//! folded factors) is paid per sample; across lanes every kernel line is the same operation on `L`
//! independent values, which LLVM packs, and the set-up is paid once per batch.
//!
//! Bit-identical to `L` single-sample runs by construction: the state kernels are [`super`]'s own, written
//! once over [`Arith`] (for one sample `T`, here [`Lanes`]), with a compiled program's constants lifted to
//! every lane; binding and the per-block gradient formulas (3×3 algebra per trainable gate) are the
//! single-sample functions run lane by lane on that lane's bound values; and the gradient contributions are
//! added to `grad` sample by sample in the order one sample's reverse pass adds them
//! (`core/tests/fast_equivalence.rs` checks the bits, under depolarizing and hardware-like noise).

use super::{
    block_backward_general, block_backward_rotation, block_forward, block_transpose, clifford, cphase, scale2,
    scale_pair, zrot_trace, Block, PauliProgram, PauliTape, Sink, Step, TwoKind, NO_SPLIT,
};
use crate::error::{Error, Result};
use crate::fast::lanes::Lanes;
use crate::fast::ptm::{self, Affine, Mat3};
use crate::sim::circuit::{Angle, Circuit};
use crate::sim::pauli::PauliString;
use crate::sim::state::{bit, qubits_of};
use crate::Real;

/// The Pauli coefficients of `L` samples.
type State<T, const D: usize, const L: usize> = [[Lanes<T, L>; D]; D];

/// A dynamic block's map in every lane, and which lanes' maps are unital (the single-sample pass leaves a
/// unital map's translation out, so a lane takes the form its own sample would).
#[derive(Clone, Copy)]
struct LaneMap<T, const L: usize> {
    m: Mat3<Lanes<T, L>>,
    t: [Lanes<T, L>; 3],
    unital: [bool; L],
}

impl<T: Real, const L: usize> LaneMap<T, L> {
    /// Lane `l`'s map.
    fn lane(&self, l: usize) -> Affine<T> {
        Affine { m: self.m.map(|r| r.map(|x| x.0[l])), t: self.t.map(|x| x.0[l]) }
    }
}

/// A static map in every lane.
fn lift<T: Real, const L: usize>(a: &Affine<T>) -> (Mat3<Lanes<T, L>>, [Lanes<T, L>; 3]) {
    (a.m.map(|r| r.map(Lanes::splat)), a.t.map(Lanes::splat))
}

/// What binding resolves per lane: the single-sample values ([`PauliProgram::bind`]'s `cs`, `dfac`), and per
/// dynamic block (by its slot) the lanes' maps.
struct LaneBinding<T, const CAP: usize, const L: usize> {
    cs: [[(T, T); CAP]; L],
    dfac: [[T; CAP]; L],
    maps: [LaneMap<T, L>; CAP],
}

/// Gradient contributions in the order a single-sample pass adds them: the op, and its value per lane.
struct Contributions<T, const CAP: usize, const L: usize> {
    ops: [u16; CAP],
    values: [Lanes<T, L>; CAP],
    len: usize,
    /// More contributions than a program has ops: not a valid program (reported, never indexed past).
    overflow: bool,
}

impl<T: Real, const CAP: usize, const L: usize> Contributions<T, CAP, L> {
    /// The sink of lane `l` for one step's formulas, writing from `self.len` on.
    fn lane(&mut self, l: usize) -> LaneSink<'_, T, CAP, L> {
        let at = self.len;
        LaneSink { contrib: self, lane: l, at }
    }

    /// Adds one value for every lane.
    fn push(&mut self, op: u16, g: Lanes<T, L>) {
        if self.len >= CAP {
            self.overflow = true;
            return;
        }
        (self.ops[self.len], self.values[self.len]) = (op, g);
        self.len += 1;
    }
}

/// Lane `lane`'s contributions of one step, from position `at` on (every lane of a step adds the same ops).
struct LaneSink<'a, T, const CAP: usize, const L: usize> {
    contrib: &'a mut Contributions<T, CAP, L>,
    lane: usize,
    at: usize,
}

impl<T: Real, const CAP: usize, const L: usize> Sink<T> for LaneSink<'_, T, CAP, L> {
    #[inline]
    fn add(&mut self, op: u16, g: T) {
        if self.at >= CAP {
            self.contrib.overflow = true;
            return;
        }
        self.contrib.ops[self.at] = op;
        self.contrib.values[self.at].0[self.lane] = g;
        self.at += 1;
    }
}

/// Workspace for `L` samples of the Pauli-basis engine: the state and adjoint of every lane (`2·L·D²` reals),
/// the samples' bound values, and their gradient contributions until they are added.
///
/// Checkpoints live in the single-sample [`PauliTape`]'s `K` slots, one lane per slot (`K / L` batch
/// checkpoints, recomputed between as there): a batch then costs `2·L·D²` reals more than one sample instead
/// of `(K + 2)·L·D²`, which matters where `D²` is large (a 10-qubit tape is megabytes per state). A tape with
/// fewer than `L` checkpoints has none for a batch, and refuses it.
pub struct BatchPauliTape<T, const D: usize, const K: usize, const CAP: usize, const L: usize> {
    c: State<T, D, L>,
    lambda: State<T, D, L>,
    /// The step each batch checkpoint was taken before (during a reverse pass, also the states a segment's
    /// re-walk keeps in the slots of segments already done).
    checkpoint_step: [usize; K],
    segment: usize,
    /// The segment whose states the reverse pass has recomputed and kept (`usize::MAX`: none yet).
    walked: usize,
    steps: usize,
    values: LaneBinding<T, CAP, L>,
    contrib: Contributions<T, CAP, L>,
    count: usize,
    is_bound: bool,
    ready: bool,
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize, const L: usize> BatchPauliTape<T, D, K, CAP, L> {
    const VALID: () = assert!(L >= 1, "a batch Pauli tape needs a lane");
    /// Number of qubits.
    pub const QUBITS: usize = qubits_of(D);

    /// Batch checkpoints a single-sample tape's `K` slots hold.
    pub const CHECKPOINTS: usize = K / L;

    /// An empty tape. Place large ones in a `Box` or a static.
    pub fn new() -> Self {
        let () = Self::VALID;
        let z = Lanes::splat(T::zero());
        let map = LaneMap { m: [[z; 3]; 3], t: [z; 3], unital: [true; L] };
        BatchPauliTape {
            c: [[z; D]; D],
            lambda: [[z; D]; D],
            checkpoint_step: [0; K],
            segment: 1,
            walked: usize::MAX,
            steps: 0,
            values: LaneBinding {
                cs: [[(T::one(), T::zero()); CAP]; L],
                dfac: [[T::zero(); CAP]; L],
                maps: [map; CAP],
            },
            contrib: Contributions { ops: [0; CAP], values: [z; CAP], len: 0, overflow: false },
            count: 0,
            is_bound: false,
            ready: false,
        }
    }

    /// Binds `count ≤ L` samples (`inputs` holds them one after another, `stride` values each) to `prog`, with
    /// exactly the values [`PauliProgram::bind`] computes for each. Unused lanes repeat the first sample, so
    /// every lane computes finite values. `prog`'s own single-sample binding is left as it was.
    pub fn bind(
        &mut self,
        prog: &PauliProgram<T, CAP>,
        circuit: &Circuit<T, CAP>,
        params: &[T],
        inputs: &[T],
        stride: usize,
        count: usize,
    ) -> Result<()> {
        self.is_bound = false;
        self.ready = false;
        if count == 0 || count > L {
            return Err(Error::LengthMismatch { got: count, expected: L });
        }
        let ni = circuit.input_len();
        if stride < ni || inputs.len() < count * stride {
            return Err(Error::LengthMismatch { got: inputs.len(), expected: count * ni });
        }
        for l in 0..count {
            crate::fast::check_sample(circuit, params, &inputs[l * stride..(l + 1) * stride])?;
        }
        if !prog.valid || prog.n_ops != circuit.ops().len() {
            return Err(Error::LengthMismatch { got: circuit.ops().len(), expected: prog.n_ops });
        }
        let dynamic = &prog.dynamic[..prog.n_dynamic];
        for l in 0..L {
            let s = if l < count { l } else { 0 };
            let x = &inputs[s * stride..(s + 1) * stride];
            let v = &mut self.values;
            PauliProgram::bind_values(dynamic, circuit, params, x, &mut v.cs[l], &mut v.dfac[l])?;
        }
        for k in 0..prog.n_dynamic_blocks {
            let b = prog.blocks.as_flattened()[prog.dynamic_blocks[k] as usize];
            let map = &mut self.values.maps[b.slot as usize];
            for l in 0..L {
                let a = prog.parts_map(&b, &self.values.cs[l]);
                for (i, row) in a.m.iter().enumerate() {
                    for (j, &x) in row.iter().enumerate() {
                        map.m[i][j].0[l] = x;
                    }
                }
                for (i, &x) in a.t.iter().enumerate() {
                    map.t[i].0[l] = x;
                }
                map.unital[l] = a.is_unital();
            }
        }
        self.count = count;
        self.is_bound = true;
        Ok(())
    }

    fn check(&self, prog: &PauliProgram<T, CAP>, observables: &[PauliString], out: &[T]) -> Result<()> {
        if !self.is_bound {
            return Err(Error::LengthMismatch { got: 0, expected: prog.n_ops });
        }
        if prog.n != Self::QUBITS {
            return Err(Error::LengthMismatch { got: Self::QUBITS, expected: prog.n });
        }
        let k = observables.len();
        if out.len() < self.count * k {
            return Err(Error::LengthMismatch { got: out.len(), expected: self.count * k });
        }
        for o in observables {
            if o.min_qubits() > prog.n {
                return Err(Error::QubitOutOfRange { qubit: o.min_qubits() - 1, qubits: prog.n });
            }
        }
        Ok(())
    }

    /// Lane `l`'s map of block `b` (its bound map when dynamic, the compiled one otherwise).
    fn map_of(&self, prog: &PauliProgram<T, CAP>, b: &Block, l: usize) -> Affine<T> {
        if b.dynamic {
            self.values.maps[b.slot as usize].lane(l)
        } else {
            *prog.block_map(b)
        }
    }

    /// One step forward on every lane ([`super::PauliTape`]'s `apply_step`).
    fn apply_step(prog: &PauliProgram<T, CAP>, values: &LaneBinding<T, CAP, L>, c: &mut State<T, D, L>, step: Step) {
        let n = Self::QUBITS;
        match step {
            Step::Block(bi) => {
                let b = prog.block(bi);
                let m = bit(n, b.q as usize);
                if b.dynamic {
                    let map = &values.maps[b.slot as usize];
                    if map.unital.iter().all(|&u| u) {
                        block_forward::<T, _, D>(c, m, &map.m, None);
                    } else if map.unital.iter().all(|&u| !u) {
                        block_forward::<T, _, D>(c, m, &map.m, Some(&map.t));
                    } else {
                        // Lanes disagree on the form: each takes its own (the single-sample choice).
                        let mut u = *c;
                        block_forward::<T, _, D>(&mut u, m, &map.m, None);
                        block_forward::<T, _, D>(c, m, &map.m, Some(&map.t));
                        for (row, urow) in c.iter_mut().zip(&u) {
                            for (e, ue) in row.iter_mut().zip(urow) {
                                for l in 0..L {
                                    if map.unital[l] {
                                        e.0[l] = ue.0[l];
                                    }
                                }
                            }
                        }
                    }
                } else {
                    let a = prog.block_map(b);
                    let (am, at) = lift::<T, L>(a);
                    block_forward::<T, _, D>(c, m, &am, (!a.is_unital()).then_some(&at));
                }
            }
            Step::Two(ti) => {
                let two = &prog.twos[ti as usize];
                let (ma, mb) = (bit(n, two.a as usize), bit(n, two.b as usize));
                match two.kind {
                    TwoKind::CPhase { op } => {
                        let (co, si) = cphase_lanes(values, op);
                        scale2::<T, _, D>(c, ma, mb, two.pre[0], two.pre[1]);
                        cphase::<T, _, D>(c, ma, mb, co, si);
                        scale_pair::<T, _, D>(c, ma | mb, two.post);
                    }
                    _ => clifford::<T, _, D>(c, &prog.twos, ti as usize, false),
                }
            }
        }
    }

    /// Runs the bound samples from |0…0⟩ and writes `⟨O_k⟩` of sample `l` to `out[l·k + k']`; `keep`: keep
    /// checkpoints in `store` (whose single-sample state it overwrites) for [`BatchPauliTape::backward`].
    /// Without `keep` (a DQN update's target forwards) the checkpoints are not written: nothing would read them,
    /// and copying them out of the lanes was 3–8 % of a batched noisy DQN update (`--bench noisy -- batched`).
    pub fn forward(
        &mut self,
        prog: &PauliProgram<T, CAP>,
        store: &mut PauliTape<T, D, K>,
        observables: &[PauliString],
        out: &mut [T],
        keep: bool,
    ) -> Result<()> {
        self.ready = false;
        self.check(prog, observables, out)?;
        if Self::CHECKPOINTS == 0 {
            return Err(Error::CapacityExceeded { capacity: K });
        }
        let steps = &prog.steps.as_flattened()[..prog.n_steps];
        self.steps = steps.len();
        // The single tape's record no longer describes its slots.
        store.steps = usize::MAX;
        let needed = steps.iter().filter(|s| prog.needs_state(**s)).count();
        self.segment = needed.div_ceil(Self::CHECKPOINTS).max(1);
        let (z, o) = (Lanes::splat(T::zero()), Lanes::splat(T::one()));
        self.c = [[z; D]; D];
        self.c[0] = [o; D];
        let mut j = 0;
        for (i, &step) in steps.iter().enumerate() {
            if keep && prog.needs_state(step) {
                if j % self.segment == 0 {
                    Self::scatter(&self.c, store, j / self.segment);
                    self.checkpoint_step[j / self.segment] = i;
                }
                j += 1;
            }
            Self::apply_step(prog, &self.values, &mut self.c, step);
        }
        let (n, k) = (Self::QUBITS, observables.len());
        for (kk, p) in observables.iter().enumerate() {
            let (xm, zm) = p.basis_masks(n);
            let e = self.c[xm][zm] * Lanes::splat(PauliTape::<T, D, K>::scale_of(prog, p));
            for l in 0..self.count {
                out[l * k + kk] = e.0[l];
            }
        }
        self.ready = keep;
        Ok(())
    }

    /// Adds `Σ_l ∂/∂params Σ_k weights[l·k + k']·⟨O_k⟩(sample l)` to `grad` for the last
    /// [`BatchPauliTape::forward`] (the samples of the last [`BatchPauliTape::bind`], `inputs` and `stride` as
    /// there), sample by sample in order.
    #[allow(clippy::too_many_arguments)]
    pub fn backward(
        &mut self,
        prog: &PauliProgram<T, CAP>,
        store: &mut PauliTape<T, D, K>,
        circuit: &Circuit<T, CAP>,
        inputs: &[T],
        stride: usize,
        observables: &[PauliString],
        weights: &[T],
        grad: &mut [T],
    ) -> Result<()> {
        self.check(prog, observables, weights)?;
        let count = self.count;
        if inputs.len() < count * stride || stride < circuit.input_len() {
            return Err(Error::LengthMismatch { got: inputs.len(), expected: count * circuit.input_len() });
        }
        if grad.len() < circuit.param_len() {
            return Err(Error::LengthMismatch { got: grad.len(), expected: circuit.param_len() });
        }
        if !self.ready || prog.n_steps != self.steps || circuit.ops().len() != prog.n_ops {
            return Err(Error::NoForwardPass);
        }
        self.seed_adjoint(prog, observables, weights);
        self.walked = usize::MAX;
        self.contrib.len = 0;
        self.contrib.overflow = false;
        let steps = &prog.steps.as_flattened()[..prog.n_steps];
        let ops = circuit.ops();
        let mut j = steps.iter().filter(|s| prog.needs_state(**s)).count();
        for i in (0..steps.len()).rev() {
            let step = steps[i];
            if prog.needs_state(step) {
                j -= 1;
                self.restore_state(prog, store, steps, i, j);
            }
            match step {
                Step::Block(bi) => self.block_step_backward(prog, prog.block(bi)),
                Step::Two(ti) => {
                    let two = &prog.twos[ti as usize];
                    let n = Self::QUBITS;
                    let (ma, mb) = (bit(n, two.a as usize), bit(n, two.b as usize));
                    match two.kind {
                        TwoKind::CPhase { op } => {
                            // `cphase_step_backward` on every lane.
                            let (co, si) = cphase_lanes(&self.values, op);
                            let (c, lambda) = (&mut self.c, &mut self.lambda);
                            scale2::<T, _, D>(c, ma, mb, two.pre[0], two.pre[1]);
                            scale_pair::<T, _, D>(lambda, ma | mb, two.post);
                            cphase::<T, _, D>(lambda, ma, mb, co, -si);
                            if !matches!(ops[op as usize].angle, Angle::Fixed(_)) {
                                let half = Lanes::splat(T::of(0.5));
                                let g = half * zrot_trace::<T, _, D>(c, lambda, ma)
                                    + half * zrot_trace::<T, _, D>(c, lambda, mb)
                                    - half * zrot_trace::<T, _, D>(c, lambda, ma | mb);
                                self.contrib.push(op, g);
                            }
                            scale2::<T, _, D>(lambda, ma, mb, two.pre[0], two.pre[1]);
                        }
                        _ => clifford::<T, _, D>(&mut self.lambda, &prog.twos, ti as usize, true),
                    }
                }
            }
        }
        self.ready = false;
        if self.contrib.overflow {
            return Err(Error::CapacityExceeded { capacity: CAP });
        }
        // Sample by sample, in the order one sample's pass adds them.
        let c = &self.contrib;
        for l in 0..count {
            let x = &inputs[l * stride..(l + 1) * stride];
            for (v, &op) in c.values[..c.len].iter().zip(&c.ops) {
                let op = op as usize;
                crate::fast::accumulate(&ops[op], v.0[l], self.values.dfac[l][op], x, grad);
            }
        }
        Ok(())
    }

    /// `λ = Σ_k w_k·s_k·P_k` per lane (unused lanes take the first sample's weights).
    fn seed_adjoint(&mut self, prog: &PauliProgram<T, CAP>, observables: &[PauliString], weights: &[T]) {
        let (n, k) = (Self::QUBITS, observables.len());
        self.lambda = [[Lanes::splat(T::zero()); D]; D];
        for (kk, p) in observables.iter().enumerate() {
            let (xm, zm) = p.basis_masks(n);
            let w = Lanes(core::array::from_fn(|l| weights[if l < self.count { l } else { 0 } * k + kk]));
            let s = Lanes::splat(PauliTape::<T, D, K>::scale_of(prog, p));
            self.lambda[xm][zm] = self.lambda[xm][zm] + w * s;
        }
    }

    /// The state before step `i`, the `j`-th step that needs one, into `c` (the same values [`PauliTape`]'s
    /// `restore_state` gives each sample). The reverse pass meets a segment's states last first: that one is
    /// recomputed from the segment's checkpoint, and the walk keeps the states before it in the slots of the
    /// segments already done (free now; the forward pass left `CHECKPOINTS - segments` more unused), so each
    /// of the others is a copy, not a walk from the checkpoint again. Where the free slots run out, the
    /// remaining states are recomputed from the last one kept. At 6 qubits (16 batch checkpoints for 36
    /// states, segments of 3) a segment is walked once, 2 steps' worth, instead of 0 + 1 + 2; no memory beyond
    /// the slots.
    fn restore_state(
        &mut self,
        prog: &PauliProgram<T, CAP>,
        store: &mut PauliTape<T, D, K>,
        steps: &[Step],
        i: usize,
        j: usize,
    ) {
        let (seg, pos) = (j / self.segment, j % self.segment);
        // Position `p > 0` of segment `seg` may keep its state in slot `seg + p`.
        let free = Self::CHECKPOINTS - 1 - seg;
        if self.walked != seg {
            self.walked = seg;
            Self::gather(store, seg, &mut self.c);
            let mut p = 0;
            for k in self.checkpoint_step[seg]..i {
                let s = steps[k];
                if prog.needs_state(s) {
                    if p > 0 && p <= free {
                        Self::scatter(&self.c, store, seg + p);
                        self.checkpoint_step[seg + p] = k;
                    }
                    p += 1;
                }
                Self::apply_step(prog, &self.values, &mut self.c, s);
            }
            return;
        }
        let kept = pos.min(free);
        Self::gather(store, seg + kept, &mut self.c);
        for &s in &steps[self.checkpoint_step[seg + kept]..i] {
            Self::apply_step(prog, &self.values, &mut self.c, s);
        }
    }

    /// Batch checkpoint `slot` into the single tape's slots `L·slot..L·slot + L`, a lane each.
    fn scatter(c: &State<T, D, L>, store: &mut PauliTape<T, D, K>, slot: usize) {
        let lanes = &mut store.checkpoints[slot * L..(slot + 1) * L];
        for (x, row) in c.iter().enumerate() {
            for (z, e) in row.iter().enumerate() {
                for (l, s) in lanes.iter_mut().enumerate() {
                    s[x][z] = e.0[l];
                }
            }
        }
    }

    /// [`Self::scatter`] undone.
    fn gather(store: &PauliTape<T, D, K>, slot: usize, c: &mut State<T, D, L>) {
        let lanes = &store.checkpoints[slot * L..(slot + 1) * L];
        for (x, row) in c.iter_mut().enumerate() {
            for (z, e) in row.iter_mut().enumerate() {
                for (l, s) in lanes.iter().enumerate() {
                    e.0[l] = s[x][z];
                }
            }
        }
    }

    /// `block_step_backward` on every lane: the state kernels over all lanes, each lane's gradient formulas
    /// on its own correlations and bound values.
    fn block_step_backward(&mut self, prog: &PauliProgram<T, CAP>, b: &Block) {
        let m = bit(qubits_of(D), b.q as usize);
        let (mm, mt) = if b.dynamic {
            let map = &self.values.maps[b.slot as usize];
            (map.m, map.t)
        } else {
            lift::<T, L>(prog.block_map(b))
        };
        let c = &self.c;
        if !b.general {
            let wb = block_backward_rotation::<T, _, D>(c, &mut self.lambda, m, &mm, b.trainable);
            if b.trainable {
                let start = self.contrib.len;
                let mut end = start;
                for l in 0..L {
                    let map = self.map_of(prog, b, l);
                    let w = ptm::apply(&map.m, wb.map(|x| x.0[l]));
                    let mut sink = self.contrib.lane(l);
                    prog.compiled_direction_grads(b, w, &mut sink);
                    if b.split != NO_SPLIT {
                        prog.walked_direction_grads(b, w, &self.values.cs[l], &mut sink);
                    }
                    end = sink.at;
                }
                self.contrib.len = end.min(CAP);
                debug_assert!(end >= start);
            }
        } else if !b.trainable {
            block_transpose::<T, _, D>(&mut self.lambda, m, &mm, &mt);
        } else {
            let (sm, sv) = block_backward_general::<T, _, D>(c, &mut self.lambda, m, &mm, &mt);
            let mut end = self.contrib.len;
            for l in 0..L {
                let (sml, svl) = (sm.map(|r| r.map(|x| x.0[l])), sv.map(|x| x.0[l]));
                let mut sink = self.contrib.lane(l);
                prog.general_block_grads(b, &sml, &svl, &self.values.cs[l], &mut sink);
                end = sink.at;
            }
            self.contrib.len = end.min(CAP);
        }
    }
}

/// A CPhase's `(cos θ/2, sin θ/2)` per lane.
fn cphase_lanes<T: Real, const CAP: usize, const L: usize>(
    values: &LaneBinding<T, CAP, L>,
    op: u16,
) -> (Lanes<T, L>, Lanes<T, L>) {
    (
        Lanes(core::array::from_fn(|l| values.cs[l][op as usize].0)),
        Lanes(core::array::from_fn(|l| values.cs[l][op as usize].1)),
    )
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize, const L: usize> Default
    for BatchPauliTape<T, D, K, CAP, L>
{
    fn default() -> Self {
        Self::new()
    }
}
