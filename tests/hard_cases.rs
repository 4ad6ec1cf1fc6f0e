//! Hard cases for the engine: each must end finite, on the right side of the body, or with a
//! clear rejection. Sized for `cargo test --release` (the whole file in well under a minute);
//! run with `--nocapture` to see the measured tables (the tunnelling onset speeds).

mod common;

use cloth_sim::sim::body::BoneSpec;
use cloth_sim::sim::contact::Capsule;
use cloth_sim::sim::garment::{Pins, SheetSpec, SkirtSpec, TubeGeometry};
use cloth_sim::sim::stability::lambda_max;
use cloth_sim::sim::{
    BodyModel, GarmentSpec, Integrator, Real, SimError, SimParams, Simulation, State,
};
use cloth_sim::skeleton::demo::HulaDancer;
use cloth_sim::skeleton::{Joint, Pose};
use common::*;

const FRAME: f64 = 1.0 / 60.0;

fn finite(sim: &Simulation) -> bool {
    let s = sim.state();
    [&s.x, &s.y, &s.z, &s.vx, &s.vy, &s.vz]
        .iter()
        .all(|a| a.iter().all(|v| v.is_finite()))
}

/// Signed distance of every free particle to the nearest capsule of the simulation (body and
/// obstacles), the smallest over particles.
fn min_clearance(sim: &Simulation) -> Real {
    let s = sim.state();
    let mut worst = Real::INFINITY;
    for i in 0..s.x.len() {
        if sim.masses()[i] == 0.0 {
            continue;
        }
        for c in sim.capsules() {
            let d = c.contact_point([s.x[i], s.y[i], s.z[i]]).distance;
            worst = worst.min(d);
        }
    }
    worst
}

fn sheet_sim(spec: SheetSpec, body: BodyModel, p: SimParams, pose: &Pose) -> Simulation {
    Simulation::new(&GarmentSpec::Sheet(spec), body, p, pose).unwrap()
}

/// Undamped, gravity-free 10×10 sheet pinned at two corners, slightly perturbed.
fn undamped_sheet(scale: Real, integrator: Integrator, dt: Real) -> Simulation {
    let mut p = SimParams {
        integrator,
        dt,
        gravity: [0.0; 3],
        max_substeps: 100_000,
        ..Default::default()
    };
    p.cloth.mass = 0.03;
    p.cloth.stretch_stiffness *= scale;
    p.cloth.shear_stiffness *= scale;
    p.cloth.bend_stiffness *= scale;
    p.cloth.damping = 0.0;
    p.cloth.air_drag = 0.0;
    p.collision.stiffness = 0.0;
    p.collision.damping = 0.0;
    let mut sim = sheet_sim(
        SheetSpec::hanging(10, 10, 0.5, 0.5, 1.0),
        no_body(),
        p,
        &zero_pose(),
    );
    let mut s: State = sim.state().clone();
    let mut seed = 12345u32;
    for i in 0..s.x.len() {
        for a in [&mut s.x, &mut s.y, &mut s.z] {
            seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
            a[i] += 1e-5 * ((seed >> 8) as f32 / (1u32 << 24) as f32 - 0.5);
        }
    }
    sim.set_state(&s);
    sim
}

/// Peak energy in the first and the last 1000 of 3000 substeps of exactly `dt`.
fn energy_growth(sim: &mut Simulation, dt: f64) -> (f64, f64) {
    let (mut early, mut late) = (0.0f64, 0.0f64);
    for k in 0..300 {
        sim.step_frame(&zero_pose(), 10.0 * dt).unwrap();
        let e = sim.energy().total();
        if k < 100 {
            early = early.max(e);
        } else if k >= 200 {
            late = late.max(e);
        }
    }
    (early, late)
}

fn theory_dt(sim: &Simulation) -> f64 {
    let s = sim.state();
    let lam = lambda_max(
        &sim.cloth().springs,
        sim.masses(),
        &s.x,
        &s.y,
        &s.z,
        0.0,
        2000,
    );
    2.0 / lam.sqrt()
}

#[test]
fn dt_at_the_bound_is_stable_just_below_and_caught_just_above() {
    let probe = undamped_sheet(1.0, Integrator::FbEuler, 0.0);
    let bound = theory_dt(&probe);
    // The per-particle bound the engine uses is conservative.
    assert!((probe.stability().dt_fb_euler as f64) <= bound * 1.001);
    let below = 0.99 * bound;
    let mut sim = undamped_sheet(1.0, Integrator::FbEuler, (below * (1.0 + 1e-6)) as Real);
    let (early, late) = energy_growth(&mut sim, below);
    assert!(finite(&sim) && sim.stats().non_finite_events == 0);
    assert!(late < 2.0 * early, "0.99 × bound grew: {early} → {late}");
    let above = 1.03 * bound;
    let mut sim = undamped_sheet(1.0, Integrator::FbEuler, (above * (1.0 + 1e-6)) as Real);
    let (early, late) = energy_growth(&mut sim, above);
    // Growth (or the engine's rollback of a blow-up), and the state stays finite either way.
    assert!(
        late > 10.0 * early || sim.stats().non_finite_events > 0,
        "1.03 × bound did not grow: {early} → {late}"
    );
    assert!(finite(&sim));
}

#[test]
fn stiffness_at_the_bound_is_stable_and_beyond_the_range_is_rejected() {
    // Fix dt and raise the stiffness until the exact bound sits just above dt.
    let dt = 2.0e-4f64;
    let probe = undamped_sheet(1.0, Integrator::FbEuler, 0.0);
    // dt_max ∝ 1/√k: the scale that puts the bound at dt / 0.99.
    let scale = ((theory_dt(&probe) / (dt / 0.99)).powi(2)) as Real;
    let mut sim = undamped_sheet(scale, Integrator::FbEuler, (dt * (1.0 + 1e-6)) as Real);
    assert!((theory_dt(&sim) / dt - 1.0 / 0.99).abs() < 1e-3);
    let (early, late) = energy_growth(&mut sim, dt);
    assert!(finite(&sim) && sim.stats().non_finite_events == 0);
    assert!(
        late < 2.0 * early,
        "stiffness at the bound grew: {early} → {late}"
    );
    // The largest accepted stiffness with the automatic substep: stable, finite.
    let mut p = *sim.params();
    p.dt = 0.0;
    p.cloth.stretch_stiffness = 1e6;
    sim.set_params(p).unwrap();
    for _ in 0..3 {
        sim.step_frame(&zero_pose(), FRAME).unwrap();
    }
    assert!(finite(&sim) && sim.stats().non_finite_events == 0);
    // One past the range: refused with the parameter named, the old parameters kept.
    p.cloth.stretch_stiffness = 1.1e6;
    let e = sim.set_params(p).unwrap_err();
    assert!(e.to_string().contains("cloth.stretch_stiffness"), "{e}");
    assert_eq!(sim.params().cloth.stretch_stiffness, 1e6);
}

// ---------------------------------------------------------------------------------------------
// A limb swept through a pinned sheet.

const LIMB_R: Real = 0.04;
const LIMB_Z: Real = 0.75;
const LIMB_HALF: Real = 0.15;
const LIMB_START_Y: Real = -0.2;
const LIMB_END_Y: Real = 0.06;

#[derive(Clone, Copy, Debug)]
enum Limb {
    /// An obstacle moved by `set_obstacles` once per frame: it jumps a frame's travel.
    Jump,
    /// A body bone: the engine interpolates it across each substep.
    Bone,
}

fn limb_pose(y: Real) -> Pose {
    let mut p = zero_pose();
    p.positions[Joint::LeftKnee.index()] = [-LIMB_HALF, y, LIMB_Z];
    p.positions[Joint::LeftAnkle.index()] = [LIMB_HALF, y, LIMB_Z];
    p
}

fn limb_capsule(y: Real) -> Capsule {
    Capsule::uniform([-LIMB_HALF, y, LIMB_Z], [LIMB_HALF, y, LIMB_Z], LIMB_R)
}

/// Sweep the limb at `speed` m/s from behind the sheet to 6 cm past its plane, hold 0.2 s;
/// return the number of particles of the two rows at the limb's height (rows 6 and 7, rest
/// heights 0.765 and 0.726 m) and within its length that end behind its axis: tunnelled.
/// (Judging by rows, not by where particles end, keeps a flap of the lower sheet that wraps
/// round the limb from counting as tunnelling.)
fn sweep(limb: Limb, speed: f64, frame: f64, integrator: Integrator, dt: Real) -> usize {
    let mut spec = SheetSpec::hanging(16, 24, 0.6, 0.9, 1.0);
    spec.pins = Pins::TopRow;
    let body = match limb {
        Limb::Jump => no_body(),
        Limb::Bone => BodyModel {
            name: "limb".into(),
            bones: vec![BoneSpec {
                name: "limb".into(),
                from: Joint::LeftKnee,
                to: Joint::LeftAnkle,
                radius_from: LIMB_R,
                radius_to: LIMB_R,
                segments: 1,
            }],
        },
    };
    let p = SimParams {
        integrator,
        dt,
        max_substeps: 100_000,
        ..Default::default()
    };
    let mut sim = sheet_sim(spec, body, p, &limb_pose(LIMB_START_Y));
    if let Limb::Jump = limb {
        sim.set_obstacles(&[limb_capsule(LIMB_START_Y)]);
    }
    let travel = (LIMB_END_Y - LIMB_START_Y) as f64;
    let frames = (travel / speed / frame).ceil() as usize + (0.2 / frame) as usize;
    for f in 1..=frames {
        let y = (LIMB_START_Y as f64 + speed * f as f64 * frame).min(LIMB_END_Y as f64) as Real;
        match limb {
            Limb::Jump => {
                sim.set_obstacles(&[limb_capsule(y)]);
                sim.step_frame(&zero_pose(), frame).unwrap();
            }
            Limb::Bone => {
                sim.step_frame(&limb_pose(y), frame).unwrap();
            }
        }
    }
    assert!(finite(&sim), "{limb:?} at {speed} m/s: not finite");
    let s = sim.state();
    let cols = 16;
    (0..s.x.len())
        .filter(|&i| {
            let row = i / cols;
            (6..=7).contains(&row) && s.x[i].abs() < LIMB_HALF - LIMB_R && s.y[i] < LIMB_END_Y
        })
        .count()
}

const SPEEDS: [f64; 8] = [1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 14.0, 20.0];

/// The lowest speed of [`SPEEDS`] that tunnels, or None.
fn onset(limb: Limb, frame: f64, integrator: Integrator, dt: Real) -> Option<f64> {
    SPEEDS
        .iter()
        .copied()
        .find(|&v| sweep(limb, v, frame, integrator, dt) > 0)
}

#[test]
fn a_limb_swept_through_a_pinned_sheet_tunnels_only_without_per_substep_interpolation() {
    // The sheet is caught at low speed in every set-up (the test can tell caught from not).
    assert_eq!(sweep(Limb::Bone, 1.0, FRAME, Integrator::FbEuler, 0.0), 0);
    assert_eq!(sweep(Limb::Jump, 1.0, FRAME, Integrator::FbEuler, 0.0), 0);
    let cases: [(&str, Limb, f64, Integrator, Real); 6] = [
        (
            "jump per 60 Hz frame, FB Euler auto dt",
            Limb::Jump,
            FRAME,
            Integrator::FbEuler,
            0.0,
        ),
        (
            "jump per 240 Hz frame, FB Euler auto dt",
            Limb::Jump,
            FRAME / 4.0,
            Integrator::FbEuler,
            0.0,
        ),
        (
            "interpolated, FB Euler auto dt",
            Limb::Bone,
            FRAME,
            Integrator::FbEuler,
            0.0,
        ),
        (
            "interpolated, backward Euler dt 1/60",
            Limb::Bone,
            FRAME,
            Integrator::ImplicitEuler,
            (FRAME * 1.000001) as Real,
        ),
        (
            "interpolated, backward Euler dt 1/240",
            Limb::Bone,
            FRAME,
            Integrator::ImplicitEuler,
            (FRAME / 4.0 * 1.000001) as Real,
        ),
        (
            "interpolated, backward Euler dt 1/960",
            Limb::Bone,
            FRAME,
            Integrator::ImplicitEuler,
            (FRAME / 16.0 * 1.000001) as Real,
        ),
    ];
    let mut found = vec![];
    for (name, limb, frame, integ, dt) in cases {
        let v = onset(limb, frame, integ, dt);
        eprintln!(
            "tunnelling onset, {name}: {}",
            v.map_or("none up to 20 m/s".into(), |v| format!("{v} m/s"))
        );
        found.push(v.unwrap_or(f64::INFINITY));
    }
    // A capsule that jumps a frame's travel tunnels once that travel nears its diameter.
    assert!(found[0] <= 20.0, "a per-frame jump never tunnelled");
    // Shorter frames push the onset up; per-substep interpolation pushes it past 20 m/s.
    assert!(found[1] > found[0]);
    assert!(
        found[2].is_infinite(),
        "interpolated limb tunnelled at {} m/s",
        found[2]
    );
    // For backward Euler the substep is the step of the limb: shorter substeps, later onset.
    assert!(found[4] >= found[3] && found[5] >= found[4]);
    assert!(found[5] > found[3]);
}

// ---------------------------------------------------------------------------------------------
// Particles starting inside the body.

fn one_free_particle_sheet(at: [Real; 3]) -> SheetSpec {
    // Two particles 1 cm apart: the first pinned far away is unnecessary, so none pinned; the
    // second sits at `at`.
    let mut s = SheetSpec::hanging(2, 1, 0.01, 0.0, at[2]);
    s.origin = [at[0] - 0.01, at[1], at[2]];
    s.pins = Pins::None;
    s
}

fn no_gravity() -> SimParams {
    SimParams {
        gravity: [0.0; 3],
        max_substeps: 100_000,
        ..Default::default()
    }
}

#[test]
fn a_particle_on_a_capsule_axis_or_deep_inside_is_pushed_out() {
    for (name, r) in [("on the axis", 0.05), ("deep inside a fat capsule", 0.3)] {
        // The obstacle route: no projection at start, the contact force must push it out.
        let spec = one_free_particle_sheet([0.0, 0.0, 1.0]);
        let mut sim = sheet_sim(spec, no_body(), no_gravity(), &zero_pose());
        let cap = Capsule::uniform([0.0, 0.0, 0.8], [0.0, 0.0, 1.2], r);
        sim.set_obstacles(&[cap]);
        assert!(min_clearance(&sim) < -r + 1e-3, "{name}: starts inside");
        for _ in 0..60 {
            sim.step_frame(&zero_pose(), FRAME).unwrap();
        }
        assert!(finite(&sim), "{name}: not finite");
        let d = min_clearance(&sim);
        assert!(d > -0.005, "{name}: still {d} m inside");
    }
    // The body route: dressing projects the particle out at once.
    let spec = one_free_particle_sheet([0.0, 0.0, 1.0]);
    let body = BodyModel {
        name: "rod".into(),
        bones: vec![BoneSpec {
            name: "rod".into(),
            from: Joint::Pelvis,
            to: Joint::Spine,
            radius_from: 0.1,
            radius_to: 0.1,
            segments: 1,
        }],
    };
    let mut pose = zero_pose();
    pose.positions[Joint::Pelvis.index()] = [0.0, 0.0, 0.8];
    pose.positions[Joint::Spine.index()] = [0.0, 0.0, 1.2];
    let mut sim = sheet_sim(spec, body, no_gravity(), &pose);
    assert!(
        min_clearance(&sim) > -1e-4,
        "dressing left {} m inside",
        min_clearance(&sim)
    );
    for _ in 0..30 {
        sim.step_frame(&pose, FRAME).unwrap();
    }
    assert!(finite(&sim) && min_clearance(&sim) > -0.005);
}

/// The skirt on the default body at `pose` for `frames`, each frame at the same pose.
fn skirt_at(spec: SkirtSpec, pose: &Pose, frames: usize) -> Simulation {
    let mut sim = Simulation::new(
        &GarmentSpec::Skirt(spec),
        BodyModel::default_adult(),
        SimParams::default(),
        pose,
    )
    .unwrap();
    for _ in 0..frames {
        sim.step_frame(pose, FRAME).unwrap();
    }
    sim
}

/// Deepest penetration of a free particle into any capsule, m (≥ 0).
fn deepest(sim: &Simulation) -> Real {
    (-min_clearance(sim)).max(0.0)
}

#[test]
fn thighs_whose_capsules_overlap_hold_the_skirt_outside() {
    // Knees pulled together and crossed: the thigh capsules overlap over most of their length.
    let mut pose = standing_pose(0.0, 0.0, 0.0);
    pose.positions[Joint::LeftKnee.index()] = [0.03, -0.03, 0.52];
    pose.positions[Joint::RightKnee.index()] = [0.03, 0.03, 0.52];
    let l = BodyModel::default_adult();
    let mut caps = vec![Capsule::uniform([0.0; 3], [0.0; 3], 0.0); l.capsule_count()];
    l.capsules_into(&pose, 1.0, &mut caps);
    // The claim checked: sampled along each thigh's pieces (with the interpolated radius), most
    // points of the left thigh lie inside the right one's volume.
    let bones = l.capsule_bones();
    let axis = |name: &str| -> Vec<([Real; 3], Real)> {
        caps.iter()
            .zip(&bones)
            .filter(|(_, &b)| l.bones[b].name == name)
            .flat_map(|(c, _)| {
                (0..=10).map(move |k| {
                    let s = k as Real / 10.0;
                    let p = [0, 1, 2].map(|i| c.a[i] + (c.b[i] - c.a[i]) * s);
                    (p, c.ra + (c.rb - c.ra) * s)
                })
            })
            .collect()
    };
    let (left, right) = (axis("left_thigh"), axis("right_thigh"));
    assert_eq!((left.len(), right.len()), (33, 33), "3 pieces per thigh");
    let dist =
        |p: &[Real; 3], q: &[Real; 3]| (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<Real>().sqrt();
    let inside = left
        .iter()
        .filter(|(p, r)| right.iter().any(|(q, r2)| dist(p, q) < r + r2))
        .count();
    assert!(
        inside * 2 > left.len(),
        "the thighs overlap along only {inside} of {} samples",
        left.len()
    );
    let sim = skirt_at(SkirtSpec::default(), &pose, 60);
    assert!(finite(&sim));
    assert_eq!(sim.stats().non_finite_events, 0);
    let d = deepest(&sim);
    assert!(d < 0.01, "skirt {d} m inside the crossed thighs");
}

#[test]
fn a_zero_length_bone_is_a_sphere_the_cloth_drapes_over() {
    // A head bone of zero length (neck and head at one point) under a falling sheet.
    let body = BodyModel {
        name: "ball".into(),
        bones: vec![BoneSpec {
            name: "head".into(),
            from: Joint::Neck,
            to: Joint::Head,
            radius_from: 0.1,
            radius_to: 0.1,
            segments: 2,
        }],
    };
    let mut pose = zero_pose();
    pose.positions[Joint::Neck.index()] = [0.0, 0.0, 0.5];
    pose.positions[Joint::Head.index()] = [0.0, 0.0, 0.5];
    let mut spec = SheetSpec::hanging(12, 12, 0.5, 0.5, 0.65);
    // Horizontal, 15 cm above the ball's centre, free.
    spec.origin = [-0.25, -0.25, 0.65];
    spec.u = [1.0, 0.0, 0.0];
    spec.v = [0.0, 1.0, 0.0];
    spec.pins = Pins::None;
    let mut sim = sheet_sim(spec, body, SimParams::default(), &pose);
    for _ in 0..45 {
        sim.step_frame(&pose, FRAME).unwrap();
    }
    assert!(finite(&sim));
    // The middle particle rests on top of the ball, not inside or through it.
    let mid = 6 * 12 + 6;
    let z = sim.state().z[mid];
    assert!(z > 0.59 && z < 0.62, "middle particle at z = {z}");
    assert!(deepest(&sim) < 0.01, "{} m inside", deepest(&sim));
}

#[test]
fn a_skeleton_teleporting_one_metre_drags_the_skirt_along_intact() {
    let dancer = HulaDancer::default();
    let mut sim = Simulation::new(
        &GarmentSpec::Skirt(SkirtSpec::default()),
        BodyModel::default_adult(),
        SimParams::default(),
        &dancer.pose_at(3.0),
    )
    .unwrap();
    let shift = |p: &Pose, dx: Real| {
        let mut q = p.clone();
        q.positions.iter_mut().for_each(|j| j[0] += dx);
        q
    };
    for f in 1..=90 {
        let t = 3.0 + f as f64 * FRAME;
        // From frame 30 on, the whole skeleton is 1 m further along x.
        let dx = if f >= 30 { 1.0 } else { 0.0 };
        sim.step_frame(&shift(&dancer.pose_at(t), dx), FRAME)
            .unwrap();
        assert!(finite(&sim), "frame {f}");
    }
    let pelvis = sim.pose().get(Joint::Pelvis);
    let s = sim.state();
    let far = (0..s.x.len())
        .map(|i| ((s.x[i] - pelvis[0]).powi(2) + (s.y[i] - pelvis[1]).powi(2)).sqrt())
        .fold(0.0, Real::max);
    assert!(
        far < 0.8,
        "a skirt particle is {far} m from the pelvis axis"
    );
    assert!(deepest(&sim) < 0.01, "{} m inside the body", deepest(&sim));
    // Swept across the frame's substeps, the jump needs no rollback and no reset.
    assert_eq!(sim.stats().non_finite_events, 0, "rollbacks");
    assert_eq!(sim.stats().resets, 0, "resets");
}

#[test]
fn a_garment_initialised_through_the_body_ends_outside_it() {
    // A skirt narrower than the hips and thighs: every free particle starts inside them.
    let spec = SkirtSpec {
        tube: TubeGeometry {
            waist_radius: 0.06,
            hem_radius: 0.09,
            ..Default::default()
        },
        ..Default::default()
    };
    let pose = standing_pose(0.0, 0.0, 0.0);
    let sim = skirt_at(spec, &pose, 60);
    assert!(finite(&sim));
    let d = deepest(&sim);
    assert!(d < 0.01, "{d} m inside the body after 1 s");
}

#[test]
fn a_one_row_garment_runs_and_a_one_row_skirt_is_rejected() {
    // A strip of 8 particles pinned at one end swinging onto a capsule.
    let mut spec = SheetSpec::hanging(8, 1, 0.4, 0.0, 1.0);
    spec.pins = Pins::Indices(vec![0]);
    let mut sim = sheet_sim(spec, no_body(), SimParams::default(), &zero_pose());
    sim.set_obstacles(&[Capsule::uniform([0.1, -0.2, 0.85], [0.1, 0.2, 0.85], 0.05)]);
    for _ in 0..60 {
        sim.step_frame(&zero_pose(), FRAME).unwrap();
    }
    assert!(finite(&sim) && sim.stats().non_finite_events == 0);
    assert!(deepest(&sim) < 0.01);
    // It hangs down from its pin, about its length below it at most.
    let zmin = sim
        .state()
        .z
        .iter()
        .copied()
        .fold(Real::INFINITY, Real::min);
    assert!(zmin < 0.9 && zmin > 0.5, "lowest point {zmin}");
    let e = Simulation::new(
        &GarmentSpec::Skirt(SkirtSpec {
            rows: 1,
            ..Default::default()
        }),
        BodyModel::default_adult(),
        SimParams::default(),
        &standing_pose(0.0, 0.0, 0.0),
    )
    .err()
    .expect("a one-row skirt has no length");
    assert!(
        matches!(e, SimError::Garment(_)) && e.to_string().contains("rows"),
        "{e}"
    );
}

#[test]
fn a_1000_to_1_mass_ratio_stays_finite_with_every_integrator() {
    for integ in Integrator::ALL {
        let mut spec = SheetSpec::hanging(8, 8, 0.4, 0.4, 1.0);
        spec.pins = Pins::TopCorners;
        let p = SimParams {
            integrator: integ,
            ..Default::default()
        };
        let mut sim = sheet_sim(spec, no_body(), p, &zero_pose());
        // A checkerboard of light and 1000× heavy particles.
        let scale: Vec<Real> = (0..64)
            .map(|i| {
                if (i / 8 + i % 8) % 2 == 0 {
                    1.0
                } else {
                    1000.0
                }
            })
            .collect();
        sim.set_mass_scale(&scale).unwrap();
        for _ in 0..60 {
            sim.step_frame(&zero_pose(), FRAME).unwrap();
        }
        assert!(finite(&sim), "{}", integ.name());
        // Explicit Euler is unstable with light damping at its automatic dt; every other
        // scheme must run without a rollback.
        if integ != Integrator::Euler {
            assert_eq!(sim.stats().non_finite_events, 0, "{}", integ.name());
        }
        let zmin = sim
            .state()
            .z
            .iter()
            .copied()
            .fold(Real::INFINITY, Real::min);
        assert!(zmin > 0.0, "{}: sheet fell to {zmin}", integ.name());
    }
    // Bad scales are refused by name.
    let spec = SheetSpec::hanging(4, 4, 0.4, 0.4, 1.0);
    let mut sim = sheet_sim(spec, no_body(), SimParams::default(), &zero_pose());
    let e = sim.set_mass_scale(&[0.0; 16]).unwrap_err();
    assert!(e.to_string().contains("mass_scale"));
    assert!(sim.set_mass_scale(&[1.0; 3]).is_err());
}
