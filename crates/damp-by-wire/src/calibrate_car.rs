//! `damp-by-wire calibrate-car`: the car and road A that the paper's passive rows imply
//! (see [`dbw_ident::car_calibration`]), written as a parameter file that
//! `table2 --car calibrated` reads after params/.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use dbw_ident::car_calibration::{Bounds, Calibration, PassiveTarget, calibrate};
use dbw_physics::params::RoadKind;

use crate::scenario_args::ScenarioArgs;
use dbw_table2::{PAPER, Road, System};

/// Flags of `calibrate-car`.
#[derive(Debug, Clone, Args)]
pub struct CalibrateCarArgs {
    /// Write calibrated.yaml (the parameter set) and calibration.json here
    /// (`--out params/cars` replaces the project's calibrated car).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object instead of the text.
    #[arg(long)]
    pub json: bool,
}

/// The paper's passive rows as targets.
pub fn paper_targets() -> Vec<PassiveTarget> {
    PAPER
        .iter()
        .filter(|p| p.0 == System::Passive)
        .map(|p| PassiveTarget {
            speed_kmh: f64::from(p.1),
            road: match p.2 {
                Road::Poor => RoadKind::B,
                Road::Good => RoadKind::A,
            },
            comfort_ms2: p.3,
            road_holding_mm: p.4,
        })
        .collect()
}

/// Fits the project's car and road A to the paper's passive rows.
pub fn compute() -> Result<Calibration> {
    let base = ScenarioArgs {
        damper: Some("passive".into()),
        controller: Some("passive".into()),
        road: None,
        speed_kmh: None,
        duration_s: None,
        seed: None,
        params: Vec::new(),
        no_default_params: false,
        params_dir: None,
        set: Vec::new(),
    }
    .scenario()?;
    Ok(calibrate(
        &base.vehicle,
        &base.road,
        base.damper.passive.damping_n_s_per_m,
        &paper_targets(),
        &Bounds::default(),
    ))
}

/// The parameter file of a calibration: the fitted quarter car and road A's shape.
pub fn parameter_file(c: &Calibration) -> String {
    let v = &c.vehicle;
    let r = &c.road_a;
    let mut s = String::new();
    // Values in full ({:?}): the test that keeps this file current compares them exactly.
    let _ = write!(
        s,
        "# The car and road A that the paper's passive rows of Table 2 imply, fitted by\n\
         # `damp-by-wire calibrate-car --out params/cars` (read after params/ by\n\
         # `table2 --car calibrated`). Spectral fit residual per cell in calibration.json\n\
         # beside this file; the time-domain passive rows are table2's.\n\
         quarter_car:\n  ros__parameters:\n\
         \x20   sprung_mass_kg: {:?}\n\
         \x20   unsprung_mass_kg: {:?}\n\
         \x20   suspension_stiffness_n_per_m: {:?}\n\
         \x20   tyre_stiffness_n_per_m: {:?}\n\
         \x20   tyre_damping_n_s_per_m: {:?}\n\
         road_generator:\n  ros__parameters:\n    road_a:\n\
         \x20     break_wavenumber_cycles_per_m: {:?}\n\
         \x20     exponent_below_break: {:?}\n\
         \x20     exponent_above_break: {:?}\n\
         \x20     min_wavenumber_cycles_per_m: {:?}\n\
         # The controller's model of the plant: eq 10's k_s is the car's.\n\
         controller:\n  ros__parameters:\n    vsc:\n\
         \x20     suspension_stiffness_n_per_m: {:?}\n",
        v.sprung_mass_kg,
        v.unsprung_mass_kg,
        v.suspension_stiffness_n_per_m,
        v.tyre_stiffness_n_per_m,
        v.tyre_damping_n_s_per_m,
        r.break_wavenumber_cycles_per_m,
        r.exponent_below_break,
        r.exponent_above_break,
        r.min_wavenumber_cycles_per_m,
        v.suspension_stiffness_n_per_m,
    );
    s
}

/// The calibration as text.
pub fn render(c: &Calibration) -> String {
    let v = &c.vehicle;
    let r = &c.road_a;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Calibrated car: m1 {:.1} kg, m2 {:.1} kg, k_s {:.0} N/m, k_t {:.0} N/m, c2 {:.0} N s/m",
        v.sprung_mass_kg,
        v.unsprung_mass_kg,
        v.suspension_stiffness_n_per_m,
        v.tyre_stiffness_n_per_m,
        v.tyre_damping_n_s_per_m
    );
    let _ = writeln!(
        s,
        "Road A: n0 {:.4} cycles/m (f_c {}), n1 {:.3}, n2 {:.3}; r.m.s. over its band {:.4} m (the paper: 0.012 m)",
        r.break_wavenumber_cycles_per_m,
        c.road_a_break_hz
            .iter()
            .map(|(kmh, hz)| format!("{hz:.2} Hz at {kmh:.0} km/h"))
            .collect::<Vec<_>>()
            .join(", "),
        r.exponent_below_break,
        r.exponent_above_break,
        c.road_a_rms_m
    );
    let _ = writeln!(
        s,
        "{:<16} {:>10} {:>22} {:>22}",
        "cell", "c N s/m", "sigma(x1'') [paper]", "sigma(x2-z0) mm [paper]"
    );
    for cell in &c.cells {
        let t = &cell.target;
        let _ = writeln!(
            s,
            "{:<16} {:>10.0} {:>8.3} [{:.2}] {:+5.1} % {:>8.2} [{:.1}] {:+5.1} %",
            format!(
                "{:.0} km/h {}",
                t.speed_kmh,
                if t.road == RoadKind::A {
                    "good"
                } else {
                    "poor"
                }
            ),
            cell.damping_n_s_per_m,
            cell.comfort_ms2,
            t.comfort_ms2,
            100.0 * cell.comfort_error,
            cell.road_holding_mm,
            t.road_holding_mm,
            100.0 * cell.road_holding_error
        );
    }
    let _ = writeln!(
        s,
        "sum of ln(ours/paper)^2: {:.5} (the typical car: {:.5}); {} spectral evaluations",
        c.cost, c.base_cost, c.evaluations
    );
    s
}

/// Writes calibrated.yaml and calibration.json into `dir`.
pub fn write(dir: &Path, c: &Calibration) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    std::fs::write(dir.join("calibrated.yaml"), parameter_file(c))
        .with_context(|| format!("cannot write {}", dir.join("calibrated.yaml").display()))?;
    std::fs::write(
        dir.join("calibration.json"),
        serde_json::to_string_pretty(c)? + "\n",
    )
    .with_context(|| format!("cannot write {}", dir.join("calibration.json").display()))?;
    Ok(())
}

/// `calibrate-car`.
pub fn run(args: &CalibrateCarArgs) -> Result<()> {
    let c = compute()?;
    if let Some(dir) = &args.out {
        write(dir, &c)?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&c)?);
    } else {
        print!("{}", render(&c));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// params/cars/calibrated.yaml is what the calibration gives today (regenerate it with
    /// `damp-by-wire calibrate-car --out params/cars`).
    #[test]
    fn the_committed_calibrated_car_is_current() {
        let c = compute().expect("the calibration runs");
        let dir = crate::scenario_args::default_params_dir().join("cars");
        let committed = std::fs::read_to_string(dir.join("calibrated.yaml"))
            .expect("params/cars/calibrated.yaml");
        assert_eq!(
            committed,
            parameter_file(&c),
            "params/cars/calibrated.yaml is stale: run damp-by-wire calibrate-car --out params/cars"
        );
        let json = std::fs::read_to_string(dir.join("calibration.json"))
            .expect("params/cars/calibration.json");
        assert_eq!(json, serde_json::to_string_pretty(&c).expect("json") + "\n");
    }
}
