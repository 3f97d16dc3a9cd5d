//! The graph's topics and their types (defined with the wire types in dbw-msgs).

pub use dbw_msgs::topics::{GraphMessage, GraphTopic};
