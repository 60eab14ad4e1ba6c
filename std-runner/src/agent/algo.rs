//! The algorithm registry: the one list of learning algorithms the runner knows. [`algos!`] turns it into
//! [`Algo`] (the `--algo` axis, the `algo` column of results) and [`AlgoSpec`] (an algorithm with its
//! hyperparameters, as the builder receives it), with every dispatch between them.
//!
//! The table itself is in `agent/mod.rs`, beside the `mod` line of each algorithm's file. To add an
//! algorithm, write `agent/<algo>.rs` with [`AlgoFamily`] for its hyperparameter type and an [`Agent`] over
//! the core's algorithm (see `dqn.rs`), add `mod <algo>;` and one table line to `agent/mod.rs`, and its
//! hyperparameter section to `TrainConfig` (`config.rs`).

use super::{Agent, Algo, AlgoFlags, AlgoSpec};
use crate::bail;
use crate::envs::ActionSpace;
use crate::error::{CliError, Result};
use crate::model::DynModel;
use decohere_core::Real;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::str::FromStr;

/// One learning algorithm, runner side, implemented on its hyperparameter type.
pub trait AlgoFamily: Copy + fmt::Debug + PartialEq + Send + Sync + 'static {
    /// The published defaults (the seed or paper each comes from says which).
    fn defaults() -> Self;
    /// Checks the hyperparameters, naming the bad one and what is allowed.
    fn validate(&self) -> Result<()>;
    /// Applies the command line's hyperparameter flags: the shared ones and this algorithm's own, refusing
    /// another algorithm's by name.
    fn apply_flags(&mut self, flags: &AlgoFlags) -> Result<()>;
    /// How many outputs the model must have for `actions` policy outputs (actions, or action dimensions; a
    /// critic adds one), for a `quantum` model or a classical one.
    fn outputs(&self, actions: usize, _quantum: bool) -> usize {
        actions
    }
    /// The policy outputs (actions) of a model with `outputs` outputs: the inverse of [`outputs`](Self::outputs).
    fn actions_of(&self, outputs: usize, quantum: bool) -> usize {
        outputs.saturating_sub(self.outputs(0, quantum))
    }
    /// Whether it learns continuous actions (a Gaussian policy); discrete ones every algorithm learns.
    fn continuous(&self) -> bool {
        false
    }
    /// The agent over a compiled model (`P` parameters, observations of up to `O` values) for an environment
    /// whose actions are `space`.
    fn boxed<T: Real, const P: usize, const O: usize>(
        &self,
        model: DynModel<T>,
        space: ActionSpace,
        seed: u64,
    ) -> Result<Box<dyn Agent>>;
}

/// Generates [`Algo`] and [`AlgoSpec`] and their dispatch from `Variant(ConfigType) = "name"` entries.
macro_rules! algos {
    ($($(#[$doc:meta])* $variant:ident($cfg:ty) = $name:literal,)+) => {
        /// Which learning algorithm: the `--algo` flag, the `algo` key of configs and the `algo` column of
        /// results.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Algo {
            $($(#[$doc])* $variant,)+
        }

        impl Algo {
            /// Every algorithm, in the order help texts list them.
            pub const ALL: &'static [Algo] = &[$(Algo::$variant,)+];

            /// The lowercase name used in flags, configs and results.
            pub fn name(self) -> &'static str {
                match self {
                    $(Algo::$variant => $name,)+
                }
            }
        }

        /// An algorithm with its hyperparameters: what the builder needs beyond the model.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub enum AlgoSpec {
            $($(#[$doc])* $variant($cfg),)+
        }

        impl AlgoSpec {
            /// Which algorithm.
            pub fn algo(&self) -> Algo {
                match self {
                    $(AlgoSpec::$variant(_) => Algo::$variant,)+
                }
            }

            /// The algorithm with its published defaults.
            pub fn default_for(algo: Algo) -> Self {
                match algo {
                    $(Algo::$variant => AlgoSpec::$variant(<$cfg as $crate::agent::AlgoFamily>::defaults()),)+
                }
            }

            /// Checks the hyperparameters, naming the bad one.
            pub fn validate(&self) -> $crate::error::Result<()> {
                match self {
                    $(AlgoSpec::$variant(c) => <$cfg as $crate::agent::AlgoFamily>::validate(c),)+
                }
            }

            /// Applies the command line's hyperparameter flags.
            pub fn apply_flags(&mut self, flags: &$crate::agent::AlgoFlags) -> $crate::error::Result<()> {
                match self {
                    $(AlgoSpec::$variant(c) => <$cfg as $crate::agent::AlgoFamily>::apply_flags(c, flags),)+
                }
            }

            /// How many outputs `model` must have for `actions` actions.
            pub fn outputs(&self, actions: usize, model: &$crate::model::ModelSpec) -> usize {
                let quantum = model.kind().is_quantum();
                match self {
                    $(AlgoSpec::$variant(c) => <$cfg as $crate::agent::AlgoFamily>::outputs(c, actions, quantum),)+
                }
            }

            /// The actions of `model` when it has `outputs` outputs.
            pub fn actions_of(&self, outputs: usize, model: &$crate::model::ModelSpec) -> usize {
                let quantum = model.kind().is_quantum();
                match self {
                    $(AlgoSpec::$variant(c) => <$cfg as $crate::agent::AlgoFamily>::actions_of(c, outputs, quantum),)+
                }
            }

            /// Whether it learns continuous actions.
            pub fn continuous(&self) -> bool {
                match self {
                    $(AlgoSpec::$variant(c) => <$cfg as $crate::agent::AlgoFamily>::continuous(c),)+
                }
            }

            /// The agent over a compiled model.
            pub fn boxed<T: decohere_core::Real, const P: usize, const O: usize>(
                &self,
                model: $crate::model::DynModel<T>,
                space: $crate::envs::ActionSpace,
                seed: u64,
            ) -> $crate::error::Result<Box<dyn $crate::agent::Agent>> {
                match self {
                    $(AlgoSpec::$variant(c) => <$cfg as $crate::agent::AlgoFamily>::boxed::<T, P, O>(c, model, space, seed),)+
                }
            }
        }
    };
}
pub(crate) use algos;

impl Default for Algo {
    /// DQN, so configs and results written before the axis existed keep their meaning.
    fn default() -> Self {
        Algo::Dqn
    }
}

impl Algo {
    /// The names, comma-separated, for error messages.
    pub fn allowed() -> String {
        Algo::ALL.iter().map(|a| a.name()).collect::<Vec<_>>().join(", ")
    }

    /// Whether its outputs are Q-values (DQN, C51) rather than a policy.
    pub fn is_value_based(self) -> bool {
        matches!(self, Algo::Dqn | Algo::C51)
    }

    /// The names of the algorithms that learn continuous actions, comma-separated.
    pub fn allowed_continuous() -> String {
        let names = Algo::ALL.iter().filter(|&&a| AlgoSpec::default_for(a).continuous()).map(|a| a.name());
        names.collect::<Vec<_>>().join(", ")
    }
}

impl AlgoSpec {
    /// Refuses an environment whose action space the algorithm cannot learn, naming the algorithms that can.
    pub fn check_space(&self, env: &dyn fmt::Display, space: ActionSpace) -> Result<()> {
        if space.is_continuous() && !self.continuous() {
            bail!(
                "--algo {} learns discrete actions, but {env} has action space {space}: allowed for it are {}",
                self.algo(),
                Algo::allowed_continuous()
            );
        }
        Ok(())
    }
}

impl fmt::Display for Algo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Algo {
    type Err = CliError;
    fn from_str(s: &str) -> Result<Self> {
        match Algo::ALL.iter().find(|a| a.name() == s) {
            Some(a) => Ok(*a),
            None => bail!("unknown algorithm '{s}': allowed are {}", Algo::allowed()),
        }
    }
}

impl Serialize for Algo {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Algo {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        String::deserialize(d)?.parse().map_err(|e: CliError| serde::de::Error::custom(e.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_bad_names_list_the_allowed() {
        for &a in Algo::ALL {
            assert_eq!(a.name().parse::<Algo>().unwrap(), a);
            assert_eq!(serde_json::to_string(&a).unwrap(), format!("\"{a}\""));
            assert_eq!(AlgoSpec::default_for(a).algo(), a);
        }
        assert_eq!(
            "ppo2".parse::<Algo>().unwrap_err().0,
            "unknown algorithm 'ppo2': allowed are dqn, reinforce, a2c, ppo, c51"
        );
    }
}
