use prehension_core::{config::*, world::*, script::*};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kind = if args.get(1).map(|s| s.as_str()) == Some("cyl") { ObjectKind::Cylinder } else { ObjectKind::Sphere };
    let mut cfg = Config::default();
    cfg.arm.pd_stiffness_nm_rad = [200.0, 300.0, 100.0, 100.0, 30.0, 10.0, 10.0];
    cfg.arm.pd_damping_nms = [5.0, 8.0, 2.0, 2.0, 0.5, 0.2, 0.2];
    let mut w = World::new(&cfg);
    let start = cfg.trials.postures_deg[4].map(|d: f64| d.to_radians());
    w.reset(kind, &cfg.trials.postures_deg[4]);
    let s = ScriptedGrasp::plan(&mut w, start, 0.08);
    for (t, q) in &s.keys { println!("key t={t} {:?}", q.iter().map(|x| (x.to_degrees()*10.0).round()/10.0).collect::<Vec<_>>()); }
    w.reset(kind, &cfg.trials.postures_deg[4]);
    let n = (s.duration_s() / 0.01) as usize;
    let mut q = [0.0; 27];
    let mut grasp_steps = 0;
    for i in 0..n {
        let t = i as f64 * 0.01;
        let (cmd, th) = s.command(t);
        w.step_control(&cmd, th);
        let c = w.contacts();
        let elevated = !c.object_table && w.object_bottom_z() >= cfg.scene.table_top_z_m + 0.01;
        if elevated && c.object_hand { grasp_steps += 1; }
        if i % 20 == 0 {
            w.joint_angles(&mut q);
            let o = w.object_position();
            let h = w.hand_barycentre();
            println!("t={:.2} obj=({:.3},{:.3},{:.3}) hand=({:.3},{:.3},{:.3}) touch={:?} oh={} ot={} pen={:.4} fing={:.0} th={:.0},{:.0},{:.0},{:.0}", t, o.x,o.y,o.z, h.x,h.y,h.z, c.counts, c.object_hand, c.object_table, c.max_penetration_m, q[9].to_degrees(), q[23].to_degrees(), q[24].to_degrees(), q[25].to_degrees(), q[26].to_degrees());
        }
    }
    println!("grasp steps {grasp_steps} finite {}", w.is_finite());
}
