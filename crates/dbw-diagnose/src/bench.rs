//! The damper's own sim-to-real gap on bench tests: the paper's model fitted on training
//! tests (as `identify` does), then every effect of the bench library fitted jointly with
//! the nominal parameters and judged on the validation tests the fit never saw; the best
//! kept only with a clear margin, then the rest diagnosed again. Each candidate's joint fit
//! is screened first (cut short after [`SCREEN_LM_ITERATIONS`]) and carried on only when
//! the screen lowers the validation cost.
//!
//! The effects are the library's ([`dbw_physics::effects`]), run by the one damper model
//! through [`dbw_ident::mrd::MrdIdent`] and [`dbw_ident::fd::FdIdent`]. Drive effects need
//! a test whose drive input varies in time and is the command (a rig stepping the coil):
//! at a constant, settled current they do nothing, and are not tried.

use std::path::PathBuf;
use std::time::Instant;

use dbw_ident::data::{Family, Test};
use dbw_ident::fd::FdIdent;
use dbw_ident::fit::{FitConfig, FitResult, fit, fit_from, simulate_all};
use dbw_ident::metrics::{Side, TestMetrics, measure, residual_pattern};
use dbw_ident::model::ForceModel;
use dbw_ident::mrd::MrdIdent;
use dbw_ident::{IdentError, damper_template, reference_drive, rules};
use dbw_physics::effects::{Block, CATALOGUE, EffectInfo, EffectSetting};
use dbw_physics::params::{DamperKind, DamperParams};
use dbw_physics::progress::{Progress, Quiet};
use serde::Serialize;

use crate::noise::noise_sigma;
use crate::verdict::Status;

/// The least relative drop of the validation cost (Σ NRMSE² over the validation tests) an
/// effect must bring, after its penalty, to be kept.
pub const CLEAR_MARGIN: f64 = 0.1;

/// Levenberg-Marquardt iterations of a candidate's screen (of the 20 of its whole fit).
pub const SCREEN_LM_ITERATIONS: usize = 5;

/// The model tolerance on a bench, as a fraction of each test's force spread (as
/// [`crate::floor::MODEL_TOLERANCE`] on a car).
pub const MODEL_TOLERANCE: f64 = crate::floor::MODEL_TOLERANCE;

/// The most χ² a validation test may keep for the gap to count as explained.
pub const EXPLAINED_CHI2: f64 = crate::diagnose::EXPLAINED_CHI2;

/// How much worse (relatively) an effect may leave a validation test's NRMSE and still
/// count as not worsening it: below the run-to-run scatter of a fit.
pub const CONSISTENCY_TOLERANCE: f64 = 0.01;

/// Settings of a bench diagnosis.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// Which damper.
    pub family: Family,
    /// The tests.
    pub tests: Vec<Test>,
    /// Training rule (preset or filter; None for the default preset).
    pub train: Option<String>,
    /// Validation rule.
    pub validate: Option<String>,
    /// The effects that may be tried (None: the bench library).
    pub effects: Option<Vec<&'static EffectInfo>>,
    /// The most effects kept one after another.
    pub max_effects: usize,
    /// The nominal fit's settings.
    pub fit: FitConfig,
    /// The project's parameter files (the coil and hydraulics the bench does not fit).
    pub param_files: Vec<PathBuf>,
}

/// One test before and after.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TestResult {
    /// The test.
    pub name: String,
    /// Train or validate.
    pub set: Side,
    /// NRMSE of the nominal model.
    pub nrmse_before: f64,
    /// NRMSE with the chosen effects.
    pub nrmse_after: f64,
    /// The floor of its force (white noise of the residual, and the tolerance) as an NRMSE.
    pub floor_nrmse: f64,
}

/// A candidate effect, fitted and judged.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchCandidate {
    /// The effect.
    pub effect: &'static str,
    /// Its block.
    pub block: Block,
    /// Its parameters as fitted, in the library's units.
    pub parameters: serde_json::Map<String, serde_json::Value>,
    /// Their standard errors.
    pub standard_errors: serde_json::Map<String, serde_json::Value>,
    /// The worst validation NRMSE with it.
    pub validation_nrmse_worst: f64,
    /// The median.
    pub validation_nrmse_median: f64,
    /// Σ NRMSE² over the validation tests, before and with it.
    pub validation_cost: (f64, f64),
    /// Whether a parameter of the effect ended on the edge of its range.
    pub on_bound: bool,
    /// Parameters outside the range a physical cause of the effect's name gives (empty:
    /// plausible); such a fit is never kept.
    pub implausible: Vec<String>,
    /// The round of the search.
    pub round: usize,
    /// Whether its fit was carried on to convergence (false: its fit is the screen, the
    /// joint fit cut short, because the screen did not lower the validation cost or the
    /// fit could not be carried on).
    pub joint_fit: bool,
    /// The validation tests it leaves worse than before it (by more than
    /// [`CONSISTENCY_TOLERANCE`]): an effect worse on a majority of them is not kept.
    pub worse_on: Vec<String>,
    /// Wall time of its fit [s].
    pub wall_s: f64,
}

/// A validation test before and after an effect was added.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PerTest {
    /// The test.
    pub test: String,
    /// Its NRMSE before the effect.
    pub nrmse_before: f64,
    /// After.
    pub nrmse_after: f64,
    /// Whether the effect lowers it (or leaves it within [`CONSISTENCY_TOLERANCE`]).
    pub helps: bool,
}

/// An effect the verdict keeps.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KeptEffect {
    /// The effect.
    pub effect: &'static str,
    /// Its block.
    pub block: Block,
    /// Its parameters, in the library's units.
    pub parameters: serde_json::Map<String, serde_json::Value>,
    /// Their standard errors.
    pub standard_errors: serde_json::Map<String, serde_json::Value>,
    /// Their 95 % intervals, [low, high].
    pub interval_95: serde_json::Map<String, serde_json::Value>,
    /// The share of the validation gap above the floor it removed when it was added.
    pub removed_fraction: f64,
    /// Each validation test before and after it.
    pub per_test: Vec<PerTest>,
}

/// What a bench diagnosis found.
#[derive(Debug, Clone, Serialize)]
pub struct BenchDiagnosis {
    /// `mrd` or `fd`.
    pub model: &'static str,
    /// The training rule.
    pub train_rule: String,
    /// The validation rule.
    pub validate_rule: String,
    /// The nominal fit.
    pub nominal: FitResult,
    /// The nominal model's measures per test.
    pub nominal_tests: Vec<TestMetrics>,
    /// Where the nominal residual lies.
    pub pattern: Vec<String>,
    /// Every candidate tried.
    pub candidates: Vec<BenchCandidate>,
    /// `none`, `explained`, `partial` or `unexplained`, as the car's verdict.
    pub status: Status,
    /// Why.
    pub reason: String,
    /// The kept effects (explained or partial), each with what it removed and where.
    pub kept: Vec<KeptEffect>,
    /// The share of the validation gap above the floor (Σ over the validation tests of
    /// NRMSE² − floor², where positive) the kept effects leave.
    pub remaining_fraction: f64,
    /// Where the residual the kept effects leave lies (in words).
    pub remainder_pattern: Vec<String>,
    /// Where it lies, binned (None when nothing remains to describe).
    pub remainder_where: Option<crate::remainder::Where>,
    /// A sparse term fitted to it on the training tests, judged on the validation tests
    /// (None when nothing remains, or no term of the basis carries a share of it).
    pub remainder_sparse_term: Option<crate::remainder::SparseTerm>,
    /// The chosen effects with their parameters.
    #[serde(skip)]
    pub effects: Vec<EffectSetting>,
    /// Their standard errors.
    pub effect_standard_errors: Vec<Vec<Option<f64>>>,
    /// The final fit (nominal parameters and the effects').
    pub final_fit: FitResult,
    /// Every test before and after.
    pub tests: Vec<TestResult>,
    /// Validation NRMSE worst and median, before and after.
    pub validation_before: (f64, f64),
    /// After.
    pub validation_after: (f64, f64),
    /// What was noticed.
    pub notes: Vec<String>,
    /// Wall time [s].
    pub wall_s: f64,
    /// The final model's force per test (training first), for plots.
    #[serde(skip)]
    pub forces_after: Vec<Vec<f64>>,
    /// The nominal model's.
    #[serde(skip)]
    pub forces_before: Vec<Vec<f64>>,
    /// The tests, training first.
    #[serde(skip)]
    pub test_data: Vec<Test>,
}

/// A fitted time scale (a delay, a lag) is kept only where a test that excites it lasts
/// this many times its value; a shorter record is said, not fitted into an effect (the
/// issue's rule: a record shorter than the effect's time scale).
pub const TIME_SCALES_PER_TEST: f64 = 1.0;

/// Why the records cannot tell `e` at `values`: each time parameter (unit s) longer than
/// the longest test that excites it (`longest_s`) over [`TIME_SCALES_PER_TEST`].
pub fn too_short_for(e: &EffectInfo, values: &[f64], longest_s: f64) -> Vec<String> {
    e.parameters
        .iter()
        .zip(values)
        .filter(|(p, v)| p.unit == "s" && TIME_SCALES_PER_TEST * **v > longest_s)
        .map(|(p, v)| {
            format!(
                "{}.{} = {v:.4} s: the longest test that excites it lasts {longest_s:.2} s (too short a record to tell it)",
                e.name, p.name
            )
        })
        .collect()
}

/// Test names for a note: all of a few, the first ones and a count of many.
fn list_of(names: &[&str]) -> String {
    if names.len() <= 4 {
        format!("tests {}", names.join(", "))
    } else {
        format!("{} tests ({}, ...)", names.len(), names[..3].join(", "))
    }
}

/// The bench library for a damper.
pub fn bench_library(
    family: Family,
    allowed: Option<&[&'static EffectInfo]>,
) -> Vec<&'static EffectInfo> {
    let kind = match family {
        Family::Mrd => DamperKind::Mrd,
        Family::Fd => DamperKind::Fd,
    };
    CATALOGUE
        .iter()
        .filter(|e| e.library.for_bench())
        .filter(|e| e.dampers.contains(&kind))
        .filter(|e| allowed.is_none_or(|a| a.iter().any(|x| x.name == e.name)))
        .collect()
}

enum Model {
    Mrd(MrdIdent),
    Fd(FdIdent),
}

impl Model {
    fn as_dyn(&self) -> &dyn ForceModel {
        match self {
            Model::Mrd(m) => m,
            Model::Fd(m) => m,
        }
    }

    fn nominal_len(&self) -> usize {
        match self {
            Model::Mrd(_) => dbw_ident::mrd::NOMINAL,
            Model::Fd(_) => dbw_ident::fd::NOMINAL,
        }
    }
}

fn model_with(
    family: Family,
    train: &[&Test],
    template: &DamperParams,
    effects: &[&'static EffectInfo],
) -> Model {
    match family {
        Family::Mrd => Model::Mrd(MrdIdent::new(&template.mrd).with_effects(effects)),
        Family::Fd => {
            let mut tensions: Vec<f64> = train.iter().filter_map(|t| t.tension_n()).collect();
            tensions.sort_by(f64::total_cmp);
            tensions.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
            Model::Fd(
                FdIdent::new(tensions.len() >= 2, &template.fd, reference_drive(train))
                    .with_effects(effects),
            )
        }
    }
}

struct Judged {
    metrics: Vec<TestMetrics>,
    forces: Vec<Vec<f64>>,
}

fn judge(
    model: &dyn ForceModel,
    p: &[f64],
    all: &[&Test],
    n_train: usize,
    threads: usize,
) -> Judged {
    let forces = simulate_all(model, p, all, threads);
    let metrics = all
        .iter()
        .zip(&forces)
        .enumerate()
        .map(|(k, (t, f))| {
            measure(
                t,
                f,
                if k < n_train {
                    Side::Train
                } else {
                    Side::Validate
                },
            )
        })
        .collect();
    Judged { metrics, forces }
}

fn validation_cost(m: &[TestMetrics]) -> f64 {
    m.iter()
        .filter(|t| t.set == Side::Validate)
        .map(|t| {
            if t.nrmse.is_finite() {
                t.nrmse * t.nrmse
            } else {
                1e6
            }
        })
        .sum()
}

fn worst_median(m: &[TestMetrics]) -> (f64, f64) {
    dbw_ident::metrics::summarise(m, Side::Validate)
        .map_or((0.0, f64::NAN), |s| (s.worst_nrmse, s.median_nrmse))
}

/// The floor of each test's force as an NRMSE: the white noise of the residual and the
/// model tolerance.
fn floors(all: &[&Test], forces: &[Vec<f64>]) -> Vec<f64> {
    all.iter()
        .zip(forces)
        .map(|(t, f)| {
            let from = t.warmup_samples();
            let res: Vec<f64> = (from..t.len().min(f.len()))
                .map(|k| f[k] - t.force_n[k])
                .collect();
            let meas = &t.force_n[from.min(t.len())..];
            let n = meas.len().max(1) as f64;
            let rms = (meas.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
            let noise = noise_sigma(&res);
            let floor = (noise * noise + (MODEL_TOLERANCE * rms).powi(2)).sqrt();
            if rms > 0.0 { floor / rms } else { 0.0 }
        })
        .collect()
}

/// Each validation test of `before` beside `after`.
fn per_test_change(before: &[TestMetrics], after: &[TestMetrics]) -> Vec<PerTest> {
    before
        .iter()
        .zip(after)
        .filter(|(b, _)| b.set == Side::Validate)
        .map(|(b, a)| PerTest {
            test: b.name.clone(),
            nrmse_before: b.nrmse,
            nrmse_after: a.nrmse,
            helps: a.nrmse <= b.nrmse * (1.0 + CONSISTENCY_TOLERANCE),
        })
        .collect()
}

/// The validation gap above the floor: Σ over the validation tests of NRMSE² − floor²,
/// where positive.
fn validation_gap(m: &[TestMetrics], floors: &[f64]) -> f64 {
    crate::verdict::gap_above_floor(
        m.iter()
            .zip(floors)
            .filter(|(t, _)| t.set == Side::Validate)
            .map(|(t, f)| (t.nrmse, *f)),
    )
}

fn map_of(info: &EffectInfo, values: &[f64]) -> serde_json::Map<String, serde_json::Value> {
    info.parameters
        .iter()
        .zip(values)
        .map(|(p, v)| (p.name.to_string(), serde_json::json!(v)))
        .collect()
}

/// Diagnoses the bench tests of `opts`.
pub fn diagnose_bench(opts: &BenchOptions) -> Result<BenchDiagnosis, IdentError> {
    diagnose_bench_with(opts, &Quiet)
}

/// [`diagnose_bench`], telling `progress` of its stages (the nominal fit, then each round's
/// candidates).
pub fn diagnose_bench_with(
    opts: &BenchOptions,
    progress: &dyn Progress,
) -> Result<BenchDiagnosis, IdentError> {
    let started = Instant::now();
    let tests = &opts.tests;
    let split = rules::split(
        tests,
        opts.family,
        opts.train.as_deref(),
        opts.validate.as_deref(),
        &|t: &Test| t.usable(),
    )?;
    rules::check_disjoint(tests, &split)?;
    let train: Vec<&Test> = split.train.iter().map(|&i| &tests[i]).collect();
    let validate: Vec<&Test> = split.validate.iter().map(|&i| &tests[i]).collect();
    let all: Vec<&Test> = train.iter().chain(&validate).copied().collect();
    let template = damper_template(&opts.param_files)?;
    let mut notes = Vec::new();
    let nominal_model = model_with(opts.family, &train, &template, &[]);
    dbw_ident::fit::check_accepted(nominal_model.as_dyn(), &all)?;
    progress.stage(
        &format!("fitting the nominal model on {} tests", train.len()),
        0,
    );
    let nominal = fit(nominal_model.as_dyn(), &train, &opts.fit)?;
    let before = judge(
        nominal_model.as_dyn(),
        &nominal.params,
        &all,
        train.len(),
        opts.fit.threads,
    );
    let pattern = residual_pattern(&all, &before.metrics);
    let floor_nrmse = floors(&all, &before.forces);
    let varying = all.iter().any(|t| {
        t.current_trace().is_some_and(|(_, c)| c) || t.pressure_trace().is_some_and(|(_, c)| c)
    });
    let library: Vec<&'static EffectInfo> = bench_library(opts.family, opts.effects.as_deref())
        .into_iter()
        .filter(|e| varying || e.block != Block::Drive)
        .collect();
    if !varying {
        notes.push("every test holds a constant drive input (or gives the measured one): the drive's effects (command delay, coil lag and slew, the hydraulics) do nothing there and are not tried".into());
    }
    // What the loader took a varying drive column for: it cannot tell a command from a
    // measurement, only read the label.
    let traced = |commanded: bool| -> Vec<&str> {
        all.iter()
            .filter(|t| {
                t.drive_trace
                    .as_ref()
                    .is_some_and(|d| d.commanded == commanded)
            })
            .map(|t| t.name.as_str())
            .collect()
    };
    let (as_command, as_measured) = (traced(true), traced(false));
    if !as_command.is_empty() {
        notes.push(format!(
            "{} read the varying drive column as the drive's command (its label says so): the drive's dynamics run from it and drive effects are fitted on it. If it is the measured coil current or pressure, the drive's own lag is counted twice and a drive effect found there is not physical: label it as measured (docs/bench-format.md)",
            list_of(&as_command)
        ));
    }
    if !as_measured.is_empty() {
        notes.push(format!(
            "{} read the varying drive column as measured (its label says so): it is imposed as it is, so the drive's effects cannot show there; a drive effect needs the command the driver received",
            list_of(&as_measured)
        ));
    }
    // An effect with a time scale needs a test that lasts many of it (below, on its fit).
    let longest_exciting = |e: &EffectInfo| {
        all.iter()
            .filter(|t| {
                e.block != Block::Drive || t.drive_trace.as_ref().is_some_and(|d| d.commanded)
            })
            .map(|t| t.duration_s())
            .fold(0.0, f64::max)
    };
    let mut chosen: Vec<&'static EffectInfo> = Vec::new();
    let mut current_params = nominal.params.clone();
    let mut current_fit = nominal.clone();
    let mut current_judged = before;
    let mut candidates = Vec::new();
    // What each kept effect did: the validation tests before and after it, and the
    // validation measures after it.
    let mut kept_rounds: Vec<(Vec<PerTest>, Vec<TestMetrics>)> = Vec::new();
    // The candidates' joint fits run the nominal fit's iterations (30 by default): an effect
    // in series with the nominal law (an inner dashpot) trades off with its coefficients
    // along a valley that 20 did not follow to the truth in the recovery test.
    let fit_cfg = opts.fit;
    for round in 1..=opts.max_effects {
        let base_cost = validation_cost(&current_judged.metrics);
        progress.stage(
            &format!("round {round}: fitting candidate effects"),
            library
                .iter()
                .filter(|e| !chosen.iter().any(|c| c.name == e.name))
                .count() as u64,
        );
        let mut best: Option<(f64, &'static EffectInfo, FitResult, Judged, Vec<PerTest>)> = None;
        for &e in library
            .iter()
            .filter(|e| !chosen.iter().any(|c| c.name == e.name))
        {
            let t0 = Instant::now();
            progress.advance(1);
            let mut effects = chosen.clone();
            effects.push(e);
            let model = model_with(opts.family, &train, &template, &effects);
            let specs = model.as_dyn().params();
            // Start from the current fit with the new effect's parameters mid-range.
            let mut start = current_params.clone();
            let first_new = start.len();
            for s in &specs[first_new..] {
                start.push(s.from_unit(0.5));
            }
            let grid: Vec<usize> = (first_new..specs.len()).collect();
            // First a screen: the joint fit cut short (its grid and a few iterations).
            // Only an effect that lowers the validation cost there, after its penalty, has
            // the fit carried on to convergence; the screen of the others is their fit.
            // (Holding the nominal parameters in the screen was tried and misses effects
            // that the nominal fit had half absorbed: a series bush, seal friction.)
            let screen_cfg = FitConfig {
                lm_iterations: SCREEN_LM_ITERATIONS.min(fit_cfg.lm_iterations),
                ..fit_cfg
            };
            let Ok(screen) = fit_from(model.as_dyn(), &train, &start, &grid, &screen_cfg) else {
                continue;
            };
            let screen_judged = judge(
                model.as_dyn(),
                &screen.params,
                &all,
                train.len(),
                opts.fit.threads,
            );
            let n_val: usize = validate.iter().map(|t| t.len()).sum();
            let penalty_for = |r: &FitResult| {
                let n_eff = (n_val as f64 / r.autocorrelation_samples.max(1.0)).max(1.0);
                (2.0 * e.parameters.len() as f64 / n_eff).exp()
            };
            let screened_cost = validation_cost(&screen_judged.metrics);
            let promising = screened_cost * penalty_for(&screen) < base_cost;
            let joint = if promising {
                // On from the screen's optimum, so no grid again.
                let rest = FitConfig {
                    lm_iterations: fit_cfg
                        .lm_iterations
                        .saturating_sub(screen_cfg.lm_iterations),
                    ..fit_cfg
                };
                fit_from(model.as_dyn(), &train, &screen.params, &[], &rest).ok()
            } else {
                None
            };
            let joint_fitted = joint.is_some();
            let (result, judged) = match joint {
                Some(joint) => {
                    let j = judge(
                        model.as_dyn(),
                        &joint.params,
                        &all,
                        train.len(),
                        opts.fit.threads,
                    );
                    (joint, j)
                }
                None => (screen, screen_judged),
            };
            let cost = validation_cost(&judged.metrics);
            let (worst, med) = worst_median(&judged.metrics);
            let new_specs = &specs[first_new..];
            let new_values = &result.params[first_new..];
            // Rejected when its main (first) parameter, or every one, ended on the edge of
            // its range: pushed there, the effect stands in for something else.
            let edge: Vec<bool> = new_specs
                .iter()
                .zip(new_values)
                .map(|(s, v)| {
                    let u = s.to_unit(*v);
                    !s.is_fixed() && !(1e-3..=1.0 - 1e-3).contains(&u)
                })
                .collect();
            let on_bound = edge.first().copied().unwrap_or(false)
                || (!edge.is_empty() && edge.iter().all(|e| *e));
            let se: Vec<Option<f64>> = result.estimates[first_new..]
                .iter()
                .map(|est| est.standard_error)
                .collect();
            let penalty = penalty_for(&result);
            // Consistency: where it makes a validation test worse.
            let per_test = per_test_change(&current_judged.metrics, &judged.metrics);
            let worse_on: Vec<String> = per_test
                .iter()
                .filter(|t| !t.helps)
                .map(|t| t.test.clone())
                .collect();
            let worse_on_most = 2 * worse_on.len() > per_test.len();
            let mut implausible = e.implausible(new_values);
            implausible.extend(too_short_for(e, new_values, longest_exciting(e)));
            candidates.push(BenchCandidate {
                effect: e.name,
                block: e.block,
                parameters: map_of(e, new_values),
                standard_errors: e
                    .parameters
                    .iter()
                    .zip(&se)
                    .map(|(p, v)| (p.name.to_string(), serde_json::json!(v)))
                    .collect(),
                validation_nrmse_worst: worst,
                validation_nrmse_median: med,
                validation_cost: (base_cost, cost),
                on_bound,
                implausible: implausible.clone(),
                round,
                joint_fit: joint_fitted,
                worse_on,
                wall_s: t0.elapsed().as_secs_f64(),
            });
            let penalised = cost * penalty;
            let clear_but_for =
                penalised < (1.0 - CLEAR_MARGIN) * base_cost && !on_bound && !worse_on_most;
            if clear_but_for && !implausible.is_empty() {
                notes.push(format!(
                    "{} would lower the validation cost by a clear margin but is not named: {}",
                    e.name,
                    implausible.join("; ")
                ));
            }
            let clear = clear_but_for && implausible.is_empty();
            if clear && best.as_ref().is_none_or(|(c, _, _, _, _)| penalised < *c) {
                best = Some((penalised, e, result, judged, per_test));
            }
        }
        let Some((_, e, result, judged, per_test)) = best else {
            break;
        };
        kept_rounds.push((per_test, judged.metrics.clone()));
        chosen.push(e);
        current_params = result.params.clone();
        current_fit = result;
        current_judged = judged;
    }
    let final_model = model_with(opts.family, &train, &template, &chosen);
    let nominal_len = final_model.nominal_len();
    let mut effects = Vec::new();
    let mut effect_se = Vec::new();
    let mut at = nominal_len;
    for e in &chosen {
        let k = e.parameters.len();
        effects.push(EffectSetting {
            info: e,
            values: current_params[at..at + k].to_vec(),
        });
        effect_se.push(
            current_fit.estimates[at..at + k]
                .iter()
                .map(|est| est.standard_error)
                .collect::<Vec<Option<f64>>>(),
        );
        at += k;
    }
    let before_metrics = judge(
        nominal_model.as_dyn(),
        &nominal.params,
        &all,
        train.len(),
        opts.fit.threads,
    );
    let validation_before = worst_median(&before_metrics.metrics);
    let validation_after = worst_median(&current_judged.metrics);
    let chi2 = |m: &TestMetrics, fl: f64| {
        if fl > 0.0 {
            (m.nrmse / fl).powi(2)
        } else {
            f64::INFINITY
        }
    };
    let significant_before = before_metrics
        .metrics
        .iter()
        .zip(&floor_nrmse)
        .any(|(m, f)| {
            m.set == Side::Validate && chi2(m, *f) > 1.0 + crate::diagnose::FLOOR_UNCERTAINTY
        });
    let open_after: Vec<String> = current_judged
        .metrics
        .iter()
        .zip(&floor_nrmse)
        .filter(|(m, f)| m.set == Side::Validate && chi2(m, **f) > EXPLAINED_CHI2)
        .map(|(m, _)| m.name.clone())
        .collect();
    let status = Status::of(
        significant_before,
        !chosen.is_empty(),
        !open_after.is_empty(),
    );
    let gap_before = validation_gap(&before_metrics.metrics, &floor_nrmse);
    let gap_after = validation_gap(&current_judged.metrics, &floor_nrmse);
    let remaining_fraction = crate::verdict::remaining_share(gap_before, gap_after);
    let names = effects
        .iter()
        .map(|s| s.spec())
        .collect::<Vec<_>>()
        .join(" and ");
    let reason = match status {
        Status::None => "every validation test is replayed to within its noise floor".to_string(),
        Status::Unexplained => {
            "no effect of the bench library lowers the validation residual by a clear margin, consistently, with its parameters off their bounds"
                .to_string()
        }
        Status::Explained => format!("{names} bring every validation test to its noise floor"),
        Status::Partial => format!(
            "{names} remove {:.0} % of the validation gap above the noise floor (worst NRMSE {:.3} to {:.3}, median {:.3} to {:.3}); {:.0} % of it remains, in {} of {} validation tests ({})",
            100.0 * (1.0 - remaining_fraction),
            validation_before.0,
            validation_after.0,
            validation_before.1,
            validation_after.1,
            100.0 * remaining_fraction,
            open_after.len(),
            validate.len(),
            open_after.join(", ")
        ),
    };
    // What each kept effect removed, in the order they were kept.
    let mut kept = Vec::new();
    let mut gap_then = gap_before;
    for ((setting, se), (per_test, metrics)) in effects.iter().zip(&effect_se).zip(&kept_rounds) {
        let gap_now = validation_gap(metrics, &floor_nrmse);
        let info = setting.info;
        let [parameters, standard_errors, interval_95] =
            crate::verdict::parameter_maps(info, &setting.values, se);
        kept.push(KeptEffect {
            effect: info.name,
            block: info.block,
            parameters,
            standard_errors,
            interval_95,
            removed_fraction: if gap_before > 0.0 {
                (gap_then - gap_now) / gap_before
            } else {
                0.0
            },
            per_test: per_test.clone(),
        });
        gap_then = gap_now;
    }
    if !status.names_effects() {
        kept.clear();
    }
    let describe = matches!(status, Status::Partial | Status::Unexplained);
    let remainder_pattern = if describe {
        residual_pattern(&all, &current_judged.metrics)
    } else {
        Vec::new()
    };
    // The final model's sensitivities to its fitted parameters (central differences in
    // their unit coordinates), for the sparse term's linearised joint refit.
    let sensitivities: Vec<Vec<Vec<f64>>> = if describe {
        let specs = final_model.as_dyn().params();
        let mut per_test: Vec<Vec<Vec<f64>>> = vec![Vec::new(); all.len()];
        for (j, spec) in specs.iter().enumerate() {
            if spec.is_fixed() {
                continue;
            }
            let u = spec.to_unit(current_params[j]);
            let h = 1e-3;
            let at = |uu: f64| {
                let mut p = current_params.clone();
                p[j] = spec.from_unit(uu.clamp(0.0, 1.0));
                simulate_all(final_model.as_dyn(), &p, &all, opts.fit.threads)
            };
            let (lo, hi) = ((u - h).max(0.0), (u + h).min(1.0));
            let (f_lo, f_hi) = (at(lo), at(hi));
            for (k, (a, b)) in f_lo.iter().zip(&f_hi).enumerate() {
                per_test[k].push(a.iter().zip(b).map(|(x, y)| (y - x) / (hi - lo)).collect());
            }
        }
        per_test
    } else {
        vec![Vec::new(); all.len()]
    };
    let judged_tests: Vec<crate::remainder::Judged<'_>> = all
        .iter()
        .zip(&current_judged.forces)
        .zip(&current_judged.metrics)
        .zip(&floor_nrmse)
        .zip(&sensitivities)
        .map(|((((t, f), m), fl), sens)| crate::remainder::Judged {
            test: t,
            force: f,
            side: m.set,
            floor_nrmse: *fl,
            sensitivities: sens,
        })
        .collect();
    let (remainder_where, remainder_sparse_term) = if describe {
        (
            crate::remainder::locate(&judged_tests),
            crate::remainder::sparse_term(&judged_tests),
        )
    } else {
        (None, None)
    };
    let tests_out = before_metrics
        .metrics
        .iter()
        .zip(&current_judged.metrics)
        .zip(&floor_nrmse)
        .map(|((b, a), f)| TestResult {
            name: b.name.clone(),
            set: b.set,
            nrmse_before: b.nrmse,
            nrmse_after: a.nrmse,
            floor_nrmse: *f,
        })
        .collect();
    Ok(BenchDiagnosis {
        model: match opts.family {
            Family::Mrd => "mrd",
            Family::Fd => "fd",
        },
        train_rule: split.train_rule.clone(),
        validate_rule: split.validate_rule.clone(),
        nominal,
        nominal_tests: before_metrics.metrics.clone(),
        pattern,
        candidates,
        status,
        reason,
        kept,
        remaining_fraction,
        remainder_pattern,
        remainder_where,
        remainder_sparse_term,
        effects,
        effect_standard_errors: effect_se,
        final_fit: current_fit,
        tests: tests_out,
        validation_before,
        validation_after,
        notes,
        wall_s: started.elapsed().as_secs_f64(),
        forces_after: current_judged.forces,
        forces_before: before_metrics.forces,
        test_data: all.iter().map(|t| (*t).clone()).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A lag of 0.3 s needs a test of 0.3 s that excites it; a lag of 0.1 s does not.
    #[test]
    fn a_time_scale_longer_than_the_record_is_said_not_fitted() {
        let lag = dbw_physics::effects::effect("coil_lag").expect("in the library");
        let said = too_short_for(lag, &[0.3], 0.25);
        assert_eq!(said.len(), 1, "{said:?}");
        assert!(
            said[0].contains("coil_lag.time_constant_s = 0.3000 s"),
            "{said:?}"
        );
        assert!(too_short_for(lag, &[0.1], 0.25).is_empty());
        // Effects without a time parameter are never too short.
        let friction = dbw_physics::effects::effect("seal_friction").expect("in the library");
        assert!(too_short_for(friction, &[500.0], 0.01).is_empty());
    }
}
