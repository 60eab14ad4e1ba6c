//! Gymnasium's notion of a solved task, as its registry and leaderboard state it.

use core::fmt;

use serde::{Deserialize, Serialize};

/// How Gymnasium judges a task solved: the mean return over the last `episodes` consecutive episodes reaches
/// `reward_threshold`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolvedCriterion {
    /// The registry's `reward_threshold`.
    pub reward_threshold: f64,
    /// Number of consecutive episodes averaged.
    pub episodes: usize,
}

impl SolvedCriterion {
    /// The window of Gymnasium's (and OpenAI Gym's leaderboard) convention.
    pub const CONSECUTIVE_EPISODES: usize = 100;

    /// `reward_threshold` averaged over [`CONSECUTIVE_EPISODES`](Self::CONSECUTIVE_EPISODES) episodes.
    pub fn over_100(reward_threshold: f64) -> Self {
        SolvedCriterion { reward_threshold, episodes: Self::CONSECUTIVE_EPISODES }
    }

    /// Whether the last `episodes` of `returns` (oldest first) average at least the threshold; false while
    /// fewer episodes have been played.
    pub fn is_solved(&self, returns: &[f64]) -> bool {
        if self.episodes == 0 || returns.len() < self.episodes {
            return false;
        }
        let window = &returns[returns.len() - self.episodes..];
        window.iter().sum::<f64>() / self.episodes as f64 >= self.reward_threshold
    }
}

impl fmt::Display for SolvedCriterion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "mean return ≥ {} over {} consecutive episodes", self.reward_threshold, self.episodes)
    }
}
