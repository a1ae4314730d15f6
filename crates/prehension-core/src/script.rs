//! A scripted reach-grasp-lift controller: the proof that the body can lift each object
//! (if no script can, the fitness's grasp term is unreachable), and the reference motion of
//! the benchmarks and the accuracy study.
//!
//! The arm follows joint targets (Rapier's implicit PD motors) on smooth minimum-jerk
//! paths between key postures solved by inverse kinematics on the world's own forward
//! kinematics; the hand closes through the same compliant servo the network uses.

use rapier::na::{DMatrix, DVector};
use rapier::prelude::*;

use crate::body::N_DOFS;
use crate::config::ObjectKind;
use crate::world::{ArmCommand, World};

/// Where the hand should be, as a point in the palm's frame placed at a world point, with
/// the palm normal and the finger direction given in world coordinates.
#[derive(Debug, Clone, Copy)]
pub struct HandGoal {
    /// World position of the grasp point (in front of the palm centre).
    pub point: Vector,
    /// Desired world direction of the palm normal (the palmar side).
    pub normal: Vector,
    /// Desired world direction of the fingers (open hand).
    pub fingers: Vector,
}

/// Grasp point in the palm link's frame (its origin is the wrist joint): the centre of an
/// object held against the palm.
pub fn grasp_point_local(offset_from_palm_m: f64) -> Vector {
    Vector::new(0.0, 0.006 + offset_from_palm_m, -0.0145 - 0.021)
}

const PALM_LINK: usize = 6;

/// Damped-least-squares inverse kinematics of the 7 arm joints for `goal`, starting from
/// `q0` (radians, joints A..G), using the world's forward kinematics with the hand open.
/// Returns the joint angles and the remaining position error, m.
pub fn solve_ik(
    world: &mut World,
    goal: &HandGoal,
    local: Vector,
    q0: &[f64; 7],
) -> ([f64; 7], f64) {
    let ranges: Vec<[f64; 2]> = world.body.links[..7].iter().map(|l| l.range).collect();
    let mut q = *q0;
    let err = |world: &mut World, q: &[f64; 7]| -> [f64; 9] {
        let mut full = [0.0; N_DOFS];
        full[..7].copy_from_slice(q);
        world.set_joint_angles(&full);
        let pose = world.link_poses().nth(PALM_LINK).expect("palm");
        let p = pose * local;
        let n = pose.rotation * Vector::Y;
        let f = pose.rotation * -Vector::Z;
        let w = 0.05; // 5 cm of position error weighs like 1 rad of orientation error
        let e = [goal.point - p, (goal.normal - n) * w, (goal.fingers - f) * w];
        [e[0].x, e[0].y, e[0].z, e[1].x, e[1].y, e[1].z, e[2].x, e[2].y, e[2].z]
    };
    for _ in 0..200 {
        let e0 = err(world, &q);
        let mut j = DMatrix::<f64>::zeros(9, 7);
        let h = 1e-6;
        for k in 0..7 {
            let mut qk = q;
            qk[k] += h;
            let ek = err(world, &qk);
            for r in 0..9 {
                j[(r, k)] = -(ek[r] - e0[r]) / h;
            }
        }
        let e = DVector::from_row_slice(&e0);
        let lambda = 1e-3;
        let jjt = &j * j.transpose() + DMatrix::<f64>::identity(9, 9) * lambda;
        let Some(inv) = jjt.try_inverse() else { break };
        let dq = j.transpose() * inv * e;
        for k in 0..7 {
            q[k] = (q[k] + dq[k].clamp(-0.2, 0.2)).clamp(ranges[k][0], ranges[k][1]);
        }
    }
    let e = err(world, &q);
    ((q), (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt())
}

/// Minimum-jerk interpolation factor for `s` in [0, 1].
pub fn min_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

/// How the script approaches the object: the hand comes from the robot's side with the palm
/// facing the object and the fingers pointing forward (tilted down by `tilt_rad`), so that
/// the fingers wrap the far side of the object and the thumb closes on it from above.
#[derive(Debug, Clone, Copy)]
pub struct Approach {
    /// `true`: the palm faces down onto the object (fingers forward, thumb to the left);
    /// `false`: the palm faces the object from the right (fingers forward, thumb up).
    pub palm_down: bool,
    /// Fingers' downward tilt from the horizontal, radians.
    pub tilt_rad: f64,
    /// Object centre in the palm's frame: across the palm (+ towards the thumb), m.
    pub across_m: f64,
    /// Object centre in the palm's frame: along the fingers from the wrist joint, m.
    pub along_m: f64,
    /// Gap between the palm's face and the object at the grasp posture, m (negative
    /// presses the palm into it).
    pub gap_m: f64,
    /// Lift height, m.
    pub lift_m: f64,
    /// Time the hand reaches the object, s.
    pub reach_s: f64,
    /// Time spent closing at the object before lifting, s.
    pub close_s: f64,
    /// Time the hand starts closing, s (`None`: 0.2 s before `reach_s`).
    pub close_from_s: Option<f64>,
    /// Duration of the lift, s.
    pub lift_duration_s: f64,
    /// Hand variables (fingers, thumb) when closed, radians.
    pub theta_closed: [f64; 2],
}

impl Approach {
    /// The default approach for `kind`: the sphere from above (the fingers curl under it and
    /// the thumb closes behind it), the cylinder from the side (a power grasp around it).
    pub fn for_object(kind: ObjectKind) -> Self {
        Self {
            palm_down: kind == ObjectKind::Sphere,
            tilt_rad: 0.0,
            across_m: 0.0,
            along_m: 0.05,
            gap_m: 0.0,
            lift_m: 0.06,
            reach_s: 1.6,
            close_s: 3.5,
            close_from_s: None,
            lift_duration_s: 1.0,
            theta_closed: [-90f64.to_radians(), -90f64.to_radians()],
        }
    }
}

/// A reach-grasp-lift script: key arm postures and their times, and the hand's closing.
#[derive(Debug, Clone)]
pub struct ScriptedGrasp {
    /// Key postures (joints A..G, radians) and the times (s) at which they are reached.
    pub keys: Vec<(f64, [f64; 7])>,
    /// Time at which the hand starts closing, s.
    pub close_at_s: f64,
    /// Finger and thumb targets when closed, radians.
    pub theta_closed: [f64; 2],
    /// Largest inverse-kinematics position error of the key postures, m.
    pub ik_error_m: f64,
}

impl ScriptedGrasp {
    /// Plans the script for the world's current object from the start posture `start`
    /// (joints A..G, radians): a pre-grasp posture beside the object, the grasp posture with
    /// the object against the palm, a wait while the hand closes, and the lift. Leaves the
    /// world in `start` with the hand open.
    pub fn plan(world: &mut World, start: [f64; 7], ap: &Approach) -> Self {
        let obj = world.object_position();
        let radius = match world.object_kind() {
            ObjectKind::Sphere => world.config().scene.sphere_radius_m,
            ObjectKind::Cylinder => world.config().scene.cylinder_radius_m,
        };
        let (c, s) = (ap.tilt_rad.cos(), ap.tilt_rad.sin());
        let fingers = Vector::new(c, 0.0, -s);
        let (normal, pre) = if ap.palm_down {
            (Vector::new(-s, 0.0, -c), Vector::new(-0.02, 0.0, 0.05))
        } else {
            (Vector::new(0.0, 1.0, 0.0), Vector::new(-0.02, -0.04, 0.03))
        };
        let local = Vector::new(ap.across_m, 0.006 + radius + ap.gap_m, -ap.along_m);
        let seed = [0.3, 0.5, 0.3, -1.0, 1.2, 0.0, 0.0];
        let at = |p: Vector| HandGoal { point: p, normal, fingers };
        let (q_grasp, e1) = solve_ik(world, &at(obj), local, &seed);
        let (q_pre, e2) = solve_ik(world, &at(obj + pre), local, &q_grasp);
        let (q_lift, e3) =
            solve_ik(world, &at(obj + Vector::new(0.0, 0.0, ap.lift_m)), local, &q_grasp);
        let mut full = [0.0; N_DOFS];
        full[..7].copy_from_slice(&start);
        world.set_joint_angles(&full);
        let t_pre = ap.reach_s * 0.6;
        let t_hold = ap.reach_s + ap.close_s;
        let t_lifted = t_hold + ap.lift_duration_s;
        Self {
            keys: vec![
                (0.0, start),
                (t_pre, q_pre),
                (ap.reach_s, q_grasp),
                (t_hold, q_grasp),
                (t_lifted, q_lift),
            ],
            close_at_s: ap.close_from_s.unwrap_or(ap.reach_s - 0.2),
            theta_closed: ap.theta_closed,
            ik_error_m: e1.max(e2).max(e3),
        }
    }

    /// The arm targets and hand variables at time `t`.
    pub fn command(&self, t: f64) -> (ArmCommand, [f64; 2]) {
        let mut q = self.keys.last().expect("keys").1;
        for w in self.keys.windows(2) {
            let ((t0, q0), (t1, q1)) = (w[0], w[1]);
            if t < t1 {
                let s = min_jerk((t - t0) / (t1 - t0));
                for k in 0..7 {
                    q[k] = q0[k] + (q1[k] - q0[k]) * s;
                }
                break;
            }
        }
        let theta = if t >= self.close_at_s { self.theta_closed } else { [0.0, 0.0] };
        (ArmCommand::Targets(q), theta)
    }

    /// End time of the script, s.
    pub fn duration_s(&self) -> f64 {
        self.keys.last().expect("keys").0 + 1.5
    }
}

/// Stiff PD gains of the scripted arm (N·m/rad, N·m·s/rad, joints A..G): the script plays
/// an idealised arm that follows its planned path, so its score is the body's ceiling.
pub const SCRIPT_PD_STIFFNESS: [f64; 7] = [200.0, 300.0, 100.0, 100.0, 30.0, 10.0, 10.0];
/// See [`SCRIPT_PD_STIFFNESS`].
pub const SCRIPT_PD_DAMPING: [f64; 7] = [5.0, 8.0, 2.0, 2.0, 0.5, 0.2, 0.2];

/// `cfg` with the scripted arm's PD gains: the config of a world that runs scripts.
pub fn script_config(cfg: &crate::config::Config) -> crate::config::Config {
    let mut c = cfg.clone();
    c.arm.pd_stiffness_nm_rad = SCRIPT_PD_STIFFNESS;
    c.arm.pd_damping_nms = SCRIPT_PD_DAMPING;
    c
}

/// What a scripted trial produced: the evaluation's outcome and when the grasp began.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ScriptedTrial {
    /// Fitness terms exactly as the network's trials score them (eq. 3).
    pub outcome: crate::trial::TrialOutcome,
    /// First control step (0-based, any step of the trial) with a grasp.
    pub first_grasp_step: Option<usize>,
    /// Longest run of consecutive grasp steps in the scored steps.
    pub longest_grasp_run: u32,
    /// Whether the object is grasped at the last step.
    pub grasped_at_end: bool,
}

/// Runs trial `index` of the protocol (its posture and object, `trials.steps` control steps
/// of `physics.control_dt_s`, eq. 3 from `trials.score_from_step`) with the script planned
/// for approach `ap`. `world` should be built from [`script_config`].
pub fn run_scripted_trial(world: &mut World, index: usize, ap: &Approach) -> ScriptedTrial {
    use crate::trial::{fitness_norm, is_grasp, reach_term, trial_setup};
    let cfg = world.config().clone();
    let (posture, kind) = trial_setup(&cfg, index);
    world.reset(kind, &posture);
    let plan = ScriptedGrasp::plan(world, posture.map(f64::to_radians), ap);
    world.reset(kind, &posture);
    let tc = &cfg.trials;
    let mut out = ScriptedTrial::default();
    let (mut score, mut run) = (0.0, 0u32);
    for step in 0..tc.steps {
        let (cmd, theta) = plan.command(step as f64 * cfg.physics.control_dt_s);
        world.step_control(&cmd, theta);
        if !world.is_valid() {
            out.outcome = crate::trial::TrialOutcome { diverged: true, ..Default::default() };
            return out;
        }
        let c = world.contacts();
        let grasp = is_grasp(&c, world.object_bottom_z(), &cfg);
        if grasp && out.first_grasp_step.is_none() {
            out.first_grasp_step = Some(step);
        }
        if step >= tc.score_from_step {
            let dist = (world.object_position() - world.hand_barycentre()).length();
            let r = reach_term(dist, tc.reach_coefficient_per_cm);
            out.outcome.reach += r;
            score += r;
            if grasp {
                out.outcome.grasp_steps += 1;
                score += tc.grasp_weight;
                run += 1;
                out.longest_grasp_run = out.longest_grasp_run.max(run);
            } else {
                run = 0;
            }
        }
        out.grasped_at_end = grasp;
    }
    let table = cfg.scene.table_top_z_m;
    out.outcome.final_height_m = world.object_bottom_z() - table;
    out.outcome.fell = world.object_position().z < table;
    out.outcome.fitness = score / fitness_norm(&cfg);
    out
}

/// One scripted approach of the ceiling table: trial index, palm down, tilt (rad), object
/// across and along the palm (m), palm gap (m), reach time (s), lift start (s), lift duration
/// (s), lift height (m).
type CeilingRow = (usize, bool, f64, f64, f64, f64, f64, f64, f64, f64);

/// The best of 128 random approaches for each of the default config's 18 trials
/// (`cargo run --release -p prehension-core --example ceiling 128`): the hand closes from
/// t = 0 at the servo's speed and the lift starts by 2.2 s, so the grasp can count from
/// about step 200.
const CEILING: [CeilingRow; 18] = [
    (0, true, 0.239, 0.0134, 0.0478, -0.0031, 1.46, 1.99, 0.68, 0.050),
    (1, true, -0.313, 0.0114, 0.0401, -0.0093, 0.94, 1.70, 0.68, 0.046),
    (2, true, 0.154, 0.0132, 0.0583, -0.0069, 0.77, 1.63, 0.53, 0.031),
    (3, true, 0.030, 0.0099, 0.0665, -0.0112, 1.38, 1.84, 0.69, 0.072),
    (4, true, 0.141, 0.0140, 0.0638, -0.0044, 1.53, 1.69, 0.56, 0.080),
    (5, true, 0.496, 0.0088, 0.0257, -0.0062, 0.93, 1.67, 0.78, 0.068),
    (6, true, 0.273, 0.0067, 0.0519, -0.0045, 1.16, 1.96, 0.32, 0.055),
    (7, true, -0.196, 0.0109, 0.0281, 0.0033, 1.30, 1.87, 0.53, 0.043),
    (8, true, 0.308, -0.0107, 0.0694, -0.0116, 0.73, 1.89, 0.67, 0.071),
    (9, true, -0.372, -0.0013, 0.0393, 0.0036, 1.02, 1.96, 0.30, 0.071),
    (10, true, 0.421, -0.0156, 0.0591, -0.0100, 1.22, 2.03, 0.27, 0.056),
    (11, false, 0.076, 0.0101, 0.0555, -0.0072, 0.97, 2.00, 0.47, 0.078),
    (12, true, 0.493, 0.0003, 0.0619, -0.0117, 1.11, 1.54, 0.70, 0.058),
    (13, true, 0.273, 0.0197, 0.0699, -0.0112, 1.18, 1.84, 0.20, 0.064),
    (14, true, 0.190, -0.0130, 0.0694, -0.0082, 1.04, 1.75, 0.44, 0.075),
    (15, false, -0.083, 0.0146, 0.0636, -0.0065, 0.80, 2.10, 0.50, 0.042),
    (16, true, 0.257, 0.0132, 0.0409, -0.0051, 1.00, 2.11, 0.41, 0.031),
    (17, true, -0.335, 0.0145, 0.0299, 0.0003, 1.36, 2.12, 0.59, 0.077),
];

/// The ceiling table's approach for trial `index` of the default protocol (18 trials,
/// objects alternating from the sphere), hand closing from t = 0; `None` past the table.
pub fn ceiling_approach(index: usize) -> Option<Approach> {
    let &(_, palm_down, tilt, across, along, gap, reach, lift_at, lift_dur, lift) =
        CEILING.get(index)?;
    Some(Approach {
        palm_down,
        tilt_rad: tilt,
        across_m: across,
        along_m: along,
        gap_m: gap,
        lift_m: lift,
        reach_s: reach,
        close_s: lift_at - reach,
        close_from_s: Some(0.0),
        lift_duration_s: lift_dur,
        theta_closed: [-90f64.to_radians(), -90f64.to_radians()],
    })
}

/// Runs the ceiling table's scripted controller on every trial of `cfg` (at most the table's
/// 18), in parallel on rayon's global pool, each trial in a fresh copy of the scene: the
/// body's best known score under the protocol, trial by trial.
pub fn run_ceiling(cfg: &crate::config::Config) -> crate::Result<Vec<ScriptedTrial>> {
    use rayon::prelude::*;
    let n = cfg.trials.count;
    if n > CEILING.len() {
        return Err(crate::CoreError::Config(format!(
            "trials.count = {n}: the scripted ceiling has approaches for at most {} trials",
            CEILING.len()
        )));
    }
    let sc = script_config(cfg);
    Ok((0..n)
        .into_par_iter()
        .map_init(
            || World::new(&sc),
            |w, i| run_scripted_trial(w, i, &ceiling_approach(i).expect("checked above")),
        )
        .collect())
}
