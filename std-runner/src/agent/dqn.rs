//! DQN behind the [`Agent`] trait: the core's `Dqn` over any model, with its replay capacity, its checks and
//! its one algorithm-specific number (ε).

use super::flags::ReplayLoop;
use super::{Agent, Algo, AlgoFamily, AlgoFlags, AlgoStats, Mode, Transition};
use crate::bail;
use crate::envs::{Action, ActionSpace, AnyEnv};
use crate::error::{CliError, Result};
use crate::model::{DynModel, ModelOps};
use crate::spec::NoiseSpec;
use decohere_core::learn::state::{self, Resumable, StateVisitor};
use decohere_core::sim::rng::{seeded, DefaultRng};
use decohere_core::{Dqn, DqnConfig, EpisodeStats, Estimator, Loss, PrioritizedReplay, Real};

/// Replay capacity compiled in; `DqnConfig::memory` may be smaller.
pub const REPLAY_CAPACITY: usize = 10_000;

impl AlgoFamily for DqnConfig {
    /// The TFQ tutorial's.
    fn defaults() -> Self {
        DqnConfig::TFQ
    }

    fn validate(&self) -> Result<()> {
        DqnConfig::validate(self).map_err(|e| CliError(format!("invalid DQN hyperparameter: {e}")))?;
        if self.memory > REPLAY_CAPACITY {
            bail!("memory = {} exceeds the compiled replay capacity {REPLAY_CAPACITY}", self.memory);
        }
        Ok(())
    }

    fn apply_flags(&mut self, f: &AlgoFlags) -> Result<()> {
        f.refuse_others("dqn", OWN_FLAGS)?;
        f.apply_shared(&mut self.gamma, &mut self.adam)?;
        f.apply_replay_loop(ReplayLoop {
            batch_size: &mut self.batch_size,
            learning_starts: &mut self.learning_starts,
            memory: &mut self.memory,
            train_every: &mut self.train_every,
            target: &mut self.target,
            exploration: &mut self.exploration,
            double_dqn: &mut self.double_dqn,
            prioritized: &mut self.prioritized,
        });
        if let Some(l) = &f.loss {
            self.loss = match l.as_str() {
                "huber" => Loss::Huber,
                "mse" => Loss::Mse,
                _ => bail!("unknown loss '{l}': allowed are huber, mse"),
            };
        }
        Ok(())
    }

    fn boxed<T: Real, const P: usize, const O: usize>(
        &self,
        q: DynModel<T>,
        _space: ActionSpace,
        seed: u64,
    ) -> Result<Box<dyn Agent>> {
        boxed::<T, P, O>(q, self, seed)
    }
}

/// DQN's own flags (besides the shared optimiser and discount ones).
const OWN_FLAGS: &[&str] = &[
    "--batch-size",
    "--memory",
    "--train-every",
    "--target-every",
    "--tau",
    "--epsilon-start",
    "--epsilon-min",
    "--epsilon-decay",
    "--double-dqn",
    "--loss",
    "--prioritized",
    "--per-alpha",
    "--per-beta",
];

/// The core's DQN over model `Q` with `P` parameters and observations of up to `O` values.
struct DqnAgent<T, Q, const P: usize, const O: usize> {
    dqn: Box<Dqn<T, Q, P, O, REPLAY_CAPACITY, PrioritizedReplay<REPLAY_CAPACITY>>>,
    /// Draws of one-off queries (expectations), apart from the stream training and evaluation use.
    query_rng: DefaultRng,
}

fn to_t<T: Real>(x: &[f64]) -> Vec<T> {
    x.iter().map(|&v| T::of(v)).collect()
}

impl<T: Real, Q: ModelOps<T>, const P: usize, const O: usize> Agent for DqnAgent<T, Q, P, O> {
    fn algo(&self) -> Algo {
        Algo::Dqn
    }
    fn act(&mut self, obs: &[f64], mode: Mode) -> Result<Action> {
        let obs = to_t::<T>(obs);
        Ok(Action::Discrete(match mode {
            Mode::Train => self.dqn.act(&obs)?,
            Mode::Greedy | Mode::Sample => self.dqn.greedy(&obs)?,
        }))
    }
    fn observe(&mut self, t: &Transition<'_>) -> Result<Option<f64>> {
        let (obs, next) = (to_t::<T>(t.obs), to_t::<T>(t.next_obs));
        let loss = self.dqn.observe(&obs, t.index()?, T::of(t.reward), &next, t.terminated)?;
        Ok(loss.map(|l| l.as_f64()))
    }
    fn end_episode(&mut self) -> Result<Option<f64>> {
        self.dqn.end_episode();
        Ok(None)
    }
    // The core's own loop, in T end to end: the same steps as `run_episode` (a test checks it) without
    // converting every observation at the boundary.
    fn train_episode(&mut self, env: &mut AnyEnv) -> Result<EpisodeStats> {
        Ok(self.dqn.train_episode(env, None)?)
    }
    fn eval_episode(&mut self, env: &mut AnyEnv) -> Result<EpisodeStats> {
        Ok(self.dqn.eval_episode(env, None)?)
    }
    fn stats(&self) -> AlgoStats {
        vec![("epsilon", self.dqn.epsilon())]
    }
    fn outputs(&mut self, obs: &[f64]) -> Result<Vec<f64>> {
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
    fn visit_state(&mut self, v: &mut dyn StateVisitor) -> Result<()> {
        self.dqn.visit_state(v)?;
        state::rng(v, &mut self.query_rng);
        Ok(())
    }
    fn set_noise(&mut self, noise: &NoiseSpec) -> Result<()> {
        let m = noise.model::<T>()?;
        self.dqn.q_function_mut().set_noise(m)
    }
    fn set_estimator(&mut self, estimator: Estimator) -> Result<()> {
        self.dqn.q_function_mut().set_estimator(estimator)
    }
    fn steps(&self) -> u64 {
        self.dqn.steps()
    }
    fn param_len(&self) -> usize {
        self.dqn.q_function().param_len()
    }
}

/// A DQN agent over `q`, built in place on the heap.
fn boxed<T: Real, const P: usize, const O: usize>(
    q: DynModel<T>,
    cfg: &DqnConfig,
    seed: u64,
) -> Result<Box<dyn Agent>> {
    let dqn = Box::new(
        Dqn::<T, DynModel<T>, P, O, REPLAY_CAPACITY, PrioritizedReplay<REPLAY_CAPACITY>>::new(q, *cfg, seed).map_err(
            |e| match e {
                decohere_core::Error::CapacityExceeded { capacity } if cfg.memory > REPLAY_CAPACITY => {
                    CliError(format!("memory = {} exceeds the compiled replay capacity {capacity}", cfg.memory))
                }
                e => CliError(format!("invalid DQN configuration: {e}")),
            },
        )?,
    );
    Ok(Box::new(DqnAgent { dqn, query_rng: seeded(crate::seeds::query_rng_seed(seed)) }))
}

#[cfg(test)]
mod tests {
    use super::super::{build, run_episode, AgentSpec, AlgoSpec};
    use super::*;
    use crate::model::ModelSpec;
    use crate::spec::Precision;

    fn agent(precision: Precision, model: ModelSpec, env: &str) -> (Box<dyn Agent>, AnyEnv) {
        let env: crate::envs::EnvSpec = env.parse().unwrap();
        let mut cfg = crate::presets::discrete_dqn();
        cfg.learning_starts = 4;
        cfg.batch_size = 4;
        let spec = AgentSpec {
            algo: AlgoSpec::Dqn(cfg),
            model,
            inputs: env.observation_len(),
            action_space: env.action_space(),
            noise: NoiseSpec { p: 0.01, ..NoiseSpec::NONE },
            estimator: Estimator::Exact,
            precision,
            seed: 5,
        };
        (build(&spec).unwrap(), env.make(9))
    }

    /// The trait's generic loop and the core's loop DQN runs instead take the same steps to the bit, so an
    /// algorithm that only implements act / observe / end_episode trains exactly as the core would.
    #[test]
    fn generic_episode_loop_equals_the_cores() {
        // Agents are built in place on the stack of the thread that runs them.
        super::super::with_agent_stack(generic_episode_loop_equals_the_cores_body);
    }

    fn generic_episode_loop_equals_the_cores_body() {
        let small: ModelSpec = crate::model::vqc::VqcSpec { layers: 1, ..Default::default() }.into();
        for (precision, model, env) in [
            (Precision::F64, small.clone(), "FrozenLake-v1"),
            (Precision::F32, small, "FrozenLake-v1"),
            (Precision::F64, ModelSpec::mlp(), "CartPole-v1"),
        ] {
            let (mut a, mut ea) = agent(precision, model.clone(), env);
            let (mut b, mut eb) = agent(precision, model, env);
            for _ in 0..4 {
                let sa = a.train_episode(&mut ea).unwrap();
                let sb = run_episode(&mut *b, &mut eb, Mode::Train).unwrap();
                assert_eq!(sa, sb);
                assert_eq!(a.stats(), b.stats());
            }
            assert_eq!(a.params(), b.params());
            assert_eq!(a.eval_episode(&mut ea).unwrap(), run_episode(&mut *b, &mut eb, Mode::Greedy).unwrap());
            assert!(a.stats()[0].0 == "epsilon" && a.stats()[0].1 < 1.0);
        }
    }
}
