//! The categorical return distribution of C51 (Bellemare et al. 2017): `atoms` equally spaced returns
//! `z_i = v_min + i·Δz` on `[v_min, v_max]`, a softmax over them per action, and the projection of the
//! Bellman target `r + γ·z` back onto the support.

use crate::error::{Error, Result};
use crate::Real;

/// The most atoms a support may have.
pub const MAX_ATOMS: usize = 101;

/// The support of the return distribution.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ValueSupport {
    /// Number of atoms, 2..=[`MAX_ATOMS`] (TF-Agents and the paper: 51).
    pub atoms: usize,
    /// The smallest representable return.
    pub v_min: f64,
    /// The largest representable return (> `v_min`).
    pub v_max: f64,
}

impl ValueSupport {
    /// Checks the atom count and that `v_min < v_max`, both finite.
    pub fn validate(&self) -> Result<()> {
        if self.atoms < 2 || self.atoms > MAX_ATOMS {
            return Err(Error::InvalidHyperparameter {
                name: "atoms",
                value: self.atoms as f64,
                allowed: "an integer in 2..=101",
            });
        }
        if !self.v_min.is_finite() {
            return Err(Error::InvalidHyperparameter { name: "v_min", value: self.v_min, allowed: "finite" });
        }
        if !(self.v_max.is_finite() && self.v_max > self.v_min) {
            return Err(Error::InvalidHyperparameter {
                name: "v_max",
                value: self.v_max,
                allowed: "finite and > v_min",
            });
        }
        Ok(())
    }

    /// The spacing Δz.
    pub fn delta(&self) -> f64 {
        (self.v_max - self.v_min) / (self.atoms - 1) as f64
    }

    /// Atom `i`'s return.
    pub fn atom(&self, i: usize) -> f64 {
        self.v_min + i as f64 * self.delta()
    }

    /// The mean `Σ p_i z_i` of a distribution over the atoms (the action's Q-value).
    pub fn mean<T: Real>(&self, probs: &[T]) -> T {
        probs.iter().enumerate().fold(T::zero(), |s, (i, &p)| s + p * T::of(self.atom(i)))
    }

    /// Projects the distribution of `reward + discount·Z` (`Z` with probabilities `next` on the atoms) onto
    /// the support into `out`: each shifted atom, clipped to `[v_min, v_max]`, splits its mass between the two
    /// atoms around it in proportion to closeness, or gives it all to an atom it lands on. `discount` is
    /// `γ` for a transition that bootstraps and 0 for a terminal one (all mass then goes to `reward`).
    pub fn project<T: Real>(&self, reward: f64, discount: f64, next: &[T], out: &mut [T]) -> Result<()> {
        let n = self.atoms;
        if next.len() != n {
            return Err(Error::LengthMismatch { got: next.len(), expected: n });
        }
        if out.len() != n {
            return Err(Error::LengthMismatch { got: out.len(), expected: n });
        }
        if !(reward.is_finite() && discount.is_finite()) {
            return Err(Error::NonFinite);
        }
        out.iter_mut().for_each(|o| *o = T::zero());
        let dz = self.delta();
        for (j, &p) in next.iter().enumerate() {
            let tz = (reward + discount * self.atom(j)).clamp(self.v_min, self.v_max);
            // `b ∈ [0, n − 1]`; the `min` keeps rounding at v_max on the last atom.
            let b = ((tz - self.v_min) / dz).min((n - 1) as f64);
            let l = libm::floor(b) as usize;
            let frac = b - l as f64;
            if frac == 0.0 {
                out[l] = out[l] + p;
            } else {
                out[l] = out[l] + p * T::of(1.0 - frac);
                out[l + 1] = out[l + 1] + p * T::of(frac);
            }
        }
        Ok(())
    }
}

impl Default for ValueSupport {
    /// TF-Agents' 51 atoms on seed 001's Acrobot range, [−500, 0] (the worst and best episode returns).
    fn default() -> Self {
        ValueSupport { atoms: 51, v_min: -500.0, v_max: 0.0 }
    }
}

/// `probs ← softmax(logits)`, shifted by the maximum so no exponential overflows.
pub fn softmax<T: Real>(logits: &[T], probs: &mut [T]) {
    let m = logits.iter().fold(T::neg_infinity(), |m, &x| m.max(x));
    let mut sum = T::zero();
    for (p, &x) in probs.iter_mut().zip(logits) {
        *p = (x - m).exp();
        sum = sum + *p;
    }
    probs.iter_mut().for_each(|p| *p = *p / sum);
}

/// The cross-entropy `−Σ m_i ln softmax(z)_i` of a target distribution `m` against the softmax of `logits`,
/// and its gradient with respect to the logits, `softmax(z) − m·Σm` (`Σm = 1` for a projected target), into
/// `grad`.
pub fn cross_entropy<T: Real>(logits: &[T], target: &[T], grad: &mut [T]) -> T {
    let m = logits.iter().fold(T::neg_infinity(), |m, &x| m.max(x));
    let lse = logits.iter().fold(T::zero(), |s, &x| s + (x - m).exp()).ln() + m;
    let mut loss = T::zero();
    let mass = target.iter().fold(T::zero(), |s, &t| s + t);
    for ((g, &z), &t) in grad.iter_mut().zip(logits).zip(target) {
        if t > T::zero() {
            loss = loss - t * (z - lse);
        }
        *g = (z - lse).exp() * mass - t;
    }
    loss
}

#[cfg(test)]
mod tests {
    use super::*;

    fn support() -> ValueSupport {
        // Atoms −2, −1, 0, 1, 2.
        ValueSupport { atoms: 5, v_min: -2.0, v_max: 2.0 }
    }

    #[test]
    fn atoms_landing_between_supports_split_by_closeness() {
        let mut out = [0.0f64; 5];
        // All mass on atom 0 (z = −2): r + γz = 0.5 + 0.5·(−2) = −0.5, halfway between −1 and 0.
        support().project(0.5, 0.5, &[1.0, 0.0, 0.0, 0.0, 0.0], &mut out).unwrap();
        assert_eq!(out, [0.0, 0.5, 0.5, 0.0, 0.0]);
        // z = 1 with mass 1: 0.25 + 0.5·1 = 0.75 → 0.25 on atom 0-valued 0 and 0.75 on 1.
        support().project(0.25, 0.5, &[0.0, 0.0, 0.0, 1.0, 0.0], &mut out).unwrap();
        assert_eq!(out, [0.0, 0.0, 0.25, 0.75, 0.0]);
        // Two atoms: z = −1 (0.4) → r + γz = 1 − 0.9 = 0.1: 0.9·0.4 on 0, 0.1·0.4 on 1;
        // z = 2 (0.6) → 1 + 1.8 = 2.8, clipped to 2.
        support().project(1.0, 0.9, &[0.0, 0.4, 0.0, 0.0, 0.6], &mut out).unwrap();
        let expected = [0.0, 0.0, 0.4 * 0.9, 0.4 * 0.1, 0.6];
        for (o, e) in out.iter().zip(expected) {
            assert!((o - e).abs() < 1e-12, "{out:?}");
        }
        assert!((out.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_terminal_transition_puts_all_mass_at_the_reward() {
        let mut out = [0.0f64; 5];
        let next = [0.1, 0.2, 0.3, 0.2, 0.2];
        support().project(1.0, 0.0, &next, &mut out).unwrap();
        assert_eq!(out, [0.0, 0.0, 0.0, 1.0, 0.0]);
        support().project(-0.25, 0.0, &next, &mut out).unwrap();
        // Each atom's mass splits 0.25 / 0.75; summed over the five the 0.75 share rounds in its last bit.
        for (o, e) in out.iter().zip([0.0, 0.25, 0.75, 0.0, 0.0]) {
            assert!((o - e).abs() < 1e-15, "{out:?}");
        }
    }

    #[test]
    fn returns_beyond_the_support_clip_to_its_ends() {
        let mut out = [0.0f64; 5];
        let next = [0.5, 0.0, 0.0, 0.0, 0.5];
        support().project(10.0, 0.99, &next, &mut out).unwrap();
        assert_eq!(out, [0.0, 0.0, 0.0, 0.0, 1.0]);
        support().project(-10.0, 0.99, &next, &mut out).unwrap();
        assert_eq!(out, [1.0, 0.0, 0.0, 0.0, 0.0]);
        // Acrobot's support: −500 .. 0 in 51 atoms (Δz = 10); a step's −1 from z = 0 lands at −1.
        let s = ValueSupport::default();
        let mut next = [0.0f32; 51];
        next[50] = 1.0;
        let mut out = [0.0f32; 51];
        s.project(-1.0, 1.0, &next, &mut out).unwrap();
        assert!((out[50] - 0.9).abs() < 1e-6 && (out[49] - 0.1).abs() < 1e-6);
    }

    #[test]
    fn cross_entropy_gradient_is_softmax_minus_target() {
        let z = [0.3f64, -1.2, 2.0, 0.0, 0.5];
        let t = [0.0f64, 0.25, 0.75, 0.0, 0.0];
        let mut g = [0.0; 5];
        let loss = cross_entropy(&z, &t, &mut g);
        let mut p = [0.0; 5];
        softmax(&z, &mut p);
        let expected: f64 = -t.iter().zip(&p).map(|(t, p)| if *t > 0.0 { t * p.ln() } else { 0.0 }).sum::<f64>();
        assert!((loss - expected).abs() < 1e-12);
        // Central differences of the loss.
        for i in 0..5 {
            let (mut a, mut b) = (z, z);
            a[i] += 1e-6;
            b[i] -= 1e-6;
            let mut s = [0.0; 5];
            let fd = (cross_entropy(&a, &t, &mut s) - cross_entropy(&b, &t, &mut s)) / 2e-6;
            assert!((fd - g[i]).abs() < 1e-8, "logit {i}: {fd} vs {}", g[i]);
        }
    }

    #[test]
    fn bad_supports_are_named() {
        let mut buf = [0u8; 96];
        let e = ValueSupport { atoms: 1, ..ValueSupport::default() }.validate().unwrap_err();
        assert_eq!(
            crate::error::display(&mut buf, &e),
            "atoms = 1 is not allowed: atoms must be an integer in 2..=101"
        );
        let e = ValueSupport { v_min: 0.0, v_max: 0.0, atoms: 51 }.validate().unwrap_err();
        assert_eq!(crate::error::display(&mut buf, &e), "v_max = 0 is not allowed: v_max must be finite and > v_min");
        assert!(ValueSupport { v_min: f64::NAN, ..ValueSupport::default() }.validate().is_err());
        let mut out = [0.0f64; 4];
        assert!(support().project(0.0, 1.0, &[0.2; 5], &mut out).is_err());
    }
}
