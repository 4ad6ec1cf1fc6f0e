//! Criterion benches of the engine's kernels: springs, contacts (ours vs parry3d), a full skirt
//! frame. `cargo bench --bench kernels`; seeded inputs, `black_box` on every result.

use std::hint::black_box;

use cloth_sim::sim::contact::{
    accumulate_capsule_contacts, point_capsule, Capsule, ContactLaw, ContactParticles,
};
use cloth_sim::sim::springs::StateView;
use cloth_sim::sim::{scene, BodyModel, GarmentSpec, Integrator, SimParams, Simulation, SkirtSpec};
use cloth_sim::skeleton::demo::HulaDancer;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

fn points(n: usize) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let mut seed = 42u32;
    let mut rnd = || {
        seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
        (seed >> 8) as f32 / (1u32 << 24) as f32 - 0.5
    };
    let mut x = vec![0.0; n];
    let mut y = vec![0.0; n];
    let mut z = vec![0.0; n];
    for i in 0..n {
        x[i] = 0.3 * rnd();
        y[i] = 0.3 * rnd();
        z[i] = 0.5 + 0.6 * rnd();
    }
    (x, y, z)
}

fn contact(c: &mut Criterion) {
    let n = 4096;
    let (x, y, z) = points(n);
    let zero = vec![0.0f32; n];
    let cap = Capsule {
        a: [0.0, 0.0, 0.3],
        b: [0.02, 0.01, 0.8],
        ra: 0.09,
        rb: 0.06,
    };
    let frame = cap.frame();
    let law = ContactLaw {
        stiffness: 500.0,
        thickness: 0.005,
        friction: 0.3,
    };
    let mut g = c.benchmark_group("particle_capsule");
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function("kernel (ours, vectorised)", |b| {
        let (mut fx, mut fy, mut fz, mut pen) =
            (zero.clone(), zero.clone(), zero.clone(), zero.clone());
        let parts = ContactParticles {
            state: StateView::at_rest(&x, &y, &z, &zero),
            damping: &zero,
            m_over_dt: &zero,
        };
        b.iter(|| {
            black_box(accumulate_capsule_contacts(
                &frame, [0.0; 3], [0.0; 3], &law, &parts, &mut fx, &mut fy, &mut fz, &mut pen,
            ))
        })
    });
    g.bench_function("point_capsule (ours, scalar)", |b| {
        b.iter(|| {
            let mut s = 0.0f32;
            for i in 0..n {
                s += point_capsule(&frame, [x[i], y[i], z[i]]).distance.min(0.0);
            }
            black_box(s)
        })
    });
    g.bench_function("parry3d project_point (uniform capsule)", |b| {
        use parry3d::math::{Isometry, Point};
        use parry3d::query::PointQuery;
        let pc = parry3d::shape::Capsule::new(
            Point::new(0.0, 0.0, 0.3),
            Point::new(0.02, 0.01, 0.8),
            0.075,
        );
        let id = Isometry::identity();
        b.iter(|| {
            let mut s = 0.0f32;
            for i in 0..n {
                let p = Point::new(x[i], y[i], z[i]);
                let proj = pc.project_point(&id, &p, false);
                s += if proj.is_inside {
                    -(proj.point - p).norm()
                } else {
                    0.0
                };
            }
            black_box(s)
        })
    });
    g.finish();
}

fn substeps(c: &mut Criterion) {
    let mut g = c.benchmark_group("throughput_scene_20_substeps");
    for grid in [32usize, 64] {
        let mut sim = scene::throughput(grid, 16, Integrator::FbEuler).expect("scene");
        let pose = cloth_sim::skeleton::Pose {
            time: 0.0,
            positions: [[0.0; 3]; cloth_sim::skeleton::JOINT_COUNT],
        };
        let frame = 20.0 * sim.substep_dt() as f64;
        for _ in 0..20 {
            sim.step_frame(&pose, frame).unwrap();
        }
        g.throughput(Throughput::Elements((grid * grid * 20) as u64));
        g.bench_with_input(BenchmarkId::from_parameter(grid), &grid, |b, _| {
            b.iter(|| black_box(sim.step_frame(&pose, frame).unwrap()))
        });
    }
    g.finish();
}

fn skirt_frame(c: &mut Criterion) {
    let dancer = HulaDancer::default();
    let mut g = c.benchmark_group("default_skirt_frame_60hz");
    for integrator in [
        Integrator::FbEuler,
        Integrator::Rk4,
        Integrator::ImplicitEuler,
    ] {
        let params = SimParams {
            integrator,
            ..Default::default()
        };
        let mut sim = Simulation::new(
            &GarmentSpec::Skirt(SkirtSpec::default()),
            BodyModel::default_adult(),
            params,
            &dancer.pose_at(0.0),
        )
        .unwrap();
        let mut k = 0u64;
        g.bench_function(integrator.name(), |b| {
            b.iter(|| {
                k += 1;
                let pose = dancer.pose_at(k as f64 / 60.0);
                black_box(sim.step_frame(&pose, 1.0 / 60.0).unwrap())
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = contact, substeps, skirt_frame
}
criterion_main!(benches);
