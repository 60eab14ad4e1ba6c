//! Acrobot-v1: Gymnasium's `AcrobotEnv` with the "book" dynamics, integrated by its fixed-step RK4.
//!
//! `_dsdt`, `rk4`, `wrap` and `bound` of `gymnasium/envs/classic_control/acrobot.py` (gymnasium 1.4.0) are
//! transcribed operation for operation, so a trajectory from the same state with the same actions matches
//! Gymnasium's float64 state to rounding. The `TimeLimit` of 500 steps is built in; torque noise is 0 as in
//! Gymnasium's default (and is therefore not modelled).
//!
//! The initial state is drawn from U(−0.1, 0.1) and rounded to f32 like Gymnasium's (which casts it with
//! `.astype(np.float32)`), but from the environment's own xoshiro256++ stream, not numpy's PCG64.

use core::f64::consts::PI;

use decohere_core::learn::state::{self, StateVisitor};
use decohere_core::{EnvError, Environment, Real, Step};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

use super::{check_action, check_obs_len, uniform, SolvedCriterion};
use super::{ActionSpace, AnyEnv, EnvKind, ParseEnvError};

/// Integration time step (s).
pub const DT: f64 = 0.2;
/// Length of the first link (m).
pub const LINK_LENGTH_1: f64 = 1.0;
/// Mass of the first link (kg).
pub const LINK_MASS_1: f64 = 1.0;
/// Mass of the second link (kg).
pub const LINK_MASS_2: f64 = 1.0;
/// Position of the first link's centre of mass (m).
pub const LINK_COM_POS_1: f64 = 0.5;
/// Position of the second link's centre of mass (m).
pub const LINK_COM_POS_2: f64 = 0.5;
/// Moment of inertia of either link.
pub const LINK_MOI: f64 = 1.0;
/// Gravitational acceleration (m/s²) used by `_dsdt`.
pub const GRAVITY: f64 = 9.8;
/// Bound of the first joint's angular velocity (rad/s).
pub const MAX_VEL_1: f64 = 4.0 * PI;
/// Bound of the second joint's angular velocity (rad/s).
pub const MAX_VEL_2: f64 = 9.0 * PI;
/// Torque applied at the second joint by actions 0, 1 and 2.
pub const AVAIL_TORQUE: [f64; 3] = [-1.0, 0.0, 1.0];
/// Bound of the uniform distribution each state variable is drawn from at reset.
pub const RESET_BOUND: f64 = 0.1;
/// Gymnasium's registered time limit.
pub const MAX_EPISODE_STEPS: usize = 500;
/// Gymnasium's registered reward threshold.
pub const REWARD_THRESHOLD: f64 = -100.0;

/// The two-link underactuated pendulum: swing the tip above the bar. Observation
/// `[cos θ1, sin θ1, cos θ2, sin θ2, θ̇1, θ̇2]`; actions apply torque −1, 0, +1 to the second joint; reward −1
/// per step and 0 on the terminating step.
#[derive(Clone, Debug)]
pub struct Acrobot {
    /// `[θ1, θ2, θ̇1, θ̇2]`, Gymnasium's `env.unwrapped.state`.
    state: [f64; 4],
    steps: usize,
    /// True before the first reset and after termination or truncation, so `step` refuses to run.
    over: bool,
    rng: Xoshiro256PlusPlus,
}

impl Acrobot {
    /// Walks the state a resumed run needs (physics state, step count, episode flag, random stream).
    pub fn visit_state(&mut self, v: &mut dyn StateVisitor) -> decohere_core::Result<()> {
        state::reals(v, &mut self.state);
        state::count(v, &mut self.steps, usize::MAX)?;
        state::flag(v, &mut self.over);
        state::rng(v, &mut self.rng);
        Ok(())
    }

    /// Number of observation components.
    pub const OBSERVATION_LEN: usize = 6;
    /// Number of actions (torque −1, 0, +1).
    pub const ACTION_COUNT: usize = 3;

    /// A new environment whose reset stream is seeded with `seed`. Call `reset` (or
    /// [`set_state`](Self::set_state)) before the first `step`.
    pub fn new(seed: u64) -> Self {
        Acrobot { state: [0.0; 4], steps: 0, over: true, rng: Xoshiro256PlusPlus::seed_from_u64(seed) }
    }

    /// Gymnasium's id.
    pub fn name(&self) -> &'static str {
        "Acrobot-v1"
    }

    /// Length of the observation vector (6).
    pub fn observation_len(&self) -> usize {
        Self::OBSERVATION_LEN
    }

    /// Number of discrete actions (3).
    pub fn action_count(&self) -> usize {
        Self::ACTION_COUNT
    }

    /// Steps after which the episode is truncated (500).
    pub fn max_episode_steps(&self) -> usize {
        MAX_EPISODE_STEPS
    }

    /// Gymnasium's reward threshold (−100).
    pub fn reward_threshold(&self) -> f64 {
        REWARD_THRESHOLD
    }

    /// When the task counts as solved.
    pub fn solved_criterion(&self) -> SolvedCriterion {
        SolvedCriterion::over_100(REWARD_THRESHOLD)
    }

    /// The joint state `[θ1, θ2, θ̇1, θ̇2]`.
    pub fn state(&self) -> [f64; 4] {
        self.state
    }

    /// Steps taken in the current episode.
    pub fn elapsed_steps(&self) -> usize {
        self.steps
    }

    /// Starts a new episode from `state` instead of a random one (to replay a recorded trajectory).
    /// The state is taken as given, without wrapping or bounding, as assigning `env.unwrapped.state` does.
    pub fn set_state(&mut self, state: [f64; 4]) {
        self.state = state;
        self.steps = 0;
        self.over = false;
    }

    /// Writes the current observation. Fails only on a buffer of the wrong length.
    pub fn observe<T: Real>(&self, obs: &mut [T]) -> Result<(), EnvError> {
        check_obs_len(obs.len(), Self::OBSERVATION_LEN)?;
        let [theta1, theta2, dtheta1, dtheta2] = self.state;
        let values = [Real::cos(theta1), Real::sin(theta1), Real::cos(theta2), Real::sin(theta2), dtheta1, dtheta2];
        for (o, v) in obs.iter_mut().zip(values) {
            *o = T::of(v);
        }
        Ok(())
    }

    fn is_terminal(&self) -> bool {
        let [theta1, theta2, _, _] = self.state;
        -Real::cos(theta1) - Real::cos(theta2 + theta1) > 1.0
    }
}

/// `x²` through `pow`, as Python's and numpy's scalar `**` compute it. glibc's `pow(x, 2)` differs from the
/// correctly rounded `x * x` in about 0.1 % of cases; the libm crate's `pow` (`Real::powf`) is the same
/// algorithm (ARM's optimized-routines, which glibc and musl share), so it keeps Gymnasium's last bit. The
/// hidden exponent keeps the optimiser from specialising the call into `x * x`.
fn square_as_python(x: f64) -> f64 {
    Real::powf(x, core::hint::black_box(2.0))
}

/// Gymnasium's `_dsdt` with `book_or_nips == "book"`: the time derivative of `[θ1, θ2, θ̇1, θ̇2]` under
/// torque `a`. The expression order is Python's, so every intermediate rounds as there.
fn dsdt(s: [f64; 4], a: f64) -> [f64; 4] {
    let (m1, m2) = (LINK_MASS_1, LINK_MASS_2);
    let l1 = LINK_LENGTH_1;
    let (lc1, lc2) = (LINK_COM_POS_1, LINK_COM_POS_2);
    let (i1, i2) = (LINK_MOI, LINK_MOI);
    let g = GRAVITY;
    let [theta1, theta2, dtheta1, dtheta2] = s;
    // The constant squares are exact (0.25, 1.0), so plain products give Python's values for them.
    let d1 = m1 * (lc1 * lc1) + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * Real::cos(theta2)) + i1 + i2;
    let d2 = m2 * (lc2 * lc2 + l1 * lc2 * Real::cos(theta2)) + i2;
    let phi2 = m2 * lc2 * g * Real::cos(theta1 + theta2 - PI / 2.0);
    let phi1 = -m2 * l1 * lc2 * square_as_python(dtheta2) * Real::sin(theta2)
        - 2.0 * m2 * l1 * lc2 * dtheta2 * dtheta1 * Real::sin(theta2)
        + (m1 * lc1 + m2 * l1) * g * Real::cos(theta1 - PI / 2.0)
        + phi2;
    let ddtheta2 = (a + d2 / d1 * phi1 - m2 * l1 * lc2 * square_as_python(dtheta1) * Real::sin(theta2) - phi2)
        / (m2 * (lc2 * lc2) + i2 - square_as_python(d2) / d1);
    let ddtheta1 = -(d2 * ddtheta2 + phi1) / d1;
    [dtheta1, dtheta2, ddtheta1, ddtheta2]
}

/// One step of Gymnasium's `rk4` over `[0, DT]`. The torque is the constant fifth component of Gymnasium's
/// augmented state (its derivative is 0), so it is passed alongside instead.
fn rk4(y0: [f64; 4], torque: f64) -> [f64; 4] {
    // Gymnasium derives the step from its time grid: `t[1] - t[0]` with t = [0, dt].
    let dt = DT - 0.0;
    let dt2 = dt / 2.0;
    let shifted = |k: &[f64; 4], h: f64| core::array::from_fn(|i| y0[i] + h * k[i]);
    let k1 = dsdt(y0, torque);
    let k2 = dsdt(shifted(&k1, dt2), torque);
    let k3 = dsdt(shifted(&k2, dt2), torque);
    let k4 = dsdt(shifted(&k3, dt), torque);
    core::array::from_fn(|i| y0[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// Gymnasium's `wrap`: shifts `x` by whole periods `max − min` into `[min, max]`, by repeated subtraction as
/// there (so the result rounds identically). Far-out or non-finite values, which would make that loop run
/// (nearly) forever, are reduced with one remainder instead.
fn wrap(x: f64, min: f64, max: f64) -> f64 {
    let diff = max - min;
    if !x.is_finite() {
        return x;
    }
    let mut x = x;
    if (x - min).abs() > 64.0 * diff {
        x = min + (x - min).rem_euclid(diff);
    }
    while x > max {
        x -= diff;
    }
    while x < min {
        x += diff;
    }
    x
}

/// Gymnasium's `bound`: Python's `min(max(x, min), max)`, NaN passing through as there.
fn bound(x: f64, min: f64, max: f64) -> f64 {
    let x = if min > x { min } else { x };
    if max < x {
        max
    } else {
        x
    }
}

impl<T: Real> Environment<T> for Acrobot {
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
            // Gymnasium stores the sampled start state as float32.
            *s = uniform(&mut self.rng, -RESET_BOUND, RESET_BOUND) as f32 as f64;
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
        let [theta1, theta2, dtheta1, dtheta2] = rk4(self.state, AVAIL_TORQUE[action]);
        self.state = [
            wrap(theta1, -PI, PI),
            wrap(theta2, -PI, PI),
            bound(dtheta1, -MAX_VEL_1, MAX_VEL_1),
            bound(dtheta2, -MAX_VEL_2, MAX_VEL_2),
        ];
        self.steps += 1;
        let terminated = self.is_terminal();
        // TimeLimit truncates on the step that reaches the limit, even if that step also terminates.
        let truncated = self.steps >= MAX_EPISODE_STEPS;
        self.over = terminated || truncated;
        self.observe(obs)?;
        Ok(Step { reward: T::of(if terminated { 0.0 } else { -1.0 }), terminated, truncated })
    }
}

/// The registry's description of Acrobot-v1 (it has no options).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct AcrobotSpec;

impl core::fmt::Display for AcrobotSpec {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("Acrobot-v1")
    }
}

impl EnvKind for AcrobotSpec {
    fn name_patterns() -> &'static [&'static str] {
        &["Acrobot-v1"]
    }
    fn default_names() -> Vec<String> {
        vec!["Acrobot-v1".into()]
    }
    fn parse(name: &str, base: &str, options: &[&str]) -> Option<Result<Self, ParseEnvError>> {
        (base == "Acrobot-v1").then(|| super::kind::parse_options(name, options, false, false).map(|_| AcrobotSpec))
    }
    fn make(&self, seed: u64) -> AnyEnv {
        Acrobot::new(seed).into()
    }
    fn observation_len(&self) -> usize {
        Acrobot::OBSERVATION_LEN
    }
    fn observation_bounds(&self) -> Vec<(f64, f64)> {
        vec![(-1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0), (-MAX_VEL_1, MAX_VEL_1), (-MAX_VEL_2, MAX_VEL_2)]
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete(Acrobot::ACTION_COUNT)
    }
    fn max_episode_steps(&self) -> usize {
        MAX_EPISODE_STEPS
    }
    fn reward_threshold(&self) -> f64 {
        REWARD_THRESHOLD
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_and_bound_follow_gymnasium() {
        assert_eq!(wrap(0.5, -PI, PI), 0.5);
        assert_eq!(wrap(PI + 0.5, -PI, PI), PI + 0.5 - 2.0 * PI);
        assert_eq!(wrap(-PI - 0.5, -PI, PI), -PI - 0.5 + 2.0 * PI);
        let far = wrap(1e12, -PI, PI);
        assert!((-PI..=PI).contains(&far));
        assert!(wrap(f64::NAN, -PI, PI).is_nan());
        assert_eq!(wrap(f64::INFINITY, -PI, PI), f64::INFINITY);
        assert_eq!(bound(20.0, -MAX_VEL_1, MAX_VEL_1), MAX_VEL_1);
        assert_eq!(bound(-20.0, -MAX_VEL_1, MAX_VEL_1), -MAX_VEL_1);
        assert_eq!(bound(1.0, -MAX_VEL_1, MAX_VEL_1), 1.0);
        assert!(bound(f64::NAN, -1.0, 1.0).is_nan());
    }

    #[test]
    fn hanging_at_rest_stays_at_rest() {
        let mut env = Acrobot::new(0);
        let mut obs = [0.0_f64; 6];
        env.set_state([0.0; 4]);
        let step = env.step(1, &mut obs).unwrap();
        // Not exactly at rest: cos(−π/2) in `_dsdt` is 6e-17, not 0, in Gymnasium as here.
        let rest = [1.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        assert!(obs.iter().zip(rest).all(|(o, r)| (o - r).abs() < 1e-15), "{obs:?}");
        assert_eq!(step.reward, -1.0);
        assert!(!step.terminated && !step.truncated);
    }

    #[test]
    fn upright_is_terminal_with_zero_reward() {
        let mut env = Acrobot::new(0);
        let mut obs = [0.0_f64; 6];
        env.set_state([PI, 0.0, 0.0, 0.0]);
        let step = env.step(1, &mut obs).unwrap();
        assert!(step.terminated);
        assert_eq!(step.reward, 0.0);
        assert_eq!(env.step(1, &mut obs), Err(EnvError::EpisodeOver));
    }

    #[test]
    fn reset_is_f32_rounded_and_in_bounds() {
        let mut env = Acrobot::new(3);
        let mut obs = [0.0_f32; 6];
        env.reset(Some(11), &mut obs).unwrap();
        for s in env.state() {
            assert!(s.abs() < RESET_BOUND);
            assert_eq!(s, s as f32 as f64);
        }
    }

    #[test]
    fn truncates_at_500() {
        let mut env = Acrobot::new(0);
        let mut obs = [0.0_f64; 6];
        env.set_state([0.0; 4]);
        for t in 0..MAX_EPISODE_STEPS {
            // No torque from rest: it hangs still, never terminating.
            let step = env.step(1, &mut obs).unwrap();
            assert_eq!(step.truncated, t + 1 == MAX_EPISODE_STEPS);
        }
        assert_eq!(env.step(1, &mut obs), Err(EnvError::EpisodeOver));
    }

    #[test]
    fn errors_for_bad_calls() {
        let mut env = Acrobot::new(0);
        let mut obs = [0.0_f32; 6];
        assert_eq!(env.step(0, &mut obs), Err(EnvError::EpisodeOver), "step before reset");
        env.reset(None, &mut obs).unwrap();
        assert_eq!(env.step(3, &mut obs), Err(EnvError::InvalidAction { action: 3, count: 3 }));
        assert_eq!(env.step(0, &mut [0.0_f32; 4]), Err(EnvError::ObservationLength { got: 4, expected: 6 }));
        env.set_state([f64::NAN, f64::INFINITY, 1e300, -1e300]);
        let _ = env.step(0, &mut obs);
    }
}
