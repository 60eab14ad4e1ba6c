//! What the replay agents (DQN, C51) share besides their update: the episode loop, the ε schedule, the
//! target network's schedule, the checks of an observed transition, and the validation of the fields their
//! configurations have in common.

use crate::env::Environment;
use crate::error::{Error, Result};
use crate::learn::adam::AdamConfig;
use crate::learn::dqn::{EpisodeStats, Exploration, TargetUpdate};
use crate::learn::replay::Transition;
use crate::Real;

/// An agent that acts ε-greedily, learns from observed transitions and ends episodes.
pub trait OffPolicyAgent<T: Real> {
    /// Observation length.
    fn input_len(&self) -> usize;
    /// Number of actions.
    fn action_count(&self) -> usize;
    /// ε-greedy action.
    fn act(&mut self, obs: &[T]) -> Result<usize>;
    /// Greedy action.
    fn greedy(&mut self, obs: &[T]) -> Result<usize>;
    /// Records a transition, learning on the agent's schedule; the update's loss if one ran.
    fn observe(&mut self, obs: &[T], action: usize, reward: T, next_obs: &[T], terminated: bool) -> Result<Option<T>>;
    /// Ends an episode (ε decay).
    fn end_episode(&mut self);
}

/// Runs one episode of `agent` on `env` (reset with `seed` if given) until it terminates or truncates:
/// learning when `train`, greedy otherwise. Observations hold up to `OBS` values.
pub fn run_episode<T: Real, A: OffPolicyAgent<T> + ?Sized, E: Environment<T>, const OBS: usize>(
    agent: &mut A,
    env: &mut E,
    seed: Option<u64>,
    train: bool,
) -> Result<EpisodeStats> {
    let d = env.observation_len();
    if d != agent.input_len() || d > OBS {
        return Err(Error::LengthMismatch { got: d, expected: agent.input_len() });
    }
    if env.action_count() != agent.action_count() {
        return Err(Error::LengthMismatch { got: env.action_count(), expected: agent.action_count() });
    }
    let mut obs = [T::zero(); OBS];
    let mut next = [T::zero(); OBS];
    env.reset(seed, &mut obs[..d])?;
    let mut stats = EpisodeStats::default();
    let mut loss_sum = 0.0;
    loop {
        let a = if train { agent.act(&obs[..d])? } else { agent.greedy(&obs[..d])? };
        let step = env.step(a, &mut next[..d])?;
        stats.episode_return += step.reward.as_f64();
        stats.steps += 1;
        if train {
            if let Some(l) = agent.observe(&obs[..d], a, step.reward, &next[..d], step.terminated)? {
                stats.updates += 1;
                loss_sum += l.as_f64();
            }
        }
        obs = next;
        if step.terminated || step.truncated {
            stats.terminated = step.terminated;
            break;
        }
    }
    if train {
        agent.end_episode();
    }
    if stats.updates > 0 {
        stats.mean_loss = loss_sum / stats.updates as f64;
    }
    Ok(stats)
}

impl Exploration {
    /// ε before the first step.
    pub fn start(&self) -> f64 {
        match *self {
            Exploration::Multiplicative { start, .. } | Exploration::Linear { start, .. } => start,
        }
    }

    /// ε at environment step `steps` on the linear schedule (`None` for the multiplicative one, which moves
    /// at episode ends).
    pub fn at_step(&self, steps: u64) -> Option<f64> {
        match *self {
            Exploration::Linear { start, end, steps: ramp } => {
                let f = if ramp == 0 { 1.0 } else { (steps as f64 / ramp as f64).min(1.0) };
                Some(start + (end - start) * f)
            }
            Exploration::Multiplicative { .. } => None,
        }
    }

    /// ε after an episode that ended at `epsilon`.
    pub fn after_episode(&self, epsilon: f64) -> f64 {
        match *self {
            Exploration::Multiplicative { floor, decay, .. } => (epsilon * decay).max(floor),
            Exploration::Linear { .. } => epsilon,
        }
    }

    fn validate(&self) -> Result<()> {
        let range = |name, value: f64| crate::error::check_probability(name, value, 1.0);
        match *self {
            Exploration::Multiplicative { start, floor, decay } => {
                range("epsilon start", start)?;
                range("epsilon floor", floor)?;
                range("epsilon decay", decay)
            }
            Exploration::Linear { start, end, .. } => {
                range("epsilon start", start)?;
                range("epsilon end", end)
            }
        }
    }
}

impl TargetUpdate {
    /// Whether the target is copied after environment step `steps` (the hard schedule).
    pub fn copies_at(&self, steps: u64) -> bool {
        matches!(*self, TargetUpdate::Hard { every } if steps.is_multiple_of(every))
    }

    /// After an update: `target ← τ·online + (1−τ)·target` on the Polyak schedule.
    pub fn follow<T: Real>(&self, target: &mut [T], online: &[T]) {
        if let TargetUpdate::Polyak { tau } = *self {
            let tau = T::of(tau);
            for (t, p) in target.iter_mut().zip(online) {
                *t = tau * *p + (T::one() - tau) * *t;
            }
        }
    }

    fn validate(&self) -> Result<()> {
        match *self {
            TargetUpdate::Hard { every: 0 } => Err(Error::ZeroCount),
            TargetUpdate::Polyak { tau } if !(tau > 0.0 && tau <= 1.0) => {
                Err(Error::InvalidHyperparameter { name: "tau", value: tau, allowed: "in (0, 1]" })
            }
            _ => Ok(()),
        }
    }
}

/// The replay loop's settings both agents have.
pub(crate) struct ReplaySchedule<'a> {
    pub gamma: f64,
    pub batch_size: usize,
    pub memory: usize,
    pub train_every: u64,
    /// The agent's compiled batch capacity.
    pub max_batch: usize,
    pub target: &'a TargetUpdate,
    pub exploration: &'a Exploration,
    pub adam: &'a AdamConfig,
}

impl ReplaySchedule<'_> {
    /// Checks every value's range.
    pub(crate) fn validate(&self) -> Result<()> {
        crate::error::check_probability("gamma", self.gamma, 1.0)?;
        if self.batch_size == 0 || self.train_every == 0 || self.memory == 0 {
            return Err(Error::ZeroCount);
        }
        if self.batch_size > self.max_batch {
            return Err(Error::CapacityExceeded { capacity: self.max_batch });
        }
        self.target.validate()?;
        self.exploration.validate()?;
        self.adam.validate()
    }
}

/// A transition from `observe`'s arguments, checked: observations of `d` finite values, a finite reward, an
/// action below `actions`.
pub(crate) fn transition<T: Real, const OBS: usize>(
    obs: &[T],
    action: usize,
    reward: T,
    next_obs: &[T],
    terminated: bool,
    d: usize,
    actions: usize,
) -> Result<Transition<T, OBS>> {
    crate::model::check_observation(obs, d)?;
    crate::model::check_observation(next_obs, d)?;
    if !reward.is_finite() {
        return Err(Error::NonFinite);
    }
    if action >= actions {
        return Err(Error::IndexOutOfRange { index: action, len: actions });
    }
    let mut t = Transition { action: action as u16, reward, terminated, ..Default::default() };
    t.obs[..d].copy_from_slice(obs);
    t.next_obs[..d].copy_from_slice(next_obs);
    Ok(t)
}
