//! Residual statistics of a replay over a range of steps.

use std::ops::Range;

use serde::Serialize;

use crate::replay::{BlockReplay, ChannelReplay};

/// One channel's residual over a range.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelStats {
    /// The channel.
    pub name: &'static str,
    /// Samples compared.
    pub samples: usize,
    /// r.m.s. of model − measured [channel unit].
    pub rms_residual: f64,
    /// Standard deviation of the measured channel [channel unit].
    pub signal_std: f64,
    /// Mean of model − measured [channel unit].
    pub mean_residual: f64,
    /// r.m.s. of the measured channel [channel unit].
    pub measured_rms: f64,
}

impl ChannelStats {
    /// The residual's scale: the measured channel's standard deviation, and at least a
    /// hundredth of its r.m.s. (a constant command has no spread).
    pub fn scale(&self) -> f64 {
        self.signal_std.max(0.01 * self.measured_rms)
    }

    /// rms residual / [`ChannelStats::scale`] (0 for a zero signal without residual).
    pub fn nrmse(&self) -> f64 {
        let scale = self.scale();
        if scale > 0.0 {
            self.rms_residual / scale
        } else if self.rms_residual > 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    }
}

/// The residual model − measured of `c` at the indices of `range` where both are finite.
pub fn residuals(c: &ChannelReplay, range: &Range<usize>) -> Vec<f64> {
    let end = range.end.min(c.model.len()).min(c.measured.len());
    (range.start.min(end)..end)
        .filter_map(|i| {
            let (m, y) = (c.model[i], c.measured[i]);
            (m.is_finite() && y.is_finite()).then_some(m - y)
        })
        .collect()
}

/// The statistics of channel `c` over `range`.
pub fn channel_stats(c: &ChannelReplay, range: &Range<usize>) -> ChannelStats {
    let end = range.end.min(c.model.len()).min(c.measured.len());
    let (mut n, mut sr, mut sr2, mut sy, mut sy2) = (0usize, 0.0, 0.0, 0.0, 0.0);
    for i in range.start.min(end)..end {
        let (m, y) = (c.model[i], c.measured[i]);
        if m.is_finite() && y.is_finite() {
            n += 1;
            let r = m - y;
            sr += r;
            sr2 += r * r;
            sy += y;
            sy2 += y * y;
        }
    }
    if n == 0 {
        return ChannelStats {
            name: c.name,
            samples: 0,
            rms_residual: 0.0,
            signal_std: 0.0,
            mean_residual: 0.0,
            measured_rms: 0.0,
        };
    }
    let nf = n as f64;
    let mean_y = sy / nf;
    ChannelStats {
        name: c.name,
        samples: n,
        rms_residual: (sr2 / nf).sqrt(),
        signal_std: (sy2 / nf - mean_y * mean_y).max(0.0).sqrt(),
        mean_residual: sr / nf,
        measured_rms: (sy2 / nf).sqrt(),
    }
}

/// Every channel's statistics of `b` over `range`.
pub fn block_stats(b: &BlockReplay, range: &Range<usize>) -> Vec<ChannelStats> {
    b.channels.iter().map(|c| channel_stats(c, range)).collect()
}

/// The integrated autocorrelation time 1 + 2·Σρ_k of `r` [samples], summed to the first
/// lag where ρ ≤ 0 (at most 2000 lags).
pub fn autocorrelation_time(r: &[f64]) -> f64 {
    let n = r.len();
    if n < 8 {
        return 1.0;
    }
    let mean = r.iter().sum::<f64>() / n as f64;
    let c0: f64 = r.iter().map(|x| (x - mean).powi(2)).sum();
    if c0 <= 0.0 {
        return 1.0;
    }
    let mut tau = 1.0;
    for lag in 1..n.min(2000) {
        let c: f64 = r[..n - lag]
            .iter()
            .zip(&r[lag..])
            .map(|(a, b)| (a - mean) * (b - mean))
            .sum();
        let rho = c / c0;
        if rho <= 0.0 {
            break;
        }
        tau += 2.0 * rho;
    }
    tau
}
