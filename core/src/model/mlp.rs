//! The constrained classical baseline of seed 003: a small dense network with one or two hidden layers,
//! exact backpropagation, and Keras's default initialisation (Glorot-uniform weights, zero biases).

use crate::error::{Error, Result};
use crate::model::{check_observation, Model, ParamGroup};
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

/// A dense network whose every layer is at most `W` wide; parameters are `[W1, b1, W2, b2, (W3, b3)]`,
/// weights row-major `[out][in]`.
pub struct Mlp<T, const W: usize> {
    shape: MlpShape,
    groups: [ParamGroup; 1],
    z: [[T; W]; 2],
    a: [[T; W]; 2],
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
        if shape.outputs > crate::model::MAX_OUTPUTS {
            return Err(Error::CapacityExceeded { capacity: crate::model::MAX_OUTPUTS });
        }
        Ok(Mlp {
            shape,
            groups: [ParamGroup { name: "weights", start: 0, end: shape.param_len() }],
            z: [[T::zero(); W]; 2],
            a: [[T::zero(); W]; 2],
        })
    }

    /// The shape.
    pub fn shape(&self) -> &MlpShape {
        &self.shape
    }

    fn run(&mut self, params: &[T], obs: &[T], out: &mut [T]) {
        let layers = self.shape.layers();
        let k = layers.len();
        let mut off = 0;
        for (li, &(fi, fo)) in layers.iter().enumerate() {
            let (w, rest) = params[off..].split_at(fi * fo);
            let b = &rest[..fo];
            off += (fi + 1) * fo;
            let last = li + 1 == k;
            for o in 0..fo {
                let input: &[T] = if li == 0 { obs } else { &self.a[li - 1][..fi] };
                let s = w[o * fi..(o + 1) * fi].iter().zip(input).fold(b[o], |acc, (wi, xi)| acc + *wi * *xi);
                if last {
                    out[o] = s;
                } else {
                    self.z[li][o] = s;
                    self.a[li][o] = self.shape.activation.apply(s);
                }
            }
        }
    }

    fn check(&self, params: &[T], obs: &[T], out: &[T]) -> Result<()> {
        if params.len() != self.shape.param_len() {
            return Err(Error::LengthMismatch { got: params.len(), expected: self.shape.param_len() });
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
        self.shape.param_len()
    }
    fn groups(&self) -> &[ParamGroup] {
        &self.groups
    }

    fn init(&self, params: &mut [T], rng: &mut DefaultRng) -> Result<()> {
        if params.len() != self.param_len() {
            return Err(Error::LengthMismatch { got: params.len(), expected: self.param_len() });
        }
        let mut off = 0;
        for &(fi, fo) in &self.shape.layers() {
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
        let layers = self.shape.layers();
        let k = layers.len();
        // δ of the current layer's outputs; starts as dL/dout.
        let mut delta = [T::zero(); W];
        loss_grad(&out[..self.shape.outputs], &mut delta[..self.shape.outputs]);
        let mut offs = [0usize; 3];
        for li in 1..k {
            offs[li] = offs[li - 1] + (layers[li - 1].0 + 1) * layers[li - 1].1;
        }
        for li in (0..k).rev() {
            let (fi, fo) = layers[li];
            let off = offs[li];
            let input: &[T] = if li == 0 { obs } else { &self.a[li - 1][..fi] };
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
                    delta[i] = prev[i] * self.shape.activation.derivative(self.z[li - 1][i], self.a[li - 1][i]);
                }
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
    fn too_wide_is_an_error() {
        assert!(Mlp::<f64, 8>::new(shape(4, [13, 0], 2)).is_err());
        assert!(Mlp::<f64, 16>::new(shape(0, [13, 0], 2)).is_err());
    }
}
