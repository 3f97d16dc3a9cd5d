//! The floor under a replay's residual: what is left when the model is right. It has three
//! parts, added in quadrature per output channel:
//!
//! 1. the white part of the replay's residual (its high-order differences,
//!    [`crate::noise::noise_sigma`]): the output channel's measurement noise and its
//!    inputs' white noise carried through;
//! 2. the inputs' noise carried through the block that is not white: the replay is run again
//!    on a copy of the record with fresh noise of each input channel's estimated size
//!    ([`identity_noise`], [`residual_noise`]) and the part of its change that is not white
//!    is that part (for small noise, the response to one more dose of noise is the response
//!    to the noise already there);
//! 3. a model tolerance, [`MODEL_TOLERANCE`] of the channel's spread: what an independent
//!    implementation of the same equations (another integrator, another sample alignment)
//!    leaves, which no effect should be asked to explain.

use std::collections::BTreeMap;
use std::ops::Range;

use rand::SeedableRng;
use rand_chacha::ChaCha20Rng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;

use crate::noise::noise_sigma;
use dbw_physics::effects::Block;

use crate::replay::BlockReplay;
use crate::series::Series;
use crate::stats::channel_stats;

/// The model tolerance, as a fraction of each channel's standard deviation.
///
/// Replaying our own noise-free runs leaves under 0.3 % on every channel (the stroke and
/// the force rebuilt between samples); 1 % leaves room for a truth integrated another way.
pub const MODEL_TOLERANCE: f64 = 0.01;

/// The noise estimate of every measured channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoiseEstimate {
    /// The channel.
    pub channel: &'static str,
    /// Estimated standard deviation of its white noise [its unit].
    pub sigma: f64,
    /// Its standard deviation as recorded [its unit].
    pub signal_std: f64,
    /// The step of its values' lattice, when it is quantised coarser than its noise.
    pub quantisation_step: Option<f64>,
}

/// The robust standard deviation of `x` (1.4826·MAD about the median; NaN skipped).
pub fn robust_std(x: &[f64]) -> f64 {
    let mut v: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    if v.len() < 20 {
        return 0.0;
    }
    let mid = v.len() / 2;
    let med = *v.select_nth_unstable_by(mid, f64::total_cmp).1;
    let mut dev: Vec<f64> = v.iter().map(|x| (x - med).abs()).collect();
    let mad = *dev.select_nth_unstable_by(mid, f64::total_cmp).1;
    1.482_602_2 * mad
}

fn spread(v: &[f64]) -> f64 {
    let finite: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    let n = finite.len().max(1) as f64;
    let mean = finite.iter().sum::<f64>() / n;
    (finite.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt()
}

/// The noise of the recorded car state and road, from identities the message semantics
/// make exact for noise-free data, so that the signals themselves (a road's rate is white
/// by construction) do not count as noise:
///
/// - a velocity against the mean acceleration of the step that ends with it:
///   v[k] − v[k−1] = h·a[k], so the residual has variance 2σ_v² (+ h²σ_a², negligible);
/// - a displacement against its velocity (trapezoid): x[k] − x[k−1] − h·(v[k−1] + v[k])/2,
///   variance 2σ_x² + h²σ_v²/2 (the rule's own error, h³/12 of the jerk, is far below);
/// - the tyre deflection against the wheel's velocity and the road's straight line;
/// - the road against its rate: z0[k+1] − z0[k] = h·rate[k], variance 2σ_z0² + h²σ_rate²,
///   and the rate against the same difference, σ_rate² + 2σ_z0²/h².
pub fn identity_noise(s: &Series) -> Vec<NoiseEstimate> {
    let h = s.period_s;
    let n = s.len();
    let diff = |f: &dyn Fn(usize) -> f64| -> Vec<f64> { (1..n).map(f).collect() };
    let vel = |v: &Vec<f64>, a: &Vec<f64>| {
        let r = diff(&|k| v[k] - v[k - 1] - h * a[k]);
        robust_std(&r) / std::f64::consts::SQRT_2
    };
    let disp = |x: &Vec<f64>, v: &Vec<f64>, sv: f64| {
        let r = diff(&|k| x[k] - x[k - 1] - 0.5 * h * (v[k - 1] + v[k]));
        ((robust_std(&r).powi(2) - 0.5 * (h * sv).powi(2)).max(0.0) / 2.0).sqrt()
    };
    let s_v1 = vel(&s.v1, &s.a1);
    let s_v2 = vel(&s.v2, &s.a2);
    let rel_a: Vec<f64> = s.a1.iter().zip(&s.a2).map(|(a, b)| a - b).collect();
    let s_vd = vel(&s.deflection_rate, &rel_a);
    let s_x1 = disp(&s.x1, &s.v1, s_v1);
    let s_x2 = disp(&s.x2, &s.v2, s_v2);
    let s_d = disp(&s.deflection, &s.deflection_rate, s_vd);
    let r_road = diff(&|k| s.z0[k] - s.z0[k - 1] - h * s.z0_rate[k - 1]);
    let s_z0 = robust_std(&r_road) / std::f64::consts::SQRT_2;
    let r_rate: Vec<f64> = (0..n.saturating_sub(1))
        .map(|k| s.z0_rate[k] - (s.z0[k + 1] - s.z0[k]) / h)
        .collect();
    let s_rate = (robust_std(&r_rate).powi(2) - 2.0 * (s_z0 / h).powi(2))
        .max(0.0)
        .sqrt();
    let r_tyre = diff(&|k| {
        s.tyre[k] - s.tyre[k - 1] - 0.5 * h * (s.v2[k - 1] + s.v2[k]) + h * s.z0_rate[k - 1]
    });
    let s_tyre = ((robust_std(&r_tyre).powi(2) - 0.5 * (h * s_v2).powi(2)).max(0.0) / 2.0).sqrt();
    let est = |channel: &'static str, sigma: f64, v: &Vec<f64>| NoiseEstimate {
        channel,
        sigma,
        signal_std: spread(v),
        quantisation_step: crate::noise::quantisation_step(v),
    };
    vec![
        est("road.z0_m", s_z0, &s.z0),
        est("road.z0_rate_m_s", s_rate, &s.z0_rate),
        est("car_state.sprung_displacement_m", s_x1, &s.x1),
        est("car_state.sprung_velocity_m_s", s_v1, &s.v1),
        est("car_state.unsprung_displacement_m", s_x2, &s.x2),
        est("car_state.unsprung_velocity_m_s", s_v2, &s.v2),
        est("car_state.suspension_deflection_m", s_d, &s.deflection),
        est(
            "car_state.suspension_velocity_m_s",
            s_vd,
            &s.deflection_rate,
        ),
        est("car_state.tyre_deflection_m", s_tyre, &s.tyre),
    ]
    .into_iter()
    .filter(|e| e.signal_std.is_finite() && e.signal_std > 0.0)
    .collect()
}

/// The inputs of a block whose own signal is white-like at the sample rate (a road's rate,
/// and the wheel's velocity and tyre deflection it drives), at the indices of the block's
/// outputs: a model error proportional to one of them (another tyre damping) is as white
/// as noise, so the residual is regressed on them before its noise is estimated. Smooth
/// inputs are left out: an error that follows them is smooth and the differences ignore
/// it, while regressing on several noisy, nearly collinear inputs (a velocity and the
/// next one) would isolate their noise and take the propagated noise out of the floor.
pub fn block_inputs(block: Block, s: &Series) -> Vec<Vec<f64>> {
    let n = s.len();
    let lag = |v: &Vec<f64>| -> Vec<f64> {
        (0..n)
            .map(|i| if i == 0 { f64::NAN } else { v[i - 1] })
            .collect()
    };
    match block {
        // The plant's output at k + 1 comes from its inputs at k.
        Block::Plant => vec![lag(&s.z0_rate), lag(&s.v2), lag(&s.tyre)],
        _ => Vec::new(),
    }
}

/// `r` less its least-squares fit on `columns` and a constant (samples where any is
/// missing are left out of the fit and kept as they are).
fn without_linear_part(r: &[f64], columns: &[Vec<f64>]) -> Vec<f64> {
    // Columns mostly recorded and not constant (a constant is already in the fit).
    let cols: Vec<&Vec<f64>> = columns
        .iter()
        .filter(|c| c.iter().filter(|v| v.is_finite()).count() * 2 > c.len())
        .filter(|c| spread(c) > 0.0)
        .collect();
    let k = cols.len() + 1;
    let row = |i: usize| -> Option<Vec<f64>> {
        let mut v = Vec::with_capacity(k);
        v.push(1.0);
        for c in &cols {
            let x = c[i];
            if !x.is_finite() {
                return None;
            }
            v.push(x);
        }
        Some(v)
    };
    let mut ata = nalgebra::DMatrix::<f64>::zeros(k, k);
    let mut atb = nalgebra::DVector::<f64>::zeros(k);
    let mut used = 0;
    for (i, &y) in r.iter().enumerate() {
        if !y.is_finite() {
            continue;
        }
        let Some(x) = row(i) else { continue };
        used += 1;
        for a in 0..k {
            atb[a] += x[a] * y;
            for b in 0..k {
                ata[(a, b)] += x[a] * x[b];
            }
        }
    }
    if used <= k {
        return r.to_vec();
    }
    // Columns of very different sizes: scale the normal equations before solving.
    let d: Vec<f64> = (0..k).map(|a| ata[(a, a)].sqrt().max(1e-300)).collect();
    for a in 0..k {
        atb[a] /= d[a];
        for b in 0..k {
            ata[(a, b)] /= d[a] * d[b];
        }
    }
    // A pseudo-inverse: nearly collinear columns (a rate and the next one) are fine.
    let Ok(beta) = ata.svd(true, true).solve(&atb, 1e-10) else {
        return r.to_vec();
    };
    r.iter()
        .enumerate()
        .map(|(i, &y)| match row(i) {
            Some(x) if y.is_finite() => y - (0..k).map(|a| beta[a] / d[a] * x[a]).sum::<f64>(),
            _ => y,
        })
        .collect()
}

/// The white noise of each output channel of `replays` over `range`: the high-order
/// difference estimate ([`noise_sigma`]) of the replay's residual, after the part of it
/// that the block's inputs explain linearly is taken out. Where the model is right the
/// residual is that channel's noise plus its inputs' noise carried through. A model error
/// is either smooth, and hardly enters the differences, or (when it follows a white input
/// such as a road's rate) correlated with an input, and the regression takes it out.
pub fn residual_noise(
    replays: &[BlockReplay],
    series: &Series,
    range: &Range<usize>,
) -> Vec<NoiseEstimate> {
    let mut out = Vec::new();
    for r in replays {
        let inputs = block_inputs(r.block, series);
        for c in &r.channels {
            let end = range.end.min(c.model.len());
            let res: Vec<f64> = (range.start.min(end)..end)
                .map(|i| c.model[i] - c.measured[i])
                .collect();
            let cols: Vec<Vec<f64>> = inputs
                .iter()
                .map(|col| col[range.start.min(end)..end].to_vec())
                .collect();
            let cleaned = without_linear_part(&res, &cols);
            out.push(NoiseEstimate {
                channel: c.name,
                sigma: noise_sigma(&cleaned),
                signal_std: spread(&c.measured[range.start.min(end)..end]),
                quantisation_step: crate::noise::quantisation_step(&c.measured),
            });
        }
    }
    out
}

/// A copy of `series` with fresh white noise of the estimated sizes on every channel.
pub fn perturbed(series: &Series, noise: &[NoiseEstimate], seed: u64) -> Series {
    let sigma: BTreeMap<&str, f64> = noise.iter().map(|n| (n.channel, n.sigma)).collect();
    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    let mut s = series.clone();
    for (name, v) in s.channels_mut() {
        let sd = sigma.get(name).copied().unwrap_or(0.0);
        if sd <= 0.0 {
            continue;
        }
        let Ok(normal) = Normal::new(0.0, sd) else {
            continue;
        };
        for x in v.iter_mut() {
            if x.is_finite() {
                *x += normal.sample(&mut rng);
            }
        }
    }
    s
}

/// One output channel's floor.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelFloor {
    /// The channel.
    pub channel: &'static str,
    /// The white part of its residual: its measurement noise with its inputs' white noise
    /// carried through [unit].
    pub white_noise: f64,
    /// The inputs' noise carried through the block that is not white (through an
    /// integrating law, a lag) [unit].
    pub coloured_noise: f64,
    /// The model tolerance [unit].
    pub tolerance: f64,
}

impl ChannelFloor {
    /// The three in quadrature [unit]: what a significant gap must exceed.
    pub fn total(&self) -> f64 {
        (self.white_noise.powi(2) + self.coloured_noise.powi(2) + self.tolerance.powi(2)).sqrt()
    }

    /// The noise alone [unit] (a tenth of the tolerance at least, so that a noise-free
    /// record still has a scale): what the share of a gap an effect removes is measured
    /// against, since the tolerance is a margin against false alarms, not a gap to explain.
    pub fn noise(&self) -> f64 {
        (self.white_noise.powi(2) + self.coloured_noise.powi(2) + (0.1 * self.tolerance).powi(2))
            .sqrt()
    }
}

/// The floors of a block's channels, from its replay on the record and on a copy with fresh
/// noise on its inputs, and the white noise of its residuals.
pub fn block_floor(
    replay: &BlockReplay,
    perturbed: &BlockReplay,
    residual_noise: &[NoiseEstimate],
    range: &Range<usize>,
) -> Vec<ChannelFloor> {
    replay
        .channels
        .iter()
        .zip(&perturbed.channels)
        .map(|(c, p)| {
            let white = residual_noise
                .iter()
                .find(|n| n.channel == c.name)
                .map_or(0.0, |n| n.sigma);
            let end = range.end.min(c.model.len()).min(p.model.len());
            let diffs: Vec<f64> = (range.start.min(end)..end)
                .map(|i| c.model[i] - p.model[i])
                .collect();
            let finite: Vec<f64> = diffs.iter().copied().filter(|d| d.is_finite()).collect();
            let total2 = if finite.is_empty() {
                0.0
            } else {
                finite.iter().map(|d| d * d).sum::<f64>() / finite.len() as f64
            };
            let white2 = noise_sigma(&diffs).powi(2);
            let spread = channel_stats(c, range).scale();
            ChannelFloor {
                channel: c.name,
                white_noise: white,
                coloured_noise: (total2 - white2).max(0.0).sqrt(),
                tolerance: MODEL_TOLERANCE * spread,
            }
        })
        .collect()
}
