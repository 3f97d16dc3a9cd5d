//! The drives alone: step and frequency responses of the MRD's coil and of the FD's
//! electro-hydraulic drive (spool and hydraulics), from the damper block itself with the
//! stroke held still, so that they show what the simulation runs.

use crate::damper::{Damper, DamperError, StrokeExtrapolation};
use crate::params::{DamperKind, DamperParams};
use crate::signals::{CommandKind, DamperCommand, DamperOutput};

/// One sample of a drive response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveSample {
    /// Time [s].
    pub time_s: f64,
    /// The demand [A or Pa].
    pub demand: f64,
    /// The drive's output [A or Pa]: coil current, or actuator pressure.
    pub output: f64,
    /// FD spool position [m] (0 for the MRD).
    pub spool_m: f64,
}

/// One point of a frequency response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrequencyPoint {
    /// Frequency [Hz].
    pub frequency_hz: f64,
    /// |output / demand| [-].
    pub gain: f64,
    /// Phase of output relative to demand [deg], negative for a lag.
    pub phase_deg: f64,
}

const STILL: StrokeExtrapolation = StrokeExtrapolation {
    x_m: 0.0,
    v_m_s: 0.0,
    a_m_s2: 0.0,
};

fn command(kind: DamperKind, value: f64) -> DamperCommand {
    match kind {
        DamperKind::Mrd => DamperCommand {
            kind: CommandKind::Current,
            current_demand_a: value,
            ..Default::default()
        },
        _ => DamperCommand {
            kind: CommandKind::Pressure,
            pressure_demand_pa: value,
            ..Default::default()
        },
    }
}

fn output_of(kind: DamperKind, out: &DamperOutput) -> f64 {
    match kind {
        DamperKind::Mrd => out.current_a,
        _ => out.actuator_pressure_pa,
    }
}

/// The drive's response to `demand(t)` from rest, sampled every `h_s` for `duration_s`.
pub fn drive_response(
    params: &DamperParams,
    demand: impl Fn(f64) -> f64,
    duration_s: f64,
    h_s: f64,
) -> Result<Vec<DriveSample>, DamperError> {
    let kind = params.damper_type;
    let mut damper = Damper::new(params)?;
    let n = (duration_s / h_s).round() as u64;
    let mut out = Vec::with_capacity(n as usize);
    for k in 0..n {
        let t = k as f64 * h_s;
        let d = demand(t);
        let rec = damper.step_on_stroke(k, t, &STILL, &command(kind, d), h_s);
        out.push(DriveSample {
            time_s: t,
            demand: d,
            output: output_of(kind, &rec),
            spool_m: rec.spool_position_m,
        });
    }
    Ok(out)
}

/// The response to a step of `amplitude` at t = 0.
pub fn step_response(
    params: &DamperParams,
    amplitude: f64,
    duration_s: f64,
    h_s: f64,
) -> Result<Vec<DriveSample>, DamperError> {
    drive_response(params, |_| amplitude, duration_s, h_s)
}

/// Gain and phase of the drive's output against a sinusoidal demand
/// `mean + amplitude·sin(2πft)` at each frequency, from the last whole cycles after a
/// settling time of 0.5 s or five periods, whichever is longer. The demand is sampled
/// every 1/200 of a period (at most 1 ms) and held, as a controller's command is, which
/// adds the hold's half-sample delay (0.9° at 200 samples per period).
pub fn frequency_response(
    params: &DamperParams,
    mean: f64,
    amplitude: f64,
    frequencies_hz: &[f64],
) -> Result<Vec<FrequencyPoint>, DamperError> {
    frequencies_hz
        .iter()
        .map(|&f| {
            let period = 1.0 / f;
            let settle = (5.0 * period).max(0.5);
            let cycles = (2.0f64).max((1.0 / period).ceil());
            let h = (period / 200.0).min(1e-3);
            let duration = settle + cycles * period;
            let w = std::f64::consts::TAU * f;
            let samples =
                drive_response(params, |t| mean + amplitude * (w * t).sin(), duration, h)?;
            // Project output on sin and cos over the whole cycles after settling.
            let (mut s, mut c, mut count) = (0.0, 0.0, 0.0);
            for p in samples.iter().filter(|p| p.time_s >= settle) {
                s += (p.output - mean) * (w * p.time_s).sin();
                c += (p.output - mean) * (w * p.time_s).cos();
                count += 1.0;
            }
            let (a_sin, a_cos) = (2.0 * s / count, 2.0 * c / count);
            Ok(FrequencyPoint {
                frequency_hz: f,
                gain: (a_sin * a_sin + a_cos * a_cos).sqrt() / amplitude,
                phase_deg: a_cos.atan2(a_sin).to_degrees(),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn first_order(tau: f64, f: f64) -> (f64, f64) {
        let wt = std::f64::consts::TAU * f * tau;
        (1.0 / (1.0 + wt * wt).sqrt(), -wt.atan().to_degrees())
    }

    /// The demand is held over each sample step (as the controller's command is), which
    /// adds the zero-order hold's half-step delay to the first-order lag.
    #[test]
    fn coil_frequency_response_is_the_first_order_lag_behind_a_hold() {
        let mut p = crate::params::DamperParams {
            damper_type: DamperKind::Mrd,
            ..test_params()
        };
        p.integration_substeps = 10;
        let tau = p.mrd.coil_time_constant_s;
        for point in frequency_response(&p, 1.0, 0.5, &[1.0, 16.0, 50.0]).expect("no effects") {
            let f = point.frequency_hz;
            let h = (1.0 / f / 200.0).min(1e-3);
            let (g, ph) = first_order(tau, f);
            let hold = 180.0 * f * h;
            let ph = ph - hold;
            assert!((point.gain - g).abs() < 2e-3, "{point:?} vs gain {g}");
            assert!(
                (point.phase_deg - ph).abs() < 0.5,
                "{point:?} vs phase {ph}"
            );
        }
    }

    fn test_params() -> DamperParams {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../params/damper.yaml"
        ))
        .expect("params/damper.yaml");
        let mut set = crate::params::ParamSet::new("damper");
        set.add_text(&text, crate::params::Origin::Text("damper.yaml".into()))
            .expect("parses");
        set.extract().expect("valid")
    }
}
