//! Stage "write": each frame's cloud, markers and diagnostics encoded and written to the
//! output bag, stamped (and logged) at the frame's simulated time.

use crate::app::driver::{Driver, FrameEvent};
use crate::app::output::{stamp, OutputBuilder};
use crate::bag::{BackgroundWriter, BagWriter, QosProfile, TopicId, TopicSpec};
use crate::ros::msgs::diagnostic_msgs::DiagnosticArray;
use crate::ros::msgs::sensor_msgs::PointCloud2;
use crate::ros::msgs::visualization_msgs::MarkerArray;
use crate::ros::msgs::{write_cdr_bytes, CdrError, RosMessage};
use crate::sim::penetration::PenetrationStats;
use crate::sim::Simulation;
use crate::skeleton::Joint;
use std::path::Path;

use super::{ReplayConfig, ReplayError};

/// One frame's encoded cloud and markers, waiting for its diagnostics.
#[derive(Default)]
struct FrameOut {
    event: Option<FrameEvent>,
    cloud: Vec<u8>,
    markers: Vec<u8>,
}

/// Encodes frames as the driver emits them, and writes them with their diagnostics after.
pub(super) struct Sink {
    pub(super) out: OutputBuilder,
    frames: Vec<FrameOut>,
    used: usize,
    error: Option<CdrError>,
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
            used: 0,
            error: None,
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
        if self.used == self.frames.len() {
            self.frames.push(FrameOut::default());
        }
        let f = &mut self.frames[self.used];
        self.used += 1;
        f.event = Some(*e);
        let r = write_cdr_bytes(self.out.cloud(sim, e.time), &mut f.cloud)
            .and_then(|_| write_cdr_bytes(self.out.markers(sim, e), &mut f.markers));
        if let Err(err) = r {
            self.error.get_or_insert(err);
        }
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

    pub fn flush(
        &mut self,
        driver: &Driver,
        writer: &mut BackgroundWriter,
        ids: &[TopicId; 3],
        name: &str,
    ) -> Result<(), ReplayError> {
        if let Some(e) = self.error.take() {
            return Err(e.into());
        }
        for f in &mut self.frames[..self.used] {
            let event = f.event.take().expect("emitted");
            let diag: DiagnosticArray = self.out.diagnostics(name, driver, &event, None, &[]);
            let mut diag_bytes = writer.buffer(ids[2]);
            write_cdr_bytes(&diag, &mut diag_bytes)?;
            let ns = stamp(event.time).to_nanos().max(0) as u64;
            // The encoded buffers go to the writer's thread; recycled ones take their place.
            let cloud = std::mem::replace(&mut f.cloud, writer.buffer(ids[0]));
            let markers = std::mem::replace(&mut f.markers, writer.buffer(ids[1]));
            writer.write(ids[0], ns, ns, cloud)?;
            writer.write(ids[1], ns, ns, markers)?;
            writer.write(ids[2], ns, ns, diag_bytes)?;
            self.written += 3;
        }
        self.used = 0;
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
