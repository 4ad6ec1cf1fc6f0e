//! Stability bounds for the explicit integrators, and the automatic substep.
//!
//! For an undamped oscillator `ω = √(k/m)`: symplectic (FB) Euler is stable iff `ω·dt < 2`;
//! with a dashpot of damping ratio ζ (explicit in the velocity) the bound becomes
//! `ω·dt < 2(√(1+ζ²) − ζ)` (Jury's test on the 2×2 update matrix: trace and determinant).
//! Explicit Euler grows for every dt without damping; with ratio ζ it needs `ω·dt < 2ζ`.
//! RK4's real-axis limit is `ω·dt < 2.785`.
//!
//! For the cloth, each particle gets `ω_i² = (Σ_springs k + k_contact)/m_i` (the diagonal of
//! `M⁻¹K`, which for grids matches the exact `λmax` for tension alone and is conservative with
//! shear and bending: see `shared/notes/cloth.md`) and the tightest particle sets the bound. The
//! exact `λmax` of the actual system is available by power iteration ([`lambda_max`]).

use crate::sim::garment::{Cloth, GarmentSpec};
use crate::sim::params::{Integrator, SimParams};
use crate::sim::springs::Springs;
use crate::sim::Real;

/// Stability bound of a parameter set.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Bound {
    /// Largest per-particle angular frequency, rad/s.
    pub omega_max: Real,
    /// Damping ratio at that particle.
    pub zeta: Real,
    /// Index of the particle that sets the bound.
    pub particle: usize,
    /// Largest stable FB Euler substep, s.
    pub dt_fb_euler: Real,
    /// Largest stable explicit Euler substep, s (0 if none is stable without damping).
    pub dt_euler: Real,
    /// Largest stable RK4 substep, s.
    pub dt_rk4: Real,
}

/// Substep used by backward Euler when `sim.dt = 0`: it is stable for any substep, so this is an
/// accuracy choice (4 ms, a quarter of a 60 Hz frame).
pub const IMPLICIT_AUTO_DT: Real = 1.0 / 240.0;

impl Bound {
    /// The bound for one integrator (before the safety factor).
    pub fn dt_for(&self, integrator: Integrator) -> Real {
        match integrator {
            Integrator::FbEuler => self.dt_fb_euler,
            Integrator::Euler => {
                if self.dt_euler > 0.0 {
                    self.dt_euler
                } else {
                    // Undamped explicit Euler is unstable at any dt; run it at FB Euler's bound,
                    // as the paper did, and let it show its growth.
                    self.dt_fb_euler
                }
            }
            Integrator::Rk4 => self.dt_rk4,
            Integrator::ImplicitEuler => IMPLICIT_AUTO_DT.max(self.dt_fb_euler),
            Integrator::FastImplicit => crate::sim::fast_implicit::AUTO_DT,
        }
    }

    /// The largest fixed substep `integrator` can carry, or `None` when any substep is stable
    /// (the implicit schemes). Explicit Euler, unstable at any dt without damping, is allowed
    /// up to the substep it runs at automatically (FB Euler's bound), as the paper's baseline.
    pub fn fixed_dt_limit(&self, integrator: Integrator) -> Option<Real> {
        if integrator.is_implicit() {
            None
        } else {
            Some(self.dt_for(integrator))
        }
    }
}

/// A fixed substep the integrator cannot carry.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "sim.dt = {dt} s is above {integrator}'s stability bound {limit:.4e} s for this garment and \
     material (the stiffest particle's ω·dt limit); set sim.dt ≤ {limit:.4e}, 0 (automatic), or \
     an implicit integrator (fast_implicit, implicit_euler)"
)]
pub struct UnstableDt {
    /// Integrator name.
    pub integrator: &'static str,
    /// The fixed substep, s.
    pub dt: Real,
    /// The largest stable substep, s.
    pub limit: Real,
}

/// Check a fixed `sim.dt` against the bound of `integrator` on `cloth` with these masses.
pub fn check_dt(bound: &Bound, p: &SimParams) -> Result<(), UnstableDt> {
    if p.dt <= 0.0 {
        return Ok(());
    }
    match bound.fixed_dt_limit(p.integrator) {
        Some(limit) if p.dt > limit => Err(UnstableDt {
            integrator: p.integrator.name(),
            dt: p.dt,
            limit,
        }),
        _ => Ok(()),
    }
}

/// The bound of a garment under parameters, as a [`Simulation`](crate::sim::Simulation) of it
/// computes it (masses by area, no mass scaling). `None` for a garment that cannot be built.
pub fn garment_bound(garment: &GarmentSpec, p: &SimParams) -> Option<Bound> {
    let mut cloth = Cloth::build(garment).ok()?;
    let total = cloth.total_area().max(1e-12);
    let n = cloth.len();
    let mut mass = vec![0.0; n];
    let mut contact_damping = vec![0.0; n];
    for i in 0..n {
        let m = p.cloth.mass * cloth.area[i] / total;
        mass[i] = if cloth.pinned[i] { 0.0 } else { m };
        contact_damping[i] = 2.0 * p.collision.damping * (p.collision.stiffness * m).sqrt();
    }
    let c = &p.cloth;
    cloth.springs.set_stiffness(
        [c.stretch_stiffness, c.shear_stiffness, c.bend_stiffness],
        c.damping,
        &mass,
    );
    Some(per_particle_bound(&cloth, &mass, &contact_damping, p))
}

/// A fixed `sim.dt` of `p` that the garment cannot carry under its integrator.
pub fn check_fixed_dt(garment: &GarmentSpec, p: &SimParams) -> Result<(), UnstableDt> {
    match garment_bound(garment, p) {
        Some(b) => check_dt(&b, p),
        None => Ok(()),
    }
}

/// FB Euler's bound for one damped oscillator.
pub fn fb_euler_bound(omega: Real, zeta: Real) -> Real {
    2.0 * ((1.0 + zeta * zeta).sqrt() - zeta) / omega
}

/// The per-particle bound of the current parameters.
pub fn per_particle_bound(
    cloth: &Cloth,
    mass: &[Real],
    contact_damping: &[Real],
    p: &SimParams,
) -> Bound {
    let n = cloth.len();
    let mut k_sum = vec![0.0; n];
    let mut c_sum = vec![0.0; n];
    cloth.springs.per_particle_sums(&mut k_sum, &mut c_sum);
    // Self contacts add their penalty springs (several at once between two layers).
    let self_k = if p.cloth.self_collision.enabled_for(cloth) {
        crate::sim::self_contact::CONTACTS_IN_BOUND * p.collision.stiffness
    } else {
        0.0
    };
    let mut best = Bound {
        dt_fb_euler: Real::INFINITY,
        dt_euler: Real::INFINITY,
        dt_rk4: Real::INFINITY,
        ..Default::default()
    };
    for i in 0..n {
        let m = mass[i];
        if m <= 0.0 {
            continue;
        }
        let k = k_sum[i] + p.collision.stiffness + self_k;
        let c = c_sum[i] + contact_damping[i] + p.cloth.air_drag * cloth.area[i];
        if k <= 0.0 {
            continue;
        }
        let omega = (k / m).sqrt();
        let zeta = c / (2.0 * (k * m).sqrt());
        let fb = fb_euler_bound(omega, zeta);
        if fb < best.dt_fb_euler {
            best.dt_fb_euler = fb;
            best.omega_max = omega;
            best.zeta = zeta;
            best.particle = i;
        }
        best.dt_euler = best.dt_euler.min(2.0 * zeta / omega);
        best.dt_rk4 = best
            .dt_rk4
            .min(2.785 * ((1.0 + zeta * zeta).sqrt() - zeta) / omega);
    }
    if !best.dt_fb_euler.is_finite() {
        // Nothing stiff (no springs, no contact): any substep is stable; take a frame-sized one.
        best = Bound {
            dt_fb_euler: 1.0 / 60.0,
            dt_euler: 1.0 / 60.0,
            dt_rk4: 1.0 / 60.0,
            ..Default::default()
        };
    }
    best
}

/// `out = K w`: the axial stiffness matrix of the springs (at positions x, y, z) times `w`
/// (3 values per particle).
fn stiffness_times(
    springs: &Springs,
    x: &[Real],
    y: &[Real],
    z: &[Real],
    w: &[f64],
    out: &mut [f64],
) {
    let fam = springs
        .families
        .iter()
        .flat_map(|f| (0..f.len()).map(move |p| (p, p + f.offset, f.k[p])));
    let list = (0..springs.list.i.len()).map(|s| {
        (
            springs.list.i[s] as usize,
            springs.list.j[s] as usize,
            springs.list.k[s],
        )
    });
    out.iter_mut().for_each(|v| *v = 0.0);
    for (i, j, k) in fam.chain(list) {
        if k <= 0.0 {
            continue;
        }
        let d = [
            (x[j] - x[i]) as f64,
            (y[j] - y[i]) as f64,
            (z[j] - z[i]) as f64,
        ];
        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-12);
        let nrm = [d[0] / l, d[1] / l, d[2] / l];
        let dw = [
            w[3 * i] - w[3 * j],
            w[3 * i + 1] - w[3 * j + 1],
            w[3 * i + 2] - w[3 * j + 2],
        ];
        let proj = k as f64 * (nrm[0] * dw[0] + nrm[1] * dw[1] + nrm[2] * dw[2]);
        for a in 0..3 {
            out[3 * i + a] += proj * nrm[a];
            out[3 * j + a] -= proj * nrm[a];
        }
    }
}

/// Largest eigenvalue of `M⁻¹K` (free particles; axial spring stiffness at the positions given,
/// plus `k_contact` on every free particle), by power iteration. Returns `λmax` in 1/s².
pub fn lambda_max(
    springs: &Springs,
    mass: &[Real],
    x: &[Real],
    y: &[Real],
    z: &[Real],
    k_contact: Real,
    iterations: usize,
) -> f64 {
    let n = mass.len();
    let mut w = vec![0.0f64; 3 * n];
    let mut out = vec![0.0f64; 3 * n];
    // Deterministic start with every mode present.
    let mut seed = 0x9E37_79B9u32;
    for (i, v) in w.iter_mut().enumerate() {
        seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
        *v = if mass[i / 3] > 0.0 {
            (seed >> 8) as f64 / (1u64 << 24) as f64 - 0.5
        } else {
            0.0
        };
    }
    let mut lambda = 0.0;
    for _ in 0..iterations {
        stiffness_times(springs, x, y, z, &w, &mut out);
        let mut norm2 = 0.0;
        for i in 0..n {
            let m = mass[i] as f64;
            for a in 0..3 {
                let v = if m > 0.0 {
                    (out[3 * i + a] + k_contact as f64 * w[3 * i + a]) / m
                } else {
                    0.0
                };
                out[3 * i + a] = v;
                norm2 += v * v;
            }
        }
        let wn = w.iter().map(|v| v * v).sum::<f64>().sqrt();
        let on = norm2.sqrt();
        if on == 0.0 || wn == 0.0 {
            return 0.0;
        }
        lambda = on / wn;
        for (a, b) in w.iter_mut().zip(&out) {
            *a = b / on;
        }
    }
    lambda
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damped_fb_euler_bound_reduces_to_two_over_omega() {
        assert!((fb_euler_bound(10.0, 0.0) - 0.2).abs() < 1e-7);
        assert!(fb_euler_bound(10.0, 0.5) < 0.2);
    }
}
