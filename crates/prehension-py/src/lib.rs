//! The Python module `prehension_rs._native`: thin PyO3 wrappers over `prehension-core`.
//!
//! Its contract is `python/prehension_rs/_native.pyi`. Every wrapper copies its inputs out
//! of Python, releases the GIL around the core call and builds Python values after; configs
//! cross the boundary as TOML text so that the core owns the schema.

mod args;
mod arrays;
mod errors;
mod evaluator;
mod script;

use numpy::ndarray::ArrayD;
use numpy::{AllowTypeChange, IntoPyArray, PyArrayDyn, PyArrayLikeDyn};
use prehension_core::body::{ArmHand, DofRole};
use prehension_core::muscle::HillMuscle;
use prehension_core::network::{Network, N_MOTORS, N_SENSORS};
use prehension_core::Config;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::errors::{to_py, ConfigError, GenomeError, PrehensionError};

/// The paper's defaults as a complete TOML document (every key present).
#[pyfunction]
fn default_config_toml() -> String {
    Config::default().to_toml()
}

/// Validate a (partial) TOML config, fill the defaults, return the complete TOML.
#[pyfunction]
fn resolve_config(py: Python<'_>, toml_text: &str) -> PyResult<String> {
    let text = toml_text.to_owned();
    py.detach(move || Config::from_toml(&text).map(|c| c.to_toml())).map_err(to_py)
}

fn dof_kind(role: DofRole) -> &'static str {
    match role {
        DofRole::Arm(_) => "arm",
        DofRole::FingerAbduction(_)
        | DofRole::FingerMp(_)
        | DofRole::FingerPip(_)
        | DofRole::FingerDip(_) => "finger",
        DofRole::ThumbAbduction
        | DofRole::ThumbSupination
        | DofRole::ThumbMpb
        | DofRole::ThumbPip => "thumb",
    }
}

/// The model as data: DOFs with ranges and kinds, segment masses, and the counts.
#[pyfunction]
fn model_info<'py>(py: Python<'py>, toml_text: &str) -> PyResult<Bound<'py, PyDict>> {
    let cfg = Config::from_toml(toml_text).map_err(to_py)?;
    let body = ArmHand::new(&cfg);
    let network = Network::new(&cfg.network).map_err(to_py)?;
    let dofs = PyList::empty(py);
    let segments = PyList::empty(py);
    for link in &body.links {
        let dof = PyDict::new(py);
        dof.set_item("name", &link.name)?;
        dof.set_item("lo_deg", link.range[0].to_degrees())?;
        dof.set_item("hi_deg", link.range[1].to_degrees())?;
        dof.set_item("kind", dof_kind(link.role))?;
        dofs.append(dof)?;
        // Massless spacer links (between the DOFs of one joint) are not segments.
        if !link.shapes.is_empty() {
            let segment = PyDict::new(py);
            segment.set_item("name", &link.name)?;
            segment.set_item("mass_kg", link.mass_kg)?;
            segments.append(segment)?;
        }
    }
    let info = PyDict::new(py);
    info.set_item("dofs", dofs)?;
    info.set_item("segments", segments)?;
    info.set_item("total_mass_kg", body.total_mass_kg())?;
    info.set_item("n_sensors", N_SENSORS)?;
    info.set_item("n_motors", N_MOTORS)?;
    info.set_item("n_params", network.n_params())?;
    info.set_item("n_trials", cfg.trials.count)?;
    Ok(info)
}

/// Eq. 1 of the paper, T_A + T_P + T_V, broadcast over numpy arrays.
#[pyfunction]
#[pyo3(signature = (activation, length, velocity, t_max, config_toml=None))]
fn hill_muscle_force<'py>(
    py: Python<'py>,
    activation: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    length: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    velocity: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    t_max: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    config_toml: Option<&str>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let cfg = match config_toml {
        Some(text) => Config::from_toml(text).map_err(to_py)?,
        None => Config::default(),
    };
    let muscle = HillMuscle::new(&cfg.muscle);
    // Before any copy: the inputs may be broadcast views, and so may be the output's shape.
    let views = [&activation, &length, &velocity, &t_max].map(|a| a.as_array());
    for (name, a) in ["activation", "length", "velocity", "t_max"].iter().zip(&views) {
        let what = format!("{name} of shape {}", arrays::shape_str(a.shape()));
        args::check_size(Some(a.len()), 8, &what).map_err(GenomeError::new_err)?;
    }
    let shapes: Vec<&[usize]> = views.iter().map(|a| a.shape()).collect();
    if let Some(shape) = arrays::broadcast_shape(&shapes) {
        let count = shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
        let what = format!("the broadcast result of shape {}", arrays::shape_str(&shape));
        args::check_size(count, 8, &what).map_err(GenomeError::new_err)?;
    }
    let inputs: [ArrayD<f64>; 4] = views.map(|a| a.to_owned());
    let force = py
        .detach(move || arrays::broadcast_map4(&inputs, |a, x, v, t| muscle.force(a, t, x, v)))
        .map_err(PyValueError::new_err)?;
    Ok(force.into_pyarray(py))
}

/// The compiled core of prehension_rs.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("HELD_MIN_RUN_STEPS", prehension_core::trial::HELD_MIN_RUN_STEPS)?;
    m.add("PrehensionError", py.get_type::<PrehensionError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("GenomeError", py.get_type::<GenomeError>())?;
    m.add_function(wrap_pyfunction!(default_config_toml, m)?)?;
    m.add_function(wrap_pyfunction!(resolve_config, m)?)?;
    m.add_function(wrap_pyfunction!(model_info, m)?)?;
    m.add_function(wrap_pyfunction!(hill_muscle_force, m)?)?;
    m.add_function(wrap_pyfunction!(script::run_ceiling, m)?)?;
    m.add_function(wrap_pyfunction!(script::record_ceiling, m)?)?;
    m.add_class::<evaluator::PyEvaluator>()?;
    Ok(())
}
