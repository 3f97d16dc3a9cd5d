//! End-to-end tests of `make-measured` and `diagnose`: a hidden effect found through a bag,
//! the parameter file and report it writes, and clear refusals of bad input with nothing
//! written half.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

mod common;
use common::TempDir;

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_damp-by-wire"))
        .env_remove("DBW_PARAMS_DIR")
        .args(args)
        .output()
        .expect("run damp-by-wire")
}

fn text(out: &Output) -> String {
    format!(
        "status {}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

fn ok(args: &[&str]) -> String {
    let out = run(args);
    assert!(out.status.success(), "{args:?} failed:\n{}", text(&out));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn fails(args: &[&str]) -> String {
    let out = run(args);
    assert!(
        !out.status.success(),
        "{args:?} should fail:\n{}",
        text(&out)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn measured(dir: &Path, name: &str, extra: &[&str]) -> PathBuf {
    let bag = dir.join(name);
    let mut args = vec![
        "make-measured",
        "--duration-s",
        "30",
        "--seed",
        "4",
        "--out",
        bag.to_str().expect("utf-8 path"),
    ];
    args.extend_from_slice(extra);
    ok(&args);
    bag
}

#[test]
fn a_hidden_bush_is_found_through_a_bag_and_its_parameter_file_runs() {
    let tmp = TempDir::new("bush");
    let bag = measured(
        tmp.path(),
        "bag",
        &["--effect", "mount_compliance:stiffness_n_per_m=2e5"],
    );
    // The bag says nothing of the truth.
    let meta = std::fs::read_to_string(bag.join("metadata.yaml")).expect("metadata");
    assert!(
        !meta.contains("mount_compliance") && !meta.contains("effects"),
        "{meta}"
    );
    let params = tmp.path().join("corrected.yaml");
    let report = tmp.path().join("report");
    let stdout = ok(&[
        "diagnose",
        bag.to_str().expect("utf-8"),
        "--json",
        "--params-out",
        params.to_str().expect("utf-8"),
        "--out",
        report.to_str().expect("utf-8"),
    ]);
    let v: Value = serde_json::from_str(stdout.trim()).expect("one JSON object");
    assert_eq!(v["verdict"]["status"], "explained", "{v}");
    assert_eq!(v["located_block"], "damper");
    let found = &v["verdict"]["effects"][0];
    assert_eq!(found["effect"], "mount_compliance");
    let k = found["parameters"]["stiffness_n_per_m"]
        .as_f64()
        .expect("a number");
    assert!((k / 2e5 - 1.0).abs() < 0.1, "k_b = {k}");
    for key in ["gap", "blocks", "candidates", "shrink"] {
        assert!(v.get(key).is_some(), "no `{key}` in {v}");
    }
    assert!(
        v["gap"]["indices"]["measured"]["comfort_ms2"]
            .as_f64()
            .is_some()
    );
    assert!(v["shrink"]["fraction"].as_f64().expect("a fraction") > 0.5);
    // The parameter file loads after the project's and runs the corrected model.
    let file = std::fs::read_to_string(&params).expect("the parameter file");
    assert!(file.contains("mount_compliance:") && file.contains("stiffness_n_per_m:"));
    let sim = ok(&[
        "simulate",
        "--duration-s",
        "5",
        "--params",
        params.to_str().expect("utf-8"),
        "--json",
    ]);
    let s: Value = serde_json::from_str(sim.trim()).expect("simulate's JSON");
    assert!(s["comfort_ms2"].as_f64().expect("comfort") > 0.0);
    // The report directory holds the report and its plots.
    for f in [
        "diagnosis.json",
        "report.md",
        "blocks.svg",
        "candidates.svg",
        "traces.svg",
        "force-velocity.svg",
    ] {
        assert!(report.join(f).is_file(), "no {f} in the report");
    }
    let j: Value = serde_json::from_str(
        &std::fs::read_to_string(report.join("diagnosis.json")).expect("diagnosis.json"),
    )
    .expect("JSON");
    assert_eq!(j["verdict"]["status"], "explained");
}

#[test]
fn a_bag_without_the_damper_state_is_diagnosed_at_the_level_that_can_be_separated() {
    let tmp = TempDir::new("nodamper");
    let bag = measured(
        tmp.path(),
        "bag",
        &["--topics", "road_profile,car_state,damper_command"],
    );
    let stdout = ok(&["diagnose", bag.to_str().expect("utf-8"), "--json"]);
    let v: Value = serde_json::from_str(stdout.trim()).expect("JSON");
    let notes = v["notes"].to_string();
    assert!(notes.contains("no /damper_state"), "{notes}");
    assert!(notes.contains("the damper cannot be replayed"), "{notes}");
    let blocks: Vec<&str> = v["blocks"]
        .as_array()
        .expect("blocks")
        .iter()
        .filter_map(|b| b["block"].as_str())
        .collect();
    assert!(
        !blocks.contains(&"damper") && !blocks.contains(&"plant"),
        "{blocks:?}"
    );
}

#[test]
fn bad_bags_are_refused_naming_what_and_where() {
    let tmp = TempDir::new("badbags");
    // A bag with none of the graph's topics.
    let clock_only = measured(tmp.path(), "clock", &["--topics", "/clock"]);
    let err = fails(&["diagnose", clock_only.to_str().expect("utf-8")]);
    assert!(err.contains("no topic of the suspension graph"), "{err}");
    // A truncated bag: its MCAP file cut in half.
    let cut = measured(tmp.path(), "cut", &[]);
    let mcap = std::fs::read_dir(&cut)
        .expect("bag dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .expect("an mcap file");
    let bytes = std::fs::read(&mcap).expect("read");
    std::fs::write(&mcap, &bytes[..bytes.len() / 2]).expect("cut");
    let report = tmp.path().join("never");
    let err = fails(&[
        "diagnose",
        cut.to_str().expect("utf-8"),
        "--out",
        report.to_str().expect("utf-8"),
    ]);
    assert!(
        err.contains(mcap.file_name().and_then(|n| n.to_str()).expect("name")),
        "{err}"
    );
    assert!(
        !report.exists(),
        "a failed diagnosis wrote its report directory"
    );
    // A missing bag.
    let err = fails(&[
        "diagnose",
        tmp.path().join("nothing").to_str().expect("utf-8"),
    ]);
    assert!(err.contains("nothing"), "{err}");
}

#[test]
fn a_bag_of_another_graph_is_refused_naming_the_topic_and_types() {
    use dbw_bag::{BagOptions, BagWriter, cdr};
    let tmp = TempDir::new("othergraph");
    let dir = tmp.path().join("other");
    let mut w = BagWriter::create(&dir, &BagOptions::default()).expect("bag");
    let id = w
        .add_topic("/car_state", "std_msgs/msg/Float64", "float64 data\n", &[])
        .expect("topic");
    for k in 0..10u64 {
        let data = cdr::encode(&(k as f64)).expect("cdr");
        w.write(id, k * 1_000_000, k * 1_000_000, &data)
            .expect("write");
    }
    w.finish(Default::default()).expect("finish");
    let err = fails(&["diagnose", dir.to_str().expect("utf-8")]);
    assert!(
        err.contains("/car_state")
            && err.contains("std_msgs/msg/Float64")
            && err.contains("suspension_msgs/msg/CarState"),
        "{err}"
    );
}

#[test]
fn unknown_effects_and_sizes_out_of_range_are_refused() {
    let tmp = TempDir::new("badeffects");
    let bag = tmp.path().join("bag");
    let err = fails(&[
        "make-measured",
        "--effect",
        "payload:mass_kg=-1000",
        "--duration-s",
        "5",
        "--out",
        bag.to_str().expect("utf-8"),
    ]);
    assert!(err.contains("effects.payload.mass_kg"), "{err}");
    assert!(!bag.exists(), "a refused make-measured wrote its bag");
    let err = fails(&[
        "make-measured",
        "--effect",
        "mount_complience:stiffness_n_per_m=1e5",
        "--out",
        bag.to_str().expect("utf-8"),
    ]);
    assert!(err.contains("unknown effect `mount_complience`"), "{err}");
    assert!(
        err.contains("mount_compliance"),
        "the library is listed: {err}"
    );
    let ok_bag = measured(tmp.path(), "ok", &[]);
    let err = fails(&[
        "diagnose",
        ok_bag.to_str().expect("utf-8"),
        "--effects",
        "payload,tyre_pressure",
    ]);
    assert!(err.contains("unknown effect `tyre_pressure`"), "{err}");
    let err = fails(&[
        "diagnose",
        ok_bag.to_str().expect("utf-8"),
        "--effects",
        "progressive_spring",
    ]);
    assert!(err.contains("not in the vehicle library"), "{err}");
}

fn json(stdout: &str) -> Value {
    serde_json::from_str(stdout).unwrap_or_else(|e| panic!("not one JSON object ({e}):\n{stdout}"))
}

fn utf8(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// README's `bench-convert` and `diagnose-bench`: a published data set written in the
/// generic bench format and read back diagnoses exactly as the original, the `--json`
/// object holds the keys of the contract, and `--out`/`--params-out` write what they say
/// (the parameter file runs in `simulate`).
#[test]
fn a_data_set_converted_to_the_generic_format_diagnoses_as_the_original() {
    let tmp = TempDir::new("bench-convert");
    let generic = tmp.path().join("arts-generic");
    let said = ok(&["bench-convert", "--model", "fd", "--out", utf8(&generic)]);
    assert!(said.contains("wrote 14 tests"), "{said}");
    assert!(generic.join("tests.yaml").exists());

    // README's rule: tests picked by file name, the rest validates.
    let common = [
        "diagnose-bench",
        "--model",
        "fd",
        "--train",
        "name=dataset-3__0.5Hz30lbtension1amplitude|dataset-3__1Hz30lbtension1amplitude",
        "--validate",
        "rest",
        "--effects",
        "seal_friction",
        "--max-effects",
        "1",
        "--json",
    ];
    let original = json(&ok(&common));
    let out = tmp.path().join("report");
    let file = tmp.path().join("refit.yaml");
    let mut args = common.to_vec();
    args.extend([
        "--data",
        utf8(&generic),
        "--out",
        utf8(&out),
        "--params-out",
        utf8(&file),
    ]);
    let converted = json(&ok(&args));

    for key in ["nominal", "candidates", "verdict", "tests"] {
        assert!(converted.get(key).is_some(), "no `{key}` in {converted}");
    }
    let nominal = |v: &Value| -> Vec<(String, String, f64)> {
        v["nominal"]["tests"]
            .as_array()
            .expect("nominal.tests")
            .iter()
            .map(|t| {
                (
                    t["name"].as_str().expect("name").to_string(),
                    t["set"].as_str().expect("set").to_string(),
                    t["nrmse"].as_f64().expect("nrmse"),
                )
            })
            .collect()
    };
    let (a, b) = (nominal(&original), nominal(&converted));
    assert!(a.len() >= 10, "{a:?}");
    let training: Vec<&str> = a
        .iter()
        .filter(|t| t.1 == "train")
        .map(|t| t.0.as_str())
        .collect();
    assert_eq!(
        training,
        [
            "dataset-3__0.5Hz30lbtension1amplitude",
            "dataset-3__1Hz30lbtension1amplitude"
        ]
    );
    assert!(
        a.iter().filter(|t| t.1 == "validate").count() >= 10,
        "{a:?}"
    );
    assert_eq!(a, b, "the generic copy fits differently from the original");
    assert_eq!(original["verdict"], converted["verdict"]);
    let candidate = &converted["candidates"][0];
    assert_eq!(candidate["effect"], "seal_friction", "{candidate}");
    for key in [
        "parameters",
        "standard_errors",
        "validation_nrmse_worst",
        "validation_nrmse_median",
    ] {
        assert!(candidate.get(key).is_some(), "no `{key}` in {candidate}");
    }
    for t in converted["tests"].as_array().expect("tests") {
        for key in ["name", "set", "nrmse_before", "nrmse_after"] {
            assert!(t.get(key).is_some(), "no `{key}` in {t}");
        }
    }

    // The friction damper's residual is not explained by seal friction alone: what remains
    // is described, binned and as a sparse term of the documented basis.
    let verdict = &converted["verdict"];
    let status = verdict["status"].as_str().expect("status");
    assert!(matches!(status, "partial" | "unexplained"), "{verdict}");
    let found = &verdict["remainder"]["where"];
    for axis in [
        "speed",
        "position",
        "since_reversal_mm",
        "drive",
        "frequency",
    ] {
        let bins = found[axis]
            .as_array()
            .unwrap_or_else(|| panic!("no `{axis}` in {found}"));
        assert!(!bins.is_empty(), "{found}");
    }
    let shares: f64 = found["speed"]
        .as_array()
        .expect("speed")
        .iter()
        .map(|b| b["share"].as_f64().expect("share"))
        .sum();
    assert!((shares - 1.0).abs() < 1e-6, "{found}");
    let term = &verdict["remainder"]["sparse_term"];
    let basis = dbw_diagnose::remainder::basis_names();
    let terms = term["terms"].as_array().expect("sparse_term.terms");
    assert!(!terms.is_empty(), "{term}");
    for t in terms {
        assert!(
            basis.contains(&t.as_str().expect("a name")),
            "{t} in {basis:?}"
        );
    }
    assert_eq!(
        term["coefficients"].as_array().map(Vec::len),
        Some(terms.len())
    );
    assert!(
        term["holdout_removed_fraction"].as_f64().is_some(),
        "{term}"
    );
    assert!(out.join("remainder-map.svg").exists());
    assert!(out.join("remainder-spectrum.svg").exists());
    assert!(out.join("diagnosis.json").exists());
    let plots: Vec<_> = std::fs::read_dir(&out)
        .expect("the report directory")
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == "svg"))
        .collect();
    assert!(!plots.is_empty(), "no plot in {}", out.display());
    let sim = json(&ok(&[
        "simulate",
        "--damper",
        "fd",
        // One second past the settling time: a run without samples is an error.
        "--duration-s",
        "4",
        "--params",
        utf8(&file),
        "--json",
    ]));
    assert!(sim.to_string().contains("comfort_ms2"), "{sim}");
}

/// README's `diagnose-benchmark`, shortened: every run is scored, the scores carry the
/// targets' figures, and `--only RUN --keep DIR` writes that run's bag, which `diagnose`
/// reads to the same verdict as the benchmark's.
#[test]
fn the_benchmark_scores_its_runs_and_one_run_reproduces_through_its_bag() {
    let tmp = TempDir::new("benchmark");
    let seed = "500";
    let v = json(&ok(&[
        "diagnose-benchmark",
        "--runs",
        "3",
        "--seed",
        seed,
        "--duration-s",
        "30",
        "--json",
    ]));
    let runs = v["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 3, "{v}");
    for key in [
        "block_accuracy",
        "effect_top1",
        "median_size_error",
        "median_shrink",
        "false_alarms",
        "unexplained_outside_library",
        "interval_coverage",
    ] {
        assert!(
            v["scores"].get(key).is_some(),
            "no `{key}` in {}",
            v["scores"]
        );
    }
    // Coverage counts the true parameters of the hidden effects found, one flag each.
    let flags: Vec<bool> = runs
        .iter()
        .flat_map(|r| r["covered"].as_array().expect("covered").clone())
        .map(|c| c.as_bool().expect("a flag"))
        .collect();
    let coverage = v["scores"]["interval_coverage"].as_f64();
    if flags.is_empty() {
        assert_eq!(coverage, None, "no flag, no share: {}", v["scores"]);
    } else {
        let share = flags.iter().filter(|c| **c).count() as f64 / flags.len() as f64;
        assert_eq!(coverage, Some(share), "{}", v["scores"]);
    }
    let first = &runs[0];
    let bag = tmp.path().join("run0");
    let said = ok(&[
        "diagnose-benchmark",
        "--only",
        "0",
        "--seed",
        seed,
        "--duration-s",
        "30",
        "--keep",
        utf8(&bag),
    ]);
    assert!(said.contains("hidden"), "{said}");
    let d = json(&ok(&["diagnose", utf8(&bag), "--json"]));
    assert_eq!(d["verdict"]["status"], first["status"], "{d}\n{first}");
}

/// README's `diagnose-many`: three bags with one hidden effect and a broken one. The study
/// names the effect on every bag with each bag's interval, lists the broken bag with its
/// error and goes on, and the cluster's way (one `--task` per bag, then `--from-results`)
/// gives the same study byte for byte; `--out` holds the study and each bag's report.
#[test]
fn many_bags_make_one_study_in_process_and_from_array_tasks_alike() {
    let tmp = TempDir::new("diagnose-many");
    for seed in ["1", "2", "3"] {
        let bag = tmp.path().join(format!("bag{seed}"));
        ok(&[
            "make-measured",
            "--effect",
            "mount_compliance:stiffness_n_per_m=2e5",
            "--duration-s",
            "30",
            "--seed",
            seed,
            "--out",
            utf8(&bag),
        ]);
    }
    let broken = tmp.path().join("broken");
    std::fs::create_dir_all(&broken).expect("a directory");
    std::fs::write(broken.join("metadata.yaml"), "not a bag\n").expect("written");
    let list = tmp.path().join("bags.txt");
    std::fs::write(
        &list,
        "# bag, then its metadata\nbag1 km=100\nbag2 km=200\nbag3 km=300\nbroken km=400\n",
    )
    .expect("written");
    let model = ["--effects", "mount_compliance,coil_lag,payload"];
    let mut args = vec!["diagnose-many", "--list", utf8(&list), "--json"];
    args.extend(model);
    let in_process = ok(&args);
    let study = json(&in_process);
    let effects = study["effects"].as_array().expect("effects");
    let mount = effects
        .iter()
        .find(|e| e["effect"] == "mount_compliance")
        .unwrap_or_else(|| panic!("mount_compliance in {effects:?}"));
    assert_eq!(mount["bags"], serde_json::json!(["bag1", "bag2", "bag3"]));
    assert_eq!(mount["on_every_bag"], true);
    for b in mount["per_bag"].as_array().expect("per_bag") {
        let k = b["parameters"]["stiffness_n_per_m"].as_f64().expect("k");
        assert!((k / 2e5 - 1.0).abs() < 0.02, "{b}");
        assert!(b["interval_95"]["stiffness_n_per_m"].is_array(), "{b}");
    }
    assert!(mount["consistent"].is_boolean(), "{mount}");
    let failed = study["failed"].as_array().expect("failed");
    assert_eq!(failed.len(), 1, "{failed:?}");
    assert_eq!(failed[0]["name"], "broken");
    assert!(
        failed[0]["error"]
            .as_str()
            .is_some_and(|e| e.contains("metadata.yaml"))
    );
    assert_eq!(study["bags"].as_array().map(Vec::len), Some(3));
    assert!(
        study["drift"]
            .as_array()
            .is_some_and(|d| d.iter().any(|x| x["against"] == "km"))
    );

    // As a cluster runs it: one task per bag, then the reduction.
    let results = tmp.path().join("results");
    for task in ["0", "1", "2", "3"] {
        let mut args = vec![
            "diagnose-many",
            "--list",
            utf8(&list),
            "--task",
            task,
            "--results",
            utf8(&results),
        ];
        args.extend(model);
        ok(&args);
    }
    let out = tmp.path().join("study");
    let reduced = ok(&[
        "diagnose-many",
        "--from-results",
        utf8(&results),
        "--json",
        "--out",
        utf8(&out),
    ]);
    assert_eq!(in_process, reduced, "the cluster's study differs");
    for f in [
        "study.json",
        "study.txt",
        "effects-by-bag.svg",
        "bags/bag1/diagnosis.json",
    ] {
        assert!(out.join(f).exists(), "no {f} in {}", out.display());
    }
    let leftovers: Vec<_> = std::fs::read_dir(tmp.path())
        .expect("the directory")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let said = fails(&[
        "diagnose-many",
        "--list",
        utf8(&list),
        "--task",
        "9",
        "--results",
        utf8(&results),
    ]);
    assert!(said.contains("--task 9: the list has 4 bags"), "{said}");
}

/// `diagnose-benchmark` on a cluster: one `--task` per run, in any order, then
/// `--from-results` scores the same benchmark as the in-process run (every figure but the
/// wall times, which no two machines share); results that are not one whole benchmark are
/// refused with what is missing.
#[test]
fn a_benchmark_run_as_array_tasks_scores_as_the_in_process_one() {
    let tmp = TempDir::new("benchmark-tasks");
    let settings = ["--runs", "3", "--seed", "7", "--duration-s", "10"];
    let mut args = vec!["diagnose-benchmark", "--threads", "1", "--json"];
    args.extend(settings);
    let strip = |text: &str| -> Value {
        let mut v = json(text);
        for key in ["wall_s", "median_wall_s"] {
            v["scores"]
                .as_object_mut()
                .expect("scores")
                .remove(key)
                .unwrap_or_else(|| panic!("no scores.{key}"));
        }
        for r in v["runs"].as_array_mut().expect("runs") {
            r.as_object_mut().expect("a run").remove("wall_s");
        }
        v
    };
    let in_process = strip(&ok(&args));
    assert_eq!(in_process["runs"].as_array().map(Vec::len), Some(3));
    let results = tmp.path().join("results");
    for task in ["2", "0"] {
        let mut args = vec![
            "diagnose-benchmark",
            "--task",
            task,
            "--results",
            utf8(&results),
        ];
        args.extend(settings);
        ok(&args);
    }
    let said = fails(&["diagnose-benchmark", "--from-results", utf8(&results)]);
    assert!(
        said.contains("1 of 3 runs have no result (runs 1)"),
        "{said}"
    );
    let mut args = vec![
        "diagnose-benchmark",
        "--task",
        "1",
        "--results",
        utf8(&results),
    ];
    args.extend(settings);
    ok(&args);
    let reduced = strip(&ok(&[
        "diagnose-benchmark",
        "--from-results",
        utf8(&results),
        "--json",
    ]));
    assert_eq!(in_process, reduced, "the cluster's benchmark differs");
    let text = ok(&["diagnose-benchmark", "--from-results", utf8(&results)]);
    assert!(text.contains("scored from the results in"), "{text}");
    assert!(text.contains("block accuracy"), "{text}");
    let mut args = vec![
        "diagnose-benchmark",
        "--task",
        "3",
        "--results",
        utf8(&results),
    ];
    args.extend(settings);
    let said = fails(&args);
    assert!(
        said.contains("--task 3: the benchmark has 3 runs"),
        "{said}"
    );
}
