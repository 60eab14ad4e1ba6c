//! Where noise goes: noise models are applied while a circuit runs, never stored in it, so one circuit
//! serves every noise level of a sweep.

use crate::error::{Error, Result};
use crate::sim::channel::{require_single, Channel};
use crate::sim::hardware_noise::HardwareNoise;
use crate::Real;

/// How channels are placed on a circuit as it runs.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum NoiseModel<T> {
    /// No noise.
    #[default]
    Noiseless,
    /// Cirq's `circuit.with_noise(channel)`: after every moment, `channel` on every qubit of the circuit,
    /// idle ones included. Single-qubit channels only.
    PerMoment(Channel<T>),
    /// After each gate, on the qubits it touched: `single` after a one-qubit gate; after a two-qubit gate
    /// `pair` on both qubits if given, otherwise `single` on each.
    PerGate {
        /// The channel after one-qubit gates (and two-qubit gates without `pair`).
        single: Channel<T>,
        /// A two-qubit channel after two-qubit gates.
        pair: Option<Channel<T>>,
    },
    /// Gate, idling and readout errors together (see [`HardwareNoise`] for where each goes).
    Hardware(HardwareNoise<T>),
}

impl<T: Real> NoiseModel<T> {
    /// Cirq's `with_noise(depolarize(p))`, validated.
    pub fn per_moment_depolarize(p: T) -> Result<Self> {
        Ok(NoiseModel::PerMoment(Channel::depolarize(p)?))
    }

    /// Per-gate noise, validated.
    pub fn per_gate(single: Channel<T>, pair: Option<Channel<T>>) -> Result<Self> {
        let m = NoiseModel::PerGate { single, pair };
        m.validate()?;
        Ok(m)
    }

    /// Skolik et al.'s hardware-like defaults scaled by `scale`, validated (see [`HardwareNoise::scaled`]).
    pub fn hardware(scale: T) -> Result<Self> {
        Ok(NoiseModel::Hardware(HardwareNoise::scaled(scale)?))
    }

    /// Checks every channel's parameters and arity.
    pub fn validate(&self) -> Result<()> {
        match self {
            NoiseModel::Noiseless => Ok(()),
            NoiseModel::PerMoment(c) => {
                c.validate()?;
                require_single(c)
            }
            NoiseModel::PerGate { single, pair } => {
                single.validate()?;
                require_single(single)?;
                if let Some(p) = pair {
                    p.validate()?;
                    if p.arity() != 2 {
                        return Err(Error::UnsupportedChannel);
                    }
                }
                Ok(())
            }
            NoiseModel::Hardware(h) => h.validate(),
        }
    }

    /// Whether running under this model is the same as running noiselessly.
    pub fn is_noiseless(&self) -> bool {
        match self {
            NoiseModel::Noiseless => true,
            NoiseModel::PerMoment(c) => c.is_identity(),
            NoiseModel::PerGate { single, pair } => single.is_identity() && pair.is_none_or(|p| p.is_identity()),
            NoiseModel::Hardware(h) => h.is_identity(),
        }
    }

    /// Whether every channel is a Pauli mixture (trajectories are then random unitary circuits).
    pub fn is_pauli(&self) -> bool {
        match self {
            NoiseModel::Noiseless => true,
            NoiseModel::PerMoment(c) => c.is_pauli_mixture(),
            NoiseModel::PerGate { single, pair } => {
                single.is_pauli_mixture() && pair.is_none_or(|p| p.is_pauli_mixture())
            }
            NoiseModel::Hardware(h) => h.is_pauli(),
        }
    }
}
