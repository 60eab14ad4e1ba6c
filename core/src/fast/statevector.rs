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
use super::{axis_of, same, source, Source};
use crate::circuit::{Angle, Circuit, MAX_QUBITS};
use crate::complex::{mat2_mul, Mat2, C};
use crate::error::{Error, Result};
use crate::gate::GateKind;
use crate::gradient::accumulate;
use crate::noise::NoiseModel;
use crate::pauli::{i_power, PauliString};
use crate::state::{bit, qubits_of};
use crate::Real;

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
    atoms: (u16, u16),
    parts: (u16, u16),
}

/// A fused static unitary and its Bloch rotation (for gradient prefixes).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Static<T> {
    u: Mat2<T>,
    r: Mat3<T>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Atom<T> {
    Static(u16),
    /// `c`, `s`: cosine and sine of half the angle.
    Gate {
        op: u16,
        axis: u8,
        dynamic: bool,
        c: T,
        s: T,
    },
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Part {
    Static(u16),
    Dynamic { op: u16, axis: u8 },
}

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
    mats: [[Static<T>; 2]; CAP],
    n_mats: usize,
    runs: [(u16, u16); CAP],
    n_runs: usize,
    diags: [DiagGate; CAP],
    n_diags: usize,
    dynamic: [u16; CAP],
    n_dynamic: usize,
    /// Per op: `(cos θ/2, sin θ/2)` of an encoded rotation, `(cos θ, sin θ)` of a CPhase (set by `bind`).
    cs: [(T, T); CAP],
    key: [T; CAP],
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
        Open { atoms: [Atom::Static(0); SCRATCH], len: 0, run: id2(), run_set: false, trainable: false }
    }
}

fn id2<T: Real>() -> Mat2<T> {
    let (o, z) = (crate::complex::one(), crate::complex::zero());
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

/// `R_axis · u` without a full product.
#[inline]
fn rotate<T: Real>(u: &Mat2<T>, axis: usize, c: T, s: T) -> Mat2<T> {
    let mut r = *u;
    match axis {
        0 => {
            for j in 0..2 {
                let (a, b) = (u[0][j], u[1][j]);
                r[0][j] = C::new(c * a.re + s * b.im, c * a.im - s * b.re);
                r[1][j] = C::new(c * b.re + s * a.im, c * b.im - s * a.re);
            }
        }
        1 => {
            for j in 0..2 {
                let (a, b) = (u[0][j], u[1][j]);
                r[0][j] = a * c - b * s;
                r[1][j] = a * s + b * c;
            }
        }
        _ => {
            for j in 0..2 {
                let (a, b) = (u[0][j], u[1][j]);
                r[0][j] = a * C::new(c, -s);
                r[1][j] = b * C::new(c, s);
            }
        }
    }
    r
}

fn cap_err<const CAP: usize>(what: usize) -> Error {
    Error::CapacityExceeded { capacity: what * CAP }
}

impl<T: Real, const CAP: usize> StateProgram<T, CAP> {
    /// An empty (invalid) program, to compile into.
    pub fn new() -> Self {
        let z = crate::complex::zero();
        let block = Block { q: 0, trainable: false, last: false, atoms: (0, 0), parts: (0, 0) };
        StateProgram {
            n: 0,
            n_ops: 0,
            steps: [[Step::Block(0); 2]; CAP],
            n_steps: 0,
            initial: 0,
            blocks: [[block; 2]; CAP],
            n_blocks: 0,
            atoms: [[Atom::Static(0); 3]; CAP],
            n_atoms: 0,
            parts: [[Part::Static(0); 3]; CAP],
            n_parts: 0,
            mats: [[Static { u: [[z; 2]; 2], r: ptm::identity() }; 2]; CAP],
            n_mats: 0,
            runs: [(0, 0); CAP],
            n_runs: 0,
            diags: [DiagGate { a: 0, b: 0, cphase: None }; CAP],
            n_diags: 0,
            dynamic: [0; CAP],
            n_dynamic: 0,
            cs: [(T::one(), T::zero()); CAP],
            key: [T::zero(); CAP],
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
        self.n_runs = 0;
        self.n_diags = 0;
        self.n_dynamic = 0;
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
                        self.push_dynamic(i)?;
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
                            self.push_dynamic(i)?;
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
                    let (s, e) = self.runs[r as usize];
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

    fn push_dynamic(&mut self, op: usize) -> Result<()> {
        if self.n_dynamic >= CAP {
            return Err(cap_err::<CAP>(1));
        }
        self.dynamic[self.n_dynamic] = op as u16;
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
        self.mats.as_flattened_mut()[self.n_mats] = Static { u, r: ptm::unitary_ptm(&u) };
        self.n_mats += 1;
        Ok((self.n_mats - 1) as u16)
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
            self.runs[self.n_runs] = (s as u16, self.n_diags as u16);
            self.n_runs += 1;
            self.push_step(Step::Diagonal((self.n_runs - 1) as u16))?;
        }
        Ok(())
    }

    fn gate(&mut self, o: &mut Open<T>, q: usize, run: &mut Option<(usize, u32)>, atom: Atom<T>) -> Result<()> {
        if o.len + 3 > SCRATCH {
            self.flush(o, q, run)?;
        }
        if o.run_set {
            o.atoms[o.len] = Atom::Static(self.push_mat(o.run)?);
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
            o.atoms[o.len] = Atom::Static(self.push_mat(o.run)?);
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
                Atom::Static(mi) => {
                    let m = self.mats.as_flattened()[mi as usize].u;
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
        if let Some(a) = acc {
            let mi = self.push_mat(a)?;
            self.push_part(Part::Static(mi))?;
        }
        if self.n_blocks >= 2 * CAP {
            return Err(cap_err::<CAP>(2));
        }
        self.blocks.as_flattened_mut()[self.n_blocks] = Block {
            q: q as u8,
            trainable: o.trainable,
            last: false,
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
        circuit.check_lengths(params, inputs)?;
        if !self.valid || self.n_ops != circuit.ops().len() {
            return Err(Error::LengthMismatch { got: circuit.ops().len(), expected: self.n_ops });
        }
        for &i in &self.dynamic[..self.n_dynamic] {
            let op = &circuit.ops()[i as usize];
            let angle = circuit.angle_of(op, params, inputs);
            let (s, c) = if op.kind == GateKind::CPhase { angle.sin_cos() } else { (angle * T::of(0.5)).sin_cos() };
            self.cs[i as usize] = (c, s);
        }
        self.bound = true;
        Ok(())
    }

    fn block(&self, i: u16) -> &Block {
        &self.blocks.as_flattened()[i as usize]
    }

    fn block_matrix(&self, b: &Block) -> Mat2<T> {
        let mut acc: Option<Mat2<T>> = None;
        for part in &self.parts.as_flattened()[b.parts.0 as usize..b.parts.1 as usize] {
            acc = Some(match *part {
                Part::Static(mi) => {
                    let m = &self.mats.as_flattened()[mi as usize].u;
                    match acc {
                        None => *m,
                        Some(a) => mat2_mul(m, &a),
                    }
                }
                Part::Dynamic { op, axis } => {
                    let (c, s) = self.cs[op as usize];
                    match acc {
                        None => rotation(axis as usize, c, s),
                        Some(a) => rotate(&a, axis as usize, c, s),
                    }
                }
            });
        }
        acc.unwrap_or_else(id2)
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

fn block_forward<T: Real, const D: usize>(re: &mut [T; D], im: &mut [T; D], m: usize, u: &Mat2<T>) {
    let [[u00, u01], [u10, u11]] = *u;
    let z = T::zero();
    if u01.re == z && u01.im == z && u10.re == z && u10.im == z {
        for (br, bi) in re.chunks_exact_mut(2 * m).zip(im.chunks_exact_mut(2 * m)) {
            let (ar, brr) = br.split_at_mut(m);
            let (ai, bii) = bi.split_at_mut(m);
            for (r, i) in ar.iter_mut().zip(ai.iter_mut()) {
                (*r, *i) = cmul(u00, *r, *i);
            }
            for (r, i) in brr.iter_mut().zip(bii.iter_mut()) {
                (*r, *i) = cmul(u11, *r, *i);
            }
        }
        return;
    }
    for (br, bi) in re.chunks_exact_mut(2 * m).zip(im.chunks_exact_mut(2 * m)) {
        let (ar, brr) = br.split_at_mut(m);
        let (ai, bii) = bi.split_at_mut(m);
        for (((xr, xi), yr), yi) in ar.iter_mut().zip(ai.iter_mut()).zip(brr.iter_mut()).zip(bii.iter_mut()) {
            let (a_r, a_i, b_r, b_i) = (*xr, *xi, *yr, *yi);
            *xr = u00.re * a_r - u00.im * a_i + u01.re * b_r - u01.im * b_i;
            *xi = u00.re * a_i + u00.im * a_r + u01.re * b_i + u01.im * b_r;
            *yr = u10.re * a_r - u10.im * a_i + u11.re * b_r - u11.im * b_i;
            *yi = u10.re * a_i + u10.im * a_r + u11.re * b_i + u11.im * b_r;
        }
    }
}

/// Undoes a block on ψ and λ (`U†`), returning `ω_j = Im Σ ⟨λ|σ_j|ψ⟩` over the qubit's pairs, before it.
#[allow(clippy::too_many_arguments)]
fn block_backward<T: Real, const D: usize>(
    pr: &mut [T; D],
    pi: &mut [T; D],
    lr: &mut [T; D],
    li: &mut [T; D],
    m: usize,
    u: &Mat2<T>,
    want: bool,
) -> [T; 3] {
    // U† = [[conj u00, conj u10], [conj u01, conj u11]].
    let [[u00, u01], [u10, u11]] = *u;
    let (v00, v01, v10, v11) = (u00.conj(), u10.conj(), u01.conj(), u11.conj());
    let undo = |a_r: T, a_i: T, b_r: T, b_i: T| {
        (
            v00.re * a_r - v00.im * a_i + v01.re * b_r - v01.im * b_i,
            v00.re * a_i + v00.im * a_r + v01.re * b_i + v01.im * b_r,
            v10.re * a_r - v10.im * a_i + v11.re * b_r - v11.im * b_i,
            v10.re * a_i + v10.im * a_r + v11.re * b_i + v11.im * b_r,
        )
    };
    let (mut wx, mut wy, mut wz) = (T::zero(), T::zero(), T::zero());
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
            let (ar, ai, br, bi) = undo(*a_r, *a_i, *b_r, *b_i);
            let (cr, ci, dr, di) = undo(*c_r, *c_i, *d_r, *d_i);
            (*a_r, *a_i, *b_r, *b_i) = (ar, ai, br, bi);
            (*c_r, *c_i, *d_r, *d_i) = (cr, ci, dr, di);
            if want {
                // ψ = (a, b), λ = (c, d): S01 = a·conj(d), S10 = b·conj(c), S00 = a·conj(c), S11 = b·conj(d).
                let (s01r, s01i) = (ar * dr + ai * di, ai * dr - ar * di);
                let (s10r, s10i) = (br * cr + bi * ci, bi * cr - br * ci);
                let s00i = ai * cr - ar * ci;
                let s11i = bi * dr - br * di;
                wx = wx + s01i + s10i;
                wy = wy + s01r - s10r;
                wz = wz + s00i - s11i;
            }
        }
    }
    [wx, wy, wz]
}

/// Applies a run of diagonal gates (`inverse`: their inverse).
fn diagonal<T: Real, const D: usize, const CAP: usize>(
    prog: &StateProgram<T, CAP>,
    re: &mut [T; D],
    im: &mut [T; D],
    run: (u16, u16),
    inverse: bool,
) {
    let n = qubits_of(D);
    let gates = &prog.diags[run.0 as usize..run.1 as usize];
    let mut czs = [0usize; 64];
    let mut n_cz = 0;
    let mut any_phase = false;
    for g in gates {
        if g.cphase.is_none() && n_cz < 64 {
            czs[n_cz] = bit(n, g.a as usize) | bit(n, g.b as usize);
            n_cz += 1;
        } else {
            any_phase = true;
        }
    }
    let czs = &czs[..n_cz];
    for (j, (r, i)) in re.iter_mut().zip(im.iter_mut()).enumerate() {
        let flips = czs.iter().filter(|&&m| j & m == m).count();
        if flips & 1 == 1 {
            *r = -*r;
            *i = -*i;
        }
    }
    if any_phase {
        let mut seen_cz = 0;
        for g in gates {
            let m = bit(n, g.a as usize) | bit(n, g.b as usize);
            let ph = match g.cphase {
                Some(op) => {
                    let (c, s) = prog.cs[op as usize];
                    C::new(c, if inverse { -s } else { s })
                }
                None => {
                    seen_cz += 1;
                    if seen_cz <= n_cz {
                        continue;
                    }
                    C::new(-T::one(), T::zero())
                }
            };
            for (j, (r, i)) in re.iter_mut().zip(im.iter_mut()).enumerate() {
                if j & m == m {
                    (*r, *i) = cmul(ph, *r, *i);
                }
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

/// Workspace of the fast statevector engine: the state, the adjoint and a product-state scratch.
pub struct FastStateTape<T, const D: usize> {
    re: [T; D],
    im: [T; D],
    lr: [T; D],
    li: [T; D],
    /// Support of the observables of the last forward (final blocks elsewhere were skipped).
    observed: u32,
}

impl<T: Real, const D: usize> FastStateTape<T, D> {
    /// Number of qubits.
    pub const QUBITS: usize = qubits_of(D);

    /// An empty tape.
    pub fn new() -> Self {
        FastStateTape { re: [T::zero(); D], im: [T::zero(); D], lr: [T::zero(); D], li: [T::zero(); D], observed: 0 }
    }

    /// The final state of the last forward pass (final blocks on unobserved qubits left out).
    pub fn amplitudes(&self) -> impl Iterator<Item = C<T>> + '_ {
        self.re.iter().zip(self.im.iter()).map(|(r, i)| C::new(*r, *i))
    }

    fn check<const CAP: usize>(prog: &StateProgram<T, CAP>, observables: &[PauliString], out: &[T]) -> Result<u32> {
        if !prog.bound {
            return Err(Error::LengthMismatch { got: 0, expected: prog.n_ops });
        }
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
        // The product state of the leading blocks: amplitude j is Π_q column 0 of U_q at bit q of j.
        let mut cols = [[C::new(T::one(), T::zero()), C::new(T::zero(), T::zero())]; MAX_QUBITS];
        for s in &steps[..prog.initial] {
            if let Step::Block(bi) = *s {
                let b = prog.block(bi);
                let u = prog.block_matrix(b);
                cols[b.q as usize] = [u[0][0], u[1][0]];
            }
        }
        self.re = [T::zero(); D];
        self.im = [T::zero(); D];
        self.re[0] = T::one();
        let mut len = 1;
        for col in cols.iter().take(n) {
            // Amplitudes [0, len) hold the first qubits; qubit q is the next most significant... build by
            // appending a less significant bit: new[2j + b] = old[j]·col[b], from the top down.
            for j in (0..len).rev() {
                let (r, i) = (self.re[j], self.im[j]);
                (self.re[2 * j + 1], self.im[2 * j + 1]) = cmul(col[1], r, i);
                (self.re[2 * j], self.im[2 * j]) = cmul(col[0], r, i);
            }
            len *= 2;
        }
        for &s in &steps[prog.initial..] {
            match s {
                Step::Block(bi) => {
                    let b = prog.block(bi);
                    if b.last && observed >> b.q & 1 == 0 {
                        continue;
                    }
                    block_forward(&mut self.re, &mut self.im, bit(n, b.q as usize), &prog.block_matrix(b));
                }
                Step::Diagonal(r) => diagonal(prog, &mut self.re, &mut self.im, prog.runs[r as usize], false),
                Step::Cnot(a, b) => {
                    let (cm, tm) = (bit(n, a as usize), bit(n, b as usize));
                    cnot(&mut self.re, cm, tm);
                    cnot(&mut self.im, cm, tm);
                }
            }
        }
        for (o, p) in out.iter_mut().zip(observables) {
            *o = self.expectation(p);
        }
        Ok(())
    }

    fn expectation(&self, p: &PauliString) -> T {
        let (xm, zm) = p.basis_masks(Self::QUBITS);
        let (br, bi) = i_power(p.y_count());
        let base = C::new(T::of(br as f64), T::of(bi as f64));
        // ⟨ψ|P|ψ⟩ = Σ_j conj(ψ_{j⊕x}) c(j) ψ_j; only the real part survives.
        let mut acc = C::new(T::zero(), T::zero());
        for j in 0..D {
            let k = j ^ xm;
            let t = C::new(self.re[k], -self.im[k]) * C::new(self.re[j], self.im[j]);
            acc = if (j & zm).count_ones() & 1 == 1 { acc - t } else { acc + t };
        }
        (acc * base).re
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
        circuit.check_lengths(params, inputs)?;
        if grad.len() < circuit.param_len() {
            return Err(Error::LengthMismatch { got: grad.len(), expected: circuit.param_len() });
        }
        if observed != self.observed || circuit.ops().len() != prog.n_ops {
            return Err(Error::LengthMismatch { got: observed as usize, expected: self.observed as usize });
        }
        let n = Self::QUBITS;
        // λ = Σ_k w_k P_k ψ.
        self.lr = [T::zero(); D];
        self.li = [T::zero(); D];
        for (p, &w) in observables.iter().zip(weights) {
            if w == T::zero() {
                continue;
            }
            let (xm, zm) = p.basis_masks(n);
            let (br, bi) = i_power(p.y_count());
            let base = C::new(T::of(br as f64) * w, T::of(bi as f64) * w);
            for j in 0..D {
                let f = if (j & zm).count_ones() & 1 == 1 { -base } else { base };
                let (r, i) = cmul(f, self.re[j], self.im[j]);
                self.lr[j ^ xm] = self.lr[j ^ xm] + r;
                self.li[j ^ xm] = self.li[j ^ xm] + i;
            }
        }
        let ops = circuit.ops();
        let steps = &prog.steps.as_flattened()[..prog.n_steps];
        for &s in steps.iter().rev() {
            match s {
                Step::Block(bi) => {
                    let b = prog.block(bi);
                    if b.last && observed >> b.q & 1 == 0 {
                        continue;
                    }
                    let u = prog.block_matrix(b);
                    let m = bit(n, b.q as usize);
                    let w = block_backward(&mut self.re, &mut self.im, &mut self.lr, &mut self.li, m, &u, b.trainable);
                    if b.trainable {
                        let mut cur = ptm::identity::<T>();
                        for atom in &prog.atoms.as_flattened()[b.atoms.0 as usize..b.atoms.1 as usize] {
                            match *atom {
                                Atom::Static(mi) => cur = ptm::mul(&prog.mats.as_flattened()[mi as usize].r, &cur),
                                Atom::Gate { op, axis, dynamic, c, s } => {
                                    let (c, s) = if dynamic { prog.cs[op as usize] } else { (c, s) };
                                    let v = cur[axis as usize];
                                    let g = v[0] * w[0] + v[1] * w[1] + v[2] * w[2];
                                    accumulate(&ops[op as usize], g, params, inputs, grad);
                                    // The Bloch rotation turns by the full angle.
                                    ptm::rotate_rows(&mut cur, axis as usize, c * c - s * s, T::of(2.0) * s * c);
                                }
                            }
                        }
                    }
                }
                Step::Diagonal(r) => {
                    let run = prog.runs[r as usize];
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
                                acc = acc + (self.lr[j] * self.im[j] - self.li[j] * self.re[j]);
                            }
                        }
                        accumulate(&ops[op as usize], T::of(-2.0) * acc, params, inputs, grad);
                    }
                    diagonal(prog, &mut self.re, &mut self.im, run, true);
                    diagonal(prog, &mut self.lr, &mut self.li, run, true);
                }
                Step::Cnot(a, b) => {
                    let (cm, tm) = (bit(n, a as usize), bit(n, b as usize));
                    cnot(&mut self.re, cm, tm);
                    cnot(&mut self.im, cm, tm);
                    cnot(&mut self.lr, cm, tm);
                    cnot(&mut self.li, cm, tm);
                }
            }
        }
        Ok(())
    }
}

impl<T: Real, const D: usize> Default for FastStateTape<T, D> {
    fn default() -> Self {
        Self::new()
    }
}

/// Whether the statevector engine applies: no noise.
pub fn applies<T: Real>(noise: &NoiseModel<T>) -> bool {
    noise.is_noiseless()
}
