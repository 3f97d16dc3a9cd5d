//! Small SVG plots: lines on linear or logarithmic axes, and grouped bars.
//!
//! They are drawn in the workspace's shared plot style ([`dbw_ident::plot`]): each line its
//! own colour and dash pattern (so that one drawn over another leaves it visible), the
//! legend in a strip below the chart, ticks that never print "-0.0".

use std::path::Path;

use anyhow::{Result, anyhow};
use dbw_ident::plot::{Axis, Bars, Drawn, Mark, bars_svg, curves_svg};

/// One named series of (x, y) points.
pub struct Series<'a> {
    /// Legend label.
    pub label: &'a str,
    /// The points.
    pub points: Vec<(f64, f64)>,
}

/// The size of a line plot's chart [px]; the legend strip is added below it.
const LINE_PLOT_SIZE: (u32, u32) = (800, 560);

/// Draws `series` as lines on linear axes into an SVG file.
pub fn line_plot(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series<'_>],
) -> Result<()> {
    lines(path, title, x_label, false, y_label, series)
}

/// Draws `series` as lines into an SVG file with a logarithmic x axis, labelled in the
/// x values' own unit (1, 10, 100 Hz): frequency responses. Every x must be positive.
pub fn line_plot_log_x(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series<'_>],
) -> Result<()> {
    lines(path, title, x_label, true, y_label, series)
}

fn lines(
    path: &Path,
    title: &str,
    x_label: &str,
    x_log: bool,
    y_label: &str,
    series: &[Series<'_>],
) -> Result<()> {
    let drawn: Vec<Drawn<'_>> = series
        .iter()
        .enumerate()
        .map(|(i, s)| Drawn {
            label: s.label,
            points: &s.points,
            mark: Mark::line(i),
        })
        .collect();
    curves_svg(
        path,
        LINE_PLOT_SIZE,
        title,
        Axis {
            label: x_label,
            log: x_log,
        },
        Axis {
            label: y_label,
            log: false,
        },
        &drawn,
    )
    .map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))
}

/// Draws grouped bars into an SVG file: one group per `(label, values)` of `groups` on a
/// categorical x axis, one bar per name of `series` (the legend) in each, side by side.
pub fn bar_plot(
    path: &Path,
    title: &str,
    y_label: &str,
    series: &[&str],
    groups: &[(String, Vec<f64>)],
) -> Result<()> {
    bars_svg(
        path,
        &Bars {
            title,
            y_label,
            series,
            groups,
            reference: None,
        },
    )
    .map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))
}
