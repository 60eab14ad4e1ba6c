//! The runner's side of one kind of model, as a trait: its shape as a user writes it, how that is checked
//! against an environment, how it becomes a compiled core model, and how a checkpoint stores it. Each kind
//! implements it in its own file (`vqc.rs`, `mlp.rs`); `registry.rs` lists the kinds.

use super::{ModelFlags, ModelOps};
use crate::error::Result;
use crate::spec::{NoiseSpec, Precision};
use decohere_core::{Estimator, Real};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::fmt::Debug;

/// What building a model needs beyond its shape: the sizes the environment and algorithm fix, and the
/// circumstances of a quantum model.
#[derive(Clone, Copy, Debug)]
pub struct BuildContext<'a> {
    /// Observation length.
    pub inputs: usize,
    /// Number of outputs the algorithm reads (one per action for a Q-function).
    pub outputs: usize,
    /// The last output is a critic's value (an actor-critic algorithm), so a head may initialise it apart.
    pub critic: bool,
    /// The noise a quantum model evaluates under.
    pub noise: &'a NoiseSpec,
    /// Its estimator.
    pub estimator: Estimator,
    /// Scalar precision.
    pub precision: Precision,
}

/// What receives the compiled model: the algorithm's half of the const-generic boundary. The model picks the
/// scalar `T`, the model type `Q`, its parameter capacity `P` and observation capacity `O`; the visitor
/// (`agent::dispatch`) wraps it in an algorithm. Keeping the two halves apart lets the model layer sit below
/// the agent layer.
pub trait ModelVisitor {
    /// What the visit produces (a boxed agent).
    type Output;
    /// Receives the compiled model.
    fn visit<T: Real, Q: ModelOps<T> + 'static, const P: usize, const O: usize>(self, model: Q)
        -> Result<Self::Output>;
}

/// One kind of model, runner side.
pub trait ModelFamily: Clone + Debug + PartialEq + Serialize + DeserializeOwned + Send + Sync + 'static {
    /// The shape as a checkpoint stores it, with the sizes the environment fixed (`"model"` in the file, next
    /// to `"kind"`).
    type Record: Clone + Debug + PartialEq + Serialize + DeserializeOwned;
    /// The parameters in named, shaped arrays (`"params"` in the file), so other tools can read and write them.
    type Params: Clone + Debug + PartialEq + Serialize + DeserializeOwned;

    /// Whether quantum noise and estimators apply: a sweep runs such a model over the whole noise grid, any
    /// other once, noiselessly, as the reference row.
    const QUANTUM: bool;

    /// The compiled model's parameter groups, in the order the optimiser's learning rates index them (the
    /// core model's `groups()`; a test checks the two agree).
    const GROUPS: &'static [&'static str];

    /// The default shape (the seed it comes from says which).
    fn default_shape() -> Self;

    /// Checks the shape against an observation length and output count, naming the bad value.
    fn validate(&self, inputs: usize, outputs: usize) -> Result<()>;

    /// Applies the command line's model flags that belong to this kind, and refuses the others by name.
    fn apply_flags(&mut self, flags: &ModelFlags) -> Result<()>;

    /// Compiles the model and hands it to `visitor` (after [`validate`](Self::validate)).
    fn build<V: ModelVisitor>(&self, ctx: &BuildContext<'_>, visitor: V) -> Result<V::Output>;

    /// The checkpoint's shape record.
    fn record(&self, inputs: usize, outputs: usize) -> Result<Self::Record>;

    /// The shape, observation length and output count a record describes.
    fn from_record(record: &Self::Record) -> (Self, usize, usize);

    /// The parameters in the record's named arrays, from the core's flat layout.
    fn params_record(record: &Self::Record, flat: &[f64]) -> Self::Params;

    /// The core's flat layout, after checking every array's shape against the record.
    fn flatten(record: &Self::Record, params: &Self::Params) -> Result<Vec<f64>>;
}
