//! `damp-by-wire characteristics`: the damper alone on a sinusoidal stroke.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use dbw_physics::characteristics::{BenchSpec, dissipated_energy_j, run_bench};
use dbw_physics::params::{DamperKind, DamperParams, ParamSet, node};
use dbw_physics::runner::extract_own;
use dbw_physics::signals::{CommandKind, DamperCommand};

use crate::plot::{Series, line_plot};
use crate::scenario_args::{DEFAULT_FILES, default_params_dir};

/// Flags of `characteristics`.
#[derive(Debug, Clone, Args)]
pub struct CharacteristicsArgs {
    /// mrd or fd.
    #[arg(long)]
    pub damper: String,
    /// MRD coil current [A] (the paper's bench test: 0.6 A).
    #[arg(long = "current-a", default_value_t = 0.6)]
    pub current_a: f64,
    /// FD supply pressure [bar] (the paper's bench test: 10 bar); the actuator is
    /// commanded to the full supply pressure.
    #[arg(long = "supply-bar", default_value_t = 10.0)]
    pub supply_bar: f64,
    /// Stroke frequency [Hz].
    #[arg(long = "freq-hz", default_value_t = 1.5)]
    pub freq_hz: f64,
    /// Stroke amplitude [mm].
    #[arg(long = "amplitude-mm", default_value_t = 25.0)]
    pub amplitude_mm: f64,
    /// Output directory for the CSV and the SVG plots.
    #[arg(long)]
    pub out: PathBuf,
    /// Extra parameter files for the damper (after the project's own).
    #[arg(long, num_args = 1..)]
    pub params: Vec<PathBuf>,
}

/// Runs the bench test and writes the files; returns a summary line.
pub fn run(args: &CharacteristicsArgs) -> Result<()> {
    let kind = DamperKind::parse(&args.damper)
        .filter(|k| *k != DamperKind::Passive)
        .with_context(|| format!("--damper `{}`: expected mrd or fd", args.damper))?;
    if !(args.freq_hz > 0.0 && args.amplitude_mm > 0.0) {
        bail!("--freq-hz and --amplitude-mm must be > 0");
    }
    let dir = default_params_dir();
    let mut files: Vec<PathBuf> = DEFAULT_FILES.iter().map(|f| dir.join(f)).collect();
    files.extend(args.params.iter().cloned());
    let mut set = ParamSet::from_files(node::DAMPER, &files)?;
    set.apply_override(&format!("damper_type:={}", kind.as_str()))?;
    let mut command = DamperCommand::default();
    let label = match kind {
        DamperKind::Mrd => {
            command.kind = CommandKind::Current;
            command.current_demand_a = args.current_a;
            format!("MRD at {} A", args.current_a)
        }
        _ => {
            let supply_pa = args.supply_bar * 1e5;
            set.apply_override(&format!("fd.supply.pressure_pa:={supply_pa:?}"))?;
            command.kind = CommandKind::Pressure;
            command.pressure_demand_pa = supply_pa;
            format!("FD at {} bar supply", args.supply_bar)
        }
    };
    let params: DamperParams = extract_own(&set)?;
    // The coil driver clips its demand to [0, i_max]: a current outside it would be run at
    // the limit while the plots said otherwise.
    if kind == DamperKind::Mrd
        && !(args.current_a >= 0.0 && args.current_a <= params.mrd.max_current_a)
    {
        bail!(
            "--current-a {}: expected 0 to the coil's maximum, damper.mrd.max_current_a = {} A",
            args.current_a,
            params.mrd.max_current_a
        );
    }
    let spec = BenchSpec {
        frequency_hz: args.freq_hz,
        amplitude_m: args.amplitude_mm * 1e-3,
        warmup_cycles: 3,
        samples_per_cycle: 2000,
        command,
    };
    let samples = run_bench(&params, &spec)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let csv_path = args.out.join("characteristics.csv");
    let mut w = std::io::BufWriter::new(
        std::fs::File::create(&csv_path)
            .with_context(|| format!("cannot create {}", csv_path.display()))?,
    );
    writeln!(w, "time_s,displacement_m,velocity_m_s,force_n")?;
    for s in &samples {
        writeln!(
            w,
            "{:?},{:?},{:?},{:?}",
            s.time_s, s.displacement_m, s.velocity_m_s, s.force_n
        )?;
    }
    w.flush()?;
    let title = format!(
        "{label}, {} Hz, {} mm stroke amplitude",
        args.freq_hz, args.amplitude_mm
    );
    line_plot(
        &args.out.join("force-velocity.svg"),
        &title,
        "velocity [m/s]",
        "force [kN]",
        &[Series {
            label: "model",
            points: samples
                .iter()
                .map(|s| (s.velocity_m_s, s.force_n * 1e-3))
                .collect(),
        }],
    )?;
    line_plot(
        &args.out.join("force-displacement.svg"),
        &title,
        "displacement [mm]",
        "force [kN]",
        &[Series {
            label: "model",
            points: samples
                .iter()
                .map(|s| (s.displacement_m * 1e3, s.force_n * 1e-3))
                .collect(),
        }],
    )?;
    let (fmin, fmax) = samples.iter().fold((f64::MAX, f64::MIN), |(lo, hi), s| {
        (lo.min(s.force_n), hi.max(s.force_n))
    });
    println!(
        "{title}: force {:.3} to {:.3} kN, energy per cycle {:.2} J; wrote {}, force-velocity.svg, force-displacement.svg in {}",
        fmin * 1e-3,
        fmax * 1e-3,
        dissipated_energy_j(&samples),
        csv_path
            .file_name()
            .map(|n| n.to_string_lossy())
            .unwrap_or_default(),
        args.out.display()
    );
    Ok(())
}
