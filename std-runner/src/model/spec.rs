//! A model's shape as a user writes it: a VQC of some shape or a small MLP, with the defaults of seed 003.

use super::capacity::{MAX_LAYERS, MAX_VQC_QUBITS, MLP_MAX_INPUTS, MLP_WIDTH};
use super::ModelKind;
use crate::bail;
use crate::error::Result;
use decohere_core::{Activation, Encoding, PauliString};
use serde::{Deserialize, Serialize};

/// A model description (today both are Q-functions: one output per action).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum ModelSpec {
    /// The re-uploading VQC: qubits = observation length.
    Vqc {
        /// Re-uploading layers L (seed 003: 5).
        #[serde(default = "default_layers")]
        layers: usize,
        /// Input squashing.
        #[serde(default)]
        encoding: Encoding,
        /// One Pauli string per action; empty picks the default for the environment's shape.
        #[serde(default)]
        observables: Vec<String>,
    },
    /// The constrained classical baseline.
    Mlp {
        /// Hidden widths (one or two; seed 003: [13], or [9, 4] on CartPole).
        #[serde(default = "default_hidden")]
        hidden: Vec<usize>,
        /// Hidden nonlinearity.
        #[serde(default)]
        activation: Activation,
    },
}

fn default_layers() -> usize {
    5
}
fn default_hidden() -> Vec<usize> {
    vec![13]
}

impl ModelSpec {
    /// Seed 003's VQC: 5 layers, tanh, default observables.
    pub fn vqc() -> Self {
        ModelSpec::Vqc { layers: 5, encoding: Encoding::Tanh, observables: vec![] }
    }
    /// Seed 003's constrained baseline: one hidden layer of 13 tanh units.
    pub fn mlp() -> Self {
        ModelSpec::Mlp { hidden: vec![13], activation: Activation::Tanh }
    }

    /// Which kind of model this is.
    pub fn kind(&self) -> ModelKind {
        match self {
            ModelSpec::Vqc { .. } => ModelKind::Vqc,
            ModelSpec::Mlp { .. } => ModelKind::Mlp,
        }
    }

    /// The default shape of a kind (seed 003's).
    pub fn default_for(kind: ModelKind) -> Self {
        match kind {
            ModelKind::Vqc => ModelSpec::vqc(),
            ModelKind::Mlp => ModelSpec::mlp(),
        }
    }

    /// Checks the shape against an environment's observation length and action count.
    pub fn validate(&self, inputs: usize, actions: usize) -> Result<()> {
        match self {
            ModelSpec::Vqc { layers, .. } => {
                if *layers == 0 || *layers > MAX_LAYERS {
                    bail!("layers = {layers} is not allowed: use 1..={MAX_LAYERS}");
                }
                if !(1..=MAX_VQC_QUBITS).contains(&inputs) {
                    bail!(
                        "a VQC needs one qubit per observation value: {inputs} qubits asked for, 1..={} are compiled in",
                        MAX_VQC_QUBITS
                    );
                }
                let obs = self.observables(inputs, actions)?;
                if obs.len() != actions {
                    bail!("{} observables given for {actions} actions: give one per action", obs.len());
                }
            }
            ModelSpec::Mlp { hidden, .. } => {
                if hidden.is_empty() || hidden.len() > 2 || hidden.iter().any(|&h| h == 0 || h > MLP_WIDTH) {
                    bail!("hidden = {hidden:?} is not allowed: one or two layers of 1..={} units", MLP_WIDTH);
                }
                if inputs > MLP_MAX_INPUTS {
                    bail!("{inputs} inputs: the MLP is compiled for at most {}", MLP_MAX_INPUTS);
                }
            }
        }
        Ok(())
    }

    /// The observables: as given, or the default — Z-products over equal groups of qubits when the qubits
    /// split evenly into one group per action (CartPole: Z0Z1, Z2Z3; Acrobot: Z0Z1, Z2Z3, Z4Z5), otherwise
    /// Z on qubit a for action a (FrozenLake and GridWorlds: Z0…Z3).
    pub fn observables(&self, qubits: usize, actions: usize) -> Result<Vec<PauliString>> {
        let ModelSpec::Vqc { observables, .. } = self else { return Ok(vec![]) };
        if !observables.is_empty() {
            return observables
                .iter()
                .map(|s| {
                    let p = PauliString::parse(s).map_err(|_| {
                        crate::error::CliError(format!(
                            "observable '{s}' is not a Pauli string: write letters X, Y, Z each followed by a qubit index, e.g. Z0Z1"
                        ))
                    })?;
                    if p.min_qubits() > qubits {
                        bail!("observable '{s}' names qubit {} but the circuit has {qubits} qubits", p.min_qubits() - 1);
                    }
                    Ok(p)
                })
                .collect();
        }
        if actions == 0 || actions > qubits {
            bail!("{actions} actions on {qubits} qubits: give the observables explicitly (one per action)");
        }
        let group = qubits / actions;
        if qubits.is_multiple_of(actions) && group > 1 {
            Ok((0..actions)
                .map(|a| PauliString::z_product(&(a * group..(a + 1) * group).collect::<Vec<_>>()).unwrap_or_default())
                .collect())
        } else {
            Ok((0..actions).map(PauliString::z).collect())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_observables_follow_seed_003() {
        let s = |v: Vec<PauliString>| v.iter().map(|p| p.to_string()).collect::<Vec<_>>();
        assert_eq!(s(ModelSpec::vqc().observables(4, 2).unwrap()), ["Z0Z1", "Z2Z3"]);
        assert_eq!(s(ModelSpec::vqc().observables(4, 4).unwrap()), ["Z0", "Z1", "Z2", "Z3"]);
        assert_eq!(s(ModelSpec::vqc().observables(6, 3).unwrap()), ["Z0Z1", "Z2Z3", "Z4Z5"]);
        assert_eq!(s(ModelSpec::vqc().observables(7, 4).unwrap()), ["Z0", "Z1", "Z2", "Z3"]);
    }

    #[test]
    fn bad_shapes_are_named() {
        let e = ModelSpec::Vqc { layers: 0, encoding: Encoding::Tanh, observables: vec![] }.validate(4, 2).unwrap_err();
        assert!(e.0.contains("layers = 0"), "{e}");
        let e = ModelSpec::vqc().validate(64, 4).unwrap_err();
        assert!(e.0.contains("64 qubits"), "{e}");
        let e = ModelSpec::Vqc { layers: 5, encoding: Encoding::Tanh, observables: vec!["Q1".into()] }
            .validate(4, 1)
            .unwrap_err();
        assert!(e.0.contains("'Q1'"), "{e}");
    }
}
