//! The body: bones between joints become (tapered, split) capsules.
//!
//! The seed paper found one capsule per back, thigh and shin bone missed contacts, and split the
//! back and shins into 2 capsules and the thighs into 3. A [`BoneSpec`] carries a radius at each
//! end and a segment count; its pieces take linearly interpolated radii. A tapered capsule is the
//! union of the balls interpolated between its end balls, so the pieces of a split bone cover
//! exactly the original bone (tested).
//!
//! The default body is data (`config/body_adult.json`), not code; [`BodyModel::from_json`] reads
//! another.

use crate::sim::contact::Capsule;
use crate::sim::Real;
use crate::skeleton::{Joint, Pose};
use serde::Deserialize;

/// One bone of the body model.
#[derive(Clone, Debug, PartialEq)]
pub struct BoneSpec {
    /// Name (for reports).
    pub name: String,
    /// Joint at the bone's start.
    pub from: Joint,
    /// Joint at the bone's end.
    pub to: Joint,
    /// Radius at `from`, m.
    pub radius_from: Real,
    /// Radius at `to`, m.
    pub radius_to: Real,
    /// Number of capsules the bone is split into (≥ 1).
    pub segments: usize,
}

/// A body: bones, each split into capsules.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyModel {
    /// Name of the model.
    pub name: String,
    /// Bones.
    pub bones: Vec<BoneSpec>,
}

/// Errors reading a body model.
#[derive(Debug, thiserror::Error)]
pub enum BodyError {
    /// Not valid JSON of the expected shape.
    #[error("body model: {0}")]
    Parse(#[from] serde_json::Error),
    /// A joint name that is not canonical.
    #[error("body model: bone `{bone}` names unknown joint `{joint}`")]
    UnknownJoint {
        /// Bone name.
        bone: String,
        /// Offending joint name.
        joint: String,
    },
    /// A value out of range.
    #[error("body model: bone `{bone}`: {what}")]
    Invalid {
        /// Bone name.
        bone: String,
        /// What is wrong.
        what: String,
    },
}

#[derive(Deserialize)]
struct BodyFile {
    name: String,
    bones: Vec<BoneFile>,
}

#[derive(Deserialize)]
struct BoneFile {
    name: String,
    from: String,
    to: String,
    radius_from: Real,
    radius_to: Real,
    segments: usize,
}

/// Standing height the radii of a body model are for (the shipped adult dancer's; body files
/// are taken to be of this height too), m.
pub const REFERENCE_HEIGHT_M: Real = 1.65;

/// Leg length (hip to knee to ankle) as a fraction of standing height: 0.245 + 0.246 (Winter's
/// segment lengths, as `skeleton::demo::Proportions`).
pub const LEG_FRACTION: Real = 0.491;

/// A performer's size, measured from a pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Performer {
    /// Standing height estimated from the legs, m.
    pub height_m: Real,
}

impl Performer {
    /// The performer of `pose`: height from the mean leg length (hip–knee + knee–ankle),
    /// which a bent knee or a raised arm does not change. `None` for legs shorter than 0.2 m
    /// or non-finite joints.
    pub fn measure(pose: &Pose) -> Option<Performer> {
        let d = |a: Joint, b: Joint| {
            let (p, q) = (pose.get(a), pose.get(b));
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        };
        let legs = d(Joint::LeftHip, Joint::LeftKnee)
            + d(Joint::LeftKnee, Joint::LeftAnkle)
            + d(Joint::RightHip, Joint::RightKnee)
            + d(Joint::RightKnee, Joint::RightAnkle);
        let leg = 0.5 * legs;
        (leg.is_finite() && leg > 0.2).then(|| Performer {
            height_m: leg / LEG_FRACTION,
        })
    }

    /// Scale from the reference body to this performer, kept within [0.5, 1.6] (a child to a
    /// very tall adult; beyond that the legs are mis-measured).
    pub fn scale(&self) -> Real {
        (self.height_m / REFERENCE_HEIGHT_M).clamp(0.5, 1.6)
    }
}

/// The shipped adult dancer body.
pub const DEFAULT_BODY_JSON: &str = include_str!("../../config/body_adult.json");

impl BodyModel {
    /// Parse a body model from JSON (see `config/body_adult.json`).
    pub fn from_json(text: &str) -> Result<Self, BodyError> {
        let file: BodyFile = serde_json::from_str(text)?;
        let mut bones = Vec::with_capacity(file.bones.len());
        for b in file.bones {
            let joint = |n: &str| {
                Joint::from_name(n).ok_or_else(|| BodyError::UnknownJoint {
                    bone: b.name.clone(),
                    joint: n.into(),
                })
            };
            let (from, to) = (joint(&b.from)?, joint(&b.to)?);
            let ok_r = |r: Real| r.is_finite() && r > 0.0 && r < 1.0;
            if !ok_r(b.radius_from) || !ok_r(b.radius_to) {
                return Err(BodyError::Invalid {
                    bone: b.name,
                    what: "radii must be in (0, 1) m".into(),
                });
            }
            if !(1..=16).contains(&b.segments) {
                return Err(BodyError::Invalid {
                    bone: b.name,
                    what: "segments must be 1..=16".into(),
                });
            }
            bones.push(BoneSpec {
                name: b.name,
                from,
                to,
                radius_from: b.radius_from,
                radius_to: b.radius_to,
                segments: b.segments,
            });
        }
        Ok(BodyModel {
            name: file.name,
            bones,
        })
    }

    /// The shipped adult dancer.
    pub fn default_adult() -> Self {
        Self::from_json(DEFAULT_BODY_JSON).expect("shipped body model is valid")
    }

    /// The same body with every bone in one capsule (the paper's unsplit baseline).
    pub fn unsplit(&self) -> Self {
        let mut m = self.clone();
        m.bones.iter_mut().for_each(|b| b.segments = 1);
        m
    }

    /// This body with every radius scaled by `scale` (a performer's [`Performer::scale`]):
    /// capsule lengths already follow the skeleton, so the whole body keeps the reference
    /// dancer's proportions at the performer's size.
    pub fn fitted(&self, scale: Real) -> Self {
        let mut m = self.clone();
        for b in &mut m.bones {
            b.radius_from *= scale;
            b.radius_to *= scale;
        }
        m
    }

    /// Total number of capsules.
    pub fn capsule_count(&self) -> usize {
        self.bones.iter().map(|b| b.segments).sum()
    }

    /// Index of the bone each capsule belongs to, in capsule order.
    pub fn capsule_bones(&self) -> Vec<usize> {
        self.bones
            .iter()
            .enumerate()
            .flat_map(|(i, b)| std::iter::repeat_n(i, b.segments))
            .collect()
    }

    /// For each capsule, whether the garment is *not* worn on it: the arms (bones with a
    /// shoulder, elbow or wrist at an end). In a pinch the projection gives way to these.
    pub fn capsule_outer(&self) -> Vec<bool> {
        use Joint::*;
        let arm = |j: Joint| {
            matches!(
                j,
                LeftShoulder | LeftElbow | LeftWrist | RightShoulder | RightElbow | RightWrist
            )
        };
        self.bones
            .iter()
            .flat_map(|b| std::iter::repeat_n(arm(b.from) || arm(b.to), b.segments))
            .collect()
    }

    /// Radial extent of the inner capsules (trunk and legs; not the arms) in the pelvis frame's
    /// horizontal plane `height` above the pelvis joint: the girth a waistband there must clear,
    /// m (0 when nothing reaches that plane).
    pub fn girth_radius(&self, pose: &Pose, radius_scale: Real, height: Real) -> Real {
        let mut caps = vec![Capsule::uniform([0.0; 3], [0.0; 3], 0.0); self.capsule_count()];
        self.capsules_into(pose, radius_scale, &mut caps);
        let outer = self.capsule_outer();
        let frames: Vec<_> = caps
            .iter()
            .zip(&outer)
            .filter(|(_, o)| !**o)
            .map(|(c, _)| c.frame())
            .collect();
        let f = Frame::pelvis(pose);
        let mut extent: Real = 0.0;
        for k in 0..64 {
            let a = std::f32::consts::TAU * k as Real / 64.0;
            // Walk in from 0.5 m until the first point inside the union.
            let mut r: Real = 0.5;
            while r > 0.0 {
                let p = f.apply([r * a.cos(), r * a.sin(), height]);
                if frames
                    .iter()
                    .any(|c| crate::sim::contact::point_capsule(c, p).distance < 0.0)
                {
                    break;
                }
                r -= 0.001;
            }
            extent = extent.max(r.max(0.0));
        }
        extent
    }

    /// Write the capsules of `pose` into `out` (length [`Self::capsule_count`]); radii scaled by
    /// `radius_scale`. Allocates nothing.
    pub fn capsules_into(&self, pose: &Pose, radius_scale: Real, out: &mut [Capsule]) {
        let mut i = 0;
        for bone in &self.bones {
            let a = pose.get(bone.from);
            let b = pose.get(bone.to);
            split_bone(
                a,
                b,
                bone.radius_from * radius_scale,
                bone.radius_to * radius_scale,
                &mut out[i..i + bone.segments],
            );
            i += bone.segments;
        }
    }
}

/// Closest points of segments `p0–p1` and `q0–q1`: parameters (s, t) in [0, 1].
fn closest_params(p0: [Real; 3], p1: [Real; 3], q0: [Real; 3], q1: [Real; 3]) -> (Real, Real) {
    let sub = |a: [Real; 3], b: [Real; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [Real; 3], b: [Real; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let (d1, d2, r) = (sub(p1, p0), sub(q1, q0), sub(p0, q0));
    let (a, e, f) = (dot(d1, d1), dot(d2, d2), dot(d2, r));
    let eps = 1e-12;
    if a <= eps && e <= eps {
        return (0.0, 0.0);
    }
    if a <= eps {
        return (0.0, (f / e).clamp(0.0, 1.0));
    }
    let c = dot(d1, r);
    if e <= eps {
        return ((-c / a).clamp(0.0, 1.0), 0.0);
    }
    let b = dot(d1, d2);
    let denom = a * e - b * b;
    let mut s = if denom > eps {
        ((b * f - c * e) / denom).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut t = (b * s + f) / e;
    if t < 0.0 {
        t = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if t > 1.0 {
        t = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    (s, t)
}

/// Moves every outer capsule (an arm: `outer`) out of the inner ones (trunk and legs) until
/// their surfaces are at least `gap` apart, by translating the whole capsule along the line
/// between their closest axis points (a few passes, as an arm can touch several).
///
/// Why: mocap joint centres put an arm resting on the body (hanging at the side, a hand on
/// the hip) centimetres inside the trunk or thigh capsule: flesh compresses, capsules do not.
/// Cloth between such overlapping capsules has no place outside both. Moving the arm out by
/// the overlap plus the cloth's thickness leaves room for it (the arm lies on the cloth, as
/// a real hand does; `gap` is that thickness, a layered garment's whole stack:
/// `sim::world::arm_room`). Allocates nothing.
pub fn separate_outer(caps: &mut [Capsule], outer: &[bool], gap: Real) {
    for _ in 0..3 {
        let mut moved = false;
        for o in 0..caps.len() {
            if !outer.get(o).copied().unwrap_or(false) {
                continue;
            }
            for i in 0..caps.len() {
                if outer.get(i).copied().unwrap_or(true) {
                    continue;
                }
                let (arm, body) = (caps[o], caps[i]);
                let (s, t) = closest_params(arm.a, arm.b, body.a, body.b);
                let at = |c: &Capsule, u: Real| {
                    [
                        c.a[0] + u * (c.b[0] - c.a[0]),
                        c.a[1] + u * (c.b[1] - c.a[1]),
                        c.a[2] + u * (c.b[2] - c.a[2]),
                    ]
                };
                let (pa, pb) = (at(&arm, s), at(&body, t));
                let d = [pa[0] - pb[0], pa[1] - pb[1], pa[2] - pb[2]];
                let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let need = arm.ra + s * (arm.rb - arm.ra) + body.ra + t * (body.rb - body.ra) + gap;
                // An axis through the other's axis has no direction to move in: left alone.
                if dist >= need || dist < 1e-6 {
                    continue;
                }
                let k = (need - dist) / dist;
                for (q, dq) in d.iter().enumerate() {
                    caps[o].a[q] += dq * k;
                    caps[o].b[q] += dq * k;
                }
                moved = true;
            }
        }
        if !moved {
            break;
        }
    }
}

/// Moves every outer capsule (an arm) off the given points (the pinned waistband, attached to
/// the body) until each point is at least `clearance` outside it, by translating the capsule
/// along the point's outward normal. The waistband is part of the body the arm rests on.
pub fn separate_outer_from_points(
    caps: &mut [Capsule],
    outer: &[bool],
    points: &[[Real; 3]],
    clearance: Real,
) {
    for (c, cap) in caps.iter_mut().enumerate() {
        if !outer.get(c).copied().unwrap_or(false) {
            continue;
        }
        for p in points {
            let k = cap.contact_point(*p);
            let deficit = clearance - k.distance;
            if deficit > 0.0 {
                // The point leaves along +normal, so the capsule moves along −normal.
                for q in 0..3 {
                    cap.a[q] -= deficit * k.normal[q];
                    cap.b[q] -= deficit * k.normal[q];
                }
            }
        }
    }
}

/// Split the tapered bone `a`–`b` into `out.len()` capsules with interpolated radii.
pub fn split_bone(a: [Real; 3], b: [Real; 3], ra: Real, rb: Real, out: &mut [Capsule]) {
    let n = out.len();
    let at = |t: Real| {
        [
            a[0] + t * (b[0] - a[0]),
            a[1] + t * (b[1] - a[1]),
            a[2] + t * (b[2] - a[2]),
        ]
    };
    for (k, c) in out.iter_mut().enumerate() {
        let (t0, t1) = (k as Real / n as Real, (k + 1) as Real / n as Real);
        *c = Capsule {
            a: at(t0),
            b: at(t1),
            ra: ra + t0 * (rb - ra),
            rb: ra + t1 * (rb - ra),
        };
    }
}

/// A rigid frame: origin and orthonormal axes (columns x, y, z).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Origin, m.
    pub origin: [Real; 3],
    /// Unit axes.
    pub axes: [[Real; 3]; 3],
}

impl Frame {
    /// The world frame.
    pub const WORLD: Frame = Frame {
        origin: [0.0; 3],
        axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    };

    /// Map a local point to world.
    #[inline]
    pub fn apply(&self, p: [Real; 3]) -> [Real; 3] {
        let [x, y, z] = self.axes;
        [
            self.origin[0] + p[0] * x[0] + p[1] * y[0] + p[2] * z[0],
            self.origin[1] + p[0] * x[1] + p[1] * y[1] + p[2] * z[1],
            self.origin[2] + p[0] * x[2] + p[1] * y[2] + p[2] * z[2],
        ]
    }

    /// Turn a local direction to world (no translation).
    #[inline]
    pub fn turn(&self, v: [Real; 3]) -> [Real; 3] {
        let [x, y, z] = self.axes;
        [
            v[0] * x[0] + v[1] * y[0] + v[2] * z[0],
            v[0] * x[1] + v[1] * y[1] + v[2] * z[1],
            v[0] * x[2] + v[1] * y[2] + v[2] * z[2],
        ]
    }

    /// The pelvis frame of a pose (REP-103 body axes: x forward, y left, z up): origin at the
    /// pelvis joint, y from the right hip to the left hip, z towards the spine made orthogonal.
    /// Degenerate hips or spine fall back to the world axes for that direction.
    pub fn pelvis(pose: &Pose) -> Frame {
        let o = pose.get(Joint::Pelvis);
        let lh = pose.get(Joint::LeftHip);
        let rh = pose.get(Joint::RightHip);
        let sp = pose.get(Joint::Spine);
        let norm = |v: [Real; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let mut y = [lh[0] - rh[0], lh[1] - rh[1], lh[2] - rh[2]];
        let ny = norm(y);
        y = if ny > 1e-4 && ny.is_finite() {
            [y[0] / ny, y[1] / ny, y[2] / ny]
        } else {
            [0.0, 1.0, 0.0]
        };
        let mut z = [sp[0] - o[0], sp[1] - o[1], sp[2] - o[2]];
        let d = z[0] * y[0] + z[1] * y[1] + z[2] * y[2];
        z = [z[0] - d * y[0], z[1] - d * y[1], z[2] - d * y[2]];
        let nz = norm(z);
        if nz > 1e-4 && nz.is_finite() {
            z = [z[0] / nz, z[1] / nz, z[2] / nz];
        } else {
            // World up made orthogonal to y (y is never vertical for a standing body).
            let d = y[2];
            z = [-d * y[0], -d * y[1], 1.0 - d * y[2]];
            let nz = norm(z).max(1e-6);
            z = [z[0] / nz, z[1] / nz, z[2] / nz];
        }
        let x = [
            y[1] * z[2] - y[2] * z[1],
            y[2] * z[0] - y[0] * z[2],
            y[0] * z[1] - y[1] * z[0],
        ];
        Frame {
            origin: o,
            axes: [x, y, z],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_body_splits_as_the_paper() {
        let m = BodyModel::default_adult();
        let seg = |n: &str| m.bones.iter().find(|b| b.name == n).unwrap().segments;
        assert_eq!(
            (seg("back"), seg("left_thigh"), seg("right_thigh")),
            (2, 3, 3)
        );
        assert_eq!((seg("left_shin"), seg("right_shin")), (2, 2));
        assert_eq!(m.capsule_count(), 22);
        assert_eq!(m.unsplit().capsule_count(), m.bones.len());
    }

    #[test]
    fn split_bones_cover_exactly_the_original_bone() {
        let whole = Capsule {
            a: [0.0, 0.1, 0.9],
            b: [0.05, 0.12, 0.5],
            ra: 0.089,
            rb: 0.059,
        };
        let mut pieces = [whole; 3];
        split_bone(whole.a, whole.b, whole.ra, whole.rb, &mut pieces);
        // Pieces chain end to end with continuous radii.
        assert_eq!(pieces[0].a, whole.a);
        assert_eq!(pieces[2].b, whole.b);
        for k in 0..2 {
            assert_eq!(pieces[k].b, pieces[k + 1].a);
            assert_eq!(pieces[k].rb, pieces[k + 1].ra);
        }
        // The union of the pieces' signed distances equals the whole's, everywhere sampled.
        let mut seed = 7u32;
        let mut rnd = || {
            seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
            (seed >> 8) as Real / (1u32 << 24) as Real
        };
        for _ in 0..3000 {
            let p = [rnd() * 0.4 - 0.15, rnd() * 0.4 - 0.08, rnd() * 0.7 + 0.35];
            let d_whole = whole.contact_point(p).distance;
            let d_union = pieces
                .iter()
                .map(|c| c.contact_point(p).distance)
                .fold(Real::INFINITY, Real::min);
            if d_whole >= 0.0 || d_union >= 0.0 {
                assert!(
                    (d_whole - d_union).abs() < 1e-5,
                    "{p:?}: {d_whole} vs {d_union}"
                );
            } else {
                assert!(d_union < 0.0);
            }
        }
    }

    #[test]
    fn a_performer_is_measured_by_the_legs_and_the_body_scales_with_them() {
        use crate::skeleton::demo::{HulaDancer, HulaDancerParams};
        for h in [1.5, 1.65, 1.9] {
            let d = HulaDancer::new(HulaDancerParams {
                height_m: h,
                ..Default::default()
            })
            .unwrap();
            // Mid-dance, knees bent: the estimate is still the dancer's height.
            let p = Performer::measure(&d.pose_at(7.3)).unwrap();
            assert!(
                (p.height_m - h as Real).abs() < 0.01 * h as Real,
                "{h}: {p:?}"
            );
            let body = BodyModel::default_adult().fitted(p.scale());
            let thigh = body.bones.iter().find(|b| b.name == "left_thigh").unwrap();
            let expect = 0.089 * h as Real / REFERENCE_HEIGHT_M;
            assert!((thigh.radius_from - expect).abs() < 0.01 * expect, "{h}");
        }
        let zero = Pose {
            time: 0.0,
            positions: [[0.0; 3]; crate::skeleton::JOINT_COUNT],
        };
        assert_eq!(Performer::measure(&zero), None);
    }

    #[test]
    fn an_arm_sunk_into_the_trunk_is_moved_out_by_the_overlap_and_the_gap() {
        let trunk = Capsule::uniform([0.0, 0.0, 0.8], [0.0, 0.0, 1.2], 0.11);
        // A hanging forearm 2 cm inside the trunk's surface.
        let arm = Capsule::uniform([0.0, 0.12, 0.9], [0.0, 0.12, 1.1], 0.03);
        let far = Capsule::uniform([0.0, 1.0, 0.9], [0.0, 1.0, 1.1], 0.03);
        let mut caps = [trunk, arm, far];
        separate_outer(&mut caps, &[false, true, true], 0.01);
        assert_eq!(caps[0], trunk, "the trunk stays");
        assert_eq!(caps[2], far, "an arm clear of the body stays");
        assert!((caps[1].a[1] - 0.15).abs() < 1e-6 && (caps[1].b[1] - 0.15).abs() < 1e-6);
        assert_eq!((caps[1].a[0], caps[1].a[2]), (0.0, 0.9));
        // The surfaces are now the gap apart.
        let d = trunk
            .contact_point([0.0, caps[1].a[1] - 0.03, 1.0])
            .distance;
        assert!((d - 0.01).abs() < 1e-6, "{d}");
    }

    #[test]
    fn girth_is_the_trunk_width_at_the_waistband() {
        let mut pose = Pose {
            time: 0.0,
            positions: [[0.0; 3]; crate::skeleton::JOINT_COUNT],
        };
        pose.positions[Joint::Pelvis.index()] = [0.0, 0.0, 1.0];
        pose.positions[Joint::Spine.index()] = [0.0, 0.0, 1.2];
        pose.positions[Joint::LeftHip.index()] = [0.0, 0.09, 0.9];
        pose.positions[Joint::RightHip.index()] = [0.0, -0.09, 0.9];
        let body = BodyModel::from_json(
            r#"{"name":"x","bones":[{"name":"back","from":"pelvis","to":"spine","radius_from":0.11,"radius_to":0.11,"segments":1}]}"#,
        )
        .unwrap();
        let g = body.girth_radius(&pose, 1.0, 0.08);
        assert!((g - 0.11).abs() <= 0.0011, "{g}");
    }

    #[test]
    fn bad_body_files_name_the_problem() {
        let e = BodyModel::from_json(r#"{"name":"x","bones":[{"name":"tail","from":"pelvis","to":"tail","radius_from":0.1,"radius_to":0.1,"segments":1}]}"#)
            .unwrap_err();
        assert!(e.to_string().contains("tail"));
        let e = BodyModel::from_json(r#"{"name":"x","bones":[{"name":"b","from":"pelvis","to":"spine","radius_from":-1,"radius_to":0.1,"segments":1}]}"#)
            .unwrap_err();
        assert!(e.to_string().contains("radii"));
    }

    #[test]
    fn pelvis_frame_is_orthonormal_and_right_handed() {
        let mut pose = Pose {
            time: 0.0,
            positions: [[0.0; 3]; crate::skeleton::JOINT_COUNT],
        };
        pose.positions[Joint::Pelvis.index()] = [0.0, 0.0, 0.9];
        pose.positions[Joint::LeftHip.index()] = [0.0, 0.09, 0.9];
        pose.positions[Joint::RightHip.index()] = [0.0, -0.09, 0.9];
        pose.positions[Joint::Spine.index()] = [0.02, 0.0, 1.1];
        let f = Frame::pelvis(&pose);
        let [x, y, z] = f.axes;
        let dot = |a: [Real; 3], b: [Real; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        assert!(dot(x, y).abs() < 1e-6 && dot(y, z).abs() < 1e-6 && dot(x, z).abs() < 1e-6);
        assert!((x[0] - 1.0).abs() < 0.01 && (y[1] - 1.0).abs() < 1e-6);
        // Degenerate: everything at one point still gives finite axes.
        let zero = Pose {
            time: 0.0,
            positions: [[0.0; 3]; crate::skeleton::JOINT_COUNT],
        };
        assert!(Frame::pelvis(&zero)
            .axes
            .iter()
            .flatten()
            .all(|v| v.is_finite()));
    }
}
