//! The damper alone on a sinusoidal stroke, as on the paper's test bench (Figs 3, 4, 6, 7).

use crate::damper::{Damper, StrokeExtrapolation};
use crate::params::DamperParams;
use crate::signals::DamperCommand;

/// A bench test: x(t) = amplitude·sin(2π f t) at a constant command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchSpec {
    /// Stroke frequency [Hz].
    pub frequency_hz: f64,
    /// Stroke amplitude [m].
    pub amplitude_m: f64,
    /// Cycles run before the recorded one, so that the hysteresis and the drive settle.
    pub warmup_cycles: u32,
    /// Samples per cycle [-].
    pub samples_per_cycle: u32,
    /// The constant command.
    pub command: DamperCommand,
}

/// One sample of the recorded cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchSample {
    /// Time from the start of the recorded cycle [s].
    pub time_s: f64,
    /// Stroke x [m].
    pub displacement_m: f64,
    /// Stroke velocity ẋ [m/s].
    pub velocity_m_s: f64,
    /// Damper force at that instant [N].
    pub force_n: f64,
}

/// Runs the bench test and returns the last cycle.
pub fn run_bench(
    params: &DamperParams,
    spec: &BenchSpec,
) -> Result<Vec<BenchSample>, crate::damper::DamperError> {
    let mut damper = Damper::new(params)?;
    let period = 1.0 / spec.frequency_hz;
    let n = spec.samples_per_cycle.max(8);
    let h = period / f64::from(n);
    let w = std::f64::consts::TAU * spec.frequency_hz;
    let a = spec.amplitude_m;
    let total = u64::from(spec.warmup_cycles + 1) * u64::from(n);
    let first_recorded = total - u64::from(n);
    let mut out = Vec::with_capacity(n as usize + 1);
    for k in 0..=total {
        let t = k as f64 * h;
        let (x, v, acc) = (
            a * (w * t).sin(),
            a * w * (w * t).cos(),
            -a * w * w * (w * t).sin(),
        );
        if k >= first_recorded {
            out.push(BenchSample {
                time_s: (k - first_recorded) as f64 * h,
                displacement_m: x,
                velocity_m_s: v,
                force_n: damper.model().force_at(damper.state(), x, v, acc),
            });
        }
        if k == total {
            break;
        }
        let stroke = StrokeExtrapolation {
            x_m: x,
            v_m_s: v,
            a_m_s2: acc,
        };
        damper.step_on_stroke(k, t, &stroke, &spec.command, h);
    }
    Ok(out)
}

/// Energy dissipated over the recorded samples, ∮ F dx [J] (trapezoidal in time on F·ẋ).
pub fn dissipated_energy_j(samples: &[BenchSample]) -> f64 {
    samples
        .windows(2)
        .map(|w| {
            let dt = w[1].time_s - w[0].time_s;
            0.5 * (w[0].force_n * w[0].velocity_m_s + w[1].force_n * w[1].velocity_m_s) * dt
        })
        .sum()
}

/// The Bingham plastic model the paper sets against its MRD model: a Coulomb yield force
/// and a dashpot, F = α(i)·z_max·sign(ẋ) + c0(i)·ẋ + k0(i)·x + f0, with the MRD's own
/// parameters: what eq 1-2 reduces to without the Bouc-Wen memory.
pub fn bingham_force_n(p: &crate::params::MrdParams, current_a: f64, x_m: f64, v_m_s: f64) -> f64 {
    let i = current_a;
    bingham_dissipative_force_n(p, i, v_m_s)
        + (p.stiffness_n_per_m_at_0a + p.stiffness_n_per_m_per_a * i) * x_m
        + p.gas_force_n
}

/// The dissipative part of [`bingham_force_n`]: α(i)·z_max·sign(ẋ) + c0(i)·ẋ [N] (the
/// yield force and the dashpot, without the accumulator's spring and gas force).
pub fn bingham_dissipative_force_n(
    p: &crate::params::MrdParams,
    current_a: f64,
    v_m_s: f64,
) -> f64 {
    let bw = crate::bouc_wen::BoucWen::new(&p.bouc_wen);
    let i = current_a;
    let sign = crate::numerics::sign_or_zero(v_m_s);
    (p.hysteretic_force_n_at_0a + p.hysteretic_force_n_per_a * i) * bw.bound() * sign
        + (p.viscous_damping_n_s_per_m_at_0a + p.viscous_damping_n_s_per_m_per_a * i) * v_m_s
}

/// The Coulomb model the FD's degenerates into without its frictional memory:
/// F = α(P_A)·z_max·sign(ẋ).
pub fn coulomb_force_n(p: &crate::params::FdParams, actuator_pressure_pa: f64, v_m_s: f64) -> f64 {
    let bw = crate::bouc_wen::BoucWen::new(&p.bouc_wen);
    let alpha = p.force_per_pa() * actuator_pressure_pa.max(0.0);
    let sign = crate::numerics::sign_or_zero(v_m_s);
    alpha * bw.bound() * sign
}
