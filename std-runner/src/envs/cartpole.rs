//! CartPole-v0 and CartPole-v1: Gymnasium's `CartPoleEnv` with its "euler" kinematics integrator.
//!
//! The dynamics, constants and the order of every floating-point operation follow
//! `gymnasium/envs/classic_control/cartpole.py` (gymnasium 1.4.0), so a trajectory started from the same state
//! with the same actions matches Gymnasium's float64 state to rounding. The time limit of `gymnasium.make`'s
//! `TimeLimit` wrapper (200 steps for v0, 500 for v1) is built in.
//!
//! The initial state is drawn from U(−0.05, 0.05) like Gymnasium's, but from the environment's own
//! xoshiro256++ stream: numpy's PCG64 is not reproduced, so `reset(Some(seed))` gives a different (equally
//! distributed) start state than `env.reset(seed=seed)` in Python. Golden tests place the environment in
//! Gymnasium's recorded start state with [`CartPole::set_state`] instead.

use decohere_core::learn::state::{self, StateVisitor};
use decohere_core::{EnvError, Environment, Real, Step};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use super::{check_action, check_obs_len, uniform, SolvedCriterion};
use super::{ActionSpace, AnyEnv, EnvKind, ParseEnvError};

/// Gravitational acceleration (m/s²).
pub const GRAVITY: f64 = 9.8;
/// Mass of the cart (kg).
pub const MASS_CART: f64 = 1.0;
/// Mass of the pole (kg).
pub const MASS_POLE: f64 = 0.1;
/// Half the pole's length (m), which Gymnasium calls `length`.
pub const HALF_POLE_LENGTH: f64 = 0.5;
/// Magnitude of the force an action applies to the cart (N).
pub const FORCE_MAG: f64 = 10.0;
/// Seconds between state updates.
pub const TAU: f64 = 0.02;
/// The pole angle (rad) beyond which the episode terminates: 12°, computed as Gymnasium does
/// (`12 * 2 * math.pi / 360`) so the threshold is the same double.
pub const THETA_THRESHOLD_RADIANS: f64 = 12.0 * 2.0 * core::f64::consts::PI / 360.0;
/// The cart position (m) beyond which the episode terminates.
pub const X_THRESHOLD: f64 = 2.4;
/// Bound of the uniform distribution each state variable is drawn from at reset.
pub const RESET_BOUND: f64 = 0.05;

/// Which registered CartPole: the two differ only in time limit and reward threshold.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum CartPoleVersion {
    /// `CartPole-v0`: 200 steps, solved at 195.
    V0,
    /// `CartPole-v1`: 500 steps, solved at 475.
    V1,
}

impl CartPoleVersion {
    /// Gymnasium's id, e.g. `"CartPole-v1"`.
    pub fn name(self) -> &'static str {
        match self {
            CartPoleVersion::V0 => "CartPole-v0",
            CartPoleVersion::V1 => "CartPole-v1",
        }
    }

    /// The `TimeLimit` of Gymnasium's registry.
    pub fn max_episode_steps(self) -> usize {
        match self {
            CartPoleVersion::V0 => 200,
            CartPoleVersion::V1 => 500,
        }
    }

    /// The `reward_threshold` of Gymnasium's registry.
    pub fn reward_threshold(self) -> f64 {
        match self {
            CartPoleVersion::V0 => 195.0,
            CartPoleVersion::V1 => 475.0,
        }
    }
}

/// The cart-pole balancing task. Observation `[x, ẋ, θ, θ̇]`; action 0 pushes the cart left, 1 right;
/// reward 1 for every step including the terminating one.
#[derive(Clone, Debug)]
pub struct CartPole {
    version: CartPoleVersion,
    /// Seed 002's shaped reward instead of 1 per step.
    centre_reward: bool,
    /// `[x, x_dot, theta, theta_dot]`, kept in f64 whatever the observation scalar, as Gymnasium does.
    state: [f64; 4],
    steps: usize,
    /// True before the first reset and after termination or truncation, so `step` refuses to run.
    over: bool,
    rng: Xoshiro256PlusPlus,
}

impl CartPole {
    /// Walks the state a resumed run needs (physics state, step count, episode flag, random stream).
    pub fn visit_state(&mut self, v: &mut dyn StateVisitor) -> decohere_core::Result<()> {
        state::reals(v, &mut self.state);
        state::count(v, &mut self.steps, usize::MAX)?;
        state::flag(v, &mut self.over);
        state::rng(v, &mut self.rng);
        Ok(())
    }

    /// Number of observation components.
    pub const OBSERVATION_LEN: usize = 4;
    /// Number of actions (push left, push right).
    pub const ACTION_COUNT: usize = 2;

    /// A new environment whose reset stream is seeded with `seed`. Call `reset` (or
    /// [`set_state`](Self::set_state)) before the first `step`.
    pub fn new(version: CartPoleVersion, seed: u64) -> Self {
        let rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        CartPole { version, centre_reward: false, state: [0.0; 4], steps: 0, over: true, rng }
    }

    /// The same task rewarding a centred cart (seed 002): `r = 1/(1 + 0.5·x_n²)` with `x_n` the cart position
    /// after the step divided by the track limit 2.4, instead of 1 per step. Dynamics, termination and time
    /// limit are Gymnasium's.
    pub fn with_centre_reward(mut self) -> Self {
        self.centre_reward = true;
        self
    }

    /// The reward of the step just taken.
    fn reward(&self) -> f64 {
        if self.centre_reward {
            let x = self.state[0] / X_THRESHOLD;
            1.0 / (1.0 + 0.5 * x * x)
        } else {
            1.0
        }
    }

    /// Which registered version this is.
    pub fn version(&self) -> CartPoleVersion {
        self.version
    }

    /// Gymnasium's id, e.g. `"CartPole-v1"`, with `:centre-reward` for the shaped reward.
    pub fn name(&self) -> &'static str {
        match (self.version, self.centre_reward) {
            (CartPoleVersion::V0, true) => "CartPole-v0:centre-reward",
            (CartPoleVersion::V1, true) => "CartPole-v1:centre-reward",
            (v, false) => v.name(),
        }
    }

    /// Length of the observation vector (4).
    pub fn observation_len(&self) -> usize {
        Self::OBSERVATION_LEN
    }

    /// Number of discrete actions (2).
    pub fn action_count(&self) -> usize {
        Self::ACTION_COUNT
    }

    /// Steps after which the episode is truncated.
    pub fn max_episode_steps(&self) -> usize {
        self.version.max_episode_steps()
    }

    /// Gymnasium's reward threshold for this version.
    pub fn reward_threshold(&self) -> f64 {
        self.version.reward_threshold()
    }

    /// When the task counts as solved.
    pub fn solved_criterion(&self) -> SolvedCriterion {
        SolvedCriterion::over_100(self.reward_threshold())
    }

    /// The physical state `[x, ẋ, θ, θ̇]` (Gymnasium's `env.unwrapped.state`).
    pub fn state(&self) -> [f64; 4] {
        self.state
    }

    /// Steps taken in the current episode.
    pub fn elapsed_steps(&self) -> usize {
        self.steps
    }

    /// Starts a new episode from `state` instead of a random one (to replay a recorded trajectory).
    pub fn set_state(&mut self, state: [f64; 4]) {
        self.state = state;
        self.steps = 0;
        self.over = false;
    }

    /// Writes the current observation. Fails only on a buffer of the wrong length.
    pub fn observe<T: Real>(&self, obs: &mut [T]) -> Result<(), EnvError> {
        check_obs_len(obs.len(), Self::OBSERVATION_LEN)?;
        for (o, &s) in obs.iter_mut().zip(&self.state) {
            *o = T::of(s);
        }
        Ok(())
    }

    /// One Euler step of the cart-pole dynamics, operation for operation as Gymnasium's `step`.
    fn integrate(&mut self, action: usize) {
        let [x, x_dot, theta, theta_dot] = self.state;
        let total_mass = MASS_POLE + MASS_CART;
        let polemass_length = MASS_POLE * HALF_POLE_LENGTH;
        let force = if action == 1 { FORCE_MAG } else { -FORCE_MAG };
        let costheta = Real::cos(theta);
        let sintheta = Real::sin(theta);
        let temp = (force + polemass_length * (theta_dot * theta_dot) * sintheta) / total_mass;
        let thetaacc = (GRAVITY * sintheta - costheta * temp)
            / (HALF_POLE_LENGTH * (4.0 / 3.0 - MASS_POLE * (costheta * costheta) / total_mass));
        let xacc = temp - polemass_length * thetaacc * costheta / total_mass;
        self.state = [x + TAU * x_dot, x_dot + TAU * xacc, theta + TAU * theta_dot, theta_dot + TAU * thetaacc];
    }

    #[allow(clippy::manual_range_contains)]
    fn is_terminal(&self) -> bool {
        let [x, _, theta, _] = self.state;
        // Written as Gymnasium's comparisons (not `!range.contains`), so a NaN state is not terminal, as there.
        x < -X_THRESHOLD || x > X_THRESHOLD || theta < -THETA_THRESHOLD_RADIANS || theta > THETA_THRESHOLD_RADIANS
    }
}

impl<T: Real> Environment<T> for CartPole {
    fn observation_len(&self) -> usize {
        Self::OBSERVATION_LEN
    }

    fn action_count(&self) -> usize {
        Self::ACTION_COUNT
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [T]) -> Result<(), EnvError> {
        check_obs_len(obs.len(), Self::OBSERVATION_LEN)?;
        if let Some(seed) = seed {
            self.rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        }
        let mut state = [0.0; 4];
        for s in &mut state {
            *s = uniform(&mut self.rng, -RESET_BOUND, RESET_BOUND);
        }
        self.set_state(state);
        self.observe(obs)
    }

    fn step(&mut self, action: usize, obs: &mut [T]) -> Result<Step<T>, EnvError> {
        check_obs_len(obs.len(), Self::OBSERVATION_LEN)?;
        check_action(action, Self::ACTION_COUNT)?;
        if self.over {
            return Err(EnvError::EpisodeOver);
        }
        self.integrate(action);
        self.steps += 1;
        let terminated = self.is_terminal();
        // TimeLimit truncates on the step that reaches the limit, even if that step also terminates.
        let truncated = self.steps >= self.max_episode_steps();
        self.over = terminated || truncated;
        self.observe(obs)?;
        Ok(Step { reward: T::of(self.reward()), terminated, truncated })
    }
}

/// The registry's description of CartPole: which version.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct CartPoleSpec {
    /// Which registered version.
    pub version: CartPoleVersion,
    /// Seed 002's shaped reward (option `:centre-reward`).
    pub centre_reward: bool,
}

impl core::fmt::Display for CartPoleSpec {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.version.name())?;
        if self.centre_reward {
            f.write_str(":centre-reward")?;
        }
        Ok(())
    }
}

impl EnvKind for CartPoleSpec {
    fn name_patterns() -> &'static [&'static str] {
        &["CartPole-v0", "CartPole-v1", "CartPole-v1:centre-reward"]
    }
    fn default_names() -> Vec<String> {
        vec!["CartPole-v0".into(), "CartPole-v1".into()]
    }
    fn parse(name: &str, base: &str, options: &[&str]) -> Option<Result<Self, ParseEnvError>> {
        let version = match base {
            "CartPole-v0" => CartPoleVersion::V0,
            "CartPole-v1" => CartPoleVersion::V1,
            _ => return None,
        };
        let centre_reward = options.contains(&"centre-reward");
        let rest: Vec<&str> = options.iter().copied().filter(|o| *o != "centre-reward").collect();
        Some(super::kind::parse_options(name, &rest, false, false).map(|_| CartPoleSpec { version, centre_reward }))
    }
    fn make(&self, seed: u64) -> AnyEnv {
        let env = CartPole::new(self.version, seed);
        if self.centre_reward { env.with_centre_reward() } else { env }.into()
    }
    fn observation_len(&self) -> usize {
        CartPole::OBSERVATION_LEN
    }
    fn observation_bounds(&self) -> Vec<(f64, f64)> {
        // Gymnasium's: twice the termination thresholds, unbounded velocities.
        let (x, v, th) = (2.0 * X_THRESHOLD, f64::INFINITY, 2.0 * THETA_THRESHOLD_RADIANS);
        vec![(-x, x), (-v, v), (-th, th), (-v, v)]
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete(CartPole::ACTION_COUNT)
    }
    fn max_episode_steps(&self) -> usize {
        self.version.max_episode_steps()
    }
    fn reward_threshold(&self) -> f64 {
        self.version.reward_threshold()
    }
    /// With the centred reward, returns no longer count steps; seed 002 judges lengths.
    fn judged_by_length(&self) -> bool {
        self.centre_reward
    }
    /// Seed 003's criterion: 95 % of the maximum episode length (stricter than Gymnasium's 195 / 475).
    fn solve_threshold(&self) -> f64 {
        0.95 * self.max_episode_steps() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registry_values() {
        let v0 = CartPole::new(CartPoleVersion::V0, 0);
        let v1 = CartPole::new(CartPoleVersion::V1, 0);
        assert_eq!((v0.max_episode_steps(), v0.reward_threshold()), (200, 195.0));
        assert_eq!((v1.max_episode_steps(), v1.reward_threshold()), (500, 475.0));
        assert_eq!(v0.name(), "CartPole-v0");
        assert!((THETA_THRESHOLD_RADIANS - 12.0_f64.to_radians()).abs() < 1e-15);
    }

    #[test]
    fn reset_is_uniform_in_bounds_and_reproducible() {
        let mut env = CartPole::new(CartPoleVersion::V1, 7);
        let mut a = [0.0_f64; 4];
        let mut b = [0.0_f64; 4];
        env.reset(Some(3), &mut a).unwrap();
        assert!(a.iter().all(|v| v.abs() < RESET_BOUND));
        env.reset(None, &mut b).unwrap();
        assert_ne!(a, b, "reset(None) continues the stream");
        env.reset(Some(3), &mut b).unwrap();
        assert_eq!(a, b, "reset(Some(seed)) re-seeds");
    }

    #[test]
    fn errors_for_bad_calls() {
        let mut env = CartPole::new(CartPoleVersion::V0, 0);
        let mut obs = [0.0_f32; 4];
        assert_eq!(env.step(0, &mut obs), Err(EnvError::EpisodeOver), "step before reset");
        env.reset(Some(0), &mut obs).unwrap();
        assert_eq!(env.step(2, &mut obs), Err(EnvError::InvalidAction { action: 2, count: 2 }));
        let mut short = [0.0_f32; 3];
        assert_eq!(env.step(0, &mut short), Err(EnvError::ObservationLength { got: 3, expected: 4 }));
        assert_eq!(
            Environment::<f32>::reset(&mut env, None, &mut short),
            Err(EnvError::ObservationLength { got: 3, expected: 4 })
        );
    }

    #[test]
    fn centre_reward_is_seed_002s_and_parses_as_an_option() {
        let spec: crate::envs::EnvSpec = "CartPole-v1:centre-reward".parse().unwrap();
        assert_eq!(spec.to_string(), "CartPole-v1:centre-reward");
        let mut env = CartPole::new(CartPoleVersion::V1, 0).with_centre_reward();
        let mut plain = CartPole::new(CartPoleVersion::V1, 0);
        let (mut o, mut p) = ([0.0_f64; 4], [0.0_f64; 4]);
        env.reset(None, &mut o).unwrap();
        plain.reset(None, &mut p).unwrap();
        env.set_state([1.2, 0.0, 0.0, 0.0]);
        plain.set_state([1.2, 0.0, 0.0, 0.0]);
        let (s, t) = (env.step(1, &mut o).unwrap(), plain.step(1, &mut p).unwrap());
        assert_eq!(o, p, "the dynamics are Gymnasium's");
        let x = o[0] / 2.4;
        assert_eq!(s.reward, 1.0 / (1.0 + 0.5 * x * x));
        assert!(s.reward < 1.0 && t.reward == 1.0);
        assert!("CartPole-v1:centre-reward:slippery".parse::<crate::envs::EnvSpec>().is_err());
    }

    #[test]
    fn terminates_with_reward_then_refuses() {
        let mut env = CartPole::new(CartPoleVersion::V1, 0);
        let mut obs = [0.0_f64; 4];
        env.reset(Some(1), &mut obs).unwrap();
        let mut steps = 0;
        loop {
            let step = env.step(1, &mut obs).unwrap();
            steps += 1;
            assert_eq!(step.reward, 1.0, "the terminating step is rewarded too");
            if step.terminated {
                assert!(!step.truncated);
                break;
            }
        }
        assert!(steps < 100, "always pushing right drops the pole quickly");
        assert_eq!(env.step(0, &mut obs), Err(EnvError::EpisodeOver));
    }

    #[test]
    fn truncates_at_time_limit() {
        let mut env = CartPole::new(CartPoleVersion::V0, 0);
        // A linear balancing controller (the one gen_envs.py uses) keeps it up for the whole episode.
        env.set_state([0.0; 4]);
        let mut obs = env.state();
        for t in 0..200 {
            let push = 0.1 * obs[0] + 0.5 * obs[1] + 10.0 * obs[2] + 2.0 * obs[3] > 0.0;
            let step = env.step(usize::from(push), &mut obs).unwrap();
            assert!(!step.terminated, "fell at step {t}");
            assert_eq!(step.truncated, t == 199);
        }
        assert_eq!(env.step(0, &mut obs), Err(EnvError::EpisodeOver));
    }

    #[test]
    fn non_finite_state_does_not_panic() {
        let mut env = CartPole::new(CartPoleVersion::V0, 0);
        let mut obs = [0.0_f32; 4];
        env.set_state([f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e308]);
        let _ = env.step(0, &mut obs);
    }
}
