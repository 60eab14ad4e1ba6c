//! The run-time descriptions users write (`--noise 0.003 --placement per-gate --estimator trajectories:100`)
//! and their translation into the core's noise models and estimators.

use crate::bail;
use crate::error::{CliError, Result};
use decohere_core::{Channel, Estimator, HardwareNoise, NoiseModel, Real};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Where noise goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default, PartialOrd, Ord)]
#[serde(rename_all = "kebab-case")]
pub enum Placement {
    /// After every moment on every qubit (Cirq's `with_noise`, seed 003).
    #[default]
    PerMoment,
    /// After each gate on the qubits it touched.
    PerGate,
    /// Hardware-like noise (gate errors, idling decay, readout flips: the core's `HardwareNoise`), with `p`
    /// the factor scaling all of Skolik et al.'s defaults; the channel setting does not apply.
    Hardware,
}

impl Placement {
    /// The noise level `p` as tables print it: a probability in percent (`0.3`), or hardware noise's scale
    /// (`×0.25`); four decimals at most.
    pub fn level(self, p: f64) -> String {
        let s = format!("{:.4}", self.axis(p));
        let s = s.trim_end_matches('0').trim_end_matches('.');
        match self {
            Placement::Hardware => format!("×{s}"),
            _ => s.to_string(),
        }
    }

    /// The noise level on a plot's axis: p in percent, or the scale.
    pub fn axis(self, p: f64) -> f64 {
        match self {
            Placement::Hardware => p,
            _ => p * 100.0,
        }
    }
}

impl FromStr for Placement {
    type Err = CliError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "per-moment" | "per_moment" => Ok(Placement::PerMoment),
            "per-gate" | "per_gate" => Ok(Placement::PerGate),
            "hardware" => Ok(Placement::Hardware),
            _ => bail!("unknown placement '{s}': allowed are per-moment, per-gate, hardware"),
        }
    }
}

impl fmt::Display for Placement {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Placement::PerMoment => "per-moment",
            Placement::PerGate => "per-gate",
            Placement::Hardware => "hardware",
        })
    }
}

/// Which single-qubit channel the noise level `p` parametrises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default, PartialOrd, Ord)]
#[serde(rename_all = "kebab-case")]
pub enum ChannelKind {
    /// depolarize(p), p ∈ [0, 3/4].
    #[default]
    Depolarize,
    /// amplitude_damp(γ = p), p ∈ [0, 1].
    AmplitudeDamp,
    /// phase_damp(γ = p), p ∈ [0, 1].
    PhaseDamp,
    /// bit_flip(p), p ∈ [0, 1].
    BitFlip,
}

impl FromStr for ChannelKind {
    type Err = CliError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "depolarize" => Ok(ChannelKind::Depolarize),
            "amplitude-damp" | "amplitude_damp" => Ok(ChannelKind::AmplitudeDamp),
            "phase-damp" | "phase_damp" => Ok(ChannelKind::PhaseDamp),
            "bit-flip" | "bit_flip" => Ok(ChannelKind::BitFlip),
            _ => bail!("unknown channel '{s}': allowed are depolarize, amplitude-damp, phase-damp, bit-flip"),
        }
    }
}

impl fmt::Display for ChannelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ChannelKind::Depolarize => "depolarize",
            ChannelKind::AmplitudeDamp => "amplitude-damp",
            ChannelKind::PhaseDamp => "phase-damp",
            ChannelKind::BitFlip => "bit-flip",
        })
    }
}

/// A noise level on a channel with a placement.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// The channel's probability (0.003 is 0.3 %).
    #[serde(default)]
    pub p: f64,
    /// Where it goes.
    #[serde(default)]
    pub placement: Placement,
    /// Which channel.
    #[serde(default)]
    pub channel: ChannelKind,
}

impl NoiseSpec {
    /// Noiseless.
    pub const NONE: NoiseSpec = NoiseSpec { p: 0.0, placement: Placement::PerMoment, channel: ChannelKind::Depolarize };

    /// The core's noise model in precision `T`; a bad `p` is an error naming its range.
    pub fn model<T: Real>(&self) -> Result<NoiseModel<T>> {
        let p = T::of(self.p);
        let model = match self.placement {
            Placement::PerMoment => NoiseModel::PerMoment(self.channel(p)?),
            Placement::PerGate => NoiseModel::PerGate { single: self.channel(p)?, pair: None },
            Placement::Hardware => NoiseModel::hardware(p).map_err(|_| {
                CliError(format!(
                    "noise p = {} is outside [0, {}] for placement hardware (p scales every channel; the 2-qubit \
                     depolarizing 0.01·p must stay ≤ 15/16)",
                    self.p,
                    HardwareNoise::<f64>::MAX_SCALE
                ))
            })?,
        };
        // A zero level under any placement is the noiseless model (the engines' fast path).
        Ok(if model.is_noiseless() { NoiseModel::Noiseless } else { model })
    }

    /// The single-qubit channel `p` parametrises; a bad `p` is an error naming its range.
    fn channel<T: Real>(&self, p: T) -> Result<Channel<T>> {
        match self.channel {
            ChannelKind::Depolarize => Channel::depolarize(p),
            ChannelKind::AmplitudeDamp => Channel::amplitude_damp(p),
            ChannelKind::PhaseDamp => Channel::phase_damp(p),
            ChannelKind::BitFlip => Channel::bit_flip(p),
        }
        .map_err(|_| {
            let max = if self.channel == ChannelKind::Depolarize { "0.75" } else { "1" };
            CliError(format!("noise p = {} is outside [0, {max}] for {}", self.p, self.channel))
        })
    }

    /// Validates without building.
    pub fn validate(&self) -> Result<()> {
        self.model::<f64>().map(|_| ())
    }
}

/// The estimator, written `exact`, `trajectories:R` or `shots:S[:readout=r]`.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct EstimatorSpec(pub Estimator);

impl FromStr for EstimatorSpec {
    type Err = CliError;
    fn from_str(s: &str) -> Result<Self> {
        let bad = || {
            CliError(format!("unknown estimator '{s}': allowed are exact, trajectories:R, shots:S[:readout=r] (R, S ≥ 1, r ∈ [0, 1])"))
        };
        let mut parts = s.split(':');
        let head = parts.next().unwrap_or("");
        let count = |x: Option<&str>| -> Result<u32> {
            let n: u32 = x.ok_or_else(bad)?.parse().map_err(|_| bad())?;
            if n == 0 {
                return Err(bad());
            }
            Ok(n)
        };
        let est = match head {
            "exact" => Estimator::Exact,
            "trajectories" => Estimator::Trajectories { count: count(parts.next())? },
            "shots" => {
                let c = count(parts.next())?;
                let readout = match parts.next() {
                    None => 0.0,
                    Some(r) => {
                        let v: f64 = r.strip_prefix("readout=").ok_or_else(bad)?.parse().map_err(|_| bad())?;
                        if !(0.0..=1.0).contains(&v) {
                            return Err(bad());
                        }
                        v
                    }
                };
                Estimator::Shots { count: c, readout }
            }
            _ => return Err(bad()),
        };
        if parts.next().is_some() {
            return Err(bad());
        }
        Ok(EstimatorSpec(est))
    }
}

impl fmt::Display for EstimatorSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Estimator::Exact => f.write_str("exact"),
            Estimator::Trajectories { count } => write!(f, "trajectories:{count}"),
            Estimator::Shots { count, readout: 0.0 } => write!(f, "shots:{count}"),
            Estimator::Shots { count, readout } => write!(f, "shots:{count}:readout={readout}"),
        }
    }
}

impl TryFrom<String> for EstimatorSpec {
    type Error = CliError;
    fn try_from(s: String) -> Result<Self> {
        s.parse()
    }
}

impl From<EstimatorSpec> for String {
    fn from(e: EstimatorSpec) -> String {
        e.to_string()
    }
}

/// Scalar precision of the simulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// f32.
    F32,
    /// f64.
    #[default]
    F64,
}

impl FromStr for Precision {
    type Err = CliError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "f32" => Ok(Precision::F32),
            "f64" => Ok(Precision::F64),
            _ => bail!("unknown precision '{s}': allowed are f32, f64"),
        }
    }
}

impl fmt::Display for Precision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimators_round_trip() {
        for s in ["exact", "trajectories:100", "shots:1000", "shots:10:readout=0.02"] {
            assert_eq!(s.parse::<EstimatorSpec>().unwrap().to_string(), s);
        }
        for s in ["", "exact:1", "trajectories", "trajectories:0", "shots:x", "shots:5:readout=2", "shots:5:foo"] {
            let e = s.parse::<EstimatorSpec>().unwrap_err();
            assert!(e.0.contains("allowed are"), "{s}: {e}");
        }
    }

    #[test]
    fn noise_ranges_are_named() {
        let bad = NoiseSpec { p: 0.8, ..NoiseSpec::NONE };
        assert_eq!(bad.validate().unwrap_err().0, "noise p = 0.8 is outside [0, 0.75] for depolarize");
        assert_eq!(NoiseSpec::NONE.model::<f64>().unwrap(), NoiseModel::Noiseless);
        let ok = NoiseSpec { p: 0.003, placement: Placement::PerGate, channel: ChannelKind::AmplitudeDamp };
        assert!(matches!(ok.model::<f32>().unwrap(), NoiseModel::PerGate { .. }));
        let hw = |p| NoiseSpec { p, placement: Placement::Hardware, channel: ChannelKind::PhaseDamp };
        assert_eq!(hw(2.0).model::<f64>().unwrap(), NoiseModel::hardware(2.0).unwrap());
        assert_eq!(hw(0.0).model::<f32>().unwrap(), NoiseModel::Noiseless);
        let e = hw(94.0).validate().unwrap_err().0;
        assert!(e.starts_with("noise p = 94 is outside [0, 93.75] for placement hardware"), "{e}");
        assert_eq!("hardware".parse::<Placement>().unwrap().to_string(), "hardware");
        assert!("hw".parse::<Placement>().unwrap_err().0.ends_with("allowed are per-moment, per-gate, hardware"));
        assert_eq!((Placement::Hardware.level(0.25), Placement::PerMoment.level(0.5)), ("×0.25".into(), "50".into()));
    }
}
