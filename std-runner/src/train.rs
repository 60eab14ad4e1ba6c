//! A training run: episodes with ε-greedy DQN, optional early stopping, then a greedy evaluation.

use crate::agent::Agent;
use crate::config::{solve_threshold, success_threshold, StopRule, TrainConfig};
use crate::error::Result;
use crate::eval::{evaluate, EvalReport};
use serde::{Deserialize, Serialize};

/// One training episode as recorded in the learning curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// 1-based episode number.
    pub episode: usize,
    /// Its return.
    pub episode_return: f64,
    /// Its length.
    pub steps: usize,
    /// ε after it.
    pub epsilon: f64,
    /// Mean loss of its updates.
    pub mean_loss: f64,
}

/// What a run produced.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
    /// The learning curve as CSV.
    pub fn curve_csv(&self) -> String {
        let mut s = String::from("episode,return,steps,epsilon,mean_loss\n");
        for r in &self.curve {
            s.push_str(&format!(
                "{},{},{},{:.6},{:.6e}\n",
                r.episode, r.episode_return, r.steps, r.epsilon, r.mean_loss
            ));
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
    let mut check_env = cfg.env.make(crate::config::env_seed(cfg.seed) ^ 0xc4ec);
    let mut curve = Vec::with_capacity(cfg.episodes);
    let mut solved_at = None;
    for episode in 1..=cfg.episodes {
        let s = agent.train_episode(&mut env)?;
        let rec = EpisodeRecord {
            episode,
            episode_return: s.episode_return,
            steps: s.steps,
            epsilon: agent.epsilon(),
            mean_loss: s.mean_loss,
        };
        curve.push(rec);
        hook(&*agent, &rec)?;
        let stop = match cfg.stop {
            StopRule::Never => false,
            StopRule::TrainingMean { window, at_least } => {
                curve.len() >= window
                    && curve[curve.len() - window..].iter().map(|r| r.episode_return).sum::<f64>() / window as f64
                        >= at_least
            }
            StopRule::Greedy { every, episodes } => {
                episode % every == 0 && {
                    let t = solve_threshold(&cfg.env);
                    evaluate(agent, &mut check_env, episodes, success_threshold(&cfg.env), t)?.solved
                }
            }
        };
        if stop {
            solved_at = Some(episode);
            break;
        }
    }
    let eval_spec = cfg.eval_env.unwrap_or(cfg.env);
    let mut eval_env = cfg.make_eval_env();
    let eval =
        evaluate(agent, &mut eval_env, cfg.eval_episodes, success_threshold(&eval_spec), solve_threshold(&eval_spec))?;
    Ok(TrainOutcome { curve, episodes_to_solve: solved_at, eval, wall_seconds: start.elapsed().as_secs_f64() })
}
