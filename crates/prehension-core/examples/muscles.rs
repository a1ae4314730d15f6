use prehension_core::{config::*, world::*};
fn run(w: &mut World, start: [f64; 7], act: [f64; 14], n: usize) -> [f64; 27] {
    w.reset(ObjectKind::Sphere, &start);
    let mut q = [0.0; 27];
    let mut worst: f64 = 0.0;
    for _ in 0..n {
        w.step_control(&ArmCommand::Muscles(act), [0.0, 0.0]);
        w.joint_angles(&mut q);
        for j in 0..7 {
            let r = w.body.links[j].range;
            worst = worst.max(r[0] - q[j]).max(q[j] - r[1]);
        }
    }
    println!("  finite {} worst excess {:.2} deg", w.is_finite(), worst.to_degrees());
    q
}
fn main() {
    let cfg = Config::from_toml(&std::env::var("CFG").unwrap_or_default()).unwrap();
    println!("torque scale {:?}", cfg.arm.torque_scale_nm);
    let mut w = World::new(&cfg);
    let q = run(&mut w, [-10.0, 45.0, 0.0, -70.0, 0.0, 0.0, 0.0], [0.0; 14], 300);
    println!("inactive -> {:?}", q[..7].iter().map(|x| x.to_degrees().round()).collect::<Vec<_>>());
    for act in [[0.5; 14], [0.3, 0.6, 0.7, 0.2, 0.5, 0.5, 0.2, 0.8, 0.5, 0.5, 0.6, 0.4, 0.5, 0.5]] {
        for start in [[-10.0, 45.0, 0.0, -70.0, 0.0, 0.0, 0.0], [5.0, 25.0, 0.0, -100.0, 45.0, 0.0, 0.0]] {
            let q = run(&mut w, start, act, std::env::var("N").map(|s| s.parse().unwrap()).unwrap_or(200));
            println!("act -> {:?}", q[..7].iter().map(|x| (x.to_degrees()*10.0).round()/10.0).collect::<Vec<_>>());
        }
    }
}
