//! The Python module `prehension_rs._native`: thin PyO3 wrappers over `prehension-core`.
//!
//! Its contract is `python/prehension_rs/_native.pyi`. Every wrapper copies its inputs out
//! of Python, releases the GIL around the core call and builds Python values after. A config
//! crosses as one [`config::PyConfig`] object, parsed and validated once by the core.

mod args;
mod arrays;
mod config;
mod errors;
mod evaluator;
mod schema;
mod script;

use numpy::ndarray::{ArrayD, Zip};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayDyn, PyArrayLikeDyn, PyUntypedArrayMethods};
use prehension_core::body::{ArmHand, DofRole, Shape, TouchPart};
use prehension_core::config::ObjectKind;
use prehension_core::muscle::HillMuscle;
use prehension_core::network::{Network, N_MOTORS, N_SENSORS, SENSOR_GROUPS};
use prehension_core::trial::{trial_kind, trial_setup};
use prehension_core::world::TABLE_HALF_THICKNESS_M;
use prehension_core::Config;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::errors::{to_py, ConfigError, GenomeError, PrehensionError};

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

/// A link's collider shape as a dict: its kind and sizes (zero-posture world frame, m).
fn shape_dict<'py>(py: Python<'py>, shape: &Shape) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match shape {
        Shape::Ball { centre, radius } => {
            d.set_item("kind", "ball")?;
            d.set_item("centre_m", centre.to_vec())?;
            d.set_item("radius_m", radius)?;
        }
        Shape::Capsule { a, b, radius } => {
            d.set_item("kind", "capsule")?;
            d.set_item("a_m", a.to_vec())?;
            d.set_item("b_m", b.to_vec())?;
            d.set_item("radius_m", radius)?;
        }
        Shape::Cuboid { centre, half, rot_y } => {
            d.set_item("kind", "cuboid")?;
            d.set_item("centre_m", centre.to_vec())?;
            d.set_item("half_m", half.to_vec())?;
            d.set_item("rot_y_rad", rot_y)?;
        }
        Shape::Ellipsoid { centre, radii } => {
            d.set_item("kind", "ellipsoid")?;
            d.set_item("centre_m", centre.to_vec())?;
            d.set_item("radii_m", radii.to_vec())?;
        }
    }
    Ok(d)
}

/// The link tree, the DOFs and the segments of the body as dicts (see `model_info`).
fn body_lists<'py>(
    py: Python<'py>,
    body: &ArmHand,
) -> PyResult<(Bound<'py, PyList>, Bound<'py, PyList>, Bound<'py, PyList>)> {
    let dofs = PyList::empty(py);
    let segments = PyList::empty(py);
    let links = PyList::empty(py);
    for link in &body.links {
        let entry = PyDict::new(py);
        entry.set_item("name", &link.name)?;
        entry.set_item("parent", link.parent)?;
        entry.set_item("anchor_m", link.anchor.to_vec())?;
        entry.set_item("axis", link.axis.to_vec())?;
        let shapes = PyList::empty(py);
        for shape in &link.shapes {
            shapes.append(shape_dict(py, shape)?)?;
        }
        entry.set_item("shapes", shapes)?;
        entry.set_item("in_hand", link.in_hand)?;
        let touch = match link.touch {
            TouchPart::Sensor(k) => Some(k),
            TouchPart::Arm => None,
        };
        entry.set_item("touch_sensor", touch)?;
        links.append(entry)?;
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
    Ok((links, dofs, segments))
}

/// The scene's geometry and each trial's object as a dict (see `model_info`).
fn scene_dict<'py>(py: Python<'py>, cfg: &Config, body: &ArmHand) -> PyResult<Bound<'py, PyDict>> {
    let palm = body.links.iter().find(|l| l.role == DofRole::Arm(6)).map(|l| l.name.clone());
    let scene = PyDict::new(py);
    scene.set_item("table_top_z_m", cfg.scene.table_top_z_m)?;
    scene.set_item("table_half_thickness_m", TABLE_HALF_THICKNESS_M)?;
    scene.set_item("table_centre_xy_m", cfg.scene.table_centre_xy_m.to_vec())?;
    scene.set_item("table_half_extents_m", cfg.scene.table_half_extents_m.to_vec())?;
    scene.set_item("palm_link", palm)?;
    // Each trial's object as the core resolves it (`trials.objects` cycled, a
    // `scene.test_object` in their place), and its own training object (`kind`): Python
    // draws and labels these, never re-derives them.
    let objects = PyList::empty(py);
    for index in 0..cfg.trials.count {
        let (_, spec) = trial_setup(cfg, index);
        let object = PyDict::new(py);
        let kind = match trial_kind(cfg, index) {
            ObjectKind::Sphere => "sphere",
            ObjectKind::Cylinder => "cylinder",
        };
        object.set_item("kind", kind)?;
        object.set_item("name", &spec.name)?;
        object.set_item("shape", spec.shape.name())?;
        object.set_item("size_m", spec.size_m)?;
        objects.append(object)?;
    }
    scene.set_item("trial_objects", objects)?;
    Ok(scene)
}

/// The model as data: DOFs with ranges and kinds, segment masses, the link tree (parents,
/// shapes), the sensor layout, the scene's geometry and each trial's object, and the counts.
#[pyfunction]
fn model_info<'py>(py: Python<'py>, toml_text: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let cfg = config::config_arg(toml_text)?;
    let body = ArmHand::new(&cfg);
    let network = Network::new(&cfg.network).map_err(to_py)?;
    let (links, dofs, segments) = body_lists(py, &body)?;
    let sensors = PyList::empty(py);
    for group in SENSOR_GROUPS {
        let entry = PyDict::new(py);
        entry.set_item("name", group.name)?;
        entry.set_item("offset", group.offset)?;
        entry.set_item("size", group.channels.len())?;
        entry.set_item("channels", group.channels.to_vec())?;
        sensors.append(entry)?;
    }
    let scene = scene_dict(py, &cfg, &body)?;
    let info = PyDict::new(py);
    info.set_item("links", links)?;
    info.set_item("sensors", sensors)?;
    info.set_item("scene", scene)?;
    info.set_item("dofs", dofs)?;
    info.set_item("segments", segments)?;
    info.set_item("total_mass_kg", body.total_mass_kg())?;
    info.set_item("n_sensors", N_SENSORS)?;
    info.set_item("n_motors", N_MOTORS)?;
    info.set_item("n_params", network.n_params())?;
    info.set_item("n_trials", cfg.trials.count)?;
    Ok(info)
}

/// Eq. 1's input `name` as a float64 array: ConfigError naming it, with numpy's reason,
/// for a value that is not numbers (numpy's ValueError or TypeError would name neither).
fn numbers<'py>(
    name: &str,
    value: &Bound<'py, PyAny>,
) -> PyResult<PyArrayLikeDyn<'py, f64, AllowTypeChange>> {
    let py = value.py();
    let array: PyArrayLikeDyn<'py, f64, AllowTypeChange> =
        value.extract().map_err(|e: PyErr| {
            if e.is_instance_of::<PyValueError>(py) || e.is_instance_of::<PyTypeError>(py) {
                let why = e.value(py).to_string();
                let why = why.split_whitespace().collect::<Vec<_>>().join(" ");
                ConfigError::new_err(format!(
                    "{name}: must be a number or an array of numbers ({why})"
                ))
            } else {
                e
            }
        })?;
    // numpy allows 64 dimensions, the ndarray view at most 32 (it would panic).
    if array.ndim() > MAX_VIEW_DIMS {
        return Err(ConfigError::new_err(format!(
            "{name}: an array of {} dimensions; at most {MAX_VIEW_DIMS} are allowed",
            array.ndim()
        )));
    }
    Ok(array)
}

/// The most dimensions the numpy crate views as an ndarray.
const MAX_VIEW_DIMS: usize = 32;

/// Eq. 1 of the paper, T_A + T_P + T_V, broadcast over numpy arrays.
#[pyfunction]
#[pyo3(signature = (activation, length, velocity, t_max, config_toml=None))]
fn hill_muscle_force<'py>(
    py: Python<'py>,
    activation: &Bound<'py, PyAny>,
    length: &Bound<'py, PyAny>,
    velocity: &Bound<'py, PyAny>,
    t_max: &Bound<'py, PyAny>,
    config_toml: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let activation = numbers("activation", activation)?;
    let length = numbers("length", length)?;
    let velocity = numbers("velocity", velocity)?;
    let t_max = numbers("t_max", t_max)?;
    let cfg = match config_toml {
        Some(source) => config::config_arg(source)?,
        None => std::sync::Arc::new(Config::default()),
    };
    let muscle = HillMuscle::new(&cfg.muscle);
    // Before any copy: the inputs may be broadcast views, and so may be the output's shape.
    let views = [&activation, &length, &velocity, &t_max].map(|a| a.as_array());
    for (name, a) in ["activation", "length", "velocity", "t_max"].iter().zip(&views) {
        let what = format!("{name} of shape {}", arrays::shape_str(a.shape()));
        args::check_size(Some(a.len()), 8, &what).map_err(GenomeError::new_err)?;
    }
    let shapes: Vec<&[usize]> = views.iter().map(|a| a.shape()).collect();
    let shape = arrays::broadcast_shape(py, &shapes)?;
    let count = shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
    let what = format!("the broadcast result of shape {}", arrays::shape_str(&shape));
    args::check_size(count, 8, &what).map_err(GenomeError::new_err)?;
    // A NaN or infinite input would give a NaN or infinite force, not an error.
    for (name, a) in ["activation", "length", "velocity"].iter().zip(&views) {
        if let Some(bad) = a.iter().find(|v| !v.is_finite()) {
            return Err(ConfigError::new_err(format!("{name} = {bad}: must be a finite number")));
        }
    }
    // Eq. 1's activation is a motor neuron's output, in [0, 1]; a muscle's length is > 0.
    if let Some(bad) = views[0].iter().find(|a| !(0.0..=1.0).contains(*a)) {
        return Err(ConfigError::new_err(format!(
            "activation = {bad}: must be in [0, 1] (a motor neuron's output)"
        )));
    }
    if let Some(bad) = views[1].iter().find(|l| **l <= 0.0) {
        return Err(ConfigError::new_err(format!(
            "length = {bad}: must be > 0 (a muscle's length, in eq. 1's units)"
        )));
    }
    // Eq. 1 is defined for a strength T_max > 0: NaN, infinite, zero or negative values
    // would give NaN or negative forces.
    if let Some(bad) = views[3].iter().find(|t| !(t.is_finite() && **t > 0.0)) {
        return Err(ConfigError::new_err(format!(
            "t_max = {bad}: must be a finite number > 0 (the muscle's strength)"
        )));
    }
    let inputs: [ArrayD<f64>; 4] = views.map(|a| a.to_owned());
    let force = py.detach(move || {
        // ndarray's views of the inputs at the common shape (no copies).
        let [a, x, v, t] = inputs.each_ref().map(|i| {
            i.broadcast(shape.as_slice()).expect("numpy's shape is a broadcast of every input")
        });
        let force = |&a: &f64, &x: &f64, &v: &f64, &t: &f64| muscle.force(a, t, x, v);
        Zip::from(&a).and(&x).and(&v).and(&t).map_collect(force)
    });
    if force.iter().any(|f| !f.is_finite()) {
        return Err(ConfigError::new_err(
            "the force overflows a 64-bit float: activation, length, velocity or t_max too \
             large for eq. 1",
        ));
    }
    Ok(force.into_pyarray(py))
}

/// `OUTCOME_FIELDS`: each outcome array's key and numpy dtype, in the core's order.
fn outcome_fields() -> Vec<(&'static str, &'static str)> {
    use prehension_core::trial::{OutcomeGetter, OUTCOME_FIELDS};
    let dtype = |get: &OutcomeGetter| match get {
        OutcomeGetter::Float(_) => "float64",
        OutcomeGetter::Int(_) => "int64",
        OutcomeGetter::Bool(_) => "bool",
    };
    OUTCOME_FIELDS.iter().map(|f| (f.name, dtype(&f.get))).collect()
}

/// The compiled core of prehension_rs.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("HELD_MIN_RUN_STEPS", prehension_core::trial::HELD_MIN_RUN_STEPS)?;
    m.add("OUTCOME_FIELDS", outcome_fields())?;
    m.add("PrehensionError", py.get_type::<PrehensionError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("GenomeError", py.get_type::<GenomeError>())?;
    m.add_function(wrap_pyfunction!(model_info, m)?)?;
    m.add_function(wrap_pyfunction!(hill_muscle_force, m)?)?;
    m.add_function(wrap_pyfunction!(script::run_ceiling, m)?)?;
    m.add_function(wrap_pyfunction!(schema::config_schema, m)?)?;
    m.add_function(wrap_pyfunction!(schema::max_genomes, m)?)?;
    m.add_function(wrap_pyfunction!(args::thread_limit, m)?)?;
    m.add_function(wrap_pyfunction!(script::record_ceiling, m)?)?;
    m.add_class::<config::PyConfig>()?;
    m.add_function(wrap_pyfunction!(config::merge_layers, m)?)?;
    m.add_class::<evaluator::PyEvaluator>()?;
    Ok(())
}
