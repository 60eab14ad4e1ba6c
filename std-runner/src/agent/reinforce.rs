//! REINFORCE behind the [`Agent`] trait: its hyperparameters' checks and flags, and its build over any model.

use super::flags::set;
use super::policy::{PolicyAgent, ROLLOUT_CAPACITY};
use super::{Agent, Algo, AlgoFamily, AlgoFlags};
use crate::envs::ActionSpace;
use crate::error::{CliError, Result};
use crate::model::DynModel;
use decohere_core::{Real, Reinforce, ReinforceConfig};

/// REINFORCE's own flags (besides the shared optimiser and discount ones).
const OWN_FLAGS: &[&str] = &["--beta", "--episodes-per-update", "--normalise-returns", "--baseline"];

impl AlgoFamily for ReinforceConfig {
    /// The TFQ tutorial's.
    fn defaults() -> Self {
        ReinforceConfig::TFQ
    }

    fn validate(&self) -> Result<()> {
        ReinforceConfig::validate(self).map_err(|e| CliError(format!("invalid REINFORCE hyperparameter: {e}")))
    }

    fn apply_flags(&mut self, f: &AlgoFlags) -> Result<()> {
        f.refuse_others("reinforce", OWN_FLAGS)?;
        f.apply_shared(&mut self.gamma, &mut self.adam)?;
        set(&mut self.beta, f.beta);
        set(&mut self.episodes_per_batch, f.episodes_per_update);
        set(&mut self.normalise_returns, f.normalise_returns);
        set(&mut self.baseline, f.baseline);
        Ok(())
    }

    fn boxed<T: Real, const P: usize, const O: usize>(
        &self,
        q: DynModel<T>,
        space: ActionSpace,
        seed: u64,
    ) -> Result<Box<dyn Agent>> {
        let core = Box::new(
            Reinforce::<T, DynModel<T>, P, O, ROLLOUT_CAPACITY>::new(q, *self, seed)
                .map_err(|e| CliError(format!("invalid REINFORCE configuration: {e}")))?,
        );
        Ok(PolicyAgent::boxed(Algo::Reinforce, core, space, seed))
    }
}
