//! A replay buffer of fixed capacity: the newest `CAP` transitions, sampled uniformly.

use crate::error::{Error, Result};
use crate::learn::state::{self, Resumable, StateVisitor};
use crate::sim::rng::{below, Rng};
use crate::Real;
use heapless::Deque;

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

/// A ring buffer of at most `CAP` transitions with observations of up to `OBS` values, oldest first.
///
/// A `heapless::Deque` rather than a `HistoryBuf`: the memory size is a run-time `limit ≤ CAP`, and a deque
/// evicts at any length, while a history buffer only overwrites at its compiled capacity.
pub struct ReplayBuffer<T, const OBS: usize, const CAP: usize> {
    items: Deque<Transition<T, OBS>, CAP>,
    limit: usize,
}

impl<T: Real, const OBS: usize, const CAP: usize> ReplayBuffer<T, OBS, CAP> {
    /// An empty buffer. It holds `CAP·(2·OBS + 3)` scalars: place big ones in a `Box` or a static. Nothing is
    /// written until a transition is pushed.
    pub const fn new() -> Self {
        const { assert!(CAP >= 1, "a replay buffer needs capacity") };
        ReplayBuffer { items: Deque::new(), limit: CAP }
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
        self.items.len()
    }
    /// Whether nothing is held.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
    /// The number of transitions kept (the limit, at most `CAP`).
    pub const fn capacity(&self) -> usize {
        self.limit
    }
    /// Forgets everything.
    pub fn clear(&mut self) {
        self.items.clear();
    }

    /// Adds a transition, overwriting the oldest when full; hands back the one overwritten.
    pub fn push(&mut self, t: Transition<T, OBS>) -> Option<Transition<T, OBS>> {
        let evicted = if self.items.len() >= self.limit { self.items.pop_front() } else { None };
        // Room is certain: `len < limit ≤ CAP` after the eviction.
        let pushed = self.items.push_back(t);
        debug_assert!(pushed.is_ok(), "a replay buffer below its limit has room");
        evicted
    }

    /// Adds a transition only if there is room; hands it back when full.
    pub fn try_push(&mut self, t: Transition<T, OBS>) -> core::result::Result<(), Transition<T, OBS>> {
        if self.items.len() >= self.limit {
            return Err(t);
        }
        self.items.push_back(t)
    }

    /// The `i`-th oldest transition held.
    pub fn get(&self, i: usize) -> Option<&Transition<T, OBS>> {
        self.items.get(i)
    }

    /// Fills `out` with uniformly drawn indices (with replacement, as the TFQ tutorial's `np.random.choice`).
    /// Asking for more than the buffer holds is an error.
    pub fn sample_indices<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [usize]) -> Result<()> {
        let len = self.len();
        if out.len() > len {
            return Err(Error::NotEnoughSamples { requested: out.len(), available: len });
        }
        for o in out.iter_mut() {
            *o = below(rng, len);
        }
        Ok(())
    }
}

impl<T: Real, const OBS: usize, const CAP: usize> Default for ReplayBuffer<T, OBS, CAP> {
    fn default() -> Self {
        Self::new()
    }
}

/// The number held, then each transition oldest first (the limit comes from the configuration).
impl<T: Real, const OBS: usize, const CAP: usize> Resumable for ReplayBuffer<T, OBS, CAP> {
    fn visit_state(&mut self, v: &mut dyn StateVisitor) -> Result<()> {
        let mut len = self.items.len();
        state::count(v, &mut len, self.limit)?;
        // Saving walks the items in place; loading rebuilds a ring of the loaded length first.
        if len != self.items.len() {
            self.items.clear();
            for _ in 0..len {
                self.items.push_back(Transition::default()).map_err(|_| Error::CapacityExceeded { capacity: CAP })?;
            }
        }
        for t in self.items.iter_mut() {
            state::reals(v, &mut t.obs);
            let mut action = usize::from(t.action);
            state::count(v, &mut action, u16::MAX as usize)?;
            t.action = action as u16;
            state::real(v, &mut t.reward);
            state::reals(v, &mut t.next_obs);
            state::flag(v, &mut t.terminated);
        }
        Ok(())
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

    /// The ring this buffer replaced: `items[(start + i) % limit]`, `start = next` once full. Training seeds
    /// depend on `get(i)` naming the same transition as it did there.
    #[test]
    fn get_names_what_the_hand_rolled_ring_named() {
        let mut rng = seeded(7);
        for limit in [1usize, 2, 5, 16] {
            let mut b = ReplayBuffer::<f64, 1, 16>::new();
            b.set_limit(limit).unwrap();
            let (mut items, mut len, mut next) = ([0.0f64; 16], 0usize, 0usize);
            for step in 0..100 {
                let r = step as f64;
                let evicted_old = if len == limit { Some(items[next]) } else { None };
                items[next] = r;
                next = (next + 1) % limit;
                len = (len + 1).min(limit);
                assert_eq!(b.push(t(r)).map(|e| e.reward), evicted_old);
                assert_eq!(b.len(), len);
                let start = if len == limit { next } else { 0 };
                for i in 0..len {
                    assert_eq!(b.get(i).unwrap().reward, items[(start + i) % limit], "limit {limit} step {step}");
                }
                let mut idx = [0usize; 4];
                let k = idx.len().min(len);
                let mut again = rng.clone();
                b.sample_indices(&mut rng, &mut idx[..k]).unwrap();
                for &i in &idx[..k] {
                    assert_eq!(i, below(&mut again, len));
                }
            }
        }
    }

    #[test]
    fn a_limit_below_the_capacity_evicts_at_the_limit() {
        let mut b = ReplayBuffer::<f64, 1, 8>::new();
        assert_eq!(b.set_limit(9), Err(Error::CapacityExceeded { capacity: 8 }));
        assert_eq!(b.set_limit(0), Err(Error::ZeroCount));
        b.set_limit(2).unwrap();
        assert!(b.push(t(1.0)).is_none() && b.push(t(2.0)).is_none());
        assert_eq!(b.try_push(t(3.0)), Err(t(3.0)));
        assert_eq!(b.push(t(3.0)).unwrap().reward, 1.0);
        assert_eq!((b.len(), b.capacity()), (2, 2));
        b.set_limit(3).unwrap();
        assert!(b.is_empty());
        assert_eq!(b.try_push(t(4.0)), Ok(()));
        assert_eq!(b.get(0).unwrap().reward, 4.0);
    }
}
