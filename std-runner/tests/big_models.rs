//! The runner's checks of models past 4 qubits. They live here, against the library as every user links it,
//! because the runner's own unit-test build compiles quantum models for 1–4 qubits only
//! (`std-runner/src/model/qubits.rs`: the bigger sizes were most of that build's time).

use decohere::agent::{build, with_agent_stack, AlgoSpec};
use decohere::error::Result;
use decohere::model::vqc::VqcSpec;
use decohere::model::{BoxedModel, BuildContext, ModelSpec};
use decohere::presets::train_preset;
use decohere::spec::{NoiseSpec, Precision};
use decohere_core::model::Model;
use decohere_core::sim::rng::seeded;
use decohere_core::{C51Config, Estimator};

/// Builds a `qubits`-qubit VQC (2 actions, f64) under `noise` and `estimator` and returns its parameter
/// count and the Q-values of a fixed observation at its initial parameters.
fn build_and_run(qubits: usize, noise: &NoiseSpec, estimator: Estimator) -> Result<(usize, Vec<f64>)> {
    let spec = ModelSpec::Vqc(VqcSpec { layers: 2, ..VqcSpec::default() });
    spec.validate(qubits, 2)?;
    let noise = *noise;
    with_agent_stack(move || {
        let ctx = BuildContext {
            inputs: qubits,
            outputs: 2,
            critic: false,
            noise: &noise,
            estimator,
            precision: Precision::F64,
        };
        let BoxedModel::F64(mut model) = spec.build_boxed(&ctx)? else {
            panic!("an f64 context gave an f32 model");
        };
        let mut rng = seeded(7);
        let mut params = vec![0.0; model.param_len()];
        model.init(&mut params, &mut rng)?;
        let obs: Vec<f64> = (0..model.input_len()).map(|i| 0.1 * i as f64 - 0.4).collect();
        let mut out = vec![0.0; model.output_len()];
        model.forward(&params, &obs, &mut out, &mut rng)?;
        Ok((model.param_len(), out))
    })
}

/// Past 10 qubits the VQC is compiled statevector only: it builds and runs noiseless and by trajectories
/// under noise, and refuses in one line what needs a density matrix (exact under noise, shots). The
/// core's `statevector_only` test checks these sizes' values and gradients against the reference.
#[test]
fn statevector_only_sizes_past_ten_qubits() {
    let noisy = NoiseSpec { p: 0.003, ..NoiseSpec::NONE };
    for n in [11, 16] {
        let (params, q) = build_and_run(n, &NoiseSpec::NONE, Estimator::Exact).unwrap();
        // λ: 2 layers × n; θ: (2 + 1) layers × n × 3 rotations; w: one per action.
        assert_eq!(params, 2 * n + 9 * n + 2, "{n} qubits");
        assert!(q.iter().all(|x| x.is_finite()), "{n} qubits: {q:?}");
        let (_, t) = build_and_run(n, &noisy, Estimator::Trajectories { count: 2 }).unwrap();
        assert!(t.iter().all(|x| x.is_finite()), "{n} qubits, trajectories: {t:?}");
        for estimator in [Estimator::Exact, Estimator::Shots { count: 10, readout: 0.0 }] {
            let noise = if estimator == Estimator::Exact { &noisy } else { &NoiseSpec::NONE };
            let e = build_and_run(n, noise, estimator).unwrap_err();
            assert!(e.0.contains(&format!("a {n}-qubit model has no density matrix")), "{e}");
            assert!(!e.0.contains('\n'), "{e}");
        }
    }
    let e = build_and_run(17, &NoiseSpec::NONE, Estimator::Exact).unwrap_err();
    assert!(e.0.contains("17 qubits asked for, 1..=16 are compiled in"), "{e}");
}

/// Seed 001's quantum agent (6 qubits): 3·(L+1)·6 rotations, 6·L input scalings and 3 output weights, for the
/// layer counts the thesis tried; its classical C51 network: 6 → 256 → 256 → 256 → 3 × 51.
#[test]
fn seed001_parameter_counts() {
    with_agent_stack(|| {
        for (layers, expected) in [(6, 165), (8, 213), (10, 261), (14, 357)] {
            let mut c = train_preset("seed001-acrobot-vqc").unwrap();
            c.model = VqcSpec { layers, ..VqcSpec::default() }.into();
            let agent = build(&c.agent_spec()).unwrap();
            assert_eq!(agent.param_len(), expected, "{layers} layers");
            println!("seed001 VQC, {layers} layers: {} parameters", agent.param_len());
        }
        let c51 = build(&train_preset("seed001-acrobot-c51").unwrap().agent_spec()).unwrap();
        assert_eq!(c51.param_len(), 7 * 256 + 2 * 257 * 256 + 257 * 153);
        // C51 on the VQC: the model keeps its three ⟨Z⟩ and a dense 3 → 3 × 51 head goes on top.
        let mut c = train_preset("seed001-acrobot-vqc").unwrap();
        c.set_algo_spec(AlgoSpec::C51(C51Config::SEED001));
        let agent = build(&c.agent_spec()).unwrap();
        assert_eq!(agent.params().len(), 213);
        assert_eq!(agent.algo_state()["categorical_head"].len(), 3 * 153 + 153);
    });
}
