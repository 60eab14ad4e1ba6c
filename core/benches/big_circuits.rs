//! The cost curve past the density matrix: the statevector-only VQC (`Vqc<f64, 2^n, 4, CAP, 2>`) on seed 003's
//! 5-layer re-uploading circuit at 10, 12, 14 and 16 qubits, four outputs ⟨Z0⟩…⟨Z3⟩ (the lane change's gaps).
//!
//! `cargo bench -p decohere-core --bench big_circuits`. Names: `big/{forward,forward_gradient}_noiseless_{n}q`
//! (the compiled statevector engine, one sample; gradient by its reverse pass) and
//! `big/forward_gradient_trajectories10_{n}q` (10 Pauli trajectories under per-moment depolarize(0.003), each
//! differentiated: a tenth of a TensorFlow-Quantum-style 100-trajectory estimate). Each doubles a qubit's
//! statevector twice per step; a 16-qubit statevector is 1 MiB, so the models run on a thread with a big stack.

use std::hint::black_box;
use std::time::Duration;

use criterion::Criterion;
use decohere_core::sim::rng::{seeded, uniform};
use decohere_core::{Encoding, Estimator, Model, NoiseModel, PauliString, Reupload, Vqc};

/// Gate capacity: the 16-qubit circuit's gates fit.
const CAP: usize = 1024;

fn model<const D: usize>(noise: NoiseModel<f64>, estimator: Estimator) -> Box<Vqc<f64, D, 4, CAP, 2>> {
    let shape = Reupload { qubits: D.trailing_zeros() as usize, layers: 5, encoding: Encoding::Tanh };
    let obs: Vec<_> = (0..4).map(PauliString::z).collect();
    Box::new(Vqc::new(shape, &obs, noise, estimator).expect("a valid model"))
}

fn at<const D: usize>(c: &mut Criterion) {
    let n = D.trailing_zeros() as usize;
    let mut group = c.benchmark_group("big");
    let mut rng = seeded(1);
    let x: Vec<f64> = (0..n).map(|_| uniform(&mut rng, -1.0, 1.0)).collect();
    let weights = [1.0, -0.5, 0.25, 0.75];
    let noisy = NoiseModel::per_moment_depolarize(0.003).expect("a valid p");
    let cases = [
        ("noiseless", NoiseModel::Noiseless, Estimator::Exact),
        ("trajectories10", noisy, Estimator::Trajectories { count: 10 }),
    ];
    for (name, noise, estimator) in cases {
        let mut q = model::<D>(noise, estimator);
        let mut params = vec![0.0; q.param_len()];
        q.init(&mut params, &mut seeded(2)).expect("init");
        let mut out = [0.0; 4];
        if estimator == Estimator::Exact {
            group.bench_function(format!("forward_{name}_{n}q"), |b| {
                b.iter(|| q.forward(&params, &x, &mut out, &mut rng).expect("forward"));
                black_box(out);
            });
        }
        let mut grad = vec![0.0; params.len()];
        group.bench_function(format!("forward_gradient_{name}_{n}q"), |b| {
            b.iter(|| {
                q.forward_vjp(
                    &params,
                    &x,
                    &mut out,
                    &mut |_, d: &mut [f64]| d.copy_from_slice(&weights),
                    &mut grad,
                    &mut rng,
                )
                .expect("forward and gradient")
            });
            black_box(&grad);
        });
    }
    group.finish();
}

fn main() {
    // Criterion's own `criterion_main!`, on a thread whose stack holds a model until it is boxed.
    std::thread::Builder::new()
        .stack_size(512 << 20)
        .spawn(|| {
            let mut c = Criterion::default()
                .measurement_time(Duration::from_secs(3))
                .warm_up_time(Duration::from_millis(500))
                .sample_size(10)
                .configure_from_args();
            at::<1024>(&mut c);
            at::<4096>(&mut c);
            at::<16384>(&mut c);
            at::<65536>(&mut c);
            c.final_summary();
        })
        .expect("a bench thread")
        .join()
        .expect("the benchmarks ran");
}
