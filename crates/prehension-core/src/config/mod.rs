//! The typed experiment config: every physical, neural and evolutionary parameter, with the
//! paper's values as defaults.
//!
//! One TOML document holds every section, one file here per section: its struct, its
//! defaults, its [`SectionSpec`] (unit, allowed values and meaning of every key) and its
//! validator, which checks through that spec. Unknown keys are rejected with their dotted
//! path, [`Config::validate`] checks every number, and [`Config::to_toml`] writes the
//! complete resolved config that is saved beside results. [`schema`] lists every key for
//! `prehension-rs config --doc`; [`RETIRED`] the keys that saved configs may still hold.
//! Readings of the paper that are ours are marked `SPEC.md`;
//! the evidence behind the values is in docs/decisions.md ("Config history").

mod analysis;
mod arm;
mod body;
mod evolution;
mod hand;
mod muscle;
mod network;
mod physics;
pub mod retired;
mod scene;
pub mod schema;
mod sensors;
mod trials;

use serde::{Deserialize, Serialize};

pub use analysis::AnalysisConfig;
pub use arm::{ArmActuator, ArmConfig};
pub use body::BodyConfig;
pub use evolution::{max_genomes, EvolutionConfig, TrialOrder, MAX_BATCH_BYTES};
pub use hand::HandConfig;
pub use muscle::MuscleConfig;
pub use network::{Block, Group, NetworkConfig};
pub use physics::PhysicsConfig;
pub use retired::{Kept, RetiredKey, RETIRED};
pub use scene::{ObjectSpec, SceneConfig, ShapeKind, MAX_SCENE_M};
pub use schema::{Allowed, FieldSpec, SectionSpec};
pub use sensors::SensorConfig;
pub use trials::{default_postures_deg, GraspRule, ObjectKind, TrialConfig};

use crate::error::{config_err, CoreError, Result};

/// The complete experiment configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Time stepping and contact parameters of the Rapier simulation.
    pub physics: PhysicsConfig,
    /// Joint ranges and the total mass of the arm and hand.
    pub body: BodyConfig,
    /// Hill muscle constants (eq. 1).
    pub muscle: MuscleConfig,
    /// How muscle forces become joint torques, and the PD ablation.
    pub arm: ArmConfig,
    /// Finger coupling and the compliant velocity servo.
    pub hand: HandConfig,
    /// Table, torso and objects.
    pub scene: SceneConfig,
    /// Sensor encodings and ablation switches.
    pub sensors: SensorConfig,
    /// The neural controller's topology and constants.
    pub network: NetworkConfig,
    /// The 18 trials: length, scoring window, starting postures, objects.
    pub trials: TrialConfig,
    /// The genetic algorithm (run by the Python driver; validated here).
    pub evolution: EvolutionConfig,
    /// Test conditions of the analysis commands (read by the Python driver; validated here).
    pub analysis: AnalysisConfig,
}

/// Every section's spec, in the order of [`Config`]'s fields, then the object tables of
/// `scene.test_object` and `analysis.test_objects`.
pub const SCHEMA: [&SectionSpec; 12] = [
    &physics::SPEC,
    &body::SPEC,
    &muscle::SPEC,
    &arm::SPEC,
    &hand::SPEC,
    &scene::SPEC,
    &sensors::SPEC,
    &network::SPEC,
    &trials::SPEC,
    &evolution::SPEC,
    &analysis::SPEC,
    &scene::OBJECT_SPEC,
];

/// One key as `prehension-rs config --doc` shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyDoc {
    /// The section (`physics`...; `object` for the keys of an object table).
    pub section: &'static str,
    /// What the section holds.
    pub section_meaning: &'static str,
    /// The key inside its section.
    pub name: &'static str,
    /// Its unit, or `""`.
    pub unit: &'static str,
    /// Its default as TOML (`""` where it has none: the keys of an object table).
    pub default: String,
    /// The values it allows, with any rule that ties it to other keys.
    pub allowed: String,
    /// What it means.
    pub meaning: &'static str,
}

/// Every key of the config with its unit, default, allowed values and meaning, by section.
pub fn schema() -> Vec<KeyDoc> {
    let defaults = toml::Value::try_from(Config::default()).expect("the defaults serialise");
    let mut out = Vec::new();
    for section in SCHEMA {
        for f in section.fields {
            let default = match defaults.get(section.name).and_then(|t| t.get(f.name)) {
                Some(v) => shown_default(v),
                None if section.name == "object" => String::new(),
                None => "absent".to_string(),
            };
            let mut allowed = f.allowed.describe();
            if !f.also.is_empty() {
                allowed = format!("{allowed}; {}", f.also);
            }
            out.push(KeyDoc {
                section: section.name,
                section_meaning: section.meaning,
                name: f.name,
                unit: f.unit,
                default,
                allowed,
                meaning: f.meaning,
            });
        }
    }
    out
}

/// A default as the reference shows it: its TOML, or for a long list the number of entries
/// (`prehension-rs config` prints them).
fn shown_default(v: &toml::Value) -> String {
    let text = v.to_string();
    match v {
        toml::Value::Array(items) if text.len() > MAX_SHOWN_DEFAULT => {
            format!("{} entries (see config --preset paper)", items.len())
        }
        _ => text,
    }
}

/// The longest default the reference prints in full, in characters.
const MAX_SHOWN_DEFAULT: usize = 60;

impl Config {
    /// Parses a (possibly partial) TOML document; missing keys take the paper's defaults.
    /// A [retired](retired) key at its kept value is dropped, at any other value refused.
    pub fn from_toml(text: &str) -> Result<Self> {
        let current = retired::drop_retired(text)?;
        let text: &str = &current;
        let de = toml::Deserializer::parse(text)
            .map_err(|e| CoreError::Config(format!("invalid TOML: {}", one_line(e.message()))))?;
        let cfg: Config = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            CoreError::Config(type_error(&path, &one_line(e.inner().message())))
        })?;
        cfg.validate()?;
        // Serde fills a fixed-size array from the first elements of a longer one and
        // ignores the rest: compare every array given with the one the config holds (after
        // validation: every integer is then within TOML's range).
        let invalid = |e: String| CoreError::Config(format!("invalid TOML: {}", one_line(&e)));
        let given: toml::Value = toml::from_str(text).map_err(|e| invalid(e.to_string()))?;
        let held = toml::Value::try_from(&cfg).map_err(|e| invalid(e.to_string()))?;
        check_array_lengths("", &given, &held)?;
        Ok(cfg)
    }

    /// The complete config as TOML (every key written).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a validated config always serialises")
    }

    /// Checks every value against its allowed range in [`SCHEMA`]; the error names the key.
    /// The sections are checked in this order (the first error found is the one reported).
    pub fn validate(&self) -> Result<()> {
        self.physics.validate()?;
        self.body.validate()?;
        self.muscle.validate()?;
        self.arm.validate()?;
        self.hand.validate()?;
        self.scene.validate()?;
        self.sensors.validate()?;
        self.network.validate()?;
        self.trials.validate(&self.body.arm_ranges_deg)?;
        self.evolution.validate(self.network.n_params())?;
        self.analysis.validate()?;
        Ok(())
    }
}

/// An error naming the first array of `given` (a document as parsed) that has another
/// length than the array at the same key of `held` (the config it became).
fn check_array_lengths(path: &str, given: &toml::Value, held: &toml::Value) -> Result<()> {
    match (given, held) {
        (toml::Value::Table(g), toml::Value::Table(h)) => {
            for (key, value) in g {
                if let Some(other) = h.get(key) {
                    let inner = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
                    check_array_lengths(&inner, value, other)?;
                }
            }
            Ok(())
        }
        (toml::Value::Array(g), toml::Value::Array(h)) => {
            if g.len() != h.len() {
                return Err(config_err(
                    path,
                    format!("an array of {} elements", g.len()),
                    &format!("must have exactly {} elements", h.len()),
                ));
            }
            for (i, (a, b)) in g.iter().zip(h).enumerate() {
                check_array_lengths(&format!("{path}[{i}]"), a, b)?;
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

/// A value of the wrong type at `path`, in the schema's words: serde's Rust type names
/// (`expected f64`, `expected struct EvolutionConfig`) as kinds of value, then the key's
/// allowed values where the schema has them.
fn type_error(path: &str, msg: &str) -> String {
    // `[[evolution]]` makes the section an array, which serde reads as a tuple of the
    // struct's fields and so reports against `evolution[0]` and its first field's type.
    if let Some((section, _)) = path.split_once('[') {
        if SCHEMA.iter().any(|s| s.name == section) {
            return format!("{section}: invalid type: array, expected a table ([{section}])");
        }
    }
    let plain = match msg.rfind("expected ") {
        Some(at) => {
            let (head, wanted) = msg.split_at(at + "expected ".len());
            let kind = match wanted {
                "f64" | "f32" => "a number",
                "usize" | "u64" | "u32" | "u16" | "u8" => "an integer >= 0",
                "i64" | "i32" => "an integer",
                w if w.starts_with("struct ") => "a table",
                w => w,
            };
            format!("{head}{kind}")
        }
        None => msg.to_owned(),
    };
    match allowed_at(path) {
        Some(allowed) => format!("{path}: {plain}; allowed: {allowed}"),
        None => format!("{path}: {plain}"),
    }
}

/// The allowed values of the key at `path` (`section.key`, or an element of its array:
/// `section.key[i]`), as `config --doc` shows them; None for a section, a deeper path or a
/// name the schema does not hold.
fn allowed_at(path: &str) -> Option<String> {
    let (section, key) = path.split_once('.')?;
    if key.contains('.') {
        return None; // inside a table of the key (`analysis.test_objects[0].size`)
    }
    let key = key.split('[').next()?;
    let spec = SCHEMA.iter().find(|s| s.name == section)?;
    let field = spec.fields.iter().find(|f| f.name == key)?;
    let allowed = field.allowed.describe();
    Some(if field.also.is_empty() { allowed } else { format!("{allowed}; {}", field.also) })
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests;
