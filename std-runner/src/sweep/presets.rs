//! Named sweeps: `default` (the README's main job), `seed003`, `seed002`, `seed001`, `pg-vs-dqn`,
//! `hardware-noise`, `bias-variance`, `seed003-cartpole-tuned`, and `tiny` for tests.

use super::config::{SweepConfig, Task};
use crate::bail;
use crate::error::Result;
use crate::spec::{ChannelKind, EstimatorSpec, Placement};

/// The sweep presets.
pub const SWEEP_PRESETS: &[(&str, &str)] = &[
    ("default", "FrozenLake-v1, GridWorld-5x5, CartPole-v0; vqc and mlp; p = 0–1 %; 5 seeds (≈ 2 min on 2 cores)"),
    ("seed003", "seed 003's Table 1 and noise study: 4–8-qubit tasks, 20 seeds, v0 → v1 generalisation"),
    (
        "seed002",
        "seed 002's six policy-gradient agents on centred CartPole-v1, 10 seeds; HQC agents at p = 0–1 % with exact and trajectories:100 (cluster-sized: ≈ 40 core-hours, a noisy cell trains 1–6 min exact, 2–3× that sampled; use --shard)",
    ),
    (
        "pg-vs-dqn",
        "REINFORCE, PPO and DQN on the same HQC circuit and noise grid (p = 0–1 %, exact), 10 seeds (≈ 10 core-hours; use --shard)",
    ),
    (
        "hardware-noise",
        "FrozenLake and CartPole-v0 under hardware-like noise (gate errors, idling decay, readout flips) scaled ×0, 0.25, 0.5, 1, 2; exact; 10 seeds (≈ 10 min on 2 cores)",
    ),
    (
        "bias-variance",
        "FrozenLake and CartPole-v0 at p = 0, 0.15, 0.3, 1 % with exact, trajectories:100, shots:1000; 10 seeds (≈ 4 core-hours: use --shard)",
    ),
    (
        "seed001",
        "seed 001's studies on Acrobot-v1 (batch, width/depth, learning rate; quantum 600 episodes, C51 20 000 steps), 10 seeds, and its 8-layer VQC at p = 0–0.5 % (use --shard)",
    ),
    (
        "seed003-cartpole-tuned",
        "seed 003's CartPole rows and noise study (p = 0–1 %) with the tuned presets, its protocol: 20 seeds, 100 greedy episodes on v0 and on v1, solved at 95 % of the maximum length",
    ),
    ("tiny", "seconds-long sweep for tests"),
];

/// The default noise grid of seed 003's study and beyond: 0, 0.05 … 0.3, 0.5, 1 %.
pub const DEFAULT_P: [f64; 9] = [0.0, 0.0005, 0.001, 0.0015, 0.002, 0.0025, 0.003, 0.005, 0.01];

/// The policy-gradient noise grid: noiseless, then 0.05, 0.1, 0.15, 0.3, 0.5 and 1 %.
pub const PG_P: [f64; 7] = [0.0, 0.0005, 0.001, 0.0015, 0.003, 0.005, 0.01];

/// Seed 002's agents: the three HQC agents, then their classical counterparts.
const SEED002_TASKS: [&str; 6] =
    ["seed002-reinforce", "seed002-a2c", "seed002-ppo", "seed002-reinforce-mlp", "seed002-a2c-mlp", "seed002-ppo-mlp"];

fn task(preset: &str) -> Task {
    Task {
        preset: Some(preset.into()),
        config: None,
        episodes: None,
        eval_env: None,
        env: None,
        eval_episodes: None,
        noise: None,
        label: None,
    }
}

/// Seed 001's three studies as inline variants of its presets, each noiseless, plus the 8-layer quantum
/// agent under noise. The thesis's own settings per study: quantum batch sizes at 10 layers, layer counts
/// at batch 32, variational rates at 8 layers and batch 32; classical batch sizes and widths at rate 5e-5,
/// rates at batch 64 and 3 × 256; each point plotted from one run there, 10 seeds here.
fn seed001_tasks() -> Result<Vec<Task>> {
    use crate::agent::AlgoSpec;
    let variant = |label: String, preset: &str, edit: &dyn Fn(&mut crate::config::TrainConfig)| -> Result<Task> {
        let mut c = crate::presets::train_preset(preset)?;
        edit(&mut c);
        Ok(Task { preset: None, config: Some(c), label: Some(label), noise: Some(vec![0.0]), ..task(preset) })
    };
    let vqc = |label: String, batch: usize, layers: usize, lr: f64| {
        variant(label, "seed001-acrobot-vqc", &move |c| {
            c.dqn.batch_size = batch;
            c.dqn.learning_starts = batch;
            c.dqn.adam.learning_rates[1] = lr;
            c.model = crate::model::vqc::VqcSpec { layers, ..Default::default() }.into();
        })
    };
    let c51 = |label: String, batch: usize, width: usize, lr: f64| {
        variant(label, "seed001-acrobot-c51", &move |c| {
            if let AlgoSpec::C51(mut a) = c.algo_spec() {
                a.batch_size = batch;
                a.learning_starts = a.learning_starts.max(batch);
                a.adam.learning_rates = [lr; 4];
                c.set_algo_spec(AlgoSpec::C51(a));
            }
            c.model =
                crate::model::mlp::MlpSpec { hidden: vec![width; 3], activation: decohere_core::Activation::Relu }
                    .into();
        })
    };
    let mut tasks = Vec::new();
    for b in [16, 32, 64] {
        tasks.push(vqc(format!("seed001-vqc-batch{b}"), b, 10, 1e-4)?);
    }
    for l in [6, 14] {
        tasks.push(vqc(format!("seed001-vqc-layers{l}"), 32, l, 1e-4)?);
    }
    for lr in [0.95e-4, 1.02e-4, 1.05e-4] {
        tasks.push(vqc(format!("seed001-vqc-lr{lr:e}"), 32, 8, lr)?);
    }
    for b in [32, 64, 128, 256] {
        tasks.push(c51(format!("seed001-c51-batch{b}"), b, 256, 5e-5)?);
    }
    for w in [32, 64, 128] {
        tasks.push(c51(format!("seed001-c51-width{w}"), 64, w, 5e-5)?);
    }
    for lr in [3e-5, 8e-5, 1e-4] {
        tasks.push(c51(format!("seed001-c51-lr{lr:e}"), 64, 256, lr)?);
    }
    // The thesis's final agents; the 8-layer quantum one (also the layer study's 8 and the rate study's
    // 1e-4) on the sweep's noise grid.
    tasks.push(task("seed001-acrobot-vqc"));
    tasks.push(Task { noise: Some(vec![0.0]), ..task("seed001-acrobot-c51") });
    tasks.push(Task { noise: Some(vec![0.0]), ..task("seed001-acrobot-c51-600") });
    Ok(tasks)
}

/// Evaluate CartPole-v0 agents on v0 itself (the seed-003 presets test generalisation to v1).
fn v0() -> Option<crate::envs::EnvSpec> {
    "CartPole-v0".parse().ok()
}

/// Builds a sweep preset.
pub fn sweep_preset(name: &str) -> Result<SweepConfig> {
    let exact = vec![EstimatorSpec::default()];
    Ok(match name {
        "default" => SweepConfig {
            name: "default".into(),
            noise: DEFAULT_P.to_vec(),
            channel: ChannelKind::Depolarize,
            placements: vec![Placement::PerMoment],
            estimators: exact,
            seeds: (0..5).collect(),
            tasks: vec![
                task("seed003-frozenlake"),
                task("seed003-frozenlake-mlp"),
                task("seed003-gridworld"),
                task("seed003-gridworld-mlp"),
                Task { eval_env: v0(), ..task("seed003-cartpole") },
                Task { eval_env: v0(), ..task("seed003-cartpole-mlp") },
            ],
        },
        "seed003" => {
            // GridWorlds of 4–8 qubits (l = 4, 5, 6, 9, 12); like the seed, noise only on the first three sizes.
            let grid = |l: usize, preset: &str| Task {
                env: format!("GridWorld-{l}x{l}").parse().ok(),
                noise: (l > 6).then(|| vec![0.0]),
                ..task(preset)
            };
            SweepConfig {
                name: "seed003".into(),
                noise: DEFAULT_P.to_vec(),
                channel: ChannelKind::Depolarize,
                placements: vec![Placement::PerMoment],
                estimators: exact,
                seeds: (0..20).collect(),
                tasks: vec![
                    task("seed003-frozenlake"),
                    task("seed003-frozenlake-mlp"),
                    grid(4, "seed003-gridworld"),
                    grid(4, "seed003-gridworld-mlp"),
                    grid(5, "seed003-gridworld"),
                    grid(5, "seed003-gridworld-mlp"),
                    grid(6, "seed003-gridworld"),
                    grid(6, "seed003-gridworld-mlp"),
                    grid(9, "seed003-gridworld"),
                    grid(9, "seed003-gridworld-mlp"),
                    grid(12, "seed003-gridworld"),
                    grid(12, "seed003-gridworld-mlp"),
                    task("seed003-cartpole"),
                    task("seed003-cartpole-mlp"),
                    task("seed003-cartpole-mlp2"),
                ],
            }
        }
        "seed002" => SweepConfig {
            name: "seed002".into(),
            noise: PG_P.to_vec(),
            channel: ChannelKind::Depolarize,
            placements: vec![Placement::PerMoment],
            estimators: ["exact", "trajectories:100"].iter().filter_map(|s| s.parse().ok()).collect(),
            seeds: (0..10).collect(),
            tasks: SEED002_TASKS.iter().map(|t| task(t)).collect(),
        },
        "pg-vs-dqn" => SweepConfig {
            name: "pg-vs-dqn".into(),
            noise: PG_P.to_vec(),
            channel: ChannelKind::Depolarize,
            placements: vec![Placement::PerMoment],
            estimators: exact,
            seeds: (0..10).collect(),
            tasks: vec![task("seed002-reinforce"), task("seed002-ppo"), task("seed002-dqn")],
        },
        "bias-variance" => SweepConfig {
            name: "bias-variance".into(),
            noise: vec![0.0, 0.0015, 0.003, 0.01],
            channel: ChannelKind::Depolarize,
            placements: vec![Placement::PerMoment],
            estimators: ["exact", "trajectories:100", "shots:1000"].iter().filter_map(|s| s.parse().ok()).collect(),
            // Ten seeds, enough to read the FrozenLake rows. A sampled-estimator FrozenLake cell trains up to 12 min
            // on a busy core; the committed run's cell-seconds are in `docs/bias-variance-timings.jsonl` (2.8
            // core-hours for seeds 3-9 on two busy cores): shard it on a small machine.
            seeds: (0..10).collect(),
            tasks: vec![task("seed003-frozenlake"), Task { eval_env: v0(), ..task("seed003-cartpole") }],
        },
        "hardware-noise" => SweepConfig {
            name: "hardware-noise".into(),
            // The factor on every channel of the hardware-like model (×1: Skolik et al.'s defaults).
            noise: vec![0.0, 0.25, 0.5, 1.0, 2.0],
            channel: ChannelKind::Depolarize,
            placements: vec![Placement::Hardware],
            // Exact only: trajectories train through their recorded Pauli errors, and this model's idling
            // error is amplitude damping (quantum jumps), which `TrainConfig::validate` refuses for them.
            estimators: exact,
            seeds: (0..10).collect(),
            tasks: vec![
                task("seed003-frozenlake"),
                task("seed003-frozenlake-mlp"),
                Task { eval_env: v0(), ..task("seed003-cartpole") },
                Task { eval_env: v0(), ..task("seed003-cartpole-mlp") },
            ],
        },
        "seed001" => SweepConfig {
            name: "seed001".into(),
            noise: vec![0.0, 0.0005, 0.001, 0.0015, 0.003, 0.005],
            channel: ChannelKind::Depolarize,
            placements: vec![Placement::PerMoment],
            estimators: exact,
            seeds: (0..10).collect(),
            tasks: seed001_tasks()?,
        },
        "seed003-cartpole-tuned" => {
            // Seed 003's protocol: a cell is solved when its 100 greedy evaluation episodes average 95 % of the
            // maximum length; each agent is evaluated on v0 (where it trained) and on v1 (generalisation), two
            // tasks of the same training (the same seed trains the same agent, the evaluation differs). Its
            // noise study: the tuned quantum agent retrained under each p (the classical ones have no noise).
            let mut tasks = Vec::new();
            for preset in ["seed003-cartpole-tuned", "seed003-cartpole-mlp-tuned", "seed003-cartpole-mlp2-tuned"] {
                tasks.push(Task { label: Some(format!("{preset}-eval-v0")), eval_env: v0(), ..task(preset) });
                tasks.push(task(preset));
            }
            SweepConfig {
                name: "seed003-cartpole-tuned".into(),
                noise: DEFAULT_P.to_vec(),
                channel: ChannelKind::Depolarize,
                placements: vec![Placement::PerMoment],
                estimators: exact,
                seeds: (0..20).collect(),
                tasks,
            }
        }
        "tiny" => SweepConfig {
            name: "tiny".into(),
            noise: vec![0.0, 0.003],
            channel: ChannelKind::Depolarize,
            placements: vec![Placement::PerMoment],
            estimators: exact,
            seeds: vec![0, 1],
            tasks: vec![
                Task { episodes: Some(6), eval_episodes: Some(2), ..task("smoke") },
                Task { episodes: Some(6), eval_episodes: Some(2), ..task("seed003-frozenlake-mlp") },
            ],
        },
        _ => bail!(
            "unknown sweep preset '{name}': allowed are {}",
            SWEEP_PRESETS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate() {
        for (n, _) in SWEEP_PRESETS {
            let s = sweep_preset(n).unwrap();
            s.validate().unwrap();
            // Every preset a sweep runs is one `decohere train --list-presets` shows.
            for t in s.tasks.iter().filter_map(|t| t.preset.as_deref()) {
                assert!(crate::presets::TRAIN_PRESETS.iter().any(|(p, _)| *p == t), "{n}: {t} is not listed");
            }
        }
        let d = super::super::plan::plan(&sweep_preset("default").unwrap()).unwrap();
        // 3 quantum tasks × 9 p × 5 seeds + 3 reference tasks × 5 seeds.
        assert_eq!(d.len(), 3 * 9 * 5 + 3 * 5);
        // 3 HQC agents × 7 p × 2 estimators × 10 seeds + 3 classical agents × 10 seeds.
        assert_eq!(super::super::plan::plan(&sweep_preset("seed002").unwrap()).unwrap().len(), 3 * 7 * 2 * 10 + 3 * 10);
        // 2 VQC agents × 5 scales × 10 seeds + 2 MLP references × 10 seeds, all hardware-placed.
        let hw = super::super::plan::plan(&sweep_preset("hardware-noise").unwrap()).unwrap();
        assert_eq!(hw.len(), 2 * 5 * 10 + 2 * 10);
        assert!(hw.iter().filter(|c| c.key.model.is_quantum()).all(|c| c.key.placement == Placement::Hardware));
        // The tuned VQC × 9 p × 20 seeds and the two tuned MLPs × 20 seeds, each evaluated on v0 and on v1.
        let tuned = super::super::plan::plan(&sweep_preset("seed003-cartpole-tuned").unwrap()).unwrap();
        assert_eq!(tuned.len(), 2 * (9 * 20 + 2 * 20));
    }

    /// The sweep files the README cites (std-runner/sweeps/) parse, and expand to the cells they say.
    #[test]
    fn committed_sweep_files_validate() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps");
        let mut seen = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let c = SweepConfig::from_toml(&std::fs::read_to_string(&path).unwrap())
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_eq!(Some(c.name.as_str()), path.file_stem().and_then(|s| s.to_str()), "{}", path.display());
            let cells = super::super::plan::plan(&c).unwrap().len();
            match c.name.as_str() {
                "seed002-noiseless" => assert_eq!(cells, 6 * 10),
                "pg-vs-dqn-small" => assert_eq!(cells, 3 * 3 * 3),
                other => panic!("{other}: say here how many cells it has"),
            }
            seen += 1;
        }
        assert_eq!(seen, 2);
    }
}
