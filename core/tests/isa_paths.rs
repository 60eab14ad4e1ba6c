//! Every vector path of the compiled engines' kernels (`fast::isa`) this CPU runs gives the same bits: the
//! seed-003 re-uploading VQC on 2, 4 and 6 qubits, noiseless (the statevector engine) and noisy (the Pauli
//! engine), f64 and f32, batched and one sample at a time, outputs and gradients. Its own test binary: it
//! switches the process-wide path, which no other test here does.
#![cfg(feature = "fast")]

use decohere_core::fast::isa::{self, Isa};
use decohere_core::sim::rng::{seeded, uniform};
use decohere_core::{Encoding, Estimator, Model, NoiseModel, PauliString, Real, Reupload, Vqc};

const CAP: usize = 192;
const BATCH: usize = 7;

/// The bits of every output and gradient of one model's batched and one-at-a-time passes.
fn bits<T: Real, const D: usize>(qubits: usize, noise: NoiseModel<T>) -> Vec<u64> {
    let shape = Reupload { qubits, layers: 5, encoding: Encoding::Tanh };
    let obs: Vec<PauliString> =
        (0..qubits / 2).map(|k| PauliString::parse(&format!("Z{}Z{}", 2 * k, 2 * k + 1)).unwrap()).collect();
    let mut q = Vqc::<T, D, 24, CAP>::new(shape, &obs, noise, Estimator::Exact).unwrap();
    let mut rng = seeded(11);
    let mut params = vec![T::zero(); q.param_len()];
    q.init(&mut params, &mut rng).unwrap();
    for p in &mut params {
        *p = *p + uniform(&mut rng, -0.5, 0.5);
    }
    let inputs: Vec<T> = (0..BATCH * q.input_len()).map(|_| uniform(&mut rng, -2.0, 2.0)).collect();
    let k = q.output_len();
    let (mut out, mut grad) = (vec![T::zero(); BATCH * k], vec![T::zero(); params.len()]);
    let mut loss = |i: usize, o: &[T], d: &mut [T]| {
        for (a, (x, y)) in o.iter().zip(d.iter_mut()).enumerate() {
            *y = *x - T::of(0.1 * (i + a) as f64);
        }
    };
    q.forward_vjp_batch(&params, &inputs, BATCH, &mut out, &mut loss, &mut grad, &mut rng).unwrap();
    let mut all: Vec<T> = out.iter().chain(&grad).copied().collect();
    q.forward_batch(&params, &inputs, BATCH, &mut out, &mut rng).unwrap();
    all.extend_from_slice(&out);
    let mut one = vec![T::zero(); k];
    for x in inputs.chunks(q.input_len()) {
        q.forward_vjp(&params, x, &mut one, &mut |o, d| d.copy_from_slice(o), &mut grad, &mut rng).unwrap();
        all.extend_from_slice(&one);
    }
    all.extend_from_slice(&grad);
    all.iter().map(|x| x.to_f64().expect("a float").to_bits()).collect()
}

fn every_case() -> Vec<Vec<u64>> {
    let noisy64 = NoiseModel::per_moment_depolarize(0.003).unwrap();
    let noisy32 = NoiseModel::per_moment_depolarize(0.003f32).unwrap();
    vec![
        bits::<f64, 4>(2, NoiseModel::Noiseless),
        bits::<f64, 16>(4, NoiseModel::Noiseless),
        bits::<f64, 64>(6, NoiseModel::Noiseless),
        bits::<f32, 16>(4, NoiseModel::Noiseless),
        bits::<f32, 64>(6, NoiseModel::Noiseless),
        bits::<f64, 4>(2, noisy64),
        bits::<f64, 16>(4, noisy64),
        bits::<f64, 16>(4, NoiseModel::hardware(1.0).unwrap()),
        bits::<f32, 16>(4, noisy32),
    ]
}

#[test]
fn every_path_this_cpu_runs_gives_the_same_bits() {
    // A 6-qubit model keeps its workspaces inline: more than the default test thread's stack.
    std::thread::Builder::new().stack_size(512 << 20).spawn(compare_paths).unwrap().join().unwrap();
}

fn compare_paths() {
    let detected = isa::detect();
    println!("this CPU runs up to {}", detected.name());
    isa::select(Isa::Baseline).unwrap();
    let reference = every_case();
    for path in Isa::ALL.into_iter().skip(1).filter(|p| p.supported()) {
        isa::select(path).unwrap();
        assert_eq!(isa::selected(), path);
        let got = every_case();
        for (case, (a, b)) in reference.iter().zip(&got).enumerate() {
            let differ = a.iter().zip(b).filter(|(x, y)| x != y).count();
            assert_eq!(differ, 0, "{}: case {case}: {differ} of {} values differ from baseline", path.name(), a.len());
        }
    }
    isa::select(detected).unwrap();
    // The cases are not trivially equal: the outputs vary.
    assert!(reference.iter().all(|c| c.windows(2).any(|w| w[0] != w[1])));
}
