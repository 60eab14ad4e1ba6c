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

/// `(selected, widest)`: the vector-instruction path the compiled engines' kernels take now, and the widest
/// this CPU runs (`baseline`, `avx2`, `avx512`).
#[pyfunction]
pub fn isa() -> (&'static str, &'static str) {
    use decohere_core::fast::isa;
    (isa::selected().name(), isa::detect().name())
}

/// Selects the kernels' path for the whole process, as the CLI's `--isa` does: `auto` (the widest this CPU
/// runs), `baseline`, `avx2` or `avx512`. Every path gives the same bits; a path this CPU lacks is refused.
#[pyfunction]
pub fn select_isa(name: &str) -> PyResult<()> {
    use decohere_core::fast::isa::{self, Isa};
    let path = match name {
        "auto" => isa::detect(),
        _ => Isa::from_name(name).ok_or_else(|| {
            let allowed: Vec<&str> = Isa::ALL.iter().map(|i| i.name()).collect();
            bad(format!("isa '{name}' is not a kernel path: allowed are auto, {}", allowed.join(", ")))
        })?,
    };
    isa::select(path).py()
}
