//! `run_ceiling`: the scripted controller of the body's ceiling, with numpy out.

use numpy::IntoPyArray;
use prehension_core::script::{
    record_ceiling as core_record_ceiling, run_ceiling as core_run_ceiling,
};
use prehension_core::trial::TrialOutcome;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::args;
use crate::config::config_arg;
use crate::errors::{to_py, GenomeError};
use crate::evaluator::trace_dict;

/// Runs the ceiling's scripted controller on every trial of the config (GIL released) and
/// returns one array per outcome field, one entry per trial.
#[pyfunction]
pub fn run_ceiling<'py>(
    py: Python<'py>,
    config_toml: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = config_arg(config_toml)?;
    let trials: Vec<TrialOutcome> = py.detach(move || core_run_ceiling(&cfg)).map_err(to_py)?;
    let out = PyDict::new(py);
    let col = |f: &dyn Fn(&TrialOutcome) -> f64| trials.iter().map(f).collect::<Vec<f64>>();
    out.set_item("fitness", col(&|t| t.fitness).into_pyarray(py))?;
    out.set_item("reach", col(&|t| t.reach).into_pyarray(py))?;
    out.set_item("final_height_m", col(&|t| t.final_height_m).into_pyarray(py))?;
    let ints = |f: &dyn Fn(&TrialOutcome) -> i64| trials.iter().map(f).collect::<Vec<i64>>();
    out.set_item("grasp_steps", ints(&|t| i64::from(t.grasp_steps)).into_pyarray(py))?;
    out.set_item(
        "first_grasp_step",
        ints(&|t| t.first_grasp_step.map_or(-1, i64::from)).into_pyarray(py),
    )?;
    out.set_item("longest_grasp_run", ints(&|t| i64::from(t.longest_grasp_run)).into_pyarray(py))?;
    let flags = |f: &dyn Fn(&TrialOutcome) -> bool| trials.iter().map(f).collect::<Vec<bool>>();
    out.set_item("grasped_at_end", flags(&|t| t.grasped_at_end).into_pyarray(py))?;
    out.set_item("held", flags(&|t| t.held).into_pyarray(py))?;
    out.set_item("fell", flags(&|t| t.fell).into_pyarray(py))?;
    out.set_item("diverged", flags(&|t| t.diverged).into_pyarray(py))?;
    Ok(out)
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
