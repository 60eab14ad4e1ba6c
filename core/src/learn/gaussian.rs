//! The diagonal Gaussian policy for continuous actions (CleanRL's `ppo_continuous_action.py`, seed 004): the
//! mean comes from the model's outputs, the log standard deviations are state-independent parameters the agent
//! owns. Log-likelihood, entropy and their gradients with respect to the mean and the log-std.

use crate::error::{Error, Result};
use crate::sim::rng::{uniform01, DefaultRng};
use crate::Real;

/// `ln √(2π)`.
const LN_SQRT_2PI: f64 = 0.918_938_533_204_672_8;

/// The diagonal Gaussian `N(μ, diag(σ²))` with `σ = exp(log_std)`; every function takes `mean`, `log_std` and
/// the action as slices of one length (the action dimension).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Gaussian;

impl Gaussian {
    /// `log N(x; μ, σ) = Σ_i −(x_i − μ_i)²/(2σ_i²) − log σ_i − ln √(2π)`.
    pub fn log_prob<T: Real>(mean: &[T], log_std: &[T], x: &[T]) -> Result<T> {
        check(mean, log_std, x.len())?;
        let mut s = T::zero();
        for ((&m, &l), &xi) in mean.iter().zip(log_std).zip(x) {
            let u = (xi - m) / l.exp();
            s = s - T::of(0.5) * u * u - l - T::of(LN_SQRT_2PI);
        }
        Ok(s)
    }

    /// The entropy `Σ_i log σ_i + ½ ln(2πe)`; it depends on the log-std alone.
    pub fn entropy<T: Real>(log_std: &[T]) -> T {
        log_std.iter().fold(T::zero(), |h, &l| h + l + T::of(LN_SQRT_2PI + 0.5))
    }

    /// Adds `scale·∂ log N/∂μ = scale·(x − μ)/σ²` to `dmean` and `scale·∂ log N/∂ log σ = scale·((x − μ)²/σ² − 1)`
    /// to `dlog_std`.
    pub fn add_log_prob_grad<T: Real>(
        mean: &[T],
        log_std: &[T],
        x: &[T],
        scale: T,
        dmean: &mut [T],
        dlog_std: &mut [T],
    ) -> Result<()> {
        check(mean, log_std, x.len())?;
        if dmean.len() != mean.len() || dlog_std.len() != mean.len() {
            return Err(Error::LengthMismatch { got: dmean.len().min(dlog_std.len()), expected: mean.len() });
        }
        for i in 0..mean.len() {
            let inv_var = (-T::of(2.0) * log_std[i]).exp();
            let d = x[i] - mean[i];
            dmean[i] = dmean[i] + scale * d * inv_var;
            dlog_std[i] = dlog_std[i] + scale * (d * d * inv_var - T::one());
        }
        Ok(())
    }

    /// Adds `scale·∂H/∂ log σ = scale` to each `dlog_std`.
    pub fn add_entropy_grad<T: Real>(scale: T, dlog_std: &mut [T]) {
        dlog_std.iter_mut().for_each(|d| *d = *d + scale);
    }

    /// Writes an action drawn from `N(μ, σ)` into `out` (Box–Muller, two uniforms per dimension).
    pub fn sample<T: Real>(mean: &[T], log_std: &[T], rng: &mut DefaultRng, out: &mut [T]) -> Result<()> {
        check(mean, log_std, out.len())?;
        for ((o, &m), &l) in out.iter_mut().zip(mean).zip(log_std) {
            // 1 − u ∈ (0, 1]: the logarithm stays finite.
            let r = libm::sqrt(-2.0 * libm::log(1.0 - uniform01(rng)));
            let n = r * libm::cos(2.0 * core::f64::consts::PI * uniform01(rng));
            *o = m + l.exp() * T::of(n);
        }
        Ok(())
    }
}

fn check<T: Real>(mean: &[T], log_std: &[T], x_len: usize) -> Result<()> {
    if mean.is_empty() {
        return Err(Error::ZeroCount);
    }
    if log_std.len() != mean.len() || x_len != mean.len() {
        return Err(Error::LengthMismatch { got: log_std.len().min(x_len), expected: mean.len() });
    }
    if mean.iter().chain(log_std).any(|v| !v.is_finite()) {
        return Err(Error::NonFinite);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::rng::seeded;

    #[test]
    fn log_likelihood_and_entropy_by_hand() {
        // One dimension, μ = 1, σ = 2 (log σ = ln 2), x = 3: −(1/2)·1 − ln 2 − ln √(2π).
        let l = Gaussian::log_prob(&[1.0], &[core::f64::consts::LN_2], &[3.0]).unwrap();
        assert!((l - (-0.5 - core::f64::consts::LN_2 - LN_SQRT_2PI)).abs() < 1e-15, "{l}");
        // Standard normal at 0 in two dimensions: 2·(−ln √(2π)).
        let l = Gaussian::log_prob(&[0.0, 0.0], &[0.0, 0.0], &[0.0, 0.0]).unwrap();
        assert!((l + 2.0 * LN_SQRT_2PI).abs() < 1e-15);
        // H of N(0, 1) = ½ ln(2πe) ≈ 1.4189385332.
        assert!((Gaussian::entropy(&[0.0f64]) - 1.418_938_533_204_672_7).abs() < 1e-15);
        assert!((Gaussian::entropy(&[0.5f64, -1.0]) - (-0.5 + 2.0 * 1.418_938_533_204_672_7)).abs() < 1e-14);
    }

    #[test]
    fn gradients_equal_finite_differences() {
        let (mean, log_std, x): ([f64; 2], [f64; 2], [f64; 2]) = ([0.3, -1.2], [-0.4, 0.25], [0.9, -0.1]);
        let (mut dm, mut ds) = ([0.0f64; 2], [0.0f64; 2]);
        Gaussian::add_log_prob_grad(&mean, &log_std, &x, 1.0, &mut dm, &mut ds).unwrap();
        let h = 1e-6;
        for i in 0..2 {
            let (mut mp, mut mm) = (mean, mean);
            mp[i] += h;
            mm[i] -= h;
            let fd = (Gaussian::log_prob(&mp, &log_std, &x).unwrap() - Gaussian::log_prob(&mm, &log_std, &x).unwrap())
                / (2.0 * h);
            assert!((fd - dm[i]).abs() < 1e-8, "{fd} vs {}", dm[i]);
            let (mut sp, mut sm) = (log_std, log_std);
            sp[i] += h;
            sm[i] -= h;
            let fd =
                (Gaussian::log_prob(&mean, &sp, &x).unwrap() - Gaussian::log_prob(&mean, &sm, &x).unwrap()) / (2.0 * h);
            assert!((fd - ds[i]).abs() < 1e-8, "{fd} vs {}", ds[i]);
        }
        let mut de = [0.0; 2];
        Gaussian::add_entropy_grad(2.0, &mut de);
        assert_eq!(de, [2.0, 2.0]);
    }

    #[test]
    fn samples_have_the_mean_and_spread() {
        let mut rng = seeded(2);
        let (mut s, mut s2) = (0.0, 0.0);
        let n = 20_000;
        for _ in 0..n {
            let mut a = [0.0];
            Gaussian::sample(&[1.5], &[core::f64::consts::LN_2], &mut rng, &mut a).unwrap();
            s += a[0];
            s2 += a[0] * a[0];
        }
        let m = s / n as f64;
        let var = s2 / n as f64 - m * m;
        assert!((m - 1.5).abs() < 0.05 && (var - 4.0).abs() < 0.15, "{m} {var}");
        assert!(Gaussian::log_prob(&[0.0], &[0.0, 1.0], &[0.0]).is_err());
    }
}
