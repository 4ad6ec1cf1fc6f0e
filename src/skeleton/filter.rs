//! Validation of skeleton samples from any source (TF, the `Skeleton` topic, a bag), before they
//! move the body the cloth collides with.
//!
//! Input from trackers and recordings is messy: joints go missing or NaN, confidences drop,
//! stamps repeat or run backwards, a bag loops, a tracker swaps bodies for one frame. The cloth
//! must keep going through all of it, so [`SampleFilter::push`] turns every [`RawSample`] into
//! one [`FilterOutcome`]:
//!
//! - **Accepted**: a complete pose. Joints that are missing, NaN, absurd (beyond
//!   [`FilterParams::max_coordinate_m`]), below [`FilterParams::min_confidence`] or moving
//!   faster than [`FilterParams::max_joint_speed_mps`] are *held* at their last good value for
//!   up to [`FilterParams::max_hold_s`]; after that (or if never seen) they are *synthesised*
//!   (rules below). Each case is counted in [`FilterStats`].
//! - **Rejected**: nothing changes: a repeated or slightly backward stamp, a sample with no
//!   usable essential joint, a one-frame teleport, or any sample before a pose with every
//!   essential joint ([`Joint::ESSENTIAL`]: pelvis, hips, knees, ankles) has been seen.
//! - **Reset**: the cloth must be put back on the body: the first usable pose; time jumping
//!   back by more than [`FilterParams::loop_backward_s`] (a looping bag); a forward gap longer
//!   than [`FilterParams::max_gap_s`]; a teleport (the body moved more than
//!   [`FilterParams::teleport_distance_m`] at once, faster than
//!   [`FilterParams::teleport_speed_mps`]) that is still there
//!   [`FilterParams::teleport_confirm_samples`] samples in a row. After a reset nothing is held
//!   from before it (it was in another place or another timeline).
//!
//! # Synthesising a joint
//! A joint that was seen before follows its parent in [`super::BONES`] at the last offset
//! measured between them (a lost hand keeps moving with the arm). A joint never seen is placed
//! by anatomy, with the height H estimated from the measured legs (leg = 0.491H, see
//! [`super::demo::Proportions`]; 1.65 m if unknown), z up (REP-103), the lateral axis from the
//! right to the left hip and forward = lateral × up:
//!
//! | joint | rule |
//! |---|---|
//! | pelvis | mid-point of the hips |
//! | hip | the other hip mirrored through the pelvis, else pelvis ± 0.053H lateral |
//! | knee | mid-point of hip and ankle, 0.04H forward |
//! | ankle | knee − 0.246H up |
//! | foot | ankle + 0.075H forward − 0.027H up |
//! | spine, chest | 0.35 and 0.66 of the way from the pelvis to the neck, else 0.10H / 0.19H above the pelvis |
//! | neck | mid-point of the shoulders, else 0.288H above the pelvis |
//! | head | neck + 0.118H up |
//! | shoulder | neck ± 0.12H lateral |
//! | elbow, wrist | hanging: 0.188H below the shoulder, 0.145H below the elbow |
//!
//! As a last resort (no neighbour at all) a joint keeps its last output position.

use nalgebra::Vector3;
use thiserror::Error;

use super::{Joint, Pose, BONES, JOINT_COUNT};

type V3 = Vector3<f64>;

/// One sample as received, before validation.
#[derive(Clone, Debug, PartialEq)]
pub struct RawSample {
    /// Stamp (s).
    pub time: f64,
    /// Position of each joint (fixed frame, m), `None` where the source has none.
    pub joints: [Option<[f32; 3]>; JOINT_COUNT],
    /// Confidence of each joint in [0, 1], `None` where the source gives none (trusted).
    pub confidences: [Option<f32>; JOINT_COUNT],
    /// Joint names in the message that are not canonical joints (ignored, counted).
    pub unknown_names: u32,
}

/// A sample whose arrays do not fit together.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum SampleError {
    /// `joint_names` and `positions` differ in length.
    #[error("skeleton sample has {names} joint names but {positions} positions")]
    LengthMismatch {
        /// Number of names.
        names: usize,
        /// Number of positions.
        positions: usize,
    },
    /// `confidences` is neither empty nor one per joint name.
    #[error("skeleton sample has {names} joint names but {confidences} confidences (expected 0 or {names})")]
    ConfidenceMismatch {
        /// Number of names.
        names: usize,
        /// Number of confidences.
        confidences: usize,
    },
    /// A joint name appears twice.
    #[error("skeleton sample names joint `{name}` twice")]
    DuplicateJoint {
        /// The repeated name.
        name: String,
    },
}

impl RawSample {
    /// A sample at `time` with no joints.
    pub fn new(time: f64) -> RawSample {
        RawSample {
            time,
            joints: [None; JOINT_COUNT],
            confidences: [None; JOINT_COUNT],
            unknown_names: 0,
        }
    }

    /// Every joint of a pose, fully trusted.
    pub fn from_pose(pose: &Pose) -> RawSample {
        let mut s = RawSample::new(pose.time);
        for (j, p) in s.joints.iter_mut().zip(pose.positions.iter()) {
            *j = Some(*p);
        }
        s
    }

    /// Joints found in TF (as [`super::naming::FrameNaming::resolve`] gives them).
    pub fn from_positions(time: f64, positions: &[Option<[f64; 3]>; JOINT_COUNT]) -> RawSample {
        let mut s = RawSample::new(time);
        for (j, p) in s.joints.iter_mut().zip(positions.iter()) {
            *j = p.map(to_f32);
        }
        s
    }

    /// A sample from parallel arrays, as in `cloth_sim/msg/Skeleton`: names that are not
    /// canonical joints are ignored (and counted); `confidences` is empty or one per name.
    pub fn from_named<S: AsRef<str>>(
        time: f64,
        joint_names: &[S],
        positions: &[[f64; 3]],
        confidences: &[f32],
    ) -> Result<RawSample, SampleError> {
        if joint_names.len() != positions.len() {
            return Err(SampleError::LengthMismatch {
                names: joint_names.len(),
                positions: positions.len(),
            });
        }
        if !confidences.is_empty() && confidences.len() != joint_names.len() {
            return Err(SampleError::ConfidenceMismatch {
                names: joint_names.len(),
                confidences: confidences.len(),
            });
        }
        let mut s = RawSample::new(time);
        let mut seen: Vec<&str> = Vec::with_capacity(joint_names.len());
        for (i, name) in joint_names.iter().enumerate() {
            let name = name.as_ref();
            if seen.contains(&name) {
                return Err(SampleError::DuplicateJoint {
                    name: name.to_string(),
                });
            }
            seen.push(name);
            match Joint::from_name(name) {
                Some(j) => {
                    s.joints[j.index()] = Some(to_f32(positions[i]));
                    s.confidences[j.index()] = confidences.get(i).copied();
                }
                None => s.unknown_names += 1,
            }
        }
        Ok(s)
    }
}

/// f64 to f32; values beyond f32's range become infinite, and are then caught as absurd.
fn to_f32(p: [f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

/// Thresholds of the [`SampleFilter`].
#[derive(Clone, Debug, PartialEq)]
pub struct FilterParams {
    /// Joints with a confidence below this are held. Default 0.3. Range 0–1.
    pub min_confidence: f32,
    /// A coordinate larger than this in magnitude is absurd and its joint held (m).
    /// Default 100. Range 1–10⁶.
    pub max_coordinate_m: f32,
    /// A joint moving faster than this since its last good value is held (m/s). Default 20
    /// (fast hands reach about 10). Range 1–1000.
    pub max_joint_speed_mps: f32,
    /// The body (median over its joints) moving more than this at once is a teleport (m).
    /// Default 1. Range 0.05–100.
    pub teleport_distance_m: f32,
    /// ... if it also moved faster than this (m/s), so that a long dropout is not a teleport.
    /// Default 10. Range 0.1–1000.
    pub teleport_speed_mps: f32,
    /// A teleport seen in this many consecutive samples (within half the teleport distance of
    /// each other) resets onto the new place; fewer are rejected. Default 2. Range 1–100.
    pub teleport_confirm_samples: u32,
    /// A stamp this much earlier than the last one is a loop (a bag restarting): reset (s).
    /// Smaller backward steps are rejected. Default 0.5. Range 0.001–10⁶.
    pub loop_backward_s: f64,
    /// A forward gap longer than this resets: the input was lost (s). Default 5. Range 0.01–10⁶.
    pub max_gap_s: f64,
    /// An invalid joint is held at its last good value for at most this long, then
    /// synthesised (s). Default 0.5. Range 0–60.
    pub max_hold_s: f64,
    /// Shortest interval between two [`SampleFilter::log_line`] reports (s). Default 5.
    /// Range 0–3600.
    pub log_interval_s: f64,
}

impl Default for FilterParams {
    fn default() -> Self {
        FilterParams {
            min_confidence: 0.3,
            max_coordinate_m: 100.0,
            max_joint_speed_mps: 20.0,
            teleport_distance_m: 1.0,
            teleport_speed_mps: 10.0,
            teleport_confirm_samples: 2,
            loop_backward_s: 0.5,
            max_gap_s: 5.0,
            max_hold_s: 0.5,
            log_interval_s: 5.0,
        }
    }
}

/// A filter threshold outside its range.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("skeleton filter parameter `{name}` = {value} is outside its range [{min}, {max}]")]
pub struct FilterParamError {
    /// The field of [`FilterParams`].
    pub name: &'static str,
    /// The rejected value.
    pub value: f64,
    /// Smallest allowed value.
    pub min: f64,
    /// Largest allowed value.
    pub max: f64,
}

impl FilterParams {
    /// The first threshold out of range, if any.
    pub fn validate(&self) -> Result<(), FilterParamError> {
        let checks: [(&'static str, f64, f64, f64); 10] = [
            ("min_confidence", self.min_confidence as f64, 0.0, 1.0),
            ("max_coordinate_m", self.max_coordinate_m as f64, 1.0, 1e6),
            (
                "max_joint_speed_mps",
                self.max_joint_speed_mps as f64,
                1.0,
                1000.0,
            ),
            (
                "teleport_distance_m",
                self.teleport_distance_m as f64,
                0.05,
                100.0,
            ),
            (
                "teleport_speed_mps",
                self.teleport_speed_mps as f64,
                0.1,
                1000.0,
            ),
            (
                "teleport_confirm_samples",
                self.teleport_confirm_samples as f64,
                1.0,
                100.0,
            ),
            ("loop_backward_s", self.loop_backward_s, 0.001, 1e6),
            ("max_gap_s", self.max_gap_s, 0.01, 1e6),
            ("max_hold_s", self.max_hold_s, 0.0, 60.0),
            ("log_interval_s", self.log_interval_s, 0.0, 3600.0),
        ];
        for (name, value, min, max) in checks {
            if !(value.is_finite() && value >= min && value <= max) {
                return Err(FilterParamError {
                    name,
                    value,
                    min,
                    max,
                });
            }
        }
        Ok(())
    }
}

/// What became of one sample.
#[derive(Clone, Debug, PartialEq)]
pub enum FilterOutcome {
    /// A complete pose to move the body to.
    Accepted(Pose),
    /// The sample was dropped; the body stays where it was.
    Rejected(RejectReason),
    /// A complete pose onto which the cloth must be put back (see
    /// [`SampleFilter::last_reset_cause`] for why).
    Reset(Pose),
}

/// Why a sample was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Error)]
pub enum RejectReason {
    /// The stamp is NaN or infinite.
    #[error("non-finite stamp")]
    NonFiniteStamp,
    /// The stamp equals the previous one.
    #[error("repeated stamp")]
    RepeatedStamp,
    /// The stamp is earlier than the previous one (by less than a loop).
    #[error("backward stamp")]
    BackwardStamp,
    /// No essential joint of the sample is usable.
    #[error("no usable essential joint")]
    Unusable,
    /// No pose with every essential joint has been seen yet.
    #[error("essential joints never seen together")]
    EssentialNeverSeen,
    /// The body jumped (a teleport not confirmed by the following samples).
    #[error("teleport")]
    Teleport,
}

/// Why a [`FilterOutcome::Reset`] was issued.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ResetCause {
    /// The first usable pose.
    First,
    /// Time jumped back (a bag looping).
    Loop,
    /// A forward gap longer than [`FilterParams::max_gap_s`].
    Gap,
    /// A confirmed teleport.
    Teleport,
}

macro_rules! counters {
    ($( $(#[$doc:meta])* $field:ident : $label:literal ),* $(,)?) => {
        /// Counts of what the filter did, since it was made. Joint counters count joint-samples.
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
        pub struct FilterStats {
            $( $(#[$doc])* pub $field: u64, )*
        }

        impl FilterStats {
            /// Every counter as `(field name, value)`, e.g. for `/diagnostics` key-values.
            pub fn fields(&self) -> Vec<(&'static str, u64)> {
                vec![$( (stringify!($field), self.$field) ),*]
            }

            fn labelled(&self) -> Vec<(&'static str, u64)> {
                vec![$( ($label, self.$field) ),*]
            }

            /// Field-wise `self − earlier`: what happened in between.
            pub fn since(&self, earlier: &FilterStats) -> FilterStats {
                FilterStats { $( $field: self.$field.saturating_sub(earlier.$field), )* }
            }
        }
    };
}

counters! {
    /// Samples pushed.
    received: "received",
    /// Samples accepted (not counting resets).
    accepted: "accepted",
    /// Resets on the first usable pose.
    reset_first: "reset (first pose)",
    /// Resets on a loop (time jumped back).
    reset_loop: "reset (loop)",
    /// Resets after a long gap.
    reset_gap: "reset (gap)",
    /// Resets on a confirmed teleport.
    reset_teleport: "reset (teleport)",
    /// Rejected: non-finite stamp.
    rejected_non_finite_stamp: "rejected (non-finite stamp)",
    /// Rejected: repeated stamp.
    rejected_repeated_stamp: "rejected (repeated stamp)",
    /// Rejected: backward stamp.
    rejected_backward_stamp: "rejected (backward stamp)",
    /// Rejected: no usable essential joint.
    rejected_unusable: "rejected (no usable essential joint)",
    /// Rejected: essential joints not yet seen together.
    rejected_essential_never_seen: "rejected (essential joints never seen)",
    /// Rejected: unconfirmed teleport.
    rejected_teleport: "rejected (teleport)",
    /// Joints missing from a sample.
    joints_missing: "joints missing",
    /// Joints with a NaN or infinite coordinate.
    joints_non_finite: "joints NaN",
    /// Joints beyond the coordinate limit.
    joints_absurd: "joints absurd",
    /// Joints below the confidence threshold.
    joints_low_confidence: "joints low confidence",
    /// Joints faster than the speed limit.
    joints_too_fast: "joints too fast",
    /// Invalid joints filled by synthesis rather than by holding.
    joints_synthesised: "joints synthesised",
    /// Names that are not canonical joints (ignored).
    unknown_names: "unknown joint names",
}

impl FilterStats {
    /// Samples rejected, for any reason.
    pub fn rejected(&self) -> u64 {
        self.rejected_non_finite_stamp
            + self.rejected_repeated_stamp
            + self.rejected_backward_stamp
            + self.rejected_unusable
            + self.rejected_essential_never_seen
            + self.rejected_teleport
    }

    /// Resets, for any cause.
    pub fn resets(&self) -> u64 {
        self.reset_first + self.reset_loop + self.reset_gap + self.reset_teleport
    }

    /// One line naming every non-zero counter: `received 120, accepted 117, rejected
    /// (repeated stamp) 2, joints NaN 3`.
    pub fn describe(&self) -> String {
        let parts: Vec<String> = self
            .labelled()
            .into_iter()
            .enumerate()
            .filter(|(i, (_, v))| *i < 2 || *v > 0)
            .map(|(_, (l, v))| format!("{l} {v}"))
            .collect();
        parts.join(", ")
    }

    /// Whether anything other than receiving and accepting happened.
    fn has_events(&self) -> bool {
        self.fields().iter().skip(2).any(|(_, v)| *v > 0)
    }
}

/// Why a joint of a sample is not used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Invalid {
    Missing,
    NonFinite,
    Absurd,
    LowConfidence,
    TooFast,
}

/// Each joint's checked position, or why it is invalid.
type JointChecks = ([Option<V3>; JOINT_COUNT], [Option<Invalid>; JOINT_COUNT]);

/// A teleport waiting for confirmation.
#[derive(Clone, Debug)]
struct Candidate {
    joints: [Option<V3>; JOINT_COUNT],
    count: u32,
}

/// Turns raw samples into poses, holding, synthesising, rejecting or resetting as the module
/// docs say. Deterministic: the same samples give the same outcomes.
#[derive(Clone, Debug)]
pub struct SampleFilter {
    params: FilterParams,
    stats: FilterStats,
    /// Stamp of the last sample that passed the stamp checks.
    last_stamp: Option<f64>,
    /// Last pose put out (accepted or reset).
    last: Option<Pose>,
    /// Per joint: last measured good position and its time (cleared by resets).
    good: [Option<(V3, f64)>; JOINT_COUNT],
    /// Per joint: last measured offset from its parent (from the left hip for the pelvis).
    offset: [Option<V3>; JOINT_COUNT],
    pending_reset: Option<ResetCause>,
    candidate: Option<Candidate>,
    last_reset_cause: Option<ResetCause>,
    logged_at: Option<f64>,
    logged_stats: FilterStats,
}

impl SampleFilter {
    /// A filter with these thresholds, or the first one out of range.
    pub fn new(params: FilterParams) -> Result<SampleFilter, FilterParamError> {
        params.validate()?;
        Ok(SampleFilter {
            params,
            stats: FilterStats::default(),
            last_stamp: None,
            last: None,
            good: [None; JOINT_COUNT],
            offset: [None; JOINT_COUNT],
            pending_reset: None,
            candidate: None,
            last_reset_cause: None,
            logged_at: None,
            logged_stats: FilterStats::default(),
        })
    }

    /// The thresholds.
    pub fn params(&self) -> &FilterParams {
        &self.params
    }

    /// Replace the thresholds (live parameter update); the history is kept.
    pub fn set_params(&mut self, params: FilterParams) -> Result<(), FilterParamError> {
        params.validate()?;
        self.params = params;
        Ok(())
    }

    /// The counters so far.
    pub fn stats(&self) -> &FilterStats {
        &self.stats
    }

    /// The last pose put out, if any.
    pub fn last_pose(&self) -> Option<&Pose> {
        self.last.as_ref()
    }

    /// Why the last [`FilterOutcome::Reset`] happened.
    pub fn last_reset_cause(&self) -> Option<ResetCause> {
        self.last_reset_cause
    }

    /// Forget everything but the thresholds and the counters (e.g. on `~/reset` of a new
    /// input): the next sample must again carry every essential joint.
    pub fn clear(&mut self) {
        self.last_stamp = None;
        self.last = None;
        self.good = [None; JOINT_COUNT];
        self.offset = [None; JOINT_COUNT];
        self.pending_reset = None;
        self.candidate = None;
    }

    /// A rate-limited report for the log: `Some(line)` when something other than accepting
    /// happened since the last report and at least [`FilterParams::log_interval_s`] has passed
    /// on the caller's clock `now_s`; `None` otherwise.
    pub fn log_line(&mut self, now_s: f64) -> Option<String> {
        if let Some(at) = self.logged_at {
            if now_s - at < self.params.log_interval_s {
                return None;
            }
        }
        let delta = self.stats.since(&self.logged_stats);
        if !delta.has_events() {
            return None;
        }
        self.logged_at = Some(now_s);
        self.logged_stats = self.stats;
        Some(format!(
            "skeleton input: {} (totals: {})",
            delta.describe(),
            self.stats.describe()
        ))
    }

    fn reject(&mut self, r: RejectReason) -> FilterOutcome {
        let s = &mut self.stats;
        match r {
            RejectReason::NonFiniteStamp => s.rejected_non_finite_stamp += 1,
            RejectReason::RepeatedStamp => s.rejected_repeated_stamp += 1,
            RejectReason::BackwardStamp => s.rejected_backward_stamp += 1,
            RejectReason::Unusable => s.rejected_unusable += 1,
            RejectReason::EssentialNeverSeen => s.rejected_essential_never_seen += 1,
            RejectReason::Teleport => s.rejected_teleport += 1,
        }
        FilterOutcome::Rejected(r)
    }

    fn count_invalid(&mut self, why: Invalid) {
        let s = &mut self.stats;
        match why {
            Invalid::Missing => s.joints_missing += 1,
            Invalid::NonFinite => s.joints_non_finite += 1,
            Invalid::Absurd => s.joints_absurd += 1,
            Invalid::LowConfidence => s.joints_low_confidence += 1,
            Invalid::TooFast => s.joints_too_fast += 1,
        }
    }

    /// The stamp checks: a repeated, slightly backward or non-finite stamp is refused; a loop
    /// (far backward) or a long gap forgets the history and resets at the next usable sample.
    fn check_stamp(&mut self, t: f64) -> Result<(), RejectReason> {
        if !t.is_finite() {
            return Err(RejectReason::NonFiniteStamp);
        }
        if let Some(last) = self.last_stamp {
            if t == last {
                return Err(RejectReason::RepeatedStamp);
            }
            if t < last {
                if last - t <= self.params.loop_backward_s {
                    return Err(RejectReason::BackwardStamp);
                }
                // A loop: the old timeline and places are meaningless now.
                self.good = [None; JOINT_COUNT];
                self.candidate = None;
                if self.last.is_some() {
                    self.pending_reset = Some(ResetCause::Loop);
                }
            } else if t - last > self.params.max_gap_s && self.last.is_some() {
                self.good = [None; JOINT_COUNT];
                self.candidate = None;
                self.pending_reset.get_or_insert(ResetCause::Gap);
            }
        }
        self.last_stamp = Some(t);
        Ok(())
    }

    /// Per-joint checks that need no history: each joint's position, or why it is invalid.
    fn joint_checks(&self, sample: &RawSample) -> JointChecks {
        let mut valid: [Option<V3>; JOINT_COUNT] = [None; JOINT_COUNT];
        let mut why: [Option<Invalid>; JOINT_COUNT] = [None; JOINT_COUNT];
        for j in 0..JOINT_COUNT {
            let r = match sample.joints[j] {
                None => Err(Invalid::Missing),
                Some(p) if !p.iter().all(|x| x.is_finite()) => Err(Invalid::NonFinite),
                Some(p) if p.iter().any(|x| x.abs() > self.params.max_coordinate_m) => {
                    Err(Invalid::Absurd)
                }
                Some(p) => match sample.confidences[j] {
                    // A NaN confidence is no confidence.
                    Some(c) if c.is_nan() || c < self.params.min_confidence => {
                        Err(Invalid::LowConfidence)
                    }
                    _ => Ok(V3::new(p[0] as f64, p[1] as f64, p[2] as f64)),
                },
            };
            match r {
                Ok(v) => valid[j] = Some(v),
                Err(w) => why[j] = Some(w),
            }
        }
        (valid, why)
    }

    /// A teleport of the body as a whole (the median joint jumped far and fast): rejected until
    /// confirmed by enough samples at the new place, then a reset there. None: no teleport.
    fn teleport(
        &mut self,
        t: f64,
        last_time: f64,
        last_pos: &[V3; JOINT_COUNT],
        valid: &[Option<V3>; JOINT_COUNT],
        why: &[Option<Invalid>; JOINT_COUNT],
    ) -> Option<FilterOutcome> {
        let dt = (t - last_time).max(1e-9);
        let jump = median_distance(valid, &last_pos.map(Some));
        let teleport = jump > self.params.teleport_distance_m as f64
            && jump / dt > self.params.teleport_speed_mps as f64;
        if teleport {
            let same_place = self.candidate.as_ref().is_some_and(|c| {
                median_distance(valid, &c.joints) < 0.5 * self.params.teleport_distance_m as f64
            });
            let count = if same_place {
                self.candidate.as_ref().map_or(0, |c| c.count) + 1
            } else {
                1
            };
            if count >= self.params.teleport_confirm_samples {
                self.candidate = None;
                self.good = [None; JOINT_COUNT];
                return Some(self.emit_reset(t, valid, why, ResetCause::Teleport));
            }
            self.candidate = Some(Candidate {
                joints: *valid,
                count,
            });
            return Some(self.reject(RejectReason::Teleport));
        }
        None
    }

    /// Validate one sample (see the module docs).
    pub fn push(&mut self, sample: &RawSample) -> FilterOutcome {
        self.stats.received += 1;
        self.stats.unknown_names += sample.unknown_names as u64;
        let t = sample.time;
        if let Err(reason) = self.check_stamp(t) {
            return self.reject(reason);
        }
        let (mut valid, mut why) = self.joint_checks(sample);
        let essential_ok = Joint::ESSENTIAL
            .iter()
            .filter(|j| valid[j.index()].is_some())
            .count();

        let Some(last) = self.last.clone() else {
            if essential_ok < Joint::ESSENTIAL.len() {
                return self.reject(RejectReason::EssentialNeverSeen);
            }
            return self.emit_reset(t, &valid, &why, ResetCause::First);
        };
        if essential_ok == 0 {
            return self.reject(RejectReason::Unusable);
        }
        if let Some(cause) = self.pending_reset {
            return self.emit_reset(t, &valid, &why, cause);
        }

        // Teleport: the body as a whole (median over its valid joints) jumped.
        let last_pos = pose_v3(&last);
        if let Some(outcome) = self.teleport(t, last.time, &last_pos, &valid, &why) {
            return outcome;
        }
        self.candidate = None;

        // A single joint too fast since its last good value: held.
        for j in 0..JOINT_COUNT {
            if let (Some(v), Some((g, tg))) = (valid[j], self.good[j]) {
                let speed = (v - g).norm() / (t - tg).max(1e-9);
                if speed > self.params.max_joint_speed_mps as f64 {
                    valid[j] = None;
                    why[j] = Some(Invalid::TooFast);
                }
            }
        }

        let mut out: [Option<V3>; JOINT_COUNT] = valid;
        for (o, good) in out.iter_mut().zip(self.good.iter()) {
            if let (None, Some((g, tg))) = (*o, good) {
                if t - tg <= self.params.max_hold_s {
                    *o = Some(*g);
                }
            }
        }
        let pose = self.finish(t, &valid, out, &why, Some(&last_pos));
        self.stats.accepted += 1;
        FilterOutcome::Accepted(pose)
    }

    fn emit_reset(
        &mut self,
        t: f64,
        valid: &[Option<V3>; JOINT_COUNT],
        why: &[Option<Invalid>; JOINT_COUNT],
        cause: ResetCause,
    ) -> FilterOutcome {
        self.pending_reset = None;
        self.last_reset_cause = Some(cause);
        let fallback = self.last.as_ref().map(pose_v3);
        let pose = self.finish(t, valid, *valid, why, fallback.as_ref());
        let s = &mut self.stats;
        match cause {
            ResetCause::First => s.reset_first += 1,
            ResetCause::Loop => s.reset_loop += 1,
            ResetCause::Gap => s.reset_gap += 1,
            ResetCause::Teleport => s.reset_teleport += 1,
        }
        FilterOutcome::Reset(pose)
    }

    /// Count the invalid joints, synthesise what is still missing, record history, and make
    /// the pose.
    fn finish(
        &mut self,
        t: f64,
        valid: &[Option<V3>; JOINT_COUNT],
        mut out: [Option<V3>; JOINT_COUNT],
        why: &[Option<Invalid>; JOINT_COUNT],
        fallback: Option<&[V3; JOINT_COUNT]>,
    ) -> Pose {
        for w in why.iter().flatten() {
            self.count_invalid(*w);
        }
        let before = out.iter().filter(|p| p.is_none()).count() as u64;
        synthesise(&mut out, &self.offset, fallback);
        self.stats.joints_synthesised += before;

        for (g, v) in self.good.iter_mut().zip(valid.iter()) {
            if let Some(v) = v {
                *g = Some((*v, t));
            }
        }
        // Offsets between measured neighbours, for joints that go missing later.
        for (p, c) in BONES {
            if let (Some(vp), Some(vc)) = (valid[p.index()], valid[c.index()]) {
                self.offset[c.index()] = Some(vc - vp);
            }
        }
        if let (Some(pel), Some(lh)) = (valid[Joint::Pelvis.index()], valid[Joint::LeftHip.index()])
        {
            self.offset[Joint::Pelvis.index()] = Some(pel - lh);
        }

        let mut positions = [[0.0f32; 3]; JOINT_COUNT];
        for (p, o) in positions.iter_mut().zip(out.iter()) {
            // `synthesise` fills every joint; zero is unreachable but keeps this total.
            let v = o.unwrap_or_else(V3::zeros);
            *p = [v.x as f32, v.y as f32, v.z as f32];
        }
        let pose = Pose { time: t, positions };
        self.last = Some(pose.clone());
        pose
    }
}

fn pose_v3(p: &Pose) -> [V3; JOINT_COUNT] {
    let mut out = [V3::zeros(); JOINT_COUNT];
    for (o, q) in out.iter_mut().zip(p.positions.iter()) {
        *o = V3::new(q[0] as f64, q[1] as f64, q[2] as f64);
    }
    out
}

/// Median distance between the joints present in both (0 if none).
fn median_distance(a: &[Option<V3>; JOINT_COUNT], b: &[Option<V3>; JOINT_COUNT]) -> f64 {
    let mut d: Vec<f64> = a
        .iter()
        .zip(b.iter())
        .filter_map(|(x, y)| match (x, y) {
            (Some(x), Some(y)) => Some((x - y).norm()),
            _ => None,
        })
        .collect();
    if d.is_empty() {
        return 0.0;
    }
    d.sort_by(|x, y| x.total_cmp(y));
    let n = d.len();
    if n % 2 == 1 {
        d[n / 2]
    } else {
        0.5 * (d[n / 2 - 1] + d[n / 2])
    }
}

/// Fill every `None` joint (see the module docs for the rules), parents before children.
fn synthesise(
    out: &mut [Option<V3>; JOINT_COUNT],
    offset: &[Option<V3>; JOINT_COUNT],
    fallback: Option<&[V3; JOINT_COUNT]>,
) {
    let up = V3::z();
    let g = |out: &[Option<V3>; JOINT_COUNT], j: Joint| out[j.index()];
    // Height from the legs as they are known now.
    let leg = |hip: Joint, knee: Joint, ankle: Joint, out: &[Option<V3>; JOINT_COUNT]| match (
        g(out, hip),
        g(out, knee),
        g(out, ankle),
    ) {
        (Some(h), Some(k), Some(a)) => Some((h - k).norm() + (k - a).norm()),
        _ => None,
    };
    let legs: Vec<f64> = [
        leg(Joint::LeftHip, Joint::LeftKnee, Joint::LeftAnkle, out),
        leg(Joint::RightHip, Joint::RightKnee, Joint::RightAnkle, out),
    ]
    .into_iter()
    .flatten()
    .filter(|l| *l > 0.1)
    .collect();
    let h = if legs.is_empty() {
        1.65
    } else {
        legs.iter().sum::<f64>() / legs.len() as f64 / 0.491
    };
    let lateral = |out: &[Option<V3>; JOINT_COUNT]| -> V3 {
        let pair = [
            (g(out, Joint::LeftHip), g(out, Joint::RightHip)),
            (g(out, Joint::LeftShoulder), g(out, Joint::RightShoulder)),
        ];
        for (l, r) in pair {
            if let (Some(l), Some(r)) = (l, r) {
                let d = l - r;
                let d = d - up * d.dot(&up);
                if d.norm() > 1e-6 {
                    return d.normalize();
                }
            }
        }
        V3::y()
    };

    // Parents before children: the pelvis, then BONES order.
    let order = std::iter::once(Joint::Pelvis).chain(BONES.iter().map(|(_, c)| *c));
    for j in order {
        if out[j.index()].is_some() {
            continue;
        }
        // A joint seen before follows its reference at the last measured offset.
        let reference = if j == Joint::Pelvis {
            Some(Joint::LeftHip)
        } else {
            j.parent()
        };
        let mut v = match (reference.and_then(|r| out[r.index()]), offset[j.index()]) {
            (Some(r), Some(o)) => Some(r + o),
            _ => None,
        };
        if v.is_none() {
            v = anatomical(j, out, h, up, lateral(out));
        }
        if v.is_none() {
            v = fallback.map(|f| f[j.index()]);
        }
        out[j.index()] = v;
    }
}

/// The anatomical rule for a joint never seen (module docs table), if its neighbours are known.
fn anatomical(
    j: Joint,
    out: &[Option<V3>; JOINT_COUNT],
    h: f64,
    up: V3,
    lateral: V3,
) -> Option<V3> {
    use Joint::*;
    let g = |j: Joint| out[j.index()];
    let forward = lateral.cross(&up);
    let mid = |a: Joint, b: Joint| Some((g(a)? + g(b)?) * 0.5);
    let side = |l: Joint| {
        if matches!(l, LeftHip | LeftShoulder) {
            1.0
        } else {
            -1.0
        }
    };
    match j {
        Pelvis => mid(LeftHip, RightHip),
        LeftHip | RightHip => {
            let other = if j == LeftHip { RightHip } else { LeftHip };
            match (g(Pelvis), g(other)) {
                (Some(p), Some(o)) => Some(2.0 * p - o),
                (Some(p), None) => Some(p + lateral * (side(j) * 0.053 * h)),
                _ => None,
            }
        }
        LeftKnee | RightKnee => {
            let (hip, ankle) = if j == LeftKnee {
                (LeftHip, LeftAnkle)
            } else {
                (RightHip, RightAnkle)
            };
            Some((g(hip)? + g(ankle)?) * 0.5 + forward * (0.04 * h))
        }
        LeftAnkle | RightAnkle => {
            let knee = if j == LeftAnkle { LeftKnee } else { RightKnee };
            Some(g(knee)? - up * (0.246 * h))
        }
        LeftFoot | RightFoot => {
            let ankle = if j == LeftFoot { LeftAnkle } else { RightAnkle };
            Some(g(ankle)? + forward * (0.075 * h) - up * (0.027 * h))
        }
        Spine | Chest => {
            let (t, above) = if j == Spine {
                (0.35, 0.10)
            } else {
                (0.66, 0.19)
            };
            let p = g(Pelvis)?;
            let neck = g(Neck).or_else(|| mid(LeftShoulder, RightShoulder));
            Some(match neck {
                Some(n) => p + (n - p) * t,
                None => p + up * (above * h),
            })
        }
        Neck => mid(LeftShoulder, RightShoulder).or_else(|| Some(g(Pelvis)? + up * (0.288 * h))),
        Head => Some(g(Neck)? + up * (0.118 * h)),
        LeftShoulder | RightShoulder => Some(g(Neck)? + lateral * (side(j) * 0.12 * h)),
        LeftElbow => Some(g(LeftShoulder)? - up * (0.188 * h)),
        RightElbow => Some(g(RightShoulder)? - up * (0.188 * h)),
        LeftWrist => Some(g(LeftElbow)? - up * (0.145 * h)),
        RightWrist => Some(g(RightElbow)? - up * (0.145 * h)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::demo::{HulaDancer, HulaDancerParams};

    fn dancer() -> HulaDancer {
        HulaDancer::new(HulaDancerParams::default()).unwrap()
    }

    fn filter() -> SampleFilter {
        SampleFilter::new(FilterParams::default()).unwrap()
    }

    /// A filter that has accepted the dancer at 0..n samples of 60 Hz; returns the next time.
    fn warmed(d: &HulaDancer, n: usize) -> (SampleFilter, f64) {
        let mut f = filter();
        for i in 0..n {
            let t = 5.0 + i as f64 / 60.0;
            let out = f.push(&RawSample::from_pose(&d.pose_at(t)));
            assert!(matches!(
                out,
                FilterOutcome::Accepted(_) | FilterOutcome::Reset(_)
            ));
        }
        (f, 5.0 + n as f64 / 60.0)
    }

    fn accepted(o: FilterOutcome) -> Pose {
        match o {
            FilterOutcome::Accepted(p) => p,
            other => panic!("expected Accepted, got {other:?}"),
        }
    }

    fn reset(o: FilterOutcome) -> Pose {
        match o {
            FilterOutcome::Reset(p) => p,
            other => panic!("expected Reset, got {other:?}"),
        }
    }

    fn moved(pose: &Pose, by: [f32; 3]) -> Pose {
        let mut p = pose.clone();
        for q in p.positions.iter_mut() {
            for k in 0..3 {
                q[k] += by[k];
            }
        }
        p
    }

    #[test]
    fn named_arrays_of_different_lengths_are_errors() {
        let names = vec!["pelvis".to_string(), "head".to_string()];
        let err = RawSample::from_named(0.0, &names, &[[0.0; 3]], &[]).unwrap_err();
        assert_eq!(
            err,
            SampleError::LengthMismatch {
                names: 2,
                positions: 1
            }
        );
        assert!(err.to_string().contains("2 joint names but 1 positions"));
        let err = RawSample::from_named(0.0, &names, &[[0.0; 3]; 2], &[1.0]).unwrap_err();
        assert_eq!(
            err,
            SampleError::ConfidenceMismatch {
                names: 2,
                confidences: 1
            }
        );
        let dup = vec!["head".to_string(), "head".to_string()];
        let err = RawSample::from_named(0.0, &dup, &[[0.0; 3]; 2], &[]).unwrap_err();
        assert_eq!(
            err,
            SampleError::DuplicateJoint {
                name: "head".into()
            }
        );
    }

    #[test]
    fn named_arrays_map_known_names_and_count_unknown_ones() {
        let names = ["tail", "left_knee", "pelvis"];
        let s = RawSample::from_named(
            1.5,
            &names,
            &[[9.0; 3], [1.0, 2.0, 3.0], [0.0; 3]],
            &[0.1, 0.9, 0.8],
        )
        .unwrap();
        assert_eq!(s.unknown_names, 1);
        assert_eq!(s.joints[Joint::LeftKnee.index()], Some([1.0, 2.0, 3.0]));
        assert_eq!(s.confidences[Joint::LeftKnee.index()], Some(0.9));
        assert_eq!(s.joints[Joint::Head.index()], None);
        let mut f = filter();
        f.push(&s);
        assert_eq!(f.stats().unknown_names, 1);
    }

    #[test]
    fn nothing_is_accepted_before_every_essential_joint_is_seen() {
        let d = dancer();
        let mut f = filter();
        let mut s = RawSample::from_pose(&d.pose_at(1.0));
        s.joints[Joint::LeftKnee.index()] = None;
        assert_eq!(
            f.push(&s),
            FilterOutcome::Rejected(RejectReason::EssentialNeverSeen)
        );
        let mut s = RawSample::from_pose(&d.pose_at(1.1));
        s.confidences[Joint::RightAnkle.index()] = Some(0.1);
        assert_eq!(
            f.push(&s),
            FilterOutcome::Rejected(RejectReason::EssentialNeverSeen)
        );
        let p = reset(f.push(&RawSample::from_pose(&d.pose_at(1.2))));
        assert_eq!(p, d.pose_at(1.2));
        assert_eq!(f.last_reset_cause(), Some(ResetCause::First));
        assert_eq!(f.stats().rejected_essential_never_seen, 2);
    }

    #[test]
    fn non_essential_joints_never_seen_are_synthesised_from_neighbours() {
        let d = dancer();
        let truth = d.pose_at(2.0);
        let mut s = RawSample::new(2.0);
        for j in Joint::ESSENTIAL {
            s.joints[j.index()] = Some(truth.get(j));
        }
        let p = reset(filter().push(&s));
        assert!(p.positions.iter().all(|q| q.iter().all(|x| x.is_finite())));
        // Roughly where a body has them: within 15 cm of the dancer's (arms excepted: they hang).
        for j in [
            Joint::Spine,
            Joint::Chest,
            Joint::Neck,
            Joint::Head,
            Joint::LeftFoot,
        ] {
            let e: f32 = (0..3)
                .map(|k| (p.get(j)[k] - truth.get(j)[k]).powi(2))
                .sum::<f32>()
                .sqrt();
            assert!(e < 0.15, "{j:?} synthesised {e} m off");
        }
        assert!(p.get(Joint::LeftShoulder)[1] > p.get(Joint::RightShoulder)[1]);
        assert!(p.get(Joint::LeftWrist)[2] < p.get(Joint::LeftShoulder)[2] - 0.4);
        assert!(
            p.get(Joint::LeftFoot)[0] > p.get(Joint::LeftAnkle)[0],
            "the foot points forward"
        );
    }

    #[test]
    fn a_nan_joint_is_held_at_its_last_good_value() {
        let d = dancer();
        let (mut f, t) = warmed(&d, 10);
        let before = f.last_pose().unwrap().get(Joint::LeftWrist);
        let mut s = RawSample::from_pose(&d.pose_at(t));
        s.joints[Joint::LeftWrist.index()] = Some([f32::NAN, 0.0, 1.0]);
        let p = accepted(f.push(&s));
        assert_eq!(p.get(Joint::LeftWrist), before);
        assert_eq!(p.get(Joint::Head), d.pose_at(t).get(Joint::Head));
        assert_eq!(f.stats().joints_non_finite, 1);
        assert_eq!(f.stats().joints_synthesised, 0);
    }

    #[test]
    fn low_confidence_and_absurd_joints_are_held() {
        let d = dancer();
        let (mut f, t) = warmed(&d, 10);
        let last = f.last_pose().unwrap().clone();
        let mut s = RawSample::from_pose(&d.pose_at(t));
        s.confidences[Joint::RightKnee.index()] = Some(0.05);
        s.confidences[Joint::Head.index()] = Some(f32::NAN);
        s.joints[Joint::Chest.index()] = Some([1e5, 0.0, 1.0]);
        s.joints[Joint::Spine.index()] = None;
        let p = accepted(f.push(&s));
        for j in [Joint::RightKnee, Joint::Head, Joint::Chest, Joint::Spine] {
            assert_eq!(p.get(j), last.get(j), "{j:?}");
        }
        let st = f.stats();
        assert_eq!(
            (
                st.joints_low_confidence,
                st.joints_absurd,
                st.joints_missing
            ),
            (2, 1, 1)
        );
    }

    #[test]
    fn a_joint_missing_longer_than_the_hold_follows_its_parent() {
        let d = dancer();
        let (mut f, mut t) = warmed(&d, 10);
        let offset0 = {
            let p = f.last_pose().unwrap();
            [0, 1, 2].map(|k| p.get(Joint::LeftWrist)[k] - p.get(Joint::LeftElbow)[k])
        };
        // One second without the left wrist while the whole body walks 0.5 m to +x.
        let mut p = None;
        for i in 0..60 {
            let mut s = RawSample::from_pose(&moved(&d.pose_at(t), [i as f32 / 120.0, 0.0, 0.0]));
            s.joints[Joint::LeftWrist.index()] = None;
            p = Some(accepted(f.push(&s)));
            t += 1.0 / 60.0;
        }
        let p = p.unwrap();
        let off = [0, 1, 2].map(|k| p.get(Joint::LeftWrist)[k] - p.get(Joint::LeftElbow)[k]);
        for k in 0..3 {
            assert!(
                (off[k] - offset0[k]).abs() < 1e-4,
                "wrist offset {off:?} vs {offset0:?}"
            );
        }
        assert!(f.stats().joints_synthesised > 0 && f.stats().joints_missing == 60);
    }

    #[test]
    fn repeated_and_backward_stamps_are_rejected() {
        let d = dancer();
        let (mut f, t) = warmed(&d, 5);
        let last = t - 1.0 / 60.0;
        let s = RawSample::from_pose(&d.pose_at(last));
        assert_eq!(
            f.push(&s),
            FilterOutcome::Rejected(RejectReason::RepeatedStamp)
        );
        let s = RawSample::from_pose(&d.pose_at(last - 0.1));
        assert_eq!(
            f.push(&s),
            FilterOutcome::Rejected(RejectReason::BackwardStamp)
        );
        let s = RawSample::from_pose(&d.pose_at(f64::NAN));
        let mut s2 = s.clone();
        s2.time = f64::NAN;
        assert_eq!(
            f.push(&s2),
            FilterOutcome::Rejected(RejectReason::NonFiniteStamp)
        );
        // The next sample in order is fine.
        accepted(f.push(&RawSample::from_pose(&d.pose_at(t))));
        assert_eq!(f.stats().rejected(), 3);
    }

    #[test]
    fn time_jumping_back_a_loop_resets_onto_the_new_pose() {
        let d = dancer();
        let (mut f, t) = warmed(&d, 60);
        let again = d.pose_at(5.0);
        assert!(t - 5.0 > 0.4);
        let p = reset(f.push(&RawSample::from_pose(&again)));
        assert_eq!(p, again);
        assert_eq!(f.last_reset_cause(), Some(ResetCause::Loop));
        // And it carries on from the new timeline.
        accepted(f.push(&RawSample::from_pose(&d.pose_at(5.0 + 1.0 / 60.0))));
        assert_eq!(f.stats().reset_loop, 1);
    }

    #[test]
    fn a_long_gap_resets() {
        let d = dancer();
        let (mut f, t) = warmed(&d, 5);
        reset(f.push(&RawSample::from_pose(&d.pose_at(t + 10.0))));
        assert_eq!(f.last_reset_cause(), Some(ResetCause::Gap));
    }

    #[test]
    fn a_one_frame_teleport_is_rejected_and_the_body_held() {
        let d = dancer();
        let (mut f, t) = warmed(&d, 10);
        let held = f.last_pose().unwrap().clone();
        let jump = moved(&d.pose_at(t), [3.0, 0.0, 0.0]);
        assert_eq!(
            f.push(&RawSample::from_pose(&jump)),
            FilterOutcome::Rejected(RejectReason::Teleport)
        );
        assert_eq!(f.last_pose(), Some(&held));
        // Back to normal: accepted as usual.
        let t2 = t + 1.0 / 60.0;
        assert_eq!(
            accepted(f.push(&RawSample::from_pose(&d.pose_at(t2)))),
            d.pose_at(t2)
        );
        assert_eq!(
            (f.stats().rejected_teleport, f.stats().reset_teleport),
            (1, 0)
        );
    }

    #[test]
    fn a_teleport_that_stays_resets_onto_the_new_place() {
        let d = dancer();
        let (mut f, t) = warmed(&d, 10);
        let a = moved(&d.pose_at(t), [0.0, 2.0, 0.0]);
        let b = moved(&d.pose_at(t + 1.0 / 60.0), [0.0, 2.0, 0.0]);
        assert_eq!(
            f.push(&RawSample::from_pose(&a)),
            FilterOutcome::Rejected(RejectReason::Teleport)
        );
        assert_eq!(reset(f.push(&RawSample::from_pose(&b))), b);
        assert_eq!(f.last_reset_cause(), Some(ResetCause::Teleport));
        // Nothing from before the jump is held: a missing wrist now comes from the new arm.
        let mut c = RawSample::from_pose(&moved(&d.pose_at(t + 2.0 / 60.0), [0.0, 2.0, 0.0]));
        c.joints[Joint::RightWrist.index()] = None;
        let p = accepted(f.push(&c));
        assert!(
            p.get(Joint::RightWrist)[1] > 1.0,
            "wrist left behind at the old place"
        );
    }

    #[test]
    fn a_single_joint_jumping_is_held_as_too_fast() {
        let d = dancer();
        let (mut f, t) = warmed(&d, 10);
        let last = f.last_pose().unwrap().get(Joint::RightWrist);
        let mut s = RawSample::from_pose(&d.pose_at(t));
        s.joints[Joint::RightWrist.index()] = Some([last[0] + 2.0, last[1], last[2]]);
        let p = accepted(f.push(&s));
        assert_eq!(p.get(Joint::RightWrist), last);
        assert_eq!(f.stats().joints_too_fast, 1);
    }

    #[test]
    fn a_sample_with_no_usable_essential_joint_is_rejected() {
        let d = dancer();
        let (mut f, t) = warmed(&d, 3);
        let mut s = RawSample::from_pose(&d.pose_at(t));
        for j in Joint::ESSENTIAL {
            s.joints[j.index()] = Some([f32::NAN; 3]);
        }
        assert_eq!(f.push(&s), FilterOutcome::Rejected(RejectReason::Unusable));
        assert_eq!(
            f.push(&RawSample::new(t + 0.1)),
            FilterOutcome::Rejected(RejectReason::Unusable)
        );
    }

    #[test]
    fn the_demo_dance_passes_untouched() {
        let d = dancer();
        let mut f = filter();
        for i in 0..3600 {
            let pose = d.pose_at(i as f64 / 60.0);
            match f.push(&RawSample::from_pose(&pose)) {
                FilterOutcome::Accepted(p) | FilterOutcome::Reset(p) => assert_eq!(p, pose),
                other => panic!("sample {i}: {other:?}"),
            }
        }
        let st = f.stats();
        assert_eq!((st.accepted, st.resets(), st.rejected()), (3599, 1, 0));
        assert_eq!(
            st.describe(),
            "received 3600, accepted 3599, reset (first pose) 1"
        );
    }

    #[test]
    fn log_lines_are_rate_limited_and_only_report_news() {
        let d = dancer();
        let (mut f, t) = warmed(&d, 3);
        assert!(f.log_line(0.0).unwrap().contains("reset (first pose) 1"));
        assert_eq!(f.log_line(1.0), None, "nothing new");
        let mut s = RawSample::from_pose(&d.pose_at(t));
        s.joints[Joint::Head.index()] = Some([f32::NAN; 3]);
        f.push(&s);
        assert_eq!(f.log_line(2.0), None, "too soon");
        let line = f.log_line(6.0).unwrap();
        assert!(line.contains("joints NaN 1"), "{line}");
        assert_eq!(f.log_line(20.0), None);
    }

    #[test]
    fn thresholds_out_of_range_are_named() {
        let err = SampleFilter::new(FilterParams {
            min_confidence: 1.5,
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(err.name, "min_confidence");
        assert!(err.to_string().contains("min_confidence"));
        let mut f = filter();
        assert!(f
            .set_params(FilterParams {
                max_gap_s: f64::NAN,
                ..Default::default()
            })
            .is_err());
        assert_eq!(f.params(), &FilterParams::default());
    }

    #[test]
    fn stats_fields_name_every_counter() {
        let f = filter();
        let names: Vec<_> = f.stats().fields().into_iter().map(|(n, _)| n).collect();
        assert!(names.contains(&"rejected_backward_stamp") && names.contains(&"joints_non_finite"));
        assert_eq!(names.len(), 19);
    }
}
