//! Gymnasium-compatible environments: CartPole-v0/v1, FrozenLake-v1 (4×4 and 8×8), the seed-003 GridWorld
//! and Acrobot-v1, each implementing [`Environment<T>`] for every [`Real`] `T`.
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
pub mod cartpole;
pub mod frozen_lake;
pub mod gridworld;

use core::fmt;
use core::str::FromStr;

use decohere_core::{EnvError, Environment, Real, Step};
use rand_core::Rng;
use serde::{Deserialize, Serialize};

pub use acrobot::Acrobot;
pub use cartpole::{CartPole, CartPoleVersion};
pub use frozen_lake::{Encoding, FrozenLake, LakeMap, MapError, Tile, Transition};
pub use gridworld::{GridSize, GridSizeError, GridWorld};

/// How Gymnasium judges a task solved: the mean return over the last `episodes` consecutive episodes reaches
/// `reward_threshold`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolvedCriterion {
    /// The registry's `reward_threshold`.
    pub reward_threshold: f64,
    /// Number of consecutive episodes averaged.
    pub episodes: usize,
}

impl SolvedCriterion {
    /// The window of Gymnasium's (and OpenAI Gym's leaderboard) convention.
    pub const CONSECUTIVE_EPISODES: usize = 100;

    /// `reward_threshold` averaged over [`CONSECUTIVE_EPISODES`](Self::CONSECUTIVE_EPISODES) episodes.
    pub fn over_100(reward_threshold: f64) -> Self {
        SolvedCriterion { reward_threshold, episodes: Self::CONSECUTIVE_EPISODES }
    }

    /// Whether the last `episodes` of `returns` (oldest first) average at least the threshold; false while
    /// fewer episodes have been played.
    pub fn is_solved(&self, returns: &[f64]) -> bool {
        if self.episodes == 0 || returns.len() < self.episodes {
            return false;
        }
        let window = &returns[returns.len() - self.episodes..];
        window.iter().sum::<f64>() / self.episodes as f64 >= self.reward_threshold
    }
}

impl fmt::Display for SolvedCriterion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "mean return ≥ {} over {} consecutive episodes", self.reward_threshold, self.episodes)
    }
}

/// Which environment to build, by Gymnasium id plus options; parsed from and (de)serialised as its name,
/// e.g. `"CartPole-v1"`, `"FrozenLake8x8-v1:slippery"`, `"GridWorld-5x5:onehot"` (see
/// [`EnvSpec::NAME_PATTERNS`]), so configuration files and results say what a user would type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum EnvSpec {
    /// `CartPole-v0` or `CartPole-v1`.
    CartPole {
        /// Which registered version.
        version: CartPoleVersion,
    },
    /// `FrozenLake-v1` (4×4) or `FrozenLake8x8-v1`; options `:slippery`, `:onehot`.
    FrozenLake {
        /// Which predefined map.
        map: LakeMap,
        /// Whether moves slip (off by default, unlike Gymnasium).
        slippery: bool,
        /// How the position is encoded (binary by default).
        encoding: Encoding,
    },
    /// `GridWorld-LxL` for L in 3..=16; option `:onehot`.
    GridWorld {
        /// The side length.
        size: GridSize,
        /// How the position is encoded (binary by default).
        encoding: Encoding,
    },
    /// `Acrobot-v1`.
    Acrobot,
}

impl EnvSpec {
    /// The accepted name forms, for help texts and error messages.
    pub const NAME_PATTERNS: &'static [&'static str] = &[
        "CartPole-v0",
        "CartPole-v1",
        "FrozenLake-v1[:slippery][:onehot]",
        "FrozenLake8x8-v1[:slippery][:onehot]",
        "GridWorld-LxL[:onehot] (L = 3..=16)",
        "Acrobot-v1",
    ];

    /// Every environment's name with default options, in a stable order.
    pub fn all_names() -> Vec<String> {
        let mut names: Vec<String> =
            ["CartPole-v0", "CartPole-v1", "FrozenLake-v1", "FrozenLake8x8-v1"].map(String::from).into();
        names.extend((GridSize::MIN..=GridSize::MAX).map(|l| format!("GridWorld-{l}x{l}")));
        names.push("Acrobot-v1".into());
        names
    }

    /// Builds the environment; `seed` seeds its random stream (reset states, slips).
    pub fn make(&self, seed: u64) -> AnyEnv {
        match *self {
            EnvSpec::CartPole { version } => AnyEnv::CartPole(CartPole::new(version, seed)),
            EnvSpec::FrozenLake { map, slippery, encoding } => {
                AnyEnv::FrozenLake(FrozenLake::new(map, slippery, seed).with_encoding(encoding))
            }
            EnvSpec::GridWorld { size, encoding } => AnyEnv::GridWorld(GridWorld::new(size, encoding)),
            EnvSpec::Acrobot => AnyEnv::Acrobot(Acrobot::new(seed)),
        }
    }

    /// Length of the observation vector of the environment [`make`](Self::make) builds.
    pub fn observation_len(&self) -> usize {
        match *self {
            EnvSpec::CartPole { .. } => CartPole::OBSERVATION_LEN,
            EnvSpec::FrozenLake { map, encoding, .. } => {
                let rows = map.rows();
                encoding.len(rows.len() * rows[0].len())
            }
            EnvSpec::GridWorld { size, encoding } => encoding.len(size.get() * size.get()),
            EnvSpec::Acrobot => Acrobot::OBSERVATION_LEN,
        }
    }

    /// Number of discrete actions.
    pub fn action_count(&self) -> usize {
        match self {
            EnvSpec::CartPole { .. } => CartPole::ACTION_COUNT,
            EnvSpec::FrozenLake { .. } | EnvSpec::GridWorld { .. } => FrozenLake::ACTION_COUNT,
            EnvSpec::Acrobot => Acrobot::ACTION_COUNT,
        }
    }

    /// Steps after which an episode is truncated.
    pub fn max_episode_steps(&self) -> usize {
        match *self {
            EnvSpec::CartPole { version } => version.max_episode_steps(),
            EnvSpec::FrozenLake { map, .. } => map.max_episode_steps(),
            EnvSpec::GridWorld { size, .. } => gridworld::GRID_WORLD_STEPS_PER_CELL * size.get() * size.get(),
            EnvSpec::Acrobot => acrobot::MAX_EPISODE_STEPS,
        }
    }

    /// The registry's reward threshold.
    pub fn reward_threshold(&self) -> f64 {
        match *self {
            EnvSpec::CartPole { version } => version.reward_threshold(),
            EnvSpec::FrozenLake { map, .. } => map.reward_threshold(),
            EnvSpec::GridWorld { .. } => gridworld::GRID_WORLD_REWARD_THRESHOLD,
            EnvSpec::Acrobot => acrobot::REWARD_THRESHOLD,
        }
    }

    /// When the task counts as solved.
    pub fn solved_criterion(&self) -> SolvedCriterion {
        SolvedCriterion::over_100(self.reward_threshold())
    }
}

impl fmt::Display for EnvSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let onehot = |encoding: Encoding| match encoding {
            Encoding::Binary => "",
            Encoding::OneHot => ":onehot",
        };
        match *self {
            EnvSpec::CartPole { version } => f.write_str(version.name()),
            EnvSpec::FrozenLake { map, slippery, encoding } => {
                let slip = if slippery { ":slippery" } else { "" };
                write!(f, "{}{slip}{}", map.name(), onehot(encoding))
            }
            EnvSpec::GridWorld { size, encoding } => {
                let l = size.get();
                write!(f, "GridWorld-{l}x{l}{}", onehot(encoding))
            }
            EnvSpec::Acrobot => f.write_str("Acrobot-v1"),
        }
    }
}

/// Why a name is not an environment [`EnvSpec`] knows.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ParseEnvError {
    /// The part before the first `:` names no environment.
    UnknownName {
        /// The whole string given.
        name: String,
    },
    /// An option after `:` the environment does not take, or two encodings.
    BadOption {
        /// The whole string given.
        name: String,
        /// The offending option.
        option: String,
    },
    /// `GridWorld-LxL` with L outside the supported range.
    GridSize {
        /// The whole string given.
        name: String,
        /// The range violation.
        source: GridSizeError,
    },
}

impl fmt::Display for ParseEnvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let allowed = EnvSpec::NAME_PATTERNS.join(", ");
        match self {
            ParseEnvError::UnknownName { name } => {
                write!(f, "unknown environment {name:?}; expected one of: {allowed}")
            }
            ParseEnvError::BadOption { name, option } => {
                write!(f, "environment {name:?}: option {option:?} is not allowed here; expected one of: {allowed}")
            }
            ParseEnvError::GridSize { name, source } => write!(f, "environment {name:?}: {source}"),
        }
    }
}

impl std::error::Error for ParseEnvError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ParseEnvError::GridSize { source, .. } => Some(source),
            _ => None,
        }
    }
}

impl FromStr for EnvSpec {
    type Err = ParseEnvError;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        let mut parts = name.split(':');
        let base = parts.next().unwrap_or_default();
        let unknown = || ParseEnvError::UnknownName { name: name.into() };
        let mut spec = match base {
            "CartPole-v0" => EnvSpec::CartPole { version: CartPoleVersion::V0 },
            "CartPole-v1" => EnvSpec::CartPole { version: CartPoleVersion::V1 },
            "FrozenLake-v1" | "FrozenLake8x8-v1" => EnvSpec::FrozenLake {
                map: if base == "FrozenLake-v1" { LakeMap::Map4x4 } else { LakeMap::Map8x8 },
                slippery: false,
                encoding: Encoding::Binary,
            },
            "Acrobot-v1" => EnvSpec::Acrobot,
            _ => {
                let dims = base.strip_prefix("GridWorld-").ok_or_else(unknown)?;
                let (rows, cols) = dims.split_once('x').ok_or_else(unknown)?;
                // Only decimal digits: `usize::from_str` would also take a leading '+'.
                let side = |s: &str| {
                    (!s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())).then(|| s.parse::<usize>().ok()).flatten()
                };
                let (Some(rows), Some(cols)) = (side(rows), side(cols)) else {
                    return Err(unknown());
                };
                if rows != cols {
                    return Err(unknown());
                }
                let size =
                    GridSize::new(rows).map_err(|source| ParseEnvError::GridSize { name: name.into(), source })?;
                EnvSpec::GridWorld { size, encoding: Encoding::Binary }
            }
        };
        let mut encoding_given = false;
        for option in parts {
            let bad = || ParseEnvError::BadOption { name: name.into(), option: option.into() };
            let wanted_encoding = match option {
                "binary" => Some(Encoding::Binary),
                "onehot" => Some(Encoding::OneHot),
                _ => None,
            };
            match (&mut spec, option, wanted_encoding) {
                (EnvSpec::FrozenLake { slippery, .. }, "slippery", _) => *slippery = true,
                (EnvSpec::FrozenLake { encoding, .. } | EnvSpec::GridWorld { encoding, .. }, _, Some(wanted))
                    if !encoding_given =>
                {
                    *encoding = wanted;
                    encoding_given = true;
                }
                _ => return Err(bad()),
            }
        }
        Ok(spec)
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

/// Any of the environments, dispatching statically (an enum, not a `Box<dyn Environment>`), so the training
/// loop is monomorphised once per scalar type and an environment is chosen at run time.
#[derive(Clone, Debug)]
pub enum AnyEnv {
    /// CartPole-v0 or v1.
    CartPole(CartPole),
    /// FrozenLake-v1, FrozenLake8x8-v1 or a custom lake.
    FrozenLake(FrozenLake),
    /// GridWorld-LxL.
    GridWorld(GridWorld),
    /// Acrobot-v1.
    Acrobot(Acrobot),
}

/// Forwards an expression to whichever environment the enum holds.
macro_rules! delegate {
    ($self:expr, $env:ident => $body:expr) => {
        match $self {
            AnyEnv::CartPole($env) => $body,
            AnyEnv::FrozenLake($env) => $body,
            AnyEnv::GridWorld($env) => $body,
            AnyEnv::Acrobot($env) => $body,
        }
    };
}

impl AnyEnv {
    /// The name the environment parses from (its Gymnasium id plus options).
    pub fn name(&self) -> String {
        delegate!(self, env => env.name().to_string())
    }

    /// Length of the observation vector.
    pub fn observation_len(&self) -> usize {
        delegate!(self, env => env.observation_len())
    }

    /// Number of discrete actions.
    pub fn action_count(&self) -> usize {
        delegate!(self, env => env.action_count())
    }

    /// Steps after which an episode is truncated.
    pub fn max_episode_steps(&self) -> usize {
        delegate!(self, env => env.max_episode_steps())
    }

    /// The registry's reward threshold.
    pub fn reward_threshold(&self) -> f64 {
        delegate!(self, env => env.reward_threshold())
    }

    /// When the task counts as solved.
    pub fn solved_criterion(&self) -> SolvedCriterion {
        delegate!(self, env => env.solved_criterion())
    }

    /// Writes the current observation without stepping.
    pub fn observe<T: Real>(&self, obs: &mut [T]) -> Result<(), EnvError> {
        delegate!(self, env => env.observe(obs))
    }
}

impl<T: Real> Environment<T> for AnyEnv {
    fn observation_len(&self) -> usize {
        AnyEnv::observation_len(self)
    }

    fn action_count(&self) -> usize {
        AnyEnv::action_count(self)
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [T]) -> Result<(), EnvError> {
        delegate!(self, env => env.reset(seed, obs))
    }

    fn step(&mut self, action: usize, obs: &mut [T]) -> Result<Step<T>, EnvError> {
        delegate!(self, env => env.step(action, obs))
    }
}

impl From<CartPole> for AnyEnv {
    fn from(env: CartPole) -> Self {
        AnyEnv::CartPole(env)
    }
}

impl From<FrozenLake> for AnyEnv {
    fn from(env: FrozenLake) -> Self {
        AnyEnv::FrozenLake(env)
    }
}

impl From<GridWorld> for AnyEnv {
    fn from(env: GridWorld) -> Self {
        AnyEnv::GridWorld(env)
    }
}

impl From<Acrobot> for AnyEnv {
    fn from(env: Acrobot) -> Self {
        AnyEnv::Acrobot(env)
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
        assert_eq!(EnvSpec::all_names().len(), 4 + 14 + 1);
        for name in names {
            let spec: EnvSpec = name.parse().unwrap();
            assert_eq!(spec.to_string(), name);
            let json = serde_json::to_string(&spec).unwrap();
            assert_eq!(json, format!("{name:?}"));
            assert_eq!(serde_json::from_str::<EnvSpec>(&json).unwrap(), spec);
            let env = spec.make(1);
            assert_eq!(env.name(), name);
            assert_eq!(env.observation_len(), spec.observation_len());
            assert_eq!(env.action_count(), spec.action_count());
            assert_eq!(env.max_episode_steps(), spec.max_episode_steps());
            assert_eq!(env.reward_threshold(), spec.reward_threshold());
            assert_eq!(env.solved_criterion(), spec.solved_criterion());
        }
    }

    #[test]
    fn parses_the_registered_ids() {
        assert_eq!("CartPole-v0".parse(), Ok(EnvSpec::CartPole { version: CartPoleVersion::V0 }));
        assert_eq!(
            "FrozenLake-v1:slippery".parse(),
            Ok(EnvSpec::FrozenLake { map: LakeMap::Map4x4, slippery: true, encoding: Encoding::Binary })
        );
        assert_eq!(
            "GridWorld-5x5".parse(),
            Ok(EnvSpec::GridWorld { size: GridSize::new(5).unwrap(), encoding: Encoding::Binary })
        );
        assert_eq!("Acrobot-v1".parse(), Ok(EnvSpec::Acrobot));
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
            for pattern in EnvSpec::NAME_PATTERNS {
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
            loop {
                let step = env.step(steps % env.action_count(), &mut obs64).unwrap();
                steps += 1;
                if step.terminated || step.truncated {
                    break;
                }
            }
            assert!(steps <= spec.max_episode_steps());
            assert_eq!(env.step(0, &mut obs64), Err(EnvError::EpisodeOver));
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
