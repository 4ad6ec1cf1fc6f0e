//! Costumes: self-collision (hash grid against all pairs, two sheets pressed together, the
//! pāʻū's layers over a dance), each garment on the dancer, and a step allocating nothing.

use cloth_sim::sim::self_contact::{
    layer_crossing_distances, layer_separation, layer_winding_numbers, layers_on_cylinders,
    SelfCollision, SelfContact, SelfContactLaw,
};
use cloth_sim::sim::{
    BodyModel, Cloth, GarmentSpec, PauSpec, Pins, Real, SheetSpec, SimParams, Simulation,
    SkirtSpec, TiLeafSpec,
};
use cloth_sim::skeleton::demo::HulaDancer;
use cloth_sim::skeleton::{Joint, Pose};

/// A little xorshift, so the test needs no crate and is the same every run.
fn noise(seed: &mut u64) -> Real {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    (*seed >> 40) as Real / (1u64 << 24) as Real - 0.5
}

/// A coarse pāʻū of `layers` layers (24 × 8 per layer) for the hash-grid tests.
fn small_pau(layers: usize) -> Cloth {
    Cloth::build(&GarmentSpec::Pau(PauSpec {
        columns: 24,
        rows: 8,
        layers,
        ..Default::default()
    }))
    .unwrap()
}

/// `garment` on the default adult at the demo dance's first pose, with `params`.
fn on_dancer(garment: &GarmentSpec, params: SimParams) -> Simulation {
    let dancer = HulaDancer::default();
    Simulation::new(
        garment,
        BodyModel::default_adult(),
        params,
        &dancer.pose_at(0.0),
    )
    .unwrap()
}

#[test]
fn the_hash_grid_finds_exactly_the_contacts_of_all_pairs() {
    let cloth = small_pau(3);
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
    assert!(hashed.contacts > 300, "{hashed:?}");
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
    let cloth = small_pau(2);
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
    // Moves under half the near skin (0.075·d = 2.25 mm) keep both lists.
    let shift = |x: &mut [Vec<Real>; 3], s: Real| x[0].iter_mut().step_by(2).for_each(|v| *v += s);
    shift(&mut x, 0.002);
    let kept = step(&x, false, &mut grid);
    assert_eq!((kept.rebuilds, kept.refreshes), (0, 0));
    assert_eq!(kept.contacts, step(&x, true, &mut grid).contacts);
    shift(&mut x, -0.002);
    // Jiggles of up to 10.4 mm (6 mm an axis) keep the hash grid's list (the near list is
    // refreshed from it while no particle has moved (skin − near skin)/2 = 12.75 mm), and it
    // still finds every contact the all-pairs pass finds.
    for _ in 0..5 {
        let before: [Vec<Real>; 3] = x.clone();
        for k in 0..3 {
            for i in 0..n {
                x[k][i] = before[k][i] + 0.012 * noise(&mut seed);
            }
        }
        let listed = step(&x, false, &mut grid);
        assert_eq!((listed.rebuilds, listed.refreshes), (0, 1));
        let all = step(&x, true, &mut grid);
        assert_eq!(listed.contacts, all.contacts);
        x = before;
    }
    // The whole garment moving together (the dancer stepping 10 cm) keeps the list: no pair
    // came closer.
    for xk in x.iter_mut() {
        xk.iter_mut().for_each(|v| *v += 0.1);
    }
    let moved = step(&x, false, &mut grid);
    assert_eq!(moved.rebuilds, 0);
    assert_eq!(moved.contacts, step(&x, true, &mut grid).contacts);
    // One particle moving 31 mm against the rest (more than the 30 mm skin) forces a rebuild.
    x[0][5] += 0.031;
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

#[test]
fn layer_separation_is_the_signed_distance_to_the_inner_surface() {
    let (columns, rows) = (24, 8);
    let cloth = Cloth::build(&GarmentSpec::Pau(PauSpec {
        columns,
        rows,
        ..Default::default()
    }))
    .unwrap();
    let free_between_edges = columns * (rows - 2);
    let sep = |radius: &[Real]| {
        let x = layers_on_cylinders(&cloth, radius, 0.029);
        layer_separation(&cloth, [&x[0], &x[1], &x[2]], 0, 1)
    };
    // Outer particles straight out from the inner ones (a convex polygon's vertex region):
    // their distance is the radial gap; the inner ones' to the outer polygon is to its faces.
    // None is on the wrong side. Both layers are measured.
    let out = sep(&[0.2, 0.23]);
    // The inner vertex's nearest outer point is on a face: the gap times cos(π/columns).
    let nearest = 0.03 * (std::f32::consts::PI / columns as Real).cos();
    assert!((out.min_signed - nearest).abs() < 1e-5, "{out:?}");
    // (The inner hem row is measured too: its nearest outer points are on faces.)
    assert_eq!(out.inside, 0);
    assert!(out.measured >= 2 * free_between_edges, "{out:?}");
    // Inside the inner layer: every measured particle is on the wrong side, by at least the
    // gap less the polygon's sag (0.2·(1 − cos(π/24)) = 1.7 mm).
    let inside = sep(&[0.2, 0.17]);
    assert_eq!(inside.inside, inside.measured);
    assert!(inside.measured >= 2 * free_between_edges);
    assert!(inside.min_signed < -0.028, "{inside:?}");
    // Hem particles nearest the other layer's hem have no side: not measured.
    assert!(out.measured < 2 * (cloth.piece_len - columns));
}

/// The pāʻū's layers over `frames` of the demo dance (60 Hz): the smallest signed separation
/// of each layer from the one inside it and the most particles on the wrong side at once,
/// sampled at the start and every 5th frame; and the non-finite events.
fn pau_layers_over_the_dance(
    layers: usize,
    self_collision: SelfCollision,
    frames: usize,
) -> (Real, Real, usize, u64) {
    let mut params = SimParams::default();
    params.cloth.self_collision = self_collision;
    let dancer = HulaDancer::default();
    let mut sim = on_dancer(
        &GarmentSpec::Pau(PauSpec {
            layers,
            ..Default::default()
        }),
        params,
    );
    let measure = |sim: &Simulation| {
        let s = sim.state();
        (1..layers)
            .map(|k| layer_separation(sim.cloth(), [&s.x, &s.y, &s.z], k - 1, k))
            .fold((Real::MAX, 0), |a, l| {
                (a.0.min(l.min_signed), a.1.max(l.inside))
            })
    };
    let (start, _) = measure(&sim);
    let (mut closest, mut inside) = (Real::MAX, 0);
    for f in 1..=frames {
        sim.step_frame(&dancer.pose_at(f as f64 / 60.0), 1.0 / 60.0)
            .unwrap();
        if f % 5 == 0 {
            let (c, i) = measure(&sim);
            closest = closest.min(c);
            inside = inside.max(i);
        }
    }
    (start, closest, inside, sim.stats().non_finite_events)
}

#[test]
fn pau_layers_start_apart_and_self_collision_keeps_most_of_them_apart_over_the_dance() {
    let spacing = PauSpec::default().layer_spacing;
    let (start, closest, inside, bad) = pau_layers_over_the_dance(2, SelfCollision::Auto, 240);
    eprintln!("with self-collision: start {start:.4} m, closest {closest:.4} m, inside {inside}");
    assert_eq!(bad, 0);
    // Placed from the body outwards: the layers start apart by most of the layer spacing
    // (the rest is the gathered surface's tilt near the waist).
    assert!(start > 0.5 * spacing, "{start}");
    // They do not stay apart everywhere: measured both ways, a fold of the inner layer goes
    // out through the outer one (13 particles at most, 16 cm deep, over these 4 s). What
    // self-collision does hold is the layers as a whole: a tenth of the crossings without it.
    let (_, _, without, _) = pau_layers_over_the_dance(2, SelfCollision::Off, 240);
    assert!(
        10 * inside < without,
        "{inside} crossed with, {without} without"
    );
}

#[test]
fn without_self_collision_the_layers_pass_through_each_other() {
    let (start, closest, inside, bad) = pau_layers_over_the_dance(2, SelfCollision::Off, 240);
    eprintln!("without: start {start:.4} m, closest {closest:.4} m, inside {inside}");
    assert_eq!(bad, 0);
    assert!(start > 0.0);
    // Measured: about 370 of the 880 measured particles inside, 8 cm deep.
    assert!(inside > 100, "{inside}");
    assert!(closest < -0.02, "{closest}");
}

/// Over the first `frames` of the demo dance (60 Hz, every frame): the particles that went
/// through the other layer (their winding number of it jumped by more than ½ in a frame),
/// and those the pseudonormal distance found newly on the wrong side.
fn passages_over_the_dance(self_collision: SelfCollision, frames: usize) -> (usize, usize) {
    let mut params = SimParams::default();
    params.cloth.self_collision = self_collision;
    let dancer = HulaDancer::default();
    let mut sim = on_dancer(&GarmentSpec::Pau(PauSpec::default()), params);
    let measure = |sim: &Simulation| {
        let s = sim.state();
        let x = [&s.x[..], &s.y[..], &s.z[..]];
        let w = layer_winding_numbers(sim.cloth(), x, 0, 1);
        (w, layer_crossing_distances(sim.cloth(), x, 0, 1))
    };
    let (mut w0, mut d0) = measure(&sim);
    let (mut passages, mut onsets) = (0, 0);
    for f in 1..=frames {
        sim.step_frame(&dancer.pose_at(f as f64 / 60.0), 1.0 / 60.0)
            .unwrap();
        let (w, d) = measure(&sim);
        passages += w
            .iter()
            .zip(&w0)
            .filter(|(a, b)| (*a - *b).abs() > 0.5)
            .count();
        let flipped = |(a, b): (&Option<Real>, &Option<Real>)| {
            a.zip(*b).is_some_and(|(a, b)| a < 0.0 && b >= 0.0)
        };
        onsets += d.iter().zip(&d0).filter(|p| flipped(*p)).count();
        (w0, d0) = (w, d);
    }
    (passages, onsets)
}

#[test]
fn with_self_collision_no_particle_goes_through_the_other_layer_on_the_dance() {
    // Issue 14: the pseudonormal distance finds particles on the wrong side (their closest
    // point jumps to another sheet of a folded layer, or they are round its hem), but none
    // got there through the layer: its winding number never jumps (measured over 1 s: 0
    // passages; the costume study finds none over the demo's 10 s and both CMU clips).
    let (passages, onsets) = passages_over_the_dance(SelfCollision::Auto, 60);
    eprintln!("with self-collision: {passages} passages, {onsets} wrong-side onsets");
    assert_eq!(passages, 0);
    assert!(
        onsets > 0,
        "the distance's sign flipped nowhere: the check checks nothing"
    );
    // Without self-collision the layers do go through each other.
    let (passages, _) = passages_over_the_dance(SelfCollision::Off, 60);
    assert!(passages > 100, "{passages}");
}

/// The demo's first pose with the left forearm brought in from the side (`t = 0`: 30 cm out
/// of the hip) to lie (`t = 1`) along the thigh, sunk into it (as mocap puts a hand resting
/// on the body: flesh compresses, capsules do not), slid `slide` along it (m).
fn hand_on_the_thigh(rest: &Pose, t: f32, slide: f32) -> Pose {
    let mut pose = rest.clone();
    let (pelvis, hip, knee) = (
        rest.get(Joint::Pelvis),
        rest.get(Joint::LeftHip),
        rest.get(Joint::LeftKnee),
    );
    let side = [hip[0] - pelvis[0], hip[1] - pelvis[1]];
    let n = (side[0] * side[0] + side[1] * side[1]).sqrt();
    let side = [side[0] / n, side[1] / n];
    let out = 0.30 * (1.0 - t) + 0.05 * t;
    let along = |s: f32| {
        [0, 1, 2].map(|k| {
            let lateral = if k < 2 { out * side[k] } else { 0.0 };
            hip[k] + s * (knee[k] - hip[k]) + lateral + if k == 2 { slide } else { 0.0 }
        })
    };
    pose.positions[Joint::LeftElbow.index()] = along(-0.1);
    pose.positions[Joint::LeftWrist.index()] = along(0.6);
    pose
}

#[test]
fn three_layers_pressed_onto_the_thigh_by_a_hand_stay_in_order() {
    // Issue 14, three layers: a hand resting on the thigh is moved out of it by the room the
    // cloth needs (`sim::world::arm_room`); with the room of one layer (twice the contact
    // skin) the hand crushed the three layers between two position-level contacts and the
    // layers went through each other (the 01_01 jumps' hands at the sides). Passages by the
    // winding number of each neighbouring layer, every frame.
    let mut params = SimParams::default();
    params.collision.projection = true;
    let garment = GarmentSpec::Pau(PauSpec {
        layers: 3,
        ..Default::default()
    });
    let rest = HulaDancer::default().pose_at(0.0);
    let mut sim = Simulation::new(
        &garment,
        BodyModel::default_adult(),
        params,
        &hand_on_the_thigh(&rest, 0.0, 0.0),
    )
    .unwrap();
    let winding = |sim: &Simulation| {
        let s = sim.state();
        let x = [&s.x[..], &s.y[..], &s.z[..]];
        let mut w = layer_winding_numbers(sim.cloth(), x, 0, 1);
        w.extend(layer_winding_numbers(sim.cloth(), x, 1, 2));
        w
    };
    let mut w0 = winding(&sim);
    let mut passages = 0;
    for f in 1..=90 {
        // In over half a second, then rubbing up and down the thigh at 1 Hz.
        let t = (f as f32 / 30.0).min(1.0);
        let slide = 0.06 * (std::f32::consts::TAU * (f as f32 - 30.0).max(0.0) / 60.0).sin();
        sim.step_frame(&hand_on_the_thigh(&rest, t, slide), 1.0 / 60.0)
            .unwrap();
        let w = winding(&sim);
        passages += w
            .iter()
            .zip(&w0)
            .filter(|(a, b)| (*a - *b).abs() > 0.5)
            .count();
        w0 = w;
    }
    let touching = sim.penetration().iter().filter(|p| **p > 0.0).count();
    eprintln!("hand on the thigh: {passages} passages, {touching} particles touching");
    assert!(
        touching > 0,
        "the hand never reached the cloth: the test tests nothing"
    );
    assert_eq!(passages, 0);
}

#[test]
fn a_dance_with_self_collision_gives_the_same_bits_every_run() {
    // The self-collision lists are rebuilt when particles have moved, not on a clock: every
    // run rebuilds them at the same substeps and sums the same forces in the same order.
    let run = || {
        let dancer = HulaDancer::default();
        let mut sim = on_dancer(
            &GarmentSpec::Pau(PauSpec {
                layers: 3,
                ..Default::default()
            }),
            SimParams::default(),
        );
        for f in 1..=20 {
            sim.step_frame(&dancer.pose_at(f as f64 / 60.0), 1.0 / 60.0)
                .unwrap();
        }
        assert!(sim.last_report().self_contacts > 0);
        let s = sim.state();
        [&s.x, &s.y, &s.z, &s.vx, &s.vy, &s.vz]
            .iter()
            .flat_map(|a| a.iter().map(|v| v.to_bits()))
            .collect::<Vec<u32>>()
    };
    assert!(run() == run(), "two runs differ");
}

/// Hem radius of each layer of `sim` (mean horizontal distance of the hem row from the pelvis),
/// m.
fn hem_radius(sim: &Simulation, rows: usize) -> Vec<Real> {
    let c = sim.cloth();
    let pelvis = cloth_sim::sim::Frame::pelvis(sim.pose());
    let s = sim.state();
    (0..c.pieces)
        .map(|k| {
            let hem: Vec<usize> = (k * c.piece_len..(k + 1) * c.piece_len)
                .filter(|p| p % rows == rows - 1)
                .collect();
            hem.iter()
                .map(|&p| {
                    ((s.x[p] - pelvis.origin[0]).powi(2) + (s.y[p] - pelvis.origin[1]).powi(2))
                        .sqrt()
                })
                .sum::<Real>()
                / hem.len() as Real
        })
        .collect()
}

#[test]
fn the_gathered_pau_hangs_in_folds_instead_of_puffing_out() {
    // Two seconds standing: the fabric, 2.5 times the waist, hangs in folds. Hooke springs
    // (compression as stiff as tension) measured: inner hem 0.35 m, 93 % of the fabric's own
    // radius (pushed out nearly flat), 4.8 cm into the body; buckling springs 0.24 m, 0.7 cm.
    let spec = PauSpec::default();
    let mut sim = on_dancer(&GarmentSpec::Pau(spec.clone()), SimParams::default());
    let pose = sim.pose().clone();
    let mut deepest: Real = 0.0;
    for _ in 0..120 {
        sim.step_frame(&pose, 1.0 / 60.0).unwrap();
        deepest = deepest.max(sim.last_report().max_penetration);
    }
    let hem = hem_radius(&sim, spec.rows);
    let fabric = spec.fullness * spec.tube.waist_radius;
    eprintln!("hem radii {hem:?} m (fabric radius {fabric} m), deepest {deepest:.4} m");
    // The hem's circumference is at most 4/5 of the fabric's width: the rest is in folds.
    assert!(hem[0] < 0.8 * fabric, "{hem:?}");
    assert!(deepest < 0.015, "{deepest}");
    assert_eq!(sim.stats().non_finite_events, 0);
}

#[test]
fn every_garment_dances_on_the_body_without_blowing_up() {
    let dancer = HulaDancer::default();
    for garment in [
        GarmentSpec::Skirt(SkirtSpec::default()),
        GarmentSpec::Pau(PauSpec::default()),
        GarmentSpec::Pau(PauSpec {
            layers: 3,
            ..Default::default()
        }),
        GarmentSpec::TiLeaf(TiLeafSpec::default()),
    ] {
        let mut sim = on_dancer(&garment, SimParams::default());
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
    // Cells wider than the contact distance would let a layer slip through the other: 24
    // columns of 2.5 × the waist are 9.8 cm cells.
    let coarse = GarmentSpec::Pau(PauSpec {
        columns: 24,
        ..Default::default()
    });
    let e = Simulation::new(
        &coarse,
        BodyModel::default_adult(),
        SimParams::default(),
        &dancer.pose_at(0.0),
    )
    .err()
    .unwrap();
    assert!(
        e.to_string().contains("cloth.self_distance") && e.to_string().contains("slip through"),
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
    assert!(Simulation::new(
        &coarse,
        BodyModel::default_adult(),
        params,
        &dancer.pose_at(0.0)
    )
    .is_ok());
}
