//! Building the Rapier sets of one scene: the robot, the table, the torso and the object.

use super::*;
use crate::config::SceneConfig;

fn ellipsoid_points(radii: V3, centre: Vector) -> Vec<Vector> {
    let (n_lat, n_lon) = (6, 10);
    let mut pts = Vec::with_capacity(n_lat * n_lon + 2);
    pts.push(centre + Vector::new(0.0, 0.0, radii[2]));
    pts.push(centre - Vector::new(0.0, 0.0, radii[2]));
    for i in 1..=n_lat {
        let th = std::f64::consts::PI * i as f64 / (n_lat + 1) as f64;
        for j in 0..n_lon {
            let ph = 2.0 * std::f64::consts::PI * j as f64 / n_lon as f64;
            pts.push(
                centre
                    + Vector::new(
                        radii[0] * th.sin() * ph.cos(),
                        radii[1] * th.sin() * ph.sin(),
                        radii[2] * th.cos(),
                    ),
            );
        }
    }
    pts
}

/// Collider for `shape`, positioned relative to a body whose origin is `origin` (zero posture,
/// identity orientation), with mass `mass`.
fn collider_for(shape: &Shape, origin: V3, mass: f64, friction: f64) -> ColliderBuilder {
    let o = vec3(origin);
    let b = match shape {
        Shape::Ball { centre, radius } => {
            ColliderBuilder::ball(*radius).translation(vec3(*centre) - o)
        }
        Shape::Capsule { a, b, radius } => {
            ColliderBuilder::capsule_from_endpoints(vec3(*a) - o, vec3(*b) - o, *radius)
        }
        Shape::Cuboid { centre, half, rot_y } => ColliderBuilder::cuboid(half[0], half[1], half[2])
            .position(Pose::from_parts(vec3(*centre) - o, Rotation::from_rotation_y(*rot_y))),
        Shape::Ellipsoid { centre, radii } => {
            ColliderBuilder::convex_hull(&ellipsoid_points(*radii, vec3(*centre) - o))
                .expect("an ellipsoid's points span a volume")
        }
    };
    // Mass properties computed once here: with `.mass(m)` Rapier integrates the shape again
    // (a triangle mesh for the hulls) whenever a copied template's bodies are first stepped.
    let props = b.clone().mass(mass).build().mass_properties();
    b.mass_properties(props).friction(friction)
}

/// An object's collider (no mass yet), the height of its centre above the table, its start
/// orientation and its volume.
fn object_collider(spec: &ObjectSpec) -> (ColliderBuilder, f64, Rotation, f64) {
    let z = &spec.size_m;
    let upright = Rotation::IDENTITY;
    // Rapier's cylinders and capsules lie along y.
    let y_to_z = Rotation::from_rotation_x(std::f64::consts::FRAC_PI_2);
    let shape = match spec.shape {
        ShapeKind::Sphere => ColliderBuilder::ball(z[0]),
        ShapeKind::Cylinder => {
            let border = 0.002f64.min(z[0] * 0.25);
            ColliderBuilder::round_cylinder(z[1] / 2.0 - border, z[0] - border, border)
        }
        ShapeKind::Box => ColliderBuilder::cuboid(z[0] / 2.0, z[1] / 2.0, z[2] / 2.0),
        ShapeKind::Capsule => ColliderBuilder::capsule_y(z[1] / 2.0 - z[0], z[0]),
        ShapeKind::Ellipsoid => {
            ColliderBuilder::convex_hull(&ellipsoid_points([z[0], z[1], z[2]], Vector::ZERO))
                .expect("an ellipsoid's points span a volume")
        }
    };
    let rot = if spec.shape == ShapeKind::Cylinder { y_to_z } else { upright };
    (shape, spec.rest_half_height(), rot, spec.volume())
}

/// The scene of `cfg` with `object` on the table at `scene.object_xy_m`.
///
/// The order of insertions into Rapier's sets is part of the model: handles, and so the
/// solver's order of work, follow it. The mount, the robot's links and their colliders, the
/// finger roots, the table, the torso, then the object.
pub(super) fn build(cfg: &Config, body: &ArmHand, object: &ObjectSpec) -> (Sets, Layout) {
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();

    let mount = bodies.insert(RigidBodyBuilder::fixed().can_sleep(false));
    let (links, touch_of_collider) =
        robot_links(body, cfg.physics.robot_friction, &mut bodies, &mut colliders);
    let mut mbs = robot_joints(body, mount, &links);
    let ids = robot_dof_indices(&links, &mut mbs, &bodies);
    set_robot_damping(cfg, body, &ids, &mut mbs);
    let (table, torso) = table_and_torso(&cfg.scene, &mut bodies, &mut colliders);
    let (object_body, object_collider) =
        place_object(&cfg.scene, object, &mut bodies, &mut colliders);

    let sets = Sets {
        islands: IslandManager::new(),
        broad_phase: BroadPhaseBvh::new(),
        narrow_phase: NarrowPhase::new(),
        bodies,
        colliders,
        impulse_joints: ImpulseJointSet::new(),
        multibody_joints: mbs,
        soft_bodies: SoftBodySet::new(),
        ccd: CCDSolver::new(),
    };
    let layout = Layout {
        mount,
        links,
        robot: ids.robot,
        link_ids: ids.link_ids,
        dof_index: ids.dof_index,
        table,
        torso,
        object_body,
        object_collider,
        touch_of_collider,
    };
    (sets, layout)
}

/// Inserts one dynamic body per link of `body` and its colliders (mass shared among a link's
/// shapes by volume); returns the link bodies and the touch sensor of each collider slot
/// (`NOT_ROBOT` for arm colliders and for slots that are not the robot's).
fn robot_links(
    body: &ArmHand,
    friction: f64,
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
) -> (Vec<RigidBodyHandle>, Vec<u8>) {
    // The robot never collides with itself (besides the multibody's own self-contacts off):
    // one group for every robot collider.
    let robot_groups =
        InteractionGroups::new(Group::GROUP_1, !Group::GROUP_1, InteractionTestMode::And);
    let mut links = Vec::with_capacity(N_DOFS);
    let mut touch_of_collider = Vec::new();
    let set_touch = |h: ColliderHandle, t: u8, tc: &mut Vec<u8>| {
        let slot = h.0.into_raw_parts().0 as usize;
        if tc.len() <= slot {
            tc.resize(slot + 1, NOT_ROBOT);
        }
        tc[slot] = t;
    };
    for link in &body.links {
        let rb = bodies
            .insert(RigidBodyBuilder::dynamic().translation(vec3(link.anchor)).can_sleep(false));
        let volume: f64 = link.shapes.iter().map(Shape::volume).sum();
        for s in &link.shapes {
            let mass = link.mass_kg * s.volume() / volume;
            let h = colliders.insert_with_parent(
                collider_for(s, link.anchor, mass, friction).collision_groups(robot_groups),
                rb,
                bodies,
            );
            let t = match link.touch {
                TouchPart::Sensor(k) => k as u8,
                TouchPart::Arm => NOT_ROBOT - 1,
            };
            set_touch(h, t, &mut touch_of_collider);
        }
        links.push(rb);
    }
    // Arm colliders are robot parts but feed no sensor: drop them from the map (the touch
    // scan only needs hand parts; arm-table contacts are not "hand" contacts).
    for t in touch_of_collider.iter_mut() {
        if *t == NOT_ROBOT - 1 {
            *t = NOT_ROBOT;
        }
    }
    (links, touch_of_collider)
}

/// Joins every link to its parent (the fixed `mount` for the root) with a revolute joint:
/// the arm and hand as one multibody.
fn robot_joints(
    body: &ArmHand,
    mount: RigidBodyHandle,
    links: &[RigidBodyHandle],
) -> MultibodyJointSet {
    let mut mbs = MultibodyJointSet::new();
    for (i, link) in body.links.iter().enumerate() {
        let parent_anchor = link.parent.map(|p| body.links[p].anchor).unwrap_or([0.0; 3]);
        let parent = link.parent.map(|p| links[p]).unwrap_or(mount);
        let axis = vec3(link.axis).normalize();
        let joint = RevoluteJointBuilder::new(axis)
            .local_anchor1(vec3(link.anchor) - vec3(parent_anchor))
            .local_anchor2(Vector::ZERO)
            .limits(link.range)
            .build();
        // No motor (a builder's default): every actuator is an implicit spring and damper
        // (`apply_actuators`).
        mbs.insert(parent, links[i], joint, true).expect("a tree joint is accepted");
    }
    mbs
}

/// Where each DOF lives in the robot's multibody (the fields of [`Layout`] of the same names).
struct DofIndices {
    robot: MultibodyIndex,
    link_ids: Vec<usize>,
    dof_index: Vec<usize>,
}

/// Finds the robot's multibody, turns its self-contacts off, resolves its root and returns
/// each DOF's link id and generalized index.
fn robot_dof_indices(
    links: &[RigidBodyHandle],
    mbs: &mut MultibodyJointSet,
    bodies: &RigidBodySet,
) -> DofIndices {
    let robot = mbs.rigid_body_link(links[0]).expect("robot link").multibody;
    let link_ids: Vec<usize> =
        links.iter().map(|&h| mbs.rigid_body_link(h).expect("robot link").id).collect();
    let mb = mbs.get_multibody_mut(robot).expect("robot");
    mb.set_self_contacts_enabled(false);
    // Resolves the root (the fixed mount) and so the DOF indices.
    mb.forward_kinematics(bodies, true);
    let dof_index: Vec<usize> =
        (0..N_DOFS).map(|i| mb.link(link_ids[i]).expect("link").assembly_id()).collect();
    DofIndices { robot, link_ids, dof_index }
}

/// Every joint's damping: the arm's from `arm.joint_damping_nms`, the hand's its servo's.
fn set_robot_damping(cfg: &Config, body: &ArmHand, ids: &DofIndices, mbs: &mut MultibodyJointSet) {
    let mb = mbs.get_multibody_mut(ids.robot).expect("robot");
    let damping = mb.damping_mut();
    for (i, link) in body.links.iter().enumerate() {
        damping[ids.dof_index[i]] = match link.role {
            DofRole::Arm(j) => cfg.arm.joint_damping_nms[j],
            _ => hand::servo_gains(&cfg.hand).1,
        };
    }
}

/// The table, a fixed slab whose top is at `table_top_z_m`, and the torso if the scene has
/// one; returns their colliders.
fn table_and_torso(
    s: &SceneConfig,
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
) -> (ColliderHandle, Option<ColliderHandle>) {
    let thick = TABLE_HALF_THICKNESS_M;
    let table_body = bodies.insert(RigidBodyBuilder::fixed().translation(Vector::new(
        s.table_centre_xy_m[0],
        s.table_centre_xy_m[1],
        s.table_top_z_m - thick,
    )));
    let table = colliders.insert_with_parent(
        ColliderBuilder::cuboid(s.table_half_extents_m[0], s.table_half_extents_m[1], thick)
            .friction(s.table_friction),
        table_body,
        bodies,
    );
    let torso = if s.torso {
        let tb =
            bodies.insert(RigidBodyBuilder::fixed().translation(Vector::new(-0.06, 0.22, -0.2)));
        Some(colliders.insert_with_parent(
            ColliderBuilder::cuboid(0.08, 0.14, 0.28).friction(0.5),
            tb,
            bodies,
        ))
    } else {
        None
    };
    (table, torso)
}

/// The object resting on the table at `object_xy_m`; returns its body and collider.
fn place_object(
    s: &SceneConfig,
    object: &ObjectSpec,
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
) -> (RigidBodyHandle, ColliderHandle) {
    let (shape, half_h, rot, volume) = object_collider(object);
    let object_body = bodies.insert(
        RigidBodyBuilder::dynamic()
            .pose(Pose::from_parts(
                Vector::new(s.object_xy_m[0], s.object_xy_m[1], s.table_top_z_m + half_h),
                rot,
            ))
            .can_sleep(false),
    );
    let object_collider = colliders.insert_with_parent(
        shape.mass(volume * s.object_density_kg_m3).friction(s.object_friction),
        object_body,
        bodies,
    );
    (object_body, object_collider)
}
