//! The noisy exact engine in the Pauli basis.
//!
//! The state is `c[x][z] = Tr(ρ P(x, z))` for the Pauli product `P(x, z)` whose X- and Z-bitmasks are `x` and
//! `z` (qubit 0 the most significant bit; per qubit `(x, z) = (0,0), (1,0), (1,1), (0,1)` is I, X, Y, Z), so
//! `⟨P⟩` is a lookup and `c` is real: `D²` numbers instead of the density matrix's `2·D²`.
//!
//! A [`PauliProgram`] is the circuit under a noise model, compiled for one parameter vector:
//! - every run of single-qubit gates and channels on a qubit between two-qubit gates is one affine map of
//!   that qubit's (X, Y, Z) coefficients (a rotation when it holds only gates), applied in one pass;
//! - depolarizing noise scales X, Y, Z alike and so commutes with every single-qubit unitary and with other
//!   qubits' operations: each qubit's factors multiply until a two-qubit gate touches it (where they fold into
//!   that gate's pass) or the circuit ends (where they fold into the observables). This is exact;
//! - CZ and CNOT are signed permutations of each 16-entry group, CPhase three commuting Z-type rotations,
//!   two-qubit depolarizing a scaling folded into the gate before it.
//!
//! Gradients: the adjoint `Λ` travels backwards through the transposed maps. A fused block's gradients come
//! from one correlation pass: for a block of rotations, `∂L/∂θ_k = (P_{k−1}ᵀ e_k) · Σ_g c_g × λ_g`, with `c`
//! and `λ` taken before the block and `P_{k−1}` the block's rotations before gate `k`. States before each
//! step come from `K` checkpoints (recomputed between them when the program has more steps), as in
//! [`crate::grad::DensityTape`]. The reverse pass walks the steps back: a block step takes `λ` through its
//! transposed map and applies one of three gradient formulas (directions compiled for the gates after the last
//! encoded rotation, directions walked per sample for those before it, the general correlation of a block
//! with channels); a CPhase step reads its three Z-rotation traces between its folded factors.

mod batch;
pub use batch::BatchPauliTape;

use super::lanes::Arith;
use super::ptm::{self, Affine, Clifford2, Mat3};
use super::{axis_of, same, source, CompiledEngine, Grad, Source, NO_SPLIT};
use crate::error::{Error, Result};
use crate::sim::channel::Channel;
use crate::sim::circuit::{Angle, Circuit, Op, MAX_QUBITS};
use crate::sim::gate::GateKind;
use crate::sim::noise::NoiseModel;
use crate::sim::pauli::PauliString;
use crate::sim::problem::Problem;
use crate::sim::state::{bit, qubits_of};
use crate::Real;

/// Atoms one block may collect while open; a longer run of single-qubit operations is split in two passes.
const SCRATCH: usize = 16;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Step {
    Block(u16),
    Two(u16),
}

/// A fused single-qubit map: `atoms` in time order (for gradients), `parts` the same map pre-fused into
/// static products around the per-sample (encoded) rotations (for running it).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Block {
    q: u8,
    /// Holds a channel: not a rotation, gradients by the general correlation.
    general: bool,
    /// Holds a trainable gate.
    trainable: bool,
    /// Holds an encoded rotation: its map is rebuilt by `bind`.
    dynamic: bool,
    /// Index of its map (for the bound sample) in `mats`.
    map: u16,
    /// A dynamic block's index in `dynamic_blocks` (where a batch keeps its maps per lane).
    slot: u16,
    atoms: (u16, u16),
    parts: (u16, u16),
    /// Rotation blocks: the gates with compiled gradient directions, the atom of the last encoded rotation
    /// (earlier gates walk from it per sample) and the rotation after it (in `mats`).
    grads: (u16, u16),
    split: u16,
    tail: u16,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Atom<T> {
    Static(u16),
    Gate { op: u16, axis: u8, dynamic: bool, c: T, s: T },
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Part {
    Static(u16),
    Dynamic { op: u16, axis: u8 },
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum TwoKind {
    Cz,
    Cnot,
    Identity,
    CPhase { op: u16 },
}

/// A two-qubit step on qubits `(a, b)`: pending single-qubit factors `pre` before it, a two-qubit
/// depolarizing factor `post` after it (both folded into the gate's pass).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Two<T> {
    a: u8,
    b: u8,
    kind: TwoKind,
    pre: [T; 2],
    post: T,
    /// CZ steps only: how many CZs from this one on (in `twos`) its step runs (see [`cz_run`]); 1 otherwise.
    run: u8,
}

impl<T: Real> Two<T> {
    /// The signed permutation of a Clifford step with its factors folded in: `U(P) = fac·DEST(P)` on the
    /// entries `4·P_a + P_b`.
    fn folded(&self) -> ([u8; 16], [T; 16]) {
        let table: &Clifford2 = match self.kind {
            TwoKind::Cz => &ptm::CZ,
            TwoKind::Cnot => &ptm::CNOT,
            _ => &ptm::IDENTITY2,
        };
        let mut fac = [T::zero(); 16];
        for (l, f) in fac.iter_mut().enumerate() {
            let mut v = if table.sign[l] < 0 { -T::one() } else { T::one() };
            if l / 4 != 0 {
                v = v * self.pre[0];
            }
            if l % 4 != 0 {
                v = v * self.pre[1];
            }
            if l != 0 {
                v = v * self.post;
            }
            *f = v;
        }
        (table.dest, fac)
    }

    /// CZ's factors by row class `2·x_hi + x_lo` and quadruple slot `2·z_hi + z_lo` (`hi`: the qubit with the
    /// higher basis bit, i.e. the lower index): pending factors where a qubit is not I, −1 where both carry
    /// X or Y with different z, the pair factor everywhere but II.
    fn cz_weights(&self) -> [[T; 4]; 4] {
        let (pre_hi, pre_lo) = if self.a < self.b { (self.pre[0], self.pre[1]) } else { (self.pre[1], self.pre[0]) };
        let mut w = [[T::one(); 4]; 4];
        for (r, row) in w.iter_mut().enumerate() {
            let (xh, xl) = (r & 2 != 0, r & 1 != 0);
            for (sl, f) in row.iter_mut().enumerate() {
                let (zh, zl) = (sl & 2 != 0, sl & 1 != 0);
                let mut v = T::one();
                if xh || zh {
                    v = v * pre_hi;
                }
                if xl || zl {
                    v = v * pre_lo;
                }
                if xh || zh || xl || zl {
                    v = v * self.post;
                }
                if xh && xl && zh != zl {
                    v = -v;
                }
                *f = v;
            }
        }
        w
    }
}

/// A circuit and noise model compiled for one parameter vector. Bind a sample's inputs with
/// [`PauliProgram::bind`] before running it on a [`PauliTape`].
#[derive(Clone, Debug)]
pub struct PauliProgram<T, const CAP: usize> {
    n: usize,
    n_ops: usize,
    steps: [[Step; 4]; CAP],
    n_steps: usize,
    blocks: [[Block; 3]; CAP],
    n_blocks: usize,
    atoms: [[Atom<T>; 3]; CAP],
    n_atoms: usize,
    parts: [[Part; 3]; CAP],
    n_parts: usize,
    mats: [[Affine<T>; 2]; CAP],
    n_mats: usize,
    twos: [Two<T>; CAP],
    n_twos: usize,
    grads: [Grad<T>; CAP],
    n_grads: usize,
    dynamic: [u16; CAP],
    n_dynamic: usize,
    dynamic_blocks: [u16; CAP],
    n_dynamic_blocks: usize,
    /// Per op: `(cos θ, sin θ)` of an encoded rotation, `(cos θ/2, sin θ/2)` of a CPhase (set by `bind`).
    cs: [(T, T); CAP],
    /// Per op: the encoding's derivative `f'(λ·s)` (set by `bind`).
    dfac: [T; CAP],
    final_scale: [T; MAX_QUBITS],
    /// Per op: the parameter a trainable gate read; or (`key_params`) the parameter vector itself.
    key: [T; CAP],
    key_params: Option<usize>,
    noise: NoiseModel<T>,
    valid: bool,
    bound: bool,
}

/// A block being collected on one qubit while compiling.
#[derive(Clone, Copy)]
struct Open<T> {
    atoms: [Atom<T>; SCRATCH],
    len: usize,
    run: Affine<T>,
    run_set: bool,
    general: bool,
    trainable: bool,
    /// Nothing happened on the qubit since `last_two` (so a pair channel can fold into it).
    clean: bool,
    last_two: Option<u16>,
}

impl<T: Real> Open<T> {
    fn new() -> Self {
        Open {
            atoms: [Atom::Static(0); SCRATCH],
            len: 0,
            run: Affine::identity(),
            run_set: false,
            general: false,
            trainable: false,
            clean: false,
            last_two: None,
        }
    }
}

fn cap_err<const CAP: usize>(what: usize) -> Error {
    Error::CapacityExceeded { capacity: what * CAP }
}

impl<T: Real, const CAP: usize> PauliProgram<T, CAP> {
    /// An empty (invalid) program, to compile into.
    pub fn new() -> Self {
        let two = Two { a: 0, b: 0, kind: TwoKind::Identity, pre: [T::one(); 2], post: T::one(), run: 1 };
        let block = Block {
            q: 0,
            general: false,
            trainable: false,
            dynamic: false,
            map: 0,
            slot: 0,
            atoms: (0, 0),
            parts: (0, 0),
            grads: (0, 0),
            split: NO_SPLIT,
            tail: 0,
        };
        PauliProgram {
            n: 0,
            n_ops: 0,
            steps: [[Step::Block(0); 4]; CAP],
            n_steps: 0,
            blocks: [[block; 3]; CAP],
            n_blocks: 0,
            atoms: [[Atom::Static(0); 3]; CAP],
            n_atoms: 0,
            parts: [[Part::Static(0); 3]; CAP],
            n_parts: 0,
            mats: [[Affine::identity(); 2]; CAP],
            n_mats: 0,
            twos: [two; CAP],
            n_twos: 0,
            grads: [Grad { op: 0, v: [T::zero(); 3] }; CAP],
            n_grads: 0,
            dynamic: [0; CAP],
            n_dynamic: 0,
            dynamic_blocks: [0; CAP],
            n_dynamic_blocks: 0,
            cs: [(T::one(), T::zero()); CAP],
            dfac: [T::zero(); CAP],
            final_scale: [T::one(); MAX_QUBITS],
            key: [T::zero(); CAP],
            key_params: None,
            noise: NoiseModel::Noiseless,
            valid: false,
            bound: false,
        }
    }

    /// Compiles `circuit` under `noise` for `params`.
    pub fn compile(circuit: &Circuit<T, CAP>, params: &[T], noise: &NoiseModel<T>) -> Result<Self> {
        let mut p = Self::new();
        p.compile_into(circuit, params, noise)?;
        Ok(p)
    }

    /// Number of passes over the state a forward run makes.
    pub fn steps(&self) -> usize {
        self.n_steps
    }

    /// Whether this program was compiled from `circuit` (same number of ops: the caller keeps the circuit),
    /// `params` (the values trainable gates read, bit for bit) and `noise`.
    pub fn matches(&self, circuit: &Circuit<T, CAP>, params: &[T], noise: &NoiseModel<T>) -> bool {
        if !self.valid || self.n_ops != circuit.ops().len() || self.noise != *noise {
            return false;
        }
        if let Some(n) = self.key_params {
            // The whole parameter vector was kept: one contiguous comparison.
            return params.len() >= n && super::same_slices(&params[..n], &self.key[..n]);
        }
        circuit.ops().iter().zip(&self.key).all(|(op, k)| match op.angle {
            Angle::Param(i) => params.get(i as usize).is_some_and(|p| same(*p, *k)),
            _ => true,
        })
    }

    /// Compiles in place (the program is large: keep one and recompile it).
    pub fn compile_into(&mut self, circuit: &Circuit<T, CAP>, params: &[T], noise: &NoiseModel<T>) -> Result<()> {
        self.valid = false;
        self.bound = false;
        noise.validate()?;
        if params.len() < circuit.param_len() {
            return Err(Error::LengthMismatch { got: params.len(), expected: circuit.param_len() });
        }
        let n = circuit.qubits();
        self.n = n;
        self.n_ops = circuit.ops().len();
        self.n_steps = 0;
        self.n_blocks = 0;
        self.n_atoms = 0;
        self.n_parts = 0;
        self.n_mats = 0;
        self.n_twos = 0;
        self.n_grads = 0;
        self.n_dynamic = 0;
        self.n_dynamic_blocks = 0;
        let mut pending = [T::one(); MAX_QUBITS];
        let mut open = [Open::<T>::new(); MAX_QUBITS];
        let mut failed: Option<Error> = None;
        let noisy = !noise.is_noiseless();
        for range in circuit.moment_ranges() {
            for i in range.clone() {
                let op = &circuit.ops()[i];
                self.key[i] = match op.angle {
                    Angle::Param(p) => params[p as usize],
                    _ => T::zero(),
                };
                let [a, b] = op.qubit_pair();
                if op.kind.arity() == 1 {
                    match (axis_of(op.kind), source(op)) {
                        (Some(axis), Source::Param) => {
                            let (s, c) = circuit.angle_of(op, params, &[]).sin_cos();
                            self.gate(&mut open[a], a, Atom::Gate { op: i as u16, axis, dynamic: false, c, s })?;
                        }
                        (Some(axis), Source::Encoded) => {
                            self.push_dynamic(i)?;
                            let atom = Atom::Gate { op: i as u16, axis, dynamic: true, c: T::one(), s: T::zero() };
                            self.gate(&mut open[a], a, atom)?;
                        }
                        _ => {
                            // Fixed: RX/RY/RZ with a constant angle, or a gate without one.
                            let angle = match op.angle {
                                Angle::Fixed(x) => x,
                                _ => T::zero(),
                            };
                            let m = op
                                .kind
                                .resolve(angle, circuit.unitary_of(op))
                                .matrix()
                                .ok_or(Error::UnsupportedChannel)?;
                            Self::static_map(&mut open[a], &Affine::linear(ptm::unitary_ptm(&m)), true);
                        }
                    }
                } else {
                    self.flush(&mut open[a], a)?;
                    self.flush(&mut open[b], b)?;
                    let kind = match op.kind {
                        GateKind::Cz => TwoKind::Cz,
                        GateKind::Cnot => TwoKind::Cnot,
                        GateKind::CPhase => {
                            self.push_dynamic(i)?;
                            TwoKind::CPhase { op: i as u16 }
                        }
                        _ => return Err(Error::UnsupportedChannel),
                    };
                    self.two(&mut open, &mut pending, a, b, kind, T::one())?;
                }
            }
            if noisy {
                circuit.for_each_noise_site(range, noise, |ch, [a, b]| {
                    if failed.is_none() {
                        if let Err(e) = self.channel(&mut open, &mut pending, ch, a, b) {
                            failed = Some(e);
                        }
                    }
                });
                if let Some(e) = failed {
                    return Err(e);
                }
            }
        }
        for (q, o) in open.iter_mut().enumerate().take(n) {
            self.flush(o, q)?;
        }
        self.final_scale = pending;
        self.set_key(circuit, params);
        self.noise = *noise;
        self.valid = true;
        Ok(())
    }

    /// Keeps the parameter vector when it fits (then `matches` compares it directly).
    fn set_key(&mut self, circuit: &Circuit<T, CAP>, params: &[T]) {
        let n = circuit.param_len();
        self.key_params = None;
        if n <= CAP {
            self.key[..n].copy_from_slice(&params[..n]);
            self.key_params = Some(n);
        }
    }

    fn push_dynamic(&mut self, op: usize) -> Result<()> {
        if self.n_dynamic >= CAP {
            return Err(cap_err::<CAP>(1));
        }
        self.dynamic[self.n_dynamic] = op as u16;
        self.n_dynamic += 1;
        Ok(())
    }

    fn push_mat(&mut self, m: Affine<T>) -> Result<u16> {
        if self.n_mats >= 2 * CAP {
            return Err(cap_err::<CAP>(2));
        }
        self.mats.as_flattened_mut()[self.n_mats] = m;
        self.n_mats += 1;
        Ok((self.n_mats - 1) as u16)
    }

    fn push_step(&mut self, s: Step) -> Result<()> {
        if self.n_steps >= 4 * CAP {
            return Err(cap_err::<CAP>(4));
        }
        self.steps.as_flattened_mut()[self.n_steps] = s;
        self.n_steps += 1;
        Ok(())
    }

    fn static_map(o: &mut Open<T>, m: &Affine<T>, rotation: bool) {
        o.run = m.after(&o.run);
        o.run_set = true;
        o.general |= !rotation;
        o.clean = false;
    }

    fn gate(&mut self, o: &mut Open<T>, q: usize, atom: Atom<T>) -> Result<()> {
        if o.len + 3 > SCRATCH {
            self.flush(o, q)?;
        }
        if o.run_set {
            o.atoms[o.len] = Atom::Static(self.push_mat(o.run)?);
            o.len += 1;
            o.run = Affine::identity();
            o.run_set = false;
        }
        o.atoms[o.len] = atom;
        o.len += 1;
        o.trainable = true;
        o.clean = false;
        Ok(())
    }

    /// Emits the open block of qubit `q` (if any) as a step.
    fn flush(&mut self, o: &mut Open<T>, q: usize) -> Result<()> {
        if o.run_set {
            o.atoms[o.len] = Atom::Static(self.push_mat(o.run)?);
            o.len += 1;
        }
        if o.len == 0 {
            return Ok(());
        }
        let a0 = self.n_atoms;
        if a0 + o.len > 3 * CAP {
            return Err(cap_err::<CAP>(3));
        }
        self.atoms.as_flattened_mut()[a0..a0 + o.len].copy_from_slice(&o.atoms[..o.len]);
        self.n_atoms += o.len;
        // The forward form: static products (parameters included) around the encoded rotations.
        let p0 = self.n_parts;
        let mut acc: Option<Affine<T>> = None;
        for k in 0..o.len {
            match o.atoms[k] {
                Atom::Static(mi) => {
                    let m = self.mats.as_flattened()[mi as usize];
                    acc = Some(acc.map_or(m, |a| m.after(&a)));
                }
                Atom::Gate { dynamic: false, axis, c, s, .. } => {
                    let mut a = acc.unwrap_or_else(Affine::identity);
                    rotate_affine(&mut a, axis as usize, c, s);
                    acc = Some(a);
                }
                Atom::Gate { dynamic: true, op, axis, .. } => {
                    if let Some(a) = acc.take() {
                        let mi = self.push_mat(a)?;
                        self.push_part(Part::Static(mi))?;
                    }
                    self.push_part(Part::Dynamic { op, axis })?;
                }
            }
        }
        let dynamic = self.n_parts > p0;
        let map = match acc {
            // Without encoded rotations the whole block is one static map.
            Some(a) if !dynamic => self.push_mat(a)?,
            Some(a) => {
                let mi = self.push_mat(a)?;
                self.push_part(Part::Static(mi))?;
                self.push_mat(Affine::identity())?
            }
            None => self.push_mat(Affine::identity())?,
        };
        if self.n_blocks >= 3 * CAP || (dynamic && self.n_dynamic_blocks >= CAP) {
            return Err(cap_err::<CAP>(3));
        }
        let slot = self.n_dynamic_blocks as u16;
        if dynamic {
            self.dynamic_blocks[self.n_dynamic_blocks] = self.n_blocks as u16;
            self.n_dynamic_blocks += 1;
        }
        // Gradient directions Q_k e_k from the block's end back to its last encoded rotation.
        let g0 = self.n_grads;
        let (mut split, mut tail) = (NO_SPLIT, 0);
        if o.trainable && !o.general {
            let mut cur = ptm::identity::<T>();
            for k in (0..o.len).rev() {
                match o.atoms[k] {
                    Atom::Static(mi) => cur = ptm::mul(&cur, &self.mats.as_flattened()[mi as usize].m),
                    Atom::Gate { op, axis, dynamic, c, s } => {
                        let a = axis as usize;
                        if self.n_grads >= CAP {
                            return Err(cap_err::<CAP>(1));
                        }
                        self.grads[self.n_grads] = Grad { op, v: [cur[0][a], cur[1][a], cur[2][a]] };
                        self.n_grads += 1;
                        if dynamic {
                            if k > 0 {
                                split = k as u16;
                                tail = self.push_mat(Affine::linear(cur))?;
                            }
                            break;
                        }
                        ptm::rotate_columns(&mut cur, a, c, s);
                    }
                }
            }
        }
        self.blocks.as_flattened_mut()[self.n_blocks] = Block {
            q: q as u8,
            general: o.general,
            trainable: o.trainable,
            dynamic,
            map,
            slot,
            atoms: (a0 as u16, self.n_atoms as u16),
            parts: (p0 as u16, self.n_parts as u16),
            grads: (g0 as u16, self.n_grads as u16),
            split,
            tail,
        };
        self.n_blocks += 1;
        self.push_step(Step::Block((self.n_blocks - 1) as u16))?;
        o.len = 0;
        o.run = Affine::identity();
        o.run_set = false;
        o.general = false;
        o.trainable = false;
        o.clean = false;
        Ok(())
    }

    fn push_part(&mut self, p: Part) -> Result<()> {
        if self.n_parts >= 3 * CAP {
            return Err(cap_err::<CAP>(3));
        }
        self.parts.as_flattened_mut()[self.n_parts] = p;
        self.n_parts += 1;
        Ok(())
    }

    /// Emits a two-qubit step (open blocks of `a`, `b` already flushed), taking their pending factors.
    fn two(
        &mut self,
        open: &mut [Open<T>; MAX_QUBITS],
        pending: &mut [T; MAX_QUBITS],
        a: usize,
        b: usize,
        kind: TwoKind,
        post: T,
    ) -> Result<()> {
        if self.n_twos >= CAP {
            return Err(cap_err::<CAP>(1));
        }
        self.twos[self.n_twos] = Two { a: a as u8, b: b as u8, kind, pre: [pending[a], pending[b]], post, run: 1 };
        pending[a] = T::one();
        pending[b] = T::one();
        let idx = self.n_twos as u16;
        self.n_twos += 1;
        // A CZ straight after a run of CZs joins its step: nothing happens between them.
        let last = self.n_steps.checked_sub(1).map(|i| self.steps.as_flattened()[i]);
        match last {
            Some(Step::Two(t)) if kind == TwoKind::Cz && self.twos[t as usize].kind == TwoKind::Cz => {
                let first = &mut self.twos[t as usize];
                if t as usize + first.run as usize == idx as usize && first.run < u8::MAX {
                    first.run += 1;
                } else {
                    self.push_step(Step::Two(idx))?;
                }
            }
            _ => self.push_step(Step::Two(idx))?,
        }
        for q in [a, b] {
            open[q].clean = true;
            open[q].last_two = Some(idx);
        }
        Ok(())
    }

    fn channel(
        &mut self,
        open: &mut [Open<T>; MAX_QUBITS],
        pending: &mut [T; MAX_QUBITS],
        ch: &Channel<T>,
        a: usize,
        b: usize,
    ) -> Result<()> {
        if let Channel::Depolarize2 { p } = *ch {
            let f = T::one() - T::of(16.0 / 15.0) * p;
            // Diagonal in the Pauli basis: it folds into the gate it follows when nothing happened since.
            let (oa, ob) = (&open[a], &open[b]);
            if let (true, true, Some(t)) = (oa.clean, ob.clean, oa.last_two) {
                if ob.last_two == Some(t) {
                    let two = &mut self.twos[t as usize];
                    two.post = two.post * f;
                    return Ok(());
                }
            }
            self.flush(&mut open[a], a)?;
            self.flush(&mut open[b], b)?;
            return self.two(open, pending, a, b, TwoKind::Identity, f);
        }
        if let Some(f) = ptm::uniform_factor(ch) {
            pending[a] = pending[a] * f;
            return Ok(());
        }
        let m = Affine::of_channel(ch).ok_or(Error::UnsupportedChannel)?;
        if !m.is_unital() && pending[a] != T::one() {
            // A non-unital map does not commute with a scaling: apply the pending factor first.
            let f = pending[a];
            let s = Affine::linear([[f, T::zero(), T::zero()], [T::zero(), f, T::zero()], [T::zero(), T::zero(), f]]);
            Self::static_map(&mut open[a], &s, false);
            pending[a] = T::one();
        }
        Self::static_map(&mut open[a], &m, false);
        Ok(())
    }

    /// Resolves the encoded rotations (and CPhase angles) for one sample.
    pub fn bind(&mut self, circuit: &Circuit<T, CAP>, params: &[T], inputs: &[T]) -> Result<()> {
        self.bound = false;
        super::check_sample(circuit, params, inputs)?;
        if !self.valid || self.n_ops != circuit.ops().len() {
            return Err(Error::LengthMismatch { got: circuit.ops().len(), expected: self.n_ops });
        }
        Self::bind_values(&self.dynamic[..self.n_dynamic], circuit, params, inputs, &mut self.cs, &mut self.dfac)?;
        for k in 0..self.n_dynamic_blocks {
            let b = self.blocks.as_flattened()[self.dynamic_blocks[k] as usize];
            let m = self.parts_map(&b, &self.cs);
            self.mats.as_flattened_mut()[b.map as usize] = m;
        }
        self.bound = true;
        Ok(())
    }

    /// One sample's `(cos, sin)` and encoding derivatives of the dynamic ops (inputs checked by the caller).
    fn bind_values(
        dynamic: &[u16],
        circuit: &Circuit<T, CAP>,
        params: &[T],
        inputs: &[T],
        cs: &mut [(T, T); CAP],
        dfac: &mut [T; CAP],
    ) -> Result<()> {
        let mut finite = true;
        for &i in dynamic {
            let op = &circuit.ops()[i as usize];
            let (angle, d) = super::encoded(op, params, inputs);
            finite &= angle.is_finite();
            let (s, c) = if op.kind == GateKind::CPhase {
                (angle * T::of(0.5)).sin_cos()
            } else {
                super::sin_cos_doubled(angle)
            };
            cs[i as usize] = (c, s);
            dfac[i as usize] = d;
        }
        if !finite {
            return Err(Error::NonFinite);
        }
        Ok(())
    }

    /// Whether the gradient needs the state before `step`.
    #[inline]
    fn needs_state(&self, step: Step) -> bool {
        match step {
            Step::Block(bi) => self.block(bi).trainable,
            Step::Two(ti) => matches!(self.twos[ti as usize].kind, TwoKind::CPhase { .. }),
        }
    }

    fn block(&self, i: u16) -> &Block {
        &self.blocks.as_flattened()[i as usize]
    }

    /// The block's map for the bound sample.
    #[inline]
    fn block_map(&self, b: &Block) -> &Affine<T> {
        &self.mats.as_flattened()[b.map as usize]
    }

    /// The block's map from its parts (static products and encoded rotations).
    fn parts_map(&self, b: &Block, cs: &[(T, T); CAP]) -> Affine<T> {
        let mut acc: Option<Affine<T>> = None;
        // A rotation not yet multiplied in: the map so far is `rot ∘ acc`.
        let mut rot: Option<(usize, T, T)> = None;
        for part in &self.parts.as_flattened()[b.parts.0 as usize..b.parts.1 as usize] {
            match *part {
                Part::Static(mi) => {
                    let m = &self.mats.as_flattened()[mi as usize];
                    acc = Some(match (acc, rot.take()) {
                        (None, None) => *m,
                        (None, Some((a, c, s))) => {
                            // m ∘ R: two columns of m mix; the translation stays.
                            let mut r = *m;
                            ptm::rotate_columns(&mut r.m, a, c, s);
                            r
                        }
                        (Some(x), None) => m.after(&x),
                        (Some(mut x), Some((a, c, s))) => {
                            rotate_affine(&mut x, a, c, s);
                            m.after(&x)
                        }
                    });
                }
                Part::Dynamic { op, axis } => {
                    if let Some((a, c, s)) = rot.take() {
                        let mut x = acc.unwrap_or_else(Affine::identity);
                        rotate_affine(&mut x, a, c, s);
                        acc = Some(x);
                    }
                    let (c, s) = cs[op as usize];
                    rot = Some((axis as usize, c, s));
                }
            }
        }
        let mut x = acc.unwrap_or_else(Affine::identity);
        if let Some((a, c, s)) = rot {
            rotate_affine(&mut x, a, c, s);
        }
        x
    }

    fn atom_cs(atom: &Atom<T>, cs: &[(T, T); CAP]) -> Option<(u16, usize, T, T)> {
        match *atom {
            Atom::Static(_) => None,
            Atom::Gate { op, axis, dynamic, c, s } => {
                let (c, s) = if dynamic { cs[op as usize] } else { (c, s) };
                Some((op, axis as usize, c, s))
            }
        }
    }

    fn atom_map(&self, atom: &Atom<T>, cs: &[(T, T); CAP]) -> Affine<T> {
        match Self::atom_cs(atom, cs) {
            None => match *atom {
                Atom::Static(mi) => self.mats.as_flattened()[mi as usize],
                _ => Affine::identity(),
            },
            Some((_, axis, c, s)) => Affine::linear(ptm::axis_rotation(axis, c, s)),
        }
    }
}

impl<T: Real, const CAP: usize> Default for PauliProgram<T, CAP> {
    fn default() -> Self {
        Self::new()
    }
}

/// `a ← R_axis · a` for an affine map.
#[inline]
fn rotate_affine<T: Real>(a: &mut Affine<T>, axis: usize, c: T, s: T) {
    ptm::rotate_rows(&mut a.m, axis, c, s);
    let (u, v) = ptm::plane(axis);
    let (x, y) = (a.t[u], a.t[v]);
    a.t[u] = c * x - s * y;
    a.t[v] = s * x + c * y;
}

// ---------------------------------------------------------------------------------------------------------
// Kernels on `c[x][z]`. A qubit with basis bit `m` splits every row pair (x, x|m) and column pair (z, z|m)
// into groups: I = c[x][z], Z = c[x][z|m], X = c[x|m][z], Y = c[x|m][z|m].
//
// They are compiled for the build's baseline only, not dispatched by `isa::vectorized` as the statevector
// kernels are. Tried (every kernel below, and block_forward with block_backward_rotation alone): the AVX2
// copies gained at most 6 % on the noisy f64 DQN update, and having the copies slowed the baseline path by
// 15–25 % in f64 and f32 (`cargo bench -p decohere-core --bench isa`, noisy_*, on a build whose kernels here
// were wrapped in `vectorized` as the statevector ones are), so the net was a loss.

/// Calls `f(i, x, y, z)` on every group of qubit bit `m` (`M`: the same bit as a constant, or 0).
#[inline(always)]
fn groups<T, const D: usize, const M: usize>(
    c: &mut [[T; D]; D],
    m: usize,
    mut f: impl FnMut(&mut T, &mut T, &mut T, &mut T),
) {
    let m = if M == 0 { m } else { M };
    for rows in c.chunks_exact_mut(2 * m) {
        let (lo, hi) = rows.split_at_mut(m);
        for (r0, r1) in lo.iter_mut().zip(hi.iter_mut()) {
            for (b0, b1) in r0.chunks_exact_mut(2 * m).zip(r1.chunks_exact_mut(2 * m)) {
                let (ii, zz) = b0.split_at_mut(m);
                let (xx, yy) = b1.split_at_mut(m);
                for (((i, x), y), z) in ii.iter_mut().zip(xx.iter_mut()).zip(yy.iter_mut()).zip(zz.iter_mut()) {
                    f(i, x, y, z);
                }
            }
        }
    }
}

/// Calls `f([i, x, y, z] of src, i, x, y, z of dst)` on every group of qubit bit `m`.
#[inline(always)]
fn groups2<T: Copy, const D: usize, const M: usize>(
    src: &[[T; D]; D],
    dst: &mut [[T; D]; D],
    m: usize,
    mut f: impl FnMut([T; 4], &mut T, &mut T, &mut T, &mut T),
) {
    let m = if M == 0 { m } else { M };
    for (srows, rows) in src.chunks_exact(2 * m).zip(dst.chunks_exact_mut(2 * m)) {
        let (slo, shi) = srows.split_at(m);
        let (lo, hi) = rows.split_at_mut(m);
        for (((s0, s1), r0), r1) in slo.iter().zip(shi.iter()).zip(lo.iter_mut()).zip(hi.iter_mut()) {
            for (((sb0, sb1), b0), b1) in s0
                .chunks_exact(2 * m)
                .zip(s1.chunks_exact(2 * m))
                .zip(r0.chunks_exact_mut(2 * m))
                .zip(r1.chunks_exact_mut(2 * m))
            {
                let (si, sz) = sb0.split_at(m);
                let (sx, sy) = sb1.split_at(m);
                let (ii, zz) = b0.split_at_mut(m);
                let (xx, yy) = b1.split_at_mut(m);
                let src_it = si.iter().zip(sx.iter()).zip(sy.iter()).zip(sz.iter());
                let dst_it = ii.iter_mut().zip(xx.iter_mut()).zip(yy.iter_mut()).zip(zz.iter_mut());
                for ((((ci, cx), cy), cz), (((i, x), y), z)) in src_it.zip(dst_it) {
                    f([*ci, *cx, *cy, *cz], i, x, y, z);
                }
            }
        }
    }
}

/// `c ← A c` on qubit bit `m`: the linear part `a`, and the translation `t` unless the map is unital.
fn block_forward<T, V: Arith<T>, const D: usize>(c: &mut [[V; D]; D], m: usize, a: &Mat3<V>, t: Option<&[V; 3]>) {
    let [[a00, a01, a02], [a10, a11, a12], [a20, a21, a22]] = *a;
    if let Some(&[t0, t1, t2]) = t {
        by_mask!(
            m,
            M,
            D,
            groups::<V, D, M>(c, m, |i, x, y, z| {
                let (vx, vy, vz, vi) = (*x, *y, *z, *i);
                *x = a00 * vx + a01 * vy + a02 * vz + t0 * vi;
                *y = a10 * vx + a11 * vy + a12 * vz + t1 * vi;
                *z = a20 * vx + a21 * vy + a22 * vz + t2 * vi;
            })
        );
    } else {
        by_mask!(
            m,
            M,
            D,
            groups::<V, D, M>(c, m, |_, x, y, z| {
                let (vx, vy, vz) = (*x, *y, *z);
                *x = a00 * vx + a01 * vy + a02 * vz;
                *y = a10 * vx + a11 * vy + a12 * vz;
                *z = a20 * vx + a21 * vy + a22 * vz;
            })
        );
    }
}

/// `λ ← Aᵀλ` for a rotation block, returning `ω = Σ_g c_g × λ_g` with `c` and the new `λ` before the block.
fn block_backward_rotation<T: Real, V: Arith<T>, const D: usize>(
    c: &[[V; D]; D],
    lambda: &mut [[V; D]; D],
    m: usize,
    a: &Mat3<V>,
    want: bool,
) -> [V; 3] {
    let [[a00, a01, a02], [a10, a11, a12], [a20, a21, a22]] = *a;
    let zero = V::lift(T::zero());
    let (mut w0, mut w1, mut w2) = (zero, zero, zero);
    if want {
        by_mask!(
            m,
            M,
            D,
            groups2::<V, D, M>(c, lambda, m, |[_, cx, cy, cz], _, x, y, z| {
                let (lx, ly, lz) = (*x, *y, *z);
                let nx = a00 * lx + a10 * ly + a20 * lz;
                let ny = a01 * lx + a11 * ly + a21 * lz;
                let nz = a02 * lx + a12 * ly + a22 * lz;
                *x = nx;
                *y = ny;
                *z = nz;
                w0 = w0 + (cy * nz - cz * ny);
                w1 = w1 + (cz * nx - cx * nz);
                w2 = w2 + (cx * ny - cy * nx);
            })
        );
    } else {
        by_mask!(
            m,
            M,
            D,
            groups::<V, D, M>(lambda, m, |_, x, y, z| {
                let (lx, ly, lz) = (*x, *y, *z);
                *x = a00 * lx + a10 * ly + a20 * lz;
                *y = a01 * lx + a11 * ly + a21 * lz;
                *z = a02 * lx + a12 * ly + a22 * lz;
            })
        );
    }
    [w0, w1, w2]
}

/// `λ ← Aᵀλ` (with `λ_I += t·λ`).
fn block_transpose<T, V: Arith<T>, const D: usize>(lambda: &mut [[V; D]; D], m: usize, a: &Mat3<V>, t: &[V; 3]) {
    let [[a00, a01, a02], [a10, a11, a12], [a20, a21, a22]] = *a;
    let [t0, t1, t2] = *t;
    by_mask!(
        m,
        M,
        D,
        groups::<V, D, M>(lambda, m, |i, x, y, z| {
            let (lx, ly, lz) = (*x, *y, *z);
            *x = a00 * lx + a10 * ly + a20 * lz;
            *y = a01 * lx + a11 * ly + a21 * lz;
            *z = a02 * lx + a12 * ly + a22 * lz;
            *i = *i + t0 * lx + t1 * ly + t2 * lz;
        })
    );
}

/// Correlations of a general block: `S[j][i] = Σ_g c_j λ_i`, `s[i] = Σ_g c_I λ_i` (c before, λ after); then
/// `λ ← Aᵀλ` (with `λ_I += t·λ`).
fn block_backward_general<T: Real, V: Arith<T>, const D: usize>(
    c: &[[V; D]; D],
    lambda: &mut [[V; D]; D],
    m: usize,
    a: &Mat3<V>,
    t: &[V; 3],
) -> (Mat3<V>, [V; 3]) {
    let [[a00, a01, a02], [a10, a11, a12], [a20, a21, a22]] = *a;
    let [t0, t1, t2] = *t;
    let zero = V::lift(T::zero());
    let mut s_m = [[zero; 3]; 3];
    let mut s_v = [zero; 3];
    groups2::<V, D, 0>(c, lambda, m, |[ci, cx, cy, cz], i, x, y, z| {
        let l = [*x, *y, *z];
        let cv = [cx, cy, cz];
        for j in 0..3 {
            for k in 0..3 {
                s_m[j][k] = s_m[j][k] + cv[j] * l[k];
            }
            s_v[j] = s_v[j] + ci * l[j];
        }
        *x = a00 * l[0] + a10 * l[1] + a20 * l[2];
        *y = a01 * l[0] + a11 * l[1] + a21 * l[2];
        *z = a02 * l[0] + a12 * l[1] + a22 * l[2];
        *i = *i + t0 * l[0] + t1 * l[1] + t2 * l[2];
    });
    (s_m, s_v)
}

/// Deposits the bits of `k` around the two (zero) bits `lo < hi`.
#[inline(always)]
fn deposit(k: usize, lo: usize, hi: usize) -> usize {
    let x = ((k & !(lo - 1)) << 1) | (k & (lo - 1));
    ((x & !(hi - 1)) << 1) | (x & (hi - 1))
}

/// Offsets of the 16 entries `4·P_a + P_b` of a two-qubit group in the flattened `c`.
#[inline]
fn offsets<const D: usize>(ma: usize, mb: usize) -> [usize; 16] {
    let mut off = [0usize; 16];
    for (l, o) in off.iter_mut().enumerate() {
        let (xa, za) = ptm::XZ[l / 4];
        let (xb, zb) = ptm::XZ[l % 4];
        let x = if xa { ma } else { 0 } | if xb { mb } else { 0 };
        let z = if za { ma } else { 0 } | if zb { mb } else { 0 };
        *o = x * D + z;
    }
    off
}

/// Applies a signed, scaled permutation of every two-qubit group (`transpose`: its transpose).
fn monomial<T: Real, V: Arith<T>, const D: usize>(
    c: &mut [[V; D]; D],
    ma: usize,
    mb: usize,
    two: &Two<T>,
    transpose: bool,
) {
    let (dest, fac) = two.folded();
    let fac = fac.map(V::lift);
    let off = offsets::<D>(ma, mb);
    let (lo, hi) = (ma.min(mb), ma.max(mb));
    let flat = c.as_flattened_mut();
    for kx in 0..D / 4 {
        let xr = deposit(kx, lo, hi) * D;
        for kz in 0..D / 4 {
            let base = xr + deposit(kz, lo, hi);
            let mut v = [V::lift(T::zero()); 16];
            for (vl, o) in v.iter_mut().zip(&off) {
                *vl = flat[base + o];
            }
            if transpose {
                for l in 0..16 {
                    flat[base + off[l]] = fac[l] * v[dest[l] as usize];
                }
            } else {
                for l in 0..16 {
                    flat[base + off[dest[l] as usize]] = fac[l] * v[l];
                }
            }
        }
    }
}

/// Swaps the halves `z` and `z ⊕ m` of every row whose index has a bit of `rows` set (`M`: `m` as a constant,
/// or 0).
fn swap_columns<T: Copy, const D: usize, const M: usize>(c: &mut [[T; D]; D], m: usize, rows: usize) {
    let m = if M == 0 { m } else { M };
    for (x, row) in c.iter_mut().enumerate() {
        if x & rows == 0 {
            continue;
        }
        for chunk in row.chunks_exact_mut(2 * m) {
            let (a, b) = chunk.split_at_mut(m);
            a.swap_with_slice(b);
        }
    }
}

fn swap_columns_dispatch<T: Copy, const D: usize>(c: &mut [[T; D]; D], m: usize, rows: usize) {
    match m {
        1 => swap_columns::<T, D, 1>(c, m, rows),
        2 => swap_columns::<T, D, 2>(c, m, rows),
        4 => swap_columns::<T, D, 4>(c, m, rows),
        8 => swap_columns::<T, D, 8>(c, m, rows),
        _ => swap_columns::<T, D, 0>(c, m, rows),
    }
}

/// CZ with its folded factors: scale each entry by its row class's weight (by source slot), then move it.
/// CZ keeps rows; a row with `x_lo` set flips `z_hi` and one with `x_hi` set flips `z_lo`.
#[inline]
fn cz<T: Real, V: Arith<T>, const D: usize>(c: &mut [[V; D]; D], hi: usize, lo: usize, two: &Two<T>, transpose: bool) {
    let rows = two.cz_weights();
    let mut w = [[V::lift(T::one()); D]; 4];
    for (r, wr) in w.iter_mut().enumerate() {
        let f = rows[r];
        for (z, e) in wr.iter_mut().enumerate() {
            *e = V::lift(f[2 * (z & hi != 0) as usize + (z & lo != 0) as usize]);
        }
    }
    let scale = |c: &mut [[V; D]; D]| {
        for (x, row) in c.iter_mut().enumerate() {
            let wr = &w[2 * (x & hi != 0) as usize + (x & lo != 0) as usize];
            for (e, f) in row.iter_mut().zip(wr.iter()) {
                *e = *e * *f;
            }
        }
    };
    // Forward: new[z ⊕ μ] = f(z)·old[z]; transposed: new[z] = f(z)·old[z ⊕ μ].
    if !transpose {
        scale(c);
    }
    swap_columns_dispatch(c, hi, lo);
    swap_columns_dispatch(c, lo, hi);
    if transpose {
        scale(c);
    }
}

/// The CZs of one step, `twos` in time order (`transpose`: their transposes in reverse order, as the adjoint
/// meets them), row by row. CZ keeps rows, so each row goes through the whole run while it is in cache, with
/// exactly the multiplications and moves [`cz`] makes CZ by CZ (the same bits): one sweep over the state for
/// the run instead of three per CZ (a scaling and two column swaps), which were a third of a noisy 6-qubit
/// GridWorld update.
fn cz_run<T: Real, V: Arith<T>, const D: usize>(c: &mut [[V; D]; D], twos: &[Two<T>], n: usize, transpose: bool) {
    /// CZs prepared at a time: their weights stay in registers and cache beside the row.
    const CHUNK: usize = 8;
    let one = V::lift(T::one());
    let mut prep = [(0usize, 0usize, [[one; 4]; 4]); CHUNK];
    let mut at = if transpose { twos.len() } else { 0 };
    while if transpose { at > 0 } else { at < twos.len() } {
        let len = if transpose { at.min(CHUNK) } else { (twos.len() - at).min(CHUNK) };
        let chunk = if transpose { &twos[at - len..at] } else { &twos[at..at + len] };
        for (k, p) in prep[..len].iter_mut().enumerate() {
            // In the order the rows meet them.
            let two = &chunk[if transpose { len - 1 - k } else { k }];
            let (ma, mb) = (bit(n, two.a as usize), bit(n, two.b as usize));
            let w = two.cz_weights();
            *p = (ma.max(mb), ma.min(mb), w.map(|r| r.map(V::lift)));
        }
        for (x, row) in c.iter_mut().enumerate() {
            for &(hi, lo, ref w) in &prep[..len] {
                let f = &w[2 * (x & hi != 0) as usize + (x & lo != 0) as usize];
                let class = |z: usize| 2 * (z & hi != 0) as usize + (z & lo != 0) as usize;
                let mu = if x & lo != 0 { hi } else { 0 } | if x & hi != 0 { lo } else { 0 };
                if mu == 0 {
                    for (z, e) in row.iter_mut().enumerate() {
                        *e = *e * f[class(z)];
                    }
                    continue;
                }
                // Pairs `z`, `y = z ⊕ μ` with the top bit of μ clear in `z`. Forward: new[y] = f(z)·old[z];
                // transposed: new[z] = f(z)·old[y] (as `cz`'s scaling before or after its swaps).
                let t = 1usize << (usize::BITS - 1 - mu.leading_zeros());
                for base in (0..D).step_by(2 * t) {
                    for z in base..base + t {
                        let y = z ^ mu;
                        let (a, b) = (row[z], row[y]);
                        if transpose {
                            row[z] = b * f[class(z)];
                            row[y] = a * f[class(y)];
                        } else {
                            row[y] = a * f[class(z)];
                            row[z] = b * f[class(y)];
                        }
                    }
                }
            }
        }
        if transpose {
            at -= len;
        } else {
            at += len;
        }
    }
}

/// The CZs of one step one at a time with [`cz`] (`transpose`: their transposes in reverse order), the form
/// [`cz_run`] is checked against.
fn cz_steps<T: Real, V: Arith<T>, const D: usize>(c: &mut [[V; D]; D], twos: &[Two<T>], transpose: bool) {
    let n = qubits_of(D);
    for k in 0..twos.len() {
        let t = &twos[if transpose { twos.len() - 1 - k } else { k }];
        let (ma, mb) = (bit(n, t.a as usize), bit(n, t.b as usize));
        cz(c, ma.max(mb), ma.min(mb), t, transpose);
    }
}

/// Applies the Clifford step starting at `twos[ti]`: its run of CZs, another gate by 16-entry groups.
#[inline]
fn clifford<T: Real, V: Arith<T>, const D: usize>(c: &mut [[V; D]; D], twos: &[Two<T>], ti: usize, transpose: bool) {
    let two = &twos[ti];
    let n = qubits_of(D);
    if two.kind == TwoKind::Cz {
        let run = &twos[ti..ti + two.run as usize];
        // Up to 4 qubits a row is too short for the run's per-entry classes to pay: three vectorised sweeps
        // with constant masks per CZ are faster there (the same bits either way).
        if D <= 16 {
            cz_steps(c, run, transpose);
        } else {
            cz_run(c, run, n, transpose);
        }
    } else {
        monomial(c, bit(n, two.a as usize), bit(n, two.b as usize), two, transpose);
    }
}

/// Scales every entry by `fa` where qubit bit `ma` is not I and by `fb` where `mb` is not I.
fn scale2<T: Real, V: Arith<T>, const D: usize>(c: &mut [[V; D]; D], ma: usize, mb: usize, fa: T, fb: T) {
    if fa == T::one() && fb == T::one() {
        return;
    }
    let (fa, fb) = (V::lift(fa), V::lift(fb));
    for (x, row) in c.iter_mut().enumerate() {
        for (z, e) in row.iter_mut().enumerate() {
            let s = x | z;
            if s & ma != 0 {
                *e = *e * fa;
            }
            if s & mb != 0 {
                *e = *e * fb;
            }
        }
    }
}

/// Scales every entry that is not I on both qubits by `f` (two-qubit depolarizing).
fn scale_pair<T: Real, V: Arith<T>, const D: usize>(c: &mut [[V; D]; D], m: usize, f: T) {
    if f == T::one() {
        return;
    }
    let f = V::lift(f);
    for (x, row) in c.iter_mut().enumerate() {
        for (z, e) in row.iter_mut().enumerate() {
            if (x | z) & m != 0 {
                *e = *e * f;
            }
        }
    }
}

/// Sign `s_P` in `U P U† = cos φ·P + s_P sin φ·Q` for `U = exp(−iφG/2)`, `G` the Z-type Pauli of mask `g`,
/// `P = P(x, z)` anticommuting with it and `Q = P(x, z ⊕ g)`.
#[inline(always)]
fn zsign(g: usize, x: usize, z: usize) -> bool {
    let a = (g & x & !z).count_ones();
    let b = (g & x & z).count_ones();
    ((a + 3 * b + 3) / 2).is_multiple_of(2)
}

/// `exp(−iφG/2)` for the Z-type Pauli `G` of basis mask `g`, given `cos φ`, `sin φ`.
fn zrot<T, V: Arith<T>, const D: usize>(c: &mut [[V; D]; D], g: usize, co: V, si: V) {
    let top = 1usize << (usize::BITS - 1 - g.leading_zeros());
    for (x, row) in c.iter_mut().enumerate() {
        if (x & g).count_ones().is_multiple_of(2) {
            continue;
        }
        for z in 0..D {
            if z & top != 0 {
                continue;
            }
            let s = if zsign(g, x, z) { si } else { -si };
            let (p, q) = (row[z], row[z ^ g]);
            row[z] = co * p - s * q;
            row[z ^ g] = co * q + s * p;
        }
    }
}

/// `λᵀ K_G c` for the generator `K_G` of [`zrot`].
fn zrot_trace<T: Real, V: Arith<T>, const D: usize>(c: &[[V; D]; D], l: &[[V; D]; D], g: usize) -> V {
    let top = 1usize << (usize::BITS - 1 - g.leading_zeros());
    let mut acc = V::lift(T::zero());
    for (x, (crow, lrow)) in c.iter().zip(l.iter()).enumerate() {
        if (x & g).count_ones().is_multiple_of(2) {
            continue;
        }
        for z in 0..D {
            if z & top != 0 {
                continue;
            }
            let t = lrow[z ^ g] * crow[z] - lrow[z] * crow[z ^ g];
            acc = if zsign(g, x, z) { acc + t } else { acc - t };
        }
    }
    acc
}

/// CPhase(θ) = e^{iθ/4}·RZ_a(θ/2)·RZ_b(θ/2)·exp(iθ/4·Z_aZ_b), given `cos θ/2`, `sin θ/2` (`sign` −1 inverts).
fn cphase<T, V: Arith<T>, const D: usize>(c: &mut [[V; D]; D], ma: usize, mb: usize, co: V, si: V) {
    zrot::<T, V, D>(c, ma, co, si);
    zrot::<T, V, D>(c, mb, co, si);
    zrot::<T, V, D>(c, ma | mb, co, -si);
}

/// Workspace of the Pauli-basis engine for `n = log2(D)` qubits with `K ≥ 1` checkpoints: `(K + 2)·D²` reals.
pub struct PauliTape<T, const D: usize, const K: usize> {
    c: [[T; D]; D],
    lambda: [[T; D]; D],
    checkpoints: [[[T; D]; D]; K],
    /// The step each checkpoint was taken before.
    checkpoint_step: [usize; K],
    segment: usize,
    steps: usize,
}

impl<T: Real, const D: usize, const K: usize> PauliTape<T, D, K> {
    const VALID: () = assert!(K >= 1, "a Pauli tape needs at least one checkpoint");
    /// Number of qubits.
    pub const QUBITS: usize = qubits_of(D);

    /// An empty tape. Place large ones in a `Box` or a static.
    pub fn new() -> Self {
        let () = Self::VALID;
        PauliTape {
            c: [[T::zero(); D]; D],
            lambda: [[T::zero(); D]; D],
            checkpoints: [[[T::zero(); D]; D]; K],
            checkpoint_step: [0; K],
            segment: 1,
            steps: 0,
        }
    }

    /// The Pauli coefficients `c[x][z] = ⟨P(x, z)⟩` after the last forward pass, before the final pending
    /// depolarizing factors (which the observables apply).
    pub fn coefficients(&self) -> &[[T; D]; D] {
        &self.c
    }

    fn check<const CAP: usize>(prog: &PauliProgram<T, CAP>, observables: &[PauliString], out: &[T]) -> Result<()> {
        if !prog.bound {
            return Err(Error::LengthMismatch { got: 0, expected: prog.n_ops });
        }
        if prog.n != Self::QUBITS {
            return Err(Error::LengthMismatch { got: Self::QUBITS, expected: prog.n });
        }
        if out.len() != observables.len() {
            return Err(Error::LengthMismatch { got: out.len(), expected: observables.len() });
        }
        for o in observables {
            if o.min_qubits() > prog.n {
                return Err(Error::QubitOutOfRange { qubit: o.min_qubits() - 1, qubits: prog.n });
            }
        }
        Ok(())
    }

    fn scale_of<const CAP: usize>(prog: &PauliProgram<T, CAP>, p: &PauliString) -> T {
        let support = p.x | p.z;
        (0..prog.n).filter(|q| support >> q & 1 == 1).fold(T::one(), |f, q| f * prog.final_scale[q])
    }

    fn apply_step<const CAP: usize>(prog: &PauliProgram<T, CAP>, c: &mut [[T; D]; D], step: Step) {
        let n = Self::QUBITS;
        match step {
            Step::Block(bi) => {
                let b = prog.block(bi);
                let a = prog.block_map(b);
                block_forward::<T, T, D>(c, bit(n, b.q as usize), &a.m, (!a.is_unital()).then_some(&a.t));
            }
            Step::Two(ti) => {
                let two = &prog.twos[ti as usize];
                let (ma, mb) = (bit(n, two.a as usize), bit(n, two.b as usize));
                match two.kind {
                    TwoKind::CPhase { op } => {
                        let (co, si) = prog.cs[op as usize];
                        scale2(c, ma, mb, two.pre[0], two.pre[1]);
                        cphase::<T, T, D>(c, ma, mb, co, si);
                        scale_pair(c, ma | mb, two.post);
                    }
                    _ => clifford(c, &prog.twos, ti as usize, false),
                }
            }
        }
    }

    /// Runs a bound program from |0…0⟩, keeping checkpoints, and writes `⟨O_k⟩` to `out`.
    pub fn forward<const CAP: usize>(
        &mut self,
        prog: &PauliProgram<T, CAP>,
        observables: &[PauliString],
        out: &mut [T],
    ) -> Result<()> {
        Self::check(prog, observables, out)?;
        let steps = &prog.steps.as_flattened()[..prog.n_steps];
        self.steps = steps.len();
        // Only the states before steps with gradients are kept (every one if K allows).
        let needed = steps.iter().filter(|s| prog.needs_state(**s)).count();
        self.segment = needed.div_ceil(K).max(1);
        // |0…0⟩: ⟨P⟩ = 1 for every product of I and Z, 0 otherwise.
        self.c = [[T::zero(); D]; D];
        self.c[0] = [T::one(); D];
        let mut j = 0;
        for (i, &step) in steps.iter().enumerate() {
            if prog.needs_state(step) {
                if j % self.segment == 0 {
                    self.checkpoints[j / self.segment] = self.c;
                    self.checkpoint_step[j / self.segment] = i;
                }
                j += 1;
            }
            Self::apply_step(prog, &mut self.c, step);
        }
        let n = Self::QUBITS;
        for (o, p) in out.iter_mut().zip(observables) {
            let (xm, zm) = p.basis_masks(n);
            *o = self.c[xm][zm] * Self::scale_of(prog, p);
        }
        Ok(())
    }

    /// Adds `∂/∂params Σ_k weights[k]·⟨O_k⟩` to `grad` for the last [`PauliTape::forward`] of `prog` (compiled
    /// for the problem's circuit, parameters and noise, and bound to its inputs).
    pub fn backward<const CAP: usize>(
        &mut self,
        prog: &PauliProgram<T, CAP>,
        problem: &Problem<'_, T, CAP>,
        weights: &[T],
        grad: &mut [T],
    ) -> Result<()> {
        let Problem { circuit, params, inputs, observables, .. } = *problem;
        Self::check(prog, observables, weights)?;
        // `bind` checked the values; the gradient only indexes them.
        if params.len() < circuit.param_len() || inputs.len() < circuit.input_len() {
            return Err(Error::LengthMismatch { got: params.len(), expected: circuit.param_len() });
        }
        if grad.len() < circuit.param_len() {
            return Err(Error::LengthMismatch { got: grad.len(), expected: circuit.param_len() });
        }
        if prog.n_steps != self.steps || circuit.ops().len() != prog.n_ops {
            return Err(Error::LengthMismatch { got: prog.n_steps, expected: self.steps });
        }
        self.seed_adjoint(prog, observables, weights);
        let steps = &prog.steps.as_flattened()[..prog.n_steps];
        let mut sink = GradSink { ops: circuit.ops(), dfac: &prog.dfac, inputs, grad };
        let mut j = steps.iter().filter(|s| prog.needs_state(**s)).count();
        for i in (0..steps.len()).rev() {
            let step = steps[i];
            let (seg, from_checkpoint) = if prog.needs_state(step) {
                j -= 1;
                self.restore_state(prog, steps, i, j)
            } else {
                (0, false)
            };
            match step {
                Step::Block(bi) => {
                    let state = if from_checkpoint { &self.checkpoints[seg] } else { &self.c };
                    block_step_backward(prog, prog.block(bi), state, &mut self.lambda, &mut sink);
                }
                Step::Two(ti) => {
                    let two = &prog.twos[ti as usize];
                    match two.kind {
                        TwoKind::CPhase { op } => {
                            if from_checkpoint {
                                self.c = self.checkpoints[seg];
                            }
                            cphase_step_backward(prog, two, op, &mut self.c, &mut self.lambda, &mut sink);
                        }
                        _ => clifford(&mut self.lambda, &prog.twos, ti as usize, true),
                    }
                }
            }
        }
        Ok(())
    }

    /// `λ = Σ_k w_k·s_k·P_k`, `s_k` the final pending factors on `O_k`'s support (the adjoint after the last step).
    fn seed_adjoint<const CAP: usize>(
        &mut self,
        prog: &PauliProgram<T, CAP>,
        observables: &[PauliString],
        weights: &[T],
    ) {
        let n = Self::QUBITS;
        self.lambda = [[T::zero(); D]; D];
        for (p, &w) in observables.iter().zip(weights) {
            let (xm, zm) = p.basis_masks(n);
            self.lambda[xm][zm] = self.lambda[xm][zm] + w * Self::scale_of(prog, p);
        }
    }

    /// The state before step `i`, the `j`-th step that needs one: its checkpoint (returned as `(segment, true)`),
    /// or recomputed into `c` from its segment's checkpoint (`(segment, false)`).
    fn restore_state<const CAP: usize>(
        &mut self,
        prog: &PauliProgram<T, CAP>,
        steps: &[Step],
        i: usize,
        j: usize,
    ) -> (usize, bool) {
        let seg = j / self.segment;
        let from_checkpoint = j.is_multiple_of(self.segment);
        if !from_checkpoint {
            self.c = self.checkpoints[seg];
            for &s in &steps[self.checkpoint_step[seg]..i] {
                Self::apply_step(prog, &mut self.c, s);
            }
        }
        (seg, from_checkpoint)
    }
}

/// Where the gradient formulas put a gate's `∂L/∂angle` (one sample's value).
trait Sink<T> {
    fn add(&mut self, op: u16, g: T);
}

/// One sample's sink: through the gate's angle source (and the bound encoding's derivative) into `grad`.
struct GradSink<'a, T> {
    ops: &'a [Op<T>],
    dfac: &'a [T],
    inputs: &'a [T],
    grad: &'a mut [T],
}

impl<T: Real> Sink<T> for GradSink<'_, T> {
    #[inline]
    fn add(&mut self, op: u16, g: T) {
        super::accumulate(&self.ops[op as usize], g, self.dfac[op as usize], self.inputs, self.grad);
    }
}

/// A block step backwards: `λ ← Aᵀλ`, and the gradients of its gates from `c` (the state before it) and `λ`.
fn block_step_backward<T: Real, const D: usize, const CAP: usize>(
    prog: &PauliProgram<T, CAP>,
    b: &Block,
    c: &[[T; D]; D],
    lambda: &mut [[T; D]; D],
    sink: &mut GradSink<'_, T>,
) {
    let m = bit(qubits_of(D), b.q as usize);
    let map = prog.block_map(b);
    if !b.general {
        let wb = block_backward_rotation(c, lambda, m, &map.m, b.trainable);
        if b.trainable {
            // ω at the block's output: (Rc)×(Rλ) = R(c×λ) for a rotation R.
            let w = ptm::apply(&map.m, wb);
            prog.compiled_direction_grads(b, w, sink);
            if b.split != NO_SPLIT {
                prog.walked_direction_grads(b, w, &prog.cs, sink);
            }
        }
    } else if !b.trainable {
        block_transpose::<T, T, D>(lambda, m, &map.m, &map.t);
    } else {
        let (sm, sv) = block_backward_general::<T, T, D>(c, lambda, m, &map.m, &map.t);
        prog.general_block_grads(b, &sm, &sv, &prog.cs, sink);
    }
}

/// A CPhase step backwards: `c` (the state before it) and `λ` (after it) are taken to the rotation's sides of its
/// folded factors, its gradient `½(λᵀK_a c + λᵀK_b c − λᵀK_ab c)` read there, and `λ` taken through the rest.
fn cphase_step_backward<T: Real, const D: usize, const CAP: usize>(
    prog: &PauliProgram<T, CAP>,
    two: &Two<T>,
    op: u16,
    c: &mut [[T; D]; D],
    lambda: &mut [[T; D]; D],
    sink: &mut GradSink<'_, T>,
) {
    let n = qubits_of(D);
    let (ma, mb) = (bit(n, two.a as usize), bit(n, two.b as usize));
    let (co, si) = prog.cs[op as usize];
    scale2(c, ma, mb, two.pre[0], two.pre[1]);
    scale_pair(lambda, ma | mb, two.post);
    cphase::<T, T, D>(lambda, ma, mb, co, -si);
    if !matches!(sink.ops[op as usize].angle, Angle::Fixed(_)) {
        let half = T::of(0.5);
        let g =
            half * zrot_trace(c, lambda, ma) + half * zrot_trace(c, lambda, mb) - half * zrot_trace(c, lambda, ma | mb);
        sink.add(op, g);
    }
    scale2(lambda, ma, mb, two.pre[0], two.pre[1]);
}

// The three gradient formulas of a block, given its correlations with the adjoint.
impl<T: Real, const CAP: usize> PauliProgram<T, CAP> {
    fn block_atoms(&self, b: &Block) -> &[Atom<T>] {
        &self.atoms.as_flattened()[b.atoms.0 as usize..b.atoms.1 as usize]
    }

    /// A rotation block's gates from its last encoded rotation on: `∂L/∂θ_k = (Q_k e_k)·ω` with `ω` the block's
    /// correlation at its output and the direction `Q_k e_k` (column `axis` of the rotations after gate k)
    /// compiled.
    fn compiled_direction_grads(&self, b: &Block, w: [T; 3], sink: &mut impl Sink<T>) {
        for gr in &self.grads[b.grads.0 as usize..b.grads.1 as usize] {
            let g = gr.v[0] * w[0] + gr.v[1] * w[1] + gr.v[2] * w[2];
            sink.add(gr.op, g);
        }
    }

    /// A rotation block's gates before its last encoded rotation: the same formula, each direction built for
    /// the bound sample by walking back from the rotation after that encoded one (`tail`).
    fn walked_direction_grads(&self, b: &Block, w: [T; 3], cs: &[(T, T); CAP], sink: &mut impl Sink<T>) {
        let atoms = self.block_atoms(b);
        let split = b.split as usize;
        let mut cur = self.mats.as_flattened()[b.tail as usize].m;
        if let Some((_, axis, c, s)) = Self::atom_cs(&atoms[split], cs) {
            ptm::rotate_columns(&mut cur, axis, c, s);
        }
        for atom in atoms[..split].iter().rev() {
            match Self::atom_cs(atom, cs) {
                None => {
                    if let Atom::Static(mi) = *atom {
                        cur = ptm::mul(&cur, &self.mats.as_flattened()[mi as usize].m);
                    }
                }
                Some((op, axis, c, s)) => {
                    let g = cur[0][axis] * w[0] + cur[1][axis] * w[1] + cur[2][axis] * w[2];
                    sink.add(op, g);
                    ptm::rotate_columns(&mut cur, axis, c, s);
                }
            }
        }
    }

    /// A block holding channels (not a rotation): for gate k with `P` the maps up to it and `Q` those after,
    /// `∂L/∂θ_k = Σ_rj (Q K P)[r][j]·S[j][r] + Σ_r (Q K t_P)[r]·s[r]`, `K = [e_axis]×` and `S`, `s` the
    /// block's correlations (`c` before, `λ` after).
    fn general_block_grads(&self, b: &Block, sm: &Mat3<T>, sv: &[T; 3], cs: &[(T, T); CAP], sink: &mut impl Sink<T>) {
        let atoms = self.block_atoms(b);
        for (k, atom) in atoms.iter().enumerate() {
            let Some((op, axis, _, _)) = Self::atom_cs(atom, cs) else { continue };
            let mut p = Affine::identity();
            for a in &atoms[..=k] {
                p = self.atom_map(a, cs).after(&p);
            }
            let mut q = ptm::identity::<T>();
            for a in &atoms[k + 1..] {
                q = ptm::mul(&self.atom_map(a, cs).m, &q);
            }
            // K = [e_axis]×: (K M)[u] = −M[v], (K M)[v] = M[u].
            let (u, v) = ptm::plane(axis);
            let mut kp = [[T::zero(); 3]; 3];
            let mut kt = [T::zero(); 3];
            kp[u] = [-p.m[v][0], -p.m[v][1], -p.m[v][2]];
            kp[v] = p.m[u];
            kt[u] = -p.t[v];
            kt[v] = p.t[u];
            let mm = ptm::mul(&q, &kp);
            let mv = ptm::apply(&q, kt);
            let mut g = T::zero();
            for r in 0..3 {
                for j in 0..3 {
                    g = g + mm[r][j] * sm[j][r];
                }
                g = g + mv[r] * sv[r];
            }
            sink.add(op, g);
        }
    }
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize> CompiledEngine<T, CAP> for PauliTape<T, D, K> {
    type Program = PauliProgram<T, CAP>;

    fn handles(_: &NoiseModel<T>) -> bool {
        // Every valid noise model compiles, unless one of its channels has no affine Pauli-basis map.
        true
    }
    #[inline]
    fn matches(program: &Self::Program, problem: &Problem<'_, T, CAP>) -> bool {
        program.matches(problem.circuit, problem.params, &problem.noise)
    }
    fn compile(program: &mut Self::Program, problem: &Problem<'_, T, CAP>) -> Result<()> {
        program.compile_into(problem.circuit, problem.params, &problem.noise)
    }
    #[inline]
    fn bind(program: &mut Self::Program, problem: &Problem<'_, T, CAP>) -> Result<()> {
        program.bind(problem.circuit, problem.params, problem.inputs)
    }
    #[inline]
    fn forward(&mut self, program: &Self::Program, problem: &Problem<'_, T, CAP>, out: &mut [T]) -> Result<()> {
        PauliTape::forward(self, program, problem.observables, out)
    }
    #[inline]
    fn backward(
        &mut self,
        program: &Self::Program,
        problem: &Problem<'_, T, CAP>,
        weights: &[T],
        grad: &mut [T],
    ) -> Result<()> {
        PauliTape::backward(self, program, problem, weights, grad)
    }
}

impl<T: Real, const D: usize, const K: usize> Default for PauliTape<T, D, K> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fast::lanes::Lanes;

    /// A state and a run of noisy CZs (every pair order, both bit orders, runs longer than a chunk) from a
    /// small deterministic generator.
    fn case<const D: usize>(seed: u64, len: usize) -> ([[f64; D]; D], [Two<f64>; 20]) {
        let mut r = seed;
        let mut next = move || {
            r ^= r << 13;
            r ^= r >> 7;
            r ^= r << 17;
            (r >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut c = [[0.0; D]; D];
        for e in c.as_flattened_mut() {
            *e = 2.0 * next() - 1.0;
        }
        let n = qubits_of(D);
        let mut twos = [Two { a: 0, b: 1, kind: TwoKind::Cz, pre: [1.0; 2], post: 1.0, run: 1 }; 20];
        for t in twos[..len].iter_mut() {
            let a = (next() * n as f64) as usize % n;
            let b = (a + 1 + (next() * (n - 1) as f64) as usize % (n - 1)) % n;
            *t = Two {
                a: a as u8,
                b: b as u8,
                kind: TwoKind::Cz,
                pre: [1.0 - 0.1 * next(), 1.0 - 0.1 * next()],
                post: 1.0 - 0.05 * next(),
                run: 1,
            };
        }
        (c, twos)
    }

    fn check<const D: usize>() {
        for (seed, len) in [(1, 1), (2, 3), (3, 8), (4, 9), (5, 20)] {
            let (c0, twos) = case::<D>(seed, len);
            for transpose in [false, true] {
                let (mut a, mut b) = (c0, c0);
                cz_steps(&mut a, &twos[..len], transpose);
                cz_run(&mut b, &twos[..len], qubits_of(D), transpose);
                let same = |x: &[[f64; D]; D], y: &[[f64; D]; D]| {
                    x.as_flattened().iter().zip(y.as_flattened()).all(|(u, v)| u.to_bits() == v.to_bits())
                };
                assert!(same(&a, &b), "D = {D}, seed {seed}, {len} CZs, transpose {transpose}");
                assert!(!same(&c0, &b), "the run moved nothing");
                // The batch's lanes, each its own state.
                let lanes = |c: &[[f64; D]; D]| c.map(|r| r.map(|v| Lanes::<f64, 4>([v, -v, 0.5 * v, v + 0.5])));
                let (mut la, mut lb) = (lanes(&c0), lanes(&c0));
                cz_steps(&mut la, &twos[..len], transpose);
                cz_run(&mut lb, &twos[..len], qubits_of(D), transpose);
                let lanes_same = la
                    .as_flattened()
                    .iter()
                    .zip(lb.as_flattened())
                    .all(|(u, v)| u.0.map(f64::to_bits) == v.0.map(f64::to_bits));
                assert!(lanes_same, "lanes: D = {D}, seed {seed}, {len} CZs, transpose {transpose}");
            }
        }
    }

    #[test]
    fn a_run_of_czs_row_by_row_gives_the_bits_of_one_cz_at_a_time() {
        check::<4>();
        check::<8>();
        check::<32>();
        check::<64>();
    }
}
