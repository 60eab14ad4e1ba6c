//! One interface over REINFORCE, A2C and PPO, so a training loop (the runner's, a microcontroller's) is written
//! once for all three, and [`run_episode`], that loop for a discrete-action [`Environment`].

use crate::env::Environment;
use crate::error::{Error, Result};
use crate::learn::a2c::A2c;
use crate::learn::dqn::EpisodeStats;
use crate::learn::head::PolicyHead;
use crate::learn::ppo::Ppo;
use crate::learn::reinforce::Reinforce;
use crate::model::Model;
use crate::Real;

/// What every on-policy agent does; the methods are the agents' own (see each for when it updates).
pub trait OnPolicyAgent<T: Real> {
    /// An action: an index for the softmax head, a vector for the Gaussian one.
    type Action: Copy;
    /// A sampled action (its log-probability and value kept for the `observe` that follows).
    fn act(&mut self, obs: &[T]) -> Result<Self::Action>;
    /// The most probable action.
    fn greedy(&mut self, obs: &[T]) -> Result<Self::Action>;
    /// Records a step; the loss of an update it made.
    #[allow(clippy::too_many_arguments)]
    fn observe(
        &mut self,
        obs: &[T],
        action: Self::Action,
        reward: T,
        next_obs: &[T],
        terminated: bool,
        truncated: bool,
    ) -> Result<Option<T>>;
    /// Ends an episode; the loss of an update it made.
    fn end_episode(&mut self) -> Result<Option<T>>;
    /// The critic's V(obs), `None` without a critic.
    fn value(&mut self, obs: &[T]) -> Result<Option<T>>;
    /// The parameters.
    fn params(&self) -> &[T];
    /// Replaces the parameters.
    fn set_params(&mut self, params: &[T]) -> Result<()>;
    /// Observation length of the model.
    fn observation_len(&self) -> usize;
}

macro_rules! forward_methods {
    ($action:ty) => {
        type Action = $action;
        fn act(&mut self, obs: &[T]) -> Result<$action> {
            Self::act(self, obs)
        }
        fn greedy(&mut self, obs: &[T]) -> Result<$action> {
            Self::greedy(self, obs)
        }
        fn observe(
            &mut self,
            obs: &[T],
            action: $action,
            reward: T,
            next_obs: &[T],
            terminated: bool,
            truncated: bool,
        ) -> Result<Option<T>> {
            Self::observe(self, obs, action, reward, next_obs, terminated, truncated)
        }
        fn end_episode(&mut self) -> Result<Option<T>> {
            Self::end_episode(self)
        }
        fn value(&mut self, obs: &[T]) -> Result<Option<T>> {
            Self::value(self, obs)
        }
        fn params(&self) -> &[T] {
            Self::params(self)
        }
        fn set_params(&mut self, params: &[T]) -> Result<()> {
            Self::set_params(self, params)
        }
        fn observation_len(&self) -> usize {
            self.model().input_len()
        }
    };
}

impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize> OnPolicyAgent<T>
    for Reinforce<T, Q, P, OBS, CAP>
{
    forward_methods!(usize);
}

impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize> OnPolicyAgent<T>
    for A2c<T, Q, P, OBS, CAP>
{
    forward_methods!(usize);
}

impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize, H: PolicyHead<T>> OnPolicyAgent<T>
    for Ppo<T, Q, P, OBS, CAP, H>
{
    forward_methods!(H::Action);
}

/// Runs one episode of `agent` on `env` (reset with `seed` if given) until it terminates or truncates:
/// sampled actions and learning when `train`, greedy actions without learning otherwise. `OBS` bounds the
/// observation length.
pub fn run_episode<T, A, E, const OBS: usize>(
    agent: &mut A,
    env: &mut E,
    seed: Option<u64>,
    train: bool,
) -> Result<EpisodeStats>
where
    T: Real,
    A: OnPolicyAgent<T, Action = usize> + ?Sized,
    E: Environment<T> + ?Sized,
{
    let d = env.observation_len();
    if d != agent.observation_len() {
        return Err(Error::LengthMismatch { got: d, expected: agent.observation_len() });
    }
    if d > OBS {
        return Err(Error::CapacityExceeded { capacity: OBS });
    }
    let mut obs = [T::zero(); OBS];
    let mut next = [T::zero(); OBS];
    env.reset(seed, &mut obs[..d])?;
    let mut stats = EpisodeStats::default();
    let mut loss_sum = 0.0;
    let mut note = |loss: Option<T>, stats: &mut EpisodeStats| {
        if let Some(l) = loss {
            stats.updates += 1;
            loss_sum += l.as_f64();
        }
    };
    loop {
        let a = if train { agent.act(&obs[..d])? } else { agent.greedy(&obs[..d])? };
        let step = env.step(a, &mut next[..d])?;
        stats.episode_return += step.reward.as_f64();
        stats.steps += 1;
        if train {
            note(agent.observe(&obs[..d], a, step.reward, &next[..d], step.terminated, step.truncated)?, &mut stats);
        }
        obs = next;
        if step.terminated || step.truncated {
            stats.terminated = step.terminated;
            break;
        }
    }
    if train {
        note(agent.end_episode()?, &mut stats);
    }
    if stats.updates > 0 {
        stats.mean_loss = loss_sum / stats.updates as f64;
    }
    Ok(stats)
}
