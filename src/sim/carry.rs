//! Carrying the cloth over a gap in the motion (frames skipped, or a pause): each particle goes
//! with the pelvis, and a particle resting on a trunk or leg capsule also goes with that
//! capsule, so a limb that moved relative to the pelvis during the gap brings the cloth on it
//! along instead of leaving it inside (see `Simulation::carry_to`).

use crate::sim::body::Frame;
use crate::sim::contact::{point_capsule, Capsule, CapsuleFrame};
use crate::sim::Real;

/// Distance from a capsule's surface within which a particle goes with the capsule (blended
/// linearly into the pelvis's motion at this distance), m: cloth resting on the body, its
/// layers included, and none of the skirt that hangs free.
pub const CARRY_REACH: Real = 0.03;

type M3 = [[Real; 3]; 3];

fn dot(a: [Real; 3], b: [Real; 3]) -> Real {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn mul(m: &M3, v: [Real; 3]) -> [Real; 3] {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}

/// The rotation (rows) of the pelvis from frame `f0` to frame `f1`: `F1 F0ᵀ`.
pub fn pelvis_turn(f0: &Frame, f1: &Frame) -> M3 {
    let mut m = [[0.0; 3]; 3];
    for (r, row) in m.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| f1.axes[k][r] * f0.axes[k][c]).sum();
        }
    }
    m
}

/// The rigid motion of one capsule from its old to its new place: its axis follows the bone,
/// and the turn about the axis (which a capsule's ends do not give) is the pelvis's.
#[derive(Clone, Copy, Debug)]
pub struct CapsuleCarry {
    old: CapsuleFrame,
    new: CapsuleFrame,
    e0: [Real; 3],
    e1: [Real; 3],
    scale: Real,
    turn: M3,
}

impl CapsuleCarry {
    /// The motion from `old` to `new`; `None` when the axis turned back on itself (over ≈ 154°
    /// from where the pelvis took it: no least turn is meaningful).
    pub fn new(old: &Capsule, new: &Capsule, pelvis: &M3) -> Option<CapsuleCarry> {
        let (old, new) = (old.frame(), new.frame());
        let (e0, e1, scale) = if old.len > 0.0 && new.len > 0.0 {
            (old.e, new.e, new.len / old.len)
        } else {
            // A sphere: the pelvis's turn about its centre.
            ([0.0, 0.0, 1.0], mul(pelvis, [0.0, 0.0, 1.0]), 1.0)
        };
        // The least rotation taking the pelvis-turned axis onto the new one, after the pelvis's.
        let u = mul(pelvis, e0);
        let c = dot(u, e1);
        if c < -0.9 {
            return None;
        }
        let k = [
            u[1] * e1[2] - u[2] * e1[1],
            u[2] * e1[0] - u[0] * e1[2],
            u[0] * e1[1] - u[1] * e1[0],
        ];
        let kx = [[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]];
        let mut least = [[0.0; 3]; 3];
        for r in 0..3 {
            for col in 0..3 {
                let kk: Real = (0..3).map(|j| kx[r][j] * kx[j][col]).sum();
                least[r][col] = Real::from(r == col) + kx[r][col] + kk / (1.0 + c);
            }
        }
        let mut turn = [[0.0; 3]; 3];
        for r in 0..3 {
            for col in 0..3 {
                turn[r][col] = (0..3).map(|j| least[r][j] * pelvis[j][col]).sum();
            }
        }
        Some(CapsuleCarry {
            old,
            new,
            e0,
            e1,
            scale,
            turn,
        })
    }

    /// Signed distance of `x` from the old capsule's surface.
    pub fn distance(&self, x: [Real; 3]) -> Real {
        point_capsule(&self.old, x).distance
    }

    /// Signed distance of `x` from the new capsule's surface.
    pub fn distance_after(&self, x: [Real; 3]) -> Real {
        point_capsule(&self.new, x).distance
    }

    /// Where `x` goes with the capsule: the same fraction along the axis (the bone's length may
    /// change), the same offset from it, turned.
    pub fn apply(&self, x: [Real; 3]) -> [Real; 3] {
        let a0 = self.old.a;
        let d = [x[0] - a0[0], x[1] - a0[1], x[2] - a0[2]];
        let t = dot(d, self.e0);
        let r = mul(
            &self.turn,
            [
                d[0] - t * self.e0[0],
                d[1] - t * self.e0[1],
                d[2] - t * self.e0[2],
            ],
        );
        let s = t * self.scale;
        [
            self.new.a[0] + s * self.e1[0] + r[0],
            self.new.a[1] + s * self.e1[1] + r[1],
            self.new.a[2] + s * self.e1[2] + r[2],
        ]
    }
}

/// Where a free particle at `p` goes, given `pelvis`, where the pelvis's motion takes it: with
/// the nearest capsule within [`CARRY_REACH`] (blended by distance), and with the capsule the
/// result would be inside (closer than `skin`), as a limb that moved during the gap pushed it.
pub fn with_capsules(
    p: [Real; 3],
    pelvis: [Real; 3],
    caps: &[CapsuleCarry],
    skin: Real,
) -> [Real; 3] {
    let near = caps
        .iter()
        .map(|c| (c.distance(p), c))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let mut x = pelvis;
    if let Some((d, c)) = near {
        let w = capsule_weight(d);
        if w > 0.0 {
            let q = c.apply(p);
            x = [0, 1, 2].map(|k| w * q[k] + (1.0 - w) * x[k]);
        }
    }
    match caps.iter().find(|c| c.distance_after(x) < skin) {
        Some(c) => c.apply(p),
        None => x,
    }
}

/// Weight of the capsule's motion for a particle `distance` from its surface (1 on and inside
/// it, 0 from [`CARRY_REACH`]).
pub fn capsule_weight(distance: Real) -> Real {
    (1.0 - distance / CARRY_REACH).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cap(a: [Real; 3], b: [Real; 3]) -> Capsule {
        Capsule {
            a,
            b,
            ra: 0.07,
            rb: 0.05,
        }
    }

    fn close(p: [Real; 3], q: [Real; 3]) -> bool {
        (0..3).all(|k| (p[k] - q[k]).abs() < 1e-5)
    }

    /// When the whole body moves rigidly, a capsule's motion is the pelvis's exactly.
    #[test]
    fn a_rigid_body_motion_carries_as_the_pelvis_does() {
        let f0 = Frame::WORLD;
        let f1 = Frame {
            origin: [1.0, 0.5, 0.0],
            axes: [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        };
        let pelvis = pelvis_turn(&f0, &f1);
        let local = |p: [Real; 3]| f1.apply(p);
        let old = cap([0.1, 0.1, 0.9], [0.12, 0.1, 0.5]);
        let new = cap(local(old.a), local(old.b));
        let c = CapsuleCarry::new(&old, &new, &pelvis).unwrap();
        for x in [[0.18, 0.1, 0.7], [0.1, 0.17, 0.6], [0.3, -0.2, 1.0]] {
            assert!(close(c.apply(x), local(x)), "{x:?}");
        }
    }

    /// A thigh lifted 60° about the hip: a point on its front stays on its front, at the same
    /// height along it and the same distance from its surface.
    #[test]
    fn a_lifted_thigh_keeps_the_cloth_on_it_in_place() {
        let pelvis = pelvis_turn(&Frame::WORLD, &Frame::WORLD);
        let hip = [0.0, 0.1, 0.9];
        let old = cap(hip, [0.0, 0.1, 0.5]);
        let (s, co) = (60f32.to_radians().sin(), 60f32.to_radians().cos());
        let new = cap(hip, [0.4 * s, 0.1, 0.9 - 0.4 * co]);
        let c = CapsuleCarry::new(&old, &new, &pelvis).unwrap();
        let front = [0.07, 0.1, 0.7];
        let moved = c.apply(front);
        let d0 = c.distance(front);
        let d1 = point_capsule(&new.frame(), moved).distance;
        assert!((d0 - d1).abs() < 1e-5, "{d0} -> {d1}");
        // Halfway down the bone, in front of it (+x turned by the lift: x cos, z sin).
        let want = [0.2 * s + 0.07 * co, 0.1, 0.9 - 0.2 * co + 0.07 * s];
        assert!(close(moved, want), "{moved:?} vs {want:?}");
        assert_eq!(capsule_weight(-0.01), 1.0);
        assert_eq!(capsule_weight(CARRY_REACH), 0.0);
    }

    #[test]
    fn a_reversed_bone_is_not_carried() {
        let pelvis = pelvis_turn(&Frame::WORLD, &Frame::WORLD);
        let old = cap([0.0, 0.0, 1.0], [0.0, 0.0, 0.5]);
        let new = cap([0.0, 0.0, 1.0], [0.0, 0.0, 1.5]);
        assert!(CapsuleCarry::new(&old, &new, &pelvis).is_none());
    }
}
