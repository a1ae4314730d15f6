//! `[scene]`: the fixed table and torso, and the free objects.

use serde::{Deserialize, Serialize};

use super::schema::{Allowed::*, FieldSpec as F, SectionSpec};
use super::trials::ObjectKind;
use crate::error::{CoreError, Result};

/// Fixed table and torso, free objects, in the frame whose origin is the shoulder centre
/// (x forward, y to the body's left, z up).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SceneConfig {
    /// Height of the table top, SPEC.md section 2, m (default: -0.26).
    pub table_top_z_m: f64,
    /// Centre of the table top, x and y, m (default: [0.30, 0.0]).
    pub table_centre_xy_m: [f64; 2],
    /// Half extents of the table top, x and y, m (default: [0.25, 0.35]).
    pub table_half_extents_m: [f64; 2],
    /// Friction coefficient of the table (default: 0.5).
    pub table_friction: f64,
    /// Include the fixed torso box beside the shoulder, a touchable obstacle (default: true).
    pub torso: bool,
    /// Where the object starts on the table, x and y, m (default: [0.30, 0.0]).
    pub object_xy_m: [f64; 2],
    /// Sphere radius, SPEC.md section 6, m (default: 0.02).
    pub sphere_radius_m: f64,
    /// Cylinder radius, m (default: 0.02).
    pub cylinder_radius_m: f64,
    /// Height of the upright cylinder, m (default: 0.06).
    pub cylinder_height_m: f64,
    /// Object density; 500 gives the paper's 37.70 g cylinder, kg/m^3 (default: 500).
    pub object_density_kg_m3: f64,
    /// Friction coefficient of the objects (default: 1.0).
    pub object_friction: f64,
    /// Replaces the sphere and the cylinder in every trial, for the generalisation tests
    /// (default: absent, the paper's protocol).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub test_object: Option<ObjectSpec>,
}

/// The shape of an object (a training object or a test object).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShapeKind {
    /// `size_m = [radius]`.
    Sphere,
    /// Upright; `size_m = [radius, height]`, the full height.
    Cylinder,
    /// `size_m = [x, y, z]`, full lengths.
    Box,
    /// Lying on the table along y (left-right); `size_m = [radius, total length]`.
    Capsule,
    /// A convex hull of points on the ellipsoid; `size_m = [radius x, radius y, radius z]`.
    Ellipsoid,
}

impl ShapeKind {
    /// The shape's name in a config (`shape = "box"`).
    pub fn name(self) -> &'static str {
        match self {
            ShapeKind::Sphere => "sphere",
            ShapeKind::Cylinder => "cylinder",
            ShapeKind::Box => "box",
            ShapeKind::Capsule => "capsule",
            ShapeKind::Ellipsoid => "ellipsoid",
        }
    }

    /// The sizes `size_m` holds for this shape.
    pub fn size_names(self) -> &'static [&'static str] {
        match self {
            ShapeKind::Sphere => &["radius"],
            ShapeKind::Cylinder => &["radius", "height"],
            ShapeKind::Box => &["x", "y", "z"],
            ShapeKind::Capsule => &["radius", "length"],
            ShapeKind::Ellipsoid => &["radius x", "radius y", "radius z"],
        }
    }
}

/// An object of any shape, made of the scene's object material (density and friction).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Label in tables and plots.
    pub name: String,
    /// `sphere`, `cylinder`, `box`, `capsule` or `ellipsoid`.
    pub shape: ShapeKind,
    /// Sizes in metres; their meaning depends on `shape` (see [`ShapeKind`]).
    pub size_m: Vec<f64>,
}

/// The keys of an object table (`scene.test_object`, each of `analysis.test_objects`).
pub const OBJECT_SPEC: SectionSpec = SectionSpec {
    name: "object",
    meaning: "an object of scene.test_object or analysis.test_objects, of the scene's material",
    fields: &[
        F::new(
            "name",
            "",
            Rule("1 to 64 characters, no control characters"),
            "label in tables and plots",
        ),
        F::new(
            "shape",
            "",
            OneOf(&["sphere", "cylinder", "box", "capsule", "ellipsoid"]),
            "the object's shape",
        ),
        F::new(
            "size_m",
            "m",
            Within(0.003, 0.3),
            "sphere: [radius]; cylinder (upright): [radius, full height]; box: [x, y, z] full \
             lengths; capsule (lying along y): [radius, total length]; ellipsoid: [radius x, \
             radius y, radius z]",
        )
        .also("as many sizes as the shape has; a capsule's length >= 2 x its radius"),
    ],
};

/// The longest object name: a label in tables, plots and file names.
const MAX_NAME_CHARS: usize = 64;

impl ObjectSpec {
    pub(crate) fn new(name: &str, shape: ShapeKind, size_m: &[f64]) -> Self {
        Self { name: name.into(), shape, size_m: size_m.to_vec() }
    }

    /// Volume, m^3 (the ellipsoid's ideal one, not its hull's).
    pub fn volume(&self) -> f64 {
        let s = &self.size_m;
        let pi = std::f64::consts::PI;
        match self.shape {
            ShapeKind::Sphere => 4.0 / 3.0 * pi * s[0].powi(3),
            ShapeKind::Cylinder => pi * s[0] * s[0] * s[1],
            ShapeKind::Box => s[0] * s[1] * s[2],
            ShapeKind::Capsule => {
                pi * s[0] * s[0] * (s[1] - 2.0 * s[0]) + 4.0 / 3.0 * pi * s[0].powi(3)
            }
            ShapeKind::Ellipsoid => 4.0 / 3.0 * pi * s[0] * s[1] * s[2],
        }
    }

    /// Height of the centre above the table when resting in its start orientation, m.
    pub fn rest_half_height(&self) -> f64 {
        let s = &self.size_m;
        match self.shape {
            ShapeKind::Sphere | ShapeKind::Capsule => s[0],
            ShapeKind::Cylinder => s[1] / 2.0,
            ShapeKind::Box => s[2] / 2.0,
            ShapeKind::Ellipsoid => s[2],
        }
    }

    /// Checks the object against [`OBJECT_SPEC`]; errors name `key` (its place in the config).
    pub(crate) fn validate(&self, key: &str) -> Result<()> {
        let length = self.name.chars().count();
        if !(1..=MAX_NAME_CHARS).contains(&length) || self.name.chars().any(char::is_control) {
            let shown: String = self.name.chars().take(40).collect();
            return Err(CoreError::Config(format!(
                "{key}.name = {shown:?}{}: must be 1 to {MAX_NAME_CHARS} characters, no control \
                 characters (a label in tables and plots)",
                if length > 40 { "..." } else { "" }
            )));
        }
        let names = self.shape.size_names();
        if self.size_m.len() != names.len() {
            return Err(CoreError::Config(format!(
                "{key}.size_m: a {} needs {} sizes [{}] in metres, got {}",
                self.shape.name(),
                names.len(),
                names.join(", "),
                self.size_m.len()
            )));
        }
        let spec = OBJECT_SPEC.field("size_m");
        for (i, &v) in self.size_m.iter().enumerate() {
            spec.check_f64(&format!("{key}.size_m[{i}]"), v)?;
        }
        if self.shape == ShapeKind::Capsule && self.size_m[1] < 2.0 * self.size_m[0] {
            return Err(CoreError::Config(format!(
                "{key}.size_m: a capsule's length ({}) must be at least twice its radius ({})",
                self.size_m[1], self.size_m[0]
            )));
        }
        Ok(())
    }
}

impl SceneConfig {
    /// The training object of `kind` (`trials.objects`) at the scene's sizes: the sphere of
    /// `sphere_radius_m`, or the upright cylinder of `cylinder_radius_m` and
    /// `cylinder_height_m`, named `"sphere"` and `"cylinder"`.
    pub fn training_object(&self, kind: ObjectKind) -> ObjectSpec {
        match kind {
            ObjectKind::Sphere => {
                ObjectSpec::new("sphere", ShapeKind::Sphere, &[self.sphere_radius_m])
            }
            ObjectKind::Cylinder => ObjectSpec::new(
                "cylinder",
                ShapeKind::Cylinder,
                &[self.cylinder_radius_m, self.cylinder_height_m],
            ),
        }
    }

    /// The object a trial whose training object is `kind` uses: the scene's `test_object`
    /// if it has one (it replaces both training objects), else [`Self::training_object`].
    pub fn trial_object(&self, kind: ObjectKind) -> ObjectSpec {
        self.test_object.clone().unwrap_or_else(|| self.training_object(kind))
    }
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            table_top_z_m: -0.26,
            table_centre_xy_m: [0.30, 0.0],
            table_half_extents_m: [0.25, 0.35],
            table_friction: 0.5,
            torso: true,
            object_xy_m: [0.30, 0.0],
            sphere_radius_m: 0.02,
            cylinder_radius_m: 0.02,
            cylinder_height_m: 0.06,
            object_density_kg_m3: 500.0,
            object_friction: 1.0,
            test_object: None,
        }
    }
}

/// The farthest a position of the scene may lie from the shoulder along an axis, and the
/// largest half extent of the table, m: the arm reaches about 0.52 m, and sizes near the
/// largest float made Parry's contact search index out of bounds (issue 25, C10).
pub const MAX_SCENE_M: f64 = 10.0;

/// The keys of `[scene]`.
pub const SPEC: SectionSpec = SectionSpec {
    name: "scene",
    meaning: "table, torso and objects, in the shoulder frame (x forward, y left, z up)",
    fields: &[
        F::new("table_top_z_m", "m", Within(-1.0, 0.5), "height of the table top"),
        F::new(
            "table_centre_xy_m",
            "m",
            Within(-MAX_SCENE_M, MAX_SCENE_M),
            "centre of the table top, [x, y]",
        ),
        F::new(
            "table_half_extents_m",
            "m",
            PositiveAtMost(MAX_SCENE_M),
            "half extents of the table top, [x, y]",
        ),
        F::new("table_friction", "", NonNegative, "friction coefficient of the table"),
        F::new("torso", "", Bool, "include the fixed torso box beside the shoulder"),
        F::new(
            "object_xy_m",
            "m",
            Within(-MAX_SCENE_M, MAX_SCENE_M),
            "where the object starts on the table, [x, y]",
        ),
        F::new("sphere_radius_m", "m", Within(0.003, 0.2), "radius of the training sphere"),
        F::new("cylinder_radius_m", "m", Within(0.003, 0.2), "radius of the training cylinder"),
        F::new(
            "cylinder_height_m",
            "m",
            Within(0.006, 0.5),
            "full height of the training cylinder (upright)",
        ),
        F::new("object_density_kg_m3", "kg/m^3", Positive, "density of every object"),
        F::new("object_friction", "", NonNegative, "friction coefficient of the objects"),
        F::new(
            "test_object",
            "",
            Rule("absent, or an object table (see [object])"),
            "replaces both training objects in every trial (generalisation tests)",
        ),
    ],
};

impl SceneConfig {
    /// Checks every key of `[scene]` against [`SPEC`].
    pub(crate) fn validate(&self) -> Result<()> {
        let s = &SPEC;
        s.f64("table_top_z_m", self.table_top_z_m)?;
        s.f64_each("table_centre_xy_m", &self.table_centre_xy_m)?;
        s.f64_each("table_half_extents_m", &self.table_half_extents_m)?;
        s.f64("table_friction", self.table_friction)?;
        s.f64_each("object_xy_m", &self.object_xy_m)?;
        s.f64("sphere_radius_m", self.sphere_radius_m)?;
        s.f64("cylinder_radius_m", self.cylinder_radius_m)?;
        s.f64("cylinder_height_m", self.cylinder_height_m)?;
        s.f64("object_density_kg_m3", self.object_density_kg_m3)?;
        s.f64("object_friction", self.object_friction)?;
        if let Some(o) = &self.test_object {
            o.validate("scene.test_object")?;
        }
        Ok(())
    }
}
