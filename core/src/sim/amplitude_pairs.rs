//! The statevector's single-qubit kernels: every pair of amplitudes `(i, i | mask)` through a 2×2 matrix.
//!
//! Two things make them fast without changing a result:
//! - the mask is a constant when it is small (1, 2, 4, 8, 16), so the inner loops of short runs unroll
//!   instead of paying a loop per pair;
//! - a matrix whose entries have exact zero parts skips the products with them: RY and X are real, RX and Y
//!   have a real diagonal and an imaginary off-diagonal. Dropping `0·x` from `a·x − 0·y` leaves every
//!   non-zero result bit for bit the same (adding or subtracting a zero is exact, and IEEE sums commute), so
//!   only the sign of an exactly zero amplitude can differ, which no later product, sum or comparison
//!   distinguishes.
//!
//! Both come with the `fast` feature. Microcontroller builds (without it) keep the one generic kernel with a
//! runtime mask: the specialised copies cost flash, and the DQN firmware has about 0.6 KiB of its 64 KiB to
//! spare (`tests/embedded-cortex-m/measured/footprint.txt`).

use crate::sim::complex::{Mat2, C};
use crate::Real;

/// Whether the kernels are specialised (the `fast` feature; see the module's comment).
pub(crate) const SPECIALISED: bool = cfg!(feature = "fast");

/// How a single-qubit matrix's zero parts let it be applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Structure {
    /// Every entry real (RY, X, Hadamard).
    Real,
    /// A real diagonal and an imaginary off-diagonal (RX, Y).
    RealDiagonalImaginaryOff,
    /// Anything else.
    General,
}

impl Structure {
    /// The structure of `m`, from exact zeros (either sign).
    #[inline]
    pub(crate) fn of<T: Real>(m: &Mat2<T>) -> Self {
        let z = T::zero();
        let [[a, b], [c, d]] = *m;
        if a.im == z && b.im == z && c.im == z && d.im == z {
            Structure::Real
        } else if a.im == z && d.im == z && b.re == z && c.re == z {
            Structure::RealDiagonalImaginaryOff
        } else {
            Structure::General
        }
    }
}

/// Applies `m` to qubit bit `mask` of `amps`.
#[inline]
pub(crate) fn single<T: Real, const D: usize>(amps: &mut [C<T>; D], mask: usize, m: &Mat2<T>) {
    let [[m00, m01], [m10, m11]] = *m;
    if !SPECIALISED {
        return pairs::<T, D, 0>(amps, mask, |x, y| (m00 * x + m01 * y, m10 * x + m11 * y));
    }
    match Structure::of(m) {
        Structure::Real => {
            let (p, q, r, s) = (m00.re, m01.re, m10.re, m11.re);
            for_pairs(amps, mask, |x, y| {
                (C::new(p * x.re + q * y.re, p * x.im + q * y.im), C::new(r * x.re + s * y.re, r * x.im + s * y.im))
            });
        }
        Structure::RealDiagonalImaginaryOff => {
            // (i·q)·y = (−q·y.im, q·y.re).
            let (p, q, r, s) = (m00.re, m01.im, m10.im, m11.re);
            for_pairs(amps, mask, |x, y| {
                (C::new(p * x.re - q * y.im, p * x.im + q * y.re), C::new(s * y.re - r * x.im, s * y.im + r * x.re))
            });
        }
        Structure::General => for_pairs(amps, mask, |x, y| (m00 * x + m01 * y, m10 * x + m11 * y)),
    }
}

/// Multiplies the amplitudes with qubit bit `mask` clear by `d0` and the others by `d1`.
#[inline]
pub(crate) fn diagonal<T: Real, const D: usize>(amps: &mut [C<T>; D], mask: usize, d0: C<T>, d1: C<T>) {
    if !SPECIALISED {
        return pairs::<T, D, 0>(amps, mask, |x, y| (x * d0, y * d1));
    }
    for_pairs(amps, mask, |x, y| (x * d0, y * d1));
}

/// Runs `f` on every pair `(i, i | mask)`, the mask a constant when small.
#[inline(always)]
fn for_pairs<T: Real, const D: usize>(amps: &mut [C<T>; D], mask: usize, f: impl Fn(C<T>, C<T>) -> (C<T>, C<T>)) {
    by_mask!(mask, M, D, pairs::<T, D, M>(amps, mask, f))
}

/// [`for_pairs`] with the mask `M` (0: the runtime `mask`). Pairs lie in blocks of `2·mask`: the low half and
/// the high half of each block.
#[inline(always)]
fn pairs<T: Real, const D: usize, const M: usize>(
    amps: &mut [C<T>; D],
    mask: usize,
    f: impl Fn(C<T>, C<T>) -> (C<T>, C<T>),
) {
    let mask = if M == 0 { mask } else { M };
    for block in amps.chunks_exact_mut(2 * mask) {
        let (lo, hi) = block.split_at_mut(mask);
        for (a, b) in lo.iter_mut().zip(hi.iter_mut()) {
            (*a, *b) = f(*a, *b);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::complex::c;
    use crate::sim::gate::Gate;
    use crate::sim::gate::GateKind;
    use crate::sim::rng::{seeded, uniform};

    /// The generic kernel: what `single` must match.
    fn generic<const D: usize>(amps: &mut [C<f64>; D], mask: usize, m: &Mat2<f64>) {
        let [[m00, m01], [m10, m11]] = *m;
        for block in amps.chunks_exact_mut(2 * mask) {
            let (lo, hi) = block.split_at_mut(mask);
            for (a, b) in lo.iter_mut().zip(hi.iter_mut()) {
                let (x, y) = (*a, *b);
                *a = m00 * x + m01 * y;
                *b = m10 * x + m11 * y;
            }
        }
    }

    /// Equal bits, or both zero (of either sign).
    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a == 0.0 && b == 0.0)
    }

    fn check<const D: usize>(m: &Mat2<f64>, expect: Structure) {
        assert_eq!(Structure::of(m), expect, "{m:?}");
        let mut rng = seeded(7);
        let mut mask = 1;
        while mask < D {
            let mut amps: [C<f64>; D] =
                core::array::from_fn(|_| c(uniform(&mut rng, -1.0, 1.0), uniform(&mut rng, -1.0, 1.0)));
            // Exact zeros in both parts, where the skipped products would have been ±0.
            amps[0] = c(0.0, -0.0);
            amps[D - 1] = c(-0.0, 0.5);
            let mut want = amps;
            generic(&mut want, mask, m);
            single(&mut amps, mask, m);
            for (g, w) in amps.iter().zip(&want) {
                assert!(same(g.re, w.re) && same(g.im, w.im), "D={D} mask={mask} {m:?}: {g} against {w}");
            }
            mask *= 2;
        }
    }

    fn matrix(kind: GateKind, angle: f64) -> Mat2<f64> {
        match kind.resolve(angle, &[[c(0.0, 0.0); 2]; 2]) {
            Gate::Single(m) => m,
            g => panic!("{kind:?} resolved to {g:?}"),
        }
    }

    #[test]
    fn structured_kernels_give_the_generic_kernels_bits() {
        for angle in [0.3, -2.1, core::f64::consts::PI] {
            check::<2>(&matrix(GateKind::Ry, angle), Structure::Real);
            check::<16>(&matrix(GateKind::Ry, angle), Structure::Real);
            check::<64>(&matrix(GateKind::Rx, angle), Structure::RealDiagonalImaginaryOff);
            check::<16>(&matrix(GateKind::Rx, angle), Structure::RealDiagonalImaginaryOff);
        }
        // RX(0) is the identity, real.
        check::<16>(&matrix(GateKind::Rx, 0.0), Structure::Real);
        check::<8>(&matrix(GateKind::X, 0.0), Structure::Real);
        check::<8>(&matrix(GateKind::Y, 0.0), Structure::RealDiagonalImaginaryOff);
        check::<128>(&matrix(GateKind::H, 0.0), Structure::Real);
        let general = [[c(0.6, 0.0), c(0.0, 0.8)], [c(0.8, 0.1), c(0.6, 0.0)]];
        check::<64>(&general, Structure::General);
        // Real off-diagonal with an imaginary diagonal entry: general, not the RX kernel.
        check::<4>(&[[c(0.0, 1.0), c(0.0, 0.0)], [c(0.0, 0.0), c(1.0, 0.0)]], Structure::General);
    }

    #[test]
    fn diagonal_kernel_is_per_half() {
        let mut amps: [C<f64>; 8] = core::array::from_fn(|j| c(j as f64, 1.0));
        diagonal(&mut amps, 2, c(0.0, 1.0), c(2.0, 0.0));
        for (j, a) in amps.iter().enumerate() {
            let x = c(j as f64, 1.0);
            let want = if j & 2 == 0 { x * c(0.0, 1.0) } else { x * c(2.0, 0.0) };
            assert_eq!(*a, want, "j = {j}");
        }
    }
}
