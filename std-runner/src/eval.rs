//! Greedy evaluation: success rate, mean and spread of returns, path lengths.

use crate::agent::Agent;
use crate::envs::{AnyEnv, EnvSpec};
use crate::error::Result;
use serde::{Deserialize, Serialize};

/// What an evaluation measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// Episodes run.
    pub episodes: usize,
    /// Fraction of episodes whose return reached the success threshold.
    pub success_rate: f64,
    /// Mean return.
    pub mean_return: f64,
    /// Standard deviation of returns (population).
    pub std_return: f64,
    /// Mean episode length.
    pub mean_length: f64,
    /// Mean length of the successful episodes (the path length to the goal), if any succeeded.
    pub mean_success_length: Option<f64>,
    /// Whether the mean return reached the solve threshold.
    pub solved: bool,
}

/// Runs `episodes` greedy episodes on `env` (built from `spec`, whose thresholds judge them).
pub fn evaluate(agent: &mut dyn Agent, env: &mut AnyEnv, spec: &EnvSpec, episodes: usize) -> Result<EvalReport> {
    let mut returns = Vec::with_capacity(episodes);
    let mut lengths = Vec::with_capacity(episodes);
    for _ in 0..episodes {
        let s = agent.eval_episode(env)?;
        returns.push(s.episode_return);
        lengths.push(s.steps as f64);
    }
    Ok(report(&returns, &lengths, spec.success_threshold(), spec.solve_threshold()))
}

/// Summarises returns and lengths.
pub fn report(returns: &[f64], lengths: &[f64], success_threshold: f64, solve_threshold: f64) -> EvalReport {
    let n = returns.len().max(1) as f64;
    let mean = returns.iter().sum::<f64>() / n;
    let var = returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n;
    let ok: Vec<f64> =
        returns.iter().zip(lengths).filter(|(r, _)| **r >= success_threshold - 1e-12).map(|(_, l)| *l).collect();
    EvalReport {
        episodes: returns.len(),
        success_rate: ok.len() as f64 / n,
        mean_return: mean,
        std_return: var.sqrt(),
        mean_length: lengths.iter().sum::<f64>() / n,
        mean_success_length: (!ok.is_empty()).then(|| ok.iter().sum::<f64>() / ok.len() as f64),
        solved: !returns.is_empty() && mean >= solve_threshold - 1e-12,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summarises() {
        let r = report(&[1.0, 0.0, 1.0, 1.0], &[6.0, 100.0, 8.0, 10.0], 1.0, 0.95);
        assert_eq!(r.success_rate, 0.75);
        assert_eq!(r.mean_success_length, Some(8.0));
        assert!(!r.solved);
        assert!(report(&[200.0; 3], &[200.0; 3], 190.0, 190.0).solved);
    }
}
