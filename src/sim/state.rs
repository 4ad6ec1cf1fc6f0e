//! The particle state and force accumulators: the data every integrator reads and writes.

use crate::sim::simd::Lanes;
use crate::sim::springs::{StateView, StateViewMut};
use crate::sim::Real;

/// Positions beyond this magnitude count as a blow-up, m.
pub const ABSURD_POSITION: Real = 1.0e4;

/// Structure-of-arrays particle state (each array cache-line aligned for the kernels).
#[derive(Clone, Debug, Default)]
pub struct State {
    /// Positions, m.
    pub x: Lanes,
    /// Positions, m.
    pub y: Lanes,
    /// Positions, m.
    pub z: Lanes,
    /// Velocities, m/s.
    pub vx: Lanes,
    /// Velocities, m/s.
    pub vy: Lanes,
    /// Velocities, m/s.
    pub vz: Lanes,
}

impl State {
    pub(crate) fn new(n: usize) -> Self {
        State {
            x: Lanes::zeros(n),
            y: Lanes::zeros(n),
            z: Lanes::zeros(n),
            vx: Lanes::zeros(n),
            vy: Lanes::zeros(n),
            vz: Lanes::zeros(n),
        }
    }
    pub(crate) fn copy_from(&mut self, o: &State) {
        self.x.copy_from_slice(&o.x);
        self.y.copy_from_slice(&o.y);
        self.z.copy_from_slice(&o.z);
        self.vx.copy_from_slice(&o.vx);
        self.vy.copy_from_slice(&o.vy);
        self.vz.copy_from_slice(&o.vz);
    }
    /// Borrowed view.
    pub fn view(&self) -> StateView<'_> {
        StateView {
            x: &self.x,
            y: &self.y,
            z: &self.z,
            vx: &self.vx,
            vy: &self.vy,
            vz: &self.vz,
        }
    }
    /// Mutable view.
    pub fn view_mut(&mut self) -> StateViewMut<'_> {
        StateViewMut {
            x: &mut self.x,
            y: &mut self.y,
            z: &mut self.z,
            vx: &mut self.vx,
            vy: &mut self.vy,
            vz: &mut self.vz,
        }
    }
    pub(crate) fn is_sane(&self) -> bool {
        // Folds without an early exit, so they vectorize (the state is sane almost always).
        let mut ok = true;
        for a in [&self.x, &self.y, &self.z] {
            ok &= a
                .iter()
                .fold(true, |ok, v| ok & (v.abs() < ABSURD_POSITION));
        }
        for a in [&self.vx, &self.vy, &self.vz] {
            ok &= a.iter().fold(true, |ok, v| ok & v.is_finite());
        }
        ok
    }
}

/// Force accumulators.
#[derive(Clone, Debug, Default)]
pub(crate) struct Forces {
    pub fx: Lanes,
    pub fy: Lanes,
    pub fz: Lanes,
}

impl Forces {
    pub(crate) fn new(n: usize) -> Self {
        Forces {
            fx: Lanes::zeros(n),
            fy: Lanes::zeros(n),
            fz: Lanes::zeros(n),
        }
    }
}
