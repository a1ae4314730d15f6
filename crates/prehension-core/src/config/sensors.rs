//! `[sensors]`: sensor encodings (paper, "The sensors") and ablation switches.

use serde::{Deserialize, Serialize};

use super::schema::{Allowed::*, FieldSpec as F, SectionSpec};
use crate::error::Result;

/// Sensor encodings (paper, "The sensors") and ablation switches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Slope of the logistic applied to contact counts (default: 0.2).
    pub touch_slope: f64,
    /// Each vision axis is clipped to +-range then divided by it, m (default: 0.8).
    pub vision_range_m: f64,
    /// Ablation: `false` feeds zeros to the touch sensors (default: true).
    pub touch: bool,
    /// Ablation: `false` feeds zeros to the vision sensors (default: true).
    pub vision: bool,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self { touch_slope: 0.2, vision_range_m: 0.8, touch: true, vision: true }
    }
}

/// The keys of `[sensors]`.
pub const SPEC: SectionSpec = SectionSpec {
    name: "sensors",
    meaning: "sensor encodings and ablation switches",
    fields: &[
        F::new("touch_slope", "", Positive, "slope of the logistic applied to contact counts"),
        F::new("vision_range_m", "m", Positive, "vision axes are clipped to +-range, then scaled"),
        F::new("touch", "", Bool, "false: zeros to the touch sensors (ablation)"),
        F::new("vision", "", Bool, "false: zeros to the vision sensors (ablation)"),
    ],
};

impl SensorConfig {
    /// Checks every key of `[sensors]` against [`SPEC`].
    pub(crate) fn validate(&self) -> Result<()> {
        SPEC.f64("touch_slope", self.touch_slope)?;
        SPEC.f64("vision_range_m", self.vision_range_m)?;
        Ok(())
    }
}
