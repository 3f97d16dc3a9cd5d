//! A trace as channels: one array per measured quantity, NaN where a message or a field is
//! missing, so that replays and noise estimates index them directly.

use dbw_physics::params::DamperKind;
use dbw_physics::signals::{CarState, CommandKind, DamperCommand, DamperOutput, RoadSample};
use dbw_physics::trace::Trace;

/// The recorded channels of a trace.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The period h [s].
    pub period_s: f64,
    /// The first step's index k.
    pub first_step: u64,
    /// The damper's kind (from its records).
    pub kind: Option<DamperKind>,
    /// Road z0 [m].
    pub z0: Vec<f64>,
    /// Road rate [m/s].
    pub z0_rate: Vec<f64>,
    /// Sprung displacement x1 [m].
    pub x1: Vec<f64>,
    /// Sprung velocity [m/s].
    pub v1: Vec<f64>,
    /// Unsprung displacement x2 [m].
    pub x2: Vec<f64>,
    /// Unsprung velocity [m/s].
    pub v2: Vec<f64>,
    /// Sprung acceleration (mean over the step ending at t_k) [m/s²].
    pub a1: Vec<f64>,
    /// Unsprung acceleration (mean over the step ending at t_k) [m/s²].
    pub a2: Vec<f64>,
    /// Suspension deflection x [m].
    pub deflection: Vec<f64>,
    /// Suspension velocity [m/s].
    pub deflection_rate: Vec<f64>,
    /// Tyre deflection x2 − z0 [m].
    pub tyre: Vec<f64>,
    /// The command's kind (None where there is no command).
    pub command_kind: Vec<Option<CommandKind>>,
    /// Current demand [A].
    pub current_demand: Vec<f64>,
    /// Pressure demand [Pa].
    pub pressure_demand: Vec<f64>,
    /// Mean damper force over the step starting at t_k [N].
    pub force: Vec<f64>,
    /// Its static part [N].
    pub static_force: Vec<f64>,
    /// MRD coil current at t_k [A].
    pub current: Vec<f64>,
    /// FD spool position at t_k [m].
    pub spool: Vec<f64>,
    /// FD actuator pressure at t_k [Pa].
    pub pressure: Vec<f64>,
    /// What the plant applied over each step where that is not the damper's record of the
    /// step (a real-time run: the latest record that had reached it); None otherwise.
    pub applied: Option<AppliedForce>,
}

/// The force a real-time plant applied over each step (NaN where none had arrived).
#[derive(Debug, Clone, PartialEq)]
pub struct AppliedForce {
    /// Mean damper force [N], its static part included.
    pub force: Vec<f64>,
    /// Its static part [N].
    pub static_force: Vec<f64>,
}

fn nan_or(v: Option<f64>) -> f64 {
    v.unwrap_or(f64::NAN)
}

impl Series {
    /// The channels of `trace`.
    pub fn of(trace: &Trace) -> Series {
        let n = trace.steps.len();
        let mut s = Series {
            period_s: trace.period_s,
            first_step: trace.steps.first().map_or(0, |t| t.step),
            kind: trace.damper_kind(),
            z0: Vec::with_capacity(n),
            z0_rate: Vec::with_capacity(n),
            x1: Vec::with_capacity(n),
            v1: Vec::with_capacity(n),
            x2: Vec::with_capacity(n),
            v2: Vec::with_capacity(n),
            a1: Vec::with_capacity(n),
            a2: Vec::with_capacity(n),
            deflection: Vec::with_capacity(n),
            deflection_rate: Vec::with_capacity(n),
            tyre: Vec::with_capacity(n),
            command_kind: Vec::with_capacity(n),
            current_demand: Vec::with_capacity(n),
            pressure_demand: Vec::with_capacity(n),
            force: Vec::with_capacity(n),
            static_force: Vec::with_capacity(n),
            current: Vec::with_capacity(n),
            spool: Vec::with_capacity(n),
            pressure: Vec::with_capacity(n),
            applied: None,
        };
        for t in &trace.steps {
            let r = t.road.as_ref();
            s.z0.push(nan_or(r.map(|r| r.z0_m)));
            s.z0_rate.push(nan_or(r.map(|r| r.z0_rate_m_s)));
            let c = t.state.as_ref();
            s.x1.push(nan_or(c.map(|c| c.sprung_displacement_m)));
            s.v1.push(nan_or(c.map(|c| c.sprung_velocity_m_s)));
            s.x2.push(nan_or(c.map(|c| c.unsprung_displacement_m)));
            s.v2.push(nan_or(c.map(|c| c.unsprung_velocity_m_s)));
            s.a1.push(nan_or(c.map(|c| c.sprung_acceleration_m_s2)));
            s.a2.push(nan_or(c.map(|c| c.unsprung_acceleration_m_s2)));
            s.deflection
                .push(nan_or(c.map(|c| c.suspension_deflection_m)));
            s.deflection_rate
                .push(nan_or(c.map(|c| c.suspension_velocity_m_s)));
            s.tyre.push(nan_or(c.map(|c| c.tyre_deflection_m)));
            let m = t.command.as_ref();
            s.command_kind.push(m.map(|m| m.kind));
            s.current_demand.push(nan_or(m.map(|m| m.current_demand_a)));
            s.pressure_demand
                .push(nan_or(m.map(|m| m.pressure_demand_pa)));
            let d = t.damper.as_ref();
            s.force.push(nan_or(d.map(|d| d.force_n)));
            s.static_force.push(nan_or(d.map(|d| d.static_force_n)));
            s.current.push(nan_or(d.map(|d| d.current_a)));
            s.spool.push(nan_or(d.map(|d| d.spool_position_m)));
            s.pressure.push(nan_or(d.map(|d| d.actuator_pressure_pa)));
        }
        if trace.steps.iter().any(|t| t.applied.is_some()) {
            let a = |f: fn(&DamperOutput) -> f64| -> Vec<f64> {
                trace
                    .steps
                    .iter()
                    .map(|t| nan_or(t.applied.as_ref().map(f)))
                    .collect()
            };
            s.applied = Some(AppliedForce {
                force: a(|d| d.force_n),
                static_force: a(|d| d.static_force_n),
            });
        }
        s
    }

    /// Number of steps.
    pub fn len(&self) -> usize {
        self.x1.len()
    }

    /// Whether there is no step.
    pub fn is_empty(&self) -> bool {
        self.x1.is_empty()
    }

    /// t_k of index i [s].
    pub fn time_s(&self, i: usize) -> f64 {
        (self.first_step + i as u64) as f64 * self.period_s
    }

    /// The road sample at index i (NaN fields where missing).
    pub fn road(&self, i: usize) -> RoadSample {
        RoadSample {
            step: self.first_step + i as u64,
            time_s: self.time_s(i),
            z0_m: self.z0[i],
            z0_rate_m_s: self.z0_rate[i],
        }
    }

    /// The car state at index i as recorded.
    pub fn state(&self, i: usize) -> CarState {
        CarState {
            step: self.first_step + i as u64,
            time_s: self.time_s(i),
            sprung_displacement_m: self.x1[i],
            sprung_velocity_m_s: self.v1[i],
            unsprung_displacement_m: self.x2[i],
            unsprung_velocity_m_s: self.v2[i],
            sprung_acceleration_m_s2: self.a1[i],
            unsprung_acceleration_m_s2: self.a2[i],
            suspension_deflection_m: self.deflection[i],
            suspension_velocity_m_s: self.deflection_rate[i],
            tyre_deflection_m: self.tyre[i],
        }
    }

    /// The command at index i (None without one).
    pub fn command(&self, i: usize) -> Option<DamperCommand> {
        let kind = self.command_kind[i]?;
        Some(DamperCommand {
            step: self.first_step + i as u64,
            time_s: self.time_s(i),
            kind,
            current_demand_a: self.current_demand[i],
            pressure_demand_pa: self.pressure_demand[i],
            desired_force_n: f64::NAN,
        })
    }

    /// The recorded damper output's fields at index i, as far as a replay reads them.
    pub fn damper(&self, i: usize) -> Option<DamperOutput> {
        self.damper_fields(i, self.force[i], self.static_force[i])
    }

    fn damper_fields(&self, i: usize, force: f64, static_force: f64) -> Option<DamperOutput> {
        let kind = self.kind?;
        force.is_finite().then(|| DamperOutput {
            step: self.first_step + i as u64,
            time_s: self.time_s(i),
            kind,
            force_n: force,
            static_force_n: if static_force.is_finite() {
                static_force
            } else {
                0.0
            },
            hysteresis_z: f64::NAN,
            current_a: self.current[i],
            spool_position_m: self.spool[i],
            actuator_pressure_pa: self.pressure[i],
            supply_pressure_pa: f64::NAN,
            drive_power_w: f64::NAN,
        })
    }

    /// The damper output the plant applied over the step at index i, as far as its replay
    /// reads it: the recorded damper output, or in a real-time run the one that had reached
    /// the plant (None without one).
    pub fn applied_damper(&self, i: usize) -> Option<DamperOutput> {
        let Some(a) = &self.applied else {
            return self.damper(i);
        };
        self.damper_fields(i, a.force[i], a.static_force[i])
    }

    /// The car-state channels, by name, for noise estimates and perturbations.
    pub fn state_channels_mut(&mut self) -> [(&'static str, &mut Vec<f64>); 9] {
        [
            ("sprung_displacement_m", &mut self.x1),
            ("sprung_velocity_m_s", &mut self.v1),
            ("unsprung_displacement_m", &mut self.x2),
            ("unsprung_velocity_m_s", &mut self.v2),
            ("sprung_acceleration_m_s2", &mut self.a1),
            ("unsprung_acceleration_m_s2", &mut self.a2),
            ("suspension_deflection_m", &mut self.deflection),
            ("suspension_velocity_m_s", &mut self.deflection_rate),
            ("tyre_deflection_m", &mut self.tyre),
        ]
    }

    /// Every measured channel, by name (commands included).
    pub fn channels_mut(&mut self) -> Vec<(&'static str, &mut Vec<f64>)> {
        vec![
            ("road.z0_m", &mut self.z0),
            ("road.z0_rate_m_s", &mut self.z0_rate),
            ("car_state.sprung_displacement_m", &mut self.x1),
            ("car_state.sprung_velocity_m_s", &mut self.v1),
            ("car_state.unsprung_displacement_m", &mut self.x2),
            ("car_state.unsprung_velocity_m_s", &mut self.v2),
            ("car_state.sprung_acceleration_m_s2", &mut self.a1),
            ("car_state.unsprung_acceleration_m_s2", &mut self.a2),
            ("car_state.suspension_deflection_m", &mut self.deflection),
            (
                "car_state.suspension_velocity_m_s",
                &mut self.deflection_rate,
            ),
            ("car_state.tyre_deflection_m", &mut self.tyre),
            ("damper_command.current_demand_a", &mut self.current_demand),
            (
                "damper_command.pressure_demand_pa",
                &mut self.pressure_demand,
            ),
            ("damper_state.force_n", &mut self.force),
            ("damper_state.current_a", &mut self.current),
            ("damper_state.spool_position_m", &mut self.spool),
            ("damper_state.actuator_pressure_pa", &mut self.pressure),
        ]
    }

    /// The same series with every car-state channel advanced by `delay_s`: the state at
    /// index i becomes the recorded one at t_i + delay (a cubic through the neighbouring
    /// records), which undoes a sensor delay of that size. The last indices, past the
    /// record, become NaN.
    pub fn with_state_advanced(&self, delay_s: f64) -> Series {
        let mut out = self.clone();
        let shift = delay_s / self.period_s;
        for (_, ch) in out.state_channels_mut() {
            let src = ch.clone();
            for (i, v) in ch.iter_mut().enumerate() {
                *v = catmull_rom(&src, i as f64 + shift);
            }
        }
        out
    }
}

/// The Catmull-Rom cubic through `y` at fractional index `at` (NaN outside the record or
/// next to a missing sample).
pub fn catmull_rom(y: &[f64], at: f64) -> f64 {
    let i = at.floor();
    let t = at - i;
    let i = i as isize;
    let n = y.len() as isize;
    if i < 0 || i >= n {
        return f64::NAN;
    }
    if t < 1e-12 {
        return y[i as usize];
    }
    if i + 1 >= n {
        return f64::NAN;
    }
    let get = |j: isize| y[j.clamp(0, n - 1) as usize];
    let (p0, p1, p2, p3) = (get(i - 1), get(i), get(i + 1), get(i + 2));
    let t2 = t * t;
    let t3 = t2 * t;
    0.5 * (2.0 * p1
        + (-p0 + p2) * t
        + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2
        + (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * t3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn catmull_rom_passes_through_the_samples_and_is_exact_for_a_quadratic() {
        let y: Vec<f64> = (0..10).map(|k| (k as f64).powi(2)).collect();
        assert_eq!(catmull_rom(&y, 3.0), 9.0);
        assert!((catmull_rom(&y, 4.25) - 4.25f64.powi(2)).abs() < 1e-12);
        assert!(catmull_rom(&y, 9.5).is_nan());
    }
}
