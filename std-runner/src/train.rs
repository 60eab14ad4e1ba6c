//! A training run: episodes of any algorithm, optional early stopping, then a greedy evaluation; and where a
//! run stands between two episodes ([`Progress`]), from which it can continue.

use crate::agent::{Agent, AlgoStats};
use crate::bail;
use crate::config::{StopRule, TrainConfig};
use crate::envs::AnyEnv;
use crate::error::Result;
use crate::eval::{evaluate, EvalReport};
use decohere_core::learn::state::{self, StateVisitor};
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

/// Where a training run stands between two episodes: the environments' streams, the curve so far, whether
/// the stop rule held. With the agent's state it is everything [`train_from`] needs to continue a run to the
/// same bits as one that never stopped ([`crate::resume`] saves and loads both).
#[derive(Clone, Debug)]
pub struct Progress {
    /// The training environment (between episodes: its random stream).
    pub env: AnyEnv,
    /// The environment greedy stop checks run on.
    pub check_env: AnyEnv,
    /// Every training episode so far.
    pub curve: Vec<EpisodeRecord>,
    /// The episode after which the stop rule held, if it did.
    pub solved_at: Option<usize>,
    /// Training is over (budget spent or stop rule met); what remains is the final evaluation.
    pub finished: bool,
    /// Wall time spent so far, over every process that trained this run, seconds.
    pub wall_seconds: f64,
}

impl Progress {
    /// A run that has not started.
    pub fn start(cfg: &TrainConfig) -> Self {
        Progress {
            env: cfg.make_env(),
            check_env: cfg.env.make(crate::seeds::stop_check_env_seed(cfg.seed)),
            curve: Vec::with_capacity(cfg.episodes),
            solved_at: None,
            finished: cfg.episodes == 0,
            wall_seconds: 0.0,
        }
    }

    /// Walks the progress in a fixed order (for saving and loading); `stat_names` are the algorithm's
    /// statistics, which every curve row carries. A loaded curve longer than `max_episodes` is refused.
    pub fn visit_state(
        &mut self,
        v: &mut dyn StateVisitor,
        stat_names: &[&'static str],
        max_episodes: usize,
    ) -> Result<()> {
        state::flag(v, &mut self.finished);
        let mut solved = self.solved_at.unwrap_or(0);
        state::count(v, &mut solved, max_episodes)?;
        self.solved_at = (solved > 0).then_some(solved);
        state::float(v, &mut self.wall_seconds);
        let mut len = self.curve.len();
        state::count(v, &mut len, max_episodes)?;
        if len != self.curve.len() {
            let blank = EpisodeRecord {
                episode: 0,
                episode_return: 0.0,
                steps: 0,
                stats: stat_names.iter().map(|n| (*n, 0.0)).collect(),
                mean_loss: 0.0,
            };
            self.curve = vec![blank; len];
        }
        for r in &mut self.curve {
            state::count(v, &mut r.episode, max_episodes)?;
            state::float(v, &mut r.episode_return);
            state::count(v, &mut r.steps, usize::MAX)?;
            if r.stats.len() != stat_names.len() {
                bail!("a curve row has {} statistics, the algorithm reports {}", r.stats.len(), stat_names.len());
            }
            r.stats.iter_mut().for_each(|(_, x)| state::float(v, x));
            state::float(v, &mut r.mean_loss);
        }
        self.env.visit_state(v)?;
        self.check_env.visit_state(v)?;
        Ok(())
    }
}

/// Called after every training episode with the agent and the progress (its last curve row is the episode
/// just trained; `finished` says whether it was the last): progress bars, checkpoints, state files. An error
/// stops training.
pub type ProgressHook<'a> = &'a mut dyn FnMut(&mut dyn Agent, &mut Progress) -> Result<()>;

/// Trains `agent` as `cfg` says from the start, calling `hook` after every episode.
pub fn train(agent: &mut dyn Agent, cfg: &TrainConfig, hook: ProgressHook) -> Result<TrainOutcome> {
    train_from(agent, cfg, Progress::start(cfg), hook)
}

/// Continues training from `progress` (the agent in the state it had there), then evaluates greedily.
pub fn train_from(
    agent: &mut dyn Agent,
    cfg: &TrainConfig,
    mut progress: Progress,
    hook: ProgressHook,
) -> Result<TrainOutcome> {
    let start = std::time::Instant::now();
    let before = progress.wall_seconds;
    let p = &mut progress;
    while !p.finished {
        let episode = p.curve.len() + 1;
        let s = agent.train_episode(&mut p.env)?;
        p.curve.push(EpisodeRecord {
            episode,
            episode_return: s.episode_return,
            steps: s.steps,
            stats: agent.stats(),
            mean_loss: s.mean_loss,
        });
        let curve = &p.curve;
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
                episode.is_multiple_of(every) && evaluate(agent, &mut p.check_env, &cfg.env, episodes)?.solved
            }
            StopRule::StepBudget { steps } => agent.steps() >= steps,
        };
        // A spent step budget ends training without saying the task is solved.
        if stop && !matches!(cfg.stop, StopRule::StepBudget { .. }) {
            p.solved_at = Some(episode);
        }
        p.finished = stop || episode >= cfg.episodes;
        p.wall_seconds = before + start.elapsed().as_secs_f64();
        hook(agent, p)?;
    }
    let mut eval_env = cfg.make_eval_env();
    let eval = evaluate(agent, &mut eval_env, &cfg.eval_spec(), cfg.eval_episodes)?;
    Ok(TrainOutcome {
        curve: progress.curve,
        episodes_to_solve: progress.solved_at,
        eval,
        wall_seconds: before + start.elapsed().as_secs_f64(),
    })
}
