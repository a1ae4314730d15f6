//! The Python exception tree and the one conversion from the core's error enum.
//!
//! `PrehensionError` is the base of every error the package raises; `ConfigError` and
//! `GenomeError` subclass it. The core's `CoreError::Index` (a trial index out of range)
//! becomes a `GenomeError`: it is always a bad argument to an evaluator call, and one class
//! per bad-argument kind keeps the tree as small as `_native.pyi` documents it.

use prehension_core::CoreError;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::PyErr;

create_exception!(
    prehension_rs._native,
    PrehensionError,
    PyException,
    "Base class of every error raised by prehension_rs."
);
create_exception!(
    prehension_rs._native,
    ConfigError,
    PrehensionError,
    "A config key is unknown, of the wrong type or out of its allowed range."
);
create_exception!(
    prehension_rs._native,
    GenomeError,
    PrehensionError,
    "A population or parameter array has the wrong dtype, shape or values."
);

/// The Python exception for a core error, with the core's one-line message.
pub fn to_py(err: CoreError) -> PyErr {
    let message = err.to_string();
    match err {
        CoreError::Config(_) => ConfigError::new_err(message),
        CoreError::Genome(_) | CoreError::Index(_) => GenomeError::new_err(message),
    }
}
