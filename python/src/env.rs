//! decohere's environments for Python: one environment ([`Env`]) and N stepped in one call ([`VecEnv`]).
//! They are plain data (no big inline state), so they run on the caller's thread.

use crate::errors::{bad, OrValueError};
use decohere::envs::{Action, ActionSpace, AnyEnv, EnvSpec};
use decohere::error::CliError;
use decohere_core::{EnvError, Environment};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;

/// Parses a registry name, naming the allowed forms.
pub fn parse_spec(name: &str) -> PyResult<EnvSpec> {
    name.parse::<EnvSpec>().map_err(|e| crate::errors::value_error(CliError::from(e)))
}

/// Turns a Python action (an index, or a sequence of floats for a continuous space) into the runner's.
pub fn action_of(space: ActionSpace, action: &Bound<'_, PyAny>) -> PyResult<Action> {
    match space {
        ActionSpace::Discrete(n) => {
            let a: i64 = action.extract().map_err(|_| bad(format!("action must be an integer in 0..{n}")))?;
            if a < 0 || a as u64 >= n as u64 {
                return Err(bad(format!("action {a} is outside the action space Discrete({n}): allowed are 0..{n}")));
            }
            Ok(Action::Discrete(a as usize))
        }
        ActionSpace::Continuous { dim, .. } => {
            let v: Vec<f64> =
                action.extract().map_err(|_| bad(format!("action must be a sequence of {dim} floats for {space}")))?;
            if v.len() != dim {
                return Err(bad(format!("action has {} values, the action space {space} takes {dim}", v.len())));
            }
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(bad(format!("action contains {x}: it must be finite")));
            }
            Ok(Action::Continuous(v))
        }
    }
}

/// An action space as Python sees it: `("discrete", n, 0, 0)` or `("box", dim, low, high)`.
pub fn space_tuple(space: ActionSpace) -> (&'static str, usize, f64, f64) {
    match space {
        ActionSpace::Discrete(n) => ("discrete", n, 0.0, 0.0),
        ActionSpace::Continuous { dim, low, high } => ("box", dim, low, high),
    }
}

fn env_error(e: EnvError) -> PyErr {
    crate::errors::value_error(CliError::from(decohere_core::Error::from(e)))
}

/// One environment of the registry, e.g. `Env("FrozenLake-v1", seed=0)`.
#[pyclass(module = "decohere._native")]
pub struct Env {
    pub(crate) spec: EnvSpec,
    pub(crate) env: AnyEnv,
}

impl Env {
    fn step_inner(&mut self, action: &Action) -> PyResult<(Vec<f64>, f64, bool, bool)> {
        let mut obs = vec![0.0; self.env.observation_len()];
        let step = self.env.step_action(action, &mut obs).map_err(CliError::from).py()?.map_err(env_error)?;
        Ok((obs, step.reward, step.terminated, step.truncated))
    }
}

#[pymethods]
impl Env {
    /// Builds the environment `name` (e.g. `"CartPole-v1"`, `"FrozenLake-v1:slippery"`) with its random stream
    /// seeded by `seed`.
    #[new]
    #[pyo3(signature = (name, seed = 0))]
    fn new(name: &str, seed: u64) -> PyResult<Self> {
        let spec = parse_spec(name)?;
        Ok(Env { spec, env: spec.make(seed) })
    }

    /// Starts an episode; with `seed`, first rebuilds the environment with that seed (Gymnasium's
    /// `reset(seed=…)`), so the same seed gives the same episodes.
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        if let Some(s) = seed {
            self.env = self.spec.make(s);
        }
        let mut obs = vec![0.0; self.env.observation_len()];
        Environment::<f64>::reset(&mut self.env, None, &mut obs).map_err(env_error)?;
        Ok(obs.into_pyarray(py))
    }

    /// Rebuilds the environment with its random stream seeded by `seed`, without starting an episode (the
    /// next reset draws the stream's first start state, as the CLI's first episode does).
    fn reseed(&mut self, seed: u64) {
        self.env = self.spec.make(seed);
    }

    /// One step: `(observation, reward, terminated, truncated)`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, bool, bool)> {
        let action = action_of(self.env.action_space(), action)?;
        let (obs, r, term, trunc) = self.step_inner(&action)?;
        Ok((obs.into_pyarray(py), r, term, trunc))
    }

    /// The name it parses from.
    #[getter]
    fn name(&self) -> String {
        self.spec.to_string()
    }

    /// Length of the observation vector.
    #[getter]
    fn observation_len(&self) -> usize {
        self.spec.observation_len()
    }

    /// `(low, high)` per observation component (Gymnasium's bounds).
    #[getter]
    fn observation_bounds(&self) -> Vec<(f64, f64)> {
        self.spec.observation_bounds()
    }

    /// `("discrete", n, 0, 0)` or `("box", dim, low, high)`.
    #[getter]
    fn action_space(&self) -> (&'static str, usize, f64, f64) {
        space_tuple(self.spec.action_space())
    }

    /// Steps after which an episode is truncated.
    #[getter]
    fn max_episode_steps(&self) -> usize {
        self.spec.max_episode_steps()
    }

    /// The registry's reward threshold.
    #[getter]
    fn reward_threshold(&self) -> f64 {
        self.spec.reward_threshold()
    }
}

/// `n` environments of one name stepped together. Autoreset is Gymnasium's next-step mode (its default for
/// `SyncVectorEnv`): the step after an episode ends resets that environment, ignores its action and returns
/// the reset observation with reward 0 and both flags false.
#[pyclass(module = "decohere._native")]
pub struct VecEnv {
    spec: EnvSpec,
    envs: Vec<AnyEnv>,
    ended: Vec<bool>,
}

type VecStep<'py> =
    (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<bool>>, Bound<'py, PyArray1<bool>>);

#[pymethods]
impl VecEnv {
    /// `n` environments `name`, seeded `seed`, `seed + 1`, … (Gymnasium's seeding of a vector env).
    #[new]
    #[pyo3(signature = (name, n, seed = 0))]
    fn new(name: &str, n: usize, seed: u64) -> PyResult<Self> {
        let spec = parse_spec(name)?;
        if n == 0 {
            return Err(bad("num_envs = 0: a vector environment needs at least one environment"));
        }
        let envs = (0..n as u64).map(|i| spec.make(seed.wrapping_add(i))).collect();
        Ok(VecEnv { spec, envs, ended: vec![false; n] })
    }

    /// Resets every environment (reseeding them `seed + i` when `seed` is given): observations `[n, d]`.
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let d = self.spec.observation_len();
        let mut out = Array2::<f64>::zeros((self.envs.len(), d));
        for (i, env) in self.envs.iter_mut().enumerate() {
            if let Some(s) = seed {
                *env = self.spec.make(s.wrapping_add(i as u64));
            }
            let mut row = vec![0.0; d];
            Environment::<f64>::reset(env, None, &mut row).map_err(env_error)?;
            out.row_mut(i).iter_mut().zip(&row).for_each(|(o, &x)| *o = x);
        }
        self.ended.iter_mut().for_each(|e| *e = false);
        Ok(out.into_pyarray(py))
    }

    /// One step of every environment: `actions` holds one action per environment (an index each, or one row
    /// of floats each for a continuous space). Returns observations `[n, d]`, rewards, terminated, truncated.
    fn step<'py>(&mut self, py: Python<'py>, actions: &Bound<'py, PyAny>) -> PyResult<VecStep<'py>> {
        let n = self.envs.len();
        let list: Vec<Bound<'py, PyAny>> = actions
            .try_iter()
            .map_err(|_| bad(format!("actions must be a sequence of {n} actions")))?
            .collect::<PyResult<_>>()?;
        if list.len() != n {
            return Err(bad(format!(
                "actions has {} entries, the vector environment has {n} environments",
                list.len()
            )));
        }
        let space = self.spec.action_space();
        let parsed: Vec<Action> = list.iter().map(|a| action_of(space, a)).collect::<PyResult<_>>()?;
        let d = self.spec.observation_len();
        let mut obs = Array2::<f64>::zeros((n, d));
        let (mut rewards, mut term, mut trunc) = (vec![0.0; n], vec![false; n], vec![false; n]);
        let mut row = vec![0.0; d];
        for i in 0..n {
            let env = &mut self.envs[i];
            if self.ended[i] {
                Environment::<f64>::reset(env, None, &mut row).map_err(env_error)?;
                self.ended[i] = false;
            } else {
                let step = env.step_action(&parsed[i], &mut row).map_err(CliError::from).py()?.map_err(env_error)?;
                rewards[i] = step.reward;
                term[i] = step.terminated;
                trunc[i] = step.truncated;
                self.ended[i] = step.terminated || step.truncated;
            }
            obs.row_mut(i).iter_mut().zip(&row).for_each(|(o, &x)| *o = x);
        }
        Ok((obs.into_pyarray(py), rewards.into_pyarray(py), term.into_pyarray(py), trunc.into_pyarray(py)))
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// The environments' name.
    #[getter]
    fn name(&self) -> String {
        self.spec.to_string()
    }
}

/// Every registry name with default options, and the accepted name patterns.
#[pyfunction]
pub fn env_names() -> (Vec<String>, Vec<&'static str>) {
    (EnvSpec::all_names(), EnvSpec::name_patterns().to_vec())
}

/// The training environment's seed of a run with seed `seed` (what `decohere train --seed` gives its env).
#[pyfunction]
pub fn env_seed(seed: u64) -> u64 {
    decohere::seeds::env_seed(seed)
}

/// The final evaluation environment's seed of a run with seed `seed`.
#[pyfunction]
pub fn eval_env_seed(seed: u64) -> u64 {
    decohere::seeds::eval_env_seed(seed)
}
