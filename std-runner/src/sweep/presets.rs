//! Named sweeps: `default` (the README's main job), `seed003`, `bias-variance`, and `tiny` for tests.

use super::config::{SweepConfig, Task};
use crate::bail;
use crate::error::Result;
use crate::spec::{ChannelKind, EstimatorSpec, Placement};

/// The sweep presets.
pub const SWEEP_PRESETS: &[(&str, &str)] = &[
    ("default", "FrozenLake-v1, GridWorld-5x5, CartPole-v0; vqc and mlp; p = 0–1 %; 5 seeds (≈ 15 min on 2 cores)"),
    ("seed003", "seed 003's Table 1 and noise study: 4–8-qubit tasks, 20 seeds, v0 → v1 generalisation"),
    (
        "bias-variance",
        "FrozenLake and CartPole-v0 at p = 0, 0.15, 0.3, 1 % with exact, trajectories:100, shots:1000; 3 seeds",
    ),
    ("tiny", "seconds-long sweep for tests"),
];

/// The default noise grid of seed 003's study and beyond: 0, 0.05 … 0.3, 0.5, 1 %.
pub const DEFAULT_P: [f64; 9] = [0.0, 0.0005, 0.001, 0.0015, 0.002, 0.0025, 0.003, 0.005, 0.01];

fn task(preset: &str) -> Task {
    Task {
        preset: Some(preset.into()),
        config: None,
        episodes: None,
        eval_env: None,
        env: None,
        eval_episodes: None,
        noise: None,
    }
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
        "bias-variance" => SweepConfig {
            name: "bias-variance".into(),
            noise: vec![0.0, 0.0015, 0.003, 0.01],
            channel: ChannelKind::Depolarize,
            placements: vec![Placement::PerMoment],
            estimators: ["exact", "trajectories:100", "shots:1000"].iter().filter_map(|s| s.parse().ok()).collect(),
            // Three seeds: a sampled-estimator cell trains 3–6 min on one core (an update is 20–40 ms against
            // 0.3 ms exact), so 5 seeds would be ≈ 5 core-hours.
            seeds: (0..3).collect(),
            tasks: vec![task("seed003-frozenlake"), Task { eval_env: v0(), ..task("seed003-cartpole") }],
        },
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
            sweep_preset(n).unwrap().validate().unwrap();
        }
        let d = super::super::plan::plan(&sweep_preset("default").unwrap()).unwrap();
        // 3 quantum tasks × 9 p × 5 seeds + 3 reference tasks × 5 seeds.
        assert_eq!(d.len(), 3 * 9 * 5 + 3 * 5);
    }
}
