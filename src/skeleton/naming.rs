//! Which TF frames carry each canonical joint, for `skeleton.source = tf`.
//!
//! By default a joint is the frame `<prefix><joint><suffix>` with the canonical joint name
//! (`left_knee`). A [`Preset`] maps the joints onto a common convention instead:
//!
//! - `ros4hri` (alias `rep155`): the human frames of REP-155 and the ROS4HRI `human_description`
//!   URDF, every name suffixed with the body id: `body_<id>` (origin at the mid-point of the
//!   hips, x forward, z up), `torso_<id>` (the shoulder line: its link origin sits
//!   `torso_height` above the waist and the arms hang from it), `head_<id>`,
//!   `l_shoulder_<id>`, `l_elbow_<id>`, `l_wrist_<id>`, `l_hip_<id>`, `l_knee_<id>`,
//!   `l_ankle_<id>` and the `r_` twins. The model has no spine, chest or foot frames; they are
//!   derived (see [`FrameSource`]): spine and chest on the line from `body` to `torso` at the
//!   heights of our proportions (0.35 and 0.66 of the way, from
//!   [`super::demo::Proportions`]: (0.630 − 0.530)/(0.818 − 0.530) and
//!   (0.720 − 0.530)/(0.818 − 0.530)); the neck is `torso` itself; each foot (ball of the foot)
//!   is 0.124 m ahead of and 0.045 m below the ankle along the body frame's axes (our foot
//!   proportions at `human_description`'s default height, 1.65 m).
//! - `bvh` (alias `cmu`): the CMU motion-capture BVH names (`Hips`, `Spine`, `Spine1`, `Neck`,
//!   `Neck1`, `Head`, `LeftUpLeg`, `LeftLeg`, `LeftFoot`, `LeftToeBase`, `LeftArm`,
//!   `LeftForeArm`, `LeftHand`, ...). A BVH joint sits at the *start* of its bone, so
//!   `LeftUpLeg` is the hip, `LeftLeg` the knee, `LeftFoot` the ankle, `LeftToeBase` the ball of
//!   the foot, `LeftArm` the shoulder (`LeftShoulder` is the clavicle's root and is not used).
//!   CMU's `Neck` coincides with `Spine1` (zero offset), so the chest is the mid-point of
//!   `Spine` and `Spine1`; CMU's `Head` is the base of the skull, so the head centre is
//!   extrapolated half a neck segment above it (`Neck1` → `Head`, t = 1.5; the end site lies
//!   about one segment above).
//! - `mixamo`: Adobe Mixamo rigs (`mixamorig:Hips`, `mixamorig:Spine`, `mixamorig:Spine2`,
//!   `mixamorig:Neck`, `mixamorig:LeftUpLeg`, ...), with the same start-of-bone rule; the head
//!   centre is the mid-point of `mixamorig:Head` and `mixamorig:HeadTop_End`. The spine and
//!   chest are `Spine` and `Spine2` (the rig's waist and rib cage), an approximation.
//!
//! - `daz` (alias `poser`): Daz/Poser figures (`hip`, `abdomen`, `chest`, `neck`, `head`,
//!   `lThigh`, `lShin`, `lFoot`, `lShldr`, `lForeArm`, `lHand`, ...), as in B. Hahne's
//!   Daz-friendly CMU conversion. Start-of-bone joints again: `lThigh` is the hip (`lButtock`
//!   above it is the buttock's root, not used), `lShin` the knee, `lFoot` the ankle, `lShldr` the
//!   shoulder (`lCollar` is the clavicle). `head` is the base of the skull, so the head centre is
//!   one neck segment above it (`neck` → `head`, t = 2). The foot's End Site (the toe) is no
//!   frame, so the ball of the foot is the ROS4HRI offset from the ankle in the `hip` frame's
//!   axes.
//!
//! Prefix and suffix decorate every name of every preset (`dancer1/` + `Hips`), so one TF tree
//! can hold several bodies.

use std::collections::HashMap;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use thiserror::Error;

use super::{Joint, JOINT_COUNT};

/// A naming convention for the joint frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Preset {
    /// `<prefix><canonical joint name><suffix>`.
    Canonical,
    /// REP-155 / ROS4HRI human frames, suffixed with the body id.
    Ros4hri,
    /// CMU-style BVH joint names.
    Bvh,
    /// Mixamo rig bone names (`mixamorig:` namespace).
    Mixamo,
    /// Daz/Poser figure names (`hip`, `abdomen`, `lThigh`, ...).
    Daz,
    /// Xsens MVN segment names (`Pelvis`, `L3`, `T8`, `RightUpperLeg`, ...).
    Xsens,
    /// OptiTrack Motive skeleton bone names (`Hip`, `Ab`, `Chest`, `LThigh`, ...).
    Optitrack,
    /// Unity / VRM humanoid bone names (`hips`, `spine`, `leftUpperLeg`, ...).
    Vrm,
    /// `skeleton.joint_map`: a `joint:frame` entry per joint.
    Custom,
    /// Whichever preset's frames the input has (resolved by [`FrameNaming::fit`]).
    Auto,
}

impl Preset {
    /// Every preset.
    pub const ALL: [Preset; 10] = [
        Preset::Canonical,
        Preset::Ros4hri,
        Preset::Bvh,
        Preset::Mixamo,
        Preset::Daz,
        Preset::Xsens,
        Preset::Optitrack,
        Preset::Vrm,
        Preset::Custom,
        Preset::Auto,
    ];

    /// The preset's parameter value (`skeleton.preset`).
    pub const fn name(self) -> &'static str {
        match self {
            Preset::Canonical => "canonical",
            Preset::Ros4hri => "ros4hri",
            Preset::Bvh => "bvh",
            Preset::Mixamo => "mixamo",
            Preset::Daz => "daz",
            Preset::Xsens => "xsens",
            Preset::Optitrack => "optitrack",
            Preset::Vrm => "vrm",
            Preset::Custom => "custom",
            Preset::Auto => "auto",
        }
    }

    /// The preset named `name` (case-insensitive; surrounding spaces ignored). `""`, `canonical`
    /// and `none` give [`Preset::Canonical`]; `rep155` is an alias of `ros4hri`, `cmu` of `bvh`.
    pub fn from_name(name: &str) -> Result<Preset, NamingError> {
        match name.trim().to_ascii_lowercase().as_str() {
            "" | "canonical" | "none" => Ok(Preset::Canonical),
            "ros4hri" | "rep155" | "rep-155" => Ok(Preset::Ros4hri),
            "bvh" | "cmu" => Ok(Preset::Bvh),
            "mixamo" => Ok(Preset::Mixamo),
            "daz" | "poser" => Ok(Preset::Daz),
            "auto" => Ok(Preset::Auto),
            "xsens" | "mvn" => Ok(Preset::Xsens),
            "optitrack" | "motive" => Ok(Preset::Optitrack),
            "vrm" | "unity" => Ok(Preset::Vrm),
            "custom" => Ok(Preset::Custom),
            _ => Err(NamingError::UnknownPreset {
                name: name.to_string(),
            }),
        }
    }
}

/// A frame naming that cannot be used.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum NamingError {
    /// `skeleton.preset` names no preset.
    #[error(
        "unknown skeleton preset `{name}`: expected one of canonical, ros4hri (rep155), bvh (cmu), mixamo, daz (poser), xsens (mvn), optitrack (motive), vrm (unity), custom, auto"
    )]
    UnknownPreset {
        /// The name given.
        name: String,
    },
    /// The ROS4HRI preset needs the body id that suffixes every frame (`l_hip_<id>`).
    #[error(
        "the ros4hri preset needs a body id (frames are named like `body_<id>`), got an empty one"
    )]
    MissingBodyId,
    /// A `skeleton.joint_map` entry that cannot be used.
    #[error("skeleton.joint_map entry {entry:?}: {reason}")]
    BadJointMap {
        /// The entry.
        entry: String,
        /// Why.
        reason: String,
    },
    /// The custom map leaves essential joints out.
    #[error("skeleton.joint_map has no frame for the essential joints {joints} (entries are `joint:frame`, e.g. `pelvis:hip`)")]
    MissingEssential {
        /// The joints, comma-separated.
        joints: String,
    },
    /// A prefix, suffix or body id that would make an invalid tf2 frame name.
    #[error("frame name part `{part}` = {value:?} is invalid: {reason}")]
    InvalidPart {
        /// Which part: `prefix`, `suffix` or `body_id`.
        part: &'static str,
        /// Its value.
        value: String,
        /// Why it is invalid.
        reason: &'static str,
    },
}

/// Where a joint's position comes from in TF.
#[derive(Clone, Debug, PartialEq)]
pub enum FrameSource {
    /// The origin of this frame.
    Frame(String),
    /// `from + t·(to − from)` between two frame origins: t = 0.5 is the mid-point, t > 1
    /// extrapolates beyond `to`.
    Lerp {
        /// Frame at t = 0.
        from: String,
        /// Frame at t = 1.
        to: String,
        /// Position along the line.
        t: f64,
    },
    /// A fixed offset (m) from `frame`'s origin, expressed in the axes of frame `axes`.
    Offset {
        /// Frame whose origin is offset.
        frame: String,
        /// Frame whose orientation gives the offset's axes.
        axes: String,
        /// Offset along x, y, z of `axes`.
        offset: [f64; 3],
    },
}

impl FrameSource {
    /// The frames this source reads.
    pub fn frames(&self) -> Vec<&str> {
        match self {
            FrameSource::Frame(f) => vec![f],
            FrameSource::Lerp { from, to, .. } => vec![from, to],
            FrameSource::Offset { frame, axes, .. } => vec![frame, axes],
        }
    }
}

/// A frame's pose in the fixed frame, as a TF lookup returns it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameTransform {
    /// Origin of the frame in the fixed frame (m).
    pub translation: [f64; 3],
    /// Orientation as a quaternion `[x, y, z, w]` (as `geometry_msgs/Quaternion`).
    pub rotation: [f64; 4],
}

impl FrameTransform {
    /// A frame at `translation` with the fixed frame's orientation.
    pub fn at(translation: [f64; 3]) -> FrameTransform {
        FrameTransform {
            translation,
            rotation: [0.0, 0.0, 0.0, 1.0],
        }
    }
}

/// The TF frame (or derivation) for every canonical joint.
///
/// ```
/// use cloth_sim::skeleton::naming::{FrameNaming, FrameSource, Preset};
/// use cloth_sim::skeleton::Joint;
/// let n = FrameNaming::new(Preset::Ros4hri, "", "", "b1").unwrap();
/// assert_eq!(n.source(Joint::LeftKnee), &FrameSource::Frame("l_knee_b1".into()));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct FrameNaming {
    preset: Preset,
    sources: Vec<FrameSource>,
    prefix: String,
    suffix: String,
    body_id: String,
}

fn check_part(part: &'static str, value: &str) -> Result<(), NamingError> {
    let bad = |reason| {
        Err(NamingError::InvalidPart {
            part,
            value: value.to_string(),
            reason,
        })
    };
    if value.chars().any(|c| c.is_whitespace() || c.is_control()) {
        return bad("frame names cannot contain whitespace");
    }
    if part == "prefix" && value.starts_with('/') {
        return bad("tf2 frame names cannot start with '/'");
    }
    Ok(())
}

impl FrameNaming {
    /// The naming of `preset`, every name wrapped in `prefix` and `suffix`. `body_id` is used
    /// by [`Preset::Ros4hri`] only (and required there).
    pub fn new(
        preset: Preset,
        prefix: &str,
        suffix: &str,
        body_id: &str,
    ) -> Result<FrameNaming, NamingError> {
        check_part("prefix", prefix)?;
        check_part("suffix", suffix)?;
        check_part("body_id", body_id)?;
        if preset == Preset::Ros4hri && body_id.is_empty() {
            return Err(NamingError::MissingBodyId);
        }
        let name = |base: &str| -> String {
            match preset {
                Preset::Ros4hri => format!("{prefix}{base}_{body_id}{suffix}"),
                _ => format!("{prefix}{base}{suffix}"),
            }
        };
        let frame = |base: &str| FrameSource::Frame(name(base));
        let sources: Vec<FrameSource> = match preset {
            // Until fitted, auto reads the canonical names.
            Preset::Canonical | Preset::Auto => {
                Joint::ALL.iter().map(|j| frame(j.name())).collect()
            }
            Preset::Ros4hri => ros4hri_sources(&name),
            Preset::Daz => daz_sources(&name),
            Preset::Xsens | Preset::Optitrack | Preset::Vrm => vendor_sources(preset, &name),
            // Filled in by `FrameNaming::custom`; nothing until then.
            Preset::Custom => vec![FrameSource::Frame(String::new()); JOINT_COUNT],
            Preset::Bvh | Preset::Mixamo => bvh_sources(preset, &name),
        };
        debug_assert_eq!(sources.len(), JOINT_COUNT);
        Ok(FrameNaming {
            preset,
            sources,
            prefix: prefix.to_string(),
            suffix: suffix.to_string(),
            body_id: body_id.to_string(),
        })
    }

    /// The `custom` naming of `skeleton.joint_map`: one `joint:frame` entry per joint (the
    /// canonical joint name, a colon, the frame name, which the prefix and suffix decorate).
    /// Every essential joint needs an entry; a joint without one is missing (synthesised by
    /// the filter).
    pub fn custom(prefix: &str, suffix: &str, map: &[String]) -> Result<FrameNaming, NamingError> {
        let mut n = FrameNaming::new(Preset::Custom, prefix, suffix, "")?;
        let bad = |entry: &str, reason: String| NamingError::BadJointMap {
            entry: entry.to_string(),
            reason,
        };
        let mut seen = [false; JOINT_COUNT];
        for entry in map {
            let Some((joint, frame)) = entry.split_once(':') else {
                return Err(bad(entry, "expected `joint:frame`".into()));
            };
            let (joint, frame) = (joint.trim(), frame.trim());
            let j = Joint::from_name(joint).ok_or_else(|| {
                bad(
                    entry,
                    format!(
                        "unknown joint `{joint}` (one of {})",
                        Joint::ALL.map(|j| j.name()).join(", ")
                    ),
                )
            })?;
            if frame.is_empty() || frame.chars().any(char::is_whitespace) {
                return Err(bad(
                    entry,
                    "the frame name is empty or has whitespace".into(),
                ));
            }
            if std::mem::replace(&mut seen[j.index()], true) {
                return Err(bad(entry, format!("`{joint}` is mapped twice")));
            }
            n.sources[j.index()] = FrameSource::Frame(format!("{prefix}{frame}{suffix}"));
        }
        let missing: Vec<&str> = Joint::ESSENTIAL
            .iter()
            .filter(|j| !seen[j.index()])
            .map(|j| j.name())
            .collect();
        if !missing.is_empty() {
            return Err(NamingError::MissingEssential {
                joints: missing.join(", "),
            });
        }
        Ok(n)
    }

    /// The frames the essential joints ([`Joint::ESSENTIAL`]) read that `has` does not know,
    /// as `joint (frame)`.
    pub fn missing_essential(&self, has: &impl Fn(&str) -> bool) -> Vec<String> {
        Joint::ESSENTIAL
            .iter()
            .flat_map(|j| {
                self.source(*j)
                    .frames()
                    .into_iter()
                    .filter(|f| !has(f))
                    .map(move |f| format!("{} ({f})", j.name()))
            })
            .collect()
    }

    /// This naming if the input (`has`: is this frame there?) has every frame of its
    /// essential joints and it is not [`Preset::Auto`]; else the preset (same prefix, suffix
    /// and body id) that has them all and the most frames overall. The error lists what the
    /// configured naming misses.
    pub fn fit(&self, has: impl Fn(&str) -> bool) -> Result<FrameNaming, String> {
        let missing = self.missing_essential(&has);
        if (self.preset != Preset::Auto && missing.is_empty()) || self.preset == Preset::Custom {
            if self.preset == Preset::Custom && !missing.is_empty() {
                return Err(format!(
                    "skeleton.joint_map: the input has no frame for {}",
                    missing.join(", ")
                ));
            }
            return Ok(self.clone());
        }
        let mut best: Option<(usize, FrameNaming)> = None;
        for p in Preset::ALL {
            let Ok(n) = FrameNaming::new(p, &self.prefix, &self.suffix, &self.body_id) else {
                continue;
            };
            if matches!(p, Preset::Auto | Preset::Custom) || !n.missing_essential(&has).is_empty() {
                continue;
            }
            let found = n.frames().iter().filter(|f| has(f)).count();
            if best.as_ref().is_none_or(|(b, _)| found > *b) {
                best = Some((found, n));
            }
        }
        match best {
            Some((_, n)) => Ok(n),
            None if self.preset == Preset::Auto => Err(format!(
                "skeleton.preset = auto: no preset ({}) finds the essential joints; as canonical \
                 it misses {}",
                Preset::ALL[..Preset::ALL.len() - 2]
                    .iter()
                    .map(|p| p.name())
                    .collect::<Vec<_>>()
                    .join(", "),
                missing.join(", ")
            )),
            None => Err(format!(
                "skeleton.preset = {} misses essential joints: {}, and no other preset finds them",
                self.preset.name(),
                missing.join(", ")
            )),
        }
    }

    /// The naming from the node's parameters: `skeleton.preset` (a preset name),
    /// `skeleton.frame_prefix`, `skeleton.frame_suffix` and the ROS4HRI body id.
    pub fn from_params(
        preset: &str,
        prefix: &str,
        suffix: &str,
        body_id: &str,
    ) -> Result<FrameNaming, NamingError> {
        FrameNaming::new(Preset::from_name(preset)?, prefix, suffix, body_id)
    }

    /// The preset in use.
    pub fn preset(&self) -> Preset {
        self.preset
    }

    /// Where `joint` comes from.
    pub fn source(&self, joint: Joint) -> &FrameSource {
        &self.sources[joint.index()]
    }

    /// The frame that carries `joint` directly, if it is not derived (e.g. to publish the demo
    /// dancer's joints under this naming).
    pub fn direct_frame(&self, joint: Joint) -> Option<&str> {
        match self.source(joint) {
            FrameSource::Frame(f) => Some(f),
            _ => None,
        }
    }

    /// Every frame any joint reads, each once, in joint order.
    pub fn frames(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        for s in &self.sources {
            for f in s.frames() {
                if !f.is_empty() && !out.contains(&f) {
                    out.push(f);
                }
            }
        }
        out
    }

    /// Every joint's position in the fixed frame, given a TF lookup of a frame's pose there.
    /// A joint is `None` when a frame it needs is missing, or a rotation it needs is not a
    /// usable quaternion. Each frame is looked up once.
    pub fn resolve(
        &self,
        mut lookup: impl FnMut(&str) -> Option<FrameTransform>,
    ) -> [Option<[f64; 3]>; JOINT_COUNT] {
        let mut cache: HashMap<&str, Option<FrameTransform>> = HashMap::new();
        let mut get = |f| cached(&mut cache, &mut lookup, f);
        let mut out = [None; JOINT_COUNT];
        for (o, s) in out.iter_mut().zip(self.sources.iter()) {
            *o = match s {
                FrameSource::Frame(f) => get(f).map(|x| x.translation),
                FrameSource::Lerp { from, to, t } => match (get(from), get(to)) {
                    (Some(a), Some(b)) => {
                        let (a, b) = (a.translation, b.translation);
                        Some([
                            a[0] + t * (b[0] - a[0]),
                            a[1] + t * (b[1] - a[1]),
                            a[2] + t * (b[2] - a[2]),
                        ])
                    }
                    _ => None,
                },
                FrameSource::Offset {
                    frame,
                    axes,
                    offset,
                } => match (get(frame), get(axes)) {
                    (Some(p), Some(r)) => rotate(r.rotation, *offset).map(|d| {
                        let p = p.translation;
                        [p[0] + d[0], p[1] + d[1], p[2] + d[2]]
                    }),
                    _ => None,
                },
            };
            if let Some(p) = o {
                if !p.iter().all(|x| x.is_finite()) {
                    *o = None;
                }
            }
        }
        out
    }
}

/// ROS4HRI (REP-155): the body's own frames, spine and chest between `body` and `torso`,
/// the feet ahead of the ankles.
fn ros4hri_sources(name: &dyn Fn(&str) -> String) -> Vec<FrameSource> {
    let frame = |base: &str| FrameSource::Frame(name(base));
    let lerp = |from: &str, to: &str, t: f64| FrameSource::Lerp {
        from: name(from),
        to: name(to),
        t,
    };
    Joint::ALL
        .iter()
        .map(|j| match j {
            Joint::Pelvis => frame("body"),
            Joint::Spine => lerp("body", "torso", 0.35),
            Joint::Chest => lerp("body", "torso", 0.66),
            Joint::Neck => frame("torso"),
            Joint::Head => frame("head"),
            Joint::LeftHip => frame("l_hip"),
            Joint::LeftKnee => frame("l_knee"),
            Joint::LeftAnkle => frame("l_ankle"),
            Joint::LeftFoot => FrameSource::Offset {
                frame: name("l_ankle"),
                axes: name("body"),
                offset: [0.124, 0.0, -0.045],
            },
            Joint::RightHip => frame("r_hip"),
            Joint::RightKnee => frame("r_knee"),
            Joint::RightAnkle => frame("r_ankle"),
            Joint::RightFoot => FrameSource::Offset {
                frame: name("r_ankle"),
                axes: name("body"),
                offset: [0.124, 0.0, -0.045],
            },
            Joint::LeftShoulder => frame("l_shoulder"),
            Joint::LeftElbow => frame("l_elbow"),
            Joint::LeftWrist => frame("l_wrist"),
            Joint::RightShoulder => frame("r_shoulder"),
            Joint::RightElbow => frame("r_elbow"),
            Joint::RightWrist => frame("r_wrist"),
        })
        .collect()
}

/// BVH (CMU-style) and Mixamo (the same names under `mixamorig:`).
fn bvh_sources(preset: Preset, name: &dyn Fn(&str) -> String) -> Vec<FrameSource> {
    let frame = |base: &str| FrameSource::Frame(name(base));
    let lerp = |from: &str, to: &str, t: f64| FrameSource::Lerp {
        from: name(from),
        to: name(to),
        t,
    };
    let ns = if preset == Preset::Mixamo {
        "mixamorig:"
    } else {
        ""
    };
    let f = |b: &str| frame(&format!("{ns}{b}"));
    let l = |a: &str, b: &str, t: f64| lerp(&format!("{ns}{a}"), &format!("{ns}{b}"), t);
    Joint::ALL
        .iter()
        .map(|j| match (j, preset) {
            (Joint::Pelvis, _) => f("Hips"),
            (Joint::Spine, _) => f("Spine"),
            (Joint::Chest, Preset::Mixamo) => f("Spine2"),
            (Joint::Chest, _) => l("Spine", "Spine1", 0.5),
            (Joint::Neck, _) => f("Neck"),
            (Joint::Head, Preset::Mixamo) => l("Head", "HeadTop_End", 0.5),
            (Joint::Head, _) => l("Neck1", "Head", 1.5),
            (Joint::LeftHip, _) => f("LeftUpLeg"),
            (Joint::LeftKnee, _) => f("LeftLeg"),
            (Joint::LeftAnkle, _) => f("LeftFoot"),
            (Joint::LeftFoot, _) => f("LeftToeBase"),
            (Joint::RightHip, _) => f("RightUpLeg"),
            (Joint::RightKnee, _) => f("RightLeg"),
            (Joint::RightAnkle, _) => f("RightFoot"),
            (Joint::RightFoot, _) => f("RightToeBase"),
            (Joint::LeftShoulder, _) => f("LeftArm"),
            (Joint::LeftElbow, _) => f("LeftForeArm"),
            (Joint::LeftWrist, _) => f("LeftHand"),
            (Joint::RightShoulder, _) => f("RightArm"),
            (Joint::RightElbow, _) => f("RightForeArm"),
            (Joint::RightWrist, _) => f("RightHand"),
        })
        .collect()
}

/// The Daz/Poser figure (see the module docs).
fn daz_sources(name: &dyn Fn(&str) -> String) -> Vec<FrameSource> {
    let f = |b: &str| FrameSource::Frame(name(b));
    let foot = |ankle: &str| FrameSource::Offset {
        frame: name(ankle),
        axes: name("hip"),
        offset: [0.124, 0.0, -0.045],
    };
    Joint::ALL
        .iter()
        .map(|j| match j {
            Joint::Pelvis => f("hip"),
            Joint::Spine => f("abdomen"),
            Joint::Chest => f("chest"),
            Joint::Neck => f("neck"),
            Joint::Head => FrameSource::Lerp {
                from: name("neck"),
                to: name("head"),
                t: 2.0,
            },
            Joint::LeftHip => f("lThigh"),
            Joint::LeftKnee => f("lShin"),
            Joint::LeftAnkle => f("lFoot"),
            Joint::LeftFoot => foot("lFoot"),
            Joint::RightHip => f("rThigh"),
            Joint::RightKnee => f("rShin"),
            Joint::RightAnkle => f("rFoot"),
            Joint::RightFoot => foot("rFoot"),
            Joint::LeftShoulder => f("lShldr"),
            Joint::LeftElbow => f("lForeArm"),
            Joint::LeftWrist => f("lHand"),
            Joint::RightShoulder => f("rShldr"),
            Joint::RightElbow => f("rForeArm"),
            Joint::RightWrist => f("rHand"),
        })
        .collect()
}

/// Xsens MVN, OptiTrack Motive and Unity/VRM humanoid names (see the module docs).
fn vendor_sources(preset: Preset, name: &dyn Fn(&str) -> String) -> Vec<FrameSource> {
    // Per joint: (Xsens MVN segment, OptiTrack Motive bone, VRM humanoid bone), each the
    // segment whose origin is that joint centre.
    const TABLE: [(Joint, &str, &str, &str); JOINT_COUNT] = [
        (Joint::Pelvis, "Pelvis", "Hip", "hips"),
        (Joint::Spine, "L3", "Ab", "spine"),
        (Joint::Chest, "T8", "Chest", "chest"),
        (Joint::Neck, "Neck", "Neck", "neck"),
        (Joint::Head, "Head", "Head", "head"),
        (Joint::LeftHip, "LeftUpperLeg", "LThigh", "leftUpperLeg"),
        (Joint::LeftKnee, "LeftLowerLeg", "LShin", "leftLowerLeg"),
        (Joint::LeftAnkle, "LeftFoot", "LFoot", "leftFoot"),
        (Joint::LeftFoot, "LeftToe", "LToe", "leftToes"),
        (Joint::RightHip, "RightUpperLeg", "RThigh", "rightUpperLeg"),
        (Joint::RightKnee, "RightLowerLeg", "RShin", "rightLowerLeg"),
        (Joint::RightAnkle, "RightFoot", "RFoot", "rightFoot"),
        (Joint::RightFoot, "RightToe", "RToe", "rightToes"),
        (Joint::LeftShoulder, "LeftUpperArm", "LUArm", "leftUpperArm"),
        (Joint::LeftElbow, "LeftForeArm", "LFArm", "leftLowerArm"),
        (Joint::LeftWrist, "LeftHand", "LHand", "leftHand"),
        (
            Joint::RightShoulder,
            "RightUpperArm",
            "RUArm",
            "rightUpperArm",
        ),
        (Joint::RightElbow, "RightForeArm", "RFArm", "rightLowerArm"),
        (Joint::RightWrist, "RightHand", "RHand", "rightHand"),
    ];
    TABLE
        .iter()
        .map(|&(j, xsens, motive, vrm)| {
            let n = match preset {
                Preset::Xsens => xsens,
                Preset::Optitrack => motive,
                _ => vrm,
            };
            if j == Joint::Head {
                // The head segment's origin is the head-neck joint: the centre of the skull
                // is half a neck above it.
                let neck = TABLE[Joint::Neck.index()];
                let neck = match preset {
                    Preset::Xsens => neck.1,
                    Preset::Optitrack => neck.2,
                    _ => neck.3,
                };
                return FrameSource::Lerp {
                    from: name(neck),
                    to: name(n),
                    t: 1.5,
                };
            }
            FrameSource::Frame(name(n))
        })
        .collect()
}

/// One lookup per frame name per [`FrameNaming::resolve`] call.
fn cached<'a>(
    cache: &mut HashMap<&'a str, Option<FrameTransform>>,
    lookup: &mut impl FnMut(&str) -> Option<FrameTransform>,
    frame: &'a str,
) -> Option<FrameTransform> {
    *cache.entry(frame).or_insert_with(|| lookup(frame))
}

/// `v` rotated by the quaternion `[x, y, z, w]`, or `None` if it is not finite or near zero.
fn rotate(q: [f64; 4], v: [f64; 3]) -> Option<[f64; 3]> {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if !n.is_finite() || n < 1e-6 {
        return None;
    }
    let q = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]));
    let r = q * Vector3::new(v[0], v[1], v[2]);
    Some([r.x, r.y, r.z])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::demo::{HulaDancer, HulaDancerParams};

    fn names(n: &FrameNaming) -> Vec<String> {
        Joint::ALL
            .iter()
            .map(|j| n.direct_frame(*j).unwrap_or("<derived>").to_string())
            .collect()
    }

    #[test]
    fn canonical_names_are_prefix_joint_suffix() {
        let n = FrameNaming::new(Preset::Canonical, "dancer/", "_link", "").unwrap();
        assert_eq!(
            n.direct_frame(Joint::LeftKnee),
            Some("dancer/left_knee_link")
        );
        assert_eq!(n.direct_frame(Joint::Pelvis), Some("dancer/pelvis_link"));
        assert_eq!(n.frames().len(), JOINT_COUNT);
        let plain = FrameNaming::from_params("", "", "", "").unwrap();
        assert_eq!(plain.direct_frame(Joint::RightWrist), Some("right_wrist"));
    }

    #[test]
    fn ros4hri_uses_rep155_names_with_the_body_id() {
        let n = FrameNaming::new(Preset::Ros4hri, "", "", "abc").unwrap();
        let expect = [
            (Joint::Pelvis, "body_abc"),
            (Joint::Neck, "torso_abc"),
            (Joint::Head, "head_abc"),
            (Joint::LeftHip, "l_hip_abc"),
            (Joint::LeftKnee, "l_knee_abc"),
            (Joint::LeftAnkle, "l_ankle_abc"),
            (Joint::RightHip, "r_hip_abc"),
            (Joint::RightKnee, "r_knee_abc"),
            (Joint::RightAnkle, "r_ankle_abc"),
            (Joint::LeftShoulder, "l_shoulder_abc"),
            (Joint::LeftElbow, "l_elbow_abc"),
            (Joint::LeftWrist, "l_wrist_abc"),
            (Joint::RightShoulder, "r_shoulder_abc"),
            (Joint::RightElbow, "r_elbow_abc"),
            (Joint::RightWrist, "r_wrist_abc"),
        ];
        for (j, f) in expect {
            assert_eq!(n.direct_frame(j), Some(f), "{j:?}");
        }
        assert_eq!(
            n.source(Joint::Chest),
            &FrameSource::Lerp {
                from: "body_abc".into(),
                to: "torso_abc".into(),
                t: 0.66
            }
        );
        assert!(
            matches!(n.source(Joint::LeftFoot), FrameSource::Offset { frame, axes, .. }
            if frame == "l_ankle_abc" && axes == "body_abc")
        );
        // Every frame needed is one of the 15 REP-155 frames.
        assert_eq!(n.frames().len(), 15);
        assert_eq!(
            FrameNaming::new(Preset::Ros4hri, "", "", "").unwrap_err(),
            NamingError::MissingBodyId
        );
    }

    #[test]
    fn bvh_and_mixamo_use_start_of_bone_joints() {
        let b = FrameNaming::from_params("CMU", "", "", "").unwrap();
        let n = names(&b);
        assert_eq!(n[Joint::Pelvis.index()], "Hips");
        assert_eq!(n[Joint::LeftHip.index()], "LeftUpLeg");
        assert_eq!(n[Joint::LeftKnee.index()], "LeftLeg");
        assert_eq!(n[Joint::LeftAnkle.index()], "LeftFoot");
        assert_eq!(n[Joint::LeftFoot.index()], "LeftToeBase");
        assert_eq!(n[Joint::RightShoulder.index()], "RightArm");
        assert_eq!(n[Joint::RightElbow.index()], "RightForeArm");
        assert_eq!(n[Joint::RightWrist.index()], "RightHand");
        assert_eq!(n[Joint::Chest.index()], "<derived>");
        let m = FrameNaming::from_params("mixamo", "", "", "").unwrap();
        assert_eq!(m.direct_frame(Joint::Pelvis), Some("mixamorig:Hips"));
        assert_eq!(
            m.direct_frame(Joint::LeftFoot),
            Some("mixamorig:LeftToeBase")
        );
        assert!(m.frames().contains(&"mixamorig:HeadTop_End"));
        let p = FrameNaming::from_params("bvh", "dancer1/", "", "").unwrap();
        assert_eq!(p.direct_frame(Joint::Pelvis), Some("dancer1/Hips"));
    }

    #[test]
    fn vendor_presets_use_the_segments_that_start_at_each_joint() {
        let cases = [
            (
                "xsens",
                [
                    "Pelvis",
                    "RightUpperLeg",
                    "RightLowerLeg",
                    "RightFoot",
                    "LeftUpperArm",
                    "LeftForeArm",
                    "LeftHand",
                ],
            ),
            (
                "optitrack",
                ["Hip", "RThigh", "RShin", "RFoot", "LUArm", "LFArm", "LHand"],
            ),
            (
                "vrm",
                [
                    "hips",
                    "rightUpperLeg",
                    "rightLowerLeg",
                    "rightFoot",
                    "leftUpperArm",
                    "leftLowerArm",
                    "leftHand",
                ],
            ),
            (
                "daz",
                [
                    "hip", "rThigh", "rShin", "rFoot", "lShldr", "lForeArm", "lHand",
                ],
            ),
        ];
        let joints = [
            Joint::Pelvis,
            Joint::RightHip,
            Joint::RightKnee,
            Joint::RightAnkle,
            Joint::LeftShoulder,
            Joint::LeftElbow,
            Joint::LeftWrist,
        ];
        for (preset, names) in cases {
            let n = FrameNaming::from_params(preset, "", "", "").unwrap();
            for (j, f) in joints.iter().zip(names) {
                assert_eq!(n.direct_frame(*j), Some(f), "{preset} {j:?}");
            }
            // The head centre lies beyond the head segment's origin.
            assert!(matches!(n.source(Joint::Head), FrameSource::Lerp { t, .. } if *t > 1.0));
        }
    }

    #[test]
    fn custom_maps_joints_and_names_what_is_missing() {
        let map: Vec<String> = [
            "pelvis:hip",
            "left_hip:lThigh",
            "left_knee:lShin",
            "left_ankle:lFoot",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let e = FrameNaming::custom("", "", &map).unwrap_err().to_string();
        assert!(e.contains("right_hip, right_knee, right_ankle"), "{e}");
        let mut full = map.clone();
        full.extend(
            ["right_hip:rThigh", "right_knee:rShin", "right_ankle:rFoot"].map(String::from),
        );
        let n = FrameNaming::custom("a/", "", &full).unwrap();
        assert_eq!(n.direct_frame(Joint::LeftKnee), Some("a/lShin"));
        assert_eq!(n.frames().len(), 7, "unmapped joints read no frame");
        for (bad, why) in [
            ("tail:x", "unknown joint `tail`"),
            ("pelvis", "joint:frame"),
            ("pelvis:", "empty"),
            ("pelvis:hip", "twice"),
        ] {
            let mut m = full.clone();
            m.push(bad.to_string());
            let e = FrameNaming::custom("", "", &m).unwrap_err().to_string();
            assert!(e.contains(why) && e.contains(bad), "{bad}: {e}");
        }
    }

    #[test]
    fn fit_picks_the_preset_whose_frames_are_there() {
        let daz = [
            "hip", "abdomen", "chest", "neck", "head", "lThigh", "lShin", "lFoot", "rThigh",
            "rShin", "rFoot",
        ];
        let auto = FrameNaming::from_params("auto", "", "", "").unwrap();
        assert_eq!(
            auto.fit(|f| daz.contains(&f)).unwrap().preset(),
            Preset::Daz
        );
        // A preset set explicitly is kept when the frames are there, replaced when not.
        let canonical = FrameNaming::from_params("canonical", "", "", "").unwrap();
        assert_eq!(
            canonical.fit(|f| daz.contains(&f)).unwrap().preset(),
            Preset::Daz
        );
        let e = auto.fit(|f| f == "hip").unwrap_err();
        assert!(e.contains("left_knee (left_knee)"), "{e}");
    }

    #[test]
    fn preset_names_round_trip_and_unknown_names_are_errors() {
        for p in Preset::ALL {
            assert_eq!(Preset::from_name(p.name()), Ok(p));
        }
        assert_eq!(Preset::from_name(" ROS4HRI "), Ok(Preset::Ros4hri));
        assert_eq!(Preset::from_name("rep155"), Ok(Preset::Ros4hri));
        let err = Preset::from_name("kinect").unwrap_err();
        assert!(err.to_string().contains("`kinect`") && err.to_string().contains("ros4hri"));
    }

    #[test]
    fn invalid_name_parts_are_rejected_by_part() {
        let err = FrameNaming::new(Preset::Canonical, "/world/", "", "").unwrap_err();
        assert!(
            matches!(err, NamingError::InvalidPart { part: "prefix", .. }),
            "{err}"
        );
        let err = FrameNaming::new(Preset::Ros4hri, "", "", "a b").unwrap_err();
        assert!(
            matches!(
                err,
                NamingError::InvalidPart {
                    part: "body_id",
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn resolve_reads_a_ros4hri_tree_of_the_demo_dancer() {
        let d = HulaDancer::new(HulaDancerParams::default()).unwrap();
        let pose = d.pose_at(12.3);
        let n = FrameNaming::new(Preset::Ros4hri, "", "", "7").unwrap();
        let p = |j: Joint| {
            let v = pose.get(j);
            [v[0] as f64, v[1] as f64, v[2] as f64]
        };
        // A TF tree with the REP-155 frames where the dancer's joints are; the body frame is
        // turned 90° about z (facing +y) to check the foot offset uses its axes.
        let mut tf: HashMap<String, FrameTransform> = HashMap::new();
        for j in Joint::ALL {
            if let Some(f) = n.direct_frame(j) {
                tf.insert(f.to_string(), FrameTransform::at(p(j)));
            }
        }
        let s = std::f64::consts::FRAC_1_SQRT_2;
        tf.get_mut("body_7").unwrap().rotation = [0.0, 0.0, s, s];
        let mut lookups = 0;
        let got = n.resolve(|f| {
            lookups += 1;
            tf.get(f).copied()
        });
        assert_eq!(lookups, 15, "each frame looked up once");
        for j in Joint::ALL {
            if n.direct_frame(j).is_some() {
                assert_eq!(got[j.index()], Some(p(j)), "{j:?}");
            }
        }
        let (pel, neck) = (p(Joint::Pelvis), p(Joint::Neck));
        let chest = got[Joint::Chest.index()].unwrap();
        for k in 0..3 {
            assert!((chest[k] - (pel[k] + 0.66 * (neck[k] - pel[k]))).abs() < 1e-12);
        }
        let ankle = p(Joint::LeftAnkle);
        let foot = got[Joint::LeftFoot.index()].unwrap();
        // Body x is world +y after the 90° turn.
        assert!((foot[0] - ankle[0]).abs() < 1e-9);
        assert!((foot[1] - (ankle[1] + 0.124)).abs() < 1e-9);
        assert!((foot[2] - (ankle[2] - 0.045)).abs() < 1e-9);
    }

    #[test]
    fn missing_frames_and_bad_rotations_give_none() {
        let n = FrameNaming::new(Preset::Ros4hri, "", "", "1").unwrap();
        let got = n.resolve(|f| match f {
            "body_1" => Some(FrameTransform {
                translation: [0.0; 3],
                rotation: [0.0; 4],
            }),
            "l_ankle_1" => Some(FrameTransform::at([0.0, 0.1, 0.06])),
            "torso_1" => Some(FrameTransform::at([f64::NAN, 0.0, 1.3])),
            _ => None,
        });
        assert_eq!(got[Joint::Pelvis.index()], Some([0.0; 3]));
        assert_eq!(got[Joint::LeftAnkle.index()], Some([0.0, 0.1, 0.06]));
        assert_eq!(got[Joint::LeftFoot.index()], None, "zero quaternion");
        assert_eq!(got[Joint::Neck.index()], None, "NaN translation");
        assert_eq!(got[Joint::Chest.index()], None);
        assert_eq!(got[Joint::LeftKnee.index()], None);
    }
}
