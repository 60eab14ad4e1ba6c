//! Simulation: scalars, complex numbers, gates, channels and noise models, circuits, statevectors and density
//! matrices, measurement and Pauli trajectories. Nothing here knows about gradients, models or agents.

mod amplitude_pairs;
pub mod channel;
pub mod circuit;
pub mod complex;
pub mod density_matrix;
pub mod encoding;
pub mod estimator;
pub mod gate;
pub mod hardware_noise;
pub mod hqc;
pub mod measure;
pub mod noise;
pub mod pauli;
pub mod problem;
pub mod real;
pub mod reupload;
pub mod rng;
pub mod state;
pub mod statevector;
pub mod trajectory;
pub mod vqc_shape;
