//! `cloth_replay`'s engine: a recorded bag's skeleton input through the node's own code
//! ([`super::input`], [`super::Driver`], [`super::OutputBuilder`]) into an MCAP bag of the
//! node's outputs.
//!
//! Deterministic by construction: one simulation thread (the messages are encoded and written
//! in order on two more, from copies of each frame), simulated time from the messages' stamps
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

mod bvh;
mod drive;
mod encode;
mod open;
mod sample;
mod summary;
mod write;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use super::clip::ClipError;
use super::driver::{DriverConfig, DriverError};
use super::params::{NodeConfig, SkeletonConfig};
use crate::bag::{BagError, WriterOptions};
use crate::ros::args::{NameError, NameResolver, RosArgs};
use crate::ros::msgs::CdrError;
use crate::skeleton::bvh::BvhOptions;

pub use summary::ReplaySummary;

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

impl ReplayConfig {
    /// The replay of the node configured by `node` and named by `resolver`, with the
    /// command line's options (its BVH flags win over `skeleton.bvh_units` and
    /// `skeleton.bvh_up`).
    pub fn for_node(
        node: NodeConfig,
        resolver: &NameResolver,
        args: &super::cli::ReplayArgs,
    ) -> Result<Self, NameError> {
        let topics = ReplayTopics::resolve(resolver, &node.skeleton.topic)?;
        let mut bvh = args.bvh;
        bvh.units = args.units.unwrap_or(node.skeleton.bvh.units);
        bvh.up = args.up.unwrap_or(node.skeleton.bvh.up);
        let mut driver = node.driver;
        driver.layer_pass = args.layer_pass;
        Ok(ReplayConfig {
            driver,
            skeleton: node.skeleton,
            texture: node.texture,
            topics,
            node_fqn: resolver.fully_qualified_node_name(),
            settle_s: args.settle,
            writer: WriterOptions {
                compression: args.compression,
                ..Default::default()
            },
            bvh,
        })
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
    /// The node's parameters (files, `-p`) or names were refused.
    #[error(transparent)]
    Parameters(Box<dyn std::error::Error + Send + Sync>),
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

/// Whether `path` names a BVH file (by its extension).
pub fn is_bvh(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("bvh"))
}

/// The node's parameters as `cloth_node` would start with them: its defaults, then the
/// parameter files and `-p` of `ros` (undeclared names warned about and ignored).
pub fn node_config(ros: &RosArgs, resolver: &NameResolver) -> Result<NodeConfig, ReplayError> {
    let fqn = resolver.fully_qualified_node_name();
    let start = super::params::startup(ros, NODE_NAME, &fqn)
        .map_err(|e| ReplayError::Parameters(e.into()))?;
    for name in start.undeclared {
        log::warn!("parameter '{name}' is not declared by {NODE_NAME}; ignored");
    }
    Ok(start.config)
}

/// Replays `input` into `output` (see the module docs): the stages open, sample, drive
/// (and write), summarise.
pub fn replay(
    input: &Path,
    output: &Path,
    config: &ReplayConfig,
    hooks: ReplayHooks<'_>,
) -> Result<ReplaySummary, ReplayError> {
    if is_bvh(input) {
        return bvh::replay_bvh(input, output, config, hooks);
    }
    let start = Instant::now();
    let ReplayHooks {
        cancel,
        mut progress,
    } = hooks;
    let cancelled = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    let opened = open::open_bag(input, config)?;
    let mut run = drive::Run::start(output, config)?;
    let mut sampler = sample::BagSampler::new(config, opened.source);
    let mut reporter = ProgressReporter::new(&opened.bag, start);
    for m in opened.bag.messages() {
        if cancelled() {
            return Err(ReplayError::Cancelled);
        }
        let Some(samples) = sampler.samples(m) else {
            continue;
        };
        for sample in &samples {
            run.push(sample)?;
        }
        let frames = run.driver.stats().frames;
        reporter.report(progress.as_deref_mut(), m.log_time_ns, frames);
    }
    if let Some(sample) = sampler.last() {
        run.push(&sample)?;
    }
    run.settle(config, &cancelled)?;
    if run.driver.sim().is_none() {
        return Err(sampler.no_frames(input, &run.driver));
    }
    let storage = opened.storage;
    drop(opened);
    let counts = sampler.counts(storage, run.input_duration_s());
    summary::finish(input, output, config, run, start, counts)
}

/// Reports progress every 16 frames.
struct ProgressReporter {
    start: Instant,
    t_begin: u64,
    total_s: f64,
    frames_reported: u64,
}

impl ProgressReporter {
    fn new(bag: &crate::bag::BagReader, start: Instant) -> Self {
        let (t_begin, t_end) = bag.time_range().unwrap_or((0, 0));
        ProgressReporter {
            start,
            t_begin,
            total_s: (t_end - t_begin) as f64 * 1e-9,
            frames_reported: 0,
        }
    }

    fn report(&mut self, hook: Option<&mut (dyn FnMut(&Progress) + '_)>, log_ns: u64, frames: u64) {
        let Some(p) = hook else { return };
        if frames >= self.frames_reported + 16 {
            self.frames_reported = frames;
            p(&Progress {
                done_s: (log_ns as i64 - self.t_begin as i64) as f64 * 1e-9,
                total_s: self.total_s,
                frames,
                wall_s: self.start.elapsed().as_secs_f64(),
            });
        }
    }
}
