//! `damp-by-wire identify`: fits the paper's MRD or FD model to the measured bench data
//! and validates it on held-out tests (the work is dbw-ident's; this parses and prints).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use dbw_ident::data::Family;
use dbw_ident::fit::FitConfig;
use dbw_ident::metrics::Side;
use dbw_ident::{Identification, Options, rules};

use crate::scenario_args::{DEFAULT_FILES, default_params_dir};

/// Flags of `identify`.
#[derive(Debug, Clone, Args)]
pub struct IdentifyArgs {
    /// mrd or fd.
    #[arg(long)]
    pub model: String,
    /// The data root (holding utfsm-mr-damper/ and arts-friction-damper/) or one data set
    /// [default: DBW_DATA_DIR or the repository's data/].
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Training rule: a preset (mrd: current, stroke, earthquake; fd: frequency, tension)
    /// or a filter such as `kind=sine,current_a=0|0.5|1` [default: the first preset].
    #[arg(long)]
    pub train: Option<String>,
    /// Validation rule: a preset, a filter, or `rest` [default: the training preset's
    /// validation side, or `rest` after a filter].
    #[arg(long)]
    pub validate: Option<String>,
    /// Output directory for the parameter file, plots and report.json [default:
    /// build/identify-<model>-<rule>].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Seed of the global search (the same seed gives the same parameters).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Most generations of the differential evolution.
    #[arg(long, default_value_t = FitConfig::default().generations)]
    pub generations: usize,
    /// List the presets and exit.
    #[arg(long = "list-rules")]
    pub list_rules: bool,
}

fn print_report(r: &Identification) {
    println!("model {} | rule {} | seed {}", r.model, r.rule, r.seed);
    println!("  train    {}", r.train_rule);
    println!("  validate {}", r.validate_rule);
    for note in &r.notes {
        println!("  note: {note}");
    }
    // The name column as wide as the longest name: the published data sets' names run
    // to 40 characters.
    let w = r
        .tests
        .iter()
        .map(|m| m.name.len())
        .max()
        .unwrap_or(4)
        .max(4);
    println!(
        "\n{:<w$} {:<8} {:>7} {:>9} {:>10} {:>10} {:>7} {:>7} {:>7}",
        "test", "set", "NRMSE", "peak err", "E meas J", "E model J", "ratio", "lo-v", "hi-v"
    );
    for m in &r.tests {
        println!(
            "{:<w$} {:<8} {:>7.4} {:>+8.1}% {:>10.3} {:>10.3} {:>7.3} {:>7.3} {:>7.3}",
            m.name,
            match m.set {
                Side::Train => "train",
                Side::Validate => "validate",
            },
            m.nrmse,
            100.0 * m.peak_force_error,
            m.energy_measured_j,
            m.energy_model_j,
            m.energy_ratio,
            m.nrmse_low_velocity,
            m.nrmse_high_velocity
        );
    }
    for (label, s) in [
        ("training", &r.train_summary),
        ("validation", &r.validate_summary),
    ] {
        if let Some(s) = s {
            println!(
                "{label}: {} tests, NRMSE worst {:.4} ({}), median {:.4}",
                s.tests, s.worst_nrmse, s.worst_test, s.median_nrmse
            );
        }
    }
    if let Some(met) = r.target_met {
        println!(
            "MRD target (validation NRMSE <= {} on every test): {}",
            dbw_ident::MRD_TARGET_NRMSE,
            if met { "met" } else { "NOT met" }
        );
    }
    println!(
        "\nparameters (standard errors from the Jacobian, residual variance x autocorrelation time {:.0} samples):",
        r.fit.autocorrelation_samples
    );
    for e in r.fit.estimates.iter().chain(&r.fit.derived) {
        let se = match (e.standard_error, &e.note) {
            (Some(s), _) => format!("± {s:.4e}"),
            (None, Some(n)) => n.clone(),
            (None, None) => "no standard error".into(),
        };
        println!("  {:<36} {:>14.6e} {:<10} {}", e.name, e.value, e.unit, se);
    }
    println!("\nresidual pattern:");
    for line in &r.pattern {
        println!("  {line}");
    }
    println!(
        "\nfit: {:.2} s wall; global search over [{}]: {} evaluations in {} generations, cost {:.5}; refinement {} iterations, cost {:.5} (sum of training NRMSE^2)",
        r.fit.wall_s,
        r.fit.searched.join(", "),
        r.fit.global_evaluations,
        r.fit.generations,
        r.fit.global_cost,
        r.fit.refinement_iterations,
        r.fit.cost
    );
    for f in &r.files {
        println!("wrote {}", f.display());
    }
}

/// The damper family of a `--model` flag (identify, diagnose-bench, bench-convert).
pub fn family_of(model: &str) -> Result<Family> {
    match model.to_ascii_lowercase().as_str() {
        "mrd" => Ok(Family::Mrd),
        "fd" => Ok(Family::Fd),
        other => bail!("--model `{other}`: expected mrd or fd"),
    }
}

/// `identify`: run and print.
pub fn run(args: &IdentifyArgs) -> Result<()> {
    let family = family_of(&args.model)?;
    if args.list_rules {
        for p in rules::presets(family) {
            println!(
                "{:<11} {}\n            train    {}\n            validate {}",
                p.name, p.about, p.train, p.validate
            );
        }
        return Ok(());
    }
    let rule_label = args.train.clone().unwrap_or_else(|| {
        rules::presets(family)
            .first()
            .map_or("default".into(), |p| p.name.to_string())
    });
    let out = args.out.clone().unwrap_or_else(|| {
        let safe: String = rule_label
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        // A build directory, never the source tree.
        PathBuf::from("build").join(format!(
            "identify-{}-{safe}",
            args.model.to_ascii_lowercase()
        ))
    });
    let params_dir = default_params_dir();
    let opts = Options {
        family,
        data_dir: args
            .data
            .clone()
            .unwrap_or_else(dbw_ident::default_data_dir),
        train: args.train.clone(),
        validate: args.validate.clone(),
        fit: FitConfig {
            seed: args.seed,
            generations: args.generations,
            ..FitConfig::default()
        },
        out_dir: Some(out),
        base_param_files: DEFAULT_FILES.iter().map(|f| params_dir.join(f)).collect(),
        command_line: std::iter::once("damp-by-wire".to_string())
            .chain(std::env::args().skip(1))
            .collect::<Vec<_>>()
            .join(" "),
    };
    let bar = crate::progress::Bar::stages("identify", args.json);
    let report = dbw_ident::identify_with(&opts, &bar).context("identification failed")?;
    bar.finish();
    if args.json {
        println!("{}", serde_json::to_string(&report.json())?);
    } else {
        print_report(&report);
    }
    Ok(())
}
