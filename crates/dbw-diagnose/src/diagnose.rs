//! The diagnosis of a measured run against the model: where the gap lies, which effect of
//! the library causes it, how far it shrinks once added, judged on data the fit never saw.
//!
//! 1. **Floors and replays.** Every block is replayed open loop on its recorded inputs
//!    ([`crate::replay`]); each output channel's residual is measured against its floor
//!    ([`crate::floor`]) as χ² = mean square residual / floor², about 1 (or less) where the
//!    model is right. A block is significant when its training χ² exceeds 1 by more than
//!    the floor's own uncertainty ([`FLOOR_UNCERTAINTY`]) and [`SIGNIFICANCE_Z`] standard
//!    errors of a χ² of its effective sample count.
//! 2. **Candidates.** Every library effect whose footprint (the blocks whose replays it
//!    changes) meets a significant block is fitted on the training part by least squares
//!    on the footprint's residuals in floor units (a grid over its physical range, then
//!    Levenberg-Marquardt), with standard errors from the Jacobian inflated by the
//!    residuals' autocorrelation time.
//! 3. **Choice.** Each candidate is judged on the held-out part: the χ² it removes from its
//!    footprint, as a fraction of the excess there. The best is kept only if it removes at
//!    least [`CLEAR_MARGIN`] of that excess, more than its parameters' penalty, and neither
//!    its main (first) parameter nor all of them ended on the edge of its physical range
//!    (an effect pushed to its bound is standing in for something else). Then the remaining residual is diagnosed again, up
//!    to `max_effects`, and the chosen effects are refitted together.
//! 4. **Verdict.** `none` when no block was significant; `explained` when every block that
//!    was is left with a held-out χ² of at most [`EXPLAINED_CHI2`] (or not significant);
//!    `unexplained` otherwise, naming where the gap lies.

use std::ops::Range;
use std::time::Instant;

use dbw_ident::optim::{LmConfig, jacobian, levenberg_marquardt, par_map};
use dbw_physics::effects::{Block, CATALOGUE, EffectInfo, EffectSetting};
use dbw_physics::params::{ControllerParams, DamperKind};
use dbw_physics::runner::Scenario;
use serde::Serialize;

use crate::closed_loop::{self, ClosedLoop};
use crate::floor::{self, ChannelFloor, NoiseEstimate};
use crate::hypothesis::{Hypothesis, footprint};
use crate::replay::{BlockReplay, StrokeFrom};
use crate::series::Series;
use crate::stats::{self, ChannelStats};
use crate::verdict::Status;

/// How many standard errors above 1 a block's χ² must be to count as a gap.
pub const SIGNIFICANCE_Z: f64 = 4.0;

/// How far above 1 a block's χ² may be for want of a better floor: the floor is estimated,
/// to about 5 % of its r.m.s. on a minute of data, and a χ² within that of 1 is no gap.
pub const FLOOR_UNCERTAINTY: f64 = 0.1;

/// The least share of its footprint's excess an effect must remove on the held-out part to
/// be chosen.
pub const CLEAR_MARGIN: f64 = 0.5;

/// The most held-out χ² a block that was significant may keep for its gap to count as
/// explained: its residual at most √2 times its floor. What an effect leaves beyond that,
/// however small a share of a large gap it is, is a gap the library does not explain (a
/// bump stop fitted to a progressive spring removes nine tenths of the gap and leaves four
/// times the floor).
pub const EXPLAINED_CHI2: f64 = 2.0;

/// How many consecutive segments the held-out part is cut into to judge an effect's
/// consistency: an effect that raises the χ² of its footprint on most of them is not kept,
/// and a kept one names those it does not lower.
pub const HELD_OUT_SEGMENTS: usize = 4;

/// The blocks that are replayed.
pub const REPLAYED: [Block; 4] = [Block::Controller, Block::Drive, Block::Damper, Block::Plant];

/// Settings of a diagnosis.
#[derive(Debug, Clone)]
pub struct Options {
    /// The held-out share at the end of the run (when there is no second run).
    pub holdout_fraction: f64,
    /// The effects that may be tried (None: the whole vehicle library).
    pub effects: Option<Vec<&'static EffectInfo>>,
    /// The most effects chosen one after another.
    pub max_effects: usize,
    /// Threads for the candidates' fits.
    pub threads: usize,
    /// Time at the start of a run (and of a held-out run) not scored: the model's
    /// unmeasured states (the Bouc-Wen z, a low-pass) forget their start [s].
    pub warmup_s: f64,
    /// Seed of the floor's noise copy.
    pub seed: u64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            holdout_fraction: 0.3,
            effects: None,
            max_effects: 2,
            threads: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
                .min(2),
            warmup_s: 1.0,
            seed: 1,
        }
    }
}

/// The runs a diagnosis reads: the training run and range, and the held-out one.
#[derive(Debug, Clone)]
pub struct Parts {
    /// The training run.
    pub train: Series,
    /// Its scored steps.
    pub train_range: Range<usize>,
    /// The held-out run (the same as the training one when it is split).
    pub holdout: Series,
    /// Its scored steps.
    pub holdout_range: Range<usize>,
    /// Whether the held-out part is a second run.
    pub separate: bool,
}

impl Parts {
    /// One run split at `1 − fraction`.
    pub fn split(series: Series, fraction: f64, warmup_s: f64) -> Parts {
        let n = series.len();
        let warm = ((warmup_s / series.period_s).round() as usize).min(n);
        let cut = (((1.0 - fraction) * n as f64).round() as usize).clamp(warm, n);
        Parts {
            train: series.clone(),
            train_range: warm..cut,
            holdout: series,
            holdout_range: cut..n,
            separate: false,
        }
    }

    /// A training run and a held-out run.
    pub fn two_runs(train: Series, holdout: Series, warmup_s: f64) -> Parts {
        let w = |s: &Series| ((warmup_s / s.period_s).round() as usize).min(s.len());
        Parts {
            train_range: w(&train)..train.len(),
            holdout_range: w(&holdout)..holdout.len(),
            train,
            holdout,
            separate: true,
        }
    }
}

/// One channel of a block in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelResult {
    /// The channel.
    pub channel: &'static str,
    /// NRMSE on the training part.
    pub nrmse: f64,
    /// NRMSE on the held-out part.
    pub holdout_nrmse: f64,
    /// The floor as an NRMSE.
    pub floor_nrmse: f64,
    /// The floor's parts [unit].
    pub floor: ChannelFloor,
    /// Mean residual on the training part [unit].
    pub mean_residual: f64,
}

/// One block in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BlockResult {
    /// The block.
    pub block: Block,
    /// NRMSE over its channels (r.m.s. of their NRMSEs) on the training part.
    pub nrmse: f64,
    /// The same on the held-out part.
    pub holdout_nrmse: f64,
    /// The floor as an NRMSE.
    pub floor_nrmse: f64,
    /// χ² on the training part (1: at the floor).
    pub chi2: f64,
    /// The χ² a significant gap must exceed.
    pub chi2_threshold: f64,
    /// Whether the gap is significant.
    pub significant: bool,
    /// Its channels.
    pub channels: Vec<ChannelResult>,
    /// How the training residual correlates with the block's inputs.
    pub correlations: Vec<(String, f64)>,
}

/// A candidate effect, fitted and judged.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// The effect.
    pub effect: &'static str,
    /// Its block.
    pub block: Block,
    /// Fitted parameters, in the units of the library.
    pub parameters: serde_json::Map<String, serde_json::Value>,
    /// Their standard errors (null where there is none).
    pub standard_errors: serde_json::Map<String, serde_json::Value>,
    /// The footprint's NRMSE on the held-out part without it.
    pub holdout_nrmse_before: f64,
    /// With it.
    pub holdout_nrmse_after: f64,
    /// The share of the footprint's held-out excess it removes.
    pub explained_fraction: f64,
    /// Whether a parameter ended on the edge of its physical range.
    pub on_bound: bool,
    /// Parameters outside the range a physical cause of the effect's name gives, each
    /// with what the value points at instead (empty: plausible). Such a fit is never kept.
    pub implausible: Vec<String>,
    /// Which round of the search it belongs to (1: the first effect).
    pub round: usize,
    /// The training cost before and after (χ² sums).
    pub training_cost: (f64, f64),
    /// Wall time of its fit and judgement [s].
    pub wall_s: f64,
}

/// A held-out segment's χ² (of an effect's footprint) before and after the effect.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SegmentChange {
    /// The segment, 1 to [`HELD_OUT_SEGMENTS`] in time order.
    pub segment: usize,
    /// χ² before the effect.
    pub chi2_before: f64,
    /// After.
    pub chi2_after: f64,
    /// Whether the effect lowers it (or leaves it within the consistency tolerance).
    pub helps: bool,
}

/// One effect of the verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VerdictEffect {
    /// The effect.
    pub effect: &'static str,
    /// Its block.
    pub block: Block,
    /// Its parameters.
    pub parameters: serde_json::Map<String, serde_json::Value>,
    /// Their standard errors.
    pub standard_errors: serde_json::Map<String, serde_json::Value>,
    /// Their 95 % intervals, [low, high].
    pub interval_95: serde_json::Map<String, serde_json::Value>,
    /// The share of the held-out gap above the floor (of the blocks that departed) it
    /// removed when it was added.
    pub removed_fraction: f64,
    /// Its footprint's χ² on each held-out segment before and after it.
    pub per_segment: Vec<SegmentChange>,
}

/// The verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// `none`, `explained`, `partial` or `unexplained`.
    pub status: Status,
    /// The kept effects (explained or partial).
    pub effects: Vec<VerdictEffect>,
    /// The share of the held-out gap above the floor (Σ χ² − 1 over the blocks that
    /// departed, where positive) the kept effects leave (1 with none kept).
    pub remaining_fraction: f64,
    /// Why, in words.
    pub reason: String,
}

/// How far the gap shrinks, closed loop on the held-out part.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Shrink {
    /// Closed-loop signal NRMSE of the nominal model.
    pub holdout_nrmse_before: f64,
    /// With the chosen effects.
    pub holdout_nrmse_after: f64,
    /// The noise floor of that NRMSE.
    pub holdout_nrmse_floor: f64,
    /// Mean relative gap of the comfort and road-holding indices, nominal.
    pub index_gap_before: f64,
    /// With the chosen effects.
    pub index_gap_after: f64,
    /// The share of the gap above the noise removed: 1 − √(after² − floor²)/√(before² − floor²).
    pub fraction: f64,
}

/// The damper block's remainder: its force residual after the chosen effects, on the
/// training and held-out parts, described as the bench's is.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DamperRemainder {
    /// Where the held-out residual lies.
    #[serde(rename = "where")]
    pub located: Option<crate::remainder::Where>,
    /// A sparse term fitted on the training part, judged on the held-out part.
    pub sparse_term: Option<crate::remainder::SparseTerm>,
}

/// Everything a diagnosis found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Diagnosis {
    /// The damper of the run.
    pub damper: DamperKind,
    /// Training and held-out steps.
    pub train_steps: usize,
    /// Held-out steps.
    pub holdout_steps: usize,
    /// Whether the held-out part is a second run.
    pub holdout_separate: bool,
    /// How the damper's stroke is rebuilt between samples.
    pub stroke_from: &'static str,
    /// The noise of every channel.
    pub noise: Vec<NoiseEstimate>,
    /// The closed-loop gap of the nominal model.
    pub gap: ClosedLoop,
    /// The blocks, ranked by their excess (the largest first).
    pub blocks: Vec<BlockResult>,
    /// The block the gap lies in (None when there is none).
    pub located_block: Option<Block>,
    /// Every candidate tried.
    pub candidates: Vec<Candidate>,
    /// The verdict.
    pub verdict: Verdict,
    /// How far the gap shrinks.
    pub shrink: Shrink,
    /// The corrected model's closed loop on the held-out part.
    pub corrected: Option<ClosedLoop>,
    /// Each accelerometer against its velocity ([`crate::identity`]); empty where no
    /// velocity is measured.
    pub identities: Vec<crate::identity::ChannelIdentity>,
    /// Where the damper block's held-out residual lies and a sparse term for it, when a gap
    /// remains in the damper block (`partial` or `unexplained`); see [`crate::remainder`].
    pub remainder: Option<DamperRemainder>,
    /// The record's sensor set and the blocks it leaves unreplayed ([`crate::sensors`]).
    pub sensors: crate::sensors::SensorSummary,
    /// What was noticed on the way.
    pub notes: Vec<String>,
    /// Wall time [s].
    pub wall_s: f64,
    /// The chosen effects, for a parameter file.
    #[serde(skip)]
    pub chosen: Vec<EffectSetting>,
    /// Their standard errors, parameter by parameter.
    #[serde(skip)]
    pub chosen_standard_errors: Vec<Vec<Option<f64>>>,
    /// How the damper's stroke was rebuilt.
    #[serde(skip)]
    pub stroke: StrokeFrom,
}

/// A block's scored state under a hypothesis.
#[derive(Debug, Clone)]
struct Scored {
    replays: Vec<BlockReplay>,
}

fn replays_for(
    h: &Hypothesis,
    s: &Series,
    blocks: &[Block],
    from: StrokeFrom,
    range: &Range<usize>,
) -> Scored {
    Scored {
        replays: h.replay(s, blocks, from, range),
    }
}

/// Floors per block and channel.
#[derive(Debug, Clone)]
struct Floors {
    per_block: Vec<(Block, Vec<ChannelFloor>)>,
}

impl Floors {
    fn of(&self, block: Block) -> Option<&Vec<ChannelFloor>> {
        self.per_block
            .iter()
            .find(|(b, _)| *b == block)
            .map(|(_, f)| f)
    }
}

/// χ² of a block replay over a range: mean over channels of MS/floor², against the whole
/// floor (`noise_only` false) or the noise alone.
fn chi2_of(
    replay: &BlockReplay,
    floors: &[ChannelFloor],
    range: &Range<usize>,
    noise_only: bool,
) -> f64 {
    let mut total = 0.0;
    let mut n = 0;
    for (c, f) in replay.channels.iter().zip(floors) {
        let st = stats::channel_stats(c, range);
        if st.samples == 0 {
            continue;
        }
        let fl = if noise_only { f.noise() } else { f.total() }.max(1e-300);
        total += (st.rms_residual / fl).powi(2);
        n += 1;
    }
    if n == 0 { 0.0 } else { total / n as f64 }
}

fn chi2(replay: &BlockReplay, floors: &[ChannelFloor], range: &Range<usize>) -> f64 {
    chi2_of(replay, floors, range, false)
}

fn nrmse_of(stats: &[ChannelStats]) -> f64 {
    let v: Vec<f64> = stats
        .iter()
        .filter(|s| s.samples > 0)
        .map(|s| s.nrmse().powi(2))
        .collect();
    if v.is_empty() {
        0.0
    } else {
        (v.iter().sum::<f64>() / v.len() as f64).sqrt()
    }
}

/// The effective sample count of a block's residual over a range (samples / the mean
/// autocorrelation time of its channels).
fn effective_samples(replay: &BlockReplay, range: &Range<usize>) -> f64 {
    let mut n = 0.0;
    let mut k = 0;
    for c in &replay.channels {
        let r = stats::residuals(c, range);
        if r.is_empty() {
            continue;
        }
        n += r.len() as f64 / stats::autocorrelation_time(&r);
        k += 1;
    }
    if k == 0 { 1.0 } else { (n / k as f64).max(1.0) }
}

/// The residual in floor units of `replays` over `range`, every channel of `blocks`.
fn scaled_residuals(
    replays: &[BlockReplay],
    floors: &Floors,
    blocks: &[Block],
    range: &Range<usize>,
) -> Vec<f64> {
    let mut out = Vec::new();
    for r in replays.iter().filter(|r| blocks.contains(&r.block)) {
        let Some(fl) = floors.of(r.block) else {
            continue;
        };
        for (c, f) in r.channels.iter().zip(fl) {
            let scale = 1.0 / f.total().max(1e-300);
            let nch = r.channels.len() as f64;
            // Each channel weighs as its block's mean: 1/√(channels) per channel.
            let w = scale / nch.sqrt();
            let end = range.end.min(c.model.len());
            for i in range.start.min(end)..end {
                let (m, y) = (c.model[i], c.measured[i]);
                if y.is_finite() {
                    // A model value lost to a parameter the model cannot run counts as a
                    // large residual, not as a missing one.
                    out.push(if m.is_finite() { (m - y) * w } else { 1e3 });
                }
            }
        }
    }
    out
}

fn json_map(
    pairs: impl IntoIterator<Item = (String, serde_json::Value)>,
) -> serde_json::Map<String, serde_json::Value> {
    pairs.into_iter().collect()
}

/// A fit with its held-out χ² per footprint block, its footprint's held-out NRMSE and its
/// footprint's χ² on each held-out segment.
type Judged = (Fitted, Vec<HeldOut>, f64, Vec<f64>);

/// A candidate's fit on the training part.
#[derive(Debug, Clone)]
struct Fitted {
    setting: EffectSetting,
    standard_errors: Vec<Option<f64>>,
    on_bound: bool,
    cost_before: f64,
    cost_after: f64,
    wall_s: f64,
}

fn value_of(p: &dbw_physics::effects::EffectParameter, u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    if p.log_scale {
        p.fit_lo * (p.fit_hi / p.fit_lo).powf(u)
    } else {
        p.fit_lo + u * (p.fit_hi - p.fit_lo)
    }
}

fn unit_per_value(p: &dbw_physics::effects::EffectParameter, v: f64) -> f64 {
    if p.log_scale {
        1.0 / (v * (p.fit_hi / p.fit_lo).ln())
    } else {
        1.0 / (p.fit_hi - p.fit_lo)
    }
}

/// Fits `info` on top of `base` to the training part.
fn fit_candidate(
    info: &'static EffectInfo,
    base: &Hypothesis,
    parts: &Parts,
    floors: &Floors,
    from: StrokeFrom,
) -> Option<Fitted> {
    fit_candidate_on(info, base, &parts.train, &parts.train_range, floors, from)
}

/// [`fit_candidate`] on the steps `range` of `train`.
fn fit_candidate_on(
    info: &'static EffectInfo,
    base: &Hypothesis,
    train: &Series,
    range: &Range<usize>,
    floors: &Floors,
    from: StrokeFrom,
) -> Option<Fitted> {
    let blocks = footprint(info);
    let k = info.parameters.len();
    let cost_of = |r: &[f64]| r.iter().map(|x| x * x).sum::<f64>();
    let base_r = scaled_residuals(
        &replays_for(base, train, &blocks, from, range).replays,
        floors,
        &blocks,
        range,
    );
    let cost_before = cost_of(&base_r);
    let setting_at = |u: &[f64]| EffectSetting {
        info,
        values: info
            .parameters
            .iter()
            .zip(u)
            .map(|(p, &x)| value_of(p, x))
            .collect(),
    };
    let residual_fn = |u: &[f64]| -> Vec<f64> {
        let h = base.with(setting_at(u));
        scaled_residuals(
            &replays_for(&h, train, &blocks, from, range).replays,
            floors,
            &blocks,
            range,
        )
    };
    if k == 0 {
        let r = residual_fn(&[]);
        return Some(Fitted {
            setting: setting_at(&[]),
            standard_errors: Vec::new(),
            on_bound: false,
            cost_before,
            cost_after: cost_of(&r),
            wall_s: 0.0,
        });
    }
    // A grid over the physical range, then Levenberg-Marquardt from its best point.
    let per_axis = if k == 1 { 9 } else { 5 };
    let mut grid: Vec<Vec<f64>> = vec![vec![]];
    for _ in 0..k {
        grid = grid
            .into_iter()
            .flat_map(|g| {
                (0..per_axis).map(move |j| {
                    let mut g = g.clone();
                    g.push(j as f64 / (per_axis - 1) as f64);
                    g
                })
            })
            .collect();
    }
    let mut best = (f64::INFINITY, grid[0].clone());
    for u in &grid {
        let c = cost_of(&residual_fn(u));
        if c < best.0 {
            best = (c, u.clone());
        }
    }
    let lm = levenberg_marquardt(
        &best.1,
        &residual_fn,
        &LmConfig {
            max_iterations: 12,
            step: 1e-4,
            threads: 1,
            tolerance: 1e-6,
        },
    );
    let (u, cost_after) = if lm.cost <= best.0 {
        (lm.u.clone(), lm.cost)
    } else {
        (best.1.clone(), best.0)
    };
    let r = residual_fn(&u);
    // An effect whose main (first) parameter, or every one, ended on the edge of its
    // physical range stands in for something else (a bump stop at zero clearance is a
    // stiffer spring).
    let edge: Vec<bool> = u.iter().map(|x| *x < 1e-3 || *x > 1.0 - 1e-3).collect();
    let on_bound = edge.first().copied().unwrap_or(false) || edge.iter().all(|e| *e);
    // Standard errors: s²·τ·(JᵀJ)⁻¹ in unit coordinates, then in physical units.
    let jac = jacobian(&u, &r, &residual_fn, 1e-4, 1);
    let mut jtj = nalgebra::DMatrix::<f64>::zeros(k, k);
    for a in 0..k {
        for b in 0..k {
            jtj[(a, b)] = jac[a].iter().zip(&jac[b]).map(|(x, y)| x * y).sum();
        }
    }
    let dof = (r.len() as f64 - k as f64).max(1.0);
    let tau = stats::autocorrelation_time(&r);
    let s2 = cost_after / dof;
    let setting = setting_at(&u);
    let standard_errors = match jtj.try_inverse() {
        Some(inv) => (0..k)
            .map(|a| {
                let var = inv[(a, a)] * s2 * tau;
                (var.is_finite() && var >= 0.0 && !(u[a] < 1e-3 || u[a] > 1.0 - 1e-3))
                    .then(|| var.sqrt() / unit_per_value(&info.parameters[a], setting.values[a]))
            })
            .collect(),
        None => vec![None; k],
    };
    Some(Fitted {
        setting,
        standard_errors,
        on_bound,
        cost_before,
        cost_after,
        wall_s: 0.0,
    })
}

/// Training sub-blocks of [`split_standard_errors`].
pub const SPLIT_FITS: usize = 3;

/// Each chosen effect's standard errors, widened to the spread of its fits on
/// [`SPLIT_FITS`] separate parts of the training run (the others held at their values):
/// the Jacobian's standard error counts the noise only, while a model that is not quite the
/// truth (the road, a car's other small departures) moves the estimate from one stretch of
/// road to the next; the standard error of the mean of the split fits, s/√K, measures that.
/// The larger of the two is kept; a parameter without a Jacobian standard error (on a
/// bound) stays without one. Sub-blocks shorter than 2000 steps are not split.
fn split_standard_errors(
    chosen: &[EffectSetting],
    se: Vec<Vec<Option<f64>>>,
    nominal: &Hypothesis,
    parts: &Parts,
    floors: &Floors,
    from: StrokeFrom,
) -> Vec<Vec<Option<f64>>> {
    let r = parts.train_range.clone();
    let len = r.len() / SPLIT_FITS;
    if len < 2000 {
        return se;
    }
    chosen
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let own = se.get(i).cloned().unwrap_or_default();
            let mut base = nominal.clone();
            for (j, o) in chosen.iter().enumerate() {
                if j != i {
                    base = base.with(o.clone());
                }
            }
            let fits: Vec<Vec<f64>> = (0..SPLIT_FITS)
                .filter_map(|k| {
                    let sub = r.start + k * len..r.start + (k + 1) * len;
                    fit_candidate_on(s.info, &base, &parts.train, &sub, floors, from)
                        .map(|f| f.setting.values)
                })
                .collect();
            if fits.len() < 2 {
                return own;
            }
            let n = fits.len() as f64;
            (0..s.values.len())
                .map(|p| {
                    let jac = own.get(p).copied().flatten()?;
                    let mean = fits.iter().map(|f| f[p]).sum::<f64>() / n;
                    let var = fits.iter().map(|f| (f[p] - mean).powi(2)).sum::<f64>() / (n - 1.0);
                    let split = (var / n).sqrt();
                    Some(if split.is_finite() {
                        jac.max(split)
                    } else {
                        jac
                    })
                })
                .collect()
        })
        .collect()
}

/// Refits every chosen effect together, starting from their sizes.
fn refit_jointly(
    chosen: &[EffectSetting],
    nominal: &Hypothesis,
    parts: &Parts,
    floors: &Floors,
    from: StrokeFrom,
) -> Vec<EffectSetting> {
    let dims: Vec<(usize, usize)> = chosen
        .iter()
        .enumerate()
        .flat_map(|(e, s)| (0..s.info.parameters.len()).map(move |p| (e, p)))
        .collect();
    if dims.is_empty() || chosen.len() < 2 {
        return chosen.to_vec();
    }
    let blocks: Vec<Block> = {
        let mut b: Vec<Block> = chosen.iter().flat_map(|s| footprint(s.info)).collect();
        b.sort();
        b.dedup();
        b
    };
    let build = |u: &[f64]| -> Vec<EffectSetting> {
        let mut out = chosen.to_vec();
        for (&(e, p), &x) in dims.iter().zip(u) {
            out[e].values[p] = value_of(&chosen[e].info.parameters[p], x);
        }
        out
    };
    let residual_fn = |u: &[f64]| -> Vec<f64> {
        let mut h = nominal.clone();
        for s in build(u) {
            h = h.with(s);
        }
        scaled_residuals(
            &replays_for(&h, &parts.train, &blocks, from, &parts.train_range).replays,
            floors,
            &blocks,
            &parts.train_range,
        )
    };
    let u0: Vec<f64> = dims
        .iter()
        .map(|&(e, p)| {
            let par = &chosen[e].info.parameters[p];
            let v = chosen[e].values[p];
            if par.log_scale {
                (v / par.fit_lo).ln() / (par.fit_hi / par.fit_lo).ln()
            } else {
                (v - par.fit_lo) / (par.fit_hi - par.fit_lo)
            }
        })
        .collect();
    let lm = levenberg_marquardt(
        &u0,
        &residual_fn,
        &LmConfig {
            max_iterations: 10,
            step: 1e-4,
            threads: 1,
            tolerance: 1e-7,
        },
    );
    build(&lm.u)
}

/// The held-out gap above the floor of the `significant` blocks: Σ χ² − 1, where positive.
fn significant_excess(scores: &[HeldOut], significant: &[Block]) -> f64 {
    scores
        .iter()
        .filter(|h| significant.contains(&h.block) && h.block != Block::Controller)
        .map(|h| crate::verdict::excess(h.chi2))
        .sum()
}

/// A block's held-out χ², against the whole floor and against the noise alone.
#[derive(Debug, Clone, Copy, PartialEq)]
struct HeldOut {
    block: Block,
    chi2: f64,
    chi2_noise: f64,
}

/// The held-out χ² of each footprint block and the footprint's NRMSE.
fn holdout_score(
    h: &Hypothesis,
    parts: &Parts,
    floors: &Floors,
    blocks: &[Block],
    from: StrokeFrom,
) -> (Vec<HeldOut>, f64) {
    let (chis, nrmse, _) = holdout_scores(h, parts, floors, blocks, from);
    (chis, nrmse)
}

/// The held-out part's [`HELD_OUT_SEGMENTS`] consecutive ranges.
fn held_out_segments(range: &Range<usize>) -> Vec<Range<usize>> {
    let n = range.len();
    (0..HELD_OUT_SEGMENTS)
        .map(|i| {
            range.start + i * n / HELD_OUT_SEGMENTS..range.start + (i + 1) * n / HELD_OUT_SEGMENTS
        })
        .collect()
}

/// [`holdout_score`] and the footprint's χ² (the mean over its blocks) on each held-out
/// segment.
fn holdout_scores(
    h: &Hypothesis,
    parts: &Parts,
    floors: &Floors,
    blocks: &[Block],
    from: StrokeFrom,
) -> (Vec<HeldOut>, f64, Vec<f64>) {
    let sc = replays_for(h, &parts.holdout, blocks, from, &parts.holdout_range);
    let mut chis = Vec::new();
    let mut all_stats = Vec::new();
    let segments = held_out_segments(&parts.holdout_range);
    let mut per_segment = vec![0.0; segments.len()];
    let mut counted = 0usize;
    for r in &sc.replays {
        if let Some(fl) = floors.of(r.block) {
            chis.push(HeldOut {
                block: r.block,
                chi2: chi2(r, fl, &parts.holdout_range),
                chi2_noise: chi2_of(r, fl, &parts.holdout_range, true),
            });
            all_stats.extend(stats::block_stats(r, &parts.holdout_range));
            for (acc, seg) in per_segment.iter_mut().zip(&segments) {
                *acc += chi2(r, fl, seg);
            }
            counted += 1;
        }
    }
    for acc in &mut per_segment {
        *acc /= counted.max(1) as f64;
    }
    (chis, nrmse_of(&all_stats), per_segment)
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n < 3 {
        return 0.0;
    }
    let ma = a[..n].iter().sum::<f64>() / n as f64;
    let mb = b[..n].iter().sum::<f64>() / n as f64;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (x, y) = (a[i] - ma, b[i] - mb);
        sab += x * y;
        saa += x * x;
        sbb += y * y;
    }
    if saa <= 0.0 || sbb <= 0.0 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

/// How a block's residual correlates with its inputs over `range`.
fn input_correlations(r: &BlockReplay, s: &Series, range: &Range<usize>) -> Vec<(String, f64)> {
    let Some(c) = r.channels.first() else {
        return Vec::new();
    };
    let inputs: Vec<(&str, &Vec<f64>)> = match r.block {
        Block::Controller => vec![
            ("suspension_deflection_m", &s.deflection),
            ("suspension_velocity_m_s", &s.deflection_rate),
        ],
        Block::Drive => vec![
            ("current_demand_a", &s.current_demand),
            ("pressure_demand_pa", &s.pressure_demand),
        ],
        Block::Damper => vec![
            ("suspension_velocity_m_s", &s.deflection_rate),
            ("suspension_deflection_m", &s.deflection),
            ("current_a", &s.current),
            ("actuator_pressure_pa", &s.pressure),
        ],
        Block::Plant => vec![
            ("suspension_deflection_m", &s.deflection),
            ("sprung_acceleration_m_s2", &s.a1),
            ("tyre_deflection_m", &s.tyre),
            ("unsprung_velocity_m_s", &s.v2),
            ("force_n", &s.force),
        ],
        _ => Vec::new(),
    };
    let end = range.end.min(c.model.len());
    let mut out = Vec::new();
    for (name, x) in inputs {
        let (mut ra, mut xb, mut xa) = (Vec::new(), Vec::new(), Vec::new());
        let from = range.start.min(end);
        for ((&m, &y), &v) in c.model[from..end]
            .iter()
            .zip(&c.measured[from..end])
            .zip(&x[from..end])
        {
            if m.is_finite() && y.is_finite() && v.is_finite() {
                ra.push(m - y);
                xb.push(v);
                xa.push(v.abs());
            }
        }
        if ra.len() > 10 {
            out.push((name.to_string(), correlation(&ra, &xb)));
            out.push((format!("|{name}|"), correlation(&ra, &xa)));
        }
    }
    out
}

/// The library's candidates for a damper of `kind`, restricted to `allowed`.
pub fn vehicle_library(
    kind: DamperKind,
    allowed: Option<&[&'static EffectInfo]>,
) -> Vec<&'static EffectInfo> {
    CATALOGUE
        .iter()
        .filter(|e| e.library.for_vehicle())
        .filter(|e| e.dampers.contains(&kind))
        .filter(|e| allowed.is_none_or(|a| a.iter().any(|x| x.name == e.name)))
        .collect()
}

/// The controller NRMSE of `params` on the recorded car states of `s` over `range`.
fn controller_nrmse(params: &ControllerParams, s: &Series, range: &Range<usize>) -> f64 {
    crate::replay::controller(s, params, range.end)
        .map_or(f64::INFINITY, |r| nrmse_of(&stats::block_stats(&r, range)))
}

/// The controller that gave the recorded commands: the one of the parameter files, or the
/// crisp VSC, the fuzzy VSC or a constant command with their settings fitted to the
/// commands, when one of those replays them far better (a car runs the controller it runs;
/// the diagnosis is of the physics). Returns the controller and what was found.
fn identify_controller(
    given: &ControllerParams,
    s: &Series,
    range: &Range<usize>,
) -> (ControllerParams, Option<String>) {
    if crate::replay::controller(s, given, range.end).is_none() {
        return (given.clone(), None);
    }
    // A constant recorded command has no spread: its NRMSE is infinite for any residual.
    let base = controller_nrmse(given, s, range);
    if base < 0.02 {
        return (given.clone(), None);
    }
    let pressure = given.actuator == DamperKind::Fd;
    let fit = |dims: usize,
               build: &(dyn Fn(&[f64]) -> ControllerParams + Sync)|
     -> (ControllerParams, f64) {
        let residual = |u: &[f64]| -> Vec<f64> {
            let p = build(u);
            crate::replay::controller(s, &p, range.end)
                .map_or(vec![1e3], |r| stats::residuals(&r.channels[0], range))
        };
        let per = if dims == 1 { 25 } else { 9 };
        let mut best = (f64::INFINITY, vec![0.5; dims]);
        let mut grid: Vec<Vec<f64>> = vec![vec![]];
        for _ in 0..dims {
            grid = grid
                .into_iter()
                .flat_map(|g| {
                    (0..per).map(move |j| {
                        let mut g = g.clone();
                        g.push(j as f64 / (per - 1) as f64);
                        g
                    })
                })
                .collect();
        }
        for u in &grid {
            let c: f64 = residual(u).iter().map(|x| x * x).sum();
            if c < best.0 {
                best = (c, u.clone());
            }
        }
        let lm = levenberg_marquardt(
            &best.1,
            &residual,
            &LmConfig {
                max_iterations: 15,
                step: 1e-4,
                threads: 1,
                tolerance: 1e-8,
            },
        );
        let p = build(&lm.u);
        let e = controller_nrmse(&p, s, range);
        (p, e)
    };
    let log = |lo: f64, hi: f64, u: f64| lo * (hi / lo).powf(u.clamp(0.0, 1.0));
    let fuzzy = fit(2, &|u: &[f64]| {
        let mut p = given.clone();
        p.law = dbw_physics::params::ControlLaw::Fuzzy;
        p.fuzzy.deflection_scale_m = log(1e-4, 0.2, u[0]);
        p.fuzzy.velocity_scale_m_per_s = log(1e-3, 3.0, u[1]);
        p
    });
    let vsc = fit(1, &|u: &[f64]| {
        let mut p = given.clone();
        p.law = dbw_physics::params::ControlLaw::Vsc;
        p.vsc.gain_delta = log(0.01, 20.0, u[0]);
        p
    });
    let recorded = if pressure {
        &s.pressure_demand
    } else {
        &s.current_demand
    };
    let vals: Vec<f64> = recorded[range.clone()]
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    let mean = vals.iter().sum::<f64>() / vals.len().max(1) as f64;
    let mut passive = given.clone();
    passive.law = dbw_physics::params::ControlLaw::Passive;
    if pressure {
        passive.passive_pressure_pa = mean.clamp(0.0, passive.max_pressure_pa);
    } else {
        passive.passive_current_a = mean.clamp(0.0, passive.max_current_a);
    }
    let passive_e = controller_nrmse(&passive, s, range);
    let mut options = [
        (fuzzy.0, fuzzy.1, "the fuzzy VSC"),
        (vsc.0, vsc.1, "the crisp VSC of eq 10"),
        (passive, passive_e, "a constant command"),
    ];
    options.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (best, e, what) = options[0].clone();
    if e < 0.5 * base || (base.is_infinite() && e.is_finite()) {
        let settings = match best.law {
            dbw_physics::params::ControlLaw::Fuzzy => format!(
                "deflection scale {:.4e} m, velocity scale {:.4e} m/s",
                best.fuzzy.deflection_scale_m, best.fuzzy.velocity_scale_m_per_s
            ),
            dbw_physics::params::ControlLaw::Vsc => format!("gain {:.4}", best.vsc.gain_delta),
            dbw_physics::params::ControlLaw::Skyhook => {
                format!("c_sky {:.0} N s/m", best.classic.skyhook_damping_n_s_per_m)
            }
            dbw_physics::params::ControlLaw::Groundhook => format!(
                "c_gnd {:.0} N s/m",
                best.classic.groundhook_damping_n_s_per_m
            ),
            dbw_physics::params::ControlLaw::Add | dbw_physics::params::ControlLaw::SkyhookAdd => {
                format!(
                    "hard {:.0} N s/m, soft {:.0} N s/m, crossover {:.2} Hz",
                    best.classic.hard_damping_n_s_per_m,
                    best.classic.soft_damping_n_s_per_m,
                    best.classic.mix_crossover_hz
                )
            }
            dbw_physics::params::ControlLaw::Passive => {
                if pressure {
                    format!("{:.4e} Pa", best.passive_pressure_pa)
                } else {
                    format!("{:.4} A", best.passive_current_a)
                }
            }
        };
        let note = format!(
            "the recorded commands are those of {what} ({settings}): command NRMSE {e:.4}, against {base:.4} for the controller of the parameter files; the model runs that controller"
        );
        (best, Some(note))
    } else {
        (given.clone(), None)
    }
}

/// Diagnoses `parts` against the model `scenario` (its damper set to the run's).
pub fn diagnose(scenario: &Scenario, parts: &Parts, opts: &Options) -> Diagnosis {
    diagnose_with(scenario, parts, opts, &dbw_physics::progress::Quiet)
}

/// [`diagnose`], telling `progress` of its stages (the replays, each round's candidates).
pub fn diagnose_with(
    scenario: &Scenario,
    parts: &Parts,
    opts: &Options,
    progress: &dyn dbw_physics::progress::Progress,
) -> Diagnosis {
    let started = Instant::now();
    progress.stage("replaying the blocks on the recorded inputs", 0);
    let mut notes = Vec::new();
    let kind = parts.train.kind.unwrap_or(scenario.damper.damper_type);
    let (controller, found) =
        identify_controller(&scenario.controller, &parts.train, &parts.train_range);
    notes.extend(found);
    let mut scenario = scenario.clone();
    scenario.controller = controller;
    let scenario = &scenario;
    let nominal = Hypothesis::nominal(scenario);
    // The inputs' noise from the identities of the message semantics; then the nominal
    // replays, the stroke rebuild that replays the damper best, and the outputs' noise from
    // their residuals. Commands are digital: no noise.
    let mut noise = floor::identity_noise(&parts.train);
    let mut from = StrokeFrom::Hermite;
    let mut best_force = f64::INFINITY;
    for way in StrokeFrom::ALL {
        let r = replays_for(
            &nominal,
            &parts.train,
            &[Block::Damper],
            way,
            &parts.train_range,
        );
        if let Some(d) = r.replays.first() {
            let st = stats::block_stats(d, &parts.train_range);
            let ms = st.first().map_or(f64::INFINITY, |c| c.rms_residual);
            if ms < best_force {
                best_force = ms;
                from = way;
            }
        }
    }
    let mut base_train = replays_for(&nominal, &parts.train, &REPLAYED, from, &parts.train_range);
    // A replay with nothing recorded to compare (a drive without its measured current) is
    // no replay.
    base_train.replays.retain(|r| {
        stats::block_stats(r, &parts.train_range)
            .iter()
            .any(|c| c.samples > 0)
    });
    let outputs: Vec<NoiseEstimate> =
        floor::residual_noise(&base_train.replays, &parts.train, &parts.train_range)
            .into_iter()
            .filter(|n| !n.channel.starts_with("damper_command."))
            .collect();
    let residual_white =
        floor::residual_noise(&base_train.replays, &parts.train, &parts.train_range);
    noise.extend(outputs);
    for n in &noise {
        if let Some(q) = n.quantisation_step
            && q > 2.0 * n.sigma
        {
            notes.push(format!(
                "{} is quantised in steps of {q:.3e}: a sensor effect outside the library",
                n.channel
            ));
        }
    }
    // Floors from the nominal replays and a copy of the record with fresh noise.
    let noisy = floor::perturbed(&parts.train, &noise, opts.seed);
    let base_noisy = replays_for(&nominal, &noisy, &REPLAYED, from, &parts.train_range);
    let floors = Floors {
        per_block: base_train
            .replays
            .iter()
            .filter_map(|a| {
                let b = base_noisy.replays.iter().find(|b| b.block == a.block)?;
                Some((
                    a.block,
                    floor::block_floor(a, b, &residual_white, &parts.train_range),
                ))
            })
            .collect(),
    };
    let base_hold = replays_for(
        &nominal,
        &parts.holdout,
        &REPLAYED,
        from,
        &parts.holdout_range,
    );
    // The blocks against their floors.
    let mut blocks: Vec<BlockResult> = Vec::new();
    for r in &base_train.replays {
        let Some(fl) = floors.of(r.block) else {
            continue;
        };
        let st = stats::block_stats(r, &parts.train_range);
        let hold = base_hold
            .replays
            .iter()
            .find(|h| h.block == r.block)
            .map(|h| stats::block_stats(h, &parts.holdout_range))
            .unwrap_or_default();
        let c2 = chi2(r, fl, &parts.train_range);
        let n_eff = effective_samples(r, &parts.train_range);
        let threshold = 1.0 + FLOOR_UNCERTAINTY + SIGNIFICANCE_Z * (2.0 / n_eff).sqrt();
        let floor_nrmse = nrmse_of(
            &st.iter()
                .zip(fl)
                .map(|(s, f)| ChannelStats {
                    rms_residual: f.total(),
                    ..s.clone()
                })
                .collect::<Vec<_>>(),
        );
        blocks.push(BlockResult {
            block: r.block,
            nrmse: nrmse_of(&st),
            holdout_nrmse: nrmse_of(&hold),
            floor_nrmse,
            chi2: c2,
            chi2_threshold: threshold,
            significant: c2 > threshold,
            channels: st
                .iter()
                .zip(fl)
                .enumerate()
                .map(|(i, (s, f))| ChannelResult {
                    channel: s.name,
                    nrmse: s.nrmse(),
                    holdout_nrmse: hold.get(i).map_or(f64::NAN, |h| h.nrmse()),
                    floor_nrmse: if s.scale() > 0.0 {
                        f.total() / s.scale()
                    } else {
                        0.0
                    },
                    floor: f.clone(),
                    mean_residual: s.mean_residual,
                })
                .collect(),
            correlations: input_correlations(r, &parts.train, &parts.train_range),
        });
    }
    blocks.sort_by(|a, b| (b.chi2 - b.chi2_threshold).total_cmp(&(a.chi2 - a.chi2_threshold)));
    for b in [Block::Controller, Block::Drive, Block::Damper, Block::Plant] {
        if !blocks.iter().any(|r| r.block == b) {
            notes.push(format!(
                "the {b} cannot be replayed: the run lacks its inputs or its outputs"
            ));
        }
    }
    if !replay_drive_output_recorded(&parts.train, &nominal) {
        notes.push("the damper's drive output (coil current or actuator pressure) is not recorded: the damper is replayed with its own drive, so drive and damper effects cannot be told apart".into());
    }
    let significant: Vec<Block> = blocks
        .iter()
        .filter(|b| b.significant)
        .map(|b| b.block)
        .collect();
    if significant.contains(&Block::Controller) {
        notes.push("the controller's replay departs from the recorded commands: the car runs another controller (or other settings) than params/ says; no effect of the library belongs to the controller".into());
    }
    let gap = closed_loop::compare(&nominal, parts, &noise, &mut notes);
    let library = vehicle_library(kind, opts.effects.as_deref());
    let mut candidates: Vec<Candidate> = Vec::new();
    let mut chosen: Vec<EffectSetting> = Vec::new();
    let mut chosen_se: Vec<Vec<Option<f64>>> = Vec::new();
    let mut chosen_segments: Vec<Vec<SegmentChange>> = Vec::new();
    let mut excess_after_round: Vec<f64> = Vec::new();
    // Fits that would have been kept but for a value no physical cause of the effect's
    // name gives: said in the verdict, never named.
    let mut implausible_fits: Vec<String> = Vec::new();
    let mut current = nominal.clone();
    let threshold_of = |b: Block| {
        blocks
            .iter()
            .find(|r| r.block == b)
            .map_or(f64::INFINITY, |r| r.chi2_threshold)
    };
    let mut open: Vec<Block> = significant
        .iter()
        .copied()
        .filter(|b| *b != Block::Controller)
        .collect();
    let mut round = 0;
    while !open.is_empty() && chosen.len() < opts.max_effects {
        round += 1;
        let tried: Vec<&'static EffectInfo> = library
            .iter()
            .copied()
            .filter(|e| !chosen.iter().any(|c| c.info.name == e.name))
            .filter(|e| footprint(e).iter().any(|b| open.contains(b)))
            .collect();
        if tried.is_empty() {
            break;
        }
        let (before_chi, _) = holdout_score(&current, parts, &floors, &REPLAYED, from);
        progress.stage(
            &format!("round {round}: fitting candidate effects"),
            tried.len() as u64,
        );
        // Each candidate is fitted and judged on its own thread.
        let judged: Vec<Option<Judged>> = par_map(&tried, opts.threads, |info| {
            let t0 = Instant::now();
            let judged = (|| {
                let mut fit = fit_candidate(info, &current, parts, &floors, from)?;
                let fp = footprint(info);
                let h = current.with(fit.setting.clone());
                let (after_chi, after_nrmse, after_segments) =
                    holdout_scores(&h, parts, &floors, &fp, from);
                fit.wall_s = t0.elapsed().as_secs_f64();
                Some((fit, after_chi, after_nrmse, after_segments))
            })();
            progress.advance(1);
            judged
        });
        type BeforeOf = (Vec<Block>, f64, Vec<f64>);
        let mut before_nrmse_of: Vec<BeforeOf> = Vec::new();
        let mut best: Option<(f64, usize, Fitted, Vec<SegmentChange>)> = None;
        for (info, judged) in tried.iter().zip(judged) {
            let Some((fit, after_chi, after_nrmse, after_segments)) = judged else {
                continue;
            };
            let fp = footprint(info);
            let (before_nrmse, before_segments) =
                match before_nrmse_of.iter().find(|(b, _, _)| *b == fp) {
                    Some((_, v, seg)) => (*v, seg.clone()),
                    None => {
                        let (_, v, seg) = holdout_scores(&current, parts, &floors, &fp, from);
                        before_nrmse_of.push((fp.clone(), v, seg.clone()));
                        (v, seg)
                    }
                };
            let per_segment: Vec<SegmentChange> = before_segments
                .iter()
                .zip(&after_segments)
                .enumerate()
                .map(|(i, (b, a))| SegmentChange {
                    segment: i + 1,
                    chi2_before: *b,
                    chi2_after: *a,
                    helps: *a <= *b * (1.0 + crate::bench::CONSISTENCY_TOLERANCE),
                })
                .collect();
            let worse_on_most =
                2 * per_segment.iter().filter(|s| !s.helps).count() > per_segment.len();
            // In units of the noise: the share of the excess over the noise it removes.
            let mut gain = 0.0;
            let mut excess = 0.0;
            for a in &after_chi {
                let c_before = before_chi
                    .iter()
                    .find(|x| x.block == a.block)
                    .map_or(a.chi2_noise, |x| x.chi2_noise);
                gain += c_before - a.chi2_noise;
                if open.contains(&a.block) {
                    excess += (c_before - 1.0).max(0.0);
                }
            }
            let fraction = if excess > 0.0 { gain / excess } else { 0.0 };
            let n_eff = (parts.holdout_range.len() as f64 / 10.0).max(1.0);
            let penalty = info.parameters.len() as f64 * n_eff.ln() / n_eff;
            let implausible = info.implausible(&fit.setting.values);
            let clear = fraction >= CLEAR_MARGIN && gain > penalty && !fit.on_bound;
            if clear && !worse_on_most && !implausible.is_empty() {
                implausible_fits.push(format!(
                    "{} would remove {:.0} % of the held-out gap, but {}",
                    info.name,
                    100.0 * fraction,
                    implausible.join("; ")
                ));
            }
            let acceptable = clear && !worse_on_most && implausible.is_empty();
            candidates.push(Candidate {
                effect: info.name,
                block: info.block,
                parameters: json_map(
                    info.parameters
                        .iter()
                        .zip(&fit.setting.values)
                        .map(|(p, v)| (p.name.to_string(), serde_json::json!(v))),
                ),
                standard_errors: json_map(
                    info.parameters
                        .iter()
                        .zip(&fit.standard_errors)
                        .map(|(p, v)| (p.name.to_string(), serde_json::json!(v))),
                ),
                holdout_nrmse_before: before_nrmse,
                holdout_nrmse_after: after_nrmse,
                explained_fraction: fraction,
                on_bound: fit.on_bound,
                implausible,
                round,
                training_cost: (fit.cost_before, fit.cost_after),
                wall_s: fit.wall_s,
            });
            if acceptable && best.as_ref().is_none_or(|(g, _, _, _)| gain - penalty > *g) {
                best = Some((gain - penalty, candidates.len() - 1, fit, per_segment));
            }
        }
        let Some((_, _, fit, per_segment)) = best else {
            break;
        };
        current = current.with(fit.setting.clone());
        chosen.push(fit.setting);
        chosen_se.push(fit.standard_errors);
        chosen_segments.push(per_segment);
        // What is left open: blocks still significant on the held-out part.
        let (now, _) = holdout_score(&current, parts, &floors, &REPLAYED, from);
        excess_after_round.push(significant_excess(&now, &significant));
        open = now
            .iter()
            .filter(|h| h.block != Block::Controller && h.chi2 > threshold_of(h.block))
            .map(|h| h.block)
            .collect();
    }
    if chosen.len() >= 2 {
        let refit = refit_jointly(&chosen, &nominal, parts, &floors, from);
        let mut h = nominal.clone();
        for s in &refit {
            h = h.with(s.clone());
        }
        chosen = refit;
        current = h;
    }
    // Model-form error: the spread between fits on separate thirds of the training part.
    let chosen_se = split_standard_errors(&chosen, chosen_se, &nominal, parts, &floors, from);
    // The verdict.
    let (final_chi, _) = holdout_score(&current, parts, &floors, &REPLAYED, from);
    let mut unexplained_blocks = Vec::new();
    for h in &final_chi {
        let b = h.block;
        if b == Block::Controller && significant.contains(&b) {
            unexplained_blocks.push(b);
            continue;
        }
        if !significant.contains(&b) {
            continue;
        }
        // Explained when it is no longer significant or close to its floor; with nothing
        // chosen, any significant block stays open.
        if chosen.is_empty() || h.chi2 > threshold_of(b).max(EXPLAINED_CHI2) {
            unexplained_blocks.push(b);
        }
    }
    let located_block = if significant.is_empty() {
        None
    } else if unexplained_blocks.is_empty() {
        chosen.first().map(|s| s.info.block)
    } else {
        blocks
            .iter()
            .find(|b| unexplained_blocks.contains(&b.block))
            .map(|b| b.block)
    };
    let quantised: Vec<&NoiseEstimate> = noise
        .iter()
        .filter(|n| n.quantisation_step.is_some_and(|q| q > 2.0 * n.sigma))
        .collect();
    let kept = !chosen.is_empty();
    let status = if significant.is_empty() && quantised.is_empty() {
        Status::None
    } else if significant.is_empty() {
        // At their floors but quantised: a sensor effect outside the library.
        Status::Unexplained
    } else {
        Status::of(true, kept, !unexplained_blocks.is_empty())
    };
    // Each channel's own identity: an effect read from the accelerometers (the plant's and
    // the sensors' blocks) is named only where they agree with their velocities. A scale
    // error breaks the identity and no effect of the library is one: then unexplained (or
    // partial, with what other blocks explain), never a payload or a spring.
    let identities = crate::identity::check(&parts.train, parts.train_range.clone());
    let broken: Vec<&crate::identity::ChannelIdentity> =
        identities.iter().filter(|i| !i.agrees).collect();
    let reads_accelerometers = |b: Block| matches!(b, Block::Plant | Block::Sensors);
    let withheld: Vec<&'static str> = if broken.is_empty() {
        Vec::new()
    } else {
        chosen
            .iter()
            .filter(|s| reads_accelerometers(s.info.block))
            .map(|s| s.info.name)
            .collect()
    };
    let status = if broken.is_empty() {
        status
    } else if chosen.iter().any(|s| !reads_accelerometers(s.info.block)) && status.names_effects() {
        Status::Partial
    } else {
        Status::Unexplained
    };
    let (nominal_hold, _) = holdout_score(&nominal, parts, &floors, &REPLAYED, from);
    let excess_before = significant_excess(&nominal_hold, &significant);
    let excess_final = significant_excess(&final_chi, &significant);
    let remaining_fraction = if kept {
        crate::verdict::remaining_share(excess_before, excess_final)
    } else {
        1.0
    };
    let names = chosen
        .iter()
        .filter(|s| !withheld.contains(&s.info.name))
        .map(|s| s.spec())
        .collect::<Vec<_>>()
        .join(" and ");
    let joined = |blocks: &[Block]| {
        blocks
            .iter()
            .map(|b| b.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let reason = match status {
        Status::None => {
            "no block departs from its recorded output by more than its noise floor".to_string()
        }
        Status::Unexplained if significant.is_empty() => format!(
            "the replays stay at their floors, but {} carry a quantisation the library has no effect for",
            quantised
                .iter()
                .map(|n| n.channel)
                .collect::<Vec<_>>()
                .join(", ")
        ),
        Status::Unexplained => format!(
            "a significant gap remains in {} and no effect of the library removes it by a clear margin, consistently, with its parameters off their bounds",
            joined(&unexplained_blocks)
        ),
        Status::Explained => format!(
            "{names} removes the gap in {} on the held-out part",
            joined(&significant)
        ),
        Status::Partial => format!(
            "{names} removes {:.0} % of the held-out gap above the noise floor; {:.0} % of it remains, in {}",
            100.0 * (1.0 - remaining_fraction),
            100.0 * remaining_fraction,
            joined(&unexplained_blocks)
        ),
    };
    let reason = if broken.is_empty() {
        reason
    } else {
        let said = broken
            .iter()
            .map(|i| {
                format!(
                    "{} disagrees with {}: gain {:.3} ± {:.3} (v[i+w] - v[i] = h·Σa over {} windows)",
                    i.channel, i.against, i.gain, i.gain_standard_error, i.windows
                )
            })
            .collect::<Vec<_>>()
            .join("; ");
        let kept = if names.is_empty() {
            String::new()
        } else {
            format!("; {names} is kept where the accelerometers are not read")
        };
        let held = if withheld.is_empty() {
            String::new()
        } else {
            format!(
                "; {} would fit but is not named while the identity is broken",
                withheld.join(" and ")
            )
        };
        format!("{said}: a sensor scale error, which no effect of the library is{kept}{held}")
    };
    let reason = if implausible_fits.is_empty() {
        reason
    } else {
        format!("{reason}; not named: {}", implausible_fits.join("; "))
    };
    // What could not be looked at is said with what was: "no gap" holds for the replayed
    // blocks only.
    let sensors = crate::sensors::summary(&parts.train);
    let reason = if sensors.not_replayed.is_empty() {
        reason
    } else {
        format!(
            "{reason} (of the blocks these sensors let it replay; not replayed: {})",
            sensors
                .not_replayed
                .iter()
                .map(|n| n.block.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let mut excess_then = excess_before;
    let verdict_effects: Vec<VerdictEffect> = if status.names_effects() {
        chosen
            .iter()
            .enumerate()
            .filter(|(_, s)| !withheld.contains(&s.info.name))
            .map(|(i, s)| {
                let excess_now = excess_after_round.get(i).copied().unwrap_or(excess_final);
                let removed = if excess_before > 0.0 {
                    (excess_then - excess_now) / excess_before
                } else {
                    0.0
                };
                excess_then = excess_now;
                let [parameters, standard_errors, interval_95] = crate::verdict::parameter_maps(
                    s.info,
                    &s.values,
                    chosen_se.get(i).map_or(&[], Vec::as_slice),
                );
                VerdictEffect {
                    effect: s.info.name,
                    block: s.info.block,
                    parameters,
                    standard_errors,
                    interval_95,
                    removed_fraction: removed,
                    per_segment: chosen_segments.get(i).cloned().unwrap_or_default(),
                }
            })
            .collect()
    } else {
        Vec::new()
    };
    let corrected = (!chosen.is_empty())
        .then(|| closed_loop::compare(&current, parts, &noise, &mut Vec::new()));
    let after = corrected.as_ref().unwrap_or(&gap);
    let fraction = closed_loop::shrink_fraction(&gap, after);
    let shrink = Shrink {
        holdout_nrmse_before: gap.holdout_nrmse,
        holdout_nrmse_after: after.holdout_nrmse,
        holdout_nrmse_floor: gap.holdout_floor,
        index_gap_before: gap.index_gap,
        index_gap_after: after.index_gap,
        fraction,
    };
    let remainder = (matches!(status, Status::Partial | Status::Unexplained)
        && unexplained_blocks.contains(&Block::Damper))
    .then(|| damper_remainder(&current, parts, &floors, from, kind));
    Diagnosis {
        damper: kind,
        train_steps: parts.train_range.len(),
        holdout_steps: parts.holdout_range.len(),
        holdout_separate: parts.separate,
        stroke_from: from.describe(),
        noise,
        gap,
        blocks,
        located_block,
        candidates,
        verdict: Verdict {
            status,
            effects: verdict_effects,
            remaining_fraction,
            reason,
        },
        shrink,
        corrected,
        identities,
        remainder,
        sensors,
        notes,
        wall_s: started.elapsed().as_secs_f64(),
        chosen_standard_errors: if status.names_effects() {
            chosen
                .iter()
                .zip(chosen_se)
                .filter(|(s, _)| !withheld.contains(&s.info.name))
                .map(|(_, e)| e)
                .collect()
        } else {
            Vec::new()
        },
        chosen: if status.names_effects() {
            chosen
                .into_iter()
                .filter(|s| !withheld.contains(&s.info.name))
                .collect()
        } else {
            Vec::new()
        },
        stroke: from,
    }
}

/// The damper block's force residual under `h`, described: the training and held-out
/// parts as two records of stroke, rate, drive and force.
fn damper_remainder(
    h: &Hypothesis,
    parts: &Parts,
    floors: &Floors,
    from: StrokeFrom,
    kind: DamperKind,
) -> DamperRemainder {
    use dbw_ident::data::{
        Drive, DriveQuantity, DriveTrace, Excitation, Family, Test, VelocitySource,
    };
    let floor = floors
        .of(Block::Damper)
        .and_then(|f| f.first())
        .map_or(0.0, |f| f.total());
    let record = |s: &Series, range: &Range<usize>, name: &str| -> Option<(Test, Vec<f64>)> {
        let replay = h.replay(s, &[Block::Damper], from, range);
        let c = replay
            .iter()
            .find(|r| r.block == Block::Damper)?
            .channels
            .iter()
            .find(|c| c.name == "damper_state.force_n")?;
        let end = range.end.min(c.model.len());
        let r = range.start.min(end)..end;
        let finite = |v: &[f64]| v[r.clone()].iter().all(|x| x.is_finite());
        if !finite(&s.deflection) || !finite(&s.deflection_rate) || !finite(&c.measured) {
            // A production bag measures no force and no rate: nothing to describe.
            return None;
        }
        let (family, trace) = match kind {
            DamperKind::Fd => (
                Family::Fd,
                finite(&s.pressure).then(|| DriveTrace {
                    quantity: DriveQuantity::Pressure,
                    values: s.pressure[r.clone()].to_vec(),
                    commanded: false,
                }),
            ),
            _ => (
                Family::Mrd,
                finite(&s.current).then(|| DriveTrace {
                    quantity: DriveQuantity::Current,
                    values: s.current[r.clone()].to_vec(),
                    commanded: false,
                }),
            ),
        };
        let test = Test {
            name: name.to_string(),
            file: std::path::PathBuf::from(name),
            family,
            dataset: "bag".into(),
            excitation: Excitation::Record,
            drive: Drive::CurrentA(0.0),
            time_s: r.clone().map(|k| k as f64 * s.period_s).collect(),
            displacement_m: s.deflection[r.clone()].to_vec(),
            velocity_m_s: s.deflection_rate[r.clone()].to_vec(),
            force_n: c.measured[r.clone()].to_vec(),
            velocity_source: VelocitySource::Column,
            force_smoothing_samples: 1,
            drive_trace: trace,
        };
        Some((test, c.model[r].to_vec()))
    };
    let train = record(&parts.train, &parts.train_range, "training part");
    let hold = record(&parts.holdout, &parts.holdout_range, "held-out part");
    let (Some((tt, tf)), Some((ht, hf))) = (&train, &hold) else {
        return DamperRemainder {
            located: None,
            sparse_term: None,
        };
    };
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
    let judged = [
        crate::remainder::Judged {
            test: tt,
            force: tf,
            side: dbw_ident::metrics::Side::Train,
            floor_nrmse: floor / rms(&tt.force_n).max(1e-300),
            sensitivities: &[],
        },
        crate::remainder::Judged {
            test: ht,
            force: hf,
            side: dbw_ident::metrics::Side::Validate,
            floor_nrmse: floor / rms(&ht.force_n).max(1e-300),
            sensitivities: &[],
        },
    ];
    DamperRemainder {
        located: crate::remainder::locate(&judged),
        sparse_term: crate::remainder::sparse_term(&judged),
    }
}

fn replay_drive_output_recorded(s: &Series, h: &Hypothesis) -> bool {
    h.damper_model()
        .is_none_or(|m| crate::replay::drive_output_recorded(s, &m))
}
