//! A scripted reach-grasp-lift controller: the proof that the body can lift each object
//! (if no script can, the fitness's grasp term is unreachable), and the reference motion of
//! the benchmarks and the accuracy study.
//!
//! The arm follows joint targets (Rapier's implicit PD motors) on smooth minimum-jerk
//! paths between key postures solved by inverse kinematics on the world's own forward
//! kinematics; the hand closes through the same compliant servo the network uses.

use rapier::na::{DMatrix, DVector};
use rapier::prelude::*;

use crate::body::N_DOFS;
use crate::config::ObjectKind;
use crate::world::{ArmCommand, World};

/// Where the hand should be, as a point in the palm's frame placed at a world point, with
/// the palm normal and the finger direction given in world coordinates.
#[derive(Debug, Clone, Copy)]
pub struct HandGoal {
    /// World position of the grasp point (in front of the palm centre).
    pub point: Vector,
    /// Desired world direction of the palm normal (the palmar side).
    pub normal: Vector,
    /// Desired world direction of the fingers (open hand).
    pub fingers: Vector,
}

/// Grasp point in the palm link's frame (its origin is the wrist joint): the centre of an
/// object held against the palm.
pub fn grasp_point_local(offset_from_palm_m: f64) -> Vector {
    Vector::new(0.0, 0.006 + offset_from_palm_m, -0.0145 - 0.021)
}

const PALM_LINK: usize = 6;

/// Damped-least-squares inverse kinematics of the 7 arm joints for `goal`, starting from
/// `q0` (radians, joints A..G), using the world's forward kinematics with the hand open.
/// Returns the joint angles and the remaining position error, m.
pub fn solve_ik(world: &mut World, goal: &HandGoal, local: Vector, q0: &[f64; 7]) -> ([f64; 7], f64) {
    let ranges: Vec<[f64; 2]> = world.body.links[..7].iter().map(|l| l.range).collect();
    let mut q = *q0;
    let err = |world: &mut World, q: &[f64; 7]| -> [f64; 9] {
        let mut full = [0.0; N_DOFS];
        full[..7].copy_from_slice(q);
        world.set_joint_angles(&full);
        let pose = world.link_poses().nth(PALM_LINK).expect("palm");
        let p = pose * local;
        let n = pose.rotation * Vector::Y;
        let f = pose.rotation * -Vector::Z;
        let w = 0.05; // 5 cm of position error weighs like 1 rad of orientation error
        let e = [
            goal.point - p,
            (goal.normal - n) * w,
            (goal.fingers - f) * w,
        ];
        [e[0].x, e[0].y, e[0].z, e[1].x, e[1].y, e[1].z, e[2].x, e[2].y, e[2].z]
    };
    for _ in 0..200 {
        let e0 = err(world, &q);
        let mut j = DMatrix::<f64>::zeros(9, 7);
        let h = 1e-6;
        for k in 0..7 {
            let mut qk = q;
            qk[k] += h;
            let ek = err(world, &qk);
            for r in 0..9 {
                j[(r, k)] = -(ek[r] - e0[r]) / h;
            }
        }
        let e = DVector::from_row_slice(&e0);
        let lambda = 1e-3;
        let jjt = &j * j.transpose() + DMatrix::<f64>::identity(9, 9) * lambda;
        let Some(inv) = jjt.try_inverse() else { break };
        let dq = j.transpose() * inv * e;
        for k in 0..7 {
            q[k] = (q[k] + dq[k].clamp(-0.2, 0.2)).clamp(ranges[k][0], ranges[k][1]);
        }
    }
    let e = err(world, &q);
    ((q), (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt())
}

/// Minimum-jerk interpolation factor for `s` in [0, 1].
pub fn min_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

/// A reach-grasp-lift script: key arm postures and their times, and the hand's closing.
#[derive(Debug, Clone)]
pub struct ScriptedGrasp {
    /// Key postures (joints A..G, radians) and the times (s) at which they are reached.
    pub keys: Vec<(f64, [f64; 7])>,
    /// Time at which the hand starts closing, s.
    pub close_at_s: f64,
    /// Finger and thumb targets when closed, radians.
    pub theta_closed: [f64; 2],
}

impl ScriptedGrasp {
    /// Plans the default script for the world's current object from the start posture
    /// `start` (joints A..G, radians): approach from above and behind, descend so the object
    /// sits in front of the palm, close, lift by `lift_m`.
    pub fn plan(world: &mut World, start: [f64; 7], lift_m: f64) -> Self {
        let obj = world.object_position();
        let kind = world.object_kind();
        let (normal, fingers, offset) = match kind {
            ObjectKind::Sphere => (Vector::new(0.0, 0.0, -1.0), Vector::new(1.0, 0.0, 0.0), 0.019),
            ObjectKind::Cylinder => (Vector::new(0.0, 0.0, -1.0), Vector::new(1.0, 0.0, 0.0), 0.029),
        };
        let local = grasp_point_local(offset);
        let seed = [0.0, 0.6, 0.0, -1.2, 1.5, 0.0, 0.0];
        let at = |p: Vector| HandGoal { point: p, normal, fingers };
        let (q_grasp, _) = solve_ik(world, &at(obj), local, &seed);
        let (q_pre, _) = solve_ik(world, &at(obj + Vector::new(0.0, 0.0, 0.05)), local, &q_grasp);
        let (q_lift, _) =
            solve_ik(world, &at(obj + Vector::new(0.0, 0.0, lift_m)), local, &q_grasp);
        let mut full = [0.0; N_DOFS];
        full[..7].copy_from_slice(&start);
        world.set_joint_angles(&full);
        Self {
            keys: vec![(0.0, start), (1.0, q_pre), (1.6, q_grasp), (4.2, q_grasp), (5.2, q_lift)],
            close_at_s: 0.8,
            theta_closed: [-90f64.to_radians(), -90f64.to_radians()],
        }
    }

    /// The arm targets and hand variables at time `t`.
    pub fn command(&self, t: f64) -> (ArmCommand, [f64; 2]) {
        let mut q = self.keys.last().expect("keys").1;
        for w in self.keys.windows(2) {
            let ((t0, q0), (t1, q1)) = (w[0], w[1]);
            if t < t1 {
                let s = min_jerk((t - t0) / (t1 - t0));
                for k in 0..7 {
                    q[k] = q0[k] + (q1[k] - q0[k]) * s;
                }
                break;
            }
        }
        let theta = if t >= self.close_at_s { self.theta_closed } else { [0.0, 0.0] };
        (ArmCommand::Targets(q), theta)
    }

    /// End time of the script, s.
    pub fn duration_s(&self) -> f64 {
        self.keys.last().expect("keys").0 + 1.5
    }
}
