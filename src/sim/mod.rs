//! The physics: mass-spring cloth on a body of capsules. Knows nothing of ROS or I/O.
//!
//! - [`garment`]: the particle grid of a skirt or sheet, its springs and attachment;
//! - [`material`]: KES fabric properties turned into sheet stiffnesses;
//! - [`springs`]: the spring force kernels (vectorised stencil families);
//! - [`body`]: bones into split, tapered capsules; the pelvis frame;
//! - [`contact`]: particle–capsule distance, normal and the penalty force law;
//! - [`params`]: all parameters, with units, defaults and validation;
//! - [`stability`]: stability bounds and the automatic substep;
//! - [`world`]: the [`Simulation`] and its integrators; [`implicit`]: backward Euler (Newton +
//!   CG); [`fast_implicit`]: backward Euler by local/global iterations on a prefactored system.
//!
//! All state is `f32` ([`Real`]) in structure-of-arrays form; a step allocates nothing.

pub mod body;
pub mod contact;
pub mod fast_implicit;
pub mod garment;
pub mod implicit;
pub mod material;
pub mod params;
pub mod scene;
mod simd;
pub mod springs;
pub mod stability;
pub mod world;

/// The one scalar type of the engine.
pub type Real = f32;

pub use body::{BodyModel, Frame};
pub use garment::{Anchor, Cloth, GarmentSpec, Pins, SheetSpec, SkirtSpec};
pub use params::{ClothParams, CollisionParams, Integrator, SimParams, WindParams};
pub use world::{Energy, FrameReport, SimError, Simulation, State, Stats};
