//! Whole populations x trials on a rayon pool, bit-identical whatever the thread count.
//!
//! Every (genome, trial) pair is one task, so the work is balanced over the threads even
//! when a population is smaller than the pool. A task borrows a [`World`] from a shared
//! stack (built once, reused: a reset copies the scene template, so a trial never depends
//! on what the world simulated before) and its own copy of the network. Outcomes are
//! collected in (genome, trial) order and the fitness of a genome is summed over its trials
//! in trial order, so no result depends on scheduling.

use std::sync::Mutex;

use rayon::prelude::*;

use crate::config::Config;
use crate::error::{CoreError, Result};
use crate::network::Network;
use crate::trial::{
    run_trial, run_trial_bounded, trial_max_fitness, StopRule, Trace, TrialOutcome,
};
use crate::world::World;

/// A population of genomes, row-major (`n x n_params`).
#[derive(Debug, Clone, Copy)]
pub enum Population<'a> {
    /// 16-bit genes, decoded by the network's gene mapping.
    Genes(&'a [u16]),
    /// Parameter values.
    Params(&'a [f64]),
}

/// How [`Evaluator::evaluate`] runs a population; [`Request::default`] is the plain
/// evaluation: every trial of every genome under the evaluator's own config.
#[derive(Debug, Clone, Copy, Default)]
pub struct Request<'a> {
    /// Exact early termination (`evolution.early_stop`): genome `g` stops as soon as its
    /// fitness cannot reach `bounds[g]` (`f64::NEG_INFINITY`: no bound).
    pub bounds: Option<&'a [f64]>,
    /// With `bounds`: genome `g`'s trials run in the order `orders[g * n_trials..]` (a
    /// permutation of the trial indices), e.g. its parent's weakest first.
    pub orders: Option<&'a [usize]>,
    /// Evaluate under each of these configs instead (another scene or trials, the same
    /// network): one [`Outcomes`] per condition. Not with `bounds`.
    pub conditions: Option<&'a [Config]>,
}

/// What an evaluation computed, for one config.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcomes {
    /// Every trial's outcome, `n * n_trials`, genome-major.
    pub outcomes: Vec<TrialOutcome>,
    /// Trials per genome.
    pub n_trials: usize,
    /// Per genome its fitness F, its trials' shares summed in trial order; for a genome
    /// stopped early, an upper bound below its bound.
    pub fitness: Vec<f64>,
    /// Per genome, whether its evaluation stopped early (never without bounds).
    pub stopped: Vec<bool>,
}

impl Outcomes {
    fn plain(outcomes: Vec<TrialOutcome>, n_trials: usize) -> Self {
        let fitness = total_fitness(&outcomes, n_trials);
        let stopped = vec![false; fitness.len()];
        Self { outcomes, n_trials, fitness, stopped }
    }
}

/// Evaluates genomes of one config.
pub struct Evaluator {
    cfg: Config,
    net: Network,
    pool: rayon::ThreadPool,
    worlds: Mutex<Vec<World>>,
}

impl std::fmt::Debug for Evaluator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Evaluator")
            .field("n_params", &self.n_params())
            .field("n_trials", &self.n_trials())
            .field("threads", &self.threads())
            .finish()
    }
}

/// Total fitness F of each genome (eq. 3): the sum of its trials' shares, in trial order.
pub fn total_fitness(outcomes: &[TrialOutcome], n_trials: usize) -> Vec<f64> {
    outcomes.chunks(n_trials.max(1)).map(|c| c.iter().map(|o| o.fitness).sum()).collect()
}

impl Evaluator {
    /// An evaluator for `cfg` (validated) on `threads` threads (`None`: every core).
    pub fn new(cfg: Config, threads: Option<usize>) -> Result<Self> {
        cfg.validate()?;
        if threads == Some(0) {
            return Err(CoreError::Config("threads = 0: must be an integer >= 1".into()));
        }
        let net = Network::new(&cfg.network)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.unwrap_or(0))
            .build()
            .map_err(|e| CoreError::Config(format!("threads: cannot start the pool: {e}")))?;
        Ok(Self { cfg, net, pool, worlds: Mutex::new(Vec::new()) })
    }

    /// The (validated) config.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// Free parameters per genome.
    pub fn n_params(&self) -> usize {
        self.net.n_params()
    }

    /// Trials per evaluation.
    pub fn n_trials(&self) -> usize {
        self.cfg.trials.count
    }

    /// Threads of the pool.
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// The network (parameter layout, decoding and encoding).
    pub fn network(&self) -> &Network {
        &self.net
    }

    /// Every genome's parameter values are valid (checked before simulating any).
    fn check_values(&self, params: &[f64]) -> Result<()> {
        let mut probe = self.net.clone();
        for (g, row) in params.chunks(self.n_params()).enumerate() {
            probe.set_params(row).map_err(|e| CoreError::Genome(format!("genome {g}: {e}")))?;
        }
        Ok(())
    }

    fn check_rows(&self, len: usize, n: usize) -> Result<()> {
        let p = self.n_params();
        if n == 0 {
            return Err(CoreError::Genome(format!(
                "empty population: expected at least 1 genome of {p} parameters"
            )));
        }
        if len != n * p {
            return Err(CoreError::Genome(format!(
                "expected {n} genomes x {p} parameters = {} values, got {len}",
                n * p
            )));
        }
        Ok(())
    }

    /// Evaluates `n` genomes as `request` says: one [`Outcomes`] per condition of
    /// `request.conditions`, or one under this evaluator's config. Bit for bit the same
    /// whatever the thread count; a genome not stopped has the plain evaluation's outcomes
    /// and fitness whatever its bound and trial order.
    pub fn evaluate(
        &self,
        population: Population<'_>,
        n: usize,
        request: Request<'_>,
    ) -> Result<Vec<Outcomes>> {
        let decoded;
        let params = match population {
            Population::Params(params) => params,
            Population::Genes(genes) => {
                decoded = self.decode_rows(genes, n)?;
                &decoded
            }
        };
        match (request.conditions, request.bounds) {
            (Some(_), Some(_)) => Err(CoreError::Genome(
                "bounds and conditions cannot be combined: evaluate the conditions unbounded".into(),
            )),
            (Some(conditions), None) => Ok(self
                .evaluate_params_conditions(conditions, params, n)?
                .into_iter()
                .zip(conditions)
                .map(|(outcomes, cfg)| Outcomes::plain(outcomes, cfg.trials.count))
                .collect()),
            (None, Some(bounds)) => {
                let nt = self.n_trials();
                let canonical: Vec<usize>;
                let orders = match request.orders {
                    Some(orders) => orders,
                    None => {
                        canonical = (0..n).flat_map(|_| 0..nt).collect();
                        &canonical
                    }
                };
                Ok(vec![self.evaluate_params_bounded_ordered(params, n, bounds, orders)?])
            }
            (None, None) if request.orders.is_some() => Err(CoreError::Genome(
                "orders are only used with bounds (the order of a plain evaluation changes nothing)"
                    .into(),
            )),
            (None, None) => Ok(vec![Outcomes::plain(self.evaluate_params(params, n)?, self.n_trials())]),
        }
    }

    /// `n` genomes of genes (row-major) as parameter values.
    fn decode_rows(&self, genes: &[u16], n: usize) -> Result<Vec<f64>> {
        self.check_rows(genes.len(), n)?;
        let mut params = Vec::with_capacity(genes.len());
        for row in genes.chunks(self.n_params()) {
            params.extend(self.net.decode(row)?);
        }
        Ok(params)
    }

    /// Evaluates `n` genomes of parameter values (row-major, `n x n_params`).
    fn evaluate_params(&self, params: &[f64], n: usize) -> Result<Vec<TrialOutcome>> {
        self.check_rows(params.len(), n)?;
        let p = self.n_params();
        self.check_values(params)?;
        let nt = self.n_trials();
        let out = self.pool.install(|| {
            (0..n * nt)
                .into_par_iter()
                .map(|task| {
                    let (g, t) = (task / nt, task % nt);
                    let mut net = self.net.clone();
                    net.set_params(&params[g * p..(g + 1) * p]).expect("validated above");
                    let mut world = self.take_world();
                    let o = guarded_trial(&mut world, &mut net, &self.cfg, t, None);
                    self.give_world(world);
                    o
                })
                .collect()
        });
        Ok(out)
    }

    /// The bounded evaluation (see [`Request::bounds`]) with genome `g`'s trials run in the order
    /// `orders[g * n_trials..(g + 1) * n_trials]` (a permutation of the trial indices), e.g.
    /// its parent's weakest trials first so that the bound bites sooner. The order changes
    /// only where a genome stops: one that is not stopped has its fitness summed over its
    /// trials in trial order, so it is [`Self::evaluate_params`]'s bit for bit whatever the
    /// order; a stopped one's fitness is an upper bound below its bound (the sum of the trials
    /// run, in the order run, plus what the rest could add), so a genome that reaches its
    /// bound is never stopped and the genomes above any bound are the same under every order.
    /// Outcomes are returned in trial order.
    fn evaluate_params_bounded_ordered(
        &self,
        params: &[f64],
        n: usize,
        bounds: &[f64],
        orders: &[usize],
    ) -> Result<Outcomes> {
        self.check_rows(params.len(), n)?;
        if bounds.len() != n {
            return Err(CoreError::Genome(format!(
                "expected {n} bounds, one per genome, got {}",
                bounds.len()
            )));
        }
        if let Some(g) = bounds.iter().position(|b| b.is_nan()) {
            return Err(CoreError::Genome(format!("bound of genome {g} is NaN")));
        }
        let nt = self.n_trials();
        check_orders(orders, n, nt)?;
        let p = self.n_params();
        self.check_values(params)?;
        let trial_max = trial_max_fitness(&self.cfg);
        let results: Vec<(Vec<TrialOutcome>, f64, bool)> = self.pool.install(|| {
            (0..n)
                .into_par_iter()
                .map(|g| {
                    let mut net = self.net.clone();
                    net.set_params(&params[g * p..(g + 1) * p]).expect("validated above");
                    let mut world = self.take_world();
                    let mut outcomes = vec![TrialOutcome::default(); nt];
                    let mut done = 0.0; // the trials run so far, summed in the order run
                    let mut stopped = false;
                    for (k, &t) in orders[g * nt..(g + 1) * nt].iter().enumerate() {
                        let rule = StopRule {
                            before: done,
                            after_max: (nt - 1 - k) as f64 * trial_max,
                            bound: bounds[g],
                        };
                        let (o, stop) =
                            guarded(|| run_trial_bounded(&mut world, &mut net, &self.cfg, t, rule));
                        outcomes[t] = o;
                        done += o.fitness;
                        if stop {
                            done += rule.after_max;
                            stopped = true;
                            break;
                        }
                    }
                    self.give_world(world);
                    // Not stopped: the same left-to-right sum as `total_fitness`, bit for bit.
                    let total =
                        if stopped { done } else { outcomes.iter().map(|o| o.fitness).sum() };
                    (outcomes, total, stopped)
                })
                .collect()
        });
        let mut out = Outcomes {
            outcomes: Vec::with_capacity(n * nt),
            n_trials: nt,
            fitness: Vec::with_capacity(n),
            stopped: Vec::with_capacity(n),
        };
        for (outcomes, total, stopped) in results {
            out.outcomes.extend(outcomes);
            out.fitness.push(total);
            out.stopped.push(stopped);
        }
        Ok(out)
    }

    /// Evaluates the same `n` genomes of parameter values under each of `conditions` (configs
    /// that differ from this evaluator's in their scene or trials, e.g. the object's position
    /// or the object itself, but have its network) on this evaluator's pool, every
    /// (condition, genome, trial) one task. Returns per condition its `n * n_trials`
    /// outcomes, genome-major: those of an [`Evaluator`] of that condition, bit for bit.
    fn evaluate_params_conditions(
        &self,
        conditions: &[Config],
        params: &[f64],
        n: usize,
    ) -> Result<Vec<Vec<TrialOutcome>>> {
        self.check_rows(params.len(), n)?;
        self.check_values(params)?;
        let p = self.n_params();
        let mut nets = Vec::with_capacity(conditions.len());
        for (c, cfg) in conditions.iter().enumerate() {
            cfg.validate().map_err(|e| CoreError::Config(format!("condition {c}: {e}")))?;
            let net = Network::new(&cfg.network)?;
            if net.n_params() != p {
                return Err(CoreError::Config(format!(
                    "condition {c}: its network has {} parameters, this evaluator's {p}",
                    net.n_params()
                )));
            }
            nets.push(net);
        }
        // One stack of worlds per condition: a world is built from its condition's scene.
        let worlds: Vec<Mutex<Vec<World>>> =
            conditions.iter().map(|_| Mutex::new(Vec::new())).collect();
        let tasks: Vec<(usize, usize)> = conditions
            .iter()
            .enumerate()
            .flat_map(|(c, cfg)| (0..n * cfg.trials.count).map(move |task| (c, task)))
            .collect();
        let outcomes: Vec<TrialOutcome> = self.pool.install(|| {
            tasks
                .par_iter()
                .map(|&(c, task)| {
                    let cfg = &conditions[c];
                    let nt = cfg.trials.count;
                    let (g, t) = (task / nt, task % nt);
                    let mut net = nets[c].clone();
                    net.set_params(&params[g * p..(g + 1) * p]).expect("validated above");
                    let spare = worlds[c].lock().unwrap_or_else(|e| e.into_inner()).pop();
                    let mut world = spare.unwrap_or_else(|| World::new(cfg));
                    let o = guarded_trial(&mut world, &mut net, cfg, t, None);
                    worlds[c].lock().unwrap_or_else(|e| e.into_inner()).push(world);
                    o
                })
                .collect()
        });
        let mut rest = outcomes.as_slice();
        Ok(conditions
            .iter()
            .map(|cfg| {
                let (head, tail) = rest.split_at(n * cfg.trials.count);
                rest = tail;
                head.to_vec()
            })
            .collect())
    }

    /// Runs trial `trial` of one genome of parameter values and records every step.
    pub fn record(&self, params: &[f64], trial: usize) -> Result<Trace> {
        if trial >= self.n_trials() {
            return Err(CoreError::Index(format!(
                "trial = {trial}: must be in [0, {})",
                self.n_trials()
            )));
        }
        self.check_rows(params.len(), 1)?;
        let mut net = self.net.clone();
        net.set_params(params)?;
        let mut world = self.take_world();
        let mut trace = Trace::default();
        trace.outcome = guarded_trial(&mut world, &mut net, &self.cfg, trial, Some(&mut trace));
        self.give_world(world);
        Ok(trace)
    }

    fn take_world(&self) -> World {
        let spare = self.worlds.lock().unwrap_or_else(|e| e.into_inner()).pop();
        spare.unwrap_or_else(|| World::new(&self.cfg))
    }

    fn give_world(&self, w: World) {
        self.worlds.lock().unwrap_or_else(|e| e.into_inner()).push(w);
    }
}

/// [`run_trial`], with a panic inside Rapier counted as a diverged trial. The world checks
/// that its state is finite and physical after every Rapier step and steps no further once
/// it is not, so Rapier never sees a NaN joint coordinate (on which it panics; it did with
/// the retired `physics.substeps = 2`, a NaN born in one substep reaching the next): the
/// guard keeps a panic that is not foreseen from killing the whole batch. The world is
/// rebuilt from its templates at the next reset, so it stays usable.
fn guarded_trial(
    world: &mut World,
    net: &mut Network,
    cfg: &Config,
    index: usize,
    trace: Option<&mut Trace>,
) -> TrialOutcome {
    guarded(|| (run_trial(world, net, cfg, index, trace), false)).0
}

/// Checks that `orders` holds `n` permutations of `0..nt`.
fn check_orders(orders: &[usize], n: usize, nt: usize) -> Result<()> {
    if orders.len() != n * nt {
        return Err(CoreError::Genome(format!(
            "expected {} trial indices in orders ({n} genomes x {nt} trials), got {}",
            n * nt,
            orders.len()
        )));
    }
    for (g, row) in orders.chunks(nt.max(1)).enumerate() {
        let mut seen = vec![false; nt];
        for &t in row {
            if t >= nt || std::mem::replace(&mut seen[t], true) {
                return Err(CoreError::Genome(format!(
                    "orders of genome {g}: must be a permutation of the trials 0..{nt}, got {row:?}"
                )));
            }
        }
    }
    Ok(())
}

/// Runs `f`, a trial; a panic inside it becomes a diverged, unstopped trial.
fn guarded(f: impl FnOnce() -> (TrialOutcome, bool)) -> (TrialOutcome, bool) {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
        .unwrap_or((TrialOutcome { diverged: true, ..TrialOutcome::default() }, false))
}
