//! `decohere._native`: the Rust half of the Python package. Python's `decohere` package wraps these classes
//! (argument checking with NumPy, Gymnasium spaces and wrappers, the training loop, Optuna); everything
//! numerical happens here, in the same runner and core code as the `decohere` CLI, so the same seed gives
//! the same bits from either.
#![forbid(unsafe_code)]

mod agent;
mod cli;
mod env;
mod errors;
mod model;
mod worker;

use pyo3::prelude::*;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<agent::Agent>()?;
    m.add_class::<env::Env>()?;
    m.add_class::<env::VecEnv>()?;
    m.add_class::<model::Model>()?;
    m.add_function(wrap_pyfunction!(env::env_names, m)?)?;
    m.add_function(wrap_pyfunction!(env::env_seed, m)?)?;
    m.add_function(wrap_pyfunction!(env::eval_env_seed, m)?)?;
    m.add_function(wrap_pyfunction!(cli::cli, m)?)?;
    m.add_function(wrap_pyfunction!(cli::presets, m)?)?;
    m.add_function(wrap_pyfunction!(cli::preset_config, m)?)?;
    m.add_function(wrap_pyfunction!(cli::isa, m)?)?;
    m.add_function(wrap_pyfunction!(cli::select_isa, m)?)?;
    Ok(())
}
