//! Named training configurations that reproduce the references. Every hyperparameter not set here is the
//! TFQ tutorial's default ([`DqnConfig::TFQ`]).

use crate::agent::{Algo, AlgoSpec};
use crate::bail;
use crate::config::{StopRule, TrainConfig};
use crate::envs::EnvSpec;
use crate::error::Result;
use crate::model::hqc::HqcSpec;
use crate::model::mlp::MlpSpec;
use crate::model::softmax_pqc::SoftmaxPqcSpec;
use crate::model::vqc::VqcSpec;
use crate::model::ModelSpec;
use crate::spec::{EstimatorSpec, NoiseSpec, Precision};
use decohere_core::{
    A2cConfig, Activation, C51Config, DqnConfig, Exploration, PpoConfig, ReinforceConfig, TargetUpdate,
};

/// The training presets and what each reproduces.
pub const TRAIN_PRESETS: &[(&str, &str)] = &[
    ("tfq-tutorial", "TFQ tutorial: CartPole-v1, 4-qubit 5-layer VQC, stop when the last 10 returns average 500"),
    ("skolik-cartpole", "Skolik et al.: CartPole-v0, stop when the last 100 returns average 195"),
    ("seed003-frozenlake", "seed 003: FrozenLake-v1 (non-slippery), 4-qubit VQC, 96 parameters"),
    ("seed003-gridworld", "seed 003: GridWorld-5x5, 5-qubit VQC, 119 parameters"),
    ("seed003-cartpole", "seed 003: CartPole-v0 VQC (94 parameters), evaluated on CartPole-v1"),
    ("seed003-frozenlake-mlp", "seed 003's constrained baseline on FrozenLake: 13 hidden units, 121 parameters"),
    ("seed003-gridworld-mlp", "seed 003's constrained baseline on GridWorld-5x5: 13 hidden units, 134 parameters"),
    ("seed003-cartpole-mlp", "seed 003's constrained baseline on CartPole-v0: 13 hidden units, 93 parameters"),
    ("seed003-cartpole-mlp2", "seed 003's two-layer baseline on CartPole-v0: hidden (9, 4), 95 parameters"),
    (
        "seed003-cartpole-tuned",
        "seed003-cartpole with its Optuna search's best hyperparameters (docs/seed003-cartpole-tuning/); 1 000 episodes, no early stop",
    ),
    ("seed003-cartpole-mlp-tuned", "seed003-cartpole-mlp with its Optuna search's best hyperparameters"),
    ("seed003-cartpole-mlp2-tuned", "seed003-cartpole-mlp2 with its Optuna search's best hyperparameters"),
    (
        "tfq-reinforce",
        "TFQ REINFORCE tutorial: CartPole-v1, softmax-PQC (Jerbi et al.), stop when the last 10 returns average 500",
    ),
    (
        "seed002-reinforce",
        "seed 002: REINFORCE, the 7-layer HQC with a dense softmax head (164 parameters), centred CartPole-v1",
    ),
    ("seed002-a2c", "seed 002: A2C, the HQC with policy and value heads (169 parameters)"),
    ("seed002-ppo", "seed 002: PPO, the A2C HQC, 3 epochs over each episode"),
    (
        "seed002-reinforce-mlp",
        "seed 002: REINFORCE, 4-12-2 tanh MLP (86 parameters), CartPole-v1 with the centred reward",
    ),
    ("seed002-a2c-mlp", "seed 002: A2C, 4-12 tanh MLP with policy and value heads (99 parameters; the paper says 89)"),
    ("seed002-ppo-mlp", "seed 002: PPO, the A2C network, 5 epochs over each episode"),
    (
        "seed002-dqn",
        "DQN on seed 002's HQC (linear Q head, 164 parameters), centred CartPole-v1: the pg-vs-dqn sweep's third agent",
    ),
    (
        "pendulum-ppo",
        "continuous PPO (Gaussian policy) on Pendulum-v1: seed 004's network (one hidden layer of 128) and settings",
    ),
    (
        "seed001-acrobot-vqc",
        "seed 001: Acrobot-v1, 6-qubit 8-layer VQC deep-Q agent (213 parameters), batch 32, θ rate 1e-4, 600 episodes",
    ),
    ("seed001-acrobot-vqc-long", "seed 001's quantum agent for the 20 000 episodes the thesis could not afford"),
    (
        "seed001-acrobot-c51",
        "seed 001: C51 (TF-Agents), MLP 3 × 256, batch 64, lr 1e-5, 20 000 iterations of one step and one update",
    ),
    (
        "seed001-acrobot-c51-600",
        "seed 001's 600-\"episode\" classical variant: C51, MLP 3 × 600, batch 1 000, 600 iterations",
    ),
    ("smoke", "a few seconds of FrozenLake-v1 for tests"),
];

fn env(name: &str) -> EnvSpec {
    name.parse().unwrap_or_else(|e| panic!("preset environment {name}: {e}"))
}

/// The DQN settings of seed 003's discrete tasks: the tutorial's loop with faster exploration decay and an
/// update every step (short episodes give few steps), tuned here on FrozenLake-v1 and GridWorld-5x5.
pub fn discrete_dqn() -> DqnConfig {
    let mut d = DqnConfig::TFQ;
    d.gamma = 0.9;
    d.train_every = 1;
    d.target = TargetUpdate::Hard { every: 10 };
    d.exploration = Exploration::Multiplicative { start: 1.0, floor: 0.01, decay: 0.98 };
    d.adam.learning_rates = [0.05, 0.05, 0.1, 0.01];
    d
}

/// The MLP baseline's learning rate on the same loop.
pub fn discrete_dqn_mlp() -> DqnConfig {
    let mut d = discrete_dqn();
    d.adam.learning_rates = [0.003; 4];
    d
}

/// A preset whose hyperparameters are the best trial of an Optuna search (`python -m decohere.tune`),
/// committed as the search's `--out` file: its `config` is the whole configuration that trial trained, so
/// the preset is read from it rather than copied by hand. Each trial trained the preset's full budget with
/// no stop rule and was scored by its greedy return on CartPole-v0, so the preset trains the same way (and
/// is evaluated on CartPole-v1, as the untuned preset is).
fn tuned(name: &str) -> Result<TrainConfig> {
    let text = match name {
        "seed003-cartpole-tuned" => include_str!("../docs/seed003-cartpole-tuning/seed003-cartpole.json"),
        "seed003-cartpole-mlp-tuned" => include_str!("../docs/seed003-cartpole-tuning/seed003-cartpole-mlp.json"),
        _ => include_str!("../docs/seed003-cartpole-tuning/seed003-cartpole-mlp2.json"),
    };
    let bad = |e: serde_json::Error| crate::error::CliError(format!("preset {name}: its tuning file: {e}"));
    let file: serde_json::Value = serde_json::from_str(text).map_err(bad)?;
    let mut c: TrainConfig = serde_json::from_value(file["config"].clone()).map_err(bad)?;
    c.stop = StopRule::Never;
    c.seed = 0;
    Ok(c)
}

/// Builds a preset by name.
pub fn train_preset(name: &str) -> Result<TrainConfig> {
    let base = |env_name: &str, model: ModelSpec, dqn: DqnConfig, episodes: usize, stop: StopRule| TrainConfig {
        env: env(env_name),
        eval_env: None,
        algo: Algo::Dqn,
        model,
        noise: NoiseSpec::NONE,
        estimator: EstimatorSpec::default(),
        precision: Precision::F64,
        dqn,
        reinforce: ReinforceConfig::default(),
        a2c: A2cConfig::default(),
        ppo: PpoConfig::default(),
        c51: C51Config::default(),
        episodes,
        seed: 0,
        stop,
        eval_episodes: 100,
    };
    let mlp2: ModelSpec = MlpSpec { hidden: vec![9, 4], activation: Activation::Tanh }.into();
    let greedy = StopRule::Greedy { every: 5, episodes: 1 };
    let cartpole_stop = StopRule::Greedy { every: 10, episodes: 10 };
    Ok(match name {
        "tfq-tutorial" => base(
            "CartPole-v1",
            ModelSpec::vqc(),
            DqnConfig::TFQ,
            2000,
            StopRule::TrainingMean { window: 10, at_least: 500.0 },
        ),
        "skolik-cartpole" => base(
            "CartPole-v0",
            ModelSpec::vqc(),
            DqnConfig::TFQ,
            3000,
            StopRule::TrainingMean { window: 100, at_least: 195.0 },
        ),
        "seed003-frozenlake" => base("FrozenLake-v1", ModelSpec::vqc(), discrete_dqn(), 300, greedy),
        "seed003-gridworld" => base("GridWorld-5x5", ModelSpec::vqc(), discrete_dqn(), 300, greedy),
        "seed003-cartpole" => {
            let mut c = base("CartPole-v0", ModelSpec::vqc(), DqnConfig::TFQ, 1000, cartpole_stop);
            c.eval_env = Some(env("CartPole-v1"));
            c
        }
        "seed003-cartpole-tuned" | "seed003-cartpole-mlp-tuned" | "seed003-cartpole-mlp2-tuned" => tuned(name)?,
        "seed003-frozenlake-mlp" => base("FrozenLake-v1", ModelSpec::mlp(), discrete_dqn_mlp(), 300, greedy),
        "seed003-gridworld-mlp" => base("GridWorld-5x5", ModelSpec::mlp(), discrete_dqn_mlp(), 300, greedy),
        "seed003-cartpole-mlp" | "seed003-cartpole-mlp2" => {
            let model = if name.ends_with("mlp2") { mlp2 } else { ModelSpec::mlp() };
            let mut d = DqnConfig::TFQ;
            d.adam.learning_rates = [0.001; 4];
            let mut c = base("CartPole-v0", model, d, 1000, cartpole_stop);
            c.eval_env = Some(env("CartPole-v1"));
            c
        }
        "tfq-reinforce" => {
            let model = SoftmaxPqcSpec {
                bounds: decohere_core::model::scaled_input::CARTPOLE_BOUNDS.to_vec(),
                ..SoftmaxPqcSpec::default()
            };
            let stop = StopRule::TrainingMean { window: 10, at_least: 500.0 };
            let mut c = base("CartPole-v1", model.into(), DqnConfig::TFQ, 2000, stop);
            c.set_algo_spec(AlgoSpec::Reinforce(ReinforceConfig::TFQ));
            c
        }
        "seed002-reinforce"
        | "seed002-a2c"
        | "seed002-ppo"
        | "seed002-reinforce-mlp"
        | "seed002-a2c-mlp"
        | "seed002-ppo-mlp" => {
            // Seed 002's solve rule: the last 100 training episodes average more than 475 steps.
            let stop = StopRule::TrainingLength { window: 100, above: 475.0 };
            let classical = name.ends_with("-mlp");
            let model: ModelSpec = if classical {
                MlpSpec { hidden: vec![12], activation: Activation::Tanh }.into()
            } else {
                HqcSpec::default().into()
            };
            let mut c = base("CartPole-v1:centre-reward", model, DqnConfig::TFQ, 2000, stop);
            let algo = match (name.trim_end_matches("-mlp"), classical) {
                ("seed002-reinforce", true) => AlgoSpec::Reinforce(ReinforceConfig::SEED002_CLASSICAL),
                ("seed002-reinforce", false) => AlgoSpec::Reinforce(ReinforceConfig::SEED002_QUANTUM),
                ("seed002-a2c", true) => AlgoSpec::A2c(A2cConfig::SEED002_CLASSICAL),
                ("seed002-a2c", false) => AlgoSpec::A2c(A2cConfig::SEED002_QUANTUM),
                (_, true) => AlgoSpec::Ppo(PpoConfig::SEED002_CLASSICAL),
                (_, false) => AlgoSpec::Ppo(PpoConfig::SEED002_QUANTUM),
            };
            c.set_algo_spec(algo);
            c
        }
        "seed002-dqn" => {
            // The TFQ tutorial's DQN loop on seed 002's circuit and task: circuit parameters (λ, φ, θ) at the
            // tutorial's 0.001, the dense Q head at its output-weight rate 0.1.
            let mut d = DqnConfig::TFQ;
            d.adam.learning_rates = [0.001, 0.001, 0.001, 0.1];
            let stop = StopRule::TrainingLength { window: 100, above: 475.0 };
            base("CartPole-v1:centre-reward", HqcSpec::default().into(), d, 2000, stop)
        }
        "pendulum-ppo" => {
            // Seed 004's continuous PPO (lr 0.001, γ 0.9, ε 0.2, GAE λ 0.95; actor and critic MLPs of one
            // 128-unit hidden layer) on CleanRL's loop; here actor and critic share the hidden layer.
            let model: ModelSpec = MlpSpec { hidden: vec![128], activation: Activation::Tanh }.into();
            let stop = StopRule::TrainingMean { window: 100, at_least: -200.0 };
            let mut c = base("Pendulum-v1", model, DqnConfig::TFQ, 2000, stop);
            c.set_algo_spec(AlgoSpec::Ppo(PpoConfig::SEED004_CONTINUOUS));
            c
        }
        "seed001-acrobot-vqc" | "seed001-acrobot-vqc-long" => {
            // The TFQ tutorial's deep-Q loop and circuit as seed 001 ran them on Acrobot-v1: one qubit per
            // observation value (cos θ1, sin θ1, cos θ2, sin θ2, θ̇1, θ̇2), each encoded as rx(tanh(λ·s)) (the
            // tutorial's trainable scaling; the velocities, up to ±4π and ±9π, are left to λ rather than
            // rescaled by hand), Q-values w_a·⟨Z0Z1⟩, ⟨Z2Z3⟩, ⟨Z4Z5⟩, 8 layers. Batch 32; the variational rate
            // 1e-4, the input and output rates the tutorial's 0.001 and 0.1.
            let mut d = DqnConfig::TFQ;
            d.batch_size = 32;
            d.learning_starts = 32;
            d.adam.learning_rates = [0.001, 1e-4, 0.1, 0.001];
            let episodes = if name.ends_with("-long") { 20_000 } else { 600 };
            let model = VqcSpec { layers: 8, ..VqcSpec::default() }.into();
            base("Acrobot-v1", model, d, episodes, StopRule::Never)
        }
        "seed001-acrobot-c51" | "seed001-acrobot-c51-600" => {
            // TF-Agents' CategoricalDqnAgent as seed 001 configured it: 51 atoms on [−500, 0], ReLU layers.
            // Seed 001's "episodes" on this side are its loop's iterations (its log prints `Episode = {step}`
            // with step = train_step_counter): one collect step and one update each, after an initial collect
            // (1 000 steps here). So the budget is in steps: 1 000 + 20 000, and 1 000 + 600 for the
            // 600-"episode" variant, whose batch of 1 000 made up for its 600 updates.
            let short = name.ends_with("-600");
            let (width, batch, iterations) = if short { (600, 1000, 600) } else { (256, 64, 20_000) };
            let model: ModelSpec = MlpSpec { hidden: vec![width; 3], activation: Activation::Relu }.into();
            let mut c51 = C51Config::SEED001;
            c51.batch_size = batch;
            let stop = StopRule::StepBudget { steps: (c51.learning_starts + iterations) as u64 };
            let mut c = base("Acrobot-v1", model, DqnConfig::TFQ, 20_000, stop);
            c.set_algo_spec(AlgoSpec::C51(c51));
            c
        }
        "smoke" => {
            let mut c = base("FrozenLake-v1", ModelSpec::vqc(), discrete_dqn(), 20, StopRule::Never);
            c.model = VqcSpec { layers: 2, ..VqcSpec::default() }.into();
            c.eval_episodes = 5;
            c
        }
        _ => bail!(
            "unknown preset '{name}': allowed are {}",
            TRAIN_PRESETS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_is_valid() {
        for (name, _) in TRAIN_PRESETS {
            train_preset(name).unwrap().validate().unwrap();
        }
        let e = train_preset("nope").unwrap_err();
        assert!(e.0.contains("unknown preset 'nope'") && e.0.contains("tfq-tutorial"), "{e}");
    }

    /// A step budget ends training at the episode where the steps run out, and says nothing about solving.
    #[test]
    fn a_step_budget_stops_at_its_steps() {
        crate::agent::with_agent_stack(|| {
            let mut c = train_preset("seed001-acrobot-c51").unwrap();
            c.model = MlpSpec { hidden: vec![8], activation: Activation::Relu }.into();
            c.stop = StopRule::StepBudget { steps: 600 };
            c.eval_episodes = 1;
            let mut agent = crate::agent::build(&c.agent_spec()).unwrap();
            let out = crate::train::train(&mut *agent, &c, &mut |_, _| Ok(())).unwrap();
            let steps: usize = out.curve.iter().map(|r| r.steps).sum();
            let last = out.curve.last().unwrap().steps;
            assert!(steps >= 600 && steps - last < 600, "{steps} steps, the last episode {last}");
            assert_eq!(out.episodes_to_solve, None);
        });
    }

    /// The file `docs/seed001/run.sh` trains from is the preset.
    #[test]
    fn the_seed001_c51_file_is_the_preset() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/seed001/seed001-acrobot-c51.toml");
        let file = TrainConfig::from_toml(&std::fs::read_to_string(path).unwrap()).unwrap();
        assert_eq!(file, train_preset("seed001-acrobot-c51").unwrap());
    }

    /// A tuned preset is its untuned preset with the best trial's hyperparameters (only DQN settings differ)
    /// and no stop rule, and its file is the search the README describes: trained on CartPole-v0, 1 000
    /// episodes, 3 tuning seeds, scored on 100 greedy episodes.
    #[test]
    fn tuned_presets_are_their_search_results() {
        for base in ["seed003-cartpole", "seed003-cartpole-mlp", "seed003-cartpole-mlp2"] {
            let path = format!("{}/docs/seed003-cartpole-tuning/{base}.json", env!("CARGO_MANIFEST_DIR"));
            let file: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
            let settings = &file["settings"];
            assert_eq!(settings["preset"], base, "{path}");
            assert_eq!(settings["env"], "decohere/CartPole-v0", "{path}");
            assert_eq!((settings["episodes"].as_u64(), settings["seeds"].as_u64()), (Some(1000), Some(3)), "{path}");
            assert_eq!(settings["eval_episodes"].as_u64(), Some(100), "{path}");
            let untuned = train_preset(base).unwrap();
            let tuned = train_preset(&format!("{base}-tuned")).unwrap();
            tuned.validate().unwrap();
            assert_eq!(tuned.stop, StopRule::Never);
            assert_eq!(TrainConfig { dqn: untuned.dqn, stop: untuned.stop, ..tuned.clone() }, untuned, "{base}");
            let params = &file["best"]["params"];
            assert_eq!(Some(tuned.dqn.gamma), params["gamma"].as_f64(), "{base}");
            assert_eq!(Some(tuned.dqn.batch_size as u64), params["batch_size"].as_u64(), "{base}");
            assert_eq!(Some(tuned.dqn.double_dqn), params["double_dqn"].as_bool(), "{base}");
        }
    }
}
