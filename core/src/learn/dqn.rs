//! Deep Q-learning with experience replay and a target network (Mnih et al.; the TensorFlow Quantum
//! tutorial's training loop), generic over the Q-function and allocation-free.
//!
//! Every hyperparameter has one named default in [`DqnConfig::TFQ`]; read `act`, `observe` and `update` top to
//! bottom for the whole algorithm.

use crate::env::Environment;
use crate::error::{Error, Result};
use crate::learn::adam::{Adam, AdamConfig};
use crate::learn::off_policy::{self, OffPolicyAgent, ReplaySchedule};
use crate::learn::prioritized::PrioritizedConfig;
use crate::learn::replay::ReplayBuffer;
use crate::learn::sampler::{ReplaySampler, UniformReplay};
use crate::learn::state::{self, Resumable, StateVisitor};
use crate::model::{Model, BATCH, MAX_OUTPUTS};
use crate::sim::rng::{below, seeded, uniform01, DefaultRng};
use crate::Real;

/// The most samples in one update.
pub const MAX_BATCH: usize = 256;

/// How ε, the probability of a random action, falls.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Exploration {
    /// `ε ← max(ε·decay, floor)` after every episode (the tutorial: 1 → 0.01 by ×0.99).
    Multiplicative {
        /// ε at the start.
        start: f64,
        /// The floor.
        floor: f64,
        /// Factor per episode.
        decay: f64,
    },
    /// ε falls linearly from `start` to `end` over `steps` environment steps, then stays.
    Linear {
        /// ε at step 0.
        start: f64,
        /// ε from `steps` on.
        end: f64,
        /// Length of the ramp.
        steps: u64,
    },
}

/// How the target network follows the online one.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum TargetUpdate {
    /// Copy every `every` environment steps.
    Hard {
        /// Period in steps.
        every: u64,
    },
    /// `target ← τ·online + (1−τ)·target` after every update.
    Polyak {
        /// τ ∈ (0, 1].
        tau: f64,
    },
}

/// The regression loss on the taken action's Q-value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Loss {
    /// Huber with δ = 1 (Keras's default), averaged over the batch.
    Huber,
    /// Mean squared error.
    Mse,
}

/// Every DQN hyperparameter.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct DqnConfig {
    /// Discount γ.
    pub gamma: f64,
    /// Transitions per update.
    pub batch_size: usize,
    /// Replay memory size (the newest this many transitions), at most the agent's compiled `CAP`.
    pub memory: usize,
    /// An update every this many environment steps.
    pub train_every: u64,
    /// Updates start once the buffer holds this many transitions (at least `batch_size`).
    pub learning_starts: usize,
    /// Target network schedule.
    pub target: TargetUpdate,
    /// ε schedule.
    pub exploration: Exploration,
    /// Loss.
    pub loss: Loss,
    /// Double DQN: the online network picks the next action, the target network values it.
    pub double_dqn: bool,
    /// The optimiser.
    pub adam: AdamConfig,
    /// Prioritized replay (Schaul et al.), for an agent built with
    /// [`PrioritizedReplay`](crate::learn::prioritized::PrioritizedReplay); uniform draws when absent.
    pub prioritized: Option<PrioritizedConfig>,
}

impl DqnConfig {
    /// The TensorFlow Quantum tutorial's values: γ 0.99, batch 16, train every 10 steps, target copied every
    /// 30, ε 1 → 0.01 by ×0.99 per episode, Huber loss, Adam(AMSGrad) 0.001 / 0.001 / 0.1.
    pub const TFQ: DqnConfig = DqnConfig {
        gamma: 0.99,
        batch_size: 16,
        memory: 10_000,
        train_every: 10,
        learning_starts: 16,
        target: TargetUpdate::Hard { every: 30 },
        exploration: Exploration::Multiplicative { start: 1.0, floor: 0.01, decay: 0.99 },
        loss: Loss::Huber,
        double_dqn: false,
        adam: AdamConfig::TFQ,
        prioritized: None,
    };

    /// Checks every value's range.
    pub fn validate(&self) -> Result<()> {
        ReplaySchedule {
            gamma: self.gamma,
            batch_size: self.batch_size,
            memory: self.memory,
            train_every: self.train_every,
            max_batch: MAX_BATCH,
            target: &self.target,
            exploration: &self.exploration,
            adam: &self.adam,
        }
        .validate()?;
        self.prioritized.as_ref().map_or(Ok(()), PrioritizedConfig::validate)
    }
}

impl Default for DqnConfig {
    fn default() -> Self {
        DqnConfig::TFQ
    }
}

/// What one episode did.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EpisodeStats {
    /// Sum of rewards.
    pub episode_return: f64,
    /// Steps taken.
    pub steps: usize,
    /// Whether it ended in a terminal state (rather than by truncation).
    pub terminated: bool,
    /// Updates made during it.
    pub updates: usize,
    /// Mean loss of those updates (0 without updates).
    pub mean_loss: f64,
}

/// A DQN agent over the Q-function `Q` with up to `P` parameters, observations of up to `OBS` values and a
/// replay buffer of `CAP` transitions drawn by `S` (uniformly unless said otherwise).
pub struct Dqn<T, Q, const P: usize, const OBS: usize, const CAP: usize, S = UniformReplay> {
    q: Q,
    config: DqnConfig,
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

impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize, S: ReplaySampler>
    Dqn<T, Q, P, OBS, CAP, S>
{
    /// An agent with freshly initialised parameters (target = online) from `seed`.
    pub fn new(q: Q, config: DqnConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        let n = q.param_len();
        if n > P {
            return Err(Error::CapacityExceeded { capacity: P });
        }
        if q.input_len() > OBS {
            return Err(Error::CapacityExceeded { capacity: OBS });
        }
        if q.output_len() > MAX_OUTPUTS || q.output_len() > u16::MAX as usize {
            return Err(Error::CapacityExceeded { capacity: MAX_OUTPUTS });
        }
        let mut replay = ReplayBuffer::new();
        replay.set_limit(config.memory.min(CAP))?;
        if config.memory > CAP {
            return Err(Error::CapacityExceeded { capacity: CAP });
        }
        let sampler = S::new(config.memory, config.prioritized.as_ref())?;
        let mut rng = seeded(seed);
        let mut params = [T::zero(); P];
        q.init(&mut params[..n], &mut rng)?;
        let epsilon = config.exploration.start();
        Ok(Dqn {
            q,
            config,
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
            epsilon,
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
    /// The Q-function (its shape, noise, estimator).
    pub fn q_function(&self) -> &Q {
        &self.q
    }
    /// The Q-function, mutably (to change the noise or estimator for evaluation).
    pub fn q_function_mut(&mut self) -> &mut Q {
        &mut self.q
    }
    /// The hyperparameters.
    pub fn config(&self) -> &DqnConfig {
        &self.config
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
    /// The replay sampler (its priorities, when prioritized).
    pub fn sampler(&self) -> &S {
        &self.sampler
    }
    /// The optimiser state.
    pub fn optimizer(&self) -> &Adam<T, P> {
        &self.adam
    }
    /// The agent's random stream (exploration, sampling, stochastic estimators).
    pub fn rng(&self) -> &DefaultRng {
        &self.rng
    }

    /// Q-values of the online network.
    pub fn q_values(&mut self, obs: &[T], out: &mut [T]) -> Result<()> {
        self.q.forward(&self.params[..self.n], obs, out, &mut self.rng)
    }

    /// The action with the largest online Q-value (lowest index on ties).
    pub fn greedy(&mut self, obs: &[T]) -> Result<usize> {
        let mut qv = [T::zero(); MAX_OUTPUTS];
        let k = self.q.output_len();
        self.q.forward(&self.params[..self.n], obs, &mut qv[..k], &mut self.rng)?;
        Ok(argmax(&qv[..k]))
    }

    /// ε-greedy action.
    pub fn act(&mut self, obs: &[T]) -> Result<usize> {
        if let Some(e) = self.config.exploration.at_step(self.steps) {
            self.epsilon = e;
        }
        if uniform01(&mut self.rng) < self.epsilon {
            crate::model::check_observation(obs, self.q.input_len())?;
            Ok(below(&mut self.rng, self.q.output_len()))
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
        let (d, k) = (self.q.input_len(), self.q.output_len());
        let t = off_policy::transition(obs, action, reward, next_obs, terminated, d, k)?;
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

    /// One gradient step on a sampled batch: `y = r + γ·(1−done)·max_a Q_target(s', a)` (Double DQN: the
    /// target values the online network's argmax), loss on `Q(s, a)` weighted by the sampler's importance
    /// weights (1 for uniform draws). Returns the batch's mean loss; a prioritized sampler then learns each
    /// sample's |TD error|.
    pub fn update(&mut self) -> Result<T> {
        let b = self.config.batch_size;
        let mut idx = [0usize; MAX_BATCH];
        let mut weights = [T::one(); MAX_BATCH];
        self.sampler.sample(&mut self.rng, self.replay.len(), self.steps, &mut idx[..b], &mut weights[..b])?;
        let k = self.q.output_len();
        let d = self.q.input_len();
        let n = self.n;
        let gamma = T::of(self.config.gamma);
        let inv_b = T::one() / T::of(b as f64);
        self.grad[..n].iter_mut().for_each(|g| *g = T::zero());
        // All targets first, then all gradients: each phase evaluates one parameter vector, so a model that
        // compiles a program per parameter vector compiles twice per update instead of twice per sample. Samples
        // go to the model `BATCH` at a time (packed, `d` values each), for models that evaluate them together.
        let mut targets = [T::zero(); MAX_BATCH];
        for c0 in (0..b).step_by(BATCH) {
            let chunk = &idx[c0..b.min(c0 + BATCH)];
            let mut next_obs = [[T::zero(); OBS]; BATCH];
            let next_obs = next_obs.as_flattened_mut();
            // Rows of the chunk whose transition did not terminate: only those bootstrap.
            let mut rows = heapless::Vec::<usize, BATCH>::new();
            for (r, &i) in chunk.iter().enumerate() {
                let t = self.replay.get(i).ok_or(Error::IndexOutOfRange { index: i, len: self.replay.len() })?;
                targets[c0 + r] = t.reward;
                if !t.terminated {
                    let m = rows.len();
                    next_obs[m * d..(m + 1) * d].copy_from_slice(&t.next_obs[..d]);
                    rows.push(r).map_err(|_| Error::CapacityExceeded { capacity: BATCH })?;
                }
            }
            let m = rows.len();
            if m == 0 {
                continue;
            }
            let mut qt = [T::zero(); BATCH * MAX_OUTPUTS];
            let mut qo = [T::zero(); BATCH * MAX_OUTPUTS];
            self.q.forward_batch(&self.target[..n], &next_obs[..m * d], m, &mut qt[..m * k], &mut self.rng)?;
            // Double DQN: the chunk's online forwards after its target forwards (a stochastic estimator draws
            // them in this order; before batching they alternated sample by sample).
            if self.config.double_dqn {
                self.q.forward_batch(&self.params[..n], &next_obs[..m * d], m, &mut qo[..m * k], &mut self.rng)?;
            }
            for (s, &r) in rows.iter().enumerate() {
                let qt = &qt[s * k..(s + 1) * k];
                let next = if self.config.double_dqn { qt[argmax(&qo[s * k..(s + 1) * k])] } else { qt[argmax(qt)] };
                targets[c0 + r] = targets[c0 + r] + gamma * next;
            }
        }
        let mut total = T::zero();
        let mut errors = [0.0f64; MAX_BATCH];
        let loss_kind = self.config.loss;
        for c0 in (0..b).step_by(BATCH) {
            let chunk = &idx[c0..b.min(c0 + BATCH)];
            let mut obs = [[T::zero(); OBS]; BATCH];
            let obs = obs.as_flattened_mut();
            let mut actions = [0usize; BATCH];
            for (r, &i) in chunk.iter().enumerate() {
                let t = self.replay.get(i).ok_or(Error::IndexOutOfRange { index: i, len: self.replay.len() })?;
                obs[r * d..(r + 1) * d].copy_from_slice(&t.obs[..d]);
                actions[r] = t.action as usize;
            }
            let m = chunk.len();
            let mut out = [T::zero(); BATCH * MAX_OUTPUTS];
            let mut seed = |s: usize, q: &[T], dq: &mut [T]| {
                let (a, y, w) = (actions[s], targets[c0 + s], weights[c0 + s]);
                let (l, g) = loss_and_grad(loss_kind, q[a] - y);
                errors[c0 + s] = (q[a] - y).as_f64();
                // Uniform draws weigh 1, and `x·1` is `x` to the bit: the loss and gradient of before.
                total = total + l * w;
                dq.iter_mut().for_each(|x| *x = T::zero());
                dq[a] = g * w * inv_b;
            };
            self.q.forward_vjp_batch(
                &self.params[..n],
                &obs[..m * d],
                m,
                &mut out[..m * k],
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

    /// Runs one training episode on `env` (reset with `seed` if given) until it terminates or truncates.
    pub fn train_episode<E: Environment<T>>(&mut self, env: &mut E, seed: Option<u64>) -> Result<EpisodeStats> {
        self.episode(env, seed, true)
    }

    /// Runs one greedy episode without learning.
    pub fn eval_episode<E: Environment<T>>(&mut self, env: &mut E, seed: Option<u64>) -> Result<EpisodeStats> {
        self.episode(env, seed, false)
    }

    fn episode<E: Environment<T>>(&mut self, env: &mut E, seed: Option<u64>, train: bool) -> Result<EpisodeStats> {
        off_policy::run_episode::<T, Self, E, OBS>(self, env, seed, train)
    }
}

impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize, S: ReplaySampler> OffPolicyAgent<T>
    for Dqn<T, Q, P, OBS, CAP, S>
{
    fn input_len(&self) -> usize {
        self.q.input_len()
    }
    fn action_count(&self) -> usize {
        self.q.output_len()
    }
    fn act(&mut self, obs: &[T]) -> Result<usize> {
        Dqn::act(self, obs)
    }
    fn greedy(&mut self, obs: &[T]) -> Result<usize> {
        Dqn::greedy(self, obs)
    }
    fn observe(&mut self, obs: &[T], action: usize, reward: T, next_obs: &[T], terminated: bool) -> Result<Option<T>> {
        Dqn::observe(self, obs, action, reward, next_obs, terminated)
    }
    fn end_episode(&mut self) {
        Dqn::end_episode(self)
    }
}

/// The loss of a residual `d = Q − y` and its derivative.
fn loss_and_grad<T: Real>(kind: Loss, d: T) -> (T, T) {
    match kind {
        Loss::Mse => (d * d, T::of(2.0) * d),
        Loss::Huber => {
            if d.abs() <= T::one() {
                (T::of(0.5) * d * d, d)
            } else {
                (d.abs() - T::of(0.5), d.signum())
            }
        }
    }
}

/// Index of the largest value: the first on ties, never a NaN while some value is not NaN, and 0 when all
/// are NaN (or `v` is empty), so a broken Q-function still yields a valid action instead of a panic.
pub fn argmax<T: Real>(v: &[T]) -> usize {
    let mut best = 0;
    for (i, x) in v.iter().enumerate() {
        // Nothing compares greater than NaN, so a NaN at index 0 (the only place a NaN can be `best`) must
        // give way to the first number explicitly.
        if *x > v[best] || (v[best].is_nan() && !x.is_nan()) {
            best = i;
        }
    }
    best
}

/// The parameter count (a state of another shape is refused), online and target parameters, Adam, the replay
/// ring, the sampler's priorities (nothing for uniform draws, so states saved before samplers existed load),
/// the random stream, the counters and ε. The gradient slots are scratch that every update fills before
/// reading.
impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize, S: ReplaySampler> Resumable
    for Dqn<T, Q, P, OBS, CAP, S>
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn argmax_takes_the_first_of_equal_maxima() {
        assert_eq!(argmax(&[1.0, 3.0, 3.0, 2.0]), 1);
        assert_eq!(argmax(&[-0.0, 0.0]), 0);
        assert_eq!(argmax(&[f64::NEG_INFINITY, f64::NEG_INFINITY]), 0);
        assert_eq!(argmax(&[-1.0f32, 5.0, f32::INFINITY, f32::INFINITY]), 2);
        assert_eq!(argmax::<f64>(&[]), 0);
    }

    #[test]
    fn argmax_never_picks_a_nan_while_a_number_is_there() {
        let nan = f64::NAN;
        // The old loop kept index 0 when it held the NaN: nothing compares greater than NaN.
        assert_eq!(argmax(&[nan, 1.0, 2.0]), 2);
        assert_eq!(argmax(&[nan, -1.0, -2.0]), 1);
        assert_eq!(argmax(&[nan, nan, f64::NEG_INFINITY]), 2);
        assert_eq!(argmax(&[1.0, nan, 0.5]), 0);
        assert_eq!(argmax(&[0.5, nan, 1.0]), 2);
        assert_eq!(argmax(&[f32::NAN, 3.0, f32::NAN, 3.0]), 1);
    }

    #[test]
    fn argmax_of_only_nans_is_action_0() {
        assert_eq!(argmax(&[f64::NAN]), 0);
        assert_eq!(argmax(&[f64::NAN, f64::NAN, f64::NAN]), 0);
    }

    #[test]
    fn tau_outside_its_range_says_what_is_allowed() {
        let mut cfg = DqnConfig::TFQ;
        cfg.target = TargetUpdate::Polyak { tau: 0.0 };
        let e = cfg.validate().unwrap_err();
        let mut buf = [0u8; 96];
        assert_eq!(crate::error::display(&mut buf, &e), "tau = 0 is not allowed: tau must be in (0, 1]");
    }
}
