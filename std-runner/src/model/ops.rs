//! What a model must also do for the runner, whichever algorithm learns it: change its noise and estimator,
//! report expectations. Each kind implements it for its core type in its own file, so the algorithms stay
//! model-agnostic.

use crate::error::Result;
use decohere_core::model::dense_head::DenseHead;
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

/// A model under a dense head the algorithm added (C51's categorical head on a VQC's expectations): its noise,
/// estimator and expectations are the inner model's.
impl<T: Real, M: ModelOps<T>> ModelOps<T> for DenseHead<M> {
    fn set_noise(&mut self, noise: NoiseModel<T>) -> Result<()> {
        self.inner_mut().set_noise(noise)
    }
    fn set_estimator(&mut self, estimator: Estimator) -> Result<()> {
        self.inner_mut().set_estimator(estimator)
    }
    fn expectations(&mut self, params: &[T], obs: &[T], rng: &mut DefaultRng) -> Result<Option<Vec<T>>> {
        let n = self.inner().param_len();
        self.inner_mut().expectations(&params[..n], obs, rng)
    }
}
