//! Tests of the world, with the helpers only they need (the contact torques, the free
//! response of the mass matrix, moving the object): the robot's behaviour (`robot.rs`) and,
//! here, the joint-limit gating, which is always on outside them (turning it off is no
//! option of the model: it changes no bit).

use super::*;
use crate::config::ObjectKind;

mod robot;

impl World {
    /// The torque (N·m) that the last step's contacts between the robot and the world outside
    /// it exert about each joint's axis, DOF order: for joint `i`, the contacts on its link
    /// and every link beyond it, from the impulses Rapier's solver applied (normal and
    /// friction, world frame) divided by the step. A finger pressing against a fixed obstacle
    /// with its servo's cap reads minus that cap on each stalled joint.
    pub fn contact_joint_torques(&self) -> [f64; N_DOFS] {
        let lay = &self.layout;
        let mut tau = [0.0; N_DOFS];
        let np = &self.sets.narrow_phase;
        for (j, &h) in lay.links.iter().enumerate() {
            for &c in self.sets.bodies[h].colliders() {
                for pair in np.contact_pairs_with(c) {
                    let first = pair.collider1 == c;
                    let other = if first { pair.collider2 } else { pair.collider1 };
                    let slot = other.0.into_raw_parts().0 as usize;
                    if lay.touch_of_collider.get(slot).is_some_and(|&t| t != NOT_ROBOT) {
                        continue;
                    }
                    let pose = self.sets.colliders[c].position();
                    for m in pair.manifolds() {
                        // The impulse Rapier applies to collider 1: `impulse` against the normal
                        // (which points from collider 1 to 2) and the friction, world frame.
                        let sign = if first { 1.0 } else { -1.0 };
                        for p in &m.points {
                            let on_first =
                                p.data.warmstart_tangent_world - m.data.normal * p.data.impulse;
                            if on_first == Vector::ZERO {
                                continue;
                            }
                            let at = *pose * if first { p.local_p1 } else { p.local_p2 };
                            let f = on_first * (sign / self.params.dt);
                            let mut k = Some(j);
                            while let Some(i) = k {
                                let joint = self.sets.bodies[lay.links[i]].position();
                                let axis = joint.rotation * vec3(self.body.links[i].axis);
                                tau[i] += (at - joint.translation).cross(f).dot(axis);
                                k = self.body.links[i].parent;
                            }
                        }
                    }
                }
            }
        }
        tau
    }

    /// The velocity change (rad/s per DOF) that one step of generalised `forces` (N·m per DOF)
    /// gives from rest through the robot's last implicit mass matrix, `M + dt D + dt^2 K`
    /// (mass, damping and spring stiffness, as Rapier assembled it for the last step), with no
    /// constraint: the response the world's own dynamics must match when the forces are the
    /// model's: a step is one solve with that matrix (one solver iteration, no constraint
    /// between the links but the joints). `None` if the matrix is singular.
    pub fn free_response(&self, forces: &[f64; N_DOFS]) -> Option<[f64; N_DOFS]> {
        let lay = &self.layout;
        let mb = self.multibody();
        let mut f = rapier::na::DVector::<f64>::zeros(mb.ndofs());
        for i in 0..N_DOFS {
            f[lay.dof_index[i]] = forces[i] * self.params.dt;
        }
        let dv = mb.inv_augmented_mass().solve(&f)?;
        let mut out = [0.0; N_DOFS];
        for i in 0..N_DOFS {
            out[i] = dv[lay.dof_index[i]];
        }
        Some(out)
    }

    /// Places the object's centre at `p` (orientation kept) at rest (the evaluation protocol
    /// always starts it at `scene.object_xy_m` on the table).
    pub fn set_object_position(&mut self, p: Vector) {
        let rb = &mut self.sets.bodies[self.layout.object_body];
        let rot = rb.position().rotation;
        rb.set_position(Pose::from_parts(p, rot), true);
        rb.set_linvel(Vector::ZERO, true);
        rb.set_angvel(Vector::ZERO, true);
        self.check_finite();
    }

    /// How many of the 27 joints had their limit handed to Rapier for the last step.
    fn limits_in_solver(&self) -> usize {
        (0..N_DOFS)
            .filter(|&i| {
                let link = self.multibody().link(self.layout.link_ids[i]).expect("link");
                link.joint.data.limit_axes.contains(JointAxesMask::ANG_X)
            })
            .count()
    }
}

/// Runs `steps` control steps of alternating extreme co-activations (the arm slams into its
/// limits) with the hand opening and closing, gated or not; returns every step's joint angles
/// and velocities and the most and fewest limits handed to Rapier in one step.
fn flail(gated: bool, steps: usize) -> (Vec<[u64; 2 * N_DOFS]>, usize, usize) {
    let cfg = Config::default();
    let mut w = World::new(&cfg);
    w.gate_limits = gated;
    w.reset(&cfg.scene.training_object(ObjectKind::Cylinder), &cfg.trials.postures_deg[8]);
    let (mut q, mut qd) = ([0.0; N_DOFS], [0.0; N_DOFS]);
    let (mut most, mut fewest) = (0, N_DOFS);
    let mut out = Vec::new();
    for i in 0..steps {
        let mut act = [0.0; 14];
        for (k, a) in act.iter_mut().enumerate() {
            // Agonist or antagonist of each pair at full activation, switching every 0.5 s,
            // a different phase per joint.
            *a = if (i / 50 + k / 2 + k) % 2 == 0 { 1.0 } else { 0.0 };
        }
        let theta = if (i / 80) % 2 == 0 { [1.0, 1.0] } else { [-1.0, 0.0] };
        w.step_control(&ArmCommand::Muscles(act), theta);
        let n = w.limits_in_solver();
        most = most.max(n);
        fewest = fewest.min(n);
        w.joint_angles(&mut q);
        w.joint_velocities(&mut qd);
        let mut bits = [0u64; 2 * N_DOFS];
        for j in 0..N_DOFS {
            bits[j] = q[j].to_bits();
            bits[N_DOFS + j] = qd[j].to_bits();
        }
        out.push(bits);
    }
    (out, most, fewest)
}

#[test]
fn handing_rapier_only_the_limits_a_joint_is_near_changes_no_bit_of_the_motion() {
    let (gated, most, fewest) = flail(true, 400);
    let (plain, all, _) = flail(false, 400);
    assert_eq!(all, N_DOFS, "without gating every limit is in the solver");
    // The gating did something: most steps hand over only a few limits, some steps several.
    assert!(fewest <= 3 && most >= 10, "limits in solver {fewest}..{most}");
    for (i, (a, b)) in gated.iter().zip(&plain).enumerate() {
        assert_eq!(a, b, "step {i} differs");
    }
}
