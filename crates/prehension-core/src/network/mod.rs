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

mod genes;
mod layout;

use genes::encode_gene;
pub use genes::{decode_gene, ParamKind, GENE_MAX};
use layout::{group_size, net_span, out_span, N_ARM, N_HAND};
pub use layout::{
    SensorGroup, ARM_PROPRIO_AT, HAND_PROPRIO_AT, N_MOTORS, N_SENSORS, N_TOUCH, SENSOR_GROUPS,
    TOUCH_AT,
};

use crate::config::{Group, NetworkConfig};
use crate::error::{config_err, CoreError, Result};

/// Guards against configs whose parameter vector could not be allocated.
const MAX_PARAMS: usize = 1 << 24;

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
        cfg.check_blocks()?;
        let mut plans: Vec<Plan> = Vec::with_capacity(cfg.blocks.len());
        let mut n_weights = 0usize;
        for (i, blk) in cfg.blocks.iter().enumerate() {
            if !cfg.recurrent && blk.from == Group::Internal && blk.to == Group::Internal {
                // The recurrence ablation: the block is not built (see NetworkConfig).
                continue;
            }
            let shown = format!("{} -> {}", blk.from.name(), blk.to.name());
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
            return Some(format!("w:{}[{i}]->{}[{j}]", p.from.name(), p.to.name()));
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
mod tests;
