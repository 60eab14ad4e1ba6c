//! Why a name is not an environment the registry knows.

use core::fmt;

use super::{EnvSpec, GridSizeError};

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
        let allowed = EnvSpec::name_patterns().join(", ");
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
