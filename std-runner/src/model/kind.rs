//! The model axis of a run: which family of function approximator, without its shape.

use crate::bail;
use crate::error::CliError;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Which model: the `--model` flag, the `model` column of results.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// The re-uploading variational quantum circuit.
    Vqc,
    /// The constrained classical baseline.
    Mlp,
}

impl ModelKind {
    /// Every kind, in the order help texts list them.
    pub const ALL: [ModelKind; 2] = [ModelKind::Vqc, ModelKind::Mlp];

    /// Whether quantum noise and estimators apply: a sweep runs such a model over the whole noise grid, any
    /// other once, noiselessly, as the reference row.
    pub fn is_quantum(self) -> bool {
        matches!(self, ModelKind::Vqc)
    }

    /// The lowercase name used in flags, configs and results.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Vqc => "vqc",
            ModelKind::Mlp => "mlp",
        }
    }
}

impl fmt::Display for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ModelKind {
    type Err = CliError;
    fn from_str(s: &str) -> Result<Self, CliError> {
        match ModelKind::ALL.into_iter().find(|k| k.name() == s) {
            Some(k) => Ok(k),
            None => bail!("unknown model '{s}': allowed are vqc, mlp"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_bad_names_list_the_allowed() {
        for k in ModelKind::ALL {
            assert_eq!(k.name().parse::<ModelKind>().unwrap(), k);
            assert_eq!(serde_json::to_string(&k).unwrap(), format!("\"{k}\""));
        }
        assert_eq!("cnn".parse::<ModelKind>().unwrap_err().0, "unknown model 'cnn': allowed are vqc, mlp");
    }
}
