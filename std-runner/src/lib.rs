//! decohere: Gymnasium-compatible environments, training, evaluation, checkpoints and noise sweeps for the
//! noise-aware agents of `decohere-core`.
//!
//! A run is environment × algorithm × model × noise × estimator × seed. Modules, lower ones first (each uses
//! only those above it in this list):
//!
//! ```text
//! error, io, seeds, spec    one-line errors, whole files, named RNG streams, noise / estimator / precision
//! provenance                which commit, command and machine produced a result
//! envs                      the environment registry (EnvSpec, AnyEnv) and each environment's file
//! model                     the model registry (ModelKind, ModelSpec), one file per model kind, capacities
//! agent                     the Agent trait, the algorithm registry (Algo), the boundary, one file per algorithm
//! config, presets           TrainConfig (one run), the named training presets
//! eval, train, checkpoint   greedy evaluation, the training loop, the checkpoint file
//! resume                    the training state file (resuming a killed run to the same bits)
//! sweep, plot, bench, cli   the main job, its charts, speed measurements, the command line
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod agent;
pub mod bench;
pub mod checkpoint;
pub mod cli;
pub mod config;
pub mod envs;
pub mod error;
pub mod eval;
pub mod io;
pub mod model;
pub mod plot;
pub mod presets;
pub mod provenance;
pub mod resume;
pub mod seeds;
pub mod spec;
pub mod sweep;
pub mod train;
