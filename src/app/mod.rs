//! The application layer shared by `cloth_node` and `cloth_replay`: the simulation driven by
//! skeleton samples in simulated time ([`driver`]) and the ROS messages it publishes
//! ([`output`], with the garment's print from [`texture`]). Both executables run exactly this code, so a bag replays as the node ran it.

pub mod cli;
pub mod clip;
pub mod driver;
pub mod input;
pub mod live;
pub mod node;
pub mod output;
pub mod params;
pub mod replay;
pub mod texture;

pub use driver::{Driver, DriverConfig, DriverError, FrameEvent};
pub use output::{FrameView, OutputBuilder};
