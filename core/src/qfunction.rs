//! The differentiable model an agent learns: a parametric function from an observation to a few outputs,
//! with an exact vector-Jacobian product. Q-functions are one use; policy and value heads are the next.

use crate::error::Result;
use crate::rng::DefaultRng;
use crate::Real;

/// The most outputs (actions) a model may have.
pub const MAX_OUTPUTS: usize = 8;

/// A parameter group: a contiguous range of the parameter vector that shares a learning rate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParamGroup {
    /// Name for logs and checkpoints (`lambda`, `theta`, `w`, `weights`).
    pub name: &'static str,
    /// First index.
    pub start: usize,
    /// One past the last index.
    pub end: usize,
}

/// A model whose parameters live outside it (the agent owns online, target and optimiser copies), so one
/// model, with its simulation workspace, evaluates any of them.
pub trait QFunction<T: Real> {
    /// Observation length.
    fn input_len(&self) -> usize;
    /// Number of outputs (actions).
    fn output_len(&self) -> usize;
    /// Number of parameters.
    fn param_len(&self) -> usize;
    /// The parameter groups, in order, covering `0..param_len()`.
    fn groups(&self) -> &[ParamGroup];
    /// Writes initial parameters (each model's published initialisation).
    fn init(&self, params: &mut [T], rng: &mut DefaultRng) -> Result<()>;
    /// Outputs for one observation. `rng` drives stochastic estimators (trajectories, shots).
    fn forward(&mut self, params: &[T], obs: &[T], out: &mut [T], rng: &mut DefaultRng) -> Result<()>;
    /// Outputs for one observation, then adds `Σ_a dout[a]·∂out_a/∂params` to `grad`, where `dout` is what
    /// `loss_grad(out, dout)` writes: the loss's gradient with respect to the outputs just computed.
    fn forward_vjp(
        &mut self,
        params: &[T],
        obs: &[T],
        out: &mut [T],
        loss_grad: &mut dyn FnMut(&[T], &mut [T]),
        grad: &mut [T],
        rng: &mut DefaultRng,
    ) -> Result<()>;
}

/// Checks an observation: its length and that every value is finite.
pub(crate) fn check_observation<T: Real>(obs: &[T], expected: usize) -> Result<()> {
    if obs.len() != expected {
        return Err(crate::Error::LengthMismatch { got: obs.len(), expected });
    }
    if obs.iter().any(|x| !x.is_finite()) {
        return Err(crate::Error::NonFinite);
    }
    Ok(())
}

/// A borrowed model is a model: an agent can use one that lives elsewhere (a static on a microcontroller, a
/// `Box` shared with evaluation code) instead of taking it by value and copying its workspace.
impl<T: Real, Q: QFunction<T> + ?Sized> QFunction<T> for &mut Q {
    fn input_len(&self) -> usize {
        (**self).input_len()
    }
    fn output_len(&self) -> usize {
        (**self).output_len()
    }
    fn param_len(&self) -> usize {
        (**self).param_len()
    }
    fn groups(&self) -> &[ParamGroup] {
        (**self).groups()
    }
    fn init(&self, params: &mut [T], rng: &mut DefaultRng) -> Result<()> {
        (**self).init(params, rng)
    }
    fn forward(&mut self, params: &[T], obs: &[T], out: &mut [T], rng: &mut DefaultRng) -> Result<()> {
        (**self).forward(params, obs, out, rng)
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
        (**self).forward_vjp(params, obs, out, loss_grad, grad, rng)
    }
}
