//! The generic bench data format (docs/bench-format.md): units, headers, errors, the facts
//! of tests.yaml, time-varying drives, the `name=` and `set=` rules, the dispatch between
//! it and the published formats, and a published data set converted to it and fitted to
//! the same parameters.

use std::io::Write;
use std::path::Path;

use dbw_ident::IdentError;
use dbw_ident::data::{
    Drive, DriveQuantity, Excitation, Family, M_PER_IN, N_PER_KIP, N_PER_LBF, Test, VelocitySource,
};
use dbw_ident::fit::{self, FitConfig};
use dbw_ident::generic::{self, DeclaredSet, load_any, load_generic, read_generic, write_generic};
use dbw_ident::model::ForceModel;
use dbw_ident::mrd::MrdIdent;
use dbw_ident::rules::{self, Filter};

fn write(dir: &Path, name: &str, text: &str) {
    std::fs::write(dir.join(name), text).expect("write a test file");
}

fn gz(dir: &Path, name: &str, text: &str) {
    let file = std::fs::File::create(dir.join(name)).expect("create");
    let mut enc = flate2::write::GzEncoder::new(file, flate2::Compression::default());
    enc.write_all(text.as_bytes()).expect("write");
    enc.finish().expect("finish");
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-12)
}

fn assert_all_close(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(close(*g, *w), "{what}[{k}]: {g} != {w}");
    }
}

fn only(tests: &[Test], name: &str) -> Test {
    tests
        .iter()
        .find(|t| t.name == name)
        .unwrap_or_else(|| panic!("no test {name}"))
        .clone()
}

fn the_project_template() -> dbw_physics::params::DamperParams {
    dbw_ident::damper_template(&dbw_physics::params::default_param_files())
        .expect("the project's parameters load")
}

#[test]
fn units_are_converted_to_si_on_load() {
    let dir = tempfile::tempdir().expect("tempdir");
    write(
        dir.path(),
        "a.csv",
        "time_s,displacement_mm,force_kn,current_ma\n0,1,2,500\n0.01,2,3,500\n0.02,3,4,500\n",
    );
    write(
        dir.path(),
        "b.csv",
        "time_s,displacement_in,velocity_in_s,force_lbf,current_a\n0,1,10,100,1\n0.5,2,20,200,1\n1,3,30,300,1\n",
    );
    write(
        dir.path(),
        "c.csv",
        "time_s,displacement_cm,velocity_mm_s,force_kip,current_a\n0,1,5,1,0\n1,2,6,2,0\n2,4,7,3,0\n",
    );
    let tests = load_generic(dir.path(), Family::Mrd).expect("load");
    assert_eq!(
        tests.iter().map(|t| t.name.as_str()).collect::<Vec<_>>(),
        ["a", "b", "c"]
    );
    let a = &tests[0];
    assert_all_close(&a.displacement_m, &[1e-3, 2e-3, 3e-3], "mm");
    assert_all_close(&a.force_n, &[2e3, 3e3, 4e3], "kN");
    assert_eq!(a.drive, Drive::CurrentA(0.5), "500 mA");
    assert!(a.drive_trace.is_none(), "a constant current has no trace");
    // Without a velocity column: central differences, one-sided at the ends.
    assert_eq!(a.velocity_source, VelocitySource::FromDisplacement);
    assert_all_close(&a.velocity_m_s, &[0.1, 0.1, 0.1], "velocity from mm");

    let b = &tests[1];
    assert_all_close(
        &b.displacement_m,
        &[M_PER_IN, 2.0 * M_PER_IN, 3.0 * M_PER_IN],
        "in",
    );
    assert_all_close(
        &b.velocity_m_s,
        &[10.0 * M_PER_IN, 20.0 * M_PER_IN, 30.0 * M_PER_IN],
        "in/s",
    );
    assert_eq!(b.velocity_source, VelocitySource::Column);
    assert_all_close(
        &b.force_n,
        &[100.0 * N_PER_LBF, 200.0 * N_PER_LBF, 300.0 * N_PER_LBF],
        "lbf",
    );

    let c = &tests[2];
    assert_all_close(&c.displacement_m, &[0.01, 0.02, 0.04], "cm");
    assert_all_close(&c.velocity_m_s, &[5e-3, 6e-3, 7e-3], "mm/s");
    assert_all_close(
        &c.force_n,
        &[N_PER_KIP, 2.0 * N_PER_KIP, 3.0 * N_PER_KIP],
        "kip",
    );
    assert_eq!(c.drive, Drive::CurrentA(0.0));
    // No tests.yaml: a record of the default data set, unsmoothed.
    for t in &tests {
        assert_eq!(t.excitation, Excitation::Record);
        assert_eq!(t.dataset, "generic");
        assert_eq!(t.force_smoothing_samples, 1);
        assert_eq!(t.family, Family::Mrd);
        assert!(t.usable());
    }

    // The friction damper's drives: a constant pressure in bar is the drive level in Pa; a
    // band tension in lbf is in N.
    let fd = tempfile::tempdir().expect("tempdir");
    write(
        fd.path(),
        "p.csv",
        "time_s,displacement_m,force_n,pressure_bar\n0,0,1,2.5\n1,1,2,2.5\n2,2,3,2.5\n",
    );
    write(
        fd.path(),
        "t.csv",
        "time_s,displacement_m,force_n,tension_lbf\n0,0,1,30\n1,1,2,30\n2,2,3,30\n",
    );
    let tests = load_generic(fd.path(), Family::Fd).expect("load fd");
    assert_eq!(tests[0].drive, Drive::TensionN(2.5e5));
    assert!(close(
        tests[1].tension_n().expect("tension"),
        30.0 * N_PER_LBF
    ));
    assert!(tests.iter().all(|t| t.family == Family::Fd));
}

#[test]
fn header_order_whitespace_case_comments_and_gzip_do_not_matter() {
    let dir = tempfile::tempdir().expect("tempdir");
    let plain = "time_s,displacement_m,velocity_m_s,force_n,current_a\n\
                 0,0.001,0.1,10,1\n0.001,0.0011,0.1,11,1\n0.002,0.0012,0.1,12,1\n";
    write(dir.path(), "plain.csv", plain);
    // A byte-order mark, comments, blank lines, shuffled and padded upper-case names, an
    // extra column of text and CRLF line ends.
    let shuffled = "\u{feff}# a rig log\r\n\r\n  Force_N , current_a,  note ,TIME_S,displacement_m , velocity_m_s\r\n\
                    10 , 1 , start, 0 , 0.001 , 0.1\r\n# a comment between rows\r\n\
                    11,1,,0.001,0.0011,0.1\r\n\r\n12,1,end,0.002,0.0012,0.1\r\n";
    write(dir.path(), "shuffled.csv", shuffled);
    gz(dir.path(), "zipped.csv.gz", plain);
    let set = read_generic(dir.path(), Family::Mrd).expect("load");
    let names: Vec<&str> = set.tests.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(
        names,
        ["plain", "shuffled", "zipped"],
        "stems, in name order"
    );
    let reference = &set.tests[0];
    for t in &set.tests[1..] {
        assert_eq!(t.time_s, reference.time_s, "{}", t.name);
        assert_eq!(t.displacement_m, reference.displacement_m, "{}", t.name);
        assert_eq!(t.velocity_m_s, reference.velocity_m_s, "{}", t.name);
        assert_eq!(t.force_n, reference.force_n, "{}", t.name);
        assert_eq!(t.drive, reference.drive, "{}", t.name);
    }
    assert!(
        set.notes
            .iter()
            .any(|n| n.contains("shuffled.csv") && n.contains("note")),
        "the ignored column is noted: {:?}",
        set.notes
    );
}

#[test]
fn a_malformed_line_is_reported_with_its_file_and_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    // Line 4 has a field too few.
    write(
        dir.path(),
        "short.csv",
        "# comment\ntime_s,displacement_m,force_n,current_a\n0,0,1,0\n0.1,0,1\n0.2,0,1,0\n",
    );
    let err = load_generic(dir.path(), Family::Mrd).expect_err("a short row");
    match &err {
        IdentError::Malformed {
            file,
            line,
            message,
        } => {
            assert!(file.ends_with("short.csv"), "{}", file.display());
            assert_eq!(*line, 4);
            assert!(message.contains("expected 4"), "{message}");
        }
        other => panic!("expected Malformed, got {other:?}"),
    }
    assert!(err.to_string().contains("short.csv:4:"), "{err}");

    let dir = tempfile::tempdir().expect("tempdir");
    write(
        dir.path(),
        "word.csv",
        "time_s,displacement_m,force_n,current_a\n0,0,1,0\n0.1,0,one,0\n0.2,0,1,0\n",
    );
    let err = load_generic(dir.path(), Family::Mrd).expect_err("a word");
    match &err {
        IdentError::Malformed { line, message, .. } => {
            assert_eq!(*line, 3);
            assert!(
                message.contains("force_n") && message.contains("`one`"),
                "{message}"
            );
        }
        other => panic!("expected Malformed, got {other:?}"),
    }

    let dir = tempfile::tempdir().expect("tempdir");
    write(dir.path(), "empty.csv", "# nothing but a comment\n\n");
    let err = load_generic(dir.path(), Family::Mrd).expect_err("empty");
    assert!(
        matches!(&err, IdentError::Malformed { file, message, .. }
            if file.ends_with("empty.csv") && message.contains("empty")),
        "{err:?}"
    );

    // `dup.csv` and `dup.csv.gz` would both be test `dup`.
    let dir = tempfile::tempdir().expect("tempdir");
    let one = "time_s,displacement_m,force_n,current_a\n0,0,1,0\n0.1,0,1,0\n0.2,0,1,0\n";
    write(dir.path(), "dup.csv", one);
    write(dir.path(), "dup.csv-notes.csv", one);
    gz(dir.path(), "dup.csv.gz", one);
    let err = load_generic(dir.path(), Family::Mrd).expect_err("one test in two files");
    assert!(
        matches!(&err, IdentError::Malformed { message, .. } if message.contains("`dup`")),
        "{err:?}"
    );

    let dir = tempfile::tempdir().expect("tempdir");
    write(
        dir.path(),
        "two.csv",
        "time_s,displacement_m,force_n,current_a\n0,0,1,0\n0.1,0,1,0\n",
    );
    let err = load_generic(dir.path(), Family::Mrd).expect_err("two samples");
    assert!(
        matches!(&err, IdentError::Truncated { line: 3, .. }),
        "{err:?}"
    );
}

#[test]
fn a_missing_column_names_what_is_expected_and_what_was_found() {
    let dir = tempfile::tempdir().expect("tempdir");
    write(
        dir.path(),
        "noforce.csv",
        "time_s,displacement_mm,load_n,current_a\n0,0,1,0\n1,1,1,0\n2,2,1,0\n",
    );
    let err = load_generic(dir.path(), Family::Mrd).expect_err("no force column");
    match &err {
        IdentError::MissingColumn {
            file,
            line,
            what,
            expected,
            found,
        } => {
            assert!(file.ends_with("noforce.csv"));
            assert_eq!(*line, 1);
            assert_eq!(what, "force");
            for name in ["force_n", "force_kn", "force_lbf", "force_kip"] {
                assert!(expected.iter().any(|e| e == name), "{expected:?}");
            }
            assert_eq!(found, &["time_s", "displacement_mm", "load_n", "current_a"]);
        }
        other => panic!("expected MissingColumn, got {other:?}"),
    }
    let text = err.to_string();
    assert!(
        text.contains("noforce.csv:1:") && text.contains("force_kip") && text.contains("load_n"),
        "{text}"
    );

    // The MR damper needs a current: a pressure column is not one, and the message says
    // that tests.yaml can give it instead.
    let dir = tempfile::tempdir().expect("tempdir");
    write(
        dir.path(),
        "nodrive.csv",
        "time_s,displacement_m,force_n,pressure_pa\n0,0,1,5\n1,1,1,5\n2,2,1,5\n",
    );
    let err = load_generic(dir.path(), Family::Mrd).expect_err("no current");
    match &err {
        IdentError::MissingColumn { what, expected, .. } => {
            assert!(what.contains("current"), "{what}");
            assert!(expected.iter().any(|e| e == "current_a"), "{expected:?}");
            assert!(
                expected.iter().any(|e| e.contains("tests.yaml")),
                "{expected:?}"
            );
        }
        other => panic!("expected MissingColumn, got {other:?}"),
    }
    // The same file is a friction damper test.
    let fd = load_generic(dir.path(), Family::Fd).expect("a friction damper test");
    assert_eq!(fd[0].drive, Drive::TensionN(5.0));

    let dir = tempfile::tempdir().expect("tempdir");
    write(
        dir.path(),
        "twice.csv",
        "time_s,displacement_m,displacement_mm,force_n,current_a\n0,0,0,1,0\n1,1,1,1,0\n2,2,2,1,0\n",
    );
    let err = load_generic(dir.path(), Family::Mrd).expect_err("two displacements");
    assert!(
        matches!(&err, IdentError::Malformed { line: 1, message, .. }
            if message.contains("displacement_m") && message.contains("displacement_mm")),
        "{err:?}"
    );
}

#[test]
fn time_that_does_not_increase_is_refused_at_its_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    write(
        dir.path(),
        "back.csv",
        "time_s,displacement_m,force_n,current_a\n0,0,1,0\n0.1,0,1,0\n0.1,0,1,0\n0.3,0,1,0\n",
    );
    let err = load_generic(dir.path(), Family::Mrd).expect_err("a repeated time");
    match &err {
        IdentError::Malformed {
            file,
            line,
            message,
        } => {
            assert!(file.ends_with("back.csv"));
            assert_eq!(*line, 4);
            assert!(
                message.contains("does not increase") && message.contains("line 3"),
                "{message}"
            );
        }
        other => panic!("expected Malformed, got {other:?}"),
    }
}

const SINE: &str = "time_s,displacement_m,force_n\n0,0,1\n0.25,0.002,2\n0.5,0,1\n0.75,-0.002,0\n1,0,1\n1.25,0.002,2\n";

#[test]
fn the_facts_of_tests_yaml_set_excitation_drive_smoothing_label_and_set() {
    let dir = tempfile::tempdir().expect("tempdir");
    write(dir.path(), "s1.csv", SINE);
    write(dir.path(), "s2.csv", SINE);
    write(
        dir.path(),
        "r1.csv",
        "time_s,displacement_m,force_n,current_a\n0,0,1,0.25\n1,1,2,0.25\n2,0,3,0.25\n",
    );
    write(
        dir.path(),
        "tests.yaml",
        "# facts\n\
         defaults:\n  dataset: my-rig\n  current_a: 0.5\n  force_smoothing_samples: 3\n\
         tests:\n\
         \x20 s1:\n    kind: sine\n    frequency_hz: 1\n    amplitude_m: 0.002\n    set: train\n\
         \x20 s2:\n    frequency_hz: 1\n    amplitude_m: 0.002\n    current_a: 1\n    set: validate\n    force_smoothing_samples: 1\n\
         \x20 r1:\n    kind: record\n    dataset: other\n",
    );
    let set = read_generic(dir.path(), Family::Mrd).expect("load");
    let (r1, s1, s2) = (
        only(&set.tests, "r1"),
        only(&set.tests, "s1"),
        only(&set.tests, "s2"),
    );
    let sine = Excitation::Sinusoid {
        amplitude_m: 0.002,
        frequency_hz: 1.0,
    };
    assert_eq!(s1.excitation, sine);
    assert_eq!(s2.excitation, sine, "frequency and amplitude imply a sine");
    assert_eq!(r1.excitation, Excitation::Record);
    // The defaults' current replaces the missing column; the test's own overrides it; the
    // defaults' current overrides r1's column, which a note says.
    assert_eq!(s1.drive, Drive::CurrentA(0.5));
    assert_eq!(s2.drive, Drive::CurrentA(1.0));
    assert_eq!(r1.drive, Drive::CurrentA(0.5));
    assert!(
        set.notes
            .iter()
            .any(|n| n.contains("r1.csv") && n.contains("current_a") && n.contains("overrides")),
        "{:?}",
        set.notes
    );
    assert_eq!(s1.force_smoothing_samples, 3);
    assert_eq!(s2.force_smoothing_samples, 1);
    assert_eq!(generic::dataset_label(&s1), "my-rig");
    assert_eq!(generic::dataset_label(&r1), "other");
    assert_eq!(generic::declared_set(&s1), Some(DeclaredSet::Train));
    assert_eq!(generic::declared_set(&s2), Some(DeclaredSet::Validate));
    assert_eq!(generic::declared_set(&r1), None);
    assert_eq!(s1.dataset, "my-rig/train");
    // One nominal period of warm-up for a sinusoid.
    assert!((s1.warmup_s() - 1.0).abs() < 1e-12);
}

#[test]
fn tests_yaml_refuses_unknown_keys_unknown_tests_and_contradictions() {
    let refused = |yaml: &str, family: Family| -> String {
        let dir = tempfile::tempdir().expect("tempdir");
        write(dir.path(), "s1.csv", SINE);
        write(dir.path(), "tests.yaml", yaml);
        let err = load_generic(dir.path(), family).expect_err(yaml);
        match &err {
            IdentError::BadDescription { file, .. } => {
                assert!(file.ends_with("tests.yaml"), "{}", file.display());
            }
            other => panic!("{yaml}: expected BadDescription, got {other:?}"),
        }
        err.to_string()
    };
    let text = refused(
        "tests:\n  s1:\n    current_a: 1\n    frequency: 2\n",
        Family::Mrd,
    );
    assert!(
        text.contains("tests.yaml") && text.contains("frequency"),
        "{text}"
    );
    let text = refused("default:\n  current_a: 1\n", Family::Mrd);
    assert!(text.contains("default"), "{text}");
    let text = refused("tests:\n  s9:\n    current_a: 1\n", Family::Mrd);
    assert!(text.contains("s9"), "{text}");
    let text = refused(
        "tests:\n  s1:\n    current_a: 1\n    kind: sine\n    frequency_hz: 2\n",
        Family::Mrd,
    );
    assert!(text.contains("amplitude_m"), "{text}");
    let text = refused(
        "tests:\n  s1:\n    current_a: 1\n    kind: record\n    frequency_hz: 2\n",
        Family::Mrd,
    );
    assert!(text.contains("record"), "{text}");
    let text = refused("tests:\n  s1:\n    tension_n: 100\n", Family::Mrd);
    assert!(text.contains("tension_n") && text.contains("s1"), "{text}");
    let text = refused(
        "tests:\n  s1:\n    tension_n: 100\n    pressure_pa: 1e5\n",
        Family::Fd,
    );
    assert!(text.contains("one drive"), "{text}");
    let text = refused(
        "tests:\n  s1:\n    current_a: 1\n    set: test\n",
        Family::Mrd,
    );
    assert!(text.contains("test"), "{text}");
    let text = refused(
        "tests:\n  s1:\n    current_a: 1\n    dataset: a/b\n",
        Family::Mrd,
    );
    assert!(text.contains("a/b"), "{text}");
}

#[test]
fn a_varying_current_becomes_a_drive_trace_measured_unless_commanded() {
    let dir = tempfile::tempdir().expect("tempdir");
    let ramp = "time_s,displacement_m,force_n,current_a\n0,0,1,0\n0.1,0.001,2,0.2\n0.2,0,3,0.4\n0.3,-0.001,2,0.3\n";
    write(dir.path(), "measured.csv", ramp);
    write(dir.path(), "told.csv", ramp);
    write(
        dir.path(),
        "command.csv",
        "time_s,displacement_m,force_n,current_command_ma\n0,0,1,0\n0.1,0.001,2,200\n0.2,0,3,400\n0.3,-0.001,2,300\n",
    );
    write(
        dir.path(),
        "tests.yaml",
        "tests:\n  told:\n    drive: commanded\n",
    );
    let tests = load_generic(dir.path(), Family::Mrd).expect("load");
    for (name, commanded) in [("measured", false), ("told", true), ("command", true)] {
        let t = only(&tests, name);
        let (values, is_command) = t.current_trace().expect("a current trace");
        assert_all_close(values, &[0.0, 0.2, 0.4, 0.3], name);
        assert_eq!(is_command, commanded, "{name}");
        assert!(t.pressure_trace().is_none());
        // The constant drive holds the peak, so the test is usable and matches rules.
        assert_eq!(t.drive, Drive::CurrentA(0.4), "{name}");
        assert!(t.usable());
    }

    // The friction damper: a varying pressure in bar is a pressure trace in Pa.
    let fd = tempfile::tempdir().expect("tempdir");
    write(
        fd.path(),
        "p.csv",
        "time_s,displacement_m,force_n,pressure_bar\n0,0,1,1\n1,1,2,3\n2,2,3,2\n",
    );
    let t = load_generic(fd.path(), Family::Fd)
        .expect("load fd")
        .remove(0);
    let (values, commanded) = t.pressure_trace().expect("a pressure trace");
    assert_all_close(values, &[1e5, 3e5, 2e5], "bar");
    assert!(!commanded);
    assert_eq!(
        t.drive_trace.as_ref().map(|d| d.quantity),
        Some(DriveQuantity::Pressure)
    );
    assert_eq!(t.drive, Drive::TensionN(3e5));

    // A command column contradicted by `drive: measured` is refused.
    write(
        dir.path(),
        "tests.yaml",
        "tests:\n  command:\n    drive: measured\n",
    );
    let err = load_generic(dir.path(), Family::Mrd).expect_err("a contradiction");
    assert!(
        matches!(&err, IdentError::BadDescription { message, .. } if message.contains("command")),
        "{err:?}"
    );
}

#[test]
fn the_mrd_model_runs_from_the_trace_not_from_the_constant_drive() {
    // The precedence the loader relies on: with a trace, the constant drive (the peak) is
    // not what drives the model.
    let tests = dbw_ident::data::load_mrd(&dbw_ident::default_data_dir()).expect("data");
    let constant = only(&tests, "2mm5Hz1A");
    let n = constant.len();
    let mut stepped = constant.clone();
    stepped.drive_trace = Some(dbw_ident::data::DriveTrace {
        quantity: DriveQuantity::Current,
        values: (0..n).map(|k| if k < n / 2 { 0.2 } else { 1.0 }).collect(),
        commanded: false,
    });
    let mut flat = constant.clone();
    flat.drive_trace = Some(dbw_ident::data::DriveTrace {
        quantity: DriveQuantity::Current,
        values: vec![1.0; n],
        commanded: false,
    });
    let model = MrdIdent::new(&the_project_template().mrd);
    let p = [
        90.0, 730.0, 1500.0, 8800.0, 650.0, 60.0, 0.5, 5000.0, -0.5, 1.3,
    ];
    let f_constant = model.simulate(&p, &constant, n);
    let f_flat = model.simulate(&p, &flat, n);
    let f_stepped = model.simulate(&p, &stepped, n);
    assert_eq!(f_flat, f_constant, "a flat trace at the drive is the drive");
    let early_difference = (0..n / 2)
        .map(|k| (f_stepped[k] - f_constant[k]).abs())
        .fold(0.0, f64::max);
    let peak = f_constant.iter().map(|f| f.abs()).fold(0.0, f64::max);
    assert!(
        early_difference > 0.1 * peak,
        "0.2 A for the first half must change the force ({early_difference} N of {peak} N)"
    );
}

#[test]
fn name_and_set_clauses_select_exact_names_and_the_declared_set() {
    let dir = tempfile::tempdir().expect("tempdir");
    for name in ["a1", "a10", "b", "c"] {
        write(
            dir.path(),
            &format!("{name}.csv"),
            "time_s,displacement_m,force_n,current_a\n0,0,1,0\n1,1,2,0\n2,0,3,0\n",
        );
    }
    write(
        dir.path(),
        "tests.yaml",
        "defaults:\n  dataset: rig\ntests:\n  a1:\n    set: train\n  a10:\n    set: train\n  b:\n    set: validate\n",
    );
    let tests = load_generic(dir.path(), Family::Mrd).expect("load");
    let selected = |rule: &str| -> Vec<String> {
        let f = Filter::parse(rule).expect(rule);
        tests
            .iter()
            .filter(|t| f.matches(t))
            .map(|t| t.name.clone())
            .collect()
    };
    assert_eq!(selected("name=a1|c"), ["a1", "c"], "exact, not contained");
    assert_eq!(selected("name~a1"), ["a1", "a10"]);
    assert_eq!(selected("set=train"), ["a1", "a10"]);
    assert_eq!(selected("set=validate"), ["b"]);
    assert_eq!(selected("set=train|validate"), ["a1", "a10", "b"]);
    assert_eq!(selected("set=train,name=a10;name=c"), ["a10", "c"]);
    assert_eq!(
        selected("dataset=rig").len(),
        4,
        "the label matches without the set"
    );
    assert!(selected("dataset=rig/train").is_empty());
    assert!(matches!(
        Filter::parse("set=test"),
        Err(IdentError::BadRule { .. })
    ));
    assert!(matches!(
        Filter::parse("name="),
        Err(IdentError::BadRule { .. })
    ));

    let s = rules::split(
        &tests,
        Family::Mrd,
        Some("set=train"),
        Some("set=validate"),
        &|t: &Test| t.usable(),
    )
    .expect("the declared split");
    let names =
        |idx: &[usize]| -> Vec<&str> { idx.iter().map(|&i| tests[i].name.as_str()).collect() };
    assert_eq!(names(&s.train), ["a1", "a10"]);
    assert_eq!(names(&s.validate), ["b"]);
}

#[test]
fn load_any_keeps_the_published_formats_and_reads_the_generic_one() {
    let root = dbw_ident::default_data_dir();
    // The ARTS files are *.csv.gz too, but their header is not the generic one.
    let arts = root.join("arts-friction-damper");
    assert!(!generic::is_generic_dir(&arts).expect("arts"));
    let fd = load_any(Family::Fd, &arts).expect("the ARTS set");
    assert!(
        fd.iter().all(|t| t.dataset.starts_with("arts-")),
        "published loader"
    );
    assert!(!generic::is_generic_dir(&root).expect("root"));
    let mrd = load_any(Family::Mrd, &root).expect("the data root");
    assert!(mrd.iter().any(|t| t.dataset == "utfsm-sinusoidal"));

    let dir = tempfile::tempdir().expect("tempdir");
    gz(
        dir.path(),
        "x.csv.gz",
        "# comment first\ntime_s,displacement_m,force_n,tension_n\n0,0,1,5\n1,1,2,5\n2,0,3,5\n",
    );
    assert!(generic::is_generic_dir(dir.path()).expect("generic"));
    let tests = load_any(Family::Fd, dir.path()).expect("generic");
    assert_eq!(tests.len(), 1);
    assert_eq!(tests[0].dataset, "generic");
    assert_eq!(tests[0].name, "x");
}

#[test]
fn the_writer_refuses_a_directory_that_is_not_empty() {
    let dir = tempfile::tempdir().expect("tempdir");
    write(
        dir.path(),
        "a.csv",
        "time_s,displacement_m,force_n,current_a\n0,0,1,0\n1,1,2,0\n2,0,3,0\n",
    );
    let tests = load_generic(dir.path(), Family::Mrd).expect("load");
    let refs: Vec<&Test> = tests.iter().collect();
    let err = write_generic(dir.path(), &refs, false).expect_err("not empty");
    assert!(matches!(err, IdentError::OutputNotEmpty { .. }), "{err:?}");
    assert_eq!(
        std::fs::read_dir(dir.path()).expect("list").count(),
        1,
        "nothing written"
    );
}

#[test]
fn a_commanded_trace_and_the_declared_set_survive_a_round_trip() {
    let dir = tempfile::tempdir().expect("tempdir");
    write(
        dir.path(),
        "c.csv",
        "time_s,displacement_m,velocity_m_s,force_n,current_command_a\n0,0,0.5,1,0\n0.1,0.001,0.25,2,0.3\n0.2,0,-0.125,3,0.1\n",
    );
    write(
        dir.path(),
        "tests.yaml",
        "tests:\n  c:\n    set: validate\n    dataset: bench-7\n    frequency_hz: 2.5\n    amplitude_m: 0.001\n",
    );
    let original = load_generic(dir.path(), Family::Mrd).expect("load");
    let out = tempfile::tempdir().expect("tempdir");
    let target = out.path().join("copy");
    let refs: Vec<&Test> = original.iter().collect();
    let files = write_generic(&target, &refs, true).expect("write");
    assert_eq!(files.len(), 2, "{files:?}");
    let copy = load_generic(&target, Family::Mrd).expect("load the copy");
    let (a, b) = (&original[0], &copy[0]);
    assert_eq!(b.name, "c");
    assert!(b.file.to_string_lossy().ends_with("c.csv.gz"));
    assert_eq!(b.dataset, "bench-7/validate");
    assert_eq!(b.excitation, a.excitation);
    assert_eq!(b.drive_trace, a.drive_trace);
    assert_eq!(b.current_trace().map(|(_, c)| c), Some(true));
    assert_eq!((&b.time_s, &b.velocity_m_s), (&a.time_s, &a.velocity_m_s));
}

#[test]
fn published_mr_damper_tests_converted_to_the_generic_format_fit_to_the_same_parameters() {
    let published = load_any(Family::Mrd, &dbw_ident::default_data_dir()).expect("UTFSM data");
    let chosen: Vec<Test> = ["2mm5Hz0A", "2mm5Hz0x5A", "2mm5Hz1A"]
        .iter()
        .map(|n| only(&published, n))
        .collect();
    let dir = tempfile::tempdir().expect("tempdir");
    let refs: Vec<&Test> = chosen.iter().collect();
    write_generic(dir.path(), &refs, false).expect("write the generic set");
    let converted = load_any(Family::Mrd, dir.path()).expect("load it back");
    assert_eq!(converted.len(), 3);
    for (a, b) in chosen.iter().zip(&converted) {
        assert_eq!(a.name, b.name);
        assert_eq!(b.dataset, a.dataset, "the label is carried over");
        assert_eq!(a.excitation, b.excitation, "{}", a.name);
        assert_eq!(a.drive, b.drive, "{}", a.name);
        assert_eq!(a.force_smoothing_samples, b.force_smoothing_samples);
        // Bit for bit: the writer's decimals parse back to the same numbers.
        assert_eq!(a.time_s, b.time_s, "{}", a.name);
        assert_eq!(a.displacement_m, b.displacement_m, "{}", a.name);
        assert_eq!(a.velocity_m_s, b.velocity_m_s, "{}", a.name);
        assert_eq!(a.force_n, b.force_n, "{}", a.name);
    }
    let template = the_project_template();
    let cfg = FitConfig {
        generations: 5,
        lm_iterations: 5,
        ..FitConfig::default()
    };
    let fit_of = |tests: &[Test]| {
        let train: Vec<&Test> = tests.iter().collect();
        let model = dbw_ident::model_for(Family::Mrd, &train, &template);
        fit::fit(model.as_ref(), &train, &cfg).expect("fit")
    };
    let (a, b) = (fit_of(&chosen), fit_of(&converted));
    assert_eq!(a.params.len(), b.params.len());
    for (k, (x, y)) in a.params.iter().zip(&b.params).enumerate() {
        assert!(
            (x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1e-300),
            "parameter {k}: {x} (published format) vs {y} (generic)"
        );
    }
    assert!(
        a.cost.is_finite() && a.cost > 0.0,
        "a real fit: cost {}",
        a.cost
    );
    assert!((a.cost - b.cost).abs() <= 1e-9 * a.cost);
}
