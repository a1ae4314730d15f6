//! `[analysis]`: the generalisation tests of the analysis commands (SPEC.md section 7,
//! Figure 7), run by the Python driver and validated here.

use serde::{Deserialize, Serialize};

use super::scene::{ObjectSpec, ShapeKind};
use super::schema::{Allowed::*, FieldSpec as F, SectionSpec};
use crate::error::{config_err, Result};

/// The generalisation tests of the analysis commands (SPEC.md section 7, Figure 7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnalysisConfig {
    /// Object positions tested, a grid of `[nx, ny]` points, both ends included (default:
    /// [10, 6], the paper's 60).
    pub position_grid: [usize; 2],
    /// The x range of the position grid, near to far, m (default: [0.22, 0.38]).
    pub position_x_m: [f64; 2],
    /// The y range of the position grid, right to left, m (default: [-0.10, 0.10]).
    pub position_y_m: [f64; 2],
    /// The objects of `prehension-rs test objects`, SPEC.md section 7 (default: 8 objects).
    pub test_objects: Vec<ObjectSpec>,
}

impl Default for AnalysisConfig {
    fn default() -> Self {
        use ShapeKind::*;
        Self {
            position_grid: [10, 6],
            position_x_m: [0.22, 0.38],
            position_y_m: [-0.10, 0.10],
            test_objects: vec![
                ObjectSpec::new("small sphere", Sphere, &[0.015]),
                ObjectSpec::new("large sphere", Sphere, &[0.0275]),
                ObjectSpec::new("thin cylinder", Cylinder, &[0.01, 0.08]),
                ObjectSpec::new("wide cylinder", Cylinder, &[0.03, 0.04]),
                ObjectSpec::new("tall cylinder", Cylinder, &[0.02, 0.09]),
                ObjectSpec::new("box", Box, &[0.03, 0.03, 0.05]),
                ObjectSpec::new("capsule", Capsule, &[0.015, 0.07]),
                ObjectSpec::new("ellipsoid", Ellipsoid, &[0.025, 0.018, 0.02]),
            ],
        }
    }
}

/// The most points of the position test's grid (the default has 60).
const MAX_POSITION_POINTS: usize = 10_000;
/// The farthest object position of the position test from the shoulder, m (the arm reaches
/// about 0.52 m).
const MAX_POSITION_M: f64 = 10.0;

/// The keys of `[analysis]`.
pub const SPEC: SectionSpec = SectionSpec {
    name: "analysis",
    meaning: "test conditions of the analysis commands (read by the Python driver)",
    fields: &[
        F::new("position_grid", "points", Int(1, 1000), "[nx, ny] object positions tested")
            .also("nx x ny <= 10000 points"),
        F::new(
            "position_x_m",
            "m",
            OrderedWithin(-MAX_POSITION_M, MAX_POSITION_M),
            "x range of the position grid, near to far",
        ),
        F::new(
            "position_y_m",
            "m",
            OrderedWithin(-MAX_POSITION_M, MAX_POSITION_M),
            "y range of the position grid, right to left",
        ),
        F::new(
            "test_objects",
            "",
            Rule("a list of object tables (see [object])"),
            "the objects of `prehension-rs test objects`",
        ),
    ],
};

impl AnalysisConfig {
    /// Checks every key of `[analysis]` against [`SPEC`].
    pub(crate) fn validate(&self) -> Result<()> {
        let s = &SPEC;
        s.int_at("position_grid", 0, self.position_grid[0] as u64)?;
        s.int_at("position_grid", 1, self.position_grid[1] as u64)?;
        // The test's work is the product: each point is an evaluation of every trial.
        let points = self.position_grid[0] * self.position_grid[1];
        if points > MAX_POSITION_POINTS {
            return Err(config_err(
                "analysis.position_grid",
                format!("{:?} ({points} points)", self.position_grid),
                &format!("must have at most {MAX_POSITION_POINTS} points (x count times y count)"),
            ));
        }
        s.pair("position_x_m", None, self.position_x_m)?;
        s.pair("position_y_m", None, self.position_y_m)?;
        for (i, o) in self.test_objects.iter().enumerate() {
            o.validate(&format!("analysis.test_objects[{i}]"))?;
        }
        Ok(())
    }
}
