//! The wire types of the damp-by-wire graph: the messages of the ROS 2 interface package
//! `suspension_msgs` (`msgs/`), generated from its .msg files at build time, and the few
//! standard types they use (`std_msgs/Header`, `builtin_interfaces/Time`,
//! `rosgraph_msgs/Clock`).
//!
//! Field order is the .msg order, which is the CDR wire order, so these types serialise
//! with serde into the bytes rclpy sends. The model types of `dbw-physics` are separate;
//! the node adapters convert between the two.
#![warn(missing_docs)]

use serde::{Deserialize, Serialize};

pub mod convert;
pub mod topics;

/// A ROS 2 message type: its name and definition (the .msg text).
pub trait RosMessage {
    /// Package, e.g. `suspension_msgs`.
    const PACKAGE: &'static str;
    /// Type name, e.g. `CarState`.
    const NAME: &'static str;
    /// The .msg text.
    const DEFINITION: &'static str;
    /// The field names in wire order.
    const FIELDS: &'static [&'static str];

    /// `package/msg/Name`, the ROS 2 type name.
    fn type_name() -> String {
        format!("{}/msg/{}", Self::PACKAGE, Self::NAME)
    }

    /// The full definition in the `ros2msg` schema format of rosbag2 and MCAP: the type's
    /// own text, then every nested type's, each after a separator line and `MSG: pkg/Name`.
    fn schema_text() -> String {
        let mut out = Self::DEFINITION.trim_end().to_string();
        let mut nested: Vec<(&str, &str)> = Vec::new();
        collect_nested(Self::DEFINITION, &mut nested);
        for (name, text) in nested {
            out.push('\n');
            out.push_str(SCHEMA_SEPARATOR);
            out.push_str(&format!("\nMSG: {name}\n{}", text.trim_end()));
        }
        out.push('\n');
        out
    }
}

/// The separator between definitions in a `ros2msg` schema.
pub const SCHEMA_SEPARATOR: &str =
    "================================================================================";

fn collect_nested(definition: &str, out: &mut Vec<(&'static str, &'static str)>) {
    for line in definition.lines() {
        let code = line.split('#').next().unwrap_or("").trim();
        let Some(ty) = code.split_whitespace().next() else {
            continue;
        };
        let ty = ty.trim_end_matches("[]");
        let found = match ty {
            "std_msgs/Header" | "Header" => Some(("std_msgs/Header", HEADER_DEFINITION)),
            "builtin_interfaces/Time" => Some(("builtin_interfaces/Time", TIME_DEFINITION)),
            _ => None,
        };
        if let Some((name, text)) = found
            && !out.iter().any(|(n, _)| *n == name)
        {
            out.push((name, text));
            collect_nested(text, out);
        }
    }
}

/// `builtin_interfaces/Time` as rosidl defines it.
pub const TIME_DEFINITION: &str = "int32 sec\nuint32 nanosec\n";

/// `std_msgs/Header` as rosidl defines it.
pub const HEADER_DEFINITION: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";

/// `rosgraph_msgs/Clock` as rosidl defines it.
pub const CLOCK_DEFINITION: &str = "builtin_interfaces/Time clock\n";

/// `builtin_interfaces/Time`: seconds and nanoseconds since the epoch of its clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, 0 ..= 999 999 999.
    pub nanosec: u32,
}

impl Time {
    /// The time `seconds` after the epoch, rounded to the nanosecond.
    pub fn from_seconds(seconds: f64) -> Time {
        let total = (seconds * 1e9).round() as i64;
        Time {
            sec: total.div_euclid(1_000_000_000) as i32,
            nanosec: total.rem_euclid(1_000_000_000) as u32,
        }
    }

    /// The time `nanos` nanoseconds after the epoch.
    pub fn from_nanos(nanos: i64) -> Time {
        Time {
            sec: nanos.div_euclid(1_000_000_000) as i32,
            nanosec: nanos.rem_euclid(1_000_000_000) as u32,
        }
    }

    /// Nanoseconds since the epoch.
    pub fn as_nanos(&self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }

    /// Seconds since the epoch.
    pub fn as_seconds(&self) -> f64 {
        self.as_nanos() as f64 * 1e-9
    }
}

impl RosMessage for Time {
    const PACKAGE: &'static str = "builtin_interfaces";
    const NAME: &'static str = "Time";
    const DEFINITION: &'static str = TIME_DEFINITION;
    const FIELDS: &'static [&'static str] = &["sec", "nanosec"];
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Header {
    /// When the data was taken (sim time in lockstep mode).
    pub stamp: Time,
    /// Coordinate frame (unused here: empty).
    pub frame_id: String,
}

impl RosMessage for Header {
    const PACKAGE: &'static str = "std_msgs";
    const NAME: &'static str = "Header";
    const DEFINITION: &'static str = HEADER_DEFINITION;
    const FIELDS: &'static [&'static str] = &["stamp", "frame_id"];
}

/// `rosgraph_msgs/Clock`, the sim-time clock on `/clock`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Clock {
    /// The current sim time.
    pub clock: Time,
}

impl RosMessage for Clock {
    const PACKAGE: &'static str = "rosgraph_msgs";
    const NAME: &'static str = "Clock";
    const DEFINITION: &'static str = CLOCK_DEFINITION;
    const FIELDS: &'static [&'static str] = &["clock"];
}

include!(concat!(env!("OUT_DIR"), "/generated.rs"));

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_round_trips_seconds() {
        let t = Time::from_seconds(12.345_678_901);
        assert_eq!(t.sec, 12);
        assert_eq!(t.nanosec, 345_678_901);
        assert!((t.as_seconds() - 12.345_678_901).abs() < 1e-9);
        assert_eq!(Time::from_seconds(0.001 * 7.0).nanosec, 7_000_000);
    }

    #[test]
    fn schema_text_carries_the_nested_definitions() {
        let s = CarState::schema_text();
        assert!(s.starts_with("# Quarter-car state"));
        assert!(
            s.contains("\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id")
        );
        assert!(s.contains("\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec"));
        assert_eq!(s.matches(SCHEMA_SEPARATOR).count(), 2);
        assert_eq!(CarState::type_name(), "suspension_msgs/msg/CarState");
    }

    #[test]
    fn constants_come_from_the_msg_files() {
        assert_eq!(DamperCommand::KIND_PRESSURE, 2);
        assert_eq!(DamperState::KIND_FD, 2);
    }
}
