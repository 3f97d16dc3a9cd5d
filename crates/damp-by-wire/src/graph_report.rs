//! `damp-by-wire graph-report`: prints the indices a graph run's plant wrote, with the
//! scenario, in the same form as `simulate` (the launcher calls it at the end of a run).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use dbw_physics::indices::Indices;
use dbw_physics::runner::RunSummary;
use serde::Deserialize;

use crate::scenario_args::ScenarioArgs;
use crate::simulate::{Integration, SimulateReport};

/// Flags of `graph-report`.
#[derive(Debug, Clone, Args)]
pub struct GraphReportArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// The indices.json a graph run's plant wrote.
    #[arg(long)]
    pub indices: PathBuf,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// What the plant node writes.
#[derive(Debug, Deserialize)]
struct RunResultFile {
    comfort_ms2: f64,
    road_holding_mm: f64,
    travel_mm: f64,
    power_w: f64,
    samples: u64,
    steps: u64,
    mode: String,
}

/// Reads the plant's file and prints the report.
pub fn run(args: &GraphReportArgs) -> Result<()> {
    let text = std::fs::read_to_string(&args.indices)
        .with_context(|| format!("cannot read {}", args.indices.display()))?;
    let m: RunResultFile = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a graph run's result", args.indices.display()))?;
    let scenario = args.scenario.scenario()?;
    let summary = RunSummary {
        indices: Indices {
            comfort_ms2: m.comfort_ms2,
            road_holding_mm: m.road_holding_mm,
            travel_mm: m.travel_mm,
            power_w: m.power_w,
            samples: m.samples,
        },
        steps: m.steps,
        mismatched_commands: 0,
    };
    let mut report = SimulateReport::new(&scenario, &summary, Integration::Blocks);
    report.integration = format!("ros2 graph, {}", m.mode);
    report.warn_if_empty();
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print!("{}", report.table());
    }
    Ok(())
}
