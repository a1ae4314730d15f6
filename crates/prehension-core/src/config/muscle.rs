//! `[muscle]`: the Hill muscle constants of eq. 1.

use serde::{Deserialize, Serialize};

use super::schema::{Allowed::*, FieldSpec as F, SectionSpec};
use crate::error::{config_err, Result};

/// Hill muscle constants of eq. 1 (identical for all 14 muscles but `t_max`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MuscleConfig {
    /// Passive shape factor K_sh (default: 3).
    pub k_sh: f64,
    /// Resting length R_L (default: 2.5).
    pub rest_length: f64,
    /// Maximum length L_max (default: 3.7).
    pub max_length: f64,
    /// Length reached at the end of a joint's range, SPEC.md section 3 (default: 1.3).
    pub min_length: f64,
    /// Viscosity b of T_V = b dx/dt (default: 0.9).
    pub viscosity: f64,
    /// Maximum force T_max of each joint's two muscles, joints A..G (default: the paper's).
    pub t_max: [f64; 7],
}

impl Default for MuscleConfig {
    fn default() -> Self {
        Self {
            k_sh: 3.0,
            rest_length: 2.5,
            max_length: 3.7,
            min_length: 1.3,
            viscosity: 0.9,
            t_max: [300.0, 3000.0, 300.0, 300.0, 300.0, 200.0, 200.0],
        }
    }
}

const ORDER: &str = "min_length < rest_length < max_length";

/// The keys of `[muscle]`.
pub const SPEC: SectionSpec = SectionSpec {
    name: "muscle",
    meaning: "Hill muscle constants of eq. 1 (in muscle length units)",
    fields: &[
        F::new("k_sh", "", Positive, "passive shape factor K_sh"),
        F::new("rest_length", "", Positive, "resting length R_L").also(ORDER),
        F::new("max_length", "", Finite, "maximum length L_max").also(ORDER),
        F::new("min_length", "", Positive, "length at the end of a joint's range").also(ORDER),
        F::new("viscosity", "", NonNegative, "viscosity b of T_V = b dx/dt"),
        F::new("t_max", "", Positive, "maximum force T_max of each joint's muscles, A..G"),
    ],
};

impl MuscleConfig {
    /// Checks every key of `[muscle]` against [`SPEC`].
    pub(crate) fn validate(&self) -> Result<()> {
        let s = &SPEC;
        s.f64("k_sh", self.k_sh)?;
        s.f64("rest_length", self.rest_length)?;
        s.f64("min_length", self.min_length)?;
        s.f64("max_length", self.max_length)?;
        if !(self.min_length < self.rest_length && self.rest_length < self.max_length) {
            return Err(config_err(
                "muscle.max_length",
                self.max_length,
                &format!("must satisfy {ORDER}"),
            ));
        }
        s.f64("viscosity", self.viscosity)?;
        for (i, t) in self.t_max.iter().enumerate() {
            s.f64_at("t_max", i, *t)?;
        }
        Ok(())
    }
}
