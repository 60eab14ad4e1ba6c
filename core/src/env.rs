//! The environment interfaces the agents train on, in Gymnasium's shapes.
//!
//! `reset(seed) -> obs` and `step(a) -> (obs, reward, terminated, truncated)`, with the observation written
//! into a caller-owned slice so nothing allocates and any observation length fits one trait. Gymnasium's two
//! action spaces are two traits: [`Environment`] for `Discrete(n)` (an index) and [`ContinuousEnvironment`]
//! for a `Box` of one bound (a slice), so an agent's action type and its environment's agree at compile time.

pub use crate::error::EnvError;
use crate::Real;

/// The outcome of one [`Environment::step`], as Gymnasium's tuple minus the observation and `info`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Step<T> {
    /// Reward for the transition just taken.
    pub reward: T,
    /// The episode reached a terminal state of the MDP (pole fell, goal or hole reached).
    pub terminated: bool,
    /// The episode was cut short by a time limit; the state is not terminal (bootstrapping continues).
    pub truncated: bool,
}

/// A discrete-action environment with Gymnasium's semantics.
pub trait Environment<T: Real> {
    /// Length of the observation vector.
    fn observation_len(&self) -> usize;
    /// Number of discrete actions, `0..action_count()`.
    fn action_count(&self) -> usize;
    /// Starts an episode and writes the first observation. `Some(seed)` re-seeds the environment's own RNG
    /// (Gymnasium's `reset(seed=…)`); `None` continues its stream.
    fn reset(&mut self, seed: Option<u64>, obs: &mut [T]) -> Result<(), EnvError>;
    /// Applies `action` and writes the next observation.
    fn step(&mut self, action: usize, obs: &mut [T]) -> Result<Step<T>, EnvError>;
}

/// A continuous-action environment with Gymnasium's semantics: the action space is `Box(low, high, (dim,))`
/// with one bound for every dimension (as Pendulum, MountainCarContinuous and LunarLanderContinuous have).
pub trait ContinuousEnvironment<T: Real> {
    /// Length of the observation vector.
    fn observation_len(&self) -> usize;
    /// Number of action dimensions.
    fn action_dim(&self) -> usize;
    /// The action space's `(low, high)`, the same for every dimension.
    fn action_bounds(&self) -> (f64, f64);
    /// Starts an episode and writes the first observation, as [`Environment::reset`].
    fn reset(&mut self, seed: Option<u64>, obs: &mut [T]) -> Result<(), EnvError>;
    /// Applies `action` (`action_dim` values; what lies outside the bounds is clipped, as Gymnasium's
    /// environments do) and writes the next observation.
    fn step(&mut self, action: &[T], obs: &mut [T]) -> Result<Step<T>, EnvError>;
}
