//! The on-policy buffer: up to `CAP` consecutive steps (several episodes one after another), stored as one
//! array per field so the return and advantage functions of [`crate::learn::returns`] take them as slices.
//! Cleared after every update.

use crate::error::{Error, Result};
use crate::learn::state::{self, Resumable, StateVisitor, StateWords};
use crate::Real;

/// One step as the agent records it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RolloutStep<'a, T, A = usize> {
    /// Observation the action was taken in (the agent's observation length).
    pub obs: &'a [T],
    /// The action (an index for discrete policies).
    pub action: A,
    /// The reward that followed.
    pub reward: T,
    /// The next state is terminal.
    pub terminated: bool,
    /// The episode was cut by a time limit after this step.
    pub truncated: bool,
    /// log π(action|obs) under the policy that acted (PPO's ratio denominator).
    pub log_prob: T,
    /// The critic's V(obs) when the step was taken (0 without a critic).
    pub value: T,
    /// The estimate of what follows a truncated (or cut) step, V(next obs); 0 without a critic.
    pub bootstrap: T,
}

/// A fixed-capacity rollout of `CAP` steps with observations of up to `OBS` values and actions of type `A`.
pub struct Rollout<T, const OBS: usize, const CAP: usize, A = usize> {
    obs: [[T; OBS]; CAP],
    actions: [A; CAP],
    rewards: [T; CAP],
    terminated: [bool; CAP],
    truncated: [bool; CAP],
    log_probs: [T; CAP],
    values: [T; CAP],
    bootstrap: [T; CAP],
    len: usize,
}

impl<T: Real, const OBS: usize, const CAP: usize, A: Copy + Default> Rollout<T, OBS, CAP, A> {
    /// An empty rollout. It holds `CAP·(OBS + 5)` scalars: place big ones in a `Box` or a static.
    pub fn new() -> Self {
        const { assert!(CAP >= 1, "a rollout needs capacity") };
        Rollout {
            obs: [[T::zero(); OBS]; CAP],
            actions: [A::default(); CAP],
            rewards: [T::zero(); CAP],
            terminated: [false; CAP],
            truncated: [false; CAP],
            log_probs: [T::zero(); CAP],
            values: [T::zero(); CAP],
            bootstrap: [T::zero(); CAP],
            len: 0,
        }
    }

    /// Appends a step; a full rollout refuses it with [`Error::CapacityExceeded`], an observation longer than
    /// `OBS` with [`Error::LengthMismatch`].
    pub fn push(&mut self, step: RolloutStep<'_, T, A>) -> Result<()> {
        if self.len == CAP {
            return Err(Error::CapacityExceeded { capacity: CAP });
        }
        if step.obs.len() > OBS {
            return Err(Error::LengthMismatch { got: step.obs.len(), expected: OBS });
        }
        let i = self.len;
        self.obs[i][..step.obs.len()].copy_from_slice(step.obs);
        self.actions[i] = step.action;
        self.rewards[i] = step.reward;
        self.terminated[i] = step.terminated;
        self.truncated[i] = step.truncated;
        self.log_probs[i] = step.log_prob;
        self.values[i] = step.value;
        self.bootstrap[i] = step.bootstrap;
        self.len += 1;
        Ok(())
    }

    /// Marks the last step as the end of a truncated episode with bootstrap value `bootstrap` (an episode the
    /// caller stopped without a flag), unless it already ended one. Nothing happens on an empty rollout.
    pub fn truncate_last(&mut self, bootstrap: T) {
        if let Some(i) = self.len.checked_sub(1) {
            if !self.terminated[i] && !self.truncated[i] {
                self.truncated[i] = true;
                self.bootstrap[i] = bootstrap;
            }
        }
    }

    /// Sets the bootstrap value of the last step (a rollout cut mid-episode: V of the state that follows).
    pub fn set_last_bootstrap(&mut self, bootstrap: T) {
        if let Some(i) = self.len.checked_sub(1) {
            self.bootstrap[i] = bootstrap;
        }
    }

    /// Forgets every step.
    pub fn clear(&mut self) {
        self.len = 0;
    }
    /// Steps held.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether no step is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Whether another step would not fit.
    pub fn is_full(&self) -> bool {
        self.len == CAP
    }
    /// The compiled capacity.
    pub const fn capacity(&self) -> usize {
        CAP
    }
    /// Whether the last step ended an episode (terminated or truncated).
    pub fn ends_episode(&self) -> bool {
        self.len.checked_sub(1).is_some_and(|i| self.terminated[i] || self.truncated[i])
    }
    /// Number of episodes that ended inside the rollout.
    pub fn episodes(&self) -> usize {
        (0..self.len).filter(|&i| self.terminated[i] || self.truncated[i]).count()
    }

    /// Observation `i` (its first `len` values), or an error past the end.
    pub fn obs(&self, i: usize, len: usize) -> Result<&[T]> {
        if i >= self.len {
            return Err(Error::IndexOutOfRange { index: i, len: self.len });
        }
        Ok(&self.obs[i][..len.min(OBS)])
    }
    /// The actions.
    pub fn actions(&self) -> &[A] {
        &self.actions[..self.len]
    }
    /// The rewards.
    pub fn rewards(&self) -> &[T] {
        &self.rewards[..self.len]
    }
    /// Terminated flags.
    pub fn terminated(&self) -> &[bool] {
        &self.terminated[..self.len]
    }
    /// Truncated flags.
    pub fn truncated(&self) -> &[bool] {
        &self.truncated[..self.len]
    }
    /// Behaviour log-probabilities.
    pub fn log_probs(&self) -> &[T] {
        &self.log_probs[..self.len]
    }
    /// Value estimates at act time.
    pub fn values(&self) -> &[T] {
        &self.values[..self.len]
    }
    /// Bootstrap values (used at truncated or cut steps).
    pub fn bootstrap(&self) -> &[T] {
        &self.bootstrap[..self.len]
    }
}

impl<T: Real, const OBS: usize, const CAP: usize, A: Copy + Default> Default for Rollout<T, OBS, CAP, A> {
    fn default() -> Self {
        Self::new()
    }
}

/// The number of steps, then each step's fields.
impl<T: Real, const OBS: usize, const CAP: usize, A: Copy + Default + StateWords> Resumable
    for Rollout<T, OBS, CAP, A>
{
    fn visit_state(&mut self, v: &mut dyn StateVisitor) -> Result<()> {
        state::count(v, &mut self.len, CAP)?;
        for i in 0..self.len {
            state::reals(v, &mut self.obs[i]);
            self.actions[i].visit_words(v)?;
            state::real(v, &mut self.rewards[i]);
            state::flag(v, &mut self.terminated[i]);
            state::flag(v, &mut self.truncated[i]);
            state::real(v, &mut self.log_probs[i]);
            state::real(v, &mut self.values[i]);
            state::real(v, &mut self.bootstrap[i]);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(obs: &[f64], reward: f64, terminated: bool) -> RolloutStep<'_, f64> {
        RolloutStep { obs, action: 1, reward, terminated, truncated: false, log_prob: -0.5, value: 0.1, bootstrap: 0.0 }
    }

    #[test]
    fn fills_refuses_when_full_and_clears() {
        let mut r = Rollout::<f64, 2, 3>::new();
        r.push(step(&[1.0, 2.0], 1.0, false)).unwrap();
        r.push(step(&[3.0, 4.0], 0.5, true)).unwrap();
        assert!(r.ends_episode());
        r.push(step(&[5.0, 6.0], 0.0, false)).unwrap();
        assert!(r.is_full() && !r.ends_episode());
        assert_eq!(r.push(step(&[0.0, 0.0], 0.0, false)), Err(Error::CapacityExceeded { capacity: 3 }));
        assert_eq!(r.obs(1, 2).unwrap(), &[3.0, 4.0]);
        assert_eq!(r.rewards(), &[1.0, 0.5, 0.0]);
        r.truncate_last(2.5);
        assert_eq!((r.truncated()[2], r.bootstrap()[2], r.episodes()), (true, 2.5, 2));
        assert!(r.obs(3, 2).is_err());
        r.clear();
        assert!(r.is_empty() && r.rewards().is_empty());
        assert!(Rollout::<f64, 1, 1>::new().push(step(&[1.0, 2.0], 0.0, false)).is_err());
    }
}
