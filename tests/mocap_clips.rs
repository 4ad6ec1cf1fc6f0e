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
}

/// Every frame of `clip` through the node's driver with its default parameters and `set`.
fn run(clip: &str, opts: BvhOptions, set: &[(&str, ParameterValue)]) -> Run {
    let mut store = params::store().unwrap();
    for (k, v) in set {
        store.set(k, v.clone()).unwrap();
    }
    let node = params::node_config(store.values()).unwrap();
    let source = ClipSource::open(&fixture(clip), opts, &node.skeleton.naming).unwrap();
    let mut driver = Driver::new(node.driver).unwrap();
    let mut stats = PenetrationStats::default();
    let mut max_distance: f32 = 0.0;
    let dt = source.clip().frame_time();
    for k in 0..source.frames() {
        let t = k as f64 * dt;
        driver.push(&source.sample(t, t), &mut |e, sim| {
            if e.report.substeps == 0 {
                return;
            }
            stats.record(sim.penetration());
            let p = sim.pose().get(Joint::Pelvis);
            let s = sim.state();
            for i in 0..s.x.len() {
                let d = ((s.x[i] - p[0]).powi(2) + (s.y[i] - p[1]).powi(2) + (s.z[i] - p[2]).powi(2))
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
    }
}

fn check_targets(what: &str, r: &Run) {
    let p = &r.pen;
    assert!(p.frames >= 100, "{what}: only {} frames", p.frames);
    let within = (p.frames - p.frames_over_5mm) as f64 / p.frames as f64;
    assert!(within >= 0.99, "{what}: {:.1}% of frames within 5 mm: {p:?}", within * 100.0);
    assert!(p.max_m <= 0.010, "{what}: max penetration {} m", p.max_m);
    assert_eq!(r.non_finite, 0, "{what}");
    assert!(r.max_distance <= 1.0, "{what}: cloth {} m from the pelvis", r.max_distance);
}

fn variants() -> [(&'static str, BvhOptions); 4] {
    let o = BvhOptions::default();
    [
        ("as recorded", o),
        (
            "mirrored",
            BvhOptions {
                mirror: true,
                ..o
            },
        ),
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
    assert!(r.pen.frames_over_5mm as f64 > 0.1 * r.pen.frames as f64, "{:?}", r.pen);
}
