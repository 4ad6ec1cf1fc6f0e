//! `cloth_replay record` and `cloth_replay play`: skeleton input between live DDS and bags,
//! without the ROS CLI.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::bag::{
    BagError, BagMessage, BagReader, BagWriter, Compression, QosProfile, TopicId, TopicSpec,
    WriterOptions,
};
use crate::ros::args::{NameResolver, RosArgs};
use crate::ros::dds::qos;
use crate::ros::msgs::cloth_sim::Skeleton;
use crate::ros::msgs::tf2_msgs::TFMessage;
use crate::ros::msgs::{from_cdr_bytes, to_cdr_bytes, CdrError, RosMessage};

/// Why a recording or a playback failed.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The bag could not be read or written.
    #[error(transparent)]
    Bag(#[from] BagError),
    /// DDS refused a part (the text names it).
    #[error("{0}")]
    Dds(String),
    /// A name or the DDS environment was refused.
    #[error(transparent)]
    Setup(Box<dyn std::error::Error + Send + Sync>),
    /// A message of the bag does not decode.
    #[error("{context}")]
    Decode {
        /// Which message.
        context: String,
        /// Why.
        #[source]
        source: CdrError,
    },
    /// Nothing in the bag to play.
    #[error("{}: no /tf, /tf_static or skeleton messages to play", .0.display())]
    NothingToPlay(PathBuf),
    /// Stopped by a signal (what was done is kept).
    #[error("interrupted")]
    Interrupted,
}

fn setup(e: impl std::error::Error + Send + Sync + 'static) -> LiveError {
    LiveError::Setup(Box::new(e))
}

/// What is recorded or played on one topic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `/tf`.
    Tf,
    /// `/tf_static`.
    TfStatic,
    /// `cloth_sim/msg/Skeleton`.
    Skeleton,
}

impl Kind {
    /// By the rule in --help: `.../tf`, `.../tf_static`, anything else a Skeleton.
    pub fn of(topic: &str) -> Kind {
        match topic.rsplit('/').next() {
            Some("tf") => Kind::Tf,
            Some("tf_static") => Kind::TfStatic,
            _ => Kind::Skeleton,
        }
    }

    /// A bag topic's kind, if it is one we play.
    fn of_bag_topic(name: &str, type_name: &str) -> Option<Kind> {
        match type_name.replace("/msg/", "/").as_str() {
            "tf2_msgs/TFMessage" if name.ends_with("tf_static") => Some(Kind::TfStatic),
            "tf2_msgs/TFMessage" => Some(Kind::Tf),
            "cloth_sim/Skeleton" => Some(Kind::Skeleton),
            _ => None,
        }
    }

    fn type_name(self) -> &'static str {
        match self {
            Kind::Skeleton => Skeleton::TYPE_NAME,
            _ => TFMessage::TYPE_NAME,
        }
    }

    fn definition(self) -> &'static str {
        match self {
            Kind::Skeleton => Skeleton::definition(),
            _ => TFMessage::definition(),
        }
    }

    fn dds_qos(self) -> ros2_client::QosProfile {
        match self {
            Kind::Tf => qos::tf(),
            Kind::TfStatic => qos::tf_static(),
            Kind::Skeleton => qos::reliable(10),
        }
    }

    /// What the recorder subscribes with: tf2's QoS by default (reliable; `/tf_static`
    /// reliable transient local, published once and due to a late recorder too), as README
    /// says. `--best-effort` for the streams: it never holds a publisher's send window open.
    fn record_qos(self, best_effort: bool) -> ros2_client::QosProfile {
        match self {
            Kind::TfStatic => qos::tf_static(),
            _ if best_effort => {
                qos::sensor_data().history(ros2_client::qos::History::KeepLast { depth: 1000 })
            }
            _ => self.dds_qos(),
        }
    }

    fn bag_qos(self) -> QosProfile {
        match self {
            Kind::Tf => QosProfile::reliable(100),
            Kind::TfStatic => QosProfile::transient_local(100),
            Kind::Skeleton => QosProfile::reliable(10),
        }
    }
}

/// A node for `record`/`play`, named `cloth_replay_<mode>` unless `-r __node:=` says otherwise.
fn dds_node(
    ros: &RosArgs,
    mode: &str,
) -> Result<(ros2_client::Context, ros2_client::Node, NameResolver), LiveError> {
    use crate::ros::dds::context::context_from_env;
    let name = format!("cloth_replay_{mode}");
    let resolver = NameResolver::new(&name, "/", ros).map_err(setup)?;
    let (context, settings) = context_from_env().map_err(setup)?;
    if let Some(p) = settings.ignored_static_peers {
        log::warn!("ROS_STATIC_PEERS={p} is ignored (not supported by RustDDS)");
    }
    let node = context
        .new_node(
            ros2_client::NodeName::new(resolver.namespace(), resolver.node_name())
                .map_err(|e| LiveError::Dds(format!("node name: {e:?}")))?,
            crate::ros::dds::parameters::node_options(),
        )
        .map_err(|e| LiveError::Dds(format!("creating the DDS node: {e:?}")))?;
    Ok((context, node, resolver))
}

fn dds_topic(
    node: &ros2_client::Node,
    name: &str,
    kind: Kind,
) -> Result<rustdds::Topic, LiveError> {
    let ros_name = crate::ros::dds::names::absolute(name).map_err(setup)?;
    let type_name = match kind {
        Kind::Skeleton => Skeleton::message_type_name(),
        _ => TFMessage::message_type_name(),
    };
    node.create_topic(&ros_name, type_name, &kind.dds_qos())
        .map_err(|e| LiveError::Dds(format!("topic {name}: {e:?}")))
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

// ---------------------------------------------------------------------------------------
// record

/// `cloth_replay record`'s options.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordOptions {
    /// The output bag.
    pub output: PathBuf,
    /// Stop after this many seconds.
    pub duration: Option<f64>,
    /// Stop after this many messages.
    pub max_messages: Option<u64>,
    /// Topics to record (empty: `/tf`, `/tf_static`, `skeleton`).
    pub topics: Vec<String>,
    /// Chunk compression.
    pub compression: Compression,
    /// Subscribe the streams best effort.
    pub best_effort: bool,
}

/// One recorded topic: its bag topic and its reader.
struct Recorded {
    id: TopicId,
    reader: Reader,
}

enum Reader {
    Tf(ros2_client::Subscription<TFMessage>),
    Skeleton(ros2_client::Subscription<Skeleton>),
}

impl Reader {
    /// The next message as CDR (`Ok(None)`: nothing waiting; unencodable ones skipped).
    fn take(&self) -> Result<Option<Option<Vec<u8>>>, String> {
        let taken = match self {
            Reader::Skeleton(s) => s.take().map(|m| m.map(|(m, _)| to_cdr_bytes(&m).ok())),
            Reader::Tf(s) => s.take().map(|m| m.map(|(m, _)| to_cdr_bytes(&m).ok())),
        };
        taken.map_err(|e| match self {
            Reader::Skeleton(_) => format!("reading skeleton: {e:?}"),
            Reader::Tf(_) => format!("reading tf: {e:?}"),
        })
    }
}

/// Records live DDS into a bag until `stop`, the duration or the message count.
pub fn record(ros: &RosArgs, opts: &RecordOptions, stop: &AtomicBool) -> Result<(), LiveError> {
    let mut names = opts.topics.clone();
    if names.is_empty() {
        names = vec!["/tf".into(), "/tf_static".into(), "skeleton".into()];
    }
    let (_context, mut node, resolver) = dds_node(ros, "record")?;
    // Fail on an unwritable output before subscribing.
    let mut writer = BagWriter::create(
        &opts.output,
        WriterOptions {
            compression: opts.compression,
            ..Default::default()
        },
    )?;
    let (recs, seen) = subscribe_recorded(&mut node, &resolver, &mut writer, &names, opts)?;
    eprintln!(
        "cloth_replay record: recording {} into {} (Ctrl-C to stop)",
        seen.join(", "),
        opts.output.display()
    );
    drain_into(&recs, &mut writer, opts, stop)?;
    // An interrupt ends a recording normally: what was received is kept.
    let s = writer.finish()?;
    eprintln!(
        "cloth_replay record: {} messages ({}) into {}",
        s.message_count,
        s.topics
            .iter()
            .map(|(t, n)| format!("{t} {n}"))
            .collect::<Vec<_>>()
            .join(", "),
        s.path.display()
    );
    Ok(())
}

/// A bag topic and a reader per distinct resolved name.
fn subscribe_recorded(
    node: &mut ros2_client::Node,
    resolver: &NameResolver,
    writer: &mut BagWriter,
    names: &[String],
    opts: &RecordOptions,
) -> Result<(Vec<Recorded>, Vec<String>), LiveError> {
    let mut recs = Vec::new();
    let mut seen: Vec<String> = Vec::new();
    for n in names {
        let full = resolver
            .resolve_topic(n)
            .map_err(|e| LiveError::Dds(format!("topic {n}: {e}")))?;
        if seen.contains(&full) {
            continue;
        }
        seen.push(full.clone());
        let kind = Kind::of(&full);
        let spec = TopicSpec::new(&full, kind.type_name(), kind.definition(), kind.bag_qos());
        let id = writer.add_topic(&spec)?;
        let topic = dds_topic(node, &full, kind)?;
        let qos = Some(kind.record_qos(opts.best_effort));
        let failed = |e| LiveError::Dds(format!("subscribing {full}: {e:?}"));
        let reader = match kind {
            Kind::Skeleton => {
                Reader::Skeleton(node.create_subscription(&topic, qos).map_err(failed)?)
            }
            _ => Reader::Tf(node.create_subscription(&topic, qos).map_err(failed)?),
        };
        recs.push(Recorded { id, reader });
    }
    Ok((recs, seen))
}

/// Writes what arrives, stamped with its receive time, until a stop condition.
fn drain_into(
    recs: &[Recorded],
    writer: &mut BagWriter,
    opts: &RecordOptions,
    stop: &AtomicBool,
) -> Result<(), LiveError> {
    let start = Instant::now();
    let mut count = 0u64;
    let mut last_log = Instant::now();
    loop {
        if stop.load(Ordering::SeqCst)
            || opts
                .duration
                .is_some_and(|d| start.elapsed().as_secs_f64() >= d)
        {
            return Ok(());
        }
        let mut got = false;
        for r in recs {
            // Drain what has arrived, a bounded batch per topic per pass.
            for _ in 0..256 {
                let bytes = match r.reader.take() {
                    Ok(Some(bytes)) => bytes,
                    Ok(None) => break,
                    Err(e) => {
                        log::warn!("{e}");
                        break;
                    }
                };
                let Some(bytes) = bytes else { continue };
                let t = now_ns();
                writer.write(r.id, t, t, &bytes)?;
                count += 1;
                got = true;
                if opts.max_messages.is_some_and(|m| count >= m) {
                    return Ok(());
                }
            }
        }
        if last_log.elapsed() > Duration::from_secs(5) {
            last_log = Instant::now();
            eprintln!("cloth_replay record: {count} messages");
        }
        if !got {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

// ---------------------------------------------------------------------------------------
// play

/// `cloth_replay play`'s options.
#[derive(Clone, Debug, PartialEq)]
pub struct PlayOptions {
    /// The bag.
    pub bag: PathBuf,
    /// Playback speed factor.
    pub rate: f64,
    /// Start again at the end.
    pub looping: bool,
    /// Seconds to wait after the subscriber wait, for discovery.
    pub delay: f64,
    /// Stop after this many wall seconds.
    pub duration: Option<f64>,
    /// First wait up to this many seconds for a subscriber to match.
    pub wait_for_subscriber: Option<f64>,
}

/// A decoded message of the bag, by its bag topic.
enum Msg {
    Tf(String, TFMessage),
    Skel(String, Skeleton),
}

/// The publishers of the played topics, by bag topic name.
#[derive(Default)]
struct Players {
    tf: BTreeMap<String, ros2_client::Publisher<TFMessage>>,
    skeleton: BTreeMap<String, ros2_client::Publisher<Skeleton>>,
    /// `bag name -> published name`, for the log.
    played: Vec<String>,
}

impl Players {
    fn matched(&self, node: &ros2_client::Node) -> bool {
        self.tf.values().any(|p| p.get_subscription_count(node) > 0)
            || self
                .skeleton
                .values()
                .any(|p| p.get_subscription_count(node) > 0)
    }

    fn publish(&self, m: &Msg) -> bool {
        match m {
            Msg::Tf(topic, v) => self.tf[topic].publish(v.clone()).is_ok(),
            Msg::Skel(topic, v) => self.skeleton[topic].publish(v.clone()).is_ok(),
        }
    }
}

/// Plays a bag's input topics on live DDS at their recorded spacing.
pub fn play(ros: &RosArgs, opts: &PlayOptions, stop: &AtomicBool) -> Result<(), LiveError> {
    let bag = BagReader::open(&opts.bag)?;
    let (_context, mut node, resolver) = dds_node(ros, "play")?;
    let players = advertise_played(&mut node, &resolver, &bag)?;
    if players.played.is_empty() {
        return Err(LiveError::NothingToPlay(opts.bag.clone()));
    }
    let msgs = decode_all(&bag, &players)?;
    eprintln!(
        "cloth_replay play: {} messages ({}) at {}x{}",
        msgs.len(),
        players.played.join(", "),
        opts.rate,
        if opts.looping { ", looping" } else { "" }
    );
    let start = Instant::now();
    let deadline = opts.duration.map(|d| start + Duration::from_secs_f64(d));
    let sleep_until = |t: Instant| -> bool {
        // Sleeps in slices so a stop or the deadline is noticed; false to stop.
        loop {
            if stop.load(Ordering::SeqCst) || deadline.is_some_and(|d| Instant::now() >= d) {
                return false;
            }
            let now = Instant::now();
            if now >= t {
                return true;
            }
            std::thread::sleep((t - now).min(Duration::from_millis(20)));
        }
    };
    // The spinner keeps the node's view of matched subscribers up to date.
    let spinner = node
        .spinner()
        .map_err(|e| LiveError::Dds(format!("starting the DDS spinner: {e:?}")))?;
    std::thread::spawn(move || {
        let _ = futures::executor::block_on(spinner.spin());
    });
    if let Some(w) = opts.wait_for_subscriber {
        if !wait_for_subscriber(&node, &players, w, stop) {
            return Ok(());
        }
    }
    if !sleep_until(Instant::now() + Duration::from_secs_f64(opts.delay)) {
        return Ok(());
    }
    let (published, failed) = play_messages(&msgs, &players, opts, &sleep_until);
    // Reliable writers need a moment to deliver (and repair) the last samples before the
    // participant goes away; a debug build on a loaded machine lags by some 0.5 s.
    std::thread::sleep(Duration::from_millis(1500));
    drop(node);
    eprintln!("cloth_replay play: published {published} messages ({failed} failed)");
    if stop.load(Ordering::SeqCst) {
        return Err(LiveError::Interrupted);
    }
    Ok(())
}

/// A publisher per input topic of the bag, on its (remapped) name.
fn advertise_played(
    node: &mut ros2_client::Node,
    resolver: &NameResolver,
    bag: &BagReader,
) -> Result<Players, LiveError> {
    // Input topics as the bag names them, played on their (remapped) names.
    let wanted = ["/tf", "/tf_static", "/skeleton"];
    let mut players = Players::default();
    for t in bag.topics() {
        let Some(kind) = Kind::of_bag_topic(&t.name, &t.type_name) else {
            continue;
        };
        if !wanted.contains(&t.name.as_str()) && !t.name.ends_with("/skeleton") {
            continue;
        }
        let out = resolver
            .resolve_topic(&t.name)
            .map_err(|e| LiveError::Dds(format!("topic {}: {e}", t.name)))?;
        let topic = dds_topic(node, &out, kind)?;
        let qos = Some(kind.dds_qos());
        let failed = |e| LiveError::Dds(format!("publishing {out}: {e:?}"));
        match kind {
            Kind::Skeleton => {
                let p = node.create_publisher(&topic, qos).map_err(failed)?;
                players.skeleton.insert(t.name.clone(), p);
            }
            _ => {
                let p = node.create_publisher(&topic, qos).map_err(failed)?;
                players.tf.insert(t.name.clone(), p);
            }
        }
        players.played.push(format!("{} -> {out}", t.name));
    }
    Ok(players)
}

/// Decodes everything first: a bad message is reported before anything is published.
fn decode_all(bag: &BagReader, players: &Players) -> Result<Vec<(u64, Msg)>, LiveError> {
    let mut msgs = Vec::new();
    for m in bag.messages() {
        if players.tf.contains_key(&m.topic) {
            msgs.push((m.log_time_ns, Msg::Tf(m.topic.clone(), decoded(m)?)));
        } else if players.skeleton.contains_key(&m.topic) {
            msgs.push((m.log_time_ns, Msg::Skel(m.topic.clone(), decoded(m)?)));
        }
    }
    Ok(msgs)
}

fn decoded<M: RosMessage>(m: &BagMessage) -> Result<M, LiveError> {
    from_cdr_bytes::<M>(&m.data).map_err(|source| LiveError::Decode {
        context: format!("{} at {} ns", m.topic, m.log_time_ns),
        source,
    })
}

/// Waits up to `seconds` for a subscriber; false when stopped meanwhile.
fn wait_for_subscriber(
    node: &ros2_client::Node,
    players: &Players,
    seconds: f64,
    stop: &AtomicBool,
) -> bool {
    let until = Instant::now() + Duration::from_secs_f64(seconds);
    while !players.matched(node) && Instant::now() < until {
        if stop.load(Ordering::SeqCst) {
            return false;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    if !players.matched(node) {
        log::warn!("no subscriber matched within {seconds} s; playing anyway");
    }
    true
}

/// Publishes the messages at their log-time spacing (in a loop with `--loop`); returns the
/// counts published and failed.
fn play_messages(
    msgs: &[(u64, Msg)],
    players: &Players,
    opts: &PlayOptions,
    sleep_until: &dyn Fn(Instant) -> bool,
) -> (u64, u64) {
    let (mut published, mut failed) = (0u64, 0u64);
    loop {
        let t0 = msgs.first().map_or(0, |m| m.0);
        let begin = Instant::now();
        for (log_ns, m) in msgs {
            let offset = (log_ns - t0) as f64 * 1e-9 / opts.rate;
            if !sleep_until(begin + Duration::from_secs_f64(offset)) {
                return (published, failed);
            }
            if players.publish(m) {
                published += 1;
            } else {
                failed += 1;
            }
        }
        if !opts.looping {
            return (published, failed);
        }
    }
}

/// Whether two paths name the same existing file.
pub fn same_path(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Proves a file can be made at `path` (its folder exists and is writable) without leaving one.
pub fn probe_writable(path: &Path) -> std::io::Result<()> {
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other("no file name"))?
        .to_string_lossy()
        .into_owned();
    let probe = path.with_file_name(format!(".{name}.probe-{}", std::process::id()));
    std::fs::write(&probe, b"")?;
    std::fs::remove_file(&probe)
}

/// Writes a file through a temporary name, so a reader never sees half of it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other("no file name"))?
        .to_string_lossy()
        .into_owned();
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    let r = std::fs::write(&tmp, bytes).and_then(|_| std::fs::rename(&tmp, path));
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r
}
