//! Reading a bag.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use crate::BagError;
use crate::metadata::MetadataFile;

/// One message of a bag.
#[derive(Debug, Clone, PartialEq)]
pub struct BagMessage {
    /// Topic.
    pub topic: String,
    /// Type, `pkg/msg/Name`.
    pub type_name: String,
    /// Log time [ns].
    pub log_time_ns: u64,
    /// Publish time [ns].
    pub publish_time_ns: u64,
    /// CDR with its header.
    pub data: Vec<u8>,
}

/// An open bag: its metadata and its messages in file order.
#[derive(Debug, Clone)]
pub struct Bag {
    /// The directory.
    pub dir: PathBuf,
    /// `metadata.yaml`.
    pub metadata: MetadataFile,
    /// The messages.
    pub messages: Vec<BagMessage>,
}

impl Bag {
    /// Opens the bag directory `dir` (or a bag's `metadata.yaml`).
    pub fn open(dir: &Path) -> Result<Bag, BagError> {
        let dir = if dir.file_name().is_some_and(|n| n == "metadata.yaml") {
            dir.parent().map(Path::to_path_buf).unwrap_or_default()
        } else {
            dir.to_path_buf()
        };
        crate::check_bag_folder(&dir)?;
        let meta_path = dir.join("metadata.yaml");
        let text = std::fs::read_to_string(&meta_path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                BagError::Metadata {
                    path: meta_path.clone(),
                    message: "no metadata.yaml: the recording did not finish (after a crash, `damp-by-wire bag-recover` rebuilds it)".into(),
                }
            } else {
                BagError::Io {
                    path: meta_path.clone(),
                    source: e,
                }
            }
        })?;
        let metadata: MetadataFile =
            serde_norway::from_str(&text).map_err(|e| BagError::Metadata {
                path: meta_path.clone(),
                message: e.to_string(),
            })?;
        let mut messages = Vec::new();
        for rel in &metadata.rosbag2_bagfile_information.relative_file_paths {
            messages.extend(read_mcap(&dir.join(rel))?);
        }
        Ok(Bag {
            dir,
            metadata,
            messages,
        })
    }

    /// Opens a lone MCAP file (a bag without its `metadata.yaml`, or one written by a
    /// tool that makes no rosbag2 directory): its metadata are made from its messages, with
    /// no `custom_data`.
    pub fn open_mcap(file: &Path) -> Result<Bag, BagError> {
        let messages = read_mcap(file)?;
        let mut counts: std::collections::BTreeMap<(String, String), u64> = Default::default();
        for m in &messages {
            *counts
                .entry((m.topic.clone(), m.type_name.clone()))
                .or_default() += 1;
        }
        let first = messages.iter().map(|m| m.log_time_ns).min().unwrap_or(0);
        let last = messages.iter().map(|m| m.log_time_ns).max().unwrap_or(0);
        let topics = counts
            .into_iter()
            .map(|((name, type_name), n)| crate::metadata::TopicWithCount {
                topic_metadata: crate::metadata::TopicMetadata {
                    name,
                    type_name,
                    serialization_format: "cdr".into(),
                    offered_qos_profiles: Vec::new(),
                    type_description_hash: String::new(),
                },
                message_count: n,
            })
            .collect();
        let metadata = MetadataFile {
            rosbag2_bagfile_information: crate::metadata::BagInfo {
                version: crate::metadata::VERSION,
                storage_identifier: "mcap".into(),
                relative_file_paths: vec![
                    file.file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                ],
                duration: crate::metadata::Nanoseconds {
                    nanoseconds: last - first,
                },
                starting_time: crate::metadata::NanosecondsSinceEpoch {
                    nanoseconds_since_epoch: first,
                },
                message_count: messages.len() as u64,
                topics_with_message_count: topics,
                compression_format: String::new(),
                compression_mode: String::new(),
                files: Vec::new(),
                custom_data: None,
                ros_distro: None,
            },
        };
        Ok(Bag {
            dir: file.parent().map(Path::to_path_buf).unwrap_or_default(),
            metadata,
            messages,
        })
    }

    /// The messages of `topic`, decoded as `T`.
    pub fn decode<T: DeserializeOwned>(&self, topic: &str) -> Result<Vec<T>, BagError> {
        self.messages
            .iter()
            .filter(|m| m.topic == topic)
            .enumerate()
            .map(|(i, m)| {
                crate::cdr::decode(&m.data).map_err(|e| BagError::Decode {
                    topic: topic.to_string(),
                    index: i,
                    type_name: m.type_name.clone(),
                    message: e.to_string(),
                })
            })
            .collect()
    }

    /// The run parameters the recorder kept in `custom_data`.
    pub fn custom(&self, key: &str) -> Option<&str> {
        self.metadata
            .rosbag2_bagfile_information
            .custom_data
            .as_ref()
            .and_then(|c| c.get(key))
            .map(String::as_str)
    }
}

/// Every message of the MCAP file `path`, in file order.
fn read_mcap(path: &Path) -> Result<Vec<BagMessage>, BagError> {
    let bytes = std::fs::read(path).map_err(|e| BagError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| BagError::Mcap {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let mut messages = Vec::new();
    for m in stream {
        let m = m.map_err(|e| BagError::Mcap {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        messages.push(BagMessage {
            topic: m.channel.topic.clone(),
            type_name: m
                .channel
                .schema
                .as_ref()
                .map(|s| s.name.clone())
                .unwrap_or_default(),
            log_time_ns: m.log_time,
            publish_time_ns: m.publish_time,
            data: m.data.into_owned(),
        });
    }
    Ok(messages)
}
