//! The graph's topics and their types, for the nodes that handle any of them (the recorder
//! and the player).

use dbw_msgs::{self as msg, RosMessage, Time};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// A message type of the graph: its step (the exchange step it belongs to) and its stamp.
pub trait GraphMessage: RosMessage + Serialize + DeserializeOwned + Clone + Send + 'static {
    /// The exchange step, for the data topics; None for `/clock`.
    fn step(&self) -> Option<u64>;
    /// The header stamp (the clock for `/clock`).
    fn stamp(&self) -> Time;
}

macro_rules! data_message {
    ($t:ty) => {
        impl GraphMessage for $t {
            fn step(&self) -> Option<u64> {
                Some(self.step)
            }
            fn stamp(&self) -> Time {
                self.header.stamp
            }
        }
    };
}

data_message!(msg::RoadProfile);
data_message!(msg::CarState);
data_message!(msg::DamperCommand);
data_message!(msg::DamperState);

impl GraphMessage for msg::Clock {
    fn step(&self) -> Option<u64> {
        None
    }
    fn stamp(&self) -> Time {
        self.clock
    }
}

/// The graph's topics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum GraphTopic {
    /// `road_profile`.
    Road,
    /// `car_state`.
    State,
    /// `damper_command`.
    Command,
    /// `damper_state`.
    Damper,
    /// `/clock`.
    Clock,
}

impl GraphTopic {
    /// Every topic, in the order a bag lists them.
    pub const ALL: [GraphTopic; 5] = [
        GraphTopic::Road,
        GraphTopic::State,
        GraphTopic::Command,
        GraphTopic::Damper,
        GraphTopic::Clock,
    ];

    /// The name as the nodes use it (relative names resolve in the namespace).
    pub fn name(self) -> &'static str {
        match self {
            GraphTopic::Road => "road_profile",
            GraphTopic::State => "car_state",
            GraphTopic::Command => "damper_command",
            GraphTopic::Damper => "damper_state",
            GraphTopic::Clock => "/clock",
        }
    }

    /// The topic for a name, with or without a leading slash.
    pub fn parse(name: &str) -> Option<GraphTopic> {
        let bare = name.trim_start_matches('/');
        GraphTopic::ALL
            .into_iter()
            .find(|t| t.name().trim_start_matches('/') == bare)
    }

    /// The ROS type name.
    pub fn type_name(self) -> String {
        match self {
            GraphTopic::Road => msg::RoadProfile::type_name(),
            GraphTopic::State => msg::CarState::type_name(),
            GraphTopic::Command => msg::DamperCommand::type_name(),
            GraphTopic::Damper => msg::DamperState::type_name(),
            GraphTopic::Clock => msg::Clock::type_name(),
        }
    }

    /// The full `ros2msg` definition.
    pub fn schema_text(self) -> String {
        match self {
            GraphTopic::Road => msg::RoadProfile::schema_text(),
            GraphTopic::State => msg::CarState::schema_text(),
            GraphTopic::Command => msg::DamperCommand::schema_text(),
            GraphTopic::Damper => msg::DamperState::schema_text(),
            GraphTopic::Clock => msg::Clock::schema_text(),
        }
    }
}
