//! A documented, generic bench data format for damper tests (docs/bench-format.md), so that
//! anyone's rig data (or any published data set) can be identified and diagnosed without
//! writing a loader.
//!
//! A data set is a directory:
//! - one comma-separated file per test, `<name>.csv` or gzip-compressed `<name>.csv.gz`
//!   (recognised by its magic bytes), read in name order; the test is named by the file
//!   stem;
//! - a header row of `quantity_unit` names, in any order, case-insensitive, whitespace
//!   trimmed: `time_s`; `displacement_m|mm|cm|in`; `force_n|kn|lbf|kip`; optionally
//!   `velocity_m_s|cm_s|mm_s|in_s` (without it the velocity is the central difference of
//!   the displacement); and the drive: for the MR damper `current_a|ma` (or
//!   `current_command_a|ma`), for the friction damper `pressure_pa|bar` (or
//!   `pressure_command_pa|bar`) or, for a band-tension damper, `tension_n|lbf`. Other
//!   columns are ignored and named in [`GenericSet::notes`]. Lines starting with `#` and
//!   blank lines are skipped anywhere;
//! - optionally `tests.yaml`: `defaults:` and `tests: {<name>: facts}` (see [`TestFacts`]).
//!
//! Every value is converted to SI once, on load, with the constants of [`crate::data`].
//!
//! # Drives that vary in time
//!
//! [`Test`] has no drive variant for a time-varying input: a drive column that is constant
//! over the test (to [`CONSTANT_DRIVE_TOLERANCE`] relative) becomes the constant
//! [`Drive::CurrentA`] / [`Drive::TensionN`], as the published sets do (the drive then has
//! settled before the first sample). One that varies becomes [`Test::drive_trace`], and
//! [`Test::drive`] holds the trace's largest value, so that the test is
//! [`Test::usable`], matches `current_a=`/`tension_lb=` rules by its peak and prints
//! meaningfully. The trace takes precedence wherever the force is computed: `MrdIdent` and
//! `FdIdent` run from [`Test::current_trace`] / [`Test::pressure_trace`] when present and
//! fall back to the constant drive only without one. The peak (not the first value) is
//! chosen because the FD model's reference drive, which also sets its supply pressure, is
//! the largest training drive ([`crate::reference_drive`]): the peak keeps a commanded
//! pressure trace within what the supply can deliver.
//!
//! A constant FD pressure is carried as [`Drive::TensionN`] holding the pressure in Pa:
//! the bench FD model's sliding force is `gain × drive + offset`, linear in whatever
//! quantity sets it, so the fitted gain is then per pascal rather than per newton. A
//! varying band tension is carried, likewise, as a measured trace of quantity
//! [`DriveQuantity::Pressure`] holding newtons.
//!
//! # The declared training/validation set
//!
//! `tests.yaml` may say `set: train` or `set: validate` for a test; rules select on it with
//! `set=train`. [`Test`] has no field for it, so it travels in the data set label:
//! [`Test::dataset`] is `<label>/<set>` ([`SET_SEPARATOR`]), read back by
//! [`declared_set`]; [`dataset_label`] gives the part before the separator, which is what
//! `dataset=` rules match. Labels may therefore not contain the separator.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::data::{
    self, Drive, DriveQuantity, DriveTrace, Excitation, Family, M_PER_IN, M_PER_MM, N_PER_KIP,
    N_PER_LBF, Test, VelocitySource,
};
use crate::error::{IdentError, Result};

/// The name of the optional description file of a generic data set.
pub const FACTS_FILE: &str = "tests.yaml";
/// The data set label of a test whose facts give none.
pub const DEFAULT_DATASET: &str = "generic";
/// Separates the data set label from the declared set in [`Test::dataset`].
pub const SET_SEPARATOR: char = '/';
/// A drive column whose values all lie within this fraction of its largest magnitude of
/// each other is constant.
pub const CONSTANT_DRIVE_TOLERANCE: f64 = 1e-9;
/// The fewest samples a test must hold (a central difference needs three).
pub const MIN_SAMPLES: usize = 3;
/// Pascals per bar.
pub const PA_PER_BAR: f64 = 1e5;
/// Metres per centimetre.
pub const M_PER_CM: f64 = 1e-2;
/// Amperes per milliampere.
pub const A_PER_MA: f64 = 1e-3;
/// Newtons per kilonewton.
pub const N_PER_KN: f64 = 1e3;

/// Which side of a held-out protocol a test is declared for (`set:` in `tests.yaml`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DeclaredSet {
    /// A training test.
    Train,
    /// A validation test.
    Validate,
}

impl DeclaredSet {
    /// The name used in `tests.yaml`, rules and [`Test::dataset`].
    pub fn as_str(self) -> &'static str {
        match self {
            DeclaredSet::Train => "train",
            DeclaredSet::Validate => "validate",
        }
    }

    /// Reads `train` or `validate`.
    pub fn parse(text: &str) -> Option<DeclaredSet> {
        match text {
            "train" => Some(DeclaredSet::Train),
            "validate" => Some(DeclaredSet::Validate),
            _ => None,
        }
    }
}

/// What moved the damper, as `tests.yaml` says it (`kind:`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TestKind {
    /// A sinusoid: `frequency_hz` and `amplitude_m` are then required.
    Sine,
    /// Any other displacement history.
    Record,
}

/// Whether a drive column is the drive's command or its measured output (`drive:`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DriveRole {
    /// The command: the drive's dynamics (coil, hydraulics) run from it.
    Commanded,
    /// The measured output: imposed on the damper as it is.
    Measured,
}

/// The facts `tests.yaml` may state about a test (or, under `defaults:`, about every test);
/// all optional. A test's own facts override the defaults key by key, except that the
/// drive-level facts (`current_a`, `pressure_pa`, `tension_n`) override as one group.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestFacts {
    /// Constant coil current [A] (MRD): replaces a missing drive column, or overrides one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current_a: Option<f64>,
    /// Constant actuator pressure [Pa] (FD), as `current_a`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure_pa: Option<f64>,
    /// Constant band tension [N] (band-tension FD), as `current_a`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tension_n: Option<f64>,
    /// Whether a `current_*`/`pressure_*` column is the command (default: measured).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drive: Option<DriveRole>,
    /// Sinusoid or record (default: a sinusoid if `frequency_hz` and `amplitude_m` are
    /// given, else a record).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<TestKind>,
    /// The sinusoid's nominal frequency [Hz].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency_hz: Option<f64>,
    /// The sinusoid's nominal amplitude [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplitude_m: Option<f64>,
    /// The side of a held-out protocol the test is declared for (rules: `set=`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub set: Option<DeclaredSet>,
    /// The force column's smoothing by the acquisition, a moving average over this many
    /// samples (default 1: none); see [`Test::force_smoothing_samples`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_smoothing_samples: Option<usize>,
    /// The data set label (default [`DEFAULT_DATASET`]); rules: `dataset=`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dataset: Option<String>,
}

impl TestFacts {
    /// Whether no fact is stated.
    pub fn is_empty(&self) -> bool {
        *self == TestFacts::default()
    }

    /// These facts over `defaults`.
    pub fn over(&self, defaults: &TestFacts) -> TestFacts {
        let own_drive =
            self.current_a.is_some() || self.pressure_pa.is_some() || self.tension_n.is_some();
        let drive_source = if own_drive { self } else { defaults };
        TestFacts {
            current_a: drive_source.current_a,
            pressure_pa: drive_source.pressure_pa,
            tension_n: drive_source.tension_n,
            drive: self.drive.or(defaults.drive),
            kind: self.kind.or(defaults.kind),
            frequency_hz: self.frequency_hz.or(defaults.frequency_hz),
            amplitude_m: self.amplitude_m.or(defaults.amplitude_m),
            set: self.set.or(defaults.set),
            force_smoothing_samples: self
                .force_smoothing_samples
                .or(defaults.force_smoothing_samples),
            dataset: self.dataset.clone().or_else(|| defaults.dataset.clone()),
        }
    }
}

/// The contents of `tests.yaml`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FactsFile {
    /// Facts of every test, unless a test says otherwise.
    #[serde(default, skip_serializing_if = "TestFacts::is_empty")]
    pub defaults: TestFacts,
    /// Facts per test name (the file stem).
    #[serde(default)]
    pub tests: BTreeMap<String, TestFacts>,
}

/// A generic data set as loaded: the tests and what the loader ignored or overrode.
#[derive(Debug, Clone)]
pub struct GenericSet {
    /// The tests, in file name order.
    pub tests: Vec<Test>,
    /// Ignored columns and overridden drive columns, one line each, naming the file.
    pub notes: Vec<String>,
}

/// The data set label of `test`, without the declared set (what `dataset=` rules match).
pub fn dataset_label(test: &Test) -> &str {
    test.dataset
        .split_once(SET_SEPARATOR)
        .map_or(test.dataset.as_str(), |(label, _)| label)
}

/// The side `tests.yaml` declared `test` for, if any (what `set=` rules match).
pub fn declared_set(test: &Test) -> Option<DeclaredSet> {
    test.dataset
        .split_once(SET_SEPARATOR)
        .and_then(|(_, set)| DeclaredSet::parse(set))
}

/// The [`Test::dataset`] value for `label` and `set`.
pub fn dataset_with_set(label: &str, set: Option<DeclaredSet>) -> String {
    match set {
        Some(s) => format!("{label}{SET_SEPARATOR}{}", s.as_str()),
        None => label.to_string(),
    }
}

/// The physical quantity of a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Quantity {
    Time,
    Displacement,
    Velocity,
    Force,
    Current,
    CurrentCommand,
    Pressure,
    PressureCommand,
    Tension,
}

/// A quantity's column prefix and its units with their factors to SI.
struct QuantityColumns {
    quantity: Quantity,
    prefix: &'static str,
    units: &'static [(&'static str, f64)],
}

const CURRENT_UNITS: &[(&str, f64)] = &[("a", 1.0), ("ma", A_PER_MA)];
const PRESSURE_UNITS: &[(&str, f64)] = &[("pa", 1.0), ("bar", PA_PER_BAR)];

const COLUMNS: [QuantityColumns; 9] = [
    QuantityColumns {
        quantity: Quantity::Time,
        prefix: "time",
        units: &[("s", 1.0)],
    },
    QuantityColumns {
        quantity: Quantity::Displacement,
        prefix: "displacement",
        units: &[
            ("m", 1.0),
            ("mm", M_PER_MM),
            ("cm", M_PER_CM),
            ("in", M_PER_IN),
        ],
    },
    QuantityColumns {
        quantity: Quantity::Velocity,
        prefix: "velocity",
        units: &[
            ("m_s", 1.0),
            ("cm_s", M_PER_CM),
            ("mm_s", M_PER_MM),
            ("in_s", M_PER_IN),
        ],
    },
    QuantityColumns {
        quantity: Quantity::Force,
        prefix: "force",
        units: &[
            ("n", 1.0),
            ("kn", N_PER_KN),
            ("lbf", N_PER_LBF),
            ("kip", N_PER_KIP),
        ],
    },
    QuantityColumns {
        quantity: Quantity::Current,
        prefix: "current",
        units: CURRENT_UNITS,
    },
    QuantityColumns {
        quantity: Quantity::CurrentCommand,
        prefix: "current_command",
        units: CURRENT_UNITS,
    },
    QuantityColumns {
        quantity: Quantity::Pressure,
        prefix: "pressure",
        units: PRESSURE_UNITS,
    },
    QuantityColumns {
        quantity: Quantity::PressureCommand,
        prefix: "pressure_command",
        units: PRESSURE_UNITS,
    },
    QuantityColumns {
        quantity: Quantity::Tension,
        prefix: "tension",
        units: &[("n", 1.0), ("lbf", N_PER_LBF)],
    },
];

/// Every column name of `quantity`, for error messages.
fn names_of(quantity: Quantity) -> Vec<String> {
    COLUMNS
        .iter()
        .filter(|c| c.quantity == quantity)
        .flat_map(|c| {
            c.units
                .iter()
                .map(move |(u, _)| format!("{}_{u}", c.prefix))
        })
        .collect()
}

/// The quantity and factor to SI of a column name (already trimmed and lower-cased).
fn parse_column(name: &str) -> Option<(Quantity, f64)> {
    COLUMNS.iter().find_map(|c| {
        let unit = name.strip_prefix(c.prefix)?.strip_prefix('_')?;
        c.units
            .iter()
            .find(|(u, _)| *u == unit)
            .map(|(_, factor)| (c.quantity, *factor))
    })
}

/// One recognised column: where it is and its factor to SI.
#[derive(Debug, Clone, Copy)]
struct Column {
    index: usize,
    factor: f64,
}

/// The drive quantities of `family`, in the order they are preferred.
fn drive_quantities(family: Family) -> &'static [Quantity] {
    match family {
        Family::Mrd => &[Quantity::Current, Quantity::CurrentCommand],
        Family::Fd => &[
            Quantity::Pressure,
            Quantity::PressureCommand,
            Quantity::Tension,
        ],
    }
}

/// A parsed header row.
#[derive(Debug)]
struct Header {
    /// The 1-based line it is on.
    line: usize,
    /// Number of fields every row must have.
    width: usize,
    /// The names as written (trimmed).
    names: Vec<String>,
    /// The recognised columns by quantity.
    columns: Vec<(Quantity, Column)>,
    /// Names of the columns that are not read.
    ignored: Vec<String>,
}

impl Header {
    fn parse(path: &Path, line: usize, text: &str, family: Family) -> Result<Header> {
        // A spreadsheet's UTF-8 export may begin with a byte-order mark.
        let text = text.trim_start_matches('\u{feff}');
        let names: Vec<String> = text.split(',').map(|n| n.trim().to_string()).collect();
        let mut columns: Vec<(Quantity, Column)> = Vec::new();
        let mut ignored = Vec::new();
        for (index, name) in names.iter().enumerate() {
            let lower = name.to_ascii_lowercase();
            let parsed = parse_column(&lower).filter(|(q, _)| {
                !matches!(
                    q,
                    Quantity::Current
                        | Quantity::CurrentCommand
                        | Quantity::Pressure
                        | Quantity::PressureCommand
                        | Quantity::Tension
                ) || drive_quantities(family).contains(q)
            });
            match parsed {
                Some((quantity, factor)) => {
                    if let Some((_, first)) = columns.iter().find(|(q, _)| *q == quantity) {
                        return Err(IdentError::Malformed {
                            file: path.to_path_buf(),
                            line,
                            message: format!(
                                "columns `{}` and `{name}` both hold the same quantity; keep one",
                                names[first.index]
                            ),
                        });
                    }
                    columns.push((quantity, Column { index, factor }));
                }
                None => ignored.push(name.clone()),
            }
        }
        let header = Header {
            line,
            width: names.len(),
            names,
            columns,
            ignored,
        };
        for (quantity, what) in [
            (Quantity::Time, "time"),
            (Quantity::Displacement, "displacement"),
            (Quantity::Force, "force"),
        ] {
            if header.column(quantity).is_none() {
                return Err(header.missing(path, what, names_of(quantity)));
            }
        }
        if header.column(Quantity::Tension).is_some()
            && (header.column(Quantity::Pressure).is_some()
                || header.column(Quantity::PressureCommand).is_some())
        {
            return Err(IdentError::Malformed {
                file: path.to_path_buf(),
                line,
                message: "both a tension and a pressure column: the friction damper's drive must be one of them".into(),
            });
        }
        Ok(header)
    }

    fn column(&self, quantity: Quantity) -> Option<Column> {
        self.columns
            .iter()
            .find(|(q, _)| *q == quantity)
            .map(|(_, c)| *c)
    }

    fn missing(&self, path: &Path, what: &str, expected: Vec<String>) -> IdentError {
        IdentError::MissingColumn {
            file: path.to_path_buf(),
            line: self.line,
            what: what.into(),
            expected,
            found: self.names.clone(),
        }
    }
}

/// Whether `line` carries nothing the format reads.
fn skipped(line: &str) -> bool {
    // A spreadsheet's UTF-8 export may begin the file with a byte-order mark.
    let t = line.trim_start_matches('\u{feff}').trim();
    t.is_empty() || t.starts_with('#')
}

/// The values of one CSV file in SI, by quantity.
struct Table {
    header: Header,
    /// One vector per recognised column, in [`Header::columns`] order.
    values: Vec<Vec<f64>>,
}

impl Table {
    fn get(&self, quantity: Quantity) -> Option<&[f64]> {
        self.header
            .columns
            .iter()
            .position(|(q, _)| *q == quantity)
            .map(|k| self.values[k].as_slice())
    }
}

fn malformed(path: &Path, line: usize, message: impl Into<String>) -> IdentError {
    IdentError::Malformed {
        file: path.to_path_buf(),
        line,
        message: message.into(),
    }
}

fn read_table(path: &Path, family: Family) -> Result<Table> {
    let lines = data::read_lines(path)?;
    let mut rows = lines
        .iter()
        .enumerate()
        .map(|(k, l)| (k + 1, l))
        .filter(|(_, l)| !skipped(l));
    let (header_line, header_text) = rows
        .next()
        .ok_or_else(|| malformed(path, lines.len().max(1), "empty file: no header row"))?;
    let header = Header::parse(path, header_line, header_text, family)?;
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); header.columns.len()];
    let time_at = header
        .columns
        .iter()
        .position(|(q, _)| *q == Quantity::Time)
        .ok_or_else(|| header.missing(path, "time", names_of(Quantity::Time)))?;
    let mut last_line = header_line;
    let mut previous_time: Option<(f64, usize)> = None;
    for (no, line) in rows {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != header.width {
            return Err(malformed(
                path,
                no,
                format!(
                    "expected {} comma-separated fields (as in the header), found {}",
                    header.width,
                    fields.len()
                ),
            ));
        }
        for (k, (_, column)) in header.columns.iter().enumerate() {
            let text = fields[column.index].trim();
            let name = &header.names[column.index];
            let value: f64 = text.parse().map_err(|_| {
                malformed(
                    path,
                    no,
                    format!("column `{name}`: `{text}` is not a number"),
                )
            })?;
            if !value.is_finite() {
                return Err(malformed(
                    path,
                    no,
                    format!("column `{name}`: `{text}` is not a finite number"),
                ));
            }
            values[k].push(value * column.factor);
        }
        let t = values[time_at][values[time_at].len() - 1];
        if let Some((before, before_line)) = previous_time
            && t <= before
        {
            return Err(malformed(
                path,
                no,
                format!(
                    "time {t} s does not increase (the sample before, at line {before_line}, is at {before} s)"
                ),
            ));
        }
        previous_time = Some((t, no));
        last_line = no;
    }
    let samples = values[time_at].len();
    if samples < MIN_SAMPLES {
        return Err(IdentError::Truncated {
            file: path.to_path_buf(),
            line: last_line,
            message: format!("only {samples} samples; at least {MIN_SAMPLES} are needed"),
        });
    }
    Ok(Table { header, values })
}

/// The file stem of a generic test file, or None for a file that is not one.
fn test_stem(path: &Path) -> Option<String> {
    let name = path.file_name()?.to_str()?;
    name.strip_suffix(".csv.gz")
        .or_else(|| name.strip_suffix(".csv"))
        .filter(|stem| !stem.is_empty())
        .map(str::to_string)
}

/// The generic test files of `dir`, sorted by name (so that test order, and with it the
/// fit, is the same everywhere).
fn test_files(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let io = |source| IdentError::Io {
        file: dir.to_path_buf(),
        source,
    };
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        if path.is_file()
            && let Some(stem) = test_stem(&path)
        {
            out.push((stem, path));
        }
    }
    out.sort_by(|a, b| a.1.cmp(&b.1));
    Ok(out)
}

/// Reads `tests.yaml` (an empty or comment-only file states no facts).
pub fn read_facts(path: &Path) -> Result<FactsFile> {
    let text = std::fs::read_to_string(path).map_err(|source| IdentError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    if text.lines().all(skipped) {
        return Ok(FactsFile::default());
    }
    serde_norway::from_str(&text).map_err(|e| IdentError::BadDescription {
        file: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// The constant value of `values`, if they all lie within [`CONSTANT_DRIVE_TOLERANCE`] of
/// the largest magnitude of each other.
fn constant_value(values: &[f64]) -> Option<f64> {
    let first = *values.first()?;
    let (lo, hi, scale) = values
        .iter()
        .fold((first, first, 0.0_f64), |(lo, hi, s), &v| {
            (lo.min(v), hi.max(v), s.max(v.abs()))
        });
    (hi - lo <= CONSTANT_DRIVE_TOLERANCE * scale).then_some(first)
}

/// A test's drive and drive trace, from its facts and its drive column.
struct DriveSetting {
    drive: Drive,
    trace: Option<DriveTrace>,
    note: Option<String>,
}

fn resolve_drive(
    path: &Path,
    facts_file: &Path,
    name: &str,
    family: Family,
    facts: &TestFacts,
    table: &Table,
) -> Result<DriveSetting> {
    let bad = |message: String| IdentError::BadDescription {
        file: facts_file.to_path_buf(),
        message: format!("test `{name}`: {message}"),
    };
    let stated: Vec<(&str, f64)> = [
        ("current_a", facts.current_a),
        ("pressure_pa", facts.pressure_pa),
        ("tension_n", facts.tension_n),
    ]
    .into_iter()
    .filter_map(|(k, v)| v.map(|v| (k, v)))
    .collect();
    let family_keys: &[&str] = match family {
        Family::Mrd => &["current_a"],
        Family::Fd => &["pressure_pa", "tension_n"],
    };
    if let Some((key, _)) = stated.iter().find(|(k, _)| !family_keys.contains(k)) {
        return Err(bad(format!(
            "`{key}` is not a drive of the {} (expected {})",
            family_name(family),
            family_keys.join(" or ")
        )));
    }
    if stated.len() > 1 {
        return Err(bad(
            "both `pressure_pa` and `tension_n`: state one drive".into()
        ));
    }
    // Which drive column, if the file has several of this family's (command and measured).
    let present: Vec<Quantity> = drive_quantities(family)
        .iter()
        .copied()
        .filter(|q| table.header.column(*q).is_some())
        .collect();
    let is_command =
        |q: Quantity| matches!(q, Quantity::CurrentCommand | Quantity::PressureCommand);
    let chosen = match facts.drive {
        Some(DriveRole::Commanded) => present
            .iter()
            .copied()
            .find(|q| is_command(*q))
            .or(present.first().copied()),
        _ => present
            .iter()
            .copied()
            .find(|q| !is_command(*q))
            .or(present.first().copied()),
    };
    let column_name = |q: Quantity| {
        table
            .header
            .column(q)
            .map(|c| table.header.names[c.index].clone())
            .unwrap_or_default()
    };
    let unused_note = |chosen: Option<Quantity>| {
        let unused: Vec<String> = present
            .iter()
            .filter(|q| Some(**q) != chosen)
            .map(|q| column_name(*q))
            .collect();
        (!unused.is_empty()).then(|| {
            format!(
                "{}: drive column(s) {} not used",
                path.display(),
                unused.join(", ")
            )
        })
    };
    if let Some(&(key, value)) = stated.first() {
        if !value.is_finite() {
            return Err(bad(format!("`{key}: {value}` is not a finite number")));
        }
        let drive = match family {
            Family::Mrd => Drive::CurrentA(value),
            Family::Fd => Drive::TensionN(value),
        };
        return Ok(DriveSetting {
            drive,
            trace: None,
            note: unused_note(None).map(|n| format!("{n}: `{key}` in {FACTS_FILE} overrides")),
        });
    }
    let Some(quantity) = chosen else {
        let (what, mut expected, fact) = match family {
            Family::Mrd => (
                "drive (coil current)",
                names_of(Quantity::Current),
                "`current_a` in tests.yaml",
            ),
            Family::Fd => (
                "drive (actuator pressure or band tension)",
                names_of(Quantity::Pressure),
                "`pressure_pa` or `tension_n` in tests.yaml",
            ),
        };
        for q in drive_quantities(family).iter().skip(1) {
            expected.extend(names_of(*q));
        }
        expected.push(fact.to_string());
        return Err(table.header.missing(path, what, expected));
    };
    let commanded = match (is_command(quantity), facts.drive) {
        (true, Some(DriveRole::Measured)) => {
            return Err(bad(format!(
                "`drive: measured`, but the drive column `{}` is a command",
                column_name(quantity)
            )));
        }
        (true, _) => true,
        (false, Some(DriveRole::Commanded)) if quantity == Quantity::Tension => {
            return Err(bad(format!(
                "`drive: commanded`, but no actuator model runs from a band tension (`{}`): it is imposed as measured",
                column_name(quantity)
            )));
        }
        (false, role) => role == Some(DriveRole::Commanded),
    };
    let values = table.get(quantity).unwrap_or_default().to_vec();
    let note = unused_note(Some(quantity));
    if let Some(level) = constant_value(&values) {
        // Constant over the test: settled before the first sample, imposed as it is.
        let drive = match family {
            Family::Mrd => Drive::CurrentA(level),
            Family::Fd => Drive::TensionN(level),
        };
        return Ok(DriveSetting {
            drive,
            trace: None,
            note,
        });
    }
    let peak = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (drive, trace_quantity) = match family {
        Family::Mrd => (Drive::CurrentA(peak), DriveQuantity::Current),
        Family::Fd => (Drive::TensionN(peak), DriveQuantity::Pressure),
    };
    Ok(DriveSetting {
        drive,
        trace: Some(DriveTrace {
            quantity: trace_quantity,
            values,
            commanded,
        }),
        note,
    })
}

fn family_name(family: Family) -> &'static str {
    match family {
        Family::Mrd => "MR damper",
        Family::Fd => "friction damper",
    }
}

fn excitation_of(facts: &TestFacts, bad: &dyn Fn(String) -> IdentError) -> Result<Excitation> {
    let positive = |key: &str, v: Option<f64>| -> Result<Option<f64>> {
        match v {
            Some(x) if !(x.is_finite() && x > 0.0) => {
                Err(bad(format!("`{key}: {x}` must be a positive number")))
            }
            other => Ok(other),
        }
    };
    let frequency = positive("frequency_hz", facts.frequency_hz)?;
    let amplitude = positive("amplitude_m", facts.amplitude_m)?;
    match (facts.kind, frequency, amplitude) {
        (Some(TestKind::Record), None, None) | (None, None, None) => Ok(Excitation::Record),
        (Some(TestKind::Record), _, _) => Err(bad(
            "`kind: record` with `frequency_hz` or `amplitude_m`: a record has neither".into(),
        )),
        (Some(TestKind::Sine) | None, Some(frequency_hz), Some(amplitude_m)) => {
            Ok(Excitation::Sinusoid {
                amplitude_m,
                frequency_hz,
            })
        }
        (_, f, _) => Err(bad(format!(
            "a sinusoid needs both `frequency_hz` and `amplitude_m`; `{}` is missing",
            if f.is_none() {
                "frequency_hz"
            } else {
                "amplitude_m"
            }
        ))),
    }
}

/// Loads the generic data set in `dir` as tests of `family`, with the loader's notes.
pub fn read_generic(dir: &Path, family: Family) -> Result<GenericSet> {
    let files = test_files(dir)?;
    let facts_path = dir.join(FACTS_FILE);
    let facts_file = if facts_path.exists() {
        read_facts(&facts_path)?
    } else {
        FactsFile::default()
    };
    let bad_description = |message: String| IdentError::BadDescription {
        file: facts_path.clone(),
        message,
    };
    // `a.csv` and `a.csv.gz` would both be test `a` (and need not sort side by side).
    let mut first_file: BTreeMap<&str, &Path> = BTreeMap::new();
    for (stem, path) in &files {
        if let Some(other) = first_file.insert(stem, path) {
            return Err(IdentError::Malformed {
                file: path.clone(),
                line: 1,
                message: format!(
                    "test `{stem}` is also in {}: one file per test",
                    other.display()
                ),
            });
        }
    }
    if let Some(name) = facts_file
        .tests
        .keys()
        .find(|n| !files.iter().any(|(stem, _)| stem == *n))
    {
        return Err(bad_description(format!(
            "test `{name}` has no {name}.csv or {name}.csv.gz in {}",
            dir.display()
        )));
    }
    if files.is_empty() {
        return Err(IdentError::Io {
            file: dir.to_path_buf(),
            source: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "no *.csv or *.csv.gz test file",
            ),
        });
    }
    let mut tests = Vec::with_capacity(files.len());
    let mut notes = Vec::new();
    for (name, path) in files {
        let facts = facts_file
            .tests
            .get(&name)
            .cloned()
            .unwrap_or_default()
            .over(&facts_file.defaults);
        let bad = |message: String| bad_description(format!("test `{name}`: {message}"));
        let table = read_table(&path, family)?;
        if !table.header.ignored.is_empty() {
            notes.push(format!(
                "{}: columns not read: {}",
                path.display(),
                table.header.ignored.join(", ")
            ));
        }
        let setting = resolve_drive(&path, &facts_path, &name, family, &facts, &table)?;
        notes.extend(setting.note);
        let excitation = excitation_of(&facts, &bad)?;
        let smoothing = facts.force_smoothing_samples.unwrap_or(1);
        if smoothing == 0 {
            return Err(bad(
                "`force_smoothing_samples: 0`: 1 means no smoothing".into()
            ));
        }
        let label = facts.dataset.as_deref().unwrap_or(DEFAULT_DATASET);
        if label.is_empty() || label.contains(SET_SEPARATOR) {
            return Err(bad(format!(
                "`dataset: {label}` must be non-empty and hold no `{SET_SEPARATOR}` (it separates the declared set)"
            )));
        }
        let time_s = table.get(Quantity::Time).unwrap_or_default().to_vec();
        let displacement_m = table
            .get(Quantity::Displacement)
            .unwrap_or_default()
            .to_vec();
        let (velocity_m_s, velocity_source) = match table.get(Quantity::Velocity) {
            Some(v) => (v.to_vec(), VelocitySource::Column),
            None => (
                data::central_difference(&time_s, &displacement_m),
                VelocitySource::FromDisplacement,
            ),
        };
        let force_n = table.get(Quantity::Force).unwrap_or_default().to_vec();
        tests.push(Test {
            name,
            file: path,
            family,
            dataset: dataset_with_set(label, facts.set),
            excitation,
            drive: setting.drive,
            time_s,
            displacement_m,
            velocity_m_s,
            force_n,
            velocity_source,
            force_smoothing_samples: smoothing,
            drive_trace: setting.trace,
        });
    }
    Ok(GenericSet { tests, notes })
}

/// Loads the generic data set in `dir` (see the module documentation) as tests of
/// `family`, in file name order.
pub fn load_generic(dir: &Path, family: Family) -> Result<Vec<Test>> {
    Ok(read_generic(dir, family)?.tests)
}

/// The first row of `path` the format reads (its header), decompressing only as far as
/// needed; None for a file without one.
fn first_row(path: &Path) -> Result<Option<String>> {
    let io = |source| IdentError::Io {
        file: path.to_path_buf(),
        source,
    };
    let mut raw = BufReader::new(std::fs::File::open(path).map_err(io)?);
    let gzip = raw.fill_buf().map_err(io)?.starts_with(&[0x1f, 0x8b]);
    let reader: Box<dyn BufRead> = if gzip {
        Box::new(BufReader::new(flate2::bufread::GzDecoder::new(raw)))
    } else {
        Box::new(raw)
    };
    for line in reader.lines() {
        // A file that is not text, or a cut stream, is not a generic test file; the loader
        // that takes the directory reports it.
        let Ok(line) = line else {
            return Ok(None);
        };
        if !skipped(&line) {
            return Ok(Some(line));
        }
    }
    Ok(None)
}

/// Whether `dir` holds a generic data set: a `tests.yaml`, or a `*.csv`/`*.csv.gz` file
/// whose header has the `time_s` column (the published sets' files do not).
pub fn is_generic_dir(dir: &Path) -> Result<bool> {
    if dir.join(FACTS_FILE).is_file() {
        return Ok(true);
    }
    let Ok(files) = test_files(dir) else {
        // Not a readable directory: the published loaders say what is missing.
        return Ok(false);
    };
    for (_, path) in files {
        if let Some(header) = first_row(&path)? {
            let time = header
                .trim_start_matches('\u{feff}')
                .split(',')
                .any(|n| n.trim().eq_ignore_ascii_case("time_s"));
            if time {
                return Ok(true);
            }
        }
    }
    Ok(false)
}

/// Loads the tests of `family` in `dir`: the generic format when `dir` holds one
/// ([`is_generic_dir`]), otherwise the published sets' own formats
/// ([`data::load_family`]).
pub fn load_any(family: Family, dir: &Path) -> Result<Vec<Test>> {
    if is_generic_dir(dir)? {
        load_generic(dir, family)
    } else {
        data::load_family(family, dir)
    }
}

/// The drive column a test is written with, and its value at each sample.
fn drive_column(test: &Test) -> Result<(&'static str, Vec<f64>)> {
    let n = test.len();
    if let Some(trace) = &test.drive_trace {
        let name = match (test.family, trace.quantity, trace.commanded) {
            (Family::Mrd, DriveQuantity::Current, false) => "current_a",
            (Family::Mrd, DriveQuantity::Current, true) => "current_command_a",
            (Family::Fd, DriveQuantity::Pressure, false) => "pressure_pa",
            (Family::Fd, DriveQuantity::Pressure, true) => "pressure_command_pa",
            (family, quantity, _) => {
                return Err(IdentError::Fit(format!(
                    "test {}: a {quantity:?} trace cannot drive the {}",
                    test.name,
                    family_name(family)
                )));
            }
        };
        if trace.values.len() != n {
            return Err(IdentError::Fit(format!(
                "test {}: its drive trace holds {} values for {n} samples",
                test.name,
                trace.values.len()
            )));
        }
        return Ok((name, trace.values.clone()));
    }
    match (test.family, &test.drive) {
        (Family::Mrd, Drive::CurrentA(i)) => Ok(("current_a", vec![*i; n])),
        (Family::Fd, Drive::TensionN(t)) => Ok(("tension_n", vec![*t; n])),
        (_, drive) => Err(IdentError::Fit(format!(
            "test {}: no drive the generic format can write ({drive:?})",
            test.name
        ))),
    }
}

/// Whether `name` can be a file stem that loads back as the same name.
fn valid_test_name(name: &str) -> bool {
    !name.is_empty()
        && name != "."
        && name != ".."
        && !name.starts_with('#')
        && name.trim() == name
        && !name
            .chars()
            .any(|c| c == '/' || c == '\\' || c.is_control())
}

/// Writes `tests` (one family, each [usable](Test::usable)) to `dir` in the generic format:
/// one CSV per test (`.csv.gz` when `gzip`) with the columns `time_s, displacement_m,
/// velocity_m_s, force_n` and the drive (`current_a` or `tension_n`; a drive trace as
/// `current_a`, `current_command_a`, `pressure_pa` or `pressure_command_pa`), and a
/// `tests.yaml` with each test's kind, frequency, amplitude, force smoothing, data set
/// label and declared set. Values are written in Rust's shortest round-trip form, so that
/// the set loads back bit for bit. `dir` may not exist or must be empty. Returns the files
/// written.
pub fn write_generic(dir: &Path, tests: &[&Test], gzip: bool) -> Result<Vec<PathBuf>> {
    let io = |file: &Path| {
        let file = file.to_path_buf();
        move |source| IdentError::Io { file, source }
    };
    if dir.exists() {
        let mut entries = std::fs::read_dir(dir).map_err(io(dir))?;
        if entries.next().is_some() {
            return Err(IdentError::OutputNotEmpty {
                dir: dir.to_path_buf(),
            });
        }
    }
    let Some(family) = tests.first().map(|t| t.family) else {
        return Err(IdentError::Fit("no test to write".into()));
    };
    // Check everything before the first byte is written, so that a refusal leaves nothing.
    let mut names: Vec<&str> = Vec::with_capacity(tests.len());
    for t in tests {
        if t.family != family {
            return Err(IdentError::Fit(format!(
                "test {} is of the {}, the others of the {}: a generic data set holds one damper",
                t.name,
                family_name(t.family),
                family_name(family)
            )));
        }
        if !t.usable() {
            return Err(IdentError::Fit(format!(
                "test {} cannot drive a model ({}): not written",
                t.name,
                t.conditions()
            )));
        }
        if !valid_test_name(&t.name) {
            return Err(IdentError::Fit(format!(
                "test name `{}` cannot be a file name",
                t.name
            )));
        }
        if names.contains(&t.name.as_str()) {
            return Err(IdentError::Fit(format!("two tests are named {}", t.name)));
        }
        names.push(&t.name);
        let n = t.len();
        if [&t.displacement_m, &t.velocity_m_s, &t.force_n]
            .iter()
            .any(|column| column.len() != n)
        {
            return Err(IdentError::Fit(format!(
                "test {}: its columns differ in length",
                t.name
            )));
        }
        drive_column(t)?;
    }
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let mut written = Vec::with_capacity(tests.len() + 1);
    let mut facts = FactsFile::default();
    for t in tests {
        let (drive_name, drive) = drive_column(t)?;
        let path = dir.join(format!("{}.csv{}", t.name, if gzip { ".gz" } else { "" }));
        let file = std::fs::File::create(&path).map_err(io(&path))?;
        let mut out: Box<dyn Write> = if gzip {
            Box::new(flate2::write::GzEncoder::new(
                BufWriter::new(file),
                flate2::Compression::default(),
            ))
        } else {
            Box::new(BufWriter::new(file))
        };
        let mut text = String::new();
        text.push_str(&format!(
            "# {}: {}; from {} (data set {}); velocity: {}\n",
            t.name,
            t.conditions(),
            t.file.display(),
            t.dataset,
            t.velocity_source.describe()
        ));
        text.push_str(&format!(
            "time_s,displacement_m,velocity_m_s,force_n,{drive_name}\n"
        ));
        out.write_all(text.as_bytes()).map_err(io(&path))?;
        let rows = t
            .time_s
            .iter()
            .zip(&t.displacement_m)
            .zip(&t.velocity_m_s)
            .zip(&t.force_n)
            .zip(&drive);
        for ((((time, x), v), f), d) in rows {
            // `{}` is the shortest text that parses back to the same f64.
            writeln!(out, "{time},{x},{v},{f},{d}").map_err(io(&path))?;
        }
        out.flush().map_err(io(&path))?;
        drop(out);
        written.push(path);
        let (kind, frequency_hz, amplitude_m) = match t.excitation {
            Excitation::Sinusoid {
                amplitude_m,
                frequency_hz,
            } => (TestKind::Sine, Some(frequency_hz), Some(amplitude_m)),
            Excitation::Record => (TestKind::Record, None, None),
        };
        facts.tests.insert(
            t.name.clone(),
            TestFacts {
                kind: Some(kind),
                frequency_hz,
                amplitude_m,
                force_smoothing_samples: Some(t.force_smoothing_samples),
                dataset: Some(dataset_label(t).to_string()),
                set: declared_set(t),
                ..TestFacts::default()
            },
        );
    }
    let facts_path = dir.join(FACTS_FILE);
    let yaml = serde_norway::to_string(&facts).map_err(|e| IdentError::BadDescription {
        file: facts_path.clone(),
        message: e.to_string(),
    })?;
    let text = format!("# The facts of the tests beside this file (docs/bench-format.md).\n{yaml}");
    std::fs::write(&facts_path, text).map_err(io(&facts_path))?;
    written.push(facts_path);
    Ok(written)
}
