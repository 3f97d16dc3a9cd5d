//! Conversions between the model types of `dbw-physics` and the wire types of
//! `suspension_msgs`. Model time is always `step × h`; the header stamp is what the graph
//! puts on the message (sim time in lockstep, wall time in real time).

use crate as msg;
use dbw_physics::params::DamperKind;
use dbw_physics::signals as model;

/// Why a message could not be turned into a model value.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WireError {
    /// An enumeration field with a value the .msg does not define.
    #[error("{message}: field `{field}` has the undefined value {value}")]
    BadEnum {
        /// Message type.
        message: &'static str,
        /// Field.
        field: &'static str,
        /// Value found.
        value: u8,
    },
}

fn header(stamp: msg::Time) -> msg::Header {
    msg::Header {
        stamp,
        frame_id: String::new(),
    }
}

/// Model → wire.
pub fn road_to_wire(r: &model::RoadSample, stamp: msg::Time) -> msg::RoadProfile {
    msg::RoadProfile {
        header: header(stamp),
        step: r.step,
        z0_m: r.z0_m,
        z0_rate_m_s: r.z0_rate_m_s,
    }
}

/// Wire → model, with model time `step × h`.
pub fn road_from_wire(m: &msg::RoadProfile, h_s: f64) -> model::RoadSample {
    model::RoadSample {
        step: m.step,
        time_s: m.step as f64 * h_s,
        z0_m: m.z0_m,
        z0_rate_m_s: m.z0_rate_m_s,
    }
}

/// Model → wire.
pub fn state_to_wire(s: &model::CarState, stamp: msg::Time) -> msg::CarState {
    msg::CarState {
        header: header(stamp),
        step: s.step,
        sprung_displacement_m: s.sprung_displacement_m,
        sprung_velocity_m_s: s.sprung_velocity_m_s,
        unsprung_displacement_m: s.unsprung_displacement_m,
        unsprung_velocity_m_s: s.unsprung_velocity_m_s,
        sprung_acceleration_m_s2: s.sprung_acceleration_m_s2,
        unsprung_acceleration_m_s2: s.unsprung_acceleration_m_s2,
        suspension_deflection_m: s.suspension_deflection_m,
        suspension_velocity_m_s: s.suspension_velocity_m_s,
        tyre_deflection_m: s.tyre_deflection_m,
    }
}

/// Wire → model, with model time `step × h`.
pub fn state_from_wire(m: &msg::CarState, h_s: f64) -> model::CarState {
    model::CarState {
        step: m.step,
        time_s: m.step as f64 * h_s,
        sprung_displacement_m: m.sprung_displacement_m,
        sprung_velocity_m_s: m.sprung_velocity_m_s,
        unsprung_displacement_m: m.unsprung_displacement_m,
        unsprung_velocity_m_s: m.unsprung_velocity_m_s,
        sprung_acceleration_m_s2: m.sprung_acceleration_m_s2,
        unsprung_acceleration_m_s2: m.unsprung_acceleration_m_s2,
        suspension_deflection_m: m.suspension_deflection_m,
        suspension_velocity_m_s: m.suspension_velocity_m_s,
        tyre_deflection_m: m.tyre_deflection_m,
    }
}

/// Model → wire.
pub fn command_to_wire(c: &model::DamperCommand, stamp: msg::Time) -> msg::DamperCommand {
    msg::DamperCommand {
        header: header(stamp),
        step: c.step,
        kind: match c.kind {
            model::CommandKind::None => msg::DamperCommand::KIND_NONE,
            model::CommandKind::Current => msg::DamperCommand::KIND_CURRENT,
            model::CommandKind::Pressure => msg::DamperCommand::KIND_PRESSURE,
        },
        current_demand_a: c.current_demand_a,
        pressure_demand_pa: c.pressure_demand_pa,
        desired_force_n: c.desired_force_n,
    }
}

/// Wire → model, with model time `step × h`.
pub fn command_from_wire(
    m: &msg::DamperCommand,
    h_s: f64,
) -> Result<model::DamperCommand, WireError> {
    let kind = match m.kind {
        msg::DamperCommand::KIND_NONE => model::CommandKind::None,
        msg::DamperCommand::KIND_CURRENT => model::CommandKind::Current,
        msg::DamperCommand::KIND_PRESSURE => model::CommandKind::Pressure,
        value => {
            return Err(WireError::BadEnum {
                message: "DamperCommand",
                field: "kind",
                value,
            });
        }
    };
    Ok(model::DamperCommand {
        step: m.step,
        time_s: m.step as f64 * h_s,
        kind,
        current_demand_a: m.current_demand_a,
        pressure_demand_pa: m.pressure_demand_pa,
        desired_force_n: m.desired_force_n,
    })
}

/// Model → wire.
pub fn damper_to_wire(d: &model::DamperOutput, stamp: msg::Time) -> msg::DamperState {
    msg::DamperState {
        header: header(stamp),
        step: d.step,
        kind: match d.kind {
            DamperKind::Passive => msg::DamperState::KIND_PASSIVE,
            DamperKind::Mrd => msg::DamperState::KIND_MRD,
            DamperKind::Fd => msg::DamperState::KIND_FD,
        },
        force_n: d.force_n,
        static_force_n: d.static_force_n,
        hysteresis_z: d.hysteresis_z,
        current_a: d.current_a,
        spool_position_m: d.spool_position_m,
        actuator_pressure_pa: d.actuator_pressure_pa,
        supply_pressure_pa: d.supply_pressure_pa,
        drive_power_w: d.drive_power_w,
    }
}

/// Wire → model, with model time `step × h`.
pub fn damper_from_wire(m: &msg::DamperState, h_s: f64) -> Result<model::DamperOutput, WireError> {
    let kind = match m.kind {
        msg::DamperState::KIND_PASSIVE => DamperKind::Passive,
        msg::DamperState::KIND_MRD => DamperKind::Mrd,
        msg::DamperState::KIND_FD => DamperKind::Fd,
        value => {
            return Err(WireError::BadEnum {
                message: "DamperState",
                field: "kind",
                value,
            });
        }
    };
    Ok(model::DamperOutput {
        step: m.step,
        time_s: m.step as f64 * h_s,
        kind,
        force_n: m.force_n,
        static_force_n: m.static_force_n,
        hysteresis_z: m.hysteresis_z,
        current_a: m.current_a,
        spool_position_m: m.spool_position_m,
        actuator_pressure_pa: m.actuator_pressure_pa,
        supply_pressure_pa: m.supply_pressure_pa,
        drive_power_w: m.drive_power_w,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn model_values_survive_the_wire(step in 0u64..1_000_000, a in -1e3f64..1e3, b in -1e3f64..1e3, kind in 0u8..3) {
            let h = 0.001;
            let stamp = msg::Time::from_seconds(step as f64 * h);
            let road = model::RoadSample { step, time_s: step as f64 * h, z0_m: a, z0_rate_m_s: b };
            prop_assert_eq!(road_from_wire(&road_to_wire(&road, stamp), h), road);
            let state = model::CarState { step, time_s: step as f64 * h, sprung_displacement_m: a, tyre_deflection_m: b, sprung_acceleration_m_s2: a * b, ..Default::default() };
            prop_assert_eq!(state_from_wire(&state_to_wire(&state, stamp), h), state);
            let kinds = [model::CommandKind::None, model::CommandKind::Current, model::CommandKind::Pressure];
            let cmd = model::DamperCommand { step, time_s: step as f64 * h, kind: kinds[kind as usize], current_demand_a: a, pressure_demand_pa: b, desired_force_n: a - b };
            prop_assert_eq!(command_from_wire(&command_to_wire(&cmd, stamp), h).expect("valid"), cmd);
            let dk = [DamperKind::Passive, DamperKind::Mrd, DamperKind::Fd];
            let d = model::DamperOutput { step, time_s: step as f64 * h, kind: dk[kind as usize], force_n: a, static_force_n: b, hysteresis_z: 0.5, current_a: 1.0, spool_position_m: 1e-5, actuator_pressure_pa: 1e6, supply_pressure_pa: 3e6, drive_power_w: 24.0 };
            prop_assert_eq!(damper_from_wire(&damper_to_wire(&d, stamp), h).expect("valid"), d);
        }
    }

    #[test]
    fn undefined_enumerations_are_refused() {
        let m = msg::DamperCommand {
            kind: 9,
            ..Default::default()
        };
        assert!(matches!(
            command_from_wire(&m, 0.001),
            Err(WireError::BadEnum { value: 9, .. })
        ));
    }
}
