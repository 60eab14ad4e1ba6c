//! Hardware-like noise: gate errors, idling decay and readout errors together, the model noisy-QRL
//! robustness studies use instead of one circuit-wide channel.

use crate::error::{Error, Result};
use crate::sim::channel::{require_single, Channel};
use crate::Real;

/// Four channels placed as a device's errors occur. After each moment, in this order:
/// 1. `single` on the qubit of each one-qubit gate, `pair` on the two qubits of each two-qubit gate;
/// 2. `idle` on every qubit of the circuit (decay while the moment runs, busy or idle);
/// 3. after the last moment only, `readout` on every qubit (a bit flip there is a readout error of a
///    Z-basis measurement; an X or Y observable is measured after its basis change, so this placement
///    models the flip before that change).
///
/// The order matters where two channels meet on a qubit (a depolarized qubit then damped is not a damped
/// one then depolarized); the Cirq golden data builds the same order.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct HardwareNoise<T> {
    /// After each one-qubit gate.
    pub single: Channel<T>,
    /// After each two-qubit gate, on both its qubits (a two-qubit channel).
    pub pair: Channel<T>,
    /// After every moment on every qubit.
    pub idle: Channel<T>,
    /// After the last moment on every qubit.
    pub readout: Channel<T>,
}

impl<T: Real> HardwareNoise<T> {
    /// One-qubit depolarizing after each one-qubit gate at scale 1.
    pub const SINGLE_DEPOLARIZE: f64 = 0.001;
    /// Two-qubit depolarizing after each two-qubit gate at scale 1.
    pub const PAIR_DEPOLARIZE: f64 = 0.01;
    /// Amplitude damping per moment at scale 1.
    pub const IDLE_AMPLITUDE_DAMP: f64 = 0.0003;
    /// Readout bit flip at scale 1.
    pub const READOUT_BIT_FLIP: f64 = 0.01;
    /// The largest scale every channel allows: two-qubit depolarizing reaches its 15/16 there.
    pub const MAX_SCALE: f64 = (15.0 / 16.0) / Self::PAIR_DEPOLARIZE;

    /// The defaults of Skolik et al.'s noisy-QRL code, every probability multiplied by `scale`:
    /// depolarize(0.001) after one-qubit gates, depolarize(0.01, 2 qubits) after two-qubit gates,
    /// amplitude_damp(0.0003) per moment and bit_flip(0.01) at readout. `scale` ∈ [0, [`Self::MAX_SCALE`]].
    pub fn scaled(scale: T) -> Result<Self> {
        let s = scale.as_f64();
        if !(0.0..=Self::MAX_SCALE).contains(&s) {
            return Err(Error::ProbabilityOutOfRange { name: "scale", value: s, max: Self::MAX_SCALE });
        }
        Ok(HardwareNoise {
            single: Channel::depolarize(scale * T::of(Self::SINGLE_DEPOLARIZE))?,
            pair: Channel::depolarize2(scale * T::of(Self::PAIR_DEPOLARIZE))?,
            idle: Channel::amplitude_damp(scale * T::of(Self::IDLE_AMPLITUDE_DAMP))?,
            readout: Channel::bit_flip(scale * T::of(Self::READOUT_BIT_FLIP))?,
        })
    }

    /// Checks every channel's parameters and that `pair` is the only two-qubit one.
    pub fn validate(&self) -> Result<()> {
        for c in [&self.single, &self.idle, &self.readout] {
            c.validate()?;
            require_single(c)?;
        }
        self.pair.validate()?;
        if self.pair.arity() != 2 {
            return Err(Error::UnsupportedChannel);
        }
        Ok(())
    }

    /// Whether every channel does nothing.
    pub fn is_identity(&self) -> bool {
        self.channels().iter().all(|c| c.is_identity())
    }

    /// Whether every channel is a Pauli mixture.
    pub fn is_pauli(&self) -> bool {
        self.channels().iter().all(|c| c.is_pauli_mixture())
    }

    fn channels(&self) -> [&Channel<T>; 4] {
        [&self.single, &self.pair, &self.idle, &self.readout]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_one_is_the_published_defaults_and_zero_is_identity() {
        let h = HardwareNoise::<f64>::scaled(1.0).unwrap();
        assert_eq!(h.single, Channel::Depolarize { p: 0.001 });
        assert_eq!(h.pair, Channel::Depolarize2 { p: 0.01 });
        assert_eq!(h.idle, Channel::AmplitudeDamp { gamma: 0.0003 });
        assert_eq!(h.readout, Channel::BitFlip { p: 0.01 });
        assert!(!h.is_identity() && !h.is_pauli() && h.validate().is_ok());
        assert!(HardwareNoise::<f32>::scaled(0.0).unwrap().is_identity());
    }

    #[test]
    fn scales_beyond_a_channel_s_range_are_refused() {
        assert!(HardwareNoise::<f64>::scaled(HardwareNoise::<f64>::MAX_SCALE).is_ok());
        for bad in [-0.5, 93.8, f64::NAN, f64::INFINITY] {
            assert!(
                matches!(HardwareNoise::<f64>::scaled(bad), Err(Error::ProbabilityOutOfRange { name: "scale", .. })),
                "{bad}"
            );
        }
        let mut h = HardwareNoise::<f64>::scaled(1.0).unwrap();
        h.pair = Channel::Depolarize { p: 0.01 };
        assert_eq!(h.validate(), Err(Error::UnsupportedChannel));
        h.pair = Channel::Depolarize2 { p: 0.01 };
        h.idle = Channel::Depolarize2 { p: 0.01 };
        assert_eq!(h.validate(), Err(Error::UnsupportedChannel));
    }
}
