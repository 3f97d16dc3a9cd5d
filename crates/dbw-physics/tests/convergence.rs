//! The integration step: halving it must change every index by less than 0.1 %; and the
//! coupling error of exchanging values once per step, against the monolithic reference.

mod common;

use common::scenario_with;
use dbw_physics::indices::Indices;
use dbw_physics::runner::{run_blocks, run_monolithic};

const CASES: [(&str, &str, &str); 6] = [
    ("passive", "passive", "linearised"),
    ("mrd", "fuzzy", "linearised"),
    ("mrd", "vsc", "linearised"),
    ("fd", "fuzzy", "linearised"),
    ("fd", "vsc", "linearised"),
    ("fd", "fuzzy", "nonlinear"),
];

fn indices(damper: &str, law: &str, drive: &str, substeps: u32, monolithic: bool) -> Indices {
    let sc = scenario_with(
        damper,
        law,
        &[
            ("quarter_car", &format!("integration_substeps:={substeps}")),
            ("damper", &format!("integration_substeps:={substeps}")),
            ("damper", &format!("fd.drive:={drive}")),
            ("road_generator", "profile:=B"),
            ("road_generator", "speed_kmh:=90.0"),
        ],
        20.0,
    );
    let summary = if monolithic {
        run_monolithic(&sc, |_| {})
    } else {
        run_blocks(&sc, |_| {})
    };
    summary.expect("the run completes").indices
}

fn relative_changes(a: &Indices, b: &Indices) -> [(&'static str, f64); 4] {
    let rel = |x: f64, y: f64| {
        if y == 0.0 {
            (x - y).abs()
        } else {
            ((x - y) / y).abs()
        }
    };
    [
        ("comfort", rel(a.comfort_ms2, b.comfort_ms2)),
        ("road holding", rel(a.road_holding_mm, b.road_holding_mm)),
        ("travel", rel(a.travel_mm, b.travel_mm)),
        ("power", rel(a.power_w, b.power_w)),
    ]
}

#[test]
fn halving_the_integration_step_changes_every_index_by_less_than_0_1_percent() {
    // The parameter files' step is 10 sub-steps per 1 ms exchange step (0.1 ms).
    for (damper, law, drive) in CASES {
        let coarse = indices(damper, law, drive, 10, false);
        let fine = indices(damper, law, drive, 20, false);
        for (name, change) in relative_changes(&coarse, &fine) {
            println!(
                "{damper} {law} {drive}: {name} changes by {:.5} %",
                100.0 * change
            );
            assert!(
                change < 1e-3,
                "{damper} {law} ({drive} drive): {name} changes by {:.4} % when the step halves",
                100.0 * change
            );
        }
    }
}

#[test]
fn exchanging_once_per_millisecond_stays_within_half_a_percent_of_the_monolithic_run() {
    // Measured with `damp-by-wire coupling`: at 1 kHz the coupling error is a few tenths
    // of a percent at most, and it falls with the square of the exchange period.
    for (damper, law, drive) in CASES {
        let blocks = indices(damper, law, drive, 10, false);
        let mono = indices(damper, law, drive, 10, true);
        for (name, change) in relative_changes(&blocks, &mono) {
            assert!(
                change < 5e-3,
                "{damper} {law} ({drive} drive): {name} differs from the monolithic run by {:.3} %",
                100.0 * change
            );
        }
    }
}
