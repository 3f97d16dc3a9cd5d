//! rosbag2 bags of the damp-by-wire graph: a directory with `metadata.yaml` and one MCAP
//! file, profile `ros2`, messages in `cdr`, schemas in `ros2msg` with every nested
//! definition, topic QoS in the channel metadata, as `ros2 bag record` writes them. Read by
//! rosbags, the mcap tools, Foxglove and PlotJuggler.
//!
//! This crate does no networking: the recorder node feeds it messages it took from DDS, the
//! CLI reads what it wrote.
#![warn(missing_docs)]

pub mod cdr;
pub mod metadata;
pub mod reader;
pub mod recover;
pub mod run;
pub mod writer;

pub use reader::{Bag, BagMessage};
pub use recover::{RecoverReport, Recovery, recover, storage_file};
pub use writer::{BagOptions, BagSummary, BagWriter, Compression};

/// Why a bag could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// A file or directory operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: std::path::PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// The output directory is not empty.
    #[error("{0}: the bag directory exists and is not empty (choose a new one)")]
    NotEmpty(std::path::PathBuf),
    /// The MCAP library refused.
    #[error("{path}: MCAP: {message}")]
    Mcap {
        /// The file.
        path: std::path::PathBuf,
        /// What the library said.
        message: String,
    },
    /// `metadata.yaml` is missing or wrong.
    #[error("{path}: {message}")]
    Metadata {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A message's bytes do not decode as its type.
    #[error("{topic}: message {index} does not decode as {type_name}: {message}")]
    Decode {
        /// The topic.
        topic: String,
        /// Index of the message on its topic.
        index: usize,
        /// The type.
        type_name: String,
        /// Why.
        message: String,
    },
    /// An unknown topic id was given to the writer.
    #[error("unknown topic id {0}")]
    UnknownTopic(u16),
    /// The path given is not a bag folder (missing, a file, or no MCAP file in it).
    #[error("{path}: {why}")]
    NotABag {
        /// The path given.
        path: std::path::PathBuf,
        /// What was found there, and what to pass instead.
        why: String,
    },
    /// A damaged bag held no complete message: nothing to rebuild it from.
    #[error(
        "{path}: no complete message in its {bytes} bytes ({why}): nothing to recover; the file is left as it was"
    )]
    NothingToRecover {
        /// The MCAP file.
        path: std::path::PathBuf,
        /// Its size.
        bytes: usize,
        /// Where reading stopped.
        why: String,
    },
}

/// Checks that `path` is a folder, with a message that says what it is otherwise and what
/// to pass instead.
pub fn check_bag_folder(path: &std::path::Path) -> Result<(), BagError> {
    if path.is_dir() {
        return Ok(());
    }
    let why = if path.is_file() {
        let parent = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map_or_else(|| ".".to_string(), |p| p.display().to_string());
        format!(
            "a file, not a bag folder: pass the folder that holds it and its metadata.yaml ({parent})"
        )
    } else {
        "no such folder: pass the folder the recorder wrote (it holds metadata.yaml and the .mcap file)".to_string()
    };
    Err(BagError::NotABag {
        path: path.to_path_buf(),
        why,
    })
}
