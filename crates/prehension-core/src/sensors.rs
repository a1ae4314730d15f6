//! The 21 sensor values of SPEC.md section 4, read from the world into a fixed array.
//!
//! Order (the network's, [`crate::network`]): vision 0..3, arm proprioception 3..10, hand
//! proprioception 10..15, touch 15..21. Ranges: vision and arm proprioception in [-1, 1],
//! hand proprioception and touch in [0, 1].

use crate::body::{DofRole, N_DOFS};
use crate::config::SensorConfig;
use crate::network::{ARM_PROPRIO_AT, HAND_PROPRIO_AT, N_SENSORS, TOUCH_AT};
use crate::world::{ContactReadings, World, N_TOUCH};

/// Touch reading of `n` contact points: `2 * logistic(slope * n) - 1`, so no contact gives
/// exactly 0 and many contacts approach 1 (SPEC.md section 4, decision).
#[inline]
pub fn touch_value(n: u32, slope: f64) -> f64 {
    2.0 / (1.0 + (-slope * f64::from(n)).exp()) - 1.0
}

/// Joint angle `q` normalised over `[lo, hi]` to [-1, 1], clipped.
#[inline]
pub fn proprio_value(q: f64, lo: f64, hi: f64) -> f64 {
    (2.0 * (q - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0)
}

/// Flexion of a finger joint with range `[lo, 0]` (flexed negative): 0 extended, 1 at `lo`.
#[inline]
pub fn flexion_value(q: f64, lo: f64, hi: f64) -> f64 {
    ((hi - q) / (hi - lo)).clamp(0.0, 1.0)
}

/// One axis of vision: the offset clipped to +-range and divided by it.
#[inline]
pub fn vision_value(d: f64, range: f64) -> f64 {
    (d / range).clamp(-1.0, 1.0)
}

/// The DOFs the five hand proprioceptors read: thumb MP-B, then the PIP of index, middle,
/// ring and pinky (paper, "The sensors").
pub fn hand_proprio_dofs(world: &World) -> [usize; 5] {
    let b = &world.body;
    [
        b.dof(DofRole::ThumbMpb),
        b.dof(DofRole::FingerPip(0)),
        b.dof(DofRole::FingerPip(1)),
        b.dof(DofRole::FingerPip(2)),
        b.dof(DofRole::FingerPip(3)),
    ]
}

/// Fills `out` with the sensor values of the world's current state; `contacts` is the touch
/// reading of the same moment, `q` the joint angles.
pub fn read(
    world: &World,
    cfg: &SensorConfig,
    hand_dofs: &[usize; 5],
    q: &[f64; N_DOFS],
    contacts: &ContactReadings,
    out: &mut [f64; N_SENSORS],
) {
    let d = world.object_position() - world.hand_barycentre();
    for (k, dk) in [d.x, d.y, d.z].into_iter().enumerate() {
        out[k] = if cfg.vision { vision_value(dk, cfg.vision_range_m) } else { 0.0 };
    }
    for j in 0..7 {
        let r = world.body.links[j].range;
        out[ARM_PROPRIO_AT + j] = proprio_value(q[j], r[0], r[1]);
    }
    for (k, &i) in hand_dofs.iter().enumerate() {
        let r = world.body.links[i].range;
        out[HAND_PROPRIO_AT + k] = flexion_value(q[i], r[0], r[1]);
    }
    for k in 0..N_TOUCH {
        out[TOUCH_AT + k] =
            if cfg.touch { touch_value(contacts.counts[k], cfg.touch_slope) } else { 0.0 };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn touch_is_zero_without_contact_and_below_one() {
        assert_eq!(touch_value(0, 0.2), 0.0);
        // 2 / (1 + e^-1) - 1 = 0.46211715726000974
        assert!((touch_value(5, 0.2) - 0.462_117_157_260_009_74).abs() < 1e-15);
        assert!(touch_value(10_000, 0.2) <= 1.0);
    }

    #[test]
    fn proprioception_maps_range_ends() {
        assert_eq!(proprio_value(-1.0, -1.0, 3.0), -1.0);
        assert_eq!(proprio_value(3.0, -1.0, 3.0), 1.0);
        assert_eq!(proprio_value(1.0, -1.0, 3.0), 0.0);
        assert_eq!(proprio_value(9.0, -1.0, 3.0), 1.0);
        assert_eq!(flexion_value(0.0, -1.5, 0.0), 0.0);
        assert_eq!(flexion_value(-1.5, -1.5, 0.0), 1.0);
        assert_eq!(flexion_value(-0.75, -1.5, 0.0), 0.5);
        assert_eq!(vision_value(-2.0, 0.8), -1.0);
        assert_eq!(vision_value(0.4, 0.8), 0.5);
    }
}
