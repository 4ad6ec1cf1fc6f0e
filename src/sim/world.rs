//! The simulation: cloth state, the moving body, and the substep loop.
//!
//! A frame moves the body from its last pose to a new one; the simulation substeps between them
//! and moves the capsules and the pinned waist *across each substep* (linear in the joints), so a
//! fast limb sweeps through the cloth in steps no longer than one substep's motion instead of
//! jumping a whole frame. Every substep and every RK4 stage evaluates all forces, contacts
//! included, at its own time.
//!
//! A step allocates nothing: every buffer is made when the simulation is built or rebuilt.
//! A step never panics on bad state: non-finite or absurd values are caught at the end of the
//! frame, the cloth returns to the frame's starting state (velocities zeroed), and the event is
//! counted; three events in a row put the cloth back on the body.

use crate::sim::body::{BodyModel, Frame};
use crate::sim::contact::{Capsule, CapsuleFrame, ContactLaw};
use crate::sim::forces::{self, CapsuleSet};
use crate::sim::garment::{Anchor, Cloth, GarmentError, GarmentSpec};
use crate::sim::params::{Integrator, ParamError, SimParams};
use crate::sim::self_contact::{LayerContact, LayerLaw, SelfContact, SelfContactLaw};
use crate::sim::simd::{Isa, Lanes};
use crate::sim::solver::{SolverHost, SolverView, SubstepSolver};
pub(crate) use crate::sim::state::Forces;
pub use crate::sim::state::{State, ABSURD_POSITION};
use crate::sim::team::{Chunks, Team};
use crate::sim::{carry, fast_implicit, implicit, projection, stability, Real};
use crate::skeleton::Pose;

/// Particles per broad-phase tile (consecutive indices: neighbouring particles of a row).
pub const TILE: usize = forces::TILE;

/// Fewest particles a force-evaluation thread gets: below this a fork–join (a few µs) costs more
/// than the thread saves (a 64² evaluation takes ≈50 µs on one core; README § Speed).
pub const MIN_PARTICLES_PER_THREAD: usize = 4096;

/// Longest time between two layer passes (`self_contact::LayerContact`), s: the penalty
/// contact keeps the layers apart in between; the pass also runs at every frame's end.
pub const LAYER_PASS_INTERVAL: Real = 1.0 / 240.0;

/// Errors building or reconfiguring a simulation.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SimError {
    /// Bad garment.
    #[error(transparent)]
    Garment(#[from] GarmentError),
    /// Bad parameter.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A pose with non-finite joints.
    #[error("pose has a non-finite joint ({0})")]
    BadPose(&'static str),
}

/// What one frame did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameReport {
    /// Substeps taken.
    pub substeps: usize,
    /// Substep length, s.
    pub dt: Real,
    /// Capsules in the body.
    pub capsules_total: usize,
    /// Capsules that could reach the garment this frame.
    pub capsules_active: usize,
    /// Particle–capsule pairs tested (summed over force evaluations).
    pub pairs_tested: u64,
    /// Particle–capsule pairs the broad phase skipped.
    pub pairs_culled: u64,
    /// Deepest penetration into the body during the frame, m.
    pub max_penetration: Real,
    /// True when the frame was rolled back.
    pub rolled_back: bool,
    /// True when the frame hit `max_substeps` (the frame gap was too long to cover).
    pub substeps_capped: bool,
    /// Particle projections out of the body (summed over substeps; `sim::projection`).
    pub projected: u32,
    /// Projected particles left inside an arm, pinched against the body (summed over substeps).
    pub pinched: u32,
    /// Particle pairs the self-collision pass tested (summed over force evaluations).
    pub self_pairs_tested: u64,
    /// Particle pairs in self contact (summed over force evaluations).
    pub self_contacts: u64,
    /// Rebuilds of the self-collision pair list.
    pub self_list_rebuilds: u64,
    /// Refreshes of the self-collision near list (from the pair list).
    pub self_list_refreshes: u64,
    /// Close pairs that did not fit in the self-collision pair list (should stay 0).
    pub self_pairs_overflow: u64,
    /// Particles the layer pass moved back to their side of a neighbouring layer.
    pub layer_corrections: u64,
    /// Of those, particles that had crossed (were on the wrong side).
    pub layer_crossings: u64,
}

/// Running totals.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    /// Frames stepped.
    pub frames: u64,
    /// Substeps stepped.
    pub substeps: u64,
    /// Non-finite (or absurd) states caught and rolled back.
    pub non_finite_events: u64,
    /// Times the cloth was put back on the body.
    pub resets: u64,
}

/// The cloth simulation.
pub struct Simulation {
    cloth: Cloth,
    body: BodyModel,
    obstacles: Vec<Capsule>,
    params: SimParams,
    pub(crate) state: State,
    base: State,
    acc: State,
    snapshot: State,
    pub(crate) forces: Forces,
    pub(crate) mass: Lanes,
    mass_scale: Vec<Real>,
    pub(crate) inv_mass: Lanes,
    contact_damping: Lanes,
    m_over_dt: Lanes,
    pub(crate) penetration: Lanes,
    /// Deepest penetration at the last force evaluation, when the projection uses it
    /// (`fresh_pen`; folded into `penetration` after each substep).
    substep_pen: Lanes,
    /// FB Euler with projection: the sweep writes `substep_pen` (`projection::Fresh`).
    pub(crate) fresh_pen: bool,
    /// Farthest any active capsule's surface moves in the frame (ends plus radii), m.
    body_travel: Real,
    pin_idx: Vec<usize>,
    pin_local: Vec<[Real; 3]>,
    pin_from: Vec<[Real; 3]>,
    pin_to: Vec<[Real; 3]>,
    caps_prev: Vec<Capsule>,
    caps_next: Vec<Capsule>,
    cap_active: Vec<bool>,
    cap_outer: Vec<bool>,
    pub(crate) cap_frames: Vec<CapsuleFrame>,
    pub(crate) cap_vel: Vec<([Real; 3], [Real; 3])>,
    cap_aabb: Vec<([Real; 3], [Real; 3])>,
    caps_set: CapsuleSet,
    /// The frame fraction the capsules were last placed at in this frame and the factor of
    /// their velocities (`None`: not yet), so that the projection's placement at a substep's
    /// end serves the next substep's start.
    caps_placed: Option<(Real, Real)>,
    /// The garment's springs as the sweep runs them (`k` and `c` copied from the cloth in
    /// `apply_params`).
    sweep: forces::SweepSprings,
    /// Particles per force-evaluation block (whole tiles).
    block_len: usize,
    /// Spring scratch of each block.
    block_scratch: Vec<Lanes>,
    /// Pair counts of each block's last sweep.
    block_counts: Vec<forces::Counts>,
    /// Threads for the blocks (one per block; `sim::team`).
    team: Team,
    /// The trunk and leg capsules' motions of a carry (`carry_to`; kept, so a carry allocates
    /// once).
    carry_caps: Vec<carry::CapsuleCarry>,
    /// Fewest particles per block ([`MIN_PARTICLES_PER_THREAD`]; smaller in tests).
    min_block: usize,
    pub(crate) isa: Isa,
    pub(crate) implicit: implicit::Workspace,
    self_contact: SelfContact,
    self_on: bool,
    layer_contact: LayerContact,
    /// Time since the last layer pass, s.
    layer_since: Real,
    layer_pass: bool,
    pub(crate) fast: fast_implicit::FastImplicit,
    /// Block descent for implicit_euler's substeps, when a study switches it on.
    pub(crate) descent: crate::sim::descent::BlockDescent,
    pose: Pose,
    target: Pose,
    time: f64,
    dt_stable: Real,
    bound: stability::Bound,
    consecutive_bad: u32,
    stats: Stats,
    report: FrameReport,
}

/// Farthest an active capsule's surface moves from `prev` to `next`: its farthest end plus its
/// largest radius change (a bound on how far the distance to it changes at any point).
fn body_travel(prev: &[Capsule], next: &[Capsule], active: &[bool]) -> Real {
    let d = |a: [Real; 3], b: [Real; 3]| {
        ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt()
    };
    let mut travel: Real = 0.0;
    for c in 0..next.len() {
        if active[c] {
            let (p, q) = (prev[c], next[c]);
            let ends = d(p.a, q.a).max(d(p.b, q.b));
            let radii = (q.ra - p.ra).abs().max((q.rb - p.rb).abs());
            travel = travel.max(ends + radii);
        }
    }
    travel
}

/// The sweep of every block on `team`, block `b` of `bl` particles into its part of the outputs
/// `(f, pen)`, its scratch and its counts; returns the summed counts.
fn sweep_on_team(
    (team, isa, bl): (&Team, Isa, usize),
    job: &forces::Job<'_>,
    (f, pen): (&mut Forces, &mut [Real]),
    scratch: &mut [Lanes],
    counts: &mut [forces::Counts],
) -> forces::Counts {
    let blocks = scratch.len();
    let (fx, fy, fz) = (
        Chunks::new(&mut f.fx, bl),
        Chunks::new(&mut f.fy, bl),
        Chunks::new(&mut f.fz, bl),
    );
    let pen = Chunks::new(pen, bl);
    let (scratch_of, counts_of) = (Chunks::new(scratch, 1), Chunks::new(counts, 1));
    team.run(blocks, &|b| {
        // SAFETY: the team runs each block b once per round.
        let mut out = unsafe {
            forces::Block {
                lo: b * bl,
                fx: fx.take(b),
                fy: fy.take(b),
                fz: fz.take(b),
                pen: pen.take(b),
                scratch: &mut scratch_of.take(b)[0],
            }
        };
        let c = forces::sweep(isa, job, &mut out);
        // SAFETY: as above.
        unsafe { counts_of.take(b)[0] = c };
    });
    counts
        .iter()
        .fold(forces::Counts::default(), |a, b| forces::Counts {
            tested: a.tested + b.tested,
            culled: a.culled + b.culled,
        })
}

fn lerp3(a: [Real; 3], b: [Real; 3], t: Real) -> [Real; 3] {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

/// Body capsules of `pose` followed by the static obstacles.
fn fill_capsules(
    body: &BodyModel,
    obstacles: &[Capsule],
    pose: &Pose,
    (params, cloth): (&SimParams, &Cloth),
    outer: &[bool],
    out: &mut [Capsule],
) {
    let nb = body.capsule_count();
    body.capsules_into(pose, params.collision.radius_scale, &mut out[..nb]);
    if params.collision.projection {
        // Arms resting on the body leave room for the cloth (see `separate_outer`).
        crate::sim::body::separate_outer(&mut out[..nb], &outer[..nb], arm_room(cloth, params));
    }
    out[nb..].copy_from_slice(obstacles);
}

/// The room an arm resting on the body leaves for the cloth under it ([`separate_outer`]), m:
/// the contact skin on both sides of the cloth, and for a layered garment with self-collision
/// the thickness of its stack, `layers − 1` times `cloth.self_distance` (the distance the
/// self-contact keeps between neighbouring layers). With the room of one layer, a hand on the
/// hip presses three layers into it between two position-level contacts that no penalty can
/// resist, and the middle one is pushed through (README "Three layers").
///
/// [`separate_outer`]: crate::sim::body::separate_outer
pub fn arm_room(cloth: &Cloth, params: &SimParams) -> Real {
    let skin = 2.0 * params.collision.thickness;
    let layered = cloth.layer_gap.is_some() && params.cloth.self_collision.enabled_for(cloth);
    if layered {
        skin + (cloth.pieces - 1) as Real * params.cloth.self_distance
    } else {
        skin
    }
}

/// Layers closer than the self-contact distance would start pressed into each other, and cells
/// wider than it would let one layer slip through the other (checked before a garment is built
/// by whoever must refuse it: `Simulation::new`, the node's driver).
pub fn check_layer_gap(cloth: &Cloth, p: &SimParams) -> Result<(), SimError> {
    match cloth.layer_gap {
        Some(gap) if p.cloth.self_collision.enabled_for(cloth) && gap < p.cloth.self_distance => {
            Err(SimError::Param(ParamError {
                name: "cloth.self_distance",
                value: p.cloth.self_distance.to_string(),
                allowed: "at most garment.layer_spacing (layers closer than the self-contact \
                          distance would start pressed into each other)",
            }))
        }
        _ if p.cloth.self_collision.enabled_for(cloth) => {
            crate::sim::self_contact::check_cells(cloth, p.cloth.self_distance)
                .map_err(|e| SimError::Garment(GarmentError::Invalid(e)))
        }
        _ => Ok(()),
    }
}

fn pose_is_finite(p: &Pose) -> bool {
    p.positions.iter().flatten().all(|v| v.is_finite())
}

impl Simulation {
    /// Build a garment on a body in `pose`, placed at rest on it.
    pub fn new(
        garment: &GarmentSpec,
        body: BodyModel,
        params: SimParams,
        pose: &Pose,
    ) -> Result<Self, SimError> {
        params.validate()?;
        if !pose_is_finite(pose) {
            return Err(SimError::BadPose("initial pose"));
        }
        let cloth = Cloth::build(garment)?;
        check_layer_gap(&cloth, &params)?;
        let n = cloth.len();
        let nc = body.capsule_count();
        let pin_idx: Vec<usize> = (0..n).filter(|&i| cloth.pinned[i]).collect();
        let pin_local = pin_idx.iter().map(|&i| cloth.rest[i]).collect();
        let np = pin_idx.len();
        let empty_caps = vec![Capsule::uniform([0.0; 3], [0.0; 3], 0.0); nc];
        let mut sim = Simulation {
            state: State::new(n),
            base: State::new(n),
            acc: State::new(n),
            snapshot: State::new(n),
            forces: Forces::new(n),
            mass: Lanes::zeros(n),
            mass_scale: vec![1.0; n],
            inv_mass: Lanes::zeros(n),
            contact_damping: Lanes::zeros(n),
            m_over_dt: Lanes::zeros(n),
            penetration: Lanes::zeros(n),
            substep_pen: Lanes::zeros(n),
            fresh_pen: false,
            body_travel: 0.0,
            pin_idx,
            pin_local,
            pin_from: vec![[0.0; 3]; np],
            pin_to: vec![[0.0; 3]; np],
            caps_prev: empty_caps.clone(),
            caps_next: empty_caps,
            cap_active: vec![true; nc],
            cap_outer: body.capsule_outer(),
            cap_frames: vec![Capsule::uniform([0.0; 3], [0.0; 3], 0.0).frame(); nc],
            cap_vel: vec![([0.0; 3], [0.0; 3]); nc],
            cap_aabb: vec![([0.0; 3], [0.0; 3]); nc],
            caps_set: CapsuleSet::default(),
            caps_placed: None,
            sweep: forces::SweepSprings::default(),
            block_len: n.max(1),
            block_scratch: Vec::new(),
            block_counts: Vec::new(),
            team: Team::default(),
            carry_caps: Vec::new(),
            min_block: MIN_PARTICLES_PER_THREAD,
            isa: Isa::detect(),
            implicit: implicit::Workspace::new(n),
            self_contact: SelfContact::new(&cloth),
            self_on: false,
            layer_contact: LayerContact::new(&cloth),
            layer_since: 0.0,
            layer_pass: false,
            fast: fast_implicit::FastImplicit::default(),
            descent: Default::default(),
            cloth,
            body,
            obstacles: Vec::new(),
            params,
            pose: pose.clone(),
            target: pose.clone(),
            time: pose.time,
            dt_stable: 0.0,
            bound: stability::Bound::default(),
            consecutive_bad: 0,
            stats: Stats::default(),
            report: FrameReport::default(),
        };
        sim.prepare_new(pose);
        Ok(sim)
    }

    /// What a new simulation sizes from its cloth, then its parameters and its place on the
    /// body (not counted as a reset).
    fn prepare_new(&mut self, pose: &Pose) {
        self.implicit.prepare(&self.cloth.springs);
        self.caps_set.reserve(self.caps_next.len());
        self.sweep = forces::SweepSprings::new(&self.cloth.springs);
        self.apply_params();
        self.reset_on_body(pose);
        self.stats.resets = 0;
    }

    /// Turn the layer pass (`self_contact::LayerContact`, with self-collision on a layered
    /// tube) on. Off by default: with self-collision no particle goes through the other layer
    /// on the demo or the CMU clips (winding number), so it has nothing to undo there, and on
    /// the salsa it caused a few passages itself (see README "Self-collision").
    #[doc(hidden)]
    pub fn set_layer_pass(&mut self, on: bool) {
        self.layer_pass = on;
    }

    /// Number of particles.
    pub fn particle_count(&self) -> usize {
        self.cloth.len()
    }

    /// The garment's topology.
    pub fn cloth(&self) -> &Cloth {
        &self.cloth
    }

    /// The body model.
    pub fn body(&self) -> &BodyModel {
        &self.body
    }

    /// Current parameters.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// Current state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Particle masses, kg (0 for pinned).
    pub fn masses(&self) -> &[Real] {
        &self.mass
    }

    /// Deepest penetration of each particle in the last frame, m.
    pub fn penetration(&self) -> &[Real] {
        &self.penetration
    }

    /// The capsules at the current pose.
    pub fn capsules(&self) -> &[Capsule] {
        &self.caps_next
    }

    /// Which capsules were active in the last frame.
    pub fn active_capsules(&self) -> &[bool] {
        &self.cap_active
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The body pose the cloth is on.
    pub fn pose(&self) -> &Pose {
        &self.pose
    }

    /// Running totals.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// The last frame's report.
    pub fn last_report(&self) -> FrameReport {
        self.report
    }

    /// The stability bound of the current parameters.
    pub fn stability(&self) -> stability::Bound {
        self.bound
    }

    /// The substep that `sim.dt` resolves to: the fixed value, or the automatic one.
    pub fn substep_dt(&self) -> Real {
        if self.params.dt > 0.0 {
            self.params.dt
        } else {
            self.dt_stable
        }
    }

    /// Replace the parameters (validated first: a rejected set changes nothing). Stiffness,
    /// masses and the automatic substep are recomputed; the cloth's state is kept.
    pub fn set_params(&mut self, params: SimParams) -> Result<(), SimError> {
        params.validate()?;
        check_layer_gap(&self.cloth, &params)?;
        self.params = params;
        self.apply_params();
        Ok(())
    }

    /// Scale each particle's mass (studies of mass ratios; 1 = its share of `cloth.mass` by
    /// area). Non-finite or non-positive scales are refused.
    pub fn set_mass_scale(&mut self, scale: &[Real]) -> Result<(), SimError> {
        if scale.len() != self.mass_scale.len() || scale.iter().any(|s| !s.is_finite() || *s <= 0.0)
        {
            return Err(SimError::Param(ParamError {
                name: "mass_scale",
                value: format!("{} values", scale.len()),
                allowed: "one finite positive scale per particle",
            }));
        }
        self.mass_scale.copy_from_slice(scale);
        self.apply_params();
        Ok(())
    }

    /// Replace the body model (capsule buffers are rebuilt; call between frames).
    pub fn set_body(&mut self, body: BodyModel) {
        self.body = body;
        self.resize_capsules();
    }

    /// Static capsules in the world besides the body (obstacles, benchmark scenes).
    pub fn set_obstacles(&mut self, obstacles: &[Capsule]) {
        self.obstacles = obstacles.to_vec();
        self.resize_capsules();
        self.caps_prev.copy_from_slice(&self.caps_next);
    }

    fn resize_capsules(&mut self) {
        let nc = self.body.capsule_count() + self.obstacles.len();
        let empty = Capsule::uniform([0.0; 3], [0.0; 3], 0.0);
        self.caps_prev = vec![empty; nc];
        self.caps_next = vec![empty; nc];
        self.cap_active = vec![true; nc];
        self.cap_outer = self.body.capsule_outer();
        self.cap_outer.resize(nc, false);
        self.cap_frames = vec![empty.frame(); nc];
        self.cap_vel = vec![([0.0; 3], [0.0; 3]); nc];
        self.cap_aabb = vec![([0.0; 3], [0.0; 3]); nc];
        self.caps_set = CapsuleSet::default();
        self.caps_set.reserve(nc);
        self.place_body();
        self.apply_params();
    }

    fn apply_params(&mut self) {
        self.caps_placed = None;
        self.fresh_pen =
            self.params.collision.projection && self.params.integrator == Integrator::FbEuler;
        self.self_on = self.params.cloth.self_collision.enabled_for(&self.cloth);
        let p = &self.params;
        let total_area = self.cloth.total_area().max(1e-12);
        for i in 0..self.cloth.len() {
            let m = p.cloth.mass * self.cloth.area[i] / total_area * self.mass_scale[i];
            let pinned = self.cloth.pinned[i];
            self.mass[i] = if pinned { 0.0 } else { m };
            self.inv_mass[i] = if pinned || m <= 0.0 { 0.0 } else { 1.0 / m };
            self.contact_damping[i] =
                2.0 * p.collision.damping * (p.collision.stiffness * m).sqrt();
        }
        let c = &p.cloth;
        self.cloth.springs.set_stiffness(
            [c.stretch_stiffness, c.shear_stiffness, c.bend_stiffness],
            c.damping,
            &self.mass,
        );
        self.sweep.set_constants(&self.cloth.springs);
        self.bound = stability::per_particle_bound(
            &self.cloth,
            &self.mass,
            &self.contact_damping,
            &self.params,
        );
        self.dt_stable = self.bound.dt_for(self.params.integrator) * self.params.safety;
        self.prepare_fast_implicit();
        self.fill_own_capsules();
        self.plan_blocks();
    }

    /// The fast implicit solver's topology (built when the integrator is chosen or the capsule
    /// count changes) and a refactorization on the next step. A failed analysis is kept in the
    /// solver, which then falls back to `implicit_euler`.
    fn prepare_fast_implicit(&mut self) {
        if self.params.integrator != Integrator::FastImplicit {
            return;
        }
        let nc = self.caps_next.len();
        if !self.fast.is_built_for(self.cloth.len(), nc) {
            self.fast.build_or_fail(&self.cloth, nc);
        }
        self.fast.invalidate();
    }

    /// The fixed `sim.dt` this simulation runs at when its integrator cannot carry it (a
    /// stiffness, mass or garment change after the substep was set).
    pub fn fixed_dt_problem(&self) -> Option<stability::UnstableDt> {
        stability::check_dt(&self.bound, &self.params).err()
    }

    /// Let block descent (`sim::descent`, a study) carry implicit_euler's substeps instead of
    /// Newton–CG, or hand them back with `None`; it acts only while the integrator is
    /// implicit_euler. Its counters start over.
    pub(crate) fn set_block_descent(&mut self, config: Option<crate::sim::descent::DescentConfig>) {
        self.descent.config = config;
        self.descent.stats = Default::default();
        self.descent.size(self.cloth.len());
    }

    /// Block descent's counters.
    pub(crate) fn descent_stats(&self) -> crate::sim::descent::DescentStats {
        self.descent.stats
    }

    /// The fast implicit solver's counters.
    pub fn solver_stats(&self) -> fast_implicit::SolverStats {
        self.fast.stats
    }

    /// implicit_euler's conjugate-gradient counters (its own substeps and fast_implicit's
    /// fallbacks).
    pub fn implicit_stats(&self) -> implicit::CgStats {
        self.implicit.stats
    }

    /// Put the cloth back on the body at `pose`: rest shape in the anchor frame, at rest, pushed
    /// out of any capsule it starts inside.
    pub fn reset_on_body(&mut self, pose: &Pose) {
        if !pose_is_finite(pose) {
            return;
        }
        self.pose.clone_from(pose);
        self.reset_on_own_pose();
    }

    /// Carry the cloth with the body from the current pose to `pose`, which becomes the current
    /// one, and place the body there. Positions and velocities move and turn with the anchor
    /// (the pelvis frame); a free particle within [`carry::CARRY_REACH`] of a trunk or leg
    /// capsule also goes with the nearest one (blended by distance), and one the pelvis's motion
    /// would leave inside a capsule goes with that capsule (a limb that moved during the gap
    /// pushed it along). After frames were skipped (a node that cannot keep up, or paused) the
    /// next frame then starts from where the dancer is, instead of sweeping the body through
    /// the whole gap in one frame, and fast_implicit's contacts change little. A non-finite
    /// pose changes nothing.
    pub fn carry_to(&mut self, pose: &Pose) {
        if !pose_is_finite(pose) {
            return;
        }
        let (f0, f1) = (self.anchor_frame(&self.pose), self.anchor_frame(pose));
        let local = |v: [Real; 3]| f0.axes.map(|a| a[0] * v[0] + a[1] * v[1] + a[2] * v[2]);
        // The capsules at the old pose (`caps_next` until now) and at the new one.
        self.caps_prev.copy_from_slice(&self.caps_next);
        self.pose.clone_from(pose);
        self.time = pose.time;
        self.fill_own_capsules();
        let turn = carry::pelvis_turn(&f0, &f1);
        let nb = self.body.capsule_count();
        // The trunk and leg capsules' motions.
        let caps = &mut self.carry_caps;
        caps.clear();
        caps.extend((0..nb).filter(|&c| !self.cap_outer[c]).filter_map(|c| {
            carry::CapsuleCarry::new(&self.caps_prev[c], &self.caps_next[c], &turn)
        }));
        let skin = self.params.collision.thickness;
        let s = &mut self.state;
        for i in 0..self.cloth.len() {
            let p = [s.x[i], s.y[i], s.z[i]];
            let o = f0.origin;
            let x = f1.apply(local([p[0] - o[0], p[1] - o[1], p[2] - o[2]]));
            // Pins follow the anchor only.
            [s.x[i], s.y[i], s.z[i]] = if self.cloth.pinned[i] {
                x
            } else {
                carry::with_capsules(p, x, caps, skin)
            };
            let v = f1.turn(local([s.vx[i], s.vy[i], s.vz[i]]));
            [s.vx[i], s.vy[i], s.vz[i]] = v;
        }
        self.stand_still();
        self.snapshot.copy_from(&self.state);
    }

    /// The capsules at `self.pose`, standing still (the start and end of the next frame alike).
    fn place_body(&mut self) {
        self.fill_own_capsules();
        self.stand_still();
    }

    /// `caps_next` at `self.pose`.
    fn fill_own_capsules(&mut self) {
        fill_capsules(
            &self.body,
            &self.obstacles,
            &self.pose,
            (&self.params, &self.cloth),
            &self.cap_outer,
            &mut self.caps_next,
        );
    }

    /// The next frame starts with the body where `caps_next` has it, not moving.
    fn stand_still(&mut self) {
        self.caps_prev.copy_from_slice(&self.caps_next);
        self.caps_placed = None;
    }

    /// `reset_on_body` at `self.pose` (a rollback's reset uses it as it is: no copy).
    fn reset_on_own_pose(&mut self) {
        let frame = self.anchor_frame(&self.pose);
        for i in 0..self.cloth.len() {
            let p = frame.apply(self.cloth.rest[i]);
            self.state.x[i] = p[0];
            self.state.y[i] = p[1];
            self.state.z[i] = p[2];
        }
        for v in [&mut self.state.vx, &mut self.state.vy, &mut self.state.vz] {
            v.iter_mut().for_each(|v| *v = 0.0);
        }
        self.time = self.pose.time;
        self.place_body();
        self.push_out_of_body();
        let s = &mut self.state;
        self.cloth
            .separate_layers(&frame, [&mut s.x, &mut s.y, &mut s.z]);
        self.snapshot.copy_from(&self.state);
        self.consecutive_bad = 0;
        self.stats.resets += 1;
    }

    /// Project free particles that start inside a capsule onto its surface (a few passes, as
    /// capsules overlap at joints).
    fn push_out_of_body(&mut self) {
        let skin = self.params.collision.thickness;
        for _ in 0..4 {
            let mut moved = false;
            for c in &self.caps_next {
                let f = c.frame();
                for i in 0..self.cloth.len() {
                    if self.cloth.pinned[i] {
                        continue;
                    }
                    let p = [self.state.x[i], self.state.y[i], self.state.z[i]];
                    let k = crate::sim::contact::point_capsule(&f, p);
                    let d = k.distance - skin;
                    if d < 0.0 {
                        self.state.x[i] -= d * k.normal[0];
                        self.state.y[i] -= d * k.normal[1];
                        self.state.z[i] -= d * k.normal[2];
                        moved = true;
                    }
                }
            }
            if !moved {
                break;
            }
        }
    }

    fn anchor_frame(&self, pose: &Pose) -> Frame {
        match self.cloth.anchor {
            Anchor::World => Frame::WORLD,
            Anchor::Pelvis => Frame::pelvis(pose),
        }
    }

    /// Advance one frame of length `frame_dt` seconds while the body moves from the current pose
    /// to `target`. A non-finite target is refused (nothing changes).
    pub fn step_frame(&mut self, target: &Pose, frame_dt: f64) -> Result<FrameReport, SimError> {
        if !pose_is_finite(target) {
            return Err(SimError::BadPose("target pose"));
        }
        let frame_dt = if frame_dt.is_finite() && frame_dt > 0.0 {
            frame_dt
        } else {
            0.0
        };
        self.target.clone_from(target);
        self.report = FrameReport {
            capsules_total: self.caps_next.len(),
            ..Default::default()
        };
        self.caps_prev.copy_from_slice(&self.caps_next);
        fill_capsules(
            &self.body,
            &self.obstacles,
            target,
            (&self.params, &self.cloth),
            &self.cap_outer,
            &mut self.caps_next,
        );
        // Pins: start and end of the frame in world.
        let (f0, f1) = (self.anchor_frame(&self.pose), self.anchor_frame(target));
        for k in 0..self.pin_idx.len() {
            self.pin_from[k] = f0.apply(self.pin_local[k]);
            self.pin_to[k] = f1.apply(self.pin_local[k]);
        }
        self.arms_off_waistband();
        self.cull_capsules(frame_dt as Real);
        self.caps_placed = None;
        self.penetration.iter_mut().for_each(|p| *p = 0.0);

        let (n, h) = self.substep_count(frame_dt);
        for i in 0..self.cloth.len() {
            self.m_over_dt[i] = if h > 0.0 { self.mass[i] / h } else { 0.0 };
        }
        for s in 0..n {
            let (t0, t1) = (s as Real / n as Real, (s + 1) as Real / n as Real);
            self.substep(h, t0, t1);
        }
        self.time += frame_dt;
        self.pose.clone_from(target);
        self.pose.time = target.time;
        self.stats.frames += 1;
        self.stats.substeps += n as u64;
        self.keep_or_roll_back();
        self.report.max_penetration = self.penetration.iter().copied().fold(0.0, Real::max);
        Ok(self.report)
    }

    /// The frame's substeps and their length (reported): from the stability bound, or for
    /// fast_implicit with automatic dt from how fast the limbs move; capped at max_substeps.
    fn substep_count(&mut self, frame_dt: f64) -> (usize, Real) {
        let dt = self.substep_dt() as f64;
        let mut n = if self.params.integrator == Integrator::FastImplicit && self.params.dt == 0.0 {
            fast_implicit::substeps_for(
                frame_dt,
                &self.caps_prev,
                &self.caps_next,
                &self.cap_active,
            )
        } else if frame_dt > 0.0 {
            (frame_dt / dt).ceil() as usize
        } else {
            0
        };
        if n > self.params.max_substeps {
            n = self.params.max_substeps;
            self.report.substeps_capped = true;
        }
        let h = if n > 0 {
            (frame_dt / n as f64) as Real
        } else {
            0.0
        };
        self.report.substeps = n;
        self.report.dt = h;
        (n, h)
    }

    /// After a frame: a state gone non-finite is rolled back to the last good one (at rest;
    /// after 3 in a row the cloth is reset onto the body), else it becomes the last good one.
    fn keep_or_roll_back(&mut self) {
        if !self.state.is_sane() {
            self.state.copy_from(&self.snapshot);
            for v in [&mut self.state.vx, &mut self.state.vy, &mut self.state.vz] {
                v.iter_mut().for_each(|v| *v = 0.0);
            }
            self.stats.non_finite_events += 1;
            self.report.rolled_back = true;
            self.consecutive_bad += 1;
            if self.consecutive_bad >= 3 {
                // `self.pose` is the frame's target, finite (checked on entry).
                self.reset_on_own_pose();
            }
        } else {
            self.consecutive_bad = 0;
            // The last good state, for the next rollback.
            self.snapshot.copy_from(&self.state);
        }
    }

    /// Scene-level culling: a capsule is left out for the frame when its swept box cannot meet
    /// the cloth's box grown by how far any particle can travel in the frame (its speed, plus
    /// the pins' travel, plus the contact skin). Conservative: culled capsules could not have
    /// touched, so the result is unchanged.
    fn cull_capsules(&mut self, frame_dt: Real) {
        let s = &self.state;
        let mut lo = [Real::INFINITY; 3];
        let mut hi = [Real::NEG_INFINITY; 3];
        let mut vmax2: Real = 0.0;
        for i in 0..s.x.len() {
            let p = [s.x[i], s.y[i], s.z[i]];
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
            vmax2 = vmax2.max(s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i] + s.vz[i] * s.vz[i]);
        }
        let mut pin_travel: Real = 0.0;
        for k in 0..self.pin_idx.len() {
            let (a, b) = (self.pin_from[k], self.pin_to[k]);
            pin_travel = pin_travel.max(
                ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt(),
            );
        }
        // Free fall from rest plus the fastest particle plus the pins dragging the cloth.
        let g = self.params.gravity;
        let gmag = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        let margin = 2.0
            * (vmax2.sqrt() * frame_dt + 0.5 * gmag * frame_dt * frame_dt + pin_travel)
            + self.params.collision.thickness
            + 0.01;
        let mut active = 0;
        for c in 0..self.caps_next.len() {
            let on = if self.params.cull_capsules {
                let (a0, a1) = self.caps_prev[c].aabb(0.0);
                let (b0, b1) = self.caps_next[c].aabb(0.0);
                (0..3).all(|k| {
                    a0[k].min(b0[k]) <= hi[k] + margin && a1[k].max(b1[k]) >= lo[k] - margin
                })
            } else {
                true
            };
            self.cap_active[c] = on;
            active += on as usize;
        }
        self.body_travel = body_travel(&self.caps_prev, &self.caps_next, &self.cap_active);
        self.report.capsules_active = active;
    }

    /// Capsules and their end velocities at fraction `t` of the frame (h = substep length).
    /// Only the frame's active capsules are placed (the others take no part).
    ///
    /// The next substep starts where the projection placed the capsules at the last one's end,
    /// but its `frame_fraction_per_substep` may differ in the last bit: then only the
    /// velocities are redone (a capsule's frame costs far more).
    fn place_capsules(&mut self, t: Real, h: Real, frame_fraction_per_substep: Real) {
        let inv = if h > 0.0 {
            frame_fraction_per_substep / h
        } else {
            0.0
        };
        match self.caps_placed {
            Some((at, f)) if at == t => {
                if f != inv {
                    self.capsule_velocities(inv);
                }
            }
            _ => self.place_capsules_at(t, inv),
        }
        self.caps_placed = Some((t, inv));
    }

    /// End velocity of capsule `c`: its ends' displacement over the frame times `inv`.
    fn capsule_velocity(&self, c: usize, inv: Real) -> ([Real; 3], [Real; 3]) {
        let (p, q) = (self.caps_prev[c], self.caps_next[c]);
        (
            [0, 1, 2].map(|k| (q.a[k] - p.a[k]) * inv),
            [0, 1, 2].map(|k| (q.b[k] - p.b[k]) * inv),
        )
    }

    /// The placed capsules' velocities with the factor `inv`, in place.
    fn capsule_velocities(&mut self, inv: Real) {
        for k in 0..self.caps_set.len() {
            let c = self.caps_set.index[k];
            let v = self.capsule_velocity(c, inv);
            self.cap_vel[c] = v;
            self.caps_set.vel[k] = v;
        }
    }

    /// [`Self::place_capsules`] from scratch.
    fn place_capsules_at(&mut self, t: Real, inv: Real) {
        let thick = self.params.collision.thickness;
        self.caps_set.clear();
        for c in 0..self.caps_next.len() {
            if !self.cap_active[c] {
                continue;
            }
            let (p, q) = (self.caps_prev[c], self.caps_next[c]);
            let cap = Capsule {
                a: lerp3(p.a, q.a, t),
                b: lerp3(p.b, q.b, t),
                ra: p.ra + (q.ra - p.ra) * t,
                rb: p.rb + (q.rb - p.rb) * t,
            };
            self.cap_frames[c] = cap.frame();
            self.cap_vel[c] = self.capsule_velocity(c, inv);
            self.cap_aabb[c] = cap.aabb(thick);
            self.caps_set
                .push(c, self.cap_frames[c], self.cap_vel[c], self.cap_aabb[c]);
        }
        self.caps_set.seal();
    }

    /// Set pinned particles to their place at frame fraction `t`, moving at velocity `v`.
    fn place_pins(&mut self, t: Real, h: Real, dtau: Real) {
        let inv = if h > 0.0 { dtau / h } else { 0.0 };
        for k in 0..self.pin_idx.len() {
            let i = self.pin_idx[k];
            let (a, b) = (self.pin_from[k], self.pin_to[k]);
            let p = lerp3(a, b, t);
            self.state.x[i] = p[0];
            self.state.y[i] = p[1];
            self.state.z[i] = p[2];
            self.state.vx[i] = (b[0] - a[0]) * inv;
            self.state.vy[i] = (b[1] - a[1]) * inv;
            self.state.vz[i] = (b[2] - a[2]) * inv;
        }
    }

    /// All forces at the current state and body placement, into `self.forces`.
    ///
    /// One sweep per block of whole tiles ([`forces`]); with several blocks they run on the
    /// team (`sim::team`), each writing only its own particles. The tube's seam springs run in the sweep as short
    /// families of large offset ([`forces::SweepSprings`]).
    pub(crate) fn evaluate_forces(&mut self, time: f64) {
        let p = &self.params;
        let w = &p.wind;
        let gust = w.strength
            * (std::f64::consts::TAU * w.frequency as f64 * time + w.phase as f64).sin() as Real;
        let s = &self.state;
        let families = &self.sweep.families;
        let job = forces::Job {
            state: s.view(),
            mass: &self.mass,
            area: &self.cloth.area,
            gravity: p.gravity,
            wind: [gust * w.direction.cos(), gust * w.direction.sin()],
            drag: p.cloth.air_drag,
            families,
            max_offset: self.sweep.max_offset(),
            caps: &self.caps_set,
            caps_total: self.cap_frames.len(),
            law: ContactLaw {
                stiffness: p.collision.stiffness,
                thickness: p.collision.thickness,
                friction: p.collision.friction,
            },
            damping: &self.contact_damping,
            m_over_dt: &self.m_over_dt,
            broad_phase: p.broad_phase,
        };
        let (isa, bl) = (self.isa, self.block_len);
        let f = &mut self.forces;
        let pen = if self.fresh_pen {
            self.substep_pen.iter_mut().for_each(|p| *p = 0.0);
            &mut self.substep_pen
        } else {
            &mut self.penetration
        };
        let blocks = self.block_scratch.len();
        let counts = if blocks == 1 {
            forces::sweep(
                isa,
                &job,
                &mut forces::Block {
                    lo: 0,
                    fx: &mut f.fx,
                    fy: &mut f.fy,
                    fz: &mut f.fz,
                    pen,
                    scratch: &mut self.block_scratch[0],
                },
            )
        } else {
            let scratch = &mut self.block_scratch;
            let on = (&self.team, isa, bl);
            sweep_on_team(on, &job, (f, pen), scratch, &mut self.block_counts)
        };
        self.report.pairs_tested += counts.tested;
        self.report.pairs_culled += counts.culled;
        if self.self_on {
            self.self_contact_forces();
        }
    }

    /// Particle–particle contact (`sim::self_contact`), added to `self.forces`.
    fn self_contact_forces(&mut self) {
        let law = SelfContactLaw {
            distance: self.params.cloth.self_distance,
            stiffness: self.params.collision.stiffness,
            damping: self.params.collision.damping,
        };
        let (s, f) = (&self.state, &mut self.forces);
        let count = self.self_contact.accumulate(
            &law,
            [&s.x, &s.y, &s.z],
            [&s.vx, &s.vy, &s.vz],
            &self.mass,
            [&mut f.fx, &mut f.fy, &mut f.fz],
        );
        self.report.self_pairs_tested += count.pairs_tested;
        self.report.self_contacts += count.contacts;
        self.report.self_list_rebuilds += count.rebuilds;
        self.report.self_list_refreshes += count.refreshes;
        self.report.self_pairs_overflow += count.overflow;
    }

    /// The FB Euler update of every particle from `self.forces`, block by block on the team
    /// (a second round: a block's sweep reads the state of its neighbour's last particles).
    fn fb_euler_update(&mut self, h: Real) {
        let (isa, bl) = (self.isa, self.block_len);
        let (f, im) = (&self.forces, &self.inv_mass[..]);
        let blocks = self.block_scratch.len();
        if blocks == 1 {
            forces::fb_euler(isa, self.state.view_mut(), [&f.fx, &f.fy, &f.fz], im, h);
            return;
        }
        let s = &mut self.state;
        let [x, y, z, vx, vy, vz] = [
            &mut s.x, &mut s.y, &mut s.z, &mut s.vx, &mut s.vy, &mut s.vz,
        ]
        .map(|a| Chunks::new(a, bl));
        let n = im.len();
        self.team.run(blocks, &|b| {
            let r = (b * bl).min(n)..((b + 1) * bl).min(n);
            // SAFETY: the team runs each block b once per round.
            let view = unsafe {
                crate::sim::springs::StateViewMut {
                    x: x.take(b),
                    y: y.take(b),
                    z: z.take(b),
                    vx: vx.take(b),
                    vy: vy.take(b),
                    vz: vz.take(b),
                }
            };
            let fr = [&f.fx[r.clone()], &f.fy[r.clone()], &f.fz[r.clone()]];
            forces::fb_euler(isa, view, fr, &im[r], h);
        });
    }

    /// Threads the force evaluation runs on: `sim.threads` (0 = one per core), but at least
    /// [`MIN_PARTICLES_PER_THREAD`] particles each.
    pub fn force_threads(&self) -> usize {
        self.block_scratch.len()
    }

    /// Blocks as small as `min_block` particles (tests of the block split).
    #[cfg(test)]
    pub(crate) fn set_min_block(&mut self, min_block: usize) {
        self.min_block = min_block.max(1);
        self.plan_blocks();
    }

    /// Split the particles into blocks for the thread count and size their scratch.
    fn plan_blocks(&mut self) {
        let n = self.cloth.len();
        let want = match self.params.threads {
            0 => std::thread::available_parallelism().map_or(1, |c| c.get()),
            t => t,
        };
        let threads = want.min(n / self.min_block).max(1);
        let tiles = n.div_ceil(TILE).max(1);
        let block_len = tiles.div_ceil(threads) * TILE;
        let blocks = n.div_ceil(block_len).max(1);
        let sw = &self.sweep;
        let len = forces::scratch_len(sw.families.len(), block_len, sw.max_offset());
        if block_len != self.block_len
            || self.block_scratch.len() != blocks
            || self.block_scratch.first().map(|s| s.len()) != Some(len)
        {
            self.block_len = block_len;
            self.block_scratch = vec![Lanes::zeros(len); blocks];
            self.block_counts = vec![forces::Counts::default(); blocks];
        }
        if self.team.threads() != blocks {
            self.team = Team::new(blocks);
        }
    }

    fn substep(&mut self, h: Real, t0: Real, t1: Real) {
        let dtau = t1 - t0;
        let time0 = self.time + (t0 as f64) * (self.report.substeps as f64 * h as f64);
        match self.params.integrator {
            Integrator::FbEuler => {
                self.place_capsules(t0, h, dtau);
                if t0 == 0.0 {
                    // Later substeps start where the last one placed the pins (t1 == next t0).
                    self.place_pins(t0, h, dtau);
                }
                self.evaluate_forces(time0);
                self.fb_euler_update(h);
                self.place_pins(t1, h, dtau);
            }
            Integrator::Euler => {
                self.place_capsules(t0, h, dtau);
                self.place_pins(t0, h, dtau);
                self.evaluate_forces(time0);
                let (s, f) = (&mut self.state, &self.forces);
                for i in 0..s.x.len() {
                    let im = self.inv_mass[i] * h;
                    s.x[i] += s.vx[i] * h;
                    s.y[i] += s.vy[i] * h;
                    s.z[i] += s.vz[i] * h;
                    s.vx[i] += f.fx[i] * im;
                    s.vy[i] += f.fy[i] * im;
                    s.vz[i] += f.fz[i] * im;
                }
                self.place_pins(t1, h, dtau);
            }
            Integrator::Rk4 => self.rk4(h, t0, t1, time0),
            Integrator::ImplicitEuler if self.descent.config.is_some() => {
                // The study's block descent (`sim::descent`) solves implicit_euler's equations.
                self.place_capsules(t1, h, dtau);
                self.place_pins(t1, h, dtau);
                self.solver_substep(|sim| &mut sim.descent, h, time0 + h as f64);
            }
            Integrator::ImplicitEuler => {
                self.place_capsules(t1, h, dtau);
                self.place_pins(t0, h, dtau);
                self.implicit_substep(h, time0 + h as f64);
                self.place_pins(t1, h, dtau);
            }
            Integrator::FastImplicit => {
                // Pins and capsules at the end of the substep: the solve is for that time.
                self.place_capsules(t1, h, dtau);
                self.place_pins(t1, h, dtau);
                self.solver_substep(|sim| &mut sim.fast, h, time0 + h as f64);
            }
        }
        if self.params.collision.projection {
            self.project_out_of_body(t1, h, dtau);
        }
        self.keep_layers_in_order(h, t1);
    }

    /// The layer pass (`self_contact::LayerContact`) with self-collision on, every
    /// [`LAYER_PASS_INTERVAL`] and at the end of every frame.
    fn keep_layers_in_order(&mut self, h: Real, t1: Real) {
        if !self.self_on || !self.layer_pass || !self.layer_contact.active() {
            return;
        }
        self.layer_since += h;
        if t1 < 1.0 && self.layer_since < LAYER_PASS_INTERVAL {
            return;
        }
        let law = LayerLaw {
            thickness: self.params.collision.thickness,
            friction: self.params.collision.friction,
            interval: self.layer_since,
            max_step: 0.5 * self.params.cloth.self_distance,
            max_move: self.params.cloth.self_distance,
        };
        self.layer_since = 0.0;
        let s = &mut self.state;
        let count = self.layer_contact.enforce(
            &law,
            &self.self_contact,
            [&mut s.x, &mut s.y, &mut s.z],
            [&mut s.vx, &mut s.vy, &mut s.vz],
            &self.inv_mass,
        );
        self.report.layer_corrections += count.corrected;
        self.report.layer_crossings += count.crossed;
    }

    /// Arms resting on the waistband leave room for it (with projection on): the pinned
    /// particles at the target pose push the arm capsules off by the contact skin plus a
    /// millimetre, so a pinned particle never sits inside an arm.
    fn arms_off_waistband(&mut self) {
        if !self.params.collision.projection {
            return;
        }
        let nb = self.body.capsule_count();
        crate::sim::body::separate_outer_from_points(
            &mut self.caps_next[..nb],
            &self.cap_outer[..nb],
            &self.pin_to,
            self.params.collision.thickness + 0.001,
        );
    }

    /// Position-level contact at the end of a substep (`sim::projection`).
    fn project_out_of_body(&mut self, t1: Real, h: Real, dtau: Real) {
        self.place_capsules(t1, h, dtau);
        let thickness = self.params.collision.thickness;
        let body = projection::ProjectionBody {
            frames: &self.cap_frames,
            velocities: &self.cap_vel,
            boxes: &self.cap_aabb,
            active: &self.cap_active,
            outer: &self.cap_outer,
            thickness,
            friction: self.params.collision.friction,
        };
        let fresh = if self.fresh_pen {
            for (p, &q) in self.penetration.iter_mut().zip(self.substep_pen.iter()) {
                *p = p.max(q);
            }
            Some(projection::Fresh {
                penetration: &self.substep_pen,
                reach: projection::Fresh::reach(thickness, self.body_travel * dtau),
                h,
            })
        } else {
            None
        };
        let candidates = projection::Candidates {
            penetration: &self.penetration,
            fresh,
        };
        let (im, state) = (&self.inv_mass, self.state.view_mut());
        let r = projection::project_out(self.isa, &body, &candidates, im, state);
        self.report.projected += r.moved;
        self.report.pinched += r.pinched;
    }

    /// Classical RK4 (the paper's eq. 5 with the forces and contacts of every stage).
    fn rk4(&mut self, h: Real, t0: Real, t1: Real, time0: f64) {
        let dtau = t1 - t0;
        let tm = 0.5 * (t0 + t1);
        self.place_pins(t0, h, dtau);
        self.base.copy_from(&self.state);
        let stages: [(Real, Real, Real); 4] = [
            (t0, 0.5, 1.0),
            (tm, 0.5, 2.0),
            (tm, 1.0, 2.0),
            (t1, 0.0, 1.0),
        ];
        for (k, &(tau, next_scale, weight)) in stages.iter().enumerate() {
            self.place_capsules(tau, h, dtau);
            if k > 0 {
                // Pins at the stage time.
                self.place_pins(tau, h, dtau);
            }
            let time = time0 + ((tau - t0) * h / dtau.max(1e-30)) as f64;
            self.evaluate_forces(time);
            let stage = forces::Rk4Stage {
                wh: weight * h / 6.0,
                first: k == 0,
                next: (k < 3).then_some(next_scale * h),
            };
            let (s, b, a, f) = (&mut self.state, &self.base, &mut self.acc, &self.forces);
            forces::rk4_stage(self.isa, s, b, a, f, &self.inv_mass, stage);
        }
        forces::rk4_finish(self.isa, &mut self.state, &self.base, &self.acc);
        self.place_pins(t1, h, dtau);
    }

    /// Total energy: kinetic + gravitational (zero at z = 0 along gravity) + elastic, J.
    pub fn energy(&self) -> Energy {
        let s = &self.state;
        let g = self.params.gravity;
        let mut kinetic = 0.0f64;
        let mut potential = 0.0f64;
        for i in 0..s.x.len() {
            let m = self.mass[i] as f64;
            kinetic += 0.5 * m * (s.vx[i] as f64).powi(2)
                + 0.5 * m * (s.vy[i] as f64).powi(2)
                + 0.5 * m * (s.vz[i] as f64).powi(2);
            potential -= m
                * (g[0] as f64 * s.x[i] as f64
                    + g[1] as f64 * s.y[i] as f64
                    + g[2] as f64 * s.z[i] as f64);
        }
        let elastic = self.cloth.springs.energy(&s.x, &s.y, &s.z);
        Energy {
            kinetic,
            gravitational: potential,
            elastic,
        }
    }

    /// Overwrite positions and velocities (studies and tests; lengths must match). The new
    /// state is not trusted as a rollback target until a frame has stepped it sanely.
    pub fn set_state(&mut self, state: &State) {
        self.state.copy_from(state);
        if !self.state.is_sane() {
            // Keep the previous good snapshot.
            return;
        }
        self.snapshot.copy_from(&self.state);
    }

    /// A solver's substep (capsules and pins already at the substep's end), its workspace lent
    /// to it for the substep. When it does not carry the substep, backward Euler by Newton–CG,
    /// with the contacts in its matrix, does, from the untouched start state.
    fn solver_substep<S: SubstepSolver>(
        &mut self,
        workspace: fn(&mut Simulation) -> &mut S,
        h: Real,
        time: f64,
    ) {
        let mut ws = std::mem::take(workspace(self));
        let solved = ws.substep(self, h, time);
        *workspace(self) = ws;
        if !solved {
            self.implicit_substep(h, time);
        }
    }

    /// One backward Euler substep by Newton–CG, its workspace lent to it for the substep.
    fn implicit_substep(&mut self, h: Real, time: f64) {
        let mut ws = std::mem::take(&mut self.implicit);
        ws.substep(self, h, time);
        self.implicit = ws;
    }
}

impl SolverHost for Simulation {
    fn evaluate_forces(&mut self, time: f64) {
        Simulation::evaluate_forces(self, time);
    }

    fn view(&mut self) -> SolverView<'_> {
        SolverView {
            params: &self.params,
            cloth: &self.cloth,
            mass: &self.mass,
            inv_mass: &self.inv_mass,
            state: &mut self.state,
            forces: &self.forces,
            cap_frames: &self.cap_frames,
            cap_vel: &self.cap_vel,
            active: &self.cap_active,
            penetration: &mut self.penetration,
            isa: self.isa,
        }
    }
}

/// Energy split, J.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energy {
    /// Kinetic.
    pub kinetic: f64,
    /// Gravitational.
    pub gravitational: f64,
    /// Elastic (springs).
    pub elastic: f64,
}

impl Energy {
    /// Sum.
    pub fn total(&self) -> f64 {
        self.kinetic + self.gravitational + self.elastic
    }
}
