//! `damp-by-wire report`: the paper's results reproduced in one directory a person reads:
//! Table 2 beside the paper's, the dampers' bench characteristics beside the Bingham and
//! Coulomb models, the drives' step and frequency responses, the drive power of every
//! cell, and a short text of the choices made.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use dbw_physics::characteristics::{
    BenchSample, BenchSpec, bingham_force_n, coulomb_force_n, dissipated_energy_j, run_bench,
};
use dbw_physics::damper::DamperError;
use dbw_physics::drives::{frequency_response, step_response};
use dbw_physics::params::{DamperKind, DamperParams};
use dbw_physics::signals::{CommandKind, DamperCommand};

use crate::plot::{Series, line_plot, line_plot_log_x};
use crate::scenario_args::ScenarioArgs;
use crate::table2::{self, Table2Settings};
use dbw_table2::{Car, Config, Index, Road, System};

/// Flags of `report`.
#[derive(Debug, Clone, Args)]
pub struct ReportArgs {
    /// Output directory (`--out report` writes the committed report/ of the source tree).
    #[arg(long, default_value = "build/report")]
    pub out: PathBuf,
    /// Table 2's settings.
    #[command(flatten)]
    pub table: Table2Settings,
}

fn damper_params(kind: DamperKind, extra: &[&str]) -> Result<DamperParams> {
    let mut set: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
    set.push(format!("damper.damper_type:={}", kind.as_str()));
    let sc = ScenarioArgs {
        damper: Some(kind.as_str().into()),
        controller: Some("passive".into()),
        road: None,
        speed_kmh: None,
        duration_s: None,
        seed: None,
        params: Vec::new(),
        no_default_params: false,
        params_dir: None,
        set,
    }
    .scenario()?;
    Ok(sc.damper)
}

/// The paper's roads in ISO 8608 classes, and every cell's ISO 2631-1 comfort beside σ(ẍ1).
fn iso_measures(
    table: &dbw_table2::Table2,
    scenarios: &[dbw_physics::runner::Scenario],
    text: &mut String,
) -> Result<()> {
    use dbw_physics::params::Iso8608Class;
    use dbw_physics::road::{iso8608_equivalent_psd, road_a_psd, road_b_psd};
    let road = &scenarios.first().context("no cell was computed")?.road;
    // A spatial PSD is the temporal one at 1 m/s.
    let a = iso8608_equivalent_psd(|n| road_a_psd(&road.road_a, 1.0, n));
    let b = iso8608_equivalent_psd(|n| road_b_psd(&road.road_b, 1.0, n));
    let class = |g: f64| Iso8608Class::of_reference_psd(g).map_or('?', |c| c.letter());
    writeln!(
        text,
        "## ISO measures\n\n**The roads in ISO 8608 terms** (the waviness-2 line fitted to \
         each road's spatial PSD over ISO 8608's band 0.011-2.83 cycles/m; classes A-H at \
         G_d(0.1 cycles/m) = 16e-6 m^3 times 4 per class): road A (\"good\") {a:.2e} m^3, \
         class {}; road B (\"poor\") {b:.2e} m^3, class {}. `--road iso8608:X` runs a \
         class's own road.\n",
        class(a),
        class(b)
    )?;
    writeln!(
        text,
        "**Comfort weighted by ISO 2631-1** (Wk, vertical, seated: the r.m.s. a_w of the \
         weighted sprung-mass acceleration, and its vibration dose value over the held-out \
         runs' counted {:.0} s), ours beside σ(ẍ1):\n\n\
         | cell | σ(ẍ1) [m/s²] | a_w [m/s²] | VDV [m/s^1.75] |\n|---|---|---|---|",
        table.duration_s - scenarios[0].simulation.settle_time_s
    )?;
    for c in &table.cells {
        writeln!(
            text,
            "| {:?}, {} km/h, {} road | {:.3} | {:.3} | {:.2} |",
            c.system,
            c.speed_kmh,
            if c.road == Road::Poor { "poor" } else { "good" },
            c.comfort_ms2,
            c.comfort_wk_ms2,
            c.vdv_m_s175
        )?;
    }
    writeln!(
        text,
        "\nWk weighs the body mode near 1 Hz by about 0.48 and 4-8 Hz by about 1: a control \
         law that trades body motion for harshness above 4 Hz scores better in σ(ẍ1) than in a_w.\n"
    )?;
    Ok(())
}

/// The bench loops of one damper with the simple model beside it, written as SVG.
fn characteristics(out: &std::path::Path, text: &mut String) -> Result<()> {
    let mrd = damper_params(DamperKind::Mrd, &[])?;
    let fd = damper_params(DamperKind::Fd, &["damper.fd.supply.pressure_pa:=1.0e6"])?;
    let cases: [(&str, &DamperParams, DamperCommand, &str); 2] = [
        (
            "mrd",
            &mrd,
            DamperCommand {
                kind: CommandKind::Current,
                current_demand_a: 0.6,
                ..Default::default()
            },
            "MRD at 0.6 A (the paper's Fig 6 test)",
        ),
        (
            "fd",
            &fd,
            DamperCommand {
                kind: CommandKind::Pressure,
                pressure_demand_pa: 1.0e6,
                ..Default::default()
            },
            "FD at 10 bar supply (the paper's Fig 7 test)",
        ),
    ];
    writeln!(text, "## Damper characteristics (1.5 Hz, 25 mm stroke)\n")?;
    for (name, params, command, title) in cases {
        let spec = BenchSpec {
            frequency_hz: 1.5,
            amplitude_m: 0.025,
            warmup_cycles: 3,
            samples_per_cycle: 2000,
            command,
        };
        let samples: Vec<BenchSample> = run_bench(params, &spec)?;
        // The drive has settled: its state at the end is what the simple model uses (the
        // FD's settled pressure computed once, not per sample).
        let pressure = match name {
            "mrd" => 0.0,
            _ => settled_pressure(params)?,
        };
        let simple: Vec<f64> = samples
            .iter()
            .map(|s| match name {
                "mrd" => bingham_force_n(&params.mrd, 0.6, s.displacement_m, s.velocity_m_s),
                _ => coulomb_force_n(&params.fd, pressure, s.velocity_m_s),
            })
            .collect();
        let simple_name = if name == "mrd" { "Bingham" } else { "Coulomb" };
        for (axis, label, f) in [
            (
                "velocity",
                "velocity [m/s]",
                (|s: &BenchSample| s.velocity_m_s) as fn(&BenchSample) -> f64,
            ),
            ("displacement", "displacement [mm]", |s: &BenchSample| {
                s.displacement_m * 1e3
            }),
        ] {
            line_plot(
                &out.join(format!("{name}-force-{axis}.svg")),
                title,
                label,
                "force [kN]",
                &[
                    Series {
                        label: "Bouc-Wen model (eq 1-4)",
                        points: samples.iter().map(|s| (f(s), s.force_n * 1e-3)).collect(),
                    },
                    Series {
                        label: simple_name,
                        points: samples
                            .iter()
                            .zip(&simple)
                            .map(|(s, b)| (f(s), b * 1e-3))
                            .collect(),
                    },
                ],
            )?;
        }
        let (lo, hi) = samples.iter().fold((f64::MAX, f64::MIN), |(a, b), s| {
            (a.min(s.force_n), b.max(s.force_n))
        });
        writeln!(
            text,
            "- {title}: force {:.2} to {:.2} kN, {:.1} J dissipated per cycle; \
             [force-velocity]({name}-force-velocity.svg), [force-displacement]({name}-force-displacement.svg). \
             The {simple_name} model beside it has no loop at low velocity: the Bouc-Wen memory is what draws it.",
            lo * 1e-3,
            hi * 1e-3,
            dissipated_energy_j(&samples)
        )?;
    }
    writeln!(text)?;
    Ok(())
}

/// The actuator pressure the FD's drive settles to under a full-supply demand.
fn settled_pressure(params: &DamperParams) -> Result<f64, DamperError> {
    let samples = step_response(params, params.fd.supply.pressure_pa, 0.5, 1e-3)?;
    Ok(samples.last().map_or(0.0, |s| s.output))
}

/// Step and frequency responses of the drives.
fn drives(out: &std::path::Path, text: &mut String) -> Result<()> {
    writeln!(text, "## Drives\n")?;
    let mrd = damper_params(DamperKind::Mrd, &[])?;
    let fd_lin = damper_params(DamperKind::Fd, &["damper.fd.drive:=linearised"])?;
    let fd_nl = damper_params(DamperKind::Fd, &["damper.fd.drive:=nonlinear"])?;
    let coil = step_response(&mrd, 1.0, 0.06, 2e-4)?;
    let ps = fd_lin.fd.supply.pressure_pa;
    let lin = step_response(&fd_lin, 0.5 * ps, 0.2, 2e-4)?;
    let nl = step_response(&fd_nl, 0.5 * ps, 0.2, 2e-4)?;
    line_plot(
        &out.join("drive-step-mrd.svg"),
        "MRD coil: step of 1 A (first order, 10 ms)",
        "time [s]",
        "current [A]",
        &[Series {
            label: "coil current",
            points: coil.iter().map(|s| (s.time_s, s.output)).collect(),
        }],
    )?;
    line_plot(
        &out.join("drive-step-fd.svg"),
        "FD drive: pressure step to half the supply",
        "time [s]",
        "actuator pressure [bar]",
        &[
            Series {
                label: "linearised (105 Hz spool, 40 ms hydraulics)",
                points: lin.iter().map(|s| (s.time_s, s.output * 1e-5)).collect(),
            },
            Series {
                label: "nonlinear (eqs 5-8)",
                points: nl.iter().map(|s| (s.time_s, s.output * 1e-5)).collect(),
            },
        ],
    )?;
    let freqs: Vec<f64> = (0..=24).map(|i| 10f64.powf(i as f64 / 12.0)).collect();
    let coil_f = frequency_response(&mrd, 1.0, 0.2, &freqs)?;
    let lin_f = frequency_response(&fd_lin, 0.5 * ps, 0.05 * ps, &freqs)?;
    let nl_f = frequency_response(&fd_nl, 0.5 * ps, 0.05 * ps, &freqs)?;
    // On a logarithmic axis in Hz: the responses are read per decade, and the ticks
    // must name frequencies, not their logarithms.
    let curve = |pts: &[dbw_physics::drives::FrequencyPoint], y: fn(f64, f64) -> f64| {
        pts.iter()
            .map(|p| (p.frequency_hz, y(p.gain, p.phase_deg)))
            .collect::<Vec<_>>()
    };
    let gain_db: fn(f64, f64) -> f64 = |g, _| 20.0 * g.max(1e-9).log10();
    let phase: fn(f64, f64) -> f64 = |_, p| p;
    for (file, title, y_label, y) in [
        (
            "drive-frequency-gain.svg",
            "Drives: gain of the output against a sinusoidal demand",
            "gain [dB]",
            gain_db,
        ),
        (
            "drive-frequency-phase.svg",
            "Drives: phase of the output against a sinusoidal demand",
            "phase [deg]",
            phase,
        ),
    ] {
        line_plot_log_x(
            &out.join(file),
            title,
            "frequency [Hz]",
            y_label,
            &[
                Series {
                    label: "MRD coil",
                    points: curve(&coil_f, y),
                },
                Series {
                    label: "FD linearised",
                    points: curve(&lin_f, y),
                },
                Series {
                    label: "FD nonlinear",
                    points: curve(&nl_f, y),
                },
            ],
        )?;
    }
    let bandwidth = |pts: &[dbw_physics::drives::FrequencyPoint]| {
        pts.iter()
            .find(|p| p.gain < std::f64::consts::FRAC_1_SQRT_2)
            .map_or("above 100 Hz".to_string(), |p| {
                format!("{:.1} Hz", p.frequency_hz)
            })
    };
    let t63 = |samples: &[dbw_physics::drives::DriveSample], target: f64| {
        samples
            .iter()
            .find(|s| s.output >= 0.632 * target)
            .map_or(f64::NAN, |s| s.time_s * 1e3)
    };
    writeln!(
        text,
        "- MRD coil: 63 % of a 1 A step after {:.1} ms, -3 dB at {} ([step](drive-step-mrd.svg)).\n\
         - FD drive, linearised: 63 % of a step to half the supply after {:.1} ms, -3 dB at {}; \
         nonlinear: {:.1} ms, -3 dB at {} ([step](drive-step-fd.svg), [gain](drive-frequency-gain.svg), [phase](drive-frequency-phase.svg)).\n\
         The MRD's drive is an order of magnitude faster than the FD's: the paper's reason for the MRD's better road holding.\n",
        t63(&coil, 1.0),
        bandwidth(&coil_f),
        t63(&lin, 0.5 * ps),
        bandwidth(&lin_f),
        t63(&nl, 0.5 * ps),
        bandwidth(&nl_f),
    )?;
    Ok(())
}

/// `report`.
pub fn run(args: &ReportArgs) -> Result<()> {
    let out = &args.out;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let config = Config {
        settings: args.table.settings(),
        threads: None,
        index: Index::Combined,
        ladder: true,
        car: Car::Typical,
        capacity: true,
    };
    let (table, scenarios) = table2::compute(&config, false)?;
    table2::write(out, &table, &scenarios)?;
    let mut text = String::new();
    writeln!(
        text,
        "# damp-by-wire: the paper reproduced\n\n\
         Generated by `damp-by-wire report` from the parameter files of `params/` \
         (choices and their reasons: `docs/model-choices.md`).\n\n\
         ## Table 2\n\n```\n{}```\n\nAlso [table2.csv](table2.csv), [table2.json](table2.json), \
         [comfort against the paper](table2-comfort.svg), [road holding against the paper](table2-road-holding.svg), \
         and the optimised parameters of every cell (`*-kmh-*.yaml`, read after `params/`).\n",
        dbw_table2::render(&table)
    )?;
    writeln!(
        text,
        "## Drive power\n\n| cell | mean drive power [W] | the paper |\n|---|---|---|"
    )?;
    for c in &table.cells {
        if c.system == System::Passive {
            continue;
        }
        writeln!(
            text,
            "| {:?}, {} km/h, {} road | {:.1} | {} |",
            c.system,
            c.speed_kmh,
            if c.road == Road::Poor { "poor" } else { "good" },
            c.power_w,
            if c.system == System::Mrd {
                "24 W (12 V, 2 A supply)"
            } else {
                "about 500 W"
            }
        )?;
    }
    writeln!(
        text,
        "\nThe MRD's power is the current driver's draw from its 12 V supply (12 V x the coil current); \
         the FD's is the fixed-displacement pump's output at the supply pressure, whatever the valve does.\n"
    )?;
    if let Some(ladder) = &table.ladder {
        ladder_section(ladder, &mut text)?;
    }
    if let Some(sweep) = &table.capacity {
        writeln!(
            text,
            "## The damper's force capacity\n\n\
             The damper's controllable force scaled by s (the MRD's yield force and viscous \
             coefficient per ampere, its off-state force kept; the FD's pad area; the \
             controller's calibration with them), the \
             cell optimised at each s as Table 2's are, and the crisp VSC of eq 10 on the same \
             damper. Also [capacity.json](capacity.json) and the plot \
             [capacity.svg](capacity.svg).\n\n```\n{}```\n",
            dbw_table2::capacity::render(sweep)
        )?;
    }
    calibrated_car_section(args, out, &mut text)?;
    iso_measures(&table, &scenarios, &mut text)?;
    characteristics(out, &mut text)?;
    drives(out, &mut text)?;
    writeln!(text, "{}", FINDINGS)?;
    let held: Vec<&dbw_table2::Check> = table.checks.iter().filter(|c| c.holds).collect();
    writeln!(
        text,
        "Checks that hold ({} of {}):\n",
        held.len(),
        table.checks.len()
    )?;
    for c in held {
        writeln!(text, "- {}: {}", c.requirement, c.measured)?;
    }
    std::fs::write(out.join("README.md"), &text)?;
    print!("{}", dbw_table2::render(&table));
    println!("wrote the report to {}", out.join("README.md").display());
    Ok(())
}

/// The ladder: the table of rungs and, per cell and damper, the rung that loses most.
fn ladder_section(l: &dbw_table2::ladder::Ladder, text: &mut String) -> Result<()> {
    writeln!(
        text,
        "## Where the semi-active gain is lost: the ladder\n\n\
         From an ideal force actuator running the crisp VSC of eq 10 to the paper's system, one \
         change per rung, every rung optimised on the training seeds as the cells are (its one \
         coefficient, golden section on its logarithm) and measured on the held-out seeds; beside \
         them the classic semi-active laws on the ideal semi-active actuator and on each damper \
         (`controller.law`: `skyhook`, `groundhook`, `add`, `skyhook_add`). Each ratio is given \
         against the table's passive cell and against a passive damper optimised for comfort \
         alone. Also [ladder.json](ladder.json) (`table2 --ladder --json`).\n\n```\n{}```\n",
        dbw_table2::ladder::render(l)
    )?;
    writeln!(
        text,
        "The rung that loses most, per cell and damper, in the comfort ratio (the paper's gain) \
         and in the index every rung minimises (a rung may trade comfort for road holding):\n"
    )?;
    writeln!(
        text,
        "| cell | damper | comfort: rung, ratio before, after | index: rung, before, after | the paper's comfort ratio |"
    )?;
    writeln!(text, "|---|---|---|---|---|")?;
    for c in &l.cells {
        for d in &c.dampers {
            if let (Some(loss), Some(ix)) = (&d.largest_loss, &d.largest_index_loss) {
                writeln!(
                    text,
                    "| {} km/h, {} road | {:?} | {} ({}): {:.2}, {:.2} | {}: {:.3}, {:.3} | {:.2} |",
                    c.speed_kmh,
                    c.road.name(),
                    d.damper,
                    loss.rung,
                    loss.change,
                    loss.comfort_ratio_before,
                    loss.comfort_ratio_after,
                    ix.rung,
                    ix.index_before,
                    ix.index_after,
                    d.paper_comfort_ratio
                )?;
            }
        }
    }
    writeln!(text)?;
    Ok(())
}

/// The car and road A fitted to the paper's passive rows, and Table 2 on them: the
/// semi-active rows are then a prediction.
fn calibrated_car_section(
    args: &ReportArgs,
    out: &std::path::Path,
    text: &mut String,
) -> Result<()> {
    let calibration = crate::calibrate_car::compute()?;
    let dir = out.join("calibrated");
    crate::calibrate_car::write(&dir, &calibration)?;
    let config = Config {
        settings: args.table.settings(),
        threads: None,
        index: Index::Combined,
        ladder: false,
        car: Car::Calibrated,
        capacity: false,
    };
    let (table, scenarios) = table2::compute(&config, false)?;
    table2::write(&dir, &table, &scenarios)?;
    writeln!(
        text,
        "## The car the paper's passive rows imply\n\n\
         The paper gives neither its car nor road A's shape. `damp-by-wire calibrate-car` fits \
         m1, m2, k_s, k_t, c2 (within the literature's ranges for a saloon corner, c2 up to \
         500 N s/m) and road A's n0, n1, n2 (within 2 >= n1 > n2 > 1) so that the optimised \
         passive damper gives the paper's eight passive numbers, by the spectral integrals of \
         the linear passive car (the fit's own numbers below); road A's band is then moved to \
         keep its 0.012 m r.m.s. The fitted set is `params/cars/calibrated.yaml` (a test keeps \
         it current); `table2 --car calibrated` runs on it, and its table below is measured in \
         time on the held-out seeds: the semi-active rows are a prediction, nothing in them \
         was fitted. Files in [calibrated/](calibrated/).\n\n```\n{}```\n\n```\n{}```\n",
        crate::calibrate_car::render(&calibration),
        dbw_table2::render(&table)
    )?;
    Ok(())
}

/// Why the rows of Table 2 are not reproduced: the reasoning only. Every figure it relies
/// on is in the table and checks above it, or in the cited notes; none is written here.
const FINDINGS: &str = "## What does not reproduce, and why\n\n\
- **Passive rows.** The vehicle is one documented saloon corner for every cell \
(`docs/model-choices.md`), not fitted to the cells. The checks above give each passive \
cell's distance from the paper: comfort on the poor road comes close, road holding is higher \
than the paper's in every cell and good-road comfort lower. The paper does not give its car, \
so these rows measure how far a typical car is from the one the paper used; the section on \
the car the passive rows imply fits one to them, within the literature's ranges, and gives \
what remains.\n\
- **Semi-active rows.** The paper's semi-active dampers halve the comfort index on the poor \
road. The project's reading notes (`../shared/docs/paper-notes.md`, \"A check on Table 2's \
ratios\") found by an independent simulation of a typical quarter car that even an ideal \
force actuator running the crisp VSC of eq 10, with no drive lag and no pre-yield, reaches \
a comfort ratio of only about 0.7 against a comfort-optimal passive damper (about 0.56 \
against a stiff one). Our passive baseline is optimised for the same index as the \
controllers, so the paper's ratios are out of this controller's reach on such a car. Our \
dampers add what an ideal actuator lacks: the MR damper's Bouc-Wen pre-yield delays the force \
after every reversal, and the fuzzified VSC of Table 1 commands half its maximum wherever \
x·ẋ = 0 (the output of two complementary rule pairs there), so it acts as a modulated \
passive damper; on the good road that costs comfort against passive.\n\
- **A constant input.** A semi-active damper can always hold a constant current or \
pressure, so each semi-active cell is also optimised over that option (the best constant \
input, searched on the training seeds as the law's scales are) and reports the better of \
the two on the training seeds: the cells marked `*` hold the constant, and the `optimised:` \
lines under the table give both (a `*` cell's parameter file runs with `--controller \
passive`: `--damper` alone implies the fuzzy law, which overrides the file). Where the MRD's best constant current is itself worse than \
the passive damper (compare its training index with the passive cell's of the same road \
and speed), the cause is the MR damper's force law, not a controller: its yield \
force alpha(i) (`params/damper.yaml`) holds the piston, through the Bouc-Wen pre-yield \
stiffness alpha(i) A, until the stroke has yielded, so on small strokes it acts as a stiff \
spring and a friction, and a current low enough to shrink that also lowers the post-yield \
damping c0(i) the body mode needs; the linear passive damper has no such compromise. Which part of the chain costs the gain is measured, one change at a \
time, by the ladder above.\n\
- **Drive power.** The MRD's figure is the coil driver's draw at the currents the \
controller commanded. The FD's is the pump's output at the supply pressure, with the pump \
flow chosen (`params/damper.yaml`) so that it is the paper's 500 W: that row checks the \
bookkeeping, it predicts nothing.\n\
- **What holds** is listed among the checks above: the rows marked `holds`.\n";
