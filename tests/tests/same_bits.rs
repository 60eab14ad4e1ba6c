//! The same seed gives the same bits on every platform.
//!
//! Short training runs of the presets a study uses — noisy VQC deep-Q on FrozenLake, VQC and MLP deep-Q on
//! CartPole, a softmax-PQC PPO agent, the Gaussian PPO agent on Pendulum, in f64 and f32, and noisy FrozenLake
//! trained on 100 trajectories (TensorFlow Quantum's estimator) — and a hash of each
//! one's final parameters and learning curve, compared with the committed value. The committed values were
//! computed on x86-64 Linux; CI runs this test there and on aarch64 under qemu-user (`.ci/run`), so it fails
//! if any maths a result depends on came from the platform (its C library's sin/cos/tanh, FMA contraction,
//! LLVM's per-target `powi`) rather than from the libm crate through `decohere_core::Real`. The Cortex-M
//! demo checks the same for its f32 DQN run bit for bit (`embedded_host.rs`).
//!
//! A change that is meant to change training results changes these hashes: run
//! `cargo test -p decohere-tests --test same_bits -- --nocapture`, check the new values are the only
//! difference, and commit them with the change that explains them.

use decohere::agent::{build, with_agent_stack};
use decohere::config::TrainConfig;
use decohere::presets::train_preset;
use decohere::spec::{NoiseSpec, Precision};
use decohere::train::train;

/// FNV-1a over 64-bit words: small, specified, the same on every platform and Rust release (std's
/// `DefaultHasher` promises none of that).
fn fnv1a(words: impl IntoIterator<Item = u64>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for w in words {
        for b in w.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// Trains `preset` for `episodes` episodes (no early stop) at depolarizing `p` per moment with `estimator`
/// and returns the hash of its final parameters and every episode's return and mean loss.
fn run(preset: &str, episodes: usize, p: f64, precision: Precision, estimator: &str) -> u64 {
    let mut cfg: TrainConfig = train_preset(preset).unwrap();
    cfg.episodes = episodes;
    cfg.eval_episodes = 1;
    cfg.stop = decohere::config::StopRule::Never;
    cfg.noise = NoiseSpec { p, ..NoiseSpec::NONE };
    cfg.precision = precision;
    cfg.estimator = estimator.parse().unwrap();
    cfg.seed = 7;
    with_agent_stack(move || {
        let mut agent = build(&cfg.agent_spec()).unwrap();
        let outcome = train(&mut *agent, &cfg, &mut |_, _| Ok(())).unwrap();
        let params = agent.params();
        let curve = outcome.curve.iter().flat_map(|r| [r.episode_return.to_bits(), r.mean_loss.to_bits()]);
        fnv1a(params.iter().map(|x| x.to_bits()).chain(curve))
    })
}

/// Each run and its committed hash.
const EXPECTED: [(&str, usize, f64, Precision, &str, u64); 8] = [
    ("seed003-frozenlake", 30, 0.0015, Precision::F64, "exact", 0x1b051689a2bc2263),
    ("seed003-frozenlake", 30, 0.0015, Precision::F32, "exact", 0x138b85114f5168ef),
    ("seed003-frozenlake", 30, 0.0015, Precision::F64, "trajectories:100", 0x9b768f6eb7f052b0),
    ("seed003-cartpole", 12, 0.0, Precision::F64, "exact", 0x9375b1f34a7327ad),
    ("seed003-cartpole-mlp", 40, 0.0, Precision::F64, "exact", 0x6ddd2ffb47cf9209),
    ("seed003-cartpole-mlp", 40, 0.0, Precision::F32, "exact", 0xb0dac0f7c2be1b3e),
    ("seed002-ppo", 8, 0.0, Precision::F64, "exact", 0x9598a17567c62883),
    ("pendulum-ppo", 3, 0.0, Precision::F64, "exact", 0x6a669660cf17c0bd),
];

#[test]
fn training_gives_the_committed_bits() {
    let mut wrong = Vec::new();
    for (preset, episodes, p, precision, estimator, want) in EXPECTED {
        let got = run(preset, episodes, p, precision, estimator);
        println!("(\"{preset}\", {episodes}, {p:?}, Precision::{precision:?}, \"{estimator}\", {got:#018x}),");
        if got != want {
            wrong.push(format!(
                "{preset} ({episodes} episodes, p = {p}, {precision:?}, {estimator}): {got:#018x}, committed {want:#018x}"
            ));
        }
    }
    assert!(
        wrong.is_empty(),
        "training gave other bits than committed on {}:\n{}",
        std::env::consts::ARCH,
        wrong.join("\n")
    );
}

/// The hash sees every bit: one flipped parameter bit changes it.
#[test]
fn the_hash_sees_one_bit() {
    let a = [1.0_f64, 2.0, 3.0].map(f64::to_bits);
    let mut b = a;
    b[1] ^= 1;
    assert_ne!(fnv1a(a), fnv1a(b));
    assert_eq!(fnv1a(a), fnv1a(a));
}
