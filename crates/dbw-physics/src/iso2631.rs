//! Whole-body vibration as ISO 2631-1:1997 measures it, beside the paper's σ(ẍ1): the
//! frequency weighting Wk (vertical acceleration, seated, health and comfort), the r.m.s.
//! of the weighted acceleration and the vibration dose value.
//!
//! Wk is the product of four analogue sections (the standard's Annex A): a band-limiting
//! high-pass at f1 = 0.4 Hz and low-pass at f2 = 100 Hz (both Butterworth, Q = 1/√2), the
//! acceleration-velocity transition (f3 = f4 = 12.5 Hz, Q4 = 0.63) and the upward step
//! (f5 = 2.37 Hz, Q5 = 0.91; f6 = 3.35 Hz, Q6 = 0.91), with gain K = 1. [`wk_gain`] is its
//! exact magnitude; [`WkFilter`] runs it on samples, each section by the bilinear transform
//! prewarped at its own natural frequency, so every corner sits where the standard puts it.

use std::f64::consts::{PI, SQRT_2};

/// Band-limiting high-pass corner f1 [Hz].
pub const F1_HZ: f64 = 0.4;
/// Band-limiting low-pass corner f2 [Hz].
pub const F2_HZ: f64 = 100.0;
/// Acceleration-velocity transition: zero f3 [Hz].
pub const F3_HZ: f64 = 12.5;
/// Acceleration-velocity transition: pole pair f4 [Hz] and its Q4.
pub const F4_HZ: f64 = 12.5;
/// Q of the transition's pole pair.
pub const Q4: f64 = 0.63;
/// Upward step: zero pair f5 [Hz].
pub const F5_HZ: f64 = 2.37;
/// Q of the step's zero pair.
pub const Q5: f64 = 0.91;
/// Upward step: pole pair f6 [Hz].
pub const F6_HZ: f64 = 3.35;
/// Q of the step's pole pair.
pub const Q6: f64 = 0.91;
/// Q of the Butterworth band limits.
pub const Q_BAND: f64 = 1.0 / SQRT_2;

/// An analogue second-order section (b2 s² + b1 s + b0) / (a2 s² + a1 s + a0), with the
/// angular frequency [rad/s] at which its discrete form is prewarped.
#[derive(Debug, Clone, Copy)]
struct Analogue {
    b: [f64; 3],
    a: [f64; 3],
    prewarp_rad_s: f64,
}

impl Analogue {
    fn response(&self, w: f64) -> (f64, f64) {
        // s = jw: s² = −w².
        let num = (self.b[0] - self.b[2] * w * w, self.b[1] * w);
        let den = (self.a[0] - self.a[2] * w * w, self.a[1] * w);
        let d2 = den.0 * den.0 + den.1 * den.1;
        (
            (num.0 * den.0 + num.1 * den.1) / d2,
            (num.1 * den.0 - num.0 * den.1) / d2,
        )
    }
}

fn omega(f_hz: f64) -> f64 {
    2.0 * PI * f_hz
}

/// The sections of Wk; the band-limiting low-pass only when `with_low_pass`.
fn sections(with_low_pass: bool) -> Vec<Analogue> {
    let (w1, w2, w3, w4, w5, w6) = (
        omega(F1_HZ),
        omega(F2_HZ),
        omega(F3_HZ),
        omega(F4_HZ),
        omega(F5_HZ),
        omega(F6_HZ),
    );
    let mut s = vec![
        // High-pass s² / (s² + s·w1/Q + w1²).
        Analogue {
            b: [0.0, 0.0, 1.0],
            a: [w1 * w1, w1 / Q_BAND, 1.0],
            prewarp_rad_s: w1,
        },
        // Transition (1 + s/w3) / (1 + s/(Q4·w4) + s²/w4²).
        Analogue {
            b: [1.0, 1.0 / w3, 0.0],
            a: [1.0, 1.0 / (Q4 * w4), 1.0 / (w4 * w4)],
            prewarp_rad_s: w4,
        },
        // Upward step (s² + s·w5/Q5 + w5²) / (s² + s·w6/Q6 + w6²): w5²/w6² (about 0.5)
        // below 2 Hz, 1 above 4 Hz.
        Analogue {
            b: [w5 * w5, w5 / Q5, 1.0],
            a: [w6 * w6, w6 / Q6, 1.0],
            prewarp_rad_s: w6,
        },
    ];
    if with_low_pass {
        // Low-pass w2² / (s² + s·w2/Q + w2²).
        s.push(Analogue {
            b: [w2 * w2, 0.0, 0.0],
            a: [w2 * w2, w2 / Q_BAND, 1.0],
            prewarp_rad_s: w2,
        });
    }
    s
}

/// |Wk(j·2πf)|: the weighting's exact gain at f [Hz] (the standard tabulates it, rounded).
pub fn wk_gain(f_hz: f64) -> f64 {
    let w = omega(f_hz);
    sections(true)
        .iter()
        .map(|s| {
            let (re, im) = s.response(w);
            (re * re + im * im).sqrt()
        })
        .product()
}

/// The largest w·T/2 at which a section is kept (its corner at 0.38 of the sampling rate).
const MAX_PREWARP: f64 = 1.2;

/// One discrete biquad, direct form II transposed.
#[derive(Debug, Clone, Copy)]
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    s1: f64,
    s2: f64,
}

impl Biquad {
    /// The bilinear transform s = c·(1 − z⁻¹)/(1 + z⁻¹) with c = w_p / tan(w_p·T/2), which
    /// maps w_p exactly.
    fn from_analogue(s: &Analogue, period_s: f64) -> Self {
        let c = s.prewarp_rad_s / (s.prewarp_rad_s * period_s / 2.0).tan();
        let c2 = c * c;
        let poly = |p: &[f64; 3]| {
            [
                p[2] * c2 + p[1] * c + p[0],
                2.0 * (p[0] - p[2] * c2),
                p[2] * c2 - p[1] * c + p[0],
            ]
        };
        let bz = poly(&s.b);
        let az = poly(&s.a);
        Biquad {
            b: [bz[0] / az[0], bz[1] / az[0], bz[2] / az[0]],
            a: [az[1] / az[0], az[2] / az[0]],
            s1: 0.0,
            s2: 0.0,
        }
    }

    fn step(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.s1;
        self.s1 = self.b[1] * x - self.a[0] * y + self.s2;
        self.s2 = self.b[2] * x - self.a[1] * y;
        y
    }

    fn response(&self, w_t: f64) -> (f64, f64) {
        // H(e^{jwT}) with z⁻¹ = cos − j sin.
        let (c1, s1) = (w_t.cos(), -w_t.sin());
        let (c2, s2) = ((2.0 * w_t).cos(), -(2.0 * w_t).sin());
        let num = (
            self.b[0] + self.b[1] * c1 + self.b[2] * c2,
            self.b[1] * s1 + self.b[2] * s2,
        );
        let den = (
            1.0 + self.a[0] * c1 + self.a[1] * c2,
            self.a[0] * s1 + self.a[1] * s2,
        );
        let d2 = den.0 * den.0 + den.1 * den.1;
        (
            (num.0 * den.0 + num.1 * den.1) / d2,
            (num.1 * den.0 - num.0 * den.1) / d2,
        )
    }
}

/// The Wk weighting run on samples of acceleration [m/s²] at a fixed period, from rest.
///
/// A section whose corner lies above 0.38 of the sampling rate (w·T/2 ≥ 1.2, where the
/// prewarped bilinear transform bends and, past the Nyquist frequency, turns unstable) is
/// left out: the sampling itself then limits the band. At 1 kHz every section is kept;
/// below 263 Hz the 100 Hz band limit goes (Wk is under 0.09 there), below 33 Hz the
/// 12.5 Hz acceleration-velocity transition too (its gain is within 2.3 % of 1 below the
/// 5 Hz that such a rate still resolves).
#[derive(Debug, Clone)]
pub struct WkFilter {
    sections: Vec<Biquad>,
    period_s: f64,
}

impl WkFilter {
    /// The filter for samples `period_s` [s] apart.
    pub fn new(period_s: f64) -> Self {
        WkFilter {
            sections: sections(true)
                .iter()
                .filter(|s| s.prewarp_rad_s * period_s / 2.0 < MAX_PREWARP)
                .map(|s| Biquad::from_analogue(s, period_s))
                .collect(),
            period_s,
        }
    }

    /// The weighted acceleration for the next sample [m/s²].
    pub fn step(&mut self, accel_m_s2: f64) -> f64 {
        self.sections.iter_mut().fold(accel_m_s2, |x, s| s.step(x))
    }

    /// The discrete filter's gain at f [Hz] (for checks against [`wk_gain`]).
    pub fn gain(&self, f_hz: f64) -> f64 {
        let w_t = omega(f_hz) * self.period_s;
        self.sections
            .iter()
            .map(|s| {
                let (re, im) = s.response(w_t);
                (re * re + im * im).sqrt()
            })
            .product()
    }
}

/// Accumulates the weighted r.m.s. a_w and the vibration dose value
/// VDV = (∫ a_w⁴ dt)^¼ [m/s^1.75] of the samples added with `count`.
#[derive(Debug, Clone)]
pub struct WeightedComfort {
    filter: WkFilter,
    samples: u64,
    sum_sq: f64,
    sum_fourth: f64,
}

impl WeightedComfort {
    /// For samples `period_s` [s] apart.
    pub fn new(period_s: f64) -> Self {
        WeightedComfort {
            filter: WkFilter::new(period_s),
            samples: 0,
            sum_sq: 0.0,
            sum_fourth: 0.0,
        }
    }

    /// Runs the filter on the next sample; it enters the measures when `count` (the filter
    /// runs through the settling time too, so that its own transient has died out).
    pub fn add(&mut self, accel_m_s2: f64, count: bool) {
        let aw = self.filter.step(accel_m_s2);
        if count {
            self.samples += 1;
            let sq = aw * aw;
            self.sum_sq += sq;
            self.sum_fourth += sq * sq;
        }
    }

    /// The r.m.s. of the weighted acceleration [m/s²] (0 before any counted sample).
    pub fn weighted_rms_m_s2(&self) -> f64 {
        if self.samples == 0 {
            0.0
        } else {
            (self.sum_sq / self.samples as f64).sqrt()
        }
    }

    /// The vibration dose value over the counted samples [m/s^1.75].
    pub fn vdv_m_s175(&self) -> f64 {
        (self.sum_fourth * self.filter.period_s).powf(0.25)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ISO 2631-1:1997 Table 3, Wk, at the nominal one-third-octave frequencies [Hz], the
    /// weighting factor × 1000.
    const TABLE: [(f64, f64); 37] = [
        (0.1, 31.2),
        (0.125, 48.6),
        (0.16, 79.0),
        (0.2, 121.0),
        (0.25, 182.0),
        (0.315, 263.0),
        (0.4, 352.0),
        (0.5, 418.0),
        (0.63, 459.0),
        (0.8, 477.0),
        (1.0, 482.0),
        (1.25, 484.0),
        (1.6, 494.0),
        (2.0, 531.0),
        (2.5, 631.0),
        (3.15, 804.0),
        (4.0, 967.0),
        (5.0, 1039.0),
        (6.3, 1054.0),
        (8.0, 1036.0),
        (10.0, 988.0),
        (12.5, 902.0),
        (16.0, 768.0),
        (20.0, 636.0),
        (25.0, 513.0),
        (31.5, 405.0),
        (40.0, 314.0),
        (50.0, 246.0),
        (63.0, 186.0),
        (80.0, 132.0),
        (100.0, 88.7),
        (125.0, 54.0),
        (160.0, 28.5),
        (200.0, 15.2),
        (250.0, 7.90),
        (315.0, 3.98),
        (400.0, 1.95),
    ];

    #[test]
    fn the_exact_gain_matches_the_standards_table() {
        // The table is rounded to three figures: 0.5 % covers that.
        for (f, g) in TABLE {
            let ours = 1000.0 * wk_gain(f);
            assert!((ours / g - 1.0).abs() < 5e-3, "{f} Hz: {ours} against {g}");
        }
    }

    #[test]
    fn the_sampled_filter_follows_the_table_at_1_khz() {
        // At 1 kHz the bilinear transform bends the response towards Nyquist only: within
        // 1 % of the table to 50 Hz (0.6 % there), and 3.3 % low at 100 Hz (1.1 % at 80 Hz),
        // where the sections' corners are prewarped but their product is not.
        let filter = WkFilter::new(1e-3);
        for (f, g) in TABLE.iter().filter(|(f, _)| *f <= 100.0) {
            let ours = 1000.0 * filter.gain(*f);
            let tol = if *f <= 50.0 { 0.01 } else { 0.04 };
            assert!((ours / g - 1.0).abs() < tol, "{f} Hz: {ours} against {g}");
        }
    }

    #[test]
    fn a_sine_is_weighted_by_the_gain_at_its_frequency() {
        // 4 Hz, amplitude 2 m/s² at 1 kHz, settled over 20 s: a_w = 2·|Wk(4 Hz)|/√2.
        let h = 1e-3;
        let mut c = WeightedComfort::new(h);
        let n = 60_000;
        for k in 0..n {
            let t = k as f64 * h;
            c.add(2.0 * (2.0 * PI * 4.0 * t).sin(), t >= 20.0);
        }
        let want = 2.0 * WkFilter::new(h).gain(4.0) / SQRT_2;
        assert!((c.weighted_rms_m_s2() / want - 1.0).abs() < 1e-3);
        // VDV of a sine: (T·3A⁴/8)^¼ with the weighted amplitude A over T = 40 s.
        let a = 2.0 * WkFilter::new(h).gain(4.0);
        let vdv = (40.0 * 3.0 * a.powi(4) / 8.0).powf(0.25);
        assert!((c.vdv_m_s175() / vdv - 1.0).abs() < 1e-3);
    }

    /// Regression (review): the 12.5 Hz transition's prewarp passed π/2 at a 40 ms period
    /// and its poles left the unit circle; control periods up to 0.1 s are allowed.
    #[test]
    fn coarse_periods_stay_stable_and_weight_what_they_resolve() {
        for period in [0.02, 0.04, 0.05, 0.08, 0.1] {
            let mut f = WkFilter::new(period);
            let mut peak: f64 = 0.0;
            for k in 0..20_000 {
                let t = k as f64 * period;
                peak = peak.max(f.step((2.0 * PI * 1.0 * t).sin()).abs());
            }
            assert!(peak.is_finite() && peak < 1.0, "{period} s: peak {peak}");
            let g = 1000.0 * f.gain(1.0);
            assert!((g / 482.0 - 1.0).abs() < 0.03, "{period} s: {g} at 1 Hz");
        }
    }

    #[test]
    fn without_room_for_the_low_pass_the_rest_still_weights() {
        // 100 Hz sampling: the 100 Hz low-pass is left out; at 1-10 Hz the gain is the
        // table's within 2 %.
        let filter = WkFilter::new(1e-2);
        for (f, g) in TABLE.iter().filter(|(f, _)| (1.0..=10.0).contains(f)) {
            let ours = 1000.0 * filter.gain(*f);
            assert!((ours / g - 1.0).abs() < 0.02, "{f} Hz: {ours} against {g}");
        }
    }
}
