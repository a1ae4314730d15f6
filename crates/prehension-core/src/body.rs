//! The arm and hand as data: links, their shapes, their joints and masses, in the zero
//! posture, before any physics engine sees them.
//!
//! Frame (SPEC.md section 2, decision): origin at the shoulder centre, x forward, y to the
//! robot's left (towards its torso), z up; this is the right arm. In the zero posture every
//! joint angle is 0, the arm hangs straight down, the palm faces the body (+y) and the thumb
//! points forward (+x). Every link body has the identity orientation in the zero posture and
//! its origin on its joint's anchor, so joint frames need no rotation offsets.
//!
//! Sizes are the paper's (Table 1 and "The robot"). The paper gives no arm radii; they are
//! config values. Ellipsoids become convex hulls of points on the ellipsoid (decision).
//! Masses: one density for every segment, so that the total is `body.total_mass_kg`.

use std::f64::consts::PI;

use crate::config::Config;

/// A 3-vector in metres, world frame, zero posture.
pub type V3 = [f64; 3];

/// A collider shape of a link, positioned in the zero-posture world frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A ball of `radius` at `centre`.
    Ball {
        /// Centre.
        centre: V3,
        /// Radius, m.
        radius: f64,
    },
    /// A capsule between two points.
    Capsule {
        /// First end.
        a: V3,
        /// Second end.
        b: V3,
        /// Radius, m.
        radius: f64,
    },
    /// A box with `half` extents along the axes rotated by `yaw_y` radians about +y.
    Cuboid {
        /// Centre.
        centre: V3,
        /// Half extents along the (rotated) x, y, z axes.
        half: V3,
        /// Rotation about +y, radians.
        rot_y: f64,
    },
    /// An ellipsoid approximated by the convex hull of points on it.
    Ellipsoid {
        /// Centre.
        centre: V3,
        /// Radii along x, y, z.
        radii: V3,
    },
}

impl Shape {
    /// The shape's volume in m^3 (exact for the ideal shape).
    pub fn volume(&self) -> f64 {
        match self {
            Shape::Ball { radius, .. } => 4.0 / 3.0 * PI * radius.powi(3),
            Shape::Capsule { a, b, radius } => {
                let l = dist(*a, *b);
                PI * radius * radius * l + 4.0 / 3.0 * PI * radius.powi(3)
            }
            Shape::Cuboid { half, .. } => 8.0 * half[0] * half[1] * half[2],
            Shape::Ellipsoid { radii, .. } => 4.0 / 3.0 * PI * radii[0] * radii[1] * radii[2],
        }
    }
}

/// Which touch sensor a link's contacts feed (paper: five fingers, and palm + wrist).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TouchPart {
    /// Sensor index 0..5: thumb, index, middle, ring, pinky, palm+wrist.
    Sensor(usize),
    /// Not part of the hand (shoulder, upper arm, forearm).
    Arm,
}

/// What a DOF does, for the actuators and sensors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DofRole {
    /// Arm joint A..G (index 0..6), driven by an antagonist muscle pair.
    Arm(usize),
    /// Finger f (0 index .. 3 pinky) MP abduction, held at 0.
    FingerAbduction(usize),
    /// Finger f MP flexion, target theta.
    FingerMp(usize),
    /// Finger f PIP flexion, target theta (its angle is the finger's proprioceptor).
    FingerPip(usize),
    /// Finger f DIP flexion, target (2/3) theta.
    FingerDip(usize),
    /// Thumb MP-A abduction, target `hand.thumb_abduction_ratio` x theta_thumb (default
    /// -theta_thumb: MP-A's flexion part, decision; see `HandConfig`).
    ThumbAbduction,
    /// Thumb MP-A supination/pronation, target `hand.thumb_supination_ratio` x theta_thumb
    /// (default -(2/3) theta_thumb, the paper's "-(2.0/3.0)/theta", SPEC.md section 3; its
    /// range [-120, 0] holds it at 0).
    ThumbSupination,
    /// Thumb MP-B flexion, target theta_thumb (its angle is the thumb's proprioceptor).
    ThumbMpb,
    /// Thumb PIP flexion, target (2/3) theta_thumb.
    ThumbPip,
}

/// One link of the robot's tree and the 1-DOF revolute joint to its parent.
#[derive(Debug, Clone)]
pub struct Link {
    /// Link name, also the name of its joint's DOF.
    pub name: String,
    /// Parent link index; `None` means the fixed torso.
    pub parent: Option<usize>,
    /// Joint anchor in the world frame (zero posture); the link body's origin.
    pub anchor: V3,
    /// Joint axis, world frame, unit length; positive angles turn right-handed about it.
    pub axis: V3,
    /// Joint range, radians.
    pub range: [f64; 2],
    /// What the DOF is for.
    pub role: DofRole,
    /// Collider shapes (none for the massless spacers between the DOFs of one joint).
    pub shapes: Vec<Shape>,
    /// Touch sensor fed by this link's contacts.
    pub touch: TouchPart,
    /// Whether the link belongs to the hand (palm, thumb, fingers) for the hand barycentre.
    pub in_hand: bool,
    /// Mass, kg (filled by [`ArmHand::new`]).
    pub mass_kg: f64,
}

/// The whole robot: 27 links with one DOF each, in a tree rooted at the fixed torso.
#[derive(Debug, Clone)]
pub struct ArmHand {
    /// The links, parents before children; index = DOF index.
    pub links: Vec<Link>,
    /// The one density shared by every segment, kg/m^3.
    pub density_kg_m3: f64,
}

/// Number of DOFs (7 arm + 20 hand).
pub const N_DOFS: usize = 27;
/// Names of the arm joints A..G.
pub const ARM_JOINT_NAMES: [&str; 7] = [
    "shoulder_abduction",
    "shoulder_flexion",
    "shoulder_rotation",
    "elbow_flexion",
    "forearm_twist",
    "wrist_flexion",
    "wrist_abduction",
];
/// Finger names, index to pinky.
pub const FINGER_NAMES: [&str; 4] = ["index", "middle", "ring", "pinky"];

// Segment sizes in metres (paper, "The robot" and Table 1).
const SHOULDER_RADIUS: f64 = 0.028;
const UPPER_ARM_LENGTH: f64 = 0.23;
const FOREARM_LENGTH: f64 = 0.18;
const WRIST_RADII: V3 = [0.0145, 0.012, 0.0145];
/// Palm box: width 4.6 (x, across the fingers), thickness 1.2 (y), length 4.2 (z) cm.
const PALM: V3 = [0.046, 0.012, 0.042];
const PHALANX1_LENGTHS: [f64; 4] = [0.0240, 0.0262, 0.0240, 0.0225];
const PHALANX_SECTIONS: [f64; 3] = [0.0080, 0.0075, 0.0070];
const PHALANX23_LENGTHS: [f64; 2] = [0.0150, 0.0112];
/// Knuckle ellipsoid radii: 0.65 across, 0.65 through the palm, 0.5 along the finger.
const KNUCKLE_RADII: V3 = [0.0065, 0.0065, 0.0050];
/// Thumb base ellipsoid (thenar), half sunk in the palm: 1.5 x 0.6 x 0.8 cm radii.
const THENAR_RADII: V3 = [0.015, 0.006, 0.008];
/// Thumb boxes (length, thickness through the palm normal, width).
const THUMB_BOXES: [V3; 3] =
    [[0.0240, 0.0090, 0.0080], [0.0160, 0.0085, 0.0075], [0.0112, 0.0080, 0.0075]];

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
fn dist(a: V3, b: V3) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

impl ArmHand {
    /// Builds the robot from the config's ranges, radii and total mass.
    pub fn new(cfg: &Config) -> Self {
        let b = &cfg.body;
        let rad = |r: [f64; 2]| [r[0].to_radians(), r[1].to_radians()];
        let mut links: Vec<Link> = Vec::with_capacity(N_DOFS);
        let push = |links: &mut Vec<Link>,
                    name: String,
                    parent: Option<usize>,
                    anchor: V3,
                    axis: V3,
                    range: [f64; 2],
                    role: DofRole,
                    shapes: Vec<Shape>,
                    touch: TouchPart,
                    in_hand: bool|
         -> usize {
            links.push(Link {
                name,
                parent,
                anchor,
                axis,
                range,
                role,
                shapes,
                touch,
                in_hand,
                mass_kg: 0.0,
            });
            links.len() - 1
        };

        let shoulder: V3 = [0.0, 0.0, 0.0];
        let elbow: V3 = [0.0, 0.0, -UPPER_ARM_LENGTH];
        let wrist: V3 = [0.0, 0.0, -UPPER_ARM_LENGTH - FOREARM_LENGTH];
        let ar = |i: usize| rad(b.arm_ranges_deg[i]);
        let n = |i: usize| ARM_JOINT_NAMES[i].to_string();

        // A: abduction about +x; negative angles raise the arm sideways (to -y).
        let a = push(
            &mut links,
            n(0),
            None,
            shoulder,
            [1.0, 0.0, 0.0],
            ar(0),
            DofRole::Arm(0),
            vec![Shape::Ball { centre: shoulder, radius: SHOULDER_RADIUS }],
            TouchPart::Arm,
            false,
        );
        // B: flexion about -y; positive angles swing the arm forward (+x).
        let bb = push(
            &mut links,
            n(1),
            Some(a),
            shoulder,
            [0.0, -1.0, 0.0],
            ar(1),
            DofRole::Arm(1),
            vec![],
            TouchPart::Arm,
            false,
        );
        // C: rotation about the upper arm's long axis.
        let c = push(
            &mut links,
            n(2),
            Some(bb),
            shoulder,
            [0.0, 0.0, 1.0],
            ar(2),
            DofRole::Arm(2),
            vec![Shape::Capsule {
                a: [0.0, 0.0, -b.upper_arm_radius_m],
                b: [0.0, 0.0, -UPPER_ARM_LENGTH + b.upper_arm_radius_m],
                radius: b.upper_arm_radius_m,
            }],
            TouchPart::Arm,
            false,
        );
        // D: elbow about +y; negative angles (flexion) bring the forearm forward.
        let d = push(
            &mut links,
            n(3),
            Some(c),
            elbow,
            [0.0, 1.0, 0.0],
            ar(3),
            DofRole::Arm(3),
            vec![],
            TouchPart::Arm,
            false,
        );
        // E: forearm twist about its long axis.
        let e = push(
            &mut links,
            n(4),
            Some(d),
            elbow,
            [0.0, 0.0, 1.0],
            ar(4),
            DofRole::Arm(4),
            vec![Shape::Capsule {
                a: [0.0, 0.0, elbow[2] - b.forearm_radius_m * 0.5],
                b: [0.0, 0.0, wrist[2] + b.forearm_radius_m],
                radius: b.forearm_radius_m,
            }],
            TouchPart::Arm,
            false,
        );
        // F: wrist flexion about +x; positive angles bend the hand towards the palm (+y).
        let f = push(
            &mut links,
            n(5),
            Some(e),
            wrist,
            [1.0, 0.0, 0.0],
            ar(5),
            DofRole::Arm(5),
            vec![Shape::Ellipsoid { centre: wrist, radii: WRIST_RADII }],
            TouchPart::Sensor(5),
            false,
        );
        // G: wrist abduction about the palm normal (+y).
        let palm_top = wrist[2] - WRIST_RADII[2];
        let palm_centre: V3 = [0.0, 0.0, palm_top - PALM[2] / 2.0];
        let palm_bottom = palm_top - PALM[2];
        let thenar_centre: V3 = [PALM[0] / 2.0 - 0.006, PALM[1] / 2.0, palm_top - 0.010];
        let g = push(
            &mut links,
            n(6),
            Some(f),
            wrist,
            [0.0, 1.0, 0.0],
            ar(6),
            DofRole::Arm(6),
            vec![
                Shape::Cuboid { centre: palm_centre, half: scale(PALM, 0.5), rot_y: 0.0 },
                Shape::Ellipsoid { centre: thenar_centre, radii: THENAR_RADII },
            ],
            TouchPart::Sensor(5),
            true,
        );

        // Fingers: knuckle (abduction about +y), then MP, PIP, DIP flexion about -x
        // (negative angles curl the finger towards the palm side, +y).
        let pitch = (PALM[0] - PHALANX_SECTIONS[0]) / 3.0;
        for (fi, fname) in FINGER_NAMES.iter().enumerate() {
            let x = PALM[0] / 2.0 - PHALANX_SECTIONS[0] / 2.0 - pitch * fi as f64;
            let knuckle: V3 = [x, 0.0, palm_bottom - 0.002];
            let kn = push(
                &mut links,
                format!("{fname}_mp_abduction"),
                Some(g),
                knuckle,
                [0.0, 1.0, 0.0],
                rad(b.mp_abduction_deg[fi]),
                DofRole::FingerAbduction(fi),
                vec![Shape::Ellipsoid { centre: knuckle, radii: KNUCKLE_RADII }],
                TouchPart::Sensor(1 + fi),
                true,
            );
            let lens = [PHALANX1_LENGTHS[fi], PHALANX23_LENGTHS[0], PHALANX23_LENGTHS[1]];
            let roles = [DofRole::FingerMp(fi), DofRole::FingerPip(fi), DofRole::FingerDip(fi)];
            let names = ["mp_flexion", "pip_flexion", "dip_flexion"];
            let ranges = [b.mp_flexion_deg, b.ip_flexion_deg, b.ip_flexion_deg];
            let mut parent = kn;
            let mut joint = knuckle;
            for k in 0..3 {
                let half_len = lens[k] / 2.0;
                let s = PHALANX_SECTIONS[k] / 2.0;
                let centre = [x, 0.0, joint[2] - half_len];
                parent = push(
                    &mut links,
                    format!("{fname}_{}", names[k]),
                    Some(parent),
                    joint,
                    [-1.0, 0.0, 0.0],
                    rad(ranges[k]),
                    roles[k],
                    vec![Shape::Cuboid { centre, half: [s, s, half_len], rot_y: 0.0 }],
                    TouchPart::Sensor(1 + fi),
                    true,
                );
                joint = [x, 0.0, joint[2] - lens[k]];
            }
        }

        // Thumb: MP-A abduction (a massless spacer), MP-A supination about the thumb's long
        // axis, MP-B and PIP flexion. Open, the thumb lies in the palm plane at
        // `thumb_rest_angle_deg` from the fingers, on the radial (+x) side.
        let phi = b.thumb_rest_angle_deg.to_radians();
        let dir: V3 = [phi.sin(), 0.0, -phi.cos()];
        let normal: V3 = [0.0, 1.0, 0.0];
        // Abduction: positive angles lift the thumb out of the palm plane towards +y.
        let abd_axis = cross(dir, normal);
        // Flexion: negative angles curl the thumb towards +y when not pronated.
        let flex_axis = scale(abd_axis, -1.0);
        let base = add(thenar_centre, [THENAR_RADII[0] * 0.8, 0.0, 0.0]);
        // The box's length follows `dir`: rotation about +y taking +x onto dir.
        let rot_y = (-dir[2]).atan2(dir[0]);
        let sp = push(
            &mut links,
            "thumb_mpa_abduction".into(),
            Some(g),
            base,
            abd_axis,
            rad(b.thumb_abduction_deg),
            DofRole::ThumbAbduction,
            vec![],
            TouchPart::Sensor(0),
            true,
        );
        let mut joint = base;
        let mut parent = sp;
        let roles = [DofRole::ThumbSupination, DofRole::ThumbMpb, DofRole::ThumbPip];
        let names = ["thumb_mpa_supination", "thumb_mpb_flexion", "thumb_pip_flexion"];
        let ranges = [b.thumb_supination_deg, b.thumb_flexion_deg, b.thumb_flexion_deg];
        for k in 0..3 {
            let [len, th, w] = THUMB_BOXES[k];
            let centre = add(joint, scale(dir, len / 2.0));
            let axis = if k == 0 { dir } else { flex_axis };
            parent = push(
                &mut links,
                names[k].into(),
                Some(parent),
                joint,
                axis,
                rad(ranges[k]),
                roles[k],
                vec![Shape::Cuboid { centre, half: [len / 2.0, th / 2.0, w / 2.0], rot_y }],
                TouchPart::Sensor(0),
                true,
            );
            joint = add(joint, scale(dir, len));
        }
        debug_assert_eq!(links.len(), N_DOFS);

        let volume: f64 = links.iter().flat_map(|l| &l.shapes).map(Shape::volume).sum();
        let density = b.total_mass_kg / volume;
        for l in &mut links {
            l.mass_kg = l.shapes.iter().map(Shape::volume).sum::<f64>() * density;
        }
        Self { links, density_kg_m3: density }
    }

    /// Total mass of the robot, kg.
    pub fn total_mass_kg(&self) -> f64 {
        self.links.iter().map(|l| l.mass_kg).sum()
    }

    /// Index of the link whose role is `role`.
    pub fn dof(&self, role: DofRole) -> usize {
        self.links.iter().position(|l| l.role == role).expect("every role exists")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn twenty_seven_dofs_with_the_papers_ranges() {
        let r = ArmHand::new(&Config::default());
        assert_eq!(r.links.len(), 27);
        let deg = |i: usize| [r.links[i].range[0].to_degrees(), r.links[i].range[1].to_degrees()];
        let expect = [
            [-140.0, 60.0],
            [-90.0, 90.0],
            [-60.0, 90.0],
            [-170.0, 0.0],
            [-90.0, 90.0],
            [-30.0, 30.0],
            [-90.0, 90.0],
        ];
        for (i, e) in expect.iter().enumerate() {
            let d = deg(i);
            assert!((d[0] - e[0]).abs() < 1e-9 && (d[1] - e[1]).abs() < 1e-9, "{i}: {d:?}");
        }
        let abd = [[-7.0, 0.0], [-2.0, 2.0], [-2.0, 5.0], [0.0, 7.0]];
        for f in 0..4 {
            let i = r.dof(DofRole::FingerAbduction(f));
            let d = deg(i);
            assert!((d[0] - abd[f][0]).abs() < 1e-9 && (d[1] - abd[f][1]).abs() < 1e-9);
            for role in [DofRole::FingerMp(f), DofRole::FingerPip(f), DofRole::FingerDip(f)] {
                let d = deg(r.dof(role));
                assert!((d[0] + 90.0).abs() < 1e-9 && d[1].abs() < 1e-9);
            }
        }
        let d = deg(r.dof(DofRole::ThumbSupination));
        assert!((d[0] + 120.0).abs() < 1e-9 && d[1].abs() < 1e-9);
        let d = deg(r.dof(DofRole::ThumbAbduction));
        assert!((d[0] + 15.0).abs() < 1e-9 && (d[1] - 90.0).abs() < 1e-9);
        for role in [DofRole::ThumbMpb, DofRole::ThumbPip] {
            let d = deg(r.dof(role));
            assert!((d[0] + 90.0).abs() < 1e-9 && d[1].abs() < 1e-9);
        }
    }

    #[test]
    fn total_mass_is_the_papers() {
        let r = ArmHand::new(&Config::default());
        assert!((r.total_mass_kg() - 0.52047).abs() < 1e-9);
        // Equal density: every segment's mass is its volume times the density.
        for l in &r.links {
            let v: f64 = l.shapes.iter().map(Shape::volume).sum();
            assert!((l.mass_kg - v * r.density_kg_m3).abs() < 1e-12);
        }
    }
}
