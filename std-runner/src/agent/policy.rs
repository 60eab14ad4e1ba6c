//! Policy-gradient agents behind the [`Agent`] trait: one implementation over the core's REINFORCE, A2C and
//! PPO (softmax policies), which share their interface. The algorithm files (`reinforce.rs`, `a2c.rs`,
//! `ppo.rs`) only say how their hyperparameters are checked, set from flags and built.

use super::{Agent, Algo, AlgoStats, Mode, Transition};
use crate::error::Result;
use crate::model::ModelOps;
use crate::spec::NoiseSpec;
use decohere_core::sim::rng::{seeded, DefaultRng};
use decohere_core::{A2c, Estimator, Ppo, Real, Reinforce};

/// Rollout capacity compiled in: ten 500-step episodes (the TFQ tutorial's REINFORCE batch on CartPole-v1).
pub const ROLLOUT_CAPACITY: usize = 5_000;

/// What the runner needs of a core policy-gradient agent; the three implement it identically (below).
pub trait PolicyCore<T: Real, Q>: Send {
    /// A sampled action.
    fn act(&mut self, obs: &[T]) -> decohere_core::Result<usize>;
    /// The most probable action.
    fn greedy(&mut self, obs: &[T]) -> decohere_core::Result<usize>;
    /// Records a step; the loss of an update it made.
    #[allow(clippy::too_many_arguments)]
    fn observe(
        &mut self,
        obs: &[T],
        action: usize,
        reward: T,
        next_obs: &[T],
        terminated: bool,
        truncated: bool,
    ) -> decohere_core::Result<Option<T>>;
    /// Ends an episode; the loss of an update it made.
    fn end_episode(&mut self) -> decohere_core::Result<Option<T>>;
    /// π(·|obs).
    fn probabilities(&mut self, obs: &[T], out: &mut [T]) -> decohere_core::Result<()>;
    /// The critic's V(obs), `None` without one.
    fn value(&mut self, obs: &[T]) -> decohere_core::Result<Option<T>>;
    /// The parameters.
    fn params(&self) -> &[T];
    /// Replaces the parameters.
    fn set_params(&mut self, params: &[T]) -> decohere_core::Result<()>;
    /// The model, mutably.
    fn model_mut(&mut self) -> &mut Q;
    /// Environment steps recorded.
    fn steps(&self) -> u64;
}

macro_rules! policy_core {
    ($($agent:ident),+) => {$(
        impl<T: Real, Q: ModelOps<T>, const P: usize, const O: usize, const C: usize> PolicyCore<T, Q>
            for $agent<T, Q, P, O, C>
        {
            fn act(&mut self, obs: &[T]) -> decohere_core::Result<usize> {
                $agent::act(self, obs)
            }
            fn greedy(&mut self, obs: &[T]) -> decohere_core::Result<usize> {
                $agent::greedy(self, obs)
            }
            fn observe(
                &mut self,
                obs: &[T],
                action: usize,
                reward: T,
                next_obs: &[T],
                terminated: bool,
                truncated: bool,
            ) -> decohere_core::Result<Option<T>> {
                $agent::observe(self, obs, action, reward, next_obs, terminated, truncated)
            }
            fn end_episode(&mut self) -> decohere_core::Result<Option<T>> {
                $agent::end_episode(self)
            }
            fn probabilities(&mut self, obs: &[T], out: &mut [T]) -> decohere_core::Result<()> {
                $agent::probabilities(self, obs, out)
            }
            fn value(&mut self, obs: &[T]) -> decohere_core::Result<Option<T>> {
                $agent::value(self, obs)
            }
            fn params(&self) -> &[T] {
                $agent::params(self)
            }
            fn set_params(&mut self, params: &[T]) -> decohere_core::Result<()> {
                $agent::set_params(self, params)
            }
            fn model_mut(&mut self) -> &mut Q {
                $agent::model_mut(self)
            }
            fn steps(&self) -> u64 {
                $agent::steps(self)
            }
        }
    )+};
}
policy_core!(Reinforce, A2c, Ppo);

/// A core policy-gradient agent `A` over model `Q` at the runner's f64 boundary.
pub struct PolicyAgent<T, Q, A> {
    algo: Algo,
    core: Box<A>,
    /// Action count (the model's outputs minus a critic's).
    actions: usize,
    /// Draws of one-off queries (expectations), apart from the stream training and evaluation use.
    query_rng: DefaultRng,
    _model: std::marker::PhantomData<fn() -> (T, Q)>,
}

impl<T: Real, Q: ModelOps<T> + 'static, A: PolicyCore<T, Q> + 'static> PolicyAgent<T, Q, A> {
    /// Wraps a built core agent.
    pub fn boxed(algo: Algo, core: Box<A>, actions: usize, seed: u64) -> Box<dyn Agent> {
        let query_rng = seeded(crate::seeds::query_rng_seed(seed));
        Box::new(PolicyAgent { algo, core, actions, query_rng, _model: std::marker::PhantomData })
    }
}

fn to_t<T: Real>(x: &[f64]) -> Vec<T> {
    x.iter().map(|&v| T::of(v)).collect()
}

impl<T: Real, Q: ModelOps<T> + 'static, A: PolicyCore<T, Q> + 'static> Agent for PolicyAgent<T, Q, A> {
    fn algo(&self) -> Algo {
        self.algo
    }
    fn act(&mut self, obs: &[f64], mode: Mode) -> Result<usize> {
        let obs = to_t::<T>(obs);
        Ok(match mode {
            Mode::Train => self.core.act(&obs)?,
            Mode::Greedy => self.core.greedy(&obs)?,
        })
    }
    fn observe(&mut self, t: &Transition<'_>) -> Result<Option<f64>> {
        let (obs, next) = (to_t::<T>(t.obs), to_t::<T>(t.next_obs));
        let loss = self.core.observe(&obs, t.action, T::of(t.reward), &next, t.terminated, t.truncated)?;
        Ok(loss.map(|l| l.as_f64()))
    }
    fn end_episode(&mut self) -> Result<Option<f64>> {
        Ok(self.core.end_episode()?.map(|l| l.as_f64()))
    }
    fn stats(&self) -> AlgoStats {
        vec![]
    }
    fn outputs(&mut self, obs: &[f64]) -> Result<Vec<f64>> {
        let mut out = vec![T::zero(); self.actions];
        self.core.probabilities(&to_t::<T>(obs), &mut out)?;
        Ok(out.iter().map(|v| v.as_f64()).collect())
    }
    fn value(&mut self, obs: &[f64]) -> Result<Option<f64>> {
        Ok(self.core.value(&to_t::<T>(obs))?.map(|v| v.as_f64()))
    }
    fn expectations(&mut self, obs: &[f64]) -> Result<Option<Vec<f64>>> {
        let params = self.core.params().to_vec();
        let e = self.core.model_mut().expectations(&params, &to_t::<T>(obs), &mut self.query_rng)?;
        Ok(e.map(|v| v.iter().map(|x| x.as_f64()).collect()))
    }
    fn params(&self) -> Vec<f64> {
        self.core.params().iter().map(|p| p.as_f64()).collect()
    }
    fn set_params(&mut self, params: &[f64]) -> Result<()> {
        Ok(self.core.set_params(&to_t::<T>(params))?)
    }
    fn set_noise(&mut self, noise: &NoiseSpec) -> Result<()> {
        let m = noise.model::<T>()?;
        self.core.model_mut().set_noise(m)
    }
    fn set_estimator(&mut self, estimator: Estimator) -> Result<()> {
        self.core.model_mut().set_estimator(estimator)
    }
    fn steps(&self) -> u64 {
        self.core.steps()
    }
    fn param_len(&self) -> usize {
        self.core.params().len()
    }
}

#[cfg(test)]
mod tests {
    use crate::checkpoint::Checkpoint;
    use crate::config::TrainConfig;
    use crate::model::mlp::MlpSpec;
    use crate::model::vqc::VqcSpec;
    use crate::model::ModelSpec;

    fn config(preset: &str, model: ModelSpec) -> TrainConfig {
        let mut c = crate::presets::train_preset(preset).unwrap();
        c.model = model;
        c.noise.p = 0.01;
        c.validate().unwrap();
        c
    }

    /// A policy checkpoint restores the same probabilities and value, and the same seed trains the same bits.
    #[test]
    fn checkpoints_restore_policies_and_seeds_repeat() {
        super::super::with_agent_stack(|| {
            let vqc: ModelSpec =
                VqcSpec { layers: 1, observables: vec!["Z0".into(), "Z1".into(), "Z2Z3".into()], ..VqcSpec::default() }
                    .into();
            let mlp: ModelSpec = MlpSpec { hidden: vec![5], ..MlpSpec::default() }.into();
            for (preset, model) in
                [("seed002-ppo-mlp", mlp.clone()), ("seed002-a2c-mlp", vqc), ("seed002-reinforce-mlp", mlp)]
            {
                let cfg = config(preset, model);
                let train = |cfg: &TrainConfig| {
                    let mut agent = super::super::build(&cfg.agent_spec()).unwrap();
                    let mut env = cfg.make_env();
                    for _ in 0..3 {
                        agent.train_episode(&mut env).unwrap();
                    }
                    agent
                };
                let (mut a, b) = (train(&cfg), train(&cfg));
                assert_eq!(a.params(), b.params(), "{preset}: same seed, same bits");
                let ck =
                    Checkpoint::parse(&serde_json::to_string(&Checkpoint::capture(&*a, &cfg, None).unwrap()).unwrap())
                        .unwrap();
                assert_eq!(ck.io_shape(), (4, 2));
                let mut r = ck.restore(None, None, None, 0).unwrap();
                let obs = [0.1, -0.2, 0.03, 0.4];
                assert_eq!(r.params(), a.params());
                assert_eq!(r.outputs(&obs).unwrap(), a.outputs(&obs).unwrap());
                assert_eq!(r.value(&obs).unwrap(), a.value(&obs).unwrap());
                assert_eq!(a.outputs(&obs).unwrap().len(), 2);
                assert_eq!(a.value(&obs).unwrap().is_some(), !preset.contains("reinforce"));
            }
        });
    }
}
