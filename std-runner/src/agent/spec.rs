//! Everything needed to build an agent, in run-time values.

use super::AlgoSpec;
use crate::envs::ActionSpace;
use crate::model::ModelSpec;
use crate::spec::{NoiseSpec, Precision};
use decohere_core::Estimator;

/// Everything needed to build an agent.
#[derive(Clone, Debug)]
pub struct AgentSpec {
    /// The algorithm and its hyperparameters.
    pub algo: AlgoSpec,
    /// The model it learns.
    pub model: ModelSpec,
    /// Observation length.
    pub inputs: usize,
    /// The environment's actions.
    pub action_space: ActionSpace,
    /// Noise a quantum model trains under.
    pub noise: NoiseSpec,
    /// Estimator of expectations.
    pub estimator: Estimator,
    /// Scalar precision.
    pub precision: Precision,
    /// Seed of initial parameters, exploration and sampling.
    pub seed: u64,
}
