//! `[body]`: joint ranges (paper, "The robot"), limb radii and the total mass.

use serde::{Deserialize, Serialize};

use super::schema::{Allowed::*, FieldSpec as F, SectionSpec};
use crate::error::Result;

/// Joint ranges (paper, "The robot") and mass.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BodyConfig {
    /// Total mass of arm and hand spread by volume at one density, kg (default: 0.52047).
    pub total_mass_kg: f64,
    /// Radius of the upper-arm capsule, m (default: 0.022).
    pub upper_arm_radius_m: f64,
    /// Radius of the forearm capsule, m (default: 0.018).
    pub forearm_radius_m: f64,
    /// Ranges of the arm joints A..G, `[lo, hi]` each, degrees (default: the paper's).
    pub arm_ranges_deg: [[f64; 2]; 7],
    /// MP flexion range of the four fingers, degrees (default: [-90, 0]).
    pub mp_flexion_deg: [f64; 2],
    /// MP abduction ranges of index, middle, ring, pinky, degrees (default: the paper's).
    pub mp_abduction_deg: [[f64; 2]; 4],
    /// PIP and DIP flexion range, degrees (default: [-90, 0]).
    pub ip_flexion_deg: [f64; 2],
    /// Thumb MP-A supination/pronation range, degrees (default: [-120, 0]).
    pub thumb_supination_deg: [f64; 2],
    /// Thumb MP-A abduction/adduction range, degrees (default: [-15, 90]).
    pub thumb_abduction_deg: [f64; 2],
    /// Thumb MP-B and PIP flexion range, degrees (default: [-90, 0]).
    pub thumb_flexion_deg: [f64; 2],
    /// Angle between the open thumb and the fingers in the palm plane, degrees (default: 90).
    pub thumb_rest_angle_deg: f64,
}

impl Default for BodyConfig {
    fn default() -> Self {
        Self {
            total_mass_kg: 0.52047,
            upper_arm_radius_m: 0.022,
            forearm_radius_m: 0.018,
            arm_ranges_deg: [
                [-140.0, 60.0],
                [-90.0, 90.0],
                [-60.0, 90.0],
                [-170.0, 0.0],
                [-90.0, 90.0],
                [-30.0, 30.0],
                [-90.0, 90.0],
            ],
            mp_flexion_deg: [-90.0, 0.0],
            mp_abduction_deg: [[-7.0, 0.0], [-2.0, 2.0], [-2.0, 5.0], [0.0, 7.0]],
            ip_flexion_deg: [-90.0, 0.0],
            thumb_supination_deg: [-120.0, 0.0],
            thumb_abduction_deg: [-15.0, 90.0],
            thumb_flexion_deg: [-90.0, 0.0],
            thumb_rest_angle_deg: 90.0,
        }
    }
}

/// The keys of `[body]`.
pub const SPEC: SectionSpec = SectionSpec {
    name: "body",
    meaning: "joint ranges, limb radii and the total mass of the arm and hand",
    fields: &[
        F::new("total_mass_kg", "kg", Positive, "mass of arm and hand (paper: 520.47 g)"),
        F::new("upper_arm_radius_m", "m", Within(0.005, 0.05), "radius of the upper-arm capsule"),
        F::new("forearm_radius_m", "m", Within(0.005, 0.05), "radius of the forearm capsule"),
        F::new("arm_ranges_deg", "deg", Ordered, "ranges of the arm joints A..G, [lo, hi] each"),
        F::new("mp_flexion_deg", "deg", Ordered, "MP flexion range of the four fingers"),
        F::new(
            "mp_abduction_deg",
            "deg",
            Ordered,
            "MP abduction ranges: index, middle, ring, pinky",
        ),
        F::new("ip_flexion_deg", "deg", Ordered, "PIP and DIP flexion range"),
        F::new("thumb_supination_deg", "deg", Ordered, "thumb MP-A supination/pronation range"),
        F::new("thumb_abduction_deg", "deg", Ordered, "thumb MP-A abduction/adduction range"),
        F::new("thumb_flexion_deg", "deg", Ordered, "thumb MP-B and PIP flexion range"),
        F::new(
            "thumb_rest_angle_deg",
            "deg",
            Within(0.0, 90.0),
            "angle between the open thumb and the fingers, in the palm plane",
        ),
    ],
};

impl BodyConfig {
    /// Checks every key of `[body]` against [`SPEC`].
    pub(crate) fn validate(&self) -> Result<()> {
        let s = &SPEC;
        s.f64("total_mass_kg", self.total_mass_kg)?;
        s.f64("upper_arm_radius_m", self.upper_arm_radius_m)?;
        s.f64("forearm_radius_m", self.forearm_radius_m)?;
        for (i, r) in self.arm_ranges_deg.iter().enumerate() {
            s.pair("arm_ranges_deg", Some(i), *r)?;
        }
        s.pair("mp_flexion_deg", None, self.mp_flexion_deg)?;
        for (i, r) in self.mp_abduction_deg.iter().enumerate() {
            s.pair("mp_abduction_deg", Some(i), *r)?;
        }
        s.pair("ip_flexion_deg", None, self.ip_flexion_deg)?;
        s.pair("thumb_supination_deg", None, self.thumb_supination_deg)?;
        s.pair("thumb_abduction_deg", None, self.thumb_abduction_deg)?;
        s.pair("thumb_flexion_deg", None, self.thumb_flexion_deg)?;
        s.f64("thumb_rest_angle_deg", self.thumb_rest_angle_deg)?;
        Ok(())
    }
}
