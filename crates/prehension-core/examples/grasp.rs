//! Scripted grasp harness: `cargo run --release --example grasp [cyl] [posture] [tilt across along gap]`.
use prehension_core::{config::*, script::*, world::*};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kind = if args.get(1).map(|s| s.as_str()) == Some("cyl") {
        ObjectKind::Cylinder
    } else {
        ObjectKind::Sphere
    };
    let posture: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(4);
    let mut ap = Approach::for_object(kind);
    let f = |i: usize| args.get(i).and_then(|s| s.parse::<f64>().ok());
    if let Some(x) = f(3) {
        ap.tilt_rad = x;
    }
    if let Some(x) = f(4) {
        ap.across_m = x;
    }
    if let Some(x) = f(5) {
        ap.along_m = x;
    }
    if let Some(x) = f(6) {
        ap.gap_m = x;
    }
    if let Some(x) = f(7) {
        ap.close_s = x;
    }
    if let Ok(d) = std::env::var("DOWN") {
        ap.palm_down = d == "1";
    }
    let mut cfg = Config::from_toml(&std::env::var("CFG").unwrap_or_default())
        .unwrap_or_else(|e| panic!("{e}"));
    cfg.arm.pd_stiffness_nm_rad = [200.0, 300.0, 100.0, 100.0, 30.0, 10.0, 10.0];
    cfg.arm.pd_damping_nms = [5.0, 8.0, 2.0, 2.0, 0.5, 0.2, 0.2];
    let mut w = World::new(&cfg);
    let p = cfg.trials.postures_deg[posture];
    let start = p.map(|d: f64| d.to_radians());
    w.reset(&w.config().scene.training_object(kind), &p);
    let s = ScriptedGrasp::plan(&mut w, start, &ap);
    println!("ik error {:.4}", s.ik_error_m);
    for (t, q) in &s.keys {
        println!(
            "key t={t} {:?}",
            q.iter().map(|x| (x.to_degrees() * 10.0).round() / 10.0).collect::<Vec<_>>()
        );
    }
    w.reset(&w.config().scene.training_object(kind), &p);
    let n = (s.duration_s() / 0.01) as usize;
    let mut q = [0.0; 27];
    let mut grasp_steps = 0;
    for i in 0..n {
        let t = i as f64 * 0.01;
        let (cmd, th) = s.command(t);
        w.step_control(&cmd, th);
        let c = w.contacts();
        let elevated = !c.object_table && w.object_bottom_z() >= cfg.scene.table_top_z_m + 0.01;
        if elevated && c.object_hand {
            grasp_steps += 1;
        }
        if i % 25 == 0 {
            w.joint_angles(&mut q);
            let o = w.object_position();
            let h = w.hand_barycentre();
            if let ArmCommand::Targets(tg) = cmd {
                println!(
                    "   arm q {:?} target {:?}",
                    q[..7].iter().map(|x| x.to_degrees().round()).collect::<Vec<_>>(),
                    tg.iter().map(|x| x.to_degrees().round()).collect::<Vec<_>>()
                );
            }
            println!("t={:.2} obj=({:.3},{:.3},{:.3}) hand=({:.3},{:.3},{:.3}) touch={:?} oh={} ot={} pen={:.4} fing={:.0} th={:.0},{:.0},{:.0},{:.0}", t, o.x,o.y,o.z, h.x,h.y,h.z, c.counts, c.object_hand, c.object_table, c.max_penetration_m, q[9].to_degrees(), q[23].to_degrees(), q[24].to_degrees(), q[25].to_degrees(), q[26].to_degrees());
        }
    }
    println!("grasp steps {grasp_steps} finite {}", w.is_valid());
}
