//! The circuit families a VQC can be built on, behind one type: seed 003's re-uploading circuit and seed 002's
//! hybrid circuit. Each knows its qubits, its parameter blocks in order and how to build itself; the engines
//! only ever see the built [`Circuit`].

use crate::error::Result;
use crate::sim::circuit::Circuit;
use crate::sim::hqc::Hqc;
use crate::sim::reupload::Reupload;
use crate::Real;
use heapless::Vec;

/// A VQC's circuit: which family, with its shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum VqcShape {
    /// Seed 003's (and the TensorFlow Quantum tutorial's) data re-uploading circuit; parameters λ, θ.
    Reupload(Reupload),
    /// Seed 002's hybrid circuit with all-to-all parameterised CZs; parameters λ, φ, θ.
    Hqc(Hqc),
}

impl From<Reupload> for VqcShape {
    fn from(r: Reupload) -> Self {
        VqcShape::Reupload(r)
    }
}

impl From<Hqc> for VqcShape {
    fn from(h: Hqc) -> Self {
        VqcShape::Hqc(h)
    }
}

/// The most parameter blocks a circuit family has (λ, φ, θ).
pub const MAX_CIRCUIT_BLOCKS: usize = 3;

impl VqcShape {
    /// Number of qubits (= observation length).
    pub fn qubits(&self) -> usize {
        match self {
            VqcShape::Reupload(r) => r.qubits,
            VqcShape::Hqc(h) => h.qubits,
        }
    }
    /// Number of layers.
    pub fn layers(&self) -> usize {
        match self {
            VqcShape::Reupload(r) => r.layers,
            VqcShape::Hqc(h) => h.layers,
        }
    }
    /// Number of circuit parameters.
    pub fn param_len(&self) -> usize {
        match self {
            VqcShape::Reupload(r) => r.param_len(),
            VqcShape::Hqc(h) => h.param_len(),
        }
    }
    /// The parameter blocks `(name, length)` in their order in the parameter vector: `lambda`, `theta` for the
    /// re-uploading circuit; `lambda`, `phi`, `theta` for the HQC.
    pub fn blocks(&self) -> Vec<(&'static str, usize), MAX_CIRCUIT_BLOCKS> {
        match self {
            VqcShape::Reupload(r) => Vec::from_array([("lambda", r.lambda_len()), ("theta", r.theta_len())]),
            VqcShape::Hqc(h) => {
                Vec::from_array([("lambda", h.lambda_len()), ("phi", h.phi_len()), ("theta", h.theta_len())])
            }
        }
    }
    /// Number of moments (where per-moment noise acts).
    pub fn moment_count(&self) -> usize {
        match self {
            VqcShape::Reupload(r) => r.moment_count(),
            VqcShape::Hqc(h) => h.moment_count(),
        }
    }
    /// Number of gates.
    pub fn gate_count(&self) -> usize {
        match self {
            VqcShape::Reupload(r) => r.gate_count(),
            VqcShape::Hqc(h) => h.gate_count(),
        }
    }
    /// Builds the circuit (see [`Reupload::build`] and [`Hqc::build`]).
    pub fn build<T: Real, const CAP: usize>(&self) -> Result<Circuit<T, CAP>> {
        match self {
            VqcShape::Reupload(r) => r.build(),
            VqcShape::Hqc(h) => h.build(),
        }
    }
}
