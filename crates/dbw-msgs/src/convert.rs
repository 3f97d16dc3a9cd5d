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
    /// A number that is NaN, infinite, or beyond its field's physical bound
    /// ([`WIRE_BOUNDS`]).
    #[error(
        "{message} of step {step}: field `{field}` is {value}; expected a finite number of magnitude at most {bound} {unit}"
    )]
    BadValue {
        /// Message type.
        message: &'static str,
        /// Its step.
        step: u64,
        /// Field.
        field: &'static str,
        /// Value found.
        value: f64,
        /// The bound on its magnitude.
        bound: f64,
        /// The field's unit.
        unit: &'static str,
    },
    /// A damper force beyond the receiver's multiple of the damper's capacity
    /// ([`DamperForceBound`]).
    #[error(
        "DamperState of step {step}: field `force_n` is {value}; expected a magnitude of at most {bound_n:.1} N \
         (graph.damper_force_bound_multiple {multiple} x the damper's capacity {capacity_n:.1} N at a stroke velocity of {velocity_m_s:.3} m/s)"
    )]
    BeyondCapacity {
        /// Its step.
        step: u64,
        /// The force received [N].
        value: f64,
        /// The bound [N].
        bound_n: f64,
        /// The multiple of the capacity [-].
        multiple: f64,
        /// The damper's capacity at the stroke velocity [N].
        capacity_n: f64,
        /// The stroke velocity it was taken at [m/s].
        velocity_m_s: f64,
    },
}

/// A receiver's bound on the damper force: `multiple` times the damper's capacity at the
/// stroke velocity ([`dbw_physics::idealised::capacity_n`]). A force beyond it comes from
/// a broken sender or a diverging damper, not from the damper the graph runs.
#[derive(Debug, Clone)]
pub struct DamperForceBound {
    /// The damper whose capacity bounds the force.
    pub damper: dbw_physics::params::DamperParams,
    /// How many times its capacity a force may reach [-].
    pub multiple: f64,
}

impl DamperForceBound {
    /// `Ok` if the force of `d`, received while the stroke velocity is `v` [m/s], is within
    /// the bound.
    pub fn check(&self, d: &model::DamperOutput, v_m_s: f64) -> Result<(), WireError> {
        let capacity_n = dbw_physics::idealised::capacity_n(&self.damper, v_m_s);
        let bound_n = self.multiple * capacity_n;
        if d.force_n.abs() <= bound_n {
            Ok(())
        } else {
            Err(WireError::BeyondCapacity {
                step: d.step,
                value: d.force_n,
                bound_n,
                multiple: self.multiple,
                capacity_n,
                velocity_m_s: v_m_s,
            })
        }
    }
}

/// The largest magnitude a received field may have, by the unit of its name: the physical
/// bounds of the model's signals ([`dbw_physics::signals::PHYSICAL_BOUNDS`]), which the
/// in-process runner's divergence check applies too.
pub use dbw_physics::signals::PHYSICAL_BOUNDS as WIRE_BOUNDS;

/// `value` if finite and within the bound of `unit`.
fn checked(
    message: &'static str,
    step: u64,
    field: &'static str,
    unit: &'static str,
    value: f64,
) -> Result<f64, WireError> {
    let bound = dbw_physics::signals::physical_bound(unit);
    if value.is_finite() && value.abs() <= bound {
        Ok(value)
    } else {
        Err(WireError::BadValue {
            message,
            step,
            field,
            value,
            bound,
            unit,
        })
    }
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

/// Wire → model, with model time `step × h`; every number checked ([`WireError::BadValue`]).
pub fn road_from_wire(m: &msg::RoadProfile, h_s: f64) -> Result<model::RoadSample, WireError> {
    let c = |field, unit, v| checked("RoadProfile", m.step, field, unit, v);
    Ok(model::RoadSample {
        step: m.step,
        time_s: m.step as f64 * h_s,
        z0_m: c("z0_m", "m", m.z0_m)?,
        z0_rate_m_s: c("z0_rate_m_s", "m/s", m.z0_rate_m_s)?,
    })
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

/// Wire → model, with model time `step × h`; every number checked ([`WireError::BadValue`]).
pub fn state_from_wire(m: &msg::CarState, h_s: f64) -> Result<model::CarState, WireError> {
    // NaN where the sensor set does not measure the field (a production car's record:
    // dbw_physics::sensor_set); any other non-finite value is refused.
    let c = |field, unit, v: f64| {
        if v.is_nan() && dbw_physics::sensor_set::state_field_may_be_unmeasured(field) {
            Ok(v)
        } else {
            checked("CarState", m.step, field, unit, v)
        }
    };
    Ok(model::CarState {
        step: m.step,
        time_s: m.step as f64 * h_s,
        sprung_displacement_m: c("sprung_displacement_m", "m", m.sprung_displacement_m)?,
        sprung_velocity_m_s: c("sprung_velocity_m_s", "m/s", m.sprung_velocity_m_s)?,
        unsprung_displacement_m: c("unsprung_displacement_m", "m", m.unsprung_displacement_m)?,
        unsprung_velocity_m_s: c("unsprung_velocity_m_s", "m/s", m.unsprung_velocity_m_s)?,
        sprung_acceleration_m_s2: c(
            "sprung_acceleration_m_s2",
            "m/s^2",
            m.sprung_acceleration_m_s2,
        )?,
        unsprung_acceleration_m_s2: c(
            "unsprung_acceleration_m_s2",
            "m/s^2",
            m.unsprung_acceleration_m_s2,
        )?,
        suspension_deflection_m: c("suspension_deflection_m", "m", m.suspension_deflection_m)?,
        suspension_velocity_m_s: c("suspension_velocity_m_s", "m/s", m.suspension_velocity_m_s)?,
        tyre_deflection_m: c("tyre_deflection_m", "m", m.tyre_deflection_m)?,
    })
}

/// Model → wire.
pub fn stroke_to_wire(s: &model::DamperStroke, stamp: msg::Time) -> msg::DamperStroke {
    msg::DamperStroke {
        header: header(stamp),
        step: s.step,
        suspension_deflection_m: s.deflection_m,
        suspension_velocity_m_s: s.velocity_m_s,
        suspension_acceleration_m_s2: s.acceleration_m_s2,
    }
}

/// Wire → model, with model time `step × h`; every number checked ([`WireError::BadValue`]).
pub fn stroke_from_wire(m: &msg::DamperStroke, h_s: f64) -> Result<model::DamperStroke, WireError> {
    let c = |field, unit, v| checked("DamperStroke", m.step, field, unit, v);
    Ok(model::DamperStroke {
        step: m.step,
        time_s: m.step as f64 * h_s,
        deflection_m: c("suspension_deflection_m", "m", m.suspension_deflection_m)?,
        velocity_m_s: c("suspension_velocity_m_s", "m/s", m.suspension_velocity_m_s)?,
        acceleration_m_s2: c(
            "suspension_acceleration_m_s2",
            "m/s^2",
            m.suspension_acceleration_m_s2,
        )?,
    })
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
    let c = |field, unit, v| checked("DamperCommand", m.step, field, unit, v);
    // As the .msg has it: only the demand that `kind` names is used (the other is passed
    // on as it came), and desired_force_n is NaN when the law has none.
    let current_demand_a = match kind {
        model::CommandKind::Current => c("current_demand_a", "A", m.current_demand_a)?,
        _ => m.current_demand_a,
    };
    let pressure_demand_pa = match kind {
        model::CommandKind::Pressure => c("pressure_demand_pa", "Pa", m.pressure_demand_pa)?,
        _ => m.pressure_demand_pa,
    };
    let desired_force_n = if m.desired_force_n.is_nan() {
        m.desired_force_n
    } else {
        c("desired_force_n", "N", m.desired_force_n)?
    };
    Ok(model::DamperCommand {
        step: m.step,
        time_s: m.step as f64 * h_s,
        kind,
        current_demand_a,
        pressure_demand_pa,
        desired_force_n,
    })
}

/// Which command a damper record answered: the step of the car state the controller
/// computed it from, and that car state's stamp (`DamperState.command_step`,
/// `command_stamp`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CommandSource {
    /// The command's step.
    pub step: u64,
    /// The stamp of the car state it was computed from.
    pub stamp: msg::Time,
}

/// As [`damper_from_wire`], for a reader that applies the force (the plant): there the
/// force must be measured, and a NaN is refused like any non-finite value.
pub fn applied_damper_from_wire(
    m: &msg::DamperState,
    h_s: f64,
) -> Result<model::DamperOutput, WireError> {
    checked("DamperState", m.step, "force_n", "N", m.force_n)?;
    damper_from_wire(m, h_s)
}

/// Model → wire: the record `d`, stamped `stamp` (its stroke's), answering the command of
/// `command`.
pub fn damper_to_wire(
    d: &model::DamperOutput,
    stamp: msg::Time,
    command: CommandSource,
) -> msg::DamperState {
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
        command_step: command.step,
        command_stamp: command.stamp,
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
    // NaN where nothing measures the field (the Bouc-Wen z in a rig's or make-measured's
    // bag; the force and the spool in a production car's: dbw_physics::sensor_set).
    let c = |field, unit, v: f64| {
        if v.is_nan() && dbw_physics::sensor_set::damper_field_may_be_unmeasured(field) {
            Ok(v)
        } else {
            checked("DamperState", m.step, field, unit, v)
        }
    };
    Ok(model::DamperOutput {
        step: m.step,
        time_s: m.step as f64 * h_s,
        kind,
        force_n: c("force_n", "N", m.force_n)?,
        static_force_n: c("static_force_n", "N", m.static_force_n)?,
        hysteresis_z: c("hysteresis_z", "-", m.hysteresis_z)?,
        current_a: c("current_a", "A", m.current_a)?,
        spool_position_m: c("spool_position_m", "m", m.spool_position_m)?,
        actuator_pressure_pa: c("actuator_pressure_pa", "Pa", m.actuator_pressure_pa)?,
        supply_pressure_pa: c("supply_pressure_pa", "Pa", m.supply_pressure_pa)?,
        drive_power_w: c("drive_power_w", "W", m.drive_power_w)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_force_beyond_the_multiple_of_the_passive_capacity_is_refused_with_its_figures() {
        let mut damper =
            dbw_physics::runner::Scenario::load(&dbw_physics::params::default_param_files(), &[])
                .expect("the project's parameters")
                .damper;
        damper.damper_type = DamperKind::Passive;
        damper.passive.damping_n_s_per_m = 1000.0;
        let bound = DamperForceBound {
            damper,
            multiple: 4.0,
        };
        let force = |f: f64| model::DamperOutput {
            step: 7,
            time_s: 0.007,
            kind: DamperKind::Passive,
            force_n: f,
            static_force_n: f,
            hysteresis_z: f64::NAN,
            current_a: 0.0,
            spool_position_m: 0.0,
            actuator_pressure_pa: 0.0,
            supply_pressure_pa: 0.0,
            drive_power_w: 0.0,
        };
        // Capacity at 0.5 m/s is taken at the 1 m/s floor: 1000 N, so the bound is 4 kN;
        // at 2 m/s it is 2000 N and 8 kN.
        assert!(bound.check(&force(-4000.0), 0.5).is_ok());
        let e = bound.check(&force(-4000.5), 0.5).unwrap_err();
        assert_eq!(
            e,
            WireError::BeyondCapacity {
                step: 7,
                value: -4000.5,
                bound_n: 4000.0,
                multiple: 4.0,
                capacity_n: 1000.0,
                velocity_m_s: 0.5
            }
        );
        assert!(e.to_string().contains("field `force_n` is -4000.5;"), "{e}");
        assert!(bound.check(&force(7999.0), -2.0).is_ok());
        assert!(bound.check(&force(8001.0), -2.0).is_err());
    }

    proptest! {
        // Over the values the wire accepts (every field's bound is at least 10 in its unit);
        // the next property covers the ones beyond.
        #[test]
        fn model_values_survive_the_wire(step in 0u64..1_000_000, a in -3.0f64..3.0, b in -3.0f64..3.0, kind in 0u8..3) {
            let h = 0.001;
            let stamp = msg::Time::from_seconds(step as f64 * h);
            let road = model::RoadSample { step, time_s: step as f64 * h, z0_m: a, z0_rate_m_s: b };
            prop_assert_eq!(road_from_wire(&road_to_wire(&road, stamp), h).expect("valid"), road);
            let state = model::CarState { step, time_s: step as f64 * h, sprung_displacement_m: a, tyre_deflection_m: b, sprung_acceleration_m_s2: a * b, ..Default::default() };
            prop_assert_eq!(state_from_wire(&state_to_wire(&state, stamp), h).expect("valid"), state);
            let stroke = model::DamperStroke { step, time_s: step as f64 * h, deflection_m: a, velocity_m_s: b, acceleration_m_s2: a * b };
            prop_assert_eq!(stroke_from_wire(&stroke_to_wire(&stroke, stamp), h).expect("valid"), stroke);
            let kinds = [model::CommandKind::None, model::CommandKind::Current, model::CommandKind::Pressure];
            let cmd = model::DamperCommand { step, time_s: step as f64 * h, kind: kinds[kind as usize], current_demand_a: a, pressure_demand_pa: b, desired_force_n: a - b };
            prop_assert_eq!(command_from_wire(&command_to_wire(&cmd, stamp), h).expect("valid"), cmd);
            let dk = [DamperKind::Passive, DamperKind::Mrd, DamperKind::Fd];
            let d = model::DamperOutput { step, time_s: step as f64 * h, kind: dk[kind as usize], force_n: a, static_force_n: b, hysteresis_z: 0.5, current_a: 1.0, spool_position_m: 1e-5, actuator_pressure_pa: 1e6, supply_pressure_pa: 3e6, drive_power_w: 24.0 };
            let source = CommandSource { step: step / 2, stamp };
            let wire = damper_to_wire(&d, stamp, source);
            prop_assert_eq!((wire.command_step, wire.command_stamp), (step / 2, stamp));
            prop_assert_eq!(damper_from_wire(&wire, h).expect("valid"), d);
        }
    }

    proptest! {
        #[test]
        fn a_force_beyond_the_bound_is_refused_and_within_it_accepted(f in -2e6f64..2e6) {
            let m = msg::DamperState { kind: msg::DamperState::KIND_MRD, force_n: f, ..Default::default() };
            prop_assert_eq!(damper_from_wire(&m, 0.001).is_ok(), f.abs() <= 1e6);
        }
    }

    /// Regression: a DamperState with force NaN made the plant integrate NaN for 2000 steps,
    /// and one of 1e12 N gave exit 0 with a comfort index of 5.8e7 m/s². The plant reads
    /// the force with [`applied_damper_from_wire`]; since the production sensor set (a NaN
    /// force is an unmeasured one in a bag), only an infinite or unphysical force is refused
    /// by every reader, and a NaN one by the plant's.
    #[test]
    fn nan_infinite_and_unphysical_values_are_refused_naming_step_field_and_value() {
        for bad in [f64::NAN, f64::INFINITY, 1e12] {
            let m = msg::DamperState {
                step: 4000,
                kind: msg::DamperState::KIND_MRD,
                force_n: bad,
                ..Default::default()
            };
            assert_eq!(damper_from_wire(&m, 0.001).is_ok(), bad.is_nan());
            let err = applied_damper_from_wire(&m, 0.001).expect_err("refused");
            let text = err.to_string();
            assert!(
                text.contains("step 4000")
                    && text.contains("`force_n`")
                    && text.contains(&format!("{bad}")),
                "{text}"
            );
        }
        // A NaN in a field every sensor set measures is refused (an unmeasured field's NaN:
        // nan_is_allowed_only_where_a_sensor_set_leaves_the_field_unmeasured).
        let m = msg::CarState {
            step: 7,
            suspension_deflection_m: f64::NAN,
            ..Default::default()
        };
        assert!(matches!(
            state_from_wire(&m, 0.001),
            Err(WireError::BadValue {
                field: "suspension_deflection_m",
                step: 7,
                ..
            })
        ));
        let m = msg::RoadProfile {
            step: 3,
            z0_rate_m_s: -1e9,
            ..Default::default()
        };
        assert!(road_from_wire(&m, 0.001).is_err());
        let m = msg::DamperCommand {
            kind: msg::DamperCommand::KIND_CURRENT,
            current_demand_a: f64::NEG_INFINITY,
            ..Default::default()
        };
        assert!(command_from_wire(&m, 0.001).is_err());
        // The demand `kind` does not name is not used, and a NaN desired force means "none"
        // (DamperCommand.msg); an infinite one is refused.
        let m = msg::DamperCommand {
            kind: msg::DamperCommand::KIND_CURRENT,
            current_demand_a: 1.0,
            pressure_demand_pa: f64::NAN,
            desired_force_n: f64::NAN,
            ..Default::default()
        };
        assert!(command_from_wire(&m, 0.001).is_ok());
        let m = msg::DamperCommand {
            desired_force_n: f64::INFINITY,
            ..m
        };
        assert!(command_from_wire(&m, 0.001).is_err());
        // Regression: a measured bag blanks the unmeasurable Bouc-Wen z with NaN
        // (DamperState.msg); an infinite one is still refused.
        let m = msg::DamperState {
            kind: msg::DamperState::KIND_MRD,
            hysteresis_z: f64::NAN,
            ..Default::default()
        };
        assert!(damper_from_wire(&m, 0.001).is_ok());
        let m = msg::DamperState {
            hysteresis_z: f64::INFINITY,
            ..m
        };
        assert!(damper_from_wire(&m, 0.001).is_err());
        // At the bound itself a value passes.
        let m = msg::DamperState {
            kind: msg::DamperState::KIND_FD,
            force_n: -1e6,
            ..Default::default()
        };
        assert!(damper_from_wire(&m, 0.001).is_ok());
    }

    /// The production sensor set's contract: NaN in an unmeasured field is no error, in a
    /// measured one it is, and an infinity always is; the plant refuses a NaN force.
    #[test]
    fn nan_is_allowed_only_where_a_sensor_set_leaves_the_field_unmeasured() {
        for f in dbw_physics::sensor_set::PRODUCTION_UNMEASURED_STATE {
            let mut m = msg::CarState::default();
            match f {
                "sprung_displacement_m" => m.sprung_displacement_m = f64::NAN,
                "sprung_velocity_m_s" => m.sprung_velocity_m_s = f64::NAN,
                "unsprung_displacement_m" => m.unsprung_displacement_m = f64::NAN,
                "unsprung_velocity_m_s" => m.unsprung_velocity_m_s = f64::NAN,
                "tyre_deflection_m" => m.tyre_deflection_m = f64::NAN,
                "suspension_velocity_m_s" => m.suspension_velocity_m_s = f64::NAN,
                other => panic!("a field the test does not know: {other}"),
            }
            assert!(state_from_wire(&m, 0.001).is_ok(), "{f}");
        }
        let m = msg::CarState {
            sprung_acceleration_m_s2: f64::NAN,
            ..Default::default()
        };
        assert!(state_from_wire(&m, 0.001).is_err());
        let m = msg::CarState {
            sprung_velocity_m_s: f64::INFINITY,
            ..Default::default()
        };
        assert!(state_from_wire(&m, 0.001).is_err());
        let m = msg::DamperState {
            kind: msg::DamperState::KIND_MRD,
            force_n: f64::NAN,
            spool_position_m: f64::NAN,
            ..Default::default()
        };
        assert!(damper_from_wire(&m, 0.001).is_ok());
        let err = applied_damper_from_wire(&m, 0.001).expect_err("the plant needs the force");
        assert!(err.to_string().contains("`force_n`"), "{err}");
        let m = msg::DamperState {
            current_a: f64::NAN,
            ..m
        };
        assert!(damper_from_wire(&m, 0.001).is_err());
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
