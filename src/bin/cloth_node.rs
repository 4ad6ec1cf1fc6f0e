//! cloth_node: the ROS 2 node. A skeleton in (the built-in hula dancer, `/tf`, or the
//! `skeleton` topic), the simulated skirt out (`cloth/points`, `cloth/markers`,
//! `/diagnostics`), live parameters, `~/reset` and `~/pause`.
//!
//! One thread runs the loop below and owns everything but RustDDS's own threads: it polls
//! the inputs and services without blocking, feeds samples to the [`Driver`] (which steps in the
//! samples' time) and publishes each frame at once, so a frame's latency is the step itself.
//! When input stops, the clock (wall, or `/clock` with `use_sim_time`) drives
//! [`Driver::hold`] so the cloth settles. Nothing in
//! the loop waits on a peer: a full publisher window drops a frame and counts it.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{anyhow, bail, Context as _, Result};
use log::{debug, info, warn, LevelFilter};
use ros2_client::{NodeName, QosProfile, Subscription};

use cloth_sim::app::clip::ClipSource;
use cloth_sim::app::input::{skeleton_sample, TfSampler};
use cloth_sim::app::params::{self, NodeConfig, SkeletonSource};
use cloth_sim::app::{Driver, FrameEvent, OutputBuilder};
use cloth_sim::ros::args::{NameResolver, RosArgs};
use cloth_sim::ros::dds::context;
use cloth_sim::ros::dds::names;
use cloth_sim::ros::dds::parameters::{self as dds_params, ParameterServer, ParameterValues};
use cloth_sim::ros::dds::qos::{self, NonBlockingPublisher};
use cloth_sim::ros::dds::services::{ControlRequest, ControlServices, Reply};
use cloth_sim::ros::msgs::builtin_interfaces::Time;
use cloth_sim::ros::msgs::cloth_sim::Skeleton;
use cloth_sim::ros::msgs::diagnostic_msgs::DiagnosticArray;
use cloth_sim::ros::msgs::geometry_msgs::{
    Quaternion, Transform, TransformStamped, Vector3 as MsgVector3,
};
use cloth_sim::ros::msgs::rosgraph_msgs::Clock;
use cloth_sim::ros::msgs::sensor_msgs::PointCloud2;
use cloth_sim::ros::msgs::std_msgs::Header;
use cloth_sim::ros::msgs::tf2_msgs::TFMessage;
use cloth_sim::ros::msgs::visualization_msgs::MarkerArray;
use cloth_sim::ros::msgs::RosMessage;
use cloth_sim::ros::param_file::collect_overrides;
use cloth_sim::sim::FrameReport;
use cloth_sim::sim::Simulation;
use cloth_sim::skeleton::demo::HulaDancer;
use cloth_sim::skeleton::filter::{FilterOutcome, RawSample};
use cloth_sim::skeleton::naming::FrameNaming;
use cloth_sim::skeleton::Joint;

/// Node name in code (`-r __node:=` renames it).
const NODE_NAME: &str = "cloth_sim";
/// Longest sleep of the loop: services and inputs are polled at least this often.
const POLL: Duration = Duration::from_millis(2);
/// Diagnostics period.
const DIAGNOSTICS_PERIOD: Duration = Duration::from_secs(1);
/// Input silent this long (wall time) counts as stopped: the cloth settles on the last pose.
const INPUT_TIMEOUT: Duration = Duration::from_millis(250);
/// How often a node with no input yet says again what it waits for, s.
const WAITING_LOG_S: f64 = 10.0;
/// Messages taken from one subscription per loop turn (a flood cannot stall the loop).
const MAX_TAKE: usize = 64;
/// Frames a reliable subscriber may leave unacknowledged before frames are dropped. A reader
/// acknowledges when RustDDS's writer sends a heartbeat, which it does every 100 ms while data
/// is unacknowledged and every 1 s once all is: the window must hold a second of frames, or a
/// healthy subscriber sees the rate collapse to a few frames per heartbeat (seen: 10 Hz with 4).
const WINDOW: usize = 64;

const HELP: &str = "\
cloth_node: mass-spring cloth skirt on a moving human body, as a ROS 2 node.

Usage: cloth_node [--help] [--ros-args [-r from:=to] [-r __node:=NAME] [-r __ns:=/NS]
                  [-p name:=value] [--params-file FILE] [--log-level LEVEL] [--]]

Inputs (parameter skeleton.source): demo (default, the built-in hula dancer, also
published on /tf), tf (/tf and /tf_static), topic (cloth_sim/msg/Skeleton on `skeleton`),
bvh (skeleton.bvh_file played in a loop at its frame rate, its joints also on /tf).
Outputs: cloth/points (sensor_msgs/PointCloud2), cloth/markers
(visualization_msgs/MarkerArray), /diagnostics (diagnostic_msgs/DiagnosticArray).
Services: the rcl_interfaces parameter services, ~/reset (std_srvs/Trigger),
~/pause (std_srvs/SetBool). Environment: ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE,
ROS_LOCALHOST_ONLY.

Parameters (name, type, default: description):
";

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(args) {
        Ok(()) => {}
        Err(e) => {
            // One line, as every executable of the crate reports bad input.
            eprintln!("cloth_node: error: {}", one_line(&e));
            std::process::exit(2);
        }
    }
}

/// The error and its causes on one line, each cause once (an error whose message already
/// quotes its source would otherwise repeat it: "...: No such file ...: No such file ...").
fn one_line(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1).map(|c| c.to_string()) {
        if !text.contains(&cause) {
            text = format!("{text}: {cause}");
        }
    }
    text.replace('\n', " ")
}

fn help_text() -> String {
    let mut text = HELP.to_string();
    for spec in params::specs() {
        text += &format!(
            "  {} ({}, {}): {}\n",
            spec.name, spec.kind, spec.default, spec.description
        );
    }
    text
}

/// Seconds since the epoch, by the system clock.
fn wall_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

// ---------------------------------------------------------------------------------------
// Logging: stderr as rcutils prints it, and `/rosout` through the node (drained by the loop).

struct NodeLogger {
    level: LevelFilter,
    name: Mutex<String>,
    /// Lines for `/rosout`, taken by the loop (the logger cannot reach the node itself).
    rosout: Option<Mutex<Vec<(log::Level, String)>>>,
}

impl log::Log for NodeLogger {
    fn enabled(&self, meta: &log::Metadata) -> bool {
        // The DDS layers are chatty even in warnings (discovery noise): shown only when
        // debugging.
        if meta.target().starts_with("cloth") {
            meta.level() <= self.level
        } else {
            self.level >= LevelFilter::Debug && meta.level() <= LevelFilter::Warn
        }
    }

    fn log(&self, record: &log::Record) {
        if !self.enabled(record.metadata()) {
            return;
        }
        let name = self.name.lock().map(|n| n.clone()).unwrap_or_default();
        let level = match record.level() {
            log::Level::Error => "ERROR",
            log::Level::Warn => "WARN",
            log::Level::Info => "INFO",
            log::Level::Debug | log::Level::Trace => "DEBUG",
        };
        let line = format!(
            "[{level}] [{:.6}] [{name}]: {}\n",
            wall_now(),
            record.args()
        );
        let _ = std::io::stderr().write_all(line.as_bytes());
        if record.target().starts_with("cloth") {
            if let Some(q) = &self.rosout {
                if let Ok(mut q) = q.lock() {
                    // Bounded: a loop that stopped draining must not grow memory.
                    if q.len() < 1000 {
                        q.push((record.level(), record.args().to_string()));
                    }
                }
            }
        }
    }

    fn flush(&self) {}
}

fn install_logger(args: &RosArgs) -> &'static NodeLogger {
    let level = args
        .log_level
        .map_or(LevelFilter::Info, |l| l.to_level_filter());
    let rosout = args.rosout_logs.unwrap_or(true);
    let logger: &'static NodeLogger = Box::leak(Box::new(NodeLogger {
        level,
        name: Mutex::new(NODE_NAME.to_string()),
        rosout: rosout.then(|| Mutex::new(Vec::new())),
    }));
    if log::set_logger(logger).is_ok() {
        log::set_max_level(level.max(LevelFilter::Warn));
    }
    logger
}

/// A log line allowed at most once per interval; what was suppressed is counted into the
/// next one.
struct RateLimited {
    interval_s: f64,
    last: Option<f64>,
    suppressed: u64,
}

impl RateLimited {
    fn new(interval_s: f64) -> Self {
        RateLimited {
            interval_s,
            last: None,
            suppressed: 0,
        }
    }

    /// True (and the interval restarted) when a report is due at `now`.
    fn due(&mut self, now: f64) -> bool {
        if self.last.is_some_and(|t| now - t < self.interval_s) {
            return false;
        }
        self.last = Some(now);
        true
    }

    fn warn(&mut self, now: f64, text: impl FnOnce() -> String) {
        if self.last.is_some_and(|t| now - t < self.interval_s) {
            self.suppressed += 1;
            return;
        }
        let more = std::mem::take(&mut self.suppressed);
        if more > 0 {
            warn!("{} ({more} more since the last report)", text());
        } else {
            warn!("{}", text());
        }
        self.last = Some(now);
    }
}

// ---------------------------------------------------------------------------------------
// Signals.

/// A flag set by SIGINT or SIGTERM, watched by a small runtime on its own thread.
fn shutdown_flag() -> Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("cannot start the signal runtime")?;
    let set = Arc::clone(&flag);
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            rt.block_on(async move {
                #[cfg(unix)]
                {
                    use tokio::signal::unix::{signal, SignalKind};
                    let (Ok(mut term), Ok(mut int)) = (
                        signal(SignalKind::terminate()),
                        signal(SignalKind::interrupt()),
                    ) else {
                        return;
                    };
                    tokio::select! {
                        _ = term.recv() => {}
                        _ = int.recv() => {}
                    }
                }
                #[cfg(not(unix))]
                {
                    let _ = tokio::signal::ctrl_c().await;
                }
                set.store(true, Ordering::SeqCst);
            })
        })
        .context("cannot start the signal thread")?;
    Ok(flag)
}

// ---------------------------------------------------------------------------------------
// Outputs.

/// Latency of published clouds: from the wall instant the sample that completed the frame
/// was received (or generated) to the cloud handed to DDS.
#[derive(Default)]
struct Latency {
    count: u64,
    sum_s: f64,
    max_s: f64,
}

impl Latency {
    fn add(&mut self, s: f64) {
        self.count += 1;
        self.sum_s += s;
        self.max_s = self.max_s.max(s);
    }

    fn take(&mut self) -> Latency {
        std::mem::take(self)
    }
}

struct Outputs {
    builder: OutputBuilder,
    points: NonBlockingPublisher<PointCloud2>,
    markers: NonBlockingPublisher<MarkerArray>,
    diagnostics: NonBlockingPublisher<DiagnosticArray>,
    /// When the sample being pushed arrived.
    sample_received: Instant,
    /// Wall time spent in the current push (step and publish), for diagnostics.
    frames: u64,
    latency: Latency,
    step_s: f64,
    last_event: Option<FrameEvent>,
    publish_failures: RateLimited,
}

impl Outputs {
    fn emit(&mut self, event: &FrameEvent, sim: &Simulation) {
        let cloud = self.builder.cloud(sim, event.time).clone();
        let outcome = self.points.publish(cloud);
        self.latency
            .add(self.sample_received.elapsed().as_secs_f64());
        let markers = self.builder.markers(sim, event).clone();
        let outcome2 = self.markers.publish(markers);
        for o in [outcome, outcome2] {
            if let qos::PublishOutcome::Failed(reason) = o {
                self.publish_failures
                    .warn(wall_now(), || format!("cannot publish a frame: {reason}"));
            }
        }
        self.frames += 1;
        self.last_event = Some(*event);
    }
}

/// Wall time one push may spend catching up on frames before the frames are skipped.
const CATCH_UP_BUDGET_S: f64 = 0.05;

/// Keeps the node real-time on a machine too slow for the configured rate: when the frames
/// due for a sample would cost more than [`CATCH_UP_BUDGET_S`] of wall time, they are
/// skipped (counted) instead of stepped, so the loop never falls into a catch-up spiral and
/// the services stay responsive. Never triggers while a frame costs less than its period.
#[derive(Default)]
struct Pacer {
    /// Wall time of one frame, s (moving average).
    frame_cost_s: f64,
    /// Stamp time of the next frame the driver will step.
    next_frame: Option<f64>,
    /// The previous sample was skipped: the next one is stepped whatever it costs.
    skipped_last: bool,
    frames_skipped: u64,
}

impl Pacer {
    fn should_skip(&mut self, sample_time: f64, period: f64) -> bool {
        let Some(next) = self.next_frame else {
            return false;
        };
        if std::mem::take(&mut self.skipped_last) {
            return false;
        }
        let due = ((sample_time - next) / period).floor() + 1.0;
        if due > 1.0 && due * self.frame_cost_s > CATCH_UP_BUDGET_S {
            self.skipped_last = true;
            self.frames_skipped += due as u64;
            return true;
        }
        false
    }

    fn record(&mut self, frames: u64, wall_s: f64) {
        if frames == 0 {
            return;
        }
        let cost = wall_s / frames as f64;
        self.frame_cost_s = if self.frame_cost_s == 0.0 {
            cost
        } else {
            0.8 * self.frame_cost_s + 0.2 * cost
        };
    }

    /// `until` limited to the frames that fit the catch-up budget.
    fn hold_until(&self, until: f64, period: f64) -> f64 {
        match self.next_frame {
            Some(next) if self.frame_cost_s > 0.0 => {
                let frames = (CATCH_UP_BUDGET_S / self.frame_cost_s).floor().max(1.0);
                until.min(next + (frames - 0.5) * period)
            }
            _ => until,
        }
    }
}

// ---------------------------------------------------------------------------------------
// Inputs.

/// The demo dancer, its clock origin and its `/tf` frames.
struct Demo {
    dancer: HulaDancer,
    /// "Now" at which the dance started.
    t0: Option<f64>,
    /// "Now" of the last sample: a clock that has not advanced gives no new sample.
    last_t: Option<f64>,
    next_tick: Instant,
    frame_names: Vec<(Joint, String)>,
}

impl Demo {
    fn new(config: &NodeConfig, namespace: &str) -> Result<Demo> {
        let dancer =
            HulaDancer::new(config.demo.dancer.clone()).map_err(|e| anyhow!("demo: {e}"))?;
        Ok(Demo {
            dancer,
            t0: None,
            last_t: None,
            next_tick: Instant::now(),
            frame_names: demo_frames(config, namespace),
        })
    }
}

impl Demo {
    /// The dancer's pose at clock time `t`, if the clock runs and has advanced since the last
    /// pose (a simulated clock may stand still or not have started). A clock that went back
    /// (a looping bag) restarts the dance.
    fn next_pose(&mut self, t: Option<f64>) -> Option<cloth_sim::skeleton::Pose> {
        let t = t?;
        if self.last_t.is_some_and(|last| t <= last) {
            if self.last_t.is_some_and(|last| t < last) {
                self.t0 = Some(t);
                self.last_t = Some(t);
            }
            return None;
        }
        self.last_t = Some(t);
        let t0 = *self.t0.get_or_insert(t);
        let mut pose = self.dancer.pose_at(t - t0);
        pose.time = t;
        Some(pose)
    }
}

/// A BVH clip played in a loop at its own frame rate (`skeleton.source = bvh`).
struct ClipPlayer {
    clip: ClipSource,
    /// "Now" at which the clip started.
    t0: Option<f64>,
    next_tick: Instant,
    /// Published frame names: the file's joint names in the naming's prefix and suffix.
    frames: Vec<String>,
}

impl ClipPlayer {
    /// The player of the configured file, or `None` when the source is not bvh.
    fn new(config: &NodeConfig) -> Result<Option<ClipPlayer>> {
        let s = &config.skeleton;
        if s.source != SkeletonSource::Bvh {
            return Ok(None);
        }
        let clip = ClipSource::open(std::path::Path::new(&s.bvh_file), s.bvh, &s.naming)
            .map_err(|e| anyhow!("skeleton.bvh_file: {e}"))?;
        info!(
            "playing {} ({} frames at {:.1} Hz, preset {}) in a loop",
            s.bvh_file,
            clip.frames(),
            1.0 / clip.clip().frame_time(),
            clip.preset().name()
        );
        let frames = clip
            .clip()
            .joint_names()
            .map(|n| format!("{}{n}{}", s.frame_prefix, s.frame_suffix))
            .collect();
        Ok(Some(ClipPlayer {
            clip,
            t0: None,
            next_tick: Instant::now(),
            frames,
        }))
    }

    /// The sample due now (and its joints on `/tf`), if a frame of the file is due.
    fn tick(
        &mut self,
        now: f64,
        tf_pub: &NonBlockingPublisher<TFMessage>,
        fixed_frame: &str,
    ) -> Option<RawSample> {
        if Instant::now() < self.next_tick {
            return None;
        }
        let t0 = *self.t0.get_or_insert(now);
        // One frame past the end the clip starts again (the filter sees a teleport and puts
        // the cloth back on the body).
        let period = self.clip.clip().frame_time();
        let length = self.clip.clip().duration() + period;
        let t = (now - t0)
            .rem_euclid(length)
            .min(self.clip.clip().duration());
        let header = Header {
            stamp: Time::from_secs_f64(now),
            frame_id: fixed_frame.to_string(),
        };
        let transforms = self
            .clip
            .transforms(t)
            .into_iter()
            .zip(&self.frames)
            .map(|((_, f), name)| TransformStamped {
                header: header.clone(),
                child_frame_id: name.clone(),
                transform: Transform {
                    translation: MsgVector3 {
                        x: f.translation[0],
                        y: f.translation[1],
                        z: f.translation[2],
                    },
                    rotation: Quaternion {
                        x: f.rotation[0],
                        y: f.rotation[1],
                        z: f.rotation[2],
                        w: f.rotation[3],
                    },
                },
            })
            .collect();
        let _ = tf_pub.publish(TFMessage { transforms });
        self.next_tick += Duration::from_secs_f64(period);
        if self.next_tick < Instant::now() {
            self.next_tick = Instant::now() + Duration::from_secs_f64(period);
        }
        Some(self.clip.sample(t, now))
    }
}

/// The demo's published joint frames: the naming's own frames where a joint has one. With no
/// prefix or suffix and a namespace, the frames are prefixed with it (`two/pelvis`), so two
/// dancers in two namespaces do not fight over the same `/tf` frames.
fn demo_frames(config: &NodeConfig, namespace: &str) -> Vec<(Joint, String)> {
    let s = &config.skeleton;
    let auto_prefix = s.frame_prefix.is_empty() && s.frame_suffix.is_empty() && namespace != "/";
    let naming = if auto_prefix {
        let prefix = format!("{}/", namespace.trim_matches('/'));
        FrameNaming::new(s.naming.preset(), &prefix, "", "demo").ok()
    } else {
        None
    };
    let naming = naming.as_ref().unwrap_or(&s.naming);
    Joint::ALL
        .iter()
        .filter_map(|&j| naming.direct_frame(j).map(|f| (j, f.to_string())))
        .collect()
}

// ---------------------------------------------------------------------------------------
// The node.

/// The node's inputs: only what the configuration uses is subscribed, so the graph shows no
/// reader that nothing reads (and one type per topic).
#[derive(Default)]
struct Subscriptions {
    // Only while the skeleton comes from TF or the topic: a `/tf` reader in the same participant
    // as the demo's `/tf` writer never acknowledges it under RustDDS (no locators for a local
    // reader), which filled the writer's window and stopped the demo's `/tf` after a few messages.
    tf: Option<Subscription<TFMessage>>,
    tf_static: Option<Subscription<TFMessage>>,
    /// Only while `skeleton.source` is `topic`.
    skeleton: Option<Subscription<Skeleton>>,
    /// `rosgraph_msgs/msg/Clock`, only while `use_sim_time` is true.
    clock: Option<Subscription<Clock>>,
}

impl Subscriptions {
    /// Subscribes what `config` needs and drops what it no longer needs.
    fn update(
        &mut self,
        node: &mut ros2_client::Node,
        resolver: &NameResolver,
        config: &NodeConfig,
    ) -> Result<()> {
        let source = config.skeleton.source;
        if !matches!(source, SkeletonSource::Demo | SkeletonSource::Bvh) && self.tf.is_none() {
            self.tf = Some(subscribe(node, resolver, "/tf", qos::tf())?);
            self.tf_static = Some(subscribe(node, resolver, "/tf_static", qos::tf_static())?);
        }
        if source == SkeletonSource::Topic && self.skeleton.is_none() {
            let depth = ros2_client::qos::History::KeepLast { depth: 20 };
            let qos = qos::sensor_data().history(depth);
            self.skeleton = Some(subscribe(node, resolver, &config.skeleton.topic, qos)?);
        } else if source != SkeletonSource::Topic {
            self.skeleton = None;
        }
        if config.use_sim_time && self.clock.is_none() {
            self.clock = Some(subscribe(node, resolver, "/clock", qos::sensor_data())?);
        } else if !config.use_sim_time {
            self.clock = None;
        }
        Ok(())
    }

    /// The newest `/clock` time received since the last call, if any.
    fn take_clock(&self, decode_errors: &mut u64) -> Option<f64> {
        let sub = self.clock.as_ref()?;
        let mut newest = None;
        for _ in 0..MAX_TAKE {
            match sub.take() {
                Ok(Some((c, _))) => newest = Some(c.clock.as_secs_f64()),
                Ok(None) => break,
                Err(e) => {
                    *decode_errors += 1;
                    debug!("bad /clock message: {e:?}");
                }
            }
        }
        newest
    }
}

fn subscribe<M: RosMessage + 'static>(
    node: &mut ros2_client::Node,
    resolver: &NameResolver,
    name: &str,
    qos: QosProfile,
) -> Result<Subscription<M>> {
    let resolved = resolver
        .resolve_topic(name)
        .with_context(|| format!("topic {name}"))?;
    let topic_name = names::absolute(&resolved)?;
    let topic = node
        .create_topic(&topic_name, M::message_type_name(), &qos)
        .with_context(|| format!("cannot create topic {resolved}"))?;
    node.create_subscription::<M>(&topic, Some(qos))
        .with_context(|| format!("cannot subscribe to {resolved}"))
}

fn advertise<M: RosMessage>(
    ctx: &ros2_client::Context,
    node: &mut ros2_client::Node,
    resolver: &NameResolver,
    name: &str,
    qos: QosProfile,
    window: usize,
) -> Result<NonBlockingPublisher<M>> {
    let resolved = resolver
        .resolve_topic(name)
        .with_context(|| format!("topic {name}"))?;
    let topic_name = names::absolute(&resolved)?;
    let topic = qos::windowed_topic(ctx, &topic_name, &M::message_type_name(), &qos, window)
        .with_context(|| format!("cannot create topic {resolved}"))?;
    NonBlockingPublisher::create(node, &topic, qos)
        .with_context(|| format!("cannot advertise {resolved}"))
}

fn run(args: Vec<String>) -> Result<()> {
    let (ros_args, rest) = RosArgs::parse(args)?;
    if rest.iter().any(|a| a == "--print-parameters") {
        print!("{}", params::markdown_table());
        return Ok(());
    }
    if rest.iter().any(|a| a == "--help" || a == "-h") {
        print!("{}", help_text());
        return Ok(());
    }
    if let Some(a) = rest.first() {
        bail!("unknown argument `{a}` (see --help; ROS arguments go after --ros-args)");
    }
    let logger = install_logger(&ros_args);
    for w in &ros_args.warnings {
        warn!("{w}");
    }
    let resolver = NameResolver::new(NODE_NAME, "/", &ros_args)?;
    let fqn = resolver.fully_qualified_node_name();
    if let Ok(mut n) = logger.name.lock() {
        *n = fqn.trim_start_matches('/').replace('/', ".");
    }

    // Parameters: defaults, then files and -p; refused values stop the node with the reason.
    let overrides = collect_overrides(&ros_args, NODE_NAME, &fqn)?;
    let mut store = params::store()?;
    let unknown = params::apply_startup(&mut store, overrides.into_iter().collect())?;
    for name in unknown {
        warn!("parameter '{name}' is not declared by this node; ignored");
    }
    let mut config = params::node_config(store.values()).map_err(|e| anyhow!(e))?;

    let (ctx, settings) = context::context_from_env()?;
    if let Some(peers) = &settings.ignored_static_peers {
        warn!("ROS_STATIC_PEERS={peers:?} is not supported by RustDDS; ignored");
    }
    let mut node = ctx
        .new_node(
            NodeName::new(resolver.namespace(), resolver.node_name())
                .map_err(|e| anyhow!("node name {fqn}: {e:?}"))?,
            dds_params::node_options(),
        )
        .context("cannot create the node")?;

    let mut server = ParameterServer::with_names(&mut node, store, &resolver)?;
    let control = ControlServices::with_names(&mut node, &resolver)?;
    let mut subs = Subscriptions::default();
    subs.update(&mut node, &resolver, &config)?;
    let tf_pub: NonBlockingPublisher<TFMessage> =
        advertise(&ctx, &mut node, &resolver, "/tf", qos::tf(), 16)?;
    let mut out = Outputs {
        builder: OutputBuilder::new(config.skeleton.fixed_frame.clone()),
        points: advertise(
            &ctx,
            &mut node,
            &resolver,
            "cloth/points",
            qos::reliable(5),
            WINDOW,
        )?,
        markers: advertise(
            &ctx,
            &mut node,
            &resolver,
            "cloth/markers",
            qos::reliable(5),
            WINDOW,
        )?,
        diagnostics: advertise(
            &ctx,
            &mut node,
            &resolver,
            "/diagnostics",
            qos::reliable(10),
            16,
        )?,
        sample_received: Instant::now(),
        frames: 0,
        latency: Latency::default(),
        step_s: 0.0,
        last_event: None,
        publish_failures: RateLimited::new(5.0),
    };
    out.builder
        .set_texture(config.texture.load().map_err(|e| anyhow!(e))?);

    // No ros2-client spinner: all it would do here is keep match bookkeeping nothing reads,
    // and subscribe `/clock` as `builtin_interfaces/msg/Time` (ros2-client 0.12 always does),
    // which put a second type on `/clock` in the graph. Discovery, services and rosout run
    // in RustDDS's own threads and this loop.
    let shutdown = shutdown_flag()?;

    let mut driver = Driver::new(config.driver.clone()).map_err(|e| anyhow!("{e}"))?;
    let mut demo = Demo::new(&config, resolver.namespace())?;
    let mut player = ClipPlayer::new(&config)?;
    let mut tf = TfSampler::new(
        config.skeleton.naming.clone(),
        config.skeleton.fixed_frame.clone(),
    );
    tf.set_loop_backward(config.driver.filter.loop_backward_s);
    let mut clock: Option<f64> = None;
    // "Now": the system clock, or with use_sim_time the newest /clock (none before the first).
    let now = |clock: &Option<f64>, config: &NodeConfig| match (config.use_sim_time, clock) {
        (true, c) => *c,
        (false, _) => Some(wall_now()),
    };
    let mut pacer = Pacer::default();
    let mut rejected_at_last_log = 0u64;
    let mut last_input = Instant::now();
    let mut last_input_stamp: Option<f64> = None;
    let mut next_diagnostics = Instant::now() + DIAGNOSTICS_PERIOD;
    let mut decode_errors = 0u64;
    let mut input_log = RateLimited::new(5.0);
    let mut frames_at_last_diag = 0u64;
    let mut last_diag_wall = Instant::now();

    info!(
        "domain {}, discovery {:?}, skeleton source {}, fixed frame {}, {} Hz",
        settings.domain_id,
        settings.discovery_range,
        config.skeleton.source.name(),
        config.skeleton.fixed_frame,
        config.driver.rate_hz
    );
    if config.use_sim_time {
        info!("use_sim_time: time comes from /clock (rosgraph_msgs/msg/Clock)");
    }
    info!("cloth_node ready");
    let mut waiting_log = RateLimited::new(WAITING_LOG_S);
    let mut budget_log = RateLimited::new(WAITING_LOG_S);
    if let Some(what) = waiting_for(&config, &resolver) {
        waiting_log.due(wall_now());
        info!("{what}");
    }

    while !shutdown.load(Ordering::SeqCst) {
        let turn = Instant::now();

        // Parameters: apply what changed (the store has checked it already).
        let changed = server.poll();
        if !changed.is_empty() {
            if changed.iter().any(|n| n == "cloth.material") {
                let material = server
                    .values()
                    .str("cloth.material")
                    .unwrap_or(params::CUSTOM_MATERIAL)
                    .to_string();
                match params::material_values(server.values(), &material)
                    .and_then(|v| server.set(v))
                {
                    Ok(()) => info!("cloth.material {material}: cloth.* set from the fabric"),
                    Err(e) => warn!("cloth.material {material} not applied: {e}"),
                }
            }
            let before = config.skeleton.clone();
            apply_parameters(
                server.values(),
                &changed,
                &mut config,
                &mut driver,
                &mut demo,
                &mut tf,
                &mut out,
                resolver.namespace(),
            );
            if config.skeleton != before {
                player = ClipPlayer::new(&config).unwrap_or_else(|e| {
                    warn!("{e}");
                    None
                });
            }
        }

        // Services.
        control.poll(|request| match request {
            ControlRequest::Reset => {
                out.sample_received = Instant::now();
                if driver.reset(&mut |e, s| out.emit(e, s)) {
                    info!("cloth reset onto the body");
                    Reply::ok("cloth reset onto the current body")
                } else {
                    Reply::failed("no skeleton received yet: nothing to reset onto")
                }
            }
            ControlRequest::Pause(p) => {
                driver.set_paused(p);
                info!("{}", if p { "paused" } else { "resumed" });
                Reply::ok(if p { "paused" } else { "running" })
            }
        });

        // Rosout lines logged since the last turn.
        if let Some(q) = &logger.rosout {
            let lines = q
                .lock()
                .map(|mut q| std::mem::take(&mut *q))
                .unwrap_or_default();
            for (level, text) in lines {
                use ros2_client::rosout::RosoutRaw;
                let level = match level {
                    log::Level::Error => ros2_client::log::LogLevel::Error,
                    log::Level::Warn => ros2_client::log::LogLevel::Warn,
                    log::Level::Info => ros2_client::log::LogLevel::Info,
                    _ => ros2_client::log::LogLevel::Debug,
                };
                node.rosout_raw(
                    ros2_client::builtin_interfaces::Time::now(),
                    level,
                    node.base_name(),
                    &text,
                    file!(),
                    "run",
                    line!(),
                );
            }
        }

        // Clock.
        subs.update(&mut node, &resolver, &config)?;
        if let Some(c) = subs.take_clock(&mut decode_errors) {
            clock = Some(c);
        }
        if !config.use_sim_time {
            clock = None;
        }

        // TF (also used to place a Skeleton given in another frame).
        let source = config.skeleton.source;
        // The demo and a BVH clip publish /tf themselves (a reader of it in the same
        // participant would stall that writer under RustDDS, see Subscriptions).
        let reads_tf = !matches!(source, SkeletonSource::Demo | SkeletonSource::Bvh);
        for (sub, is_static) in [(&subs.tf_static, true), (&subs.tf, false)] {
            let Some(sub) = sub else { continue };
            for _ in 0..MAX_TAKE {
                match sub.take() {
                    Ok(Some((msg, _))) => {
                        if reads_tf {
                            let (refused, loops) =
                                (tf.stats().refused_transforms, tf.stats().loops);
                            let now_s = wall_now();
                            tf.insert(&msg, is_static, (now_s * 1e9) as i64, now_s);
                            if tf.stats().loops > loops {
                                info!(
                                    "/tf jumped back in time (a looping bag?): TF frames \
                                     cleared, sampling from the new stamps"
                                );
                            }
                            if tf.stats().refused_transforms > refused {
                                input_log.warn(now_s, || {
                                    "refused a transform (NaN, zero quaternion, empty or \
                                     self-parented frame)"
                                        .to_string()
                                });
                            }
                        }
                    }
                    Ok(None) => break,
                    Err(e) => {
                        decode_errors += 1;
                        input_log.warn(wall_now(), || format!("undecodable TF message: {e:?}"));
                    }
                }
            }
        }

        // Samples of the selected source.
        let mut samples: Vec<RawSample> = Vec::new();
        match source {
            SkeletonSource::Demo => {
                if Instant::now() >= demo.next_tick {
                    if let Some(pose) = demo.next_pose(now(&clock, &config)) {
                        if config.demo.publish_tf {
                            publish_demo_tf(&tf_pub, &demo, &pose, &config.skeleton.fixed_frame);
                        }
                        samples.push(RawSample::from_pose(&pose));
                    }
                    let period = Duration::from_secs_f64(1.0 / config.driver.rate_hz);
                    demo.next_tick += period;
                    // Behind by more than a frame (a slow step): skip, do not burst.
                    if demo.next_tick < Instant::now() {
                        demo.next_tick = Instant::now() + period;
                    }
                }
            }
            SkeletonSource::Tf => {
                if let Some(s) = tf.sample(wall_now()) {
                    samples.push(s);
                }
            }
            SkeletonSource::Topic => {}
            SkeletonSource::Bvh => {
                // With use_sim_time the clip waits for the first /clock, as the demo does.
                if let (Some(p), Some(t)) = (player.as_mut(), now(&clock, &config)) {
                    samples.extend(p.tick(t, &tf_pub, &config.skeleton.fixed_frame));
                }
            }
        }
        for _ in 0..MAX_TAKE {
            let Some(skeleton) = &subs.skeleton else {
                break;
            };
            match skeleton.take() {
                Ok(Some((msg, _))) => {
                    let receive_ns = (wall_now() * 1e9) as i64;
                    match skeleton_sample(
                        &msg,
                        receive_ns,
                        &config.skeleton.fixed_frame,
                        tf.buffer(),
                    ) {
                        Ok(s) => samples.push(s),
                        Err(reason) => {
                            decode_errors += 1;
                            input_log
                                .warn(wall_now(), || format!("skeleton sample refused: {reason}"));
                        }
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    decode_errors += 1;
                    input_log.warn(wall_now(), || {
                        format!("undecodable Skeleton message: {e:?}")
                    });
                }
            }
        }

        // Step.
        for sample in &samples {
            out.sample_received = Instant::now();
            let started = Instant::now();
            let frames_before = out.frames;
            let outcome = if !driver.paused() && pacer.should_skip(sample.time, driver.period()) {
                // Too far behind to catch up in time: take the sample without stepping the
                // frames in between (the frame clock restarts at it).
                driver.set_paused(true);
                let outcome = driver.push(sample, &mut |e, s| out.emit(e, s));
                driver.set_paused(false);
                if matches!(outcome, FilterOutcome::Reset(_)) {
                    driver.reset(&mut |e, s| out.emit(e, s));
                }
                pacer.next_frame = Some(sample.time);
                outcome
            } else {
                driver.push(sample, &mut |e, s| out.emit(e, s))
            };
            out.step_s = started.elapsed().as_secs_f64();
            pacer.record(out.frames - frames_before, out.step_s);
            if out.frames > frames_before {
                if let Some(e) = out.last_event {
                    pacer.next_frame = Some(e.time + driver.period());
                }
            }
            if !matches!(outcome, FilterOutcome::Rejected(_)) {
                last_input = Instant::now();
                last_input_stamp = Some(sample.time);
            }
            if let Some(line) = driver.filter_mut().log_line(wall_now()) {
                // A report with rejections is a warning; one of accepted input only is news.
                let rejected = driver.stats().rejected;
                if rejected > rejected_at_last_log {
                    warn!("{line}");
                } else {
                    info!("{line}");
                }
                rejected_at_last_log = rejected;
            }
        }
        // Nothing yet: say again, now and then, what the node waits for.
        if last_input_stamp.is_none() && config.skeleton.source != SkeletonSource::Demo {
            let what = waiting_for(&config, &resolver);
            if let Some(what) = what.filter(|_| waiting_log.due(wall_now())) {
                info!("still {what}");
            }
        }
        // Input stopped: settle on the last pose, in stamp time advanced by the wall clock (or
        // up to /clock with use_sim_time: a paused simulation clock holds the cloth too).
        if samples.is_empty() && last_input.elapsed() >= INPUT_TIMEOUT {
            if let Some(stamp) = last_input_stamp {
                let until = match (config.use_sim_time, clock) {
                    (true, c) => c.unwrap_or(stamp),
                    (false, _) => stamp + last_input.elapsed().as_secs_f64(),
                };
                let until = pacer.hold_until(until, driver.period());
                out.sample_received = Instant::now();
                let (started, frames_before) = (Instant::now(), out.frames);
                driver.hold(until, &mut |e, s| out.emit(e, s));
                pacer.record(out.frames - frames_before, started.elapsed().as_secs_f64());
                if out.frames > frames_before {
                    if let Some(e) = out.last_event {
                        pacer.next_frame = Some(e.time + driver.period());
                    }
                }
            }
        }

        // Diagnostics, about once a second.
        if Instant::now() >= next_diagnostics {
            next_diagnostics = Instant::now() + DIAGNOSTICS_PERIOD;
            let elapsed = last_diag_wall.elapsed().as_secs_f64().max(1e-3);
            last_diag_wall = Instant::now();
            let rate = (out.frames - frames_at_last_diag) as f64 / elapsed;
            frames_at_last_diag = out.frames;
            let budget_s = driver.period();
            // Only while input flows (a held pose costs what it costs, nobody waits for it).
            let live = config.skeleton.source == SkeletonSource::Demo
                || last_input.elapsed() < INPUT_TIMEOUT;
            if live && pacer.frame_cost_s > budget_s {
                budget_log.warn(wall_now(), || {
                    format!(
                        "a frame takes {:.1} ms, over the {:.1} ms budget of sim.rate_hz {}: \
                         {rate:.0} Hz delivered (a cheaper integrator, a coarser garment or a \
                         lower sim.rate_hz keeps up)",
                        1e3 * pacer.frame_cost_s,
                        1e3 * budget_s,
                        config.driver.rate_hz
                    )
                });
            }
            let lat = out.latency.take();
            let extra = [
                ("skeleton_source", config.skeleton.source.name().to_string()),
                ("frames_published", out.frames.to_string()),
                ("publish_rate_hz", format!("{rate:.1}")),
                (
                    "latency_ms_mean",
                    format!("{:.3}", 1e3 * lat.sum_s / lat.count.max(1) as f64),
                ),
                ("latency_ms_max", format!("{:.3}", 1e3 * lat.max_s)),
                ("points_dropped", out.points.dropped().to_string()),
                ("markers_dropped", out.markers.dropped().to_string()),
                (
                    "publish_failed",
                    (out.points.failed() + out.markers.failed()).to_string(),
                ),
                ("frames_skipped", pacer.frames_skipped.to_string()),
                ("frame_cost_ms", format!("{:.3}", 1e3 * pacer.frame_cost_s)),
                ("input_decode_errors", decode_errors.to_string()),
                ("tf_errors", tf.stats().refused_transforms.to_string()),
                ("tf_loops", tf.stats().loops.to_string()),
                ("paused", driver.paused().to_string()),
            ];
            let extra: Vec<(&str, String)> = extra.iter().map(|(k, v)| (*k, v.clone())).collect();
            let event = out.last_event.unwrap_or(FrameEvent {
                time: now(&clock, &config).unwrap_or_else(wall_now),
                index: 0,
                report: FrameReport::default(),
                topology_changed: false,
                reset: false,
                held: false,
            });
            let msg = out.builder.diagnostics(
                &format!("{fqn}: cloth"),
                &driver,
                &event,
                Some(out.step_s),
                &extra,
            );
            let _ = out.diagnostics.publish(msg);
        }

        // Sleep until the next demo tick or the next poll, whichever comes first.
        let mut wake = turn + POLL;
        if config.skeleton.source == SkeletonSource::Demo && demo.next_tick < wake {
            wake = demo.next_tick;
        }
        if let Some(p) = player
            .as_ref()
            .filter(|_| config.skeleton.source == SkeletonSource::Bvh)
        {
            wake = wake.min(p.next_tick);
        }
        let now_i = Instant::now();
        if wake > now_i {
            std::thread::sleep(wake - now_i);
        }
    }
    info!("shutting down");
    Ok(())
}

/// What a `tf` or `topic` node waits for before its first sample (None for the demo and a
/// BVH clip, which make their own).
fn waiting_for(config: &NodeConfig, resolver: &NameResolver) -> Option<String> {
    match config.skeleton.source {
        SkeletonSource::Demo | SkeletonSource::Bvh => None,
        SkeletonSource::Tf => {
            let frames = config.skeleton.naming.frames();
            let shown = frames
                .iter()
                .take(4)
                .copied()
                .collect::<Vec<_>>()
                .join(", ");
            Some(format!(
                "waiting for /tf: {} joint frames ({shown}, ...; preset {:?}) composed up to `{}`",
                frames.len(),
                config.skeleton.naming.preset(),
                config.skeleton.fixed_frame
            ))
        }
        SkeletonSource::Topic => {
            let topic = resolver
                .resolve_topic(&config.skeleton.topic)
                .unwrap_or_else(|_| config.skeleton.topic.clone());
            Some(format!("waiting for cloth_sim/msg/Skeleton on {topic}"))
        }
    }
}

/// Applies changed parameters (already checked by the store's validator).
#[allow(clippy::too_many_arguments)]
fn apply_parameters(
    values: &ParameterValues,
    changed: &[String],
    config: &mut NodeConfig,
    driver: &mut Driver,
    demo: &mut Demo,
    tf: &mut TfSampler,
    out: &mut Outputs,
    namespace: &str,
) {
    let fresh = match params::node_config(values) {
        Ok(c) => c,
        Err(e) => {
            // The validator accepted these values; a failure here means a file changed
            // under us (body.file). Keep what runs.
            warn!("parameters not applied: {e}");
            return;
        }
    };
    match driver.set_config(fresh.driver.clone()) {
        Ok(true) => info!("cloth rebuilt ({})", changed.join(", ")),
        Ok(false) => {}
        Err(e) => {
            warn!("parameters not applied: {e}");
            return;
        }
    }
    if fresh.skeleton.fixed_frame != config.skeleton.fixed_frame {
        out.builder.set_frame_id(&fresh.skeleton.fixed_frame);
    }
    tf.set_loop_backward(fresh.driver.filter.loop_backward_s);
    if fresh.skeleton.naming != config.skeleton.naming
        || fresh.skeleton.fixed_frame != config.skeleton.fixed_frame
    {
        tf.set_naming(fresh.skeleton.naming.clone(), &fresh.skeleton.fixed_frame);
    }
    if fresh.skeleton.source != config.skeleton.source {
        info!(
            "skeleton source {} -> {}",
            config.skeleton.source.name(),
            fresh.skeleton.source.name()
        );
        tf.restart();
    }
    if fresh.demo.dancer != config.demo.dancer {
        if let Ok(d) = HulaDancer::new(fresh.demo.dancer.clone()) {
            demo.dancer = d;
        }
    }
    if fresh.texture != config.texture {
        match fresh.texture.load() {
            Ok(t) => out.builder.set_texture(t),
            // The validator decoded it a moment ago: the file changed under us. Keep the print.
            Err(e) => warn!("{e}"),
        }
    }
    demo.frame_names = demo_frames(&fresh, namespace);
    info!("parameters set: {}", changed.join(", "));
    *config = fresh;
}

fn publish_demo_tf(
    publisher: &NonBlockingPublisher<TFMessage>,
    demo: &Demo,
    pose: &cloth_sim::skeleton::Pose,
    fixed_frame: &str,
) {
    let header = Header {
        stamp: Time::from_secs_f64(pose.time),
        frame_id: fixed_frame.to_string(),
    };
    let transforms = demo
        .frame_names
        .iter()
        .map(|(j, name)| {
            let p = pose.get(*j);
            TransformStamped {
                header: header.clone(),
                child_frame_id: name.clone(),
                transform: Transform {
                    translation: MsgVector3 {
                        x: p[0] as f64,
                        y: p[1] as f64,
                        z: p[2] as f64,
                    },
                    rotation: Quaternion::IDENTITY,
                },
            }
        })
        .collect();
    let _ = publisher.publish(TFMessage { transforms });
}
