//! The model run closed loop on the recorded road, beside the recorded run: the gap a user
//! sees in the signals and in the paper's indices, before and after the chosen effects.

use std::ops::Range;
use std::sync::Arc;

use dbw_physics::runner::{StepRecord, run_blocks_on_road};
use dbw_physics::signals::RoadSample;
use serde::Serialize;

use crate::diagnose::Parts;
use crate::floor::NoiseEstimate;
use crate::hypothesis::Hypothesis;
use crate::series::Series;

/// One signal's closed-loop gap.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SignalGap {
    /// The channel.
    pub channel: &'static str,
    /// NRMSE over the whole run (after the warm-up).
    pub nrmse: f64,
    /// NRMSE over the held-out part.
    pub holdout_nrmse: f64,
    /// Its noise floor as an NRMSE.
    pub floor: f64,
}

/// The paper's indices and the travel and power, over a range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IndexSet {
    /// Comfort σ(ẍ1) [m/s²].
    pub comfort_ms2: f64,
    /// Road holding σ(x2 − z0) [mm].
    pub road_holding_mm: f64,
    /// r.m.s. travel [mm].
    pub travel_mm: f64,
    /// Mean drive power [W] (NaN where it is not recorded).
    pub power_w: f64,
}

/// Measured against modelled indices.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IndexComparison {
    /// From the recorded run.
    pub measured: IndexSet,
    /// From the model's closed loop.
    pub model: IndexSet,
}

/// The closed-loop comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClosedLoop {
    /// Whether the closed loop could run (it needs the recorded road at every step).
    pub ran: bool,
    /// Indices over the whole run (after the warm-up).
    pub indices: IndexComparison,
    /// Indices over the held-out part.
    pub holdout_indices: IndexComparison,
    /// Every signal's gap.
    pub signals: Vec<SignalGap>,
    /// r.m.s. of the signals' held-out NRMSEs.
    pub holdout_nrmse: f64,
    /// r.m.s. of their floors.
    pub holdout_floor: f64,
    /// Mean relative gap of comfort and road holding over the held-out part.
    pub index_gap: f64,
}

const NAN_SET: IndexSet = IndexSet {
    comfort_ms2: f64::NAN,
    road_holding_mm: f64::NAN,
    travel_mm: f64::NAN,
    power_w: f64::NAN,
};

fn rms(v: &[f64], range: &Range<usize>) -> f64 {
    let vals: Vec<f64> = v[range.start.min(v.len())..range.end.min(v.len())]
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    if vals.is_empty() {
        return f64::NAN;
    }
    (vals.iter().map(|x| x * x).sum::<f64>() / vals.len() as f64).sqrt()
}

fn mean(v: &[f64], range: &Range<usize>) -> f64 {
    let vals: Vec<f64> = v[range.start.min(v.len())..range.end.min(v.len())]
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    if vals.is_empty() {
        return f64::NAN;
    }
    vals.iter().sum::<f64>() / vals.len() as f64
}

struct Channels {
    a1: Vec<f64>,
    deflection: Vec<f64>,
    tyre: Vec<f64>,
    force: Vec<f64>,
    drive: Vec<f64>,
    power: Vec<f64>,
}

fn model_run(h: &Hypothesis, s: &Series) -> Option<Channels> {
    let n = s.len();
    let mut samples: Vec<RoadSample> = (0..n).map(|i| s.road(i)).collect();
    if samples
        .iter()
        .any(|r| !r.z0_m.is_finite() || !r.z0_rate_m_s.is_finite())
    {
        return None;
    }
    let last = *samples.last()?;
    samples.push(RoadSample {
        step: last.step + 1,
        time_s: last.time_s + s.period_s,
        z0_m: last.z0_m + last.z0_rate_m_s * s.period_s,
        z0_rate_m_s: last.z0_rate_m_s,
    });
    let mut sc = h.scenario.clone();
    sc.simulation.control_period_s = s.period_s;
    sc.simulation.duration_s = n as f64 * s.period_s;
    let mut records: Vec<StepRecord> = Vec::with_capacity(n);
    run_blocks_on_road(&sc, Arc::from(samples), |r| records.push(*r)).ok()?;
    let fd = matches!(sc.damper.damper_type, dbw_physics::params::DamperKind::Fd);
    Some(Channels {
        a1: records
            .iter()
            .map(|r| r.state.sprung_acceleration_m_s2)
            .collect(),
        deflection: records
            .iter()
            .map(|r| r.state.suspension_deflection_m)
            .collect(),
        tyre: records.iter().map(|r| r.state.tyre_deflection_m).collect(),
        force: records.iter().map(|r| r.damper.force_n).collect(),
        drive: records
            .iter()
            .map(|r| {
                if fd {
                    r.damper.actuator_pressure_pa
                } else {
                    r.damper.current_a
                }
            })
            .collect(),
        power: records.iter().map(|r| r.damper.drive_power_w).collect(),
    })
}

fn indices(
    a1: &[f64],
    tyre: &[f64],
    defl: &[f64],
    power: Option<&[f64]>,
    r: &Range<usize>,
) -> IndexSet {
    IndexSet {
        comfort_ms2: rms(a1, r),
        road_holding_mm: 1e3 * rms(tyre, r),
        travel_mm: 1e3 * rms(defl, r),
        power_w: power.map_or(f64::NAN, |p| mean(p, r)),
    }
}

fn nrmse(model: &[f64], measured: &[f64], r: &Range<usize>) -> (f64, f64) {
    let end = r.end.min(model.len()).min(measured.len());
    let (mut n, mut se, mut sy, mut sy2) = (0usize, 0.0, 0.0, 0.0);
    for i in r.start.min(end)..end {
        let (m, y) = (model[i], measured[i]);
        if m.is_finite() && y.is_finite() {
            n += 1;
            se += (m - y) * (m - y);
            sy += y;
            sy2 += y * y;
        }
    }
    if n == 0 {
        return (f64::NAN, 0.0);
    }
    let nf = n as f64;
    let std = (sy2 / nf - (sy / nf).powi(2)).max(0.0).sqrt();
    ((se / nf).sqrt() / std.max(1e-300), std)
}

type SignalPair<'a> = (
    &'static str,
    &'a Vec<f64>,
    &'a Vec<f64>,
    &'a Vec<f64>,
    &'a Vec<f64>,
);

/// Runs `h` closed loop on the recorded road of the runs in `parts` and compares.
pub fn compare(
    h: &Hypothesis,
    parts: &Parts,
    noise: &[NoiseEstimate],
    notes: &mut Vec<String>,
) -> ClosedLoop {
    let sigma = |name: &str| {
        noise
            .iter()
            .find(|n| n.channel == name)
            .map_or(0.0, |n| n.sigma)
    };
    let whole = parts.train_range.start..parts.train.len();
    let train_model = model_run(h, &parts.train);
    let hold_model = if parts.separate {
        model_run(h, &parts.holdout)
    } else {
        None
    };
    let (Some(tm), true) = (&train_model, !parts.separate || hold_model.is_some()) else {
        notes.push("the closed loop cannot run: the recorded road is missing at some steps".into());
        return ClosedLoop {
            ran: false,
            indices: IndexComparison {
                measured: NAN_SET,
                model: NAN_SET,
            },
            holdout_indices: IndexComparison {
                measured: NAN_SET,
                model: NAN_SET,
            },
            signals: Vec::new(),
            holdout_nrmse: f64::NAN,
            holdout_floor: f64::NAN,
            index_gap: f64::NAN,
        };
    };
    let hm = hold_model.as_ref().unwrap_or(tm);
    let hs = &parts.holdout;
    let ts = &parts.train;
    let hr = &parts.holdout_range;
    let mut signals = Vec::new();
    // (channel, model on the training run, recorded there, model held out, recorded there)
    let mut pairs: Vec<SignalPair<'_>> = vec![
        (
            "car_state.sprung_acceleration_m_s2",
            &tm.a1,
            &ts.a1,
            &hm.a1,
            &hs.a1,
        ),
        (
            "car_state.suspension_deflection_m",
            &tm.deflection,
            &ts.deflection,
            &hm.deflection,
            &hs.deflection,
        ),
        (
            "car_state.tyre_deflection_m",
            &tm.tyre,
            &ts.tyre,
            &hm.tyre,
            &hs.tyre,
        ),
        (
            "damper_state.force_n",
            &tm.force,
            &ts.force,
            &hm.force,
            &hs.force,
        ),
    ];
    match ts.kind {
        Some(dbw_physics::params::DamperKind::Mrd) => pairs.push((
            "damper_state.current_a",
            &tm.drive,
            &ts.current,
            &hm.drive,
            &hs.current,
        )),
        Some(dbw_physics::params::DamperKind::Fd) => pairs.push((
            "damper_state.actuator_pressure_pa",
            &tm.drive,
            &ts.pressure,
            &hm.drive,
            &hs.pressure,
        )),
        _ => {}
    }
    for (name, m_t, y_t, m_h, y_h) in pairs {
        if y_t.iter().all(|v| !v.is_finite()) {
            continue;
        }
        let (whole_nrmse, _) = nrmse(m_t, y_t, &whole);
        let (hold_nrmse, std) = nrmse(m_h, y_h, hr);
        signals.push(SignalGap {
            channel: name,
            nrmse: whole_nrmse,
            holdout_nrmse: hold_nrmse,
            floor: if std > 0.0 { sigma(name) / std } else { 0.0 },
        });
    }
    // The recorded run's drive power is not a measured channel here.
    let measured_power = None;
    let idx_whole = IndexComparison {
        measured: indices(&ts.a1, &ts.tyre, &ts.deflection, measured_power, &whole),
        model: indices(&tm.a1, &tm.tyre, &tm.deflection, Some(&tm.power), &whole),
    };
    let idx_hold = IndexComparison {
        measured: indices(&hs.a1, &hs.tyre, &hs.deflection, measured_power, hr),
        model: indices(&hm.a1, &hm.tyre, &hm.deflection, Some(&hm.power), hr),
    };
    let rel = |m: f64, y: f64| ((m - y) / y).abs();
    let index_gap = 0.5
        * (rel(idx_hold.model.comfort_ms2, idx_hold.measured.comfort_ms2)
            + rel(
                idx_hold.model.road_holding_mm,
                idx_hold.measured.road_holding_mm,
            ));
    let sq_mean = |f: &dyn Fn(&SignalGap) -> f64| {
        let v: Vec<f64> = signals.iter().map(f).filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            f64::NAN
        } else {
            (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
        }
    };
    ClosedLoop {
        ran: true,
        indices: idx_whole,
        holdout_indices: idx_hold,
        holdout_nrmse: sq_mean(&|s| s.holdout_nrmse),
        holdout_floor: sq_mean(&|s| s.floor),
        signals,
        index_gap,
    }
}

/// The share of the closed-loop gap above the noise that the corrected model removes:
/// 1 − √(after² − floor²)/√(before² − floor²) (0 when there was no gap above the noise).
pub fn shrink_fraction(before: &ClosedLoop, after: &ClosedLoop) -> f64 {
    let floor2 = before.holdout_floor.powi(2);
    let b = (before.holdout_nrmse.powi(2) - floor2).max(0.0).sqrt();
    let a = (after.holdout_nrmse.powi(2) - floor2).max(0.0).sqrt();
    if b.is_nan() || b <= 0.0 {
        return 0.0;
    }
    1.0 - a / b
}
