//! Stage "sample": the bag's input messages, in log-time order, decoded into skeleton
//! samples as the live node makes them (TF sampled as it arrives, Skeletons placed through
//! TF), with what could not be decoded counted.

use std::collections::BTreeMap;
use std::path::Path;

use super::summary::InputCounts;
use super::{ReplayConfig, ReplayError};
use crate::app::driver::Driver;
use crate::app::input::{skeleton_sample, TfSampler};
use crate::app::params::SkeletonSource;
use crate::bag::{BagMessage, StorageKind};
use crate::ros::msgs::cloth_sim::Skeleton;
use crate::ros::msgs::tf2_msgs::TFMessage;
use crate::ros::msgs::{from_cdr_bytes, CdrError};
use crate::skeleton::filter::RawSample;

/// Turns input messages into samples.
pub(super) struct BagSampler<'a> {
    config: &'a ReplayConfig,
    source: SkeletonSource,
    tf: TfSampler,
    input_messages: BTreeMap<String, u64>,
    decode_errors: u64,
    first_decode_error: Option<String>,
    skeleton_errors: u64,
    first_skeleton_error: Option<String>,
}

impl<'a> BagSampler<'a> {
    /// A sampler for `source` (`tf` or `topic`).
    pub fn new(config: &'a ReplayConfig, source: SkeletonSource) -> Self {
        let mut tf = TfSampler::new(config.skeleton.naming.clone(), &config.skeleton.fixed_frame);
        tf.set_loop_backward(config.driver.filter.loop_backward_s);
        BagSampler {
            config,
            source,
            tf,
            input_messages: BTreeMap::new(),
            decode_errors: 0,
            first_decode_error: None,
            skeleton_errors: 0,
            first_skeleton_error: None,
        }
    }

    /// The samples `m` completes; `None` for a message of no input topic.
    pub fn samples(&mut self, m: &BagMessage) -> Option<Vec<RawSample>> {
        let topics = &self.config.topics;
        let is_tf = m.topic == topics.tf;
        let is_static = m.topic == topics.tf_static;
        let is_skel = m.topic == topics.skeleton;
        if !(is_tf || is_static || is_skel) {
            return None;
        }
        *self.input_messages.entry(m.topic.clone()).or_default() += 1;
        let receive_ns = m.log_time_ns as i64;
        let mut samples: Vec<RawSample> = Vec::new();
        if is_tf || is_static {
            let now_s = receive_ns as f64 * 1e-9;
            // The live node samples continuously: a sample whose grace time ran out before
            // this message arrived is taken first.
            let sampling = self.source == SkeletonSource::Tf;
            if sampling {
                samples.extend(self.tf.sample(now_s));
            }
            match from_cdr_bytes::<TFMessage>(&m.data) {
                Ok(msg) => self.tf.insert(&msg, is_static, receive_ns, now_s),
                Err(e) => self.note_decode(m, e),
            }
            if sampling {
                samples.extend(self.tf.sample(now_s));
            }
        } else if self.source == SkeletonSource::Topic {
            samples.extend(self.skeleton(m));
        }
        Some(samples)
    }

    /// A Skeleton message as a sample, if it decodes and can be placed.
    fn skeleton(&mut self, m: &BagMessage) -> Option<RawSample> {
        let msg = match from_cdr_bytes::<Skeleton>(&m.data) {
            Ok(msg) => msg,
            Err(e) => {
                self.note_decode(m, e);
                return None;
            }
        };
        let fixed_frame = &self.config.skeleton.fixed_frame;
        let receive_ns = m.log_time_ns as i64;
        match skeleton_sample(&msg, receive_ns, fixed_frame, self.tf.buffer()) {
            Ok(s) => Some(s),
            Err(e) => {
                self.skeleton_errors += 1;
                self.first_skeleton_error.get_or_insert_with(|| {
                    format!("{} at log time {} ns: {e}", m.topic, m.log_time_ns)
                });
                None
            }
        }
    }

    fn note_decode(&mut self, m: &BagMessage, e: CdrError) {
        self.decode_errors += 1;
        self.first_decode_error
            .get_or_insert_with(|| format!("{} at log time {} ns: {e}", m.topic, m.log_time_ns));
    }

    /// A TF sample still waiting for lagging frames, taken once its grace time is over.
    pub fn last(&mut self) -> Option<RawSample> {
        (self.source == SkeletonSource::Tf)
            .then(|| self.tf.sample(f64::INFINITY))
            .flatten()
    }

    /// Why a replay made no frames: the filter's counters, and what the input side saw.
    pub fn no_frames(self, input: &Path, driver: &Driver) -> ReplayError {
        let config = self.config;
        let mut why = vec![driver.filter().stats().describe()];
        let ts = self.tf.stats();
        if self.source == SkeletonSource::Tf && ts.unrelated_messages > 0 {
            let frames = config.skeleton.naming.frames();
            why.push(format!(
                "{} of {} {} messages carried none of the joint frames ({}, ...) under `{}`: check \
                 skeleton.preset, skeleton.body_id, skeleton.frame_prefix, \
                 skeleton.frame_suffix and skeleton.fixed_frame",
                ts.unrelated_messages,
                ts.messages,
                config.topics.tf,
                frames
                    .iter()
                    .take(3)
                    .copied()
                    .collect::<Vec<_>>()
                    .join(", "),
                config.skeleton.fixed_frame
            ));
        }
        let (d, s) = (self.decode_errors, self.skeleton_errors);
        why.extend(
            self.first_decode_error
                .map(|e| format!("{d} undecodable, first: {e}")),
        );
        why.extend(
            self.first_skeleton_error
                .map(|e| format!("{s} refused, first: {e}")),
        );
        ReplayError::NoFrames {
            path: input.to_path_buf(),
            samples: driver.stats().samples,
            why: why.join("; "),
        }
    }

    /// What the input side counted.
    pub fn counts(self, storage: StorageKind, input_duration_s: f64) -> InputCounts {
        InputCounts {
            storage: match storage {
                StorageKind::Sqlite3 => "sqlite3",
                StorageKind::Mcap => "mcap",
            },
            source: self.source.name(),
            preset: self.config.skeleton.naming.preset().name(),
            input_messages: self.input_messages,
            decode_errors: self.decode_errors,
            skeleton_errors: self.skeleton_errors,
            tf: self.tf.stats(),
            input_duration_s,
        }
    }
}
