//! The three estimators of `⟨O⟩` a noisy model can train and act with.

/// How expectations (and their gradients) are computed under noise.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Estimator {
    /// The density matrix: no sampling error, only the channel's bias. Gradients by exact reverse mode.
    #[default]
    Exact,
    /// The mean of `count` stochastic statevector runs, each exact (TensorFlow Quantum's NoisyPQC).
    /// Gradients: the mean of the exact adjoint gradients of the same trajectories (Pauli noise only).
    Trajectories {
        /// Trajectories per expectation.
        count: u32,
    },
    /// `count` measurement shots of each observable from the exact noisy state, each bit flipped with
    /// probability `readout`. Gradients by the parameter-shift rule with shot estimates, as on hardware.
    Shots {
        /// Shots per expectation.
        count: u32,
        /// Readout bit-flip probability.
        readout: f64,
    },
}
