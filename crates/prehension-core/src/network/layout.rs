//! The sensor and motor vectors: their sizes and the sensor vector's groups, defined once
//! for the network that reads them, the sensors that write them and the bindings.

use std::ops::Range;

use crate::body::ARM_JOINT_NAMES;
use crate::config::Group;

/// Number of sensor values [`Network::step`] reads.
pub const N_SENSORS: usize = 21;
/// Number of motor values [`Network::step`] writes (14 arm muscles + 2 hand targets).
pub const N_MOTORS: usize = 16;

// The group sizes are defined once, by `Group::size` (config/network.rs).
pub(super) const N_VISION: usize = Group::Vision.size(0);
pub(super) const N_ARM_PROPRIO: usize = Group::ArmProprio.size(0);
pub(super) const N_HAND_PROPRIO: usize = Group::HandProprio.size(0);
/// Number of touch sensors: the five digits, then palm + wrist.
pub const N_TOUCH: usize = Group::Touch.size(0);
pub(super) const N_ARM: usize = Group::ArmMotors.size(0);
pub(super) const N_HAND: usize = Group::HandMotors.size(0);
/// One group of the sensor vector: its name, where it starts and what each of its values
/// reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SensorGroup {
    /// `vision`, `arm_proprio`, `hand_proprio` or `touch`.
    pub name: &'static str,
    /// Index of its first value in the sensor vector.
    pub offset: usize,
    /// The name of each of its values, in order.
    pub channels: &'static [&'static str],
}

impl SensorGroup {
    /// Its values' indices in the sensor vector.
    pub const fn range(&self) -> Range<usize> {
        self.offset..self.offset + self.channels.len()
    }
}

/// Offset of the arm proprioceptors (the 7 arm DOFs, shoulder to wrist).
pub const ARM_PROPRIO_AT: usize = N_VISION;
/// Offset of the hand proprioceptors (thumb MP-B, then the PIP of index to pinky).
pub const HAND_PROPRIO_AT: usize = ARM_PROPRIO_AT + N_ARM_PROPRIO;
/// Offset of the touch readings (the five digits, then palm + wrist).
pub const TOUCH_AT: usize = HAND_PROPRIO_AT + N_HAND_PROPRIO;

/// The sensor vector's groups in order (paper, "The sensors"; SPEC.md section 4): the
/// layout [`Network::step`] reads, [`crate::sensors::read`] writes and the bindings export.
pub const SENSOR_GROUPS: [SensorGroup; 4] = [
    SensorGroup { name: "vision", offset: 0, channels: &["dx", "dy", "dz"] },
    SensorGroup { name: "arm_proprio", offset: ARM_PROPRIO_AT, channels: &ARM_JOINT_NAMES },
    SensorGroup {
        name: "hand_proprio",
        offset: HAND_PROPRIO_AT,
        channels: &["thumb", "index", "middle", "ring", "pinky"],
    },
    SensorGroup {
        name: "touch",
        offset: TOUCH_AT,
        channels: &["thumb", "index", "middle", "ring", "pinky", "palm+wrist"],
    },
];
const _: () = {
    assert!(SENSOR_GROUPS[0].channels.len() == N_VISION);
    assert!(SENSOR_GROUPS[1].channels.len() == N_ARM_PROPRIO);
    assert!(SENSOR_GROUPS[2].channels.len() == N_HAND_PROPRIO);
    assert!(SENSOR_GROUPS[3].channels.len() == N_TOUCH);
    assert!(TOUCH_AT + N_TOUCH == N_SENSORS);
};

pub(super) fn group_size(g: Group, n_internal: usize) -> usize {
    match g {
        Group::Vision => N_VISION,
        Group::ArmProprio => N_ARM_PROPRIO,
        Group::HandProprio => N_HAND_PROPRIO,
        Group::Touch => N_TOUCH,
        Group::Internal => n_internal,
        Group::ArmMotors => N_ARM,
        Group::HandMotors => N_HAND,
    }
}

/// Where a group's outputs lie in the network's output buffer (groups in [`Group`] order).
pub(super) fn out_span(g: Group, n_internal: usize) -> Range<usize> {
    let start = match g {
        Group::Vision => 0,
        Group::ArmProprio => N_VISION,
        Group::HandProprio => N_VISION + N_ARM_PROPRIO,
        Group::Touch => TOUCH_AT,
        Group::Internal => N_SENSORS,
        Group::ArmMotors => N_SENSORS + n_internal,
        Group::HandMotors => N_SENSORS + n_internal + N_ARM,
    };
    start..start + group_size(g, n_internal)
}

/// Where a non-input group's net inputs lie in the net buffer: internal, arm, hand.
pub(super) fn net_span(g: Group, n_internal: usize) -> Range<usize> {
    match g {
        Group::Internal => 0..n_internal,
        Group::ArmMotors => n_internal..n_internal + N_ARM,
        _ => n_internal + N_ARM..n_internal + N_ARM + N_HAND,
    }
}
