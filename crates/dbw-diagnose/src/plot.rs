//! SVG plots for a person reading a diagnosis: bars (residual per block against its floor,
//! candidates by the share of the gap they remove) and curves (force loops and time traces,
//! measured against the model before and after).
//!
//! They are drawn in the workspace's shared plot style ([`dbw_ident::plot`]): legends in a
//! strip below the chart, ticks that never print "-0.0", one dash pattern per line.

use std::path::Path;

use dbw_ident::plot::{self as style, Axis, Bars, Drawn, Mark};
use plotters::prelude::*;

/// Why a plot could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{file}: cannot draw the plot: {message}")]
pub struct PlotError {
    /// The file.
    pub file: std::path::PathBuf,
    /// What the plotting library said.
    pub message: String,
}

fn err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError {
        file: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// The curve colours of [`curves`], in order: the first (the measurement) black.
pub const PALETTE: [RGBColor; 4] = [
    RGBColor(0, 0, 0),
    RGBColor(200, 40, 40),
    RGBColor(30, 110, 200),
    RGBColor(40, 150, 60),
];

/// Grouped bars: one group per label on a categorical axis, one bar per series name, with
/// a legend below the chart.
pub fn bars(
    path: &Path,
    title: &str,
    y_label: &str,
    series: &[&str],
    groups: &[(String, Vec<f64>)],
) -> Result<(), PlotError> {
    style::bars_svg(
        path,
        &Bars {
            title,
            y_label,
            series,
            groups,
            reference: None,
        },
    )
    .map_err(|e| err(path, e))
}

/// One curve of [`curves`].
pub struct Curve<'a> {
    /// Legend.
    pub name: &'a str,
    /// Points.
    pub points: Vec<(f64, f64)>,
    /// Drawn as dots (measured data) rather than a line.
    pub dots: bool,
}

/// Curves on one pair of axes, the first drawn in black, the others in colour; the lines
/// each with their own dash pattern, so that one drawn over another leaves it visible.
/// Empty curves draw an empty chart on the unit square.
pub fn curves(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve<'_>],
) -> Result<(), PlotError> {
    let mut lines = 0;
    let marks: Vec<Mark> = curves
        .iter()
        .enumerate()
        .map(|(j, c)| {
            let colour = PALETTE[j % PALETTE.len()];
            if c.dots {
                Mark::Dots { colour, radius: 1 }
            } else {
                lines += 1;
                Mark::Line {
                    colour,
                    width: if lines == 1 { 3 } else { 2 },
                    dash: style::dash(lines - 1),
                }
            }
        })
        .collect();
    // Nothing finite to draw: the old behaviour, an empty chart, rather than an error that
    // would lose the rest of a report.
    let any = curves
        .iter()
        .flat_map(|c| &c.points)
        .any(|(x, y)| x.is_finite() && y.is_finite());
    let unit = [(0.0, 0.0), (1.0, 1.0)];
    let drawn: Vec<Drawn<'_>> = if any {
        curves
            .iter()
            .zip(&marks)
            .map(|(c, &mark)| Drawn {
                label: c.name,
                points: &c.points,
                mark,
            })
            .collect()
    } else {
        vec![Drawn {
            label: "no data",
            points: &unit,
            mark: Mark::Line {
                colour: RGBColor(255, 255, 255),
                width: 1,
                dash: None,
            },
        }]
    };
    style::curves_svg(
        path,
        (900, 560),
        title,
        Axis {
            label: x_label,
            log: false,
        },
        Axis {
            label: y_label,
            log: false,
        },
        &drawn,
    )
    .map_err(|e| err(path, e))
}
