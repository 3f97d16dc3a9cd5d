//! `effects`: the library of unmodelled effects as its declarations give it (the contract
//! of names, parameters and units that `--set`, `make-measured --effect` and the
//! diagnosis's reports use).

use std::io::Write;

use anyhow::Result;
use clap::Args;
use dbw_physics::effects::{CATALOGUE, EffectInfo, Library};
use serde_json::{Value, json};

/// Arguments of `effects`.
#[derive(Debug, Args)]
pub struct EffectsArgs {
    /// Print one JSON array (every field of every declaration).
    #[arg(long)]
    pub json: bool,
}

fn library_name(l: Library) -> &'static str {
    match l {
        Library::Both => "vehicle and bench",
        Library::Vehicle => "vehicle",
        Library::Bench => "bench",
        Library::OutsideLibrary => "outside the library",
    }
}

fn range(lo: f64, hi: f64) -> Value {
    let finite = |v: f64| {
        if v.is_finite() { json!(v) } else { Value::Null }
    };
    json!([finite(lo), finite(hi)])
}

/// One declaration as JSON.
pub fn effect_json(e: &EffectInfo) -> Value {
    json!({
        "effect": e.name,
        "block": e.block.as_str(),
        "node": e.node,
        "dampers": e.dampers.iter().map(|k| k.as_str()).collect::<Vec<_>>(),
        "acts_on": e.acts_on,
        "library": library_name(e.library),
        "separable": e.separable,
        "drawn_by_benchmark": e.drawn,
        "footprint": e.footprint.iter().map(|b| b.as_str()).collect::<Vec<_>>(),
        "definition": e.definition,
        "parameters": e.parameters.iter().map(|p| json!({
            "name": p.name,
            "unit": p.unit,
            "doc": p.doc,
            "valid": range(p.valid_lo, p.valid_hi),
            "fit": range(p.fit_lo, p.fit_hi),
            "fit_log_scale": p.log_scale,
            "benchmark": p.bench.map(|d| json!({
                "range": range(d.lo, d.hi),
                "log_scale": d.log_scale,
            })),
        })).collect::<Vec<_>>(),
    })
}

/// Runs `effects`. A reader that stops early (`| head`) ends it quietly.
pub fn run(args: &EffectsArgs) -> Result<()> {
    match print(args, &mut std::io::stdout().lock()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => Ok(r?),
    }
}

fn print(args: &EffectsArgs, out: &mut impl Write) -> std::io::Result<()> {
    if args.json {
        let all: Vec<Value> = CATALOGUE.iter().map(effect_json).collect();
        return writeln!(out, "{}", serde_json::to_string_pretty(&all)?);
    }
    for e in CATALOGUE {
        let params = if e.parameters.is_empty() {
            "(a switch: enabled: true)".to_string()
        } else {
            e.parameters
                .iter()
                .map(|p| format!("{} [{}]", p.name, p.unit))
                .collect::<Vec<_>>()
                .join(", ")
        };
        writeln!(
            out,
            "{:<22} {:<8} {:<11} {:<20} {params}\n{:<22} {}",
            e.name,
            e.block.as_str(),
            e.node,
            library_name(e.library),
            "",
            e.definition
        )?;
    }
    Ok(())
}
