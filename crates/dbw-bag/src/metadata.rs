//! rosbag2's `metadata.yaml` (format version 9) and the QoS text of a topic.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// The rosbag2 metadata format version written.
pub const VERSION: u32 = 9;

/// The whole file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetadataFile {
    /// The bag's information.
    pub rosbag2_bagfile_information: BagInfo,
}

/// rosbag2 bag information.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BagInfo {
    /// Format version.
    pub version: u32,
    /// `mcap`.
    pub storage_identifier: String,
    /// Storage files, relative to the bag directory.
    pub relative_file_paths: Vec<String>,
    /// Time from the first message to the last.
    pub duration: Nanoseconds,
    /// Time of the first message.
    pub starting_time: NanosecondsSinceEpoch,
    /// Messages in the bag.
    pub message_count: u64,
    /// Topics.
    pub topics_with_message_count: Vec<TopicWithCount>,
    /// `""`: not compressed at file or message level (MCAP chunks may be).
    #[serde(default)]
    pub compression_format: String,
    /// `""`.
    #[serde(default)]
    pub compression_mode: String,
    /// Per-file information.
    #[serde(default)]
    pub files: Vec<FileInfo>,
    /// Free-form key-value pairs (the run's parameters).
    #[serde(default)]
    pub custom_data: Option<BTreeMap<String, String>>,
    /// The ROS distribution.
    #[serde(default)]
    pub ros_distro: Option<String>,
}

/// `{nanoseconds: N}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Nanoseconds {
    /// Nanoseconds.
    pub nanoseconds: u64,
}

/// `{nanoseconds_since_epoch: N}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct NanosecondsSinceEpoch {
    /// Nanoseconds since the epoch.
    pub nanoseconds_since_epoch: u64,
}

/// One topic and its count.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicWithCount {
    /// The topic.
    pub topic_metadata: TopicMetadata,
    /// Messages on it.
    pub message_count: u64,
}

/// A topic's metadata.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicMetadata {
    /// Name, e.g. `/car_state`.
    pub name: String,
    /// Type, e.g. `suspension_msgs/msg/CarState`.
    #[serde(rename = "type")]
    pub type_name: String,
    /// `cdr`.
    pub serialization_format: String,
    /// The publishers' QoS.
    #[serde(default)]
    pub offered_qos_profiles: Vec<QosProfile>,
    /// RIHS01 type hash (empty: not computed).
    #[serde(default)]
    pub type_description_hash: String,
}

/// One storage file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileInfo {
    /// Relative path.
    pub path: String,
    /// First message time.
    pub starting_time: NanosecondsSinceEpoch,
    /// Its span.
    pub duration: Nanoseconds,
    /// Messages in it.
    pub message_count: u64,
}

/// A QoS profile in rosbag2's version-9 form.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QosProfile {
    /// `keep_last` or `keep_all`.
    pub history: String,
    /// History depth.
    pub depth: u32,
    /// `reliable` or `best_effort`.
    pub reliability: String,
    /// `volatile` or `transient_local`.
    pub durability: String,
    /// Deadline.
    pub deadline: SecNsec,
    /// Lifespan.
    pub lifespan: SecNsec,
    /// `automatic`.
    pub liveliness: String,
    /// Lease.
    pub liveliness_lease_duration: SecNsec,
    /// false.
    pub avoid_ros_namespace_conventions: bool,
}

/// A ROS duration as rosbag2 writes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SecNsec {
    /// Seconds.
    pub sec: i64,
    /// Nanoseconds.
    pub nsec: u32,
}

/// rosbag2's "infinite" duration.
pub const INFINITE: SecNsec = SecNsec {
    sec: 9_223_372_036,
    nsec: 854_775_807,
};

impl QosProfile {
    /// Reliable, volatile, keep last `depth`: the graph's data topics.
    pub fn reliable(depth: u32) -> QosProfile {
        QosProfile {
            history: "keep_last".into(),
            depth,
            reliability: "reliable".into(),
            durability: "volatile".into(),
            deadline: INFINITE,
            lifespan: INFINITE,
            liveliness: "automatic".into(),
            liveliness_lease_duration: INFINITE,
            avoid_ros_namespace_conventions: false,
        }
    }
}

impl QosProfile {
    /// Best effort, volatile, keep last `depth`: ROS's clock QoS.
    pub fn best_effort(depth: u32) -> QosProfile {
        QosProfile {
            reliability: "best_effort".into(),
            ..QosProfile::reliable(depth)
        }
    }
}

/// A list of profiles as the YAML text rosbag2 keeps in the MCAP channel metadata.
pub fn qos_yaml(profiles: &[QosProfile]) -> String {
    serde_norway::to_string(profiles)
        .unwrap_or_default()
        .trim_end()
        .to_string()
}
