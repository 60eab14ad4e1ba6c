#![no_std]
#![deny(missing_docs)]
// Unsafe code is refused everywhere but in `fast::isa`, which needs it for CPUID and for calling kernels
// compiled with wider vector instructions than the build's baseline.
#![deny(unsafe_code)]
// Numeric kernels index several arrays by one loop variable; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]
//! decohere-core: noisy variational quantum circuits simulated exactly, differentiated exactly, and trained
//! as deep-Q and policy-gradient (REINFORCE, A2C, PPO) agents, without allocation.
//!
//! Qubit 0 is the most significant bit of a basis index (Cirq's order); channels follow Cirq's conventions.

/// Runs `$body` with the const `$M` equal to the qubit bit `$m` when it is small (where loop overheads would
/// dominate), 0 (meaning: use the runtime value) otherwise. Shared by the compiled engines' block kernels and
/// the statevector's pair kernels (`sim::amplitude_pairs`); defined before the modules so they all see it. A
/// bit is below the dimension `$D`, so the arms for bits that cannot occur are left out at compile time
/// (`const` guards: the compiler does not instantiate them), which spares the small circuits four of the six
/// copies of each kernel.
macro_rules! by_mask {
    ($m:expr, $M:ident, $D:ident, $body:expr) => {
        match $m {
            1 => {
                const $M: usize = 1;
                $body
            }
            2 if const { 2 < $D } => {
                const $M: usize = 2;
                $body
            }
            4 if const { 4 < $D } => {
                const $M: usize = 4;
                $body
            }
            8 if const { 8 < $D } => {
                const $M: usize = 8;
                $body
            }
            16 if const { 16 < $D } => {
                const $M: usize = 16;
                $body
            }
            _ => {
                const $M: usize = 0;
                $body
            }
        }
    };
}

// The layers, bottom to top: each module uses only the ones before it (`core/tests/layers.rs` checks it).
// The comments keep rustfmt from sorting the list alphabetically.

// What a caller can get wrong.
pub mod error;

// States, gates, channels, circuits and how they run.
pub mod sim;

// Exact gradients: reverse-mode tapes, parameter shift.
pub mod grad;

// Compiled engines, equal to the tapes and faster.
#[cfg(feature = "fast")]
pub mod fast;

// Differentiable models: observation -> outputs with an exact vector-Jacobian product.
pub mod model;

// The environment interface, in Gymnasium's shapes.
pub mod env;

// Optimiser, buffers and agents.
pub mod learn;

pub use env::{ContinuousEnvironment, EnvError, Environment, Step};
pub use error::{Error, Result};
pub use grad::TrajectoryTape;
pub use learn::a2c::{A2c, A2cConfig};
pub use learn::adam::{Adam, AdamConfig};
pub use learn::c51::{C51Config, C51};
pub use learn::categorical::Categorical;
pub use learn::dqn::{Dqn, DqnConfig, EpisodeStats, Exploration, Loss, TargetUpdate};
pub use learn::gaussian::Gaussian;
pub use learn::head::{GaussianHead, PolicyHead};
pub use learn::off_policy::OffPolicyAgent;
pub use learn::on_policy::{run_episode, OnPolicyAgent};
pub use learn::ppo::{Horizon, Ppo, PpoConfig};
pub use learn::prioritized::{PrioritizedConfig, PrioritizedReplay};
pub use learn::reinforce::{Reinforce, ReinforceConfig};
pub use learn::replay::{ReplayBuffer, Transition};
pub use learn::rollout::{Rollout, RolloutStep};
pub use learn::sampler::{ReplaySampler, UniformReplay};
pub use learn::state::{Resumable, StateVisitor};
pub use learn::value_support::ValueSupport;
pub use model::dense_head::DenseHead;
pub use model::mlp::{Activation, Mlp, MlpShape};
pub use model::readout::Readout;
pub use model::scaled_input::ScaledInput;
pub use model::vqc::Vqc;
pub use model::{Model, ParamGroup};
pub use sim::channel::Channel;
pub use sim::circuit::{Angle, Circuit, Op};
pub use sim::density_matrix::DensityMatrix;
pub use sim::encoding::Encoding;
pub use sim::estimator::Estimator;
pub use sim::gate::{Gate, GateKind};
pub use sim::hardware_noise::HardwareNoise;
pub use sim::hqc::Hqc;
pub use sim::noise::NoiseModel;
pub use sim::pauli::PauliString;
pub use sim::problem::Problem;
pub use sim::real::Real;
pub use sim::reupload::Reupload;
pub use sim::state::QuantumState;
pub use sim::statevector::StateVector;
pub use sim::vqc_shape::VqcShape;
