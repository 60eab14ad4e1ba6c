//! The scalar type of every simulation: `f32` on microcontrollers, `f64` on servers.

use core::fmt::Debug;
use num_traits::{Float, FloatConst};

/// A real floating-point scalar; all maths goes through `libm` (via `num-traits`), so it works without std.
pub trait Real: Float + FloatConst + Debug + Default + Send + Sync + 'static {
    /// Converts an `f64` constant or configuration value (rounding for `f32`).
    fn of(x: f64) -> Self;
    /// Widens to `f64` for reporting and comparisons.
    fn as_f64(self) -> f64;
    /// Machine epsilon scaled for validation tolerances (normalisation checks).
    fn tolerance() -> Self;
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
}
