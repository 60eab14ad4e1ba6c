//! PPO behind the [`Agent`] trait: its hyperparameters' checks and flags, and its build over any model with
//! one output more than actions (the critic's V): a softmax policy for discrete actions, a Gaussian one (the
//! mean from the model, trained state-independent log-stds) for continuous actions.

use super::flags::set;
use super::policy::{PolicyAgent, ROLLOUT_CAPACITY};
use super::{Agent, Algo, AlgoFamily, AlgoFlags};
use crate::bail;
use crate::envs::ActionSpace;
use crate::error::{CliError, Result};
use crate::model::DynModel;
use decohere_core::{GaussianHead, Horizon, Ppo, PpoConfig, Real};

/// PPO's own flags (besides the shared optimiser and discount ones).
const OWN_FLAGS: &[&str] = &[
    "--beta",
    "--entropy",
    "--actor-weight",
    "--critic-weight",
    "--gae-lambda",
    "--n-steps",
    "--rollout-episodes",
    "--epochs",
    "--minibatches",
    "--clip",
    "--value-clip",
    "--normalise-advantages",
    "--normalise-returns",
];

impl AlgoFamily for PpoConfig {
    /// CleanRL's `ppo.py` defaults.
    fn defaults() -> Self {
        PpoConfig::CLEANRL
    }

    fn validate(&self) -> Result<()> {
        PpoConfig::validate(self).map_err(|e| CliError(format!("invalid PPO hyperparameter: {e}")))?;
        if let Horizon::Steps(n) = self.horizon {
            if n > ROLLOUT_CAPACITY {
                bail!("n_steps = {n} exceeds the compiled rollout capacity {ROLLOUT_CAPACITY}");
            }
        }
        Ok(())
    }

    fn apply_flags(&mut self, f: &AlgoFlags) -> Result<()> {
        f.refuse_others("ppo", OWN_FLAGS)?;
        f.apply_shared(&mut self.gamma, &mut self.adam)?;
        set(&mut self.beta, f.beta);
        set(&mut self.entropy, f.entropy);
        set(&mut self.actor_weight, f.actor_weight);
        set(&mut self.critic_weight, f.critic_weight);
        set(&mut self.gae_lambda, f.gae_lambda);
        if let Some(n) = f.n_steps {
            self.horizon = Horizon::Steps(n);
        }
        if let Some(k) = f.rollout_episodes {
            self.horizon = Horizon::Episodes(k);
        }
        set(&mut self.epochs, f.epochs);
        set(&mut self.minibatches, f.minibatches);
        set(&mut self.clip, f.clip);
        if let Some(c) = f.value_clip {
            self.value_clip = (c > 0.0).then_some(c);
        }
        set(&mut self.normalise_advantages, f.normalise_advantages);
        set(&mut self.normalise_returns, f.normalise_returns);
        Ok(())
    }

    fn outputs(&self, actions: usize, _quantum: bool) -> usize {
        actions + 1
    }

    fn continuous(&self) -> bool {
        true
    }

    fn boxed<T: Real, const P: usize, const O: usize>(
        &self,
        q: DynModel<T>,
        space: ActionSpace,
        seed: u64,
    ) -> Result<Box<dyn Agent>> {
        let invalid = |e| CliError(format!("invalid PPO configuration: {e}"));
        Ok(match space {
            ActionSpace::Discrete(_) => {
                let core =
                    Box::new(Ppo::<T, DynModel<T>, P, O, ROLLOUT_CAPACITY>::new(q, *self, seed).map_err(invalid)?);
                PolicyAgent::boxed(Algo::Ppo, core, space, seed)
            }
            ActionSpace::Continuous { dim, .. } => {
                let core = Box::new(
                    Ppo::<T, DynModel<T>, P, O, ROLLOUT_CAPACITY, GaussianHead>::gaussian(q, dim, *self, seed)
                        .map_err(invalid)?,
                );
                PolicyAgent::boxed(Algo::Ppo, core, space, seed)
            }
        })
    }
}
