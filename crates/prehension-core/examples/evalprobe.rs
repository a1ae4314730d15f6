use prehension_core::{config::*, evaluate::*};
use rand::{Rng, SeedableRng};
fn main() {
    let cfg = Config::from_toml(&std::env::var("CFG").unwrap_or_default()).unwrap();
    let threads: usize = std::env::var("T").ok().and_then(|s| s.parse().ok()).unwrap_or(2);
    let n: usize = std::env::var("N").ok().and_then(|s| s.parse().ok()).unwrap_or(4);
    let ev = Evaluator::new(cfg, Some(threads)).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let genes: Vec<u16> = (0..n * ev.n_params()).map(|_| rng.random()).collect();
    let t = std::time::Instant::now();
    let out = ev.evaluate_genes(&genes, n).unwrap();
    let el = t.elapsed().as_secs_f64();
    let f = total_fitness(&out, ev.n_trials());
    println!("fitness {:?}", f);
    println!("grasp steps {:?}", out.iter().map(|o| o.grasp_steps).collect::<Vec<_>>());
    println!("diverged {} fell {}", out.iter().filter(|o| o.diverged).count(), out.iter().filter(|o| o.fell).count());
    let steps = (n * ev.n_trials() * ev.config().trials.steps) as f64;
    println!("{:.2} s, {:.0} control steps/s, {:.3} evaluations/s", el, steps / el, n as f64 / el);
}
