//! What the REINFORCE firmware (`src/bin/reinforce.rs`) runs, in one file that the host test
//! (`tests/tests/embedded_host.rs`) also compiles by path: a softmax-PQC policy (Jerbi et al. 2021, the
//! TensorFlow Quantum REINFORCE tutorial's readout) learns a four-state chain with REINFORCE, noiseless and
//! under per-moment `depolarize(0.0015)`, on the exact statevector / density matrix.
//!
//! The chain is the core's policy-gradient test task (`core/tests/common`): positions 0–3, action 1 moves
//! right and 0 left, reward 1 on reaching 3 (terminal), truncation after 12 steps. A policy-gradient agent
//! needs no replay memory: its rollout holds one batch of whole episodes, here ≤ 10 × 12 steps.
//!
//! Only `core` and `decohere_core`: no std, no allocation, no printing.

use decohere_core::{
    EnvError, Environment, EpisodeStats, Estimator, NoiseModel, PauliString, Readout, Real, Reinforce, ReinforceConfig,
    Reupload, Step, Vqc,
};

/// Qubits = observation bits (the position in binary).
pub const QUBITS: usize = 2;
/// State dimension `2^QUBITS`.
pub const DIM: usize = 1 << QUBITS;
/// Actions: 0 left, 1 right.
pub const ACTIONS: usize = 2;
/// Re-uploading layers.
pub const LAYERS: usize = 3;
/// Gates: per layer 3·n rotations, an n-CZ ring and n encoding RX; a final 3·n rotations.
pub const GATES: usize = LAYERS * (4 * QUBITS + QUBITS) + 3 * QUBITS;
/// Parameters: λ (L·n) + θ ((L+1)·n·3) + w (one per action).
pub const PARAMS: usize = LAYERS * QUBITS + (LAYERS + 1) * QUBITS * 3 + ACTIONS;
/// Density-matrix checkpoints of the reverse pass.
pub const CHECKPOINTS: usize = 2;
/// The chain's time limit.
pub const MAX_EPISODE_STEPS: usize = 12;
/// Episodes per REINFORCE update (the tutorial's 10).
pub const EPISODES_PER_BATCH: usize = 10;
/// The rollout holds one batch of whole episodes.
pub const ROLLOUT: usize = EPISODES_PER_BATCH * MAX_EPISODE_STEPS;
/// The noise levels trained at, in order: none, then seed 003's per-moment `depolarize(0.0015)`.
pub const TRAIN_NOISE: [f64; 2] = [0.0, 0.0015];
/// Seed of both runs.
pub const TRAIN_SEED: u64 = 0;
/// A run that has not solved the chain after this many episodes stops and fails.
pub const MAX_TRAIN_EPISODES: u64 = 500;

/// The policy: `Vqc<f32, 4, 2, GATES>` with the softmax-PQC's weighted readout.
pub type Policy<T = f32> = Vqc<T, DIM, CHECKPOINTS, GATES>;
/// The REINFORCE agent on a borrowed [`Policy`] (built once, in place, never copied into the agent).
pub type Agent<'a, T = f32> = Reinforce<T, &'a mut Policy<T>, PARAMS, QUBITS, ROLLOUT>;

/// The four-state chain (see the module documentation).
#[derive(Clone, Copy, Debug)]
pub struct Chain {
    position: u8,
    steps: u8,
    over: bool,
}

impl Default for Chain {
    fn default() -> Self {
        Self::new()
    }
}

impl Chain {
    /// A chain that needs a reset before its first step.
    pub const fn new() -> Self {
        Chain { position: 0, steps: 0, over: true }
    }

    /// The agent's position.
    pub fn position(&self) -> usize {
        self.position as usize
    }

    fn write<T: Real>(&self, obs: &mut [T]) -> Result<(), EnvError> {
        if obs.len() != QUBITS {
            return Err(EnvError::ObservationLength { got: obs.len(), expected: QUBITS });
        }
        let bit = |b: u8| if b == 1 { T::one() } else { T::zero() };
        obs[0] = bit(self.position >> 1);
        obs[1] = bit(self.position & 1);
        Ok(())
    }
}

impl<T: Real> Environment<T> for Chain {
    fn observation_len(&self) -> usize {
        QUBITS
    }

    fn action_count(&self) -> usize {
        ACTIONS
    }

    fn reset(&mut self, _seed: Option<u64>, obs: &mut [T]) -> Result<(), EnvError> {
        *self = Chain { position: 0, steps: 0, over: false };
        self.write(obs)
    }

    fn step(&mut self, action: usize, obs: &mut [T]) -> Result<Step<T>, EnvError> {
        if action >= ACTIONS {
            return Err(EnvError::InvalidAction { action, count: ACTIONS });
        }
        if self.over {
            return Err(EnvError::EpisodeOver);
        }
        self.position = if action == 1 { self.position + 1 } else { self.position.saturating_sub(1) };
        self.steps += 1;
        let terminated = self.position == 3;
        let truncated = !terminated && self.steps as usize >= MAX_EPISODE_STEPS;
        self.over = terminated || truncated;
        self.write(obs)?;
        Ok(Step { reward: if terminated { T::one() } else { T::zero() }, terminated, truncated })
    }
}

/// The softmax-PQC's observables: `Z0Z1` for both actions, with weights initialised +1 and −1 (the
/// tutorial's `Alternating` layer), so the two preferences start opposite.
pub fn observables() -> decohere_core::Result<[PauliString; ACTIONS]> {
    let zz = PauliString::parse("Z0Z1")?;
    Ok([zz, zz])
}

/// The policy under per-moment `depolarize(p)` (none at `p = 0`), exact estimator, reference engines (the
/// only ones the firmware has). Never inlined, so the constructor's temporaries leave the stack.
#[inline(never)]
pub fn policy<T: Real>(p: f64) -> decohere_core::Result<Policy<T>> {
    let shape = Reupload { qubits: QUBITS, layers: LAYERS, encoding: decohere_core::Encoding::Tanh };
    let mut q = Policy::with_circuit(shape.into(), Readout::Weighted, &observables()?, noise(p)?, Estimator::Exact)?;
    q.set_reference_engines(true);
    Ok(q)
}

/// Per-moment `depolarize(p)`, or no noise at `p = 0`.
pub fn noise<T: Real>(p: f64) -> decohere_core::Result<NoiseModel<T>> {
    if p == 0.0 {
        Ok(NoiseModel::Noiseless)
    } else {
        NoiseModel::per_moment_depolarize(T::of(p))
    }
}

/// The TensorFlow Quantum tutorial's REINFORCE settings (γ = 1, 10 episodes per batch, normalised returns,
/// β = 1, AMSGrad at 0.1 / 0.01 / 0.1), with γ = 0.9 so that a shorter path is worth more.
pub fn reinforce_config() -> ReinforceConfig {
    let mut c = ReinforceConfig::TFQ;
    c.gamma = 0.9;
    c
}

/// A fresh agent from [`TRAIN_SEED`] on `policy`.
#[inline(always)]
pub fn agent<T: Real>(policy: &mut Policy<T>) -> decohere_core::Result<Agent<'_, T>> {
    seeded_agent(policy, TRAIN_SEED)
}

/// [`agent`] from another seed (the host's seed survey).
#[inline(never)]
pub fn seeded_agent<T: Real>(policy: &mut Policy<T>, seed: u64) -> decohere_core::Result<Agent<'_, T>> {
    Agent::new(policy, reinforce_config(), seed)
}

/// Steps of the greedy (most probable action) walk from the start to the end of the chain, or `None` if it
/// does not get there within the time limit.
#[inline(never)]
pub fn greedy_steps<T: Real>(agent: &mut Agent<'_, T>) -> decohere_core::Result<Option<usize>> {
    let mut env = Chain::new();
    let mut obs = [T::zero(); QUBITS];
    env.reset(None, &mut obs)?;
    loop {
        let a = agent.greedy(&obs)?;
        let step = env.step(a, &mut obs)?;
        if step.terminated {
            return Ok(Some(env.steps as usize));
        }
        if step.truncated {
            return Ok(None);
        }
    }
}

/// Trains `agent` one episode at a time until its greedy walk takes the shortest path (3 steps), checked
/// after every update. Reports each episode (with the greedy walk's steps after it, 0 for none). Returns the
/// episode after which it first did, or `None` after [`MAX_TRAIN_EPISODES`].
pub fn train<T: Real>(
    agent: &mut Agent<'_, T>,
    mut on_episode: impl FnMut(u64, &EpisodeStats, usize),
) -> decohere_core::Result<Option<u64>> {
    let mut env = Chain::new();
    while agent.episodes() < MAX_TRAIN_EPISODES {
        let stats = decohere_core::run_episode::<T, _, _, QUBITS>(agent, &mut env, None, true)?;
        let walk = if stats.updates > 0 { greedy_steps(agent)? } else { None };
        on_episode(agent.episodes(), &stats, walk.unwrap_or(0));
        if walk == Some(3) {
            return Ok(Some(agent.episodes()));
        }
    }
    Ok(None)
}

/// The agent's probability of moving right in each position (what the printed policy shows).
pub fn right_probabilities<T: Real>(agent: &mut Agent<'_, T>) -> decohere_core::Result<[T; 4]> {
    let mut out = [T::zero(); 4];
    let mut obs = [T::zero(); QUBITS];
    for (position, p) in out.iter_mut().enumerate() {
        obs[0] = if position >> 1 == 1 { T::one() } else { T::zero() };
        obs[1] = if position & 1 == 1 { T::one() } else { T::zero() };
        let mut pi = [T::zero(); ACTIONS];
        agent.probabilities(&obs, &mut pi)?;
        *p = pi[1];
    }
    Ok(out)
}
