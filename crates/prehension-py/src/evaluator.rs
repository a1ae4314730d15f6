//! `Evaluator`: the core's population evaluator, with numpy in and out.

use std::time::Instant;

use numpy::ndarray::ArrayD;
use numpy::{Element, IntoPyArray, PyArray1, PyArrayDyn};
use prehension_core::body::N_DOFS;
use prehension_core::evaluate::{Evaluator, Outcomes, Population, Request};
use prehension_core::network::{N_MOTORS, N_SENSORS};
use prehension_core::trial::{OutcomeGetter, Trace, TrialOutcome, OUTCOME_FIELDS};
use prehension_core::world::N_TOUCH;
use prehension_core::{Config, Result as CoreResult};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use crate::args::{self, a_kind, int_in, max_threads};
use crate::arrays::{genomes, shape_str, Genomes, Values};
use crate::config::config_arg;
use crate::errors::{to_py, ConfigError, GenomeError, PrehensionError};

/// Evaluates populations of genomes on a rayon pool (GIL released).
#[pyclass(frozen, name = "Evaluator", module = "prehension_rs._native")]
pub struct PyEvaluator {
    inner: Evaluator,
    /// The process that started the pool: after a fork its threads do not exist.
    pid: u32,
}

/// The core's one evaluation of the population `g` as `request` says.
fn run(ev: &Evaluator, g: &Genomes, request: Request<'_>) -> CoreResult<Vec<Outcomes>> {
    let population = match &g.values {
        Values::Genes(genes) => Population::Genes(genes),
        Values::Params(params) => Population::Params(params),
    };
    ev.evaluate(population, g.rows, request)
}

/// A core array of `shape` (row-major) as numpy, without a copy.
fn table<'py, T: Element>(
    py: Python<'py>,
    values: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    let len = values.len();
    ArrayD::from_shape_vec(shape, values).map(|a| a.into_pyarray(py)).map_err(|_| {
        PrehensionError::new_err(format!("internal: {len} values do not fill shape {shape:?}"))
    })
}

/// Every field of `outcomes` ([`OUTCOME_FIELDS`], genome-major) as an array of `shape`
/// (`rows x n_trials` values). `first_grasp_step` is -1 for a trial with no grasp.
pub(crate) fn outcome_arrays<'py>(
    py: Python<'py>,
    outcomes: &[TrialOutcome],
    shape: &[usize],
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    for field in OUTCOME_FIELDS {
        let array = match field.get {
            OutcomeGetter::Float(get) => {
                table(py, outcomes.iter().map(get).collect(), shape)?.into_any()
            }
            OutcomeGetter::Int(get) => {
                table(py, outcomes.iter().map(get).collect(), shape)?.into_any()
            }
            OutcomeGetter::Bool(get) => {
                table(py, outcomes.iter().map(get).collect(), shape)?.into_any()
            }
        };
        out.set_item(field.name, array)?;
    }
    Ok(out)
}

/// [`outcome_arrays`] as (rows, n_trials) arrays, plus `total` (rows,): each genome's
/// fitness, the sum of its trials' shares in trial order (for a genome stopped early, an
/// upper bound below its bound).
fn outcomes_dict<'py>(
    py: Python<'py>,
    outcomes: &Outcomes,
    rows: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let out = outcome_arrays(py, &outcomes.outcomes, &[rows, outcomes.n_trials])?;
    out.set_item("total", outcomes.fitness.clone().into_pyarray(py))?;
    Ok(out)
}

/// A recorded trial as a dict of numpy arrays (step-major) and the link names.
pub(crate) fn trace_dict(py: Python<'_>, trace: Trace) -> PyResult<Bound<'_, PyDict>> {
    let (t, links) = (trace.steps, trace.link_names.len());
    let out = PyDict::new(py);
    out.set_item("time_s", table(py, trace.time_s, &[t])?)?;
    out.set_item("joint_angles", table(py, trace.joint_angles, &[t, N_DOFS])?)?;
    out.set_item("link_poses", table(py, trace.link_poses, &[t, links, 7])?)?;
    out.set_item("object_pose", table(py, trace.object_pose, &[t, 7])?)?;
    out.set_item("sensors", table(py, trace.sensors, &[t, N_SENSORS])?)?;
    out.set_item("motors", table(py, trace.motors, &[t, N_MOTORS])?)?;
    out.set_item("contacts", table(py, trace.contacts, &[t, N_TOUCH])?)?;
    out.set_item("table_contacts", table(py, trace.table_contacts, &[t, N_TOUCH])?)?;
    out.set_item("object_contacts", table(py, trace.object_contacts, &[t, N_TOUCH])?)?;
    out.set_item("object_table", table(py, trace.object_table, &[t])?)?;
    out.set_item("distance_m", table(py, trace.distance_m, &[t])?)?;
    out.set_item("grasp", table(py, trace.grasp, &[t])?)?;
    out.set_item("link_names", trace.link_names)?;
    let outcome = outcome_arrays(py, &[trace.outcome], &[1])?;
    let scalars = PyDict::new(py);
    for (key, value) in outcome.iter() {
        scalars.set_item(key, value.call_method0("item")?)?;
    }
    out.set_item("outcome", scalars)?;
    Ok(out)
}

impl PyEvaluator {
    fn population(&self, obj: &Bound<'_, PyAny>, two_d: bool) -> PyResult<Genomes> {
        if std::process::id() != self.pid {
            return Err(PrehensionError::new_err(
                "this Evaluator was created in another process (before a fork); \
                 create a new one in this process",
            ));
        }
        // Before the copy: what the call would build is bounded like what it copies.
        self.check_outputs(obj)?;
        genomes(obj, self.inner.n_params(), two_d)
    }

    /// What a call on the population `obj` builds is bounded like its input
    /// ([`args::MAX_COPY_BYTES`]): the float64 parameters its genes decode to and its
    /// outcomes (the core's per trial, then one numpy table per field). Read from the shape
    /// alone, before any copy; a shape that is not a population's is left to [`genomes`].
    fn check_outputs(&self, obj: &Bound<'_, PyAny>) -> PyResult<()> {
        let Some(shape) = array_shape(obj) else { return Ok(()) };
        let rows = if shape.len() == 2 { shape[0] } else { 1 };
        let what = format!("a population of shape {}", shape_str(&shape));
        let params = rows.checked_mul(self.inner.n_params());
        args::check_size(params, 8, &format!("the float64 parameters of {what}"))
            .map_err(GenomeError::new_err)?;
        let outcomes = rows.checked_mul(self.inner.n_trials());
        args::check_size(outcomes, OUTCOME_BYTES, &format!("the trial outcomes of {what}"))
            .map_err(GenomeError::new_err)
    }
}

const OUTCOME_BYTES: usize = std::mem::size_of::<TrialOutcome>() + 11 * 8;

#[pymethods]
impl PyEvaluator {
    #[new]
    #[pyo3(signature = (config_toml, threads=None))]
    fn new(
        py: Python<'_>,
        config_toml: &Bound<'_, PyAny>,
        threads: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let cfg = config_arg(config_toml)?;
        let threads = match threads {
            None => None,
            Some(t) => {
                let most = max_threads();
                let allowed = format!("must be {}, or None for every core", args::threads_rule());
                let most = i64::try_from(most).unwrap_or(i64::MAX);
                let t = int_in(t, "threads", (1, most), &allowed, ConfigError::new_err)?;
                Some(usize::try_from(t).map_err(|_| ConfigError::new_err(allowed))?)
            }
        };
        let inner = py.detach(move || Evaluator::new((*cfg).clone(), threads)).map_err(to_py)?;
        Ok(Self { inner, pid: std::process::id() })
    }

    /// Free parameters per genome.
    #[getter]
    fn n_params(&self) -> usize {
        self.inner.n_params()
    }

    /// Trials per evaluation.
    #[getter]
    fn n_trials(&self) -> usize {
        self.inner.n_trials()
    }

    /// Threads of the pool.
    #[getter]
    fn threads(&self) -> usize {
        self.inner.threads()
    }

    /// uint16 genes (n, n_params) -> parameter values (n, n_params).
    fn decode<'py>(
        &self,
        py: Python<'py>,
        genes: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        if let Some(shape) = array_shape(genes) {
            let count = shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
            let what = format!("the float64 parameters of shape {}", shape_str(&shape));
            args::check_size(count, 8, &what).map_err(GenomeError::new_err)?;
        }
        let g = genomes(genes, self.inner.n_params(), genes_ndim(genes) != 1)?;
        let Values::Genes(values) = g.values else {
            return Err(GenomeError::new_err("decode expects uint16 genes, got float64"));
        };
        let net = self.inner.network();
        let mut params = Vec::with_capacity(values.len());
        for row in values.chunks(net.n_params()) {
            params.extend(net.decode(row).map_err(to_py)?);
        }
        table(py, params, &g.shape)
    }

    /// Parameter values -> nearest uint16 genes.
    fn encode<'py>(
        &self,
        py: Python<'py>,
        params: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<u16>>> {
        let g = genomes(params, self.inner.n_params(), genes_ndim(params) != 1)?;
        let Values::Params(values) = g.values else {
            return Err(GenomeError::new_err("encode expects float64 parameters, got uint16"));
        };
        let net = self.inner.network();
        let rows: CoreResult<Vec<Vec<u16>>> =
            values.chunks(net.n_params()).map(|row| net.encode(row)).collect();
        table(py, rows.map_err(to_py)?.concat(), &g.shape)
    }

    /// Fitness (n,) of a population: uint16 genes or float64 parameters, (n, n_params).
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        genes: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let g = self.population(genes, true)?;
        let ev = &self.inner;
        let mut out = py.detach(|| run(ev, &g, Request::default())).map_err(to_py)?;
        Ok(out.remove(0).fitness.into_pyarray(py))
    }

    /// Per-trial outcomes, each (n, n_trials), plus `total` (n,), the fitness `evaluate`
    /// gives, bit for bit. With `bounds`, the evaluation of `evaluate_bounded` (exact early
    /// termination) and `stopped` (n,): a stopped genome's `total` is an upper bound below its
    /// bound and its trials not run have default outcomes. With `orders` too ((n, n_trials)
    /// trial indices, each row a permutation), genome `g`'s trials run in the order
    /// `orders[g]`: only where a genome stops changes, never the `total` of one that is not
    /// stopped nor which genomes reach their bound.
    #[pyo3(signature = (genes, bounds=None, orders=None))]
    fn evaluate_trials<'py>(
        &self,
        py: Python<'py>,
        genes: &Bound<'py, PyAny>,
        bounds: Option<&Bound<'py, PyAny>>,
        orders: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let g = self.population(genes, true)?;
        let ev = &self.inner;
        let nt = ev.n_trials();
        let bounds = bounds.map(|b| bounds_of(b, g.rows)).transpose()?;
        let orders = orders.map(|o| orders_of(o, g.rows, nt)).transpose()?;
        if bounds.is_none() && orders.is_some() {
            return Err(GenomeError::new_err(
                "orders needs bounds: the trial order matters only to early termination",
            ));
        }
        let request =
            Request { bounds: bounds.as_deref(), orders: orders.as_deref(), conditions: None };
        let outcomes = py.detach(|| run(ev, &g, request)).map_err(to_py)?.remove(0);
        let out = outcomes_dict(py, &outcomes, g.rows)?;
        if bounds.is_some() {
            out.set_item("stopped", outcomes.stopped.into_pyarray(py))?;
        }
        Ok(out)
    }

    /// `evaluate_trials` of the population under each of `configs` (TOML texts that differ
    /// from this evaluator's config in their scene or trials, with its network), all on this
    /// evaluator's pool in one call: a list of dicts, one per config, in order.
    fn evaluate_conditions<'py>(
        &self,
        py: Python<'py>,
        configs: &Bound<'py, PyAny>,
        genes: &Bound<'py, PyAny>,
    ) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let g = self.population(genes, true)?;
        let ev = &self.inner;
        let conditions = condition_configs(configs)?;
        let trials = conditions.iter().try_fold(0usize, |n, c| n.checked_add(c.trials.count));
        let what = format!(
            "the trial outcomes of a population of shape {} under {} conditions",
            shape_str(&g.shape),
            conditions.len()
        );
        args::check_size(trials.and_then(|t| t.checked_mul(g.rows)), OUTCOME_BYTES, &what)
            .map_err(GenomeError::new_err)?;
        let request = Request { conditions: Some(&conditions), ..Request::default() };
        let per_condition = py.detach(|| run(ev, &g, request)).map_err(to_py)?;
        per_condition.iter().map(|outcomes| outcomes_dict(py, outcomes, g.rows)).collect()
    }

    /// Every control step of one trial of one genome (n_params,).
    fn record<'py>(
        &self,
        py: Python<'py>,
        genome: &Bound<'py, PyAny>,
        trial: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let g = self.population(genome, false)?;
        let ev = &self.inner;
        let params = match g.values {
            Values::Genes(genes) => ev.network().decode(&genes).map_err(to_py)?,
            Values::Params(params) => params,
        };
        let n = ev.n_trials();
        let allowed = format!("must be in [0, {n})");
        let last = i64::try_from(n).unwrap_or(i64::MAX) - 1;
        let trial = int_in(trial, "trial", (0, last), &allowed, GenomeError::new_err)?;
        let trial = usize::try_from(trial).map_err(|_| GenomeError::new_err(allowed))?;
        let trace = py.detach(|| ev.record(&params, trial)).map_err(to_py)?;
        trace_dict(py, trace)
    }

    /// Evaluates `genes` `repeats` (default 1) times; returns `seconds` and `control_steps`.
    #[pyo3(signature = (genes, repeats=None))]
    fn bench<'py>(
        &self,
        py: Python<'py>,
        genes: &Bound<'py, PyAny>,
        repeats: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let repeats = match repeats {
            None => 1,
            Some(r) => {
                let allowed = "must be an integer in [1, 1000000]";
                let r = int_in(r, "repeats", (1, 1_000_000), allowed, GenomeError::new_err)?;
                usize::try_from(r).map_err(|_| GenomeError::new_err(allowed))?
            }
        };
        let g = self.population(genes, true)?;
        let ev = &self.inner;
        let seconds = py
            .detach(|| {
                let started = Instant::now();
                for _ in 0..repeats {
                    run(ev, &g, Request::default())?;
                }
                Ok(started.elapsed().as_secs_f64())
            })
            .map_err(to_py)?;
        let out = PyDict::new(py);
        out.set_item("seconds", seconds)?;
        let steps = [g.rows, ev.n_trials(), ev.config().trials.steps]
            .iter()
            .fold(repeats, |n, &k| n.saturating_mul(k));
        out.set_item("control_steps", steps)?;
        Ok(out)
    }
}

/// The configs of `evaluate_conditions`: a list or tuple of config arguments (TOML text, a
/// path or a mapping each), parsed and validated; a `ConfigError` naming the entry otherwise.
fn condition_configs(configs: &Bound<'_, PyAny>) -> PyResult<Vec<Config>> {
    let is_sequence = configs.is_instance_of::<PyList>() || configs.is_instance_of::<PyTuple>();
    if !is_sequence {
        return Err(ConfigError::new_err(format!(
            "configs must be a list of configs (TOML text, a path or a mapping each), got {}",
            a_kind(configs)
        )));
    }
    let mut out = Vec::new();
    for (i, item) in configs.try_iter()?.enumerate() {
        let cfg = config_arg(&item?).map_err(|e| {
            let py = configs.py();
            ConfigError::new_err(format!("configs[{i}]: {}", e.value(py)))
        })?;
        out.push((*cfg).clone());
    }
    Ok(out)
}

/// The bounds of a bounded evaluation: one float per genome (`rows`).
fn bounds_of(bounds: &Bound<'_, PyAny>, rows: usize) -> PyResult<Vec<f64>> {
    bounds.extract().map_err(|_| {
        let shown = bounds.repr().map_or_else(|_| "?".to_owned(), |r| r.to_string());
        GenomeError::new_err(format!(
            "bounds must be a sequence of {rows} floats, one per genome, got {shown}"
        ))
    })
}

/// The trial orders of a bounded evaluation: `rows` rows of `nt` trial indices, flattened
/// (whether each row is a permutation is checked by the core).
fn orders_of(orders: &Bound<'_, PyAny>, rows: usize, nt: usize) -> PyResult<Vec<usize>> {
    let fail = || {
        let shown = orders.repr().map_or_else(|_| "?".to_owned(), |r| r.to_string());
        GenomeError::new_err(format!(
            "orders must be {rows} rows of {nt} trial indices, one row per genome, got {shown}"
        ))
    };
    let nested: Vec<Vec<usize>> = orders.extract().map_err(|_| fail())?;
    if nested.len() != rows || nested.iter().any(|r| r.len() != nt) {
        return Err(fail());
    }
    Ok(nested.concat())
}

/// The shape of a numpy array (None: not one).
fn array_shape(obj: &Bound<'_, PyAny>) -> Option<Vec<usize>> {
    use numpy::{PyUntypedArray, PyUntypedArrayMethods};
    obj.cast::<PyUntypedArray>().ok().map(|a| a.shape().to_vec())
}

/// 1 for a one-dimensional numpy array, else 2 (the population form, checked later).
fn genes_ndim(obj: &Bound<'_, PyAny>) -> usize {
    use numpy::{PyUntypedArray, PyUntypedArrayMethods};
    obj.cast::<PyUntypedArray>().map_or(2, |a| if a.ndim() == 1 { 1 } else { 2 })
}
