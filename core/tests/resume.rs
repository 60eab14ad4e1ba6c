//! Resuming: every agent's state walk, saved after some episodes and loaded into an agent built from another
//! seed, continues to the same bits as the agent that never stopped — including a PPO rollout and a REINFORCE
//! batch that span the episode boundary where the state was saved, and DQN's replay ring. Arbitrary words
//! make a load fail or succeed, never panic.

use decohere_core::sim::rng::{seeded, Rng};
use decohere_core::{
    A2c, A2cConfig, Activation, C51Config, Channel, Dqn, DqnConfig, Environment, Estimator, Exploration, Horizon, Mlp,
    MlpShape, NoiseModel, PauliString, Ppo, PpoConfig, PrioritizedConfig, PrioritizedReplay, Reinforce,
    ReinforceConfig, Resumable, Reupload, StateVisitor, TargetUpdate, Vqc, C51,
};

mod common;
use common::Chain;

struct Save(Vec<u64>);
impl StateVisitor for Save {
    fn word(&mut self, w: &mut u64) {
        self.0.push(*w);
    }
}

/// Feeds words back; past the end it feeds zeros and counts them.
struct Load<'a> {
    words: &'a [u64],
    at: usize,
}
impl StateVisitor for Load<'_> {
    fn word(&mut self, w: &mut u64) {
        *w = self.words.get(self.at).copied().unwrap_or(0);
        self.at += 1;
    }
}

fn save<A: Resumable + ?Sized>(a: &mut A) -> Vec<u64> {
    let mut s = Save(Vec::new());
    a.visit_state(&mut s).unwrap();
    s.0
}

fn load<A: Resumable + ?Sized>(a: &mut A, words: &[u64]) {
    let mut l = Load { words, at: 0 };
    a.visit_state(&mut l).unwrap();
    assert_eq!(l.at, words.len(), "the walk reads what it wrote");
}

/// One episode of the policy agents' loop.
macro_rules! pg_episodes {
    ($agent:expr, $n:expr) => {
        for _ in 0..$n {
            let mut env = Chain::new();
            let (mut obs, mut next) = ([0.0; 2], [0.0; 2]);
            env.reset(None, &mut obs).unwrap();
            loop {
                let a = $agent.act(&obs).unwrap();
                let s = env.step(a, &mut next).unwrap();
                $agent.observe(&obs, a, s.reward, &next, s.terminated, s.truncated).unwrap();
                obs = next;
                if s.terminated || s.truncated {
                    break;
                }
            }
            $agent.end_episode().unwrap();
        }
    };
}

/// Trains `a` 7 episodes, moves its state into `b` (built from another seed), trains both 9 more, and asks
/// for the same state to the bit.
macro_rules! resumes_exactly {
    ($a:expr, $b:expr, $episodes:ident) => {{
        let (mut a, mut b) = ($a, $b);
        $episodes!(a, 7);
        let words = save(&mut *a);
        assert_ne!(words, save(&mut *b), "the second agent starts elsewhere");
        load(&mut *b, &words);
        $episodes!(a, 9);
        $episodes!(b, 9);
        assert_eq!(save(&mut *a), save(&mut *b));
        assert_eq!(a.params(), b.params());
        words.len()
    }};
}

macro_rules! dqn_episodes {
    ($agent:expr, $n:expr) => {
        for _ in 0..$n {
            $agent.train_episode(&mut Chain::new(), None).unwrap();
        }
    };
}

fn mlp(outputs: usize) -> Mlp<f64, 16> {
    Mlp::new(MlpShape { inputs: 2, hidden: [8, 0], outputs, activation: Activation::Tanh }).unwrap()
}

fn vqc(outputs: usize) -> Vqc<f64, 4, 32, 64> {
    let shape = Reupload { qubits: 2, layers: 2, encoding: decohere_core::Encoding::Identity };
    let obs = [PauliString::z(0), PauliString::z(1), PauliString::z_product(&[0, 1]).unwrap()];
    let noise = NoiseModel::PerMoment(Channel::depolarize(0.01).unwrap());
    Vqc::new(shape, &obs[..outputs], noise, Estimator::Exact).unwrap()
}

type VqcDqn = Dqn<f64, Vqc<f64, 4, 32, 64>, 64, 4, 512>;

fn dqn(seed: u64) -> Box<VqcDqn> {
    let mut c = DqnConfig::TFQ;
    c.memory = 40; // smaller than the transitions of 7 episodes: the ring has wrapped when it is saved
    c.train_every = 3;
    c.target = TargetUpdate::Hard { every: 7 };
    Box::new(Dqn::new(vqc(2), c, seed).unwrap())
}

#[test]
fn dqn_resumes_to_the_same_bits() {
    let n = resumes_exactly!(dqn(3), dqn(99), dqn_episodes);
    // Parameters, target and Adam's three moment arrays of every slot, a full ring of 40 transitions.
    assert!(n > 5 * 64 + 40 * 10, "{n} words");
}

#[test]
fn c51_and_prioritized_dqn_resume_to_the_same_bits() {
    // A ring of 40 that has wrapped, priorities learnt from a few updates, β still annealing.
    let per = Some(PrioritizedConfig { beta_steps: 500, ..PrioritizedConfig::SCHAUL });
    let c = C51Config {
        memory: 40,
        train_every: 3,
        learning_starts: 16,
        batch_size: 8,
        target: TargetUpdate::Hard { every: 7 },
        exploration: Exploration::Multiplicative { start: 1.0, floor: 0.05, decay: 0.9 },
        atoms: 11,
        v_min: -1.0,
        v_max: 1.0,
        prioritized: per,
        ..C51Config::SEED001
    };
    let c51 = |seed| {
        let q = Mlp::<f64, 32>::with_hidden(2, &[8], 2 * 11, Activation::Tanh).unwrap();
        Box::new(C51::<f64, _, 512, 4, 64, 32, PrioritizedReplay<64>>::new(q, 2, c, seed).unwrap())
    };
    let n = resumes_exactly!(c51(3), c51(99), dqn_episodes);
    assert!(n > 3 * 200 + 40 * 7 + 64, "{n} words");

    let mut dc = DqnConfig::TFQ;
    dc.memory = 40;
    dc.train_every = 3;
    dc.prioritized = per;
    let d = |seed| Box::new(Dqn::<f64, _, 64, 4, 64, PrioritizedReplay<64>>::new(mlp(2), dc, seed).unwrap());
    resumes_exactly!(d(3), d(99), dqn_episodes);
}

#[test]
fn reinforce_a2c_and_ppo_resume_to_the_same_bits() {
    let mut rc = ReinforceConfig::TFQ;
    rc.episodes_per_batch = 3; // 7 episodes: the saved rollout holds the 7th
    let r = |seed| Box::new(Reinforce::<f64, _, 64, 2, 64>::new(mlp(2), rc, seed).unwrap());
    resumes_exactly!(r(3), r(99), pg_episodes);

    let mut ac = A2cConfig::SEED002_CLASSICAL;
    ac.episodes_per_update = 2;
    let a = |seed| Box::new(A2c::<f64, _, 64, 2, 64>::new(vqc(3), ac, seed).unwrap());
    resumes_exactly!(a(3), a(99), pg_episodes);

    let mut pc = PpoConfig::CLEANRL;
    pc.horizon = Horizon::Steps(13); // rollouts cut across episodes
    pc.minibatches = 2;
    let p = |seed| Box::new(Ppo::<f64, _, 64, 2, 64>::new(mlp(3), pc, seed).unwrap());
    resumes_exactly!(p(3), p(99), pg_episodes);
}

/// Random words, and a real state with one word changed, load or fail; they never panic.
#[test]
fn arbitrary_words_never_panic() {
    let mut good = dqn(3);
    dqn_episodes!(good, 7);
    let words = save(&mut *good);
    let mut rng = seeded(1);
    for trial in 0..200 {
        let mut w = words.clone();
        if trial % 2 == 0 {
            w.iter_mut().for_each(|x| *x = rng.next_u64());
        } else {
            let i = (rng.next_u64() % w.len() as u64) as usize;
            w[i] = rng.next_u64();
        }
        let mut a = dqn(5);
        let _ = a.visit_state(&mut Load { words: &w, at: 0 });
    }
}

/// A state saved by a model of another shape (more layers: more parameters) is refused, not loaded into this
/// model's slots, even though the compiled capacities (and so the number of words) are the same.
#[test]
fn a_state_of_another_shape_is_refused() {
    let mut small = dqn(3);
    let words = save(&mut *small);
    let shape = Reupload { qubits: 2, layers: 1, encoding: decohere_core::Encoding::Identity };
    let noise = NoiseModel::PerMoment(Channel::depolarize(0.01).unwrap());
    let q = Vqc::new(shape, &[PauliString::z(0), PauliString::z(1)], noise, Estimator::Exact).unwrap();
    let mut c = DqnConfig::TFQ;
    c.memory = 40;
    let mut other: Box<VqcDqn> = Box::new(Dqn::new(q, c, 3).unwrap());
    let e = other.visit_state(&mut Load { words: &words, at: 0 });
    assert!(matches!(e, Err(decohere_core::Error::LengthMismatch { .. })), "{e:?}");
}
