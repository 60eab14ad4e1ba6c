//! One value per sample: the scalar of the batch engines, and the arithmetic their kernels are written over.

use crate::Real;
use core::ops::{Add, Mul, Neg, Sub};

/// One value per sample, the engine's scalar. Arithmetic is element-wise, so each lane evaluates exactly the
/// expression written (the single-sample engine is `L = 1`, or `T` itself), in loops LLVM packs; no `mul_add`
/// anywhere, so no lane count changes a rounding.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Lanes<T, const L: usize>(pub(crate) [T; L]);

impl<T: Real, const L: usize> Lanes<T, L> {
    #[inline(always)]
    pub(crate) fn splat(x: T) -> Self {
        Lanes([x; L])
    }
}

macro_rules! lanewise {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<T: Real, const L: usize> $tr for Lanes<T, L> {
            type Output = Self;
            #[inline(always)]
            fn $f(mut self, o: Self) -> Self {
                for (x, y) in self.0.iter_mut().zip(o.0) {
                    *x = *x $op y;
                }
                self
            }
        }
    };
}
lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);

impl<T: Real, const L: usize> Neg for Lanes<T, L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Lanes(self.0.map(|x| -x))
    }
}

/// What a kernel written once for one sample (`T`) and for a batch (`Lanes<T, L>`) needs: the four operations
/// and scalars of `T` (a compiled program's constants) lifted to every lane. Writing a kernel once over `Arith` is what
/// makes every lane of a batch run exactly the single-sample expressions (same operations, same order), so
/// batches are bit-identical by construction; for `T` itself `lift` is the identity, so the single-sample
/// code is what it was.
pub(crate) trait Arith<T>:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    /// `x` in every lane.
    fn lift(x: T) -> Self;
}

impl<T: Real> Arith<T> for T {
    #[inline(always)]
    fn lift(x: T) -> Self {
        x
    }
}

impl<T: Real, const L: usize> Arith<T> for Lanes<T, L> {
    #[inline(always)]
    fn lift(x: T) -> Self {
        Lanes::splat(x)
    }
}
