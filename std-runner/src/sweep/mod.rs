//! Noise sweeps, the main job: a grid of cells env × agent × p × placement × estimator × seed, each trained
//! under noise and evaluated, run in parallel, resumable, shardable, and summarised into tables and plots.
//!
//! ```text
//! SweepConfig ──plan──► [Cell] ──run (rayon)──► runs.jsonl ──summary──► summary.md, summary.csv, plots
//! ```

pub mod cli;
pub mod config;
pub mod plan;
pub mod presets;
pub mod run;
pub mod summary;

pub use config::{SweepConfig, Task};
pub use plan::{Cell, CellKey};
pub use run::{CellResult, RunLine};
