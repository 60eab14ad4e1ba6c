//! Pendulum-v1: Gymnasium's `PendulumEnv`, the inverted pendulum swing-up with a bounded torque.
//!
//! `step` and `angle_normalize` of `gymnasium/envs/classic_control/pendulum.py` (gymnasium 1.4.0) are
//! transcribed operation for operation, so a trajectory from the same state with the same actions matches
//! Gymnasium's float64 state to rounding. Gravity is `gymnasium.make`'s default `g = 10.0`. The episode never
//! terminates; the `TimeLimit` of 200 steps is built in.
//!
//! Gymnasium does its arithmetic on the torque in the action array's dtype: NumPy 2 keeps `u**2`,
//! `0.001 * u**2` and `3.0 * u` in float32 for a float32 action (Python floats are "weak" scalars), and only
//! the sums with the float64 state widen. This environment does the same in the action's scalar `T`, so an
//! f32 action steps as a float32 array does in Gymnasium and an f64 action as a float64 one. The state, the
//! reward and everything else stay f64 (Gymnasium casts only the observation to float32).
//!
//! The initial state is drawn from θ ~ U(−π, π), θ̇ ~ U(−1, 1) like Gymnasium's (which does not round it to
//! float32), but from the environment's own xoshiro256++ stream, not numpy's PCG64. Gymnasium's `reset`
//! options `x_init` / `y_init` (other start bounds) are not modelled.

use core::f64::consts::PI;

use decohere_core::learn::state::{self, StateVisitor};
use decohere_core::{ContinuousEnvironment, EnvError, Real, Step};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

use super::{check_obs_len, uniform, SolvedCriterion};
use super::{ActionSpace, AnyEnv, EnvKind, ParseEnvError};

/// Bound of the angular velocity (rad/s), Gymnasium's `max_speed`.
pub const MAX_SPEED: f64 = 8.0;
/// Bound of the torque (N·m), Gymnasium's `max_torque`; actions outside `[−2, 2]` are clipped.
pub const MAX_TORQUE: f64 = 2.0;
/// Integration time step (s).
pub const DT: f64 = 0.05;
/// Gravitational acceleration (m/s²), `gymnasium.make`'s default `g`.
pub const GRAVITY: f64 = 10.0;
/// Mass of the pendulum (kg).
pub const MASS: f64 = 1.0;
/// Length of the pendulum (m).
pub const LENGTH: f64 = 1.0;
/// Bound of the uniform distribution the start angle is drawn from (Gymnasium's `DEFAULT_X`).
pub const RESET_ANGLE_BOUND: f64 = PI;
/// Bound of the uniform distribution the start angular velocity is drawn from (Gymnasium's `DEFAULT_Y`).
pub const RESET_SPEED_BOUND: f64 = 1.0;
/// Gymnasium's registered time limit.
pub const MAX_EPISODE_STEPS: usize = 200;
/// Our reward threshold: Gymnasium registers none for Pendulum-v1. A mean return of −200 over 100 episodes
/// takes a policy that swings up and then balances from most starts (a swing-up costs about −100 to −250
/// depending on the start, balancing from near the top costs almost nothing).
pub const REWARD_THRESHOLD: f64 = -200.0;

/// The inverted pendulum: swing up from a random start and balance upright with a torque in `[−2, 2]`.
/// Observation `[cos θ, sin θ, θ̇]` with θ = 0 upright; reward `−(θ² + 0.1·θ̇² + 0.001·u²)` with θ normalised
/// to `[−π, π)`; never terminates, truncated after 200 steps.
#[derive(Clone, Debug)]
pub struct Pendulum {
    /// `[θ, θ̇]`, Gymnasium's `env.unwrapped.state`. θ is never wrapped (only the cost normalises it).
    state: [f64; 2],
    steps: usize,
    /// True before the first reset and after truncation, so `step` refuses to run.
    over: bool,
    rng: Xoshiro256PlusPlus,
}

impl Pendulum {
    /// Walks the state a resumed run needs (physics state, step count, episode flag, random stream).
    pub fn visit_state(&mut self, v: &mut dyn StateVisitor) -> decohere_core::Result<()> {
        state::reals(v, &mut self.state);
        state::count(v, &mut self.steps, usize::MAX)?;
        state::flag(v, &mut self.over);
        state::rng(v, &mut self.rng);
        Ok(())
    }

    /// Number of observation components.
    pub const OBSERVATION_LEN: usize = 3;
    /// Number of action dimensions (the torque).
    pub const ACTION_DIM: usize = 1;

    /// A new environment whose reset stream is seeded with `seed`. Call `reset` (or
    /// [`set_state`](Self::set_state)) before the first `step`.
    pub fn new(seed: u64) -> Self {
        Pendulum { state: [0.0; 2], steps: 0, over: true, rng: Xoshiro256PlusPlus::seed_from_u64(seed) }
    }

    /// Gymnasium's id.
    pub fn name(&self) -> &'static str {
        "Pendulum-v1"
    }

    /// Length of the observation vector (3).
    pub fn observation_len(&self) -> usize {
        Self::OBSERVATION_LEN
    }

    /// The action space, `Box(−2, 2, (1,))`.
    pub fn action_space(&self) -> ActionSpace {
        ActionSpace::Continuous { dim: Self::ACTION_DIM, low: -MAX_TORQUE, high: MAX_TORQUE }
    }

    /// Steps after which the episode is truncated (200).
    pub fn max_episode_steps(&self) -> usize {
        MAX_EPISODE_STEPS
    }

    /// Our reward threshold (−200; Gymnasium registers none, see [`REWARD_THRESHOLD`]).
    pub fn reward_threshold(&self) -> f64 {
        REWARD_THRESHOLD
    }

    /// When the task counts as solved.
    pub fn solved_criterion(&self) -> SolvedCriterion {
        SolvedCriterion::over_100(REWARD_THRESHOLD)
    }

    /// The state `[θ, θ̇]`.
    pub fn state(&self) -> [f64; 2] {
        self.state
    }

    /// Steps taken in the current episode.
    pub fn elapsed_steps(&self) -> usize {
        self.steps
    }

    /// Starts a new episode from `state` instead of a random one (to replay a recorded trajectory).
    /// The state is taken as given, without normalising or bounding, as assigning `env.unwrapped.state` does.
    pub fn set_state(&mut self, state: [f64; 2]) {
        self.state = state;
        self.steps = 0;
        self.over = false;
    }

    /// Writes the current observation. Fails only on a buffer of the wrong length.
    pub fn observe<T: Real>(&self, obs: &mut [T]) -> Result<(), EnvError> {
        check_obs_len(obs.len(), Self::OBSERVATION_LEN)?;
        let [theta, theta_dot] = self.state;
        for (o, v) in obs.iter_mut().zip([Real::cos(theta), Real::sin(theta), theta_dot]) {
            *o = T::of(v);
        }
        Ok(())
    }
}

/// Gymnasium's `angle_normalize`: `((x + π) % (2π)) − π` with NumPy's floored `%`. For a positive divisor
/// that is `fmod` plus the divisor when the remainder is negative, which is exactly `rem_euclid` (a zero
/// remainder's sign differs, `−0` here and `+0` in NumPy, but `±0 − π` is `−π` either way).
fn angle_normalize(x: f64) -> f64 {
    (x + PI).rem_euclid(2.0 * PI) - PI
}

/// `x**2` through `pow` (`powf` for f32, both the libm crate's through `Real`), as NumPy's float64 and
/// float32 scalar `**` compute it; the hidden exponent keeps the optimiser from rewriting the call into
/// `x * x`, which differs in the last bit now and then (see `acrobot.rs`).
fn square_as_numpy<T: Real>(x: T) -> T {
    x.powf(core::hint::black_box(T::of(2.0)))
}

/// NumPy's `clip(x, low, high)` = `minimum(maximum(x, low), high)`, NaN passing through.
fn clip(x: f64, low: f64, high: f64) -> f64 {
    x.clamp(low, high)
}

impl<T: Real> ContinuousEnvironment<T> for Pendulum {
    fn observation_len(&self) -> usize {
        Self::OBSERVATION_LEN
    }

    fn action_dim(&self) -> usize {
        Self::ACTION_DIM
    }

    fn action_bounds(&self) -> (f64, f64) {
        (-MAX_TORQUE, MAX_TORQUE)
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [T]) -> Result<(), EnvError> {
        check_obs_len(obs.len(), Self::OBSERVATION_LEN)?;
        if let Some(seed) = seed {
            self.rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        }
        // `np_random.uniform(low=-high, high=high)` with high = [π, 1]: θ first, then θ̇; kept float64.
        let theta = uniform(&mut self.rng, -RESET_ANGLE_BOUND, RESET_ANGLE_BOUND);
        let theta_dot = uniform(&mut self.rng, -RESET_SPEED_BOUND, RESET_SPEED_BOUND);
        self.set_state([theta, theta_dot]);
        self.observe(obs)
    }

    fn step(&mut self, action: &[T], obs: &mut [T]) -> Result<Step<T>, EnvError> {
        check_obs_len(obs.len(), Self::OBSERVATION_LEN)?;
        if action.len() != Self::ACTION_DIM {
            return Err(EnvError::ActionLength { got: action.len(), expected: Self::ACTION_DIM });
        }
        if !action[0].is_finite() {
            return Err(EnvError::NonFiniteAction);
        }
        if self.over {
            return Err(EnvError::EpisodeOver);
        }
        let [th, thdot] = self.state;
        let (g, m, l, dt) = (GRAVITY, MASS, LENGTH, DT);

        // `u = np.clip(u, -max_torque, max_torque)[0]`, in the action's type (±2 are exact in f32).
        let u = action[0].max(T::of(-MAX_TORQUE)).min(T::of(MAX_TORQUE));
        // The torque's terms in the action's type, as NumPy computes them for a float32 or float64 action.
        let torque_cost = (T::of(0.001) * square_as_numpy(u)).as_f64();
        // `3.0 / (m * l**2)` is a Python float (3.0 exactly); the product with `u` stays in u's type.
        let torque_accel = (T::of(3.0 / (m * (l * l))) * u).as_f64();

        let costs = square_as_numpy(angle_normalize(th)) + 0.1 * square_as_numpy(thdot) + torque_cost;
        let newthdot = thdot + (3.0 * g / (2.0 * l) * Real::sin(th) + torque_accel) * dt;
        let newthdot = clip(newthdot, -MAX_SPEED, MAX_SPEED);
        let newth = th + newthdot * dt;
        self.state = [newth, newthdot];

        self.steps += 1;
        // Pendulum never terminates; TimeLimit truncates on the step that reaches the limit.
        let truncated = self.steps >= MAX_EPISODE_STEPS;
        self.over = truncated;
        self.observe(obs)?;
        Ok(Step { reward: T::of(-costs), terminated: false, truncated })
    }
}

/// The registry's description of Pendulum-v1 (it has no options).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PendulumSpec;

impl core::fmt::Display for PendulumSpec {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("Pendulum-v1")
    }
}

impl EnvKind for PendulumSpec {
    fn name_patterns() -> &'static [&'static str] {
        &["Pendulum-v1"]
    }
    fn default_names() -> Vec<String> {
        vec!["Pendulum-v1".into()]
    }
    fn parse(name: &str, base: &str, options: &[&str]) -> Option<Result<Self, ParseEnvError>> {
        (base == "Pendulum-v1").then(|| super::kind::parse_options(name, options, false, false).map(|_| PendulumSpec))
    }
    fn make(&self, seed: u64) -> AnyEnv {
        AnyEnv::from(Pendulum::new(seed))
    }
    fn observation_len(&self) -> usize {
        Pendulum::OBSERVATION_LEN
    }
    fn observation_bounds(&self) -> Vec<(f64, f64)> {
        vec![(-1.0, 1.0), (-1.0, 1.0), (-MAX_SPEED, MAX_SPEED)]
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Continuous { dim: Pendulum::ACTION_DIM, low: -MAX_TORQUE, high: MAX_TORQUE }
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
    use crate::envs::EnvSpec;

    fn step64(env: &mut Pendulum, u: f64) -> (Step<f64>, [f64; 3]) {
        let mut obs = [0.0_f64; 3];
        let step = ContinuousEnvironment::<f64>::step(env, &[u], &mut obs).unwrap();
        (step, obs)
    }

    #[test]
    fn angle_normalize_is_floored_like_numpy() {
        // Gymnasium's `angle_normalize` on these float64 inputs (NumPy 2.4.6), exactly.
        for (x, numpy) in [
            (0.0, 0.0),
            (0.5, 0.5),
            (PI, -PI),
            (-3.641592653589793, 2.641592653589793),
            (9.67477796076938, -2.891592653589793),
            (-60.0, 2.831853071795866),
            (58.7070628, 2.1583950353837302),
            (-1e-300, 0.0),
            (1e6, -0.3575641670518799),
        ] {
            assert_eq!(angle_normalize(x), numpy, "angle_normalize({x})");
        }
        for x in [-100.0, -7.0, -PI, -1e-300, 1e-300, 2.0, 7.0, 1e6] {
            let y = angle_normalize(x);
            assert!((-PI..PI).contains(&y), "{x} → {y}");
        }
    }

    #[test]
    fn upright_at_rest_without_torque_costs_nothing() {
        let mut env = Pendulum::new(0);
        env.set_state([0.0, 0.0]);
        let (step, obs) = step64(&mut env, 0.0);
        // −0.0: Gymnasium returns `-costs` with costs = +0.0 here too.
        assert_eq!(step.reward, 0.0);
        assert!(step.reward.is_sign_negative());
        assert_eq!(env.state(), [0.0, 0.0]);
        assert_eq!(obs, [1.0, 0.0, 0.0]);
        assert!(!step.terminated && !step.truncated);
    }

    #[test]
    fn hanging_down_costs_pi_squared() {
        let mut env = Pendulum::new(0);
        env.set_state([PI, 0.0]);
        let (step, _) = step64(&mut env, 0.0);
        assert!((step.reward + PI * PI).abs() <= 1e-15 * PI * PI, "{}", step.reward);
    }

    #[test]
    fn torque_is_clipped_to_two() {
        for (big, max) in [(5.0, 2.0), (-5.0, -2.0), (2.0000001, 2.0)] {
            let mut a = Pendulum::new(0);
            let mut b = Pendulum::new(0);
            a.set_state([0.3, -0.7]);
            b.set_state([0.3, -0.7]);
            assert_eq!(step64(&mut a, big), step64(&mut b, max));
            assert_eq!(a.state(), b.state());
        }
        // In f32 too.
        let mut a = Pendulum::new(0);
        let mut b = Pendulum::new(0);
        a.set_state([0.3, -0.7]);
        b.set_state([0.3, -0.7]);
        let (mut oa, mut ob) = ([0.0_f32; 3], [0.0_f32; 3]);
        let sa = ContinuousEnvironment::<f32>::step(&mut a, &[5.0], &mut oa).unwrap();
        let sb = ContinuousEnvironment::<f32>::step(&mut b, &[2.0], &mut ob).unwrap();
        assert_eq!((sa, oa, a.state()), (sb, ob, b.state()));
    }

    #[test]
    fn speed_is_bounded_by_eight() {
        let mut env = Pendulum::new(0);
        env.set_state([1.0, 7.9]);
        step64(&mut env, 2.0);
        assert_eq!(env.state()[1], MAX_SPEED);
        assert_eq!(env.state()[0], 1.0 + MAX_SPEED * DT);
        env.set_state([-1.0, -7.9]);
        step64(&mut env, -2.0);
        assert_eq!(env.state()[1], -MAX_SPEED);
    }

    #[test]
    fn f32_torque_arithmetic_is_float32_like_numpy() {
        // 0.1 is not an f32: NumPy's float32 step computes 0.001·u² and 3·u in float32.
        let u = 0.1_f32;
        let mut env = Pendulum::new(0);
        env.set_state([0.2, 0.3]);
        let mut obs = [0.0_f32; 3];
        let step = ContinuousEnvironment::<f32>::step(&mut env, &[u], &mut obs).unwrap();
        let torque_cost = f64::from(0.001_f32 * square_as_numpy(u));
        let costs = square_as_numpy(angle_normalize(0.2)) + 0.1 * square_as_numpy(0.3_f64) + torque_cost;
        assert_eq!(step.reward, -costs as f32);
        let newthdot = 0.3 + (15.0 * Real::sin(0.2_f64) + f64::from(3.0_f32 * u)) * DT;
        assert_eq!(env.state(), [0.2 + newthdot * DT, newthdot]);
    }

    #[test]
    fn truncates_at_200() {
        let mut env = Pendulum::new(0);
        let mut obs = [0.0_f64; 3];
        ContinuousEnvironment::<f64>::reset(&mut env, Some(1), &mut obs).unwrap();
        for t in 0..MAX_EPISODE_STEPS {
            let step = ContinuousEnvironment::<f64>::step(&mut env, &[1.0], &mut obs).unwrap();
            assert!(!step.terminated);
            assert_eq!(step.truncated, t + 1 == MAX_EPISODE_STEPS);
            assert_eq!(env.elapsed_steps(), t + 1);
        }
        assert_eq!(ContinuousEnvironment::<f64>::step(&mut env, &[1.0], &mut obs), Err(EnvError::EpisodeOver));
        ContinuousEnvironment::<f64>::reset(&mut env, None, &mut obs).unwrap();
        assert_eq!(env.elapsed_steps(), 0);
        assert!(ContinuousEnvironment::<f64>::step(&mut env, &[1.0], &mut obs).is_ok());
    }

    #[test]
    fn reset_is_reproducible_and_in_bounds() {
        let mut a = Pendulum::new(3);
        let mut b = Pendulum::new(99);
        let (mut oa, mut ob) = ([0.0_f64; 3], [0.0_f64; 3]);
        ContinuousEnvironment::<f64>::reset(&mut a, Some(11), &mut oa).unwrap();
        ContinuousEnvironment::<f64>::reset(&mut b, Some(11), &mut ob).unwrap();
        assert_eq!(a.state(), b.state());
        assert_eq!(oa, ob);
        let first = a.state();
        ContinuousEnvironment::<f64>::reset(&mut a, None, &mut oa).unwrap();
        assert_ne!(a.state(), first, "None continues the stream");
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for _ in 0..10_000 {
            ContinuousEnvironment::<f64>::reset(&mut a, None, &mut oa).unwrap();
            let [theta, theta_dot] = a.state();
            assert!((-PI..PI).contains(&theta) && (-1.0..1.0).contains(&theta_dot));
            assert_eq!(oa, [Real::cos(theta), Real::sin(theta), theta_dot]);
            for i in 0..2 {
                lo[i] = lo[i].min(a.state()[i]);
                hi[i] = hi[i].max(a.state()[i]);
            }
        }
        // The whole range is used (not, say, Acrobot's ±0.1).
        assert!(lo[0] < -3.0 && hi[0] > 3.0 && lo[1] < -0.99 && hi[1] > 0.99, "{lo:?} {hi:?}");
    }

    #[test]
    fn f32_and_f64_observations_agree() {
        let mut a = Pendulum::new(5);
        let mut b = Pendulum::new(5);
        let mut o32 = [0.0_f32; 3];
        let mut o64 = [0.0_f64; 3];
        ContinuousEnvironment::<f32>::reset(&mut a, Some(5), &mut o32).unwrap();
        ContinuousEnvironment::<f64>::reset(&mut b, Some(5), &mut o64).unwrap();
        assert_eq!(o32, o64.map(|v| v as f32));
        // Torques whose 3·u is exact in f32 give the same dynamics in both scalar types.
        for u in [0.5, -2.0, 1.5, 2.0, 0.0, -0.25] {
            let s32 = ContinuousEnvironment::<f32>::step(&mut a, &[u as f32], &mut o32).unwrap();
            let s64 = ContinuousEnvironment::<f64>::step(&mut b, &[u], &mut o64).unwrap();
            assert_eq!(a.state(), b.state());
            assert_eq!(o32, o64.map(|v| v as f32));
            assert!((f64::from(s32.reward) - s64.reward).abs() <= 1e-6 * s64.reward.abs().max(1.0));
        }
    }

    #[test]
    fn errors_for_bad_calls() {
        let mut env = Pendulum::new(0);
        let mut obs = [0.0_f32; 3];
        let step = |env: &mut Pendulum, a: &[f32], obs: &mut [f32]| ContinuousEnvironment::<f32>::step(env, a, obs);
        assert_eq!(step(&mut env, &[0.0], &mut obs), Err(EnvError::EpisodeOver), "step before reset");
        assert_eq!(
            ContinuousEnvironment::<f32>::reset(&mut env, None, &mut [0.0; 2]),
            Err(EnvError::ObservationLength { got: 2, expected: 3 })
        );
        ContinuousEnvironment::<f32>::reset(&mut env, None, &mut obs).unwrap();
        let start = env.state();
        assert_eq!(step(&mut env, &[], &mut obs), Err(EnvError::ActionLength { got: 0, expected: 1 }));
        assert_eq!(step(&mut env, &[0.0, 0.0], &mut obs), Err(EnvError::ActionLength { got: 2, expected: 1 }));
        assert_eq!(step(&mut env, &[0.0], &mut [0.0; 4]), Err(EnvError::ObservationLength { got: 4, expected: 3 }));
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            assert_eq!(step(&mut env, &[bad], &mut obs), Err(EnvError::NonFiniteAction), "{bad}");
        }
        assert_eq!((env.state(), env.elapsed_steps()), (start, 0), "refusals leave the state alone");
        assert!(step(&mut env, &[0.0], &mut obs).is_ok());
        // A non-finite state (only reachable through set_state) does not panic.
        env.set_state([f64::NAN, f64::INFINITY]);
        let _ = step(&mut env, &[0.0], &mut obs);
        env.set_state([1e300, -1e300]);
        let _ = step(&mut env, &[0.0], &mut obs);
    }

    #[test]
    fn spec_round_trips_its_name() {
        assert_eq!(PendulumSpec.to_string(), "Pendulum-v1");
        assert_eq!(PendulumSpec::parse("Pendulum-v1", "Pendulum-v1", &[]), Some(Ok(PendulumSpec)));
        assert_eq!(PendulumSpec::parse("Acrobot-v1", "Acrobot-v1", &[]), None);
        assert_eq!(
            PendulumSpec::parse("Pendulum-v1:x", "Pendulum-v1", &["x"]),
            Some(Err(ParseEnvError::BadOption { name: "Pendulum-v1:x".into(), option: "x".into() }))
        );
        let spec: EnvSpec = "Pendulum-v1".parse().unwrap();
        assert_eq!(spec, EnvSpec::Pendulum(PendulumSpec));
        assert_eq!(spec.to_string(), "Pendulum-v1");
        assert_eq!(
            "Pendulum-v1:x".parse::<EnvSpec>(),
            Err(ParseEnvError::BadOption { name: "Pendulum-v1:x".into(), option: "x".into() })
        );
        assert_eq!(spec.action_space(), ActionSpace::Continuous { dim: 1, low: -2.0, high: 2.0 });
        assert_eq!(spec.reward_threshold(), REWARD_THRESHOLD);
        assert_eq!(spec.solve_threshold(), REWARD_THRESHOLD);
        assert_eq!(spec.success_threshold(), REWARD_THRESHOLD);
        let env = spec.make(1);
        assert_eq!(env.name(), "Pendulum-v1");
        assert_eq!((env.observation_len(), env.max_episode_steps()), (3, 200));
        assert_eq!(env.action_space(), PendulumSpec.action_space());
        assert_eq!(Pendulum::new(0).action_space(), PendulumSpec.action_space());
    }
}
