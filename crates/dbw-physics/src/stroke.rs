//! The damper block driven on a measured stroke, sample by sample: what a test rig does to
//! a damper, and what the bench fit and the bench diagnosis replay. It steps the same
//! [`Damper`] block as the car, on the cubic through each pair of samples' displacements and
//! velocities, in sub-steps fine enough for the Bouc-Wen law's stiffness after a reversal
//! and for a stiff series bush.

use crate::damper::{
    Damper, DamperLaw, DamperModel, DamperState, DriveOverride, LinearDrive, SimulatedDrive,
    StrokeHermite, StrokeSource,
};
use crate::signals::{CommandKind, DamperCommand};

/// The largest h·|∂ż/∂z| a sub-step may take on a measured stroke.
///
/// The Bouc-Wen law is rate-independent: dz/dx = A − |z|^n·(γ·sign(z·ẋ) + β), and its
/// linearisation in z has the rate |∂ż/∂z| = n·|z|^(n−1)·|γ·sign(z·ẋ) + β|·|ẋ|, at most
/// n·|γ·sign(z·ẋ) + β|·|ẋ| for |z| ≤ 1 (which A = β + γ guarantees from z = 0). That is
/// n·A on a loading branch and n·(γ − β) just after a reversal, which for β < 0 is several
/// times more. Each sample interval is cut into sub-steps of stroke at most
/// `MAX_STEP_STIFFNESS / bound`, taken with the signs at both ends of the interval (so that
/// a reversal inside it counts): h·|λ| ≤ 0.4 and z moves by at most 0.4 per sub-step, well
/// inside RK4's stability limit (2.78), with a local error of order (h·λ)^5/120 < 1e-4 of z
/// that the contracting law does not accumulate: on the measured MR and friction damper
/// strokes a four times finer sub-step changes the force trace by less than a thousandth
/// of its r.m.s. (dbw-ident's model tests). It was 0.2, which doubled the cost of every
/// fit for no change in any reported NRMSE at four decimals beyond 1e-4.
pub const MAX_STEP_STIFFNESS: f64 = 0.4;

/// At most this many sub-steps per sample interval (a guard against a degenerate shape).
pub const MAX_SUBSTEPS: u32 = 4000;

/// One sample of a measured stroke.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokeSample {
    /// Time [s].
    pub time_s: f64,
    /// Stroke x [m].
    pub displacement_m: f64,
    /// Stroke velocity ẋ [m/s].
    pub velocity_m_s: f64,
    /// The drive input at this instant: MRD current [A], FD actuator pressure [Pa] (or, on
    /// a bench friction damper, whatever quantity its α is linear in).
    pub drive: f64,
}

/// What the samples' `drive` is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriveInput {
    /// The drive's command: the drive's dynamics (coil, valve, hydraulics, and their
    /// effects) run from it, the command held over each sample interval.
    Commanded,
    /// The drive's measured output (coil current, actuator pressure): it is imposed,
    /// linear between samples, and the drive's dynamics do not run.
    Measured,
}

/// The damper at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleOutput {
    /// The force through the damper's mounting at the sample [N].
    pub force_n: f64,
    /// Bouc-Wen z at the sample [-].
    pub z: f64,
    /// MRD coil current at the sample [A] (0 for others).
    pub current_a: f64,
    /// FD actuator pressure at the sample [Pa] (0 for others).
    pub actuator_pressure_pa: f64,
    /// The stroke's acceleration at the sample [m/s²]: the cubic's through the sample and
    /// the next (the last: the previous one's at its end).
    pub acceleration_m_s2: f64,
}

fn command_for(model: &DamperModel, drive: f64) -> DamperCommand {
    match model.law() {
        DamperLaw::Mrd(_) => DamperCommand {
            kind: CommandKind::Current,
            current_demand_a: drive,
            ..Default::default()
        },
        DamperLaw::Fd(_) => DamperCommand {
            kind: CommandKind::Pressure,
            pressure_demand_pa: drive,
            ..Default::default()
        },
        DamperLaw::Passive { .. } => DamperCommand::default(),
    }
}

/// The sub-steps the Bouc-Wen law needs over an interval of stroke velocities v0 → v1 of
/// length h from state z (see [`MAX_STEP_STIFFNESS`]).
fn bouc_wen_substeps(
    model: &DamperModel,
    s: &DamperState,
    v0: f64,
    v1: f64,
    h: f64,
    max_step: f64,
) -> u32 {
    if matches!(model.law(), DamperLaw::Passive { .. }) {
        return 1;
    }
    let bound = model.hysteresis_stiffness_per_m(s, v0, v1);
    let stroke = 0.5 * (v0.abs() + v1.abs()) * h;
    // An inner dashpot lets z relax even at rest.
    let relaxation = model.relaxation_rate_per_s(s) * h;
    (((bound * stroke + relaxation) / max_step).ceil() as u32).clamp(1, MAX_SUBSTEPS)
}

/// Runs `model` from its rest state (or `start`) over `samples`, and returns the damper at
/// each sample. `max_step` bounds each sub-step as [`MAX_STEP_STIFFNESS`] explains (smaller
/// is finer). The sample intervals need not be equal, but `command_delay` counts its delay
/// in intervals of the first one.
pub fn run_on_samples(
    model: &DamperModel,
    samples: &[StrokeSample],
    input: DriveInput,
    max_step: f64,
    start: Option<DamperState>,
) -> Vec<SampleOutput> {
    let mut damper = Damper::from_model(*model, 1);
    if let Some(s) = start {
        damper.set_state(s);
    }
    let mut out = Vec::with_capacity(samples.len());
    let hermite = |a: &StrokeSample, b: &StrokeSample| StrokeHermite {
        x0: a.displacement_m,
        v0: a.velocity_m_s,
        x1: b.displacement_m,
        v1: b.velocity_m_s,
        h_s: b.time_s - a.time_s,
    };
    let mut last_acceleration = 0.0;
    for (k, pair) in samples.windows(2).enumerate() {
        let (a, b) = (&pair[0], &pair[1]);
        let h = b.time_s - a.time_s;
        if h <= 0.0 {
            out.push(sample_output(
                model,
                damper.state(),
                a,
                last_acceleration,
                input,
            ));
            continue;
        }
        let stroke = hermite(a, b);
        out.push(sample_output(
            model,
            damper.state(),
            a,
            stroke.acceleration(0.0),
            input,
        ));
        last_acceleration = stroke.acceleration(h);
        let state = *damper.state();
        let n = bouc_wen_substeps(model, &state, a.velocity_m_s, b.velocity_m_s, h, max_step);
        damper.set_substeps(n);
        let cmd = command_for(model, a.drive);
        match input {
            DriveInput::Commanded => {
                damper.step_with(k as u64, a.time_s, &stroke, &cmd, &SimulatedDrive, h);
            }
            DriveInput::Measured => {
                let drive = LinearDrive {
                    start: a.drive,
                    end: b.drive,
                    h_s: h,
                };
                damper.step_with(k as u64, a.time_s, &stroke, &cmd, &drive, h);
            }
        }
    }
    if let Some(last) = samples.last() {
        out.push(sample_output(
            model,
            damper.state(),
            last,
            last_acceleration,
            input,
        ));
    }
    out
}

fn sample_output(
    model: &DamperModel,
    s: &DamperState,
    sample: &StrokeSample,
    acceleration_m_s2: f64,
    input: DriveInput,
) -> SampleOutput {
    let prescribed = match input {
        DriveInput::Measured => LinearDrive {
            start: sample.drive,
            end: sample.drive,
            h_s: 1.0,
        }
        .at(0.0),
        DriveInput::Commanded => None,
    };
    let e = model.evaluate(
        s,
        sample.displacement_m,
        sample.velocity_m_s,
        acceleration_m_s2,
        0.0,
        prescribed,
    );
    let (current_a, actuator_pressure_pa) = match (model.law(), prescribed) {
        (DamperLaw::Mrd(_), Some((i, _))) => (i, 0.0),
        (DamperLaw::Mrd(_), None) => (s.current_a, 0.0),
        (DamperLaw::Fd(_), Some((p, _))) => (0.0, p),
        (DamperLaw::Fd(_), None) => (0.0, s.actuator_pressure_pa),
        (DamperLaw::Passive { .. }, _) => (0.0, 0.0),
    };
    SampleOutput {
        force_n: e.force_n,
        z: s.z,
        current_a,
        actuator_pressure_pa,
        acceleration_m_s2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effects::DamperEffects;
    use crate::params::{BoucWenParams, MrdParams};

    fn mrd(a: f64, beta_fraction: f64, n: f64) -> DamperModel {
        let p = MrdParams {
            hysteretic_force_n_at_0a: 100.0,
            hysteretic_force_n_per_a: 400.0,
            viscous_damping_n_s_per_m_at_0a: 800.0,
            viscous_damping_n_s_per_m_per_a: 2000.0,
            stiffness_n_per_m_at_0a: 1000.0,
            stiffness_n_per_m_per_a: 0.0,
            gas_force_n: 50.0,
            bouc_wen: BoucWenParams {
                a_per_m: a,
                beta_per_m: beta_fraction * a,
                gamma_per_m: (1.0 - beta_fraction) * a,
                n,
            },
            coil_time_constant_s: 0.01,
            max_current_a: 2.0,
            supply_voltage_v: 12.0,
        };
        let fx = DamperEffects::default();
        DamperModel::from_law(
            DamperLaw::Mrd(crate::damper::MrdModel::with_effects(&p, &fx)),
            &fx,
        )
        .expect("no effects")
    }

    fn sine(n: usize, h: f64, amp: f64, f: f64, current: f64) -> Vec<StrokeSample> {
        let w = std::f64::consts::TAU * f;
        (0..n)
            .map(|k| {
                let t = k as f64 * h;
                StrokeSample {
                    time_s: t,
                    displacement_m: amp * (w * t).sin(),
                    velocity_m_s: amp * w * (w * t).cos(),
                    drive: current,
                }
            })
            .collect()
    }

    #[test]
    fn a_finer_sub_step_changes_the_force_by_far_less_than_its_rms() {
        let model = mrd(8000.0, -1.0, 1.0);
        let s = sine(3000, 1e-3, 0.01, 3.0, 0.5);
        let a = run_on_samples(&model, &s, DriveInput::Measured, MAX_STEP_STIFFNESS, None);
        let b = run_on_samples(
            &model,
            &s,
            DriveInput::Measured,
            MAX_STEP_STIFFNESS / 4.0,
            None,
        );
        let rms = (a.iter().map(|o| o.force_n * o.force_n).sum::<f64>() / a.len() as f64).sqrt();
        let diff = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x.force_n - y.force_n).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-3 * rms, "max difference {diff} against rms {rms}");
    }

    #[test]
    fn a_measured_current_is_imposed_and_a_commanded_one_passes_the_coil() {
        let model = mrd(5000.0, 0.5, 1.0);
        let mut s = sine(200, 1e-3, 0.0, 1.0, 0.0);
        for (k, x) in s.iter_mut().enumerate() {
            x.drive = if k >= 50 { 1.0 } else { 0.0 };
        }
        let measured = run_on_samples(&model, &s, DriveInput::Measured, 0.2, None);
        assert_eq!(measured[60].current_a, 1.0);
        let commanded = run_on_samples(&model, &s, DriveInput::Commanded, 0.2, None);
        // The coil's 10 ms lag from the command held from sample 50 on.
        for k in [55usize, 60, 80] {
            let t = (k - 50) as f64 * 1e-3;
            let want = 1.0 - (-t / 0.01).exp();
            assert!((commanded[k].current_a - want).abs() < 1e-6, "sample {k}");
        }
    }
}
