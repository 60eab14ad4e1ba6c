//! The learning stack end to end on a small deterministic chain: both Q-functions learn the optimal policy,
//! the same seed gives bit-identical parameters, and every model gradient equals finite differences.

use decohere_core::model::OneAtATime;
use decohere_core::sim::rng::seeded;
use decohere_core::{
    Activation, Channel, Dqn, DqnConfig, Error, Estimator, Exploration, Mlp, MlpShape, Model, NoiseModel, PauliString,
    Reupload, TargetUpdate, Vqc,
};

mod common;
use common::Chain;

fn config() -> DqnConfig {
    let mut c = DqnConfig::TFQ;
    c.memory = 512;
    c.gamma = 0.9;
    c.train_every = 1;
    c.target = TargetUpdate::Hard { every: 20 };
    c.exploration = Exploration::Multiplicative { start: 1.0, floor: 0.05, decay: 0.97 };
    c.adam.learning_rates = [0.02, 0.02, 0.05, 0.02];
    c
}

type VqcAgent = Dqn<f64, Vqc<f64, 4, 32, 64>, 64, 4, 512>;
type MlpAgent = Dqn<f64, Mlp<f64, 16>, 128, 4, 512>;

fn vqc_agent(seed: u64, noise: NoiseModel<f64>) -> Box<VqcAgent> {
    let shape = Reupload { qubits: 2, layers: 2, encoding: decohere_core::Encoding::Identity };
    let obs = [PauliString::z(0), PauliString::z(1)];
    let q = Vqc::new(shape, &obs, noise, Estimator::Exact).unwrap();
    Box::new(Dqn::new(q, config(), seed).unwrap())
}

fn mlp_agent(seed: u64) -> Box<MlpAgent> {
    let shape = MlpShape { inputs: 2, hidden: [8, 0], outputs: 2, activation: Activation::Tanh };
    let mut c = config();
    c.adam.learning_rates[0] = 0.01;
    Box::new(Dqn::new(Mlp::new(shape).unwrap(), c, seed).unwrap())
}

fn optimal<Q: Model<f64>, const P: usize, const O: usize, const C: usize>(agent: &mut Dqn<f64, Q, P, O, C>) -> bool {
    (0..3).all(|pos| {
        let obs = [(pos >> 1) as f64, (pos & 1) as f64];
        agent.greedy(&obs).unwrap() == 1
    })
}

fn train<Q: Model<f64>, const P: usize, const O: usize, const C: usize>(
    agent: &mut Dqn<f64, Q, P, O, C>,
    episodes: usize,
) {
    let mut env = Chain::new();
    for _ in 0..episodes {
        agent.train_episode(&mut env, None).unwrap();
    }
}

#[test]
fn vqc_learns_the_chain() {
    let mut agent = vqc_agent(1, NoiseModel::Noiseless);
    train(&mut *agent, 150);
    assert!(optimal(&mut *agent), "VQC did not learn to walk right");
    let stats = agent.eval_episode(&mut Chain::new(), None).unwrap();
    assert_eq!((stats.steps, stats.episode_return), (3, 1.0));
}

#[test]
fn noisy_vqc_learns_the_chain() {
    let mut agent = vqc_agent(2, NoiseModel::PerMoment(Channel::depolarize(0.003).unwrap()));
    train(&mut *agent, 150);
    assert!(optimal(&mut *agent), "noisy VQC did not learn to walk right");
}

#[test]
fn mlp_learns_the_chain() {
    let mut agent = mlp_agent(3);
    train(&mut *agent, 150);
    assert!(optimal(&mut *agent), "MLP did not learn to walk right");
}

#[test]
fn same_seed_same_parameters_bit_for_bit() {
    let run = |seed| {
        let mut a = vqc_agent(seed, NoiseModel::PerMoment(Channel::depolarize(0.01).unwrap()));
        train(&mut *a, 20);
        a.params().to_vec()
    };
    let (a, b, c) = (run(5), run(5), run(6));
    assert_eq!(a.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), b.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
    assert_ne!(a, c);
    let run_mlp = |seed| {
        let mut a = mlp_agent(seed);
        train(&mut *a, 20);
        a.params().to_vec()
    };
    assert_eq!(run_mlp(9), run_mlp(9));
}

#[test]
fn parameter_counts_match_seed_003_table_1() {
    fn vqc_count<const D: usize>(actions: usize) -> usize {
        let n = D.trailing_zeros() as usize;
        let shape = Reupload { qubits: n, layers: 5, encoding: decohere_core::Encoding::Tanh };
        let obs: Vec<_> = (0..actions).map(PauliString::z).collect();
        Vqc::<f64, D, 1, 512>::new(shape, &obs, NoiseModel::Noiseless, Estimator::Exact).unwrap().param_len()
    }
    // Models carry their density-matrix workspace: build the big ones on a thread with room for it.
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(|| {
            assert_eq!(vqc_count::<16>(2), 94);
            assert_eq!(vqc_count::<16>(4), 96);
            assert_eq!(vqc_count::<32>(4), 119);
            assert_eq!(vqc_count::<64>(4), 142);
            assert_eq!(vqc_count::<128>(4), 165);
            assert_eq!(vqc_count::<256>(4), 188);
        })
        .unwrap()
        .join()
        .unwrap();
    // 14 qubits, 4 actions: counted from the shape (a 14-qubit density matrix does not belong in a test).
    let shape = Reupload { qubits: 14, layers: 5, encoding: decohere_core::Encoding::Tanh };
    assert_eq!(shape.param_len() + 4, 326);
}

fn fd_check<Q: Model<f64>>(q: &mut Q, params: &[f64], obs: &[f64]) {
    let k = q.output_len();
    let weights: Vec<f64> = (0..k).map(|a| 0.3 + 0.7 * a as f64 - 0.4 * (a % 2) as f64).collect();
    let mut rng = seeded(0);
    let loss = |q: &mut Q, p: &[f64]| {
        let mut out = vec![0.0; k];
        q.forward(p, obs, &mut out, &mut seeded(0)).unwrap();
        out.iter().zip(&weights).map(|(o, w)| o * w).sum::<f64>()
    };
    let mut grad = vec![0.0; params.len()];
    let mut out = vec![0.0; k];
    q.forward_vjp(params, obs, &mut out, &mut |_, d: &mut [f64]| d.copy_from_slice(&weights), &mut grad, &mut rng)
        .unwrap();
    let h = 1e-5;
    let scale = grad.iter().fold(1e-3f64, |m, g| m.max(g.abs()));
    for i in 0..params.len() {
        let mut p = params.to_vec();
        p[i] += h;
        let fp = loss(q, &p);
        p[i] -= 2.0 * h;
        let fm = loss(q, &p);
        let fd = (fp - fm) / (2.0 * h);
        assert!((grad[i] - fd).abs() <= 1e-7 * scale, "param {i}: exact {} vs fd {fd}", grad[i]);
    }
}

#[test]
fn model_gradients_match_finite_differences() {
    let obs = [0.3, -1.2, 0.8, 2.0];
    for noise in [NoiseModel::Noiseless, NoiseModel::PerMoment(Channel::depolarize(0.01).unwrap())] {
        let shape = Reupload { qubits: 4, layers: 3, encoding: decohere_core::Encoding::Tanh };
        let paulis = [PauliString::parse("Z0Z1").unwrap(), PauliString::parse("Z2Z3").unwrap()];
        let mut q = Box::new(Vqc::<f64, 16, 8, 128>::new(shape, &paulis, noise, Estimator::Exact).unwrap());
        let mut p = vec![0.0; q.param_len()];
        q.init(&mut p, &mut seeded(4)).unwrap();
        p.iter_mut().enumerate().for_each(|(i, x)| *x += 0.01 * i as f64);
        fd_check(&mut *q, &p, &obs);
    }
    for hidden in [[13, 0], [9, 4]] {
        for activation in [Activation::Tanh, Activation::Relu] {
            let mut q = Mlp::<f64, 16>::new(MlpShape { inputs: 4, hidden, outputs: 3, activation }).unwrap();
            let mut p = vec![0.0; q.param_len()];
            q.init(&mut p, &mut seeded(2)).unwrap();
            p.iter_mut().enumerate().for_each(|(i, x)| *x += 0.003 * i as f64);
            fd_check(&mut q, &p, &obs);
        }
    }
}

#[test]
fn bad_inputs_are_errors() {
    let mut agent = vqc_agent(1, NoiseModel::Noiseless);
    assert_eq!(agent.greedy(&[0.0]), Err(Error::LengthMismatch { got: 1, expected: 2 }));
    assert_eq!(agent.greedy(&[f64::NAN, 0.0]), Err(Error::NonFinite));
    assert_eq!(agent.observe(&[0.0, 0.0], 0, f64::INFINITY, &[0.0, 1.0], false), Err(Error::NonFinite));
    assert_eq!(
        agent.observe(&[0.0, 0.0], 5, 0.0, &[0.0, 1.0], false),
        Err(Error::IndexOutOfRange { index: 5, len: 2 })
    );
    assert!(matches!(agent.update(), Err(Error::NotEnoughSamples { .. })));
    let mut bad = DqnConfig::TFQ;
    bad.memory = 8;
    bad.gamma = 1.5;
    let shape = MlpShape { inputs: 2, hidden: [4, 0], outputs: 2, activation: Activation::Tanh };
    assert!(Dqn::<f64, _, 64, 4, 8>::new(Mlp::<f64, 8>::new(shape).unwrap(), bad, 0).is_err());
}

/// An agent over a borrowed model (`&mut Vqc`) trains exactly as one that owns its model.
#[test]
fn borrowed_model_trains_like_an_owned_one() {
    let noise = NoiseModel::PerMoment(Channel::depolarize(0.01).unwrap());
    let mut owned = vqc_agent(4, noise);
    train(&mut *owned, 10);
    let shape = Reupload { qubits: 2, layers: 2, encoding: decohere_core::Encoding::Identity };
    let mut model = Box::new(
        Vqc::<f64, 4, 32, 64>::new(shape, &[PauliString::z(0), PauliString::z(1)], noise, Estimator::Exact).unwrap(),
    );
    let mut borrowed =
        Box::new(Dqn::<f64, &mut Vqc<f64, 4, 32, 64>, 64, 4, 512>::new(&mut *model, config(), 4).unwrap());
    train(&mut *borrowed, 10);
    assert_eq!(owned.params(), borrowed.params());
}

/// The VQC evaluates an update's samples side by side (noiseless on the statevector, noisy in the Pauli
/// basis); the agent's parameters after training are the same bits as with one sample at a time (batches of
/// 16 and 7, plain and double DQN, tanh encoding; noiseless, depolarizing and hardware-like noise).
#[test]
fn batched_updates_are_one_at_a_time_bit_for_bit() {
    for noise in
        [NoiseModel::Noiseless, NoiseModel::per_moment_depolarize(0.01).unwrap(), NoiseModel::hardware(3.0).unwrap()]
    {
        batched_updates_are_one_at_a_time_under(noise);
    }
}

fn batched_updates_are_one_at_a_time_under(noise: NoiseModel<f64>) {
    let shape = Reupload { qubits: 2, layers: 3, encoding: decohere_core::Encoding::Tanh };
    let obs = [PauliString::z(0), PauliString::z(1)];
    let model = || Vqc::<f64, 4, 32, 64>::new(shape, &obs, noise, Estimator::Exact).unwrap();
    for (batch, double) in [(16, false), (7, true)] {
        let mut c = config();
        c.batch_size = batch;
        c.double_dqn = double;
        let mut batched = Box::new(Dqn::<f64, _, 64, 4, 512>::new(model(), c, 9).unwrap());
        let mut single = Box::new(Dqn::<f64, _, 64, 4, 512>::new(OneAtATime(model()), c, 9).unwrap());
        train(&mut *batched, 15);
        train(&mut *single, 15);
        assert!(batched.steps() > 100, "too short to test anything");
        let bits = |p: &[f64]| p.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(batched.params()), bits(single.params()), "batch {batch}, double {double}, {noise:?}");
    }
}

/// The MLP's batched passes (samples side by side in lanes) give one-at-a-time's outputs and gradients to
/// the bit, for one to three hidden layers, both activations and batches that do and do not fill the lanes.
#[test]
fn batched_mlp_passes_equal_one_at_a_time_to_the_bit() {
    use decohere_core::model::Model;
    for (hidden, act) in
        [(&[7][..], Activation::Tanh), (&[5, 6][..], Activation::Relu), (&[9, 4, 6][..], Activation::Tanh)]
    {
        let mlp = || Mlp::<f64, 16>::with_hidden(3, hidden, 5, act).unwrap();
        let (mut batched, mut single) = (mlp(), OneAtATime(mlp()));
        let mut params = vec![0.0; batched.param_len()];
        batched.init(&mut params, &mut seeded(4)).unwrap();
        params.iter_mut().enumerate().for_each(|(i, p)| *p += 0.01 * i as f64); // non-zero biases too
        for count in [1, 3, 4, 9] {
            let obs: Vec<f64> = (0..3 * count).map(|i| ((i * 7 % 11) as f64 - 5.0) / 3.0).collect();
            let (mut a, mut b) = (vec![0.0; 5 * count], vec![0.0; 5 * count]);
            batched.forward_batch(&params, &obs, count, &mut a, &mut seeded(0)).unwrap();
            single.forward_batch(&params, &obs, count, &mut b, &mut seeded(0)).unwrap();
            assert_eq!(
                a.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                b.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
            let (mut ga, mut gb) = (vec![0.0; params.len()], vec![0.0; params.len()]);
            let mut seed = |i: usize, o: &[f64], d: &mut [f64]| {
                d.iter_mut().zip(o).enumerate().for_each(|(j, (d, o))| *d = o * (i + j) as f64 - 0.5)
            };
            batched.forward_vjp_batch(&params, &obs, count, &mut a, &mut seed, &mut ga, &mut seeded(0)).unwrap();
            let mut seed = |i: usize, o: &[f64], d: &mut [f64]| {
                d.iter_mut().zip(o).enumerate().for_each(|(j, (d, o))| *d = o * (i + j) as f64 - 0.5)
            };
            single.forward_vjp_batch(&params, &obs, count, &mut b, &mut seed, &mut gb, &mut seeded(0)).unwrap();
            assert!(ga.iter().zip(&gb).all(|(x, y)| x.to_bits() == y.to_bits()), "{hidden:?}, {count} samples");
        }
    }
}
