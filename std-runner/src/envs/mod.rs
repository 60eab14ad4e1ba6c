//! Gymnasium-compatible environments: CartPole-v0/v1, FrozenLake-v1 (4×4 and 8×8), the seed-003 GridWorld
//! and Acrobot-v1, each implementing [`Environment<T>`] (discrete actions) for every [`Real`] `T`, and
//! Pendulum-v1, implementing [`ContinuousEnvironment<T>`](decohere_core::ContinuousEnvironment). [`AnyEnv`]
//! holds any of them and steps an [`Action`] of either kind.
//!
//! Dynamics, constants, rewards, termination and `TimeLimit` truncation follow gymnasium 1.4.0 and are
//! checked against trajectories recorded from it (`tests/golden/gen_envs.py`). Internal state is f64 whatever
//! the observation scalar. What differs, by necessity or choice, is documented per environment: random
//! starts and slips come from each environment's own xoshiro256++ stream (numpy's PCG64 is not reproduced),
//! FrozenLake is not slippery unless asked, and its observation is a vector encoding of the position.
//!
//! An environment is named as in Gymnasium and built from an [`EnvSpec`]:
//! ```
//! use decohere::envs::EnvSpec;
//! use decohere_core::Environment;
//!
//! let spec: EnvSpec = "FrozenLake-v1:slippery".parse().unwrap();
//! let mut env = spec.make(7);
//! let mut obs = vec![0.0_f32; env.observation_len()];
//! env.reset(None, &mut obs).unwrap();
//! let step = env.step(2, &mut obs).unwrap();
//! assert!(!step.truncated);
//! ```
#![deny(missing_docs)]

pub mod acrobot;
mod action;
pub mod cartpole;
pub mod frozen_lake;
pub mod gridworld;
mod kind;
mod parse_error;
pub mod pendulum;
mod registry;
mod solved;

use core::fmt;
use core::str::FromStr;

use decohere_core::EnvError;
use rand_core::Rng;

pub use acrobot::{Acrobot, AcrobotSpec};
pub use action::{Action, ActionKindError, ActionSpace};
pub use cartpole::{CartPole, CartPoleSpec, CartPoleVersion};
pub use frozen_lake::{Encoding, FrozenLake, FrozenLakeSpec, LakeMap, MapError, Tile, Transition};
pub use gridworld::{GridSize, GridSizeError, GridWorld, GridWorldSpec};
pub use kind::{encoding_suffix, parse_options, EnvKind, EnvOptions};
pub use parse_error::ParseEnvError;
pub use pendulum::{Pendulum, PendulumSpec};
pub use registry::{AnyEnv, EnvSpec};
pub use solved::SolvedCriterion;

impl EnvSpec {
    /// Builds the environment; `seed` seeds its random stream (reset states, slips).
    pub fn make(&self, seed: u64) -> AnyEnv {
        self.kind().make(seed)
    }

    /// Length of the observation vector of the environment [`make`](Self::make) builds.
    pub fn observation_len(&self) -> usize {
        self.kind().observation_len()
    }

    /// `(low, high)` of each observation component (Gymnasium's `observation_space`).
    pub fn observation_bounds(&self) -> Vec<(f64, f64)> {
        self.kind().observation_bounds()
    }

    /// What the environment's `step` takes.
    pub fn action_space(&self) -> ActionSpace {
        self.kind().action_space()
    }

    /// Steps after which an episode is truncated.
    pub fn max_episode_steps(&self) -> usize {
        self.kind().max_episode_steps()
    }

    /// The registry's reward threshold.
    pub fn reward_threshold(&self) -> f64 {
        self.kind().reward_threshold()
    }

    /// When the task counts as solved in Gymnasium's sense.
    pub fn solved_criterion(&self) -> SolvedCriterion {
        SolvedCriterion::over_100(self.reward_threshold())
    }

    /// The mean greedy return at which a run counts the task as solved (see [`EnvKind::solve_threshold`]).
    pub fn solve_threshold(&self) -> f64 {
        self.kind().solve_threshold()
    }

    /// The return one episode must reach to count as a success (see [`EnvKind::success_threshold`]).
    pub fn success_threshold(&self) -> f64 {
        self.kind().success_threshold()
    }
}

impl fmt::Display for EnvSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self.kind(), f)
    }
}

impl FromStr for EnvSpec {
    type Err = ParseEnvError;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        let mut parts = name.split(':');
        let base = parts.next().unwrap_or_default();
        let options: Vec<&str> = parts.collect();
        EnvSpec::parse_registered(name, base, &options)
            .unwrap_or_else(|| Err(ParseEnvError::UnknownName { name: name.into() }))
    }
}

impl TryFrom<String> for EnvSpec {
    type Error = ParseEnvError;

    fn try_from(name: String) -> Result<Self, Self::Error> {
        name.parse()
    }
}

impl From<EnvSpec> for String {
    fn from(spec: EnvSpec) -> String {
        spec.to_string()
    }
}

/// `EnvError::ObservationLength` unless the caller's buffer has the environment's length.
fn check_obs_len(got: usize, expected: usize) -> Result<(), EnvError> {
    if got == expected {
        Ok(())
    } else {
        Err(EnvError::ObservationLength { got, expected })
    }
}

/// `EnvError::InvalidAction` unless `action < count`.
fn check_action(action: usize, count: usize) -> Result<(), EnvError> {
    if action < count {
        Ok(())
    } else {
        Err(EnvError::InvalidAction { action, count })
    }
}

/// A uniform draw from [0, 1) with 53 random bits, the construction numpy's `random()` uses.
fn unit_interval(rng: &mut impl Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A uniform draw from [low, high), as numpy's `uniform`: `low + (high − low)·u`.
fn uniform(rng: &mut impl Rng, low: f64, high: f64) -> f64 {
    low + (high - low) * unit_interval(rng)
}

#[cfg(test)]
mod tests {
    use super::*;
    use decohere_core::Environment;

    #[test]
    fn every_name_round_trips() {
        let mut names = EnvSpec::all_names();
        names.extend(
            [
                "FrozenLake-v1:slippery",
                "FrozenLake8x8-v1:slippery:onehot",
                "FrozenLake-v1:onehot",
                "GridWorld-16x16:onehot",
            ]
            .map(String::from),
        );
        assert_eq!(EnvSpec::all_names().len(), 4 + 14 + 1 + 1);
        for name in names {
            let spec: EnvSpec = name.parse().unwrap();
            assert_eq!(spec.to_string(), name);
            let json = serde_json::to_string(&spec).unwrap();
            assert_eq!(json, format!("{name:?}"));
            assert_eq!(serde_json::from_str::<EnvSpec>(&json).unwrap(), spec);
            let env = spec.make(1);
            assert_eq!(env.name(), name);
            assert_eq!(env.observation_len(), spec.observation_len());
            assert_eq!(env.action_space(), spec.action_space());
            assert_eq!(env.max_episode_steps(), spec.max_episode_steps());
            assert_eq!(env.reward_threshold(), spec.reward_threshold());
            assert_eq!(env.solved_criterion(), spec.solved_criterion());
        }
    }

    /// Every observation an environment writes, on resets and over episodes of varied actions, lies within
    /// its declared `observation_bounds` (what Gymnasium's `check_env` demands of the Python package's spaces).
    #[test]
    fn observations_stay_within_the_declared_bounds() {
        let mut names = EnvSpec::all_names();
        names.extend(["FrozenLake8x8-v1:slippery:onehot".to_string(), "GridWorld-6x6:onehot".to_string()]);
        for name in names {
            let spec: EnvSpec = name.parse().unwrap();
            let bounds = spec.observation_bounds();
            assert_eq!(bounds.len(), spec.observation_len(), "{name}");
            assert!(bounds.iter().all(|(lo, hi)| lo < hi), "{name}: {bounds:?}");
            let mut env = spec.make(7);
            let mut obs = vec![0.0_f64; spec.observation_len()];
            let inside = |obs: &[f64], when: &str| {
                for (i, (&x, &(lo, hi))) in obs.iter().zip(&bounds).enumerate() {
                    assert!(lo <= x && x <= hi, "{name} {when}: component {i} = {x} outside [{lo}, {hi}]");
                }
            };
            for episode in 0..5_usize {
                Environment::<f64>::reset(&mut env, None, &mut obs).unwrap();
                inside(&obs, "reset");
                for t in 0..spec.max_episode_steps() {
                    let action = match spec.action_space() {
                        ActionSpace::Discrete(n) => Action::Discrete((t * 7 + episode * 3) % n),
                        ActionSpace::Continuous { low, high, .. } => {
                            Action::Continuous(vec![if (t / 10) % 2 == 0 { low } else { high }])
                        }
                    };
                    let step = env.step_action(&action, &mut obs).unwrap().unwrap();
                    inside(&obs, "step");
                    if step.terminated || step.truncated {
                        break;
                    }
                }
            }
        }
    }

    #[test]
    fn parses_the_registered_ids() {
        assert_eq!(
            "CartPole-v0".parse(),
            Ok(EnvSpec::CartPole(CartPoleSpec { version: CartPoleVersion::V0, centre_reward: false }))
        );
        assert_eq!(
            "FrozenLake-v1:slippery".parse(),
            Ok(EnvSpec::FrozenLake(FrozenLakeSpec {
                map: LakeMap::Map4x4,
                slippery: true,
                encoding: Encoding::Binary
            }))
        );
        assert_eq!(
            "GridWorld-5x5".parse(),
            Ok(EnvSpec::GridWorld(GridWorldSpec { size: GridSize::new(5).unwrap(), encoding: Encoding::Binary }))
        );
        assert_eq!("Acrobot-v1".parse(), Ok(EnvSpec::Acrobot(AcrobotSpec)));
        // An explicit default encoding parses and prints canonically.
        let spec: EnvSpec = "GridWorld-4x4:binary".parse().unwrap();
        assert_eq!(spec.to_string(), "GridWorld-4x4");
    }

    #[test]
    fn unknown_names_are_refused_with_the_allowed_list() {
        for bad in [
            "",
            "cartpole-v1",
            "CartPole-v2",
            "MountainCar-v0",
            "GridWorld-5x6",
            "GridWorld-5",
            "GridWorld-+5x+5",
            "GridWorld-x",
        ] {
            let err = bad.parse::<EnvSpec>().unwrap_err();
            assert_eq!(err, ParseEnvError::UnknownName { name: bad.into() });
            let text = err.to_string();
            assert!(text.contains(&format!("{bad:?}")), "{text}");
            for pattern in EnvSpec::name_patterns() {
                assert!(text.contains(pattern), "{text}");
            }
        }
        let text = "MountainCar-v0".parse::<EnvSpec>().unwrap_err().to_string();
        assert!(text.starts_with("unknown environment \"MountainCar-v0\"; expected one of: CartPole-v0"));
    }

    #[test]
    fn bad_options_and_sizes_are_refused() {
        for (bad, option) in [
            ("CartPole-v1:slippery", "slippery"),
            ("GridWorld-5x5:slippery", "slippery"),
            ("FrozenLake-v1:icy", "icy"),
            ("FrozenLake-v1:onehot:binary", "binary"),
            ("Acrobot-v1:", ""),
        ] {
            assert_eq!(
                bad.parse::<EnvSpec>(),
                Err(ParseEnvError::BadOption { name: bad.into(), option: option.into() })
            );
        }
        let err = "GridWorld-17x17".parse::<EnvSpec>().unwrap_err();
        assert_eq!(err.to_string(), "environment \"GridWorld-17x17\": grid world size 17 is outside 3..=16");
        assert!(std::error::Error::source(&err).is_some());
        assert!(serde_json::from_str::<EnvSpec>("\"GridWorld-2x2\"").is_err());
    }

    #[test]
    fn solved_criterion_averages_the_last_window() {
        let criterion = SolvedCriterion::over_100(200.0);
        let mut returns = vec![0.0; 50];
        assert!(!criterion.is_solved(&returns));
        returns.extend(std::iter::repeat_n(200.0, 99));
        assert!(!criterion.is_solved(&returns), "the window still holds a 0");
        returns.push(200.0);
        assert!(criterion.is_solved(&returns));
        assert_eq!(SolvedCriterion::over_100(195.0).to_string(), "mean return ≥ 195 over 100 consecutive episodes");
    }

    #[test]
    fn any_env_runs_every_spec_in_f32_and_f64() {
        for name in EnvSpec::all_names() {
            let spec: EnvSpec = name.parse().unwrap();
            let mut env = spec.make(3);
            let mut obs32 = vec![0.0_f32; env.observation_len()];
            let mut obs64 = vec![0.0_f64; env.observation_len()];
            env.reset(Some(3), &mut obs32).unwrap();
            env.reset(Some(3), &mut obs64).unwrap();
            for (a, b) in obs32.iter().zip(&obs64) {
                assert_eq!(*a, *b as f32);
            }
            let mut steps = 0;
            let action = |steps: usize| match spec.action_space() {
                ActionSpace::Discrete(n) => Action::Discrete(steps % n),
                ActionSpace::Continuous { dim, low, high } => Action::Continuous(vec![[low, high][steps % 2]; dim]),
            };
            loop {
                let step = env.step_action(&action(steps), &mut obs64).unwrap().unwrap();
                steps += 1;
                if step.terminated || step.truncated {
                    break;
                }
            }
            assert!(steps <= spec.max_episode_steps());
            assert_eq!(env.step_action(&action(0), &mut obs64).unwrap(), Err(EnvError::EpisodeOver));
            // The other kind of action is refused before the environment sees it.
            let other = match spec.action_space() {
                ActionSpace::Discrete(_) => Action::Continuous(vec![0.0]),
                ActionSpace::Continuous { .. } => Action::Discrete(0),
            };
            let err = env.step_action(&other, &mut obs64).unwrap_err();
            assert_eq!(err.space, spec.action_space());
            assert!(err.to_string().starts_with(&format!("{name} has action space ")), "{err}");
        }
    }

    #[test]
    fn unit_interval_stays_in_range() {
        let mut rng = <rand_xoshiro::Xoshiro256PlusPlus as rand_core::SeedableRng>::seed_from_u64(0);
        for _ in 0..10_000 {
            let u = unit_interval(&mut rng);
            assert!((0.0..1.0).contains(&u));
            let x = uniform(&mut rng, -0.05, 0.05);
            assert!((-0.05..0.05).contains(&x));
        }
    }
}
