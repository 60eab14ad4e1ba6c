//! The boundary's errors: every refusal of the runner or the core is one line, raised as `ValueError`.

use decohere::error::CliError;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::PyErr;

/// The runner's one-line message as a Python `ValueError`.
pub fn value_error(e: CliError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A one-line message of our own as a `ValueError`.
pub fn bad(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// A call that did not come back (a panic on the object's thread): never the caller's fault.
pub fn internal(what: &str) -> PyErr {
    PyRuntimeError::new_err(crate::worker::gone(what))
}

/// Converts the runner's result.
pub trait OrValueError<T> {
    /// `Err(CliError)` → `ValueError`.
    fn py(self) -> Result<T, PyErr>;
}

impl<T> OrValueError<T> for Result<T, CliError> {
    fn py(self) -> Result<T, PyErr> {
        self.map_err(value_error)
    }
}

impl<T> OrValueError<T> for Result<T, decohere_core::Error> {
    fn py(self) -> Result<T, PyErr> {
        self.map_err(|e| value_error(CliError::from(e)))
    }
}
