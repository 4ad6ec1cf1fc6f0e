//! rosbag2 storage: reading bags recorded by `ros2 bag record` (MCAP or sqlite3) and writing
//! MCAP bags that `ros2 bag`, Foxglove and the Python `rosbags` package open.
//!
//! The API works on raw CDR payloads (with their 4-byte encapsulation header) plus the type
//! name and `ros2msg` definition text, so it knows no message types: the ROS layer encodes
//! and decodes (see [`cdr`] for the helpers).
//!
//! Why read whole bags into memory: the replay needs every message in log-time order across
//! topics and files, and bags written without a summary (a killed recorder) can only be
//! ordered after a full scan. A bag of mocap input is small next to RAM; outputs are written
//! streaming.

pub mod background;
pub mod cdr;
pub mod reader;
pub mod writer;

pub use background::BackgroundWriter;
pub use reader::{BagMessage, BagReader, StorageKind, TopicInfo};
pub use writer::{
    offered_qos_yaml, BagWriter, Compression, Durability, History, QosProfile, Reliability,
    TopicId, TopicSpec, WriteSummary, WriterOptions,
};

use std::path::PathBuf;

/// Everything that can go wrong reading or writing a bag. Each variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// The input path does not exist.
    #[error("{path}: no such file or directory")]
    NotFound {
        /// The path given.
        path: PathBuf,
    },
    /// The path exists but is no rosbag2 bag (no metadata.yaml, unknown extension, bad magic).
    #[error("{path}: not a rosbag2 bag: {reason}")]
    NotABag {
        /// The path given.
        path: PathBuf,
        /// What was missing or wrong.
        reason: String,
    },
    /// A storage or compression this reader does not handle.
    #[error("{path}: unsupported storage: {what}")]
    UnsupportedStorage {
        /// The bag or file.
        path: PathBuf,
        /// Which storage, version or compression.
        what: String,
    },
    /// The file is truncated or its bytes are damaged.
    #[error("{path}: truncated or corrupted: {what}")]
    Corrupted {
        /// The damaged file.
        path: PathBuf,
        /// What the parser found wrong.
        what: String,
    },
    /// `metadata.yaml` is unreadable or inconsistent with the storage files.
    #[error("{path}: bad metadata.yaml: {what}")]
    BadMetadata {
        /// The metadata file.
        path: PathBuf,
        /// The missing or wrong field.
        what: String,
    },
    /// A topic whose message type cannot be determined.
    #[error("{path}: topic '{topic}' has no known message type ({what})")]
    UnknownTopicType {
        /// The bag or file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Why.
        what: String,
    },
    /// A topic name that the bag does not hold (when asked for by name).
    #[error("{path}: no topic '{topic}' in the bag")]
    NoSuchTopic {
        /// The bag.
        path: PathBuf,
        /// The topic asked for.
        topic: String,
    },
    /// The output cannot be created where asked.
    #[error("{path}: cannot write output: {what}")]
    Unwritable {
        /// The output path.
        path: PathBuf,
        /// Why (permission, missing directory, existing non-bag folder, ...).
        what: String,
    },
    /// A writer call with bad arguments (duplicate topic, unknown topic id, bad name).
    #[error("{path}: {what}")]
    InvalidWrite {
        /// The output path.
        path: PathBuf,
        /// What was wrong.
        what: String,
    },
    /// An I/O error with the file it happened on.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

impl BagError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        BagError::Io {
            path: path.into(),
            source,
        }
    }
}
