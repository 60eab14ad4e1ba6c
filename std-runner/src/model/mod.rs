//! What a user asks for as the differentiable model: its kind ([`ModelKind`], the `--model` axis), its shape
//! ([`ModelSpec`]) and the largest shapes compiled in ([`capacity`]). Nothing here knows about algorithms.

pub mod capacity;
mod kind;
mod spec;

pub use capacity::{MAX_LAYERS, MAX_VQC_QUBITS, MLP_MAX_INPUTS, MLP_WIDTH};
pub use kind::ModelKind;
pub use spec::ModelSpec;
