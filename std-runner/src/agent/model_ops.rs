//! What a model must also do for the runner, whichever algorithm learns it: change its noise and estimator,
//! report expectations. Implemented for the core's models here so the algorithms stay model-agnostic.

use crate::error::Result;
use decohere_core::sim::rng::DefaultRng;
use decohere_core::{Estimator, Mlp, Model, NoiseModel, Real, Vqc};

/// A core model the runner can re-noise and query.
pub trait ModelOps<T: Real>: Model<T> + Send {
    /// Replaces the noise model (no effect on a classical model).
    fn set_noise(&mut self, noise: NoiseModel<T>) -> Result<()>;
    /// Replaces the estimator (no effect on a classical model).
    fn set_estimator(&mut self, estimator: Estimator) -> Result<()>;
    /// `⟨O_a⟩` of a quantum model, `None` for a classical one.
    fn expectations(&mut self, params: &[T], obs: &[T], rng: &mut DefaultRng) -> Result<Option<Vec<T>>>;
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize> ModelOps<T> for Vqc<T, D, K, CAP> {
    fn set_noise(&mut self, noise: NoiseModel<T>) -> Result<()> {
        Ok(Vqc::set_noise(self, noise)?)
    }
    fn set_estimator(&mut self, estimator: Estimator) -> Result<()> {
        Ok(Vqc::set_estimator(self, estimator)?)
    }
    fn expectations(&mut self, params: &[T], obs: &[T], rng: &mut DefaultRng) -> Result<Option<Vec<T>>> {
        let mut out = vec![T::zero(); self.output_len()];
        Vqc::expectations(self, params, obs, &mut out, rng)?;
        Ok(Some(out))
    }
}

impl<T: Real, const W: usize> ModelOps<T> for Mlp<T, W> {
    fn set_noise(&mut self, _: NoiseModel<T>) -> Result<()> {
        Ok(())
    }
    fn set_estimator(&mut self, _: Estimator) -> Result<()> {
        Ok(())
    }
    fn expectations(&mut self, _: &[T], _: &[T], _: &mut DefaultRng) -> Result<Option<Vec<T>>> {
        Ok(None)
    }
}
