//! The one place where run-time sizes meet the core's const generics: qubit count and precision choose a
//! monomorphised `Dqn<T, Vqc<T, 2^n, K, CAP>, …>` (or the MLP), behind the object-safe [`Agent`] trait.
//! No other module converts between the two worlds.

use crate::bail;
use crate::envs::AnyEnv;
use crate::error::{CliError, Result};
use crate::model::{ModelSpec, MAX_LAYERS};
use crate::spec::{NoiseSpec, Precision};
use decohere_core::sim::rng::{seeded, DefaultRng};
use decohere_core::{Dqn, DqnConfig, EpisodeStats, Estimator, Mlp, MlpShape, Model, NoiseModel, Real, Reupload, Vqc};

/// The most qubits a VQC agent may have: density matrices beyond 10 qubits (16 MiB each) are not compiled in.
pub const MAX_VQC_QUBITS: usize = 10;
/// The widest hidden layer of an MLP.
pub const MLP_WIDTH: usize = 64;
/// The longest MLP input (one-hot positions of a 16×16 GridWorld).
pub const MLP_MAX_INPUTS: usize = 256;
/// Replay capacity compiled in; `DqnConfig::memory` may be smaller.
pub const REPLAY_CAPACITY: usize = 10_000;
/// Observation capacity of VQC agents and small MLPs.
const OBS: usize = 16;

/// Everything needed to build an agent.
#[derive(Clone, Debug)]
pub struct AgentSpec {
    /// The Q-function.
    pub model: ModelSpec,
    /// Observation length.
    pub inputs: usize,
    /// Number of actions.
    pub actions: usize,
    /// Noise the VQC trains under.
    pub noise: NoiseSpec,
    /// Estimator of expectations.
    pub estimator: Estimator,
    /// Scalar precision.
    pub precision: Precision,
    /// DQN hyperparameters.
    pub dqn: DqnConfig,
    /// Seed of initial parameters, exploration and sampling.
    pub seed: u64,
}

/// A DQN agent of any model, size and precision, with f64 at its boundary.
pub trait Agent: Send {
    /// One training episode.
    fn train_episode(&mut self, env: &mut AnyEnv) -> Result<EpisodeStats>;
    /// One greedy episode without learning.
    fn eval_episode(&mut self, env: &mut AnyEnv) -> Result<EpisodeStats>;
    /// Online Q-values.
    fn q_values(&mut self, obs: &[f64]) -> Result<Vec<f64>>;
    /// `⟨O_a⟩` for a VQC (`None` for an MLP).
    fn expectations(&mut self, obs: &[f64]) -> Result<Option<Vec<f64>>>;
    /// The online parameters.
    fn params(&self) -> Vec<f64>;
    /// Loads parameters (online and target).
    fn set_params(&mut self, params: &[f64]) -> Result<()>;
    /// Changes the noise a VQC evaluates under (no effect on an MLP).
    fn set_noise(&mut self, noise: &NoiseSpec) -> Result<()>;
    /// Changes a VQC's estimator (no effect on an MLP).
    fn set_estimator(&mut self, estimator: Estimator) -> Result<()>;
    /// Current exploration rate.
    fn epsilon(&self) -> f64;
    /// Environment steps trained on.
    fn steps(&self) -> u64;
    /// Number of parameters.
    fn param_len(&self) -> usize;
}

/// What a Q-function must also do for the runner: change its noise and estimator, report expectations.
trait ModelOps<T: Real>: Model<T> + Send {
    fn set_noise(&mut self, noise: NoiseModel<T>) -> Result<()>;
    fn set_estimator(&mut self, estimator: Estimator) -> Result<()>;
    fn expectations(&mut self, params: &[T], obs: &[T], rng: &mut DefaultRng) -> Result<Option<Vec<T>>>;
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize> ModelOps<T> for Vqc<T, D, K, CAP> {
    fn set_noise(&mut self, noise: NoiseModel<T>) -> Result<()> {
        Ok(Vqc::set_noise(self, noise)?)
    }
    fn set_estimator(&mut self, estimator: Estimator) -> Result<()> {
        Ok(Vqc::set_estimator(self, estimator)?)
    }
    fn expectations(&mut self, params: &[T], obs: &[T], rng: &mut DefaultRng) -> Result<Option<Vec<T>>> {
        let mut out = vec![T::zero(); self.output_len()];
        Vqc::expectations(self, params, obs, &mut out, rng)?;
        Ok(Some(out))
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

struct DqnAgent<T, Q, const P: usize, const O: usize> {
    dqn: Box<Dqn<T, Q, P, O, REPLAY_CAPACITY>>,
    query_rng: DefaultRng,
}

fn to_t<T: Real>(x: &[f64]) -> Vec<T> {
    x.iter().map(|&v| T::of(v)).collect()
}

impl<T: Real, Q: ModelOps<T>, const P: usize, const O: usize> Agent for DqnAgent<T, Q, P, O> {
    fn train_episode(&mut self, env: &mut AnyEnv) -> Result<EpisodeStats> {
        Ok(self.dqn.train_episode(env, None)?)
    }
    fn eval_episode(&mut self, env: &mut AnyEnv) -> Result<EpisodeStats> {
        Ok(self.dqn.eval_episode(env, None)?)
    }
    fn q_values(&mut self, obs: &[f64]) -> Result<Vec<f64>> {
        let mut out = vec![T::zero(); self.dqn.q_function().output_len()];
        self.dqn.q_values(&to_t::<T>(obs), &mut out)?;
        Ok(out.iter().map(|v| v.as_f64()).collect())
    }
    fn expectations(&mut self, obs: &[f64]) -> Result<Option<Vec<f64>>> {
        let params = self.dqn.params().to_vec();
        let e = self.dqn.q_function_mut().expectations(&params, &to_t::<T>(obs), &mut self.query_rng)?;
        Ok(e.map(|v| v.iter().map(|x| x.as_f64()).collect()))
    }
    fn params(&self) -> Vec<f64> {
        self.dqn.params().iter().map(|p| p.as_f64()).collect()
    }
    fn set_params(&mut self, params: &[f64]) -> Result<()> {
        Ok(self.dqn.set_params(&to_t::<T>(params))?)
    }
    fn set_noise(&mut self, noise: &NoiseSpec) -> Result<()> {
        let m = noise.model::<T>()?;
        self.dqn.q_function_mut().set_noise(m)
    }
    fn set_estimator(&mut self, estimator: Estimator) -> Result<()> {
        self.dqn.q_function_mut().set_estimator(estimator)
    }
    fn epsilon(&self) -> f64 {
        self.dqn.epsilon()
    }
    fn steps(&self) -> u64 {
        self.dqn.steps()
    }
    fn param_len(&self) -> usize {
        self.dqn.q_function().param_len()
    }
}

fn boxed<T: Real, Q: ModelOps<T> + 'static, const P: usize, const O: usize>(
    q: Q,
    spec: &AgentSpec,
) -> Result<Box<dyn Agent>> {
    let dqn = Box::new(Dqn::<T, Q, P, O, REPLAY_CAPACITY>::new(q, spec.dqn, spec.seed).map_err(|e| match e {
        decohere_core::Error::CapacityExceeded { capacity } if spec.dqn.memory > REPLAY_CAPACITY => {
            CliError(format!("memory = {} exceeds the compiled replay capacity {capacity}", spec.dqn.memory))
        }
        e => CliError(format!("invalid DQN configuration: {e}")),
    })?);
    Ok(Box::new(DqnAgent { dqn, query_rng: seeded(spec.seed ^ 0x5eed_0f9e) }))
}

fn vqc<T: Real, const D: usize, const K: usize, const CAP: usize, const P: usize>(
    spec: &AgentSpec,
) -> Result<Box<dyn Agent>> {
    let ModelSpec::Vqc { layers, encoding, .. } = &spec.model else { unreachable!("dispatched on kind") };
    let shape = Reupload { qubits: spec.inputs, layers: *layers, encoding: *encoding };
    let observables = spec.model.observables(spec.inputs, spec.actions)?;
    let q = Vqc::<T, D, K, CAP>::new(shape, &observables, spec.noise.model::<T>()?, spec.estimator)?;
    boxed::<T, _, P, OBS>(q, spec)
}

fn mlp<T: Real>(spec: &AgentSpec) -> Result<Box<dyn Agent>> {
    let ModelSpec::Mlp { hidden, activation } = &spec.model else { unreachable!("dispatched on kind") };
    let shape = MlpShape {
        inputs: spec.inputs,
        hidden: [hidden[0], hidden.get(1).copied().unwrap_or(0)],
        outputs: spec.actions,
        activation: *activation,
    };
    if spec.inputs <= OBS {
        const P: usize = (OBS + 1) * MLP_WIDTH + (MLP_WIDTH + 1) * MLP_WIDTH + (MLP_WIDTH + 1) * 8;
        boxed::<T, _, P, OBS>(Mlp::<T, MLP_WIDTH>::new(shape)?, spec)
    } else {
        const P: usize = (MLP_MAX_INPUTS + 1) * MLP_WIDTH + (MLP_WIDTH + 1) * MLP_WIDTH + (MLP_WIDTH + 1) * 8;
        boxed::<T, _, P, MLP_MAX_INPUTS>(Mlp::<T, MLP_MAX_INPUTS>::new(shape)?, spec)
    }
}

/// Gate capacity for `n` qubits and up to [`MAX_LAYERS`] layers: `L·(4n + ring) + 3n`.
const fn gate_capacity(n: usize) -> usize {
    MAX_LAYERS * 5 * n + 3 * n + MAX_LAYERS
}
/// Parameter capacity: `L·n` λ + `(L+1)·3n` θ + up to 8 w.
const fn param_capacity(n: usize) -> usize {
    MAX_LAYERS * n + (MAX_LAYERS + 1) * 3 * n + 8
}

/// Expands to the match over qubit counts: `D = 2^n`, `K` density-matrix checkpoints (fewer for big
/// matrices, trading recomputation for memory).
macro_rules! vqc_dispatch {
    ($T:ty, $spec:expr, $($n:literal => $k:literal),*) => {
        match $spec.inputs {
            $($n => vqc::<$T, { 1 << $n }, $k, { gate_capacity($n) }, { param_capacity($n) }>($spec),)*
            n => bail!("a VQC on {n} qubits is not compiled in: allowed are 1..={MAX_VQC_QUBITS}"),
        }
    };
}

fn vqc_any<T: Real>(spec: &AgentSpec) -> Result<Box<dyn Agent>> {
    vqc_dispatch!(T, spec, 1 => 64, 2 => 64, 3 => 64, 4 => 64, 5 => 64, 6 => 64, 7 => 32, 8 => 16, 9 => 8, 10 => 4)
}

/// Builds the agent a spec describes.
pub fn build(spec: &AgentSpec) -> Result<Box<dyn Agent>> {
    spec.model.validate(spec.inputs, spec.actions)?;
    spec.noise.validate()?;
    match (&spec.model, spec.precision) {
        (ModelSpec::Vqc { .. }, Precision::F64) => vqc_any::<f64>(spec),
        (ModelSpec::Vqc { .. }, Precision::F32) => vqc_any::<f32>(spec),
        (ModelSpec::Mlp { .. }, Precision::F64) => mlp::<f64>(spec),
        (ModelSpec::Mlp { .. }, Precision::F32) => mlp::<f32>(spec),
    }
}

/// Stack size for threads that build and run agents: the biggest agent is built in place on it.
pub const AGENT_STACK: usize = 768 << 20;

/// Runs `f` on a thread with room for the biggest agent, returning its result.
pub fn with_agent_stack<R: Send + 'static>(f: impl FnOnce() -> R + Send + 'static) -> R {
    std::thread::Builder::new()
        .name("decohere-agent".into())
        .stack_size(AGENT_STACK)
        .spawn(f)
        .expect("spawning the agent thread")
        .join()
        .unwrap_or_else(|p| std::panic::resume_unwind(p))
}
