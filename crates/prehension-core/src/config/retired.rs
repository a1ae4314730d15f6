//! Keys the config no longer has, which configs saved by earlier versions still hold.
//!
//! A retired key selected physics that only archived runs used. A saved config that holds
//! one at the value that means today's behaviour still loads, and the key is dropped (so a
//! run saved with it resumes bit for bit); any other value is refused by name. The runs
//! that used the other values, and the evidence that retired them, are in
//! docs/decisions.md ("Retired keys").

use std::borrow::Cow;

use crate::error::{CoreError, Result};

/// The one value of a retired key that is today's behaviour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kept {
    /// A string value.
    Str(&'static str),
    /// A boolean value.
    Bool(bool),
    /// An integer value.
    Int(i64),
    /// A float value (matched exactly).
    Float(f64),
}

impl Kept {
    fn matches(self, value: &toml::Value) -> bool {
        match (self, value) {
            (Kept::Str(k), toml::Value::String(v)) => k == v,
            (Kept::Bool(k), toml::Value::Boolean(v)) => k == *v,
            (Kept::Int(k), toml::Value::Integer(v)) => k == *v,
            (Kept::Float(k), toml::Value::Float(v)) => k == *v,
            _ => false,
        }
    }

    fn toml(self) -> String {
        match self {
            Kept::Str(s) => toml::Value::String(s.to_string()).to_string(),
            Kept::Bool(b) => b.to_string(),
            Kept::Int(i) => i.to_string(),
            Kept::Float(f) => toml::Value::Float(f).to_string(),
        }
    }
}

/// One retired key: where it was, and the value that still loads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RetiredKey {
    /// Its section (`physics`...).
    pub section: &'static str,
    /// The key inside its section.
    pub key: &'static str,
    /// The value that means today's behaviour (the key's last default).
    pub kept: Kept,
}

/// Every retired key. `finger_root_armature` acted only with `articulation = "split"`; its
/// last default is the value every saved config holds.
pub const RETIRED: [RetiredKey; 5] = [
    RetiredKey { section: "physics", key: "articulation", kept: Kept::Str("one") },
    RetiredKey { section: "physics", key: "substeps", kept: Kept::Int(1) },
    RetiredKey { section: "physics", key: "ccd", kept: Kept::Bool(false) },
    RetiredKey { section: "physics", key: "finger_root_armature", kept: Kept::Float(1e-4) },
    RetiredKey { section: "physics", key: "additional_solver_iterations", kept: Kept::Int(0) },
];

/// `text` without the retired keys it holds at their kept value (`text` itself when it
/// holds none, or is not TOML: the parser then reports that); an error naming the first
/// retired key at another value.
pub(crate) fn drop_retired(text: &str) -> Result<Cow<'_, str>> {
    let Ok(mut doc) = toml::from_str::<toml::Table>(text) else {
        return Ok(Cow::Borrowed(text));
    };
    let mut dropped = false;
    for r in &RETIRED {
        let Some(toml::Value::Table(section)) = doc.get_mut(r.section) else { continue };
        let Some(value) = section.get(r.key) else { continue };
        if !r.kept.matches(value) {
            return Err(CoreError::Config(format!(
                "{}.{} = {}: retired; only {} remains (today's behaviour): remove the key",
                r.section,
                r.key,
                super::one_line(&value.to_string()),
                r.kept.toml()
            )));
        }
        section.remove(r.key);
        dropped = true;
    }
    if !dropped {
        return Ok(Cow::Borrowed(text));
    }
    let text =
        toml::to_string(&doc).map_err(|e| CoreError::Config(format!("invalid TOML: {e}")))?;
    Ok(Cow::Owned(text))
}
