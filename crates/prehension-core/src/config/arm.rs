//! `[arm]`: how muscle forces become joint torques, and the PD ablation.

use serde::{Deserialize, Serialize};

use super::schema::{Allowed::*, FieldSpec as F, SectionSpec};
use crate::error::Result;

/// Arm actuation: muscles (the paper) or PD position motors (ablation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ArmActuator {
    /// 14 Hill muscles in antagonist pairs (the paper).
    Muscle,
    /// A PD position servo per joint whose target is the joint angle at which the two motor
    /// neurons' muscles would balance (ablation: no elasticity, no force-length curve).
    Pd,
}

/// From muscle forces to joint torques.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmConfig {
    /// `muscle` (paper) or `pd` (ablation) (default: `muscle`).
    pub actuator: ArmActuator,
    /// N·m per muscle force unit, joints A..G, SPEC.md section 3 (default: see `config`).
    pub torque_scale_nm: [f64; 7],
    /// Passive viscous damping of each arm joint, N·m·s/rad (default: see `config`).
    pub joint_damping_nms: [f64; 7],
    /// PD ablation: proportional gain of each joint, N·m/rad (default: see `config`).
    pub pd_stiffness_nm_rad: [f64; 7],
    /// PD ablation: derivative gain of each joint, N·m·s/rad (default: see `config`).
    pub pd_damping_nms: [f64; 7],
}

impl Default for ArmConfig {
    fn default() -> Self {
        Self {
            actuator: ArmActuator::Muscle,
            torque_scale_nm: [0.006, 0.002, 0.004, 0.006, 0.002, 0.001, 0.001],
            joint_damping_nms: [0.15, 0.15, 0.05, 0.08, 0.02, 0.01, 0.01],
            pd_stiffness_nm_rad: [8.0, 12.0, 3.0, 4.0, 1.0, 0.3, 0.3],
            pd_damping_nms: [0.4, 0.6, 0.1, 0.2, 0.03, 0.01, 0.01],
        }
    }
}

/// The keys of `[arm]`.
pub const SPEC: SectionSpec = SectionSpec {
    name: "arm",
    meaning: "how muscle forces become joint torques, and the PD ablation",
    fields: &[
        F::new("actuator", "", OneOf(&["muscle", "pd"]), "muscles (paper) or PD servos (ablation)"),
        F::new(
            "torque_scale_nm",
            "N m per force unit",
            Positive,
            "joint torque = (F_antagonist - F_agonist) x scale, joints A..G",
        ),
        F::new("joint_damping_nms", "N m s/rad", NonNegative, "passive damping of each arm joint"),
        F::new("pd_stiffness_nm_rad", "N m/rad", NonNegative, "PD ablation: proportional gains"),
        F::new("pd_damping_nms", "N m s/rad", NonNegative, "PD ablation: derivative gains"),
    ],
};

impl ArmConfig {
    /// Checks every key of `[arm]` against [`SPEC`].
    pub(crate) fn validate(&self) -> Result<()> {
        let s = &SPEC;
        for i in 0..7 {
            s.f64_at("torque_scale_nm", i, self.torque_scale_nm[i])?;
            s.f64_at("joint_damping_nms", i, self.joint_damping_nms[i])?;
            s.f64_at("pd_stiffness_nm_rad", i, self.pd_stiffness_nm_rad[i])?;
            s.f64_at("pd_damping_nms", i, self.pd_damping_nms[i])?;
        }
        Ok(())
    }
}
