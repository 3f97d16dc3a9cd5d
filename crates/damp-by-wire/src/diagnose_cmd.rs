//! `damp-by-wire make-measured` and `damp-by-wire diagnose`: measured-like bags from the
//! model with hidden effects, and the sim-to-real diagnosis of any bag (the work is
//! dbw-diagnose's; this parses, loads and prints).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use dbw_bag::run::{RunBagOptions, read_trace, write_run};
use dbw_diagnose::diagnose::{Options, Parts, diagnose_with};
use dbw_diagnose::measured::{MeasuredOptions, make_measured};
use dbw_diagnose::report;
use dbw_diagnose::series::Series;
use dbw_physics::effects::{CATALOGUE, EffectInfo, Library, effect, parse_effect_spec};
use dbw_physics::measurement::SensorNoise;
use dbw_physics::params::{DamperKind, node};
use dbw_physics::runner::Scenario;
use dbw_physics::sensor_set::SensorSet;

use crate::scenario_args::{ScenarioArgs, default_params_dir};

/// Flags of `make-measured`.
#[derive(Debug, Clone, Args)]
pub struct MakeMeasuredArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// An effect in the truth, NAME[:PARAM=VALUE,...] (units of the library); repeatable.
    #[arg(long = "effect", value_name = "NAME[:PARAM=VALUE,...]")]
    pub effects: Vec<String>,
    /// Sensor noise: `default` (params/sensor-noise.yaml), `none`, or a YAML file of the
    /// same keys.
    #[arg(long, default_value = "default")]
    pub noise: String,
    /// Seed of the sensor noise [default: the road seed + 1].
    #[arg(long = "noise-seed")]
    pub noise_seed: Option<u64>,
    /// The controller sees the noisy car state (sensors in the loop) instead of the noise
    /// being the logger's only.
    #[arg(long = "noise-in-loop")]
    pub noise_in_loop: bool,
    /// Plant-damper exchanges per control period of the truth: 10 for a continuous car,
    /// 1 for what the lockstep graph computes.
    #[arg(long, default_value_t = dbw_diagnose::measured::CONTINUOUS_EXCHANGES)]
    pub exchanges: u32,
    /// A car-state field logged quantised, FIELD=STEP (e.g.
    /// sprung_acceleration_m_s2=0.05); repeatable.
    #[arg(long = "quantise", value_name = "FIELD=STEP")]
    pub quantise: Vec<String>,
    /// The graph's namespace in the bag.
    #[arg(long, default_value = "/")]
    pub namespace: String,
    /// The topics to write, comma-separated (road_profile, car_state, damper_command,
    /// damper_state, /clock) [default: all of them]: a car that logs fewer.
    #[arg(long, value_delimiter = ',')]
    pub topics: Vec<String>,
    /// The sensor set the bag is written with: `full` (every field the graph publishes)
    /// or `production` (no road profile; NaN in the fields a production car does not
    /// measure: the absolute displacements and velocities, the tyre deflection, the
    /// suspension velocity, the damper force; docs/diagnosis.md).
    #[arg(long, default_value = "full", value_parser = parse_sensor_set)]
    pub sensors: SensorSet,
    /// The bag directory to write (must not exist, or be empty).
    #[arg(long)]
    pub out: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn parse_sensor_set(text: &str) -> std::result::Result<SensorSet, String> {
    SensorSet::parse(text).ok_or_else(|| {
        format!(
            "unknown sensor set `{text}`; the sets are {}",
            SensorSet::ALL.map(|s| s.as_str()).join(", ")
        )
    })
}

/// The sensor noise of `--noise`.
pub fn noise_of(text: &str) -> Result<SensorNoise> {
    Ok(match text {
        "none" => SensorNoise::none(),
        "default" => SensorNoise::from_file(&default_params_dir().join("sensor-noise.yaml"))?,
        file => SensorNoise::from_file(&PathBuf::from(file))?,
    })
}

/// `make-measured`.
pub fn make_measured_cmd(args: &MakeMeasuredArgs) -> Result<()> {
    let mut overrides = args.scenario.overrides()?;
    let mut specs = Vec::new();
    for text in &args.effects {
        let s = parse_effect_spec(text).with_context(|| format!("--effect `{text}`"))?;
        overrides.extend(s.overrides());
        specs.push(s);
    }
    let borrowed: Vec<(&str, String)> = overrides.iter().map(|(n, t)| (*n, t.clone())).collect();
    let truth = Scenario::load(&args.scenario.files(), &borrowed)
        .context("the truth's parameters (with the effects)")?;
    let mut opts = MeasuredOptions::new(
        noise_of(&args.noise)?,
        args.noise_seed.unwrap_or(truth.road.seed.wrapping_add(1)),
    );
    opts.noise_in_loop = args.noise_in_loop;
    opts.exchanges = args.exchanges.max(1);
    for q in &args.quantise {
        let (field, step) = q
            .split_once('=')
            .with_context(|| format!("--quantise `{q}`: expected FIELD=STEP"))?;
        let step: f64 = step
            .parse()
            .with_context(|| format!("--quantise `{q}`: STEP is not a number"))?;
        if !(step > 0.0 && step.is_finite()) {
            bail!("--quantise `{q}`: STEP must be positive");
        }
        opts.quantised.push((field.to_string(), step));
    }
    let topics = if args.topics.is_empty() {
        None
    } else {
        Some(
            args.topics
                .iter()
                .map(|t| {
                    dbw_msgs::topics::GraphTopic::parse(t).with_context(|| {
                        format!(
                            "--topics: unknown topic `{t}`; the graph's are road_profile, car_state, damper_command, damper_state, /clock"
                        )
                    })
                })
                .collect::<Result<Vec<_>>>()?,
        )
    };
    let mut records = make_measured(&truth, &opts)?;
    for r in &mut records {
        args.sensors.blank_state(&mut r.state);
        args.sensors.blank_damper(&mut r.damper);
    }
    let topics = if args.sensors.records_road() {
        topics
    } else {
        let all = topics.unwrap_or_else(|| dbw_msgs::topics::GraphTopic::ALL.to_vec());
        Some(
            all.into_iter()
                .filter(|t| *t != dbw_msgs::topics::GraphTopic::Road)
                .collect(),
        )
    };
    let mut custom = std::collections::BTreeMap::new();
    // Only what a car's logger would know: nothing of the truth's effects.
    custom.insert(
        "control_period_s".to_string(),
        format!("{:?}", truth.period_s()),
    );
    custom.insert(
        "writer".to_string(),
        "damp-by-wire make-measured".to_string(),
    );
    let summary = write_run(
        &args.out,
        &records,
        truth.period_s(),
        &RunBagOptions {
            namespace: args.namespace.clone(),
            custom_data: custom,
            topics,
            command_delay_steps: u64::from(truth.simulation.command_delay_steps),
            ..Default::default()
        },
    )?;
    let messages: u64 = summary.counts.values().sum();
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "bag": args.out.display().to_string(),
                "messages": messages,
                "steps": records.len(),
                "effects": specs.iter().map(|s| serde_json::json!({
                    "effect": s.info.name, "block": s.info.block,
                    "parameters": s.info.parameters.iter().zip(&s.values).map(|(p, v)| (p.name.to_string(), serde_json::json!(v))).collect::<serde_json::Map<_, _>>(),
                })).collect::<Vec<_>>(),
                "noise": args.noise,
                "noise_in_loop": args.noise_in_loop,
                "exchanges": opts.exchanges,
                "damper": truth.damper.damper_type.as_str(),
            })
        );
    } else {
        println!(
            "wrote {} ({} steps, {messages} messages): {} damper, {} controller, effects: {}; noise {}{}",
            args.out.display(),
            records.len(),
            truth.damper.damper_type.as_str(),
            truth.controller.law.as_str(),
            if specs.is_empty() {
                "none".to_string()
            } else {
                specs
                    .iter()
                    .map(|s| s.spec())
                    .collect::<Vec<_>>()
                    .join(", ")
            },
            args.noise,
            if args.noise_in_loop {
                " (in the loop)"
            } else {
                ""
            }
        );
    }
    Ok(())
}

/// The model and search flags of `diagnose`, shared with `diagnose-many`.
#[derive(Debug, Clone, Args)]
pub struct DiagnoseModelArgs {
    /// Extra parameter files of the model, read after the project's own.
    #[arg(long, num_args = 1..)]
    pub params: Vec<PathBuf>,
    /// One parameter override of the model, NODE.KEY:=VALUE; repeatable.
    #[arg(long = "set", value_name = "NODE.KEY:=VALUE")]
    pub set: Vec<String>,
    /// The share of the run held out at its end for judging.
    #[arg(long, default_value_t = 0.3)]
    pub holdout: f64,
    /// The effects that may be tried, comma-separated [default: the whole library].
    #[arg(long, value_delimiter = ',')]
    pub effects: Vec<String>,
    /// The most effects found one after another.
    #[arg(long = "max-effects", default_value_t = 2)]
    pub max_effects: usize,
    /// The graph's namespace in the bag [default: wherever its topics are].
    #[arg(long)]
    pub namespace: Option<String>,
}

/// Flags of `diagnose`.
#[derive(Debug, Clone, Args)]
pub struct DiagnoseArgs {
    /// The measured run: a rosbag2 bag directory (or its metadata.yaml), or an .mcap file.
    pub bag: PathBuf,
    /// The model and the search.
    #[command(flatten)]
    pub model: DiagnoseModelArgs,
    /// A second run to judge on (then the first is all training).
    #[arg(long = "holdout-bag")]
    pub holdout_bag: Option<PathBuf>,
    /// Write a report (plots, report.md, diagnosis.json) into this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write a parameter file with the effects found (for simulate and sim.sh --params).
    #[arg(long = "params-out")]
    pub params_out: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// The library's effects named in `names` (all of the vehicle library when empty).
pub fn effects_of(names: &[String], bench: bool) -> Result<Option<Vec<&'static EffectInfo>>> {
    if names.is_empty() {
        return Ok(None);
    }
    let mut out = Vec::new();
    for n in names.iter().map(|s| s.trim()).filter(|s| !s.is_empty()) {
        let info = effect(n).with_context(|| {
            format!(
                "--effects: unknown effect `{n}`; the library has: {}",
                CATALOGUE
                    .iter()
                    .filter(|e| e.library != Library::OutsideLibrary)
                    .map(|e| e.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?;
        let usable = if bench {
            info.library.for_bench()
        } else {
            info.library.for_vehicle()
        };
        if !usable {
            bail!(
                "--effects: `{n}` is not in the {} library",
                if bench { "bench" } else { "vehicle" }
            );
        }
        out.push(info);
    }
    Ok(Some(out))
}

/// One bag diagnosed: the diagnosis, its `--json` object and its text, with the model and
/// the parts it was judged on (for a report).
pub struct Diagnosed {
    /// The diagnosis.
    pub diagnosis: dbw_diagnose::Diagnosis,
    /// As `--json` prints it.
    pub value: serde_json::Value,
    /// As the text report prints it.
    pub text: String,
    /// The model.
    pub scenario: Scenario,
    /// The run's parts.
    pub parts: Parts,
    /// Where the parameters came from.
    pub scenario_args: ScenarioArgs,
}

/// Diagnoses `bag` (judged on `holdout_bag` when given) against the model of `model`;
/// `quiet` hides the progress bar; `threads` fit its candidates at once [default: the
/// machine's cores].
pub fn diagnose_bag(
    model: &DiagnoseModelArgs,
    bag: &std::path::Path,
    holdout_bag: Option<&std::path::Path>,
    quiet: bool,
    threads: Option<usize>,
) -> Result<Diagnosed> {
    if !(0.05..=0.9).contains(&model.holdout) {
        bail!(
            "--holdout {}: expected a share between 0.05 and 0.9",
            model.holdout
        );
    }
    let allowed = effects_of(&model.effects, false)?;
    let run = read_trace(bag, model.namespace.as_deref())
        .with_context(|| format!("reading {}", bag.display()))?;
    let hold = match holdout_bag {
        Some(b) => Some(
            read_trace(b, model.namespace.as_deref())
                .with_context(|| format!("reading {}", b.display()))?,
        ),
        None => None,
    };
    let series = Series::of(&run.trace);
    let kind = series.kind.or_else(|| {
        series
            .command_kind
            .iter()
            .flatten()
            .next()
            .map(|k| match k {
                dbw_physics::signals::CommandKind::Current => DamperKind::Mrd,
                dbw_physics::signals::CommandKind::Pressure => DamperKind::Fd,
                dbw_physics::signals::CommandKind::None => DamperKind::Passive,
            })
    });
    let Some(kind) = kind else {
        bail!(
            "{}: neither damper_state nor damper_command says which damper the run had",
            bag.display()
        );
    };
    if series.len() < 2000 {
        bail!(
            "{}: {} steps ({:.1} s) is too short to diagnose; it takes at least 2000",
            bag.display(),
            series.len(),
            run.trace.duration_s()
        );
    }
    // The model: the project's parameters and the user's, with the run's damper.
    let scenario_args = ScenarioArgs {
        damper: Some(kind.as_str().to_string()),
        controller: None,
        road: None,
        speed_kmh: None,
        duration_s: Some(run.trace.duration_s()),
        seed: None,
        params: model.params.clone(),
        no_default_params: false,
        params_dir: None,
        set: model.set.clone(),
    };
    let mut overrides = scenario_args.overrides()?;
    // The run's damper with the controller law of the parameter files (not the damper's
    // default one), and the run's period.
    overrides.retain(|(n, t)| !(*n == node::CONTROLLER && t.starts_with("law:=")));
    if kind == DamperKind::Passive {
        overrides.push((node::CONTROLLER, "law:=passive".to_string()));
    }
    overrides.push((
        node::PLANT,
        format!("control_period_s:={:?}", run.trace.period_s),
    ));
    let borrowed: Vec<(&str, String)> = overrides.iter().map(|(n, t)| (*n, t.clone())).collect();
    let scenario = Scenario::load(&scenario_args.files(), &borrowed)?;
    let defaults = Options::default();
    let opts = Options {
        holdout_fraction: model.holdout,
        effects: allowed,
        max_effects: model.max_effects,
        threads: threads.unwrap_or(defaults.threads).max(1),
        ..defaults
    };
    let parts = match &hold {
        Some(h) => Parts::two_runs(series, Series::of(&h.trace), opts.warmup_s),
        None => Parts::split(series, opts.holdout_fraction, opts.warmup_s),
    };
    let bar = crate::progress::Bar::stages("diagnose", quiet);
    let mut d = diagnose_with(&scenario, &parts, &opts, &bar);
    bar.finish();
    d.notes
        .extend(run.notes.iter().map(|n| format!("bag: {n}")));
    let source = bag.display().to_string();
    let hold_source = holdout_bag.map(|p| p.display().to_string());
    let value = report::json(&d, &source, hold_source.as_deref());
    let text = report::text(&d, &source);
    Ok(Diagnosed {
        diagnosis: d,
        value,
        text,
        scenario,
        parts,
        scenario_args,
    })
}

/// `diagnose`.
pub fn diagnose_cmd(args: &DiagnoseArgs) -> Result<()> {
    let Diagnosed {
        diagnosis: d,
        value,
        text,
        scenario,
        parts,
        scenario_args,
    } = diagnose_bag(
        &args.model,
        &args.bag,
        args.holdout_bag.as_deref(),
        args.json,
        None,
    )?;
    let source = args.bag.display().to_string();
    if let Some(path) = &args.params_out {
        if d.chosen.is_empty() {
            eprintln!(
                "damp-by-wire: no effect found ({}): {} not written",
                d.verdict.status,
                path.display()
            );
        } else {
            let graph_ok = d.chosen.iter().all(|e| e.info.name != "state_delay");
            let header = vec![
                format!("Effects found by `damp-by-wire diagnose {}`.", source),
                format!("Verdict: {}.", d.verdict.reason),
                if graph_ok {
                    "Read after the project's files: simulate --params FILE, sim.sh --params FILE."
                        .to_string()
                } else {
                    // The graph's damper strokes on car_state (docs/diagnosis.md, "Limits").
                    "Read after the project's files: simulate --params FILE (not sim.sh: the \
                     graph refuses state_delay)."
                        .to_string()
                },
            ];
            let body = report::params_file(&d.chosen, &d.chosen_standard_errors, &header);
            report::write_params_file(path, &body, &scenario_args.files())?;
        }
    }
    if let Some(dir) = &args.out {
        report::write_dir(dir, &d, &scenario, &parts, &value, &text)?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&value)?);
    } else {
        print!("{text}");
    }
    Ok(())
}

/// Flags of `diagnose-benchmark`.
#[derive(Debug, Clone, Args)]
pub struct BenchmarkArgs {
    /// Runs.
    #[arg(long, default_value_t = 100)]
    pub runs: usize,
    /// The benchmark's seed: run i uses seed + i.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Simulated time of each run [s].
    #[arg(long = "duration-s", default_value_t = 60.0)]
    pub duration_s: f64,
    /// Sensor noise: `default`, `none` or a file (as make-measured).
    #[arg(long, default_value = "default")]
    pub noise: String,
    /// Threads (runs in parallel).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Write run RUN's measured bag into --keep (to reproduce it with diagnose) and stop.
    #[arg(long = "only")]
    pub only: Option<usize>,
    /// The bag directory for --only.
    #[arg(long = "keep")]
    pub keep: Option<PathBuf>,
    /// Run only run N of the benchmark (0-based, as a Slurm array's SLURM_ARRAY_TASK_ID
    /// with --array=0-(RUNS-1)) and write its result; needs --results.
    #[arg(long, conflicts_with = "only")]
    pub task: Option<usize>,
    /// Write each run's result (run-NNNNN.json, with the benchmark's settings) into this
    /// directory.
    #[arg(long)]
    pub results: Option<PathBuf>,
    /// Score the results a previous run (or a cluster's array tasks) wrote in DIR: every
    /// run of one benchmark, once each.
    #[arg(long = "from-results", conflicts_with_all = ["only", "task", "results"])]
    pub from_results: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn run_result_file(dir: &std::path::Path, run: usize) -> PathBuf {
    dir.join(format!("run-{run:05}.json"))
}

/// `diagnose-benchmark`.
pub fn benchmark_cmd(args: &BenchmarkArgs) -> Result<()> {
    use dbw_diagnose::benchmark::{BenchmarkSettings, TaskResult, collect_runs, run_one, scores};
    if args.runs == 0 {
        bail!("--runs must be at least 1");
    }
    if !(args.duration_s >= 10.0 && args.duration_s.is_finite()) {
        bail!(
            "--duration-s {}: a run needs at least 10 s",
            args.duration_s
        );
    }
    let noise = noise_of(&args.noise)?;
    if let Some(run) = args.only {
        let dir = args
            .keep
            .as_ref()
            .context("--only RUN needs --keep DIR for its bag")?;
        let seed = args.seed.wrapping_add(run as u64);
        let made = dbw_diagnose::benchmark::make_run(seed, args.duration_s, &noise)
            .context("the run could not be made")?;
        write_run(
            dir,
            &made.records,
            made.nominal.period_s(),
            &RunBagOptions {
                namespace: "/".into(),
                custom_data: [(
                    "control_period_s".to_string(),
                    format!("{:?}", made.nominal.period_s()),
                )]
                .into_iter()
                .collect(),
                command_delay_steps: u64::from(made.nominal.simulation.command_delay_steps),
                ..Default::default()
            },
        )?;
        println!(
            "wrote run {run} (seed {seed}) to {}: {} damper, {} road, {} km/h; hidden: {}",
            dir.display(),
            made.nominal.damper.damper_type.as_str(),
            made.nominal.road.profile.as_str(),
            made.nominal.road.speed_kmh,
            serde_json::to_string(&made.hidden)?
        );
        return Ok(());
    }
    let settings = BenchmarkSettings {
        runs: args.runs,
        seed: args.seed,
        duration_s: args.duration_s,
        noise: args.noise.clone(),
    };
    if let Some(dir) = &args.from_results {
        let tasks: Vec<TaskResult> = crate::diagnose_many::read_results_as(
            dir,
            "run-NNNNN.json",
            "a diagnose-benchmark run result",
        )?;
        let (settings, runs) =
            collect_runs(tasks).with_context(|| format!("the results in {}", dir.display()))?;
        // No wall time spans the tasks: the benchmark's is the sum of its diagnoses'.
        let s = scores(&runs, runs.iter().map(|r| r.wall_s).sum());
        let how = format!(
            "seed {}, {} s each; scored from the results in {} (wall: the sum of the runs' diagnoses)",
            settings.seed,
            settings.duration_s,
            dir.display()
        );
        return print_benchmark(&runs, &s, &how, args.json);
    }
    let chosen: Vec<usize> = match args.task {
        Some(t) => {
            if t >= args.runs {
                bail!(
                    "--task {t}: the benchmark has {} runs (0 to {})",
                    args.runs,
                    args.runs - 1
                );
            }
            if args.results.is_none() {
                bail!("--task needs --results DIR, where --from-results reads it");
            }
            vec![t]
        }
        None => (0..args.runs).collect(),
    };
    if let Some(dir) = &args.results {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let started = std::time::Instant::now();
    let bar = crate::progress::Bar::new(
        "diagnosing benchmark runs",
        chosen.len() as u64,
        "runs",
        args.json || args.task.is_some(),
    );
    let results = dbw_ident::optim::par_map(&chosen, args.threads.max(1), |&i| {
        let r = run_one(
            i,
            args.seed.wrapping_add(i as u64),
            args.duration_s,
            &noise,
            1,
        );
        bar.inc(1);
        r
    });
    bar.finish();
    let failed = results.iter().filter(|r| r.is_none()).count();
    let runs: Vec<_> = results.into_iter().flatten().collect();
    if failed > 0 {
        bail!("{failed} benchmark runs could not be made (their truth did not load or run)");
    }
    if let Some(dir) = &args.results {
        for r in &runs {
            let task = TaskResult {
                benchmark: settings.clone(),
                result: r.clone(),
            };
            crate::diagnose_many::write_whole(
                &run_result_file(dir, r.run),
                &serde_json::to_string_pretty(&task)?,
            )?;
        }
    }
    if let Some(t) = args.task {
        eprintln!(
            "diagnose-benchmark: run {t} (seed {}) written to {}",
            args.seed.wrapping_add(t as u64),
            run_result_file(
                args.results.as_deref().unwrap_or(std::path::Path::new(".")),
                t
            )
            .display()
        );
        return Ok(());
    }
    let s = scores(&runs, started.elapsed().as_secs_f64());
    let how = format!(
        "seed {}, {} s each; {:.0} s wall on {} threads",
        args.seed, args.duration_s, s.wall_s, args.threads
    );
    print_benchmark(&runs, &s, &how, args.json)
}

/// Prints a benchmark's runs and scores (`how`: where they come from), as a table or one
/// JSON object.
fn print_benchmark(
    runs: &[dbw_diagnose::benchmark::RunResult],
    s: &dbw_diagnose::benchmark::Scores,
    how: &str,
    json: bool,
) -> Result<()> {
    if json {
        println!(
            "{}",
            serde_json::to_string(&serde_json::json!({"scores": s, "runs": runs}))?
        );
        return Ok(());
    }
    println!(
        "{:>4} {:<8} {:<4} {:>4} {:<16} {:<48} {:<12} {:<9} {:<40} {:>6} {:>6}",
        "run",
        "damper",
        "road",
        "km/h",
        "kind",
        "hidden",
        "status",
        "block",
        "found",
        "size",
        "shrink"
    );
    let fmt = |h: &[dbw_diagnose::benchmark::Hidden]| -> String {
        h.iter()
            .map(|e| {
                let p: Vec<String> = e
                    .parameters
                    .iter()
                    .map(|(_, v)| format!("{v:.3e}"))
                    .collect();
                format!("{}({})", e.effect, p.join(","))
            })
            .collect::<Vec<_>>()
            .join(" + ")
    };
    for r in runs {
        println!(
            "{:>4} {:<8} {:<4} {:>4.0} {:<16} {:<48} {:<12} {:<9} {:<40} {:>6} {:>6}",
            r.run,
            r.damper.as_str(),
            r.road,
            r.speed_kmh,
            format!("{:?}", r.kind),
            fmt(&r.hidden),
            r.status,
            r.located_block.map_or("-".to_string(), |b| b.to_string()),
            fmt(&r.found),
            r.size_error
                .map_or("-".into(), |e| format!("{:.1}%", 100.0 * e)),
            r.shrink
                .map_or("-".into(), |e| format!("{:.0}%", 100.0 * e)),
        );
    }
    println!(
        "\n{} runs ({}), {how}, median diagnosis {:.1} s",
        s.runs,
        s.kinds
            .iter()
            .map(|(k, n)| format!("{n} {k:?}"))
            .collect::<Vec<_>>()
            .join(", "),
        s.median_wall_s
    );
    println!(
        "block accuracy          {:>6.1} %   (target >= 95 %)",
        100.0 * s.block_accuracy
    );
    println!(
        "effect top-1            {:>6.1} %   (target >= 90 %)",
        100.0 * s.effect_top1
    );
    println!(
        "median size error       {:>6.1} %   (target <= 10 %)",
        100.0 * s.median_size_error
    );
    println!(
        "median held-out shrink  {:>6.1} %   (target >= 80 %)",
        100.0 * s.median_shrink
    );
    println!(
        "95 % interval coverage  {:>6.1} %   (target >= 90 %; true parameters of the hidden effects found)",
        100.0 * s.interval_coverage
    );
    println!(
        "false alarms            {:>6.1} %   (target <= 5 %)",
        100.0 * s.false_alarms
    );
    println!(
        "unexplained, outside    {:>6.1} %   (target >= 80 %)",
        100.0 * s.unexplained_outside_library
    );
    Ok(())
}

/// Flags of `diagnose-bench`.
#[derive(Debug, Clone, Args)]
pub struct DiagnoseBenchArgs {
    /// mrd or fd.
    #[arg(long)]
    pub model: String,
    /// The data: the data root, one published data set, or a directory in the generic
    /// bench format [default: DBW_DATA_DIR or the repository's data/].
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Training rule: a preset or a filter (as identify).
    #[arg(long)]
    pub train: Option<String>,
    /// Validation rule: a preset, a filter or `rest`.
    #[arg(long)]
    pub validate: Option<String>,
    /// The effects that may be tried, comma-separated [default: the bench library].
    #[arg(long, value_delimiter = ',')]
    pub effects: Vec<String>,
    /// The most effects kept one after another.
    #[arg(long = "max-effects", default_value_t = 2)]
    pub max_effects: usize,
    /// Write plots and diagnosis.json into this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write a parameter file with the refitted damper and the effects kept.
    #[arg(long = "params-out")]
    pub params_out: Option<PathBuf>,
    /// Seed of the nominal fit's global search.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// `diagnose-bench`.
pub fn diagnose_bench_cmd(args: &DiagnoseBenchArgs) -> Result<()> {
    use dbw_diagnose::bench::{BenchOptions, diagnose_bench_with};
    let family = crate::identify::family_of(&args.model)?;
    let allowed = effects_of(&args.effects, true)?;
    let data = args
        .data
        .clone()
        .unwrap_or_else(dbw_ident::default_data_dir);
    let tests = dbw_ident::generic::load_any(family, &data)
        .with_context(|| format!("loading {}", data.display()))?;
    let param_files = crate::scenario_args::DEFAULT_FILES
        .iter()
        .map(|f| default_params_dir().join(f))
        .collect::<Vec<_>>();
    let opts = BenchOptions {
        family,
        tests,
        train: args.train.clone(),
        validate: args.validate.clone(),
        effects: allowed,
        max_effects: args.max_effects,
        fit: dbw_ident::fit::FitConfig {
            seed: args.seed,
            ..Default::default()
        },
        param_files: param_files.clone(),
    };
    let bar = crate::progress::Bar::stages("diagnose-bench", args.json);
    let d = diagnose_bench_with(&opts, &bar)?;
    bar.finish();
    let value = bench_json(&d);
    if let Some(path) = &args.params_out {
        let model_keys = bench_file_keys(&d, &opts)?;
        let header = vec![
            format!(
                "Refitted damper and effects from `damp-by-wire diagnose-bench --model {}` on {}.",
                args.model,
                data.display()
            ),
            format!("Verdict: {}: {}.", d.status, d.reason),
            "Read after the project's files: simulate --params FILE.".into(),
        ];
        dbw_ident::paramfile::write_and_verify(path, &header, &model_keys, &param_files)?;
    }
    if let Some(dir) = &args.out {
        write_bench_dir(dir, &d, &value)?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&value)?);
    } else {
        print!("{}", bench_text(&d));
    }
    Ok(())
}

fn bench_json(d: &dbw_diagnose::bench::BenchDiagnosis) -> serde_json::Value {
    let params = |f: &dbw_ident::fit::FitResult| -> serde_json::Map<String, serde_json::Value> {
        f.estimates
            .iter()
            .chain(&f.derived)
            .map(|e| (e.name.clone(), serde_json::json!(e.value)))
            .collect()
    };
    let ses = |f: &dbw_ident::fit::FitResult| -> serde_json::Map<String, serde_json::Value> {
        f.estimates
            .iter()
            .chain(&f.derived)
            .map(|e| {
                (
                    e.name.clone(),
                    match (&e.note, e.standard_error) {
                        (Some(note), _) => serde_json::json!(note),
                        (None, se) => serde_json::json!(se),
                    },
                )
            })
            .collect()
    };
    serde_json::json!({
        "model": d.model,
        "train_rule": d.train_rule,
        "validate_rule": d.validate_rule,
        "nominal": {
            "parameters": params(&d.nominal),
            "standard_errors": ses(&d.nominal),
            "tests": d.nominal_tests.iter().map(|m| serde_json::json!({
                "name": m.name, "set": m.set, "nrmse": m.nrmse,
                "peak_force_error": m.peak_force_error, "energy_ratio": m.energy_ratio,
            })).collect::<Vec<_>>(),
            "pattern": d.pattern,
        },
        "candidates": d.candidates,
        "verdict": {
            "status": d.status,
            "reason": d.reason,
            // As the car's verdict: effects are named when they explain the gap or a
            // clear, consistent share of it (partial), with what remains.
            "effects": d.kept,
            "remaining_fraction": d.remaining_fraction,
            "remainder": {
                "pattern": d.remainder_pattern,
                "where": d.remainder_where,
                "sparse_term": d.remainder_sparse_term,
            },
        },
        "final": {"parameters": params(&d.final_fit), "standard_errors": ses(&d.final_fit)},
        "tests": d.tests,
        "validation_nrmse_worst": {"before": d.validation_before.0, "after": d.validation_after.0},
        "validation_nrmse_median": {"before": d.validation_before.1, "after": d.validation_after.1},
        "notes": d.notes,
        "wall_s": d.wall_s,
    })
}

fn bench_text(d: &dbw_diagnose::bench::BenchDiagnosis) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "bench diagnosis, {} model", d.model);
    let _ = writeln!(
        s,
        "  train    {}\n  validate {}",
        d.train_rule, d.validate_rule
    );
    for p in &d.pattern {
        let _ = writeln!(s, "  nominal residual: {p}");
    }
    let _ = writeln!(
        s,
        "\ncandidates, fitted jointly with the nominal parameters on the training tests\n(fit \"screen\": cut short after {} iterations, as it did not lower the validation cost):",
        dbw_diagnose::bench::SCREEN_LM_ITERATIONS
    );
    let _ = writeln!(
        s,
        "  {:<22} {:>5} {:>6} {:>9} {:>9} {:>12}  parameters",
        "effect", "round", "fit", "val worst", "val med", "val cost"
    );
    for c in &d.candidates {
        let _ = writeln!(
            s,
            "  {:<22} {:>5} {:>6} {:>9.4} {:>9.4} {:>5.3}->{:<6.3}  {}{}",
            c.effect,
            c.round,
            if c.joint_fit { "full" } else { "screen" },
            c.validation_nrmse_worst,
            c.validation_nrmse_median,
            c.validation_cost.0,
            c.validation_cost.1,
            dbw_diagnose::report::parameter_list(&c.parameters, &c.standard_errors),
            if c.on_bound {
                " (on a bound)"
            } else if !c.implausible.is_empty() {
                " (implausible)"
            } else {
                ""
            }
        );
    }
    let _ = writeln!(s, "\nverdict: {} — {}", d.status, d.reason);
    for line in d
        .remainder_pattern
        .iter()
        .chain(&dbw_diagnose::remainder::lines(
            d.remainder_where.as_ref(),
            d.remainder_sparse_term.as_ref(),
        ))
    {
        let _ = writeln!(s, "  remains: {line}");
    }
    let w = d
        .tests
        .iter()
        .map(|t| t.name.len())
        .max()
        .unwrap_or(4)
        .max(4);
    let _ = writeln!(
        s,
        "\n{:<w$} {:<9} {:>10} {:>10} {:>8}",
        "test", "set", "NRMSE was", "now", "floor"
    );
    for t in &d.tests {
        let _ = writeln!(
            s,
            "{:<w$} {:<9} {:>10.4} {:>10.4} {:>8.4}",
            t.name,
            format!("{:?}", t.set).to_lowercase(),
            t.nrmse_before,
            t.nrmse_after,
            t.floor_nrmse
        );
    }
    let _ = writeln!(
        s,
        "validation NRMSE: worst {:.4} -> {:.4}, median {:.4} -> {:.4}",
        d.validation_before.0, d.validation_after.0, d.validation_before.1, d.validation_after.1
    );
    for n in &d.notes {
        let _ = writeln!(s, "note: {n}");
    }
    let _ = writeln!(s, "({:.1} s)", d.wall_s);
    s
}

/// The residual map of `--out`: the validation residual by speed, position, stroke since
/// reversal and drive (rms residual / rms force per bin), and by frequency band against the
/// force's spectrum.
fn remainder_map(dir: &std::path::Path, w: &dbw_diagnose::remainder::Where) -> Result<()> {
    let label = |axis: &str, b: &dbw_diagnose::remainder::Bin, unit: &str| {
        let range = if b.lo == b.hi {
            format!("{}{unit}", b.lo)
        } else if b.hi.is_infinite() {
            format!("> {}{unit}", b.lo)
        } else if b.lo.is_infinite() {
            format!("< {}{unit}", b.hi)
        } else {
            format!("{}-{}{unit}", b.lo, b.hi)
        };
        format!("{axis}\n{range}")
    };
    let mut groups: Vec<(String, Vec<f64>)> = Vec::new();
    for (axis, bins, unit) in [
        ("|v|/peak", &w.speed, ""),
        ("position", &w.position, ""),
        ("since reversal", &w.since_reversal_mm, " mm"),
        ("drive", &w.drive, w.drive_unit),
    ] {
        for b in bins.iter().filter(|b| b.samples > 0) {
            groups.push((label(axis, b, unit), vec![b.nrmse, b.share]));
        }
    }
    dbw_diagnose::plot::bars(
        &dir.join("remainder-map.svg"),
        "Where the validation residual lies (after the kept effects)",
        "rms residual / rms force; share of residual energy",
        &[
            "rms residual / rms force (all samples)",
            "share of the residual energy",
        ],
        &groups,
    )?;
    let bands: Vec<(String, Vec<f64>)> = w
        .frequency
        .iter()
        .map(|b| {
            (
                if b.hi_hz.is_infinite() {
                    format!("> {} Hz", b.lo_hz)
                } else {
                    format!("{}-{} Hz", b.lo_hz, b.hi_hz)
                },
                vec![b.residual_share, b.force_share],
            )
        })
        .collect();
    dbw_diagnose::plot::bars(
        &dir.join("remainder-spectrum.svg"),
        "The validation residual's spectrum against the force's",
        "share of the energy",
        &["residual", "measured force"],
        &bands,
    )?;
    Ok(())
}

/// Time windows of a record (test `k`): measured force, nominal, with the effects, and the
/// residual, over 2 s where the residual is largest and 2 s at the record's middle.
fn record_windows(
    dir: &std::path::Path,
    d: &dbw_diagnose::bench::BenchDiagnosis,
    k: usize,
) -> Result<()> {
    use dbw_diagnose::plot::{Curve, curves};
    let t = &d.test_data[k];
    let from = t.warmup_samples();
    let n = t.len().min(d.forces_after[k].len());
    if n <= from + 2 {
        return Ok(());
    }
    let dt = (t.time_s[n - 1] - t.time_s[from]) / (n - 1 - from) as f64;
    let half = ((1.0 / dt.max(1e-9)) as usize).max(1);
    let worst = (from..n)
        .max_by(|a, b| {
            let r = |i: usize| (d.forces_after[k][i] - t.force_n[i]).abs();
            r(*a).total_cmp(&r(*b))
        })
        .unwrap_or(from);
    for (name, centre) in [("largest-residual", worst), ("middle", (from + n) / 2)] {
        let lo = centre.saturating_sub(half).max(from);
        let hi = (centre + half).min(n);
        let pts = |f: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
            (lo..hi).map(|i| (t.time_s[i], f(i) * 1e-3)).collect()
        };
        let mut cs = vec![
            Curve {
                name: "measured",
                points: pts(&|i| t.force_n[i]),
                dots: true,
            },
            Curve {
                name: "nominal model",
                points: pts(&|i| d.forces_before[k][i]),
                dots: false,
            },
        ];
        if !d.effects.is_empty() {
            cs.push(Curve {
                name: "with the effects",
                points: pts(&|i| d.forces_after[k][i]),
                dots: false,
            });
        }
        cs.push(Curve {
            name: "residual (model - measured)",
            points: pts(&|i| d.forces_after[k][i] - t.force_n[i]),
            dots: false,
        });
        curves(
            &dir.join(format!("worst-record-window-{name}.svg")),
            &format!("{} (validation record), {name} window", t.name),
            "time [s]",
            "force [kN]",
            &cs,
        )?;
    }
    Ok(())
}

fn bench_file_keys(
    d: &dbw_diagnose::bench::BenchDiagnosis,
    opts: &dbw_diagnose::bench::BenchOptions,
) -> Result<Vec<dbw_ident::model::FileKey>> {
    use dbw_ident::data::Family;
    use dbw_ident::model::ForceModel;
    let template = dbw_ident::damper_template(&opts.param_files)?;
    let effects: Vec<&'static dbw_physics::effects::EffectInfo> =
        d.effects.iter().map(|e| e.info).collect();
    let train: Vec<&dbw_ident::data::Test> = d
        .test_data
        .iter()
        .zip(&d.tests)
        .filter(|(_, r)| r.set == dbw_ident::metrics::Side::Train)
        .map(|(t, _)| t)
        .collect();
    Ok(match opts.family {
        Family::Mrd => dbw_ident::mrd::MrdIdent::new(&template.mrd)
            .with_effects(&effects)
            .file_keys(&d.final_fit.params),
        Family::Fd => {
            dbw_ident::fd::FdIdent::new(false, &template.fd, dbw_ident::reference_drive(&train))
                .with_effects(&effects)
                .file_keys(&d.final_fit.params)
        }
    })
}

fn write_bench_dir(
    dir: &std::path::Path,
    d: &dbw_diagnose::bench::BenchDiagnosis,
    value: &serde_json::Value,
) -> Result<()> {
    use dbw_diagnose::plot::{Curve, curves};
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    std::fs::write(
        dir.join("diagnosis.json"),
        serde_json::to_string_pretty(value)?,
    )
    .with_context(|| format!("writing {}", dir.join("diagnosis.json").display()))?;
    if let Some(w) = &d.remainder_where {
        remainder_map(dir, w)?;
    }
    // The worst validation test after the effects, before and after.
    let Some((k, _)) = d
        .tests
        .iter()
        .enumerate()
        .filter(|(_, t)| t.set == dbw_ident::metrics::Side::Validate)
        .max_by(|a, b| a.1.nrmse_before.total_cmp(&b.1.nrmse_before))
    else {
        return Ok(());
    };
    let t = &d.test_data[k];
    let from = t.warmup_samples();
    let pts = |x: &[f64], f: &[f64], xs: f64| -> Vec<(f64, f64)> {
        (from..t.len().min(f.len()))
            .map(|i| (x[i] * xs, f[i] * 1e-3))
            .collect()
    };
    if t.excitation == dbw_ident::data::Excitation::Record {
        // A whole record drawn as one loop is a hairball: time windows instead, where the
        // residual is largest and at the middle.
        record_windows(dir, d, k)?;
    }
    for (name, x, xs, label) in [
        (
            "force-displacement",
            &t.displacement_m,
            1e3,
            "displacement [mm]",
        ),
        ("force-velocity", &t.velocity_m_s, 1e3, "velocity [mm/s]"),
    ] {
        let measured = t.as_measured(&t.force_n);
        let mut cs = vec![
            Curve {
                name: "measured",
                points: pts(x, &measured, xs),
                dots: true,
            },
            Curve {
                name: "nominal model",
                points: pts(x, &d.forces_before[k], xs),
                dots: false,
            },
        ];
        if !d.effects.is_empty() {
            cs.push(Curve {
                name: "with the effects",
                points: pts(x, &d.forces_after[k], xs),
                dots: false,
            });
        }
        curves(
            &dir.join(format!("worst-{name}.svg")),
            &format!(
                "{} (validation): NRMSE {:.3} -> {:.3}",
                t.name, d.tests[k].nrmse_before, d.tests[k].nrmse_after
            ),
            label,
            "force [kN]",
            &cs,
        )?;
    }
    Ok(())
}
