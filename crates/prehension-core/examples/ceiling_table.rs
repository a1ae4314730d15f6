//! The ceiling table's scripted controller on the config's trials (`CFG` = TOML overrides):
//! `cargo run --release -p prehension-core --example ceiling_table`.
use prehension_core::{config::Config, script::run_ceiling};
fn main() {
    let cfg = Config::from_toml(&std::env::var("CFG").unwrap_or_default())
        .unwrap_or_else(|e| panic!("{e}"));
    let out = run_ceiling(&cfg).unwrap_or_else(|e| panic!("{e}"));
    let mut total = 0.0;
    for (i, o) in out.iter().enumerate() {
        total += o.fitness;
        println!(
            "{i:2} first {:?} grasp {} run {} held {} F {:.4}",
            o.first_grasp_step, o.grasp_steps, o.longest_grasp_run, o.held, o.fitness
        );
    }
    println!("F {total:.4}");
}
