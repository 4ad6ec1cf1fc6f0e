//! The built-in procedural hula dancer: the default skeleton source, so the node shows a skirt
//! in motion with no mocap at all.
//!
//! An adult (1.65 m by default) in the bent-knee hula stance (ʻai haʻa) dances a repeating
//! choreography of the basic steps at a dance tempo (80 bpm by default):
//!
//! | segment | beats | what moves |
//! |---|---|---|
//! | kāholo, right first | 16 | side steps right ×2 and left ×2, weight shifting, hips swaying |
//! | ʻami | 16 | the pelvis circles (6 cm radius) while the chest stays nearly still |
//! | kāholo, left first | 16 | the same, mirrored |
//! | ʻuwehe | 16 | alternating heel lifts push each knee forward and pop the hip; arms open |
//!
//! The pose is a world frame in REP-103 terms: metres, z up, the dancer facing +x (left is +y),
//! soles on z = 0 (the joints are joint centres: the ball of the foot 0.012H above the floor,
//! the ankle 0.039H).
//!
//! # Why it is built this way
//! The cloth needs a body that is smooth (velocity continuous: a kink in a limb's path is a
//! force spike on the cloth), whose bones never change length (the capsules are rigid) and whose
//! feet never go through the floor. So the dancer is not keyframed joint positions but a small
//! *state* (pelvis position and angles, chest shift, wrist targets, heel angles; see `Body`)
//! from which every joint is solved: legs and arms by two-bone inverse kinematics, the spine by
//! tilting rigid segments. Every solved bone has exactly its length by construction.
//!
//! Each step is a pattern: a C¹ function of the beat. Consecutive steps are cross-faded with C²
//! weights (smootherstep, one beat either side of the boundary), so the state, and with it every
//! joint, is C¹ across transitions and across the loop. The feet are the exception: a foot on the
//! floor must not slide, so foot travel is never cross-faded; each step's foot displacement is
//! confined to its own segment and added. A short intro blends from the standing
//! [`HulaDancer::rest_pose`] into the dance, so the cloth can be dressed on the rest pose at t = 0.

use nalgebra::{Rotation3, Vector3};
use thiserror::Error;

use super::{Joint, Pose, JOINT_COUNT};

type V3 = Vector3<f64>;

/// Body proportions as fractions of standing height H, from the anthropometric segment model of
/// Drillis & Contini (1966) as drawn in Winter, *Biomechanics and Motor Control of Human
/// Movement* (4th ed., 2009), Fig. 4.1. Heights above the floor: ankle 0.039H, knee 0.285H,
/// hip 0.530H, wrist 0.485H, elbow 0.630H, chest (nipple line) 0.720H, shoulder 0.818H, eyes
/// 0.936H. Widths: shoulders (biacromial) 0.259H, hips 0.191H, foot length 0.152H.
///
/// Where a joint *centre* differs from a surface landmark, the ratio is adjusted and says so.
#[derive(Clone, Debug, PartialEq)]
pub struct Proportions {
    /// Standing height H (m).
    pub height: f64,
    /// Pelvis (mid-point of the hip joints) height when standing: 0.530H.
    pub pelvis_z: f64,
    /// Lumbar spine joint height: 0.630H (Winter's elbow/waist line).
    pub spine_z: f64,
    /// Chest joint height: 0.720H (nipple line).
    pub chest_z: f64,
    /// Neck base (C7) height: 0.818H, the shoulder line.
    pub neck_z: f64,
    /// Head centre height: 0.936H (eye level, the middle of the skull).
    pub head_z: f64,
    /// Half the distance between the hip joint centres: 0.053H. The joint centres lie well
    /// inside Winter's 0.191H trochanteric breadth (about 0.55 of it).
    pub hip_half_width: f64,
    /// Half the distance between the shoulder joint centres: 0.120H, about 0.93 of Winter's
    /// 0.259H biacromial breadth (the joint centres lie inside the acromia).
    pub shoulder_half_width: f64,
    /// Thigh (hip to knee): 0.245H.
    pub thigh: f64,
    /// Shank (knee to ankle): 0.246H.
    pub shank: f64,
    /// Ankle joint height: 0.039H.
    pub ankle_z: f64,
    /// Upper arm (shoulder to elbow): 0.188H.
    pub upper_arm: f64,
    /// Forearm (elbow to wrist): 0.145H.
    pub forearm: f64,
    /// Horizontal distance from the ankle to the ball of the foot (the `foot` joint): 0.075H,
    /// about half of Winter's 0.152H foot length.
    pub foot_forward: f64,
    /// Height of the ball-of-foot joint above the sole: 0.012H.
    pub ball_z: f64,
}

impl Proportions {
    /// The proportions of an adult of standing height `height` (m).
    pub fn from_height(height: f64) -> Proportions {
        let h = height;
        Proportions {
            height: h,
            pelvis_z: 0.530 * h,
            spine_z: 0.630 * h,
            chest_z: 0.720 * h,
            neck_z: 0.818 * h,
            head_z: 0.936 * h,
            hip_half_width: 0.053 * h,
            shoulder_half_width: 0.120 * h,
            thigh: 0.245 * h,
            shank: 0.246 * h,
            ankle_z: 0.039 * h,
            upper_arm: 0.188 * h,
            forearm: 0.145 * h,
            foot_forward: 0.075 * h,
            ball_z: 0.012 * h,
        }
    }
}

/// Settings of the demo dancer. Lengths scale nothing: they are absolute, in metres, and sized
/// for the default 1.65 m dancer.
#[derive(Clone, Debug, PartialEq)]
pub struct HulaDancerParams {
    /// Standing height (m). Default 1.65 (an adult). Range 1.0–2.2.
    pub height_m: f64,
    /// Tempo (beats per minute). Default 80, a typical hula tempo. Range 40–160.
    pub tempo_bpm: f64,
    /// How far the pelvis is lowered below its standing height in the bent-knee stance (m).
    /// Default 0.07 (knees bent about 50°). Range 0–0.15.
    pub crouch_m: f64,
    /// Length of one kāholo side step (m). Default 0.20. Range 0–0.35.
    pub step_m: f64,
    /// Extra hip sway beyond the supporting foot in kāholo (m). Default 0.03. Range 0–0.08.
    pub sway_m: f64,
    /// Radius of the pelvis circle in ʻami (m). Default 0.06. Range 0–0.10.
    pub ami_radius_m: f64,
    /// Heel lift in ʻuwehe (degrees). Default 30. Range 0–50.
    pub uwehe_heel_deg: f64,
    /// Beats of the intro that blends the standing rest pose into the dance. Default 4. Range 0–32.
    pub intro_beats: f64,
    /// Where the dancer stands: the pelvis's floor point in the world (x, y; m). Default (0, 0).
    pub origin_xy_m: [f64; 2],
    /// Which way the dancer faces, about +z from +x (rad). Default 0 (facing +x).
    pub yaw_rad: f64,
}

impl Default for HulaDancerParams {
    fn default() -> Self {
        HulaDancerParams {
            height_m: 1.65,
            tempo_bpm: 80.0,
            crouch_m: 0.07,
            step_m: 0.20,
            sway_m: 0.03,
            ami_radius_m: 0.06,
            uwehe_heel_deg: 30.0,
            intro_beats: 4.0,
            origin_xy_m: [0.0, 0.0],
            yaw_rad: 0.0,
        }
    }
}

/// A demo dancer setting outside its range.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DemoError {
    /// A parameter is outside its allowed range (or not finite).
    #[error("demo dancer parameter `{name}` = {value} is outside its range [{min}, {max}]")]
    OutOfRange {
        /// The field of [`HulaDancerParams`].
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
}

/// The basic hula steps the demo dances.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    /// Side steps (step, close, step, tap) to one side and back, hips swaying over the
    /// supporting foot.
    Kaholo,
    /// Hip circles: the pelvis translates on a horizontal circle, the chest stays still.
    Ami,
    /// Alternating heel lifts that push a knee forward and pop that hip.
    Uwehe,
}

/// One segment of the choreography.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// The step danced.
    pub step: Step,
    /// Its length in beats.
    pub beats: f64,
    /// +1: the first travel/rotation goes to the dancer's left (counter-clockwise seen from
    /// above); -1: to the right (clockwise).
    pub side: f64,
}

/// The repeating choreography (see the module table).
pub const CHOREOGRAPHY: [Segment; 4] = [
    Segment {
        step: Step::Kaholo,
        beats: 16.0,
        side: -1.0,
    },
    Segment {
        step: Step::Ami,
        beats: 16.0,
        side: 1.0,
    },
    Segment {
        step: Step::Kaholo,
        beats: 16.0,
        side: 1.0,
    },
    Segment {
        step: Step::Uwehe,
        beats: 16.0,
        side: -1.0,
    },
];

/// Half-width of the cross-fade between two steps (beats).
const BLEND_BEATS: f64 = 1.0;

/// The procedural hula dancer. See the module docs.
///
/// ```
/// use cloth_sim::skeleton::demo::{HulaDancer, HulaDancerParams};
/// use cloth_sim::skeleton::Joint;
/// let dancer = HulaDancer::new(HulaDancerParams::default()).unwrap();
/// let pose = dancer.pose_at(10.0);
/// assert!(pose.get(Joint::Head)[2] > 1.3); // about 1.5 m: knees bent
/// ```
#[derive(Clone, Debug)]
pub struct HulaDancer {
    params: HulaDancerParams,
    prop: Proportions,
    /// Beat at which each segment starts (within one loop).
    starts: Vec<f64>,
    loop_beats: f64,
}

/// The dancer's state, from which all joints are solved (dancer frame: x forward, y left, z up,
/// origin on the floor under the neutral pelvis). Blended linearly between steps.
#[derive(Clone, Copy, Debug, Default)]
struct Body {
    /// Pelvis position.
    pelvis: [f64; 3],
    /// Pelvis roll, pitch, yaw (rad).
    pelvis_rpy: [f64; 3],
    /// Horizontal offset of the chest joint from the pelvis (m): the spine bends to reach it.
    chest_shift: [f64; 2],
    /// Chest (upper thorax) yaw (rad).
    chest_yaw: f64,
    /// Head yaw and pitch relative to the chest (rad).
    head_yaw: f64,
    head_pitch: f64,
    /// Wrist targets relative to each shoulder, in the chest frame (m): [left, right].
    wrist: [[f64; 3]; 2],
    /// Heel lift of each foot, a rotation about the ball of the foot (rad): [left, right].
    heel: [f64; 2],
}

impl Body {
    /// `self += w * other`.
    fn add_scaled(&mut self, w: f64, o: &Body) {
        for k in 0..3 {
            self.pelvis[k] += w * o.pelvis[k];
            self.pelvis_rpy[k] += w * o.pelvis_rpy[k];
            self.wrist[0][k] += w * o.wrist[0][k];
            self.wrist[1][k] += w * o.wrist[1][k];
        }
        for k in 0..2 {
            self.chest_shift[k] += w * o.chest_shift[k];
            self.heel[k] += w * o.heel[k];
        }
        self.chest_yaw += w * o.chest_yaw;
        self.head_yaw += w * o.head_yaw;
        self.head_pitch += w * o.head_pitch;
    }

    fn lerp(a: &Body, b: &Body, w: f64) -> Body {
        let mut out = Body::default();
        out.add_scaled(1.0 - w, a);
        out.add_scaled(w, b);
        out
    }
}

/// Displacement of each ball of foot from its neutral place (m), [left, right]: added, never
/// blended, so a planted foot never slides.
type FeetDisp = [[f64; 3]; 2];

const LEFT: usize = 0;
const RIGHT: usize = 1;

impl Default for HulaDancer {
    fn default() -> Self {
        HulaDancer::new(HulaDancerParams::default()).expect("the default settings are in range")
    }
}

impl HulaDancer {
    /// A dancer with these settings, or the first setting out of range.
    pub fn new(params: HulaDancerParams) -> Result<HulaDancer, DemoError> {
        let checks: [(&'static str, f64, f64, f64); 10] = [
            ("height_m", params.height_m, 1.0, 2.2),
            ("tempo_bpm", params.tempo_bpm, 40.0, 160.0),
            ("crouch_m", params.crouch_m, 0.0, 0.15),
            ("step_m", params.step_m, 0.0, 0.35),
            ("sway_m", params.sway_m, 0.0, 0.08),
            ("ami_radius_m", params.ami_radius_m, 0.0, 0.10),
            ("uwehe_heel_deg", params.uwehe_heel_deg, 0.0, 50.0),
            ("intro_beats", params.intro_beats, 0.0, 32.0),
            (
                "origin_xy_m",
                params.origin_xy_m[0].abs().max(params.origin_xy_m[1].abs()),
                0.0,
                1e4,
            ),
            ("yaw_rad", params.yaw_rad, -100.0, 100.0),
        ];
        for (name, value, min, max) in checks {
            if !(value.is_finite() && value >= min && value <= max) {
                return Err(DemoError::OutOfRange {
                    name,
                    value,
                    min,
                    max,
                });
            }
        }
        let mut starts = Vec::with_capacity(CHOREOGRAPHY.len());
        let mut b = 0.0;
        for seg in CHOREOGRAPHY.iter() {
            starts.push(b);
            b += seg.beats;
        }
        Ok(HulaDancer {
            prop: Proportions::from_height(params.height_m),
            params,
            starts,
            loop_beats: b,
        })
    }

    /// The settings.
    pub fn params(&self) -> &HulaDancerParams {
        &self.params
    }

    /// The body proportions used.
    pub fn proportions(&self) -> &Proportions {
        &self.prop
    }

    /// Seconds per beat.
    pub fn beat_s(&self) -> f64 {
        60.0 / self.params.tempo_bpm
    }

    /// Length of the intro (s): from `t = 0` (the rest pose) until the choreography starts.
    pub fn intro_s(&self) -> f64 {
        self.params.intro_beats * self.beat_s()
    }

    /// Period of the repeating choreography (s). After the intro,
    /// `pose_at(t + loop_period_s()) == pose_at(t)`.
    pub fn loop_period_s(&self) -> f64 {
        self.loop_beats * self.beat_s()
    }

    /// Start time (s) of segment `index` of [`CHOREOGRAPHY`] in the first loop.
    pub fn segment_start_s(&self, index: usize) -> f64 {
        self.intro_s() + self.starts[index] * self.beat_s()
    }

    /// The step being danced at time `t` (the segment with the largest weight), or `None`
    /// during the intro.
    pub fn step_at(&self, t: f64) -> Option<Step> {
        let beat = (t - self.intro_s()) / self.beat_s();
        if beat < 0.0 {
            return None;
        }
        let b = beat.rem_euclid(self.loop_beats);
        let i = self.starts.iter().rposition(|s| *s <= b).unwrap_or(0);
        Some(CHOREOGRAPHY[i].step)
    }

    /// The standing rest pose, with the same proportions as the dance: knees nearly straight,
    /// arms abducted 30° from the body so the forearms clear a skirt. Stamped t = 0.
    pub fn rest_pose(&self) -> Pose {
        let joints = self.solve(&self.rest_body(), &[[0.0; 3]; 2]);
        to_pose(0.0, &joints)
    }

    /// The pose at time `t` (s). `t <= 0` gives the rest pose; the dance eases in over
    /// [`HulaDancer::intro_s`] and then repeats every [`HulaDancer::loop_period_s`].
    pub fn pose_at(&self, t: f64) -> Pose {
        to_pose(t, &self.joints_at(t))
    }

    /// Joint positions at time `t` in f64 (what [`HulaDancer::pose_at`] rounds to f32).
    pub fn joints_at(&self, t: f64) -> [[f64; 3]; JOINT_COUNT] {
        let t = if t.is_finite() { t } else { 0.0 };
        let beat = t / self.beat_s();
        let intro = self.params.intro_beats;
        let w_intro = if intro > 0.0 {
            smootherstep(beat / intro)
        } else {
            1.0
        };
        let (dance, feet) = self.dance_at(beat - intro);
        let body = Body::lerp(&self.rest_body(), &dance, w_intro);
        self.solve(&body, &feet)
    }

    /// The neutral stance of the dance (ʻai haʻa): pelvis lowered, knees bent, arms relaxed
    /// forward.
    fn stance_body(&self) -> Body {
        let p = &self.prop;
        let s = p.height / 1.65;
        Body {
            pelvis: [0.0, 0.0, p.pelvis_z - self.params.crouch_m],
            // Hula posture: upright, chest very slightly forward.
            chest_shift: [0.01 * s, 0.0],
            wrist: [
                [0.25 * s, 0.12 * s, -0.28 * s],
                [0.25 * s, -0.12 * s, -0.28 * s],
            ],
            ..Body::default()
        }
    }

    /// Standing: legs at 99.5% of their reach (relaxed, not locked), arms abducted 30°.
    fn rest_body(&self) -> Body {
        let p = &self.prop;
        let reach_leg = p.thigh + p.shank;
        let reach_arm = 0.97 * (p.upper_arm + p.forearm);
        let a = 30f64.to_radians();
        let ankle_to_hip = 0.995 * reach_leg;
        Body {
            pelvis: [0.0, 0.0, p.ankle_z + ankle_to_hip],
            wrist: [
                [0.0, reach_arm * a.sin(), -reach_arm * a.cos()],
                [0.0, -reach_arm * a.sin(), -reach_arm * a.cos()],
            ],
            ..Body::default()
        }
    }

    /// The dance state at `beat` beats after the choreography starts (negative: before).
    fn dance_at(&self, beat: f64) -> (Body, FeetDisp) {
        let cycle = (beat / self.loop_beats).floor();
        let mut body = Body::default();
        let mut feet: FeetDisp = [[0.0; 3]; 2];
        for c in [cycle - 1.0, cycle, cycle + 1.0] {
            for (k, seg) in CHOREOGRAPHY.iter().enumerate() {
                let start = c * self.loop_beats + self.starts[k];
                let end = start + seg.beats;
                let w = ramp(beat - start) - ramp(beat - end);
                // Zero weight also means zero foot travel: a segment's feet move only inside
                // it, and the weight is positive there.
                if w <= 0.0 {
                    continue;
                }
                let (b, f) = self.pattern(seg, beat - start);
                body.add_scaled(w, &b);
                // Feet: added, and only from segments that have started (t >= 0), so the
                // first loop does not inherit a previous loop that never happened.
                if start >= 0.0 {
                    for side in 0..2 {
                        for i in 0..3 {
                            feet[side][i] += f[side][i];
                        }
                    }
                }
            }
        }
        (body, feet)
    }

    /// One step's state at `u` beats into its segment (defined and C¹ for every `u`).
    fn pattern(&self, seg: &Segment, u: f64) -> (Body, FeetDisp) {
        match seg.step {
            Step::Kaholo => self.kaholo(u, seg),
            Step::Ami => (self.ami(u, seg.side), [[0.0; 3]; 2]),
            Step::Uwehe => (self.uwehe(u), [[0.0; 3]; 2]),
        }
    }

    /// Kāholo: in each 8-count cycle, four counts travelling to `side` (step, close, step, tap)
    /// and four back. Feet move only within the segment (cycles in `[0, beats)`).
    fn kaholo(&self, u: f64, seg: &Segment) -> (Body, FeetDisp) {
        let s = self.prop.height / 1.65;
        let d = seg.side; // +1: first travel to the left (+y)
        let cycles = (seg.beats / 8.0).floor() as i32;
        // Lead foot of the first half: the one on the side of travel.
        let lead = if d > 0.0 { LEFT } else { RIGHT };
        let feet = self.kaholo_feet(u, d, cycles, lead);
        // Weight on the right foot at the end of each count (see module docs): the moving foot
        // is always the unweighted one. Travelling right first (d < 0): R step → on R, L close →
        // on L, R step → on R, L tap → stays R; then mirrored. Outside the segment: both feet.
        let right_first = [1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0, 0.0];
        let mut keys = vec![0.5];
        let before = if d < 0.0 { 0.0 } else { 1.0 };
        keys.push(before);
        for _ in 0..cycles {
            for v in right_first {
                keys.push(if d < 0.0 { v } else { 1.0 - v });
            }
        }
        keys.push(0.5);
        let w_r = catmull_rom(&keys, u + 1.0);
        let fl = feet[LEFT][1];
        let fr = feet[RIGHT][1];
        let sway = self.params.sway_m;
        // Hips over the weighted foot, pushed a little beyond it.
        let pelvis_y = w_r * fr + (1.0 - w_r) * fl + sway * (1.0 - 2.0 * w_r);
        let feet_mid = 0.5 * (fl + fr);

        // Arms point to the side of travel.
        let (a, wl, wr) = self.kaholo_arms(u, d, cycles);

        let mut body = self.stance_body();
        body.pelvis[1] += pelvis_y;
        // A slight dip on every count.
        body.pelvis[2] -= 0.012 * s * (std::f64::consts::PI * u).sin().powi(2);
        // The weighted hip rides higher (roll < 0 lifts the right hip).
        body.pelvis_rpy[0] = -0.06 * (2.0 * w_r - 1.0);
        body.pelvis_rpy[2] = 0.05 * (2.0 * w_r - 1.0);
        // Upper body stays centred over the feet while the hips sway.
        body.chest_shift[1] = -0.7 * (pelvis_y - feet_mid);
        body.chest_yaw = 0.10 * a;
        body.head_yaw = 0.30 * a;
        body.head_pitch = 0.05;
        body.wrist = [wl, wr];
        (body, feet)
    }

    /// Kāholo's feet: the displacement of each foot at `u` (see [`Self::kaholo`]); `lead` steps
    /// out first, towards `d`.
    fn kaholo_feet(&self, u: f64, d: f64, cycles: i32, lead: usize) -> FeetDisp {
        let s = self.prop.height / 1.65;
        let step = self.params.step_m;
        let trail = 1 - lead;
        let mut feet: FeetDisp = [[0.0; 3]; 2];
        let lift = 0.03 * s;
        for c in 0..cycles {
            for i in 0..8 {
                let dir = if i < 4 { d } else { -d };
                // Counts 1, 3 (and 5, 7): the foot on the side of travel steps out; counts
                // 2, 4 (6, 8): the other foot closes.
                let mover = match (i < 4, i % 2 == 0) {
                    (true, true) => lead,
                    (true, false) => trail,
                    (false, true) => trail,
                    (false, false) => lead,
                };
                let start = (8 * c + i) as f64 + 0.15;
                let x = (u - start) / 0.7;
                feet[mover][1] += step * dir * smootherstep(x);
                if (0.0..1.0).contains(&x) {
                    feet[mover][2] += lift * (std::f64::consts::PI * x).sin().powi(2);
                }
            }
        }
        feet
    }

    /// Kāholo's arms: where they point (+1 left, -1 right) and the two wrist targets.
    fn kaholo_arms(&self, u: f64, d: f64, cycles: i32) -> (f64, [f64; 3], [f64; 3]) {
        let s = self.prop.height / 1.65;
        // Keys +1 (left) / -1 (right) per beat.
        let mut akeys = vec![-d];
        for _ in 0..cycles {
            for i in 0..8 {
                akeys.push(if i < 5 { d } else { -d });
            }
        }
        akeys.push(d);
        let a = catmull_rom(&akeys, u + 1.0);
        let to_left = 0.5 * (1.0 + a);
        let wave = 0.03 * s * (std::f64::consts::PI * u).sin();
        // Pointing right: right arm extended to the side, left arm across the chest.
        let ext = [0.12 * s, 0.44 * s, -0.02 * s];
        let across = [0.28 * s, 0.22 * s, -0.12 * s];
        let left_arm_right = [across[0], -across[1], across[2]];
        let left_arm_left = ext;
        let right_arm_right = [ext[0], -ext[1], ext[2]];
        let right_arm_left = [across[0], across[1], across[2]];
        let mut wl = lerp3(left_arm_right, left_arm_left, to_left);
        let mut wr = lerp3(right_arm_right, right_arm_left, to_left);
        wl[2] += wave;
        wr[2] -= wave;
        (a, wl, wr)
    }

    /// ʻAmi: four pelvis circles per 16 beats (one per 4 beats), direction `side`; the spine
    /// bends so that the chest stays within 10% of the circle.
    fn ami(&self, u: f64, side: f64) -> Body {
        use std::f64::consts::PI;
        let s = self.prop.height / 1.65;
        let r = self.params.ami_radius_m;
        let th = side * 2.0 * PI * u / 4.0;
        let (sn, cs) = th.sin_cos();
        let mut body = self.stance_body();
        body.pelvis[0] += r * cs;
        body.pelvis[1] += r * sn;
        body.pelvis[2] -= 0.01 * s;
        // The pelvis tilts with the circle: the leading hip drops.
        body.pelvis_rpy[0] = -0.06 * sn;
        body.pelvis_rpy[1] = 0.05 * cs;
        body.chest_shift[0] += -0.9 * r * cs;
        body.chest_shift[1] += -0.9 * r * sn;
        // Arms out to the sides, wrists waving (kai, the sea) in opposite phase.
        let wave = 0.05 * s * (PI * u).sin();
        body.wrist = [
            [0.10 * s, 0.40 * s, -0.06 * s + wave],
            [0.10 * s, -0.40 * s, -0.06 * s - wave],
        ];
        body.head_pitch = -0.03;
        body
    }

    /// ʻUwehe: every 4 beats the right heel lifts (beats 0–2) then the left (2–4): the knee
    /// pushes forward, that hip pops up and forward, both arms open.
    fn uwehe(&self, u: f64) -> Body {
        use std::f64::consts::PI;
        let s = self.prop.height / 1.65;
        let phi = u.rem_euclid(4.0) / 2.0; // [0, 2)
        let (b_r, b_l) = if phi < 1.0 {
            ((PI * phi).sin().powi(2), 0.0)
        } else {
            (0.0, (PI * (phi - 1.0)).sin().powi(2))
        };
        let heel = self.params.uwehe_heel_deg.to_radians();
        let mut body = self.stance_body();
        body.heel = [heel * b_l, heel * b_r];
        // Weight onto the standing foot; the working hip pops up and forward.
        body.pelvis[1] += 0.03 * s * (b_r - b_l);
        body.pelvis[2] -= 0.02 * s * (b_r + b_l);
        body.pelvis_rpy[0] = -0.08 * (b_r - b_l);
        body.pelvis_rpy[2] = 0.12 * (b_r - b_l);
        body.chest_shift[1] += -0.5 * 0.03 * s * (b_r - b_l);
        let open = b_r + b_l;
        let closed_l = [0.30 * s, -0.06 * s, -0.30 * s];
        let open_l = [0.22 * s, 0.32 * s, -0.10 * s];
        let wl = lerp3(closed_l, open_l, open);
        body.wrist = [wl, [wl[0], -wl[1], wl[2]]];
        body.head_yaw = 0.15 * (b_l - b_r);
        body
    }

    /// Solve every joint of a state (dancer frame), then place the dancer in the world.
    fn solve(&self, b: &Body, feet: &FeetDisp) -> [[f64; 3]; JOINT_COUNT] {
        let p = &self.prop;
        let mut j = [V3::zeros(); JOINT_COUNT];

        // Pelvis and hips: a rigid pelvis.
        let pelvis = V3::from(b.pelvis);
        let r_pelvis =
            Rotation3::from_euler_angles(b.pelvis_rpy[0], b.pelvis_rpy[1], b.pelvis_rpy[2]);
        let hip_l = pelvis + r_pelvis * V3::new(0.0, p.hip_half_width, 0.0);
        let hip_r = pelvis + r_pelvis * V3::new(0.0, -p.hip_half_width, 0.0);

        // Spine: two rigid segments tilted so that the chest sits at `chest_shift` from the
        // pelvis; the lumbar segment takes most of the bend.
        let l1 = p.spine_z - p.pelvis_z;
        let l2 = p.chest_z - p.spine_z;
        let h = [b.chest_shift[0], b.chest_shift[1]];
        let q = [h[0] / (l1 + l2), h[1] / (l1 + l2)];
        let c = 1.4;
        let s1 = [c * q[0], c * q[1]];
        let s2 = [(h[0] - l1 * s1[0]) / l2, (h[1] - l1 * s1[1]) / l2];
        let spine = pelvis + l1 * tilt_unit(s1);
        let chest = spine + l2 * tilt_unit(s2);
        // The upper thorax stays upright (turned by chest_yaw): in ʻami the shoulders and head
        // stay still while the lumbar spine bends.
        let r_chest = Rotation3::from_euler_angles(0.0, 0.03, b.chest_yaw);
        let neck = chest + r_chest * V3::new(0.0, 0.0, p.neck_z - p.chest_z);
        let r_head = r_chest * Rotation3::from_euler_angles(0.0, b.head_pitch, b.head_yaw);
        let head = neck + r_head * (V3::new(0.12, 0.0, 1.0).normalize() * (p.head_z - p.neck_z));
        let sh_l = neck + r_chest * V3::new(0.0, p.shoulder_half_width, 0.0);
        let sh_r = neck + r_chest * V3::new(0.0, -p.shoulder_half_width, 0.0);

        // Arms: two-bone IK to the wrist targets, elbows down, back and out.
        let arm = |shoulder: V3, target: [f64; 3], lateral: f64| {
            let t = shoulder + r_chest * V3::from(target);
            let pole = r_chest * V3::new(-0.35, 0.5 * lateral, -1.0);
            two_bone(shoulder, t, p.upper_arm, p.forearm, pole)
        };
        let (elb_l, wri_l) = arm(sh_l, b.wrist[LEFT], 1.0);
        let (elb_r, wri_r) = arm(sh_r, b.wrist[RIGHT], -1.0);

        // Legs: the ball of each foot is placed (neutral + added displacement), the foot
        // pitches about it by the heel angle, the ankle follows, the knee by two-bone IK with
        // the knee over the toes.
        let (kn_l, an_l, ft_l) = self.leg(hip_l, 1.0, b.heel[LEFT], feet[LEFT]);
        let (kn_r, an_r, ft_r) = self.leg(hip_r, -1.0, b.heel[RIGHT], feet[RIGHT]);

        j[Joint::Pelvis.index()] = pelvis;
        j[Joint::Spine.index()] = spine;
        j[Joint::Chest.index()] = chest;
        j[Joint::Neck.index()] = neck;
        j[Joint::Head.index()] = head;
        j[Joint::LeftHip.index()] = hip_l;
        j[Joint::LeftKnee.index()] = kn_l;
        j[Joint::LeftAnkle.index()] = an_l;
        j[Joint::LeftFoot.index()] = ft_l;
        j[Joint::RightHip.index()] = hip_r;
        j[Joint::RightKnee.index()] = kn_r;
        j[Joint::RightAnkle.index()] = an_r;
        j[Joint::RightFoot.index()] = ft_r;
        j[Joint::LeftShoulder.index()] = sh_l;
        j[Joint::LeftElbow.index()] = elb_l;
        j[Joint::LeftWrist.index()] = wri_l;
        j[Joint::RightShoulder.index()] = sh_r;
        j[Joint::RightElbow.index()] = elb_r;
        j[Joint::RightWrist.index()] = wri_r;

        self.place(&j)
    }

    /// One leg (dancer frame): the ball of the foot placed (neutral + `disp`), the foot pitched
    /// about it by `heel`, the ankle following, the knee by two-bone IK over the toes.
    /// (knee, ankle, ball).
    fn leg(&self, hip: V3, side: f64, heel: f64, disp: [f64; 3]) -> (V3, V3, V3) {
        let p = &self.prop;
        let yaw = 0.10 * side; // toes turned out
        let r_foot = Rotation3::from_euler_angles(0.0, 0.0, yaw);
        let neutral_ankle = V3::new(0.0, side * p.hip_half_width, p.ankle_z);
        let ball = neutral_ankle
            + r_foot * V3::new(p.foot_forward, 0.0, p.ball_z - p.ankle_z)
            + V3::from(disp);
        let r_pitch = r_foot * Rotation3::from_euler_angles(0.0, heel, 0.0);
        let ball_to_ankle = V3::new(-p.foot_forward, 0.0, p.ankle_z - p.ball_z);
        let ankle_target = ball + r_pitch * ball_to_ankle;
        let pole = r_foot * V3::new(1.0, 0.0, 0.0);
        let (knee, ankle) = two_bone(hip, ankle_target, p.thigh, p.shank, pole);
        // If the reach limit moved the ankle (never in the default dance), the foot
        // follows it rigidly.
        let ball = ankle - r_pitch * ball_to_ankle;
        (knee, ankle, ball)
    }

    /// The joints of the dancer frame placed in the world (`demo.origin_*`, `demo.yaw`).
    fn place(&self, j: &[V3; JOINT_COUNT]) -> [[f64; 3]; JOINT_COUNT] {
        let world = Rotation3::from_euler_angles(0.0, 0.0, self.params.yaw_rad);
        let origin = V3::new(self.params.origin_xy_m[0], self.params.origin_xy_m[1], 0.0);
        let mut out = [[0.0; 3]; JOINT_COUNT];
        for (o, v) in out.iter_mut().zip(j.iter()) {
            let w = origin + world * v;
            *o = [w.x, w.y, w.z];
        }
        out
    }
}

fn to_pose(time: f64, joints: &[[f64; 3]; JOINT_COUNT]) -> Pose {
    let mut positions = [[0.0f32; 3]; JOINT_COUNT];
    for (p, j) in positions.iter_mut().zip(joints.iter()) {
        *p = [j[0] as f32, j[1] as f32, j[2] as f32];
    }
    Pose { time, positions }
}

/// 6x⁵ − 15x⁴ + 10x³ on [0, 1], clamped outside: C² with zero first and second derivatives at
/// both ends.
fn smootherstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (x * (6.0 * x - 15.0) + 10.0)
}

/// The cross-fade ramp centred at 0, `BLEND_BEATS` either side.
fn ramp(x: f64) -> f64 {
    smootherstep((x + BLEND_BEATS) / (2.0 * BLEND_BEATS))
}

fn lerp3(a: [f64; 3], b: [f64; 3], w: f64) -> [f64; 3] {
    [
        a[0] + (b[0] - a[0]) * w,
        a[1] + (b[1] - a[1]) * w,
        a[2] + (b[2] - a[2]) * w,
    ]
}

/// Catmull–Rom spline through `keys` at x = 0, 1, 2, ...: C¹. The end keys get zero slope and
/// the curve is held constant outside, which keeps it C¹ on the whole line.
fn catmull_rom(keys: &[f64], x: f64) -> f64 {
    let n = keys.len();
    if n == 0 {
        return 0.0;
    }
    if x <= 0.0 || n == 1 {
        return keys[0];
    }
    if x >= (n - 1) as f64 {
        return keys[n - 1];
    }
    let i = (x.floor() as usize).min(n - 2);
    let s = x - i as f64;
    let slope = |k: usize| {
        if k == 0 || k == n - 1 {
            0.0
        } else {
            0.5 * (keys[k + 1] - keys[k - 1])
        }
    };
    let (p0, p1, m0, m1) = (keys[i], keys[i + 1], slope(i), slope(i + 1));
    let s2 = s * s;
    let s3 = s2 * s;
    (2.0 * s3 - 3.0 * s2 + 1.0) * p0
        + (s3 - 2.0 * s2 + s) * m0
        + (-2.0 * s3 + 3.0 * s2) * p1
        + (s3 - s2) * m1
}

/// A unit vector whose horizontal part is `s`: a segment tilted from the vertical. `|s|` is
/// capped at 0.9 (64°), far beyond any dance pose, so the vertical part stays real.
fn tilt_unit(s: [f64; 2]) -> V3 {
    let n2 = s[0] * s[0] + s[1] * s[1];
    let k = if n2 > 0.81 { (0.81 / n2).sqrt() } else { 1.0 };
    let (x, y) = (s[0] * k, s[1] * k);
    V3::new(x, y, (1.0 - x * x - y * y).sqrt())
}

/// Two-bone inverse kinematics: from `root`, bones `a` then `b` towards `target`, bending
/// towards `pole`. Returns (middle joint, end joint); both bones keep their lengths exactly.
/// A target beyond reach is approached smoothly (C¹) up to 99.99% of `a + b`.
fn two_bone(root: V3, target: V3, a: f64, b: f64, pole: V3) -> (V3, V3) {
    let v = target - root;
    let d_raw = v.norm();
    let e = if d_raw > 1e-9 {
        v / d_raw
    } else {
        V3::new(0.0, 0.0, -1.0)
    };
    let reach = a + b;
    let knee = 0.98 * reach;
    let top = 0.9999 * reach;
    let mut d = if d_raw > knee {
        knee + (top - knee) * ((d_raw - knee) / (top - knee)).tanh()
    } else {
        d_raw
    };
    d = d.max((a - b).abs() + 1e-6 * reach);
    let end = root + e * d;
    let cos_a = ((a * a + d * d - b * b) / (2.0 * a * d)).clamp(-1.0, 1.0);
    let sin_a = (1.0 - cos_a * cos_a).sqrt();
    let mut n = pole - e * pole.dot(&e);
    if n.norm() < 1e-9 {
        // The pole is along the limb: bend in any direction perpendicular to it.
        n = e.cross(&V3::new(0.0, 1.0, 0.0));
        if n.norm() < 1e-9 {
            n = e.cross(&V3::new(1.0, 0.0, 0.0));
        }
    }
    let n = n.normalize();
    let mid = root + a * (cos_a * e + sin_a * n);
    (mid, end)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::BONES;

    fn dancer() -> HulaDancer {
        HulaDancer::new(HulaDancerParams::default()).unwrap()
    }

    fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    }

    fn dist32(a: [f32; 3], b: [f32; 3]) -> f64 {
        dist(
            [a[0] as f64, a[1] as f64, a[2] as f64],
            [b[0] as f64, b[1] as f64, b[2] as f64],
        )
    }

    /// Times covering the intro, one full loop and its wrap into the next, at `dt`.
    fn times(d: &HulaDancer, dt: f64) -> impl Iterator<Item = f64> {
        let end = d.intro_s() + d.loop_period_s() + 4.0;
        let n = (end / dt) as usize;
        (0..=n).map(move |i| i as f64 * dt)
    }

    #[test]
    fn every_bone_keeps_its_length_within_1mm_over_60s() {
        let d = dancer();
        let rest = d.rest_pose();
        let mut worst = 0.0f64;
        for i in 0..=6000 {
            let pose = d.pose_at(i as f64 * 0.01);
            for (a, b) in BONES {
                let l0 = dist32(rest.get(a), rest.get(b));
                let l = dist32(pose.get(a), pose.get(b));
                worst = worst.max((l - l0).abs());
            }
        }
        assert!(worst < 1e-3, "a bone changed length by {worst} m");
    }

    #[test]
    fn rest_pose_has_the_anthropometric_proportions() {
        let d = dancer();
        let p = d.proportions();
        let rest = d.rest_pose();
        let l = |a: Joint, b: Joint| dist32(rest.get(a), rest.get(b));
        assert!((l(Joint::LeftHip, Joint::LeftKnee) - 0.245 * 1.65).abs() < 1e-5);
        assert!((l(Joint::RightKnee, Joint::RightAnkle) - 0.246 * 1.65).abs() < 1e-5);
        assert!((l(Joint::LeftShoulder, Joint::LeftElbow) - 0.188 * 1.65).abs() < 1e-5);
        assert!((l(Joint::RightElbow, Joint::RightWrist) - 0.145 * 1.65).abs() < 1e-5);
        // Standing: pelvis within 1 cm of 0.530H, head centre within 1 cm of 0.936H.
        assert!((rest.get(Joint::Pelvis)[2] as f64 - p.pelvis_z).abs() < 0.01);
        assert!((rest.get(Joint::Head)[2] as f64 - p.head_z).abs() < 0.01);
        // REP-103: facing +x, left is +y.
        assert!(rest.get(Joint::LeftHip)[1] > rest.get(Joint::RightHip)[1]);
        assert!(rest.get(Joint::LeftShoulder)[1] > rest.get(Joint::RightShoulder)[1]);
        assert!(rest.get(Joint::LeftFoot)[0] > rest.get(Joint::LeftAnkle)[0]);
        assert_eq!(d.pose_at(0.0), rest);
    }

    #[test]
    fn a_taller_dancer_scales_every_height() {
        let tall = HulaDancer::new(HulaDancerParams {
            height_m: 1.9,
            ..Default::default()
        })
        .unwrap()
        .rest_pose();
        assert!((tall.get(Joint::Head)[2] as f64 - 0.936 * 1.9).abs() < 0.012);
    }

    #[test]
    fn feet_never_go_below_the_floor() {
        let d = dancer();
        let mut lowest = f64::INFINITY;
        for t in times(&d, 0.005) {
            let j = d.joints_at(t);
            for joint in Joint::ALL {
                lowest = lowest.min(j[joint.index()][2]);
            }
        }
        assert!(lowest >= 0.0, "a joint reached z = {lowest}");
        // And the soles are really on the floor, not floating.
        assert!(lowest < 0.03, "lowest joint at {lowest} m");
    }

    #[test]
    fn joint_speeds_stay_below_3_m_per_s() {
        let d = dancer();
        let dt = 0.002;
        let mut prev = d.joints_at(0.0);
        let mut worst = (0.0, 0.0, Joint::Pelvis);
        for t in times(&d, dt).skip(1) {
            let j = d.joints_at(t);
            for joint in Joint::ALL {
                let v = dist(j[joint.index()], prev[joint.index()]) / dt;
                if v > worst.0 {
                    worst = (v, t, joint);
                }
            }
            prev = j;
        }
        assert!(
            worst.0 < 3.0,
            "{:?} at {} m/s at t = {}",
            worst.2,
            worst.0,
            worst.1
        );
        assert!(worst.0 > 0.3, "the dancer barely moves ({} m/s)", worst.0);
    }

    /// Largest |second difference| / dt² over the joints: bounded for a C¹ path as dt shrinks,
    /// but grows like Δv/dt across a velocity jump.
    fn max_second_difference(f: impl Fn(f64) -> Vec<[f64; 3]>, ts: &[f64], dt: f64) -> f64 {
        let mut worst = 0.0f64;
        for &t in ts {
            let (a, b, c) = (f(t - dt), f(t), f(t + dt));
            for i in 0..b.len() {
                for k in 0..3 {
                    let acc = (a[i][k] - 2.0 * b[i][k] + c[i][k]).abs() / (dt * dt);
                    worst = worst.max(acc);
                }
            }
        }
        worst
    }

    #[test]
    fn the_second_difference_check_catches_a_velocity_jump() {
        // |t| has a velocity jump of 2 m/s at 0: the check sees 2/dt.
        let kink = |t: f64| vec![[t.abs(), 0.0, 0.0]];
        let ts: Vec<f64> = (-100..=100).map(|i| i as f64 * 1e-3).collect();
        assert!(max_second_difference(kink, &ts, 1e-3) > 1000.0);
    }

    #[test]
    fn motion_is_c1_through_transitions_and_the_loop() {
        let d = dancer();
        let dt = 1e-3;
        let ts: Vec<f64> = times(&d, 0.004).collect();
        let f = |t: f64| d.joints_at(t).to_vec();
        let acc = max_second_difference(f, &ts, dt);
        // The smooth dance peaks near 10 m/s² (the hands); a velocity jump of just 0.025 m/s
        // would show as 25 m/s² at this dt.
        assert!(
            acc < 25.0,
            "max acceleration {acc} m/s²: velocity not continuous"
        );
        // The boundaries themselves, sampled exactly.
        let mut edges = vec![0.0, d.intro_s(), d.intro_s() + d.loop_period_s()];
        for i in 0..CHOREOGRAPHY.len() {
            edges.push(d.segment_start_s(i));
            edges.push(d.segment_start_s(i) + d.beat_s());
            edges.push(d.segment_start_s(i) - d.beat_s());
        }
        let acc = max_second_difference(|t| d.joints_at(t).to_vec(), &edges, dt);
        assert!(acc < 25.0, "max acceleration {acc} m/s² at a boundary");
    }

    #[test]
    fn the_dance_repeats_after_one_loop() {
        let d = dancer();
        for k in 0..20 {
            let t = d.intro_s() + 0.37 * k as f64;
            let a = d.joints_at(t);
            let b = d.joints_at(t + d.loop_period_s());
            for i in 0..JOINT_COUNT {
                assert!(dist(a[i], b[i]) < 1e-9, "joint {i} at t = {t}");
            }
        }
        assert!(
            (48.0 - d.loop_period_s()).abs() < 1e-9,
            "64 beats at 80 bpm"
        );
    }

    #[test]
    fn knees_stay_bent_in_the_dance() {
        let d = dancer();
        let mut least = f64::INFINITY;
        for t in times(&d, 0.01).filter(|t| *t >= d.intro_s()) {
            let j = d.joints_at(t);
            for (h, k, a) in [
                (Joint::LeftHip, Joint::LeftKnee, Joint::LeftAnkle),
                (Joint::RightHip, Joint::RightKnee, Joint::RightAnkle),
            ] {
                let u = V3::from(j[k.index()]) - V3::from(j[h.index()]);
                let v = V3::from(j[a.index()]) - V3::from(j[k.index()]);
                let flexion = u.angle(&v).to_degrees();
                least = least.min(flexion);
            }
        }
        assert!(least > 20.0, "knee flexion went down to {least}°");
    }

    /// Samples (t, joints) inside segment `i`, leaving out the cross-fades at its ends.
    fn inside(d: &HulaDancer, i: usize) -> Vec<[[f64; 3]; JOINT_COUNT]> {
        let t0 = d.segment_start_s(i) + 1.5 * d.beat_s();
        let t1 = d.segment_start_s(i) + (CHOREOGRAPHY[i].beats - 1.5) * d.beat_s();
        let n = ((t1 - t0) / 0.01) as usize;
        (0..=n).map(|k| d.joints_at(t0 + k as f64 * 0.01)).collect()
    }

    fn range(xs: impl Iterator<Item = f64>) -> f64 {
        let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
            (l.min(x), h.max(x))
        });
        hi - lo
    }

    #[test]
    fn kaholo_steps_sideways_and_sways_the_hips() {
        let d = dancer();
        for i in [0, 2] {
            assert_eq!(CHOREOGRAPHY[i].step, Step::Kaholo);
            let s = inside(&d, i);
            let pelvis_y = range(s.iter().map(|j| j[Joint::Pelvis.index()][1]));
            assert!(pelvis_y > 0.15, "pelvis lateral range {pelvis_y} m");
            let foot_y = range(s.iter().map(|j| j[Joint::RightFoot.index()][1]));
            assert!(foot_y > 0.3, "the right foot travelled {foot_y} m");
            // Weight shifts: the pelvis is sometimes over the right foot, sometimes the left.
            let over = |j: &[[f64; 3]; JOINT_COUNT], f: Joint| {
                (j[Joint::Pelvis.index()][1] - j[f.index()][1]).abs()
            };
            assert!(s
                .iter()
                .any(|j| over(j, Joint::RightAnkle) < over(j, Joint::LeftAnkle) - 0.1));
            assert!(s
                .iter()
                .any(|j| over(j, Joint::LeftAnkle) < over(j, Joint::RightAnkle) - 0.1));
        }
        // Right first, then left first.
        let first_move = |i: usize| {
            let t = d.segment_start_s(i) + 1.0 * d.beat_s();
            d.joints_at(t)[Joint::Pelvis.index()][1]
        };
        assert!(first_move(0) < -0.05 && first_move(2) > 0.05);
    }

    #[test]
    fn ami_circles_the_pelvis_while_the_chest_stays_still() {
        let d = dancer();
        assert_eq!(CHOREOGRAPHY[1].step, Step::Ami);
        let s = inside(&d, 1);
        let n = s.len() as f64;
        let cx = s.iter().map(|j| j[Joint::Pelvis.index()][0]).sum::<f64>() / n;
        let cy = s.iter().map(|j| j[Joint::Pelvis.index()][1]).sum::<f64>() / n;
        let mut turned = 0.0;
        let mut prev: Option<f64> = None;
        for j in &s {
            let p = j[Joint::Pelvis.index()];
            let r = ((p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sqrt();
            assert!(
                (0.05..=0.08).contains(&r),
                "pelvis at {r} m from the circle's centre"
            );
            let a = (p[1] - cy).atan2(p[0] - cx);
            if let Some(pa) = prev {
                let mut da = a - pa;
                if da > std::f64::consts::PI {
                    da -= 2.0 * std::f64::consts::PI;
                }
                if da < -std::f64::consts::PI {
                    da += 2.0 * std::f64::consts::PI;
                }
                turned += da;
            }
            prev = Some(a);
        }
        assert!(
            turned / (2.0 * std::f64::consts::PI) > 2.5,
            "{} turns",
            turned
        );
        for joint in [Joint::Chest, Joint::Neck, Joint::LeftShoulder] {
            let rx = range(s.iter().map(|j| j[joint.index()][0]));
            let ry = range(s.iter().map(|j| j[joint.index()][1]));
            assert!(rx < 0.025 && ry < 0.025, "{joint:?} moved {rx} × {ry} m");
        }
    }

    #[test]
    fn uwehe_lifts_each_heel_pushes_the_knee_and_pops_the_hip() {
        let d = dancer();
        assert_eq!(CHOREOGRAPHY[3].step, Step::Uwehe);
        let s = inside(&d, 3);
        let ankle_z = d.proportions().ankle_z;
        for (ankle, knee, foot) in [
            (Joint::LeftAnkle, Joint::LeftKnee, Joint::LeftFoot),
            (Joint::RightAnkle, Joint::RightKnee, Joint::RightFoot),
        ] {
            let lift = s.iter().map(|j| j[ankle.index()][2]).fold(0.0, f64::max) - ankle_z;
            assert!(lift > 0.03, "{ankle:?} heel lifted {lift} m");
            let push = range(s.iter().map(|j| j[knee.index()][0]));
            assert!(push > 0.03, "{knee:?} pushed {push} m");
            // The ball of the foot stays planted.
            let ball = range(s.iter().map(|j| j[foot.index()][0]))
                .max(range(s.iter().map(|j| j[foot.index()][2])));
            assert!(ball < 1e-6, "{foot:?} moved {ball} m");
        }
        // The heels alternate, and the hip on the lifted side pops up.
        let dz = |j: &[[f64; 3]; JOINT_COUNT]| {
            j[Joint::RightHip.index()][2] - j[Joint::LeftHip.index()][2]
        };
        let right_up = s.iter().map(dz).fold(f64::NEG_INFINITY, f64::max);
        let left_up = -s.iter().map(dz).fold(f64::INFINITY, f64::min);
        assert!(
            right_up > 0.01 && left_up > 0.01,
            "hip pops {right_up} / {left_up} m"
        );
        let both = s.iter().any(|j| {
            j[Joint::LeftAnkle.index()][2] > ankle_z + 0.01
                && j[Joint::RightAnkle.index()][2] > ankle_z + 0.01
        });
        assert!(!both, "both heels up at once");
    }

    #[test]
    fn arms_move_through_the_dance() {
        let d = dancer();
        let mut path = 0.0;
        let mut prev = d.joints_at(d.intro_s());
        for t in times(&d, 0.01).filter(|t| *t > d.intro_s()) {
            let j = d.joints_at(t);
            path += dist(j[Joint::LeftWrist.index()], prev[Joint::LeftWrist.index()]);
            prev = j;
        }
        assert!(
            path > 5.0,
            "the left hand travelled only {path} m in a loop"
        );
    }

    #[test]
    fn step_at_follows_the_choreography() {
        let d = dancer();
        assert_eq!(d.step_at(0.1), None);
        for (i, seg) in CHOREOGRAPHY.iter().enumerate() {
            let mid = d.segment_start_s(i) + 0.5 * seg.beats * d.beat_s();
            assert_eq!(d.step_at(mid), Some(seg.step));
            assert_eq!(d.step_at(mid + d.loop_period_s()), Some(seg.step));
        }
    }

    #[test]
    fn placement_moves_and_turns_the_whole_dancer() {
        let moved = HulaDancer::new(HulaDancerParams {
            origin_xy_m: [2.0, -1.0],
            yaw_rad: std::f64::consts::FRAC_PI_2,
            ..Default::default()
        })
        .unwrap();
        let p = moved.rest_pose();
        assert!((p.get(Joint::Pelvis)[0] - 2.0).abs() < 1e-5);
        assert!((p.get(Joint::Pelvis)[1] + 1.0).abs() < 1e-5);
        // Facing +y now: the left hip is towards -x.
        assert!(p.get(Joint::LeftHip)[0] < p.get(Joint::RightHip)[0]);
    }

    #[test]
    fn settings_out_of_range_are_rejected_by_name() {
        let err = HulaDancer::new(HulaDancerParams {
            tempo_bpm: 0.0,
            ..Default::default()
        })
        .unwrap_err();
        assert!(err.to_string().contains("tempo_bpm"), "{err}");
        let err = HulaDancer::new(HulaDancerParams {
            height_m: f64::NAN,
            ..Default::default()
        })
        .unwrap_err();
        assert!(matches!(
            err,
            DemoError::OutOfRange {
                name: "height_m",
                ..
            }
        ));
    }

    #[test]
    fn catmull_rom_passes_through_its_keys_and_holds_its_ends() {
        let keys = [0.0, 1.0, -1.0, 2.0];
        for (i, k) in keys.iter().enumerate() {
            assert!((catmull_rom(&keys, i as f64) - k).abs() < 1e-12);
        }
        assert_eq!(catmull_rom(&keys, -3.0), 0.0);
        assert_eq!(catmull_rom(&keys, 9.0), 2.0);
    }
}
