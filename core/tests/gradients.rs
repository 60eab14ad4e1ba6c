//! Every gradient against central finite differences (f64, 1e-7 relative), and parameter shift against the
//! exact reverse mode (1e-10).

use decohere_core::grad::{parameter_shift_density, parameter_shift_trajectories, DensityTape, StateTape};
use decohere_core::sim::rng::{seeded, uniform};
use decohere_core::StateVector;
use decohere_core::{
    Angle, Channel, Circuit, DensityMatrix, Encoding, GateKind, HardwareNoise, NoiseModel, PauliString, Problem,
    QuantumState, TrajectoryTape,
};

const CAP: usize = 128;
const N: usize = 3;
const D: usize = 8;

/// A circuit with every parametrised gate kind and every angle source, plus fixed gates between.
fn circuit() -> (Circuit<f64, CAP>, Vec<f64>, Vec<f64>) {
    let mut c = Circuit::new(N).unwrap();
    let mut p = 0u16;
    let mut next = || {
        p += 1;
        Angle::Param(p - 1)
    };
    for layer in 0..3 {
        for q in 0..N {
            c.append(GateKind::Rx, &[q], next()).unwrap();
            c.append(GateKind::Ry, &[q], next()).unwrap();
            c.append(GateKind::Rz, &[q], next()).unwrap();
        }
        c.append(GateKind::Cz, &[0, 1], Angle::Fixed(0.0)).unwrap();
        c.append(GateKind::Cnot, &[1, 2], Angle::Fixed(0.0)).unwrap();
        c.append(GateKind::CPhase, &[2, 0], next()).unwrap();
        c.append(GateKind::H, &[1], Angle::Fixed(0.0)).unwrap();
        c.append(GateKind::S, &[0], Angle::Fixed(0.0)).unwrap();
        let enc = [Encoding::Tanh, Encoding::Arctan, Encoding::Identity][layer];
        for q in 0..N {
            c.append(
                GateKind::Rx,
                &[q],
                Angle::Encoded { input: q as u16, scale: next_scale(layer, q), encoding: enc },
            )
            .unwrap();
        }
    }
    let n_params = c.param_len();
    let mut rng = seeded(7);
    let params: Vec<f64> = (0..n_params).map(|_| uniform(&mut rng, -3.0, 3.0)).collect();
    let inputs: Vec<f64> = (0..N).map(|_| uniform(&mut rng, -1.5, 1.5)).collect();
    (c, params, inputs)
}

fn next_scale(layer: usize, q: usize) -> u16 {
    (100 + layer * N + q) as u16
}

fn observables() -> Vec<PauliString> {
    ["Z0", "Z0Z1", "X1Y2", "Y0Z2", "X0X1X2"].iter().map(|s| PauliString::parse(s).unwrap()).collect()
}

const WEIGHTS: [f64; 5] = [0.7, -1.3, 0.4, 1.1, -0.6];

fn noise_models() -> Vec<(&'static str, NoiseModel<f64>)> {
    vec![
        ("noiseless", NoiseModel::Noiseless),
        ("per_moment depolarize", NoiseModel::PerMoment(Channel::depolarize(0.05).unwrap())),
        ("per_moment amplitude_damp", NoiseModel::PerMoment(Channel::amplitude_damp(0.07).unwrap())),
        ("per_moment phase_damp", NoiseModel::PerMoment(Channel::phase_damp(0.09).unwrap())),
        ("per_moment bit_flip", NoiseModel::PerMoment(Channel::bit_flip(0.04).unwrap())),
        ("per_moment pauli", NoiseModel::PerMoment(Channel::pauli(0.02, 0.05, 0.03).unwrap())),
        ("per_gate depolarize", NoiseModel::per_gate(Channel::depolarize(0.03).unwrap(), None).unwrap()),
        (
            "per_gate depolarize + depolarize2",
            NoiseModel::per_gate(Channel::amplitude_damp(0.02).unwrap(), Some(Channel::depolarize2(0.06).unwrap()))
                .unwrap(),
        ),
        ("hardware, strong", strong_hardware(Channel::amplitude_damp(0.08).unwrap())),
        ("hardware, defaults × 20", NoiseModel::hardware(20.0).unwrap()),
    ]
}

/// Hardware-like noise strong enough that the order of channels meeting on a qubit shows in every number:
/// a gate error, then `idle`, then (after the last moment) a readout flip.
fn strong_hardware(idle: Channel<f64>) -> NoiseModel<f64> {
    NoiseModel::Hardware(HardwareNoise {
        single: Channel::depolarize(0.04).unwrap(),
        pair: Channel::depolarize2(0.07).unwrap(),
        idle,
        readout: Channel::bit_flip(0.05).unwrap(),
    })
}

/// The same with a Pauli idling error, so trajectories can be recorded and replayed.
fn pauli_hardware() -> NoiseModel<f64> {
    strong_hardware(Channel::pauli(0.02, 0.01, 0.03).unwrap())
}

fn loss_density(c: &Circuit<f64, CAP>, params: &[f64], inputs: &[f64], noise: &NoiseModel<f64>) -> f64 {
    let mut rho = DensityMatrix::<f64, D>::new();
    c.run_density(&mut rho, params, inputs, noise).unwrap();
    observables().iter().zip(WEIGHTS).map(|(o, w)| w * rho.expectation(o).unwrap()).sum()
}

fn finite_difference(params: &[f64], f: impl Fn(&[f64]) -> f64) -> Vec<f64> {
    let h = 1e-5;
    (0..params.len())
        .map(|i| {
            let mut p = params.to_vec();
            p[i] += h;
            let fp = f(&p);
            p[i] -= 2.0 * h;
            let fm = f(&p);
            (fp - fm) / (2.0 * h)
        })
        .collect()
}

fn assert_close(what: &str, exact: &[f64], reference: &[f64], rel: f64) {
    let scale = reference.iter().fold(1e-3f64, |m, x| m.max(x.abs()));
    for (i, (a, b)) in exact.iter().zip(reference).enumerate() {
        assert!((a - b).abs() <= rel * scale, "{what}: d/dp{i} exact {a} vs reference {b}");
    }
}

fn density_gradient<const K: usize>(
    c: &Circuit<f64, CAP>,
    params: &[f64],
    inputs: &[f64],
    noise: &NoiseModel<f64>,
) -> Vec<f64> {
    let mut tape = Box::new(DensityTape::<f64, D, K>::new());
    let mut out = [0.0; 5];
    tape.forward(&Problem::new(c, params, inputs, noise, &observables()), &mut out).unwrap();
    let mut grad = vec![0.0; params.len()];
    tape.backward(&Problem::new(c, params, inputs, noise, &observables()), &WEIGHTS, &mut grad).unwrap();
    grad
}

#[test]
fn density_matrix_gradients_match_finite_differences() {
    let (c, params, inputs) = circuit();
    for (name, noise) in noise_models() {
        let fd = finite_difference(&params, |p| loss_density(&c, p, &inputs, &noise));
        // Every moment checkpointed, and few checkpoints (states recomputed between them): same result.
        let full = density_gradient::<64>(&c, &params, &inputs, &noise);
        let sparse = density_gradient::<3>(&c, &params, &inputs, &noise);
        let one = density_gradient::<1>(&c, &params, &inputs, &noise);
        assert_close(name, &full, &fd, 1e-7);
        assert_close(name, &sparse, &full, 1e-12);
        assert_close(name, &one, &full, 1e-12);
    }
}

#[test]
fn statevector_adjoint_matches_finite_differences() {
    let (c, params, inputs) = circuit();
    let fd = finite_difference(&params, |p| loss_density(&c, p, &inputs, &NoiseModel::Noiseless));
    let mut tape = StateTape::<f64, D>::new();
    let mut out = [0.0; 5];
    tape.forward(&Problem::noiseless(&c, &params, &inputs, &observables()), &mut out).unwrap();
    let mut grad = vec![0.0; params.len()];
    tape.backward(&Problem::noiseless(&c, &params, &inputs, &observables()), &WEIGHTS, &mut grad).unwrap();
    assert_close("statevector adjoint", &grad, &fd, 1e-7);
}

#[test]
fn trajectory_gradient_is_exact_for_its_drawn_paulis() {
    let (c, params, inputs) = circuit();
    let per_gate =
        NoiseModel::per_gate(Channel::depolarize(0.2).unwrap(), Some(Channel::depolarize2(0.3).unwrap())).unwrap();
    for noise in [per_gate, pauli_hardware()] {
        exact_for_drawn_paulis(&c, &params, &inputs, &noise);
    }
}

fn exact_for_drawn_paulis(c: &Circuit<f64, CAP>, params: &[f64], inputs: &[f64], noise: &NoiseModel<f64>) {
    let (c, params, inputs, noise) = (c.clone(), params.to_vec(), inputs.to_vec(), *noise);
    // The same seed draws the same Paulis, so the loss of one trajectory is a smooth function of the params.
    let loss = |p: &[f64]| {
        let mut tape = StateTape::<f64, D>::new();
        let mut out = [0.0; 5];
        tape.forward_trajectory(&Problem::new(&c, p, &inputs, &noise, &observables()), &mut seeded(11), &mut out)
            .unwrap();
        out.iter().zip(WEIGHTS).map(|(o, w)| o * w).sum::<f64>()
    };
    let fd = finite_difference(&params, loss);
    let mut tape = StateTape::<f64, D>::new();
    let mut out = [0.0; 5];
    tape.forward_trajectory(&Problem::new(&c, &params, &inputs, &noise, &observables()), &mut seeded(11), &mut out)
        .unwrap();
    let mut grad = vec![0.0; params.len()];
    tape.backward(&Problem::noiseless(&c, &params, &inputs, &observables()), &WEIGHTS, &mut grad).unwrap();
    assert_close("trajectory adjoint", &grad, &fd, 1e-7);
}

/// The shared-prefix tape gives what trajectory-by-trajectory runs give, for the same random stream: its mean
/// to rounding and the gradient of that mean. Strong noise (many trajectories with Paulis, some without) and
/// both one segment per moment (K = 64) and long segments (K = 3) are covered.
#[test]
fn trajectory_tape_matches_one_by_one_trajectories() {
    let (c, params, inputs) = circuit();
    const R: u32 = 40;
    for noise in [
        NoiseModel::PerMoment(Channel::depolarize(0.01).unwrap()),
        NoiseModel::per_gate(Channel::bit_flip(0.02).unwrap(), Some(Channel::depolarize2(0.05).unwrap())).unwrap(),
        pauli_hardware(),
    ] {
        // Trajectory by trajectory: the mean and the summed adjoints of each replayed trajectory.
        let mut one = StateTape::<f64, D>::new();
        let (mut mean, mut grad_ref) = ([0.0; 5], vec![0.0; params.len()]);
        let mut rng = seeded(5);
        for _ in 0..R {
            let mut out = [0.0; 5];
            one.forward_trajectory(&Problem::new(&c, &params, &inputs, &noise, &observables()), &mut rng, &mut out)
                .unwrap();
            let w: Vec<f64> = WEIGHTS.iter().map(|w| w / R as f64).collect();
            one.backward(&Problem::noiseless(&c, &params, &inputs, &observables()), &w, &mut grad_ref).unwrap();
            mean.iter_mut().zip(out).for_each(|(m, o)| *m += o / R as f64);
        }
        fn check<const K: usize>(
            c: &Circuit<f64, CAP>,
            params: &[f64],
            inputs: &[f64],
            noise: &NoiseModel<f64>,
            mean: &[f64],
            grad_ref: &[f64],
        ) {
            let mut tape = TrajectoryTape::<f64, D, K, CAP>::new();
            let mut out = [0.0; 5];
            tape.forward(&Problem::new(c, params, inputs, noise, &observables()), R, &mut seeded(5), &mut out).unwrap();
            for (a, b) in out.iter().zip(mean) {
                assert!((a - b).abs() < 1e-12, "K = {K}: mean {a} vs one by one {b}");
            }
            let mut grad = vec![0.0; params.len()];
            tape.backward(
                &Problem::new(c, params, inputs, noise, &observables()),
                &WEIGHTS,
                R,
                &mut seeded(5),
                &mut grad,
            )
            .unwrap();
            assert_close("trajectory tape vs one by one", &grad, grad_ref, 1e-11);
        }
        check::<64>(&c, &params, &inputs, &noise, &mean, &grad_ref);
        check::<3>(&c, &params, &inputs, &noise, &mean, &grad_ref);
        check::<1>(&c, &params, &inputs, &noise, &mean, &grad_ref);
    }
}

#[test]
fn trajectory_tape_gradient_matches_finite_differences() {
    let (c, params, inputs) = circuit();
    let noise = NoiseModel::PerMoment(Channel::depolarize(0.02).unwrap());
    let loss = |p: &[f64]| {
        let mut tape = TrajectoryTape::<f64, D, 4, CAP>::new();
        let mut out = [0.0; 5];
        tape.forward(&Problem::new(&c, p, &inputs, &noise, &observables()), 25, &mut seeded(3), &mut out).unwrap();
        out.iter().zip(WEIGHTS).map(|(o, w)| o * w).sum::<f64>()
    };
    let fd = finite_difference(&params, loss);
    let mut tape = TrajectoryTape::<f64, D, 4, CAP>::new();
    let mut grad = vec![0.0; params.len()];
    tape.backward(&Problem::new(&c, &params, &inputs, &noise, &observables()), &WEIGHTS, 25, &mut seeded(3), &mut grad)
        .unwrap();
    assert_close("trajectory tape", &grad, &fd, 1e-7);
    // Quantum jumps are not Pauli draws: refused, not approximated.
    let damp = NoiseModel::PerMoment(Channel::amplitude_damp(0.1).unwrap());
    let mut out = [0.0; 5];
    let r = tape.forward(&Problem::new(&c, &params, &inputs, &damp, &observables()), 4, &mut seeded(3), &mut out);
    assert_eq!(r, Err(decohere_core::Error::UnsupportedChannel));
    assert_eq!(
        tape.forward(&Problem::new(&c, &params, &inputs, &noise, &observables()), 0, &mut seeded(3), &mut out),
        Err(decohere_core::Error::ZeroCount)
    );
    // A tape sized for fewer gates than the circuit has refuses it.
    let mut small = TrajectoryTape::<f64, D, 4, 8>::new();
    assert_eq!(
        small.forward(&Problem::new(&c, &params, &inputs, &noise, &observables()), 4, &mut seeded(3), &mut out),
        Err(decohere_core::Error::CapacityExceeded { capacity: 8 })
    );
}

#[test]
fn trajectory_gradient_refuses_non_pauli_noise() {
    let (c, params, inputs) = circuit();
    let noise = NoiseModel::PerMoment(Channel::amplitude_damp(0.1).unwrap());
    let mut tape = StateTape::<f64, D>::new();
    let mut out = [0.0; 5];
    tape.forward_trajectory(&Problem::new(&c, &params, &inputs, &noise, &observables()), &mut seeded(1), &mut out)
        .unwrap();
    let mut grad = vec![0.0; params.len()];
    let r = tape.backward(&Problem::noiseless(&c, &params, &inputs, &observables()), &WEIGHTS, &mut grad);
    assert_eq!(r, Err(decohere_core::Error::UnsupportedChannel));
}

#[test]
fn parameter_shift_matches_exact_gradient() {
    let (c, params, inputs) = circuit();
    for (name, noise) in noise_models() {
        let exact = density_gradient::<64>(&c, &params, &inputs, &noise);
        let mut rho = DensityMatrix::<f64, D>::new();
        let mut grad = vec![0.0; params.len()];
        let obs = observables();
        parameter_shift_density(&c, &params, &inputs, &noise, &mut rho, &mut grad, |r| {
            obs.iter().zip(WEIGHTS).map(|(o, w)| w * r.expectation(o).unwrap()).sum()
        })
        .unwrap();
        assert_close(name, &grad, &exact, 1e-10);
    }
}

/// TFQ's noisy gradient: parameter shift from trajectories. Without noise one trajectory is the exact state,
/// so it equals the exact gradient to rounding; with noise it is unbiased — from 20 000 trajectories per
/// shifted run it lies within 5 standard errors of the exact gradient in every component. Each shifted mean
/// has a standard error of at most Σ|w|/√R; a parameter's component adds `c·∂φ/∂θ` times the difference of
/// two such means for each gate it drives (the bound below sums those factors from the exact run of the rule
/// on the density matrix with unit estimates).
#[test]
fn trajectory_parameter_shift_is_unbiased() {
    let (c, params, inputs) = circuit();
    let obs = observables();
    let mut psi = StateVector::<f64, D>::new();
    let exact = density_gradient::<64>(&c, &params, &inputs, &NoiseModel::Noiseless);
    let mut grad = vec![0.0; params.len()];
    let noiseless = NoiseModel::Noiseless;
    parameter_shift_trajectories(
        &c,
        &params,
        &inputs,
        &noiseless,
        &obs,
        &WEIGHTS,
        1,
        &mut psi,
        &mut seeded(1),
        &mut grad,
    )
    .unwrap();
    assert_close("noiseless", &grad, &exact, 1e-10);
    // Per component: Σ over its gates of |c·∂φ/∂θ|, from the rule's own accumulation with both estimates ±1/2.
    let mut factor = vec![0.0; params.len()];
    let mut rho = DensityMatrix::<f64, D>::new();
    let mut flip = false;
    parameter_shift_density(&c, &params, &inputs, &noiseless, &mut rho, &mut factor, |_| {
        flip = !flip;
        if flip {
            0.5
        } else {
            -0.5
        }
    })
    .unwrap();
    let r = 20_000;
    let se = WEIGHTS.iter().map(|w| w.abs()).sum::<f64>() / f64::from(r).sqrt() * 2f64.sqrt();
    let models = ["per_moment depolarize", "per_moment amplitude_damp"];
    for (name, noise) in noise_models().into_iter().filter(|(n, _)| models.contains(n)) {
        let exact = density_gradient::<64>(&c, &params, &inputs, &noise);
        let mut g = vec![0.0; params.len()];
        parameter_shift_trajectories(&c, &params, &inputs, &noise, &obs, &WEIGHTS, r, &mut psi, &mut seeded(7), &mut g)
            .unwrap();
        for (i, ((g, e), f)) in g.iter().zip(&exact).zip(&factor).enumerate() {
            let bound = 5.0 * se * f.abs().max(1e-12);
            assert!((g - e).abs() <= bound, "{name}: component {i}: {g} against exact {e} (bound {bound})");
        }
    }
    let e = parameter_shift_trajectories(
        &c,
        &params,
        &inputs,
        &noiseless,
        &obs,
        &WEIGHTS,
        0,
        &mut psi,
        &mut seeded(1),
        &mut grad,
    );
    assert_eq!(e, Err(decohere_core::Error::ZeroCount));
}

/// One reverse sweep gives each gate's shifted expectations: through the identity they sum to the exact gradient,
/// and through a non-linear `estimate` (standing in for a shot draw, which only sees the value) they give what
/// gate-by-gate parameter shift gives, so every shifted value itself is right. Checkpoints sparse and full.
#[test]
fn shift_sweep_matches_gate_by_gate_parameter_shift() {
    let (c, params, inputs) = circuit();
    let obs = observables();
    let h = |x: f64| x * x * x + 0.3 * x;
    fn sweep<const K: usize>(
        c: &Circuit<f64, CAP>,
        params: &[f64],
        inputs: &[f64],
        noise: &NoiseModel<f64>,
        estimate: impl Fn(f64) -> f64,
    ) -> Vec<f64> {
        let mut tape = DensityTape::<f64, D, K>::new();
        let mut out = [0.0; 5];
        let obs = observables();
        let problem = Problem::new(c, params, inputs, noise, &obs);
        tape.forward(&problem, &mut out).unwrap();
        let mut grad = vec![0.0; params.len()];
        tape.shift_gradient(&problem, &WEIGHTS, &mut grad, |_, x| estimate(x)).unwrap();
        grad
    }
    for (name, noise) in noise_models() {
        let exact = density_gradient::<64>(&c, &params, &inputs, &noise);
        assert_close(name, &sweep::<64>(&c, &params, &inputs, &noise, |x| x), &exact, 1e-10);
        let mut rho = DensityMatrix::<f64, D>::new();
        let mut reference = vec![0.0; params.len()];
        parameter_shift_density(&c, &params, &inputs, &noise, &mut rho, &mut reference, |r| {
            obs.iter().zip(WEIGHTS).map(|(o, w)| w * h(r.expectation(o).unwrap())).sum()
        })
        .unwrap();
        assert_close(name, &sweep::<64>(&c, &params, &inputs, &noise, h), &reference, 1e-10);
        assert_close(name, &sweep::<3>(&c, &params, &inputs, &noise, h), &reference, 1e-10);
    }
}

/// A backward pass needs its forward pass: refused before any, and after the one it consumed.
#[test]
fn statevector_backward_needs_a_forward_pass() {
    let (c, params, inputs) = circuit();
    let mut tape = StateTape::<f64, D>::new();
    let mut grad = vec![0.0; params.len()];
    let no_forward = Err(decohere_core::Error::NoForwardPass);
    assert_eq!(
        tape.backward(&Problem::noiseless(&c, &params, &inputs, &observables()), &WEIGHTS, &mut grad),
        no_forward
    );
    let mut out = [0.0; 5];
    tape.forward(&Problem::noiseless(&c, &params, &inputs, &observables()), &mut out).unwrap();
    tape.backward(&Problem::noiseless(&c, &params, &inputs, &observables()), &WEIGHTS, &mut grad).unwrap();
    assert_eq!(
        tape.backward(&Problem::noiseless(&c, &params, &inputs, &observables()), &WEIGHTS, &mut grad),
        no_forward
    );
}
