//! Advantage actor-critic as seed 002 trains it: Monte-Carlo returns over whole episodes, advantage
//! `A_t = G_t − V(s_t)`, one update per episode (or per `episodes_per_update`).
//!
//! The model's outputs `0..A` are the action preferences (π = softmax(β·z)) and output `A` is V(s). The loss,
//! averaged over the steps of the update, is `actor·(−log π(a_t|s_t)·A_t) + critic·(G_t − V(s_t))² −
//! entropy·H(π(·|s_t))`; the advantage uses the value recorded at act time, a constant of the loss. Gradient
//! norm clipping is Adam's `clip_norm`.

use crate::error::{Error, Result};
use crate::learn::adam::{Adam, AdamConfig};
use crate::learn::categorical::Categorical;
use crate::learn::pg_loss::LossSpec;
use crate::learn::policy_agent::PolicyAgent;
use crate::learn::state::{Resumable, StateVisitor};
use crate::model::Model;
use crate::sim::rng::DefaultRng;
use crate::Real;

/// Every A2C hyperparameter.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct A2cConfig {
    /// Discount γ.
    pub gamma: f64,
    /// Episodes per update.
    pub episodes_per_update: usize,
    /// Normalise the update's returns to mean 0, standard deviation 1 before the advantages (seed 002 §2.4,
    /// Keras's actor-critic example); the critic then learns normalised returns.
    pub normalise_returns: bool,
    /// Weight of the actor loss.
    pub actor_weight: f64,
    /// Weight of the critic loss.
    pub critic_weight: f64,
    /// Entropy bonus coefficient.
    pub entropy: f64,
    /// The policy's inverse temperature β.
    pub beta: f64,
    /// The optimiser; `clip_norm` is the gradient-norm clipping.
    pub adam: AdamConfig,
}

impl A2cConfig {
    /// Seed 002's classical agent: lr 0.01, γ 0.99, entropy 0.01, gradient norm 0.75, loss weights 1.0 (actor)
    /// and 0.75 (critic), one episode per update, normalised returns, Keras's Adam.
    pub const SEED002_CLASSICAL: A2cConfig = A2cConfig {
        gamma: 0.99,
        episodes_per_update: 1,
        normalise_returns: true,
        actor_weight: 1.0,
        critic_weight: 0.75,
        entropy: 0.01,
        beta: 1.0,
        adam: AdamConfig {
            learning_rates: [0.01; 4],
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-7,
            amsgrad: false,
            clip_norm: Some(0.75),
        },
    };

    /// Seed 002's hybrid quantum agent: lr 0.006, no entropy bonus, the rest as the classical one.
    pub const SEED002_QUANTUM: A2cConfig = A2cConfig {
        entropy: 0.0,
        adam: AdamConfig { learning_rates: [0.006; 4], ..A2cConfig::SEED002_CLASSICAL.adam },
        ..A2cConfig::SEED002_CLASSICAL
    };

    /// Checks every value's range.
    pub fn validate(&self) -> Result<()> {
        crate::error::check_probability("gamma", self.gamma, 1.0)?;
        if self.episodes_per_update == 0 {
            return Err(Error::InvalidHyperparameter { name: "episodes_per_update", value: 0.0, allowed: ">= 1" });
        }
        for (name, value) in
            [("actor_weight", self.actor_weight), ("critic_weight", self.critic_weight), ("entropy", self.entropy)]
        {
            if !value.is_finite() || value < 0.0 {
                return Err(Error::InvalidHyperparameter { name, value, allowed: "finite and >= 0" });
            }
        }
        if !self.beta.is_finite() {
            return Err(Error::InvalidHyperparameter { name: "beta", value: self.beta, allowed: "finite" });
        }
        self.adam.validate()
    }
}

impl Default for A2cConfig {
    fn default() -> Self {
        A2cConfig::SEED002_CLASSICAL
    }
}

/// An A2C agent over the actor-critic model `Q` (outputs: `A` preferences, then V) with up to `P` parameters,
/// observations of up to `OBS` values and room for `CAP` steps per update.
pub struct A2c<T: Real, Q, const P: usize, const OBS: usize, const CAP: usize> {
    agent: PolicyAgent<T, Q, P, OBS, CAP>,
    config: A2cConfig,
}

impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize> A2c<T, Q, P, OBS, CAP> {
    /// An agent with freshly initialised parameters from `seed`; the model needs at least two outputs.
    pub fn new(model: Q, config: A2cConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        let agent = PolicyAgent::new(model, Categorical::new(config.beta)?, true, config.adam, seed)?;
        Ok(A2c { agent, config })
    }

    /// A sampled action; its value estimate is remembered for the `observe` that follows.
    pub fn act(&mut self, obs: &[T]) -> Result<usize> {
        self.agent.act(obs)
    }

    /// The most probable action.
    pub fn greedy(&mut self, obs: &[T]) -> Result<usize> {
        self.agent.greedy(obs)
    }

    /// Records a step (a truncation bootstraps its return from V(next_obs)); never updates, so `Ok(None)`. An
    /// episode longer than the room left is [`Error::CapacityExceeded`].
    pub fn observe(
        &mut self,
        obs: &[T],
        action: usize,
        reward: T,
        next_obs: &[T],
        terminated: bool,
        truncated: bool,
    ) -> Result<Option<T>> {
        self.agent.record(obs, action, reward, next_obs, terminated, truncated)?;
        Ok(None)
    }

    /// Ends an episode; every `episodes_per_update` episodes (or when the rollout is full) updates and returns
    /// the loss.
    pub fn end_episode(&mut self) -> Result<Option<T>> {
        self.agent.finish_episode()?;
        if self.agent.rollout_episodes >= self.config.episodes_per_update || self.agent.rollout.is_full() {
            return self.update().map(Some);
        }
        Ok(None)
    }

    /// Returns (critic targets) and advantages `G − V_act`.
    fn prepare(&mut self) -> Result<()> {
        self.agent.monte_carlo_targets(T::of(self.config.gamma), self.config.normalise_returns)?;
        self.agent.identity_order();
        Ok(())
    }

    fn spec(&self) -> LossSpec<T> {
        LossSpec {
            actor: T::of(self.config.actor_weight),
            critic: T::of(self.config.critic_weight),
            entropy: T::of(self.config.entropy),
            clip: None,
            value_clip: None,
            scale: T::one() / T::of(self.agent.rollout.len().max(1) as f64),
        }
    }

    /// The loss over the current rollout and its gradient with respect to the parameters (into `grad`,
    /// `param_len()` values), without changing the parameters.
    pub fn loss_and_grad(&mut self, grad: &mut [T]) -> Result<T> {
        self.prepare()?;
        let spec = self.spec();
        let len = self.agent.rollout.len();
        let loss = self.agent.accumulate(0, len, &spec)?;
        self.agent.copy_grad(grad)?;
        Ok(loss)
    }

    /// One gradient step on the rollout, then clears it (called mid-episode, the last step bootstraps from the
    /// critic where there is one). Returns the loss.
    pub fn update(&mut self) -> Result<T> {
        let len = self.agent.rollout.len();
        let result = self.agent.cut_rollout().and_then(|()| self.prepare()).and_then(|()| {
            let spec = self.spec();
            let loss = self.agent.accumulate(0, len, &spec)?;
            self.agent.step().map(|()| loss)
        });
        self.agent.clear_rollout();
        result
    }

    /// π(·|obs) into `out`.
    pub fn probabilities(&mut self, obs: &[T], out: &mut [T]) -> Result<()> {
        self.agent.probabilities(obs, out)
    }
    /// The critic's V(obs) (always `Some`).
    pub fn value(&mut self, obs: &[T]) -> Result<Option<T>> {
        self.agent.value(obs)
    }
    /// The parameters.
    pub fn params(&self) -> &[T] {
        self.agent.params()
    }
    /// Replaces the parameters.
    pub fn set_params(&mut self, params: &[T]) -> Result<()> {
        self.agent.set_params(params)
    }
    /// The actor-critic model.
    pub fn model(&self) -> &Q {
        &self.agent.model
    }
    /// The model, mutably (noise, estimator).
    pub fn model_mut(&mut self) -> &mut Q {
        &mut self.agent.model
    }
    /// The hyperparameters.
    pub fn config(&self) -> &A2cConfig {
        &self.config
    }
    /// Environment steps observed.
    pub fn steps(&self) -> u64 {
        self.agent.steps
    }
    /// Episodes ended.
    pub fn episodes(&self) -> u64 {
        self.agent.episodes
    }
    /// The optimiser state.
    pub fn optimizer(&self) -> &Adam<T, P> {
        &self.agent.adam
    }
    /// The agent's random stream.
    pub fn rng(&self) -> &DefaultRng {
        &self.agent.rng
    }
    /// The steps of the update being collected.
    pub fn rollout(&self) -> &crate::learn::rollout::Rollout<T, OBS, CAP> {
        &self.agent.rollout
    }
}

/// The shared policy-agent state (the configuration is rebuilt, not saved).
impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize> Resumable for A2c<T, Q, P, OBS, CAP> {
    fn visit_state(&mut self, v: &mut dyn StateVisitor) -> Result<()> {
        self.agent.visit_state(v)
    }
}
