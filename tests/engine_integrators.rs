//! The integrators against analytic solutions: an undamped spring–mass and free fall.

mod common;

use cloth_sim::sim::garment::{Pins, SheetSpec};
use cloth_sim::sim::{GarmentSpec, Integrator, SimParams, Simulation};
use common::*;

const M: f32 = 0.01;
const K: f32 = 4000.0;

fn omega() -> f64 {
    ((K / M) as f64).sqrt()
}

/// Energy of the oscillator: ½ m v² + ½ k u².
fn energy(sim: &Simulation) -> f64 {
    let s = sim.state();
    let u = (s.x[1] - s.x[0] - 1.0) as f64;
    0.5 * M as f64 * (s.vx[1] as f64).powi(2) + 0.5 * K as f64 * u * u
}

/// Step `n` substeps in frames of up to 10 000.
fn run(sim: &mut Simulation, n: usize, dt: f32, mut each: impl FnMut(&Simulation)) {
    let pose = zero_pose();
    for _ in 0..n {
        sim.step_frame(&pose, dt as f64).unwrap();
        each(sim);
    }
}

#[test]
fn fb_euler_energy_stays_bounded_over_a_million_steps() {
    let z = 0.1f32;
    let dt = z / omega() as f32;
    let mut sim = oscillator(M, K, Integrator::FbEuler, dt);
    displace(&mut sim, 0.05);
    let e0 = energy(&sim);
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    let mut early = 0.0;
    let mut late = 0.0;
    let n = 1_000_000;
    let mut i = 0;
    run(&mut sim, n, dt, |s| {
        let e = energy(s);
        lo = lo.min(e);
        hi = hi.max(e);
        if i < 10_000 {
            early += e;
        }
        if i >= n - 10_000 {
            late += e;
        }
        i += 1;
    });
    // Symplectic Euler's energy oscillates by O(z) around the start and never drifts.
    assert!(hi / e0 < 1.0 + z as f64, "max energy {}", hi / e0);
    assert!(lo / e0 > 1.0 - z as f64, "min energy {}", lo / e0);
    assert!((late / early - 1.0).abs() < 2e-3, "drift {}", late / early);
}

#[test]
fn fb_euler_period_matches_the_discrete_solution() {
    let z = 0.2f32;
    let dt = z / omega() as f32;
    let mut sim = oscillator(M, K, Integrator::FbEuler, dt);
    displace(&mut sim, 0.05);
    // Zero crossings of u going down.
    let mut crossings = vec![];
    let mut prev = 0.05f32;
    let mut step = 0usize;
    run(&mut sim, 20_000, dt, |s| {
        step += 1;
        let u = s.state().x[1] - s.state().x[0] - 1.0;
        if prev > 0.0 && u <= 0.0 {
            // Linear interpolation of the crossing.
            crossings.push(step as f64 - 1.0 + prev as f64 / (prev - u) as f64);
        }
        prev = u;
    });
    let periods = (crossings.last().unwrap() - crossings[0]) / (crossings.len() - 1) as f64;
    // Discrete frequency: cos(Ω h) = 1 − z²/2.
    let discrete = std::f64::consts::TAU / (1.0 - (z as f64).powi(2) / 2.0).acos();
    assert!(
        (periods - discrete).abs() / discrete < 1e-3,
        "{periods} vs {discrete} steps"
    );
    let analytic = std::f64::consts::TAU / z as f64;
    assert!(
        (periods - analytic).abs() / analytic > 1e-3,
        "the test can tell them apart"
    );
}

#[test]
fn explicit_euler_energy_grows_as_one_plus_z_squared() {
    let z = 0.05f32;
    let dt = z / omega() as f32;
    let mut sim = oscillator(M, K, Integrator::Euler, dt);
    displace(&mut sim, 0.01);
    let e0 = energy(&sim);
    let n = 2000;
    run(&mut sim, n, dt, |_| {});
    let growth = energy(&sim) / e0;
    let expected = (1.0 + (z as f64).powi(2)).powi(n as i32);
    assert!(
        (growth / expected - 1.0).abs() < 0.01,
        "{growth} vs {expected}"
    );
}

#[test]
fn rk4_loses_energy_slowly_as_z6_over_72() {
    let z = 0.5f32;
    let dt = z / omega() as f32;
    let mut sim = oscillator(M, K, Integrator::Rk4, dt);
    displace(&mut sim, 0.05);
    let e0 = energy(&sim);
    let n = 4000;
    run(&mut sim, n, dt, |_| {});
    let ratio = energy(&sim) / e0;
    let expected = (1.0 - (z as f64).powi(6) / 72.0).powi(n as i32);
    assert!(ratio < 1.0, "RK4 must lose energy");
    assert!(
        (ratio.ln() / expected.ln() - 1.0).abs() < 0.1,
        "{ratio} vs {expected}"
    );
}

/// Largest dt for which the oscillator stays bounded over 5000 steps, by bisection.
fn stability_threshold(integrator: Integrator) -> f64 {
    // Stable = no growth: the late energy peak stays at the early one. (Near the bound a
    // stable run's energy peaks are large but bounded, so an absolute cap would misjudge it.)
    let stable = |dt: f32| {
        let mut sim = oscillator(M, K, integrator, dt);
        displace(&mut sim, 0.01);
        let e0 = energy(&sim);
        let (mut early, mut late, mut i) = (0.0f64, 0.0f64, 0);
        run(&mut sim, 5000, dt, |s| {
            let e = if s.stats().non_finite_events > 0 {
                f64::INFINITY
            } else {
                energy(s)
            };
            if i < 1000 {
                early = early.max(e);
            } else if i >= 4000 {
                late = late.max(e);
            }
            i += 1;
        });
        // Growth past 1000× would leave the linear regime (the spring would fold through its
        // pin and saturate), so it counts as unstable too.
        late.is_finite() && late < 2.0 * early && early < 1000.0 * e0
    };
    let (mut lo, mut hi) = (0.5 / omega(), 4.0 / omega());
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if stable(mid as f32) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[test]
fn fb_euler_stability_threshold_is_two_sqrt_m_over_k() {
    let found = stability_threshold(Integrator::FbEuler);
    let theory = 2.0 * ((M / K) as f64).sqrt();
    assert!((found / theory - 1.0).abs() < 0.01, "{found} vs {theory}");
}

#[test]
fn rk4_stability_threshold_is_2_83_over_omega() {
    let found = stability_threshold(Integrator::Rk4) * omega();
    assert!((found / 8f64.sqrt() - 1.0).abs() < 0.02, "ω·dt = {found}");
}

#[test]
fn implicit_euler_is_stable_far_beyond_the_explicit_bound() {
    let dt = 20.0 / omega() as f32;
    let mut sim = oscillator(M, K, Integrator::ImplicitEuler, dt);
    displace(&mut sim, 0.05);
    let e0 = energy(&sim);
    run(&mut sim, 200, dt, |_| {});
    let e = energy(&sim);
    assert!(
        e.is_finite() && e < e0,
        "backward Euler dissipates: {e} vs {e0}"
    );
}

#[test]
fn implicit_euler_energy_decays_as_one_over_one_plus_z_squared() {
    // Backward Euler on the undamped oscillator: (ωu, v) is multiplied by (I + zJ)⁻¹ each
    // step, J the rotation by 90°, so the energy is divided by exactly 1 + z² per step.
    let z = 0.1f32;
    let dt = z / omega() as f32;
    let mut sim = oscillator(M, K, Integrator::ImplicitEuler, dt);
    displace(&mut sim, 0.05);
    let e0 = energy(&sim);
    let n = 500;
    run(&mut sim, n, dt, |_| {});
    let ratio = energy(&sim) / e0;
    let expected = (1.0 + (z as f64).powi(2)).powi(-(n as i32));
    assert!(
        (ratio.ln() / expected.ln() - 1.0).abs() < 0.01,
        "{ratio} vs {expected}"
    );
}

#[test]
fn fb_euler_free_fall_is_the_exact_discrete_solution() {
    let mut sheet = SheetSpec::hanging(2, 1, 0.1, 0.0, 10.0);
    sheet.pins = Pins::None;
    let mut p = SimParams {
        dt: 0.001,
        ..Default::default()
    };
    p.cloth.stretch_stiffness = 0.0;
    p.cloth.shear_stiffness = 0.0;
    p.cloth.bend_stiffness = 0.0;
    p.cloth.air_drag = 0.0;
    p.cloth.damping = 0.0;
    let mut sim = Simulation::new(&GarmentSpec::Sheet(sheet), no_body(), p, &zero_pose()).unwrap();
    let h = 0.001f64;
    let g = -9.81f64;
    for n in 1..=500usize {
        sim.step_frame(&zero_pose(), h).unwrap();
        if n % 50 == 0 {
            let expected = 10.0 + g * h * h * (n * (n + 1)) as f64 / 2.0;
            let got = sim.state().z[0] as f64;
            assert!(
                (got - expected).abs() < 2e-5 * expected.abs().max(1.0),
                "step {n}: {got} vs {expected}"
            );
            let v = sim.state().vz[0] as f64;
            assert!((v - g * h * n as f64).abs() < 1e-4);
        }
    }
}
