//! `fast_implicit` against independent references: backward Euler's exact recurrence on the
//! spring–mass, the discrete free fall, the static equilibrium of a hanging sheet (Newton on
//! the spring energy), hard contact on a capsule, stability where explicit schemes need
//! hundreds of substeps, and determinism.

mod common;

use cloth_sim::sim::contact::Capsule;
use cloth_sim::sim::garment::{Pins, SheetSpec};
use cloth_sim::sim::{GarmentSpec, Integrator, SimParams, Simulation, SkirtSpec};
use cloth_sim::study::{equilibrium, scenes};

const FRAME: f64 = 1.0 / 60.0;

#[test]
fn the_spring_mass_follows_backward_eulers_recurrence() {
    // Along the spring the local step is exact, so the solve is backward Euler itself:
    // u' = (u + h v) / (1 + (ωh)²), v' = (u' − u)/h, whose amplitude shrinks by
    // 1/√(1 + (ωh)²) per step (the scheme's artificial damping).
    let (m, k) = (0.01f32, 100.0f32);
    let mut sim = common::oscillator(m, k, Integrator::FastImplicit, 0.0);
    let rest = sim.state().x[1] as f64;
    common::displace(&mut sim, 0.05);
    let h = FRAME;
    let w2h2 = (k / m) as f64 * h * h;
    let (mut u, mut v) = (0.05f64, 0.0f64);
    let pose = scenes::zero_pose();
    for _ in 0..60 {
        let r = sim.step_frame(&pose, FRAME).unwrap();
        assert_eq!(r.substeps, 1, "one substep per 60 Hz frame");
        let u1 = (u + h * v) / (1.0 + w2h2);
        v = (u1 - u) / h;
        u = u1;
        let got = sim.state().x[1] as f64 - rest;
        assert!((got - u).abs() < 1e-5 + 1e-3 * u.abs(), "{got} vs {u}");
        let gv = sim.state().vx[1] as f64;
        assert!((gv - v).abs() < 1e-3 + 1e-3 * v.abs(), "{gv} vs {v}");
    }
}

#[test]
fn free_fall_is_the_discrete_backward_euler_solution() {
    // No springs, drag or body: z_n = z_0 + g h² n(n+1)/2, exactly as symplectic Euler.
    let sheet = SheetSpec::hanging(4, 3, 0.3, 0.2, 1.0);
    let mut sheet = sheet;
    sheet.pins = Pins::None;
    let mut p = SimParams {
        integrator: Integrator::FastImplicit,
        ..Default::default()
    };
    p.cloth.stretch_stiffness = 0.0;
    p.cloth.shear_stiffness = 0.0;
    p.cloth.bend_stiffness = 0.0;
    p.cloth.air_drag = 0.0;
    let mut sim = Simulation::new(
        &GarmentSpec::Sheet(sheet),
        scenes::no_body(),
        p,
        &scenes::zero_pose(),
    )
    .unwrap();
    let z0: Vec<f32> = sim.state().z.to_vec();
    for n in 1..=30u32 {
        sim.step_frame(&scenes::zero_pose(), FRAME).unwrap();
        let want = -9.81 * FRAME * FRAME * (n * (n + 1)) as f64 / 2.0;
        for (i, z) in sim.state().z.iter().enumerate() {
            let got = (*z - z0[i]) as f64;
            assert!(
                (got - want).abs() < 1e-4 * want.abs() + 1e-6,
                "{got} vs {want}"
            );
        }
    }
}

#[test]
fn a_hanging_sheet_settles_to_the_static_equilibrium() {
    let mut sim = scenes::pinned_sheet(1.0, 0.3, Integrator::FastImplicit, 0.0).unwrap();
    for _ in 0..240 {
        let r = sim.step_frame(&scenes::zero_pose(), FRAME).unwrap();
        assert_eq!(r.substeps, 1);
    }
    let eq = equilibrium::solve(&sim, 1e-9, 200).unwrap();
    let mut worst = 0.0f64;
    let s = sim.state();
    for (i, e) in eq.x.iter().enumerate() {
        let d = [
            s.x[i] as f64 - e[0],
            s.y[i] as f64 - e[1],
            s.z[i] as f64 - e[2],
        ];
        worst = worst.max((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt());
    }
    // 0.5 m sheet: within 1 mm of the equilibrium after 4 s (FB Euler: 8.6e-5 m after 8 s).
    assert!(worst < 1e-3, "{worst} m from the equilibrium");
    assert_eq!(sim.stats().non_finite_events, 0);
}

#[test]
fn contact_is_hard_for_a_sheet_leaning_on_a_bar() {
    // A sheet hanging from its top row (x–z plane, y = 0) is blown (a sideways gravity
    // component) against a horizontal bar 4 cm in front of it at mid height.
    let mut sheet = SheetSpec::hanging(16, 16, 0.6, 0.6, 1.0);
    sheet.pins = Pins::TopRow;
    let mut p = SimParams {
        integrator: Integrator::FastImplicit,
        gravity: [0.0, 3.0, -9.81],
        ..Default::default()
    };
    p.collision.friction = 0.0;
    let mut sim = Simulation::new(
        &GarmentSpec::Sheet(sheet),
        scenes::no_body(),
        p,
        &scenes::zero_pose(),
    )
    .unwrap();
    let (bar_y, r) = (0.04f32, 0.02f32);
    let bar = Capsule::uniform([-0.5, bar_y, 0.7], [0.5, bar_y, 0.7], r);
    sim.set_obstacles(&[bar]);
    let mut deepest = 0.0f32;
    for _ in 0..120 {
        let r = sim.step_frame(&scenes::zero_pose(), FRAME).unwrap();
        deepest = deepest.max(r.max_penetration);
    }
    // Contacts in the matrix: the iteration is descent on one convex energy, so every frame,
    // the impact included, settles without falling back to implicit_euler, and ends with no
    // particle inside the bar plus the skin.
    let st = sim.solver_stats();
    assert_eq!(st.fallbacks, 0, "{st:?}");
    assert!(
        st.contact_updates > 0,
        "the contacts entered the matrix: {st:?}"
    );
    assert!(deepest < 1e-4, "deepest {deepest} m");
    let last = sim.last_report();
    assert!(last.max_penetration < 1e-4, "{last:?}");
    // The sheet has reached the bar and, below it, swung on past it.
    let s = sim.state();
    assert!(
        s.y.iter().any(|&y| y > bar_y + r),
        "the sheet swings past the bar"
    );
}

#[test]
fn stiff_cloth_at_one_substep_per_frame_stays_bounded() {
    // 50× the stretch stiffness: FB Euler would need ~900 substeps per frame.
    let mut p = SimParams {
        integrator: Integrator::FastImplicit,
        ..Default::default()
    };
    p.cloth.stretch_stiffness *= 50.0;
    let mut sim = Simulation::new(
        &GarmentSpec::Skirt(SkirtSpec::default()),
        cloth_sim::sim::BodyModel::default_adult(),
        p,
        &common::swaying(0.0),
    )
    .unwrap();
    for f in 1..=180 {
        let r = sim
            .step_frame(&common::swaying(f as f64 * FRAME), FRAME)
            .unwrap();
        assert!(r.substeps >= 1 && r.substeps <= 4);
    }
    assert_eq!(sim.stats().non_finite_events, 0);
    let e = sim.energy();
    assert!(e.kinetic < 0.05, "kinetic {} J", e.kinetic);
    let st = sim.solver_stats();
    assert!(st.fallbacks * 10 < st.solves, "{st:?}");
}

#[test]
fn runs_are_bitwise_deterministic() {
    let run = || {
        let p = SimParams {
            integrator: Integrator::FastImplicit,
            ..Default::default()
        };
        let mut sim = Simulation::new(
            &GarmentSpec::Skirt(SkirtSpec::default()),
            cloth_sim::sim::BodyModel::default_adult(),
            p,
            &common::swaying(0.0),
        )
        .unwrap();
        for f in 1..=40 {
            sim.step_frame(&common::swaying(f as f64 * FRAME), FRAME)
                .unwrap();
        }
        sim.state().clone()
    };
    let (a, b) = (run(), run());
    assert_eq!(a.x, b.x);
    assert_eq!(a.vz, b.vz);
}
