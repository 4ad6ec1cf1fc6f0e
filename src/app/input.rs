//! Skeleton input as the node receives it: `/tf` + `/tf_static` or the `Skeleton` topic, turned
//! into [`RawSample`]s for the [`super::Driver`]. `cloth_replay` runs this code on a bag's
//! messages with the log time as its clock; it follows `cloth_node`'s own TF input rule by
//! rule, so a recording replays as the live node ran it.
//!
//! Rules:
//! - **TF**: a sample is taken at the newest stamp of any joint frame (the frames the
//!   [`FrameNaming`] reads), once every joint frame has a transform at that time (each joint is
//!   its chain up to `skeleton.fixed_frame`, interpolated at the stamp), or, after a grace
//!   time of [`TF_GRACE_S`] without that, with the latest transform of the frames that lag.
//!   Stamps that do not advance make no sample, so a repeated or backward stamp is dropped
//!   here, before the filter.
//! - **Loops**: a `/tf` transform stamped more than `loop_backward_s` before its frame's newest
//!   one (a bag played with `--loop`, a restarted source) clears the dynamic frames, as tf2
//!   clears its buffer when time jumps back, and sampling starts again at the new stamps; the
//!   filter then sees the stamp jump back and resets the cloth. Without this the old, newer
//!   history would hide every sample of the second pass and the cloth would freeze.
//! - **Skeleton topic**: one sample per message, positions in `header.frame_id`; a frame other
//!   than the fixed frame (and not empty) is moved into it through TF (at the stamp, else the
//!   latest transform).
//! - **Stamps**: a zero stamp (a publisher that does not stamp) takes the receive time.

use std::collections::HashSet;

use crate::ros::msgs::builtin_interfaces::Time;
use crate::ros::msgs::cloth_sim::Skeleton;
use crate::ros::msgs::tf2_msgs::TFMessage;
use crate::ros::tf_buffer::{LookupTime, TfBuffer, TfError};
use crate::skeleton::filter::{RawSample, SampleError};
use crate::skeleton::naming::{FrameNaming, FrameTransform, Preset};

/// How long a TF sample waits for lagging joint frames, s (the node's `TF_GRACE`).
pub const TF_GRACE_S: f64 = 0.020;

/// A `Skeleton` message that cannot become a sample.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The joint arrays do not fit together.
    #[error(transparent)]
    Sample(#[from] SampleError),
    /// The message's frame cannot be moved into the fixed frame.
    #[error("skeleton in frame `{frame}` cannot be moved into `{fixed}`: {source}")]
    Frame {
        /// `header.frame_id`.
        frame: String,
        /// The fixed frame.
        fixed: String,
        /// The TF failure.
        source: TfError,
    },
}

/// Counts of the TF side of the input.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TfStats {
    /// `/tf` messages seen.
    pub messages: u64,
    /// `/tf_static` messages seen.
    pub static_messages: u64,
    /// Transforms refused (NaN, zero quaternion, empty or self-parented frames).
    pub refused_transforms: u64,
    /// `/tf` messages that carried no joint frame.
    pub unrelated_messages: u64,
    /// Samples made.
    pub samples: u64,
    /// Samples taken after the grace time with some joint frames lagging.
    pub late_samples: u64,
    /// Jumps back in time (loops) that cleared the dynamic frames.
    pub loops: u64,
}

/// Builds samples from `/tf` and `/tf_static` (see the module docs). The clock (`now_s`) is
/// the caller's: the wall clock live, the log time in a replay.
#[derive(Clone, Debug)]
pub struct TfSampler {
    buffer: TfBuffer,
    naming: FrameNaming,
    frames: HashSet<String>,
    fixed_frame: String,
    newest: Option<Time>,
    newest_since: Option<f64>,
    last_sampled: Option<Time>,
    loop_backward_ns: i64,
    /// Frames were cleared by a loop and not all have come back: a missing joint frame waits
    /// for the grace time, as a lagging one does.
    refilling: bool,
    stats: TfStats,
    /// Child frames seen while the naming is [`Preset::Auto`] (bounded).
    seen: HashSet<String>,
}

/// Most frame names remembered while looking for the preset of `auto`.
const MAX_SEEN_FRAMES: usize = 4096;

/// The stamp, or the receive time when it is unset (zero).
fn stamp_or(stamp: Time, receive_ns: i64) -> Time {
    if stamp.sec == 0 && stamp.nanosec == 0 {
        Time::from_nanos(receive_ns)
    } else {
        stamp
    }
}

fn frame_transform(iso: &nalgebra::Isometry3<f64>) -> FrameTransform {
    let t = iso.translation.vector;
    let q = iso.rotation.coords;
    FrameTransform {
        translation: [t.x, t.y, t.z],
        rotation: [q.x, q.y, q.z, q.w],
    }
}

impl TfSampler {
    /// A sampler for joints named by `naming`, composed up to `fixed_frame`.
    pub fn new(naming: FrameNaming, fixed_frame: impl Into<String>) -> Self {
        TfSampler {
            buffer: TfBuffer::new(64),
            frames: naming.frames().into_iter().map(str::to_string).collect(),
            naming,
            fixed_frame: fixed_frame.into(),
            newest: None,
            newest_since: None,
            last_sampled: None,
            loop_backward_ns: 500_000_000,
            refilling: false,
            stats: TfStats::default(),
            seen: HashSet::new(),
        }
    }

    /// The naming in use (for `auto`: the preset found on `/tf`, once one is).
    pub fn naming(&self) -> &FrameNaming {
        &self.naming
    }

    /// With `skeleton.preset = auto`: remembers `child` and switches to the preset whose
    /// essential frames have all been seen, once there is one.
    fn detect(&mut self, child: &str) {
        if self.naming.preset() != Preset::Auto {
            return;
        }
        if self.seen.len() < MAX_SEEN_FRAMES && self.seen.insert(child.to_string()) {
            if let Ok(n) = self.naming.fit(|f| self.seen.contains(f)) {
                self.frames = n.frames().into_iter().map(str::to_string).collect();
                self.naming = n;
                self.seen.clear();
            }
        }
    }

    /// How far back (s) a frame's stamp must jump to count as a loop (`skeleton.loop_backward`,
    /// the filter's threshold for the same event).
    pub fn set_loop_backward(&mut self, seconds: f64) {
        self.loop_backward_ns = (seconds.max(0.0) * 1e9).min(i64::MAX as f64) as i64;
    }

    /// True (and the dynamic frames cleared) if `msg` jumps back past the loop threshold.
    fn forget_on_loop(&mut self, msg: &TFMessage, receive_ns: i64) -> bool {
        let jumped = msg.transforms.iter().any(|t| {
            let stamp = stamp_or(t.header.stamp, receive_ns).to_nanos();
            self.buffer
                .newest_dynamic_ns(&t.child_frame_id)
                .is_some_and(|newest| newest - stamp > self.loop_backward_ns)
        });
        if jumped {
            self.buffer.clear_dynamic();
            self.restart();
            self.refilling = true;
            self.stats.loops += 1;
        }
        jumped
    }

    /// Read other joint frames or another fixed frame from now on (the buffer is kept).
    pub fn set_naming(&mut self, naming: FrameNaming, fixed_frame: &str) {
        self.frames = naming.frames().into_iter().map(str::to_string).collect();
        self.naming = naming;
        self.fixed_frame = fixed_frame.to_string();
        self.newest = None;
        self.newest_since = None;
    }

    /// Forget which stamp was sampled last (the source changed): the next joint stamp samples.
    pub fn restart(&mut self) {
        self.newest = None;
        self.newest_since = None;
        self.last_sampled = None;
    }

    /// The TF buffer (to move a `Skeleton` message's frame).
    pub fn buffer(&self) -> &TfBuffer {
        &self.buffer
    }

    /// Counters.
    pub fn stats(&self) -> TfStats {
        self.stats
    }

    /// Adds a `/tf` (`is_static` false) or `/tf_static` message received at `receive_ns`,
    /// at clock time `now_s`.
    pub fn insert(&mut self, msg: &TFMessage, is_static: bool, receive_ns: i64, now_s: f64) {
        if is_static {
            self.stats.static_messages += 1;
        } else {
            self.stats.messages += 1;
        }
        if !is_static {
            self.forget_on_loop(msg, receive_ns);
        }
        let mut related = false;
        for t in &msg.transforms {
            let mut t = t.clone();
            t.header.stamp = stamp_or(t.header.stamp, receive_ns);
            if self.buffer.insert(&t, is_static).is_err() {
                self.stats.refused_transforms += 1;
                continue;
            }
            if is_static {
                continue;
            }
            let child = t.child_frame_id.trim_start_matches('/');
            self.detect(child);
            if self.frames.contains(child) {
                related = true;
                if self.newest.is_none_or(|n| t.header.stamp > n) {
                    self.newest = Some(t.header.stamp);
                    self.newest_since = Some(now_s);
                }
            }
        }
        if !is_static && !related {
            self.stats.unrelated_messages += 1;
        }
    }

    /// When a sample held back for lagging frames falls due without further messages (clock
    /// time, as `sample`'s `now_s`): `None` when nothing newer than the last sample waits.
    pub fn due_at(&self) -> Option<f64> {
        let t = self.newest?;
        if self.last_sampled.is_some_and(|l| t <= l) {
            return None;
        }
        self.newest_since.map(|s| s + TF_GRACE_S)
    }

    /// The sample at the newest joint stamp, if it is due at clock time `now_s` (see the
    /// module docs).
    pub fn sample(&mut self, now_s: f64) -> Option<RawSample> {
        if self.naming.preset() == Preset::Auto {
            return None;
        }
        let t = self.newest?;
        if self.last_sampled.is_some_and(|l| t <= l) {
            return None;
        }
        let late = self
            .newest_since
            .is_some_and(|s| now_s - s >= TF_GRACE_S - 1e-9);
        let mut ready = true;
        let refilling = self.refilling;
        let buffer = &self.buffer;
        let fixed = self.fixed_frame.as_str();
        let positions =
            self.naming.resolve(
                |frame| match buffer.lookup(fixed, frame, LookupTime::At(t)) {
                    Ok(l) => Some(frame_transform(&l.transform)),
                    Err(TfError::Extrapolation { .. }) => {
                        ready = false;
                        if late {
                            buffer
                                .lookup(fixed, frame, LookupTime::Latest)
                                .ok()
                                .map(|l| frame_transform(&l.transform))
                        } else {
                            None
                        }
                    }
                    Err(TfError::UnknownFrame(_)) if refilling && !late => {
                        ready = false;
                        None
                    }
                    Err(_) => None,
                },
            );
        if !ready && !late {
            return None;
        }
        if !ready {
            self.stats.late_samples += 1;
        }
        self.last_sampled = Some(t);
        self.refilling = false;
        self.stats.samples += 1;
        Some(RawSample::from_positions(t.as_secs_f64(), &positions))
    }
}

/// A sample from a `Skeleton` message received at `receive_ns`. Positions in a frame other
/// than `fixed_frame` (and not empty) are moved into it through `tf`.
pub fn skeleton_sample(
    msg: &Skeleton,
    receive_ns: i64,
    fixed_frame: &str,
    tf: &TfBuffer,
) -> Result<RawSample, InputError> {
    let stamp = stamp_or(msg.header.stamp, receive_ns);
    let frame = msg.header.frame_id.trim_start_matches('/');
    let fixed = fixed_frame.trim_start_matches('/');
    let mut positions: Vec<[f64; 3]> = msg.positions.iter().map(|p| [p.x, p.y, p.z]).collect();
    if !frame.is_empty() && frame != fixed {
        let l = tf
            .lookup(fixed, frame, LookupTime::At(stamp))
            .or_else(|_| tf.lookup(fixed, frame, LookupTime::Latest))
            .map_err(|source| InputError::Frame {
                frame: frame.to_string(),
                fixed: fixed.to_string(),
                source,
            })?;
        for p in &mut positions {
            let q = l
                .transform
                .transform_point(&nalgebra::Point3::new(p[0], p[1], p[2]));
            *p = [q.x, q.y, q.z];
        }
    }
    Ok(RawSample::from_named(
        stamp.as_secs_f64(),
        &msg.joint_names,
        &positions,
        &msg.confidences,
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::geometry_msgs::{Point, TransformStamped};
    use crate::ros::msgs::std_msgs::Header;
    use crate::skeleton::demo::HulaDancer;
    use crate::skeleton::Joint;

    fn tf(parent: &str, child: &str, ns: i64, xyz: [f64; 3]) -> TransformStamped {
        TransformStamped::translation(parent, child, Time::from_nanos(ns), xyz)
    }

    fn dancer_tf(t: f64, ns: i64) -> TFMessage {
        let pose = HulaDancer::default().pose_at(t);
        TFMessage {
            transforms: Joint::ALL
                .iter()
                .map(|j| {
                    let p = pose.positions[j.index()];
                    tf(
                        "world",
                        j.name(),
                        ns,
                        [p[0] as f64, p[1] as f64, p[2] as f64],
                    )
                })
                .collect(),
        }
    }

    fn sampler() -> TfSampler {
        TfSampler::new(
            FrameNaming::new(Preset::Canonical, "", "", "").unwrap(),
            "world",
        )
    }

    #[test]
    fn a_tf_message_gives_one_sample_at_its_stamp() {
        let mut s = sampler();
        let ns = 1_700_000_000_250_000_000;
        s.insert(&dancer_tf(0.25, ns), false, ns + 5_000_000, 0.0);
        let sample = s.sample(0.0).unwrap();
        assert_eq!(sample.time, 1_700_000_000.25);
        let pose = HulaDancer::default().pose_at(0.25);
        for j in Joint::ALL {
            let (a, b) = (sample.joints[j.index()].unwrap(), pose.positions[j.index()]);
            assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-6), "{j:?}");
        }
        // Once only; a repeated or backward stamp makes none.
        assert!(s.sample(1.0).is_none());
        s.insert(&dancer_tf(0.25, ns), false, 0, 1.0);
        s.insert(&dancer_tf(0.24, ns - 10_000_000), false, 0, 1.0);
        assert!(s.sample(2.0).is_none());
    }

    /// One pass of the dancer at 100 Hz from `t0_ns`, each message sampled as it arrives.
    fn play_pass(s: &mut TfSampler, t0_ns: i64, n: usize, clock: &mut f64) -> Vec<RawSample> {
        (0..n)
            .filter_map(|k| {
                let t = k as f64 * 0.01;
                *clock += 0.01;
                s.insert(
                    &dancer_tf(t, t0_ns + k as i64 * 10_000_000),
                    false,
                    0,
                    *clock,
                );
                s.sample(*clock)
            })
            .collect()
    }

    #[test]
    fn a_looping_source_samples_again_from_its_first_stamp() {
        let mut s = sampler();
        let t0 = 1_000_000_000_000;
        let mut clock = 0.0;
        let first = play_pass(&mut s, t0, 200, &mut clock);
        assert_eq!(first.len(), 200);
        assert_eq!(s.stats().loops, 0);
        // The bag starts again: stamps 2 s back. Every message of the second pass samples.
        let second = play_pass(&mut s, t0, 200, &mut clock);
        assert_eq!(s.stats().loops, 1);
        assert_eq!(second.len(), 200, "the second pass froze");
        for (k, sample) in second.iter().enumerate() {
            let stamp = Time::from_nanos(t0 + k as i64 * 10_000_000);
            assert_eq!(sample.time, stamp.as_secs_f64());
            let pose = HulaDancer::default().pose_at(k as f64 * 0.01);
            let knee = sample.joints[Joint::LeftKnee.index()].unwrap();
            let want = pose.positions[Joint::LeftKnee.index()];
            assert!(
                (0..3).all(|i| (knee[i] - want[i]).abs() < 1e-6),
                "sample {k}"
            );
        }
        // Back by less than the threshold is no loop: dropped, as before.
        s.insert(&dancer_tf(1.5, t0 + 1_500_000_000), false, 0, clock + 0.01);
        assert!(s.sample(clock + 0.05).is_none());
        assert_eq!(s.stats().loops, 1);
    }

    #[test]
    fn after_a_loop_frames_split_over_messages_are_waited_for() {
        let mut s = sampler();
        let mut clock = 0.0;
        play_pass(&mut s, 5_000_000_000, 100, &mut clock);
        let mut msg = dancer_tf(0.0, 5_000_000_000);
        let rest = msg.transforms.split_off(5);
        s.insert(&msg, false, 0, clock);
        assert_eq!(s.stats().loops, 1);
        assert!(
            s.sample(clock + 0.001).is_none(),
            "waits for the other frames"
        );
        s.insert(&TFMessage { transforms: rest }, false, 0, clock + 0.002);
        let sample = s.sample(clock + 0.003).unwrap();
        assert!(sample.joints.iter().all(Option::is_some));
        assert_eq!(sample.time, 5.0);
    }

    #[test]
    fn auto_finds_the_preset_of_the_frames_on_tf() {
        let mut s = TfSampler::new(FrameNaming::new(Preset::Auto, "", "", "").unwrap(), "world");
        let bvh = FrameNaming::new(Preset::Bvh, "", "", "").unwrap();
        let pose = HulaDancer::default().pose_at(0.5);
        let ns = 1_000_000_000;
        let msg = TFMessage {
            transforms: Joint::ALL
                .iter()
                .filter_map(|j| {
                    let p = pose.positions[j.index()];
                    bvh.direct_frame(*j)
                        .map(|f| tf("world", f, ns, [p[0] as f64, p[1] as f64, p[2] as f64]))
                })
                .chain([tf("world", "Neck1", ns, [0.0, 0.0, 1.5])])
                .collect(),
        };
        assert!(
            s.sample(0.0).is_none(),
            "nothing before the preset is known"
        );
        s.insert(&msg, false, ns, 0.0);
        assert_eq!(s.naming().preset(), Preset::Bvh);
        let got = s.sample(0.0).unwrap();
        let knee = pose.positions[Joint::LeftKnee.index()];
        assert_eq!(got.joints[Joint::LeftKnee.index()], Some(knee));
    }

    #[test]
    fn zero_stamps_take_the_receive_time() {
        let mut s = sampler();
        s.insert(&dancer_tf(0.0, 0), false, 2_000_000_000, 0.0);
        assert_eq!(s.sample(0.0).unwrap().time, 2.0);
    }

    #[test]
    fn unrelated_frames_give_no_sample() {
        let mut s = sampler();
        let msg = TFMessage {
            transforms: vec![tf("world", "robot_base", 1, [1.0, 0.0, 0.0])],
        };
        s.insert(&msg, false, 1, 0.0);
        assert!(s.sample(1.0).is_none());
        assert_eq!(s.stats().unrelated_messages, 1);
    }

    #[test]
    fn a_lagging_frame_waits_for_the_grace_time_then_uses_its_latest() {
        let mut s = sampler();
        s.insert(&dancer_tf(0.0, 1_000_000_000), false, 0, 0.0);
        s.sample(0.0).unwrap();
        let mut msg = dancer_tf(0.01, 1_010_000_000);
        msg.transforms[Joint::LeftKnee.index()]
            .transform
            .translation
            .x = f64::NAN;
        s.insert(&msg, false, 0, 0.01);
        assert_eq!(s.stats().refused_transforms, 1);
        assert!(s.sample(0.015).is_none(), "waits for the knee");
        let late = s.sample(0.03).unwrap();
        let knee0 = HulaDancer::default().pose_at(0.0).positions[Joint::LeftKnee.index()];
        assert_eq!(late.joints[Joint::LeftKnee.index()], Some(knee0));
        assert_eq!(s.stats().late_samples, 1);
    }

    #[test]
    fn chains_compose_through_static_frames() {
        let mut s = sampler();
        s.insert(
            &TFMessage {
                transforms: vec![tf("world", "mocap", 0, [1.0, 0.0, 0.0])],
            },
            true,
            0,
            0.0,
        );
        let mut msg = dancer_tf(0.0, 1_000_000_000);
        for t in &mut msg.transforms {
            t.header.frame_id = "mocap".into();
        }
        s.insert(&msg, false, 0, 0.0);
        let a = s.sample(0.0).unwrap();
        let p = HulaDancer::default().pose_at(0.0).positions[0];
        assert!((a.joints[0].unwrap()[0] - (p[0] + 1.0)).abs() < 1e-6);
    }

    #[test]
    fn a_skeleton_in_another_frame_is_moved_into_the_fixed_frame() {
        let mut buffer = TfBuffer::default();
        buffer
            .insert(&tf("world", "camera", 0, [0.0, 2.0, 0.0]), true)
            .unwrap();
        let msg = Skeleton {
            header: Header {
                stamp: Time::from_nanos(3_000_000_000),
                frame_id: "camera".into(),
            },
            joint_names: vec!["pelvis".into(), "nose".into()],
            positions: vec![
                Point {
                    x: 0.0,
                    y: 0.0,
                    z: 1.0,
                };
                2
            ],
            confidences: vec![],
        };
        let s = skeleton_sample(&msg, 0, "world", &buffer).unwrap();
        assert_eq!(s.time, 3.0);
        assert_eq!(s.joints[0], Some([0.0, 2.0, 1.0]));
        assert_eq!(s.unknown_names, 1);
        let err = skeleton_sample(&msg, 0, "map", &buffer).unwrap_err();
        assert!(err.to_string().contains("`camera`"), "{err}");
    }
}
