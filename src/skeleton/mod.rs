//! The human skeleton as the rest of the crate sees it: canonical joints and one pose sample.
//!
//! Everything that produces joint positions (the demo dancer, TF, the `Skeleton` topic, bags)
//! ends in a [`Pose`]; the body model (`sim::body`) turns a pose into capsules.
//!
//! - [`demo`]: the built-in procedural hula dancer (the default input) and its proportions.
//! - [`naming`]: which TF frame names carry each joint (canonical, ROS4HRI, BVH/CMU, Mixamo).
//! - [`bvh`]: BVH motion files (parser, forward kinematics, units and axes).
//! - [`smoothing`]: the one-euro filter against pose-estimator jitter.
//! - [`filter`]: validation of samples from any source (NaN, low confidence, stamps, teleports).

pub mod bvh;
pub mod demo;
pub mod filter;
pub mod naming;
pub mod smoothing;

/// Canonical joints, in the order of INTERFACE.md. The discriminant indexes [`Pose`] arrays.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[allow(missing_docs)]
pub enum Joint {
    Pelvis,
    Spine,
    Chest,
    Neck,
    Head,
    LeftHip,
    LeftKnee,
    LeftAnkle,
    LeftFoot,
    RightHip,
    RightKnee,
    RightAnkle,
    RightFoot,
    LeftShoulder,
    LeftElbow,
    LeftWrist,
    RightShoulder,
    RightElbow,
    RightWrist,
}

/// Number of canonical joints.
pub const JOINT_COUNT: usize = 19;

impl Joint {
    /// All joints in index order.
    pub const ALL: [Joint; JOINT_COUNT] = [
        Joint::Pelvis,
        Joint::Spine,
        Joint::Chest,
        Joint::Neck,
        Joint::Head,
        Joint::LeftHip,
        Joint::LeftKnee,
        Joint::LeftAnkle,
        Joint::LeftFoot,
        Joint::RightHip,
        Joint::RightKnee,
        Joint::RightAnkle,
        Joint::RightFoot,
        Joint::LeftShoulder,
        Joint::LeftElbow,
        Joint::LeftWrist,
        Joint::RightShoulder,
        Joint::RightElbow,
        Joint::RightWrist,
    ];

    /// Canonical name (`left_knee`), as used in frame names and `Skeleton.joint_names`.
    pub const fn name(self) -> &'static str {
        match self {
            Joint::Pelvis => "pelvis",
            Joint::Spine => "spine",
            Joint::Chest => "chest",
            Joint::Neck => "neck",
            Joint::Head => "head",
            Joint::LeftHip => "left_hip",
            Joint::LeftKnee => "left_knee",
            Joint::LeftAnkle => "left_ankle",
            Joint::LeftFoot => "left_foot",
            Joint::RightHip => "right_hip",
            Joint::RightKnee => "right_knee",
            Joint::RightAnkle => "right_ankle",
            Joint::RightFoot => "right_foot",
            Joint::LeftShoulder => "left_shoulder",
            Joint::LeftElbow => "left_elbow",
            Joint::LeftWrist => "left_wrist",
            Joint::RightShoulder => "right_shoulder",
            Joint::RightElbow => "right_elbow",
            Joint::RightWrist => "right_wrist",
        }
    }

    /// Index into pose arrays.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The joint with this canonical name.
    pub fn from_name(name: &str) -> Option<Joint> {
        Joint::ALL.iter().copied().find(|j| j.name() == name)
    }
}

/// The skeleton's tree as `(parent, child)` bones, root (pelvis) first; every joint but the
/// pelvis is the child of exactly one bone. Shoulders hang from the neck (the clavicles), as in
/// ROS4HRI's `torso` frame and BVH's `Spine1`/`Neck` junction.
pub const BONES: [(Joint, Joint); JOINT_COUNT - 1] = [
    (Joint::Pelvis, Joint::Spine),
    (Joint::Spine, Joint::Chest),
    (Joint::Chest, Joint::Neck),
    (Joint::Neck, Joint::Head),
    (Joint::Pelvis, Joint::LeftHip),
    (Joint::LeftHip, Joint::LeftKnee),
    (Joint::LeftKnee, Joint::LeftAnkle),
    (Joint::LeftAnkle, Joint::LeftFoot),
    (Joint::Pelvis, Joint::RightHip),
    (Joint::RightHip, Joint::RightKnee),
    (Joint::RightKnee, Joint::RightAnkle),
    (Joint::RightAnkle, Joint::RightFoot),
    (Joint::Neck, Joint::LeftShoulder),
    (Joint::LeftShoulder, Joint::LeftElbow),
    (Joint::LeftElbow, Joint::LeftWrist),
    (Joint::Neck, Joint::RightShoulder),
    (Joint::RightShoulder, Joint::RightElbow),
    (Joint::RightElbow, Joint::RightWrist),
];

impl Joint {
    /// The joint this one hangs from in [`BONES`] (`None` for the pelvis, the root).
    pub fn parent(self) -> Option<Joint> {
        BONES.iter().find(|(_, c)| *c == self).map(|(p, _)| *p)
    }

    /// The joints that must be measured before any sample is accepted: the pelvis and both legs
    /// down to the ankles (what a skirt hangs from and collides with).
    pub const ESSENTIAL: [Joint; 7] = [
        Joint::Pelvis,
        Joint::LeftHip,
        Joint::LeftKnee,
        Joint::LeftAnkle,
        Joint::RightHip,
        Joint::RightKnee,
        Joint::RightAnkle,
    ];

    /// Whether this joint is one of [`Joint::ESSENTIAL`].
    pub fn is_essential(self) -> bool {
        Joint::ESSENTIAL.contains(&self)
    }
}

/// One skeleton sample: joint positions (metres, in the fixed frame) at a time.
#[derive(Clone, Debug, PartialEq)]
pub struct Pose {
    /// Sample time in seconds (from the header stamp).
    pub time: f64,
    /// Position of each joint, indexed by [`Joint::index`].
    pub positions: [[f32; 3]; JOINT_COUNT],
}

impl Pose {
    /// Position of one joint.
    pub fn get(&self, joint: Joint) -> [f32; 3] {
        self.positions[joint.index()]
    }

    /// Linear blend between two poses: `t = 0` gives `self`, `t = 1` gives `other`.
    pub fn lerp(&self, other: &Pose, t: f32) -> Pose {
        let mut positions = self.positions;
        for (p, q) in positions.iter_mut().zip(other.positions.iter()) {
            for k in 0..3 {
                p[k] += (q[k] - p[k]) * t;
            }
        }
        Pose {
            time: self.time + (other.time - self.time) * t as f64,
            positions,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_in_index_order() {
        for (i, j) in Joint::ALL.iter().enumerate() {
            assert_eq!(j.index(), i);
            assert_eq!(Joint::from_name(j.name()), Some(*j));
        }
        assert_eq!(Joint::from_name("tail"), None);
    }

    #[test]
    fn bones_form_a_tree_rooted_at_the_pelvis() {
        assert_eq!(Joint::Pelvis.parent(), None);
        for j in Joint::ALL.iter().skip(1) {
            // Walking up from every joint reaches the pelvis in fewer steps than there are joints.
            let mut k = *j;
            let mut steps = 0;
            while let Some(p) = k.parent() {
                k = p;
                steps += 1;
                assert!(steps < JOINT_COUNT, "cycle above {:?}", j);
            }
            assert_eq!(k, Joint::Pelvis, "{:?} is not under the pelvis", j);
        }
    }
}
