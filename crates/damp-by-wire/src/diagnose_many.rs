//! `diagnose-many`: many bags as one study (the reduction: `dbw_diagnose::study`).
//!
//! In process it diagnoses the bags on the machine's cores and reduces them; on a cluster
//! each array task diagnoses one bag (`--task N --results DIR`) and a dependent job reduces
//! the directory (`--from-results DIR`) to the same study, byte for byte.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use dbw_diagnose::study::{BagResult, Study, reduce};

use crate::diagnose_cmd::{DiagnoseModelArgs, diagnose_bag};

/// Flags of `diagnose-many`.
#[derive(Debug, Clone, Args)]
pub struct DiagnoseManyArgs {
    /// The bags: rosbag2 bag directories (or their metadata.yaml) or .mcap files.
    pub bags: Vec<PathBuf>,
    /// A list of bags, one per line: its path, then `key=value` metadata fields (a line
    /// starting with `#` is a comment; a relative path is read from the list's directory).
    #[arg(long)]
    pub list: Option<PathBuf>,
    /// Metadata of one bag, NAME:KEY=VALUE (NAME: the bag's file name); repeatable.
    #[arg(long = "meta", value_name = "NAME:KEY=VALUE")]
    pub meta: Vec<String>,
    /// The model and the search, as `diagnose`'s.
    #[command(flatten)]
    pub model: DiagnoseModelArgs,
    /// Bags diagnosed at once [default: the machine's cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Threads each bag's diagnosis fits its candidates on [default: the cores over
    /// --threads, at least 1]. Results do not depend on it.
    #[arg(long = "threads-per-bag")]
    pub threads_per_bag: Option<usize>,
    /// Diagnose only the bag at this place of the list (0-based, as a Slurm array's
    /// SLURM_ARRAY_TASK_ID with --array=0-(N-1)); needs --results.
    #[arg(long)]
    pub task: Option<usize>,
    /// Write each bag's result (NNNNN-NAME.json) into this directory.
    #[arg(long)]
    pub results: Option<PathBuf>,
    /// Reduce the results a previous run (or a cluster's array tasks) wrote in DIR.
    #[arg(long = "from-results", conflicts_with_all = ["bags", "list", "task"])]
    pub from_results: Option<PathBuf>,
    /// Write the study (study.json, study.txt, effects-by-bag.svg, bags/NAME/) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the study as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// One bag of the study.
#[derive(Debug, Clone)]
struct Entry {
    index: usize,
    name: String,
    path: PathBuf,
    meta: BTreeMap<String, String>,
}

fn name_of(path: &Path) -> String {
    let p = if path.file_name().is_some_and(|f| f == "metadata.yaml") {
        path.parent().unwrap_or(path)
    } else {
        path
    };
    let stem = p.file_stem().or_else(|| p.file_name());
    stem.map_or_else(
        || path.display().to_string(),
        |s| s.to_string_lossy().into_owned(),
    )
}

fn parse_fields(fields: &[&str], origin: &str) -> Result<BTreeMap<String, String>> {
    let mut meta = BTreeMap::new();
    for f in fields {
        let Some((k, v)) = f.split_once('=') else {
            bail!("{origin}: `{f}`: expected key=value");
        };
        if k.is_empty() {
            bail!("{origin}: `{f}`: the key is empty");
        }
        meta.insert(k.to_string(), v.to_string());
    }
    Ok(meta)
}

/// The study's bags: the positional ones, then the list's, with their metadata.
fn entries(args: &DiagnoseManyArgs) -> Result<Vec<Entry>> {
    let mut raw: Vec<(PathBuf, BTreeMap<String, String>)> = args
        .bags
        .iter()
        .map(|b| (b.clone(), BTreeMap::new()))
        .collect();
    if let Some(list) = &args.list {
        let text = std::fs::read_to_string(list)
            .with_context(|| format!("reading the list {}", list.display()))?;
        let base = list.parent().unwrap_or(Path::new("."));
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = line.split_whitespace().collect();
            let path = PathBuf::from(fields[0]);
            let path = if path.is_relative() {
                base.join(path)
            } else {
                path
            };
            let meta = parse_fields(&fields[1..], &format!("{}:{}", list.display(), n + 1))?;
            raw.push((path, meta));
        }
    }
    if raw.is_empty() {
        bail!("no bag: give bags, --list FILE or --from-results DIR");
    }
    let mut out: Vec<Entry> = Vec::new();
    for (index, (path, meta)) in raw.into_iter().enumerate() {
        let base = name_of(&path);
        let name = if out.iter().any(|e| e.name == base) {
            format!("{base}#{index}")
        } else {
            base
        };
        out.push(Entry {
            index,
            name,
            path,
            meta,
        });
    }
    for m in &args.meta {
        let Some((name, field)) = m.split_once(':') else {
            bail!("--meta {m}: expected NAME:KEY=VALUE");
        };
        let Some(e) = out.iter_mut().find(|e| e.name == name) else {
            bail!(
                "--meta {m}: no bag named `{name}` (the bags: {})",
                out.iter()
                    .map(|e| e.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        };
        e.meta
            .extend(parse_fields(&[field], &format!("--meta {m}"))?);
    }
    Ok(out)
}

fn result_file(dir: &Path, r: &BagResult) -> PathBuf {
    let safe: String = r
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    dir.join(format!("{:05}-{safe}.json", r.index))
}

/// Writes `text` to `path` whole or not at all (a temporary file renamed into place).
pub(crate) fn write_whole(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension(format!("partial-{}", std::process::id()));
    std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming {}", tmp.display()))
}

/// One bag diagnosed into its result (its report written into `report_dir` when given).
fn diagnose_entry(
    model: &DiagnoseModelArgs,
    e: &Entry,
    report_dir: Option<&Path>,
    threads: usize,
) -> BagResult {
    let outcome = diagnose_bag(model, &e.path, None, true, Some(threads)).and_then(|d| {
        if let Some(dir) = report_dir {
            dbw_diagnose::report::write_dir(
                &dir.join(&e.name),
                &d.diagnosis,
                &d.scenario,
                &d.parts,
                &d.value,
                &d.text,
            )?;
        }
        Ok(d.value)
    });
    let (diagnosis, error) = match outcome {
        Ok(v) => (Some(v), None),
        Err(err) => (None, Some(format!("{err:#}"))),
    };
    BagResult {
        index: e.index,
        name: e.name.clone(),
        path: e.path.display().to_string(),
        meta: e.meta.clone(),
        diagnosis,
        error,
    }
}

/// Every `.json` result file of `dir`, in file-name order, read as `T` (`name`: the names
/// they should have, and `what`: what they should be, for the errors).
pub(crate) fn read_results_as<T: serde::de::DeserializeOwned>(
    dir: &Path,
    name: &str,
    what: &str,
) -> Result<Vec<T>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading the results directory {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    if files.is_empty() {
        bail!("{}: no result file ({name})", dir.display());
    }
    files
        .iter()
        .map(|f| {
            let text =
                std::fs::read_to_string(f).with_context(|| format!("reading {}", f.display()))?;
            serde_json::from_str(&text).with_context(|| format!("{}: not {what}", f.display()))
        })
        .collect()
}

fn read_results(dir: &Path) -> Result<Vec<BagResult>> {
    read_results_as(dir, "NNNNN-NAME.json", "a diagnose-many result")
}

/// The study's effect × bag plot: the share of each bag's held-out gap each effect removed.
fn effects_plot(path: &Path, study: &Study) -> Result<()> {
    let effects: Vec<&str> = study.effects.iter().map(|e| e.effect.as_str()).collect();
    if effects.is_empty() {
        return Ok(());
    }
    let groups: Vec<(String, Vec<f64>)> = study
        .bags
        .iter()
        .map(|b| {
            let name = b["name"].as_str().unwrap_or("?").to_string();
            let kept = b["diagnosis"]["verdict"]["effects"].as_array();
            let values = effects
                .iter()
                .map(|e| {
                    kept.and_then(|k| k.iter().find(|x| x["effect"] == *e))
                        .and_then(|x| x["removed_fraction"].as_f64())
                        .map_or(0.0, |f| 100.0 * f)
                })
                .collect();
            (name, values)
        })
        .collect();
    dbw_diagnose::plot::bars(
        path,
        "Effects kept per bag: share of its held-out gap each removes",
        "held-out gap removed [%]",
        &effects,
        &groups,
    )?;
    Ok(())
}

/// `diagnose-many`.
pub fn run(args: &DiagnoseManyArgs) -> Result<()> {
    let started = Instant::now();
    // A misspelled effect fails here, before any bag (or any array task) runs.
    crate::diagnose_cmd::effects_of(&args.model.effects, false)?;
    // The output directory is filled under a temporary name and renamed at the end:
    // nothing is half-written.
    let staging = args.out.as_ref().map(|o| {
        o.with_file_name(format!(
            ".{}.partial-{}",
            o.file_name()
                .map_or_else(|| "study".into(), |f| f.to_string_lossy().into_owned()),
            std::process::id()
        ))
    });
    if let Some(s) = &staging {
        std::fs::create_dir_all(s.join("bags"))
            .with_context(|| format!("creating {}", s.display()))?;
    }
    let results: Vec<BagResult> = if let Some(dir) = &args.from_results {
        let results = read_results(dir)?;
        if let Some(s) = &staging {
            for r in &results {
                if let Some(d) = &r.diagnosis {
                    let bag_dir = s.join("bags").join(&r.name);
                    std::fs::create_dir_all(&bag_dir)?;
                    write_whole(
                        &bag_dir.join("diagnosis.json"),
                        &serde_json::to_string_pretty(d)?,
                    )?;
                }
            }
        }
        results
    } else {
        let all = entries(args)?;
        let chosen: Vec<Entry> = match args.task {
            Some(t) => {
                let Some(e) = all.get(t) else {
                    bail!(
                        "--task {t}: the list has {} bags (0 to {})",
                        all.len(),
                        all.len().saturating_sub(1)
                    );
                };
                if args.results.is_none() {
                    bail!("--task needs --results DIR, where the reduction reads it");
                }
                vec![e.clone()]
            }
            None => all,
        };
        if let Some(dir) = &args.results {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let threads = args.threads.unwrap_or(cores).clamp(1, chosen.len().max(1));
        let per_bag = args.threads_per_bag.unwrap_or(cores / threads).max(1);
        let next = AtomicUsize::new(0);
        let done: Mutex<Vec<BagResult>> = Mutex::new(Vec::new());
        let report_dir = staging.as_ref().map(|s| s.join("bags"));
        let write_error: Mutex<Option<anyhow::Error>> = Mutex::new(None);
        std::thread::scope(|scope| {
            for _ in 0..threads {
                scope.spawn(|| {
                    loop {
                        let k = next.fetch_add(1, Ordering::SeqCst);
                        let Some(e) = chosen.get(k) else { break };
                        let r = diagnose_entry(&args.model, e, report_dir.as_deref(), per_bag);
                        eprintln!(
                            "diagnose-many: {} {}",
                            r.name,
                            r.error.as_deref().map_or_else(
                                || r.diagnosis.as_ref().map_or(String::new(), |d| {
                                    d["verdict"]["status"].as_str().unwrap_or("").to_string()
                                }),
                                |err| format!("failed: {err}")
                            )
                        );
                        if let Some(dir) = &args.results {
                            let written = serde_json::to_string_pretty(&r)
                                .map_err(anyhow::Error::from)
                                .and_then(|t| write_whole(&result_file(dir, &r), &t));
                            if let Err(err) = written
                                && let Ok(mut slot) = write_error.lock()
                            {
                                slot.get_or_insert(err);
                            }
                        }
                        // A poisoned lock means another worker panicked: its panic ends the scope.
                        if let Ok(mut d) = done.lock() {
                            d.push(r);
                        }
                    }
                });
            }
        });
        if let Some(err) = write_error.into_inner().ok().flatten() {
            return Err(err);
        }
        let results = done
            .into_inner()
            .map_err(|_| anyhow::anyhow!("a worker panicked"))?;
        if args.task.is_some() {
            if let Some(s) = &staging {
                std::fs::remove_dir_all(s).ok();
            }
            let r = &results[0];
            if let Some(err) = &r.error {
                eprintln!("diagnose-many: {}: written with its error: {err}", r.name);
            }
            return Ok(());
        }
        let secs = started.elapsed().as_secs_f64();
        eprintln!(
            "diagnose-many: {} bags in {secs:.1} s on {threads} threads ({:.2} bags per minute)",
            results.len(),
            60.0 * results.len() as f64 / secs.max(1e-9)
        );
        results
    };
    let study = reduce(&results);
    let json = serde_json::to_string(&study)?;
    let text = dbw_diagnose::study::text(&study);
    if let (Some(s), Some(out)) = (&staging, &args.out) {
        write_whole(
            &s.join("study.json"),
            &serde_json::to_string_pretty(&study)?,
        )?;
        write_whole(&s.join("study.txt"), &text)?;
        effects_plot(&s.join("effects-by-bag.svg"), &study)?;
        if out.exists() {
            std::fs::remove_dir_all(out).with_context(|| format!("replacing {}", out.display()))?;
        }
        std::fs::rename(s, out).with_context(|| format!("writing {}", out.display()))?;
    }
    if args.json {
        println!("{json}");
    } else {
        print!("{text}");
    }
    Ok(())
}
