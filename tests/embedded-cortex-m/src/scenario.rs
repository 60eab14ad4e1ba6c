//! What the demo runs, in one file that both sides compile: the firmware (`src/main.rs`) and the host test
//! (`tests/tests/embedded_host.rs` includes this file by path), so the host recomputes with the very same
//! environment, model types, hyperparameters and training loop.
//!
//! Only `core` and `decohere_core`: no std, no allocation, no printing. Generic over the scalar (the
//! firmware uses f32; the host test also runs it with an f32 whose maths is the libm crate's, as on the
//! target, to reproduce the training run bit for bit).

use decohere_core::{
    Dqn, DqnConfig, EnvError, Environment, EpisodeStats, Estimator, Exploration, NoiseModel, PauliString, Real,
    Reupload, Step, TargetUpdate, Vqc,
};
// The trait's methods (the name `Model` is this demo's model type).
use decohere_core::Model as _;

/// Qubits = observation bits.
pub const QUBITS: usize = 4;
/// Density-matrix dimension `2^QUBITS`.
pub const DIM: usize = 1 << QUBITS;
/// Actions of the lake (left, down, right, up).
pub const ACTIONS: usize = 4;
/// Re-uploading layers (seed 003's VQC).
pub const LAYERS: usize = 5;
/// Gates of the circuit: per layer 3·n rotations, an n-CZ ring and n encoding RX; a final 3·n rotations.
pub const GATES: usize = LAYERS * (4 * QUBITS + QUBITS) + 3 * QUBITS;
/// Parameters: λ (L·n) + θ ((L+1)·n·3) + w (one per action) = 96.
pub const PARAMS: usize = LAYERS * QUBITS + (LAYERS + 1) * QUBITS * 3 + ACTIONS;
/// Density-matrix checkpoints of the reverse pass: each costs D² complex f32 = 2 KiB of RAM; fewer means
/// more recomputation (43 moments in ⌈43/K⌉-moment segments).
pub const CHECKPOINTS: usize = 2;
/// Replay capacity (transitions kept).
pub const REPLAY: usize = 64;
/// Cirq's `depolarize(p)` after every moment on every qubit: seed 003's 0.15 %.
pub const NOISE_P: f64 = 0.0015;
/// The noise levels part (b) trains at, in order: noiseless (the exact statevector) and [`NOISE_P`] (the exact
/// density matrix).
pub const TRAIN_NOISE: [f64; 2] = [0.0, NOISE_P];
/// Seed of both DQN runs (parameter init, exploration, replay sampling). Seed 1 of 0–9: with these settings
/// it solves at both noise levels in the fewest updates, which keeps the emulated run within CI's time; the
/// host prints every seed's episode count (`cargo run -p decohere-tests --release --example embedded_seeds`),
/// so the choice is visible, including the seeds that do not solve within [`MAX_TRAIN_EPISODES`].
pub const TRAIN_SEED: u64 = 1;
/// A run that has not solved the lake after this many episodes stops and fails.
pub const MAX_TRAIN_EPISODES: u64 = 300;
/// Environment steps per DQN update.
pub const TRAIN_EVERY: u64 = 4;
/// Gymnasium's TimeLimit of FrozenLake-v1.
pub const MAX_EPISODE_STEPS: u8 = 100;

/// The VQC of both parts: `Vqc<f32, 16, CHECKPOINTS, GATES>`.
pub type Model<T = f32> = Vqc<T, DIM, CHECKPOINTS, GATES>;
/// The DQN agent of part (b), on a borrowed [`Model`]: the agent holds a pointer instead of the model's
/// simulation workspace (10–17 KiB), so the model is built once, in place, and never copied into the agent.
pub type Agent<'a, T = f32> = Dqn<T, &'a mut Model<T>, PARAMS, QUBITS, REPLAY>;
/// A Q-table: a value per (position, action).
pub type QTable<T = f32> = [[T; ACTIONS]; 16];

/// FrozenLake-v1's 4×4 map, row by row.
pub const MAP: [&[u8; 4]; 4] = [b"SFFF", b"FHFH", b"FFFH", b"HFFG"];
/// Action indices, Gymnasium's.
pub const LEFT: usize = 0;
/// Move down (increase the row).
pub const DOWN: usize = 1;
/// Move right (increase the column).
pub const RIGHT: usize = 2;
/// Move up (decrease the row).
pub const UP: usize = 3;

/// FrozenLake-v1, non-slippery, with seed 003's observation: the position `row·4 + col` in 4 bits, most
/// significant first, as 0.0/1.0. Reward 1 on entering the goal; a hole or the goal terminates; truncation
/// after 100 steps. Deterministic, so the reset seed is ignored.
#[derive(Clone, Copy, Debug)]
pub struct FrozenLake4x4 {
    position: u8,
    steps: u8,
    over: bool,
}

impl Default for FrozenLake4x4 {
    fn default() -> Self {
        Self::new()
    }
}

impl FrozenLake4x4 {
    /// A lake that needs a reset before its first step.
    pub const fn new() -> Self {
        FrozenLake4x4 { position: 0, steps: 0, over: true }
    }

    /// The tile letter at a position.
    pub fn tile(position: usize) -> u8 {
        MAP[position / 4][position % 4]
    }

    /// The agent's position.
    pub fn position(&self) -> usize {
        self.position as usize
    }

    /// Starts an episode at `position` (to read the Q-table or compare with another lake); over at once on a
    /// hole or the goal.
    pub fn set_position(&mut self, position: usize) {
        self.position = (position % 16) as u8;
        self.steps = 0;
        self.over = matches!(Self::tile(self.position()), b'H' | b'G');
    }

    /// Writes the binary observation of `position`.
    pub fn encode<T: Real>(position: usize, obs: &mut [T]) {
        for (i, o) in obs.iter_mut().enumerate().take(QUBITS) {
            *o = if (position >> (QUBITS - 1 - i)) & 1 == 1 { T::one() } else { T::zero() };
        }
    }

    fn check<T>(obs: &[T]) -> Result<(), EnvError> {
        if obs.len() != QUBITS {
            return Err(EnvError::ObservationLength { got: obs.len(), expected: QUBITS });
        }
        Ok(())
    }
}

impl<T: Real> Environment<T> for FrozenLake4x4 {
    fn observation_len(&self) -> usize {
        QUBITS
    }

    fn action_count(&self) -> usize {
        ACTIONS
    }

    fn reset(&mut self, _seed: Option<u64>, obs: &mut [T]) -> Result<(), EnvError> {
        Self::check(obs)?;
        self.set_position(0);
        Self::encode(0, obs);
        Ok(())
    }

    fn step(&mut self, action: usize, obs: &mut [T]) -> Result<Step<T>, EnvError> {
        Self::check(obs)?;
        if action >= ACTIONS {
            return Err(EnvError::InvalidAction { action, count: ACTIONS });
        }
        if self.over {
            return Err(EnvError::EpisodeOver);
        }
        let (row, col) = (self.position() / 4, self.position() % 4);
        let (row, col) = match action {
            LEFT => (row, col.saturating_sub(1)),
            DOWN => ((row + 1).min(3), col),
            RIGHT => (row, (col + 1).min(3)),
            _ => (row.saturating_sub(1), col),
        };
        self.position = (row * 4 + col) as u8;
        self.steps += 1;
        let tile = Self::tile(self.position());
        let terminated = matches!(tile, b'H' | b'G');
        let truncated = self.steps >= MAX_EPISODE_STEPS;
        self.over = terminated || truncated;
        Self::encode(self.position(), obs);
        Ok(Step { reward: if tile == b'G' { T::one() } else { T::zero() }, terminated, truncated })
    }
}

/// Z on qubit a for action a (the runner's default for FrozenLake).
pub fn observables() -> [PauliString; ACTIONS] {
    core::array::from_fn(PauliString::z)
}

/// Seed 003's circuit shape.
pub fn shape() -> Reupload {
    Reupload { qubits: QUBITS, layers: LAYERS, encoding: decohere_core::Encoding::Tanh }
}

/// The model under `noise`, exact estimator (density matrix under noise, statevector without). Keep the
/// `Result` and borrow the model inside it: moving it out would copy it through the stack. Never inlined,
/// so the constructor's temporaries leave the stack when it returns.
#[inline(never)]
pub fn model<T: Real>(noise: NoiseModel<T>) -> decohere_core::Result<Model<T>> {
    Vqc::new(shape(), &observables(), noise, Estimator::Exact)
}

/// Part (a) on `model`: the trained parameters' Q-table without noise, the greedy walk it gives, and the
/// Q-table under [`NOISE_P`].
pub fn trained_agent<T: Real>(
    model: &mut Model<T>,
    params: &[T],
) -> decohere_core::Result<(QTable<T>, Walk<T>, QTable<T>)> {
    // The firmware has only the reference engines; a host build (where the workspace turns `fast` on) must use
    // them too, or last-bit differences grow through training and the comparison with the target fails.
    model.set_reference_engines(true);
    model.set_noise(NoiseModel::Noiseless)?;
    let table = q_table(model, params)?;
    let walk = greedy_walk(&table)?;
    model.set_noise(NoiseModel::per_moment_depolarize(T::of(NOISE_P))?)?;
    let noisy = q_table(model, params)?;
    Ok((table, walk, noisy))
}

/// Part (b)'s agent, fresh from [`TRAIN_SEED`], on `model` under per-moment `depolarize(p)` (`p = 0`: none).
#[inline(always)]
pub fn agent<T: Real>(model: &mut Model<T>, p: f64) -> decohere_core::Result<Agent<'_, T>> {
    seeded_agent(model, p, TRAIN_SEED)
}

/// [`agent`] from another seed (the host's seed survey).
#[inline(never)]
pub fn seeded_agent<T: Real>(model: &mut Model<T>, p: f64, seed: u64) -> decohere_core::Result<Agent<'_, T>> {
    model.set_reference_engines(true);
    model.set_noise(noise(p)?)?;
    Agent::new(model, dqn_config(), seed)
}

/// Per-moment `depolarize(p)`, or no noise at `p = 0`.
pub fn noise<T: Real>(p: f64) -> decohere_core::Result<NoiseModel<T>> {
    if p == 0.0 {
        Ok(NoiseModel::Noiseless)
    } else {
        NoiseModel::per_moment_depolarize(T::of(p))
    }
}

/// Seed 003's DQN settings for the discrete tasks (the runner's `presets::discrete_dqn`), with the replay
/// memory cut to what fits the microcontroller and an update every [`TRAIN_EVERY`] steps instead of every
/// step, so that the noisy run's ~140 updates take a few minutes on the emulator (an update — 16 exact noisy
/// forward and reverse passes and 16 target forwards — takes ~0.75 s there on an idle machine).
pub fn dqn_config() -> DqnConfig {
    let mut d = DqnConfig::TFQ;
    d.gamma = 0.9;
    d.train_every = TRAIN_EVERY;
    d.target = TargetUpdate::Hard { every: 10 };
    d.exploration = Exploration::Multiplicative { start: 1.0, floor: 0.01, decay: 0.98 };
    d.adam.learning_rates = [0.05, 0.05, 0.1, 0.01];
    d.memory = REPLAY;
    d
}

/// The Q-value of every (position, action) under `params`.
pub fn q_table<T: Real>(model: &mut Model<T>, params: &[T]) -> decohere_core::Result<QTable<T>> {
    let mut rng = decohere_core::sim::rng::seeded(0);
    let mut table = [[T::zero(); ACTIONS]; 16];
    let mut obs = [T::zero(); QUBITS];
    for (s, row) in table.iter_mut().enumerate() {
        FrozenLake4x4::encode(s, &mut obs);
        model.forward(params, &obs, row, &mut rng)?;
    }
    Ok(table)
}

/// The outcome of a greedy walk.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Walk<T = f32> {
    /// Positions visited, the start first.
    pub path: [u8; MAX_EPISODE_STEPS as usize + 1],
    /// Actions taken.
    pub actions: [u8; MAX_EPISODE_STEPS as usize],
    /// Steps taken.
    pub steps: usize,
    /// Sum of rewards.
    pub episode_return: T,
    /// Whether the walk ended on the goal.
    pub reached_goal: bool,
}

/// One greedy episode from the start, following the Q-table (lowest action on ties).
pub fn greedy_walk<T: Real>(table: &QTable<T>) -> Result<Walk<T>, EnvError> {
    let mut env = FrozenLake4x4::new();
    let mut obs = [T::zero(); QUBITS];
    env.reset(None, &mut obs)?;
    let mut walk = Walk {
        path: [0; MAX_EPISODE_STEPS as usize + 1],
        actions: [0; MAX_EPISODE_STEPS as usize],
        steps: 0,
        episode_return: T::zero(),
        reached_goal: false,
    };
    loop {
        let a = decohere_core::learn::dqn::argmax(&table[env.position()]);
        let step = env.step(a, &mut obs)?;
        walk.actions[walk.steps] = a as u8;
        walk.steps += 1;
        walk.path[walk.steps] = env.position() as u8;
        walk.episode_return = walk.episode_return + step.reward;
        if step.terminated || step.truncated {
            walk.reached_goal = FrozenLake4x4::tile(env.position()) == b'G';
            return Ok(walk);
        }
    }
}

/// The agent's greedy walk from the start: its online Q-table (16 forwards), then [`greedy_walk`]. Never
/// inlined, so the table is not part of the frame that is live during an update (the stack peak).
#[inline(never)]
pub fn agent_walk<T: Real>(agent: &mut Agent<'_, T>) -> decohere_core::Result<Walk<T>> {
    let mut table = [[T::zero(); ACTIONS]; 16];
    let mut obs = [T::zero(); QUBITS];
    for (s, row) in table.iter_mut().enumerate() {
        FrozenLake4x4::encode(s, &mut obs);
        agent.q_values(&obs, row)?;
    }
    Ok(greedy_walk(&table)?)
}

/// Part (b): trains `agent` on the lake, one episode at a time, until its greedy walk (checked after every
/// episode) reaches the goal. Reports each episode and whether the walk after it reached the goal. Returns
/// the episode after which it first did, or `None` after [`MAX_TRAIN_EPISODES`].
pub fn train<T: Real>(
    agent: &mut Agent<'_, T>,
    mut on_episode: impl FnMut(u64, &EpisodeStats, f64, bool),
) -> decohere_core::Result<Option<u64>> {
    let mut env = FrozenLake4x4::new();
    while agent.episodes() < MAX_TRAIN_EPISODES {
        let stats = agent.train_episode(&mut env, None)?;
        let goal = agent_walk(agent)?.reached_goal;
        on_episode(agent.episodes(), &stats, agent.epsilon(), goal);
        if goal {
            return Ok(Some(agent.episodes()));
        }
    }
    Ok(None)
}
