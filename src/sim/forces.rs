//! The force evaluation: one sweep over the particles, tile by tile, with explicit SIMD
//! ([`crate::sim::simd`]).
//!
//! For each tile of [`TILE`] consecutive particles the sweep computes, while the tile is in L1:
//! the external forces; each spring family's per-spring force for the springs starting in the
//! tile (into the block's scratch); the gather `f[p] += t[p]; f[p] −= t[p − offset]` (the
//! springs ending in the tile started at most `offset` particles earlier, so their forces are
//! already there); the tile's bounding box; and the contacts of the capsules whose boxes meet it.
//!
//! The work splits into blocks of whole tiles that share nothing but the state they read: a
//! block recomputes the forces of the springs ending in it that start before it (its halo), so
//! one fork–join per evaluation is enough, and every particle's forces are summed in the same
//! order whatever the block count (external, families in order, capsules in order; the tube's
//! seam is added after the sweep). Results are therefore bit-identical for any thread count and
//! any instruction set.

use crate::sim::contact::{CapsuleConsts, CapsuleFrame, ContactLaw, ContactResult};
use crate::sim::simd::{Mask, Scalar, Vector};
use crate::sim::springs::{SpringFamily, MIN_SPRING_LENGTH};
use crate::sim::Real;

/// Particles per tile (broad-phase unit; a multiple of every vector width).
pub const TILE: usize = 32;

/// The capsules that take part in a frame, as vectors of their constants and boxes.
#[derive(Clone, Debug, Default)]
pub(crate) struct CapsuleSet {
    /// Index of each member in the body's capsule list (ascending).
    pub index: Vec<usize>,
    /// Per-substep constants.
    pub frames: Vec<CapsuleFrame>,
    /// End velocities.
    pub vel: Vec<([Real; 3], [Real; 3])>,
    /// Box lower corners per axis, padded to a multiple of the widest vector with empty boxes.
    pub lo: [Vec<Real>; 3],
    /// Box upper corners per axis (padded likewise).
    pub hi: [Vec<Real>; 3],
}

impl CapsuleSet {
    /// Empty the set, keeping its buffers.
    pub fn clear(&mut self) {
        self.index.clear();
        self.frames.clear();
        self.vel.clear();
        for k in 0..3 {
            self.lo[k].clear();
            self.hi[k].clear();
        }
    }

    /// Room for `n` capsules, so that filling the set never allocates in a step.
    pub fn reserve(&mut self, n: usize) {
        let padded = n.div_ceil(crate::sim::simd::MAX_LANES) * crate::sim::simd::MAX_LANES;
        self.index.reserve(n);
        self.frames.reserve(n);
        self.vel.reserve(n);
        for k in 0..3 {
            self.lo[k].reserve(padded);
            self.hi[k].reserve(padded);
        }
    }

    /// Add a capsule (in ascending `index` order).
    pub fn push(
        &mut self,
        index: usize,
        frame: CapsuleFrame,
        vel: ([Real; 3], [Real; 3]),
        aabb: ([Real; 3], [Real; 3]),
    ) {
        self.index.push(index);
        self.frames.push(frame);
        self.vel.push(vel);
        for k in 0..3 {
            self.lo[k].push(aabb.0[k]);
            self.hi[k].push(aabb.1[k]);
        }
    }

    /// Pad the boxes to a whole vector with boxes that meet nothing.
    pub fn seal(&mut self) {
        let padded =
            self.index.len().div_ceil(crate::sim::simd::MAX_LANES) * crate::sim::simd::MAX_LANES;
        for k in 0..3 {
            self.lo[k].resize(padded, Real::INFINITY);
            self.hi[k].resize(padded, Real::NEG_INFINITY);
        }
    }

    /// Members.
    pub fn len(&self) -> usize {
        self.index.len()
    }
}

/// Everything a sweep reads.
pub(crate) struct Job<'a> {
    /// Positions.
    pub x: &'a [Real],
    /// Positions.
    pub y: &'a [Real],
    /// Positions.
    pub z: &'a [Real],
    /// Velocities.
    pub vx: &'a [Real],
    /// Velocities.
    pub vy: &'a [Real],
    /// Velocities.
    pub vz: &'a [Real],
    /// Masses.
    pub mass: &'a [Real],
    /// Areas.
    pub area: &'a [Real],
    /// Gravity.
    pub gravity: [Real; 3],
    /// Wind pressure (x, y) now.
    pub wind: [Real; 2],
    /// Linear air drag per area.
    pub drag: Real,
    /// Spring families.
    pub families: &'a [SpringFamily],
    /// Largest family offset.
    pub max_offset: usize,
    /// Capsules taking part.
    pub caps: &'a CapsuleSet,
    /// Capsules in the body (for the culled count).
    pub caps_total: usize,
    /// Contact law.
    pub law: ContactLaw,
    /// Normal dashpot per particle.
    pub damping: &'a [Real],
    /// Mass over substep per particle.
    pub m_over_dt: &'a [Real],
    /// Test tiles against capsule boxes.
    pub broad_phase: bool,
}

impl Job<'_> {
    fn len(&self) -> usize {
        self.x.len()
    }
}

/// Scratch floats one block needs for particles `lo..hi` (per family and axis: the block, the
/// halo before it, and a vector of padding).
pub(crate) fn scratch_len(families: usize, block: usize, max_offset: usize) -> usize {
    families * 3 * scratch_stride(block, max_offset)
}

fn scratch_stride(block: usize, max_offset: usize) -> usize {
    block + max_offset + crate::sim::simd::MAX_LANES
}

/// One block's outputs: particles `lo..lo + fx.len()`.
pub(crate) struct Block<'a> {
    /// First particle.
    pub lo: usize,
    /// Forces.
    pub fx: &'a mut [Real],
    /// Forces.
    pub fy: &'a mut [Real],
    /// Forces.
    pub fz: &'a mut [Real],
    /// Deepest penetration so far.
    pub pen: &'a mut [Real],
    /// Spring scratch ([`scratch_len`] for this block's length); entries the sweep does not
    /// write must be zero (they stand for springs that do not exist).
    pub scratch: &'a mut [Real],
}

/// Pairs tested and culled by one block.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Counts {
    /// Particle–capsule pairs tested.
    pub tested: u64,
    /// Pairs left out.
    pub culled: u64,
}

/// FB Euler (symplectic Euler) over all particles: `v += f·(1/m)·h`, then `x += v·h`.
pub(crate) fn fb_euler(
    isa: crate::sim::simd::Isa,
    s: &mut crate::sim::State,
    f: &crate::sim::world::Forces,
    inv_mass: &[Real],
    h: Real,
) {
    use crate::sim::simd::Isa;
    let n = s.x.len();
    assert!(
        [&s.y, &s.z, &s.vx, &s.vy, &s.vz, &f.fx, &f.fy, &f.fz]
            .iter()
            .all(|a| a.len() == n)
            && inv_mass.len() == n
    );
    match isa {
        #[cfg(all(target_arch = "x86_64", cloth_avx512))]
        // SAFETY: detected; lengths asserted.
        Isa::Avx512 => unsafe { fb_euler_avx512(s, f, inv_mass, h) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: detected; lengths asserted.
        Isa::Avx2 => unsafe { fb_euler_avx2(s, f, inv_mass, h) },
        // SAFETY: lengths asserted.
        _ => unsafe { fb_euler_with::<Scalar>(s, f, inv_mass, h) },
    }
}

#[cfg(all(target_arch = "x86_64", cloth_avx512))]
#[target_feature(enable = "avx512f")]
#[allow(clippy::incompatible_msrv)] // Built only by compilers that have it (build.rs).
unsafe fn fb_euler_avx512(
    s: &mut crate::sim::State,
    f: &crate::sim::world::Forces,
    im: &[Real],
    h: Real,
) {
    unsafe { fb_euler_with::<crate::sim::simd::Avx512>(s, f, im, h) }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn fb_euler_avx2(
    s: &mut crate::sim::State,
    f: &crate::sim::world::Forces,
    im: &[Real],
    h: Real,
) {
    unsafe { fb_euler_with::<crate::sim::simd::Avx2>(s, f, im, h) }
}

/// # Safety
/// Every array has the length of `s.x`.
#[inline(always)]
unsafe fn fb_euler_with<V: Vector>(
    s: &mut crate::sim::State,
    f: &crate::sim::world::Forces,
    im: &[Real],
    h: Real,
) {
    let n = s.x.len();
    let axes = [
        (s.x.as_mut_ptr(), s.vx.as_mut_ptr(), f.fx.as_ptr()),
        (s.y.as_mut_ptr(), s.vy.as_mut_ptr(), f.fy.as_ptr()),
        (s.z.as_mut_ptr(), s.vz.as_mut_ptr(), f.fz.as_ptr()),
    ];
    let step = |i: usize, hv: V| unsafe {
        let m = V::load(im.as_ptr().add(i));
        for &(x, v, f) in &axes {
            let nv = V::load(v.add(i)) + V::load(f.add(i)) * m * hv;
            nv.store(v.add(i));
            (V::load(x.add(i)) + nv * hv).store(x.add(i));
        }
    };
    let mut i = 0;
    while i + V::LANES <= n {
        step(i, V::splat(h));
        i += V::LANES;
    }
    while i < n {
        let m = im[i];
        for &(x, v, f) in &axes {
            unsafe {
                *v.add(i) += *f.add(i) * m * h;
                *x.add(i) += *v.add(i) * h;
            }
        }
        i += 1;
    }
}

/// Run one block's sweep on the widest instruction set available.
pub(crate) fn sweep(isa: crate::sim::simd::Isa, job: &Job<'_>, out: &mut Block<'_>) -> Counts {
    use crate::sim::simd::Isa;
    match isa {
        #[cfg(all(target_arch = "x86_64", cloth_avx512))]
        // SAFETY: Isa::Avx512 is only detected on CPUs with AVX-512F.
        Isa::Avx512 => unsafe { sweep_avx512(job, out) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: Isa::Avx2 is only detected on CPUs with AVX2.
        Isa::Avx2 => unsafe { sweep_avx2(job, out) },
        _ => sweep_with::<Scalar>(job, out),
    }
}

#[cfg(all(target_arch = "x86_64", cloth_avx512))]
#[target_feature(enable = "avx512f")]
#[allow(clippy::incompatible_msrv)] // Built only by compilers that have it (build.rs).
unsafe fn sweep_avx512(job: &Job<'_>, out: &mut Block<'_>) -> Counts {
    sweep_with::<crate::sim::simd::Avx512>(job, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn sweep_avx2(job: &Job<'_>, out: &mut Block<'_>) -> Counts {
    sweep_with::<crate::sim::simd::Avx2>(job, out)
}

/// The sweep on vectors `V` (scalar for the remainders).
#[inline(always)]
pub(crate) fn sweep_with<V: Vector>(job: &Job<'_>, out: &mut Block<'_>) -> Counts {
    let n = job.len();
    let lo = out.lo;
    let hi = lo + out.fx.len();
    assert!(hi <= n && out.fy.len() == hi - lo && out.fz.len() == hi - lo);
    assert!(out.pen.len() == hi - lo);
    let stride = scratch_stride(hi - lo, job.max_offset);
    assert!(out.scratch.len() >= job.families.len() * 3 * stride);
    // Scratch slot of spring p: p − lo + max_offset (the halo sits before the block).
    let base = job.max_offset;
    for (fi, fam) in job.families.iter().enumerate() {
        let start = lo.saturating_sub(fam.offset);
        let end = lo.min(fam.len());
        if start < end {
            family_range::<V>(job, fam, out, fi * 3 * stride, base, start, end);
        }
    }
    let mut counts = Counts::default();
    let mut t0 = lo;
    while t0 < hi {
        let t1 = (t0 + TILE).min(hi);
        tile::<V>(job, out, stride, t0, t1, &mut counts);
        t0 = t1;
    }
    counts
}

/// Forces of one tile's particles `t0..t1`.
#[inline(always)]
fn tile<V: Vector>(
    job: &Job<'_>,
    out: &mut Block<'_>,
    stride: usize,
    t0: usize,
    t1: usize,
    counts: &mut Counts,
) {
    let base = job.max_offset;
    for (fi, fam) in job.families.iter().enumerate() {
        let end = t1.min(fam.len());
        if t0 < end {
            family_range::<V>(job, fam, out, fi * 3 * stride, base, t0, end);
        }
    }
    let mut p = t0;
    while p + V::LANES <= t1 {
        gather::<V>(job, out, stride, p);
        p += V::LANES;
    }
    while p < t1 {
        gather::<Scalar>(job, out, stride, p);
        p += 1;
    }
    tile_contacts::<V>(job, out, t0, t1, counts);
}

/// Per-spring forces of family `fam` for springs `start..end` into its scratch at `off`.
#[inline(always)]
fn family_range<V: Vector>(
    job: &Job<'_>,
    fam: &SpringFamily,
    out: &mut Block<'_>,
    off: usize,
    base: usize,
    start: usize,
    end: usize,
) {
    let o = fam.offset;
    let lo = out.lo;
    // Bounds for the unchecked loads below.
    assert!(end + o <= job.len() && end <= fam.len() && start + base >= lo);
    let stride = scratch_stride(out.fx.len(), job.max_offset);
    assert!(off + 2 * stride + (end + base - lo) <= out.scratch.len());
    let mut p = start;
    while p + V::LANES <= end {
        // SAFETY: p + LANES ≤ end ≤ len, so p + o + LANES ≤ n; the scratch bound is asserted.
        unsafe {
            spring_vec::<V>(
                job,
                fam,
                out.scratch.as_mut_ptr(),
                off,
                stride,
                p + base - lo,
                p,
            )
        };
        p += V::LANES;
    }
    while p < end {
        // SAFETY: as above, one lane.
        unsafe {
            spring_vec::<Scalar>(
                job,
                fam,
                out.scratch.as_mut_ptr(),
                off,
                stride,
                p + base - lo,
                p,
            )
        };
        p += 1;
    }
}

/// `f = (k' (L − L0) + c (Δv·d)) d` (`k' = k·compression` below `L0`) for the springs `(p, p + o)` of `V::LANES` lanes, written to
/// the scratch at `t + slot` (x), `+ stride` (y), `+ 2·stride` (z).
///
/// # Safety
/// `p + o + LANES ≤ n`, `p + LANES ≤ fam.len()`, and the three scratch ranges are in bounds.
#[inline(always)]
unsafe fn spring_vec<V: Vector>(
    job: &Job<'_>,
    fam: &SpringFamily,
    t: *mut Real,
    off: usize,
    stride: usize,
    slot: usize,
    p: usize,
) {
    let o = fam.offset;
    let ld = |a: &[Real], i: usize| unsafe { V::load(a.as_ptr().add(i)) };
    let dx = ld(job.x, p + o) - ld(job.x, p);
    let dy = ld(job.y, p + o) - ld(job.y, p);
    let dz = ld(job.z, p + o) - ld(job.z, p);
    let l = (dx * dx + dy * dy + dz * dz).sqrt();
    let inv = V::splat(1.0) / l.max(V::splat(MIN_SPRING_LENGTH));
    let dv = (ld(job.vx, p + o) - ld(job.vx, p)) * dx
        + (ld(job.vy, p + o) - ld(job.vy, p)) * dy
        + (ld(job.vz, p + o) - ld(job.vz, p)) * dz;
    // Below the rest length a buckling family's springs are softer (`springs` module docs);
    // a factor of 1 gives the Hooke bits exactly.
    let stretch = l - ld(&fam.rest, p);
    let k = ld(&fam.k, p);
    let k = V::select(stretch.lt(V::splat(0.0)), k * V::splat(fam.compression), k);
    let m = (k * stretch + ld(&fam.c, p) * dv * inv) * inv;
    unsafe {
        (m * dx).store(t.add(off + slot));
        (m * dy).store(t.add(off + stride + slot));
        (m * dz).store(t.add(off + 2 * stride + slot));
    }
}

/// External forces plus the spring gather of `V::LANES` particles from `p`.
#[inline(always)]
fn gather<V: Vector>(job: &Job<'_>, out: &mut Block<'_>, stride: usize, p: usize) {
    let lo = out.lo;
    let base = job.max_offset;
    assert!(p + V::LANES <= lo + out.fx.len());
    let ld = |a: &[Real], i: usize| unsafe { V::load(a.as_ptr().add(i)) };
    let g = job.gravity;
    let (m, a) = (ld(job.mass, p), ld(job.area, p));
    let drag = V::splat(job.drag);
    let mut fx = m * V::splat(g[0]) + a * (V::splat(job.wind[0]) - drag * ld(job.vx, p));
    let mut fy = m * V::splat(g[1]) + a * (V::splat(job.wind[1]) - drag * ld(job.vy, p));
    let mut fz = m * V::splat(g[2]) - a * drag * ld(job.vz, p);
    let t = out.scratch.as_ptr();
    let slot = p + base - lo;
    for (fi, fam) in job.families.iter().enumerate() {
        let off = fi * 3 * stride;
        let (o, len) = (fam.offset, fam.len());
        // Springs that do not exist (past the family's end, before particle 0) have zero
        // scratch: adding it changes nothing but the sign of an exact zero. Vectors wholly
        // outside a family's reach (a seam family is short) skip it.
        // SAFETY: slot + LANES ≤ stride (block + halo + padding); slot − o ≥ 0 as o ≤ base.
        if p < len {
            unsafe {
                fx = fx + V::load(t.add(off + slot));
                fy = fy + V::load(t.add(off + stride + slot));
                fz = fz + V::load(t.add(off + 2 * stride + slot));
            }
        }
        if p + V::LANES > o && p < o + len {
            let s = slot - o;
            unsafe {
                fx = fx - V::load(t.add(off + s));
                fy = fy - V::load(t.add(off + stride + s));
                fz = fz - V::load(t.add(off + 2 * stride + s));
            }
        }
    }
    let i = p - lo;
    // SAFETY: asserted above.
    unsafe {
        fx.store(out.fx.as_mut_ptr().add(i));
        fy.store(out.fy.as_mut_ptr().add(i));
        fz.store(out.fz.as_mut_ptr().add(i));
    }
}

/// Contacts of tile `t0..t1` with every capsule whose box meets the tile's.
#[inline(always)]
fn tile_contacts<V: Vector>(
    job: &Job<'_>,
    out: &mut Block<'_>,
    t0: usize,
    t1: usize,
    counts: &mut Counts,
) {
    let caps = job.caps;
    let len = (t1 - t0) as u64;
    counts.culled += (job.caps_total - caps.len()) as u64 * len;
    if caps.len() == 0 {
        return;
    }
    let (blo, bhi) = if job.broad_phase {
        tile_box::<V>(job, t0, t1)
    } else {
        ([Real::NEG_INFINITY; 3], [Real::INFINITY; 3])
    };
    let blo_v = [V::splat(blo[0]), V::splat(blo[1]), V::splat(blo[2])];
    let bhi_v = [V::splat(bhi[0]), V::splat(bhi[1]), V::splat(bhi[2])];
    let mut c0 = 0;
    while c0 < caps.len() {
        // Box test of LANES capsules at once (the set is padded to whole vectors).
        let ld = |a: &[Real]| {
            assert!(c0 + V::LANES <= a.len());
            // SAFETY: asserted.
            unsafe { V::load(a.as_ptr().add(c0)) }
        };
        let mut meet = <V::M as Mask>::splat(true);
        for k in 0..3 {
            meet = meet & blo_v[k].le(ld(&caps.hi[k])) & ld(&caps.lo[k]).le(bhi_v[k]);
        }
        let m = (caps.len() - c0).min(V::LANES);
        let mut bits = meet.bits() & (u32::MAX >> (32 - m));
        let hits = bits.count_ones() as u64;
        counts.tested += hits * len;
        counts.culled += (m as u64 - hits) * len;
        while bits != 0 {
            let c = c0 + bits.trailing_zeros() as usize;
            bits &= bits - 1;
            capsule_tile::<V>(job, out, c, t0, t1);
        }
        c0 += V::LANES;
    }
}

/// Bounding box of particles `t0..t1`.
#[inline(always)]
fn tile_box<V: Vector>(job: &Job<'_>, t0: usize, t1: usize) -> ([Real; 3], [Real; 3]) {
    let mut lo = [Real::INFINITY; 3];
    let mut hi = [Real::NEG_INFINITY; 3];
    for (k, a) in [job.x, job.y, job.z].into_iter().enumerate() {
        let a = &a[t0..t1];
        let mut vlo = V::splat(Real::INFINITY);
        let mut vhi = V::splat(Real::NEG_INFINITY);
        let mut i = 0;
        while i + V::LANES <= a.len() {
            // SAFETY: in bounds.
            let v = unsafe { V::load(a.as_ptr().add(i)) };
            vlo = v.min(vlo);
            vhi = v.max(vhi);
            i += V::LANES;
        }
        let (mut l, mut h) = (vlo.reduce_min(), vhi.reduce_max());
        for &v in &a[i..] {
            l = if v < l { v } else { l };
            h = if v > h { v } else { h };
        }
        lo[k] = l;
        hi[k] = h;
    }
    (lo, hi)
}

/// Padding coordinate of a partial vector's unused lanes: far from any capsule.
const FAR: Real = 1.0e9;

/// Contacts of capsule `c` (of the set) with particles `t0..t1`.
#[inline(always)]
fn capsule_tile<V: Vector>(job: &Job<'_>, out: &mut Block<'_>, c: usize, t0: usize, t1: usize) {
    let f = job.caps.frames[c];
    let (va, vb) = job.caps.vel[c];
    let cap = CapsuleConsts::<V>::new(&f, va, vb, &job.law);
    let mut p = t0;
    while p + V::LANES <= t1 {
        let ld = |a: &[Real]| unsafe { V::load(a.as_ptr().add(p)) };
        let pos = [ld(job.x), ld(job.y), ld(job.z)];
        let near = cap.near(pos);
        if near.any() {
            let vel = [ld(job.vx), ld(job.vy), ld(job.vz)];
            let r = cap.force(pos, vel, ld(job.damping), ld(job.m_over_dt), near);
            add_masked::<V>(out, p - out.lo, r);
        }
        p += V::LANES;
    }
    if p < t1 {
        // The tile's remainder (only the last tile of a garment): one padded vector.
        let r = p..t1;
        let ld = |a: &[Real], pad: Real| V::load_partial(&a[r.clone()], pad);
        let pos = [ld(job.x, FAR), ld(job.y, FAR), ld(job.z, FAR)];
        let near = cap.near(pos);
        if near.any() {
            let vel = [ld(job.vx, 0.0), ld(job.vy, 0.0), ld(job.vz, 0.0)];
            let res = cap.force(pos, vel, ld(job.damping, 0.0), ld(job.m_over_dt, 0.0), near);
            let i = p - out.lo;
            let m = t1 - p;
            let lp = |a: &[Real]| V::load_partial(&a[i..i + m], 0.0);
            let (fx, fy, fz, pen) = (lp(out.fx), lp(out.fy), lp(out.fz), lp(out.pen));
            let (nx, ny, nz, npen) = combine::<V>(res, [fx, fy, fz], pen);
            nx.store_partial(&mut out.fx[i..i + m]);
            ny.store_partial(&mut out.fy[i..i + m]);
            nz.store_partial(&mut out.fz[i..i + m]);
            npen.store_partial(&mut out.pen[i..i + m]);
        }
    }
}

#[inline(always)]
pub(crate) fn combine<V: Vector>(r: ContactResult<V>, f: [V; 3], pen: V) -> (V, V, V, V) {
    let t = r.touching;
    (
        V::select(t, f[0] + r.f[0], f[0]),
        V::select(t, f[1] + r.f[1], f[1]),
        V::select(t, f[2] + r.f[2], f[2]),
        pen.max(r.pen),
    )
}

#[inline(always)]
fn add_masked<V: Vector>(out: &mut Block<'_>, i: usize, r: ContactResult<V>) {
    assert!(i + V::LANES <= out.fx.len());
    // SAFETY: asserted (all four outputs have the block's length).
    unsafe {
        let (px, py, pz, pp) = (
            out.fx.as_mut_ptr().add(i),
            out.fy.as_mut_ptr().add(i),
            out.fz.as_mut_ptr().add(i),
            out.pen.as_mut_ptr().add(i),
        );
        let (nx, ny, nz, np) =
            combine::<V>(r, [V::load(px), V::load(py), V::load(pz)], V::load(pp));
        nx.store(px);
        ny.store(py);
        nz.store(pz);
        np.store(pp);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::contact::{penalty_force, point_capsule};
    use crate::sim::simd::Isa;
    use crate::sim::springs::{accumulate_spring_forces, ForceView, SpringScratch};
    use crate::sim::{BodyModel, GarmentSpec, SimParams, Simulation, SkirtSpec};
    use crate::skeleton::demo::HulaDancer;

    fn skirt(params: SimParams) -> Simulation {
        Simulation::new(
            &GarmentSpec::Skirt(SkirtSpec::default()),
            BodyModel::default_adult(),
            params,
            &HulaDancer::default().pose_at(0.0),
        )
        .unwrap()
    }

    fn dance(sim: &mut Simulation, frames: usize) {
        let d = HulaDancer::default();
        for k in 1..=frames {
            sim.step_frame(&d.pose_at(k as f64 / 60.0), 1.0 / 60.0)
                .unwrap();
        }
    }

    fn bits(sim: &Simulation) -> Vec<u32> {
        let s = sim.state();
        [&s.x, &s.y, &s.z, &s.vx, &s.vy, &s.vz]
            .iter()
            .flat_map(|a| a.iter().map(|v| v.to_bits()))
            .collect()
    }

    fn isas() -> Vec<Isa> {
        let mut v = vec![Isa::Scalar];
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            v.push(Isa::Avx2);
        }
        #[cfg(all(target_arch = "x86_64", cloth_avx512))]
        if std::arch::is_x86_feature_detected!("avx512f") {
            v.push(Isa::Avx512);
        }
        v
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let runs: Vec<(Isa, Vec<u32>)> = isas()
            .into_iter()
            .map(|isa| {
                let mut sim = skirt(SimParams::default());
                sim.isa = isa;
                dance(&mut sim, 20);
                assert!(sim.last_report().pairs_tested > 0);
                (isa, bits(&sim))
            })
            .collect();
        for (isa, b) in &runs[1..] {
            let differ = b.iter().zip(&runs[0].1).filter(|(a, b)| a != b).count();
            assert!(
                differ == 0,
                "{isa:?}: {differ} values differ from the scalar kernels"
            );
        }
    }

    /// A gathered pāʻū (its compressed springs buckle: factor ≠ 1 in the kernel's select).
    fn pau() -> Simulation {
        Simulation::new(
            &GarmentSpec::Pau(crate::sim::PauSpec::default()),
            BodyModel::default_adult(),
            SimParams::default(),
            &HulaDancer::default().pose_at(0.0),
        )
        .unwrap()
    }

    #[test]
    fn buckling_springs_give_the_same_bits_on_every_instruction_set() {
        let runs: Vec<Vec<u32>> = isas()
            .into_iter()
            .map(|isa| {
                let mut sim = pau();
                sim.isa = isa;
                dance(&mut sim, 10);
                bits(&sim)
            })
            .collect();
        assert!(runs.iter().all(|r| *r == runs[0]));
    }

    /// The sweep's springs of a buckling garment against `springs::accumulate_spring_forces`
    /// (no body, no self-collision: external forces and springs only).
    #[test]
    fn buckling_springs_in_the_sweep_match_the_plain_reference() {
        let mut sim = Simulation::new(
            &GarmentSpec::Pau(crate::sim::PauSpec::default()),
            crate::study::scenes::no_body(),
            SimParams {
                cloth: crate::sim::params::ClothParams {
                    self_collision: crate::sim::self_contact::SelfCollision::Off,
                    ..Default::default()
                },
                ..Default::default()
            },
            &crate::study::scenes::zero_pose(),
        )
        .unwrap();
        let pose = sim.pose().clone();
        for _ in 0..5 {
            sim.step_frame(&pose, 1.0 / 60.0).unwrap();
        }
        assert!(sim
            .cloth()
            .springs
            .families
            .iter()
            .any(|f| f.compression < 0.01));
        sim.evaluate_forces(sim.time());
        let n = sim.particle_count();
        let (p, s) = (*sim.params(), sim.state().clone());
        let (mut fx, mut fy, mut fz) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            let (m, a, d) = (sim.mass[i], sim.cloth().area[i], p.cloth.air_drag);
            fx[i] = m * p.gravity[0] - a * d * s.vx[i];
            fy[i] = m * p.gravity[1] - a * d * s.vy[i];
            fz[i] = m * p.gravity[2] - a * d * s.vz[i];
        }
        let mut fv = ForceView {
            fx: &mut fx,
            fy: &mut fy,
            fz: &mut fz,
        };
        accumulate_spring_forces(
            &sim.cloth().springs,
            s.view(),
            &mut fv,
            &mut SpringScratch::new(n),
        );
        let scale = fx
            .iter()
            .chain(&fy)
            .chain(&fz)
            .fold(0.0f32, |m, v| m.max(v.abs()));
        let f = &sim.forces;
        for i in 0..n {
            for (a, b) in [(f.fx[i], fx[i]), (f.fy[i], fy[i]), (f.fz[i], fz[i])] {
                assert!((a - b).abs() <= 1e-5 * scale, "particle {i}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn any_block_split_gives_the_same_bits() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let run = |threads: usize| {
            pool.install(|| {
                let mut sim = skirt(SimParams {
                    threads,
                    ..Default::default()
                });
                // 960 particles: 1, 2 or 3 blocks of whole tiles, each with a halo.
                sim.set_min_block(32);
                assert_eq!(sim.force_threads(), threads);
                dance(&mut sim, 20);
                bits(&sim)
            })
        };
        let one = run(1);
        assert!(one == run(2), "two blocks differ from one");
        assert!(one == run(3), "three blocks differ from one");
    }

    #[test]
    fn threads_below_the_minimum_block_stay_one() {
        let sim = skirt(SimParams {
            threads: 2,
            ..Default::default()
        });
        assert_eq!(
            sim.force_threads(),
            1,
            "960 particles do not pay for a thread"
        );
        let sim = skirt(SimParams {
            threads: 0,
            ..Default::default()
        });
        assert_eq!(sim.force_threads(), 1);
    }

    /// The sweep against the plain pieces it fuses: external forces, the family and list
    /// springs (`springs::accumulate_spring_forces`), and every active capsule's contact from the
    /// scalar geometry (`point_capsule`) and force law (`penalty_force`), summed in another order.
    #[test]
    fn sweep_matches_the_plain_reference() {
        let mut sim = skirt(SimParams::default());
        dance(&mut sim, 30);
        let time = sim.time();
        sim.evaluate_forces(time);
        let n = sim.particle_count();
        let (p, s) = (*sim.params(), sim.state().clone());
        let (mut fx, mut fy, mut fz) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let gust = p.wind.strength
            * (std::f64::consts::TAU * p.wind.frequency as f64 * time + p.wind.phase as f64).sin()
                as Real;
        let h = sim.last_report().dt;
        let mut contacts = 0;
        for i in 0..n {
            let (m, a, d) = (sim.mass[i], sim.cloth().area[i], p.cloth.air_drag);
            fx[i] = m * p.gravity[0] + a * (gust * p.wind.direction.cos() - d * s.vx[i]);
            fy[i] = m * p.gravity[1] + a * (gust * p.wind.direction.sin() - d * s.vy[i]);
            fz[i] = m * p.gravity[2] - a * d * s.vz[i];
        }
        let mut fv = ForceView {
            fx: &mut fx,
            fy: &mut fy,
            fz: &mut fz,
        };
        accumulate_spring_forces(
            &sim.cloth().springs,
            s.view(),
            &mut fv,
            &mut SpringScratch::new(n),
        );
        let law = ContactLaw {
            stiffness: p.collision.stiffness,
            thickness: p.collision.thickness,
            friction: p.collision.friction,
        };
        let k = p.collision.stiffness;
        for (c, frame) in sim.cap_frames.iter().enumerate() {
            if !sim.active_capsules()[c] {
                continue;
            }
            let (va, vb) = sim.cap_vel[c];
            for i in 0..n {
                let pc = point_capsule(frame, [s.x[i], s.y[i], s.z[i]]);
                let pen = (law.thickness - pc.distance).max(0.0);
                if pen <= 0.0 {
                    continue;
                }
                contacts += 1;
                // The surface moves as the axis point the particle projects to.
                let axial = (0..3).map(|k| ([s.x[i], s.y[i], s.z[i]][k] - frame.a[k]) * frame.e[k]);
                let at = if frame.len > 0.0 {
                    (axial.sum::<Real>() / frame.len).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let vs = [0, 1, 2].map(|k| va[k] + at * (vb[k] - va[k]));
                let vrel = [s.vx[i] - vs[0], s.vy[i] - vs[1], s.vz[i] - vs[2]];
                let m = sim.mass[i];
                let damp = 2.0 * p.collision.damping * (k * m).sqrt();
                let f = penalty_force(&law, pen, pc.normal, vrel, damp, m / h);
                fx[i] += f[0];
                fy[i] += f[1];
                fz[i] += f[2];
            }
        }
        assert!(
            contacts > 10,
            "the dancing skirt touches the body ({contacts})"
        );
        let scale = fx
            .iter()
            .chain(&fy)
            .chain(&fz)
            .fold(0.0f32, |m, v| m.max(v.abs()));
        let f = &sim.forces;
        for i in 0..n {
            for (a, b) in [(f.fx[i], fx[i]), (f.fy[i], fy[i]), (f.fz[i], fz[i])] {
                assert!(
                    (a - b).abs() <= 1e-5 * scale,
                    "particle {i}: {a} vs reference {b} (scale {scale})"
                );
            }
        }
    }
}
