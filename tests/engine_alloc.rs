//! A step allocates nothing: a counting global allocator around `step_frame`.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use cloth_sim::sim::{BodyModel, GarmentSpec, Integrator, SimParams, Simulation, SkirtSpec};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_allocates_nothing_for_any_integrator() {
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
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        for p in &poses[1..] {
            sim.step_frame(p, 1.0 / 60.0).unwrap();
        }
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        assert_eq!(
            after - before,
            0,
            "{integrator:?} allocated {} times in 19 frames",
            after - before
        );
        let _ = Integrator::FbEuler;
    }
    stepping_a_layered_pau_and_ti_leaves_with_self_collision_allocates_nothing();
}

/// Run inside the one test: the counter is global, and tests of a binary run in parallel.
fn stepping_a_layered_pau_and_ti_leaves_with_self_collision_allocates_nothing() {
    use cloth_sim::sim::{PauSpec, TiLeafSpec};
    for garment in [
        GarmentSpec::Pau(PauSpec::default()),
        GarmentSpec::TiLeaf(TiLeafSpec::default()),
    ] {
        let mut sim = Simulation::new(
            &garment,
            BodyModel::default_adult(),
            SimParams::default(),
            &common::swaying(0.0),
        )
        .unwrap();
        let poses: Vec<_> = (1..=10).map(|f| common::swaying(f as f64 / 60.0)).collect();
        sim.step_frame(&poses[0], 1.0 / 60.0).unwrap();
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        for p in &poses[1..] {
            sim.step_frame(p, 1.0 / 60.0).unwrap();
        }
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        assert!(
            sim.last_report().self_pairs_tested > 0,
            "self-collision ran"
        );
        assert_eq!(after - before, 0, "{} allocated", garment.type_name());
    }
}
