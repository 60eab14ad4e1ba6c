//! A training run's whole configuration: environment, model, noise, estimator, precision, every DQN
//! hyperparameter, episodes, seed and stopping rule. Loaded from TOML or a preset, overridden by flags.

use crate::bail;
use crate::envs::{AnyEnv, EnvSpec};
use crate::error::Result;
use crate::model::ModelSpec;
use crate::spec::{EstimatorSpec, NoiseSpec, Precision};
use decohere_core::DqnConfig;
use serde::{Deserialize, Serialize};

/// When training stops before its episode budget.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum StopRule {
    /// Run every episode.
    #[default]
    Never,
    /// Stop when the mean return of the last `window` training episodes reaches `at_least` (the TFQ tutorial:
    /// 10 episodes, 500).
    TrainingMean {
        /// Episodes averaged.
        window: usize,
        /// Threshold.
        at_least: f64,
    },
    /// Every `every` episodes run `episodes` greedy evaluation episodes; stop once their mean return reaches
    /// the environment's solve threshold (seed 003's convergence epoch).
    Greedy {
        /// Period in training episodes.
        every: usize,
        /// Greedy episodes per check (1 suffices for deterministic environments).
        episodes: usize,
    },
}

/// Everything a training run needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// The environment trained on.
    pub env: EnvSpec,
    /// Environment for the final evaluation, if not `env` (seed 003: train on CartPole-v0, test on v1).
    #[serde(default)]
    pub eval_env: Option<EnvSpec>,
    /// The Q-function.
    pub model: ModelSpec,
    /// Training noise (the VQC's; an MLP ignores it).
    #[serde(default)]
    pub noise: NoiseSpec,
    /// Estimator of expectations.
    #[serde(default)]
    pub estimator: EstimatorSpec,
    /// Scalar precision.
    #[serde(default)]
    pub precision: Precision,
    /// DQN hyperparameters (every field defaults to the TFQ tutorial's).
    #[serde(default)]
    pub dqn: DqnConfig,
    /// Training episodes (the budget).
    pub episodes: usize,
    /// Seed of parameters, exploration, sampling and the environment.
    #[serde(default)]
    pub seed: u64,
    /// Early stopping.
    #[serde(default)]
    pub stop: StopRule,
    /// Greedy evaluation episodes after training.
    #[serde(default = "default_eval_episodes")]
    pub eval_episodes: usize,
}

fn default_eval_episodes() -> usize {
    100
}

impl TrainConfig {
    /// Parses TOML, naming the bad key or value.
    pub fn from_toml(text: &str) -> Result<Self> {
        let cfg: TrainConfig = toml::from_str(text)
            .map_err(|e| crate::error::CliError(format!("invalid config: {}", one_line(&e.to_string()))))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every value that the types do not.
    pub fn validate(&self) -> Result<()> {
        self.model.validate(self.env.observation_len(), self.env.action_count())?;
        if let Some(e) = &self.eval_env {
            if e.observation_len() != self.env.observation_len() || e.action_count() != self.env.action_count() {
                bail!("eval_env {e} does not have the observation and action shape of env {}", self.env);
            }
        }
        self.noise.validate()?;
        self.dqn.validate().map_err(|e| crate::error::CliError(format!("invalid DQN hyperparameter: {e}")))?;
        if self.dqn.memory > crate::agent::REPLAY_CAPACITY {
            bail!(
                "memory = {} exceeds the compiled replay capacity {}",
                self.dqn.memory,
                crate::agent::REPLAY_CAPACITY
            );
        }
        if self.episodes == 0 {
            bail!("episodes = 0: train at least one episode");
        }
        match self.stop {
            StopRule::TrainingMean { window: 0, .. }
            | StopRule::Greedy { every: 0, .. }
            | StopRule::Greedy { episodes: 0, .. } => {
                bail!("stop rule {:?} needs positive counts", self.stop)
            }
            _ => {}
        }
        Ok(())
    }

    /// The agent this configuration trains.
    pub fn agent_spec(&self) -> crate::agent::AgentSpec {
        crate::agent::AgentSpec {
            model: self.model.clone(),
            inputs: self.env.observation_len(),
            actions: self.env.action_count(),
            noise: self.noise,
            estimator: self.estimator.0,
            precision: self.precision,
            dqn: self.dqn,
            seed: self.seed,
        }
    }

    /// The training environment, seeded from the run's seed on its own stream.
    pub fn make_env(&self) -> AnyEnv {
        self.env.make(env_seed(self.seed))
    }

    /// The evaluation environment, seeded on another stream than training's.
    pub fn make_eval_env(&self) -> AnyEnv {
        self.eval_env.unwrap_or(self.env).make(env_seed(self.seed) ^ 0xe7a1)
    }
}

/// The environment's seed, decorrelated from the agent's.
pub fn env_seed(seed: u64) -> u64 {
    seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ 0x0e11
}

/// Folds a multi-line parser message into one line.
pub fn one_line(s: &str) -> String {
    s.split('\n').map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join(" ")
}

/// The mean return an evaluation must reach for the environment to count as solved: 95 % of the maximum
/// episode length on CartPole (seed 003), the goal in ≥ 95 % of episodes on FrozenLake and GridWorld, and
/// Gymnasium's threshold elsewhere.
pub fn solve_threshold(env: &EnvSpec) -> f64 {
    match env {
        EnvSpec::CartPole { .. } => 0.95 * env.max_episode_steps() as f64,
        EnvSpec::FrozenLake { .. } | EnvSpec::GridWorld { .. } => 0.95,
        EnvSpec::Acrobot => env.reward_threshold(),
    }
}

/// The return one episode must reach to count as a success (CartPole: 95 % of the maximum length; lakes and
/// grids: reaching the goal; Acrobot: Gymnasium's threshold).
pub fn success_threshold(env: &EnvSpec) -> f64 {
    match env {
        EnvSpec::FrozenLake { .. } | EnvSpec::GridWorld { .. } => 1.0,
        _ => solve_threshold(env),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_round_trip_and_defaults() {
        let cfg = TrainConfig::from_toml(
            r#"
            env = "CartPole-v1"
            episodes = 10
            seed = 3
            model = { kind = "vqc", layers = 5 }
            noise = { p = 0.003 }
            estimator = "trajectories:100"
            [dqn]
            gamma = 0.9
            "#,
        )
        .unwrap();
        assert_eq!(cfg.dqn.gamma, 0.9);
        assert_eq!(cfg.dqn.batch_size, 16);
        assert_eq!(cfg.eval_episodes, 100);
        let back = TrainConfig::from_toml(&toml::to_string(&cfg).unwrap()).unwrap();
        assert_eq!(back, cfg);
    }

    #[test]
    fn bad_values_are_named() {
        let e = TrainConfig::from_toml("env = \"CartPole-v9\"\nepisodes = 1\nmodel = { kind = \"vqc\" }").unwrap_err();
        assert!(e.0.contains("CartPole-v9"), "{e}");
        let e = TrainConfig::from_toml(
            "env = \"CartPole-v1\"\nepisodes = 1\nmodel = { kind = \"vqc\" }\nnoise = { p = 0.9 }",
        )
        .unwrap_err();
        assert!(e.0.contains("p = 0.9"), "{e}");
        let e = TrainConfig::from_toml("env = \"CartPole-v1\"\nepisodes = 1\nmodel = { kind = \"vqc\" }\nbogus = 1")
            .unwrap_err();
        assert!(e.0.contains("bogus"), "{e}");
        assert!(!e.0.contains('\n'));
    }
}
