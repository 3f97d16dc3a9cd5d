//! `damp-by-wire simulate`: one run in process.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use dbw_physics::runner::{RunSummary, Scenario, StepRecord, run_blocks, run_monolithic};
use serde::Serialize;

use crate::scenario_args::ScenarioArgs;

/// How the run is integrated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Integration {
    /// The blocks exchanging values once per step, as the ROS graph runs them.
    Blocks,
    /// All states in one integrator (the reference for the coupling error).
    Monolithic,
}

/// Flags of `simulate`.
#[derive(Debug, Clone, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// How to integrate.
    #[arg(long, value_enum, default_value_t = Integration::Blocks)]
    pub integration: Integration,
    /// Write every exchange step's values to this CSV file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Accept a run that ends before the settling time (its indices have no samples);
    /// without it that is an error.
    #[arg(long = "allow-no-samples")]
    pub allow_no_samples: bool,
}

/// The result of one run, as printed.
#[derive(Debug, Clone, Serialize)]
pub struct SimulateReport {
    /// Comfort σ(ẍ1) [m/s²].
    pub comfort_ms2: f64,
    /// Road holding σ(x2 − z0) [mm].
    pub road_holding_mm: f64,
    /// r.m.s. suspension travel [mm].
    pub travel_mm: f64,
    /// Mean drive power [W].
    pub power_w: f64,
    /// ISO 2631-1 comfort: r.m.s. of the Wk-weighted ẍ1 [m/s²].
    pub comfort_wk_ms2: f64,
    /// ISO 2631-1 vibration dose value over the counted time [m/s^1.75].
    pub vdv_m_s175: f64,
    /// Exchange steps run.
    pub steps: u64,
    /// Steps that entered the indices.
    pub samples: u64,
    /// Road seed.
    pub seed: u64,
    /// Damper.
    pub damper: String,
    /// Controller.
    pub controller: String,
    /// Road.
    pub road: String,
    /// Speed [km/h].
    pub speed_kmh: f64,
    /// Simulated time [s].
    pub duration_s: f64,
    /// Exchange period [s].
    pub control_period_s: f64,
    /// Settling time excluded from the indices [s].
    pub settle_time_s: f64,
    /// blocks or monolithic.
    pub integration: String,
}

impl SimulateReport {
    /// The report of `summary` for `scenario`.
    pub fn new(scenario: &Scenario, summary: &RunSummary, integration: Integration) -> Self {
        SimulateReport {
            comfort_ms2: summary.indices.comfort_ms2,
            road_holding_mm: summary.indices.road_holding_mm,
            travel_mm: summary.indices.travel_mm,
            power_w: summary.indices.power_w,
            comfort_wk_ms2: summary.indices.comfort_wk_ms2,
            vdv_m_s175: summary.indices.vdv_m_s175,
            steps: summary.steps,
            samples: summary.indices.samples,
            seed: scenario.road.seed,
            damper: scenario.damper.damper_type.as_str().into(),
            controller: scenario.controller.law.as_str().into(),
            road: scenario.road.profile.as_str().into(),
            speed_kmh: scenario.road.speed_kmh,
            duration_s: scenario.duration_s(),
            control_period_s: scenario.period_s(),
            settle_time_s: scenario.simulation.settle_time_s,
            integration: match integration {
                Integration::Blocks => "blocks".into(),
                Integration::Monolithic => "monolithic".into(),
            },
        }
    }

    /// Why the indices are empty, when no step came after the settling time.
    fn emptiness(&self) -> Option<String> {
        (self.samples == 0).then(|| {
            format!(
                "the run ({} s) ends before the settling time ({} s): no samples enter the indices",
                self.duration_s, self.settle_time_s
            )
        })
    }

    /// Says on stderr when no step came after the settling time (the JSON's indices then
    /// read 0 with `samples` 0; the table says "no samples").
    pub fn warn_if_empty(&self) {
        if let Some(why) = self.emptiness() {
            eprintln!("damp-by-wire: warning: {why}");
        }
    }

    /// An error when no step came after the settling time, unless `allowed`.
    pub fn check_samples(&self, allowed: bool) -> Result<()> {
        match self.emptiness() {
            Some(why) if !allowed => anyhow::bail!(
                "{why}; lengthen --duration-s, lower simulation.settle_time_s, or pass --allow-no-samples"
            ),
            Some(_) => {
                self.warn_if_empty();
                Ok(())
            }
            None => Ok(()),
        }
    }

    /// The human-readable table: the scenario line, then the indices (or why there are
    /// none).
    pub fn table(&self) -> String {
        let scenario = format!(
            "damper {} | controller {} | road {} at {} km/h | seed {} | {} s ({} steps of {} ms, {} after {} s settling) | {}\n",
            self.damper,
            self.controller,
            self.road,
            self.speed_kmh,
            self.seed,
            self.duration_s,
            self.steps,
            self.control_period_s * 1e3,
            self.samples,
            self.settle_time_s,
            self.integration,
        );
        if let Some(why) = self.emptiness() {
            return format!("{scenario}no samples: {why}\n");
        }
        format!(
            "{scenario}\
             comfort        sigma(x1'')   {:>10.4} m/s^2\n\
             road holding   sigma(x2-z0)  {:>10.4} mm\n\
             travel         rms(x1-x2)    {:>10.4} mm\n\
             drive power    mean          {:>10.4} W\n\
             ISO 2631-1     a_w (Wk)      {:>10.4} m/s^2\n\
             ISO 2631-1     VDV (Wk)      {:>10.4} m/s^1.75\n",
            self.comfort_ms2,
            self.road_holding_mm,
            self.travel_mm,
            self.power_w,
            self.comfort_wk_ms2,
            self.vdv_m_s175,
        )
    }
}

/// The CSV header of [`csv_row`].
pub const CSV_HEADER: &str = "step,time_s,z0_m,z0_rate_m_s,sprung_displacement_m,sprung_velocity_m_s,unsprung_displacement_m,unsprung_velocity_m_s,sprung_acceleration_m_s2,unsprung_acceleration_m_s2,suspension_deflection_m,suspension_velocity_m_s,tyre_deflection_m,current_demand_a,pressure_demand_pa,desired_force_n,force_n,static_force_n,hysteresis_z,current_a,spool_position_m,actuator_pressure_pa,supply_pressure_pa,drive_power_w";

/// One CSV row of a step record (full precision, so that rows compare exactly).
pub fn csv_row(r: &StepRecord) -> String {
    let s = &r.state;
    let c = &r.command;
    let d = &r.damper;
    let values = [
        r.road.time_s,
        r.road.z0_m,
        r.road.z0_rate_m_s,
        s.sprung_displacement_m,
        s.sprung_velocity_m_s,
        s.unsprung_displacement_m,
        s.unsprung_velocity_m_s,
        s.sprung_acceleration_m_s2,
        s.unsprung_acceleration_m_s2,
        s.suspension_deflection_m,
        s.suspension_velocity_m_s,
        s.tyre_deflection_m,
        c.current_demand_a,
        c.pressure_demand_pa,
        c.desired_force_n,
        d.force_n,
        d.static_force_n,
        d.hysteresis_z,
        d.current_a,
        d.spool_position_m,
        d.actuator_pressure_pa,
        d.supply_pressure_pa,
        d.drive_power_w,
    ];
    let mut row = r.road.step.to_string();
    for v in values {
        row.push(',');
        row.push_str(&format!("{v:?}"));
    }
    row
}

/// Runs the scenario as the flags say and returns the report.
pub fn simulate(args: &SimulateArgs) -> Result<SimulateReport> {
    let scenario = args.scenario.scenario()?;
    let mut writer = match &args.csv {
        Some(path) => {
            let file = std::fs::File::create(path)
                .with_context(|| format!("cannot create {}", path.display()))?;
            let mut w = std::io::BufWriter::new(file);
            writeln!(w, "{CSV_HEADER}")?;
            Some(w)
        }
        None => None,
    };
    let mut io_error = None;
    let bar = crate::progress::Bar::new("simulating", scenario.steps(), "steps", args.json);
    let observer = |rec: &StepRecord| {
        // Every thousand steps: the bar's own cost stays out of a fast run.
        if rec.road.step % 1000 == 999 {
            bar.inc(1000);
        }
        if let Some(w) = writer.as_mut()
            && io_error.is_none()
            && let Err(e) = writeln!(w, "{}", csv_row(rec))
        {
            io_error = Some(e);
        }
    };
    let summary = match args.integration {
        Integration::Blocks => run_blocks(&scenario, observer)?,
        Integration::Monolithic => run_monolithic(&scenario, observer)?,
    };
    bar.finish();
    if let Some(e) = io_error {
        return Err(e).context("cannot write the CSV file");
    }
    if let Some(mut w) = writer {
        w.flush().context("cannot write the CSV file")?;
    }
    if summary.mismatched_commands > 0 {
        eprintln!(
            "warning: {} commands did not fit the damper and were taken as zero",
            summary.mismatched_commands
        );
    }
    let report = SimulateReport::new(&scenario, &summary, args.integration);
    report.check_samples(args.allow_no_samples)?;
    Ok(report)
}

/// `simulate`: run and print.
pub fn run(args: &SimulateArgs) -> Result<()> {
    let report = simulate(args)?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print!("{}", report.table());
    }
    Ok(())
}
