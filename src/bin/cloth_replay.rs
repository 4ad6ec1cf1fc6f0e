//! cloth_replay: the cloth simulation driven from a recorded rosbag2 bag, offline and
//! deterministic; plus `record` and `play` to move skeleton input between DDS and bags
//! without the ROS CLI. See `cloth_replay --help`.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{anyhow, Context as _, Result};
use cloth_sim::app::params::{self, NodeConfig};
use cloth_sim::app::replay::{
    replay, Progress, ReplayConfig, ReplayError, ReplayHooks, ReplayTopics, NODE_NAME,
};
use cloth_sim::bag::{BagReader, BagWriter, Compression, QosProfile, TopicSpec, WriterOptions};
use cloth_sim::ros::args::{NameResolver, RosArgs};
use cloth_sim::ros::msgs::cloth_sim::Skeleton;
use cloth_sim::ros::msgs::tf2_msgs::TFMessage;
use cloth_sim::ros::msgs::{from_cdr_bytes, to_cdr_bytes, RosMessage};
use cloth_sim::ros::param_file::collect_overrides;
use cloth_sim::skeleton::bvh::{BvhOptions, Units, UpAxis};

const HELP: &str = "\
cloth_replay: the cloth_sim simulation driven from a recorded rosbag2 bag

USAGE:
  cloth_replay INPUT --out OUTPUT [OPTIONS] [--ros-args ...]
  cloth_replay record --out BAG.mcap [--duration S] [TOPIC ...] [--ros-args ...]
  cloth_replay play BAG [--rate R] [--loop] [--wait-for-subscriber S] [--delay S]
                    [--duration S] [--ros-args ...]

REPLAY (offline, deterministic: the same input and parameters give byte-identical output)
  INPUT                 a rosbag2 folder (metadata.yaml) or a single .mcap or .db3 file holding
                        /tf and /tf_static (tf2_msgs/msg/TFMessage) and/or skeleton
                        (cloth_sim/msg/Skeleton)
  -o, --out OUTPUT      output bag: OUTPUT.mcap is a single MCAP file; any other name is a rosbag2
                        folder (OUTPUT/metadata.yaml + OUTPUT/OUTPUT_0.mcap). It holds
                        cloth/points, cloth/markers and /diagnostics for every frame, stamped
                        (and logged) at the frame's simulated time. Written to a temporary name
                        and renamed at the end: a failed or interrupted run leaves nothing.
  --summary-json FILE   write a JSON summary (frames, max_penetration_m, non_finite_events,
                        wall_s, realtime_factor, rejected samples per reason, resets, ...)
  --settle S            keep simulating S seconds on the last pose after the input ends [0]
  --compression C       chunk compression: none, zstd, lz4 [none]
  --progress            print a progress line on stderr (default: only on a terminal, for runs
                        longer than 2 s)
  --ros-args ...        the node's arguments: -p name:=value, --params-file FILE, -r from:=to,
                        -r __ns:=/NS, -r __node:=NAME. The node's parameters apply (sim.rate_hz,
                        integrator, cloth.*, collision.*, skeleton.source, skeleton.fixed_frame,
                        skeleton.preset, skeleton.frame_prefix, skeleton.frame_suffix, ...).
                        Topic names resolve as the node's (node cloth_sim): under __ns:=/NS the
                        input is /tf, /tf_static, /NS/skeleton and the output /NS/cloth/points,
                        /NS/cloth/markers, /diagnostics. With skeleton.source demo (the default)
                        a bag is read from /tf if it has any, else from skeleton.
                        INPUT may also be a BVH file (CLIP.bvh): one sample per frame of the
                        file, joints named by skeleton.preset (auto: the preset whose names the
                        file has; canonical, the default, falls back to auto when the file
                        lacks its names).
  --bvh-units U         BVH length unit: auto, m, cm, inch, cmu (1/0.45 inch) [auto: the unit
                        that makes the rest skeleton closest to 1.7 m tall]
  --bvh-up A            BVH up axis: y (Y up, Z forward) or z (Z up, Y forward) [y]
  --bvh-scale F         scale the performer by F about the ground under the root [1]
  --bvh-mirror          mirror the motion left to right

RECORD (live DDS -> MCAP bag; ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE from the environment)
  --out BAG             output bag (.mcap file or rosbag2 folder, as above)
  --duration S          stop after S seconds (default: until Ctrl-C / SIGTERM)
  --max-messages N      stop after N messages
  --compression C       chunk compression: none, zstd, lz4 [none]
  --best-effort         subscribe /tf and skeleton best effort (default: reliable, tf2's QoS;
                        /tf_static is always reliable transient local, as tf2's listener)
  TOPIC ...             topics to record [/tf /tf_static skeleton]; a name ending in tf or
                        tf_static is tf2_msgs/msg/TFMessage, any other cloth_sim/msg/Skeleton.
                        Log time is the receive time, as ros2 bag record writes it.

PLAY (MCAP/sqlite3 bag -> live DDS)
  BAG                   a bag as for INPUT; its /tf, /tf_static and skeleton messages are
                        published on those topics (remappable with -r) at their recorded log-time
                        spacing. Stamps are not rewritten (as ros2 bag play).
  --rate R              playback speed factor [1.0]
  --loop                start again at the end (until Ctrl-C, or --duration)
  --wait-for-subscriber S  first wait up to S seconds for a subscriber to match
  --delay S             then wait S seconds more, for discovery [0.5]
  --duration S          stop after S wall seconds

  -h, --help            this text

EXIT STATUS: 0 on success; 1 with a one-line reason on bad input, unreadable bags or
unwritable output; 2 on a bad command line; 130 when interrupted (no output left behind).
";

/// A failure with its exit code.
struct Failure {
    code: u8,
    error: anyhow::Error,
}

impl From<anyhow::Error> for Failure {
    fn from(error: anyhow::Error) -> Self {
        Failure { code: 1, error }
    }
}

fn usage(msg: impl std::fmt::Display) -> Failure {
    Failure {
        code: 2,
        error: anyhow!("{msg} (see cloth_replay --help)"),
    }
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(
        env_logger::Env::default().default_filter_or("warn,rustdds=off,ros2_client=off"),
    )
    .format_timestamp(None)
    .init();
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            // One line: the error and its causes.
            let line = format!("{:#}", f.error).replace('\n', " ");
            eprintln!("cloth_replay: {line}");
            ExitCode::from(f.code)
        }
    }
}

fn run() -> Result<(), Failure> {
    let (ros, rest) = RosArgs::parse(std::env::args().skip(1)).map_err(usage)?;
    for w in &ros.warnings {
        log::warn!("{w}");
    }
    if rest.iter().any(|a| a == "-h" || a == "--help") || rest.is_empty() {
        print!("{HELP}");
        if rest.is_empty() {
            return Err(usage("missing INPUT"));
        }
        return Ok(());
    }
    let stop = stop_flag().map_err(Failure::from)?;
    match rest[0].as_str() {
        "record" => record(&ros, &rest[1..], stop),
        "play" => play(&ros, &rest[1..], stop),
        _ => replay_cmd(&ros, &rest, stop),
    }
}

/// Set on SIGINT or SIGTERM. Registered before any output exists, so an interrupt always
/// reaches code that removes the temporary output.
fn stop_flag() -> Result<&'static AtomicBool> {
    use tokio::signal::unix::{signal, SignalKind};
    static STOP: AtomicBool = AtomicBool::new(false);
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("signal handling")?;
    let (mut int, mut term) = rt
        .block_on(async {
            Ok::<_, std::io::Error>((
                signal(SignalKind::interrupt())?,
                signal(SignalKind::terminate())?,
            ))
        })
        .context("signal handling")?;
    std::thread::spawn(move || {
        rt.block_on(async {
            tokio::select! {
                _ = int.recv() => {}
                _ = term.recv() => {}
            }
        });
        STOP.store(true, Ordering::SeqCst);
    });
    Ok(&STOP)
}

/// Splits `--flag value` / `--flag=value` options from positionals.
struct Opts {
    args: Vec<String>,
    i: usize,
}

impl Opts {
    fn new(args: &[String]) -> Self {
        Opts {
            args: args.to_vec(),
            i: 0,
        }
    }

    /// Next item: `Ok(Some((flag, inline value)))` for an option, or a positional.
    fn next(&mut self) -> Option<(String, Option<String>)> {
        let a = self.args.get(self.i)?.clone();
        self.i += 1;
        if a.starts_with("--") {
            if let Some((f, v)) = a.split_once('=') {
                return Some((f.to_string(), Some(v.to_string())));
            }
        }
        Some((a, None))
    }

    fn value(&mut self, flag: &str, inline: Option<String>) -> Result<String, Failure> {
        if let Some(v) = inline {
            return Ok(v);
        }
        let v = self
            .args
            .get(self.i)
            .cloned()
            .ok_or_else(|| usage(format!("{flag} needs a value")))?;
        self.i += 1;
        Ok(v)
    }

    fn number(&mut self, flag: &str, inline: Option<String>, min: f64) -> Result<f64, Failure> {
        let v = self.value(flag, inline)?;
        match v.parse::<f64>() {
            Ok(x) if x.is_finite() && x >= min => Ok(x),
            _ => Err(usage(format!(
                "{flag} {v}: expected a number of at least {min}"
            ))),
        }
    }
}

fn parse_compression(c: &str) -> Result<Compression, Failure> {
    match c {
        "none" => Ok(Compression::None),
        "zstd" => Ok(Compression::Zstd),
        "lz4" => Ok(Compression::Lz4),
        c => Err(usage(format!(
            "--compression {c}: expected none, zstd or lz4"
        ))),
    }
}

fn is_flag(s: &str) -> bool {
    s.starts_with('-') && s.len() > 1
}

// ---------------------------------------------------------------------------------------
// The node's parameters: the node's own table (app::params), applied as the node applies it.

fn node_config(ros: &RosArgs, resolver: &NameResolver) -> Result<NodeConfig, Failure> {
    let overrides = collect_overrides(ros, NODE_NAME, &resolver.fully_qualified_node_name())
        .map_err(|e| anyhow!(e))?;
    let mut store = params::store().map_err(|e| anyhow!(e))?;
    let unknown = params::apply_startup(&mut store, overrides.into_iter().collect())
        .map_err(|e| anyhow!(e))?;
    for name in unknown {
        log::warn!("parameter '{name}' is not declared by {NODE_NAME}; ignored");
    }
    Ok(params::node_config(store.values()).map_err(|e| anyhow!(e))?)
}

// ---------------------------------------------------------------------------------------
// replay

fn replay_cmd(ros: &RosArgs, args: &[String], stop: &'static AtomicBool) -> Result<(), Failure> {
    let mut o = Opts::new(args);
    let mut input: Option<PathBuf> = None;
    let mut output: Option<PathBuf> = None;
    let mut summary: Option<PathBuf> = None;
    let mut settle = 0.0;
    let mut progress = None;
    let mut compression = Compression::None;
    let (mut units, mut up) = (None, None);
    let mut bvh = BvhOptions::default();
    while let Some((a, inline)) = o.next() {
        match a.as_str() {
            "-o" | "--out" => output = Some(o.value(&a, inline)?.into()),
            "--bvh-units" => {
                let v = o.value(&a, inline)?;
                units = Some(Units::from_name(&v).ok_or_else(|| {
                    usage(format!("--bvh-units {v:?}: one of auto, m, cm, inch, cmu"))
                })?);
            }
            "--bvh-up" => {
                let v = o.value(&a, inline)?;
                up = Some(
                    UpAxis::from_name(&v)
                        .ok_or_else(|| usage(format!("--bvh-up {v:?}: one of y, z")))?,
                );
            }
            "--bvh-scale" => {
                bvh.scale = o.number(&a, inline, 0.01)?;
                if bvh.scale > 100.0 {
                    return Err(usage("--bvh-scale: at most 100"));
                }
            }
            "--bvh-mirror" => bvh.mirror = true,
            "--summary-json" => summary = Some(o.value(&a, inline)?.into()),
            "--settle" => settle = o.number(&a, inline, 0.0)?,
            "--progress" => progress = Some(true),
            "--no-progress" => progress = Some(false),
            "--compression" => compression = parse_compression(&o.value(&a, inline)?)?,
            f if is_flag(f) => return Err(usage(format!("unknown option {f}"))),
            _ if input.is_none() => input = Some(a.into()),
            _ => return Err(usage(format!("unexpected argument '{a}' (one INPUT only)"))),
        }
    }
    let input = input.ok_or_else(|| usage("missing INPUT"))?;
    let output = output.ok_or_else(|| usage("missing --out OUTPUT"))?;
    if settle > 3600.0 {
        return Err(usage("--settle: at most 3600 s"));
    }
    let resolver = NameResolver::new(NODE_NAME, "/", ros).map_err(|e| anyhow!(e))?;
    let node = node_config(ros, &resolver)?;
    let topics = ReplayTopics::resolve(&resolver, &node.skeleton.topic).map_err(|e| anyhow!(e))?;
    // The flags win over skeleton.bvh_units and skeleton.bvh_up.
    bvh.units = units.unwrap_or(node.skeleton.bvh.units);
    bvh.up = up.unwrap_or(node.skeleton.bvh.up);
    let config = ReplayConfig {
        driver: node.driver,
        skeleton: node.skeleton,
        texture: node.texture,
        topics,
        node_fqn: resolver.fully_qualified_node_name(),
        settle_s: settle,
        writer: WriterOptions {
            compression,
            ..Default::default()
        },
        bvh,
    };
    // Refuse to overwrite the input with the output.
    if same_path(&input, &output) {
        return Err(anyhow!("{}: the output would overwrite the input", output.display()).into());
    }
    // Every output path is checked before the work starts (the bag's own folder by the writer).
    if let Some(path) = &summary {
        probe_writable(path)
            .map_err(|e| anyhow!("--summary-json {}: cannot write there: {e}", path.display()))?;
    }
    let tty = std::io::stderr().is_terminal();
    let forced = progress == Some(true);
    let show = progress.unwrap_or(tty);
    let mut last_line = Instant::now();
    let mut printed = false;
    let mut on_progress = |p: &Progress| {
        if !show || (!forced && p.wall_s < 2.0) || last_line.elapsed() < Duration::from_secs(1) {
            return;
        }
        last_line = Instant::now();
        let pct = if p.total_s > 0.0 {
            100.0 * p.done_s / p.total_s
        } else {
            100.0
        };
        let rt = if p.wall_s > 0.0 {
            p.done_s / p.wall_s
        } else {
            0.0
        };
        let line = format!(
            "cloth_replay: {:.1}/{:.1} s of input ({pct:.0}%), {} frames, {rt:.0}x real time",
            p.done_s, p.total_s, p.frames
        );
        if tty {
            eprint!("\r{line}   ");
        } else {
            eprintln!("{line}");
        }
        printed = true;
    };
    let hooks = ReplayHooks {
        cancel: Some(stop),
        progress: Some(&mut on_progress),
    };
    let result = replay(&input, &output, &config, hooks);
    if printed && tty {
        eprintln!();
    }
    let s = match result {
        Ok(s) => s,
        Err(ReplayError::Cancelled) => {
            return Err(Failure {
                code: 130,
                error: anyhow!("interrupted; no output written"),
            })
        }
        Err(e) => return Err(anyhow!(e).into()),
    };
    let json = serde_json::to_string_pretty(&s).map_err(|e| anyhow!(e))?;
    if let Some(path) = summary {
        if let Err(e) = write_atomic(&path, json.as_bytes()) {
            // All or nothing: no output bag without its summary.
            let _ = std::fs::remove_file(&output).or_else(|_| std::fs::remove_dir_all(&output));
            return Err(anyhow!(
                "--summary-json {}: cannot write the summary: {e}",
                path.display()
            )
            .into());
        }
    }
    eprintln!(
        "cloth_replay: {} frames ({:.2} s simulated) into {} in {:.2} s ({:.1}x real time); \
         max penetration {:.4} m, {} non-finite events, {} samples rejected, {} resets",
        s.frames,
        s.sim_duration_s,
        output.display(),
        s.wall_s,
        s.realtime_factor,
        s.max_penetration_m,
        s.non_finite_events,
        s.samples_rejected,
        s.resets
    );
    Ok(())
}

fn same_path(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Proves a file can be made at `path` (its folder exists and is writable) without leaving one.
fn probe_writable(path: &Path) -> std::io::Result<()> {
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
fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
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

// ---------------------------------------------------------------------------------------
// record and play: live DDS

/// What is recorded or played on one topic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Tf,
    TfStatic,
    Skeleton,
}

impl Kind {
    /// By the rule in --help: `.../tf`, `.../tf_static`, anything else a Skeleton.
    fn of(topic: &str) -> Kind {
        match topic.rsplit('/').next() {
            Some("tf") => Kind::Tf,
            Some("tf_static") => Kind::TfStatic,
            _ => Kind::Skeleton,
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
        use cloth_sim::ros::dds::qos;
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
        use cloth_sim::ros::dds::qos;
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
) -> Result<(ros2_client::Context, ros2_client::Node, NameResolver), Failure> {
    use cloth_sim::ros::dds::context::context_from_env;
    let name = format!("cloth_replay_{mode}");
    let resolver = NameResolver::new(&name, "/", ros).map_err(|e| anyhow!(e))?;
    let (context, settings) = context_from_env().map_err(|e| anyhow!(e))?;
    if let Some(p) = settings.ignored_static_peers {
        log::warn!("ROS_STATIC_PEERS={p} is ignored (not supported by RustDDS)");
    }
    let node = context
        .new_node(
            ros2_client::NodeName::new(resolver.namespace(), resolver.node_name())
                .map_err(|e| anyhow!("node name: {e:?}"))?,
            cloth_sim::ros::dds::parameters::node_options(),
        )
        .map_err(|e| anyhow!("creating the DDS node: {e:?}"))?;
    Ok((context, node, resolver))
}

fn dds_topic(node: &ros2_client::Node, name: &str, kind: Kind) -> Result<rustdds::Topic, Failure> {
    let ros_name = cloth_sim::ros::dds::names::absolute(name).map_err(|e| anyhow!(e))?;
    let type_name = match kind {
        Kind::Skeleton => Skeleton::message_type_name(),
        _ => TFMessage::message_type_name(),
    };
    Ok(node
        .create_topic(&ros_name, type_name, &kind.dds_qos())
        .map_err(|e| anyhow!("topic {name}: {e:?}"))?)
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

fn record(ros: &RosArgs, args: &[String], stop: &'static AtomicBool) -> Result<(), Failure> {
    let mut o = Opts::new(args);
    let mut output: Option<PathBuf> = None;
    let mut duration: Option<f64> = None;
    let mut max_messages: Option<u64> = None;
    let mut names: Vec<String> = Vec::new();
    let mut compression = Compression::None;
    let mut best_effort = false;
    while let Some((a, inline)) = o.next() {
        match a.as_str() {
            "-o" | "--out" => output = Some(o.value(&a, inline)?.into()),
            "--compression" => compression = parse_compression(&o.value(&a, inline)?)?,
            "--best-effort" => best_effort = true,
            // The default now; still accepted.
            "--reliable" => best_effort = false,
            "--duration" => duration = Some(o.number(&a, inline, 0.0)?),
            "--max-messages" => max_messages = Some(o.number(&a, inline, 1.0)? as u64),
            f if is_flag(f) => return Err(usage(format!("record: unknown option {f}"))),
            _ => names.push(a),
        }
    }
    let output = output.ok_or_else(|| usage("record: missing --out BAG"))?;
    if names.is_empty() {
        names = vec!["/tf".into(), "/tf_static".into(), "skeleton".into()];
    }
    let (_context, mut node, resolver) = dds_node(ros, "record")?;
    // Fail on an unwritable output before subscribing.
    let mut writer = BagWriter::create(
        &output,
        WriterOptions {
            compression,
            ..Default::default()
        },
    )
    .map_err(|e| anyhow!(e))?;
    struct Rec {
        kind: Kind,
        id: cloth_sim::bag::TopicId,
        tf: Option<ros2_client::Subscription<TFMessage>>,
        skel: Option<ros2_client::Subscription<Skeleton>>,
    }
    let mut recs: Vec<Rec> = Vec::new();
    let mut seen = Vec::new();
    for n in &names {
        let full = resolver
            .resolve_topic(n)
            .map_err(|e| anyhow!("topic {n}: {e}"))?;
        if seen.contains(&full) {
            continue;
        }
        seen.push(full.clone());
        let kind = Kind::of(&full);
        let id = writer
            .add_topic(&TopicSpec::new(
                &full,
                kind.type_name(),
                kind.definition(),
                kind.bag_qos(),
            ))
            .map_err(|e| anyhow!(e))?;
        let topic = dds_topic(&node, &full, kind)?;
        let qos = Some(kind.record_qos(best_effort));
        let (tf, skel) = match kind {
            Kind::Skeleton => (
                None,
                Some(
                    node.create_subscription::<Skeleton>(&topic, qos)
                        .map_err(|e| anyhow!("subscribing {full}: {e:?}"))?,
                ),
            ),
            _ => (
                Some(
                    node.create_subscription::<TFMessage>(&topic, qos)
                        .map_err(|e| anyhow!("subscribing {full}: {e:?}"))?,
                ),
                None,
            ),
        };
        recs.push(Rec { kind, id, tf, skel });
    }
    let start = Instant::now();
    let mut count = 0u64;
    let mut last_log = Instant::now();
    eprintln!(
        "cloth_replay record: recording {} into {} (Ctrl-C to stop)",
        seen.join(", "),
        output.display()
    );
    'outer: loop {
        if stop.load(Ordering::SeqCst) {
            break;
        }
        if duration.is_some_and(|d| start.elapsed().as_secs_f64() >= d) {
            break;
        }
        let mut got = false;
        for r in &recs {
            // Drain what has arrived, a bounded batch per topic per pass.
            for _ in 0..256 {
                let bytes = match r.kind {
                    Kind::Skeleton => match r.skel.as_ref().expect("made").take() {
                        Ok(Some((m, _))) => to_cdr_bytes(&m).ok(),
                        Ok(None) => break,
                        Err(e) => {
                            log::warn!("reading skeleton: {e:?}");
                            break;
                        }
                    },
                    _ => match r.tf.as_ref().expect("made").take() {
                        Ok(Some((m, _))) => to_cdr_bytes(&m).ok(),
                        Ok(None) => break,
                        Err(e) => {
                            log::warn!("reading tf: {e:?}");
                            break;
                        }
                    },
                };
                let Some(bytes) = bytes else { continue };
                let t = now_ns();
                writer.write(r.id, t, t, &bytes).map_err(|e| anyhow!(e))?;
                count += 1;
                got = true;
                if max_messages.is_some_and(|m| count >= m) {
                    break 'outer;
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
    // An interrupt ends a recording normally: what was received is kept.
    let s = writer.finish().map_err(|e| anyhow!(e))?;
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

fn play(ros: &RosArgs, args: &[String], stop: &'static AtomicBool) -> Result<(), Failure> {
    let mut o = Opts::new(args);
    let mut bag_path: Option<PathBuf> = None;
    let mut rate = 1.0;
    let mut looping = false;
    let mut delay = 0.5;
    let mut duration: Option<f64> = None;
    let mut wait_sub: Option<f64> = None;
    while let Some((a, inline)) = o.next() {
        match a.as_str() {
            "--rate" | "-r" => rate = o.number(&a, inline, 1e-3)?,
            "--wait-for-subscriber" => wait_sub = Some(o.number(&a, inline, 0.0)?),
            "--loop" | "-l" => looping = true,
            "--delay" | "-d" => delay = o.number(&a, inline, 0.0)?,
            "--duration" => duration = Some(o.number(&a, inline, 0.0)?),
            f if is_flag(f) => return Err(usage(format!("play: unknown option {f}"))),
            _ if bag_path.is_none() => bag_path = Some(a.into()),
            _ => return Err(usage(format!("play: unexpected argument '{a}'"))),
        }
    }
    let bag_path = bag_path.ok_or_else(|| usage("play: missing BAG"))?;
    let bag = BagReader::open(&bag_path).map_err(|e| anyhow!(e))?;
    let (_context, mut node, resolver) = dds_node(ros, "play")?;
    // Input topics as the bag names them, played on their (remapped) names.
    let wanted = ["/tf", "/tf_static", "/skeleton"];
    let mut tf_pubs: BTreeMap<String, ros2_client::Publisher<TFMessage>> = BTreeMap::new();
    let mut skel_pubs: BTreeMap<String, ros2_client::Publisher<Skeleton>> = BTreeMap::new();
    let mut played = Vec::new();
    for t in bag.topics() {
        let kind = if t.type_name.replace("/msg/", "/") == "tf2_msgs/TFMessage" {
            if t.name.ends_with("tf_static") {
                Kind::TfStatic
            } else {
                Kind::Tf
            }
        } else if t.type_name.replace("/msg/", "/") == "cloth_sim/Skeleton" {
            Kind::Skeleton
        } else {
            continue;
        };
        if !wanted.contains(&t.name.as_str()) && !t.name.ends_with("/skeleton") {
            continue;
        }
        let out = resolver
            .resolve_topic(&t.name)
            .map_err(|e| anyhow!("topic {}: {e}", t.name))?;
        let topic = dds_topic(&node, &out, kind)?;
        let qos = Some(kind.dds_qos());
        match kind {
            Kind::Skeleton => {
                let p = node
                    .create_publisher::<Skeleton>(&topic, qos)
                    .map_err(|e| anyhow!("publishing {out}: {e:?}"))?;
                skel_pubs.insert(t.name.clone(), p);
            }
            _ => {
                let p = node
                    .create_publisher::<TFMessage>(&topic, qos)
                    .map_err(|e| anyhow!("publishing {out}: {e:?}"))?;
                tf_pubs.insert(t.name.clone(), p);
            }
        }
        played.push(format!("{} -> {out}", t.name));
    }
    if played.is_empty() {
        return Err(anyhow!(
            "{}: no /tf, /tf_static or skeleton messages to play",
            bag_path.display()
        )
        .into());
    }
    // Decode everything first: a bad message is reported before anything is published.
    enum Msg {
        Tf(String, TFMessage),
        Skel(String, Skeleton),
    }
    let mut msgs: Vec<(u64, Msg)> = Vec::new();
    for m in bag.messages() {
        if tf_pubs.contains_key(&m.topic) {
            let v = from_cdr_bytes::<TFMessage>(&m.data)
                .with_context(|| format!("{} at {} ns", m.topic, m.log_time_ns))?;
            msgs.push((m.log_time_ns, Msg::Tf(m.topic.clone(), v)));
        } else if skel_pubs.contains_key(&m.topic) {
            let v = from_cdr_bytes::<Skeleton>(&m.data)
                .with_context(|| format!("{} at {} ns", m.topic, m.log_time_ns))?;
            msgs.push((m.log_time_ns, Msg::Skel(m.topic.clone(), v)));
        }
    }
    eprintln!(
        "cloth_replay play: {} messages ({}) at {rate}x{}",
        msgs.len(),
        played.join(", "),
        if looping { ", looping" } else { "" }
    );
    let start = Instant::now();
    let deadline = duration.map(|d| start + Duration::from_secs_f64(d));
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
        .map_err(|e| anyhow!("starting the DDS spinner: {e:?}"))?;
    std::thread::spawn(move || {
        let _ = futures::executor::block_on(spinner.spin());
    });
    if let Some(w) = wait_sub {
        let until = Instant::now() + Duration::from_secs_f64(w);
        let matched = |node: &ros2_client::Node| {
            tf_pubs.values().any(|p| p.get_subscription_count(node) > 0)
                || skel_pubs
                    .values()
                    .any(|p| p.get_subscription_count(node) > 0)
        };
        while !matched(&node) && Instant::now() < until {
            if stop.load(Ordering::SeqCst) {
                return Ok(());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        if !matched(&node) {
            log::warn!("no subscriber matched within {w} s; playing anyway");
        }
    }
    if !sleep_until(Instant::now() + Duration::from_secs_f64(delay)) {
        return Ok(());
    }
    let mut published = 0u64;
    let mut failed = 0u64;
    'play: loop {
        let t0 = msgs.first().map_or(0, |m| m.0);
        let begin = Instant::now();
        for (log_ns, m) in &msgs {
            let offset = (log_ns - t0) as f64 * 1e-9 / rate;
            if !sleep_until(begin + Duration::from_secs_f64(offset)) {
                break 'play;
            }
            let ok = match m {
                Msg::Tf(topic, v) => tf_pubs[topic].publish(v.clone()).is_ok(),
                Msg::Skel(topic, v) => skel_pubs[topic].publish(v.clone()).is_ok(),
            };
            if ok {
                published += 1;
            } else {
                failed += 1;
            }
        }
        if !looping {
            break;
        }
    }
    // Reliable writers need a moment to deliver (and repair) the last samples before the
    // participant goes away; a debug build on a loaded machine lags by some 0.5 s.
    std::thread::sleep(Duration::from_millis(1500));
    drop(node);
    eprintln!("cloth_replay play: published {published} messages ({failed} failed)");
    if stop.load(Ordering::SeqCst) {
        return Err(Failure {
            code: 130,
            error: anyhow!("interrupted"),
        });
    }
    Ok(())
}
