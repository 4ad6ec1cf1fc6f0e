//! The physics: mass-spring cloth on a body of capsules. Knows nothing of ROS or I/O.
//!
//! - [`garment`]: the particle grids of a skirt, pāʻū, ti-leaf skirt or sheet, springs, pattern, UVs;
//! - [`material`]: KES fabric properties turned into sheet stiffnesses;
//! - [`springs`]: the springs' topology and constants (stencil families and a list); their
//!   forces, the contacts and the integrator updates run in one SIMD sweep (`forces`, `simd`);
//! - [`body`]: bones into split, tapered capsules; the pelvis frame;
//! - [`contact`]: particle–capsule distance, normal and the penalty force law;
//! - [`penetration`]: per-frame penetration statistics (percentiles, deep particle-frames);
//! - [`projection`]: position-level contact (cloth moved back out of the body after a substep);
//! - [`params`]: all parameters, with units, defaults and validation;
//! - [`self_contact`]: particle–particle contact between layers and leaves (spatial hash);
//! - [`stability`]: stability bounds and the automatic substep;
//! - [`state`]: the particle state and force accumulators;
//! - `team`: the force evaluation's persistent worker threads (one round per parallel phase);
//! - `solver`: the interface an implicit integrator implements (`SubstepSolver`) and the view of
//!   the simulation it gets (`SolverHost`);
//! - [`world`]: the [`Simulation`] and its integrators; [`implicit`]: backward Euler (Newton +
//!   CG); [`fast_implicit`]: backward Euler by local/global iterations on a prefactored system.
//! - [`descent`]: backward Euler by block-Jacobi descent (Vertex Block Descent's parallel form),
//!   for the study that measured it against `fast_implicit`; not a parameter value.
//!
//! All state is `f32` ([`Real`]) in structure-of-arrays form; a step allocates nothing.

pub mod body;
pub mod carry;
pub mod contact;
pub mod descent;
pub mod fast_implicit;
mod forces;
pub mod garment;
pub mod implicit;
pub mod material;
pub mod params;
pub mod penetration;
pub mod projection;
pub mod scene;
pub mod self_contact;
mod simd;
pub(crate) mod solver;
pub mod springs;
pub mod stability;
pub mod state;
mod team;
pub mod world;

/// The one scalar type of the engine.
pub type Real = f32;

pub use body::{BodyModel, Frame};
pub use garment::{
    Anchor, Cloth, GarmentSpec, PauSpec, Pins, SheetSpec, SkirtSpec, TiLeafSpec, TubeGeometry,
};
pub use params::{ClothParams, CollisionParams, Integrator, SimParams, WindParams};
pub use simd::Lanes;
pub use world::{Energy, FrameReport, SimError, Simulation, State, Stats};
