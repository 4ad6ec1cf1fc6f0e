//! Position-level contact: after each substep, cloth that went deeper into the body than
//! [`depth_allowance`] is moved back out to that depth, and its velocity into the body removed.
//!
//! Why: penalty contact alone settles where the contact force balances whatever pushes the
//! cloth in. On real motion capture that is often a lot: cloth caught between an arm hanging
//! at the side and the thigh, or between the thighs when the legs close, is pushed into one
//! capsule by the other, and the penalty force (500 N/m per particle) balances the pinch
//! about 2 cm inside (measured on CMU 01_01, see `benches/results/mocap.md`). A projection
//! does not depend on a force balance: the particle is put back on the surface of the union
//! of the capsules, whatever pushed it.
//!
//! A particle between two capsules is moved out of the deepest one, then out of whichever it is
//! now inside, a few times over (alternating projections find the gap between two capsules if
//! there is one). If it is still inside (the capsules overlap: no place outside both), the
//! **worn-on capsules win**: the particle is moved out of the trunk and leg capsules (the ones
//! the garment is worn on) and stays inside the arm, the hand pressing the cloth onto the body.
//! That is what cloth between a hand and a hip does (ʻami puts the hands on the hips), and it
//! keeps the skirt outside the body it is worn on.
//!
//! Velocity: the relative velocity into the capsule is removed (an inelastic contact, as
//! Bridson et al. 2002 do for cloth), and Coulomb friction takes up to `μ` times that normal
//! change from the sliding velocity, never reversing it. No velocity is added for the
//! displacement itself, so a projection injects no energy.
//!
//! Candidates: only particles that touched the body earlier in the frame (`penetration > 0`)
//! are tested, and with FB Euler only those deep enough at the substep's force evaluation, or
//! fast enough since, to have got inside the allowance ([`Fresh`]). A particle outside the contact skin (`collision.thickness`) at the force
//! evaluation would have to move more than the skin in one substep, relative to the body, to
//! get inside it: at the automatic substep (~0.13 ms) that is over 35 m/s.

use crate::sim::contact::{point_capsule, CapsuleFrame};
use crate::sim::simd::{Mask, Vector};
use crate::sim::springs::StateViewMut;
use crate::sim::Real;

/// The depth a particle may keep after projection: half the contact skin. The penalty force
/// still acts in that band, so resting contact and friction are as without projection, and
/// the synthetic dancers (0.3 mm deep at most) never reach it.
pub fn depth_allowance(thickness: Real) -> Real {
    0.5 * thickness
}

/// Depth beyond the allowance below which a particle counts as out (float rounding of the
/// projection itself), m.
const RESIDUAL: Real = 1e-5;

/// Alternating projections per particle before the worn-on capsules get the last word.
const ITERATIONS: usize = 4;

/// The body as the projection sees it for one substep.
pub struct ProjectionBody<'a> {
    /// Capsule constants at the end of the substep.
    pub frames: &'a [CapsuleFrame],
    /// Each capsule's end velocities (for the relative velocity).
    pub velocities: &'a [([Real; 3], [Real; 3])],
    /// Bounding box of each capsule, grown by the contact skin.
    pub boxes: &'a [([Real; 3], [Real; 3])],
    /// Capsules that take part this frame.
    pub active: &'a [bool],
    /// Capsules the garment is *not* worn on (the arms): they lose a pinch.
    pub outer: &'a [bool],
    /// Contact skin (particle radius), m.
    pub thickness: Real,
    /// Coulomb friction coefficient.
    pub friction: Real,
}

/// Which particles the projection tests.
#[derive(Clone, Copy, Debug)]
pub struct Candidates<'a> {
    /// Deepest penetration of each particle so far in the frame: only particles that touched
    /// the body (> 0) are tested.
    pub penetration: &'a [Real],
    /// The last force evaluation's contacts, when the positions moved by `v·h` since (FB
    /// Euler): a particle that did not touch then and is slow enough is left out too.
    pub fresh: Option<Fresh<'a>>,
}

/// The last force evaluation's contacts (see [`Candidates::fresh`]).
///
/// A particle with penetration `pen` at the evaluation was at least `thickness − pen` from
/// every capsule (`pen` is the deepest over them; a capsule the sweep culled was farther than
/// `thickness`). Since, it moved `|v|·h` and the body's surface at most `body_travel` (the
/// capsules' ends and radii: the distance to a tapered capsule, the hull of two spheres, moves
/// by no more), so it can be deeper than the allowance only if `pen + |v|·h > reach`, with
/// `reach = thickness − allowance − body_travel` less [`ROUNDING_MARGIN`]. Every particle left
/// out would have been tested and not moved: the results are the same.
#[derive(Clone, Copy, Debug)]
pub struct Fresh<'a> {
    /// Deepest penetration of each particle at the evaluation.
    pub penetration: &'a [Real],
    /// How deep a particle may have been plus how far it moved and still be outside the
    /// allowance, m.
    pub reach: Real,
    /// Substep, s.
    pub h: Real,
}

/// Room left in [`Fresh::reach`] for the rounding of the distances (f32 at body scale: about
/// 10⁻⁷ m), of the box tests and of `|v|·h`, m.
pub const ROUNDING_MARGIN: Real = 1e-4;

impl Fresh<'_> {
    /// The reach of a substep in which the body's surface moved at most `body_travel`.
    pub fn reach(thickness: Real, body_travel: Real) -> Real {
        thickness - depth_allowance(thickness) - RESIDUAL - ROUNDING_MARGIN - body_travel
    }
}

/// Particles one [`chunk_bits`] call decides.
const CHUNK: usize = 32;

#[cfg(test)]
crate::sim::simd::simd_dispatch! {
    /// [`chunk_bits_with`] on one instruction set (for the tests that compare them).
    fn chunk_bits(c: &Candidates<'_>, i0: usize, inv_mass: &[Real], v: [&[Real]; 3]) -> u32
        => chunk_bits_with
}

/// Bit `j` set when free particle `i0 + j` (of [`CHUNK`], fewer at the end) could be deeper
/// than the allowance. Vectors, not a branch per particle: almost every particle is left
/// out, in no pattern a branch predictor learns.
#[inline(always)]
fn chunk_bits_with<V: Vector>(
    c: &Candidates<'_>,
    i0: usize,
    inv_mass: &[Real],
    v: [&[Real]; 3],
) -> u32 {
    let n = CHUNK.min(inv_mass.len() - i0);
    let zero = V::splat(0.0);
    let mut bits = 0u32;
    let mut j = 0;
    while j < n {
        let m = (n - j).min(V::LANES);
        let r = i0 + j..i0 + j + m;
        let ld = |a: &[Real]| {
            let a = &a[r.clone()];
            if m == V::LANES {
                // SAFETY: `a` holds LANES values.
                unsafe { V::load(a.as_ptr()) }
            } else {
                V::load_partial(a, 0.0)
            }
        };
        // `!(x <= 0)`, not `x > 0`: a NaN is tested, as in a scalar test.
        let mut may = !ld(inv_mass).le(zero) & !ld(c.penetration).le(zero);
        if let Some(f) = c.fresh {
            // pen + |v|·h > reach, without the square root.
            let room = V::splat(f.reach) - ld(f.penetration);
            let (vx, vy, vz) = (ld(v[0]), ld(v[1]), ld(v[2]));
            let step2 = (vx * vx + vy * vy + vz * vz) * V::splat(f.h) * V::splat(f.h);
            may = may & (room.le(zero) | step2.gt(room * room));
        }
        bits |= (may.bits() & (u32::MAX >> (32 - m))) << j;
        j += m;
    }
    bits
}

/// What one projection pass did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ProjectionReport {
    /// Particles moved.
    pub moved: u32,
    /// Particles left inside an outer capsule (pinched between an arm and the body).
    pub pinched: u32,
}

fn inside(b: &([Real; 3], [Real; 3]), p: [Real; 3]) -> bool {
    (0..3).all(|k| p[k] >= b.0[k] && p[k] <= b.1[k])
}

/// The capsule `p` is deepest in beyond the allowance (`only_inner`: worn-on capsules only):
/// (capsule, depth beyond the allowance).
fn deepest(body: &ProjectionBody<'_>, p: [Real; 3], only_inner: bool) -> Option<(usize, Real)> {
    let limit = body.thickness - depth_allowance(body.thickness);
    let mut best: Option<(usize, Real)> = None;
    for c in 0..body.frames.len() {
        if !body.active[c] || (only_inner && body.outer[c]) || !inside(&body.boxes[c], p) {
            continue;
        }
        let excess = limit - point_capsule(&body.frames[c], p).distance;
        if excess > RESIDUAL && best.is_none_or(|(_, e)| excess > e) {
            best = Some((c, excess));
        }
    }
    best
}

crate::sim::simd::simd_dispatch! {
    /// Moves every candidate particle ([`Candidates`], free: `inv_mass > 0`) that is deeper
    /// than the allowance back out (see the module docs). One call on the instruction set for
    /// the whole scan: a call per chunk cost a third of it.
    pub(crate) fn project_out(
        body: &ProjectionBody<'_>,
        candidates: &Candidates<'_>,
        inv_mass: &[Real],
        p: StateViewMut<'_>,
    ) -> ProjectionReport => project_out_with
}

#[inline(always)]
fn project_out_with<V: Vector>(
    body: &ProjectionBody<'_>,
    candidates: &Candidates<'_>,
    inv_mass: &[Real],
    mut p: StateViewMut<'_>,
) -> ProjectionReport {
    let mut report = ProjectionReport::default();
    for i0 in (0..inv_mass.len()).step_by(CHUNK) {
        let v = [&p.vx[..], &p.vy[..], &p.vz[..]];
        let mut bits = chunk_bits_with::<V>(candidates, i0, inv_mass, v);
        while bits != 0 {
            let i = i0 + bits.trailing_zeros() as usize;
            bits &= bits - 1;
            project_particle(body, i, &mut p, &mut report);
        }
    }
    report
}

/// Moves particle `i` back out if it is deeper than the allowance.
fn project_particle(
    body: &ProjectionBody<'_>,
    i: usize,
    p: &mut StateViewMut<'_>,
    report: &mut ProjectionReport,
) {
    let mut moved = false;
    for k in 0..ITERATIONS + 2 {
        // The last two passes only look at the worn-on capsules.
        let only_inner = k >= ITERATIONS;
        let x = [p.x[i], p.y[i], p.z[i]];
        let Some((c, excess)) = deepest(body, x, only_inner) else {
            break;
        };
        let f = &body.frames[c];
        let contact = point_capsule(f, x);
        let n = contact.normal;
        p.x[i] += excess * n[0];
        p.y[i] += excess * n[1];
        p.z[i] += excess * n[2];
        moved = true;
        let (va, vb) = body.velocities[c];
        let s = contact.s;
        let vs = [
            va[0] + s * (vb[0] - va[0]),
            va[1] + s * (vb[1] - va[1]),
            va[2] + s * (vb[2] - va[2]),
        ];
        let vrel = [p.vx[i] - vs[0], p.vy[i] - vs[1], p.vz[i] - vs[2]];
        let vn = vrel[0] * n[0] + vrel[1] * n[1] + vrel[2] * n[2];
        if vn < 0.0 {
            let vt = [
                vrel[0] - vn * n[0],
                vrel[1] - vn * n[1],
                vrel[2] - vn * n[2],
            ];
            let vtn = (vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2]).sqrt();
            // Coulomb: the tangential change is at most μ times the normal one.
            let cut = if vtn > 0.0 {
                (body.friction * -vn).min(vtn) / vtn
            } else {
                0.0
            };
            p.vx[i] -= vn * n[0] + cut * vt[0];
            p.vy[i] -= vn * n[1] + cut * vt[1];
            p.vz[i] -= vn * n[2] + cut * vt[2];
        }
    }
    if moved {
        report.moved += 1;
        if deepest(body, [p.x[i], p.y[i], p.z[i]], false).is_some() {
            report.pinched += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::contact::Capsule;

    fn body_of<'a>(
        frames: &'a [CapsuleFrame],
        vel: &'a [([Real; 3], [Real; 3])],
        boxes: &'a [([Real; 3], [Real; 3])],
        active: &'a [bool],
        outer: &'a [bool],
    ) -> ProjectionBody<'a> {
        ProjectionBody {
            frames,
            velocities: vel,
            boxes,
            active,
            outer,
            thickness: 0.004,
            friction: 0.0,
        }
    }

    fn run(
        caps: &[Capsule],
        outer: &[bool],
        pos: [Real; 3],
        vel: [Real; 3],
    ) -> ([Real; 6], ProjectionReport) {
        run_with_friction(caps, outer, 0.0, pos, vel)
    }

    /// One particle (deep in the frame, no fresh filter) projected out of resting capsules.
    fn run_with_friction(
        caps: &[Capsule],
        outer: &[bool],
        friction: Real,
        pos: [Real; 3],
        vel: [Real; 3],
    ) -> ([Real; 6], ProjectionReport) {
        let frames: Vec<_> = caps.iter().map(|c| c.frame()).collect();
        let boxes: Vec<_> = caps.iter().map(|c| c.aabb(0.004)).collect();
        let v = vec![([0.0; 3], [0.0; 3]); caps.len()];
        let active = vec![true; caps.len()];
        let mut body = body_of(&frames, &v, &boxes, &active, outer);
        body.friction = friction;
        let (mut x, mut y, mut z) = ([pos[0]], [pos[1]], [pos[2]]);
        let (mut vx, mut vy, mut vz) = ([vel[0]], [vel[1]], [vel[2]]);
        let r = project_out(
            crate::sim::simd::Isa::detect(),
            &body,
            &Candidates {
                penetration: &[0.01],
                fresh: None,
            },
            &[1.0],
            StateViewMut {
                x: &mut x,
                y: &mut y,
                z: &mut z,
                vx: &mut vx,
                vy: &mut vy,
                vz: &mut vz,
            },
        );
        ([x[0], y[0], z[0], vx[0], vy[0], vz[0]], r)
    }

    #[test]
    fn a_deep_particle_ends_at_the_allowed_depth_with_no_inward_velocity() {
        let leg = Capsule::uniform([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.1);
        // 3 cm deep, moving inwards and along the axis.
        let (s, r) = run(&[leg], &[false], [0.075, 0.0, 0.5], [-1.0, 0.0, 0.3]);
        assert_eq!(
            r,
            ProjectionReport {
                moved: 1,
                pinched: 0
            }
        );
        // Centre at r + thickness − allowance = 0.1 + 0.002.
        assert!((s[0] - 0.102).abs() < 1e-6 && s[1].abs() < 1e-7, "{s:?}");
        assert!(
            s[3].abs() < 1e-6 && (s[5] - 0.3).abs() < 1e-6,
            "normal removed, slide kept"
        );
    }

    #[test]
    fn a_shallow_particle_is_left_to_the_penalty_force() {
        let leg = Capsule::uniform([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.1);
        // 1 mm into the 4 mm skin: within the 2 mm allowance.
        let (s, r) = run(&[leg], &[false], [0.103, 0.0, 0.5], [-1.0, 0.0, 0.0]);
        assert_eq!(r.moved, 0);
        assert_eq!(s, [0.103, 0.0, 0.5, -1.0, 0.0, 0.0]);
    }

    #[test]
    fn a_particle_between_two_capsules_finds_the_gap() {
        // Two parallel legs 0.21 m apart (radii 0.1): a 1 cm gap, wider than 2 × 2 mm.
        let a = Capsule::uniform([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.1);
        let b = Capsule::uniform([0.21, 0.0, 0.0], [0.21, 0.0, 1.0], 0.1);
        let (s, r) = run(&[a, b], &[false, false], [0.095, 0.01, 0.5], [0.0; 3]);
        assert_eq!(r.pinched, 0, "{s:?}");
        let limit = 0.004 - depth_allowance(0.004) - 1e-5;
        for c in [a, b] {
            assert!(
                c.contact_point([s[0], s[1], s[2]]).distance >= limit,
                "{s:?}"
            );
        }
    }

    #[test]
    fn in_a_pinch_the_worn_on_capsule_wins() {
        // An arm overlapping the thigh: no place outside both.
        let thigh = Capsule::uniform([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.1);
        let arm = Capsule::uniform([0.12, 0.0, 0.0], [0.12, 0.0, 1.0], 0.03);
        let (s, r) = run(&[thigh, arm], &[false, true], [0.095, 0.0, 0.5], [0.0; 3]);
        assert_eq!(
            r,
            ProjectionReport {
                moved: 1,
                pinched: 1
            }
        );
        let p = [s[0], s[1], s[2]];
        assert!(thigh.contact_point(p).distance >= 0.002 - 1e-5, "{s:?}");
        assert!(arm.contact_point(p).distance < 0.0, "left inside the arm");
    }

    #[test]
    fn friction_slows_sliding_by_at_most_mu_times_the_normal_change() {
        let leg = Capsule::uniform([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.1);
        let (s, _) = run_with_friction(&[leg], &[false], 0.5, [0.09, 0.0, 0.5], [-0.2, 0.0, 1.0]);
        let (vx, vz) = (s[3], s[5]);
        assert!(vx.abs() < 1e-6 && (vz - 0.9).abs() < 1e-6, "{vx} {vz}");
    }

    /// `n` particles within 1.5 cm of the surface of the capsule `f0` moved by `travel` along x,
    /// at speeds up to 10 m/s (every other one 20× slower): their state at the end of a substep
    /// of `h`, their penetration earlier in the frame (every one touched) and at the substep's
    /// evaluation (positions `x − v·h`, the capsule before its move), as the sweep gives it.
    fn scatter(
        n: usize,
        f0: &CapsuleFrame,
        thick: Real,
        h: Real,
        travel: Real,
    ) -> ([Vec<Real>; 6], Vec<Real>, Vec<Real>) {
        let mut seed = 12345u32;
        let mut rnd = || {
            seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
            (seed >> 8) as Real / (1u32 << 24) as Real
        };
        let mut st = [(); 6].map(|_| vec![0.0; n]);
        let (mut pen, mut fresh) = (vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            let (ang, z, dr) = (
                rnd() * std::f32::consts::TAU,
                rnd() * 0.5,
                rnd() * 0.03 - 0.012,
            );
            let r = 0.1 - 0.04 * z / 0.5 + dr;
            let x1 = [travel + r * ang.cos(), r * ang.sin(), z];
            let v = [rnd() * 20.0 - 10.0, rnd() * 20.0 - 10.0, rnd() * 2.0 - 1.0];
            let v = if i % 2 == 0 { v.map(|c| c * 0.05) } else { v };
            let x0 = [0, 1, 2].map(|k| x1[k] - v[k] * h);
            for k in 0..3 {
                st[k][i] = x1[k];
                st[k + 3][i] = v[k];
            }
            fresh[i] = (thick - point_capsule(f0, x0).distance).max(0.0);
            pen[i] = fresh[i].max(1e-3);
        }
        (st, pen, fresh)
    }

    /// The scalar rule of [`Candidates`], particle by particle (what the vector test replaced).
    fn may_be_inside(c: &Candidates<'_>, im: Real, i: usize, v: [Real; 3]) -> bool {
        if im <= 0.0 || c.penetration[i] <= 0.0 {
            return false;
        }
        c.fresh.is_none_or(|f| {
            let room = f.reach - f.penetration[i];
            let step2 = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) * f.h * f.h;
            room <= 0.0 || step2 > room * room
        })
    }

    /// Every instruction set picks exactly the particles the scalar rule picks, at every lane of
    /// every chunk (a count that fills no whole chunk or vector; pinned, NaN, untouched, deep,
    /// fast and slow particles).
    #[test]
    fn candidate_bits_follow_the_scalar_rule_on_every_instruction_set() {
        let n = 101;
        let mut seed = 777u32;
        let mut rnd = || {
            seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
            (seed >> 8) as Real / (1u32 << 24) as Real
        };
        let mut v = [(); 3].map(|_| vec![0.0; n]);
        let (mut im, mut pen, mut fpen) = (vec![1.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            for a in v.iter_mut() {
                a[i] = (rnd() - 0.5) * if i % 3 == 0 { 40.0 } else { 0.2 };
            }
            pen[i] = [0.0, 0.001, 0.003, Real::NAN][(rnd() * 4.0) as usize % 4];
            fpen[i] = rnd() * 0.004;
            if i % 7 == 0 {
                im[i] = 0.0;
            }
        }
        let fresh = Fresh {
            penetration: &fpen,
            reach: 0.002,
            h: 1e-4,
        };
        for fresh in [None, Some(fresh)] {
            let c = Candidates {
                penetration: &pen,
                fresh,
            };
            let want: Vec<bool> = (0..n)
                .map(|i| may_be_inside(&c, im[i], i, [v[0][i], v[1][i], v[2][i]]))
                .collect();
            assert!(want.iter().any(|&w| w) && !want.iter().all(|&w| w));
            for isa in crate::sim::simd::isas() {
                for i0 in (0..n).step_by(CHUNK) {
                    let bits = chunk_bits(isa, &c, i0, &im, [&v[0], &v[1], &v[2]]);
                    for j in 0..CHUNK.min(n - i0) {
                        let got = bits & (1 << j) != 0;
                        assert_eq!(got, want[i0 + j], "{isa:?}, particle {}", i0 + j);
                    }
                    let m = CHUNK.min(n - i0);
                    if m < 32 {
                        assert_eq!(bits >> m, 0, "{isa:?}: bits past the end");
                    }
                }
            }
        }
    }

    /// Particles around a moving capsule, their penetration at the evaluation (positions
    /// `x − v·h`, capsule before its move) as the sweep reports it: projecting with the fresh
    /// filter moves exactly the particles, to exactly the bits, that projecting without it does.
    #[test]
    fn the_fresh_filter_leaves_out_only_particles_that_stay_outside() {
        let thick = 0.004;
        let (h, travel) = (1.0e-3, 3.0e-4);
        let before = Capsule {
            a: [0.0, 0.0, 0.0],
            b: [0.0, 0.0, 0.5],
            ra: 0.1,
            rb: 0.06,
        };
        // Moved by `travel` along x (ends and radii within `travel`).
        let after = Capsule {
            a: [travel, 0.0, 0.0],
            b: [travel, 0.0, 0.5],
            ..before
        };
        let f1 = after.frame();
        let n = 4000;
        let (st, pen, fresh) = scatter(n, &before.frame(), thick, h, travel);
        let frames = [f1];
        let vel = [([travel / h, 0.0, 0.0], [travel / h, 0.0, 0.0])];
        let boxes = [after.aabb(thick)];
        let body = body_of(&frames, &vel, &boxes, &[true], &[false]);
        let im = vec![1.0; n];
        let project = |fresh: Option<Fresh<'_>>| {
            let mut s = st.clone();
            let [x, y, z, vx, vy, vz] = &mut s;
            let c = Candidates {
                penetration: &pen,
                fresh,
            };
            let r = project_out(
                crate::sim::simd::Isa::detect(),
                &body,
                &c,
                &im,
                StateViewMut {
                    x,
                    y,
                    z,
                    vx,
                    vy,
                    vz,
                },
            );
            (r, s)
        };
        let (all, all_state) = project(None);
        let reach = Fresh::reach(thick, travel);
        assert!(reach > 0.0);
        let (filtered, filtered_state) = project(Some(Fresh {
            penetration: &fresh,
            reach,
            h,
        }));
        assert!(
            all.moved > 100,
            "the scene must move particles ({})",
            all.moved
        );
        let skipped = (0..n)
            .filter(|&i| {
                let v2: Real = (3..6).map(|k| st[k][i] * st[k][i]).sum();
                fresh[i] + (v2 * h * h).sqrt() <= reach
            })
            .count();
        assert!(
            skipped > n / 5,
            "the filter must leave particles out ({skipped})"
        );
        assert_eq!(all, filtered);
        for k in 0..6 {
            let same = (0..n).all(|i| all_state[k][i].to_bits() == filtered_state[k][i].to_bits());
            assert!(same, "array {k} differs with the fresh filter");
        }
    }
}
