//! Stage "summarise": the run's figures as a [`ReplaySummary`] (the `--summary-json` file),
//! after the output is closed.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use super::drive::Run;
use super::{ReplayConfig, ReplayError};
use crate::app::input::TfStats;
use crate::sim::penetration::PenetrationSummary;

/// The summary of a replay (the `--summary-json` file).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ReplaySummary {
    /// The input bag.
    pub input: String,
    /// Its storage (`mcap`, `sqlite3`, or `bvh` for a BVH file).
    pub storage: &'static str,
    /// The output bag.
    pub output: String,
    /// The skeleton source used (`tf` or `topic`; `demo` picks one for a bag).
    pub source: &'static str,
    /// Input messages read, per topic.
    pub input_messages: BTreeMap<String, u64>,
    /// Input messages that failed to decode (skipped).
    pub decode_errors: u64,
    /// `Skeleton` messages refused before the filter (mismatched arrays, unknown frame).
    pub skeleton_errors: u64,
    /// TF transforms refused (NaN, zero quaternion, bad frame ids).
    pub tf_refused_transforms: u64,
    /// `/tf` messages that carried no joint frame.
    pub tf_unrelated_messages: u64,
    /// TF samples taken after the grace time with some joint frames lagging.
    pub tf_late_samples: u64,
    /// Samples given to the filter.
    pub samples: u64,
    /// Samples accepted (resets included).
    pub samples_accepted: u64,
    /// Samples rejected, any reason.
    pub samples_rejected: u64,
    /// Rejected samples per reason (the filter's `rejected_*` counters).
    pub rejected: BTreeMap<String, u64>,
    /// Resets (the cloth put back on the body), any cause.
    pub resets: u64,
    /// Every filter counter.
    pub filter: BTreeMap<String, u64>,
    /// Frames written (each with points, markers and diagnostics).
    pub frames: u64,
    /// Frames that held the last pose (`--settle`).
    pub held_frames: u64,
    /// Stamp of the first frame, s.
    pub first_frame_s: f64,
    /// Stamp of the last frame, s.
    pub last_frame_s: f64,
    /// Simulated seconds covered by the frames (last − first).
    pub sim_duration_s: f64,
    /// Seconds of input (last − first stamp of the samples).
    pub input_duration_s: f64,
    /// `sim.rate_hz`.
    pub rate_hz: f64,
    /// The integrator.
    pub integrator: &'static str,
    /// Substep length of the last frame stepped, s.
    pub dt_s: f64,
    /// Substeps over the whole run.
    pub substeps: u64,
    /// Particles of the garment.
    pub particles: usize,
    /// Springs of the garment.
    pub springs: usize,
    /// Capsules of the body.
    pub capsules: usize,
    /// Deepest penetration of a particle into the body over all frames, m.
    pub max_penetration_m: f64,
    /// Per-frame maximum penetration: p50, p99, max; frames and particle-frames over 5 mm
    /// (stepped frames only).
    pub penetration: PenetrationSummary,
    /// The naming preset that read the joints (a BVH input's may be chosen from its names).
    pub preset: &'static str,
    /// Farthest any particle got from the pelvis over all frames, m (the cloth stays on).
    pub max_distance_from_pelvis_m: f64,
    /// Non-finite states caught and rolled back by the engine.
    pub non_finite_events: u64,
    /// Frames that hit the substep cap.
    pub capped_frames: u64,
    /// Energy at the end, J.
    pub final_energy_j: f64,
    /// Messages written.
    pub output_messages: u64,
    /// Wall time of the whole run (reading, simulating, writing), s.
    pub wall_s: f64,
    /// Simulated seconds per wall second.
    pub realtime_factor: f64,
}

/// What the input side of a replay counted.
pub(super) struct InputCounts {
    pub storage: &'static str,
    pub source: &'static str,
    pub preset: &'static str,
    pub input_messages: BTreeMap<String, u64>,
    pub decode_errors: u64,
    pub skeleton_errors: u64,
    pub tf: TfStats,
    pub input_duration_s: f64,
}

/// Every filter counter, and the rejections by reason.
fn filter_counts(
    fs: &crate::skeleton::filter::FilterStats,
) -> (BTreeMap<String, u64>, BTreeMap<String, u64>) {
    let filter: BTreeMap<String, u64> = fs
        .fields()
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    let rejected = filter
        .iter()
        .filter_map(|(k, v)| k.strip_prefix("rejected_").map(|r| (r.to_string(), *v)))
        .collect();
    (filter, rejected)
}

/// Closes the output and makes the summary (the driver has a simulation).
pub(super) fn finish(
    input: &Path,
    output: &Path,
    config: &ReplayConfig,
    run: Run,
    start: Instant,
    counts: InputCounts,
) -> Result<ReplaySummary, ReplayError> {
    let Run {
        driver,
        sink,
        encoder,
        ..
    } = run;
    let sim = driver.sim().expect("checked by the caller");
    let ds = driver.stats();
    let fs = *driver.filter().stats();
    let (particles, springs, capsules) = (
        sim.particle_count(),
        sim.cloth().springs.count(),
        sim.capsules().len(),
    );
    let non_finite_events = sim.stats().non_finite_events;
    let final_energy_j = sim.energy().total();
    let output_messages = sink.written;
    encoder.finish()?;
    let wall_s = start.elapsed().as_secs_f64();
    let first = sink.first.unwrap_or(0.0);
    let sim_duration_s = sink.last - first;
    let (filter, rejected) = filter_counts(&fs);
    let ts = counts.tf;
    Ok(ReplaySummary {
        input: input.display().to_string(),
        storage: counts.storage,
        output: output.display().to_string(),
        source: counts.source,
        input_messages: counts.input_messages,
        decode_errors: counts.decode_errors,
        skeleton_errors: counts.skeleton_errors,
        tf_refused_transforms: ts.refused_transforms,
        tf_unrelated_messages: ts.unrelated_messages,
        tf_late_samples: ts.late_samples,
        samples: ds.samples,
        samples_accepted: ds.accepted,
        samples_rejected: ds.rejected,
        rejected,
        resets: fs.resets(),
        filter,
        frames: ds.frames,
        held_frames: ds.held_frames,
        first_frame_s: first,
        last_frame_s: sink.last,
        sim_duration_s,
        input_duration_s: counts.input_duration_s,
        rate_hz: config.driver.rate_hz,
        integrator: config.driver.sim.integrator.name(),
        dt_s: sink.last_dt,
        substeps: sink.substeps,
        particles,
        springs,
        capsules,
        max_penetration_m: sink.max_penetration,
        penetration: sink.pen.summary(),
        preset: counts.preset,
        max_distance_from_pelvis_m: sink.max_distance,
        non_finite_events,
        capped_frames: sink.capped,
        final_energy_j,
        output_messages,
        wall_s,
        realtime_factor: if wall_s > 0.0 {
            sim_duration_s / wall_s
        } else {
            0.0
        },
    })
}
