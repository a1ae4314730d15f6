//! The config's schema for Python: every key with its unit, default, allowed values and
//! meaning (what `prehension-rs config --doc` prints), and the memory bound on genomes.

use prehension_core::config;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// Every config key as a dict of strings: `section`, `section_meaning`, `key` (dotted),
/// `name`, `unit`, `default` (TOML), `allowed` and `meaning`, sections in config order.
#[pyfunction]
pub fn config_schema(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let list = PyList::empty(py);
    for k in config::schema() {
        let d = PyDict::new(py);
        d.set_item("section", k.section)?;
        d.set_item("section_meaning", k.section_meaning)?;
        d.set_item("key", format!("{}.{}", k.section, k.name))?;
        d.set_item("name", k.name)?;
        d.set_item("unit", k.unit)?;
        d.set_item("default", k.default)?;
        d.set_item("allowed", k.allowed)?;
        d.set_item("meaning", k.meaning)?;
        list.append(d)?;
    }
    Ok(list)
}

/// The most genomes of `n_params` genes one population or batch may hold: their decoded
/// parameters (8-byte floats) take at most 2 GiB; 0 for genomes too long to count (beyond
/// `usize`). A `ConfigError` for an `n_params` that is not an integer >= 0 (a Python int or
/// anything with `__index__`, not a bool).
#[pyfunction]
pub fn max_genomes(n_params: &Bound<'_, PyAny>) -> PyResult<usize> {
    let refused = || -> PyResult<PyErr> {
        Ok(crate::errors::ConfigError::new_err(format!(
            "n_params must be an integer >= 0, got {}",
            crate::args::value_and_kind(n_params)
        )))
    };
    if n_params.is_instance_of::<pyo3::types::PyBool>() {
        return Err(refused()?);
    }
    let Ok(index) = n_params.py().import("operator")?.call_method1("index", (n_params,)) else {
        return Err(refused()?);
    };
    match index.extract::<usize>() {
        Ok(n) => Ok(config::max_genomes(n)),
        Err(_) if index.ge(0)? => Ok(0),
        Err(_) => Err(refused()?),
    }
}
