//! The Rapier world: the robot as reduced-coordinate multibodies (the arm rooted at a fixed
//! shoulder mount; with `physics.articulation = "split"` each finger a multibody of its own
//! whose free root is held on the palm by a fixed impulse joint), the fixed table and torso,
//! and one free object; built once per object kind as a template, copied for every trial,
//! stepped one control period at a time.
//!
//! Every 2-DOF joint is two revolute joints with a massless spacer link between them: a
//! Rapier multibody joint with exactly two free rotations panics ("not yet implemented"),
//! and Rapier's own MJCF loader builds such joints the same way (the project's notes on
//! Rapier, kept outside this repository in `shared/RAPIER_NOTES.md`). Nothing sleeps, the robot
//! does not collide with itself (collision groups), joint limits are Rapier's.

use rapier::prelude::*;

use crate::body::{ArmHand, DofRole, Shape, TouchPart, N_DOFS, V3};
use crate::config::{ArmActuator, Articulation, Config, ObjectKind, ObjectSpec, ShapeKind};
use crate::hand;
use crate::muscle::HillMuscle;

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
    /// The robot's multibodies: the arm (with the palm) first, then one per finger when split.
    multibodies: Vec<MultibodyIndex>,
    /// Per DOF: its multibody (index into `multibodies`), link id and generalized index.
    mb_of: Vec<usize>,
    link_ids: Vec<usize>,
    dof_index: Vec<usize>,
    /// Per finger multibody (`multibodies[1..]`): its root body's offset from the palm body's
    /// origin, in the palm's frame.
    finger_root_offsets: Vec<Vector>,
    /// The DOF whose link is the palm.
    palm: usize,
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
    templates: Vec<(ObjectKind, Sets)>,
    sets: Sets,
    layout: Layout,
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
    gravity: Vector,
    object: ObjectKind,
    hand_links: Vec<usize>,
    hand_targets: [Option<f64>; N_DOFS],
    /// Stiff fingers only: the rate-limited setpoint each hand joint's position servo holds.
    hand_setpoints: [f64; N_DOFS],
    /// Joint limits are handed to Rapier only near or beyond them (`gate_limit`); off only
    /// in the test that shows the gating changes nothing.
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

fn ellipsoid_points(radii: V3, centre: Vector) -> Vec<Vector> {
    let (n_lat, n_lon) = (6, 10);
    let mut pts = Vec::with_capacity(n_lat * n_lon + 2);
    pts.push(centre + Vector::new(0.0, 0.0, radii[2]));
    pts.push(centre - Vector::new(0.0, 0.0, radii[2]));
    for i in 1..=n_lat {
        let th = std::f64::consts::PI * i as f64 / (n_lat + 1) as f64;
        for j in 0..n_lon {
            let ph = 2.0 * std::f64::consts::PI * j as f64 / n_lon as f64;
            pts.push(
                centre
                    + Vector::new(
                        radii[0] * th.sin() * ph.cos(),
                        radii[1] * th.sin() * ph.sin(),
                        radii[2] * th.cos(),
                    ),
            );
        }
    }
    pts
}

/// Collider for `shape`, positioned relative to a body whose origin is `origin` (zero posture,
/// identity orientation), with mass `mass`.
fn collider_for(shape: &Shape, origin: V3, mass: f64, friction: f64) -> ColliderBuilder {
    let o = vec3(origin);
    let b = match shape {
        Shape::Ball { centre, radius } => {
            ColliderBuilder::ball(*radius).translation(vec3(*centre) - o)
        }
        Shape::Capsule { a, b, radius } => {
            ColliderBuilder::capsule_from_endpoints(vec3(*a) - o, vec3(*b) - o, *radius)
        }
        Shape::Cuboid { centre, half, rot_y } => ColliderBuilder::cuboid(half[0], half[1], half[2])
            .position(Pose::from_parts(vec3(*centre) - o, Rotation::from_rotation_y(*rot_y))),
        Shape::Ellipsoid { centre, radii } => {
            ColliderBuilder::convex_hull(&ellipsoid_points(*radii, vec3(*centre) - o))
                .expect("an ellipsoid's points span a volume")
        }
    };
    // Mass properties computed once here: with `.mass(m)` Rapier integrates the shape again
    // (a triangle mesh for the hulls) whenever a copied template's bodies are first stepped.
    let props = b.clone().mass(mass).build().mass_properties();
    b.mass_properties(props).friction(friction)
}

impl World {
    /// Builds the scene templates (one per object kind) and prepares the first trial's world
    /// with the first object in the zero posture.
    pub fn new(cfg: &Config) -> Self {
        let body = ArmHand::new(cfg);
        let mut templates = Vec::new();
        let mut layout = None;
        for kind in [ObjectKind::Sphere, ObjectKind::Cylinder] {
            let (sets, lay) = build(cfg, &body, kind);
            layout.get_or_insert(lay);
            templates.push((kind, sets));
        }
        let layout = layout.expect("two templates were built");
        let mut params = IntegrationParameters::default();
        params.dt = cfg.physics.control_dt_s / cfg.physics.steps_per_control as f64;
        params.num_solver_iterations = cfg.physics.substeps;
        params.num_internal_pgs_iterations = cfg.physics.pgs_iterations;
        params.contact_softness = SpringCoefficients::new(
            cfg.physics.contact_natural_frequency,
            cfg.physics.contact_damping_ratio,
        );
        params.normalized_prediction_distance = cfg.physics.prediction_distance_m;
        params.contact_recycling = false;
        params.max_ccd_substeps = usize::from(cfg.physics.ccd);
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
            object: ObjectKind::Sphere,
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

    /// Resets the world to a fresh copy of `object`'s template, with the arm at `arm_deg`
    /// (joints A..G, degrees), the hand open and everything at rest. Independent of anything
    /// simulated before: the result is bit-identical whatever ran first.
    pub fn reset(&mut self, object: ObjectKind, arm_deg: &[f64; 7]) {
        let t = &self.templates.iter().find(|(k, _)| *k == object).expect("both kinds").1;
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
        self.object = object;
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
        // The arm first: the finger multibodies' roots are then put where the palm now is.
        for (m, &index) in lay.multibodies.iter().enumerate() {
            let palm_pose = *self.sets.bodies[lay.links[lay.palm]].position();
            let mb = self.sets.multibody_joints.get_multibody_mut(index).expect("robot");
            let mut disp = vec![0.0; mb.ndofs()];
            if m > 0 {
                // The free root's generalized displacement: translation, then the rotation
                // as a scaled axis applied on the left (Rapier's free-joint integration).
                let target = palm_pose * Pose::from_translation(lay.finger_root_offsets[m - 1]);
                let current = *mb.link(0).expect("root").local_to_world();
                let dt = target.translation - current.translation;
                let dr = (target.rotation * current.rotation.inverse()).to_scaled_axis();
                disp[..6].copy_from_slice(&[dt.x, dt.y, dt.z, dr.x, dr.y, dr.z]);
            }
            for (i, &qi) in q.iter().enumerate() {
                if lay.mb_of[i] != m {
                    continue;
                }
                let id = lay.link_ids[i];
                let cur = mb.link(id).expect("link").joint.coords()[3];
                disp[lay.dof_index[i]] = qi - cur;
            }
            mb.apply_displacements(&disp);
            mb.generalized_velocity_mut().fill(0.0);
            mb.forward_kinematics(&self.sets.bodies, false);
            mb.update_rigid_bodies(&mut self.sets.bodies, true);
        }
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

    /// The object of the current trial.
    pub fn object_kind(&self) -> ObjectKind {
        self.object
    }

    /// Joint angles (radians, DOF order) into `out`.
    pub fn joint_angles(&self, out: &mut [f64; N_DOFS]) {
        for i in 0..N_DOFS {
            let mb = self.multibody_of(i);
            out[i] = mb.link(self.layout.link_ids[i]).expect("link").joint.coords()[3];
        }
    }

    /// Joint speeds (rad/s, DOF order) into `out`.
    pub fn joint_velocities(&self, out: &mut [f64; N_DOFS]) {
        for i in 0..N_DOFS {
            out[i] = self.multibody_of(i).generalized_velocity()[self.layout.dof_index[i]];
        }
    }

    /// The multibody holding DOF `i`.
    fn multibody_of(&self, i: usize) -> &Multibody {
        let index = self.layout.multibodies[self.layout.mb_of[i]];
        self.sets.multibody_joints.get_multibody(index).expect("robot")
    }

    /// Whether joint limits are handed to Rapier only near or beyond them (the default) or
    /// always. The two give bit-identical motion (the test of that turns gating off).
    pub fn set_limit_gating(&mut self, on: bool) {
        self.gate_limits = on;
    }

    /// How many of the 27 joints had their limit handed to Rapier for the last step.
    pub fn limits_in_solver(&self) -> usize {
        (0..N_DOFS)
            .filter(|&i| {
                let link = self.multibody_of(i).link(self.layout.link_ids[i]).expect("link");
                link.joint.data.limit_axes.contains(JointAxesMask::ANG_X)
            })
            .count()
    }

    /// Largest distance between a finger multibody's root and its place on the palm, m: how
    /// far the fixed impulse joints holding the fingers on the palm give (0 when the robot is
    /// one multibody).
    pub fn finger_mount_error_m(&self) -> f64 {
        let lay = &self.layout;
        let palm_pose = *self.sets.bodies[lay.links[lay.palm]].position();
        let mut worst: f64 = 0.0;
        for (m, &index) in lay.multibodies.iter().enumerate().skip(1) {
            let mb = self.sets.multibody_joints.get_multibody(index).expect("finger");
            let root = mb.link(0).expect("root").local_to_world().translation;
            let target = palm_pose * lay.finger_root_offsets[m - 1];
            worst = worst.max((root - target).length());
        }
        worst
    }

    /// Largest rotation of a finger multibody's root relative to the palm, rad: how far the
    /// fixed impulse joints let a finger twist on the palm (0 when the robot is one
    /// multibody). Under a sustained grasp this grows to 5-20 degrees (docs/accuracy.md).
    pub fn finger_mount_twist_rad(&self) -> f64 {
        let lay = &self.layout;
        let palm = self.sets.bodies[lay.links[lay.palm]].rotation();
        let mut worst: f64 = 0.0;
        for &index in lay.multibodies.iter().skip(1) {
            let mb = self.sets.multibody_joints.get_multibody(index).expect("finger");
            let root = mb.link(0).expect("root").local_to_world().rotation;
            worst = worst.max((palm.inverse() * root).to_scaled_axis().length());
        }
        worst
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

    /// Places the object's centre at `p` (orientation kept) at rest: for tests and analysis
    /// (the evaluation protocol always starts it at `scene.object_xy_m` on the table).
    pub fn set_object_position(&mut self, p: Vector) {
        let rb = &mut self.sets.bodies[self.layout.object_body];
        let rot = rb.position().rotation;
        rb.set_position(Pose::from_parts(p, rot), true);
        rb.set_linvel(Vector::ZERO, true);
        rb.set_angvel(Vector::ZERO, true);
        self.check_finite();
    }

    /// The object's lowest point (its bounding box's bottom), m.
    pub fn object_bottom_z(&self) -> f64 {
        self.sets.colliders[self.layout.object_collider].compute_aabb().mins.z
    }

    /// Poses of the 27 link bodies, DOF order.
    pub fn link_poses(&self) -> impl Iterator<Item = Pose> + '_ {
        self.layout.links.iter().map(|&h| *self.sets.bodies[h].position())
    }

    /// The torque (N·m) that the last step's contacts between the robot and the world outside
    /// it exert about each joint's axis, DOF order: for joint `i`, the contacts on its link
    /// and every link beyond it, from the impulses Rapier's solver applied (normal and
    /// friction, world frame) divided by the step. A finger pressing against a fixed obstacle
    /// with its servo's cap reads minus that cap on each stalled joint.
    pub fn contact_joint_torques(&self) -> [f64; N_DOFS] {
        let lay = &self.layout;
        let mut tau = [0.0; N_DOFS];
        let np = &self.sets.narrow_phase;
        for (j, &h) in lay.links.iter().enumerate() {
            for &c in self.sets.bodies[h].colliders() {
                for pair in np.contact_pairs_with(c) {
                    let first = pair.collider1 == c;
                    let other = if first { pair.collider2 } else { pair.collider1 };
                    let slot = other.0.into_raw_parts().0 as usize;
                    if lay.touch_of_collider.get(slot).is_some_and(|&t| t != NOT_ROBOT) {
                        continue;
                    }
                    let pose = self.sets.colliders[c].position();
                    for m in pair.manifolds() {
                        // The impulse Rapier applies to collider 1: `impulse` against the normal
                        // (which points from collider 1 to 2) and the friction, world frame.
                        let sign = if first { 1.0 } else { -1.0 };
                        for p in &m.points {
                            let on_first =
                                p.data.warmstart_tangent_world - m.data.normal * p.data.impulse;
                            if on_first == Vector::ZERO {
                                continue;
                            }
                            let at = *pose * if first { p.local_p1 } else { p.local_p2 };
                            let f = on_first * (sign / self.params.dt);
                            let mut k = Some(j);
                            while let Some(i) = k {
                                let joint = self.sets.bodies[lay.links[i]].position();
                                let axis = joint.rotation * vec3(self.body.links[i].axis);
                                tau[i] += (at - joint.translation).cross(f).dot(axis);
                                k = self.body.links[i].parent;
                            }
                        }
                    }
                }
            }
        }
        tau
    }

    /// The velocity change (rad/s per DOF) that one step of generalised `forces` (N·m per DOF)
    /// gives from rest through the robot's last implicit mass matrix, `M + dt D + dt^2 K`
    /// (mass, damping and spring stiffness, as Rapier assembled it for the last step), with no
    /// constraint: the response the world's own dynamics must match when the forces are the
    /// model's. Only for `physics.articulation = "one"` and `physics.substeps = 1`, where a
    /// step is one solve with that matrix (`None` otherwise).
    pub fn free_response(&self, forces: &[f64; N_DOFS]) -> Option<[f64; N_DOFS]> {
        let lay = &self.layout;
        if lay.multibodies.len() != 1 || self.params.num_solver_iterations != 1 {
            return None;
        }
        let mb = self.multibody_of(0);
        let mut f = rapier::na::DVector::<f64>::zeros(mb.ndofs());
        for i in 0..N_DOFS {
            f[lay.dof_index[i]] = forces[i] * self.params.dt;
        }
        let dv = mb.inv_augmented_mass().solve(&f)?;
        let mut out = [0.0; N_DOFS];
        for i in 0..N_DOFS {
            out[i] = dv[lay.dof_index[i]];
        }
        Some(out)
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
        let joints = self.layout.multibodies.iter().all(|&index| {
            let mb = self.sets.multibody_joints.get_multibody(index).expect("robot");
            mb.generalized_velocity().iter().all(|v| v.is_finite())
                && mb.links().all(|l| l.joint.coords().iter().all(|c| c.is_finite()))
        });
        joints
            && self.sets.bodies.iter().all(|(_, rb)| {
                let p = rb.translation();
                let lv = rb.linvel();
                let av = rb.angvel();
                p.is_finite() && lv.is_finite() && av.is_finite()
            })
    }

    /// Counts real contacts of the robot with the world outside it (table, torso, object) and
    /// the object's contacts: only manifold points within `physics.contact_distance_m`,
    /// never Rapier's speculative ones. Scans only the pairs of the few external colliders.
    pub fn contacts(&self) -> ContactReadings {
        let mut r = ContactReadings::default();
        let thr = self.cfg.physics.contact_distance_m;
        let lay = &self.layout;
        let np = &self.sets.narrow_phase;
        let touch = |c: ColliderHandle| {
            let slot = c.0.into_raw_parts().0 as usize;
            lay.touch_of_collider.get(slot).copied().unwrap_or(NOT_ROBOT)
        };
        let externals = [Some(lay.table), lay.torso, Some(lay.object_collider)];
        for (k, ext) in externals.iter().enumerate() {
            let Some(ext) = *ext else { continue };
            for pair in np.contact_pairs_with(ext) {
                let other = if pair.collider1 == ext { pair.collider2 } else { pair.collider1 };
                let mut n = 0u32;
                for m in pair.manifolds() {
                    for p in &m.points {
                        if p.dist <= thr {
                            n += 1;
                            r.max_penetration_m = r.max_penetration_m.max(-p.dist);
                        }
                    }
                }
                if n == 0 {
                    continue;
                }
                let g = touch(other);
                if g != NOT_ROBOT {
                    r.counts[g as usize] += n;
                    if k == 2 {
                        r.object_hand = true;
                    }
                } else if k == 0 && other == lay.object_collider {
                    r.object_table = true;
                }
            }
        }
        r
    }

    /// Advances one control period: the hand servos move towards the coupled targets of
    /// `theta` = (fingers, thumb) radians, the arm follows `arm`; muscle torques are
    /// recomputed before each of the `physics.steps_per_control` Rapier steps.
    pub fn step_control(&mut self, arm: &ArmCommand, theta: [f64; 2]) {
        let mut q = [0.0; N_DOFS];
        hand::joint_targets(&self.body, &self.cfg.hand, theta[0], theta[1], &mut self.hand_targets);
        for _ in 0..self.cfg.physics.steps_per_control {
            if self.diverged {
                return;
            }
            self.joint_angles(&mut q);
            self.apply_actuators(arm, &q);
            self.pipeline.step(
                self.gravity,
                &self.params,
                &mut self.sets.islands,
                &mut self.sets.broad_phase,
                &mut self.sets.narrow_phase,
                &mut self.sets.bodies,
                &mut self.sets.colliders,
                &mut self.sets.impulse_joints,
                &mut self.sets.multibody_joints,
                &mut self.sets.soft_bodies,
                &mut self.sets.ccd,
                &(),
                &(),
            );
            self.time_s += self.params.dt;
            self.check_physical();
        }
    }

    /// Net muscle torque of arm joint `j` (N·m) for activations `act` at the given state.
    pub fn muscle_torque(&self, j: usize, act: &[f64; 14], q: f64, qd: f64) -> f64 {
        let r = self.body.links[j].range;
        // Muscle lengths exist only over the joint's range (SPEC.md section 3); beyond it
        // the joint limit acts, not an exponentially growing passive force.
        self.muscle.pair_torque(
            act[2 * j],
            act[2 * j + 1],
            self.cfg.muscle.t_max[j],
            q.clamp(r[0], r[1]),
            qd,
            r[0],
            r[1],
            self.cfg.arm.torque_scale_nm[j],
        )
    }

    /// The static torque of joint `j`'s muscle pair at angle `q` (N·m), its stiffness
    /// `-d tau / dq` and its damping `-d tau / d qdot` (N·m/rad, N·m·s/rad).
    fn muscle_linearisation(&self, j: usize, act: &[f64; 14], q: f64) -> (f64, f64, f64) {
        let r = self.body.links[j].range;
        let h = 1e-6 * (r[1] - r[0]);
        let tau0 = self.muscle_torque(j, act, q, 0.0);
        let k = -(self.muscle_torque(j, act, q + h, 0.0) - self.muscle_torque(j, act, q - h, 0.0))
            / (2.0 * h);
        // T_V = b dx/dt on both muscles, dx/dq = +-(L_max - L_min) / range.
        let dxdq = (self.cfg.muscle.max_length - self.cfg.muscle.min_length) / (r[1] - r[0]);
        let c = 2.0 * self.cfg.muscle.viscosity * dxdq * dxdq * self.cfg.arm.torque_scale_nm[j];
        (tau0, k, c)
    }

    /// The drive of arm joint `j` for one Rapier step: an implicit spring `(rest, stiffness)`,
    /// an extra implicit damping (N·m·s/rad) and an explicit torque (N·m).
    fn arm_drive(&self, arm: &ArmCommand, j: usize, q: f64) -> ArmDrive {
        let pd = |target: f64| ArmDrive {
            rest: target,
            stiffness: self.cfg.arm.pd_stiffness_nm_rad[j],
            damping: self.cfg.arm.pd_damping_nms[j],
            torque: 0.0,
        };
        match (arm, self.cfg.arm.actuator) {
            (ArmCommand::Muscles(act), ArmActuator::Muscle) => {
                // eq. 1 through the antagonist pair, integrated implicitly: the pair's torque
                // is linearised at the current state, tau ~ tau0 - K (q' - q) - C q', which is
                // exactly a joint spring (stiffness K, rest q + tau0 / K) and a damper C.
                // Rapier integrates both implicitly in the multibody's generalised forces.
                // An explicit torque is unstable here: the forearm twist (E) moves only
                // ~3e-5 kg m^2 of inertia against ~0.07 N m/rad, and co-contracted wrists
                // diverged within 0.1 s. Where the pair's stiffness is not positive the static
                // torque stays explicit.
                let (tau0, k, c) = self.muscle_linearisation(j, act, q);
                if k > 0.0 {
                    ArmDrive { rest: q + tau0 / k, stiffness: k, damping: c, torque: 0.0 }
                } else {
                    ArmDrive { rest: q, stiffness: 0.0, damping: c, torque: tau0 }
                }
            }
            (ArmCommand::Muscles(act), ArmActuator::Pd) => {
                let r = self.body.links[j].range;
                pd(self.muscle.equilibrium_angle(
                    act[2 * j],
                    act[2 * j + 1],
                    self.cfg.muscle.t_max[j],
                    r[0],
                    r[1],
                ))
            }
            (ArmCommand::Targets(tg), _) => pd(tg[j]),
        }
    }

    /// Sets every joint's drive for the next Rapier step. Every actuator is an implicit
    /// per-DoF spring and damper of the multibody (no motor constraint rows): its torque is
    /// exactly the model's, whatever the PGS iterations.
    fn apply_actuators(&mut self, arm: &ArmCommand, q: &[f64; N_DOFS]) {
        for &h in &self.layout.links {
            self.sets.bodies[h].reset_torques(false);
        }
        let dt = self.params.dt;
        let mut drives = [ArmDrive::default(); N_DOFS];
        for j in 0..7 {
            drives[j] = self.arm_drive(arm, j, q[j]);
            drives[j].damping += self.cfg.arm.joint_damping_nms[j];
        }
        let (k_hand, c_hand) = hand::servo_gains(&self.cfg.hand);
        for i in 7..N_DOFS {
            let Some(target) = self.hand_targets[i] else { continue };
            let role = self.body.links[i].role;
            let rest = &mut self.hand_setpoints[i];
            *rest = hand::servo_rest(&self.cfg.hand, role, target, *rest, q[i], dt);
            drives[i] = ArmDrive { rest: *rest, stiffness: k_hand, damping: c_hand, torque: 0.0 };
        }
        let lay = &self.layout;
        // Explicit torques as equal and opposite torques about the joint's world axis on the
        // child and parent links; Rapier maps them onto the joint (J^T).
        for (j, d) in drives.iter().enumerate() {
            if d.torque == 0.0 {
                continue;
            }
            let link = &self.body.links[j];
            let child = lay.links[j];
            let parent = link.parent.map(|p| lay.links[p]).unwrap_or(lay.mount);
            let axis = self.sets.bodies[child].rotation() * vec3(link.axis);
            self.sets.bodies[child].add_torque(axis * d.torque, false);
            self.sets.bodies[parent].add_torque(-axis * d.torque, false);
        }
        // A joint's limit is handed to Rapier only near or beyond it (see `gate_limit`).
        let guard = if self.gate_limits {
            LIMIT_GUARD_RAD + self.cfg.hand.max_velocity_rad_s * dt
        } else {
            f64::INFINITY
        };
        for (i, d) in drives.iter().enumerate() {
            let index = lay.multibodies[lay.mb_of[i]];
            let mb = self.sets.multibody_joints.get_multibody_mut(index).expect("robot");
            mb.damping_mut()[lay.dof_index[i]] = d.damping;
            let link = mb.link_mut(lay.link_ids[i]).expect("link");
            gate_limit(&mut link.joint.data, self.body.links[i].range, q[i], guard);
            link.joint.set_spring(ANG_X, d.stiffness, d.rest);
        }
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

/// Index of a revolute joint's free axis (`JointAxis::AngX`) in Rapier's 6-DoF spatial layout.
const ANG_X: usize = 3;

/// How one joint is driven during one Rapier step (see [`World::apply_actuators`]).
#[derive(Debug, Clone, Copy, Default)]
struct ArmDrive {
    /// Rest angle of the implicit spring, rad.
    rest: f64,
    /// Spring stiffness, N·m/rad (0: no spring).
    stiffness: f64,
    /// Total implicit damping of the DoF, N·m·s/rad.
    damping: f64,
    /// Explicit torque, N·m.
    torque: f64,
}

/// Distance from a joint limit (rad) inside which Rapier is given the limit, on top of the
/// most a finger servo's rest point moves in one step: a margin, since the limit row does
/// nothing inside the range.
const LIMIT_GUARD_RAD: f64 = 0.02;

/// Hands joint `data` its limit `range` only when the angle `q` is within `guard` of it or
/// beyond. Exact, not an approximation: Rapier's limit constraint is built from the angle at
/// the start of the step and has zero impulse bounds while the angle is inside the range, and
/// no joint has a motor (which would read the limits). Far from both limits the constraint
/// changes nothing, yet it costs a solve with the multibody's mass matrix and a row in every
/// PGS iteration for each of the 27 joints.
/// An infinite `guard` always hands the limit over.
fn gate_limit(data: &mut GenericJoint, range: [f64; 2], q: f64, guard: f64) {
    if q > range[0] + guard && q < range[1] - guard {
        data.limit_axes.remove(JointAxesMask::ANG_X);
    } else {
        data.limit_axes.insert(JointAxesMask::ANG_X);
    }
}

/// The paper's sphere or cylinder as an object spec.
fn paper_object(cfg: &Config, kind: ObjectKind) -> ObjectSpec {
    let s = &cfg.scene;
    let (name, shape, size_m) = match kind {
        ObjectKind::Sphere => ("sphere", ShapeKind::Sphere, vec![s.sphere_radius_m]),
        ObjectKind::Cylinder => {
            ("cylinder", ShapeKind::Cylinder, vec![s.cylinder_radius_m, s.cylinder_height_m])
        }
    };
    ObjectSpec { name: name.into(), shape, size_m }
}

/// An object's collider (no mass yet), the height of its centre above the table, its start
/// orientation and its volume.
fn object_collider(spec: &ObjectSpec) -> (ColliderBuilder, f64, Rotation, f64) {
    let z = &spec.size_m;
    let upright = Rotation::IDENTITY;
    // Rapier's cylinders and capsules lie along y.
    let y_to_z = Rotation::from_rotation_x(std::f64::consts::FRAC_PI_2);
    let shape = match spec.shape {
        ShapeKind::Sphere => ColliderBuilder::ball(z[0]),
        ShapeKind::Cylinder => {
            let border = 0.002f64.min(z[0] * 0.25);
            ColliderBuilder::round_cylinder(z[1] / 2.0 - border, z[0] - border, border)
        }
        ShapeKind::Box => ColliderBuilder::cuboid(z[0] / 2.0, z[1] / 2.0, z[2] / 2.0),
        ShapeKind::Capsule => ColliderBuilder::capsule_y(z[1] / 2.0 - z[0], z[0]),
        ShapeKind::Ellipsoid => {
            ColliderBuilder::convex_hull(&ellipsoid_points([z[0], z[1], z[2]], Vector::ZERO))
                .expect("an ellipsoid's points span a volume")
        }
    };
    let rot = if spec.shape == ShapeKind::Cylinder { y_to_z } else { upright };
    (shape, spec.rest_half_height(), rot, spec.volume())
}

fn build(cfg: &Config, body: &ArmHand, object: ObjectKind) -> (Sets, Layout) {
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let mut mbs = MultibodyJointSet::new();
    let friction = cfg.physics.robot_friction;

    let mount = bodies.insert(RigidBodyBuilder::fixed().can_sleep(false));
    // The robot never collides with itself: with the fingers in multibodies of their own,
    // Multibody::set_self_contacts_enabled no longer covers finger-palm and thumb-finger pairs.
    let robot_groups =
        InteractionGroups::new(Group::GROUP_1, !Group::GROUP_1, InteractionTestMode::And);
    let mut links = Vec::with_capacity(N_DOFS);
    let mut touch_of_collider = Vec::new();
    let set_touch = |h: ColliderHandle, t: u8, tc: &mut Vec<u8>| {
        let slot = h.0.into_raw_parts().0 as usize;
        if tc.len() <= slot {
            tc.resize(slot + 1, NOT_ROBOT);
        }
        tc[slot] = t;
    };
    for link in &body.links {
        let rb = bodies
            .insert(RigidBodyBuilder::dynamic().translation(vec3(link.anchor)).can_sleep(false));
        let volume: f64 = link.shapes.iter().map(Shape::volume).sum();
        for s in &link.shapes {
            let mass = link.mass_kg * s.volume() / volume;
            let h = colliders.insert_with_parent(
                collider_for(s, link.anchor, mass, friction).collision_groups(robot_groups),
                rb,
                &mut bodies,
            );
            let t = match link.touch {
                TouchPart::Sensor(k) => k as u8,
                TouchPart::Arm => NOT_ROBOT - 1,
            };
            set_touch(h, t, &mut touch_of_collider);
        }
        links.push(rb);
    }
    // Arm colliders are robot parts but feed no sensor: drop them from the map (the touch
    // scan only needs hand parts; arm-table contacts are not "hand" contacts).
    for t in touch_of_collider.iter_mut() {
        if *t == NOT_ROBOT - 1 {
            *t = NOT_ROBOT;
        }
    }

    let palm = body.dof(DofRole::Arm(6));
    let split = cfg.physics.articulation == Articulation::Split;
    let mut impulse_joints = ImpulseJointSet::new();
    let mut finger_roots = Vec::new();
    let mut finger_root_offsets = Vec::new();
    for (i, link) in body.links.iter().enumerate() {
        let mut parent_anchor = link.parent.map(|p| body.links[p].anchor).unwrap_or([0.0; 3]);
        let mut parent = link.parent.map(|p| links[p]).unwrap_or(mount);
        if split && link.parent == Some(palm) {
            // A finger's own multibody: a massless, collider-less root at the finger's first
            // joint, free in Rapier's eyes (its 6 DOFs carry the finger's whole inertia) and
            // held on the palm by a fixed impulse joint.
            let root = bodies.insert(
                RigidBodyBuilder::dynamic().translation(vec3(link.anchor)).can_sleep(false),
            );
            let offset = vec3(link.anchor) - vec3(parent_anchor);
            impulse_joints.insert(
                parent,
                root,
                FixedJointBuilder::new().local_anchor1(offset).local_anchor2(Vector::ZERO),
                true,
            );
            finger_roots.push(root);
            finger_root_offsets.push(offset);
            parent = root;
            parent_anchor = link.anchor;
        }
        let axis = vec3(link.axis).normalize();
        let joint = RevoluteJointBuilder::new(axis)
            .local_anchor1(vec3(link.anchor) - vec3(parent_anchor))
            .local_anchor2(Vector::ZERO)
            .limits(link.range)
            .build();
        // No motor (a builder's default): every actuator is an implicit spring and damper
        // (`apply_actuators`).
        mbs.insert(parent, links[i], joint, true).expect("a tree joint is accepted");
    }

    let multibodies: Vec<MultibodyIndex> = std::iter::once(links[0])
        .chain(finger_roots.iter().copied())
        .map(|h| mbs.rigid_body_link(h).expect("robot link").multibody)
        .collect();
    let mb_of: Vec<usize> = links
        .iter()
        .map(|&h| {
            let m = mbs.rigid_body_link(h).expect("robot link").multibody;
            multibodies.iter().position(|&x| x == m).expect("a robot multibody")
        })
        .collect();
    let link_ids: Vec<usize> =
        links.iter().map(|&h| mbs.rigid_body_link(h).expect("robot link").id).collect();
    for &index in &multibodies {
        let mb = mbs.get_multibody_mut(index).expect("robot");
        mb.set_self_contacts_enabled(false);
        // Resolves the root (fixed mount, or a finger's free root) and so the DOF indices.
        mb.forward_kinematics(&bodies, true);
    }
    let dof_index: Vec<usize> = (0..N_DOFS)
        .map(|i| {
            let mb = mbs.get_multibody(multibodies[mb_of[i]]).expect("robot");
            mb.link(link_ids[i]).expect("link").assembly_id()
        })
        .collect();
    for (m, &index) in multibodies.iter().enumerate() {
        let mb = mbs.get_multibody_mut(index).expect("robot");
        let damping = mb.damping_mut();
        // A finger root's free DOFs must be undamped: damping there is a drag on the finger
        // through space, not a joint property. Rapier gives them its default 0.1 N·m·s/rad per
        // angular DOF, which lagged the wrist by 1 degree RMS in a scripted reach.
        if m > 0 {
            damping.as_mut_slice()[..6].fill(0.0);
        }
        for (i, link) in body.links.iter().enumerate() {
            if mb_of[i] != m {
                continue;
            }
            damping[dof_index[i]] = match link.role {
                DofRole::Arm(j) => cfg.arm.joint_damping_nms[j],
                _ => hand::servo_gains(&cfg.hand).1,
            };
        }
    }

    // Table: a fixed slab whose top is at table_top_z_m.
    let s = &cfg.scene;
    let thick = TABLE_HALF_THICKNESS_M;
    let table_body = bodies.insert(RigidBodyBuilder::fixed().translation(Vector::new(
        s.table_centre_xy_m[0],
        s.table_centre_xy_m[1],
        s.table_top_z_m - thick,
    )));
    let table = colliders.insert_with_parent(
        ColliderBuilder::cuboid(s.table_half_extents_m[0], s.table_half_extents_m[1], thick)
            .friction(s.table_friction),
        table_body,
        &mut bodies,
    );
    let torso = if s.torso {
        let tb =
            bodies.insert(RigidBodyBuilder::fixed().translation(Vector::new(-0.06, 0.22, -0.2)));
        Some(colliders.insert_with_parent(
            ColliderBuilder::cuboid(0.08, 0.14, 0.28).friction(0.5),
            tb,
            &mut bodies,
        ))
    } else {
        None
    };

    let (shape, half_h, rot, volume) = match &s.test_object {
        Some(spec) => object_collider(spec),
        None => object_collider(&paper_object(cfg, object)),
    };
    let object_body = bodies.insert(
        RigidBodyBuilder::dynamic()
            .pose(Pose::from_parts(
                Vector::new(s.object_xy_m[0], s.object_xy_m[1], s.table_top_z_m + half_h),
                rot,
            ))
            .can_sleep(false),
    );
    let object_collider = colliders.insert_with_parent(
        shape.mass(volume * s.object_density_kg_m3).friction(s.object_friction),
        object_body,
        &mut bodies,
    );

    let sets = Sets {
        islands: IslandManager::new(),
        broad_phase: BroadPhaseBvh::new(),
        narrow_phase: NarrowPhase::new(),
        bodies,
        colliders,
        impulse_joints,
        multibody_joints: mbs,
        soft_bodies: SoftBodySet::new(),
        ccd: CCDSolver::new(),
    };
    let layout = Layout {
        mount,
        links,
        multibodies,
        mb_of,
        link_ids,
        dof_index,
        finger_root_offsets,
        palm,
        table,
        torso,
        object_body,
        object_collider,
        touch_of_collider,
    };
    (sets, layout)
}
