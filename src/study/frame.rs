//! `cloth_bench frame`: what one frame of the default skirt on the built-in dancer costs.
//!
//! By default the frame is the node's: its default parameters (`body.fit`, so a fitted waist,
//! and `collision.projection`) through its [`Driver`], the cloud and mesh messages built from
//! every frame as the node publishes them. `engine` times the engine's defaults alone, stepped
//! directly (no fit, no projection, no messages), as wave 1's figure did.

use std::time::Instant;

use crate::app::{Driver, DriverError, FrameView, OutputBuilder};
use crate::sim::{BodyModel, GarmentSpec, Integrator, SimError, SimParams, Simulation, SkirtSpec};
use crate::skeleton::demo::HulaDancer;
use crate::skeleton::filter::RawSample;

/// What to time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameRun {
    /// The integrator.
    pub integrator: Integrator,
    /// `sim.threads`.
    pub threads: usize,
    /// Frames per second of dance (`sim.rate_hz`).
    pub rate_hz: f64,
    /// Frames timed, after [`WARM_UP`] frames.
    pub frames: usize,
    /// The engine's defaults alone instead of the node's configuration and messages.
    pub engine: bool,
    /// Frames at the wall rate, sleeping between them as the node does, instead of back to back.
    pub paced: bool,
}

/// Frames stepped before timing.
pub const WARM_UP: u64 = 60;

/// Why the study could not run.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    /// The engine refused the scene.
    #[error("engine: {0}")]
    Sim(#[from] SimError),
    /// The node's driver refused its configuration.
    #[error("driver: {0}")]
    Driver(#[from] DriverError),
    /// The driver placed no cloth on the dancer.
    #[error("the driver placed no cloth on the dancer")]
    NoCloth,
    /// The cloth went non-finite while timed.
    #[error("the skirt blew up ({0} non-finite events)")]
    BlewUp(u64),
}

/// The result (`cloth_bench frame --json` prints it as is).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FrameStudy {
    /// `node` or `engine`.
    pub config: &'static str,
    /// Integrator name.
    pub integrator: &'static str,
    /// `sim.threads` asked for.
    pub threads: usize,
    /// Force threads used.
    pub force_threads: usize,
    /// Particles.
    pub particles: usize,
    /// Body capsules.
    pub capsules: usize,
    /// Frames per second of dance.
    pub rate_hz: f64,
    /// Frames timed.
    pub frames: usize,
    /// Substeps per frame.
    pub substeps_per_frame: f64,
    /// Wall ms of a frame (step and messages): mean, quantiles, minimum.
    pub frame_ms_mean: f64,
    /// Median.
    pub frame_ms_median: f64,
    /// 10th percentile.
    pub frame_ms_p10: f64,
    /// 90th percentile.
    pub frame_ms_p90: f64,
    /// Minimum.
    pub frame_ms_min: f64,
    /// Mean wall ms of the step alone.
    pub step_ms_mean: f64,
    /// Mean wall ms of building the cloud and mesh messages (0 for `engine`).
    pub output_ms_mean: f64,
    /// CPU ms per frame (this process, all threads).
    pub cpu_ms_per_frame: f64,
    /// Share of one core at `rate_hz`: CPU per frame × frames per second.
    pub core_share_at_rate: f64,
    /// Particles × substeps per second of step wall time.
    pub particle_substeps_per_s: f64,
}

/// One frame's cost: wall ms of the step and of building the messages.
#[derive(Clone, Copy)]
struct FrameCost {
    step_ms: f64,
    output_ms: f64,
}

/// The default skirt on the dancer, framed one by one.
enum Subject {
    Engine(Box<Simulation>),
    Node(Box<Driver>, Box<OutputBuilder>),
}

impl Subject {
    fn new(run: &FrameRun, dancer: &HulaDancer) -> Result<Self, FrameError> {
        if run.engine {
            let params = SimParams {
                integrator: run.integrator,
                threads: run.threads,
                ..Default::default()
            };
            let sim = Simulation::new(
                &GarmentSpec::Skirt(SkirtSpec::default()),
                BodyModel::default_adult(),
                params,
                &dancer.pose_at(0.0),
            )?;
            return Ok(Subject::Engine(Box::new(sim)));
        }
        let mut config = crate::app::replay::ReplayConfig::defaults().driver;
        config.sim.integrator = run.integrator;
        config.sim.threads = run.threads;
        config.rate_hz = run.rate_hz;
        Ok(Subject::Node(
            Box::new(Driver::new(config)?),
            Box::new(OutputBuilder::new("world")),
        ))
    }

    /// Frame `k`: the dancer's pose at `k / rate`.
    fn step(&mut self, dancer: &HulaDancer, k: u64, rate: f64) -> Result<FrameCost, FrameError> {
        let pose = dancer.pose_at(k as f64 / rate);
        let t = Instant::now();
        match self {
            Subject::Engine(sim) => {
                sim.step_frame(&pose, 1.0 / rate)?;
                let step_ms = t.elapsed().as_secs_f64() * 1e3;
                Ok(FrameCost {
                    step_ms,
                    output_ms: 0.0,
                })
            }
            Subject::Node(driver, out) => {
                let mut output_ms = 0.0;
                driver.push(&RawSample::from_pose(&pose), &mut |e, sim| {
                    let t = Instant::now();
                    std::hint::black_box(out.cloud(FrameView::of(sim), e.time));
                    std::hint::black_box(out.markers(FrameView::of(sim), e));
                    output_ms += t.elapsed().as_secs_f64() * 1e3;
                });
                let step_ms = t.elapsed().as_secs_f64() * 1e3 - output_ms;
                Ok(FrameCost { step_ms, output_ms })
            }
        }
    }

    fn sim(&self) -> Result<&Simulation, FrameError> {
        match self {
            Subject::Engine(sim) => Ok(sim),
            Subject::Node(driver, _) => driver.sim().ok_or(FrameError::NoCloth),
        }
    }
}

/// Times `run.frames` frames of the default skirt on the dancer, one by one.
pub fn run(run: &FrameRun) -> Result<FrameStudy, FrameError> {
    let dancer = HulaDancer::default();
    let mut subject = Subject::new(run, &dancer)?;
    for k in 0..WARM_UP {
        subject.step(&dancer, k, run.rate_hz)?;
    }
    let mut costs = Vec::with_capacity(run.frames);
    let s0 = subject.sim()?.stats().substeps;
    let cpu0 = super::output::cpu_seconds();
    let start = Instant::now();
    for k in WARM_UP..WARM_UP + run.frames as u64 {
        if run.paced {
            let due = std::time::Duration::from_secs_f64((k - WARM_UP) as f64 / run.rate_hz);
            std::thread::sleep(due.saturating_sub(start.elapsed()));
        }
        costs.push(subject.step(&dancer, k, run.rate_hz)?);
    }
    let cpu = super::output::cpu_seconds() - cpu0;
    let sim = subject.sim()?;
    if sim.stats().non_finite_events > 0 {
        return Err(FrameError::BlewUp(sim.stats().non_finite_events));
    }
    let substeps = sim.stats().substeps - s0;
    Ok(summarise(run, sim, &costs, substeps, cpu))
}

fn summarise(
    run: &FrameRun,
    sim: &Simulation,
    costs: &[FrameCost],
    substeps: u64,
    cpu: f64,
) -> FrameStudy {
    let frames = costs.len().max(1);
    let mut ms: Vec<f64> = costs.iter().map(|c| c.step_ms + c.output_ms).collect();
    ms.sort_by(f64::total_cmp);
    let q = |f: f64| ms.get(((ms.len().max(1) - 1) as f64 * f).round() as usize);
    let q = |f: f64| q(f).copied().unwrap_or(0.0);
    let step_total: f64 = costs.iter().map(|c| c.step_ms).sum();
    let output_total: f64 = costs.iter().map(|c| c.output_ms).sum();
    FrameStudy {
        config: if run.engine { "engine" } else { "node" },
        integrator: run.integrator.name(),
        threads: run.threads,
        force_threads: sim.force_threads(),
        particles: sim.particle_count(),
        capsules: sim.capsules().len(),
        rate_hz: run.rate_hz,
        frames: costs.len(),
        substeps_per_frame: substeps as f64 / frames as f64,
        frame_ms_mean: ms.iter().sum::<f64>() / frames as f64,
        frame_ms_median: q(0.5),
        frame_ms_p10: q(0.1),
        frame_ms_p90: q(0.9),
        frame_ms_min: q(0.0),
        step_ms_mean: step_total / frames as f64,
        output_ms_mean: output_total / frames as f64,
        cpu_ms_per_frame: cpu * 1e3 / frames as f64,
        core_share_at_rate: cpu / frames as f64 * run.rate_hz,
        particle_substeps_per_s: (sim.particle_count() as u64 * substeps) as f64
            / (step_total / 1e3).max(1e-12),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(engine: bool) -> FrameStudy {
        run(&FrameRun {
            integrator: Integrator::FbEuler,
            threads: 1,
            rate_hz: 60.0,
            frames: 3,
            engine,
            paced: false,
        })
        .unwrap()
    }

    #[test]
    fn the_node_frame_runs_the_nodes_configuration() {
        let (node, engine) = (frames(false), frames(true));
        assert_eq!((node.config, engine.config), ("node", "engine"));
        assert_eq!((node.particles, node.frames), (960, 3));
        // The node builds its messages; the engine run has none.
        assert!(node.output_ms_mean > 0.0 && engine.output_ms_mean == 0.0);
        // The node's fitted waist is narrower than the default skirt's: stiffer cells near
        // the waist, so a smaller stability bound and more substeps a frame.
        assert!(
            node.substeps_per_frame != engine.substeps_per_frame,
            "{} against {}",
            node.substeps_per_frame,
            engine.substeps_per_frame
        );
        assert!(node.cpu_ms_per_frame > 0.0 && node.frame_ms_min <= node.frame_ms_median);
    }
}
