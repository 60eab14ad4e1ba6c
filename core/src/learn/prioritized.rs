//! Proportional prioritized experience replay (Schaul et al. 2016): transition `i` is drawn with probability
//! `P(i) = p_i / Σ p`, `p_i = (|δ_i| + ε)^α`, and its loss is weighted by `w_i = (N·P(i))^−β / max_batch w`,
//! with β annealed linearly to 1. New transitions enter with the largest priority seen, so each is replayed
//! at least once soon.
//!
//! Draws are stratified as in the paper: the batch's `k` samples take one uniform point in each of `k` equal
//! segments of the running sum. The weights are normalised by the batch's largest weight (as Dopamine and
//! most implementations do), which only rescales the step the paper normalises by the buffer-wide maximum.

use crate::error::{check_probability, Error, Result};
use crate::learn::sampler::{check_draw, ReplaySampler};
use crate::learn::state::{self, Resumable, StateVisitor};
use crate::learn::sum_tree::SumTree;
use crate::sim::rng::{uniform01, DefaultRng};
use crate::Real;

/// Prioritized replay's hyperparameters.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct PrioritizedConfig {
    /// How strongly priorities skew the draw: 0 is uniform (≥ 0; the paper's proportional variant: 0.6).
    pub alpha: f64,
    /// Importance-sampling exponent at step 0, in [0, 1] (the paper: 0.4).
    pub beta_start: f64,
    /// β from `beta_steps` on, in [0, 1] (the paper: 1).
    pub beta_end: f64,
    /// Environment steps over which β moves linearly from `beta_start` to `beta_end` (0: `beta_end` at once).
    pub beta_steps: u64,
    /// Added to |δ| so no transition's priority is 0 (> 0).
    pub epsilon: f64,
}

impl PrioritizedConfig {
    /// Schaul et al.'s proportional variant: α 0.6, β 0.4 → 1 over 10^5 steps, ε 10^−6.
    pub const SCHAUL: PrioritizedConfig =
        PrioritizedConfig { alpha: 0.6, beta_start: 0.4, beta_end: 1.0, beta_steps: 100_000, epsilon: 1e-6 };

    /// Checks every value's range.
    pub fn validate(&self) -> Result<()> {
        if !(self.alpha.is_finite() && self.alpha >= 0.0) {
            return Err(Error::InvalidHyperparameter { name: "alpha", value: self.alpha, allowed: "finite and ≥ 0" });
        }
        check_probability("beta_start", self.beta_start, 1.0)?;
        check_probability("beta_end", self.beta_end, 1.0)?;
        if !(self.epsilon.is_finite() && self.epsilon > 0.0) {
            return Err(Error::InvalidHyperparameter {
                name: "epsilon",
                value: self.epsilon,
                allowed: "finite and > 0",
            });
        }
        Ok(())
    }

    /// β at environment step `step`.
    pub fn beta(&self, step: u64) -> f64 {
        let f = if self.beta_steps == 0 { 1.0 } else { (step as f64 / self.beta_steps as f64).min(1.0) };
        self.beta_start + (self.beta_end - self.beta_start) * f
    }

    /// The priority of an error: `(|δ| + ε)^α`.
    pub fn priority(&self, error: f64) -> f64 {
        libm::pow(libm::fabs(error) + self.epsilon, self.alpha)
    }
}

impl Default for PrioritizedConfig {
    fn default() -> Self {
        PrioritizedConfig::SCHAUL
    }
}

/// A sampler that draws by priority from a ring of up to `CAP` transitions; without a configuration it draws
/// uniformly, to the bit of [`UniformReplay`](crate::learn::sampler::UniformReplay), so one compiled agent
/// serves both.
#[derive(Clone, Debug, PartialEq)]
pub struct PrioritizedReplay<const CAP: usize> {
    config: Option<PrioritizedConfig>,
    tree: SumTree<CAP>,
    /// The ring's size (the agent's memory, ≤ CAP).
    limit: usize,
    /// Transitions held (mirrors the ring).
    len: usize,
    /// The slot the next push writes.
    next: usize,
    /// The largest priority given so far (new transitions get it; 1 before any update).
    max_priority: f64,
}

impl<const CAP: usize> PrioritizedReplay<CAP> {
    /// The ring slot of the `i`-th oldest transition.
    fn slot(&self, i: usize) -> usize {
        (self.next + self.limit - self.len + i) % self.limit
    }
    /// The `i`-th-oldest index of ring slot `slot`.
    fn index(&self, slot: usize) -> usize {
        (slot + self.limit - self.slot(0)) % self.limit
    }
    /// The configuration, if prioritized.
    pub fn config(&self) -> Option<&PrioritizedConfig> {
        self.config.as_ref()
    }
    /// The priority of the `i`-th oldest transition.
    pub fn priority(&self, i: usize) -> Result<f64> {
        if i >= self.len {
            return Err(Error::IndexOutOfRange { index: i, len: self.len });
        }
        self.tree.get(self.slot(i))
    }
    /// The sum of all priorities.
    pub fn total(&self) -> f64 {
        self.tree.total()
    }
}

impl<const CAP: usize> ReplaySampler for PrioritizedReplay<CAP> {
    fn new(limit: usize, prioritized: Option<&PrioritizedConfig>) -> Result<Self> {
        if limit == 0 {
            return Err(Error::ZeroCount);
        }
        if limit > CAP {
            return Err(Error::CapacityExceeded { capacity: CAP });
        }
        if let Some(c) = prioritized {
            c.validate()?;
        }
        Ok(PrioritizedReplay {
            config: prioritized.copied(),
            tree: SumTree::new(),
            limit,
            len: 0,
            next: 0,
            max_priority: 1.0,
        })
    }

    fn pushed(&mut self) {
        if self.config.is_some() {
            // A priority of `max_priority` is finite and positive, so `set` cannot refuse it.
            let _ = self.tree.set(self.next, self.max_priority);
        }
        self.next = (self.next + 1) % self.limit;
        self.len = (self.len + 1).min(self.limit);
    }

    fn sample<T: Real>(
        &mut self,
        rng: &mut DefaultRng,
        len: usize,
        step: u64,
        out: &mut [usize],
        weights: &mut [T],
    ) -> Result<()> {
        let Some(cfg) = self.config else {
            return crate::learn::sampler::UniformReplay.sample(rng, len, step, out, weights);
        };
        check_draw(len, out, weights)?;
        if len != self.len {
            return Err(Error::LengthMismatch { got: len, expected: self.len });
        }
        let total = self.tree.total();
        let k = out.len();
        let segment = total / k as f64;
        let beta = cfg.beta(step);
        // w_i / max_batch w = (p_min / p_i)^β, with p_min the batch's smallest priority: no scratch of weights.
        let mut smallest = f64::INFINITY;
        for (j, o) in out.iter_mut().enumerate() {
            let u = (j as f64 + uniform01(rng)) * segment;
            let slot = self.tree.find(u).ok_or(Error::NotEnoughSamples { requested: k, available: 0 })?;
            *o = self.index(slot);
            smallest = smallest.min(self.tree.get(slot)?);
        }
        for (w, &i) in weights.iter_mut().zip(out.iter()) {
            *w = T::of(libm::pow(smallest / self.tree.get(self.slot(i))?, beta));
        }
        Ok(())
    }

    fn update(&mut self, indices: &[usize], errors: &[f64]) -> Result<()> {
        let Some(cfg) = self.config else { return Ok(()) };
        if indices.len() != errors.len() {
            return Err(Error::LengthMismatch { got: errors.len(), expected: indices.len() });
        }
        for (&i, &e) in indices.iter().zip(errors) {
            if i >= self.len {
                return Err(Error::IndexOutOfRange { index: i, len: self.len });
            }
            if !e.is_finite() {
                return Err(Error::NonFinite);
            }
            let p = cfg.priority(e);
            self.tree.set(self.slot(i), p)?;
            self.max_priority = self.max_priority.max(p);
        }
        Ok(())
    }
}

/// Nothing when uniform; else the ring position, the largest priority and every slot's priority (the tree's
/// sums are rebuilt from them).
impl<const CAP: usize> Resumable for PrioritizedReplay<CAP> {
    fn visit_state(&mut self, v: &mut dyn StateVisitor) -> Result<()> {
        if self.config.is_none() {
            return Ok(());
        }
        state::count(v, &mut self.len, self.limit)?;
        state::count(v, &mut self.next, self.limit - 1)?;
        state::float(v, &mut self.max_priority);
        for slot in 0..CAP {
            let mut p = self.tree.get(slot)?;
            state::float(v, &mut p);
            self.tree.set(slot, p)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::rng::seeded;

    fn filled<const CAP: usize>(limit: usize, pushes: usize) -> PrioritizedReplay<CAP> {
        let mut s = PrioritizedReplay::<CAP>::new(limit, Some(&PrioritizedConfig::SCHAUL)).unwrap();
        for _ in 0..pushes {
            s.pushed();
        }
        s
    }

    #[test]
    fn new_transitions_get_the_largest_priority_and_indices_follow_the_ring() {
        let mut s = filled::<4>(3, 2);
        s.update(&[0, 1], &[0.5, 3.0]).unwrap();
        let p1 = PrioritizedConfig::SCHAUL.priority(3.0);
        assert_eq!(s.priority(1).unwrap(), p1);
        // Two more pushes evict the oldest (index 0, priority of 0.5) and enter at the max priority.
        s.pushed();
        s.pushed();
        assert_eq!(s.len, 3);
        assert_eq!(s.priority(0).unwrap(), p1);
        assert_eq!(s.priority(1).unwrap(), p1);
        assert_eq!(s.priority(2).unwrap(), p1);
        assert!(s.priority(3).is_err());
        s.update(&[2], &[0.0]).unwrap();
        assert_eq!(s.priority(2).unwrap(), PrioritizedConfig::SCHAUL.priority(0.0));
        for i in 0..3 {
            assert_eq!(s.index(s.slot(i)), i);
        }
    }

    #[test]
    fn weights_are_the_normalised_inverse_probabilities() {
        let cfg = PrioritizedConfig { alpha: 1.0, beta_start: 1.0, beta_end: 1.0, beta_steps: 0, epsilon: 1e-9 };
        let mut s = PrioritizedReplay::<4>::new(4, Some(&cfg)).unwrap();
        (0..4).for_each(|_| s.pushed());
        s.update(&[0, 1, 2, 3], &[1.0, 1.0, 1.0, 5.0]).unwrap();
        let (mut idx, mut w) = ([0usize; 4], [0.0f64; 4]);
        s.sample(&mut seeded(1), 4, 0, &mut idx, &mut w).unwrap();
        for (&i, &wi) in idx.iter().zip(&w) {
            // β = 1: w ∝ 1/p, largest for the priority-1 transitions, so those weigh 1 and the other 1/5.
            let expected = if i == 3 { 0.2 } else { 1.0 };
            assert!((wi - expected).abs() < 1e-6, "index {i} weight {wi}");
        }
    }

    #[test]
    fn without_a_config_it_draws_as_the_uniform_sampler() {
        let mut p = PrioritizedReplay::<8>::new(8, None).unwrap();
        (0..5).for_each(|_| p.pushed());
        let (mut a, mut b) = ([0usize; 16], [0usize; 16]);
        let (mut wa, mut wb) = ([0.0f32; 16], [0.0f32; 16]);
        let (mut ra, mut rb) = (seeded(3), seeded(3));
        p.sample(&mut ra, 5, 0, &mut a[..4], &mut wa[..4]).unwrap();
        crate::learn::sampler::UniformReplay.sample(&mut rb, 5, 0, &mut b[..4], &mut wb[..4]).unwrap();
        assert_eq!((a, wa), (b, wb));
        assert_eq!(
            p.sample(&mut ra, 5, 0, &mut a[..6], &mut wa[..6]),
            Err(Error::NotEnoughSamples { requested: 6, available: 5 })
        );
    }

    #[test]
    fn bad_hyperparameters_are_named() {
        let bad = |c: PrioritizedConfig| PrioritizedReplay::<2>::new(2, Some(&c)).unwrap_err();
        let d = PrioritizedConfig::SCHAUL;
        let mut buf = [0u8; 128];
        let e = bad(PrioritizedConfig { alpha: -0.5, ..d });
        assert_eq!(crate::error::display(&mut buf, &e), "alpha = -0.5 is not allowed: alpha must be finite and ≥ 0");
        let e = bad(PrioritizedConfig { beta_start: 1.5, ..d });
        assert_eq!(crate::error::display(&mut buf, &e), "beta_start = 1.5 is outside the allowed range [0, 1]");
        assert!(matches!(bad(PrioritizedConfig { epsilon: 0.0, ..d }), Error::InvalidHyperparameter { .. }));
        assert_eq!(PrioritizedReplay::<2>::new(3, None).unwrap_err(), Error::CapacityExceeded { capacity: 2 });
    }
}
