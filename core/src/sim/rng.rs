//! Random numbers: a seeded xoshiro256++ (rand_xoshiro), and uniform floats drawn from any `rand_core::Rng`.

pub use rand_core::{Rng, SeedableRng};
pub use rand_xoshiro::Xoshiro256PlusPlus;

use crate::Real;

/// The RNG used throughout: fast, small (32 bytes), reproducible from a `u64` seed.
pub type DefaultRng = Xoshiro256PlusPlus;

/// A fresh generator from a seed.
pub fn seeded(seed: u64) -> DefaultRng {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

/// Uniform in [0, 1) with 53 random bits.
#[inline]
pub fn uniform01<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The integer `t` with `uniform01 < p` exactly when the draw's 53-bit integer `k = next_u64() >> 11` is below
/// `t`: `k·2⁻⁵³ < p` ⇔ `k < p·2⁵³` (scaling by a power of two is exact) ⇔ `k < ⌈p·2⁵³⌉`. For `0 ≤ p`
/// (a probability, or a sum of them a rounding above 1).
#[inline]
pub(crate) fn threshold53(p: f64) -> u64 {
    libm::ceil(p * (1u64 << 53) as f64) as u64
}

/// Uniform in [lo, hi).
#[inline]
pub fn uniform<T: Real, R: Rng + ?Sized>(rng: &mut R, lo: f64, hi: f64) -> T {
    T::of(lo + (hi - lo) * uniform01(rng))
}

/// Uniform integer in `0..n` (n ≥ 1), by Lemire's multiply-shift: unbiased enough for n ≪ 2^64.
#[inline]
pub fn below<R: Rng + ?Sized>(rng: &mut R, n: usize) -> usize {
    ((rng.next_u64() as u128 * n as u128) >> 64) as usize
}
