//! `fast_implicit`: backward Euler for mass-spring cloth by the local/global method of Liu et
//! al. 2013 ("Fast Simulation of Mass-Spring Systems", SIGGRAPH Asia), with Chebyshev
//! acceleration (Wang 2015, "A Chebyshev Semi-Iterative Approach for Accelerating Projective and
//! Position-based Dynamics").
//!
//! A step minimises `½‖x − y‖²_M / h² + Σ_s ½ k_s (|x_i − x_j| − L_s)²` (plus the dashpots and
//! drag below), `y = x_n + h v_n + h² M⁻¹ f_ext`. Each spring's energy is written
//! `min_{|d|=L} ½ k ‖x_i − x_j − d‖²`, so alternating
//! - **local**: `d_s = L_s (x_i − x_j)/|x_i − x_j|` (closed form, per spring), and
//! - **global**: `(M + h C + h D + h² L) x = M y + h C x_n + h D x_n + h² J d` (+ pinned terms),
//!
//! descends the energy monotonically. The matrix does not change between steps: it is factored
//! once (faer's sparse Cholesky, AMD ordering) per parameter or substep change, and every
//! iteration is one forward and back substitution with three right-hand sides. Contacts change
//! its diagonal (see `step`): the factor follows by rank-one updates, or by a numeric
//! refactorization when that is cheaper (supernodal from [`SUPERNODAL_MIN`] free particles,
//! gathered into the simplicial factor the substitutions and updates walk).
//!
//! What is inside the solve:
//! - **pins**: pinned particles are not unknowns; their end-of-step places enter the right-hand
//!   side through their springs (a moving waist pulls the cloth within the same solve);
//! - **drag** (`cloth.air_drag`, `C`) and **spring dashpots** (`cloth.damping`, `D`, isotropic:
//!   the relative velocity of the two ends is damped in every direction, not only along the
//!   spring, so the matrix stays constant) are implicit, in the matrix;
//! - **gravity and wind** are external forces in `y`, wind at the end of the step;
//! - **contacts** are hard: after every global step each particle near a capsule (candidates
//!   found once per step) is projected out to the capsule's surface plus `collision.thickness`,
//!   so the next local step sees the corrected shape; after the last iteration Coulomb friction
//!   removes tangential slip relative to the moving capsule, up to `μ` times the last normal
//!   correction (position-based friction, Macklin et al. 2014). The penalty stiffness
//!   `collision.stiffness` is not used: contact is a constraint here.
//!
//! Backward Euler damps: a mode of angular frequency ω loses a factor `1/√(1+(ωh)²)` of its
//! amplitude per step (measured and documented in benches/results/README.md).
//!
//! Deterministic (serial, fixed order), allocation-free in a step (buffers are sized when the
//! topology or the capsule count changes), and it never panics: a factorization failure is a
//! typed [`SolverError`] and the simulation falls back to `implicit_euler` for that substep.

// Index loops over parallel SoA arrays read clearer than zipped iterators here.
#![allow(clippy::needless_range_loop)]

use faer::dyn_stack::{GlobalPodBuffer, PodStack, StackReq};
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRegularization, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Parallelism, Side};

use crate::sim::contact::Capsule;
use crate::sim::garment::Cloth;
use crate::sim::params::SimParams;
use crate::sim::simd::Isa;
use crate::sim::Real;
use local::LocalFamily;
use updown::{update_column, ColumnStep};

/// Substep when `sim.dt = 0`: one per 60 Hz frame.
pub const AUTO_DT: Real = 1.0 / 60.0;
/// Most substeps per frame the automatic choice takes for fast body motion.
pub const MAX_MOTION_SUBSTEPS: usize = 4;
/// Largest capsule travel per substep, as a fraction of its smaller radius, before the
/// automatic choice splits the frame (a limb moving more than its radius per step could push
/// the cloth out on the wrong side).
pub const MOTION_FRACTION: Real = 1.0;
/// Local/global iterations per substep (at most).
pub const ITERATIONS: usize = 8;
/// Most iterations of a substep that has not settled to [`UNSETTLED`] after [`ITERATIONS`].
pub const MAX_ITERATIONS: usize = 12;
/// Stop iterating when no particle moved more than this in the last iteration, m.
pub const TOLERANCE: Real = 2e-5;
/// A substep whose last iteration still moved a particle further than this is not trusted and
/// is redone by `implicit_euler`, m.
pub const UNSETTLED: Real = 5e-3;
/// Contact weight in the system matrix, as a multiple of the particle's own diagonal
/// (mass + h²Σk): the contact is a stiff attachment to its half-space, 1 + κ times stiffer than
/// everything else holding the particle, so the solve leaves it about 1/(1 + κ) of the
/// penetration the cloth alone would make; the final projection removes the rest.
pub const CONTACT_WEIGHT: Real = 20.0;
/// A candidate contact that the iterate penetrates deeper than this joins the matrix within
/// the step, m.
pub const CONTACT_JOIN: Real = 2e-3;
/// A particle in contact last step keeps its contacts in the matrix while its prediction is
/// within this of their planes, m (fewer factor updates; a contact that is not pressed exerts
/// no force at the solution).
pub const CONTACT_KEEP: Real = 1e-3;
/// Rank-one factor updates before a full numeric refactorization, since the f32 round-off of
/// updates and downdates accumulates. Measured on random contact churn (test
/// `the_update_limit_keeps_the_factor_as_accurate_as_a_fresh_one`): a solve drifts from a fresh
/// factorization's by 2e-6 after 512 updates and 1e-5 after 4096, the size of the fresh f32
/// factor's own error, so the limit is that high. At 512, the dance at 96×40 refactored
/// every 6 frames (16 % of the frame time).
pub const UPDATE_LIMIT: usize = 4096;
/// Free particles from which the numeric refactorization is supernodal (faer's dense blocked
/// kernels: 1.33e8 flops at 16k particles in ≈ 60-90 ms instead of ≈ 600 ms column by column).
/// Below it the simplicial factorization is faster (session 7: at 912 free particles; at 3744
/// the supernodal one cut the refactorizations from 23 % of the frame to 6 %). Both are allocation-free; the supernodal
/// one only with our gemm-common and faer patches (README "Patched dependencies").
pub const SUPERNODAL_MIN: usize = 2048;
/// Time of one flop of a numeric refactorization, in units of one factor entry of a rank-one
/// update (an f64 loop over scattered rows), measured by perf at 16k particles (README,
/// "fast_implicit against FB Euler"): simplicial ≈ 3. Supernodal: 0.5 while subnormals slowed
/// the factorization; with them flushed, timed in the solver at 3744–16256 free particles,
/// 0.08–0.13 (README, "Sessions 10 and 11 window"); 0.15 was as fast as 0.1 on the dance, with fewer
/// refactorizations inside a step.
const SUPERNODAL_FLOP_COST: f64 = 0.15;
const SIMPLICIAL_FLOP_COST: f64 = 3.0;
/// Chebyshev spectral-radius estimate ρ (0 = no acceleration).
pub const CHEBYSHEV_RHO: Real = 0.8;
/// Plain iterations before Chebyshev starts.
pub const CHEBYSHEV_DELAY: usize = 2;

const NONE: u32 = u32::MAX;
/// Free slots per box of the candidate search (a capsule's box is tested against a tile's
/// before the tile's particles).
const PAIR_TILE: usize = 16;

/// Why the solver could not be used.
#[derive(Clone, Debug, thiserror::Error, PartialEq)]
pub enum SolverError {
    /// The system matrix is not positive definite (a free particle without mass).
    #[error(
        "fast_implicit: the system matrix is not positive definite (a free particle without mass?)"
    )]
    NotPositiveDefinite,
    /// The sparse analysis failed (size overflow or out of memory).
    #[error("fast_implicit: sparse Cholesky analysis failed: {0}")]
    Analysis(String),
}

/// What the solver did, summed since the simulation was built.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolverStats {
    /// Numeric factorizations.
    pub factorizations: u64,
    /// Local/global iterations.
    pub iterations: u64,
    /// Substeps solved.
    pub solves: u64,
    /// Substeps that fell back to `implicit_euler`.
    pub fallbacks: u64,
    /// Largest particle move in the last iteration of the last substep, m.
    pub last_update: Real,
    /// Particle–capsule candidate pairs in the last substep.
    pub last_pairs: usize,
    /// Contacts in the matrix in the last substep.
    pub last_contacts: usize,
    /// Rank-one factor updates for contacts joining or leaving the matrix.
    pub contact_updates: u64,
    /// Contacts that joined the matrix within a step (the iterate pushed them in).
    pub contact_joins: u64,
}

/// A candidate contact: particle `i` against capsule `c`, linearised at the start of the step
/// as the half-space `n·x ≥ offset` (the capsule's tangent plane at the particle's nearest
/// surface point, moved out by the skin). A plane cannot be crossed, so a large iteration
/// step cannot carry a particle through to the far side of a thin limb.
#[derive(Clone, Copy, Debug)]
struct Pair {
    i: u32,
    c: u32,
    n: [Real; 3],
    offset: Real,
    /// Axis parameter of the nearest point (friction: the capsule's velocity there).
    s: Real,
    /// Weight of this contact in the system matrix (0: not in the matrix).
    w: Real,
}

/// The supernodal structure of the factor's ordering, its values, and each simplicial entry's
/// place in them.
struct Supernodal {
    symbolic: SymbolicCholesky<u32>,
    values: Vec<Real>,
    gather: Vec<u32>,
}

/// The sparse factor and its workspace.
struct Factor {
    /// Simplicial structure (solves, rank-one updates) and its values.
    symbolic: SymbolicCholesky<u32>,
    l_values: Vec<Real>,
    /// From [`SUPERNODAL_MIN`] free particles: the numeric refactorization runs on this.
    supernodal: Option<Supernodal>,
    /// Per factor column: factor entries a rank-one update from it walks.
    path_work: Vec<u64>,
    /// A numeric refactorization's cost in the same units.
    refactor_work: u64,
    stack: GlobalPodBuffer,
    /// Fill-reducing ordering: position k of the factor is free slot `perm[k]`.
    perm: Vec<u32>,
    /// Free slot → factor position.
    inv_perm: Vec<u32>,
    /// Elimination tree: parent of each factor column (NONE at a root).
    parent: Vec<u32>,
    /// Right-hand side in factor order, x y z interleaved (padded to 4 for SIMD).
    work: Vec<V4>,
    /// The simplicial factor's supernodes ([`substitute::supernodes`]).
    supernodes: Vec<u32>,
    /// The substitutions' supernode rows.
    buf: Vec<V4>,
    /// Rank-one update workspace (zero outside an update).
    upd: Vec<f64>,
}

impl Factor {
    /// `L Lᵀ ← L Lᵀ + w e_k e_kᵀ` for free slot `slot` (a downdate for `w < 0`): the
    /// rank-one update of Davis & Hager (1999, CSparse `cs_updown`) along the elimination-tree
    /// path from the slot's column. The pattern of `L` does not change (the diagonal is
    /// already in it), so no allocation. Returns false if a downdate lost positive
    /// definiteness; `L` is then unusable until refactored.
    fn rank1(&mut self, isa: Isa, slot: usize, w: Real) -> bool {
        let SymbolicCholeskyRaw::Simplicial(sym) = self.symbolic.raw() else {
            return false;
        };
        let (cp, ri, lv) = (sym.col_ptrs(), sym.row_indices(), &mut self.l_values[..]);
        let up = w > 0.0;
        let sigma = if up { 1.0 } else { -1.0 };
        let ws = &mut self.upd[..];
        let mut j = self.inv_perm[slot] as usize;
        ws[j] = (w.abs() as f64).sqrt();
        let mut beta = 1.0f64;
        let mut ok = true;
        while j != NONE as usize {
            let p = cp[j] as usize;
            let wj = ws[j];
            ws[j] = 0.0;
            if ok {
                let alpha = wj / lv[p] as f64;
                let beta2 = beta * beta + sigma * alpha * alpha;
                if beta2 <= 0.0 {
                    // Keep walking only to clear the workspace.
                    ok = false;
                } else {
                    let beta2 = beta2.sqrt();
                    let delta = if up { beta / beta2 } else { beta2 / beta };
                    let gamma = sigma * alpha / (beta2 * beta);
                    let d = lv[p] as f64;
                    lv[p] = (delta * d + if up { gamma * wj } else { 0.0 }) as Real;
                    beta = beta2;
                    let e = cp[j + 1] as usize;
                    let (rows, col) = (&ri[p + 1..e], &mut lv[p + 1..e]);
                    let step = ColumnStep {
                        alpha,
                        delta,
                        gamma,
                        up,
                    };
                    // SAFETY: `analyse` checked every row index of the factor is below n, and
                    // a column's rows are distinct (a sparse pattern).
                    unsafe { update_column(isa, rows, col, ws, step) };
                    j = self.parent[j] as usize;
                    continue;
                }
            }
            for q in p + 1..cp[j + 1] as usize {
                ws[ri[q] as usize] = 0.0;
            }
            j = self.parent[j] as usize;
        }
        ok
    }

    /// Solve `L Lᵀ x = b` for the three coordinates at once, in place in `work` (factor
    /// order). One pass over the factor serves all three: each index load feeds one 4-lane
    /// multiply-subtract.
    fn substitute(&mut self, isa: Isa) {
        let SymbolicCholeskyRaw::Simplicial(sym) = self.symbolic.raw() else {
            return;
        };
        let (cp, ri, lv) = (sym.col_ptrs(), sym.row_indices(), &self.l_values[..]);
        let sn = &self.supernodes;
        let l = substitute::Columns { cp, ri, lv, sn };
        // SAFETY: `analyse` checked the structure: every row index is below n, each column
        // starts with its diagonal and has distinct rows; `supernodes` are its runs.
        unsafe { substitute::solve(isa, l, &mut self.work, &mut self.buf) };
    }

    /// [`substitute`](Self::substitute) for `b` in free-slot order, in place.
    #[cfg(test)]
    fn solve3(&mut self, isa: Isa, b: &mut [V4]) {
        for (wk, &f) in self.work.iter_mut().zip(&self.perm) {
            *wk = b[f as usize];
        }
        self.substitute(isa);
        for (wk, &f) in self.work.iter().zip(&self.perm) {
            b[f as usize] = *wk;
        }
    }
}

/// Four lanes (x, y, z and padding) that the compiler keeps in one SIMD register.
#[derive(Clone, Copy, Debug, Default)]
#[repr(align(16))]
pub(crate) struct V4(pub(crate) [Real; 4]);

impl V4 {
    #[inline(always)]
    fn add_scaled(&mut self, l: Real, v: V4) {
        let (a, b) = (&mut self.0, v.0);
        a[0] += l * b[0];
        a[1] += l * b[1];
        a[2] += l * b[2];
        a[3] += l * b[3];
    }

    #[inline(always)]
    fn plus(self, v: V4) -> V4 {
        let (a, b) = (self.0, v.0);
        V4([a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]])
    }

    #[inline(always)]
    fn scale(self, s: Real) -> V4 {
        let a = self.0;
        V4([a[0] * s, a[1] * s, a[2] * s, a[3] * s])
    }

    /// `self −= l·v`.
    #[inline(always)]
    fn sub_scaled(&mut self, l: Real, v: V4) {
        let (a, b) = (&mut self.0, v.0);
        a[0] -= l * b[0];
        a[1] -= l * b[1];
        a[2] -= l * b[2];
        a[3] -= l * b[3];
    }
}

/// The fast implicit solver's topology, factor and buffers.
#[derive(Default)]
pub struct FastImplicit {
    /// Free slot → particle.
    free: Vec<u32>,
    /// Particle → free slot (or NONE).
    slot: Vec<u32>,
    /// Springs (particle indices), rest length, stiffness and dashpot (k > 0 or c > 0 only).
    si: Vec<u32>,
    sj: Vec<u32>,
    rest: Vec<Real>,
    k: Vec<Real>,
    c: Vec<Real>,
    /// Lower-triangular CSC of the system over free slots.
    col_ptr: Vec<u32>,
    row_idx: Vec<u32>,
    a_values: Vec<Real>,
    diag_pos: Vec<u32>,
    /// Value slot of each spring's off-diagonal entry (NONE unless both ends are free).
    spring_pos: Vec<u32>,
    /// Per free slot: the matrix diagonal without contacts, and the contact weight the factor
    /// holds now.
    base_diag: Vec<Real>,
    cw: Vec<Real>,
    /// Per free slot: the contact weight this step wants (scratch).
    want: Vec<Real>,
    /// Rank-one updates since the last full factorization.
    updates: usize,
    factor: Option<Factor>,
    /// Substep the factor was made for (0 = none); `dirty` forces a refactorization.
    factored_h: Real,
    dirty: bool,
    failed: Option<SolverError>,
    /// Per particle: start-of-step positions, iterate, previous iterate, the one before.
    xn: [Vec<Real>; 3],
    x: [Vec<Real>; 3],
    prev: [Vec<Real>; 3],
    prev2: [Vec<Real>; 3],
    /// Last normal correction of each particle (friction budget), m.
    push: Vec<Real>,
    /// Contact normal per particle at the last projection.
    normal: [Vec<Real>; 3],
    /// Capsule index and axis parameter of each particle's last contact.
    touch: Vec<(u32, Real)>,
    /// Per free slot: the constant part of the right-hand side.
    rhs0: [Vec<Real>; 3],
    /// Per factor position: its particle (the global step fills the factor's right-hand side
    /// and reads the solution in this order).
    order: Vec<u32>,
    /// Per particle: the iterate, interleaved for the local step.
    xp: Vec<V4>,
    /// Per spring: `h² k L` of the factor.
    kr: Vec<Real>,
    /// The stencil families for the local step, their `h² k L` over each family's whole
    /// range, and each family spring's place in it (the solver's first springs; the listed
    /// ones follow from `fam_pos.len()`).
    families: Vec<LocalFamily>,
    fam_kr: Vec<Real>,
    fam_pos: Vec<u32>,
    /// Per particle: the local step's spring pulls (scratch), and one family's pulls.
    acc: [Vec<Real>; 3],
    pull: [Vec<Real>; 3],
    /// Candidate contacts of this step.
    pairs: Vec<Pair>,
    /// Per [`PAIR_TILE`] free slots: the box of their start-of-step places (scratch of
    /// `find_pairs`, which tests a capsule's box against these before the particles').
    tiles: Vec<([Real; 3], [Real; 3])>,
    /// Counters.
    pub stats: SolverStats,
}

fn v3(n: usize) -> [Vec<Real>; 3] {
    [vec![0.0; n], vec![0.0; n], vec![0.0; n]]
}

impl FastImplicit {
    /// Build topology, pattern and symbolic analysis for a cloth and a capsule count. Allocates;
    /// call when the garment or the body changes.
    pub fn build(&mut self, cloth: &Cloth, capsules: usize) -> Result<(), SolverError> {
        let n = cloth.len();
        self.slot = vec![NONE; n];
        self.free.clear();
        for i in 0..n {
            if !cloth.pinned[i] {
                self.slot[i] = self.free.len() as u32;
                self.free.push(i as u32);
            }
        }
        self.collect_springs(cloth);
        self.build_pattern();
        let nf = self.free.len();
        for b in [
            &mut self.xn,
            &mut self.x,
            &mut self.prev,
            &mut self.prev2,
            &mut self.normal,
        ] {
            *b = v3(n);
        }
        self.push = vec![0.0; n];
        self.touch = vec![(NONE, 0.0); n];
        self.rhs0 = v3(nf);
        self.xp = vec![V4::default(); n];
        self.kr = vec![0.0; self.si.len()];
        self.base_diag = vec![0.0; nf];
        self.cw = vec![0.0; nf];
        self.want = vec![0.0; nf];
        self.pairs = Vec::with_capacity(n * capsules);
        self.tiles = vec![([0.0; 3], [0.0; 3]); nf.div_ceil(PAIR_TILE)];
        self.factor = None;
        self.failed = None;
        self.dirty = true;
        self.factored_h = 0.0;
        if nf > 0 {
            let fac = self.analyse()?;
            self.order = fac.perm.iter().map(|&f| self.free[f as usize]).collect();
            self.factor = Some(fac);
        }
        Ok(())
    }

    /// [`build`](Self::build), keeping a failure for the step to fall back on.
    pub fn build_or_fail(&mut self, cloth: &Cloth, capsules: usize) {
        if let Err(e) = self.build(cloth, capsules) {
            self.factor = None;
            self.failed = Some(e);
        }
    }

    /// The error that stops the solver, if any (it then falls back to `implicit_euler`).
    pub fn failure(&self) -> Option<&SolverError> {
        self.failed.as_ref()
    }

    /// True once [`build`](Self::build) has run for a cloth of `n` particles.
    pub fn is_built_for(&self, n: usize, capsules: usize) -> bool {
        self.slot.len() == n && self.pairs.capacity() >= n * capsules && n > 0
    }

    /// Parameters or masses changed: refactor before the next step.
    pub fn invalidate(&mut self) {
        self.dirty = true;
    }

    fn collect_springs(&mut self, cloth: &Cloth) {
        let (si, sj, rest) = (&mut self.si, &mut self.sj, &mut self.rest);
        si.clear();
        sj.clear();
        rest.clear();
        let sp = &cloth.springs;
        self.families.clear();
        self.fam_pos.clear();
        let mut start = 0;
        for f in &sp.families {
            self.families.push(LocalFamily {
                offset: f.offset,
                start,
                len: f.len(),
            });
            for p in 0..f.len() {
                if f.factor[p] > 0.0 {
                    si.push(p as u32);
                    sj.push((p + f.offset) as u32);
                    rest.push(f.rest[p]);
                    self.fam_pos.push((start + p) as u32);
                }
            }
            start += f.len();
        }
        self.fam_kr = vec![0.0; start];
        let longest = sp.families.iter().map(|f| f.len()).max().unwrap_or(0);
        self.pull = v3(longest);
        self.acc = v3(cloth.len());
        for s in 0..sp.list.i.len() {
            if sp.list.factor[s] > 0.0 {
                si.push(sp.list.i[s]);
                sj.push(sp.list.j[s]);
                rest.push(sp.list.rest[s]);
            }
        }
        self.k = vec![0.0; si.len()];
        self.c = vec![0.0; si.len()];
    }

    /// Lower CSC pattern over free slots: the diagonal and one entry per free–free pair.
    fn build_pattern(&mut self) {
        let nf = self.free.len();
        let mut cols: Vec<Vec<u32>> = (0..nf as u32).map(|c| vec![c]).collect();
        for s in 0..self.si.len() {
            let (a, b) = (
                self.slot[self.si[s] as usize],
                self.slot[self.sj[s] as usize],
            );
            if a != NONE && b != NONE && a != b {
                let (lo, hi) = (a.min(b), a.max(b));
                cols[lo as usize].push(hi);
            }
        }
        self.col_ptr = Vec::with_capacity(nf + 1);
        self.row_idx.clear();
        self.col_ptr.push(0);
        for col in &mut cols {
            col.sort_unstable();
            col.dedup();
            self.row_idx.extend_from_slice(col);
            self.col_ptr.push(self.row_idx.len() as u32);
        }
        self.a_values = vec![0.0; self.row_idx.len()];
        self.diag_pos = (0..nf).map(|c| self.col_ptr[c]).collect();
        let find = |lo: u32, hi: u32, col_ptr: &[u32], row_idx: &[u32]| -> u32 {
            let (s, e) = (
                col_ptr[lo as usize] as usize,
                col_ptr[lo as usize + 1] as usize,
            );
            let k = row_idx[s..e]
                .binary_search(&hi)
                .expect("pattern holds every pair");
            (s + k) as u32
        };
        self.spring_pos = (0..self.si.len())
            .map(|s| {
                let (a, b) = (
                    self.slot[self.si[s] as usize],
                    self.slot[self.sj[s] as usize],
                );
                if a != NONE && b != NONE && a != b {
                    find(a.min(b), a.max(b), &self.col_ptr, &self.row_idx)
                } else {
                    NONE
                }
            })
            .collect();
    }

    /// The pattern as faer's view (built sorted and in bounds by `build_pattern`).
    fn pattern(&self) -> SymbolicSparseColMatRef<'_, u32> {
        let nf = self.free.len();
        SymbolicSparseColMatRef::new_checked(nf, nf, &self.col_ptr, None, &self.row_idx)
    }

    /// Symbolic analysis: the AMD ordering, its simplicial structure (what the substitutions and the rank-one updates walk), the supernodal
    /// structure of the same ordering (what the numeric refactorization runs on: dense blocks,
    /// several times faster than column by column at 4k+ particles), and the map between them.
    fn analyse(&self) -> Result<Factor, SolverError> {
        let err = |e: &dyn std::fmt::Debug| SolverError::Analysis(format!("{e:?}"));
        let nf = self.free.len();
        let simplicial = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        let symbolic = factorize_symbolic_cholesky(
            self.pattern(),
            Side::Lower,
            SymmetricOrdering::Amd,
            simplicial,
        )
        .map_err(|e| err(&e))?;
        let (fwd, inv) = symbolic
            .perm()
            .map(|p| p.arrays())
            .ok_or_else(|| SolverError::Analysis("no fill-reducing ordering".into()))?;
        let (perm, inv_perm) = (fwd.to_vec(), inv.to_vec());
        let supernodal = if nf >= SUPERNODAL_MIN {
            let sym = factorize_symbolic_cholesky(
                self.pattern(),
                Side::Lower,
                SymmetricOrdering::Custom(PermRef::new_checked(&perm, &inv_perm, nf)),
                CholeskySymbolicParams {
                    supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
                    ..Default::default()
                },
            )
            .map_err(|e| err(&e))?;
            Some(Supernodal {
                gather: gather_map(&symbolic, &sym, nf)?,
                values: vec![0.0; sym.len_values()],
                symbolic: sym,
            })
        } else {
            None
        };
        let numeric = supernodal.as_ref().map_or(&symbolic, |s| &s.symbolic);
        let req = StackReq::try_any_of([
            numeric
                .factorize_numeric_llt_req::<Real>(Parallelism::None)
                .map_err(|e| err(&e))?,
            symbolic
                .solve_in_place_req::<Real>(3)
                .map_err(|e| err(&e))?,
        ])
        .map_err(|e| err(&e))?;
        let flop_cost = match supernodal {
            Some(_) => SUPERNODAL_FLOP_COST,
            None => SIMPLICIAL_FLOP_COST,
        };
        let (parent, path_work, refactor_work) = check_simplicial(&symbolic, nf, flop_cost)?;
        let SymbolicCholeskyRaw::Simplicial(sym) = symbolic.raw() else {
            return Err(SolverError::Analysis("the factor is not simplicial".into()));
        };
        let supernodes = substitute::supernodes(sym.col_ptrs(), sym.row_indices());
        Ok(Factor {
            supernodes,
            buf: vec![V4::default(); nf],
            l_values: vec![0.0; symbolic.len_values()],
            symbolic,
            supernodal,
            stack: GlobalPodBuffer::try_new(req).map_err(|e| err(&e))?,
            perm,
            inv_perm,
            parent,
            path_work,
            refactor_work,
            work: vec![V4::default(); nf],
            upd: vec![0.0; nf],
        })
    }

    /// The system matrix's values for substep `h` (with the contact weights on the diagonal),
    /// and the local step's `h² k L`.
    fn assemble(&mut self, cloth: &Cloth, mass: &[Real], p: &SimParams, h: Real) {
        self.load_stiffness(cloth);
        self.a_values.iter_mut().for_each(|v| *v = 0.0);
        for (f, &i) in self.free.iter().enumerate() {
            let i = i as usize;
            self.a_values[self.diag_pos[f] as usize] =
                mass[i] + h * p.cloth.air_drag * cloth.area[i];
        }
        for s in 0..self.si.len() {
            self.kr[s] = h * h * self.k[s] * self.rest[s];
            if let Some(&at) = self.fam_pos.get(s) {
                self.fam_kr[at as usize] = self.kr[s];
            }
            let w = h * self.c[s] + h * h * self.k[s];
            for end in [self.si[s], self.sj[s]] {
                let f = self.slot[end as usize];
                if f != NONE {
                    self.a_values[self.diag_pos[f as usize] as usize] += w;
                }
            }
            if self.spring_pos[s] != NONE {
                self.a_values[self.spring_pos[s] as usize] -= w;
            }
        }
        let nf = self.free.len();
        for f in 0..nf {
            let d = &mut self.a_values[self.diag_pos[f] as usize];
            self.base_diag[f] = *d;
            *d += self.cw[f];
        }
    }

    /// Matrix values for substep `h` and factorization (no allocation).
    fn refactor(
        &mut self,
        cloth: &Cloth,
        mass: &[Real],
        p: &SimParams,
        h: Real,
    ) -> Result<(), SolverError> {
        self.assemble(cloth, mass, p, h);
        let nf = self.free.len();
        let Some(fac) = self.factor.as_mut() else {
            return Ok(());
        };
        let a = SparseColMatRef::<'_, u32, Real>::new(
            SymbolicSparseColMatRef::new_checked(nf, nf, &self.col_ptr, None, &self.row_idx),
            &self.a_values,
        );
        let stack = PodStack::new(&mut fac.stack);
        let (regular, par) = (LltRegularization::default(), Parallelism::None);
        let done = match fac.supernodal.as_mut() {
            Some(sn) => {
                let ok = sn.symbolic.factorize_numeric_llt::<Real>(
                    &mut sn.values,
                    a,
                    Side::Lower,
                    regular,
                    par,
                    stack,
                );
                let ok = ok.is_ok();
                for (l, &g) in fac.l_values.iter_mut().zip(&sn.gather) {
                    // SAFETY: `gather_map` built every index inside the supernodal values.
                    *l = *unsafe { sn.values.get_unchecked(g as usize) };
                }
                ok
            }
            None => fac
                .symbolic
                .factorize_numeric_llt::<Real>(
                    &mut fac.l_values,
                    a,
                    Side::Lower,
                    regular,
                    par,
                    stack,
                )
                .is_ok(),
        };
        if !done {
            return Err(SolverError::NotPositiveDefinite);
        }
        self.factored_h = h;
        self.dirty = false;
        self.updates = 0;
        self.stats.factorizations += 1;
        Ok(())
    }

    /// Bring the factor's contact weights to `want` (the step's contact set): rank-one updates
    /// for the slots that changed, or one numeric refactorization instead when the updates'
    /// summed path work exceeds a refactorization's (both counted from the symbolic structure,
    /// so the choice is deterministic), an update fails, or [`UPDATE_LIMIT`] updates have
    /// accumulated their round-off.
    pub(crate) fn sync_weights(
        &mut self,
        cloth: &Cloth,
        mass: &[Real],
        p: &SimParams,
        h: Real,
        isa: Isa,
    ) -> Result<(), SolverError> {
        let Some(fac) = self.factor.as_mut() else {
            return Err(SolverError::Analysis("not built".into()));
        };
        let nf = self.free.len();
        let (mut changed, mut work) = (0usize, 0u64);
        for f in 0..nf {
            if self.want[f] != self.cw[f] {
                changed += 1;
                work += fac.path_work[fac.inv_perm[f] as usize];
            }
        }
        let mut ok = self.updates + changed <= UPDATE_LIMIT && work <= fac.refactor_work;
        if ok && changed > 0 {
            for f in 0..nf {
                let dw = self.want[f] - self.cw[f];
                if dw == 0.0 {
                    continue;
                }
                self.cw[f] = self.want[f];
                self.updates += 1;
                self.stats.contact_updates += 1;
                if !fac.rank1(isa, f, dw) {
                    ok = false;
                    break;
                }
            }
        }
        if !ok {
            self.cw.copy_from_slice(&self.want);
            self.refactor(cloth, mass, p, h)?;
        }
        Ok(())
    }

    /// Spring constants and dashpots of the current parameters, in solver order.
    fn load_stiffness(&mut self, cloth: &Cloth) {
        let sp = &cloth.springs;
        let mut s = 0;
        for f in &sp.families {
            for p in 0..f.len() {
                if f.factor[p] > 0.0 {
                    self.k[s] = f.k[p];
                    self.c[s] = f.c[p];
                    s += 1;
                }
            }
        }
        for q in 0..sp.list.i.len() {
            if sp.list.factor[q] > 0.0 {
                self.k[s] = sp.list.k[q];
                self.c[s] = sp.list.c[q];
                s += 1;
            }
        }
    }

    /// Make sure the factor matches substep `h` and the parameters.
    pub(crate) fn ensure_factor(
        &mut self,
        cloth: &Cloth,
        mass: &[Real],
        p: &SimParams,
        h: Real,
    ) -> Result<(), SolverError> {
        if self.factor.is_none() {
            let e = self.failed.clone();
            return Err(e.unwrap_or_else(|| SolverError::Analysis("not built".into())));
        }
        if let Some(e) = &self.failed {
            if !self.dirty {
                return Err(e.clone());
            }
        }
        if self.dirty || self.factored_h != h {
            match self.refactor(cloth, mass, p, h) {
                Ok(()) => self.failed = None,
                Err(e) => {
                    self.failed = Some(e.clone());
                    self.dirty = false;
                    return Err(e);
                }
            }
        }
        Ok(())
    }
}

/// Check the simplicial factor's structure (the substitutions and `rank1` index it unchecked) and derive
/// the elimination tree, each column's rank-one update work (factor entries on its path to the
/// root) and a refactorization's work in the same units.
fn check_simplicial(
    symbolic: &SymbolicCholesky<u32>,
    nf: usize,
    flop_cost: f64,
) -> Result<(Vec<u32>, Vec<u64>, u64), SolverError> {
    let bad = || {
        SolverError::Analysis(
            "the factor is not simplicial with sorted rows, diagonal first".into(),
        )
    };
    let SymbolicCholeskyRaw::Simplicial(sym) = symbolic.raw() else {
        return Err(bad());
    };
    let (cp, ri) = (sym.col_ptrs(), sym.row_indices());
    let in_bounds = ri.iter().all(|&r| (r as usize) < nf)
        && cp.len() == nf + 1
        && cp[nf] as usize == symbolic.len_values();
    // Each column: its diagonal first, then rows strictly increasing (so distinct: the
    // substitutions and updates write a column's rows in parallel).
    let column_ok = |j: usize| match ri.get(cp[j] as usize..cp[j + 1] as usize) {
        Some(rows) => rows.first() == Some(&(j as u32)) && rows.windows(2).all(|w| w[0] < w[1]),
        None => false,
    };
    if !in_bounds || !(0..nf).all(column_ok) {
        return Err(bad());
    }
    let mut parent = vec![NONE; nf];
    let mut path_work = vec![0u64; nf];
    let mut flops = 0.0f64;
    for j in (0..nf).rev() {
        let (s, e) = (cp[j] as usize, cp[j + 1] as usize);
        // The etree parent: the first sub-diagonal row of the column (above j, so done).
        parent[j] = ri[s + 1..e].iter().copied().min().unwrap_or(NONE);
        let up = if parent[j] == NONE {
            0
        } else {
            path_work[parent[j] as usize]
        };
        path_work[j] = (e - s) as u64 + up;
        flops += ((e - s) * (e - s + 1) / 2) as f64;
    }
    let refactor_work = (flops * flop_cost) as u64 + cp[nf] as u64;
    Ok((parent, path_work, refactor_work))
}

/// For each simplicial factor entry, its place in the supernodal factor of the same ordering
/// (whose column pattern holds the simplicial one: supernodes only merge patterns).
fn gather_map(
    symbolic: &SymbolicCholesky<u32>,
    supernodal: &SymbolicCholesky<u32>,
    nf: usize,
) -> Result<Vec<u32>, SolverError> {
    let bad = || SolverError::Analysis("supernodal and simplicial factors disagree".into());
    let (SymbolicCholeskyRaw::Simplicial(sym), SymbolicCholeskyRaw::Supernodal(sn)) =
        (symbolic.raw(), supernodal.raw())
    else {
        return Err(bad());
    };
    if symbolic.perm().map(|p| p.arrays().0) != supernodal.perm().map(|p| p.arrays().0) {
        return Err(bad());
    }
    let (cp, ri) = (sym.col_ptrs(), sym.row_indices());
    let mut gather = vec![0u32; cp[nf] as usize];
    let mut local = vec![NONE; nf];
    let (rp, vp) = (sn.col_ptrs_for_row_indices(), sn.col_ptrs_for_values());
    for s in 0..sn.n_supernodes() {
        let (s0, s1) = (
            sn.supernode_begin()[s] as usize,
            sn.supernode_end()[s] as usize,
        );
        let pattern = &sn.row_indices()[rp[s] as usize..rp[s + 1] as usize];
        let ncols = s1 - s0;
        let nrows = ncols + pattern.len();
        for (k, &r) in pattern.iter().enumerate() {
            local[r as usize] = (ncols + k) as u32;
        }
        for j in s0..s1 {
            for q in cp[j] as usize..cp[j + 1] as usize {
                let r = ri[q] as usize;
                let row = if r < s1 {
                    r.checked_sub(s0)
                } else {
                    Some(local[r] as usize)
                };
                let row = row.filter(|&row| row != NONE as usize && row < nrows && r >= j);
                let row = row.ok_or_else(bad)?;
                gather[q] = (vp[s] as usize + (j - s0) * nrows + row) as u32;
            }
        }
        for &r in pattern {
            local[r as usize] = NONE;
        }
    }
    Ok(gather)
}

/// Substeps the automatic choice takes for a frame: one per [`AUTO_DT`] of frame time, and
/// more (at most [`MAX_MOTION_SUBSTEPS`]) when an active capsule travels further than
/// [`MOTION_FRACTION`] of its radius in one substep.
pub fn substeps_for(frame_dt: f64, prev: &[Capsule], next: &[Capsule], active: &[bool]) -> usize {
    if frame_dt <= 0.0 {
        return 0;
    }
    let by_time = ((frame_dt / AUTO_DT as f64) - 1e-3).ceil().max(1.0) as usize;
    let mut by_motion = 1usize;
    for c in 0..next.len().min(prev.len()) {
        if !active.get(c).copied().unwrap_or(true) {
            continue;
        }
        let (p, q) = (prev[c], next[c]);
        let d = |u: [Real; 3], v: [Real; 3]| {
            ((u[0] - v[0]).powi(2) + (u[1] - v[1]).powi(2) + (u[2] - v[2]).powi(2)).sqrt()
        };
        let travel = d(p.a, q.a).max(d(p.b, q.b));
        let r = q.ra.min(q.rb).max(1e-3);
        let need = (travel / (MOTION_FRACTION * r)).ceil() as usize;
        by_motion = by_motion.max(need.min(MAX_MOTION_SUBSTEPS));
    }
    by_time.max(by_motion)
}

mod local;
mod step;
mod substitute;
mod updown;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{BodyModel, GarmentSpec, Integrator, Simulation, SkirtSpec};

    fn solve(fi: &mut FastImplicit, b: &[[Real; 3]]) -> Vec<[Real; 3]> {
        let mut r: Vec<V4> = b.iter().map(|v| V4([v[0], v[1], v[2], 0.0])).collect();
        fi.factor.as_mut().unwrap().solve3(Isa::detect(), &mut r);
        r.iter().map(|v| [v.0[0], v.0[1], v.0[2]]).collect()
    }

    fn worst(a: &[[Real; 3]], b: &[[Real; 3]]) -> Real {
        let scale = b.iter().flatten().fold(0.0 as Real, |m, v| m.max(v.abs()));
        let d = a.iter().flatten().zip(b.iter().flatten());
        d.fold(0.0 as Real, |m, (p, q)| m.max((p - q).abs())) / scale
    }

    /// `A x` for the solver's symmetric matrix (lower CSC, contact weights included), f64.
    fn apply(fi: &FastImplicit, x: &[[Real; 3]]) -> Vec<[f64; 3]> {
        let mut y = vec![[0.0f64; 3]; x.len()];
        for c in 0..fi.free.len() {
            for q in fi.col_ptr[c] as usize..fi.col_ptr[c + 1] as usize {
                let (r, v) = (fi.row_idx[q] as usize, fi.a_values[q] as f64);
                for a in 0..3 {
                    y[r][a] += v * x[c][a] as f64;
                    if r != c {
                        y[c][a] += v * x[r][a] as f64;
                    }
                }
            }
        }
        y
    }

    /// Normwise backward error `‖A x − b‖∞ / (‖A‖∞ ‖x‖∞ + ‖b‖∞)` of a solve: what a
    /// backward-stable f32 Cholesky keeps near f32 round-off whatever the condition number.
    fn residual(fi: &FastImplicit, x: &[[Real; 3]], b: &[[Real; 3]]) -> f64 {
        let ax = apply(fi, x);
        let ones = vec![[1.0 as Real; 3]; x.len()];
        let norm_a = {
            let g = FastImplicit {
                free: fi.free.clone(),
                col_ptr: fi.col_ptr.clone(),
                row_idx: fi.row_idx.clone(),
                a_values: fi.a_values.iter().map(|v| v.abs()).collect(),
                ..Default::default()
            };
            apply(&g, &ones)
                .iter()
                .flatten()
                .fold(0.0f64, |m, &v| m.max(v))
        };
        let inf = |v: &[[Real; 3]]| {
            v.iter()
                .flatten()
                .fold(0.0f64, |m, &q| m.max(q.abs() as f64))
        };
        let d = ax.iter().flatten().zip(b.iter().flatten());
        let r = d.fold(0.0f64, |m, (p, &q)| m.max((p - q as f64).abs()));
        r / (norm_a * inf(x) + inf(b))
    }

    #[test]
    fn the_factor_solves_the_system_matrix() {
        for skirt in [
            SkirtSpec::default(),
            SkirtSpec {
                columns: 128,
                rows: 64,
                ..SkirtSpec::default()
            },
        ] {
            let p = SimParams {
                integrator: Integrator::FastImplicit,
                ..Default::default()
            };
            let spec = GarmentSpec::Skirt(skirt);
            let pose = crate::skeleton::demo::HulaDancer::default().pose_at(0.0);
            let mut sim = Simulation::new(&spec, BodyModel::default_adult(), p, &pose).unwrap();
            let mut fi = std::mem::take(&mut sim.fast);
            fi.ensure_factor(sim.cloth(), &sim.mass, &p, AUTO_DT)
                .unwrap();
            let nf = fi.free.len();
            let sn = fi.factor.as_ref().unwrap().supernodal.is_some();
            assert_eq!(
                sn,
                nf >= SUPERNODAL_MIN,
                "both refactorizations are checked"
            );
            let b: Vec<[Real; 3]> = (0..nf)
                .map(|f| [(f as Real).sin(), (0.3 * f as Real).cos(), 1.0])
                .collect();
            let x = solve(&mut fi, &b);
            let r = residual(&fi, &x, &b);
            assert!(r < 1e-5, "{nf} free particles: residual {r}");
            // Contacts in the matrix by a refactorization (the supernodal path) solve A + W.
            for f in (0..nf).step_by(7) {
                fi.want[f] = CONTACT_WEIGHT * fi.base_diag[f];
            }
            fi.cw.copy_from_slice(&fi.want);
            fi.refactor(sim.cloth(), &sim.mass, &p, AUTO_DT).unwrap();
            let x = solve(&mut fi, &b);
            let r = residual(&fi, &x, &b);
            assert!(r < 1e-5, "{nf} free particles with contacts: residual {r}");
            // One contact more: cheaper as a rank-one update than a refactorization.
            let (f0, u0) = (fi.stats.factorizations, fi.stats.contact_updates);
            fi.want[1] = CONTACT_WEIGHT * fi.base_diag[1];
            fi.sync_weights(sim.cloth(), &sim.mass, &p, AUTO_DT, sim.isa)
                .unwrap();
            assert_eq!(
                (fi.stats.factorizations, fi.stats.contact_updates),
                (f0, u0 + 1)
            );
            // Every particle in contact: one refactorization instead of nf updates.
            for f in 0..nf {
                fi.want[f] = 0.5 * CONTACT_WEIGHT * fi.base_diag[f];
            }
            fi.sync_weights(sim.cloth(), &sim.mass, &p, AUTO_DT, sim.isa)
                .unwrap();
            assert_eq!(
                (fi.stats.factorizations, fi.stats.contact_updates),
                (f0 + 1, u0 + 1)
            );
            for (q, &d) in fi.diag_pos.iter().enumerate() {
                let want = fi.base_diag[q] + fi.want[q];
                assert_eq!(
                    fi.a_values[d as usize], want,
                    "the matrix holds the weights"
                );
            }
            let x = solve(&mut fi, &b);
            let r = residual(&fi, &x, &b);
            assert!(
                r < 1e-5,
                "{nf} free particles, all in contact: residual {r}"
            );
        }
    }

    /// A skirt's solver, factored at [`AUTO_DT`], and a right-hand side for it.
    fn factored(skirt: SkirtSpec) -> (Simulation, FastImplicit, SimParams, Vec<[Real; 3]>) {
        let p = SimParams {
            integrator: Integrator::FastImplicit,
            ..Default::default()
        };
        let spec = GarmentSpec::Skirt(skirt);
        let pose = crate::skeleton::demo::HulaDancer::default().pose_at(0.0);
        let mut sim = Simulation::new(&spec, BodyModel::default_adult(), p, &pose).unwrap();
        let mut fi = std::mem::take(&mut sim.fast);
        fi.ensure_factor(sim.cloth(), &sim.mass, &p, AUTO_DT)
            .unwrap();
        let b = (0..fi.free.len())
            .map(|f| {
                let t = f as Real;
                [t.sin(), (0.3 * t).cos(), 1.0]
            })
            .collect();
        (sim, fi, p, b)
    }

    /// On a real factor (96×40: most entries in runs of 8 columns or more) the supernode
    /// substitutions give the plain column loops' bits.
    #[test]
    fn the_substitutions_by_supernode_give_the_column_loops_bits() {
        let skirt = SkirtSpec {
            columns: 96,
            rows: 40,
            ..Default::default()
        };
        let (_, mut fi, _, b) = factored(skirt);
        let fac = fi.factor.as_ref().unwrap();
        let nf = fac.perm.len();
        assert!(
            fac.supernodes.len() < nf / 2,
            "{} runs",
            fac.supernodes.len()
        );
        let SymbolicCholeskyRaw::Simplicial(sym) = fac.symbolic.raw() else {
            panic!("simplicial");
        };
        let (cp, ri) = (sym.col_ptrs(), sym.row_indices());
        let mut w: Vec<V4> = fac
            .perm
            .iter()
            .map(|&f| {
                let v = b[f as usize];
                V4([v[0], v[1], v[2], 0.0])
            })
            .collect();
        substitute::column_reference(cp, ri, &fac.l_values, &mut w);
        let inv: Vec<usize> = fac.inv_perm.iter().map(|&k| k as usize).collect();
        let x = solve(&mut fi, &b);
        for f in 0..nf {
            let want = w[inv[f]].0;
            assert_eq!(
                x[f].map(f32::to_bits),
                [0, 1, 2].map(|a| want[a].to_bits()),
                "slot {f}"
            );
        }
    }

    #[test]
    fn rank_one_updates_match_a_fresh_factorization() {
        let (sim, mut fi, p, b) = factored(SkirtSpec::default());
        let (h, nf) = (AUTO_DT, fi.free.len());
        let plain = solve(&mut fi, &b);
        // Contacts on a scattered tenth of the particles, weighted as the solver weighs them.
        let slots: Vec<usize> = (0..nf).step_by(10).collect();
        for &f in &slots {
            let w = CONTACT_WEIGHT * fi.base_diag[f];
            fi.cw[f] += w;
            assert!(fi.factor.as_mut().unwrap().rank1(Isa::detect(), f, w));
        }
        let updated = solve(&mut fi, &b);
        fi.want.copy_from_slice(&fi.cw);
        fi.refactor(sim.cloth(), &sim.mass, &p, h).unwrap();
        let fresh = solve(&mut fi, &b);
        assert!(
            worst(&updated, &fresh) < 1e-4,
            "{}",
            worst(&updated, &fresh)
        );
        assert!(
            worst(&plain, &fresh) > 1e-2,
            "the contacts change the solution"
        );
        // Downdates back to no contact: the plain solution again.
        for &f in &slots {
            let w = fi.cw[f];
            fi.cw[f] = 0.0;
            assert!(fi.factor.as_mut().unwrap().rank1(Isa::detect(), f, -w));
        }
        let back = solve(&mut fi, &b);
        assert!(worst(&back, &plain) < 1e-4, "{}", worst(&back, &plain));
    }

    /// [`UPDATE_LIMIT`] rank-one updates and downdates (particles entering and leaving contact
    /// at random, as a dance makes them) leave the factor solving like a fresh factorization of
    /// the same matrix: the f32 round-off of the updates does not accumulate past the factor's
    /// own (measured: 2e-6 after 512, 1e-5 after 4096 at 96×40; 1.7e-5 at 128×128).
    #[test]
    fn the_update_limit_keeps_the_factor_as_accurate_as_a_fresh_one() {
        let (sim, mut fi, p, b) = factored(SkirtSpec {
            columns: 96,
            rows: 40,
            ..Default::default()
        });
        let nf = fi.free.len();
        let mut rng = 12345u64;
        for _ in 0..UPDATE_LIMIT {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            let f = (rng % nf as u64) as usize;
            let w = if fi.cw[f] > 0.0 {
                -fi.cw[f]
            } else {
                CONTACT_WEIGHT * fi.base_diag[f]
            };
            fi.cw[f] = if w < 0.0 { 0.0 } else { w };
            assert!(fi.factor.as_mut().unwrap().rank1(Isa::detect(), f, w));
        }
        let updated = solve(&mut fi, &b);
        fi.want.copy_from_slice(&fi.cw);
        fi.refactor(sim.cloth(), &sim.mass, &p, AUTO_DT).unwrap();
        let fresh = solve(&mut fi, &b);
        let drift = worst(&updated, &fresh);
        assert!(drift < 5e-5, "{drift}");
    }
}
