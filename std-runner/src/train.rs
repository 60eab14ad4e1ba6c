//! A training run: episodes of any algorithm, optional early stopping, then a greedy evaluation.

use crate::agent::{Agent, AlgoStats};
use crate::config::{StopRule, TrainConfig};
use crate::error::Result;
use crate::eval::{evaluate, EvalReport};
use serde::Serialize;

/// One training episode as recorded in the learning curve.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpisodeRecord {
    /// 1-based episode number.
    pub episode: usize,
    /// Its return.
    pub episode_return: f64,
    /// Its length.
    pub steps: usize,
    /// The algorithm's own numbers after it (DQN: ε).
    pub stats: AlgoStats,
    /// Mean loss of its updates.
    pub mean_loss: f64,
}

/// What a run produced.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrainOutcome {
    /// Every training episode.
    pub curve: Vec<EpisodeRecord>,
    /// The first episode after which the stop rule held (the convergence episode), if it did.
    pub episodes_to_solve: Option<usize>,
    /// Final greedy evaluation (on `eval_env` if set).
    pub eval: EvalReport,
    /// Wall time of training and evaluation, seconds.
    pub wall_seconds: f64,
}

impl TrainOutcome {
    /// The learning curve as CSV: episode, return, steps, one column per algorithm statistic (DQN: epsilon),
    /// mean_loss.
    pub fn curve_csv(&self) -> String {
        let names: Vec<&str> =
            self.curve.first().map(|r| r.stats.iter().map(|(n, _)| *n).collect()).unwrap_or_default();
        let mut s = String::from("episode,return,steps,");
        names.iter().for_each(|n| s.push_str(&format!("{n},")));
        s.push_str("mean_loss\n");
        for r in &self.curve {
            s.push_str(&format!("{},{},{},", r.episode, r.episode_return, r.steps));
            r.stats.iter().for_each(|(_, v)| s.push_str(&format!("{v:.6},")));
            s.push_str(&format!("{:.6e}\n", r.mean_loss));
        }
        s
    }
}

/// Called after every training episode with the agent and the episode's record (progress bars, periodic
/// checkpoints); an error stops training.
pub type EpisodeHook<'a> = &'a mut dyn FnMut(&dyn Agent, &EpisodeRecord) -> Result<()>;

/// Trains `agent` as `cfg` says, calling `hook` after every episode.
pub fn train(agent: &mut dyn Agent, cfg: &TrainConfig, hook: EpisodeHook) -> Result<TrainOutcome> {
    let start = std::time::Instant::now();
    let mut env = cfg.make_env();
    let mut check_env = cfg.env.make(crate::seeds::stop_check_env_seed(cfg.seed));
    let mut curve = Vec::with_capacity(cfg.episodes);
    let mut solved_at = None;
    for episode in 1..=cfg.episodes {
        let s = agent.train_episode(&mut env)?;
        let rec = EpisodeRecord {
            episode,
            episode_return: s.episode_return,
            steps: s.steps,
            stats: agent.stats(),
            mean_loss: s.mean_loss,
        };
        hook(&*agent, &rec)?;
        curve.push(rec);
        let stop = match cfg.stop {
            StopRule::Never => false,
            StopRule::TrainingMean { window, at_least } => {
                curve.len() >= window
                    && curve[curve.len() - window..].iter().map(|r| r.episode_return).sum::<f64>() / window as f64
                        >= at_least
            }
            StopRule::TrainingLength { window, above } => {
                curve.len() >= window
                    && curve[curve.len() - window..].iter().map(|r| r.steps as f64).sum::<f64>() / window as f64 > above
            }
            StopRule::Greedy { every, episodes } => {
                episode % every == 0 && evaluate(agent, &mut check_env, &cfg.env, episodes)?.solved
            }
        };
        if stop {
            solved_at = Some(episode);
            break;
        }
    }
    let mut eval_env = cfg.make_eval_env();
    let eval = evaluate(agent, &mut eval_env, &cfg.eval_spec(), cfg.eval_episodes)?;
    Ok(TrainOutcome { curve, episodes_to_solve: solved_at, eval, wall_seconds: start.elapsed().as_secs_f64() })
}
