//! The differentiable model an agent learns: a parametric function from an observation to a few outputs,
//! with an exact vector-Jacobian product. Q-functions are one use; policy and value heads are the next.

use crate::error::Result;
use crate::model::ParamGroup;
use crate::sim::rng::DefaultRng;
use crate::Real;

/// The most outputs (actions) a model may have.
pub const MAX_OUTPUTS: usize = 16;

/// The loss's gradient for a batch: `loss_grad(i, out_i, dout_i)` writes `dout_i` for sample `i`'s outputs.
pub type BatchLossGrad<'a, T> = dyn FnMut(usize, &[T], &mut [T]) + 'a;

/// How many samples an agent hands a model at once ([`Model::forward_batch`]); the VQC's noiseless engine
/// evaluates this many side by side.
pub const BATCH: usize = 4;

/// A model whose parameters live outside it (the agent owns online, target and optimiser copies), so one
/// model, with its simulation workspace, evaluates any of them.
pub trait Model<T: Real> {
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

    /// Outputs for `count` observations stored one after another in `obs` (`input_len()` values each): row
    /// `i` of `out` (`output_len()` values) is what [`Model::forward`] gives for observation `i`, called
    /// in turn. A model that evaluates samples together overrides it and must give exactly those values.
    fn forward_batch(
        &mut self,
        params: &[T],
        obs: &[T],
        count: usize,
        out: &mut [T],
        rng: &mut DefaultRng,
    ) -> Result<()> {
        forward_each(self, params, obs, count, out, rng)
    }

    /// [`Model::forward_vjp`] for `count` observations as in [`Model::forward_batch`]:
    /// `loss_grad(i, out_i, dout_i)` for each sample `i` in order, every gradient added to `grad`. Overrides
    /// must give exactly the values (and the order of additions) of calling `forward_vjp` in turn.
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
        forward_vjp_each(self, params, obs, count, out, loss_grad, grad, rng)
    }
}

/// Checks that `obs` and `out` hold `count` rows for `q`.
fn check_batch<T: Real, Q: Model<T> + ?Sized>(q: &Q, obs: &[T], count: usize, out: &[T]) -> Result<(usize, usize)> {
    let (d, k) = (q.input_len(), q.output_len());
    if obs.len() < count * d {
        return Err(crate::Error::LengthMismatch { got: obs.len(), expected: count * d });
    }
    if out.len() < count * k {
        return Err(crate::Error::LengthMismatch { got: out.len(), expected: count * k });
    }
    Ok((d, k))
}

/// [`Model::forward_batch`] one observation at a time.
pub fn forward_each<T: Real, Q: Model<T> + ?Sized>(
    q: &mut Q,
    params: &[T],
    obs: &[T],
    count: usize,
    out: &mut [T],
    rng: &mut DefaultRng,
) -> Result<()> {
    let (d, k) = check_batch(q, obs, count, out)?;
    for i in 0..count {
        q.forward(params, &obs[i * d..(i + 1) * d], &mut out[i * k..(i + 1) * k], rng)?;
    }
    Ok(())
}

/// [`Model::forward_vjp_batch`] one observation at a time.
#[allow(clippy::too_many_arguments)]
pub fn forward_vjp_each<T: Real, Q: Model<T> + ?Sized>(
    q: &mut Q,
    params: &[T],
    obs: &[T],
    count: usize,
    out: &mut [T],
    loss_grad: &mut BatchLossGrad<'_, T>,
    grad: &mut [T],
    rng: &mut DefaultRng,
) -> Result<()> {
    let (d, k) = check_batch(q, obs, count, out)?;
    for i in 0..count {
        let mut seed = |o: &[T], g: &mut [T]| loss_grad(i, o, g);
        q.forward_vjp(params, &obs[i * d..(i + 1) * d], &mut out[i * k..(i + 1) * k], &mut seed, grad, rng)?;
    }
    Ok(())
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
impl<T: Real, Q: Model<T> + ?Sized> Model<T> for &mut Q {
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
    fn forward_batch(
        &mut self,
        params: &[T],
        obs: &[T],
        count: usize,
        out: &mut [T],
        rng: &mut DefaultRng,
    ) -> Result<()> {
        (**self).forward_batch(params, obs, count, out, rng)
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
        (**self).forward_vjp_batch(params, obs, count, out, loss_grad, grad, rng)
    }
}
