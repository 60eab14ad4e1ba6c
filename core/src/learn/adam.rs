//! Adam (Kingma & Ba) with Keras's update form, an AMSGrad option, one learning rate per parameter group and
//! optional gradient-norm clipping.

use crate::error::{Error, Result};
use crate::learn::state::{self, Resumable, StateVisitor};
use crate::model::ParamGroup;
use crate::Real;

/// The most parameter groups with their own learning rate.
pub const MAX_GROUPS: usize = 4;

/// Adam's hyperparameters.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct AdamConfig {
    /// Learning rate of each group, in the model's group order (VQC: λ, θ, w; MLP: all weights).
    pub learning_rates: [f64; MAX_GROUPS],
    /// First-moment decay.
    pub beta1: f64,
    /// Second-moment decay.
    pub beta2: f64,
    /// Denominator guard (Keras's default 1e-7).
    pub epsilon: f64,
    /// Keep the running maximum of the second moment (Reddi et al.), as the TFQ tutorial does.
    pub amsgrad: bool,
    /// Rescale the whole gradient to at most this L2 norm before the update.
    pub clip_norm: Option<f64>,
}

impl AdamConfig {
    /// The TensorFlow Quantum tutorial's optimisers: 0.001 (λ), 0.001 (θ), 0.1 (w), AMSGrad.
    pub const TFQ: AdamConfig = AdamConfig {
        learning_rates: [0.001, 0.001, 0.1, 0.001],
        beta1: 0.9,
        beta2: 0.999,
        epsilon: 1e-7,
        amsgrad: true,
        clip_norm: None,
    };

    /// Checks the values: rates finite and ≥ 0, betas in [0, 1), epsilon > 0, clip > 0 (NaN fails each).
    pub fn validate(&self) -> Result<()> {
        let bad = |name, value, allowed| Err(Error::InvalidHyperparameter { name, value, allowed });
        for lr in self.learning_rates {
            if !lr.is_finite() || lr < 0.0 {
                return bad("learning_rate", lr, "finite and >= 0");
            }
        }
        for (name, b) in [("beta1", self.beta1), ("beta2", self.beta2)] {
            if !(0.0..1.0).contains(&b) {
                return bad(name, b, "in [0, 1)");
            }
        }
        // ε = 0 divides by zero wherever the second moment is still 0.
        if self.epsilon.is_nan() || self.epsilon <= 0.0 {
            return bad("epsilon", self.epsilon, "> 0");
        }
        if let Some(c) = self.clip_norm {
            if c.is_nan() || c <= 0.0 {
                return bad("clip_norm", c, "> 0");
            }
        }
        Ok(())
    }
}

impl Default for AdamConfig {
    fn default() -> Self {
        AdamConfig::TFQ
    }
}

/// Adam's state for up to `P` parameters.
#[derive(Clone, Debug)]
pub struct Adam<T, const P: usize> {
    m: [T; P],
    v: [T; P],
    v_max: [T; P],
    t: u64,
}

impl<T: Real, const P: usize> Adam<T, P> {
    /// Zeroed moments.
    pub fn new() -> Self {
        Adam { m: [T::zero(); P], v: [T::zero(); P], v_max: [T::zero(); P], t: 0 }
    }

    /// Number of steps taken.
    pub fn steps(&self) -> u64 {
        self.t
    }

    /// The moment estimates (first, second, running max of second) of the first `n` parameters, for checkpoints.
    pub fn moments(&self, n: usize) -> (&[T], &[T], &[T]) {
        (&self.m[..n], &self.v[..n], &self.v_max[..n])
    }

    /// Restores moments and the step count saved by [`Adam::moments`].
    pub fn restore(&mut self, m: &[T], v: &[T], v_max: &[T], steps: u64) -> Result<()> {
        if m.len() > P || v.len() != m.len() || v_max.len() != m.len() {
            return Err(Error::LengthMismatch { got: m.len(), expected: P });
        }
        self.m[..m.len()].copy_from_slice(m);
        self.v[..v.len()].copy_from_slice(v);
        self.v_max[..v_max.len()].copy_from_slice(v_max);
        self.t = steps;
        Ok(())
    }

    /// One descent step `params -= lr·m̂/(√v̂ + ε)` on `params` with `grad`; `groups` assigns learning rates.
    pub fn step(&mut self, params: &mut [T], grad: &mut [T], groups: &[ParamGroup], cfg: &AdamConfig) -> Result<()> {
        let n = params.len();
        if n > P || grad.len() != n {
            return Err(Error::LengthMismatch { got: grad.len(), expected: n });
        }
        if groups.len() > MAX_GROUPS {
            return Err(Error::CapacityExceeded { capacity: MAX_GROUPS });
        }
        if grad.iter().any(|g| !g.is_finite()) {
            return Err(Error::NonFinite);
        }
        if let Some(c) = cfg.clip_norm {
            let norm = grad.iter().fold(T::zero(), |a, g| a + *g * *g).sqrt();
            let c = T::of(c);
            if norm > c {
                let s = c / norm;
                grad.iter_mut().for_each(|g| *g = *g * s);
            }
        }
        self.t += 1;
        let (b1, b2) = (T::of(cfg.beta1), T::of(cfg.beta2));
        // Keras: α_t = lr·√(1−β2^t)/(1−β1^t), θ −= α_t·m/(√v + ε). β^t through libm's pow, as Keras'
        // `ops.power` (and not `powi`, whose multiplication order is LLVM's choice per target).
        let t = T::of(self.t as f64);
        let correction = (T::one() - b2.powf(t)).sqrt() / (T::one() - b1.powf(t));
        let eps = T::of(cfg.epsilon);
        for (gi, g) in groups.iter().enumerate() {
            let alpha = T::of(cfg.learning_rates[gi]) * correction;
            for i in g.start..g.end.min(n) {
                self.m[i] = b1 * self.m[i] + (T::one() - b1) * grad[i];
                self.v[i] = b2 * self.v[i] + (T::one() - b2) * grad[i] * grad[i];
                let v = if cfg.amsgrad {
                    self.v_max[i] = self.v_max[i].max(self.v[i]);
                    self.v_max[i]
                } else {
                    self.v[i]
                };
                params[i] = params[i] - alpha * self.m[i] / (v.sqrt() + eps);
            }
        }
        Ok(())
    }
}

impl<T: Real, const P: usize> Default for Adam<T, P> {
    fn default() -> Self {
        Self::new()
    }
}

/// Both moments (and AMSGrad's maximum) of every slot, then the step count.
impl<T: Real, const P: usize> Resumable for Adam<T, P> {
    fn visit_state(&mut self, v: &mut dyn StateVisitor) -> Result<()> {
        state::reals(v, &mut self.m);
        state::reals(v, &mut self.v);
        state::reals(v, &mut self.v_max);
        state::counter(v, &mut self.t);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimises_a_quadratic_per_group() {
        let groups = [ParamGroup { name: "a", start: 0, end: 1 }, ParamGroup { name: "b", start: 1, end: 2 }];
        let mut cfg = AdamConfig::TFQ;
        cfg.learning_rates = [0.05, 0.1, 0.0, 0.0];
        let mut adam = Adam::<f64, 2>::new();
        let mut p = [3.0, -2.0];
        for _ in 0..2000 {
            let mut g = [2.0 * (p[0] - 1.0), 2.0 * (p[1] + 0.5)];
            adam.step(&mut p, &mut g, &groups, &cfg).unwrap();
        }
        assert!((p[0] - 1.0).abs() < 1e-3 && (p[1] + 0.5).abs() < 1e-3, "{p:?}");
    }

    #[test]
    fn first_step_moves_each_parameter_by_its_learning_rate() {
        // With bias correction the first Adam step is lr·sign(g) (up to ε).
        let groups = [ParamGroup { name: "all", start: 0, end: 2 }];
        let mut cfg = AdamConfig::TFQ;
        cfg.learning_rates[0] = 0.01;
        let mut adam = Adam::<f64, 2>::new();
        let mut p = [0.0, 0.0];
        adam.step(&mut p, &mut [3.0, -0.2], &groups, &cfg).unwrap();
        assert!((p[0] + 0.01).abs() < 1e-7 && (p[1] - 0.01).abs() < 1e-6, "{p:?}");
    }

    #[test]
    fn clipping_and_bad_gradients() {
        let groups = [ParamGroup { name: "all", start: 0, end: 2 }];
        let mut cfg = AdamConfig::TFQ;
        cfg.clip_norm = Some(1.0);
        let mut adam = Adam::<f64, 2>::new();
        let mut g = [3.0, 4.0];
        adam.step(&mut [0.0, 0.0], &mut g, &groups, &cfg).unwrap();
        assert!((g[0] - 0.6).abs() < 1e-12 && (g[1] - 0.8).abs() < 1e-12);
        assert_eq!(adam.step(&mut [0.0, 0.0], &mut [f64::NAN, 0.0], &groups, &cfg), Err(Error::NonFinite));
    }

    #[test]
    fn invalid_hyperparameters_say_what_is_allowed() {
        let mut cfg = AdamConfig::TFQ;
        cfg.epsilon = 0.0;
        let e = cfg.validate().unwrap_err();
        assert_eq!(e, Error::InvalidHyperparameter { name: "epsilon", value: 0.0, allowed: "> 0" });
        let mut msg = [0u8; 128];
        let msg = crate::error::display(&mut msg, &e);
        assert_eq!(msg, "epsilon = 0 is not allowed: epsilon must be > 0");
        assert!(!msg.contains("[0, inf]"), "{msg}");

        let mut cfg = AdamConfig::TFQ;
        cfg.beta2 = 1.0;
        let mut buf = [0u8; 128];
        assert_eq!(
            crate::error::display(&mut buf, &cfg.validate().unwrap_err()),
            "beta2 = 1 is not allowed: beta2 must be in [0, 1)"
        );
        let mut cfg = AdamConfig::TFQ;
        cfg.learning_rates[1] = -0.1;
        assert!(matches!(cfg.validate(), Err(Error::InvalidHyperparameter { name: "learning_rate", .. })));
        let mut cfg = AdamConfig::TFQ;
        cfg.clip_norm = Some(f64::NAN);
        assert!(matches!(cfg.validate(), Err(Error::InvalidHyperparameter { name: "clip_norm", .. })));
        let mut cfg = AdamConfig::TFQ;
        cfg.epsilon = f64::NAN;
        assert!(matches!(cfg.validate(), Err(Error::InvalidHyperparameter { name: "epsilon", .. })));
        assert_eq!(AdamConfig::TFQ.validate(), Ok(()));
    }
}
