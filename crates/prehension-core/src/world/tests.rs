//! Unit tests of the world that need its private state: the joint-limit gating, which is
//! always on outside them (turning it off is no option of the model: it changes no bit).

use super::*;
use crate::config::ObjectKind;

impl World {
    /// How many of the 27 joints had their limit handed to Rapier for the last step.
    fn limits_in_solver(&self) -> usize {
        (0..N_DOFS)
            .filter(|&i| {
                let link = self.multibody_of(i).link(self.layout.link_ids[i]).expect("link");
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
