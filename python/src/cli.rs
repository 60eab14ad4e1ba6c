//! The `decohere` command line in-process (`decohere.cli([...])`), and the training presets.

use crate::errors::{bad, OrValueError};
use clap::error::ErrorKind;
use clap::Parser;
use pyo3::prelude::*;

/// Runs the `decohere` command with `args` (without the program name), exactly as the binary does; a
/// refusal is a `ValueError` with the binary's one-line message. The GIL is released while it runs.
#[pyfunction]
pub fn cli(py: Python<'_>, args: Vec<String>) -> PyResult<()> {
    let argv = std::iter::once("decohere".to_string()).chain(args);
    let parsed = match decohere::cli::Cli::try_parse_from(argv) {
        Ok(c) => c,
        Err(e) if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) => {
            println!("{e}");
            return Ok(());
        }
        Err(e) => {
            let text = e.to_string();
            let head = text.split("\n\n").next().unwrap_or("").trim_end();
            return Err(bad(decohere::error::single_line(head).into_owned()));
        }
    };
    py.detach(move || decohere::cli::run(parsed)).py()
}

/// `(name, description)` of every training preset.
#[pyfunction]
pub fn presets() -> Vec<(&'static str, &'static str)> {
    decohere::presets::TRAIN_PRESETS.to_vec()
}

/// A preset's whole configuration, as JSON.
#[pyfunction]
pub fn preset_config(name: &str) -> PyResult<String> {
    let cfg = decohere::presets::train_preset(name).py()?;
    serde_json::to_string(&cfg).map_err(|e| bad(format!("cannot write preset {name}: {e}")))
}
