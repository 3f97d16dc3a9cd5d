//! Loop latencies in fixed memory: a histogram of logarithmic bins, so that a real-time
//! plant running for hours does not grow by a sample per step (a soak of the graph found
//! the plant growing by 8 bytes a step while it kept every sample for the quantiles).

/// The lowest bin's upper edge [s]: latencies at or below it count there.
const LOWEST_S: f64 = 1e-6;
/// The top of the binned range [s]: latencies above it count in the last bin.
const HIGHEST_S: f64 = 100.0;
/// The ratio of a bin's upper to its lower edge: quantiles to within half of 1 %.
const BIN_RATIO: f64 = 1.01;

/// Latency samples as counts in logarithmic bins, with their number and extremes exact.
#[derive(Debug, Clone, PartialEq)]
pub struct LatencyHistogram {
    counts: Vec<u64>,
    samples: u64,
    min_s: f64,
    max_s: f64,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyHistogram {
    /// An empty histogram (about 1850 bins, 15 kB, whatever the run's length).
    pub fn new() -> Self {
        let bins = ((HIGHEST_S / LOWEST_S).ln() / BIN_RATIO.ln()).ceil() as usize + 1;
        LatencyHistogram {
            counts: vec![0; bins],
            samples: 0,
            min_s: f64::INFINITY,
            max_s: f64::NEG_INFINITY,
        }
    }

    /// Counts one latency [s]; NaN is not a latency and is left out.
    pub fn add(&mut self, latency_s: f64) {
        if latency_s.is_nan() {
            return;
        }
        let bin = if latency_s <= LOWEST_S {
            0
        } else {
            (((latency_s / LOWEST_S).ln() / BIN_RATIO.ln()).floor() as usize + 1)
                .min(self.counts.len() - 1)
        };
        self.counts[bin] += 1;
        self.samples += 1;
        self.min_s = self.min_s.min(latency_s);
        self.max_s = self.max_s.max(latency_s);
    }

    /// Samples counted.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The largest latency [s] (exact); None before any sample.
    pub fn max_s(&self) -> Option<f64> {
        (self.samples > 0).then_some(self.max_s)
    }

    /// The q-quantile [s]: the sample of rank round((n − 1)·q) in sorted order, as the
    /// geometric middle of its bin (within half a bin, 0.5 %; below 1 µs the least sample,
    /// above 100 s the largest), kept within the exact extremes; None before any sample.
    pub fn quantile(&self, q: f64) -> Option<f64> {
        if self.samples == 0 {
            return None;
        }
        let rank = ((self.samples - 1) as f64 * q.clamp(0.0, 1.0)).round() as u64;
        let mut seen = 0u64;
        for (bin, &count) in self.counts.iter().enumerate() {
            seen += count;
            if seen > rank {
                // The open-ended first and last bins stand for their exact extreme.
                let middle = if bin == 0 {
                    self.min_s
                } else if bin == self.counts.len() - 1 {
                    self.max_s
                } else {
                    LOWEST_S * BIN_RATIO.powf(bin as f64 - 0.5)
                };
                return Some(middle.clamp(self.min_s, self.max_s));
            }
        }
        Some(self.max_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_a_known_sample_are_within_half_a_bin() {
        // 1, 2, ..., 10000 µs: the median is 5000.5 µs (rank 5000 of 0..9999 is 5001 µs),
        // the 99th percentile 9900 µs, the largest 10000 µs exactly.
        let mut h = LatencyHistogram::new();
        for i in 1..=10_000 {
            h.add(i as f64 * 1e-6);
        }
        assert_eq!(h.samples(), 10_000);
        let median = h.quantile(0.5).expect("samples");
        let p99 = h.quantile(0.99).expect("samples");
        assert!((median / 5001e-6 - 1.0).abs() < 0.006, "{median}");
        assert!((p99 / 9900e-6 - 1.0).abs() < 0.006, "{p99}");
        assert_eq!(h.max_s(), Some(10_000e-6));
        assert!(median <= p99 && p99 <= 10_000e-6);
    }

    #[test]
    fn its_memory_does_not_grow_with_the_samples() {
        let mut h = LatencyHistogram::new();
        let bins = h.counts.len();
        for i in 0..1_000_000u64 {
            h.add(1e-4 + (i % 997) as f64 * 1e-6);
        }
        assert_eq!(h.counts.len(), bins);
        assert!(bins < 2000, "{bins}");
    }

    #[test]
    fn extremes_and_nothing_are_handled() {
        let mut h = LatencyHistogram::new();
        assert_eq!(h.quantile(0.5), None);
        assert_eq!(h.max_s(), None);
        h.add(f64::NAN);
        assert_eq!(h.samples(), 0);
        // Below the lowest bin (a negative difference of clocks) and above the highest.
        h.add(-3e-6);
        h.add(500.0);
        assert_eq!(h.samples(), 2);
        assert_eq!(h.quantile(0.0), Some(-3e-6));
        assert_eq!(h.quantile(1.0), Some(500.0));
        assert_eq!(h.max_s(), Some(500.0));
    }

    #[test]
    fn a_single_sample_is_every_quantile() {
        let mut h = LatencyHistogram::new();
        h.add(2.5e-3);
        for q in [0.0, 0.5, 0.99, 1.0] {
            assert_eq!(h.quantile(q), Some(2.5e-3), "{q}");
        }
    }
}
