//! `damp-by-wire coupling`: how far exchanging values once per step moves the indices
//! from the monolithic reference, against the exchange rate.

use anyhow::Result;
use clap::Args;
use dbw_physics::indices::Indices;
use dbw_physics::runner::{run_blocks, run_monolithic};
use serde::Serialize;

use crate::scenario_args::ScenarioArgs;

/// Flags of `coupling`.
#[derive(Debug, Clone, Args)]
pub struct CouplingArgs {
    /// Exchange periods to try [ms].
    #[arg(long = "periods-ms", num_args = 1.., default_values_t = [0.25, 0.5, 1.0, 2.0, 5.0])]
    pub periods_ms: Vec<f64>,
    /// Integration sub-step kept fixed across periods [ms].
    #[arg(long = "substep-ms", default_value_t = 0.05)]
    pub substep_ms: f64,
    /// Simulated time per run [s].
    #[arg(long = "duration-s", default_value_t = 30.0)]
    pub duration_s: f64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// One row of the study.
#[derive(Debug, Clone, Serialize)]
pub struct CouplingRow {
    /// Damper and controller.
    pub case: String,
    /// Exchange period [ms].
    pub period_ms: f64,
    /// Exchange rate [Hz].
    pub rate_hz: f64,
    /// Blocks.
    pub blocks: Indices,
    /// Monolithic.
    pub monolithic: Indices,
    /// Relative differences (blocks − monolithic)/monolithic of comfort, road holding,
    /// travel and power.
    pub relative_difference: [f64; 4],
}

fn rel(a: f64, b: f64) -> f64 {
    if b == 0.0 { a - b } else { (a - b) / b }
}

/// Runs the study and prints it.
pub fn run(args: &CouplingArgs) -> Result<()> {
    let cases = [
        ("passive", "passive"),
        ("mrd", "fuzzy"),
        ("mrd", "vsc"),
        ("fd", "fuzzy"),
    ];
    let mut rows = Vec::new();
    for (damper, controller) in cases {
        for &period_ms in &args.periods_ms {
            let substeps = (period_ms / args.substep_ms).round().max(1.0) as u32;
            let sc = ScenarioArgs {
                damper: Some(damper.into()),
                controller: Some(controller.into()),
                road: Some("B".into()),
                speed_kmh: Some(50.0),
                duration_s: Some(args.duration_s),
                seed: Some(1),
                params: Vec::new(),
                no_default_params: false,
                params_dir: None,
                set: vec![
                    format!("simulation.control_period_s:={:?}", period_ms * 1e-3),
                    format!("quarter_car.integration_substeps:={substeps}"),
                    format!("damper.integration_substeps:={substeps}"),
                ],
            }
            .scenario()?;
            let blocks = run_blocks(&sc, |_| {})?.indices;
            let monolithic = run_monolithic(&sc, |_| {})?.indices;
            rows.push(CouplingRow {
                case: format!("{damper} {controller}"),
                period_ms,
                rate_hz: 1e3 / period_ms,
                relative_difference: [
                    rel(blocks.comfort_ms2, monolithic.comfort_ms2),
                    rel(blocks.road_holding_mm, monolithic.road_holding_mm),
                    rel(blocks.travel_mm, monolithic.travel_mm),
                    rel(blocks.power_w, monolithic.power_w),
                ],
                blocks,
                monolithic,
            });
        }
    }
    if args.json {
        println!("{}", serde_json::to_string(&rows)?);
        return Ok(());
    }
    println!(
        "coupling error: blocks exchanging once per period against all states in one integrator\n\
         (road B, 50 km/h, seed 1, {} s, sub-step {} ms in both)",
        args.duration_s, args.substep_ms
    );
    println!(
        "{:<14} {:>9} {:>9} {:>12} {:>12} {:>12} {:>12}",
        "case", "period", "rate", "comfort", "road hold.", "travel", "power"
    );
    for r in &rows {
        let d = r.relative_difference;
        println!(
            "{:<14} {:>6} ms {:>6} Hz {:>+11.4}% {:>+11.4}% {:>+11.4}% {:>+11.4}%",
            r.case,
            r.period_ms,
            r.rate_hz,
            100.0 * d[0],
            100.0 * d[1],
            100.0 * d[2],
            100.0 * d[3]
        );
    }
    Ok(())
}
