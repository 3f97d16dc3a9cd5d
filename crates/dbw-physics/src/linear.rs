//! Closed-form answers for the linear passive quarter car, used to check the simulation
//! and to report against.

use rustfft::num_complex::Complex;

use crate::params::VehicleParams;

/// The two natural frequencies of the undamped quarter car [Hz], lower first: the roots of
/// m1·m2·ω⁴ − (m1·(k_s + k_t) + m2·k_s)·ω² + k_s·k_t = 0.
pub fn undamped_natural_frequencies_hz(p: &VehicleParams) -> (f64, f64) {
    let (m1, m2) = (p.sprung_mass_kg, p.unsprung_mass_kg);
    let (ks, kt) = (p.suspension_stiffness_n_per_m, p.tyre_stiffness_n_per_m);
    let a = m1 * m2;
    let b = -(m1 * (ks + kt) + m2 * ks);
    let c = ks * kt;
    let disc = (b * b - 4.0 * a * c).sqrt();
    let w2_low = (-b - disc) / (2.0 * a);
    let w2_high = (-b + disc) / (2.0 * a);
    let to_hz = |w2: f64| w2.sqrt() / std::f64::consts::TAU;
    (to_hz(w2_low), to_hz(w2_high))
}

/// Transfer functions of the passive quarter car with damping c [N s/m] from the road z0
/// at f [Hz]: (x1/z0, x2/z0).
///
/// With P = c·s + k_s and T = c2·s + k_t, eq 11 gives x1/z0 = P·T / ((m1 s² + P)(m2 s² + P + T) − P²)
/// and x2/z0 = (m1 s² + P)/P · x1/z0.
pub fn passive_response(p: &VehicleParams, c: f64, f_hz: f64) -> (Complex<f64>, Complex<f64>) {
    let s = Complex::new(0.0, std::f64::consts::TAU * f_hz);
    let (m1, m2) = (p.sprung_mass_kg, p.unsprung_mass_kg);
    let pp = s * c + p.suspension_stiffness_n_per_m;
    let tt = s * p.tyre_damping_n_s_per_m + p.tyre_stiffness_n_per_m;
    let s2 = s * s;
    let den = (s2 * m1 + pp) * (s2 * m2 + pp + tt) - pp * pp;
    let x1 = pp * tt / den;
    let x2 = (s2 * m1 + pp) / pp * x1;
    (x1, x2)
}

/// The sprung-mass acceleration gain |ẍ1/z0| at f [Hz] [1/s²].
pub fn passive_acceleration_gain(p: &VehicleParams, c: f64, f_hz: f64) -> f64 {
    let (x1, _) = passive_response(p, c, f_hz);
    let w = std::f64::consts::TAU * f_hz;
    w * w * x1.norm()
}

/// Variances of the passive car's sprung acceleration [m²/s⁴], tyre deflection [m²] and
/// suspension travel [m²] on a road of one-sided PSD `psd(f)`, by quadrature over
/// [f_lo, f_hi] on a logarithmic grid of `points` nodes.
pub fn passive_variances(
    p: &VehicleParams,
    c: f64,
    psd: impl Fn(f64) -> f64,
    f_lo: f64,
    f_hi: f64,
    points: usize,
) -> (f64, f64, f64) {
    passive_variances_on(p, c, &SpectralGrid::new(psd, f_lo, f_hi, points))
}

/// The nodes of [`passive_variances`]' quadrature with the road's PSD at each, made once
/// for the many dampers an optimiser tries on one road.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectralGrid {
    /// (f [Hz], G(f) [m²/Hz]) on a logarithmic grid.
    nodes: Vec<(f64, f64)>,
}

impl SpectralGrid {
    /// `points` nodes from `f_lo` to `f_hi` [Hz], logarithmically spaced, with `psd` at
    /// each.
    pub fn new(psd: impl Fn(f64) -> f64, f_lo: f64, f_hi: f64, points: usize) -> Self {
        let ratio = (f_hi / f_lo).ln() / (points - 1) as f64;
        let nodes = (0..points)
            .map(|i| {
                let f = f_lo * (ratio * i as f64).exp();
                (f, psd(f))
            })
            .collect();
        SpectralGrid { nodes }
    }
}

/// [`passive_variances`] on a grid made earlier.
pub fn passive_variances_on(p: &VehicleParams, c: f64, grid: &SpectralGrid) -> (f64, f64, f64) {
    let (mut acc, mut tyre, mut travel) = (0.0, 0.0, 0.0);
    let mut prev: Option<(f64, [f64; 3])> = None;
    for &(f, g) in &grid.nodes {
        let (x1, x2) = passive_response(p, c, f);
        let w = std::f64::consts::TAU * f;
        let vals = [
            w.powi(4) * x1.norm_sqr() * g,
            (x2 - 1.0).norm_sqr() * g,
            (x1 - x2).norm_sqr() * g,
        ];
        if let Some((f_prev, v_prev)) = prev {
            let df = f - f_prev;
            acc += 0.5 * (vals[0] + v_prev[0]) * df;
            tyre += 0.5 * (vals[1] + v_prev[1]) * df;
            travel += 0.5 * (vals[2] + v_prev[2]) * df;
        }
        prev = Some((f, vals));
    }
    (acc, tyre, travel)
}
