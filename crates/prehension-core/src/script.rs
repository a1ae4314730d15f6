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

/// Runs trial `index` of the protocol (its posture and object, `trials.steps` control steps
/// of `physics.control_dt_s`, eq. 3 from `trials.score_from_step`) with the script planned
/// for approach `ap`, through the same trial loop as the network's
/// ([`crate::trial::run_script_trial`]). `world` should be built from [`script_config`].
pub fn run_scripted_trial(
    world: &mut World,
    index: usize,
    ap: &Approach,
    trace: Option<&mut crate::trial::Trace>,
) -> crate::trial::TrialOutcome {
    let cfg = world.config().clone();
    let (posture, kind) = crate::trial::trial_setup(&cfg, index);
    world.reset(kind, &posture);
    let plan = ScriptedGrasp::plan(world, posture.map(f64::to_radians), ap);
    crate::trial::run_script_trial(world, &plan, &cfg, index, trace)
}

/// One scripted approach of the ceiling table: trial index, palm down, tilt (rad), object
/// across and along the palm (m), palm gap (m), reach time (s), lift start (s), lift duration
/// (s), lift height (m).
type CeilingRow = (usize, bool, f64, f64, f64, f64, f64, f64, f64, f64);

/// The best of 128 random approaches for each of the default config's 18 trials
/// (`cargo run --release -p prehension-core --example ceiling 128`): the hand closes from
/// t = 0 at the servo's speed and the lift starts by 2.2 s, so the grasp can count from
/// about step 200.
#[rustfmt::skip]
const CEILING: [CeilingRow; 18] = [
    (0, true, 0.23872479729365415, 0.013382333868601482, 0.04780709063272369, -0.0030513797699311743, 1.4578701501797653, 1.985174617092213, 0.681164079165225, 0.049597795762531705),
    (1, true, -0.3128799264568365, 0.011387546853701361, 0.040123189657242826, -0.009289012220219163, 0.943830863271051, 1.6984799182558317, 0.6814758921648898, 0.04621493164383415),
    (2, true, 0.15377496849862737, 0.013167518428210071, 0.058318982164296054, -0.006942000463756326, 0.7707535390602194, 1.6308691977885252, 0.5321074512102469, 0.031037826626629367),
    (3, true, 0.03000900806305551, 0.009940090750908057, 0.06648715104823856, -0.01122076347524728, 1.3829609487427401, 1.8407238437994116, 0.6908466121391872, 0.07172991994645814),
    (4, true, 0.14129674070146558, 0.014038895847416789, 0.06379833844557284, -0.0044382427439770035, 1.5348785621750098, 1.6893769713299838, 0.5562092344984124, 0.07953193986329829),
    (5, true, 0.4960361100510058, 0.00880159781128012, 0.02565182576215063, -0.006242506230214695, 0.9277451052619953, 1.674680487958762, 0.7800783486236713, 0.0677389311673786),
    (6, true, 0.27319489660354246, 0.0066963320012390255, 0.051881544031010945, -0.0044628185973954754, 1.1586626978775414, 1.9579128128797723, 0.320767711414438, 0.05453891593921924),
    (7, true, -0.19569623736184072, 0.010945714440514162, 0.02809499821184394, 0.0032784087952299323, 1.3032309336767112, 1.8749849052188197, 0.5299349609938524, 0.04326139973975424),
    (8, true, 0.30849147533578436, -0.010678549359865324, 0.06935778667245289, -0.011621321527083929, 0.7326462311225891, 1.891488699001172, 0.6676659714824318, 0.07093810056473353),
    (9, true, -0.3721849708309255, -0.001309764799114932, 0.03927051203257144, 0.003639356000663202, 1.020158950293483, 1.9632545623621458, 0.29846485402934003, 0.07108181036956422),
    (10, true, 0.4214467230500536, -0.015564265695773322, 0.0591156452930275, -0.010032648920707161, 1.2247324506907322, 2.0340141357422103, 0.26900336776030626, 0.055936111720092274),
    (11, false, 0.07627437619619615, 0.010114784271261001, 0.05547326193416033, -0.007166296202010724, 0.9651582261040208, 2.0033730455837544, 0.4657193424127421, 0.07772706633250132),
    (12, true, 0.49301688591888704, 0.00034191669964300786, 0.061945660793633436, -0.011718934931789413, 1.1082194566922472, 1.5394728172930998, 0.6965142750309719, 0.05776788775060682),
    (13, true, 0.2731079220126018, 0.019696414966962016, 0.06985243993938851, -0.011152347441122036, 1.181811650309614, 1.8374760339110132, 0.20011010737816723, 0.0637255677227676),
    (14, true, 0.18984085120153615, -0.013002247461196435, 0.06939011727622954, -0.008180868778719035, 1.0361809205310106, 1.751691141191362, 0.44288500635686956, 0.0754846233054303),
    (15, false, -0.08304060661671442, 0.014626295232232914, 0.06359411600056578, -0.006496459302789113, 0.796862320702503, 2.0962300523927775, 0.49912039275449466, 0.04218686150605332),
    (16, true, 0.25740301562146617, 0.013167799365472712, 0.04093376955523654, -0.005094755651898123, 0.9950556400996708, 2.1110527466716307, 0.4070221279072853, 0.030528160830625567),
    (17, true, -0.33511717910145533, 0.01451447101976221, 0.02987482733901247, 0.0002555617094752872, 1.3582669561269407, 2.1204153457845463, 0.5890529551032764, 0.0768935060239776),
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
