//! The skirt on a moving body: determinism, culling, rollback, staying on the body.

mod common;

use cloth_sim::sim::{BodyModel, GarmentSpec, Integrator, SimParams, Simulation, SkirtSpec};
use common::*;

fn skirt_sim(params: SimParams) -> Simulation {
    Simulation::new(
        &GarmentSpec::Skirt(SkirtSpec::default()),
        BodyModel::default_adult(),
        params,
        &swaying(0.0),
    )
    .unwrap()
}

fn dance(sim: &mut Simulation, seconds: f64, rate: f64) {
    let frames = (seconds * rate) as usize;
    for f in 1..=frames {
        let t = f as f64 / rate;
        sim.step_frame(&swaying(t), 1.0 / rate).unwrap();
    }
}

fn bits(sim: &Simulation) -> Vec<u32> {
    let s = sim.state();
    [&s.x, &s.y, &s.z, &s.vx, &s.vy, &s.vz]
        .iter()
        .flat_map(|a| a.iter().map(|v| v.to_bits()))
        .collect()
}

#[test]
fn two_runs_compare_equal_bit_for_bit() {
    let mut a = skirt_sim(SimParams::default());
    let mut b = skirt_sim(SimParams::default());
    dance(&mut a, 1.0, 60.0);
    dance(&mut b, 1.0, 60.0);
    assert_eq!(bits(&a), bits(&b));
    assert!(a.stats().substeps > 60);
}

#[test]
fn culling_on_and_off_agree() {
    let run = |cull: bool, broad: bool| {
        let mut sim = skirt_sim(SimParams {
            cull_capsules: cull,
            broad_phase: broad,
            ..Default::default()
        });
        let mut culled = 0u64;
        let mut active = 0usize;
        for f in 1..=60 {
            let t = f as f64 / 60.0;
            let r = sim.step_frame(&swaying(t), 1.0 / 60.0).unwrap();
            culled += r.pairs_culled;
            active = active.max(r.capsules_active);
        }
        (sim, culled, active)
    };
    let (full, c0, a0) = run(false, false);
    let (culled, c1, a1) = run(true, true);
    assert_eq!(c0, 0);
    assert!(c1 > 0, "the broad phase must skip something on this scene");
    assert!(
        a1 < a0,
        "the head and arms cannot reach the skirt: {a1} of {a0}"
    );
    // A culled capsule, and a tile the broad phase skips, would have added nothing: the
    // contact kernel masks every lane farther than the capsule's reach either way.
    assert!(bits(&full) == bits(&culled), "culling changed the result");
}

#[test]
fn skirt_stays_on_the_body_for_every_integrator() {
    for integrator in [
        Integrator::FbEuler,
        Integrator::Rk4,
        Integrator::ImplicitEuler,
    ] {
        let mut sim = skirt_sim(SimParams {
            integrator,
            ..Default::default()
        });
        let mut worst = 0.0f32;
        for f in 1..=120 {
            let t = f as f64 / 60.0;
            let r = sim.step_frame(&swaying(t), 1.0 / 60.0).unwrap();
            worst = worst.max(r.max_penetration);
        }
        let s = sim.state();
        assert!(
            s.x.iter().chain(&s.y).chain(&s.z).all(|v| v.is_finite()),
            "{integrator:?}"
        );
        assert_eq!(sim.stats().non_finite_events, 0, "{integrator:?}");
        assert!(worst < 0.02, "{integrator:?}: penetration {worst} m");
        // The hem hangs below the waist and around the legs, not on the floor or above the head.
        let zmin = s.z.iter().copied().fold(f32::INFINITY, f32::min);
        assert!(
            zmin > 0.2 && zmin < 0.8,
            "{integrator:?}: lowest particle at {zmin} m"
        );
    }
}

#[test]
fn a_blow_up_is_rolled_back_and_counted() {
    // Far too stiff for the fixed substep: the cloth explodes within the frame.
    let mut p = SimParams {
        dt: 0.01,
        ..Default::default()
    };
    p.cloth.stretch_stiffness = 1e6;
    let mut sim = skirt_sim(p);
    let r = sim.step_frame(&swaying(1.0 / 60.0), 1.0 / 60.0).unwrap();
    assert!(r.rolled_back);
    assert!(sim.stats().non_finite_events >= 1);
    let s = sim.state();
    assert!(s
        .x
        .iter()
        .chain(&s.y)
        .chain(&s.z)
        .all(|v| v.is_finite() && v.abs() < 10.0));
    // Three in a row put the cloth back on the body.
    for f in 2..=4 {
        sim.step_frame(&swaying(f as f64 / 60.0), 1.0 / 60.0)
            .unwrap();
    }
    assert!(sim.stats().resets >= 1);
}

#[test]
fn a_rejected_parameter_set_changes_nothing() {
    let mut sim = skirt_sim(SimParams::default());
    let before = *sim.params();
    let dt = sim.substep_dt();
    let mut bad = before;
    bad.collision.stiffness = -5.0;
    let e = sim.set_params(bad).unwrap_err();
    assert!(e.to_string().contains("collision.stiffness"));
    assert_eq!(*sim.params(), before);
    assert_eq!(sim.substep_dt(), dt);
}

#[test]
fn automatic_substep_follows_the_stiffness() {
    let mut sim = skirt_sim(SimParams::default());
    let dt0 = sim.substep_dt();
    let mut p = *sim.params();
    p.cloth.stretch_stiffness *= 4.0;
    sim.set_params(p).unwrap();
    let dt1 = sim.substep_dt();
    // Tension dominates the bound: four times stiffer is nearly half the substep.
    assert!(dt1 < 0.6 * dt0 && dt1 > 0.45 * dt0, "{dt0} -> {dt1}");
    // A fixed dt is used as given.
    p.dt = 1e-4;
    sim.set_params(p).unwrap();
    assert_eq!(sim.substep_dt(), 1e-4);
}

#[test]
fn automatic_substep_is_stable_and_within_the_power_iteration_bound() {
    use cloth_sim::sim::stability::lambda_max;
    let sim = skirt_sim(SimParams::default());
    let s = sim.state();
    let p = sim.params();
    let lam = lambda_max(
        &sim.cloth().springs,
        sim.masses(),
        &s.x,
        &s.y,
        &s.z,
        p.collision.stiffness,
        300,
    );
    let exact = 2.0 / lam.sqrt();
    let ours = sim.stability().dt_fb_euler as f64;
    // The per-particle bound is conservative but not wastefully so.
    assert!(
        ours <= exact * 1.02 && ours > 0.5 * exact,
        "per-particle {ours} vs 2/sqrt(lmax) {exact}"
    );
}

#[test]
fn a_bad_pose_is_refused_and_changes_nothing() {
    let mut sim = skirt_sim(SimParams::default());
    let before = bits(&sim);
    let mut pose = swaying(0.1);
    pose.positions[3][1] = f32::NAN;
    assert!(sim.step_frame(&pose, 1.0 / 60.0).is_err());
    assert_eq!(before, bits(&sim));
}

#[test]
fn two_threads_agree_with_one_and_are_deterministic() {
    let run = |threads: usize| {
        let mut sim = skirt_sim(SimParams {
            threads,
            ..Default::default()
        });
        dance(&mut sim, 0.5, 60.0);
        sim
    };
    let (one, two, two_again, auto) = (run(1), run(2), run(2), run(0));
    assert_eq!(
        bits(&two),
        bits(&two_again),
        "a thread count gives one result"
    );
    // Every particle's forces are summed in one order whatever the split (sim::forces), so
    // every count gives the same bits (the block split itself is tested in sim::forces).
    assert!(bits(&one) == bits(&two), "threads change the result");
    assert!(
        bits(&one) == bits(&auto),
        "sim.threads = 0 changes the result"
    );
}

/// `carry_to` moves the cloth rigidly with the pelvis: a pose turned 90° about the vertical and
/// moved 1 m leaves every particle where it was in the pelvis frame (so every spring its
/// length), turns the velocities with it, and places the body at the new pose; a non-finite
/// pose changes nothing.
#[test]
fn carrying_the_cloth_to_a_new_pose_keeps_its_shape_in_the_pelvis_frame() {
    use cloth_sim::sim::Frame;
    let mut sim = skirt_sim(SimParams::default());
    dance(&mut sim, 0.5, 60.0);
    let local = |sim: &Simulation| {
        let f = Frame::pelvis(sim.pose());
        let s = sim.state();
        (0..sim.particle_count())
            .map(|i| {
                let d = [
                    s.x[i] - f.origin[0],
                    s.y[i] - f.origin[1],
                    s.z[i] - f.origin[2],
                ];
                let v = [s.vx[i], s.vy[i], s.vz[i]];
                let dot = |a: [f32; 3], b: [f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
                (f.axes.map(|a| dot(a, d)), f.axes.map(|a| dot(a, v)))
            })
            .collect::<Vec<_>>()
    };
    let before = local(&sim);
    let mut moved = sim.pose().clone();
    for p in moved.positions.iter_mut() {
        *p = [1.0 - p[1], 0.5 + p[0], p[2]];
    }
    moved.time += 1.0;
    let mut bad = moved.clone();
    bad.positions[0][2] = f32::NAN;
    let untouched = bits(&sim);
    sim.carry_to(&bad);
    assert_eq!(untouched, bits(&sim), "a non-finite pose changes nothing");
    sim.carry_to(&moved);
    assert_eq!(sim.pose().positions, moved.positions);
    let after = local(&sim);
    let speed = before
        .iter()
        .fold(0.0f32, |m, (_, v)| m.max(v.iter().map(|c| c.abs()).sum()));
    assert!(speed > 0.01, "the dancing cloth moves ({speed} m/s)");
    for (i, ((x0, v0), (x1, v1))) in before.iter().zip(&after).enumerate() {
        for k in 0..3 {
            assert!(
                (x0[k] - x1[k]).abs() < 1e-5,
                "particle {i} axis {k}: {x0:?} -> {x1:?}"
            );
            assert!(
                (v0[k] - v1[k]).abs() < 1e-5,
                "velocity {i} axis {k}: {v0:?} -> {v1:?}"
            );
        }
    }
    // It steps on from there.
    let mut next = moved.clone();
    next.time += 1.0 / 60.0;
    let report = sim.step_frame(&next, 1.0 / 60.0).unwrap();
    assert!(report.max_penetration < 0.01, "{}", report.max_penetration);
}

/// Deepest a free particle is inside the body's capsules (skin included), m.
fn deepest_inside(sim: &Simulation) -> f32 {
    let s = sim.state();
    let skin = sim.params().collision.thickness;
    let frames: Vec<_> = sim.capsules().iter().map(|c| c.frame()).collect();
    (0..sim.particle_count())
        .filter(|&i| !sim.cloth().pinned[i])
        .map(|i| {
            let p = [s.x[i], s.y[i], s.z[i]];
            frames.iter().fold(0.0f32, |m, f| {
                m.max(skin - cloth_sim::sim::contact::point_capsule(f, p).distance)
            })
        })
        .fold(0.0, f32::max)
}

/// A thigh that moves relative to the pelvis during the gap brings the cloth on it along: the
/// left leg lifted 15° forward about the hip between two frames leaves no cloth inside it. A
/// carry with the pelvis alone left the skirt's front 6.4 cm inside the thigh (2.9 cm at 5°);
/// one that carried only the cloth within 3 cm of a capsule with it, 6.4 cm too (0.7 cm at 5°).
/// (At 30° every carry, this one included, leaves the skirt 4–5 cm inside the thigh 30 frames
/// later, where the cloth stepped through the lift rests on it: so large a gap needs stepping.)
#[test]
fn carrying_over_a_lifted_thigh_takes_the_cloth_on_it_along() {
    use cloth_sim::skeleton::Joint;
    let mut sim = skirt_sim(SimParams::default());
    dance(&mut sim, 0.5, 60.0);
    assert!(deepest_inside(&sim) < 0.005, "{}", deepest_inside(&sim));
    // The same run, to step the lift instead (runs are bit-identical).
    let mut stepped = skirt_sim(SimParams::default());
    dance(&mut stepped, 0.5, 60.0);
    let ang: f32 = 15.0;
    let mut lifted = sim.pose().clone();
    let hip = lifted.get(Joint::LeftHip);
    let (s, c) = (ang.to_radians().sin(), ang.to_radians().cos());
    for j in [Joint::LeftKnee, Joint::LeftAnkle, Joint::LeftFoot] {
        let p = &mut lifted.positions[j as usize];
        // Forward is +x (REP-103); the leg turns about the hip's y axis, knee going forward.
        let (dx, dz) = (p[0] - hip[0], p[2] - hip[2]);
        *p = [hip[0] + c * dx - s * dz, p[1], hip[2] + s * dx + c * dz];
    }
    // The reference: the same lift stepped over 6 frames.
    let start = sim.pose().clone();
    for f in 1..=6 {
        let mut p = start.lerp(&lifted, f as f32 / 6.0);
        p.time = start.time + f as f64 / 60.0;
        stepped.step_frame(&p, 1.0 / 60.0).unwrap();
    }
    lifted.time += 1.0 / 60.0;
    sim.carry_to(&lifted);
    let inside = deepest_inside(&sim);
    assert!(
        inside < 0.002,
        "cloth {inside} m inside the body after the carry"
    );
    // The cloth the thigh pushed along is stretched at the edges of the push: the steps after
    // take it up without a rollback.
    for _ in 0..30 {
        lifted.time += 1.0 / 60.0;
        let report = sim.step_frame(&lifted, 1.0 / 60.0).unwrap();
        assert!(!report.rolled_back);
        let mut still = lifted.clone();
        still.time = stepped.pose().time + 1.0 / 60.0;
        stepped.step_frame(&still, 1.0 / 60.0).unwrap();
    }
    assert_eq!(sim.stats().non_finite_events, 0);
    // Then it rests on the lifted thigh as the cloth that was stepped through the lift does.
    let (carried, reference) = (deepest_inside(&sim), deepest_inside(&stepped));
    assert!(carried < reference + 0.005, "{carried} against {reference}");
}
