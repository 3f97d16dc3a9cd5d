//! The graph's topics and their types (defined with the wire types in dbw-msgs).

pub use dbw_msgs::topics::{GraphMessage, GraphTopic};

/// Contexts of a refused message (dbw_msgs::convert::WireError names its step, field and
/// value): the topic it came on, relative to the node's namespace.
pub const ON_ROAD: &str = "refused a message on road_profile";
/// See [`ON_ROAD`].
pub const ON_CAR_STATE: &str = "refused a message on car_state";
/// See [`ON_ROAD`].
pub const ON_COMMAND: &str = "refused a message on damper_command";
/// See [`ON_ROAD`].
pub const ON_DAMPER_STATE: &str = "refused a message on damper_state";
