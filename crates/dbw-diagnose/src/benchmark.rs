//! The blind benchmark: measured-like runs from a truth with a hidden effect of a hidden
//! size (or none, or two, or one the library does not have), diagnosed without being
//! told, and scored.
//!
//! Each run draws its scenario (damper, road, speed), its kind (no effect 15 %, one effect
//! 60 %, two 10 %, an effect outside the library 15 %), the effects and their sizes, and
//! whether the sensors' noise is in the loop, all from the run's seed. A size is drawn in
//! a range where the effect acts on these cars (its benchmark range, narrower than the fit
//! range the diagnosis searches); an effect that leaves every block's replay by the nominal
//! model within twice what the sensors' noise alone leaves there (a tyre that never lifts on
//! a good road, a progressive spring on short strokes) is drawn again, so that the benchmark
//! scores what a diagnosis could find.

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;
use serde::{Deserialize, Serialize};

use dbw_physics::effects::{Block, CATALOGUE, Draw, EffectInfo, EffectSetting, Mirror, effect};
use dbw_physics::measurement::SensorNoise;
use dbw_physics::params::{DamperKind, default_param_files};
use dbw_physics::runner::Scenario;
use dbw_physics::trace::Trace;

use crate::diagnose::{Diagnosis, Options, Parts, diagnose};
use crate::measured::{MeasuredOptions, make_measured};
use crate::series::Series;
use crate::verdict::Status;

/// The kinds of run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunKind {
    /// No effect: the diagnosis must say `none`.
    NoEffect,
    /// One effect of the library.
    OneEffect,
    /// Two effects of the library.
    TwoEffects,
    /// An effect the library does not have: the diagnosis must say `unexplained`.
    OutsideLibrary,
}

/// A hidden effect of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hidden {
    /// Its name.
    pub effect: String,
    /// Its block.
    pub block: Block,
    /// Its parameters.
    pub parameters: Vec<(String, f64)>,
}

/// One run's scenario, truth and result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Index.
    pub run: usize,
    /// Its seed.
    pub seed: u64,
    /// The damper.
    pub damper: DamperKind,
    /// The road.
    pub road: String,
    /// The speed [km/h].
    pub speed_kmh: f64,
    /// Whether the noise was in the loop.
    pub noise_in_loop: bool,
    /// Its kind.
    pub kind: RunKind,
    /// What was hidden.
    pub hidden: Vec<Hidden>,
    /// The verdict's status.
    pub status: Status,
    /// The located block.
    pub located_block: Option<Block>,
    /// The effects found, with their parameters.
    pub found: Vec<Hidden>,
    /// The block is right (None where there is nothing to locate).
    pub block_right: Option<bool>,
    /// The first effect found is a hidden one (None without a library effect).
    pub effect_right: Option<bool>,
    /// The largest relative error of the found sizes of the hidden effects found.
    pub size_error: Option<f64>,
    /// For each true parameter of a hidden effect found: whether it lies within the
    /// reported 95 % interval (value ± 1.96 standard errors; false without one).
    pub covered: Vec<bool>,
    /// The share of the closed-loop gap removed.
    pub shrink: Option<f64>,
    /// The diagnosis's wall time [s].
    pub wall_s: f64,
}

/// The benchmark's scores.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scores {
    /// Runs.
    pub runs: usize,
    /// Share of runs with library effects whose block is right.
    pub block_accuracy: f64,
    /// Share of runs with library effects whose first effect found is a hidden one.
    pub effect_top1: f64,
    /// Median relative size error over the runs whose effect was found.
    pub median_size_error: f64,
    /// The share of the true parameters of the hidden effects found that lie within their
    /// reported 95 % interval (target ≥ 90 %).
    pub interval_coverage: f64,
    /// Median share of the closed-loop gap removed over the runs with library effects.
    pub median_shrink: f64,
    /// Share of no-effect runs not diagnosed `none`.
    pub false_alarms: f64,
    /// Share of outside-library runs diagnosed `unexplained`.
    pub unexplained_outside_library: f64,
    /// Share of outside-library runs diagnosed `partial` (an effect of the library kept
    /// for part of the gap, the remainder said).
    pub partial_outside_library: f64,
    /// Share of outside-library runs diagnosed `explained`: must be 0.
    pub explained_outside_library: f64,
    /// Runs of each kind.
    pub kinds: Vec<(RunKind, usize)>,
    /// Median wall time of a diagnosis [s].
    pub median_wall_s: f64,
    /// Wall time of the whole benchmark [s].
    pub wall_s: f64,
}

/// The library effects a benchmark draws for a damper: those that act on every damper
/// first, then those of this damper, each in catalogue order (so that a seed draws the same
/// shared effect whatever the damper).
fn drawable(kind: DamperKind) -> Vec<&'static str> {
    let drawn = || {
        CATALOGUE
            .iter()
            .filter(move |e| e.drawn && e.library.for_vehicle() && e.acts_on_damper(kind))
    };
    let shared = |e: &&EffectInfo| e.dampers.len() == DamperKind::ALL.len();
    drawn()
        .filter(shared)
        .chain(drawn().filter(|e| !shared(e)))
        .map(|e| e.name)
        .collect()
}

/// Draws a size for each parameter of `name` in its benchmark range (uniformly, or in the
/// logarithm), then mirrors the values its declaration says may come either way.
fn draw_setting(name: &str, rng: &mut impl Rng) -> Option<EffectSetting> {
    let info = effect(name)?;
    let draws: Vec<Draw> = info
        .parameters
        .iter()
        .map(|p| p.bench)
        .collect::<Option<_>>()?;
    let mut values = Vec::new();
    for d in &draws {
        let u: f64 = rng.random();
        values.push(if d.log_scale {
            d.lo * (d.hi / d.lo).powf(u)
        } else {
            d.lo + u * (d.hi - d.lo)
        });
    }
    for (v, d) in values.iter_mut().zip(&draws) {
        match d.mirror {
            Mirror::None => {}
            Mirror::Negate(p) => {
                if rng.random::<f64>() < p {
                    *v = -*v;
                }
            }
            Mirror::Reciprocal(p) => {
                if rng.random::<f64>() < p {
                    *v = 1.0 / *v;
                }
            }
        }
    }
    EffectSetting::new(info, values).ok()
}

/// What a run is made of, before it runs.
#[derive(Debug, Clone)]
struct Plan {
    damper: DamperKind,
    road: &'static str,
    speed_kmh: f64,
    kind: RunKind,
    effects: Vec<EffectSetting>,
    quantise: Option<f64>,
    noise_in_loop: bool,
}

fn plan(seed: u64) -> Plan {
    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    let u: f64 = rng.random();
    let damper = if u < 0.45 {
        DamperKind::Mrd
    } else if u < 0.8 {
        DamperKind::Fd
    } else {
        DamperKind::Passive
    };
    let road = if rng.random::<f64>() < 0.5 { "A" } else { "B" };
    let speed_kmh = if rng.random::<f64>() < 0.5 {
        50.0
    } else {
        90.0
    };
    let k: f64 = rng.random();
    let kind = if k < 0.15 {
        RunKind::NoEffect
    } else if k < 0.75 {
        RunKind::OneEffect
    } else if k < 0.85 {
        RunKind::TwoEffects
    } else {
        RunKind::OutsideLibrary
    };
    let pool = drawable(damper);
    let mut effects = Vec::new();
    let mut quantise = None;
    match kind {
        RunKind::NoEffect => {}
        RunKind::OneEffect | RunKind::TwoEffects => {
            let n = if kind == RunKind::TwoEffects { 2 } else { 1 };
            while effects.len() < n {
                let name = pool[rng.random_range(0..pool.len())];
                let clash = effects.iter().any(|e: &EffectSetting| {
                    e.info.name == name
                        // Two effects on one block would be told apart only by luck.
                        || e.info.block == effect(name).map_or(Block::Road, |i| i.block)
                });
                if clash {
                    continue;
                }
                if let Some(s) = draw_setting(name, &mut rng) {
                    effects.push(s);
                }
            }
        }
        RunKind::OutsideLibrary => match rng.random_range(0..3) {
            0 => effects.extend(draw_setting("progressive_spring", &mut rng)),
            1 => effects.extend(draw_setting("tyre_stiffness", &mut rng)),
            _ => quantise = Some(0.05 + 0.15 * rng.random::<f64>()),
        },
    }
    Plan {
        damper,
        road,
        speed_kmh,
        kind,
        effects,
        quantise,
        noise_in_loop: rng.random::<f64>() < 0.5,
    }
}

fn scenario_of(
    p: &Plan,
    seed: u64,
    duration_s: f64,
    effects: &[EffectSetting],
) -> Option<Scenario> {
    let d = p.damper.as_str();
    let mut ov: Vec<(&str, String)> = vec![
        ("damper", format!("damper_type:={d}")),
        ("controller", format!("actuator:={d}")),
        (
            "controller",
            format!(
                "law:={}",
                if p.damper == DamperKind::Passive {
                    "passive"
                } else {
                    "fuzzy"
                }
            ),
        ),
        ("road_generator", format!("profile:={}", p.road)),
        ("road_generator", format!("speed_kmh:={:?}", p.speed_kmh)),
        ("road_generator", format!("seed:={}", seed % 1_000_000)),
        ("quarter_car", format!("duration_s:={duration_s:?}")),
    ];
    for e in effects {
        ov.extend(e.overrides());
    }
    Scenario::load(&default_param_files(), &ov).ok()
}

/// The r.m.s. residual of each channel of the nominal model's block replays (the replays
/// the diagnosis reads) on `records`, after the first second.
fn replay_residuals(
    nominal: &Scenario,
    records: &[dbw_physics::runner::StepRecord],
) -> Vec<(&'static str, f64)> {
    use crate::hypothesis::Hypothesis;
    use crate::replay::StrokeFrom;
    let trace = Trace::from_records(records, nominal.period_s(), "truth");
    let s = Series::of(&trace);
    let range = 0..s.len();
    let blocks = [Block::Drive, Block::Damper, Block::Plant];
    Hypothesis::nominal(nominal)
        .replay(&s, &blocks, StrokeFrom::Hermite, &range)
        .iter()
        .flat_map(|r| r.channels.iter())
        .map(|c| {
            (
                c.name,
                crate::stats::channel_stats(c, &(1000..s.len())).rms_residual,
            )
        })
        .collect()
}

/// Whether the effect in the noise-free `truth` shows in some block's replay by the nominal
/// model by more than twice what the sensors' noise alone leaves there (`noisy_nominal`:
/// the same replays on a measured run without the effect): whether it acts at all.
fn acts(
    nominal: &Scenario,
    truth: &[dbw_physics::runner::StepRecord],
    noisy_nominal: &[dbw_physics::runner::StepRecord],
) -> bool {
    let floor = replay_residuals(nominal, noisy_nominal);
    replay_residuals(nominal, truth).iter().any(|(name, r)| {
        floor
            .iter()
            .find(|(n, _)| n == name)
            .is_some_and(|(_, f)| *r > 2.0 * f)
    })
}

fn hidden_of(e: &EffectSetting) -> Hidden {
    Hidden {
        effect: e.info.name.to_string(),
        block: e.info.block,
        parameters: e
            .info
            .parameters
            .iter()
            .zip(&e.values)
            .map(|(p, v)| (p.name.to_string(), *v))
            .collect(),
    }
}

/// A benchmark run made but not yet diagnosed: its truth and its measured records.
#[derive(Debug, Clone)]
pub struct MadeRun {
    plan: Plan,
    /// The nominal model the diagnosis is given.
    pub nominal: Scenario,
    /// The measured-like records.
    pub records: Vec<dbw_physics::runner::StepRecord>,
    /// What was hidden, for a person (not for the diagnosis).
    pub hidden: Vec<Hidden>,
}

/// Runs one benchmark run.
pub fn run_one(
    index: usize,
    seed: u64,
    duration_s: f64,
    noise: &SensorNoise,
    threads: usize,
) -> Option<RunResult> {
    let made = make_run(seed, duration_s, noise)?;
    let trace = Trace::from_records(&made.records, made.nominal.period_s(), "benchmark");
    let diag_opts = Options {
        threads,
        ..Options::default()
    };
    let parts = Parts::split(
        Series::of(&trace),
        diag_opts.holdout_fraction,
        diag_opts.warmup_s,
    );
    let d = diagnose(&made.nominal, &parts, &diag_opts);
    Some(score(index, seed, &made.plan, &d))
}

/// Makes the measured-like run of `seed` (its scenario, effects and noise drawn from it).
pub fn make_run(seed: u64, duration_s: f64, noise: &SensorNoise) -> Option<MadeRun> {
    let mut p = plan(seed);
    let nominal_sc = scenario_of(&p, seed, duration_s, &[])?;
    let mut opts = MeasuredOptions::new(*noise, seed ^ 0x5eed);
    opts.noise_in_loop = p.noise_in_loop;
    if let Some(q) = p.quantise {
        opts.quantised.push(("sprung_acceleration_m_s2".into(), q));
    }
    // Redraw an effect that does not act (at most a few times, then make it a no-effect
    // run, which is what it is).
    let mut attempt = 0u64;
    let measured = loop {
        let truth = scenario_of(&p, seed, duration_s, &p.effects)?;
        let recs = make_measured(&truth, &opts).ok()?;
        if p.effects.is_empty() {
            break recs;
        }
        let clean = MeasuredOptions {
            noise: SensorNoise::none(),
            noise_in_loop: false,
            quantised: Vec::new(),
            ..opts.clone()
        };
        let truth_clean = make_measured(&truth, &clean).ok()?;
        let nominal_noisy = make_measured(&nominal_sc, &opts).ok()?;
        if acts(&nominal_sc, &truth_clean, &nominal_noisy) {
            break recs;
        }
        attempt += 1;
        let mut rng = ChaCha20Rng::seed_from_u64(seed.wrapping_add(7919 * attempt));
        if attempt > 4 {
            p.kind = RunKind::NoEffect;
            p.effects.clear();
            continue;
        }
        let pool = drawable(p.damper);
        let kept: Vec<EffectSetting> = p.effects.iter().skip(1).cloned().collect();
        let fresh = loop {
            let name = pool[rng.random_range(0..pool.len())];
            if kept
                .iter()
                .any(|k| k.info.block == effect(name).map_or(Block::Road, |i| i.block))
            {
                continue;
            }
            if p.kind == RunKind::OutsideLibrary {
                break p.effects[0].clone();
            }
            if let Some(s) = draw_setting(name, &mut rng) {
                break s;
            }
        };
        if p.kind == RunKind::OutsideLibrary {
            // A spring or tyre change that does not act at its drawn size: redraw the size.
            if let Some(s) = draw_setting(fresh.info.name, &mut rng) {
                p.effects[0] = s;
            }
        } else {
            p.effects = std::iter::once(fresh).chain(kept).collect();
        }
    };
    let hidden = p.effects.iter().map(hidden_of).collect();
    Some(MadeRun {
        plan: p,
        nominal: nominal_sc,
        records: measured,
        hidden,
    })
}

fn score(index: usize, seed: u64, p: &Plan, d: &Diagnosis) -> RunResult {
    let hidden: Vec<Hidden> = p.effects.iter().map(hidden_of).collect();
    let found: Vec<Hidden> = d.chosen.iter().map(hidden_of).collect();
    let library = matches!(p.kind, RunKind::OneEffect | RunKind::TwoEffects);
    let block_right = library.then(|| {
        d.located_block
            .is_some_and(|b| hidden.iter().any(|h| h.block == b))
    });
    let effect_right = library.then(|| {
        found
            .first()
            .is_some_and(|f| hidden.iter().any(|h| h.effect == f.effect))
    });
    let mut errors = Vec::new();
    let mut covered = Vec::new();
    for h in &hidden {
        if let Some(k) = found.iter().position(|f| f.effect == h.effect) {
            let f = &found[k];
            let ses = d.chosen_standard_errors.get(k);
            for (i, ((_, tv), (_, fv))) in h.parameters.iter().zip(&f.parameters).enumerate() {
                errors.push(((fv - tv) / tv).abs());
                let se = ses.and_then(|s| s.get(i).copied().flatten());
                covered.push(se.is_some_and(|se| (fv - tv).abs() <= 1.959_964 * se));
            }
        }
    }
    let size_error = (!errors.is_empty()).then(|| errors.iter().copied().fold(0.0, f64::max));
    RunResult {
        run: index,
        seed,
        damper: p.damper,
        road: p.road.to_string(),
        speed_kmh: p.speed_kmh,
        noise_in_loop: p.noise_in_loop,
        kind: p.kind,
        hidden: if let Some(q) = p.quantise {
            vec![Hidden {
                effect: "quantised_accelerometer".into(),
                block: Block::Sensors,
                parameters: vec![("step_m_s2".into(), q)],
            }]
        } else {
            hidden
        },
        status: d.verdict.status,
        located_block: d.located_block,
        found,
        block_right,
        effect_right,
        size_error,
        covered,
        shrink: library.then_some(d.shrink.fraction),
        wall_s: d.wall_s,
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// What a benchmark is: the settings all its runs share. An array task writes them beside
/// its run, so that a reduction can tell results that belong together from a mixture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchmarkSettings {
    /// Its runs (run i has seed `seed + i`).
    pub runs: usize,
    /// Its seed.
    pub seed: u64,
    /// Simulated time of each run [s].
    pub duration_s: f64,
    /// The sensor noise, as given (`default`, `none` or a file).
    pub noise: String,
}

/// One run of a benchmark, as an array task writes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskResult {
    /// The benchmark it is a run of.
    pub benchmark: BenchmarkSettings,
    /// The run.
    pub result: RunResult,
}

/// Why the results of array tasks do not make one benchmark.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CollectError {
    /// No result at all.
    #[error("no run result")]
    Empty,
    /// Results of two benchmarks.
    #[error(
        "run {run} belongs to another benchmark ({found:?}) than run {first_run} ({expected:?})"
    )]
    Mixed {
        /// The first result's run.
        first_run: usize,
        /// Its benchmark.
        expected: BenchmarkSettings,
        /// The run that differs.
        run: usize,
        /// Its benchmark.
        found: BenchmarkSettings,
    },
    /// A run given twice.
    #[error("run {run} has two results")]
    Duplicate {
        /// The run.
        run: usize,
    },
    /// A run outside the benchmark.
    #[error("run {run} lies outside a benchmark of {runs} runs")]
    OutOfRange {
        /// The run.
        run: usize,
        /// The benchmark's runs.
        runs: usize,
    },
    /// Runs without a result: scores over the rest would be of another benchmark.
    #[error("{} of {runs} runs have no result (runs {})", missing.len(), list(missing))]
    Missing {
        /// The runs missing.
        missing: Vec<usize>,
        /// The benchmark's runs.
        runs: usize,
    },
}

fn list(runs: &[usize]) -> String {
    let shown: Vec<String> = runs.iter().take(20).map(|r| r.to_string()).collect();
    if runs.len() > shown.len() {
        format!("{}, ...", shown.join(", "))
    } else {
        shown.join(", ")
    }
}

/// The runs of one benchmark from its array tasks' results, in run order; an error unless
/// they are every run of one benchmark, once each.
pub fn collect_runs(
    results: Vec<TaskResult>,
) -> Result<(BenchmarkSettings, Vec<RunResult>), CollectError> {
    let Some(first) = results.first() else {
        return Err(CollectError::Empty);
    };
    let settings = first.benchmark.clone();
    let first_run = first.result.run;
    let mut slots: Vec<Option<RunResult>> = vec![None; settings.runs];
    for t in results {
        if t.benchmark != settings {
            return Err(CollectError::Mixed {
                first_run,
                expected: settings,
                run: t.result.run,
                found: t.benchmark,
            });
        }
        let run = t.result.run;
        let Some(slot) = slots.get_mut(run) else {
            return Err(CollectError::OutOfRange {
                run,
                runs: settings.runs,
            });
        };
        if slot.is_some() {
            return Err(CollectError::Duplicate { run });
        }
        *slot = Some(t.result);
    }
    let missing: Vec<usize> = (0..settings.runs).filter(|&i| slots[i].is_none()).collect();
    if !missing.is_empty() {
        return Err(CollectError::Missing {
            missing,
            runs: settings.runs,
        });
    }
    Ok((settings, slots.into_iter().flatten().collect()))
}

/// The scores of `runs`.
pub fn scores(runs: &[RunResult], wall_s: f64) -> Scores {
    let share = |f: &dyn Fn(&RunResult) -> Option<bool>| {
        let v: Vec<bool> = runs.iter().filter_map(f).collect();
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().filter(|b| **b).count() as f64 / v.len() as f64
        }
    };
    let kinds = [
        RunKind::NoEffect,
        RunKind::OneEffect,
        RunKind::TwoEffects,
        RunKind::OutsideLibrary,
    ]
    .into_iter()
    .map(|k| (k, runs.iter().filter(|r| r.kind == k).count()))
    .collect();
    Scores {
        runs: runs.len(),
        block_accuracy: share(&|r| r.block_right),
        effect_top1: share(&|r| r.effect_right),
        median_size_error: median(runs.iter().filter_map(|r| r.size_error).collect()),
        interval_coverage: {
            let all: Vec<bool> = runs
                .iter()
                .flat_map(|r| r.covered.iter().copied())
                .collect();
            if all.is_empty() {
                f64::NAN
            } else {
                all.iter().filter(|c| **c).count() as f64 / all.len() as f64
            }
        },
        median_shrink: median(runs.iter().filter_map(|r| r.shrink).collect()),
        false_alarms: share(&|r| (r.kind == RunKind::NoEffect).then(|| r.status != Status::None)),
        unexplained_outside_library: share(&|r| {
            (r.kind == RunKind::OutsideLibrary).then(|| r.status == Status::Unexplained)
        }),
        partial_outside_library: share(&|r| {
            (r.kind == RunKind::OutsideLibrary).then(|| r.status == Status::Partial)
        }),
        explained_outside_library: share(&|r| {
            (r.kind == RunKind::OutsideLibrary).then(|| r.status == Status::Explained)
        }),
        kinds,
        median_wall_s: median(runs.iter().map(|r| r.wall_s).collect()),
        wall_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pools the benchmark draws from. A change of pool changes the run every seed
    /// draws (and so every figure measured with it): it must be a deliberate edit here.
    /// The registry kept the pools of the hand-written lists; `current_exponent` and
    /// `inner_dashpot` joined the MRD's, `backlash` the FD's.
    #[test]
    fn the_draw_pools_are_the_ones_the_benchmark_was_scored_on() {
        let shared = [
            "mount_compliance",
            "seal_friction",
            "thermal_fade",
            "payload",
            "bump_stop",
            "tyre_lift_off",
            "tyre_damping",
            "accel_lowpass",
            "accel_bias",
            "state_delay",
        ];
        let with = |extra: &[&'static str]| -> Vec<&'static str> {
            shared
                .iter()
                .copied()
                .chain(extra.iter().copied())
                .collect()
        };
        assert_eq!(
            drawable(DamperKind::Mrd),
            with(&[
                "command_delay",
                "coil_lag",
                "coil_slew_limit",
                "magnetic_saturation",
                "current_exponent",
                "inner_dashpot",
                "asymmetric_damping"
            ])
        );
        assert_eq!(
            drawable(DamperKind::Fd),
            with(&["command_delay", "nonlinear_hydraulics", "backlash"])
        );
        assert_eq!(drawable(DamperKind::Passive), with(&["asymmetric_damping"]));
    }

    #[test]
    fn a_draw_lies_in_its_benchmark_range_and_mirrors_as_declared() {
        let mut rng = ChaCha20Rng::seed_from_u64(7);
        let (mut inverted, mut negated) = (0, 0);
        for _ in 0..400 {
            let a = draw_setting("asymmetric_damping", &mut rng).expect("drawn");
            let r = a.values[0];
            assert!((1.3..=2.5).contains(&r) || (1.0 / 2.5..=1.0 / 1.3).contains(&r));
            inverted += usize::from(r < 1.0);
            let b = draw_setting("accel_bias", &mut rng).expect("drawn");
            assert!((0.1..=0.5).contains(&b.values[0].abs()));
            negated += usize::from(b.values[0] < 0.0);
        }
        // 0.4 and 0.5 of 400, within five standard deviations.
        assert!((160i32 - inverted as i32).abs() < 50, "{inverted}");
        assert!((200i32 - negated as i32).abs() < 50, "{negated}");
        // An effect without a benchmark range is never drawn.
        assert!(draw_setting("yield_saturation", &mut rng).is_none());
    }

    fn task(run: usize, runs: usize, seed: u64) -> TaskResult {
        TaskResult {
            benchmark: BenchmarkSettings {
                runs,
                seed,
                duration_s: 60.0,
                noise: "default".into(),
            },
            result: RunResult {
                run,
                seed: seed + run as u64,
                damper: DamperKind::Mrd,
                road: "C".into(),
                speed_kmh: 72.0,
                noise_in_loop: false,
                kind: RunKind::NoEffect,
                hidden: Vec::new(),
                status: Status::None,
                located_block: None,
                found: Vec::new(),
                block_right: None,
                effect_right: None,
                size_error: None,
                covered: Vec::new(),
                shrink: None,
                wall_s: 1.0,
            },
        }
    }

    #[test]
    fn the_tasks_results_make_their_benchmark_in_run_order_whatever_order_they_come_in() {
        let (settings, runs) =
            collect_runs(vec![task(2, 3, 5), task(0, 3, 5), task(1, 3, 5)]).expect("complete");
        assert_eq!(settings.runs, 3);
        assert_eq!(runs.iter().map(|r| r.run).collect::<Vec<_>>(), [0, 1, 2]);
        // A result survives its JSON file.
        let t = task(1, 3, 5);
        let back: TaskResult =
            serde_json::from_str(&serde_json::to_string(&t).expect("written")).expect("read");
        assert_eq!(back, t);
    }

    #[test]
    fn results_that_are_not_one_whole_benchmark_are_refused_with_what_is_wrong() {
        assert_eq!(collect_runs(Vec::new()), Err(CollectError::Empty));
        assert_eq!(
            collect_runs(vec![task(0, 4, 5), task(2, 4, 5)]),
            Err(CollectError::Missing {
                missing: vec![1, 3],
                runs: 4
            })
        );
        assert_eq!(
            collect_runs(vec![task(0, 2, 5), task(0, 2, 5)]),
            Err(CollectError::Duplicate { run: 0 })
        );
        assert_eq!(
            collect_runs(vec![task(0, 2, 5), task(2, 2, 5)]),
            Err(CollectError::OutOfRange { run: 2, runs: 2 })
        );
        let mixed = collect_runs(vec![task(0, 2, 5), task(1, 2, 6)]);
        assert!(
            matches!(
                mixed,
                Err(CollectError::Mixed {
                    run: 1,
                    first_run: 0,
                    ..
                })
            ),
            "{mixed:?}"
        );
        let text = CollectError::Missing {
            missing: vec![1, 3],
            runs: 4,
        }
        .to_string();
        assert_eq!(text, "2 of 4 runs have no result (runs 1, 3)");
    }
}
