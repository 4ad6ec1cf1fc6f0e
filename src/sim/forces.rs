//! The force evaluation: one sweep over the particles, a run of [`TILE`]s at a time, with
//! explicit SIMD ([`crate::sim::simd`]).
//!
//! For each run (`RUN` consecutive particles, whose state stays in L1) the sweep computes: each
//! spring family's per-spring force for the springs starting in the run (into the block's
//! scratch, family by family over the whole run: a loop per tile paid its set-up for two
//! vectors); the external forces and the gather `f[p] += t[p]; f[p] −= t[p − offset]` (the
//! springs ending in the run started at most `offset` particles earlier, so their forces are
//! already there). Then, capsule by capsule: the run's tiles whose boxes meet the capsule's, and
//! in them the lanes within the capsule's reach. A vector with few such lanes has them packed
//! with other vectors' into whole vectors before the contact force is evaluated (on the dancing
//! skirt a tenth of the lanes of a vector that reaches a capsule are within reach); one with many
//! is evaluated in place.
//!
//! The work splits into blocks of whole tiles that share nothing but the state they read: a
//! block recomputes the forces of the springs ending in it that start before it (its halo), so
//! one fork–join per evaluation is enough, and every particle's forces are summed in the same
//! order whatever the block count (external, families in order — the tube's seam regrouped as
//! families of large offset, [`SweepSprings`] — then capsules in order). Results are therefore
//! bit-identical for any thread count and any instruction set. Every array the kernels load is
//! cache-line aligned ([`Lanes`]), so a whole-vector load at a particle index never straddles
//! two lines. The FB Euler and RK4 updates are vector kernels here too.

use crate::sim::contact::{CapsuleConsts, CapsuleFrame, ContactLaw, ContactResult};
use crate::sim::simd::{Lanes, Mask, Scalar, Vector, MAX_LANES};
use crate::sim::springs::{Springs, StateView, MIN_SPRING_LENGTH};
use crate::sim::Real;

/// Particles per tile (broad-phase unit; a multiple of every vector width).
pub const TILE: usize = 32;

/// Springs `(p, p + offset)` for `p in 0..len()` as the sweep reads them (cache-line aligned
/// copies of a [`crate::sim::springs::SpringFamily`]'s rest lengths and constants).
#[derive(Clone, Debug, Default)]
pub(crate) struct SweepFamily {
    /// Index distance between the two ends.
    pub offset: usize,
    /// Rest length, m.
    pub rest: Lanes,
    /// Spring constant, N/m (0 where the spring does not exist).
    pub k: Lanes,
    /// Dashpot coefficient, N·s/m.
    pub c: Lanes,
    /// Factor on `k` below the rest length (1: Hooke both ways; `springs` module docs).
    pub compression: Real,
}

impl SweepFamily {
    fn len(&self) -> usize {
        self.rest.len()
    }
}

/// Every spring of a garment as sweep families: its stencil families, then its index list (a
/// tube's seam) regrouped as families `(p, p + offset)`, one per distinct offset (a seam has a
/// few: its stretch, shear and bend springs). Slots between seam springs have `k = c = 0` and
/// contribute nothing.
#[derive(Clone, Debug, Default)]
pub(crate) struct SweepSprings {
    /// The families, in summation order.
    pub families: Vec<SweepFamily>,
    /// Where each list spring sits: (family, slot).
    list_slots: Vec<(usize, usize)>,
}

impl SweepSprings {
    /// The sweep's layout of `springs` (constants copied as they are now).
    pub fn new(springs: &Springs) -> Self {
        let mut families: Vec<SweepFamily> = springs
            .families
            .iter()
            .map(|f| SweepFamily {
                offset: f.offset,
                rest: Lanes::from_slice(&f.rest),
                k: Lanes::zeros(f.len()),
                c: Lanes::zeros(f.len()),
                compression: 1.0,
            })
            .collect();
        let first = families.len();
        let list = &springs.list;
        // Lengths first (a family spans up to its last spring), then the slots.
        let mut seam: Vec<(usize, usize)> = Vec::new(); // (offset, len)
        let mut where_: Vec<(usize, usize)> = Vec::with_capacity(list.i.len()); // (seam family, p)
        for s in 0..list.i.len() {
            let (i, j) = (list.i[s] as usize, list.j[s] as usize);
            let (p, o) = (i.min(j), i.max(j) - i.min(j));
            let f = match seam.iter().position(|&(off, _)| off == o) {
                Some(f) => f,
                None => {
                    seam.push((o, 0));
                    seam.len() - 1
                }
            };
            seam[f].1 = seam[f].1.max(p + 1);
            where_.push((f, p));
        }
        for &(offset, len) in &seam {
            let mut rest = Lanes::zeros(len);
            rest.iter_mut().for_each(|r| *r = 1.0);
            families.push(SweepFamily {
                offset,
                rest,
                k: Lanes::zeros(len),
                c: Lanes::zeros(len),
                compression: 1.0,
            });
        }
        let list_slots: Vec<(usize, usize)> = where_.iter().map(|&(f, p)| (first + f, p)).collect();
        for (s, &(f, p)) in list_slots.iter().enumerate() {
            families[f].rest[p] = list.rest[s];
        }
        let mut out = SweepSprings {
            families,
            list_slots,
        };
        out.set_constants(springs);
        out
    }

    /// Copy the spring constants and dashpots of `springs` (same layout as at `new`).
    pub fn set_constants(&mut self, springs: &Springs) {
        for (dst, src) in self.families.iter_mut().zip(&springs.families) {
            dst.k.copy_from_slice(&src.k);
            dst.c.copy_from_slice(&src.c);
            dst.compression = src.compression;
        }
        for (s, &(f, p)) in self.list_slots.iter().enumerate() {
            self.families[f].k[p] = springs.list.k[s];
            self.families[f].c[p] = springs.list.c[s];
            // A seam family holds springs of one offset, hence of one kind: one factor.
            self.families[f].compression = springs.list.compression[s];
        }
    }

    /// Largest index distance of any family.
    pub fn max_offset(&self) -> usize {
        self.families.iter().map(|f| f.offset).max().unwrap_or(0)
    }
}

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

    /// No members.
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }
}

/// Everything a sweep reads.
pub(crate) struct Job<'a> {
    /// Positions and velocities.
    pub state: StateView<'a>,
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
    pub families: &'a [SweepFamily],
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
        self.state.x.len()
    }
}

/// Scratch floats one block needs for particles `lo..hi` (per family and axis: the block, the
/// halo before it, and a vector of padding).
pub(crate) fn scratch_len(families: usize, block: usize, max_offset: usize) -> usize {
    families * 3 * scratch_stride(block, max_offset)
}

/// Particles whose springs, then contacts (capsule by capsule), are evaluated together: their
/// state (24 bytes a particle, 12 kB) stays in L1 across the families and the capsules.
const RUN: usize = 16 * TILE;

fn scratch_stride(block: usize, max_offset: usize) -> usize {
    block + halo(max_offset) + MAX_LANES
}

/// Scratch slots before a block: the largest offset rounded up to whole vectors, so that a
/// particle's slot is as aligned as the particle (blocks are whole tiles).
fn halo(max_offset: usize) -> usize {
    max_offset.div_ceil(MAX_LANES) * MAX_LANES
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

/// Spring forces of `springs` at `s` through the simulation's sweep, nothing else acting (no
/// gravity, wind, drag or capsules): the one spring kernel, for tests of springs and garments.
#[cfg(test)]
pub(crate) fn spring_forces(
    springs: &Springs,
    s: crate::sim::springs::StateView<'_>,
) -> [Vec<Real>; 3] {
    let n = s.x.len();
    let sw = SweepSprings::new(springs);
    let zeros = vec![0.0; n];
    let mut caps = CapsuleSet::default();
    caps.seal();
    let job = Job {
        state: s,
        mass: &zeros,
        area: &zeros,
        gravity: [0.0; 3],
        wind: [0.0; 2],
        drag: 0.0,
        families: &sw.families,
        max_offset: sw.max_offset(),
        caps: &caps,
        caps_total: 0,
        law: ContactLaw {
            stiffness: 0.0,
            thickness: 0.0,
            friction: 0.0,
        },
        damping: &zeros,
        m_over_dt: &zeros,
        broad_phase: false,
    };
    let (mut fx, mut fy, mut fz, mut pen) =
        (zeros.clone(), zeros.clone(), zeros.clone(), zeros.clone());
    let mut scratch = vec![0.0; scratch_len(sw.families.len(), n, sw.max_offset())];
    let mut out = Block {
        lo: 0,
        fx: &mut fx,
        fy: &mut fy,
        fz: &mut fz,
        pen: &mut pen,
        scratch: &mut scratch,
    };
    sweep(crate::sim::simd::Isa::detect(), &job, &mut out);
    [fx, fy, fz]
}

crate::sim::simd::simd_dispatch! {
    /// FB Euler (symplectic Euler) over the particles of `s`: `v += f·(1/m)·h`, then
    /// `x += v·h` (`f` and `inv_mass` of the same particles).
    pub(crate) fn fb_euler(
        s: crate::sim::springs::StateViewMut<'_>,
        f: [&[Real]; 3],
        inv_mass: &[Real],
        h: Real,
    ) -> () => fb_euler_with
}

#[inline(always)]
fn fb_euler_with<V: Vector>(
    s: crate::sim::springs::StateViewMut<'_>,
    f: [&[Real]; 3],
    im: &[Real],
    h: Real,
) {
    let n = s.len();
    // Bounds of the unchecked loads and stores below.
    assert!(
        [&*s.y, &*s.z, &*s.vx, &*s.vy, &*s.vz, f[0], f[1], f[2]]
            .iter()
            .all(|a| a.len() == n)
            && im.len() == n
    );
    let axes = [
        (s.x.as_mut_ptr(), s.vx.as_mut_ptr(), f[0].as_ptr()),
        (s.y.as_mut_ptr(), s.vy.as_mut_ptr(), f[1].as_ptr()),
        (s.z.as_mut_ptr(), s.vz.as_mut_ptr(), f[2].as_ptr()),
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

/// One RK4 stage's update after its force evaluation.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Rk4Stage {
    /// The stage's weight times `h / 6`.
    pub wh: Real,
    /// First stage: the accumulator starts from zero.
    pub first: bool,
    /// The next stage's state is `base + next·(v, f/m)`; `None` after the last stage.
    pub next: Option<Real>,
}

crate::sim::simd::simd_dispatch! {
    /// `acc += wh·(v, f/m)`, then (before the last stage) `state = base + next·(v, f/m)`.
    pub(crate) fn rk4_stage(
        s: &mut crate::sim::State,
        base: &crate::sim::State,
        acc: &mut crate::sim::State,
        f: &crate::sim::state::Forces,
        inv_mass: &[Real],
        st: Rk4Stage,
    ) -> () => rk4_stage_with
}

crate::sim::simd::simd_dispatch! {
    /// The RK4 result: `state = base + acc`.
    pub(crate) fn rk4_finish(
        s: &mut crate::sim::State,
        base: &crate::sim::State,
        acc: &crate::sim::State,
    ) -> () => rk4_finish_with
}

/// The six arrays of a state, as pointers.
fn state_ptrs(s: &crate::sim::State) -> [*const Real; 6] {
    [&s.x, &s.y, &s.z, &s.vx, &s.vy, &s.vz].map(|a| a.as_ptr())
}

fn state_ptrs_mut(s: &mut crate::sim::State) -> [*mut Real; 6] {
    let n = s.x.len();
    let out = [
        s.x.as_mut_ptr(),
        s.y.as_mut_ptr(),
        s.z.as_mut_ptr(),
        s.vx.as_mut_ptr(),
        s.vy.as_mut_ptr(),
        s.vz.as_mut_ptr(),
    ];
    assert!([&s.y, &s.z, &s.vx, &s.vy, &s.vz]
        .iter()
        .all(|a| a.len() == n));
    out
}

#[inline(always)]
fn rk4_stage_with<V: Vector>(
    s: &mut crate::sim::State,
    base: &crate::sim::State,
    acc: &mut crate::sim::State,
    f: &crate::sim::state::Forces,
    im: &[Real],
    st: Rk4Stage,
) {
    let n = s.x.len();
    assert!(base.x.len() == n && acc.x.len() == n && im.len() == n && f.fx.len() == n);
    assert!(f.fy.len() == n && f.fz.len() == n);
    let (sp, bp, ap) = (state_ptrs_mut(s), state_ptrs(base), state_ptrs_mut(acc));
    assert!([&base.y, &base.z, &base.vx, &base.vy, &base.vz]
        .iter()
        .all(|a| a.len() == n));
    let fp = [f.fx.as_ptr(), f.fy.as_ptr(), f.fz.as_ptr()];
    // SAFETY (both loops): every array has n values (asserted), i + LANES ≤ n.
    let at = |i: usize, wh: V| unsafe {
        let m = V::load(im.as_ptr().add(i));
        // Written out: `array::map` is not always inlined into the target_feature kernels.
        let slope = [
            V::load(sp[3].add(i)),
            V::load(sp[4].add(i)),
            V::load(sp[5].add(i)),
            V::load(fp[0].add(i)) * m,
            V::load(fp[1].add(i)) * m,
            V::load(fp[2].add(i)) * m,
        ];
        for k in 0..6 {
            let a0 = if st.first {
                V::splat(0.0)
            } else {
                V::load(ap[k].add(i))
            };
            (a0 + wh * slope[k]).store(ap[k].add(i));
        }
        if let Some(c) = st.next {
            let c = V::splat(c);
            for k in 0..6 {
                (V::load(bp[k].add(i)) + c * slope[k]).store(sp[k].add(i));
            }
        }
    };
    let mut i = 0;
    while i + V::LANES <= n {
        at(i, V::splat(st.wh));
        i += V::LANES;
    }
    let tail = |i: usize| unsafe {
        let m = *im.as_ptr().add(i);
        let slope = [
            *sp[3].add(i),
            *sp[4].add(i),
            *sp[5].add(i),
            *fp[0].add(i) * m,
            *fp[1].add(i) * m,
            *fp[2].add(i) * m,
        ];
        for k in 0..6 {
            let a0 = if st.first { 0.0 } else { *ap[k].add(i) };
            *ap[k].add(i) = a0 + st.wh * slope[k];
        }
        if let Some(c) = st.next {
            for k in 0..6 {
                *sp[k].add(i) = *bp[k].add(i) + c * slope[k];
            }
        }
    };
    while i < n {
        tail(i);
        i += 1;
    }
}

#[inline(always)]
fn rk4_finish_with<V: Vector>(
    s: &mut crate::sim::State,
    base: &crate::sim::State,
    acc: &crate::sim::State,
) {
    let n = s.x.len();
    let (sp, bp, ap) = (state_ptrs_mut(s), state_ptrs(base), state_ptrs(acc));
    for a in [base, acc] {
        assert!([&a.x, &a.y, &a.z, &a.vx, &a.vy, &a.vz]
            .iter()
            .all(|v| v.len() == n));
    }
    let mut i = 0;
    while i + V::LANES <= n {
        for k in 0..6 {
            // SAFETY: every array has n values (asserted), i + LANES ≤ n.
            unsafe { (V::load(bp[k].add(i)) + V::load(ap[k].add(i))).store(sp[k].add(i)) };
        }
        i += V::LANES;
    }
    while i < n {
        for k in 0..6 {
            // SAFETY: as above, one value.
            unsafe { *sp[k].add(i) = *bp[k].add(i) + *ap[k].add(i) };
        }
        i += 1;
    }
}

crate::sim::simd::simd_dispatch! {
    /// Run one block's sweep on the instruction set `isa`.
    pub(crate) fn sweep(job: &Job<'_>, out: &mut Block<'_>) -> Counts => sweep_with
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
    // Scratch slot of spring p: p − lo + halo (the halo sits before the block).
    let base = halo(job.max_offset);
    for (fi, fam) in job.families.iter().enumerate() {
        let start = lo.saturating_sub(fam.offset);
        let end = lo.min(fam.len());
        if start < end {
            family_range::<V>(job, fam, out, fi * 3 * stride, base, start, end);
        }
    }
    let mut counts = Counts {
        tested: 0,
        culled: (job.caps_total - job.caps.len()) as u64 * (hi - lo) as u64,
    };
    // A run at a time (springs, gather, then contacts) while its particles are still in L1.
    // The springs go family by family over the whole run: a call per tile had the loop's
    // set-up (a dozen pointers) for two vectors.
    let mut r0 = lo;
    while r0 < hi {
        let r1 = (r0 + RUN).min(hi);
        run_springs::<V>(job, out, stride, r0, r1);
        run_contacts::<V>(job, out, r0, r1, &mut counts);
        r0 = r1;
    }
    counts
}

/// Spring and external forces of particles `r0..r1`. Every spring a particle's gather reads
/// is written first: springs `p − o < p` are from this run or an earlier one (or the halo).
#[inline(always)]
fn run_springs<V: Vector>(job: &Job<'_>, out: &mut Block<'_>, stride: usize, r0: usize, r1: usize) {
    let base = halo(job.max_offset);
    for (fi, fam) in job.families.iter().enumerate() {
        let end = r1.min(fam.len());
        if r0 < end {
            family_range::<V>(job, fam, out, fi * 3 * stride, base, r0, end);
        }
    }
    let mut p = r0;
    while p + V::LANES <= r1 {
        gather::<V>(job, out, stride, p);
        p += V::LANES;
    }
    while p < r1 {
        gather::<Scalar>(job, out, stride, p);
        p += 1;
    }
}

/// Per-spring forces of family `fam` for springs `start..end` into its scratch at `off`.
#[inline(always)]
fn family_range<V: Vector>(
    job: &Job<'_>,
    fam: &SweepFamily,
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
    fam: &SweepFamily,
    t: *mut Real,
    off: usize,
    stride: usize,
    slot: usize,
    p: usize,
) {
    let o = fam.offset;
    let ld = |a: &[Real], i: usize| unsafe { V::load(a.as_ptr().add(i)) };
    let dx = ld(job.state.x, p + o) - ld(job.state.x, p);
    let dy = ld(job.state.y, p + o) - ld(job.state.y, p);
    let dz = ld(job.state.z, p + o) - ld(job.state.z, p);
    let l = (dx * dx + dy * dy + dz * dz).sqrt();
    let inv = V::splat(1.0) / l.max(V::splat(MIN_SPRING_LENGTH));
    let dv = (ld(job.state.vx, p + o) - ld(job.state.vx, p)) * dx
        + (ld(job.state.vy, p + o) - ld(job.state.vy, p)) * dy
        + (ld(job.state.vz, p + o) - ld(job.state.vz, p)) * dz;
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
    let base = halo(job.max_offset);
    assert!(p + V::LANES <= lo + out.fx.len());
    let ld = |a: &[Real], i: usize| unsafe { V::load(a.as_ptr().add(i)) };
    let g = job.gravity;
    let (m, a) = (ld(job.mass, p), ld(job.area, p));
    let drag = V::splat(job.drag);
    let mut fx = m * V::splat(g[0]) + a * (V::splat(job.wind[0]) - drag * ld(job.state.vx, p));
    let mut fy = m * V::splat(g[1]) + a * (V::splat(job.wind[1]) - drag * ld(job.state.vy, p));
    let mut fz = m * V::splat(g[2]) - a * drag * ld(job.state.vz, p);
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

/// Contacts of particles `r0..r1` (whole tiles), capsule by capsule, against the tiles whose
/// boxes meet the capsule's. Each particle's contacts are summed in capsule order, as a
/// tile-by-tile pass would; packed lanes ([`Pack`]) get the same arithmetic as in place.
#[inline(always)]
fn run_contacts<V: Vector>(
    job: &Job<'_>,
    out: &mut Block<'_>,
    r0: usize,
    r1: usize,
    counts: &mut Counts,
) {
    let caps = job.caps;
    if caps.is_empty() {
        // No capsule is active: the tiles' boxes would be built for nothing.
        return;
    }
    let mut boxes = [([0.0; 3], [0.0; 3]); RUN / TILE];
    let tiles = (r1 - r0).div_ceil(TILE);
    for (k, b) in boxes[..tiles].iter_mut().enumerate() {
        let t0 = r0 + k * TILE;
        *b = if job.broad_phase {
            tile_box::<V>(job, t0, (t0 + TILE).min(r1))
        } else {
            ([Real::NEG_INFINITY; 3], [Real::INFINITY; 3])
        };
    }
    // Capsules 64 at a time: bit c − g0 of meets[k] when capsule c's box meets tile k's.
    for g0 in (0..caps.len()).step_by(64) {
        let g1 = (g0 + 64).min(caps.len());
        let mut meets = [0u64; RUN / TILE];
        for k in 0..tiles {
            meets[k] = capsules_meeting::<V>(caps, &boxes[k], g0, g1);
            let (hit, len) = (
                meets[k].count_ones() as u64,
                (TILE.min(r1 - r0 - k * TILE)) as u64,
            );
            counts.tested += hit * len;
            counts.culled += ((g1 - g0) as u64 - hit) * len;
        }
        for c in g0..g1 {
            let bit = 1u64 << (c - g0);
            if meets[..tiles].iter().all(|m| m & bit == 0) {
                continue;
            }
            let (va, vb) = caps.vel[c];
            let cap = CapsuleConsts::<V>::new(&caps.frames[c], va, vb, &job.law);
            let mut pack = Pack::default();
            for k in (0..tiles).filter(|&k| meets[k] & bit != 0) {
                let t0 = r0 + k * TILE;
                pack_near::<V>(job, out, &cap, &mut pack, t0, (t0 + TILE).min(r1));
            }
            pack.flush::<V>(job, out, &cap);
        }
    }
}

/// Bit `c − g0` set for each capsule `c` in `g0..g1` (`g0` a multiple of 64) whose box meets
/// `b`, `LANES` capsules a test (the set's boxes are padded to whole vectors).
#[inline(always)]
fn capsules_meeting<V: Vector>(
    caps: &CapsuleSet,
    b: &([Real; 3], [Real; 3]),
    g0: usize,
    g1: usize,
) -> u64 {
    let (lo_v, hi_v) = (b.0.map(V::splat), b.1.map(V::splat));
    let mut bits = 0u64;
    let mut c0 = g0;
    while c0 < g1 {
        let ld = |a: &[Real]| {
            assert!(c0 + V::LANES <= a.len());
            // SAFETY: asserted.
            unsafe { V::load(a.as_ptr().add(c0)) }
        };
        let mut meet = <V::M as Mask>::splat(true);
        for k in 0..3 {
            meet = meet & lo_v[k].le(ld(&caps.hi[k])) & ld(&caps.lo[k]).le(hi_v[k]);
        }
        let m = (g1 - c0).min(V::LANES);
        bits |= ((meet.bits() & (u32::MAX >> (32 - m))) as u64) << (c0 - g0);
        c0 += V::LANES;
    }
    bits
}

/// Pushes the lanes of particles `t0..t1` within reach of `cap` onto `pack` (evaluated
/// whenever it fills).
#[inline(always)]
fn pack_near<V: Vector>(
    job: &Job<'_>,
    out: &mut Block<'_>,
    cap: &CapsuleConsts<V>,
    pack: &mut Pack,
    t0: usize,
    t1: usize,
) {
    let mut p = t0;
    while p < t1 {
        let m = (t1 - p).min(V::LANES);
        let pos = if m == V::LANES {
            // SAFETY: p + LANES ≤ t1 ≤ n.
            let ld = |a: &[Real]| unsafe { V::load(a.as_ptr().add(p)) };
            [ld(job.state.x), ld(job.state.y), ld(job.state.z)]
        } else {
            // The tile's remainder (only the last tile of a garment): padded far away.
            let ld = |a: &[Real]| V::load_partial(&a[p..t1], FAR);
            [ld(job.state.x), ld(job.state.y), ld(job.state.z)]
        };
        let near = cap.near(pos);
        let mut bits = near.bits() & (u32::MAX >> (32 - m));
        if m == V::LANES && bits.count_ones() as usize * PACK_BELOW > V::LANES {
            // Many lanes within reach: evaluated in place, packing would cost more.
            // SAFETY: p + LANES ≤ t1 ≤ n.
            let ld = |a: &[Real]| unsafe { V::load(a.as_ptr().add(p)) };
            let vel = [ld(job.state.vx), ld(job.state.vy), ld(job.state.vz)];
            let r = cap.force(pos, vel, ld(job.damping), ld(job.m_over_dt), near);
            add_masked::<V>(out, p - out.lo, r);
            bits = 0;
        }
        while bits != 0 {
            pack.idx[pack.n] = p + bits.trailing_zeros() as usize;
            pack.n += 1;
            bits &= bits - 1;
            if pack.n == V::LANES {
                pack.flush::<V>(job, out, cap);
            }
        }
        p += m;
    }
}

/// A vector with at most `LANES / PACK_BELOW` lanes within reach of a capsule has them packed;
/// one with more is evaluated in place (a packed lane costs about a sixth of a vector's force).
const PACK_BELOW: usize = 4;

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

/// Particles within reach of one capsule, waiting for a whole vector.
#[derive(Default)]
struct Pack {
    idx: [usize; MAX_LANES],
    n: usize,
}

impl Pack {
    /// The contact force of `cap` on the packed particles, added to their forces (lanes past
    /// `n` are padding far away, within reach of nothing).
    #[inline(always)]
    fn flush<V: Vector>(&mut self, job: &Job<'_>, out: &mut Block<'_>, cap: &CapsuleConsts<V>) {
        let n = self.n;
        if n == 0 {
            return;
        }
        let idx = &self.idx[..n];
        let ld = |a: &[Real], pad: Real| gather_lanes::<V>(a, idx, pad);
        let s = &job.state;
        let pos = [ld(s.x, FAR), ld(s.y, FAR), ld(s.z, FAR)];
        let vel = [ld(s.vx, 0.0), ld(s.vy, 0.0), ld(s.vz, 0.0)];
        let near = cap.near(pos);
        let r = cap.force(pos, vel, ld(job.damping, 0.0), ld(job.m_over_dt, 0.0), near);
        let mut res = [[0.0; MAX_LANES]; 4];
        for (k, v) in [r.f[0], r.f[1], r.f[2], r.pen].into_iter().enumerate() {
            // SAFETY: each row holds MAX_LANES ≥ LANES values.
            unsafe { v.store(res[k].as_mut_ptr()) };
        }
        let touching = r.touching.bits();
        let lo = out.lo;
        for (lane, &i) in idx.iter().enumerate() {
            let p = i - lo;
            // What `add_masked` does in place, one lane at a time.
            let r = ContactResult::<Scalar> {
                f: [0, 1, 2].map(|k| Scalar(res[k][lane])),
                pen: Scalar(res[3][lane]),
                touching: touching & (1 << lane) != 0,
            };
            let f = [Scalar(out.fx[p]), Scalar(out.fy[p]), Scalar(out.fz[p])];
            let (nx, ny, nz, np) = combine::<Scalar>(r, f, Scalar(out.pen[p]));
            (out.fx[p], out.fy[p], out.fz[p], out.pen[p]) = (nx.0, ny.0, nz.0, np.0);
        }
        self.n = 0;
    }
}

/// `a[idx[k]]` in lane k, `pad` past `idx` (a function, not a closure: a closure is not
/// always inlined into the `target_feature` kernel, and its vector load then becomes a call).
#[inline(always)]
fn gather_lanes<V: Vector>(a: &[Real], idx: &[usize], pad: Real) -> V {
    let mut v = [pad; MAX_LANES];
    for (d, &i) in v.iter_mut().zip(idx) {
        *d = a[i];
    }
    // SAFETY: `v` holds MAX_LANES ≥ LANES values.
    unsafe { V::load(v.as_ptr()) }
}

/// Bounding box of particles `t0..t1`.
#[inline(always)]
fn tile_box<V: Vector>(job: &Job<'_>, t0: usize, t1: usize) -> ([Real; 3], [Real; 3]) {
    let mut lo = [Real::INFINITY; 3];
    let mut hi = [Real::NEG_INFINITY; 3];
    for (k, a) in [job.state.x, job.state.y, job.state.z]
        .into_iter()
        .enumerate()
    {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::contact::point_capsule;
    use crate::sim::simd::Isa;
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

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        use crate::sim::Integrator::{FastImplicit, FbEuler, ImplicitEuler, Rk4};
        for integrator in [FbEuler, Rk4, ImplicitEuler, FastImplicit] {
            let runs: Vec<(Isa, Vec<u32>)> = crate::sim::simd::isas()
                .into_iter()
                .map(|isa| {
                    let mut sim = skirt(SimParams {
                        integrator,
                        ..Default::default()
                    });
                    sim.isa = isa;
                    dance(&mut sim, 20);
                    // The contact code ran (fast_implicit finds its own candidate pairs).
                    let pairs = match integrator {
                        FastImplicit => sim.solver_stats().contact_updates,
                        _ => sim.last_report().pairs_tested,
                    };
                    assert!(pairs > 0, "{integrator:?}: no contact");
                    (isa, bits(&sim))
                })
                .collect();
            for (isa, b) in &runs[1..] {
                let differ = b.iter().zip(&runs[0].1).filter(|(a, b)| a != b).count();
                assert!(
                    differ == 0,
                    "{integrator:?} {isa:?}: {differ} values differ from the scalar kernels"
                );
            }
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
        let runs: Vec<Vec<u32>> = crate::sim::simd::isas()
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

    /// The sweep's springs of a buckling garment against the formula (`reference_springs`)
    /// (no body, no self-collision: external forces and springs only).
    #[test]
    #[allow(clippy::needless_range_loop)] // Particle i indexes several arrays.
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
        let mut r = [vec![0.0f64; n], vec![0.0f64; n], vec![0.0f64; n]];
        for i in 0..n {
            let (m, a, d) = (sim.mass[i], sim.cloth().area[i], p.cloth.air_drag);
            r[0][i] = (m * p.gravity[0] - a * d * s.vx[i]) as f64;
            r[1][i] = (m * p.gravity[1] - a * d * s.vy[i]) as f64;
            r[2][i] = (m * p.gravity[2] - a * d * s.vz[i]) as f64;
        }
        // The f32 sum of opposing spring forces rounds at the largest one's scale.
        let scale = reference_springs(&sim.cloth().springs, &s, &mut r);
        let f = &sim.forces;
        for i in 0..n {
            for (a, b) in [(f.fx[i], r[0][i]), (f.fy[i], r[1][i]), (f.fz[i], r[2][i])] {
                assert!(
                    (a as f64 - b).abs() <= 1e-5 * scale,
                    "particle {i}: {a} vs {b} (largest spring force {scale})"
                );
            }
        }
    }

    #[test]
    fn any_block_split_gives_the_same_bits() {
        let run = |threads: usize| {
            let mut sim = skirt(SimParams {
                threads,
                ..Default::default()
            });
            // 960 particles: 1, 2 or 3 blocks of whole tiles, each with a halo, each block
            // on its own thread (`sim::team`).
            sim.set_min_block(32);
            assert_eq!(sim.force_threads(), threads);
            dance(&mut sim, 20);
            bits(&sim)
        };
        let one = run(1);
        assert!(one == run(2), "two blocks differ from one");
        assert!(one == run(3), "three blocks differ from one");
        assert!(run(3) == run(3), "three blocks differ run to run");
    }

    #[test]
    fn the_projections_fresh_filter_changes_no_bit() {
        let run = |fresh: bool| {
            let mut p = SimParams::default();
            p.collision.projection = true;
            let mut sim = skirt(p);
            let mut projected = 0;
            let d = HulaDancer::default();
            for k in 1..=40 {
                // What apply_params chose, or the filter off (the sweep then writes the
                // frame's penetration directly, as with the other integrators).
                sim.fresh_pen = fresh;
                let r = sim.step_frame(&d.pose_at(k as f64 / 60.0), 1.0 / 60.0);
                projected += r.unwrap().projected;
            }
            (bits(&sim), sim.penetration().to_vec(), projected)
        };
        let (with, without) = (run(true), run(false));
        assert!(with.2 > 0, "the dance must project particles");
        assert!(with == without, "the fresh filter changed the result");
    }

    /// A capsule's end velocity in a frame is its end's displacement over the frame divided by
    /// the frame's length (the capsules move linearly within a frame). With the projection on,
    /// the last placement of a frame is at its end, so two frames' last placements give the
    /// displacement.
    #[test]
    fn capsule_velocities_are_the_frames_displacement_over_its_length() {
        let d = HulaDancer::default();
        let dt = 1.0 / 60.0;
        let mut p = SimParams::default();
        p.collision.projection = true;
        let mut sim = skirt(p);
        dance(&mut sim, 20);
        let before = sim.cap_frames.clone();
        let active = sim.active_capsules().to_vec();
        sim.step_frame(&d.pose_at(21.0 / 60.0), dt).unwrap();
        let (mut checked, mut fastest) = (0, 0.0 as Real);
        for c in 0..before.len() {
            let (f0, f1) = (&before[c], &sim.cap_frames[c]);
            // A capsule placed in both frames, not collapsed to a sphere at either.
            if !(active[c] && sim.active_capsules()[c] && f0.len > 0.0 && f1.len > 0.0) {
                continue;
            }
            let (va, vb) = sim.cap_vel[c];
            for (v, e0, e1) in [(va, f0.a, f1.a), (vb, f0.b, f1.b)] {
                for k in 0..3 {
                    let want = (e1[k] - e0[k]) / dt as Real;
                    fastest = fastest.max(want.abs());
                    assert!(
                        (v[k] - want).abs() <= 1e-4 * want.abs() + 2e-5,
                        "capsule {c} axis {k}: {} against {want} m/s",
                        v[k]
                    );
                }
            }
            checked += 1;
        }
        assert!(checked > 10, "only {checked} capsules checked");
        assert!(fastest > 0.02, "the body hardly moved: {fastest} m/s");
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

    /// Every spring of the garment by its formula, in f64: `(k (L − L0) + c (Δv·d̂)) d̂` on p,
    /// the opposite on q, with L rounded as the kernel rounds it. Returns the largest single
    /// spring force: the scale at which the kernel's f32 sum of opposing springs rounds.
    fn reference_springs(sp: &Springs, s: &crate::sim::State, f: &mut [Vec<f64>; 3]) -> f64 {
        let mut largest = 0.0f64;
        // `comp`: the factor on k below the rest length (springs module docs).
        sp.for_each(|spring| {
            let (p, q, k, c, rest, comp) = (
                spring.i,
                spring.j,
                spring.k,
                spring.c,
                spring.rest,
                spring.compression,
            );
            let d32 = [s.x[q] - s.x[p], s.y[q] - s.y[p], s.z[q] - s.z[p]];
            let d = d32.map(|a| a as f64);
            // The length as the kernel rounds it (f32 differences, sum and sqrt, in this
            // order): a stiff spring near its rest length turns one ulp of L into a force of
            // k·ε·L, and picks the law by the sign of L − L0.
            let l32 = (d32[0] * d32[0] + d32[1] * d32[1] + d32[2] * d32[2]).sqrt();
            let l = l32 as f64;
            if l < 1e-9 {
                return;
            }
            let dv = [s.vx[q] - s.vx[p], s.vy[q] - s.vy[p], s.vz[q] - s.vz[p]];
            let vn = (0..3).map(|a| dv[a] as f64 * d[a]).sum::<f64>() / l;
            let stretch = l - rest as f64;
            let k = if stretch < 0.0 { k * comp } else { k } as f64;
            let m = (k * stretch + c as f64 * vn) / l;
            largest = largest.max((m * l).abs());
            for a in 0..3 {
                f[a][p] += m * d[a];
                f[a][q] -= m * d[a];
            }
        });
        largest
    }

    /// The sweep against the plain pieces it fuses, written here: external forces, every spring
    /// by its formula, and every active capsule's contact from the scalar geometry
    /// (`point_capsule`, itself tested against parry3d and a union of balls) and the penalty law
    /// `k·pen − c·min(v_n, 0)` with capped Coulomb friction, summed in another order.
    #[test]
    #[allow(clippy::needless_range_loop)] // Particle i indexes several arrays.
    fn sweep_matches_the_plain_reference() {
        let mut sim = skirt(SimParams::default());
        dance(&mut sim, 30);
        let time = sim.time();
        sim.evaluate_forces(time);
        let n = sim.particle_count();
        let (p, s) = (*sim.params(), sim.state().clone());
        let mut f = [vec![0.0f64; n], vec![0.0f64; n], vec![0.0f64; n]];
        let gust = p.wind.strength
            * (std::f64::consts::TAU * p.wind.frequency as f64 * time + p.wind.phase as f64).sin()
                as Real;
        let h = sim.last_report().dt;
        let mut contacts = 0;
        for i in 0..n {
            let (m, a, d) = (sim.mass[i], sim.cloth().area[i], p.cloth.air_drag);
            f[0][i] = (m * p.gravity[0] + a * (gust * p.wind.direction.cos() - d * s.vx[i])) as f64;
            f[1][i] = (m * p.gravity[1] + a * (gust * p.wind.direction.sin() - d * s.vy[i])) as f64;
            f[2][i] = (m * p.gravity[2] - a * d * s.vz[i]) as f64;
        }
        let _ = reference_springs(&sim.cloth().springs, &s, &mut f);
        let (k, mu, skin) = (
            p.collision.stiffness as f64,
            p.collision.friction as f64,
            p.collision.thickness,
        );
        for (c, frame) in sim.cap_frames.iter().enumerate() {
            if !sim.active_capsules()[c] {
                continue;
            }
            let (va, vb) = sim.cap_vel[c];
            for i in 0..n {
                let pc = point_capsule(frame, [s.x[i], s.y[i], s.z[i]]);
                let pen = (skin - pc.distance).max(0.0) as f64;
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
                let v = [s.vx[i], s.vy[i], s.vz[i]];
                let vrel = [0, 1, 2].map(|k| (v[k] - (va[k] + at * (vb[k] - va[k]))) as f64);
                let nrm = pc.normal.map(|a| a as f64);
                let m = sim.mass[i] as f64;
                let damp = 2.0 * p.collision.damping as f64 * (k * m).sqrt();
                let vn: f64 = (0..3).map(|a| vrel[a] * nrm[a]).sum();
                let fnm = (k * pen - damp * vn.min(0.0)).max(0.0);
                let vt = [0, 1, 2].map(|a| vrel[a] - vn * nrm[a]);
                let vtn = (vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2]).sqrt();
                let ft = (mu * fnm).min(m / h as f64 * vtn) / vtn.max(1e-12);
                for a in 0..3 {
                    f[a][i] += fnm * nrm[a] - ft * vt[a];
                }
            }
        }
        assert!(
            contacts > 10,
            "the dancing skirt touches the body ({contacts})"
        );
        let scale = f.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        let got = &sim.forces;
        for i in 0..n {
            for (a, b) in [
                (got.fx[i], f[0][i]),
                (got.fy[i], f[1][i]),
                (got.fz[i], f[2][i]),
            ] {
                assert!(
                    (a as f64 - b).abs() <= 1e-5 * scale,
                    "particle {i}: {a} vs reference {b} (scale {scale})"
                );
            }
        }
    }
}
