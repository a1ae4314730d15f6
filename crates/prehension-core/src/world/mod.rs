//! The Rapier world: the robot as one reduced-coordinate multibody of 27 DOFs rooted at a
//! fixed shoulder mount, the fixed table and torso, and one free object; built once per object spec as a template (the config's trial
//! objects up front, any other spec on its first reset), copied for every trial, stepped one
//! control period at a time.
//!
//! Every 2-DOF joint is two revolute joints with a massless spacer link between them: a
//! Rapier multibody joint with exactly two free rotations panics ("not yet implemented"),
//! and Rapier's own MJCF loader builds such joints the same way. Nothing sleeps, the robot
//! does not collide with itself (collision groups), joint limits are Rapier's.

use rapier::prelude::*;

use crate::body::{ArmHand, DofRole, Shape, TouchPart, N_DOFS, V3};
use crate::config::{ArmActuator, Config, ObjectSpec, ShapeKind};
use crate::hand;
use crate::muscle::HillMuscle;

mod actuate;
mod build;
mod contacts;
#[cfg(test)]
mod tests;

use self::build::build;

/// Number of touch sensors: thumb, index, middle, ring, pinky, palm+wrist.
pub use crate::network::N_TOUCH;

/// Half the thickness of the table slab under its top (`scene.table_top_z_m`), m.
pub const TABLE_HALF_THICKNESS_M: f64 = 0.02;
const NOT_ROBOT: u8 = u8::MAX;

/// How the arm is driven during one control period.
#[derive(Debug, Clone, Copy)]
pub enum ArmCommand {
    /// Activations of the 14 muscles in [0, 1]: joint j's agonist is `2j`, antagonist `2j+1`.
    Muscles([f64; 14]),
    /// PD position servo (an implicit joint spring and damper) to these joint angles, radians.
    Targets([f64; 7]),
}

/// Everything Rapier holds, cloneable (the pipeline is kept apart).
#[derive(Clone)]
struct Sets {
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
}

/// Handles into [`Sets`], identical in every template (same insertion order).
#[derive(Debug, Clone)]
struct Layout {
    mount: RigidBodyHandle,
    links: Vec<RigidBodyHandle>,
    /// The robot's multibody: the arm and hand.
    robot: MultibodyIndex,
    /// Per DOF: its link id and generalized index in `robot`.
    link_ids: Vec<usize>,
    dof_index: Vec<usize>,
    table: ColliderHandle,
    torso: Option<ColliderHandle>,
    object_body: RigidBodyHandle,
    object_collider: ColliderHandle,
    /// Touch sensor of each collider, indexed by the collider handle's slot.
    touch_of_collider: Vec<u8>,
}

/// Raw contact readings of one moment.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactReadings {
    /// Real contact points (signed distance <= threshold) on each touch part, with anything
    /// outside the robot.
    pub counts: [u32; N_TOUCH],
    /// The points of `counts` with the table, per touch part (read by analysis only).
    pub table_counts: [u32; N_TOUCH],
    /// The points of `counts` with the object, per touch part (read by analysis only).
    pub object_counts: [u32; N_TOUCH],
    /// The object touches the hand (any touch part).
    pub object_hand: bool,
    /// The object touches the table.
    pub object_table: bool,
    /// Deepest penetration of any contact point seen (positive = overlap), m.
    pub max_penetration_m: f64,
}

/// One simulated experiment scene, reused across trials.
pub struct World {
    /// The robot description the world was built from.
    pub body: ArmHand,
    cfg: Config,
    muscle: HillMuscle,
    /// One scene per object spec, in the order first needed.
    templates: Vec<(ObjectSpec, Sets)>,
    sets: Sets,
    layout: Layout,
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
    gravity: Vector,
    /// The current trial's object: an index into `templates`.
    object: usize,
    hand_links: Vec<usize>,
    hand_targets: [Option<f64>; N_DOFS],
    /// Stiff fingers only: the rate-limited setpoint each hand joint's position servo holds.
    hand_setpoints: [f64; N_DOFS],
    /// Joint limits are handed to Rapier only near or beyond them (`gate_limit`); always on
    /// but in the unit test (`world/tests.rs`) that shows the gating changes no bit.
    gate_limits: bool,
    time_s: f64,
    /// The state stopped being finite, or (after a Rapier step) physical: a joint far
    /// beyond its range or the robot moving impossibly fast. Nothing is stepped until the
    /// next reset (Rapier panics on NaN joint coordinates). Checked once wherever the state
    /// changes: after each Rapier step and each overwrite of joints or object.
    diverged: bool,
}

/// A body-data point as a Rapier vector.
pub fn vec3(a: V3) -> Vector {
    Vector::new(a[0], a[1], a[2])
}

impl World {
    /// Builds the scene templates (one per object of the config's trials,
    /// [`SceneConfig::trial_object`](crate::config::SceneConfig::trial_object) of each of
    /// `trials.objects`) and prepares the first trial's world with the first object in the
    /// zero posture.
    pub fn new(cfg: &Config) -> Self {
        let body = ArmHand::new(cfg);
        let mut templates: Vec<(ObjectSpec, Sets)> = Vec::new();
        let mut layout = None;
        for &kind in &cfg.trials.objects {
            let spec = cfg.scene.trial_object(kind);
            if templates.iter().any(|(s, _)| *s == spec) {
                continue;
            }
            let (sets, lay) = build(cfg, &body, &spec);
            layout.get_or_insert(lay);
            templates.push((spec, sets));
        }
        let layout = layout.expect("a validated config has a trial object");
        let mut params = IntegrationParameters::default();
        params.dt = cfg.physics.control_dt_s / cfg.physics.steps_per_control as f64;
        // One solver iteration per step (Rapier's default is 4): the step is one solve.
        params.num_solver_iterations = 1;
        params.num_internal_pgs_iterations = cfg.physics.pgs_iterations;
        params.contact_softness = SpringCoefficients::new(
            cfg.physics.contact_natural_frequency,
            cfg.physics.contact_damping_ratio,
        );
        params.normalized_prediction_distance = cfg.physics.prediction_distance_m;
        params.contact_recycling = false;
        // No CCD (Rapier's default is one CCD substep): the speculative contacts stop a
        // dropped object on the table (world/tests/robot.rs).
        params.max_ccd_substeps = 0;
        params.friction_in_bias_pass = cfg.physics.friction_in_bias_pass;
        let hand_links = (0..N_DOFS).filter(|&i| body.links[i].in_hand).collect();
        let sets = templates[0].1.clone();
        Self {
            muscle: HillMuscle::new(&cfg.muscle),
            cfg: cfg.clone(),
            templates,
            sets,
            layout,
            pipeline: PhysicsPipeline::new(),
            params,
            gravity: Vector::new(0.0, 0.0, -cfg.physics.gravity_m_s2),
            object: 0,
            hand_links,
            hand_targets: [None; N_DOFS],
            hand_setpoints: [0.0; N_DOFS],
            gate_limits: true,
            time_s: 0.0,
            diverged: false,
            body,
        }
    }

    /// The config the world was built from.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// Resets the world to a fresh copy of `object`'s template (built now if no trial of the
    /// config has that object), with the arm at `arm_deg` (joints A..G, degrees), the hand
    /// open and everything at rest. Independent of anything simulated before: the result is
    /// bit-identical whatever ran first. `object` must be valid (as a validated config's
    /// objects are: sizes as its shape needs them).
    pub fn reset(&mut self, object: &ObjectSpec, arm_deg: &[f64; 7]) {
        self.object = match self.templates.iter().position(|(s, _)| s == object) {
            Some(i) => i,
            None => {
                // Same insertion order as every template: the layout's handles hold.
                let (sets, _) = build(&self.cfg, &self.body, object);
                self.templates.push((object.clone(), sets));
                self.templates.len() - 1
            }
        };
        let t = &self.templates[self.object].1;
        self.sets.islands.clone_from(&t.islands);
        self.sets.broad_phase.clone_from(&t.broad_phase);
        self.sets.narrow_phase.clone_from(&t.narrow_phase);
        self.sets.bodies.clone_from(&t.bodies);
        self.sets.colliders.clone_from(&t.colliders);
        self.sets.impulse_joints.clone_from(&t.impulse_joints);
        self.sets.multibody_joints.clone_from(&t.multibody_joints);
        self.sets.soft_bodies.clone_from(&t.soft_bodies);
        self.sets.ccd.clone_from(&t.ccd);
        self.pipeline = PhysicsPipeline::new();
        self.time_s = 0.0;
        self.diverged = false;
        let mut q = [0.0; N_DOFS];
        for (j, d) in arm_deg.iter().enumerate() {
            q[j] = d.to_radians();
        }
        self.set_joint_angles(&q);
        self.hand_targets = [None; N_DOFS];
        self.hand_setpoints = q;
    }

    /// Overwrites every joint angle (radians, DOF order) with zero velocity, and moves the
    /// link bodies there. For resets and scripted set-ups, not for use mid-trial.
    pub fn set_joint_angles(&mut self, q: &[f64; N_DOFS]) {
        let lay = &self.layout;
        let mb = self.sets.multibody_joints.get_multibody_mut(lay.robot).expect("robot");
        let mut disp = vec![0.0; mb.ndofs()];
        for (i, &qi) in q.iter().enumerate() {
            let cur = mb.link(lay.link_ids[i]).expect("link").joint.coords()[3];
            disp[lay.dof_index[i]] = qi - cur;
        }
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(&self.sets.bodies, false);
        mb.update_rigid_bodies(&mut self.sets.bodies, true);
        for &h in &lay.links {
            let rb = &mut self.sets.bodies[h];
            rb.set_linvel(Vector::ZERO, true);
            rb.set_angvel(Vector::ZERO, true);
        }
        self.check_finite();
    }

    /// Simulated time since the last reset, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The object of the current trial (before any reset: the config's first trial object).
    pub fn object(&self) -> &ObjectSpec {
        &self.templates[self.object].0
    }

    /// Joint angles (radians, DOF order) into `out`.
    pub fn joint_angles(&self, out: &mut [f64; N_DOFS]) {
        for i in 0..N_DOFS {
            let mb = self.multibody();
            out[i] = mb.link(self.layout.link_ids[i]).expect("link").joint.coords()[3];
        }
    }

    /// Joint speeds (rad/s, DOF order) into `out`.
    fn joint_velocities(&self, out: &mut [f64; N_DOFS]) {
        for i in 0..N_DOFS {
            out[i] = self.multibody().generalized_velocity()[self.layout.dof_index[i]];
        }
    }

    /// The robot's multibody (every DOF's).
    fn multibody(&self) -> &Multibody {
        self.sets.multibody_joints.get_multibody(self.layout.robot).expect("robot")
    }

    /// Mass-weighted centre of the hand's links (palm, thumb, fingers), world frame, m.
    pub fn hand_barycentre(&self) -> Vector {
        let mut m = 0.0;
        let mut c = Vector::ZERO;
        for &i in &self.hand_links {
            let rb = &self.sets.bodies[self.layout.links[i]];
            let mi = rb.mass();
            m += mi;
            c += rb.center_of_mass() * mi;
        }
        c / m
    }

    /// Velocity of the hand's barycentre (the mass-weighted mean of its links' centre-of-mass
    /// velocities), world frame, m/s.
    pub fn hand_barycentre_velocity(&self) -> Vector {
        let mut m = 0.0;
        let mut v = Vector::ZERO;
        for &i in &self.hand_links {
            let rb = &self.sets.bodies[self.layout.links[i]];
            let mi = rb.mass();
            m += mi;
            v += rb.linvel() * mi;
        }
        v / m
    }

    /// Velocity of the object's centre of mass, world frame, m/s.
    pub fn object_velocity(&self) -> Vector {
        self.sets.bodies[self.layout.object_body].linvel()
    }

    /// The object's centre of mass, world frame, m.
    pub fn object_position(&self) -> Vector {
        self.sets.bodies[self.layout.object_body].center_of_mass()
    }

    /// The object's pose (translation, rotation).
    pub fn object_pose(&self) -> Pose {
        *self.sets.bodies[self.layout.object_body].position()
    }

    /// The object's lowest point (its bounding box's bottom), m.
    pub fn object_bottom_z(&self) -> f64 {
        self.sets.colliders[self.layout.object_collider].compute_aabb().mins.z
    }

    /// Poses of the 27 link bodies, DOF order.
    pub fn link_poses(&self) -> impl Iterator<Item = Pose> + '_ {
        self.layout.links.iter().map(|&h| *self.sets.bodies[h].position())
    }

    /// Whether the simulation is still valid since the last reset: every body's position and
    /// velocity and every joint coordinate and speed finite, and after every Rapier step no
    /// joint more than [`JOINT_RANGE_TOLERANCE_RAD`] beyond its range, no joint faster than
    /// [`MAX_JOINT_SPEED_RAD_S`] and no robot link faster than [`MAX_LINK_SPEED_M_S`].
    pub fn is_valid(&self) -> bool {
        !self.diverged
    }

    /// Marks the world diverged if its state is no longer finite.
    fn check_finite(&mut self) {
        self.diverged = self.diverged || !self.state_is_finite();
    }

    /// Marks the world diverged if its state is not finite or not physical.
    fn check_physical(&mut self) {
        self.check_finite();
        if self.diverged {
            return;
        }
        let (mut q, mut qd) = ([0.0; N_DOFS], [0.0; N_DOFS]);
        self.joint_angles(&mut q);
        self.joint_velocities(&mut qd);
        let joints_ok = self.body.links.iter().enumerate().all(|(i, link)| {
            q[i] >= link.range[0] - JOINT_RANGE_TOLERANCE_RAD
                && q[i] <= link.range[1] + JOINT_RANGE_TOLERANCE_RAD
                && qd[i].abs() <= MAX_JOINT_SPEED_RAD_S
        });
        let links_ok = self
            .layout
            .links
            .iter()
            .all(|&h| self.sets.bodies[h].linvel().length() <= MAX_LINK_SPEED_M_S);
        self.diverged = !(joints_ok && links_ok);
    }

    fn state_is_finite(&self) -> bool {
        let mb = self.multibody();
        let joints = mb.generalized_velocity().iter().all(|v| v.is_finite())
            && mb.links().all(|l| l.joint.coords().iter().all(|c| c.is_finite()));
        joints
            && self.sets.bodies.iter().all(|(_, rb)| {
                let p = rb.translation();
                let lv = rb.linvel();
                let av = rb.angvel();
                p.is_finite() && lv.is_finite() && av.is_finite()
            })
    }
}

/// How far a joint may pass its range before the simulation counts as broken down, rad.
/// Rapier's limits are not speculative, so a joint overshoots by up to one step's motion:
/// a random genome's flailing arm flicked a 4 g finger 0.41 rad past its open limit at
/// 33 rad/s (tests/evaluation.rs); a step that blows up leaves the ranges by radians.
pub const JOINT_RANGE_TOLERANCE_RAD: f64 = 0.5;
/// The fastest joint speed a valid simulation shows, rad/s (see above: 33 rad/s happens; a
/// blown-up step reaches thousands).
pub const MAX_JOINT_SPEED_RAD_S: f64 = 100.0;
/// The fastest speed of a robot link in a valid simulation, m/s.
pub const MAX_LINK_SPEED_M_S: f64 = 20.0;
