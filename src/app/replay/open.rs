//! Stage "open": the input bag, its topics' types checked, and the skeleton source it is
//! read from.

use std::path::Path;

use super::{ReplayConfig, ReplayError};
use crate::app::params::SkeletonSource;
use crate::bag::{BagReader, StorageKind};
use crate::ros::msgs::cloth_sim::Skeleton;
use crate::ros::msgs::tf2_msgs::TFMessage;
use crate::ros::msgs::RosMessage;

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

/// A bag opened for a replay: the source picked and checked.
pub(super) struct OpenedBag {
    pub bag: BagReader,
    pub storage: StorageKind,
    /// The source the bag is read from: `tf` or `topic` (`demo` and `bvh` pick the one the
    /// bag has, `/tf` first).
    pub source: SkeletonSource,
}

/// Opens `input` and picks its source; refused when the bag has no input for it, or an
/// input topic of another type.
pub(super) fn open_bag(input: &Path, config: &ReplayConfig) -> Result<OpenedBag, ReplayError> {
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
    Ok(OpenedBag {
        bag,
        storage,
        source,
    })
}
