//! `cloth_replay`'s engine: a recorded bag's skeleton input through the node's own code
//! ([`super::input`], [`super::Driver`], [`super::OutputBuilder`]) into an MCAP bag of the
//! node's outputs.
//!
//! Deterministic by construction: one thread, simulated time from the messages' stamps
//! (never the wall clock), the bag's messages in log-time order, no wall-time values in the
//! output (`step_seconds: None` in the diagnostics), and a writer that records nothing
//! machine-dependent. The same bag and parameters give byte-identical output.
//!
//! Each frame gives `cloth/points`, `cloth/markers` and `/diagnostics` with log and publish
//! time equal to the frame's stamp, written in that order frame by frame, so log times never
//! decrease. Diagnostics of frames completed by one input sample are built after the sample
//! (the driver is busy while it emits): their per-frame figures (substeps, penetration,
//! capsules) are the frame's own, their running totals (energy, counters) those after the
//! sample.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::Serialize;

use super::clip::{ClipError, ClipSource};
use super::driver::{Driver, DriverConfig, DriverError, FrameEvent};
use super::input::{skeleton_sample, TfSampler};
use super::output::{stamp, OutputBuilder};
use super::params::{SkeletonConfig, SkeletonSource};
use crate::bag::{
    BagError, BagReader, BagWriter, QosProfile, StorageKind, TopicId, TopicSpec, WriterOptions,
};
use crate::ros::args::{NameError, NameResolver};
use crate::ros::msgs::cloth_sim::Skeleton;
use crate::ros::msgs::diagnostic_msgs::DiagnosticArray;
use crate::ros::msgs::sensor_msgs::PointCloud2;
use crate::ros::msgs::tf2_msgs::TFMessage;
use crate::ros::msgs::visualization_msgs::MarkerArray;
use crate::ros::msgs::{from_cdr_bytes, write_cdr_bytes, CdrError, RosMessage};
use crate::sim::penetration::{PenetrationStats, PenetrationSummary};
use crate::sim::Simulation;
use crate::skeleton::bvh::BvhOptions;
use crate::skeleton::filter::RawSample;
use crate::skeleton::Joint;

/// The node's name in code: `-r __node:=` and parameter files refer to it.
pub const NODE_NAME: &str = "cloth_sim";

/// Resolved (absolute, remapped) topic names, as the node would use them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReplayTopics {
    /// `/tf`.
    pub tf: String,
    /// `/tf_static`.
    pub tf_static: String,
    /// `skeleton.topic` (default `skeleton`, relative: `/ns/skeleton` under a namespace).
    pub skeleton: String,
    /// `cloth/points`.
    pub points: String,
    /// `cloth/markers`.
    pub markers: String,
    /// `/diagnostics`.
    pub diagnostics: String,
}

impl ReplayTopics {
    /// The node's topic names under `resolver` (its namespace and `-r` remaps), with the
    /// skeleton on `skeleton_topic` (parameter `skeleton.topic`).
    pub fn resolve(resolver: &NameResolver, skeleton_topic: &str) -> Result<Self, NameError> {
        Ok(ReplayTopics {
            tf: resolver.resolve_topic("/tf")?,
            tf_static: resolver.resolve_topic("/tf_static")?,
            skeleton: resolver.resolve_topic(skeleton_topic)?,
            points: resolver.resolve_topic("cloth/points")?,
            markers: resolver.resolve_topic("cloth/markers")?,
            diagnostics: resolver.resolve_topic("/diagnostics")?,
        })
    }
}

impl Default for ReplayTopics {
    fn default() -> Self {
        ReplayTopics {
            tf: "/tf".into(),
            tf_static: "/tf_static".into(),
            skeleton: "/skeleton".into(),
            points: "/cloth/points".into(),
            markers: "/cloth/markers".into(),
            diagnostics: "/diagnostics".into(),
        }
    }
}

/// Everything a replay needs besides its paths.
#[derive(Clone, Debug)]
pub struct ReplayConfig {
    /// The simulation (from the node's parameters).
    pub driver: DriverConfig,
    /// The input (from the `skeleton.*` parameters).
    pub skeleton: SkeletonConfig,
    /// Topic names.
    pub topics: ReplayTopics,
    /// The node's fully qualified name after remapping (`/cloth_sim`; the diagnostics status
    /// is named after it, as the node names it).
    pub node_fqn: String,
    /// Simulated seconds to keep stepping on the last pose after the input ends.
    pub settle_s: f64,
    /// Output options.
    pub writer: WriterOptions,
    /// How a `.bvh` input is read (units, up axis, scale, mirror).
    pub bvh: BvhOptions,
    /// The mesh's print (`garment.texture`).
    pub texture: super::params::TextureChoice,
}

impl ReplayConfig {
    /// The node's default parameters.
    pub fn defaults() -> Self {
        let store = super::params::store().expect("the declared parameters are valid");
        let node = super::params::node_config(store.values()).expect("defaults are valid");
        ReplayConfig {
            driver: node.driver,
            skeleton: node.skeleton,
            topics: ReplayTopics::default(),
            node_fqn: format!("/{NODE_NAME}"),
            settle_s: 0.0,
            writer: WriterOptions::default(),
            bvh: BvhOptions::default(),
            texture: node.texture,
        }
    }
}

/// Why a replay failed. The output is never left behind.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The garment's print could not be loaded.
    #[error(transparent)]
    Texture(#[from] super::texture::TextureError),
    /// The input could not be read or the output written.
    #[error(transparent)]
    Bag(#[from] BagError),
    /// The bag holds none of the input topics the source needs.
    #[error("{path}: no input for skeleton.source={skeleton_source}: the bag has no messages on {wanted} (its topics: {found})")]
    NoInput {
        /// The bag.
        path: PathBuf,
        /// The source in force.
        skeleton_source: &'static str,
        /// The topics looked for.
        wanted: String,
        /// The topics the bag has.
        found: String,
    },
    /// An input topic of another type than the node reads.
    #[error("{path}: topic '{topic}' has type '{found}', expected '{expected}'")]
    WrongType {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Its type in the bag.
        found: String,
        /// The type the node reads there.
        expected: &'static str,
    },
    /// The input gave no usable pose, so there is nothing to simulate.
    #[error("{path}: no frames: no usable skeleton in {samples} samples ({why})")]
    NoFrames {
        /// The bag.
        path: PathBuf,
        /// Samples tried.
        samples: u64,
        /// What the filter and the decoder said.
        why: String,
    },
    /// The configuration was refused.
    #[error(transparent)]
    Driver(#[from] DriverError),
    /// An output message could not be encoded.
    #[error("encoding output: {0}")]
    Encode(#[from] CdrError),
    /// A BVH input that cannot be read.
    #[error(transparent)]
    Clip(#[from] ClipError),
    /// Stopped by the caller (a signal).
    #[error("interrupted")]
    Cancelled,
}

/// Progress of a running replay.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Simulated seconds done since the first input message.
    pub done_s: f64,
    /// Simulated seconds of input in the bag.
    pub total_s: f64,
    /// Frames written.
    pub frames: u64,
    /// Wall seconds since the start.
    pub wall_s: f64,
}

/// What the caller can hook into a replay.
#[derive(Default)]
pub struct ReplayHooks<'a> {
    /// Set (e.g. from a signal handler) to stop: the replay returns [`ReplayError::Cancelled`]
    /// and removes its temporary output.
    pub cancel: Option<&'a AtomicBool>,
    /// Called every few frames.
    pub progress: Option<&'a mut dyn FnMut(&Progress)>,
}

/// The summary of a replay (the `--summary-json` file).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ReplaySummary {
    /// The input bag.
    pub input: String,
    /// Its storage (`mcap`, `sqlite3`, or `bvh` for a BVH file).
    pub storage: &'static str,
    /// The output bag.
    pub output: String,
    /// The skeleton source used (`tf` or `topic`; `demo` picks one for a bag).
    pub source: &'static str,
    /// Input messages read, per topic.
    pub input_messages: BTreeMap<String, u64>,
    /// Input messages that failed to decode (skipped).
    pub decode_errors: u64,
    /// `Skeleton` messages refused before the filter (mismatched arrays, unknown frame).
    pub skeleton_errors: u64,
    /// TF transforms refused (NaN, zero quaternion, bad frame ids).
    pub tf_refused_transforms: u64,
    /// `/tf` messages that carried no joint frame.
    pub tf_unrelated_messages: u64,
    /// TF samples taken after the grace time with some joint frames lagging.
    pub tf_late_samples: u64,
    /// Samples given to the filter.
    pub samples: u64,
    /// Samples accepted (resets included).
    pub samples_accepted: u64,
    /// Samples rejected, any reason.
    pub samples_rejected: u64,
    /// Rejected samples per reason (the filter's `rejected_*` counters).
    pub rejected: BTreeMap<String, u64>,
    /// Resets (the cloth put back on the body), any cause.
    pub resets: u64,
    /// Every filter counter.
    pub filter: BTreeMap<String, u64>,
    /// Frames written (each with points, markers and diagnostics).
    pub frames: u64,
    /// Frames that held the last pose (`--settle`).
    pub held_frames: u64,
    /// Stamp of the first frame, s.
    pub first_frame_s: f64,
    /// Stamp of the last frame, s.
    pub last_frame_s: f64,
    /// Simulated seconds covered by the frames (last − first).
    pub sim_duration_s: f64,
    /// Seconds of input (last − first stamp of the samples).
    pub input_duration_s: f64,
    /// `sim.rate_hz`.
    pub rate_hz: f64,
    /// The integrator.
    pub integrator: &'static str,
    /// Substep length of the last frame stepped, s.
    pub dt_s: f64,
    /// Substeps over the whole run.
    pub substeps: u64,
    /// Particles of the garment.
    pub particles: usize,
    /// Springs of the garment.
    pub springs: usize,
    /// Capsules of the body.
    pub capsules: usize,
    /// Deepest penetration of a particle into the body over all frames, m.
    pub max_penetration_m: f64,
    /// Per-frame maximum penetration: p50, p99, max; frames and particle-frames over 5 mm
    /// (stepped frames only).
    pub penetration: PenetrationSummary,
    /// The naming preset that read the joints (a BVH input's may be chosen from its names).
    pub preset: &'static str,
    /// Farthest any particle got from the pelvis over all frames, m (the cloth stays on).
    pub max_distance_from_pelvis_m: f64,
    /// Non-finite states caught and rolled back by the engine.
    pub non_finite_events: u64,
    /// Frames that hit the substep cap.
    pub capped_frames: u64,
    /// Energy at the end, J.
    pub final_energy_j: f64,
    /// Messages written.
    pub output_messages: u64,
    /// Wall time of the whole run (reading, simulating, writing), s.
    pub wall_s: f64,
    /// Simulated seconds per wall second.
    pub realtime_factor: f64,
}

/// Checks an input topic's type, if the bag has the topic.
fn check_type(bag: &BagReader, topic: &str, expected: &'static str) -> Result<u64, ReplayError> {
    let Some(t) = bag.topic(topic) else {
        return Ok(0);
    };
    // rosbag2 accepts `pkg/Type` for `pkg/msg/Type`.
    let norm = |s: &str| s.replace("/msg/", "/");
    if norm(&t.type_name) != norm(expected) {
        return Err(ReplayError::WrongType {
            path: bag.path().to_path_buf(),
            topic: topic.into(),
            found: t.type_name.clone(),
            expected,
        });
    }
    Ok(t.message_count)
}

/// One frame's encoded cloud and markers, waiting for its diagnostics.
#[derive(Default)]
struct FrameOut {
    event: Option<FrameEvent>,
    cloud: Vec<u8>,
    markers: Vec<u8>,
}

/// Encodes frames as the driver emits them, and writes them with their diagnostics after.
struct Sink {
    out: OutputBuilder,
    frames: Vec<FrameOut>,
    used: usize,
    diag: Vec<u8>,
    error: Option<CdrError>,
    max_penetration: f64,
    max_distance: f64,
    capped: u64,
    substeps: u64,
    first: Option<f64>,
    last: f64,
    written: u64,
    last_dt: f64,
    pen: PenetrationStats,
}

impl Sink {
    fn new(config: &ReplayConfig) -> Sink {
        Sink {
            out: OutputBuilder::new(config.skeleton.fixed_frame.clone()),
            frames: Vec::new(),
            used: 0,
            diag: Vec::new(),
            error: None,
            max_penetration: 0.0,
            max_distance: 0.0,
            capped: 0,
            substeps: 0,
            first: None,
            last: 0.0,
            written: 0,
            last_dt: 0.0,
            pen: PenetrationStats::default(),
        }
    }

    fn emit(&mut self, e: &FrameEvent, sim: &Simulation) {
        if self.used == self.frames.len() {
            self.frames.push(FrameOut::default());
        }
        let f = &mut self.frames[self.used];
        self.used += 1;
        f.event = Some(*e);
        let r = write_cdr_bytes(self.out.cloud(sim, e.time), &mut f.cloud)
            .and_then(|_| write_cdr_bytes(self.out.markers(sim, e), &mut f.markers));
        if let Err(err) = r {
            self.error.get_or_insert(err);
        }
        self.max_penetration = self.max_penetration.max(e.report.max_penetration as f64);
        if e.report.substeps_capped {
            self.capped += 1;
        }
        self.substeps += e.report.substeps as u64;
        if e.report.substeps > 0 {
            self.last_dt = e.report.dt as f64;
            self.pen.record(sim.penetration());
        }
        let p = sim.pose().positions[Joint::Pelvis.index()];
        let s = sim.state();
        let mut d2 = 0.0f32;
        for i in 0..s.x.len() {
            let (dx, dy, dz) = (s.x[i] - p[0], s.y[i] - p[1], s.z[i] - p[2]);
            d2 = d2.max(dx * dx + dy * dy + dz * dz);
        }
        self.max_distance = self.max_distance.max(d2.sqrt() as f64);
        self.first.get_or_insert(e.time);
        self.last = e.time;
    }

    fn flush(
        &mut self,
        driver: &Driver,
        writer: &mut BagWriter,
        ids: &[TopicId; 3],
        name: &str,
    ) -> Result<(), ReplayError> {
        if let Some(e) = self.error.take() {
            return Err(e.into());
        }
        for f in &mut self.frames[..self.used] {
            let event = f.event.take().expect("emitted");
            let diag: DiagnosticArray = self.out.diagnostics(name, driver, &event, None, &[]);
            write_cdr_bytes(&diag, &mut self.diag)?;
            let ns = stamp(event.time).to_nanos().max(0) as u64;
            writer.write(ids[0], ns, ns, &f.cloud)?;
            writer.write(ids[1], ns, ns, &f.markers)?;
            writer.write(ids[2], ns, ns, &self.diag)?;
            self.written += 3;
        }
        self.used = 0;
        Ok(())
    }
}

/// Replays `input` into `output` (see the module docs).
pub fn replay(
    input: &Path,
    output: &Path,
    config: &ReplayConfig,
    hooks: ReplayHooks<'_>,
) -> Result<ReplaySummary, ReplayError> {
    if is_bvh(input) {
        return replay_bvh(input, output, config, hooks);
    }
    let start = Instant::now();
    let ReplayHooks {
        cancel,
        mut progress,
    } = hooks;
    let cancelled = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    let topics = &config.topics;
    let bag = BagReader::open(input)?;
    let n_tf = check_type(&bag, &topics.tf, TFMessage::TYPE_NAME)?;
    check_type(&bag, &topics.tf_static, TFMessage::TYPE_NAME)?;
    let storage = bag.storage();
    let n_skel = check_type(&bag, &topics.skeleton, Skeleton::TYPE_NAME)?;
    let source = match config.skeleton.source {
        SkeletonSource::Demo | SkeletonSource::Bvh if n_tf > 0 => SkeletonSource::Tf,
        SkeletonSource::Demo | SkeletonSource::Bvh if n_skel > 0 => SkeletonSource::Topic,
        s => s,
    };
    let (usable, wanted) = match source {
        SkeletonSource::Tf => (n_tf > 0, topics.tf.clone()),
        SkeletonSource::Topic => (n_skel > 0, topics.skeleton.clone()),
        SkeletonSource::Demo | SkeletonSource::Bvh => {
            (false, format!("{} or {}", topics.tf, topics.skeleton))
        }
    };
    if !usable {
        let found: Vec<String> = bag
            .topics()
            .iter()
            .map(|t| format!("{} [{}] {}", t.name, t.type_name, t.message_count))
            .collect();
        return Err(ReplayError::NoInput {
            path: input.to_path_buf(),
            skeleton_source: config.skeleton.source.name(),
            wanted,
            found: if found.is_empty() {
                "none".into()
            } else {
                found.join(", ")
            },
        });
    }
    let mut driver = Driver::new(config.driver.clone())?;

    // The output exists (as a temporary) only from here; any error below removes it.
    let (mut writer, ids) = open_output(output, config)?;

    let mut tf = TfSampler::new(config.skeleton.naming.clone(), &config.skeleton.fixed_frame);
    tf.set_loop_backward(config.driver.filter.loop_backward_s);
    let mut sink = Sink::new(config);
    sink.out.set_texture(config.texture.load()?);
    let diag_name = format!("{}: cloth", config.node_fqn);
    let mut input_messages: BTreeMap<String, u64> = BTreeMap::new();
    let mut decode_errors = 0u64;
    let mut first_decode_error: Option<String> = None;
    let mut skeleton_errors = 0u64;
    let mut first_skeleton_error: Option<String> = None;
    let (t_begin, t_end) = bag.time_range().unwrap_or((0, 0));
    let total_s = (t_end - t_begin) as f64 * 1e-9;
    let mut first_sample: Option<f64> = None;
    let mut last_sample = 0.0f64;
    let mut frames_reported = 0u64;

    for m in bag.messages() {
        if cancelled() {
            return Err(ReplayError::Cancelled);
        }
        let is_tf = m.topic == topics.tf;
        let is_static = m.topic == topics.tf_static;
        let is_skel = m.topic == topics.skeleton;
        if !(is_tf || is_static || is_skel) {
            continue;
        }
        *input_messages.entry(m.topic.clone()).or_default() += 1;
        let receive_ns = m.log_time_ns as i64;
        let mut note_decode = |e: CdrError| {
            decode_errors += 1;
            first_decode_error.get_or_insert_with(|| {
                format!("{} at log time {} ns: {e}", m.topic, m.log_time_ns)
            });
        };
        let now_s = receive_ns as f64 * 1e-9;
        let mut samples: Vec<RawSample> = Vec::new();
        if is_tf || is_static {
            // The live node samples continuously: a sample whose grace time ran out before
            // this message arrived is taken first.
            if source == SkeletonSource::Tf {
                samples.extend(tf.sample(now_s));
            }
            match from_cdr_bytes::<TFMessage>(&m.data) {
                Ok(msg) => tf.insert(&msg, is_static, receive_ns, now_s),
                Err(e) => note_decode(e),
            }
            if source == SkeletonSource::Tf {
                samples.extend(tf.sample(now_s));
            }
        }
        let sample: Option<RawSample> = if is_tf || is_static {
            None
        } else if source == SkeletonSource::Topic {
            match from_cdr_bytes::<Skeleton>(&m.data) {
                Ok(msg) => {
                    match skeleton_sample(
                        &msg,
                        receive_ns,
                        &config.skeleton.fixed_frame,
                        tf.buffer(),
                    ) {
                        Ok(s) => Some(s),
                        Err(e) => {
                            skeleton_errors += 1;
                            first_skeleton_error.get_or_insert_with(|| {
                                format!("{} at log time {} ns: {e}", m.topic, m.log_time_ns)
                            });
                            None
                        }
                    }
                }
                Err(e) => {
                    note_decode(e);
                    None
                }
            }
        } else {
            None
        };
        samples.extend(sample);
        for sample in &samples {
            if sample.time.is_finite() {
                first_sample.get_or_insert(sample.time);
                last_sample = sample.time;
            }
            driver.push(sample, &mut |e, s| sink.emit(e, s));
            sink.flush(&driver, &mut writer, &ids, &diag_name)?;
        }
        if let Some(p) = progress.as_deref_mut() {
            let frames = driver.stats().frames;
            if frames >= frames_reported + 16 {
                frames_reported = frames;
                p(&Progress {
                    done_s: (receive_ns - t_begin as i64) as f64 * 1e-9,
                    total_s,
                    frames,
                    wall_s: start.elapsed().as_secs_f64(),
                });
            }
        }
    }
    // A TF sample still waiting for lagging frames is taken once its grace time is over.
    if source == SkeletonSource::Tf {
        if let Some(sample) = tf.sample(f64::INFINITY) {
            if sample.time.is_finite() {
                first_sample.get_or_insert(sample.time);
                last_sample = sample.time;
            }
            driver.push(&sample, &mut |e, s| sink.emit(e, s));
            sink.flush(&driver, &mut writer, &ids, &diag_name)?;
        }
    }
    settle(
        &mut driver,
        &mut sink,
        &mut writer,
        &ids,
        &diag_name,
        config,
        &cancelled,
    )?;

    let ds = driver.stats();
    let fs = *driver.filter().stats();
    let Some(sim) = driver.sim() else {
        let mut why = vec![fs.describe()];
        let ts = tf.stats();
        if source == SkeletonSource::Tf && ts.unrelated_messages > 0 {
            let frames = config.skeleton.naming.frames();
            why.push(format!(
                "{} of {} {} messages carried none of the joint frames ({}, ...) under `{}`: check \
                 skeleton.preset, skeleton.body_id, skeleton.frame_prefix, \
                 skeleton.frame_suffix and skeleton.fixed_frame",
                ts.unrelated_messages,
                ts.messages,
                topics.tf,
                frames
                    .iter()
                    .take(3)
                    .copied()
                    .collect::<Vec<_>>()
                    .join(", "),
                config.skeleton.fixed_frame
            ));
        }
        why.extend(first_decode_error.map(|e| format!("{decode_errors} undecodable, first: {e}")));
        why.extend(first_skeleton_error.map(|e| format!("{skeleton_errors} refused, first: {e}")));
        return Err(ReplayError::NoFrames {
            path: input.to_path_buf(),
            samples: ds.samples,
            why: why.join("; "),
        });
    };
    let _ = sim;
    drop(bag);
    let counts = InputCounts {
        storage: match storage {
            StorageKind::Sqlite3 => "sqlite3",
            StorageKind::Mcap => "mcap",
        },
        source: source.name(),
        preset: config.skeleton.naming.preset().name(),
        input_messages,
        decode_errors,
        skeleton_errors,
        tf: tf.stats(),
        input_duration_s: first_sample.map_or(0.0, |f| last_sample - f),
    };
    finish(input, output, config, &driver, sink, writer, start, counts)
}

/// What the input side of a replay counted.
struct InputCounts {
    storage: &'static str,
    source: &'static str,
    preset: &'static str,
    input_messages: BTreeMap<String, u64>,
    decode_errors: u64,
    skeleton_errors: u64,
    tf: super::input::TfStats,
    input_duration_s: f64,
}

/// Closes the output and makes the summary (the driver has a simulation).
#[allow(clippy::too_many_arguments)]
fn finish(
    input: &Path,
    output: &Path,
    config: &ReplayConfig,
    driver: &Driver,
    sink: Sink,
    writer: BagWriter,
    start: Instant,
    counts: InputCounts,
) -> Result<ReplaySummary, ReplayError> {
    let sim = driver.sim().expect("checked by the caller");
    let ds = driver.stats();
    let fs = *driver.filter().stats();
    let (particles, springs, capsules) = (
        sim.particle_count(),
        sim.cloth().springs.count(),
        sim.capsules().len(),
    );
    let non_finite_events = sim.stats().non_finite_events;
    let final_energy_j = sim.energy().total();
    let output_messages = sink.written;
    writer.finish()?;
    let wall_s = start.elapsed().as_secs_f64();
    let first = sink.first.unwrap_or(0.0);
    let sim_duration_s = sink.last - first;
    let filter: BTreeMap<String, u64> = fs
        .fields()
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    let rejected = filter
        .iter()
        .filter_map(|(k, v)| k.strip_prefix("rejected_").map(|r| (r.to_string(), *v)))
        .collect();
    let ts = counts.tf;
    Ok(ReplaySummary {
        input: input.display().to_string(),
        storage: counts.storage,
        output: output.display().to_string(),
        source: counts.source,
        input_messages: counts.input_messages,
        decode_errors: counts.decode_errors,
        skeleton_errors: counts.skeleton_errors,
        tf_refused_transforms: ts.refused_transforms,
        tf_unrelated_messages: ts.unrelated_messages,
        tf_late_samples: ts.late_samples,
        samples: ds.samples,
        samples_accepted: ds.accepted,
        samples_rejected: ds.rejected,
        rejected,
        resets: fs.resets(),
        filter,
        frames: ds.frames,
        held_frames: ds.held_frames,
        first_frame_s: first,
        last_frame_s: sink.last,
        sim_duration_s,
        input_duration_s: counts.input_duration_s,
        rate_hz: config.driver.rate_hz,
        integrator: config.driver.sim.integrator.name(),
        dt_s: sink.last_dt,
        substeps: sink.substeps,
        particles,
        springs,
        capsules,
        max_penetration_m: sink.max_penetration,
        penetration: sink.pen.summary(),
        preset: counts.preset,
        max_distance_from_pelvis_m: sink.max_distance,
        non_finite_events,
        capped_frames: sink.capped,
        final_energy_j,
        output_messages,
        wall_s,
        realtime_factor: if wall_s > 0.0 {
            sim_duration_s / wall_s
        } else {
            0.0
        },
    })
}

/// The three output topics of a replay, on a new writer (a temporary until finished).
fn open_output(
    output: &Path,
    config: &ReplayConfig,
) -> Result<(BagWriter, [TopicId; 3]), ReplayError> {
    let topics = &config.topics;
    let mut writer = BagWriter::create(output, config.writer.clone())?;
    let qos = QosProfile::reliable(10);
    let ids = [
        writer.add_topic(&TopicSpec::new(
            &topics.points,
            PointCloud2::TYPE_NAME,
            PointCloud2::definition(),
            qos,
        ))?,
        writer.add_topic(&TopicSpec::new(
            &topics.markers,
            MarkerArray::TYPE_NAME,
            MarkerArray::definition(),
            qos,
        ))?,
        writer.add_topic(&TopicSpec::new(
            &topics.diagnostics,
            DiagnosticArray::TYPE_NAME,
            DiagnosticArray::definition(),
            qos,
        ))?,
    ];
    Ok((writer, ids))
}

/// Keeps simulating on the last pose for `config.settle_s` (hold() steps at most a second per
/// call).
fn settle(
    driver: &mut Driver,
    sink: &mut Sink,
    writer: &mut BagWriter,
    ids: &[TopicId; 3],
    diag_name: &str,
    config: &ReplayConfig,
    cancelled: &dyn Fn() -> bool,
) -> Result<(), ReplayError> {
    if config.settle_s > 0.0 && driver.sim().is_some() {
        let until = sink.last + config.settle_s;
        for _ in 0..(config.settle_s.ceil() as usize + 2) {
            if cancelled() {
                return Err(ReplayError::Cancelled);
            }
            let before = driver.stats().frames;
            driver.hold(until, &mut |e, s| sink.emit(e, s));
            sink.flush(driver, writer, ids, diag_name)?;
            if driver.stats().frames == before {
                break;
            }
        }
    }
    Ok(())
}

/// Whether `path` names a BVH file (by its extension).
pub fn is_bvh(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("bvh"))
}

/// Replays a BVH file: one sample per frame of the file, stamped from 0 s.
fn replay_bvh(
    input: &Path,
    output: &Path,
    config: &ReplayConfig,
    hooks: ReplayHooks<'_>,
) -> Result<ReplaySummary, ReplayError> {
    let start = Instant::now();
    let ReplayHooks {
        cancel,
        mut progress,
    } = hooks;
    let cancelled = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    let clip = ClipSource::open(input, config.bvh, &config.skeleton.naming)?;
    let mut driver = Driver::new(config.driver.clone())?;
    let (mut writer, ids) = open_output(output, config)?;
    let mut sink = Sink::new(config);
    let diag_name = format!("{}: cloth", config.node_fqn);
    let dt = clip.clip().frame_time();
    let n = clip.frames();
    for k in 0..n {
        if cancelled() {
            return Err(ReplayError::Cancelled);
        }
        let t = k as f64 * dt;
        driver.push(&clip.sample(t, t), &mut |e, s| sink.emit(e, s));
        sink.flush(&driver, &mut writer, &ids, &diag_name)?;
        if let Some(p) = progress.as_deref_mut() {
            if k % 64 == 0 {
                p(&Progress {
                    done_s: t,
                    total_s: clip.clip().duration(),
                    frames: driver.stats().frames,
                    wall_s: start.elapsed().as_secs_f64(),
                });
            }
        }
    }
    settle(
        &mut driver,
        &mut sink,
        &mut writer,
        &ids,
        &diag_name,
        config,
        &cancelled,
    )?;
    if driver.sim().is_none() {
        return Err(ReplayError::NoFrames {
            path: input.to_path_buf(),
            samples: driver.stats().samples,
            why: driver.filter().stats().describe(),
        });
    }
    let counts = InputCounts {
        storage: "bvh",
        source: "bvh",
        preset: clip.preset().name(),
        input_messages: BTreeMap::from([("bvh_frames".to_string(), n as u64)]),
        decode_errors: 0,
        skeleton_errors: 0,
        tf: Default::default(),
        input_duration_s: clip.clip().duration(),
    };
    finish(input, output, config, &driver, sink, writer, start, counts)
}
