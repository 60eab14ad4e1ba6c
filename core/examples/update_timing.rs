//! Minimum and median time of the noiseless DQN update (and of one forward pass) on the benchmark's agent:
//! 41 batches of 100 updates each, so that a noisy machine's slow batches can be told apart from the code's
//! cost. Ends with a hash of the trained parameters, to compare builds (`RUSTFLAGS`, lane counts) bit for bit.
//!
//! `cargo run --release -p decohere-core --example update_timing`

use decohere_core::fast::statevector::{FastStateTape, StateProgram};
use decohere_core::sim::rng::{seeded, uniform};
use decohere_core::{Dqn, DqnConfig, Encoding, Estimator, Model, NoiseModel, PauliString, Real, Reupload, Vqc};
use std::hint::black_box;
use std::time::Instant;

const SHAPE: Reupload = Reupload { qubits: 4, layers: 5, encoding: Encoding::Tanh };

/// (minimum, median) over `reps` batches of `inner` calls, in µs per call.
fn stats(reps: usize, inner: usize, mut f: impl FnMut()) -> (f64, f64) {
    (0..inner).for_each(|_| f());
    let mut v: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            (0..inner).for_each(|_| f());
            t.elapsed().as_secs_f64() * 1e6 / inner as f64
        })
        .collect();
    v.sort_by(f64::total_cmp);
    (v[0], v[reps / 2])
}

fn run<T: Real>(name: &str) -> Result<(), decohere_core::Error> {
    let obs = [PauliString::parse("Z0Z1")?, PauliString::parse("Z2Z3")?];
    let mut rng = seeded(2024);
    let circuit = SHAPE.build::<T, 128>()?;
    let params: Vec<T> = (0..SHAPE.param_len()).map(|_| uniform(&mut rng, -3.0, 3.0)).collect();
    let inputs: [T; 4] = core::array::from_fn(|_| uniform(&mut rng, -2.0, 2.0));
    let mut prog = Box::new(StateProgram::<T, 128>::compile(&circuit, &params)?);
    let mut tape = Box::new(FastStateTape::<T, 16, 48>::new());
    let mut e = [T::zero(); 2];
    let (mn, md) = stats(41, 2000, || {
        prog.bind(&circuit, &params, &inputs).and_then(|()| tape.forward(&prog, &obs, &mut e)).unwrap_or(());
        black_box(e);
    });
    println!("forward {name}: min {mn:.3} µs, median {md:.3} µs");
    // The agent of `cargo bench --bench speed -- dqn_update`: 200 transitions, updates only when asked.
    let mut cfg = DqnConfig::TFQ;
    cfg.memory = 1000;
    cfg.train_every = u64::MAX;
    let q = Vqc::<T, 16, 48, 128>::new(SHAPE, &obs, NoiseModel::Noiseless, Estimator::Exact)?;
    let mut agent = Box::new(Dqn::<T, _, 128, 4, 1000>::new(q, cfg, 3)?);
    let mut rng = seeded(2);
    for i in 0..200 {
        let s: [T; 4] = core::array::from_fn(|_| uniform(&mut rng, -1.0, 1.0));
        let n: [T; 4] = core::array::from_fn(|_| uniform(&mut rng, -1.0, 1.0));
        agent.observe(&s, i % 2, T::one(), &n, i % 7 == 0)?;
    }
    let (mn, md) = stats(41, 100, || {
        black_box(agent.update().unwrap_or(T::zero()));
    });
    println!("update {name}: min {mn:.2} µs, median {md:.2} µs");
    let hash = agent.params().iter().fold(0u64, |h, p| h.wrapping_mul(1_000_003).wrapping_add(p.as_f64().to_bits()));
    println!("parameters {name} after {} updates: hash {hash:016x}", 100 * 42);
    black_box(agent.q_function().param_len());
    Ok(())
}

fn main() -> Result<(), decohere_core::Error> {
    run::<f64>("f64")?;
    run::<f32>("f32")
}
