//! SVG plots: measured and modelled force against displacement and against velocity per
//! validation test (the analogue of the paper's Figs 6 and 7), and NRMSE per test.
//!
//! It also holds the plot style every SVG plot of the workspace shares (this is the lowest
//! crate that draws, so `dbw-diagnose` and the `damp-by-wire` front end draw through it):
//! ticks that never print "-0.0", logarithmic axes labelled in the data's own unit, a
//! colour and a dash pattern per curve so that a curve drawn over another leaves the one
//! under it visible, a frame around the plotting area, legends in a strip below the chart
//! (never over the data), and grouped bars on a categorical axis ([`curves_svg`],
//! [`bars_svg`]).

use std::ops::Range;
use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::data::Test;
use crate::error::{IdentError, Result};
use crate::metrics::{Side, TestMetrics};

// ---------------------------------------------------------------------------------------
// The shared style
// ---------------------------------------------------------------------------------------

/// Why a shared drawing function failed. Each crate turns it into its own error type, with
/// the file name.
#[derive(Debug, thiserror::Error)]
pub enum DrawError {
    /// The data cannot be drawn as asked (nothing finite, a non-positive value on a
    /// logarithmic axis).
    #[error("{0}")]
    Data(String),
    /// plotters or the SVG file failed.
    #[error("{0}")]
    Draw(#[from] DrawingAreaErrorKind<std::io::Error>),
}

/// Series colours in drawing order: the Okabe-Ito palette, told apart also by readers with
/// the common colour-vision deficiencies.
pub const COLOURS: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

/// (dash, gap) in pixels of the n-th line, None for solid. The first line is solid and the
/// later ones, drawn over it, ever more broken: where two curves coincide (a linearised
/// drive and the nonlinear one it approximates) the earlier shows through the later's gaps.
const DASHES: [Option<(u32, u32)>; 4] = [None, Some((12, 6)), Some((3, 5)), Some((20, 5))];

/// The colour of the frame, the axes and the legend's box.
const INK: RGBColor = RGBColor(60, 60, 60);
/// The grid: light enough not to compete with the data.
const GRID: RGBColor = RGBColor(225, 225, 225);
/// The minor grid of a logarithmic axis.
const MINOR_GRID: RGBColor = RGBColor(242, 242, 242);
/// Font size of tick labels and axis descriptions (plotters' unit: the SVG's font-size is
/// this over 1.24).
const LABEL_FONT: u32 = 15;
/// Font size of legend labels.
const LEGEND_FONT: u32 = 15;
/// Height of one legend row [px].
const LEGEND_ROW: u32 = 22;
/// Width of a legend swatch [px].
const SWATCH: i32 = 30;
/// Space between two legend entries of one row [px].
const LEGEND_GAP: i32 = 26;
/// Space around the legend's entries inside its box, and around the box [px].
const LEGEND_PAD: i32 = 8;

/// `value` printed with `decimals` decimals, and "0" for anything that rounds to zero at
/// that precision: formatting prints "-0.0" for a tiny negative (a tick computed as
/// -1e-17), which an axis must never show.
pub fn tick_text(value: f64, decimals: usize) -> String {
    let s = format!("{value:.decimals$}");
    if s.trim_start_matches('-')
        .bytes()
        .all(|b| b == b'0' || b == b'.')
    {
        "0".to_string()
    } else {
        s
    }
}

/// A tick of a logarithmic axis: as many decimals as the value needs (0.05, 0.2, 1, 10,
/// 100), none from 1 up.
pub fn log_tick_text(value: f64) -> String {
    let decimals = if value >= 1.0 || value <= 0.0 {
        0
    } else {
        // 1e-9: log10(0.1) may come out a hair above -1.
        (-value.log10() - 1e-9).ceil().max(0.0) as usize
    };
    tick_text(value, decimals)
}

/// The ticks of one axis: where they are and how they print. The chart is given these
/// values as its key points, so the labels printed are exactly the ones chosen here.
#[derive(Debug, Clone, PartialEq)]
pub struct Ticks {
    values: Vec<f64>,
    minor: Vec<f64>,
    decimals: usize,
    log: bool,
}

impl Ticks {
    /// About `target` ticks on [lo, hi] of a linear axis, a step of 1, 2 or 5 × 10^k apart,
    /// each printed with the step's decimals (so 0.5 and 1.0 step 0.5 print "0.5", "1.0").
    pub fn linear(lo: f64, hi: f64, target: usize) -> Ticks {
        let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        let none = Ticks {
            values: Vec::new(),
            minor: Vec::new(),
            decimals: 0,
            log: false,
        };
        if !(lo.is_finite() && hi.is_finite()) {
            return none;
        }
        let span = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
        let target = target.max(2) as i64;
        // A tick is k · multiple · 10^exponent; dividing by 10^-exponent rather than
        // multiplying by 10^exponent gives 0.3, not 0.30000000000000004.
        let at = |k: i64, multiple: i64, exponent: i32| -> f64 {
            let n = (k * multiple) as f64;
            if exponent >= 0 {
                n * 10f64.powi(exponent)
            } else {
                n / 10f64.powi(-exponent)
            }
        };
        let range_of = |multiple: i64, exponent: i32| {
            let step = at(1, multiple, exponent);
            (
                (lo / step - 1e-9).ceil() as i64,
                (hi / step + 1e-9).floor() as i64,
            )
        };
        // The 1, 2 or 5 × 10^k step whose count of ticks is nearest the target (the
        // coarser on a tie).
        let e0 = (span / target as f64).log10().floor() as i32;
        let mut best: Option<(i64, i64, i32)> = None;
        for exponent in [e0 + 1, e0, e0 - 1] {
            for multiple in [5, 2, 1] {
                let (first, last) = range_of(multiple, exponent);
                let miss = (last - first + 1 - target).abs();
                if best.is_none_or(|b| miss < b.0) {
                    best = Some((miss, multiple, exponent));
                }
            }
        }
        let Some((_, multiple, exponent)) = best else {
            return none;
        };
        let (first, last) = range_of(multiple, exponent);
        if last < first || last - first > 1000 {
            return none;
        }
        Ticks {
            values: (first..=last).map(|k| at(k, multiple, exponent)).collect(),
            minor: Vec::new(),
            decimals: (-exponent).max(0) as usize,
            log: false,
        }
    }

    /// The ticks of a logarithmic axis on [lo, hi] (both positive): the decades in it
    /// (1, 10, 100), or 1, 2 and 5 times the decades where it holds fewer than two. The
    /// other integer multiples of the decades are its minor grid.
    pub fn log(lo: f64, hi: f64) -> Ticks {
        let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        let mut t = Ticks {
            values: Vec::new(),
            minor: Vec::new(),
            decimals: 0,
            log: true,
        };
        if !(lo > 0.0 && hi.is_finite()) {
            return t;
        }
        let (k0, k1) = (lo.log10().floor() as i32 - 1, hi.log10().ceil() as i32 + 1);
        let decade = |k: i32| {
            if k >= 0 {
                10f64.powi(k)
            } else {
                1.0 / 10f64.powi(-k)
            }
        };
        let inside = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9);
        let decades: Vec<f64> = (k0..=k1).map(decade).filter(|&v| inside(v)).collect();
        let majors: &[f64] = if decades.len() >= 2 {
            &[1.0]
        } else {
            &[1.0, 2.0, 5.0]
        };
        for k in k0..=k1 {
            for m in 1..10 {
                let v = m as f64 * decade(k);
                if !inside(v) {
                    continue;
                }
                if majors.contains(&(m as f64)) {
                    t.values.push(v);
                } else {
                    t.minor.push(v);
                }
            }
        }
        t
    }

    /// The tick values, ascending.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// How `value` prints as a tick of this axis.
    pub fn label(&self, value: f64) -> String {
        if self.log {
            log_tick_text(value)
        } else {
            tick_text(value, self.decimals)
        }
    }

    /// The axis on `range` with these ticks as its key points (and the minor grid as its
    /// light lines).
    fn linear_axis(&self, range: Range<f64>) -> Keyed<RangedCoordf64> {
        Keyed {
            inner: range.into(),
            bold: self.values.clone(),
            light: self.minor.clone(),
        }
    }

    /// The same on a logarithmic axis.
    fn log_axis(&self, range: Range<f64>) -> Keyed<LogCoord<f64>> {
        Keyed {
            inner: range.log_scale().into(),
            bold: self.values.clone(),
            light: self.minor.clone(),
        }
    }
}

/// An axis whose key points (ticks and grid lines) are given rather than computed.
/// plotters' own `WithKeyPoints` does this too, but gives an f64 axis no label formatter,
/// so that `configure_mesh` refuses it; the labels here always come from [`Ticks::label`].
struct Keyed<R: Ranged> {
    inner: R,
    bold: Vec<R::ValueType>,
    light: Vec<R::ValueType>,
}

impl<R: Ranged> Ranged for Keyed<R>
where
    R::ValueType: Clone,
{
    type FormatOption = DefaultFormatting;
    type ValueType = R::ValueType;

    fn map(&self, value: &Self::ValueType, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<Self::ValueType> {
        if hint.weight().allow_light_points() {
            self.light.clone()
        } else {
            self.bold.clone()
        }
    }

    fn range(&self) -> Range<Self::ValueType> {
        self.inner.range()
    }

    fn axis_pixel_range(&self, limit: (i32, i32)) -> Range<i32> {
        self.inner.axis_pixel_range(limit)
    }
}

/// [lo, hi] widened by 5 % of its span on both sides (so no point sits on the frame), and
/// by a little where it is a single value.
pub fn padded(lo: f64, hi: f64) -> (f64, f64) {
    let span = (hi - lo).abs();
    let d = if span > 0.0 {
        0.05 * span
    } else {
        0.05 * lo.abs().max(1e-9)
    };
    (lo - d, hi + d)
}

/// [lo, hi] (positive) widened by 5 % of its logarithmic span on both sides.
pub fn log_padded(lo: f64, hi: f64) -> (f64, f64) {
    let ratio = (hi / lo).abs().max(1.0 + 1e-9);
    let f = ratio.powf(0.05).max(1.05);
    (lo / f, hi * f)
}

/// How one series is drawn, and so how its legend swatch looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mark {
    /// A line `width` pixels wide; `dash` is (dash, gap) in pixels, None for solid.
    Line {
        /// Colour.
        colour: RGBColor,
        /// Stroke width [px].
        width: u32,
        /// (dash, gap) [px], None for a solid line.
        dash: Option<(u32, u32)>,
    },
    /// A dot at every point (measured data, whose scatter is the information).
    Dots {
        /// Colour.
        colour: RGBColor,
        /// Radius [px].
        radius: u32,
    },
    /// A filled bar.
    Bar {
        /// Colour.
        colour: RGBColor,
    },
}

impl Mark {
    /// The `i`-th line of a plot: its own colour and its own dash pattern. The solid first
    /// line is wider, so that a dashed line drawn over it still leaves its edges visible.
    pub fn line(i: usize) -> Mark {
        Mark::Line {
            colour: COLOURS[i % COLOURS.len()],
            width: if i == 0 { 3 } else { 2 },
            dash: dash(i),
        }
    }

    /// The colour.
    pub fn colour(&self) -> RGBColor {
        match *self {
            Mark::Line { colour, .. } | Mark::Dots { colour, .. } | Mark::Bar { colour } => colour,
        }
    }
}

/// The dash pattern of the `i`-th line of a plot, (dash, gap) in pixels; None (solid) for
/// the first.
pub fn dash(i: usize) -> Option<(u32, u32)> {
    DASHES[i % DASHES.len()]
}

/// One entry of a legend.
#[derive(Debug, Clone, PartialEq)]
pub struct LegendEntry {
    /// What the reader is told.
    pub label: String,
    /// The swatch: the same mark as the series.
    pub mark: Mark,
}

/// An estimate of a legend label's width [px]: the SVG is drawn by a viewer whose font
/// plotters does not know, so it errs wide (half the font size per character, against
/// about 0.45 for a sans-serif).
fn text_width(text: &str, font: u32) -> i32 {
    (text.chars().count() as f64 * f64::from(font) * 0.5).ceil() as i32
}

/// Where each legend entry goes in a strip `width` pixels wide, as (x of its swatch, y of
/// its row's centre), rows filled left to right and centred; and the strip's height (0
/// without entries).
fn legend_layout(width: u32, entries: &[LegendEntry]) -> (Vec<(i32, i32)>, u32) {
    if entries.is_empty() {
        return (Vec::new(), 0);
    }
    let usable = width as i32 - 4 * LEGEND_PAD;
    let widths: Vec<i32> = entries
        .iter()
        .map(|e| SWATCH + 6 + text_width(&e.label, LEGEND_FONT))
        .collect();
    let mut rows: Vec<Vec<usize>> = vec![Vec::new()];
    let mut used = 0;
    for (i, &w) in widths.iter().enumerate() {
        let row = rows.last_mut().expect("a row");
        let need = if row.is_empty() {
            w
        } else {
            used + LEGEND_GAP + w
        };
        if !row.is_empty() && need > usable {
            rows.push(vec![i]);
            used = w;
        } else {
            row.push(i);
            used = need;
        }
    }
    let mut at = vec![(0, 0); entries.len()];
    for (r, row) in rows.iter().enumerate() {
        let row_width: i32 =
            row.iter().map(|&i| widths[i]).sum::<i32>() + LEGEND_GAP * (row.len() as i32 - 1);
        let mut x = ((width as i32 - row_width) / 2).max(2 * LEGEND_PAD);
        let y = 2 * LEGEND_PAD + (r as i32) * LEGEND_ROW as i32 + LEGEND_ROW as i32 / 2;
        for &i in row {
            at[i] = (x, y);
            x += widths[i] + LEGEND_GAP;
        }
    }
    let height = rows.len() as u32 * LEGEND_ROW + 4 * LEGEND_PAD as u32;
    (at, height)
}

/// A part of an SVG drawing, in its pixels.
pub type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// A new SVG file `size` pixels wide and high plus a strip below for the legend of
/// `entries`: returns the whole drawing, filled white, and its chart and legend parts. The
/// chart never shares pixels with the legend, so the legend cannot hide data.
pub fn svg_with_legend<'a>(
    path: &'a Path,
    size: (u32, u32),
    entries: &[LegendEntry],
) -> std::result::Result<(Area<'a>, Area<'a>, Area<'a>), DrawError> {
    let (_, strip) = legend_layout(size.0, entries);
    let root = SVGBackend::new(path, (size.0, size.1 + strip)).into_drawing_area();
    root.fill(&WHITE)?;
    let (chart, legend) = root.split_vertically(size.1);
    Ok((root, chart, legend))
}

/// Draws the legend of `entries` into `area` (the strip of [`svg_with_legend`]): a box
/// around rows of swatch and label.
pub fn draw_legend(area: &Area<'_>, entries: &[LegendEntry]) -> std::result::Result<(), DrawError> {
    let (width, _) = area.dim_in_pixel();
    let (at, height) = legend_layout(width, entries);
    if entries.is_empty() {
        return Ok(());
    }
    let left = at.iter().map(|p| p.0).min().unwrap_or(0) - LEGEND_PAD;
    let right = entries
        .iter()
        .zip(&at)
        .map(|(e, p)| p.0 + SWATCH + 6 + text_width(&e.label, LEGEND_FONT))
        .max()
        .unwrap_or(0)
        + LEGEND_PAD;
    area.draw(&Rectangle::new(
        [(left, LEGEND_PAD), (right, height as i32 - LEGEND_PAD)],
        INK.stroke_width(1),
    ))?;
    let font = ("sans-serif", LEGEND_FONT)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (e, &(x, y)) in entries.iter().zip(&at) {
        match e.mark {
            Mark::Line {
                colour,
                width,
                dash,
            } => match dash {
                None => area.draw(&PathElement::new(
                    vec![(x, y), (x + SWATCH, y)],
                    colour.stroke_width(width),
                ))?,
                Some((d, g)) => area.draw(&plotters::element::DashedPathElement::new(
                    vec![(x, y), (x + SWATCH, y)],
                    d.min(SWATCH as u32 / 3).max(1),
                    g.min(SWATCH as u32 / 4).max(1),
                    colour.stroke_width(width),
                ))?,
            },
            Mark::Dots { colour, radius } => {
                for dx in [5, SWATCH / 2, SWATCH - 5] {
                    area.draw(&Circle::new((x + dx, y), radius.max(2), colour.filled()))?;
                }
            }
            Mark::Bar { colour } => area.draw(&Rectangle::new(
                [(x + 4, y - 7), (x + SWATCH - 4, y + 7)],
                colour.filled(),
            ))?,
        }
        area.draw(&Text::new(
            e.label.clone(),
            (x + SWATCH + 6, y),
            font.clone(),
        ))?;
    }
    Ok(())
}

/// A frame around the plotting area of `chart` (plotters draws only the left and bottom
/// axes): it shows where the data's area ends, apart from the legend's box below it.
fn frame<X: Ranged, Y: Ranged>(
    chart: &ChartContext<'_, SVGBackend<'_>, Cartesian2d<X, Y>>,
) -> std::result::Result<(), DrawError> {
    let area = chart.plotting_area().strip_coord_spec();
    let (w, h) = area.dim_in_pixel();
    area.draw(&Rectangle::new(
        [(0, 0), (w as i32 - 1, h as i32 - 1)],
        INK.stroke_width(1),
    ))?;
    Ok(())
}

/// Draws `points` (non-finite ones left out) on `chart` as `mark`.
fn draw_mark<X, Y>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, Cartesian2d<X, Y>>,
    points: &[(f64, f64)],
    mark: Mark,
) -> std::result::Result<(), DrawError>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    match mark {
        Mark::Line {
            colour,
            width,
            dash: None,
        } => {
            chart.draw_series(LineSeries::new(pts, colour.stroke_width(width)))?;
        }
        Mark::Line {
            colour,
            width,
            dash: Some((d, g)),
        } => {
            chart.draw_series(DashedLineSeries::new(pts, d, g, colour.stroke_width(width)))?;
        }
        Mark::Dots { colour, radius } => {
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, radius, colour.filled())))?;
        }
        Mark::Bar { colour } => {
            // Bars belong on a categorical axis ([`bars_svg`]); here a bar mark is drawn
            // as a plain line rather than refused.
            chart.draw_series(LineSeries::new(pts, colour.stroke_width(2)))?;
        }
    }
    Ok(())
}

/// One axis of [`curves_svg`].
#[derive(Debug, Clone, Copy)]
pub struct Axis<'a> {
    /// Its description, with the unit.
    pub label: &'a str,
    /// Logarithmic (the x axis only; the values must be positive).
    pub log: bool,
}

/// One curve of [`curves_svg`].
#[derive(Debug, Clone, Copy)]
pub struct Drawn<'a> {
    /// Legend label.
    pub label: &'a str,
    /// The points; non-finite ones are left out.
    pub points: &'a [(f64, f64)],
    /// How it is drawn.
    pub mark: Mark,
}

/// Curves on one pair of axes into an SVG file: the chart `size` pixels, its legend in a
/// strip below; the curves drawn in order, each with its mark. The x axis is logarithmic
/// when `x.log` (its ticks then print in the data's unit: 1, 10, 100). Fails when nothing
/// finite is to be drawn, or a logarithmic axis is given a value that is not positive.
pub fn curves_svg(
    path: &Path,
    size: (u32, u32),
    title: &str,
    x: Axis<'_>,
    y: Axis<'_>,
    curves: &[Drawn<'_>],
) -> std::result::Result<(), DrawError> {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for c in curves {
        for &(px, py) in c.points {
            if px.is_finite() && py.is_finite() {
                x0 = x0.min(px);
                x1 = x1.max(px);
                y0 = y0.min(py);
                y1 = y1.max(py);
            }
        }
    }
    if x0 > x1 {
        return Err(DrawError::Data("nothing finite to plot".into()));
    }
    if x.log && x0 <= 0.0 {
        return Err(DrawError::Data(format!(
            "x = {x0} cannot go on a logarithmic axis"
        )));
    }
    let entries: Vec<LegendEntry> = curves
        .iter()
        .map(|c| LegendEntry {
            label: c.label.to_string(),
            mark: c.mark,
        })
        .collect();
    let (root, area, legend) = svg_with_legend(path, size, &entries)?;
    let (y0, y1) = padded(y0, y1);
    let y_ticks = Ticks::linear(y0, y1, (size.1 / 70).max(4) as usize);
    let mut builder = ChartBuilder::on(&area);
    builder
        .caption(title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(52)
        .y_label_area_size(72);
    if x.log {
        let (x0, x1) = log_padded(x0, x1);
        let x_ticks = Ticks::log(x0, x1);
        let mut chart =
            builder.build_cartesian_2d(x_ticks.log_axis(x0..x1), y_ticks.linear_axis(y0..y1))?;
        finish(&mut chart, &x_ticks, &y_ticks, x.label, y.label, curves)?;
    } else {
        let (x0, x1) = padded(x0, x1);
        let x_ticks = Ticks::linear(x0, x1, (size.0 / 100).max(4) as usize);
        let mut chart =
            builder.build_cartesian_2d(x_ticks.linear_axis(x0..x1), y_ticks.linear_axis(y0..y1))?;
        finish(&mut chart, &x_ticks, &y_ticks, x.label, y.label, curves)?;
    }
    draw_legend(&legend, &entries)?;
    root.present()?;
    Ok(())
}

/// The mesh with the tick labels of `xt` and `yt`, the curves, the frame.
fn finish<X, Y>(
    chart: &mut ChartContext<'_, SVGBackend<'_>, Cartesian2d<X, Y>>,
    xt: &Ticks,
    yt: &Ticks,
    x_label: &str,
    y_label: &str,
    curves: &[Drawn<'_>],
) -> std::result::Result<(), DrawError>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let fx = |v: &f64| xt.label(*v);
    let fy = |v: &f64| yt.label(*v);
    chart
        .configure_mesh()
        .bold_line_style(GRID)
        .light_line_style(MINOR_GRID)
        .axis_style(INK)
        .label_style(("sans-serif", LABEL_FONT))
        .axis_desc_style(("sans-serif", LABEL_FONT + 1))
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_desc(x_label)
        .y_desc(y_label)
        .draw()?;
    for c in curves {
        draw_mark(chart, c.points, c.mark)?;
    }
    frame(chart)
}

/// The grouped bars of [`bars_svg`].
#[derive(Debug, Clone, Copy)]
pub struct Bars<'a> {
    /// Title.
    pub title: &'a str,
    /// Description of the y axis, with the unit.
    pub y_label: &'a str,
    /// Series names, in the order of each group's values; they are the legend.
    pub series: &'a [&'a str],
    /// One group per label (a newline in it breaks the line there), one value per series
    /// (a non-finite value draws no bar).
    pub groups: &'a [(String, Vec<f64>)],
    /// A horizontal reference line (a target), with its legend label.
    pub reference: Option<(f64, &'a str)>,
}

/// The widest slot a group may take before its label is wrapped or turned upright [px].
const MAX_SLOT: i32 = 120;
/// Height of one line of a category label [px].
const CATEGORY_LINE: i32 = 16;

/// `label` in lines no wider than `max_px`: broken at each newline, and at spaces where a
/// line is too wide; None when a word alone is wider, or it takes more than three lines.
fn wrap(label: &str, max_px: i32) -> Option<Vec<String>> {
    let mut lines: Vec<String> = Vec::new();
    for part in label.split('\n') {
        let mut fresh = true;
        for word in part.split_whitespace() {
            if text_width(word, LABEL_FONT) > max_px {
                return None;
            }
            match lines.last_mut() {
                Some(line)
                    if !fresh && text_width(&format!("{line} {word}"), LABEL_FONT) <= max_px =>
                {
                    line.push(' ');
                    line.push_str(word);
                }
                _ => lines.push(word.to_string()),
            }
            fresh = false;
        }
    }
    (lines.len() <= 3).then_some(lines)
}

/// How the category labels of [`bars_svg`] are set: lines under each slot, or upright.
enum CategoryLabels {
    /// Each label's lines, centred under its slot.
    Lines(Vec<Vec<String>>),
    /// Turned a quarter clockwise, reading down from under the slot.
    Upright,
}

/// Grouped bars into an SVG file: a categorical x axis with one slot per group, labelled
/// under its centre, the group's bars side by side in it (one colour per series, those
/// present centred in the slot), the legend in a strip below. The drawing widens with the
/// number of groups; a label too wide for its slot is broken into lines at its spaces, or
/// turned upright when that does not do.
pub fn bars_svg(path: &Path, bars: &Bars<'_>) -> std::result::Result<(), DrawError> {
    let n = bars.groups.len().max(1);
    let k = bars.series.len().max(1);
    let bars_width = 22 * k as i32 + 24;
    let wrapped: Option<Vec<Vec<String>>> = bars
        .groups
        .iter()
        .map(|(l, _)| wrap(l, MAX_SLOT.max(bars_width) - 14))
        .collect();
    let (labels, slot) = match wrapped {
        Some(lines) => {
            let widest = lines
                .iter()
                .flatten()
                .map(|l| text_width(l, LABEL_FONT) + 14)
                .max()
                .unwrap_or(0);
            (CategoryLabels::Lines(lines), widest.max(bars_width))
        }
        None => (CategoryLabels::Upright, bars_width.max(30)),
    };
    let label_area = match &labels {
        CategoryLabels::Lines(lines) => {
            lines.iter().map(Vec::len).max().unwrap_or(1) as i32 * CATEGORY_LINE + 16
        }
        CategoryLabels::Upright => {
            bars.groups
                .iter()
                .map(|(l, _)| text_width(l, LABEL_FONT))
                .max()
                .unwrap_or(0)
                + 24
        }
    };
    let width = (160 + slot * n as i32).max(640) as u32;
    let height = 420 + label_area as u32;
    let mut entries: Vec<LegendEntry> = bars
        .series
        .iter()
        .enumerate()
        .map(|(j, s)| LegendEntry {
            label: s.to_string(),
            mark: Mark::Bar {
                colour: COLOURS[j % COLOURS.len()],
            },
        })
        .collect();
    let reference_mark = Mark::Line {
        colour: BLACK,
        width: 2,
        dash: Some((8, 5)),
    };
    if let Some((_, label)) = bars.reference {
        entries.push(LegendEntry {
            label: label.to_string(),
            mark: reference_mark,
        });
    }
    let (root, area, legend) = svg_with_legend(path, (width, height), &entries)?;
    let finite = bars
        .groups
        .iter()
        .flat_map(|(_, v)| v.iter().copied())
        .chain(bars.reference.map(|r| r.0))
        .filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if hi > lo { (lo, hi) } else { (0.0, 1.0) };
    // Bars stand on zero: no padding below a zero base, room above the highest.
    let (y0, y1) = (
        if lo < 0.0 { lo - 0.08 * (hi - lo) } else { 0.0 },
        if hi > 0.0 { hi + 0.12 * (hi - lo) } else { 0.0 },
    );
    let yt = Ticks::linear(y0, y1, 7);
    // A categorical axis: slot i is `Category(i)`, a place in it `Value(i, 0..1)`. It has
    // no ticks: the labels are drawn below, where plotters cannot wrap or place them.
    let x_axis = Keyed {
        inner: (0..n - 1).nested_coord(|_| 0.0..1.0),
        bold: Vec::new(),
        light: Vec::new(),
    };
    let mut chart = ChartBuilder::on(&area)
        .caption(bars.title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(label_area)
        .y_label_area_size(72)
        .build_cartesian_2d(x_axis, yt.linear_axis(y0..y1))?;
    let fx = |_: &NestedValue<usize, f64>| String::new();
    let fy = |v: &f64| yt.label(*v);
    chart
        .configure_mesh()
        .disable_x_mesh()
        .bold_line_style(GRID)
        .light_line_style(GRID)
        .axis_style(INK)
        .label_style(("sans-serif", LABEL_FONT))
        .axis_desc_style(("sans-serif", LABEL_FONT + 1))
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .y_desc(bars.y_label)
        .draw()?;
    let share = 0.8 / k as f64;
    for (i, (_, values)) in bars.groups.iter().enumerate() {
        let present: Vec<(usize, f64)> = values
            .iter()
            .copied()
            .enumerate()
            .take(k)
            .filter(|(_, v)| v.is_finite())
            .collect();
        let start = 0.5 - share * present.len() as f64 / 2.0;
        for (m, &(j, v)) in present.iter().enumerate() {
            let a = start + share * m as f64 + 0.04 * share;
            let b = start + share * (m + 1) as f64 - 0.04 * share;
            chart.draw_series(std::iter::once(Rectangle::new(
                [
                    (NestedValue::Value(i, a), 0.0),
                    (NestedValue::Value(i, b), v),
                ],
                COLOURS[j % COLOURS.len()].filled(),
            )))?;
        }
    }
    if let (
        Some((v, _)),
        Mark::Line {
            colour,
            width,
            dash,
        },
    ) = (bars.reference, reference_mark)
    {
        let (d, g) = dash.unwrap_or((8, 5));
        chart.draw_series(DashedLineSeries::new(
            [
                (NestedValue::Value(0, 0.0), v),
                (NestedValue::Value(n - 1, 1.0), v),
            ],
            d,
            g,
            colour.stroke_width(width),
        ))?;
    }
    frame(&chart)?;
    // The category labels, in the chart area's pixels (the chart area starts at the
    // drawing's origin, so these are also the root's).
    let (_, y_pixels) = chart.plotting_area().get_pixel_range();
    let top = y_pixels.end + 8;
    for (i, (label, _)) in bars.groups.iter().enumerate() {
        let x = chart.backend_coord(&(NestedValue::Category(i), y0)).0;
        match &labels {
            CategoryLabels::Lines(lines) => {
                let font = ("sans-serif", LABEL_FONT)
                    .into_font()
                    .color(&BLACK)
                    .pos(Pos::new(HPos::Center, VPos::Top));
                for (l, line) in lines[i].iter().enumerate() {
                    area.draw(&Text::new(
                        line.clone(),
                        (x, top + l as i32 * CATEGORY_LINE),
                        font.clone(),
                    ))?;
                }
            }
            CategoryLabels::Upright => {
                let font = ("sans-serif", LABEL_FONT)
                    .into_font()
                    .transform(FontTransform::Rotate90)
                    .color(&BLACK)
                    .pos(Pos::new(HPos::Left, VPos::Center));
                area.draw(&Text::new(label.replace('\n', " "), (x, top), font))?;
            }
        }
    }
    draw_legend(&legend, &entries)?;
    root.present()?;
    Ok(())
}

// ---------------------------------------------------------------------------------------
// The identification plots
// ---------------------------------------------------------------------------------------

fn plot_err(path: &Path, e: impl std::fmt::Debug) -> IdentError {
    IdentError::Plot {
        file: path.to_path_buf(),
        message: format!("{e:?}"),
    }
}

/// Measured (dots, as the paper draws it) and modelled (a line) curves.
fn two_curves(
    path: &Path,
    title: &str,
    x_label: &str,
    measured: &[(f64, f64)],
    model: &[(f64, f64)],
) -> Result<()> {
    curves_svg(
        path,
        (800, 560),
        title,
        Axis {
            label: x_label,
            log: false,
        },
        Axis {
            label: "force [kN]",
            log: false,
        },
        &[
            Drawn {
                label: "measured",
                points: measured,
                mark: Mark::Dots {
                    colour: BLACK,
                    radius: 1,
                },
            },
            Drawn {
                label: "model",
                points: model,
                mark: Mark::line(1),
            },
        ],
    )
    .map_err(|e| plot_err(path, e))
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

/// A bar per test of its NRMSE (training and validation in two colours) with the target
/// line.
pub fn nrmse_summary(path: &Path, title: &str, metrics: &[TestMetrics], target: f64) -> Result<()> {
    // One series per side: a test's bar is the one of its side, centred in its slot.
    let groups: Vec<(String, Vec<f64>)> = metrics
        .iter()
        .map(|m| {
            let v = match m.set {
                Side::Train => vec![m.nrmse, f64::NAN],
                Side::Validate => vec![f64::NAN, m.nrmse],
            };
            (m.name.clone(), v)
        })
        .collect();
    let target_label = format!("target {target}");
    bars_svg(
        path,
        &Bars {
            title,
            y_label: "NRMSE",
            series: &["training", "validation"],
            groups: &groups,
            reference: Some((target, &target_label)),
        },
    )
    .map_err(|e| plot_err(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiny_negatives_print_as_zero() {
        assert_eq!(tick_text(-1e-17, 1), "0");
        assert_eq!(tick_text(-0.04, 1), "0");
        assert_eq!(tick_text(-0.0, 0), "0");
        assert_eq!(tick_text(-0.06, 1), "-0.1");
        assert_eq!(tick_text(2.5, 1), "2.5");
    }

    #[test]
    fn linear_ticks_are_round_and_print_at_the_step_precision() {
        let t = Ticks::linear(-0.33, 0.33, 6);
        assert_eq!(t.values(), &[-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3]);
        let labels: Vec<String> = t.values().iter().map(|&v| t.label(v)).collect();
        assert_eq!(labels, ["-0.3", "-0.2", "-0.1", "0", "0.1", "0.2", "0.3"]);
        let t = Ticks::linear(0.0, 2400.0, 5);
        assert_eq!(t.values(), &[0.0, 500.0, 1000.0, 1500.0, 2000.0]);
        assert_eq!(t.label(1500.0), "1500");
        // A span far from zero still gets ticks inside it.
        let t = Ticks::linear(1e-4, 1.4e-4, 4);
        assert!(!t.values().is_empty());
        assert!(t.values().iter().all(|&v| (1e-4..=1.4e-4).contains(&v)));
        assert_eq!(t.label(t.values()[0]), "0.00010");
    }

    #[test]
    fn no_linear_tick_prints_negative_zero() {
        for (lo, hi) in [(-1.0, 1.0), (-0.007, 0.013), (-3e-9, 1e-9), (-120.0, 5.0)] {
            for target in 2..12 {
                let t = Ticks::linear(lo, hi, target);
                for &v in t.values() {
                    let s = t.label(v);
                    let parsed: f64 = s.parse().unwrap_or_else(|_| panic!("{s} is a number"));
                    // "-0", "-0.0", "-0.00": a minus sign on a value that is not below zero.
                    assert!(!s.starts_with('-') || parsed < 0.0, "{s} for {v}");
                }
            }
        }
    }

    #[test]
    fn log_ticks_are_decades_or_one_two_five() {
        let t = Ticks::log(0.9, 112.0);
        assert_eq!(t.values(), &[1.0, 10.0, 100.0]);
        let labels: Vec<String> = t.values().iter().map(|&v| t.label(v)).collect();
        assert_eq!(labels, ["1", "10", "100"]);
        assert!(t.minor.contains(&2.0) && t.minor.contains(&50.0));
        // Less than a decade: 1, 2 and 5 times it.
        let t = Ticks::log(1.5, 12.0);
        assert_eq!(t.values(), &[2.0, 5.0, 10.0]);
        let t = Ticks::log(0.04, 0.6);
        assert_eq!(t.values(), &[0.05, 0.1, 0.2, 0.5]);
        let labels: Vec<String> = t.values().iter().map(|&v| t.label(v)).collect();
        assert_eq!(labels, ["0.05", "0.1", "0.2", "0.5"]);
    }

    #[test]
    fn legend_rows_wrap_within_the_strip() {
        let e = |l: &str| LegendEntry {
            label: l.to_string(),
            mark: Mark::line(0),
        };
        let entries = vec![e("a long label of forty characters or so.."); 4];
        let (at, h1) = legend_layout(800, &entries[..1]);
        assert_eq!(at.len(), 1);
        let (at, h4) = legend_layout(800, &entries);
        assert!(h4 > h1, "four long entries need more than one row");
        for (p, e) in at.iter().zip(&entries) {
            assert!(p.0 >= 0 && p.0 + SWATCH + 6 + text_width(&e.label, LEGEND_FONT) <= 800);
        }
        assert_eq!(legend_layout(800, &[]).1, 0);
    }

    #[test]
    fn a_log_axis_refuses_non_positive_values() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("log.svg");
        let pts = [(0.0, 1.0), (10.0, 2.0)];
        let r = curves_svg(
            &path,
            (400, 300),
            "t",
            Axis {
                label: "f [Hz]",
                log: true,
            },
            Axis {
                label: "y",
                log: false,
            },
            &[Drawn {
                label: "c",
                points: &pts,
                mark: Mark::line(0),
            }],
        );
        assert!(r.is_err());
    }
}
