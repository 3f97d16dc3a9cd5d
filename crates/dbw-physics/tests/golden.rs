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
