//! What a diagnosis tells: the JSON object outside tools read, the text a person reads, the
//! parameter file with the effects found, and a report directory with plots.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use dbw_physics::effects::{Block, EffectSetting};
use dbw_physics::params::node;
use dbw_physics::runner::Scenario;
use serde_json::{Value, json};

use crate::diagnose::{Diagnosis, Parts};
use crate::hypothesis::Hypothesis;
use crate::plot::{self, Curve};

/// Why a report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file or directory could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A plot failed.
    #[error(transparent)]
    Plot(#[from] plot::PlotError),
    /// The parameter file written does not load.
    #[error("{path}: the parameter file written does not load after the project's: {message}")]
    ParamFile {
        /// The file.
        path: PathBuf,
        /// The loader's message.
        message: String,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The JSON object of a diagnosis (the contract of `diagnose --json`).
pub fn json(d: &Diagnosis, source: &str, holdout_source: Option<&str>) -> Value {
    let idx = |s: &crate::closed_loop::IndexSet| {
        json!({
            "comfort_ms2": s.comfort_ms2,
            "road_holding_mm": s.road_holding_mm,
            "travel_mm": s.travel_mm,
            "power_w": s.power_w,
        })
    };
    json!({
        "bag": source,
        "holdout_bag": holdout_source,
        "damper": d.damper.as_str(),
        "train_steps": d.train_steps,
        "holdout_steps": d.holdout_steps,
        "stroke_rebuilt_from": d.stroke_from,
        "identities": d.identities,
        "remainder": d.remainder,
        "sensors": d.sensors,
        "noise": d.noise.iter().map(|n| json!({
            "channel": n.channel, "sigma": n.sigma, "signal_std": n.signal_std,
            "quantisation_step": n.quantisation_step,
        })).collect::<Vec<_>>(),
        "gap": {
            "closed_loop_ran": d.gap.ran,
            "indices": {
                "measured": idx(&d.gap.indices.measured),
                "nominal": idx(&d.gap.indices.model),
            },
            "signals": d.gap.signals,
        },
        "blocks": d.blocks.iter().map(|b| json!({
            "block": b.block,
            "nrmse": b.nrmse,
            "holdout_nrmse": b.holdout_nrmse,
            "floor_nrmse": b.floor_nrmse,
            "chi2": b.chi2,
            "chi2_threshold": b.chi2_threshold,
            "significant": b.significant,
            "channels": b.channels,
            "correlations": b.correlations.iter().map(|(k, v)| json!({"input": k, "r": v})).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "located_block": d.located_block,
        "candidates": d.candidates,
        "verdict": {
            "status": d.verdict.status,
            "effects": d.verdict.effects,
            "reason": d.verdict.reason,
        },
        "shrink": d.shrink,
        "corrected": d.corrected.as_ref().map(|c| json!({
            "indices": {"measured": idx(&c.holdout_indices.measured), "corrected": idx(&c.holdout_indices.model)},
            "signals": c.signals,
        })),
        "notes": d.notes,
        "wall_s": d.wall_s,
    })
}

/// The text a person reads.
pub fn text(d: &Diagnosis, source: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "diagnosis of {source} ({} damper)", d.damper.as_str());
    let _ = writeln!(
        s,
        "  {} training steps, {} held out{}; stroke rebuilt from {}",
        d.train_steps,
        d.holdout_steps,
        if d.holdout_separate {
            " (a second run)"
        } else {
            ""
        },
        d.stroke_from
    );
    let _ = writeln!(
        s,
        "  sensors: {}{}",
        d.sensors.set,
        if d.sensors.unmeasured.is_empty() {
            String::new()
        } else {
            format!(" (not in the record: {})", d.sensors.unmeasured.join(", "))
        }
    );
    for n in &d.sensors.not_replayed {
        let _ = writeln!(
            s,
            "  {} not replayed: it needs {}",
            n.block,
            n.missing.join(", ")
        );
    }
    if !d.gap.ran {
        let _ = writeln!(
            s,
            "  closed loop not run: {}",
            if d.sensors.unmeasured.contains(&"road_profile") {
                "it runs the model on the recorded road, and the record has none"
            } else {
                "the record lacks a channel it needs"
            }
        );
    }
    if d.gap.ran {
        let (m, n) = (&d.gap.indices.measured, &d.gap.indices.model);
        let _ = writeln!(s, "\ngap, closed loop on the recorded road:");
        let _ = writeln!(
            s,
            "  comfort sigma(x1'')   measured {:>8.4} m/s^2   model {:>8.4}",
            m.comfort_ms2, n.comfort_ms2
        );
        let _ = writeln!(
            s,
            "  road holding          measured {:>8.4} mm      model {:>8.4}",
            m.road_holding_mm, n.road_holding_mm
        );
        let _ = writeln!(
            s,
            "  travel                measured {:>8.4} mm      model {:>8.4}",
            m.travel_mm, n.travel_mm
        );
        for g in &d.gap.signals {
            let _ = writeln!(
                s,
                "  {:<38} NRMSE {:>7.4} (floor {:.4})",
                g.channel, g.nrmse, g.floor
            );
        }
    }
    let _ = writeln!(
        s,
        "\nwhere: each block on its recorded inputs (chi2 = residual^2 / floor^2; 1 at the floor)"
    );
    let _ = writeln!(
        s,
        "  {:<11} {:>8} {:>8} {:>8} {:>9} {:>9}  significant",
        "block", "NRMSE", "floor", "held out", "chi2", "threshold"
    );
    for b in &d.blocks {
        let _ = writeln!(
            s,
            "  {:<11} {:>8.4} {:>8.4} {:>8.4} {:>9.3} {:>9.3}  {}",
            b.block.as_str(),
            b.nrmse,
            b.floor_nrmse,
            b.holdout_nrmse,
            b.chi2,
            b.chi2_threshold,
            if b.significant { "yes" } else { "no" }
        );
    }
    if !d.candidates.is_empty() {
        let _ = writeln!(
            s,
            "\nwhich: effects fitted on the training part, judged on the held-out part"
        );
        let _ = writeln!(
            s,
            "  {:<22} {:<8} {:>9} {:>9} {:>9}  parameters",
            "effect", "block", "before", "after", "removes"
        );
        for c in &d.candidates {
            let _ = writeln!(
                s,
                "  {:<22} {:<8} {:>9.4} {:>9.4} {:>8.0}%  {}{}",
                c.effect,
                c.block.as_str(),
                c.holdout_nrmse_before,
                c.holdout_nrmse_after,
                100.0 * c.explained_fraction,
                parameter_list(&c.parameters, &c.standard_errors),
                if c.on_bound {
                    " (on a bound)"
                } else if !c.implausible.is_empty() {
                    " (implausible)"
                } else {
                    ""
                }
            );
        }
    }
    let _ = writeln!(s, "\nverdict: {} — {}", d.verdict.status, d.verdict.reason);
    if let Some(r) = &d.remainder {
        for line in crate::remainder::lines(r.located.as_ref(), r.sparse_term.as_ref()) {
            let _ = writeln!(s, "  the damper's remainder: {line}");
        }
    }
    if let Some(b) = d.located_block {
        let _ = writeln!(s, "  the gap lies in the {b}");
    }
    for e in &d.verdict.effects {
        let _ = writeln!(
            s,
            "  {} ({}): {}",
            e.effect,
            e.block,
            parameter_list(&e.parameters, &e.standard_errors)
        );
    }
    if d.corrected.is_some() && d.gap.ran {
        let _ = writeln!(
            s,
            "\nhow far, closed loop on the held-out part: signal NRMSE {:.4} -> {:.4} (noise floor {:.4}), index gap {:.2}% -> {:.2}%; {:.0}% of the gap above the noise removed",
            d.shrink.holdout_nrmse_before,
            d.shrink.holdout_nrmse_after,
            d.shrink.holdout_nrmse_floor,
            100.0 * d.shrink.index_gap_before,
            100.0 * d.shrink.index_gap_after,
            100.0 * d.shrink.fraction
        );
    }
    for n in &d.notes {
        let _ = writeln!(s, "note: {n}");
    }
    let _ = writeln!(s, "({:.1} s)", d.wall_s);
    s
}

fn yaml_float(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains(['.', 'e', 'E']) || !v.is_finite() {
        s
    } else {
        format!("{s}.0")
    }
}

/// The parameter file that switches `effects` on (with their standard errors in the
/// comments), read after the project's files by `simulate --params` and `sim.sh --params`.
pub fn params_file(
    effects: &[EffectSetting],
    se: &[Vec<Option<f64>>],
    header: &[String],
) -> String {
    let mut out = String::new();
    for h in header {
        let _ = writeln!(out, "# {h}");
    }
    for section in [node::DAMPER, node::PLANT] {
        let here: Vec<(usize, &EffectSetting)> = effects
            .iter()
            .enumerate()
            .filter(|(_, e)| e.info.node == section)
            .collect();
        if here.is_empty() {
            continue;
        }
        let _ = writeln!(out, "{section}:\n  ros__parameters:\n    effects:");
        for (i, e) in here {
            let _ = writeln!(
                out,
                "      # {} ({}): {}.",
                e.info.name, e.info.block, e.info.definition
            );
            let _ = writeln!(out, "      {}:", e.info.name);
            if e.info.parameters.is_empty() {
                let _ = writeln!(out, "        enabled: true");
            }
            for (j, (p, v)) in e.info.parameters.iter().zip(&e.values).enumerate() {
                let err = se
                    .get(i)
                    .and_then(|s| s.get(j).copied().flatten())
                    .map_or("no standard error".to_string(), |x| {
                        format!("standard error {x:.3e}")
                    });
                let _ = writeln!(out, "        # [{}] {}; {err}.", p.unit, p.doc);
                let _ = writeln!(out, "        {}: {}", p.name, yaml_float(*v));
            }
        }
    }
    out
}

/// Writes `text` to `path` and checks that the project's files with it load.
pub fn write_params_file(
    path: &Path,
    text: &str,
    project_files: &[PathBuf],
) -> Result<(), ReportError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
    }
    std::fs::write(path, text).map_err(io(path))?;
    let mut files = project_files.to_vec();
    files.push(path.to_path_buf());
    Scenario::load(&files, &[]).map_err(|e| ReportError::ParamFile {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    Ok(())
}

/// Writes the report directory: `diagnosis.json`, `report.md`, and the plots
/// `blocks.svg`, `candidates.svg`, `traces.svg` and (with a damper force) `force-velocity.svg`.
/// It is written into a sibling temporary directory first and moved into place only when
/// every file is done, so that a failure leaves nothing half written.
pub fn write_dir(
    dir: &Path,
    d: &Diagnosis,
    scenario: &Scenario,
    parts: &Parts,
    json_value: &Value,
    text_report: &str,
) -> Result<Vec<PathBuf>, ReportError> {
    let tmp = dir.with_extension(format!("tmp-{}", std::process::id()));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(io(&tmp))?;
    }
    std::fs::create_dir_all(&tmp).map_err(io(&tmp))?;
    let mut names = vec!["diagnosis.json".to_string(), "report.md".to_string()];
    let json_text = serde_json::to_string_pretty(json_value).unwrap_or_default();
    std::fs::write(tmp.join("diagnosis.json"), json_text).map_err(io(&tmp))?;
    // Residual per block against its floor.
    let groups: Vec<(String, Vec<f64>)> = d
        .blocks
        .iter()
        .map(|b| {
            (
                b.block.as_str().to_string(),
                vec![b.nrmse, b.holdout_nrmse, b.floor_nrmse],
            )
        })
        .collect();
    plot::bars(
        &tmp.join("blocks.svg"),
        "each block on its recorded inputs: residual against its floor",
        "NRMSE",
        &["training", "held out", "floor"],
        &groups,
    )?;
    names.push("blocks.svg".into());
    let cands: Vec<(String, Vec<f64>)> = d
        .candidates
        .iter()
        .map(|c| {
            (
                format!(
                    "{}{}",
                    c.effect,
                    if c.round > 1 {
                        format!(" ({})", c.round)
                    } else {
                        String::new()
                    }
                ),
                vec![c.explained_fraction.max(0.0)],
            )
        })
        .collect();
    if !cands.is_empty() {
        plot::bars(
            &tmp.join("candidates.svg"),
            "candidates: share of the held-out gap each removes",
            "share removed",
            &["held out"],
            &cands,
        )?;
        names.push("candidates.svg".into());
    }
    // The located block's output over two seconds of the held-out part, and the damper's
    // force against its stroke velocity there.
    let nominal = Hypothesis::nominal(scenario);
    let mut corrected = nominal.clone();
    for e in &d.chosen {
        corrected = corrected.with(e.clone());
    }
    let block = d.located_block.map_or(Block::Damper, |b| match b {
        Block::Sensors => Block::Plant,
        b => b,
    });
    let s = &parts.holdout;
    let range = parts.holdout_range.clone();
    let replay_of =
        |h: &Hypothesis, b: Block| h.replay(s, &[b], d.stroke, &range).into_iter().next();
    if let (Some(before), after) = (replay_of(&nominal, block), replay_of(&corrected, block))
        && let Some(ch) = before.channels.first()
    {
        let window = (range.start..(range.start + (2.0 / s.period_s) as usize).min(range.end))
            .collect::<Vec<_>>();
        let pts = |v: &Vec<f64>| {
            window
                .iter()
                .map(|&i| (s.time_s(i), v[i]))
                .collect::<Vec<_>>()
        };
        let mut cs = vec![
            Curve {
                name: "measured",
                points: pts(&ch.measured),
                dots: true,
            },
            Curve {
                name: "nominal model",
                points: pts(&ch.model),
                dots: false,
            },
        ];
        if let Some(a) = after.as_ref().and_then(|a| a.channels.first())
            && !d.chosen.is_empty()
        {
            cs.push(Curve {
                name: "with the effects found",
                points: pts(&a.model),
                dots: false,
            });
        }
        plot::curves(
            &tmp.join("traces.svg"),
            &format!(
                "{} replayed on its recorded inputs (held out)",
                block.as_str()
            ),
            "time [s]",
            &format!("{} [{}]", ch.name, ch.unit),
            &cs,
        )?;
        names.push("traces.svg".into());
    }
    if let Some(before) = replay_of(&nominal, Block::Damper)
        && let Some(ch) = before.channels.first()
    {
        let window: Vec<usize> =
            (range.start..(range.start + (4.0 / s.period_s) as usize).min(range.end)).collect();
        let pts = |v: &Vec<f64>| {
            window
                .iter()
                .map(|&i| (s.deflection_rate[i], v[i] * 1e-3))
                .collect::<Vec<_>>()
        };
        let mut cs = vec![
            Curve {
                name: "measured",
                points: pts(&ch.measured),
                dots: true,
            },
            Curve {
                name: "nominal model",
                points: pts(&ch.model),
                dots: true,
            },
        ];
        if !d.chosen.is_empty()
            && let Some(a) = replay_of(&corrected, Block::Damper)
            && let Some(ac) = a.channels.first()
        {
            cs.push(Curve {
                name: "with the effects found",
                points: pts(&ac.model),
                dots: true,
            });
        }
        plot::curves(
            &tmp.join("force-velocity.svg"),
            "damper force against stroke velocity (4 s held out)",
            "stroke velocity [m/s]",
            "force [kN]",
            &cs,
        )?;
        names.push("force-velocity.svg".into());
    }
    let mut md = String::new();
    let _ = writeln!(md, "# Diagnosis\n\n```\n{text_report}```\n");
    for n in names.iter().filter(|n| n.ends_with(".svg")) {
        let _ = writeln!(md, "![{n}]({n})\n");
    }
    std::fs::write(tmp.join("report.md"), md).map_err(io(&tmp))?;
    if dir.exists() {
        // Into an existing directory, file by file (only the report's own names).
        for n in &names {
            std::fs::rename(tmp.join(n), dir.join(n)).map_err(io(&dir.join(n)))?;
        }
        std::fs::remove_dir_all(&tmp).map_err(io(&tmp))?;
    } else {
        std::fs::rename(&tmp, dir).map_err(io(dir))?;
    }
    Ok(names.into_iter().map(|n| dir.join(n)).collect())
}

/// `name = value ± standard error, ...` of an effect's parameters (the error left out where
/// there is none), as the text reports print them.
pub fn parameter_list(
    values: &serde_json::Map<String, Value>,
    standard_errors: &serde_json::Map<String, Value>,
) -> String {
    values
        .iter()
        .map(|(k, v)| {
            let se = standard_errors
                .get(k)
                .and_then(Value::as_f64)
                .map_or(String::new(), |e| format!(" ± {e:.3e}"));
            format!("{k} = {:.5e}{se}", v.as_f64().unwrap_or(f64::NAN))
        })
        .collect::<Vec<_>>()
        .join(", ")
}
