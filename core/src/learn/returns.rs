//! Returns and advantages over a buffer that holds several episodes one after another.
//!
//! Step `t` ends a segment when it terminated, was truncated, or is the buffer's last step (a rollout cut off
//! mid-episode). After a terminated step nothing follows (value 0); after a truncated or cut step the future
//! is estimated by `bootstrap[t]` (the critic's `V(s_{t+1})`, or 0 without a critic). Terminated wins when
//! both flags are set, as in Gymnasium.

use crate::error::{Error, Result};
use crate::Real;

/// The value that follows step `t` when it ends a segment: `None` when it does not.
#[inline]
fn value_after<T: Real>(t: usize, terminated: &[bool], truncated: &[bool], bootstrap: &[T]) -> Option<T> {
    if terminated[t] {
        Some(T::zero())
    } else if truncated[t] || t + 1 == terminated.len() {
        Some(bootstrap[t])
    } else {
        None
    }
}

fn check(n: usize, lens: &[usize]) -> Result<()> {
    match lens.iter().find(|&&l| l != n) {
        Some(&l) => Err(Error::LengthMismatch { got: l, expected: n }),
        None => Ok(()),
    }
}

/// Discounted returns `G_t = r_t + γ·G_{t+1}` into `out`, restarting at every segment end (see the module
/// documentation): `G_t = r_t + γ·bootstrap[t]` at a truncated or cut step, `r_t` at a terminated one.
pub fn discounted_returns<T: Real>(
    rewards: &[T],
    terminated: &[bool],
    truncated: &[bool],
    bootstrap: &[T],
    gamma: T,
    out: &mut [T],
) -> Result<()> {
    let n = rewards.len();
    check(n, &[terminated.len(), truncated.len(), bootstrap.len(), out.len()])?;
    let mut g = T::zero();
    for t in (0..n).rev() {
        let next = value_after(t, terminated, truncated, bootstrap).unwrap_or(g);
        g = rewards[t] + gamma * next;
        out[t] = g;
    }
    Ok(())
}

/// Generalised advantage estimation (Schulman et al. 2016), as CleanRL's PPO: `δ_t = r_t + γ·V_{t+1} − V_t`,
/// `A_t = δ_t + γλ·A_{t+1}` within a segment, where `V_{t+1}` is `values[t+1]` inside a segment and the
/// module's value-after at its end. Writes the advantages into `advantages` and the value targets
/// `A_t + V_t` (the λ-returns) into `returns`.
#[allow(clippy::too_many_arguments)]
pub fn gae<T: Real>(
    rewards: &[T],
    values: &[T],
    terminated: &[bool],
    truncated: &[bool],
    bootstrap: &[T],
    gamma: T,
    lambda: T,
    advantages: &mut [T],
    returns: &mut [T],
) -> Result<()> {
    let n = rewards.len();
    check(n, &[values.len(), terminated.len(), truncated.len(), bootstrap.len(), advantages.len(), returns.len()])?;
    let mut a = T::zero();
    for t in (0..n).rev() {
        let (next_value, next_adv) = match value_after(t, terminated, truncated, bootstrap) {
            Some(v) => (v, T::zero()),
            None => (values[t + 1], a),
        };
        let delta = rewards[t] + gamma * next_value - values[t];
        a = delta + gamma * lambda * next_adv;
        advantages[t] = a;
        returns[t] = a + values[t];
    }
    Ok(())
}

/// `x ← (x − mean)/(std + eps)` with the population standard deviation (NumPy's `np.std`), as the TensorFlow
/// Quantum tutorial normalises returns (eps 1e-8). Fewer than two values become 0.
pub fn normalise<T: Real>(x: &mut [T], eps: T) {
    if x.is_empty() {
        return;
    }
    let n = T::of(x.len() as f64);
    let mean = x.iter().fold(T::zero(), |s, &v| s + v) / n;
    let var = x.iter().fold(T::zero(), |s, &v| s + (v - mean) * (v - mean)) / n;
    let scale = T::one() / (var.sqrt() + eps);
    x.iter_mut().for_each(|v| *v = (*v - mean) * scale);
}

/// The mean of `x` (0 for an empty slice).
pub fn mean<T: Real>(x: &[T]) -> T {
    if x.is_empty() {
        return T::zero();
    }
    x.iter().fold(T::zero(), |s, &v| s + v) / T::of(x.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[f64], b: &[f64]) {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() < 1e-12, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn discounted_returns_restart_at_each_episode() {
        // Episode 1: rewards 1, 2, 3, terminated. Episode 2: 4, 5, truncated with bootstrap 10.
        let r = [1.0, 2.0, 3.0, 4.0, 5.0];
        let term = [false, false, true, false, false];
        let trunc = [false, false, false, false, true];
        let mut g = [0.0; 5];
        discounted_returns(&r, &term, &trunc, &[0.0, 0.0, 0.0, 0.0, 10.0], 0.9, &mut g).unwrap();
        // 3; 2 + 0.9·3 = 4.7; 1 + 0.9·4.7 = 5.23; 5 + 0.9·10 = 14; 4 + 0.9·14 = 16.6.
        close(&g, &[5.23, 4.7, 3.0, 16.6, 14.0]);
        // Without a bootstrap value (REINFORCE) the truncated episode sums its rewards only.
        discounted_returns(&r, &term, &trunc, &[0.0; 5], 0.9, &mut g).unwrap();
        close(&g, &[5.23, 4.7, 3.0, 8.5, 5.0]);
        assert!(discounted_returns(&r, &term, &trunc, &[0.0; 4], 0.9, &mut g).is_err());
    }

    #[test]
    fn normalisation_by_hand() {
        // mean 2, population std √(2/3).
        let mut x = [1.0, 2.0, 3.0];
        normalise(&mut x, 0.0);
        let s = (2.0f64 / 3.0).sqrt();
        close(&x, &[-1.0 / s, 0.0, 1.0 / s]);
        let mut one = [5.0];
        normalise(&mut one, 1e-8);
        close(&one, &[0.0]);
        assert_eq!(mean(&[1.0, 2.0, 6.0]), 3.0);
    }

    #[test]
    fn gae_on_five_steps_with_a_truncation_and_a_termination() {
        // Steps 0, 1: episode truncated at 1 (bootstrap 0.5); steps 2, 3: terminated at 3; step 4: cut rollout
        // (bootstrap 2.0).
        let r = [1.0, 0.0, 1.0, 2.0, 0.5];
        let v = [0.2, 0.4, 0.6, 0.8, 1.0];
        let term = [false, false, false, true, false];
        let trunc = [false, true, false, false, false];
        let boot = [0.0, 0.5, 0.0, 0.0, 2.0];
        let (g, l) = (0.9, 0.8);
        let mut adv = [0.0; 5];
        let mut ret = [0.0; 5];
        gae(&r, &v, &term, &trunc, &boot, g, l, &mut adv, &mut ret).unwrap();
        let d4 = 0.5 + 0.9 * 2.0 - 1.0; // 1.3
        let d3 = 2.0 - 0.8; // terminated: 1.2
        let d2 = 1.0 + 0.9 * 0.8 - 0.6; // 1.12
        let d1 = 0.0 + 0.9 * 0.5 - 0.4; // 0.05
        let d0 = 1.0 + 0.9 * 0.4 - 0.2; // 1.16
        let a = [d0 + 0.72 * d1, d1, d2 + 0.72 * d3, d3, d4];
        close(&adv, &a);
        close(&ret, &[a[0] + 0.2, a[1] + 0.4, a[2] + 0.6, a[3] + 0.8, a[4] + 1.0]);
        // λ = 1 gives the bootstrapped discounted returns minus the values.
        let mut g1 = [0.0; 5];
        discounted_returns(&r, &term, &trunc, &boot, g, &mut g1).unwrap();
        gae(&r, &v, &term, &trunc, &boot, g, 1.0, &mut adv, &mut ret).unwrap();
        close(&ret, &g1);
    }
}
