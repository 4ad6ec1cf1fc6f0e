//! Particle–capsule contact: the geometry (signed distance and normal) and the penalty force.
//!
//! The seed paper (eq. 6–7) projects the particle onto the capsule's segment, clamps the
//! parameter to the segment, tests the cylinder part and then the end spheres, and pushes with a
//! force proportional to the depth `r − r′`. Limbs are tapered, so a capsule here has a radius at
//! each end (NvCloth's and Unity's "tapered capsule": two spheres joined by their tangent cone).
//! With equal radii every formula below reduces to the paper's.
//!
//! Geometry in the plane of the axis: `h` is the axial coordinate from `a`, `q` the radial
//! distance, `sin φ = (r_a − r_b)/L`. The tangent cone's side is reached when
//! `0 ≤ h cos φ − q sin φ ≤ L cos φ`; there the signed distance is `q cos φ + h sin φ − r_a` and
//! the normal `cos φ · u + sin φ · e` (u radial, e along the axis). Before it, the sphere at
//! `a`; after it, the sphere at `b`. A particle exactly on the axis gets the capsule's fixed
//! perpendicular as its normal, so it is pushed out in a defined direction, deep or not.
//!
//! Force law: normal `k·pen − c·min(v_n, 0)` (the dashpot only resists approach, so contact
//! never pulls), clamped at zero; Coulomb friction `μ·F_n` opposite the sliding velocity, capped
//! at the force that would stop the sliding within the substep (`m|v_t|/dt`), so it never
//! reverses it. One kernel ([`CapsuleConsts`]) evaluates geometry and law on vectors without
//! branches, for the simulation's sweep and for [`accumulate_capsule_contacts`];
//! [`point_capsule`] is the scalar geometry (projection, implicit solvers, tests).

use crate::sim::simd::{Isa, Mask, Vector};
use crate::sim::springs::StateView;
use crate::sim::Real;

/// `[e(0), e(1), e(2)]` written out: `array::map` is not always inlined into the
/// `target_feature` kernels, and an intrinsic left outside them becomes a call.
macro_rules! xyz {
    ($k:ident => $e:expr) => {
        [
            {
                let $k = 0usize;
                $e
            },
            {
                let $k = 1usize;
                $e
            },
            {
                let $k = 2usize;
                $e
            },
        ]
    };
}

/// A tapered capsule: segment `a`–`b`, radius `ra` at `a` and `rb` at `b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    /// First end, m.
    pub a: [Real; 3],
    /// Second end, m.
    pub b: [Real; 3],
    /// Radius at `a`, m.
    pub ra: Real,
    /// Radius at `b`, m.
    pub rb: Real,
}

/// Derived constants of a capsule, computed once per substep (not per particle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CapsuleFrame {
    /// First end.
    pub a: [Real; 3],
    /// Second end.
    pub b: [Real; 3],
    /// Unit axis a→b (any unit vector for a zero-length bone).
    pub e: [Real; 3],
    /// A unit vector perpendicular to the axis: the push-out direction on the axis.
    pub perp: [Real; 3],
    /// Axis length.
    pub len: Real,
    /// Radius at a.
    pub ra: Real,
    /// Radius at b.
    pub rb: Real,
    /// sin φ of the tangent cone.
    pub sin_phi: Real,
    /// cos φ of the tangent cone.
    pub cos_phi: Real,
}

/// Signed distance from a point to a capsule surface (negative inside) and the outward normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointContact {
    /// Signed distance, m.
    pub distance: Real,
    /// Outward unit normal at the closest surface point.
    pub normal: [Real; 3],
    /// Clamped axial parameter in [0, 1] of the closest axis point (for the surface velocity).
    pub s: Real,
}

fn sub(a: [Real; 3], b: [Real; 3]) -> [Real; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [Real; 3], b: [Real; 3]) -> Real {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: [Real; 3]) -> Real {
    dot(a, a).sqrt()
}

impl Capsule {
    /// A plain capsule (equal radii), as in the paper.
    pub fn uniform(a: [Real; 3], b: [Real; 3], r: Real) -> Self {
        Capsule { a, b, ra: r, rb: r }
    }

    /// Axis-aligned bounding box, inflated by `margin`.
    pub fn aabb(&self, margin: Real) -> ([Real; 3], [Real; 3]) {
        let r = self.ra.max(self.rb) + margin;
        let mut lo = [0.0; 3];
        let mut hi = [0.0; 3];
        for k in 0..3 {
            lo[k] = self.a[k].min(self.b[k]) - r;
            hi[k] = self.a[k].max(self.b[k]) + r;
        }
        (lo, hi)
    }

    /// Per-substep constants. A capsule whose one end sphere contains the other (including a
    /// zero-length bone) degenerates to its larger sphere.
    pub fn frame(&self) -> CapsuleFrame {
        let ab = sub(self.b, self.a);
        let len = norm(ab);
        let (e, len) = if len > 1e-7 {
            ([ab[0] / len, ab[1] / len, ab[2] / len], len)
        } else {
            ([0.0, 0.0, 1.0], 0.0)
        };
        // Perpendicular: cross with the world axis least aligned with e.
        let w = if e[0].abs() <= e[1].abs() && e[0].abs() <= e[2].abs() {
            [1.0, 0.0, 0.0]
        } else if e[1].abs() <= e[2].abs() {
            [0.0, 1.0, 0.0]
        } else {
            [0.0, 0.0, 1.0]
        };
        let c = [
            e[1] * w[2] - e[2] * w[1],
            e[2] * w[0] - e[0] * w[2],
            e[0] * w[1] - e[1] * w[0],
        ];
        let cn = norm(c);
        let perp = [c[0] / cn, c[1] / cn, c[2] / cn];
        let dr = self.ra - self.rb;
        if len <= dr.abs() {
            // One sphere swallows the other: a sphere at the larger end.
            let (centre, r) = if self.ra >= self.rb {
                (self.a, self.ra)
            } else {
                (self.b, self.rb)
            };
            return CapsuleFrame {
                a: centre,
                b: centre,
                e,
                perp,
                len: 0.0,
                ra: r,
                rb: r,
                sin_phi: 0.0,
                cos_phi: 1.0,
            };
        }
        let sin_phi = dr / len;
        CapsuleFrame {
            a: self.a,
            b: self.b,
            e,
            perp,
            len,
            ra: self.ra,
            rb: self.rb,
            sin_phi,
            cos_phi: (1.0 - sin_phi * sin_phi).sqrt(),
        }
    }

    /// Signed distance and normal of a point, the scalar reference of the kernel.
    pub fn contact_point(&self, p: [Real; 3]) -> PointContact {
        let f = self.frame();
        point_capsule(&f, p)
    }
}

/// Signed distance of a point to a capsule (scalar form, same arithmetic as the kernel).
pub fn point_capsule(f: &CapsuleFrame, p: [Real; 3]) -> PointContact {
    let pa = sub(p, f.a);
    let h = dot(pa, f.e);
    let r = [pa[0] - h * f.e[0], pa[1] - h * f.e[1], pa[2] - h * f.e[2]];
    let q = norm(r);
    let u = if q > AXIS_EPS {
        [r[0] / q, r[1] / q, r[2] / q]
    } else {
        f.perp
    };
    let t = h * f.cos_phi - q * f.sin_phi;
    if t < 0.0 || f.len == 0.0 {
        let d = norm(pa);
        let n = if d > AXIS_EPS {
            [pa[0] / d, pa[1] / d, pa[2] / d]
        } else {
            u
        };
        return PointContact {
            distance: d - f.ra,
            normal: n,
            s: 0.0,
        };
    }
    if t > f.len * f.cos_phi {
        let pb = sub(p, f.b);
        let d = norm(pb);
        let n = if d > AXIS_EPS {
            [pb[0] / d, pb[1] / d, pb[2] / d]
        } else {
            u
        };
        return PointContact {
            distance: d - f.rb,
            normal: n,
            s: 1.0,
        };
    }
    let n = [
        f.cos_phi * u[0] + f.sin_phi * f.e[0],
        f.cos_phi * u[1] + f.sin_phi * f.e[1],
        f.cos_phi * u[2] + f.sin_phi * f.e[2],
    ];
    PointContact {
        distance: q * f.cos_phi + h * f.sin_phi - f.ra,
        normal: n,
        s: (h / f.len).clamp(0.0, 1.0),
    }
}

/// Below this radial distance a point counts as on the axis, m.
pub const AXIS_EPS: Real = 1e-7;

/// Contact force law constants for one particle class.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLaw {
    /// Penalty stiffness, N/m.
    pub stiffness: Real,
    /// Particle radius r″ (cloth half-thickness): a particle is a sphere, so it touches at r + r″.
    pub thickness: Real,
    /// Coulomb friction coefficient.
    pub friction: Real,
}

/// Per-particle inputs of the contact kernel for a contiguous range.
pub struct ContactParticles<'a> {
    /// Positions and velocities.
    pub state: StateView<'a>,
    /// Normal dashpot per particle, N·s/m.
    pub damping: &'a [Real],
    /// Mass / substep per particle (0 for pinned), kg/s.
    pub m_over_dt: &'a [Real],
}

/// Add the contact forces of one capsule (moving with end velocities `va`, `vb`) to the
/// particles of a range; record each particle's deepest penetration in `pen_out`.
/// Returns the number of particles in contact. Runs the simulation's vector kernel
/// ([`CapsuleConsts`]) on the widest instruction set the CPU has.
#[allow(clippy::too_many_arguments)]
pub fn accumulate_capsule_contacts(
    f: &CapsuleFrame,
    va: [Real; 3],
    vb: [Real; 3],
    law: &ContactLaw,
    p: &ContactParticles<'_>,
    fx: &mut [Real],
    fy: &mut [Real],
    fz: &mut [Real],
    pen_out: &mut [Real],
) -> usize {
    let n = p.state.x.len();
    let out = (&mut fx[..n], &mut fy[..n], &mut fz[..n], &mut pen_out[..n]);
    contacts(Isa::detect(), f, va, vb, law, p, out)
}

crate::sim::simd::simd_dispatch! {
    fn contacts(
        f: &CapsuleFrame,
        va: [Real; 3],
        vb: [Real; 3],
        law: &ContactLaw,
        p: &ContactParticles<'_>,
        out: Outputs<'_>,
    ) -> usize => contacts_with
}

type Outputs<'a> = (
    &'a mut [Real],
    &'a mut [Real],
    &'a mut [Real],
    &'a mut [Real],
);

/// Padding coordinate of a partial vector's unused lanes: far from any capsule.
const FAR: Real = 1.0e9;

#[inline(always)]
fn contacts_with<V: Vector>(
    f: &CapsuleFrame,
    va: [Real; 3],
    vb: [Real; 3],
    law: &ContactLaw,
    p: &ContactParticles<'_>,
    (fx, fy, fz, pen_out): Outputs<'_>,
) -> usize {
    let n = p.state.x.len();
    let cap = CapsuleConsts::<V>::new(f, va, vb, law);
    let mut touching = 0;
    let mut i = 0;
    while i < n {
        let r = i..(i + V::LANES).min(n);
        let ld = |a: &[Real], pad: Real| V::load_partial(&a[r.clone()], pad);
        let pos = [ld(p.state.x, FAR), ld(p.state.y, FAR), ld(p.state.z, FAR)];
        let near = cap.near(pos);
        if near.any() {
            let vel = [
                ld(p.state.vx, 0.0),
                ld(p.state.vy, 0.0),
                ld(p.state.vz, 0.0),
            ];
            let res = cap.force(pos, vel, ld(p.damping, 0.0), ld(p.m_over_dt, 0.0), near);
            touching += res.touching.count() as usize;
            let (nx, ny, nz, np) = crate::sim::forces::combine::<V>(
                res,
                [ld(fx, 0.0), ld(fy, 0.0), ld(fz, 0.0)],
                ld(pen_out, 0.0),
            );
            nx.store_partial(&mut fx[r.clone()]);
            ny.store_partial(&mut fy[r.clone()]);
            nz.store_partial(&mut fz[r.clone()]);
            np.store_partial(&mut pen_out[r.clone()]);
        }
        i = r.end;
    }
    touching
}

/// A contact result: force where touching, and the depth.
#[derive(Clone, Copy)]
pub(crate) struct ContactResult<V: Vector> {
    /// Force.
    pub f: [V; 3],
    /// Depth (0 where apart).
    pub pen: V,
    /// Lanes touching.
    pub touching: V::M,
}

/// A capsule's constants as vectors.
pub(crate) struct CapsuleConsts<V: Vector> {
    a: [V; 3],
    b: [V; 3],
    e: [V; 3],
    perp: [V; 3],
    len: V,
    ra: V,
    rb: V,
    sin_phi: V,
    cos_phi: V,
    tmax: V,
    inv_len: V,
    degenerate: V::M,
    va: [V; 3],
    dvab: [V; 3],
    reach2: V,
    stiffness: V,
    thickness: V,
    friction: V,
}

impl<V: Vector> CapsuleConsts<V> {
    #[inline(always)]
    pub(crate) fn new(f: &CapsuleFrame, va: [Real; 3], vb: [Real; 3], law: &ContactLaw) -> Self {
        let reach = if f.ra > f.rb { f.ra } else { f.rb } + law.thickness;
        CapsuleConsts {
            a: splat3(f.a),
            b: splat3(f.b),
            e: splat3(f.e),
            perp: splat3(f.perp),
            len: V::splat(f.len),
            ra: V::splat(f.ra),
            rb: V::splat(f.rb),
            sin_phi: V::splat(f.sin_phi),
            cos_phi: V::splat(f.cos_phi),
            tmax: V::splat(f.len * f.cos_phi),
            inv_len: V::splat(if f.len > 0.0 { 1.0 / f.len } else { 0.0 }),
            degenerate: <V::M as Mask>::splat(f.len == 0.0),
            va: splat3(va),
            dvab: splat3([vb[0] - va[0], vb[1] - va[1], vb[2] - va[2]]),
            reach2: V::splat(reach * reach),
            stiffness: V::splat(law.stiffness),
            thickness: V::splat(law.thickness),
            friction: V::splat(law.friction),
        }
    }

    /// The lanes within `max(ra, rb) + r″` of the axis segment (the tapered capsule lies
    /// inside the plain one of the larger radius). Only these may touch: a vector with none is
    /// skipped, and the force of the others is masked off, so a particle's result never depends
    /// on which neighbours share its vector (bit-identical for every vector width).
    #[inline(always)]
    pub(crate) fn near(&self, p: [V; 3]) -> V::M {
        let pa = [p[0] - self.a[0], p[1] - self.a[1], p[2] - self.a[2]];
        let h = vdot(pa, self.e).max(V::splat(0.0)).min(self.len);
        let d = [
            pa[0] - h * self.e[0],
            pa[1] - h * self.e[1],
            pa[2] - h * self.e[2],
        ];
        vdot(d, d).lt(self.reach2)
    }

    /// The paper's eq. 6–7 on a tapered capsule, then the penalty law (see `contact`).
    #[inline(always)]
    pub(crate) fn force(
        &self,
        p: [V; 3],
        v: [V; 3],
        damp: V,
        mdt: V,
        near: V::M,
    ) -> ContactResult<V> {
        let zero = V::splat(0.0);
        let eps = V::splat(AXIS_EPS);
        let (cp, sp) = (self.cos_phi, self.sin_phi);
        let pa = [p[0] - self.a[0], p[1] - self.a[1], p[2] - self.a[2]];
        let h = vdot(pa, self.e);
        let r = [
            pa[0] - h * self.e[0],
            pa[1] - h * self.e[1],
            pa[2] - h * self.e[2],
        ];
        let q = vdot(r, r).sqrt();
        let on_axis = q.le(eps);
        let iq = V::splat(1.0) / q.max(eps);
        let u = [
            V::select(on_axis, self.perp[0], r[0] * iq),
            V::select(on_axis, self.perp[1], r[1] * iq),
            V::select(on_axis, self.perp[2], r[2] * iq),
        ];
        let t = h * cp - q * sp;
        // Region: sphere a, cone side or sphere b, chosen by selects (no branches).
        let at_a = t.lt(zero) | self.degenerate;
        let at_b = !at_a & t.gt(self.tmax);
        let cone = !(at_a | at_b);
        let c = [
            V::select(at_b, self.b[0], self.a[0]),
            V::select(at_b, self.b[1], self.a[1]),
            V::select(at_b, self.b[2], self.a[2]),
        ];
        let rad = V::select(at_b, self.rb, self.ra);
        let pc = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
        let dc = vdot(pc, pc).sqrt();
        let small = dc.le(eps);
        let idc = V::splat(1.0) / dc.max(eps);
        let d_cone = q * cp + h * sp - self.ra;
        let nrm = xyz!(k => V::select(
            cone,
            cp * u[k] + sp * self.e[k],
            V::select(small, u[k], pc[k] * idc)
        ));
        let d = V::select(cone, d_cone, dc - rad) - self.thickness;
        let pen = (zero - d).max(zero);
        let s = (h * self.inv_len).max(zero).min(V::splat(1.0));
        let vrel = xyz!(k => v[k] - (self.va[k] + s * self.dvab[k]));
        // Normal: k·pen − c·min(v_n, 0), never pulling; Coulomb friction capped at the force that
        // stops the sliding within the substep.
        let vn = vdot(vrel, nrm);
        let fnm = (self.stiffness * pen - damp * vn.min(zero)).max(zero);
        let vt = xyz!(k => vrel[k] - vn * nrm[k]);
        let vtn = vdot(vt, vt).sqrt();
        let ft = (self.friction * fnm).min(mdt * vtn) / vtn.max(V::splat(1e-12));
        ContactResult {
            f: xyz!(k => fnm * nrm[k] - ft * vt[k]),
            pen: V::select(near, pen, zero),
            touching: pen.gt(zero) & near,
        }
    }
}

#[inline(always)]
fn splat3<V: Vector>(a: [Real; 3]) -> [V; 3] {
    [V::splat(a[0]), V::splat(a[1]), V::splat(a[2])]
}

#[inline(always)]
fn vdot<V: Vector>(a: [V; 3], b: [V; 3]) -> V {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOL: Real = 1e-5;

    fn close(a: [Real; 3], b: [Real; 3]) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() < 1e-4)
    }

    /// Reference for a tapered capsule: the union of the interpolated balls
    /// `B(a + t(b−a), ra + t(rb−ra))`, t ∈ [0, 1], sampled finely (valid outside and at the
    /// surface, where the union's distance is the min over balls).
    fn union_of_balls_distance(c: &Capsule, p: [Real; 3]) -> Real {
        let mut best = Real::INFINITY;
        let n = 20000;
        for i in 0..=n {
            let t = i as Real / n as Real;
            let ctr = [
                c.a[0] + t * (c.b[0] - c.a[0]),
                c.a[1] + t * (c.b[1] - c.a[1]),
                c.a[2] + t * (c.b[2] - c.a[2]),
            ];
            let r = c.ra + t * (c.rb - c.ra);
            best = best.min(norm(sub(p, ctr)) - r);
        }
        best
    }

    #[test]
    fn cylinder_part_matches_the_papers_projection() {
        let c = Capsule::uniform([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.1);
        let k = c.contact_point([0.05, 0.0, 0.4]);
        assert!((k.distance - (-0.05)).abs() < TOL);
        assert!(close(k.normal, [1.0, 0.0, 0.0]));
        assert!((k.s - 0.4).abs() < TOL);
    }

    #[test]
    fn each_end_cap_is_a_sphere() {
        let c = Capsule::uniform([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.1);
        let below = c.contact_point([0.0, 0.03, -0.04]);
        assert!((below.distance - (0.05 - 0.1)).abs() < TOL);
        assert!(close(below.normal, [0.0, 0.6, -0.8]));
        let above = c.contact_point([0.0, 0.0, 1.3]);
        assert!((above.distance - 0.2).abs() < TOL && close(above.normal, [0.0, 0.0, 1.0]));
    }

    #[test]
    fn matches_parry_for_plain_capsules() {
        use parry3d::math::{Isometry, Point};
        use parry3d::query::PointQuery;
        use parry3d::shape::Capsule as PCapsule;
        let c = Capsule::uniform([0.1, -0.2, 0.3], [0.4, 0.5, 0.9], 0.07);
        let pc = PCapsule::new(Point::new(0.1, -0.2, 0.3), Point::new(0.4, 0.5, 0.9), 0.07);
        let mut seed = 12345u32;
        let mut rnd = || {
            seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
            (seed >> 8) as Real / (1u32 << 24) as Real * 1.6 - 0.5
        };
        for _ in 0..500 {
            let p = [rnd(), rnd(), rnd() + 0.3];
            let ours = c.contact_point(p);
            let proj =
                pc.project_point(&Isometry::identity(), &Point::new(p[0], p[1], p[2]), false);
            let dist = (proj.point - Point::new(p[0], p[1], p[2])).norm();
            let signed = if proj.is_inside { -dist } else { dist };
            assert!(
                (ours.distance - signed).abs() < 1e-4,
                "{p:?}: {} vs {signed}",
                ours.distance
            );
        }
    }

    #[test]
    fn tapered_capsule_matches_the_union_of_interpolated_balls() {
        let c = Capsule {
            a: [0.0, 0.0, 0.0],
            b: [0.0, 0.0, 0.5],
            ra: 0.09,
            rb: 0.05,
        };
        for p in [
            [0.2, 0.0, 0.1],
            [0.0, 0.15, 0.45],
            [0.1, 0.1, -0.1],
            [0.0, 0.0, 0.7],
            [0.07, 0.0, 0.25],
            [0.3, -0.2, 0.55],
        ] {
            let ours = c.contact_point(p).distance;
            let reference = union_of_balls_distance(&c, p);
            if reference >= 0.0 {
                assert!(
                    (ours - reference).abs() < 2e-4,
                    "{p:?}: {ours} vs {reference}"
                );
            } else {
                assert!(ours < 0.0, "{p:?} is inside");
            }
        }
    }

    #[test]
    fn tapered_normal_is_the_gradient() {
        let c = Capsule {
            a: [0.0, 0.0, 0.0],
            b: [0.0, 0.0, 0.5],
            ra: 0.09,
            rb: 0.05,
        };
        let p = [0.12, 0.03, 0.2];
        let k = c.contact_point(p);
        let hstep = 1e-3;
        for axis in 0..3 {
            let mut q = p;
            q[axis] += hstep;
            let mut r = p;
            r[axis] -= hstep;
            let g = (c.contact_point(q).distance - c.contact_point(r).distance) / (2.0 * hstep);
            assert!((g - k.normal[axis]).abs() < 2e-3);
        }
    }

    #[test]
    fn a_point_on_the_axis_is_pushed_out_perpendicular() {
        let c = Capsule::uniform([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.1);
        let k = c.contact_point([0.0, 0.0, 0.5]);
        assert!((k.distance + 0.1).abs() < TOL);
        assert!(k.normal[2].abs() < TOL && (norm(k.normal) - 1.0).abs() < TOL);
        // Deep inside but off-axis: the nearest side.
        let k = c.contact_point([-0.01, 0.0, 0.5]);
        assert!(close(k.normal, [-1.0, 0.0, 0.0]) && (k.distance + 0.09).abs() < TOL);
    }

    #[test]
    fn a_sphere_against_a_capsule_uses_r_plus_r2() {
        let f = Capsule::uniform([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], 0.1).frame();
        let law = ContactLaw {
            stiffness: 100.0,
            thickness: 0.02,
            friction: 0.0,
        };
        // Centre 0.11 from the axis: outside r = 0.1 but inside r + r'' = 0.12.
        let (x, y, z) = ([0.5], [0.11], [0.0]);
        let zero = [0.0];
        let parts = ContactParticles {
            state: StateView::at_rest(&x, &y, &z, &zero),
            damping: &zero,
            m_over_dt: &zero,
        };
        let (mut fx, mut fy, mut fz, mut pen) = ([0.0], [0.0], [0.0], [0.0]);
        let n = accumulate_capsule_contacts(
            &f, [0.0; 3], [0.0; 3], &law, &parts, &mut fx, &mut fy, &mut fz, &mut pen,
        );
        assert_eq!(n, 1);
        assert!((pen[0] - 0.01).abs() < 1e-5 && (fy[0] - 1.0).abs() < 1e-3 && fx[0].abs() < 1e-6);
    }

    #[test]
    fn kernel_agrees_with_the_scalar_reference() {
        let c = Capsule {
            a: [0.0, 0.0, 0.0],
            b: [0.3, 0.1, 0.5],
            ra: 0.1,
            rb: 0.06,
        };
        let f = c.frame();
        let law = ContactLaw {
            stiffness: 50.0,
            thickness: 0.0,
            friction: 0.0,
        };
        let pts: Vec<[Real; 3]> = (0..64)
            .map(|i| {
                let t = i as Real * 0.37;
                [
                    0.15 + 0.12 * t.cos(),
                    0.05 + 0.12 * t.sin(),
                    -0.1 + 0.011 * i as Real,
                ]
            })
            .collect();
        let x: Vec<Real> = pts.iter().map(|p| p[0]).collect();
        let y: Vec<Real> = pts.iter().map(|p| p[1]).collect();
        let z: Vec<Real> = pts.iter().map(|p| p[2]).collect();
        let zero = vec![0.0; 64];
        let parts = ContactParticles {
            state: StateView::at_rest(&x, &y, &z, &zero),
            damping: &zero,
            m_over_dt: &zero,
        };
        let (mut fx, mut fy, mut fz, mut pen) =
            (zero.clone(), zero.clone(), zero.clone(), zero.clone());
        accumulate_capsule_contacts(
            &f, [0.0; 3], [0.0; 3], &law, &parts, &mut fx, &mut fy, &mut fz, &mut pen,
        );
        for (i, p) in pts.iter().enumerate() {
            let k = point_capsule(&f, *p);
            let depth = (-k.distance).max(0.0);
            assert!((pen[i] - depth).abs() < 1e-6);
            assert!((fx[i] - 50.0 * depth * k.normal[0]).abs() < 1e-4);
            assert!((fz[i] - 50.0 * depth * k.normal[2]).abs() < 1e-4);
        }
    }

    #[test]
    fn zero_length_bone_is_a_sphere() {
        let c = Capsule {
            a: [0.0, 0.0, 1.0],
            b: [0.0, 0.0, 1.0],
            ra: 0.05,
            rb: 0.04,
        };
        let k = c.contact_point([0.0, 0.2, 1.0]);
        assert!((k.distance - 0.15).abs() < TOL && close(k.normal, [0.0, 1.0, 0.0]));
        let k = c.contact_point([0.0, 0.0, 1.0]);
        assert!((k.distance + 0.05).abs() < TOL && k.normal.iter().all(|v| v.is_finite()));
    }

    /// One particle on a capsule along x (radius 0.1, at rest), `depth` into it from above,
    /// moving at `v`: the kernel's force.
    fn one_contact(depth: Real, v: [Real; 3], damping: Real, m_over_dt: Real) -> [Real; 3] {
        let f = Capsule::uniform([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], 0.1).frame();
        let law = ContactLaw {
            stiffness: 1000.0,
            thickness: 0.0,
            friction: 10.0,
        };
        let (x, y, z) = ([0.5], [0.0], [0.1 - depth]);
        let parts = ContactParticles {
            state: StateView {
                x: &x,
                y: &y,
                z: &z,
                vx: &[v[0]],
                vy: &[v[1]],
                vz: &[v[2]],
            },
            damping: &[damping],
            m_over_dt: &[m_over_dt],
        };
        let (mut fx, mut fy, mut fz, mut pen) = ([0.0], [0.0], [0.0], [0.0]);
        accumulate_capsule_contacts(
            &f, [0.0; 3], [0.0; 3], &law, &parts, &mut fx, &mut fy, &mut fz, &mut pen,
        );
        [fx[0], fy[0], fz[0]]
    }

    #[test]
    fn friction_never_reverses_sliding() {
        // Normal k·pen = 1000 · 0.01 = 10 N; Coulomb μ·F_n = 100 N, but m/dt = 0.001 stops
        // sliding at 0.1 m/s with 1e-4 N: the cap holds.
        let f = one_contact(0.01, [0.1, 0.0, 0.0], 0.0, 0.001);
        assert!(
            (f[0] + 1e-4).abs() < 1e-7 && (f[2] - 10.0).abs() < 1e-3,
            "{f:?}"
        );
        // Slow sliding under a small cap, fast sliding under Coulomb: μ·F_n = 10 · 10 = 100 N.
        let f = one_contact(0.01, [0.1, 0.0, 0.0], 0.0, 1e4);
        assert!((f[0] + 100.0).abs() < 1e-2, "{f:?}");
    }

    #[test]
    fn the_dashpot_resists_approach_and_never_pulls() {
        // Separating at 5 m/s: only k·pen = 1000 · 1e-3 = 1 N.
        let f = one_contact(1e-3, [0.0, 0.0, 5.0], 100.0, 0.0);
        assert!((f[2] - 1.0).abs() < 1e-3, "{f:?}");
        // Approaching at 1 m/s: k·pen + c·1 = 1 + 100 N.
        let f = one_contact(1e-3, [0.0, 0.0, -1.0], 100.0, 0.0);
        assert!((f[2] - 101.0).abs() < 1e-2, "{f:?}");
    }
}
