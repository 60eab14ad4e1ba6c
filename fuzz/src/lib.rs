//! Shared decoding and checks of the decohere-core fuzz targets.
//!
//! Each target's input is decoded (by a hand-written `Arbitrary` impl) into a small program whose `Debug` output
//! is a readable op list with the qubit indices and values actually passed to the core, so
//! `cargo fuzz fmt <target> <artifact>` shows what a crashing input does.
//!
//! The checks here are written independently of the core's own helpers (e.g. `hermiticity_defect` uses
//! `Float::max`, which skips NaN), and treat NaN as a failure.

use arbitrary::{Result, Unstructured};
use decohere_core::sim::complex::{Mat2, C};
use decohere_core::{DensityMatrix, Encoding, GateKind, PauliString, StateVector};

/// Tolerance of every invariant the targets assert.
pub const TOL: f64 = 1e-9;

/// Every gate kind, `U` included.
pub const KINDS: [GateKind; 12] = [
    GateKind::Rx,
    GateKind::Ry,
    GateKind::Rz,
    GateKind::H,
    GateKind::X,
    GateKind::Y,
    GateKind::Z,
    GateKind::S,
    GateKind::U,
    GateKind::Cz,
    GateKind::Cnot,
    GateKind::CPhase,
];

/// Register dimension `D` (2, 4, 8, 16) chosen by a byte.
pub fn dim_of(byte: u8) -> usize {
    2 << (byte % 4)
}

/// Runs `$f::<D>($arg)` for the dimension `$d` in {2, 4, 8, 16}.
#[macro_export]
macro_rules! dispatch_dim {
    ($d:expr, $f:ident, $arg:expr) => {
        match $d {
            2 => $f::<2>($arg),
            4 => $f::<4>($arg),
            8 => $f::<8>($arg),
            _ => $f::<16>($arg),
        }
    };
}

/// A qubit index as passed to the core: mostly 0..=4 (so 1–4-qubit registers see valid and just-out-of-range
/// indices), sometimes far out of range.
pub fn qubit(u: &mut Unstructured) -> Result<usize> {
    let b: u8 = u.arbitrary()?;
    Ok(match b {
        0..=0xef => (b % 5) as usize,
        0xf0 => 16,
        0xf1 => 31,
        0xf2 => 32,
        0xf3 => 255,
        0xf4 => 256,
        0xf5 => 1 << 32,
        0xf6 => usize::MAX,
        0xf7 => usize::MAX - 1,
        _ => u.arbitrary::<usize>()?,
    })
}

/// A qubit list: usually of the right length `arity`, sometimes 0–3 long.
pub fn qubit_list(u: &mut Unstructured, arity: usize) -> Result<Vec<usize>> {
    let tag: u8 = u.arbitrary()?;
    let len = if tag < 0xf0 { arity } else { (tag % 4) as usize };
    (0..len).map(|_| qubit(u)).collect()
}

/// Whether a gate or channel on `qubits` with `arity` fits an `n`-qubit register: the core's contract.
pub fn qubits_valid(qubits: &[usize], arity: usize, n: usize) -> bool {
    qubits.len() == arity && qubits.iter().all(|&q| q < n) && (arity != 2 || qubits[0] != qubits[1])
}

const SPECIAL: [f64; 20] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.25,
    0.75,
    15.0 / 16.0,
    1.0 / 3.0,
    core::f64::consts::PI,
    core::f64::consts::FRAC_PI_2,
    1e-300,
    5e-324,
    -5e-324,
    1e150,
    -1e150,
    f64::MAX,
    f64::MIN,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
];

/// An angle: mostly in [-4π, 4π], sometimes special or any bit pattern (NaN, ±∞, huge, subnormal).
pub fn angle(u: &mut Unstructured) -> Result<f64> {
    let tag: u8 = u.arbitrary()?;
    Ok(match tag {
        0..=199 => (u.arbitrary::<u16>()? as f64 / 65535.0 - 0.5) * 8.0 * core::f64::consts::PI,
        200..=239 => SPECIAL[(tag - 200) as usize % SPECIAL.len()],
        _ => f64::from_bits(u.arbitrary()?),
    })
}

/// A finite angle, for paths whose inputs the core does not validate.
pub fn finite_angle(u: &mut Unstructured) -> Result<f64> {
    let a = angle(u)?;
    Ok(if a.is_finite() { a } else { 0.0 })
}

/// A channel parameter: mostly in [-0.1, 1.1] (around every range boundary), sometimes special or any bits.
pub fn probability(u: &mut Unstructured) -> Result<f64> {
    let tag: u8 = u.arbitrary()?;
    Ok(match tag {
        0..=159 => u.arbitrary::<u16>()? as f64 / 65535.0 * 1.2 - 0.1,
        160..=175 => [0.75, 1.0, 15.0 / 16.0][(tag % 3) as usize],
        176..=191 => {
            // Just outside or inside a boundary.
            let b = [0.0, 0.75, 1.0, 15.0 / 16.0][(tag % 4) as usize];
            let step = [f64::EPSILON, -f64::EPSILON, 1e-12, -1e-12][((tag / 4) % 4) as usize];
            b + step
        }
        192..=239 => SPECIAL[(tag - 192) as usize % SPECIAL.len()],
        _ => f64::from_bits(u.arbitrary()?),
    })
}

/// `e^{iα} RZ(β) RY(γ) RZ(δ)`: unitary to rounding for every finite angle.
pub fn unitary_from_angles(alpha: f64, beta: f64, gamma: f64, delta: f64) -> Mat2<f64> {
    let cis = |t: f64| C::new(t.cos(), t.sin());
    let (s, c) = (gamma / 2.0).sin_cos();
    let g = cis(alpha);
    // Halve first: β + δ overflows for huge finite angles.
    let e1 = cis(-(beta / 2.0 + delta / 2.0));
    let e2 = cis(-(beta / 2.0 - delta / 2.0));
    [[g * e1 * c, -(g * e2.conj() * s)], [g * e2 * s, g * e1.conj() * c]]
}

/// Whether every entry is finite.
pub fn mat2_finite(u: &Mat2<f64>) -> bool {
    u.iter().flatten().all(|z| z.re.is_finite() && z.im.is_finite())
}

/// Largest |(U U†)_ij − δ_ij|, NaN-propagating (NaN or ∞ for matrices with overflowing entries).
pub fn unitarity_defect(u: &Mat2<f64>) -> f64 {
    let mut worst = 0.0f64;
    for i in 0..2 {
        for j in 0..2 {
            let p = u[i][0] * u[j][0].conj() + u[i][1] * u[j][1].conj();
            let target = if i == j { 1.0 } else { 0.0 };
            let d = ((p.re - target).powi(2) + p.im.powi(2)).sqrt();
            if d.is_nan() || d > worst {
                worst = if d.is_nan() { f64::NAN } else { d };
            }
            if worst.is_nan() {
                return worst;
            }
        }
    }
    worst
}

/// A Pauli string by raw masks: usually within 4 qubits, sometimes anywhere in 32.
pub fn pauli(u: &mut Unstructured) -> Result<PauliString> {
    let tag: u8 = u.arbitrary()?;
    let (x, z): (u32, u32) = (u.arbitrary()?, u.arbitrary()?);
    Ok(if tag < 0xe0 { PauliString { x: x & 0xf, z: z & 0xf } } else { PauliString { x, z } })
}

/// An encoding.
pub fn encoding(u: &mut Unstructured) -> Result<Encoding> {
    Ok([Encoding::Tanh, Encoding::Arctan, Encoding::Identity][u.choose_index(3)?])
}

/// `|a − b|` for complex numbers, NaN-propagating.
pub fn cdist(a: C<f64>, b: C<f64>) -> f64 {
    let d = a - b;
    (d.re * d.re + d.im * d.im).sqrt()
}

/// `!(x <= tol)`: true for NaN too.
pub fn bad(x: f64, tol: f64) -> bool {
    !(x <= tol)
}

/// Asserts ‖ψ‖² = 1 within [`TOL`].
pub fn check_statevector<const D: usize>(psi: &StateVector<f64, D>, ctx: &dyn core::fmt::Debug) {
    let norm: f64 = psi.amplitudes().iter().map(|a| a.re * a.re + a.im * a.im).sum();
    assert!(!bad((norm - 1.0).abs(), TOL), "statevector norm² = {norm} after {ctx:?}");
}

/// Asserts Tr ρ = 1, ρ = ρ†, diagonal in [−TOL, 1 + TOL] and |ρ_ij|² ≤ ρ_ii ρ_jj + TOL (2×2 principal minors
/// of a positive matrix), all NaN-aware.
pub fn check_density<const D: usize>(rho: &DensityMatrix<f64, D>, ctx: &dyn core::fmt::Debug) {
    let m = rho.entries();
    let mut tr = C::new(0.0, 0.0);
    for i in 0..D {
        tr += m[i][i];
    }
    assert!(!bad(cdist(tr, C::new(1.0, 0.0)), TOL), "trace = {tr} after {ctx:?}");
    for i in 0..D {
        for j in 0..D {
            let d = cdist(m[i][j], m[j][i].conj());
            assert!(!bad(d, TOL), "not Hermitian: |ρ[{i}][{j}] − conj ρ[{j}][{i}]| = {d} after {ctx:?}");
        }
    }
    for i in 0..D {
        let p = m[i][i].re;
        assert!(p >= -TOL && p <= 1.0 + TOL, "probability ρ[{i}][{i}] = {p} outside [0, 1] after {ctx:?}");
    }
    for i in 0..D {
        for j in 0..D {
            let lhs = m[i][j].norm_sqr();
            let rhs = m[i][i].re * m[j][j].re;
            assert!(!bad(lhs - rhs, TOL), "not positive: |ρ[{i}][{j}]|² = {lhs} > ρ_ii ρ_jj = {rhs} after {ctx:?}");
        }
    }
}

/// Largest entry-wise distance between two density matrices (NaN-propagating).
pub fn density_distance<const D: usize>(a: &DensityMatrix<f64, D>, b: &DensityMatrix<f64, D>) -> f64 {
    let mut worst = 0.0f64;
    for i in 0..D {
        for j in 0..D {
            let d = cdist(a.entries()[i][j], b.entries()[i][j]);
            if d.is_nan() {
                return d;
            }
            worst = worst.max(d);
        }
    }
    worst
}
