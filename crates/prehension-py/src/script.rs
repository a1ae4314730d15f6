//! `run_ceiling`: the scripted controller of the body's ceiling, with numpy out.

use prehension_core::script::{
    record_ceiling as core_record_ceiling, run_ceiling as core_run_ceiling,
};
use prehension_core::trial::TrialOutcome;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::args;
use crate::config::config_arg;
use crate::errors::{to_py, GenomeError};
use crate::evaluator::{outcome_arrays, trace_dict};

/// Runs the ceiling's scripted controller on every trial of the config (GIL released) and
/// returns one array per outcome field, one entry per trial.
#[pyfunction]
pub fn run_ceiling<'py>(
    py: Python<'py>,
    config_toml: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = config_arg(config_toml)?;
    let trials: Vec<TrialOutcome> = py.detach(move || core_run_ceiling(&cfg)).map_err(to_py)?;
    let n = trials.len();
    outcome_arrays(py, &trials, &[n])
}

/// Every control step of trial `trial` of the ceiling's scripted controller, as
/// `Evaluator.record` gives a genome's (motor outputs 0).
#[pyfunction]
pub fn record_ceiling<'py>(
    py: Python<'py>,
    config_toml: &Bound<'py, PyAny>,
    trial: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = config_arg(config_toml)?;
    let allowed = "must be an integer >= 0";
    let trial = args::int_in(trial, "trial", (0, i64::MAX), allowed, GenomeError::new_err)?;
    let trial = usize::try_from(trial).map_err(|_| GenomeError::new_err(allowed))?;
    let trace = py.detach(move || core_record_ceiling(&cfg, trial)).map_err(to_py)?;
    trace_dict(py, trace)
}
