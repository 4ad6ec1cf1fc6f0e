//! BVH motion files (Biovision hierarchy): parsing, forward kinematics and sampling.
//!
//! A BVH file is a joint tree (`HIERARCHY`: each joint an `OFFSET` from its parent and a list of
//! `CHANNELS`) followed by `MOTION`: one line of channel values per frame. A joint's origin is its
//! joint centre (CMU `LeftUpLeg` is the hip, `LeftLeg` the knee); its local transform is the
//! translation `OFFSET` (+ its position channels) followed by its rotation channels applied in
//! the order listed (`Zrotation Yrotation Xrotation` is `R = Rz·Ry·Rx`, angles in degrees).
//!
//! Files do not state their units or their up axis. [`BvhOptions`] says how to read them:
//! [`Units::Auto`] picks the unit that makes the rest skeleton a person's height (the figure
//! closest to 1.7 m in ratio among metres, centimetres, inches and CMU units of 1/0.45 inch);
//! [`UpAxis::Y`] is the usual BVH frame (Y up, Z forward, X to the performer's left) and
//! [`UpAxis::Z`] is Z up, Y forward, X to the right. Output is REP-103: metres, x forward,
//! y left, z up.
//!
//! Rotations are interpolated as quaternions (shortest-arc slerp per joint), never as Euler
//! angles: real files flip between equivalent angle triples from one frame to the next.
//!
//! A damaged file gives a one-line [`BvhError`] with the line number; parsing never panics.

use std::collections::HashMap;

use nalgebra::{Quaternion, Translation3, UnitQuaternion, Vector3};

use super::naming::FrameTransform;

type V3 = Vector3<f64>;
type Q = UnitQuaternion<f64>;

/// A damaged or unsupported BVH file: the line (1-based; 0 = the file as a whole) and what is
/// wrong there.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {what}")]
pub struct BvhError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong.
    pub what: String,
}

fn err<T>(line: usize, what: impl Into<String>) -> Result<T, BvhError> {
    Err(BvhError {
        line,
        what: what.into(),
    })
}

/// One channel of a joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// Translation along an axis (0 = X, 1 = Y, 2 = Z), file units.
    Position(usize),
    /// Rotation about an axis, degrees.
    Rotation(usize),
}

impl Channel {
    fn parse(word: &str) -> Option<Channel> {
        let axis = match word.as_bytes().first()? {
            b'X' | b'x' => 0,
            b'Y' | b'y' => 1,
            b'Z' | b'z' => 2,
            _ => return None,
        };
        match word[1..].to_ascii_lowercase().as_str() {
            "position" => Some(Channel::Position(axis)),
            "rotation" => Some(Channel::Rotation(axis)),
            _ => None,
        }
    }
}

/// A joint of the hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhJoint {
    /// Name as in the file.
    pub name: String,
    /// Index of the parent joint (`None` for a root).
    pub parent: Option<usize>,
    /// Offset from the parent, file units.
    pub offset: [f64; 3],
    /// Channels in file order.
    pub channels: Vec<Channel>,
    /// Index of the first channel in a frame's values.
    pub first_channel: usize,
}

/// A parsed BVH file (file units and axes).
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    /// Joints in file order (a parent before its children).
    pub joints: Vec<BvhJoint>,
    /// End sites: (joint index, offset), file units.
    pub end_sites: Vec<(usize, [f64; 3])>,
    /// Seconds per frame.
    pub frame_time: f64,
    /// Values per frame.
    pub channels: usize,
    values: Vec<f64>,
}

/// Tokenised lines: (line number, words).
fn lines(text: &str) -> impl Iterator<Item = (usize, Vec<&str>)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.split_whitespace().collect::<Vec<_>>()))
        .filter(|(_, w)| !w.is_empty())
}

fn number(line: usize, word: &str, what: &str) -> Result<f64, BvhError> {
    match word.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => err(line, format!("{what} `{word}` is not a finite number")),
        Err(_) => err(line, format!("{what} `{word}` is not a number")),
    }
}

/// Channels must be at most one per kind and axis, and rotations all three or none (a rotation
/// order names each axis once).
fn check_channels(line: usize, joint: &str, ch: &[Channel]) -> Result<(), BvhError> {
    for (i, c) in ch.iter().enumerate() {
        if ch[..i].contains(c) {
            return err(line, format!("joint `{joint}` lists channel {c:?} twice"));
        }
    }
    let rot = ch
        .iter()
        .filter(|c| matches!(c, Channel::Rotation(_)))
        .count();
    if rot != 0 && rot != 3 {
        return err(
            line,
            format!(
                "joint `{joint}`: unknown rotation order ({rot} rotation channels, expected 3)"
            ),
        );
    }
    Ok(())
}

struct HierarchyParser<'a, I: Iterator<Item = (usize, Vec<&'a str>)>> {
    it: std::iter::Peekable<I>,
    joints: Vec<BvhJoint>,
    end_sites: Vec<(usize, [f64; 3])>,
    channels: usize,
    last_line: usize,
}

impl<'a, I: Iterator<Item = (usize, Vec<&'a str>)>> HierarchyParser<'a, I> {
    fn next(&mut self, what: &str) -> Result<(usize, Vec<&'a str>), BvhError> {
        match self.it.next() {
            Some(l) => {
                self.last_line = l.0;
                Ok(l)
            }
            None => err(
                self.last_line + 1,
                format!("file ends early: expected {what}"),
            ),
        }
    }

    fn expect_brace(&mut self, brace: &str) -> Result<(), BvhError> {
        let (n, w) = self.next(brace)?;
        if w != [brace] {
            return err(n, format!("expected `{brace}`, found `{}`", w.join(" ")));
        }
        Ok(())
    }

    fn offset(&mut self) -> Result<[f64; 3], BvhError> {
        let (n, w) = self.next("OFFSET")?;
        if w[0] != "OFFSET" || w.len() != 4 {
            return err(
                n,
                format!("expected `OFFSET x y z`, found `{}`", w.join(" ")),
            );
        }
        Ok([
            number(n, w[1], "offset")?,
            number(n, w[2], "offset")?,
            number(n, w[3], "offset")?,
        ])
    }

    /// A joint block after its `ROOT name` / `JOINT name` line.
    fn joint(&mut self, name: &str, parent: Option<usize>) -> Result<(), BvhError> {
        if self.joints.len() >= 1024 {
            return err(self.last_line, "more than 1024 joints");
        }
        self.expect_brace("{")?;
        let offset = self.offset()?;
        let (n, w) = self.next("CHANNELS")?;
        if w[0] != "CHANNELS" || w.len() < 2 {
            return err(
                n,
                format!("expected `CHANNELS n ...`, found `{}`", w.join(" ")),
            );
        }
        let count: usize = match w[1].parse() {
            Ok(c) if c <= 6 => c,
            _ => return err(n, format!("channel count `{}` is not 0..=6", w[1])),
        };
        if w.len() - 2 != count {
            return err(
                n,
                format!(
                    "joint `{name}` declares {count} channels but lists {}",
                    w.len() - 2
                ),
            );
        }
        let mut channels = Vec::with_capacity(count);
        for word in &w[2..] {
            match Channel::parse(word) {
                Some(c) => channels.push(c),
                None => return err(n, format!("joint `{name}`: unknown channel `{word}`")),
            }
        }
        check_channels(n, name, &channels)?;
        let index = self.joints.len();
        self.joints.push(BvhJoint {
            name: name.to_string(),
            parent,
            offset,
            channels,
            first_channel: self.channels,
        });
        self.channels += count;
        loop {
            let (n, w) = self.next("JOINT, End Site or `}`")?;
            match w[0] {
                "}" if w.len() == 1 => return Ok(()),
                "JOINT" if w.len() == 2 => self.joint(w[1], Some(index))?,
                "End" if w.get(1) == Some(&"Site") => {
                    self.expect_brace("{")?;
                    let o = self.offset()?;
                    self.end_sites.push((index, o));
                    self.expect_brace("}")?;
                }
                _ => return err(n, format!("unexpected `{}` in joint `{name}`", w.join(" "))),
            }
        }
    }

    /// `HIERARCHY`, the joint tree, up to `MOTION`.
    fn hierarchy(&mut self) -> Result<(), BvhError> {
        let (n, w) = self.next("HIERARCHY")?;
        if w != ["HIERARCHY"] {
            return err(n, format!("expected `HIERARCHY`, found `{}`", w.join(" ")));
        }
        loop {
            let (n, w) = self.next("ROOT or MOTION")?;
            match w[0] {
                "ROOT" if w.len() == 2 => self.joint(w[1], None)?,
                "MOTION" if w.len() == 1 => break,
                _ => {
                    return err(
                        n,
                        format!("expected `ROOT name` or `MOTION`, found `{}`", w.join(" ")),
                    )
                }
            }
        }
        if self.joints.is_empty() {
            return err(self.last_line, "MOTION before any ROOT joint");
        }
        Ok(())
    }

    /// `Frames: N` and `Frame Time: s`: the line of the latter, N and s.
    fn motion_header(&mut self) -> Result<(usize, usize, f64), BvhError> {
        let (n, w) = self.next("Frames:")?;
        let frames: usize = match (w.as_slice(), w.get(1).map(|s| s.parse::<usize>())) {
            (["Frames:", _], Some(Ok(f))) if f > 0 => f,
            _ => {
                return err(
                    n,
                    format!("expected `Frames: N` (N > 0), found `{}`", w.join(" ")),
                )
            }
        };
        let (n, w) = self.next("Frame Time:")?;
        let frame_time = match w.as_slice() {
            ["Frame", "Time:", t] => number(n, t, "frame time")?,
            _ => {
                return err(
                    n,
                    format!("expected `Frame Time: s`, found `{}`", w.join(" ")),
                )
            }
        };
        if !(frame_time > 1e-5 && frame_time < 10.0) {
            return err(n, format!("frame time {frame_time} s is not in (1e-5, 10)"));
        }
        Ok((n, frames, frame_time))
    }

    /// `frames` lines of one value per channel, and nothing after them (`n`: the line before).
    fn motion(&mut self, n: usize, frames: usize) -> Result<Vec<f64>, BvhError> {
        let channels = self.channels;
        if frames.saturating_mul(channels.max(1)) > 50_000_000 {
            return err(
                n,
                format!("{frames} frames of {channels} channels is too large"),
            );
        }
        let mut values = Vec::with_capacity(frames * channels);
        for k in 0..frames {
            let Some((n, w)) = self.it.next() else {
                return err(
                    self.last_line + 1,
                    format!("motion truncated: {k} of {frames} frames"),
                );
            };
            self.last_line = n;
            if w.len() != channels {
                return err(
                    n,
                    format!("frame {k} has {} values, expected {channels}", w.len()),
                );
            }
            for (c, word) in w.iter().enumerate() {
                values.push(number(n, word, &format!("frame {k} value {}", c + 1))?);
            }
        }
        if let Some((n, w)) = self.it.next() {
            return err(
                n,
                format!("more motion than the {frames} frames declared: `{}`", w[0]),
            );
        }
        Ok(values)
    }
}

impl Bvh {
    /// Parse a BVH file's text.
    pub fn parse(text: &str) -> Result<Bvh, BvhError> {
        let mut p = HierarchyParser {
            it: lines(text).peekable(),
            joints: Vec::new(),
            end_sites: Vec::new(),
            channels: 0,
            last_line: 0,
        };
        p.hierarchy()?;
        let (n, frames, frame_time) = p.motion_header()?;
        let channels = p.channels;
        let values = p.motion(n, frames)?;
        Ok(Bvh {
            joints: p.joints,
            end_sites: p.end_sites,
            frame_time,
            channels,
            values,
        })
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.values.len() / self.channels.max(1)
    }

    /// Length of the motion: (frames − 1) · frame time, s.
    pub fn duration(&self) -> f64 {
        (self.frames().saturating_sub(1)) as f64 * self.frame_time
    }

    /// Index of the joint named `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    fn frame_values(&self, k: usize) -> &[f64] {
        let k = k.min(self.frames().saturating_sub(1));
        &self.values[k * self.channels..(k + 1) * self.channels]
    }

    /// A joint's local translation and rotation in one frame (file units and axes).
    fn local(&self, j: usize, k: usize) -> (V3, Q) {
        let joint = &self.joints[j];
        let v =
            &self.frame_values(k)[joint.first_channel..joint.first_channel + joint.channels.len()];
        let mut t = V3::from(joint.offset);
        let mut r = Q::identity();
        for (c, value) in joint.channels.iter().zip(v) {
            match *c {
                Channel::Position(a) => t[a] += value,
                Channel::Rotation(a) => {
                    r *= Q::from_axis_angle(&V3::ith_axis(a), value.to_radians());
                }
            }
        }
        (t, r)
    }

    /// Global (file frame) transforms of every joint at time `t` s from the first frame:
    /// local translations interpolated linearly and local rotations by slerp between the two
    /// frames around `t` (clamped to the motion).
    pub fn global_at(&self, t: f64) -> Vec<(V3, Q)> {
        let f = if t.is_finite() {
            (t / self.frame_time).clamp(0.0, self.frames().saturating_sub(1) as f64)
        } else {
            0.0
        };
        let k0 = f.floor() as usize;
        let a = f - k0 as f64;
        let mut out: Vec<(V3, Q)> = Vec::with_capacity(self.joints.len());
        for j in 0..self.joints.len() {
            let (t0, r0) = self.local(j, k0);
            let (t, r) = if a > 0.0 {
                let (t1, r1) = self.local(j, k0 + 1);
                // Shortest arc: q and −q are the same rotation.
                let r1 = if r0.coords.dot(&r1.coords) < 0.0 {
                    Q::new_unchecked(-r1.into_inner())
                } else {
                    r1
                };
                (t0 + (t1 - t0) * a, r0.slerp(&r1, a))
            } else {
                (t0, r0)
            };
            let g = match self.joints[j].parent {
                Some(p) => {
                    let (pt, pr) = out[p];
                    (pt + pr * t, pr * r)
                }
                None => (t, r),
            };
            out.push(g);
        }
        out
    }

    /// Rest-pose positions (all channels zero) of every joint and end site, file units.
    fn rest_points(&self) -> Vec<V3> {
        let mut pos: Vec<V3> = Vec::with_capacity(self.joints.len());
        for j in &self.joints {
            let o = V3::from(j.offset);
            pos.push(j.parent.map_or(o, |p| pos[p] + o));
        }
        let ends: Vec<V3> = self
            .end_sites
            .iter()
            .map(|(j, o)| pos[*j] + V3::from(*o))
            .collect();
        pos.extend(ends);
        pos
    }

    /// Extent of the rest skeleton along the up axis, file units.
    pub fn rest_height(&self, up: UpAxis) -> f64 {
        let a = match up {
            UpAxis::Y => 1,
            UpAxis::Z => 2,
        };
        let pts = self.rest_points();
        let lo = pts.iter().map(|p| p[a]).fold(f64::INFINITY, f64::min);
        let hi = pts.iter().map(|p| p[a]).fold(f64::NEG_INFINITY, f64::max);
        (hi - lo).max(0.0)
    }
}

/// Length unit of a BVH file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Units {
    /// Chosen from the rest skeleton (see the module docs).
    Auto,
    /// Metres.
    Metre,
    /// Centimetres.
    Centimetre,
    /// Inches.
    Inch,
    /// CMU database units: 1/0.45 inch ≈ 0.0564 m.
    Cmu,
}

/// Metres per CMU unit (the CMU database's `0.45` scale: 1 unit = 1/0.45 inch).
pub const CMU_UNIT_M: f64 = 0.0254 / 0.45;

impl Units {
    /// Parse `auto|m|cm|inch|cmu`.
    pub fn from_name(s: &str) -> Option<Units> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" => Some(Units::Auto),
            "m" | "metre" | "meter" => Some(Units::Metre),
            "cm" => Some(Units::Centimetre),
            "inch" | "in" => Some(Units::Inch),
            "cmu" => Some(Units::Cmu),
            _ => None,
        }
    }

    /// Metres per file unit (`None` for `Auto`).
    pub fn metres(self) -> Option<f64> {
        match self {
            Units::Auto => None,
            Units::Metre => Some(1.0),
            Units::Centimetre => Some(0.01),
            Units::Inch => Some(0.0254),
            Units::Cmu => Some(CMU_UNIT_M),
        }
    }
}

/// Up axis of a BVH file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UpAxis {
    /// Y up, Z forward, X to the performer's left (the usual BVH frame).
    Y,
    /// Z up, Y forward, X to the performer's right.
    Z,
}

impl UpAxis {
    /// Parse `y|z`.
    pub fn from_name(s: &str) -> Option<UpAxis> {
        match s.trim().to_ascii_lowercase().as_str() {
            "y" => Some(UpAxis::Y),
            "z" => Some(UpAxis::Z),
            _ => None,
        }
    }

    /// The rotation taking file axes to REP-103 (x forward, y left, z up).
    fn to_ros(self) -> Q {
        let m = match self {
            // x = Z, y = X, z = Y.
            UpAxis::Y => nalgebra::Matrix3::new(0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0),
            // x = Y, y = −X, z = Z.
            UpAxis::Z => nalgebra::Matrix3::new(0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0),
        };
        Q::from_matrix(&m)
    }
}

/// How to read a BVH file into the fixed frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhOptions {
    /// Length unit.
    pub units: Units,
    /// Up axis.
    pub up: UpAxis,
    /// Extra scale about the ground point under the first frame's root (1 = as the units say):
    /// studies of taller and shorter performers.
    pub scale: f64,
    /// Mirror the motion left to right (through the vertical plane of the first frame's root
    /// along the forward axis): studies of the mirrored performer.
    pub mirror: bool,
}

impl Default for BvhOptions {
    fn default() -> Self {
        BvhOptions {
            units: Units::Auto,
            up: UpAxis::Y,
            scale: 1.0,
            mirror: false,
        }
    }
}

/// A BVH clip in the fixed frame: every joint's [`FrameTransform`] at any time.
#[derive(Clone, Debug)]
pub struct BvhClip {
    bvh: Bvh,
    metres: f64,
    to_ros: Q,
    scale: f64,
    mirror: bool,
    ground: V3,
}

/// Person height the automatic unit aims for, m.
const TYPICAL_HEIGHT_M: f64 = 1.7;

impl BvhClip {
    /// A clip from a parsed file. `Auto` units are resolved here; a rest skeleton of zero
    /// height or a bad scale is an error.
    pub fn new(bvh: Bvh, options: BvhOptions) -> Result<BvhClip, BvhError> {
        let h = bvh.rest_height(options.up);
        if !(h > 0.0 && h.is_finite()) {
            return err(
                0,
                "the rest skeleton has no height along the up axis (check --bvh-up)",
            );
        }
        if !(options.scale > 0.01 && options.scale < 100.0) {
            return err(0, format!("scale {} is not in (0.01, 100)", options.scale));
        }
        let metres = match options.units.metres() {
            Some(m) => m,
            None => [Units::Metre, Units::Centimetre, Units::Inch, Units::Cmu]
                .iter()
                .filter_map(|u| u.metres())
                .min_by(|a, b| {
                    let da = (h * a / TYPICAL_HEIGHT_M).ln().abs();
                    let db = (h * b / TYPICAL_HEIGHT_M).ln().abs();
                    da.total_cmp(&db)
                })
                .expect("candidates"),
        };
        let mut clip = BvhClip {
            bvh,
            metres,
            to_ros: options.up.to_ros(),
            scale: options.scale,
            mirror: options.mirror,
            ground: V3::zeros(),
        };
        let root = clip.raw_at(0.0)[0].0;
        clip.ground = V3::new(root.x, root.y, 0.0);
        Ok(clip)
    }

    /// Parse a file's text into a clip.
    pub fn from_text(text: &str, options: BvhOptions) -> Result<BvhClip, BvhError> {
        BvhClip::new(Bvh::parse(text)?, options)
    }

    /// The parsed file.
    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// Metres per file unit in use.
    pub fn metres_per_unit(&self) -> f64 {
        self.metres
    }

    /// Rest skeleton height in metres (after scale).
    pub fn rest_height_m(&self, up: UpAxis) -> f64 {
        self.bvh.rest_height(up) * self.metres * self.scale
    }

    /// Seconds per frame.
    pub fn frame_time(&self) -> f64 {
        self.bvh.frame_time
    }

    /// Length of the clip, s.
    pub fn duration(&self) -> f64 {
        self.bvh.duration()
    }

    /// Joint transforms in REP-103 metres, before the scale about the ground point.
    fn raw_at(&self, t: f64) -> Vec<(V3, Q)> {
        let c = self.to_ros;
        self.bvh
            .global_at(t)
            .into_iter()
            .map(|(p, r)| (c * (p * self.metres), c * r * c.inverse()))
            .collect()
    }

    /// Every joint's transform at `t` s from the first frame, keyed by its name.
    pub fn transforms_at(&self, t: f64) -> HashMap<&str, FrameTransform> {
        self.raw_at(t)
            .into_iter()
            .zip(&self.bvh.joints)
            .map(|((p, r), j)| {
                let mut p = self.ground + (p - self.ground) * self.scale;
                let mut r = r;
                if self.mirror {
                    // Reflection M = diag(1, −1, 1): positions p → Mp, orientations R → MRM
                    // (a proper rotation again; the frame's y axis is reflected).
                    p.y = 2.0 * self.ground.y - p.y;
                    let q = r.coords;
                    r = Q::new_unchecked(Quaternion::new(q.w, -q.x, q.y, -q.z));
                }
                let q = r.coords;
                (
                    j.name.as_str(),
                    FrameTransform {
                        translation: [p.x, p.y, p.z],
                        rotation: [q.x, q.y, q.z, q.w],
                    },
                )
            })
            .collect()
    }

    /// Joint names in file order.
    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.bvh.joints.iter().map(|j| j.name.as_str())
    }
}

/// A translation and rotation as a `FrameTransform`-compatible isometry (for tests and TF).
pub fn isometry(t: &FrameTransform) -> nalgebra::Isometry3<f64> {
    let [x, y, z, w] = t.rotation;
    nalgebra::Isometry3::from_parts(
        Translation3::new(t.translation[0], t.translation[1], t.translation[2]),
        Q::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_BONES: &str = "HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT Knee
  {
    OFFSET 0 -40 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -40 0
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.5
0 80 0 0 0 0 0 0 0
10 80 0 0 0 0 90 0 0
20 80 0 0 0 0 0 0 0
";

    #[test]
    fn forward_kinematics_follows_offsets_and_rotations() {
        let b = Bvh::parse(TWO_BONES).unwrap();
        assert_eq!((b.frames(), b.channels, b.joints.len()), (3, 9, 2));
        assert_eq!(b.duration(), 1.0);
        // Frame 1: the knee (child) is rotated 90° about Z at the knee: the end is irrelevant,
        // the knee itself sits 40 below the hips.
        let g = b.global_at(0.5);
        assert!((g[1].0 - V3::new(10.0, 40.0, 0.0)).norm() < 1e-9);
        // Its rotation maps the bone (0, −40, 0) to (40, 0, 0) (Rz by +90°).
        let end = g[1].0 + g[1].1 * V3::new(0.0, -40.0, 0.0);
        assert!((end - V3::new(50.0, 40.0, 0.0)).norm() < 1e-9, "{end:?}");
        // Half-way between frames 0 and 1: position lerped, rotation slerped (45°).
        let g = b.global_at(0.25);
        assert!((g[0].0.x - 5.0).abs() < 1e-9);
        assert!((g[1].1.angle().to_degrees() - 45.0).abs() < 1e-9);
    }

    #[test]
    fn euler_flips_interpolate_as_the_same_rotation() {
        // (Z, X, Y) = (180, 0, 180) and (0, 180, 0) are the same rotation; a raw Euler lerp
        // would swing through (90, 90, 90) half-way.
        let text = TWO_BONES
            .replace("10 80 0 0 0 0 90 0 0", "0 80 0 0 0 0 180 0 180")
            .replace("20 80 0 0 0 0 0 0 0", "0 80 0 0 0 0 0 180 0");
        let b = Bvh::parse(&text).unwrap();
        let (a, m, c) = (b.global_at(0.5), b.global_at(0.75), b.global_at(1.0));
        assert!(a[1].1.angle_to(&c[1].1) < 1e-9, "same rotation");
        assert!(a[1].1.angle_to(&m[1].1) < 1e-9, "no swing in between");
    }

    #[test]
    fn units_and_up_axis_give_rep103_metres() {
        // The rest skeleton is 80 units tall: 80 cm is off, 80 CMU units ≈ 4.5 m is off, 80
        // inch = 2.03 m is the closest to a person.
        let clip = BvhClip::from_text(TWO_BONES, BvhOptions::default()).unwrap();
        assert_eq!(clip.metres_per_unit(), 0.0254);
        let t = clip.transforms_at(0.0);
        // Y up → z up; the hips 80 units up.
        let hips = t["Hips"].translation;
        assert!((hips[2] - 80.0 * 0.0254).abs() < 1e-9 && hips[0].abs() < 1e-12);
        // File +X (the performer's left) is REP-103 +y; at t = 1 s the root moved 20 in X.
        let hips = clip.transforms_at(1.0)["Hips"].translation;
        assert!((hips[1] - 20.0 * 0.0254).abs() < 1e-9);
        let cm = BvhOptions {
            units: Units::Centimetre,
            ..Default::default()
        };
        let clip = BvhClip::from_text(TWO_BONES, cm).unwrap();
        assert!((clip.transforms_at(0.0)["Knee"].translation[2] - 0.4).abs() < 1e-9);
        // Z up: the file's Y is forward; the skeleton lies along Y so has no Z height.
        let z = BvhOptions {
            up: UpAxis::Z,
            ..Default::default()
        };
        assert!(BvhClip::from_text(TWO_BONES, z)
            .unwrap_err()
            .to_string()
            .contains("height"));
    }

    #[test]
    fn scale_is_about_the_ground_under_the_root() {
        let opts = |scale| BvhOptions {
            units: Units::Centimetre,
            scale,
            ..Default::default()
        };
        let a = BvhClip::from_text(TWO_BONES, opts(1.0)).unwrap();
        let b = BvhClip::from_text(TWO_BONES, opts(1.2)).unwrap();
        let (pa, pb) = (a.transforms_at(0.0), b.transforms_at(0.0));
        for j in ["Hips", "Knee"] {
            let (p, q) = (pa[j].translation, pb[j].translation);
            assert!((q[2] - 1.2 * p[2]).abs() < 1e-12 && (q[0] - p[0]).abs() < 1e-12);
        }
    }

    fn line_of(text: &str) -> (usize, String) {
        let e = Bvh::parse(text).unwrap_err();
        (e.line, e.to_string())
    }

    #[test]
    fn damaged_files_name_the_line() {
        // Truncated motion: 2 of 3 frames.
        let cut = TWO_BONES.trim_end().rsplit_once('\n').unwrap().0;
        let (l, e) = line_of(cut);
        assert!(l == 21 && e.contains("truncated: 2 of 3"), "{e}");
        // A frame with a missing value.
        let (l, e) = line_of(&TWO_BONES.replace("10 80 0 0 0 0 90 0 0", "10 80 0 0 0 0 90 0"));
        assert!(l == 20 && e.contains("8 values, expected 9"), "{e}");
        // NaN and garbage values.
        let (l, e) = line_of(&TWO_BONES.replace("10 80 0 0 0 0 90", "10 80 nan 0 0 0 90"));
        assert!(l == 20 && e.contains("`nan` is not a finite number"), "{e}");
        let (l, e) = line_of(&TWO_BONES.replace("OFFSET 0 -40 0\n    CH", "OFFSET 0 x 0\n    CH"));
        assert!(l == 8 && e.contains("`x` is not a number"), "{e}");
        // Channel count disagreeing with the list.
        let (l, e) = line_of(&TWO_BONES.replace("CHANNELS 3 Zrotation", "CHANNELS 4 Zrotation"));
        assert!(
            l == 9 && e.contains("declares 4 channels but lists 3"),
            "{e}"
        );
        // Unknown rotation orders: a repeated axis, two axes, an unknown channel.
        let (l, e) = line_of(&TWO_BONES.replace(
            "Zrotation Xrotation Yrotation",
            "Zrotation Xrotation Xrotation",
        ));
        assert!(l == 9 && e.contains("twice"), "{e}");
        let (l, e) = line_of(&TWO_BONES.replace(
            "CHANNELS 3 Zrotation Xrotation Yrotation",
            "CHANNELS 2 Zrotation Xrotation",
        ));
        assert!(l == 9 && e.contains("unknown rotation order"), "{e}");
        let (l, e) = line_of(&TWO_BONES.replace(
            "Zrotation Xrotation Yrotation",
            "Zrotation Xrotation Wrotation",
        ));
        assert!(l == 9 && e.contains("unknown channel `Wrotation`"), "{e}");
        // Hierarchy cut short, a missing brace, extra motion.
        let (l, e) = line_of("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n");
        assert!(l == 5 && e.contains("file ends early"), "{e}");
        let (l, e) = line_of(&TWO_BONES.replacen("{\n  OFFSET", "OFFSET", 1));
        assert!(l == 3 && e.contains("expected `{`"), "{e}");
        let (l, e) = line_of(&format!("{TWO_BONES}1 2 3\n"));
        assert!(l == 22 && e.contains("more motion"), "{e}");
        let (_, e) = line_of("");
        assert!(e.contains("HIERARCHY"), "{e}");
    }

    #[test]
    fn no_input_makes_it_panic() {
        // Every prefix of a valid file and every single-byte change is an error or a clip.
        let bytes = TWO_BONES.as_bytes();
        for cut in 0..bytes.len() {
            let _ = Bvh::parse(&TWO_BONES[..cut]);
        }
        for i in 0..bytes.len() {
            for b in [b'9', b' ', b'\n', b'-', b'{', b'}', b'e'] {
                let mut v = bytes.to_vec();
                v[i] = b;
                if let Ok(s) = std::str::from_utf8(&v) {
                    if let Ok(bvh) = Bvh::parse(s) {
                        let _ = bvh.global_at(0.3);
                        let _ = BvhClip::new(bvh, BvhOptions::default());
                    }
                }
            }
        }
    }
}
