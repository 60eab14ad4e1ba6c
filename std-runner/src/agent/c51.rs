//! C51 behind the [`Agent`] trait: the core's distributional agent with prioritized replay available, its
//! checks and flags, and its build over any model. A classical model (the MLP) is built with `actions ×
//! atoms` outputs, the categorical logits themselves; a quantum model keeps one expectation per action
//! (seed 001's ⟨Z0Z1⟩, ⟨Z2Z3⟩, ⟨Z4Z5⟩) and gets a dense categorical head on them, whose weights a checkpoint
//! keeps as `algo_state.categorical_head`.

use super::dqn::REPLAY_CAPACITY;
use super::flags::{set, ReplayLoop};
use super::{Agent, AlgoFamily, AlgoFlags, AlgoState, AlgoStats, Mode, Transition};
use crate::bail;
use crate::envs::{Action, ActionSpace, AnyEnv};
use crate::error::{CliError, Result};
use crate::model::{DynModel, ModelOps};
use crate::spec::NoiseSpec;
use decohere_core::learn::state::{self, StateVisitor};
use decohere_core::model::dense_head::DenseHead;
use decohere_core::sim::rng::{seeded, DefaultRng};
use decohere_core::{C51Config, EpisodeStats, Estimator, Model, PrioritizedReplay, Real, C51};

/// The most categorical outputs (actions × atoms) compiled in: Acrobot's 3 × 51 = 153 fits, so do 10 actions
/// of 51 atoms.
pub const MAX_CATEGORICAL_OUTPUTS: usize = 512;

/// Parameter capacity of every C51 agent: seed 001's 600-episode network, 6 → 3 × 600 → 3 × 51, has 817 353
/// (the wide MLP's compiled capacity is 885 256); a VQC under its head has a few hundred to a few thousand.
const C51_PARAMS: usize = 900_000;

/// The name of the categorical head's weights in a checkpoint's `algo_state`.
const HEAD: &str = "categorical_head";

/// The name of the return support (`[atoms, v_min, v_max]`) in a checkpoint's `algo_state`: the outputs mean
/// nothing without it, so a restored agent takes it from there rather than from the defaults.
pub const SUPPORT: &str = "support";

/// A configuration with the support a checkpoint recorded.
pub fn with_support(mut c: C51Config, support: &[f64]) -> Result<C51Config> {
    match *support {
        [atoms, v_min, v_max] if atoms.fract() == 0.0 && atoms >= 0.0 => {
            (c.atoms, c.v_min, c.v_max) = (atoms as usize, v_min, v_max);
            c.support().validate().map_err(|e| CliError(format!("checkpoint algo_state.{SUPPORT}: {e}")))?;
            Ok(c)
        }
        _ => bail!("checkpoint algo_state.{SUPPORT} must be [atoms, v_min, v_max], got {support:?}"),
    }
}

type Core<T, Q, const P: usize, const O: usize> =
    C51<T, Q, P, O, REPLAY_CAPACITY, MAX_CATEGORICAL_OUTPUTS, PrioritizedReplay<REPLAY_CAPACITY>>;

impl AlgoFamily for C51Config {
    /// TF-Agents' categorical DQN as seed 001 ran it.
    fn defaults() -> Self {
        C51Config::SEED001
    }

    fn validate(&self) -> Result<()> {
        C51Config::validate(self).map_err(|e| CliError(format!("invalid C51 hyperparameter: {e}")))?;
        if self.memory > REPLAY_CAPACITY {
            bail!("memory = {} exceeds the compiled replay capacity {REPLAY_CAPACITY}", self.memory);
        }
        Ok(())
    }

    fn apply_flags(&mut self, f: &AlgoFlags) -> Result<()> {
        f.refuse_others("c51", OWN_FLAGS)?;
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
        set(&mut self.atoms, f.atoms);
        set(&mut self.v_min, f.v_min);
        set(&mut self.v_max, f.v_max);
        Ok(())
    }

    fn outputs(&self, actions: usize, quantum: bool) -> usize {
        if quantum {
            actions
        } else {
            actions * self.atoms
        }
    }

    fn actions_of(&self, outputs: usize, quantum: bool) -> usize {
        if quantum {
            outputs
        } else {
            outputs / self.atoms.max(1)
        }
    }

    fn boxed<T: Real, const P: usize, const O: usize>(
        &self,
        q: DynModel<T>,
        space: ActionSpace,
        seed: u64,
    ) -> Result<Box<dyn Agent>> {
        let actions = space.outputs();
        let outputs = actions * self.atoms;
        if outputs > MAX_CATEGORICAL_OUTPUTS {
            bail!(
                "{actions} actions × {} atoms = {outputs} categorical outputs: at most {MAX_CATEGORICAL_OUTPUTS} are \
                 compiled in",
                self.atoms
            );
        }
        let invalid = |e| CliError(format!("invalid C51 configuration: {e}"));
        // The head goes on the boxed model, so it is compiled once per precision rather than per VQC.
        let inner_len = q.param_len();
        let model = q;
        let (model, head_len) = if model.output_len() == outputs {
            (model, 0)
        } else {
            let head = DenseHead::new(model, outputs).map_err(invalid)?;
            let head_len = head.param_len() - inner_len;
            (DynModel(Box::new(head)), head_len)
        };
        if model.param_len() > C51_PARAMS {
            bail!("the model has {} parameters: C51 is compiled for at most {C51_PARAMS}", model.param_len());
        }
        let core = Box::new(Core::<T, DynModel<T>, C51_PARAMS, O>::new(model, actions, *self, seed).map_err(invalid)?);
        Ok(Box::new(C51Agent { c51: core, head_len, query_rng: query_rng(seed) }))
    }
}

fn query_rng(seed: u64) -> DefaultRng {
    seeded(crate::seeds::query_rng_seed(seed))
}

/// C51's own flags (besides the shared optimiser and discount ones).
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
    "--atoms",
    "--v-min",
    "--v-max",
    "--prioritized",
    "--per-alpha",
    "--per-beta",
];

/// The core's C51 over model `Q`; the last `head_len` parameters are a categorical head the runner added.
struct C51Agent<T, Q, const P: usize, const O: usize> {
    c51: Box<Core<T, Q, P, O>>,
    head_len: usize,
    /// Draws of one-off queries (expectations), apart from the stream training and evaluation use.
    query_rng: DefaultRng,
}

fn to_t<T: Real>(x: &[f64]) -> Vec<T> {
    x.iter().map(|&v| T::of(v)).collect()
}

impl<T: Real, Q: ModelOps<T>, const P: usize, const O: usize> C51Agent<T, Q, P, O> {
    /// Where the model's own parameters end and the head's begin.
    fn model_len(&self) -> usize {
        self.c51.params().len() - self.head_len
    }

    /// Replaces the parameters from `model` and `head` slices (either taken from the current ones).
    fn set_parts(&mut self, model: Option<&[f64]>, head: Option<&[f64]>) -> Result<()> {
        let mut all: Vec<f64> = self.c51.params().iter().map(|p| p.as_f64()).collect();
        let m = self.model_len();
        if let Some(p) = model {
            if p.len() != m {
                bail!("{} model parameters given where the model has {m}", p.len());
            }
            all[..m].copy_from_slice(p);
        }
        if let Some(h) = head {
            if h.len() != self.head_len {
                bail!("checkpoint algo_state.{HEAD} has {} values where the head has {}", h.len(), self.head_len);
            }
            all[m..].copy_from_slice(h);
        }
        Ok(self.c51.set_params(&to_t::<T>(&all))?)
    }
}

impl<T: Real, Q: ModelOps<T>, const P: usize, const O: usize> Agent for C51Agent<T, Q, P, O> {
    fn algo(&self) -> super::Algo {
        super::Algo::C51
    }
    fn act(&mut self, obs: &[f64], mode: Mode) -> Result<Action> {
        let obs = to_t::<T>(obs);
        Ok(Action::Discrete(match mode {
            Mode::Train => self.c51.act(&obs)?,
            Mode::Greedy | Mode::Sample => self.c51.greedy(&obs)?,
        }))
    }
    fn observe(&mut self, t: &Transition<'_>) -> Result<Option<f64>> {
        let (obs, next) = (to_t::<T>(t.obs), to_t::<T>(t.next_obs));
        let loss = self.c51.observe(&obs, t.index()?, T::of(t.reward), &next, t.terminated)?;
        Ok(loss.map(|l| l.as_f64()))
    }
    fn end_episode(&mut self) -> Result<Option<f64>> {
        self.c51.end_episode();
        Ok(None)
    }
    // The core's own loop, as DQN runs it (the same steps as the trait's loop).
    fn train_episode(&mut self, env: &mut AnyEnv) -> Result<EpisodeStats> {
        Ok(self.c51.train_episode(env, None)?)
    }
    fn eval_episode(&mut self, env: &mut AnyEnv) -> Result<EpisodeStats> {
        Ok(self.c51.eval_episode(env, None)?)
    }
    fn stats(&self) -> AlgoStats {
        vec![("epsilon", self.c51.epsilon())]
    }
    /// The Q-values: each action's mean return under its distribution.
    fn outputs(&mut self, obs: &[f64]) -> Result<Vec<f64>> {
        let mut out = vec![T::zero(); self.c51.actions()];
        self.c51.q_values(&to_t::<T>(obs), &mut out)?;
        Ok(out.iter().map(|v| v.as_f64()).collect())
    }
    fn expectations(&mut self, obs: &[f64]) -> Result<Option<Vec<f64>>> {
        let params = self.c51.params().to_vec();
        let e = self.c51.model_mut().expectations(&params, &to_t::<T>(obs), &mut self.query_rng)?;
        Ok(e.map(|v| v.iter().map(|x| x.as_f64()).collect()))
    }
    fn params(&self) -> Vec<f64> {
        self.c51.params()[..self.model_len()].iter().map(|p| p.as_f64()).collect()
    }
    fn set_params(&mut self, params: &[f64]) -> Result<()> {
        self.set_parts(Some(params), None)
    }
    fn algo_state(&self) -> AlgoState {
        let mut s = AlgoState::new();
        let c = self.c51.config();
        s.insert(SUPPORT.into(), vec![c.atoms as f64, c.v_min, c.v_max]);
        if self.head_len > 0 {
            s.insert(HEAD.into(), self.c51.params()[self.model_len()..].iter().map(|p| p.as_f64()).collect());
        }
        s
    }
    fn set_algo_state(&mut self, state: &AlgoState) -> Result<()> {
        for name in state.keys() {
            if name != SUPPORT && (name != HEAD || self.head_len == 0) {
                bail!("checkpoint algo_state has '{name}', which c51 over this model does not keep");
            }
        }
        if let Some(s) = state.get(SUPPORT) {
            let c = self.c51.config();
            if *s != [c.atoms as f64, c.v_min, c.v_max] {
                bail!(
                    "checkpoint algo_state.{SUPPORT} {s:?} is not this agent's [{}, {}, {}]",
                    c.atoms,
                    c.v_min,
                    c.v_max
                );
            }
        }
        match state.get(HEAD) {
            Some(h) => self.set_parts(None, Some(h)),
            None if self.head_len > 0 => bail!("checkpoint algo_state lacks '{HEAD}', the categorical head's weights"),
            None => Ok(()),
        }
    }
    fn visit_state(&mut self, v: &mut dyn StateVisitor) -> Result<()> {
        decohere_core::Resumable::visit_state(&mut *self.c51, v)?;
        state::rng(v, &mut self.query_rng);
        Ok(())
    }
    fn set_noise(&mut self, noise: &NoiseSpec) -> Result<()> {
        let m = noise.model::<T>()?;
        self.c51.model_mut().set_noise(m)
    }
    fn set_estimator(&mut self, estimator: Estimator) -> Result<()> {
        self.c51.model_mut().set_estimator(estimator)
    }
    fn steps(&self) -> u64 {
        self.c51.steps()
    }
    fn param_len(&self) -> usize {
        self.c51.model().param_len()
    }
}
