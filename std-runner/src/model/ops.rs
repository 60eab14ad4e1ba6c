//! What a model must also do for the runner, whichever algorithm learns it: change its noise and estimator,
//! report expectations. Each kind implements it for its core type in its own file, so the algorithms stay
//! model-agnostic.

use crate::error::Result;
use decohere_core::sim::rng::DefaultRng;
use decohere_core::{Estimator, Model, NoiseModel, Real};

/// A core model the runner can re-noise and query.
pub trait ModelOps<T: Real>: Model<T> + Send {
    /// Replaces the noise model (no effect on a classical model).
    fn set_noise(&mut self, noise: NoiseModel<T>) -> Result<()>;
    /// Replaces the estimator (no effect on a classical model).
    fn set_estimator(&mut self, estimator: Estimator) -> Result<()>;
    /// `⟨O_a⟩` of a quantum model, `None` for a classical one.
    fn expectations(&mut self, params: &[T], obs: &[T], rng: &mut DefaultRng) -> Result<Option<Vec<T>>>;
}
