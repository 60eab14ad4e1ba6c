//! The categorical (softmax) policy over a model's action preferences: π(a|s) = softmax(β·z)_a, as in the
//! softmax-PQC of Jerbi et al. and the TensorFlow Quantum REINFORCE tutorial (β = 1 there).
//!
//! Everything works on the preference slice `z` a model writes (its outputs `0..A`), so the same code serves a
//! VQC, an MLP or a hybrid. Gradients are with respect to `z`; the model's vector-Jacobian product takes them on
//! to the parameters.

use crate::error::{Error, Result};
use crate::learn::dqn::argmax;
use crate::model::MAX_OUTPUTS;
use crate::sim::rng::{uniform01, DefaultRng};
use crate::Real;

/// A softmax policy with inverse temperature β.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Categorical<T> {
    beta: T,
}

impl<T: Real> Categorical<T> {
    /// A policy with inverse temperature `beta` (finite; 0 is the uniform policy, negative prefers the smallest
    /// preference).
    pub fn new(beta: f64) -> Result<Self> {
        if !beta.is_finite() {
            return Err(Error::InvalidHyperparameter { name: "beta", value: beta, allowed: "finite" });
        }
        Ok(Categorical { beta: T::of(beta) })
    }

    /// β.
    pub fn beta(&self) -> T {
        self.beta
    }

    /// log π(·) into `out` (same length as `z`, at most [`MAX_OUTPUTS`]): `β·z_a − max − ln Σ exp(β·z − max)`,
    /// shifted by the maximum so no exponential overflows.
    pub fn log_probabilities(&self, z: &[T], out: &mut [T]) -> Result<()> {
        check(z, out.len())?;
        let m = z.iter().fold(T::neg_infinity(), |m, &x| m.max(self.beta * x));
        let sum = z.iter().fold(T::zero(), |s, &x| s + (self.beta * x - m).exp());
        let log_sum = sum.ln();
        for (o, &x) in out.iter_mut().zip(z) {
            *o = self.beta * x - m - log_sum;
        }
        Ok(())
    }

    /// π(·) into `out`.
    pub fn probabilities(&self, z: &[T], out: &mut [T]) -> Result<()> {
        self.log_probabilities(z, out)?;
        out.iter_mut().for_each(|p| *p = p.exp());
        Ok(())
    }

    /// log π(a).
    pub fn log_prob(&self, z: &[T], action: usize) -> Result<T> {
        let mut lp = [T::zero(); MAX_OUTPUTS];
        self.log_probabilities(z, &mut lp[..fit(z)])?;
        if action >= z.len() {
            return Err(Error::IndexOutOfRange { index: action, len: z.len() });
        }
        Ok(lp[action])
    }

    /// The entropy `H = −Σ π log π` (in nats).
    pub fn entropy(&self, z: &[T]) -> Result<T> {
        let mut lp = [T::zero(); MAX_OUTPUTS];
        self.log_probabilities(z, &mut lp[..fit(z)])?;
        Ok(entropy_of(&lp[..fit(z)]))
    }

    /// Adds `scale·∂ log π(a)/∂z` to `dz`: `∂ log π_a/∂z_j = β·(δ_aj − π_j)`.
    pub fn add_log_prob_grad(&self, z: &[T], action: usize, scale: T, dz: &mut [T]) -> Result<()> {
        if action >= z.len() {
            return Err(Error::IndexOutOfRange { index: action, len: z.len() });
        }
        let mut p = [T::zero(); MAX_OUTPUTS];
        self.probabilities(z, &mut p[..fit(z)])?;
        check(z, dz.len())?;
        for (j, d) in dz.iter_mut().enumerate() {
            let delta = if j == action { T::one() } else { T::zero() };
            *d = *d + scale * self.beta * (delta - p[j]);
        }
        Ok(())
    }

    /// Adds `scale·∂H/∂z` to `dz`: `∂H/∂z_j = −β·π_j·(log π_j + H)`.
    pub fn add_entropy_grad(&self, z: &[T], scale: T, dz: &mut [T]) -> Result<()> {
        check(z, dz.len())?;
        let mut lp = [T::zero(); MAX_OUTPUTS];
        self.log_probabilities(z, &mut lp[..fit(z)])?;
        let h = entropy_of(&lp[..fit(z)]);
        for (d, &l) in dz.iter_mut().zip(&lp[..fit(z)]) {
            *d = *d - scale * self.beta * l.exp() * (l + h);
        }
        Ok(())
    }

    /// An action drawn from the preferences `z` (one uniform draw, inverse CDF).
    pub fn sample(&self, z: &[T], rng: &mut DefaultRng) -> Result<usize> {
        let mut p = [T::zero(); MAX_OUTPUTS];
        self.probabilities(z, &mut p[..fit(z)])?;
        sample(&p[..fit(z)], rng)
    }

    /// The most probable action (the largest preference for β > 0; lowest index on ties).
    pub fn greedy(&self, z: &[T]) -> Result<usize> {
        let mut lp = [T::zero(); MAX_OUTPUTS];
        self.log_probabilities(z, &mut lp[..fit(z)])?;
        Ok(argmax(&lp[..fit(z)]))
    }
}

/// `−Σ π log π` from log-probabilities (a zero probability adds nothing, not NaN).
fn entropy_of<T: Real>(log_p: &[T]) -> T {
    log_p.iter().fold(T::zero(), |h, &l| if l.exp() > T::zero() { h - l.exp() * l } else { h })
}

/// An index drawn from `probs` (non-negative, summing to 1 up to rounding) with one uniform draw. Rounding that
/// leaves the cumulative sum below the draw falls back to the last action with non-zero probability, so the
/// result always has π > 0.
pub fn sample<T: Real>(probs: &[T], rng: &mut DefaultRng) -> Result<usize> {
    if probs.is_empty() {
        return Err(Error::ZeroCount);
    }
    if probs.iter().any(|p| !p.is_finite() || *p < T::zero()) {
        return Err(Error::NonFinite);
    }
    let u = T::of(uniform01(rng));
    let mut cum = T::zero();
    let mut last = 0;
    for (i, &p) in probs.iter().enumerate() {
        cum = cum + p;
        if p > T::zero() {
            last = i;
            if u < cum {
                return Ok(i);
            }
        }
    }
    Ok(last)
}

/// `z.len()` clamped to the scratch arrays, so an oversized `z` reaches `check`'s error instead of a panic.
fn fit<T>(z: &[T]) -> usize {
    z.len().min(MAX_OUTPUTS)
}

fn check<T: Real>(z: &[T], out_len: usize) -> Result<()> {
    if z.is_empty() {
        return Err(Error::ZeroCount);
    }
    if z.len() > MAX_OUTPUTS {
        return Err(Error::CapacityExceeded { capacity: MAX_OUTPUTS });
    }
    if out_len != z.len() {
        return Err(Error::LengthMismatch { got: out_len, expected: z.len() });
    }
    if z.iter().any(|x| !x.is_finite()) {
        return Err(Error::NonFinite);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::rng::seeded;

    #[test]
    fn softmax_with_beta_by_hand() {
        // β = 2, z = (0, ln 2 / 2): βz = (0, ln 2), so π = (1/3, 2/3).
        let c = Categorical::<f64>::new(2.0).unwrap();
        let z = [0.0, core::f64::consts::LN_2 / 2.0];
        let mut p = [0.0; 2];
        c.probabilities(&z, &mut p).unwrap();
        assert!((p[0] - 1.0 / 3.0).abs() < 1e-15 && (p[1] - 2.0 / 3.0).abs() < 1e-15, "{p:?}");
        assert!((c.log_prob(&z, 1).unwrap() - (2.0f64 / 3.0).ln()).abs() < 1e-15);
        let h = -(1.0f64 / 3.0) * (1.0f64 / 3.0).ln() - (2.0f64 / 3.0) * (2.0f64 / 3.0).ln();
        assert!((c.entropy(&z).unwrap() - h).abs() < 1e-15);
        // Large preferences do not overflow.
        c.probabilities(&[1000.0, 1000.0], &mut p).unwrap();
        assert_eq!(p, [0.5, 0.5]);
        assert_eq!(c.greedy(&z).unwrap(), 1);
    }

    #[test]
    fn gradients_equal_finite_differences() {
        let c = Categorical::<f64>::new(1.7).unwrap();
        let z = [0.3, -0.8, 1.1];
        let h = 1e-6;
        for a in 0..3 {
            let mut g = [0.0; 3];
            c.add_log_prob_grad(&z, a, 1.0, &mut g).unwrap();
            let mut e = [0.0; 3];
            c.add_entropy_grad(&z, 1.0, &mut e).unwrap();
            for j in 0..3 {
                let (mut zp, mut zm) = (z, z);
                zp[j] += h;
                zm[j] -= h;
                let fd = (c.log_prob(&zp, a).unwrap() - c.log_prob(&zm, a).unwrap()) / (2.0 * h);
                assert!((fd - g[j]).abs() < 1e-9, "log π: {fd} vs {}", g[j]);
                let fd = (c.entropy(&zp).unwrap() - c.entropy(&zm).unwrap()) / (2.0 * h);
                assert!((fd - e[j]).abs() < 1e-9, "H: {fd} vs {}", e[j]);
            }
        }
    }

    #[test]
    fn sampling_follows_the_probabilities_and_bad_input_is_an_error() {
        let mut rng = seeded(1);
        let mut counts = [0usize; 2];
        for _ in 0..10_000 {
            counts[sample(&[0.25, 0.75], &mut rng).unwrap()] += 1;
        }
        assert!((counts[1] as f64 / 10_000.0 - 0.75).abs() < 0.02, "{counts:?}");
        assert_eq!(sample(&[0.0, 1.0, 0.0], &mut rng).unwrap(), 1);
        assert_eq!(sample::<f64>(&[f64::NAN, 1.0], &mut rng), Err(Error::NonFinite));
        assert!(Categorical::<f64>::new(f64::NAN).is_err());
        let c = Categorical::<f32>::new(1.0).unwrap();
        assert_eq!(c.log_prob(&[0.0, 0.0], 2), Err(Error::IndexOutOfRange { index: 2, len: 2 }));
        assert_eq!(c.entropy(&[f32::INFINITY, 0.0]), Err(Error::NonFinite));
    }
}
