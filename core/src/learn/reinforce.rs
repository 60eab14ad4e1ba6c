//! REINFORCE (Williams 1992) over batches of whole episodes, as the TensorFlow Quantum tutorial trains its
//! softmax-PQC on CartPole and seed 002 trains its agents.
//!
//! The model's outputs are the action preferences z, π = softmax(β·z). Read `end_episode` and `update` top to
//! bottom for the whole algorithm: discounted returns per episode, optional normalisation and baseline, then
//! one Adam step on `−Σ_t log π(a_t|s_t)·G_t / episodes`.
//!
//! ```
//! use decohere_core::{Activation, Mlp, MlpShape, Reinforce, ReinforceConfig};
//!
//! // A two-armed bandit: arm 1 pays 1. One-step episodes, 5 per update.
//! let shape = MlpShape { inputs: 1, hidden: [4, 0], outputs: 2, activation: Activation::Tanh };
//! let mut config = ReinforceConfig::TFQ;
//! config.episodes_per_batch = 5;
//! let mut agent = Reinforce::<f64, _, 32, 1, 16>::new(Mlp::<f64, 4>::new(shape)?, config, 0)?;
//! for _ in 0..200 {
//!     let a = agent.act(&[1.0])?;
//!     agent.observe(&[1.0], a, a as f64, &[1.0], true, false)?;
//!     agent.end_episode()?; // every fifth call updates and returns Some(loss)
//! }
//! let mut pi = [0.0; 2];
//! agent.probabilities(&[1.0], &mut pi)?;
//! assert!(pi[1] > 0.9);
//! # Ok::<(), decohere_core::Error>(())
//! ```

use crate::error::{Error, Result};
use crate::learn::adam::{Adam, AdamConfig};
use crate::learn::categorical::Categorical;
use crate::learn::pg_loss::LossSpec;
use crate::learn::policy_agent::PolicyAgent;
use crate::learn::returns::{discounted_returns, mean, normalise};
use crate::learn::state::{Resumable, StateVisitor};
use crate::model::Model;
use crate::sim::rng::DefaultRng;
use crate::Real;

/// The guard of the return normalisation, the TensorFlow Quantum tutorial's `1e-8`.
pub const NORMALISE_EPS: f64 = 1e-8;

/// Every REINFORCE hyperparameter.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct ReinforceConfig {
    /// Discount γ.
    pub gamma: f64,
    /// Episodes per update.
    pub episodes_per_batch: usize,
    /// Normalise the batch's returns to mean 0, standard deviation 1 (`(G − mean)/(std + 1e-8)`).
    pub normalise_returns: bool,
    /// Subtract the batch's mean return from every return (the simplest baseline; after normalisation the mean
    /// is already 0, so it changes nothing there).
    pub baseline: bool,
    /// The policy's inverse temperature β.
    pub beta: f64,
    /// The optimiser (per-group learning rates in the model's group order).
    pub adam: AdamConfig,
}

impl ReinforceConfig {
    /// The TensorFlow Quantum tutorial: γ = 1, 10 episodes per batch, normalised returns, β = 1, Adam with
    /// AMSGrad at 0.1 (λ), 0.01 (θ), 0.1 (w).
    pub const TFQ: ReinforceConfig = ReinforceConfig {
        gamma: 1.0,
        episodes_per_batch: 10,
        normalise_returns: true,
        baseline: false,
        beta: 1.0,
        adam: AdamConfig {
            learning_rates: [0.1, 0.01, 0.1, 0.01],
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-7,
            amsgrad: true,
            clip_norm: None,
        },
    };

    /// Seed 002's classical agent: lr 0.01, γ 0.99, one episode per update, zero-mean normalised returns
    /// (its section 2.4), Keras's Adam.
    pub const SEED002_CLASSICAL: ReinforceConfig = ReinforceConfig {
        gamma: 0.99,
        episodes_per_batch: 1,
        normalise_returns: true,
        baseline: false,
        beta: 1.0,
        adam: AdamConfig {
            learning_rates: [0.01; 4],
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-7,
            amsgrad: false,
            clip_norm: None,
        },
    };

    /// Seed 002's hybrid quantum agent: as the classical one with lr 0.009.
    pub const SEED002_QUANTUM: ReinforceConfig = ReinforceConfig {
        adam: AdamConfig { learning_rates: [0.009; 4], ..ReinforceConfig::SEED002_CLASSICAL.adam },
        ..ReinforceConfig::SEED002_CLASSICAL
    };

    /// Checks every value's range.
    pub fn validate(&self) -> Result<()> {
        crate::error::check_probability("gamma", self.gamma, 1.0)?;
        if self.episodes_per_batch == 0 {
            return Err(Error::InvalidHyperparameter { name: "episodes_per_batch", value: 0.0, allowed: ">= 1" });
        }
        if !self.beta.is_finite() {
            return Err(Error::InvalidHyperparameter { name: "beta", value: self.beta, allowed: "finite" });
        }
        self.adam.validate()
    }
}

impl Default for ReinforceConfig {
    fn default() -> Self {
        ReinforceConfig::TFQ
    }
}

/// A REINFORCE agent over the policy model `Q` (outputs = action preferences) with up to `P` parameters,
/// observations of up to `OBS` values and room for `CAP` steps per batch.
pub struct Reinforce<T: Real, Q, const P: usize, const OBS: usize, const CAP: usize> {
    agent: PolicyAgent<T, Q, P, OBS, CAP>,
    config: ReinforceConfig,
}

impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize> Reinforce<T, Q, P, OBS, CAP> {
    /// An agent with freshly initialised parameters from `seed`.
    pub fn new(model: Q, config: ReinforceConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        let agent = PolicyAgent::new(model, Categorical::new(config.beta)?, false, config.adam, seed)?;
        Ok(Reinforce { agent, config })
    }

    /// A sampled action; remembered for the `observe` that follows.
    pub fn act(&mut self, obs: &[T]) -> Result<usize> {
        self.agent.act(obs)
    }

    /// The most probable action.
    pub fn greedy(&mut self, obs: &[T]) -> Result<usize> {
        self.agent.greedy(obs)
    }

    /// Records a step. Never updates (REINFORCE waits for whole episodes), so it returns `Ok(None)`; an episode
    /// longer than the room left in the rollout is [`Error::CapacityExceeded`].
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

    /// Ends an episode; when the batch holds `episodes_per_batch` episodes (or the rollout is full) runs the
    /// update and returns its loss.
    pub fn end_episode(&mut self) -> Result<Option<T>> {
        self.agent.finish_episode()?;
        if self.agent.rollout_episodes >= self.config.episodes_per_batch || self.agent.rollout.is_full() {
            return self.update().map(Some);
        }
        Ok(None)
    }

    /// The returns the loss weighs log π by: discounted per episode, then normalised and baselined as
    /// configured, into the agent's advantage slots.
    fn prepare(&mut self) -> Result<()> {
        let a = &mut self.agent;
        let len = a.rollout.len();
        let r = &a.rollout;
        // No critic: the bootstrap slots hold 0, so a truncated episode's future counts as 0.
        discounted_returns(
            r.rewards(),
            r.terminated(),
            r.truncated(),
            r.bootstrap(),
            T::of(self.config.gamma),
            &mut a.adv[..len],
        )?;
        if self.config.normalise_returns {
            normalise(&mut a.adv[..len], T::of(NORMALISE_EPS));
        }
        if self.config.baseline {
            let b = mean(&a.adv[..len]);
            a.adv[..len].iter_mut().for_each(|g| *g = *g - b);
        }
        a.identity_order();
        Ok(())
    }

    fn spec(&self) -> LossSpec<T> {
        let episodes = self.agent.rollout.episodes().max(1);
        LossSpec {
            actor: T::one(),
            critic: T::zero(),
            entropy: T::zero(),
            clip: None,
            value_clip: None,
            scale: T::one() / T::of(episodes as f64),
        }
    }

    /// The loss `−Σ log π(a_t|s_t)·G_t / episodes` over the current rollout and its gradient with respect to
    /// the parameters (written into `grad`, `param_len()` values), without changing the agent's parameters.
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
        // A failed update still starts a fresh batch: the old one can never succeed.
        self.agent.clear_rollout();
        result
    }

    /// π(·|obs) into `out`.
    pub fn probabilities(&mut self, obs: &[T], out: &mut [T]) -> Result<()> {
        self.agent.probabilities(obs, out)
    }
    /// `None`: REINFORCE has no critic (the method is here so every policy-gradient agent answers it).
    pub fn value(&mut self, obs: &[T]) -> Result<Option<T>> {
        crate::model::check_observation(obs, self.agent.model.input_len())?;
        Ok(None)
    }
    /// The parameters.
    pub fn params(&self) -> &[T] {
        self.agent.params()
    }
    /// Replaces the parameters.
    pub fn set_params(&mut self, params: &[T]) -> Result<()> {
        self.agent.set_params(params)
    }
    /// The policy model.
    pub fn model(&self) -> &Q {
        &self.agent.model
    }
    /// The policy model, mutably (noise, estimator).
    pub fn model_mut(&mut self) -> &mut Q {
        &mut self.agent.model
    }
    /// The hyperparameters.
    pub fn config(&self) -> &ReinforceConfig {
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
    /// The steps of the batch being collected.
    pub fn rollout(&self) -> &crate::learn::rollout::Rollout<T, OBS, CAP> {
        &self.agent.rollout
    }
}

/// The shared policy-agent state (the configuration is rebuilt, not saved).
impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize> Resumable
    for Reinforce<T, Q, P, OBS, CAP>
{
    fn visit_state(&mut self, v: &mut dyn StateVisitor) -> Result<()> {
        self.agent.visit_state(v)
    }
}
