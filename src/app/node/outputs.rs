//! The node's outputs: each frame's cloud and markers published as the driver emits them,
//! and `/diagnostics` about once a second.

use std::time::{Duration, Instant};

use super::log::RateLimited;
use super::pacing::{wall_now, Latency};
use super::transport::{Outlet, Transport};
use super::Node;
use crate::app::params::SkeletonSource;
use crate::app::{FrameEvent, FrameView, OutputBuilder};
use crate::ros::dds::qos::PublishOutcome;
use crate::sim::{FrameReport, Simulation};

/// Diagnostics period.
pub const DIAGNOSTICS_PERIOD: Duration = Duration::from_secs(1);
/// How often a frame over its budget is reported, s.
const BUDGET_LOG_S: f64 = 10.0;

/// The output side of the node's state.
pub struct Outputs {
    /// Builds the messages (and holds the print and the frame id).
    pub builder: OutputBuilder,
    /// When the sample being pushed arrived.
    pub sample_received: Instant,
    /// Frames published.
    pub frames: u64,
    /// Latency of the clouds since the last diagnostics.
    pub latency: Latency,
    /// Wall time spent in the last push (step and publish), s.
    pub step_s: f64,
    /// The last frame published.
    pub last_event: Option<FrameEvent>,
    publish_failures: RateLimited,
}

impl Outputs {
    /// Outputs in `fixed_frame`.
    pub fn new(fixed_frame: &str) -> Self {
        Outputs {
            builder: OutputBuilder::new(fixed_frame.to_string()),
            sample_received: Instant::now(),
            frames: 0,
            latency: Latency::default(),
            step_s: 0.0,
            last_event: None,
            publish_failures: RateLimited::new(5.0),
        }
    }

    /// Publishes the frame's cloud and markers.
    pub fn emit(&mut self, outlet: &mut impl Outlet, event: &FrameEvent, sim: &Simulation) {
        let cloud = self.builder.cloud(FrameView::of(sim), event.time).clone();
        let outcome = outlet.publish_points(cloud);
        self.latency
            .add(self.sample_received.elapsed().as_secs_f64());
        let markers = self.builder.markers(FrameView::of(sim), event).clone();
        let outcome2 = outlet.publish_markers(markers);
        for o in [outcome, outcome2] {
            if let PublishOutcome::Failed(reason) = o {
                self.publish_failures
                    .warn(wall_now(), || format!("cannot publish a frame: {reason}"));
            }
        }
        self.frames += 1;
        self.last_event = Some(*event);
    }
}

/// When diagnostics are due, and what the last ones counted.
pub(super) struct DiagnosticsTimer {
    pub next: Instant,
    last_wall: Instant,
    frames_at_last: u64,
    budget_log: RateLimited,
}

impl DiagnosticsTimer {
    pub fn new() -> Self {
        DiagnosticsTimer {
            next: Instant::now() + DIAGNOSTICS_PERIOD,
            last_wall: Instant::now(),
            frames_at_last: 0,
            budget_log: RateLimited::new(BUDGET_LOG_S),
        }
    }
}

impl<T: Transport, O: Outlet> Node<T, O> {
    /// Publishes the diagnostics and restarts their period (the loop calls it once a second).
    pub fn publish_diagnostics(&mut self) {
        self.diag.next = Instant::now() + DIAGNOSTICS_PERIOD;
        let elapsed = self.diag.last_wall.elapsed().as_secs_f64().max(1e-3);
        self.diag.last_wall = Instant::now();
        let rate = (self.out.frames - self.diag.frames_at_last) as f64 / elapsed;
        self.diag.frames_at_last = self.out.frames;
        self.warn_over_budget(rate);
        let extra = self.diagnostic_values(rate);
        let extra: Vec<(&str, String)> = extra.iter().map(|(k, v)| (*k, v.clone())).collect();
        let event = self.out.last_event.unwrap_or(FrameEvent {
            time: self.inputs.now(&self.config).unwrap_or_else(wall_now),
            index: 0,
            report: FrameReport::default(),
            topology_changed: false,
            reset: false,
            held: false,
        });
        let name = format!("{}: cloth", self.resolver.fully_qualified_node_name());
        let msg = self.out.builder.diagnostics(
            &name,
            &self.driver,
            &event,
            Some(self.out.step_s),
            &extra,
        );
        self.outlet.publish_diagnostics(msg);
    }

    /// A frame over its budget while input flows (a held pose costs what it costs, nobody
    /// waits for it) is reported, rate-limited.
    fn warn_over_budget(&mut self, rate: f64) {
        let budget_s = self.driver.period();
        let live = self.config.skeleton.source == SkeletonSource::Demo
            || self.inputs.last_input.elapsed() < super::drive::INPUT_TIMEOUT;
        let cost_s = self.pacer.frame_cost_s;
        if live && cost_s > budget_s {
            let rate_hz = self.config.driver.rate_hz;
            self.diag.budget_log.warn(wall_now(), || {
                format!(
                    "a frame takes {:.1} ms, over the {:.1} ms budget of sim.rate_hz {}: \
                     {rate:.0} Hz delivered (a cheaper integrator, a coarser garment or a \
                     lower sim.rate_hz keeps up)",
                    1e3 * cost_s,
                    1e3 * budget_s,
                    rate_hz
                )
            });
        }
    }

    /// The node's own diagnostic values, after the driver's.
    fn diagnostic_values(&mut self, rate: f64) -> [(&'static str, String); 14] {
        let lat = self.out.latency.take();
        let counts = self.outlet.counts();
        let tf = self.inputs.tf.stats();
        [
            (
                "skeleton_source",
                self.config.skeleton.source.name().to_string(),
            ),
            ("frames_published", self.out.frames.to_string()),
            ("publish_rate_hz", format!("{rate:.1}")),
            ("latency_ms_mean", format!("{:.3}", 1e3 * lat.mean_s())),
            ("latency_ms_max", format!("{:.3}", 1e3 * lat.max_s)),
            ("points_dropped", counts.points_dropped.to_string()),
            ("markers_dropped", counts.markers_dropped.to_string()),
            ("publish_failed", counts.failed.to_string()),
            ("frames_skipped", self.pacer.frames_skipped.to_string()),
            (
                "frame_cost_ms",
                format!("{:.3}", 1e3 * self.pacer.frame_cost_s),
            ),
            ("input_decode_errors", self.inputs.decode_errors.to_string()),
            ("tf_errors", tf.refused_transforms.to_string()),
            ("tf_loops", tf.loops.to_string()),
            ("paused", self.driver.paused().to_string()),
        ]
    }
}
