//! Evaluation (greedy, or sampling a policy): success rate, mean and spread of returns, path lengths, and seed 002's statistics of
//! the per-step reward.

use crate::agent::{Agent, Mode};
use crate::envs::{AnyEnv, EnvSpec};
use crate::error::Result;
use decohere_core::Environment;
use serde::{Deserialize, Serialize};

/// What an evaluation measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// Episodes run.
    pub episodes: usize,
    /// Fraction of episodes whose return (or length, for an environment judged by length) reached the success
    /// threshold.
    pub success_rate: f64,
    /// Mean return.
    pub mean_return: f64,
    /// Standard deviation of returns (population).
    pub std_return: f64,
    /// Mean episode length.
    pub mean_length: f64,
    /// Mean length of the successful episodes (the path length to the goal), if any succeeded.
    pub mean_success_length: Option<f64>,
    /// Whether the mean return (or length) reached the solve threshold.
    pub solved: bool,
    /// Median of the reward of every step of every episode (seed 002's policy statistic).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_reward_median: Option<f64>,
    /// Interquartile range of those rewards (linear interpolation between order statistics, as NumPy's
    /// default percentile).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_reward_iqr: Option<f64>,
}

/// Runs `episodes` greedy episodes on `env` (built from `spec`, whose thresholds judge them).
pub fn evaluate(agent: &mut dyn Agent, env: &mut AnyEnv, spec: &EnvSpec, episodes: usize) -> Result<EvalReport> {
    evaluate_in(agent, env, spec, episodes, Mode::Greedy)
}

/// Runs `episodes` episodes acting in `mode`: [`Mode::Greedy`], or [`Mode::Sample`] (actions drawn from a
/// policy, as seed 002 evaluates; the draws come from the agent's own stream, so only after training).
pub fn evaluate_in(
    agent: &mut dyn Agent,
    env: &mut AnyEnv,
    spec: &EnvSpec,
    episodes: usize,
    mode: Mode,
) -> Result<EvalReport> {
    let mut returns = Vec::with_capacity(episodes);
    let mut lengths = Vec::with_capacity(episodes);
    let mut rewards = Vec::new();
    for _ in 0..episodes {
        let (ret, len) = eval_episode(agent, env, mode, &mut rewards)?;
        returns.push(ret);
        lengths.push(len as f64);
    }
    // A shaped reward (seed 002's centred CartPole) no longer counts steps: its thresholds judge lengths.
    let scores = if spec.kind().judged_by_length() { &lengths } else { &returns };
    let mut r = report(&returns, &lengths, scores, spec.success_threshold(), spec.solve_threshold());
    (r.step_reward_median, r.step_reward_iqr) = median_iqr(&mut rewards).unzip();
    Ok(r)
}

/// One episode through [`Agent::act`] without learning (in greedy mode the steps `Agent::eval_episode`
/// takes, with every reward kept): its return and length; the step rewards are appended to `rewards`.
fn eval_episode(agent: &mut dyn Agent, env: &mut AnyEnv, mode: Mode, rewards: &mut Vec<f64>) -> Result<(f64, usize)> {
    let d = env.observation_len();
    let (mut obs, mut next) = (vec![0.0_f64; d], vec![0.0_f64; d]);
    Environment::<f64>::reset(env, None, &mut obs).map_err(decohere_core::Error::from)?;
    let (mut ret, mut len) = (0.0, 0);
    loop {
        let action = agent.act(&obs, mode)?;
        let step = env.step_action(&action, &mut next)?.map_err(decohere_core::Error::from)?;
        ret += step.reward;
        len += 1;
        rewards.push(step.reward);
        std::mem::swap(&mut obs, &mut next);
        if step.terminated || step.truncated {
            return Ok((ret, len));
        }
    }
}

/// Median and interquartile range (NumPy's default linear percentiles); `None` for no values.
pub fn median_iqr(values: &mut [f64]) -> Option<(f64, f64)> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let q = |p: f64| {
        let pos = p * (values.len() - 1) as f64;
        let (lo, frac) = (pos.floor() as usize, pos - pos.floor());
        let hi = (lo + 1).min(values.len() - 1);
        values[lo] + frac * (values[hi] - values[lo])
    };
    Some((q(0.5), q(0.75) - q(0.25)))
}

/// Summarises returns and lengths; `scores` (the returns, or the lengths) are what the thresholds judge.
pub fn report(
    returns: &[f64],
    lengths: &[f64],
    scores: &[f64],
    success_threshold: f64,
    solve_threshold: f64,
) -> EvalReport {
    let n = returns.len().max(1) as f64;
    let mean = returns.iter().sum::<f64>() / n;
    let var = returns.iter().map(|r| (r - mean) * (r - mean)).sum::<f64>() / n;
    let ok: Vec<f64> =
        scores.iter().zip(lengths).filter(|(s, _)| **s >= success_threshold - 1e-12).map(|(_, l)| *l).collect();
    let mean_score = scores.iter().sum::<f64>() / n;
    EvalReport {
        episodes: returns.len(),
        success_rate: ok.len() as f64 / n,
        mean_return: mean,
        std_return: var.sqrt(),
        mean_length: lengths.iter().sum::<f64>() / n,
        mean_success_length: (!ok.is_empty()).then(|| ok.iter().sum::<f64>() / ok.len() as f64),
        solved: !returns.is_empty() && mean_score >= solve_threshold - 1e-12,
        step_reward_median: None,
        step_reward_iqr: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summarises() {
        let r = report(&[1.0, 0.0, 1.0, 1.0], &[6.0, 100.0, 8.0, 10.0], &[1.0, 0.0, 1.0, 1.0], 1.0, 0.95);
        assert_eq!(r.success_rate, 0.75);
        assert_eq!(r.mean_success_length, Some(8.0));
        assert!(!r.solved);
        assert!(report(&[200.0; 3], &[200.0; 3], &[200.0; 3], 190.0, 190.0).solved);
        // Judged by length: a shaped return below the threshold still succeeds at full length.
        let r = report(&[400.0, 300.0], &[500.0, 320.0], &[500.0, 320.0], 475.0, 475.0);
        assert_eq!((r.success_rate, r.solved), (0.5, false));
    }

    #[test]
    fn median_and_iqr_are_numpys() {
        // numpy.percentile([1, 2, 3, 4, 10], [25, 50, 75]) = [2, 3, 4].
        assert_eq!(median_iqr(&mut [10.0, 1.0, 3.0, 2.0, 4.0]), Some((3.0, 2.0)));
        // numpy.percentile([1, 2, 3, 4], [25, 50, 75]) = [1.75, 2.5, 3.25].
        assert_eq!(median_iqr(&mut [4.0, 3.0, 2.0, 1.0]), Some((2.5, 1.5)));
        assert_eq!(median_iqr(&mut []), None);
    }
}
