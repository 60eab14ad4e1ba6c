//! The [`Agent`] trait: what the runner asks of any learning algorithm, at an f64 boundary.
//!
//! An episode is `act → env.step → observe` until the episode ends, then `end_episode`. Each algorithm owns
//! its update schedule, so the trait has no separate `update`: DQN learns inside `observe` every
//! `train_every` steps, PPO would learn inside `observe` once its rollout is full, REINFORCE inside
//! `end_episode` from the finished episode. Whatever is only one algorithm's (DQN's ε) is reported through
//! [`Agent::stats`] rather than a method of its own.

use super::Algo;
use crate::bail;
use crate::envs::{Action, AnyEnv};
use crate::error::Result;
use crate::spec::NoiseSpec;
use decohere_core::{Environment, EpisodeStats, Estimator, StateVisitor};
use std::collections::BTreeMap;

/// How [`Agent::act`] chooses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// While training: explore (ε-greedy) or sample from the policy.
    Train,
    /// While evaluating: the best action (greedy, or the policy's mode), without learning.
    Greedy,
    /// While evaluating: an action drawn from the policy, without learning (seed 002's evaluation); a
    /// value-based agent acts greedily. The draws advance the agent's training stream.
    Sample,
}

/// One environment step as an algorithm learns from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition<'a> {
    /// Observation the action was chosen on.
    pub obs: &'a [f64],
    /// The action taken.
    pub action: &'a Action,
    /// The reward it earned.
    pub reward: f64,
    /// The observation after it.
    pub next_obs: &'a [f64],
    /// The episode reached a terminal state (no bootstrapping from `next_obs`).
    pub terminated: bool,
    /// The episode was cut by a time limit (bootstrapping continues; on-policy returns are cut here).
    pub truncated: bool,
}

impl Transition<'_> {
    /// The action's index, for a discrete-action algorithm (a continuous action is refused).
    pub fn index(&self) -> Result<usize> {
        match self.action.index() {
            Some(a) => Ok(a),
            None => bail!("a continuous action {} was passed to a discrete-action agent", self.action),
        }
    }
}

/// Algorithm-specific numbers after an episode, by name (DQN: `epsilon`), for curves and progress bars.
pub type AlgoStats = Vec<(&'static str, f64)>;

/// What a checkpoint keeps of an algorithm beyond the model's parameters (named arrays, e.g. a PPO critic's
/// weights); empty for DQN, whose target network is the online one again on restore.
pub type AlgoState = BTreeMap<String, Vec<f64>>;

/// A learning algorithm over some model, size and precision, with f64 at its boundary; object-safe so the
/// runner holds a `Box<dyn Agent>` whatever was compiled below it.
pub trait Agent: Send {
    /// Which algorithm this is.
    fn algo(&self) -> Algo;

    /// Chooses an action for `obs`: an index for a discrete policy, a point of the environment's box for a
    /// continuous one.
    fn act(&mut self, obs: &[f64], mode: Mode) -> Result<Action>;

    /// Records one training transition and learns if the algorithm's schedule says so now; the loss of the
    /// update it made, if any.
    fn observe(&mut self, transition: &Transition<'_>) -> Result<Option<f64>>;

    /// Closes a training episode (exploration decay, episodic updates); the loss of an update it made.
    fn end_episode(&mut self) -> Result<Option<f64>>;

    /// One training episode. The default is [`run_episode`] on the methods above; an algorithm whose core
    /// has its own loop may run that instead, as long as the numbers are the same.
    fn train_episode(&mut self, env: &mut AnyEnv) -> Result<EpisodeStats> {
        run_episode(self, env, Mode::Train)
    }

    /// One greedy episode without learning.
    fn eval_episode(&mut self, env: &mut AnyEnv) -> Result<EpisodeStats> {
        run_episode(self, env, Mode::Greedy)
    }

    /// Algorithm-specific numbers (DQN: the current ε).
    fn stats(&self) -> AlgoStats;

    /// The model's answer for `obs`: Q-values for a value-based algorithm, π(·|obs) for a discrete policy, the
    /// mean action (in the environment's units) for a continuous one.
    fn outputs(&mut self, obs: &[f64]) -> Result<Vec<f64>>;

    /// A continuous policy's log standard deviations (in the environment's units); `None` for any other.
    fn log_std(&self) -> Option<Vec<f64>> {
        None
    }

    /// The critic's V(obs), where the algorithm has one.
    fn value(&mut self, _obs: &[f64]) -> Result<Option<f64>> {
        Ok(None)
    }

    /// `⟨O_a⟩` of a quantum model (`None` for a classical one).
    fn expectations(&mut self, obs: &[f64]) -> Result<Option<Vec<f64>>>;

    /// The model's parameters, in the core's flat layout.
    fn params(&self) -> Vec<f64>;

    /// Loads the model's parameters (and whatever copies the algorithm keeps of them, e.g. a target network).
    fn set_params(&mut self, params: &[f64]) -> Result<()>;

    /// What a checkpoint must keep besides [`params`](Self::params).
    fn algo_state(&self) -> AlgoState {
        AlgoState::new()
    }

    /// Restores [`algo_state`](Self::algo_state); an algorithm without extra state refuses a non-empty one.
    fn set_algo_state(&mut self, state: &AlgoState) -> Result<()> {
        if let Some(name) = state.keys().next() {
            bail!("checkpoint algo_state has '{name}', which {} does not keep", self.algo());
        }
        Ok(())
    }

    /// Walks everything a continued run reads again (parameters, target network, optimiser moments, replay or
    /// rollout, random streams, counters, ε), in a fixed order: [`crate::resume`] saves and restores it.
    fn visit_state(&mut self, v: &mut dyn StateVisitor) -> Result<()>;

    /// Changes the noise a quantum model evaluates under (no effect on a classical one).
    fn set_noise(&mut self, noise: &NoiseSpec) -> Result<()>;

    /// Changes a quantum model's estimator (no effect on a classical one).
    fn set_estimator(&mut self, estimator: Estimator) -> Result<()>;

    /// Environment steps trained on.
    fn steps(&self) -> u64;

    /// Number of trainable parameters.
    fn param_len(&self) -> usize;
}

/// One episode on `env` from its next reset: `act`, step, `observe` (when training) until it terminates or
/// truncates, then `end_episode` (when training). Returns, lengths and losses as the core's loop counts them.
pub fn run_episode<A: Agent + ?Sized>(agent: &mut A, env: &mut AnyEnv, mode: Mode) -> Result<EpisodeStats> {
    let d = env.observation_len();
    let (mut obs, mut next) = (vec![0.0_f64; d], vec![0.0_f64; d]);
    Environment::<f64>::reset(env, None, &mut obs).map_err(decohere_core::Error::from)?;
    let mut stats = EpisodeStats::default();
    let mut loss_sum = 0.0;
    let mut count = |loss: Option<f64>, stats: &mut EpisodeStats| {
        if let Some(l) = loss {
            stats.updates += 1;
            loss_sum += l;
        }
    };
    loop {
        let action = agent.act(&obs, mode)?;
        let step = env.step_action(&action, &mut next)?.map_err(decohere_core::Error::from)?;
        stats.episode_return += step.reward;
        stats.steps += 1;
        if mode == Mode::Train {
            let t = Transition {
                obs: &obs,
                action: &action,
                reward: step.reward,
                next_obs: &next,
                terminated: step.terminated,
                truncated: step.truncated,
            };
            count(agent.observe(&t)?, &mut stats);
        }
        std::mem::swap(&mut obs, &mut next);
        if step.terminated || step.truncated {
            stats.terminated = step.terminated;
            break;
        }
    }
    if mode == Mode::Train {
        count(agent.end_episode()?, &mut stats);
    }
    if stats.updates > 0 {
        stats.mean_loss = loss_sum / stats.updates as f64;
    }
    Ok(stats)
}
