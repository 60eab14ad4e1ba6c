//! C51 and prioritized replay end to end on the chain: a C51 MLP learns it (uniform and prioritized
//! draws), so does a VQC under a dense categorical head and a prioritized DQN; the same seed gives the same
//! bits; a prioritized sampler without a configuration draws exactly as the uniform one; and the C51 loss's
//! gradient through each model equals finite differences.

mod common;
use common::Chain;
use decohere_core::learn::value_support::cross_entropy;
use decohere_core::model::dense_head::DenseHead;
use decohere_core::sim::rng::seeded;
use decohere_core::{
    Activation, C51Config, Dqn, DqnConfig, Encoding, Error, Estimator, Exploration, Mlp, Model, NoiseModel,
    PauliString, PrioritizedConfig, PrioritizedReplay, ReplaySampler, Reupload, TargetUpdate, UniformReplay, Vqc, C51,
};

const ATOMS: usize = 21;

fn config() -> C51Config {
    C51Config {
        gamma: 0.9,
        batch_size: 16,
        memory: 512,
        train_every: 1,
        learning_starts: 16,
        target: TargetUpdate::Hard { every: 20 },
        exploration: Exploration::Multiplicative { start: 1.0, floor: 0.05, decay: 0.97 },
        // The chain's returns are 0 … 1; the support leaves room on both sides.
        atoms: ATOMS,
        v_min: -0.5,
        v_max: 1.5,
        adam: decohere_core::AdamConfig { learning_rates: [0.01; 4], ..decohere_core::AdamConfig::TFQ },
        ..C51Config::SEED001
    }
}

type MlpC51<S> = C51<f64, Mlp<f64, 64>, 1024, 4, 512, 64, S>;

fn mlp() -> Mlp<f64, 64> {
    Mlp::with_hidden(2, &[16], 2 * ATOMS, Activation::Tanh).unwrap()
}

fn mlp_agent<S: ReplaySampler>(seed: u64, prioritized: Option<PrioritizedConfig>) -> Box<MlpC51<S>> {
    Box::new(C51::new(mlp(), 2, C51Config { prioritized, ..config() }, seed).unwrap())
}

fn per() -> PrioritizedConfig {
    PrioritizedConfig { beta_steps: 1_000, ..PrioritizedConfig::SCHAUL }
}

/// Walks right from every cell, and the Q-values (means of the distributions) are near γ^k.
fn learned<A: FnMut(&[f64], &mut [f64])>(mut q: A) -> bool {
    (0..3).all(|pos| {
        let obs = [(pos >> 1) as f64, (pos & 1) as f64];
        let mut qv = [0.0; 2];
        q(&obs, &mut qv);
        let ideal = 0.9f64.powi(2 - pos);
        qv[1] > qv[0] && (qv[1] - ideal).abs() < 0.2
    })
}

fn train<T: FnMut(&mut Chain)>(episodes: usize, mut episode: T) {
    let mut env = Chain::new();
    (0..episodes).for_each(|_| episode(&mut env));
}

#[test]
fn c51_mlp_learns_the_chain_and_its_values() {
    let mut agent = mlp_agent::<UniformReplay>(3, None);
    train(150, |env| {
        agent.train_episode(env, None).unwrap();
    });
    assert!(learned(|o, q| agent.q_values(o, q).unwrap()), "C51 MLP did not learn the chain");
    let stats = agent.eval_episode(&mut Chain::new(), None).unwrap();
    assert_eq!((stats.steps, stats.episode_return), (3, 1.0));
    // Each action's distribution is a distribution.
    let mut p = [0.0; 2 * ATOMS];
    agent.distributions(&[0.0, 1.0], &mut p).unwrap();
    assert!(p.chunks(ATOMS).all(|d| (d.iter().sum::<f64>() - 1.0).abs() < 1e-12 && d.iter().all(|&x| x >= 0.0)));
}

#[test]
fn c51_with_prioritized_replay_learns_the_chain() {
    let mut agent = mlp_agent::<PrioritizedReplay<512>>(4, Some(per()));
    train(150, |env| {
        agent.train_episode(env, None).unwrap();
    });
    assert!(learned(|o, q| agent.q_values(o, q).unwrap()), "prioritized C51 did not learn the chain");
    // Priorities moved away from the initial 1.
    let s = agent.sampler();
    assert!((0..agent.replay().len()).any(|i| s.priority(i).unwrap() != 1.0));
}

#[test]
fn a_vqc_under_a_dense_categorical_head_learns_the_chain() {
    let shape = Reupload { qubits: 2, layers: 2, encoding: Encoding::Identity };
    let zs = [PauliString::z(0), PauliString::z(1)];
    let vqc = Vqc::<f64, 4, 32, 64>::new(shape, &zs, NoiseModel::Noiseless, Estimator::Exact).unwrap();
    let head = DenseHead::new(vqc, 2 * ATOMS).unwrap();
    let mut c = config();
    c.adam.learning_rates = [0.02, 0.02, 0.05, 0.02];
    let mut agent = Box::new(C51::<f64, _, 256, 4, 512, 64>::new(head, 2, c, 5).unwrap());
    train(200, |env| {
        agent.train_episode(env, None).unwrap();
    });
    let walks = agent.eval_episode(&mut Chain::new(), None).unwrap();
    assert_eq!((walks.steps, walks.episode_return), (3, 1.0), "the VQC-C51 agent does not walk to the goal");
}

#[test]
fn dqn_with_prioritized_replay_learns_the_chain() {
    let mut c = DqnConfig::TFQ;
    c.memory = 512;
    c.gamma = 0.9;
    c.train_every = 1;
    c.target = TargetUpdate::Hard { every: 20 };
    c.exploration = Exploration::Multiplicative { start: 1.0, floor: 0.05, decay: 0.97 };
    c.adam.learning_rates = [0.01; 4];
    c.prioritized = Some(per());
    let q = Mlp::<f64, 16>::with_hidden(2, &[8], 2, Activation::Tanh).unwrap();
    let mut agent = Box::new(Dqn::<f64, _, 128, 4, 512, PrioritizedReplay<512>>::new(q, c, 3).unwrap());
    train(150, |env| {
        agent.train_episode(env, None).unwrap();
    });
    let walks = agent.eval_episode(&mut Chain::new(), None).unwrap();
    assert_eq!((walks.steps, walks.episode_return), (3, 1.0));
    // A uniform agent refuses a prioritized configuration instead of ignoring it.
    let q = Mlp::<f64, 16>::with_hidden(2, &[8], 2, Activation::Tanh).unwrap();
    let e = Dqn::<f64, _, 128, 4, 512>::new(q, c, 3).err().unwrap();
    assert!(matches!(e, Error::InvalidHyperparameter { name: "prioritized alpha", .. }), "{e:?}");
}

#[test]
fn a_prioritized_sampler_without_a_config_is_the_uniform_one_to_the_bit() {
    let mut u = mlp_agent::<UniformReplay>(8, None);
    let mut p = mlp_agent::<PrioritizedReplay<512>>(8, None);
    train(40, |env| {
        let a = u.train_episode(env, None).unwrap();
        let b = p.train_episode(&mut Chain::new(), None).unwrap();
        assert_eq!(a, b);
    });
    assert_eq!(u.params(), p.params());
}

#[test]
fn same_seed_same_bits() {
    let run = |seed| {
        let mut a = mlp_agent::<PrioritizedReplay<512>>(seed, Some(per()));
        train(30, |env| {
            a.train_episode(env, None).unwrap();
        });
        a.params().to_vec()
    };
    let (x, y, z) = (run(11), run(11), run(12));
    assert!(x.iter().zip(&y).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert_ne!(x, z);
}

/// The loss `−Σ m ln softmax(z_a)` of one transition through `model`, and its gradient by the model's
/// vector-Jacobian product, against central differences.
fn check_gradient<M: Model<f64>>(mut model: M, obs: &[f64], action: usize) {
    let n = model.param_len();
    let mut params = vec![0.0; n];
    model.init(&mut params, &mut seeded(21)).unwrap();
    let k = model.output_len();
    // A target distribution with mass on three atoms.
    let mut target = [0.0; ATOMS];
    (target[3], target[4], target[12]) = (0.25, 0.5, 0.25);
    let slice = action * ATOMS..(action + 1) * ATOMS;
    let loss = |model: &mut M, p: &[f64]| {
        let mut out = vec![0.0; k];
        model.forward(p, obs, &mut out, &mut seeded(0)).unwrap();
        cross_entropy(&out[slice.clone()], &target, &mut [0.0; ATOMS])
    };
    let mut grad = vec![0.0; n];
    let mut out = vec![0.0; k];
    let mut seed = |o: &[f64], d: &mut [f64]| {
        d.iter_mut().for_each(|x| *x = 0.0);
        cross_entropy(&o[slice.clone()], &target, &mut d[slice.clone()]);
    };
    model.forward_vjp(&params, obs, &mut out, &mut seed, &mut grad, &mut seeded(0)).unwrap();
    let h = 1e-6;
    let mut worst = 0.0f64;
    for i in (0..n).step_by(n.div_ceil(60)) {
        let (mut a, mut b) = (params.clone(), params.clone());
        a[i] += h;
        b[i] -= h;
        let fd = (loss(&mut model, &a) - loss(&mut model, &b)) / (2.0 * h);
        worst = worst.max((fd - grad[i]).abs());
    }
    assert!(worst < 1e-7, "largest deviation from finite differences {worst:e}");
}

#[test]
fn c51_loss_gradients_equal_finite_differences() {
    check_gradient(Mlp::<f64, 64>::with_hidden(2, &[16, 12, 8], 2 * ATOMS, Activation::Relu).unwrap(), &[0.3, -0.7], 1);
    check_gradient(mlp(), &[1.0, 0.0], 0);
    let shape = Reupload { qubits: 2, layers: 2, encoding: Encoding::Identity };
    let zs = [PauliString::z(0), PauliString::z(1)];
    let noisy = NoiseModel::per_moment_depolarize(0.01).unwrap();
    let vqc = Vqc::<f64, 4, 32, 64>::new(shape, &zs, noisy, Estimator::Exact).unwrap();
    check_gradient(DenseHead::new(vqc, 2 * ATOMS).unwrap(), &[0.4, 1.1], 1);
}

#[test]
fn bad_configurations_are_refused() {
    let bad = |c: C51Config| C51::<f64, _, 1024, 4, 512, 64>::new(mlp(), 2, c, 0).err().unwrap();
    assert!(matches!(bad(C51Config { atoms: 1, ..config() }), Error::InvalidHyperparameter { name: "atoms", .. }));
    assert!(matches!(bad(C51Config { v_max: -0.5, ..config() }), Error::InvalidHyperparameter { name: "v_max", .. }));
    let alpha = PrioritizedConfig { alpha: -1.0, ..per() };
    assert!(matches!(
        bad(C51Config { prioritized: Some(alpha), ..config() }),
        Error::InvalidHyperparameter { name: "alpha", .. }
    ));
    // The model must have actions × atoms outputs.
    assert_eq!(bad(C51Config { atoms: 11, ..config() }), Error::LengthMismatch { got: 42, expected: 22 });
    let wide = Mlp::<f64, 128>::with_hidden(2, &[4], 2 * 51, Activation::Tanh).unwrap();
    let e = C51::<f64, _, 1024, 4, 512, 64>::new(wide, 2, C51Config { atoms: 51, ..config() }, 0).err().unwrap();
    assert_eq!(e, Error::CapacityExceeded { capacity: 64 });
}
