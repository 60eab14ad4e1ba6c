//! Pauli transfer matrices: gates and channels as real maps on Pauli coefficients.
//!
//! A single-qubit state is `ρ = ½(I + xX + yY + zZ)`; a single-qubit unitary rotates `(x, y, z)` (an SO(3)
//! matrix), and every single-qubit channel of this crate is an affine map `r ↦ A·r + t` (the translation is
//! non-zero only for amplitude damping). Two-qubit Cliffords permute two-qubit Pauli products with signs.
//!
//! Components are indexed `I = 0, X = 1, Y = 2, Z = 3` in four-vectors and `X = 0, Y = 1, Z = 2` in three-vectors.

use crate::sim::channel::Channel;
use crate::sim::complex::{Mat2, C};
use crate::Real;

/// A real 3×3 matrix, row major.
pub type Mat3<T> = [[T; 3]; 3];

/// The identity.
#[inline]
pub fn identity<T: Real>() -> Mat3<T> {
    let (o, z) = (T::one(), T::zero());
    [[o, z, z], [z, o, z], [z, z, o]]
}

/// `a · b`.
#[inline]
pub fn mul<T: Real>(a: &Mat3<T>, b: &Mat3<T>) -> Mat3<T> {
    let mut r = [[T::zero(); 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    r
}

/// `a · v`.
#[inline]
pub fn apply<T: Real>(a: &Mat3<T>, v: [T; 3]) -> [T; 3] {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

/// `aᵀ · v`.
#[inline]
pub fn apply_transposed<T: Real>(a: &Mat3<T>, v: [T; 3]) -> [T; 3] {
    [
        a[0][0] * v[0] + a[1][0] * v[1] + a[2][0] * v[2],
        a[0][1] * v[0] + a[1][1] * v[1] + a[2][1] * v[2],
        a[0][2] * v[0] + a[1][2] * v[1] + a[2][2] * v[2],
    ]
}

/// The two coordinates an axis rotation mixes, in right-handed order: X → (Y, Z), Y → (Z, X), Z → (X, Y).
#[inline(always)]
pub const fn plane(axis: usize) -> (usize, usize) {
    match axis {
        0 => (1, 2),
        1 => (2, 0),
        _ => (0, 1),
    }
}

/// `R_axis(θ) · m` for the Bloch rotation of RX/RY/RZ(θ) given `cos θ`, `sin θ`: two rows mix.
#[inline]
pub fn rotate_rows<T: Real>(m: &mut Mat3<T>, axis: usize, c: T, s: T) {
    let (u, v) = plane(axis);
    for j in 0..3 {
        let (a, b) = (m[u][j], m[v][j]);
        m[u][j] = c * a - s * b;
        m[v][j] = s * a + c * b;
    }
}

/// `m · R_axis(θ)`: two columns mix.
#[inline]
pub fn rotate_columns<T: Real>(m: &mut Mat3<T>, axis: usize, c: T, s: T) {
    let (u, v) = plane(axis);
    for row in m.iter_mut() {
        let (a, b) = (row[u], row[v]);
        row[u] = c * a + s * b;
        row[v] = -s * a + c * b;
    }
}

/// The Bloch rotation of RX/RY/RZ(θ) (axis 0/1/2) from `cos θ`, `sin θ`.
#[inline]
pub fn axis_rotation<T: Real>(axis: usize, c: T, s: T) -> Mat3<T> {
    let mut m = identity();
    rotate_rows(&mut m, axis, c, s);
    m
}

/// `R_ij = ½ Tr(σ_i U σ_j U†)`: the rotation a single-qubit unitary applies to the Bloch vector.
pub fn unitary_ptm<T: Real>(u: &Mat2<T>) -> Mat3<T> {
    let z = crate::sim::complex::zero::<T>();
    let o = crate::sim::complex::one::<T>();
    let i = C::new(T::zero(), T::one());
    let paulis: [Mat2<T>; 3] = [[[z, o], [o, z]], [[z, -i], [i, z]], [[o, z], [z, -o]]];
    let ud = crate::sim::complex::mat2_dagger(u);
    let mut r = [[T::zero(); 3]; 3];
    for (j, p) in paulis.iter().enumerate() {
        let m = crate::sim::complex::mat2_mul(&crate::sim::complex::mat2_mul(u, p), &ud);
        // m = aI + xX + yY + zZ: x = (m01 + m10)/2, y = i(m01 − m10)/2, z = (m00 − m11)/2 (all real).
        r[0][j] = (m[0][1].re + m[1][0].re) * T::of(0.5);
        r[1][j] = (m[1][0].im - m[0][1].im) * T::of(0.5);
        r[2][j] = (m[0][0].re - m[1][1].re) * T::of(0.5);
    }
    r
}

/// A single-qubit affine Pauli transfer map `(x, y, z) ↦ m·(x, y, z) + t` (the identity coefficient stays 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Affine<T> {
    /// The linear part on (X, Y, Z).
    pub m: Mat3<T>,
    /// What the identity component feeds into (X, Y, Z): non-zero only for non-unital channels.
    pub t: [T; 3],
}

impl<T: Real> Affine<T> {
    /// The identity map.
    pub fn identity() -> Self {
        Affine { m: identity(), t: [T::zero(); 3] }
    }

    /// A linear map.
    pub fn linear(m: Mat3<T>) -> Self {
        Affine { m, t: [T::zero(); 3] }
    }

    /// `self ∘ first`.
    pub fn after(&self, first: &Self) -> Self {
        let t1 = apply(&self.m, first.t);
        Affine { m: mul(&self.m, &first.m), t: [t1[0] + self.t[0], t1[1] + self.t[1], t1[2] + self.t[2]] }
    }

    /// Whether the translation is zero (a unital map).
    pub fn is_unital(&self) -> bool {
        self.t.iter().all(|&x| x == T::zero())
    }

    /// The Pauli transfer map of a single-qubit channel (`None` for two-qubit ones).
    pub fn of_channel(ch: &Channel<T>) -> Option<Self> {
        let (o, z) = (T::one(), T::zero());
        let diag = |a: T, b: T, c: T| Affine::linear([[a, z, z], [z, b, z], [z, z, c]]);
        Some(match *ch {
            Channel::Depolarize { .. } | Channel::BitFlip { .. } | Channel::Pauli { .. } => {
                let [_, px, py, pz] = ch.pauli_probabilities()?;
                let two = T::of(2.0);
                diag(o - two * (py + pz), o - two * (px + pz), o - two * (px + py))
            }
            Channel::PhaseDamp { gamma } => {
                let s = (o - gamma).sqrt();
                diag(s, s, o)
            }
            Channel::AmplitudeDamp { gamma } => {
                let s = (o - gamma).sqrt();
                let mut a = diag(s, s, o - gamma);
                a.t[2] = gamma;
                a
            }
            Channel::Depolarize2 { .. } => return None,
        })
    }
}

/// The factor a single-qubit channel applies uniformly to X, Y and Z, if it is depolarizing-like (then it
/// commutes with every single-qubit unitary and can wait until a two-qubit gate needs it).
pub fn uniform_factor<T: Real>(ch: &Channel<T>) -> Option<T> {
    let a = Affine::of_channel(ch)?;
    let f = a.m[0][0];
    (a.is_unital() && a.m[1][1] == f && a.m[2][2] == f).then_some(f)
}

/// Single-qubit Pauli components as (x, z) bits: I = (0, 0), X = (1, 0), Y = (1, 1), Z = (0, 1).
pub const XZ: [(bool, bool); 4] = [(false, false), (true, false), (true, true), (false, true)];

/// A two-qubit Clifford on Pauli products `P_a ⊗ P_b`, indexed `4·P_a + P_b` (I, X, Y, Z = 0..3):
/// `U (P_a ⊗ P_b) U† = sign · Q` with `Q = DEST[index]`, `sign = SIGN[index]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Clifford2 {
    /// Index of the image.
    pub dest: [u8; 16],
    /// Sign of the image (±1).
    pub sign: [i8; 16],
}

/// Controlled Z on (a, b). Derived in the test below by conjugating 4×4 matrices.
pub const CZ: Clifford2 = Clifford2 {
    // II IX IY IZ  XI XX XY XZ  YI YX YY YZ  ZI ZX ZY ZZ  →
    // II ZX ZY IZ  XZ YY YX XI  YZ XY XX YI  ZI IX IY ZZ
    dest: [0, 13, 14, 3, 7, 10, 9, 4, 11, 6, 5, 8, 12, 1, 2, 15],
    sign: [1, 1, 1, 1, 1, 1, -1, 1, 1, -1, 1, 1, 1, 1, 1, 1],
};

/// CNOT with control a, target b. Derived in the test below.
pub const CNOT: Clifford2 = Clifford2 {
    // II IX IY IZ  XI XX XY XZ  YI YX YY YZ  ZI ZX ZY ZZ  →
    // II IX ZY ZZ  XX XI YZ YY  YX YI XZ XY  ZI ZX IY IZ
    dest: [0, 1, 14, 15, 5, 4, 11, 10, 9, 8, 7, 6, 12, 13, 2, 3],
    sign: [1, 1, 1, 1, 1, 1, 1, -1, 1, 1, -1, 1, 1, 1, 1, 1],
};

/// The identity on two qubits (for pure scalings).
pub const IDENTITY2: Clifford2 =
    Clifford2 { dest: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15], sign: [1; 16] };

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::complex::{c, mat2_mul};
    use crate::sim::gate::GateKind;

    type M4 = [[C<f64>; 4]; 4];

    fn pauli(k: usize) -> Mat2<f64> {
        let (z, o, i) = (c(0.0, 0.0), c(1.0, 0.0), c(0.0, 1.0));
        [[[o, z], [z, o]], [[z, o], [o, z]], [[z, -i], [i, z]], [[o, z], [z, -o]]][k]
    }

    fn kron(a: &Mat2<f64>, b: &Mat2<f64>) -> M4 {
        let mut r = [[c(0.0, 0.0); 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                r[i][j] = a[i / 2][j / 2] * b[i % 2][j % 2];
            }
        }
        r
    }

    fn mul4(a: &M4, b: &M4) -> M4 {
        let mut r = [[c(0.0, 0.0); 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                for k in 0..4 {
                    r[i][j] += a[i][k] * b[k][j];
                }
            }
        }
        r
    }

    fn dagger4(a: &M4) -> M4 {
        let mut r = [[c(0.0, 0.0); 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                r[i][j] = a[j][i].conj();
            }
        }
        r
    }

    /// Finds the table of a two-qubit Clifford by conjugating every Pauli product.
    fn derive(u: &M4) -> Clifford2 {
        let mut t = Clifford2 { dest: [0; 16], sign: [0; 16] };
        for idx in 0..16 {
            let img = mul4(&mul4(u, &kron(&pauli(idx / 4), &pauli(idx % 4))), &dagger4(u));
            for q in 0..16 {
                let p = kron(&pauli(q / 4), &pauli(q % 4));
                // Tr(P · img)/4 is ±1 for the image, 0 otherwise.
                let mut tr = c(0.0, 0.0);
                for i in 0..4 {
                    for k in 0..4 {
                        tr += p[i][k] * img[k][i];
                    }
                }
                let v = tr / 4.0;
                if (v.norm() - 1.0).abs() < 1e-12 {
                    assert!(v.im.abs() < 1e-12);
                    t.dest[idx] = q as u8;
                    t.sign[idx] = v.re.signum() as i8;
                }
            }
        }
        t
    }

    fn diag4(d: [f64; 4]) -> M4 {
        let mut r = [[c(0.0, 0.0); 4]; 4];
        for i in 0..4 {
            r[i][i] = c(d[i], 0.0);
        }
        r
    }

    #[test]
    fn clifford_tables_are_the_conjugations() {
        assert_eq!(derive(&diag4([1.0, 1.0, 1.0, -1.0])), CZ);
        let mut cnot = diag4([1.0, 1.0, 0.0, 0.0]);
        cnot[2][3] = c(1.0, 0.0);
        cnot[3][2] = c(1.0, 0.0);
        assert_eq!(derive(&cnot), CNOT);
        assert_eq!(derive(&diag4([1.0; 4])), IDENTITY2);
    }

    #[test]
    fn axis_rotations_are_the_unitaries_ptms() {
        for (axis, kind) in [GateKind::Rx, GateKind::Ry, GateKind::Rz].into_iter().enumerate() {
            for theta in [0.3, -1.7, 2.9] {
                let g = kind.resolve(theta, &[[c(0.0, 0.0); 2]; 2]).matrix().unwrap();
                let r = unitary_ptm(&g);
                let (s, co) = f64::sin_cos(theta);
                let a = axis_rotation(axis, co, s);
                for i in 0..3 {
                    for j in 0..3 {
                        assert!((r[i][j] - a[i][j]).abs() < 1e-14, "{kind:?} {theta}");
                    }
                }
                let mut m = identity();
                rotate_columns(&mut m, axis, co, s);
                assert_eq!(m, a);
            }
        }
        let h = GateKind::H.resolve(0.0f64, &[[c(0.0, 0.0); 2]; 2]).matrix().unwrap();
        let r: Mat3<f64> = unitary_ptm(&mat2_mul(&h, &h));
        assert!((r[0][0] - 1.0).abs() < 1e-14 && (r[2][2] - 1.0).abs() < 1e-14);
    }
}
