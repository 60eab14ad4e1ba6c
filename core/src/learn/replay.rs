//! A replay buffer of fixed capacity: the newest `CAP` transitions, sampled uniformly.

use crate::error::{Error, Result};
use crate::sim::rng::{below, Rng};
use crate::Real;

/// One environment transition `(s, a, r, s', terminated)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition<T, const OBS: usize> {
    /// Observation before the action (the first `obs_len` entries are used).
    pub obs: [T; OBS],
    /// The action taken.
    pub action: u16,
    /// The reward received.
    pub reward: T,
    /// Observation after the action.
    pub next_obs: [T; OBS],
    /// Whether `next_obs` is terminal (no bootstrapping from it). Truncation is not termination.
    pub terminated: bool,
}

impl<T: Real, const OBS: usize> Default for Transition<T, OBS> {
    fn default() -> Self {
        Transition {
            obs: [T::zero(); OBS],
            action: 0,
            reward: T::zero(),
            next_obs: [T::zero(); OBS],
            terminated: false,
        }
    }
}

/// A ring buffer of at most `CAP` transitions with observations of up to `OBS` values.
pub struct ReplayBuffer<T, const OBS: usize, const CAP: usize> {
    items: [Transition<T, OBS>; CAP],
    len: usize,
    next: usize,
    limit: usize,
}

impl<T: Real, const OBS: usize, const CAP: usize> ReplayBuffer<T, OBS, CAP> {
    const VALID: () = assert!(CAP >= 1, "a replay buffer needs capacity");

    /// An empty buffer. It holds `CAP·(2·OBS + 3)` scalars: place big ones in a `Box` or a static.
    pub fn new() -> Self {
        let () = Self::VALID;
        ReplayBuffer { items: [Transition::default(); CAP], len: 0, next: 0, limit: CAP }
    }

    /// Keeps at most `limit ≤ CAP` transitions (a run-time memory size inside the compiled capacity).
    /// Clears the buffer.
    pub fn set_limit(&mut self, limit: usize) -> Result<()> {
        if limit == 0 {
            return Err(Error::ZeroCount);
        }
        if limit > CAP {
            return Err(Error::CapacityExceeded { capacity: CAP });
        }
        self.limit = limit;
        self.clear();
        Ok(())
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether nothing is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// The number of transitions kept (the limit, at most `CAP`).
    pub const fn capacity(&self) -> usize {
        self.limit
    }
    /// Forgets everything.
    pub fn clear(&mut self) {
        self.len = 0;
        self.next = 0;
    }

    /// Adds a transition, overwriting the oldest when full; hands back the one overwritten.
    pub fn push(&mut self, t: Transition<T, OBS>) -> Option<Transition<T, OBS>> {
        let evicted = if self.len == self.limit { Some(self.items[self.next]) } else { None };
        self.items[self.next] = t;
        self.next = (self.next + 1) % self.limit;
        self.len = (self.len + 1).min(self.limit);
        evicted
    }

    /// Adds a transition only if there is room; hands it back when full.
    pub fn try_push(&mut self, t: Transition<T, OBS>) -> core::result::Result<(), Transition<T, OBS>> {
        if self.len == self.limit {
            return Err(t);
        }
        self.push(t);
        Ok(())
    }

    /// The `i`-th oldest transition held.
    pub fn get(&self, i: usize) -> Option<&Transition<T, OBS>> {
        if i >= self.len {
            return None;
        }
        let start = if self.len == self.limit { self.next } else { 0 };
        Some(&self.items[(start + i) % self.limit])
    }

    /// Fills `out` with uniformly drawn indices (with replacement, as the TFQ tutorial's `np.random.choice`).
    /// Asking for more than the buffer holds is an error.
    pub fn sample_indices<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [usize]) -> Result<()> {
        if out.len() > self.len {
            return Err(Error::NotEnoughSamples { requested: out.len(), available: self.len });
        }
        for o in out.iter_mut() {
            *o = below(rng, self.len);
        }
        Ok(())
    }
}

impl<T: Real, const OBS: usize, const CAP: usize> Default for ReplayBuffer<T, OBS, CAP> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::rng::seeded;

    fn t(r: f64) -> Transition<f64, 1> {
        Transition { reward: r, ..Default::default() }
    }

    #[test]
    fn overwrites_the_oldest() {
        let mut b = ReplayBuffer::<f64, 1, 3>::new();
        for r in 0..3 {
            assert!(b.push(t(r as f64)).is_none());
        }
        assert_eq!(b.try_push(t(9.0)), Err(t(9.0)));
        assert_eq!(b.push(t(3.0)).unwrap().reward, 0.0);
        let held: [f64; 3] = core::array::from_fn(|i| b.get(i).unwrap().reward);
        assert_eq!(held, [1.0, 2.0, 3.0]);
        assert!(b.get(3).is_none());
    }

    #[test]
    fn sampling_more_than_held_is_an_error() {
        let mut b = ReplayBuffer::<f64, 1, 8>::new();
        b.push(t(1.0));
        let mut idx = [0usize; 2];
        assert_eq!(
            b.sample_indices(&mut seeded(0), &mut idx),
            Err(Error::NotEnoughSamples { requested: 2, available: 1 })
        );
        b.push(t(2.0));
        b.sample_indices(&mut seeded(0), &mut idx).unwrap();
        assert!(idx.iter().all(|&i| i < 2));
    }
}
