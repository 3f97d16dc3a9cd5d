//! End-to-end tests of the `damp-by-wire` binary: the simulate, characteristics and
//! coupling commands, their output formats, and their refusal of bad input.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

mod common;
use common::TempDir;

// ---------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------

/// The binary, reading the project's own parameter files (not whatever `DBW_PARAMS_DIR`
/// the environment may point at).
fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_damp-by-wire"));
    c.env_remove("DBW_PARAMS_DIR");
    c
}

fn run<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Output {
    bin().args(args).output().expect("run damp-by-wire")
}

fn describe(args: &[impl AsRef<std::ffi::OsStr>], out: &Output) -> String {
    let args: Vec<String> = args
        .iter()
        .map(|a| a.as_ref().to_string_lossy().into_owned())
        .collect();
    format!(
        "damp-by-wire {}\nstatus: {}\nstdout:\n{}\nstderr:\n{}",
        args.join(" "),
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Runs and expects success; returns stdout.
fn run_ok<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> String {
    let out = run(args);
    assert!(
        out.status.success(),
        "expected success:\n{}",
        describe(args, &out)
    );
    String::from_utf8(out.stdout).expect("stdout is UTF-8")
}

/// Runs and expects failure with a message on stderr and no report on stdout; returns
/// stderr.
fn run_fail<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> String {
    let out = run(args);
    assert!(
        !out.status.success(),
        "expected failure:\n{}",
        describe(args, &out)
    );
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        !stderr.trim().is_empty(),
        "expected a message on stderr:\n{}",
        describe(args, &out)
    );
    assert!(
        out.stdout.is_empty(),
        "a failed run should print no report:\n{}",
        describe(args, &out)
    );
    stderr
}

const MRD_FUZZY_B: [&str; 14] = [
    "simulate",
    "--damper",
    "mrd",
    "--controller",
    "fuzzy",
    "--road",
    "B",
    "--speed-kmh",
    "50",
    "--duration-s",
    "5",
    "--seed",
    "3",
    "--json",
];

/// `base` with the value after `flag` replaced by `value`.
fn with_flag(base: &[&str], flag: &str, value: &str) -> Vec<String> {
    let mut out: Vec<String> = base.iter().map(|s| s.to_string()).collect();
    let i = out
        .iter()
        .position(|a| a == flag)
        .unwrap_or_else(|| panic!("{flag} is not among the arguments"));
    out[i + 1] = value.to_string();
    out
}

/// Parses stdout as exactly one JSON object.
fn one_json_object(stdout: &str) -> serde_json::Map<String, Value> {
    let lines: Vec<&str> = stdout.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "expected one line of JSON:\n{stdout}");
    match serde_json::from_str::<Value>(lines[0]) {
        Ok(Value::Object(m)) => m,
        other => panic!("expected a JSON object, got {other:?}:\n{stdout}"),
    }
}

const INDEX_KEYS: [&str; 4] = ["comfort_ms2", "road_holding_mm", "travel_mm", "power_w"];

fn number(obj: &serde_json::Map<String, Value>, key: &str) -> f64 {
    obj.get(key)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("`{key}` should be a number in {obj:?}"))
}

fn indices(obj: &serde_json::Map<String, Value>) -> [f64; 4] {
    INDEX_KEYS.map(|k| number(obj, k))
}

/// Reads a CSV file: header and rows, split on commas.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text =
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap_or_else(|| panic!("{} is empty", path.display()))
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

// ---------------------------------------------------------------------------------------
// simulate
// ---------------------------------------------------------------------------------------

#[test]
fn simulate_json_prints_one_object_with_finite_positive_indices() {
    let stdout = run_ok(&MRD_FUZZY_B);
    let obj = one_json_object(&stdout);
    for key in INDEX_KEYS {
        let v = number(&obj, key);
        assert!(
            v.is_finite() && v > 0.0,
            "`{key}` = {v} should be finite and > 0"
        );
    }
    assert_eq!(
        obj.get("steps").and_then(Value::as_u64),
        Some(5000),
        "{stdout}"
    );
    assert_eq!(obj.get("seed").and_then(Value::as_u64), Some(3), "{stdout}");
}

#[test]
fn simulate_is_deterministic_and_depends_on_the_seed() {
    let first = run_ok(&MRD_FUZZY_B);
    let second = run_ok(&MRD_FUZZY_B);
    assert_eq!(
        first, second,
        "the same command should print the same bytes"
    );

    let other_seed = run_ok(&with_flag(&MRD_FUZZY_B, "--seed", "4"));
    let a = indices(&one_json_object(&first));
    let b = indices(&one_json_object(&other_seed));
    for (k, key) in INDEX_KEYS.iter().enumerate() {
        assert_ne!(a[k], b[k], "`{key}` should change with the seed");
    }
    assert_eq!(
        one_json_object(&other_seed)
            .get("seed")
            .and_then(Value::as_u64),
        Some(4)
    );
}

#[test]
fn road_names_poor_and_good_are_roads_b_and_a() {
    let b = run_ok(&MRD_FUZZY_B);
    let poor = run_ok(&with_flag(&MRD_FUZZY_B, "--road", "poor"));
    assert_eq!(poor, b, "--road poor should be --road B");

    let a = run_ok(&with_flag(&MRD_FUZZY_B, "--road", "A"));
    let good = run_ok(&with_flag(&MRD_FUZZY_B, "--road", "good"));
    assert_eq!(good, a, "--road good should be --road A");
    // And the two roads are not the same road.
    assert_ne!(indices(&one_json_object(&a)), indices(&one_json_object(&b)));
}

#[test]
fn text_output_names_the_four_indices_with_the_json_values() {
    let json = one_json_object(&run_ok(&MRD_FUZZY_B));
    let text_args: Vec<&str> = MRD_FUZZY_B
        .iter()
        .copied()
        .filter(|a| *a != "--json")
        .collect();
    let text = run_ok(&text_args);
    assert!(
        serde_json::from_str::<Value>(text.trim()).is_err(),
        "without --json the output should not be JSON:\n{text}"
    );
    let names = ["comfort", "road holding", "travel", "power"];
    for (name, key) in names.iter().zip(INDEX_KEYS) {
        let line = text
            .lines()
            .find(|l| l.contains(name) && l.split_whitespace().any(|t| t.parse::<f64>().is_ok()))
            .unwrap_or_else(|| panic!("no line with `{name}` and a value:\n{text}"));
        // The value is the last number on the line (the unit follows it).
        let value = line
            .split_whitespace()
            .filter_map(|t| t.parse::<f64>().ok())
            .next_back()
            .unwrap();
        let want = number(&json, key);
        assert!(
            (value - want).abs() <= 1e-4 * want.abs().max(1.0),
            "`{name}` printed as {value}, JSON has {want}:\n{text}"
        );
    }
}

#[test]
fn unknown_damper_is_refused() {
    let stderr = run_fail(&["simulate", "--damper", "xyz", "--duration-s", "1"]);
    assert!(stderr.contains("xyz"), "{stderr}");
    assert!(stderr.contains("--damper"), "{stderr}");
}

#[test]
fn out_of_range_set_is_refused_naming_the_key() {
    let stderr = run_fail(&[
        "simulate",
        "--set",
        "damper.mrd.coil_time_constant_s:=-1",
        "--duration-s",
        "1",
    ]);
    assert!(stderr.contains("mrd.coil_time_constant_s"), "{stderr}");
    assert!(stderr.contains("-1"), "{stderr}");
    assert!(stderr.contains("command line"), "{stderr}");
}

#[test]
fn missing_params_file_is_refused_naming_the_path() {
    let stderr = run_fail(&[
        "simulate",
        "--params",
        "/nonexistent.yaml",
        "--duration-s",
        "1",
    ]);
    assert!(stderr.contains("/nonexistent.yaml"), "{stderr}");
}

#[test]
fn missing_params_file_message_states_the_io_error_once() {
    let stderr = run_fail(&[
        "simulate",
        "--params",
        "/nonexistent.yaml",
        "--duration-s",
        "1",
    ]);
    // The OS's reason, as std::io::Error prints it for this missing file. An error that
    // both prints its source and returns it from `source()` gets it printed twice by
    // a reporter that walks the chain (as `{:#}` of anyhow does).
    let os_reason = std::fs::read("/nonexistent.yaml")
        .expect_err("/nonexistent.yaml should not exist")
        .to_string();
    assert_eq!(
        stderr.matches(&os_reason).count(),
        1,
        "the I/O error should be stated once:\n{stderr}"
    );
}

#[test]
fn fuzzy_controller_on_passive_damper_is_refused() {
    let stderr = run_fail(&[
        "simulate",
        "--controller",
        "fuzzy",
        "--damper",
        "passive",
        "--duration-s",
        "1",
    ]);
    assert!(stderr.contains("fuzzy"), "{stderr}");
    assert!(stderr.contains("passive"), "{stderr}");
}

#[test]
fn csv_has_a_header_and_one_full_row_per_step() {
    let dir = TempDir::new("csv");
    let csv = dir.path().join("run.csv");
    let csv_arg = csv.to_str().expect("a UTF-8 temporary path");
    let args = [
        "simulate",
        "--damper",
        "mrd",
        "--road",
        "B",
        "--duration-s",
        "1",
        "--seed",
        "3",
        "--json",
        "--csv",
        csv_arg,
        // One second ends before the settling time: the CSV is what this run is for.
        "--allow-no-samples",
    ];
    let obj = one_json_object(&run_ok(&args));
    let steps = obj.get("steps").and_then(Value::as_u64).unwrap();
    assert_eq!(steps, 1000);
    let (header, rows) = read_csv(&csv);
    assert!(header.len() > 1, "header: {header:?}");
    assert_eq!(rows.len() as u64, steps, "one row per step");
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(
            row.len(),
            header.len(),
            "row {i} has {} columns, the header {}",
            row.len(),
            header.len()
        );
        // Every cell is a number (NaN is allowed: desired_force_n is NaN for a law that
        // asks for no force, as signals.rs documents).
        for cell in row {
            assert!(
                cell.parse::<f64>().is_ok(),
                "row {i}: `{cell}` is not a number"
            );
        }
    }
    // The rows are the steps in order.
    let step_col = header
        .iter()
        .position(|h| h == "step")
        .expect("a step column");
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row[step_col].parse::<u64>().ok(), Some(i as u64));
    }
}

#[test]
fn monolithic_integration_agrees_with_blocks_for_the_passive_damper() {
    let base = [
        "simulate",
        "--damper",
        "passive",
        "--road",
        "B",
        "--duration-s",
        "5",
        "--json",
        "--integration",
        "blocks",
    ];
    let blocks = one_json_object(&run_ok(&base));
    let mono_args = with_flag(&base, "--integration", "monolithic");
    let mono = one_json_object(&run_ok(&mono_args));
    assert_eq!(
        mono.get("integration").and_then(Value::as_str),
        Some("monolithic")
    );
    assert_eq!(blocks.get("steps"), mono.get("steps"));
    let (b, m) = (indices(&blocks), indices(&mono));
    for (k, key) in INDEX_KEYS.iter().enumerate() {
        assert!(
            b[k].is_finite() && m[k].is_finite(),
            "`{key}`: {} vs {}",
            b[k],
            m[k]
        );
        let scale = b[k].abs().max(m[k].abs());
        assert!(
            (b[k] - m[k]).abs() <= 0.05 * scale,
            "`{key}`: blocks {} vs monolithic {} differ by more than 5 %",
            b[k],
            m[k]
        );
    }
    // The passive damper has no drive: the comparison above is not vacuous for the others.
    for k in 0..3 {
        assert!(b[k] > 0.0, "`{}` should be > 0", INDEX_KEYS[k]);
    }
}

// ---------------------------------------------------------------------------------------
// characteristics
// ---------------------------------------------------------------------------------------

fn check_characteristics(test: &str, extra: &[&str]) {
    let dir = TempDir::new(test);
    // A directory that does not exist yet: the command creates it.
    let out = dir.path().join("out");
    let out_arg = out.to_str().expect("a UTF-8 temporary path");
    let mut args = vec!["characteristics"];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--freq-hz", "1.5", "--amplitude-mm", "25", "--out", out_arg]);
    run_ok(&args);
    for svg in ["force-velocity.svg", "force-displacement.svg"] {
        let text = std::fs::read_to_string(out.join(svg))
            .unwrap_or_else(|e| panic!("{svg} should be written: {e}"));
        assert!(text.contains("<svg"), "{svg} is not an SVG");
    }
    let (header, rows) = read_csv(&out.join("characteristics.csv"));
    let force = header
        .iter()
        .position(|h| h.starts_with("force"))
        .unwrap_or_else(|| panic!("no force column in {header:?}"));
    assert!(rows.len() > 100, "only {} samples", rows.len());
    let forces: Vec<f64> = rows
        .iter()
        .map(|r| {
            assert_eq!(r.len(), header.len());
            r[force].parse::<f64>().expect("a number")
        })
        .collect();
    let (lo, hi) = forces
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &f| (lo.min(f), hi.max(f)));
    assert!(
        lo < 0.0 && hi > 0.0,
        "the force should take both signs: {lo} to {hi} N"
    );
    let peak = lo.abs().max(hi.abs());
    assert!(
        (200.0..=5000.0).contains(&peak),
        "peak force {peak} N should be between 0.2 and 5 kN"
    );
}

#[test]
fn characteristics_of_the_mrd() {
    check_characteristics("char_mrd", &["--damper", "mrd", "--current-a", "0.6"]);
}

#[test]
fn characteristics_of_the_fd() {
    check_characteristics("char_fd", &["--damper", "fd", "--supply-bar", "10"]);
}

// ---------------------------------------------------------------------------------------
// coupling
// ---------------------------------------------------------------------------------------

#[test]
fn coupling_prints_a_table() {
    let stdout = run_ok(&["coupling", "--periods-ms", "1", "--duration-s", "4"]);
    let header = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("case"))
        .unwrap_or_else(|| panic!("no table header:\n{stdout}"));
    for column in ["comfort", "travel", "power"] {
        assert!(header.contains(column), "header lacks `{column}`: {header}");
    }
    for case in ["passive passive", "mrd fuzzy", "mrd vsc", "fd fuzzy"] {
        let row = stdout
            .lines()
            .find(|l| l.starts_with(case))
            .unwrap_or_else(|| panic!("no row for `{case}`:\n{stdout}"));
        let percentages: Vec<f64> = row
            .split_whitespace()
            .filter_map(|t| t.strip_suffix('%'))
            .map(|t| t.parse::<f64>().expect("a percentage"))
            .collect();
        assert_eq!(percentages.len(), 4, "row `{row}`");
        assert!(
            percentages.iter().all(|p| p.is_finite()),
            "row `{row}` has a non-finite difference"
        );
        assert!(
            row.contains("1 ms"),
            "row `{row}` should be for the 1 ms period"
        );
    }
}

/// Regression: `--current-a 5` ran the coil at its 2 A limit while the plots said 5 A.
#[test]
fn characteristics_refuses_a_current_beyond_the_coils_maximum() {
    for bad in ["--current-a=5", "--current-a=-0.1"] {
        let stderr = run_fail(&[
            "characteristics",
            "--damper",
            "mrd",
            bad,
            "--out",
            "/nonexistent/never-written",
        ]);
        assert!(
            stderr.contains("--current-a") && stderr.contains("max_current_a"),
            "{bad}: {stderr}"
        );
    }
}

/// A damper or car changed without the controller's copy of its calibration: the run goes
/// on (a mismatch study is legitimate) but says which keys differ; the project's own files
/// agree, so they say nothing.
#[test]
fn simulate_warns_when_the_controllers_model_differs_from_the_plant() {
    let base = [
        "simulate",
        "--damper",
        "fd",
        "--controller",
        "fuzzy",
        "--duration-s",
        "4",
    ];
    let quiet = run(&base);
    assert!(quiet.status.success());
    let stderr = String::from_utf8_lossy(&quiet.stderr);
    assert!(!stderr.contains("warning"), "{stderr}");

    let mut changed = base.to_vec();
    changed.extend(["--set", "damper.fd.supply.pressure_pa:=3.0e6"]);
    changed.extend(["--set", "quarter_car.suspension_stiffness_n_per_m:=25000"]);
    let loud = run(&changed);
    assert!(loud.status.success());
    let stderr = String::from_utf8_lossy(&loud.stderr);
    for key in [
        "controller.max_pressure_pa",
        "damper.fd.supply.pressure_pa",
        "controller.vsc.suspension_stiffness_n_per_m",
        "quarter_car.suspension_stiffness_n_per_m",
    ] {
        assert!(stderr.contains(key), "{key} missing from:\n{stderr}");
    }
}

/// Regression: a run shorter than the settling time printed indices of 0 without a word
/// (and then, with a warning, exited 0): now an error unless asked for, and the table says
/// "no samples" instead of zeros.
#[test]
fn a_run_shorter_than_the_settling_time_is_an_error_unless_asked_for() {
    let stderr = run_fail(&["simulate", "--duration-s", "2", "--json"]);
    assert!(
        stderr.contains("ends before the settling time")
            && stderr.contains("no samples")
            && stderr.contains("--allow-no-samples"),
        "{stderr}"
    );
    let allowed = run(&["simulate", "--duration-s", "2", "--allow-no-samples"]);
    assert!(allowed.status.success());
    let stdout = String::from_utf8_lossy(&allowed.stdout);
    assert!(stdout.contains("no samples:"), "{stdout}");
    assert!(!stdout.contains("0.0000"), "{stdout}");
    let long = run(&["simulate", "--duration-s", "4", "--json"]);
    assert!(long.status.success());
    let stderr = String::from_utf8_lossy(&long.stderr);
    assert!(!stderr.contains("settling time"), "{stderr}");
}

/// Regression: `--duration-s -5` got clap's "unexpected argument '-5' found"; a negative
/// value is a value, refused by the range check that `--duration-s=-5` reached.
#[test]
fn a_negative_value_gets_the_range_error_not_a_parse_error() {
    for (flag, key) in [("--duration-s", "duration_s"), ("--speed-kmh", "speed_kmh")] {
        let stderr = run_fail(&["simulate", flag, "-5"]);
        assert!(!stderr.contains("unexpected argument"), "{flag}: {stderr}");
        assert!(stderr.contains(key), "{flag}: {stderr}");
        assert_eq!(
            stderr,
            run_fail(&["simulate", &format!("{flag}=-5")]),
            "{flag}"
        );
    }
}

/// `--road iso8608:C` runs the ISO 8608 class C road, and an unknown class is refused
/// with the names that are known.
#[test]
fn an_iso8608_road_class_runs_and_a_bad_one_is_refused() {
    let out = run_ok(&[
        "simulate",
        "--road",
        "iso8608:C",
        "--duration-s",
        "5",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(v["road"], "iso8608:C");
    for key in ["comfort_ms2", "comfort_wk_ms2", "vdv_m_s175"] {
        assert!(v[key].as_f64().is_some_and(|x| x > 0.0), "{key}: {v}");
    }
    let stderr = run_fail(&["simulate", "--road", "iso8608:J", "--duration-s", "5"]);
    assert!(stderr.contains("iso8608:A to iso8608:H"), "{stderr}");
}

/// `command` run under `script`, which gives it a terminal; returns what it drew there.
fn on_a_terminal(command: &str) -> String {
    let out = std::process::Command::new("script")
        .args(["-qec", command, "/dev/null"])
        .output()
        .expect("script(1) runs (util-linux)");
    assert!(out.status.success(), "{command}: {out:?}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A long run shows a progress bar on a terminal, and none when stderr is not one or with
/// --json (a piped or logged run keeps its output clean).
#[test]
fn progress_shows_on_a_terminal_only_and_not_with_json() {
    let bin = env!("CARGO_BIN_EXE_damp-by-wire");
    let drawn = on_a_terminal(&format!("{bin} simulate --duration-s 60"));
    assert!(drawn.contains("simulating ["), "{drawn}");
    assert!(drawn.contains("steps"), "{drawn}");
    let json = on_a_terminal(&format!("{bin} simulate --duration-s 60 --json"));
    assert!(!json.contains("simulating"), "{json}");
    let piped = run(&["simulate", "--duration-s", "60"]);
    assert!(piped.status.success());
    assert!(
        piped.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&piped.stderr)
    );
}

/// Regression: `bag-info` on a missing folder said "the recording did not finish", and on a
/// file printed the OS error twice; `bag-recover` on a missing folder likewise.
#[test]
fn bag_tools_say_what_a_wrong_path_is() {
    for cmd in ["bag-info", "bag-recover"] {
        let stderr = run_fail(&[cmd, "/no/such/bag-folder"]);
        assert!(stderr.contains("no such folder"), "{cmd}: {stderr}");
        assert!(!stderr.contains("did not finish"), "{cmd}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{cmd}: one message: {stderr}");
    }
    let stderr = run_fail(&["bag-info", "Cargo.toml"]);
    assert!(stderr.contains("a file, not a bag folder"), "{stderr}");
}

/// Regression: the table2 text put `3.35±0.06[2.8]` beside `1.44±0.02 [1.40]`: every
/// bracket of the paper's values now sits in the same column in every row, ratios too.
#[test]
fn the_table2_text_is_aligned() {
    let mut args = vec!["table2"];
    args.extend(common::TABLE2_SHORT);
    let out = run_ok(&args);
    let rows: Vec<&str> = out
        .lines()
        .filter(|l| l.starts_with("50 ") || l.starts_with("90 ") || l.starts_with("  ratio"))
        .collect();
    assert_eq!(rows.len(), 6 + 4, "{out}");
    let brackets = |l: &str| -> Vec<usize> {
        l.char_indices()
            .filter(|(_, c)| *c == '[')
            .map(|(i, _)| l[..i].chars().count())
            .collect()
    };
    let first = brackets(rows[0]);
    assert_eq!(first.len(), 4, "{}", rows[0]);
    for r in &rows {
        assert_eq!(brackets(r), first, "misaligned:\n{}\n{r}", rows[0]);
    }
}

/// `table2` on a cluster: one `--task` per cell, then `--from-results` assembles the same
/// table as the in-process run (every figure but the wall time) with the same files under
/// `--out` (all of them, the wall time aside); cells that are not the whole table are refused with the ones missing named.
#[test]
fn table2_computed_as_array_tasks_is_the_in_process_table() {
    let path_str = |p: &Path| -> String { p.to_str().expect("a UTF-8 temporary path").to_string() };
    let tmp = TempDir::new("table2-tasks");
    let short = common::TABLE2_SHORT;
    let in_process_out = tmp.path().join("in-process");
    let (in_process_dir, results_dir, reduced_dir) = (
        path_str(&in_process_out),
        path_str(&tmp.path().join("cells")),
        path_str(&tmp.path().join("reduced")),
    );
    let mut args = vec!["table2", "--json", "--out", &in_process_dir];
    args.extend(short);
    let without_wall = |text: &str| -> serde_json::Value {
        let mut v: serde_json::Value = serde_json::from_str(text).expect("JSON");
        v.as_object_mut()
            .expect("a table")
            .remove("wall_s")
            .expect("wall_s");
        v
    };
    let in_process = without_wall(&run_ok(&args));
    for cell in 0..12 {
        if cell == 5 {
            continue;
        }
        let cell = cell.to_string();
        let mut args = vec!["table2", "--task", &cell, "--results", &results_dir];
        args.extend(short);
        run_ok(&args);
    }
    let said = run_fail(&["table2", "--from-results", &results_dir]);
    assert!(
        said.contains("1 of 12 cells have no result (cells 5)"),
        "{said}"
    );
    let mut args = vec!["table2", "--task", "5", "--results", &results_dir];
    args.extend(short);
    run_ok(&args);
    let reduced_out = tmp.path().join("reduced");
    let reduced = without_wall(&run_ok(&[
        "table2",
        "--from-results",
        &results_dir,
        "--json",
        "--out",
        &reduced_dir,
    ]));
    assert_eq!(in_process, reduced, "the cluster's table differs");
    // Every file alike, but for the wall time (table2.json: compared above; table2.txt: the
    // line that says it).
    let names = |dir: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .expect("an --out directory")
            .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
            .collect();
        v.sort();
        v
    };
    let files = names(&in_process_out);
    assert_eq!(files, names(&reduced_out));
    assert_eq!(
        files.iter().filter(|f| f.ends_with(".yaml")).count(),
        12,
        "{files:?}"
    );
    for f in files.iter().filter(|f| *f != "table2.json") {
        let read = |dir: &Path| -> String {
            let text = std::fs::read_to_string(dir.join(f)).expect("a file of --out");
            text.lines()
                .filter(|l| !(f == "table2.txt" && l.contains(" s wall")))
                .collect::<Vec<_>>()
                .join("\n")
        };
        assert_eq!(read(&in_process_out), read(&reduced_out), "{f} differs");
    }
    let mut args = vec!["table2", "--task", "12", "--results", &results_dir];
    args.extend(short);
    let said = run_fail(&args);
    assert!(said.contains("cell 12: Table 2 has 12 cells"), "{said}");
}
