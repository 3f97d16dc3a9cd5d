//! The road profiles of the paper, seeded and reproducible.
//!
//! - Road A (eq 13-14), the "good" road: a harmonic superposition with random phases on
//!   the spectrum G(f) = (C/v)·(f0/f)^n_j, f0 = v·n0.
//! - Road B (eq 15 as corrected in the notes), the "poor" road: unit white noise through the
//!   shaping filter H(s) = σ√(2a_t)·(s + √(a_t²+b_t²)) / (s² + 2a_t·s + a_t² + b_t²), with
//!   a_t = a·v, b_t = b·v. It is sampled exactly (the discrete-time process has the
//!   continuous one's statistics at the sample times) and starts stationary.
//!
//! Which is good and which poor: at the body and wheel frequencies road B has 10 to 20 times
//! road A's spectral density at 50 km/h with the paper's numbers, and the passive rows of
//! Table 2 show about three times the comfort index on the poor road (1.40 against 0.49
//! m/s²), which only road B can give (see docs/model-choices.md).
//!
//! Every generator emits samples at the exchange period h; the profile between samples is
//! the straight line to the next sample, which is what the plant integrates.
//! The random numbers come from ChaCha20 seeded with `seed`, whose stream is fixed by its
//! specification, so a seed gives the same profile on any machine.

use nalgebra::{Matrix2, Matrix4};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;
use rand_distr::StandardNormal;

use crate::params::{
    Iso8608Class, Iso8608Params, RoadAParams, RoadBParams, RoadKind, RoadParams, SineRoadParams,
};
use crate::signals::RoadSample;

/// km/h to m/s.
pub fn speed_m_s(speed_kmh: f64) -> f64 {
    speed_kmh / 3.6
}

/// The one-sided temporal PSD of road A at f [Hz] for speed v [m/s], [m²/Hz].
pub fn road_a_psd(p: &RoadAParams, v_m_s: f64, f_hz: f64) -> f64 {
    let f0 = v_m_s * p.break_wavenumber_cycles_per_m;
    let exponent = if f_hz <= f0 {
        p.exponent_below_break
    } else {
        p.exponent_above_break
    };
    p.roughness_coefficient_m3 / v_m_s * (f0 / f_hz).powf(exponent)
}

/// The one-sided temporal PSD of an ISO 8608 class at f [Hz] for speed v [m/s], [m²/Hz]:
/// G_d(n0)·(f/(v·n0))^(−2)/v, road A's spectrum with the class's line
/// ([`Iso8608Params::as_road_a`]; the grid plays no part in the density).
pub fn iso8608_psd(class: Iso8608Class, v_m_s: f64, f_hz: f64) -> f64 {
    road_a_psd(&Iso8608Params::default().as_road_a(class), v_m_s, f_hz)
}

/// The G_d(n0) [m³] of the waviness-2 line fitted (least squares in log-log, over ISO
/// 8608's band 0.011-2.83 cycles/m, log-spaced) to a spatial displacement PSD `gd(n)`
/// [m³]: how ISO 8608 would class a road whose spectrum is not its straight line.
pub fn iso8608_equivalent_psd(gd: impl Fn(f64) -> f64) -> f64 {
    let n0 = Iso8608Params::REFERENCE_WAVENUMBER_CYCLES_PER_M;
    let (lo, hi) = (0.011f64, 2.83f64);
    let points = 200;
    // With the slope fixed at −w, the log-log intercept is the mean of
    // log gd(n) + w·log(n/n0).
    let mean = (0..points)
        .map(|k| {
            let n = lo * (hi / lo).powf(k as f64 / (points - 1) as f64);
            gd(n).ln() + Iso8608Params::WAVINESS * (n / n0).ln()
        })
        .sum::<f64>()
        / points as f64;
    mean.exp()
}

/// The one-sided temporal PSD of road B at f [Hz] for speed v [m/s], [m²/Hz]: eq 15 with
/// 16π²a²f² in the denominator and a, b scaled to time by v.
pub fn road_b_psd(p: &RoadBParams, v_m_s: f64, f_hz: f64) -> f64 {
    let a = p.decay_per_m * v_m_s;
    let b = p.oscillation_per_m * v_m_s;
    let w2 = 4.0 * std::f64::consts::PI.powi(2) * f_hz * f_hz;
    let num = a * (w2 + a * a + b * b);
    let den = (w2 - a * a - b * b).powi(2) + 4.0 * a * a * w2;
    4.0 * p.rms_m * p.rms_m * num / den
}

/// The variance of road A over its harmonic grid [m²]: the integral of its spatial PSD
/// over the band, which the harmonics carry between them.
pub fn road_a_design_variance(p: &RoadAParams) -> f64 {
    (0..harmonic_cells(p)).map(|j| cell_power(p, j)).sum()
}

fn harmonic_cells(p: &RoadAParams) -> usize {
    ((p.max_wavenumber_cycles_per_m - p.min_wavenumber_cycles_per_m)
        / p.wavenumber_step_cycles_per_m)
        .round()
        .max(1.0) as usize
}

/// ∫ G_d(n) dn over harmonic cell j [m²], in closed form (the power law is integrated on
/// each side of the break).
fn cell_power(p: &RoadAParams, j: usize) -> f64 {
    let lo = p.min_wavenumber_cycles_per_m + j as f64 * p.wavenumber_step_cycles_per_m;
    let hi = lo + p.wavenumber_step_cycles_per_m;
    let n0 = p.break_wavenumber_cycles_per_m;
    let power_law = |a: f64, b: f64, w: f64| {
        if b <= a {
            return 0.0;
        }
        // ∫ C (n0/n)^w dn = C n0^w (b^(1−w) − a^(1−w)) / (1 − w), or C n0 ln(b/a) at w = 1.
        let c = p.roughness_coefficient_m3;
        if (w - 1.0).abs() < 1e-12 {
            c * n0 * (b / a).ln()
        } else {
            c * n0.powf(w) * (b.powf(1.0 - w) - a.powf(1.0 - w)) / (1.0 - w)
        }
    };
    power_law(lo, hi.min(n0), p.exponent_below_break)
        + power_law(lo.max(n0), hi, p.exponent_above_break)
}

/// A source of exact profile samples z0(k·h), k = 0, 1, 2, ...
#[derive(Debug, Clone)]
enum Source {
    A(HarmonicSum),
    B(Box<ShapedNoise>),
    Sine { amplitude: f64, omega: f64, h: f64 },
}

impl Source {
    fn sample(&mut self, k: u64) -> f64 {
        match self {
            Source::A(s) => s.sample(k),
            Source::B(s) => s.sample(),
            Source::Sine {
                amplitude,
                omega,
                h,
            } => *amplitude * (*omega * k as f64 * *h).sin(),
        }
    }
}

/// Road A: z0(t) = Σ a_j cos(2π f_j t + θ_j), advanced by rotating each harmonic's
/// phasor by its step angle, and re-evaluated exactly every `RESYNC` samples so that
/// rounding cannot accumulate.
#[derive(Debug, Clone)]
struct HarmonicSum {
    amplitude: Vec<f64>,
    omega: Vec<f64>,
    phase: Vec<f64>,
    re: Vec<f64>,
    im: Vec<f64>,
    cos_step: Vec<f64>,
    sin_step: Vec<f64>,
    h: f64,
    next_k: u64,
}

const RESYNC: u64 = 1024;

impl HarmonicSum {
    fn new(p: &RoadAParams, v_m_s: f64, seed: u64, h: f64) -> Self {
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        let cells = harmonic_cells(p);
        let dn = p.wavenumber_step_cycles_per_m;
        let mut amplitude = Vec::with_capacity(cells);
        let mut omega = Vec::with_capacity(cells);
        let mut phase = Vec::with_capacity(cells);
        for j in 0..cells {
            let jitter: f64 = rng.random();
            let theta: f64 = rng.random::<f64>() * std::f64::consts::TAU;
            let n = p.min_wavenumber_cycles_per_m + (j as f64 + jitter) * dn;
            // a_j = √(2·G(f_j)·Δf_j), with G(f_j)·Δf_j taken as the power of the harmonic's
            // cell, ∫ G_d dn: each harmonic carries its cell's share of the variance wherever
            // the jitter puts it (the paper's α_k weights, exact). G(f) = G_d(n)/v and
            // Δf = v·Δn, so the speed cancels and the spatial profile is the same at every
            // speed.
            amplitude.push((2.0 * cell_power(p, j)).sqrt());
            omega.push(std::f64::consts::TAU * v_m_s * n);
            phase.push(theta);
        }
        let cos_step = omega.iter().map(|w| (w * h).cos()).collect();
        let sin_step = omega.iter().map(|w| (w * h).sin()).collect();
        HarmonicSum {
            re: vec![0.0; cells],
            im: vec![0.0; cells],
            amplitude,
            omega,
            phase,
            cos_step,
            sin_step,
            h,
            next_k: 0,
        }
    }

    fn resync(&mut self, k: u64) {
        let t = k as f64 * self.h;
        for j in 0..self.omega.len() {
            let angle = self.omega[j] * t + self.phase[j];
            self.re[j] = angle.cos();
            self.im[j] = angle.sin();
        }
    }

    /// z0 at sample k; samples must be asked for in order 0, 1, 2, ...
    fn sample(&mut self, k: u64) -> f64 {
        debug_assert_eq!(k, self.next_k, "road A samples are sequential");
        self.next_k = k + 1;
        if k % RESYNC == 0 {
            self.resync(k);
        } else {
            for j in 0..self.re.len() {
                let (re, im) = (self.re[j], self.im[j]);
                self.re[j] = re * self.cos_step[j] - im * self.sin_step[j];
                self.im[j] = re * self.sin_step[j] + im * self.cos_step[j];
            }
        }
        self.amplitude
            .iter()
            .zip(&self.re)
            .map(|(a, c)| a * c)
            .sum()
    }
}

/// Road B: the shaping filter's state ξ = [ξ, ξ̇] of ξ̈ + 2a_t ξ̇ + ω0² ξ = w, sampled exactly:
/// ξ_{k+1} = Φ ξ_k + L·n_k, n_k ~ N(0, I), L Lᵀ = ∫₀ʰ e^{Aτ} B Bᵀ e^{Aᵀτ} dτ (Van Loan), and
/// z0 = K·(ω0 ξ + ξ̇) with K = σ√(2a_t).
#[derive(Debug, Clone)]
struct ShapedNoise {
    phi: Matrix2<f64>,
    chol: Matrix2<f64>,
    xi: [f64; 2],
    gain: f64,
    zero: f64,
    rng: ChaCha20Rng,
    started: bool,
}

impl ShapedNoise {
    fn new(p: &RoadBParams, v_m_s: f64, seed: u64, h: f64) -> Self {
        let a = p.decay_per_m * v_m_s;
        let b = p.oscillation_per_m * v_m_s;
        let w02 = a * a + b * b;
        let sys = Matrix2::new(0.0, 1.0, -w02, -2.0 * a);
        let bbt = Matrix2::new(0.0, 0.0, 0.0, 1.0);
        let (phi, qd) = van_loan(&sys, &bbt, h);
        let chol = cholesky_2x2(&qd);
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        // The stationary covariance of ξ is diag(1/(4a ω0²), 1/(4a)).
        let n1: f64 = rng.sample(StandardNormal);
        let n2: f64 = rng.sample(StandardNormal);
        let xi = [n1 / (4.0 * a * w02).sqrt(), n2 / (4.0 * a).sqrt()];
        ShapedNoise {
            phi,
            chol,
            xi,
            gain: p.rms_m * (2.0 * a).sqrt(),
            zero: w02.sqrt(),
            rng,
            started: false,
        }
    }

    fn sample(&mut self) -> f64 {
        if self.started {
            let n1: f64 = self.rng.sample(StandardNormal);
            let n2: f64 = self.rng.sample(StandardNormal);
            let x = self.xi;
            self.xi = [
                self.phi[(0, 0)] * x[0] + self.phi[(0, 1)] * x[1] + self.chol[(0, 0)] * n1,
                self.phi[(1, 0)] * x[0]
                    + self.phi[(1, 1)] * x[1]
                    + self.chol[(1, 0)] * n1
                    + self.chol[(1, 1)] * n2,
            ];
        }
        self.started = true;
        self.gain * (self.zero * self.xi[0] + self.xi[1])
    }
}

/// Φ = e^{A h} and Q_d = ∫₀ʰ e^{Aτ} Q e^{Aᵀτ} dτ by Van Loan's block exponential.
fn van_loan(a: &Matrix2<f64>, q: &Matrix2<f64>, h: f64) -> (Matrix2<f64>, Matrix2<f64>) {
    let mut m = Matrix4::<f64>::zeros();
    m.fixed_view_mut::<2, 2>(0, 0).copy_from(&(-a));
    m.fixed_view_mut::<2, 2>(0, 2).copy_from(q);
    m.fixed_view_mut::<2, 2>(2, 2).copy_from(&a.transpose());
    let e = (m * h).exp();
    let phi: Matrix2<f64> = e.fixed_view::<2, 2>(2, 2).transpose();
    let upper: Matrix2<f64> = e.fixed_view::<2, 2>(0, 2).into_owned();
    let qd = phi * upper;
    // Symmetrise against rounding.
    let qd = (qd + qd.transpose()) * 0.5;
    (phi, qd)
}

fn cholesky_2x2(q: &Matrix2<f64>) -> Matrix2<f64> {
    let l11 = q[(0, 0)].max(0.0).sqrt();
    let l21 = if l11 > 0.0 { q[(1, 0)] / l11 } else { 0.0 };
    let l22 = (q[(1, 1)] - l21 * l21).max(0.0).sqrt();
    Matrix2::new(l11, 0.0, l21, l22)
}

/// The road block: emits one [`RoadSample`] per exchange step.
#[derive(Debug, Clone)]
pub struct RoadGenerator {
    source: Source,
    h: f64,
    k: u64,
    current: f64,
    next: f64,
}

impl RoadGenerator {
    /// The generator for the configured profile, speed and seed, sampled every `h_s`.
    pub fn new(p: &RoadParams, h_s: f64) -> Self {
        let v = speed_m_s(p.speed_kmh);
        let source = match p.profile {
            RoadKind::A => Source::A(HarmonicSum::new(&p.road_a, v, p.seed, h_s)),
            RoadKind::B => Source::B(Box::new(ShapedNoise::new(&p.road_b, v, p.seed, h_s))),
            RoadKind::Sine => sine_source(&p.sine, h_s),
            RoadKind::Iso8608(class) => Source::A(HarmonicSum::new(
                &p.iso8608.as_road_a(class),
                v,
                p.seed,
                h_s,
            )),
        };
        Self::from_source(source, h_s)
    }

    fn from_source(mut source: Source, h: f64) -> Self {
        let current = source.sample(0);
        let next = source.sample(1);
        RoadGenerator {
            source,
            h,
            k: 0,
            current,
            next,
        }
    }

    /// The sample of the next step (k = 0 first).
    pub fn next_sample(&mut self) -> RoadSample {
        let sample = RoadSample {
            step: self.k,
            time_s: self.k as f64 * self.h,
            z0_m: self.current,
            z0_rate_m_s: (self.next - self.current) / self.h,
        };
        self.k += 1;
        self.current = self.next;
        self.next = self.source.sample(self.k + 1);
        sample
    }

    /// The exchange period [s].
    pub fn period_s(&self) -> f64 {
        self.h
    }
}

fn sine_source(p: &SineRoadParams, h: f64) -> Source {
    Source::Sine {
        amplitude: p.amplitude_m,
        omega: std::f64::consts::TAU * p.frequency_hz,
        h,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn van_loan_matches_the_stationary_covariance_over_a_long_step() {
        // Over a step much longer than the filter's memory, Q_d tends to the stationary
        // covariance diag(1/(4aω0²), 1/(4a)) and Φ to zero.
        let (a, w02) = (3.0, 25.0);
        let sys = Matrix2::new(0.0, 1.0, -w02, -2.0 * a);
        let bbt = Matrix2::new(0.0, 0.0, 0.0, 1.0);
        let (phi, qd) = van_loan(&sys, &bbt, 20.0);
        assert!(phi.norm() < 1e-12);
        assert!((qd[(0, 0)] - 1.0 / (4.0 * a * w02)).abs() < 1e-12);
        assert!((qd[(1, 1)] - 1.0 / (4.0 * a)).abs() < 1e-12);
        assert!(qd[(0, 1)].abs() < 1e-12);
    }

    #[test]
    fn sine_samples_are_exact_and_the_rate_is_the_chord() {
        let mut g = RoadGenerator::from_source(
            sine_source(
                &SineRoadParams {
                    amplitude_m: 0.01,
                    frequency_hz: 2.0,
                },
                0.001,
            ),
            0.001,
        );
        for k in 0..100u64 {
            let s = g.next_sample();
            let t = k as f64 * 0.001;
            let z = 0.01 * (std::f64::consts::TAU * 2.0 * t).sin();
            let z_next = 0.01 * (std::f64::consts::TAU * 2.0 * (t + 0.001)).sin();
            assert_eq!(s.step, k);
            assert!((s.z0_m - z).abs() < 1e-15);
            assert!((s.z0_rate_m_s - (z_next - z) / 0.001).abs() < 1e-9);
        }
    }
}
