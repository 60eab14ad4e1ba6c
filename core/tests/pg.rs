//! The policy-gradient agents end to end: each loss's gradient with respect to the model parameters equals
//! finite differences (an MLP and a noisy VQC), each agent learns a two-armed bandit and a short chain with
//! both models, and the same seed gives the same parameters bit for bit.

use decohere_core::learn::pg_loss::{gaussian_sample_loss, LossSpec, SampleTargets};
use decohere_core::sim::rng::seeded;
use decohere_core::{
    A2c, A2cConfig, Activation, Channel, EnvError, Environment, Error, Estimator, GaussianHead, Horizon, Mlp, MlpShape,
    Model, NoiseModel, PauliString, Ppo, PpoConfig, Reinforce, ReinforceConfig, Reupload, Step, Vqc,
};

// ---------------------------------------------------------------------------------------------------------
// Environments
// ---------------------------------------------------------------------------------------------------------

/// Two arms, one-step episodes: arm 1 pays 1, arm 0 pays 0. The observation is a constant.
struct Bandit;

impl Environment<f64> for Bandit {
    fn observation_len(&self) -> usize {
        2
    }
    fn action_count(&self) -> usize {
        2
    }
    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        obs.copy_from_slice(&[0.5, -0.5]);
        Ok(())
    }
    fn step(&mut self, action: usize, obs: &mut [f64]) -> Result<Step<f64>, EnvError> {
        obs.copy_from_slice(&[0.5, -0.5]);
        Ok(Step { reward: if action == 1 { 1.0 } else { 0.0 }, terminated: true, truncated: false })
    }
}

/// A chain of 4 cells from cell 0; action 1 moves right, 0 left; reward 1 on reaching cell 3 (terminal);
/// truncated after 12 steps. Observation: the cell's 2-bit code.
struct Chain {
    pos: usize,
    t: usize,
}

impl Chain {
    fn write(&self, obs: &mut [f64]) {
        obs[0] = (self.pos >> 1) as f64;
        obs[1] = (self.pos & 1) as f64;
    }
}

impl Environment<f64> for Chain {
    fn observation_len(&self) -> usize {
        2
    }
    fn action_count(&self) -> usize {
        2
    }
    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        self.pos = 0;
        self.t = 0;
        self.write(obs);
        Ok(())
    }
    fn step(&mut self, action: usize, obs: &mut [f64]) -> Result<Step<f64>, EnvError> {
        self.pos = if action == 1 { self.pos + 1 } else { self.pos.saturating_sub(1) };
        self.t += 1;
        let terminated = self.pos == 3;
        let truncated = !terminated && self.t >= 12;
        self.write(obs);
        Ok(Step { reward: if terminated { 1.0 } else { 0.0 }, terminated, truncated })
    }
}

// ---------------------------------------------------------------------------------------------------------
// One driving loop for the three agents
// ---------------------------------------------------------------------------------------------------------

trait Agent {
    fn act(&mut self, obs: &[f64]) -> decohere_core::Result<usize>;
    fn greedy(&mut self, obs: &[f64]) -> decohere_core::Result<usize>;
    fn observe(
        &mut self,
        o: &[f64],
        a: usize,
        r: f64,
        n: &[f64],
        te: bool,
        tr: bool,
    ) -> decohere_core::Result<Option<f64>>;
    fn end_episode(&mut self) -> decohere_core::Result<Option<f64>>;
    fn probabilities(&mut self, obs: &[f64], out: &mut [f64]) -> decohere_core::Result<()>;
}

macro_rules! agent {
    ($t:ident) => {
        impl<Q: Model<f64>, const P: usize, const O: usize, const C: usize> Agent for $t<f64, Q, P, O, C> {
            fn act(&mut self, obs: &[f64]) -> decohere_core::Result<usize> {
                $t::act(self, obs)
            }
            fn greedy(&mut self, obs: &[f64]) -> decohere_core::Result<usize> {
                $t::greedy(self, obs)
            }
            fn observe(
                &mut self,
                o: &[f64],
                a: usize,
                r: f64,
                n: &[f64],
                te: bool,
                tr: bool,
            ) -> decohere_core::Result<Option<f64>> {
                $t::observe(self, o, a, r, n, te, tr)
            }
            fn end_episode(&mut self) -> decohere_core::Result<Option<f64>> {
                $t::end_episode(self)
            }
            fn probabilities(&mut self, obs: &[f64], out: &mut [f64]) -> decohere_core::Result<()> {
                $t::probabilities(self, obs, out)
            }
        }
    };
}
agent!(Reinforce);
agent!(A2c);
agent!(Ppo);

/// Trains `episodes` episodes; returns the number of updates.
fn train<A: Agent + ?Sized, E: Environment<f64>>(agent: &mut A, env: &mut E, episodes: usize) -> usize {
    let mut updates = 0;
    for _ in 0..episodes {
        let (mut obs, mut next) = ([0.0; 2], [0.0; 2]);
        env.reset(None, &mut obs).unwrap();
        loop {
            let a = agent.act(&obs).unwrap();
            let s = env.step(a, &mut next).unwrap();
            updates +=
                usize::from(agent.observe(&obs, a, s.reward, &next, s.terminated, s.truncated).unwrap().is_some());
            obs = next;
            if s.terminated || s.truncated {
                break;
            }
        }
        updates += usize::from(agent.end_episode().unwrap().is_some());
    }
    updates
}

/// Steps of a greedy episode until the goal (`None` if it never gets there).
fn greedy_steps<A: Agent + ?Sized, E: Environment<f64>>(agent: &mut A, env: &mut E) -> Option<usize> {
    let (mut obs, mut next) = ([0.0; 2], [0.0; 2]);
    env.reset(None, &mut obs).unwrap();
    for t in 1..=12 {
        let s = env.step(agent.greedy(&obs).unwrap(), &mut next).unwrap();
        if s.terminated {
            return (s.reward > 0.0).then_some(t);
        }
        obs = next;
    }
    None
}

// ---------------------------------------------------------------------------------------------------------
// Models
// ---------------------------------------------------------------------------------------------------------

type Mlp16 = Mlp<f64, 16>;
type Vqc2 = Vqc<f64, 4, 32, 64>;

fn mlp(outputs: usize) -> Mlp16 {
    Mlp::new(MlpShape { inputs: 2, hidden: [8, 0], outputs, activation: Activation::Tanh }).unwrap()
}

/// 2 qubits, identity encoding; two observables for a policy, a third (Z0Z1) for the value.
fn vqc(layers: usize, critic: bool, noise: NoiseModel<f64>) -> Vqc2 {
    let shape = Reupload { qubits: 2, layers, encoding: decohere_core::Encoding::Identity };
    let zz = PauliString::z_product(&[0, 1]).unwrap();
    let obs = [PauliString::z(0), PauliString::z(1), zz];
    let k = if critic { 3 } else { 2 };
    Vqc::new(shape, &obs[..k], noise, Estimator::Exact).unwrap()
}

fn noisy() -> NoiseModel<f64> {
    NoiseModel::PerMoment(Channel::depolarize(0.01).unwrap())
}

// ---------------------------------------------------------------------------------------------------------
// Gradients against finite differences
// ---------------------------------------------------------------------------------------------------------

/// `‖g − fd‖ ≤ tol·‖g‖` with central differences of `loss` around `params`.
fn assert_fd(what: &str, params: &[f64], grad: &[f64], mut loss: impl FnMut(&[f64]) -> f64, tol: f64) {
    let h = 1e-5;
    let mut err = 0.0f64;
    let mut norm = 0.0f64;
    for i in 0..params.len() {
        let mut p = params.to_vec();
        p[i] += h;
        let fp = loss(&p);
        p[i] -= 2.0 * h;
        let fm = loss(&p);
        let fd = (fp - fm) / (2.0 * h);
        err += (fd - grad[i]).powi(2);
        norm += grad[i].powi(2);
    }
    assert!(norm > 1e-12, "{what}: the gradient is zero, the test tests nothing");
    let rel = (err / norm).sqrt();
    assert!(rel <= tol, "{what}: relative error {rel:e}");
}

/// Collects `episodes` chain episodes without updating (the batch is larger), then checks the loss gradient.
fn reinforce_fd<Q: Model<f64>>(what: &str, model: Q) {
    let mut cfg = ReinforceConfig::TFQ;
    cfg.gamma = 0.9;
    cfg.episodes_per_batch = 1000;
    let mut agent = Box::new(Reinforce::<f64, Q, 64, 2, 256>::new(model, cfg, 3).unwrap());
    // Chain episodes (long, truncated) and bandit episodes (rewards that differ by action).
    assert_eq!(train(&mut *agent, &mut Chain { pos: 0, t: 0 }, 3) + train(&mut *agent, &mut Bandit, 6), 0);
    let p0 = agent.params().to_vec();
    let mut g = vec![0.0; p0.len()];
    let l0 = agent.loss_and_grad(&mut g).unwrap();
    assert!(l0.is_finite());
    let mut scratch = vec![0.0; p0.len()];
    assert_fd(
        what,
        &p0,
        &g,
        |p| {
            agent.set_params(p).unwrap();
            agent.loss_and_grad(&mut scratch).unwrap()
        },
        1e-7,
    );
}

fn a2c_fd<Q: Model<f64>>(what: &str, model: Q) {
    let mut cfg = A2cConfig::SEED002_CLASSICAL;
    cfg.episodes_per_update = 1000;
    cfg.entropy = 0.05;
    let mut agent = Box::new(A2c::<f64, Q, 64, 2, 256>::new(model, cfg, 4).unwrap());
    train(&mut *agent, &mut Chain { pos: 0, t: 0 }, 3);
    train(&mut *agent, &mut Bandit, 6);
    let p0 = agent.params().to_vec();
    let mut g = vec![0.0; p0.len()];
    agent.loss_and_grad(&mut g).unwrap();
    let mut scratch = vec![0.0; p0.len()];
    assert_fd(
        what,
        &p0,
        &g,
        |p| {
            agent.set_params(p).unwrap();
            agent.loss_and_grad(&mut scratch).unwrap()
        },
        1e-7,
    );
}

/// The rollout is collected at θ0, then the loss is differentiated at θ1 = θ0 + a large step, so the ratios
/// spread and some samples land in the clipped regions.
fn ppo_fd<Q: Model<f64>>(what: &str, model: Q, value_clip: Option<f64>) {
    ppo_fd_with(what, model, |c| c.value_clip = value_clip);
}

fn ppo_fd_with<Q: Model<f64>>(what: &str, model: Q, tweak: impl Fn(&mut PpoConfig)) {
    let mut cfg = PpoConfig::CLEANRL;
    cfg.horizon = Horizon::Steps(200);
    tweak(&mut cfg);
    cfg.entropy = 0.05;
    let mut agent = Box::new(Ppo::<f64, Q, 64, 2, 256>::new(model, cfg, 5).unwrap());
    train(&mut *agent, &mut Chain { pos: 0, t: 0 }, 3);
    train(&mut *agent, &mut Bandit, 6);
    assert!(agent.rollout().len() >= 3);
    // The behaviour log-probabilities are the policy's at act time, bit for bit (the exact estimator).
    for i in 0..agent.rollout().len() {
        let obs = agent.rollout().obs(i, 2).unwrap().to_vec();
        let mut pi = [0.0; 2];
        agent.probabilities(&obs, &mut pi).unwrap();
        let lp = pi[agent.rollout().actions()[i]].ln();
        assert!((lp - agent.rollout().log_probs()[i]).abs() < 1e-12, "{what}: step {i}");
    }
    agent.prepare().unwrap();
    let p0 = agent.params().to_vec();
    // The largest step that leaves some ratios inside [0.8, 1.2] and some outside.
    let mut p1 = Vec::new();
    for step in [0.6, 0.4, 0.25, 0.15, 0.1, 0.06, 0.03] {
        p1 = p0.iter().enumerate().map(|(i, p)| p + step * (i as f64 * 1.7).sin()).collect();
        agent.set_params(&p1).unwrap();
        let (mut outside, mut inside) = (0, 0);
        for i in 0..agent.rollout().len() {
            let obs = agent.rollout().obs(i, 2).unwrap().to_vec();
            let mut pi = [0.0; 2];
            agent.probabilities(&obs, &mut pi).unwrap();
            let r = (pi[agent.rollout().actions()[i]].ln() - agent.rollout().log_probs()[i]).exp();
            if (r - 1.0).abs() > 0.2 {
                outside += 1;
            } else {
                inside += 1;
            }
        }
        if outside > 0 && inside > 0 {
            break;
        }
        assert!(step > 0.03, "{what}: no step gives ratios on both sides of the clip");
    }
    let mut g = vec![0.0; p1.len()];
    agent.loss_and_grad(&mut g).unwrap();
    let mut scratch = vec![0.0; p1.len()];
    assert_fd(
        what,
        &p1,
        &g,
        |p| {
            agent.set_params(p).unwrap();
            agent.loss_and_grad(&mut scratch).unwrap()
        },
        1e-7,
    );
}

#[test]
fn reinforce_gradient_matches_finite_differences() {
    reinforce_fd("REINFORCE, MLP", mlp(2));
    reinforce_fd("REINFORCE, noisy VQC", vqc(2, false, noisy()));
}

#[test]
fn a2c_gradient_matches_finite_differences() {
    a2c_fd("A2C, MLP", mlp(3));
    a2c_fd("A2C, noisy VQC", vqc(2, true, noisy()));
}

#[test]
fn ppo_gradient_matches_finite_differences() {
    ppo_fd("PPO, MLP", mlp(3), Some(0.2));
    ppo_fd("PPO, MLP, unclipped value", mlp(3), None);
    let seed002 = |c: &mut PpoConfig| {
        (c.normalise_returns, c.gae_lambda, c.value_clip, c.normalise_advantages) = (true, 1.0, None, false)
    };
    ppo_fd_with("PPO, MLP, normalised returns", mlp(3), seed002);
    ppo_fd_with("PPO, noisy VQC, normalised returns", vqc(1, true, noisy()), seed002);
    ppo_fd("PPO, noisy VQC", vqc(1, true, noisy()), Some(0.2));
}

/// The Gaussian head's clipped-surrogate loss through a model's mean (outputs 0, 1) and value (output 2): its
/// gradient with respect to the model parameters and the state-independent log-std equals finite differences.
fn gaussian_fd<Q: Model<f64>>(what: &str, mut q: Q) {
    let n = q.param_len();
    let mut params = vec![0.0; n + 2];
    q.init(&mut params[..n], &mut seeded(1)).unwrap();
    params[n] = -0.3;
    params[n + 1] = 0.2;
    // (obs, 2-dimensional action, advantage, return, old log-prob, old value); the first old log-prob is far
    // from the current one, so its ratio is clipped.
    let samples = [
        ([0.1, 0.7], [0.3, -0.2], 1.0, 0.5, -4.0, 0.1),
        ([-0.4, 0.2], [1.1, 0.4], -0.7, -0.2, -1.2, 0.0),
        ([0.9, -0.8], [-0.5, 0.9], 0.4, 1.5, -2.5, 0.6),
        ([0.0, 0.3], [0.2, 0.2], -1.3, 0.0, -1.0, -0.3),
    ];
    let spec = LossSpec { actor: 1.0, critic: 0.5, entropy: 0.02, clip: Some(0.2), value_clip: Some(0.2), scale: 0.25 };
    let mut eval = |p: &[f64], grad: Option<&mut Vec<f64>>| -> f64 {
        let mut total = 0.0;
        let mut g = vec![0.0; n + 2];
        for (obs, act, adv, ret, olp, ov) in samples {
            let t = SampleTargets { advantage: adv, ret, old_log_prob: olp, old_value: ov };
            let mut out = [0.0; 3];
            let (pm, ls) = p.split_at(n);
            let (gm, gls) = g.split_at_mut(n);
            let mut l = 0.0;
            q.forward_vjp(
                pm,
                &obs,
                &mut out,
                &mut |o, d| l = gaussian_sample_loss(ls, true, o, &act, &t, &spec, d, gls).unwrap(),
                gm,
                &mut seeded(0),
            )
            .unwrap();
            total += l;
        }
        if let Some(out) = grad {
            *out = g;
        }
        total
    };
    let mut g = Vec::new();
    eval(&params, Some(&mut g));
    assert!(g[n..].iter().all(|x| x.abs() > 1e-9), "{what}: no log-std gradient");
    let p0 = params.clone();
    assert_fd(what, &p0, &g, |p| eval(p, None), 1e-7);
}

#[test]
fn gaussian_ppo_loss_gradient_matches_finite_differences() {
    let q = Mlp::<f64, 16>::new(MlpShape { inputs: 2, hidden: [6, 0], outputs: 3, activation: Activation::Tanh });
    gaussian_fd("Gaussian PPO loss, MLP", q.unwrap());
    gaussian_fd("Gaussian PPO loss, noisy VQC", vqc(2, true, noisy()));
}

/// A continuous one-step bandit for the Gaussian head: reward `−(a − 0.7)²` whatever the observation.
fn continuous_episodes<Q: Model<f64>, const C: usize>(
    agent: &mut Ppo<f64, Q, 64, 2, C, GaussianHead>,
    episodes: usize,
) -> usize {
    let mut updates = 0;
    for i in 0..episodes {
        let obs = [(i as f64).sin(), (i as f64 * 0.7).cos()];
        let a = agent.act(&obs).unwrap();
        let r = -(a[0] - 0.7) * (a[0] - 0.7);
        updates += usize::from(agent.observe(&obs, a, r, &obs, true, false).unwrap().is_some());
        agent.end_episode().unwrap();
    }
    updates
}

/// The Gaussian PPO agent's loss (clipped surrogate, clipped value, entropy) and its gradient with respect to
/// the model parameters and the log-std, against finite differences, with samples in the clipped region.
fn gaussian_ppo_agent_fd<Q: Model<f64>>(what: &str, model: Q) {
    let mut cfg = PpoConfig::CLEANRL;
    cfg.horizon = Horizon::Steps(200);
    cfg.entropy = 0.05;
    let head = GaussianHead::new(2, -0.2).unwrap();
    let mut agent = Box::new(Ppo::<f64, Q, 64, 2, 256, GaussianHead>::with_head(model, head, cfg, 6).unwrap());
    assert_eq!(continuous_episodes(&mut *agent, 12), 0);
    agent.prepare().unwrap();
    let p0 = agent.params().to_vec();
    let p1: Vec<f64> = p0.iter().enumerate().map(|(i, p)| p + 0.3 * (i as f64 * 1.3).cos()).collect();
    agent.set_params(&p1).unwrap();
    let mut g = vec![0.0; p1.len()];
    agent.loss_and_grad(&mut g).unwrap();
    assert!(g[p1.len() - 2..].iter().all(|x| x.abs() > 1e-9), "{what}: no log-std gradient");
    let mut scratch = vec![0.0; p1.len()];
    assert_fd(
        what,
        &p1,
        &g,
        |p| {
            agent.set_params(p).unwrap();
            agent.loss_and_grad(&mut scratch).unwrap()
        },
        1e-7,
    );
}

#[test]
fn gaussian_ppo_agent_gradient_matches_finite_differences() {
    gaussian_ppo_agent_fd("Gaussian PPO agent, MLP", mlp(3));
    gaussian_ppo_agent_fd("Gaussian PPO agent, noisy VQC", vqc(1, true, noisy()));
}

#[test]
fn gaussian_ppo_learns_a_continuous_bandit() {
    let mut c = ppo_cfg();
    c.entropy = 0.0;
    let head = GaussianHead::new(1, 0.0).unwrap();
    let mut agent = Box::new(Ppo::<f64, _, 64, 2, 64, GaussianHead>::with_head(mlp(2), head, c, 3).unwrap());
    assert!(continuous_episodes(&mut *agent, 2000) > 0);
    let mean = agent.greedy(&[0.3, -0.2]).unwrap()[0];
    let log_std = *agent.params().last().unwrap();
    assert!((mean - 0.7).abs() < 0.15, "mean {mean}, log-std {log_std}");
    assert!(log_std < -0.3, "log-std {log_std}: the policy should have narrowed");
    let run = |seed| {
        let head = GaussianHead::new(1, 0.0).unwrap();
        let mut a = Box::new(Ppo::<f64, _, 64, 2, 64, GaussianHead>::with_head(mlp(2), head, c, seed).unwrap());
        continuous_episodes(&mut *a, 40);
        a.params().iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    };
    assert_eq!(run(5), run(5));
    assert!(matches!(GaussianHead::new(0, 0.0), Err(Error::ZeroCount)));
    // A Gaussian head needs as many model outputs (before the value) as action dimensions.
    let r = Ppo::<f64, _, 64, 2, 64, GaussianHead>::with_head(mlp(2), GaussianHead::new(2, 0.0).unwrap(), c, 0);
    assert!(r.is_err());
}

/// The agents are generic over the scalar: an f32 REINFORCE agent learns the bandit too.
#[test]
fn an_f32_agent_learns_the_bandit() {
    struct Bandit32;
    impl Environment<f32> for Bandit32 {
        fn observation_len(&self) -> usize {
            2
        }
        fn action_count(&self) -> usize {
            2
        }
        fn reset(&mut self, _seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
            obs.copy_from_slice(&[0.5, -0.5]);
            Ok(())
        }
        fn step(&mut self, action: usize, obs: &mut [f32]) -> Result<Step<f32>, EnvError> {
            obs.copy_from_slice(&[0.5, -0.5]);
            Ok(Step { reward: action as f32, terminated: true, truncated: false })
        }
    }
    let q = Mlp::<f32, 16>::new(MlpShape { inputs: 2, hidden: [8, 0], outputs: 3, activation: Activation::Tanh });
    let mut agent = Box::new(Ppo::<f32, _, 64, 2, 64>::new(q.unwrap(), ppo_cfg(), 1).unwrap());
    let (mut env, mut obs, mut next) = (Bandit32, [0.0f32; 2], [0.0f32; 2]);
    for _ in 0..300 {
        env.reset(None, &mut obs).unwrap();
        let a = agent.act(&obs).unwrap();
        let s = env.step(a, &mut next).unwrap();
        agent.observe(&obs, a, s.reward, &next, s.terminated, s.truncated).unwrap();
        agent.end_episode().unwrap();
    }
    let mut p = [0.0f32; 2];
    agent.probabilities(&obs, &mut p).unwrap();
    assert!(p[1] > 0.9, "{p:?}");
}

// ---------------------------------------------------------------------------------------------------------
// Learning
// ---------------------------------------------------------------------------------------------------------

fn p_arm1<A: Agent + ?Sized>(a: &mut A) -> f64 {
    let mut p = [0.0; 2];
    a.probabilities(&[0.5, -0.5], &mut p).unwrap();
    p[1]
}

fn reinforce_bandit_cfg() -> ReinforceConfig {
    let mut c = ReinforceConfig::TFQ;
    c.episodes_per_batch = 5;
    c
}

fn a2c_cfg() -> A2cConfig {
    let mut c = A2cConfig::SEED002_CLASSICAL;
    c.normalise_returns = false;
    c.episodes_per_update = 2;
    c.adam.learning_rates = [0.05; 4];
    c
}

fn ppo_cfg() -> PpoConfig {
    let mut c = PpoConfig::CLEANRL;
    c.horizon = Horizon::Steps(16);
    c.minibatches = 2;
    c.adam.learning_rates = [0.03; 4];
    c
}

#[test]
fn every_agent_learns_the_bandit_with_an_mlp() {
    let mut r = Box::new(Reinforce::<f64, _, 64, 2, 64>::new(mlp(2), reinforce_bandit_cfg(), 1).unwrap());
    train(&mut *r, &mut Bandit, 300);
    assert!(p_arm1(&mut *r) > 0.9, "REINFORCE: π(1) = {}", p_arm1(&mut *r));
    let mut a = Box::new(A2c::<f64, _, 64, 2, 64>::new(mlp(3), a2c_cfg(), 1).unwrap());
    train(&mut *a, &mut Bandit, 300);
    assert!(p_arm1(&mut *a) > 0.9, "A2C: π(1) = {}", p_arm1(&mut *a));
    let mut p = Box::new(Ppo::<f64, _, 64, 2, 64>::new(mlp(3), ppo_cfg(), 1).unwrap());
    train(&mut *p, &mut Bandit, 300);
    assert!(p_arm1(&mut *p) > 0.9, "PPO: π(1) = {}", p_arm1(&mut *p));
}

#[test]
fn every_agent_learns_the_bandit_with_a_noisy_vqc() {
    let mut r =
        Box::new(Reinforce::<f64, _, 64, 2, 64>::new(vqc(1, false, noisy()), reinforce_bandit_cfg(), 2).unwrap());
    train(&mut *r, &mut Bandit, 200);
    assert!(p_arm1(&mut *r) > 0.9, "REINFORCE: π(1) = {}", p_arm1(&mut *r));
    let mut c = a2c_cfg();
    c.adam.learning_rates = [0.05, 0.05, 0.2, 0.05];
    let mut a = Box::new(A2c::<f64, _, 64, 2, 64>::new(vqc(1, true, noisy()), c, 2).unwrap());
    train(&mut *a, &mut Bandit, 200);
    assert!(p_arm1(&mut *a) > 0.9, "A2C: π(1) = {}", p_arm1(&mut *a));
    let mut c = ppo_cfg();
    c.adam.learning_rates = [0.05, 0.05, 0.2, 0.05];
    let mut p = Box::new(Ppo::<f64, _, 64, 2, 64>::new(vqc(1, true, noisy()), c, 2).unwrap());
    train(&mut *p, &mut Bandit, 200);
    assert!(p_arm1(&mut *p) > 0.9, "PPO: π(1) = {}", p_arm1(&mut *p));
}

#[test]
fn every_agent_learns_the_chain_with_an_mlp() {
    let mut c = ReinforceConfig::TFQ;
    c.gamma = 0.9;
    c.episodes_per_batch = 4;
    let mut r = Box::new(Reinforce::<f64, _, 64, 2, 128>::new(mlp(2), c, 3).unwrap());
    train(&mut *r, &mut Chain { pos: 0, t: 0 }, 300);
    assert_eq!(greedy_steps(&mut *r, &mut Chain { pos: 0, t: 0 }), Some(3), "REINFORCE");
    let mut c = a2c_cfg();
    c.gamma = 0.9;
    let mut a = Box::new(A2c::<f64, _, 64, 2, 128>::new(mlp(3), c, 3).unwrap());
    train(&mut *a, &mut Chain { pos: 0, t: 0 }, 300);
    assert_eq!(greedy_steps(&mut *a, &mut Chain { pos: 0, t: 0 }), Some(3), "A2C");
    let mut c = ppo_cfg();
    c.horizon = Horizon::Steps(32);
    c.gamma = 0.9;
    let mut p = Box::new(Ppo::<f64, _, 64, 2, 128>::new(mlp(3), c, 3).unwrap());
    train(&mut *p, &mut Chain { pos: 0, t: 0 }, 300);
    assert_eq!(greedy_steps(&mut *p, &mut Chain { pos: 0, t: 0 }), Some(3), "PPO");
}

#[test]
fn every_agent_learns_the_chain_with_a_vqc() {
    let lr = [0.05, 0.05, 0.2, 0.05];
    let mut c = ReinforceConfig::TFQ;
    c.gamma = 0.9;
    c.episodes_per_batch = 4;
    c.adam.learning_rates = lr;
    let mut r = Box::new(Reinforce::<f64, _, 64, 2, 128>::new(vqc(2, false, noisy()), c, 4).unwrap());
    train(&mut *r, &mut Chain { pos: 0, t: 0 }, 200);
    assert_eq!(greedy_steps(&mut *r, &mut Chain { pos: 0, t: 0 }), Some(3), "REINFORCE");
    let mut c = a2c_cfg();
    c.gamma = 0.9;
    c.adam.learning_rates = lr;
    let mut a = Box::new(A2c::<f64, _, 64, 2, 128>::new(vqc(2, true, noisy()), c, 4).unwrap());
    train(&mut *a, &mut Chain { pos: 0, t: 0 }, 200);
    assert_eq!(greedy_steps(&mut *a, &mut Chain { pos: 0, t: 0 }), Some(3), "A2C");
    let mut c = ppo_cfg();
    c.horizon = Horizon::Steps(32);
    c.gamma = 0.9;
    c.adam.learning_rates = lr;
    let mut p = Box::new(Ppo::<f64, _, 64, 2, 128>::new(vqc(2, true, noisy()), c, 4).unwrap());
    train(&mut *p, &mut Chain { pos: 0, t: 0 }, 200);
    assert_eq!(greedy_steps(&mut *p, &mut Chain { pos: 0, t: 0 }), Some(3), "PPO");
}

/// The core's own episode loop drives any on-policy agent through the one trait.
#[test]
fn run_episode_trains_and_evaluates_every_agent() {
    use decohere_core::{run_episode, OnPolicyAgent};
    fn check<A: OnPolicyAgent<f64, Action = usize>>(what: &str, agent: &mut A) {
        let mut env = Chain { pos: 0, t: 0 };
        let mut updates = 0;
        for _ in 0..300 {
            updates += run_episode::<f64, _, _, 2>(agent, &mut env, None, true).unwrap().updates;
        }
        assert!(updates > 0, "{what}");
        let s = run_episode::<f64, _, _, 2>(agent, &mut env, None, false).unwrap();
        assert_eq!((s.steps, s.terminated, s.episode_return, s.updates), (3, true, 1.0, 0), "{what}");
        assert!(run_episode::<f64, _, _, 1>(agent, &mut env, None, false).is_err(), "{what}: OBS too small");
    }
    let mut c = ReinforceConfig::TFQ;
    c.gamma = 0.9;
    c.episodes_per_batch = 4;
    check("REINFORCE", &mut *Box::new(Reinforce::<f64, _, 64, 2, 128>::new(mlp(2), c, 3).unwrap()));
    let mut c = a2c_cfg();
    c.gamma = 0.9;
    check("A2C", &mut *Box::new(A2c::<f64, _, 64, 2, 128>::new(mlp(3), c, 3).unwrap()));
    let mut c = ppo_cfg();
    c.horizon = Horizon::Steps(32);
    c.gamma = 0.9;
    check("PPO", &mut *Box::new(Ppo::<f64, _, 64, 2, 128>::new(mlp(3), c, 3).unwrap()));
}

#[test]
fn same_seed_same_parameters_bit_for_bit() {
    fn bits(p: &[f64]) -> Vec<u64> {
        p.iter().map(|x| x.to_bits()).collect()
    }
    let reinforce = |seed| {
        let mut a = Box::new(
            Reinforce::<f64, _, 64, 2, 128>::new(vqc(1, false, noisy()), reinforce_bandit_cfg(), seed).unwrap(),
        );
        train(&mut *a, &mut Chain { pos: 0, t: 0 }, 12);
        bits(a.params())
    };
    assert_eq!(reinforce(7), reinforce(7));
    assert_ne!(reinforce(7), reinforce(8));
    let a2c = |seed| {
        let mut a = Box::new(A2c::<f64, _, 64, 2, 128>::new(mlp(3), a2c_cfg(), seed).unwrap());
        train(&mut *a, &mut Chain { pos: 0, t: 0 }, 12);
        bits(a.params())
    };
    assert_eq!(a2c(7), a2c(7));
    let ppo = |seed| {
        let mut a = Box::new(Ppo::<f64, _, 64, 2, 128>::new(vqc(1, true, noisy()), ppo_cfg(), seed).unwrap());
        train(&mut *a, &mut Chain { pos: 0, t: 0 }, 12);
        bits(a.params())
    };
    assert_eq!(ppo(7), ppo(7));
    let ppo_mlp = |seed| {
        let mut a = Box::new(Ppo::<f64, _, 64, 2, 128>::new(mlp(3), ppo_cfg(), seed).unwrap());
        train(&mut *a, &mut Chain { pos: 0, t: 0 }, 12);
        bits(a.params())
    };
    assert_eq!(ppo_mlp(7), ppo_mlp(7));
}

// ---------------------------------------------------------------------------------------------------------
// Bad input
// ---------------------------------------------------------------------------------------------------------

#[test]
fn bad_hyperparameters_name_the_value_and_what_is_allowed() {
    let mut c = PpoConfig::SEED002_QUANTUM;
    c.epochs = 0;
    assert_eq!(c.validate(), Err(Error::InvalidHyperparameter { name: "epochs", value: 0.0, allowed: ">= 1" }));
    let mut c = PpoConfig::CLEANRL;
    c.minibatches = 0;
    assert!(matches!(c.validate(), Err(Error::InvalidHyperparameter { name: "minibatches", .. })));
    // 128 steps do not fit a rollout of 64.
    let r = Ppo::<f64, _, 64, 2, 64>::new(mlp(3), PpoConfig::CLEANRL, 0);
    assert!(matches!(r, Err(Error::InvalidHyperparameter { name: "n_steps", value, .. }) if value == 128.0));
    let mut c = ReinforceConfig::TFQ;
    c.beta = f64::NAN;
    assert!(matches!(c.validate(), Err(Error::InvalidHyperparameter { name: "beta", .. })));
    let mut c = ReinforceConfig::TFQ;
    c.episodes_per_batch = 0;
    assert!(matches!(c.validate(), Err(Error::InvalidHyperparameter { name: "episodes_per_batch", .. })));
    let mut c = A2cConfig::SEED002_CLASSICAL;
    c.entropy = -1.0;
    assert!(matches!(c.validate(), Err(Error::InvalidHyperparameter { name: "entropy", .. })));
    // A critic needs an output beyond the actions.
    assert!(A2c::<f64, _, 64, 2, 64>::new(mlp(1), A2cConfig::SEED002_CLASSICAL, 0).is_err());
}

#[test]
fn bad_calls_are_errors_and_a_full_rollout_says_so() {
    let mut cfg = ReinforceConfig::TFQ;
    cfg.episodes_per_batch = 100;
    let mut r = Box::new(Reinforce::<f64, _, 64, 2, 4>::new(mlp(2), cfg, 0).unwrap());
    assert_eq!(r.act(&[f64::NAN, 0.0]), Err(Error::NonFinite));
    assert!(r.act(&[0.0]).is_err());
    assert_eq!(
        r.observe(&[0.0, 0.0], 2, 0.0, &[0.0, 0.0], false, false),
        Err(Error::IndexOutOfRange { index: 2, len: 2 })
    );
    for _ in 0..4 {
        r.observe(&[0.0, 0.0], 1, 0.0, &[0.0, 0.0], false, false).unwrap();
    }
    assert_eq!(r.observe(&[0.0, 0.0], 1, 0.0, &[0.0, 0.0], false, false), Err(Error::CapacityExceeded { capacity: 4 }));
    // Ending the episode updates on the full rollout and starts a fresh one.
    assert!(r.end_episode().unwrap().is_some());
    assert!(r.rollout().is_empty());
    let mut p = [0.0; 3];
    assert!(r.probabilities(&[0.0, 0.0], &mut p).is_err());
    assert!(r.set_params(&[0.0; 3]).is_err());
}

/// With normalised returns (seed 002's PPO) the critic's targets are the discounted returns scaled to mean 0,
/// standard deviation 1, and the advantages those targets minus the act-time values; computed here by hand
/// from the rollout. GAE with λ < 1 is refused alongside.
#[test]
fn ppo_normalised_returns_are_keras_targets() {
    let mut cfg = PpoConfig::SEED002_CLASSICAL;
    cfg.horizon = Horizon::Episodes(2);
    cfg.gamma = 0.9;
    let mut agent = Box::new(Ppo::<f64, _, 64, 2, 256>::new(mlp(3), cfg, 3).unwrap());
    let mut env = Chain { pos: 0, t: 0 };
    // One episode only: the rollout (two episodes) stays uncollected.
    train(&mut *agent, &mut env, 1);
    agent.prepare().unwrap();
    let r = agent.rollout();
    let n = r.len();
    assert!(n >= 2);
    let mut g = vec![0.0; n];
    let mut next = 0.0;
    for t in (0..n).rev() {
        next = match (r.terminated()[t], r.truncated()[t]) {
            (true, _) => r.rewards()[t],
            (false, true) => r.rewards()[t] + 0.9 * r.bootstrap()[t],
            _ => r.rewards()[t] + 0.9 * next,
        };
        g[t] = next;
    }
    let mean = g.iter().sum::<f64>() / n as f64;
    let sd = (g.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
    let (adv, ret) = agent.targets();
    for t in 0..n {
        let want = (g[t] - mean) / (sd + 1e-8);
        assert!((ret[t] - want).abs() < 1e-12, "step {t}: target {} != {want}", ret[t]);
        assert!((adv[t] - (want - r.values()[t])).abs() < 1e-12, "step {t}: advantage");
    }
    let mut bad = PpoConfig::SEED002_CLASSICAL;
    bad.gae_lambda = 0.95;
    assert!(matches!(bad.validate(), Err(Error::InvalidHyperparameter { name: "gae_lambda", .. })));
}

/// Seed 002's and the tutorial's presets are what their documents say.
#[test]
fn presets_hold_the_published_values() {
    let t = ReinforceConfig::TFQ;
    assert_eq!((t.gamma, t.episodes_per_batch, t.normalise_returns, t.adam.amsgrad), (1.0, 10, true, true));
    assert_eq!(t.adam.learning_rates[..3], [0.1, 0.01, 0.1]);
    assert_eq!(ReinforceConfig::SEED002_CLASSICAL.adam.learning_rates[0], 0.01);
    assert_eq!(ReinforceConfig::SEED002_QUANTUM.adam.learning_rates[0], 0.009);
    let (c, q) = (A2cConfig::SEED002_CLASSICAL, A2cConfig::SEED002_QUANTUM);
    assert_eq!((c.adam.learning_rates[0], c.gamma, c.entropy, c.adam.clip_norm), (0.01, 0.99, 0.01, Some(0.75)));
    assert_eq!((c.actor_weight, c.critic_weight), (1.0, 0.75));
    assert_eq!((q.adam.learning_rates[0], q.entropy, q.adam.clip_norm), (0.006, 0.0, Some(0.75)));
    let (c, q) = (PpoConfig::SEED002_CLASSICAL, PpoConfig::SEED002_QUANTUM);
    assert_eq!(
        (c.adam.learning_rates[0], c.entropy, c.adam.clip_norm, c.epochs, c.clip),
        (0.01, 0.001, Some(0.5), 5, 0.2)
    );
    assert_eq!((c.actor_weight, c.critic_weight), (1.0, 1.0));
    assert_eq!((q.adam.learning_rates[0], q.entropy, q.epochs, q.critic_weight), (0.005, 0.0, 3, 0.9));
    let d = PpoConfig::default();
    assert_eq!((d.gamma, d.gae_lambda, d.clip), (0.99, 0.95, 0.2));
    for v in [
        ReinforceConfig::TFQ.validate(),
        ReinforceConfig::SEED002_QUANTUM.validate(),
        A2cConfig::SEED002_QUANTUM.validate(),
    ] {
        assert_eq!(v, Ok(()));
    }
    assert_eq!(PpoConfig::SEED002_QUANTUM.validate(), Ok(()));
}
