//! What REINFORCE, A2C and PPO have in common: a model whose outputs `0..A` are the policy's (action preferences
//! for the softmax head, the mean for the Gaussian one) and, with a critic, output `A` the state value; the policy
//! head; the parameters (the model's, then the head's) and Adam; the on-policy rollout; acting and recording
//! steps; and the batched loss-and-gradient over rollout samples. Each algorithm's file
//! holds only its own lines: when it updates, which returns or advantages, which loss weights.

use crate::error::{Error, Result};
use crate::learn::adam::{Adam, AdamConfig, MAX_GROUPS};
use crate::learn::categorical::Categorical;
use crate::learn::head::{PolicyHead, MAX_ACTION_DIM};
use crate::learn::pg_loss::{LossSpec, SampleTargets};
use crate::learn::returns::{discounted_returns, normalise};
use crate::learn::rollout::{Rollout, RolloutStep};
use crate::learn::state::{self, Resumable, StateVisitor, StateWords};
use crate::model::{check_observation, Model, ParamGroup, BATCH, MAX_OUTPUTS};
use crate::sim::rng::{below, seeded, DefaultRng};
use crate::Real;

/// What `act` computed, kept for the `observe` that follows (PPO's behaviour log-probability).
#[derive(Clone, Copy, Debug)]
struct Pending<T, A, const OBS: usize> {
    obs: [T; OBS],
    action: A,
    log_prob: T,
    value: T,
}

/// The shared state of a policy-gradient agent over model `Q` and policy head `H` with up to `P` parameters
/// (the model's, then the head's), observations of up to `OBS` values and a rollout of `CAP` steps.
pub struct PolicyAgent<
    T: Real,
    Q,
    const P: usize,
    const OBS: usize,
    const CAP: usize,
    H: PolicyHead<T> = Categorical<T>,
> {
    pub(crate) model: Q,
    pub(crate) head: H,
    /// Whether output `A` is a state value.
    pub(crate) critic: bool,
    /// Number of policy outputs `A` (actions of the softmax head, dimensions of the Gaussian one).
    pub(crate) actions: usize,
    pub(crate) params: [T; P],
    /// The model's parameter groups, then the head's (one group, if it has parameters).
    groups: [ParamGroup; MAX_GROUPS],
    group_count: usize,
    pub(crate) grad: [T; P],
    pub(crate) adam: Adam<T, P>,
    pub(crate) adam_config: AdamConfig,
    pub(crate) rollout: Rollout<T, OBS, CAP, H::Action>,
    /// Per-step advantages (REINFORCE: weights of log π) and critic targets, filled before a loss.
    pub(crate) adv: [T; CAP],
    pub(crate) ret: [T; CAP],
    /// The sample order of the losses: identity, or PPO's shuffle.
    pub(crate) order: [usize; CAP],
    pub(crate) rng: DefaultRng,
    /// Model parameters `n`, head parameters `params[n..m]`.
    pub(crate) n: usize,
    pub(crate) m: usize,
    pub(crate) steps: u64,
    pub(crate) episodes: u64,
    /// Episodes with steps in the rollout since it was last cleared (the batch counters of REINFORCE, A2C and
    /// PPO's episode horizon).
    pub(crate) rollout_episodes: usize,
    pending: Option<Pending<T, H::Action, OBS>>,
    /// The last `next_obs` observed: bootstraps an episode the caller ends without a flag.
    last_next: [T; OBS],
}

impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize> PolicyAgent<T, Q, P, OBS, CAP> {
    /// π(·|obs) into `out` (one value per action).
    pub fn probabilities(&mut self, obs: &[T], out: &mut [T]) -> Result<()> {
        if out.len() != self.actions {
            return Err(Error::LengthMismatch { got: out.len(), expected: self.actions });
        }
        let mut z = [T::zero(); MAX_OUTPUTS];
        self.forward(obs, &mut z)?;
        self.head.probabilities(&z[..self.actions], out)
    }
}

impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize, H: PolicyHead<T>>
    PolicyAgent<T, Q, P, OBS, CAP, H>
{
    /// Checks the model against the capacities and initialises its parameters (then the head's) from `seed`.
    pub fn new(model: Q, head: H, critic: bool, adam: AdamConfig, seed: u64) -> Result<Self> {
        adam.validate()?;
        if head.param_len() > MAX_ACTION_DIM {
            return Err(Error::CapacityExceeded { capacity: MAX_ACTION_DIM });
        }
        let n = model.param_len();
        let m = n + head.param_len();
        if m > P {
            return Err(Error::CapacityExceeded { capacity: P });
        }
        if model.input_len() > OBS {
            return Err(Error::CapacityExceeded { capacity: OBS });
        }
        let k = model.output_len();
        if k > MAX_OUTPUTS {
            return Err(Error::CapacityExceeded { capacity: MAX_OUTPUTS });
        }
        let extra = usize::from(critic);
        if k < 1 + extra {
            // A policy needs one preference per action, plus the value output for a critic.
            return Err(Error::LengthMismatch { got: k, expected: 1 + extra });
        }
        head.check_outputs(k - extra)?;
        let model_groups = model.groups();
        if model_groups.len() > MAX_GROUPS {
            return Err(Error::CapacityExceeded { capacity: MAX_GROUPS });
        }
        let mut groups = [ParamGroup { name: "", start: 0, end: 0 }; MAX_GROUPS];
        groups[..model_groups.len()].copy_from_slice(model_groups);
        let mut group_count = model_groups.len();
        if m > n {
            if group_count < MAX_GROUPS {
                groups[group_count] = ParamGroup { name: "log_std", start: n, end: m };
                group_count += 1;
            } else if let Some(last) = groups[..group_count].last_mut() {
                // Every group is taken (the HQC's λ, φ, θ, head): the head's parameters, which follow the
                // model's, join its last group and train at its rate.
                last.end = m;
            }
        }
        let mut rng = seeded(seed);
        let mut params = [T::zero(); P];
        model.init(&mut params[..n], &mut rng)?;
        head.init(&mut params[n..m]);
        Ok(PolicyAgent {
            model,
            head,
            critic,
            actions: k - extra,
            params,
            groups,
            group_count,
            grad: [T::zero(); P],
            adam: Adam::new(),
            adam_config: adam,
            rollout: Rollout::new(),
            adv: [T::zero(); CAP],
            ret: [T::zero(); CAP],
            order: [0; CAP],
            rng,
            n,
            m,
            steps: 0,
            episodes: 0,
            rollout_episodes: 0,
            pending: None,
            last_next: [T::zero(); OBS],
        })
    }

    /// The parameters: the model's, then the head's (a Gaussian head's log-stds).
    pub fn params(&self) -> &[T] {
        &self.params[..self.m]
    }
    /// Replaces the parameters (loading a checkpoint).
    pub fn set_params(&mut self, params: &[T]) -> Result<()> {
        if params.len() != self.m {
            return Err(Error::LengthMismatch { got: params.len(), expected: self.m });
        }
        if params.iter().any(|p| !p.is_finite()) {
            return Err(Error::NonFinite);
        }
        self.params[..self.m].copy_from_slice(params);
        self.pending = None;
        Ok(())
    }

    /// Outputs of the model for `obs` into `out` (`output_len()` values).
    fn forward(&mut self, obs: &[T], out: &mut [T; MAX_OUTPUTS]) -> Result<()> {
        check_observation(obs, self.model.input_len())?;
        let k = self.model.output_len();
        self.model.forward(&self.params[..self.n], obs, &mut out[..k], &mut self.rng)
    }

    /// The critic's V(obs), `None` without a critic.
    pub fn value(&mut self, obs: &[T]) -> Result<Option<T>> {
        if !self.critic {
            return Ok(None);
        }
        let mut z = [T::zero(); MAX_OUTPUTS];
        self.forward(obs, &mut z)?;
        Ok(Some(z[self.actions]))
    }

    /// The policy outputs for `obs` (the Gaussian head's mean) into `out`.
    pub fn policy_outputs(&mut self, obs: &[T], out: &mut [T]) -> Result<()> {
        if out.len() != self.actions {
            return Err(Error::LengthMismatch { got: out.len(), expected: self.actions });
        }
        let mut z = [T::zero(); MAX_OUTPUTS];
        self.forward(obs, &mut z)?;
        out.copy_from_slice(&z[..self.actions]);
        Ok(())
    }

    /// An action sampled from π(·|obs); its log-probability and value are kept for the next `observe`.
    pub fn act(&mut self, obs: &[T]) -> Result<H::Action> {
        let mut z = [T::zero(); MAX_OUTPUTS];
        self.forward(obs, &mut z)?;
        let (a, log_prob) = self.head.sample(&z[..self.actions], &self.params[self.n..self.m], &mut self.rng)?;
        let value = if self.critic { z[self.actions] } else { T::zero() };
        let mut o = [T::zero(); OBS];
        o[..obs.len()].copy_from_slice(obs);
        self.pending = Some(Pending { obs: o, action: a, log_prob, value });
        Ok(a)
    }

    /// The most probable action.
    pub fn greedy(&mut self, obs: &[T]) -> Result<H::Action> {
        let mut z = [T::zero(); MAX_OUTPUTS];
        self.forward(obs, &mut z)?;
        self.head.mode(&z[..self.actions], &self.params[self.n..self.m])
    }

    /// Records a step in the rollout: the behaviour log-probability and value from the `act` that chose it
    /// (recomputed when the step was not chosen by `act` on this observation), and V(next_obs) when the
    /// episode was truncated.
    pub fn record(
        &mut self,
        obs: &[T],
        action: H::Action,
        reward: T,
        next_obs: &[T],
        terminated: bool,
        truncated: bool,
    ) -> Result<()> {
        let d = self.model.input_len();
        check_observation(obs, d)?;
        check_observation(next_obs, d)?;
        if !reward.is_finite() {
            return Err(Error::NonFinite);
        }
        self.head.check_action(&action, self.actions)?;
        if self.rollout.is_full() {
            return Err(Error::CapacityExceeded { capacity: CAP });
        }
        let (log_prob, value) = match self.pending.take() {
            Some(p) if p.action == action && p.obs[..d] == *obs => (p.log_prob, p.value),
            _ => {
                let mut z = [T::zero(); MAX_OUTPUTS];
                self.forward(obs, &mut z)?;
                let v = if self.critic { z[self.actions] } else { T::zero() };
                (self.head.log_prob(&z[..self.actions], &self.params[self.n..self.m], &action)?, v)
            }
        };
        let bootstrap = if truncated && !terminated { self.value(next_obs)?.unwrap_or(T::zero()) } else { T::zero() };
        self.rollout.push(RolloutStep { obs, action, reward, terminated, truncated, log_prob, value, bootstrap })?;
        self.last_next[..d].copy_from_slice(next_obs);
        self.steps += 1;
        Ok(())
    }

    /// V of the last `next_obs` (0 without a critic or a step).
    fn value_after_last(&mut self) -> Result<T> {
        if self.rollout.is_empty() || !self.critic {
            return Ok(T::zero());
        }
        let d = self.model.input_len();
        let next = self.last_next;
        Ok(self.value(&next[..d])?.unwrap_or(T::zero()))
    }

    /// Ends an episode: a last step without a flag becomes a truncation (bootstrapped by the critic).
    pub fn finish_episode(&mut self) -> Result<()> {
        if !self.rollout.is_empty() {
            self.rollout_episodes += 1;
        }
        if !self.rollout.is_empty() && !self.rollout.ends_episode() {
            let v = self.value_after_last()?;
            self.rollout.truncate_last(v);
        }
        self.episodes += 1;
        self.pending = None;
        Ok(())
    }

    /// Empties the rollout after an update (a failed one too: that batch can never succeed) and restarts the
    /// episode count.
    pub fn clear_rollout(&mut self) {
        self.rollout.clear();
        self.rollout_episodes = 0;
    }

    /// A rollout cut mid-episode: the last step bootstraps from V(next_obs).
    pub fn cut_rollout(&mut self) -> Result<()> {
        if !self.rollout.is_empty() && !self.rollout.ends_episode() {
            let v = self.value_after_last()?;
            self.rollout.set_last_bootstrap(v);
        }
        Ok(())
    }

    /// The actor-critic's Monte-Carlo targets, shared by A2C and PPO's normalised-return mode: the rollout's
    /// discounted returns into `ret` (normalised to mean 0, std 1 if asked) and `adv = ret − V_act`.
    pub(crate) fn monte_carlo_targets(&mut self, gamma: T, normalise_returns: bool) -> Result<()> {
        let len = self.rollout.len();
        let r = &self.rollout;
        discounted_returns(r.rewards(), r.terminated(), r.truncated(), r.bootstrap(), gamma, &mut self.ret[..len])?;
        if normalise_returns {
            normalise(&mut self.ret[..len], T::of(crate::learn::reinforce::NORMALISE_EPS));
        }
        for i in 0..len {
            self.adv[i] = self.ret[i] - r.values()[i];
        }
        Ok(())
    }

    /// `order[..len] = 0..len`.
    pub(crate) fn identity_order(&mut self) {
        let len = self.rollout.len();
        for (i, o) in self.order[..len].iter_mut().enumerate() {
            *o = i;
        }
    }

    /// `order[..len]` a uniformly random permutation (Fisher–Yates with the agent's RNG).
    pub(crate) fn shuffle_order(&mut self) {
        self.identity_order();
        for i in (1..self.rollout.len()).rev() {
            let j = below(&mut self.rng, i + 1);
            self.order.swap(i, j);
        }
    }

    /// The loss over the samples `order[start..end]` (with `adv` and `ret` as filled by the algorithm); its
    /// gradient with respect to the parameters replaces `grad`. Samples go to the model `BATCH` at a time.
    pub(crate) fn accumulate(&mut self, start: usize, end: usize, spec: &LossSpec<T>) -> Result<T> {
        let (n, m) = (self.n, self.m);
        let d = self.model.input_len();
        let k = self.model.output_len();
        let critic = self.critic;
        let head = &self.head;
        let hp = &self.params[n..m];
        let end = end.min(self.rollout.len());
        self.grad[..m].iter_mut().for_each(|g| *g = T::zero());
        // The head's gradient, added to `grad[n..m]` at the end.
        let mut dhp = [T::zero(); MAX_ACTION_DIM];
        let mut total = T::zero();
        let mut failure = None;
        for c0 in (start..end).step_by(BATCH) {
            let chunk = &self.order[c0..end.min(c0 + BATCH)];
            let count = chunk.len();
            let mut obs = [[T::zero(); OBS]; BATCH];
            let obs = obs.as_flattened_mut();
            let mut targets = [SampleTargets::default(); BATCH];
            let mut acts = [H::Action::default(); BATCH];
            for (r, &i) in chunk.iter().enumerate() {
                obs[r * d..(r + 1) * d].copy_from_slice(self.rollout.obs(i, d)?);
                acts[r] = self.rollout.actions()[i];
                targets[r] = SampleTargets {
                    advantage: self.adv[i],
                    ret: self.ret[i],
                    old_log_prob: self.rollout.log_probs()[i],
                    old_value: self.rollout.values()[i],
                };
            }
            let mut out = [T::zero(); BATCH * MAX_OUTPUTS];
            let mut seed = |s: usize, o: &[T], dout: &mut [T]| {
                match head.sample_loss(o, hp, critic, &acts[s], &targets[s], spec, dout, &mut dhp[..m - n]) {
                    Ok(l) => total = total + l,
                    Err(e) => {
                        // The closure cannot return an error: remember the first and send no gradient.
                        failure.get_or_insert(e);
                        dout.iter_mut().for_each(|x| *x = T::zero());
                    }
                }
            };
            self.model.forward_vjp_batch(
                &self.params[..n],
                &obs[..count * d],
                count,
                &mut out[..count * k],
                &mut seed,
                &mut self.grad[..n],
                &mut self.rng,
            )?;
            if let Some(e) = failure {
                return Err(e);
            }
        }
        for (g, d) in self.grad[n..m].iter_mut().zip(&dhp) {
            *g = *g + *d;
        }
        Ok(total)
    }

    /// One Adam step with the accumulated gradient.
    pub(crate) fn step(&mut self) -> Result<()> {
        let m = self.m;
        self.adam.step(&mut self.params[..m], &mut self.grad[..m], &self.groups[..self.group_count], &self.adam_config)
    }

    /// Copies the accumulated gradient out (for tests against finite differences).
    pub(crate) fn copy_grad(&self, grad: &mut [T]) -> Result<()> {
        if grad.len() != self.m {
            return Err(Error::LengthMismatch { got: grad.len(), expected: self.m });
        }
        grad.copy_from_slice(&self.grad[..self.m]);
        Ok(())
    }
}

/// The model's and the head's parameter counts (a state of another shape is refused), parameters, Adam, the
/// rollout, the random stream, the counters, then the step `act` computed and
/// `observe` has not consumed yet, and the last next observation. The advantage, return and order slots are
/// scratch that every update fills before reading.
impl<T: Real, Q: Model<T>, const P: usize, const OBS: usize, const CAP: usize, H: PolicyHead<T>> Resumable
    for PolicyAgent<T, Q, P, OBS, CAP, H>
{
    fn visit_state(&mut self, v: &mut dyn StateVisitor) -> Result<()> {
        state::size(v, self.n)?;
        state::size(v, self.m)?;
        state::reals(v, &mut self.params);
        self.adam.visit_state(v)?;
        self.rollout.visit_state(v)?;
        state::rng(v, &mut self.rng);
        state::counter(v, &mut self.steps);
        state::counter(v, &mut self.episodes);
        state::count(v, &mut self.rollout_episodes, CAP)?;
        let mut has_pending = self.pending.is_some();
        state::flag(v, &mut has_pending);
        let mut p = self.pending.unwrap_or(Pending {
            obs: [T::zero(); OBS],
            action: H::Action::default(),
            log_prob: T::zero(),
            value: T::zero(),
        });
        if has_pending {
            state::reals(v, &mut p.obs);
            p.action.visit_words(v)?;
            state::real(v, &mut p.log_prob);
            state::real(v, &mut p.value);
        }
        self.pending = has_pending.then_some(p);
        state::reals(v, &mut self.last_next);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::mlp::{Activation, Mlp, MlpShape};

    #[test]
    fn the_shuffle_is_a_permutation_of_the_rollout() {
        let shape = MlpShape { inputs: 1, hidden: [2, 0], outputs: 2, activation: Activation::Tanh };
        let mut a = PolicyAgent::<f64, _, 16, 1, 32>::new(
            Mlp::<f64, 2>::new(shape).unwrap(),
            Categorical::new(1.0).unwrap(),
            false,
            AdamConfig::TFQ,
            0,
        )
        .unwrap();
        for i in 0..20 {
            a.record(&[i as f64], i % 2, 0.0, &[0.0], false, false).unwrap();
        }
        a.shuffle_order();
        let mut seen = [false; 20];
        a.order[..20].iter().for_each(|&i| seen[i] = true);
        assert!(seen.iter().all(|&s| s));
        assert!(a.order[..20].iter().enumerate().any(|(i, &o)| i != o), "20 steps left in order");
    }
}
