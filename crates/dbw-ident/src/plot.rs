//! SVG plots: measured and modelled force against displacement and against velocity per
//! validation test (the analogue of the paper's Figs 6 and 7), and NRMSE per test.

use std::path::Path;

use plotters::prelude::*;

use crate::data::Test;
use crate::error::{IdentError, Result};
use crate::metrics::{Side, TestMetrics};

fn plot_err(path: &Path, e: impl std::fmt::Debug) -> IdentError {
    IdentError::Plot {
        file: path.to_path_buf(),
        message: format!("{e:?}"),
    }
}

fn span(points: &[&[(f64, f64)]]) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for s in points {
        for &(x, y) in s.iter() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    let pad = |lo: f64, hi: f64| {
        let d = (hi - lo).abs().max(1e-9);
        (lo - 0.05 * d, hi + 0.05 * d)
    };
    let (x0, x1) = pad(x0, x1);
    let (y0, y1) = pad(y0, y1);
    (x0, x1, y0, y1)
}

/// Measured (dotted, as the paper draws it) and modelled (solid) curves.
fn two_curves(
    path: &Path,
    title: &str,
    x_label: &str,
    measured: &[(f64, f64)],
    model: &[(f64, f64)],
) -> Result<()> {
    let (x0, x1, y0, y1) = span(&[measured, model]);
    let root = SVGBackend::new(path, (800, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .light_line_style(RGBColor(235, 235, 235))
        .x_labels(10)
        .y_labels(10)
        .x_desc(x_label)
        .y_desc("force [kN]")
        .draw()
        .map_err(|e| plot_err(path, e))?;
    chart
        .draw_series(
            measured
                .iter()
                .map(|&(x, y)| Circle::new((x, y), 1, BLACK.filled())),
        )
        .map_err(|e| plot_err(path, e))?
        .label("measured")
        .legend(|(x, y)| Circle::new((x + 10, y), 2, BLACK.filled()));
    chart
        .draw_series(LineSeries::new(model.iter().copied(), RED.stroke_width(2)))
        .map_err(|e| plot_err(path, e))?
        .label("model")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| plot_err(path, e))?;
    root.present().map_err(|e| plot_err(path, e))?;
    Ok(())
}

/// The samples plotted for a test: the last two nominal cycles of a sinusoid (the loops
/// repeat), the whole record after the warm-up otherwise.
fn plotted_range(test: &Test) -> std::ops::Range<usize> {
    let from = test.warmup_samples();
    let n = test.len();
    match test.excitation {
        crate::data::Excitation::Sinusoid { frequency_hz, .. } => {
            let t_end = test.time_s[n - 1];
            let start = test
                .time_s
                .partition_point(|&t| t < t_end - 2.0 / frequency_hz);
            start.max(from)..n
        }
        crate::data::Excitation::Record => from..n,
    }
}

/// Writes `<stem>-force-displacement.svg` and `<stem>-force-velocity.svg` into `dir` for
/// `test` and its modelled force; returns the two paths.
pub fn loops(
    dir: &Path,
    stem: &str,
    test: &Test,
    model_force: &[f64],
    metrics: &TestMetrics,
) -> Result<[std::path::PathBuf; 2]> {
    let range = plotted_range(test);
    let pts = |xs: &[f64], scale: f64, f: &[f64]| -> Vec<(f64, f64)> {
        range
            .clone()
            .map(|k| (xs[k] * scale, f[k] * 1e-3))
            .collect()
    };
    let title = format!(
        "{} ({}): NRMSE {:.3}",
        test.name, metrics.conditions, metrics.nrmse
    );
    let fd = dir.join(format!("{stem}-force-displacement.svg"));
    two_curves(
        &fd,
        &title,
        "displacement [mm]",
        &pts(&test.displacement_m, 1e3, &test.force_n),
        &pts(&test.displacement_m, 1e3, model_force),
    )?;
    let fv = dir.join(format!("{stem}-force-velocity.svg"));
    two_curves(
        &fv,
        &title,
        "velocity [mm/s]",
        &pts(&test.velocity_m_s, 1e3, &test.force_n),
        &pts(&test.velocity_m_s, 1e3, model_force),
    )?;
    Ok([fd, fv])
}

/// A bar per test of its NRMSE (training blue, validation red) with the target line.
pub fn nrmse_summary(path: &Path, title: &str, metrics: &[TestMetrics], target: f64) -> Result<()> {
    let n = metrics.len().max(1);
    let top = metrics.iter().map(|m| m.nrmse).fold(target, f64::max) * 1.1;
    let root = SVGBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(150)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..n as f64, 0.0..top)
        .map_err(|e| plot_err(path, e))?;
    let names: Vec<String> = metrics.iter().map(|m| m.name.clone()).collect();
    chart
        .configure_mesh()
        .light_line_style(RGBColor(235, 235, 235))
        .disable_x_mesh()
        .x_labels(n)
        .x_label_formatter(&|x| {
            let i = x.floor() as usize;
            names.get(i).cloned().unwrap_or_default()
        })
        .x_label_style(
            ("sans-serif", 11)
                .into_font()
                .transform(FontTransform::Rotate90),
        )
        .y_desc("NRMSE")
        .draw()
        .map_err(|e| plot_err(path, e))?;
    for (side, colour, label) in [
        (Side::Train, BLUE, "training"),
        (Side::Validate, RED, "validation"),
    ] {
        chart
            .draw_series(
                metrics
                    .iter()
                    .enumerate()
                    .filter(|(_, m)| m.set == side)
                    .map(|(i, m)| {
                        Rectangle::new(
                            [(i as f64 + 0.15, 0.0), (i as f64 + 0.85, m.nrmse)],
                            colour.filled(),
                        )
                    }),
            )
            .map_err(|e| plot_err(path, e))?
            .label(label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], colour.filled()));
    }
    chart
        .draw_series(LineSeries::new(
            [(0.0, target), (n as f64, target)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| plot_err(path, e))?
        .label(format!("target {target}"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| plot_err(path, e))?;
    root.present().map_err(|e| plot_err(path, e))?;
    Ok(())
}
