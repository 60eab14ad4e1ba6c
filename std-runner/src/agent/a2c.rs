//! A2C behind the [`Agent`] trait: its hyperparameters' checks and flags, and its build over any model with
//! one output more than actions (the critic's V).

use super::flags::set;
use super::policy::{PolicyAgent, ROLLOUT_CAPACITY};
use super::{Agent, Algo, AlgoFamily, AlgoFlags};
use crate::envs::ActionSpace;
use crate::error::{CliError, Result};
use crate::model::DynModel;
use decohere_core::{A2c, A2cConfig, Real};

/// A2C's own flags (besides the shared optimiser and discount ones).
const OWN_FLAGS: &[&str] =
    &["--beta", "--episodes-per-update", "--normalise-returns", "--entropy", "--actor-weight", "--critic-weight"];

impl AlgoFamily for A2cConfig {
    /// Seed 002's classical agent's.
    fn defaults() -> Self {
        A2cConfig::SEED002_CLASSICAL
    }

    fn validate(&self) -> Result<()> {
        A2cConfig::validate(self).map_err(|e| CliError(format!("invalid A2C hyperparameter: {e}")))
    }

    fn apply_flags(&mut self, f: &AlgoFlags) -> Result<()> {
        f.refuse_others("a2c", OWN_FLAGS)?;
        f.apply_shared(&mut self.gamma, &mut self.adam)?;
        set(&mut self.beta, f.beta);
        set(&mut self.episodes_per_update, f.episodes_per_update);
        set(&mut self.normalise_returns, f.normalise_returns);
        set(&mut self.entropy, f.entropy);
        set(&mut self.actor_weight, f.actor_weight);
        set(&mut self.critic_weight, f.critic_weight);
        Ok(())
    }

    fn outputs(&self, actions: usize, _quantum: bool) -> usize {
        actions + 1
    }

    fn boxed<T: Real, const P: usize, const O: usize>(
        &self,
        q: DynModel<T>,
        space: ActionSpace,
        seed: u64,
    ) -> Result<Box<dyn Agent>> {
        let core = Box::new(
            A2c::<T, DynModel<T>, P, O, ROLLOUT_CAPACITY>::new(q, *self, seed)
                .map_err(|e| CliError(format!("invalid A2C configuration: {e}")))?,
        );
        Ok(PolicyAgent::boxed(Algo::A2c, core, space, seed))
    }
}
