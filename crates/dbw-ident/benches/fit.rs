//! `cargo bench -p dbw-ident`: wall time of one cost evaluation and of a whole fit on the
//! real data, for the default rule of each damper (release profile). A figure to read, not
//! a test: it asserts nothing about time.
//!
//! `DBW_DATA_DIR` points at the data root (default: ../shared/data beside the repository).
//! `DBW_BENCH_ONLY=mrd` or `fd` runs one damper.

use std::time::Instant;

use dbw_ident::data::{Family, Test, load_family};
use dbw_ident::fit::{FitConfig, Objective, fit};
use dbw_ident::{default_data_dir, model_for, rules};

fn bench(family: Family) -> Result<(), Box<dyn std::error::Error>> {
    let dir = default_data_dir();
    let t0 = Instant::now();
    let tests = load_family(family, &dir)?;
    let load_s = t0.elapsed().as_secs_f64();
    let split = rules::split(&tests, family, None, None, &|t: &Test| t.usable())?;
    let train: Vec<&Test> = split.train.iter().map(|&i| &tests[i]).collect();
    let template = dbw_ident::damper_template(&dbw_physics::params::default_param_files())?;
    let model = model_for(family, &train, &template);
    let cfg = FitConfig::default();
    let objective = Objective::new(model.as_ref(), &train, cfg.fit_cycles)?;
    let mid: Vec<f64> = model.params().iter().map(|s| s.from_unit(0.5)).collect();
    let reps = 5;
    let t1 = Instant::now();
    let mut cost = 0.0;
    for _ in 0..reps {
        cost += objective.cost(&mid);
    }
    let eval_s = t1.elapsed().as_secs_f64() / f64::from(reps);
    let t2 = Instant::now();
    let result = fit(model.as_ref(), &train, &cfg)?;
    let fit_s = t2.elapsed().as_secs_f64();
    println!(
        "{} rule {}: load {load_s:.2} s; one cost evaluation at mid-range parameters {:.1} ms (cost {:.3}); fit {fit_s:.1} s wall on {} threads ({} global evaluations, {} refinement iterations, training cost {:.4})",
        model.name(),
        split.label,
        1e3 * eval_s,
        cost / f64::from(reps),
        cfg.threads,
        result.global_evaluations,
        result.refinement_iterations,
        result.cost
    );
    Ok(())
}

fn main() {
    let only = std::env::var("DBW_BENCH_ONLY").unwrap_or_default();
    for (name, family) in [("mrd", Family::Mrd), ("fd", Family::Fd)] {
        if !only.is_empty() && only != name {
            continue;
        }
        if let Err(e) = bench(family) {
            eprintln!("{name}: {e}");
            std::process::exit(1);
        }
    }
}
