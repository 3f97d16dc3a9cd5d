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
            let path = dir.join(rel);
            let bytes = std::fs::read(&path).map_err(|e| BagError::Io {
                path: path.clone(),
                source: e,
            })?;
            let stream = mcap::MessageStream::new(&bytes).map_err(|e| BagError::Mcap {
                path: path.clone(),
                message: e.to_string(),
            })?;
            for m in stream {
                let m = m.map_err(|e| BagError::Mcap {
                    path: path.clone(),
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
        }
        Ok(Bag {
            dir,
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
