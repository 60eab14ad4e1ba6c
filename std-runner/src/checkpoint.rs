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
use crate::envs::ActionSpace;
use crate::error::{CliError, Result};
use crate::model::{ModelRecord, ModelSpec, ParamsRecord};
use crate::spec::{EstimatorSpec, NoiseSpec, Precision};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The format tag this version writes and reads.
pub const FORMAT: &str = "decohere-checkpoint/1";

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
        let mut c = Self::of_agent(agent, &cfg.agent_spec(), Some(cfg.env))?;
        c.training = Some(cfg.clone());
        c.metrics = metrics;
        Ok(c)
    }

    /// Captures an agent built from `spec`, trained on `env` if it is one of the registry's (an agent trained
    /// from Python on a Gymnasium environment has none: its checkpoint records the shapes only).
    pub fn of_agent(agent: &dyn Agent, spec: &AgentSpec, env: Option<crate::envs::EnvSpec>) -> Result<Self> {
        let outputs = spec.algo.outputs(spec.action_space.outputs(), &spec.model);
        let flat = agent.params();
        if let Some((i, x)) = flat.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            bail!("parameter {} of {} is {x}: training diverged, and a checkpoint cannot hold it", i + 1, flat.len());
        }
        let (model, params) = spec.model.record(spec.inputs, outputs, &flat)?;
        Ok(Checkpoint {
            format: FORMAT.into(),
            algo: agent.algo(),
            model,
            params,
            algo_state: agent.algo_state(),
            env,
            noise: Some(spec.noise),
            estimator: Some(EstimatorSpec(spec.estimator)),
            precision: Some(spec.precision),
            training: None,
            metrics: None,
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

    /// Writes it atomically, pretty-printed. Non-finite parameters (a diverged run) are refused: JSON has no
    /// NaN, and serde_json would write `null`, a file that could not be loaded again.
    pub fn save(&self, path: &Path) -> Result<()> {
        self.flat_params().map_err(|e| CliError(format!("cannot save {}: {e}", path.display())))?;
        let text =
            serde_json::to_string_pretty(self).map_err(|e| CliError(format!("cannot encode checkpoint: {e}")))?;
        crate::io::write_atomic(path, text.as_bytes())
    }

    /// The model spec the record describes.
    pub fn model_spec(&self) -> ModelSpec {
        self.model.spec().0
    }

    /// (inputs, actions) of the model: its outputs less those the algorithm reads besides actions (a critic's
    /// value); for a continuous policy the actions are its action dimensions.
    pub fn io_shape(&self) -> (usize, usize) {
        let (model, inputs, outputs) = self.model.spec();
        let algo = self.algo_spec().unwrap_or_else(|_| AlgoSpec::default_for(self.algo));
        (inputs, algo.actions_of(outputs, &model))
    }

    /// The algorithm with its default hyperparameters (restoring evaluates, it does not resume training),
    /// except what gives the outputs their meaning: a C51 agent's return support, from `algo_state`.
    pub fn algo_spec(&self) -> Result<AlgoSpec> {
        Ok(match AlgoSpec::default_for(self.algo) {
            AlgoSpec::C51(c) => match self.algo_state.get(crate::agent::c51::SUPPORT) {
                Some(s) => AlgoSpec::C51(crate::agent::c51::with_support(c, s)?),
                None => {
                    bail!("a c51 checkpoint needs algo_state.{}: [atoms, v_min, v_max]", crate::agent::c51::SUPPORT)
                }
            },
            spec => spec,
        })
    }

    /// The actions of the environment the agent was trained on; without a recorded environment, as many
    /// discrete actions as the model has policy outputs.
    pub fn action_space(&self) -> Result<ActionSpace> {
        let (_, actions) = self.io_shape();
        let Some(env) = self.env else { return Ok(ActionSpace::Discrete(actions)) };
        let space = env.action_space();
        if space.outputs() != actions {
            bail!("checkpoint env {env} has action space {space}, but its model has {actions} policy outputs");
        }
        Ok(space)
    }

    /// The parameters in the core's flat layout, after checking every array's shape against the model.
    pub fn flat_params(&self) -> Result<Vec<f64>> {
        let flat = self.model.flatten(&self.params)?;
        if flat.iter().any(|x| !x.is_finite()) {
            bail!("checkpoint params contain a non-finite value");
        }
        Ok(flat)
    }

    /// The spec of the agent [`restore`](Self::restore) builds: the stored shapes, and the given noise,
    /// estimator and precision or the stored ones.
    pub fn agent_spec(
        &self,
        noise: Option<NoiseSpec>,
        estimator: Option<EstimatorSpec>,
        precision: Option<Precision>,
        seed: u64,
    ) -> Result<AgentSpec> {
        let (inputs, _) = self.io_shape();
        Ok(AgentSpec {
            algo: self.algo_spec()?,
            model: self.model_spec(),
            inputs,
            action_space: self.action_space()?,
            noise: noise.or(self.noise).unwrap_or(NoiseSpec::NONE),
            estimator: estimator.or(self.estimator).unwrap_or_default().0,
            precision: precision.or(self.precision).unwrap_or_default(),
            seed,
        })
    }

    /// Rebuilds the agent (with the given noise, estimator and precision, or the stored ones).
    pub fn restore(
        &self,
        noise: Option<NoiseSpec>,
        estimator: Option<EstimatorSpec>,
        precision: Option<Precision>,
        seed: u64,
    ) -> Result<Box<dyn Agent>> {
        let mut agent = crate::agent::build(&self.agent_spec(noise, estimator, precision, seed)?)?;
        agent.set_params(&self.flat_params()?)?;
        agent.set_algo_state(&self.algo_state)?;
        Ok(agent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A diverged run's parameters are refused on save, and no file appears.
    #[test]
    fn non_finite_parameters_are_not_saved() {
        let cfg = crate::presets::train_preset("smoke").unwrap();
        let agent = crate::agent::with_agent_stack({
            let cfg = cfg.clone();
            move || {
                let agent = crate::agent::build(&cfg.agent_spec()).unwrap();
                agent.params()
            }
        });
        let inputs = cfg.env.observation_len();
        let outputs = cfg.algo_spec().outputs(cfg.env.action_space().outputs(), &cfg.model);
        let mut flat = agent;
        flat[3] = f64::NAN;
        let (model, params) = cfg.model.record(inputs, outputs, &flat).unwrap();
        let ck = Checkpoint {
            format: FORMAT.into(),
            algo: Algo::Dqn,
            model,
            params,
            algo_state: AlgoState::default(),
            env: Some(cfg.env),
            noise: None,
            estimator: None,
            precision: None,
            training: None,
            metrics: None,
        };
        let dir = std::env::temp_dir().join(format!("decohere-ck-nan-{}", std::process::id()));
        let path = dir.join("checkpoint.json");
        let e = ck.save(&path).unwrap_err();
        // The record's arrays carry the NaN as JSON's `null`, which the shape check refuses.
        assert!(e.0.starts_with("cannot save") && e.0.contains("checkpoint.json"), "{e}");
        assert!(!path.exists());
        let _ = std::fs::remove_dir_all(dir);
    }
}
