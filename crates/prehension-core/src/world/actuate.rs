//! Actuation: one control period of muscles, hand servos and Rapier steps.

use super::*;

impl World {
    /// Advances one control period: the hand servos move towards the coupled targets of
    /// `theta` = (fingers, thumb) radians, the arm follows `arm`; muscle torques are
    /// recomputed before each of the `physics.steps_per_control` Rapier steps.
    pub fn step_control(&mut self, arm: &ArmCommand, theta: [f64; 2]) {
        let mut q = [0.0; N_DOFS];
        hand::joint_targets(&self.body, &self.cfg.hand, theta[0], theta[1], &mut self.hand_targets);
        for _ in 0..self.cfg.physics.steps_per_control {
            if self.diverged {
                return;
            }
            self.joint_angles(&mut q);
            self.apply_actuators(arm, &q);
            self.pipeline.step(
                self.gravity,
                &self.params,
                &mut self.sets.islands,
                &mut self.sets.broad_phase,
                &mut self.sets.narrow_phase,
                &mut self.sets.bodies,
                &mut self.sets.colliders,
                &mut self.sets.impulse_joints,
                &mut self.sets.multibody_joints,
                &mut self.sets.soft_bodies,
                &mut self.sets.ccd,
                &(),
                &(),
            );
            self.time_s += self.params.dt;
            self.check_physical();
        }
    }

    /// Net muscle torque of arm joint `j` (N·m) for activations `act` at the given state.
    pub(super) fn muscle_torque(&self, j: usize, act: &[f64; 14], q: f64, qd: f64) -> f64 {
        let r = self.body.links[j].range;
        // Muscle lengths exist only over the joint's range (SPEC.md section 3); beyond it
        // the joint limit acts, not an exponentially growing passive force.
        self.muscle.pair_torque(
            act[2 * j],
            act[2 * j + 1],
            self.cfg.muscle.t_max[j],
            q.clamp(r[0], r[1]),
            qd,
            r[0],
            r[1],
            self.cfg.arm.torque_scale_nm[j],
        )
    }

    /// The static torque of joint `j`'s muscle pair at angle `q` (N·m), its stiffness
    /// `-d tau / dq` and its damping `-d tau / d qdot` (N·m/rad, N·m·s/rad).
    fn muscle_linearisation(&self, j: usize, act: &[f64; 14], q: f64) -> (f64, f64, f64) {
        let r = self.body.links[j].range;
        let h = 1e-6 * (r[1] - r[0]);
        let tau0 = self.muscle_torque(j, act, q, 0.0);
        let k = -(self.muscle_torque(j, act, q + h, 0.0) - self.muscle_torque(j, act, q - h, 0.0))
            / (2.0 * h);
        // T_V = b dx/dt on both muscles, dx/dq = +-(L_max - L_min) / range.
        let dxdq = (self.cfg.muscle.max_length - self.cfg.muscle.min_length) / (r[1] - r[0]);
        let c = 2.0 * self.cfg.muscle.viscosity * dxdq * dxdq * self.cfg.arm.torque_scale_nm[j];
        (tau0, k, c)
    }

    /// The drive of arm joint `j` for one Rapier step: an implicit spring `(rest, stiffness)`,
    /// an extra implicit damping (N·m·s/rad) and an explicit torque (N·m).
    fn arm_drive(&self, arm: &ArmCommand, j: usize, q: f64) -> ArmDrive {
        let pd = |target: f64| ArmDrive {
            rest: target,
            stiffness: self.cfg.arm.pd_stiffness_nm_rad[j],
            damping: self.cfg.arm.pd_damping_nms[j],
            torque: 0.0,
        };
        match (arm, self.cfg.arm.actuator) {
            (ArmCommand::Muscles(act), ArmActuator::Muscle) => {
                // eq. 1 through the antagonist pair, integrated implicitly: the pair's torque
                // is linearised at the current state, tau ~ tau0 - K (q' - q) - C q', which is
                // exactly a joint spring (stiffness K, rest q + tau0 / K) and a damper C.
                // Rapier integrates both implicitly in the multibody's generalised forces.
                // An explicit torque is unstable here: the forearm twist (E) moves only
                // ~3e-5 kg m^2 of inertia against ~0.07 N m/rad, and co-contracted wrists
                // diverged within 0.1 s. Where the pair's stiffness is not positive the static
                // torque stays explicit.
                let (tau0, k, c) = self.muscle_linearisation(j, act, q);
                if k > 0.0 {
                    ArmDrive { rest: q + tau0 / k, stiffness: k, damping: c, torque: 0.0 }
                } else {
                    ArmDrive { rest: q, stiffness: 0.0, damping: c, torque: tau0 }
                }
            }
            (ArmCommand::Muscles(act), ArmActuator::Pd) => {
                let r = self.body.links[j].range;
                pd(self.muscle.equilibrium_angle(
                    act[2 * j],
                    act[2 * j + 1],
                    self.cfg.muscle.t_max[j],
                    r[0],
                    r[1],
                ))
            }
            (ArmCommand::Targets(tg), _) => pd(tg[j]),
        }
    }

    /// Sets every joint's drive for the next Rapier step. Every actuator is an implicit
    /// per-DoF spring and damper of the multibody (no motor constraint rows): its torque is
    /// exactly the model's, whatever the PGS iterations.
    fn apply_actuators(&mut self, arm: &ArmCommand, q: &[f64; N_DOFS]) {
        for &h in &self.layout.links {
            self.sets.bodies[h].reset_torques(false);
        }
        let dt = self.params.dt;
        let mut drives = [ArmDrive::default(); N_DOFS];
        for j in 0..7 {
            drives[j] = self.arm_drive(arm, j, q[j]);
            drives[j].damping += self.cfg.arm.joint_damping_nms[j];
        }
        let (k_hand, c_hand) = hand::servo_gains(&self.cfg.hand);
        for i in 7..N_DOFS {
            let Some(target) = self.hand_targets[i] else { continue };
            let role = self.body.links[i].role;
            let rest = &mut self.hand_setpoints[i];
            *rest = hand::servo_rest(&self.cfg.hand, role, target, *rest, q[i], dt);
            drives[i] = ArmDrive { rest: *rest, stiffness: k_hand, damping: c_hand, torque: 0.0 };
        }
        let lay = &self.layout;
        // Explicit torques as equal and opposite torques about the joint's world axis on the
        // child and parent links; Rapier maps them onto the joint (J^T).
        for (j, d) in drives.iter().enumerate() {
            if d.torque == 0.0 {
                continue;
            }
            let link = &self.body.links[j];
            let child = lay.links[j];
            let parent = link.parent.map(|p| lay.links[p]).unwrap_or(lay.mount);
            let axis = self.sets.bodies[child].rotation() * vec3(link.axis);
            self.sets.bodies[child].add_torque(axis * d.torque, false);
            self.sets.bodies[parent].add_torque(-axis * d.torque, false);
        }
        // A joint's limit is handed to Rapier only near or beyond it (see `gate_limit`).
        let guard = if self.gate_limits {
            LIMIT_GUARD_RAD + self.cfg.hand.max_velocity_rad_s * dt
        } else {
            f64::INFINITY
        };
        let mb = self.sets.multibody_joints.get_multibody_mut(lay.robot).expect("robot");
        for (i, d) in drives.iter().enumerate() {
            mb.damping_mut()[lay.dof_index[i]] = d.damping;
            let link = mb.link_mut(lay.link_ids[i]).expect("link");
            gate_limit(&mut link.joint.data, self.body.links[i].range, q[i], guard);
            link.joint.set_spring(ANG_X, d.stiffness, d.rest);
        }
    }
}

/// Index of a revolute joint's free axis (`JointAxis::AngX`) in Rapier's 6-DoF spatial layout.
const ANG_X: usize = 3;

/// How one joint is driven during one Rapier step (see [`World::apply_actuators`]).
#[derive(Debug, Clone, Copy, Default)]
struct ArmDrive {
    /// Rest angle of the implicit spring, rad.
    rest: f64,
    /// Spring stiffness, N·m/rad (0: no spring).
    stiffness: f64,
    /// Total implicit damping of the DoF, N·m·s/rad.
    damping: f64,
    /// Explicit torque, N·m.
    torque: f64,
}

/// Distance from a joint limit (rad) inside which Rapier is given the limit, on top of the
/// most a finger servo's rest point moves in one step: a margin, since the limit row does
/// nothing inside the range.
const LIMIT_GUARD_RAD: f64 = 0.02;

/// Hands joint `data` its limit `range` only when the angle `q` is within `guard` of it or
/// beyond. Exact, not an approximation: Rapier's limit constraint is built from the angle at
/// the start of the step and has zero impulse bounds while the angle is inside the range, and
/// no joint has a motor (which would read the limits). Far from both limits the constraint
/// changes nothing, yet it costs a solve with the multibody's mass matrix and a row in every
/// PGS iteration for each of the 27 joints.
/// An infinite `guard` always hands the limit over.
fn gate_limit(data: &mut GenericJoint, range: [f64; 2], q: f64, guard: f64) {
    if q > range[0] + guard && q < range[1] - guard {
        data.limit_axes.remove(JointAxesMask::ANG_X);
    } else {
        data.limit_axes.insert(JointAxesMask::ANG_X);
    }
}
