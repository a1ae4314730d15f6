//! `[network]`: the neural controller's topology and constants (SPEC.md section 5).

use serde::{Deserialize, Serialize};

use super::schema::{Allowed::*, FieldSpec as F, SectionSpec};
use crate::error::{config_err, Result};

/// Neuron groups of the controller, the nodes of its block topology.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Group {
    /// 3 vision sensors.
    Vision,
    /// 7 arm proprioceptors.
    ArmProprio,
    /// 5 hand proprioceptors.
    HandProprio,
    /// 6 touch sensors (leaky).
    Touch,
    /// The internal (recurrent) neurons.
    Internal,
    /// 14 arm motor neurons.
    ArmMotors,
    /// 2 hand motor neurons (leaky).
    HandMotors,
}

impl Group {
    /// The group's name as a config writes it (`arm_motors`).
    pub const fn name(self) -> &'static str {
        match self {
            Group::Vision => "vision",
            Group::ArmProprio => "arm_proprio",
            Group::HandProprio => "hand_proprio",
            Group::Touch => "touch",
            Group::Internal => "internal",
            Group::ArmMotors => "arm_motors",
            Group::HandMotors => "hand_motors",
        }
    }

    /// The number of neurons in the group, with `n_internal` internal neurons.
    pub const fn size(self, n_internal: usize) -> usize {
        match self {
            Group::Vision => 3,
            Group::ArmProprio => 7,
            Group::HandProprio => 5,
            Group::Touch => 6,
            Group::Internal => n_internal,
            Group::ArmMotors => 14,
            Group::HandMotors => 2,
        }
    }
}

/// One fully connected block of weights, `from` every neuron of one group to every neuron
/// of another.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Block {
    /// Source group.
    pub from: Group,
    /// Target group (internal, arm_motors or hand_motors).
    pub to: Group,
}

/// The controller (paper, "The neural controller"; SPEC.md section 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkConfig {
    /// Number of internal neurons (default: 5).
    pub internal: usize,
    /// Logistic slope of the internal neurons (default: 0.5).
    pub internal_slope: f64,
    /// Logistic slope of the motor neurons (default: 1.0).
    pub motor_slope: f64,
    /// Weights and biases lie in [-range, range] (default: 10).
    pub weight_range: f64,
    /// Ablation: `false` leaves out the `internal -> internal` block, 25 genes fewer by
    /// default, and the internal neurons keep no memory (default: true).
    pub recurrent: bool,
    /// The connection blocks, SPEC.md section 5: 366 weights (default: 8 blocks).
    pub blocks: Vec<Block>,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        use Group::*;
        let b = |from, to| Block { from, to };
        Self {
            internal: 5,
            internal_slope: 0.5,
            motor_slope: 1.0,
            weight_range: 10.0,
            recurrent: true,
            blocks: vec![
                b(Vision, ArmMotors),
                b(ArmProprio, ArmMotors),
                b(Touch, ArmMotors),
                b(Touch, HandMotors),
                b(HandProprio, Internal),
                b(Internal, Internal),
                b(Internal, ArmMotors),
                b(Internal, HandMotors),
            ],
        }
    }
}

impl NetworkConfig {
    /// The genome length of this topology: a weight per connection of every block built
    /// (not `internal -> internal` without `recurrent`), a bias per internal and hand motor
    /// neuron, a time constant per touch sensor and hand motor neuron. Saturates instead of
    /// wrapping (the network itself refuses more than 2^24).
    pub fn n_params(&self) -> usize {
        let n = self.internal;
        let weights = self
            .blocks
            .iter()
            .filter(|b| self.recurrent || !(b.from == Group::Internal && b.to == Group::Internal))
            .fold(0usize, |sum, b| sum.saturating_add(b.from.size(n).saturating_mul(b.to.size(n))));
        let biases = n.saturating_add(Group::HandMotors.size(n));
        let taus = Group::Touch.size(n) + Group::HandMotors.size(n);
        weights.saturating_add(biases).saturating_add(taus)
    }
}

/// The keys of `[network]`.
pub const SPEC: SectionSpec = SectionSpec {
    name: "network",
    meaning: "the neural controller's topology and constants",
    fields: &[
        // Bounded so that no config asks for more memory than a machine has (1000 internal
        // neurons: a million recurrent weights).
        F::new("internal", "", Int(0, 1000), "number of internal neurons (paper: 5)"),
        F::new("internal_slope", "", Positive, "logistic slope of the internal neurons"),
        F::new("motor_slope", "", Positive, "logistic slope of the motor neurons"),
        // Decoded parameters must stay finite: 2 * range * (gene / 65535) - range.
        F::new(
            "weight_range",
            "",
            PositiveAtMost(1e6),
            "weights and biases lie in [-range, range]",
        ),
        F::new("recurrent", "", Bool, "false: no internal -> internal block (ablation)"),
        F::new(
            "blocks",
            "",
            Rule(
                "a list of {from, to}; from: vision, arm_proprio, hand_proprio, touch, internal; \
                 to: internal, arm_motors, hand_motors; each block once",
            ),
            "the fully connected blocks of weights",
        ),
    ],
};

impl NetworkConfig {
    /// Checks every key of `[network]` against [`SPEC`].
    pub(crate) fn validate(&self) -> Result<()> {
        let s = &SPEC;
        s.int("internal", self.internal as u64)?;
        s.f64("internal_slope", self.internal_slope)?;
        s.f64("motor_slope", self.motor_slope)?;
        s.f64("weight_range", self.weight_range)?;
        self.check_blocks()
    }

    /// The rules of `blocks`, the one home of them (`validate` and `Network::new` check
    /// them): a block's target is internal or a motor group, its source a sensor group or
    /// internal, and each block appears once.
    pub(crate) fn check_blocks(&self) -> Result<()> {
        for (i, blk) in self.blocks.iter().enumerate() {
            if !matches!(blk.to, Group::Internal | Group::ArmMotors | Group::HandMotors) {
                return Err(config_err(
                    &format!("network.blocks[{i}].to"),
                    blk.to.name(),
                    "must be one of internal, arm_motors, hand_motors",
                ));
            }
            if matches!(blk.from, Group::ArmMotors | Group::HandMotors) {
                return Err(config_err(
                    &format!("network.blocks[{i}].from"),
                    blk.from.name(),
                    "must be a sensor group or internal (motor neurons feed no block)",
                ));
            }
            if self.blocks[..i].contains(blk) {
                return Err(config_err(
                    &format!("network.blocks[{i}]"),
                    format!("{} -> {}", blk.from.name(), blk.to.name()),
                    "each block may appear only once",
                ));
            }
        }
        Ok(())
    }
}
