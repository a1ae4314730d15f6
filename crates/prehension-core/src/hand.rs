//! The hand's actuation: two control variables become 20 joint targets (the paper's finger
//! coupling), and a velocity-proportional servo with a speed and force limit drives each
//! joint towards its target, so that fingers yield on contact.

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
/// (`f64::MAX`) for stiff fingers.
pub fn servo_max_torque(cfg: &HandConfig, role: DofRole) -> f64 {
    let base = match role {
        DofRole::FingerAbduction(_) => cfg.abduction_max_torque_nm,
        _ => cfg.max_torque_nm,
    };
    if cfg.compliant {
        base
    } else {
        f64::MAX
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
    fn servo_is_capped() {
        let c = HandConfig::default();
        assert_eq!(servo_velocity(&c, -1.5, 0.0), -0.30);
        assert_eq!(servo_velocity(&c, 1.5, 0.0), 0.30);
        assert!((servo_velocity(&c, 0.01, 0.0) - 0.05).abs() < 1e-12);
    }
}
