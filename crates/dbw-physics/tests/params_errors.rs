//! The parameter loader against bad input: every failure must be the right `ParamError`
//! variant, and its message must name the file (or the command line), the dotted key and
//! what was expected. The good files of `params/` must load, and the controller's
//! calibration of the damper must agree with the damper's own parameters.

// ParamError is large by design (see params::loader).
#![allow(clippy::result_large_err)]

use std::path::{Path, PathBuf};

use dbw_physics::params::{
    ControllerParams, DamperParams, Origin, ParamError, ParamSet, RoadParams, SimulationParams,
    VehicleParams, node,
};
use dbw_physics::runner::{Scenario, SimError, extract_own, extract_shared};

// ---------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------

/// A temporary directory, unique per process and test, removed when dropped (also when
/// the test panics).
struct TempDir(PathBuf);

impl TempDir {
    fn new(test: &str) -> Self {
        let dir =
            std::env::temp_dir().join(format!("dbw-params-errors-{}-{}", std::process::id(), test));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create the temporary directory");
        TempDir(dir)
    }

    fn write(&self, name: &str, text: &str) -> PathBuf {
        let path = self.0.join(name);
        std::fs::write(&path, text).expect("write a temporary parameter file");
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn params_file(name: &str) -> PathBuf {
    workspace_root().join("params").join(name)
}

/// The text of one of the project's parameter files.
fn real(name: &str) -> String {
    let path = params_file(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()))
}

/// The project's files, as the CLI reads them.
const ALL_FILES: [&str; 6] = dbw_physics::params::DEFAULT_FILES;

fn all_files() -> Vec<PathBuf> {
    ALL_FILES.iter().map(|f| params_file(f)).collect()
}

/// `text` with the one line whose trimmed start is `from` replaced by `to` (which may be
/// several lines, or empty to delete the line). Panics unless exactly one line matches,
/// so that a change of the project's files shows up here rather than as a vacuous test.
fn edit_line(text: &str, from: &str, to: Option<&str>) -> String {
    let matching = text
        .lines()
        .filter(|l| l.trim_start().starts_with(from))
        .count();
    assert_eq!(
        matching, 1,
        "expected exactly one line starting with `{from}` in the parameter file"
    );
    let mut out = String::new();
    for line in text.lines() {
        if line.trim_start().starts_with(from) {
            if let Some(to) = to {
                let indent = &line[..line.len() - line.trim_start().len()];
                for new_line in to.lines() {
                    out.push_str(indent);
                    out.push_str(new_line);
                    out.push('\n');
                }
            }
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

fn replace_line(text: &str, from: &str, to: &str) -> String {
    edit_line(text, from, Some(to))
}

/// [`replace_line`] for the first line starting with `from` after the line starting with
/// `section` (e.g. the `mrd:` section's `n:`, which the `fd:` section has too). Panics if
/// there is none, so that a change of the project's files shows up here.
fn replace_in_section(text: &str, section: &str, from: &str, to: &str) -> String {
    let mut out = String::new();
    let mut in_section = false;
    let mut done = false;
    for line in text.lines() {
        if line.trim_start().starts_with(section) {
            in_section = true;
        }
        if in_section && !done && line.trim_start().starts_with(from) {
            let indent = &line[..line.len() - line.trim_start().len()];
            for new_line in to.lines() {
                out.push_str(indent);
                out.push_str(new_line);
                out.push('\n');
            }
            done = true;
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    assert!(
        done,
        "no line starting with `{from}` after `{section}` in the parameter file"
    );
    out
}

fn delete_line(text: &str, from: &str) -> String {
    edit_line(text, from, None)
}

/// Loads `node`'s own parameters (without the shared keys) from `files`.
fn load_own<T>(node: &str, files: &[PathBuf]) -> Result<T, ParamError>
where
    T: serde::de::DeserializeOwned + dbw_physics::params::Validate,
{
    let set = ParamSet::from_files(node, files)?;
    extract_own(&set)
}

fn expect_err<T: std::fmt::Debug>(result: Result<T, ParamError>) -> ParamError {
    match result {
        Ok(v) => panic!("expected a parameter error, got Ok({v:?})"),
        Err(e) => e,
    }
}

/// Asserts that `message` contains every one of `needles`.
fn assert_mentions(message: &str, needles: &[&str]) {
    for needle in needles {
        assert!(
            message.contains(needle),
            "the message should mention `{needle}`:\n{message}"
        );
    }
}

/// Checks an `OutOfRange` error: its origin, key and the expected text, and that the
/// message names the origin, the key, the value and what was expected.
fn assert_out_of_range(
    err: &ParamError,
    origin_want: &Origin,
    node_want: &str,
    key_want: &str,
    value_want: &str,
    expected_contains: &[&str],
) {
    let message = err.to_string();
    let ParamError::OutOfRange {
        origin,
        node,
        key,
        value,
        expected,
    } = err
    else {
        panic!("expected OutOfRange, got {err:?}\n{message}");
    };
    assert_eq!(origin, origin_want, "{message}");
    assert_eq!(node, node_want, "{message}");
    assert_eq!(key, key_want, "{message}");
    assert_eq!(value, value_want, "{message}");
    for part in expected_contains {
        assert!(
            expected.contains(part),
            "the expected range `{expected}` should contain `{part}`"
        );
    }
    let origin_text = origin_want.to_string();
    assert_mentions(&message, &[&origin_text, key_want, value_want, expected]);
}

// ---------------------------------------------------------------------------------------
// Unknown keys
// ---------------------------------------------------------------------------------------

#[test]
fn typo_in_a_quarter_car_key_is_an_unknown_key() {
    let dir = TempDir::new("typo_unknown_key");
    let text = replace_line(
        &real("quarter_car.yaml"),
        "sprung_mass_kg:",
        "sprung_mas_kg: 320.0",
    );
    let file = dir.write("quarter_car.yaml", &text);
    let err = expect_err(load_own::<VehicleParams>(
        node::PLANT,
        std::slice::from_ref(&file),
    ));
    let message = err.to_string();
    let ParamError::UnknownKey {
        origin,
        node,
        key,
        expected,
    } = &err
    else {
        panic!("expected UnknownKey, got {err:?}\n{message}");
    };
    assert_eq!(origin, &Origin::File(file.clone()), "{message}");
    assert_eq!(node, "quarter_car");
    assert_eq!(key, "sprung_mas_kg", "{message}");
    // What was expected: the keys of the quarter car, among them the one misspelt.
    assert!(
        expected.contains("sprung_mass_kg") && expected.contains("unsprung_mass_kg"),
        "expected should list the allowed keys: {expected}"
    );
    assert_mentions(
        &message,
        &[
            &file.display().to_string(),
            "sprung_mas_kg",
            "sprung_mass_kg",
        ],
    );
}

#[test]
fn unknown_nested_key_is_reported_with_its_dotted_name() {
    let dir = TempDir::new("nested_unknown_key");
    // Keep `n` and add `nn` beside it, in the MRD's Bouc-Wen section.
    let text = replace_in_section(&real("damper.yaml"), "mrd:", "n: 1.0", "n: 1.0\nnn: 2.0");
    let file = dir.write("damper.yaml", &text);
    let err = expect_err(load_own::<DamperParams>(
        node::DAMPER,
        std::slice::from_ref(&file),
    ));
    let message = err.to_string();
    let ParamError::UnknownKey {
        origin,
        node,
        key,
        expected,
    } = &err
    else {
        panic!("expected UnknownKey, got {err:?}\n{message}");
    };
    assert_eq!(origin, &Origin::File(file.clone()), "{message}");
    assert_eq!(node, "damper");
    assert_eq!(key, "mrd.bouc_wen.nn", "{message}");
    for k in ["a_per_m", "beta_per_m", "gamma_per_m"] {
        assert!(
            expected.contains(k),
            "expected should list `{k}`: {expected}"
        );
    }
    assert_mentions(
        &message,
        &[
            &file.display().to_string(),
            "mrd.bouc_wen.nn",
            "a_per_m",
            "gamma_per_m",
        ],
    );
}

#[test]
fn unknown_key_blames_the_file_that_set_it() {
    let dir = TempDir::new("unknown_key_origin");
    // The unknown key is in the first file; a later file sets another key.
    let text = replace_line(
        &real("quarter_car.yaml"),
        "sprung_mass_kg:",
        "sprung_mass_kg: 320.0\nsprung_mas_kg: 330.0",
    );
    let first = dir.write("quarter_car.yaml", &text);
    let second = dir.write(
        "overlay.yaml",
        "quarter_car:\n  ros__parameters:\n    unsprung_mass_kg: 33.0\n",
    );
    let err = expect_err(load_own::<VehicleParams>(
        node::PLANT,
        &[first.clone(), second.clone()],
    ));
    let message = err.to_string();
    let ParamError::UnknownKey { origin, key, .. } = &err else {
        panic!("expected UnknownKey, got {err:?}\n{message}");
    };
    assert_eq!(origin, &Origin::File(first.clone()), "{message}");
    assert!(
        !message.contains(&second.display().to_string()),
        "the file that did not set the key is blamed: {message}"
    );
    assert_eq!(key, "sprung_mas_kg", "{message}");
}

#[test]
fn unknown_key_message_states_the_allowed_keys_once() {
    let dir = TempDir::new("unknown_key_expected_text");
    let text = replace_in_section(&real("damper.yaml"), "mrd:", "n: 1.0", "n: 1.0\nnn: 2.0");
    let file = dir.write("damper.yaml", &text);
    let err = expect_err(load_own::<DamperParams>(
        node::DAMPER,
        std::slice::from_ref(&file),
    ));
    let message = err.to_string();
    assert!(matches!(err, ParamError::UnknownKey { .. }), "{message}");
    // The list of allowed keys is introduced once, not as "one of: one of ...".
    assert_eq!(
        message.matches("one of").count(),
        1,
        "the allowed keys should be introduced once: {message}"
    );
}

// ---------------------------------------------------------------------------------------
// Missing keys
// ---------------------------------------------------------------------------------------

#[test]
fn deleted_quarter_car_key_is_a_missing_key() {
    let dir = TempDir::new("missing_key");
    let text = delete_line(&real("quarter_car.yaml"), "tyre_damping_n_s_per_m:");
    assert!(!text.contains("tyre_damping_n_s_per_m:"));
    let file = dir.write("quarter_car.yaml", &text);
    let err = expect_err(load_own::<VehicleParams>(
        node::PLANT,
        std::slice::from_ref(&file),
    ));
    let message = err.to_string();
    let ParamError::MissingKey {
        node,
        key,
        searched,
    } = &err
    else {
        panic!("expected MissingKey, got {err:?}\n{message}");
    };
    assert_eq!(node, "quarter_car");
    assert_eq!(key, "tyre_damping_n_s_per_m", "{message}");
    assert!(searched.contains(&file.display().to_string()), "{message}");
    assert_mentions(
        &message,
        &[
            "missing",
            "tyre_damping_n_s_per_m",
            &file.display().to_string(),
        ],
    );
}

#[test]
fn deleted_nested_damper_key_is_a_missing_key_with_its_dotted_name() {
    let dir = TempDir::new("missing_nested_key");
    let text = delete_line(&real("damper.yaml"), "coil_time_constant_s:");
    let file = dir.write("damper.yaml", &text);
    let err = expect_err(load_own::<DamperParams>(
        node::DAMPER,
        std::slice::from_ref(&file),
    ));
    let message = err.to_string();
    let ParamError::MissingKey { key, searched, .. } = &err else {
        panic!("expected MissingKey, got {err:?}\n{message}");
    };
    assert_eq!(key, "mrd.coil_time_constant_s", "{message}");
    assert!(searched.contains(&file.display().to_string()), "{message}");
    assert_mentions(&message, &["mrd.coil_time_constant_s", "damper"]);
}

// ---------------------------------------------------------------------------------------
// Out-of-range values
// ---------------------------------------------------------------------------------------

#[test]
fn negative_mass_is_out_of_range() {
    let dir = TempDir::new("negative_mass");
    let text = replace_line(
        &real("quarter_car.yaml"),
        "unsprung_mass_kg:",
        "unsprung_mass_kg: -32.0",
    );
    let file = dir.write("quarter_car.yaml", &text);
    let err = expect_err(load_own::<VehicleParams>(
        node::PLANT,
        std::slice::from_ref(&file),
    ));
    assert_out_of_range(
        &err,
        &Origin::File(file.clone()),
        "quarter_car",
        "unsprung_mass_kg",
        "-32",
        &["> 0"],
    );
}

#[test]
fn bouc_wen_exponent_below_one_is_out_of_range() {
    let dir = TempDir::new("bouc_wen_n");
    let text = replace_in_section(&real("damper.yaml"), "mrd:", "n: 1.0", "n: 0.5");
    let file = dir.write("damper.yaml", &text);
    let err = expect_err(load_own::<DamperParams>(
        node::DAMPER,
        std::slice::from_ref(&file),
    ));
    assert_out_of_range(
        &err,
        &Origin::File(file.clone()),
        "damper",
        "mrd.bouc_wen.n",
        "0.5",
        &["1"],
    );
    // The lower bound is n = 1 (inclusive).
    let ParamError::OutOfRange { expected, .. } = &err else {
        unreachable!()
    };
    assert!(
        expected.contains("[1,") || expected.contains(">= 1"),
        "the range should start at 1: {expected}"
    );
}

#[test]
fn coil_time_constant_zero_or_negative_is_out_of_range() {
    let dir = TempDir::new("coil_time_constant");
    for (i, bad) in ["0.0", "-0.01"].into_iter().enumerate() {
        let text = replace_line(
            &real("damper.yaml"),
            "coil_time_constant_s:",
            &format!("coil_time_constant_s: {bad}"),
        );
        let file = dir.write(&format!("damper{i}.yaml"), &text);
        let err = expect_err(load_own::<DamperParams>(
            node::DAMPER,
            std::slice::from_ref(&file),
        ));
        let value = bad.parse::<f64>().unwrap().to_string();
        assert_out_of_range(
            &err,
            &Origin::File(file.clone()),
            "damper",
            "mrd.coil_time_constant_s",
            &value,
            &["> 0"],
        );
    }
}

#[test]
fn road_a_exponent_above_break_not_below_the_one_below_is_out_of_range() {
    let dir = TempDir::new("road_exponents");
    // n2 = n1 = 2 and n2 = 2.5 > n1 = 2 both break 2 >= n1 > n2 > 1.
    for (i, bad) in ["2.0", "2.5"].into_iter().enumerate() {
        let text = replace_line(
            &real("road_generator.yaml"),
            "exponent_above_break:",
            &format!("exponent_above_break: {bad}"),
        );
        let file = dir.write(&format!("road{i}.yaml"), &text);
        let err = expect_err(load_own::<RoadParams>(
            node::ROAD,
            std::slice::from_ref(&file),
        ));
        let message = err.to_string();
        let ParamError::OutOfRange { key, expected, .. } = &err else {
            panic!("expected OutOfRange, got {err:?}\n{message}");
        };
        // Either exponent may be blamed; the message must say what relation is expected.
        assert!(
            key == "road_a.exponent_above_break" || key == "road_a.exponent_below_break",
            "{message}"
        );
        assert!(expected.contains("exponent_"), "{message}");
        assert_mentions(&message, &[&file.display().to_string(), key, "road_a."]);
    }
}

#[test]
fn control_period_zero_is_out_of_range() {
    let dir = TempDir::new("control_period");
    let text = replace_line(
        &real("simulation.yaml"),
        "control_period_s:",
        "control_period_s: 0",
    );
    let sim = dir.write("simulation.yaml", &text);
    let mut files = all_files();
    files[0] = sim.clone();

    // Through the shared extraction of one node's set ...
    let set = ParamSet::from_files(node::PLANT, &files).expect("the files read");
    let err = expect_err(extract_shared(&set));
    assert_out_of_range(
        &err,
        &Origin::File(sim.clone()),
        "quarter_car",
        "control_period_s",
        "0",
        &[],
    );

    // ... and through the whole scenario.
    let err = Scenario::load(&files, &[]).expect_err("a zero control period must fail");
    let message = err.to_string();
    let SimError::Params(ParamError::OutOfRange { key, origin, .. }) = &err else {
        panic!("expected SimError::Params(OutOfRange), got {err:?}\n{message}");
    };
    assert_eq!(key, "control_period_s");
    assert_eq!(origin, &Origin::File(sim.clone()));
    assert_mentions(&message, &[&sim.display().to_string(), "control_period_s"]);
}

#[test]
fn zero_integration_substeps_is_out_of_range() {
    let dir = TempDir::new("substeps");
    let text = replace_line(
        &real("quarter_car.yaml"),
        "integration_substeps:",
        "integration_substeps: 0",
    );
    let file = dir.write("quarter_car.yaml", &text);
    let err = expect_err(load_own::<VehicleParams>(
        node::PLANT,
        std::slice::from_ref(&file),
    ));
    assert_out_of_range(
        &err,
        &Origin::File(file.clone()),
        "quarter_car",
        "integration_substeps",
        "0",
        &["1"],
    );

    let text = replace_line(
        &real("damper.yaml"),
        "integration_substeps:",
        "integration_substeps: 0",
    );
    let file = dir.write("damper.yaml", &text);
    let err = expect_err(load_own::<DamperParams>(
        node::DAMPER,
        std::slice::from_ref(&file),
    ));
    assert_out_of_range(
        &err,
        &Origin::File(file.clone()),
        "damper",
        "integration_substeps",
        "0",
        &["1"],
    );
}

// ---------------------------------------------------------------------------------------
// Wrong types
// ---------------------------------------------------------------------------------------

#[test]
fn string_for_a_number_is_a_wrong_type() {
    let dir = TempDir::new("wrong_type");
    let text = replace_line(
        &real("quarter_car.yaml"),
        "sprung_mass_kg:",
        "sprung_mass_kg: heavy",
    );
    let file = dir.write("quarter_car.yaml", &text);
    let err = expect_err(load_own::<VehicleParams>(
        node::PLANT,
        std::slice::from_ref(&file),
    ));
    let message = err.to_string();
    let ParamError::WrongType {
        origin,
        node,
        key,
        message: what,
    } = &err
    else {
        panic!("expected WrongType, got {err:?}\n{message}");
    };
    assert_eq!(origin, &Origin::File(file.clone()), "{message}");
    assert_eq!(node, "quarter_car");
    assert_eq!(key, "sprung_mass_kg", "{message}");
    // What was found (a string) and what was expected (a floating-point number).
    assert!(what.contains("string"), "{message}");
    assert!(what.contains("f64") || what.contains("number"), "{message}");
    assert_mentions(&message, &[&file.display().to_string(), "sprung_mass_kg"]);
}

#[test]
fn quoted_number_in_a_nested_key_is_a_wrong_type() {
    let dir = TempDir::new("wrong_type_nested");
    let text = replace_line(
        &real("damper.yaml"),
        "coil_time_constant_s:",
        "coil_time_constant_s: \"0.010\"",
    );
    let file = dir.write("damper.yaml", &text);
    let err = expect_err(load_own::<DamperParams>(
        node::DAMPER,
        std::slice::from_ref(&file),
    ));
    let message = err.to_string();
    let ParamError::WrongType { origin, key, .. } = &err else {
        panic!("expected WrongType, got {err:?}\n{message}");
    };
    assert_eq!(origin, &Origin::File(file.clone()), "{message}");
    assert_eq!(key, "mrd.coil_time_constant_s", "{message}");
    assert_mentions(
        &message,
        &[&file.display().to_string(), "mrd.coil_time_constant_s"],
    );
}

// ---------------------------------------------------------------------------------------
// Layout errors
// ---------------------------------------------------------------------------------------

#[test]
fn section_without_ros_parameters_is_a_layout_error() {
    let dir = TempDir::new("no_ros_parameters");
    let file = dir.write(
        "quarter_car.yaml",
        "quarter_car:\n  sprung_mass_kg: 320.0\n  unsprung_mass_kg: 32.0\n",
    );
    let err = expect_err(ParamSet::from_files(
        node::PLANT,
        std::slice::from_ref(&file),
    ));
    let message = err.to_string();
    let ParamError::Layout { origin, .. } = &err else {
        panic!("expected Layout, got {err:?}\n{message}");
    };
    assert_eq!(origin, &Origin::File(file.clone()), "{message}");
    assert_mentions(
        &message,
        &[
            &file.display().to_string(),
            "quarter_car",
            "ros__parameters",
        ],
    );
}

#[test]
fn top_level_list_is_a_layout_error() {
    let dir = TempDir::new("top_level_list");
    let file = dir.write(
        "list.yaml",
        "- quarter_car:\n    ros__parameters:\n      sprung_mass_kg: 320.0\n",
    );
    let err = expect_err(ParamSet::from_files(
        node::PLANT,
        std::slice::from_ref(&file),
    ));
    let message = err.to_string();
    let ParamError::Layout { origin, .. } = &err else {
        panic!("expected Layout, got {err:?}\n{message}");
    };
    assert_eq!(origin, &Origin::File(file.clone()), "{message}");
    assert_mentions(&message, &[&file.display().to_string(), "mapping"]);
}

#[test]
fn invalid_yaml_is_a_yaml_error_with_a_line_number() {
    let dir = TempDir::new("invalid_yaml");
    // Line 4 holds a second `:` in a plain scalar context, which YAML forbids.
    let file = dir.write(
        "broken.yaml",
        "quarter_car:\n  ros__parameters:\n    sprung_mass_kg: 320.0\n    unsprung_mass_kg: 32.0: 1\n",
    );
    let err = expect_err(ParamSet::from_files(
        node::PLANT,
        std::slice::from_ref(&file),
    ));
    let message = err.to_string();
    let ParamError::Yaml {
        origin,
        message: what,
    } = &err
    else {
        panic!("expected Yaml, got {err:?}\n{message}");
    };
    assert_eq!(origin, &Origin::File(file.clone()), "{message}");
    assert!(
        what.contains("line 4"),
        "the parser message should name line 4: {message}"
    );
    assert_mentions(&message, &[&file.display().to_string(), "line 4"]);
}

#[test]
fn unreadable_file_is_a_read_error_naming_the_path() {
    let dir = TempDir::new("unreadable");
    let missing = dir.0.join("does-not-exist.yaml");
    let err = expect_err(ParamSet::from_files(
        node::PLANT,
        &[params_file("quarter_car.yaml"), missing.clone()],
    ));
    let message = err.to_string();
    let ParamError::Read { file, source } = &err else {
        panic!("expected Read, got {err:?}\n{message}");
    };
    assert_eq!(file, &missing);
    assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
    assert_mentions(&message, &[&missing.display().to_string()]);
}

// ---------------------------------------------------------------------------------------
// Overrides
// ---------------------------------------------------------------------------------------

#[test]
fn out_of_range_override_names_the_command_line() {
    let mut set = ParamSet::from_files(node::DAMPER, &all_files()).expect("the files read");
    set.apply_override("mrd.coil_time_constant_s:=-1")
        .expect("a well-formed override");
    let err = expect_err(extract_own::<DamperParams>(&set));
    assert_out_of_range(
        &err,
        &Origin::CommandLine,
        "damper",
        "mrd.coil_time_constant_s",
        "-1",
        &["> 0"],
    );
    assert!(err.to_string().starts_with("command line"), "{err}");
}

#[test]
fn override_without_assignment_is_a_bad_override() {
    let mut set = ParamSet::from_files(node::DAMPER, &all_files()).expect("the files read");
    for text in ["mrd.coil_time_constant_s=0.01", "mrd.coil_time_constant_s"] {
        let err = set
            .apply_override(text)
            .expect_err("an override without `:=` must be refused");
        let message = err.to_string();
        let ParamError::BadOverride { text: given, .. } = &err else {
            panic!("expected BadOverride, got {err:?}\n{message}");
        };
        assert_eq!(given, text);
        assert_mentions(&message, &[text, ":="]);
    }
    // The refused overrides changed nothing.
    let damper: DamperParams = extract_own(&set).expect("the set still extracts");
    assert_eq!(damper.mrd.coil_time_constant_s, 0.010);
}

#[test]
fn override_sets_the_value_with_its_natural_type() {
    let mut set = ParamSet::from_files(node::DAMPER, &all_files()).expect("the files read");
    set.apply_override("mrd.coil_time_constant_s:=0.02")
        .expect("a well-formed override");
    set.apply_override("integration_substeps:=4")
        .expect("a well-formed override");
    let damper: DamperParams = extract_own(&set).expect("the overridden set extracts");
    assert_eq!(damper.mrd.coil_time_constant_s, 0.02);
    assert_eq!(damper.integration_substeps, 4);
    assert_eq!(
        set.entries()["mrd.coil_time_constant_s"].origin,
        Origin::CommandLine
    );
}

// ---------------------------------------------------------------------------------------
// Precedence
// ---------------------------------------------------------------------------------------

fn vehicle(files: &[PathBuf]) -> VehicleParams {
    load_own(node::PLANT, files).unwrap_or_else(|e| panic!("the files should load: {e}"))
}

#[test]
fn later_file_overrides_earlier_one() {
    let dir = TempDir::new("later_file_wins");
    let base = params_file("quarter_car.yaml");
    let overlay = dir.write(
        "overlay.yaml",
        "quarter_car:\n  ros__parameters:\n    sprung_mass_kg: 400.0\n",
    );
    let v = vehicle(&[base.clone(), overlay.clone()]);
    assert_eq!(v.sprung_mass_kg, 400.0);
    // Keys the overlay does not set keep the base's values.
    assert_eq!(v.unsprung_mass_kg, 32.0);

    let set = ParamSet::from_files(node::PLANT, &[base.clone(), overlay.clone()]).unwrap();
    assert_eq!(
        set.entries()["sprung_mass_kg"].origin,
        Origin::File(overlay.clone())
    );
    assert_eq!(
        set.entries()["unsprung_mass_kg"].origin,
        Origin::File(base.clone())
    );

    // The other way round, the project's file wins.
    let v = vehicle(&[overlay, base]);
    assert_eq!(v.sprung_mass_kg, 320.0);
}

#[test]
fn own_section_overrides_wildcard_whatever_the_order() {
    let dir = TempDir::new("own_over_wildcard");
    let base = params_file("quarter_car.yaml");
    let own_first = dir.write(
        "own_first.yaml",
        "quarter_car:\n  ros__parameters:\n    sprung_mass_kg: 400.0\n\
         /**:\n  ros__parameters:\n    sprung_mass_kg: 999.0\n    unsprung_mass_kg: 40.0\n",
    );
    let wildcard_first = dir.write(
        "wildcard_first.yaml",
        "/**:\n  ros__parameters:\n    sprung_mass_kg: 999.0\n    unsprung_mass_kg: 40.0\n\
         quarter_car:\n  ros__parameters:\n    sprung_mass_kg: 400.0\n",
    );
    for file in [own_first, wildcard_first] {
        let v = vehicle(&[base.clone(), file.clone()]);
        assert_eq!(v.sprung_mass_kg, 400.0, "{}", file.display());
        // The wildcard still sets what the own section does not.
        assert_eq!(v.unsprung_mass_kg, 40.0, "{}", file.display());
    }
}

#[test]
fn slash_node_and_wildcard_node_section_names_apply() {
    let dir = TempDir::new("section_names");
    let base = params_file("quarter_car.yaml");
    let absolute = dir.write(
        "absolute.yaml",
        "/quarter_car:\n  ros__parameters:\n    sprung_mass_kg: 410.0\n",
    );
    let wildcard_node = dir.write(
        "wildcard_node.yaml",
        "/**/quarter_car:\n  ros__parameters:\n    sprung_mass_kg: 420.0\n",
    );
    assert_eq!(vehicle(&[base.clone(), absolute]).sprung_mass_kg, 410.0);
    assert_eq!(vehicle(&[base, wildcard_node]).sprung_mass_kg, 420.0);
}

#[test]
fn another_nodes_section_is_ignored() {
    let dir = TempDir::new("other_node_ignored");
    let base = params_file("quarter_car.yaml");
    // Other nodes' sections set the plant's key, and one holds a key the plant does not
    // know; none of them may reach the plant.
    let other = dir.write(
        "other.yaml",
        "damper:\n  ros__parameters:\n    sprung_mass_kg: 1.0\n\
         /**/damper:\n  ros__parameters:\n    sprung_mass_kg: 2.0\n\
         /ns/quarter_car:\n  ros__parameters:\n    sprung_mass_kg: 3.0\n\
         road_generator:\n  ros__parameters:\n    no_such_key: 4.0\n",
    );
    let v = vehicle(&[base, other]);
    assert_eq!(v.sprung_mass_kg, 320.0);
}

// ---------------------------------------------------------------------------------------
// The project's files
// ---------------------------------------------------------------------------------------

#[test]
fn project_parameter_files_load_as_a_scenario() {
    let scenario = Scenario::load(
        &all_files(),
        &[("quarter_car", "duration_s:=1.0".to_string())],
    )
    .unwrap_or_else(|e| panic!("the project's parameter files should load: {e}"));
    assert_eq!(scenario.duration_s(), 1.0);
    assert!(scenario.period_s() > 0.0);
    assert_eq!(scenario.steps(), (1.0 / scenario.period_s()).round() as u64);
    // Each node's section reached its struct (spot checks against the files' text).
    assert!(real("quarter_car.yaml").contains(&format!(
        "sprung_mass_kg: {:?}",
        scenario.vehicle.sprung_mass_kg
    )));
    assert!(real("damper.yaml").contains(&format!(
        "damper_type: {}",
        scenario.damper.damper_type.as_str()
    )));
    assert!(real("controller.yaml").contains(&format!(
        "actuator: {}",
        scenario.controller.actuator.as_str()
    )));
}

#[test]
fn controller_damper_mismatch_is_inconsistent() {
    let err = Scenario::load(&all_files(), &[(node::CONTROLLER, "actuator:=fd".into())])
        .expect_err("an fd controller on an mrd damper must be refused");
    let message = err.to_string();
    let SimError::Inconsistent(what) = &err else {
        panic!("expected SimError::Inconsistent, got {err:?}\n{message}");
    };
    assert_mentions(what, &["actuator", "fd", "mrd"]);
}

#[test]
fn controller_calibration_matches_damper_and_vehicle() {
    let files = all_files();
    let controller: ControllerParams = load_own(node::CONTROLLER, &files).unwrap();
    let damper: DamperParams = load_own(node::DAMPER, &files).unwrap();
    let vehicle: VehicleParams = load_own(node::PLANT, &files).unwrap();
    let shared: SimulationParams =
        extract_shared(&ParamSet::from_files(node::CONTROLLER, &files).unwrap()).unwrap();
    assert!(shared.control_period_s > 0.0);

    let vsc = &controller.vsc;
    let mrd = &damper.mrd;
    assert_eq!(vsc.mrd_force_n_at_0a, mrd.hysteretic_force_n_at_0a);
    assert_eq!(vsc.mrd_force_n_per_a, mrd.hysteretic_force_n_per_a);
    assert_eq!(
        vsc.mrd_viscous_n_s_per_m_at_0a,
        mrd.viscous_damping_n_s_per_m_at_0a
    );
    assert_eq!(
        vsc.mrd_viscous_n_s_per_m_per_a,
        mrd.viscous_damping_n_s_per_m_per_a
    );
    let fd = &damper.fd;
    let fd_gain = fd.friction_coefficient * f64::from(fd.pad_count) * fd.pad_piston_area_m2;
    assert!(
        ((vsc.fd_force_n_per_pa - fd_gain) / fd_gain).abs() <= 1e-3,
        "controller fd_force_n_per_pa {} but damper mu*pads*area = {fd_gain}",
        vsc.fd_force_n_per_pa
    );
    assert_eq!(
        vsc.suspension_stiffness_n_per_m,
        vehicle.suspension_stiffness_n_per_m
    );
}

/// Regression: a section under a misspelled node name was ignored without a word, so a
/// `quater_car:` file changed nothing and the run went on with the project's values.
#[test]
fn a_section_that_names_no_node_is_a_layout_error_naming_it() {
    let dir = TempDir::new("misspelled-section");
    let file = dir.write(
        "mine.yaml",
        "quater_car:\n  ros__parameters:\n    sprung_mass_kg: 400.0\n",
    );
    let mut files = all_files();
    files.push(file.clone());
    let err = Scenario::load(&files, &[]).expect_err("a misspelled section must fail");
    let message = err.to_string();
    let SimError::Params(ParamError::Layout { origin, .. }) = &err else {
        panic!("expected SimError::Params(Layout), got {err:?}\n{message}");
    };
    assert_eq!(origin, &Origin::File(file.clone()));
    assert_mentions(
        &message,
        &["quater_car", "quarter_car", &file.display().to_string()],
    );
    // Namespaced and wildcard forms of real nodes are sections of the graph.
    let ok = dir.write(
        "ok.yaml",
        "/**/quarter_car:\n  ros__parameters:\n    sprung_mass_kg: 300.0\n/recorder:\n  ros__parameters: {}\n",
    );
    let mut files = all_files();
    files.push(ok);
    Scenario::load(&files, &[]).expect("namespaced sections of real nodes load");
}

/// Regression: a shared key missing from every file was reported as "searched: no files".
#[test]
fn a_missing_shared_key_names_the_files_searched() {
    let dir = TempDir::new("missing-shared");
    let sim = dir.write(
        "simulation.yaml",
        &delete_line(&real("simulation.yaml"), "duration_s:"),
    );
    let files: Vec<PathBuf> = all_files()
        .into_iter()
        .map(|f| {
            if f.ends_with("simulation.yaml") {
                sim.clone()
            } else {
                f
            }
        })
        .collect();
    let err = Scenario::load(&files, &[]).expect_err("a missing duration must fail");
    let message = err.to_string();
    let SimError::Params(ParamError::MissingKey { key, .. }) = &err else {
        panic!("expected SimError::Params(MissingKey), got {err:?}\n{message}");
    };
    assert_eq!(key, "duration_s");
    assert_mentions(&message, &[&sim.display().to_string()]);
    assert!(!message.contains("no files"), "{message}");
}
