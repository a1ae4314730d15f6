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
use crate::network::{N_MOTORS, N_SENSORS};
use crate::trial::{simulate, trial_kind, Controller};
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
    /// world in `start` with the hand open. The object's centre is held its radius
    /// (`size_m[0]` of a sphere or cylinder) in front of the palm.
    pub fn plan(world: &mut World, start: [f64; 7], ap: &Approach) -> Self {
        let radius = world.object().size_m[0];
        Self::plan_at_radius(world, start, ap, radius)
    }

    /// [`Self::plan`] with the object's centre `radius_m` in front of the palm.
    fn plan_at_radius(world: &mut World, start: [f64; 7], ap: &Approach, radius: f64) -> Self {
        let obj = world.object_position();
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

impl Controller for ScriptedGrasp {
    /// The script's arm targets and hand variables at `t_s`; it has no motor outputs.
    fn command(
        &mut self,
        t_s: f64,
        _s: &[f64; N_SENSORS],
        _motors: &mut [f64; N_MOTORS],
    ) -> (ArmCommand, [f64; 2]) {
        ScriptedGrasp::command(self, t_s)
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

/// Runs trial `index` of the protocol (its posture and object, `trials.steps` control steps
/// of `physics.control_dt_s`, eq. 3 from `trials.score_from_step`) with the script planned
/// for approach `ap`, through the same trial loop as the network's
/// ([`crate::trial::simulate`], the script as its [`Controller`]). `world` should be built from [`script_config`].
pub fn run_scripted_trial(
    world: &mut World,
    index: usize,
    ap: &Approach,
    trace: Option<&mut crate::trial::Trace>,
) -> crate::trial::TrialOutcome {
    let cfg = world.config().clone();
    let (posture, object) = crate::trial::trial_setup(&cfg, index);
    world.reset(&object, &posture);
    // The approaches are planned for the training objects: a `scene.test_object` in their
    // place is approached as the trial's training object would be (its radius).
    let radius = cfg.scene.training_object(trial_kind(&cfg, index)).size_m[0];
    let mut plan = ScriptedGrasp::plan_at_radius(world, posture.map(f64::to_radians), ap, radius);
    match trace {
        Some(trace) => simulate(world, &mut plan, &cfg, index, trace).0,
        None => simulate(world, &mut plan, &cfg, index, &mut ()).0,
    }
}

/// One scripted approach of the ceiling table: trial index, palm down, tilt (rad), object
/// across and along the palm (m), palm gap (m), reach time (s), lift start (s), lift duration
/// (s), lift height (m).
type CeilingRow = (usize, bool, f64, f64, f64, f64, f64, f64, f64, f64);

/// The best of 128 random approaches for each of the default config's 18 trials (by the
/// `ceiling` example, `crates/prehension-core/examples/ceiling.rs` up to commit eb4f3ed,
/// with 128 samples; searched again for the
/// physics of issue 15's second round, one multibody at 1 x 1 x 16 with friction in both
/// solver passes: F = 0.9993, every trial held for 200 steps): the hand closes from
/// t = 0 at the servo's speed and the lift starts by 2.2 s, so the grasp can count from
/// about step 200.
#[rustfmt::skip]
const CEILING: [CeilingRow; 18] = [
    (0, true, -0.05261152498878596, 0.0029449471691033145, 0.05416616044940996, -0.010347010964889176, 1.1442833489957294, 1.6136625741661315, 0.5613877523956432, 0.03881328036415435),
    (1, false, 0.024418196364365263, 0.0019291202453653594, 0.052158842741070674, -0.0007475992568938637, 1.2292200232654653, 1.8494799699537978, 0.23809702267219698, 0.07570348999503262),
    (2, true, 0.1014194568558342, -0.004247984919471454, 0.055962067860591574, -0.006901618868223935, 1.298987879149213, 1.8232009606848578, 0.22695725437386965, 0.06118233664576857),
    (3, false, 0.23470059077409156, 0.008517812829714966, 0.05780258401104922, -0.007236577664639476, 0.8141815693216082, 1.5041635502401136, 0.7933228255050782, 0.05752869030060315),
    (4, true, -0.42547549721739086, 0.0012190150713608794, 0.06364004866293604, -0.0009895342765340737, 1.046221383084999, 1.5423430320282399, 0.791531273246072, 0.07544819612178286),
    (5, false, 0.10269953295520318, 0.0054164062722121195, 0.04183284795240405, -0.00790656443823388, 1.0133441219860069, 1.6553901619129672, 0.5148582608651551, 0.06345278137185854),
    (6, true, -0.39872421554772397, 0.006397810017303822, 0.060884136743709474, -0.0015857938112066317, 0.7876654867614319, 1.7619639358488441, 0.5693794574178652, 0.06420348475438697),
    (7, false, 0.026518257893508812, 0.011382547085838007, 0.05048466748856198, -0.0010157786391874028, 0.7830928726849457, 1.6241137478967949, 0.7885497773304013, 0.07599586425857763),
    (8, true, 0.16243416123754773, 0.008841143232107135, 0.045244932746977856, -0.011474700644049523, 1.3093897638130998, 1.7010662453276373, 0.575647755939074, 0.07682339905117162),
    (9, false, -0.4411871624676278, 0.007629835420324013, 0.03442531337062946, -0.0006187042845208421, 1.2443204801452543, 1.7824975134935515, 0.33539745677819666, 0.0659143424797129),
    (10, true, -0.1271887255291646, -0.0005104406867492452, 0.06177793767392621, -0.010126228481142804, 1.2830518060323182, 1.7194907895771865, 0.5021486075870545, 0.07744699061993879),
    (11, false, -0.3220056195750072, 0.007288916936906614, 0.04337003936214118, -0.008752457820838916, 1.4066025210347326, 1.7813777497512042, 0.3139972928597736, 0.07251703809306623),
    (12, true, -0.20864629864389195, 0.005889154948080275, 0.06129061365744144, -0.007194569119116014, 1.3036436956186814, 1.4893686847669811, 0.5022268793964997, 0.05310767782989369),
    (13, false, 0.40758084837425756, 0.01765236730200227, 0.04520940000443358, -0.007033260584176897, 0.7903238056572804, 1.5796006909228164, 0.32487448005349984, 0.05272236509247272),
    (14, true, 0.4589436756887302, -0.002322631817632023, 0.0695081976934751, -0.008926264064445029, 0.9764746645564114, 1.1722355888475924, 0.5729596071708225, 0.030406711922494684),
    (15, false, -0.24225895921509477, 0.006014380814521755, 0.03883448842816782, -0.01072230643093532, 1.0958910333247551, 1.8207771961608805, 0.2586393451695854, 0.03511979389069944),
    (16, false, -0.0148243929483165, -0.012333022260488668, 0.055945211659156016, -0.010955184595539014, 1.3797087296356998, 1.6932916824884494, 0.4393564755615331, 0.03312762512649289),
    (17, true, -0.419995168720241, 0.017418495573730697, 0.044864796362915446, -0.009584621166342285, 1.315761292172064, 1.4972646226399753, 0.7020412245882472, 0.0509250942814686),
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
pub fn run_ceiling(cfg: &crate::config::Config) -> crate::Result<Vec<crate::trial::TrialOutcome>> {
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
            |w, i| run_scripted_trial(w, i, &ceiling_approach(i).expect("checked above"), None),
        )
        .collect())
}

/// Records trial `index` of the ceiling's scripted controller step by step (for replay).
pub fn record_ceiling(
    cfg: &crate::config::Config,
    index: usize,
) -> crate::Result<crate::trial::Trace> {
    let approach =
        ceiling_approach(index).filter(|_| index < cfg.trials.count).ok_or_else(|| {
            crate::CoreError::Index(format!(
                "trial {index}: the scripted ceiling has trials 0..{}",
                cfg.trials.count.min(CEILING.len())
            ))
        })?;
    let mut world = World::new(&script_config(cfg));
    let mut trace = crate::trial::Trace::default();
    let outcome = run_scripted_trial(&mut world, index, &approach, Some(&mut trace));
    trace.outcome = outcome;
    Ok(trace)
}
