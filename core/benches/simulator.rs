//! Simulator speed: one forward pass and one gradient of the seed-003 circuit (4 qubits, 5 re-uploading
//! layers, 43 moments, per-moment depolarize(0.003)), and the cost curve of one gate and one channel on
//! density matrices of 2..=10 qubits.
//!
//! `cargo bench -p decohere-core --bench simulator`; a filter narrows it, e.g. `-- forward`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use decohere_core::grad::{DensityTape, StateTape};
use decohere_core::sim::complex::{one, zero, Mat2};
use decohere_core::sim::reupload::Reupload;
use decohere_core::sim::rng::{seeded, uniform};
use decohere_core::Problem;
use decohere_core::{
    Channel, Circuit, DensityMatrix, Encoding, GateKind, NoiseModel, PauliString, QuantumState, Real, StateVector,
};

const SHAPE: Reupload = Reupload { qubits: 4, layers: 5, encoding: Encoding::Tanh };
const CAP: usize = 128;
const D: usize = 16;
const P: f64 = 0.003;

struct Setup<T: Real> {
    circuit: Circuit<T, CAP>,
    params: Vec<T>,
    inputs: [T; 4],
    noise: NoiseModel<T>,
    observables: [PauliString; 2],
}

fn setup<T: Real>() -> Setup<T> {
    let mut rng = seeded(2024);
    let circuit = SHAPE.build::<T, CAP>().expect("the seed-003 circuit fits 128 gates");
    let params = (0..SHAPE.param_len()).map(|_| uniform(&mut rng, -3.0, 3.0)).collect();
    let inputs = core::array::from_fn(|_| uniform(&mut rng, -2.0, 2.0));
    let noise = NoiseModel::per_moment_depolarize(T::of(P)).unwrap();
    let observables = [PauliString::parse("Z0Z1").unwrap(), PauliString::parse("Z2Z3").unwrap()];
    Setup { circuit, params, inputs, noise, observables }
}

/// One forward pass, as a Q-function evaluates it: reset, run, read the observables.
fn forward<T: Real>(c: &mut Criterion, name: &str) {
    let s = setup::<T>();
    let mut group = c.benchmark_group("forward");
    let mut rho = Box::new(DensityMatrix::<T, D>::new());
    group.bench_function(format!("density_matrix_depolarize_{name}"), |b| {
        b.iter(|| {
            rho.reset();
            s.circuit.run_density(&mut rho, &s.params, &s.inputs, &s.noise).unwrap();
            black_box([rho.expectation_raw(&s.observables[0]), rho.expectation_raw(&s.observables[1])])
        })
    });
    let mut psi = StateVector::<T, D>::new();
    group.bench_function(format!("statevector_noiseless_{name}"), |b| {
        b.iter(|| {
            psi.reset();
            s.circuit.run(&mut psi, &s.params, &s.inputs).unwrap();
            black_box([psi.expectation_raw(&s.observables[0]), psi.expectation_raw(&s.observables[1])])
        })
    });
    let mut rng = seeded(1);
    group.bench_function(format!("trajectory_depolarize_{name}"), |b| {
        b.iter(|| {
            s.circuit.run_trajectory(&mut psi, &s.params, &s.inputs, &s.noise, &mut rng, None).unwrap();
            black_box([psi.expectation_raw(&s.observables[0]), psi.expectation_raw(&s.observables[1])])
        })
    });
    group.finish();
}

/// Forward pass plus the exact gradient of `Σ_k w_k ⟨O_k⟩` with respect to all 80 circuit parameters.
fn gradient<T: Real>(c: &mut Criterion, name: &str) {
    let s = setup::<T>();
    let weights = [T::of(0.7), T::of(-0.4)];
    let mut grad = vec![T::zero(); s.circuit.param_len()];
    let mut out = [T::zero(); 2];
    let mut group = c.benchmark_group("gradient");
    // 48 ≥ 43 moments: every state after a moment is checkpointed, nothing is recomputed.
    let mut tape = Box::new(DensityTape::<T, D, 48>::new());
    group.bench_function(format!("density_tape_depolarize_{name}"), |b| {
        b.iter(|| {
            tape.forward(&Problem::new(&s.circuit, &s.params, &s.inputs, &s.noise, &s.observables), &mut out).unwrap();
            tape.backward(
                &Problem::new(&s.circuit, &s.params, &s.inputs, &s.noise, &s.observables),
                &weights,
                &mut grad,
            )
            .unwrap();
            black_box(&grad);
        })
    });
    let mut tape = Box::new(StateTape::<T, D>::new());
    group.bench_function(format!("state_tape_noiseless_{name}"), |b| {
        b.iter(|| {
            tape.forward(&Problem::noiseless(&s.circuit, &s.params, &s.inputs, &s.observables), &mut out).unwrap();
            tape.backward(&Problem::noiseless(&s.circuit, &s.params, &s.inputs, &s.observables), &weights, &mut grad)
                .unwrap();
            black_box(&grad);
        })
    });
    group.finish();
}

fn forward_f64(c: &mut Criterion) {
    forward::<f64>(c, "f64");
}
fn forward_f32(c: &mut Criterion) {
    forward::<f32>(c, "f32");
}
fn gradient_f64(c: &mut Criterion) {
    gradient::<f64>(c, "f64");
}
fn gradient_f32(c: &mut Criterion) {
    gradient::<f32>(c, "f32");
}

// ---------------------------------------------------------------------------------------------------------
// Cost curve: one RX and one depolarize on qubit 0 (the largest stride) of an n-qubit density matrix
// ---------------------------------------------------------------------------------------------------------

/// A density matrix built in its `Box`: at 10 qubits it is 16 MiB, twice a main thread's stack.
fn boxed_density_matrix<const N: usize>() -> Box<DensityMatrix<f64, N>> {
    let layout = std::alloc::Layout::new::<DensityMatrix<f64, N>>();
    // SAFETY: the layout is the matrix's own and not zero-sized; a DensityMatrix<f64, N> is an array of
    // `Complex<f64>`, two f64 each, for which all-zero bits are 0.0, so the zeroed allocation is a valid
    // (all-zero) matrix; `Box::from_raw` takes memory from the global allocator with that same layout.
    // (`Box::new_zeroed` says the same safely, from Rust 1.92; the workspace's MSRV is 1.85.)
    let mut rho = unsafe {
        let ptr = std::alloc::alloc_zeroed(layout).cast::<DensityMatrix<f64, N>>();
        if ptr.is_null() {
            std::alloc::handle_alloc_error(layout);
        }
        Box::from_raw(ptr)
    };
    rho.reset();
    rho
}

fn gate(kind: GateKind, angle: f64) -> decohere_core::Gate<f64> {
    let identity: Mat2<f64> = [[one(), zero()], [zero(), one()]];
    kind.resolve(angle, &identity)
}

type Group<'a> = criterion::BenchmarkGroup<'a, criterion::measurement::WallTime>;

/// RX on a generic pure state (a unitary keeps its entries' size).
fn rx_at<const N: usize>(group: &mut Group<'_>) {
    let n = DensityMatrix::<f64, N>::QUBITS;
    let rx = gate(GateKind::Rx, 0.37);
    let mut rho = boxed_density_matrix::<N>();
    for q in 0..n {
        rho.apply(&gate(GateKind::H, 0.0), &[q]).unwrap();
        rho.apply(&gate(GateKind::Ry, 0.3 + 0.1 * q as f64), &[q]).unwrap();
    }
    group.throughput(Throughput::Elements((N * N) as u64));
    group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
        b.iter(|| rho.apply(black_box(&rx), &[0]).unwrap())
    });
}

/// Depolarize on its own fixed point (|+⟩⟨+| on every qubit but the target, which is fully mixed): repeated
/// application of a contracting channel would otherwise drive entries into subnormals, the one case where
/// floating-point cost depends on the data.
fn depolarize_at<const N: usize>(group: &mut Group<'_>) {
    let n = DensityMatrix::<f64, N>::QUBITS;
    let depolarize = Channel::depolarize(P).unwrap();
    let mut rho = boxed_density_matrix::<N>();
    for q in 0..n {
        rho.apply(&gate(GateKind::H, 0.0), &[q]).unwrap();
    }
    rho.apply_channel(&Channel::depolarize(0.75).unwrap(), &[0]).unwrap();
    group.throughput(Throughput::Elements((N * N) as u64));
    group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
        b.iter(|| rho.apply_channel(black_box(&depolarize), &[0]).unwrap())
    });
}

/// One benchmark per dimension D = 2^n, n = 2..=10.
macro_rules! over_dimensions {
    ($f:ident, $group:expr) => {
        over_dimensions!(@ $f, $group; 4, 8, 16, 32, 64, 128, 256, 512, 1024)
    };
    (@ $f:ident, $group:expr; $($d:literal),*) => {
        $( $f::<$d>($group); )*
    };
}

fn cost_curve(c: &mut Criterion) {
    let mut group = c.benchmark_group("density_matrix_rx_qubits");
    over_dimensions!(rx_at, &mut group);
    group.finish();
    let mut group = c.benchmark_group("density_matrix_depolarize_qubits");
    over_dimensions!(depolarize_at, &mut group);
    group.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500))
        .sample_size(20)
}

criterion_group! {
    name = benches;
    config = config();
    targets = forward_f64, forward_f32, gradient_f64, gradient_f32, cost_curve
}
criterion_main!(benches);
