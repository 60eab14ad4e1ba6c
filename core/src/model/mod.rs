//! Differentiable models: parametric functions from an observation to a few outputs with an exact
//! vector-Jacobian product — the VQC (on any estimator and engine) and the MLP. Q-functions, policies and value
//! heads are all models; the agents of [`crate::learn`] never know which engine evaluates them.

pub mod dense_head;
mod differentiable;
pub mod mlp;
mod one_at_a_time;
mod param_group;
pub mod readout;
pub mod scaled_input;
pub mod vqc;

pub(crate) use differentiable::check_observation;
pub use differentiable::{forward_each, forward_vjp_each, BatchLossGrad, Model, BATCH, MAX_OUTPUTS};
pub use one_at_a_time::OneAtATime;
pub use param_group::ParamGroup;
