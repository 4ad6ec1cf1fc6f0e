//! A small TF buffer: frames from `/tf` and `/tf_static`, composed up to a fixed frame.
//!
//! Skeleton sources publish joints either flat under a fixed frame or as a deep tree
//! (REP-155 / ROS4HRI: `body_<id>` → `l_hip_<id>` → `l_knee_<id>` ...), so each joint's pose in
//! the fixed frame is the product of its chain. This is the part of tf2 the node needs:
//! - each child frame keeps its parent and a short, time-sorted history (static frames one
//!   sample, never stale);
//! - [`TfBuffer::lookup`] composes the chain through the nearest common ancestor, with each
//!   link's latest sample or interpolated at a requested time (linear translation, slerp
//!   rotation) between the two samples around it; there is no extrapolation;
//! - [`TfBuffer::lookup_fresh`] is the latest lookup that also refuses links older than a
//!   maximum age, so a source that stopped is noticed;
//! - inserts reject NaN/infinite values and zero quaternions and normalise the rest; lookups
//!   report unknown frames, disconnected trees and cycles as typed errors, never panic.
//!
//! Frame ids lose a leading `/`, as tf2 strips it.

use std::collections::{HashMap, VecDeque};

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use super::msgs::builtin_interfaces::Time;
use super::msgs::geometry_msgs::{self, Transform, TransformStamped};
use super::msgs::tf2_msgs::TFMessage;

/// Why a transform was refused or a lookup failed.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum TfError {
    /// An empty frame id.
    #[error("transform with an empty frame id (parent `{parent}`, child `{child}`)")]
    EmptyFrameId {
        /// Parent as given.
        parent: String,
        /// Child as given.
        child: String,
    },
    /// A frame given as its own parent.
    #[error("transform of frame `{0}` relative to itself")]
    SelfParent(String),
    /// NaN or infinite translation or rotation.
    #[error("transform `{parent}` -> `{child}` has a non-finite value")]
    NonFinite {
        /// Parent frame.
        parent: String,
        /// Child frame.
        child: String,
    },
    /// A quaternion of (near) zero length, which is no rotation.
    #[error("transform `{parent}` -> `{child}` has a zero-length quaternion")]
    ZeroQuaternion {
        /// Parent frame.
        parent: String,
        /// Child frame.
        child: String,
    },
    /// A frame no transform mentions.
    #[error("frame `{0}` is unknown (no transform names it)")]
    UnknownFrame(String),
    /// Both frames are known but in different trees.
    #[error("frame `{frame}` is not connected to `{fixed}`")]
    NotConnected {
        /// Frame looked up.
        frame: String,
        /// Fixed frame.
        fixed: String,
    },
    /// Following parents came back to a frame already seen.
    #[error("TF cycle: {}", .0.join(" -> "))]
    Cycle(Vec<String>),
    /// A link of the chain is older than allowed.
    #[error(
        "frame `{frame}` is stale: its latest transform is {age_s:.3} s old (max {max_age_s:.3} s)"
    )]
    Stale {
        /// The stale link (child frame).
        frame: String,
        /// Its age.
        age_s: f64,
        /// The allowed age.
        max_age_s: f64,
    },
    /// A time outside a link's history.
    #[error("frame `{frame}`: no transform at {requested_s:.6} s (history {oldest_s:.6} to {newest_s:.6} s)")]
    Extrapolation {
        /// The link (child frame).
        frame: String,
        /// Requested time.
        requested_s: f64,
        /// Oldest sample.
        oldest_s: f64,
        /// Newest sample.
        newest_s: f64,
    },
}

/// When to evaluate each link of a chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LookupTime {
    /// Each link's newest sample.
    Latest,
    /// Interpolated at this time between the samples around it.
    At(Time),
}

/// A composed transform.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lookup {
    /// Maps points in the looked-up frame into the fixed frame.
    pub transform: Isometry3<f64>,
    /// The oldest stamp of the dynamic links used (`None` if the chain is all static).
    pub stamp: Option<Time>,
}

#[derive(Clone, Debug)]
struct Link {
    parent: String,
    is_static: bool,
    /// Sorted by stamp (nanoseconds), oldest first; never empty.
    samples: VecDeque<(i64, Isometry3<f64>)>,
}

/// A TF buffer (see the module docs).
#[derive(Clone, Debug)]
pub struct TfBuffer {
    links: HashMap<String, Link>,
    history: usize,
}

impl Default for TfBuffer {
    fn default() -> Self {
        TfBuffer::new(32)
    }
}

fn strip(frame: &str) -> &str {
    frame.strip_prefix('/').unwrap_or(frame)
}

/// Converts a wire transform, rejecting non-finite values and normalising the quaternion.
pub fn isometry_from_msg(
    t: &Transform,
    parent: &str,
    child: &str,
) -> Result<Isometry3<f64>, TfError> {
    let (v, q) = (t.translation, t.rotation);
    if ![v.x, v.y, v.z, q.x, q.y, q.z, q.w]
        .iter()
        .all(|c| c.is_finite())
    {
        return Err(TfError::NonFinite {
            parent: parent.into(),
            child: child.into(),
        });
    }
    let quat = Quaternion::new(q.w, q.x, q.y, q.z);
    if quat.norm() < 1e-9 {
        return Err(TfError::ZeroQuaternion {
            parent: parent.into(),
            child: child.into(),
        });
    }
    Ok(Isometry3::from_parts(
        Translation3::new(v.x, v.y, v.z),
        UnitQuaternion::from_quaternion(quat),
    ))
}

/// Converts an isometry to a wire transform.
pub fn msg_from_isometry(iso: &Isometry3<f64>) -> Transform {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    Transform {
        translation: geometry_msgs::Vector3 {
            x: t.x,
            y: t.y,
            z: t.z,
        },
        rotation: geometry_msgs::Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        },
    }
}

fn interpolate(a: &Isometry3<f64>, b: &Isometry3<f64>, s: f64) -> Isometry3<f64> {
    let t = a.translation.vector.lerp(&b.translation.vector, s);
    // Opposite rotations have no unique slerp; take the nearer sample then.
    let r = a
        .rotation
        .try_slerp(&b.rotation, s, 1e-12)
        .unwrap_or(if s < 0.5 { a.rotation } else { b.rotation });
    Isometry3::from_parts(Translation3::from(t), r)
}

impl TfBuffer {
    /// An empty buffer keeping up to `history` samples per dynamic frame (at least 2).
    pub fn new(history: usize) -> Self {
        TfBuffer {
            links: HashMap::new(),
            history: history.max(2),
        }
    }

    /// Forgets every frame (e.g. when time jumps backwards and a bag loops).
    pub fn clear(&mut self) {
        self.links.clear();
    }

    /// Forgets dynamic frames only, keeping `/tf_static` ones.
    pub fn clear_dynamic(&mut self) {
        self.links.retain(|_, l| l.is_static);
    }

    /// The newest stamp (nanoseconds) of the dynamic frame `frame`, if it has one.
    pub fn newest_dynamic_ns(&self, frame: &str) -> Option<i64> {
        self.links
            .get(strip(frame))
            .filter(|l| !l.is_static)
            .and_then(|l| l.samples.back().map(|(ns, _)| *ns))
    }

    /// Number of child frames known.
    pub fn len(&self) -> usize {
        self.links.len()
    }

    /// True when no transform has been inserted.
    pub fn is_empty(&self) -> bool {
        self.links.is_empty()
    }

    /// The parent of `frame`, if it has one.
    pub fn parent_of(&self, frame: &str) -> Option<&str> {
        self.links.get(strip(frame)).map(|l| l.parent.as_str())
    }

    /// Adds one transform. A static one replaces the frame's history; a dynamic one joins it
    /// in stamp order (same stamp: replaced). A new parent starts a new history.
    pub fn insert(&mut self, t: &TransformStamped, is_static: bool) -> Result<(), TfError> {
        let parent = strip(&t.header.frame_id);
        let child = strip(&t.child_frame_id);
        if parent.is_empty() || child.is_empty() {
            return Err(TfError::EmptyFrameId {
                parent: t.header.frame_id.clone(),
                child: t.child_frame_id.clone(),
            });
        }
        if parent == child {
            return Err(TfError::SelfParent(child.into()));
        }
        let iso = isometry_from_msg(&t.transform, parent, child)?;
        let stamp = t.header.stamp.to_nanos();
        let fresh = || Link {
            parent: parent.to_string(),
            is_static,
            samples: VecDeque::from([(stamp, iso)]),
        };
        match self.links.get_mut(child) {
            Some(link) if !is_static && !link.is_static && link.parent == parent => {
                let s = &mut link.samples;
                match s.binary_search_by_key(&stamp, |(ns, _)| *ns) {
                    Ok(i) => s[i].1 = iso,
                    Err(i) => s.insert(i, (stamp, iso)),
                }
                while s.len() > self.history {
                    s.pop_front();
                }
            }
            Some(link) => *link = fresh(),
            None => {
                self.links.insert(child.to_string(), fresh());
            }
        }
        Ok(())
    }

    /// Adds every transform of a message; returns the refused ones' errors.
    pub fn insert_message(&mut self, msg: &TFMessage, is_static: bool) -> Vec<TfError> {
        msg.transforms
            .iter()
            .filter_map(|t| self.insert(t, is_static).err())
            .collect()
    }

    /// `[frame, parent, ..., root]`.
    fn ancestors<'a>(&'a self, frame: &'a str) -> Result<Vec<&'a str>, TfError> {
        let mut chain = vec![frame];
        let mut cur = frame;
        while let Some(link) = self.links.get(cur) {
            cur = link.parent.as_str();
            if chain.contains(&cur) {
                let mut cycle: Vec<String> = chain.iter().map(|s| s.to_string()).collect();
                cycle.push(cur.to_string());
                return Err(TfError::Cycle(cycle));
            }
            chain.push(cur);
        }
        Ok(chain)
    }

    fn is_known(&self, frame: &str) -> bool {
        self.links.contains_key(frame) || self.links.values().any(|l| l.parent == frame)
    }

    /// One link's transform (child in parent) at `at`, and its stamp if dynamic.
    fn link_at(
        &self,
        child: &str,
        at: LookupTime,
    ) -> Result<(Isometry3<f64>, Option<i64>), TfError> {
        let link = &self.links[child];
        let (newest_ns, newest) = *link.samples.back().expect("a link has a sample");
        if link.is_static {
            return Ok((newest, None));
        }
        let LookupTime::At(time) = at else {
            return Ok((newest, Some(newest_ns)));
        };
        let t = time.to_nanos();
        let (oldest_ns, _) = link.samples[0];
        if t < oldest_ns || t > newest_ns {
            return Err(TfError::Extrapolation {
                frame: child.into(),
                requested_s: time.as_secs_f64(),
                oldest_s: Time::from_nanos(oldest_ns).as_secs_f64(),
                newest_s: Time::from_nanos(newest_ns).as_secs_f64(),
            });
        }
        let i = link.samples.partition_point(|(ns, _)| *ns < t);
        let (ns_b, b) = link.samples[i];
        if ns_b == t || i == 0 {
            return Ok((b, Some(t)));
        }
        let (ns_a, a) = link.samples[i - 1];
        let s = (t - ns_a) as f64 / (ns_b - ns_a) as f64;
        Ok((interpolate(&a, &b, s), Some(t)))
    }

    /// The product of the given links (child frames, lowest first).
    fn compose(
        &self,
        links: &[&str],
        at: LookupTime,
        oldest: &mut Option<i64>,
    ) -> Result<Isometry3<f64>, TfError> {
        let mut iso = Isometry3::identity();
        for child in links {
            let (link, stamp) = self.link_at(child, at)?;
            // Parent-side links multiply on the left: T_f0_in_A = T_f(k-1) * ... * T_f0.
            iso = link * iso;
            if let Some(ns) = stamp {
                *oldest = Some(oldest.map_or(ns, |o: i64| o.min(ns)));
            }
        }
        Ok(iso)
    }

    /// The links (child frames) from `frame` and from `fixed` up to their nearest common
    /// ancestor; both empty when the frames are equal.
    fn path<'a>(
        &'a self,
        fixed: &'a str,
        frame: &'a str,
    ) -> Result<(Vec<&'a str>, Vec<&'a str>), TfError> {
        if fixed == frame {
            return Ok((Vec::new(), Vec::new()));
        }
        if let Some(f) = [frame, fixed].into_iter().find(|f| !self.is_known(f)) {
            return Err(TfError::UnknownFrame(f.into()));
        }
        let mut up = self.ancestors(frame)?;
        let mut down = self.ancestors(fixed)?;
        let Some((i, j)) = up
            .iter()
            .enumerate()
            .find_map(|(i, f)| down.iter().position(|g| g == f).map(|j| (i, j)))
        else {
            return Err(TfError::NotConnected {
                frame: frame.into(),
                fixed: fixed.into(),
            });
        };
        up.truncate(i);
        down.truncate(j);
        Ok((up, down))
    }

    /// The pose of `frame` in `fixed_frame` (maps points in `frame` into `fixed_frame`).
    pub fn lookup(
        &self,
        fixed_frame: &str,
        frame: &str,
        at: LookupTime,
    ) -> Result<Lookup, TfError> {
        let (up, down) = self.path(strip(fixed_frame), strip(frame))?;
        let mut oldest = None;
        let frame_in_common = self.compose(&up, at, &mut oldest)?;
        let fixed_in_common = self.compose(&down, at, &mut oldest)?;
        Ok(Lookup {
            transform: fixed_in_common.inverse() * frame_in_common,
            stamp: oldest.map(Time::from_nanos),
        })
    }

    /// Like a [`LookupTime::Latest`] lookup, refusing any dynamic link of the chain whose
    /// newest sample is more than `max_age_s` older than `now`.
    pub fn lookup_fresh(
        &self,
        fixed_frame: &str,
        frame: &str,
        now: Time,
        max_age_s: f64,
    ) -> Result<Lookup, TfError> {
        let (up, down) = self.path(strip(fixed_frame), strip(frame))?;
        // Name the stale link itself, not just the chain.
        for f in up.iter().chain(&down) {
            let link = &self.links[*f];
            if link.is_static {
                continue;
            }
            let newest = link.samples.back().map_or(0, |(ns, _)| *ns);
            let age_s = (now.to_nanos() - newest) as f64 * 1e-9;
            if age_s > max_age_s {
                return Err(TfError::Stale {
                    frame: f.to_string(),
                    age_s,
                    max_age_s,
                });
            }
        }
        self.lookup(fixed_frame, frame, LookupTime::Latest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::std_msgs::Header;
    use nalgebra::{Point3, Vector3};
    use std::f64::consts::FRAC_PI_2;

    fn tf(
        parent: &str,
        child: &str,
        secs: f64,
        xyz: [f64; 3],
        q: UnitQuaternion<f64>,
    ) -> TransformStamped {
        TransformStamped {
            header: Header {
                stamp: Time::from_secs_f64(secs),
                frame_id: parent.into(),
            },
            child_frame_id: child.into(),
            transform: msg_from_isometry(&Isometry3::from_parts(
                Translation3::new(xyz[0], xyz[1], xyz[2]),
                q,
            )),
        }
    }

    fn yaw(angle: f64) -> UnitQuaternion<f64> {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle)
    }

    fn origin_in(buf: &TfBuffer, fixed: &str, frame: &str, at: LookupTime) -> Point3<f64> {
        buf.lookup(fixed, frame, at).unwrap().transform * Point3::origin()
    }

    fn close(a: Point3<f64>, b: [f64; 3]) -> bool {
        (a - Point3::from(b)).norm() < 1e-9
    }

    #[test]
    fn deep_rep155_chain_composes_by_hand() {
        let mut b = TfBuffer::default();
        // world -> body_1: at (1, 0, 0.9), turned 90 degrees left.
        b.insert(
            &tf("world", "body_1", 1.0, [1.0, 0.0, 0.9], yaw(FRAC_PI_2)),
            false,
        )
        .unwrap();
        // body_1 -> l_hip_1: 0.1 m along body x (world +y after the turn).
        b.insert(
            &tf("body_1", "l_hip_1", 1.0, [0.1, 0.0, 0.0], yaw(0.0)),
            true,
        )
        .unwrap();
        // l_hip_1 -> l_knee_1: 0.4 m down.
        b.insert(
            &tf("l_hip_1", "l_knee_1", 1.0, [0.0, 0.0, -0.4], yaw(0.0)),
            false,
        )
        .unwrap();
        let p = origin_in(&b, "world", "l_knee_1", LookupTime::Latest);
        assert!(close(p, [1.0, 0.1, 0.5]), "{p}");
        // A point 0.2 m along knee x is along world +y.
        let q = b
            .lookup("world", "l_knee_1", LookupTime::Latest)
            .unwrap()
            .transform
            * Point3::new(0.2, 0.0, 0.0);
        assert!(close(q, [1.0, 0.3, 0.5]), "{q}");
        // The inverse direction, and between two branches of the tree.
        let w = b
            .lookup("l_knee_1", "world", LookupTime::Latest)
            .unwrap()
            .transform
            * Point3::new(1.0, 0.1, 0.5);
        assert!(close(w, [0.0, 0.0, 0.0]), "{w}");
        b.insert(
            &tf("body_1", "r_hip_1", 1.0, [-0.1, 0.0, 0.0], yaw(0.0)),
            false,
        )
        .unwrap();
        let r = origin_in(&b, "l_knee_1", "r_hip_1", LookupTime::Latest);
        assert!(close(r, [-0.2, 0.0, 0.4]), "{r}");
    }

    #[test]
    fn flat_frames_and_leading_slashes() {
        let mut b = TfBuffer::default();
        b.insert(
            &tf("/world", "/pelvis", 0.0, [0.0, 0.0, 1.0], yaw(0.0)),
            false,
        )
        .unwrap();
        assert!(close(
            origin_in(&b, "world", "pelvis", LookupTime::Latest),
            [0.0, 0.0, 1.0]
        ));
        assert_eq!(b.parent_of("pelvis"), Some("world"));
        let same = b.lookup("world", "world", LookupTime::Latest).unwrap();
        assert_eq!(same.transform, Isometry3::identity());
    }

    #[test]
    fn latest_sample_wins_and_time_lookups_interpolate() {
        let mut b = TfBuffer::default();
        b.insert(
            &tf("world", "j", 2.0, [2.0, 0.0, 0.0], yaw(FRAC_PI_2)),
            false,
        )
        .unwrap();
        b.insert(&tf("world", "j", 1.0, [0.0, 0.0, 0.0], yaw(0.0)), false)
            .unwrap(); // late arrival
        let latest = b.lookup("world", "j", LookupTime::Latest).unwrap();
        assert!(close(latest.transform * Point3::origin(), [2.0, 0.0, 0.0]));
        assert_eq!(latest.stamp, Some(Time::from_secs_f64(2.0)));
        let mid = b
            .lookup("world", "j", LookupTime::At(Time::from_secs_f64(1.25)))
            .unwrap();
        assert!(close(mid.transform * Point3::origin(), [0.5, 0.0, 0.0]));
        let angle = mid.transform.rotation.angle();
        assert!((angle - FRAC_PI_2 * 0.25).abs() < 1e-9, "{angle}");
        let err = b
            .lookup("world", "j", LookupTime::At(Time::from_secs_f64(2.5)))
            .unwrap_err();
        assert!(matches!(err, TfError::Extrapolation { .. }), "{err}");
    }

    #[test]
    fn history_is_bounded() {
        let mut b = TfBuffer::new(3);
        for i in 0..10 {
            b.insert(
                &tf("world", "j", i as f64, [i as f64, 0.0, 0.0], yaw(0.0)),
                false,
            )
            .unwrap();
        }
        assert!(b
            .lookup("world", "j", LookupTime::At(Time::from_secs_f64(7.0)))
            .is_ok());
        assert!(b
            .lookup("world", "j", LookupTime::At(Time::from_secs_f64(6.0)))
            .is_err());
    }

    #[test]
    fn bad_transforms_are_refused_and_quaternions_normalised() {
        let mut b = TfBuffer::default();
        let mut t = tf("world", "j", 0.0, [0.0; 3], yaw(0.0));
        t.transform.translation.x = f64::NAN;
        assert!(matches!(
            b.insert(&t, false),
            Err(TfError::NonFinite { .. })
        ));
        let mut t = tf("world", "j", 0.0, [0.0; 3], yaw(0.0));
        t.transform.rotation = geometry_msgs::Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
        assert!(matches!(
            b.insert(&t, false),
            Err(TfError::ZeroQuaternion { .. })
        ));
        assert!(matches!(
            b.insert(&tf("", "j", 0.0, [0.0; 3], yaw(0.0)), false),
            Err(TfError::EmptyFrameId { .. })
        ));
        assert_eq!(
            b.insert(&tf("j", "j", 0.0, [0.0; 3], yaw(0.0)), false),
            Err(TfError::SelfParent("j".into()))
        );
        assert!(b.is_empty(), "refused transforms leave nothing behind");
        let mut t = tf("world", "j", 0.0, [0.0; 3], yaw(0.0));
        t.transform.rotation = geometry_msgs::Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 2.0,
        };
        b.insert(&t, false).unwrap();
        let r = b
            .lookup("world", "j", LookupTime::Latest)
            .unwrap()
            .transform
            .rotation;
        assert!((r.quaternion().norm() - 1.0).abs() < 1e-12);
        let msg = TFMessage {
            transforms: vec![
                tf("world", "k", 0.0, [0.0; 3], yaw(0.0)),
                tf("", "x", 0.0, [0.0; 3], yaw(0.0)),
            ],
        };
        assert_eq!(b.insert_message(&msg, false).len(), 1);
        assert_eq!(b.len(), 2);
    }

    #[test]
    fn missing_disconnected_and_cyclic_frames_are_errors() {
        let mut b = TfBuffer::default();
        b.insert(&tf("world", "a", 0.0, [0.0; 3], yaw(0.0)), false)
            .unwrap();
        b.insert(&tf("map", "b", 0.0, [0.0; 3], yaw(0.0)), false)
            .unwrap();
        assert_eq!(
            b.lookup("world", "nope", LookupTime::Latest),
            Err(TfError::UnknownFrame("nope".into()))
        );
        assert_eq!(
            b.lookup("nope", "a", LookupTime::Latest),
            Err(TfError::UnknownFrame("nope".into()))
        );
        assert_eq!(
            b.lookup("world", "b", LookupTime::Latest),
            Err(TfError::NotConnected {
                frame: "b".into(),
                fixed: "world".into()
            })
        );
        b.insert(&tf("c", "world", 0.0, [0.0; 3], yaw(0.0)), false)
            .unwrap();
        b.insert(&tf("a", "c", 0.0, [0.0; 3], yaw(0.0)), false)
            .unwrap();
        let err = b.lookup("world", "a", LookupTime::Latest).unwrap_err();
        assert!(matches!(err, TfError::Cycle(_)), "{err}");
    }

    #[test]
    fn stale_links_are_named_and_static_links_never_stale() {
        let mut b = TfBuffer::default();
        b.insert(&tf("world", "body", 10.0, [0.0; 3], yaw(0.0)), false)
            .unwrap();
        b.insert(&tf("body", "hip", 0.0, [0.0; 3], yaw(0.0)), true)
            .unwrap();
        b.insert(&tf("hip", "knee", 9.0, [0.0; 3], yaw(0.0)), false)
            .unwrap();
        let ok = b
            .lookup_fresh("world", "knee", Time::from_secs_f64(10.2), 1.5)
            .unwrap();
        assert_eq!(
            ok.stamp,
            Some(Time::from_secs_f64(9.0)),
            "oldest dynamic stamp"
        );
        match b.lookup_fresh("world", "knee", Time::from_secs_f64(10.2), 0.5) {
            Err(TfError::Stale { frame, .. }) => assert_eq!(frame, "knee"),
            other => panic!("{other:?}"),
        }
        assert!(b
            .lookup_fresh("world", "hip", Time::from_secs_f64(10.2), 0.5)
            .is_ok());
    }

    #[test]
    fn static_and_reparented_frames_replace_history() {
        let mut b = TfBuffer::default();
        b.insert(&tf("world", "j", 1.0, [1.0, 0.0, 0.0], yaw(0.0)), false)
            .unwrap();
        b.insert(&tf("map", "j", 2.0, [2.0, 0.0, 0.0], yaw(0.0)), false)
            .unwrap();
        assert_eq!(b.parent_of("j"), Some("map"));
        assert!(b
            .lookup("map", "j", LookupTime::At(Time::from_secs_f64(1.0)))
            .is_err());
        b.insert(&tf("map", "j", 0.0, [3.0, 0.0, 0.0], yaw(0.0)), true)
            .unwrap();
        let any = b
            .lookup("map", "j", LookupTime::At(Time::from_secs_f64(99.0)))
            .unwrap();
        assert!(close(any.transform * Point3::origin(), [3.0, 0.0, 0.0]));
        assert_eq!(any.stamp, None);
        b.clear_dynamic();
        assert_eq!(b.len(), 1);
    }
}
