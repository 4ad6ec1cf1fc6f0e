//! Backward Euler in the Baraff–Witkin form (Baraff & Witkin 1998, "Large steps in cloth
//! simulation", SIGGRAPH): one Newton step per substep,
//!
//! `(M − h ∂f/∂v − h² ∂f/∂x) Δv = h (f₀ + h ∂f/∂x v₀)`, then `v₁ = v₀ + Δv`, `x₁ = x₀ + h v₁`,
//!
//! solved matrix-free by conjugate gradients preconditioned with the inverse of each particle's
//! 3×3 diagonal block (block Jacobi: a contact's `n nᵀ` and a spring's direction are not along
//! the axes, so a scalar diagonal misses most of them). A spring's stiffness block is
//! `k [n nᵀ + max(0, 1 − L₀/L)(I − n nᵀ)]`: the transverse (geometric) term is dropped under
//! compression so the system stays positive definite (Choi & Ko 2002). Contacts enter the matrix
//! as their normal stiffness and dashpot `(h c + h² k_c) n nᵀ` on each touching particle, so a
//! large substep cannot make the penalty spring explode; friction stays explicit (capped so it
//! never reverses sliding). Pinned particles are removed from the solve (Baraff–Witkin's filter:
//! their Δv is prescribed and zero within a substep).

// Index loops over parallel SoA arrays read clearer than zipped iterators here.
#![allow(clippy::needless_range_loop)]

use crate::sim::contact::point_capsule;
use crate::sim::forces::TILE;
#[cfg(target_arch = "x86_64")]
use crate::sim::simd::Isa;
use crate::sim::solver::{SolverHost, SolverView, SubstepSolver};
use crate::sim::Real;

/// CG iteration cap per substep: with the block-Jacobi preconditioner the skirt's relative
/// residual at 40 is below what 60 scalar-Jacobi iterations left, and every shape aggregate of
/// the dancing skirt is closer to the reference (README, "Session 12 window").
pub const CG_MAX_ITERATIONS: usize = 40;
/// CG relative residual target.
pub const CG_TOLERANCE: Real = 1e-5;

/// Buffers of the implicit solve (allocated once).
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    dv: [Vec<Real>; 3],
    r: [Vec<Real>; 3],
    p: [Vec<Real>; 3],
    ap: [Vec<Real>; 3],
    z: [Vec<Real>; 3],
    /// Per particle: the inverse of A's 3×3 diagonal block (xx, yy, zz, xy, xz, yz).
    block: [Vec<Real>; 6],
    b: [Vec<Real>; 3],
    /// Σ n nᵀ of touching capsules per particle: xx, yy, zz, xy, xz, yz.
    contact: [Vec<Real>; 6],
    /// Per family slot: normal and transverse factor α.
    fam: Vec<[Vec<Real>; 4]>,
    list: [Vec<Real>; 4],
    /// A family's spring terms in [`apply`] and the sign of its holes (one per slot, so up to
    /// `n`).
    terms: [Vec<Real>; 4],
    /// What the solves did, summed since the simulation was built.
    pub stats: CgStats,
}

/// Conjugate-gradient work of [`Workspace`], summed since the simulation was built (also when
/// `implicit_euler` redoes a substep of `fast_implicit`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CgStats {
    /// Substeps solved.
    pub solves: u64,
    /// CG iterations over them (at most [`CG_MAX_ITERATIONS`] each).
    pub iterations: u64,
}

fn v3(n: usize) -> [Vec<Real>; 3] {
    [vec![0.0; n], vec![0.0; n], vec![0.0; n]]
}

impl Workspace {
    /// Buffers for `n` particles.
    pub fn new(n: usize) -> Self {
        Workspace {
            dv: v3(n),
            r: v3(n),
            p: v3(n),
            ap: v3(n),
            z: v3(n),
            block: std::array::from_fn(|_| vec![0.0; n]),
            b: v3(n),
            terms: std::array::from_fn(|_| vec![0.0; n]),
            contact: [
                vec![0.0; n],
                vec![0.0; n],
                vec![0.0; n],
                vec![0.0; n],
                vec![0.0; n],
                vec![0.0; n],
            ],
            ..Default::default()
        }
    }

    /// Size the per-spring buffers.
    pub fn prepare(&mut self, springs: &crate::sim::springs::Springs) {
        self.fam = springs
            .families
            .iter()
            .map(|f| {
                [
                    vec![0.0; f.len()],
                    vec![0.0; f.len()],
                    vec![0.0; f.len()],
                    vec![0.0; f.len()],
                ]
            })
            .collect();
        let m = springs.list.i.len();
        self.list = [vec![0.0; m], vec![0.0; m], vec![0.0; m], vec![0.0; m]];
    }
}

/// `out = a_m M w + Σ_springs [β n nᵀ + γ (I − n nᵀ)](w_i − w_j) + contact blocks · w` with
/// `β = a_c c + a_k k`, `γ = a_k k α`; pinned rows zeroed.
#[inline(always)]
fn apply(
    sim: &SolverView<'_>,
    ws: &Workspace,
    w: &[Vec<Real>; 3],
    (out, t): (&mut [Vec<Real>; 3], &mut [Vec<Real>; 4]),
    a_m: Real,
    a_c: Real,
    a_k: Real,
) {
    let n = sim.particle_count();
    let k_c = sim.params().collision.stiffness;
    let zc = sim.params().collision.damping;
    // Every array cut to `n` first: without bounds checks in it the loop is vectorized.
    let mass = &sim.mass[..n];
    let c: [&[Real]; 6] = std::array::from_fn(|e| &ws.contact[e][..n]);
    let (wx, wy, wz) = (&w[0][..n], &w[1][..n], &w[2][..n]);
    {
        let [ox, oy, oz] = &mut *out;
        let (ox, oy, oz) = (&mut ox[..n], &mut oy[..n], &mut oz[..n]);
        for i in 0..n {
            let m = mass[i];
            let coef = a_c * 2.0 * zc * (k_c * m).sqrt() + a_k * k_c;
            let (x, y, z) = (wx[i], wy[i], wz[i]);
            ox[i] = a_m * m * x + coef * (c[0][i] * x + c[3][i] * y + c[4][i] * z);
            oy[i] = a_m * m * y + coef * (c[3][i] * x + c[1][i] * y + c[5][i] * z);
            oz[i] = a_m * m * z + coef * (c[4][i] * x + c[5][i] * y + c[2][i] * z);
        }
    }
    apply_springs(&sim.cloth().springs, ws, w, (&mut *out, t), a_c, a_k);
    for i in 0..n {
        if sim.inv_mass[i] == 0.0 {
            out[0][i] = 0.0;
            out[1][i] = 0.0;
            out[2][i] = 0.0;
        }
    }
}

/// One spring in [`apply_springs`]: stiffness, dashpot, direction and transverse factor α.
#[derive(Clone, Copy)]
struct SpringTerm {
    k: Real,
    c: Real,
    n: [Real; 3],
    alpha: Real,
}

impl SpringTerm {
    /// Spring `s` of the stiffness and dashpot arrays `k` and `c` (a family's slots or the
    /// listed springs), with its linearisation `lin` (n, α).
    #[inline(always)]
    fn at(k: &[Real], c: &[Real], lin: [&[Real]; 4], s: usize) -> Self {
        SpringTerm {
            k: k[s],
            c: c[s],
            n: [lin[0][s], lin[1][s], lin[2][s]],
            alpha: lin[3][s],
        }
    }

    /// `(β, γ)` of `T = β n nᵀ + γ (I − n nᵀ)` for the weights `a_c` of `c` and `a_k` of `k`.
    #[inline(always)]
    fn coefficients(&self, a_c: Real, a_k: Real) -> (Real, Real) {
        (a_c * self.c + a_k * self.k, a_k * self.k * self.alpha)
    }
}

/// The four arrays of a linearisation (n, α) as slices, for [`SpringTerm::at`].
#[inline(always)]
fn lanes(lin: &[Vec<Real>; 4]) -> [&[Real]; 4] {
    std::array::from_fn(|e| lin[e].as_slice())
}

/// `out_i += T (w_i − w_j)`, `out_j −= T (w_i − w_j)`, `T = β n nᵀ + γ (I − n nᵀ)`. A function
/// forced inline: as a closure it was not inlined (a call per spring, half of perf's samples),
/// and inlined the default skirt's frame costs 8–17 % less (README, "Session 12 window").
#[inline(always)]
fn spring_term(
    w: &[Vec<Real>; 3],
    out: &mut [Vec<Real>; 3],
    i: usize,
    j: usize,
    s: SpringTerm,
    a_c: Real,
    a_k: Real,
) {
    let d = [w[0][i] - w[0][j], w[1][i] - w[1][j], w[2][i] - w[2][j]];
    let t = transverse(s, d, a_c, a_k);
    for a in 0..3 {
        out[a][i] += t[a];
        out[a][j] -= t[a];
    }
}

/// `T d` for `T = β n nᵀ + γ (I − n nᵀ)`, written `γ d + (β − γ)(n·d) n`.
#[inline(always)]
fn transverse(s: SpringTerm, d: [Real; 3], a_c: Real, a_k: Real) -> [Real; 3] {
    let [nx, ny, nz] = s.n;
    let (beta, gamma) = s.coefficients(a_c, a_k);
    let dn = nx * d[0] + ny * d[1] + nz * d[2];
    let sc = (beta - gamma) * dn;
    [
        gamma * d[0] + sc * nx,
        gamma * d[1] + sc * ny,
        gamma * d[2] + sc * nz,
    ]
}

/// One family's springs `(p, p + o)`: first every `T (w_p − w_{p+o})` into `t`, a loop over
/// contiguous slots that the compiler vectorizes, then each subtracted at its far end and added
/// at its near end. Spring by spring, a particle `q` received the term of slot `q − o` before
/// that of slot `q`; the two passes keep that order, so the bits are those of the spring-by-spring
/// loop. A slot without a spring subtracts +0.0 and adds −0.0 (its term with the sign bit of
/// `t[3]`), both exact no-ops, where a branch would stop the vectorization.
#[inline(always)]
fn family_terms(
    f: &crate::sim::springs::SpringFamily,
    coef: &[Vec<Real>; 4],
    w: &[Vec<Real>; 3],
    out: &mut [Vec<Real>; 3],
    t: &mut [Vec<Real>; 4],
    a_c: Real,
    a_k: Real,
) {
    let (len, o) = (f.len(), f.offset);
    let (k, c) = (&f.k[..len], &f.c[..len]);
    // Cut to `len`: without bounds checks the first pass is vectorized.
    let lin: [&[Real]; 4] = std::array::from_fn(|e| &coef[e][..len]);
    let near = |a: usize| &w[a][..len];
    let far = |a: usize| &w[a][o..o + len];
    let (wx, wy, wz, vx, vy, vz) = (near(0), near(1), near(2), far(0), far(1), far(2));
    let [tx, ty, tz, hole] = t;
    let (tx, ty, tz, hole) = (
        &mut tx[..len],
        &mut ty[..len],
        &mut tz[..len],
        &mut hole[..len],
    );
    for p in 0..len {
        let s = SpringTerm::at(k, c, lin, p);
        let live = k[p] != 0.0 || c[p] != 0.0;
        let d = [wx[p] - vx[p], wy[p] - vy[p], wz[p] - vz[p]];
        let r = transverse(s, d, a_c, a_k);
        tx[p] = if live { r[0] } else { 0.0 };
        ty[p] = if live { r[1] } else { 0.0 };
        tz[p] = if live { r[2] } else { 0.0 };
        hole[p] = if live { 0.0 } else { -0.0 };
    }
    let hole = &*hole;
    for (a, ta) in [&*tx, &*ty, &*tz].into_iter().enumerate() {
        for (x, y) in out[a][o..o + len].iter_mut().zip(ta) {
            *x -= *y;
        }
        for ((x, y), h) in out[a][..len].iter_mut().zip(ta).zip(hole) {
            *x += Real::from_bits(y.to_bits() | h.to_bits());
        }
    }
}

/// The springs' part of [`apply`]: `out += Σ [β n nᵀ + γ (I − n nᵀ)](w_i − w_j)`.
#[inline(always)]
fn apply_springs(
    springs: &crate::sim::springs::Springs,
    ws: &Workspace,
    w: &[Vec<Real>; 3],
    (out, t): (&mut [Vec<Real>; 3], &mut [Vec<Real>; 4]),
    a_c: Real,
    a_k: Real,
) {
    for (f, coef) in springs.families.iter().zip(&ws.fam) {
        family_terms(f, coef, w, out, t, a_c, a_k);
    }
    let (l, lin) = (&springs.list, lanes(&ws.list));
    for s in 0..l.i.len() {
        let t = SpringTerm::at(&l.k, &l.c, lin, s);
        spring_term(w, out, l.i[s] as usize, l.j[s] as usize, t, a_c, a_k);
    }
}

#[inline(always)]
fn dot3(a: &[Vec<Real>; 3], b: &[Vec<Real>; 3]) -> f64 {
    let mut s = 0.0f64;
    for k in 0..3 {
        s += a[k]
            .iter()
            .zip(&b[k])
            .map(|(x, y)| (*x as f64) * (*y as f64))
            .sum::<f64>();
    }
    s
}

impl SubstepSolver for Workspace {
    /// One backward Euler substep of length `h` (capsules already placed at the substep's
    /// end). Always carries the substep.
    fn substep<H: SolverHost>(&mut self, host: &mut H, h: Real, time: f64) -> bool {
        host.evaluate_forces(time);
        let mut sim = host.view();
        step(&mut sim, self, h);
        true
    }
}

/// The substep once the forces at its start are known, compiled for AVX2 where the CPU has
/// it: the same operations (no FMA), so the same bits, on 8 lanes instead of SSE's 4.
fn step(sim: &mut SolverView<'_>, ws: &mut Workspace, h: Real) {
    #[cfg(target_arch = "x86_64")]
    if sim.isa != Isa::Scalar {
        // SAFETY: AVX2 was detected (AVX-512 CPUs have it).
        return unsafe { step_avx2(sim, ws, h) };
    }
    step_with(sim, ws, h);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn step_avx2(sim: &mut SolverView<'_>, ws: &mut Workspace, h: Real) {
    step_with(sim, ws, h);
}

/// [`step`]'s body; it and the functions it calls are inlined into each instruction set's copy.
#[inline(always)]
fn step_with(sim: &mut SolverView<'_>, ws: &mut Workspace, h: Real) {
    linearize_springs(sim, ws);
    contact_normals(sim, ws);
    right_hand_side(sim, ws, h);
    preconditioner(sim, ws, h);
    let iterations = conjugate_gradients(sim, ws, h);
    ws.stats.solves += 1;
    ws.stats.iterations += iterations as u64;
    advance(sim, ws, h);
}

/// Spring directions and transverse factors at x₀.
#[inline(always)]
fn linearize_springs(sim: &SolverView<'_>, ws: &mut Workspace) {
    let s = sim.state();
    let springs = &sim.cloth().springs;
    let fill = |i: usize, j: usize, rest: Real, out: &mut [Vec<Real>; 4], slot: usize| {
        let d = [s.x[j] - s.x[i], s.y[j] - s.y[i], s.z[j] - s.z[i]];
        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let inv = 1.0 / l.max(1e-9);
        out[0][slot] = d[0] * inv;
        out[1][slot] = d[1] * inv;
        out[2][slot] = d[2] * inv;
        out[3][slot] = if l > 1e-9 {
            (1.0 - rest / l).max(0.0)
        } else {
            0.0
        };
    };
    for (f, coef) in springs.families.iter().zip(ws.fam.iter_mut()) {
        for p in 0..f.len() {
            fill(p, p + f.offset, f.rest[p], coef, p);
        }
    }
    let l = &springs.list;
    for sp in 0..l.i.len() {
        fill(
            l.i[sp] as usize,
            l.j[sp] as usize,
            l.rest[sp],
            &mut ws.list,
            sp,
        );
    }
}

/// Σ n nᵀ of the capsules each particle touches at x₀.
#[inline(always)]
fn contact_normals(sim: &SolverView<'_>, ws: &mut Workspace) {
    let n = sim.particle_count();
    let s = sim.state();
    ws.contact
        .iter_mut()
        .for_each(|c| c.iter_mut().for_each(|v| *v = 0.0));
    let skin = sim.params().collision.thickness;
    for (c, frame) in sim.cap_frames.iter().enumerate() {
        if !sim.active_capsules()[c] {
            continue;
        }
        for t in 0..n.div_ceil(TILE) {
            for i in t * TILE..((t + 1) * TILE).min(n) {
                let k = point_capsule(frame, [s.x[i], s.y[i], s.z[i]]);
                if k.distance - skin < 0.0 {
                    let nn = k.normal;
                    ws.contact[0][i] += nn[0] * nn[0];
                    ws.contact[1][i] += nn[1] * nn[1];
                    ws.contact[2][i] += nn[2] * nn[2];
                    ws.contact[3][i] += nn[0] * nn[1];
                    ws.contact[4][i] += nn[0] * nn[2];
                    ws.contact[5][i] += nn[1] * nn[2];
                }
            }
        }
    }
}

/// b = h (f₀ + h K v₀), and K v₀ = −apply(v₀; a_k = 1).
#[inline(always)]
fn right_hand_side(sim: &SolverView<'_>, ws: &mut Workspace, h: Real) {
    let n = sim.particle_count();
    let mut kv = std::mem::take(&mut ws.ap);
    let mut terms = std::mem::take(&mut ws.terms);
    {
        let s = sim.state();
        for i in 0..n {
            ws.p[0][i] = s.vx[i];
            ws.p[1][i] = s.vy[i];
            ws.p[2][i] = s.vz[i];
        }
    }
    apply(sim, ws, &ws.p, (&mut kv, &mut terms), 0.0, 0.0, 1.0);
    for i in 0..n {
        let free = sim.inv_mass[i] > 0.0;
        let f = sim.forces;
        let fv = [f.fx[i], f.fy[i], f.fz[i]];
        for a in 0..3 {
            ws.b[a][i] = if free {
                h * (fv[a] - h * kv[a][i])
            } else {
                0.0
            };
        }
    }
    ws.ap = kv;
    ws.terms = terms;
}

/// Block-Jacobi preconditioner: A's 3×3 diagonal block per particle (mass, contact `n nᵀ`,
/// each spring's `β n nᵀ + γ (I − n nᵀ)`), inverted.
#[inline(always)]
fn preconditioner(sim: &SolverView<'_>, ws: &mut Workspace, h: Real) {
    let n = sim.particle_count();
    let springs = &sim.cloth().springs;
    let k_c = sim.params().collision.stiffness;
    let zc = sim.params().collision.damping;
    for i in 0..n {
        let m = sim.mass[i];
        let coef = h * 2.0 * zc * (k_c * m).sqrt() + h * h * k_c;
        for e in 0..6 {
            ws.block[e][i] = (if e < 3 { m } else { 0.0 }) + coef * ws.contact[e][i];
        }
    }
    // The same block T as the product's spring term (`spring_term`), at a_c = h, a_k = h².
    let add = |i: usize, j: usize, s: SpringTerm, block: &mut [Vec<Real>; 6]| {
        let (beta, gamma) = s.coefficients(h, h * h);
        for (e, (a, b)) in BLOCK_ENTRIES.into_iter().enumerate() {
            let v = (if a == b { gamma } else { 0.0 }) + (beta - gamma) * s.n[a] * s.n[b];
            block[e][i] += v;
            block[e][j] += v;
        }
    };
    for (f, coef) in springs.families.iter().zip(&ws.fam) {
        let lin = lanes(coef);
        for p in 0..f.len() {
            let s = SpringTerm::at(&f.k, &f.c, lin, p);
            add(p, p + f.offset, s, &mut ws.block);
        }
    }
    let (l, lin) = (&springs.list, lanes(&ws.list));
    for sp in 0..l.i.len() {
        let s = SpringTerm::at(&l.k, &l.c, lin, sp);
        add(l.i[sp] as usize, l.j[sp] as usize, s, &mut ws.block);
    }
    invert_blocks(&mut ws.block, n);
}

/// The entries of a symmetric 3×3 block in storage order.
const BLOCK_ENTRIES: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];

/// Each symmetric 3×3 block into its inverse (adjugate over determinant, in f64); a block that
/// is not positive definite becomes 0, so its particle's residual is not used.
#[inline(always)]
fn invert_blocks(b: &mut [Vec<Real>; 6], n: usize) {
    for i in 0..n {
        let [xx, yy, zz, xy, xz, yz] = [0, 1, 2, 3, 4, 5].map(|e| b[e][i] as f64);
        let adj = [
            yy * zz - yz * yz,
            xx * zz - xz * xz,
            xx * yy - xy * xy,
            xz * yz - xy * zz,
            xy * yz - xz * yy,
            xy * xz - xx * yz,
        ];
        let det = xx * adj[0] + xy * adj[3] + xz * adj[4];
        // Sylvester: the leading minors xx, xx·yy − xy² and det are positive.
        let spd = xx > 0.0 && adj[2] > 0.0 && det > 0.0 && det.is_finite();
        for e in 0..6 {
            b[e][i] = if spd { (adj[e] / det) as Real } else { 0.0 };
        }
    }
}

/// `z = B⁻¹ r`, particle by particle.
#[inline(always)]
fn precondition(ws: &mut Workspace, n: usize) {
    let (b, r) = (&ws.block, &ws.r);
    for i in 0..n {
        let (x, y, z) = (r[0][i], r[1][i], r[2][i]);
        ws.z[0][i] = b[0][i] * x + b[3][i] * y + b[4][i] * z;
        ws.z[1][i] = b[3][i] * x + b[1][i] * y + b[5][i] * z;
        ws.z[2][i] = b[4][i] * x + b[5][i] * y + b[2][i] * z;
    }
}

/// Preconditioned CG on `A Δv = b` from Δv = 0; returns the iterations taken.
#[inline(always)]
fn conjugate_gradients(sim: &SolverView<'_>, ws: &mut Workspace, h: Real) -> usize {
    let n = sim.particle_count();
    for a in 0..3 {
        ws.dv[a].iter_mut().for_each(|v| *v = 0.0);
        ws.r[a].copy_from_slice(&ws.b[a]);
    }
    precondition(ws, n);
    for a in 0..3 {
        ws.p[a].copy_from_slice(&ws.z[a]);
    }
    let b_norm = dot3(&ws.b, &ws.b).sqrt();
    let mut rz = dot3(&ws.r, &ws.z);
    let mut iterations = 0;
    if b_norm > 0.0 {
        let mut ap = std::mem::take(&mut ws.ap);
        let mut terms = std::mem::take(&mut ws.terms);
        for it in 0..CG_MAX_ITERATIONS {
            iterations = it + 1;
            apply(sim, ws, &ws.p, (&mut ap, &mut terms), 1.0, h, h * h);
            let pap = dot3(&ws.p, &ap);
            if pap <= 0.0 || !pap.is_finite() {
                break;
            }
            let alpha = (rz / pap) as Real;
            // Zipped rather than indexed: without bounds checks these loops are vectorized.
            for a in 0..3 {
                let dv_r = ws.dv[a].iter_mut().zip(ws.r[a].iter_mut());
                for ((dv, r), (p, ap)) in dv_r.zip(ws.p[a].iter().zip(&ap[a])) {
                    *dv += alpha * *p;
                    *r -= alpha * *ap;
                }
            }
            if dot3(&ws.r, &ws.r).sqrt() <= CG_TOLERANCE as f64 * b_norm {
                break;
            }
            precondition(ws, n);
            let rz_new = dot3(&ws.r, &ws.z);
            let beta = (rz_new / rz) as Real;
            rz = rz_new;
            for a in 0..3 {
                for (p, z) in ws.p[a].iter_mut().zip(&ws.z[a]) {
                    *p = *z + beta * *p;
                }
            }
        }
        ws.ap = ap;
        ws.terms = terms;
    }
    iterations
}

/// `v₁ = v₀ + Δv`, `x₁ = x₀ + h v₁` on the free particles.
#[inline(always)]
fn advance(sim: &mut SolverView<'_>, ws: &Workspace, h: Real) {
    let n = sim.particle_count();
    let s = &mut sim.state;
    for i in 0..n {
        if sim.inv_mass[i] == 0.0 {
            continue;
        }
        s.vx[i] += ws.dv[0][i];
        s.vy[i] += ws.dv[1][i];
        s.vz[i] += ws.dv[2][i];
        s.x[i] += h * s.vx[i];
        s.y[i] += h * s.vy[i];
        s.z[i] += h * s.vz[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{BodyModel, GarmentSpec, Integrator, SimParams, Simulation, SkirtSpec};

    /// The default skirt on the built-in dancer after `frames` frames of implicit Euler.
    fn danced_skirt(frames: usize) -> Simulation {
        let p = SimParams {
            integrator: Integrator::ImplicitEuler,
            ..Default::default()
        };
        let spec = GarmentSpec::Skirt(SkirtSpec::default());
        let dancer = crate::skeleton::demo::HulaDancer::default();
        let mut sim =
            Simulation::new(&spec, BodyModel::default_adult(), p, &dancer.pose_at(0.0)).unwrap();
        for f in 1..=frames {
            sim.step_frame(&dancer.pose_at(f as f64 / 60.0), 1.0 / 60.0)
                .unwrap();
        }
        sim
    }

    /// The counters sum every substep's solve, each of 1 to [`CG_MAX_ITERATIONS`] iterations.
    #[test]
    fn the_counters_sum_every_solve() {
        let sim = danced_skirt(6);
        let cg = sim.implicit_stats();
        assert_eq!(cg.solves, sim.stats().substeps);
        assert!(cg.solves >= 6, "{cg:?}");
        let most = cg.solves * CG_MAX_ITERATIONS as u64;
        assert!(
            cg.iterations >= cg.solves && cg.iterations <= most,
            "{cg:?}"
        );
    }

    /// The two passes of [`family_terms`] give the bits of the spring-by-spring loop they
    /// replaced (each slot's term added at `p` and subtracted at `p + offset`, a slot without a
    /// spring skipped), on a vector with zeros of both signs among its values.
    #[test]
    fn family_passes_give_the_spring_by_spring_bits() {
        let mut sim = danced_skirt(10);
        let mut ws = std::mem::take(&mut sim.implicit);
        let view = SolverHost::view(&mut sim);
        let n = view.particle_count();
        linearize_springs(&view, &mut ws);
        let springs = &view.cloth().springs;
        let mut seed = 7u32;
        let w: [Vec<Real>; 3] = std::array::from_fn(|_| {
            (0..n)
                .map(|i| {
                    seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    match i % 11 {
                        0 => 0.0,
                        5 => -0.0,
                        _ => (seed >> 8) as Real / (1u32 << 24) as Real - 0.5,
                    }
                })
                .collect()
        });
        // x starts at −0.0 everywhere: a slot without a spring must leave it so.
        let start: [Vec<Real>; 3] = std::array::from_fn(|a| match a {
            0 => vec![-0.0; n],
            _ => w[(a + 1) % 3].clone(),
        });
        let (a_c, a_k) = (1.0 / 240.0, 1.0 / 240.0 / 240.0);
        let mut reference = start.clone();
        for (f, coef) in springs.families.iter().zip(&ws.fam) {
            for p in 0..f.len() {
                if f.k[p] == 0.0 && f.c[p] == 0.0 {
                    continue;
                }
                let s = SpringTerm::at(&f.k, &f.c, lanes(coef), p);
                spring_term(&w, &mut reference, p, p + f.offset, s, a_c, a_k);
            }
        }
        let mut out = start;
        let mut terms = std::array::from_fn(|_| vec![0.0; n]);
        for (f, coef) in springs.families.iter().zip(&ws.fam) {
            family_terms(f, coef, &w, &mut out, &mut terms, a_c, a_k);
        }
        let holes = springs
            .families
            .iter()
            .flat_map(|f| &f.k)
            .filter(|k| **k == 0.0);
        assert!(holes.count() > 0, "some slots have no spring");
        for a in 0..3 {
            let bits = |v: &[Real]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&out[a]), bits(&reference[a]), "coordinate {a}");
        }
    }

    /// The preconditioner inverts A's own 3×3 diagonal blocks, read off the matrix-free
    /// operator CG uses (A applied to unit vectors), at particles with and without contact.
    #[test]
    fn the_preconditioner_inverts_the_operators_diagonal_blocks() {
        let mut sim = danced_skirt(20);
        let mut ws = std::mem::take(&mut sim.implicit);
        let h = 1.0 / 240.0;
        let view = SolverHost::view(&mut sim);
        let n = view.particle_count();
        linearize_springs(&view, &mut ws);
        contact_normals(&view, &mut ws);
        preconditioner(&view, &mut ws, h);
        let touching = (0..n).filter(|&i| (0..3).any(|e| ws.contact[e][i] > 0.0));
        let free = (0..n).filter(|&i| view.inv_mass[i] > 0.0);
        let picks: Vec<usize> = touching.take(5).chain(free.step_by(97)).collect();
        assert!(picks.len() > 5, "the dancer's hips touch the skirt");
        let (mut e, mut out) = (v3(n), v3(n));
        let mut terms = std::array::from_fn(|_| vec![0.0; n]);
        for &i in &picks {
            // Column (i, b) of A, at particle i: the block's column b.
            let mut block = [[0.0f64; 3]; 3];
            for b in 0..3 {
                e[b][i] = 1.0;
                apply(&view, &ws, &e, (&mut out, &mut terms), 1.0, h, h * h);
                e[b][i] = 0.0;
                for a in 0..3 {
                    block[a][b] = out[a][i] as f64;
                }
            }
            let inv = |a: usize, b: usize| {
                let k = BLOCK_ENTRIES
                    .iter()
                    .position(|&(r, c)| (r, c) == (a.min(b), a.max(b)));
                ws.block[k.unwrap()][i] as f64
            };
            for a in 0..3 {
                for b in 0..3 {
                    let prod: f64 = (0..3).map(|k| inv(a, k) * block[k][b]).sum();
                    let want = if a == b { 1.0 } else { 0.0 };
                    assert!((prod - want).abs() < 1e-4, "particle {i} ({a},{b}): {prod}");
                }
            }
        }
    }

    #[test]
    fn a_block_that_is_not_positive_definite_is_not_used() {
        // diag(1, −1, 1), and a singular block.
        let mut b: [Vec<Real>; 6] = [
            vec![1.0, 1.0, 2.0],
            vec![-1.0, 1.0, 3.0],
            vec![1.0, 0.0, 4.0],
            vec![0.0, 1.0, 0.5],
            vec![0.0, 0.0, 0.25],
            vec![0.0, 0.0, 0.125],
        ];
        invert_blocks(&mut b, 3);
        assert!((0..6).all(|e| b[e][0] == 0.0 && b[e][1] == 0.0));
        assert!((0..6).any(|e| b[e][2] != 0.0));
    }
}
