//! Physical properties of the simulated robot (issue 2): falling arm, equilibrium points,
//! objects at rest, touch, compliant fingers, the scripted grasp, bitwise repeatability.

use crate::body::{DofRole, N_DOFS};
use crate::config::{Config, ObjectKind, ObjectSpec, ShapeKind};
use crate::muscle::HillMuscle;
use crate::script::{
    grasp_point_local, run_ceiling, script_config, solve_ik, Approach, HandGoal, ScriptedGrasp,
};
use crate::trial::is_grasp;
use crate::world::{ArmCommand, World};
use rapier::prelude::Vector;

const START: [f64; 7] = [-10.0, 45.0, 0.0, -70.0, 0.0, 0.0, 0.0];

fn deg(q: &[f64]) -> Vec<f64> {
    q.iter().map(|x| x.to_degrees()).collect()
}

fn hold(w: &World) -> ArmCommand {
    let mut q = [0.0; N_DOFS];
    w.joint_angles(&mut q);
    let mut t = [0.0; 7];
    t.copy_from_slice(&q[..7]);
    ArmCommand::Targets(t)
}

fn stiff_pd() -> Config {
    let mut cfg = Config::default();
    cfg.arm.pd_stiffness_nm_rad = [200.0, 300.0, 100.0, 100.0, 30.0, 10.0, 10.0];
    cfg.arm.pd_damping_nms = [5.0, 8.0, 2.0, 2.0, 0.5, 0.2, 0.2];
    cfg
}

#[test]
fn inactive_arm_falls_and_comes_to_rest_within_its_ranges() {
    let cfg = Config::default();
    let mut w = World::new(&cfg);
    w.reset(&w.config().scene.training_object(ObjectKind::Sphere), &START);
    let (mut q, mut qd) = ([0.0; N_DOFS], [0.0; N_DOFS]);
    let mut worst_excess: f64 = 0.0;
    for _ in 0..300 {
        w.step_control(&ArmCommand::Muscles([0.0; 14]), [0.0, 0.0]);
        assert!(w.is_valid());
        w.joint_angles(&mut q);
        for (i, link) in w.body.links.iter().enumerate() {
            worst_excess = worst_excess.max(link.range[0] - q[i]).max(q[i] - link.range[1]);
        }
    }
    w.joint_velocities(&mut qd);
    assert!(worst_excess.to_degrees() <= 2.0, "a joint left its range by {worst_excess} rad");
    // The shoulder (B) fell from 45 degrees towards hanging.
    assert!(q[1].to_degrees() < 20.0, "B = {} deg", q[1].to_degrees());
    let speed = qd[..7].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(speed < 0.05, "arm still moving at {speed} rad/s after 3 s");
}

/// Activations whose static equilibrium (no gravity) is `target` on joint `j`.
fn activations_for(cfg: &Config, w: &World, target: &[f64; 7]) -> [f64; 14] {
    let m = HillMuscle::new(&cfg.muscle);
    let mut act = [0.0; 14];
    for j in 0..7 {
        let r = w.body.links[j].range;
        // Co-contraction 1.0 in total; bisect on the agonist's share.
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..50 {
            let a = 0.5 * (lo + hi);
            let q = m.equilibrium_angle(a, 1.0 - a, cfg.muscle.t_max[j], r[0], r[1]);
            if q > target[j] {
                lo = a; // more agonist drives q down
            } else {
                hi = a;
            }
        }
        act[2 * j] = 0.5 * (lo + hi);
        act[2 * j + 1] = 1.0 - act[2 * j];
    }
    act
}

#[test]
fn equilibrium_point_is_independent_of_the_start_posture() {
    let cfg = Config::default();
    let mut w = World::new(&cfg);
    let target = [-10.0f64, 45.0, 0.0, -80.0, 0.0, 0.0, 0.0].map(f64::to_radians);
    let act = activations_for(&cfg, &w, &target);
    let mut finals = Vec::new();
    let offset = [10.0, 15.0, 20.0, 25.0, 30.0, 15.0, 30.0];
    for sign in [1.0, -1.0] {
        let start: [f64; 7] = std::array::from_fn(|j| target[j].to_degrees() + sign * offset[j]);
        w.reset(&w.config().scene.training_object(ObjectKind::Sphere), &start);
        for _ in 0..200 {
            w.step_control(&ArmCommand::Muscles(act), [0.0, 0.0]);
        }
        let mut q = [0.0; N_DOFS];
        w.joint_angles(&mut q);
        finals.push(q);
    }
    for j in 0..7 {
        let d = (finals[0][j] - finals[1][j]).abs().to_degrees();
        assert!(d <= 2.0, "joint {j}: {:?} vs {:?}", deg(&finals[0][..7]), deg(&finals[1][..7]));
    }
}

#[test]
fn objects_rest_on_the_table() {
    for kind in [ObjectKind::Sphere, ObjectKind::Cylinder] {
        let cfg = stiff_pd();
        let mut w = World::new(&cfg);
        w.reset(&w.config().scene.training_object(kind), &START);
        let p0 = w.object_position();
        for _ in 0..200 {
            let c = hold(&w);
            w.step_control(&c, [0.0, 0.0]);
        }
        let moved = (w.object_position() - p0).length();
        assert!(moved < 1e-3, "{kind:?} moved {moved} m");
        let c = w.contacts();
        assert!(c.object_table && !c.object_hand, "{c:?}");
        assert!(c.max_penetration_m < 2e-3, "{c:?}");
    }
}

#[test]
fn a_sphere_5_mm_above_the_table_touches_nothing() {
    let cfg = stiff_pd();
    let mut w = World::new(&cfg);
    w.reset(&w.config().scene.training_object(ObjectKind::Sphere), &START);
    let r = cfg.scene.sphere_radius_m;
    let [x, y] = cfg.scene.object_xy_m;
    w.set_object_position(Vector::new(x, y, cfg.scene.table_top_z_m + r + 0.005));
    let c = hold(&w);
    w.step_control(&c, [0.0, 0.0]);
    let c = w.contacts();
    assert!(!c.object_table, "{c:?}");
    assert_eq!(c.counts, [0; 6]);
    assert!(!is_grasp(&w, &c, &cfg));
}

#[test]
fn free_fingers_close_at_the_servo_speed() {
    let cfg = stiff_pd();
    let mut w = World::new(&cfg);
    w.reset(&w.config().scene.training_object(ObjectKind::Sphere), &START);
    let pip = w.body.dof(DofRole::FingerPip(1));
    let (mut q, mut qd) = ([0.0; N_DOFS], [0.0; N_DOFS]);
    let closed = -std::f64::consts::FRAC_PI_2;
    let v = cfg.hand.max_velocity_rad_s;
    for step in 0..100 {
        let c = hold(&w);
        w.step_control(&c, [closed, closed]);
        if step >= 20 {
            w.joint_velocities(&mut qd);
            assert!((qd[pip] + v).abs() < 0.01, "step {step}: {} rad/s", qd[pip]);
        }
    }
    w.joint_angles(&mut q);
    assert!((q[pip] + v).abs() < 0.02, "1 s of closing gave {} rad", q[pip]);
}

#[test]
fn stiff_and_compliant_fingers_close_alike_in_free_air() {
    // The stiff servo's setpoint moves as the compliant servo moves an unloaded finger: with
    // the arm held still, both hands take the same path to within a degree.
    let run = |compliant: bool| {
        let mut cfg = stiff_pd();
        cfg.hand.compliant = compliant;
        let mut w = World::new(&cfg);
        w.reset(&w.config().scene.training_object(ObjectKind::Sphere), &START);
        let mut q = [0.0; N_DOFS];
        let mut path = Vec::new();
        for step in 0..150 {
            let c = hold(&w);
            let theta = if step < 100 { [-1.0, -1.0] } else { [0.0, 0.0] };
            w.step_control(&c, theta);
            w.joint_angles(&mut q);
            path.push(q);
        }
        path
    };
    let (soft, stiff) = (run(true), run(false));
    let mut worst: f64 = 0.0;
    for (a, b) in soft.iter().zip(&stiff) {
        for j in 7..N_DOFS {
            worst = worst.max((a[j] - b[j]).abs());
        }
    }
    let moved = soft.iter().flat_map(|q| q[7..].iter()).fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(moved > 0.2, "the hand moved only {moved} rad");
    assert!(worst.to_degrees() < 1.0, "the two hands differ by {} deg", worst.to_degrees());
}

/// Holds the arm forward with the palm turned down and the hand commanded open, so that
/// gravity flexes the fingers, with a finger torque cap a hundredth of gravity's torque. Returns the
/// middle finger's MP and PIP angles after 4 s, degrees.
fn open_fingers_under_gravity(compliant: bool, e_deg: f64) -> (f64, f64) {
    // Gravity's torque on the middle finger's MP: ~5 g at ~4 cm, about 2 mN·m.
    let mut cfg = stiff_pd();
    cfg.hand.compliant = compliant;
    cfg.hand.max_torque_nm = 2e-5;
    let mut w = World::new(&cfg);
    w.reset(
        &w.config().scene.training_object(ObjectKind::Sphere),
        &[0.0, 90.0, 0.0, 0.0, e_deg, 0.0, 0.0],
    );
    let arm =
        ArmCommand::Targets([0.0, 90f64.to_radians(), 0.0, 0.0, e_deg.to_radians(), 0.0, 0.0]);
    for _ in 0..400 {
        w.step_control(&arm, [0.0, 0.0]);
    }
    let mut q = [0.0; N_DOFS];
    w.joint_angles(&mut q);
    let d = |r| q[w.body.dof(r)].to_degrees();
    (d(DofRole::FingerMp(1)), d(DofRole::FingerPip(1)))
}

#[test]
fn a_stiff_finger_does_not_yield_where_a_compliant_one_does() {
    // Palm down (E = 90): gravity's torque on the finger exceeds the 0.02 mN·m cap. (The
    // implicit servo spring gives way at (load - cap) / (stiffness * dt) rad/s.)
    let (mp_soft, _) = open_fingers_under_gravity(true, 90.0);
    let (mp_stiff, pip_stiff) = open_fingers_under_gravity(false, 90.0);
    assert!(mp_soft < -5.0, "the compliant finger held at {mp_soft} deg");
    assert!(mp_stiff.abs() < 1.0 && pip_stiff.abs() < 1.0, "stiff at {mp_stiff}, {pip_stiff}");
}

fn scripted_grasp(kind: ObjectKind, posture: usize) -> (u32, Vec<[f64; N_DOFS]>) {
    let cfg = stiff_pd();
    let mut w = World::new(&cfg);
    let p = cfg.trials.postures_deg[posture];
    w.reset(&w.config().scene.training_object(kind), &p);
    let s = ScriptedGrasp::plan(&mut w, p.map(f64::to_radians), &Approach::for_object(kind));
    w.reset(&w.config().scene.training_object(kind), &p);
    let mut grasp = 0;
    let mut states = Vec::new();
    let n = (s.duration_s() / cfg.physics.control_dt_s) as usize;
    for i in 0..n {
        let (cmd, theta) = s.command(i as f64 * cfg.physics.control_dt_s);
        w.step_control(&cmd, theta);
        if is_grasp(&w, &w.contacts(), &cfg) {
            grasp += 1;
        }
        let mut q = [0.0; N_DOFS];
        w.joint_angles(&mut q);
        states.push(q);
    }
    (grasp, states)
}

#[test]
fn the_scripted_ceiling_holds_both_objects_from_about_step_200_and_scores_at_least_0_8() {
    // The body's optimum under the paper's protocol (issue 12): the ceiling table's scripted
    // controller closes the hand from t = 0 at the servo's speed and lifts by 2.2 s.
    let cfg = Config::default();
    let out = run_ceiling(&cfg).expect("18 trials");
    assert_eq!(out.len(), 18);
    let f: f64 = out.iter().map(|o| o.fitness).sum();
    assert!(f >= 0.9, "ceiling F = {f}");
    for kind in [ObjectKind::Sphere, ObjectKind::Cylinder] {
        let held: Vec<usize> =
            (0..18).filter(|&i| cfg.trials.objects[i % 2] == kind && out[i].held).collect();
        assert!(held.len() >= 8, "{kind:?} held in trials {held:?} only");
    }
    // Most grasps start by the first scored step, and all of them about then (the table at
    // the release build: 15 by step 200, the last at 210).
    let first: Vec<Option<u32>> = out.iter().map(|o| o.first_grasp_step).collect();
    let early = first.iter().filter(|s| s.is_some_and(|s| s <= 200)).count();
    assert!(early >= 14, "{early} of 18 grasps start by step 200: {first:?}");
    assert!(first.iter().all(|s| s.is_some_and(|s| s <= 220)), "{first:?}");
    // The same controller with the paper's literal 0.30 rad/s does far worse.
    let mut literal = cfg.clone();
    literal.hand.max_velocity_rad_s = 0.30;
    let f30: f64 = run_ceiling(&literal).expect("18 trials").iter().map(|o| o.fitness).sum();
    assert!(f30 < 0.5 * f, "at 0.30 rad/s the same approaches score {f30}");
}

#[test]
fn the_same_scripted_trial_is_bit_identical() {
    let (g1, s1) = scripted_grasp(ObjectKind::Cylinder, 13);
    let (g2, s2) = scripted_grasp(ObjectKind::Cylinder, 13);
    assert_eq!(g1, g2);
    for (a, b) in s1.iter().zip(&s2) {
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
    }
}

/// Joint angles and object pose after `steps` control steps of a fixed co-activation, as
/// bits.
fn run_bits(w: &mut World, steps: usize) -> Vec<u64> {
    let mut q = [0.0; N_DOFS];
    let mut out = Vec::new();
    for _ in 0..steps {
        w.step_control(&ArmCommand::Muscles([0.6; 14]), [-0.8, -0.8]);
        w.joint_angles(&mut q);
        out.extend(q.map(f64::to_bits));
        let p = w.object_pose();
        out.extend([p.translation.x, p.translation.y, p.translation.z].map(f64::to_bits));
        out.extend([p.rotation.x, p.rotation.y, p.rotation.w].map(f64::to_bits));
    }
    out
}

#[test]
fn any_object_spec_resets_as_in_a_world_built_for_it() {
    // A box no trial of the default config uses: the world builds its scene on first reset,
    // and runs it bit for bit as a world whose trials all use it (`scene.test_object`).
    let cfg = Config::default();
    let posture = cfg.trials.postures_deg[3];
    let cube = ObjectSpec { name: "cube".into(), shape: ShapeKind::Box, size_m: vec![0.04; 3] };
    let mut w = World::new(&cfg);
    w.reset(&cube, &posture);
    assert_eq!(w.object(), &cube);
    let z = w.object_position().z;
    assert!((z - (cfg.scene.table_top_z_m + 0.02)).abs() < 1e-12, "the cube's centre at {z}");
    let any = run_bits(&mut w, 40);

    let mut boxed = cfg.clone();
    boxed.scene.test_object = Some(cube.clone());
    let mut built = World::new(&boxed);
    let (p, object) = crate::trial::trial_setup(&boxed, 3);
    assert_eq!((p, &object), (posture, &cube));
    built.reset(&object, &p);
    assert_eq!(any, run_bits(&mut built, 40));

    // Back to a training object: as in a fresh world.
    let sphere = cfg.scene.training_object(ObjectKind::Sphere);
    w.reset(&sphere, &posture);
    let mut fresh = World::new(&cfg);
    fresh.reset(&sphere, &posture);
    assert_eq!(run_bits(&mut w, 40), run_bits(&mut fresh, 40));
}

#[test]
fn the_18_start_postures_are_distinct_collision_free_and_above_the_table() {
    let cfg = stiff_pd();
    let mut w = World::new(&cfg);
    let postures = &cfg.trials.postures_deg;
    assert_eq!(postures.len(), 18);
    for (i, p) in postures.iter().enumerate() {
        for q in &postures[..i] {
            assert!(p.iter().zip(q).any(|(a, b)| (a - b).abs() >= 10.0), "{p:?} ~ {q:?}");
        }
        w.reset(&w.config().scene.training_object(ObjectKind::Sphere), p);
        let c = hold(&w);
        w.step_control(&c, [0.0, 0.0]);
        let c = w.contacts();
        assert_eq!(c.counts, [0; 6], "posture {i} touches something");
        assert!(!c.object_hand);
        let low = w.link_poses().skip(6).map(|p| p.translation.z).fold(f64::MAX, f64::min);
        assert!(low > cfg.scene.table_top_z_m + 0.03, "posture {i}: hand at z = {low}");
    }
}

#[test]
fn a_non_finite_state_stops_the_stepping_without_a_panic_until_the_next_reset() {
    let cfg = Config::default();
    let mut w = World::new(&cfg);
    let p = cfg.trials.postures_deg[0];
    w.reset(&w.config().scene.training_object(ObjectKind::Sphere), &p);
    let mut q = [0.0; N_DOFS];
    w.joint_angles(&mut q);
    q[1] = f64::NAN;
    w.set_joint_angles(&q);
    assert!(!w.is_valid());
    // Rapier itself panics on a NaN joint coordinate; the world refuses to step it.
    w.step_control(&ArmCommand::Muscles([0.5; 14]), [-0.5, -0.5]);
    w.step_control(&ArmCommand::Muscles([0.5; 14]), [-0.5, -0.5]);
    assert_eq!(w.time_s(), 0.0);
    assert!(!w.is_valid());
    w.reset(&w.config().scene.training_object(ObjectKind::Sphere), &p);
    assert!(w.is_valid());
    w.step_control(&ArmCommand::Muscles([0.5; 14]), [-0.5, -0.5]);
    assert!(w.time_s() > 0.0 && w.is_valid());
}

#[test]
fn an_object_dropped_from_up_to_1_2_m_lands_on_the_table_without_ccd() {
    // The world runs without Rapier's CCD: it would only ever sweep the object against the table
    // and torso (its clamp of a robot link is undone by the next step's forward kinematics),
    // so the speculative contacts alone must stop an object falling at up to 4.9 m/s on the
    // 4 cm table.
    for kind in [ObjectKind::Sphere, ObjectKind::Cylinder] {
        for h in [0.1, 0.3, 0.6, 1.2] {
            let cfg = stiff_pd();
            let mut w = World::new(&cfg);
            w.reset(&w.config().scene.training_object(kind), &START);
            // Away from the arm, which would knock the object off the table.
            let drop = Vector::new(0.45, -0.25, w.object_position().z);
            w.set_object_position(drop + Vector::new(0.0, 0.0, h));
            let top = cfg.scene.table_top_z_m;
            let mut sink: f64 = 0.0;
            for _ in 0..150 {
                let c = hold(&w);
                w.step_control(&c, [0.0, 0.0]);
                sink = sink.max(top - w.object_bottom_z());
            }
            let c = w.contacts();
            let p = w.object_position();
            assert!(c.object_table, "{kind:?} from {h} m: {c:?} at {p:?}");
            assert!((p - drop).length() < 0.01, "{kind:?} from {h} m ended at {p:?}");
            assert!(sink < 0.03, "{kind:?} from {h} m sank {sink} m into the table");
            assert!(c.max_penetration_m < 2e-3, "{kind:?} from {h} m: {c:?}");
        }
    }
}

/// The arm held palm-down just above the table by the scripted arm's stiff PD, gravity off,
/// the object out of the way; the four fingers close onto the table.
const STEPS_PRESSING: usize = 400;

fn fingers_pressing_on_the_table(
    physics: &PhysicsCase,
    friction: f64,
) -> (World, [f64; 7], [f64; N_DOFS]) {
    let mut cfg = script_config(&Config::default());
    cfg.physics.steps_per_control = physics.steps;
    cfg.physics.pgs_iterations = physics.pgs_iterations;
    cfg.physics.friction_in_bias_pass = physics.bias_friction;
    cfg.physics.gravity_m_s2 = 0.0;
    cfg.physics.robot_friction = friction;
    cfg.scene.table_friction = friction;
    let mut w = World::new(&cfg);
    w.reset(&w.config().scene.training_object(ObjectKind::Sphere), &START);
    w.set_object_position(Vector::new(0.0, -0.5, 0.5));
    let table = cfg.scene.table_top_z_m;
    // The palm flat 16 mm above the table, fingers straight ahead: flexing, each finger's
    // pads meet the table head-on.
    let goal = HandGoal {
        point: Vector::new(0.30, 0.0, table + 0.016),
        normal: Vector::new(0.0, 0.0, -1.0),
        fingers: Vector::new(1.0, 0.0, 0.0),
    };
    let seed = [0.3, 0.5, 0.3, -1.0, 1.2, 0.0, 0.0];
    let (arm, err) = solve_ik(&mut w, &goal, grasp_point_local(0.0), &seed);
    assert!(err < 0.01, "IK error {err} m");
    let mut q = [0.0; N_DOFS];
    q[..7].copy_from_slice(&arm);
    w.set_joint_angles(&q);
    let closed = -std::f64::consts::FRAC_PI_2;
    for _ in 0..STEPS_PRESSING {
        w.step_control(&ArmCommand::Targets(arm), [closed, 0.0]);
    }
    w.joint_angles(&mut q);
    (w, arm, q)
}

/// The physics settings a test of the hand's pressing runs under.
#[derive(Debug, Clone, Copy)]
struct PhysicsCase {
    steps: usize,
    pgs_iterations: usize,
    bias_friction: bool,
    /// How close to the cap (a fraction of it) a pressing finger's mean torque must be.
    tolerance: f64,
}

/// The default physics (one multibody, one 10 ms step, friction in both passes), with
/// `pgs_iterations`.
fn default_case(pgs_iterations: usize) -> PhysicsCase {
    let d = Config::default().physics;
    PhysicsCase {
        steps: d.steps_per_control,
        pgs_iterations,
        bias_friction: d.friction_in_bias_pass,
        tolerance: 0.08,
    }
}

#[test]
fn a_blocked_finger_presses_with_its_cap_whatever_the_pgs_iterations() {
    // Palm down just over the table, the fingers close until the table stops them. About the
    // MP axis, the contacts on a finger's phalanges (normal and friction impulses, read from
    // Rapier's solver) then push back with the servo's torque cap, whatever the solver's
    // iteration count: measured over 1 s, within 2% at 2.5 ms Rapier steps (0.0496-0.0498
    // N·m); with one 10 ms step (the default) the pads creep along the table and read
    // 0.046-0.048, within 8%. A velocity motor row pressed with whatever its PGS iterations
    // converged to. (The retired split articulation held the cap only at 2.5 ms steps:
    // docs/decisions.md, "Retired keys".)
    let cap = Config::default().hand.max_torque_nm;
    let closed = -std::f64::consts::FRAC_PI_2;
    let fine = |pgs_iterations, bias_friction| PhysicsCase {
        steps: 4,
        pgs_iterations,
        bias_friction,
        tolerance: 0.02,
    };
    let cases =
        [default_case(4), default_case(16), default_case(32), fine(4, false), fine(32, true)];
    for case in cases {
        let (mut w, arm, _) = fingers_pressing_on_the_table(&case, 1.0);
        let mut mean = [0.0; N_DOFS];
        let n = 100;
        for _ in 0..n {
            w.step_control(&ArmCommand::Targets(arm), [closed, 0.0]);
            let tau = w.contact_joint_torques();
            for i in 0..N_DOFS {
                mean[i] += tau[i] / n as f64;
            }
        }
        let mps: Vec<f64> = (0..4).map(|f| mean[w.body.dof(DofRole::FingerMp(f))]).collect();
        eprintln!("{case:?}: mean MP contact torques {mps:.4?} N·m, cap {cap}");
        let mut pressing = 0;
        for f in 0..4 {
            let mp = w.body.dof(DofRole::FingerMp(f));
            assert!(mean[mp] < 1.02 * cap, "{case:?}: finger {f} pressed with {}", mean[mp]);
            if (mean[mp] - cap).abs() < case.tolerance * cap {
                pressing += 1;
            }
        }
        assert!(pressing >= 3, "{case:?}: MP contact torques {mean:?}, cap {cap}");
    }
}

#[test]
fn muscles_apply_exactly_the_eq1_torque_at_any_pgs_iteration_count() {
    // From rest with gravity off, one step's joint velocities are the response of Rapier's
    // implicit mass matrix to the generalised forces; they must be the response to eq. 1's
    // torques x the torque scale and nothing else (no constraint row in between).
    let states: [([f64; 7], [f64; 14]); 5] = [
        (START, [0.2; 14]),
        (
            [-20.0, 30.0, 20.0, -90.0, 30.0, 10.0, -20.0],
            [0.9, 0.1, 0.0, 0.5, 0.3, 0.3, 0.7, 0.2, 0.1, 0.6, 0.4, 0.0, 1.0, 0.5],
        ),
        ([0.0, 60.0, -30.0, -40.0, -45.0, -15.0, 40.0], [0.0; 14]),
        ([10.0, 10.0, 45.0, -120.0, 60.0, 20.0, 0.0], [1.0; 14]),
        (
            [-60.0, 45.0, 0.0, -70.0, 0.0, 0.0, 0.0],
            [0.05, 0.8, 0.6, 0.1, 0.3, 0.9, 0.2, 0.2, 0.7, 0.0, 0.5, 0.5, 0.3, 0.8],
        ),
    ];
    let m = HillMuscle::new(&Config::default().muscle);
    let mut first: Option<Vec<[f64; N_DOFS]>> = None;
    for iters in [4, 8, 32] {
        let mut cfg = Config::default();
        cfg.physics.pgs_iterations = iters;
        cfg.physics.gravity_m_s2 = 0.0;
        // One Rapier step per control step, so that the control step is one solve with the
        // matrix `free_response` reads.
        cfg.physics.steps_per_control = 1;
        let mut w = World::new(&cfg);
        let mut speeds = Vec::new();
        for (posture, act) in &states {
            w.reset(&w.config().scene.training_object(ObjectKind::Sphere), posture);
            w.step_control(&ArmCommand::Muscles(*act), [0.0, 0.0]);
            let mut tau = [0.0; N_DOFS];
            for j in 0..7 {
                let r = w.body.links[j].range;
                let (t_max, scale) = (cfg.muscle.t_max[j], cfg.arm.torque_scale_nm[j]);
                let q = posture[j].to_radians();
                // eq. 1 at rest (no T_V): the antagonist's force minus the agonist's.
                let x_ag = m.agonist_length(q, r[0], r[1]).0;
                let x_ant = m.antagonist_length(q, r[0], r[1]).0;
                let eq1 = m.force(act[2 * j + 1], t_max, x_ant, 0.0)
                    - m.force(act[2 * j], t_max, x_ag, 0.0);
                tau[j] = eq1 * scale;
                assert!((w.muscle_torque(j, act, q, 0.0) - tau[j]).abs() < 1e-12);
            }
            let expected = w.free_response(&tau).expect("one multibody");
            let mut qd = [0.0; N_DOFS];
            w.joint_velocities(&mut qd);
            let peak = expected[..7].iter().fold(0.0f64, |a, v| a.max(v.abs()));
            assert!(peak > 1e-3, "state {posture:?} barely moves: {peak} rad/s");
            for i in 0..N_DOFS {
                assert!(
                    (qd[i] - expected[i]).abs() <= 1e-9 * peak,
                    "{iters} PGS iterations, posture {posture:?}, DOF {i}: {} rad/s vs eq. 1's {}",
                    qd[i],
                    expected[i]
                );
            }
            speeds.push(qd);
        }
        match &first {
            None => first = Some(speeds),
            Some(f) => assert_eq!(f, &speeds, "the PGS iteration count changed the motion"),
        }
    }
}

#[test]
fn issue_13_a_joint_far_beyond_its_range_marks_the_trial_diverged() {
    // A simulation that puts a joint radians past its range is broken down, even though every
    // number in it is finite: nothing is stepped until the next reset.
    let cfg = Config::default();
    let mut w = World::new(&cfg);
    w.reset(&w.config().scene.training_object(ObjectKind::Sphere), &START);
    w.step_control(&ArmCommand::Muscles([0.0; 14]), [0.0, 0.0]);
    assert!(w.is_valid(), "a posture inside the ranges is valid");
    let mut q = [0.0; N_DOFS];
    w.joint_angles(&mut q);
    let elbow = 3;
    q[elbow] = w.body.links[elbow].range[1] + 2.5;
    w.set_joint_angles(&q);
    assert!(w.is_valid(), "an overwrite is checked for finiteness only");
    w.step_control(&ArmCommand::Muscles([0.0; 14]), [0.0, 0.0]);
    assert!(!w.is_valid(), "the elbow 2.5 rad past its range after a step");
    let t = w.time_s();
    w.step_control(&ArmCommand::Muscles([0.0; 14]), [0.0, 0.0]);
    assert_eq!(w.time_s(), t, "a diverged world is not stepped");
    w.reset(&w.config().scene.training_object(ObjectKind::Sphere), &START);
    assert!(w.is_valid());
}
