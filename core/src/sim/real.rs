//! The scalar type of every simulation: `f32` on microcontrollers, `f64` on servers.
//!
//! Every transcendental function a result depends on is a method of [`Real`] and goes through the `libm`
//! crate, on every target. num-traits' `Float` would not do: its methods forward to std's, and so to the
//! platform's C library, as soon as any crate in the build switches on num-traits' `std` feature (the host
//! workspace does), and glibc picks FMA variants by CPU. Training amplifies last bits, so the same seed would
//! give other outcomes on another CPU, OS or the microcontroller. `libm` is plain Rust without contraction
//! into FMA: the same bits on x86-64, aarch64 and the Cortex-M. [`FloatCore`] brings only operations that
//! IEEE 754 rounds exactly (abs, min/max, floor, recip…); its `powi` is refused by clippy (`clippy.toml`),
//! since with std it becomes LLVM's `powi`, whose multiplication order is the compiler's choice.

use core::fmt::Debug;
use num_traits::float::FloatCore;
use num_traits::FloatConst;

/// A real floating-point scalar whose maths is the same on every target (see the module's documentation).
pub trait Real: FloatCore + FloatConst + Debug + Default + Send + Sync + 'static {
    /// Converts an `f64` constant or configuration value (rounding for `f32`).
    fn of(x: f64) -> Self;
    /// Widens to `f64` for reporting and comparisons.
    fn as_f64(self) -> f64;
    /// Machine epsilon scaled for validation tolerances (normalisation checks).
    fn tolerance() -> Self;
    /// √x, correctly rounded (IEEE 754 requires it of every implementation).
    fn sqrt(self) -> Self;
    /// eˣ.
    fn exp(self) -> Self;
    /// The natural logarithm.
    fn ln(self) -> Self;
    /// xʸ, as C's `pow` (NumPy's scalar `**`).
    fn powf(self, y: Self) -> Self;
    /// tanh x.
    fn tanh(self) -> Self;
    /// arctan x.
    fn atan(self) -> Self;
    /// sin x.
    fn sin(self) -> Self;
    /// cos x.
    fn cos(self) -> Self;
    /// `(sin x, cos x)` with one range reduction; the same bits as `sin` and `cos` apart.
    fn sin_cos(self) -> (Self, Self);
}

impl Real for f64 {
    #[inline(always)]
    fn of(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn as_f64(self) -> f64 {
        self
    }
    fn tolerance() -> Self {
        1e-9
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        libm::sqrt(self)
    }
    #[inline]
    fn exp(self) -> Self {
        libm::exp(self)
    }
    #[inline]
    fn ln(self) -> Self {
        libm::log(self)
    }
    #[inline]
    fn powf(self, y: Self) -> Self {
        libm::pow(self, y)
    }
    #[inline]
    fn tanh(self) -> Self {
        libm::tanh(self)
    }
    #[inline]
    fn atan(self) -> Self {
        libm::atan(self)
    }
    #[inline]
    fn sin(self) -> Self {
        libm::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        libm::cos(self)
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        libm::sincos(self)
    }
}

impl Real for f32 {
    #[inline(always)]
    fn of(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn as_f64(self) -> f64 {
        self as f64
    }
    fn tolerance() -> Self {
        1e-4
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        libm::sqrtf(self)
    }
    #[inline]
    fn exp(self) -> Self {
        libm::expf(self)
    }
    #[inline]
    fn ln(self) -> Self {
        libm::logf(self)
    }
    #[inline]
    fn powf(self, y: Self) -> Self {
        libm::powf(self, y)
    }
    #[inline]
    fn tanh(self) -> Self {
        libm::tanhf(self)
    }
    #[inline]
    fn atan(self) -> Self {
        libm::atanf(self)
    }
    #[inline]
    fn sin(self) -> Self {
        libm::sinf(self)
    }
    #[inline]
    fn cos(self) -> Self {
        libm::cosf(self)
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        libm::sincosf(self)
    }
}

#[cfg(test)]
mod tests {
    use super::Real;

    /// `sin_cos` is `sin` and `cos` apart, bit for bit, so callers may use either.
    #[test]
    fn sin_cos_is_sin_and_cos() {
        for k in -2000..2000 {
            let x = k as f64 * 0.0137;
            assert_eq!(Real::sin_cos(x), (Real::sin(x), Real::cos(x)), "{x}");
            let y = x as f32;
            assert_eq!(Real::sin_cos(y), (Real::sin(y), Real::cos(y)), "{y}");
        }
    }
}
