//! The evaluation (issue 3): fitness normalisation, sensor ranges, determinism over threads
//! and order, bad input.

use prehension_core::config::Config;
use prehension_core::evaluate::{total_fitness, Evaluator, Outcomes, Population, Request};
use prehension_core::network::Network;
use prehension_core::trial::{
    fitness_norm, is_held, reach_term, run_trial_bounded, StopRule, Trace, TrialOutcome,
    HELD_MIN_RUN_STEPS,
};
use prehension_core::world::World;
use prehension_core::CoreError;
use rand::{Rng, SeedableRng};

/// The plain evaluation's outcomes of `n` genomes of genes, genome-major.
fn plain(ev: &Evaluator, genes: &[u16], n: usize) -> Result<Vec<TrialOutcome>, CoreError> {
    Ok(ev.evaluate(Population::Genes(genes), n, Request::default())?.remove(0).outcomes)
}

/// [`plain`] of parameter values.
fn plain_params(ev: &Evaluator, params: &[f64], n: usize) -> Result<Vec<TrialOutcome>, CoreError> {
    Ok(ev.evaluate(Population::Params(params), n, Request::default())?.remove(0).outcomes)
}

/// A bounded evaluation in trial order: each genome's fitness and whether it stopped.
fn bounded(
    ev: &Evaluator,
    genes: &[u16],
    n: usize,
    bounds: &[f64],
) -> Result<(Vec<f64>, Vec<bool>), CoreError> {
    let request = Request { bounds: Some(bounds), ..Request::default() };
    let out = ev.evaluate(Population::Genes(genes), n, request)?.remove(0);
    Ok((out.fitness, out.stopped))
}

/// A bounded evaluation with each genome's trials in the order `orders`.
fn ordered(
    ev: &Evaluator,
    genes: &[u16],
    n: usize,
    bounds: &[f64],
    orders: &[usize],
) -> Result<Outcomes, CoreError> {
    let request = Request { bounds: Some(bounds), orders: Some(orders), conditions: None };
    Ok(ev.evaluate(Population::Genes(genes), n, request)?.remove(0))
}

fn small() -> Config {
    let mut cfg = Config::default();
    cfg.trials.count = 4;
    cfg.trials.steps = 60;
    cfg.trials.score_from_step = 30;
    cfg
}

fn random_genes(n: usize, p: usize, seed: u64) -> Vec<u16> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n * p).map(|_| rng.random()).collect()
}

#[test]
fn the_normaliser_is_the_papers() {
    assert_eq!(fitness_norm(&Config::default()), 1_803_600.0);
    // A perfect trial (grasp in all 200 scored steps at distance 0) scores 200 * 501.
    let cfg = Config::default();
    let perfect_trial = 200.0 * (reach_term(0.0, 0.25) + cfg.trials.grasp_weight);
    assert_eq!(18.0 * perfect_trial / fitness_norm(&cfg), 1.0);
    // 4 cm: 1 / (1 + 0.25 * 4) = 0.5.
    assert_eq!(reach_term(0.04, 0.25), 0.5);
}

#[test]
fn random_genomes_score_far_below_a_grasp() {
    let mut cfg = Config::default();
    cfg.trials.count = 6;
    let ev = Evaluator::new(cfg, Some(1)).unwrap();
    let genes = random_genes(3, ev.n_params(), 11);
    let out = plain(&ev, &genes, 3).unwrap();
    for f in total_fitness(&out, ev.n_trials()) {
        assert!(f > 0.0 && f < 0.01, "random genome scored {f}");
    }
    for o in &out {
        assert!(o.reach >= 0.0 && o.reach <= 200.0);
        assert!(!o.diverged);
    }
}

#[test]
fn fitness_is_bit_identical_over_threads_repeats_and_order() {
    let cfg = small();
    let one = Evaluator::new(cfg.clone(), Some(1)).unwrap();
    let two = Evaluator::new(cfg, Some(2)).unwrap();
    let p = one.n_params();
    let n = 5;
    let genes = random_genes(n, p, 3);
    let a = plain(&one, &genes, n).unwrap();
    let b = plain(&two, &genes, n).unwrap();
    let c = plain(&two, &genes, n).unwrap();
    let bits = |v: &[prehension_core::trial::TrialOutcome]| {
        v.iter()
            .map(|o| (o.fitness.to_bits(), o.reach.to_bits(), o.final_height_m.to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(bits(&b), bits(&c));
    // Reversed population: reversed results.
    let mut rev = Vec::with_capacity(genes.len());
    for g in (0..n).rev() {
        rev.extend_from_slice(&genes[g * p..(g + 1) * p]);
    }
    let r = plain(&two, &rev, n).unwrap();
    let nt = two.n_trials();
    for g in 0..n {
        assert_eq!(bits(&r[(n - 1 - g) * nt..(n - g) * nt]), bits(&a[g * nt..(g + 1) * nt]));
    }
    // One genome alone gives what it gave in the population.
    let single = plain(&one, &genes[2 * p..3 * p], 1).unwrap();
    assert_eq!(bits(&single), bits(&a[2 * nt..3 * nt]));
    // Genes and their decoded parameters evaluate the same.
    let params = one.network().decode(&genes[..p]).unwrap();
    let from_params = plain_params(&one, &params, 1).unwrap();
    assert_eq!(bits(&from_params), bits(&a[..nt]));
}

#[test]
fn a_recorded_trial_matches_its_evaluation_and_its_sensors_stay_in_range() {
    let cfg = small();
    let ev = Evaluator::new(cfg, Some(1)).unwrap();
    let p = ev.n_params();
    let genes = random_genes(1, p, 5);
    let params = ev.network().decode(&genes).unwrap();
    let outcomes = plain_params(&ev, &params, 1).unwrap();
    for trial in 0..ev.n_trials() {
        let tr = ev.record(&params, trial).unwrap();
        assert_eq!(tr.outcome, outcomes[trial]);
        assert_eq!(tr.steps, 60);
        assert_eq!(tr.sensors.len(), 60 * 21);
        assert_eq!(tr.link_poses.len(), 60 * 27 * 7);
        for s in tr.sensors.chunks(21) {
            for (k, &v) in s.iter().enumerate() {
                let (lo, hi) = if k < 10 { (-1.0, 1.0) } else { (0.0, 1.0) };
                assert!(v >= lo && v <= hi, "sensor {k} = {v}");
            }
        }
        for m in &tr.motors {
            assert!((0.0..=1.0).contains(m));
        }
        // The arm moved: proprioception is not constant.
        let first = &tr.sensors[3..10];
        let last = &tr.sensors[59 * 21 + 3..59 * 21 + 10];
        assert!(first.iter().zip(last).any(|(a, b)| (a - b).abs() > 1e-3));
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let ev = Evaluator::new(small(), Some(1)).unwrap();
    let p = ev.n_params();
    assert!(matches!(plain(&ev, &[], 0), Err(CoreError::Genome(_))));
    assert!(matches!(plain(&ev, &vec![0; p - 1], 1), Err(CoreError::Genome(_))));
    let mut params = vec![0.0; 2 * p];
    params[p + 7] = f64::NAN;
    match plain_params(&ev, &params, 2) {
        Err(CoreError::Genome(m)) => assert!(m.contains("genome 1"), "{m}"),
        other => panic!("{other:?}"),
    }
    params[p + 7] = f64::INFINITY;
    assert!(matches!(plain_params(&ev, &params, 2), Err(CoreError::Genome(_))));
    assert!(matches!(ev.record(&vec![0.0; p], 4), Err(CoreError::Index(_))));
    assert!(matches!(Evaluator::new(small(), Some(0)), Err(CoreError::Config(_))));
}

#[test]
fn another_topology_changes_the_parameter_count() {
    use prehension_core::config::{Block, Group};
    let mut cfg = small();
    cfg.network.blocks = vec![
        Block { from: Group::Vision, to: Group::ArmMotors },
        Block { from: Group::Touch, to: Group::HandMotors },
    ];
    let ev = Evaluator::new(cfg, Some(1)).unwrap();
    // 3*14 + 6*2 weights, 5 + 2 biases, 8 time constants.
    assert_eq!(ev.n_params(), 42 + 12 + 7 + 8);
    assert_eq!(Evaluator::new(Config::default(), Some(1)).unwrap().n_params(), 381);
}

/// Random genomes under the default physics: a whipping arm flings a finger past its range
/// (about 6% of random genomes' trials, SPEC.md section 3), which the breakdown check stops.
/// The evaluation must score such a trial 0 and leave the rest unaffected.
#[test]
fn a_trial_whose_simulation_breaks_down_scores_zero_and_the_rest_are_unaffected() {
    let cfg = Config::default();
    let ev = Evaluator::new(cfg.clone(), Some(2)).unwrap();
    let genes = random_genes(3, ev.n_params(), 2);
    let out = plain(&ev, &genes, 3).unwrap();
    let broken: Vec<usize> = (0..out.len()).filter(|&i| out[i].diverged).collect();
    assert!(!broken.is_empty(), "no trial broke down: find another reproducer");
    for (i, o) in out.iter().enumerate() {
        if o.diverged {
            assert_eq!(o.fitness, 0.0);
        } else {
            assert!(o.fitness.is_finite() && o.fitness > 0.0, "trial {i}: {o:?}");
        }
    }
    // The same outcomes on one thread, where the worlds are reused in another order.
    let again = plain(&Evaluator::new(cfg, Some(1)).unwrap(), &genes, 3).unwrap();
    assert_eq!(out, again);
}

#[test]
fn early_termination_is_exact() {
    let ev = Evaluator::new(small(), Some(2)).unwrap();
    let n = 3;
    let genes = random_genes(n, ev.n_params(), 11);
    let plain = total_fitness(&plain(&ev, &genes, n).unwrap(), ev.n_trials());

    // No bound, or a bound equal to the genome's own fitness: never stopped, bit-identical.
    let (f, stopped) = bounded(&ev, &genes, n, &[f64::NEG_INFINITY; 3]).unwrap();
    assert_eq!((f, stopped), (plain.clone(), vec![false; 3]));
    let (f, stopped) = bounded(&ev, &genes, n, &plain).unwrap();
    assert_eq!((f, stopped), (plain.clone(), vec![false; 3]));

    // A bound the genome cannot reach: stopped, with an upper bound between its real
    // fitness and the bound.
    let bounds: Vec<f64> = plain.iter().map(|f| f + 0.02).collect();
    let (f, stopped) = bounded(&ev, &genes, n, &bounds).unwrap();
    assert_eq!(stopped, vec![true; 3]);
    for g in 0..n {
        assert!(
            plain[g] <= f[g] && f[g] < bounds[g],
            "genome {g}: {} {} {}",
            plain[g],
            f[g],
            bounds[g]
        );
    }
    // An unreachable bound stops before the first step: the bound is a perfect score.
    let (f, stopped) = bounded(&ev, &genes[..ev.n_params()], 1, &[1.5]).unwrap();
    assert!(stopped[0] && (f[0] - 1.0).abs() < 1e-12, "{f:?}");

    // Bad bounds are errors.
    assert!(bounded(&ev, &genes, n, &[0.0; 2]).is_err());
    assert!(bounded(&ev, &genes, n, &[f64::NAN; 3]).is_err());
}

/// Trials a bounded evaluation simulated at least one step of (stopped ones included).
fn trials_run(outcomes: &[prehension_core::trial::TrialOutcome]) -> usize {
    outcomes.iter().filter(|o| o.min_distance_m.is_finite()).count()
}

#[test]
fn the_trial_order_changes_where_a_genome_stops_and_nothing_else() {
    let ev = Evaluator::new(small(), Some(2)).unwrap();
    let (n, nt) = (4, ev.n_trials());
    let genes = random_genes(n, ev.n_params(), 5);
    let plain_trials = plain(&ev, &genes, n).unwrap();
    let plain = total_fitness(&plain_trials, nt);
    let canonical: Vec<usize> = (0..n).flat_map(|_| 0..nt).collect();
    let reversed: Vec<usize> = (0..n).flat_map(|_| (0..nt).rev()).collect();
    // Each genome's own weakest trials first (what a parent's outcomes approximate).
    let weakest: Vec<usize> = plain_trials
        .chunks(nt)
        .flat_map(|row| {
            let mut idx: Vec<usize> = (0..nt).collect();
            idx.sort_by(|&a, &b| row[a].fitness.total_cmp(&row[b].fitness));
            idx
        })
        .collect();
    for orders in [&canonical, &reversed, &weakest] {
        // No bound: every outcome and total is the plain evaluation's, bit for bit.
        let b = ordered(&ev, &genes, n, &[f64::NEG_INFINITY; 4], orders);
        let b = b.unwrap();
        assert_eq!((&b.outcomes, &b.fitness), (&plain_trials, &plain));
        // Its own fitness as the bound: never stopped, the same total bit for bit.
        let b = ordered(&ev, &genes, n, &plain, orders).unwrap();
        assert_eq!((b.fitness, b.stopped), (plain.clone(), vec![false; n]));
        // One bound for all, between the genomes: the genomes that reach it are never
        // stopped, under every order, and keep their plain fitness; a stopped one is below
        // the bound (one just below it may finish unstopped, with its plain fitness).
        let mut sorted = plain.clone();
        sorted.sort_by(f64::total_cmp);
        let bound = 0.5 * (sorted[1] + sorted[2]);
        let b = ordered(&ev, &genes, n, &[bound; 4], orders).unwrap();
        for g in 0..n {
            assert!(plain[g] < bound || !b.stopped[g], "genome {g}");
            if b.stopped[g] {
                assert!(plain[g] <= b.fitness[g] && b.fitness[g] < bound, "genome {g}");
            } else {
                assert_eq!(b.fitness[g].to_bits(), plain[g].to_bits(), "genome {g}");
            }
        }
    }
    // The weakest trials first never run more trials than the canonical order: the sum of
    // the k weakest trials is the smallest sum of k trials, so the bound bites no later.
    let bounds: Vec<f64> = plain.iter().map(|f| f + 0.05).collect();
    let first = ordered(&ev, &genes, n, &bounds, &canonical).unwrap();
    let weak = ordered(&ev, &genes, n, &bounds, &weakest).unwrap();
    assert!(first.stopped.iter().chain(&weak.stopped).all(|&s| s));
    for g in 0..n {
        let rows = g * nt..(g + 1) * nt;
        let (c, w) = (trials_run(&first.outcomes[rows.clone()]), trials_run(&weak.outcomes[rows]));
        assert!(w <= c, "genome {g}: {w} trials run weakest first, {c} in trial order");
    }
    // Orders that are not permutations are errors.
    let bad = |orders: &[usize]| ordered(&ev, &genes, n, &plain, orders);
    assert!(bad(&canonical[1..]).is_err());
    let mut twice = canonical.clone();
    twice[1] = 0;
    assert!(bad(&twice).is_err());
    let mut beyond = canonical.clone();
    beyond[0] = nt;
    assert!(bad(&beyond).is_err());
}

/// The hold metrics of `grasp` (every step of a trial) and `distance_m` from step
/// `score_from` on, computed here independently of the core's counters: (longest run of
/// grasps in the scored steps, grasped at the last step, closest approach over all steps).
fn hold_metrics(grasp: &[bool], distance_m: &[f64], score_from: usize) -> (u32, bool, f64) {
    let longest = grasp[score_from.min(grasp.len())..]
        .split(|g| !g)
        .map(|run| run.len() as u32)
        .max()
        .unwrap_or(0);
    let closest = distance_m.iter().copied().fold(f64::INFINITY, f64::min);
    (longest, grasp.last().copied().unwrap_or(false), closest)
}

#[test]
fn the_hold_metrics_are_those_of_the_recorded_grasp_and_distance() {
    let cfg = small();
    let ev = Evaluator::new(cfg.clone(), Some(2)).unwrap();
    let p = ev.n_params();
    let n = 3;
    let genes = random_genes(n, p, 5);
    let outcomes = plain(&ev, &genes, n).unwrap();
    let nt = ev.n_trials();
    for g in 0..n {
        let params = ev.network().decode(&genes[g * p..(g + 1) * p]).unwrap();
        for t in 0..nt {
            let o = outcomes[g * nt + t];
            let tr = ev.record(&params, t).unwrap();
            assert_eq!(tr.outcome, o);
            let (longest, at_end, closest) =
                hold_metrics(&tr.grasp, &tr.distance_m, cfg.trials.score_from_step);
            assert_eq!(o.longest_grasp_run, longest, "genome {g} trial {t}");
            assert_eq!(o.grasped_at_end, at_end, "genome {g} trial {t}");
            assert_eq!(o.held, longest >= HELD_MIN_RUN_STEPS && at_end);
            assert_eq!(o.held, is_held(o.longest_grasp_run, o.grasped_at_end));
            assert_eq!(o.min_distance_m.to_bits(), closest.to_bits());
            assert!(o.min_distance_m.is_finite() && o.min_distance_m > 0.0);
            assert!(o.longest_grasp_run <= o.grasp_steps);
            assert_eq!(o.grasp_steps == 0, o.longest_grasp_run == 0);
        }
    }
}

/// A trial stopped early keeps the hold metrics of the steps it ran: with a bound set to
/// stop it exactly at step `k`, they are those of the recorded trial's first `k` steps.
#[test]
fn a_stopped_trial_has_the_hold_metrics_of_the_steps_it_ran() {
    let cfg = small();
    let ev = Evaluator::new(cfg.clone(), Some(1)).unwrap();
    let tc = &cfg.trials;
    // A random genome whose hand comes closest to the object after the first scored step
    // (most move away at once), so that stopping before that step changes the minimum.
    let closest_step = |tr: &Trace| {
        (0..tr.steps).min_by(|&a, &b| tr.distance_m[a].total_cmp(&tr.distance_m[b])).unwrap()
    };
    let (params, trial, tr) = (0..40)
        .flat_map(|seed| (0..ev.n_trials()).map(move |t| (seed, t)))
        .find_map(|(seed, t)| {
            let params = ev.network().decode(&random_genes(1, ev.n_params(), seed)).unwrap();
            let tr = ev.record(&params, t).unwrap();
            (closest_step(&tr) > tc.score_from_step + 1).then_some((params, t, tr))
        })
        .expect("no random genome approaches the object late: widen the search");
    let (norm, per_step) = (fitness_norm(&cfg), 1.0 + tc.grasp_weight);
    // Stopped at the closest approach: before the step that reaches it.
    let k = closest_step(&tr);
    // The trial's score before step k, summed as the trial sums it.
    let mut score = 0.0;
    for s in tc.score_from_step..k {
        let g = if tr.grasp[s] { tc.grasp_weight } else { 0.0 };
        score += reach_term(tr.distance_m[s], tc.reach_coefficient_per_cm) + g;
    }
    // Its upper bound at step k plus half a step's drop: above the bound at step k - 1
    // (a step without a grasp drops it by at least grasp_weight / norm), below at step k.
    let bound = (score + ((tc.steps - k) as f64 + 0.5) * per_step) / norm;
    let mut world = World::new(&cfg);
    let mut net = Network::new(&cfg.network).unwrap();
    net.set_params(&params).unwrap();
    let rule = StopRule { before: 0.0, after_max: 0.0, bound };
    let (o, stopped) = run_trial_bounded(&mut world, &mut net, &cfg, trial, rule);
    assert!(stopped);
    let (longest, at_end, closest) =
        hold_metrics(&tr.grasp[..k], &tr.distance_m[..k], tc.score_from_step);
    assert_eq!((o.longest_grasp_run, o.grasped_at_end), (longest, at_end));
    assert_eq!(o.min_distance_m.to_bits(), closest.to_bits());
    assert!(o.min_distance_m > tr.outcome.min_distance_m);
    let grasps = tr.grasp[tc.score_from_step..k].iter().filter(|&&g| g).count() as u32;
    assert_eq!(o.grasp_steps, grasps);

    // Stopped before its first step: nothing measured yet.
    let rule = StopRule { before: 0.0, after_max: 0.0, bound: 1.5 };
    let (o, stopped) = run_trial_bounded(&mut world, &mut net, &cfg, trial, rule);
    assert!(stopped);
    assert_eq!((o.grasp_steps, o.longest_grasp_run, o.grasped_at_end), (0, 0, false));
    assert_eq!(o.min_distance_m, f64::INFINITY);
}
