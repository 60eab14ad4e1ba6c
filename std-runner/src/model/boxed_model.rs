//! A compiled model of either precision behind a trait object, built inside this crate: for callers that
//! drive a model directly rather than through an agent (the Python package's `Model`).
//!
//! Why it lives here: a caller that implements its own [`ModelVisitor`] instantiates the model code of every
//! circuit size and kind again in its own crate (optimised builds do not share generic instantiations across
//! crates); the Python extension's visitor made its build as long as the runner's own. Through
//! [`ModelSpec::build_boxed`] the vtables are made here, once, and shared with the agents' path.

use super::{BuildContext, DynModel, ModelOps, ModelSpec, ModelVisitor};
use crate::error::{CliError, Result};
use decohere_core::Real;
use std::any::Any;

/// A compiled model in the precision its [`BuildContext`] asked for.
pub enum BoxedModel {
    /// An f32 model.
    F32(DynModel<f32>),
    /// An f64 model.
    F64(DynModel<f64>),
}

/// Boxes whatever the registry compiles, as the agents' visitor does.
struct Boxing;

impl ModelVisitor for Boxing {
    type Output = BoxedModel;
    fn visit<T: Real, Q: ModelOps<T> + 'static, const P: usize, const O: usize>(self, model: Q) -> Result<BoxedModel> {
        // `T` is f32 or f64 (the two `Precision`s); `Any` names which without a bound the visitor cannot add.
        let any: Box<dyn Any> = Box::new(DynModel::<T>(Box::new(model)));
        let any = match any.downcast::<DynModel<f64>>() {
            Ok(m) => return Ok(BoxedModel::F64(*m)),
            Err(any) => any,
        };
        match any.downcast::<DynModel<f32>>() {
            Ok(m) => Ok(BoxedModel::F32(*m)),
            Err(_) => Err(CliError(format!(
                "internal: a model of scalar {} is neither f32 nor f64",
                core::any::type_name::<T>()
            ))),
        }
    }
}

impl ModelSpec {
    /// Validates and compiles the model, boxed (see the module's note on why callers outside this crate
    /// should prefer this to their own [`ModelVisitor`]).
    pub fn build_boxed(&self, ctx: &BuildContext<'_>) -> Result<BoxedModel> {
        self.build(ctx, Boxing)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::{NoiseSpec, Precision};
    use decohere_core::model::Model;
    use decohere_core::Estimator;

    /// Each precision comes back as its own variant, with the model the context asked for.
    #[test]
    fn each_precision_boxes_to_its_variant() {
        for precision in [Precision::F32, Precision::F64] {
            let ctx = BuildContext {
                inputs: 4,
                outputs: 2,
                critic: false,
                noise: &NoiseSpec::NONE,
                estimator: Estimator::Exact,
                precision,
            };
            let (variant, inputs, outputs) = match ModelSpec::vqc().build_boxed(&ctx).unwrap() {
                BoxedModel::F32(m) => (Precision::F32, m.input_len(), m.output_len()),
                BoxedModel::F64(m) => (Precision::F64, m.input_len(), m.output_len()),
            };
            assert_eq!((variant, inputs, outputs), (precision, 4, 2));
        }
    }
}
