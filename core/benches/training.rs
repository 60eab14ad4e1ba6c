//! Criterion benchmarks of what training costs: one sample's forward and forward + gradient through the
//! `Vqc` (compiled engines when the `fast` feature is on), and one full DQN update of batch 16 (16 target
//! forwards + 16 forwards with gradients) — 4 qubits, 5 layers, exact density matrix under per-moment
//! depolarize(0.003), and noiseless on the statevector; f64 and f32. And one PPO training iteration of seed
//! 002's HQC (7 layers, all-pairs trainable CZ, policy and value heads; 169 parameters): a 100-step episode
//! of act + observe, then its update (3 epochs over the episode), under the same two noise settings. And
//! one C51 update of seed 001's classical network (6 → 3 × 256 ReLU → 3 actions × 51 atoms, batch 64), with
//! uniform and with prioritized replay. And the `seed003` sweep's dearest cell's update: the 8-qubit GridWorld
//! VQC, noiseless, batch 16 (`dqn_update_batch16_gridworld8q_*`), and its dearest noisy cells' update: the
//! 6-qubit GridWorld VQC under depolarize(0.003) (`dqn_update_batch16_gridworld6q_*`).

use criterion::{criterion_group, criterion_main, Criterion};
use decohere_core::model::dense_head::DenseHead;
use decohere_core::sim::rng::{seeded, uniform};
use decohere_core::{
    Activation, C51Config, Dqn, DqnConfig, Encoding, Estimator, Hqc, Mlp, Model, NoiseModel, PauliString, Ppo,
    PpoConfig, PrioritizedConfig, PrioritizedReplay, Readout, Real, Reupload, Vqc, C51,
};
use std::hint::black_box;
use std::time::Duration;

type Vqc4<T> = Vqc<T, 16, 48, 128>;

fn model<T: Real>(noisy: bool) -> Box<Vqc4<T>> {
    let shape = Reupload { qubits: 4, layers: 5, encoding: Encoding::Tanh };
    let obs = [PauliString::parse("Z0Z1").unwrap(), PauliString::parse("Z2Z3").unwrap()];
    let noise = if noisy { NoiseModel::per_moment_depolarize(T::of(0.003)).unwrap() } else { NoiseModel::Noiseless };
    Box::new(Vqc::new(shape, &obs, noise, Estimator::Exact).unwrap())
}

fn per_sample<T: Real>(c: &mut Criterion, name: &str) {
    for noisy in [true, false] {
        let kind = if noisy { "density_p0.003" } else { "statevector_noiseless" };
        let mut q = model::<T>(noisy);
        let mut rng = seeded(1);
        let mut params = vec![T::zero(); q.param_len()];
        q.init(&mut params, &mut rng).unwrap();
        let obs: Vec<T> = (0..4).map(|_| uniform(&mut rng, -1.0, 1.0)).collect();
        let mut out = [T::zero(); 2];
        let mut grad = vec![T::zero(); q.param_len()];
        c.bench_function(&format!("vqc_forward_{kind}_{name}"), |b| {
            b.iter(|| q.forward(black_box(&params), black_box(&obs), &mut out, &mut rng).unwrap())
        });
        c.bench_function(&format!("vqc_forward_gradient_{kind}_{name}"), |b| {
            b.iter(|| {
                q.forward_vjp(
                    &params,
                    black_box(&obs),
                    &mut out,
                    &mut |_, d: &mut [T]| d.fill(T::one()),
                    &mut grad,
                    &mut rng,
                )
                .unwrap()
            })
        });
    }
}

fn update<T: Real>(c: &mut Criterion, name: &str) {
    for noisy in [true, false] {
        let kind = if noisy { "density_p0.003" } else { "statevector_noiseless" };
        let mut cfg = DqnConfig::TFQ;
        cfg.memory = 1000;
        let mut agent = Box::new(Dqn::<T, _, 128, 4, 1000>::new(*model::<T>(noisy), cfg, 3).unwrap());
        let mut rng = seeded(2);
        for i in 0..200 {
            let s: [T; 4] = std::array::from_fn(|_| uniform(&mut rng, -1.0, 1.0));
            let n: [T; 4] = std::array::from_fn(|_| uniform(&mut rng, -1.0, 1.0));
            agent.observe(&s, i % 2, T::one(), &n, i % 7 == 0).unwrap();
        }
        c.bench_function(&format!("dqn_update_batch16_{kind}_{name}"), |b| b.iter(|| agent.update().unwrap()));
    }
}

/// 200 transitions into a GridWorld agent's replay: binary observations of `N` qubits (as seed 003 encodes a
/// grid cell), 4 actions, a reward and an episode end every 50 steps.
fn gridworld_replay<const N: usize>(mut observe: impl FnMut(&[f64; N], usize, f64, &[f64; N], bool)) {
    let mut rng = seeded(2);
    for i in 0..200 {
        let mut bit = || if uniform::<f64, _>(&mut rng, 0.0, 1.0) < 0.5 { 0.0 } else { 1.0 };
        let s: [f64; N] = std::array::from_fn(|_| bit());
        let n: [f64; N] = std::array::from_fn(|_| bit());
        observe(&s, i % 4, if i % 50 == 0 { 1.0 } else { 0.0 }, &n, i % 50 == 0);
    }
}

/// The dearest cell of the `seed003` sweep: one DQN update (batch 16) of its 8-qubit GridWorld VQC (12×12 grid, 5
/// layers, 4 actions, noiseless on the statevector), with the runner's 8-qubit capacities (`K = 16` slots for
/// 40+ steps, so the tape steps one state in place and the reverse pass undoes the gates).
fn update_8q(c: &mut Criterion) {
    let shape = Reupload { qubits: 8, layers: 5, encoding: Encoding::Tanh };
    let obs: Vec<_> = (0..4).map(PauliString::z).collect();
    // Statevector only (`R = 2`): the runner's 8-qubit model also holds a density matrix this update never
    // touches, too big for the bench thread's stack.
    let q = Vqc::<f64, 256, 16, 256, 2>::new(shape, &obs, NoiseModel::Noiseless, Estimator::Exact).unwrap();
    let mut cfg = DqnConfig::TFQ;
    cfg.memory = 1000;
    let mut agent = Box::new(Dqn::<f64, _, 256, 8, 1000>::new(q, cfg, 3).unwrap());
    gridworld_replay::<8>(|s, a, r, n, done| {
        agent.observe(s, a, r, n, done).unwrap();
    });
    c.bench_function("dqn_update_batch16_gridworld8q_statevector_noiseless_f64", |b| {
        b.iter(|| agent.update().unwrap())
    });
}

/// The `seed003` sweep's dearest noisy cells: one DQN update (batch 16) of the 6-qubit GridWorld VQC (6×6 grid,
/// 5 layers, 4 actions) under per-moment depolarize(0.003) in the Pauli basis, with the runner's 6-qubit
/// capacities (`K = 64` slots, 452 gates).
fn update_6q_noisy(c: &mut Criterion) {
    // The model is built on the stack before it is boxed (megabytes of checkpoints): build the agent on a
    // thread with the runner's large agent stack, then time its updates here.
    let build = std::thread::Builder::new().stack_size(256 << 20).spawn(|| {
        let shape = Reupload { qubits: 6, layers: 5, encoding: Encoding::Tanh };
        let obs: Vec<_> = (0..4).map(PauliString::z).collect();
        let noise = NoiseModel::per_moment_depolarize(0.003).unwrap();
        let q = Vqc::<f64, 64, 64, 452>::new(shape, &obs, noise, Estimator::Exact).unwrap();
        let mut cfg = DqnConfig::TFQ;
        cfg.memory = 1000;
        let mut agent = Box::new(Dqn::<f64, _, 256, 6, 1000>::new(q, cfg, 3).unwrap());
        gridworld_replay::<6>(|s, a, r, n, done| {
            agent.observe(s, a, r, n, done).unwrap();
        });
        agent
    });
    let mut agent = build.unwrap().join().unwrap();
    c.bench_function("dqn_update_batch16_gridworld6q_pauli_p0.003_f64", |b| b.iter(|| agent.update().unwrap()));
}

fn noise<T: Real>(noisy: bool) -> NoiseModel<T> {
    if noisy {
        NoiseModel::per_moment_depolarize(T::of(0.003)).unwrap()
    } else {
        NoiseModel::Noiseless
    }
}

fn ppo_episode<T: Real>(c: &mut Criterion, name: &str) {
    for noisy in [true, false] {
        let kind = if noisy { "density_p0.003" } else { "statevector_noiseless" };
        let z: Vec<PauliString> = (0..4).map(PauliString::z).collect();
        let vqc =
            Vqc::<T, 16, 16, 256>::with_circuit(Hqc::SEED_002.into(), Readout::Raw, &z, noise(noisy), Estimator::Exact);
        let hqc = DenseHead::actor_critic::<T>(vqc.unwrap(), 2).unwrap();
        let mut agent = Box::new(Ppo::<T, _, 256, 4, 512>::new(hqc, PpoConfig::SEED002_QUANTUM, 3).unwrap());
        let mut rng = seeded(2);
        let states: Vec<[T; 4]> = (0..100).map(|_| std::array::from_fn(|_| uniform(&mut rng, -1.0, 1.0))).collect();
        c.bench_function(&format!("ppo_episode100_hqc_{kind}_{name}"), |b| {
            b.iter(|| {
                for (i, s) in states.iter().enumerate() {
                    let a = agent.act(s).unwrap();
                    agent.observe(s, a, T::one(), &states[(i + 1) % 100], i == 99, false).unwrap();
                }
                agent.end_episode().unwrap().expect("one episode is a PPO rollout")
            })
        });
    }
}

/// Seed 001's C51 network on 6 inputs, 3 actions.
type C51Mlp<S> = C51<f64, Mlp<f64, 256>, 180_000, 8, 1000, 160, S>;

fn c51_update(c: &mut Criterion) {
    fn run<S: decohere_core::ReplaySampler + Send + 'static>(
        c: &mut Criterion,
        name: &str,
        prioritized: Option<PrioritizedConfig>,
    ) {
        // The agent holds ~8 MB of parameters, target and moments inline: built on a thread with room for them.
        let build = move || {
            let mlp = Mlp::<f64, 256>::with_hidden(6, &[256, 256, 256], 3 * 51, Activation::Relu).unwrap();
            let cfg = C51Config { memory: 1000, train_every: 1_000_000, prioritized, ..C51Config::SEED001 };
            let mut agent: Box<C51Mlp<S>> = Box::new(C51::new(mlp, 3, cfg, 3).unwrap());
            let mut rng = seeded(2);
            for i in 0..1000 {
                let s: [f64; 6] = std::array::from_fn(|_| uniform(&mut rng, -1.0, 1.0));
                let n: [f64; 6] = std::array::from_fn(|_| uniform(&mut rng, -1.0, 1.0));
                agent.observe(&s, i % 3, -1.0, &n, i % 97 == 0).unwrap();
            }
            agent
        };
        let mut agent = std::thread::Builder::new().stack_size(256 << 20).spawn(build).unwrap().join().unwrap();
        c.bench_function(&format!("c51_update_batch64_mlp3x256_{name}_f64"), |b| b.iter(|| agent.update().unwrap()));
    }
    run::<decohere_core::UniformReplay>(c, "uniform", None);
    run::<PrioritizedReplay<1000>>(c, "prioritized", Some(PrioritizedConfig::SCHAUL));
}

fn benches(c: &mut Criterion) {
    per_sample::<f64>(c, "f64");
    per_sample::<f32>(c, "f32");
    update::<f64>(c, "f64");
    update::<f32>(c, "f32");
    update_8q(c);
    update_6q_noisy(c);
    ppo_episode::<f64>(c, "f64");
    c51_update(c);
}

criterion_group! {
    name = training;
    config = Criterion::default().sample_size(20).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    targets = benches
}
criterion_main!(training);
