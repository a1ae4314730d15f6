//! The controller: a small recurrent network of logistic and leaky-integrator neurons, the
//! fixed order of its free parameters, and their 16-bit genome coding (paper, "The neural
//! controller", eq. 2 and "The adaptive process"; SPEC.md sections 5 and 6).
//!
//! # Neurons
//!
//! | group          | size              | output                                               |
//! |----------------|-------------------|------------------------------------------------------|
//! | `vision`       | 3                 | the sensor value                                     |
//! | `arm_proprio`  | 7                 | the sensor value                                     |
//! | `hand_proprio` | 5                 | the sensor value                                     |
//! | `touch`        | 6                 | leaky: `O(t) = d * s(t) + (1 - d) * O(t - 1)`        |
//! | `internal`     | `internal` (5)    | `logistic(internal_slope * (bias + net))`            |
//! | `arm_motors`   | 14                | `logistic(motor_slope * net)`, no bias               |
//! | `hand_motors`  | 2                 | leaky of `Act = logistic(motor_slope * (bias + net))` |
//!
//! `logistic(x) = 1 / (1 + exp(-x))`, `net` is the weighted sum over the blocks that end in
//! the neuron. Only the internal and hand motor neurons have a bias (paper, Figure 3 caption:
//! "Internal and hand actuators neurons are also provided with a bias"; SPEC.md section 5:
//! "7 biases (5 internal + 2 hand motors)"). A touch neuron's `s(t)` is the touch sensor's
//! reading, already passed through the slope-0.2 logistic by the sensors (SPEC.md section 4);
//! the network only integrates it.
//!
//! # Leaky integrators (eq. 2)
//!
//! The paper prints `O(t) = d Act(t) + (1 - d) Act(t - 1)`; SPEC.md section 5 (decision) reads
//! the last term as the neuron's previous output, `O(t) = d * Act(t) + (1 - d) * O(t - 1)`,
//! with the time constant `d` in [0, 1]. So **`d = 1` means no memory** (the output is this
//! step's activity), small `d` a slow neuron, and `d = 0` an output frozen at its value after
//! [`Network::reset`] (0).
//!
//! # One control step ([`Network::step`], every 10 ms)
//!
//! 1. Sense: vision and proprioceptors take the sensor values; each touch neuron integrates
//!    its reading.
//! 2. Internal neurons: blocks from sensor groups read this step's sensor outputs; the
//!    recurrent `internal -> internal` block reads the internal outputs of the *previous*
//!    step (0 after a reset).
//! 3. Motor neurons: blocks read this step's sensor outputs and the internal outputs just
//!    computed in 2; hand motors then integrate their activity.
//!
//! A block's target must be `internal`, `arm_motors` or `hand_motors`; its source any sensor
//! group or `internal`. Motor neurons are never a source: SPEC.md section 5 lists no such
//! block, and it would need a rule for which step's motor output is read.
//!
//! # Input and output vectors
//!
//! `sensors` (21): `[vision 0..3, arm_proprio 3..10, hand_proprio 10..15, touch 15..21]`, the
//! order of [`Group`]. `motors` (16): `[arm 0..14, hand 14..16]`, each in [0, 1]. Arm motor
//! `2j` drives joint `j`'s agonist and `2j + 1` its antagonist (the world's muscle order).
//! Hand motor 0 is the thumb and 1 the four fingers (decision: the order of the paper's
//! "the thumb and of the other four fingers, respectively").
//!
//! # Parameter order
//!
//! 1. Weights, block by block in the order of `NetworkConfig::blocks`; inside a block
//!    row-major target x source: the weight from source neuron `i` to target neuron `j` of a
//!    block with `n_from` sources is at `offset + j * n_from + i`.
//! 2. Biases: `internal[0..internal]`, then `hand_motors[0]`, `hand_motors[1]`.
//! 3. Time constants: `touch[0..6]`, then `hand_motors[0]`, `hand_motors[1]`.
//!
//! With the default blocks: 366 weights + 7 biases + 8 time constants = 381
//! ([`Network::param_names`] spells each one, e.g. `w:vision[0]->arm_motors[3]`). With
//! `recurrent = false` (an ablation) the `internal -> internal` block is skipped: 356.
//!
//! # Genome (SPEC.md section 6)
//!
//! One 16-bit gene per parameter, mapped linearly onto its range: gene `g` gives
//! `range * (2g - 65535) / 65535` for weights and biases (0 -> -10, 65535 -> +10 with the
//! paper's range 10) and `g / 65535` for time constants. One quantum is `2 * range / 65535`
//! (weights, biases) or `1 / 65535` (time constants); no gene decodes to exactly 0 weight.
//!
//! [`Network::step`] allocates nothing: every buffer is sized in [`Network::new`].

use std::ops::Range;

use crate::body::ARM_JOINT_NAMES;
use crate::config::{Group, NetworkConfig};
use crate::error::{config_err, CoreError, Result};

/// Number of sensor values [`Network::step`] reads.
pub const N_SENSORS: usize = 21;
/// Number of motor values [`Network::step`] writes (14 arm muscles + 2 hand targets).
pub const N_MOTORS: usize = 16;
/// The largest gene: each parameter is one 16-bit gene (SPEC.md section 6).
pub const GENE_MAX: u16 = 65535;

// The group sizes are defined once, by `Group::size` (config/network.rs).
const N_VISION: usize = Group::Vision.size(0);
const N_ARM_PROPRIO: usize = Group::ArmProprio.size(0);
const N_HAND_PROPRIO: usize = Group::HandProprio.size(0);
/// Number of touch sensors: the five digits, then palm + wrist.
pub const N_TOUCH: usize = Group::Touch.size(0);
const N_ARM: usize = Group::ArmMotors.size(0);
const N_HAND: usize = Group::HandMotors.size(0);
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
/// Guards against configs whose parameter vector could not be allocated.
const MAX_PARAMS: usize = 1 << 24;

/// What a free parameter is, which fixes its range and its gene mapping.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParamKind {
    /// A connection weight, in [-weight_range, weight_range].
    Weight,
    /// A bias of an internal or hand motor neuron, in [-weight_range, weight_range].
    Bias,
    /// A leaky integrator's time constant, in [0, 1] (1 = no memory).
    TimeConstant,
}

impl ParamKind {
    /// The `[lo, hi]` range that genes map onto, for weights and biases in
    /// [-weight_range, weight_range].
    pub fn range(self, weight_range: f64) -> (f64, f64) {
        match self {
            ParamKind::Weight | ParamKind::Bias => (-weight_range, weight_range),
            ParamKind::TimeConstant => (0.0, 1.0),
        }
    }
}

/// The value of one gene for a parameter of `kind` (see the module docs for the mapping).
#[inline]
pub fn decode_gene(gene: u16, kind: ParamKind, weight_range: f64) -> f64 {
    let m = f64::from(GENE_MAX);
    match kind {
        // The integer numerator keeps 0, 65535 (and every g) exact up to one rounding.
        ParamKind::Weight | ParamKind::Bias => {
            weight_range * f64::from(2 * i32::from(gene) - i32::from(GENE_MAX)) / m
        }
        ParamKind::TimeConstant => f64::from(gene) / m,
    }
}

/// The nearest gene to a finite `value`, clamped to the kind's range.
fn encode_gene(value: f64, kind: ParamKind, weight_range: f64) -> u16 {
    let (lo, hi) = kind.range(weight_range);
    let u = (value.clamp(lo, hi) - lo) / (hi - lo);
    // u is in [0, 1], so the rounded value is in [0, 65535] and the cast is exact.
    (u * f64::from(GENE_MAX)).round().clamp(0.0, f64::from(GENE_MAX)) as u16
}

fn group_name(g: Group) -> &'static str {
    match g {
        Group::Vision => "vision",
        Group::ArmProprio => "arm_proprio",
        Group::HandProprio => "hand_proprio",
        Group::Touch => "touch",
        Group::Internal => "internal",
        Group::ArmMotors => "arm_motors",
        Group::HandMotors => "hand_motors",
    }
}

fn group_size(g: Group, n_internal: usize) -> usize {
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
fn out_span(g: Group, n_internal: usize) -> Range<usize> {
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
fn net_span(g: Group, n_internal: usize) -> Range<usize> {
    match g {
        Group::Internal => 0..n_internal,
        Group::ArmMotors => n_internal..n_internal + N_ARM,
        _ => n_internal + N_ARM..n_internal + N_ARM + N_HAND,
    }
}

#[inline]
fn logistic(slope: f64, x: f64) -> f64 {
    1.0 / (1.0 + (-slope * x).exp())
}

/// `dst[j] += sum_i w[j * src.len() + i] * src[i]`.
#[inline]
fn accumulate(w: &[f64], src: &[f64], dst: &mut [f64]) {
    if src.is_empty() {
        return;
    }
    for (d, row) in dst.iter_mut().zip(w.chunks_exact(src.len())) {
        *d += row.iter().zip(src).map(|(a, b)| a * b).sum::<f64>();
    }
}

fn positive(key: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(config_err(key, v, "must be a finite number > 0"))
    }
}

/// One fully connected block resolved to sizes and its weights' offset.
#[derive(Debug, Clone, Copy)]
struct Plan {
    from: Group,
    to: Group,
    n_from: usize,
    n_to: usize,
    w_off: usize,
}

/// The controller network with its parameters and its state between steps.
///
/// Build it once per config with [`Network::new`], load a genome with
/// [`Network::set_genes`] (or real values with [`Network::set_params`]), call
/// [`Network::reset`] at the start of each trial and [`Network::step`] every control period.
#[derive(Debug, Clone)]
pub struct Network {
    n_internal: usize,
    internal_slope: f64,
    motor_slope: f64,
    weight_range: f64,
    plans: Vec<Plan>,
    n_weights: usize,
    kinds: Vec<ParamKind>,
    params: Vec<f64>,
    /// Outputs of every neuron, groups in [`Group`] order.
    out: Vec<f64>,
    /// The internal outputs of the previous step, read by the recurrent block.
    prev_internal: Vec<f64>,
    /// Net inputs of the internal, arm motor and hand motor neurons.
    net: Vec<f64>,
}

impl Network {
    /// A network for `cfg`, with every parameter 0 and a cleared state.
    ///
    /// Fails with [`CoreError::Config`] on a block whose target is a sensor group, whose
    /// source is a motor group, that appears twice, on a non-positive slope or weight range,
    /// or on a topology with more than 2^24 parameters.
    pub fn new(cfg: &NetworkConfig) -> Result<Self> {
        positive("network.internal_slope", cfg.internal_slope)?;
        positive("network.motor_slope", cfg.motor_slope)?;
        positive("network.weight_range", cfg.weight_range)?;
        let n = cfg.internal;
        if n > MAX_PARAMS {
            return Err(config_err("network.internal", n, &format!("must be <= {MAX_PARAMS}")));
        }
        let mut plans: Vec<Plan> = Vec::with_capacity(cfg.blocks.len());
        let mut n_weights = 0usize;
        for (i, blk) in cfg.blocks.iter().enumerate() {
            if !cfg.recurrent && blk.from == Group::Internal && blk.to == Group::Internal {
                // The recurrence ablation: the block is not built (see NetworkConfig).
                continue;
            }
            let shown = format!("{} -> {}", group_name(blk.from), group_name(blk.to));
            if !matches!(blk.to, Group::Internal | Group::ArmMotors | Group::HandMotors) {
                return Err(config_err(
                    &format!("network.blocks[{i}].to"),
                    group_name(blk.to),
                    "must be one of internal, arm_motors, hand_motors",
                ));
            }
            if matches!(blk.from, Group::ArmMotors | Group::HandMotors) {
                return Err(config_err(
                    &format!("network.blocks[{i}].from"),
                    group_name(blk.from),
                    "must be a sensor group or internal (motor neurons feed no block)",
                ));
            }
            if plans.iter().any(|p| p.from == blk.from && p.to == blk.to) {
                return Err(config_err(
                    &format!("network.blocks[{i}]"),
                    shown,
                    "each block may appear only once",
                ));
            }
            let n_from = group_size(blk.from, n);
            let n_to = group_size(blk.to, n);
            let size = n_from
                .checked_mul(n_to)
                .and_then(|s| s.checked_add(n_weights))
                .filter(|&total| total <= MAX_PARAMS)
                .ok_or_else(|| {
                    config_err(
                        &format!("network.blocks[{i}]"),
                        &shown,
                        &format!("the topology would exceed {MAX_PARAMS} parameters"),
                    )
                })?;
            plans.push(Plan { from: blk.from, to: blk.to, n_from, n_to, w_off: n_weights });
            n_weights = size;
        }
        let n_biases = n + N_HAND;
        let n_taus = N_TOUCH + N_HAND;
        let n_params = n_weights + n_biases + n_taus;
        if n_params > MAX_PARAMS {
            return Err(config_err(
                "network.internal",
                n,
                &format!("the topology would exceed {MAX_PARAMS} parameters"),
            ));
        }
        let mut kinds = vec![ParamKind::Weight; n_weights];
        kinds.extend(std::iter::repeat_n(ParamKind::Bias, n_biases));
        kinds.extend(std::iter::repeat_n(ParamKind::TimeConstant, n_taus));
        Ok(Self {
            n_internal: n,
            internal_slope: cfg.internal_slope,
            motor_slope: cfg.motor_slope,
            weight_range: cfg.weight_range,
            plans,
            n_weights,
            kinds,
            params: vec![0.0; n_params],
            out: vec![0.0; N_SENSORS + n + N_ARM + N_HAND],
            prev_internal: vec![0.0; n],
            net: vec![0.0; n + N_ARM + N_HAND],
        })
    }

    /// Number of free parameters (and genes): weights + biases + time constants.
    pub fn n_params(&self) -> usize {
        self.params.len()
    }

    /// Number of connection weights (the first parameters).
    pub fn n_weights(&self) -> usize {
        self.n_weights
    }

    /// Number of biases: one per internal neuron and per hand motor neuron.
    pub fn n_biases(&self) -> usize {
        self.n_internal + N_HAND
    }

    /// Number of time constants: the 6 touch and 2 hand motor leaky integrators.
    pub fn n_time_constants(&self) -> usize {
        N_TOUCH + N_HAND
    }

    /// Number of neurons of `group` (the internal count comes from the config).
    pub fn group_size(&self, group: Group) -> usize {
        group_size(group, self.n_internal)
    }

    /// The kind of every parameter, in parameter order.
    pub fn param_kinds(&self) -> &[ParamKind] {
        &self.kinds
    }

    /// The current parameters, in parameter order.
    pub fn params(&self) -> &[f64] {
        &self.params
    }

    /// The name of parameter `index`, e.g. `w:vision[0]->arm_motors[3]`, `b:internal[2]`,
    /// `tau:touch[1]`; `None` past the end.
    pub fn param_name(&self, index: usize) -> Option<String> {
        if index < self.n_weights {
            let p = self.plans.iter().rev().find(|p| p.w_off <= index)?;
            let k = index - p.w_off;
            let (j, i) = (k / p.n_from, k % p.n_from);
            return Some(format!("w:{}[{i}]->{}[{j}]", group_name(p.from), group_name(p.to)));
        }
        let k = index - self.n_weights;
        if k < self.n_internal {
            return Some(format!("b:internal[{k}]"));
        }
        let k = k - self.n_internal;
        if k < N_HAND {
            return Some(format!("b:hand_motors[{k}]"));
        }
        let k = k - N_HAND;
        if k < N_TOUCH {
            return Some(format!("tau:touch[{k}]"));
        }
        let k = k - N_TOUCH;
        (k < N_HAND).then(|| format!("tau:hand_motors[{k}]"))
    }

    /// The names of all parameters, in parameter order (see [`Network::param_name`]).
    pub fn param_names(&self) -> Vec<String> {
        (0..self.n_params()).filter_map(|i| self.param_name(i)).collect()
    }

    fn expected(&self, what: &str, got: usize) -> CoreError {
        CoreError::Genome(format!(
            "expected {} {what} ({} weights, {} biases, {} time constants), got {got}",
            self.n_params(),
            self.n_weights,
            self.n_biases(),
            self.n_time_constants()
        ))
    }

    fn describe(&self, index: usize) -> String {
        format!("parameter {index} ({})", self.param_name(index).unwrap_or_default())
    }

    /// Sets every parameter from real values in parameter order, and resets the state.
    ///
    /// Fails with [`CoreError::Genome`] if `p` has the wrong length, holds a non-finite
    /// value or a time constant outside [0, 1]; the network is then unchanged. Weights and
    /// biases outside [-weight_range, weight_range] are accepted as given.
    pub fn set_params(&mut self, p: &[f64]) -> Result<()> {
        if p.len() != self.n_params() {
            return Err(self.expected("parameters", p.len()));
        }
        for (i, (&v, &kind)) in p.iter().zip(&self.kinds).enumerate() {
            if !v.is_finite() {
                return Err(CoreError::Genome(format!(
                    "{} = {v}: must be finite",
                    self.describe(i)
                )));
            }
            if kind == ParamKind::TimeConstant && !(0.0..=1.0).contains(&v) {
                return Err(CoreError::Genome(format!(
                    "{} = {v}: a time constant must be in [0, 1]",
                    self.describe(i)
                )));
            }
        }
        self.params.copy_from_slice(p);
        self.reset();
        Ok(())
    }

    /// Decodes `genes` (one per parameter) straight into the parameters, without
    /// allocating, and resets the state. Fails with [`CoreError::Genome`] on a wrong length.
    pub fn set_genes(&mut self, genes: &[u16]) -> Result<()> {
        if genes.len() != self.n_params() {
            return Err(self.expected("genes (one 16-bit gene per parameter)", genes.len()));
        }
        let r = self.weight_range;
        for ((p, &g), &kind) in self.params.iter_mut().zip(genes).zip(&self.kinds) {
            *p = decode_gene(g, kind, r);
        }
        self.reset();
        Ok(())
    }

    /// The parameter values that `genes` encode, in parameter order.
    pub fn decode(&self, genes: &[u16]) -> Result<Vec<f64>> {
        if genes.len() != self.n_params() {
            return Err(self.expected("genes (one 16-bit gene per parameter)", genes.len()));
        }
        let r = self.weight_range;
        Ok(genes.iter().zip(&self.kinds).map(|(&g, &k)| decode_gene(g, k, r)).collect())
    }

    /// The nearest genes to parameter values `p`, each clamped to its kind's range.
    ///
    /// Fails with [`CoreError::Genome`] on a wrong length or a non-finite value.
    pub fn encode(&self, p: &[f64]) -> Result<Vec<u16>> {
        if p.len() != self.n_params() {
            return Err(self.expected("parameters", p.len()));
        }
        let r = self.weight_range;
        p.iter()
            .zip(&self.kinds)
            .enumerate()
            .map(|(i, (&v, &k))| {
                if v.is_finite() {
                    Ok(encode_gene(v, k, r))
                } else {
                    Err(CoreError::Genome(format!(
                        "{} = {v}: must be finite to encode",
                        self.describe(i)
                    )))
                }
            })
            .collect()
    }

    /// Clears the state carried between steps: every neuron output (leaky touch and hand
    /// motor outputs, internal outputs read by the recurrent block) becomes 0. Call it at
    /// the start of each trial.
    pub fn reset(&mut self) {
        self.out.fill(0.0);
        self.prev_internal.fill(0.0);
        self.net.fill(0.0);
    }

    /// The current outputs of `group`'s neurons (touch after integration, motors in [0, 1]).
    pub fn output(&self, group: Group) -> &[f64] {
        &self.out[out_span(group, self.n_internal)]
    }

    /// One control step: reads `sensors`, updates every neuron in the order of the module
    /// docs and writes the 16 motor outputs, each in [0, 1].
    ///
    /// Sensor values are expected finite (the sensors module clips and normalises them); a
    /// non-finite value propagates to the outputs it reaches.
    pub fn step(&mut self, sensors: &[f64; N_SENSORS], motors: &mut [f64; N_MOTORS]) {
        let n = self.n_internal;
        let bias_at = self.n_weights;
        let tau_at = bias_at + n + N_HAND;

        // 1. Sense. Touch neurons are leaky integrators: eq. 2, SPEC.md section 5 reading.
        self.out[..TOUCH_AT].copy_from_slice(&sensors[..TOUCH_AT]);
        let taus = &self.params[tau_at..tau_at + N_TOUCH];
        for ((o, &s), &d) in
            self.out[TOUCH_AT..N_SENSORS].iter_mut().zip(&sensors[TOUCH_AT..]).zip(taus)
        {
            *o = d * s + (1.0 - d) * *o;
        }

        // 2. Internal neurons; the recurrent block sees the previous step's outputs.
        let internal = out_span(Group::Internal, n);
        self.prev_internal.copy_from_slice(&self.out[internal.clone()]);
        self.net[..n].copy_from_slice(&self.params[bias_at..bias_at + n]);
        self.net[n..n + N_ARM].fill(0.0);
        self.net[n + N_ARM..].copy_from_slice(&self.params[bias_at + n..bias_at + n + N_HAND]);
        for p in self.plans.iter().filter(|p| p.to == Group::Internal) {
            let src = if p.from == Group::Internal {
                &self.prev_internal[..]
            } else {
                &self.out[out_span(p.from, n)]
            };
            let w = &self.params[p.w_off..p.w_off + p.n_from * p.n_to];
            accumulate(w, src, &mut self.net[..n]);
        }
        for (o, &x) in self.out[internal].iter_mut().zip(&self.net[..n]) {
            *o = logistic(self.internal_slope, x);
        }

        // 3. Motor neurons, from this step's sensor and internal outputs.
        for p in self.plans.iter().filter(|p| p.to != Group::Internal) {
            let w = &self.params[p.w_off..p.w_off + p.n_from * p.n_to];
            let src = &self.out[out_span(p.from, n)];
            accumulate(w, src, &mut self.net[net_span(p.to, n)]);
        }
        let arm = out_span(Group::ArmMotors, n);
        for (o, &x) in self.out[arm].iter_mut().zip(&self.net[net_span(Group::ArmMotors, n)]) {
            *o = logistic(self.motor_slope, x);
        }
        let hand = out_span(Group::HandMotors, n);
        let hand_taus = &self.params[tau_at + N_TOUCH..tau_at + N_TOUCH + N_HAND];
        let hand_net = &self.net[net_span(Group::HandMotors, n)];
        for ((o, &x), &d) in self.out[hand].iter_mut().zip(hand_net).zip(hand_taus) {
            // eq. 2 on the logistic activity.
            *o = d * logistic(self.motor_slope, x) + (1.0 - d) * *o;
        }

        let motor_at = N_SENSORS + n;
        motors.copy_from_slice(&self.out[motor_at..motor_at + N_MOTORS]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Block;

    fn blk(from: Group, to: Group) -> Block {
        Block { from, to }
    }

    fn cfg(internal: usize, blocks: Vec<Block>) -> NetworkConfig {
        NetworkConfig { internal, blocks, ..NetworkConfig::default() }
    }

    fn index_of(net: &Network, name: &str) -> usize {
        net.param_names().iter().position(|n| n == name).unwrap_or_else(|| panic!("{name}"))
    }

    /// A parameter vector of zeros with every time constant 1 (no memory), then `set`.
    fn params_with(net: &Network, set: &[(&str, f64)]) -> Vec<f64> {
        let mut p: Vec<f64> = net
            .param_kinds()
            .iter()
            .map(|k| if *k == ParamKind::TimeConstant { 1.0 } else { 0.0 })
            .collect();
        for (name, v) in set {
            p[index_of(net, name)] = *v;
        }
        p
    }

    fn run(net: &mut Network, s: &[f64; N_SENSORS]) -> [f64; N_MOTORS] {
        let mut m = [0.0; N_MOTORS];
        net.step(s, &mut m);
        m
    }

    #[test]
    fn default_topology_has_381_parameters() {
        let net = Network::new(&NetworkConfig::default()).unwrap();
        assert_eq!(net.n_params(), 381);
        assert_eq!((net.n_weights(), net.n_biases(), net.n_time_constants()), (366, 7, 8));
        let kinds = net.param_kinds();
        assert_eq!(kinds.iter().filter(|k| **k == ParamKind::Weight).count(), 366);
        assert_eq!(kinds.iter().filter(|k| **k == ParamKind::Bias).count(), 7);
        assert_eq!(kinds.iter().filter(|k| **k == ParamKind::TimeConstant).count(), 8);
        assert_eq!(net.group_size(Group::Internal), 5);
    }

    #[test]
    fn recurrence_off_drops_the_internal_block() {
        let c = NetworkConfig { recurrent: false, ..NetworkConfig::default() };
        let net = Network::new(&c).unwrap();
        assert_eq!(net.n_params(), 381 - 25);
        assert!(net.param_names().iter().all(|n| !n.contains("internal[0]->internal")));
        // The memory test of recurrent_state_carries_across_steps: now no memory.
        use Group::*;
        let c = NetworkConfig {
            recurrent: false,
            ..cfg(1, vec![blk(Internal, Internal), blk(Internal, ArmMotors)])
        };
        let mut net = Network::new(&c).unwrap();
        net.set_params(&params_with(&net, &[("w:internal[0]->arm_motors[0]", 1.0)])).unwrap();
        for _ in 0..3 {
            run(&mut net, &[0.0; N_SENSORS]);
            assert_eq!(net.output(Internal), [0.5]);
        }
    }

    #[test]
    fn another_topology_counts_its_blocks() {
        use Group::*;
        let c = cfg(
            3,
            vec![
                blk(Vision, Internal),
                blk(Internal, Internal),
                blk(Internal, ArmMotors),
                blk(Touch, HandMotors),
            ],
        );
        let net = Network::new(&c).unwrap();
        // 3*3 + 3*3 + 3*14 + 6*2 = 72 weights; 3 + 2 biases; 8 time constants.
        assert_eq!(net.n_weights(), 72);
        assert_eq!(net.n_params(), 72 + 5 + 8);
        // No blocks at all: only the biases and time constants remain.
        assert_eq!(Network::new(&cfg(0, vec![])).unwrap().n_params(), 2 + 8);
    }

    #[test]
    fn parameter_names_follow_the_documented_order() {
        let net = Network::new(&NetworkConfig::default()).unwrap();
        let names = net.param_names();
        assert_eq!(names.len(), 381);
        // First block vision -> arm_motors, row-major target x source.
        assert_eq!(names[0], "w:vision[0]->arm_motors[0]");
        assert_eq!(names[1], "w:vision[1]->arm_motors[0]");
        assert_eq!(names[3], "w:vision[0]->arm_motors[1]");
        assert_eq!(names[41], "w:vision[2]->arm_motors[13]");
        assert_eq!(names[42], "w:arm_proprio[0]->arm_motors[0]");
        assert_eq!(names[365], "w:internal[4]->hand_motors[1]");
        assert_eq!(names[366], "b:internal[0]");
        assert_eq!(names[370], "b:internal[4]");
        assert_eq!(names[371], "b:hand_motors[0]");
        assert_eq!(names[372], "b:hand_motors[1]");
        assert_eq!(names[373], "tau:touch[0]");
        assert_eq!(names[378], "tau:touch[5]");
        assert_eq!(names[379], "tau:hand_motors[0]");
        assert_eq!(names[380], "tau:hand_motors[1]");
        assert_eq!(net.param_name(381), None);
        let unique: std::collections::HashSet<_> = names.iter().collect();
        assert_eq!(unique.len(), 381);
    }

    #[test]
    fn logistic_slopes_at_hand_computed_points() {
        use Group::*;
        let c = cfg(1, vec![blk(Vision, Internal), blk(Vision, ArmMotors)]);
        let mut net = Network::new(&c).unwrap();
        let p = params_with(
            &net,
            &[
                ("w:vision[0]->internal[0]", 2.0),
                ("w:vision[0]->arm_motors[3]", 2.0),
                ("b:hand_motors[1]", 2.0),
            ],
        );
        net.set_params(&p).unwrap();
        let mut s = [0.0; N_SENSORS];
        s[0] = 1.0;
        let m = run(&mut net, &s);
        // Internal: slope 0.5 on net 2 -> 1 / (1 + e^-1).
        assert!((net.output(Internal)[0] - 0.7310585786300049).abs() < 1e-15);
        // Arm motor: slope 1 on net 2 -> 1 / (1 + e^-2); the others have no input, no bias.
        assert!((m[3] - 0.8807970779778823).abs() < 1e-15);
        for (j, &v) in m[..14].iter().enumerate() {
            if j != 3 {
                assert_eq!(v, 0.5, "arm motor {j}");
            }
        }
        // Hand motors with tau 1: bias 2 -> 1 / (1 + e^-2); bias 0 -> 0.5.
        assert_eq!(m[14], 0.5);
        assert!((m[15] - 0.8807970779778823).abs() < 1e-15);
    }

    #[test]
    fn leaky_unit_with_time_constant_one_has_no_memory() {
        let mut net = Network::new(&NetworkConfig::default()).unwrap();
        net.set_params(&params_with(&net, &[])).unwrap();
        let mut s = [0.0; N_SENSORS];
        s[TOUCH_AT + 2] = 0.6;
        run(&mut net, &s);
        assert_eq!(net.output(Group::Touch)[2], 0.6);
        s[TOUCH_AT + 2] = 0.0;
        run(&mut net, &s);
        assert_eq!(net.output(Group::Touch)[2], 0.0);
        // Hand motors with tau 1 and bias 0 follow their activity 0.5 from the first step.
        assert_eq!(run(&mut net, &s)[14..], [0.5, 0.5]);
    }

    #[test]
    fn slow_leaky_units_integrate() {
        let mut net = Network::new(&NetworkConfig::default()).unwrap();
        let p = params_with(
            &net,
            &[
                ("tau:touch[0]", 0.5),
                ("tau:touch[1]", 0.0),
                ("tau:hand_motors[0]", 0.25),
                ("tau:hand_motors[1]", 0.0),
            ],
        );
        net.set_params(&p).unwrap();
        let mut s = [0.0; N_SENSORS];
        s[TOUCH_AT] = 1.0;
        s[TOUCH_AT + 1] = 1.0;
        // Touch d = 0.5, input 1, 1, 0: 0.5, 0.75, 0.375. d = 0: frozen at 0.
        // Hand d = 0.25 on activity 0.5 from 0: 0.125, 0.21875, 0.2890625.
        let expect_touch = [0.5, 0.75, 0.375];
        let expect_hand = [0.125, 0.21875, 0.2890625];
        for k in 0..3 {
            if k == 2 {
                s[TOUCH_AT] = 0.0;
            }
            let m = run(&mut net, &s);
            assert_eq!(net.output(Group::Touch)[0], expect_touch[k], "step {k}");
            assert_eq!(net.output(Group::Touch)[1], 0.0, "step {k}");
            assert_eq!(m[14], expect_hand[k], "step {k}");
            assert_eq!(m[15], 0.0, "step {k}");
        }
        net.reset();
        assert_eq!(net.output(Group::Touch), [0.0; 6]);
        assert_eq!(run(&mut net, &s)[14], 0.125);
    }

    #[test]
    fn recurrent_state_carries_across_steps_and_reset_clears_it() {
        use Group::*;
        let c = cfg(1, vec![blk(Internal, Internal), blk(Internal, ArmMotors)]);
        let mut net = Network::new(&c).unwrap();
        let p = params_with(
            &net,
            &[("w:internal[0]->internal[0]", 2.0), ("w:internal[0]->arm_motors[0]", 1.0)],
        );
        net.set_params(&p).unwrap();
        let s = [0.0; N_SENSORS];
        // y1 = logistic(0.5 * 0) = 0.5; y2 = logistic(0.5 * 2 * 0.5); y3 = logistic(y2).
        let y = [0.5, 0.6224593312018546, 0.6507776782147005];
        // Arm motor 0 reads this step's internal output: logistic(y_t).
        let a = [0.6224593312018546, 0.6507776782147005];
        for (k, &yk) in y.iter().enumerate() {
            let m = run(&mut net, &s);
            assert!((net.output(Internal)[0] - yk).abs() < 1e-15, "step {k}");
            if k < 2 {
                assert!((m[0] - a[k]).abs() < 1e-15, "step {k}");
            }
        }
        net.reset();
        assert_eq!(net.output(Internal), [0.0]);
        run(&mut net, &s);
        assert_eq!(net.output(Internal), [0.5]);
    }

    #[test]
    fn decode_at_the_ends_and_the_middle() {
        for kind in [ParamKind::Weight, ParamKind::Bias] {
            assert_eq!(decode_gene(0, kind, 10.0), -10.0);
            assert_eq!(decode_gene(GENE_MAX, kind, 10.0), 10.0);
            // 10 * (65536 - 65535) / 65535
            assert_eq!(decode_gene(32768, kind, 10.0), 10.0 / 65535.0);
            assert_eq!(decode_gene(32767, kind, 10.0), -10.0 / 65535.0);
        }
        assert_eq!(decode_gene(0, ParamKind::TimeConstant, 10.0), 0.0);
        assert_eq!(decode_gene(GENE_MAX, ParamKind::TimeConstant, 10.0), 1.0);
        assert_eq!(decode_gene(32768, ParamKind::TimeConstant, 10.0), 32768.0 / 65535.0);

        let net = Network::new(&NetworkConfig::default()).unwrap();
        let p = net.decode(&vec![GENE_MAX; 381]).unwrap();
        assert!(p[..373].iter().all(|&v| v == 10.0));
        assert!(p[373..].iter().all(|&v| v == 1.0));
    }

    #[test]
    fn every_gene_survives_decode_then_encode() {
        for kind in [ParamKind::Weight, ParamKind::TimeConstant] {
            for g in 0..=GENE_MAX {
                assert_eq!(encode_gene(decode_gene(g, kind, 10.0), kind, 10.0), g);
            }
        }
    }

    #[test]
    fn set_genes_matches_decode_then_set_params() {
        let mut a = Network::new(&NetworkConfig::default()).unwrap();
        let mut b = a.clone();
        let genes: Vec<u16> = (0..381u32).map(|i| (i * 7919 % 65536) as u16).collect();
        a.set_genes(&genes).unwrap();
        b.set_params(&b.decode(&genes).unwrap()).unwrap();
        assert_eq!(a.params(), b.params());
        let s = [0.3; N_SENSORS];
        for _ in 0..5 {
            assert_eq!(run(&mut a, &s), run(&mut b, &s));
        }
    }

    #[test]
    fn encode_clamps_to_the_range() {
        let net = Network::new(&NetworkConfig::default()).unwrap();
        let mut p = vec![0.0; 381];
        p[0] = 25.0;
        p[1] = -1e300;
        p[373] = 1.5;
        p[374] = -0.1;
        let g = net.encode(&p).unwrap();
        assert_eq!((g[0], g[1], g[373], g[374]), (GENE_MAX, 0, GENE_MAX, 0));
    }

    #[test]
    fn bad_parameters_and_genes_are_errors() {
        let mut net = Network::new(&NetworkConfig::default()).unwrap();
        let e = net.set_params(&[0.0; 380]).unwrap_err();
        assert!(
            matches!(&e, CoreError::Genome(m) if m.contains("expected 381") && m.contains("380"))
        );
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut p = vec![0.0; 381];
            p[5] = bad;
            let e = net.set_params(&p).unwrap_err();
            let CoreError::Genome(m) = &e else { panic!("{e:?}") };
            assert!(m.contains("parameter 5") && m.contains("w:vision[2]->arm_motors[1]"), "{m}");
            assert!(net.encode(&p).is_err());
        }
        let mut p = vec![0.0; 381];
        p[380] = 1.5;
        let e = net.set_params(&p).unwrap_err().to_string();
        assert!(e.contains("tau:hand_motors[1]") && e.contains("[0, 1]"), "{e}");
        assert!(matches!(net.set_genes(&[0; 382]), Err(CoreError::Genome(_))));
        assert!(matches!(net.decode(&[]), Err(CoreError::Genome(_))));
        assert!(matches!(net.encode(&[0.0; 3]), Err(CoreError::Genome(_))));
        // A failed call leaves the parameters untouched.
        assert!(net.params().iter().all(|&v| v == 0.0));
    }

    #[test]
    fn bad_topologies_are_config_errors() {
        use Group::*;
        let cases: Vec<(NetworkConfig, &str)> = vec![
            (cfg(5, vec![blk(Internal, Vision)]), "network.blocks[0].to"),
            (
                cfg(5, vec![blk(Vision, ArmMotors), blk(ArmMotors, Internal)]),
                "network.blocks[1].from",
            ),
            (cfg(5, vec![blk(HandMotors, ArmMotors)]), "network.blocks[0].from"),
            (cfg(5, vec![blk(Touch, HandMotors), blk(Touch, HandMotors)]), "network.blocks[1]"),
            (NetworkConfig { internal_slope: 0.0, ..NetworkConfig::default() }, "internal_slope"),
            (NetworkConfig { motor_slope: f64::NAN, ..NetworkConfig::default() }, "motor_slope"),
            (NetworkConfig { weight_range: -1.0, ..NetworkConfig::default() }, "weight_range"),
            (cfg(1 << 20, vec![blk(Internal, Internal)]), "network.blocks[0]"),
            (cfg(usize::MAX, vec![]), "network.internal"),
        ];
        for (c, key) in cases {
            match Network::new(&c) {
                Err(CoreError::Config(m)) => assert!(m.contains(key), "{key}: {m}"),
                other => panic!("{key}: {other:?}"),
            }
        }
    }

    proptest::proptest! {
        #[test]
        fn motors_stay_in_unit_interval(
            genes in proptest::collection::vec(proptest::num::u16::ANY, 381),
            s in proptest::collection::vec(-1.0f64..1.0, N_SENSORS * 3),
        ) {
            let mut net = Network::new(&NetworkConfig::default()).unwrap();
            net.set_genes(&genes).unwrap();
            for chunk in s.chunks_exact(N_SENSORS) {
                let m = run(&mut net, chunk.try_into().unwrap());
                proptest::prop_assert!(m.iter().all(|v| (0.0..=1.0).contains(v)), "{m:?}");
            }
        }

        #[test]
        fn params_round_trip_within_one_quantum(
            raw in proptest::collection::vec(0.0f64..1.0, 381),
        ) {
            let net = Network::new(&NetworkConfig::default()).unwrap();
            let p: Vec<f64> = raw
                .iter()
                .zip(net.param_kinds())
                .map(|(&u, k)| if *k == ParamKind::TimeConstant { u } else { 20.0 * u - 10.0 })
                .collect();
            let back = net.decode(&net.encode(&p).unwrap()).unwrap();
            for ((a, b), k) in p.iter().zip(&back).zip(net.param_kinds()) {
                let quantum = if *k == ParamKind::TimeConstant { 1.0 } else { 20.0 } / 65535.0;
                proptest::prop_assert!((a - b).abs() <= 0.5 * quantum + 1e-12, "{a} {b}");
            }
        }
    }
}
