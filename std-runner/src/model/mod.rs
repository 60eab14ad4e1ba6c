//! What a user asks for as the differentiable model: its kind ([`ModelKind`], the `--model` axis), its shape
//! ([`ModelSpec`]), how it compiles ([`ModelFamily`], one file per kind) and the largest shapes compiled in
//! ([`capacity`]). Nothing here knows about algorithms: a compiled model goes to a [`ModelVisitor`], which
//! the agent layer implements.

mod bounds;
mod boxed_model;
pub mod capacity;
mod dyn_model;
mod family;
mod flags;
mod ops;
pub use boxed_model::BoxedModel;
pub use dyn_model::DynModel;
mod qubits;
mod registry;

// One file per model kind.
pub mod hqc;
pub mod mlp;
pub mod softmax_pqc;
pub mod vqc;

pub use capacity::{MAX_DENSITY_QUBITS, MAX_LAYERS, MAX_VQC_QUBITS, MLP_MAX_INPUTS, MLP_WIDTH};
pub use family::{BuildContext, ModelFamily, ModelVisitor};
pub use flags::ModelFlags;
pub use ops::ModelOps;

// The registry's table: `Variant(ShapeType) = "name"`, in the order help texts list them. It generates
// `ModelKind`, `ModelSpec`, `ModelRecord` and `ParamsRecord` here (see `registry.rs`).
registry::models! {
    /// The re-uploading variational quantum circuit (seed 003, the TFQ tutorial).
    Vqc(vqc::VqcSpec) = "vqc",
    /// The constrained classical baseline.
    Mlp(mlp::MlpSpec) = "mlp",
    /// The softmax-PQC policy (Jerbi et al. 2021; the TFQ REINFORCE tutorial).
    SoftmaxPqc(softmax_pqc::SoftmaxPqcSpec) = "softmax-pqc",
    /// Seed 002's hybrid: trainable all-pairs CZ circuit with a dense head.
    Hqc(hqc::HqcSpec) = "hqc",
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::{NoiseSpec, Precision};
    use decohere_core::{Estimator, Real};

    /// Returns the compiled model's group names.
    struct Groups;

    impl ModelVisitor for Groups {
        type Output = Vec<&'static str>;
        fn visit<T: Real, Q: ModelOps<T> + 'static, const P: usize, const O: usize>(
            self,
            model: Q,
        ) -> crate::error::Result<Vec<&'static str>> {
            Ok(model.groups().iter().map(|g| g.name).collect())
        }
    }

    /// Each kind's `GROUPS` (what the --lr-GROUP flags index) is its compiled model's group list, with and
    /// without a critic output.
    #[test]
    fn declared_groups_are_the_compiled_ones() {
        for &kind in ModelKind::ALL {
            let spec = ModelSpec::default_for(kind);
            for (outputs, critic) in [(2, false), (3, true)] {
                if kind == ModelKind::SoftmaxPqc && critic {
                    continue; // a policy without a value head
                }
                let ctx = BuildContext {
                    inputs: 4,
                    outputs,
                    critic,
                    noise: &NoiseSpec::NONE,
                    estimator: Estimator::Exact,
                    precision: Precision::F64,
                };
                let s = spec.clone();
                let built = crate::agent::with_agent_stack(move || s.build(&ctx, Groups)).unwrap();
                assert_eq!(built, spec.param_groups(), "{kind} with {outputs} outputs");
            }
        }
    }
}
