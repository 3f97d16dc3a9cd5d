//! Golden files of seeded runs: the same seed must keep giving the same indices. After an
//! intended change of the models or the parameters, regenerate them with
//! `UPDATE_GOLDEN=1 cargo test -p dbw-physics --test golden` and say why in the commit.

mod common;

use std::collections::BTreeMap;
use std::path::PathBuf;

use common::scenario_with;
use dbw_physics::runner::run_blocks;

fn golden_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/indices.json")
}

fn current() -> BTreeMap<String, [f64; 4]> {
    let mut out = BTreeMap::new();
    for (damper, law) in [
        ("passive", "passive"),
        ("mrd", "fuzzy"),
        ("mrd", "vsc"),
        ("fd", "fuzzy"),
    ] {
        for road in ["A", "B"] {
            let sc = scenario_with(
                damper,
                law,
                &[
                    ("road_generator", &format!("profile:={road}")),
                    ("road_generator", "seed:=2026"),
                ],
                8.0,
            );
            let ix = run_blocks(&sc, |_| {}).expect("the run completes").indices;
            out.insert(
                format!("{damper}/{law}/road {road}/50 km/h/seed 2026/8 s"),
                [ix.comfort_ms2, ix.road_holding_mm, ix.travel_mm, ix.power_w],
            );
        }
    }
    out
}

#[test]
fn seeded_runs_reproduce_their_golden_indices() {
    let now = current();
    let path = golden_path();
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        let text = serde_json::to_string_pretty(&now).expect("serialisable");
        std::fs::write(&path, text + "\n").expect("the golden file is writable");
        eprintln!("wrote {}", path.display());
    }
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (UPDATE_GOLDEN=1 writes it)", path.display()));
    let golden: BTreeMap<String, [f64; 4]> =
        serde_json::from_str(&text).expect("the golden file is JSON");
    assert_eq!(
        golden.keys().collect::<Vec<_>>(),
        now.keys().collect::<Vec<_>>(),
        "the set of golden cases changed"
    );
    for (case, want) in &golden {
        let got = now[case];
        for (i, name) in ["comfort", "road holding", "travel", "power"]
            .iter()
            .enumerate()
        {
            // Bit-identical on one machine; the tolerance covers libm differences in the last
            // bits between platforms, far below any change of the models.
            let tol = 1e-12 * want[i].abs().max(1e-12);
            assert!(
                (got[i] - want[i]).abs() <= tol,
                "{case}: {name} is {} but the golden file says {}",
                got[i],
                want[i]
            );
        }
    }
}

#[test]
fn a_road_generated_once_gives_the_same_run_as_the_road_block() {
    use dbw_physics::runner::{road_samples, run_blocks_on_road};
    for (damper, law, road) in [("mrd", "fuzzy", "A"), ("fd", "vsc", "B")] {
        let sc = scenario_with(
            damper,
            law,
            &[("road_generator", &format!("profile:={road}"))],
            6.0,
        );
        let mut direct = Vec::new();
        let a = run_blocks(&sc, |r| direct.push(*r)).expect("runs");
        let samples = road_samples(&sc);
        let mut reused = Vec::new();
        let b = run_blocks_on_road(&sc, samples.clone(), |r| reused.push(*r)).expect("runs");
        assert_eq!(a, b, "{damper} {law} road {road}: summaries differ");
        // Debug text compares NaN (the fuzzy law's desired force) as equal, and prints
        // floats exactly.
        assert_eq!(direct.len(), reused.len());
        for (k, (x, y)) in direct.iter().zip(&reused).enumerate() {
            assert!(
                format!("{x:?}") == format!("{y:?}"),
                "{damper} {law} road {road}: step {k} differs"
            );
        }
        let short = std::sync::Arc::from(&samples[..100]);
        assert!(
            run_blocks_on_road(&sc, short, |_| {}).is_err(),
            "too few samples must be refused"
        );
    }
}
