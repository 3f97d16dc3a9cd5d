//! `damp-by-wire bench-convert`: writes a bench data set (a published one in its own
//! format, or a generic one) in the generic bench format of docs/bench-format.md, so that
//! it can be read, edited or extended as plain CSV. The work is dbw-ident's
//! (`generic::load_any`, `generic::write_generic`); this parses, selects and prints.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use dbw_ident::data::Test;
use dbw_ident::generic;
use dbw_ident::rules::Filter;

/// Flags of `bench-convert`.
#[derive(Debug, Clone, Args)]
pub struct BenchConvertArgs {
    /// mrd or fd.
    #[arg(long)]
    pub model: String,
    /// The data set to convert: the data root (holding utfsm-mr-damper/ and
    /// arts-friction-damper/), one data set's directory, or a generic one [default:
    /// DBW_DATA_DIR or the repository's data/].
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Output directory; it must not exist or be empty.
    #[arg(long)]
    pub out: PathBuf,
    /// Only the tests this filter selects (the filters of `identify --train`), such as
    /// `kind=sine,current_a=0|1` [default: every usable test].
    #[arg(long)]
    pub select: Option<String>,
    /// Write each test as gzip-compressed `<name>.csv.gz` instead of `<name>.csv`.
    #[arg(long)]
    pub gzip: bool,
}

/// `bench-convert`: load, select, write, and say what was written and what was not.
pub fn run(args: &BenchConvertArgs) -> Result<()> {
    let family = crate::identify::family_of(&args.model)?;
    let data = args
        .data
        .clone()
        .unwrap_or_else(dbw_ident::default_data_dir);
    let filter = args
        .select
        .as_deref()
        .map(Filter::parse)
        .transpose()
        .context("--select")?;
    let tests = generic::load_any(family, &data)
        .with_context(|| format!("loading the {} tests of {}", args.model, data.display()))?;
    let selected = |t: &Test| filter.as_ref().is_none_or(|f| f.matches(t));
    // Only what a model can be driven from is worth a file: a test whose drive is unknown
    // would load back as a test without a drive column.
    let (usable, unusable): (Vec<&Test>, Vec<&Test>) = tests
        .iter()
        .filter(|t| t.family == family && selected(t))
        .partition(|t| t.usable());
    if usable.is_empty() {
        bail!(
            "no usable {} test in {}{}",
            args.model,
            data.display(),
            args.select
                .as_deref()
                .map_or(String::new(), |s| format!(" selected by `{s}`"))
        );
    }
    let files = generic::write_generic(&args.out, &usable, args.gzip)
        .with_context(|| format!("writing {}", args.out.display()))?;
    println!(
        "wrote {} tests of {} to {} ({} files)",
        usable.len(),
        data.display(),
        args.out.display(),
        files.len()
    );
    for t in &usable {
        println!("  {:<32} {}", t.name, t.conditions());
    }
    for t in &unusable {
        println!("  skipped {}: {}", t.name, t.conditions());
    }
    Ok(())
}
