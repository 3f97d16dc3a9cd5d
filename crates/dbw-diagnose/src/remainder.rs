//! The gap that remains, described so that an engineer can write the next effect.
//!
//! Two views of the validation residual (modelled minus measured force, after the kept
//! effects), both computed on tests whose model force the caller gives:
//!
//! - [`locate`]: where it lies. The residual binned by the stroke's normalised speed and
//!   position, by the drive input, by the stroke travelled since the last reversal (where a
//!   hysteresis, a backlash or an inner compliance acts), and by frequency band against the
//!   force's own spectrum.
//! - [`sparse_term`]: a data-driven term. Sequential thresholded least squares (the
//!   regression of SINDy, Brunton, Proctor & Kutz 2016) over a documented basis of terms in
//!   the stroke x, its velocity v, its acceleration a and the drive input u, fitted on the
//!   training tests and judged on the validation tests. It points at the form of a missing
//!   term; it is never a named effect.
//!
//! Neither view changes a verdict.

use dbw_ident::data::{Drive, Family, Test};
use dbw_ident::metrics::Side;
use serde::Serialize;

/// Bins of |v| / max|v| of its test.
pub const SPEED_EDGES: [f64; 6] = [0.0, 0.2, 0.4, 0.6, 0.8, f64::INFINITY];
/// Bins of (x − mid) / half-range of its test (−1: one end of the stroke, +1: the other).
pub const POSITION_EDGES: [f64; 6] = [f64::NEG_INFINITY, -0.6, -0.2, 0.2, 0.6, f64::INFINITY];
/// Bins of the stroke since the last reversal [mm].
pub const SINCE_REVERSAL_EDGES_MM: [f64; 6] = [0.0, 0.1, 0.5, 2.0, 5.0, f64::INFINITY];
/// Frequency bands [Hz].
pub const BAND_EDGES_HZ: [f64; 6] = [0.0, 1.0, 3.0, 10.0, 30.0, f64::INFINITY];
/// A reversal is counted when the stroke retreats from its running extreme by this share
/// of the test's peak-to-peak stroke (so that noise at a dwell is not one).
pub const REVERSAL_DEADBAND: f64 = 0.01;
/// The speed [m/s] of the smooth sign tanh(v / v₀) in the basis of [`sparse_term`].
pub const SIGN_SPEED_M_S: f64 = 0.005;
/// A term whose contribution (its normalised coefficient) is below this share of the
/// residual's rms is dropped in each pass of [`sparse_term`].
pub const SPARSE_THRESHOLD: f64 = 0.05;
/// At most this many terms are kept (the largest contributions).
pub const SPARSE_MAX_TERMS: usize = 4;
/// The ridge of each least-squares pass, relative to a unit-rms column's own weight (as
/// PySINDy's STLSQ `alpha`): terms that nearly cancel (v, v|v| and sgn(v)|v|^0.5 on one
/// stroke) are kept small rather than large and opposite.
pub const SPARSE_RIDGE: f64 = 0.05;
/// A bin is said in the summary only when it holds at least this share of the samples.
pub const SUMMARY_MIN_SAMPLES: f64 = 0.02;

/// One bin of one axis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bin {
    /// Lower edge (in the axis's unit).
    pub lo: f64,
    /// Upper edge (+∞ for the last).
    pub hi: f64,
    /// Validation samples in it.
    pub samples: usize,
    /// rms residual in the bin / rms measured force over all validation samples.
    pub nrmse: f64,
    /// The bin's share of the residual's energy.
    pub share: f64,
}

/// One frequency band.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Band {
    /// Lower edge [Hz].
    pub lo_hz: f64,
    /// Upper edge [Hz] (+∞: up to Nyquist).
    pub hi_hz: f64,
    /// The band's share of the residual's energy.
    pub residual_share: f64,
    /// The band's share of the measured force's energy.
    pub force_share: f64,
    /// rms residual / rms force within the band.
    pub relative: f64,
}

/// Where the residual lies (`remainder.where` in `--json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Where {
    /// By |v| / max|v| of its test.
    pub speed: Vec<Bin>,
    /// By the stroke's position, (x − mid) / half-range of its test.
    pub position: Vec<Bin>,
    /// By the stroke since the last reversal [mm].
    pub since_reversal_mm: Vec<Bin>,
    /// By the drive input, one bin per level (or five equal-count bins of a varying one).
    pub drive: Vec<Bin>,
    /// The drive input's unit (`A`, `N`).
    pub drive_unit: &'static str,
    /// By frequency band, against the force's spectrum.
    pub frequency: Vec<Band>,
    /// What stands out, in words (each axis's largest bin when it is at least 1.25 times
    /// the overall level; the band where the residual is largest relative to the force).
    pub summary: Vec<String>,
}

/// A sparse term fitted to the residual (`remainder.sparse_term` in `--json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SparseTerm {
    /// The kept terms of the basis (see [`BASIS`]).
    pub terms: Vec<String>,
    /// Their coefficients, in newtons per unit of the term (see `units`).
    pub coefficients: Vec<f64>,
    /// The unit of each coefficient.
    pub units: Vec<String>,
    /// The share of the validation gap above the floor (as `remaining_fraction`) that
    /// adding the term removes; negative where it makes the validation tests worse.
    pub holdout_removed_fraction: f64,
    /// The share of the training residual's energy it removes.
    pub training_removed_fraction: f64,
}

/// One term of the basis: its name, its coefficient's unit, and its value.
struct Term {
    name: &'static str,
    unit: &'static str,
    value: fn(&Point) -> f64,
}

/// The state at one sample.
struct Point {
    x: f64,
    v: f64,
    a: f64,
    u: f64,
}

fn smooth_sign(v: f64) -> f64 {
    (v / SIGN_SPEED_M_S).tanh()
}

/// The candidate terms: x is the stroke from the test's mid-stroke [m], v [m/s], a [m/s²]
/// (the velocity's central difference), u the drive input (the MRD's coil current [A], the
/// FD's band tension or pressure [N, Pa]); sgn(v) is tanh(v / [`SIGN_SPEED_M_S`]). The
/// Bouc-Wen state z is not among them: the bench's models give their force only.
const BASIS: &[Term] = &[
    Term {
        name: "1",
        unit: "N",
        value: |_| 1.0,
    },
    Term {
        name: "sgn(v)",
        unit: "N",
        value: |p| smooth_sign(p.v),
    },
    Term {
        name: "v",
        unit: "N s/m",
        value: |p| p.v,
    },
    Term {
        name: "v|v|",
        unit: "N s²/m²",
        value: |p| p.v * p.v.abs(),
    },
    Term {
        name: "sgn(v)|v|^0.5",
        unit: "N (s/m)^0.5",
        value: |p| p.v.signum() * p.v.abs().sqrt(),
    },
    Term {
        name: "x",
        unit: "N/m",
        value: |p| p.x,
    },
    Term {
        name: "x³",
        unit: "N/m³",
        value: |p| p.x.powi(3),
    },
    Term {
        name: "a",
        unit: "kg",
        value: |p| p.a,
    },
    Term {
        name: "u·sgn(v)",
        unit: "N per drive unit",
        value: |p| p.u * smooth_sign(p.v),
    },
    Term {
        name: "u·v",
        unit: "N s/m per drive unit",
        value: |p| p.u * p.v,
    },
    Term {
        name: "u·x",
        unit: "N/m per drive unit",
        value: |p| p.u * p.x,
    },
    Term {
        name: "u²·sgn(v)",
        unit: "N per drive unit²",
        value: |p| p.u * p.u * smooth_sign(p.v),
    },
    Term {
        name: "x²·v",
        unit: "N s/m³",
        value: |p| p.x * p.x * p.v,
    },
];

/// The names of the basis's terms, in order.
pub fn basis_names() -> Vec<&'static str> {
    BASIS.iter().map(|t| t.name).collect()
}

/// The drive input at each sample and its unit.
fn drive_of(t: &Test) -> (Vec<f64>, &'static str) {
    let unit = match t.family {
        Family::Mrd => "A",
        Family::Fd => {
            if t.pressure_trace().is_some() {
                "Pa"
            } else {
                "N"
            }
        }
    };
    if let Some(d) = &t.drive_trace {
        return (d.values.clone(), unit);
    }
    let level = match t.drive {
        Drive::CurrentA(i) => i,
        Drive::TensionN(n) => n,
        Drive::Unknown(_) => f64::NAN,
    };
    (vec![level; t.len()], unit)
}

/// Each sample's state, with x measured from the test's mid-stroke.
fn points(t: &Test) -> Vec<Point> {
    let n = t.len();
    let (u, _) = drive_of(t);
    let (lo, hi) = t
        .displacement_m
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
            (l.min(*x), h.max(*x))
        });
    let mid = 0.5 * (lo + hi);
    let a = dbw_ident::data::central_difference(&t.time_s, &t.velocity_m_s);
    (0..n)
        .map(|k| Point {
            x: t.displacement_m[k] - mid,
            v: t.velocity_m_s[k],
            a: a.get(k).copied().unwrap_or(0.0),
            u: u.get(k).copied().unwrap_or(f64::NAN),
        })
        .collect()
}

/// The stroke travelled since the last reversal at each sample [m].
pub fn stroke_since_reversal(x: &[f64]) -> Vec<f64> {
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(*v), h.max(*v))
        });
    let deadband = REVERSAL_DEADBAND * (hi - lo).max(0.0);
    let mut out = Vec::with_capacity(x.len());
    let Some(&first) = x.first() else {
        return out;
    };
    // The last turning point, and the running extreme of the current stroke.
    let (mut turn, mut extreme, mut rising) = (first, first, true);
    for &xi in x {
        let retreated = if rising { extreme - xi } else { xi - extreme };
        if (rising && xi > extreme) || (!rising && xi < extreme) {
            extreme = xi;
        } else if retreated > deadband {
            turn = extreme;
            rising = !rising;
            extreme = xi;
        }
        out.push((xi - turn).abs());
    }
    out
}

/// A test with its modelled force (as the instrument chain records it) and its side.
#[derive(Clone, Copy)]
pub struct Judged<'a> {
    /// The test.
    pub test: &'a Test,
    /// The model's force, one per sample.
    pub force: &'a [f64],
    /// Train or validate.
    pub side: Side,
    /// Its noise floor (as an NRMSE).
    pub floor_nrmse: f64,
    /// The model force's change per unit change of each fitted parameter (one column per
    /// parameter, one value per sample; empty: none given). [`sparse_term`] refits them
    /// beside the term, so that a term the fit half absorbed into the nominal parameters
    /// (a cubic spring into the linear stiffness) is found at its own size.
    pub sensitivities: &'a [Vec<f64>],
}

struct Pool {
    sq: Vec<f64>,
    n: Vec<usize>,
}

impl Pool {
    fn new(k: usize) -> Pool {
        Pool {
            sq: vec![0.0; k],
            n: vec![0; k],
        }
    }

    fn add(&mut self, k: Option<usize>, r: f64) {
        if let Some(k) = k {
            self.sq[k] += r * r;
            self.n[k] += 1;
        }
    }

    fn bins(&self, edges: &[f64], force_sq: f64, force_n: usize) -> Vec<Bin> {
        let total: f64 = self.sq.iter().sum();
        let rms_f = (force_sq / force_n.max(1) as f64).sqrt().max(1e-300);
        (0..self.sq.len())
            .map(|k| Bin {
                lo: edges[k],
                hi: edges[k + 1],
                samples: self.n[k],
                nrmse: if self.n[k] > 0 {
                    (self.sq[k] / self.n[k] as f64).sqrt() / rms_f
                } else {
                    f64::NAN
                },
                share: if total > 0.0 { self.sq[k] / total } else { 0.0 },
            })
            .collect()
    }
}

fn bin_of(edges: &[f64], v: f64) -> Option<usize> {
    if !v.is_finite() {
        return None;
    }
    (0..edges.len() - 1).find(|&k| v >= edges[k] && v < edges[k + 1])
}

/// Where the validation residual lies. None without a validation sample.
pub fn locate(tests: &[Judged<'_>]) -> Option<Where> {
    let val: Vec<&Judged<'_>> = tests.iter().filter(|j| j.side == Side::Validate).collect();
    let mut speed = Pool::new(SPEED_EDGES.len() - 1);
    let mut position = Pool::new(POSITION_EDGES.len() - 1);
    let mut since = Pool::new(SINCE_REVERSAL_EDGES_MM.len() - 1);
    let (mut force_sq, mut force_n) = (0.0, 0usize);
    // The drive's levels: the distinct constant inputs, or quintiles of a varying one.
    let mut unit = "A";
    let mut drive_values: Vec<(f64, f64)> = Vec::new();
    for j in &val {
        let t = j.test;
        let from = t.warmup_samples();
        let n = t.len().min(j.force.len());
        if from >= n {
            continue;
        }
        let v_peak = (from..n)
            .map(|k| t.velocity_m_s[k].abs())
            .fold(0.0, f64::max);
        let x = &t.displacement_m[..n];
        let (lo, hi) = x[from..]
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(*v), h.max(*v))
            });
        let (mid, half) = (0.5 * (lo + hi), (0.5 * (hi - lo)).max(1e-300));
        let travelled = stroke_since_reversal(x);
        let (u, u_unit) = drive_of(t);
        unit = u_unit;
        for k in from..n {
            let r = j.force[k] - t.force_n[k];
            force_sq += t.force_n[k] * t.force_n[k];
            force_n += 1;
            speed.add(
                bin_of(&SPEED_EDGES, t.velocity_m_s[k].abs() / v_peak.max(1e-300)),
                r,
            );
            position.add(bin_of(&POSITION_EDGES, (x[k] - mid) / half), r);
            since.add(bin_of(&SINCE_REVERSAL_EDGES_MM, 1e3 * travelled[k]), r);
            if u[k].is_finite() {
                drive_values.push((u[k], r));
            }
        }
    }
    if force_n == 0 {
        return None;
    }
    let mut levels: Vec<f64> = drive_values.iter().map(|(u, _)| *u).collect();
    levels.sort_by(f64::total_cmp);
    levels.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs().max(1.0));
    let drive_edges: Vec<f64> = if levels.len() <= 8 {
        // One bin per level: edges half-way between them.
        let mut e = vec![f64::NEG_INFINITY];
        e.extend(levels.windows(2).map(|w| 0.5 * (w[0] + w[1])));
        e.push(f64::INFINITY);
        e
    } else {
        let mut all: Vec<f64> = drive_values.iter().map(|(u, _)| *u).collect();
        all.sort_by(f64::total_cmp);
        let q = |p: f64| all[((all.len() - 1) as f64 * p).round() as usize];
        let mut e = vec![f64::NEG_INFINITY];
        e.extend([0.2, 0.4, 0.6, 0.8].map(q));
        e.push(f64::INFINITY);
        e.dedup();
        e
    };
    let mut drive = Pool::new(drive_edges.len().saturating_sub(1));
    for (u, r) in &drive_values {
        drive.add(bin_of(&drive_edges, *u), *r);
    }
    let mut drive_bins = drive.bins(&drive_edges, force_sq, force_n);
    if levels.len() <= 8 {
        // Each bin is one level: say the level, not the half-way edges.
        for (b, l) in drive_bins.iter_mut().zip(&levels) {
            b.lo = *l;
            b.hi = *l;
        }
    }
    let frequency = bands(&val);
    let speed = speed.bins(&SPEED_EDGES, force_sq, force_n);
    let position = position.bins(&POSITION_EDGES, force_sq, force_n);
    let since = since.bins(&SINCE_REVERSAL_EDGES_MM, force_sq, force_n);
    let overall = drive_values_overall(&speed);
    let mut summary = Vec::new();
    for (axis, bins, unit_text) in [
        ("|v| / peak", &speed, ""),
        ("position (−1 to +1 of the stroke)", &position, ""),
        ("stroke since reversal", &since, " mm"),
        ("drive", &drive_bins, &format!(" {unit}")),
    ] {
        if let Some(b) = bins
            .iter()
            .filter(|b| {
                b.samples as f64 >= SUMMARY_MIN_SAMPLES * force_n as f64 && b.nrmse.is_finite()
            })
            .max_by(|a, b| a.nrmse.total_cmp(&b.nrmse))
            && b.nrmse >= 1.25 * overall
        {
            summary.push(format!(
                "{axis} {}: NRMSE {:.3} against {:.3} overall ({:.0} % of the residual energy in {:.0} % of the samples)",
                range_text(b.lo, b.hi, unit_text),
                b.nrmse,
                overall,
                100.0 * b.share,
                100.0 * b.samples as f64 / force_n as f64
            ));
        }
    }
    if let Some(b) = frequency
        .iter()
        .filter(|b| b.relative.is_finite() && b.residual_share > 0.05)
        .max_by(|a, b| a.relative.total_cmp(&b.relative))
    {
        summary.push(format!(
            "frequency {}: {:.0} % of the residual's energy against {:.0} % of the force's (residual / force there {:.2})",
            range_text(b.lo_hz, b.hi_hz, " Hz"),
            100.0 * b.residual_share,
            100.0 * b.force_share,
            b.relative
        ));
    }
    if summary.is_empty() {
        summary.push(
            "spread evenly: no bin of speed, position, stroke since reversal or drive stands out"
                .into(),
        );
    }
    Some(Where {
        speed,
        position,
        since_reversal_mm: since,
        drive: drive_bins,
        drive_unit: unit,
        frequency,
        summary,
    })
}

/// The overall NRMSE from one axis's bins (every sample lies in exactly one bin).
fn drive_values_overall(bins: &[Bin]) -> f64 {
    let n: usize = bins.iter().map(|b| b.samples).sum();
    let sq: f64 = bins
        .iter()
        .filter(|b| b.samples > 0)
        .map(|b| b.nrmse * b.nrmse * b.samples as f64)
        .sum();
    (sq / n.max(1) as f64).sqrt()
}

/// `v` to four significant digits, without trailing zeros.
fn short(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (3 - v.abs().log10().floor() as i32).max(0) as usize;
    let t = format!("{v:.digits$}");
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    }
}

fn range_text(lo: f64, hi: f64, unit: &str) -> String {
    let (lo, hi) = (short(lo), short(hi));
    if lo == hi {
        format!("at {lo}{unit}")
    } else if hi == "inf" {
        format!("above {lo}{unit}")
    } else if lo == "-inf" {
        format!("below {hi}{unit}")
    } else {
        format!("{lo} to {hi}{unit}")
    }
}

/// The residual's and the force's energy per band, pooled over the validation tests.
fn bands(val: &[&Judged<'_>]) -> Vec<Band> {
    let k = BAND_EDGES_HZ.len() - 1;
    let (mut res, mut force) = (vec![0.0; k], vec![0.0; k]);
    for j in val {
        let t = j.test;
        let from = t.warmup_samples();
        let n = t.len().min(j.force.len());
        if n < from + 64 {
            continue;
        }
        let dt = (t.time_s[n - 1] - t.time_s[from]) / (n - 1 - from) as f64;
        if dt.is_nan() || dt <= 0.0 {
            continue;
        }
        let r: Vec<f64> = (from..n).map(|i| j.force[i] - t.force_n[i]).collect();
        let f: Vec<f64> = t.force_n[from..n].to_vec();
        // One segment as long as a power of two that fits: the finest resolution the
        // record gives (a slow sinusoid has few cycles).
        let segment = 1usize << (usize::BITS - 1 - r.len().leading_zeros());
        for (acc, signal) in [(&mut res, &r), (&mut force, &f)] {
            let psd = dbw_physics::spectral::welch(signal, 1.0 / dt, segment);
            let df = psd.frequency_hz.get(1).copied().unwrap_or(0.0);
            for (fr, d) in psd.frequency_hz.iter().zip(&psd.density) {
                if let Some(b) = bin_of(&BAND_EDGES_HZ, *fr) {
                    acc[b] += d * df * (n - from) as f64;
                }
            }
        }
    }
    let (rt, ft): (f64, f64) = (res.iter().sum(), force.iter().sum());
    (0..k)
        .map(|b| Band {
            lo_hz: BAND_EDGES_HZ[b],
            hi_hz: BAND_EDGES_HZ[b + 1],
            residual_share: if rt > 0.0 { res[b] / rt } else { 0.0 },
            force_share: if ft > 0.0 { force[b] / ft } else { 0.0 },
            relative: if force[b] > 0.0 {
                (res[b] / force[b]).sqrt()
            } else {
                f64::NAN
            },
        })
        .collect()
}

/// The basis's columns over `from..n` of a test, each smoothed as the instrument chain
/// smooths a modelled force.
fn columns(j: &Judged<'_>, from: usize, n: usize, q: usize) -> Vec<Vec<f64>> {
    let t = j.test;
    let pts = points(t);
    let mut cols: Vec<Vec<f64>> = BASIS
        .iter()
        .map(|term| {
            let raw: Vec<f64> = pts[..n].iter().map(term.value).collect();
            t.as_measured(&raw)[from..n].to_vec()
        })
        .collect();
    for k in 0..q {
        cols.push(match j.sensitivities.get(k) {
            Some(c) if c.len() >= n => c[from..n].to_vec(),
            _ => vec![0.0; n - from],
        });
    }
    cols
}

/// Ridge least squares on the columns `support` of the normal equations, `ridge` added to
/// the diagonal (None: singular).
fn solve(
    gram: &nalgebra::DMatrix<f64>,
    rhs: &nalgebra::DVector<f64>,
    support: &[usize],
    ridge: f64,
) -> Option<Vec<f64>> {
    let k = support.len();
    let g = nalgebra::DMatrix::from_fn(k, k, |a, b| {
        gram[(support[a], support[b])] + if a == b { ridge } else { 0.0 }
    });
    let r = nalgebra::DVector::from_fn(k, |a, _| rhs[support[a]]);
    let c = g.svd(true, true).solve(&r, 1e-10).ok()?;
    Some(c.iter().copied().collect())
}

/// A sparse term fitted to the training residual (measured − modelled force) and judged on
/// the validation tests: the gap above their floors with and without the term, as the
/// verdict's `remaining_fraction` is computed ([`crate::verdict::gap_above_floor`]). The model's
/// sensitivities ([`Judged::sensitivities`]) are refitted beside the term (a linearised
/// joint refit, never thresholded, not reported). None when there is no training or no
/// validation sample, or no term survives the threshold.
pub fn sparse_term(tests: &[Judged<'_>]) -> Option<SparseTerm> {
    let p = BASIS.len();
    let q = tests
        .iter()
        .map(|j| j.sensitivities.len())
        .min()
        .unwrap_or(0);
    let width = p + q;
    // Normal equations of the training residual on the columns, each scaled to unit rms
    // so that the threshold compares contributions.
    let mut gram = nalgebra::DMatrix::<f64>::zeros(width, width);
    let mut rhs = nalgebra::DVector::<f64>::zeros(width);
    let mut col_sq = vec![0.0; width];
    let (mut y_sq, mut rows) = (0.0, 0usize);
    let mut train_cols: Vec<(Vec<Vec<f64>>, Vec<f64>)> = Vec::new();
    for j in tests.iter().filter(|j| j.side == Side::Train) {
        let t = j.test;
        let from = t.warmup_samples();
        let n = t.len().min(j.force.len());
        if from >= n {
            continue;
        }
        let cols = columns(j, from, n, q);
        if cols.iter().any(|c| c.iter().any(|v| !v.is_finite())) {
            continue;
        }
        let y: Vec<f64> = (from..n).map(|k| t.force_n[k] - j.force[k]).collect();
        train_cols.push((cols, y));
    }
    for (cols, y) in &train_cols {
        for (a, c) in cols.iter().enumerate() {
            col_sq[a] += c.iter().map(|v| v * v).sum::<f64>();
        }
        y_sq += y.iter().map(|v| v * v).sum::<f64>();
        rows += y.len();
    }
    if rows == 0 || y_sq <= 0.0 {
        return None;
    }
    let scale: Vec<f64> = col_sq
        .iter()
        .map(|s| (s / rows as f64).sqrt().max(1e-300))
        .collect();
    for (cols, y) in &train_cols {
        for a in 0..width {
            for b in a..width {
                let s: f64 = cols[a].iter().zip(&cols[b]).map(|(x, z)| x * z).sum();
                gram[(a, b)] += s / (scale[a] * scale[b]);
            }
            rhs[a] += cols[a].iter().zip(y).map(|(x, z)| x * z).sum::<f64>() / scale[a];
        }
    }
    for a in 0..width {
        for b in 0..a {
            gram[(a, b)] = gram[(b, a)];
        }
    }
    let y_rms = (y_sq / rows as f64).sqrt();
    // Sequential thresholding: solve, drop the small contributions, solve again; first
    // with the ridge (which keeps nearly cancelling terms small, so that they drop), then
    // without it on what is left (as PySINDy's `unbias`), so that the coefficients are the
    // least-squares ones. The sensitivities always stay.
    let mut support: Vec<usize> = (0..width).collect();
    let mut coef = Vec::new();
    for ridge in [SPARSE_RIDGE * rows as f64, 0.0] {
        coef = solve(&gram, &rhs, &support, ridge)?;
        for _ in 0..10 {
            let mut keep: Vec<(usize, f64)> = support
                .iter()
                .zip(&coef)
                .filter(|(s, c)| **s < p && c.abs() >= SPARSE_THRESHOLD * y_rms)
                .map(|(s, c)| (*s, *c))
                .collect();
            keep.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
            keep.truncate(SPARSE_MAX_TERMS);
            if keep.is_empty() {
                return None;
            }
            let mut next: Vec<usize> = keep.iter().map(|k| k.0).collect();
            next.extend(p..width);
            next.sort_unstable();
            let changed = next != support;
            support = next;
            coef = solve(&gram, &rhs, &support, ridge)?;
            if !changed {
                break;
            }
        }
    }
    // In physical units.
    let physical: Vec<f64> = support
        .iter()
        .zip(&coef)
        .map(|(s, c)| c / scale[*s])
        .collect();
    let added = |cols: &[Vec<f64>], i: usize| -> f64 {
        support
            .iter()
            .zip(&physical)
            .map(|(s, c)| c * cols[*s][i])
            .sum()
    };
    let mut train_after = 0.0;
    for (cols, y) in &train_cols {
        train_after += y
            .iter()
            .enumerate()
            .map(|(i, v)| (v - added(cols, i)).powi(2))
            .sum::<f64>();
    }
    // Judged on the validation tests: each one's NRMSE without and with the term.
    let mut before = Vec::new();
    let mut after = Vec::new();
    for j in tests.iter().filter(|j| j.side == Side::Validate) {
        let t = j.test;
        let from = t.warmup_samples();
        let n = t.len().min(j.force.len());
        if from >= n {
            continue;
        }
        let cols = columns(j, from, n, q);
        let (mut f_sq, mut r0, mut r1) = (0.0, 0.0, 0.0);
        for (i, k) in (from..n).enumerate() {
            let r = j.force[k] - t.force_n[k];
            f_sq += t.force_n[k] * t.force_n[k];
            r0 += r * r;
            r1 += (r + added(&cols, i)).powi(2);
        }
        let norm = f_sq.sqrt().max(1e-300);
        before.push((r0.sqrt() / norm, j.floor_nrmse));
        after.push((r1.sqrt() / norm, j.floor_nrmse));
    }
    if before.is_empty() {
        return None;
    }
    let (g0, g1) = (
        crate::verdict::gap_above_floor(before.iter().copied()),
        crate::verdict::gap_above_floor(after.iter().copied()),
    );
    let reported: Vec<usize> = (0..support.len()).filter(|k| support[*k] < p).collect();
    Some(SparseTerm {
        terms: reported
            .iter()
            .map(|k| BASIS[support[*k]].name.to_string())
            .collect(),
        coefficients: reported.iter().map(|k| physical[*k]).collect(),
        units: reported
            .iter()
            .map(|k| BASIS[support[*k]].unit.to_string())
            .collect(),
        holdout_removed_fraction: if g0 > 0.0 { 1.0 - g1 / g0 } else { 0.0 },
        training_removed_fraction: 1.0 - train_after / y_sq,
    })
}

/// The lines a text report prints of what remains.
pub fn lines(found: Option<&Where>, term: Option<&SparseTerm>) -> Vec<String> {
    let mut out: Vec<String> = found.map(|w| w.summary.clone()).unwrap_or_default();
    if let Some(t) = term {
        let form = t
            .terms
            .iter()
            .zip(&t.coefficients)
            .zip(&t.units)
            .map(|((name, c), unit)| format!("{c:+.4e} {unit} · {name}"))
            .collect::<Vec<_>>()
            .join(" ");
        out.push(format!(
            "a term of this form removes {:.0} % of the remaining held-out gap ({:.0} % of the training residual): F += {form} (a pointer for the next effect, not a named one)",
            100.0 * t.holdout_removed_fraction,
            100.0 * t.training_removed_fraction
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use dbw_ident::data::{Excitation, VelocitySource};

    /// A sinusoidal test whose measured force is `force(x, v)` and a model that gives
    /// `model(x, v)`.
    fn sinusoid(name: &str, current: f64, force: &dyn Fn(f64, f64) -> f64) -> Test {
        let (amp, f_hz, dt) = (0.01, 2.0, 1e-3);
        let n = 3000;
        let w = std::f64::consts::TAU * f_hz;
        let time_s: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        let x: Vec<f64> = time_s.iter().map(|t| amp * (w * t).sin()).collect();
        let v: Vec<f64> = time_s.iter().map(|t| amp * w * (w * t).cos()).collect();
        Test {
            name: name.into(),
            file: "synthetic".into(),
            family: Family::Mrd,
            dataset: "synthetic".into(),
            excitation: Excitation::Sinusoid {
                amplitude_m: amp,
                frequency_hz: f_hz,
            },
            drive: Drive::CurrentA(current),
            force_n: x.iter().zip(&v).map(|(x, v)| force(*x, *v)).collect(),
            time_s,
            displacement_m: x,
            velocity_m_s: v,
            velocity_source: VelocitySource::Column,
            force_smoothing_samples: 1,
            drive_trace: None,
        }
    }

    /// A measured force with a friction the model lacks: the sparse term finds sgn(v)
    /// with the friction's size, on tests at other currents, and removes the held-out gap.
    #[test]
    fn a_missing_friction_is_found_as_a_sign_term_of_its_size() {
        let model = |_: f64, v: f64| 1500.0 * v;
        let truth = |x: f64, v: f64| model(x, v) + 80.0 * smooth_sign(v);
        let train = [sinusoid("a", 0.0, &truth), sinusoid("b", 0.5, &truth)];
        let val = [sinusoid("c", 0.25, &truth)];
        let forces: Vec<Vec<f64>> = train
            .iter()
            .chain(&val)
            .map(|t| {
                t.displacement_m
                    .iter()
                    .zip(&t.velocity_m_s)
                    .map(|(x, v)| model(*x, *v))
                    .collect()
            })
            .collect();
        let judged: Vec<Judged<'_>> = train
            .iter()
            .chain(&val)
            .zip(&forces)
            .enumerate()
            .map(|(k, (t, f))| Judged {
                test: t,
                force: f,
                side: if k < 2 { Side::Train } else { Side::Validate },
                floor_nrmse: 0.0,
                sensitivities: &[],
            })
            .collect();
        let s = sparse_term(&judged).expect("a term");
        assert_eq!(s.terms, ["sgn(v)"], "{s:?}");
        assert!((s.coefficients[0] - 80.0).abs() < 0.5, "{s:?}");
        assert!(s.holdout_removed_fraction > 0.999, "{s:?}");
        assert!(s.training_removed_fraction > 0.999, "{s:?}");
        let w = locate(&judged).expect("validation samples");
        // One drive level, at 0.25 A.
        assert_eq!(w.drive.len(), 1);
        assert_eq!((w.drive[0].lo, w.drive_unit), (0.25, "A"));
        let shares: f64 = w.position.iter().map(|b| b.share).sum();
        assert!((shares - 1.0).abs() < 1e-9);
    }

    /// A residual at one frequency lands in its band; a residual of a stroke near its
    /// reversal lands in the first bins of the stroke since reversal.
    #[test]
    fn a_residual_is_located_in_its_band_and_near_reversal() {
        let model = |_: f64, v: f64| 1500.0 * v;
        // The truth adds a 20 Hz ripple: 10 times the stroke's frequency.
        let t = sinusoid("r", 0.5, &|x, v| model(x, v));
        let mut t = t;
        for (f, time) in t.force_n.iter_mut().zip(&t.time_s) {
            *f += 30.0 * (std::f64::consts::TAU * 20.0 * time).sin();
        }
        let f: Vec<f64> = t
            .displacement_m
            .iter()
            .zip(&t.velocity_m_s)
            .map(|(x, v)| model(*x, *v))
            .collect();
        let j = [Judged {
            test: &t,
            force: &f,
            side: Side::Validate,
            floor_nrmse: 0.0,
            sensitivities: &[],
        }];
        let w = locate(&j).expect("samples");
        let band = w
            .frequency
            .iter()
            .find(|b| b.lo_hz == 10.0)
            .expect("the 10-30 Hz band");
        assert!(band.residual_share > 0.95, "{:?}", w.frequency);
        assert!(band.force_share < 0.05, "{:?}", w.frequency);
        // The stroke since reversal: 0 at a turning point, the whole 20 mm at the next.
        let s = stroke_since_reversal(&t.displacement_m);
        let top = s.iter().copied().fold(0.0, f64::max);
        assert!((top - 0.02).abs() < 1e-4, "{top}");
    }

    /// A residual only near reversal (|v| below a tenth of its peak) is all in the lowest
    /// speed bin, and the summary says so.
    #[test]
    fn a_residual_at_low_speed_is_located_there() {
        let mut t = sinusoid("l", 1.0, &|_, v| 1500.0 * v);
        let f = t.force_n.clone();
        let peak = t.velocity_m_s.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        for (force, v) in t.force_n.iter_mut().zip(&t.velocity_m_s) {
            if v.abs() < 0.1 * peak {
                *force += 50.0;
            }
        }
        let j = [Judged {
            test: &t,
            force: &f,
            side: Side::Validate,
            floor_nrmse: 0.0,
            sensitivities: &[],
        }];
        let w = locate(&j).expect("samples");
        assert!(w.speed[0].share > 0.999, "{:?}", w.speed);
        assert!(
            w.summary
                .iter()
                .any(|s| s.starts_with("|v| / peak 0 to 0.2")),
            "{:?}",
            w.summary
        );
    }
}
