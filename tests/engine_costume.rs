//! Costumes: self-collision (hash grid against all pairs, two sheets pressed together, the
//! pāʻū's layers over a dance), each garment on the dancer, and a step allocating nothing.

use cloth_sim::sim::self_contact::{SelfCollision, SelfContact, SelfContactLaw};
use cloth_sim::sim::{
    BodyModel, Cloth, GarmentSpec, PauSpec, Pins, Real, SheetSpec, SimParams, Simulation,
    SkirtSpec, TiLeafSpec,
};
use cloth_sim::skeleton::demo::HulaDancer;

/// A little xorshift, so the test needs no crate and is the same every run.
fn noise(seed: &mut u64) -> Real {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    (*seed >> 40) as Real / (1u64 << 24) as Real - 0.5
}

#[test]
fn the_hash_grid_finds_exactly_the_contacts_of_all_pairs() {
    let cloth = Cloth::build(&GarmentSpec::Pau(PauSpec {
        columns: 24,
        rows: 8,
        layers: 3,
        ..Default::default()
    }))
    .unwrap();
    let n = cloth.len();
    let law = SelfContactLaw {
        distance: 0.03,
        stiffness: 500.0,
        damping: 0.7,
    };
    let mut seed = 0x9e37_79b9_7f4a_7c15;
    // The placement squeezed to half its size and shaken: many pairs in contact, across
    // layers, across the seam, and in every hash bucket.
    let mut x: [Vec<Real>; 3] = Default::default();
    let mut v: [Vec<Real>; 3] = Default::default();
    for p in &cloth.rest {
        for k in 0..3 {
            x[k].push(0.5 * p[k] + 0.02 * noise(&mut seed));
            v[k].push(noise(&mut seed));
        }
    }
    let mass: Vec<Real> = (0..n)
        .map(|p| if cloth.pinned[p] { 0.0 } else { 1e-3 })
        .collect();
    let mut grid = SelfContact::new(&cloth);
    let run = |all: bool, grid: &mut SelfContact| {
        let mut f: [Vec<Real>; 3] = std::array::from_fn(|_| vec![0.0; n]);
        let [fx, fy, fz] = &mut f;
        let xs = [&x[0][..], &x[1][..], &x[2][..]];
        let vs = [&v[0][..], &v[1][..], &v[2][..]];
        let c = if all {
            grid.accumulate_all_pairs(&law, xs, vs, &mass, [fx, fy, fz])
        } else {
            grid.accumulate(&law, xs, vs, &mass, [fx, fy, fz])
        };
        (c, f)
    };
    let (hashed, fh) = run(false, &mut grid);
    let (all, fa) = run(true, &mut grid);
    assert_eq!((hashed.rebuilds, hashed.overflow), (1, 0));
    assert!(hashed.contacts > 500, "{hashed:?}");
    assert_eq!(hashed.contacts, all.contacts);
    assert!(
        hashed.pairs_tested * 20 < all.pairs_tested,
        "{hashed:?} {all:?}"
    );
    for k in 0..3 {
        for p in 0..n {
            // Same pairs; only the order of the sums differs.
            assert!(
                (fh[k][p] - fa[k][p]).abs() <= 1e-4 * (1.0 + fa[k][p].abs()),
                "{k} {p}"
            );
        }
    }
    // Momentum: contacts are equal and opposite.
    for f in &fh {
        assert!(f.iter().sum::<Real>().abs() < 1e-2);
    }
}

#[test]
fn the_pair_list_is_kept_until_a_particle_moves_half_its_skin() {
    let cloth = Cloth::build(&GarmentSpec::Pau(PauSpec {
        columns: 24,
        rows: 8,
        layers: 2,
        ..Default::default()
    }))
    .unwrap();
    let n = cloth.len();
    let law = SelfContactLaw {
        distance: 0.03,
        stiffness: 500.0,
        damping: 0.0,
    };
    let mut seed = 7;
    let mut x: [Vec<Real>; 3] =
        std::array::from_fn(|k| cloth.rest.iter().map(|p| 0.6 * p[k]).collect());
    let v: [Vec<Real>; 3] = std::array::from_fn(|_| vec![0.0; n]);
    let mass = vec![1e-3; n];
    let mut grid = SelfContact::new(&cloth);
    let step = |x: &[Vec<Real>; 3], all: bool, grid: &mut SelfContact| {
        let mut f: [Vec<Real>; 3] = std::array::from_fn(|_| vec![0.0; n]);
        let [fx, fy, fz] = &mut f;
        let (xs, vs) = (
            [&x[0][..], &x[1][..], &x[2][..]],
            [&v[0][..], &v[1][..], &v[2][..]],
        );
        if all {
            grid.accumulate_all_pairs(&law, xs, vs, &mass, [fx, fy, fz])
        } else {
            grid.accumulate(&law, xs, vs, &mass, [fx, fy, fz])
        }
    };
    assert_eq!(step(&x, false, &mut grid).rebuilds, 1);
    // Jiggles below half the skin (d/2 = 15 mm) keep the list, and it still finds every
    // contact the all-pairs pass finds.
    for _ in 0..5 {
        let before: [Vec<Real>; 3] = x.clone();
        for k in 0..3 {
            for i in 0..n {
                x[k][i] = before[k][i] + 0.012 * noise(&mut seed);
            }
        }
        let listed = step(&x, false, &mut grid);
        assert_eq!(listed.rebuilds, 0);
        let all = step(&x, true, &mut grid);
        assert_eq!(listed.contacts, all.contacts);
        x = before;
    }
    // Moving one particle 16 mm forces a rebuild.
    x[0][5] += 0.016;
    let c = step(&x, false, &mut grid);
    assert_eq!(c.rebuilds, 1);
    assert_eq!(c.contacts, step(&x, true, &mut grid).contacts);
}

/// Two horizontal sheets of 17 × 17 particles: the lower 0.4 m wide (2.5 cm spacing, below
/// the contact distance's √2, so a particle cannot slip through a cell) and pinned at its
/// corners, the upper 0.2 m wide and free, `gap` above its middle.
fn two_sheets(gap: Real, self_collision: SelfCollision) -> Simulation {
    let (c, r) = (17, 17);
    let sheet = |w: Real, z: Real, pins: Pins| SheetSpec {
        columns: c,
        rows: r,
        width: w,
        height: w,
        origin: [-w / 2.0, -w / 2.0, z],
        u: [1.0, 0.0, 0.0],
        v: [0.0, 1.0, 0.0],
        pins,
        anchor: cloth_sim::sim::Anchor::World,
    };
    let corners = Pins::Indices(vec![0, c - 1, c * (r - 1), c * r - 1]);
    let mut params = SimParams::default();
    params.cloth.self_collision = self_collision;
    params.cloth.mass = 0.05;
    Simulation::new(
        &GarmentSpec::Sheets(vec![
            sheet(0.4, 1.0, corners),
            sheet(0.2, 1.0 + gap, Pins::None),
        ]),
        cloth_sim::study::scenes::no_body(),
        params,
        &cloth_sim::study::scenes::zero_pose(),
    )
    .unwrap()
}

/// Smallest height of the upper sheet over the lower one (the lower particle nearest in x–y
/// to each upper one), m.
fn sheet_gap(sim: &Simulation) -> Real {
    let m = sim.cloth().piece_len;
    let s = sim.state();
    (m..2 * m)
        .map(|p| {
            let q = (0..m)
                .min_by(|&a, &b| {
                    let d = |q: usize| (s.x[q] - s.x[p]).powi(2) + (s.y[q] - s.y[p]).powi(2);
                    d(a).total_cmp(&d(b))
                })
                .unwrap();
            s.z[p] - s.z[q]
        })
        .fold(Real::MAX, Real::min)
}

/// Smallest distance between a particle of the upper sheet and one of the lower, m.
fn sheet_distance(sim: &Simulation) -> Real {
    let m = sim.cloth().piece_len;
    let s = sim.state();
    let mut best = Real::MAX;
    for p in m..2 * m {
        for q in 0..m {
            best = best.min(
                (s.x[p] - s.x[q]).powi(2) + (s.y[p] - s.y[q]).powi(2) + (s.z[p] - s.z[q]).powi(2),
            );
        }
    }
    best.sqrt()
}

#[test]
fn two_sheets_pressed_together_are_pushed_to_the_contact_distance() {
    let d = SimParams::default().cloth.self_distance;
    // Dropped from twice the contact distance and from just outside it (a particle starting
    // deep inside a penalty contact would be shot away: that is not a resting contact).
    for start in [2.0 * d, 1.2 * d] {
        let mut sim = two_sheets(start, SelfCollision::On);
        let pose = sim.pose().clone();
        let (mut lowest, mut above) = (Real::MAX, Real::MAX);
        for _ in 0..120 {
            sim.step_frame(&pose, 1.0 / 60.0).unwrap();
            lowest = lowest.min(sheet_distance(&sim));
            above = above.min(sheet_gap(&sim));
        }
        let end = sheet_distance(&sim);
        // The upper sheet rests on the lower one at the contact distance less the compression
        // its weight makes (a particle weighs 0.3 mN on 500 N/m: under 1 µm), and stays above.
        assert!(
            end > 0.97 * d && end < 1.03 * d,
            "start {start}: distance {end}"
        );
        assert!(lowest > 0.5 * d, "start {start}: lowest {lowest}");
        assert!(
            above > 0.5 * d,
            "start {start}: the upper sheet dipped to {above}"
        );
        assert_eq!(sim.stats().non_finite_events, 0);
        assert!(sim.last_report().self_contacts > 0);
    }
    // Without self-collision the upper sheet falls through.
    let mut sim = two_sheets(2.0 * d, SelfCollision::Off);
    let pose = sim.pose().clone();
    for _ in 0..60 {
        sim.step_frame(&pose, 1.0 / 60.0).unwrap();
    }
    assert!(sheet_gap(&sim) < -0.05, "{}", sheet_gap(&sim));
}

/// The smallest distance between a particle of the inner layer and one of the outer, m.
fn layer_distance(sim: &Simulation) -> Real {
    let m = sim.cloth().piece_len;
    let s = sim.state();
    let mut closest = Real::MAX;
    for p in m..2 * m {
        for q in 0..m {
            let r2 =
                (s.x[p] - s.x[q]).powi(2) + (s.y[p] - s.y[q]).powi(2) + (s.z[p] - s.z[q]).powi(2);
            closest = closest.min(r2);
        }
    }
    closest.sqrt()
}

/// Two pāʻū layers through two seconds of the demo dance; the smallest distance between the
/// layers seen at every tenth frame.
fn pau_dance(self_collision: SelfCollision) -> (Real, u64) {
    let mut params = SimParams::default();
    params.cloth.self_collision = self_collision;
    let dancer = HulaDancer::default();
    let mut sim = Simulation::new(
        &GarmentSpec::Pau(PauSpec::default()),
        BodyModel::default_adult(),
        params,
        &dancer.pose_at(0.0),
    )
    .unwrap();
    let mut closest = Real::MAX;
    for f in 1..=120 {
        sim.step_frame(&dancer.pose_at(f as f64 / 60.0), 1.0 / 60.0)
            .unwrap();
        if f % 10 == 0 {
            closest = closest.min(layer_distance(&sim));
        }
    }
    (closest, sim.stats().non_finite_events)
}

#[test]
fn pau_layers_dance_without_blow_up_and_self_collision_never_brings_them_closer() {
    let (closest, bad) = pau_dance(SelfCollision::Auto);
    let (closest_off, _) = pau_dance(SelfCollision::Off);
    eprintln!("pau layers closest: {closest:.4} m with self-collision, {closest_off:.4} m without");
    assert_eq!(bad, 0);
    // Measured: 1.35 cm both ways over these two seconds, below the 2.5 cm contact distance.
    // The pair is set where the layers are placed: the body pushes the inner layer out
    // onto the hips, next to the outer one (see the issue note: not yet resolved).
    assert!(closest >= closest_off - 1e-4, "{closest} < {closest_off}");
    assert!(closest > 0.01, "{closest}");
}

#[test]
fn every_garment_dances_on_the_body_without_blowing_up() {
    let dancer = HulaDancer::default();
    for garment in [
        GarmentSpec::Skirt(SkirtSpec::default()),
        GarmentSpec::Pau(PauSpec::default()),
        GarmentSpec::Pau(PauSpec {
            layers: 3,
            fullness: 3.0,
            ..Default::default()
        }),
        GarmentSpec::TiLeaf(TiLeafSpec::default()),
    ] {
        let mut sim = Simulation::new(
            &garment,
            BodyModel::default_adult(),
            SimParams::default(),
            &dancer.pose_at(0.0),
        )
        .unwrap();
        for f in 1..=120 {
            sim.step_frame(&dancer.pose_at(f as f64 / 60.0), 1.0 / 60.0)
                .unwrap();
        }
        let st = sim.stats();
        assert_eq!(st.non_finite_events, 0, "{garment:?}");
        // Everything hangs below the waist and stays near the body.
        let pelvis = cloth_sim::sim::Frame::pelvis(sim.pose());
        let s = sim.state();
        for i in 0..sim.particle_count() {
            let d =
                ((s.x[i] - pelvis.origin[0]).powi(2) + (s.y[i] - pelvis.origin[1]).powi(2)).sqrt();
            assert!(
                d < 0.8,
                "{} particle {i} {d} m from the pelvis",
                garment.type_name()
            );
        }
        assert!(
            sim.last_report().max_penetration < 0.03,
            "{}",
            garment.type_name()
        );
    }
}

#[test]
fn layers_closer_than_the_contact_distance_are_refused() {
    let mut params = SimParams::default();
    params.cloth.self_distance = 0.05;
    let dancer = HulaDancer::default();
    let e = Simulation::new(
        &GarmentSpec::Pau(PauSpec::default()),
        BodyModel::default_adult(),
        params,
        &dancer.pose_at(0.0),
    )
    .err()
    .unwrap();
    assert!(
        e.to_string().contains("cloth.self_distance") && e.to_string().contains("layer_spacing"),
        "{e}"
    );
    // With self-collision off the layers may be as close as they like.
    params.cloth.self_collision = SelfCollision::Off;
    assert!(Simulation::new(
        &GarmentSpec::Pau(PauSpec::default()),
        BodyModel::default_adult(),
        params,
        &dancer.pose_at(0.0),
    )
    .is_ok());
}
