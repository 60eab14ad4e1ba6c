#![no_std]
#![deny(missing_docs)]
// Numeric kernels index several arrays by one loop variable; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]
//! decohere-core: noisy variational quantum circuits simulated exactly, differentiated exactly, and trained
//! as deep-Q agents, without allocation.
//!
//! Qubit 0 is the most significant bit of a basis index (Cirq's order); channels follow Cirq's conventions.

pub mod adam;
pub mod channel;
pub mod circuit;
pub mod complex;
pub mod density_matrix;
pub mod dqn;
pub mod encoding;
pub mod env;
pub mod error;
pub mod estimator;
#[cfg(feature = "fast")]
pub mod fast;
pub mod gate;
pub mod gradient;
pub mod measure;
pub mod mlp;
pub mod noise;
pub mod pauli;
pub mod qfunction;
pub mod real;
pub mod replay;
pub mod reupload;
pub mod rng;
pub mod shift;
pub mod simulate;
pub mod state;
pub mod statevector;
pub mod trajectory;
pub mod trajectory_tape;
pub mod vqc;

pub use adam::{Adam, AdamConfig};
pub use channel::Channel;
pub use circuit::{Angle, Circuit, Op};
pub use density_matrix::DensityMatrix;
pub use dqn::{Dqn, DqnConfig, EpisodeStats, Exploration, Loss, TargetUpdate};
pub use encoding::Encoding;
pub use env::{EnvError, Environment, Step};
pub use error::{Error, Result};
pub use estimator::Estimator;
pub use gate::{Gate, GateKind};
pub use mlp::{Activation, Mlp, MlpShape};
pub use noise::NoiseModel;
pub use pauli::PauliString;
pub use qfunction::{ParamGroup, QFunction};
pub use real::Real;
pub use replay::{ReplayBuffer, Transition};
pub use reupload::Reupload;
pub use state::QuantumState;
pub use statevector::StateVector;
pub use trajectory_tape::TrajectoryTape;
pub use vqc::Vqc;
