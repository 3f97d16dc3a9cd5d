//! Spectral estimates: Welch's averaged periodogram.

use rustfft::FftPlanner;
use rustfft::num_complex::Complex;

/// A one-sided power spectral density estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct Psd {
    /// Bin frequencies [Hz].
    pub frequency_hz: Vec<f64>,
    /// Density [unit²/Hz].
    pub density: Vec<f64>,
}

/// Welch's method: Hann-windowed segments of `segment` samples with 50 % overlap, the
/// mean removed from each, one-sided density scaled so that its integral is the variance.
/// Returns an empty estimate when the signal is shorter than one segment.
pub fn welch(signal: &[f64], sample_rate_hz: f64, segment: usize) -> Psd {
    let mut out = Psd {
        frequency_hz: Vec::new(),
        density: Vec::new(),
    };
    if segment < 2 || signal.len() < segment {
        return out;
    }
    let window: Vec<f64> = (0..segment)
        .map(|i| {
            let phase = std::f64::consts::TAU * i as f64 / segment as f64;
            0.5 * (1.0 - phase.cos())
        })
        .collect();
    let window_power: f64 = window.iter().map(|w| w * w).sum();
    let fft = FftPlanner::<f64>::new().plan_fft_forward(segment);
    let bins = segment / 2 + 1;
    let mut acc = vec![0.0; bins];
    let hop = segment / 2;
    let mut count = 0usize;
    let mut start = 0;
    let mut buf = vec![Complex::new(0.0, 0.0); segment];
    while start + segment <= signal.len() {
        let chunk = &signal[start..start + segment];
        let mean = chunk.iter().sum::<f64>() / segment as f64;
        for (b, (x, w)) in buf.iter_mut().zip(chunk.iter().zip(&window)) {
            *b = Complex::new((x - mean) * w, 0.0);
        }
        fft.process(&mut buf);
        for (a, c) in acc.iter_mut().zip(&buf) {
            *a += c.norm_sqr();
        }
        count += 1;
        start += hop;
    }
    let scale = 1.0 / (sample_rate_hz * window_power * count as f64);
    for (k, a) in acc.iter().enumerate() {
        // Fold the negative frequencies onto the positive ones (not DC or Nyquist).
        let fold = if k == 0 || (segment % 2 == 0 && k == bins - 1) {
            1.0
        } else {
            2.0
        };
        out.frequency_hz
            .push(k as f64 * sample_rate_hz / segment as f64);
        out.density.push(a * scale * fold);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sine_puts_its_mean_square_in_one_peak() {
        // A sine of amplitude 2 has mean square 2; the PSD integrates to it.
        let fs = 1000.0;
        let x: Vec<f64> = (0..100_000)
            .map(|k| 2.0 * (std::f64::consts::TAU * 50.0 * k as f64 / fs).sin())
            .collect();
        let psd = welch(&x, fs, 1000);
        let df = fs / 1000.0;
        let total: f64 = psd.density.iter().sum::<f64>() * df;
        assert!((total - 2.0).abs() < 0.01, "total {total}");
        let peak = psd
            .density
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(k, _)| psd.frequency_hz[k])
            .unwrap_or(0.0);
        assert_eq!(peak, 50.0);
    }
}
