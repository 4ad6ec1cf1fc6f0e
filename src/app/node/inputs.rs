//! The node's inputs: the demo dancer and a BVH clip (which make their own samples and publish
//! their joints on `/tf`), `/tf`, the Skeleton topic and `/clock`, read without blocking.

use std::time::{Duration, Instant};

use log::{debug, info};

use super::log::RateLimited;
use super::pacing::wall_now;
use super::transport::{InputNeeds, Outlet, Transport};
use super::{Node, NodeError};
use crate::app::clip::ClipSource;
use crate::app::input::{skeleton_sample, TfSampler};
use crate::app::params::{NodeConfig, SkeletonSource};
use crate::ros::args::NameResolver;
use crate::ros::msgs::builtin_interfaces::Time;
use crate::ros::msgs::geometry_msgs::{
    Quaternion, Transform, TransformStamped, Vector3 as MsgVector3,
};
use crate::ros::msgs::std_msgs::Header;
use crate::ros::msgs::tf2_msgs::TFMessage;
use crate::skeleton::demo::HulaDancer;
use crate::skeleton::filter::RawSample;
use crate::skeleton::naming::FrameNaming;
use crate::skeleton::{Joint, Pose};

/// Messages taken from one subscription per loop turn (a flood cannot stall the loop).
pub const MAX_TAKE: usize = 64;
/// How often a node with no input yet says again what it waits for, s.
const WAITING_LOG_S: f64 = 10.0;

/// The demo dancer, its clock origin and its `/tf` frames.
pub struct Demo {
    /// The dancer.
    pub dancer: HulaDancer,
    /// "Now" at which the dance started.
    t0: Option<f64>,
    /// "Now" of the last sample: a clock that has not advanced gives no new sample.
    last_t: Option<f64>,
    /// When the next pose is due.
    pub next_tick: Instant,
    /// The published joint frames.
    pub frame_names: Vec<(Joint, String)>,
}

impl Demo {
    /// The configured dancer, its frames named under `namespace`.
    pub fn new(config: &NodeConfig, namespace: &str) -> Result<Demo, NodeError> {
        let dancer = HulaDancer::new(config.demo.dancer.clone())
            .map_err(|e| NodeError::Config(format!("demo: {e}")))?;
        Ok(Demo {
            dancer,
            t0: None,
            last_t: None,
            next_tick: Instant::now(),
            frame_names: demo_frames(config, namespace),
        })
    }

    /// The dancer's pose at clock time `t`, if the clock runs and has advanced since the last
    /// pose (a simulated clock may stand still or not have started). A clock that went back
    /// (a looping bag) restarts the dance.
    pub fn next_pose(&mut self, t: Option<f64>) -> Option<Pose> {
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

    /// The pose's joints on `/tf`, as `fixed_frame`'s children.
    fn publish_tf(&self, outlet: &mut impl Outlet, pose: &Pose, fixed_frame: &str) {
        let stamp = Time::from_secs_f64(pose.time);
        let transforms = self
            .frame_names
            .iter()
            .map(|(j, name)| {
                let p = pose.get(*j);
                TransformStamped::translation(
                    fixed_frame,
                    name,
                    stamp,
                    [p[0] as f64, p[1] as f64, p[2] as f64],
                )
            })
            .collect();
        outlet.publish_tf(TFMessage { transforms });
    }
}

/// A BVH clip played in a loop at its own frame rate (`skeleton.source = bvh`).
pub struct ClipPlayer {
    clip: ClipSource,
    /// "Now" at which the clip started.
    t0: Option<f64>,
    /// When the next frame of the file is due.
    pub next_tick: Instant,
    /// Published frame names: the file's joint names in the naming's prefix and suffix.
    frames: Vec<String>,
}

impl ClipPlayer {
    /// The player of the configured file, or `None` when the source is not bvh.
    pub fn new(config: &NodeConfig) -> Result<Option<ClipPlayer>, NodeError> {
        let s = &config.skeleton;
        if s.source != SkeletonSource::Bvh {
            return Ok(None);
        }
        let clip = ClipSource::open(std::path::Path::new(&s.bvh_file), s.bvh, &s.naming)
            .map_err(|e| NodeError::Config(format!("skeleton.bvh_file: {e}")))?;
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
    pub fn tick(
        &mut self,
        now: f64,
        outlet: &mut impl Outlet,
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
        outlet.publish_tf(self.transforms(t, now, fixed_frame));
        self.next_tick += Duration::from_secs_f64(period);
        if self.next_tick < Instant::now() {
            self.next_tick = Instant::now() + Duration::from_secs_f64(period);
        }
        Some(self.clip.sample(t, now))
    }

    /// The clip's joints at clip time `t`, stamped `now`.
    fn transforms(&self, t: f64, now: f64, fixed_frame: &str) -> TFMessage {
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
        TFMessage { transforms }
    }
}

/// The demo's published joint frames: the naming's own frames where a joint has one. With no
/// prefix or suffix and a namespace, the frames are prefixed with it (`two/pelvis`), so two
/// dancers in two namespaces do not fight over the same `/tf` frames.
pub fn demo_frames(config: &NodeConfig, namespace: &str) -> Vec<(Joint, String)> {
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

/// What a `tf` or `topic` node waits for before its first sample (None for the demo and a
/// BVH clip, which make their own).
pub fn waiting_for(config: &NodeConfig, resolver: &NameResolver) -> Option<String> {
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

/// The readers `config` needs.
pub fn needs(config: &NodeConfig) -> InputNeeds {
    let source = config.skeleton.source;
    InputNeeds {
        tf: !matches!(source, SkeletonSource::Demo | SkeletonSource::Bvh),
        skeleton: (source == SkeletonSource::Topic).then(|| config.skeleton.topic.clone()),
        clock: config.use_sim_time,
    }
}

/// The input side of the node's state.
pub(super) struct Inputs {
    pub demo: Demo,
    pub player: Option<ClipPlayer>,
    pub tf: TfSampler,
    /// The newest `/clock` time, with `use_sim_time`.
    pub clock: Option<f64>,
    pub decode_errors: u64,
    pub log: RateLimited,
    pub waiting_log: RateLimited,
    /// When the last sample the filter took arrived.
    pub last_input: Instant,
    /// Its stamp.
    pub last_input_stamp: Option<f64>,
}

impl Inputs {
    pub fn new(config: &NodeConfig, namespace: &str) -> Result<Inputs, NodeError> {
        let demo = Demo::new(config, namespace)?;
        let player = ClipPlayer::new(config)?;
        let mut tf = TfSampler::new(
            config.skeleton.naming.clone(),
            config.skeleton.fixed_frame.clone(),
        );
        tf.set_loop_backward(config.driver.filter.loop_backward_s);
        Ok(Inputs {
            demo,
            player,
            tf,
            clock: None,
            decode_errors: 0,
            log: RateLimited::new(5.0),
            waiting_log: RateLimited::new(WAITING_LOG_S),
            last_input: Instant::now(),
            last_input_stamp: None,
        })
    }

    /// "Now": the system clock, or with use_sim_time the newest /clock (none before the first).
    pub fn now(&self, config: &NodeConfig) -> Option<f64> {
        match (config.use_sim_time, self.clock) {
            (true, c) => c,
            (false, _) => Some(wall_now()),
        }
    }
}

impl<T: Transport, O: Outlet> Node<T, O> {
    /// Subscribes what the configuration needs and takes the newest `/clock`.
    pub(super) fn read_clock(&mut self) -> Result<(), NodeError> {
        self.transport.subscribe(&needs(&self.config))?;
        let mut newest = None;
        for _ in 0..MAX_TAKE {
            match self.transport.take_clock() {
                Some(Ok(c)) => newest = Some(c.clock.as_secs_f64()),
                None => break,
                Some(Err(e)) => {
                    self.inputs.decode_errors += 1;
                    debug!("bad /clock message: {e}");
                }
            }
        }
        if newest.is_some() {
            self.inputs.clock = newest;
        }
        if !self.config.use_sim_time {
            self.inputs.clock = None;
        }
        Ok(())
    }

    /// Takes `/tf_static` and `/tf` into the TF sampler (also used to place a Skeleton
    /// given in another frame).
    pub(super) fn read_tf(&mut self) {
        // The demo and a BVH clip publish /tf themselves (a reader of it in the same
        // participant would stall that writer under RustDDS, see the DDS transport).
        let source = self.config.skeleton.source;
        let reads_tf = !matches!(source, SkeletonSource::Demo | SkeletonSource::Bvh);
        for is_static in [true, false] {
            for _ in 0..MAX_TAKE {
                match self.transport.take_tf(is_static) {
                    Some(Ok(msg)) if reads_tf => self.insert_tf(&msg, is_static),
                    Some(Ok(_)) => {}
                    None => break,
                    Some(Err(e)) => {
                        self.inputs.decode_errors += 1;
                        let e = &e;
                        self.inputs
                            .log
                            .warn(wall_now(), || format!("undecodable TF message: {e}"));
                    }
                }
            }
        }
    }

    fn insert_tf(&mut self, msg: &TFMessage, is_static: bool) {
        let tf = &mut self.inputs.tf;
        let (refused, loops) = (tf.stats().refused_transforms, tf.stats().loops);
        let now_s = wall_now();
        tf.insert(msg, is_static, (now_s * 1e9) as i64, now_s);
        if tf.stats().loops > loops {
            info!(
                "/tf jumped back in time (a looping bag?): TF frames \
                 cleared, sampling from the new stamps"
            );
        }
        if tf.stats().refused_transforms > refused {
            self.inputs.log.warn(now_s, || {
                "refused a transform (NaN, zero quaternion, empty or \
                 self-parented frame)"
                    .to_string()
            });
        }
    }

    /// The samples of the selected source, then those of the Skeleton topic.
    pub(super) fn collect_samples(&mut self) -> Vec<RawSample> {
        let mut samples: Vec<RawSample> = Vec::new();
        let (config, inputs) = (&self.config, &mut self.inputs);
        let fixed_frame = &config.skeleton.fixed_frame;
        match config.skeleton.source {
            SkeletonSource::Demo => {
                if Instant::now() >= inputs.demo.next_tick {
                    if let Some(pose) = inputs.demo.next_pose(inputs.now(config)) {
                        if config.demo.publish_tf {
                            inputs.demo.publish_tf(&mut self.outlet, &pose, fixed_frame);
                        }
                        samples.push(RawSample::from_pose(&pose));
                    }
                    let period = Duration::from_secs_f64(1.0 / config.driver.rate_hz);
                    inputs.demo.next_tick += period;
                    // Behind by more than a frame (a slow step): skip, do not burst.
                    if inputs.demo.next_tick < Instant::now() {
                        inputs.demo.next_tick = Instant::now() + period;
                    }
                }
            }
            SkeletonSource::Tf => samples.extend(inputs.tf.sample(wall_now())),
            SkeletonSource::Topic => {}
            SkeletonSource::Bvh => {
                // With use_sim_time the clip waits for the first /clock, as the demo does.
                let now = inputs.now(config);
                if let (Some(p), Some(t)) = (inputs.player.as_mut(), now) {
                    samples.extend(p.tick(t, &mut self.outlet, fixed_frame));
                }
            }
        }
        self.take_skeletons(&mut samples);
        samples
    }

    /// Skeleton messages as samples; refused ones counted and reported.
    fn take_skeletons(&mut self, samples: &mut Vec<RawSample>) {
        for _ in 0..MAX_TAKE {
            let fixed_frame = &self.config.skeleton.fixed_frame;
            let inputs = &mut self.inputs;
            match self.transport.take_skeleton() {
                Some(Ok(msg)) => {
                    let receive_ns = (wall_now() * 1e9) as i64;
                    match skeleton_sample(&msg, receive_ns, fixed_frame, inputs.tf.buffer()) {
                        Ok(s) => samples.push(s),
                        Err(reason) => {
                            inputs.decode_errors += 1;
                            inputs
                                .log
                                .warn(wall_now(), || format!("skeleton sample refused: {reason}"));
                        }
                    }
                }
                None => break,
                Some(Err(e)) => {
                    inputs.decode_errors += 1;
                    inputs
                        .log
                        .warn(wall_now(), || format!("undecodable Skeleton message: {e}"));
                }
            }
        }
    }

    /// Nothing yet: says again, now and then, what the node waits for.
    pub(super) fn log_waiting(&mut self) {
        if self.inputs.last_input_stamp.is_some()
            || self.config.skeleton.source == SkeletonSource::Demo
        {
            return;
        }
        let what = waiting_for(&self.config, &self.resolver);
        if let Some(what) = what.filter(|_| self.inputs.waiting_log.due(wall_now())) {
            info!("still {what}");
        }
    }
}
