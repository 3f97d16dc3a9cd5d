//! Per-test measures of a modelled force trace against the measured one, over the samples
//! after the warm-up, and where the residual is largest.

use crate::data::{Drive, Excitation, N_PER_LBF, Test};

/// Which side of the split a test is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// Fitted on.
    Train,
    /// Held out.
    Validate,
}

/// Velocity bands for locating the residual, as fractions of the test's peak |velocity|.
/// Below the first a sinusoid is within 3 % of its stroke's end (near reversal); above the
/// second it is near mid-stroke.
pub const VELOCITY_BANDS: (f64, f64) = (0.25, 0.75);

/// The measures of one test.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TestMetrics {
    /// Test name.
    pub name: String,
    /// Train or validate.
    pub set: Side,
    /// Conditions, for people.
    pub conditions: String,
    /// rms(F_model − F_measured) / rms(F_measured).
    pub nrmse: f64,
    /// (max|F_model| − max|F_measured|) / max|F_measured|, signed.
    pub peak_force_error: f64,
    /// Energy dissipated per cycle, measured [J] (per record for a record).
    pub energy_measured_j: f64,
    /// The same, modelled [J].
    pub energy_model_j: f64,
    /// Modelled over measured energy.
    pub energy_ratio: f64,
    /// rms residual / rms(F_measured) on samples with |v| below the low band.
    pub nrmse_low_velocity: f64,
    /// The same between the bands.
    pub nrmse_mid_velocity: f64,
    /// The same above the high band.
    pub nrmse_high_velocity: f64,
    /// Samples measured.
    pub samples: usize,
    /// Warm-up discarded [s].
    pub warmup_s: f64,
}

fn rms(values: impl Iterator<Item = f64>) -> (f64, usize) {
    let (mut s, mut n) = (0.0, 0usize);
    for v in values {
        s += v * v;
        n += 1;
    }
    (if n > 0 { (s / n as f64).sqrt() } else { 0.0 }, n)
}

/// ∮F dx over `from..` by the trapezoidal rule on the displacement increments [J], per
/// nominal cycle for a sinusoid.
pub fn energy_j(test: &Test, force: &[f64], from: usize) -> f64 {
    let x = &test.displacement_m;
    let n = force.len().min(x.len());
    let mut e = 0.0;
    for k in from..n.saturating_sub(1) {
        e += 0.5 * (force[k] + force[k + 1]) * (x[k + 1] - x[k]);
    }
    match test.cycles_from(from) {
        Some(c) if c > 0.0 => e / c,
        _ => e,
    }
}

/// The measures of `model_force` (over all samples of `test`) against the measurement.
pub fn measure(test: &Test, model_force: &[f64], set: Side) -> TestMetrics {
    let from = test.warmup_samples();
    let n = test.len().min(model_force.len());
    let f = &test.force_n;
    let (rms_f, samples) = rms((from..n).map(|k| f[k]));
    let (rms_r, _) = rms((from..n).map(|k| model_force[k] - f[k]));
    let peak = |g: &[f64]| (from..n).map(|k| g[k].abs()).fold(0.0, f64::max);
    let (peak_m, peak_f) = (peak(model_force), peak(f));
    let v_peak = (from..n)
        .map(|k| test.velocity_m_s[k].abs())
        .fold(0.0, f64::max);
    let band = |lo: f64, hi: f64| {
        let (r, _) = rms((from..n).filter_map(|k| {
            let s = test.velocity_m_s[k].abs() / v_peak.max(1e-300);
            (s >= lo && s < hi).then(|| model_force[k] - f[k])
        }));
        r / rms_f.max(1e-300)
    };
    let (e_meas, e_model) = (energy_j(test, f, from), energy_j(test, model_force, from));
    TestMetrics {
        name: test.name.clone(),
        set,
        conditions: test.conditions(),
        nrmse: rms_r / rms_f.max(1e-300),
        peak_force_error: (peak_m - peak_f) / peak_f.max(1e-300),
        energy_measured_j: e_meas,
        energy_model_j: e_model,
        energy_ratio: e_model / e_meas,
        nrmse_low_velocity: band(0.0, VELOCITY_BANDS.0),
        nrmse_mid_velocity: band(VELOCITY_BANDS.0, VELOCITY_BANDS.1),
        nrmse_high_velocity: band(VELOCITY_BANDS.1, f64::INFINITY),
        samples,
        warmup_s: test.warmup_s(),
    }
}

/// Worst and median of a set of NRMSEs.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Tests.
    pub tests: usize,
    /// Largest NRMSE.
    pub worst_nrmse: f64,
    /// The test it belongs to.
    pub worst_test: String,
    /// Median NRMSE.
    pub median_nrmse: f64,
}

/// The summary of the tests on `side`, or None if there are none.
pub fn summarise(metrics: &[TestMetrics], side: Side) -> Option<Summary> {
    let mut on: Vec<&TestMetrics> = metrics.iter().filter(|m| m.set == side).collect();
    if on.is_empty() {
        return None;
    }
    // A test whose simulation diverged (NaN) counts as infinitely bad, not as absent.
    let score = |m: &TestMetrics| {
        if m.nrmse.is_nan() {
            f64::INFINITY
        } else {
            m.nrmse
        }
    };
    on.sort_by(|a, b| score(a).total_cmp(&score(b)));
    let n = on.len();
    let median = if n % 2 == 1 {
        score(on[n / 2])
    } else {
        0.5 * (score(on[n / 2 - 1]) + score(on[n / 2]))
    };
    let worst = on[n - 1];
    Some(Summary {
        tests: n,
        worst_nrmse: score(worst),
        worst_test: worst.name.clone(),
        median_nrmse: median,
    })
}

/// The group a test belongs to when residuals are compared across conditions: the current
/// of an MRD test, the tension and frequency of an FD test, or "record".
fn group(test: &Test) -> String {
    let exc = match test.excitation {
        Excitation::Sinusoid { frequency_hz, .. } => format!("{frequency_hz} Hz"),
        Excitation::Record => "record".into(),
    };
    match test.drive {
        Drive::CurrentA(i) => format!("{i} A"),
        Drive::TensionN(t) => format!("{:.0} lb, {exc}", t / N_PER_LBF),
        Drive::Unknown(_) => exc,
    }
}

/// Where the validation residual is largest, in words: by velocity band (pooled over the
/// validation tests, sample-weighted) and by condition (current, or tension and frequency),
/// with the sign of the peak-force error there.
pub fn residual_pattern(tests: &[&Test], metrics: &[TestMetrics]) -> Vec<String> {
    let val: Vec<(&Test, &TestMetrics)> = tests
        .iter()
        .copied()
        .zip(metrics)
        .filter(|(_, m)| m.set == Side::Validate)
        .collect();
    if val.is_empty() {
        return vec!["no validation test".into()];
    }
    let mut lines = Vec::new();
    let n = val.len() as f64;
    let mean = |f: &dyn Fn(&TestMetrics) -> f64| val.iter().map(|(_, m)| f(m)).sum::<f64>() / n;
    let low = mean(&|m| m.nrmse_low_velocity);
    let mid = mean(&|m| m.nrmse_mid_velocity);
    let high = mean(&|m| m.nrmse_high_velocity);
    let bands = [
        (
            low,
            format!(
                "low velocity (|v| < {:.0} % of peak, near reversal)",
                100.0 * VELOCITY_BANDS.0
            ),
        ),
        (mid, "mid velocity".to_string()),
        (
            high,
            format!(
                "high velocity (|v| > {:.0} % of peak, mid-stroke)",
                100.0 * VELOCITY_BANDS.1
            ),
        ),
    ];
    let (top, top_name) = bands
        .iter()
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(v, s)| (*v, s.clone()))
        .unwrap_or((0.0, String::new()));
    let others: Vec<f64> = bands.iter().map(|b| b.0).filter(|v| *v != top).collect();
    let ratio = top
        / others
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .max(1e-300);
    let verdict = if ratio < 1.25 {
        "spread evenly over the stroke".to_string()
    } else {
        format!("largest at {top_name}")
    };
    lines.push(format!(
        "validation residual by velocity band (mean over validation tests, rms residual / rms force): low {low:.3}, mid {mid:.3}, high {high:.3}: {verdict}"
    ));
    // By condition.
    let mut groups: Vec<(String, Vec<&TestMetrics>)> = Vec::new();
    for (t, m) in &val {
        let g = group(t);
        match groups.iter_mut().find(|(k, _)| *k == g) {
            Some((_, v)) => v.push(m),
            None => groups.push((g, vec![m])),
        }
    }
    let mut parts: Vec<(f64, String)> = groups
        .iter()
        .map(|(g, ms)| {
            let k = ms.len() as f64;
            let e = ms.iter().map(|m| m.nrmse).sum::<f64>() / k;
            let peak = ms.iter().map(|m| m.peak_force_error).sum::<f64>() / k;
            let energy = ms.iter().map(|m| m.energy_ratio).sum::<f64>() / k;
            (
                e,
                format!(
                    "{g}: NRMSE {e:.3}, peak force {:+.1} %, energy ratio {energy:.3}",
                    100.0 * peak
                ),
            )
        })
        .collect();
    parts.sort_by(|a, b| b.0.total_cmp(&a.0));
    lines.push(format!(
        "by condition (worst first): {}",
        parts
            .iter()
            .map(|p| p.1.clone())
            .collect::<Vec<_>>()
            .join("; ")
    ));
    if let Some(worst) = val.iter().max_by(|a, b| a.1.nrmse.total_cmp(&b.1.nrmse)) {
        lines.push(format!(
            "worst validation test: {} ({}), NRMSE {:.3}, peak force {:+.1} %, energy ratio {:.3}",
            worst.1.name,
            worst.1.conditions,
            worst.1.nrmse,
            100.0 * worst.1.peak_force_error,
            worst.1.energy_ratio
        ));
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    fn on(name: &str, set: Side, nrmse: f64) -> TestMetrics {
        TestMetrics {
            name: name.into(),
            set,
            conditions: String::new(),
            nrmse,
            peak_force_error: 0.0,
            energy_measured_j: 0.0,
            energy_model_j: 0.0,
            energy_ratio: 1.0,
            nrmse_low_velocity: 0.0,
            nrmse_mid_velocity: 0.0,
            nrmse_high_velocity: 0.0,
            samples: 100,
            warmup_s: 0.0,
        }
    }

    #[test]
    fn worst_and_median_of_one_side() {
        let m = [
            on("a", Side::Validate, 0.3),
            on("b", Side::Train, 0.9),
            on("c", Side::Validate, 0.1),
            on("d", Side::Validate, 0.2),
        ];
        let s = summarise(&m, Side::Validate).expect("three validation tests");
        assert_eq!((s.tests, s.worst_test.as_str()), (3, "a"));
        assert_eq!((s.worst_nrmse, s.median_nrmse), (0.3, 0.2));
        assert!(summarise(&m[1..2], Side::Validate).is_none());
    }

    /// Regression: a diverged validation test (NaN) read as a worst of 0.0000 and a NaN
    /// median in the bench diagnosis; it is the worst, infinitely bad.
    #[test]
    fn a_diverged_test_is_the_worst() {
        let m = [
            on("a", Side::Validate, 0.3),
            on("x", Side::Validate, f64::NAN),
            on("c", Side::Validate, 0.1),
        ];
        let s = summarise(&m, Side::Validate).expect("tests");
        assert_eq!(s.worst_test, "x");
        assert_eq!(s.worst_nrmse, f64::INFINITY);
        assert_eq!(s.median_nrmse, 0.3);
    }
}
