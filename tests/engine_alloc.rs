//! A step allocates nothing: a counting global allocator around `step_frame`.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};

use cloth_sim::sim::fast_implicit::SUPERNODAL_MIN;
use cloth_sim::sim::{BodyModel, GarmentSpec, Integrator, SimParams, Simulation, SkirtSpec};
use cloth_sim::skeleton::Pose;

struct Counting;

thread_local! {
    /// Allocations of this thread only (the test harness allocates on its own threads, e.g.
    /// spawning the next test, while a test counts).
    static ON_THIS_THREAD: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn count() {
    let _ = ON_THIS_THREAD.try_with(|c| c.set(c.get() + 1));
}

fn here() -> usize {
    ON_THIS_THREAD.with(|c| c.get())
}

/// Allocations while `sim` steps to each of `poses`, frame `k` lasting `frames[k % len]` s.
fn allocations_stepping(sim: &mut Simulation, poses: &[Pose], frames: &[f64]) -> usize {
    // One force thread: every allocation of a step is on this one, counted apart from the
    // harness's (spawning the next test, reporting) on its own threads.
    assert_eq!(sim.force_threads(), 1);
    let before = here();
    for (k, p) in poses.iter().enumerate() {
        sim.step_frame(p, frames[k % frames.len()]).unwrap();
    }
    here() - before
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The tests of this file take turns (the counts are per thread; turns only keep them off each
/// other's cores).
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn stepping_allocates_nothing_for_any_integrator() {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for integrator in cloth_sim::sim::Integrator::ALL {
        let params = SimParams {
            integrator,
            ..Default::default()
        };
        let mut sim = Simulation::new(
            &GarmentSpec::Skirt(SkirtSpec::default()),
            BodyModel::default_adult(),
            params,
            &common::swaying(0.0),
        )
        .unwrap();
        let poses: Vec<_> = (1..=20).map(|f| common::swaying(f as f64 / 60.0)).collect();
        sim.step_frame(&poses[0], 1.0 / 60.0).unwrap();
        let allocated = allocations_stepping(&mut sim, &poses[1..], &[1.0 / 60.0]);
        assert_eq!(
            allocated, 0,
            "{integrator:?} allocated {} times in 19 frames",
            allocated
        );
        let _ = Integrator::FbEuler;
    }
    stepping_a_layered_pau_and_ti_leaves_with_self_collision_allocates_nothing();
}

/// Run inside the one test, on its thread.
fn stepping_a_layered_pau_and_ti_leaves_with_self_collision_allocates_nothing() {
    use cloth_sim::sim::{PauSpec, TiLeafSpec};
    // The pāʻū with the experimental layer pass too (its history and candidates are sized
    // with the garment).
    for (garment, layer_pass) in [
        (GarmentSpec::Pau(PauSpec::default()), false),
        (GarmentSpec::Pau(PauSpec::default()), true),
        (GarmentSpec::TiLeaf(TiLeafSpec::default()), false),
    ] {
        let mut sim = Simulation::new(
            &garment,
            BodyModel::default_adult(),
            SimParams::default(),
            &common::swaying(0.0),
        )
        .unwrap();
        sim.set_layer_pass(layer_pass);
        let poses: Vec<_> = (1..=10).map(|f| common::swaying(f as f64 / 60.0)).collect();
        sim.step_frame(&poses[0], 1.0 / 60.0).unwrap();
        let allocated = allocations_stepping(&mut sim, &poses[1..], &[1.0 / 60.0]);
        assert!(
            sim.last_report().self_pairs_tested > 0,
            "self-collision ran"
        );
        assert_eq!(allocated, 0, "{} allocated", garment.type_name());
    }
}

/// A `fast_implicit` simulation of `skirt` on the swaying body.
fn fast_implicit_skirt(skirt: SkirtSpec) -> Simulation {
    let params = SimParams {
        integrator: Integrator::FastImplicit,
        ..Default::default()
    };
    Simulation::new(
        &GarmentSpec::Skirt(skirt),
        BodyModel::default_adult(),
        params,
        &common::swaying(0.0),
    )
    .unwrap()
}

/// `n` frames alternating 1/60 and 1/50 s (a changing frame length refactors the system matrix
/// every frame), and the swaying pose at the end of each.
fn alternating_frames(n: usize) -> (Vec<f64>, Vec<Pose>) {
    let frames: Vec<f64> = (0..n)
        .map(|k| if k % 2 == 0 { 1.0 / 60.0 } else { 1.0 / 50.0 })
        .collect();
    let mut t = 0.0;
    let poses = frames
        .iter()
        .map(|d| {
            t += d;
            common::swaying(t)
        })
        .collect();
    (frames, poses)
}

#[test]
fn fast_implicit_refactors_without_allocating() {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // A changing frame length refactors the system matrix every frame (numeric only).
    let mut sim = fast_implicit_skirt(SkirtSpec::default());
    let (frames, poses) = alternating_frames(20);
    sim.step_frame(&poses[0], frames[0]).unwrap();
    let f0 = sim.solver_stats().factorizations;
    let allocated = allocations_stepping(&mut sim, &poses[1..], &frames[1..]);
    assert_eq!(
        sim.solver_stats().factorizations - f0,
        19,
        "one refactorization per frame"
    );
    assert_eq!(allocated, 0, "allocated {} times", allocated);
}

#[test]
fn fast_implicit_refactors_a_large_skirt_without_allocating() {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // From SUPERNODAL_MIN free particles the refactorization is supernodal: faer's dense kernels
    // call `gemm`. Stock gemm-common allocates its packing buffers per call and faer a temporary
    // per one-row product: 124 times per refactorization here (README "Patched dependencies").
    let skirt = SkirtSpec {
        columns: 64,
        rows: 66,
        ..Default::default()
    };
    let mut sim = fast_implicit_skirt(skirt);
    let free = sim.cloth().pinned.iter().filter(|&&p| !p).count();
    assert!(free >= SUPERNODAL_MIN, "{free} free particles");
    // A changing frame length refactors every frame; the first two size the buffers.
    let (frames, poses) = alternating_frames(6);
    for (p, d) in poses[..2].iter().zip(&frames) {
        sim.step_frame(p, *d).unwrap();
    }
    let f0 = sim.solver_stats().factorizations;
    let allocated = allocations_stepping(&mut sim, &poses[2..], &frames[2..]);
    let refactors = sim.solver_stats().factorizations - f0;
    assert!(refactors >= 4, "{refactors} refactorizations in 4 frames");
    assert_eq!(
        allocated, 0,
        "allocated {} times in {refactors} refactorizations",
        allocated
    );
}

#[test]
fn rolling_back_and_resetting_onto_the_body_allocates_nothing() {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut sim = Simulation::new(
        &GarmentSpec::Skirt(SkirtSpec::default()),
        BodyModel::default_adult(),
        SimParams::default(),
        &common::swaying(0.0),
    )
    .unwrap();
    let poses: Vec<_> = (1..=4).map(|f| common::swaying(f as f64 / 60.0)).collect();
    sim.step_frame(&poses[0], 1.0 / 60.0).unwrap();
    // One thread: every allocation of a step is on this one.
    assert_eq!(sim.force_threads(), 1);
    let mut bad = sim.state().clone();
    bad.vx.iter_mut().for_each(|v| *v = f32::NAN);
    let (mut counted, resets0) = (0, sim.stats().resets);
    // Three non-finite frames in a row: three rollbacks, the third also a reset on the body.
    for p in &poses[1..] {
        sim.set_state(&bad);
        let before = here();
        let r = sim.step_frame(p, 1.0 / 60.0).unwrap();
        counted += here() - before;
        assert!(r.rolled_back);
    }
    assert_eq!(sim.stats().non_finite_events, 3);
    assert_eq!(
        sim.stats().resets - resets0,
        1,
        "the third rollback resets onto the body"
    );
    assert_eq!(counted, 0, "allocated {counted} times");
}
