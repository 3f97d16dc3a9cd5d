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

/// The command the damper applies over each step, `delay` steps after the state it was
/// computed from (`simulation.command_delay_steps`, 0 or 1): one model of the timing for
/// the in-process runners and the graph's damper node alike.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandDelay {
    delay: u32,
    held: DamperCommand,
}

impl CommandDelay {
    /// A delay of `delay` steps (0 or 1; more is refused by the parameters' validation)
    /// before a command reaches a damper of kind `damper`, which holds its idle command
    /// until then.
    pub fn new(delay: u32, damper: DamperKind) -> Self {
        CommandDelay {
            delay,
            held: DamperCommand::idle_for(damper),
        }
    }

    /// The steps of delay.
    pub fn steps(&self) -> u32 {
        self.delay
    }

    /// Takes the command computed at step k and returns the one the damper applies over
    /// step k: the same one without delay, the one computed at step k-1 with (the idle
    /// command at step 0).
    pub fn apply(&mut self, computed: DamperCommand) -> DamperCommand {
        if self.delay == 0 {
            computed
        } else {
            std::mem::replace(&mut self.held, computed)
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

#[cfg(test)]
mod tests {
    use super::*;

    fn computed_at(k: u64) -> DamperCommand {
        DamperCommand {
            step: k,
            time_s: k as f64 * 0.001,
            kind: CommandKind::Current,
            current_demand_a: 0.1 * k as f64,
            ..Default::default()
        }
    }

    #[test]
    fn without_delay_a_command_acts_at_once_and_with_one_step_a_step_later() {
        let mut none = CommandDelay::new(0, DamperKind::Mrd);
        let mut one = CommandDelay::new(1, DamperKind::Mrd);
        assert_eq!(none.apply(computed_at(0)), computed_at(0));
        // Step 0 holds the idle demand: zero current.
        let first = one.apply(computed_at(0));
        assert_eq!(first.kind, CommandKind::Current);
        assert_eq!(first.current_demand_a, 0.0);
        for k in 1..5 {
            assert_eq!(none.apply(computed_at(k)), computed_at(k));
            assert_eq!(one.apply(computed_at(k)), computed_at(k - 1));
        }
    }
}
