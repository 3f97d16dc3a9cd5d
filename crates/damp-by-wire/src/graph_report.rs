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
    /// The latency.json a real-time run's plant wrote (shown when given).
    #[arg(long)]
    pub latency: Option<PathBuf>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The loop latency a real-time plant measured (car state out to damper state in).
#[derive(Debug, Deserialize, serde::Serialize)]
struct LatencyFile {
    samples: u64,
    median_s: f64,
    p99_s: f64,
    max_s: f64,
    skipped_ticks: u64,
}

impl LatencyFile {
    fn line(&self) -> String {
        format!(
            "loop latency (real time)     median {:.3} ms, p99 {:.3} ms, max {:.3} ms over {} samples; {} timer ticks skipped\n",
            self.median_s * 1e3,
            self.p99_s * 1e3,
            self.max_s * 1e3,
            self.samples,
            self.skipped_ticks
        )
    }
}

/// What the plant node writes.
#[derive(Debug, Deserialize)]
struct RunResultFile {
    comfort_ms2: f64,
    road_holding_mm: f64,
    travel_mm: f64,
    power_w: f64,
    comfort_wk_ms2: f64,
    vdv_m_s175: f64,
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
            comfort_wk_ms2: m.comfort_wk_ms2,
            vdv_m_s175: m.vdv_m_s175,
            samples: m.samples,
        },
        steps: m.steps,
        mismatched_commands: 0,
    };
    let mut report = SimulateReport::new(&scenario, &summary, Integration::Blocks);
    report.integration = format!("ros2 graph, {}", m.mode);
    report.warn_if_empty();
    let latency: Option<LatencyFile> = match &args.latency {
        None => None,
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            Some(
                serde_json::from_str(&text)
                    .with_context(|| format!("{} is not a plant's latency file", path.display()))?,
            )
        }
    };
    if args.json {
        let mut value = serde_json::to_value(&report)?;
        if let (Some(l), Some(obj)) = (&latency, value.as_object_mut()) {
            obj.insert("latency".into(), serde_json::to_value(l)?);
        }
        println!("{value}");
    } else {
        print!("{}", report.table());
        if let Some(l) = &latency {
            print!("{}", l.line());
        }
    }
    Ok(())
}
