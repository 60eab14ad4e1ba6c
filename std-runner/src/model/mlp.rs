//! The constrained classical baseline (seed 003's MLP), runner side: its shape, flags, the two compiled
//! sizes, and its checkpoint arrays.

use super::capacity::{MLP_MAX_INPUTS, MLP_OUTPUTS, MLP_WIDE_OUTPUTS, MLP_WIDE_WIDTH, MLP_WIDTH};
use super::{BuildContext, ModelFamily, ModelFlags, ModelOps, ModelVisitor};
use crate::bail;
use crate::error::Result;
use crate::spec::Precision;
use decohere_core::sim::rng::DefaultRng;
use decohere_core::{Activation, Estimator, Mlp, MlpShape, NoiseModel, Real};
use serde::{Deserialize, Serialize};

/// An MLP's shape as a user writes it; inputs and outputs come from the environment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpSpec {
    /// Hidden widths: one to three layers (seed 003: [13], or [9, 4] on CartPole; seed 001: [256, 256, 256]).
    #[serde(default = "default_hidden")]
    pub hidden: Vec<usize>,
    /// Hidden nonlinearity.
    #[serde(default)]
    pub activation: Activation,
}

fn default_hidden() -> Vec<usize> {
    vec![13]
}

impl Default for MlpSpec {
    /// Seed 003's constrained baseline: one hidden layer of 13 tanh units.
    fn default() -> Self {
        MlpSpec { hidden: vec![13], activation: Activation::Tanh }
    }
}

/// An MLP's shape as a checkpoint stores it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpRecord {
    /// Input length.
    pub inputs: usize,
    /// Hidden widths (one to three).
    pub hidden: Vec<usize>,
    /// Outputs (actions).
    pub outputs: usize,
    /// Hidden nonlinearity.
    pub activation: Activation,
}

impl MlpRecord {
    /// Layer widths, input first.
    fn sizes(&self) -> Vec<usize> {
        let mut sizes = vec![self.inputs];
        sizes.extend(&self.hidden);
        sizes.push(self.outputs);
        sizes
    }
}

/// One dense layer: `y = weights · x + bias`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DenseLayer {
    /// weights[out][in].
    pub weights: Vec<Vec<f64>>,
    /// bias[out].
    pub bias: Vec<f64>,
}

/// MLP parameters, input layer first.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpParams {
    /// The dense layers.
    pub layers: Vec<DenseLayer>,
}

impl ModelFamily for MlpSpec {
    type Record = MlpRecord;
    type Params = MlpParams;
    const QUANTUM: bool = false;
    const GROUPS: &'static [&'static str] = &["weights"];

    fn default_shape() -> Self {
        MlpSpec::default()
    }

    fn validate(&self, inputs: usize, outputs: usize) -> Result<()> {
        let hidden = &self.hidden;
        if hidden.is_empty() || hidden.len() > 3 || hidden.iter().any(|&h| h == 0 || h > MLP_WIDE_WIDTH) {
            bail!("hidden = {hidden:?} is not allowed: one to three layers of 1..={MLP_WIDE_WIDTH} units");
        }
        if inputs > MLP_MAX_INPUTS {
            bail!("{inputs} inputs: the MLP is compiled for at most {MLP_MAX_INPUTS}");
        }
        if self.is_wide(outputs) {
            if inputs > SMALL_OBS {
                bail!(
                    "hidden = {hidden:?} with {outputs} outputs needs the wide MLP, compiled for at most {SMALL_OBS} \
                     inputs ({inputs} given): use at most two layers of 1..={MLP_WIDTH} units"
                );
            }
            if outputs > MLP_WIDE_OUTPUTS {
                bail!("{outputs} outputs: the MLP is compiled for at most {MLP_WIDE_OUTPUTS}");
            }
        }
        Ok(())
    }

    fn apply_flags(&mut self, flags: &ModelFlags) -> Result<()> {
        flags.refuse_others("mlp", &["--hidden", "--activation"])?;
        if let Some(h) = &flags.hidden {
            self.hidden = h.clone();
        }
        if let Some(a) = &flags.activation {
            self.activation = match a.as_str() {
                "tanh" => Activation::Tanh,
                "relu" => Activation::Relu,
                _ => bail!("unknown activation '{a}': allowed are tanh, relu"),
            };
        }
        Ok(())
    }

    fn build<V: ModelVisitor>(&self, ctx: &BuildContext<'_>, visitor: V) -> Result<V::Output> {
        match ctx.precision {
            Precision::F64 => compiled::<f64, V>(self, ctx, visitor),
            Precision::F32 => compiled::<f32, V>(self, ctx, visitor),
        }
    }

    fn record(&self, inputs: usize, outputs: usize) -> Result<MlpRecord> {
        Ok(MlpRecord { inputs, hidden: self.hidden.clone(), outputs, activation: self.activation })
    }

    fn from_record(r: &MlpRecord) -> (Self, usize, usize) {
        (MlpSpec { hidden: r.hidden.clone(), activation: r.activation }, r.inputs, r.outputs)
    }

    fn params_record(r: &MlpRecord, flat: &[f64]) -> MlpParams {
        let mut off = 0;
        let layers = r
            .sizes()
            .windows(2)
            .map(|w| {
                let (fi, fo) = (w[0], w[1]);
                let weights = (0..fo).map(|o| flat[off + o * fi..off + (o + 1) * fi].to_vec()).collect();
                let bias = flat[off + fi * fo..off + fi * fo + fo].to_vec();
                off += (fi + 1) * fo;
                DenseLayer { weights, bias }
            })
            .collect();
        MlpParams { layers }
    }

    fn flatten(r: &MlpRecord, p: &MlpParams) -> Result<Vec<f64>> {
        let sizes = r.sizes();
        if p.layers.len() != sizes.len() - 1 {
            bail!("checkpoint params.layers has {} layers, the model has {}", p.layers.len(), sizes.len() - 1);
        }
        let mut flat = Vec::new();
        for (i, (layer, w)) in p.layers.iter().zip(sizes.windows(2)).enumerate() {
            if layer.weights.len() != w[1]
                || layer.weights.iter().any(|row| row.len() != w[0])
                || layer.bias.len() != w[1]
            {
                bail!("checkpoint params.layers[{i}] must have weights {} × {} and bias {}", w[1], w[0], w[1]);
            }
            flat.extend(layer.weights.iter().flatten());
            flat.extend(&layer.bias);
        }
        Ok(flat)
    }
}

/// Observation capacity of small MLPs (CartPole, Acrobot, FrozenLake positions).
const SMALL_OBS: usize = 16;

impl MlpSpec {
    /// Whether the network needs the wide compiled size: three layers, a layer over [`MLP_WIDTH`], or more
    /// outputs than the small sizes hold (a C51 network's actions × atoms).
    fn is_wide(&self, outputs: usize) -> bool {
        self.hidden.len() > 2 || self.hidden.iter().any(|&h| h > MLP_WIDTH) || outputs > MLP_OUTPUTS
    }
}

fn compiled<T: Real, V: ModelVisitor>(spec: &MlpSpec, ctx: &BuildContext<'_>, visitor: V) -> Result<V::Output> {
    if spec.is_wide(ctx.outputs) {
        // Seed 001's C51 networks: 3 × 256 (and 3 × 600) on Acrobot's 6 inputs with 3 × 51 outputs.
        const P: usize = (SMALL_OBS + 1) * MLP_WIDE_WIDTH
            + 2 * (MLP_WIDE_WIDTH + 1) * MLP_WIDE_WIDTH
            + (MLP_WIDE_WIDTH + 1) * MLP_WIDE_OUTPUTS;
        let mlp = Mlp::<T, MLP_WIDE_WIDTH>::with_hidden(ctx.inputs, &spec.hidden, ctx.outputs, spec.activation)?;
        return visitor.visit::<T, _, P, SMALL_OBS>(mlp);
    }
    let shape = MlpShape {
        inputs: ctx.inputs,
        hidden: [spec.hidden[0], spec.hidden.get(1).copied().unwrap_or(0)],
        outputs: ctx.outputs,
        activation: spec.activation,
    };
    // Two sizes, so small inputs do not carry a 256-input replay buffer.
    if ctx.inputs <= SMALL_OBS {
        const P: usize = (SMALL_OBS + 1) * MLP_WIDTH + (MLP_WIDTH + 1) * MLP_WIDTH + (MLP_WIDTH + 1) * 8;
        visitor.visit::<T, _, P, SMALL_OBS>(Mlp::<T, MLP_WIDTH>::new(shape)?)
    } else {
        const P: usize = (MLP_MAX_INPUTS + 1) * MLP_WIDTH + (MLP_WIDTH + 1) * MLP_WIDTH + (MLP_WIDTH + 1) * 8;
        visitor.visit::<T, _, P, MLP_MAX_INPUTS>(Mlp::<T, MLP_MAX_INPUTS>::new(shape)?)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_shapes_and_foreign_flags_are_named() {
        let e = MlpSpec { hidden: vec![0], ..MlpSpec::default() }.validate(4, 2).unwrap_err();
        assert!(e.0.contains("hidden = [0]"), "{e}");
        let flags = ModelFlags { layers: Some(3), ..ModelFlags::default() };
        let e = MlpSpec::default().apply_flags(&flags).unwrap_err();
        assert_eq!(e.0, "--layers does not apply to --model mlp: its flags are --hidden, --activation");
    }
}
