//! The constrained classical baseline of seed 003: a small dense network with one to three hidden layers
//! (three for seed 004's 3 × 128 actor and critic), exact backpropagation, and Keras's default initialisation
//! (Glorot-uniform weights, zero biases). The output layer is linear, so seed 002's 4-12(tanh)-2 policy (86
//! parameters; its softmax is the algorithm's) and its shared 4-12(tanh) body with policy (2) and value (1)
//! outputs, 4-12-3 (99 parameters), are both one hidden layer.

use crate::error::{Error, Result};
use crate::model::{check_observation, BatchLossGrad, Model, ParamGroup, BATCH};
use crate::sim::rng::{uniform, DefaultRng};
use crate::Real;
use heapless::Vec;

/// The hidden layers' nonlinearity (the output layer is linear).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Activation {
    /// tanh.
    #[default]
    Tanh,
    /// max(0, x).
    Relu,
}

impl Activation {
    #[inline]
    fn apply<T: Real>(self, z: T) -> T {
        match self {
            Activation::Tanh => z.tanh(),
            Activation::Relu => z.max(T::zero()),
        }
    }
    /// Derivative from the pre-activation `z` and the activation `a`.
    #[inline]
    fn derivative<T: Real>(self, z: T, a: T) -> T {
        match self {
            Activation::Tanh => T::one() - a * a,
            Activation::Relu => {
                if z > T::zero() {
                    T::one()
                } else {
                    T::zero()
                }
            }
        }
    }
}

/// Layer sizes of an [`Mlp`]: `hidden[1] == 0` means one hidden layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MlpShape {
    /// Input length.
    pub inputs: usize,
    /// Hidden widths; the second may be 0.
    pub hidden: [usize; 2],
    /// Outputs (actions).
    pub outputs: usize,
    /// Hidden nonlinearity.
    pub activation: Activation,
}

impl MlpShape {
    /// Sizes of the dense layers as (fan_in, fan_out): two or three.
    fn layers(&self) -> Vec<(usize, usize), 3> {
        if self.hidden[1] == 0 {
            Vec::from_array([(self.inputs, self.hidden[0]), (self.hidden[0], self.outputs)])
        } else {
            Vec::from_array([
                (self.inputs, self.hidden[0]),
                (self.hidden[0], self.hidden[1]),
                (self.hidden[1], self.outputs),
            ])
        }
    }

    /// Number of parameters: Σ (fan_in + 1)·fan_out. 13 hidden units give 93 on CartPole and 121 on FrozenLake.
    pub fn param_len(&self) -> usize {
        self.layers().iter().map(|(i, o)| (i + 1) * o).sum()
    }
}

/// The most hidden layers an [`Mlp`] can have.
pub const MAX_HIDDEN: usize = 3;

/// The dense layers `(fan_in, fan_out)` of a network.
fn layers_of(inputs: usize, hidden: &[usize], outputs: usize) -> Vec<(usize, usize), { MAX_HIDDEN + 1 }> {
    let mut v = Vec::new();
    let mut fan_in = inputs;
    for &h in hidden.iter().take(MAX_HIDDEN) {
        // At most MAX_HIDDEN + 1 layers go in, so neither push can fail.
        let _ = v.push((fan_in, h));
        fan_in = h;
    }
    let _ = v.push((fan_in, outputs));
    v
}

/// A dense network whose every layer is at most `W` wide; parameters are `[W1, b1, W2, b2, …]`, weights
/// row-major `[out][in]`.
pub struct Mlp<T, const W: usize> {
    shape: MlpShape,
    /// The hidden widths (those of `shape` for a network built by [`Mlp::new`]).
    hidden: Vec<usize, MAX_HIDDEN>,
    param_len: usize,
    groups: [ParamGroup; 1],
    /// Pre-activations and activations of the hidden layers, per sample of a batch (lane 0 for one sample).
    z: [[[T; W]; MAX_HIDDEN]; BATCH],
    a: [[[T; W]; MAX_HIDDEN]; BATCH],
}

impl<T: Real, const W: usize> Mlp<T, W> {
    /// A network of the given shape; every width must be in 1..=W (the second hidden may be 0).
    pub fn new(shape: MlpShape) -> Result<Self> {
        for w in [shape.inputs, shape.hidden[0], shape.outputs] {
            if w == 0 {
                return Err(Error::ZeroCount);
            }
            if w > W {
                return Err(Error::CapacityExceeded { capacity: W });
            }
        }
        if shape.hidden[1] > W {
            return Err(Error::CapacityExceeded { capacity: W });
        }
        let hidden = if shape.hidden[1] == 0 { &shape.hidden[..1] } else { &shape.hidden[..] };
        Self::build(shape, hidden)
    }

    /// A network of `1..=3` hidden layers (`hidden`, each of 1..=W units), e.g. seed 004's
    /// `Mlp::with_hidden(8, &[128, 128, 128], 4, Activation::Tanh)` in an `Mlp<T, 128>`. With one or two hidden
    /// layers it is [`Mlp::new`] of that shape.
    pub fn with_hidden(inputs: usize, hidden: &[usize], outputs: usize, activation: Activation) -> Result<Self> {
        if hidden.is_empty() {
            return Err(Error::ZeroCount);
        }
        if hidden.len() > MAX_HIDDEN {
            return Err(Error::CapacityExceeded { capacity: MAX_HIDDEN });
        }
        let shape = MlpShape { inputs, hidden: [hidden[0], 0], outputs, activation };
        if hidden.len() <= 2 {
            return Self::new(MlpShape { hidden: [hidden[0], hidden.get(1).copied().unwrap_or(0)], ..shape });
        }
        for &w in [inputs, outputs].iter().chain(hidden) {
            if w == 0 {
                return Err(Error::ZeroCount);
            }
            if w > W {
                return Err(Error::CapacityExceeded { capacity: W });
            }
        }
        Self::build(MlpShape { hidden: [hidden[0], hidden[1]], ..shape }, hidden)
    }

    fn build(shape: MlpShape, hidden: &[usize]) -> Result<Self> {
        let hidden: Vec<usize, MAX_HIDDEN> =
            Vec::from_slice(hidden).map_err(|_| Error::CapacityExceeded { capacity: MAX_HIDDEN })?;
        let param_len = layers_of(shape.inputs, &hidden, shape.outputs).iter().map(|(i, o)| (i + 1) * o).sum();
        Ok(Mlp {
            shape,
            hidden,
            param_len,
            groups: [ParamGroup { name: "weights", start: 0, end: param_len }],
            z: [[[T::zero(); W]; MAX_HIDDEN]; BATCH],
            a: [[[T::zero(); W]; MAX_HIDDEN]; BATCH],
        })
    }

    /// The shape. A network of three hidden layers ([`Mlp::with_hidden`]) reports its first two here; its
    /// widths are [`Mlp::hidden`].
    pub fn shape(&self) -> &MlpShape {
        &self.shape
    }

    /// The hidden widths.
    pub fn hidden(&self) -> &[usize] {
        &self.hidden
    }

    fn layers(&self) -> Vec<(usize, usize), { MAX_HIDDEN + 1 }> {
        layers_of(self.shape.inputs, &self.hidden, self.shape.outputs)
    }

    fn run(&mut self, params: &[T], obs: &[T], out: &mut [T]) {
        let layers = self.layers();
        let k = layers.len();
        let mut off = 0;
        for (li, &(fi, fo)) in layers.iter().enumerate() {
            let (w, rest) = params[off..].split_at(fi * fo);
            let b = &rest[..fo];
            off += (fi + 1) * fo;
            let last = li + 1 == k;
            for o in 0..fo {
                let input: &[T] = if li == 0 { obs } else { &self.a[0][li - 1][..fi] };
                let s = w[o * fi..(o + 1) * fi].iter().zip(input).fold(b[o], |acc, (wi, xi)| acc + *wi * *xi);
                if last {
                    out[o] = s;
                } else {
                    self.z[0][li][o] = s;
                    self.a[0][li][o] = self.shape.activation.apply(s);
                }
            }
        }
    }

    /// [`run`](Self::run) for `count ≤ BATCH` samples side by side, each in its lane: every output's sum runs
    /// over the inputs in the same order as `run`'s, so each sample gets `run`'s bits, but the lanes are
    /// independent chains of additions that the CPU overlaps (and the compiler packs into vectors), where one
    /// sample's sum waits on each addition in turn.
    fn run_batch(&mut self, params: &[T], obs: &[T], count: usize, out: &mut [T]) {
        let layers = self.layers();
        let k = layers.len();
        let (d, nout) = (self.shape.inputs, self.shape.outputs);
        // The layer's input, transposed: x[i][lane]. Unused lanes stay 0.
        let mut x = [[T::zero(); BATCH]; W];
        for s in 0..count {
            for i in 0..d {
                x[i][s] = obs[s * d + i];
            }
        }
        let mut off = 0;
        for (li, &(fi, fo)) in layers.iter().enumerate() {
            let (w, rest) = params[off..].split_at(fi * fo);
            let b = &rest[..fo];
            off += (fi + 1) * fo;
            let last = li + 1 == k;
            for o in 0..fo {
                let mut acc = [b[o]; BATCH];
                for (wi, xi) in w[o * fi..(o + 1) * fi].iter().zip(&x[..fi]) {
                    for (a, v) in acc.iter_mut().zip(xi) {
                        *a = *a + *wi * *v;
                    }
                }
                for s in 0..count {
                    if last {
                        out[s * nout + o] = acc[s];
                    } else {
                        self.z[s][li][o] = acc[s];
                        self.a[s][li][o] = self.shape.activation.apply(acc[s]);
                    }
                }
            }
            if !last {
                for (s, a) in self.a.iter().enumerate().take(count) {
                    for (o, &v) in a[li][..fo].iter().enumerate() {
                        x[o][s] = v;
                    }
                }
            }
        }
    }

    /// The backward pass of the sample in `lane` (its forward pass just ran): adds `Σ δ·∂out/∂params` to
    /// `grad`, `delta` holding dL/dout on entry (and scratch after).
    fn backward(&self, params: &[T], obs: &[T], lane: usize, delta: &mut [T; W], grad: &mut [T]) {
        let layers = self.layers();
        let k = layers.len();
        let mut offs = [0usize; MAX_HIDDEN + 1];
        for li in 1..k {
            offs[li] = offs[li - 1] + (layers[li - 1].0 + 1) * layers[li - 1].1;
        }
        let (z, a) = (&self.z[lane], &self.a[lane]);
        for li in (0..k).rev() {
            let (fi, fo) = layers[li];
            let off = offs[li];
            let input: &[T] = if li == 0 { obs } else { &a[li - 1][..fi] };
            let mut prev = [T::zero(); W];
            for o in 0..fo {
                let d = delta[o];
                for i in 0..fi {
                    grad[off + o * fi + i] = grad[off + o * fi + i] + d * input[i];
                    prev[i] = prev[i] + d * params[off + o * fi + i];
                }
                grad[off + fi * fo + o] = grad[off + fi * fo + o] + d;
            }
            if li > 0 {
                for i in 0..fi {
                    delta[i] = prev[i] * self.shape.activation.derivative(z[li - 1][i], a[li - 1][i]);
                }
            }
        }
    }

    /// Checks a batch's slices: `count ≤ BATCH` rows of observations and outputs.
    fn check_batch(&self, params: &[T], obs: &[T], count: usize, out: &[T]) -> Result<()> {
        let (d, k) = (self.shape.inputs, self.shape.outputs);
        if params.len() != self.param_len {
            return Err(Error::LengthMismatch { got: params.len(), expected: self.param_len });
        }
        if obs.len() < count * d {
            return Err(Error::LengthMismatch { got: obs.len(), expected: count * d });
        }
        if out.len() < count * k {
            return Err(Error::LengthMismatch { got: out.len(), expected: count * k });
        }
        obs[..count * d].chunks_exact(d.max(1)).try_for_each(|o| check_observation(o, d))
    }

    fn check(&self, params: &[T], obs: &[T], out: &[T]) -> Result<()> {
        if params.len() != self.param_len {
            return Err(Error::LengthMismatch { got: params.len(), expected: self.param_len });
        }
        if out.len() < self.shape.outputs {
            return Err(Error::LengthMismatch { got: out.len(), expected: self.shape.outputs });
        }
        check_observation(obs, self.shape.inputs)
    }
}

impl<T: Real, const W: usize> Model<T> for Mlp<T, W> {
    fn input_len(&self) -> usize {
        self.shape.inputs
    }
    fn output_len(&self) -> usize {
        self.shape.outputs
    }
    fn param_len(&self) -> usize {
        self.param_len
    }
    fn groups(&self) -> &[ParamGroup] {
        &self.groups
    }

    fn init(&self, params: &mut [T], rng: &mut DefaultRng) -> Result<()> {
        if params.len() != self.param_len() {
            return Err(Error::LengthMismatch { got: params.len(), expected: self.param_len() });
        }
        let mut off = 0;
        for &(fi, fo) in &self.layers() {
            let limit = libm::sqrt(6.0 / (fi + fo) as f64);
            for p in &mut params[off..off + fi * fo] {
                *p = uniform(rng, -limit, limit);
            }
            for p in &mut params[off + fi * fo..off + (fi + 1) * fo] {
                *p = T::zero();
            }
            off += (fi + 1) * fo;
        }
        Ok(())
    }

    fn forward(&mut self, params: &[T], obs: &[T], out: &mut [T], _rng: &mut DefaultRng) -> Result<()> {
        self.check(params, obs, out)?;
        self.run(params, obs, out);
        Ok(())
    }

    fn forward_vjp(
        &mut self,
        params: &[T],
        obs: &[T],
        out: &mut [T],
        loss_grad: &mut dyn FnMut(&[T], &mut [T]),
        grad: &mut [T],
        _rng: &mut DefaultRng,
    ) -> Result<()> {
        self.check(params, obs, out)?;
        if grad.len() != self.param_len() {
            return Err(Error::LengthMismatch { got: grad.len(), expected: self.param_len() });
        }
        self.run(params, obs, out);
        // δ of the current layer's outputs; starts as dL/dout.
        let mut delta = [T::zero(); W];
        loss_grad(&out[..self.shape.outputs], &mut delta[..self.shape.outputs]);
        self.backward(params, obs, 0, &mut delta, grad);
        Ok(())
    }

    fn forward_batch(
        &mut self,
        params: &[T],
        obs: &[T],
        count: usize,
        out: &mut [T],
        _rng: &mut DefaultRng,
    ) -> Result<()> {
        self.check_batch(params, obs, count, out)?;
        let (d, k) = (self.shape.inputs, self.shape.outputs);
        for c0 in (0..count).step_by(BATCH) {
            let m = BATCH.min(count - c0);
            self.run_batch(params, &obs[c0 * d..(c0 + m) * d], m, &mut out[c0 * k..(c0 + m) * k]);
        }
        Ok(())
    }

    /// The forward passes of up to [`BATCH`] samples side by side, then each sample's backward pass in
    /// turn: the loss callbacks and the gradient's additions come in the order of one sample at a time.
    fn forward_vjp_batch(
        &mut self,
        params: &[T],
        obs: &[T],
        count: usize,
        out: &mut [T],
        loss_grad: &mut BatchLossGrad<'_, T>,
        grad: &mut [T],
        _rng: &mut DefaultRng,
    ) -> Result<()> {
        self.check_batch(params, obs, count, out)?;
        if grad.len() != self.param_len() {
            return Err(Error::LengthMismatch { got: grad.len(), expected: self.param_len() });
        }
        let (d, k) = (self.shape.inputs, self.shape.outputs);
        for c0 in (0..count).step_by(BATCH) {
            let m = BATCH.min(count - c0);
            self.run_batch(params, &obs[c0 * d..(c0 + m) * d], m, &mut out[c0 * k..(c0 + m) * k]);
            for s in 0..m {
                let mut delta = [T::zero(); W];
                loss_grad(c0 + s, &out[(c0 + s) * k..(c0 + s + 1) * k], &mut delta[..k]);
                self.backward(params, &obs[(c0 + s) * d..(c0 + s + 1) * d], s, &mut delta, grad);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape(inputs: usize, hidden: [usize; 2], outputs: usize) -> MlpShape {
        MlpShape { inputs, hidden, outputs, activation: Activation::Tanh }
    }

    #[test]
    fn parameter_counts_match_seed_003() {
        assert_eq!(shape(4, [13, 0], 2).param_len(), 93);
        assert_eq!(shape(4, [13, 0], 4).param_len(), 121);
        assert_eq!(shape(5, [13, 0], 4).param_len(), 134);
        assert_eq!(shape(6, [13, 0], 4).param_len(), 147);
        assert_eq!(shape(7, [13, 0], 4).param_len(), 160);
        assert_eq!(shape(8, [13, 0], 4).param_len(), 173);
        assert_eq!(shape(4, [9, 4], 2).param_len(), 95);
    }

    #[test]
    fn seed_002_and_004_parameter_counts() {
        // Seed 002: 4-12(tanh)-2 = 86; the shared body with policy (2) and value (1) outputs 60 + 26 + 13 = 99
        // (its text says 89, its breakdown sums to 99).
        assert_eq!(shape(4, [12, 0], 2).param_len(), 86);
        assert_eq!(shape(4, [12, 0], 3).param_len(), 99);
        // Seed 004's LunarLander networks: 3 × 128 hidden, 4 actions (actor) and 1 value (critic).
        let actor = Mlp::<f32, 128>::with_hidden(8, &[128, 128, 128], 4, Activation::Tanh).unwrap();
        assert_eq!(actor.param_len(), 9 * 128 + 2 * 129 * 128 + 129 * 4);
        assert_eq!(actor.hidden(), &[128, 128, 128]);
        let two = Mlp::<f64, 16>::with_hidden(4, &[9, 4], 2, Activation::Tanh).unwrap();
        assert_eq!((two.param_len(), *two.shape()), (95, shape(4, [9, 4], 2)));
        assert!(Mlp::<f64, 16>::with_hidden(4, &[], 2, Activation::Tanh).is_err());
        assert!(Mlp::<f64, 16>::with_hidden(4, &[4, 4, 4, 4], 2, Activation::Tanh).is_err());
        assert!(Mlp::<f64, 16>::with_hidden(4, &[4, 17, 4], 2, Activation::Tanh).is_err());
        assert!(Mlp::<f64, 16>::with_hidden(4, &[4, 0, 4], 2, Activation::Tanh).is_err());
    }

    #[test]
    fn three_hidden_layers_backpropagate_exactly() {
        let mut m = Mlp::<f64, 8>::with_hidden(3, &[5, 4, 6], 2, Activation::Tanh).unwrap();
        let mut rng = crate::sim::rng::seeded(3);
        let mut p = [0.0; 20 + 24 + 30 + 14];
        assert_eq!(m.param_len(), p.len());
        m.init(&mut p, &mut rng).unwrap();
        for (i, x) in p.iter_mut().enumerate() {
            *x += 0.05 * ((i * 7 % 5) as f64 - 2.0);
        }
        let obs = [0.3, -0.7, 1.1];
        let c = [0.9, -0.4];
        let mut out = [0.0; 2];
        let mut grad = [0.0; 88];
        m.forward_vjp(&p, &obs, &mut out, &mut |_o: &[f64], d: &mut [f64]| d.copy_from_slice(&c), &mut grad, &mut rng)
            .unwrap();
        let h = 1e-6;
        for i in 0..p.len() {
            let mut q = p;
            q[i] += h;
            m.forward(&q, &obs, &mut out, &mut rng).unwrap();
            let fp = c[0] * out[0] + c[1] * out[1];
            q[i] -= 2.0 * h;
            m.forward(&q, &obs, &mut out, &mut rng).unwrap();
            let fm = c[0] * out[0] + c[1] * out[1];
            let fd = (fp - fm) / (2.0 * h);
            assert!((grad[i] - fd).abs() <= 1e-7 * fd.abs().max(1.0), "d/dp{i}: {} vs {fd}", grad[i]);
        }
    }

    #[test]
    fn too_wide_is_an_error() {
        assert!(Mlp::<f64, 8>::new(shape(4, [13, 0], 2)).is_err());
        assert!(Mlp::<f64, 16>::new(shape(0, [13, 0], 2)).is_err());
    }
}
