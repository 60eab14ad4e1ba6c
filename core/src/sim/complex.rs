//! Complex numbers (from num-complex, no std) and the 2×2 matrices of single-qubit gates.

use crate::Real;
pub use num_complex::Complex;

/// Shorthand for a complex scalar.
pub type C<T> = Complex<T>;

/// `re + i·im`.
#[inline(always)]
pub fn c<T: Real>(re: T, im: T) -> C<T> {
    Complex::new(re, im)
}

/// Complex zero.
#[inline(always)]
pub fn zero<T: Real>() -> C<T> {
    Complex::new(T::zero(), T::zero())
}

/// Complex one.
#[inline(always)]
pub fn one<T: Real>() -> C<T> {
    Complex::new(T::one(), T::zero())
}

/// `e^{iφ}`.
#[inline(always)]
pub fn cis<T: Real>(phi: T) -> C<T> {
    let (s, co) = phi.sin_cos();
    Complex::new(co, s)
}

/// |z|, as √(re² + im²) through [`Real::sqrt`] (num-complex's `norm` needs `Float`, whose maths is the
/// platform's). Used for validation distances only: a huge component overflows to +∞ (refused as it should
/// be), a NaN component gives NaN, which every caller treats as "too far".
#[inline]
pub fn modulus<T: Real>(z: C<T>) -> T {
    z.norm_sqr().sqrt()
}

/// A 2×2 complex matrix, row major: `m[row][col]`.
pub type Mat2<T> = [[C<T>; 2]; 2];

/// `a · b` for 2×2 matrices.
pub fn mat2_mul<T: Real>(a: &Mat2<T>, b: &Mat2<T>) -> Mat2<T> {
    let mut r = [[zero(); 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            r[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j];
        }
    }
    r
}

/// Conjugate transpose.
pub fn mat2_dagger<T: Real>(a: &Mat2<T>) -> Mat2<T> {
    [[a[0][0].conj(), a[1][0].conj()], [a[0][1].conj(), a[1][1].conj()]]
}

/// Largest entry-wise distance of `a·a†` from the identity: the unitarity defect. NaN when the product
/// overflowed (∞ − ∞ in `a·a†`): `max` would drop it, and such a matrix is as far from unitary as it gets.
pub fn mat2_unitarity_defect<T: Real>(a: &Mat2<T>) -> T {
    let p = mat2_mul(a, &mat2_dagger(a));
    let mut worst = T::zero();
    for (i, row) in p.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            let target = if i == j { one() } else { zero() };
            let d = modulus(*v - target);
            if d.is_nan() {
                return d;
            }
            worst = worst.max(d);
        }
    }
    worst
}
