//! decohere-core on a Cortex-M4F (QEMU's mps2-an386), the policy-gradient firmware: a softmax-PQC policy
//! (2 qubits, 3 layers) learns the four-state chain with REINFORCE on the device, noiseless (exact
//! statevector) and under per-moment `depolarize(0.0015)` (exact density matrix), each run until its greedy
//! walk takes the shortest path. No replay memory: the rollout holds one batch of 10 episodes. Printed one
//! fact per line for `tests/tests/embedded_host.rs` to recompute bit for bit:
//!
//! ```text
//! SIZE policy=<bytes> agent=<bytes>
//! LEARN run=<clean|noisy> p=<p·10⁶> seed=<seed> walk=<steps|0>      a fresh agent; its greedy walk before training
//! EP run=<r> n=<episode> return=<r> steps=<k> updates=<u> loss=<mean> walk=<steps|0>
//! RIGHT run=<r> s=<position> <probability>                 the learned π(right | position)
//! SOLVED run=<r> episodes=<n|0> steps=<total> count=<n> unit=<instructions|cycles>
//!                                                          0 episodes: not solved; count: what building and
//!                                                          training took, under `-icount shift=0`
//! P run=<r> i=<index> <value>                              the learned parameters [λ, θ, w]
//! STACK part=<a> peak=<bytes>, STACK peak=<bytes> painted=<bytes> ram=<bytes> budget=<bytes>, RESULT ok|fail
//! ```

#![no_std]
#![no_main]

use decohere_embedded_cortex_m::chain::{self, Policy};
use decohere_embedded_cortex_m::report::F;
use decohere_embedded_cortex_m::{clock, say, stack};

decohere_embedded_cortex_m::firmware!(run);

fn run() -> decohere_core::Result<bool> {
    say!("SIZE policy={} agent={}", core::mem::size_of::<Policy>(), core::mem::size_of::<chain::Agent>());
    let mut ok = true;
    for (run, p) in RUNS.iter().zip(chain::TRAIN_NOISE) {
        ok &= learn(run, p)?;
    }
    stack::phase_done("learn");
    Ok(ok)
}

/// The `run=` names, one per [`chain::TRAIN_NOISE`] level.
const RUNS: [&str; 2] = ["clean", "noisy"];

/// A fresh policy and agent under per-moment `depolarize(p)`, trained until the greedy walk is the shortest.
#[inline(never)]
fn learn(run: &str, p: f64) -> decohere_core::Result<bool> {
    let t0 = clock::now();
    // Built in place inside their Results and borrowed, never moved (a move copies through the stack).
    let mut policy = chain::policy(p);
    let policy = policy.as_mut().map_err(|e| *e)?;
    let mut built = chain::agent(policy);
    let agent = built.as_mut().map_err(|e| *e)?;
    let before = chain::greedy_steps(agent)?;
    say!("LEARN run={} p={} seed={} walk={}", run, (p * 1e6) as u32, chain::TRAIN_SEED, before.unwrap_or(0));
    let solved = chain::train(agent, |n, s, walk| {
        say!(
            "EP run={} n={} return={} steps={} updates={} loss={} walk={}",
            run,
            n,
            F(s.episode_return as f32),
            s.steps,
            s.updates,
            F(s.mean_loss as f32),
            walk
        );
    })?;
    for (s, pi) in chain::right_probabilities(agent)?.iter().enumerate() {
        say!("RIGHT run={} s={} {}", run, s, F(*pi));
    }
    let count = clock::since(t0);
    say!(
        "SOLVED run={} episodes={} steps={} count={} unit={}",
        run,
        solved.unwrap_or(0),
        agent.steps(),
        count,
        clock::UNIT
    );
    for (i, x) in agent.params().iter().enumerate() {
        say!("P run={} i={} {}", run, i, F(*x));
    }
    Ok(solved.is_some())
}
