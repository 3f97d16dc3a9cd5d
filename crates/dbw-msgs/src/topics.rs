//! The graph's topics and their types, for whatever handles any of them: the recorder and
//! the player nodes, and the bags written or read without a graph.

use crate::{self as msg, RosMessage, Time};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// Samples a data topic's writer and readers keep: ten seconds of sim at 1 kHz.
///
/// RustDDS bounds a topic's cache at 64 samples unless the history depth says more (its
/// KEEP_ALL does not lift that bound), and evicts the oldest unread samples beyond it; a
/// deep KEEP_LAST is what keeps a reader that lags behind its writer from losing data.
pub const DATA_DEPTH: usize = 10_000;

/// How many `/clock` samples a publisher keeps until its DDS thread has sent them.
///
/// RustDDS's best-effort writer evicts on insert down to its history depth, sent or not:
/// with depth 1, a sample written while the previous one still waits for the DDS thread
/// (a plant stepping fast on two busy cores) replaces it, and that tick never reaches any
/// reader. History is not a request/offered policy, so readers with ROS's keep-last-1
/// clock QoS still match. (Ticks can still be lost at a reader that does not drain its
/// socket in time: best effort repairs nothing.)
pub const CLOCK_WRITER_DEPTH: u32 = 100;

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
data_message!(msg::DamperStroke);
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
    /// `damper_stroke`: the plant's channel to the damper (not a sensor's).
    Stroke,
    /// `damper_command`.
    Command,
    /// `damper_state`.
    Damper,
    /// `/clock`.
    Clock,
}

impl GraphTopic {
    /// Every topic, in the order a bag lists them.
    pub const ALL: [GraphTopic; 6] = [
        GraphTopic::Road,
        GraphTopic::State,
        GraphTopic::Stroke,
        GraphTopic::Command,
        GraphTopic::Damper,
        GraphTopic::Clock,
    ];

    /// The name as the nodes use it (relative names resolve in the namespace).
    pub fn name(self) -> &'static str {
        match self {
            GraphTopic::Road => "road_profile",
            GraphTopic::State => "car_state",
            GraphTopic::Stroke => "damper_stroke",
            GraphTopic::Command => "damper_command",
            GraphTopic::Damper => "damper_state",
            GraphTopic::Clock => "/clock",
        }
    }

    /// Whether a sensor or a logger of the car gives it: every topic but the plant's
    /// stroke channel to the damper, which is the model's own (a measured run holds
    /// none, and a diagnosis never reads it).
    pub fn is_measured(self) -> bool {
        self != GraphTopic::Stroke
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
            GraphTopic::Stroke => msg::DamperStroke::type_name(),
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
            GraphTopic::Stroke => msg::DamperStroke::schema_text(),
            GraphTopic::Command => msg::DamperCommand::schema_text(),
            GraphTopic::Damper => msg::DamperState::schema_text(),
            GraphTopic::Clock => msg::Clock::schema_text(),
        }
    }
}
