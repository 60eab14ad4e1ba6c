//! Golden test: the policy models of `tests/golden/policies.json` (Cirq's DensityMatrixSimulator, complex128) —
//! the TensorFlow Quantum tutorial's softmax-PQC and seed 002's HQC with its dense actor-critic head, on
//! CartPole states divided by the tutorial's bounds, noiseless and under per-moment depolarizing noise —
//! reproduced by the core's models: expectations, preferences / head outputs and softmax probabilities within
//! 1e-10 in f64 and 1e-5 in f32, on the compiled engines and on the reference tapes.

use decohere_core::model::dense_head::DenseHead;
use decohere_core::model::scaled_input::ScaledInput;
use decohere_core::sim::rng::seeded;
use decohere_core::{Encoding, Estimator, Hqc, Model, NoiseModel, PauliString, Readout, Real, Reupload, Vqc, VqcShape};
use serde_json::Value;

type V4<T> = Vqc<T, 16, 16, 256>;

fn load() -> Vec<Value> {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/golden/policies.json")).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    v["policies"].as_array().unwrap().clone()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn noise<T: Real>(v: &Value) -> NoiseModel<T> {
    match v["placement"].as_str().unwrap() {
        "none" => NoiseModel::Noiseless,
        "per_moment" => {
            assert_eq!(v["single"]["kind"], "depolarize");
            NoiseModel::per_moment_depolarize(T::of(v["single"]["p"].as_f64().unwrap())).unwrap()
        }
        p => panic!("unknown placement {p}"),
    }
}

#[inline(never)]
fn vqc<T: Real>(shape: VqcShape, readout: Readout, obs: &[PauliString], noise: NoiseModel<T>) -> Box<V4<T>> {
    Box::new(V4::<T>::with_circuit(shape, readout, obs, noise, Estimator::Exact).unwrap())
}

/// `softmax(β·z)` in f64.
fn softmax<T: Real>(z: &[T], beta: f64) -> Vec<f64> {
    let z: Vec<f64> = z.iter().map(|x| x.as_f64()).collect();
    let m = z.iter().fold(f64::NEG_INFINITY, |m, x| m.max(beta * x));
    let e: Vec<f64> = z.iter().map(|x| (beta * x - m).exp()).collect();
    let s: f64 = e.iter().sum();
    e.iter().map(|x| x / s).collect()
}

fn close<T: Real>(what: &str, ours: &[T], golden: &[f64], tol: f64) {
    assert_eq!(ours.len(), golden.len(), "{what}");
    for (i, (a, b)) in ours.iter().map(|x| x.as_f64()).zip(golden).enumerate() {
        assert!((a - b).abs() <= tol, "{what}[{i}]: ours {a} vs Cirq {b} (|Δ| = {:e})", (a - b).abs());
    }
}

/// The model's parameter vector from the record's structured parameters, placed by the shape's own indices.
fn circuit_params(shape: &VqcShape, p: &Value) -> Vec<f64> {
    let mut out = vec![f64::NAN; shape.param_len()];
    let lambda = p["lambda"].as_array().unwrap();
    let theta = p["theta"].as_array().unwrap();
    let n = shape.qubits();
    for (l, row) in lambda.iter().enumerate() {
        for (q, x) in floats(row).into_iter().enumerate() {
            let i = match shape {
                VqcShape::Reupload(r) => r.lambda_index(l, q),
                VqcShape::Hqc(h) => h.lambda_index(l, q),
            };
            out[i] = x;
        }
    }
    for (l, layer) in theta.iter().enumerate() {
        for (q, rot) in layer.as_array().unwrap().iter().enumerate() {
            assert!(q < n);
            for (k, x) in floats(rot).into_iter().enumerate() {
                let i = match shape {
                    VqcShape::Reupload(r) => r.theta_index(l, q, k),
                    VqcShape::Hqc(h) => h.theta_index(l, q, k),
                };
                out[i] = x;
            }
        }
    }
    if let VqcShape::Hqc(h) = shape {
        for (l, row) in p["phi"].as_array().unwrap().iter().enumerate() {
            for (k, x) in floats(row).into_iter().enumerate() {
                out[h.phi_index(l, k)] = x;
            }
        }
    }
    assert!(out.iter().all(|x| x.is_finite()), "every circuit parameter given once");
    out
}

fn observables(rec: &Value) -> Vec<PauliString> {
    rec["observables"].as_array().unwrap().iter().map(|o| PauliString::parse(o.as_str().unwrap()).unwrap()).collect()
}

fn scaled<T: Real>(s: &[T], bounds: &[T]) -> Vec<T> {
    s.iter().zip(bounds).map(|(x, b)| *x / *b).collect()
}

fn to<T: Real>(v: Vec<f64>) -> Vec<T> {
    v.into_iter().map(T::of).collect()
}

fn check_softmax_pqc<T: Real>(rec: &Value, reference: bool, tol: f64) {
    let name = rec["name"].as_str().unwrap();
    let layers = rec["layers"].as_u64().unwrap() as usize;
    let shape = VqcShape::Reupload(Reupload { qubits: 4, layers, encoding: Encoding::Identity });
    let obs = observables(rec);
    let mut q = vqc::<T>(shape, Readout::Weighted, &obs, noise(&rec["noise"]));
    q.set_reference_engines(reference);
    assert_eq!(q.circuit().moments() as u64, rec["moments"].as_u64().unwrap(), "{name}: moments");
    let mut params = circuit_params(&shape, &rec["params"]);
    params.extend(floats(&rec["params"]["w"]));
    let params: Vec<T> = to(params);
    let bounds: Vec<T> = to(floats(&rec["state_bounds"]));
    let beta = rec["beta"].as_f64().unwrap();
    for (i, sample) in rec["samples"].as_array().unwrap().iter().enumerate() {
        let what = format!("{name} sample {i} ({}, reference engines: {reference})", std::any::type_name::<T>());
        let s: Vec<T> = to(floats(&sample["state"]));
        let mut e = [T::zero(); 2];
        q.expectations(&params, &scaled(&s, &bounds), &mut e, &mut seeded(0)).unwrap();
        close(&format!("{what} expectations"), &e, &floats(&sample["expectations"]), tol);
        let mut model = ScaledInput::new(&mut *q, &bounds).unwrap();
        let mut z = [T::zero(); 2];
        model.forward(&params, &s, &mut z, &mut seeded(0)).unwrap();
        close(&format!("{what} preferences"), &z, &floats(&sample["preferences"]), tol);
        close(&format!("{what} probabilities"), &softmax(&z, beta), &floats(&sample["probabilities"]), tol);
    }
}

fn check_hqc<T: Real>(rec: &Value, reference: bool, tol: f64) {
    let name = rec["name"].as_str().unwrap();
    let layers = rec["layers"].as_u64().unwrap() as usize;
    let shape = VqcShape::Hqc(Hqc { qubits: 4, layers });
    let obs = observables(rec);
    let mut q = vqc::<T>(shape, Readout::Raw, &obs, noise(&rec["noise"]));
    q.set_reference_engines(reference);
    assert_eq!(q.circuit().moments() as u64, rec["moments"].as_u64().unwrap(), "{name}: moments");
    let mut params = circuit_params(&shape, &rec["params"]);
    for row in rec["head"]["W"].as_array().unwrap() {
        params.extend(floats(row));
    }
    params.extend(floats(&rec["head"]["b"]));
    let params: Vec<T> = to(params);
    let bounds: Vec<T> = to(floats(&rec["state_bounds"]));
    let beta = rec["beta"].as_f64().unwrap();
    for (i, sample) in rec["samples"].as_array().unwrap().iter().enumerate() {
        let what = format!("{name} sample {i} ({}, reference engines: {reference})", std::any::type_name::<T>());
        let s: Vec<T> = to(floats(&sample["state"]));
        let mut e = [T::zero(); 4];
        q.expectations(&params[..shape.param_len()], &scaled(&s, &bounds), &mut e, &mut seeded(0)).unwrap();
        close(&format!("{what} expectations"), &e, &floats(&sample["expectations"]), tol);
        let head = DenseHead::actor_critic(&mut *q, 2).unwrap();
        assert_eq!(head.param_len(), 169);
        let mut model = ScaledInput::new(head, &bounds).unwrap();
        let mut out = [T::zero(); 3];
        model.forward(&params, &s, &mut out, &mut seeded(0)).unwrap();
        close(&format!("{what} outputs"), &out, &floats(&sample["outputs"]), tol);
        close(&format!("{what} probabilities"), &softmax(&out[..2], beta), &floats(&sample["probabilities"]), tol);
        close(&format!("{what} value"), &out[2..], &[sample["value"].as_f64().unwrap()], tol);
    }
}

#[test]
fn policies_match_cirq() {
    let recs = load();
    let (mut pqc, mut hqc) = (0, 0);
    for rec in &recs {
        for reference in [false, true] {
            match rec["model"].as_str().unwrap() {
                "softmax_pqc" => {
                    check_softmax_pqc::<f64>(rec, reference, 1e-10);
                    check_softmax_pqc::<f32>(rec, reference, 1e-5);
                }
                "hqc" => {
                    check_hqc::<f64>(rec, reference, 1e-10);
                    check_hqc::<f32>(rec, reference, 1e-5);
                }
                m => panic!("unknown model {m}"),
            }
        }
        match rec["model"].as_str().unwrap() {
            "softmax_pqc" => pqc += 1,
            _ => hqc += 1,
        }
    }
    // Noiseless and depolarizing for each.
    assert_eq!((pqc, hqc), (2, 2));
}
