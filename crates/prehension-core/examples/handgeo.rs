//! Prints fingertip and thumb-tip positions in the palm's frame for several hand closures.
use prehension_core::{body::Shape, config::*, world::*};
fn tip(w: &World, i: usize, q: &[f64; 27]) -> [f64; 3] {
    let _ = q;
    let poses: Vec<_> = w.link_poses().collect();
    let palm = poses[6];
    let l = &w.body.links[i];
    let Shape::Cuboid { centre, half, rot_y } = l.shapes[0] else { panic!() };
    // box long axis: x rotated by rot_y (thumb) or z (fingers)
    let (c, s) = (rot_y.cos(), rot_y.sin());
    let ax = if i >= 23 { [c * half[0], 0.0, -s * half[0]] } else { [0.0, 0.0, -half[2]] };
    let p0 = [
        centre[0] + ax[0] - l.anchor[0],
        centre[1] + ax[1] - l.anchor[1],
        centre[2] + ax[2] - l.anchor[2],
    ];
    let p = palm.inverse() * (poses[i] * prehension_core::world::vec3(p0));
    [(p.x * 1000.0).round(), (p.y * 1000.0).round(), (p.z * 1000.0).round()]
}
fn main() {
    for rest in [60.0, 75.0, 90.0] {
        let mut cfg = Config::from_toml(&std::env::var("CFG").unwrap_or_default()).unwrap();
        cfg.body.thumb_rest_angle_deg = rest;
        let mut w = World::new(&cfg);
        w.reset(&w.config().scene.training_object(ObjectKind::Sphere), &[0.0; 7]);
        println!("rest {rest} (palm-local mm: across, normal, along(-))");
        for th in [0.0f64, -20.0, -40.0, -60.0, -90.0] {
            let mut t = [None; 27];
            prehension_core::hand::joint_targets(
                &w.body,
                &cfg.hand,
                th.to_radians(),
                th.to_radians(),
                &mut t,
            );
            let mut q = [0.0; 27];
            for i in 7..27 {
                q[i] = t[i].unwrap();
            }
            w.set_joint_angles(&q);
            println!(
                "  th {th:4}: index tip {:?} pinky tip {:?} thumb mpb tip {:?} thumb tip {:?}",
                tip(&w, 10, &q),
                tip(&w, 22, &q),
                tip(&w, 25, &q),
                tip(&w, 26, &q)
            );
        }
    }
}
