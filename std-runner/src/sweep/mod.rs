//! Noise sweeps, the main job: a grid of cells env × algo × model × p × placement × estimator × seed, each trained
//! under noise and evaluated, run in parallel, resumable, shardable, and summarised into tables and plots.
//!
//! ```text
//! SweepConfig ──plan──► [Cell] ──run (rayon)──► runs.jsonl ──summary──► summary.md, summary.csv, plots
//! ```
//!
//! `record` holds the row types both `run` (which writes them) and `summary` / `cli` (which read them) use, so
//! dependencies point one way: cli → run → summary → record, plan → record.

pub mod cli;
pub mod config;
pub mod curves;
pub mod plan;
pub mod presets;
pub mod record;
pub mod run;
pub mod stats;
pub mod summary;

pub use config::{SweepConfig, Task};
pub use plan::Cell;
pub use record::{CellKey, CellResult, RunLine, TimingLine};
