//! Point–triangle contact between neighbouring layers of a layered garment, whose order
//! (inner → outer, piece 0 innermost) is known.
//!
//! The particle spheres of [`super::SelfContact`] are a penalty: the thighs squeezing a pāʻū
//! overcome it, and a particle can pass between the other layer's particles. This pass is the
//! guarantee behind it. Every free particle of layer `k + 1` must lie at least the thickness
//! `h` outside layer `k`'s surface, and every particle of layer `k` at least `h` inside layer
//! `k + 1`'s: signed distance to the triangles, sign by the angle-weighted pseudonormal of the
//! closest feature (Bærentzen & Aanæs 2005), outward judged on the rest shape. A particle
//! short of that is moved out along the distance's gradient, and the closest point's triangle
//! the other way, split by inverse mass and barycentric weight (the point–triangle constraint
//! of position-based dynamics, Müller et al. 2007, solved exactly in one projection), so
//! momentum is kept. Because the side is known, a particle already on the wrong side is moved
//! back, not pushed further through.
//!
//! Velocities: the relative velocity approaching along the normal is removed (an inelastic
//! contact; the position correction itself adds no velocity, so undoing a crossing shoots
//! nothing away), and the tangential slip is cut by Coulomb friction: by at most `μ` times the
//! normal change of relative velocity, counting the position correction over the pass interval
//! as a velocity (position-based friction, Macklin et al. 2014).
//!
//! Candidates come from the self-contact pair list: the particle's nearest listed vertex of
//! the neighbouring layer, and the triangles around it. The closest point is parry3d's
//! point–triangle projection. Serial, in index order, into buffers sized when the garment is
//! built: deterministic and allocation-free.

use parry3d::math::Point;
use parry3d::query::PointQueryWithLocation;
use parry3d::shape::{Triangle, TrianglePointLocation};

use super::{add, cross, dot, norm, scale, sub, SelfContact};
use crate::sim::garment::Cloth;
use crate::sim::Real;

const NONE: u32 = u32::MAX;

/// The law of a pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayerLaw {
    /// Distance a layer keeps from the next one's surface, m.
    pub thickness: Real,
    /// Coulomb friction coefficient between layers.
    pub friction: Real,
    /// Time since the last pass, s (the slip friction is measured over).
    pub interval: Real,
    /// Deepest crossing undone where the closest surface was found through the pair list
    /// (another part of the layer than the particle's own correspondent), m: deeper, it may be
    /// the wrong sheet of a tangle (a fold of one layer through a cell of the other), and the
    /// side is not trusted. Through the correspondent's patch the bound is the patch's own
    /// reach ([`LayerContact::reach`]).
    pub max_step: Real,
    /// Most a particle is moved in one pass, m (a deep crossing is undone over several).
    pub max_move: Real,
}

/// What a pass did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LayerCount {
    /// Particles measured against a neighbouring layer's surface.
    pub tested: u64,
    /// Particles closer than the thickness (or on the wrong side) that were moved.
    pub corrected: u64,
    /// Of those, particles that were on the wrong side.
    pub crossed: u64,
    /// Of those, particles deeper than the shallow window (`max_step`), seen going through.
    pub deep: u64,
}

/// Which side of the other layer a particle belongs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    Outside,
    Inside,
}

/// Closest point of a layer's surface to a particle.
struct Closest {
    tri: [usize; 3],
    bary: [Real; 3],
    /// Unit direction in which the signed distance grows (outward), at the particle.
    normal: [Real; 3],
    /// Signed distance, m (negative: inside).
    signed: Real,
}

/// Topology and buffers of the layer pass.
#[derive(Clone, Debug)]
pub struct LayerContact {
    piece_len: usize,
    tris: Vec<[u32; 3]>,
    /// Triangle across each edge, in parry's numbering (AB, BC, AC); NONE on the open edge.
    across: Vec<[u32; 3]>,
    ring_start: Vec<u32>,
    ring: Vec<u32>,
    /// Vertices on a layer's open edge (waist and hem rows): no side there.
    open: Vec<bool>,
    /// +1 where a piece's triangles face outward, −1 where inward.
    facing: Vec<Real>,
    /// Unit outward normal of each triangle, this pass.
    normal: Vec<[Real; 3]>,
    /// Grid rows (around, wrapping) and columns (down) of a piece.
    around: usize,
    down: usize,
    /// Radius of the ball around a particle's correspondent that its patch covers on the rest
    /// shape, m: within it the correspondent's side is trusted.
    reach: Real,
    /// Nearest candidate vertex of the layer inside / outside each particle, its squared
    /// distance, and whether it came from the correspondent's patch.
    below: Vec<Nearest>,
    above: Vec<Nearest>,
    /// Positions at the last pass.
    last: [Vec<Real>; 3],
    /// Each particle's signed distance to the layer inside / outside it at the last pass,
    /// positive on its own side (NaN: not measured).
    last_signed: Vec<[Real; 2]>,
    /// Particles that went through the layer inside / outside them (seen passing, not a
    /// sign that flipped at a distance) and are not back yet.
    through: Vec<[bool; 2]>,
}

/// A particle's nearest candidate vertex of a neighbouring layer.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Nearest {
    vertex: u32,
    d2: Real,
    patch: bool,
}

impl Nearest {
    const NONE: Nearest = Nearest {
        vertex: NONE,
        d2: Real::MAX,
        patch: false,
    };
}

/// Grid steps around a particle's correspondent (the same row and column in the neighbouring
/// layer) whose vertices are candidates: a 5 × 5 patch, so a particle has candidates however
/// far it went through, and the nearest of them is a corner of the triangle it crossed.
pub const PATCH: usize = 2;

/// Hops of the local descent from the nearest candidate vertex to a closer one on its ring.
const HOPS: usize = 2;

impl LayerContact {
    /// The pass for `cloth`; empty (and never active) unless it is a garment of layers.
    pub fn new(cloth: &Cloth) -> Self {
        // Layers of a tube (the pāʻū): inner and outer are judged radially on the rest shape.
        let layered = cloth.layer_gap.is_some() && cloth.pieces > 1 && cloth.wrap;
        let n = if layered { cloth.len() } else { 0 };
        let tris: Vec<[u32; 3]> = if layered {
            cloth.triangles.clone()
        } else {
            Vec::new()
        };
        let (ring_start, ring) = vertex_rings(n, &tris);
        let across = edge_neighbours(&tris);
        let mut open = vec![false; n];
        for (t, a) in tris.iter().zip(&across) {
            for (e, &u) in a.iter().enumerate() {
                if u == NONE {
                    let (i, j) = edge(e);
                    open[t[i] as usize] = true;
                    open[t[j] as usize] = true;
                }
            }
        }
        let facing = (0..cloth.pieces).map(|k| piece_facing(cloth, k)).collect();
        let reach = if layered { patch_reach(cloth) } else { 0.0 };
        LayerContact {
            piece_len: cloth.piece_len.max(1),
            normal: vec![[0.0; 3]; tris.len()],
            tris,
            across,
            ring_start,
            ring,
            open,
            facing,
            around: cloth.rows,
            down: cloth.columns,
            reach,
            below: vec![Nearest::NONE; n],
            above: vec![Nearest::NONE; n],
            last: std::array::from_fn(|_| vec![0.0; n]),
            last_signed: vec![[Real::NAN; 2]; n],
            through: vec![[false; 2]; n],
        }
    }

    /// Radius within which a particle's side of its correspondent's patch is trusted, m.
    pub fn reach(&self) -> Real {
        self.reach
    }

    /// True for a garment of layers.
    pub fn active(&self) -> bool {
        !self.tris.is_empty()
    }

    /// Move every particle that is closer than the thickness to a neighbouring layer's surface,
    /// or on its wrong side, back out (and that layer's triangle the other way); candidates from
    /// the correspondent's patch and `pairs`' list.
    pub fn enforce(
        &mut self,
        law: &LayerLaw,
        pairs: &SelfContact,
        x: [&mut [Real]; 3],
        v: [&mut [Real]; 3],
        inv_mass: &[Real],
    ) -> LayerCount {
        let mut count = LayerCount::default();
        if !self.active() {
            return count;
        }
        let [x0, x1, x2] = x;
        let [v0, v1, v2] = v;
        let (mut x, mut v) = ([x0, x1, x2], [v0, v1, v2]);
        self.face_normals([&*x[0], &*x[1], &*x[2]]);
        self.nearest(pairs, [&*x[0], &*x[1], &*x[2]]);
        for p in 0..self.below.len() {
            for (side, near) in [
                (Side::Outside, self.below[p]),
                (Side::Inside, self.above[p]),
            ] {
                if near.vertex == NONE {
                    continue;
                }
                let q = [x[0][p], x[1][p], x[2][p]];
                let xs = [&*x[0], &*x[1], &*x[2]];
                let Some(c) = self.closest_descending(q, near.vertex as usize, xs) else {
                    continue;
                };
                count.tested += 1;
                let (s, n) = match side {
                    Side::Outside => (c.signed, c.normal),
                    Side::Inside => (-c.signed, scale(c.normal, -1.0)),
                };
                let deficit = law.thickness - s;
                let through = self.went_through(law, p, side as usize, near, s, xs);
                // Shallow, the side is trusted. Deeper, the nearest surface may be the wrong
                // sheet of a tangle (the sign flips where a particle far from a folded layer
                // crosses its medial axis): undone only after the particle was seen going
                // through, and within its correspondent's patch; else left to the penalty.
                let trusted = s >= -law.max_step || (through && near.patch && s >= -self.reach);
                if deficit <= 0.0 || !trusted {
                    continue;
                }
                let step = deficit.min(law.max_move);
                if separate(law, p, &c, n, step, &mut x, &mut v, inv_mass) {
                    count.corrected += 1;
                    count.crossed += (s < 0.0) as u64;
                    count.deep += (s < -law.max_step) as u64;
                }
            }
        }
        for (last, x) in self.last.iter_mut().zip(&x) {
            last.copy_from_slice(x);
        }
        count
    }

    /// Whether particle `p` is through the layer on `side` (0 inside it, 1 outside): on the
    /// wrong side now (`s < 0`) after the right side at the last pass, by a change of distance
    /// its own motion and its nearest vertex's can account for (a path through the surface),
    /// or still through since. Updates the history.
    fn went_through(
        &mut self,
        law: &LayerLaw,
        p: usize,
        side: usize,
        near: Nearest,
        s: Real,
        x: [&[Real]; 3],
    ) -> bool {
        let j = near.vertex as usize;
        // Motion relative to the surface: a jump of the whole garment moves nothing through.
        let rel: [Real; 3] =
            std::array::from_fn(|k| (x[k][p] - self.last[k][p]) - (x[k][j] - self.last[k][j]));
        let was = self.last_signed[p][side];
        let passed = was >= 0.0 && was - s <= norm(rel) + law.thickness;
        let through = s < 0.0 && (passed || self.through[p][side]);
        self.through[p][side] = through;
        self.last_signed[p][side] = s;
        through
    }

    fn face_normals(&mut self, x: [&[Real]; 3]) {
        let m = self.piece_len;
        for (t, n) in self.tris.iter().zip(self.normal.iter_mut()) {
            let p = |k: usize| {
                let i = t[k] as usize;
                [x[0][i], x[1][i], x[2][i]]
            };
            let c = cross(sub(p(1), p(0)), sub(p(2), p(0)));
            let f = self.facing[t[0] as usize / m] / norm(c).max(1e-20);
            *n = scale(c, f);
        }
    }

    /// Each particle's nearest candidate vertex in the layer inside and outside it: its
    /// correspondent's patch first, then the pair list's vertices that are strictly nearer.
    fn nearest(&mut self, pairs: &SelfContact, x: [&[Real]; 3]) {
        self.below.iter_mut().for_each(|b| *b = Nearest::NONE);
        self.above.iter_mut().for_each(|b| *b = Nearest::NONE);
        let m = self.piece_len;
        let layers = self.below.len() / m;
        let d2 = |i: usize, j: usize| {
            (x[0][i] - x[0][j]).powi(2) + (x[1][i] - x[1][j]).powi(2) + (x[2][i] - x[2][j]).powi(2)
        };
        for p in 0..self.below.len() {
            let k = p / m;
            if k > 0 {
                self.below[p] = self.nearest_in_patch(p, p - m, &d2);
            }
            if k + 1 < layers {
                self.above[p] = self.nearest_in_patch(p, p + m, &d2);
            }
        }
        let (pi, pj) = pairs.pairs();
        for (&i, &j) in pi.iter().zip(pj) {
            let (i, j) = (i as usize, j as usize);
            let (li, lj) = (i / m, j / m);
            let (inner, outer) = if lj == li + 1 {
                (i, j)
            } else if li == lj + 1 {
                (j, i)
            } else {
                continue;
            };
            let d = d2(i, j);
            // Strictly nearer only: ties keep the patch's, then the first in list order
            // (deterministic).
            if d < self.below[outer].d2 {
                self.below[outer] = Nearest {
                    vertex: inner as u32,
                    d2: d,
                    patch: false,
                };
            }
            if d < self.above[inner].d2 {
                self.above[inner] = Nearest {
                    vertex: outer as u32,
                    d2: d,
                    patch: false,
                };
            }
        }
    }

    /// The vertex of the patch around `corr` (in its layer's grid) nearest to particle `p`.
    fn nearest_in_patch(
        &self,
        p: usize,
        corr: usize,
        d2: &impl Fn(usize, usize) -> Real,
    ) -> Nearest {
        let (m, around, down) = (self.piece_len, self.around, self.down);
        let base = corr - corr % m;
        let (a, d) = ((corr % m) / down, corr % down);
        let mut best = Nearest::NONE;
        let r = PATCH as isize;
        for da in -r..=r {
            let aa = (a as isize + da).rem_euclid(around as isize) as usize;
            let rows = d.saturating_sub(PATCH)..(d + PATCH + 1).min(down);
            for dd in rows {
                let j = base + aa * down + dd;
                let e = d2(p, j);
                if e < best.d2 {
                    best = Nearest {
                        vertex: j as u32,
                        d2: e,
                        patch: true,
                    };
                }
            }
        }
        best
    }

    /// [`Self::closest`] on the ring of `j`, then on the ring of the closest triangle's corner
    /// nearest to `q` while that is another vertex (a few hops): the nearest vertex need not
    /// be a corner of the closest triangle on a sheared or folded mesh.
    fn closest_descending(&self, q: [Real; 3], j: usize, x: [&[Real]; 3]) -> Option<Closest> {
        let mut j = j;
        let mut best = self.closest(q, j, x)?;
        for _ in 0..HOPS {
            let k = (0..3)
                .max_by(|&a, &b| best.bary[a].total_cmp(&best.bary[b]))
                .unwrap_or(0);
            let corner = best.tri[k];
            if corner == j {
                break;
            }
            j = corner;
            match self.closest(q, j, x) {
                Some(c) if c.signed.abs() < best.signed.abs() => best = c,
                _ => break,
            }
        }
        Some(best)
    }

    fn ring(&self, v: usize) -> &[u32] {
        &self.ring[self.ring_start[v] as usize..self.ring_start[v + 1] as usize]
    }

    /// The closest point to `q` on the triangles around vertex `j`, and the signed distance;
    /// None where it is on the open edge (no side there) or nothing is finite.
    fn closest(&self, q: [Real; 3], j: usize, x: [&[Real]; 3]) -> Option<Closest> {
        let pos = |i: u32| Point::new(x[0][i as usize], x[1][i as usize], x[2][i as usize]);
        let qp = Point::new(q[0], q[1], q[2]);
        let mut best: Option<(Real, usize, TrianglePointLocation, [Real; 3])> = None;
        for &t in self.ring(j) {
            let [a, b, c] = self.tris[t as usize];
            let tri = Triangle::new(pos(a), pos(b), pos(c));
            let (proj, loc) = tri.project_local_point_and_get_location(&qp, false);
            let d2 = (qp - proj.point).norm_squared();
            if best.as_ref().is_none_or(|b| d2 < b.0) {
                best = Some((d2, t as usize, loc, proj.point.coords.into()));
            }
        }
        let (d2, t, loc, point) = best?;
        let pseudo = self.pseudonormal(t, &loc, x)?;
        let d = sub(q, point);
        let sign = if dot(d, pseudo) < 0.0 { -1.0 } else { 1.0 };
        let dist = d2.sqrt();
        // The distance's gradient; on the surface itself, the pseudonormal.
        let normal = if dist > 1e-7 {
            scale(d, sign / dist)
        } else {
            scale(pseudo, 1.0 / norm(pseudo).max(1e-20))
        };
        let tri = self.tris[t].map(|i| i as usize);
        let bary = loc.barycentric_coordinates().unwrap_or([1.0 / 3.0; 3]);
        (dist.is_finite() && normal.iter().all(|c| c.is_finite())).then_some(Closest {
            tri,
            bary,
            normal,
            signed: sign * dist,
        })
    }

    /// Angle-weighted pseudonormal of the feature `loc` of triangle `t` (not normalised);
    /// None on the open edge.
    fn pseudonormal(
        &self,
        t: usize,
        loc: &TrianglePointLocation,
        x: [&[Real]; 3],
    ) -> Option<[Real; 3]> {
        match *loc {
            TrianglePointLocation::OnEdge(e, _) => {
                let u = self.across[t][e as usize];
                (u != NONE).then(|| add(self.normal[t], self.normal[u as usize]))
            }
            TrianglePointLocation::OnVertex(k) => {
                let v = self.tris[t][k as usize] as usize;
                if self.open[v] {
                    return None;
                }
                let pos = |i: u32| [x[0][i as usize], x[1][i as usize], x[2][i as usize]];
                let mut n = [0.0; 3];
                for &f in self.ring(v) {
                    let tri = self.tris[f as usize];
                    let k = tri.iter().position(|&w| w as usize == v).unwrap_or(0);
                    let (a, b, c) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
                    let (ab, ac) = (sub(pos(b), pos(a)), sub(pos(c), pos(a)));
                    let cos = dot(ab, ac) / (norm(ab) * norm(ac)).max(1e-20);
                    n = add(
                        n,
                        scale(self.normal[f as usize], cos.clamp(-1.0, 1.0).acos()),
                    );
                }
                Some(n)
            }
            _ => Some(self.normal[t]),
        }
    }
}

/// Move particle `p` by `deficit` along `n` away from the closest point `c` (split with the
/// triangle's vertices by inverse mass), stop the approach and cut the slip; false when
/// nothing can move.
#[allow(clippy::too_many_arguments)]
fn separate(
    law: &LayerLaw,
    p: usize,
    c: &Closest,
    n: [Real; 3],
    deficit: Real,
    x: &mut [&mut [Real]; 3],
    v: &mut [&mut [Real]; 3],
    inv_mass: &[Real],
) -> bool {
    let (t, b) = (c.tri, c.bary);
    let wp = inv_mass[p];
    let w = t.map(|i| inv_mass[i]);
    let denom = wp + b[0] * b[0] * w[0] + b[1] * b[1] * w[1] + b[2] * b[2] * w[2];
    if denom <= 0.0 {
        return false;
    }
    // A vertex of small barycentric weight whose partners are pinned would move by
    // deficit / weight: scale so that no particle moves more than the deficit (the constraint is
    // then met over several passes; momentum is kept either way).
    let gain = wp.max(w[0] * b[0]).max(w[1] * b[1]).max(w[2] * b[2]) / denom;
    let damp = if gain > 1.0 { 1.0 / gain } else { 1.0 };
    let lambda = damp * deficit / denom;
    for k in 0..3 {
        x[k][p] += wp * lambda * n[k];
        for (i, (&vi, &bi)) in t.iter().zip(&b).enumerate() {
            x[k][vi] -= w[i] * bi * lambda * n[k];
        }
    }
    // Relative velocity of the particle against the closest point.
    let vrel: [Real; 3] = std::array::from_fn(|k| {
        v[k][p] - (b[0] * v[k][t[0]] + b[1] * v[k][t[1]] + b[2] * v[k][t[2]])
    });
    let vn = dot(vrel, n);
    let approach = (-vn).max(0.0);
    let vt = sub(vrel, scale(n, vn));
    let slip = norm(vt);
    // Normal change of relative velocity: the approach stopped plus the correction over the
    // pass interval.
    let normal_dv = approach + deficit / law.interval.max(1e-6);
    let cut = if slip > 0.0 {
        (law.friction * normal_dv / slip).min(1.0)
    } else {
        0.0
    };
    // Impulse per unit of the effective inverse mass: relative change approach·n − cut·vt.
    let j: [Real; 3] = std::array::from_fn(|k| damp * (approach * n[k] - cut * vt[k]) / denom);
    for k in 0..3 {
        v[k][p] += wp * j[k];
        for (i, (&vi, &bi)) in t.iter().zip(&b).enumerate() {
            v[k][vi] -= w[i] * bi * j[k];
        }
    }
    true
}

/// Smallest rest distance from a particle to the outer ring of its [`PATCH`] (the vertices
/// [`PATCH`] grid steps away, around or down): a point nearer its correspondent than this is
/// within the patch on the rest shape.
fn patch_reach(cloth: &Cloth) -> Real {
    let (around, down, m) = (cloth.rows, cloth.columns, cloth.piece_len.max(1));
    let r = PATCH as isize;
    let mut reach = Real::MAX;
    for p in 0..m {
        let (a, d) = ((p / down) as isize, (p % down) as isize);
        for (da, dd) in (-r..=r).flat_map(|i| (-r..=r).map(move |j| (i, j))) {
            let dd2 = d + dd;
            if da.abs().max(dd.abs()) != r || dd2 < 0 || dd2 >= down as isize {
                continue;
            }
            let j = (a + da).rem_euclid(around as isize) as usize * down + dd2 as usize;
            reach = reach.min(norm(sub(cloth.rest[p], cloth.rest[j])));
        }
    }
    if reach == Real::MAX {
        0.0
    } else {
        reach
    }
}

/// parry's edge `e` of a triangle: its two corners.
fn edge(e: usize) -> (usize, usize) {
    match e {
        0 => (0, 1),
        1 => (1, 2),
        _ => (0, 2),
    }
}

/// Each vertex's triangles, as a compressed list (start offsets, triangle indices).
fn vertex_rings(n: usize, tris: &[[u32; 3]]) -> (Vec<u32>, Vec<u32>) {
    let mut start = vec![0u32; n + 1];
    for t in tris {
        for &v in t {
            start[v as usize + 1] += 1;
        }
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut ring = vec![0u32; 3 * tris.len()];
    for (f, t) in tris.iter().enumerate() {
        for &v in t {
            ring[fill[v as usize] as usize] = f as u32;
            fill[v as usize] += 1;
        }
    }
    (start, ring)
}

/// The triangle across each edge (parry's numbering), NONE where the edge has one face.
fn edge_neighbours(tris: &[[u32; 3]]) -> Vec<[u32; 3]> {
    let mut faces: std::collections::HashMap<(u32, u32), Vec<u32>> = Default::default();
    let key = |t: &[u32; 3], e: usize| {
        let (i, j) = edge(e);
        (t[i].min(t[j]), t[i].max(t[j]))
    };
    for (f, t) in tris.iter().enumerate() {
        for e in 0..3 {
            faces.entry(key(t, e)).or_default().push(f as u32);
        }
    }
    tris.iter()
        .enumerate()
        .map(|(f, t)| {
            std::array::from_fn(|e| {
                let on = &faces[&key(t, e)];
                // An edge of two faces has a neighbour; one of three or more (never in a
                // garment's grid) counts as open.
                match on.as_slice() {
                    [a, b] => {
                        if *a == f as u32 {
                            *b
                        } else {
                            *a
                        }
                    }
                    _ => NONE,
                }
            })
        })
        .collect()
}

/// +1 if piece `k`'s triangles face away from the anchor's vertical axis on the rest shape,
/// −1 if toward it.
pub(super) fn piece_facing(cloth: &Cloth, k: usize) -> Real {
    let m = cloth.piece_len.max(1);
    let outward: Real = cloth
        .triangles
        .iter()
        .filter(|t| t[0] as usize / m == k)
        .map(|t| {
            let r = |i: usize| cloth.rest[t[i] as usize];
            let n = cross(sub(r(1), r(0)), sub(r(2), r(0)));
            let c = add(add(r(0), r(1)), r(2));
            n[0] * c[0] + n[1] * c[1]
        })
        .sum();
    if outward < 0.0 {
        -1.0
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::garment::{GarmentSpec, PauSpec};
    use crate::sim::self_contact::{layer_signed_distances, layers_on_cylinders, SelfContactLaw};

    /// The default two-layer pāʻū's cloth at `columns × rows`.
    fn pau(columns: usize, rows: usize) -> Cloth {
        Cloth::build(&GarmentSpec::Pau(PauSpec {
            columns,
            rows,
            ..Default::default()
        }))
        .unwrap()
    }

    /// One pass of `lc` over `x`, `v`, with the pair list of `x`.
    fn pass(
        lc: &mut LayerContact,
        law: &LayerLaw,
        cloth: &Cloth,
        x: &mut [Vec<Real>; 3],
        v: &mut [Vec<Real>; 3],
        inv_mass: &[Real],
    ) -> LayerCount {
        let sc = listed(cloth, x);
        let [x0, x1, x2] = x;
        let [v0, v1, v2] = v;
        lc.enforce(law, &sc, [x0, x1, x2], [v0, v1, v2], inv_mass)
    }

    /// Every particle of the two layers on its side, at least (almost) the thickness out.
    fn assert_in_order(cloth: &Cloth, x: &[Vec<Real>; 3], law: &LayerLaw) {
        let xs = [&x[0][..], &x[1][..], &x[2][..]];
        let sep = crate::sim::self_contact::layer_separation(cloth, xs, 0, 1);
        assert_eq!(sep.inside, 0, "{sep:?}");
        assert!(sep.min_signed > 0.99 * law.thickness, "{sep:?}");
    }

    fn listed(cloth: &Cloth, x: &[Vec<Real>; 3]) -> SelfContact {
        let n = cloth.len();
        let mut sc = SelfContact::new(cloth);
        let law = SelfContactLaw {
            distance: 0.03,
            stiffness: 500.0,
            damping: 0.0,
        };
        let v = vec![0.0; n];
        let mut f: [Vec<Real>; 3] = std::array::from_fn(|_| vec![0.0; n]);
        let [fx, fy, fz] = &mut f;
        sc.accumulate(
            &law,
            [&x[0], &x[1], &x[2]],
            [&v, &v, &v],
            &vec![1e-3; n],
            [fx, fy, fz],
        );
        sc
    }

    #[test]
    fn the_local_signed_distance_matches_the_whole_surface() {
        let (columns, rows) = (48, 12);
        let cloth = pau(columns, rows);
        for radii in [[0.2, 0.225], [0.2, 0.18]] {
            let x = layers_on_cylinders(&cloth, &radii, 0.029);
            let sc = listed(&cloth, &x);
            let mut lc = LayerContact::new(&cloth);
            lc.face_normals([&x[0], &x[1], &x[2]]);
            lc.nearest(&sc, [&x[0], &x[1], &x[2]]);
            let whole = layer_signed_distances(&cloth, [&x[0], &x[1], &x[2]], 0, 1);
            let m = cloth.piece_len;
            let mut compared = 0;
            for (q, w) in whole.iter().enumerate() {
                let p = m + q;
                let (Some(w), j) = (w, lc.below[p].vertex) else {
                    continue;
                };
                assert_ne!(j, NONE, "{p}");
                let c = lc.closest(
                    [x[0][p], x[1][p], x[2][p]],
                    j as usize,
                    [&x[0], &x[1], &x[2]],
                );
                let c = c.unwrap();
                assert!(
                    (c.signed - w).abs() < 1e-4,
                    "{radii:?} {p}: {} vs {w}",
                    c.signed
                );
                compared += 1;
            }
            assert!(compared >= columns * (rows - 2), "{compared}");
        }
    }

    #[test]
    fn crossed_layers_are_put_back_in_order_with_momentum_kept() {
        let (columns, rows) = (48, 12);
        let (cloth, _, inv_mass, law) = in_order(columns, rows);
        let n = cloth.len();
        let mut lc = LayerContact::new(&cloth);
        // In order, 2.5 cm apart: nothing moves.
        let mut x = layers_on_cylinders(&cloth, &[0.2, 0.225], 0.029);
        let before = x.clone();
        let mut v: [Vec<Real>; 3] = std::array::from_fn(|_| vec![0.0; n]);
        let c = pass(&mut lc, &law, &cloth, &mut x, &mut v, &inv_mass);
        assert_eq!(c.corrected, 0, "{c:?}");
        assert!(c.tested as usize >= 2 * columns * (rows - 2), "{c:?}");
        assert_eq!(x, before);
        // Swapped (the outer layer 1 cm inside the inner one) and moving further the wrong way:
        // a few passes put every particle back on its side, at least the thickness out.
        let mut x = layers_on_cylinders(&cloth, &[0.2, 0.19], 0.029);
        let before = x.clone();
        for p in 0..n {
            let r = (x[0][p].powi(2) + x[1][p].powi(2)).sqrt();
            let toward = if p < cloth.piece_len { 1.0 } else { -1.0 };
            v[0][p] = toward * x[0][p] / r;
            v[1][p] = toward * x[1][p] / r;
            v[2][p] = if p % 2 == 0 { 0.5 } else { -0.5 };
        }
        let momentum = |v: &[Vec<Real>; 3], k: usize| -> Real {
            (0..n).filter(|&p| inv_mass[p] > 0.0).map(|p| v[k][p]).sum()
        };
        let p0: [Real; 3] = std::array::from_fn(|k| momentum(&v, k));
        let mut crossed = 0;
        for _ in 0..4 {
            crossed += pass(&mut lc, &law, &cloth, &mut x, &mut v, &inv_mass).crossed;
        }
        // Each crossed pair is found from one side or both.
        assert!(crossed as usize >= columns * (rows - 2), "{crossed}");
        assert_in_order(&cloth, &x, &law);
        // Equal masses: the moves and the impulses sum to nothing.
        for k in 0..3 {
            let dx: Real = (0..n).map(|p| x[k][p] - before[k][p]).sum();
            assert!(dx.abs() < 1e-3, "{k}: {dx}");
            assert!((momentum(&v, k) - p0[k]).abs() < 1e-2, "{k}");
        }
        // The wrong-way approach is stopped (it was 2 m/s): outer minus inner radial speed.
        let radial = |k: usize| -> Real {
            let m = cloth.piece_len;
            (k * m..(k + 1) * m)
                .filter(|&p| inv_mass[p] > 0.0)
                .map(|p| (x[0][p] * v[0][p] + x[1][p] * v[1][p]) / (x[0][p].hypot(x[1][p])))
                .sum::<Real>()
                / m as Real
        };
        assert!(radial(1) - radial(0) > -0.05, "{} {}", radial(0), radial(1));
    }

    /// Two layers in order on cylinders 2.5 cm apart, every particle free and of one mass (so
    /// momentum is kept exactly: a pinned waist would take up some of it), and the pass's law.
    fn in_order(columns: usize, rows: usize) -> (Cloth, [Vec<Real>; 3], Vec<Real>, LayerLaw) {
        let cloth = pau(columns, rows);
        let x = layers_on_cylinders(&cloth, &[0.2, 0.225], 0.029);
        let inv_mass = vec![1e3; cloth.len()];
        let law = LayerLaw {
            thickness: 0.005,
            friction: 0.3,
            interval: 1.0 / 240.0,
            max_step: 0.015,
            max_move: 0.03,
        };
        (cloth, x, inv_mass, law)
    }

    #[test]
    fn a_particle_pushed_deep_through_a_cell_is_brought_back() {
        let (cloth, mut x, inv_mass, law) = in_order(48, 12);
        let m = cloth.piece_len;
        let mut lc = LayerContact::new(&cloth);
        // An outer particle 3 cm inside the inner layer: deeper than `max_step`, within the
        // correspondent patch's reach; no pair listed, so only the patch finds it.
        let p = m + 5 * cloth.columns + 6;
        let r = x[0][p].hypot(x[1][p]);
        for c in x.iter_mut().take(2) {
            c[p] *= (0.2 - 0.03) / r;
        }
        assert!(lc.reach() > 0.03 + law.thickness, "{}", lc.reach());
        let xs = |x: &[Vec<Real>; 3]| {
            crate::sim::self_contact::layer_separation(&cloth, [&x[0], &x[1], &x[2]], 0, 1)
        };
        assert!(xs(&x).inside >= 1);
        let start = x.clone();
        let empty = SelfContact::new(&cloth);
        let mut v: [Vec<Real>; 3] = std::array::from_fn(|_| vec![0.0; cloth.len()]);
        // The pass saw it on its side before.
        let mut seen = layers_on_cylinders(&cloth, &[0.2, 0.225], 0.029);
        let [s0, s1, s2] = &mut seen;
        let [v0, v1, v2] = &mut v;
        lc.enforce(&law, &empty, [s0, s1, s2], [v0, v1, v2], &inv_mass);
        let mut undone = 0;
        for _ in 0..3 {
            let [x0, x1, x2] = &mut x;
            let [v0, v1, v2] = &mut v;
            let c = lc.enforce(&law, &empty, [x0, x1, x2], [v0, v1, v2], &inv_mass);
            undone += c.deep;
        }
        assert!(undone >= 1, "{undone}");
        let sep = xs(&x);
        assert_eq!(sep.inside, 0, "{sep:?}");
        // No particle moved further than the deepest deficit (3 cm + the thickness).
        let moved = (0..cloth.len())
            .map(|i| norm(std::array::from_fn(|k| x[k][i] - start[k][i])))
            .fold(0.0, Real::max);
        assert!(moved < 0.035 + 1e-4, "{moved}");
    }

    #[test]
    fn layers_swapped_deeper_than_the_window_are_put_back_in_order() {
        let (cloth, _, inv_mass, law) = in_order(48, 12);
        let n = cloth.len();
        let mut lc = LayerContact::new(&cloth);
        let mut v: [Vec<Real>; 3] = std::array::from_fn(|_| vec![0.0; n]);
        // In order, then the outer layer 3 cm inside the inner one: every particle deeper
        // than `max_step`, seen going through.
        let mut x = layers_on_cylinders(&cloth, &[0.2, 0.225], 0.029);
        pass(&mut lc, &law, &cloth, &mut x, &mut v, &inv_mass);
        let mut x = layers_on_cylinders(&cloth, &[0.2, 0.17], 0.029);
        let before = x.clone();
        for _ in 0..6 {
            pass(&mut lc, &law, &cloth, &mut x, &mut v, &inv_mass);
        }
        assert_in_order(&cloth, &x, &law);
        // Equal masses: the moves sum to nothing, the impulses too.
        for k in 0..3 {
            let dx: Real = (0..n).map(|p| x[k][p] - before[k][p]).sum();
            let dv: Real = v[k].iter().sum();
            assert!(dx.abs() < 1e-3 && dv.abs() < 1e-2, "{k}: {dx} {dv}");
        }
    }

    #[test]
    fn the_patch_reach_is_the_rest_distance_to_its_outer_ring() {
        let cloth = pau(48, 12);
        let lc = LayerContact::new(&cloth);
        // Two grid steps down the rest shape is the shortest way out of the patch here, or
        // two steps around at the gathered waist: either way between 1 and 2 × 2 cells.
        let down = norm(sub(cloth.rest[1], cloth.rest[0]));
        assert!(
            lc.reach() > 0.0 && lc.reach() <= 2.0 * down + 1e-6,
            "{} {down}",
            lc.reach()
        );
        let skirt = Cloth::build(&crate::sim::garment::GarmentSpec::Skirt(Default::default()));
        assert_eq!(LayerContact::new(&skirt.unwrap()).reach(), 0.0);
    }

    #[test]
    fn a_deep_crossing_not_seen_going_through_is_left_alone() {
        // Found crossed 3 cm deep on the first pass (as where the side's sign flips at a
        // distance from a folded layer): the side is not trusted, nothing moves.
        let (cloth, _, inv_mass, law) = in_order(48, 12);
        let mut lc = LayerContact::new(&cloth);
        let mut x = layers_on_cylinders(&cloth, &[0.2, 0.17], 0.029);
        let before = x.clone();
        let mut v: [Vec<Real>; 3] = std::array::from_fn(|_| vec![0.0; cloth.len()]);
        let c = pass(&mut lc, &law, &cloth, &mut x, &mut v, &inv_mass);
        assert!(c.tested > 0 && c.corrected == 0, "{c:?}");
        assert_eq!(x, before);
    }
}
