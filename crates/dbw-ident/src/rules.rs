//! Which tests train and which validate.
//!
//! A rule is either a preset's name or a filter. A filter is one or more alternatives
//! separated by `;`; an alternative is clauses separated by `,`, all of which must hold;
//! a clause is `key=value|value|...` with the keys
//! `current_a`, `tension_lb`, `frequency_hz`, `amplitude_mm`, `amplitude_in`,
//! `kind` (`sine` or `record`), `dataset` (`utfsm-sinusoidal`, `utfsm-earthquake`,
//! `arts-2`, `arts-3`, a generic set's label, ...), `name` (exact test names), `set`
//! (`train` or `validate`: the side a generic data set's `tests.yaml` declares), or
//! `name~text` (the name contains the text). Numbers match to 1e-6 relative.
//! `--validate rest` takes every usable test not in training.
//!
//! The declared set travels in the test's data set label (`<label>/<set>`, see
//! [`crate::generic`]): `set=` reads it with [`generic::declared_set`] and `dataset=`
//! matches the label without it ([`generic::dataset_label`]), so that a generic set split
//! by its own declaration is `--train set=train --validate set=validate`. A test without a
//! declared set matches no `set=` clause.
//!
//! Only tests a model can be driven from are ever selected; a split that puts a test on
//! both sides, or leaves a side empty, is an error.

use crate::data::{Drive, Excitation, Family, M_PER_IN, M_PER_MM, N_PER_LBF, Test};
use crate::error::{IdentError, Result};
use crate::generic::{self, DeclaredSet};

/// A named held-out protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Preset {
    /// Name, as given to `--train`.
    pub name: &'static str,
    /// Which damper.
    pub family: Family,
    /// The training filter.
    pub train: &'static str,
    /// The validation filter.
    pub validate: &'static str,
    /// What it tests.
    pub about: &'static str,
}

/// The presets; the first of each family is its default.
pub const PRESETS: [Preset; 5] = [
    Preset {
        name: "current",
        family: Family::Mrd,
        train: "kind=sine,current_a=0|0.5|1",
        validate: "kind=sine,current_a=0.25|0.75",
        about: "interpolation in current: train at 0, 0.5, 1 A, validate at 0.25 and 0.75 A (all six stroke/frequency pairs)",
    },
    Preset {
        name: "stroke",
        family: Family::Mrd,
        train: "kind=sine,amplitude_mm=2|5|10",
        validate: "kind=sine,amplitude_mm=25",
        about: "extrapolation in stroke: train on the three shortest strokes (2 mm 5 Hz, 5 mm 3 Hz, 10 mm 1 Hz), validate on the 25 mm tests, all currents",
    },
    Preset {
        name: "earthquake",
        family: Family::Mrd,
        train: "kind=sine,current_a=0|0.5|1",
        validate: "kind=record,dataset=utfsm-earthquake",
        about: "another input class: train on the sinusoids at 0, 0.5, 1 A, validate on the earthquake record at 0.2 to 1 A",
    },
    Preset {
        name: "frequency",
        family: Family::Fd,
        train: "kind=sine,tension_lb=30,frequency_hz=0.5|1",
        validate: "kind=sine,tension_lb=30,frequency_hz=0.25|2;kind=record,dataset=arts-2",
        about: "train on the 30 lb characterisation tests at 0.5 and 1 Hz, validate on 0.25 and 2 Hz and on the Kocaeli earthquake record (36 lb)",
    },
    Preset {
        name: "tension",
        family: Family::Fd,
        train: "kind=sine,tension_lb=30,frequency_hz=0.5|1;kind=sine,tension_lb=0|36,frequency_hz=1",
        validate: "kind=sine,tension_lb=30,frequency_hz=0.25|2;kind=sine,tension_lb=36,frequency_hz=0.5;kind=record,dataset=arts-2",
        about: "as `frequency`, adding the 1 Hz tests at 0 and 36 lb to training so that gain and offset of alpha(T) are both identifiable; validate also on 0.5 Hz at 36 lb",
    },
];

/// The presets of a family, default first.
pub fn presets(family: Family) -> Vec<Preset> {
    PRESETS
        .iter()
        .copied()
        .filter(|p| p.family == family)
        .collect()
}

/// A preset by name.
pub fn preset(family: Family, name: &str) -> Option<Preset> {
    presets(family).into_iter().find(|p| p.name == name)
}

#[derive(Debug, Clone, PartialEq)]
enum Clause {
    Number(&'static str, Vec<f64>),
    Kind(Vec<bool>),
    Dataset(Vec<String>),
    /// Exact test names.
    Names(Vec<String>),
    /// The declared set of a generic data set's `tests.yaml`.
    Set(Vec<DeclaredSet>),
    /// A text the name contains.
    Name(String),
}

/// A parsed filter: alternatives of conjunctions of clauses.
#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    text: String,
    alternatives: Vec<Vec<Clause>>,
}

fn bad(rule: &str, message: impl Into<String>) -> IdentError {
    IdentError::BadRule {
        rule: rule.into(),
        message: message.into(),
    }
}

impl Filter {
    /// Parses a filter.
    pub fn parse(text: &str) -> Result<Filter> {
        let mut alternatives = Vec::new();
        for alt in text.split(';') {
            let mut clauses = Vec::new();
            for clause in alt.split(',').map(str::trim).filter(|c| !c.is_empty()) {
                // `~` only when it comes before any `=`, so that `name=a~b` names `a~b`.
                let contains = clause
                    .find('~')
                    .filter(|&t| clause.find('=').is_none_or(|e| t < e));
                if let Some(at) = contains {
                    let (key, value) = (&clause[..at], &clause[at + 1..]);
                    if key.trim() != "name" {
                        return Err(bad(text, format!("`~` only applies to name, not `{key}`")));
                    }
                    clauses.push(Clause::Name(value.trim().to_string()));
                    continue;
                }
                let (key, values) = clause
                    .split_once('=')
                    .ok_or_else(|| bad(text, format!("clause `{clause}`: expected key=value")))?;
                let values: Vec<&str> = values.split('|').map(str::trim).collect();
                let numbers = |key: &'static str| -> Result<Clause> {
                    let v = values
                        .iter()
                        .map(|s| {
                            s.parse::<f64>()
                                .map_err(|_| bad(text, format!("{key}: `{s}` is not a number")))
                        })
                        .collect::<Result<Vec<f64>>>()?;
                    Ok(Clause::Number(key, v))
                };
                clauses.push(match key.trim() {
                    "current_a" => numbers("current_a")?,
                    "tension_lb" => numbers("tension_lb")?,
                    "frequency_hz" => numbers("frequency_hz")?,
                    "amplitude_mm" => numbers("amplitude_mm")?,
                    "amplitude_in" => numbers("amplitude_in")?,
                    "kind" => Clause::Kind(
                        values
                            .iter()
                            .map(|v| match *v {
                                "sine" => Ok(true),
                                "record" => Ok(false),
                                other => Err(bad(
                                    text,
                                    format!("kind `{other}`: expected sine or record"),
                                )),
                            })
                            .collect::<Result<Vec<bool>>>()?,
                    ),
                    "dataset" => Clause::Dataset(values.iter().map(|s| s.to_string()).collect()),
                    "name" => {
                        if values.iter().any(|v| v.is_empty()) {
                            return Err(bad(text, "name: an empty test name"));
                        }
                        Clause::Names(values.iter().map(|s| s.to_string()).collect())
                    }
                    "set" => Clause::Set(
                        values
                            .iter()
                            .map(|v| {
                                DeclaredSet::parse(v).ok_or_else(|| {
                                    bad(text, format!("set `{v}`: expected train or validate"))
                                })
                            })
                            .collect::<Result<Vec<DeclaredSet>>>()?,
                    ),
                    other => {
                        return Err(bad(
                            text,
                            format!(
                                "unknown key `{other}`; expected current_a, tension_lb, frequency_hz, amplitude_mm, amplitude_in, kind, dataset, name, set or name~"
                            ),
                        ));
                    }
                });
            }
            if clauses.is_empty() {
                return Err(bad(
                    text,
                    "an empty alternative selects every test; say `kind=sine|record` for that",
                ));
            }
            alternatives.push(clauses);
        }
        Ok(Filter {
            text: text.into(),
            alternatives,
        })
    }

    /// The filter as written.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// Whether `test` passes.
    pub fn matches(&self, test: &Test) -> bool {
        self.alternatives
            .iter()
            .any(|clauses| clauses.iter().all(|c| clause_matches(c, test)))
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1e-9)
}

fn clause_matches(c: &Clause, t: &Test) -> bool {
    let sine = match t.excitation {
        Excitation::Sinusoid {
            amplitude_m,
            frequency_hz,
        } => Some((amplitude_m, frequency_hz)),
        Excitation::Record => None,
    };
    match c {
        Clause::Number(key, values) => {
            let value = match *key {
                "current_a" => match t.drive {
                    Drive::CurrentA(i) => Some(i),
                    _ => None,
                },
                "tension_lb" => match t.drive {
                    Drive::TensionN(n) => Some(n / N_PER_LBF),
                    _ => None,
                },
                "frequency_hz" => sine.map(|s| s.1),
                "amplitude_mm" => sine.map(|s| s.0 / M_PER_MM),
                "amplitude_in" => sine.map(|s| s.0 / M_PER_IN),
                _ => None,
            };
            value.is_some_and(|v| values.iter().any(|w| close(v, *w)))
        }
        Clause::Kind(kinds) => kinds.contains(&sine.is_some()),
        Clause::Dataset(sets) => {
            let label = generic::dataset_label(t);
            sets.iter().any(|s| s == label)
        }
        Clause::Names(names) => names.contains(&t.name),
        Clause::Set(sets) => generic::declared_set(t).is_some_and(|s| sets.contains(&s)),
        Clause::Name(text) => t.name.contains(text.as_str()),
    }
}

/// A training/validation split of a list of tests, by index.
#[derive(Debug, Clone, PartialEq)]
pub struct Split {
    /// A label: the preset's name, or the two filters.
    pub label: String,
    /// The training filter.
    pub train_rule: String,
    /// The validation filter.
    pub validate_rule: String,
    /// Indices of the training tests.
    pub train: Vec<usize>,
    /// Indices of the validation tests.
    pub validate: Vec<usize>,
}

/// Splits `tests` of `family` by `train` and `validate`, each a preset name, a filter or
/// (for `validate`) `rest`. With neither, the family's default preset; with a preset name
/// for `train` and no `validate`, that preset's validation side. Only tests for which
/// `usable` holds are selected.
pub fn split(
    tests: &[Test],
    family: Family,
    train: Option<&str>,
    validate: Option<&str>,
    usable: &dyn Fn(&Test) -> bool,
) -> Result<Split> {
    let default = presets(family)
        .into_iter()
        .next()
        .ok_or_else(|| bad("", "no preset for this damper"))?;
    let resolve_train = |r: &str| preset(family, r).map_or(r.to_string(), |p| p.train.to_string());
    let resolve_validate =
        |r: &str| preset(family, r).map_or(r.to_string(), |p| p.validate.to_string());
    let (label, train_rule, validate_rule) = match (train, validate) {
        (None, None) => (
            default.name.to_string(),
            default.train.to_string(),
            default.validate.to_string(),
        ),
        (Some(t), None) => match preset(family, t) {
            Some(p) => (
                p.name.to_string(),
                p.train.to_string(),
                p.validate.to_string(),
            ),
            None => (
                format!("train {t}; validate rest"),
                t.to_string(),
                "rest".to_string(),
            ),
        },
        (None, Some(v)) => (
            format!("train {}; validate {v}", default.name),
            default.train.to_string(),
            resolve_validate(v),
        ),
        (Some(t), Some(v)) => {
            let label = match (preset(family, t), preset(family, v)) {
                (Some(a), Some(b)) if a.name == b.name => a.name.to_string(),
                _ => format!("train {t}; validate {v}"),
            };
            (label, resolve_train(t), resolve_validate(v))
        }
    };
    let tf = Filter::parse(&train_rule)?;
    let train_idx: Vec<usize> = (0..tests.len())
        .filter(|&i| tests[i].family == family && usable(&tests[i]) && tf.matches(&tests[i]))
        .collect();
    let validate_idx: Vec<usize> = if validate_rule == "rest" {
        (0..tests.len())
            .filter(|&i| tests[i].family == family && usable(&tests[i]) && !train_idx.contains(&i))
            .collect()
    } else {
        let vf = Filter::parse(&validate_rule)?;
        (0..tests.len())
            .filter(|&i| tests[i].family == family && usable(&tests[i]) && vf.matches(&tests[i]))
            .collect()
    };
    let s = Split {
        label,
        train_rule,
        validate_rule,
        train: train_idx,
        validate: validate_idx,
    };
    check_disjoint(tests, &s)?;
    Ok(s)
}

/// Errors if a test is on both sides of `split` or a side is empty.
pub fn check_disjoint(tests: &[Test], split: &Split) -> Result<()> {
    let both: Vec<&str> = split
        .train
        .iter()
        .filter(|i| split.validate.contains(i))
        .map(|&i| tests[i].name.as_str())
        .collect();
    if !both.is_empty() {
        return Err(IdentError::BadSplit {
            rule: split.label.clone(),
            message: format!("in both training and validation: {}", both.join(", ")),
        });
    }
    if split.train.is_empty() {
        return Err(IdentError::BadSplit {
            rule: split.label.clone(),
            message: format!("`{}` selects no usable test for training", split.train_rule),
        });
    }
    if split.validate.is_empty() {
        return Err(IdentError::BadSplit {
            rule: split.label.clone(),
            message: format!(
                "`{}` selects no usable test for validation",
                split.validate_rule
            ),
        });
    }
    Ok(())
}
