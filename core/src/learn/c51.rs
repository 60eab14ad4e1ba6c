//! C51, the categorical (distributional) deep Q-learner of Bellemare et al. 2017, as TF-Agents'
//! `CategoricalDqnAgent` runs it: the model's outputs are, per action, logits of a distribution over the
//! return atoms of a [`ValueSupport`]; Q-values are the distributions' means; the target is the next state's
//! distribution for its best action under the target network, shifted by `r + γz` and projected onto the
//! atoms; the loss is the cross-entropy of the projected target against the online distribution of the
//! action taken. Allocation-free, generic over the model (MLP, or a VQC under a dense head) and over the
//! replay sampler (uniform or prioritized, whose priorities are then the per-sample cross-entropies).
//!
//! The replay loop — ε schedule, replay ring, target schedule, episode loop — is DQN's
//! ([`off_policy`](crate::learn::off_policy)); only `greedy` and `update` differ.

use crate::env::Environment;
use crate::error::{Error, Result};
use crate::learn::adam::{Adam, AdamConfig};
use crate::learn::dqn::{argmax, EpisodeStats, Exploration, TargetUpdate};
use crate::learn::off_policy::{self, OffPolicyAgent, ReplaySchedule};
use crate::learn::prioritized::PrioritizedConfig;
use crate::learn::replay::ReplayBuffer;
use crate::learn::sampler::{ReplaySampler, UniformReplay};
use crate::learn::state::{self, Resumable, StateVisitor};
use crate::learn::value_support::{cross_entropy, softmax, ValueSupport};
use crate::model::{Model, BATCH, MAX_OUTPUTS};
use crate::sim::rng::{below, seeded, uniform01, DefaultRng};
use crate::Real;

/// The most samples in one C51 update: seed 001's 600-episode classical run used 1 000 (DQN's
/// [`MAX_BATCH`](crate::learn::dqn::MAX_BATCH) stays small for microcontrollers, which C51 is not built for).
pub const MAX_C51_BATCH: usize = 1024;

/// Every C51 hyperparameter.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct C51Config {
    /// Discount γ.
    pub gamma: f64,
    /// Transitions per update.
    pub batch_size: usize,
    /// Replay memory size, at most the agent's compiled `CAP`.
    pub memory: usize,
    /// An update every this many environment steps.
    pub train_every: u64,
    /// Updates start once the buffer holds this many transitions (at least `batch_size`).
    pub learning_starts: usize,
    /// Target network schedule.
    pub target: TargetUpdate,
    /// ε schedule (ε-greedy on the distributions' means).
    pub exploration: Exploration,
    /// Double DQN: the online network's means pick the next action, the target network's distribution for
    /// it is projected.
    pub double_dqn: bool,
    /// Number of atoms (2..=101; TF-Agents: 51).
    pub atoms: usize,
    /// The smallest return on the support.
    pub v_min: f64,
    /// The largest return on the support.
    pub v_max: f64,
    /// The optimiser.
    pub adam: AdamConfig,
    /// Prioritized replay, for an agent built with
    /// [`PrioritizedReplay`](crate::learn::prioritized::PrioritizedReplay).
    pub prioritized: Option<PrioritizedConfig>,
}

impl C51Config {
    /// TF-Agents' `CategoricalDqnAgent` defaults where seed 001 does not say otherwise: γ 0.99, 51 atoms on
    /// Acrobot's returns [−500, 0] (seed 001's `min_q_value`, `max_q_value`), batch 64, one collect step and
    /// one update per iteration, the target network following every update (TF-Agents' period 1, τ 1), ε
    /// linear 1 → 0.01 over the first 1 000 steps, Adam 1e-5 (seed 001's classical learning rate).
    pub const SEED001: C51Config = C51Config {
        gamma: 0.99,
        batch_size: 64,
        memory: 10_000,
        train_every: 1,
        learning_starts: 1_000,
        target: TargetUpdate::Polyak { tau: 1.0 },
        exploration: Exploration::Linear { start: 1.0, end: 0.01, steps: 1_000 },
        double_dqn: false,
        atoms: 51,
        v_min: -500.0,
        v_max: 0.0,
        // TF-Agents' tutorials use plain Adam (`tf.keras.optimizers.Adam`), not the TFQ tutorial's AMSGrad.
        adam: AdamConfig { learning_rates: [1e-5; 4], amsgrad: false, epsilon: 1e-7, ..AdamConfig::TFQ },
        prioritized: None,
    };

    /// The support of the return distribution.
    pub fn support(&self) -> ValueSupport {
        ValueSupport { atoms: self.atoms, v_min: self.v_min, v_max: self.v_max }
    }

    /// Checks every value's range.
    pub fn validate(&self) -> Result<()> {
        ReplaySchedule {
            gamma: self.gamma,
            batch_size: self.batch_size,
            memory: self.memory,
            train_every: self.train_every,
            max_batch: MAX_C51_BATCH,
            target: &self.target,
            exploration: &self.exploration,
            adam: &self.adam,
        }
        .validate()?;
        self.support().validate()?;
        self.prioritized.as_ref().map_or(Ok(()), PrioritizedConfig::validate)
    }
}

impl Default for C51Config {
    fn default() -> Self {
        C51Config::SEED001
    }
}

/// A C51 agent over the model `Q` (outputs: `actions × atoms` logits, action-major) with up to `P`
/// parameters, observations of up to `OBS` values, a replay buffer of `CAP` transitions drawn by `S`, and
/// up to `K` model outputs.
pub struct C51<T, Q, const P: usize, const OBS: usize, const CAP: usize, const K: usize, S = UniformReplay> {
    q: Q,
    config: C51Config,
    support: ValueSupport,
    actions: usize,
    params: [T; P],
    target: [T; P],
    grad: [T; P],
    adam: Adam<T, P>,
    replay: ReplayBuffer<T, OBS, CAP>,
    sampler: S,
    rng: DefaultRng,
    n: usize,
    steps: u64,
    episodes: u64,
    epsilon: f64,
}

impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize, const K: usize, S: ReplaySampler>
    C51<T, Q, P, OBS, CAP, K, S>
{
    /// An agent with freshly initialised parameters (target = online) from `seed`. The model must have
    /// `actions × atoms` outputs.
    pub fn new(q: Q, actions: usize, config: C51Config, seed: u64) -> Result<Self> {
        config.validate()?;
        let support = config.support();
        let n = q.param_len();
        if n > P {
            return Err(Error::CapacityExceeded { capacity: P });
        }
        if q.input_len() > OBS {
            return Err(Error::CapacityExceeded { capacity: OBS });
        }
        if actions == 0 {
            return Err(Error::ZeroCount);
        }
        if actions > MAX_OUTPUTS {
            return Err(Error::CapacityExceeded { capacity: MAX_OUTPUTS });
        }
        if q.output_len() != actions * support.atoms {
            return Err(Error::LengthMismatch { got: q.output_len(), expected: actions * support.atoms });
        }
        if q.output_len() > K {
            return Err(Error::CapacityExceeded { capacity: K });
        }
        if config.memory > CAP {
            return Err(Error::CapacityExceeded { capacity: CAP });
        }
        let mut replay = ReplayBuffer::new();
        replay.set_limit(config.memory)?;
        let sampler = S::new(config.memory, config.prioritized.as_ref())?;
        let mut rng = seeded(seed);
        let mut params = [T::zero(); P];
        q.init(&mut params[..n], &mut rng)?;
        Ok(C51 {
            q,
            config,
            support,
            actions,
            params,
            target: params,
            grad: [T::zero(); P],
            adam: Adam::new(),
            replay,
            sampler,
            rng,
            n,
            steps: 0,
            episodes: 0,
            epsilon: config.exploration.start(),
        })
    }

    /// The online parameters.
    pub fn params(&self) -> &[T] {
        &self.params[..self.n]
    }
    /// Replaces the online and target parameters (loading a checkpoint).
    pub fn set_params(&mut self, params: &[T]) -> Result<()> {
        if params.len() != self.n {
            return Err(Error::LengthMismatch { got: params.len(), expected: self.n });
        }
        if params.iter().any(|p| !p.is_finite()) {
            return Err(Error::NonFinite);
        }
        self.params[..self.n].copy_from_slice(params);
        self.target[..self.n].copy_from_slice(params);
        Ok(())
    }
    /// The target network's parameters.
    pub fn target_params(&self) -> &[T] {
        &self.target[..self.n]
    }
    /// The model.
    pub fn model(&self) -> &Q {
        &self.q
    }
    /// The model, mutably (noise, estimator).
    pub fn model_mut(&mut self) -> &mut Q {
        &mut self.q
    }
    /// The hyperparameters.
    pub fn config(&self) -> &C51Config {
        &self.config
    }
    /// Number of actions.
    pub fn actions(&self) -> usize {
        self.actions
    }
    /// Current ε.
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }
    /// Environment steps observed.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// Episodes ended.
    pub fn episodes(&self) -> u64 {
        self.episodes
    }
    /// The replay buffer.
    pub fn replay(&self) -> &ReplayBuffer<T, OBS, CAP> {
        &self.replay
    }
    /// The replay sampler.
    pub fn sampler(&self) -> &S {
        &self.sampler
    }

    /// Per action, the probabilities of the atoms under the online network, into `out` (`actions × atoms`).
    pub fn distributions(&mut self, obs: &[T], out: &mut [T]) -> Result<()> {
        let k = self.q.output_len();
        if out.len() != k {
            return Err(Error::LengthMismatch { got: out.len(), expected: k });
        }
        let mut logits = [T::zero(); K];
        self.q.forward(&self.params[..self.n], obs, &mut logits[..k], &mut self.rng)?;
        let a = self.support.atoms;
        for (l, o) in logits[..k].chunks_exact(a).zip(out.chunks_exact_mut(a)) {
            softmax(l, o);
        }
        Ok(())
    }

    /// Q-values (the distributions' means) of the online network, into `out` (one per action).
    pub fn q_values(&mut self, obs: &[T], out: &mut [T]) -> Result<()> {
        if out.len() != self.actions {
            return Err(Error::LengthMismatch { got: out.len(), expected: self.actions });
        }
        let k = self.q.output_len();
        let mut probs = [T::zero(); K];
        self.distributions(obs, &mut probs[..k])?;
        means(&self.support, &probs[..k], out);
        Ok(())
    }

    /// The action with the largest mean return (lowest index on ties).
    pub fn greedy(&mut self, obs: &[T]) -> Result<usize> {
        let mut qv = [T::zero(); MAX_OUTPUTS];
        self.q_values(obs, &mut qv[..self.actions])?;
        Ok(argmax(&qv[..self.actions]))
    }

    /// ε-greedy action.
    pub fn act(&mut self, obs: &[T]) -> Result<usize> {
        if let Some(e) = self.config.exploration.at_step(self.steps) {
            self.epsilon = e;
        }
        if uniform01(&mut self.rng) < self.epsilon {
            crate::model::check_observation(obs, self.q.input_len())?;
            Ok(below(&mut self.rng, self.actions))
        } else {
            self.greedy(obs)
        }
    }

    /// Records a transition; every `train_every` steps runs an update (returning its loss), and keeps the
    /// target network on its schedule.
    pub fn observe(
        &mut self,
        obs: &[T],
        action: usize,
        reward: T,
        next_obs: &[T],
        terminated: bool,
    ) -> Result<Option<T>> {
        let t = off_policy::transition(obs, action, reward, next_obs, terminated, self.q.input_len(), self.actions)?;
        self.replay.push(t);
        self.sampler.pushed();
        self.steps += 1;
        let mut loss = None;
        let starts = self.config.learning_starts.max(self.config.batch_size);
        if self.steps.is_multiple_of(self.config.train_every) && self.replay.len() >= starts {
            loss = Some(self.update()?);
        }
        if self.config.target.copies_at(self.steps) {
            self.target = self.params;
        }
        Ok(loss)
    }

    /// Ends an episode: decays ε on the multiplicative schedule.
    pub fn end_episode(&mut self) {
        self.episodes += 1;
        self.epsilon = self.config.exploration.after_episode(self.epsilon);
    }

    /// One gradient step on a sampled batch: for each transition the target distribution
    /// `Φ(r + γ(1−done)·Z_target(s', a*))`, `a*` the best mean under the target network (Double DQN: the
    /// online one), then the cross-entropy against `softmax(logits(s, a))`, weighted by the sampler's
    /// importance weights and averaged. Returns the mean loss.
    pub fn update(&mut self) -> Result<T> {
        let b = self.config.batch_size;
        let (k, d, n, atoms, actions) =
            (self.q.output_len(), self.q.input_len(), self.n, self.support.atoms, self.actions);
        let mut idx = [0usize; MAX_C51_BATCH];
        let mut weights = [T::one(); MAX_C51_BATCH];
        self.sampler.sample(&mut self.rng, self.replay.len(), self.steps, &mut idx[..b], &mut weights[..b])?;
        let inv_b = T::one() / T::of(b as f64);
        self.grad[..n].iter_mut().for_each(|g| *g = T::zero());
        let mut total = T::zero();
        let mut errors = [0.0f64; MAX_C51_BATCH];
        // Chunk by chunk: targets from the target network (and the online one for Double DQN), then the
        // chunk's cross-entropy gradients, so no `MAX_BATCH × K` table of targets is needed.
        for c0 in (0..b).step_by(BATCH) {
            let chunk = &idx[c0..b.min(c0 + BATCH)];
            let m = chunk.len();
            let mut obs = [[T::zero(); OBS]; BATCH];
            let mut next_obs = [[T::zero(); OBS]; BATCH];
            let (obs, next_obs) = (obs.as_flattened_mut(), next_obs.as_flattened_mut());
            let mut taken = [0usize; BATCH];
            let mut rewards = [0.0f64; BATCH];
            let mut discounts = [0.0f64; BATCH];
            for (r, &i) in chunk.iter().enumerate() {
                let t = self.replay.get(i).ok_or(Error::IndexOutOfRange { index: i, len: self.replay.len() })?;
                obs[r * d..(r + 1) * d].copy_from_slice(&t.obs[..d]);
                next_obs[r * d..(r + 1) * d].copy_from_slice(&t.next_obs[..d]);
                taken[r] = t.action as usize;
                rewards[r] = t.reward.as_f64();
                discounts[r] = if t.terminated { 0.0 } else { self.config.gamma };
            }
            // Next-state distributions: terminal rows are evaluated too (their projection ignores them), so
            // a chunk is one batched call whatever its mix.
            let mut zt = [[T::zero(); K]; BATCH];
            let mut zo = [[T::zero(); K]; BATCH];
            self.q.forward_batch(&self.target[..n], &next_obs[..m * d], m, flat(&mut zt, k, m), &mut self.rng)?;
            if self.config.double_dqn {
                self.q.forward_batch(&self.params[..n], &next_obs[..m * d], m, flat(&mut zo, k, m), &mut self.rng)?;
            }
            let mut targets = [[T::zero(); K]; BATCH];
            for r in 0..m {
                let mut pt = [T::zero(); K];
                for (l, p) in row(&zt, k, r).chunks_exact(atoms).zip(pt[..k].chunks_exact_mut(atoms)) {
                    softmax(l, p);
                }
                let mut qv = [T::zero(); MAX_OUTPUTS];
                if self.config.double_dqn {
                    let mut po = [T::zero(); K];
                    for (l, p) in row(&zo, k, r).chunks_exact(atoms).zip(po[..k].chunks_exact_mut(atoms)) {
                        softmax(l, p);
                    }
                    means(&self.support, &po[..k], &mut qv[..actions]);
                } else {
                    means(&self.support, &pt[..k], &mut qv[..actions]);
                }
                let best = argmax(&qv[..actions]);
                let next = &pt[best * atoms..(best + 1) * atoms];
                self.support.project(rewards[r], discounts[r], next, &mut targets[r][..atoms])?;
            }
            let mut out = [[T::zero(); K]; BATCH];
            let mut seed = |s: usize, logits: &[T], dz: &mut [T]| {
                let a = taken[s];
                let w = weights[c0 + s];
                dz.iter_mut().for_each(|x| *x = T::zero());
                let slice = a * atoms..(a + 1) * atoms;
                let l = cross_entropy(&logits[slice.clone()], &targets[s][..atoms], &mut dz[slice.clone()]);
                errors[c0 + s] = l.as_f64();
                total = total + l * w;
                dz[slice].iter_mut().for_each(|g| *g = *g * w * inv_b);
            };
            self.q.forward_vjp_batch(
                &self.params[..n],
                &obs[..m * d],
                m,
                flat(&mut out, k, m),
                &mut seed,
                &mut self.grad[..n],
                &mut self.rng,
            )?;
        }
        self.adam.step(&mut self.params[..n], &mut self.grad[..n], self.q.groups(), &self.config.adam)?;
        self.config.target.follow(&mut self.target[..n], &self.params[..n]);
        self.sampler.update(&idx[..b], &errors[..b])?;
        Ok(total * inv_b)
    }

    /// Runs one training episode on `env` (reset with `seed` if given).
    pub fn train_episode<E: Environment<T>>(&mut self, env: &mut E, seed: Option<u64>) -> Result<EpisodeStats> {
        off_policy::run_episode::<T, Self, E, OBS>(self, env, seed, true)
    }

    /// Runs one greedy episode without learning.
    pub fn eval_episode<E: Environment<T>>(&mut self, env: &mut E, seed: Option<u64>) -> Result<EpisodeStats> {
        off_policy::run_episode::<T, Self, E, OBS>(self, env, seed, false)
    }
}

/// The first `m` rows of a `[[T; K]; BATCH]` table as one packed slice of `m` rows of `k` values, the layout
/// [`Model::forward_batch`] reads and writes. Rows are `K` apart in the table, so the packing goes through
/// the table's flat view: row `r` of the packed slice starts at `r·k`.
fn flat<T, const K: usize>(table: &mut [[T; K]; BATCH], k: usize, m: usize) -> &mut [T] {
    &mut table.as_flattened_mut()[..m * k]
}

/// Row `r` of a table packed by [`flat`].
fn row<T, const K: usize>(table: &[[T; K]; BATCH], k: usize, r: usize) -> &[T] {
    &table.as_flattened()[r * k..(r + 1) * k]
}

/// Per action, the mean of its distribution (`probs` action-major, `atoms` each).
fn means<T: Real>(support: &ValueSupport, probs: &[T], out: &mut [T]) {
    for (q, p) in out.iter_mut().zip(probs.chunks_exact(support.atoms)) {
        *q = support.mean(p);
    }
}

impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize, const K: usize, S: ReplaySampler>
    OffPolicyAgent<T> for C51<T, Q, P, OBS, CAP, K, S>
{
    fn input_len(&self) -> usize {
        self.q.input_len()
    }
    fn action_count(&self) -> usize {
        self.actions
    }
    fn act(&mut self, obs: &[T]) -> Result<usize> {
        C51::act(self, obs)
    }
    fn greedy(&mut self, obs: &[T]) -> Result<usize> {
        C51::greedy(self, obs)
    }
    fn observe(&mut self, obs: &[T], action: usize, reward: T, next_obs: &[T], terminated: bool) -> Result<Option<T>> {
        C51::observe(self, obs, action, reward, next_obs, terminated)
    }
    fn end_episode(&mut self) {
        C51::end_episode(self)
    }
}

/// The parameter count, online and target parameters, Adam, the replay ring, the sampler, the random stream,
/// the counters and ε (DQN's walk).
impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize, const K: usize, S: ReplaySampler>
    Resumable for C51<T, Q, P, OBS, CAP, K, S>
{
    fn visit_state(&mut self, v: &mut dyn StateVisitor) -> Result<()> {
        state::size(v, self.n)?;
        state::reals(v, &mut self.params);
        state::reals(v, &mut self.target);
        self.adam.visit_state(v)?;
        self.replay.visit_state(v)?;
        self.sampler.visit_state(v)?;
        state::rng(v, &mut self.rng);
        state::counter(v, &mut self.steps);
        state::counter(v, &mut self.episodes);
        state::float(v, &mut self.epsilon);
        Ok(())
    }
}
