//! What noise costs the compiled Pauli-basis engine on seed 003's circuit (4 qubits, 5 re-uploading layers):
//! per-moment depolarize(0.003) against hardware-like noise at scale 1 (depolarize after 1q gates,
//! depolarize2 after 2q gates, amplitude damping on every qubit per moment, readout bit flips), one sample
//! forward and forward + gradient, and a full DQN update of batch 16 (16 target forwards + 16 forwards with
//! gradients), batched (the `Vqc`) and one sample at a time (`OneAtATime`, the same bits).
//!
//! `cargo bench -p decohere-core --bench noisy`; a filter narrows it, e.g. `-- dqn_update_noisy/hardware`.
//!
//! Names: `pauli_noise/{forward,forward_gradient}_{depolarize,hardware}_f64`,
//! `dqn_update_noisy/{depolarize,hardware}_{batched,one_at_a_time}_{f64,f32}`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use decohere_core::fast::pauli::{PauliProgram, PauliTape};
use decohere_core::model::OneAtATime;
use decohere_core::sim::rng::{seeded, uniform};
use decohere_core::{Encoding, Estimator, NoiseModel, PauliString, Problem, Real, Reupload, Vqc};

mod common;
use common::agent;

const SHAPE: Reupload = Reupload { qubits: 4, layers: 5, encoding: Encoding::Tanh };
const CAP: usize = 128;
const D: usize = 16;
const K: usize = 48;

fn noises<T: Real>() -> [(&'static str, NoiseModel<T>); 2] {
    [
        ("depolarize", NoiseModel::per_moment_depolarize(T::of(0.003)).unwrap()),
        ("hardware", NoiseModel::hardware(T::one()).unwrap()),
    ]
}

fn observables() -> [PauliString; 2] {
    [PauliString::parse("Z0Z1").unwrap(), PauliString::parse("Z2Z3").unwrap()]
}

fn pauli_noise(c: &mut Criterion) {
    let mut rng = seeded(2024);
    let circuit = SHAPE.build::<f64, CAP>().expect("the seed-003 circuit fits 128 gates");
    let params: Vec<f64> = (0..SHAPE.param_len()).map(|_| uniform(&mut rng, -3.0, 3.0)).collect();
    let inputs: [f64; 4] = core::array::from_fn(|_| uniform(&mut rng, -2.0, 2.0));
    let obs = observables();
    let weights = [1.0, -0.5];
    let mut g = c.benchmark_group("pauli_noise");
    for (name, noise) in noises::<f64>() {
        let mut prog = Box::new(PauliProgram::<f64, CAP>::compile(&circuit, &params, &noise).unwrap());
        let mut tape = Box::new(PauliTape::<f64, D, K>::new());
        let mut e = [0.0; 2];
        let mut grad = vec![0.0; params.len()];
        g.bench_function(format!("forward_{name}_f64"), |b| {
            b.iter(|| {
                prog.bind(&circuit, &params, black_box(&inputs)).unwrap();
                tape.forward(&prog, &obs, &mut e).unwrap();
                black_box(e)
            })
        });
        let problem = Problem::new(&circuit, &params, &inputs, &noise, &obs);
        g.bench_function(format!("forward_gradient_{name}_f64"), |b| {
            b.iter(|| {
                prog.bind(&circuit, &params, black_box(&inputs)).unwrap();
                tape.forward(&prog, &obs, &mut e).unwrap();
                tape.backward(&prog, &problem, &weights, &mut grad).unwrap();
                black_box(&grad);
            })
        });
    }
    g.finish();
}

fn dqn_update_noisy<T: Real>(c: &mut Criterion, name: &str) {
    let obs = observables();
    let mut g = c.benchmark_group("dqn_update_noisy");
    for (kind, noise) in noises::<T>() {
        let q = || Vqc::<T, D, K, CAP>::new(SHAPE, &obs, noise, Estimator::Exact).unwrap();
        let mut a = agent(q());
        g.bench_function(format!("{kind}_batched_{name}"), |b| b.iter(|| black_box(a.update().unwrap())));
        let mut a = agent(OneAtATime(q()));
        g.bench_function(format!("{kind}_one_at_a_time_{name}"), |b| b.iter(|| black_box(a.update().unwrap())));
    }
    g.finish();
}

fn benches(c: &mut Criterion) {
    pauli_noise(c);
    dqn_update_noisy::<f64>(c, "f64");
    dqn_update_noisy::<f32>(c, "f32");
}

criterion_group! {
    name = noisy;
    config = Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(1500));
    targets = benches
}
criterion_main!(noisy);
