//! A sum tree of fixed capacity: `CAP` non-negative priorities, their total, and the leaf at which a running
//! sum crosses a given value, each in O(log CAP). Prioritized replay draws transitions with it.
//!
//! The tree is the heap layout over any leaf count: nodes `1..CAP` are internal (node `i` has children `2i`
//! and `2i + 1`), nodes `CAP..2·CAP` are the leaves. For a count that is not a power of two the leaves are
//! not in index order along the bottom, which proportional sampling does not need: every leaf is reached by
//! exactly one path and every internal node holds the sum of its subtree. Parents are recomputed from their
//! children on every change, never adjusted by a difference, so no rounding error accumulates over millions
//! of updates.

use crate::error::{Error, Result};

/// `CAP` priorities and the sums of their subtrees.
#[derive(Clone, Debug, PartialEq)]
pub struct SumTree<const CAP: usize> {
    /// Internal nodes; index 0 is unused (the root is 1).
    sums: [f64; CAP],
    /// The leaves: priority of slot `i`.
    leaves: [f64; CAP],
}

impl<const CAP: usize> SumTree<CAP> {
    /// Every priority 0.
    pub const fn new() -> Self {
        const { assert!(CAP >= 1, "a sum tree needs a leaf") };
        SumTree { sums: [0.0; CAP], leaves: [0.0; CAP] }
    }

    /// The number of slots.
    pub const fn capacity(&self) -> usize {
        CAP
    }

    /// Node `node`'s value (an internal sum or, from `CAP` on, a leaf).
    fn node(&self, node: usize) -> f64 {
        if node >= CAP {
            self.leaves[node - CAP]
        } else {
            self.sums[node]
        }
    }

    /// Slot `slot`'s priority.
    pub fn get(&self, slot: usize) -> Result<f64> {
        self.leaves.get(slot).copied().ok_or(Error::IndexOutOfRange { index: slot, len: CAP })
    }

    /// Sets slot `slot`'s priority (finite and ≥ 0) and recomputes the sums on its path to the root.
    pub fn set(&mut self, slot: usize, priority: f64) -> Result<()> {
        if slot >= CAP {
            return Err(Error::IndexOutOfRange { index: slot, len: CAP });
        }
        if !(priority.is_finite() && priority >= 0.0) {
            return Err(Error::InvalidHyperparameter {
                name: "priority", value: priority, allowed: "finite and ≥ 0"
            });
        }
        self.leaves[slot] = priority;
        let mut i = (slot + CAP) / 2;
        while i >= 1 {
            self.sums[i] = self.node(2 * i) + self.node(2 * i + 1);
            i /= 2;
        }
        Ok(())
    }

    /// The sum of every priority.
    pub fn total(&self) -> f64 {
        if CAP == 1 {
            self.leaves[0]
        } else {
            self.sums[1]
        }
    }

    /// The slot whose interval of the running sum holds `u ∈ [0, total)`: slot `i` is found with probability
    /// `priority_i / total` when `u` is uniform. Never a slot of priority 0 while the total is positive, even
    /// when rounding puts `u` at or beyond the total; `None` when every priority is 0 or `u` is not finite.
    pub fn find(&self, u: f64) -> Option<usize> {
        // The total is a sum of finite non-negative priorities: never NaN, so `<= 0` means empty.
        if self.total() <= 0.0 || !u.is_finite() {
            return None;
        }
        let mut u = u.max(0.0);
        let mut i = 1;
        while i < CAP {
            let (left, right) = (self.node(2 * i), self.node(2 * i + 1));
            // Descend right only into mass: rounding can leave `u ≥ left` with an empty right subtree.
            if u < left || right <= 0.0 {
                i *= 2;
            } else {
                u -= left;
                i = 2 * i + 1;
            }
        }
        Some(i - CAP)
    }

    /// Every priority back to 0.
    pub fn clear(&mut self) {
        self.sums = [0.0; CAP];
        self.leaves = [0.0; CAP];
    }

    /// The priorities, slot by slot.
    pub fn priorities(&self) -> &[f64] {
        &self.leaves
    }
}

impl<const CAP: usize> Default for SumTree<CAP> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_slot_whose_interval_holds_u() {
        let mut t = SumTree::<3>::new();
        t.set(0, 1.0).unwrap();
        t.set(1, 0.0).unwrap();
        t.set(2, 3.0).unwrap();
        assert_eq!(t.total(), 4.0);
        // Leaves of a 3-slot heap: slot 0 is node 3, slot 1 node 4, slot 2 node 5; node 1 = node 2 + node 3,
        // node 2 = slot 1 + slot 2. So the running sum meets slot 1 (empty), slot 2 (3), then slot 0 (1).
        assert_eq!(t.find(0.0), Some(2));
        assert_eq!(t.find(2.999), Some(2));
        assert_eq!(t.find(3.0), Some(0));
        assert_eq!(t.find(3.999), Some(0));
        // At or past the total (rounding) it still lands on mass.
        assert_eq!(t.find(4.0), Some(0));
        assert_eq!(t.find(1e9), Some(0));
        assert_eq!(t.find(f64::NAN), None);
    }

    #[test]
    fn an_empty_tree_finds_nothing_and_bad_priorities_are_refused() {
        let mut t = SumTree::<4>::new();
        assert_eq!(t.find(0.0), None);
        assert_eq!(t.set(4, 1.0), Err(Error::IndexOutOfRange { index: 4, len: 4 }));
        assert!(t.set(0, -1.0).is_err() && t.set(0, f64::NAN).is_err() && t.set(0, f64::INFINITY).is_err());
        t.set(3, 2.0).unwrap();
        assert_eq!(t.find(0.0), Some(3));
        t.clear();
        assert_eq!(t.total(), 0.0);
        let mut one = SumTree::<1>::new();
        one.set(0, 0.5).unwrap();
        assert_eq!((one.total(), one.find(0.4)), (0.5, Some(0)));
    }
}
