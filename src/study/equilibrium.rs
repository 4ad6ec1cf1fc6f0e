//! The static equilibrium of a spring net under gravity, by damped Newton's method in `f64`.
//!
//! Minimises `E(x) = Σ_springs ½ k (|x_j − x_i| − L₀)² − Σ_free m g·x` over the free particles
//! (pinned ones stay where they are), with the engine's own springs, rest lengths, constants and
//! masses. The full Hessian (axial plus geometric term) is assembled densely — the study nets
//! are small — and Levenberg-regularised where it is not positive definite; each step is
//! accepted only if it lowers `E`. Converged means the largest force residual is below
//! `tolerance` (N) and the last step below `tolerance` (m).

use nalgebra::{DMatrix, DVector};

use crate::sim::Simulation;
use crate::study::StudyError;

/// The result of [`solve`].
#[derive(Clone, Debug)]
pub struct Equilibrium {
    /// Positions of all particles (pinned ones as given), m.
    pub x: Vec<[f64; 3]>,
    /// Largest force residual at the end, N.
    pub residual: f64,
    /// Largest coordinate change of the last step, m.
    pub last_step: f64,
    /// Newton iterations.
    pub iterations: usize,
}

struct Net {
    springs: Vec<(usize, usize, f64, f64)>,
    mass: Vec<f64>,
    gravity: [f64; 3],
    /// Index of each particle's first unknown, or None when pinned.
    slot: Vec<Option<usize>>,
}

impl Net {
    fn energy(&self, x: &[[f64; 3]]) -> f64 {
        let mut e = 0.0;
        for &(i, j, k, l0) in &self.springs {
            let d = sub(x[j], x[i]);
            let l = norm(d);
            e += 0.5 * k * (l - l0).powi(2);
        }
        for (i, p) in x.iter().enumerate() {
            if self.slot[i].is_some() {
                e -= self.mass[i] * dot(self.gravity, *p);
            }
        }
        e
    }

    /// Gradient and Hessian over the unknowns.
    fn derivatives(&self, x: &[[f64; 3]], dof: usize) -> (DVector<f64>, DMatrix<f64>) {
        let mut g = DVector::zeros(dof);
        let mut h = DMatrix::zeros(dof, dof);
        for &(i, j, k, l0) in &self.springs {
            let d = sub(x[j], x[i]);
            let l = norm(d).max(1e-15);
            let n = [d[0] / l, d[1] / l, d[2] / l];
            let f = k * (l - l0);
            let alpha = 1.0 - l0 / l;
            let mut block = [[0.0; 3]; 3];
            for (a, row) in block.iter_mut().enumerate() {
                for (b, v) in row.iter_mut().enumerate() {
                    let id = if a == b { 1.0 } else { 0.0 };
                    *v = k * (n[a] * n[b] + alpha * (id - n[a] * n[b]));
                }
            }
            // dE/dx_j = f n, dE/dx_i = −f n; Hessian [[B, −B], [−B, B]].
            let ends = [(i, -1.0), (j, 1.0)];
            for &(p, sp) in &ends {
                let Some(sp_slot) = self.slot[p] else {
                    continue;
                };
                for a in 0..3 {
                    g[sp_slot + a] += sp * f * n[a];
                }
                for &(q, sq) in &ends {
                    let Some(sq_slot) = self.slot[q] else {
                        continue;
                    };
                    for a in 0..3 {
                        for b in 0..3 {
                            h[(sp_slot + a, sq_slot + b)] += sp * sq * block[a][b];
                        }
                    }
                }
            }
        }
        for (i, s) in self.slot.iter().enumerate() {
            if let Some(s) = s {
                for a in 0..3 {
                    g[s + a] -= self.mass[i] * self.gravity[a];
                }
            }
        }
        (g, h)
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// `sim`'s spring net in f64 (active springs only), and its number of free coordinates.
fn net_of(sim: &Simulation) -> (Net, usize) {
    let springs = &sim.cloth().springs;
    let mut list = Vec::new();
    for f in &springs.families {
        for p in 0..f.len() {
            if f.k[p] > 0.0 {
                list.push((p, p + f.offset, f.k[p] as f64, f.rest[p] as f64));
            }
        }
    }
    let l = &springs.list;
    for s in 0..l.i.len() {
        if l.k[s] > 0.0 {
            list.push((
                l.i[s] as usize,
                l.j[s] as usize,
                l.k[s] as f64,
                l.rest[s] as f64,
            ));
        }
    }
    let mass: Vec<f64> = sim.masses().iter().map(|m| *m as f64).collect();
    let mut dof = 0;
    let slot = mass
        .iter()
        .map(|m| {
            if *m > 0.0 {
                dof += 3;
                Some(dof - 3)
            } else {
                None
            }
        })
        .collect();
    let g = sim.params().gravity;
    let net = Net {
        springs: list,
        mass,
        gravity: [g[0] as f64, g[1] as f64, g[2] as f64],
        slot,
    };
    (net, dof)
}

/// The equilibrium of `sim`'s spring net (its current constants, masses and gravity; no
/// contacts), starting from its current state.
pub fn solve(
    sim: &Simulation,
    tolerance: f64,
    max_iterations: usize,
) -> Result<Equilibrium, StudyError> {
    let (net, dof) = net_of(sim);
    let mut x = crate::study::output::positions(sim);
    let mut mu = 0.0f64;
    let mut last_step = f64::INFINITY;
    for it in 0..max_iterations {
        let (grad, hess) = net.derivatives(&x, dof);
        let residual = grad.amax();
        if residual < tolerance && last_step < tolerance {
            return Ok(Equilibrium {
                x,
                residual,
                last_step,
                iterations: it,
            });
        }
        let e0 = net.energy(&x);
        let scale = hess.diagonal().amax().max(1e-12);
        let mut accepted = false;
        for _ in 0..60 {
            let mut a = hess.clone();
            for d in 0..dof {
                a[(d, d)] += mu * scale;
            }
            let Some(ch) = a.cholesky() else {
                mu = if mu == 0.0 { 1e-10 } else { mu * 10.0 };
                continue;
            };
            let step = ch.solve(&(-&grad));
            let mut trial = x.clone();
            for (i, s) in net.slot.iter().enumerate() {
                if let Some(s) = s {
                    for a in 0..3 {
                        trial[i][a] += step[s + a];
                    }
                }
            }
            let e1 = net.energy(&trial);
            // Near the minimum E stops resolving in f64; accept steps that do not raise it.
            if e1 <= e0 + 1e-14 * e0.abs().max(1.0) {
                last_step = step.amax();
                x = trial;
                mu = if mu < 1e-10 { 0.0 } else { mu * 0.1 };
                accepted = true;
                break;
            }
            mu = if mu == 0.0 { 1e-10 } else { mu * 10.0 };
        }
        if !accepted {
            return Err(StudyError::Equilibrium(format!(
                "no descent step at iteration {it} (residual {residual:.3e} N)"
            )));
        }
    }
    Err(StudyError::Equilibrium(format!(
        "not converged to {tolerance:e} in {max_iterations} iterations"
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::garment::{Pins, SheetSpec};
    use crate::sim::{GarmentSpec, SimParams};
    use crate::study::scenes::{no_body, zero_pose};

    #[test]
    fn a_mass_on_a_spring_hangs_at_its_static_stretch() {
        // One free particle on a spring of rest length 0.5 m to a pinned one, starting level.
        let mut sheet = SheetSpec::hanging(2, 1, 0.5, 0.0, 1.0);
        sheet.pins = Pins::Indices(vec![0]);
        let mut p = SimParams::default();
        p.cloth.stretch_stiffness = 40.0;
        p.cloth.shear_stiffness = 0.0;
        p.cloth.bend_stiffness = 0.0;
        p.cloth.mass = 0.2;
        let sim = Simulation::new(&GarmentSpec::Sheet(sheet), no_body(), p, &zero_pose()).unwrap();
        let k = sim.cloth().springs.families[0].k[0] as f64;
        let m = sim.masses()[1] as f64;
        let eq = solve(&sim, 1e-9, 100).unwrap();
        let pin = eq.x[0];
        let want_drop = 0.5 + m * 9.81 / k;
        let got = eq.x[1];
        assert!((got[0] - pin[0]).abs() < 1e-9, "{got:?}");
        assert!(
            ((pin[2] - got[2]) - want_drop).abs() < 1e-6,
            "{got:?} vs drop {want_drop}"
        );
        assert!(eq.residual < 1e-9);
    }
}
