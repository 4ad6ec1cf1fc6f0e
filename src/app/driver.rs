//! The simulation driven by skeleton samples, in the samples' own time.
//!
//! Simulated time follows the stamps, not the wall clock: frames fall at `t₀ + k/rate` from the
//! first pose, and a frame is stepped once a sample at or after its time has arrived, with the
//! body interpolated between the two samples around it (and, inside the engine, across every
//! substep). Samples go through the [`SampleFilter`] first: glitches are held or rejected and
//! counted, a loop or a teleport puts the cloth back on the body. When input stops, [`Driver::hold`]
//! keeps stepping on the last pose so the cloth settles.

use crate::sim::body::Performer;
use crate::sim::penetration::PenetrationStats;
use crate::sim::{BodyModel, FrameReport, GarmentSpec, Real, SimError, SimParams, Simulation};
use crate::skeleton::filter::{
    FilterOutcome, FilterParamError, FilterParams, RawSample, RejectReason, SampleFilter,
};
use crate::skeleton::smoothing::{OneEuro, OneEuroParams};
use crate::skeleton::Pose;

/// After a hold, a returning source this far behind the held frames restarts the frame clock at
/// its own stamps instead of waiting for them to catch up, s.
const MAX_RESUME_LAG_S: f64 = 1.0;

/// Everything the driver needs to build and run the simulation.
#[derive(Clone, Debug, PartialEq)]
pub struct DriverConfig {
    /// Engine parameters.
    pub sim: SimParams,
    /// The garment.
    pub garment: GarmentSpec,
    /// The body.
    pub body: BodyModel,
    /// Frames per simulated second (`sim.rate_hz`).
    pub rate_hz: f64,
    /// Input filter thresholds.
    pub filter: FilterParams,
    /// `body.fit = auto`: scale the body's radii and the garment's waist to the performer
    /// measured on the first pose (and again on a reset that finds another size).
    pub fit: bool,
    /// `skeleton.smoothing`: the one-euro filter on accepted poses (`None`: off).
    pub smoothing: Option<OneEuroParams>,
    /// The experimental layer pass (`Simulation::set_layer_pass`); no node parameter, for
    /// studies (`cloth_replay --layer-pass`, `costume_study --layer-pass`).
    #[doc(hidden)]
    pub layer_pass: bool,
}

impl Default for DriverConfig {
    fn default() -> Self {
        DriverConfig {
            sim: SimParams::default(),
            garment: GarmentSpec::Skirt(Default::default()),
            body: BodyModel::default_adult(),
            rate_hz: 60.0,
            filter: FilterParams::default(),
            fit: true,
            smoothing: None,
            layer_pass: false,
        }
    }
}

/// Errors of the driver's configuration.
#[derive(Debug, thiserror::Error)]
pub enum DriverError {
    /// Engine rejected something.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A filter threshold out of range.
    #[error(transparent)]
    Filter(#[from] FilterParamError),
    /// The frame rate out of range.
    #[error("sim.rate_hz = {0} is out of range: [1, 1000] Hz")]
    Rate(f64),
}

/// One stepped (or placed) frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameEvent {
    /// Simulated time of the frame, s (the stamp of its outputs).
    pub time: f64,
    /// Frame counter since the driver was made.
    pub index: u64,
    /// What the engine did (zero substeps for a placement after a reset).
    pub report: FrameReport,
    /// The cloth was (re)built: its topology may have changed (markers need a DELETEALL).
    pub topology_changed: bool,
    /// The cloth was put back on the body at this frame.
    pub reset: bool,
    /// The frame holds the last pose because input stopped.
    pub held: bool,
}

/// Input counters beyond the filter's own.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriverStats {
    /// Samples pushed.
    pub samples: u64,
    /// Samples accepted (including resets).
    pub accepted: u64,
    /// Samples rejected by the filter.
    pub rejected: u64,
    /// Frames emitted.
    pub frames: u64,
    /// Frames that held the last pose.
    pub held_frames: u64,
}

/// The simulation driven by samples.
pub struct Driver {
    config: DriverConfig,
    filter: SampleFilter,
    sim: Option<Simulation>,
    before: Option<Pose>,
    last: Option<Pose>,
    next_frame: f64,
    index: u64,
    paused: bool,
    holding: bool,
    topology_changed: bool,
    stats: DriverStats,
    last_reject: Option<RejectReason>,
    fit_scale: Real,
    penetration: PenetrationStats,
    smoother: OneEuro,
    /// Why the fixed `sim.dt` is unstable under the current parameters (warned once).
    dt_problem: Option<String>,
}

/// A fitted scale this close to the current one (or to 1) keeps the body as it is: joint
/// centres of different rigs differ by a few per cent anyway.
const FIT_DEAD_BAND: Real = 0.03;

/// The scale `body.fit` applies for `pose` (1 when off or unmeasurable).
fn fit_scale(fit: bool, pose: &Pose) -> Real {
    if !fit {
        return 1.0;
    }
    match Performer::measure(pose) {
        Some(p) if (p.scale() - 1.0).abs() > FIT_DEAD_BAND => p.scale(),
        _ => 1.0,
    }
}

/// The garment fitted to a performer of `scale` on `pose` (`body` already fitted): the waist
/// ring's height above the pelvis joint scales with the performer, and its radius fits the
/// trunk there (girth + twice the contact skin: the band's own skin plus as much ease, so a
/// bend of the back does not push the trunk through it) unless the configured one already
/// does (from a skin inside that to 1 cm outside). Skirt, pāʻū (its inner layer; the others
/// keep their spacing) and ti-leaf band alike. The length and hem are the garment's own. The
/// fit may not build (more leaves than a smaller band holds): [`fitted_simulation`] then falls
/// back to the configured garment.
fn fitted_garment(
    config: &DriverConfig,
    body: &BodyModel,
    pose: &Pose,
    scale: Real,
) -> GarmentSpec {
    let mut g = config.garment.clone();
    if !config.fit {
        return g;
    }
    let Some(w) = g.waist_mut() else {
        return g;
    };
    w.waist_height *= scale;
    let skin = config.sim.collision.thickness;
    let girth = body.girth_radius(pose, config.sim.collision.radius_scale, w.waist_height);
    let fit = girth + 2.0 * skin;
    if girth > 0.0 && (w.waist_radius < fit - skin || w.waist_radius > fit + 0.01) {
        w.waist_radius = fit;
    }
    // Keep the flare buildable: a narrower waist must not make the skirt shorter than its flare.
    if (w.hem_radius - w.waist_radius).abs() >= w.length {
        w.hem_radius = w.waist_radius + 0.95 * w.length;
    }
    g
}

/// The simulation of `config` placed on `pose`, its body and garment fitted to a performer of
/// `scale`. A fitted garment the engine refuses (more leaves than a smaller band holds, cells
/// of a wider pāʻū too coarse for self-contact) falls back to the configured garment, which
/// was validated; the fit is only tried once, by building the simulation itself.
fn fitted_simulation(
    config: &DriverConfig,
    pose: &Pose,
    scale: Real,
) -> Result<Simulation, SimError> {
    let body = config.body.fitted(scale);
    let garment = fitted_garment(config, &body, pose, scale);
    let built = match Simulation::new(&garment, body.clone(), config.sim, pose) {
        // The same garment would fail the same way (a pose the engine refuses).
        Err(e) if garment != config.garment => {
            // Said, not silent: the cloth then hangs at the configured waist.
            log::warn!(
                "body.fit: the garment fitted to this performer (scale {scale:.2}) is refused \
                 ({e}); the configured garment is used"
            );
            Simulation::new(&config.garment, body, config.sim, pose)
        }
        built => built,
    };
    built.map(|mut sim| {
        sim.set_layer_pass(config.layer_pass);
        sim
    })
}

fn check_rate(r: f64) -> Result<(), DriverError> {
    if r.is_finite() && (1.0..=1000.0).contains(&r) {
        Ok(())
    } else {
        Err(DriverError::Rate(r))
    }
}

impl Driver {
    /// A driver; the simulation is built on the first usable pose.
    pub fn new(config: DriverConfig) -> Result<Self, DriverError> {
        config.sim.validate().map_err(SimError::from)?;
        check_rate(config.rate_hz)?;
        let cloth = crate::sim::Cloth::build(&config.garment).map_err(SimError::from)?;
        crate::sim::world::check_layer_gap(&cloth, &config.sim)?;
        let filter = SampleFilter::new(config.filter.clone())?;
        Ok(Driver {
            filter,
            sim: None,
            before: None,
            last: None,
            next_frame: 0.0,
            index: 0,
            paused: false,
            holding: false,
            topology_changed: true,
            stats: DriverStats::default(),
            last_reject: None,
            fit_scale: 1.0,
            penetration: PenetrationStats::default(),
            smoother: OneEuro::new(config.smoothing.unwrap_or_default()),
            dt_problem: None,
            config,
        })
        .map(|mut d| {
            // Recorded, not logged: start-up refuses such a substep, and the validator builds
            // drivers to check proposals.
            d.dt_problem = d.fixed_dt_check();
            d
        })
    }

    /// The configuration in force.
    pub fn config(&self) -> &DriverConfig {
        &self.config
    }

    /// The simulation, once a pose has arrived.
    pub fn sim(&self) -> Option<&Simulation> {
        self.sim.as_ref()
    }

    /// The input filter (its counters).
    pub fn filter(&self) -> &SampleFilter {
        &self.filter
    }

    /// Mutable input filter (rate-limited logging needs it).
    pub fn filter_mut(&mut self) -> &mut SampleFilter {
        &mut self.filter
    }

    /// Counters.
    pub fn stats(&self) -> DriverStats {
        self.stats
    }

    /// Why the last sample was rejected, if it was.
    pub fn last_reject(&self) -> Option<RejectReason> {
        self.last_reject
    }

    /// The newest accepted pose.
    pub fn last_pose(&self) -> Option<&Pose> {
        self.last.as_ref()
    }

    /// Frame period, s.
    pub fn period(&self) -> f64 {
        1.0 / self.config.rate_hz
    }

    /// True while paused.
    pub fn paused(&self) -> bool {
        self.paused
    }

    /// Pause or resume stepping. Samples are still filtered while paused; on resume the cloth
    /// is carried with the pelvis to the newest sample ([`Simulation::carry_to`]) and the frame
    /// clock restarts one period after it (no catch-up burst, and no frame that would step the
    /// carried cloth with the body standing still).
    pub fn set_paused(&mut self, paused: bool) {
        if self.paused && !paused {
            if let Some(p) = &self.last {
                self.next_frame = p.time;
                self.before = None;
                // The dancer moved on meanwhile: the cloth goes with it, rather than the body
                // sweeping through it in the first frame.
                if let Some(sim) = &mut self.sim {
                    sim.carry_to(p);
                    self.next_frame += self.period();
                }
            }
        }
        self.paused = paused;
    }

    /// Stamp time of the next frame to be stepped.
    pub fn next_frame_time(&self) -> f64 {
        self.next_frame
    }

    /// Put the cloth back on the newest pose. Returns false before any pose has arrived.
    pub fn reset(&mut self, emit: &mut dyn FnMut(&FrameEvent, &Simulation)) -> bool {
        let Some(pose) = self.last.clone() else {
            return false;
        };
        self.place_on(&pose, emit);
        true
    }

    /// Apply a new configuration. A garment or body change rebuilds the cloth on the current
    /// pose; anything rejected changes nothing. Returns true when the cloth was rebuilt.
    pub fn set_config(&mut self, config: DriverConfig) -> Result<bool, DriverError> {
        config.sim.validate().map_err(SimError::from)?;
        check_rate(config.rate_hz)?;
        config.filter.validate()?;
        let rebuild = config.garment != self.config.garment
            || config.body != self.config.body
            || config.fit != self.config.fit;
        if rebuild || config.sim != self.config.sim {
            let cloth = crate::sim::Cloth::build(&config.garment).map_err(SimError::from)?;
            crate::sim::world::check_layer_gap(&cloth, &config.sim)?;
        }
        if let Some(sim) = &mut self.sim {
            if rebuild {
                let pose = sim.pose().clone();
                let scale = fit_scale(config.fit, &pose);
                let mut fresh = fitted_simulation(&config, &pose, scale)?;
                std::mem::swap(sim, &mut fresh);
                self.fit_scale = scale;
                self.topology_changed = true;
            } else {
                sim.set_params(config.sim)?;
                sim.set_layer_pass(config.layer_pass);
            }
        }
        self.filter.set_params(config.filter.clone())?;
        if config.smoothing != self.config.smoothing {
            self.smoother = OneEuro::new(config.smoothing.unwrap_or_default());
        }
        self.config = config;
        self.check_fixed_dt();
        Ok(rebuild)
    }

    /// Why the fixed `sim.dt` cannot be carried under the current parameters, if it cannot
    /// (a stiffness, mass or garment change after it was set).
    pub fn fixed_dt_problem(&self) -> Option<&str> {
        self.dt_problem.as_deref()
    }

    fn fixed_dt_check(&self) -> Option<String> {
        crate::sim::stability::check_fixed_dt(&self.config.garment, &self.config.sim)
            .err()
            .map(|e| format!("the parameters in force make the fixed substep unstable: {e}"))
    }

    /// Warn once when the parameters in force make the fixed substep unstable.
    fn check_fixed_dt(&mut self) {
        let problem = self.fixed_dt_check();
        if let (Some(p), None) = (&problem, &self.dt_problem) {
            log::warn!("{p}");
        }
        self.dt_problem = problem;
    }

    /// Feed one sample; every frame it completes is passed to `emit`. Returns the filter's verdict.
    pub fn push(
        &mut self,
        raw: &RawSample,
        emit: &mut dyn FnMut(&FrameEvent, &Simulation),
    ) -> FilterOutcome {
        self.stats.samples += 1;
        let mut outcome = self.filter.push(raw);
        if let Some(p) = self.config.smoothing {
            match &mut outcome {
                FilterOutcome::Accepted(pose) => self.smoother.apply(pose),
                FilterOutcome::Reset(pose) => {
                    self.smoother = OneEuro::new(p);
                    self.smoother.apply(pose);
                }
                FilterOutcome::Rejected(_) => {}
            }
        }
        match &outcome {
            FilterOutcome::Rejected(r) => {
                self.stats.rejected += 1;
                self.last_reject = Some(*r);
            }
            FilterOutcome::Reset(pose) => {
                self.stats.accepted += 1;
                self.last = Some(pose.clone());
                self.before = None;
                self.holding = false;
                if !self.paused {
                    self.place_on(pose, emit);
                }
            }
            FilterOutcome::Accepted(pose) => {
                self.stats.accepted += 1;
                if self.holding {
                    // Input came back after a hold. The held frames ran on the wall clock and
                    // may be a little ahead of this stamp: keep the frame clock where it is, so
                    // output stamps never go backwards, and frames resume once the stamps pass
                    // it. Only a source far behind (over a second) restarts the clock at its own
                    // stamp.
                    self.holding = false;
                    self.before = None;
                    if pose.time + MAX_RESUME_LAG_S < self.next_frame || pose.time > self.next_frame
                    {
                        self.next_frame = pose.time;
                    }
                } else {
                    self.before = self.last.take();
                }
                self.last = Some(pose.clone());
                if self.sim.is_none() {
                    self.place_on(pose, emit);
                } else if !self.paused {
                    self.step_due(emit);
                }
            }
        }
        outcome
    }

    /// Input stopped: step frames on the last pose up to simulated time `until`, so the cloth
    /// settles. Frames resume from real samples as soon as one arrives.
    pub fn hold(&mut self, until: f64, emit: &mut dyn FnMut(&FrameEvent, &Simulation)) {
        if self.paused || self.sim.is_none() {
            return;
        }
        let Some(pose) = self.last.clone() else {
            return;
        };
        self.holding = true;
        let period = self.period();
        // At most one second of frames per call.
        let mut budget = self.config.rate_hz.ceil() as usize;
        while self.next_frame <= until + 1e-9 && budget > 0 {
            let mut target = pose.clone();
            target.time = self.next_frame;
            self.step_to(&target, period, true, emit);
            budget -= 1;
        }
    }

    /// Per-frame penetration statistics of every stepped frame so far.
    pub fn penetration(&self) -> &PenetrationStats {
        &self.penetration
    }

    /// The body fit in use (1 = the body and garment as configured).
    pub fn fit_scale(&self) -> Real {
        self.fit_scale
    }

    fn place_on(&mut self, pose: &Pose, emit: &mut dyn FnMut(&FrameEvent, &Simulation)) {
        let scale = fit_scale(self.config.fit, pose);
        let refit = (scale - self.fit_scale).abs() > FIT_DEAD_BAND * self.fit_scale;
        match &mut self.sim {
            Some(sim) if !refit => sim.reset_on_body(pose),
            _ => match fitted_simulation(&self.config, pose, scale) {
                Ok(sim) => {
                    self.sim = Some(sim);
                    self.fit_scale = scale;
                    self.topology_changed = true;
                }
                // The configuration was validated; a pose the engine refuses is dropped.
                Err(_) if self.sim.is_none() => return,
                Err(_) => self.sim.as_mut().expect("some").reset_on_body(pose),
            },
        }
        self.next_frame = pose.time + self.period();
        let sim = self.sim.as_ref().expect("just built");
        let event = FrameEvent {
            time: pose.time,
            index: self.index,
            report: FrameReport {
                capsules_total: sim.capsules().len(),
                ..Default::default()
            },
            topology_changed: std::mem::take(&mut self.topology_changed),
            reset: true,
            held: false,
        };
        self.index += 1;
        self.stats.frames += 1;
        emit(&event, sim);
    }

    fn step_due(&mut self, emit: &mut dyn FnMut(&FrameEvent, &Simulation)) {
        let Some(last) = self.last.clone() else {
            return;
        };
        let period = self.period();
        while self.next_frame <= last.time + 1e-9 {
            let target = match &self.before {
                Some(b) if last.time > b.time && self.next_frame > b.time => {
                    let t = ((self.next_frame - b.time) / (last.time - b.time)) as f32;
                    let mut p = b.lerp(&last, t.clamp(0.0, 1.0));
                    p.time = self.next_frame;
                    p
                }
                _ => {
                    let mut p = last.clone();
                    p.time = self.next_frame;
                    p
                }
            };
            self.step_to(&target, period, false, emit);
        }
    }

    fn step_to(
        &mut self,
        target: &Pose,
        period: f64,
        held: bool,
        emit: &mut dyn FnMut(&FrameEvent, &Simulation),
    ) {
        let Some(sim) = &mut self.sim else { return };
        // Filtered poses are finite; a refused one steps nothing.
        let report = sim.step_frame(target, period).unwrap_or_default();
        if report.substeps > 0 {
            self.penetration.record(sim.penetration());
        }
        let event = FrameEvent {
            time: self.next_frame,
            index: self.index,
            report,
            topology_changed: std::mem::take(&mut self.topology_changed),
            reset: false,
            held,
        };
        self.index += 1;
        self.stats.frames += 1;
        if held {
            self.stats.held_frames += 1;
        }
        self.next_frame += period;
        emit(&event, sim);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Cloth;
    use crate::skeleton::demo::HulaDancer;

    fn feed(driver: &mut Driver, dancer: &HulaDancer, rate: f64, seconds: f64) -> Vec<FrameEvent> {
        let mut frames = vec![];
        let n = (rate * seconds) as usize;
        for k in 0..=n {
            let t = k as f64 / rate;
            let raw = RawSample::from_pose(&dancer.pose_at(t));
            driver.push(&raw, &mut |e, _| frames.push(*e));
        }
        frames
    }

    #[test]
    fn frames_follow_the_stamps_at_the_frame_rate() {
        let mut d = Driver::new(DriverConfig::default()).unwrap();
        let dancer = HulaDancer::default();
        // 100 Hz input, 60 Hz frames over 2 s: a placement plus 120 frames.
        let frames = feed(&mut d, &dancer, 100.0, 2.0);
        assert!(frames[0].reset && frames[0].topology_changed);
        assert_eq!(frames.len(), 121);
        for (k, f) in frames.iter().enumerate() {
            assert!(
                (f.time - k as f64 / 60.0).abs() < 1e-9,
                "frame {k} at {}",
                f.time
            );
        }
        assert!(frames[1..]
            .iter()
            .all(|f| f.report.substeps > 0 && !f.reset));
    }

    /// While paused the dancer moves on; on resume the cloth is carried to the newest pose (the
    /// engine's `carry_to`, tested in `tests/engine_scene.rs`), so the first frame starts where
    /// the dancer is instead of dragging the waist ring across the whole gap.
    #[test]
    fn resuming_carries_the_cloth_to_where_the_dancer_is() {
        let mut d = Driver::new(DriverConfig::default()).unwrap();
        let dancer = HulaDancer::default();
        feed(&mut d, &dancer, 60.0, 1.0);
        d.set_paused(true);
        let gap = |k: usize| RawSample::from_pose(&dancer.pose_at(1.0 + k as f64 / 60.0));
        for k in 1..=45 {
            d.push(&gap(k), &mut |_, _| {});
        }
        d.set_paused(false);
        let newest = dancer.pose_at(1.75);
        let pelvis = |p: &Pose| p.get(crate::skeleton::Joint::Pelvis);
        let at = pelvis(d.sim().unwrap().pose());
        let want = pelvis(&newest);
        assert!(
            (0..3).all(|k| (at[k] - want[k]).abs() < 1e-5),
            "{at:?} vs {want:?}"
        );
        // Frames resume with the next sample: one per sample, none at the carried pose itself.
        let mut stamps = Vec::new();
        for k in 46..=50 {
            d.push(&gap(k), &mut |e, _| stamps.push(e.time));
        }
        let want: Vec<f64> = (46..=50).map(|k| 1.0 + k as f64 / 60.0).collect();
        assert_eq!(stamps.len(), want.len(), "{stamps:?}");
        assert!(
            stamps.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-9),
            "{stamps:?}"
        );
        let report = d.sim().unwrap().last_report();
        assert!(report.max_penetration < 0.01, "{}", report.max_penetration);
    }

    #[test]
    fn a_rejected_sample_keeps_the_cloth_going() {
        let mut d = Driver::new(DriverConfig::default()).unwrap();
        let dancer = HulaDancer::default();
        feed(&mut d, &dancer, 60.0, 0.5);
        // A repeated stamp is rejected and produces nothing.
        let raw = RawSample::from_pose(&dancer.pose_at(0.5));
        let mut n = 0;
        let out = d.push(&raw, &mut |_, _| n += 1);
        assert!(matches!(out, FilterOutcome::Rejected(_)));
        assert_eq!(n, 0);
        assert_eq!(d.stats().rejected, 1);
    }

    #[test]
    fn holding_settles_on_the_last_pose() {
        let mut d = Driver::new(DriverConfig::default()).unwrap();
        let dancer = HulaDancer::default();
        feed(&mut d, &dancer, 60.0, 1.0);
        let mut held = vec![];
        d.hold(3.0, &mut |e, _| held.push(*e));
        assert_eq!(held.len(), 60, "one second of frames per call");
        assert!(held.iter().all(|f| f.held));
        // New input resumes from its own stamp.
        let mut frames = vec![];
        d.push(&RawSample::from_pose(&dancer.pose_at(5.0)), &mut |e, _| {
            frames.push(*e)
        });
        d.push(&RawSample::from_pose(&dancer.pose_at(5.1)), &mut |e, _| {
            frames.push(*e)
        });
        assert!(frames.iter().all(|f| !f.held && f.time >= 5.0));
    }

    #[test]
    fn output_stamps_never_go_backwards_when_input_resumes_behind_a_hold() {
        let mut d = Driver::new(DriverConfig::default()).unwrap();
        let dancer = HulaDancer::default();
        let mut times = vec![];
        for k in 0..=30 {
            let raw = RawSample::from_pose(&dancer.pose_at(k as f64 / 60.0));
            d.push(&raw, &mut |e, _| times.push(e.time));
        }
        // Held on the wall clock up to 0.8 s, then a sample stamped 0.75 s arrives (late).
        d.hold(0.8, &mut |e, _| times.push(e.time));
        for k in 0..20 {
            let t = 0.75 + k as f64 / 60.0;
            d.push(&RawSample::from_pose(&dancer.pose_at(t)), &mut |e, _| {
                times.push(e.time)
            });
        }
        assert!(
            times.windows(2).all(|w| w[1] > w[0]),
            "stamps must increase: {times:?}"
        );
        assert!(
            *times.last().unwrap() > 0.9,
            "frames resumed after the stamps passed the hold"
        );
    }

    #[test]
    fn a_garment_change_rebuilds_and_a_bad_config_changes_nothing() {
        let mut d = Driver::new(DriverConfig::default()).unwrap();
        let dancer = HulaDancer::default();
        feed(&mut d, &dancer, 60.0, 0.2);
        let mut cfg = d.config().clone();
        cfg.sim.cloth.mass = -1.0;
        assert!(d.set_config(cfg).is_err());
        assert!(d.config().sim.cloth.mass > 0.0);
        let mut cfg = d.config().clone();
        if let GarmentSpec::Skirt(s) = &mut cfg.garment {
            s.columns = 24;
        }
        assert!(d.set_config(cfg).unwrap());
        assert_eq!(d.sim().unwrap().particle_count(), 24 * 20);
        let mut frames = vec![];
        d.push(&RawSample::from_pose(&dancer.pose_at(0.25)), &mut |e, _| {
            frames.push(*e)
        });
        assert!(frames[0].topology_changed);
    }

    fn positions(sim: &Simulation) -> Vec<[f64; 3]> {
        let st = sim.state();
        (0..sim.particle_count())
            .map(|i| [st.x[i] as f64, st.y[i] as f64, st.z[i] as f64])
            .collect()
    }

    /// The ring a built cloth hangs from, in the pelvis frame: radius and height of its first
    /// piece's pinned top (a tube's waist ring; for a leaf, the midpoint of its top edge, which
    /// lies on the band).
    fn built_ring(cloth: &Cloth) -> (Real, Real) {
        let top: Vec<[Real; 3]> = (0..cloth.piece_len)
            .filter(|&p| cloth.pinned[p])
            .map(|p| cloth.rest[p])
            .collect();
        let points = if cloth.wrap {
            top
        } else {
            let n = top.len() as Real;
            vec![[0, 1, 2].map(|k| top.iter().map(|q| q[k]).sum::<Real>() / n)]
        };
        let n = points.len() as Real;
        let radius = points.iter().map(|q| q[0].hypot(q[1])).sum::<Real>() / n;
        let height = points.iter().map(|q| q[2]).sum::<Real>() / n;
        (radius, height)
    }

    /// A small performer (1.35 m): skirt, pāʻū and ti-leaf band alike are built on the ring
    /// that fits their trunk (girth + two skins, at the scaled height); leaves that no longer
    /// fit round the smaller band keep the configured (validated) garment.
    #[test]
    fn every_waist_garment_is_fitted_to_the_performer() {
        use crate::sim::{PauSpec, SkirtSpec, TiLeafSpec};
        use crate::skeleton::demo::HulaDancerParams;
        let small = HulaDancer::new(HulaDancerParams {
            height_m: 1.35,
            ..Default::default()
        })
        .unwrap();
        // 16 leaves fit round the fitted band; the default 24 (as many as the configured band
        // nearly holds) do not.
        let ti = TiLeafSpec {
            strips: 16,
            ..Default::default()
        };
        let crowded = TiLeafSpec::default();
        let garments = [
            GarmentSpec::Skirt(SkirtSpec::default()),
            GarmentSpec::Pau(PauSpec::default()),
            GarmentSpec::TiLeaf(ti),
            GarmentSpec::TiLeaf(crowded),
        ];
        // f32 trigonometry around the ring; fitting moves it by a skin or more.
        let near = |a: Real, b: Real| (a - b).abs() < 1e-5;
        for (k, garment) in garments.into_iter().enumerate() {
            let cfg = DriverConfig {
                garment: garment.clone(),
                ..Default::default()
            };
            let mut d = Driver::new(cfg.clone()).unwrap();
            d.push(&RawSample::from_pose(&small.pose_at(0.5)), &mut |_, _| {});
            let scale = d.fit_scale();
            assert!(scale < 0.9, "{k}: scale {scale}");
            let sim = d.sim().expect("placed on the first pose");
            let (radius, height) = built_ring(sim.cloth());
            let c = garment.waist().unwrap();
            if k == 3 {
                assert!(near(radius, c.waist_radius), "crowded leaves keep the band");
                assert!(near(height, c.waist_height), "and its height");
                continue;
            }
            let fitted_height = c.waist_height * scale;
            assert!(near(height, fitted_height), "{k}: height {height}");
            // The fitted body (the simulation's own) on the pose it was placed on.
            let skin = cfg.sim.collision.thickness;
            let girth =
                sim.body()
                    .girth_radius(sim.pose(), cfg.sim.collision.radius_scale, fitted_height);
            assert!(
                girth > 0.0 && girth + 2.0 * skin < c.waist_radius - skin,
                "{k}: {girth}"
            );
            assert!(near(radius, girth + 2.0 * skin), "{k}: radius {radius}");
        }
    }

    #[test]
    fn reset_puts_the_cloth_back_where_a_fresh_cloth_starts_and_counts() {
        let mut d = Driver::new(DriverConfig::default()).unwrap();
        assert!(
            !d.reset(&mut |_, _| panic!("nothing to emit")),
            "no pose yet"
        );
        let dancer = HulaDancer::default();
        feed(&mut d, &dancer, 60.0, 1.5);
        let pose = d.last_pose().unwrap().clone();
        // The reference: a cloth built fresh on the same pose (as the first sample places it,
        // with the garment and body fitted to the performer as the driver fits them).
        let fresh = fitted_simulation(d.config(), &pose, d.fit_scale()).unwrap();
        let want = positions(&fresh);
        let far = |a: &[[f64; 3]]| {
            a.iter()
                .zip(&want)
                .map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).abs()).fold(0.0, f64::max))
                .fold(0.0, f64::max)
        };
        let before = positions(d.sim().unwrap());
        assert!(
            far(&before) > 1e-3,
            "the dance moved the cloth off its start"
        );
        let resets = d.sim().unwrap().stats().resets;
        let mut events = vec![];
        assert!(d.reset(&mut |e, _| events.push(*e)));
        assert_eq!(events.len(), 1);
        assert!(events[0].reset && events[0].time == pose.time);
        let sim = d.sim().unwrap();
        assert!(
            far(&positions(sim)) < 1e-6,
            "off by {}",
            far(&positions(sim))
        );
        let st = sim.state();
        assert!([&st.vx, &st.vy, &st.vz]
            .iter()
            .all(|v| v.iter().all(|&x| x == 0.0)));
        assert_eq!(sim.stats().resets, resets + 1);
        // The frame clock goes on from the reset: the next sample steps one frame on.
        let mut next = vec![];
        d.push(
            &RawSample::from_pose(&dancer.pose_at(pose.time + 1.0 / 60.0)),
            &mut |e, _| next.push(*e),
        );
        assert!(next.iter().all(|e| !e.reset && e.time > pose.time));
    }
}
