//! `[trials]`: the evaluation protocol (paper, "The adaptive process"; SPEC.md section 6).

use serde::{Deserialize, Serialize};

use super::schema::{Allowed::*, FieldSpec as F, SectionSpec};
use crate::error::{config_err, CoreError, Result};

/// Which training object a trial uses (`trials.objects`): the name of one of the scene's
/// two training objects, whose spec is [`super::SceneConfig::training_object`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectKind {
    /// The sphere.
    Sphere,
    /// The upright cylinder.
    Cylinder,
}

/// When an elevated object touching the hand counts as grasped (eq. 3's grasp term).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspRule {
    /// The paper's words: elevated and in contact with the hand.
    Contact,
    /// Also moving with the hand: the object's speed relative to the hand's barycentre is
    /// at most `trials.grasp_max_slip_m_s`.
    WithHand,
}

/// The evaluation protocol (paper, "The adaptive process"; SPEC.md section 6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrialConfig {
    /// Control steps per trial (default: 400, 4 s).
    pub steps: usize,
    /// First scored step, 0-based: steps 201..400 are scored (default: 200).
    pub score_from_step: usize,
    /// Number of trials per evaluation; trial i uses posture i (default: 18).
    pub count: usize,
    /// Starting arm postures, joints A..G in degrees, hand open (default: 18, SPEC.md).
    pub postures_deg: Vec<[f64; 7]>,
    /// Training objects cycled over the trials (default: sphere, cylinder).
    pub objects: Vec<ObjectKind>,
    /// "Elevated": lowest point this far above the table, touching no table, m (default: 0.01).
    pub grasp_min_height_m: f64,
    /// What a grasp needs besides contact and elevation, SPEC.md section 6 (default: `contact`).
    pub grasp_rule: GraspRule,
    /// With `with_hand`: largest object speed relative to the hand, m/s (default: 0.1).
    pub grasp_max_slip_m_s: f64,
    /// Reach term coefficient per centimetre of eq. 3 (default: 0.25).
    pub reach_coefficient_per_cm: f64,
    /// Weight of eq. 3's grasp term (default: 500).
    pub grasp_weight: f64,
}

/// The 18 default starting postures (degrees, joints A..G): hand open above the table, spread
/// over shoulder flexion (B), elbow (D), abduction (A) and forearm twist (E).
pub fn default_postures_deg() -> Vec<[f64; 7]> {
    let mut out = Vec::with_capacity(18);
    for &(a, e) in &[(-10.0, 0.0), (5.0, 45.0)] {
        for &b in &[35.0, 55.0, 75.0] {
            for &d in &[-55.0, -80.0, -105.0] {
                out.push([a, b, 0.0, d, e, 0.0, 0.0]);
            }
        }
    }
    out
}

impl Default for TrialConfig {
    fn default() -> Self {
        Self {
            steps: 400,
            score_from_step: 200,
            count: 18,
            postures_deg: default_postures_deg(),
            objects: vec![ObjectKind::Sphere, ObjectKind::Cylinder],
            grasp_min_height_m: 0.01,
            grasp_rule: GraspRule::Contact,
            grasp_max_slip_m_s: 0.1,
            reach_coefficient_per_cm: 0.25,
            grasp_weight: 500.0,
        }
    }
}

/// The keys of `[trials]`.
pub const SPEC: SectionSpec = SectionSpec {
    name: "trials",
    meaning: "the trials of an evaluation: length, scoring window, postures, objects, eq. 3",
    fields: &[
        // 100,000 steps = 1000 s of the paper's 4-s trials; a recorded trial keeps every step.
        F::new("steps", "steps", Int(1, 100_000), "control steps per trial (paper: 400)"),
        F::new("score_from_step", "steps", Rule("integer < trials.steps"), "first scored step"),
        F::new("count", "", IntAtLeast(1), "trials per evaluation; trial i uses posture i")
            .also("<= the number of postures"),
        F::new(
            "postures_deg",
            "deg",
            Rule("a list of [A, B, C, D, E, F, G], each angle within its body.arm_ranges_deg"),
            "starting arm postures, hand open",
        ),
        F::new(
            "objects",
            "",
            Rule("a non-empty list of sphere, cylinder"),
            "training objects, cycled over the trials",
        ),
        F::new(
            "grasp_min_height_m",
            "m",
            NonNegative,
            "elevated: lowest point at least this far above the table, touching no table",
        ),
        F::new(
            "grasp_rule",
            "",
            OneOf(&["contact", "with_hand"]),
            "grasped: elevated and touching the hand (contact), and moving with it (with_hand)",
        ),
        F::new("grasp_max_slip_m_s", "m/s", Positive, "with_hand: largest speed relative to hand"),
        // Eq. 3's coefficients (0.25, 500) within a factor of over 1000: a weight near the
        // largest float overflows the sum of a trial's terms, and every fitness became 0.
        F::new("reach_coefficient_per_cm", "1/cm", Within(0.0, 1e6), "eq. 3's reach coefficient"),
        F::new("grasp_weight", "", Within(0.0, 1e6), "eq. 3's weight of the grasp term"),
    ],
};

impl TrialConfig {
    /// Checks every key of `[trials]` against [`SPEC`]; postures against `arm_ranges_deg`.
    pub(crate) fn validate(&self, arm_ranges_deg: &[[f64; 2]; 7]) -> Result<()> {
        let s = &SPEC;
        s.int("steps", self.steps as u64)?;
        if self.score_from_step >= self.steps {
            return Err(config_err(
                "trials.score_from_step",
                self.score_from_step,
                &format!("must be < trials.steps ({})", self.steps),
            ));
        }
        s.int("count", self.count as u64)?;
        if self.count > self.postures_deg.len() {
            return Err(config_err(
                "trials.count",
                self.count,
                &format!(
                    "must be <= the number of postures in trials.postures_deg ({})",
                    self.postures_deg.len()
                ),
            ));
        }
        for (i, pst) in self.postures_deg.iter().enumerate() {
            for (j, v) in pst.iter().enumerate() {
                let [lo, hi] = arm_ranges_deg[j];
                let joint = F::new("postures_deg", "deg", Within(lo, hi), "");
                // The range is another key's: say which, so that narrowing it explains itself.
                joint.check_f64(&format!("trials.postures_deg[{i}][{j}]"), *v).map_err(|e| {
                    CoreError::Config(format!("{e} (joint {j}'s range: body.arm_ranges_deg[{j}])"))
                })?;
            }
        }
        if self.objects.is_empty() {
            return Err(config_err(
                "trials.objects",
                "[]",
                "must list at least one of sphere, cylinder",
            ));
        }
        s.f64("grasp_min_height_m", self.grasp_min_height_m)?;
        s.f64("grasp_max_slip_m_s", self.grasp_max_slip_m_s)?;
        s.f64("reach_coefficient_per_cm", self.reach_coefficient_per_cm)?;
        s.f64("grasp_weight", self.grasp_weight)?;
        Ok(())
    }
}
