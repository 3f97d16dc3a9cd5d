//! Identification of the paper's damper models (Guglielmino et al., IFAC 2005, eq 1-4)
//! from measured bench data, validated on tests the fit never saw.
//!
//! - [`data`]: the published data sets, read in their own formats, in SI on load.
//! - [`model`]: the [`model::ForceModel`] trait the optimiser and the metrics see, and the
//!   Bouc-Wen integration over measured strokes; [`mrd`] and [`fd`] implement it on the
//!   physics crate's own force and Bouc-Wen rate functions.
//! - [`optim`] and [`fit`]: differential evolution (seeded), then Levenberg-Marquardt,
//!   then standard errors from the Jacobian.
//! - [`rules`]: the held-out protocols; [`metrics`]: NRMSE, peak force, energy per cycle
//!   and where the residual is largest; [`paramfile`]: the ROS 2 parameter file;
//!   [`plot`]: SVG plots.
#![warn(missing_docs)]

pub mod car_calibration;
pub mod data;
pub mod error;
pub mod fd;
pub mod fit;
pub mod generic;
pub mod mat;
pub mod metrics;
pub mod model;
pub mod mrd;
pub mod optim;
pub mod paramfile;
pub mod plot;
pub mod rules;

use std::path::{Path, PathBuf};

pub use error::{IdentError, Result};

use data::{Family, N_PER_LBF, Test};
use dbw_physics::params::{DamperParams, ParamSet};
use dbw_physics::runner::extract_own;
use fit::{Estimate, FitConfig, FitResult};
use metrics::{Side, Summary, TestMetrics};
use model::ForceModel;

/// The MRD validation target: NRMSE at most this on every validation test.
pub const MRD_TARGET_NRMSE: f64 = 0.15;

/// What to identify and where to put the results.
#[derive(Debug, Clone)]
pub struct Options {
    /// Which damper.
    pub family: Family,
    /// The data root (holding `utfsm-mr-damper/` and `arts-friction-damper/`) or one data
    /// set's directory.
    pub data_dir: PathBuf,
    /// Training rule (preset name or filter); None for the default preset.
    pub train: Option<String>,
    /// Validation rule (preset name, filter or `rest`).
    pub validate: Option<String>,
    /// The fit's settings.
    pub fit: FitConfig,
    /// Output directory for the parameter file, plots and report; None writes nothing.
    pub out_dir: Option<PathBuf>,
    /// The project's parameter files, read before the written one to check it loads.
    pub base_param_files: Vec<PathBuf>,
    /// The command line, for the parameter file's header.
    pub command_line: String,
}

/// Everything an identification produced.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Identification {
    /// `mrd` or `fd`.
    pub model: String,
    /// The rule's label (a preset name or the two filters).
    pub rule: String,
    /// The training filter.
    pub train_rule: String,
    /// The validation filter.
    pub validate_rule: String,
    /// The seed of the global search.
    pub seed: u64,
    /// The fit.
    pub fit: FitResult,
    /// Per-test measures, training first.
    pub tests: Vec<TestMetrics>,
    /// Training summary.
    pub train_summary: Option<Summary>,
    /// Validation summary.
    pub validate_summary: Option<Summary>,
    /// Whether every validation NRMSE meets [`MRD_TARGET_NRMSE`] (MRD only).
    pub target_met: Option<bool>,
    /// Where the validation residual is largest.
    pub pattern: Vec<String>,
    /// How the data were used (velocities, warm-up, tension mapping, excluded tests).
    pub notes: Vec<String>,
    /// Files written.
    pub files: Vec<PathBuf>,
}

impl Identification {
    /// Parameter name to value (the fitted ones, then the derived ones).
    pub fn parameter_map(&self) -> serde_json::Map<String, serde_json::Value> {
        self.fit
            .estimates
            .iter()
            .chain(&self.fit.derived)
            .map(|e| (e.name.clone(), serde_json::json!(e.value)))
            .collect()
    }

    /// Parameter name to standard error (null where there is none).
    pub fn uncertainty_map(&self) -> serde_json::Map<String, serde_json::Value> {
        self.fit
            .estimates
            .iter()
            .chain(&self.fit.derived)
            .map(|e| (e.name.clone(), serde_json::json!(e.standard_error)))
            .collect()
    }

    /// The one JSON object `--json` prints.
    pub fn json(&self) -> serde_json::Value {
        let tests: Vec<serde_json::Value> = self
            .tests
            .iter()
            .map(|m| {
                serde_json::json!({
                    "name": m.name,
                    "set": m.set,
                    "nrmse": m.nrmse,
                    "peak_force_error": m.peak_force_error,
                    "energy_ratio": m.energy_ratio,
                })
            })
            .collect();
        serde_json::json!({
            "model": self.model,
            "rule": self.rule,
            "seed": self.seed,
            "parameters": self.parameter_map(),
            "uncertainty": self.uncertainty_map(),
            "tests": tests,
            "train_summary": self.train_summary,
            "validate_summary": self.validate_summary,
            "target_met": self.target_met,
            "pattern": self.pattern,
            "fit_wall_s": self.fit.wall_s,
        })
    }
}

/// The project's damper parameters from `files` (the damper node's section): what a bench
/// fit does not touch (the coil, the valve and hydraulics) comes from there.
pub fn damper_template(files: &[PathBuf]) -> Result<DamperParams> {
    let set = ParamSet::from_files(dbw_physics::params::node::DAMPER, files)
        .map_err(|e| IdentError::Fit(format!("the project's parameters: {e}")))?;
    extract_own(&set).map_err(|e| IdentError::Fit(format!("the project's parameters: {e}")))
}

/// The FD's reference drive level among `train`: the largest tension (or pressure) [N or
/// Pa], which pressure-dependent effects are scaled to.
pub fn reference_drive(train: &[&Test]) -> f64 {
    train
        .iter()
        .filter_map(|t| {
            t.tension_n().or_else(|| {
                t.pressure_trace()
                    .map(|(v, _)| v.iter().copied().fold(0.0, f64::max))
            })
        })
        .fold(0.0, f64::max)
}

/// The model for `family`, given the training tests (the FD's offset is fitted only when
/// they span two or more tensions) and the project's damper parameters.
pub fn model_for(family: Family, train: &[&Test], template: &DamperParams) -> Box<dyn ForceModel> {
    match family {
        Family::Mrd => Box::new(mrd::MrdIdent::new(&template.mrd)),
        Family::Fd => {
            let mut tensions: Vec<f64> = train.iter().filter_map(|t| t.tension_n()).collect();
            tensions.sort_by(f64::total_cmp);
            tensions.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
            Box::new(fd::FdIdent::new(
                tensions.len() >= 2,
                &template.fd,
                reference_drive(train),
            ))
        }
    }
}

fn describe_estimate(e: &Estimate) -> String {
    match (e.standard_error, e.note.as_deref()) {
        (Some(se), _) => format!("fitted, standard error {se:.4e} {}", e.unit),
        (None, Some("fixed")) => "fixed by its bounds: no standard error".into(),
        (None, Some("on a bound")) => "fitted to a bound of its range: no standard error".into(),
        (None, Some(note)) => format!("{note}: no standard error"),
        (None, None) => "fitted, no standard error (singular Jacobian)".into(),
    }
}

fn file_stem(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Loads the data, splits them, fits, measures every test and writes the results.
pub fn identify(opts: &Options) -> Result<Identification> {
    identify_with(opts, &dbw_physics::progress::Quiet)
}

/// [`identify`], telling `progress` of its stages.
pub fn identify_with(
    opts: &Options,
    progress: &dyn dbw_physics::progress::Progress,
) -> Result<Identification> {
    progress.stage("loading the tests", 0);
    let tests = generic::load_any(opts.family, &opts.data_dir)?;
    let split = rules::split(
        &tests,
        opts.family,
        opts.train.as_deref(),
        opts.validate.as_deref(),
        &|t: &Test| t.usable(),
    )?;
    let train: Vec<&Test> = split.train.iter().map(|&i| &tests[i]).collect();
    let validate: Vec<&Test> = split.validate.iter().map(|&i| &tests[i]).collect();
    let template = damper_template(&opts.base_param_files)?;
    let model = model_for(opts.family, &train, &template);
    // Every test must drive the model, the validation tests too.
    let all: Vec<&Test> = train.iter().chain(&validate).copied().collect();
    fit::check_accepted(model.as_ref(), &all)?;
    progress.stage(
        &format!(
            "fitting {} parameters on {} training tests (differential evolution, then Levenberg-Marquardt)",
            model.params().iter().filter(|p| !p.is_fixed()).count(),
            train.len()
        ),
        0,
    );
    let result = fit::fit(model.as_ref(), &train, &opts.fit)?;
    progress.stage(&format!("measuring {} tests", all.len()), 0);
    let forces = fit::simulate_all(model.as_ref(), &result.params, &all, opts.fit.threads);
    let metrics: Vec<TestMetrics> = all
        .iter()
        .zip(&forces)
        .enumerate()
        .map(|(k, (t, f))| {
            let side = if k < train.len() {
                Side::Train
            } else {
                Side::Validate
            };
            metrics::measure(t, f, side)
        })
        .collect();
    let train_summary = metrics::summarise(&metrics, Side::Train);
    let validate_summary = metrics::summarise(&metrics, Side::Validate);
    let target_met = (opts.family == Family::Mrd).then(|| {
        metrics
            .iter()
            .filter(|m| m.set == Side::Validate)
            .all(|m| m.nrmse <= MRD_TARGET_NRMSE)
    });
    let pattern = metrics::residual_pattern(&all, &metrics);

    let mut notes = Vec::new();
    let mut sources: Vec<String> = all
        .iter()
        .map(|t| format!("{}: {}", t.dataset, t.velocity_source.describe()))
        .collect();
    sources.sort();
    sources.dedup();
    notes.push(format!("velocity: {}", sources.join("; ")));
    notes.push(format!(
        "warm-up: the Bouc-Wen state starts at z = 0 on the first sample; one nominal period of each sinusoid ({}) and the first {} s of a record are discarded from the cost and the metrics",
        {
            let mut p: Vec<String> = all
                .iter()
                .filter_map(|t| match t.excitation {
                    data::Excitation::Sinusoid { frequency_hz, .. } => {
                        Some(format!("{:.3} s", 1.0 / frequency_hz))
                    }
                    data::Excitation::Record => None,
                })
                .collect();
            p.sort();
            p.dedup();
            p.join(", ")
        },
        data::RECORD_WARMUP_S
    ));
    notes.push(format!(
        "cost: sum over training tests of NRMSE^2 on {} cycles after the warm-up (every sample of a record); metrics on every sample after the warm-up",
        opts.fit.fit_cycles
    ));
    match opts.family {
        Family::Mrd => notes.push(
            "current: the bench tests hold a constant current, so the coil lag has settled and i is the set current (imposed as measured); the damper is the simulator's DamperModel, alpha, c0, k0 linear in i, one Bouc-Wen shape for all currents; the publishers removed the mean force, so f0 is fitted but not written".into(),
        ),
        Family::Fd => {
            let fixed = model.params()[fd::OFFSET].is_fixed();
            notes.push(format!(
                "tension: band tension T plays the paper's actuator pressure, alpha = gain*T{} (T the nominal tension in the test name, {:.3} N/lb; the Kocaeli record ran at {} lb per the repository's data README)",
                if fixed {
                    "; the offset is fixed at 0: the training tests hold one tension, at which gain and offset cannot be told apart"
                } else {
                    " + offset, both fitted: the training tests span several tensions"
                },
                N_PER_LBF,
                data::ARTS_EARTHQUAKE_TENSION_LB
            ));
        }
    }
    let excluded: Vec<String> = tests
        .iter()
        .filter(|t| !t.usable())
        .map(|t| format!("{} ({})", t.name, t.conditions()))
        .collect();
    if !excluded.is_empty() {
        notes.push(format!("never selected: {}", excluded.join("; ")));
    }

    let mut files = Vec::new();
    if let Some(dir) = &opts.out_dir {
        std::fs::create_dir_all(dir).map_err(|source| IdentError::Io {
            file: dir.clone(),
            source,
        })?;
        let se_of = |name: &str| {
            result
                .estimates
                .iter()
                .chain(&result.derived)
                .find(|e| e.name.ends_with(name))
                .map(describe_estimate)
                .unwrap_or_default()
        };
        let keys: Vec<model::FileKey> = model
            .file_keys(&result.params)
            .into_iter()
            .map(|mut k| {
                let short = k
                    .key
                    .split_once('.')
                    .map_or(k.key.clone(), |(_, r)| r.to_string());
                k.comment = format!("{} {}.", k.comment, se_of(&short));
                k
            })
            .collect();
        let mut header = vec![
            format!(
                "Identified by `{}` (seed {}).",
                opts.command_line, opts.fit.seed
            ),
            match (opts.family, generic::is_generic_dir(&opts.data_dir).unwrap_or(false)) {
                (_, true) => format!("Data: {} (generic bench format).", opts.data_dir.display()),
                (Family::Mrd, false) => "Data: shared/data/utfsm-mr-damper (M. Quiroz 2022, DanielMaurelE/vRTHS_AMBC_MRdamper, MIT licence).".to_string(),
                (Family::Fd, false) => "Data: shared/data/arts-friction-damper (ARTS Lab, ARTS-Laboratory/Dataset-Friction-Damper-with-Backlash, CC BY-SA 4.0).".to_string(),
            },
            format!("Rule `{}`: train `{}`, validate `{}`.", split.label, split.train_rule, split.validate_rule),
        ];
        if let Some(s) = &validate_summary {
            header.push(format!(
                "Validation NRMSE: worst {:.3} ({}), median {:.3}, over {} tests.",
                s.worst_nrmse, s.worst_test, s.median_nrmse, s.tests
            ));
        }
        header.push("Only the keys the fit changes; read it after the project's files (simulate --params FILE).".into());
        match opts.family {
            Family::Mrd => header.push(
                "gas_force_n is not written: the published forces have their mean removed.".into(),
            ),
            Family::Fd => {
                let gain = result.params[fd::GAIN];
                let offset = result.params[fd::OFFSET];
                header.push(format!(
                    "Only the Bouc-Wen shape carries over: the bench damper's alpha = {gain:.4} N/N x band tension + {offset:.1} N has no pads or pressure, so mu, pads and hydraulics keep the project's values."
                ));
            }
        }
        let param_path = dir.join(format!("{}-params.yaml", model.name()));
        paramfile::write_and_verify(&param_path, &header, &keys, &opts.base_param_files)?;
        files.push(param_path);
        for (k, t) in all.iter().enumerate().skip(train.len()) {
            let [a, b] = plot::loops(dir, &file_stem(&t.name), t, &forces[k], &metrics[k])?;
            files.push(a);
            files.push(b);
        }
        let summary_path = dir.join("nrmse.svg");
        plot::nrmse_summary(
            &summary_path,
            &format!("{} rule `{}`: NRMSE per test", model.name(), split.label),
            &metrics,
            MRD_TARGET_NRMSE,
        )?;
        files.push(summary_path);
    }
    let ident = Identification {
        model: model.name().to_string(),
        rule: split.label.clone(),
        train_rule: split.train_rule.clone(),
        validate_rule: split.validate_rule.clone(),
        seed: opts.fit.seed,
        fit: result,
        tests: metrics,
        train_summary,
        validate_summary,
        target_met,
        pattern,
        notes,
        files,
    };
    if let Some(dir) = &opts.out_dir {
        let path = dir.join("report.json");
        let text =
            serde_json::to_string_pretty(&ident).map_err(|e| IdentError::Fit(e.to_string()))?;
        std::fs::write(&path, text).map_err(|source| IdentError::Io {
            file: path.clone(),
            source,
        })?;
    }
    Ok(ident)
}

/// The data root of the source tree this crate was built from (its `data/`, a copy of
/// the measured data sets with their licences), or `DBW_DATA_DIR` when set.
pub fn default_data_dir() -> PathBuf {
    std::env::var_os("DBW_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data"))
}
