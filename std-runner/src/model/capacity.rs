//! The largest models compiled in. The agent builder sizes its const-generic capacities from these, and
//! [`ModelSpec::validate`](super::ModelSpec::validate) refuses anything larger, so both sides read one list.

/// The most re-uploading layers (the gate and parameter capacities are sized for it).
pub const MAX_LAYERS: usize = 14;
/// The most qubits of a model with density matrices (every kind): a 10-qubit density matrix is 16 MiB in f64,
/// a 12-qubit one 256 MiB per copy, and the tapes hold several.
pub const MAX_DENSITY_QUBITS: usize = 10;
/// The most qubits a VQC may have. Past [`MAX_DENSITY_QUBITS`] it is statevector only (the core's
/// `Vqc<T, D, K, CAP, 2>`): exact when noiseless, trajectories under noise; a 16-qubit statevector is 1 MiB.
pub const MAX_VQC_QUBITS: usize = 16;
/// The widest hidden layer of an MLP (seed 004's actor-critic: 128).
pub const MLP_WIDTH: usize = 128;
/// The longest MLP input (one-hot positions of a 16×16 GridWorld).
pub const MLP_MAX_INPUTS: usize = 256;
/// The widest hidden layer of a wide MLP: up to three layers of 600, seed 001's 600-episode C51 network.
pub const MLP_WIDE_WIDTH: usize = 600;
/// The most outputs of a wide MLP: a C51 network's actions × atoms (Acrobot: 3 × 51 = 153).
pub const MLP_WIDE_OUTPUTS: usize = 256;
/// The most outputs of the small MLPs (one per action, a critic's value).
pub const MLP_OUTPUTS: usize = 8;
/// The parameter capacity every quantum-model agent is compiled for, whatever the kind and qubit count: one
/// size, so each algorithm is compiled once per precision for all of them rather than once per circuit (each
/// kind asserts its largest circuit fits). The largest is the 10-qubit HQC's 1 366.
pub const QUANTUM_PARAMS: usize = 1_366;
