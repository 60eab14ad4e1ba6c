//! The const-generic boundary, algorithm side: the model's registry entry compiles a model
//! (`Vqc<T, 2^n, K, CAP>`, an `Mlp`, …) and hands it to [`AlgoVisitor`], which wraps it in the chosen
//! algorithm. No other module converts between run-time sizes and the core's const generics.
//!
//! The visitor boxes the model into a [`DynModel`] before the algorithm sees it: an algorithm is then compiled
//! once per precision and capacity class (quantum, and each MLP size) instead of once per circuit size and
//! kind — 4 rather than 66 copies of each agent. The virtual call is per sample or per batch, against
//! microseconds of simulation.

use super::{Agent, AgentSpec};
use crate::error::Result;
use crate::model::{BuildContext, DynModel, ModelOps, ModelVisitor};
use decohere_core::Real;

/// The algorithm's half of the boundary: a compiled model in, a boxed agent out.
struct AlgoVisitor<'a> {
    spec: &'a AgentSpec,
}

impl ModelVisitor for AlgoVisitor<'_> {
    type Output = Box<dyn Agent>;
    fn visit<T: Real, Q: ModelOps<T> + 'static, const P: usize, const O: usize>(self, q: Q) -> Result<Box<dyn Agent>> {
        self.spec.algo.boxed::<T, P, O>(DynModel(Box::new(q)), self.spec.action_space, self.spec.seed)
    }
}

/// Builds the agent a spec describes.
pub fn build(spec: &AgentSpec) -> Result<Box<dyn Agent>> {
    spec.algo.check_space(&"the environment", spec.action_space)?;
    let actions = spec.action_space.outputs();
    let outputs = spec.algo.outputs(actions, &spec.model);
    spec.model.validate(spec.inputs, outputs)?;
    spec.noise.validate()?;
    let ctx = BuildContext {
        inputs: spec.inputs,
        outputs,
        critic: outputs > actions,
        noise: &spec.noise,
        estimator: spec.estimator,
        precision: spec.precision,
    };
    spec.model.build(&ctx, AlgoVisitor { spec })
}
