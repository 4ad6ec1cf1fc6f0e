//! The studies behind `cloth_bench accuracy | stability | culling | descent | frame`: speed against error,
//! stability bounds beside theory, long-run energy, what culling saves, and the node's frame. The
//! engine only, except [`frame`], which runs the node's driver and builds its messages (no DDS);
//! no I/O besides writing the result files.
//!
//! - [`scenes`]: the study scenes (spring–mass, pinned sheet, skirt on the demo dancer);
//! - [`equilibrium`]: the static equilibrium of a spring net by Newton's method in `f64`;
//! - [`accuracy`]: error against cost per integrator and substep;
//! - [`stability`]: the largest stable substep by bisection beside `2/√λmax`, and energy drift;
//! - [`culling`]: capsule culling, broad phase and automatic substeps on the skirt scene;
//! - [`descent`]: block descent (Vertex Block Descent's parallel form) against the solvers kept;
//! - [`frame`]: one frame of the default skirt as the node runs it (its driver and messages);
//! - [`output`]: CPU time, error metrics, CSV/JSON/Markdown and the SVG plots.

pub mod accuracy;
pub mod culling;
pub mod descent;
pub mod equilibrium;
pub mod frame;
pub mod output;
pub mod scenes;
pub mod stability;

use crate::sim::SimError;

/// Errors of a study.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The engine refused a scene or a parameter.
    #[error("engine: {0}")]
    Sim(#[from] SimError),
    /// Writing a result file failed.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Drawing a plot failed.
    #[error("plot {path}: {what}")]
    Plot {
        /// The file.
        path: String,
        /// Why.
        what: String,
    },
    /// The equilibrium solver did not converge.
    #[error("equilibrium: {0}")]
    Equilibrium(String),
}
