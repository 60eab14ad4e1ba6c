//! A sweep's description: the noise grid and the tasks (training configurations) it applies to.

use crate::bail;
use crate::config::TrainConfig;
use crate::error::{CliError, Result};
use crate::spec::{ChannelKind, EstimatorSpec, Placement};
use serde::{Deserialize, Serialize};

/// One training recipe of a sweep: a preset or an inline configuration, with optional overrides.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Task {
    /// A training preset's name (see `decohere train --list-presets`).
    #[serde(default)]
    pub preset: Option<String>,
    /// Or a whole training configuration.
    #[serde(default)]
    pub config: Option<TrainConfig>,
    /// Overrides the training episode budget.
    #[serde(default)]
    pub episodes: Option<usize>,
    /// Overrides the evaluation environment.
    #[serde(default)]
    pub eval_env: Option<crate::envs::EnvSpec>,
    /// Overrides the environment.
    #[serde(default)]
    pub env: Option<crate::envs::EnvSpec>,
    /// Overrides the number of evaluation episodes.
    #[serde(default)]
    pub eval_episodes: Option<usize>,
    /// Overrides the sweep's noise grid for this task (e.g. `[0.0]`: noiseless only).
    #[serde(default)]
    pub noise: Option<Vec<f64>>,
    /// The task's name in results, for inline configurations that differ only in hyperparameters (a batch
    /// size study); otherwise the preset's name or env + model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
}

impl Task {
    /// The task's base configuration (noise, estimator and seed are set per cell).
    pub fn base(&self) -> Result<TrainConfig> {
        let mut c = match (&self.preset, &self.config) {
            (Some(p), None) => crate::presets::train_preset(p)?,
            (None, Some(c)) => c.clone(),
            _ => bail!("a sweep task needs exactly one of preset = \"NAME\" or config = {{ … }}"),
        };
        if let Some(e) = self.env {
            c.env = e;
        }
        if let Some(e) = self.episodes {
            c.episodes = e;
        }
        if let Some(e) = self.eval_env {
            c.eval_env = Some(e);
        }
        if let Some(e) = self.eval_episodes {
            c.eval_episodes = e;
        }
        c.validate()?;
        Ok(c)
    }

    /// A short label: the preset's name, or env + model (env + algo + model for algorithms other than DQN;
    /// DQN's labels stay as they were before the axis, so old results directories resume).
    pub fn label(&self) -> Result<String> {
        if let Some(l) = &self.label {
            return Ok(l.clone());
        }
        Ok(match &self.preset {
            Some(p) if self.env.is_some() => format!("{p}@{}", self.base()?.env),
            Some(p) => p.clone(),
            None => {
                let b = self.base()?;
                match b.algo {
                    crate::agent::Algo::Dqn => format!("{}-{}", b.env, b.model.kind()),
                    #[allow(unreachable_patterns)] // the arm every further algorithm takes
                    algo => format!("{}-{algo}-{}", b.env, b.model.kind()),
                }
            }
        })
    }
}

/// A whole sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    /// Name (the default output directory is results/<name>).
    pub name: String,
    /// Noise probabilities p (0.003 = 0.3 %).
    pub noise: Vec<f64>,
    /// The channel p parametrises.
    #[serde(default)]
    pub channel: ChannelKind,
    /// Placements.
    #[serde(default = "default_placements")]
    pub placements: Vec<Placement>,
    /// Estimators.
    #[serde(default = "default_estimators")]
    pub estimators: Vec<EstimatorSpec>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// The tasks; tasks of classical models run once per seed without quantum noise (the reference row).
    pub tasks: Vec<Task>,
}

fn default_placements() -> Vec<Placement> {
    vec![Placement::PerMoment]
}
fn default_estimators() -> Vec<EstimatorSpec> {
    vec![EstimatorSpec::default()]
}

impl SweepConfig {
    /// Parses TOML.
    pub fn from_toml(text: &str) -> Result<Self> {
        let c: SweepConfig = toml::from_str(text)
            .map_err(|e| CliError(format!("invalid sweep config: {}", crate::config::one_line(&e.to_string()))))?;
        c.validate()?;
        Ok(c)
    }

    /// Checks the grid.
    pub fn validate(&self) -> Result<()> {
        if self.name.is_empty() || self.name.contains(['/', '\\']) {
            bail!("sweep name '{}' must be non-empty and contain no path separator", self.name);
        }
        if self.noise.is_empty() || self.placements.is_empty() || self.estimators.is_empty() {
            bail!("a sweep needs at least one noise level, placement and estimator");
        }
        // Each placement reads p its own way (a probability, or hardware noise's scale).
        for &p in &self.noise {
            for &placement in &self.placements {
                crate::spec::NoiseSpec { p, placement, channel: self.channel }.validate()?;
            }
        }
        if self.seeds.is_empty() || self.tasks.is_empty() {
            bail!("a sweep needs at least one seed and one task");
        }
        for t in &self.tasks {
            t.base()?;
        }
        // Every cell distinct (two tasks giving one cell would share its results row).
        super::plan::plan(self)?;
        // A cell of every task × placement × estimator, now: a combination no agent can train (trajectories
        // under damping) is refused before the first cell runs rather than when its cell comes up. Whether an
        // agent trains does not depend on the seed or on which p above zero, so one of each is enough (and
        // the check stays small for sweeps of thousands of cells).
        let above_zero =
            |ps: &[f64]| ps.iter().copied().find(|&p| p != 0.0).or(ps.first().copied()).into_iter().collect();
        let probe = SweepConfig {
            noise: above_zero(&self.noise),
            seeds: self.seeds[..1].to_vec(),
            tasks: self.tasks.iter().map(|t| Task { noise: t.noise.as_deref().map(above_zero), ..t.clone() }).collect(),
            ..self.clone()
        };
        for cell in super::plan::plan(&probe)? {
            cell.config.validate().map_err(|e| CliError(format!("task {}: {}", cell.key.task, e.0)))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_no_agent_can_train_are_refused_up_front() {
        let toml = |estimator: &str| {
            format!(
                "name = \"t\"\nnoise = [0.0, 1.0]\nplacements = [\"hardware\"]\nestimators = [\"{estimator}\"]\nseeds = [0]\n\
                 [[tasks]]\npreset = \"seed003-frozenlake\"\n"
            )
        };
        let e = SweepConfig::from_toml(&toml("trajectories:10")).unwrap_err().0;
        assert!(
            e.starts_with("task seed003-frozenlake: estimator trajectories:10 cannot train under hardware noise"),
            "{e}"
        );
        SweepConfig::from_toml(&toml("exact")).unwrap();
        // Scales are checked as scales: ×2 is fine under the hardware placement, p = 2 is not a probability.
        let e =
            SweepConfig::from_toml(&toml("exact").replace("[\"hardware\"]", "[\"per-moment\"]").replace("1.0", "2.0"))
                .unwrap_err()
                .0;
        assert!(e.contains("noise p = 2 is outside [0, 0.75]"), "{e}");
    }

    /// Two tasks giving the same cell (same label, env, model, p and seed) would share their results rows;
    /// the sweep is refused with the tasks named, and a label tells them apart.
    #[test]
    fn tasks_that_give_the_same_cells_are_refused() {
        let two = "name = \"t\"\nnoise = [0.0]\nseeds = [0]\n[[tasks]]\npreset = \"seed003-cartpole\"\n\
                   [[tasks]]\npreset = \"seed003-cartpole\"\neval_env = \"CartPole-v0\"\n";
        let e = SweepConfig::from_toml(two).unwrap_err().0;
        assert!(e.starts_with("tasks 1 and 2 both give one cell (give one of them its own `label`): task 'seed003-cartpole' on CartPole-v0 at p = 0, seed 0"), "{e}");
        SweepConfig::from_toml(&format!("{two}label = \"seed003-cartpole-eval-v0\"\n")).unwrap();
        let e = SweepConfig::from_toml(
            "name = \"t\"\nnoise = [0.001, 0.001]\nseeds = [0]\n[[tasks]]\npreset = \"smoke\"\n",
        )
        .unwrap_err()
        .0;
        assert!(e.starts_with("task 1 gives one cell twice (its noise grid or the seeds repeat a value)"), "{e}");
    }
}
