//! How an off-policy agent draws its update's transitions from the replay buffer: uniformly (the TFQ
//! tutorial, Mnih et al.) or by priority ([`PrioritizedReplay`](crate::learn::prioritized::PrioritizedReplay),
//! Schaul et al.). The agent is generic over it, so a uniform agent carries no sum tree and no code for one
//! (the microcontroller build counts both).

use crate::error::{Error, Result};
use crate::learn::prioritized::PrioritizedConfig;
use crate::learn::state::{Resumable, StateVisitor};
use crate::sim::rng::{below, DefaultRng};
use crate::Real;

/// Draws replay indices (`i` = the `i`-th oldest transition held) and learns from the updates' errors.
pub trait ReplaySampler: Sized + Resumable {
    /// A sampler for a replay ring of `limit` transitions; `prioritized` is the agent's configuration.
    fn new(limit: usize, prioritized: Option<&PrioritizedConfig>) -> Result<Self>;
    /// One transition was pushed into the ring (evicting its oldest once full).
    fn pushed(&mut self);
    /// Fills `out` with indices among the `len` held and `weights` with their importance weights (1 for a
    /// uniform draw). `step` is the agent's environment step (β anneals over it).
    fn sample<T: Real>(
        &mut self,
        rng: &mut DefaultRng,
        len: usize,
        step: u64,
        out: &mut [usize],
        weights: &mut [T],
    ) -> Result<()>;
    /// The update's per-sample errors (|TD error|, or the cross-entropy of a distributional agent) for the
    /// indices `sample` drew, in its order.
    fn update(&mut self, indices: &[usize], errors: &[f64]) -> Result<()>;
}

/// Uniform draws with replacement, as `np.random.choice` in the TFQ tutorial: the sampler every DQN had
/// before prioritized replay, to the bit.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UniformReplay;

impl ReplaySampler for UniformReplay {
    fn new(_limit: usize, prioritized: Option<&PrioritizedConfig>) -> Result<Self> {
        match prioritized {
            None => Ok(UniformReplay),
            Some(c) => Err(Error::InvalidHyperparameter {
                name: "prioritized alpha",
                value: c.alpha,
                allowed: "unset for an agent built with UniformReplay (build it with PrioritizedReplay)",
            }),
        }
    }
    fn pushed(&mut self) {}
    fn sample<T: Real>(
        &mut self,
        rng: &mut DefaultRng,
        len: usize,
        _step: u64,
        out: &mut [usize],
        weights: &mut [T],
    ) -> Result<()> {
        check_draw(len, out, weights)?;
        for (o, w) in out.iter_mut().zip(weights.iter_mut()) {
            *o = below(rng, len);
            *w = T::one();
        }
        Ok(())
    }
    fn update(&mut self, _indices: &[usize], _errors: &[f64]) -> Result<()> {
        Ok(())
    }
}

/// Nothing to save.
impl Resumable for UniformReplay {
    fn visit_state(&mut self, _v: &mut dyn StateVisitor) -> Result<()> {
        Ok(())
    }
}

/// Refuses a draw of more samples than are held, or with a weight slot per sample missing.
pub(crate) fn check_draw<T>(len: usize, out: &[usize], weights: &[T]) -> Result<()> {
    if out.len() > len {
        return Err(Error::NotEnoughSamples { requested: out.len(), available: len });
    }
    if weights.len() != out.len() {
        return Err(Error::LengthMismatch { got: weights.len(), expected: out.len() });
    }
    Ok(())
}
