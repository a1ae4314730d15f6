//! The 16-bit genome coding of the network's parameters (SPEC.md section 6; the mapping is
//! in the module docs of [`super`]).

/// The largest gene: each parameter is one 16-bit gene (SPEC.md section 6).
pub const GENE_MAX: u16 = 65535;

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
pub(super) fn encode_gene(value: f64, kind: ParamKind, weight_range: f64) -> u16 {
    let (lo, hi) = kind.range(weight_range);
    let u = (value.clamp(lo, hi) - lo) / (hi - lo);
    // u is in [0, 1], so the rounded value is in [0, 65535] and the cast is exact.
    (u * f64::from(GENE_MAX)).round().clamp(0.0, f64::from(GENE_MAX)) as u16
}
