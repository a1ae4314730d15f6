//! `[evolution]`: the genetic algorithm (paper, "The adaptive process"), run by the Python
//! driver and validated here.

use serde::{Deserialize, Serialize};

use super::schema::{Allowed::*, FieldSpec as F, SectionSpec};
use crate::error::{config_err, Result};

/// The genetic algorithm (paper, "The adaptive process").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvolutionConfig {
    /// Genomes per generation (default: 100).
    pub population: usize,
    /// Best genomes that reproduce (default: 20).
    pub parents: usize,
    /// Copies per parent, the first intact (default: 5).
    pub copies_per_parent: usize,
    /// Probability that a bit of a mutated copy is replaced by a random bit (default: 0.015).
    pub mutation_rate: f64,
    /// Generations per replication (default: 400).
    pub generations: usize,
    /// Replications (default: 10).
    pub replications: usize,
    /// Base seed; replication k uses a seed derived from (seed, k) (default: 1).
    pub seed: u64,
    /// Exact early termination of genomes that cannot be selected (default: false).
    pub early_stop: bool,
    /// The order of a new genome's trials under `early_stop` (default: `trial`).
    pub trial_order: TrialOrder,
}

/// The order of a genome's trials under `evolution.early_stop` (`evolution.trial_order`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrialOrder {
    /// Trial index order.
    Trial,
    /// The trials the genome's parent scored lowest first (ties by trial index).
    ParentWeakestFirst,
}

impl Default for EvolutionConfig {
    fn default() -> Self {
        Self {
            population: 100,
            parents: 20,
            copies_per_parent: 5,
            mutation_rate: 0.015,
            generations: 400,
            replications: 10,
            seed: 1,
            early_stop: false,
            trial_order: TrialOrder::Trial,
        }
    }
}

/// The most memory one batch of genomes may take as decoded parameters (8-byte floats):
/// 2 GiB.
pub const MAX_BATCH_BYTES: usize = 1 << 31;

/// The most genomes of `n_params` genes a population or a batch may hold
/// ([`MAX_BATCH_BYTES`] of 8-byte parameters).
pub fn max_genomes(n_params: usize) -> usize {
    // Divided in turn, the same floor as by 8 x n_params, which could overflow.
    MAX_BATCH_BYTES / 8 / n_params.max(1)
}

/// The keys of `[evolution]`.
pub const SPEC: SectionSpec = SectionSpec {
    name: "evolution",
    meaning: "the genetic algorithm (run by the Python driver; validated here)",
    fields: &[
        // 100,000 genomes of 381 genes are 76 MB per generation (the paper: 100).
        F::new("population", "genomes", Int(1, 100_000), "genomes per generation (paper: 100)")
            .also("= parents x copies_per_parent; population x genome length x 8 bytes <= 2 GiB"),
        F::new("parents", "genomes", IntAtLeast(1), "best genomes that reproduce (paper: 20)"),
        // The first copy of each parent is kept intact, so with one copy no genome is new
        // and a generation would have nothing to evaluate.
        F::new("copies_per_parent", "", IntAtLeast(2), "copies per parent, the first intact").why(
            "each parent's first copy is kept intact, the others are mutated; with 1 copy \
                 no genome is new",
        ),
        F::new("mutation_rate", "1/bit", Within(0.0, 1.0), "chance a bit of a copy is redrawn"),
        F::new("generations", "", IntAtLeast(1), "generations per replication (paper: 400)"),
        F::new("replications", "", Int(1, 10_000), "replications (paper: 10)"),
        // A saved config must read back: TOML integers are signed 64-bit.
        F::new("seed", "", Int(0, i64::MAX as u64), "base seed; replication k derives its own")
            .why("2**63 - 1"),
        F::new(
            "early_stop",
            "",
            Bool,
            "stop a genome's evaluation once it cannot be selected; its bound is recorded",
        ),
        F::new(
            "trial_order",
            "",
            OneOf(&["trial", "parent_weakest_first"]),
            "with early_stop: trial order, or the parent's weakest trials first",
        ),
    ],
};

impl EvolutionConfig {
    /// Checks every key of `[evolution]` against [`SPEC`]; `n_params` is the genome length
    /// (`network`), which bounds the population's memory.
    pub(crate) fn validate(&self, n_params: usize) -> Result<()> {
        let s = &SPEC;
        s.int("population", self.population as u64)?;
        s.int("parents", self.parents as u64)?;
        s.int("copies_per_parent", self.copies_per_parent as u64)?;
        // Checked: a product that wraps around (parents = 2**62 + 1, copies = 4 gives 4)
        // must not pass for the population.
        if self.parents.checked_mul(self.copies_per_parent) != Some(self.population) {
            return Err(config_err(
                "evolution.population",
                self.population,
                &format!(
                    "must equal parents * copies_per_parent ({} * {})",
                    self.parents, self.copies_per_parent
                ),
            ));
        }
        let most = max_genomes(n_params);
        if self.population > most {
            return Err(config_err(
                "evolution.population",
                self.population,
                &format!(
                    "evolution.population x the genome length of [network] ({n_params} genes, \
                     from network.internal and network.blocks) x 8 bytes must be at most 2 GiB: \
                     at most {most} genomes"
                ),
            ));
        }
        s.f64("mutation_rate", self.mutation_rate)?;
        s.int("generations", self.generations as u64)?;
        s.int("replications", self.replications as u64)?;
        s.int("seed", self.seed)?;
        Ok(())
    }
}
