//! The values the blocks exchange once per exchange step: what one message carries.
//!
//! These are model types; the ROS wire types of `msgs/` mirror them field for field and
//! are joined to them by conversions in the node adapters.

use crate::params::DamperKind;

/// The road under the tyre at step k (road generator → plant).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RoadSample {
    /// Exchange step index k.
    pub step: u64,
    /// t_k [s].
    pub time_s: f64,
    /// Road elevation z0(t_k) [m].
    pub z0_m: f64,
    /// Mean rate of z0 over [t_k, t_k + h] [m/s]; the plant integrates
    /// z0(t_k + τ) = z0_m + z0_rate_m_s·τ.
    pub z0_rate_m_s: f64,
}

/// The quarter car at step k (plant → controller, damper).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CarState {
    /// Exchange step index k.
    pub step: u64,
    /// t_k [s].
    pub time_s: f64,
    /// Sprung-mass displacement x1 [m].
    pub sprung_displacement_m: f64,
    /// Sprung-mass velocity [m/s].
    pub sprung_velocity_m_s: f64,
    /// Unsprung-mass displacement x2 [m].
    pub unsprung_displacement_m: f64,
    /// Unsprung-mass velocity [m/s].
    pub unsprung_velocity_m_s: f64,
    /// Absolute sprung-mass acceleration, the mean over the step ending at t_k [m/s²].
    pub sprung_acceleration_m_s2: f64,
    /// Absolute unsprung-mass acceleration, the mean over the step ending at t_k [m/s²].
    pub unsprung_acceleration_m_s2: f64,
    /// Suspension deflection x = x1 − x2 [m].
    pub suspension_deflection_m: f64,
    /// Suspension deflection rate ẋ [m/s].
    pub suspension_velocity_m_s: f64,
    /// Tyre deflection x2 − z0 [m].
    pub tyre_deflection_m: f64,
}

impl CarState {
    /// Relative acceleration ẍ = ẍ1 − ẍ2 (mean over the step ending at t_k) [m/s²].
    pub fn suspension_acceleration_m_s2(&self) -> f64 {
        self.sprung_acceleration_m_s2 - self.unsprung_acceleration_m_s2
    }
}

/// The damper's stroke at step k as the car moves it (plant → damper): the true relative
/// motion of the damper's two mounts, which no sensor stands between. `car_state` carries
/// what the sensors give of the same motion; the two differ only where a sensor effect
/// (a delay, a filter, a bias, noise) acts.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DamperStroke {
    /// Exchange step index k.
    pub step: u64,
    /// t_k [s].
    pub time_s: f64,
    /// Suspension deflection x = x1 − x2 at t_k [m].
    pub deflection_m: f64,
    /// Its rate ẋ at t_k [m/s].
    pub velocity_m_s: f64,
    /// The relative acceleration ẍ = ẍ1 − ẍ2, the mean over the step ending at t_k
    /// [m/s²].
    pub acceleration_m_s2: f64,
}

impl DamperStroke {
    /// The stroke a car state describes (the sensors' deflection and accelerations taken
    /// as the damper's): what a replay on a record without the plant's own stroke uses.
    pub fn of_state(state: &CarState) -> Self {
        DamperStroke {
            step: state.step,
            time_s: state.time_s,
            deflection_m: state.suspension_deflection_m,
            velocity_m_s: state.suspension_velocity_m_s,
            acceleration_m_s2: state.suspension_acceleration_m_s2(),
        }
    }
}

/// What the damper's drive is commanded to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CommandKind {
    /// No command (passive damper).
    #[default]
    None,
    /// MRD coil current demand.
    Current,
    /// FD actuator pressure demand.
    Pressure,
}

/// The largest magnitude a signal may have, by the unit of its name: far beyond
/// anything a car or a bench reaches (a quarter car's damper force is a few kN, its
/// accelerations tens of m/s²), so that only a diverging model or a broken or hostile sender trips them. The
/// receivers of the graph's messages check them (`dbw_msgs::convert`), and the runners'
/// divergence check ([`crate::runner::check_step_finite`]) as well.
pub const PHYSICAL_BOUNDS: [(&str, f64); 8] = [
    ("m", 10.0),
    // A rough ISO 8608 H road at 120 km/h has a profile rate of about 24 m/s r.m.s.
    ("m/s", 1e3),
    ("m/s^2", 1e4),
    ("N", 1e6),
    ("A", 1e3),
    ("Pa", 1e10),
    ("W", 1e7),
    ("-", 1e3),
];

/// The bound of [`PHYSICAL_BOUNDS`] for `unit` (infinite for a unit it does not list).
pub fn physical_bound(unit: &str) -> f64 {
    PHYSICAL_BOUNDS
        .iter()
        .find(|(u, _)| *u == unit)
        .map_or(f64::INFINITY, |(_, b)| *b)
}

/// The controller's command at step k (controller → damper).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DamperCommand {
    /// Exchange step index k.
    pub step: u64,
    /// t_k [s].
    pub time_s: f64,
    /// Which of the demands applies.
    pub kind: CommandKind,
    /// Coil current demand [A].
    pub current_demand_a: f64,
    /// Actuator pressure demand [Pa].
    pub pressure_demand_pa: f64,
    /// The force the law asked for [N] (NaN when the law has none).
    pub desired_force_n: f64,
}

impl DamperCommand {
    /// A zero demand of the kind `damper` takes (what a drive holds before its first
    /// command arrives).
    pub fn idle_for(damper: DamperKind) -> DamperCommand {
        DamperCommand {
            kind: match damper {
                DamperKind::Passive => CommandKind::None,
                DamperKind::Mrd => CommandKind::Current,
                DamperKind::Fd => CommandKind::Pressure,
            },
            desired_force_n: f64::NAN,
            ..Default::default()
        }
    }
}

/// The damper at step k (damper → plant).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DamperOutput {
    /// Exchange step index k.
    pub step: u64,
    /// t_k [s].
    pub time_s: f64,
    /// Which damper.
    pub kind: DamperKind,
    /// Mean force over [t_k, t_k + h] [N], including `static_force_n`.
    pub force_n: f64,
    /// The part balanced at static equilibrium (MRD gas force) [N].
    pub static_force_n: f64,
    /// Bouc-Wen z at t_k [-].
    pub hysteresis_z: f64,
    /// MRD coil current at t_k [A].
    pub current_a: f64,
    /// FD spool position at t_k [m].
    pub spool_position_m: f64,
    /// FD actuator pressure at t_k [Pa].
    pub actuator_pressure_pa: f64,
    /// FD supply pressure at t_k [Pa].
    pub supply_pressure_pa: f64,
    /// Mean drive power over [t_k, t_k + h] [W].
    pub drive_power_w: f64,
}

impl DamperOutput {
    /// The force the plant applies: the mean force less the static part [N].
    pub fn dynamic_force_n(&self) -> f64 {
        self.force_n - self.static_force_n
    }
}
