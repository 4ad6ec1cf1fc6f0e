//! Self-collision: particle–particle penalty contact found with a spatial hash.
//!
//! Two particles closer than the contact distance `d` (`cloth.self_distance`, the thickness the
//! cloth keeps between its own layers) push apart with the body contact's law: `k·(d − r)` along
//! the line between them, plus a normal dashpot (damping ratio on the pair's reduced mass) that
//! only resists approach. Pairs that already interact through springs (same piece, within two
//! grid steps, the stencil of every spring family, across a tube's seam too) are left out, so
//! the rest shape carries no self-contact force however fine the mesh.
//!
//! The broad phase is a hash grid (Teschner et al. 2003, "Optimized Spatial Hashing for Collision
//! Detection of Deformable Objects"; the counting-sort layout of Müller's "Ten Minute Physics"
//! notes): every particle goes into its cell's bucket, and a particle's partners can only be in
//! the 27 cells around it. A bucket may hold particles of other cells that hash alike; a partner
//! counts only when its own cell is the one searched, so no pair is found twice. The positions
//! are copied in bucket order, so a bucket's candidates are tested 16 at a time (AVX-512; 8 on
//! AVX2) from consecutive memory.
//!
//! Two Verlet lists, so that neither the grid nor the wide list is searched every force
//! evaluation: the grid lists the pairs closer than `d + skin` (skin = `d`), and a near list
//! keeps those of them closer than `d + near` (near = `0.15·d`), the only pairs whose forces are
//! evaluated (a fifth of the wide list). The near list is refreshed from the wide one when some
//! particle has moved more than `near/2`; at a refresh, the wide list is rebuilt from the grid
//! first if some particle has moved more than `(skin − near)/2` since it was built (so it stays
//! complete until the next refresh, when the near list has used up at most `near` more).
//! Displacements are measured relative to the garment's common motion (the centre of all
//! displacements), so no pair can come within `d` unlisted and a dancer's jump does not rebuild
//! them. Buffers are sized when the garment is built (the lists hold up to
//! [`PAIRS_PER_PARTICLE`] pairs a particle; pairs past that are counted as `overflow`, never
//! allocated): a step allocates nothing. The pass is serial, its pairs in the same order on
//! every instruction set, so results are deterministic and the same on every CPU.
//!
//! Limits: particles are spheres, not triangles. A particle can slip through a cell of the
//! other layer whose half-diagonal is larger than `d`; keep the particle spacing where the cloth
//! hangs below about `1.4·d` (the default pāʻū: 48 columns gathered to 2.0–3.4 cm around, rows
//! 2.9 cm apart, `d` = 2.5 cm). There is no friction between layers.

use parry3d::math::Point;
use parry3d::query::PointQueryWithLocation;
use parry3d::shape::{Triangle, TrianglePointLocation};

use crate::sim::garment::Cloth;
use crate::sim::simd::{Isa, Vector};
use crate::sim::Real;

mod layer_contact;
pub use layer_contact::{LayerContact, LayerCount, LayerLaw};

/// `cloth.self_collision`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SelfCollision {
    /// On for garments of several pieces (layers, leaves), off for a single tube or sheet.
    Auto,
    /// Always on.
    On,
    /// Always off.
    Off,
}

impl SelfCollision {
    /// Every choice.
    pub const ALL: [SelfCollision; 3] =
        [SelfCollision::Auto, SelfCollision::On, SelfCollision::Off];

    /// The parameter value.
    pub const fn name(self) -> &'static str {
        match self {
            SelfCollision::Auto => "auto",
            SelfCollision::On => "on",
            SelfCollision::Off => "off",
        }
    }

    /// Parses a parameter value.
    pub fn from_name(s: &str) -> Option<SelfCollision> {
        SelfCollision::ALL.into_iter().find(|c| c.name() == s)
    }

    /// Whether self-collision runs for `cloth`.
    pub fn enabled_for(self, cloth: &Cloth) -> bool {
        match self {
            SelfCollision::Auto => cloth.pieces > 1,
            SelfCollision::On => true,
            SelfCollision::Off => false,
        }
    }
}

/// Simultaneous self contacts a particle is assumed to carry in the stability bound (a particle
/// of one layer sits between up to four of the other's).
pub const CONTACTS_IN_BOUND: Real = 4.0;

/// The contact law of a pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SelfContactLaw {
    /// Contact distance `d`, m.
    pub distance: Real,
    /// Penalty stiffness, N/m.
    pub stiffness: Real,
    /// Normal damping ratio (of `2√(k μ)`, μ the pair's reduced mass).
    pub damping: Real,
}

/// What a pass found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SelfContactCount {
    /// Candidate pairs whose distance was computed.
    pub pairs_tested: u64,
    /// Pairs closer than `d` (and not spring neighbours) that pushed apart.
    pub contacts: u64,
    /// Times the pair list was rebuilt from the hash grid.
    pub rebuilds: u64,
    /// Times the near list was refreshed from the pair list.
    pub refreshes: u64,
    /// Pairs within `d + skin` that did not fit in the list (0 unless the cloth is crumpled far
    /// beyond a garment's density).
    pub overflow: u64,
}

/// Room in the pair list, per particle (a particle between two layers has about eight partners
/// within `d + skin`).
pub const PAIRS_PER_PARTICLE: usize = 24;

/// Position of the padding after the bucket-sorted particles: too far to pair with any.
const FAR: Real = 1e30;

/// Skin of the pair list, as a fraction of the contact distance.
const SKIN: Real = 1.0;

/// Skin of the near list (the pairs the forces are evaluated on), as a fraction of the contact
/// distance. The list within `2d` holds about five times the pairs within `1.15 d`; 0.1–0.4 all
/// ran within 5 % of each other on the 3-layer pāʻū (README "Costumes"), 0.15 the fastest.
const NEAR_SKIN: Real = 0.15;

/// Buffers and topology of the hash grid.
#[derive(Clone, Debug)]
pub struct SelfContact {
    pair_i: Vec<u32>,
    pair_j: Vec<u32>,
    built_at: [Vec<Real>; 3],
    near_i: Vec<u32>,
    near_j: Vec<u32>,
    near_at: [Vec<Real>; 3],
    built: bool,
    built_law: SelfContactLaw,
    cell: Vec<[i32; 3]>,
    start: Vec<u32>,
    entries: Vec<u32>,
    /// Positions and cell keys in bucket order (`entries`), so a bucket's candidates are read
    /// from consecutive memory.
    sorted_x: [Vec<Real>; 3],
    sorted_key: Vec<u64>,
    mask: usize,
    isa: Isa,
    /// Grid rows of a tube piece (the around direction wraps), 0 for a sheet.
    wrap: usize,
    /// Each particle's piece and grid coordinates (piece, around, down).
    coords: Vec<[u16; 3]>,
}

/// The own cell and the 13 of the 26 neighbours that come after it in (x, y, z) order.
const HALF_NEIGHBOURHOOD: [[i32; 3]; 14] = [
    [0, 0, 0],
    [0, 0, 1],
    [0, 1, -1],
    [0, 1, 0],
    [0, 1, 1],
    [1, -1, -1],
    [1, -1, 0],
    [1, -1, 1],
    [1, 0, -1],
    [1, 0, 0],
    [1, 0, 1],
    [1, 1, -1],
    [1, 1, 0],
    [1, 1, 1],
];

/// Grid steps within which two particles of one piece share a spring.
const SPRING_REACH: usize = 2;

/// A cell's coordinates packed into one word (21 bits each: distinct for cells closer than
/// 2²¹ cells, far beyond any garment).
fn cell_key(c: [i32; 3]) -> u64 {
    let b = |v: i32| (v as u32 as u64) & 0x1f_ffff;
    (b(c[0]) << 42) | (b(c[1]) << 21) | b(c[2])
}

fn hash(c: [i32; 3], mask: usize) -> usize {
    let h = (c[0].wrapping_mul(92_837_111))
        ^ (c[1].wrapping_mul(689_287_499))
        ^ (c[2].wrapping_mul(283_923_481));
    (h as u32 as usize) & mask
}

impl SelfContact {
    /// Buffers for `cloth`.
    pub fn new(cloth: &Cloth) -> Self {
        let n = cloth.len();
        let table = (2 * n).next_power_of_two().max(16);
        let cap = PAIRS_PER_PARTICLE * n;
        SelfContact {
            pair_i: Vec::with_capacity(cap),
            pair_j: Vec::with_capacity(cap),
            built_at: std::array::from_fn(|_| vec![0.0; n]),
            near_i: Vec::with_capacity(cap),
            near_j: Vec::with_capacity(cap),
            near_at: std::array::from_fn(|_| vec![0.0; n]),
            built: false,
            built_law: SelfContactLaw {
                distance: 0.0,
                stiffness: 0.0,
                damping: 0.0,
            },
            cell: vec![[0; 3]; n],
            start: vec![0; table + 1],
            entries: vec![0; n],
            // Padded for full vector loads past the last bucket: too far to pair.
            sorted_x: std::array::from_fn(|_| vec![FAR; n + crate::sim::simd::MAX_LANES]),
            sorted_key: vec![0; n],
            mask: table - 1,
            isa: Isa::detect(),
            wrap: if cloth.wrap { cloth.rows } else { 0 },
            coords: (0..n)
                .map(|p| {
                    let (a, b) = cloth.grid_coords(p);
                    [(p / cloth.piece_len.max(1)) as u16, a as u16, b as u16]
                })
                .collect(),
        }
    }

    /// True when `i` and `j` share a spring stencil (same piece, within two grid steps).
    pub fn spring_neighbours(&self, i: usize, j: usize) -> bool {
        let (a, b) = (self.coords[i], self.coords[j]);
        if a[0] != b[0] {
            return false;
        }
        let mut da = (a[1] as isize - b[1] as isize).unsigned_abs();
        if self.wrap > 0 {
            da = da.min(self.wrap - da);
        }
        let db = (a[2] as isize - b[2] as isize).unsigned_abs();
        da <= SPRING_REACH && db <= SPRING_REACH
    }

    /// Add every self-contact force to `f`: the near list (refreshed from the pair list when a
    /// particle has moved half the near skin, the pair list rebuilt from the hash grid first when
    /// it could miss a pair before the next refresh) gives the candidates, in the pair list's
    /// order.
    pub fn accumulate(
        &mut self,
        law: &SelfContactLaw,
        x: [&[Real]; 3],
        v: [&[Real]; 3],
        mass: &[Real],
        f: [&mut [Real]; 3],
    ) -> SelfContactCount {
        let mut count = SelfContactCount::default();
        let (skin, near) = (SKIN * law.distance, NEAR_SKIN * law.distance);
        let stale = !self.built || self.built_law != *law;
        if stale || moved_more_than(self.isa, &self.near_at, x, 0.5 * near) {
            // Until the next refresh pairs move at most `near` more relative to each other, so
            // the pair list must have used at most `skin − near` of its skin by now.
            if stale || moved_more_than(self.isa, &self.built_at, x, 0.5 * (skin - near)) {
                count.overflow = self.rebuild(law, x, law.distance + skin);
                count.rebuilds = 1;
            }
            self.refresh_near(x, law.distance + near);
            count.refreshes = 1;
        }
        let [fx, fy, fz] = f;
        count.pairs_tested = self.near_i.len() as u64;
        for (&i, &j) in self.near_i.iter().zip(&self.near_j) {
            if pair_force(law, i as usize, j as usize, x, v, mass, [fx, fy, fz]) {
                count.contacts += 1;
            }
        }
        count
    }

    /// The near list: the listed pairs closer than `reach` (in list order), and where the
    /// particles were.
    #[inline(never)]
    fn refresh_near(&mut self, x: [&[Real]; 3], reach: Real) {
        self.near_i.clear();
        self.near_j.clear();
        let r2 = reach * reach;
        for (&i, &j) in self.pair_i.iter().zip(&self.pair_j) {
            let (i, j) = (i as usize, j as usize);
            let d = [x[0][j] - x[0][i], x[1][j] - x[1][i], x[2][j] - x[2][i]];
            if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < r2 {
                self.near_i.push(i as u32);
                self.near_j.push(j as u32);
            }
        }
        for (b, xk) in self.near_at.iter_mut().zip(x) {
            b.copy_from_slice(xk);
        }
    }

    /// The pairs closer than `reach` that share no spring, from the hash grid of cell `reach`;
    /// returns how many did not fit.
    #[inline(never)]
    fn rebuild(&mut self, law: &SelfContactLaw, x: [&[Real]; 3], reach: Real) -> u64 {
        self.sort_into_buckets(x, 1.0 / reach.max(1e-6));
        let overflow = find_pairs(self.isa, self, reach * reach);
        for (b, xk) in self.built_at.iter_mut().zip(x) {
            b.copy_from_slice(xk);
        }
        self.built = true;
        self.built_law = *law;
        overflow
    }

    /// Counting sort of the particles by the bucket of their cell (`inv` = 1 / cell size):
    /// `entries` lists them bucket by bucket, `start[h]..start[h + 1]` is bucket `h`'s range.
    fn sort_into_buckets(&mut self, x: [&[Real]; 3], inv: Real) {
        let n = self.entries.len();
        self.start.iter_mut().for_each(|s| *s = 0);
        for (i, cell) in self.cell.iter_mut().enumerate().take(n) {
            let c = [
                (x[0][i] * inv).floor() as i32,
                (x[1][i] * inv).floor() as i32,
                (x[2][i] * inv).floor() as i32,
            ];
            *cell = c;
            self.start[hash(c, self.mask)] += 1;
        }
        let mut sum = 0;
        for s in self.start.iter_mut() {
            sum += *s;
            *s = sum;
        }
        for i in 0..n {
            let h = hash(self.cell[i], self.mask);
            self.start[h] -= 1;
            self.entries[self.start[h] as usize] = i as u32;
        }
        for (e, &i) in self.entries.iter().enumerate() {
            let i = i as usize;
            for (s, xk) in self.sorted_x.iter_mut().zip(x) {
                s[e] = xk[i];
            }
            self.sorted_key[e] = cell_key(self.cell[i]);
        }
    }

    /// The listed pairs (every pair closer than the contact distance is among them).
    pub fn pairs(&self) -> (&[u32], &[u32]) {
        (&self.pair_i, &self.pair_j)
    }

    /// The same forces by testing every pair (the reference of the hash grid; O(n²)).
    pub fn accumulate_all_pairs(
        &self,
        law: &SelfContactLaw,
        x: [&[Real]; 3],
        v: [&[Real]; 3],
        mass: &[Real],
        f: [&mut [Real]; 3],
    ) -> SelfContactCount {
        let [fx, fy, fz] = f;
        let n = self.entries.len();
        let mut count = SelfContactCount::default();
        for i in 0..n {
            for j in i + 1..n {
                count.pairs_tested += 1;
                if !self.spring_neighbours(i, j) && pair_force(law, i, j, x, v, mass, [fx, fy, fz])
                {
                    count.contacts += 1;
                }
            }
        }
        count
    }
}

crate::sim::simd::simd_dispatch! {
    /// The pairs of `g`'s sorted particles closer than `√r2` that share no spring, into
    /// `g.pair_i` and `g.pair_j`; returns how many did not fit.
    fn find_pairs(g: &mut SelfContact, r2: Real) -> u64 => find_pairs_with
}

/// [`find_pairs`] on vectors `V`: a bucket's candidates `LANES` at a time, the pairs in the
/// same order on every instruction set.
#[inline(always)]
fn find_pairs_with<V: Vector>(g: &mut SelfContact, r2: Real) -> u64 {
    use crate::sim::simd::Mask;
    g.pair_i.clear();
    g.pair_j.clear();
    let (cap, mut overflow) = (g.pair_i.capacity(), 0);
    let n = g.entries.len();
    // Bounds of the unchecked loads below (a load may read the next buckets' particles or the
    // padding; their lanes are masked off).
    assert!(g.sorted_x.iter().all(|s| s.len() >= n + V::LANES) && g.start.len() == g.mask + 2);
    for ei in 0..n {
        let i = g.entries[ei] as usize;
        let ci = g.cell[i];
        let p: [V; 3] = std::array::from_fn(|k| V::splat(g.sorted_x[k][ei]));
        // The own cell (partners later in the bucket) and the 13 cells lexicographically
        // after it: every pair of neighbouring cells is searched from one side only.
        for (o, off) in HALF_NEIGHBOURHOOD.iter().enumerate() {
            let c = [ci[0] + off[0], ci[1] + off[1], ci[2] + off[2]];
            let (h, key) = (hash(c, g.mask), cell_key(c));
            let hi = g.start[h + 1] as usize;
            let mut e = if o == 0 { ei + 1 } else { g.start[h] as usize };
            while e < hi {
                // SAFETY: e < hi <= n, and the arrays hold n + LANES values.
                let q: [V; 3] =
                    std::array::from_fn(|k| unsafe { V::load(g.sorted_x[k].as_ptr().add(e)) });
                let d: [V; 3] = std::array::from_fn(|k| q[k] - p[k]);
                let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                let mut bits = d2.lt(V::splat(r2)).bits();
                if hi - e < V::LANES {
                    bits &= (1u32 << (hi - e)) - 1;
                }
                while bits != 0 {
                    let f = e + bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    let j = g.entries[f] as usize;
                    if g.sorted_key[f] != key || g.spring_neighbours(i, j) {
                        continue;
                    }
                    if g.pair_i.len() < cap {
                        g.pair_i.push(i as u32);
                        g.pair_j.push(j as u32);
                    } else {
                        overflow += 1;
                    }
                }
                e += V::LANES;
            }
        }
    }
    overflow
}

crate::sim::simd::simd_dispatch! {
    /// True when the particles may have moved more than `2·limit` relative to each other since
    /// they were at `at`. A pair's relative displacement is `(Δx_i − t) − (Δx_j − t)` for any
    /// common `t`, so it is at most `2·max |Δx − t|`; `t` is the centre of the displacements'
    /// box, so the whole garment moving with the dancer (a jump, a step) keeps the lists.
    fn moved_more_than(at: &[Vec<Real>; 3], x: [&[Real]; 3], limit: Real) -> bool
        => moved_more_than_with
}

/// [`moved_more_than`] on vectors `V` (the last particles one by one). Only exact operations
/// (differences, squares, comparisons) in the same order on every instruction set.
#[inline(always)]
fn moved_more_than_with<V: Vector>(at: &[Vec<Real>; 3], x: [&[Real]; 3], limit: Real) -> bool {
    let n = at[0].len();
    // Bounds of the unchecked loads below.
    assert!((0..3).all(|k| x[k].len() == n && at[k].len() == n));
    let body = n - n % V::LANES;
    let load = |a: &[Real], i: usize| unsafe { V::load(a.as_ptr().add(i)) };
    // Selects, not `f32::min`: a NaN is skipped either way.
    let lower = |d: Real, lo: Real| if d < lo { d } else { lo };
    let upper = |d: Real, hi: Real| if d > hi { d } else { hi };
    let mut centre = [0.0; 3];
    for k in 0..3 {
        let (mut lo, mut hi) = (V::splat(Real::INFINITY), V::splat(Real::NEG_INFINITY));
        for i in (0..body).step_by(V::LANES) {
            let d = load(x[k], i) - load(&at[k], i);
            (lo, hi) = (d.min(lo), d.max(hi));
        }
        let (mut lo, mut hi) = (lo.reduce_min(), hi.reduce_max());
        for i in body..n {
            let d = x[k][i] - at[k][i];
            (lo, hi) = (lower(d, lo), upper(d, hi));
        }
        centre[k] = 0.5 * (lo + hi);
    }
    let c = centre.map(V::splat);
    let mut worst = V::splat(0.0);
    for i in (0..body).step_by(V::LANES) {
        let d: [V; 3] = std::array::from_fn(|k| load(x[k], i) - load(&at[k], i) - c[k]);
        worst = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).max(worst);
    }
    let mut worst = worst.reduce_max();
    for i in body..n {
        let d: [Real; 3] = std::array::from_fn(|k| x[k][i] - at[k][i] - centre[k]);
        worst = upper(d[0] * d[0] + d[1] * d[1] + d[2] * d[2], worst);
    }
    // NaN positions count as moved (the rebuild then finds no pair; rollback follows).
    worst.is_nan() || centre.iter().any(|c| c.is_nan()) || worst > limit * limit
}

/// The penalty force of pair (i, j) (not spring neighbours), added to both; true when they
/// touch.
#[inline(always)]
fn pair_force(
    law: &SelfContactLaw,
    i: usize,
    j: usize,
    x: [&[Real]; 3],
    v: [&[Real]; 3],
    mass: &[Real],
    f: [&mut [Real]; 3],
) -> bool {
    let d = [x[0][j] - x[0][i], x[1][j] - x[1][i], x[2][j] - x[2][i]];
    let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    if r2 >= law.distance * law.distance {
        return false;
    }
    let (mi, mj) = (mass[i], mass[j]);
    if mi <= 0.0 && mj <= 0.0 {
        // Two pinned particles: nothing can move.
        return false;
    }
    let r = r2.sqrt();
    // Coincident particles get a fixed direction, so they separate instead of producing NaN.
    let nrm = if r > 1e-9 {
        [d[0] / r, d[1] / r, d[2] / r]
    } else {
        [0.0, 0.0, 1.0]
    };
    let mu = match (mi > 0.0, mj > 0.0) {
        (true, true) => mi * mj / (mi + mj),
        (true, false) => mi,
        _ => mj,
    };
    let vn =
        (v[0][j] - v[0][i]) * nrm[0] + (v[1][j] - v[1][i]) * nrm[1] + (v[2][j] - v[2][i]) * nrm[2];
    let c = 2.0 * law.damping * (law.stiffness * mu).sqrt();
    // Push apart by the overlap; damp approach only (a contact never pulls).
    let push = law.stiffness * (law.distance - r) - c * vn.min(0.0);
    let [fx, fy, fz] = f;
    fx[i] -= push * nrm[0];
    fy[i] -= push * nrm[1];
    fz[i] -= push * nrm[2];
    fx[j] += push * nrm[0];
    fy[j] += push * nrm[1];
    fz[j] += push * nrm[2];
    true
}

/// The widest hole in the fabric a particle of another layer could pass: half the longest edge
/// of a triangle of the pattern (the half-diagonal of a grid cell, the distance from its centre
/// to its corners), m. Contact between particles stops a particle crossing a cell only where it
/// comes within `d` of a corner, everywhere on the cell if this is below `d`.
pub fn widest_cell(cloth: &Cloth) -> Real {
    let p = &cloth.pattern;
    cloth
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| p[v as usize]);
            let e = |u: [Real; 3], v: [Real; 3]| norm(sub(u, v));
            0.5 * e(a, b).max(e(b, c)).max(e(c, a))
        })
        .fold(0.0, Real::max)
}

/// Layers need cells narrower than the contact distance (see [`widest_cell`]); garments
/// without layers are not checked (their self-contact keeps leaves or folds apart, with no
/// layer to cross).
pub fn check_cells(cloth: &Cloth, distance: Real) -> Result<(), String> {
    if cloth.layer_gap.is_none() {
        return Ok(());
    }
    let h = widest_cell(cloth);
    if h > distance {
        return Err(format!(
            "the fabric's cells reach {h:.4} m from their centre to their corners, more than \
             cloth.self_distance = {distance} m: a particle of one layer would slip through a \
             cell of the other; use more garment.columns (or garment.rows), less \
             garment.fullness, or a larger cloth.self_distance"
        ));
    }
    Ok(())
}

/// How far one layer lies outside another ([`layer_separation`]), measured both ways: the
/// outer layer's particles against the inner surface and the inner layer's against the outer
/// one (a fold of the inner layer pushed out through the outer is a crossing too).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayerSeparation {
    /// Smallest signed separation of a measured particle, m: an outer particle's distance
    /// outside the inner surface, or an inner particle's distance inside the outer surface
    /// (negative: on the wrong side, the layers crossed there).
    pub min_signed: Real,
    /// Measured particles on the wrong side.
    pub inside: usize,
    /// Particles measured, of both layers (those whose closest point on the other layer is
    /// not on its open edge).
    pub measured: usize,
}

/// Signed distance of every free particle of piece `outer` to the surface (triangles) of
/// piece `inner`, positive on the outer side (away from the anchor's vertical axis, judged on
/// the rest shape, so either triangle winding works). The sign comes from angle-weighted pseudonormals
/// (Bærentzen & Aanæs 2005, "Signed distance computation using the angle weighted
/// pseudonormal"), so it is right whether the closest point is inside a triangle, on an edge
/// or at a vertex of a folded surface. A particle whose closest point is on the inner layer's
/// open edge (waist or hem row) has no side and is not measured. Independent of the contact
/// pass (triangles, not particle spheres), for tests and studies; it allocates.
pub fn layer_separation(
    cloth: &Cloth,
    x: [&[Real]; 3],
    inner: usize,
    outer: usize,
) -> LayerSeparation {
    let mut out = LayerSeparation {
        min_signed: Real::MAX,
        inside: 0,
        measured: 0,
    };
    for d in layer_crossing_distances(cloth, x, inner, outer)
        .into_iter()
        .flatten()
    {
        out.measured += 1;
        out.min_signed = out.min_signed.min(d);
        out.inside += (d < 0.0) as usize;
    }
    out
}

/// Both ways of [`layer_separation`], per particle: piece `outer`'s particles (in order) by
/// [`layer_signed_distances`], then piece `inner`'s, each the negated signed distance to the
/// outer surface (positive inside it, where it belongs).
pub fn layer_crossing_distances(
    cloth: &Cloth,
    x: [&[Real]; 3],
    inner: usize,
    outer: usize,
) -> Vec<Option<Real>> {
    let mut d = layer_signed_distances(cloth, x, inner, outer);
    let inward = layer_signed_distances(cloth, x, outer, inner);
    d.extend(inward.into_iter().map(|v| v.map(|v| -v)));
    d
}

/// The signed distance of each particle of piece `outer` (in order) to piece `inner`'s
/// surface, `None` where not measured ([`layer_separation`] summarises it).
pub fn layer_signed_distances(
    cloth: &Cloth,
    x: [&[Real]; 3],
    inner: usize,
    outer: usize,
) -> Vec<Option<Real>> {
    let m = cloth.piece_len;
    let surface = LayerSurface::new(cloth, x, inner);
    (outer * m..(outer + 1) * m)
        .map(|p| {
            if cloth.pinned[p] {
                None
            } else {
                surface.signed_distance([x[0][p], x[1][p], x[2][p]])
            }
        })
        .collect()
}

/// A layered tube (a pāʻū's grid) with every particle on a vertical cylinder about the anchor's
/// axis: piece `k` at radius `radius[k]`, each particle at its grid column's angle, rows
/// `row_spacing` apart down from height 0. Exact shapes whose layer distances are known, for
/// tests and studies of the layer measures and passes; it allocates.
pub fn layers_on_cylinders(cloth: &Cloth, radius: &[Real], row_spacing: Real) -> [Vec<Real>; 3] {
    let around = cloth.rows;
    let mut x: [Vec<Real>; 3] = Default::default();
    for p in 0..cloth.len() {
        let (k, (a, d)) = (p / cloth.piece_len, cloth.grid_coords(p));
        let th = std::f32::consts::TAU * a as Real / around as Real;
        x[0].push(radius[k] * th.cos());
        x[1].push(radius[k] * th.sin());
        x[2].push(-row_spacing * d as Real);
    }
    x
}

/// Generalized winding number (Jacobson et al. 2013, "Robust inside-outside segmentation
/// using generalized winding numbers") of piece `inner`'s surface at each particle of piece
/// `outer` (in order), then of piece `outer`'s surface at each particle of `inner`. Of an open
/// tube it is not an integer, but it is smooth away from the surface and jumps by exactly 1
/// across it: between two close samples of a particle, a change by more than ½ means it went
/// through the other layer (a change of sign of the pseudonormal distance without one means
/// it did not: the closest point jumped to another sheet of a fold, or it went round a hem).
/// For studies; it allocates.
pub fn layer_winding_numbers(
    cloth: &Cloth,
    x: [&[Real]; 3],
    inner: usize,
    outer: usize,
) -> Vec<f64> {
    let m = cloth.piece_len;
    let surface = |k: usize| -> Vec<[[Real; 3]; 3]> {
        cloth
            .triangles
            .iter()
            .filter(|t| t[0] as usize / m == k)
            .map(|t| t.map(|v| [x[0][v as usize], x[1][v as usize], x[2][v as usize]]))
            .collect()
    };
    let winding = |tris: &[[[Real; 3]; 3]], p: usize| {
        let q = [x[0][p], x[1][p], x[2][p]];
        tris.iter().map(|t| solid_angle(t, q)).sum::<f64>() / (4.0 * std::f64::consts::PI)
    };
    let (si, so) = (surface(inner), surface(outer));
    let mut w: Vec<f64> = (outer * m..(outer + 1) * m)
        .map(|p| winding(&si, p))
        .collect();
    w.extend((inner * m..(inner + 1) * m).map(|p| winding(&so, p)));
    w
}

/// Signed solid angle of triangle `t` seen from `p` (Van Oosterom & Strackee 1983), in f64.
fn solid_angle(t: &[[Real; 3]; 3], p: [Real; 3]) -> f64 {
    let v = |i: usize| -> [f64; 3] { std::array::from_fn(|k| (t[i][k] - p[k]) as f64) };
    let (a, b, c) = (v(0), v(1), v(2));
    let d = |u: [f64; 3], w: [f64; 3]| u[0] * w[0] + u[1] * w[1] + u[2] * w[2];
    let n = |u: [f64; 3]| d(u, u).sqrt();
    let det = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
        + a[2] * (b[0] * c[1] - b[1] * c[0]);
    let den = n(a) * n(b) * n(c) + d(a, b) * n(c) + d(a, c) * n(b) + d(b, c) * n(a);
    2.0 * det.atan2(den)
}

type EdgeMap<T> = std::collections::HashMap<(usize, usize), T>;

/// One layer's triangles with their pseudonormals (Bærentzen & Aanæs 2005): faces, edges
/// (sum of the two faces), vertices (angle-weighted), and which of them lie on the open edge.
struct LayerSurface<'a> {
    x: [&'a [Real]; 3],
    tris: Vec<[usize; 3]>,
    fnorm: Vec<[Real; 3]>,
    vn: Vec<[Real; 3]>,
    en: EdgeMap<[Real; 3]>,
    edge_faces: EdgeMap<u8>,
    on_edge: Vec<bool>,
    /// +1 if the triangles face outward, −1 if inward.
    facing: Real,
}

impl<'a> LayerSurface<'a> {
    fn new(cloth: &Cloth, x: [&'a [Real]; 3], inner: usize) -> Self {
        let m = cloth.piece_len;
        let pos = |i: usize| [x[0][i], x[1][i], x[2][i]];
        let tris: Vec<[usize; 3]> = cloth
            .triangles
            .iter()
            .map(|t| t.map(|v| v as usize))
            .filter(|t| t[0] / m == inner)
            .collect();
        let mut vn = vec![[0.0 as Real; 3]; cloth.len()];
        let mut en: EdgeMap<[Real; 3]> = Default::default();
        let mut edge_faces: EdgeMap<u8> = Default::default();
        let fnorm: Vec<[Real; 3]> = tris
            .iter()
            .map(|t| {
                let n = cross(sub(pos(t[1]), pos(t[0])), sub(pos(t[2]), pos(t[0])));
                scale(n, 1.0 / norm(n).max(1e-20))
            })
            .collect();
        for (t, n) in tris.iter().zip(&fnorm) {
            for k in 0..3 {
                let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                let (u, v) = (sub(pos(b), pos(a)), sub(pos(c), pos(a)));
                let cos = dot(u, v) / (norm(u) * norm(v)).max(1e-20);
                let angle = cos.clamp(-1.0, 1.0).acos();
                vn[a] = add(vn[a], scale(*n, angle));
                let e = (a.min(b), a.max(b));
                let s = en.entry(e).or_insert([0.0; 3]);
                *s = add(*s, *n);
                *edge_faces.entry(e).or_insert(0) += 1;
            }
        }
        // The open edge: edges of one face and their vertices.
        let mut on_edge = vec![false; cloth.len()];
        for (&(a, b), &k) in &edge_faces {
            if k < 2 {
                on_edge[a] = true;
                on_edge[b] = true;
            }
        }
        // Which way the triangles face: outward is away from the anchor's vertical axis where
        // the garment was placed (its rest shape, in the anchor frame).
        let facing = layer_contact::piece_facing(cloth, inner);
        LayerSurface {
            x,
            tris,
            fnorm,
            vn,
            en,
            edge_faces,
            on_edge,
            facing,
        }
    }

    fn pos(&self, i: usize) -> [Real; 3] {
        [self.x[0][i], self.x[1][i], self.x[2][i]]
    }

    /// Signed distance of `q` to the surface (negative inside); None where the nearest
    /// feature is on the open edge (no side there).
    fn signed_distance(&self, q: [Real; 3]) -> Option<Real> {
        let qp = Point::new(q[0], q[1], q[2]);
        let pos = |i: usize| {
            let p = self.pos(i);
            Point::new(p[0], p[1], p[2])
        };
        let mut best: Option<(Real, Feature, [Real; 3])> = None;
        for (f, t) in self.tris.iter().enumerate() {
            let tri = Triangle::new(pos(t[0]), pos(t[1]), pos(t[2]));
            let (proj, loc) = tri.project_local_point_and_get_location(&qp, false);
            let d2 = (qp - proj.point).norm_squared();
            if best.as_ref().is_some_and(|b| d2 >= b.0) {
                continue;
            }
            // parry's edges: 0 = AB, 1 = BC, 2 = AC.
            let edge = |a: usize, b: usize| Feature::Edge(t[a].min(t[b]), t[a].max(t[b]));
            let feat = match loc {
                TrianglePointLocation::OnVertex(k) => Feature::Vertex(t[k as usize]),
                TrianglePointLocation::OnEdge(0, _) => edge(0, 1),
                TrianglePointLocation::OnEdge(1, _) => edge(1, 2),
                TrianglePointLocation::OnEdge(_, _) => edge(0, 2),
                _ => Feature::Face(f),
            };
            best = Some((d2, feat, proj.point.coords.into()));
        }
        let (d2, feature, nearest) = best?;
        let (normal, open) = match feature {
            Feature::Face(f) => (self.fnorm[f], false),
            Feature::Edge(a, b) => (self.en[&(a, b)], self.edge_faces[&(a, b)] < 2),
            Feature::Vertex(v) => (self.vn[v], self.on_edge[v]),
        };
        if open {
            return None;
        }
        let side = self.facing * dot(sub(q, nearest), normal);
        Some(d2.sqrt() * if side < 0.0 { -1.0 } else { 1.0 })
    }
}

#[derive(Clone, Copy, Debug)]
enum Feature {
    Face(usize),
    Edge(usize, usize),
    Vertex(usize),
}

fn sub(a: [Real; 3], b: [Real; 3]) -> [Real; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add(a: [Real; 3], b: [Real; 3]) -> [Real; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale(a: [Real; 3], s: Real) -> [Real; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn dot(a: [Real; 3], b: [Real; 3]) -> Real {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: [Real; 3]) -> Real {
    dot(a, a).sqrt()
}
fn cross(a: [Real; 3], b: [Real; 3]) -> [Real; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::garment::{GarmentSpec, PauSpec, SheetSpec, SkirtSpec, TiLeafSpec};

    #[test]
    fn auto_is_on_for_layers_and_leaves_only() {
        let build = |s: GarmentSpec| Cloth::build(&s).unwrap();
        let skirt = build(GarmentSpec::Skirt(SkirtSpec::default()));
        let one = build(GarmentSpec::Pau(PauSpec {
            layers: 1,
            ..Default::default()
        }));
        let two = build(GarmentSpec::Pau(PauSpec::default()));
        let leaves = build(GarmentSpec::TiLeaf(TiLeafSpec::default()));
        let sheet = build(GarmentSpec::Sheet(SheetSpec::hanging(4, 4, 1.0, 1.0, 1.0)));
        let auto = SelfCollision::Auto;
        assert!(!auto.enabled_for(&skirt) && !auto.enabled_for(&one) && !auto.enabled_for(&sheet));
        assert!(auto.enabled_for(&two) && auto.enabled_for(&leaves));
        assert!(SelfCollision::On.enabled_for(&skirt));
        assert!(!SelfCollision::Off.enabled_for(&two));
        for c in SelfCollision::ALL {
            assert_eq!(SelfCollision::from_name(c.name()), Some(c));
        }
    }

    #[test]
    fn spring_neighbours_wrap_around_a_tube() {
        let cloth = Cloth::build(&GarmentSpec::Skirt(SkirtSpec {
            columns: 10,
            rows: 6,
            ..Default::default()
        }))
        .unwrap();
        let sc = SelfContact::new(&cloth);
        let id = |around: usize, down: usize| around * 6 + down;
        assert!(sc.spring_neighbours(id(0, 0), id(9, 2)));
        assert!(sc.spring_neighbours(id(1, 3), id(9, 5)));
        assert!(!sc.spring_neighbours(id(0, 0), id(7, 0)));
        assert!(!sc.spring_neighbours(id(0, 0), id(0, 3)));
    }

    #[test]
    fn the_winding_number_jumps_by_one_through_a_layer_and_not_round_its_hem() {
        let cloth = Cloth::build(&GarmentSpec::Pau(PauSpec {
            columns: 48,
            rows: 12,
            ..Default::default()
        }))
        .unwrap();
        let m = cloth.piece_len;
        let (rows, p) = (cloth.columns, m + 10 * cloth.columns + 5);
        let mut x = layers_on_cylinders(&cloth, &[0.2, 0.225], 0.029);
        let (th, hem) = (x[1][p].atan2(x[0][p]), -0.029 * (rows - 1) as Real);
        // Outer particle `p` at radius r and height z.
        let w_at = |x: &mut [Vec<Real>; 3], r: Real, z: Real| {
            (x[0][p], x[1][p], x[2][p]) = (r * th.cos(), r * th.sin(), z);
            layer_winding_numbers(&cloth, [&x[0], &x[1], &x[2]], 0, 1)[p - m]
        };
        // Straight through the inner layer at mid height, in 2 mm steps: one jump by 1.
        let z = -0.029 * 5.5;
        let path: Vec<f64> = (0..=20)
            .map(|k| w_at(&mut x, 0.221 - 0.002 * k as Real, z))
            .collect();
        let jumps = path
            .windows(2)
            .filter(|w| (w[1] - w[0]).abs() > 0.5)
            .count();
        assert_eq!(jumps, 1, "{path:?}");
        assert!((path[20] - path[0]).abs() > 0.9, "{path:?}");
        // Round the hem (down below it, in, and up inside) in 1 cm steps: no jump, though the
        // particle ends on the wrong side.
        let mut round: Vec<f64> = (0..=10)
            .map(|k| w_at(&mut x, 0.22, hem - 0.01 * k as Real))
            .collect();
        round.extend((1..=6).map(|k| w_at(&mut x, 0.22 - 0.01 * k as Real, hem - 0.1)));
        round.extend((1..=15).map(|k| w_at(&mut x, 0.16, hem - 0.1 + 0.01 * k as Real)));
        let big = round
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f64::max);
        assert!(big < 0.5, "{round:?}");
        assert!((round[round.len() - 1] - round[0]).abs() > 0.3, "{round:?}");
    }
}
