//! A compiled model behind a trait object: what every algorithm learns (`agent::dispatch` boxes the model),
//! so an algorithm is compiled once per precision and capacity class rather than once per model type — every
//! VQC size, kind and head would multiply the build time. The virtual call is per sample or per batch,
//! against microseconds of simulation or a dense network's thousands of multiply-adds.

use super::ModelOps;
use crate::error::Result;
use decohere_core::model::{BatchLossGrad, Model, ParamGroup};
use decohere_core::sim::rng::DefaultRng;
use decohere_core::{Estimator, NoiseModel, Real};

/// Any runner model, boxed.
pub struct DynModel<T>(pub Box<dyn ModelOps<T>>);

impl<T: Real> Model<T> for DynModel<T> {
    fn input_len(&self) -> usize {
        self.0.input_len()
    }
    fn output_len(&self) -> usize {
        self.0.output_len()
    }
    fn param_len(&self) -> usize {
        self.0.param_len()
    }
    fn groups(&self) -> &[ParamGroup] {
        self.0.groups()
    }
    fn init(&self, params: &mut [T], rng: &mut DefaultRng) -> decohere_core::Result<()> {
        self.0.init(params, rng)
    }
    fn forward(&mut self, params: &[T], obs: &[T], out: &mut [T], rng: &mut DefaultRng) -> decohere_core::Result<()> {
        self.0.forward(params, obs, out, rng)
    }
    fn forward_vjp(
        &mut self,
        params: &[T],
        obs: &[T],
        out: &mut [T],
        loss_grad: &mut dyn FnMut(&[T], &mut [T]),
        grad: &mut [T],
        rng: &mut DefaultRng,
    ) -> decohere_core::Result<()> {
        self.0.forward_vjp(params, obs, out, loss_grad, grad, rng)
    }
    fn forward_batch(
        &mut self,
        params: &[T],
        obs: &[T],
        count: usize,
        out: &mut [T],
        rng: &mut DefaultRng,
    ) -> decohere_core::Result<()> {
        self.0.forward_batch(params, obs, count, out, rng)
    }
    fn forward_vjp_batch(
        &mut self,
        params: &[T],
        obs: &[T],
        count: usize,
        out: &mut [T],
        loss_grad: &mut BatchLossGrad<'_, T>,
        grad: &mut [T],
        rng: &mut DefaultRng,
    ) -> decohere_core::Result<()> {
        self.0.forward_vjp_batch(params, obs, count, out, loss_grad, grad, rng)
    }
}

impl<T: Real> ModelOps<T> for DynModel<T> {
    fn set_noise(&mut self, noise: NoiseModel<T>) -> Result<()> {
        self.0.set_noise(noise)
    }
    fn set_estimator(&mut self, estimator: Estimator) -> Result<()> {
        self.0.set_estimator(estimator)
    }
    fn expectations(&mut self, params: &[T], obs: &[T], rng: &mut DefaultRng) -> Result<Option<Vec<T>>> {
        self.0.expectations(params, obs, rng)
    }
}
