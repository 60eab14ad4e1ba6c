//! An agent of any algorithm and model, driven from Python step by step (`act`, `observe`, `end_episode`) or
//! an episode at a time on a decohere environment. It lives on its own thread ([`Worker`]); every value
//! crosses at f64, as the CLI's agents do, so the same calls give the CLI's bits.

use crate::env::{action_of, space_tuple, Env};
use crate::errors::{bad, internal, OrValueError};
use crate::worker::Worker;
use decohere::agent::{run_episode, Agent as RunnerAgent, AgentSpec, Mode, Transition};
use decohere::checkpoint::Checkpoint;
use decohere::config::TrainConfig;
use decohere::envs::{Action, ActionSpace, EnvSpec};
use decohere::error::Result;
use decohere::spec::{EstimatorSpec, NoiseSpec, Precision};
use pyo3::prelude::*;
use pyo3::IntoPyObjectExt;
use serde_json::Value;

/// What the agent's thread owns.
struct Held {
    agent: Box<dyn RunnerAgent>,
    spec: AgentSpec,
    /// The registry environment it is for, if any (its checkpoint names it, and `decohere eval` can run it).
    env: Option<EnvSpec>,
    /// The whole configuration, when it came from one.
    cfg: Option<TrainConfig>,
}

/// Overlays `over` on `base`, key by key inside tables (a preset's `dqn` section keeps the keys not given).
fn merge(base: &mut Value, over: Value) {
    match (base, over) {
        (Value::Object(b), Value::Object(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) if slot.is_object() && v.is_object() => merge(slot, v),
                    _ => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, o) => *b = o,
    }
}

fn parse_mode(mode: &str) -> PyResult<Mode> {
    match mode {
        "train" => Ok(Mode::Train),
        "greedy" => Ok(Mode::Greedy),
        "sample" => Ok(Mode::Sample),
        _ => Err(bad(format!("mode '{mode}' is not known: allowed are train, greedy, sample"))),
    }
}

fn parse_space(space: (String, usize, f64, f64)) -> PyResult<ActionSpace> {
    match space {
        (kind, n, _, _) if kind == "discrete" => {
            if n == 0 {
                return Err(bad("action space Discrete(0): an agent needs at least one action"));
            }
            Ok(ActionSpace::Discrete(n))
        }
        (kind, dim, low, high) if kind == "box" => {
            if dim == 0 || !(low.is_finite() && high.is_finite() && low < high) {
                return Err(bad(format!(
                    "action space Box({low}, {high}, ({dim},)) is not usable: a continuous policy needs finite \
                     bounds low < high and at least one dimension"
                )));
            }
            Ok(ActionSpace::Continuous { dim, low, high })
        }
        (kind, ..) => Err(bad(format!("action space kind '{kind}' is not known: allowed are discrete, box"))),
    }
}

/// The full configuration: a preset's (or the defaults') with `overrides` laid over it. Without an `env`
/// (a Gymnasium environment outside the registry) a placeholder stands in for parsing only.
fn resolve(preset: Option<&str>, overrides: &str) -> PyResult<(TrainConfig, bool)> {
    let over: Value = serde_json::from_str(overrides).map_err(|e| bad(format!("config is not valid JSON: {e}")))?;
    if !over.is_object() {
        return Err(bad("config must be a dict of TrainConfig keys"));
    }
    let mut base = match preset {
        Some(name) => serde_json::to_value(decohere::presets::train_preset(name).py()?)
            .map_err(|e| bad(format!("cannot read preset {name}: {e}")))?,
        None => serde_json::json!({ "episodes": 1, "model": { "kind": "vqc" } }),
    };
    let has_env = over.get("env").is_some() || preset.is_some();
    merge(&mut base, over);
    if !has_env {
        merge(&mut base, serde_json::json!({ "env": "CartPole-v1" }));
    }
    let cfg: TrainConfig = serde_json::from_value(base)
        .map_err(|e| bad(format!("invalid config: {}", decohere::config::one_line(&e.to_string()))))?;
    Ok((cfg, has_env))
}

/// A decohere agent (native half; `decohere.Agent` wraps it).
#[pyclass(module = "decohere._native")]
pub struct Agent {
    worker: Worker<Held>,
    inputs: usize,
    space: ActionSpace,
    algo: String,
    param_len: usize,
    env: Option<EnvSpec>,
}

impl Agent {
    fn start(held: impl FnOnce() -> Result<Held> + Send + 'static) -> PyResult<Self> {
        let worker = Worker::spawn("agent", held).map_err(|e| match e {
            Ok(e) => crate::errors::value_error(e),
            Err(msg) => pyo3::exceptions::PyRuntimeError::new_err(msg),
        })?;
        let (inputs, space, algo, param_len, env) = worker
            .call(|h| (h.spec.inputs, h.spec.action_space, h.agent.algo().to_string(), h.agent.param_len(), h.env))
            .ok_or_else(|| internal("agent"))?;
        Ok(Agent { worker, inputs, space, algo, param_len, env })
    }

    fn call<R: Send + 'static>(&self, f: impl FnOnce(&mut Held) -> R + Send + 'static) -> PyResult<R> {
        self.worker.call(f).ok_or_else(|| internal("agent"))
    }

    /// Checks a transition's observations and reward; the action in the runner's form.
    fn check_transition(&self, obs: &[f64], action: &Bound<'_, PyAny>, reward: f64, next: &[f64]) -> PyResult<Action> {
        self.check_obs("obs", obs)?;
        self.check_obs("next_obs", next)?;
        if !reward.is_finite() {
            return Err(bad(format!("reward is {reward}: rewards must be finite")));
        }
        action_of(self.space, action)
    }

    fn check_obs(&self, what: &str, obs: &[f64]) -> PyResult<()> {
        if obs.len() != self.inputs {
            return Err(bad(format!("{what} has {} values, the agent takes {}", obs.len(), self.inputs)));
        }
        if let Some(x) = obs.iter().find(|x| !x.is_finite()) {
            return Err(bad(format!("{what} contains {x}: observations must be finite")));
        }
        Ok(())
    }
}

#[pymethods]
impl Agent {
    /// Builds an agent from a configuration: `preset` (a `decohere train --preset` name) or the defaults, with
    /// `config` (JSON of TrainConfig keys: `algo`, `model`, `noise`, `estimator`, `precision`, the algorithm's
    /// section, `seed`, `env`) laid over it. For an environment outside the registry give `inputs` and
    /// `action_space` (`("discrete", n, 0, 0)` or `("box", dim, low, high)`) instead of `env`.
    #[staticmethod]
    #[pyo3(signature = (config, preset = None, inputs = None, action_space = None))]
    fn from_config(
        config: &str,
        preset: Option<&str>,
        inputs: Option<usize>,
        action_space: Option<(String, usize, f64, f64)>,
    ) -> PyResult<Self> {
        let (cfg, has_env) = resolve(preset, config)?;
        let mut spec = cfg.agent_spec();
        let env = if has_env {
            cfg.validate().py()?;
            if let Some(n) = inputs.filter(|&n| n != spec.inputs) {
                return Err(bad(format!(
                    "the environment has {n} observation values, but env {} has {}",
                    cfg.env, spec.inputs
                )));
            }
            Some(cfg.env)
        } else {
            let Some(n) = inputs else {
                return Err(bad("give either env (a decohere environment name) or inputs and action_space"));
            };
            let Some(space) = action_space else {
                return Err(bad("give either env (a decohere environment name) or inputs and action_space"));
            };
            if n == 0 {
                return Err(bad("inputs = 0: an agent needs at least one observation value"));
            }
            spec.inputs = n;
            spec.action_space = parse_space(space)?;
            spec.algo.validate().py()?;
            None
        };
        Agent::start(move || Ok(Held { agent: decohere::agent::build(&spec)?, spec, env, cfg: Some(cfg) }))
    }

    /// Restores a checkpoint written by `decohere train`, `decohere.Agent.save` or another tool, for
    /// evaluation or further training with the algorithm's default hyperparameters; `noise` (JSON),
    /// `estimator` and `precision` replace the stored ones.
    #[staticmethod]
    #[pyo3(signature = (path, noise = None, estimator = None, precision = None, seed = 0))]
    fn load(
        path: &str,
        noise: Option<&str>,
        estimator: Option<&str>,
        precision: Option<&str>,
        seed: u64,
    ) -> PyResult<Self> {
        let ck = Checkpoint::load(std::path::Path::new(path)).py()?;
        let noise: Option<NoiseSpec> =
            noise.map(|n| serde_json::from_str(n).map_err(|e| bad(format!("invalid noise: {e}")))).transpose()?;
        if let Some(n) = &noise {
            n.validate().py()?;
        }
        let estimator: Option<EstimatorSpec> = estimator.map(str::parse::<EstimatorSpec>).transpose().py()?;
        let precision: Option<Precision> = precision.map(str::parse::<Precision>).transpose().py()?;
        Agent::start(move || {
            let spec = ck.agent_spec(noise, estimator, precision, seed)?;
            let agent = ck.restore(noise, estimator, precision, seed)?;
            Ok(Held { agent, spec, env: ck.env, cfg: ck.training.clone() })
        })
    }

    /// Chooses an action for `obs` (`mode`: train, greedy or sample): an int, or a list of floats for a
    /// continuous policy.
    #[pyo3(signature = (obs, mode = "train"))]
    fn act(&self, py: Python<'_>, obs: Vec<f64>, mode: &str) -> PyResult<Py<PyAny>> {
        self.check_obs("obs", &obs)?;
        let mode = parse_mode(mode)?;
        let a = self.call(move |h| h.agent.act(&obs, mode))?.py()?;
        match a {
            Action::Discrete(i) => i.into_py_any(py),
            Action::Continuous(v) => v.into_py_any(py),
        }
    }

    /// Records one transition and learns when the algorithm's schedule says so; the loss of that update.
    #[pyo3(signature = (obs, action, reward, next_obs, terminated, truncated = false))]
    #[allow(clippy::too_many_arguments)]
    fn observe(
        &self,
        obs: Vec<f64>,
        action: &Bound<'_, PyAny>,
        reward: f64,
        next_obs: Vec<f64>,
        terminated: bool,
        truncated: bool,
    ) -> PyResult<Option<f64>> {
        let action = self.check_transition(&obs, action, reward, &next_obs)?;
        self.call(move |h| {
            h.agent.observe(&Transition {
                obs: &obs,
                action: &action,
                reward,
                next_obs: &next_obs,
                terminated,
                truncated,
            })
        })?
        .py()
    }

    /// `observe` then, unless the episode ended, `act(next_obs, "train")`, in one hand-off to the agent's
    /// thread (what `decohere.train` calls per step): `(loss, next action or None)`.
    #[pyo3(signature = (obs, action, reward, next_obs, terminated, truncated = false))]
    #[allow(clippy::too_many_arguments)]
    fn observe_act(
        &self,
        py: Python<'_>,
        obs: Vec<f64>,
        action: &Bound<'_, PyAny>,
        reward: f64,
        next_obs: Vec<f64>,
        terminated: bool,
        truncated: bool,
    ) -> PyResult<(Option<f64>, Py<PyAny>)> {
        let action = self.check_transition(&obs, action, reward, &next_obs)?;
        let (loss, next) = self
            .call(move |h| -> Result<(Option<f64>, Option<Action>)> {
                let t = Transition { obs: &obs, action: &action, reward, next_obs: &next_obs, terminated, truncated };
                let loss = h.agent.observe(&t)?;
                let next = if terminated || truncated { None } else { Some(h.agent.act(&next_obs, Mode::Train)?) };
                Ok((loss, next))
            })?
            .py()?;
        let next = match next {
            None => py.None(),
            Some(Action::Discrete(i)) => i.into_py_any(py)?,
            Some(Action::Continuous(v)) => v.into_py_any(py)?,
        };
        Ok((loss, next))
    }

    /// Closes a training episode (ε decay, episodic updates); the loss of an update it made.
    fn end_episode(&self) -> PyResult<Option<f64>> {
        self.call(|h| h.agent.end_episode())?.py()
    }

    /// Runs one whole episode on a decohere environment in Rust (`train` or `greedy`): exactly what
    /// `decohere train` does per episode. Returns `(return, steps, terminated, mean_loss, updates)`.
    #[pyo3(signature = (env, mode = "train"))]
    fn run_episode(&self, env: &mut Env, mode: &str) -> PyResult<(f64, usize, bool, f64, usize)> {
        let mode = parse_mode(mode)?;
        if mode == Mode::Sample {
            return Err(bad("mode 'sample' is for act; an episode runs in train or greedy mode"));
        }
        if env.spec.observation_len() != self.inputs || env.spec.action_space() != self.space {
            return Err(bad(format!(
                "env {} (observation length {}, action space {}) does not fit the agent (observation length {}, \
                 action space {})",
                env.spec,
                env.spec.observation_len(),
                env.spec.action_space(),
                self.inputs,
                self.space
            )));
        }
        let mut moved = env.env.clone();
        let (s, back) = self.call(move |h| {
            let s = run_episode(&mut *h.agent, &mut moved, mode);
            (s, moved)
        })?;
        env.env = back;
        let s = s.py()?;
        Ok((s.episode_return, s.steps, s.terminated, s.mean_loss, s.updates))
    }

    /// The model's outputs for `obs`: Q-values, π(·|obs), or a continuous policy's mean.
    fn outputs(&self, obs: Vec<f64>) -> PyResult<Vec<f64>> {
        self.check_obs("obs", &obs)?;
        self.call(move |h| h.agent.outputs(&obs))?.py()
    }

    /// `⟨O_a⟩` of a quantum model, `None` for a classical one.
    fn expectations(&self, obs: Vec<f64>) -> PyResult<Option<Vec<f64>>> {
        self.check_obs("obs", &obs)?;
        self.call(move |h| h.agent.expectations(&obs))?.py()
    }

    /// The critic's V(obs), where the algorithm has one.
    fn value(&self, obs: Vec<f64>) -> PyResult<Option<f64>> {
        self.check_obs("obs", &obs)?;
        self.call(move |h| h.agent.value(&obs))?.py()
    }

    /// The parameters, in the core's flat layout.
    fn params(&self) -> PyResult<Vec<f64>> {
        self.call(|h| h.agent.params())
    }

    /// Loads parameters (and the algorithm's copies of them, e.g. DQN's target network).
    fn set_params(&self, params: Vec<f64>) -> PyResult<()> {
        if params.len() != self.param_len {
            return Err(bad(format!("params has {} values, the model has {}", params.len(), self.param_len)));
        }
        if let Some(x) = params.iter().find(|x| !x.is_finite()) {
            return Err(bad(format!("params contains {x}: parameters must be finite")));
        }
        self.call(move |h| h.agent.set_params(&params))?.py()
    }

    /// The algorithm's own numbers (DQN: epsilon).
    fn stats(&self) -> PyResult<Vec<(String, f64)>> {
        self.call(|h| h.agent.stats().into_iter().map(|(n, v)| (n.to_string(), v)).collect())
    }

    /// Changes the noise (JSON of a noise section, e.g. `{"p": 0.003}`).
    fn set_noise(&self, noise: &str) -> PyResult<()> {
        let n: NoiseSpec = serde_json::from_str(noise).map_err(|e| bad(format!("invalid noise: {e}")))?;
        n.validate().py()?;
        self.call(move |h| {
            h.spec.noise = n;
            h.agent.set_noise(&n)
        })?
        .py()
    }

    /// Changes the estimator (`exact`, `trajectories:N`, `shots:N`).
    fn set_estimator(&self, estimator: &str) -> PyResult<()> {
        let e = estimator.parse::<EstimatorSpec>().py()?;
        self.call(move |h| {
            h.spec.estimator = e.0;
            h.agent.set_estimator(e.0)
        })?
        .py()
    }

    /// The checkpoint JSON (`decohere-checkpoint/1`) of the agent as it is now; `metrics` (JSON) is stored.
    #[pyo3(signature = (metrics = None))]
    fn checkpoint(&self, metrics: Option<&str>) -> PyResult<String> {
        let metrics: Option<Value> = metrics
            .map(|m| serde_json::from_str(m).map_err(|e| bad(format!("metrics is not valid JSON: {e}"))))
            .transpose()?;
        let ck = self
            .call(move |h| -> Result<Checkpoint> {
                let mut ck = Checkpoint::of_agent(&*h.agent, &h.spec, h.env)?;
                // A configuration names an environment; for one outside the registry it would name the stand-in.
                ck.training = h.env.and(h.cfg.clone());
                ck.metrics = metrics;
                Ok(ck)
            })?
            .py()?;
        serde_json::to_string_pretty(&ck).map_err(|e| bad(format!("cannot write the checkpoint: {e}")))
    }

    /// Writes the checkpoint to `path` (atomically: a crash leaves the old file or the new one).
    #[pyo3(signature = (path, metrics = None))]
    fn save(&self, path: &str, metrics: Option<&str>) -> PyResult<()> {
        let text = self.checkpoint(metrics)?;
        let ck = Checkpoint::parse(&text).py()?;
        ck.save(std::path::Path::new(path)).py()
    }

    /// The configuration it was built from (JSON; without `env` for an environment outside the registry), or
    /// `None` for an agent loaded from a checkpoint that has none.
    fn config(&self) -> PyResult<Option<String>> {
        let (cfg, env) = self.call(|h| (h.cfg.clone(), h.env))?;
        let Some(cfg) = cfg else { return Ok(None) };
        let mut v = serde_json::to_value(&cfg).map_err(|e| bad(format!("cannot write the config: {e}")))?;
        if env.is_none() {
            if let Some(o) = v.as_object_mut() {
                o.remove("env");
                o.remove("eval_env");
            }
        }
        Ok(Some(v.to_string()))
    }

    /// Observation length.
    #[getter]
    fn inputs(&self) -> usize {
        self.inputs
    }

    /// `("discrete", n, 0, 0)` or `("box", dim, low, high)`.
    #[getter]
    fn action_space(&self) -> (&'static str, usize, f64, f64) {
        space_tuple(self.space)
    }

    /// The algorithm's name.
    #[getter]
    fn algo(&self) -> String {
        self.algo.clone()
    }

    /// Number of trainable parameters.
    #[getter]
    fn param_len(&self) -> usize {
        self.param_len
    }

    /// Environment steps trained on.
    #[getter]
    fn steps(&self) -> PyResult<u64> {
        self.call(|h| h.agent.steps())
    }

    /// The registry environment the agent is for, if any.
    #[getter]
    fn env(&self) -> Option<String> {
        self.env.map(|e| e.to_string())
    }
}
