//! decohere: Gymnasium-compatible environments, training, evaluation, checkpoints and noise sweeps for the
//! noise-aware VQC agents of `decohere-core`.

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
pub mod spec;
pub mod sweep;
pub mod train;
