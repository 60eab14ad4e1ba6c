//! A training run's whole configuration: environment, algorithm and its hyperparameters, model, noise,
//! estimator, precision, episodes, seed and stopping rule. Loaded from TOML or a preset, overridden by flags.

use crate::agent::{AgentSpec, Algo, AlgoSpec};
use crate::bail;
use crate::envs::{AnyEnv, EnvSpec};
use crate::error::Result;
use crate::model::ModelSpec;
use crate::spec::{EstimatorSpec, NoiseSpec, Placement, Precision};
use decohere_core::{A2cConfig, C51Config, DqnConfig, Estimator, PpoConfig, ReinforceConfig};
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
    /// Stop when the mean length of the last `window` training episodes exceeds `above` (seed 002: 100 episodes,
    /// 475 steps; its shaped reward makes returns no measure of balancing).
    TrainingLength {
        /// Episodes averaged.
        window: usize,
        /// Threshold the mean must exceed.
        above: f64,
    },
    /// Every `every` episodes run `episodes` greedy evaluation episodes; stop once their mean return reaches
    /// the environment's solve threshold (seed 003's convergence epoch).
    Greedy {
        /// Period in training episodes.
        every: usize,
        /// Greedy episodes per check (1 suffices for deterministic environments).
        episodes: usize,
    },
    /// Stop after the episode in which the agent's environment steps reach `steps`: a budget in steps, as
    /// TF-Agents' `num_iterations` of one collect step each (seed 001's classical runs).
    StepBudget {
        /// Environment steps.
        steps: u64,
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
    /// The learning algorithm (`dqn` when absent, as in every config written before the axis existed).
    #[serde(default)]
    pub algo: Algo,
    /// The model it learns.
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
    /// DQN's hyperparameters, read when `algo = "dqn"` (every field defaults to the TFQ tutorial's). Each
    /// algorithm keeps its own section, so switching `algo` never reinterprets another's numbers.
    #[serde(default)]
    pub dqn: DqnConfig,
    /// REINFORCE's hyperparameters, read when `algo = "reinforce"` (defaults: the TFQ tutorial's).
    #[serde(default)]
    pub reinforce: ReinforceConfig,
    /// A2C's hyperparameters, read when `algo = "a2c"` (defaults: seed 002's classical agent's).
    #[serde(default)]
    pub a2c: A2cConfig,
    /// PPO's hyperparameters, read when `algo = "ppo"` (defaults: CleanRL's).
    #[serde(default)]
    pub ppo: PpoConfig,
    /// C51's hyperparameters, read when `algo = "c51"` (defaults: TF-Agents' as seed 001 ran them).
    #[serde(default)]
    pub c51: C51Config,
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
        self.algo_spec().check_space(&self.env, self.env.action_space())?;
        self.model.validate(
            self.env.observation_len(),
            self.algo_spec().outputs(self.env.action_space().outputs(), &self.model),
        )?;
        if let Some(e) = &self.eval_env {
            if e.observation_len() != self.env.observation_len() || e.action_space() != self.env.action_space() {
                bail!("eval_env {e} does not have the observation and action shape of env {}", self.env);
            }
        }
        self.noise.validate()?;
        self.check_trainable_estimator()?;
        self.algo_spec().validate()?;
        if self.episodes == 0 {
            bail!("episodes = 0: train at least one episode");
        }
        match self.stop {
            StopRule::TrainingMean { window: 0, .. }
            | StopRule::TrainingLength { window: 0, .. }
            | StopRule::Greedy { every: 0, .. }
            | StopRule::Greedy { episodes: 0, .. }
            | StopRule::StepBudget { steps: 0 } => {
                bail!("stop rule {:?} needs positive counts", self.stop)
            }
            _ => {}
        }
        Ok(())
    }

    /// Trajectories train through each trajectory's recorded Pauli errors (the core's adjoint replays them);
    /// amplitude and phase damping are quantum jumps it cannot replay, so training would fail at the first
    /// update. Refused here, before any episode runs; evaluating under them is fine.
    fn check_trainable_estimator(&self) -> Result<()> {
        let pauli = self.noise.model::<f64>()?.is_pauli();
        if !self.model.kind().is_quantum() || pauli || !matches!(self.estimator.0, Estimator::Trajectories { .. }) {
            return Ok(());
        }
        let noise = match self.noise.placement {
            Placement::Hardware => "hardware noise (its idling error is amplitude damping)".to_string(),
            _ => format!("{} noise", self.noise.channel),
        };
        bail!(
            "estimator {} cannot train under {noise}: a trajectory's gradient replays its Pauli errors and \
             damping is a quantum jump; train with exact or shots:S",
            self.estimator
        )
    }

    /// The chosen algorithm with its section's hyperparameters.
    pub fn algo_spec(&self) -> AlgoSpec {
        match self.algo {
            Algo::Dqn => AlgoSpec::Dqn(self.dqn),
            Algo::Reinforce => AlgoSpec::Reinforce(self.reinforce),
            Algo::A2c => AlgoSpec::A2c(self.a2c),
            Algo::Ppo => AlgoSpec::Ppo(self.ppo),
            Algo::C51 => AlgoSpec::C51(self.c51),
        }
    }

    /// Stores an algorithm's hyperparameters in its section and makes it the chosen algorithm.
    pub fn set_algo_spec(&mut self, spec: AlgoSpec) {
        self.algo = spec.algo();
        match spec {
            AlgoSpec::Dqn(c) => self.dqn = c,
            AlgoSpec::Reinforce(c) => self.reinforce = c,
            AlgoSpec::A2c(c) => self.a2c = c,
            AlgoSpec::Ppo(c) => self.ppo = c,
            AlgoSpec::C51(c) => self.c51 = c,
        }
    }

    /// The agent this configuration trains.
    pub fn agent_spec(&self) -> AgentSpec {
        AgentSpec {
            algo: self.algo_spec(),
            model: self.model.clone(),
            inputs: self.env.observation_len(),
            action_space: self.env.action_space(),
            noise: self.noise,
            estimator: self.estimator.0,
            precision: self.precision,
            seed: self.seed,
        }
    }

    /// The training environment, seeded from the run's seed on its own stream.
    pub fn make_env(&self) -> AnyEnv {
        self.env.make(crate::seeds::env_seed(self.seed))
    }

    /// The environment the final evaluation runs on (`eval_env`, else `env`).
    pub fn eval_spec(&self) -> EnvSpec {
        self.eval_env.unwrap_or(self.env)
    }

    /// The evaluation environment, seeded on another stream than training's.
    pub fn make_eval_env(&self) -> AnyEnv {
        self.eval_spec().make(crate::seeds::eval_env_seed(self.seed))
    }
}

/// Folds a multi-line parser message into one line.
pub fn one_line(s: &str) -> String {
    s.split('\n').map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join(" ")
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
        assert_eq!(cfg.algo, Algo::Dqn, "configs without `algo` are DQN's");
        let back = TrainConfig::from_toml(&toml::to_string(&cfg).unwrap()).unwrap();
        assert_eq!(back, cfg);
    }

    #[test]
    fn algo_is_read_and_bad_algos_are_named() {
        let cfg =
            TrainConfig::from_toml("env = \"CartPole-v1\"\nepisodes = 1\nalgo = \"dqn\"\nmodel = { kind = \"mlp\" }")
                .unwrap();
        assert_eq!(cfg.algo_spec(), AlgoSpec::Dqn(DqnConfig::default()));
        let e =
            TrainConfig::from_toml("env = \"CartPole-v1\"\nepisodes = 1\nalgo = \"ppo9\"\nmodel = { kind = \"mlp\" }")
                .unwrap_err();
        assert!(e.0.contains("ppo9") && e.0.contains("dqn"), "{e}");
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

    /// Trajectory training under damping is refused up front with the reason; Pauli noise, exact training
    /// under damping and trajectories for a classical model are not.
    #[test]
    fn trajectories_cannot_train_through_quantum_jumps() {
        let cfg = |noise: &str, estimator: &str, kind: &str| {
            TrainConfig::from_toml(&format!(
                "env = \"CartPole-v1\"\nepisodes = 1\nmodel = {{ kind = \"{kind}\" }}\nnoise = {noise}\nestimator = \"{estimator}\""
            ))
        };
        let e = cfg("{ p = 1.0, placement = \"hardware\" }", "trajectories:100", "vqc").unwrap_err().0;
        assert!(e.starts_with("estimator trajectories:100 cannot train under hardware noise"), "{e}");
        let e = cfg("{ p = 0.01, channel = \"phase-damp\" }", "trajectories:5", "vqc").unwrap_err().0;
        assert!(e.contains("under phase-damp noise") && e.ends_with("train with exact or shots:S"), "{e}");
        cfg("{ p = 1.0, placement = \"hardware\" }", "exact", "vqc").unwrap();
        cfg("{ p = 1.0, placement = \"hardware\" }", "shots:100", "vqc").unwrap();
        cfg("{ p = 0.0, placement = \"hardware\" }", "trajectories:100", "vqc").unwrap();
        cfg("{ p = 0.01, channel = \"bit-flip\", placement = \"per-gate\" }", "trajectories:100", "vqc").unwrap();
        cfg("{ p = 0.01, channel = \"amplitude-damp\" }", "trajectories:100", "mlp").unwrap();
    }
}
