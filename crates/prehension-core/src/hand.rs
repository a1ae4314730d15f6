//! The hand's actuation: two control variables become 20 joint targets (the paper's finger
//! coupling), and a velocity-proportional servo with a speed and force limit drives each
//! joint towards its target, so that fingers yield on contact.
//!
//! The servo is an implicit joint spring (Rapier's per-DoF multibody spring: its force enters
//! the generalised forces exactly, with no constraint row) whose rest point moves towards
//! the target at the servo's speed, at most `max_velocity_rad_s`, and never further than
//! `max_torque / stiffness` from the joint: a free finger follows its rest point, a blocked
//! one presses with exactly its torque cap, whatever the solver's iteration count.

use crate::body::{ArmHand, DofRole, N_DOFS};
use crate::config::HandConfig;

/// Joint targets of the 20 hand DOFs for the four fingers' `theta_fingers` and the thumb's
/// `theta_thumb` (radians, each in [-pi/2, 0]); arm DOFs get `None`.
///
/// Paper, "The actuators": MP, PIP, DIP follow theta, theta, (2/3) theta; the thumb's MP-A,
/// MP-B, PIP likewise; abduction is held at 0. See `HandConfig` for the thumb's MP-A reading.
pub fn joint_targets(
    body: &ArmHand,
    cfg: &HandConfig,
    theta_fingers: f64,
    theta_thumb: f64,
    out: &mut [Option<f64>; N_DOFS],
) {
    for (i, link) in body.links.iter().enumerate() {
        let t = match link.role {
            DofRole::Arm(_) => None,
            DofRole::FingerAbduction(_) => Some(0.0),
            DofRole::FingerMp(_) | DofRole::FingerPip(_) => Some(theta_fingers),
            DofRole::FingerDip(_) => Some(cfg.distal_ratio * theta_fingers),
            DofRole::ThumbAbduction => Some(cfg.thumb_abduction_ratio * theta_thumb),
            DofRole::ThumbSupination => Some(cfg.thumb_supination_ratio * theta_thumb),
            DofRole::ThumbMpb => Some(theta_thumb),
            DofRole::ThumbPip => Some(cfg.distal_ratio * theta_thumb),
        };
        out[i] = t.map(|t| t.clamp(link.range[0], link.range[1]));
    }
}

/// The servo's commanded joint speed: proportional to the error, capped at the maximum
/// velocity (paper: 0.30 rad/s).
#[inline]
pub fn servo_velocity(cfg: &HandConfig, target: f64, angle: f64) -> f64 {
    (cfg.gain_per_s * (target - angle)).clamp(-cfg.max_velocity_rad_s, cfg.max_velocity_rad_s)
}

/// Maximum servo torque of a DOF: the flexion or abduction cap of compliant fingers; none
/// for stiff fingers.
pub fn servo_max_torque(cfg: &HandConfig, role: DofRole) -> Option<f64> {
    let cap = match role {
        DofRole::FingerAbduction(_) => cfg.abduction_max_torque_nm,
        _ => cfg.max_torque_nm,
    };
    cfg.compliant.then_some(cap)
}

/// The servo's spring stiffness (N·m/rad) and damping (N·m·s/rad): `servo_stiffness_nm_rad`
/// and `servo_damping_nms` for compliant fingers, `stiff_stiffness_nm_rad` and 1% of it for
/// stiff ones.
pub fn servo_gains(cfg: &HandConfig) -> (f64, f64) {
    if cfg.compliant {
        (cfg.servo_stiffness_nm_rad, cfg.servo_damping_nms)
    } else {
        (cfg.stiff_stiffness_nm_rad, 0.01 * cfg.stiff_stiffness_nm_rad)
    }
}

/// The servo spring's next rest point: `rest` moves towards `target` at the servo's
/// velocity for `dt` seconds, then (compliant fingers) is kept within `cap / stiffness` of
/// the joint angle `q`, so the spring never pulls with more than the cap.
#[inline]
pub fn servo_rest(cfg: &HandConfig, role: DofRole, target: f64, rest: f64, q: f64, dt: f64) -> f64 {
    let next = rest + servo_velocity(cfg, target, rest) * dt;
    match servo_max_torque(cfg, role) {
        Some(cap) => {
            let reach = cap / servo_gains(cfg).0;
            next.clamp(q - reach, q + reach)
        }
        None => next,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    #[test]
    fn coupling_follows_the_paper() {
        let cfg = Config::default();
        let body = ArmHand::new(&cfg);
        let mut t = [None; N_DOFS];
        let th = -0.9;
        let tt = -0.6;
        joint_targets(&body, &cfg.hand, th, tt, &mut t);
        for f in 0..4 {
            assert_eq!(t[body.dof(DofRole::FingerMp(f))], Some(th));
            assert_eq!(t[body.dof(DofRole::FingerPip(f))], Some(th));
            assert!((t[body.dof(DofRole::FingerDip(f))].unwrap() - 2.0 / 3.0 * th).abs() < 1e-12);
            assert_eq!(t[body.dof(DofRole::FingerAbduction(f))], Some(0.0));
        }
        assert_eq!(t[body.dof(DofRole::ThumbMpb)], Some(tt));
        assert!((t[body.dof(DofRole::ThumbPip)].unwrap() - 2.0 / 3.0 * tt).abs() < 1e-12);
        assert_eq!(t[body.dof(DofRole::ThumbAbduction)], Some(-tt));
        // -(2/3) theta >= 0 is clamped to the top of supination's [-120, 0] range.
        assert_eq!(t[body.dof(DofRole::ThumbSupination)], Some(0.0));
        assert!(t[..7].iter().all(Option::is_none));
    }

    #[test]
    fn the_servo_spring_never_pulls_with_more_than_its_cap() {
        let c = HandConfig::default();
        let (k, _) = servo_gains(&c);
        let role = DofRole::FingerMp(0);
        // Free: the rest point moves at the servo's top speed.
        let r = servo_rest(&c, role, -1.5, 0.0, 0.0, 0.01);
        assert!((r + 0.01 * c.max_velocity_rad_s).abs() < 1e-15);
        // Blocked at q = -0.2 while the rest point has run ahead: held at cap / k from q.
        let r = servo_rest(&c, role, -1.5, -0.5, -0.2, 0.01);
        assert!((k * (-0.2 - r) - c.max_torque_nm).abs() < 1e-12);
        // Abduction uses its own cap; stiff fingers have none.
        let r = servo_rest(&c, DofRole::FingerAbduction(1), 0.0, 0.4, 0.0, 0.01);
        assert!((k * r - c.abduction_max_torque_nm).abs() < 1e-12);
        let stiff = HandConfig { compliant: false, ..c };
        assert!(servo_max_torque(&stiff, role).is_none());
        assert!(
            (servo_rest(&stiff, role, -1.5, -0.5, -0.2, 0.01) + 0.5 + 0.01 * c.max_velocity_rad_s)
                .abs()
                < 1e-12
        );
    }

    #[test]
    fn servo_is_capped() {
        let c = HandConfig { max_velocity_rad_s: 0.30, ..HandConfig::default() };
        assert_eq!(servo_velocity(&c, -1.5, 0.0), -0.30);
        assert_eq!(servo_velocity(&c, 1.5, 0.0), 0.30);
        assert!((servo_velocity(&c, 0.01, 0.0) - 0.05).abs() < 1e-12);
    }
}
