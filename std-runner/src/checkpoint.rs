//! The versioned JSON checkpoint (`decohere-checkpoint/1`): a model's shape and parameters in named, shaped
//! arrays so other tools can write one, the algorithm that trained it (and any state of its own), plus the
//! training configuration and metrics. Files without `algo` are DQN's (they predate the field).
//!
//! ```json
//! {"format": "decohere-checkpoint/1",
//!  "model": {"kind": "vqc", "qubits": 4, "layers": 5, "encoding": "tanh", "observables": ["Z0Z1", "Z2Z3"]},
//!  "params": {"theta": [[[rx, ry, rz], …per qubit], …L+1 layers], "lambda": [[…per qubit], …L layers], "w": […]}}
//! {"format": "decohere-checkpoint/1",
//!  "model": {"kind": "mlp", "inputs": 4, "hidden": [13], "outputs": 2, "activation": "tanh"},
//!  "params": {"layers": [{"weights": [[…inputs] …outputs], "bias": […outputs]}, …]}}
//! ```

use crate::agent::{Agent, AgentSpec, Algo, AlgoSpec, AlgoState};
use crate::bail;
use crate::config::TrainConfig;
use crate::error::{CliError, Result};
use crate::model::ModelSpec;
use crate::spec::{EstimatorSpec, NoiseSpec, Precision};
use decohere_core::{Activation, Encoding, Reupload};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The format tag this version writes and reads.
pub const FORMAT: &str = "decohere-checkpoint/1";

/// A model's shape as stored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum ModelRecord {
    /// A re-uploading VQC.
    Vqc {
        /// Qubits (= observation length).
        qubits: usize,
        /// Re-uploading layers.
        layers: usize,
        /// Input squashing.
        encoding: Encoding,
        /// One Pauli string per action.
        observables: Vec<String>,
    },
    /// A dense network.
    Mlp {
        /// Input length.
        inputs: usize,
        /// Hidden widths (one or two).
        hidden: Vec<usize>,
        /// Outputs (actions).
        outputs: usize,
        /// Hidden nonlinearity.
        activation: Activation,
    },
}

/// VQC parameters in the tutorial's shapes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VqcParams {
    /// θ[layer][qubit] = [rx, ry, rz], L+1 layers.
    pub theta: Vec<Vec<[f64; 3]>>,
    /// λ[layer][qubit], L layers.
    pub lambda: Vec<Vec<f64>>,
    /// w[action].
    pub w: Vec<f64>,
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

/// Parameters of either model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ParamsRecord {
    /// VQC.
    Vqc(VqcParams),
    /// MLP.
    Mlp(MlpParams),
}

/// A whole checkpoint file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Always [`FORMAT`].
    pub format: String,
    /// The algorithm that trained the model.
    #[serde(default)]
    pub algo: Algo,
    /// The model's shape.
    pub model: ModelRecord,
    /// Its parameters.
    pub params: ParamsRecord,
    /// What the algorithm keeps besides the parameters (absent when nothing).
    #[serde(default, skip_serializing_if = "AlgoState::is_empty")]
    pub algo_state: AlgoState,
    /// The environment it was trained on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub env: Option<crate::envs::EnvSpec>,
    /// The noise it was trained under.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<NoiseSpec>,
    /// The estimator it was trained with.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator: Option<EstimatorSpec>,
    /// The precision it was trained in.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub precision: Option<Precision>,
    /// The full training configuration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub training: Option<TrainConfig>,
    /// Free-form metrics of the run (episodes, wall time, evaluation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metrics: Option<serde_json::Value>,
}

impl Checkpoint {
    /// Captures an agent trained under `cfg`.
    pub fn capture(agent: &dyn Agent, cfg: &TrainConfig, metrics: Option<serde_json::Value>) -> Result<Self> {
        let inputs = cfg.env.observation_len();
        let actions = cfg.env.action_count();
        let flat = agent.params();
        let (model, params) = match &cfg.model {
            ModelSpec::Vqc { layers, encoding, .. } => {
                let observables = cfg.model.observables(inputs, actions)?.iter().map(|p| p.to_string()).collect();
                let shape = Reupload { qubits: inputs, layers: *layers, encoding: *encoding };
                (
                    ModelRecord::Vqc { qubits: inputs, layers: *layers, encoding: *encoding, observables },
                    ParamsRecord::Vqc(vqc_params(&shape, actions, &flat)),
                )
            }
            ModelSpec::Mlp { hidden, activation } => (
                ModelRecord::Mlp { inputs, hidden: hidden.clone(), outputs: actions, activation: *activation },
                ParamsRecord::Mlp(mlp_params(inputs, hidden, actions, &flat)),
            ),
        };
        Ok(Checkpoint {
            format: FORMAT.into(),
            algo: agent.algo(),
            model,
            params,
            algo_state: agent.algo_state(),
            env: Some(cfg.env),
            noise: Some(cfg.noise),
            estimator: Some(cfg.estimator),
            precision: Some(cfg.precision),
            training: Some(cfg.clone()),
            metrics,
        })
    }

    /// Parses and validates a checkpoint's text.
    pub fn parse(text: &str) -> Result<Self> {
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| CliError(format!("checkpoint is not valid JSON: {e}")))?;
        match v.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            Some(other) => bail!("checkpoint format '{other}' is not supported: expected '{FORMAT}'"),
            None => bail!("checkpoint has no \"format\" field: expected \"format\": \"{FORMAT}\""),
        }
        let c: Checkpoint = serde_json::from_value(v).map_err(|e| CliError(format!("invalid checkpoint: {e}")))?;
        c.flat_params()?;
        Ok(c)
    }

    /// Reads a checkpoint file.
    pub fn load(path: &Path) -> Result<Self> {
        Self::parse(&crate::io::read_text(path)?).map_err(|e| CliError(format!("{}: {e}", path.display())))
    }

    /// Writes it atomically, pretty-printed.
    pub fn save(&self, path: &Path) -> Result<()> {
        let text =
            serde_json::to_string_pretty(self).map_err(|e| CliError(format!("cannot encode checkpoint: {e}")))?;
        crate::io::write_atomic(path, text.as_bytes())
    }

    /// The model spec the record describes.
    pub fn model_spec(&self) -> ModelSpec {
        match &self.model {
            ModelRecord::Vqc { layers, encoding, observables, .. } => {
                ModelSpec::Vqc { layers: *layers, encoding: *encoding, observables: observables.clone() }
            }
            ModelRecord::Mlp { hidden, activation, .. } => {
                ModelSpec::Mlp { hidden: hidden.clone(), activation: *activation }
            }
        }
    }

    /// (inputs, actions) of the model.
    pub fn io_shape(&self) -> (usize, usize) {
        match &self.model {
            ModelRecord::Vqc { qubits, observables, .. } => (*qubits, observables.len()),
            ModelRecord::Mlp { inputs, outputs, .. } => (*inputs, *outputs),
        }
    }

    /// The parameters in the core's flat layout, after checking every array's shape against the model.
    pub fn flat_params(&self) -> Result<Vec<f64>> {
        let mut flat: Vec<f64> = Vec::new();
        match (&self.model, &self.params) {
            (ModelRecord::Vqc { qubits, layers, observables, .. }, ParamsRecord::Vqc(p)) => {
                let (n, l) = (*qubits, *layers);
                if n == 0 || l == 0 {
                    bail!("checkpoint model has qubits = {n}, layers = {l}: both must be at least 1");
                }
                if p.lambda.len() != l || p.lambda.iter().any(|r| r.len() != n) {
                    bail!("checkpoint params.lambda must be {l} layers × {n} qubits");
                }
                if p.theta.len() != l + 1 || p.theta.iter().any(|r| r.len() != n) {
                    bail!("checkpoint params.theta must be {} layers × {n} qubits × 3", l + 1);
                }
                if p.w.len() != observables.len() {
                    bail!("checkpoint params.w has {} entries for {} observables", p.w.len(), observables.len());
                }
                flat.extend(p.lambda.iter().flatten());
                flat.extend(p.theta.iter().flatten().flatten());
                flat.extend(&p.w);
            }
            (ModelRecord::Mlp { inputs, hidden, outputs, .. }, ParamsRecord::Mlp(p)) => {
                let mut sizes = vec![*inputs];
                sizes.extend(hidden);
                sizes.push(*outputs);
                if p.layers.len() != sizes.len() - 1 {
                    bail!("checkpoint params.layers has {} layers, the model has {}", p.layers.len(), sizes.len() - 1);
                }
                for (i, (layer, w)) in p.layers.iter().zip(sizes.windows(2)).enumerate() {
                    if layer.weights.len() != w[1]
                        || layer.weights.iter().any(|r| r.len() != w[0])
                        || layer.bias.len() != w[1]
                    {
                        bail!("checkpoint params.layers[{i}] must have weights {} × {} and bias {}", w[1], w[0], w[1]);
                    }
                    flat.extend(layer.weights.iter().flatten());
                    flat.extend(&layer.bias);
                }
            }
            _ => bail!("checkpoint params do not match model kind"),
        }
        if flat.iter().any(|x| !x.is_finite()) {
            bail!("checkpoint params contain a non-finite value");
        }
        Ok(flat)
    }

    /// Rebuilds the agent (with the given noise, estimator and precision, or the stored ones).
    pub fn restore(
        &self,
        noise: Option<NoiseSpec>,
        estimator: Option<EstimatorSpec>,
        precision: Option<Precision>,
        seed: u64,
    ) -> Result<Box<dyn Agent>> {
        let (inputs, actions) = self.io_shape();
        // The algorithm's default hyperparameters: restoring evaluates, it does not resume training.
        let spec = AgentSpec {
            algo: AlgoSpec::default_for(self.algo),
            model: self.model_spec(),
            inputs,
            actions,
            noise: noise.or(self.noise).unwrap_or(NoiseSpec::NONE),
            estimator: estimator.or(self.estimator).unwrap_or_default().0,
            precision: precision.or(self.precision).unwrap_or_default(),
            seed,
        };
        let mut agent = crate::agent::build(&spec)?;
        agent.set_params(&self.flat_params()?)?;
        agent.set_algo_state(&self.algo_state)?;
        Ok(agent)
    }
}

fn vqc_params(shape: &Reupload, actions: usize, flat: &[f64]) -> VqcParams {
    let (n, l) = (shape.qubits, shape.layers);
    VqcParams {
        lambda: (0..l).map(|li| (0..n).map(|q| flat[shape.lambda_index(li, q)]).collect()).collect(),
        theta: (0..=l)
            .map(|li| (0..n).map(|q| [0, 1, 2].map(|k| flat[shape.theta_index(li, q, k)])).collect())
            .collect(),
        w: flat[shape.param_len()..shape.param_len() + actions].to_vec(),
    }
}

fn mlp_params(inputs: usize, hidden: &[usize], outputs: usize, flat: &[f64]) -> MlpParams {
    let mut sizes = vec![inputs];
    sizes.extend(hidden);
    sizes.push(outputs);
    let mut off = 0;
    let layers = sizes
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
