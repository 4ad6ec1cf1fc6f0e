//! The ROS 2 node as a library type: a skeleton in (the built-in hula dancer, `/tf`, the
//! `skeleton` topic or a BVH clip), the simulated skirt out (`cloth/points`, `cloth/markers`,
//! `/diagnostics`), live parameters, `~/reset` and `~/pause`.
//!
//! One thread runs [`Node::run`] and owns everything but RustDDS's own threads. Each
//! [`Node::turn`] polls the parameters, services and inputs without blocking ([`inputs`]),
//! feeds the samples to the [`Driver`] (which steps in the samples' time, [`drive`]) and
//! publishes each frame at once ([`outputs`]), so a frame's latency is the step itself. When
//! input stops, the clock (wall, or `/clock` with `use_sim_time`) holds the last pose so the
//! cloth settles. Nothing waits on a peer: a full publisher window drops a frame and counts
//! it, and a machine too slow for the rate skips frames ([`pacing`]). Between turns the
//! thread sleeps in [`Transport::wait`] until the next turn is due or a message or request
//! arrives: no polling.
//!
//! DDS sits behind [`Transport`] and [`Outlet`]: [`dds`] is RustDDS, [`fake`] the in-memory
//! pair the unit tests drive the node's logic with.

pub mod dds;
pub mod drive;
pub mod fake;
pub mod inputs;
pub mod log;
pub mod outputs;
pub mod pacing;
pub mod parameters;
pub mod services;
pub mod transport;

#[cfg(test)]
mod tests;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ::log::info;

pub use self::log::{install_logger, shutdown_flag, NodeLogger, RateLimited, RosoutQueue};
pub use self::pacing::{wall_now, Latency, Pacer};
pub use self::transport::{InputNeeds, Outlet, OutletCounts, Taken, Transport};

use self::inputs::{waiting_for, Inputs};
use self::outputs::{DiagnosticsTimer, Outputs};
use crate::app::params::{NodeConfig, SkeletonSource};
use crate::app::Driver;
use crate::ros::args::NameResolver;

/// The node's name in code (`-r __node:=` renames it).
pub const NODE_NAME: &str = "cloth_sim";
/// Longest wait of the loop with nothing due: the shutdown flag and the log lines of other
/// threads are seen at least this often. Messages and requests end a wait when they arrive.
const IDLE_WAKE: Duration = Duration::from_millis(100);

/// Why the node could not start or go on.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// DDS or the operating system refused a part of the node.
    #[error("{what}: {reason}")]
    Setup {
        /// What was being made.
        what: String,
        /// Why it failed.
        reason: String,
    },
    /// The configuration cannot run (the reason names the parameter).
    #[error("{0}")]
    Config(String),
    /// The DDS participant.
    #[error(transparent)]
    Context(#[from] crate::ros::dds::context::ContextError),
    /// A service.
    #[error(transparent)]
    Service(#[from] crate::ros::dds::services::ServiceSetupError),
    /// A topic name.
    #[error(transparent)]
    TopicName(#[from] crate::ros::dds::names::NameResolveError),
    /// The garment's print (`garment.texture`).
    #[error(transparent)]
    Texture(#[from] crate::app::texture::TextureError),
}

impl NodeError {
    /// `what` failed because of `reason`.
    pub fn setup(what: &str, reason: impl std::fmt::Display) -> Self {
        NodeError::Setup {
            what: what.to_string(),
            reason: reason.to_string(),
        }
    }
}

/// The running node over a [`Transport`] and an [`Outlet`].
pub struct Node<T: Transport, O: Outlet> {
    transport: T,
    outlet: O,
    config: NodeConfig,
    resolver: NameResolver,
    driver: Driver,
    inputs: Inputs,
    out: Outputs,
    pacer: Pacer,
    diag: DiagnosticsTimer,
    rejected_at_last_log: u64,
    rosout: Option<&'static RosoutQueue>,
}

impl<T: Transport, O: Outlet> Node<T, O> {
    /// The node of `config` (the values in `transport`'s parameters), named by `resolver`.
    /// Fails with the reason on a print, dancer or clip that cannot be loaded.
    pub fn new(
        transport: T,
        outlet: O,
        config: NodeConfig,
        resolver: NameResolver,
    ) -> Result<Self, NodeError> {
        let mut out = Outputs::new(&config.skeleton.fixed_frame);
        out.builder.set_texture(config.texture.load()?);
        let driver =
            Driver::new(config.driver.clone()).map_err(|e| NodeError::Config(e.to_string()))?;
        let inputs = Inputs::new(&config, resolver.namespace())?;
        Ok(Node {
            transport,
            outlet,
            config,
            resolver,
            driver,
            inputs,
            out,
            pacer: Pacer::default(),
            diag: DiagnosticsTimer::new(),
            rejected_at_last_log: 0,
            rosout: None,
        })
    }

    /// Publishes the lines queued in `queue` on `/rosout`, every turn.
    pub fn forward_rosout(&mut self, queue: Option<&'static RosoutQueue>) {
        self.rosout = queue;
    }

    /// Says that the node is ready and what it waits for.
    pub fn announce(&mut self) {
        if self.config.use_sim_time {
            info!("use_sim_time: time comes from /clock (rosgraph_msgs/msg/Clock)");
        }
        info!("cloth_node ready");
        if let Some(what) = waiting_for(&self.config, &self.resolver) {
            self.inputs.waiting_log.due(wall_now());
            info!("{what}");
        }
    }

    /// Turns until `shutdown` is set, waiting between turns until the next is due or input
    /// arrives.
    pub fn run(&mut self, shutdown: &AtomicBool) -> Result<(), NodeError> {
        while !shutdown.load(Ordering::SeqCst) {
            let wake = self.turn()?;
            self.transport.wait(wake);
        }
        info!("shutting down");
        Ok(())
    }

    /// One turn of the loop, never blocking: parameters, services, inputs, frames and, when
    /// due, diagnostics. Returns when the next turn is due.
    pub fn turn(&mut self) -> Result<Instant, NodeError> {
        let turn = Instant::now();
        self.apply_parameter_changes();
        self.serve_control();
        self.send_rosout();
        self.read_clock()?;
        self.read_tf();
        let samples = self.collect_samples();
        for sample in &samples {
            self.step_sample(sample);
        }
        self.log_waiting();
        if samples.is_empty() {
            self.hold_if_stopped();
        }
        if Instant::now() >= self.diag.next {
            self.publish_diagnostics();
        }
        Ok(self.wake_time(turn))
    }

    /// The first of what falls due without input: the demo's or the clip's next frame, a
    /// held-back TF sample, holding the last pose once input stops, the diagnostics.
    fn wake_time(&self, turn: Instant) -> Instant {
        let mut wake = (turn + IDLE_WAKE).min(self.diag.next);
        if let Some(w) = self.hold_wake(turn) {
            wake = wake.min(w);
        }
        if let Some(due) = self.inputs.tf.due_at() {
            let wait = Duration::from_secs_f64((due - pacing::wall_now()).max(0.0));
            wake = wake.min(Instant::now() + wait);
        }
        let source = self.config.skeleton.source;
        if source == SkeletonSource::Demo && self.inputs.demo.next_tick < wake {
            wake = self.inputs.demo.next_tick;
        }
        if let Some(p) = self
            .inputs
            .player
            .as_ref()
            .filter(|_| source == SkeletonSource::Bvh)
        {
            wake = wake.min(p.next_tick);
        }
        wake
    }

    /// The lines logged since the last turn, on `/rosout`.
    fn send_rosout(&mut self) {
        let Some(q) = self.rosout else { return };
        let lines = q
            .lock()
            .map(|mut q| std::mem::take(&mut *q))
            .unwrap_or_default();
        for (level, text) in lines {
            self.transport.rosout(level, &text);
        }
    }

    /// The configuration in force.
    pub fn config(&self) -> &NodeConfig {
        &self.config
    }

    /// The simulation's driver.
    pub fn driver(&self) -> &Driver {
        &self.driver
    }

    /// The pacer (frame cost, frames skipped).
    pub fn pacer(&self) -> &Pacer {
        &self.pacer
    }

    /// The transport, to queue input in a test.
    pub fn transport_mut(&mut self) -> &mut T {
        &mut self.transport
    }

    /// The outlet, to read what was published.
    pub fn outlet(&self) -> &O {
        &self.outlet
    }

    /// The outlet, to change it in a test.
    pub fn outlet_mut(&mut self) -> &mut O {
        &mut self.outlet
    }
}
