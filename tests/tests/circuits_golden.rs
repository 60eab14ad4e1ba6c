//! Golden test: every circuit of `tests/golden/circuits.json` (Cirq's DensityMatrixSimulator, complex128)
//! reproduced by the core's density matrix in f64 (1e-10) and f32 (1e-5), and by statevector and trajectory
//! means where they apply.

use decohere_core::sim::complex::{c, Mat2};
use decohere_core::{
    Angle, Channel, Circuit, DensityMatrix, GateKind, HardwareNoise, NoiseModel, PauliString, QuantumState, Real,
};
use serde_json::Value;

const CAP: usize = 512;

/// Real and imaginary parts of a density matrix, row major.
type Matrix = (Vec<Vec<f64>>, Vec<Vec<f64>>);

struct Golden {
    name: String,
    n: usize,
    moments: Vec<Vec<Value>>,
    noise: Value,
    observables: Vec<PauliString>,
    expectations: Vec<f64>,
    probabilities: Vec<f64>,
    rho: Option<Matrix>,
}

fn load() -> Vec<Golden> {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/golden/circuits.json")).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    let f = |x: &Value| x.as_f64().unwrap();
    let mat = |x: &Value| -> Vec<Vec<f64>> {
        x.as_array().unwrap().iter().map(|r| r.as_array().unwrap().iter().map(f).collect()).collect()
    };
    v["circuits"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| Golden {
            name: c["name"].as_str().unwrap().to_string(),
            n: c["n_qubits"].as_u64().unwrap() as usize,
            moments: c["moments"].as_array().unwrap().iter().map(|m| m.as_array().unwrap().clone()).collect(),
            noise: c["noise"].clone(),
            observables: c["observables"]
                .as_array()
                .unwrap()
                .iter()
                .map(|o| PauliString::parse(o.as_str().unwrap()).unwrap())
                .collect(),
            expectations: c["expectations"].as_array().unwrap().iter().map(f).collect(),
            probabilities: c["probabilities"].as_array().unwrap().iter().map(f).collect(),
            rho: c.get("rho_re").map(|re| (mat(re), mat(&c["rho_im"]))),
        })
        .collect()
}

fn channel<T: Real>(v: &Value) -> Option<Channel<T>> {
    if v.is_null() {
        return None;
    }
    let g = |k: &str| T::of(v[k].as_f64().unwrap());
    Some(
        match v["kind"].as_str().unwrap() {
            "depolarize" => Channel::depolarize(g("p")),
            "amplitude_damp" => Channel::amplitude_damp(g("gamma")),
            "phase_damp" => Channel::phase_damp(g("gamma")),
            "bit_flip" => Channel::bit_flip(g("p")),
            "pauli" => Channel::pauli(g("px"), g("py"), g("pz")),
            "depolarize2" => Channel::depolarize2(g("p")),
            k => panic!("unknown channel {k}"),
        }
        .unwrap(),
    )
}

pub fn noise_model<T: Real>(v: &Value) -> NoiseModel<T> {
    match v["placement"].as_str().unwrap() {
        "none" => NoiseModel::Noiseless,
        "per_moment" => NoiseModel::PerMoment(channel(&v["single"]).unwrap()),
        "per_gate" => NoiseModel::per_gate(channel(&v["single"]).unwrap(), channel(&v["pair"])).unwrap(),
        "hardware" => {
            let part = |k: &str| channel(&v[k]).unwrap();
            let h = HardwareNoise {
                single: part("single"),
                pair: part("pair"),
                idle: part("idle"),
                readout: part("readout"),
            };
            h.validate().unwrap();
            NoiseModel::Hardware(h)
        }
        p => panic!("unknown placement {p}"),
    }
}

fn build<T: Real>(g: &Golden) -> Circuit<T, CAP> {
    let mut circ = Circuit::new(g.n).unwrap();
    for moment in &g.moments {
        circ.new_moment();
        for op in moment {
            let qubits: Vec<usize> =
                op["qubits"].as_array().unwrap().iter().map(|q| q.as_u64().unwrap() as usize).collect();
            let angle = Angle::Fixed(T::of(op.get("angle").and_then(Value::as_f64).unwrap_or(0.0)));
            let kind = match op["gate"].as_str().unwrap() {
                "rx" => GateKind::Rx,
                "ry" => GateKind::Ry,
                "rz" => GateKind::Rz,
                "h" => GateKind::H,
                "x" => GateKind::X,
                "y" => GateKind::Y,
                "z" => GateKind::Z,
                "s" => GateKind::S,
                "cz" => GateKind::Cz,
                "cnot" => GateKind::Cnot,
                "cphase" => GateKind::CPhase,
                "u" => {
                    let re = &op["matrix_re"];
                    let im = &op["matrix_im"];
                    let e =
                        |i: usize, j: usize| c(T::of(re[i][j].as_f64().unwrap()), T::of(im[i][j].as_f64().unwrap()));
                    let u: Mat2<T> = [[e(0, 0), e(0, 1)], [e(1, 0), e(1, 1)]];
                    circ.append_unitary(qubits[0], u).unwrap();
                    continue;
                }
                k => panic!("unknown gate {k}"),
            };
            circ.append(kind, &qubits, angle).unwrap();
        }
    }
    assert_eq!(circ.moments(), g.moments.len(), "{}: moments must not be merged", g.name);
    circ
}

fn check<T: Real, const D: usize>(g: &Golden, tol: f64) {
    let circ = build::<T>(g);
    let noise = noise_model::<T>(&g.noise);
    let mut rho = Box::new(DensityMatrix::<T, D>::new());
    circ.run_density(&mut rho, &[], &[], &noise).unwrap();
    for (o, want) in g.observables.iter().zip(&g.expectations) {
        let got = rho.expectation(o).unwrap().as_f64();
        assert!((got - want).abs() < tol, "{} ⟨{o}⟩: got {got}, Cirq {want}", g.name);
    }
    let mut probs = vec![T::zero(); D];
    rho.probabilities(&mut probs).unwrap();
    for (i, (p, want)) in probs.iter().zip(&g.probabilities).enumerate() {
        assert!((p.as_f64() - want).abs() < tol, "{} P({i}): got {p:?}, Cirq {want}", g.name);
    }
    if let Some((re, im)) = &g.rho {
        for i in 0..D {
            for j in 0..D {
                let e = rho.entries()[i][j];
                assert!(
                    (e.re.as_f64() - re[i][j]).abs() < tol && (e.im.as_f64() - im[i][j]).abs() < tol,
                    "{} ρ[{i}][{j}]",
                    g.name
                );
            }
        }
    }
}

fn dispatch<T: Real>(g: &Golden, tol: f64) {
    match g.n {
        1 => check::<T, 2>(g, tol),
        2 => check::<T, 4>(g, tol),
        3 => check::<T, 8>(g, tol),
        4 => check::<T, 16>(g, tol),
        5 => check::<T, 32>(g, tol),
        6 => check::<T, 64>(g, tol),
        n => panic!("no dispatch for {n} qubits"),
    }
}

#[test]
fn density_matrix_matches_cirq_f64() {
    let all = load();
    assert!(all.len() >= 50);
    for g in &all {
        dispatch::<f64>(g, 1e-10);
    }
}

#[test]
fn density_matrix_matches_cirq_f32() {
    for g in &load() {
        dispatch::<f32>(g, 1e-5);
    }
}

#[test]
fn statevector_matches_cirq_on_noiseless_circuits() {
    use decohere_core::StateVector;
    fn sv<const D: usize>(g: &Golden) {
        let circ = build::<f64>(g);
        let mut psi = StateVector::<f64, D>::new();
        circ.run(&mut psi, &[], &[]).unwrap();
        for (o, want) in g.observables.iter().zip(&g.expectations) {
            let got = psi.expectation(o).unwrap();
            assert!((got - want).abs() < 1e-10, "{} ⟨{o}⟩: got {got}, Cirq {want}", g.name);
        }
    }
    let mut count = 0;
    for g in load().iter().filter(|g| g.noise["placement"] == "none") {
        count += 1;
        match g.n {
            2 => sv::<4>(g),
            3 => sv::<8>(g),
            4 => sv::<16>(g),
            5 => sv::<32>(g),
            6 => sv::<64>(g),
            _ => unreachable!(),
        }
    }
    assert!(count >= 10);
}

/// Quantum trajectories: on every noisy circuit, the mean of 4 000 trajectories (`Circuit::run_trajectory`,
/// one seeded stream) of each Pauli expectation lies within 4 standard errors of Cirq's density-matrix value,
/// for every channel and placement the file holds. Each trajectory's value is exact for its sampled Kraus
/// path, so the mean is unbiased and the standard error is the sample standard deviation over √4 000.
#[test]
fn trajectory_means_match_cirq_within_four_standard_errors() {
    use decohere_core::sim::rng::seeded;
    use decohere_core::StateVector;
    const SHOTS: usize = 4_000;
    fn traj<const D: usize>(g: &Golden, seed: u64) -> usize {
        let circ = build::<f64>(g);
        let noise = noise_model::<f64>(&g.noise);
        let mut psi = StateVector::<f64, D>::new();
        let mut rng = seeded(seed);
        let (mut sum, mut sq) = (vec![0.0; g.observables.len()], vec![0.0; g.observables.len()]);
        for _ in 0..SHOTS {
            circ.run_trajectory(&mut psi, &[], &[], &noise, &mut rng, None).unwrap();
            for (k, o) in g.observables.iter().enumerate() {
                let v = psi.expectation(o).unwrap();
                sum[k] += v;
                sq[k] += v * v;
            }
        }
        for (k, (o, want)) in g.observables.iter().zip(&g.expectations).enumerate() {
            let mean = sum[k] / SHOTS as f64;
            let var = (sq[k] / SHOTS as f64 - mean * mean).max(0.0) * SHOTS as f64 / (SHOTS - 1) as f64;
            let se = (var / SHOTS as f64).sqrt();
            assert!(
                (mean - want).abs() <= 4.0 * se + 1e-9,
                "{} ⟨{o}⟩: trajectory mean {mean} ± {se}, Cirq {want}",
                g.name
            );
        }
        g.observables.len()
    }
    let mut kinds: Vec<String> = Vec::new();
    let mut checked = 0;
    for (i, g) in load().iter().filter(|g| g.noise["placement"] != "none").enumerate() {
        for part in ["single", "pair", "idle", "readout"] {
            if let Some(k) = g.noise[part]["kind"].as_str() {
                let name = format!("{} {k}", g.noise["placement"].as_str().unwrap());
                if !kinds.contains(&name) {
                    kinds.push(name);
                }
            }
        }
        let seed = 1_000 + i as u64;
        checked += match g.n {
            1 => traj::<2>(g, seed),
            2 => traj::<4>(g, seed),
            3 => traj::<8>(g, seed),
            4 => traj::<16>(g, seed),
            5 => traj::<32>(g, seed),
            6 => traj::<64>(g, seed),
            n => panic!("no dispatch for {n} qubits"),
        };
    }
    kinds.sort();
    eprintln!("{checked} trajectory expectations checked over {kinds:?}");
    for k in ["depolarize", "amplitude_damp", "phase_damp", "bit_flip", "pauli", "depolarize2"] {
        assert!(kinds.iter().any(|n| n.ends_with(k)), "no noisy circuit with channel {k}: {kinds:?}");
    }
}

/// The hardware preset is the golden data's: `NoiseModel::hardware(s)` builds exactly the channels Cirq ran
/// for seed 003's circuit at scales 1, 2 and 20, and every random hardware circuit's idling kind is covered.
#[test]
fn hardware_preset_is_the_golden_noise() {
    let all = load();
    let hw: Vec<&Golden> = all.iter().filter(|g| g.noise["placement"] == "hardware").collect();
    for s in [1.0, 2.0, 20.0] {
        let g = hw.iter().find(|g| g.name == format!("reupload_n4_l5_hardware{s}")).unwrap();
        assert_eq!(noise_model::<f64>(&g.noise), NoiseModel::hardware(s).unwrap(), "{}", g.name);
    }
    let mut idle: Vec<&str> = hw.iter().map(|g| g.noise["idle"]["kind"].as_str().unwrap()).collect();
    idle.sort();
    idle.dedup();
    assert_eq!(idle, ["amplitude_damp", "bit_flip", "depolarize", "pauli", "phase_damp"]);
}
