//! Throughput of the simulation: one control step, one 400-step trial, one evaluation
//! (18 trials) and a small population on the rayon pool. Reported as elements per second
//! (control steps/s, evaluations/s).

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use prehension_core::config::{Config, ObjectKind};
use prehension_core::evaluate::{Evaluator, Population, Request};
use prehension_core::world::{ArmCommand, World};
use rand::{Rng, SeedableRng};

fn genes(n: usize, p: usize) -> Vec<u16> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    (0..n * p).map(|_| rng.random()).collect()
}

fn control_step(c: &mut Criterion) {
    let cfg = Config::default();
    let mut w = World::new(&cfg);
    w.reset(&cfg.scene.training_object(ObjectKind::Sphere), &cfg.trials.postures_deg[4]);
    let mut g = c.benchmark_group("world");
    g.throughput(Throughput::Elements(1));
    g.bench_function("control_step", |b| {
        b.iter(|| w.step_control(&ArmCommand::Muscles([0.4; 14]), [-0.5, -0.5]))
    });
    g.finish();
}

fn evaluation(c: &mut Criterion) {
    let cfg = Config::default();
    let steps = cfg.trials.steps as u64;
    let mut g = c.benchmark_group("evaluation");
    g.sample_size(10);
    let one = Evaluator::new(cfg.clone(), Some(1)).expect("default config");
    let p = one.n_params();
    let x = genes(1, p);
    let mut one_trial = cfg.clone();
    one_trial.trials.count = 1;
    let single = Evaluator::new(one_trial, Some(1)).expect("one trial");
    g.throughput(Throughput::Elements(steps));
    g.bench_function("trial_400_steps", |b| {
        b.iter_batched(
            || x.clone(),
            |x| single.evaluate(Population::Genes(&x), 1, Request::default()),
            BatchSize::SmallInput,
        )
    });
    g.throughput(Throughput::Elements(1));
    g.bench_function("genome_18_trials_1_thread", |b| {
        b.iter(|| one.evaluate(Population::Genes(&x), 1, Request::default()))
    });
    let all = Evaluator::new(cfg, None).expect("default config");
    let pop = genes(4, p);
    g.throughput(Throughput::Elements(4));
    g.bench_function("population_4_all_threads", |b| {
        b.iter(|| all.evaluate(Population::Genes(&pop), 4, Request::default()))
    });
    g.finish();
}

criterion_group!(benches, control_step, evaluation);
criterion_main!(benches);
