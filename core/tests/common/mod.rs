//! Environments the learning tests share.

use decohere_core::{EnvError, Environment, Step};

/// A chain of 4 cells; start at 0, action 1 moves right, 0 left; reward 1 on reaching cell 3 (terminal).
/// Observation: the cell's 2-bit binary code, most significant bit first (as seed 003 encodes positions).
pub struct Chain {
    pos: usize,
    t: usize,
    done: bool,
}

impl Chain {
    /// A fresh chain (reset before stepping).
    pub fn new() -> Self {
        Chain { pos: 0, t: 0, done: true }
    }
    fn write(&self, obs: &mut [f64]) {
        obs[0] = (self.pos >> 1) as f64;
        obs[1] = (self.pos & 1) as f64;
    }
}

impl Environment<f64> for Chain {
    fn observation_len(&self) -> usize {
        2
    }
    fn action_count(&self) -> usize {
        2
    }
    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        self.pos = 0;
        self.t = 0;
        self.done = false;
        self.write(obs);
        Ok(())
    }
    fn step(&mut self, action: usize, obs: &mut [f64]) -> Result<Step<f64>, EnvError> {
        if self.done {
            return Err(EnvError::EpisodeOver);
        }
        if action >= 2 {
            return Err(EnvError::InvalidAction { action, count: 2 });
        }
        self.pos = if action == 1 { self.pos + 1 } else { self.pos.saturating_sub(1) };
        self.t += 1;
        let terminated = self.pos == 3;
        let truncated = !terminated && self.t >= 12;
        self.done = terminated || truncated;
        self.write(obs);
        Ok(Step { reward: if terminated { 1.0 } else { 0.0 }, terminated, truncated })
    }
}
