//! Replays trajectories recorded from gymnasium 1.4.0 (`tests/golden/gen_envs.py` → `envs.json`) through
//! decohere's environments: same start state, same actions, and then per step the same state (within 1e-9
//! of Gymnasium's float64 state — 1e-6 for chaotic Acrobot, whose every single step from a recorded state is
//! held to 1e-12 instead — and within 1e-6 of its float32 observation), reward, `terminated` and
//! `truncated`. For slippery FrozenLake, the transition table must equal Gymnasium's `P` exactly. Pendulum's
//! float actions are replayed from their bit patterns, in f64 or f32 as the recorded action dtype says.

use decohere::envs::{
    Acrobot, ActionSpace, AnyEnv, CartPole, CartPoleVersion, EnvSpec, FrozenLake, LakeMap, Pendulum, Tile, Transition,
};
use decohere_core::{ContinuousEnvironment, EnvError, Environment, Step};
use serde::Deserialize;

/// Tolerance of a free-running replay against Gymnasium's float64 state. decohere's sin/cos/pow are the
/// libm crate's (the same on every platform) and Gymnasium's NumPy calls glibc's, which differ in the last
/// bit now and then; CartPole replays bit-identically all the same and Pendulum within 2e-14.
const STATE_TOLERANCE: f64 = 1e-9;
/// Acrobot is chaotic: last-bit differences of cos grow to 2.0e-9 within a 500-step random-action
/// episode. The free run checks the trajectory is Gymnasium's at this looser bound; the
/// one-step check below holds every step to [`ONE_STEP_TOLERANCE`].
const CHAOTIC_STATE_TOLERANCE: f64 = 1e-6;
/// One step from each recorded state against the next recorded state: the dynamics themselves, without
/// chaos compounding a last bit (serde_json's default float parsing of the decimals costs ≤ 2e-15).
const ONE_STEP_TOLERANCE: f64 = 1e-12;
/// Tolerance against Gymnasium's float32 observation (one f32 ulp near 1 is 1.2e-7).
const OBS_TOLERANCE: f64 = 1e-6;

#[derive(Deserialize)]
struct Golden {
    versions: Versions,
    trajectories: Vec<Trajectories>,
    transition_tables: Vec<TransitionTable>,
}

#[derive(Deserialize)]
struct Versions {
    gymnasium: String,
}

#[derive(Deserialize)]
struct Trajectories {
    env: String,
    max_episode_steps: usize,
    /// The lake's rows (FrozenLake only).
    map: Option<Vec<String>>,
    episodes: Vec<serde_json::Value>,
}

/// A CartPole or Acrobot episode.
#[derive(Deserialize)]
struct ContinuousEpisode {
    description: String,
    start_state_bits: [u64; 4],
    reset_obs: Vec<f64>,
    actions: Vec<usize>,
    states: Vec<[f64; 4]>,
    observations: Vec<Vec<f64>>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
}

/// A Pendulum episode: the torque as passed to Gymnasium (before its clipping), in `action_dtype`
/// ("float64" or "float32", whose arithmetic on the torque NumPy does in that type), and the state `[θ, θ̇]`.
#[derive(Deserialize)]
struct PendulumEpisode {
    description: String,
    action_dtype: String,
    start_state_bits: [u64; 2],
    reset_obs: Vec<f64>,
    actions: Vec<f64>,
    action_bits: Vec<u64>,
    states: Vec<[f64; 2]>,
    observations: Vec<Vec<f64>>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
}

/// A non-slippery FrozenLake episode; positions are `row·cols + col`.
#[derive(Deserialize)]
struct LakeEpisode {
    description: String,
    start_state: usize,
    actions: Vec<usize>,
    states: Vec<usize>,
    observations: Vec<usize>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
}

/// One entry of Gymnasium's `P[s][a]`: `(prob, next_state, reward, terminated)`.
type PEntry = (f64, usize, f64, bool);

#[derive(Deserialize)]
struct TransitionTable {
    env: String,
    map: Vec<String>,
    /// `P[s][a] = [[prob, next, reward, terminated], ...]`.
    #[serde(rename = "P")]
    p: Vec<Vec<Vec<PEntry>>>,
}

fn golden() -> Golden {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/golden/envs.json");
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("reading {path}: {e}"));
    serde_json::from_str(&text).expect("envs.json matches the format gen_envs.py writes")
}

fn trajectories<'a>(golden: &'a Golden, env: &str) -> &'a Trajectories {
    golden.trajectories.iter().find(|t| t.env == env).unwrap_or_else(|| panic!("no {env} trajectories in envs.json"))
}

fn episodes<T: for<'de> Deserialize<'de>>(t: &Trajectories) -> Vec<T> {
    t.episodes.iter().map(|e| serde_json::from_value(e.clone()).expect("episode format")).collect()
}

fn assert_close(got: &[f64], want: &[f64], tolerance: f64, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= tolerance,
            "{what}[{i}]: got {g:e}, Gymnasium {w:e} (diff {:e} > {tolerance:e})",
            (g - w).abs()
        );
    }
}

/// The environment under test, seen through the calls a replay needs.
trait Replayable {
    fn place(&mut self, state: [f64; 4]);
    fn state(&self) -> [f64; 4];
}

impl Replayable for CartPole {
    fn place(&mut self, state: [f64; 4]) {
        self.set_state(state);
    }
    fn state(&self) -> [f64; 4] {
        CartPole::state(self)
    }
}

impl Replayable for Acrobot {
    fn place(&mut self, state: [f64; 4]) {
        self.set_state(state);
    }
    fn state(&self) -> [f64; 4] {
        Acrobot::state(self)
    }
}

/// Replays every episode in f64 and in f32 and returns the largest state deviation seen.
fn replay_continuous<E>(
    make: impl Fn() -> E,
    t: &Trajectories,
    free_run_tolerance: f64,
    observe: impl Fn(&E, &mut [f32]) -> Result<(), EnvError>,
) -> f64
where
    E: Replayable + Environment<f64> + Environment<f32>,
{
    let mut worst: f64 = 0.0;
    for (n, ep) in episodes::<ContinuousEpisode>(t).iter().enumerate() {
        let what = format!("{} episode {n} ({})", t.env, ep.description);
        let steps = ep.actions.len();
        for list in [ep.states.len(), ep.observations.len(), ep.rewards.len()] {
            assert_eq!(list, steps, "{what}: record lengths");
        }
        assert!(steps <= t.max_episode_steps);
        let start = ep.start_state_bits.map(f64::from_bits);

        // f64: the state must follow Gymnasium's float64 state.
        let mut env = make();
        env.place(start);
        let len = Environment::<f64>::observation_len(&env);
        let mut obs64 = vec![0.0_f64; len];
        let mut reset32 = vec![0.0_f32; len];
        observe(&env, &mut reset32).unwrap();
        let reset32: Vec<f64> = reset32.iter().map(|&v| f64::from(v)).collect();
        assert_close(&reset32, &ep.reset_obs, OBS_TOLERANCE, &format!("{what} reset obs"));
        for (i, &action) in ep.actions.iter().enumerate() {
            let step: Step<f64> = env.step(action, &mut obs64).unwrap_or_else(|e| panic!("{what} step {i}: {e:?}"));
            let state = env.state();
            let at = format!("{what} step {i}");
            assert_close(&state, &ep.states[i], free_run_tolerance, &format!("{at} state"));
            for (g, w) in state.iter().zip(&ep.states[i]) {
                worst = worst.max((g - w).abs());
            }
            assert_close(&obs64, &ep.observations[i], OBS_TOLERANCE, &format!("{at} obs (f64)"));
            assert_eq!(step.reward, ep.rewards[i], "{at} reward");
            assert_eq!(step.terminated, ep.terminated[i], "{at} terminated");
            assert_eq!(step.truncated, ep.truncated[i], "{at} truncated");
        }
        assert!(ep.terminated[steps - 1] || ep.truncated[steps - 1]);
        assert_eq!(env.step(0, &mut obs64), Err(EnvError::EpisodeOver), "{what}: after the end");

        // One step from each recorded state.
        for i in 1..steps {
            let mut env = make();
            env.place(ep.states[i - 1]);
            let _: Step<f64> = env.step(ep.actions[i], &mut obs64).unwrap();
            let at = format!("{what} step {i} from the recorded state");
            assert_close(&env.state(), &ep.states[i], ONE_STEP_TOLERANCE, &at);
        }

        // f32: the observation must be Gymnasium's float32 one; the dynamics stay in f64.
        let mut env = make();
        env.place(start);
        let mut obs32 = vec![0.0_f32; len];
        for (i, &action) in ep.actions.iter().enumerate() {
            let step: Step<f32> = env.step(action, &mut obs32).unwrap();
            let got: Vec<f64> = obs32.iter().map(|&v| f64::from(v)).collect();
            let at = format!("{what} step {i}");
            assert_close(&got, &ep.observations[i], OBS_TOLERANCE, &format!("{at} obs (f32)"));
            assert_eq!(f64::from(step.reward), ep.rewards[i], "{at} reward (f32)");
            assert_eq!((step.terminated, step.truncated), (ep.terminated[i], ep.truncated[i]));
        }
    }
    worst
}

#[test]
fn records_come_from_the_pinned_gymnasium() {
    let golden = golden();
    assert_eq!(golden.versions.gymnasium, "1.4.0");
    let mut envs: Vec<&str> = golden.trajectories.iter().map(|t| t.env.as_str()).collect();
    envs.sort_unstable();
    assert_eq!(envs, ["Acrobot-v1", "CartPole-v0", "CartPole-v1", "FrozenLake-v1", "FrozenLake8x8-v1", "Pendulum-v1"]);
}

#[test]
fn cartpole_matches_gymnasium() {
    let golden = golden();
    for (id, version) in [("CartPole-v0", CartPoleVersion::V0), ("CartPole-v1", CartPoleVersion::V1)] {
        let t = trajectories(&golden, id);
        assert_eq!(t.max_episode_steps, version.max_episode_steps());
        let eps = episodes::<ContinuousEpisode>(t);
        assert!(eps.iter().any(|e| e.truncated.last() == Some(&true)), "{id}: the record covers truncation");
        assert!(eps.iter().any(|e| e.terminated.last() == Some(&true)));
        let worst = replay_continuous(|| CartPole::new(version, 0), t, STATE_TOLERANCE, |e, o| e.observe(o));
        eprintln!("{id}: largest state deviation from Gymnasium {worst:e}");
    }
}

#[test]
fn acrobot_matches_gymnasium() {
    let golden = golden();
    let t = trajectories(&golden, "Acrobot-v1");
    assert_eq!(t.max_episode_steps, 500);
    let worst = replay_continuous(|| Acrobot::new(0), t, CHAOTIC_STATE_TOLERANCE, |e, o| e.observe(o));
    eprintln!("Acrobot-v1: largest state deviation from Gymnasium {worst:e}");
}

/// Gymnasium's float64 reward, within 1e-9 relative (or absolute, below 1).
fn assert_reward(got: f64, want: f64, tolerance: f64, what: &str) {
    assert!((got - want).abs() <= tolerance * want.abs().max(1.0), "{what}: got {got:e}, Gymnasium {want:e}");
}

#[test]
fn pendulum_matches_gymnasium() {
    let golden = golden();
    let t = trajectories(&golden, "Pendulum-v1");
    let eps = episodes::<PendulumEpisode>(t);
    assert_eq!(t.max_episode_steps, 200);
    // What the record covers: clipped torques, the speed bound, angles beyond ±π, both action dtypes.
    assert!(eps.iter().any(|e| e.actions.iter().any(|a| a.abs() > 2.0)), "clipping of u");
    assert!(eps.iter().any(|e| e.states.iter().any(|s| s[1].abs() == 8.0)), "clipping of θ̇");
    assert!(eps.iter().any(|e| e.states.iter().any(|s| s[0].abs() > 2.0 * std::f64::consts::PI)), "wrap-around");
    for dtype in ["float64", "float32"] {
        assert!(eps.iter().any(|e| e.action_dtype == dtype), "{dtype} actions");
    }
    let (mut worst, mut f32_steps) = (0.0_f64, 0);
    for (n, ep) in eps.iter().enumerate() {
        let what = format!("Pendulum-v1 episode {n} ({})", ep.description);
        let steps = ep.actions.len();
        for list in [ep.action_bits.len(), ep.states.len(), ep.observations.len(), ep.rewards.len()] {
            assert_eq!(list, steps, "{what}: record lengths");
        }
        assert_eq!(steps, t.max_episode_steps, "{what}: never terminates, truncated at the limit");
        assert!(ep.terminated.iter().all(|&te| !te));
        assert!(ep.truncated[..steps - 1].iter().all(|&tr| !tr) && ep.truncated[steps - 1]);
        let actions: Vec<f64> = ep.action_bits.iter().map(|&b| f64::from_bits(b)).collect();
        assert_close(&actions, &ep.actions, 1e-15 * 3.0, &format!("{what} action bits"));

        let mut env = Pendulum::new(0);
        env.set_state(ep.start_state_bits.map(f64::from_bits));
        let mut reset32 = [0.0_f32; 3];
        env.observe(&mut reset32).unwrap();
        assert_close(&reset32.map(f64::from), &ep.reset_obs, OBS_TOLERANCE, &format!("{what} reset obs"));
        for (i, &action) in actions.iter().enumerate() {
            let at = format!("{what} step {i}");
            // Gymnasium received a float64 or a float32 array; decohere's scalar type plays that dtype.
            let (obs, reward, flags) = match ep.action_dtype.as_str() {
                "float64" => {
                    let mut obs = [0.0_f64; 3];
                    let step = ContinuousEnvironment::<f64>::step(&mut env, &[action], &mut obs)
                        .unwrap_or_else(|e| panic!("{at}: {e:?}"));
                    assert_reward(step.reward, ep.rewards[i], 1e-9, &format!("{at} reward"));
                    (obs, step.reward, (step.terminated, step.truncated))
                }
                "float32" => {
                    let action32 = action as f32;
                    assert_eq!(f64::from(action32), action, "{at}: a float32 action");
                    let mut obs = [0.0_f32; 3];
                    let step = ContinuousEnvironment::<f32>::step(&mut env, &[action32], &mut obs)
                        .unwrap_or_else(|e| panic!("{at}: {e:?}"));
                    // The f32 reward is Gymnasium's float64 one rounded.
                    assert_eq!(step.reward, ep.rewards[i] as f32, "{at} reward (f32)");
                    f32_steps += 1;
                    (obs.map(f64::from), f64::from(step.reward), (step.terminated, step.truncated))
                }
                other => panic!("{what}: unknown action dtype {other:?}"),
            };
            let state = env.state();
            assert_close(&state, &ep.states[i], STATE_TOLERANCE, &format!("{at} state"));
            for (g, w) in state.iter().zip(&ep.states[i]) {
                worst = worst.max((g - w).abs());
            }
            assert_close(&obs, &ep.observations[i], OBS_TOLERANCE, &format!("{at} obs"));
            assert_reward(reward, ep.rewards[i], 1e-6, &format!("{at} reward"));
            assert_eq!(flags, (ep.terminated[i], ep.truncated[i]), "{at} terminated, truncated");
        }
        let over = ContinuousEnvironment::<f64>::step(&mut env, &[0.0], &mut [0.0; 3]);
        assert_eq!(over, Err(EnvError::EpisodeOver), "{what}: after the end");
    }
    assert!(f32_steps >= 200, "the f32 path replays at least one episode");
    eprintln!("Pendulum-v1: largest state deviation from Gymnasium {worst:e}");

    let spec: EnvSpec = "Pendulum-v1".parse().unwrap();
    let env = spec.make(0);
    assert_eq!(env.name(), "Pendulum-v1");
    assert_eq!((env.observation_len(), env.max_episode_steps()), (3, 200));
    assert_eq!(env.action_space(), ActionSpace::Continuous { dim: 1, low: -2.0, high: 2.0 });
}

/// Decodes the binary observation (most significant bit first) back to a position.
fn decode_binary(obs: &[f64]) -> usize {
    obs.iter().fold(0, |acc, &bit| {
        assert!(bit == 0.0 || bit == 1.0, "binary observation holds {bit}");
        2 * acc + bit as usize
    })
}

#[test]
fn frozen_lake_matches_gymnasium() {
    let golden = golden();
    for (id, map) in [("FrozenLake-v1", LakeMap::Map4x4), ("FrozenLake8x8-v1", LakeMap::Map8x8)] {
        let t = trajectories(&golden, id);
        assert_eq!(t.max_episode_steps, map.max_episode_steps());
        assert_eq!(t.map.clone().unwrap_or_default(), map.rows(), "{id}: map");
        let mut outcomes = (false, false, false);
        for (n, ep) in episodes::<LakeEpisode>(t).iter().enumerate() {
            let what = format!("{id} episode {n} ({})", ep.description);
            let mut lake = FrozenLake::new(map, false, 0);
            let mut obs = vec![0.0_f64; lake.observation_len()];
            if ep.start_state == 0 {
                lake.reset(None, &mut obs).unwrap();
            } else {
                lake.set_state(ep.start_state).unwrap();
                lake.observe(&mut obs).unwrap();
            }
            assert_eq!(decode_binary(&obs), ep.start_state, "{what}: start");
            for (i, &action) in ep.actions.iter().enumerate() {
                let step = lake.step(action, &mut obs).unwrap();
                let at = format!("{what} step {i}");
                assert_eq!(lake.position(), ep.states[i], "{at} state");
                assert_eq!(decode_binary(&obs), ep.observations[i], "{at} obs");
                assert_eq!(step.reward, ep.rewards[i], "{at} reward");
                assert_eq!(step.terminated, ep.terminated[i], "{at} terminated");
                assert_eq!(step.truncated, ep.truncated[i], "{at} truncated");
            }
            let end = lake.tile(lake.position());
            outcomes.0 |= end == Some(Tile::Goal);
            outcomes.1 |= end == Some(Tile::Hole);
            outcomes.2 |= ep.truncated.last() == Some(&true);
            assert_eq!(lake.step(0, &mut obs), Err(EnvError::EpisodeOver), "{what}: after the end");
        }
        assert_eq!(outcomes, (true, true, true), "{id}: goal, hole and truncation all covered");
    }
}

#[test]
fn slippery_transition_tables_equal_gymnasium() {
    let golden = golden();
    assert_eq!(golden.transition_tables.len(), 2);
    for table in &golden.transition_tables {
        let spec: EnvSpec = format!("{}:slippery", table.env).parse().unwrap();
        let AnyEnv::FrozenLake(lake) = spec.make(0) else {
            panic!("{} builds a FrozenLake", table.env);
        };
        assert!(lake.is_slippery());
        let rows = lake.map().map(LakeMap::rows).unwrap_or_default();
        assert_eq!(table.map, rows, "{}: map", table.env);
        assert_eq!(table.p.len(), lake.cells());
        for (s, by_action) in table.p.iter().enumerate() {
            assert_eq!(by_action.len(), lake.action_count());
            for (a, entries) in by_action.iter().enumerate() {
                let want: Vec<Transition> = entries
                    .iter()
                    .map(|&(probability, next, reward, terminated)| Transition {
                        probability,
                        next,
                        reward,
                        terminated,
                    })
                    .collect();
                // Exact equality, probabilities included: the same arithmetic as Gymnasium's.
                assert_eq!(lake.transitions(s, a), Some(&want[..]), "{} P[{s}][{a}]", table.env);
            }
        }
    }
}

#[test]
fn specs_build_the_recorded_environments() {
    for (name, obs_len, actions, limit) in [
        ("CartPole-v0", 4, 2, 200),
        ("CartPole-v1", 4, 2, 500),
        ("Acrobot-v1", 6, 3, 500),
        ("FrozenLake-v1", 4, 4, 100),
        ("FrozenLake8x8-v1", 6, 4, 200),
    ] {
        let spec: EnvSpec = name.parse().unwrap();
        let env = spec.make(0);
        assert_eq!(env.name(), name);
        assert_eq!(
            (env.observation_len(), env.action_count(), env.max_episode_steps()),
            (obs_len, actions, limit),
            "{name}"
        );
    }
}
