//! The policy models of issue 13: the VQC's Weighted and Raw readouts, seed 002's hybrid circuit, the dense head
//! and the state-bounds input scaling — gradients against f64 central differences (1e-7 relative), batches
//! against one sample at a time (same bits), and the parameter counts of seeds 002's agents.

use decohere_core::model::dense_head::{DenseHead, MAX_HEAD_OUTPUTS};
use decohere_core::model::scaled_input::{ScaledInput, CARTPOLE_BOUNDS};
use decohere_core::model::{OneAtATime, MAX_OUTPUTS};
use decohere_core::sim::rng::{seeded, uniform};
use decohere_core::{
    Activation, Encoding, Error, Estimator, Hqc, Mlp, MlpShape, Model, NoiseModel, PauliString, Readout, Reupload, Vqc,
    VqcShape,
};

/// A 4-qubit VQC with room for the HQC's 154 gates.
type V4 = Vqc<f64, 16, 16, 256>;

fn z(q: usize) -> PauliString {
    PauliString::z(q)
}

fn zzzz() -> PauliString {
    PauliString::parse("Z0Z1Z2Z3").unwrap()
}

fn depolarize() -> NoiseModel<f64> {
    NoiseModel::per_moment_depolarize(0.01).unwrap()
}

/// A VQC built straight into its box (a frame of its own, so tests do not collect copies on their stack).
#[inline(never)]
fn vqc(shape: impl Into<VqcShape>, readout: Readout, obs: &[PauliString], noise: NoiseModel<f64>) -> Box<V4> {
    Box::new(V4::with_circuit(shape.into(), readout, obs, noise, Estimator::Exact).unwrap())
}

/// The softmax-PQC of the TensorFlow Quantum REINFORCE tutorial: identity encoding, one observable Z0Z1Z2Z3
/// shared by both actions through the weights (+1, −1).
fn softmax_pqc(layers: usize, noise: NoiseModel<f64>) -> Box<V4> {
    let shape = Reupload { qubits: 4, layers, encoding: Encoding::Identity };
    vqc(shape, Readout::Weighted, &[zzzz(), zzzz()], noise)
}

/// Seed 002's circuit read out as the four `⟨Z_i⟩`.
fn hqc_features(layers: usize, noise: NoiseModel<f64>) -> Box<V4> {
    let shape = Hqc { qubits: 4, layers };
    vqc(shape, Readout::Raw, &[z(0), z(1), z(2), z(3)], noise)
}

/// Initial parameters, jittered so no symmetry of the initialisation hides a wrong gradient.
fn params_of<M: Model<f64>>(m: &M, seed: u64) -> Vec<f64> {
    let mut rng = seeded(seed);
    let mut p = vec![0.0; m.param_len()];
    m.init(&mut p, &mut rng).unwrap();
    for x in p.iter_mut() {
        *x += uniform::<f64, _>(&mut rng, -0.3, 0.3);
    }
    p
}

fn observation(seed: u64, n: usize, scale: f64) -> Vec<f64> {
    let mut rng = seeded(seed);
    (0..n).map(|_| uniform(&mut rng, -scale, scale)).collect()
}

/// `Σ_a c_a · out_a` with fixed weights: the loss whose gradient the VJP must give.
fn loss_weights(k: usize) -> Vec<f64> {
    (0..k).map(|a| 0.8 - 0.55 * a as f64 + 0.1 * (a * a) as f64).collect()
}

fn loss<M: Model<f64>>(m: &mut M, params: &[f64], obs: &[f64]) -> f64 {
    let k = m.output_len();
    let mut out = vec![0.0; k];
    m.forward(params, obs, &mut out, &mut seeded(0)).unwrap();
    out.iter().zip(loss_weights(k)).map(|(o, c)| o * c).sum()
}

/// The model's VJP of `Σ c_a out_a` against central differences (h = 1e-5), relative to the largest entry.
fn check_gradient<M: Model<f64>>(what: &str, m: &mut M, params: &[f64], obs: &[f64]) {
    let k = m.output_len();
    let c = loss_weights(k);
    let mut out = vec![0.0; k];
    let mut grad = vec![0.0; m.param_len()];
    m.forward_vjp(
        params,
        obs,
        &mut out,
        &mut |_o: &[f64], d: &mut [f64]| d.copy_from_slice(&c),
        &mut grad,
        &mut seeded(0),
    )
    .unwrap();
    let mut plain = vec![0.0; k];
    m.forward(params, obs, &mut plain, &mut seeded(0)).unwrap();
    assert_eq!(out, plain, "{what}: forward_vjp's outputs are forward's");
    let h = 1e-5;
    let fd: Vec<f64> = (0..params.len())
        .map(|i| {
            let mut p = params.to_vec();
            p[i] += h;
            let fp = loss(m, &p, obs);
            p[i] -= 2.0 * h;
            let fm = loss(m, &p, obs);
            (fp - fm) / (2.0 * h)
        })
        .collect();
    let scale = fd.iter().fold(1e-3f64, |s, x| s.max(x.abs()));
    for (i, (a, b)) in grad.iter().zip(&fd).enumerate() {
        assert!((a - b).abs() <= 1e-7 * scale, "{what}: d/dp{i} exact {a} vs finite differences {b}");
    }
}

/// Batches against one sample at a time: the same bits for outputs and gradients.
fn check_batches<M: Model<f64>>(what: &str, m: &mut M, params: &[f64], count: usize) {
    let (d, k) = (m.input_len(), m.output_len());
    let obs = observation(77, count * d, 1.5);
    let mut rng = seeded(3);
    let (mut out1, mut out2) = (vec![0.0; count * k], vec![0.0; count * k]);
    m.forward_batch(params, &obs, count, &mut out1, &mut rng).unwrap();
    OneAtATime(&mut *m).forward_batch(params, &obs, count, &mut out2, &mut seeded(3)).unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&out1), bits(&out2), "{what}: forward_batch");
    let mut seed = |i: usize, o: &[f64], g: &mut [f64]| {
        for (a, (g, o)) in g.iter_mut().zip(o).enumerate() {
            *g = o * (1.0 + (i + a) as f64 * 0.25) - 0.5;
        }
    };
    let (mut g1, mut g2) = (vec![0.0; m.param_len()], vec![0.0; m.param_len()]);
    m.forward_vjp_batch(params, &obs, count, &mut out1, &mut seed, &mut g1, &mut seeded(4)).unwrap();
    OneAtATime(&mut *m).forward_vjp_batch(params, &obs, count, &mut out2, &mut seed, &mut g2, &mut seeded(4)).unwrap();
    assert_eq!(bits(&out1), bits(&out2), "{what}: forward_vjp_batch outputs");
    assert_eq!(bits(&g1), bits(&g2), "{what}: forward_vjp_batch gradient");
}

fn group_names<M: Model<f64>>(m: &M) -> Vec<&'static str> {
    m.groups().iter().map(|g| g.name).collect()
}

fn groups_cover<M: Model<f64>>(m: &M) {
    let g = m.groups();
    assert_eq!(g[0].start, 0);
    for w in g.windows(2) {
        assert_eq!(w[0].end, w[1].start);
    }
    assert_eq!(g.last().unwrap().end, m.param_len());
    assert!(g.len() <= 4, "Adam takes at most 4 groups");
}

// ---------------------------------------------------------------------------------------------------------
// Readouts

#[test]
fn softmax_pqc_weights_start_alternating_and_share_one_observable() {
    let q = softmax_pqc(5, NoiseModel::Noiseless);
    // 4·5 λ + 4·6·3 θ + 2 w.
    assert_eq!(q.param_len(), 20 + 72 + 2);
    assert_eq!(group_names(&*q), ["lambda", "theta", "w"]);
    groups_cover(&*q);
    let mut p = vec![0.0; q.param_len()];
    q.init(&mut p, &mut seeded(1)).unwrap();
    assert_eq!(&p[92..], &[1.0, -1.0]);
    assert!(p[..20].iter().all(|&l| l == 1.0));
    assert!(p[20..92].iter().all(|&t| (0.0..std::f64::consts::PI).contains(&t)));
    let mut q = q;
    let mut z = [0.0; 2];
    q.forward(&p, &[0.1, -0.2, 0.05, 0.3], &mut z, &mut seeded(0)).unwrap();
    assert_eq!(z[0], -z[1], "one observable, weights (+1, −1)");
    let mut e = [0.0; 2];
    q.expectations(&p, &[0.1, -0.2, 0.05, 0.3], &mut e, &mut seeded(0)).unwrap();
    assert_eq!(e[0], e[1]);
    assert_eq!(z[0], e[0]);
}

#[test]
fn weighted_readout_gradient_matches_finite_differences() {
    for (name, noise) in [("noiseless", NoiseModel::Noiseless), ("depolarize 0.01", depolarize())] {
        // The shared observable twice (the tutorial's softmax-PQC), and two different ones.
        let mut q = softmax_pqc(2, noise);
        let p = params_of(&*q, 11);
        check_gradient(&format!("softmax-PQC {name}"), &mut *q, &p, &observation(5, 4, 1.0));
        let shape = Reupload { qubits: 4, layers: 2, encoding: Encoding::Tanh };
        let obs = [PauliString::parse("Z0Z1").unwrap(), PauliString::parse("Z2Z3").unwrap(), z(1)];
        let mut q = vqc(shape, Readout::Weighted, &obs, noise);
        let p = params_of(&*q, 12);
        check_gradient(&format!("weighted, three observables, {name}"), &mut *q, &p, &observation(6, 4, 1.5));
    }
}

#[test]
fn the_same_observable_twice_gives_the_gradient_of_each() {
    // Outputs (w0·E, w1·E) with E = ⟨Z0Z1Z2Z3⟩: with loss c0·z0 + c1·z1 the circuit's gradient is
    // (c0·w0 + c1·w1)·∇E — the gradient of one observable, weighted by the sum.
    let mut shared = softmax_pqc(2, depolarize());
    let shape = Reupload { qubits: 4, layers: 2, encoding: Encoding::Identity };
    let mut single = vqc(shape, Readout::Raw, &[zzzz()], depolarize());
    let p = params_of(&*shared, 13);
    let obs = observation(7, 4, 1.0);
    let (c0, c1) = (0.8, -0.3);
    let mut g = vec![0.0; shared.param_len()];
    let mut out = [0.0; 2];
    shared
        .forward_vjp(
            &p,
            &obs,
            &mut out,
            &mut |_o: &[f64], d: &mut [f64]| d.copy_from_slice(&[c0, c1]),
            &mut g,
            &mut seeded(0),
        )
        .unwrap();
    let np = single.param_len();
    let s = c0 * p[np] + c1 * p[np + 1];
    let mut g1 = vec![0.0; np];
    let mut e = [0.0];
    single
        .forward_vjp(&p[..np], &obs, &mut e, &mut |_o: &[f64], d: &mut [f64]| d[0] = s, &mut g1, &mut seeded(0))
        .unwrap();
    for i in 0..np {
        assert!((g[i] - g1[i]).abs() <= 1e-12, "d/dp{i}: {} vs {}", g[i], g1[i]);
    }
    assert_eq!((g[np], g[np + 1]), (c0 * e[0], c1 * e[0]));
}

#[test]
fn raw_readout_has_no_weights_and_exact_gradients() {
    let shape = Reupload { qubits: 4, layers: 2, encoding: Encoding::Tanh };
    let obs = [z(0), z(1), z(2), z(3)];
    for noise in [NoiseModel::Noiseless, depolarize()] {
        let mut q = vqc(shape, Readout::Raw, &obs, noise);
        assert_eq!(q.param_len(), shape.param_len());
        assert_eq!(group_names(&*q), ["lambda", "theta"]);
        let p = params_of(&*q, 14);
        let s = observation(8, 4, 1.5);
        let (mut out, mut e) = ([0.0; 4], [0.0; 4]);
        q.forward(&p, &s, &mut out, &mut seeded(0)).unwrap();
        q.expectations(&p, &s, &mut e, &mut seeded(0)).unwrap();
        assert_eq!(out, e);
        check_gradient("raw readout", &mut *q, &p, &s);
    }
}

#[test]
fn the_rescaled_readout_is_what_new_builds() {
    let shape = Reupload { qubits: 4, layers: 3, encoding: Encoding::Tanh };
    let obs = [PauliString::parse("Z0Z1").unwrap(), PauliString::parse("Z2Z3").unwrap()];
    #[inline(never)]
    fn by_new(shape: Reupload, obs: &[PauliString]) -> Box<V4> {
        Box::new(V4::new(shape, obs, depolarize(), Estimator::Exact).unwrap())
    }
    let a = by_new(shape, &obs);
    let b = vqc(shape, Readout::Rescaled, &obs, depolarize());
    assert_eq!(a.readout(), Readout::Rescaled);
    assert_eq!(*a.shape(), VqcShape::Reupload(shape));
    assert_eq!(group_names(&*a), ["lambda", "theta", "w"]);
    let (mut pa, mut pb) = (vec![0.0; a.param_len()], vec![0.0; b.param_len()]);
    a.init(&mut pa, &mut seeded(2)).unwrap();
    b.init(&mut pb, &mut seeded(2)).unwrap();
    assert_eq!(pa, pb);
    assert!(pa[pa.len() - 2..].iter().all(|&w| w == 1.0));
}

// ---------------------------------------------------------------------------------------------------------
// Seed 002's hybrid circuit

#[test]
fn hqc_gradients_match_finite_differences_under_depolarizing_noise() {
    for readout in [Readout::Raw, Readout::Weighted] {
        let shape = Hqc { qubits: 4, layers: 2 };
        let obs = [z(0), z(1), PauliString::parse("Z2Z3").unwrap()];
        let mut q = vqc(shape, readout, &obs, depolarize());
        let p = params_of(&*q, 15);
        let s = observation(9, 4, 1.0);
        check_gradient(&format!("HQC {readout:?}, depolarize 0.01"), &mut *q, &p, &s);
        // The compiled engine against the reference tapes on the same circuit.
        let mut reference = vqc(shape, readout, &obs, depolarize());
        reference.set_reference_engines(true);
        let (mut o1, mut o2) = ([0.0; 3], [0.0; 3]);
        let (mut g1, mut g2) = (vec![0.0; q.param_len()], vec![0.0; q.param_len()]);
        let c = loss_weights(3);
        let mut lg = |_o: &[f64], d: &mut [f64]| d.copy_from_slice(&c);
        q.forward_vjp(&p, &s, &mut o1, &mut lg, &mut g1, &mut seeded(0)).unwrap();
        reference.forward_vjp(&p, &s, &mut o2, &mut lg, &mut g2, &mut seeded(0)).unwrap();
        for (a, b) in o1.iter().zip(&o2).chain(g1.iter().zip(&g2)) {
            assert!((a - b).abs() <= 1e-12, "compiled {a} vs reference {b}");
        }
    }
}

#[test]
fn hqc_groups_and_initialisation() {
    let q = vqc(Hqc::SEED_002, Readout::Weighted, &[zzzz(), zzzz()], depolarize());
    assert_eq!(group_names(&*q), ["lambda", "phi", "theta", "w"]);
    groups_cover(&*q);
    assert_eq!(q.param_len(), 156);
    assert_eq!(q.circuit().moments(), 63);
    let mut p = vec![0.0; q.param_len()];
    q.init(&mut p, &mut seeded(3)).unwrap();
    assert!(p[..28].iter().all(|&l| l == 1.0));
    assert!(p[28..154].iter().all(|&t| t > 0.0 && t < std::f64::consts::PI));
    assert_eq!(&p[154..], &[1.0, -1.0]);
    // Fewer than 2 qubits has nothing to entangle; a circuit too big for CAP is refused.
    assert!(Vqc::<f64, 2, 4, 256>::with_circuit(
        Hqc { qubits: 1, layers: 2 }.into(),
        Readout::Raw,
        &[z(0)],
        NoiseModel::Noiseless,
        Estimator::Exact
    )
    .is_err());
    let small = Vqc::<f64, 16, 4, 128>::with_circuit(
        Hqc::SEED_002.into(),
        Readout::Raw,
        &[z(0)],
        NoiseModel::Noiseless,
        Estimator::Exact,
    );
    assert_eq!(small.err(), Some(Error::CapacityExceeded { capacity: 128 }));
}

#[test]
fn hqc_batches_are_one_at_a_time() {
    for noise in [NoiseModel::Noiseless, depolarize()] {
        let mut q = hqc_features(3, noise);
        let p = params_of(&*q, 16);
        check_batches("HQC features", &mut *q, &p, 7);
    }
}

// ---------------------------------------------------------------------------------------------------------
// The dense head

#[test]
fn seed_002_parameter_counts() {
    let mut q = hqc_features(7, NoiseModel::Noiseless);
    let reinforce = DenseHead::new(&mut *q, 2).unwrap();
    assert_eq!(reinforce.param_len(), 164);
    assert_eq!(group_names(&reinforce), ["lambda", "phi", "theta", "head"]);
    groups_cover(&reinforce);
    let mut q = hqc_features(7, NoiseModel::Noiseless);
    let actor_critic = DenseHead::actor_critic(&mut *q, 2).unwrap();
    assert_eq!(actor_critic.param_len(), 169);
    assert_eq!(actor_critic.output_len(), 3);
    // The classical twins: 4-12(tanh)-2 and a shared 12-unit layer with policy (2) and value (1) outputs,
    // 60 + 26 + 13 = 99 (seed 002's text says 89 but its own breakdown sums to 99).
    let mlp = |outputs| MlpShape { inputs: 4, hidden: [12, 0], outputs, activation: Activation::Tanh };
    assert_eq!(mlp(2).param_len(), 86);
    assert_eq!(mlp(3).param_len(), 60 + 26 + 13);
    assert_eq!(Mlp::<f64, 16>::new(mlp(3)).unwrap().param_len(), 99);
}

#[test]
fn dense_head_initialisation_is_keras_glorot_with_zero_bias() {
    let mut q = hqc_features(2, NoiseModel::Noiseless);
    let head = DenseHead::actor_critic(&mut *q, 2).unwrap();
    // Two Keras layers: policy U(±√(6/(4+2))) = U(±1), value U(±√(6/(4+1))).
    let (lp, lv) = ((6.0f64 / 6.0).sqrt(), (6.0f64 / 5.0).sqrt());
    let (mut max_policy, mut max_value) = (0.0f64, 0.0f64);
    for seed in 0..40 {
        let mut p = vec![0.0; head.param_len()];
        head.init(&mut p, &mut seeded(seed)).unwrap();
        let h = head.head_offset();
        let (policy, value, bias) = (&p[h..h + 8], &p[h + 8..h + 12], &p[h + 12..]);
        max_policy = policy.iter().fold(max_policy, |m, w| m.max(w.abs()));
        max_value = value.iter().fold(max_value, |m, w| m.max(w.abs()));
        assert_eq!(bias, &[0.0; 3]);
    }
    assert!(max_policy <= lp && max_policy > 0.9 * lp, "{max_policy}");
    assert!(max_value <= lv && max_value > lp, "{max_value}");
}

#[test]
fn dense_head_gradients_match_finite_differences() {
    // Over a noisy HQC (seed 002's actor-critic shape, fewer layers) and a noisy softmax-PQC.
    let mut q = hqc_features(2, depolarize());
    let mut ac = DenseHead::actor_critic(&mut *q, 2).unwrap();
    let p = params_of(&ac, 17);
    check_gradient("dense head on a noisy HQC", &mut ac, &p, &observation(10, 4, 1.0));
    let mut pqc = softmax_pqc(2, depolarize());
    let mut on_pqc = DenseHead::new(&mut *pqc, 3).unwrap();
    let p = params_of(&on_pqc, 18);
    check_gradient("dense head on a noisy softmax-PQC", &mut on_pqc, &p, &observation(11, 4, 1.0));
    // Over an MLP.
    let shape = MlpShape { inputs: 4, hidden: [12, 0], outputs: 5, activation: Activation::Tanh };
    let mut on_mlp = DenseHead::new(Mlp::<f64, 16>::new(shape).unwrap(), 3).unwrap();
    let p = params_of(&on_mlp, 19);
    assert_eq!(group_names(&on_mlp), ["weights", "head"]);
    check_gradient("dense head on an MLP", &mut on_mlp, &p, &observation(12, 4, 1.5));
}

#[test]
fn dense_head_batches_are_one_at_a_time() {
    for noise in [NoiseModel::Noiseless, depolarize()] {
        let mut q = hqc_features(2, noise);
        let mut head = DenseHead::actor_critic(&mut *q, 2).unwrap();
        let p = params_of(&head, 20);
        // More samples than one chunk of the head.
        check_batches("dense head", &mut head, &p, 19);
    }
    let shape = MlpShape { inputs: 4, hidden: [12, 0], outputs: 4, activation: Activation::Tanh };
    let mut on_mlp = DenseHead::new(Mlp::<f64, 16>::new(shape).unwrap(), 2).unwrap();
    let p = params_of(&on_mlp, 21);
    check_batches("dense head on an MLP", &mut on_mlp, &p, 5);
}

#[test]
fn dense_head_refuses_bad_sizes_and_lengths() {
    let mut q = hqc_features(1, NoiseModel::Noiseless);
    assert_eq!(DenseHead::new(&mut *q, 0).err(), Some(Error::ZeroCount));
    // Up to MAX_HEAD_OUTPUTS outputs (a C51 head has actions × atoms of them), not MAX_OUTPUTS.
    assert!(DenseHead::new(&mut *q, MAX_OUTPUTS + 1).is_ok());
    let too_many = DenseHead::new(&mut *q, MAX_HEAD_OUTPUTS + 1).err();
    assert_eq!(too_many, Some(Error::CapacityExceeded { capacity: MAX_HEAD_OUTPUTS }));
    assert_eq!(DenseHead::actor_critic(&mut *q, 0).err(), Some(Error::ZeroCount));
    let mut head = DenseHead::new(&mut *q, 2).unwrap();
    let p = params_of(&head, 22);
    let mut out = [0.0; 2];
    let short = &p[..p.len() - 1];
    assert!(matches!(head.forward(short, &[0.0; 4], &mut out, &mut seeded(0)), Err(Error::LengthMismatch { .. })));
    assert!(matches!(head.forward(&p, &[0.0; 3], &mut out, &mut seeded(0)), Err(Error::LengthMismatch { .. })));
    assert!(matches!(head.forward(&p, &[0.0; 4], &mut out[..1], &mut seeded(0)), Err(Error::LengthMismatch { .. })));
    assert_eq!(head.forward(&p, &[f64::NAN, 0.0, 0.0, 0.0], &mut out, &mut seeded(0)), Err(Error::NonFinite));
    let mut g = vec![0.0; p.len() + 1];
    let r = head.forward_vjp(&p, &[0.0; 4], &mut out, &mut |_o: &[f64], _d: &mut [f64]| {}, &mut g, &mut seeded(0));
    assert!(matches!(r, Err(Error::LengthMismatch { .. })));
}

// ---------------------------------------------------------------------------------------------------------
// Input scaling

#[test]
fn scaled_input_divides_by_the_bounds() {
    let mut inner = softmax_pqc(2, depolarize());
    let mut scaled = ScaledInput::new(&mut *inner, &CARTPOLE_BOUNDS).unwrap();
    let mut plain = softmax_pqc(2, depolarize());
    let p = params_of(&scaled, 23);
    let s = [0.3, -1.2, 0.05, 0.9];
    let divided: Vec<f64> = s.iter().zip(CARTPOLE_BOUNDS).map(|(x, b)| x / b).collect();
    let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
    scaled.forward(&p, &s, &mut a, &mut seeded(0)).unwrap();
    plain.forward(&p, &divided, &mut b, &mut seeded(0)).unwrap();
    assert_eq!(a, b);
    assert_eq!(scaled.groups(), plain.groups());
    check_gradient("scaled input", &mut scaled, &p, &s);
    check_batches("scaled input", &mut scaled, &p, 11);
    let mut inner = softmax_pqc(2, NoiseModel::Noiseless);
    let mut noiseless = ScaledInput::new(&mut *inner, &CARTPOLE_BOUNDS).unwrap();
    check_batches("scaled input, noiseless", &mut noiseless, &p, 11);
}

#[test]
fn scaled_input_refuses_bad_bounds() {
    for bad in
        [[2.4, 0.0, 0.21, 2.5], [2.4, -1.0, 0.21, 2.5], [2.4, f64::INFINITY, 0.21, 2.5], [f64::NAN, 1.0, 1.0, 1.0]]
    {
        let mut q = softmax_pqc(1, NoiseModel::Noiseless);
        let r = ScaledInput::new(&mut *q, &bad);
        assert!(matches!(r.err(), Some(Error::InvalidHyperparameter { name: "bound", .. })), "{bad:?}");
    }
    let mut q = softmax_pqc(1, NoiseModel::Noiseless);
    let r = ScaledInput::new(&mut *q, &[1.0, 2.0]);
    assert!(matches!(r.err(), Some(Error::LengthMismatch { got: 2, expected: 4 })));
    let mut m = ScaledInput::new(&mut *q, &CARTPOLE_BOUNDS).unwrap();
    let p = params_of(&m, 24);
    assert!(m.forward(&p, &[0.0; 5], &mut [0.0; 2], &mut seeded(0)).is_err());
}

#[test]
fn more_than_eight_outputs_and_observables() {
    // Sixteen outputs through a head (e.g. return atoms), and twelve observables read from one circuit.
    let mut q = hqc_features(1, NoiseModel::Noiseless);
    let mut head = DenseHead::new(&mut *q, MAX_OUTPUTS).unwrap();
    let p = params_of(&head, 25);
    check_gradient("16-output head", &mut head, &p, &observation(13, 4, 1.0));
    let many: Vec<PauliString> = (0..12)
        .map(|i| {
            if i < 4 {
                z(i)
            } else {
                PauliString::parse(["Z0Z1", "Z1Z2", "Z2Z3", "Z0Z3", "X0", "X1", "Y2", "X3"][i - 4]).unwrap()
            }
        })
        .collect();
    let mut wide = vqc(Hqc { qubits: 4, layers: 2 }, Readout::Weighted, &many, depolarize());
    let p = params_of(&*wide, 26);
    check_gradient("12 observables", &mut *wide, &p, &observation(14, 4, 1.0));
}
