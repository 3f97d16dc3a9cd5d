//! The sensor sets a car's record can come from, as a contract: which fields of the graph's
//! messages each leaves unmeasured (NaN on the wire, never an error there) and whether it
//! records the road. One definition, used by the wire checks, `make-measured --sensors`
//! and the diagnosis's reading of a bag.

use crate::signals::{CarState, DamperOutput};

/// A set of sensors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorSet {
    /// Everything the graph publishes: a simulator's record, or a laboratory car's with a
    /// road profiler and a load cell.
    Full,
    /// What a production car with a semi-active suspension has: body and wheel
    /// accelerometers, a deflection sensor, the coil current (or the actuator pressure) and
    /// the drive power its driver measures, and the controller's command. No road, no damper
    /// force, no absolute displacement or velocity.
    Production,
}

/// The `car_state` fields a production car does not measure.
pub const PRODUCTION_UNMEASURED_STATE: [&str; 6] = [
    "sprung_displacement_m",
    "sprung_velocity_m_s",
    "unsprung_displacement_m",
    "unsprung_velocity_m_s",
    "tyre_deflection_m",
    "suspension_velocity_m_s",
];

/// The `damper_state` fields a production car does not measure.
pub const PRODUCTION_UNMEASURED_DAMPER: [&str; 3] = ["force_n", "hysteresis_z", "spool_position_m"];

impl SensorSet {
    /// Every set, for messages and parsing.
    pub const ALL: [SensorSet; 2] = [SensorSet::Full, SensorSet::Production];

    /// Its name (`full`, `production`).
    pub fn as_str(self) -> &'static str {
        match self {
            SensorSet::Full => "full",
            SensorSet::Production => "production",
        }
    }

    /// The set named `name`.
    pub fn parse(name: &str) -> Option<SensorSet> {
        SensorSet::ALL.into_iter().find(|s| s.as_str() == name)
    }

    /// Whether it records `/road_profile`.
    pub fn records_road(self) -> bool {
        matches!(self, SensorSet::Full)
    }

    /// The car state as these sensors give it: NaN in every field they do not measure.
    pub fn blank_state(self, s: &mut CarState) {
        if self == SensorSet::Production {
            s.sprung_displacement_m = f64::NAN;
            s.sprung_velocity_m_s = f64::NAN;
            s.unsprung_displacement_m = f64::NAN;
            s.unsprung_velocity_m_s = f64::NAN;
            s.tyre_deflection_m = f64::NAN;
            s.suspension_velocity_m_s = f64::NAN;
        }
    }

    /// The damper's record as these sensors give it: NaN in every field they do not
    /// measure.
    pub fn blank_damper(self, d: &mut DamperOutput) {
        if self == SensorSet::Production {
            d.force_n = f64::NAN;
            d.hysteresis_z = f64::NAN;
            d.spool_position_m = f64::NAN;
        }
    }
}

/// Whether a `car_state` field may be NaN on the wire: some sensor set leaves it unmeasured.
pub fn state_field_may_be_unmeasured(field: &str) -> bool {
    PRODUCTION_UNMEASURED_STATE.contains(&field)
}

/// Whether a `damper_state` field may be NaN on the wire.
pub fn damper_field_may_be_unmeasured(field: &str) -> bool {
    PRODUCTION_UNMEASURED_DAMPER.contains(&field)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn production_blanks_exactly_the_contracts_fields() {
        let mut s = CarState {
            sprung_displacement_m: 0.01,
            sprung_velocity_m_s: 0.1,
            unsprung_displacement_m: 0.02,
            unsprung_velocity_m_s: 0.2,
            sprung_acceleration_m_s2: 1.0,
            unsprung_acceleration_m_s2: 2.0,
            suspension_deflection_m: -0.01,
            suspension_velocity_m_s: -0.1,
            tyre_deflection_m: -0.003,
            ..Default::default()
        };
        let full = s;
        SensorSet::Full.blank_state(&mut s);
        assert_eq!(s, full);
        SensorSet::Production.blank_state(&mut s);
        assert!(s.sprung_displacement_m.is_nan() && s.sprung_velocity_m_s.is_nan());
        assert!(s.unsprung_displacement_m.is_nan() && s.unsprung_velocity_m_s.is_nan());
        assert!(s.tyre_deflection_m.is_nan() && s.suspension_velocity_m_s.is_nan());
        // What a production car measures stays.
        assert_eq!(s.sprung_acceleration_m_s2, 1.0);
        assert_eq!(s.unsprung_acceleration_m_s2, 2.0);
        assert_eq!(s.suspension_deflection_m, -0.01);
        for f in PRODUCTION_UNMEASURED_STATE {
            assert!(state_field_may_be_unmeasured(f));
        }
        assert!(!state_field_may_be_unmeasured("sprung_acceleration_m_s2"));
        assert!(!damper_field_may_be_unmeasured("current_a"));
        assert_eq!(SensorSet::parse("production"), Some(SensorSet::Production));
        assert_eq!(SensorSet::parse("lab"), None);
        assert!(!SensorSet::Production.records_road() && SensorSet::Full.records_road());
    }
}
