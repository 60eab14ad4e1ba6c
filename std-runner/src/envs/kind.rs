//! What the registry asks of one environment family: how its names parse, what it builds, and the thresholds
//! a run judges it by. Each environment's file implements [`EnvKind`] for its spec type, so everything about
//! an environment lives in that file and the registry only lists it.

use core::fmt;

use super::{ActionSpace, AnyEnv, Encoding, ParseEnvError};

/// One registered environment family, described by a small `Copy` spec (its options: a version, a map, a
/// size, an encoding). Object-safe apart from the three constructors, so [`super::EnvSpec`] answers every
/// question through `&dyn EnvKind` with one match.
pub trait EnvKind: fmt::Display + fmt::Debug {
    /// The accepted name forms, for help texts and error messages (e.g. `"FrozenLake-v1[:slippery][:onehot]"`).
    fn name_patterns() -> &'static [&'static str]
    where
        Self: Sized;

    /// Every name with default options, in a stable order (tests round-trip each one).
    fn default_names() -> Vec<String>
    where
        Self: Sized;

    /// Parses `name`, already split into its `base` (before the first `:`) and `options`; `None` when `base`
    /// is not this family's, so the registry can ask the next one.
    fn parse(name: &str, base: &str, options: &[&str]) -> Option<Result<Self, ParseEnvError>>
    where
        Self: Sized;

    /// Builds the environment; `seed` seeds its random stream (reset states, slips).
    fn make(&self, seed: u64) -> AnyEnv;

    /// Length of the observation vector of the environment [`make`](Self::make) builds.
    fn observation_len(&self) -> usize;

    /// `(low, high)` of each observation component: Gymnasium's `observation_space` bounds, which every
    /// observation the environment writes lies within (the Python package's `Box` spaces are these).
    fn observation_bounds(&self) -> Vec<(f64, f64)>;

    /// What the environment's `step` takes.
    fn action_space(&self) -> ActionSpace;

    /// Steps after which an episode is truncated (Gymnasium's `TimeLimit`).
    fn max_episode_steps(&self) -> usize;

    /// The registry's `reward_threshold`.
    fn reward_threshold(&self) -> f64;

    /// The mean greedy return at which a run counts the task as solved (the stop rule and the sweep's
    /// "solved" column). Gymnasium's threshold unless the family knows better.
    fn solve_threshold(&self) -> f64 {
        self.reward_threshold()
    }

    /// The return one episode must reach to count as a success (the success rate). The solve threshold unless
    /// the family knows better (reaching a goal is all or nothing).
    fn success_threshold(&self) -> f64 {
        self.solve_threshold()
    }

    /// Whether the thresholds judge an episode's length instead of its return: a shaped reward that no longer
    /// counts steps (seed 002's centred CartPole). False unless the family says so.
    fn judged_by_length(&self) -> bool {
        false
    }

    /// Whether success means reaching a goal, so a successful episode's length is a path length (the sweep
    /// plots it). False unless the family says so.
    fn has_goal(&self) -> bool {
        false
    }
}

/// The options after a name's base that the lake-like families share.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EnvOptions {
    /// `:slippery` was given.
    pub slippery: bool,
    /// `:binary` or `:onehot` (binary when neither).
    pub encoding: Encoding,
}

/// Reads `options` in order: `slippery` where `slippery_allowed`, at most one of `binary` / `onehot` where
/// `encoding_allowed`; the first other option is a [`ParseEnvError::BadOption`].
pub fn parse_options(
    name: &str,
    options: &[&str],
    slippery_allowed: bool,
    encoding_allowed: bool,
) -> Result<EnvOptions, ParseEnvError> {
    let mut out = EnvOptions { slippery: false, encoding: Encoding::Binary };
    let mut encoding_given = false;
    for &option in options {
        let wanted_encoding = match option {
            "binary" => Some(Encoding::Binary),
            "onehot" => Some(Encoding::OneHot),
            _ => None,
        };
        match (option, wanted_encoding) {
            ("slippery", _) if slippery_allowed => out.slippery = true,
            (_, Some(wanted)) if encoding_allowed && !encoding_given => {
                out.encoding = wanted;
                encoding_given = true;
            }
            _ => return Err(ParseEnvError::BadOption { name: name.into(), option: option.into() }),
        }
    }
    Ok(out)
}

/// The `:onehot` suffix of a name (nothing for the default binary encoding).
pub fn encoding_suffix(encoding: Encoding) -> &'static str {
    match encoding {
        Encoding::Binary => "",
        Encoding::OneHot => ":onehot",
    }
}
