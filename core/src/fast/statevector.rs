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

use super::ptm::{self, Mat3};
use super::{axis_of, same, source, Grad, Source, NO_SPLIT};
use crate::error::{Error, Result};
use crate::sim::circuit::{Angle, Circuit, MAX_QUBITS};
use crate::sim::complex::{mat2_mul, Mat2, C};
use crate::sim::gate::GateKind;
use crate::sim::noise::NoiseModel;
use crate::sim::pauli::{i_power, PauliString};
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
    /// Index of its matrix (for the bound sample) in `mats`.
    map: u16,
    /// Its index in `dynamic_blocks` when it has encoded rotations (its matrix differs per sample), else
    /// `NO_SPLIT`.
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

/// A block with encoded rotations: its matrix slot, its parts, and `(op, axis, static matrix)` when it is
/// `S·R(op)`.
type DynamicBlock = (u16, (u16, u16), Option<(u16, u8, u16)>);

/// One diagonal two-qubit gate of a merged run: CZ (`op = None`) or a CPhase.
#[derive(Clone, Copy, Debug, PartialEq)]
struct DiagGate {
    a: u8,
    b: u8,
    cphase: Option<u16>,
}

/// A noiseless circuit compiled for one parameter vector; bind a sample with [`StateProgram::bind`].
#[derive(Clone, Debug)]
pub struct StateProgram<T, const CAP: usize> {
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
    /// Blocks with encoded rotations: matrix slot, parts, and the common form `S·R(op)` when it applies.
    dynamic_blocks: [DynamicBlock; CAP],
    n_dynamic_blocks: usize,
    /// Per op: `(cos θ/2, sin θ/2)` of an encoded rotation, `(cos θ, sin θ)` of a CPhase (set by `bind`).
    cs: [(T, T); CAP],
    /// Per op: the encoding's derivative (set by `bind`).
    dfac: [T; CAP],
    /// Per op: the parameter a trainable gate read; or (`key_params`) the parameter vector itself.
    key: [T; CAP],
    key_params: Option<usize>,
    valid: bool,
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

impl<T: Real, const CAP: usize> StateProgram<T, CAP> {
    /// An empty (invalid) program, to compile into.
    pub fn new() -> Self {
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
        StateProgram {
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
            dynamic_blocks: [(0, (0, 0), None); CAP],
            n_dynamic_blocks: 0,
            cs: [(T::one(), T::zero()); CAP],
            dfac: [T::zero(); CAP],
            key: [T::zero(); CAP],
            key_params: None,
            valid: false,
            bound: false,
        }
    }

    /// Compiles a noiseless `circuit` for `params`.
    pub fn compile(circuit: &Circuit<T, CAP>, params: &[T]) -> Result<Self> {
        let mut p = Self::new();
        p.compile_into(circuit, params)?;
        Ok(p)
    }

    /// Number of passes over the state a forward run makes (at most).
    pub fn steps(&self) -> usize {
        self.n_steps
    }

    /// Whether this program was compiled from `circuit` (same number of ops) and `params` (bit for bit).
    pub fn matches(&self, circuit: &Circuit<T, CAP>, params: &[T]) -> bool {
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

    /// Compiles in place.
    pub fn compile_into(&mut self, circuit: &Circuit<T, CAP>, params: &[T]) -> Result<()> {
        self.valid = false;
        self.bound = false;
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
        let map = match acc {
            Some(a) if !dynamic => self.push_mat(a)?,
            Some(a) => {
                let mi = self.push_mat(a)?;
                self.push_part(Part::Static(mi))?;
                self.push_mat(id2())?
            }
            None => self.push_mat(id2())?,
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
            self.dynamic_blocks[self.n_dynamic_blocks] = (map, (p0 as u16, self.n_parts as u16), simple);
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

    /// Resolves the encoded rotations and CPhase angles for one sample.
    pub fn bind(&mut self, circuit: &Circuit<T, CAP>, params: &[T], inputs: &[T]) -> Result<()> {
        self.bound = false;
        super::check_sample(circuit, params, inputs)?;
        if !self.valid || self.n_ops != circuit.ops().len() {
            return Err(Error::LengthMismatch { got: circuit.ops().len(), expected: self.n_ops });
        }
        // All angles first (kept in `cs` for a moment), then all sines and cosines: independent ops overlap
        // instead of each op's `tanh` → polynomial → matrix chain running to its end before the next starts.
        let mut finite = true;
        for (&i, &(angle, _)) in self.dynamic[..self.n_dynamic].iter().zip(&self.dynamic_angle) {
            let (angle, d) = super::encoded_angle(&angle, params, inputs);
            finite &= angle.is_finite();
            self.cs[i as usize].0 = angle;
            self.dfac[i as usize] = d;
        }
        for (&i, &(_, cphase)) in self.dynamic[..self.n_dynamic].iter().zip(&self.dynamic_angle) {
            let angle = self.cs[i as usize].0;
            let (s, c) = if cphase { angle.sin_cos() } else { super::sin_cos(angle * T::of(0.5)) };
            self.cs[i as usize] = (c, s);
        }
        if !finite {
            return Err(Error::NonFinite);
        }
        for k in 0..self.n_dynamic_blocks {
            let (map, parts, simple) = self.dynamic_blocks[k];
            match simple {
                // The common block: an encoded rotation, then static gates; written entry by entry into its slot
                // (a whole matrix built on the stack and copied is stored in pieces and reloaded whole, which
                // stalls store forwarding: a fifth of `bind` in a profile).
                Some((op, axis, mi)) => {
                    let (c, s) = self.cs[op as usize];
                    let m = self.mats.as_flattened()[mi as usize];
                    let u = rotate_right(&m, axis as usize, c, s);
                    let dst = &mut self.mats.as_flattened_mut()[map as usize];
                    for (d, x) in dst.as_flattened_mut().iter_mut().zip(u.as_flattened()) {
                        d.re = x.re;
                        d.im = x.im;
                    }
                }
                None => self.mats.as_flattened_mut()[map as usize] = self.parts_matrix(parts),
            }
        }
        self.bound = true;
        Ok(())
    }

    fn block(&self, i: u16) -> &Block {
        &self.blocks.as_flattened()[i as usize]
    }

    #[inline]
    fn block_matrix(&self, b: &Block) -> &Mat2<T> {
        &self.mats.as_flattened()[b.map as usize]
    }

    fn parts_matrix(&self, parts: (u16, u16)) -> Mat2<T> {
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
                    let (c, s) = self.cs[op as usize];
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

impl<T: Real, const CAP: usize> Default for StateProgram<T, CAP> {
    fn default() -> Self {
        Self::new()
    }
}

// ---------------------------------------------------------------------------------------------------------
// Kernels on split real and imaginary parts.

#[inline(always)]
fn cmul<T: Real>(u: C<T>, r: T, i: T) -> (T, T) {
    (u.re * r - u.im * i, u.re * i + u.im * r)
}

/// `ω_j = Im Σ_pairs ⟨λ|σ_j|ψ⟩` at the block's output, then `λ ← U†λ` (`want`: whether ω is needed).
fn block_backward<T: Real, const D: usize>(
    psi: &[[T; D]; 2],
    lambda: &mut [[T; D]; 2],
    m: usize,
    u: &Mat2<T>,
    want: bool,
) -> [T; 3] {
    by_mask!(m, M, block_backward_m::<T, D, M>(psi, lambda, m, u, want))
}

fn block_backward_m<T: Real, const D: usize, const M: usize>(
    psi: &[[T; D]; 2],
    lambda: &mut [[T; D]; 2],
    m: usize,
    u: &Mat2<T>,
    want: bool,
) -> [T; 3] {
    let m = if M == 0 { m } else { M };
    // U† = [[conj u00, conj u10], [conj u01, conj u11]].
    let [[u00, u01], [u10, u11]] = *u;
    let (v00, v01, v10, v11) = (u00.conj(), u10.conj(), u01.conj(), u11.conj());
    // Two lanes of partial sums (alternating pairs), so the reduction does not serialise the loop.
    let (mut wx, mut wy, mut wz) = ([T::zero(); 2], [T::zero(); 2], [T::zero(); 2]);
    let mut lane = 0;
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
                wx[lane] = wx[lane] + (s01i + s10i);
                wy[lane] = wy[lane] + (s01r - s10r);
                wz[lane] = wz[lane] + (s00i - s11i);
                lane ^= 1;
            }
            *c_r = v00.re * cr - v00.im * ci + v01.re * dr - v01.im * di;
            *c_i = v00.re * ci + v00.im * cr + v01.re * di + v01.im * dr;
            *d_r = v10.re * cr - v10.im * ci + v11.re * dr - v11.im * di;
            *d_i = v10.re * ci + v10.im * cr + v11.re * di + v11.im * dr;
        }
    }
    [wx[0] + wx[1], wy[0] + wy[1], wz[0] + wz[1]]
}

/// `dst ← U·src` on qubit bit `m`.
fn block_apply<T: Real, const D: usize>(src: &[[T; D]; 2], dst: &mut [[T; D]; 2], m: usize, u: &Mat2<T>) {
    by_mask!(m, M, block_apply_m::<T, D, M>(src, dst, m, u))
}

fn block_apply_m<T: Real, const D: usize, const M: usize>(
    src: &[[T; D]; 2],
    dst: &mut [[T; D]; 2],
    m: usize,
    u: &Mat2<T>,
) {
    let m = if M == 0 { m } else { M };
    let [[u00, u01], [u10, u11]] = *u;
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
            *xr = u00.re * ar - u00.im * ai + u01.re * br - u01.im * bi;
            *xi = u00.re * ai + u00.im * ar + u01.re * bi + u01.im * br;
            *yr = u10.re * ar - u10.im * ai + u11.re * br - u11.im * bi;
            *yi = u10.re * ai + u10.im * ar + u11.re * bi + u11.im * br;
        }
    }
}

/// The CPhase gates of a run (the CZ signs applied apart).
fn diagonal_phases<T: Real, const D: usize, const CAP: usize>(
    prog: &StateProgram<T, CAP>,
    re: &mut [T; D],
    im: &mut [T; D],
    run: (u16, u16, u64),
    inverse: bool,
) {
    let n = D.trailing_zeros() as usize;
    for g in &prog.diags[run.0 as usize..run.1 as usize] {
        let Some(op) = g.cphase else { continue };
        let (c, s) = prog.cs[op as usize];
        let ph = C::new(c, if inverse { -s } else { s });
        let m = bit(n, g.a as usize) | bit(n, g.b as usize);
        for (j, (r, i)) in re.iter_mut().zip(im.iter_mut()).enumerate() {
            if j & m == m {
                (*r, *i) = cmul(ph, *r, *i);
            }
        }
    }
}

/// Applies a run of diagonal gates (`inverse`: their inverse).
fn diagonal<T: Real, const D: usize, const CAP: usize>(
    prog: &StateProgram<T, CAP>,
    re: &mut [T; D],
    im: &mut [T; D],
    run: (u16, u16, u64),
    inverse: bool,
) {
    let n = D.trailing_zeros() as usize;
    let gates = &prog.diags[run.0 as usize..run.1 as usize];
    let masked = D <= 64;
    if masked {
        let mask = run.2;
        for (j, (r, i)) in re.iter_mut().zip(im.iter_mut()).enumerate() {
            // A select of ±1 and a product: no data-dependent branch.
            let f = if mask >> j & 1 == 1 { -T::one() } else { T::one() };
            *r = *r * f;
            *i = *i * f;
        }
    }
    for g in gates {
        let ph = match g.cphase {
            Some(op) => {
                let (c, s) = prog.cs[op as usize];
                C::new(c, if inverse { -s } else { s })
            }
            None if masked => continue,
            None => C::new(-T::one(), T::zero()),
        };
        let m = bit(n, g.a as usize) | bit(n, g.b as usize);
        for (j, (r, i)) in re.iter_mut().zip(im.iter_mut()).enumerate() {
            if j & m == m {
                (*r, *i) = cmul(ph, *r, *i);
            }
        }
    }
}

fn cnot<T: Copy, const D: usize>(v: &mut [T; D], cm: usize, tm: usize) {
    for j in 0..D {
        if j & cm != 0 && j & tm == 0 {
            v.swap(j, j | tm);
        }
    }
}

/// Workspace of the fast statevector engine: `K` state slots (the forward pass writes each step's state into
/// the next, so the adjoint pass reads them instead of undoing gates; with fewer slots than steps it undoes
/// them), the adjoint and a working state.
pub struct FastStateTape<T, const D: usize, const K: usize> {
    slots: [[[T; D]; 2]; K],
    psi: [[T; D]; 2],
    lambda: [[T; D]; 2],
    /// Support of the observables of the last forward (final blocks elsewhere were skipped).
    observed: u32,
    executed: usize,
    stored: bool,
    ready: bool,
}

impl<T: Real, const D: usize, const K: usize> FastStateTape<T, D, K> {
    const VALID: () = assert!(K >= 1, "a statevector tape needs at least one slot");
    /// Number of qubits.
    pub const QUBITS: usize = qubits_of(D);

    /// An empty tape.
    pub fn new() -> Self {
        let () = Self::VALID;
        FastStateTape {
            slots: [[[T::zero(); D]; 2]; K],
            psi: [[T::zero(); D]; 2],
            lambda: [[T::zero(); D]; 2],
            observed: 0,
            executed: 0,
            stored: false,
            ready: false,
        }
    }

    /// The final state of the last forward pass (final blocks on unobserved qubits left out).
    pub fn amplitudes(&self) -> impl Iterator<Item = C<T>> + '_ {
        let [re, im] = self.state();
        re.iter().zip(im.iter()).map(|(r, i)| C::new(*r, *i))
    }

    fn state(&self) -> &[[T; D]; 2] {
        if self.stored {
            &self.slots[self.executed]
        } else {
            &self.psi
        }
    }

    fn check<const CAP: usize>(prog: &StateProgram<T, CAP>, observables: &[PauliString], out: &[T]) -> Result<u32> {
        if !prog.bound {
            return Err(Error::LengthMismatch { got: 0, expected: prog.n_ops });
        }
        Self::check_shape(prog, observables, out)
    }

    /// [`FastStateTape::check`] but for the binding (a batch binds its own copies).
    fn check_shape<const CAP: usize>(
        prog: &StateProgram<T, CAP>,
        observables: &[PauliString],
        out: &[T],
    ) -> Result<u32> {
        if prog.n != Self::QUBITS {
            return Err(Error::LengthMismatch { got: Self::QUBITS, expected: prog.n });
        }
        if out.len() != observables.len() {
            return Err(Error::LengthMismatch { got: out.len(), expected: observables.len() });
        }
        let mut support = 0u32;
        for o in observables {
            if o.min_qubits() > prog.n {
                return Err(Error::QubitOutOfRange { qubit: o.min_qubits() - 1, qubits: prog.n });
            }
            support |= o.x | o.z;
        }
        Ok(support)
    }

    /// Whether a step runs (final blocks on qubits no observable reads do not).
    #[inline]
    fn runs<const CAP: usize>(prog: &StateProgram<T, CAP>, step: Step, observed: u32) -> bool {
        match step {
            Step::Block(bi) => {
                let b = prog.block(bi);
                !(b.last && observed >> b.q & 1 == 0)
            }
            _ => true,
        }
    }

    /// `dst ← step(src)`.
    fn apply_step<const CAP: usize>(prog: &StateProgram<T, CAP>, step: Step, src: &[[T; D]; 2], dst: &mut [[T; D]; 2]) {
        let n = Self::QUBITS;
        match step {
            Step::Block(bi) => {
                let b = prog.block(bi);
                block_apply(src, dst, bit(n, b.q as usize), prog.block_matrix(b));
            }
            Step::Diagonal(r) => {
                let run = prog.runs[r as usize];
                if D <= 64 {
                    // The CZ signs while copying.
                    let mask = run.2;
                    for k in 0..2 {
                        for (j, (d, s)) in dst[k].iter_mut().zip(src[k].iter()).enumerate() {
                            let f = if mask >> j & 1 == 1 { -T::one() } else { T::one() };
                            *d = *s * f;
                        }
                    }
                    let [re, im] = dst;
                    diagonal_phases(prog, re, im, run, false);
                } else {
                    *dst = *src;
                    let [re, im] = dst;
                    diagonal(prog, re, im, run, false);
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

    /// Runs a bound program from |0…0⟩ and writes `⟨O_k⟩` to `out`.
    pub fn forward<const CAP: usize>(
        &mut self,
        prog: &StateProgram<T, CAP>,
        observables: &[PauliString],
        out: &mut [T],
    ) -> Result<()> {
        let observed = Self::check(prog, observables, out)?;
        self.observed = observed;
        let n = Self::QUBITS;
        let steps = &prog.steps.as_flattened()[..prog.n_steps];
        let rest = &steps[prog.initial..];
        self.executed = rest.iter().filter(|s| Self::runs(prog, **s, observed)).count();
        self.stored = self.executed < K;
        // The product state of the leading blocks: amplitude j is Π_q column 0 of U_q at bit q of j.
        let mut cols = [[C::new(T::one(), T::zero()), C::new(T::zero(), T::zero())]; MAX_QUBITS];
        for s in &steps[..prog.initial] {
            if let Step::Block(bi) = *s {
                let b = prog.block(bi);
                let u = prog.block_matrix(b);
                cols[b.q as usize] = [u[0][0], u[1][0]];
            }
        }
        let start = if self.stored { &mut self.slots[0] } else { &mut self.psi };
        let [re, im] = start;
        *re = [T::zero(); D];
        *im = [T::zero(); D];
        re[0] = T::one();
        let mut len = 1;
        for col in cols.iter().take(n) {
            // Append a less significant bit: new[2j + b] = old[j]·col[b], from the top down.
            for j in (0..len).rev() {
                let (r, i) = (re[j], im[j]);
                (re[2 * j + 1], im[2 * j + 1]) = cmul(col[1], r, i);
                (re[2 * j], im[2 * j]) = cmul(col[0], r, i);
            }
            len *= 2;
        }
        let mut j = 0;
        for &s in rest {
            if !Self::runs(prog, s, observed) {
                continue;
            }
            if self.stored {
                let (done, next) = self.slots.split_at_mut(j + 1);
                Self::apply_step(prog, s, &done[j], &mut next[0]);
            } else {
                let src = self.psi;
                Self::apply_step(prog, s, &src, &mut self.psi);
            }
            j += 1;
        }
        self.ready = true;
        for (o, p) in out.iter_mut().zip(observables) {
            *o = expectation(self.state(), p);
        }
        Ok(())
    }

    /// Adds `∂/∂params Σ_k weights[k]·⟨O_k⟩` to `grad` for the last [`FastStateTape::forward`] of `prog`.
    /// Consumes the stored state: run forward again before another backward.
    #[allow(clippy::too_many_arguments)]
    pub fn backward<const CAP: usize>(
        &mut self,
        prog: &StateProgram<T, CAP>,
        circuit: &Circuit<T, CAP>,
        params: &[T],
        inputs: &[T],
        observables: &[PauliString],
        weights: &[T],
        grad: &mut [T],
    ) -> Result<()> {
        let observed = Self::check(prog, observables, weights)?;
        // `bind` checked the values; the gradient only indexes them.
        if params.len() < circuit.param_len() || inputs.len() < circuit.input_len() {
            return Err(Error::LengthMismatch { got: params.len(), expected: circuit.param_len() });
        }
        if grad.len() < circuit.param_len() {
            return Err(Error::LengthMismatch { got: grad.len(), expected: circuit.param_len() });
        }
        if !self.ready || observed != self.observed || circuit.ops().len() != prog.n_ops {
            return Err(Error::LengthMismatch { got: observed as usize, expected: self.observed as usize });
        }
        self.ready = false;
        let n = Self::QUBITS;
        // λ = Σ_k w_k P_k ψ.
        let mut lambda = [[T::zero(); D]; 2];
        {
            let [pr, pi] = self.state();
            let [lr, li] = &mut lambda;
            for (p, &w) in observables.iter().zip(weights) {
                if w == T::zero() {
                    continue;
                }
                let (xm, zm) = p.basis_masks(n);
                let (br, bi) = i_power(p.y_count());
                let base = C::new(T::of(br as f64) * w, T::of(bi as f64) * w);
                let sign = super::parity_signs::<T, D>(zm);
                for j in 0..D {
                    let f = base * sign[j];
                    let (r, i) = cmul(f, pr[j], pi[j]);
                    lr[j ^ xm] = lr[j ^ xm] + r;
                    li[j ^ xm] = li[j ^ xm] + i;
                }
            }
        }
        self.lambda = lambda;
        let ops = circuit.ops();
        let steps = &prog.steps.as_flattened()[..prog.n_steps];
        let mut j = self.executed;
        for &s in steps[prog.initial..].iter().rev() {
            if !Self::runs(prog, s, observed) {
                continue;
            }
            if self.stored {
                // ψ after this step is the slot it wrote.
                Self::back_step(prog, s, &self.slots[j], &mut self.lambda, ops, inputs, grad);
            } else {
                Self::back_step(prog, s, &self.psi, &mut self.lambda, ops, inputs, grad);
                Self::undo(prog, s, &mut self.psi);
            }
            j -= 1;
        }
        // The leading blocks made the product state: undo them one by one from it.
        if self.stored {
            self.psi = self.slots[0];
        }
        for &s in steps[..prog.initial].iter().rev() {
            Self::back_step(prog, s, &self.psi, &mut self.lambda, ops, inputs, grad);
            Self::undo(prog, s, &mut self.psi);
        }
        Ok(())
    }

    /// `ψ ← step⁻¹ ψ`.
    fn undo<const CAP: usize>(prog: &StateProgram<T, CAP>, step: Step, psi: &mut [[T; D]; 2]) {
        let n = Self::QUBITS;
        match step {
            Step::Block(bi) => {
                let b = prog.block(bi);
                let u = crate::sim::complex::mat2_dagger(prog.block_matrix(b));
                let src = *psi;
                block_apply(&src, psi, bit(n, b.q as usize), &u);
            }
            Step::Diagonal(r) => {
                let [re, im] = psi;
                diagonal(prog, re, im, prog.runs[r as usize], true);
            }
            Step::Cnot(a, b) => {
                let (cm, tm) = (bit(n, a as usize), bit(n, b as usize));
                cnot(&mut psi[0], cm, tm);
                cnot(&mut psi[1], cm, tm);
            }
        }
    }

    /// The gradients of one step from ψ and λ after it, then `λ ← step† λ`.
    fn back_step<const CAP: usize>(
        prog: &StateProgram<T, CAP>,
        step: Step,
        psi: &[[T; D]; 2],
        lambda: &mut [[T; D]; 2],
        ops: &[crate::sim::circuit::Op<T>],
        inputs: &[T],
        grad: &mut [T],
    ) {
        let n = Self::QUBITS;
        match step {
            Step::Block(bi) => {
                let b = prog.block(bi);
                let w = block_backward(psi, lambda, bit(n, b.q as usize), prog.block_matrix(b), b.trainable);
                if b.trainable {
                    // ∂L/∂θ_k = (Q_k e_k)·ω: column `axis` of the Bloch rotation of the gates after k.
                    for gr in &prog.grads[b.grads.0 as usize..b.grads.1 as usize] {
                        let g = gr.v[0] * w[0] + gr.v[1] * w[1] + gr.v[2] * w[2];
                        super::accumulate(&ops[gr.op as usize], g, prog.dfac[gr.op as usize], inputs, grad);
                    }
                    if b.split != NO_SPLIT {
                        let atoms = &prog.atoms.as_flattened()[b.atoms.0 as usize..b.atoms.1 as usize];
                        let split = b.split as usize;
                        let mut cur = prog.rots[b.tail as usize];
                        for atom in atoms[..=split].iter().rev() {
                            match *atom {
                                Atom::Static(_, ri) => cur = ptm::mul(&cur, &prog.rots[ri as usize]),
                                Atom::Gate { op, axis, dynamic, c, s } => {
                                    let (c, s) = if dynamic { prog.cs[op as usize] } else { (c, s) };
                                    let a = axis as usize;
                                    if !core::ptr::eq(atom, &atoms[split]) {
                                        let g = cur[0][a] * w[0] + cur[1][a] * w[1] + cur[2][a] * w[2];
                                        super::accumulate(&ops[op as usize], g, prog.dfac[op as usize], inputs, grad);
                                    }
                                    // The Bloch rotation turns by the full angle.
                                    ptm::rotate_columns(&mut cur, a, c * c - s * s, T::of(2.0) * s * c);
                                }
                            }
                        }
                    }
                }
            }
            Step::Diagonal(r) => {
                let run = prog.runs[r as usize];
                let [pr, pi] = psi;
                // The gates of a run commute: each CPhase's gradient is taken after the whole run.
                for g in &prog.diags[run.0 as usize..run.1 as usize] {
                    let Some(op) = g.cphase else { continue };
                    if matches!(ops[op as usize].angle, Angle::Fixed(_)) {
                        continue;
                    }
                    let mm = bit(n, g.a as usize) | bit(n, g.b as usize);
                    // Im⟨λ|G|ψ⟩ with G = −2|11⟩⟨11|.
                    let mut acc = T::zero();
                    for j in 0..D {
                        if j & mm == mm {
                            acc = acc + (lambda[0][j] * pi[j] - lambda[1][j] * pr[j]);
                        }
                    }
                    super::accumulate(&ops[op as usize], T::of(-2.0) * acc, prog.dfac[op as usize], inputs, grad);
                }
                let [lr, li] = lambda;
                diagonal(prog, lr, li, run, true);
            }
            Step::Cnot(a, b) => {
                let (cm, tm) = (bit(n, a as usize), bit(n, b as usize));
                cnot(&mut lambda[0], cm, tm);
                cnot(&mut lambda[1], cm, tm);
            }
        }
    }
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize> super::CompiledEngine<T, CAP>
    for FastStateTape<T, D, K>
{
    type Program = StateProgram<T, CAP>;

    fn handles(noise: &NoiseModel<T>) -> bool {
        applies(noise)
    }
    #[inline]
    fn matches(program: &Self::Program, problem: &crate::sim::problem::Problem<'_, T, CAP>) -> bool {
        applies(&problem.noise) && program.matches(problem.circuit, problem.params)
    }
    fn compile(program: &mut Self::Program, problem: &crate::sim::problem::Problem<'_, T, CAP>) -> Result<()> {
        if !applies(&problem.noise) {
            return Err(Error::UnsupportedChannel);
        }
        program.compile_into(problem.circuit, problem.params)
    }
    #[inline]
    fn bind(program: &mut Self::Program, problem: &crate::sim::problem::Problem<'_, T, CAP>) -> Result<()> {
        program.bind(problem.circuit, problem.params, problem.inputs)
    }
    #[inline]
    fn forward(
        &mut self,
        program: &Self::Program,
        problem: &crate::sim::problem::Problem<'_, T, CAP>,
        out: &mut [T],
    ) -> Result<()> {
        FastStateTape::forward(self, program, problem.observables, out)
    }
    #[inline]
    fn backward(
        &mut self,
        program: &Self::Program,
        problem: &crate::sim::problem::Problem<'_, T, CAP>,
        weights: &[T],
        grad: &mut [T],
    ) -> Result<()> {
        let p = problem;
        FastStateTape::backward(self, program, p.circuit, p.params, p.inputs, p.observables, weights, grad)
    }
}

impl<T: Real, const D: usize, const K: usize> Default for FastStateTape<T, D, K> {
    fn default() -> Self {
        Self::new()
    }
}

/// `⟨ψ|P|ψ⟩ = Σ_j conj(ψ_{j⊕x}) c(j) ψ_j` (only the real part survives).
fn expectation<T: Real, const D: usize>(psi: &[[T; D]; 2], p: &PauliString) -> T {
    let [re, im] = psi;
    let (xm, zm) = p.basis_masks(D.trailing_zeros() as usize);
    let (br, bi) = i_power(p.y_count());
    let sign = super::parity_signs::<T, D>(zm);
    let (mut ar, mut ai) = (T::zero(), T::zero());
    for j in 0..D {
        let k = j ^ xm;
        // conj(ψ_k)·ψ_j·sign_j
        ar = ar + (re[k] * re[j] + im[k] * im[j]) * sign[j];
        ai = ai + (re[k] * im[j] - im[k] * re[j]) * sign[j];
    }
    // Re((ar + i·ai)·i^{#Y})
    T::of(br as f64) * ar - T::of(bi as f64) * ai
}

/// Whether the statevector engine applies: no noise.
pub fn applies<T: Real>(noise: &NoiseModel<T>) -> bool {
    noise.is_noiseless()
}
