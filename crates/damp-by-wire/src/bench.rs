//! `damp-by-wire bench`: in-process speed.

use std::time::Instant;

use anyhow::Result;
use clap::Args;
use dbw_physics::runner::{Scenario, run_blocks, run_monolithic};
use serde::Serialize;

use crate::scenario_args::ScenarioArgs;

/// Flags of `bench`.
#[derive(Debug, Clone, Args)]
pub struct BenchArgs {
    /// Runs per case; the fastest counts (the machine is shared and noisy).
    #[arg(long, default_value_t = 5)]
    pub repeat: u32,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Directory of the project's parameter files.
    #[arg(long = "params-dir")]
    pub params_dir: Option<std::path::PathBuf>,
}

/// One measured case.
#[derive(Debug, Clone, Serialize)]
pub struct BenchCase {
    /// What ran.
    pub case: String,
    /// Simulated seconds.
    pub simulated_s: f64,
    /// Model steps (exchange steps × sub-steps).
    pub model_steps: u64,
    /// Fastest wall time [s].
    pub wall_s: f64,
    /// Model steps per second.
    pub model_steps_per_s: f64,
    /// Simulated seconds per wall second.
    pub real_time_factor: f64,
}

fn scenario(
    args: &BenchArgs,
    damper: &str,
    controller: &str,
    road: &str,
    extra: &[&str],
) -> Result<Scenario> {
    let scenario_args = ScenarioArgs {
        damper: Some(damper.into()),
        controller: Some(controller.into()),
        road: Some(road.into()),
        speed_kmh: Some(50.0),
        duration_s: Some(60.0),
        seed: Some(1),
        params: Vec::new(),
        no_default_params: false,
        params_dir: args.params_dir.clone(),
        set: extra.iter().map(|s| s.to_string()).collect(),
    };
    scenario_args.scenario()
}

fn measure(name: &str, scenario: &Scenario, repeat: u32, monolithic: bool) -> Result<BenchCase> {
    let mut best = f64::MAX;
    let mut steps = 0;
    for _ in 0..repeat.max(1) {
        let start = Instant::now();
        let summary = if monolithic {
            run_monolithic(scenario, |_| {})?
        } else {
            run_blocks(scenario, |_| {})?
        };
        best = best.min(start.elapsed().as_secs_f64());
        steps = summary.steps;
    }
    let model_steps = steps * u64::from(scenario.vehicle.integration_substeps);
    Ok(BenchCase {
        case: name.into(),
        simulated_s: scenario.duration_s(),
        model_steps,
        wall_s: best,
        model_steps_per_s: model_steps as f64 / best,
        real_time_factor: scenario.duration_s() / best,
    })
}

/// Runs the cases and prints them.
pub fn run(args: &BenchArgs) -> Result<()> {
    let cases = [
        (
            "mrd fuzzy, road B, blocks",
            scenario(args, "mrd", "fuzzy", "B", &[])?,
            false,
        ),
        (
            "mrd fuzzy, road B, monolithic reference",
            scenario(args, "mrd", "fuzzy", "B", &[])?,
            true,
        ),
        (
            "mrd fuzzy, road A (3570 harmonics), blocks",
            scenario(args, "mrd", "fuzzy", "A", &[])?,
            false,
        ),
        (
            "passive, road B, blocks",
            scenario(args, "passive", "passive", "B", &[])?,
            false,
        ),
        (
            "fd fuzzy linearised drive, road B, blocks",
            scenario(args, "fd", "fuzzy", "B", &[])?,
            false,
        ),
        (
            "fd fuzzy nonlinear drive, road B, blocks",
            scenario(args, "fd", "fuzzy", "B", &["damper.fd.drive:=nonlinear"])?,
            false,
        ),
    ];
    let mut results = Vec::new();
    for (name, sc, mono) in &cases {
        results.push(measure(name, sc, args.repeat, *mono)?);
    }
    if args.json {
        println!("{}", serde_json::to_string(&results)?);
        return Ok(());
    }
    println!(
        "{:<46} {:>10} {:>12} {:>10} {:>14} {:>10}",
        "case", "sim [s]", "model steps", "wall [s]", "steps/s", "x realtime"
    );
    for r in &results {
        println!(
            "{:<46} {:>10.1} {:>12} {:>10.4} {:>14.3e} {:>10.0}",
            r.case, r.simulated_s, r.model_steps, r.wall_s, r.model_steps_per_s, r.real_time_factor
        );
    }
    let blocks = &results[0];
    let mono = &results[1];
    println!(
        "blocks / monolithic wall-time ratio (same scenario, same run): {:.3}",
        blocks.wall_s / mono.wall_s
    );
    println!(
        "target: 5e6 model steps/s for the MRD quarter car (a 60 s run at 0.1 ms in < 0.15 s): measured {:.3e} steps/s, {:.4} s",
        blocks.model_steps_per_s, blocks.wall_s
    );
    Ok(())
}
