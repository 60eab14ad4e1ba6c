//! Observations divided by fixed state bounds before they reach a model: the TensorFlow Quantum REINFORCE
//! tutorial divides CartPole's state by `[2.4, 2.5, 0.21, 2.5]` before its circuit, and seed 002 found its
//! quantum agents "almost completely non-functional" without such a normalisation.

use crate::error::{Error, Result};
use crate::model::{BatchLossGrad, Model, ParamGroup};
use crate::sim::rng::DefaultRng;
use crate::Real;

/// The longest observation a [`ScaledInput`] takes.
pub const MAX_SCALED_INPUTS: usize = 16;

/// CartPole's state bounds in the TensorFlow Quantum REINFORCE tutorial.
pub const CARTPOLE_BOUNDS: [f64; 4] = [2.4, 2.5, 0.21, 2.5];

/// Samples scaled at once for the inner model's batch methods.
const CHUNK: usize = 8;

/// `inner(s / bounds)`, component by component; no parameters of its own (parameters, groups and gradients are
/// the inner model's). A wrapper rather than an option of the VQC so that the classical twin sees the same
/// inputs. The division is IEEE division, as `state / state_bounds` in the tutorial.
pub struct ScaledInput<T, M> {
    inner: M,
    bounds: [T; MAX_SCALED_INPUTS],
}

impl<T: Real, M: Model<T>> ScaledInput<T, M> {
    /// `inner` reading observations divided by `bounds` (one per observation component, each finite and > 0).
    pub fn new(inner: M, bounds: &[T]) -> Result<Self> {
        let n = inner.input_len();
        if n > MAX_SCALED_INPUTS {
            return Err(Error::CapacityExceeded { capacity: MAX_SCALED_INPUTS });
        }
        if bounds.len() != n {
            return Err(Error::LengthMismatch { got: bounds.len(), expected: n });
        }
        if let Some(b) = bounds.iter().find(|b| !(b.is_finite() && **b > T::zero())) {
            return Err(Error::InvalidHyperparameter { name: "bound", value: b.as_f64(), allowed: "finite and > 0" });
        }
        let mut stored = [T::one(); MAX_SCALED_INPUTS];
        stored[..n].copy_from_slice(bounds);
        Ok(ScaledInput { inner, bounds: stored })
    }

    /// The bounds.
    pub fn bounds(&self) -> &[T] {
        &self.bounds[..self.inner.input_len()]
    }
    /// The inner model.
    pub fn inner(&self) -> &M {
        &self.inner
    }
    /// The inner model, e.g. to change a VQC's noise or estimator.
    pub fn inner_mut(&mut self) -> &mut M {
        &mut self.inner
    }

    /// `rows` observations of `obs` divided by the bounds into `scaled`.
    fn scale(&self, obs: &[T], rows: usize, scaled: &mut [T]) -> Result<()> {
        let n = self.inner.input_len();
        if obs.len() < rows * n {
            return Err(Error::LengthMismatch { got: obs.len(), expected: rows * n });
        }
        for (i, (s, x)) in scaled[..rows * n].iter_mut().zip(obs).enumerate() {
            *s = *x / self.bounds[i % n.max(1)];
        }
        Ok(())
    }

    fn check_one(&self, obs: &[T]) -> Result<()> {
        let n = self.inner.input_len();
        if obs.len() != n {
            return Err(Error::LengthMismatch { got: obs.len(), expected: n });
        }
        Ok(())
    }
}

impl<T: Real, M: Model<T>> Model<T> for ScaledInput<T, M> {
    fn input_len(&self) -> usize {
        self.inner.input_len()
    }
    fn output_len(&self) -> usize {
        self.inner.output_len()
    }
    fn param_len(&self) -> usize {
        self.inner.param_len()
    }
    fn groups(&self) -> &[ParamGroup] {
        self.inner.groups()
    }
    fn init(&self, params: &mut [T], rng: &mut DefaultRng) -> Result<()> {
        self.inner.init(params, rng)
    }

    fn forward(&mut self, params: &[T], obs: &[T], out: &mut [T], rng: &mut DefaultRng) -> Result<()> {
        self.check_one(obs)?;
        let mut s = [T::zero(); MAX_SCALED_INPUTS];
        self.scale(obs, 1, &mut s)?;
        self.inner.forward(params, &s[..obs.len()], out, rng)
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
        self.check_one(obs)?;
        let mut s = [T::zero(); MAX_SCALED_INPUTS];
        self.scale(obs, 1, &mut s)?;
        self.inner.forward_vjp(params, &s[..obs.len()], out, loss_grad, grad, rng)
    }

    fn forward_batch(
        &mut self,
        params: &[T],
        obs: &[T],
        count: usize,
        out: &mut [T],
        rng: &mut DefaultRng,
    ) -> Result<()> {
        let (n, k) = (self.inner.input_len(), self.inner.output_len());
        if obs.len() < count * n {
            return Err(Error::LengthMismatch { got: obs.len(), expected: count * n });
        }
        if out.len() < count * k {
            return Err(Error::LengthMismatch { got: out.len(), expected: count * k });
        }
        let mut s = [T::zero(); CHUNK * MAX_SCALED_INPUTS];
        for c0 in (0..count).step_by(CHUNK) {
            let m = CHUNK.min(count - c0);
            self.scale(&obs[c0 * n..(c0 + m) * n], m, &mut s)?;
            self.inner.forward_batch(params, &s[..m * n], m, &mut out[c0 * k..(c0 + m) * k], rng)?;
        }
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn forward_vjp_batch(
        &mut self,
        params: &[T],
        obs: &[T],
        count: usize,
        out: &mut [T],
        loss_grad: &mut BatchLossGrad<'_, T>,
        grad: &mut [T],
        rng: &mut DefaultRng,
    ) -> Result<()> {
        let (n, k) = (self.inner.input_len(), self.inner.output_len());
        if obs.len() < count * n {
            return Err(Error::LengthMismatch { got: obs.len(), expected: count * n });
        }
        if out.len() < count * k {
            return Err(Error::LengthMismatch { got: out.len(), expected: count * k });
        }
        let mut s = [T::zero(); CHUNK * MAX_SCALED_INPUTS];
        for c0 in (0..count).step_by(CHUNK) {
            let m = CHUNK.min(count - c0);
            self.scale(&obs[c0 * n..(c0 + m) * n], m, &mut s)?;
            let mut shifted = |i: usize, o: &[T], g: &mut [T]| loss_grad(c0 + i, o, g);
            let rows = &mut out[c0 * k..(c0 + m) * k];
            self.inner.forward_vjp_batch(params, &s[..m * n], m, rows, &mut shifted, grad, rng)?;
        }
        Ok(())
    }
}
