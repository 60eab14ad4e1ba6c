//! Why the Cortex-M firmwares train from the seeds they do: for seeds 0–9, after how many episodes (and
//! updates) each on-device scenario is solved, noiseless and under per-moment `depolarize(0.0015)`, computed
//! on the host with the firmware's own code (`tests/embedded-cortex-m/src/scenario.rs` and `chain.rs`, the
//! same f32 reference engines). The firmware's seed reproduces its row bit for bit on the target, so this is
//! also what QEMU prints for it (`tests/tests/embedded_host.rs` checks that).
//!
//! `cargo run -p decohere-tests --release --example embedded_seeds` (a few minutes: the noisy DQN runs take
//! most of it).

#[allow(dead_code)]
#[path = "../embedded-cortex-m/src/chain.rs"]
mod chain;
#[allow(dead_code)]
#[path = "../embedded-cortex-m/src/scenario.rs"]
mod scenario;

use decohere_core::NoiseModel;

/// "solved after E episodes (S steps, U updates)" or "not solved within N episodes".
fn outcome(solved: Option<u64>, steps: u64, updates: u64, cap: u64) -> String {
    match solved {
        Some(e) => format!("{e:>4} episodes ({steps:>5} steps, {updates:>4} updates)"),
        None => format!("not solved within {cap} episodes ({steps} steps, {updates} updates)"),
    }
}

fn main() -> decohere_core::Result<()> {
    println!("DQN on FrozenLake-v1 (firmware seed {}), until the greedy walk reaches the goal:", scenario::TRAIN_SEED);
    for seed in 0..10 {
        for p in scenario::TRAIN_NOISE {
            let mut model = Box::new(scenario::model::<f32>(NoiseModel::Noiseless)?);
            let mut agent = Box::new(scenario::seeded_agent(&mut model, p, seed)?);
            let mut updates = 0;
            let solved = scenario::train(&mut agent, |_, stats, _, _| updates += stats.updates as u64)?;
            let text = outcome(solved, agent.steps(), updates, scenario::MAX_TRAIN_EPISODES);
            println!("  seed {seed}  p = {p:<6}  {text}");
        }
    }
    println!("REINFORCE on the chain (firmware seed {}), until the greedy walk takes 3 steps:", chain::TRAIN_SEED);
    for seed in 0..10 {
        for p in chain::TRAIN_NOISE {
            let mut policy = Box::new(chain::policy::<f32>(p)?);
            let mut agent = Box::new(chain::seeded_agent(&mut policy, seed)?);
            let (mut steps, mut updates) = (0, 0);
            let solved = chain::train(&mut agent, |_, stats, _| {
                steps += stats.steps as u64;
                updates += stats.updates as u64;
            })?;
            let text = outcome(solved, steps, updates, chain::MAX_TRAIN_EPISODES);
            println!("  seed {seed}  p = {p:<6}  {text}");
        }
    }
    Ok(())
}
