//! The algorithm axis of a run: [`Algo`] names an algorithm (flags, configs, result rows), [`AlgoSpec`] is
//! the chosen one with its hyperparameters, as the builder receives it.

use crate::bail;
use crate::error::{CliError, Result};
use decohere_core::DqnConfig;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Which learning algorithm: the `--algo` flag, the `algo` key of configs and the `algo` column of results.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algo {
    /// Deep Q-learning with a replay buffer and a target network (Mnih et al. 2015; the TFQ tutorial's loop).
    /// The default, so configs and results written before the axis existed keep their meaning.
    #[default]
    Dqn,
}

impl Algo {
    /// Every algorithm, in the order help texts list them.
    pub const ALL: [Algo; 1] = [Algo::Dqn];

    /// The lowercase name used in flags, configs and results.
    pub fn name(self) -> &'static str {
        match self {
            Algo::Dqn => "dqn",
        }
    }

    /// The names, comma-separated, for error messages.
    fn allowed() -> String {
        Algo::ALL.map(Algo::name).join(", ")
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
        match Algo::ALL.into_iter().find(|a| a.name() == s) {
            Some(a) => Ok(a),
            None => bail!("unknown algorithm '{s}': allowed are {}", Algo::allowed()),
        }
    }
}

/// An algorithm with its hyperparameters: what the builder needs beyond the model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlgoSpec {
    /// DQN.
    Dqn(DqnConfig),
}

impl AlgoSpec {
    /// Which algorithm.
    pub fn algo(&self) -> Algo {
        match self {
            AlgoSpec::Dqn(_) => Algo::Dqn,
        }
    }

    /// The algorithm with its published defaults (DQN: the TFQ tutorial's).
    pub fn default_for(algo: Algo) -> Self {
        match algo {
            Algo::Dqn => AlgoSpec::Dqn(DqnConfig::TFQ),
        }
    }

    /// Checks the hyperparameters, naming the bad one.
    pub fn validate(&self) -> Result<()> {
        match self {
            AlgoSpec::Dqn(cfg) => super::dqn::validate(cfg),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_bad_names_list_the_allowed() {
        for a in Algo::ALL {
            assert_eq!(a.name().parse::<Algo>().unwrap(), a);
            assert_eq!(serde_json::to_string(&a).unwrap(), format!("\"{a}\""));
            assert_eq!(AlgoSpec::default_for(a).algo(), a);
        }
        assert_eq!("ppo2".parse::<Algo>().unwrap_err().0, "unknown algorithm 'ppo2': allowed are dqn");
    }
}
