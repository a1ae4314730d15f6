//! Random search of scripted approaches per trial: `cargo run --release --example ceiling [samples] [trial]`.
use prehension_core::{config::*, script::*, world::*};
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(64);
    let only: Option<usize> = args.get(2).and_then(|s| s.parse().ok());
    let cfg = script_config(
        &Config::from_toml(&std::env::var("CFG").unwrap_or_default())
            .unwrap_or_else(|e| panic!("{e}")),
    );
    let trials: Vec<usize> = match only {
        Some(t) => vec![t],
        None => (0..cfg.trials.count).collect(),
    };
    let mut total = 0.0;
    let mut found = Vec::new();
    for &t in &trials {
        let kind = prehension_core::trial::trial_kind(&cfg, t);
        let samples: Vec<Approach> = (0..n)
            .map(|i| {
                let mut r = rand_chacha::ChaCha8Rng::seed_from_u64((t * 100000 + i) as u64);
                let mut ap = Approach::for_object(kind);
                ap.palm_down = if std::env::var("DOWN").is_ok() {
                    std::env::var("DOWN").unwrap() == "1"
                } else {
                    r.random_bool(0.5)
                };
                ap.tilt_rad = r.random_range(-0.5..0.5);
                ap.across_m = r.random_range(-0.02..0.02);
                ap.along_m = r.random_range(0.02..0.07);
                ap.gap_m = r.random_range(-0.012..0.004);
                ap.reach_s = r.random_range(0.7..1.6);
                ap.close_from_s = Some(0.0);
                let lmax: f64 =
                    std::env::var("LIFTMAX").ok().and_then(|s| s.parse().ok()).unwrap_or(2.1);
                let lift_at = r.random_range(ap.reach_s + 0.05..lmax.max(ap.reach_s + 0.1));
                ap.close_s = lift_at - ap.reach_s;
                ap.lift_duration_s = r.random_range(0.2..0.8);
                ap.lift_m = r.random_range(0.03..0.08);
                ap
            })
            .collect();
        let res: Vec<(usize, prehension_core::trial::TrialOutcome)> = samples
            .par_iter()
            .enumerate()
            .map_init(|| World::new(&cfg), |w, (i, ap)| (i, run_scripted_trial(w, t, ap, None)))
            .collect();
        let best = res.iter().max_by(|a, b| a.1.fitness.total_cmp(&b.1.fitness)).unwrap();
        let ap = samples[best.0];
        total += best.1.fitness;
        found.push((t, ap));
        let held =
            res.iter().filter(|r| r.1.longest_grasp_run >= 100 && r.1.grasped_at_end).count();
        println!(
            "trial {t:2} {kind:?}: best F_trial {:.4} (x18 {:.3}) grasp {} first {:?} run {} end {} | held in {held}/{n} | down {} tilt {:.3} across {:.4} along {:.4} gap {:.4} reach {:.2} lift_at {:.2} dur {:.2} lift {:.3}",
            best.1.fitness, best.1.fitness * 18.0, best.1.grasp_steps, best.1.first_grasp_step, best.1.longest_grasp_run, best.1.grasped_at_end,
            ap.palm_down, ap.tilt_rad, ap.across_m, ap.along_m, ap.gap_m, ap.reach_s, ap.reach_s + ap.close_s, ap.lift_duration_s, ap.lift_m
        );
    }
    println!("total F {total:.4}");
    for (t, ap) in &found {
        println!(
            "    ({t}, {}, {:?}, {:?}, {:?}, {:?}, {:?}, {:?}, {:?}, {:?}),",
            ap.palm_down,
            ap.tilt_rad,
            ap.across_m,
            ap.along_m,
            ap.gap_m,
            ap.reach_s,
            ap.reach_s + ap.close_s,
            ap.lift_duration_s,
            ap.lift_m
        );
    }
}
