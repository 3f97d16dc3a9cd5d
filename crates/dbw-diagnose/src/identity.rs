//! Each channel's own identity: what a sensor set reports must agree with itself before any
//! effect is named from it.
//!
//! The one checked here is kinematic and holds whatever the car's dynamics: a body's
//! velocity changes by the integral of its acceleration. With car_state's accelerations the
//! mean over the step that ends at t_k, over a window of w steps from index i,
//!
//! ```text
//! v[i + w] − v[i] = h · Σ_{k = i+1}^{i+w} a[k]
//! ```
//!
//! exactly. A payload, a spring, a damper effect or a road leave it intact; an
//! accelerometer's scale error breaks it by its scale, which nothing in the library is.
//! An accelerometer's low-pass (a library effect) and a half-step difference in how a
//! writer samples the acceleration break it too, but as a lag, not a gain; a bias breaks it
//! by a constant. So the identity is fitted per window as
//!
//! ```text
//! Δv/(w h) = p · mean(a) + q · Δa/(w h) + c
//! ```
//!
//! (for a first-order low-pass of time constant τ, p = 1/g and q = τ/g exactly: the true
//! acceleration is y + τ ẏ), and the sensor's gain g = 1/p is judged against 1. Windows do
//! not overlap, so that their noise is independent and the standard error honest.

use std::ops::Range;

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

use crate::series::Series;

/// The window of the identity [s]: long enough that the velocity's noise, divided by the
/// window, is small beside the acceleration's content; short beside the body's motion.
pub const WINDOW_S: f64 = 0.025;

/// Fewer windows than this and the identity is not judged.
pub const MIN_WINDOWS: usize = 20;

/// How far from 1 an accelerometer's gain may lie and still agree [-]: a production
/// accelerometer's sensitivity tolerance (MEMS parts are calibrated to ±1-3 %); a gain
/// further off than this and than [`Z_LIMIT`] standard errors breaks the identity.
pub const GAIN_TOLERANCE: f64 = 0.03;

/// The standard errors a gain must lie from 1 to break the identity.
pub const Z_LIMIT: f64 = 4.0;

/// One accelerometer against its velocity.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelIdentity {
    /// The acceleration channel.
    pub channel: &'static str,
    /// The velocity channel it is checked against.
    pub against: &'static str,
    /// The accelerometer's gain against the velocity's change, g [-] (1: they agree).
    pub gain: f64,
    /// Its standard error [-].
    pub gain_standard_error: f64,
    /// The lag fitted beside it, τ [s] (a low-pass, or a writer's half-step sampling).
    pub lag_s: f64,
    /// The constant fitted beside it, the accelerometer's bias against the velocity
    /// [m/s²].
    pub bias_m_s2: f64,
    /// Windows fitted.
    pub windows: usize,
    /// Whether the gain agrees with 1 (within [`GAIN_TOLERANCE`] or [`Z_LIMIT`] standard
    /// errors).
    pub agrees: bool,
}

/// The identities of `s` over `range` that its channels allow (an accelerometer with a
/// measured velocity beside it); none where a production sensor set has no velocity.
pub fn check(s: &Series, range: Range<usize>) -> Vec<ChannelIdentity> {
    [
        (
            "car_state.sprung_acceleration_m_s2",
            "car_state.sprung_velocity_m_s",
            &s.a1,
            &s.v1,
        ),
        (
            "car_state.unsprung_acceleration_m_s2",
            "car_state.unsprung_velocity_m_s",
            &s.a2,
            &s.v2,
        ),
    ]
    .into_iter()
    .filter_map(|(channel, against, a, v)| {
        fit(a, v, s.period_s, range.clone()).map(|f| ChannelIdentity {
            channel,
            against,
            ..f
        })
    })
    .collect()
}

fn fit(a: &[f64], v: &[f64], h: f64, range: Range<usize>) -> Option<ChannelIdentity> {
    let w = ((WINDOW_S / h).round() as usize).max(2);
    let end = range.end.min(a.len()).min(v.len());
    let mut rows: Vec<[f64; 4]> = Vec::new();
    let mut i = range.start;
    while i + w < end {
        let window = &a[i + 1..=i + w];
        let ok = v[i].is_finite()
            && v[i + w].is_finite()
            && a[i].is_finite()
            && window.iter().all(|x| x.is_finite());
        if ok {
            let span = w as f64 * h;
            let mean = window.iter().sum::<f64>() / w as f64;
            rows.push([
                (v[i + w] - v[i]) / span,
                mean,
                (a[i + w] - a[i]) / span,
                1.0,
            ]);
        }
        i += w;
    }
    if rows.len() < MIN_WINDOWS {
        return None;
    }
    // Least squares L = p·M + q·D + c, by the normal equations (3 unknowns, well scaled:
    // M and L in m/s², D in m/s³ times a window of tens of ms).
    let mut ata = Matrix3::zeros();
    let mut atb = Vector3::zeros();
    for r in &rows {
        let x = Vector3::new(r[1], r[2], r[3]);
        ata += x * x.transpose();
        atb += x * r[0];
    }
    let inv = ata.try_inverse()?;
    let theta = inv * atb;
    let (p, q, c) = (theta[0], theta[1], theta[2]);
    if !(p.is_finite() && p.abs() > 1e-9) {
        return None;
    }
    let dof = rows.len().saturating_sub(3).max(1) as f64;
    let sse: f64 = rows
        .iter()
        .map(|r| {
            let e = r[0] - (p * r[1] + q * r[2] + c * r[3]);
            e * e
        })
        .sum();
    let sigma2 = sse / dof;
    let se_p = (sigma2 * inv[(0, 0)]).max(0.0).sqrt();
    let gain = 1.0 / p;
    let gain_standard_error = se_p / (p * p);
    let off = (gain - 1.0).abs();
    let agrees = off <= GAIN_TOLERANCE || off <= Z_LIMIT * gain_standard_error;
    Some(ChannelIdentity {
        channel: "",
        against: "",
        gain,
        gain_standard_error,
        lag_s: q / p,
        bias_m_s2: -c / p,
        windows: rows.len(),
        agrees,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A body moving as a sum of sines, sampled as car_state does: the velocity at t_k and
    /// the acceleration's mean over the step ending at t_k (exact: Δv/h).
    fn motion(n: usize, h: f64) -> (Vec<f64>, Vec<f64>) {
        let vel = |t: f64| {
            0.3 * (std::f64::consts::TAU * 1.3 * t).sin()
                + 0.05 * (std::f64::consts::TAU * 9.0 * t + 0.4).sin()
                + 0.01 * (std::f64::consts::TAU * 3.7 * t + 1.1).cos()
        };
        let v: Vec<f64> = (0..n).map(|k| vel(k as f64 * h)).collect();
        let a: Vec<f64> = (0..n)
            .map(|k| if k == 0 { 0.0 } else { (v[k] - v[k - 1]) / h })
            .collect();
        (a, v)
    }

    #[test]
    fn an_exact_record_agrees_with_gain_one() {
        let (a, v) = motion(20_000, 0.001);
        let f = fit(&a, &v, 0.001, 1..20_000).expect("enough windows");
        assert!((f.gain - 1.0).abs() < 1e-9, "{f:?}");
        assert!(f.lag_s.abs() < 1e-9 && f.bias_m_s2.abs() < 1e-9, "{f:?}");
        assert!(f.agrees);
    }

    #[test]
    fn a_scale_error_is_found_at_its_size_and_breaks_the_identity() {
        let (a, v) = motion(20_000, 0.001);
        let scaled: Vec<f64> = a.iter().map(|x| 1.08 * x + 0.2).collect();
        let f = fit(&scaled, &v, 0.001, 1..20_000).expect("enough windows");
        assert!((f.gain - 1.08).abs() < 1e-6, "{f:?}");
        assert!((f.bias_m_s2 - 0.2).abs() < 1e-6, "{f:?}");
        assert!(!f.agrees, "{f:?}");
    }

    #[test]
    fn a_first_order_low_pass_is_a_lag_not_a_gain() {
        let h = 0.001;
        let (a, v) = motion(40_000, h);
        // 8 Hz first-order low-pass, stepped finely: y' = (a - y)/τ.
        let tau = 1.0 / (std::f64::consts::TAU * 8.0);
        let mut y = 0.0;
        let filtered: Vec<f64> = a
            .iter()
            .map(|x| {
                y += (x - y) * (1.0 - (-h / tau).exp());
                y
            })
            .collect();
        let f = fit(&filtered, &v, h, 2_000..40_000).expect("enough windows");
        assert!((f.gain - 1.0).abs() < GAIN_TOLERANCE, "{f:?}");
        assert!(f.agrees, "{f:?}");
        assert!(
            (f.lag_s - tau).abs() < 0.25 * tau,
            "{f:?} against τ = {tau}"
        );
    }

    #[test]
    fn too_few_windows_or_no_velocity_judge_nothing() {
        let (a, v) = motion(200, 0.001);
        assert!(fit(&a, &v, 0.001, 1..200).is_none());
        let none = vec![f64::NAN; 20_000];
        let (a, _) = motion(20_000, 0.001);
        assert!(fit(&a, &none, 0.001, 1..20_000).is_none());
    }
}
