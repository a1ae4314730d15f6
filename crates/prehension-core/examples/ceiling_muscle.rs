//! Prototype: the ceiling approaches with the arm driven by the muscles (activations whose
//! static torque at the planned angle is a preload integrated from the error, co-contraction
//! `C`, integral gains scaled by `KI`; `V=1` prints the joints every 25 steps):
//! `cargo run --release -p prehension-core --example ceiling_muscle [trial]`.
//!
//! Finding (issue 12): it does not follow the PD plans. The joints lag by 20-26 degrees
//! whatever the co-contraction (0.3-0.6) and integral gain (0.05-0.2): the plans put the
//! forearm twist at 80 degrees, where the stretched antagonist's passive force exceeds
//! what the agonist can pull, and the activations saturate. No trial grasped. The ceiling
//! is therefore a PD arm's (`script::SCRIPT_PD_STIFFNESS`); a muscle-driven ceiling needs
//! approaches planned inside the muscles' reach.
use prehension_core::{config::*, muscle::HillMuscle, script::*, trial::*, world::*};
fn main() {
    let c: f64 = std::env::var("C").ok().and_then(|s| s.parse().ok()).unwrap_or(0.3);
    let kscale: f64 = std::env::var("KI").ok().and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let only: Option<usize> = std::env::args().nth(1).and_then(|s| s.parse().ok());
    let cfg = Config::default();
    let m = HillMuscle::new(&cfg.muscle);
    let ki = [30.0, 60.0, 15.0, 15.0, 3.0, 1.0, 1.0].map(|k: f64| k * kscale);
    let mut w = World::new(&cfg);
    let mut total = 0.0;
    for t in 0..18 {
        if only.is_some_and(|o| o != t) {
            continue;
        }
        let (posture, object) = trial_setup(&cfg, t);
        w.reset(&object, &posture);
        let plan = ScriptedGrasp::plan(
            &mut w,
            posture.map(f64::to_radians),
            &ceiling_approach(t).unwrap(),
        );
        w.reset(&object, &posture);
        let mut pre = [0.0; 7];
        let mut q = [0.0; 27];
        let (mut score, mut gs, mut first, mut err_max) = (0.0, 0, None, 0.0f64);
        for step in 0..400 {
            let (cmd, theta) = plan.command(step as f64 * 0.01);
            let ArmCommand::Targets(tg) = cmd else { unreachable!() };
            w.joint_angles(&mut q);
            let mut act = [0.0; 14];
            for j in 0..7 {
                let r = w.body.links[j].range;
                let e = tg[j] - q[j];
                if step > 20 {
                    err_max = err_max.max(e.abs());
                }
                let peak = cfg.muscle.t_max[j] * cfg.arm.torque_scale_nm[j];
                pre[j] = (pre[j] + ki[j] * e * 0.01).clamp(-peak, peak);
                let x = tg[j].clamp(r[0], r[1]);
                let (xa, _) = m.agonist_length(x, r[0], r[1]);
                let (xn, _) = m.antagonist_length(x, r[0], r[1]);
                let tm = cfg.muscle.t_max[j];
                let (aa, an) = (m.active(1.0, tm, xa), m.active(1.0, tm, xn));
                let (pa, pn) = (m.passive(tm, xa), m.passive(tm, xn));
                let d = (pre[j] / cfg.arm.torque_scale_nm[j] - c * (an - aa) - (pn - pa))
                    / (an + aa).max(1e-9);
                act[2 * j] = (c - d).clamp(0.0, 1.0);
                act[2 * j + 1] = (c + d).clamp(0.0, 1.0);
            }
            if std::env::var("V").is_ok() && step % 25 == 0 {
                println!(
                    "{step} q {:?} tg {:?} pre {:?}",
                    q[..7].iter().map(|x| (x.to_degrees()) as i32).collect::<Vec<_>>(),
                    tg.iter().map(|x| x.to_degrees() as i32).collect::<Vec<_>>(),
                    pre.iter().map(|x| (x * 100.0).round() / 100.0).collect::<Vec<_>>()
                );
            }
            w.step_control(&ArmCommand::Muscles(act), theta);
            let cts = w.contacts();
            let g = is_grasp(&w, &cts, &cfg);
            if g && first.is_none() {
                first = Some(step);
            }
            if step >= 200 {
                let dist = (w.object_position() - w.hand_barycentre()).length();
                score += reach_term(dist, 0.25) + if g { 500.0 } else { 0.0 };
                if g {
                    gs += 1;
                }
            }
        }
        let f = score / fitness_norm(&cfg);
        total += f;
        println!("trial {t:2} {} first {first:?} grasp {gs} F {f:.4} max arm error after 0.2 s {:.1} deg", object.name, err_max.to_degrees());
    }
    println!("F {total:.4}");
}
