//! `[physics]`: time stepping and contact handling of the Rapier simulation.

use serde::{Deserialize, Serialize};

use super::schema::{Allowed::*, FieldSpec as F, SectionSpec};
use crate::error::{config_err, Result};

/// Time stepping and contact handling (the reasons for each value: docs/decisions.md,
/// "Config history"). The robot is one 27-DOF multibody, each Rapier step one solver
/// iteration of `pgs_iterations` PGS sweeps, without CCD; the keys that chose otherwise are
/// [retired](super::retired).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsConfig {
    /// Control period, s: sensors, network and motors update once per period (default: 0.01).
    pub control_dt_s: f64,
    /// Rapier steps per control period, every actuator recomputed before each (default: 1).
    pub steps_per_control: usize,
    /// Projected Gauss-Seidel iterations in each substep (default: 16).
    pub pgs_iterations: usize,
    /// Gravitational acceleration along -z, m/s^2 (default: 9.81).
    pub gravity_m_s2: f64,
    /// Friction coefficient of the robot's segments (default: 1.0).
    pub robot_friction: f64,
    /// Natural frequency of Rapier's contact constraints (contact softness), Hz (default: 300).
    pub contact_natural_frequency: f64,
    /// Damping ratio of Rapier's contact constraints (default: 10).
    pub contact_damping_ratio: f64,
    /// Distance under which Rapier creates (predictive) contact points, m (default: 0.002).
    pub prediction_distance_m: f64,
    /// Largest signed distance of a manifold point that counts as contact, m (default: 0.001).
    pub contact_distance_m: f64,
    /// Rapier's `friction_in_bias_pass`: friction solved in both solver passes (default: true).
    pub friction_in_bias_pass: bool,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self {
            control_dt_s: 0.01,
            steps_per_control: 1,
            pgs_iterations: 16,
            gravity_m_s2: 9.81,
            robot_friction: 1.0,
            contact_natural_frequency: 300.0,
            contact_damping_ratio: 10.0,
            prediction_distance_m: 0.002,
            contact_distance_m: 0.001,
            friction_in_bias_pass: true,
        }
    }
}

/// The Rapier step (`control_dt_s / steps_per_control`) the accuracy study covers, s.
const RAPIER_STEP_S: [f64; 2] = [0.0005, 0.01];

/// The keys of `[physics]`.
pub const SPEC: SectionSpec = SectionSpec {
    name: "physics",
    meaning: "time stepping and contact parameters of the Rapier simulation",
    fields: &[
        F::new("control_dt_s", "s", Within(0.001, 0.02), "control period (paper: 10 ms)")
            .also("control_dt_s / steps_per_control in [0.0005, 0.01] s"),
        F::new("steps_per_control", "", Int(1, 20), "Rapier steps per control period")
            .also("control_dt_s / steps_per_control in [0.0005, 0.01] s"),
        F::new("pgs_iterations", "", Int(1, 256), "PGS iterations in each substep"),
        F::new("gravity_m_s2", "m/s^2", NonNegative, "gravitational acceleration, along -z"),
        F::new("robot_friction", "", NonNegative, "friction coefficient of the robot"),
        F::new("contact_natural_frequency", "Hz", Positive, "contact softness: frequency"),
        F::new("contact_damping_ratio", "", Positive, "contact softness: damping ratio"),
        F::new(
            "prediction_distance_m",
            "m",
            NonNegativeAtMost(0.1),
            "distance under which Rapier creates predictive contact points",
        ),
        F::new(
            "contact_distance_m",
            "m",
            NonNegativeAtMost(0.1),
            "a manifold point at most this far counts as a real contact",
        ),
        F::new("friction_in_bias_pass", "", Bool, "friction in both solver passes"),
    ],
};

impl PhysicsConfig {
    /// Checks every key of `[physics]` against [`SPEC`].
    pub(crate) fn validate(&self) -> Result<()> {
        let s = &SPEC;
        s.f64("control_dt_s", self.control_dt_s)?;
        s.int("steps_per_control", self.steps_per_control as u64)?;
        let step = self.control_dt_s / self.steps_per_control as f64;
        if !(RAPIER_STEP_S[0]..=RAPIER_STEP_S[1]).contains(&step) {
            return Err(config_err(
                "physics.control_dt_s / physics.steps_per_control",
                step,
                "the Rapier step must be in [0.0005, 0.01] s",
            ));
        }
        s.int("pgs_iterations", self.pgs_iterations as u64)?;
        s.f64("gravity_m_s2", self.gravity_m_s2)?;
        s.f64("robot_friction", self.robot_friction)?;
        s.f64("contact_natural_frequency", self.contact_natural_frequency)?;
        s.f64("contact_damping_ratio", self.contact_damping_ratio)?;
        s.f64("prediction_distance_m", self.prediction_distance_m)?;
        s.f64("contact_distance_m", self.contact_distance_m)?;
        Ok(())
    }
}
