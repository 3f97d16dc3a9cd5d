//! Writing a bag.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::BagError;
use crate::metadata::{
    BagInfo, FileInfo, MetadataFile, Nanoseconds, NanosecondsSinceEpoch, QosProfile, TopicMetadata,
    TopicWithCount, VERSION, qos_yaml,
};

/// Chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// None.
    None,
    /// Zstandard, one thread (so that the same messages give the same bytes).
    Zstd,
}

/// How a bag is written.
#[derive(Debug, Clone, PartialEq)]
pub struct BagOptions {
    /// Chunk compression.
    pub compression: Compression,
    /// Target uncompressed chunk size [bytes]; a chunk also closes on [`BagWriter::flush`].
    pub chunk_size_bytes: u64,
    /// The ROS distribution to name in `metadata.yaml`.
    pub ros_distro: String,
}

impl Default for BagOptions {
    fn default() -> Self {
        BagOptions {
            compression: Compression::Zstd,
            chunk_size_bytes: 1 << 20,
            ros_distro: "kilted".into(),
        }
    }
}

struct Topic {
    channel: u16,
    meta: TopicMetadata,
    count: u64,
    sequence: u32,
}

/// What a finished bag holds.
#[derive(Debug, Clone, PartialEq)]
pub struct BagSummary {
    /// The bag directory.
    pub dir: PathBuf,
    /// Messages per topic.
    pub counts: BTreeMap<String, u64>,
    /// First and last log times [ns].
    pub time_range_ns: Option<(u64, u64)>,
}

/// A bag being written.
pub struct BagWriter {
    dir: PathBuf,
    file_name: String,
    file_path: PathBuf,
    mcap: mcap::Writer<BufWriter<File>>,
    topics: Vec<Topic>,
    schemas: BTreeMap<String, u16>,
    time_range: Option<(u64, u64)>,
    distro: String,
}

/// The storage file name rosbag2 gives the first file of bag `dir`.
pub fn storage_file_name(dir: &Path) -> String {
    let stem = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "bag".into());
    format!("{stem}_0.mcap")
}

impl BagWriter {
    /// Creates the bag directory `dir` (it must not exist, or be empty) and its MCAP file.
    /// Fails at once, naming the path, if the directory cannot be made or written.
    pub fn create(dir: &Path, options: &BagOptions) -> Result<BagWriter, BagError> {
        Self::create_named(dir, &storage_file_name(dir), options)
    }

    /// As [`BagWriter::create`], with the storage file named `file_name`.
    pub fn create_named(
        dir: &Path,
        file_name: &str,
        options: &BagOptions,
    ) -> Result<BagWriter, BagError> {
        let io = |path: &Path, source| BagError::Io {
            path: path.to_path_buf(),
            source,
        };
        if dir.exists() {
            let mut entries = std::fs::read_dir(dir).map_err(|e| io(dir, e))?;
            if entries.next().is_some() {
                return Err(BagError::NotEmpty(dir.to_path_buf()));
            }
        }
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let file_name = file_name.to_string();
        let file_path = dir.join(&file_name);
        let file = File::create(&file_path).map_err(|e| io(&file_path, e))?;
        let compression = match options.compression {
            Compression::None => None,
            Compression::Zstd => Some(mcap::Compression::Zstd),
        };
        let mcap_err = |e: mcap::McapError| BagError::Mcap {
            path: file_path.clone(),
            message: with_sources(&e),
        };
        let mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .library("damp-by-wire dbw-bag (mcap-rs)")
            .compression(compression)
            .compression_threads(1)
            .chunk_size(Some(options.chunk_size_bytes))
            .create(BufWriter::with_capacity(1 << 16, file))
            .map_err(mcap_err)?;
        Ok(BagWriter {
            dir: dir.to_path_buf(),
            file_name,
            file_path,
            mcap,
            topics: Vec::new(),
            schemas: BTreeMap::new(),
            time_range: None,
            distro: options.ros_distro.clone(),
        })
    }

    fn mcap_error(&self, e: mcap::McapError) -> BagError {
        BagError::Mcap {
            path: self.file_path.clone(),
            message: with_sources(&e),
        }
    }

    /// Adds a topic of `type_name` (`pkg/msg/Name`) whose full `ros2msg` definition is
    /// `schema_text`, offered with `qos`. Returns its id for [`BagWriter::write`].
    pub fn add_topic(
        &mut self,
        name: &str,
        type_name: &str,
        schema_text: &str,
        qos: &[QosProfile],
    ) -> Result<u16, BagError> {
        let schema = match self.schemas.get(type_name) {
            Some(id) => *id,
            None => {
                let id = self
                    .mcap
                    .add_schema(type_name, "ros2msg", schema_text.as_bytes())
                    .map_err(|e| self.mcap_error(e))?;
                self.schemas.insert(type_name.to_string(), id);
                id
            }
        };
        let mut meta = BTreeMap::new();
        meta.insert("offered_qos_profiles".to_string(), qos_yaml(qos));
        let channel = self
            .mcap
            .add_channel(schema, name, "cdr", &meta)
            .map_err(|e| self.mcap_error(e))?;
        self.topics.push(Topic {
            channel,
            meta: TopicMetadata {
                name: name.to_string(),
                type_name: type_name.to_string(),
                serialization_format: "cdr".into(),
                offered_qos_profiles: qos.to_vec(),
                type_description_hash: String::new(),
            },
            count: 0,
            sequence: 0,
        });
        Ok((self.topics.len() - 1) as u16)
    }

    /// Writes one serialised message (CDR with its header) on topic `topic`.
    pub fn write(
        &mut self,
        topic: u16,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        let t = self
            .topics
            .get_mut(usize::from(topic))
            .ok_or(BagError::UnknownTopic(topic))?;
        t.count += 1;
        t.sequence = t.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: t.channel,
            sequence: t.sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        self.time_range = Some(match self.time_range {
            None => (log_time_ns, log_time_ns),
            Some((a, b)) => (a.min(log_time_ns), b.max(log_time_ns)),
        });
        let result = self.mcap.write_to_known_channel(&header, data);
        result.map_err(|e| self.mcap_error(e))
    }

    /// Closes the current chunk and pushes it to the file: after a crash, everything
    /// written before the last flush can be recovered.
    pub fn flush(&mut self) -> Result<(), BagError> {
        let result = self.mcap.flush();
        result.map_err(|e| self.mcap_error(e))
    }

    /// Messages so far on each topic.
    pub fn counts(&self) -> BTreeMap<String, u64> {
        self.topics
            .iter()
            .map(|t| (t.meta.name.clone(), t.count))
            .collect()
    }

    /// Finishes the MCAP file (summary, indexes, footer) and writes `metadata.yaml`.
    pub fn finish(mut self, custom_data: BTreeMap<String, String>) -> Result<BagSummary, BagError> {
        let info = self.info(custom_data);
        let text = serde_norway::to_string(&MetadataFile {
            rosbag2_bagfile_information: info.clone(),
        })
        .map_err(|e| BagError::Metadata {
            path: self.dir.join("metadata.yaml"),
            message: e.to_string(),
        })?;
        // rosbag2 also keeps its metadata inside the MCAP file.
        let mut record = BTreeMap::new();
        record.insert(
            "serialized_metadata".to_string(),
            serde_norway::to_string(&info).unwrap_or_default(),
        );
        let meta = mcap::records::Metadata {
            name: "rosbag2".into(),
            metadata: record,
        };
        self.mcap
            .write_metadata(&meta)
            .map_err(|e| self.mcap_error(e))?;
        let result = self.mcap.finish();
        result.map_err(|e| self.mcap_error(e))?;
        let mut inner = self.mcap.into_inner();
        inner.flush().map_err(|e| BagError::Io {
            path: self.file_path.clone(),
            source: e,
        })?;
        inner.get_ref().sync_all().map_err(|e| BagError::Io {
            path: self.file_path.clone(),
            source: e,
        })?;
        write_metadata_file(&self.dir, &text)?;
        Ok(BagSummary {
            dir: self.dir.clone(),
            counts: self
                .topics
                .iter()
                .map(|t| (t.meta.name.clone(), t.count))
                .collect(),
            time_range_ns: self.time_range,
        })
    }

    fn info(&self, custom_data: BTreeMap<String, String>) -> BagInfo {
        let (start, end) = self.time_range.unwrap_or((0, 0));
        let count: u64 = self.topics.iter().map(|t| t.count).sum();
        BagInfo {
            version: VERSION,
            storage_identifier: "mcap".into(),
            relative_file_paths: vec![self.file_name.clone()],
            duration: Nanoseconds {
                nanoseconds: end - start,
            },
            starting_time: NanosecondsSinceEpoch {
                nanoseconds_since_epoch: start,
            },
            message_count: count,
            topics_with_message_count: self
                .topics
                .iter()
                .map(|t| TopicWithCount {
                    topic_metadata: t.meta.clone(),
                    message_count: t.count,
                })
                .collect(),
            compression_format: String::new(),
            compression_mode: String::new(),
            files: vec![FileInfo {
                path: self.file_name.clone(),
                starting_time: NanosecondsSinceEpoch {
                    nanoseconds_since_epoch: start,
                },
                duration: Nanoseconds {
                    nanoseconds: end - start,
                },
                message_count: count,
            }],
            custom_data: if custom_data.is_empty() {
                None
            } else {
                Some(custom_data)
            },
            ros_distro: Some(self.distro.clone()),
        }
    }
}

/// An error's message followed by its causes ("... : No space left on device").
pub fn with_sources(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let more = c.to_string();
        if !text.contains(&more) {
            text.push_str(": ");
            text.push_str(&more);
        }
        cause = c.source();
    }
    text
}

/// Writes `metadata.yaml` through a temporary file and a rename, so that a crash leaves
/// either the old file or the new one.
pub fn write_metadata_file(dir: &Path, text: &str) -> Result<(), BagError> {
    let tmp = dir.join("metadata.yaml.tmp");
    let path = dir.join("metadata.yaml");
    std::fs::write(&tmp, text).map_err(|e| BagError::Io {
        path: tmp.clone(),
        source: e,
    })?;
    std::fs::rename(&tmp, &path).map_err(|e| BagError::Io { path, source: e })
}
