//! How an observation component becomes a rotation angle in the re-uploading circuit.

use crate::Real;

/// The squashing function applied to `λ·s` before it is used as an RX angle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Encoding {
    /// `tanh(λ·s)`, seed 003 and the TensorFlow Quantum tutorial.
    #[default]
    Tanh,
    /// `arctan(λ·s)`.
    Arctan,
    /// `λ·s` unchanged.
    Identity,
}

impl Encoding {
    /// `f(u)`.
    #[inline]
    pub fn apply<T: Real>(self, u: T) -> T {
        match self {
            Encoding::Tanh => u.tanh(),
            Encoding::Arctan => u.atan(),
            Encoding::Identity => u,
        }
    }

    /// `f'(u)`.
    #[inline]
    pub fn derivative<T: Real>(self, u: T) -> T {
        match self {
            Encoding::Tanh => {
                let t = u.tanh();
                T::one() - t * t
            }
            Encoding::Arctan => T::one() / (T::one() + u * u),
            Encoding::Identity => T::one(),
        }
    }

    /// The name used in configs and checkpoints.
    pub fn name(self) -> &'static str {
        match self {
            Encoding::Tanh => "tanh",
            Encoding::Arctan => "arctan",
            Encoding::Identity => "identity",
        }
    }

    /// Parses a config name.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "tanh" => Some(Encoding::Tanh),
            "arctan" | "atan" => Some(Encoding::Arctan),
            "identity" | "linear" => Some(Encoding::Identity),
            _ => None,
        }
    }
}
