//! The statevector-only VQC (`Vqc<T, D, K, CAP, 2>`, no density matrices): bit for bit the full model on
//! every estimate it runs, the density-matrix estimates refused, and the 14-qubit shape of seed 003's lane
//! change evaluated and differentiated (compiled engine against the reference statevector tape, gradients
//! against finite differences) where a density matrix would take 4 GiB.

#[cfg(feature = "fast")]
use decohere_core::fast::exact::{ExactEngine, Kind};
#[cfg(feature = "fast")]
use decohere_core::sim::problem::Problem;
use decohere_core::sim::rng::{seeded, uniform};
use decohere_core::{Channel, Encoding, Error, Estimator, Model, NoiseModel, PauliString, Reupload, Vqc};

/// Seed 003's CartPole circuit: 4 qubits, 5 layers, Z0Z1 and Z2Z3.
fn cartpole() -> (Reupload, [PauliString; 2]) {
    let shape = Reupload { qubits: 4, layers: 5, encoding: Encoding::Tanh };
    (shape, [PauliString::parse("Z0Z1").unwrap(), PauliString::parse("Z2Z3").unwrap()])
}

fn depolarize() -> NoiseModel<f64> {
    NoiseModel::PerMoment(Channel::depolarize(0.01).unwrap())
}

/// Forward, gradient and batch outputs of `q`, as bits, for fixed parameters, observations and generator.
fn run<Q: Model<f64>>(q: &mut Q) -> Vec<u64> {
    let mut params = vec![0.0; q.param_len()];
    q.init(&mut params, &mut seeded(3)).unwrap();
    let obs = [0.3, -1.2, 0.8, 2.0, -0.1, 0.4, 1.1, -0.7];
    let k = q.output_len();
    let mut bits = Vec::new();
    let mut rng = seeded(7);
    let mut out = vec![0.0; k];
    q.forward(&params, &obs[..4], &mut out, &mut rng).unwrap();
    bits.extend(out.iter().map(|x| x.to_bits()));
    let mut grad = vec![0.0; params.len()];
    q.forward_vjp(&params, &obs[4..], &mut out, &mut |_, d: &mut [f64]| d.fill(1.0), &mut grad, &mut rng).unwrap();
    bits.extend(out.iter().chain(&grad).map(|x| x.to_bits()));
    let mut batch = vec![0.0; 2 * k];
    q.forward_batch(&params, &obs, 2, &mut batch, &mut rng).unwrap();
    bits.extend(batch.iter().map(|x| x.to_bits()));
    grad.fill(0.0);
    q.forward_vjp_batch(&params, &obs, 2, &mut batch, &mut |_, _, d: &mut [f64]| d.fill(0.5), &mut grad, &mut rng)
        .unwrap();
    bits.extend(batch.iter().chain(&grad).map(|x| x.to_bits()));
    bits
}

// Checked when this file compiles: the default keeps density matrices, `R = 2` drops them.
const _: () = assert!(Vqc::<f64, 16, 8, 128>::HAS_DENSITY && !Vqc::<f64, 16, 8, 128, 2>::HAS_DENSITY);

#[test]
fn statevector_only_gives_the_full_models_bits() {
    let (shape, obs) = cartpole();
    let cases = [
        (NoiseModel::Noiseless, Estimator::Exact),
        (NoiseModel::Noiseless, Estimator::Trajectories { count: 10 }),
        (depolarize(), Estimator::Trajectories { count: 10 }),
        (NoiseModel::PerMoment(Channel::amplitude_damp(0.02).unwrap()), Estimator::Trajectories { count: 10 }),
    ];
    for (noise, estimator) in cases {
        for reference in [false, true] {
            let mut full = Box::new(Vqc::<f64, 16, 8, 128>::new(shape, &obs, noise, estimator).unwrap());
            let mut small = Box::new(Vqc::<f64, 16, 8, 128, 2>::new(shape, &obs, noise, estimator).unwrap());
            full.set_reference_engines(reference);
            small.set_reference_engines(reference);
            // Amplitude damping's trajectories are forward only (quantum jumps): compare the forward pass.
            if !noise.is_pauli() {
                let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
                let p = vec![0.5; full.param_len()];
                full.forward(&p, &[0.1, 0.2, 0.3, 0.4], &mut a, &mut seeded(1)).unwrap();
                small.forward(&p, &[0.1, 0.2, 0.3, 0.4], &mut b, &mut seeded(1)).unwrap();
                assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{noise:?}");
                continue;
            }
            assert_eq!(run(&mut *full), run(&mut *small), "{noise:?} {estimator:?} reference {reference}");
        }
    }
}

#[test]
fn statevector_only_refuses_what_needs_a_density_matrix() {
    type Small = Vqc<f64, 16, 8, 128, 2>;
    let (shape, obs) = cartpole();
    let refused = Error::NoDensityMatrix { qubits: 4 };
    let shots = Estimator::Shots { count: 100, readout: 0.0 };
    assert_eq!(Small::new(shape, &obs, depolarize(), Estimator::Exact).err(), Some(refused));
    assert_eq!(Small::new(shape, &obs, NoiseModel::Noiseless, shots).err(), Some(refused));
    let msg = refused.to_string();
    assert!(msg.contains("4-qubit") && msg.contains("trajectories:R"), "{msg}");

    // A refused change leaves the model as it was.
    let mut q = Box::new(Small::new(shape, &obs, NoiseModel::Noiseless, Estimator::Exact).unwrap());
    assert_eq!(q.set_noise(depolarize()).err(), Some(refused));
    assert_eq!(*q.noise(), NoiseModel::Noiseless);
    assert_eq!(q.set_estimator(shots).err(), Some(refused));
    assert_eq!(q.estimator(), Estimator::Exact);
    // Trajectories first, then noise: both allowed, and exact again under noise is not.
    q.set_estimator(Estimator::Trajectories { count: 5 }).unwrap();
    q.set_noise(depolarize()).unwrap();
    assert_eq!(q.set_estimator(Estimator::Exact).err(), Some(refused));
}

/// Seed 003's lane-change VQC: 14 qubits, 5 layers, one of four gaps read from Z0…Z3.
type Lane = Vqc<f64, 16384, 4, 512, 2>;

fn lane(noise: NoiseModel<f64>, estimator: Estimator) -> Box<Lane> {
    let shape = Reupload { qubits: 14, layers: 5, encoding: Encoding::Tanh };
    let obs: Vec<_> = (0..4).map(PauliString::z).collect();
    Box::new(Lane::new(shape, &obs, noise, estimator).unwrap())
}

/// Runs `f` on a thread with room for the models (each holds a few dozen 256 KiB statevectors inline until boxed).
fn big_stack(f: impl FnOnce() + Send + 'static) {
    std::thread::Builder::new().stack_size(256 << 20).spawn(f).unwrap().join().unwrap();
}

/// The outputs of `q` at `params` and the gradient of `Σ_k weights[k]·out_k`, the generator seeded by `seed`.
fn weighted_gradient(q: &mut Lane, params: &[f64], obs: &[f64], weights: &[f64; 4], seed: u64) -> ([f64; 4], Vec<f64>) {
    let (mut out, mut g) = ([0.0; 4], vec![0.0; params.len()]);
    q.forward_vjp(params, obs, &mut out, &mut |_, d: &mut [f64]| d.copy_from_slice(weights), &mut g, &mut seeded(seed))
        .unwrap();
    (out, g)
}

/// `Σ_k weights[k]·out_k` of a forward pass, the generator seeded by `seed`.
fn weighted_loss(q: &mut Lane, params: &[f64], obs: &[f64], weights: &[f64; 4], seed: u64) -> f64 {
    let mut out = [0.0; 4];
    q.forward(params, obs, &mut out, &mut seeded(seed)).unwrap();
    out.iter().zip(weights).map(|(o, w)| o * w).sum()
}

/// Central differences of [`weighted_loss`] against `grad` on the parameters `at`, to 1e-7 of its largest entry.
fn check_finite_differences(
    q: &mut Lane,
    params: &[f64],
    obs: &[f64],
    weights: &[f64; 4],
    seed: u64,
    grad: &[f64],
    at: &[usize],
) {
    let scale = grad.iter().fold(1e-3f64, |m, g| m.max(g.abs()));
    for &i in at {
        let h = 1e-5;
        let mut p = params.to_vec();
        p[i] += h;
        let fp = weighted_loss(q, &p, obs, weights, seed);
        p[i] -= 2.0 * h;
        let fd = (fp - weighted_loss(q, &p, obs, weights, seed)) / (2.0 * h);
        assert!((grad[i] - fd).abs() <= 1e-7 * scale, "param {i}: gradient {} against fd {fd}", grad[i]);
    }
}

#[test]
fn fourteen_qubits_compiled_equals_reference_and_finite_differences() {
    big_stack(|| {
        let mut q = lane(NoiseModel::Noiseless, Estimator::Exact);
        assert_eq!(q.param_len(), 326, "seed 003's Table 1");
        let mut rng = seeded(11);
        let mut params = vec![0.0; q.param_len()];
        q.init(&mut params, &mut rng).unwrap();
        let obs: Vec<f64> = (0..14).map(|_| uniform(&mut rng, -2.0, 2.0)).collect();
        let weights = [0.7, -0.3, 1.1, 0.4];
        #[cfg(feature = "fast")]
        {
            // The compiled statevector engine takes this circuit (its program fits CAP), so the comparison below
            // is compiled against reference and not the reference against its own fallback.
            let mut engine = Box::new(ExactEngine::<f64, 16384, 4, 512, 2>::new(Kind::Statevector));
            let problem = Problem {
                circuit: q.circuit(),
                params: &params,
                inputs: &obs,
                noise: NoiseModel::Noiseless,
                observables: q.observables(),
            };
            let mut out = [0.0; 4];
            assert!(engine.forward(&problem, &mut out).unwrap(), "the compiled engine refused the 14-qubit circuit");
            // The Pauli-basis engine of a statevector-only size has no room for the circuit: an error, not a panic.
            let mut pauli = Box::new(ExactEngine::<f64, 16384, 4, 512, 2>::new(Kind::Pauli));
            let noisy = Problem { noise: depolarize(), ..problem };
            assert!(pauli.forward(&noisy, &mut [0.0; 4]).is_err(), "a 14-qubit circuit on a 1-qubit Pauli tape");
            let mut expectations = [0.0; 4];
            q.expectations(&params, &obs, &mut expectations, &mut seeded(0)).unwrap();
            assert_eq!(out, expectations, "the model's expectations are the compiled engine's");
        }
        q.set_reference_engines(false);
        let (fast_out, fast) = weighted_gradient(&mut q, &params, &obs, &weights, 0);
        q.set_reference_engines(true);
        let (ref_out, reference) = weighted_gradient(&mut q, &params, &obs, &weights, 0);
        for (a, b) in fast_out.iter().zip(&ref_out).chain(fast.iter().zip(&reference)) {
            assert!((a - b).abs() <= 1e-12, "compiled {a} against reference {b}");
        }
        // Parameters of every group: λ, θ of the first and last layer, and w.
        q.set_reference_engines(false);
        let at = [0, 13, 69, 70, 71, 150, 250, 321, 322, 325];
        check_finite_differences(&mut q, &params, &obs, &weights, 0, &fast, &at);
    });
}

#[test]
fn fourteen_qubit_trajectories_train_through_their_paulis() {
    big_stack(|| {
        // With the generator fixed, a Pauli-noise trajectory estimate is a smooth function of the parameters
        // (which Paulis occur does not depend on them), so its gradient is checked by finite differences too.
        let mut q = lane(depolarize(), Estimator::Trajectories { count: 3 });
        let mut params = vec![0.0; q.param_len()];
        q.init(&mut params, &mut seeded(5)).unwrap();
        let obs: Vec<f64> = (0..14).map(|i| 0.2 * i as f64 - 1.3).collect();
        let weights = [1.0, 0.5, -0.5, 0.25];
        let (out, g) = weighted_gradient(&mut q, &params, &obs, &weights, 9);
        let loss: f64 = out.iter().zip(&weights).map(|(o, w)| o * w).sum();
        assert_eq!(weighted_loss(&mut q, &params, &obs, &weights, 9), loss, "the forward pass replays the same Paulis");
        check_finite_differences(&mut q, &params, &obs, &weights, 9, &g, &[1, 40, 100, 200, 300, 323]);
    });
}
