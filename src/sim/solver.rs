//! The solver interface: where an implicit integrator plugs into the substep loop.
//!
//! A solver sees the simulation only through [`SolverHost`] (forces evaluated on request, and a
//! [`SolverView`] of the fields it reads and writes), so it depends on this module and the data
//! modules below it (state, params, garment, contact), never on `world`. `world` owns each
//! solver's workspace as a field and hands it over with `std::mem::take` (no allocation: an empty
//! workspace owns no buffers) for the substep, then puts it back.

use crate::sim::contact::CapsuleFrame;
use crate::sim::garment::Cloth;
use crate::sim::params::SimParams;
use crate::sim::simd::{Isa, Lanes};
use crate::sim::state::{Forces, State};
use crate::sim::Real;

/// What a solver reads and writes of the simulation during one substep, borrowed field by field
/// so that it can write the state while it reads the rest.
pub(crate) struct SolverView<'a> {
    /// Current parameters.
    pub params: &'a SimParams,
    /// The garment's topology and springs.
    pub cloth: &'a Cloth,
    /// Particle masses, kg.
    pub mass: &'a Lanes,
    /// Inverse masses (0 for pinned particles).
    pub inv_mass: &'a Lanes,
    /// The particle state, advanced in place.
    pub state: &'a mut State,
    /// Forces at the substep's start, after [`SolverHost::evaluate_forces`].
    pub forces: &'a Forces,
    /// Capsule frames at the substep's end.
    pub cap_frames: &'a [CapsuleFrame],
    /// Capsule end velocities over the substep.
    pub cap_vel: &'a [([Real; 3], [Real; 3])],
    /// Which capsules are active this frame.
    pub active: &'a [bool],
    /// Deepest penetration of each particle in the frame, m.
    pub penetration: &'a mut Lanes,
    /// The instruction set the loops are compiled for (tests force each one).
    pub isa: Isa,
}

impl SolverView<'_> {
    /// Number of particles.
    pub fn particle_count(&self) -> usize {
        self.cloth.len()
    }
    /// The garment's topology.
    pub fn cloth(&self) -> &Cloth {
        self.cloth
    }
    /// Current parameters.
    pub fn params(&self) -> &SimParams {
        self.params
    }
    /// Current state.
    pub fn state(&self) -> &State {
        self.state
    }
    /// Which capsules are active this frame.
    pub fn active_capsules(&self) -> &[bool] {
        self.active
    }
}

/// Chebyshev's weight ω for iteration `run` of a semi-iterative solve (Wang 2015), blended as
/// `x = ω (x̂ − x_prev) + x_prev`: 1 for the first `delay` iterations, then `2/(2 − ρ²)`, then
/// `4/(4 − ρ² ω_prev)`.
#[inline(always)]
pub(crate) fn chebyshev_weight(run: usize, delay: usize, rho2: Real, prev: Real) -> Real {
    match run {
        k if k < delay => 1.0,
        k if k == delay => 2.0 / (2.0 - rho2),
        _ => 4.0 / (4.0 - rho2 * prev),
    }
}

/// The simulation as a solver sees it.
pub(crate) trait SolverHost {
    /// Evaluate all forces (springs, gravity, wind, contacts) at the current state and `time`.
    fn evaluate_forces(&mut self, time: f64);
    /// Borrow the fields a solver uses.
    fn view(&mut self) -> SolverView<'_>;
}

/// An implicit integrator's substep; its workspace is the implementing type. A new integrator
/// implements this, gets a workspace field and an `Integrator` arm in `world`.
pub(crate) trait SubstepSolver: Default {
    /// Advance the host by `h`, capsules and pins already placed as the solver expects; `time`
    /// is the end-of-substep time (wind). Returns false when the solver did not carry the
    /// substep, leaving the state untouched, so that the caller can fall back.
    fn substep<H: SolverHost>(&mut self, host: &mut H, h: Real, time: f64) -> bool;
}
