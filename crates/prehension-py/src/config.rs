//! `Config`: the experiment config as one native object, parsed and validated once.
//!
//! A config is built from layers (a preset's text, a user's text or mapping, then
//! `section.key=value` overrides), merged here and resolved by the core: every default
//! filled, every value checked. What crosses the boundary after that is this object, never
//! text to parse again: `Evaluator`, `model_info` and the scripts take it as it is. Python
//! reads files (Rust does no I/O) and hands their text in as a layer.

use std::sync::Arc;

use prehension_core::Config;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use sha2::{Digest, Sha256};

use crate::args::a_kind;
use crate::errors::{to_py, ConfigError, PrehensionError};

/// The deepest nesting of tables and arrays read from a layer. A config is at most 4 deep
/// (a section, a key, an array of arrays); the TOML parser itself stops at its own limit.
pub const MAX_DEPTH: usize = 32;

fn too_deep() -> String {
    format!("nested deeper than {MAX_DEPTH} levels")
}

/// The experiment config, complete and validated: every key of every section, the paper's
/// value where no layer set one.
#[pyclass(name = "Config", module = "prehension_rs._native", frozen)]
pub struct PyConfig {
    /// The resolved config the core runs.
    pub inner: Arc<Config>,
    /// Its canonical TOML (every key written): what a run saves beside its results.
    text: String,
}

impl PyConfig {
    fn resolve(doc: &toml::Table) -> PyResult<Self> {
        let text = toml::to_string(doc)
            .map_err(|e| ConfigError::new_err(format!("config: {}", one_line(&e.to_string()))))?;
        Self::from_text(&text)
    }

    /// The one place a config is parsed: TOML text, partial or complete.
    fn from_text(text: &str) -> PyResult<Self> {
        let cfg = Config::from_toml(text).map_err(to_py)?;
        let text = cfg.to_toml();
        Ok(Self { inner: Arc::new(cfg), text })
    }

    fn value(&self) -> PyResult<toml::Value> {
        toml::Value::try_from(&*self.inner)
            .map_err(|e| PrehensionError::new_err(format!("internal: config as data: {e}")))
    }
}

/// What a config argument may be, as errors say it.
const WRONG_TYPE: &str =
    "config must be TOML text (a str), a path (os.PathLike), a mapping or a Config";

/// A config argument of the native API as the core's config: a `Config` as it is (no
/// parsing), a `str` as TOML text; a path or a mapping through `prehension_rs.config`
/// (Python reads the file); a `ConfigError` naming the type of anything else.
pub fn config_arg(obj: &Bound<'_, PyAny>) -> PyResult<Arc<Config>> {
    if let Ok(cfg) = obj.cast::<PyConfig>() {
        return Ok(Arc::clone(&cfg.get().inner));
    }
    if let Ok(text) = obj.cast::<PyString>() {
        return Ok(PyConfig::from_text(&text.to_cow()?)?.inner);
    }
    if obj.is_none() {
        return Err(ConfigError::new_err(format!("{WRONG_TYPE}, got None")));
    }
    let made = obj.py().import("prehension_rs.config")?.getattr("as_config")?.call1((obj,))?;
    let cfg = made.cast::<PyConfig>().map_err(PyErr::from)?;
    Ok(Arc::clone(&cfg.get().inner))
}

#[pymethods]
impl PyConfig {
    /// A config from `source`: `None` (the paper's defaults), TOML text, another `Config`,
    /// a path or a mapping (those two read by `prehension_rs.config.as_config`, through
    /// `config_arg`). ConfigError names the offending key.
    #[new]
    #[pyo3(signature = (source=None))]
    fn new(source: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        match source {
            None => Self::from_text(""),
            Some(obj) => {
                let inner = config_arg(obj)?;
                let text = inner.to_toml();
                Ok(Self { inner, text })
            }
        }
    }

    /// A config from layers merged in order, then overrides. Each layer is `(origin, data)`:
    /// `data` is TOML text or nested dicts and lists of plain values (str, int, float,
    /// bool); `origin` names it in errors (a file name, `preset 'paper'`). Each override is
    /// `section.key=value`, the value read as a TOML literal or else kept as a string.
    #[staticmethod]
    #[pyo3(signature = (layers, overrides=None))]
    fn from_layers(
        py: Python<'_>,
        layers: &Bound<'_, PyAny>,
        overrides: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let doc = merged(py, &layer_list(layers)?, &override_strings(py, overrides)?)?;
        py.detach(move || Self::resolve(&doc))
    }

    /// The complete config as TOML text (every key written, the same text for equal
    /// configs): what a run saves as `config.toml`.
    fn to_toml(&self) -> String {
        self.text.clone()
    }

    /// The complete config as nested dicts (tables as dicts with sorted keys, arrays as
    /// lists): what `to_toml` parses to.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.value()?)
    }

    /// One section (`"trials"`) or one key (`"trials.steps"`) as Python data; a
    /// `ConfigError` naming the sections or keys there are, for an unknown name.
    fn get<'py>(&self, py: Python<'py>, key: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let Ok(key) = key.extract::<String>() else {
            return Err(ConfigError::new_err(format!(
                "a config key is a str ('trials' or 'trials.steps'), not {}",
                a_kind(key)
            )));
        };
        let key = key.as_str();
        let mut value = self.value()?;
        let mut path = String::new();
        for part in key.split('.') {
            let table = match value {
                toml::Value::Table(t) => t,
                _ => {
                    return Err(ConfigError::new_err(format!(
                        "config key '{key}': {path} is a value, not a section"
                    )))
                }
            };
            let names: Vec<&str> = table.keys().map(String::as_str).collect();
            let allowed = names.join(", ");
            let Some(next) = table.get(part).cloned() else {
                let at =
                    if path.is_empty() { "sections".to_owned() } else { format!("keys of {path}") };
                return Err(ConfigError::new_err(format!(
                    "unknown config key '{key}'; the {at}: {allowed}"
                )));
            };
            path = if path.is_empty() { part.to_owned() } else { format!("{path}.{part}") };
            value = next;
        }
        to_python(py, &value)
    }

    /// SHA-256 (hex) of the canonical text: equal for equal configs, whatever layers made
    /// them.
    fn digest(&self) -> String {
        let hash = Sha256::digest(self.text.as_bytes());
        hash.iter().map(|b| format!("{b:02x}")).collect()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<PyConfig>().is_ok_and(|o| o.get().text == self.text)
    }

    fn __hash__(&self) -> u64 {
        let hash = Sha256::digest(self.text.as_bytes());
        u64::from_le_bytes(hash[..8].try_into().expect("a SHA-256 has 32 bytes"))
    }

    fn __repr__(&self) -> String {
        format!("<Config digest={}>", &self.digest()[..12])
    }

    /// Pickled as its text (a Ray actor, another process): rebuilt and checked there.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let args = PyTuple::new(py, [slf.get().text.clone()])?;
        PyTuple::new(py, [slf.get_type().into_any(), args.into_any()])
    }
}

/// Layers merged in order, then overrides, not resolved: the partial config they say, as
/// nested dicts (what a resume applies over a run's saved config).
#[pyfunction]
#[pyo3(signature = (layers, overrides=None))]
pub fn merge_layers<'py>(
    py: Python<'py>,
    layers: &Bound<'py, PyAny>,
    overrides: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let doc = merged(py, &layer_list(layers)?, &override_strings(py, overrides)?)?;
    to_python(py, &toml::Value::Table(doc))
}

/// What the layers argument must be, as errors say it.
const LAYERS: &str = "layers must be a list of (origin, data) pairs: origin a str, data TOML \
                      text or a table";

/// The layers argument as `(origin, data)` pairs; a `ConfigError` saying what it must be
/// for anything else (a single string is refused, not read a character at a time).
fn layer_list<'py>(layers: &Bound<'py, PyAny>) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
    if layers.is_instance_of::<PyString>() || layers.is_none() {
        return Err(ConfigError::new_err(format!("{LAYERS}, got {}", a_kind(layers))));
    }
    let Ok(items) = layers.try_iter() else {
        return Err(ConfigError::new_err(format!("{LAYERS}, got {}", a_kind(layers))));
    };
    let mut out = Vec::new();
    for (i, item) in items.enumerate() {
        let item = item?;
        let refused = match item.extract::<(Bound<'py, PyAny>, Bound<'py, PyAny>)>() {
            Ok((origin, data)) => match origin.extract::<String>() {
                Ok(origin) => {
                    out.push((origin, data));
                    continue;
                }
                Err(_) => format!("layer {i}'s origin is {}", a_kind(&origin)),
            },
            Err(_) => format!("layer {i} is {}", a_kind(&item)),
        };
        return Err(ConfigError::new_err(format!("{LAYERS}; {refused}")));
    }
    Ok(out)
}

/// The overrides argument as strings, checked by `prehension_rs.config.override_list` (the
/// one home of that rule): `None` is none.
fn override_strings(py: Python<'_>, overrides: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<String>> {
    match overrides {
        None => Ok(Vec::new()),
        Some(obj) => {
            py.import("prehension_rs.config")?.getattr("override_list")?.call1((obj,))?.extract()
        }
    }
}

/// [`merge_layers`] as a table.
fn merged(
    py: Python<'_>,
    layers: &[(String, Bound<'_, PyAny>)],
    overrides: &[String],
) -> PyResult<toml::Table> {
    let mut doc = toml::Table::new();
    for (origin, data) in layers {
        let layer = if let Ok(text) = data.cast::<PyString>() {
            parse_layer(origin, &text.to_cow()?)?
        } else {
            match plain_value(data, "", 1)
                .map_err(|e| ConfigError::new_err(format!("{origin}: {e}")))?
            {
                toml::Value::Table(t) => t,
                _ => {
                    return Err(ConfigError::new_err(format!(
                        "{origin}: a config is a table of sections"
                    )))
                }
            }
        };
        merge(&mut doc, layer);
    }
    for item in overrides {
        apply_override(py, &mut doc, item)?;
    }
    Ok(doc)
}

/// One layer's TOML text as a table; a `ConfigError` `{origin}: invalid TOML: ...`.
fn parse_layer(origin: &str, text: &str) -> PyResult<toml::Table> {
    let invalid = |msg: String| ConfigError::new_err(format!("{origin}: invalid TOML: {msg}"));
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        let msg = one_line(e.message());
        invalid(if msg.contains("recursion") { too_deep() } else { msg })
    })?;
    let value = toml::Value::Table(table);
    if depth_exceeds(&value) {
        return Err(invalid(too_deep()));
    }
    refuse_dates(origin, "", &value)?;
    match value {
        toml::Value::Table(table) => Ok(table),
        _ => unreachable!("built as a table above"),
    }
}

/// A `ConfigError` naming the first date or time in `value` (at `path`): TOML has them,
/// no config key takes one.
fn refuse_dates(origin: &str, path: &str, value: &toml::Value) -> PyResult<()> {
    let mut stack = vec![(path.to_owned(), value)];
    while let Some((at, v)) = stack.pop() {
        match v {
            toml::Value::Datetime(d) => {
                let at = if at.is_empty() { origin.to_owned() } else { format!("{origin}: {at}") };
                return Err(ConfigError::new_err(format!(
                    "{at}: {d} is a date or time, and no config key takes one; config values \
                     are numbers, booleans, strings, arrays and tables"
                )));
            }
            toml::Value::Table(t) => stack
                .extend(t.iter().map(|(k, v)| {
                    (if at.is_empty() { k.clone() } else { format!("{at}.{k}") }, v)
                })),
            toml::Value::Array(a) => stack.extend(a.iter().map(|v| (at.clone(), v))),
            _ => {}
        }
    }
    Ok(())
}

/// Whether `value` nests deeper than [`MAX_DEPTH`]; walked without recursion.
fn depth_exceeds(value: &toml::Value) -> bool {
    let mut stack = vec![(value, 1usize)];
    while let Some((v, depth)) = stack.pop() {
        let children: Vec<&toml::Value> = match v {
            toml::Value::Table(t) => t.values().collect(),
            toml::Value::Array(a) => a.iter().collect(),
            _ => continue,
        };
        if depth > MAX_DEPTH {
            return true;
        }
        stack.extend(children.into_iter().map(|c| (c, depth + 1)));
    }
    false
}

/// Python data as a TOML value: dicts (str keys) as tables, lists and tuples as arrays,
/// str, int, float and bool as themselves. Anything else, or more than [`MAX_DEPTH`]
/// levels, is an error naming the key (`path`).
fn plain_value(obj: &Bound<'_, PyAny>, path: &str, depth: usize) -> Result<toml::Value, String> {
    if depth > MAX_DEPTH {
        return Err(format!("the mapping is {}", too_deep()));
    }
    let text = |o: &Bound<'_, PyAny>| o.str().map_or_else(|_| "?".into(), |s| s.to_string());
    if obj.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(obj.is_truthy().unwrap_or(false)));
    }
    if obj.is_instance_of::<PyInt>() {
        return obj
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| too_big(path, &text(obj)));
    }
    if let Ok(f) = obj.cast::<PyFloat>() {
        return Ok(toml::Value::Float(f.value()));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(text(obj)));
    }
    let inner = |key: &str| if path.is_empty() { key.to_owned() } else { format!("{path}.{key}") };
    if let Ok(dict) = obj.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in dict.iter() {
            let key = text(&k);
            let value = plain_value(&v, &inner(&key), depth + 1)?;
            table.insert(key, value);
        }
        return Ok(toml::Value::Table(table));
    }
    if let Ok(list) = obj.cast::<PyList>() {
        let items: Result<Vec<_>, _> =
            list.iter().map(|item| plain_value(&item, path, depth + 1)).collect();
        return items.map(toml::Value::Array);
    }
    if let Ok(tuple) = obj.cast::<PyTuple>() {
        let items: Result<Vec<_>, _> =
            tuple.iter().map(|item| plain_value(&item, path, depth + 1)).collect();
        return items.map(toml::Value::Array);
    }
    Err(format!(
        "{path}: cannot write {} as TOML: {}; config values are numbers, booleans, \
         strings, arrays and tables (a date or time is no config key's value)",
        a_kind(obj),
        text(obj)
    ))
}

fn shown(obj: &Bound<'_, PyAny>) -> String {
    obj.repr().map_or_else(|_| "?".to_owned(), |r| r.to_string())
}

/// Deep merge: tables merge key by key, any other value of `overlay` replaces.
fn merge(base: &mut toml::Table, overlay: toml::Table) {
    for (key, value) in overlay {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

/// Sets `section.key=value` in `doc`; the value is a TOML literal (`3`, `0.5`, `true`,
/// `"x"`, `[1, 2]`), or else the plain string.
fn apply_override(py: Python<'_>, doc: &mut toml::Table, item: &str) -> PyResult<()> {
    let quoted = shown(&PyString::new(py, item).into_any());
    let (key, raw) = item.split_once('=').unwrap_or((item, ""));
    let path: Vec<&str> = key.trim().split('.').map(str::trim).collect();
    if !item.contains('=') || path.iter().any(|p| p.is_empty()) {
        return Err(ConfigError::new_err(format!("--set expects section.key=value, got {quoted}")));
    }
    let raw = raw.trim();
    let dotted = path.join(".");
    let is_integer = {
        let digits = raw.strip_prefix(['+', '-']).unwrap_or(raw);
        !digits.is_empty() && digits.chars().all(|c| c.is_ascii_digit() || c == '_')
    };
    let value = match format!("v = {raw}").parse::<toml::Table>() {
        // `v = 3\n[evolution]\nseed = 7` parses too: a value is one literal, nothing after it.
        Ok(t) if t.len() > 1 => {
            return Err(ConfigError::new_err(format!(
                "--set {}: the value must be one TOML value (a number, a string, an array or \
                 an inline table), got {}",
                key.trim(),
                shown(&PyString::new(py, raw).into_any())
            )))
        }
        Ok(mut t) => t.remove("v").unwrap_or_else(|| toml::Value::String(raw.to_owned())),
        Err(_) if is_integer => return Err(ConfigError::new_err(too_big(&dotted, raw))),
        Err(e) if e.message().contains("recursion") => {
            return Err(ConfigError::new_err(format!(
                "--set {}: the value is {}",
                key.trim(),
                too_deep()
            )))
        }
        Err(_) => toml::Value::String(raw.to_owned()),
    };
    if depth_exceeds(&value) {
        return Err(ConfigError::new_err(format!(
            "--set {}: the value is {}",
            key.trim(),
            too_deep()
        )));
    }
    refuse_dates("--set", &dotted, &value)?;
    let (last, parents) = path.split_last().expect("a split has one part");
    let mut table = doc;
    for (depth, part) in parents.iter().enumerate() {
        let child = table
            .entry((*part).to_owned())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        table = match child {
            toml::Value::Table(t) => t,
            _ => {
                let at = path[..=depth].join(".");
                return Err(ConfigError::new_err(format!(
                    "--set {quoted}: {at} is a value, not a section"
                )));
            }
        };
    }
    table.insert((*last).to_owned(), value);
    Ok(())
}

/// The message for an integer beyond TOML's 64 bits at the key `path`: the key's allowed
/// values where the schema has the key.
fn too_big(path: &str, raw: &str) -> String {
    let allowed = prehension_core::config::schema()
        .into_iter()
        .find(|k| format!("{}.{}", k.section, k.name) == path)
        .map(|k| k.allowed);
    match allowed {
        Some(allowed) => format!("{path} = {raw}: must be an {allowed}"),
        None => format!("{path} = {raw}: does not fit a TOML integer (64 bits)"),
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// A TOML value as Python data: tables as dicts (keys sorted), arrays as lists.
pub fn to_python<'py>(py: Python<'py>, value: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        toml::Value::String(s) => s.into_pyobject(py)?.into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => f.into_pyobject(py)?.into_any(),
        toml::Value::Boolean(b) => b.into_pyobject(py)?.to_owned().into_any(),
        toml::Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        toml::Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(to_python(py, item)?)?;
            }
            list.into_any()
        }
        toml::Value::Table(table) => {
            let dict = PyDict::new(py);
            for (key, item) in table {
                dict.set_item(key, to_python(py, item)?)?;
            }
            dict.into_any()
        }
    })
}
