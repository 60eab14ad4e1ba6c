//! The noiseless exact engine: a statevector with fused single-qubit blocks.
//!
//! A [`StateProgram`] fuses every run of single-qubit gates on a qubit between two-qubit gates into one 2×2
//! unitary (static parts multiplied once per parameter vector, encoded rotations per sample), merges
//! consecutive diagonal two-qubit gates (CZ, CPhase) into one pass of sign flips and phases, starts from the
//! product state the first blocks make, and skips final blocks on qubits no observable reads.
//!
//! Gradients by the adjoint method: the state is undone block by block (gates are unitary) while the adjoint
//! travels back, and one correlation per block gives all its gates' gradients:
//! `∂L/∂θ_k = (R_{k−1}ᵀ e_k) · ω` with `ω_j = Im Σ_g ⟨λ_g|σ_j|ψ_g⟩` before the block and `R_{k−1}` the
//! Bloch rotation of the block's gates before gate `k`.
//!
//! One sample and a batch run the same code: the binding, the stepping loop (which steps run, states kept or
//! undone) and every kernel are written once over `Lanes<T, L>`, one value per sample with element-wise
//! arithmetic. [`FastStateTape`] is that engine with one lane, [`BatchStateTape`] with `L`; every lane
//! evaluates exactly the scalar expressions, so a batch gives the bits of its samples run one at a time.

use super::isa::vectorized;
pub(crate) use super::lanes::Lanes;
use super::ptm::{self, Mat3};
use super::{axis_of, same, source, Grad, Source, NO_SPLIT};
use crate::error::{Error, Result};
use crate::sim::circuit::{Angle, Circuit, Op, MAX_QUBITS};
use crate::sim::complex::{mat2_mul, Mat2, C};
use crate::sim::gate::GateKind;
use crate::sim::noise::NoiseModel;
use crate::sim::pauli::{i_power, PauliString};
use crate::sim::problem::Problem;
use crate::sim::state::{bit, qubits_of};
use crate::Real;

mod batch;
pub use batch::BatchStateTape;

const SCRATCH: usize = 16;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Step {
    Block(u16),
    Diagonal(u16),
    Cnot(u8, u8),
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Block {
    q: u8,
    trainable: bool,
    /// No later step touches the qubit: skipped when no observable reads it.
    last: bool,
    /// Index of its matrix in `mats` when it has no encoded rotations, else `NO_SPLIT`.
    map: u16,
    /// Its index in `dynamic_blocks` (and in a [`Binding`]'s matrices) when it has encoded rotations (its
    /// matrix differs per sample), else `NO_SPLIT`.
    dynamic: u16,
    atoms: (u16, u16),
    parts: (u16, u16),
    /// The gates with compiled gradient directions, the atom of the last encoded rotation (earlier gates
    /// walk from it per sample) and the Bloch rotation after it (in `mats`).
    grads: (u16, u16),
    split: u16,
    tail: u16,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Atom<T> {
    /// A fused static unitary (index in `mats`) and its Bloch rotation (index in `rots`).
    Static(u16, u16),
    /// `c`, `s`: cosine and sine of half the angle.
    Gate { op: u16, axis: u8, dynamic: bool, c: T, s: T },
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Part {
    Static(u16),
    Dynamic { op: u16, axis: u8 },
}

/// A block with encoded rotations: its parts, and `(op, axis, static matrix)` when it is `S·R(op)`.
type DynamicBlock = ((u16, u16), Option<(u16, u8, u16)>);

/// One diagonal two-qubit gate of a merged run: CZ (`op = None`) or a CPhase.
#[derive(Clone, Copy, Debug, PartialEq)]
struct DiagGate {
    a: u8,
    b: u8,
    cphase: Option<u16>,
}

/// The compiled steps of a noiseless circuit for one parameter vector: what every sample shares.
#[derive(Clone, Debug)]
struct Plan<T, const CAP: usize> {
    n: usize,
    n_ops: usize,
    steps: [[Step; 2]; CAP],
    n_steps: usize,
    /// Leading blocks on distinct qubits, applied to |0…0⟩ as a product state.
    initial: usize,
    blocks: [[Block; 2]; CAP],
    n_blocks: usize,
    atoms: [[Atom<T>; 3]; CAP],
    n_atoms: usize,
    parts: [[Part; 3]; CAP],
    n_parts: usize,
    mats: [[Mat2<T>; 2]; CAP],
    n_mats: usize,
    rots: [Mat3<T>; CAP],
    n_rots: usize,
    /// Diagonal runs: their gates, and the amplitudes their CZs negate (bit j; when n ≤ 6).
    runs: [(u16, u16, u64); CAP],
    n_runs: usize,
    diags: [DiagGate; CAP],
    n_diags: usize,
    grads: [Grad<T>; CAP],
    n_grads: usize,
    dynamic: [u16; CAP],
    /// The angle source of each dynamic op and whether it is a CPhase (which takes the full angle).
    dynamic_angle: [(Angle<T>, bool); CAP],
    n_dynamic: usize,
    /// Blocks with encoded rotations: parts, and the common form `S·R(op)` when it applies.
    dynamic_blocks: [DynamicBlock; CAP],
    n_dynamic_blocks: usize,
    /// Per op: the parameter a trainable gate read; or (`key_params`) the parameter vector itself.
    key: [T; CAP],
    key_params: Option<usize>,
    valid: bool,
}

/// A noiseless circuit compiled for one parameter vector; bind a sample with [`StateProgram::bind`].
#[derive(Clone, Debug)]
pub struct StateProgram<T, const CAP: usize> {
    plan: Plan<T, CAP>,
    /// The sample of the last [`StateProgram::bind`] (a [`BatchStateTape`] keeps its own).
    sample: Binding<T, CAP, 1>,
    bound: bool,
}
#[derive(Clone, Copy)]
struct Open<T> {
    atoms: [Atom<T>; SCRATCH],
    len: usize,
    run: Mat2<T>,
    run_set: bool,
    trainable: bool,
}

impl<T: Real> Open<T> {
    fn new() -> Self {
        Open { atoms: [Atom::Static(0, 0); SCRATCH], len: 0, run: id2(), run_set: false, trainable: false }
    }
}

fn id2<T: Real>() -> Mat2<T> {
    let (o, z) = (crate::sim::complex::one(), crate::sim::complex::zero());
    [[o, z], [z, o]]
}

/// The matrix of RX/RY/RZ from `cos θ/2`, `sin θ/2`.
#[inline]
fn rotation<T: Real>(axis: usize, c: T, s: T) -> Mat2<T> {
    let z = T::zero();
    match axis {
        0 => [[C::new(c, z), C::new(z, -s)], [C::new(z, -s), C::new(c, z)]],
        1 => [[C::new(c, z), C::new(-s, z)], [C::new(s, z), C::new(c, z)]],
        _ => [[C::new(c, -s), C::new(z, z)], [C::new(z, z), C::new(c, s)]],
    }
}

/// `R_axis · u` without a full product (column by column, returned whole rather than patched into a copy of
/// `u`, which the caller has often just stored).
#[inline]
fn rotate<T: Real>(u: &Mat2<T>, axis: usize, c: T, s: T) -> Mat2<T> {
    let col = |a: C<T>, b: C<T>| -> [C<T>; 2] {
        match axis {
            0 => [C::new(c * a.re + s * b.im, c * a.im - s * b.re), C::new(c * b.re + s * a.im, c * b.im - s * a.re)],
            1 => [a * c - b * s, a * s + b * c],
            _ => [a * C::new(c, -s), b * C::new(c, s)],
        }
    };
    let ([r00, r10], [r01, r11]) = (col(u[0][0], u[1][0]), col(u[0][1], u[1][1]));
    [[r00, r01], [r10, r11]]
}

/// `u · R_axis` without a full product.
#[inline]
fn rotate_right<T: Real>(u: &Mat2<T>, axis: usize, c: T, s: T) -> Mat2<T> {
    let row = |[a, b]: [C<T>; 2]| -> [C<T>; 2] {
        match axis {
            0 => [C::new(c * a.re + s * b.im, c * a.im - s * b.re), C::new(c * b.re + s * a.im, c * b.im - s * a.re)],
            1 => [a * c + b * s, b * c - a * s],
            _ => [a * C::new(c, -s), b * C::new(c, s)],
        }
    };
    [row(u[0]), row(u[1])]
}

fn cap_err<const CAP: usize>(what: usize) -> Error {
    Error::CapacityExceeded { capacity: what * CAP }
}
impl<T: Real, const CAP: usize> Plan<T, CAP> {
    fn new() -> Self {
        let z = crate::sim::complex::zero();
        let block = Block {
            q: 0,
            trainable: false,
            last: false,
            map: 0,
            dynamic: NO_SPLIT,
            atoms: (0, 0),
            parts: (0, 0),
            grads: (0, 0),
            split: NO_SPLIT,
            tail: 0,
        };
        Plan {
            n: 0,
            n_ops: 0,
            steps: [[Step::Block(0); 2]; CAP],
            n_steps: 0,
            initial: 0,
            blocks: [[block; 2]; CAP],
            n_blocks: 0,
            atoms: [[Atom::Static(0, 0); 3]; CAP],
            n_atoms: 0,
            parts: [[Part::Static(0); 3]; CAP],
            n_parts: 0,
            mats: [[[[z; 2]; 2]; 2]; CAP],
            n_mats: 0,
            rots: [ptm::identity(); CAP],
            n_rots: 0,
            runs: [(0, 0, 0); CAP],
            n_runs: 0,
            diags: [DiagGate { a: 0, b: 0, cphase: None }; CAP],
            n_diags: 0,
            grads: [Grad { op: 0, v: [T::zero(); 3] }; CAP],
            n_grads: 0,
            dynamic: [0; CAP],
            dynamic_angle: [(Angle::Fixed(T::zero()), false); CAP],
            n_dynamic: 0,
            dynamic_blocks: [((0, 0), None); CAP],
            n_dynamic_blocks: 0,
            key: [T::zero(); CAP],
            key_params: None,
            valid: false,
        }
    }

    /// Whether this program was compiled from `circuit` (same number of ops) and `params` (bit for bit).
    fn matches(&self, circuit: &Circuit<T, CAP>, params: &[T]) -> bool {
        if !self.valid || self.n_ops != circuit.ops().len() {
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

    fn compile_into(&mut self, circuit: &Circuit<T, CAP>, params: &[T]) -> Result<()> {
        self.valid = false;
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
        self.n_rots = 0;
        self.n_runs = 0;
        self.n_diags = 0;
        self.n_grads = 0;
        self.n_dynamic = 0;
        self.n_dynamic_blocks = 0;
        let mut open = [Open::<T>::new(); MAX_QUBITS];
        // The open run of diagonal two-qubit gates: its first gate and the qubits it touches.
        let mut run: Option<(usize, u32)> = None;
        for (i, op) in circuit.ops().iter().enumerate() {
            self.key[i] = match op.angle {
                Angle::Param(p) => params[p as usize],
                _ => T::zero(),
            };
            let [a, b] = op.qubit_pair();
            if op.kind.arity() == 1 {
                match (axis_of(op.kind), source(op)) {
                    (Some(axis), Source::Param) => {
                        let (s, c) = (circuit.angle_of(op, params, &[]) * T::of(0.5)).sin_cos();
                        self.gate(&mut open[a], a, &mut run, Atom::Gate { op: i as u16, axis, dynamic: false, c, s })?;
                    }
                    (Some(axis), Source::Encoded) => {
                        self.push_dynamic(i, op.angle, false)?;
                        let atom = Atom::Gate { op: i as u16, axis, dynamic: true, c: T::one(), s: T::zero() };
                        self.gate(&mut open[a], a, &mut run, atom)?;
                    }
                    _ => {
                        let angle = match op.angle {
                            Angle::Fixed(x) => x,
                            _ => T::zero(),
                        };
                        let m =
                            op.kind.resolve(angle, circuit.unitary_of(op)).matrix().ok_or(Error::UnsupportedChannel)?;
                        let o = &mut open[a];
                        o.run = mat2_mul(&m, &o.run);
                        o.run_set = true;
                    }
                }
            } else {
                let diagonal = matches!(op.kind, GateKind::Cz | GateKind::CPhase);
                let support = 1u32 << a | 1u32 << b;
                if !diagonal {
                    self.close_run(&mut run)?;
                }
                self.flush(&mut open[a], a, &mut run)?;
                self.flush(&mut open[b], b, &mut run)?;
                match op.kind {
                    GateKind::Cnot => self.push_step(Step::Cnot(a as u8, b as u8))?,
                    GateKind::Cz | GateKind::CPhase => {
                        let cphase = if op.kind == GateKind::CPhase {
                            self.push_dynamic(i, op.angle, true)?;
                            Some(i as u16)
                        } else {
                            None
                        };
                        if self.n_diags >= CAP {
                            return Err(cap_err::<CAP>(1));
                        }
                        self.diags[self.n_diags] = DiagGate { a: a as u8, b: b as u8, cphase };
                        self.n_diags += 1;
                        run = Some(match run {
                            None => (self.n_diags - 1, support),
                            Some((s, sup)) => (s, sup | support),
                        });
                    }
                    _ => return Err(Error::UnsupportedChannel),
                }
            }
        }
        self.set_key(circuit, params);
        // Final blocks come after the run on their qubits.
        for (q, o) in open.iter_mut().enumerate().take(n) {
            if o.len > 0 || o.run_set {
                self.flush(o, q, &mut run)?;
            }
        }
        self.close_run(&mut run)?;
        // Mark each qubit's last block, and count the leading product-state blocks.
        let mut touched = 0u32;
        for k in (0..self.n_steps).rev() {
            match self.steps.as_flattened()[k] {
                Step::Block(bi) => {
                    let b = &mut self.blocks.as_flattened_mut()[bi as usize];
                    b.last = touched >> b.q & 1 == 0;
                    touched |= 1 << b.q;
                }
                Step::Cnot(a, b) => touched |= 1 << a | 1 << b,
                Step::Diagonal(r) => {
                    let (s, e, _) = self.runs[r as usize];
                    for g in &self.diags[s as usize..e as usize] {
                        touched |= 1 << g.a | 1 << g.b;
                    }
                }
            }
        }
        let mut seen = 0u32;
        self.initial = 0;
        for s in &self.steps.as_flattened()[..self.n_steps] {
            let Step::Block(bi) = *s else { break };
            let q = self.blocks.as_flattened()[bi as usize].q;
            if seen >> q & 1 == 1 {
                break;
            }
            seen |= 1 << q;
            self.initial += 1;
        }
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

    fn push_dynamic(&mut self, op: usize, angle: Angle<T>, cphase: bool) -> Result<()> {
        if self.n_dynamic >= CAP {
            return Err(cap_err::<CAP>(1));
        }
        self.dynamic[self.n_dynamic] = op as u16;
        self.dynamic_angle[self.n_dynamic] = (angle, cphase);
        self.n_dynamic += 1;
        Ok(())
    }

    fn push_step(&mut self, s: Step) -> Result<()> {
        if self.n_steps >= 2 * CAP {
            return Err(cap_err::<CAP>(2));
        }
        self.steps.as_flattened_mut()[self.n_steps] = s;
        self.n_steps += 1;
        Ok(())
    }

    fn push_mat(&mut self, u: Mat2<T>) -> Result<u16> {
        if self.n_mats >= 2 * CAP {
            return Err(cap_err::<CAP>(2));
        }
        self.mats.as_flattened_mut()[self.n_mats] = u;
        self.n_mats += 1;
        Ok((self.n_mats - 1) as u16)
    }

    fn push_rot(&mut self, r: Mat3<T>) -> Result<u16> {
        if self.n_rots >= CAP {
            return Err(cap_err::<CAP>(1));
        }
        self.rots[self.n_rots] = r;
        self.n_rots += 1;
        Ok((self.n_rots - 1) as u16)
    }

    fn push_part(&mut self, p: Part) -> Result<()> {
        if self.n_parts >= 3 * CAP {
            return Err(cap_err::<CAP>(3));
        }
        self.parts.as_flattened_mut()[self.n_parts] = p;
        self.n_parts += 1;
        Ok(())
    }

    fn close_run(&mut self, run: &mut Option<(usize, u32)>) -> Result<()> {
        if let Some((s, _)) = run.take() {
            if self.n_runs >= CAP {
                return Err(cap_err::<CAP>(1));
            }
            // The CZs' signs as one mask over amplitudes, when they fit a word.
            let n = self.n;
            let mut mask = 0u64;
            if n <= 6 {
                for g in &self.diags[s..self.n_diags] {
                    if g.cphase.is_none() {
                        let m = bit(n, g.a as usize) | bit(n, g.b as usize);
                        for j in 0..1usize << n {
                            if j & m == m {
                                mask ^= 1 << j;
                            }
                        }
                    }
                }
            }
            self.runs[self.n_runs] = (s as u16, self.n_diags as u16, mask);
            self.n_runs += 1;
            self.push_step(Step::Diagonal((self.n_runs - 1) as u16))?;
        }
        Ok(())
    }

    // Inlined: passed by reference, an atom its caller just built was reloaded whole from pieces.
    #[inline(always)]
    fn gate(&mut self, o: &mut Open<T>, q: usize, run: &mut Option<(usize, u32)>, atom: Atom<T>) -> Result<()> {
        if o.len + 3 > SCRATCH {
            self.flush(o, q, run)?;
        }
        if o.run_set {
            o.atoms[o.len] = Atom::Static(self.push_mat(o.run)?, self.push_rot(ptm::unitary_ptm(&o.run))?);
            o.len += 1;
            o.run = id2();
            o.run_set = false;
        }
        o.atoms[o.len] = atom;
        o.len += 1;
        o.trainable = true;
        Ok(())
    }

    /// Emits qubit `q`'s open block; a diagonal run it follows on that qubit is emitted first.
    fn flush(&mut self, o: &mut Open<T>, q: usize, run: &mut Option<(usize, u32)>) -> Result<()> {
        if o.run_set {
            o.atoms[o.len] = Atom::Static(self.push_mat(o.run)?, self.push_rot(ptm::unitary_ptm(&o.run))?);
            o.len += 1;
        }
        if o.len == 0 {
            return Ok(());
        }
        if matches!(*run, Some((_, sup)) if sup >> q & 1 == 1) {
            self.close_run(run)?;
        }
        let a0 = self.n_atoms;
        if a0 + o.len > 3 * CAP {
            return Err(cap_err::<CAP>(3));
        }
        self.atoms.as_flattened_mut()[a0..a0 + o.len].copy_from_slice(&o.atoms[..o.len]);
        self.n_atoms += o.len;
        let p0 = self.n_parts;
        let mut acc: Option<Mat2<T>> = None;
        for k in 0..o.len {
            match o.atoms[k] {
                Atom::Static(mi, _) => {
                    let m = self.mats.as_flattened()[mi as usize];
                    acc = Some(acc.map_or(m, |a| mat2_mul(&m, &a)));
                }
                Atom::Gate { dynamic: false, axis, c, s, .. } => {
                    acc = Some(rotate(&acc.unwrap_or_else(id2), axis as usize, c, s));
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
        // A block with encoded rotations has its matrix in the binding (per sample), not in `mats`.
        let map = match acc {
            Some(a) if !dynamic => self.push_mat(a)?,
            Some(a) => {
                let mi = self.push_mat(a)?;
                self.push_part(Part::Static(mi))?;
                NO_SPLIT
            }
            None => NO_SPLIT,
        };
        if self.n_blocks >= 2 * CAP || (dynamic && self.n_dynamic_blocks >= CAP) {
            return Err(cap_err::<CAP>(2));
        }
        let dynamic_index = if dynamic { self.n_dynamic_blocks as u16 } else { NO_SPLIT };
        if dynamic {
            let p = &self.parts.as_flattened()[p0..self.n_parts];
            let simple = match *p {
                [Part::Dynamic { op, axis }, Part::Static(mi)] => Some((op, axis, mi)),
                _ => None,
            };
            self.dynamic_blocks[self.n_dynamic_blocks] = ((p0 as u16, self.n_parts as u16), simple);
            self.n_dynamic_blocks += 1;
        }
        // Gradient directions Q_k e_k from the block's end back to its last encoded rotation.
        let g0 = self.n_grads;
        let (mut split, mut tail) = (NO_SPLIT, 0);
        if o.trainable {
            let mut cur = ptm::identity::<T>();
            for k in (0..o.len).rev() {
                match o.atoms[k] {
                    Atom::Static(_, ri) => cur = ptm::mul(&cur, &self.rots[ri as usize]),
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
                                tail = self.push_rot(cur)?;
                            }
                            break;
                        }
                        ptm::rotate_columns(&mut cur, a, c * c - s * s, T::of(2.0) * s * c);
                    }
                }
            }
        }
        self.blocks.as_flattened_mut()[self.n_blocks] = Block {
            q: q as u8,
            trainable: o.trainable,
            last: false,
            map,
            dynamic: dynamic_index,
            grads: (g0 as u16, self.n_grads as u16),
            split,
            tail,
            atoms: (a0 as u16, self.n_atoms as u16),
            parts: (p0 as u16, self.n_parts as u16),
        };
        self.n_blocks += 1;
        self.push_step(Step::Block((self.n_blocks - 1) as u16))?;
        *o = Open::new();
        Ok(())
    }

    fn block(&self, i: u16) -> &Block {
        &self.blocks.as_flattened()[i as usize]
    }

    #[inline]
    fn block_matrix(&self, b: &Block) -> &Mat2<T> {
        &self.mats.as_flattened()[b.map as usize]
    }

    /// The product of a dynamic block's parts, with `cs(op)` the `(cos, sin)` of each encoded rotation.
    fn parts_matrix(&self, parts: (u16, u16), cs: impl Fn(u16) -> (T, T)) -> Mat2<T> {
        let mut acc: Option<Mat2<T>> = None;
        // A rotation not yet multiplied in: the product so far is `rot · acc`.
        let mut rot: Option<(usize, T, T)> = None;
        for part in &self.parts.as_flattened()[parts.0 as usize..parts.1 as usize] {
            match *part {
                Part::Static(mi) => {
                    let m = &self.mats.as_flattened()[mi as usize];
                    acc = Some(match (acc, rot.take()) {
                        (None, None) => *m,
                        (None, Some((a, c, s))) => rotate_right(m, a, c, s),
                        (Some(x), None) => mat2_mul(m, &x),
                        (Some(x), Some((a, c, s))) => mat2_mul(m, &rotate(&x, a, c, s)),
                    });
                }
                Part::Dynamic { op, axis } => {
                    if let Some((a, c, s)) = rot.take() {
                        acc = Some(match acc {
                            None => rotation(a, c, s),
                            Some(x) => rotate(&x, a, c, s),
                        });
                    }
                    let (c, s) = cs(op);
                    rot = Some((axis as usize, c, s));
                }
            }
        }
        match (acc, rot) {
            (None, None) => id2(),
            (None, Some((a, c, s))) => rotation(a, c, s),
            (Some(x), None) => x,
            (Some(x), Some((a, c, s))) => rotate(&x, a, c, s),
        }
    }
}

impl<T: Real, const CAP: usize> Plan<T, CAP> {
    /// The binding's precondition: a valid plan of this circuit.
    fn check_circuit(&self, circuit: &Circuit<T, CAP>) -> Result<()> {
        if !self.valid || self.n_ops != circuit.ops().len() {
            return Err(Error::LengthMismatch { got: circuit.ops().len(), expected: self.n_ops });
        }
        Ok(())
    }

    /// Whether a step runs (final blocks on qubits no observable reads do not).
    #[inline]
    fn runs(&self, step: Step, observed: u32) -> bool {
        match step {
            Step::Block(bi) => {
                let b = self.block(bi);
                !(b.last && observed >> b.q & 1 == 0)
            }
            _ => true,
        }
    }
}

impl<T: Real, const CAP: usize> StateProgram<T, CAP> {
    /// An empty (invalid) program, to compile into.
    pub fn new() -> Self {
        StateProgram { plan: Plan::new(), sample: Binding::new(), bound: false }
    }

    /// Compiles a noiseless `circuit` for `params`.
    pub fn compile(circuit: &Circuit<T, CAP>, params: &[T]) -> Result<Self> {
        let mut p = Self::new();
        p.compile_into(circuit, params)?;
        Ok(p)
    }

    /// Number of passes over the state a forward run makes (at most).
    pub fn steps(&self) -> usize {
        self.plan.n_steps
    }

    /// Whether this program was compiled from `circuit` (same number of ops) and `params` (bit for bit).
    pub fn matches(&self, circuit: &Circuit<T, CAP>, params: &[T]) -> bool {
        self.plan.matches(circuit, params)
    }

    /// Compiles in place.
    pub fn compile_into(&mut self, circuit: &Circuit<T, CAP>, params: &[T]) -> Result<()> {
        self.bound = false;
        self.plan.compile_into(circuit, params)
    }

    /// Resolves the encoded rotations and CPhase angles for one sample.
    pub fn bind(&mut self, circuit: &Circuit<T, CAP>, params: &[T], inputs: &[T]) -> Result<()> {
        self.bound = false;
        super::check_sample(circuit, params, inputs)?;
        self.plan.check_circuit(circuit)?;
        self.sample.bind(&self.plan, params, |_| inputs)?;
        self.bound = true;
        Ok(())
    }
}

impl<T: Real, const CAP: usize> Default for StateProgram<T, CAP> {
    fn default() -> Self {
        Self::new()
    }
}

/// A state per lane: `[re/im][amplitude]`, the lanes of an amplitude adjacent.
type State<T, const D: usize, const L: usize> = [[Lanes<T, L>; D]; 2];
/// A 2×2 complex matrix per lane: entries `u00, u01, u10, u11`, each `[re, im]`.
type LaneMat<T, const L: usize> = [[Lanes<T, L>; 2]; 4];

/// What binding resolves for `L` samples of one program: per dynamic block its matrix, per op `(cos, sin)`
/// (of half the angle of an encoded rotation, of the full angle of a CPhase) and the encoding's derivative.
/// A [`StateProgram`] holds one lane of it, a [`BatchStateTape`] `L`.
#[derive(Clone, Debug)]
struct Binding<T, const CAP: usize, const L: usize> {
    mats: [LaneMat<T, L>; CAP],
    cs: [[Lanes<T, L>; 2]; CAP],
    dfac: [Lanes<T, L>; CAP],
}

impl<T: Real, const CAP: usize, const L: usize> Binding<T, CAP, L> {
    fn new() -> Self {
        let (z, o) = (Lanes::splat(T::zero()), Lanes::splat(T::one()));
        Binding { mats: [[[z; 2]; 4]; CAP], cs: [[o, z]; CAP], dfac: [z; CAP] }
    }

    /// Binds lane `l` to the sample `inputs(l)` (checked by the caller). All angles first (kept in the
    /// cosines' place for a moment), then all sines and cosines, then the block matrices, each over all lanes:
    /// independent ops and lanes overlap instead of one op's `tanh` → polynomial → matrix chain running to its
    /// end before the next starts.
    fn bind<'a>(&mut self, plan: &Plan<T, CAP>, params: &[T], inputs: impl Fn(usize) -> &'a [T]) -> Result<()>
    where
        T: 'a,
    {
        let dynamic = plan.dynamic[..plan.n_dynamic].iter().zip(&plan.dynamic_angle);
        let mut finite = true;
        for (&i, (angle, _)) in dynamic.clone() {
            let i = i as usize;
            for l in 0..L {
                let (a, d) = super::encoded_angle(angle, params, inputs(l));
                finite &= a.is_finite();
                (self.cs[i][0].0[l], self.dfac[i].0[l]) = (a, d);
            }
        }
        for (&i, &(_, cphase)) in dynamic {
            let i = i as usize;
            let a = self.cs[i][0];
            let (mut c, mut s) = (a, a);
            if cphase {
                for l in 0..L {
                    (s.0[l], c.0[l]) = a.0[l].sin_cos();
                }
            } else {
                let half = a * Lanes::splat(T::of(0.5));
                // `sin_cos`'s fast path for every lane when all take it (the usual case): a loop LLVM packs.
                if half.0.iter().all(|x| x.abs() <= T::FRAC_PI_4()) {
                    for l in 0..L {
                        (s.0[l], c.0[l]) = super::sin_cos_kernels(half.0[l]);
                    }
                } else {
                    for l in 0..L {
                        (s.0[l], c.0[l]) = super::sin_cos(half.0[l]);
                    }
                }
            }
            self.cs[i] = [c, s];
        }
        if !finite {
            return Err(Error::NonFinite);
        }
        for (k, &(parts, simple)) in plan.dynamic_blocks[..plan.n_dynamic_blocks].iter().enumerate() {
            let dst = &mut self.mats[k];
            match simple {
                // The common block: an encoded rotation, then static gates (the axis matched once, outside the
                // lanes).
                Some((op, axis, mi)) => {
                    let m = &plan.mats.as_flattened()[mi as usize];
                    let [c, s] = self.cs[op as usize];
                    match axis {
                        0 => (0..L).for_each(|l| set_lane(dst, l, &rotate_right(m, 0, c.0[l], s.0[l]))),
                        1 => (0..L).for_each(|l| set_lane(dst, l, &rotate_right(m, 1, c.0[l], s.0[l]))),
                        _ => (0..L).for_each(|l| set_lane(dst, l, &rotate_right(m, 2, c.0[l], s.0[l]))),
                    }
                }
                None => {
                    for l in 0..L {
                        let cs = &self.cs;
                        let u = plan.parts_matrix(parts, |op| (cs[op as usize][0].0[l], cs[op as usize][1].0[l]));
                        set_lane(dst, l, &u);
                    }
                }
            }
        }
        Ok(())
    }

    /// A block's matrix: its bound matrices, or its static matrix for every lane.
    #[inline(always)]
    fn matrix<'a>(&'a self, plan: &'a Plan<T, CAP>, b: &Block) -> Matrix<'a, T, L> {
        if b.dynamic != NO_SPLIT {
            Matrix::Lanes(&self.mats[b.dynamic as usize])
        } else {
            Matrix::Shared(plan.block_matrix(b))
        }
    }
}

/// A block's matrix where it is stored, so that a step copies nothing it need not: a batch's kernel reads the
/// lanes through the reference (a copy of them is a call to memcpy), a static block's one matrix is spread
/// over the lanes in the kernel (returning every step's matrix by value cost the single-sample forward pass
/// a tenth).
#[derive(Clone, Copy)]
enum Matrix<'a, T, const L: usize> {
    /// One matrix for every lane (a static block).
    Shared(&'a Mat2<T>),
    /// A matrix per lane (a bound block).
    Lanes(&'a LaneMat<T, L>),
}

impl<'a, T: Real, const L: usize> Matrix<'a, T, L> {
    /// Every lane's matrix: borrowed as it is, or a shared one copied to every lane into `store`.
    #[inline(always)]
    fn per_lane<'b>(self, store: &'b mut Option<LaneMat<T, L>>) -> &'b LaneMat<T, L>
    where
        'a: 'b,
    {
        match self {
            Matrix::Lanes(u) => u,
            Matrix::Shared(_) => store.insert(self.lanes()),
        }
    }

    #[inline(always)]
    fn lanes(self) -> LaneMat<T, L> {
        match self {
            Matrix::Lanes(u) => *u,
            Matrix::Shared(u) => {
                let splat = |x: C<T>| [Lanes::splat(x.re), Lanes::splat(x.im)];
                [splat(u[0][0]), splat(u[0][1]), splat(u[1][0]), splat(u[1][1])]
            }
        }
    }
}

/// Writes `u` into lane `l` of `dst`, entry by entry (a whole matrix built on the stack and copied is stored
/// in pieces and reloaded whole, which stalls store forwarding: a fifth of `bind` in a profile).
#[inline(always)]
fn set_lane<T: Real, const L: usize>(dst: &mut LaneMat<T, L>, l: usize, u: &Mat2<T>) {
    for (e, x) in dst.iter_mut().zip(u.as_flattened()) {
        (e[0].0[l], e[1].0[l]) = (x.re, x.im);
    }
}

// ---------------------------------------------------------------------------------------------------------
// Kernels on split real and imaginary parts, every lane at once.

#[inline(always)]
fn cmul<T: Real, const L: usize>([ur, ui]: [Lanes<T, L>; 2], r: Lanes<T, L>, i: Lanes<T, L>) -> [Lanes<T, L>; 2] {
    [ur * r - ui * i, ur * i + ui * r]
}

/// `U† = [[conj u00, conj u10], [conj u01, conj u11]]` (the values of `crate::sim::complex::mat2_dagger`).
#[inline(always)]
fn dagger<T: Real, const L: usize>(u: &LaneMat<T, L>) -> LaneMat<T, L> {
    let conj = |[re, im]: [Lanes<T, L>; 2]| [re, -im];
    [conj(u[0]), conj(u[2]), conj(u[1]), conj(u[3])]
}

/// `ω_j = Im Σ_pairs ⟨λ|σ_j|ψ⟩` at the block's output, then `λ ← U†λ` (`want`: whether ω is needed).
fn block_backward<T: Real, const D: usize, const L: usize>(
    psi: &State<T, D, L>,
    lambda: &mut State<T, D, L>,
    m: usize,
    u: Matrix<'_, T, L>,
    want: bool,
) -> [Lanes<T, L>; 3] {
    let mut store = None;
    let u = u.per_lane(&mut store);
    vectorized::<Lanes<T, L>, _>(
        #[inline(always)]
        || by_mask!(m, M, D, block_backward_m::<T, D, L, M>(psi, lambda, m, u, want)),
    )
}

/// [`block_backward`], and `ψ ← U†ψ` in the same pass: what [`step_in_place`] does after it, the same bits,
/// in one walk over the two states instead of two (the tape that keeps no checkpoints walks ψ back so).
fn block_backward_undo<T: Real, const D: usize, const L: usize>(
    psi: &mut State<T, D, L>,
    lambda: &mut State<T, D, L>,
    m: usize,
    u: Matrix<'_, T, L>,
    want: bool,
) -> [Lanes<T, L>; 3] {
    let mut store = None;
    let u = u.per_lane(&mut store);
    vectorized::<Lanes<T, L>, _>(
        #[inline(always)]
        || by_mask!(m, M, D, block_backward_undo_m::<T, D, L, M>(psi, lambda, m, u, want)),
    )
}

// Inlined into each vector path's copy of its caller.
#[inline(always)]
fn block_backward_m<T: Real, const D: usize, const L: usize, const M: usize>(
    psi: &State<T, D, L>,
    lambda: &mut State<T, D, L>,
    m: usize,
    u: &LaneMat<T, L>,
    want: bool,
) -> [Lanes<T, L>; 3] {
    let m = if M == 0 { m } else { M };
    let [[v00r, v00i], [v01r, v01i], [v10r, v10i], [v11r, v11i]] = dagger(u);
    // Two partial sums (alternating pairs), so the reduction does not serialise the loop.
    let z = Lanes::splat(T::zero());
    let (mut wx, mut wy, mut wz) = ([z; 2], [z; 2], [z; 2]);
    let mut alt = 0;
    let [pr, pi] = psi;
    let [lr, li] = lambda;
    let chunks = pr
        .chunks_exact(2 * m)
        .zip(pi.chunks_exact(2 * m))
        .zip(lr.chunks_exact_mut(2 * m))
        .zip(li.chunks_exact_mut(2 * m));
    for (((cpr, cpi), clr), cli) in chunks {
        let (p0r, p1r) = cpr.split_at(m);
        let (p0i, p1i) = cpi.split_at(m);
        let (l0r, l1r) = clr.split_at_mut(m);
        let (l0i, l1i) = cli.split_at_mut(m);
        let it = p0r
            .iter()
            .zip(p0i.iter())
            .zip(p1r.iter())
            .zip(p1i.iter())
            .zip(l0r.iter_mut().zip(l0i.iter_mut()).zip(l1r.iter_mut()).zip(l1i.iter_mut()));
        for ((((&ar, &ai), &br), &bi), (((c_r, c_i), d_r), d_i)) in it {
            let (cr, ci, dr, di) = (*c_r, *c_i, *d_r, *d_i);
            if want {
                // ψ = (a, b), λ = (c, d): S01 = a·conj(d), S10 = b·conj(c), S00 = a·conj(c), S11 = b·conj(d).
                let (s01r, s01i) = (ar * dr + ai * di, ai * dr - ar * di);
                let (s10r, s10i) = (br * cr + bi * ci, bi * cr - br * ci);
                let s00i = ai * cr - ar * ci;
                let s11i = bi * dr - br * di;
                wx[alt] = wx[alt] + (s01i + s10i);
                wy[alt] = wy[alt] + (s01r - s10r);
                wz[alt] = wz[alt] + (s00i - s11i);
                alt ^= 1;
            }
            *c_r = v00r * cr - v00i * ci + v01r * dr - v01i * di;
            *c_i = v00r * ci + v00i * cr + v01r * di + v01i * dr;
            *d_r = v10r * cr - v10i * ci + v11r * dr - v11i * di;
            *d_i = v10r * ci + v10i * cr + v11r * di + v11i * dr;
        }
    }
    [wx[0] + wx[1], wy[0] + wy[1], wz[0] + wz[1]]
}

// Inlined into each vector path's copy of its caller.
#[inline(always)]
fn block_backward_undo_m<T: Real, const D: usize, const L: usize, const M: usize>(
    psi: &mut State<T, D, L>,
    lambda: &mut State<T, D, L>,
    m: usize,
    u: &LaneMat<T, L>,
    want: bool,
) -> [Lanes<T, L>; 3] {
    let m = if M == 0 { m } else { M };
    let [[v00r, v00i], [v01r, v01i], [v10r, v10i], [v11r, v11i]] = dagger(u);
    // Two partial sums (alternating pairs), so the reduction does not serialise the loop.
    let z = Lanes::splat(T::zero());
    let (mut wx, mut wy, mut wz) = ([z; 2], [z; 2], [z; 2]);
    let mut alt = 0;
    let [pr, pi] = psi;
    let [lr, li] = lambda;
    let chunks = pr
        .chunks_exact_mut(2 * m)
        .zip(pi.chunks_exact_mut(2 * m))
        .zip(lr.chunks_exact_mut(2 * m))
        .zip(li.chunks_exact_mut(2 * m));
    for (((cpr, cpi), clr), cli) in chunks {
        let (p0r, p1r) = cpr.split_at_mut(m);
        let (p0i, p1i) = cpi.split_at_mut(m);
        let (l0r, l1r) = clr.split_at_mut(m);
        let (l0i, l1i) = cli.split_at_mut(m);
        let it = p0r
            .iter_mut()
            .zip(p0i.iter_mut())
            .zip(p1r.iter_mut())
            .zip(p1i.iter_mut())
            .zip(l0r.iter_mut().zip(l0i.iter_mut()).zip(l1r.iter_mut()).zip(l1i.iter_mut()));
        for ((((a_r, a_i), b_r), b_i), (((c_r, c_i), d_r), d_i)) in it {
            let (ar, ai, br, bi) = (*a_r, *a_i, *b_r, *b_i);
            let (cr, ci, dr, di) = (*c_r, *c_i, *d_r, *d_i);
            if want {
                // ψ = (a, b), λ = (c, d): S01 = a·conj(d), S10 = b·conj(c), S00 = a·conj(c), S11 = b·conj(d).
                let (s01r, s01i) = (ar * dr + ai * di, ai * dr - ar * di);
                let (s10r, s10i) = (br * cr + bi * ci, bi * cr - br * ci);
                let s00i = ai * cr - ar * ci;
                let s11i = bi * dr - br * di;
                wx[alt] = wx[alt] + (s01i + s10i);
                wy[alt] = wy[alt] + (s01r - s10r);
                wz[alt] = wz[alt] + (s00i - s11i);
                alt ^= 1;
            }
            *c_r = v00r * cr - v00i * ci + v01r * dr - v01i * di;
            *c_i = v00r * ci + v00i * cr + v01r * di + v01i * dr;
            *d_r = v10r * cr - v10i * ci + v11r * dr - v11i * di;
            *d_i = v10r * ci + v10i * cr + v11r * di + v11i * dr;
            // ψ ← U†ψ: `block_apply_m`'s expressions with U† (so `step_in_place` would give these bits).
            *a_r = v00r * ar - v00i * ai + v01r * br - v01i * bi;
            *a_i = v00r * ai + v00i * ar + v01r * bi + v01i * br;
            *b_r = v10r * ar - v10i * ai + v11r * br - v11i * bi;
            *b_i = v10r * ai + v10i * ar + v11r * bi + v11i * br;
        }
    }
    [wx[0] + wx[1], wy[0] + wy[1], wz[0] + wz[1]]
}

/// `dst ← U·src` on qubit bit `m`.
fn block_apply<T: Real, const D: usize, const L: usize>(
    src: &State<T, D, L>,
    dst: &mut State<T, D, L>,
    m: usize,
    u: Matrix<'_, T, L>,
) {
    let mut store = None;
    let u = u.per_lane(&mut store);
    vectorized::<Lanes<T, L>, _>(
        #[inline(always)]
        || by_mask!(m, M, D, block_apply_m::<T, D, L, M>(src, dst, m, u)),
    )
}

/// `ψ ← U·ψ` on qubit bit `m`: [`block_apply`]'s arithmetic without a second state, for the passes that keep
/// no checkpoint (a copy of the state before each step cost as much as a third of the 8-qubit forward).
fn block_apply_in_place<T: Real, const D: usize, const L: usize>(
    psi: &mut State<T, D, L>,
    m: usize,
    u: &LaneMat<T, L>,
) {
    vectorized::<Lanes<T, L>, _>(
        #[inline(always)]
        || by_mask!(m, M, D, block_apply_in_place_m::<T, D, L, M>(psi, m, u)),
    )
}

// Inlined into each vector path's copy of its caller.
#[inline(always)]
fn block_apply_m<T: Real, const D: usize, const L: usize, const M: usize>(
    src: &State<T, D, L>,
    dst: &mut State<T, D, L>,
    m: usize,
    u: &LaneMat<T, L>,
) {
    let m = if M == 0 { m } else { M };
    // Read through the reference: a whole copy of `L` lanes' matrix is a call to memcpy.
    let [[u00r, u00i], [u01r, u01i], [u10r, u10i], [u11r, u11i]] = u;
    let [sr, si] = src;
    let [dr, di] = dst;
    let chunks = sr
        .chunks_exact(2 * m)
        .zip(si.chunks_exact(2 * m))
        .zip(dr.chunks_exact_mut(2 * m))
        .zip(di.chunks_exact_mut(2 * m));
    for (((csr, csi), cdr), cdi) in chunks {
        let (a_r, b_r) = csr.split_at(m);
        let (a_i, b_i) = csi.split_at(m);
        let (x_r, y_r) = cdr.split_at_mut(m);
        let (x_i, y_i) = cdi.split_at_mut(m);
        let it = a_r
            .iter()
            .zip(a_i.iter())
            .zip(b_r.iter())
            .zip(b_i.iter())
            .zip(x_r.iter_mut().zip(x_i.iter_mut()).zip(y_r.iter_mut()).zip(y_i.iter_mut()));
        for ((((&ar, &ai), &br), &bi), (((xr, xi), yr), yi)) in it {
            *xr = *u00r * ar - *u00i * ai + *u01r * br - *u01i * bi;
            *xi = *u00r * ai + *u00i * ar + *u01r * bi + *u01i * br;
            *yr = *u10r * ar - *u10i * ai + *u11r * br - *u11i * bi;
            *yi = *u10r * ai + *u10i * ar + *u11r * bi + *u11i * br;
        }
    }
}

// Inlined into each vector path's copy of its caller.
#[inline(always)]
fn block_apply_in_place_m<T: Real, const D: usize, const L: usize, const M: usize>(
    psi: &mut State<T, D, L>,
    m: usize,
    u: &LaneMat<T, L>,
) {
    let m = if M == 0 { m } else { M };
    // `block_apply_m`'s expressions, reading each pair before writing it.
    let [[u00r, u00i], [u01r, u01i], [u10r, u10i], [u11r, u11i]] = u;
    let [re, im] = psi;
    for (cr, ci) in re.chunks_exact_mut(2 * m).zip(im.chunks_exact_mut(2 * m)) {
        let (a_r, b_r) = cr.split_at_mut(m);
        let (a_i, b_i) = ci.split_at_mut(m);
        let it = a_r.iter_mut().zip(a_i.iter_mut()).zip(b_r.iter_mut().zip(b_i.iter_mut()));
        for ((xr, xi), (yr, yi)) in it {
            let (ar, ai, br, bi) = (*xr, *xi, *yr, *yi);
            *xr = *u00r * ar - *u00i * ai + *u01r * br - *u01i * bi;
            *xi = *u00r * ai + *u00i * ar + *u01r * bi + *u01i * br;
            *yr = *u10r * ar - *u10i * ai + *u11r * br - *u11i * bi;
            *yi = *u10r * ai + *u10i * ar + *u11r * bi + *u11i * br;
        }
    }
}

/// Applies a run of diagonal gates (`inverse`: their inverse); `signed`: the CZ signs are already applied
/// (a forward step does that while copying).
fn diagonal<T: Real, const D: usize, const CAP: usize, const L: usize>(
    plan: &Plan<T, CAP>,
    values: &Binding<T, CAP, L>,
    [re, im]: &mut State<T, D, L>,
    run: (u16, u16, u64),
    inverse: bool,
    signed: bool,
) {
    vectorized::<Lanes<T, L>, _>(
        #[inline(always)]
        || {
            let n = D.trailing_zeros() as usize;
            let masked = D <= 64;
            if masked && !signed {
                let mask = run.2;
                for (j, (r, i)) in re.iter_mut().zip(im.iter_mut()).enumerate() {
                    // A select of ±1 and a product: no data-dependent branch.
                    let f = Lanes::splat(if mask >> j & 1 == 1 { -T::one() } else { T::one() });
                    *r = *r * f;
                    *i = *i * f;
                }
            }
            for g in &plan.diags[run.0 as usize..run.1 as usize] {
                let ph = match g.cphase {
                    Some(op) => {
                        let [c, s] = values.cs[op as usize];
                        [c, if inverse { -s } else { s }]
                    }
                    None if masked => continue,
                    None => [Lanes::splat(-T::one()), Lanes::splat(T::zero())],
                };
                // Only the amplitudes with both bits set: runs of `lo` of them, without a test per amplitude
                // (a quarter of the loop, and no branch: a fifth of an 8-qubit training run went to the test).
                let (ma, mb) = (bit(n, g.a as usize), bit(n, g.b as usize));
                let (lo, hi) = (ma.min(mb), ma.max(mb));
                for h in (hi..D).step_by(2 * hi) {
                    for l in (h + lo..h + hi).step_by(2 * lo) {
                        for (r, i) in re[l..l + lo].iter_mut().zip(im[l..l + lo].iter_mut()) {
                            [*r, *i] = cmul(ph, *r, *i);
                        }
                    }
                }
            }
        },
    )
}

/// CNOT: amplitudes (all their lanes) swap.
fn cnot<E: Copy, const D: usize>(v: &mut [E; D], cm: usize, tm: usize) {
    vectorized::<E, _>(
        #[inline(always)]
        || {
            for j in 0..D {
                if j & cm != 0 && j & tm == 0 {
                    v.swap(j, j | tm);
                }
            }
        },
    )
}

/// `⟨ψ|P|ψ⟩ = Σ_j conj(ψ_{j⊕x}) c(j) ψ_j` (only the real part survives).
fn expectation<T: Real, const D: usize, const L: usize>(psi: &State<T, D, L>, p: &PauliString) -> Lanes<T, L> {
    vectorized::<Lanes<T, L>, _>(
        #[inline(always)]
        || {
            let [re, im] = psi;
            let (xm, zm) = p.basis_masks(D.trailing_zeros() as usize);
            let (br, bi) = i_power(p.y_count());
            let sign = super::parity_signs::<T, D>(zm);
            let z = Lanes::splat(T::zero());
            let (mut ar, mut ai) = (z, z);
            for j in 0..D {
                let k = j ^ xm;
                let sj = Lanes::splat(sign[j]);
                // conj(ψ_k)·ψ_j·sign_j
                ar = ar + (re[k] * re[j] + im[k] * im[j]) * sj;
                ai = ai + (re[k] * im[j] - im[k] * re[j]) * sj;
            }
            // Re((ar + i·ai)·i^{#Y})
            Lanes::splat(T::of(br as f64)) * ar - Lanes::splat(T::of(bi as f64)) * ai
        },
    )
}

/// The observables' support, after checking that they and `len` values (outputs or weights) fit a run of
/// `plan` on `D` amplitudes.
fn check_shape<T: Real, const D: usize, const CAP: usize>(
    plan: &Plan<T, CAP>,
    observables: &[PauliString],
    len: usize,
) -> Result<u32> {
    let qubits = qubits_of(D);
    if plan.n != qubits {
        return Err(Error::LengthMismatch { got: qubits, expected: plan.n });
    }
    if len != observables.len() {
        return Err(Error::LengthMismatch { got: len, expected: observables.len() });
    }
    let mut support = 0u32;
    for o in observables {
        if o.min_qubits() > plan.n {
            return Err(Error::QubitOutOfRange { qubit: o.min_qubits() - 1, qubits: plan.n });
        }
        support |= o.x | o.z;
    }
    Ok(support)
}

// ---------------------------------------------------------------------------------------------------------
// The stepping loop.

/// Where a backward pass's gradient contributions go, in the order one sample's pass makes them: the op and
/// its value per lane.
trait Sink<T, const L: usize> {
    fn add(&mut self, op: u16, g: Lanes<T, L>) -> Result<()>;
}

/// One sample's contributions, added to its gradient at once.
struct Accumulate<'a, T, const CAP: usize> {
    ops: &'a [Op<T>],
    dfac: &'a [Lanes<T, 1>; CAP],
    inputs: &'a [T],
    grad: &'a mut [T],
}

impl<T: Real, const CAP: usize> Sink<T, 1> for Accumulate<'_, T, CAP> {
    #[inline(always)]
    fn add(&mut self, op: u16, g: Lanes<T, 1>) -> Result<()> {
        let op = op as usize;
        super::accumulate(&self.ops[op], g.0[0], self.dfac[op].0[0], self.inputs, self.grad);
        Ok(())
    }
}

/// The engine for `L` samples of one program: `K` state slots (the forward pass writes each step's state into
/// the next, so the adjoint pass reads them instead of undoing gates; with fewer slots than steps, or when no
/// gradient follows, it steps one state in place and the adjoint pass undoes the gates), the adjoint and a
/// working state.
struct Tape<T, const D: usize, const K: usize, const L: usize> {
    slots: [State<T, D, L>; K],
    psi: State<T, D, L>,
    lambda: State<T, D, L>,
    /// Support of the observables of the last forward (final blocks elsewhere were skipped).
    observed: u32,
    executed: usize,
    stored: bool,
    ready: bool,
}

impl<T: Real, const D: usize, const K: usize, const L: usize> Tape<T, D, K, L> {
    const VALID: () = assert!(K >= 1 && L >= 1, "a statevector tape needs at least one slot and one lane");

    fn new() -> Self {
        let () = Self::VALID;
        let z = [[Lanes::splat(T::zero()); D]; 2];
        Tape { slots: [z; K], psi: z, lambda: z, observed: 0, executed: 0, stored: false, ready: false }
    }

    /// The final state of the last forward pass.
    fn state(&self) -> &State<T, D, L> {
        if self.stored {
            &self.slots[self.executed]
        } else {
            &self.psi
        }
    }

    /// Runs the bound lanes from |0…0⟩ and writes `⟨O_a⟩` of lane `l < count` to `out[l·k + a]`.
    /// `keep`: keep the states for [`Tape::backward`] (in the slots if they are enough, else the final state,
    /// which the backward pass undoes); without, the pass works in place in one state (same values).
    #[allow(clippy::too_many_arguments)]
    fn forward<const CAP: usize>(
        &mut self,
        plan: &Plan<T, CAP>,
        values: &Binding<T, CAP, L>,
        observables: &[PauliString],
        observed: u32,
        out: &mut [T],
        count: usize,
        keep: bool,
    ) {
        self.observed = observed;
        let n = qubits_of(D);
        let steps = &plan.steps.as_flattened()[..plan.n_steps];
        let rest = &steps[plan.initial..];
        self.executed = rest.iter().filter(|s| plan.runs(**s, observed)).count();
        self.stored = keep && self.executed < K;
        // The product state of the leading blocks: amplitude j is Π_q column 0 of U_q at bit q of j.
        let (o, z) = (Lanes::splat(T::one()), Lanes::splat(T::zero()));
        let mut cols = [[[o, z], [z, z]]; MAX_QUBITS];
        for s in &steps[..plan.initial] {
            if let Step::Block(bi) = *s {
                let b = plan.block(bi);
                let u = values.matrix(plan, b).lanes();
                cols[b.q as usize] = [u[0], u[2]];
            }
        }
        let start = if self.stored { &mut self.slots[0] } else { &mut self.psi };
        let [re, im] = start;
        *re = [z; D];
        *im = [z; D];
        re[0] = o;
        let mut len = 1;
        for col in cols.iter().take(n) {
            // Append a less significant bit: new[2j + b] = old[j]·col[b], from the top down.
            for j in (0..len).rev() {
                let (r, i) = (re[j], im[j]);
                [re[2 * j + 1], im[2 * j + 1]] = cmul(col[1], r, i);
                [re[2 * j], im[2 * j]] = cmul(col[0], r, i);
            }
            len *= 2;
        }
        let mut j = 0;
        for &s in rest {
            if !plan.runs(s, observed) {
                continue;
            }
            if self.stored {
                let (done, next) = self.slots.split_at_mut(j + 1);
                apply_step(plan, values, s, &done[j], &mut next[0]);
            } else {
                step_in_place(plan, values, s, &mut self.psi, false);
            }
            j += 1;
        }
        self.ready = keep;
        let k = observables.len();
        for (a, p) in observables.iter().enumerate() {
            let e = expectation(self.state(), p);
            for l in 0..count {
                out[l * k + a] = e.0[l];
            }
        }
    }

    /// Sends `∂/∂θ Σ_a weights[l·k + a]·⟨O_a⟩` of lanes `l < count` to `sink`, for the last forward pass
    /// (which kept its states; the caller checked). Consumes them.
    #[allow(clippy::too_many_arguments)]
    fn backward<const CAP: usize>(
        &mut self,
        plan: &Plan<T, CAP>,
        values: &Binding<T, CAP, L>,
        observables: &[PauliString],
        weights: &[T],
        count: usize,
        ops: &[Op<T>],
        sink: &mut impl Sink<T, L>,
    ) -> Result<()> {
        self.ready = false;
        let n = qubits_of(D);
        // λ = Σ_a w_a P_a ψ, lane by lane: a zero weight is skipped (adding its zeros could turn a −0 into +0).
        let z = Lanes::splat(T::zero());
        self.lambda = [[z; D]; 2];
        {
            let [pr, pi] = if self.stored { &self.slots[self.executed] } else { &self.psi };
            let [lr, li] = &mut self.lambda;
            let k = observables.len();
            for (a, p) in observables.iter().enumerate() {
                let (xm, zm) = p.basis_masks(n);
                let (br, bi) = i_power(p.y_count());
                let sign = super::parity_signs::<T, D>(zm);
                for l in 0..count {
                    let w = weights[l * k + a];
                    if w == T::zero() {
                        continue;
                    }
                    let base = C::new(T::of(br as f64) * w, T::of(bi as f64) * w);
                    for j in 0..D {
                        let f = base * sign[j];
                        let (r, i) = (pr[j].0[l], pi[j].0[l]);
                        lr[j ^ xm].0[l] = lr[j ^ xm].0[l] + (f.re * r - f.im * i);
                        li[j ^ xm].0[l] = li[j ^ xm].0[l] + (f.re * i + f.im * r);
                    }
                }
            }
        }
        let (steps, observed) = (&plan.steps.as_flattened()[..plan.n_steps], self.observed);
        let mut j = self.executed;
        for &s in steps[plan.initial..].iter().rev() {
            if !plan.runs(s, observed) {
                continue;
            }
            if self.stored {
                // ψ after this step is the slot it wrote.
                back_step(plan, values, s, &mut self.slots[j], false, &mut self.lambda, ops, sink)?;
            } else {
                back_step(plan, values, s, &mut self.psi, true, &mut self.lambda, ops, sink)?;
            }
            j -= 1;
        }
        // The leading blocks made the product state: undo them one by one from it.
        if self.stored {
            self.psi = self.slots[0];
        }
        for &s in steps[..plan.initial].iter().rev() {
            back_step(plan, values, s, &mut self.psi, true, &mut self.lambda, ops, sink)?;
        }
        Ok(())
    }
}

/// `dst ← step(src)`.
fn apply_step<T: Real, const D: usize, const CAP: usize, const L: usize>(
    plan: &Plan<T, CAP>,
    values: &Binding<T, CAP, L>,
    step: Step,
    src: &State<T, D, L>,
    dst: &mut State<T, D, L>,
) {
    let n = D.trailing_zeros() as usize;
    match step {
        Step::Block(bi) => {
            let b = plan.block(bi);
            block_apply(src, dst, bit(n, b.q as usize), values.matrix(plan, b));
        }
        Step::Diagonal(r) => {
            let run = plan.runs[r as usize];
            if D <= 64 {
                // The CZ signs while copying.
                for k in 0..2 {
                    for (j, (d, s)) in dst[k].iter_mut().zip(src[k].iter()).enumerate() {
                        let f = if run.2 >> j & 1 == 1 { -T::one() } else { T::one() };
                        *d = *s * Lanes::splat(f);
                    }
                }
                diagonal(plan, values, dst, run, false, true);
            } else {
                *dst = *src;
                diagonal(plan, values, dst, run, false, false);
            }
        }
        Step::Cnot(a, b) => {
            *dst = *src;
            let (cm, tm) = (bit(n, a as usize), bit(n, b as usize));
            cnot(&mut dst[0], cm, tm);
            cnot(&mut dst[1], cm, tm);
        }
    }
}

/// `ψ ← step ψ`, or `ψ ← step⁻¹ ψ` if `inverse`: [`apply_step`]'s values without a second state.
fn step_in_place<T: Real, const D: usize, const CAP: usize, const L: usize>(
    plan: &Plan<T, CAP>,
    values: &Binding<T, CAP, L>,
    step: Step,
    psi: &mut State<T, D, L>,
    inverse: bool,
) {
    let n = D.trailing_zeros() as usize;
    match step {
        Step::Block(bi) => {
            let b = plan.block(bi);
            let u = values.matrix(plan, b);
            if inverse {
                block_apply_in_place(psi, bit(n, b.q as usize), &dagger(&u.lanes()));
            } else {
                let mut store = None;
                block_apply_in_place(psi, bit(n, b.q as usize), u.per_lane(&mut store));
            }
        }
        // The CZ signs are exact (±1), so multiplying in place gives what `apply_step` does while copying.
        Step::Diagonal(r) => diagonal(plan, values, psi, plan.runs[r as usize], inverse, false),
        Step::Cnot(a, b) => {
            let (cm, tm) = (bit(n, a as usize), bit(n, b as usize));
            cnot(&mut psi[0], cm, tm);
            cnot(&mut psi[1], cm, tm);
        }
    }
}

/// The gradients of one step from ψ and λ after it, then `λ ← step† λ`, and with `undo` `ψ ← step⁻¹ ψ` (the
/// tape that kept no checkpoints walks ψ back this way).
#[allow(clippy::too_many_arguments)]
fn back_step<T: Real, const D: usize, const CAP: usize, const L: usize>(
    plan: &Plan<T, CAP>,
    values: &Binding<T, CAP, L>,
    step: Step,
    psi: &mut State<T, D, L>,
    undo: bool,
    lambda: &mut State<T, D, L>,
    ops: &[Op<T>],
    sink: &mut impl Sink<T, L>,
) -> Result<()> {
    let n = D.trailing_zeros() as usize;
    match step {
        Step::Block(bi) => {
            let b = plan.block(bi);
            let m = bit(n, b.q as usize);
            let u = values.matrix(plan, b);
            let w = if undo {
                block_backward_undo(psi, lambda, m, u, b.trainable)
            } else {
                block_backward(psi, lambda, m, u, b.trainable)
            };
            if !b.trainable {
                return Ok(());
            }
            // ∂L/∂θ_k = (Q_k e_k)·ω: column `axis` of the Bloch rotation of the gates after k.
            for gr in &plan.grads[b.grads.0 as usize..b.grads.1 as usize] {
                let [v0, v1, v2] = gr.v.map(Lanes::splat);
                sink.add(gr.op, v0 * w[0] + v1 * w[1] + v2 * w[2])?;
            }
            if b.split == NO_SPLIT {
                return Ok(());
            }
            // Before the block's last encoded rotation the walk turns by each lane's angles.
            let atoms = &plan.atoms.as_flattened()[b.atoms.0 as usize..b.atoms.1 as usize];
            let split = b.split as usize;
            let mut cur = [plan.rots[b.tail as usize]; L];
            for (t, atom) in atoms[..=split].iter().enumerate().rev() {
                match *atom {
                    Atom::Static(_, ri) => cur.iter_mut().for_each(|c| *c = ptm::mul(c, &plan.rots[ri as usize])),
                    Atom::Gate { op, axis, dynamic, c, s } => {
                        let [c, s] = if dynamic { values.cs[op as usize] } else { [c, s].map(Lanes::splat) };
                        let a = axis as usize;
                        if t != split {
                            let g = core::array::from_fn(|l| {
                                let q = &cur[l];
                                q[0][a] * w[0].0[l] + q[1][a] * w[1].0[l] + q[2][a] * w[2].0[l]
                            });
                            sink.add(op, Lanes(g))?;
                        }
                        // The Bloch rotation turns by the full angle.
                        for (l, q) in cur.iter_mut().enumerate() {
                            let (c, s) = (c.0[l], s.0[l]);
                            ptm::rotate_columns(q, a, c * c - s * s, T::of(2.0) * s * c);
                        }
                    }
                }
            }
        }
        Step::Diagonal(r) => {
            let run = plan.runs[r as usize];
            let [pr, pi] = psi;
            // The gates of a run commute: each CPhase's gradient is taken after the whole run.
            for g in &plan.diags[run.0 as usize..run.1 as usize] {
                let Some(op) = g.cphase else { continue };
                if matches!(ops[op as usize].angle, Angle::Fixed(_)) {
                    continue;
                }
                let mm = bit(n, g.a as usize) | bit(n, g.b as usize);
                // Im⟨λ|G|ψ⟩ with G = −2|11⟩⟨11|.
                let mut acc = Lanes::splat(T::zero());
                for j in 0..D {
                    if j & mm == mm {
                        acc = acc + (lambda[0][j] * pi[j] - lambda[1][j] * pr[j]);
                    }
                }
                sink.add(op, Lanes::splat(T::of(-2.0)) * acc)?;
            }
            diagonal(plan, values, lambda, run, true, false);
        }
        Step::Cnot(a, b) => {
            let (cm, tm) = (bit(n, a as usize), bit(n, b as usize));
            cnot(&mut lambda[0], cm, tm);
            cnot(&mut lambda[1], cm, tm);
        }
    }
    // A block undid itself in its pass; a diagonal run's or CNOT's gradient read ψ after the step, so undo it now.
    if undo && !matches!(step, Step::Block(_)) {
        step_in_place(plan, values, step, psi, true);
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------------------
// One sample.

/// Workspace of the fast statevector engine for one sample: `K` state slots (the forward pass writes each
/// step's state into the next, so the adjoint pass reads them instead of undoing gates; with fewer slots than
/// steps it undoes them), the adjoint and a working state.
pub struct FastStateTape<T, const D: usize, const K: usize> {
    tape: Tape<T, D, K, 1>,
}

impl<T: Real, const D: usize, const K: usize> FastStateTape<T, D, K> {
    /// Number of qubits.
    pub const QUBITS: usize = qubits_of(D);

    /// An empty tape.
    pub fn new() -> Self {
        FastStateTape { tape: Tape::new() }
    }

    /// The final state of the last forward pass (final blocks on unobserved qubits left out).
    pub fn amplitudes(&self) -> impl Iterator<Item = C<T>> + '_ {
        let [re, im] = self.tape.state();
        re.iter().zip(im.iter()).map(|(r, i)| C::new(r.0[0], i.0[0]))
    }

    fn check<const CAP: usize>(prog: &StateProgram<T, CAP>, observables: &[PauliString], len: usize) -> Result<u32> {
        if !prog.bound {
            return Err(Error::LengthMismatch { got: 0, expected: prog.plan.n_ops });
        }
        check_shape::<T, D, CAP>(&prog.plan, observables, len)
    }

    /// Runs a bound program from |0…0⟩ and writes `⟨O_k⟩` to `out`.
    pub fn forward<const CAP: usize>(
        &mut self,
        prog: &StateProgram<T, CAP>,
        observables: &[PauliString],
        out: &mut [T],
    ) -> Result<()> {
        let observed = Self::check(prog, observables, out.len())?;
        self.tape.forward(&prog.plan, &prog.sample, observables, observed, out, 1, true);
        Ok(())
    }

    /// Adds `∂/∂params Σ_k weights[k]·⟨O_k⟩` to `grad` for the last [`FastStateTape::forward`] of `prog`.
    /// Consumes the stored state: run forward again before another backward.
    pub fn backward<const CAP: usize>(
        &mut self,
        prog: &StateProgram<T, CAP>,
        problem: &Problem<'_, T, CAP>,
        weights: &[T],
        grad: &mut [T],
    ) -> Result<()> {
        let Problem { circuit, params, inputs, observables, .. } = *problem;
        let observed = Self::check(prog, observables, weights.len())?;
        // `bind` checked the values; the gradient only indexes them.
        if params.len() < circuit.param_len() || inputs.len() < circuit.input_len() {
            return Err(Error::LengthMismatch { got: params.len(), expected: circuit.param_len() });
        }
        if grad.len() < circuit.param_len() {
            return Err(Error::LengthMismatch { got: grad.len(), expected: circuit.param_len() });
        }
        let tape = &mut self.tape;
        if !tape.ready || observed != tape.observed || circuit.ops().len() != prog.plan.n_ops {
            return Err(Error::LengthMismatch { got: observed as usize, expected: tape.observed as usize });
        }
        let ops = circuit.ops();
        let mut sink = Accumulate { ops, dfac: &prog.sample.dfac, inputs, grad };
        tape.backward(&prog.plan, &prog.sample, observables, weights, 1, ops, &mut sink)
    }
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize> super::CompiledEngine<T, CAP>
    for FastStateTape<T, D, K>
{
    type Program = StateProgram<T, CAP>;

    /// The statevector engine runs noiseless circuits only.
    fn handles(noise: &NoiseModel<T>) -> bool {
        noise.is_noiseless()
    }
    #[inline]
    fn matches(program: &Self::Program, problem: &Problem<'_, T, CAP>) -> bool {
        problem.noise.is_noiseless() && program.matches(problem.circuit, problem.params)
    }
    fn compile(program: &mut Self::Program, problem: &Problem<'_, T, CAP>) -> Result<()> {
        if !problem.noise.is_noiseless() {
            return Err(Error::UnsupportedChannel);
        }
        program.compile_into(problem.circuit, problem.params)
    }
    #[inline]
    fn bind(program: &mut Self::Program, problem: &Problem<'_, T, CAP>) -> Result<()> {
        program.bind(problem.circuit, problem.params, problem.inputs)
    }
    #[inline]
    fn forward(&mut self, program: &Self::Program, problem: &Problem<'_, T, CAP>, out: &mut [T]) -> Result<()> {
        FastStateTape::forward(self, program, problem.observables, out)
    }
    #[inline]
    fn backward(
        &mut self,
        program: &Self::Program,
        problem: &Problem<'_, T, CAP>,
        weights: &[T],
        grad: &mut [T],
    ) -> Result<()> {
        FastStateTape::backward(self, program, problem, weights, grad)
    }
}

impl<T: Real, const D: usize, const K: usize> Default for FastStateTape<T, D, K> {
    fn default() -> Self {
        Self::new()
    }
}
