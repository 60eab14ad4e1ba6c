//! The state bounds the quantum policies divide observations by (the TFQ tutorial's `state / state_bounds`),
//! checked and applied the same way for every kind that has them.

use crate::bail;
use crate::error::Result;
use decohere_core::Real;

/// Checks `bounds` for `inputs` observation values: empty (no scaling) or one finite positive value each.
pub fn check(bounds: &[f64], inputs: usize) -> Result<()> {
    if !bounds.is_empty() && (bounds.len() != inputs || bounds.iter().any(|b| !b.is_finite() || *b <= 0.0)) {
        bail!("bounds = {bounds:?} is not allowed: give {inputs} positive values (one per observation value)");
    }
    Ok(())
}

/// The divisors: `bounds`, or 1 for every value when none are given.
pub fn or_ones(bounds: &[f64], inputs: usize) -> Vec<f64> {
    if bounds.is_empty() {
        vec![1.0; inputs]
    } else {
        bounds.to_vec()
    }
}

/// `obs / bounds`, as the scaling wrapper feeds the circuit.
pub fn scale<T: Real>(obs: &[T], bounds: &[T]) -> Result<Vec<T>> {
    if obs.len() != bounds.len() {
        bail!("--obs has {} values but the model takes {}", obs.len(), bounds.len());
    }
    Ok(obs.iter().zip(bounds).map(|(&x, &b)| x / b).collect())
}
