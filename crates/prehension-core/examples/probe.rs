use prehension_core::{config::*, world::*};
fn main() {
    let cfg = Config::default();
    let mut w = World::new(&cfg);
    println!("mass {}", w.body.total_mass_kg());
    for l in &w.body.links { println!("{:28} {:.2} g", l.name, l.mass_kg*1000.0); }
    w.reset(ObjectKind::Sphere, &[0.0, 40.0, 0.0, -60.0, 0.0, 0.0, 0.0]);
    let mut q = [0.0; 27];
    w.joint_angles(&mut q);
    println!("q0 {:?}", &q[..7].iter().map(|x| x.to_degrees()).collect::<Vec<_>>());
    println!("hand {:?} obj {:?}", w.hand_barycentre(), w.object_position());
    let t = std::time::Instant::now();
    for s in 0..300 {
        w.step_control(&ArmCommand::Muscles([0.0; 14]), [0.0, 0.0]);
        if s % 50 == 0 {
            w.joint_angles(&mut q);
            println!("t={:.2} q {:?} finite {}", w.time_s(), q[..7].iter().map(|x| (x.to_degrees()*10.0).round()/10.0).collect::<Vec<_>>(), w.is_finite());
            println!("   contacts {:?} obj {:?}", w.contacts(), w.object_position());
        }
    }
    println!("elapsed per step {:?}", t.elapsed() / 300);
}
