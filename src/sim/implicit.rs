//! Backward Euler in the Baraff–Witkin form (Baraff & Witkin 1998, "Large steps in cloth
//! simulation", SIGGRAPH): one Newton step per substep,
//!
//! `(M − h ∂f/∂v − h² ∂f/∂x) Δv = h (f₀ + h ∂f/∂x v₀)`, then `v₁ = v₀ + Δv`, `x₁ = x₀ + h v₁`,
//!
//! solved matrix-free by Jacobi-preconditioned conjugate gradients. A spring's stiffness block is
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
use crate::sim::solver::{SolverHost, SolverView, SubstepSolver};
use crate::sim::Real;

/// CG iteration cap per substep.
pub const CG_MAX_ITERATIONS: usize = 60;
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
    diag: [Vec<Real>; 3],
    b: [Vec<Real>; 3],
    /// Σ n nᵀ of touching capsules per particle: xx, yy, zz, xy, xz, yz.
    contact: [Vec<Real>; 6],
    /// Per family slot: normal and transverse factor α.
    fam: Vec<[Vec<Real>; 4]>,
    list: [Vec<Real>; 4],
    /// CG iterations in the last solve.
    pub last_iterations: usize,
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
            diag: v3(n),
            b: v3(n),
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
fn apply(
    sim: &SolverView<'_>,
    ws: &Workspace,
    w: &[Vec<Real>; 3],
    out: &mut [Vec<Real>; 3],
    a_m: Real,
    a_c: Real,
    a_k: Real,
) {
    let n = sim.particle_count();
    let k_c = sim.params().collision.stiffness;
    let zc = sim.params().collision.damping;
    for i in 0..n {
        let m = sim.mass[i];
        let c = &ws.contact;
        let coef = a_c * 2.0 * zc * (k_c * m).sqrt() + a_k * k_c;
        let (x, y, z) = (w[0][i], w[1][i], w[2][i]);
        out[0][i] = a_m * m * x + coef * (c[0][i] * x + c[3][i] * y + c[4][i] * z);
        out[1][i] = a_m * m * y + coef * (c[3][i] * x + c[1][i] * y + c[5][i] * z);
        out[2][i] = a_m * m * z + coef * (c[4][i] * x + c[5][i] * y + c[2][i] * z);
    }
    apply_springs(&sim.cloth().springs, ws, w, out, a_c, a_k);
    for i in 0..n {
        if sim.inv_mass[i] == 0.0 {
            out[0][i] = 0.0;
            out[1][i] = 0.0;
            out[2][i] = 0.0;
        }
    }
}

/// The springs' part of [`apply`]: `out += Σ [β n nᵀ + γ (I − n nᵀ)](w_i − w_j)`.
fn apply_springs(
    springs: &crate::sim::springs::Springs,
    ws: &Workspace,
    w: &[Vec<Real>; 3],
    out: &mut [Vec<Real>; 3],
    a_c: Real,
    a_k: Real,
) {
    let term = |i: usize,
                j: usize,
                k: Real,
                c: Real,
                nx: Real,
                ny: Real,
                nz: Real,
                alpha: Real,
                out: &mut [Vec<Real>; 3]| {
        let beta = a_c * c + a_k * k;
        let gamma = a_k * k * alpha;
        let d = [w[0][i] - w[0][j], w[1][i] - w[1][j], w[2][i] - w[2][j]];
        let dn = nx * d[0] + ny * d[1] + nz * d[2];
        let s = (beta - gamma) * dn;
        let t = [
            gamma * d[0] + s * nx,
            gamma * d[1] + s * ny,
            gamma * d[2] + s * nz,
        ];
        for a in 0..3 {
            out[a][i] += t[a];
            out[a][j] -= t[a];
        }
    };
    for (f, coef) in springs.families.iter().zip(&ws.fam) {
        for p in 0..f.len() {
            if f.k[p] == 0.0 && f.c[p] == 0.0 {
                continue;
            }
            term(
                p,
                p + f.offset,
                f.k[p],
                f.c[p],
                coef[0][p],
                coef[1][p],
                coef[2][p],
                coef[3][p],
                out,
            );
        }
    }
    let l = &springs.list;
    for s in 0..l.i.len() {
        term(
            l.i[s] as usize,
            l.j[s] as usize,
            l.k[s],
            l.c[s],
            ws.list[0][s],
            ws.list[1][s],
            ws.list[2][s],
            ws.list[3][s],
            out,
        );
    }
}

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

/// The substep once the forces at its start are known.
fn step(sim: &mut SolverView<'_>, ws: &mut Workspace, h: Real) {
    linearize_springs(sim, ws);
    contact_normals(sim, ws);
    right_hand_side(sim, ws, h);
    preconditioner(sim, ws, h);
    ws.last_iterations = conjugate_gradients(sim, ws, h);
    advance(sim, ws, h);
}

/// Spring directions and transverse factors at x₀.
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
fn right_hand_side(sim: &SolverView<'_>, ws: &mut Workspace, h: Real) {
    let n = sim.particle_count();
    let mut kv = std::mem::take(&mut ws.ap);
    {
        let s = sim.state();
        for i in 0..n {
            ws.p[0][i] = s.vx[i];
            ws.p[1][i] = s.vy[i];
            ws.p[2][i] = s.vz[i];
        }
    }
    apply(sim, ws, &ws.p, &mut kv, 0.0, 0.0, 1.0);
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
}

/// Jacobi preconditioner: diagonal of A.
fn preconditioner(sim: &SolverView<'_>, ws: &mut Workspace, h: Real) {
    let n = sim.particle_count();
    let springs = &sim.cloth().springs;
    let k_c = sim.params().collision.stiffness;
    let zc = sim.params().collision.damping;
    for i in 0..n {
        let m = sim.mass[i];
        let coef = h * 2.0 * zc * (k_c * m).sqrt() + h * h * k_c;
        ws.diag[0][i] = m + coef * ws.contact[0][i];
        ws.diag[1][i] = m + coef * ws.contact[1][i];
        ws.diag[2][i] = m + coef * ws.contact[2][i];
    }
    let add = |i: usize,
               j: usize,
               k: Real,
               c: Real,
               nrm: [Real; 3],
               alpha: Real,
               diag: &mut [Vec<Real>; 3]| {
        let beta = h * c + h * h * k;
        let gamma = h * h * k * alpha;
        for a in 0..3 {
            let v = gamma + (beta - gamma) * nrm[a] * nrm[a];
            diag[a][i] += v;
            diag[a][j] += v;
        }
    };
    for (f, coef) in springs.families.iter().zip(&ws.fam) {
        for p in 0..f.len() {
            add(
                p,
                p + f.offset,
                f.k[p],
                f.c[p],
                [coef[0][p], coef[1][p], coef[2][p]],
                coef[3][p],
                &mut ws.diag,
            );
        }
    }
    let l = &springs.list;
    for sp in 0..l.i.len() {
        let nrm = [ws.list[0][sp], ws.list[1][sp], ws.list[2][sp]];
        add(
            l.i[sp] as usize,
            l.j[sp] as usize,
            l.k[sp],
            l.c[sp],
            nrm,
            ws.list[3][sp],
            &mut ws.diag,
        );
    }
}

/// `z = r / diag` (0 where the diagonal is not positive).
fn precondition(ws: &mut Workspace, n: usize) {
    for a in 0..3 {
        for i in 0..n {
            ws.z[a][i] = if ws.diag[a][i] > 0.0 {
                ws.r[a][i] / ws.diag[a][i]
            } else {
                0.0
            };
        }
    }
}

/// Preconditioned CG on `A Δv = b` from Δv = 0; returns the iterations taken.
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
        for it in 0..CG_MAX_ITERATIONS {
            iterations = it + 1;
            apply(sim, ws, &ws.p, &mut ap, 1.0, h, h * h);
            let pap = dot3(&ws.p, &ap);
            if pap <= 0.0 || !pap.is_finite() {
                break;
            }
            let alpha = (rz / pap) as Real;
            for a in 0..3 {
                for i in 0..n {
                    ws.dv[a][i] += alpha * ws.p[a][i];
                    ws.r[a][i] -= alpha * ap[a][i];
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
                for i in 0..n {
                    ws.p[a][i] = ws.z[a][i] + beta * ws.p[a][i];
                }
            }
        }
        ws.ap = ap;
    }
    iterations
}

/// `v₁ = v₀ + Δv`, `x₁ = x₀ + h v₁` on the free particles.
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
