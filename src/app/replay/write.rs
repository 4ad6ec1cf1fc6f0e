//! Stage "write": each frame copied as the driver emits it, its diagnostics encoded, and the
//! frame handed to stage "encode", which writes it to the output bag stamped (and logged) at
//! the frame's simulated time.

use crate::app::driver::{Driver, FrameEvent};
use crate::app::output::{stamp, OutputBuilder};
use crate::bag::{BagWriter, QosProfile, TopicId, TopicSpec};
use crate::ros::msgs::diagnostic_msgs::DiagnosticArray;
use crate::ros::msgs::sensor_msgs::PointCloud2;
use crate::ros::msgs::visualization_msgs::MarkerArray;
use crate::ros::msgs::{write_cdr_bytes, RosMessage};
use crate::sim::penetration::PenetrationStats;
use crate::sim::Simulation;
use crate::skeleton::Joint;
use std::path::Path;

use super::encode::{EncodeJob, Encoder, Spare};
use super::{ReplayConfig, ReplayError};

/// One frame's copy and diagnostics buffer, waiting for its diagnostics.
struct Pending {
    event: FrameEvent,
    spare: Spare,
}

/// Copies frames as the driver emits them, and queues them with their diagnostics after to
/// the encoder (stage "encode").
pub(super) struct Sink {
    /// Builds the diagnostics (the cloud and markers are built by the encoder's own).
    out: OutputBuilder,
    frames: Vec<Pending>,
    /// Copies and buffers taken from the encoder for frames still to come.
    spares: Vec<Spare>,
    pub(super) max_penetration: f64,
    pub(super) max_distance: f64,
    pub(super) capped: u64,
    pub(super) substeps: u64,
    pub(super) first: Option<f64>,
    pub(super) last: f64,
    pub(super) written: u64,
    pub(super) last_dt: f64,
    pub(super) pen: PenetrationStats,
}

impl Sink {
    pub fn new(config: &ReplayConfig) -> Sink {
        Sink {
            out: OutputBuilder::new(config.skeleton.fixed_frame.clone()),
            frames: Vec::new(),
            spares: Vec::new(),
            max_penetration: 0.0,
            max_distance: 0.0,
            capped: 0,
            substeps: 0,
            first: None,
            last: 0.0,
            written: 0,
            last_dt: 0.0,
            pen: PenetrationStats::default(),
        }
    }

    pub fn emit(&mut self, e: &FrameEvent, sim: &Simulation) {
        let mut spare = self.spares.pop().unwrap_or_default();
        spare.0.fill(sim);
        self.frames.push(Pending { event: *e, spare });
        self.max_penetration = self.max_penetration.max(e.report.max_penetration as f64);
        if e.report.substeps_capped {
            self.capped += 1;
        }
        self.substeps += e.report.substeps as u64;
        if e.report.substeps > 0 {
            self.last_dt = e.report.dt as f64;
            self.pen.record(sim.penetration());
        }
        let p = sim.pose().positions[Joint::Pelvis.index()];
        let s = sim.state();
        let mut d2 = 0.0f32;
        for i in 0..s.x.len() {
            let (dx, dy, dz) = (s.x[i] - p[0], s.y[i] - p[1], s.z[i] - p[2]);
            d2 = d2.max(dx * dx + dy * dy + dz * dz);
        }
        self.max_distance = self.max_distance.max(d2.sqrt() as f64);
        self.first.get_or_insert(e.time);
        self.last = e.time;
    }

    /// The emitted frames' diagnostics, and the frames to the encoder; as many spares taken
    /// from it for the next sample's frames.
    pub fn flush(
        &mut self,
        driver: &Driver,
        encoder: &mut Encoder,
        name: &str,
    ) -> Result<(), ReplayError> {
        let queued = self.frames.len();
        for Pending { event, spare } in self.frames.drain(..) {
            let (copy, mut diagnostics) = spare;
            let diag: DiagnosticArray = self.out.diagnostics(name, driver, &event, None, &[]);
            write_cdr_bytes(&diag, &mut diagnostics)?;
            let stamp_ns = stamp(event.time).to_nanos().max(0) as u64;
            encoder.send(EncodeJob {
                copy,
                event,
                diagnostics,
                stamp_ns,
            })?;
            self.written += 3;
        }
        while self.spares.len() < queued {
            self.spares.push(encoder.spare());
        }
        Ok(())
    }
}

/// The three output topics of a replay, on a new writer (a temporary until finished).
pub(super) fn open_output(
    output: &Path,
    config: &ReplayConfig,
) -> Result<(BagWriter, [TopicId; 3]), ReplayError> {
    let topics = &config.topics;
    let mut writer = BagWriter::create(output, config.writer.clone())?;
    let qos = QosProfile::reliable(10);
    let ids = [
        writer.add_topic(&TopicSpec::new(
            &topics.points,
            PointCloud2::TYPE_NAME,
            PointCloud2::definition(),
            qos,
        ))?,
        writer.add_topic(&TopicSpec::new(
            &topics.markers,
            MarkerArray::TYPE_NAME,
            MarkerArray::definition(),
            qos,
        ))?,
        writer.add_topic(&TopicSpec::new(
            &topics.diagnostics,
            DiagnosticArray::TYPE_NAME,
            DiagnosticArray::definition(),
            qos,
        ))?,
    ];
    Ok((writer, ids))
}
