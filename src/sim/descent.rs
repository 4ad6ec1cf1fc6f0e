//! Block descent: backward Euler by block-Jacobi descent with Chebyshev acceleration, the
//! parallel form of Vertex Block Descent (Chen et al. 2024, "Vertex Block Descent", SIGGRAPH),
//! accelerated as in Wang 2015. It is a study of issue 11's second candidate, measured against
//! the local/global method `fast_implicit` chose (`study::descent`, `cloth_bench descent`); it
//! is not a parameter value.
//!
//! A substep minimises `½‖x − y‖²_M / h² + E(x)`, `y = x_n + h v_n`, `E` the springs' energy
//! with the dashpots, drag, gravity, wind and penalty contacts of the explicit integrators: the
//! gradient is their force sweep at `v = (x − x_n)/h`, so the physics is implicit_euler's. Each
//! iteration moves every free particle at once by `−γ H_i⁻¹ ∇_i`, `H_i` a 3×3 bound on its
//! diagonal block of the Hessian: its mass over h², its drag over h, and per spring
//! `k' I + (c/h) uuᵀ` (`k'` the constant in force, with the buckling law below the rest length).
//! No factorization and no global solve: the cost grows linearly with the particle count.
//! Each iteration's sweep also records penetration and pair counts, so a frame's penetration
//! figures include the iterates' (the study reports none of them).
//!
//! Why an isotropic `k' I`: VBD's block keeps the spring's direction,
//! `k' (uuᵀ + max(0, 1 − L₀/L)(I − uuᵀ))`, soft sideways. On the gathered skirt a compressed
//! spring's true sideways curvature is negative, so a Jacobi step along it goes uphill, and the
//! iteration grew 240–1000× per iteration from the first substep (with `|1 − L₀/L|` instead of the
//! positive part too). The isotropic bound majorizes every spring's Hessian, so the step never
//! overshoots, at the price of slow sideways (bending) convergence.

use crate::sim::solver::{chebyshev_weight, SolverHost, SolverView, SubstepSolver};
use crate::sim::springs::Springs;
use crate::sim::Real;

/// A substep whose last iteration still moved a particle further than this (or not at all
/// finitely) diverged and is redone by Newton–CG, m (fast_implicit's bound).
pub const UNSETTLED: Real = crate::sim::fast_implicit::UNSETTLED;

/// The iteration's settings (a study sweeps them). The defaults are the best measured on the
/// dancing skirt at 4 substeps × 32 iterations (hem height RMS against the converged
/// reference): ρ 0.9 → 0.97 → 0.99 gave 4.8 → 2.6 → 1.8 cm at γ = 1; γ 0.5 / 0.7 / 0.9 / 1 at
/// ρ 0.99 gave 3.7 / 2.4 / 1.9 / 1.8 cm; ρ 0.995 and above blew up at 8 × 16 or 4 × 32 (README
/// Speed, "Session 16").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DescentConfig {
    /// Iterations per substep.
    pub iterations: usize,
    /// Relaxation γ of each Jacobi step. The isotropic bound keeps the Jacobi eigenvalues in
    /// [−1, 1); a grid's checkerboard mode sits near −1, where Chebyshev neither damps nor
    /// amplifies it, so γ < 1 moves it inside (γ = 1 was 8 % better on the skirt's hem height, and
    /// left that mode undamped).
    pub relaxation: Real,
    /// Chebyshev spectral-radius estimate ρ (0 = none).
    pub rho: Real,
}

impl Default for DescentConfig {
    fn default() -> Self {
        DescentConfig {
            iterations: 16,
            relaxation: 0.9,
            rho: 0.99,
        }
    }
}

/// What the solver did, summed since it was switched on.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DescentStats {
    /// Iterations (one force sweep each).
    pub iterations: u64,
    /// Substeps that diverged (handed to Newton–CG).
    pub fallbacks: u64,
    /// Largest free particle move of the last iteration of the last substep, m.
    pub last_update: Real,
}

/// The solver's workspace (sized when switched on, and again if the particle count changes).
#[derive(Clone, Debug, Default)]
pub struct BlockDescent {
    /// Settings; `None` leaves implicit_euler to Newton–CG.
    pub config: Option<DescentConfig>,
    /// Counters.
    pub stats: DescentStats,
    /// Start-of-step positions and velocities.
    x0: [Vec<Real>; 3],
    v0: [Vec<Real>; 3],
    /// Previous iterate (Chebyshev).
    prev: [Vec<Real>; 3],
    /// Inverse diagonal blocks, `xx yy zz xy xz yz`; zero for pinned particles.
    inv: [Vec<Real>; 6],
}

impl SubstepSolver for BlockDescent {
    /// Advance by `h`, capsules and pins at the end of the substep. False (state untouched) when
    /// the last iteration moved a particle more than [`UNSETTLED`].
    fn substep<H: SolverHost>(&mut self, host: &mut H, h: Real, time: f64) -> bool {
        let Some(cfg) = self.config else {
            return false;
        };
        if h <= 0.0 {
            return true;
        }
        self.size(host.view().particle_count());
        self.begin(&mut host.view(), h);
        let rho2 = cfg.rho * cfg.rho;
        let mut omega: Real = 1.0;
        let mut last = 0.0;
        for k in 0..cfg.iterations {
            host.evaluate_forces(time);
            // One plain step, then Chebyshev.
            omega = chebyshev_weight(k, 1, rho2, omega);
            last = self.iterate(&mut host.view(), h, omega, cfg.relaxation);
        }
        self.stats.iterations += cfg.iterations as u64;
        self.stats.last_update = last;
        if !last.is_finite() || last > UNSETTLED {
            self.restore(&mut host.view());
            self.stats.fallbacks += 1;
            return false;
        }
        true
    }
}

impl BlockDescent {
    /// Buffers for `n` particles (when switched on, so a substep allocates nothing).
    pub(crate) fn size(&mut self, n: usize) {
        if self.x0[0].len() == n {
            return;
        }
        let all = self.x0.iter_mut().chain(&mut self.v0).chain(&mut self.prev);
        for a in all.chain(&mut self.inv) {
            *a = vec![0.0; n];
        }
    }

    /// Save the start state, place the first iterate at `x_n + h v_n`, take the blocks.
    fn begin(&mut self, sim: &mut SolverView<'_>, h: Real) {
        let s = &mut *sim.state;
        let (xs, vs) = (
            [&mut s.x, &mut s.y, &mut s.z],
            [&mut s.vx, &mut s.vy, &mut s.vz],
        );
        for a in 0..3 {
            self.x0[a].copy_from_slice(xs[a]);
            self.v0[a].copy_from_slice(vs[a]);
            for (i, x) in xs[a].iter_mut().enumerate() {
                if sim.inv_mass[i] > 0.0 {
                    *x += h * vs[a][i];
                }
            }
            self.prev[a].copy_from_slice(xs[a]);
        }
        self.blocks(sim, h);
    }

    /// The inverse diagonal blocks at the current iterate.
    fn blocks(&mut self, sim: &SolverView<'_>, h: Real) {
        let b = &mut self.inv;
        let drag = sim.params.cloth.air_drag;
        for i in 0..sim.particle_count() {
            let d = sim.mass[i] / (h * h) + drag * sim.cloth.area[i] / h;
            for (k, row) in b.iter_mut().enumerate() {
                row[i] = if k < 3 { d } else { 0.0 };
            }
        }
        let s = &*sim.state;
        add_spring_blocks(&sim.cloth.springs, [&s.x, &s.y, &s.z], h, b);
        for i in 0..sim.particle_count() {
            let inv = if sim.inv_mass[i] > 0.0 {
                invert([b[0][i], b[1][i], b[2][i], b[3][i], b[4][i], b[5][i]])
            } else {
                [0.0; 6]
            };
            for (row, v) in b.iter_mut().zip(inv) {
                row[i] = v;
            }
        }
    }

    /// One relaxed Jacobi step from the forces at the current iterate, blended by Chebyshev's
    /// `x ← ω (x + Δ − x_prev) + x_prev`; returns the largest free particle move.
    fn iterate(&mut self, sim: &mut SolverView<'_>, h: Real, omega: Real, gamma: Real) -> Real {
        let s = &mut *sim.state;
        let f = sim.forces;
        let (ih2, ih) = (1.0 / (h * h), 1.0 / h);
        let mut most: Real = 0.0;
        for i in 0..s.x.len() {
            if sim.inv_mass[i] <= 0.0 {
                continue;
            }
            let m = sim.mass[i] * ih2;
            let x = [s.x[i], s.y[i], s.z[i]];
            let fi = [f.fx[i], f.fy[i], f.fz[i]];
            let g: [Real; 3] =
                std::array::from_fn(|a| m * (x[a] - self.x0[a][i] - h * self.v0[a][i]) - fi[a]);
            let b: [Real; 6] = std::array::from_fn(|k| self.inv[k][i]);
            let d = [
                b[0] * g[0] + b[3] * g[1] + b[4] * g[2],
                b[3] * g[0] + b[1] * g[1] + b[5] * g[2],
                b[4] * g[0] + b[5] * g[1] + b[2] * g[2],
            ];
            let mut next = [0.0; 3];
            for a in 0..3 {
                let p = self.prev[a][i];
                next[a] = omega * (x[a] - gamma * d[a] - p) + p;
                most = most.max((next[a] - x[a]).abs());
                self.prev[a][i] = x[a];
            }
            [s.x[i], s.y[i], s.z[i]] = next;
            s.vx[i] = (next[0] - self.x0[0][i]) * ih;
            s.vy[i] = (next[1] - self.x0[1][i]) * ih;
            s.vz[i] = (next[2] - self.x0[2][i]) * ih;
        }
        most
    }

    /// Put the start state back (the substep is handed to Newton–CG).
    fn restore(&self, sim: &mut SolverView<'_>) {
        let s = &mut *sim.state;
        for (dst, src) in [&mut s.x, &mut s.y, &mut s.z].into_iter().zip(&self.x0) {
            dst.copy_from_slice(src);
        }
        for (dst, src) in [&mut s.vx, &mut s.vy, &mut s.vz].into_iter().zip(&self.v0) {
            dst.copy_from_slice(src);
        }
    }
}

/// Every spring's bound `k' I + (c/h) uuᵀ` added at both ends (`k'` with the buckling law).
fn add_spring_blocks(springs: &Springs, x: [&[Real]; 3], h: Real, b: &mut [Vec<Real>; 6]) {
    springs.for_each(|sp| {
        let (i, j) = (sp.i, sp.j);
        let d: [Real; 3] = std::array::from_fn(|a| x[a][j] - x[a][i]);
        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if sp.k <= 0.0 || l <= 0.0 {
            return;
        }
        let ke = if l < sp.rest {
            sp.k * sp.compression
        } else {
            sp.k
        };
        let along = sp.c / h / (l * l);
        let m = [
            ke + along * d[0] * d[0],
            ke + along * d[1] * d[1],
            ke + along * d[2] * d[2],
            along * d[0] * d[1],
            along * d[0] * d[2],
            along * d[1] * d[2],
        ];
        for p in [i, j] {
            for (row, v) in b.iter_mut().zip(m) {
                row[p] += v;
            }
        }
    });
}

/// Inverse of the symmetric 3×3 `xx yy zz xy xz yz` (positive definite here: the mass term).
fn invert(m: [Real; 6]) -> [Real; 6] {
    let [a, e, i, b, c, f] = m;
    let co_a = e * i - f * f;
    let co_b = c * f - b * i;
    let co_c = b * f - c * e;
    let id = 1.0 / (a * co_a + b * co_b + c * co_c);
    [
        co_a * id,
        (a * i - c * c) * id,
        (a * e - b * b) * id,
        co_b * id,
        co_c * id,
        (b * c - a * f) * id,
    ]
}

#[cfg(test)]
mod tests {
    use super::DescentConfig;
    use crate::sim::{Integrator, Real};
    use crate::study::scenes;

    /// One free particle on one spring along it: the bound is the exact Hessian there, so one
    /// full (γ = 1) iteration solves backward Euler, `x₁ = (x₀ + h v₀)/(1 + ω²h²)` (displacement from rest),
    /// `v₁ = (x₁ − x₀)/h`, frame after frame (f64 recurrence as the reference).
    #[test]
    fn one_iteration_solves_a_linear_spring_along_itself() {
        let (m, k, h) = (0.1, 40.0, 1.0 / 60.0);
        let mut sim = scenes::oscillator(m, k, Integrator::ImplicitEuler, h).unwrap();
        scenes::displace(&mut sim, 0.05);
        sim.set_block_descent(Some(DescentConfig {
            iterations: 1,
            relaxation: 1.0,
            rho: 0.0,
        }));
        let rest = sim.state().x[1] as f64 - 0.05;
        let w2h2 = (k / m) as f64 * (h as f64).powi(2);
        let (mut x, mut v) = (0.05f64, 0.0f64);
        let pose = scenes::zero_pose();
        for frame in 0..30 {
            sim.step_frame(&pose, h as f64).unwrap();
            let x1 = (x + h as f64 * v) / (1.0 + w2h2);
            v = (x1 - x) / h as f64;
            x = x1;
            let got = sim.state().x[1] as f64 - rest;
            assert!((got - x).abs() < 1e-6, "frame {frame}: {got} against {x}");
            assert!((sim.state().vx[1] as f64 - v).abs() < 1e-4, "frame {frame}");
        }
        assert_eq!(sim.descent_stats().iterations, 30);
    }

    /// Iterated long enough, the substep solves backward Euler on the swinging sheet: it lands
    /// where Newton–CG (`implicit_euler`, an independent solver of the same equations) does, and
    /// its last iteration moves no particle more than a few f32 ulps. 8 iterations are 40×
    /// further from it, though their last move is under a micrometre too: the slow modes of a
    /// stiff grid barely move per iteration (measured: 0.8 µm and 35 µm from Newton–CG).
    #[test]
    fn iterations_converge_to_the_backward_euler_step() {
        let h: Real = 1.0 / 240.0;
        let pose = scenes::zero_pose();
        let run = |descent: Option<usize>| {
            let mut sim = scenes::pinned_sheet(1.0, 0.3, Integrator::ImplicitEuler, h).unwrap();
            // Swinging: a few frames of Newton–CG from the flat start.
            for _ in 0..3 {
                sim.step_frame(&pose, 4.0 * h as f64).unwrap();
            }
            sim.set_block_descent(descent.map(|iterations| DescentConfig {
                iterations,
                ..Default::default()
            }));
            sim.step_frame(&pose, h as f64).unwrap();
            let s = sim.state();
            let x: Vec<[Real; 3]> = (0..s.x.len()).map(|i| [s.x[i], s.y[i], s.z[i]]).collect();
            (x, sim.descent_stats().last_update)
        };
        let dist = |a: &[[Real; 3]], b: &[[Real; 3]]| {
            a.iter()
                .zip(b)
                .map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<Real>().sqrt())
                .fold(0.0, Real::max)
        };
        let (newton, _) = run(None);
        let (many, settled) = run(Some(3000));
        let (few, _) = run(Some(8));
        assert!(
            dist(&many, &newton) < 1e-5,
            "3000 iterations: {} m from Newton–CG",
            dist(&many, &newton)
        );
        assert!(settled < 1e-6, "3000 iterations: last move {settled} m");
        assert!(dist(&few, &newton) > 10.0 * dist(&many, &newton));
    }
}
