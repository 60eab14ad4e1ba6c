//! The fast engines against the reference ones: random circuits with every gate, angle source, channel and
//! placement on 1–5 qubits give the same expectations and gradients as `DensityTape` / `StateTape` (1e-12 in
//! f64, 1e-5 in f32), with any number of checkpoints; and `Vqc` gives the reference results.
#![cfg(feature = "fast")]

use decohere_core::fast::pauli::{BatchPauliTape, PauliProgram, PauliTape};
use decohere_core::fast::statevector::{BatchStateTape, FastStateTape, StateProgram};
use decohere_core::grad::{DensityTape, StateTape};
use decohere_core::sim::complex::{c, Mat2};
use decohere_core::sim::rng::{below, seeded, uniform, DefaultRng};
use decohere_core::{
    Angle, Channel, Circuit, Encoding, Estimator, GateKind, HardwareNoise, Model, NoiseModel, PauliString, Problem,
    Real, Reupload, Vqc,
};

const CAP: usize = 128;

fn unitary<T: Real>(rng: &mut DefaultRng) -> Mat2<T> {
    // e^{iφ}·RZ(a)·RY(b)·RZ(d).
    let (a, b, d, phi): (f64, f64, f64, f64) =
        (uniform(rng, -3.0, 3.0), uniform(rng, -3.0, 3.0), uniform(rng, -3.0, 3.0), uniform(rng, -3.0, 3.0));
    let (cb, sb) = ((b / 2.0).cos(), (b / 2.0).sin());
    let e = |x: f64| c(T::of(x.cos()), T::of(x.sin()));
    let m = |z: num_complex::Complex<T>, r: f64| z * T::of(r);
    [
        [m(e(phi - a / 2.0 - d / 2.0), cb), m(e(phi - a / 2.0 + d / 2.0), -sb)],
        [m(e(phi + a / 2.0 - d / 2.0), sb), m(e(phi + a / 2.0 + d / 2.0), cb)],
    ]
}

fn angle<T: Real>(rng: &mut DefaultRng, n_params: &mut u16, n_inputs: usize) -> Angle<T> {
    match below(rng, 3) {
        0 => Angle::Fixed(T::of(uniform(rng, -3.0, 3.0))),
        1 => {
            *n_params += 1;
            // Parameters are shared now and then.
            Angle::Param(if *n_params > 2 && below(rng, 4) == 0 {
                below(rng, *n_params as usize) as u16
            } else {
                *n_params - 1
            })
        }
        _ => {
            *n_params += 1;
            let encoding = [Encoding::Tanh, Encoding::Arctan, Encoding::Identity][below(rng, 3)];
            Angle::Encoded { input: below(rng, n_inputs) as u16, scale: *n_params - 1, encoding }
        }
    }
}

/// A random circuit on `n` qubits with every gate kind and angle source.
fn random_circuit<T: Real>(n: usize, gates: usize, rng: &mut DefaultRng) -> (Circuit<T, CAP>, Vec<T>, Vec<T>) {
    let mut c = Circuit::new(n).unwrap();
    let mut np = 0u16;
    let n_inputs = n;
    for _ in 0..gates {
        if below(rng, 8) == 0 {
            c.new_moment();
        }
        let q = below(rng, n);
        let two = n >= 2 && below(rng, 3) == 0;
        if two {
            let mut r = below(rng, n - 1);
            if r >= q {
                r += 1;
            }
            match below(rng, 3) {
                0 => c.append(GateKind::Cz, &[q, r], Angle::Fixed(T::zero())).unwrap(),
                1 => c.append(GateKind::Cnot, &[q, r], Angle::Fixed(T::zero())).unwrap(),
                _ => {
                    let a = angle(rng, &mut np, n_inputs);
                    c.append(GateKind::CPhase, &[q, r], a).unwrap()
                }
            }
        } else {
            match below(rng, 10) {
                0..=2 => {
                    let kind = [GateKind::Rx, GateKind::Ry, GateKind::Rz][below(rng, 3)];
                    let a = angle(rng, &mut np, n_inputs);
                    c.append(kind, &[q], a).unwrap();
                }
                3..=4 => {
                    let kind = [GateKind::Rx, GateKind::Ry, GateKind::Rz][below(rng, 3)];
                    let a = angle(rng, &mut np, n_inputs);
                    c.append(kind, &[q], a).unwrap();
                }
                5 => c.append(GateKind::H, &[q], Angle::Fixed(T::zero())).unwrap(),
                6 => {
                    let kind = [GateKind::X, GateKind::Y, GateKind::Z][below(rng, 3)];
                    c.append(kind, &[q], Angle::Fixed(T::zero())).unwrap()
                }
                7 => c.append(GateKind::S, &[q], Angle::Fixed(T::zero())).unwrap(),
                _ => c.append_unitary(q, unitary(rng)).unwrap(),
            }
        }
    }
    let params = (0..c.param_len()).map(|_| T::of(uniform(rng, -2.5, 2.5))).collect();
    let inputs = (0..n_inputs).map(|_| T::of(uniform(rng, -1.5, 1.5))).collect();
    (c, params, inputs)
}

fn channels<T: Real>(rng: &mut DefaultRng) -> Vec<Channel<T>> {
    let mut p = || T::of(uniform(rng, 0.0, 0.2));
    vec![
        Channel::depolarize(p()).unwrap(),
        Channel::amplitude_damp(p()).unwrap(),
        Channel::phase_damp(p()).unwrap(),
        Channel::bit_flip(p()).unwrap(),
        Channel::pauli(p(), p(), p()).unwrap(),
    ]
}

fn noise_models<T: Real>(rng: &mut DefaultRng) -> Vec<NoiseModel<T>> {
    let mut v = vec![NoiseModel::Noiseless];
    let chs = channels::<T>(rng);
    for ch in &chs {
        v.push(NoiseModel::PerMoment(*ch));
        v.push(NoiseModel::per_gate(*ch, None).unwrap());
        let p2 = T::of(uniform(rng, 0.0, 0.3));
        v.push(NoiseModel::per_gate(*ch, Some(Channel::depolarize2(p2).unwrap())).unwrap());
    }
    // Depolarizing before amplitude damping on the same qubits: pending factors must be applied first.
    v.push(NoiseModel::per_gate(chs[0], Some(Channel::depolarize2(T::of(0.1)).unwrap())).unwrap());
    // Hardware-like: gate errors, then decay (non-unital) or a Pauli idling error, then readout flips.
    for idle in [chs[1], chs[4]] {
        let h =
            HardwareNoise { single: chs[0], pair: Channel::depolarize2(T::of(0.15)).unwrap(), idle, readout: chs[3] };
        v.push(NoiseModel::Hardware(h));
    }
    v
}

fn observables(n: usize, rng: &mut DefaultRng) -> (Vec<PauliString>, Vec<f64>) {
    let mut obs = vec![PauliString::z(0), PauliString::IDENTITY];
    for _ in 0..4 {
        let mut p = PauliString::IDENTITY;
        for q in 0..n {
            match below(rng, 4) {
                1 => p.x |= 1 << q,
                2 => {
                    p.x |= 1 << q;
                    p.z |= 1 << q
                }
                3 => p.z |= 1 << q,
                _ => {}
            }
        }
        obs.push(p);
    }
    let w = obs.iter().map(|_| uniform(rng, -1.5, 1.5)).collect();
    (obs, w)
}

fn close<T: Real>(what: &str, fast: &[T], reference: &[T], tol: f64) {
    let scale = reference.iter().fold(1.0f64, |m, x| m.max(x.as_f64().abs()));
    for (i, (a, b)) in fast.iter().zip(reference).enumerate() {
        let d = (a.as_f64() - b.as_f64()).abs();
        assert!(d <= tol * scale, "{what}[{i}]: fast {a:?} vs reference {b:?} (|Δ| = {d:e})");
    }
}

/// Fast vs reference on one circuit, every noise model, three checkpoint counts.
fn check_circuit<T: Real, const D: usize>(seed: u64, gates: usize, tol: f64) {
    let mut rng = seeded(seed);
    let n = D.trailing_zeros() as usize;
    let (c, params, inputs) = random_circuit::<T>(n, gates, &mut rng);
    let (obs, w) = observables(n, &mut rng);
    let w: Vec<T> = w.into_iter().map(T::of).collect();
    let k = obs.len();
    for noise in noise_models::<T>(&mut rng) {
        let what = format!("seed {seed} n {n} {noise:?}");
        let mut reference = Box::new(DensityTape::<T, D, 64>::new());
        let mut e_ref = vec![T::zero(); k];
        let problem = Problem::new(&c, &params, &inputs, &noise, &obs);
        reference.forward(&problem, &mut e_ref).unwrap();
        let mut g_ref = vec![T::zero(); params.len()];
        reference.backward(&problem, &w, &mut g_ref).unwrap();

        let mut prog = Box::new(PauliProgram::<T, CAP>::compile(&c, &params, &noise).unwrap());
        prog.bind(&c, &params, &inputs).unwrap();
        let mut e = vec![T::zero(); k];
        let mut g = vec![T::zero(); params.len()];
        fn run<T: Real, const D: usize, const K: usize>(
            prog: &PauliProgram<T, CAP>,
            problem: &Problem<'_, T, CAP>,
            w: &[T],
            e: &mut [T],
            g: &mut [T],
        ) {
            let mut tape = Box::new(PauliTape::<T, D, K>::new());
            tape.forward(prog, problem.observables, e).unwrap();
            g.iter_mut().for_each(|x| *x = T::zero());
            tape.backward(prog, problem, w, g).unwrap();
        }
        run::<T, D, 256>(&prog, &problem, &w, &mut e, &mut g);
        close(&format!("{what} pauli expectations"), &e, &e_ref, tol);
        close(&format!("{what} pauli gradient"), &g, &g_ref, tol);
        run::<T, D, 3>(&prog, &problem, &w, &mut e, &mut g);
        close(&format!("{what} pauli gradient, 3 checkpoints"), &g, &g_ref, tol);
        run::<T, D, 1>(&prog, &problem, &w, &mut e, &mut g);
        close(&format!("{what} pauli gradient, 1 checkpoint"), &g, &g_ref, tol);
        // Every state kept, and one batch checkpoint (the rest recomputed).
        pauli_batch_is_one_at_a_time::<T, D, 64>(&what, &c, &params, &noise, &obs, &mut rng);
        pauli_batch_is_one_at_a_time::<T, D, 5>(&what, &c, &params, &noise, &obs, &mut rng);
        // Two and three batch checkpoints: segments of several states, some kept in free slots, some not.
        pauli_batch_is_one_at_a_time::<T, D, 8>(&what, &c, &params, &noise, &obs, &mut rng);
        pauli_batch_is_one_at_a_time::<T, D, 12>(&what, &c, &params, &noise, &obs, &mut rng);
        // A program recompiled in place, and the cache key.
        assert!(prog.matches(&c, &params, &noise));
        let mut other = params.clone();
        if let Some(x) = other.first_mut() {
            *x = *x + T::one();
            // A program must never be reused for parameters its gates read differently.
            let param_gates = c.ops().iter().any(|o| o.angle == Angle::Param(0));
            assert!(!(param_gates && prog.matches(&c, &other, &noise)), "{what}");
        }

        if noise.is_noiseless() {
            let mut sv = StateTape::<T, D>::new();
            let mut e_sv = vec![T::zero(); k];
            sv.forward(&Problem::noiseless(&c, &params, &inputs, &obs), &mut e_sv).unwrap();
            let mut g_sv = vec![T::zero(); params.len()];
            sv.backward(&Problem::noiseless(&c, &params, &inputs, &obs), &w, &mut g_sv).unwrap();
            let mut sp = Box::new(StateProgram::<T, CAP>::compile(&c, &params).unwrap());
            sp.bind(&c, &params, &inputs).unwrap();
            // With a slot per step (states kept), and with one (states undone).
            let mut fast = Box::new(FastStateTape::<T, D, 256>::new());
            fast.forward(&sp, &obs, &mut e).unwrap();
            close(&format!("{what} statevector expectations"), &e, &e_sv, tol);
            g.iter_mut().for_each(|x| *x = T::zero());
            fast.backward(&sp, &Problem::noiseless(&c, &params, &inputs, &obs), &w, &mut g).unwrap();
            close(&format!("{what} statevector gradient"), &g, &g_sv, tol);
            close(&format!("{what} statevector vs density"), &g, &g_ref, tol);
            let mut undoing = FastStateTape::<T, D, 1>::new();
            undoing.forward(&sp, &obs, &mut e).unwrap();
            close(&format!("{what} statevector expectations, undoing"), &e, &e_sv, tol);
            g.iter_mut().for_each(|x| *x = T::zero());
            undoing.backward(&sp, &Problem::noiseless(&c, &params, &inputs, &obs), &w, &mut g).unwrap();
            close(&format!("{what} statevector gradient, undoing"), &g, &g_sv, tol);
            assert!(sp.matches(&c, &params));
            batch_is_one_at_a_time::<T, D, 64>(&what, &c, &params, &obs, &mut rng);
            batch_is_one_at_a_time::<T, D, 1>(&what, &c, &params, &obs, &mut rng);
        }
    }
}

/// The batch engine on 1, 3 and 8 samples (other inputs and weights each) against the single-sample engine
/// run on them in turn: the same bits, expectations and the gradient summed sample by sample.
fn batch_is_one_at_a_time<T: Real, const D: usize, const K: usize>(
    what: &str,
    c: &Circuit<T, CAP>,
    params: &[T],
    obs: &[PauliString],
    rng: &mut DefaultRng,
) {
    batch_is_one_at_a_time_generic::<T, D, K, CAP>(what, c, params, obs, rng)
}

/// [`batch_is_one_at_a_time`] in f64 for circuits of another capacity.
fn batch_is_one_at_a_time_cap<const D: usize, const K: usize, const C: usize>(
    what: &str,
    c: &Circuit<f64, C>,
    params: &[f64],
    obs: &[PauliString],
    rng: &mut DefaultRng,
) {
    batch_is_one_at_a_time_generic::<f64, D, K, C>(what, c, params, obs, rng)
}

fn batch_is_one_at_a_time_generic<T: Real, const D: usize, const K: usize, const CAP: usize>(
    what: &str,
    c: &Circuit<T, CAP>,
    params: &[T],
    obs: &[PauliString],
    rng: &mut DefaultRng,
) {
    const L: usize = 8;
    let (ni, k) = (c.input_len(), obs.len());
    let mut prog = Box::new(StateProgram::<T, CAP>::compile(c, params).unwrap());
    let mut single = Box::new(FastStateTape::<T, D, K>::new());
    let mut batch = Box::new(BatchStateTape::<T, D, K, CAP, L>::new());
    for count in [1, 3, L] {
        // Inputs of the lanes, padded to a stride of ni + 1 (the batch must honour the stride).
        let stride = ni + 1;
        let inputs: Vec<T> = (0..count * stride).map(|_| T::of(uniform(rng, -1.5, 1.5))).collect();
        let mut weights: Vec<T> = (0..count * k).map(|_| T::of(uniform(rng, -1.5, 1.5))).collect();
        weights[0] = T::zero();
        let (mut e1, mut g1) = (vec![T::zero(); count * k], vec![T::one(); params.len()]);
        for l in 0..count {
            prog.bind(c, params, &inputs[l * stride..l * stride + ni]).unwrap();
            single.forward(&prog, obs, &mut e1[l * k..(l + 1) * k]).unwrap();
            let problem = Problem::noiseless(c, params, &inputs[l * stride..], obs);
            single.backward(&prog, &problem, &weights[l * k..(l + 1) * k], &mut g1).unwrap();
        }
        let (mut e2, mut g2) = (vec![T::zero(); count * k], vec![T::one(); params.len()]);
        batch.bind(&mut prog, c, params, &inputs, stride, count).unwrap();
        batch.forward(&prog, obs, &mut e2, true).unwrap();
        batch.backward(&prog, c, &inputs, stride, obs, &weights, &mut g2).unwrap();
        let bits = |v: &[T]| v.iter().map(|x| x.as_f64().to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&e2), bits(&e1), "{what}: batch of {count} expectations, {K} slots");
        assert_eq!(bits(&g2), bits(&g1), "{what}: batch of {count} gradient, {K} slots");
        // A second backward needs a second forward.
        assert!(batch.backward(&prog, c, &inputs, stride, obs, &weights, &mut g2).is_err());
        // Forward only (one state stepped in place): the same expectations, and no gradient.
        let mut e3 = vec![T::zero(); count * k];
        batch.forward(&prog, obs, &mut e3, false).unwrap();
        assert_eq!(bits(&e3), bits(&e1), "{what}: batch of {count} expectations, forward only");
        assert!(batch.backward(&prog, c, &inputs, stride, obs, &weights, &mut g2).is_err());
    }
}

/// The Pauli batch engine (4 lanes) on 1, 3 and 4 samples (other inputs and weights each) against the
/// single-sample engine run on them in turn: the same bits, expectations and the gradient summed sample by
/// sample, under every noise model (depolarizing, amplitude damping, hardware-like, ...).
fn pauli_batch_is_one_at_a_time<T: Real, const D: usize, const K: usize>(
    what: &str,
    c: &Circuit<T, CAP>,
    params: &[T],
    noise: &NoiseModel<T>,
    obs: &[PauliString],
    rng: &mut DefaultRng,
) {
    const L: usize = 4;
    let (ni, k) = (c.input_len(), obs.len());
    let mut prog = Box::new(PauliProgram::<T, CAP>::compile(c, params, noise).unwrap());
    let mut single = Box::new(PauliTape::<T, D, K>::new());
    let mut batch = Box::new(BatchPauliTape::<T, D, K, CAP, L>::new());
    for count in [1, 3, L] {
        // Inputs of the lanes, padded to a stride of ni + 1 (the batch must honour the stride).
        let stride = ni + 1;
        let inputs: Vec<T> = (0..count * stride).map(|_| T::of(uniform(rng, -1.5, 1.5))).collect();
        let mut weights: Vec<T> = (0..count * k).map(|_| T::of(uniform(rng, -1.5, 1.5))).collect();
        weights[0] = T::zero();
        let (mut e1, mut g1) = (vec![T::zero(); count * k], vec![T::one(); params.len()]);
        for l in 0..count {
            prog.bind(c, params, &inputs[l * stride..l * stride + ni]).unwrap();
            single.forward(&prog, obs, &mut e1[l * k..(l + 1) * k]).unwrap();
            let problem = Problem::new(c, params, &inputs[l * stride..], noise, obs);
            single.backward(&prog, &problem, &weights[l * k..(l + 1) * k], &mut g1).unwrap();
        }
        let (mut e2, mut g2) = (vec![T::zero(); count * k], vec![T::one(); params.len()]);
        let bits = |v: &[T]| v.iter().map(|x| x.as_f64().to_bits()).collect::<Vec<_>>();
        batch.bind(&prog, c, params, &inputs, stride, count).unwrap();
        // Without checkpoints (a target forward): the same expectations, and no gradient to take.
        batch.forward(&prog, &mut single, obs, &mut e2, false).unwrap();
        assert_eq!(bits(&e2), bits(&e1), "{what}: pauli batch of {count} expectations without checkpoints");
        assert!(batch.backward(&prog, &mut single, c, &inputs, stride, obs, &weights, &mut g2).is_err());
        batch.forward(&prog, &mut single, obs, &mut e2, true).unwrap();
        batch.backward(&prog, &mut single, c, &inputs, stride, obs, &weights, &mut g2).unwrap();
        assert_eq!(bits(&e2), bits(&e1), "{what}: pauli batch of {count} expectations, {K} checkpoints");
        assert_eq!(bits(&g2), bits(&g1), "{what}: pauli batch of {count} gradient, {K} checkpoints");
        // A second backward needs a second forward, and the single tape's slots now hold the batch's.
        assert!(batch.backward(&prog, &mut single, c, &inputs, stride, obs, &weights, &mut g2).is_err());
        let problem = Problem::new(c, params, &inputs, noise, obs);
        assert!(single.backward(&prog, &problem, &weights[..k], &mut g2).is_err());
    }
    // A tape with fewer slots than lanes has no batch checkpoint: refused.
    let mut small = Box::new(PauliTape::<T, D, 3>::new());
    let mut small_batch = Box::new(BatchPauliTape::<T, D, 3, CAP, L>::new());
    let inputs = vec![T::zero(); L * ni];
    let mut e = vec![T::zero(); L * k];
    small_batch.bind(&prog, c, params, &inputs, ni, L).unwrap();
    assert!(small_batch.forward(&prog, &mut small, obs, &mut e, true).is_err());
    // Bad batches are errors, not panics.
    let inputs = vec![T::zero(); 8 * (ni + 1)];
    assert!(batch.bind(&prog, c, params, &inputs, ni + 1, 0).is_err());
    assert!(batch.bind(&prog, c, params, &inputs, ni + 1, L + 1).is_err());
    assert!(batch.bind(&prog, c, params, &inputs[..ni], ni + 1, 2).is_err());
    if ni > 0 {
        let mut bad = inputs.clone();
        bad[ni + 1] = T::nan();
        assert!(batch.bind(&prog, c, params, &bad, ni + 1, 2).is_err());
    }
}

fn all_sizes<T: Real>(tol: f64, seeds: u64) {
    for seed in 0..seeds {
        let gates = 4 + (seed as usize * 7) % 40;
        check_circuit::<T, 2>(seed, gates, tol);
        check_circuit::<T, 4>(100 + seed, gates, tol);
        check_circuit::<T, 8>(200 + seed, gates, tol);
        check_circuit::<T, 16>(300 + seed, gates, tol);
        check_circuit::<T, 32>(400 + seed, gates, tol);
    }
}

#[test]
fn batches_beyond_64_amplitudes_are_one_at_a_time() {
    // Seven qubits: diagonal passes without the CZ sign mask (the density tapes would be too big here).
    for seed in 0..4 {
        let mut rng = seeded(500 + seed);
        let (c, params, inputs) = random_circuit::<f64>(7, 30 + 5 * seed as usize, &mut rng);
        let (obs, w) = observables(7, &mut rng);
        let what = format!("seed {seed} n 7");
        against_the_state_tape::<128>(&what, &c, &params, &inputs, &obs, &w);
        batch_is_one_at_a_time::<f64, 128, 16>(&what, &c, &params, &obs, &mut rng);
        batch_is_one_at_a_time::<f64, 128, 1>(&what, &c, &params, &obs, &mut rng);
    }
}

/// The fast statevector engine on a circuit past 64 amplitudes (where diagonal runs walk only the amplitudes
/// they touch) against the reference `StateTape`, keeping every state and undoing them (a state stepped in
/// place, walked back in the reverse pass): the same expectations bit for bit, gradients within 1e-12.
fn against_the_state_tape<const D: usize>(
    what: &str,
    c: &Circuit<f64, CAP>,
    params: &[f64],
    inputs: &[f64],
    obs: &[PauliString],
    w: &[f64],
) {
    let problem = Problem::noiseless(c, params, inputs, obs);
    let mut reference = Box::new(StateTape::<f64, D>::new());
    let (mut e_ref, mut g_ref) = (vec![0.0; obs.len()], vec![0.0; params.len()]);
    reference.forward(&problem, &mut e_ref).unwrap();
    reference.backward(&problem, w, &mut g_ref).unwrap();
    let mut sp = Box::new(StateProgram::<f64, CAP>::compile(c, params).unwrap());
    sp.bind(c, params, inputs).unwrap();
    // Expectations and gradient of a tape with `K` slots.
    fn run<const D: usize, const K: usize>(
        sp: &StateProgram<f64, CAP>,
        problem: &Problem<'_, f64, CAP>,
        w: &[f64],
    ) -> (Vec<f64>, Vec<f64>) {
        let mut tape = Box::new(FastStateTape::<f64, D, K>::new());
        let (mut e, mut g) = (vec![0.0; problem.observables.len()], vec![0.0; problem.params.len()]);
        tape.forward(sp, problem.observables, &mut e).unwrap();
        tape.backward(sp, problem, w, &mut g).unwrap();
        (e, g)
    }
    let kept = run::<D, 256>(&sp, &problem, w);
    let undone = run::<D, 1>(&sp, &problem, w);
    for (e, g) in [&kept, &undone] {
        close(&format!("{what} expectations"), e, &e_ref, 1e-12);
        close(&format!("{what} gradient"), g, &g_ref, 1e-12);
    }
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&kept.0), bits(&undone.0), "{what}: kept and in-place forward passes differ");
}

#[test]
fn random_circuits_match_the_reference_f64() {
    all_sizes::<f64>(1e-12, 12);
}

#[test]
fn random_circuits_match_the_reference_f32() {
    all_sizes::<f32>(1e-5, 4);
}

#[test]
fn long_single_qubit_runs_split_into_blocks() {
    // More single-qubit operations on a qubit than one block collects, under non-unital noise.
    let mut rng = seeded(9);
    let mut c = Circuit::<f64, CAP>::new(2).unwrap();
    for i in 0..60 {
        let kind = [GateKind::Rx, GateKind::Ry, GateKind::Rz][i % 3];
        c.append(kind, &[0], Angle::Param(i as u16)).unwrap();
    }
    c.append(GateKind::Cnot, &[0, 1], Angle::Fixed(0.0)).unwrap();
    let params: Vec<f64> = (0..60).map(|_| uniform(&mut rng, -2.0, 2.0)).collect();
    let obs = [PauliString::parse("Z0Z1").unwrap(), PauliString::parse("X0").unwrap()];
    let w = [0.7, -1.1];
    for noise in [NoiseModel::Noiseless, NoiseModel::PerMoment(Channel::amplitude_damp(0.01).unwrap())] {
        let mut reference = Box::new(DensityTape::<f64, 4, 64>::new());
        let (mut e_ref, mut e) = ([0.0; 2], [0.0; 2]);
        reference.forward(&Problem::new(&c, &params, &[], &noise, &obs), &mut e_ref).unwrap();
        let mut g_ref = vec![0.0; 60];
        reference.backward(&Problem::new(&c, &params, &[], &noise, &obs), &w, &mut g_ref).unwrap();
        let mut prog = PauliProgram::<f64, CAP>::compile(&c, &params, &noise).unwrap();
        prog.bind(&c, &params, &[]).unwrap();
        let mut tape = Box::new(PauliTape::<f64, 4, 8>::new());
        tape.forward(&prog, &obs, &mut e).unwrap();
        let mut g = vec![0.0; 60];
        tape.backward(&prog, &Problem::new(&c, &params, &[], &noise, &obs), &w, &mut g).unwrap();
        close("long run expectations", &e, &e_ref, 1e-12);
        close("long run gradient", &g, &g_ref, 1e-12);
    }
}

type Q4 = Vqc<f64, 16, 48, 128>;

/// `Vqc` (fast engines inside) against the reference tapes run on its circuit.
#[test]
fn vqc_matches_the_reference_on_the_reuploading_circuit() {
    let shape = Reupload { qubits: 4, layers: 5, encoding: Encoding::Tanh };
    let obs = [PauliString::parse("Z0Z1").unwrap(), PauliString::parse("Z2Z3").unwrap()];
    for noise in
        [NoiseModel::Noiseless, NoiseModel::per_moment_depolarize(0.003).unwrap(), NoiseModel::hardware(2.0).unwrap()]
    {
        let mut q = Box::new(Q4::new(shape, &obs, noise, Estimator::Exact).unwrap());
        let mut rng = seeded(5);
        let mut params = vec![0.0; q.param_len()];
        q.init(&mut params, &mut rng).unwrap();
        for x in params.iter_mut() {
            *x += uniform::<f64, _>(&mut rng, -0.3, 0.3);
        }
        let np = q.circuit().param_len();
        for sample in 0..6 {
            let s: Vec<f64> = (0..4).map(|_| uniform(&mut rng, -2.0, 2.0)).collect();
            // Reference: the tapes on the same circuit.
            let mut e = [0.0; 2];
            if noise.is_noiseless() {
                let mut sv = StateTape::<f64, 16>::new();
                sv.forward(&Problem::noiseless(q.circuit(), &params[..np], &s, &obs), &mut e).unwrap();
            } else {
                let mut dm = Box::new(DensityTape::<f64, 16, 48>::new());
                dm.forward(&Problem::new(q.circuit(), &params[..np], &s, &noise, &obs), &mut e).unwrap();
            }
            let mut out = [0.0; 2];
            q.expectations(&params, &s, &mut out, &mut rng).unwrap();
            close("vqc expectations", &out, &e, 1e-12);
            // forward_vjp with a loss on action `sample % 2`.
            let a = sample % 2;
            let mut grad = vec![0.0; q.param_len()];
            let mut qv = [0.0; 2];
            q.forward_vjp(
                &params,
                &s,
                &mut qv,
                &mut |_q: &[f64], d: &mut [f64]| {
                    d.iter_mut().for_each(|x| *x = 0.0);
                    d[a] = 1.0;
                },
                &mut grad,
                &mut rng,
            )
            .unwrap();
            let wa = params[np + a];
            let mut weights = [0.0; 2];
            weights[a] = 0.5 * wa;
            let mut g_ref = vec![0.0; q.param_len()];
            if noise.is_noiseless() {
                let mut sv = StateTape::<f64, 16>::new();
                sv.forward(&Problem::noiseless(q.circuit(), &params[..np], &s, &obs), &mut e).unwrap();
                sv.backward(&Problem::noiseless(q.circuit(), &params[..np], &s, &obs), &weights, &mut g_ref[..np])
                    .unwrap();
            } else {
                let mut dm = Box::new(DensityTape::<f64, 16, 48>::new());
                dm.forward(&Problem::new(q.circuit(), &params[..np], &s, &noise, &obs), &mut e).unwrap();
                dm.backward(&Problem::new(q.circuit(), &params[..np], &s, &noise, &obs), &weights, &mut g_ref[..np])
                    .unwrap();
            }
            g_ref[np + a] = 0.5 * (e[a] + 1.0);
            close("vqc q-values", &qv, &[(e[0] + 1.0) * 0.5 * params[np], (e[1] + 1.0) * 0.5 * params[np + 1]], 1e-12);
            close("vqc gradient", &grad, &g_ref, 1e-12);
            // Alternate two parameter vectors, as a DQN update does (online and target): both cached.
            if sample == 3 {
                params[np - 1] += 0.25;
            }
        }
    }
}

/// `set_reference_engines(true)` reproduces the reference tapes bit for bit (a build without `fast`).
#[test]
fn reference_engines_reproduce_the_tapes_exactly() {
    let shape = Reupload { qubits: 4, layers: 5, encoding: Encoding::Tanh };
    let obs = [PauliString::parse("Z0Z1").unwrap(), PauliString::parse("Z2Z3").unwrap()];
    for noise in [NoiseModel::Noiseless, NoiseModel::per_moment_depolarize(0.003).unwrap()] {
        let mut q = Box::new(Q4::new(shape, &obs, noise, Estimator::Exact).unwrap());
        assert!(!q.reference_engines());
        q.set_reference_engines(true);
        assert!(q.reference_engines());
        let mut rng = seeded(6);
        let mut params = vec![0.0; q.param_len()];
        q.init(&mut params, &mut rng).unwrap();
        let np = q.circuit().param_len();
        let s = [0.3, -1.2, 0.8, 2.0];
        let mut e = [0.0; 2];
        q.expectations(&params, &s, &mut e, &mut rng).unwrap();
        let mut r = [0.0; 2];
        if noise.is_noiseless() {
            StateTape::<f64, 16>::new()
                .forward(&Problem::noiseless(q.circuit(), &params[..np], &s, &obs), &mut r)
                .unwrap();
        } else {
            let mut dm = Box::new(DensityTape::<f64, 16, 48>::new());
            dm.forward(&Problem::new(q.circuit(), &params[..np], &s, &noise, &obs), &mut r).unwrap();
        }
        assert_eq!(e.map(f64::to_bits), r.map(f64::to_bits));
    }
}

/// Seed 002's hybrid circuit (trainable CPhase angles on every pair) compiles for both engines, and they give
/// the reference tapes' expectations and gradients; the batch engine gives one-at-a-time's bits.
#[test]
fn compiled_engines_match_the_reference_on_the_hqc_circuit() {
    const CAP2: usize = 256;
    let c: Circuit<f64, CAP2> = decohere_core::Hqc::SEED_002.build().unwrap();
    let mut rng = seeded(8);
    let params: Vec<f64> = (0..c.param_len()).map(|_| uniform(&mut rng, 0.0, 3.0)).collect();
    let inputs = [0.3, -0.8, 0.1, 1.2];
    let obs = [
        PauliString::z(0),
        PauliString::z(1),
        PauliString::z(2),
        PauliString::z(3),
        PauliString::parse("Z0Z1Z2Z3").unwrap(),
    ];
    let w = [0.7, -1.1, 0.4, 0.9, -0.5];
    let noises = [
        NoiseModel::Noiseless,
        NoiseModel::per_moment_depolarize(0.01).unwrap(),
        NoiseModel::PerMoment(Channel::amplitude_damp(0.02).unwrap()),
        NoiseModel::per_gate(Channel::depolarize(0.01).unwrap(), Some(Channel::depolarize2(0.02).unwrap())).unwrap(),
        NoiseModel::hardware(3.0).unwrap(),
    ];
    for noise in noises {
        let problem = Problem::new(&c, &params, &inputs, &noise, &obs);
        let mut reference = Box::new(DensityTape::<f64, 16, 64>::new());
        let (mut e_ref, mut g_ref) = ([0.0; 5], vec![0.0; params.len()]);
        reference.forward(&problem, &mut e_ref).unwrap();
        reference.backward(&problem, &w, &mut g_ref).unwrap();

        let mut prog = Box::new(PauliProgram::<f64, CAP2>::compile(&c, &params, &noise).unwrap());
        prog.bind(&c, &params, &inputs).unwrap();
        let mut tape = Box::new(PauliTape::<f64, 16, 16>::new());
        let (mut e, mut g) = ([0.0; 5], vec![0.0; params.len()]);
        tape.forward(&prog, &obs, &mut e).unwrap();
        tape.backward(&prog, &problem, &w, &mut g).unwrap();
        close(&format!("HQC {noise:?} pauli expectations"), &e, &e_ref, 1e-12);
        close(&format!("HQC {noise:?} pauli gradient"), &g, &g_ref, 1e-12);

        if noise.is_noiseless() {
            let mut sp = Box::new(StateProgram::<f64, CAP2>::compile(&c, &params).unwrap());
            sp.bind(&c, &params, &inputs).unwrap();
            let mut fast = Box::new(FastStateTape::<f64, 16, 256>::new());
            let (mut e, mut g) = ([0.0; 5], vec![0.0; params.len()]);
            fast.forward(&sp, &obs, &mut e).unwrap();
            fast.backward(&sp, &problem, &w, &mut g).unwrap();
            close("HQC statevector expectations", &e, &e_ref, 1e-12);
            close("HQC statevector gradient", &g, &g_ref, 1e-12);
            batch_is_one_at_a_time_cap::<16, 64, CAP2>("HQC", &c, &params, &obs, &mut rng);
        }
    }
}
