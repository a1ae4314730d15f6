//! Accuracy study of the physics settings (issue 7): the scripted reach-and-grasp of both
//! objects from several start postures, run with candidate settings and with a fine-step
//! reference, compared on joint-limit overshoot, penetration, the hand's trajectory and the
//! grasp, with the wall time per control step.
//!
//! `cargo run --release -p prehension-core --example accuracy [--quick]` prints a Markdown
//! table (docs/accuracy.md holds the one measured for the current defaults).
use std::time::Instant;

use prehension_core::config::{Articulation, Config, ObjectKind};
use prehension_core::evaluate::{Evaluator, Population, Request};
use prehension_core::script::{Approach, ScriptedGrasp};
use prehension_core::world::World;
use rand::{Rng, SeedableRng};

/// One physics setting: its label and the `[physics]` keys it sets on top of the defaults.
type Setting = (&'static str, &'static str);

/// What one scripted trial did, control step by control step.
struct Run {
    hand: Vec<[f64; 3]>,
    q: Vec<[f64; 27]>,
    close_step: usize,
    overshoot_deg: f64,
    penetration_mm: f64,
    mount_error_mm: f64,
    mount_twist_deg: f64,
    grasp_steps: u32,
    secs_per_step: f64,
}

/// What a row keeps of the physics unless its keys say otherwise: issue 12's 4 Rapier steps
/// per control step, with friction in the relax pass alone (the defaults before issue 15's
/// second round), so that every row keeps its meaning when the defaults change.
const BASE: [(&str, &str); 2] = [("steps_per_control", "4"), ("friction_in_bias_pass", "false")];

fn config(s: &Setting) -> Config {
    let mut text = String::from("[physics]\n");
    for (key, value) in BASE {
        if !s.1.lines().any(|l| l.trim_start().starts_with(key)) {
            text += &format!("{key} = {value}\n");
        }
    }
    text += s.1;
    let mut cfg = Config::from_toml(&text).expect("a valid setting");
    // The scripted grasp drives the arm with stiff PD servos (as tests/robot.rs does).
    cfg.arm.pd_stiffness_nm_rad = [200.0, 300.0, 100.0, 100.0, 30.0, 10.0, 10.0];
    cfg.arm.pd_damping_nms = [5.0, 8.0, 2.0, 2.0, 0.5, 0.2, 0.2];
    cfg
}

fn run(s: &Setting, kind: ObjectKind, posture: usize) -> Run {
    let cfg = config(s);
    let mut w = World::new(&cfg);
    let p = cfg.trials.postures_deg[posture];
    w.reset(&w.config().scene.training_object(kind), &p);
    let plan = ScriptedGrasp::plan(&mut w, p.map(f64::to_radians), &Approach::for_object(kind));
    w.reset(&w.config().scene.training_object(kind), &p);
    let n = (plan.duration_s() / cfg.physics.control_dt_s) as usize;
    let ranges: Vec<[f64; 2]> = w.body.links.iter().map(|l| l.range).collect();
    let mut r = Run {
        hand: Vec::with_capacity(n),
        q: Vec::with_capacity(n),
        close_step: (plan.close_at_s / cfg.physics.control_dt_s) as usize,
        overshoot_deg: 0.0,
        penetration_mm: 0.0,
        mount_error_mm: 0.0,
        mount_twist_deg: 0.0,
        grasp_steps: 0,
        secs_per_step: 0.0,
    };
    let mut q = [0.0; 27];
    let start = Instant::now();
    for i in 0..n {
        let (cmd, theta) = plan.command(i as f64 * cfg.physics.control_dt_s);
        w.step_control(&cmd, theta);
        let c = w.contacts();
        w.joint_angles(&mut q);
        for (qi, rg) in q.iter().zip(&ranges) {
            let over = (rg[0] - qi).max(qi - rg[1]).max(0.0);
            r.overshoot_deg = r.overshoot_deg.max(over.to_degrees());
        }
        r.penetration_mm = r.penetration_mm.max(c.max_penetration_m * 1e3);
        r.mount_error_mm = r.mount_error_mm.max(w.finger_mount_error_m() * 1e3);
        r.mount_twist_deg = r.mount_twist_deg.max(w.finger_mount_twist_rad().to_degrees());
        let elevated = !c.object_table && w.object_bottom_z() >= cfg.scene.table_top_z_m + 0.01;
        if elevated && c.object_hand {
            r.grasp_steps += 1;
        }
        let h = w.hand_barycentre();
        r.hand.push([h.x, h.y, h.z]);
        r.q.push(q);
    }
    r.secs_per_step = start.elapsed().as_secs_f64() / n as f64;
    r
}

/// RMS and max distance (mm) between two hand paths over steps `range`.
fn path_error(a: &Run, b: &Run, range: std::ops::Range<usize>) -> (f64, f64) {
    let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
    for i in range {
        let (Some(p), Some(q)) = (a.hand.get(i), b.hand.get(i)) else { break };
        let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
        sum += d * d;
        max = max.max(d);
        n += 1;
    }
    ((sum / n.max(1) as f64).sqrt() * 1e3, max * 1e3)
}

/// RMS joint-angle difference (deg) of the arm (A..G) and of the hand over steps `range`.
fn joint_error(a: &Run, b: &Run, range: std::ops::Range<usize>) -> (f64, f64) {
    let (mut arm, mut hand, mut n) = (0.0, 0.0, 0usize);
    for i in range {
        let (Some(p), Some(q)) = (a.q.get(i), b.q.get(i)) else { break };
        for j in 0..27 {
            let d = (p[j] - q[j]).to_degrees().powi(2);
            if j < 7 {
                arm += d / 7.0;
            } else {
                hand += d / 20.0;
            }
        }
        n += 1;
    }
    let n = n.max(1) as f64;
    ((arm / n).sqrt(), (hand / n).sqrt())
}

/// Network-driven trials of random genomes (the evaluation's own workload, fast and jerky):
/// per setting, the wall time per control step and how far each trial's outcome is from the
/// reference's.
fn network_section(all: &[Setting], quick: bool) {
    let n_genomes = if quick { 1 } else { 3 };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let probe = Evaluator::new(config(&all[0]), Some(1)).expect("valid config");
    let genes: Vec<u16> = (0..n_genomes * probe.n_params()).map(|_| rng.random()).collect();
    let outcomes = |s: &Setting| {
        let mut cfg = config(s);
        cfg.arm.pd_stiffness_nm_rad = Config::default().arm.pd_stiffness_nm_rad;
        cfg.arm.pd_damping_nms = Config::default().arm.pd_damping_nms;
        let ev = Evaluator::new(cfg.clone(), Some(1)).expect("valid config");
        let t = Instant::now();
        let out = ev
            .evaluate(Population::Genes(&genes), n_genomes, Request::default())
            .expect("valid genomes")
            .remove(0)
            .outcomes;
        let steps = (out.len() * cfg.trials.steps) as f64;
        (out, t.elapsed().as_secs_f64() / steps * 1e6)
    };
    let (reference, _) = outcomes(&all[0]);
    println!(
        "\nNetwork-driven trials: {n_genomes} random genomes x 18 trials with muscles. Reach: \
         the trial's mean reach term per scored step (eq. 3, in [0, 1]); its difference from \
         the reference's, over the trials in which neither knocked the object off the table.\n"
    );
    println!(
        "| setting | us/control step | mean / max reach difference | objects knocked off (ref) |"
    );
    println!("|---|---|---|---|");
    for s in all {
        let (out, us) = outcomes(s);
        let scored = (probe.config().trials.steps - probe.config().trials.score_from_step) as f64;
        let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
        for (o, r) in out.iter().zip(&reference) {
            if o.fell || r.fell {
                continue;
            }
            let d = (o.reach - r.reach).abs() / scored;
            sum += d;
            max = max.max(d);
            n += 1;
        }
        let fell = out.iter().filter(|o| o.fell).count();
        let fell_ref = reference.iter().filter(|o| o.fell).count();
        println!(
            "| {} | {us:.0} | {:.4} / {:.4} | {fell} ({fell_ref}) |",
            s.0,
            sum / n.max(1) as f64,
            max
        );
    }
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    // The reference: one multibody, 4 Rapier steps per control step x 2 substeps x 32 PGS
    // iterations, with CCD; every row keeps the default contact model (300 Hz) unless it
    // says otherwise.
    let reference: Setting = (
        "one 4x2x32 (reference)",
        "articulation = \"one\"\nsteps_per_control = 4\nsubsteps = 2\npgs_iterations = 32\nccd = true",
    );
    let split_reference: Setting = (
        "split 4x2x32",
        "articulation = \"split\"\nsteps_per_control = 4\nsubsteps = 2\npgs_iterations = 32\nccd = true\nfinger_root_armature = 0.0",
    );
    let mut settings: Vec<Setting> = vec![
        ("one 4x1x4 (default before issue 15)", "articulation = \"one\"\npgs_iterations = 4"),
        ("one 1x1x8 (default before issue 12)", "articulation = \"one\"\nsteps_per_control = 1\npgs_iterations = 8"),
        ("one 1x1x8, CCD", "articulation = \"one\"\nsteps_per_control = 1\npgs_iterations = 8\nccd = true"),
        (
            "one 1x1x8, contacts 30 Hz",
            "articulation = \"one\"\nsteps_per_control = 1\npgs_iterations = 8\ncontact_natural_frequency = 30.0",
        ),
        ("one 1x1x16", "articulation = \"one\"\nsteps_per_control = 1\npgs_iterations = 16"),
        ("one 1x2x8", "articulation = \"one\"\nsteps_per_control = 1\nsubsteps = 2\npgs_iterations = 8"),
        ("one 1x3x8", "articulation = \"one\"\nsteps_per_control = 1\nsubsteps = 3\npgs_iterations = 8"),
        ("one 1x4x4", "articulation = \"one\"\nsteps_per_control = 1\nsubsteps = 4\npgs_iterations = 4"),
        ("one 2x1x8", "articulation = \"one\"\nsteps_per_control = 2\npgs_iterations = 8"),
        ("one 3x1x8", "articulation = \"one\"\nsteps_per_control = 3\npgs_iterations = 8"),
        ("one 4x1x8", "articulation = \"one\"\npgs_iterations = 8"),
        ("one 4x1x4, contacts 30 Hz", "articulation = \"one\"\ncontact_natural_frequency = 30.0\npgs_iterations = 4"),
        ("one 1x4x1 (first default)", "articulation = \"one\"\nsteps_per_control = 1\nsubsteps = 4\npgs_iterations = 1"),
        (
            "split 1x1x16, CCD",
            "articulation = \"split\"\nsteps_per_control = 1\nccd = true\npgs_iterations = 16\nfinger_root_armature = 0.0",
        ),
        ("split 1x1x8", "articulation = \"split\"\nsteps_per_control = 1\npgs_iterations = 8\nfinger_root_armature = 0.0"),
        ("split 4x1x4", "articulation = \"split\"\nfinger_root_armature = 0.0\npgs_iterations = 4"),
        ("split 4x2x4", "articulation = \"split\"\nsubsteps = 2\nfinger_root_armature = 0.0\npgs_iterations = 4"),
        // Issue 15's levers for the split articulation: a heavier finger root, extra solver
        // substeps for the robot's island.
        (
            "split 4x1x4, root armature 3e-5",
            "articulation = \"split\"\nfinger_root_armature = 0.00003\npgs_iterations = 4",
        ),
        (
            "split 4x1x4, root armature 5e-5",
            "articulation = \"split\"\nfinger_root_armature = 0.00005\npgs_iterations = 4",
        ),
        (
            "split 4x1x4, root armature 2e-4",
            "articulation = \"split\"\nfinger_root_armature = 0.0002\npgs_iterations = 4",
        ),
        (
            "split 4x1x4, root armature 1e-4",
            "articulation = \"split\"\nfinger_root_armature = 0.0001\npgs_iterations = 4",
        ),
        (
            "split 4x1x8, root armature 1e-4 (previous default)",
            "articulation = \"split\"\npgs_iterations = 8\nfinger_root_armature = 0.0001",
        ),
        (
            "split 4x1x6, root armature 1e-4",
            "articulation = \"split\"\npgs_iterations = 6\nfinger_root_armature = 0.0001",
        ),
        (
            "split 4x1x4, root armature 1e-3",
            "articulation = \"split\"\nfinger_root_armature = 0.001\npgs_iterations = 4",
        ),
        (
            "split 4x1x4, root armature 1e-2",
            "articulation = \"split\"\nfinger_root_armature = 0.01\npgs_iterations = 4",
        ),
        (
            "split 4x1x4, root armature 3e-4",
            "articulation = \"split\"\nfinger_root_armature = 0.0003\npgs_iterations = 4",
        ),
        (
            "split 3x1x4, root armature 1e-4",
            "articulation = \"split\"\nsteps_per_control = 3\nfinger_root_armature = 0.0001\npgs_iterations = 4",
        ),
        (
            "split 2x1x8, root armature 1e-4",
            "articulation = \"split\"\nsteps_per_control = 2\npgs_iterations = 8\nfinger_root_armature = 0.0001",
        ),
        (
            "split 4x1x4, +1 solver iteration",
            "articulation = \"split\"\nadditional_solver_iterations = 1\nfinger_root_armature = 0.0\npgs_iterations = 4",
        ),
        (
            "split 4x1x4, +3 solver iterations",
            "articulation = \"split\"\nadditional_solver_iterations = 3\nfinger_root_armature = 0.0\npgs_iterations = 4",
        ),
        (
            "split 4x1x4, root armature 1e-3, +1 solver iteration",
            "articulation = \"split\"\nfinger_root_armature = 0.001\nadditional_solver_iterations = 1\npgs_iterations = 4",
        ),
        // Issue 15, second round: friction in the biased pass too, at fewer Rapier steps.
        (
            "split 4x1x8, root armature 1e-4, bias friction",
            "articulation = \"split\"\npgs_iterations = 8\nfinger_root_armature = 0.0001\nfriction_in_bias_pass = true",
        ),
        (
            "split 2x1x8, root armature 1e-4, bias friction",
            "articulation = \"split\"\nsteps_per_control = 2\npgs_iterations = 8\nfinger_root_armature = 0.0001\nfriction_in_bias_pass = true",
        ),
        (
            "split 1x1x8, root armature 1e-4, bias friction",
            "articulation = \"split\"\nsteps_per_control = 1\npgs_iterations = 8\nfinger_root_armature = 0.0001\nfriction_in_bias_pass = true",
        ),
        (
            "split 1x1x16, root armature 1e-4, bias friction",
            "articulation = \"split\"\nsteps_per_control = 1\npgs_iterations = 16\nfinger_root_armature = 0.0001\nfriction_in_bias_pass = true",
        ),
        (
            "split 1x1x4, root armature 1e-4, bias friction",
            "articulation = \"split\"\nsteps_per_control = 1\npgs_iterations = 4\nfinger_root_armature = 0.0001\nfriction_in_bias_pass = true",
        ),
        (
            "split 1x1x8, bias friction",
            "articulation = \"split\"\nsteps_per_control = 1\npgs_iterations = 8\nfinger_root_armature = 0.0\nfriction_in_bias_pass = true",
        ),
        (
            "split 1x1x8, root armature 1e-3, bias friction",
            "articulation = \"split\"\nsteps_per_control = 1\npgs_iterations = 8\nfinger_root_armature = 0.001\nfriction_in_bias_pass = true",
        ),
        (
            "split 1x1x32, root armature 1e-3, bias friction",
            "articulation = \"split\"\nsteps_per_control = 1\npgs_iterations = 32\nfinger_root_armature = 0.001\nfriction_in_bias_pass = true",
        ),
        (
            "one 1x1x4, bias friction",
            "articulation = \"one\"\nsteps_per_control = 1\npgs_iterations = 4\nfriction_in_bias_pass = true",
        ),
        (
            "one 1x1x16, bias friction (default)",
            "articulation = \"one\"\nsteps_per_control = 1\npgs_iterations = 16\nfriction_in_bias_pass = true",
        ),
        (
            "one 2x1x8, bias friction",
            "articulation = \"one\"\nsteps_per_control = 2\npgs_iterations = 8\nfriction_in_bias_pass = true",
        ),
        (
            "one 1x1x8, bias friction",
            "articulation = \"one\"\nsteps_per_control = 1\npgs_iterations = 8\nfriction_in_bias_pass = true",
        ),
        (
            "one 4x2x32, bias friction",
            "articulation = \"one\"\nsteps_per_control = 4\nsubsteps = 2\npgs_iterations = 32\nccd = true\nfriction_in_bias_pass = true",
        ),
    ];
    // `--only TEXT`: just the settings whose label contains TEXT, or one of `A|B|..` (and the
    // references).
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--only") {
        let text = args.get(i + 1).expect("--only TEXT");
        settings.retain(|s| text.split('|').any(|t| s.0.contains(t)));
    }
    let postures: &[usize] = if quick { &[4] } else { &[0, 4, 8, 13, 17] };
    let cases: Vec<(ObjectKind, usize)> = [ObjectKind::Sphere, ObjectKind::Cylinder]
        .iter()
        .flat_map(|&k| postures.iter().map(move |&p| (k, p)))
        .collect();
    let refs: Vec<Run> = cases.iter().map(|&(k, p)| run(&reference, k, p)).collect();
    let split_refs: Vec<Run> = cases.iter().map(|&(k, p)| run(&split_reference, k, p)).collect();
    println!(
        "Reference: `{}`. {} scripted trials (sphere and cylinder from postures {:?}); errors \
         are of the hand's barycentre, per control step.\n",
        reference.0,
        cases.len(),
        postures
    );
    println!(
        "| setting (steps x substeps x PGS) | us/control step | reach RMS / max (mm) | \
         whole trial RMS (mm) | reach RMS vs own-articulation reference (mm) | \
         reach arm / hand joint RMS (deg) | \
         max limit overshoot (deg) | max penetration (mm) | finger mount gap (mm) / twist (deg) | \
         grasp steps (ref) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut all = vec![reference, split_reference];
    all.extend(settings);
    for s in &all {
        let runs: Vec<Run> = cases.iter().map(|&(k, p)| run(s, k, p)).collect();
        let m = runs.len() as f64;
        let (mut reach_rms, mut reach_max, mut whole_rms, mut own_rms) = (0.0, 0.0f64, 0.0, 0.0);
        let (mut arm_rms, mut hand_rms) = (0.0, 0.0);
        let own = match config(s).physics.articulation {
            Articulation::One => &refs,
            Articulation::Split => &split_refs,
        };
        for ((r, f), o) in runs.iter().zip(&refs).zip(own) {
            let (rms, max) = path_error(r, f, 0..f.close_step);
            let (w, _) = path_error(r, f, 0..f.hand.len());
            reach_rms += rms / m;
            reach_max = reach_max.max(max);
            whole_rms += w / m;
            own_rms += path_error(r, o, 0..o.close_step).0 / m;
            let (a, h) = joint_error(r, f, 0..f.close_step);
            arm_rms += a / m;
            hand_rms += h / m;
        }
        let us = runs.iter().map(|r| r.secs_per_step).sum::<f64>() / m * 1e6;
        let over = runs.iter().map(|r| r.overshoot_deg).fold(0.0, f64::max);
        let pen = runs.iter().map(|r| r.penetration_mm).fold(0.0, f64::max);
        let gap = runs.iter().map(|r| r.mount_error_mm).fold(0.0, f64::max);
        let twist = runs.iter().map(|r| r.mount_twist_deg).fold(0.0, f64::max);
        let grasp: u32 = runs.iter().map(|r| r.grasp_steps).sum();
        let grasp_ref: u32 = refs.iter().map(|r| r.grasp_steps).sum();
        println!(
            "| {} | {us:.0} | {reach_rms:.2} / {reach_max:.2} | {whole_rms:.2} | {own_rms:.2} | \
             {arm_rms:.2} / {hand_rms:.2} | \
             {over:.2} | {pen:.2} | {gap:.3} / {twist:.1} | {grasp} ({grasp_ref}) |",
            s.0
        );
    }
    network_section(&all, quick);
}
