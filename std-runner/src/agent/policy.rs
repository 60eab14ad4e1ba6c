//! Policy-gradient agents behind the [`Agent`] trait: one implementation over the core's REINFORCE, A2C and
//! PPO (softmax policies) and PPO's Gaussian policy (continuous actions), which share their interface. The
//! algorithm files (`reinforce.rs`, `a2c.rs`, `ppo.rs`) only say how their hyperparameters are checked, set
//! from flags and built.

use super::{Agent, Algo, AlgoState, AlgoStats, Mode, Transition};
use crate::bail;
use crate::envs::{Action, ActionSpace};
use crate::error::Result;
use crate::model::ModelOps;
use crate::spec::NoiseSpec;
use decohere_core::learn::state::{self, Resumable, StateVisitor};
use decohere_core::sim::rng::{seeded, DefaultRng};
use decohere_core::{A2c, Estimator, GaussianHead, Ppo, Real, Reinforce};

/// Rollout capacity compiled in: ten 500-step episodes (the TFQ tutorial's REINFORCE batch on CartPole-v1).
pub const ROLLOUT_CAPACITY: usize = 5_000;

/// The largest action dimension of a continuous policy (the core's Gaussian head).
const MAX_DIM: usize = decohere_core::learn::head::MAX_ACTION_DIM;

/// What the runner needs of a core policy-gradient agent; REINFORCE, A2C and the two PPOs implement it
/// identically (below), with the core's action type: an index, or a vector of the Gaussian head.
pub trait PolicyCore<T: Real, Q>: Send + Resumable {
    /// The core's action.
    type Action: CoreAction<T>;
    /// A sampled action.
    fn act(&mut self, obs: &[T]) -> decohere_core::Result<Self::Action>;
    /// The most probable action.
    fn greedy(&mut self, obs: &[T]) -> decohere_core::Result<Self::Action>;
    /// Records a step; the loss of an update it made.
    #[allow(clippy::too_many_arguments)]
    fn observe(
        &mut self,
        obs: &[T],
        action: Self::Action,
        reward: T,
        next_obs: &[T],
        terminated: bool,
        truncated: bool,
    ) -> decohere_core::Result<Option<T>>;
    /// Ends an episode; the loss of an update it made.
    fn end_episode(&mut self) -> decohere_core::Result<Option<T>>;
    /// The policy's answer for obs: π(·|obs), or the Gaussian's mean.
    fn outputs(&mut self, obs: &[T], out: &mut [T]) -> decohere_core::Result<()>;
    /// The policy head's parameters (the Gaussian's log-stds; none for the softmax).
    fn head_params(&self) -> &[T] {
        &[]
    }
    /// The critic's V(obs), `None` without one.
    fn value(&mut self, obs: &[T]) -> decohere_core::Result<Option<T>>;
    /// The parameters: the model's, then the head's.
    fn params(&self) -> &[T];
    /// Replaces the parameters.
    fn set_params(&mut self, params: &[T]) -> decohere_core::Result<()>;
    /// The model, mutably.
    fn model_mut(&mut self) -> &mut Q;
    /// Environment steps recorded.
    fn steps(&self) -> u64;
}

/// A core action and the runner's [`Action`], both ways. A continuous policy acts in `[−1, 1]` per
/// dimension, mapped affinely onto the environment's box (Gymnasium's `RescaleAction`): a VQC's mean, an
/// expectation, can then reach every torque, and an MLP's is only rescaled. The map round-trips exactly when
/// the box is centred on 0 with a power-of-two half-width (Pendulum ±2, LunarLanderContinuous ±1); otherwise
/// an action can come back one rounding away from the one the policy drew.
pub trait CoreAction<T>: Copy + Send {
    /// The runner's action for `space`.
    fn to_action(self, space: ActionSpace) -> Action;
    /// The core's action from the runner's (refusing the other kind).
    fn from_action(action: &Action, space: ActionSpace) -> Result<Self>;
}

impl<T> CoreAction<T> for usize {
    fn to_action(self, _space: ActionSpace) -> Action {
        Action::Discrete(self)
    }
    fn from_action(action: &Action, _space: ActionSpace) -> Result<Self> {
        match action {
            Action::Discrete(a) => Ok(*a),
            Action::Continuous(_) => bail!("a continuous action {action} was passed to a discrete policy"),
        }
    }
}

/// The centre and half-width of a continuous space's box (0 and 1 for a discrete one).
fn affine(space: ActionSpace) -> (f64, f64, usize) {
    match space {
        ActionSpace::Continuous { dim, low, high } => ((high + low) / 2.0, (high - low) / 2.0, dim),
        ActionSpace::Discrete(_) => (0.0, 1.0, 0),
    }
}

impl<T: Real> CoreAction<T> for [T; MAX_DIM] {
    fn to_action(self, space: ActionSpace) -> Action {
        let (c, h, dim) = affine(space);
        Action::Continuous(self[..dim].iter().map(|a| c + h * a.as_f64()).collect())
    }
    fn from_action(action: &Action, space: ActionSpace) -> Result<Self> {
        let (c, h, dim) = affine(space);
        match action {
            Action::Continuous(v) if v.len() == dim => {
                let mut a = [T::zero(); MAX_DIM];
                a[..dim].iter_mut().zip(v).for_each(|(a, &v)| *a = T::of((v - c) / h));
                Ok(a)
            }
            _ => bail!("action {action} is not a point of the policy's action space {space}"),
        }
    }
}

macro_rules! policy_core {
    ($($agent:ident$(<$head:ty>)? => $action:ty, $outputs:ident $(, $head_params:ident)?;)+) => {$(
        impl<T: Real, Q: ModelOps<T>, const P: usize, const O: usize, const C: usize> PolicyCore<T, Q>
            for $agent<T, Q, P, O, C $(, $head)?>
        {
            type Action = $action;
            fn act(&mut self, obs: &[T]) -> decohere_core::Result<$action> {
                $agent::act(self, obs)
            }
            fn greedy(&mut self, obs: &[T]) -> decohere_core::Result<$action> {
                $agent::greedy(self, obs)
            }
            fn observe(
                &mut self,
                obs: &[T],
                action: $action,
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
            fn outputs(&mut self, obs: &[T], out: &mut [T]) -> decohere_core::Result<()> {
                $agent::$outputs(self, obs, out)
            }
            $(
                fn head_params(&self) -> &[T] {
                    $agent::$head_params(self)
                }
            )?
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
policy_core! {
    Reinforce => usize, probabilities;
    A2c => usize, probabilities;
    Ppo => usize, probabilities;
    Ppo<GaussianHead> => [T; MAX_DIM], policy_outputs, log_std;
}

/// The name of a continuous policy's log-stds in a checkpoint's `algo_state`.
const LOG_STD: &str = "log_std";

/// A core policy-gradient agent `A` over model `Q` at the runner's f64 boundary.
pub struct PolicyAgent<T, Q, A> {
    algo: Algo,
    core: Box<A>,
    /// The environment's actions.
    space: ActionSpace,
    /// The model's parameters: the core's first `n` (the head's follow).
    n: usize,
    /// Draws of one-off queries (expectations), apart from the stream training and evaluation use.
    query_rng: DefaultRng,
    _model: std::marker::PhantomData<fn() -> (T, Q)>,
}

impl<T: Real, Q: ModelOps<T> + 'static, A: PolicyCore<T, Q> + 'static> PolicyAgent<T, Q, A> {
    /// Wraps a built core agent for an environment with actions `space`.
    pub fn boxed(algo: Algo, core: Box<A>, space: ActionSpace, seed: u64) -> Box<dyn Agent> {
        let query_rng = seeded(crate::seeds::query_rng_seed(seed));
        let n = core.params().len() - core.head_params().len();
        Box::new(PolicyAgent { algo, core, space, n, query_rng, _model: std::marker::PhantomData })
    }
}

fn to_t<T: Real>(x: &[f64]) -> Vec<T> {
    x.iter().map(|&v| T::of(v)).collect()
}

impl<T: Real, Q: ModelOps<T> + 'static, A: PolicyCore<T, Q> + 'static> Agent for PolicyAgent<T, Q, A> {
    fn algo(&self) -> Algo {
        self.algo
    }
    fn act(&mut self, obs: &[f64], mode: Mode) -> Result<Action> {
        let obs = to_t::<T>(obs);
        let a = match mode {
            Mode::Train | Mode::Sample => self.core.act(&obs)?,
            Mode::Greedy => self.core.greedy(&obs)?,
        };
        Ok(a.to_action(self.space))
    }
    fn observe(&mut self, t: &Transition<'_>) -> Result<Option<f64>> {
        let (obs, next) = (to_t::<T>(t.obs), to_t::<T>(t.next_obs));
        let action = A::Action::from_action(t.action, self.space)?;
        let loss = match self.core.observe(&obs, action, T::of(t.reward), &next, t.terminated, t.truncated) {
            Err(decohere_core::Error::CapacityExceeded { capacity }) if capacity == ROLLOUT_CAPACITY => bail!(
                "the {} rollout is full ({ROLLOUT_CAPACITY} steps, the compiled capacity): the episodes of one update \
                 are longer than that; lower episodes_per_batch (REINFORCE, A2C) or the horizon (PPO)",
                self.algo()
            ),
            other => other?,
        };
        Ok(loss.map(|l| l.as_f64()))
    }
    fn end_episode(&mut self) -> Result<Option<f64>> {
        Ok(self.core.end_episode()?.map(|l| l.as_f64()))
    }
    fn stats(&self) -> AlgoStats {
        vec![]
    }
    fn outputs(&mut self, obs: &[f64]) -> Result<Vec<f64>> {
        let mut out = vec![T::zero(); self.space.outputs()];
        self.core.outputs(&to_t::<T>(obs), &mut out)?;
        let (c, h, _) = affine(self.space);
        Ok(out.iter().map(|v| c + h * v.as_f64()).collect())
    }
    fn log_std(&self) -> Option<Vec<f64>> {
        let (_, h, _) = affine(self.space);
        let l = self.core.head_params();
        (!l.is_empty()).then(|| l.iter().map(|l| l.as_f64() + Real::ln(h)).collect())
    }
    fn value(&mut self, obs: &[f64]) -> Result<Option<f64>> {
        Ok(self.core.value(&to_t::<T>(obs))?.map(|v| v.as_f64()))
    }
    fn expectations(&mut self, obs: &[f64]) -> Result<Option<Vec<f64>>> {
        let params = self.core.params()[..self.n].to_vec();
        let e = self.core.model_mut().expectations(&params, &to_t::<T>(obs), &mut self.query_rng)?;
        Ok(e.map(|v| v.iter().map(|x| x.as_f64()).collect()))
    }
    fn params(&self) -> Vec<f64> {
        self.core.params()[..self.n].iter().map(|p| p.as_f64()).collect()
    }
    fn set_params(&mut self, params: &[f64]) -> Result<()> {
        let mut all = to_t::<T>(params);
        all.extend_from_slice(self.core.head_params());
        Ok(self.core.set_params(&all)?)
    }
    /// A continuous policy's log-stds, in the core's units (the policy's `[−1, 1]` scale).
    fn algo_state(&self) -> AlgoState {
        let l = self.core.head_params();
        let mut state = AlgoState::new();
        if !l.is_empty() {
            state.insert(LOG_STD.into(), l.iter().map(|v| v.as_f64()).collect());
        }
        state
    }
    fn set_algo_state(&mut self, state: &AlgoState) -> Result<()> {
        let head = self.core.head_params().len();
        for (name, values) in state {
            if name != LOG_STD || head == 0 {
                bail!("checkpoint algo_state has '{name}', which {} over this policy does not keep", self.algo);
            }
            if values.len() != head {
                bail!("checkpoint log_std has {} values, the policy has {head} action dimensions", values.len());
            }
            if values.iter().any(|v| !v.is_finite()) {
                bail!("checkpoint log_std contains a non-finite value");
            }
            let mut all = self.core.params().to_vec();
            all[self.n..].iter_mut().zip(values).for_each(|(p, &v)| *p = T::of(v));
            self.core.set_params(&all)?;
        }
        Ok(())
    }
    fn visit_state(&mut self, v: &mut dyn StateVisitor) -> Result<()> {
        self.core.visit_state(v)?;
        state::rng(v, &mut self.query_rng);
        Ok(())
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

    /// Episodes of one update longer than the compiled rollout are refused in one line that says what to
    /// lower (LunarLander's 1 000-step episodes overflow REINFORCE's default batch of 10).
    #[test]
    fn a_full_rollout_says_what_to_lower() {
        super::super::with_agent_stack(|| {
            let mlp: ModelSpec = MlpSpec { hidden: vec![5], ..MlpSpec::default() }.into();
            let mut agent = super::super::build(&config("seed002-reinforce-mlp", mlp).agent_spec()).unwrap();
            let obs = [0.0; 4];
            let a = crate::envs::Action::Discrete(0);
            let t = crate::agent::Transition {
                obs: &obs,
                action: &a,
                reward: 1.0,
                next_obs: &obs,
                terminated: false,
                truncated: false,
            };
            let e = (0..=super::ROLLOUT_CAPACITY).find_map(|_| agent.observe(&t).err()).unwrap();
            assert_eq!(
                e.0,
                "the reinforce rollout is full (5000 steps, the compiled capacity): the episodes of one update are \
                 longer than that; lower episodes_per_batch (REINFORCE, A2C) or the horizon (PPO)"
            );
        });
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
