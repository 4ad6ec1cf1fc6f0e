//! The skirt on real motion capture: the two CMU excerpts in `tests/data/mocap/` (CMU's
//! acknowledgement is in its README) and their mirrored, taller and shorter variants stay out
//! of the body: per-frame maximum penetration ≤ 5 mm in ≥ 99 % of the frames and ≤ 10 mm
//! overall, no non-finite event, the cloth within 1 m of the pelvis. The model before the fix
//! (penalty contact only, no body fit) fails the same check on the same frames, so the check
//! can fail.

use std::path::{Path, PathBuf};

use cloth_sim::app::clip::ClipSource;
use cloth_sim::app::{params, Driver};
use cloth_sim::ros::param_value::ParameterValue;
use cloth_sim::sim::penetration::{PenetrationStats, PenetrationSummary};
use cloth_sim::skeleton::bvh::BvhOptions;
use cloth_sim::skeleton::naming::Preset;
use cloth_sim::skeleton::Joint;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/mocap")
        .join(name)
}

struct Run {
    pen: PenetrationSummary,
    non_finite: u64,
    max_distance: f32,
    preset: Preset,
    /// Mean particle speed over the frames, m/s.
    mean_speed: f64,
}

/// Every frame of `clip` through the node's driver with its default parameters and `set`.
fn run(clip: &str, opts: BvhOptions, set: &[(&str, ParameterValue)]) -> Run {
    run_with(clip, opts, set, 1, &mut |_| {})
}

/// Every `stride`-th frame of `clip`, each sample changed by `edit`.
fn run_with(
    clip: &str,
    opts: BvhOptions,
    set: &[(&str, ParameterValue)],
    stride: usize,
    edit: &mut dyn FnMut(&mut cloth_sim::skeleton::filter::RawSample),
) -> Run {
    let mut store = params::store().unwrap();
    for (k, v) in set {
        store.set(k, v.clone()).unwrap();
    }
    let node = params::node_config(store.values()).unwrap();
    let source = ClipSource::open(&fixture(clip), opts, &node.skeleton.naming).unwrap();
    let mut driver = Driver::new(node.driver).unwrap();
    let mut stats = PenetrationStats::default();
    let mut max_distance: f32 = 0.0;
    let (mut speed_sum, mut speed_n) = (0.0f64, 0u64);
    let dt = source.clip().frame_time();
    for k in (0..source.frames()).step_by(stride) {
        let t = k as f64 * dt;
        let mut sample = source.sample(t, t);
        edit(&mut sample);
        driver.push(&sample, &mut |e, sim| {
            if e.report.substeps == 0 {
                return;
            }
            stats.record(sim.penetration());
            let s = sim.state();
            for i in 0..s.x.len() {
                speed_sum += ((s.vx[i].powi(2) + s.vy[i].powi(2) + s.vz[i].powi(2)) as f64).sqrt();
                speed_n += 1;
            }
            let p = sim.pose().get(Joint::Pelvis);
            let s = sim.state();
            for i in 0..s.x.len() {
                let d =
                    ((s.x[i] - p[0]).powi(2) + (s.y[i] - p[1]).powi(2) + (s.z[i] - p[2]).powi(2))
                        .sqrt();
                max_distance = max_distance.max(d);
            }
        });
    }
    Run {
        pen: stats.summary(),
        non_finite: driver.sim().unwrap().stats().non_finite_events,
        max_distance,
        preset: source.preset(),
        mean_speed: speed_sum / speed_n.max(1) as f64,
    }
}

fn check_targets(what: &str, r: &Run) {
    let p = &r.pen;
    assert!(p.frames >= 100, "{what}: only {} frames", p.frames);
    let within = (p.frames - p.frames_over_5mm) as f64 / p.frames as f64;
    assert!(
        within >= 0.99,
        "{what}: {:.1}% of frames within 5 mm: {p:?}",
        within * 100.0
    );
    assert!(p.max_m <= 0.010, "{what}: max penetration {} m", p.max_m);
    assert_eq!(r.non_finite, 0, "{what}");
    assert!(
        r.max_distance <= 1.0,
        "{what}: cloth {} m from the pelvis",
        r.max_distance
    );
}

fn variants() -> [(&'static str, BvhOptions); 4] {
    let o = BvhOptions::default();
    [
        ("as recorded", o),
        ("mirrored", BvhOptions { mirror: true, ..o }),
        ("taller (x1.15)", BvhOptions { scale: 1.15, ..o }),
        ("shorter (x0.87)", BvhOptions { scale: 0.87, ..o }),
    ]
}

#[test]
fn cmu_jumps_and_its_variants_stay_out_of_the_body() {
    for (name, opts) in variants() {
        let r = run("cmu_01_01_jumps_0-2s.bvh", opts, &[]);
        assert_eq!(r.preset, Preset::Bvh, "CMU names are found by auto");
        check_targets(&format!("jumps {name}"), &r);
    }
}

#[test]
fn cmu_salsa_and_its_variants_stay_out_of_the_body() {
    for (name, opts) in variants() {
        let r = run("cmu_61_12_salsa_12-14s.bvh", opts, &[]);
        assert_eq!(r.preset, Preset::Daz, "Daz names are found by auto");
        check_targets(&format!("salsa {name}"), &r);
    }
}

#[test]
fn penalty_contact_alone_clips_on_the_same_frames() {
    // The regression this fixes: the arm hanging against the hip pushed the cloth 2-4 cm in.
    let old = [
        ("collision.projection", false.into()),
        ("body.fit", "off".into()),
    ];
    let r = run("cmu_01_01_jumps_0-2s.bvh", BvhOptions::default(), &old);
    assert!(r.pen.max_m > 0.015, "{:?}", r.pen);
    assert!(
        r.pen.frames_over_5mm as f64 > 0.1 * r.pen.frames as f64,
        "{:?}",
        r.pen
    );
}

#[test]
fn one_euro_smoothing_keeps_a_noisy_30_hz_estimate_from_shaking_the_cloth() {
    // The jumps clip as a pose estimator would give it: every 4th frame (30 Hz), every joint
    // with 1 cm of Gaussian noise per axis (seeded).
    let mut seed = 12345u64;
    let mut gauss = move || {
        let mut u = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (a, b) = (u(), u());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    };
    let mut noise = move |s: &mut cloth_sim::skeleton::filter::RawSample| {
        for p in s.joints.iter_mut().flatten() {
            for v in p.iter_mut() {
                *v += (0.01 * gauss()) as f32;
            }
        }
    };
    let clip = "cmu_01_01_jumps_0-2s.bvh";
    let o = BvhOptions::default();
    let clean = run_with(clip, o, &[], 4, &mut |_| {});
    let noisy = run_with(clip, o, &[], 4, &mut noise.clone());
    let on = [("skeleton.smoothing", true.into())];
    let smoothed = run_with(clip, o, &on, 4, &mut noise);
    let (c, n, s) = (clean.mean_speed, noisy.mean_speed, smoothed.mean_speed);
    // The noise shakes the cloth; the filter takes most of that away.
    assert!(n > 1.3 * c, "noise adds motion: clean {c}, noisy {n}");
    assert!(
        (s - c).abs() < 0.4 * (n - c),
        "clean {c}, noisy {n}, smoothed {s}"
    );
    check_targets("smoothed noisy jumps", &smoothed);
}
