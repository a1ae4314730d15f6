//! A target for `perf`: evaluates N random genomes (paper protocol) on one thread and prints
//! the wall time and a hash of every trial's outcome (the same hash = the same bits).
//!
//! `cargo run --release -p prehension-core --example profile [N]`; set `PREHENSION_TOML` to a
//! TOML text to change the configuration, e.g. `PREHENSION_TOML=$'[physics]\nccd=true'`.
//! Build with `CARGO_PROFILE_RELEASE_DEBUG=true` for symbols.
use prehension_core::config::Config;
use prehension_core::evaluate::{Evaluator, Population, Request};
use rand::{Rng, SeedableRng};

fn main() {
    let n: usize = std::env::args().nth(1).map_or(2, |s| s.parse().expect("N is a count"));
    let cfg = match std::env::var("PREHENSION_TOML") {
        Ok(text) => Config::from_toml(&text).unwrap_or_else(|e| panic!("{e}")),
        Err(_) => Config::default(),
    };
    let ev = Evaluator::new(cfg, Some(1)).expect("a valid configuration");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    let genes: Vec<u16> = (0..n * ev.n_params()).map(|_| rng.random()).collect();
    let start = std::time::Instant::now();
    let trials = ev
        .evaluate(Population::Genes(&genes), n, Request::default())
        .expect("genes of the right length")
        .remove(0)
        .outcomes;
    let secs = start.elapsed().as_secs_f64();
    let hash = trials
        .iter()
        .flat_map(|t| [t.fitness, t.reach, t.final_height_m])
        .fold(0u64, |h, x| h.rotate_left(7) ^ x.to_bits());
    let total: f64 = trials.iter().map(|t| t.fitness).sum();
    println!("{n} genomes in {secs:.3} s: {:.3} evaluations/s; outcome hash {hash:016x}, fitness sum {total:.6e}", n as f64 / secs);
}
