//! Reading rosbag2 bags: a folder with `metadata.yaml` (any version up to 9, one or several
//! storage files), or a single `.mcap` or `.db3` file.
//!
//! MCAP files are scanned linearly (chunked or not, zstd/lz4 chunks, chunk CRCs checked), so a
//! file without summary section reads the same as an indexed one. sqlite3 files are read with
//! the rosbag2 schema (`topics`, `messages`, and `message_definitions` where present).

use std::collections::{BTreeMap, HashMap};
use std::fs;
use std::path::{Path, PathBuf};

use super::BagError;

/// MCAP files start (and end) with these bytes.
const MCAP_MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
/// sqlite3 files start with this header string.
const SQLITE_MAGIC: &[u8; 16] = b"SQLite format 3\0";
/// Newest `metadata.yaml` version this reader has been checked against (Jazzy writes 9).
pub const MAX_METADATA_VERSION: i64 = 9;

/// Which rosbag2 storage plugin wrote a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StorageKind {
    /// `mcap`, Jazzy's default.
    Mcap,
    /// `sqlite3` (`.db3`), the default before Iron.
    Sqlite3,
}

/// One topic of a bag, as `ros2 bag info` lists it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TopicInfo {
    /// Topic name, e.g. `/tf`.
    pub name: String,
    /// Message type, e.g. `tf2_msgs/msg/TFMessage`.
    pub type_name: String,
    /// Serialization format, `cdr` for every ROS 2 middleware.
    pub serialization_format: String,
    /// Offered QoS profiles as rosbag2 stores them (YAML text; empty when unknown).
    pub offered_qos_profiles: String,
    /// RIHS01 type hash, where the bag records one.
    pub type_hash: Option<String>,
    /// Schema encoding of [`Self::definition`] (`ros2msg`, `ros2idl`), where stored.
    pub definition_encoding: Option<String>,
    /// Full message definition text (with dependencies), where the bag stores one.
    pub definition: Option<String>,
    /// Messages on this topic in the bag.
    pub message_count: u64,
}

/// One recorded message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BagMessage {
    /// Topic it was recorded on.
    pub topic: String,
    /// Its message type.
    pub type_name: String,
    /// Receive time (rosbag2 `recv_timestamp`, MCAP `log_time`), ns since the epoch.
    pub log_time_ns: u64,
    /// Publish time where the storage has one (MCAP), ns since the epoch.
    pub publish_time_ns: Option<u64>,
    /// Serialized payload: CDR including the 4-byte encapsulation header.
    pub data: Vec<u8>,
}

/// An opened bag, fully read and checked: topics and messages in log-time order.
///
/// ```no_run
/// # fn main() -> Result<(), cloth_sim::bag::BagError> {
/// let bag = cloth_sim::bag::BagReader::open("recording")?;
/// for t in bag.topics() {
///     println!("{} [{}] {} messages", t.name, t.type_name, t.message_count);
/// }
/// for m in bag.messages_on(&["/tf", "/tf_static"]) {
///     let _cdr: &[u8] = &m.data;
/// }
/// # Ok(()) }
/// ```
#[derive(Debug)]
pub struct BagReader {
    path: PathBuf,
    storage: StorageKind,
    files: Vec<PathBuf>,
    topics: Vec<TopicInfo>,
    messages: Vec<BagMessage>,
}

impl BagReader {
    /// Opens a rosbag2 folder or a single `.mcap`/`.db3` file, reading every message.
    ///
    /// Errors name the file and what was wrong; damaged bytes never panic.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, BagError> {
        let path = path.as_ref().to_path_buf();
        let meta = match fs::metadata(&path) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(BagError::NotFound { path })
            }
            Err(e) => return Err(BagError::io(path, e)),
        };
        let (storage, files, meta_topics) = if meta.is_dir() {
            let m = read_metadata_yaml(&path)?;
            (m.storage, m.files, m.topics)
        } else {
            (sniff_storage(&path)?, vec![path.clone()], Vec::new())
        };

        // Topics by name in first-seen order: metadata.yaml first, then each file's own.
        let mut topics: Vec<TopicInfo> = meta_topics;
        let mut messages = Vec::new();
        for file in &files {
            let contents = match storage {
                StorageKind::Mcap => read_mcap(file)?,
                StorageKind::Sqlite3 => read_sqlite(file)?,
            };
            for t in contents.topics {
                merge_topic(&mut topics, t);
            }
            messages.extend(contents.messages);
        }

        let index: HashMap<String, usize> = topics
            .iter()
            .enumerate()
            .map(|(i, t)| (t.name.clone(), i))
            .collect();
        for t in &mut topics {
            t.message_count = 0;
        }
        for m in &mut messages {
            let Some(&i) = index.get(&m.topic) else {
                return Err(BagError::Corrupted {
                    path: path.clone(),
                    what: format!("message on topic '{}' that has no topic record", m.topic),
                });
            };
            let t = &mut topics[i];
            if t.type_name.is_empty() {
                return Err(BagError::UnknownTopicType {
                    path: path.clone(),
                    topic: t.name.clone(),
                    what: "neither a schema nor metadata.yaml names its type".into(),
                });
            }
            t.message_count += 1;
            if m.type_name.is_empty() {
                m.type_name = t.type_name.clone();
            }
        }
        // Stable: equal log times keep file order, then record order, as rosbag2 plays them.
        messages.sort_by_key(|m| m.log_time_ns);
        Ok(BagReader {
            path,
            storage,
            files,
            topics,
            messages,
        })
    }

    /// The path the bag was opened from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The storage plugin of its files.
    pub fn storage(&self) -> StorageKind {
        self.storage
    }

    /// The storage files read, in order.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// All topics, including those without messages.
    pub fn topics(&self) -> &[TopicInfo] {
        &self.topics
    }

    /// The topic of that name, if the bag has it.
    pub fn topic(&self, name: &str) -> Option<&TopicInfo> {
        self.topics.iter().find(|t| t.name == name)
    }

    /// The topic of that name, or [`BagError::NoSuchTopic`].
    pub fn require_topic(&self, name: &str) -> Result<&TopicInfo, BagError> {
        self.topic(name).ok_or_else(|| BagError::NoSuchTopic {
            path: self.path.clone(),
            topic: name.to_string(),
        })
    }

    /// Number of messages in the bag.
    pub fn message_count(&self) -> usize {
        self.messages.len()
    }

    /// First and last log time (ns), or `None` for an empty bag.
    pub fn time_range(&self) -> Option<(u64, u64)> {
        Some((
            self.messages.first()?.log_time_ns,
            self.messages.last()?.log_time_ns,
        ))
    }

    /// Every message, in log-time order.
    pub fn messages(&self) -> impl Iterator<Item = &BagMessage> + '_ {
        self.messages.iter()
    }

    /// The messages on the given topics, in log-time order.
    pub fn messages_on<'a>(
        &'a self,
        topics: &'a [&'a str],
    ) -> impl Iterator<Item = &'a BagMessage> + 'a {
        self.messages
            .iter()
            .filter(move |m| topics.iter().any(|t| *t == m.topic))
    }

    /// Gives up the reader for its messages (log-time order), without copying them.
    pub fn into_messages(self) -> Vec<BagMessage> {
        self.messages
    }
}

/// Keeps the first record of a topic, filling what it lacks from later ones.
fn merge_topic(topics: &mut Vec<TopicInfo>, t: TopicInfo) {
    match topics.iter_mut().find(|x| x.name == t.name) {
        None => topics.push(t),
        Some(x) => {
            if x.type_name.is_empty() {
                x.type_name = t.type_name;
            }
            if x.serialization_format.is_empty() {
                x.serialization_format = t.serialization_format;
            }
            if x.offered_qos_profiles.is_empty() {
                x.offered_qos_profiles = t.offered_qos_profiles;
            }
            if x.type_hash.is_none() {
                x.type_hash = t.type_hash;
            }
            if x.definition.is_none() {
                x.definition = t.definition;
                x.definition_encoding = t.definition_encoding;
            }
        }
    }
}

fn sniff_storage(path: &Path) -> Result<StorageKind, BagError> {
    let mut head = [0u8; 16];
    let n = {
        use std::io::Read;
        let mut f = fs::File::open(path).map_err(|e| BagError::io(path, e))?;
        let mut n = 0;
        while n < head.len() {
            match f.read(&mut head[n..]) {
                Ok(0) => break,
                Ok(k) => n += k,
                Err(e) => return Err(BagError::io(path, e)),
            }
        }
        n
    };
    if n >= 8 && &head[..8] == MCAP_MAGIC {
        return Ok(StorageKind::Mcap);
    }
    if n >= 16 && &head[..16] == SQLITE_MAGIC {
        return Ok(StorageKind::Sqlite3);
    }
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    let reason = match ext {
        "mcap" | "db3" => format!("a .{ext} file without the {ext} magic bytes ({n} bytes read)"),
        "zstd" | "lz4" => {
            return Err(BagError::UnsupportedStorage {
                path: path.to_path_buf(),
                what: format!("file-compressed bag (.{ext}); decompress it first"),
            })
        }
        _ => "neither an MCAP nor an sqlite3 file, nor a folder with metadata.yaml".into(),
    };
    Err(BagError::NotABag {
        path: path.to_path_buf(),
        reason,
    })
}

struct Metadata {
    storage: StorageKind,
    files: Vec<PathBuf>,
    topics: Vec<TopicInfo>,
}

fn read_metadata_yaml(dir: &Path) -> Result<Metadata, BagError> {
    let mpath = dir.join("metadata.yaml");
    let text = match fs::read_to_string(&mpath) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(BagError::NotABag {
                path: dir.to_path_buf(),
                reason: "a folder without metadata.yaml".into(),
            })
        }
        Err(e) => return Err(BagError::io(mpath, e)),
    };
    let bad = |what: String| BagError::BadMetadata {
        path: mpath.clone(),
        what,
    };
    let doc: serde_norway::Value = serde_norway::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let info = doc
        .get("rosbag2_bagfile_information")
        .ok_or_else(|| bad("no rosbag2_bagfile_information".into()))?;
    let version = info
        .get("version")
        .and_then(|v| v.as_i64())
        .ok_or_else(|| bad("no integer version".into()))?;
    if version > MAX_METADATA_VERSION {
        return Err(BagError::UnsupportedStorage {
            path: mpath.clone(),
            what: format!(
                "metadata version {version} (this reader knows up to {MAX_METADATA_VERSION})"
            ),
        });
    }
    let storage = match info.get("storage_identifier").and_then(|v| v.as_str()) {
        Some("mcap") => StorageKind::Mcap,
        Some("sqlite3") => StorageKind::Sqlite3,
        Some(other) => {
            return Err(BagError::UnsupportedStorage {
                path: mpath.clone(),
                what: format!("storage_identifier '{other}' (mcap and sqlite3 are supported)"),
            })
        }
        None => return Err(bad("no storage_identifier".into())),
    };
    let compression = info
        .get("compression_format")
        .and_then(|v| v.as_str())
        .unwrap_or("");
    if !compression.is_empty() {
        return Err(BagError::UnsupportedStorage {
            path: mpath.clone(),
            what: format!("rosbag2 {compression} compression; decompress the bag first"),
        });
    }
    let files = metadata_files(dir, info).map_err(bad)?;
    let topics = metadata_topics(info).map_err(bad)?;
    Ok(Metadata {
        storage,
        files,
        topics,
    })
}

/// The storage files `relative_file_paths` lists, each checked to exist.
fn metadata_files(dir: &Path, info: &serde_norway::Value) -> Result<Vec<PathBuf>, String> {
    let rel = info
        .get("relative_file_paths")
        .and_then(|v| v.as_sequence())
        .ok_or("no relative_file_paths list")?;
    let mut files = Vec::new();
    for r in rel {
        let r = r.as_str().ok_or("relative_file_paths holds a non-string")?;
        let in_dir = dir.join(r);
        // Early rosbag2 versions stored paths relative to the bag's parent folder.
        let in_parent = dir.parent().map(|p| p.join(r));
        let file = if in_dir.is_file() {
            in_dir
        } else if let Some(p) = in_parent.filter(|p| p.is_file()) {
            p
        } else {
            return Err(format!("listed storage file '{r}' does not exist"));
        };
        files.push(file);
    }
    if files.is_empty() {
        return Err("relative_file_paths is empty".into());
    }

    Ok(files)
}

/// The topics `topics_with_message_count` lists (none when it is absent).
fn metadata_topics(info: &serde_norway::Value) -> Result<Vec<TopicInfo>, String> {
    let mut topics = Vec::new();
    if let Some(list) = info
        .get("topics_with_message_count")
        .and_then(|v| v.as_sequence())
    {
        for entry in list {
            let tm = entry
                .get("topic_metadata")
                .ok_or("topics_with_message_count entry without topic_metadata")?;
            let s = |key: &str| {
                tm.get(key)
                    .and_then(|v| v.as_str())
                    .unwrap_or("")
                    .to_string()
            };
            let name = s("name");
            if name.is_empty() {
                return Err("topic_metadata without name".into());
            }
            // Up to version 8 the QoS list is a YAML string; version 9 nests it as YAML.
            let qos = match tm.get("offered_qos_profiles") {
                Some(serde_norway::Value::String(s)) => s.clone(),
                Some(serde_norway::Value::Null) | None => String::new(),
                Some(v) => serde_norway::to_string(v).unwrap_or_default(),
            };
            let hash = s("type_description_hash");
            topics.push(TopicInfo {
                name,
                type_name: s("type"),
                serialization_format: s("serialization_format"),
                offered_qos_profiles: qos,
                type_hash: (!hash.is_empty()).then_some(hash),
                definition_encoding: None,
                definition: None,
                message_count: 0,
            });
        }
    }
    Ok(topics)
}

/// What one storage file holds.
struct FileContents {
    topics: Vec<TopicInfo>,
    messages: Vec<BagMessage>,
}

struct McapScan {
    schemas: HashMap<u16, (String, String, Vec<u8>)>,
    channels: BTreeMap<u16, mcap::records::Channel>,
    /// (channel id, log time, publish time, payload), in file order.
    messages: Vec<(u16, u64, u64, Vec<u8>)>,
}

impl McapScan {
    fn take(&mut self, rec: mcap::records::Record<'_>, path: &Path) -> Result<(), BagError> {
        use mcap::records::Record;
        match rec {
            Record::Schema { header, data } => {
                let entry = (header.name, header.encoding, data.into_owned());
                if let Some(old) = self.schemas.get(&header.id) {
                    if *old != entry {
                        return Err(corrupted(
                            path,
                            format!("schema {} redefined differently", header.id),
                        ));
                    }
                }
                self.schemas.insert(header.id, entry);
            }
            Record::Channel(c) => {
                if let Some(old) = self.channels.get(&c.id) {
                    if *old != c {
                        return Err(corrupted(
                            path,
                            format!("channel {} redefined differently", c.id),
                        ));
                    }
                }
                self.channels.insert(c.id, c);
            }
            Record::Unknown { opcode, .. } if opcode < 0x80 => {
                return Err(corrupted(
                    path,
                    format!("unknown record opcode 0x{opcode:02x} in a chunk"),
                ));
            }
            Record::Message { header, data } => {
                self.messages.push((
                    header.channel_id,
                    header.log_time,
                    header.publish_time,
                    data.into_owned(),
                ));
            }
            _ => {}
        }
        Ok(())
    }

    /// The topics (channels with their schemas) and messages of a scanned file.
    fn into_contents(self, path: &Path) -> Result<FileContents, BagError> {
        let mut topics = Vec::new();
        let mut by_channel: HashMap<u16, (String, String)> = HashMap::new();
        for c in self.channels.values() {
            let (type_name, enc, def) = if c.schema_id == 0 {
                (String::new(), None, None)
            } else {
                let Some((name, enc, data)) = self.schemas.get(&c.schema_id) else {
                    return Err(corrupted(
                        path,
                        format!(
                            "channel '{}' refers to missing schema {}",
                            c.topic, c.schema_id
                        ),
                    ));
                };
                (
                    name.clone(),
                    Some(enc.clone()),
                    Some(String::from_utf8_lossy(data).into_owned()),
                )
            };
            by_channel.insert(c.id, (c.topic.clone(), type_name.clone()));
            let hash = c
                .metadata
                .get("topic_type_hash")
                .filter(|h| !h.is_empty())
                .cloned();
            merge_topic(
                &mut topics,
                TopicInfo {
                    name: c.topic.clone(),
                    type_name,
                    serialization_format: c.message_encoding.clone(),
                    offered_qos_profiles: c
                        .metadata
                        .get("offered_qos_profiles")
                        .cloned()
                        .unwrap_or_default(),
                    type_hash: hash,
                    definition_encoding: enc,
                    definition: def,
                    message_count: 0,
                },
            );
        }
        let mut messages = Vec::with_capacity(self.messages.len());
        for (cid, log, publish, data) in self.messages {
            let Some((topic, type_name)) = by_channel.get(&cid) else {
                return Err(corrupted(
                    path,
                    format!("message on undefined channel {cid}"),
                ));
            };
            messages.push(BagMessage {
                topic: topic.clone(),
                type_name: type_name.clone(),
                log_time_ns: log,
                publish_time_ns: Some(publish),
                data,
            });
        }
        Ok(FileContents { topics, messages })
    }
}

fn corrupted(path: &Path, what: impl Into<String>) -> BagError {
    BagError::Corrupted {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

/// Largest uncompressed/compressed ratio believed for a chunk: a damaged size field must not
/// make the reader allocate more than this times the file's own bytes.
const MAX_CHUNK_RATIO: u64 = 4096;

/// A chunk's records, decompressed and checked against its size and CRC.
fn decompress_chunk(
    header: &mcap::records::ChunkHeader,
    data: &[u8],
    path: &Path,
) -> Result<Vec<u8>, BagError> {
    use std::io::Read;
    let size = header.uncompressed_size;
    let plausible = if header.compression.is_empty() {
        size == data.len() as u64
    } else {
        size <= (data.len() as u64).saturating_mul(MAX_CHUNK_RATIO) + (1 << 20)
    };
    if !plausible {
        return Err(corrupted(
            path,
            format!(
                "chunk declares {size} bytes uncompressed from {} bytes of '{}' data",
                data.len(),
                header.compression
            ),
        ));
    }
    let size = size as usize;
    let bad = |what: String| corrupted(path, format!("chunk ({}): {what}", header.compression));
    let out = match header.compression.as_str() {
        "" => data.to_vec(),
        "zstd" => zstd::bulk::decompress(data, size).map_err(|e| bad(e.to_string()))?,
        "lz4" => {
            let mut out = Vec::with_capacity(size);
            let dec = lz4::Decoder::new(data).map_err(|e| bad(e.to_string()))?;
            // One byte more than declared, to notice a stream longer than its header says.
            dec.take(size as u64 + 1)
                .read_to_end(&mut out)
                .map_err(|e| bad(e.to_string()))?;
            out
        }
        other => {
            return Err(BagError::UnsupportedStorage {
                path: path.to_path_buf(),
                what: format!("MCAP chunk compression '{other}'"),
            })
        }
    };
    if out.len() != size {
        return Err(bad(format!(
            "{} bytes decompressed, {size} declared",
            out.len()
        )));
    }
    // A CRC of 0 means "not computed" (rosbag2 writes none by default).
    if header.uncompressed_crc != 0 && crc32fast::hash(&out) != header.uncompressed_crc {
        return Err(bad("CRC mismatch".into()));
    }
    Ok(out)
}

fn read_mcap(path: &Path) -> Result<FileContents, BagError> {
    use mcap::records::Record;
    let buf = fs::read(path).map_err(|e| BagError::io(path, e))?;
    if buf.len() < MCAP_MAGIC.len() || &buf[..MCAP_MAGIC.len()] != MCAP_MAGIC {
        return Err(BagError::NotABag {
            path: path.to_path_buf(),
            reason: "no MCAP magic bytes at the start".into(),
        });
    }
    let mcap_err = |e: mcap::McapError| match e {
        mcap::McapError::UnsupportedCompression(c) => BagError::UnsupportedStorage {
            path: path.to_path_buf(),
            what: format!("MCAP chunk compression '{c}'"),
        },
        e => corrupted(path, e.to_string()),
    };
    let mut scan = McapScan {
        schemas: HashMap::new(),
        channels: BTreeMap::new(),
        messages: Vec::new(),
    };
    let mut saw_data_end = false;
    for rec in mcap::read::LinearReader::new(&buf).map_err(mcap_err)? {
        match rec.map_err(mcap_err)? {
            Record::Chunk { header, data } => {
                let records = decompress_chunk(&header, &data, path)?;
                // sans_magic bounds every record length by the buffer, unlike ChunkReader.
                for inner in mcap::read::LinearReader::sans_magic(&records) {
                    scan.take(inner.map_err(mcap_err)?, path)?;
                }
            }
            Record::DataEnd(_) => saw_data_end = true,
            // MCAP reserves opcodes below 0x80 for its own records (0x01..=0x0F so far); one
            // outside that set is far likelier a damaged opcode byte than a future record, and
            // skipping it would silently drop a chunk of messages.
            Record::Unknown { opcode, .. } if opcode < 0x80 => {
                return Err(corrupted(
                    path,
                    format!("unknown record opcode 0x{opcode:02x}"),
                ));
            }
            // The summary section only repeats and indexes what the data section holds.
            _ if saw_data_end => {}
            other => scan.take(other, path)?,
        }
    }
    if !saw_data_end {
        return Err(corrupted(path, "no DataEnd record (file cut short?)"));
    }

    scan.into_contents(path)
}

fn read_sqlite(path: &Path) -> Result<FileContents, BagError> {
    let conn = open_sqlite(path)?;
    let db_err = |e: rusqlite::Error| corrupted(path, e.to_string());
    let columns = |table: &str| sqlite_columns(&conn, table).map_err(db_err);
    let topic_cols = columns("topics")?;
    let message_cols = columns("messages")?;
    for (table, cols, need) in [
        (
            "topics",
            &topic_cols,
            &["id", "name", "type", "serialization_format"][..],
        ),
        (
            "messages",
            &message_cols,
            &["topic_id", "timestamp", "data"][..],
        ),
    ] {
        if let Some(missing) = need.iter().find(|c| !cols.iter().any(|x| x == *c)) {
            return Err(BagError::NotABag {
                path: path.to_path_buf(),
                reason: format!("sqlite3 file without rosbag2 table {table}.{missing}"),
            });
        }
    }
    let definitions = if columns("message_definitions")?.is_empty() {
        HashMap::new()
    } else {
        sqlite_definitions(&conn).map_err(db_err)?
    };
    let (topics, by_id) = sqlite_topics(&conn, &topic_cols, &definitions).map_err(db_err)?;
    let messages = sqlite_messages(&conn, &by_id, path)?;
    Ok(FileContents { topics, messages })
}

/// The bag file opened read-only, after a sniff (sqlite would happily treat an empty file as an
/// empty database) and sqlite's own quick check.
fn open_sqlite(path: &Path) -> Result<rusqlite::Connection, BagError> {
    use rusqlite::{Connection, OpenFlags};
    if sniff_storage(path)? != StorageKind::Sqlite3 {
        return Err(BagError::NotABag {
            path: path.to_path_buf(),
            reason: "not an sqlite3 file".into(),
        });
    }
    let db_err = |e: rusqlite::Error| corrupted(path, e.to_string());
    let conn = Connection::open_with_flags(
        path,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(db_err)?;
    let check: String = conn
        .query_row("PRAGMA quick_check", [], |r| r.get(0))
        .map_err(db_err)?;
    if check != "ok" {
        return Err(corrupted(path, format!("sqlite quick_check: {check}")));
    }
    Ok(conn)
}

/// The column names of `table` (none when there is no such table).
fn sqlite_columns(conn: &rusqlite::Connection, table: &str) -> rusqlite::Result<Vec<String>> {
    let mut st = conn.prepare(&format!("PRAGMA table_info({table})"))?;
    let names = st
        .query_map([], |r| r.get::<_, String>(1))?
        .collect::<Result<Vec<_>, _>>()?;
    Ok(names)
}

/// `message_definitions`: type name -> (encoding, definition).
fn sqlite_definitions(
    conn: &rusqlite::Connection,
) -> rusqlite::Result<HashMap<String, (String, String)>> {
    let mut definitions = HashMap::new();
    let mut st = conn.prepare(
        "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions",
    )?;
    let rows = st.query_map([], |r| {
        Ok((
            r.get::<_, String>(0)?,
            r.get::<_, String>(1)?,
            r.get::<_, String>(2)?,
        ))
    })?;
    for row in rows {
        let (t, enc, def) = row?;
        definitions.insert(t, (enc, def));
    }
    Ok(definitions)
}

/// Topic id -> (topic name, type name).
type TopicIds = HashMap<i64, (String, String)>;

/// The `topics` table (with the optional columns of newer rosbag2 versions where there are
/// any), and the topic of each id.
fn sqlite_topics(
    conn: &rusqlite::Connection,
    topic_cols: &[String],
    definitions: &HashMap<String, (String, String)>,
) -> rusqlite::Result<(Vec<TopicInfo>, TopicIds)> {
    let has = |c: &str| topic_cols.iter().any(|x| x == c);
    let qos_col = if has("offered_qos_profiles") {
        "offered_qos_profiles"
    } else {
        "''"
    };
    let hash_col = if has("type_description_hash") {
        "type_description_hash"
    } else {
        "''"
    };
    let mut topics = Vec::new();
    let mut by_id = TopicIds::new();
    let sql = format!(
        "SELECT id, name, type, serialization_format, {qos_col}, {hash_col} FROM topics ORDER BY id"
    );
    let mut st = conn.prepare(&sql)?;
    let rows = st.query_map([], |r| {
        Ok((
            r.get::<_, i64>(0)?,
            r.get::<_, String>(1)?,
            r.get::<_, String>(2)?,
            r.get::<_, String>(3)?,
            r.get::<_, Option<String>>(4)?.unwrap_or_default(),
            r.get::<_, Option<String>>(5)?.unwrap_or_default(),
        ))
    })?;
    for row in rows {
        let (id, name, type_name, fmt, qos, hash) = row?;
        let def = definitions.get(&type_name).filter(|(_, d)| !d.is_empty());
        by_id.insert(id, (name.clone(), type_name.clone()));
        merge_topic(
            &mut topics,
            TopicInfo {
                name,
                type_name,
                serialization_format: fmt,
                offered_qos_profiles: qos,
                type_hash: (!hash.is_empty()).then_some(hash),
                definition_encoding: def.map(|(e, _)| e.clone()),
                definition: def.map(|(_, d)| d.clone()),
                message_count: 0,
            },
        );
    }
    Ok((topics, by_id))
}

/// The `messages` table in log-time order; a message of an unknown topic or with a negative
/// stamp is an error.
fn sqlite_messages(
    conn: &rusqlite::Connection,
    by_id: &TopicIds,
    path: &Path,
) -> Result<Vec<BagMessage>, BagError> {
    let db_err = |e: rusqlite::Error| corrupted(path, e.to_string());
    let mut messages = Vec::new();
    let mut st = conn
        .prepare("SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id")
        .map_err(db_err)?;
    let rows = st
        .query_map([], |r| {
            Ok((
                r.get::<_, i64>(0)?,
                r.get::<_, i64>(1)?,
                r.get::<_, Vec<u8>>(2)?,
            ))
        })
        .map_err(db_err)?;
    for row in rows {
        let (tid, ts, data) = row.map_err(db_err)?;
        let Some((topic, type_name)) = by_id.get(&tid) else {
            return Err(corrupted(
                path,
                format!("message with unknown topic_id {tid}"),
            ));
        };
        let log_time_ns = u64::try_from(ts)
            .map_err(|_| corrupted(path, format!("negative timestamp {ts} on '{topic}'")))?;
        messages.push(BagMessage {
            topic: topic.clone(),
            type_name: type_name.clone(),
            log_time_ns,
            publish_time_ns: None,
            data,
        });
    }
    Ok(messages)
}
