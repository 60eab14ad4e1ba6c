//! The fast exact engines against the reference tapes on seed 003's circuit (4 qubits, 5 re-uploading layers,
//! 43 moments, 112 gates; per-moment depolarize(0.003) when noisy), and a full DQN update of batch 16 with
//! each, in f64 and f32. Small samples: the whole run takes about a minute.
//!
//! `cargo bench -p decohere-core --bench speed`; a filter narrows it, e.g. `-- dqn_update`. With
//! `--no-default-features` (no `fast` feature) it times the reference engines alone: the DQN update then runs
//! on the reference tapes, the "before" of this comparison.
//!
//! Names: `{pauli,statevector}/{forward,forward_gradient}_{fast,reference}_{f64,f32}` (one sample: the fast
//! ones bind the sample to a program compiled once, as `Vqc`'s cache does), `compile/*` (what a new parameter
//! vector costs), `dqn_update/{noisy,noiseless}_{fast,reference}_{f64,f32}` (the `Vqc` of the build; noiseless
//! batches run four samples side by side), `dqn_update/noiseless_one_at_a_time_{f64,f32}` (the same update
//! through `OneAtATime`: what batching buys).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
#[cfg(feature = "fast")]
use decohere_core::fast::pauli::{PauliProgram, PauliTape};
#[cfg(feature = "fast")]
use decohere_core::fast::statevector::{FastStateTape, StateProgram};
use decohere_core::grad::{parameter_shift_density, DensityTape, StateTape};
use decohere_core::model::OneAtATime;
use decohere_core::sim::rng::{seeded, uniform};
use decohere_core::{
    Circuit, Encoding, Estimator, NoiseModel, PauliString, Problem, QuantumState, Real, Reupload, Vqc,
};

mod common;
use common::agent;

const SHAPE: Reupload = Reupload { qubits: 4, layers: 5, encoding: Encoding::Tanh };
const CAP: usize = 128;
const D: usize = 16;
const K: usize = 48;
const P: f64 = 0.003;

struct Setup<T: Real> {
    circuit: Circuit<T, CAP>,
    params: Vec<T>,
    inputs: [T; 4],
    noise: NoiseModel<T>,
    observables: [PauliString; 2],
    weights: [T; 2],
}

impl<T: Real> Setup<T> {
    fn problem(&self) -> Problem<'_, T, CAP> {
        Problem::new(&self.circuit, &self.params, &self.inputs, &self.noise, &self.observables)
    }
    fn noiseless(&self) -> Problem<'_, T, CAP> {
        Problem::noiseless(&self.circuit, &self.params, &self.inputs, &self.observables)
    }
}

fn setup<T: Real>() -> Setup<T> {
    let mut rng = seeded(2024);
    let circuit = SHAPE.build::<T, CAP>().expect("the seed-003 circuit fits 128 gates");
    let params = (0..SHAPE.param_len()).map(|_| uniform(&mut rng, -3.0, 3.0)).collect();
    let inputs = core::array::from_fn(|_| uniform(&mut rng, -2.0, 2.0));
    let noise = NoiseModel::per_moment_depolarize(T::of(P)).unwrap();
    let observables = [PauliString::parse("Z0Z1").unwrap(), PauliString::parse("Z2Z3").unwrap()];
    Setup { circuit, params, inputs, noise, observables, weights: [T::one(), T::of(-0.5)] }
}

fn pauli<T: Real>(c: &mut Criterion, name: &str) {
    let s = setup::<T>();
    let mut g = c.benchmark_group("pauli");
    let mut e = [T::zero(); 2];
    let mut grad = vec![T::zero(); s.params.len()];
    #[cfg(feature = "fast")]
    {
        let mut prog = Box::new(PauliProgram::<T, CAP>::compile(&s.circuit, &s.params, &s.noise).unwrap());
        let mut tape = Box::new(PauliTape::<T, D, K>::new());
        g.bench_function(format!("forward_fast_{name}"), |b| {
            b.iter(|| {
                prog.bind(&s.circuit, &s.params, &s.inputs).unwrap();
                tape.forward(&prog, &s.observables, &mut e).unwrap();
                black_box(e)
            })
        });
        g.bench_function(format!("forward_gradient_fast_{name}"), |b| {
            b.iter(|| {
                prog.bind(&s.circuit, &s.params, &s.inputs).unwrap();
                tape.forward(&prog, &s.observables, &mut e).unwrap();
                tape.backward(&prog, &s.problem(), &s.weights, &mut grad).unwrap();
                black_box(&grad);
            })
        });
    }
    let mut dm = Box::new(DensityTape::<T, D, K>::new());
    g.bench_function(format!("forward_reference_{name}"), |b| {
        b.iter(|| {
            dm.forward(&s.problem(), &mut e).unwrap();
            black_box(e)
        })
    });
    g.bench_function(format!("forward_gradient_reference_{name}"), |b| {
        b.iter(|| {
            dm.forward(&s.problem(), &mut e).unwrap();
            dm.backward(&s.problem(), &s.weights, &mut grad).unwrap();
            black_box(&grad);
        })
    });
    g.finish();
}

fn statevector<T: Real>(c: &mut Criterion, name: &str) {
    let s = setup::<T>();
    let mut g = c.benchmark_group("statevector");
    let mut e = [T::zero(); 2];
    let mut grad = vec![T::zero(); s.params.len()];
    #[cfg(feature = "fast")]
    {
        let mut prog = Box::new(StateProgram::<T, CAP>::compile(&s.circuit, &s.params).unwrap());
        let mut tape = Box::new(FastStateTape::<T, D, K>::new());
        g.bench_function(format!("forward_fast_{name}"), |b| {
            b.iter(|| {
                prog.bind(&s.circuit, &s.params, &s.inputs).unwrap();
                tape.forward(&prog, &s.observables, &mut e).unwrap();
                black_box(e)
            })
        });
        g.bench_function(format!("forward_gradient_fast_{name}"), |b| {
            b.iter(|| {
                prog.bind(&s.circuit, &s.params, &s.inputs).unwrap();
                tape.forward(&prog, &s.observables, &mut e).unwrap();
                tape.backward(&prog, &s.noiseless(), &s.weights, &mut grad).unwrap();
                black_box(&grad);
            })
        });
    }
    let mut sv = StateTape::<T, D>::new();
    g.bench_function(format!("forward_reference_{name}"), |b| {
        b.iter(|| {
            sv.forward(&s.noiseless(), &mut e).unwrap();
            black_box(e)
        })
    });
    g.bench_function(format!("forward_gradient_reference_{name}"), |b| {
        b.iter(|| {
            sv.forward(&s.noiseless(), &mut e).unwrap();
            sv.backward(&s.noiseless(), &s.weights, &mut grad).unwrap();
            black_box(&grad);
        })
    });
    g.finish();
}

#[cfg(feature = "fast")]
fn compile(c: &mut Criterion) {
    let s = setup::<f64>();
    let mut g = c.benchmark_group("compile");
    let mut prog = Box::new(PauliProgram::<f64, CAP>::new());
    g.bench_function("pauli_f64", |b| b.iter(|| prog.compile_into(&s.circuit, &s.params, &s.noise).unwrap()));
    let mut sp = Box::new(StateProgram::<f64, CAP>::new());
    g.bench_function("statevector_f64", |b| b.iter(|| sp.compile_into(&s.circuit, &s.params).unwrap()));
    g.finish();
}

fn dqn_update<T: Real>(c: &mut Criterion, name: &str) {
    let obs = [PauliString::parse("Z0Z1").unwrap(), PauliString::parse("Z2Z3").unwrap()];
    let mut g = c.benchmark_group("dqn_update");
    for (kind, noise) in
        [("noisy", NoiseModel::per_moment_depolarize(T::of(P)).unwrap()), ("noiseless", NoiseModel::Noiseless)]
    {
        let engine = if cfg!(feature = "fast") { "fast" } else { "reference" };
        let mut a = agent(Vqc::<T, D, K, CAP>::new(SHAPE, &obs, noise, Estimator::Exact).unwrap());
        g.bench_function(format!("{kind}_{engine}_{name}"), |b| b.iter(|| black_box(a.update().unwrap())));
    }
    // The same noiseless update with the samples evaluated one at a time (what batching buys; same bits).
    let q = Vqc::<T, D, K, CAP>::new(SHAPE, &obs, NoiseModel::Noiseless, Estimator::Exact).unwrap();
    let mut a = agent(OneAtATime(q));
    g.bench_function(format!("noiseless_one_at_a_time_{name}"), |b| b.iter(|| black_box(a.update().unwrap())));
    g.finish();
}

/// One sample's shot gradient (1000 shots per shifted expectation, 2 observables): parameter shift gate by
/// gate (two noisy runs per gate) against the shifted values of one reverse sweep per observable.
fn shot_gradient(c: &mut Criterion) {
    let s = setup::<f64>();
    let mut g = c.benchmark_group("shot_gradient");
    let mut grad = vec![0.0; s.params.len()];
    let mut rng = seeded(4);
    let shots = |x: f64, rng: &mut decohere_core::sim::rng::DefaultRng| {
        decohere_core::sim::measure::shot_estimate(x, 2, 1000, 0.0, rng).unwrap()
    };
    let mut rho = Box::new(decohere_core::DensityMatrix::<f64, D>::new());
    g.bench_function("gate_by_gate_f64", |b| {
        b.iter(|| {
            parameter_shift_density(&s.circuit, &s.params, &s.inputs, &s.noise, &mut rho, &mut grad, |r| {
                s.observables.iter().zip(s.weights).map(|(o, w)| w * shots(r.expectation(o).unwrap(), &mut rng)).sum()
            })
            .unwrap();
            black_box(&grad);
        })
    });
    let mut dm = Box::new(DensityTape::<f64, D, K>::new());
    let mut e = [0.0; 2];
    g.bench_function("one_sweep_f64", |b| {
        b.iter(|| {
            dm.forward(&s.problem(), &mut e).unwrap();
            dm.shift_gradient(&s.problem(), &s.weights, &mut grad, |_, x| shots(x, &mut rng)).unwrap();
            black_box(&grad);
        })
    });
    g.finish();
}

/// The sampled estimators of the bias-variance sweep: trajectories (as TensorFlow Quantum trains) and shots with
/// parameter-shift gradients (as hardware does), under the same noise.
fn dqn_update_sampled(c: &mut Criterion) {
    let obs = [PauliString::parse("Z0Z1").unwrap(), PauliString::parse("Z2Z3").unwrap()];
    let mut g = c.benchmark_group("dqn_update");
    for (name, est) in [
        ("trajectories100", Estimator::Trajectories { count: 100 }),
        ("shots1000", Estimator::Shots { count: 1000, readout: 0.0 }),
    ] {
        let noise = NoiseModel::per_moment_depolarize(P).unwrap();
        let mut a = agent(Vqc::<f64, D, K, CAP>::new(SHAPE, &obs, noise, est).unwrap());
        g.bench_function(format!("noisy_{name}_f64"), |b| b.iter(|| black_box(a.update().unwrap())));
    }
    // Trajectory by trajectory, for the ratio (what the trajectory tape replaced).
    let noise = NoiseModel::per_moment_depolarize(P).unwrap();
    let mut q = Vqc::<f64, D, K, CAP>::new(SHAPE, &obs, noise, Estimator::Trajectories { count: 100 }).unwrap();
    q.set_reference_engines(true);
    let mut a = agent(q);
    g.bench_function("noisy_trajectories100_one_by_one_f64", |b| b.iter(|| black_box(a.update().unwrap())));
    g.finish();
}

fn benches(c: &mut Criterion) {
    pauli::<f64>(c, "f64");
    pauli::<f32>(c, "f32");
    statevector::<f64>(c, "f64");
    statevector::<f32>(c, "f32");
    #[cfg(feature = "fast")]
    compile(c);
    dqn_update::<f64>(c, "f64");
    dqn_update::<f32>(c, "f32");
    dqn_update_sampled(c);
    shot_gradient(c);
}

criterion_group! {
    name = speed;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(1200));
    targets = benches
}
criterion_main!(speed);
