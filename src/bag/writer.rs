//! Writing MCAP rosbag2 bags the way Jazzy's `rosbag2_storage_mcap` does: header profile
//! `ros2`, one `ros2msg` schema per type with the full definition text, one `cdr` channel per
//! topic whose metadata holds `offered_qos_profiles` (YAML text) and `topic_type_hash`, a
//! `rosbag2` metadata record with the serialized bag metadata (so a lone `.mcap` file opens
//! with `ros2 bag info`), chunked with message indexes and a summary section.
//!
//! Output is deterministic: nothing time- or machine-dependent goes into the file (the library
//! string is fixed, zstd runs single-threaded because its multi-threaded frames depend on the
//! worker count). It is written to a temporary name beside the target and renamed by
//! [`BagWriter::finish`]; a writer dropped without `finish` (an error, a panic) removes it.
//!
//! A target ending in `.mcap` is a single file; any other target is a rosbag2 folder holding
//! `<name>_0.mcap` and a version-9 `metadata.yaml`.

use std::collections::BTreeMap;
use std::fs;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use super::BagError;

/// Library string in the MCAP header: fixed per release, never a timestamp or host.
pub const LIBRARY: &str = concat!("cloth_sim/", env!("CARGO_PKG_VERSION"), " mcap-rust");

/// rosbag2's "infinite" duration (`RMW_DURATION_INFINITE`) as `ros2 bag record` stores it.
const INFINITE_SEC: u64 = 9_223_372_036;
const INFINITE_NSEC: u64 = 854_775_807;

/// Chunk compression. Jazzy's rosbag2 default is none.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Compression {
    /// Uncompressed chunks (rosbag2's default; fastest to write and to seek).
    #[default]
    None,
    /// zstd chunks (`--storage-preset-profile zstd_fast` style), single-threaded.
    Zstd,
    /// lz4 chunks.
    Lz4,
}

/// How the output is written.
#[derive(Clone, Debug)]
pub struct WriterOptions {
    /// Chunk compression.
    pub compression: Compression,
    /// Target uncompressed chunk size in bytes (the MCAP C++ default, 768 KiB).
    pub chunk_size: u64,
    /// Replace an existing output file or rosbag2 folder (a folder only if it holds a
    /// `metadata.yaml` or is empty; any other folder is refused).
    pub overwrite: bool,
    /// `ros_distro` recorded in the bag metadata.
    pub ros_distro: String,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            compression: Compression::None,
            chunk_size: 768 * 1024,
            overwrite: true,
            ros_distro: "jazzy".into(),
        }
    }
}

/// QoS history policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum History {
    /// Keep the last `depth` samples.
    KeepLast,
    /// Keep all samples.
    KeepAll,
}

/// QoS reliability policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reliability {
    /// Retransmit until acknowledged.
    Reliable,
    /// Send once.
    BestEffort,
}

/// QoS durability policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Durability {
    /// Only live samples.
    Volatile,
    /// Late joiners get the last samples (`/tf_static`).
    TransientLocal,
}

/// One offered QoS profile as rosbag2 records it. Deadline, lifespan and liveliness lease
/// are infinite and liveliness automatic, which is what a default rclcpp publisher offers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QosProfile {
    /// History policy.
    pub history: History,
    /// History depth (samples).
    pub depth: u32,
    /// Reliability policy.
    pub reliability: Reliability,
    /// Durability policy.
    pub durability: Durability,
}

impl QosProfile {
    /// Reliable, volatile, keep last `depth`: rclcpp's default publisher.
    pub fn reliable(depth: u32) -> Self {
        QosProfile {
            history: History::KeepLast,
            depth,
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
        }
    }

    /// Reliable, transient local, keep last `depth`: a latched topic such as `/tf_static`.
    pub fn transient_local(depth: u32) -> Self {
        QosProfile {
            durability: Durability::TransientLocal,
            ..Self::reliable(depth)
        }
    }

    fn to_yaml(self) -> Y {
        let infinite = || {
            Y::Map(vec![
                ("sec", Y::Int(INFINITE_SEC as i64)),
                ("nsec", Y::Int(INFINITE_NSEC as i64)),
            ])
        };
        Y::Map(vec![
            (
                "history",
                Y::Str(
                    match self.history {
                        History::KeepLast => "keep_last",
                        History::KeepAll => "keep_all",
                    }
                    .into(),
                ),
            ),
            ("depth", Y::Int(self.depth as i64)),
            (
                "reliability",
                Y::Str(
                    match self.reliability {
                        Reliability::Reliable => "reliable",
                        Reliability::BestEffort => "best_effort",
                    }
                    .into(),
                ),
            ),
            (
                "durability",
                Y::Str(
                    match self.durability {
                        Durability::Volatile => "volatile",
                        Durability::TransientLocal => "transient_local",
                    }
                    .into(),
                ),
            ),
            ("deadline", infinite()),
            ("lifespan", infinite()),
            ("liveliness", Y::Str("automatic".into())),
            ("liveliness_lease_duration", infinite()),
            ("avoid_ros_namespace_conventions", Y::Bool(false)),
        ])
    }
}

/// The `offered_qos_profiles` text rosbag2 (metadata version 9) puts in MCAP channel metadata.
pub fn offered_qos_yaml(profiles: &[QosProfile]) -> String {
    let y = Y::Seq(profiles.iter().map(|p| p.to_yaml()).collect());
    let mut s = emit(&y, 0);
    // yaml-cpp's Dump has no trailing newline.
    while s.ends_with('\n') {
        s.pop();
    }
    s
}

/// A topic to record.
#[derive(Clone, Debug)]
pub struct TopicSpec {
    /// Topic name, e.g. `/cloth_sim/cloth/points`.
    pub name: String,
    /// Message type, e.g. `sensor_msgs/msg/PointCloud2`.
    pub type_name: String,
    /// Full `ros2msg` definition: the type's .msg text, then each dependency after a line of
    /// 80 `=` and `MSG: pkg/msg/Type` (the format of `ros2 bag record`).
    pub definition: String,
    /// RIHS01 type hash (`RIHS01_<64 hex>`), where known; stored empty otherwise, as rosbag2 does.
    pub type_hash: Option<String>,
    /// Offered QoS profiles (usually one: the publisher's).
    pub qos: Vec<QosProfile>,
}

impl TopicSpec {
    /// A topic with one offered QoS profile and no type hash.
    ///
    /// With the ROS layer's message types: `TopicSpec::new(name, M::TYPE_NAME, M::DEFINITION, qos)`.
    pub fn new(
        name: impl Into<String>,
        type_name: impl Into<String>,
        definition: impl Into<String>,
        qos: QosProfile,
    ) -> Self {
        TopicSpec {
            name: name.into(),
            type_name: type_name.into(),
            definition: definition.into(),
            type_hash: None,
            qos: vec![qos],
        }
    }

    /// The same topic with its RIHS01 type hash.
    pub fn with_type_hash(mut self, hash: impl Into<String>) -> Self {
        self.type_hash = Some(hash.into());
        self
    }
}

/// A topic added to a [`BagWriter`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TopicId(pub(crate) usize);

/// What was written, returned by [`BagWriter::finish`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WriteSummary {
    /// The final output path (file or folder).
    pub path: PathBuf,
    /// The MCAP file (the output itself, or the one inside the folder).
    pub mcap_path: PathBuf,
    /// Messages written.
    pub message_count: u64,
    /// Per topic: name and message count, in the order added.
    pub topics: Vec<(String, u64)>,
    /// First and last log time (ns), or `None` without messages.
    pub time_range: Option<(u64, u64)>,
}

struct Topic {
    spec: TopicSpec,
    channel: u16,
    count: u64,
    sequence: u32,
}

enum Layout {
    /// A single `.mcap` file.
    File,
    /// A rosbag2 folder: temp folder, file name inside it.
    Folder { tmp_dir: PathBuf, file_name: String },
}

/// Writes one MCAP rosbag2 output. See the module docs.
pub struct BagWriter {
    out: PathBuf,
    tmp_file: PathBuf,
    layout: Layout,
    options: WriterOptions,
    mcap: Option<mcap::Writer<BufWriter<fs::File>>>,
    topics: Vec<Topic>,
    time_range: Option<(u64, u64)>,
    done: bool,
}

impl std::fmt::Debug for BagWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BagWriter")
            .field("out", &self.out)
            .field("tmp_file", &self.tmp_file)
            .finish_non_exhaustive()
    }
}

fn unwritable(path: &Path, what: impl Into<String>) -> BagError {
    BagError::Unwritable {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

/// A folder that may be replaced: empty, or a rosbag2 bag.
fn replaceable_folder(dir: &Path) -> bool {
    dir.join("metadata.yaml").is_file()
        || fs::read_dir(dir)
            .map(|mut d| d.next().is_none())
            .unwrap_or(false)
}

/// An existing `out` may be replaced only when it is of the kind written (an `.mcap` file, or
/// a rosbag2 folder) and `overwrite` is on.
fn check_replaceable(out: &Path, is_file_output: bool, overwrite: bool) -> Result<(), BagError> {
    if out.exists() {
        let ok = if is_file_output {
            out.is_file()
        } else {
            out.is_dir() && replaceable_folder(out)
        };
        if !ok {
            return Err(unwritable(
                out,
                if is_file_output {
                    "exists and is not a file"
                } else {
                    "exists and is not a rosbag2 folder (no metadata.yaml)"
                },
            ));
        }
        if !overwrite {
            return Err(unwritable(out, "exists (overwrite is off)"));
        }
    }
    Ok(())
}

impl BagWriter {
    /// Creates the temporary output beside `output`; fails at once if it cannot be written.
    pub fn create(output: impl AsRef<Path>, options: WriterOptions) -> Result<Self, BagError> {
        let out = output.as_ref().to_path_buf();
        let name = out
            .file_name()
            .and_then(|n| n.to_str())
            .filter(|n| !n.is_empty() && *n != "." && *n != "..")
            .ok_or_else(|| unwritable(&out, "the output needs a file or folder name"))?
            .to_string();
        let parent = match out.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !parent.is_dir() {
            return Err(unwritable(
                &out,
                format!("directory '{}' does not exist", parent.display()),
            ));
        }
        let is_file_output = out.extension().is_some_and(|e| e == "mcap");
        check_replaceable(&out, is_file_output, options.overwrite)?;
        // The pid keeps two concurrent runs on the same target apart.
        let tmp_name = format!(".{name}.tmp-{}", std::process::id());
        let (tmp_file, layout) = if is_file_output {
            (parent.join(&tmp_name), Layout::File)
        } else {
            let tmp_dir = parent.join(&tmp_name);
            if tmp_dir.exists() {
                fs::remove_dir_all(&tmp_dir).map_err(|e| unwritable(&tmp_dir, e.to_string()))?;
            }
            fs::create_dir(&tmp_dir).map_err(|e| unwritable(&out, e.to_string()))?;
            let file_name = format!("{name}_0.mcap");
            (
                tmp_dir.join(&file_name),
                Layout::Folder { tmp_dir, file_name },
            )
        };
        let mut w = BagWriter {
            out,
            tmp_file,
            layout,
            options,
            mcap: None,
            topics: Vec::new(),
            time_range: None,
            done: false,
        };
        // From here on Drop cleans up whatever was created.
        let file = fs::File::create(&w.tmp_file).map_err(|e| unwritable(&w.out, e.to_string()))?;
        let compression = match w.options.compression {
            Compression::None => None,
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
        };
        let opts = mcap::WriteOptions::new()
            .profile("ros2")
            .library(LIBRARY)
            .compression(compression)
            .chunk_size(Some(w.options.chunk_size.max(1)))
            .use_chunks(true)
            .compression_threads(0);
        let writer = opts
            .create(BufWriter::new(file))
            .map_err(|e| unwritable(&w.out, e.to_string()))?;
        w.mcap = Some(writer);
        Ok(w)
    }

    fn invalid(&self, what: impl Into<String>) -> BagError {
        BagError::InvalidWrite {
            path: self.out.clone(),
            what: what.into(),
        }
    }

    fn mcap_err(&self, e: mcap::McapError) -> BagError {
        match e {
            mcap::McapError::Io(source) => BagError::io(self.tmp_file.clone(), source),
            e => self.invalid(e.to_string()),
        }
    }

    /// Adds a topic (schema and channel). Each topic name may be added once.
    pub fn add_topic(&mut self, spec: &TopicSpec) -> Result<TopicId, BagError> {
        // rosbag2 records fully qualified names; a relative one would not replay as intended.
        if !spec.name.starts_with('/') || spec.name.len() < 2 {
            return Err(self.invalid(format!(
                "topic name '{}' is not fully qualified (starts with '/')",
                spec.name
            )));
        }
        if self.topics.iter().any(|t| t.spec.name == spec.name) {
            return Err(self.invalid(format!("topic '{}' added twice", spec.name)));
        }
        if spec.type_name.split('/').count() != 3 {
            return Err(self.invalid(format!(
                "topic '{}': type '{}' is not of the form pkg/msg/Type",
                spec.name, spec.type_name
            )));
        }
        let mut meta = BTreeMap::new();
        meta.insert(
            "offered_qos_profiles".to_string(),
            offered_qos_yaml(&spec.qos),
        );
        meta.insert(
            "topic_type_hash".to_string(),
            spec.type_hash.clone().unwrap_or_default(),
        );
        let w = self.mcap.as_mut().expect("writer present until finish");
        let schema = w
            .add_schema(&spec.type_name, "ros2msg", spec.definition.as_bytes())
            .and_then(|sid| w.add_channel(sid, &spec.name, "cdr", &meta));
        let channel = schema.map_err(|e| self.mcap_err(e))?;
        self.topics.push(Topic {
            spec: spec.clone(),
            channel,
            count: 0,
            sequence: 0,
        });
        Ok(TopicId(self.topics.len() - 1))
    }

    /// Writes one CDR payload (with its encapsulation header) on a topic.
    ///
    /// `log_time_ns` is the receive time rosbag2 plays by; `publish_time_ns` the send time
    /// (pass the same value when there is no separate one).
    pub fn write(
        &mut self,
        topic: TopicId,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        let Some(t) = self.topics.get_mut(topic.0) else {
            return Err(self.invalid(format!("unknown topic id {}", topic.0)));
        };
        t.sequence = t.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: t.channel,
            sequence: t.sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        t.count += 1;
        let w = self.mcap.as_mut().expect("writer present until finish");
        w.write_to_known_channel(&header, data)
            .map_err(|e| self.mcap_err(e))?;
        self.time_range = Some(match self.time_range {
            None => (log_time_ns, log_time_ns),
            Some((a, b)) => (a.min(log_time_ns), b.max(log_time_ns)),
        });
        Ok(())
    }

    /// Pushes what has reached the temporary file to the disk, so that [`finish`](Self::finish)
    /// syncs only the rest. Buffered chunks stay buffered: the file's bytes are unchanged.
    pub fn sync_written(&self) -> Result<(), BagError> {
        // fdatasync of another descriptor of the same file: the writer's own sits inside the
        // MCAP and buffer layers.
        fs::File::open(&self.tmp_file)
            .and_then(|f| f.sync_data())
            .map_err(|e| BagError::io(self.tmp_file.clone(), e))
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.topics.iter().map(|t| t.count).sum()
    }

    /// Writes the summary (and `metadata.yaml` for a folder), then renames into place.
    pub fn finish(mut self) -> Result<WriteSummary, BagError> {
        let file_name = match &self.layout {
            Layout::File => self.out.file_name().unwrap().to_string_lossy().into_owned(),
            Layout::Folder { file_name, .. } => file_name.clone(),
        };
        let body = self.metadata_yaml(&file_name);
        let mut w = self.mcap.take().expect("writer present until finish");
        let mut record = BTreeMap::new();
        record.insert(
            "serialized_metadata".to_string(),
            body.trim_end().to_string(),
        );
        let r = w
            .write_metadata(&mcap::records::Metadata {
                name: "rosbag2".into(),
                metadata: record,
            })
            .and_then(|_| w.finish().map(|_| ()));
        if let Err(e) = r {
            return Err(self.mcap_err(e));
        }
        let buf = w.into_inner();
        let file = buf
            .into_inner()
            .map_err(|e| BagError::io(self.tmp_file.clone(), e.into_error()))?;
        file.sync_all()
            .map_err(|e| BagError::io(self.tmp_file.clone(), e))?;
        drop(file);

        let mcap_path = match &self.layout {
            Layout::File => {
                fs::rename(&self.tmp_file, &self.out)
                    .map_err(|e| BagError::io(self.out.clone(), e))?;
                self.out.clone()
            }
            Layout::Folder { tmp_dir, file_name } => {
                let mut yaml = String::from("rosbag2_bagfile_information:\n");
                for line in body.lines() {
                    yaml.push_str("  ");
                    yaml.push_str(line);
                    yaml.push('\n');
                }
                let mpath = tmp_dir.join("metadata.yaml");
                fs::write(&mpath, yaml).map_err(|e| BagError::io(mpath.clone(), e))?;
                replace_dir(tmp_dir, &self.out)?;
                self.out.join(file_name)
            }
        };
        self.done = true;
        Ok(WriteSummary {
            path: self.out.clone(),
            mcap_path,
            message_count: self.message_count(),
            topics: self
                .topics
                .iter()
                .map(|t| (t.spec.name.clone(), t.count))
                .collect(),
            time_range: self.time_range,
        })
    }

    /// The body of rosbag2's BagMetadata (version 9), as yaml-cpp lays it out.
    fn metadata_yaml(&self, file_name: &str) -> String {
        let (start, end) = self.time_range.unwrap_or((0, 0));
        let duration = || Y::Map(vec![("nanoseconds", Y::Int((end - start) as i64))]);
        let starting = || Y::Map(vec![("nanoseconds_since_epoch", Y::Int(start as i64))]);
        let count = self.message_count() as i64;
        let topics = self
            .topics
            .iter()
            .map(|t| {
                Y::Map(vec![
                    (
                        "topic_metadata",
                        Y::Map(vec![
                            ("name", Y::Str(t.spec.name.clone())),
                            ("type", Y::Str(t.spec.type_name.clone())),
                            ("serialization_format", Y::Str("cdr".into())),
                            (
                                "offered_qos_profiles",
                                Y::Seq(t.spec.qos.iter().map(|q| q.to_yaml()).collect()),
                            ),
                            (
                                "type_description_hash",
                                Y::Str(t.spec.type_hash.clone().unwrap_or_default()),
                            ),
                        ]),
                    ),
                    ("message_count", Y::Int(t.count as i64)),
                ])
            })
            .collect();
        let doc = Y::Map(vec![
            ("version", Y::Int(9)),
            ("storage_identifier", Y::Str("mcap".into())),
            ("duration", duration()),
            ("starting_time", starting()),
            ("message_count", Y::Int(count)),
            ("topics_with_message_count", Y::Seq(topics)),
            ("compression_format", Y::Str(String::new())),
            ("compression_mode", Y::Str(String::new())),
            (
                "relative_file_paths",
                Y::Seq(vec![Y::Str(file_name.into())]),
            ),
            (
                "files",
                Y::Seq(vec![Y::Map(vec![
                    ("path", Y::Str(file_name.into())),
                    ("starting_time", starting()),
                    ("duration", duration()),
                    ("message_count", Y::Int(count)),
                ])]),
            ),
            ("custom_data", Y::Null),
            ("ros_distro", Y::Str(self.options.ros_distro.clone())),
        ]);
        emit(&doc, 0)
    }
}

/// Moves the finished temp folder onto `out`, replacing a previous bag there.
fn replace_dir(tmp_dir: &Path, out: &Path) -> Result<(), BagError> {
    if out.exists() {
        // Checked again: the folder may have changed since create().
        if !replaceable_folder(out) {
            return Err(unwritable(
                out,
                "exists and is not a rosbag2 folder (no metadata.yaml)",
            ));
        }
        let old = out.with_file_name(format!(
            ".{}.old-{}",
            out.file_name().unwrap().to_string_lossy(),
            std::process::id()
        ));
        fs::rename(out, &old).map_err(|e| BagError::io(out, e))?;
        if let Err(e) = fs::rename(tmp_dir, out) {
            let _ = fs::rename(&old, out);
            return Err(BagError::io(out, e));
        }
        fs::remove_dir_all(&old).map_err(|e| BagError::io(old, e))?;
    } else {
        fs::rename(tmp_dir, out).map_err(|e| BagError::io(out, e))?;
    }
    Ok(())
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        if self.done {
            return;
        }
        // Close the file before removing it.
        drop(self.mcap.take());
        match &self.layout {
            Layout::File => {
                let _ = fs::remove_file(&self.tmp_file);
            }
            Layout::Folder { tmp_dir, .. } => {
                let _ = fs::remove_dir_all(tmp_dir);
            }
        }
    }
}

/// A YAML value, emitted in yaml-cpp's block style (what rosbag2 writes).
enum Y {
    Str(String),
    Int(i64),
    Bool(bool),
    Null,
    Seq(Vec<Y>),
    Map(Vec<(&'static str, Y)>),
}

fn emit(y: &Y, indent: usize) -> String {
    let mut out = String::new();
    emit_into(&mut out, y, indent);
    out
}

fn scalar(y: &Y) -> Option<String> {
    Some(match y {
        Y::Str(s) => yaml_string(s),
        Y::Int(i) => i.to_string(),
        Y::Bool(b) => b.to_string(),
        Y::Null => "~".into(),
        Y::Seq(v) if v.is_empty() => "[]".into(),
        Y::Map(v) if v.is_empty() => "{}".into(),
        _ => return None,
    })
}

fn emit_into(out: &mut String, y: &Y, indent: usize) {
    let pad = " ".repeat(indent);
    match y {
        Y::Map(entries) if !entries.is_empty() => {
            for (k, v) in entries {
                match scalar(v) {
                    Some(s) => out.push_str(&format!("{pad}{k}: {s}\n")),
                    None => {
                        out.push_str(&format!("{pad}{k}:\n"));
                        emit_into(out, v, indent + 2);
                    }
                }
            }
        }
        Y::Seq(items) if !items.is_empty() => {
            for item in items {
                match scalar(item) {
                    Some(s) => out.push_str(&format!("{pad}- {s}\n")),
                    None => {
                        // A block inside a sequence item starts on the dash line.
                        let inner = emit(item, indent + 2);
                        out.push_str(&pad);
                        out.push_str("- ");
                        out.push_str(&inner[indent + 2..]);
                    }
                }
            }
        }
        other => {
            out.push_str(&pad);
            out.push_str(&scalar(other).unwrap_or_default());
            out.push('\n');
        }
    }
}

/// A string as a YAML scalar: plain where that reads back as the same string, else quoted.
fn yaml_string(s: &str) -> String {
    let plain_char = |c: char| c.is_ascii_alphanumeric() || "_/.-".contains(c);
    let reserved = matches!(
        s.to_ascii_lowercase().as_str(),
        "true" | "false" | "yes" | "no" | "on" | "off" | "null" | "~" | "y" | "n"
    );
    let numeric = s.parse::<f64>().is_ok() || s.starts_with(['.', '-']);
    if !s.is_empty() && s.chars().all(plain_char) && !reserved && !numeric {
        return s.to_string();
    }
    let mut q = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => q.push_str("\\\""),
            '\\' => q.push_str("\\\\"),
            '\n' => q.push_str("\\n"),
            '\t' => q.push_str("\\t"),
            c if (c as u32) < 0x20 => q.push_str(&format!("\\x{:02x}", c as u32)),
            c => q.push(c),
        }
    }
    q.push('"');
    q
}
