//! Proximal policy optimisation (Schulman et al. 2017) with a categorical policy, read like CleanRL's `ppo.py`:
//! collect a rollout (a fixed number of steps across episode boundaries, or whole episodes), GAE(λ), then
//! `epochs` passes over shuffled minibatches of the clipped surrogate, the (optionally clipped) value loss and
//! an entropy bonus, each minibatch one Adam step with gradient-norm clipping.
//!
//! The agent is generic over the policy head: with the default categorical one the model's outputs `0..A` are
//! the action preferences (π = softmax(β·z)); with [`crate::learn::head::GaussianHead`] they are the mean of a
//! diagonal Gaussian whose log-stds the agent trains with the model (continuous actions, seed 004). Output `A`
//! is V(s). The behaviour log-probabilities and values are the ones `act` computed.

use crate::error::{Error, Result};
use crate::learn::adam::{Adam, AdamConfig};
use crate::learn::categorical::Categorical;
use crate::learn::head::{GaussianHead, PolicyHead};
use crate::learn::pg_loss::LossSpec;
use crate::learn::policy_agent::PolicyAgent;
use crate::learn::returns::{gae, normalise};
use crate::learn::state::{Resumable, StateVisitor};
use crate::model::Model;
use crate::sim::rng::DefaultRng;
use crate::Real;

/// When a rollout is complete.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Horizon {
    /// After this many steps, across episode boundaries (CleanRL's `num_steps`); a cut episode bootstraps.
    Steps(usize),
    /// After this many whole episodes (seed 002: one); a rollout that fills up first is cut and bootstraps.
    Episodes(usize),
}

/// Every PPO hyperparameter.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct PpoConfig {
    /// Discount γ.
    pub gamma: f64,
    /// GAE λ (1: Monte-Carlo advantages `G − V`).
    pub gae_lambda: f64,
    /// Rollout length.
    pub horizon: Horizon,
    /// Passes over each rollout.
    pub epochs: usize,
    /// Minibatches per pass (of `ceil(len / minibatches)` steps; the last may be shorter).
    pub minibatches: usize,
    /// The surrogate's clip ε.
    pub clip: f64,
    /// The value loss's clip around the act-time value (`None`: plain squared error).
    pub value_clip: Option<f64>,
    /// Normalise the rollout's advantages to mean 0, standard deviation 1 (over the whole rollout).
    pub normalise_advantages: bool,
    /// Keras-style targets (seed 002, as its A2C): the critic learns the rollout's discounted returns
    /// normalised to mean 0, standard deviation 1, and the advantage is that target minus V. It keeps the
    /// value loss on the scale of the surrogate: on raw returns (≈ 100 on the centred CartPole) the value
    /// gradient fills the clipped gradient norm and the policy barely moves. Needs `gae_lambda = 1` (GAE mixes
    /// V into the targets, which would then be on two scales). Meant for whole-episode rollouts: where an
    /// episode is cut or truncated, its return bootstraps from V, already on the normalised scale (as A2C's).
    pub normalise_returns: bool,
    /// Weight of the surrogate.
    pub actor_weight: f64,
    /// Weight of the value loss `(V − R)²` (CleanRL's `0.5·vf_coef`).
    pub critic_weight: f64,
    /// Entropy bonus coefficient.
    pub entropy: f64,
    /// The policy's inverse temperature β (the softmax head of discrete actions).
    pub beta: f64,
    /// The initial log standard deviation of every action dimension (the Gaussian head of continuous actions,
    /// [`Ppo::gaussian`]; CleanRL: 0).
    pub log_std_init: f64,
    /// The optimiser; `clip_norm` is the gradient-norm clipping.
    pub adam: AdamConfig,
}

impl PpoConfig {
    /// CleanRL's `ppo.py` defaults: γ 0.99, GAE λ 0.95, 128 steps, 4 epochs of 4 minibatches, ε 0.2, value clip
    /// 0.2, normalised advantages, entropy 0.01, value weight 0.25 (= 0.5·vf_coef 0.5), lr 2.5e-4, Adam ε 1e-5,
    /// gradient norm 0.5.
    pub const CLEANRL: PpoConfig = PpoConfig {
        gamma: 0.99,
        gae_lambda: 0.95,
        horizon: Horizon::Steps(128),
        epochs: 4,
        minibatches: 4,
        clip: 0.2,
        value_clip: Some(0.2),
        normalise_advantages: true,
        normalise_returns: false,
        actor_weight: 1.0,
        critic_weight: 0.25,
        entropy: 0.01,
        beta: 1.0,
        log_std_init: 0.0,
        adam: AdamConfig {
            learning_rates: [2.5e-4; 4],
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-5,
            amsgrad: false,
            clip_norm: Some(0.5),
        },
    };

    /// Seed 002's classical agent: one whole episode per update, Monte-Carlo advantages (λ = 1) against
    /// normalised returns as its A2C, lr 0.01, γ 0.99, entropy 0.001, gradient norm 0.5, ε 0.2, 5 epochs over
    /// the whole episode, loss weights 1.0 / 1.0, Keras's Adam. (The paper does not say whether it normalises;
    /// without it the value loss swamps the clipped gradient: HQC seeds 0 and 1 stay below 60 steps in 2000
    /// episodes.)
    pub const SEED002_CLASSICAL: PpoConfig = PpoConfig {
        gamma: 0.99,
        gae_lambda: 1.0,
        horizon: Horizon::Episodes(1),
        epochs: 5,
        minibatches: 1,
        clip: 0.2,
        value_clip: None,
        normalise_advantages: false,
        normalise_returns: true,
        actor_weight: 1.0,
        critic_weight: 1.0,
        entropy: 0.001,
        beta: 1.0,
        log_std_init: 0.0,
        adam: AdamConfig {
            learning_rates: [0.01; 4],
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-7,
            amsgrad: false,
            clip_norm: Some(0.5),
        },
    };

    /// Seed 002's hybrid quantum agent: lr 0.005, no entropy bonus, 3 epochs, loss weights 1.0 / 0.9.
    pub const SEED002_QUANTUM: PpoConfig = PpoConfig {
        entropy: 0.0,
        epochs: 3,
        critic_weight: 0.9,
        adam: AdamConfig { learning_rates: [0.005; 4], ..PpoConfig::SEED002_CLASSICAL.adam },
        ..PpoConfig::SEED002_CLASSICAL
    };

    /// CleanRL's `ppo_continuous_action.py` (2048 steps, 10 epochs of 32 minibatches, no entropy bonus, value
    /// clip 0.2, value weight 0.25, gradient norm 0.5, log-std 0) with seed 004's lr 0.001, γ 0.9, ε 0.2 and GAE
    /// λ 0.95.
    pub const SEED004_CONTINUOUS: PpoConfig = PpoConfig {
        gamma: 0.9,
        gae_lambda: 0.95,
        horizon: Horizon::Steps(2048),
        epochs: 10,
        minibatches: 32,
        entropy: 0.0,
        adam: AdamConfig { learning_rates: [1e-3; 4], ..PpoConfig::CLEANRL.adam },
        ..PpoConfig::CLEANRL
    };

    /// Checks every value's range (the rollout capacity is checked by [`Ppo::new`]).
    pub fn validate(&self) -> Result<()> {
        let bad = |name, value, allowed| Err(Error::InvalidHyperparameter { name, value, allowed });
        crate::error::check_probability("gamma", self.gamma, 1.0)?;
        crate::error::check_probability("gae_lambda", self.gae_lambda, 1.0)?;
        match self.horizon {
            Horizon::Steps(0) => return bad("n_steps", 0.0, ">= 1"),
            Horizon::Episodes(0) => return bad("episodes_per_rollout", 0.0, ">= 1"),
            Horizon::Steps(n) if n < self.minibatches => {
                return bad("minibatches", self.minibatches as f64, "<= n_steps")
            }
            _ => {}
        }
        if self.normalise_returns && self.gae_lambda != 1.0 {
            return bad("gae_lambda", self.gae_lambda, "1 when returns are normalised");
        }
        if self.epochs == 0 {
            return bad("epochs", 0.0, ">= 1");
        }
        if self.minibatches == 0 {
            return bad("minibatches", 0.0, ">= 1");
        }
        if !(self.clip.is_finite() && self.clip > 0.0) {
            return bad("clip", self.clip, "finite and > 0");
        }
        if let Some(c) = self.value_clip {
            if !(c.is_finite() && c > 0.0) {
                return bad("value_clip", c, "finite and > 0");
            }
        }
        for (name, value) in
            [("actor_weight", self.actor_weight), ("critic_weight", self.critic_weight), ("entropy", self.entropy)]
        {
            if !value.is_finite() || value < 0.0 {
                return bad(name, value, "finite and >= 0");
            }
        }
        if !self.beta.is_finite() {
            return bad("beta", self.beta, "finite");
        }
        if !self.log_std_init.is_finite() {
            return bad("log_std_init", self.log_std_init, "finite");
        }
        self.adam.validate()
    }
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig::CLEANRL
    }
}

/// A PPO agent over the actor-critic model `Q` (outputs: `A` policy outputs, then V) and policy head `H` with
/// up to `P` parameters (the model's, then the head's), observations of up to `OBS` values and a rollout of up
/// to `CAP` steps.
pub struct Ppo<T: Real, Q, const P: usize, const OBS: usize, const CAP: usize, H: PolicyHead<T> = Categorical<T>> {
    agent: PolicyAgent<T, Q, P, OBS, CAP, H>,
    config: PpoConfig,
}

impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize> Ppo<T, Q, P, OBS, CAP> {
    /// A discrete-action agent (softmax head with the config's β) with freshly initialised parameters from
    /// `seed`. A horizon of more steps than `CAP` is refused.
    pub fn new(model: Q, config: PpoConfig, seed: u64) -> Result<Self> {
        Self::with_head(model, Categorical::new(config.beta)?, config, seed)
    }

    /// π(·|obs) into `out`.
    pub fn probabilities(&mut self, obs: &[T], out: &mut [T]) -> Result<()> {
        self.agent.probabilities(obs, out)
    }
}

impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize> Ppo<T, Q, P, OBS, CAP, GaussianHead> {
    /// A continuous-action agent: a diagonal Gaussian over the model's first `dim` outputs with log-stds
    /// starting at the config's `log_std_init`.
    pub fn gaussian(model: Q, dim: usize, config: PpoConfig, seed: u64) -> Result<Self> {
        Self::with_head(model, GaussianHead::new(dim, config.log_std_init)?, config, seed)
    }

    /// The Gaussian's log standard deviations (the head's parameters).
    pub fn log_std(&self) -> &[T] {
        &self.params()[self.agent.n..self.agent.m]
    }
}

impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize, H: PolicyHead<T>>
    Ppo<T, Q, P, OBS, CAP, H>
{
    /// An agent with the policy head `head` (`GaussianHead` for continuous actions; its `beta` is unused) and
    /// freshly initialised parameters from `seed`.
    pub fn with_head(model: Q, head: H, config: PpoConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        if let Horizon::Steps(n) = config.horizon {
            if n > CAP {
                return Err(Error::InvalidHyperparameter {
                    name: "n_steps",
                    value: n as f64,
                    allowed: "at most the rollout capacity CAP",
                });
            }
        }
        let agent = PolicyAgent::new(model, head, true, config.adam, seed)?;
        Ok(Ppo { agent, config })
    }

    /// A sampled action; its log-probability and value are remembered for the `observe` that follows.
    pub fn act(&mut self, obs: &[T]) -> Result<H::Action> {
        self.agent.act(obs)
    }

    /// The most probable action.
    pub fn greedy(&mut self, obs: &[T]) -> Result<H::Action> {
        self.agent.greedy(obs)
    }

    /// Records a step; when the rollout is complete (its step count, or full before its episodes are) updates
    /// and returns the mean minibatch loss.
    pub fn observe(
        &mut self,
        obs: &[T],
        action: H::Action,
        reward: T,
        next_obs: &[T],
        terminated: bool,
        truncated: bool,
    ) -> Result<Option<T>> {
        self.agent.record(obs, action, reward, next_obs, terminated, truncated)?;
        let complete = match self.config.horizon {
            Horizon::Steps(n) => self.agent.rollout.len() >= n,
            Horizon::Episodes(_) => self.agent.rollout.is_full(),
        };
        if complete {
            return self.update().map(Some);
        }
        Ok(None)
    }

    /// Ends an episode; with an episode horizon, updates after the configured number of episodes.
    pub fn end_episode(&mut self) -> Result<Option<T>> {
        self.agent.finish_episode()?;
        if let Horizon::Episodes(k) = self.config.horizon {
            if self.agent.rollout_episodes >= k {
                return self.update().map(Some);
            }
        }
        Ok(None)
    }

    /// GAE advantages (normalised if configured) and λ-returns of the rollout, from the act-time values; or,
    /// with normalised returns, those returns and `G − V`.
    pub fn prepare(&mut self) -> Result<()> {
        if self.config.normalise_returns {
            self.agent.monte_carlo_targets(T::of(self.config.gamma), true)?;
        } else {
            let a = &mut self.agent;
            let r = &a.rollout;
            let len = r.len();
            gae(
                r.rewards(),
                r.values(),
                r.terminated(),
                r.truncated(),
                r.bootstrap(),
                T::of(self.config.gamma),
                T::of(self.config.gae_lambda),
                &mut a.adv[..len],
                &mut a.ret[..len],
            )?;
        }
        if self.config.normalise_advantages {
            let len = self.agent.rollout.len();
            normalise(&mut self.agent.adv[..len], T::of(crate::learn::reinforce::NORMALISE_EPS));
        }
        Ok(())
    }

    fn spec(&self, samples: usize) -> LossSpec<T> {
        LossSpec {
            actor: T::of(self.config.actor_weight),
            critic: T::of(self.config.critic_weight),
            entropy: T::of(self.config.entropy),
            clip: Some(T::of(self.config.clip)),
            value_clip: self.config.value_clip.map(T::of),
            scale: T::one() / T::of(samples.max(1) as f64),
        }
    }

    /// The loss over the whole rollout (one minibatch, in order) with the advantages of the last
    /// [`Ppo::prepare`], and its gradient with respect to the parameters (into `grad`), without changing them.
    pub fn loss_and_grad(&mut self, grad: &mut [T]) -> Result<T> {
        let len = self.agent.rollout.len();
        self.agent.identity_order();
        let spec = self.spec(len);
        let loss = self.agent.accumulate(0, len, &spec)?;
        self.agent.copy_grad(grad)?;
        Ok(loss)
    }

    /// `epochs` passes of shuffled minibatches over the rollout, one Adam step each; then clears it. Returns
    /// the mean minibatch loss. A rollout that stops mid-episode bootstraps from V of the last next observation.
    pub fn update(&mut self) -> Result<T> {
        let result = self.agent.cut_rollout().and_then(|()| self.optimise());
        self.agent.clear_rollout();
        result
    }

    fn optimise(&mut self) -> Result<T> {
        let len = self.agent.rollout.len();
        if len == 0 {
            return Ok(T::zero());
        }
        self.prepare()?;
        let size = len.div_ceil(self.config.minibatches);
        let mut total = T::zero();
        let mut count = 0usize;
        for _ in 0..self.config.epochs {
            self.agent.shuffle_order();
            for start in (0..len).step_by(size) {
                let end = (start + size).min(len);
                let spec = self.spec(end - start);
                total = total + self.agent.accumulate(start, end, &spec)?;
                self.agent.step()?;
                count += 1;
            }
        }
        Ok(total / T::of(count as f64))
    }

    /// The policy outputs for `obs` (the preferences, or the Gaussian mean) into `out`.
    pub fn policy_outputs(&mut self, obs: &[T], out: &mut [T]) -> Result<()> {
        self.agent.policy_outputs(obs, out)
    }
    /// The critic's V(obs) (always `Some`).
    pub fn value(&mut self, obs: &[T]) -> Result<Option<T>> {
        self.agent.value(obs)
    }
    /// The parameters: the model's, then the head's (a Gaussian head's log-stds).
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
    pub fn config(&self) -> &PpoConfig {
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
    /// The rollout being collected.
    pub fn rollout(&self) -> &crate::learn::rollout::Rollout<T, OBS, CAP, H::Action> {
        &self.agent.rollout
    }

    /// The advantages and value targets of the last [`Ppo::prepare`] (one per rollout step).
    pub fn targets(&self) -> (&[T], &[T]) {
        let len = self.agent.rollout.len();
        (&self.agent.adv[..len], &self.agent.ret[..len])
    }
}

/// The shared policy-agent state (the configuration is rebuilt, not saved).
impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize, H: PolicyHead<T>> Resumable
    for Ppo<T, Q, P, OBS, CAP, H>
{
    fn visit_state(&mut self, v: &mut dyn StateVisitor) -> Result<()> {
        self.agent.visit_state(v)
    }
}
