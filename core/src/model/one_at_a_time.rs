//! A model without its batch overrides, to measure what batching buys or to check an override.

use crate::error::Result;
use crate::model::{Model, ParamGroup};
use crate::sim::rng::DefaultRng;
use crate::Real;

/// A model seen through its single-sample methods only: batches go through the trait's defaults, one
/// observation at a time. Results are the same bits (batching overrides must guarantee it); use it to measure
/// what batching buys, or to check an override.
pub struct OneAtATime<Q>(pub Q);

impl<T: Real, Q: Model<T>> Model<T> for OneAtATime<Q> {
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
    fn init(&self, params: &mut [T], rng: &mut DefaultRng) -> Result<()> {
        self.0.init(params, rng)
    }
    fn forward(&mut self, params: &[T], obs: &[T], out: &mut [T], rng: &mut DefaultRng) -> Result<()> {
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
    ) -> Result<()> {
        self.0.forward_vjp(params, obs, out, loss_grad, grad, rng)
    }
}
