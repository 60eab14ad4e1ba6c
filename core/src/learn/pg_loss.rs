//! The per-sample policy-gradient loss that REINFORCE, A2C and PPO share, and its gradient with respect to the
//! model's outputs (which the model's vector-Jacobian product carries to the parameters, exactly through noise
//! channels for a VQC).
//!
//! One sample's loss is `scale·(actor·L_π + critic·L_V − entropy·H)`:
//! - `L_π = −log π(a)·A` (REINFORCE with `A = G`, A2C), or PPO's clipped surrogate
//!   `−min(r·A, clip(r, 1−ε, 1+ε)·A)` with `r = π(a)/π_old(a)`;
//! - `L_V = (V − R)²`, or PPO's clipped `max((V − R)², (V_old + clip(V − V_old, −ε_V, ε_V) − R)²)` (no ½:
//!   CleanRL's `0.5·vf_coef` is `critic = 0.25` at its default `vf_coef = 0.5`);
//! - `H` the policy's entropy (a bonus: it lowers the loss).
//!
//! Advantages, returns and old values are constants of the loss (computed before it), as every reference
//! implementation treats them.

use crate::error::{Error, Result};
use crate::learn::categorical::Categorical;
use crate::learn::gaussian::Gaussian;
use crate::Real;

/// How a sample's loss is weighted and clipped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LossSpec<T> {
    /// Weight of the policy term.
    pub actor: T,
    /// Weight of the value term (ignored without a critic).
    pub critic: T,
    /// Entropy bonus coefficient.
    pub entropy: T,
    /// PPO's ratio clip ε; `None` is the plain policy gradient `−log π·A`.
    pub clip: Option<T>,
    /// PPO's value clip; `None` is the plain squared error.
    pub value_clip: Option<T>,
    /// Factor on the whole sample (1/batch for a mean, 1/episodes for REINFORCE's sum over episodes).
    pub scale: T,
}

/// The constants one sample's loss compares against.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SampleTargets<T> {
    /// The advantage (REINFORCE: the possibly normalised return).
    pub advantage: T,
    /// The critic's target.
    pub ret: T,
    /// log π_old(a) at act time (PPO).
    pub old_log_prob: T,
    /// V_old(s) at act time (PPO's value clip).
    pub old_value: T,
}

/// The policy term and its derivative with respect to `log π(a)`. In PPO's clipped region the derivative is 0:
/// the ratio has moved far enough in the advantage's direction.
pub fn policy_term<T: Real>(log_prob: T, t: &SampleTargets<T>, clip: Option<T>) -> (T, T) {
    let a = t.advantage;
    match clip {
        None => (-log_prob * a, -a),
        Some(eps) => {
            let r = (log_prob - t.old_log_prob).exp();
            let unclipped = r * a;
            let clipped = r.max(T::one() - eps).min(T::one() + eps) * a;
            if unclipped <= clipped {
                // ∂(r·A)/∂ log π = r·A.
                (-unclipped, -unclipped)
            } else {
                (-clipped, T::zero())
            }
        }
    }
}

/// The value term and its derivative with respect to `V`.
pub fn value_term<T: Real>(v: T, t: &SampleTargets<T>, value_clip: Option<T>) -> (T, T) {
    let d = v - t.ret;
    let plain = (d * d, T::of(2.0) * d);
    match value_clip {
        None => plain,
        Some(eps) => {
            let moved = v - t.old_value;
            let vc = t.old_value + moved.max(-eps).min(eps);
            let dc = vc - t.ret;
            if d * d >= dc * dc {
                plain
            } else {
                // The clipped value only follows V while V − V_old is inside (−ε, ε).
                let inside = if moved.abs() < eps { T::one() } else { T::zero() };
                (dc * dc, T::of(2.0) * dc * inside)
            }
        }
    }
}

/// One sample's loss for a categorical policy over `out[..actions]`, with the value at `out[actions]` when
/// `critic`; writes `∂loss/∂out` into `dout` (every entry).
#[allow(clippy::too_many_arguments)]
pub fn categorical_sample_loss<T: Real>(
    policy: &Categorical<T>,
    actions: usize,
    critic: bool,
    out: &[T],
    action: usize,
    t: &SampleTargets<T>,
    spec: &LossSpec<T>,
    dout: &mut [T],
) -> Result<T> {
    let k = actions + usize::from(critic);
    if out.len() < k || dout.len() < k {
        return Err(Error::LengthMismatch { got: out.len().min(dout.len()), expected: k });
    }
    dout.iter_mut().for_each(|d| *d = T::zero());
    let z = &out[..actions];
    let (lp_loss, dlp) = policy_term(policy.log_prob(z, action)?, t, spec.clip);
    let mut loss = spec.scale * spec.actor * lp_loss;
    policy.add_log_prob_grad(z, action, spec.scale * spec.actor * dlp, &mut dout[..actions])?;
    if spec.entropy != T::zero() {
        loss = loss - spec.scale * spec.entropy * policy.entropy(z)?;
        policy.add_entropy_grad(z, -spec.scale * spec.entropy, &mut dout[..actions])?;
    }
    if critic {
        let (vl, dv) = value_term(out[actions], t, spec.value_clip);
        loss = loss + spec.scale * spec.critic * vl;
        dout[actions] = spec.scale * spec.critic * dv;
    }
    Ok(loss)
}

/// One sample's loss for a diagonal Gaussian policy with mean `out[..dim]` (`dim = log_std.len()`), the value
/// at `out[dim]` when `critic`, and the continuous `action`; writes `∂loss/∂out` into `dout` and adds
/// `∂loss/∂log_std` to `dlog_std`.
#[allow(clippy::too_many_arguments)]
pub fn gaussian_sample_loss<T: Real>(
    log_std: &[T],
    critic: bool,
    out: &[T],
    action: &[T],
    t: &SampleTargets<T>,
    spec: &LossSpec<T>,
    dout: &mut [T],
    dlog_std: &mut [T],
) -> Result<T> {
    let dim = log_std.len();
    let k = dim + usize::from(critic);
    if out.len() < k || dout.len() < k || dlog_std.len() != dim {
        return Err(Error::LengthMismatch { got: out.len().min(dout.len()), expected: k });
    }
    dout.iter_mut().for_each(|d| *d = T::zero());
    let mean = &out[..dim];
    let (lp_loss, dlp) = policy_term(Gaussian::log_prob(mean, log_std, action)?, t, spec.clip);
    let mut loss = spec.scale * spec.actor * lp_loss;
    Gaussian::add_log_prob_grad(mean, log_std, action, spec.scale * spec.actor * dlp, &mut dout[..dim], dlog_std)?;
    if spec.entropy != T::zero() {
        loss = loss - spec.scale * spec.entropy * Gaussian::entropy(log_std);
        Gaussian::add_entropy_grad(-spec.scale * spec.entropy, dlog_std);
    }
    if critic {
        let (vl, dv) = value_term(out[dim], t, spec.value_clip);
        loss = loss + spec.scale * spec.critic * vl;
        dout[dim] = spec.scale * spec.critic * dv;
    }
    Ok(loss)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn targets(advantage: f64, old_log_prob: f64) -> SampleTargets<f64> {
        SampleTargets { advantage, ret: 0.0, old_log_prob, old_value: 0.0 }
    }

    #[test]
    fn ppo_clip_by_hand() {
        let eps = Some(0.2);
        let old = (0.5f64).ln();
        // Ratio 1.1 (inside): −r·A, derivative −r·A.
        let (l, d) = policy_term((0.55f64).ln(), &targets(2.0, old), eps);
        assert!((l + 2.2).abs() < 1e-12 && (d + 2.2).abs() < 1e-12, "{l} {d}");
        // Ratio 1.5 > 1 + ε with A > 0: clipped at 1.2·A, no gradient.
        let (l, d) = policy_term((0.75f64).ln(), &targets(2.0, old), eps);
        assert!((l + 2.4).abs() < 1e-12 && d == 0.0, "{l} {d}");
        // Ratio 0.5 < 1 − ε with A < 0: clipped at 0.8·A, no gradient.
        let (l, d) = policy_term((0.25f64).ln(), &targets(-1.0, old), eps);
        assert!((l - 0.8).abs() < 1e-12 && d == 0.0, "{l} {d}");
        // Ratio 1.5 with A < 0 is not clipped (the pessimistic bound is the unclipped one).
        let (l, d) = policy_term((0.75f64).ln(), &targets(-1.0, old), eps);
        assert!((l - 1.5).abs() < 1e-12 && (d - 1.5).abs() < 1e-12, "{l} {d}");
        // Ratio 0.5 with A > 0 is not clipped either.
        let (l, d) = policy_term((0.25f64).ln(), &targets(1.0, old), eps);
        assert!((l + 0.5).abs() < 1e-12 && (d + 0.5).abs() < 1e-12, "{l} {d}");
        // Without a clip: −log π·A.
        assert_eq!(policy_term(-2.0, &targets(3.0, 0.0), None), (6.0, -3.0));
    }

    #[test]
    fn value_clip_by_hand() {
        let t = SampleTargets { advantage: 0.0, ret: 1.0, old_log_prob: 0.0, old_value: 0.0 };
        assert_eq!(value_term(0.5, &t, None), (0.25, -1.0));
        // V moved 0.5 from V_old = 0 (beyond ε = 0.2) towards R = 1: the clipped value 0.2 is worse, so it wins,
        // with no gradient.
        let (l, d): (f64, f64) = value_term(0.5, &t, Some(0.2));
        assert!((l - 0.64).abs() < 1e-12 && d == 0.0, "{l} {d}");
        // V moved away from R: the unclipped error is larger and keeps its gradient.
        assert_eq!(value_term(-0.5, &t, Some(0.2)), (2.25, -3.0));
    }
}
