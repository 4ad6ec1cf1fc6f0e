//! Simulation parameters: one plain struct per subsystem, units and defaults in each field's doc.

use crate::sim::material::Material;
use crate::sim::self_contact::SelfCollision;
use crate::sim::Real;

/// Time integration scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Integrator {
    /// Explicit (forward) Euler, the paper's eq. 3: position from the old velocity. Unstable for
    /// undamped oscillation at any dt; kept as the paper's baseline.
    Euler,
    /// FB Euler (symplectic Euler), the paper's eq. 4 as intended: velocity from the current
    /// acceleration, then position from the new velocity. Stable for `ω·dt < 2`, energy bounded.
    FbEuler,
    /// Classical Runge–Kutta 4 (eq. 5), forces and contacts evaluated at every stage.
    Rk4,
    /// Backward Euler in the Baraff–Witkin form: one Newton step per substep, solved by
    /// conjugate gradients. Unconditionally stable, dissipative.
    ImplicitEuler,
    /// Backward Euler by local/global iterations on a prefactored sparse system (Liu et al.
    /// 2013, Chebyshev-accelerated): one substep per frame, contacts projected in the solve.
    FastImplicit,
}

impl Integrator {
    /// All integrators.
    pub const ALL: [Integrator; 5] = [
        Integrator::Euler,
        Integrator::FbEuler,
        Integrator::Rk4,
        Integrator::ImplicitEuler,
        Integrator::FastImplicit,
    ];

    /// Parameter name (`fb_euler`).
    pub const fn name(self) -> &'static str {
        match self {
            Integrator::Euler => "euler",
            Integrator::FbEuler => "fb_euler",
            Integrator::Rk4 => "rk4",
            Integrator::ImplicitEuler => "implicit_euler",
            Integrator::FastImplicit => "fast_implicit",
        }
    }

    /// Parse a parameter value.
    pub fn from_name(s: &str) -> Option<Integrator> {
        Integrator::ALL.iter().copied().find(|i| i.name() == s)
    }

    /// True for the schemes that are stable at any substep.
    pub const fn is_implicit(self) -> bool {
        matches!(self, Integrator::ImplicitEuler | Integrator::FastImplicit)
    }

    /// Force evaluations per substep (for cost accounting).
    pub const fn stages(self) -> usize {
        match self {
            Integrator::Rk4 => 4,
            _ => 1,
        }
    }
}

/// Cloth material parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClothParams {
    /// Tensile stiffness per unit width, N/m (warp and weft springs).
    pub stretch_stiffness: Real,
    /// Shear stiffness per unit width, N/m (diagonal springs).
    pub shear_stiffness: Real,
    /// Bending stiffness per unit width, N/m (two-apart springs).
    pub bend_stiffness: Real,
    /// Total mass of the garment, kg (spread over particles by area).
    pub mass: Real,
    /// Damping ratio ζ of every spring's dashpot (dimensionless, 0 = none, 1 = critical).
    pub damping: Real,
    /// Linear air drag per unit area, N·s/m³ (force `−drag · area · v`).
    pub air_drag: Real,
    /// Particle–particle contact between the garment's own layers and leaves.
    pub self_collision: SelfCollision,
    /// Distance two particles of the cloth keep apart when self-collision is on, m (the
    /// thickness the cloth has against itself; see `sim::self_contact`).
    pub self_distance: Real,
}

impl ClothParams {
    /// Parameters of a shipped material for a garment of `area` m² (real-time stretch cap).
    pub fn from_material(m: &Material, area: Real) -> Self {
        let s = m.realtime();
        ClothParams {
            stretch_stiffness: s.stretch,
            shear_stiffness: s.shear,
            bend_stiffness: s.bend,
            mass: s.areal_density * area,
            damping: 0.05,
            air_drag: 0.05,
            self_collision: SelfCollision::Auto,
            self_distance: 0.03,
        }
    }
}

impl Default for ClothParams {
    /// Cotton (real-time) on the default skirt (≈ 0.93 m²).
    fn default() -> Self {
        let cotton = Material::by_name("cotton").expect("shipped");
        ClothParams::from_material(cotton, 0.93)
    }
}

/// Penalty contact parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollisionParams {
    /// Penalty stiffness, N/m per particle.
    pub stiffness: Real,
    /// Normal damping ratio ζ of the contact (dimensionless, relative to `2√(k m)`).
    pub damping: Real,
    /// Coulomb friction coefficient (dimensionless).
    pub friction: Real,
    /// Particle radius r″ (half the cloth's thickness plus a skin), m.
    pub thickness: Real,
    /// Scale of every body radius (dimensionless).
    pub radius_scale: Real,
    /// After each substep, move cloth deeper than half the thickness back out of the body
    /// (`sim::projection`), and let arms yield to the trunk, legs and waistband. Off in the
    /// engine's defaults (penalty contact as the paper); the node's `collision.projection`
    /// turns it on.
    pub projection: bool,
}

impl Default for CollisionParams {
    fn default() -> Self {
        CollisionParams {
            stiffness: 500.0,
            damping: 0.7,
            friction: 0.3,
            thickness: 0.005,
            radius_scale: 1.0,
            projection: false,
        }
    }
}

/// Wind as the paper's eq. 1: `α cos β sin γ`, `α sin β sin γ` in the horizontal plane, with
/// the phase `γ = 2π f t + γ₀`, as a pressure on each particle's area.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindParams {
    /// Strength α, N/m² (0 = no wind).
    pub strength: Real,
    /// Direction β in the x–y plane, rad from +x.
    pub direction: Real,
    /// Gust frequency f, Hz.
    pub frequency: Real,
    /// Phase γ₀, rad.
    pub phase: Real,
}

impl Default for WindParams {
    fn default() -> Self {
        WindParams {
            strength: 0.0,
            direction: 0.0,
            frequency: 0.5,
            phase: std::f32::consts::FRAC_PI_2,
        }
    }
}

/// All simulation parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimParams {
    /// Integrator.
    pub integrator: Integrator,
    /// Substep, s; 0 = chosen from the stability bound.
    pub dt: Real,
    /// Fraction of the stability bound used when `dt = 0` (0, 1].
    pub safety: Real,
    /// Largest number of substeps in one frame (a guard for huge frame gaps).
    pub max_substeps: usize,
    /// Gravity, m/s².
    pub gravity: [Real; 3],
    /// Cloth.
    pub cloth: ClothParams,
    /// Contact.
    pub collision: CollisionParams,
    /// Wind.
    pub wind: WindParams,
    /// Leave out capsules that cannot reach the garment this frame.
    pub cull_capsules: bool,
    /// Test particle–capsule pairs only where their bounding boxes meet.
    pub broad_phase: bool,
    /// Most worker threads of the force evaluation (1 = none, 0 = one per core); each thread
    /// gets at least `world::MIN_PARTICLES_PER_THREAD` particles. Results are bit-identical for
    /// every count.
    pub threads: usize,
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            integrator: Integrator::FbEuler,
            dt: 0.0,
            safety: 0.9,
            max_substeps: 4000,
            gravity: [0.0, 0.0, -9.81],
            cloth: ClothParams::default(),
            collision: CollisionParams::default(),
            wind: WindParams::default(),
            cull_capsules: true,
            broad_phase: true,
            threads: 1,
        }
    }
}

/// A parameter out of its range.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{name} = {value} is out of range: {allowed}")]
pub struct ParamError {
    /// Parameter name, as the node declares it.
    pub name: &'static str,
    /// The rejected value.
    pub value: String,
    /// The allowed range, in words.
    pub allowed: &'static str,
}

impl SimParams {
    /// Check every field; the error names the parameter and the allowed range.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (name, v, ok, allowed) in self.real_checks() {
            if !(v.is_finite() && ok) {
                return Err(ParamError {
                    name,
                    value: v.to_string(),
                    allowed,
                });
            }
        }
        for g in self.gravity {
            if !(g.is_finite() && g.abs() <= 100.0) {
                return Err(ParamError {
                    name: "sim.gravity",
                    value: g.to_string(),
                    allowed: "each component in [-100, 100] m/s²",
                });
            }
        }
        if self.threads > 64 {
            return Err(ParamError {
                name: "sim.threads",
                value: self.threads.to_string(),
                allowed: "[0, 64] (0 = from the particle count)",
            });
        }
        if self.max_substeps == 0 || self.max_substeps > 100_000 {
            return Err(ParamError {
                name: "sim.max_substeps",
                value: self.max_substeps.to_string(),
                allowed: "[1, 100000]",
            });
        }
        Ok(())
    }

    /// The real-valued fields' checks, in the order they are reported: (name, value, in range,
    /// the allowed range in words). A declarative table.
    #[rustfmt::skip]
    fn real_checks(&self) -> [(&'static str, Real, bool, &'static str); 18] {
        let (c, k, w) = (&self.cloth, &self.collision, &self.wind);
        let within = |v: Real, lo: Real, hi: Real| (lo..=hi).contains(&v);
        [
            ("sim.dt", self.dt, within(self.dt, 0.0, 0.05), "[0, 0.05] s (0 = automatic)"),
            ("sim.safety", self.safety, self.safety > 0.0 && self.safety <= 1.0, "(0, 1]"),
            ("cloth.stretch_stiffness", c.stretch_stiffness, within(c.stretch_stiffness, 0.0, 1e6), "[0, 1e6] N/m"),
            ("cloth.shear_stiffness", c.shear_stiffness, within(c.shear_stiffness, 0.0, 1e6), "[0, 1e6] N/m"),
            ("cloth.bend_stiffness", c.bend_stiffness, within(c.bend_stiffness, 0.0, 1e6), "[0, 1e6] N/m"),
            ("cloth.mass", c.mass, c.mass > 0.0 && c.mass <= 100.0, "(0, 100] kg"),
            ("cloth.damping", c.damping, within(c.damping, 0.0, 2.0), "[0, 2] (damping ratio)"),
            ("cloth.air_drag", c.air_drag, within(c.air_drag, 0.0, 100.0), "[0, 100] N·s/m³"),
            ("cloth.self_distance", c.self_distance, within(c.self_distance, 0.001, 0.1), "[0.001, 0.1] m"),
            ("collision.stiffness", k.stiffness, within(k.stiffness, 0.0, 1e7), "[0, 1e7] N/m"),
            ("collision.damping", k.damping, within(k.damping, 0.0, 2.0), "[0, 2] (damping ratio)"),
            ("collision.friction", k.friction, within(k.friction, 0.0, 2.0), "[0, 2]"),
            ("collision.thickness", k.thickness, within(k.thickness, 0.0, 0.1), "[0, 0.1] m"),
            ("body.radius_scale", k.radius_scale, within(k.radius_scale, 0.1, 3.0), "[0.1, 3]"),
            ("wind.strength", w.strength, within(w.strength, 0.0, 1000.0), "[0, 1000] N/m²"),
            ("wind.direction", w.direction, w.direction.abs() <= 100.0, "[-100, 100] rad"),
            ("wind.frequency", w.frequency, within(w.frequency, 0.0, 100.0), "[0, 100] Hz"),
            ("wind.phase", w.phase, w.phase.abs() <= 100.0, "[-100, 100] rad"),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_names_round_trip() {
        SimParams::default().validate().unwrap();
        for i in Integrator::ALL {
            assert_eq!(Integrator::from_name(i.name()), Some(i));
        }
        assert_eq!(Integrator::from_name("verlet"), None);
    }

    #[test]
    fn an_out_of_range_value_names_the_parameter_and_range() {
        let mut p = SimParams::default();
        p.collision.friction = -1.0;
        let e = p.validate().unwrap_err();
        assert_eq!(e.name, "collision.friction");
        assert!(e.to_string().contains("[0, 2]"));
        p.collision.friction = 0.3;
        p.cloth.mass = Real::NAN;
        assert_eq!(p.validate().unwrap_err().name, "cloth.mass");
    }
}
