//! `[hand]`: the hand's two control variables and its compliant finger servo.

use serde::{Deserialize, Serialize};

use super::schema::{Allowed::*, FieldSpec as F, SectionSpec};
use crate::error::Result;

/// The hand's two control variables and its compliant servo (the reasons for the values:
/// docs/decisions.md, "Config history").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HandConfig {
    /// Maximum joint speed of the finger servo, rad/s; the paper's is 0.30 (default: 0.45).
    pub max_velocity_rad_s: f64,
    /// Commanded speed = gain x (target - angle), 1/s (default: 5).
    pub gain_per_s: f64,
    /// Torque cap of each flexion servo, above which the finger yields, N·m (default: 0.05).
    pub max_torque_nm: f64,
    /// Torque cap of the servos holding the abduction DOFs at 0, N·m (default: 0.05).
    pub abduction_max_torque_nm: f64,
    /// Compliant fingers (paper) or a stiff position servo (ablation) (default: true).
    pub compliant: bool,
    /// Stiffness of the compliant servo's spring, N·m/rad (default: 2).
    pub servo_stiffness_nm_rad: f64,
    /// Damping of the compliant servo's joint, N·m·s/rad (default: 0.001).
    pub servo_damping_nms: f64,
    /// Stiffness of the stiff fingers' servo (damping 1% of it), N·m/rad (default: 20).
    pub stiff_stiffness_nm_rad: f64,
    /// Target of the distal joint (DIP; thumb PIP) as a multiple of theta (default: 2/3).
    pub distal_ratio: f64,
    /// Thumb MP-A abduction target as a multiple of the thumb's theta (default: -1).
    pub thumb_abduction_ratio: f64,
    /// Thumb MP-A supination target as a multiple of theta, SPEC.md section 3 (default: -2/3).
    pub thumb_supination_ratio: f64,
}

impl Default for HandConfig {
    fn default() -> Self {
        Self {
            max_velocity_rad_s: 0.45,
            gain_per_s: 5.0,
            max_torque_nm: 0.05,
            abduction_max_torque_nm: 0.05,
            compliant: true,
            servo_stiffness_nm_rad: 2.0,
            servo_damping_nms: 1e-3,
            stiff_stiffness_nm_rad: 20.0,
            distal_ratio: 2.0 / 3.0,
            thumb_abduction_ratio: -1.0,
            thumb_supination_ratio: -2.0 / 3.0,
        }
    }
}

/// The keys of `[hand]`.
pub const SPEC: SectionSpec = SectionSpec {
    name: "hand",
    meaning: "finger coupling and the compliant velocity servo",
    fields: &[
        F::new("max_velocity_rad_s", "rad/s", Positive, "maximum speed of the finger servo"),
        F::new("gain_per_s", "1/s", Positive, "commanded speed = gain x (target - angle)"),
        F::new("max_torque_nm", "N m", Positive, "torque cap of each flexion servo"),
        F::new("abduction_max_torque_nm", "N m", Positive, "torque cap holding abduction at 0"),
        F::new("compliant", "", Bool, "compliant fingers (paper) or stiff ones (ablation)"),
        F::new("servo_stiffness_nm_rad", "N m/rad", Positive, "compliant servo's spring"),
        F::new("servo_damping_nms", "N m s/rad", NonNegative, "compliant servo's damping"),
        F::new("stiff_stiffness_nm_rad", "N m/rad", Positive, "stiff fingers' position servo"),
        F::new("distal_ratio", "", Within(-2.0, 2.0), "distal joint target as a multiple of theta"),
        F::new(
            "thumb_abduction_ratio",
            "",
            Within(-2.0, 2.0),
            "thumb MP-A abduction target as a multiple of theta",
        ),
        F::new(
            "thumb_supination_ratio",
            "",
            Within(-2.0, 2.0),
            "thumb MP-A supination target as a multiple of theta",
        ),
    ],
};

impl HandConfig {
    /// Checks every key of `[hand]` against [`SPEC`].
    pub(crate) fn validate(&self) -> Result<()> {
        let s = &SPEC;
        s.f64("max_velocity_rad_s", self.max_velocity_rad_s)?;
        s.f64("gain_per_s", self.gain_per_s)?;
        s.f64("max_torque_nm", self.max_torque_nm)?;
        s.f64("abduction_max_torque_nm", self.abduction_max_torque_nm)?;
        s.f64("servo_stiffness_nm_rad", self.servo_stiffness_nm_rad)?;
        s.f64("servo_damping_nms", self.servo_damping_nms)?;
        s.f64("stiff_stiffness_nm_rad", self.stiff_stiffness_nm_rad)?;
        s.f64("distal_ratio", self.distal_ratio)?;
        s.f64("thumb_abduction_ratio", self.thumb_abduction_ratio)?;
        s.f64("thumb_supination_ratio", self.thumb_supination_ratio)?;
        Ok(())
    }
}
