//! A linear layer on top of another model: seed 002's hybrid agents (the four `⟨Z_i⟩` of a circuit into a dense
//! policy head, and a value head beside it), and any model whose features need more or other outputs.

use crate::error::{Error, Result};
use crate::model::{BatchLossGrad, Model, ParamGroup, MAX_OUTPUTS};
use crate::sim::rng::{uniform, DefaultRng};
use crate::Real;

/// The most parameter groups the inner model may have (the head adds one).
pub const MAX_INNER_GROUPS: usize = 7;

/// The most outputs a head may have: a categorical head (C51) has one per action and return atom, e.g.
/// Acrobot's 3 × 51 = 153.
pub const MAX_HEAD_OUTPUTS: usize = 512;

/// Samples handed to the inner model's batch methods at once (features are kept on the stack in between).
const CHUNK: usize = 16;

/// `out = W·f + b` on the outputs `f` of an inner model (no activation: a softmax belongs to the algorithm).
///
/// Parameters: the inner model's, then the head's `W` (`outputs × features`, row-major `[out][in]`, like
/// [`Mlp`](crate::model::mlp::Mlp)) and `b` (`outputs`), the head being one more parameter group `head`. The
/// gradient is exact: the head's, then the inner model's vector-Jacobian product with `dout = Wᵀ·dout_head`.
///
/// Initialisation is Keras's `Dense` default (seed 002 is Keras): Glorot-uniform weights, `U(±√(6/(fan_in +
/// fan_out)))`, and zero biases. An actor-critic head ([`DenseHead::actor_critic`]) stands for two Keras layers,
/// a policy layer of `A` units and a value layer of one: each block of rows gets its own Glorot limit.
///
/// Parameter counts: seed 002's REINFORCE agent, the 154-parameter HQC with a 2-unit head on its four `⟨Z⟩`, has
/// 154 + 4·2 + 2 = 164; its actor-critic, 154 + (4·2 + 2) + (4 + 1) = 169.
///
/// ```
/// use decohere_core::model::dense_head::DenseHead;
/// use decohere_core::model::scaled_input::{ScaledInput, CARTPOLE_BOUNDS};
/// use decohere_core::sim::rng::seeded;
/// use decohere_core::{Estimator, Hqc, Model, NoiseModel, PauliString, Readout, Vqc};
///
/// // Seed 002's actor-critic: the HQC's four ⟨Z_i⟩ into policy (2) and value (1) outputs.
/// let zs = [0, 1, 2, 3].map(PauliString::z);
/// let noise = NoiseModel::per_moment_depolarize(0.001)?;
/// let mut hqc = Box::new(Vqc::<f64, 16, 8, 256>::with_circuit(Hqc::SEED_002.into(), Readout::Raw, &zs, noise, Estimator::Exact)?);
/// let mut model = ScaledInput::new(DenseHead::actor_critic(&mut *hqc, 2)?, &CARTPOLE_BOUNDS)?;
/// assert_eq!(model.param_len(), 169);
/// let mut params = vec![0.0; model.param_len()];
/// model.init(&mut params, &mut seeded(1))?;
/// let mut out = [0.0; 3]; // preferences z_0, z_1 (π = softmax(β·z), the algorithm's) and V(s)
/// model.forward(&params, &[0.01, -0.2, 0.03, 0.4], &mut out, &mut seeded(2))?;
/// # Ok::<(), decohere_core::Error>(())
/// ```
pub struct DenseHead<M> {
    inner: M,
    layer: Linear,
    /// Rows of each Keras layer the head stands for: `[outputs, 0]`, or `[actions, 1]` for an actor-critic.
    blocks: [usize; 2],
    groups: [ParamGroup; MAX_INNER_GROUPS + 1],
    group_count: usize,
    inner_len: usize,
}

/// The head's sizes and arithmetic, apart from the inner model so that the inner model's backward pass can call
/// it.
#[derive(Clone, Copy)]
struct Linear {
    features: usize,
    outputs: usize,
}

impl Linear {
    /// `out = W·f + b` with the head's parameters `head` (`W` then `b`).
    #[inline]
    fn apply<T: Real>(self, head: &[T], f: &[T], out: &mut [T]) {
        let (nf, k) = (self.features, self.outputs);
        let (w, b) = head.split_at(nf * k);
        for o in 0..k {
            out[o] = w[o * nf..(o + 1) * nf].iter().zip(f).fold(b[o], |acc, (wi, xi)| acc + *wi * *xi);
        }
    }

    /// The backward step of one sample: adds `dout·fᵀ` and `dout` to the head's gradient and writes
    /// `df = Wᵀ·dout`.
    #[inline]
    fn back<T: Real>(self, head: &[T], f: &[T], dout: &[T], g_head: &mut [T], df: &mut [T]) {
        let (nf, k) = (self.features, self.outputs);
        df[..nf].iter_mut().for_each(|x| *x = T::zero());
        for o in 0..k {
            let d = dout[o];
            for i in 0..nf {
                g_head[o * nf + i] = g_head[o * nf + i] + d * f[i];
                df[i] = df[i] + head[o * nf + i] * d;
            }
            g_head[k * nf + o] = g_head[k * nf + o] + d;
        }
    }

    /// One sample through the head and back: its outputs into `out`, the loss's gradient, the head's gradient,
    /// and `df` for the inner model.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn step<T: Real>(
        self,
        head: &[T],
        f: &[T],
        out: &mut [T],
        loss_grad: &mut dyn FnMut(&[T], &mut [T]),
        g_head: &mut [T],
        df: &mut [T],
    ) {
        let k = self.outputs;
        self.apply(head, f, out);
        let mut dout = [T::zero(); MAX_HEAD_OUTPUTS];
        loss_grad(&out[..k], &mut dout[..k]);
        self.back(head, f, &dout[..k], g_head, df);
    }
}

impl<M> DenseHead<M> {
    /// A head of `outputs` units on `inner`'s outputs.
    pub fn new<T: Real>(inner: M, outputs: usize) -> Result<Self>
    where
        M: Model<T>,
    {
        Self::with_blocks(inner, [outputs, 0])
    }

    /// An actor-critic head: `actions` policy preferences (outputs `0..actions`) and one value (output
    /// `actions`), initialised as two Keras layers.
    pub fn actor_critic<T: Real>(inner: M, actions: usize) -> Result<Self>
    where
        M: Model<T>,
    {
        if actions == 0 {
            return Err(Error::ZeroCount);
        }
        Self::with_blocks(inner, [actions, 1])
    }

    fn with_blocks<T: Real>(inner: M, blocks: [usize; 2]) -> Result<Self>
    where
        M: Model<T>,
    {
        let outputs = blocks[0] + blocks[1];
        let features = inner.output_len();
        if outputs == 0 || features == 0 {
            return Err(Error::ZeroCount);
        }
        if outputs > MAX_HEAD_OUTPUTS {
            return Err(Error::CapacityExceeded { capacity: MAX_HEAD_OUTPUTS });
        }
        if features > MAX_OUTPUTS {
            return Err(Error::CapacityExceeded { capacity: MAX_OUTPUTS });
        }
        let inner_groups = inner.groups();
        if inner_groups.len() > MAX_INNER_GROUPS {
            return Err(Error::CapacityExceeded { capacity: MAX_INNER_GROUPS });
        }
        let mut groups = [ParamGroup { name: "", start: 0, end: 0 }; MAX_INNER_GROUPS + 1];
        groups[..inner_groups.len()].copy_from_slice(inner_groups);
        let inner_len = inner.param_len();
        let end = inner_len + (features + 1) * outputs;
        groups[inner_groups.len()] = ParamGroup { name: "head", start: inner_len, end };
        let group_count = inner_groups.len() + 1;
        Ok(DenseHead { inner, layer: Linear { features, outputs }, blocks, groups, group_count, inner_len })
    }

    /// The inner model.
    pub fn inner(&self) -> &M {
        &self.inner
    }
    /// The inner model, e.g. to change a VQC's noise or estimator.
    pub fn inner_mut(&mut self) -> &mut M {
        &mut self.inner
    }
    /// Where the head's parameters start: `W` there, `b` after `outputs × features` values.
    pub fn head_offset(&self) -> usize {
        self.inner_len
    }
    /// Number of head parameters, `(features + 1)·outputs`.
    pub fn head_len(&self) -> usize {
        (self.layer.features + 1) * self.layer.outputs
    }

    fn check_params<T>(&self, params: &[T]) -> Result<()> {
        let expected = self.inner_len + self.head_len();
        if params.len() != expected {
            return Err(Error::LengthMismatch { got: params.len(), expected });
        }
        Ok(())
    }

    fn check_rows<T>(&self, input_len: usize, obs: &[T], count: usize, out: &[T]) -> Result<()> {
        if obs.len() < count * input_len {
            return Err(Error::LengthMismatch { got: obs.len(), expected: count * input_len });
        }
        if out.len() < count * self.layer.outputs {
            return Err(Error::LengthMismatch { got: out.len(), expected: count * self.layer.outputs });
        }
        Ok(())
    }
}

impl<T: Real, M: Model<T>> Model<T> for DenseHead<M> {
    fn input_len(&self) -> usize {
        self.inner.input_len()
    }
    fn output_len(&self) -> usize {
        self.layer.outputs
    }
    fn param_len(&self) -> usize {
        self.inner_len + self.head_len()
    }
    fn groups(&self) -> &[ParamGroup] {
        &self.groups[..self.group_count]
    }

    fn init(&self, params: &mut [T], rng: &mut DefaultRng) -> Result<()> {
        self.check_params(params)?;
        let (inner, head) = params.split_at_mut(self.inner_len);
        self.inner.init(inner, rng)?;
        let nf = self.layer.features;
        let (w, b) = head.split_at_mut(nf * self.layer.outputs);
        let mut row = 0;
        for rows in self.blocks {
            if rows == 0 {
                continue;
            }
            let limit = libm::sqrt(6.0 / (nf + rows) as f64);
            for p in &mut w[row * nf..(row + rows) * nf] {
                *p = uniform(rng, -limit, limit);
            }
            row += rows;
        }
        b.iter_mut().for_each(|x| *x = T::zero());
        Ok(())
    }

    fn forward(&mut self, params: &[T], obs: &[T], out: &mut [T], rng: &mut DefaultRng) -> Result<()> {
        self.check_params(params)?;
        self.check_rows(self.inner.input_len(), obs, 1, out)?;
        let mut f = [T::zero(); MAX_OUTPUTS];
        let nf = self.layer.features;
        self.inner.forward(&params[..self.inner_len], obs, &mut f[..nf], rng)?;
        self.layer.apply(&params[self.inner_len..], &f[..nf], out);
        Ok(())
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
        self.check_params(params)?;
        self.check_rows(self.inner.input_len(), obs, 1, out)?;
        if grad.len() != self.param_len() {
            return Err(Error::LengthMismatch { got: grad.len(), expected: self.param_len() });
        }
        let (layer, ni) = (self.layer, self.inner_len);
        let (inner_params, head) = params.split_at(ni);
        let (g_inner, g_head) = grad.split_at_mut(ni);
        let mut f = [T::zero(); MAX_OUTPUTS];
        let mut seed = |f: &[T], df: &mut [T]| layer.step(head, f, out, loss_grad, g_head, df);
        self.inner.forward_vjp(inner_params, obs, &mut f[..layer.features], &mut seed, g_inner, rng)
    }

    fn forward_batch(
        &mut self,
        params: &[T],
        obs: &[T],
        count: usize,
        out: &mut [T],
        rng: &mut DefaultRng,
    ) -> Result<()> {
        self.check_params(params)?;
        let d = self.inner.input_len();
        self.check_rows(d, obs, count, out)?;
        let (layer, ni) = (self.layer, self.inner_len);
        let (nf, k) = (layer.features, layer.outputs);
        let mut f = [T::zero(); CHUNK * MAX_OUTPUTS];
        for c0 in (0..count).step_by(CHUNK) {
            let m = CHUNK.min(count - c0);
            self.inner.forward_batch(&params[..ni], &obs[c0 * d..(c0 + m) * d], m, &mut f[..m * nf], rng)?;
            for (i, row) in f[..m * nf].chunks_exact(nf).enumerate() {
                layer.apply(&params[ni..], row, &mut out[(c0 + i) * k..(c0 + i + 1) * k]);
            }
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
        self.check_params(params)?;
        let d = self.inner.input_len();
        self.check_rows(d, obs, count, out)?;
        if grad.len() != self.param_len() {
            return Err(Error::LengthMismatch { got: grad.len(), expected: self.param_len() });
        }
        let (layer, ni) = (self.layer, self.inner_len);
        let (nf, k) = (layer.features, layer.outputs);
        let (inner_params, head) = params.split_at(ni);
        let (g_inner, g_head) = grad.split_at_mut(ni);
        let mut f = [T::zero(); CHUNK * MAX_OUTPUTS];
        for c0 in (0..count).step_by(CHUNK) {
            let m = CHUNK.min(count - c0);
            let rows = &mut out[c0 * k..(c0 + m) * k];
            let mut seed = |i: usize, f: &[T], df: &mut [T]| {
                let mut lg = |o: &[T], g: &mut [T]| loss_grad(c0 + i, o, g);
                layer.step(head, f, &mut rows[i * k..(i + 1) * k], &mut lg, g_head, df)
            };
            let o = &obs[c0 * d..(c0 + m) * d];
            self.inner.forward_vjp_batch(inner_params, o, m, &mut f[..m * nf], &mut seed, g_inner, rng)?;
        }
        Ok(())
    }
}
