//! What each vector path of the compiled engines' kernels buys (`fast::isa`): a full DQN update of batch 16
//! on seed 003's circuit (4 qubits, 5 re-uploading layers), noisy (per-moment depolarize(0.003), the Pauli
//! engine) and noiseless (the statevector engine), in f64 and f32, once per path this CPU runs. Every path
//! gives the same bits (`core/tests/isa_paths.rs`), so the ratios are like for like.
//!
//! `cargo bench -p decohere-core --bench isa`; names `isa/{noisy,noiseless}_{f64,f32}_{baseline,avx2,avx512}`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use decohere_core::fast::isa::{self, Isa};
use decohere_core::{Encoding, Estimator, NoiseModel, PauliString, Real, Reupload, Vqc};

mod common;
use common::agent;

const SHAPE: Reupload = Reupload { qubits: 4, layers: 5, encoding: Encoding::Tanh };

fn updates<T: Real>(c: &mut Criterion, name: &str) {
    let obs = [PauliString::parse("Z0Z1").unwrap(), PauliString::parse("Z2Z3").unwrap()];
    let mut g = c.benchmark_group("isa");
    for (kind, noise) in
        [("noisy", NoiseModel::per_moment_depolarize(T::of(0.003)).unwrap()), ("noiseless", NoiseModel::Noiseless)]
    {
        let mut a = agent(Vqc::<T, 16, 48, 128>::new(SHAPE, &obs, noise, Estimator::Exact).unwrap());
        for path in Isa::ALL.into_iter().filter(|p| p.supported()) {
            isa::select(path).unwrap();
            g.bench_function(format!("{kind}_{name}_{}", path.name()), |b| b.iter(|| black_box(a.update().unwrap())));
        }
    }
    g.finish();
    isa::select(isa::detect()).unwrap();
}

fn benches(c: &mut Criterion) {
    updates::<f64>(c, "f64");
    updates::<f32>(c, "f32");
}

criterion_group! {
    name = paths;
    config = Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(2000));
    targets = benches
}
criterion_main!(paths);
