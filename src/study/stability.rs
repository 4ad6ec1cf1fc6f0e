//! Stability: the largest stable substep found by bisection beside the theory, and the energy
//! of long undamped runs.
//!
//! **Bisection.** An undamped, gravity-free sheet pinned at two corners, started from a tiny
//! random displacement (so every mode is present at linear amplitude), is stepped 3000 substeps;
//! it is stable when the largest energy of the last 1000 substeps stays under twice the largest
//! of the first 1000 (a stable run's energy oscillates but does not grow) and the engine never
//! rolled back. Theory: the undamped linear system `ẍ = −M⁻¹K x` has modes `ω² = λ(M⁻¹K)`;
//! FB Euler is stable iff `√λmax·dt < 2`, RK4 iff `√λmax·dt < 2√2` (its imaginary-axis limit),
//! explicit Euler never, backward Euler always. `λmax` comes from
//! [`crate::sim::stability::lambda_max`] at the rest shape. The engine's per-particle bound
//! (what `sim.dt = 0` uses) is given beside it.
//!
//! **Long runs.** Energy over 10⁶ substeps of the undamped spring–mass (`ω·dt = 0.1`) and of an
//! unpinned, undamped sheet in free space (`dt` half FB Euler's bound), sampled at log-spaced
//! steps: symplectic FB Euler's energy stays within a band and does not drift.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::sim::garment::{Pins, SheetSpec};
use crate::sim::stability::lambda_max;
use crate::sim::{GarmentSpec, Integrator, Real, SimParams, Simulation, State};
use crate::study::output::{self, Series, Table};
use crate::study::scenes::{self, no_body, zero_pose};
use crate::study::StudyError;

/// Substeps of one stability trial.
pub const TRIAL_STEPS: usize = 3000;
/// Bisection iterations (relative precision about 2⁻¹⁸ of the bracket).
const BISECTIONS: usize = 18;

/// One row of the bisection table.
#[derive(Clone, Debug, Serialize)]
pub struct BoundRow {
    /// The system.
    pub system: String,
    /// Integrator.
    pub integrator: String,
    /// Stretch stiffness, N/m (shear and bend scaled with it).
    pub stretch_stiffness: f64,
    /// λmax of M⁻¹K, 1/s².
    pub lambda_max: f64,
    /// Theoretical largest stable dt, s (0: none; infinite: all).
    pub theory_dt: f64,
    /// Found by bisection, s (for backward Euler: the largest dt tried, all stable).
    pub measured_dt: f64,
    /// measured / theory − 1.
    pub rel_diff: f64,
    /// The engine's per-particle bound for this integrator, s.
    pub per_particle_dt: f64,
}

/// Deterministic pseudo-random numbers in [−1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// Undamped, gravity-free sheet: cotton's stiffness × `scale`, pins as given.
fn free_sheet(
    n: usize,
    scale: Real,
    pins: Pins,
    integrator: Integrator,
    dt: Real,
) -> Result<Simulation, StudyError> {
    let mut sheet = SheetSpec::hanging(n, n, scenes::SHEET_SIZE, scenes::SHEET_SIZE, 1.0);
    sheet.pins = pins;
    let mut p = SimParams {
        integrator,
        dt,
        gravity: [0.0; 3],
        max_substeps: 100_000,
        ..Default::default()
    };
    p.cloth.mass = scenes::SHEET_MASS;
    p.cloth.stretch_stiffness *= scale;
    p.cloth.shear_stiffness *= scale;
    p.cloth.bend_stiffness *= scale;
    p.cloth.damping = 0.0;
    p.cloth.air_drag = 0.0;
    p.collision.stiffness = 0.0;
    p.collision.damping = 0.0;
    Ok(Simulation::new(
        &GarmentSpec::Sheet(sheet),
        no_body(),
        p,
        &zero_pose(),
    )?)
}

/// Displace every free particle by up to `amp` in each direction (seeded).
fn perturb(sim: &mut Simulation, amp: f64, seed: u64) {
    let mut s: State = sim.state().clone();
    let mut r = Lcg(seed);
    for i in 0..s.x.len() {
        if sim.masses()[i] > 0.0 {
            s.x[i] += (amp * r.next()) as Real;
            s.y[i] += (amp * r.next()) as Real;
            s.z[i] += (amp * r.next()) as Real;
        }
    }
    sim.set_state(&s);
}

/// Which system a trial runs.
#[derive(Clone, Copy)]
enum System {
    Oscillator,
    Sheet(Real),
    /// Cotton sheet with spring damping ratio ζ (FB Euler only: its theory is the engine's
    /// per-particle damped bound).
    DampedSheet(Real),
}

fn build(system: System, integ: Integrator, dt: Real) -> Result<Simulation, StudyError> {
    match system {
        System::Oscillator => {
            let mut sim = scenes::oscillator(scenes::OSC_MASS, scenes::OSC_STIFFNESS, integ, dt)?;
            scenes::displace(&mut sim, 1e-3);
            Ok(sim)
        }
        System::Sheet(scale) => {
            let mut sim = free_sheet(scenes::SHEET_N, scale, Pins::TopCorners, integ, dt)?;
            perturb(&mut sim, 1e-5, 7);
            Ok(sim)
        }
        System::DampedSheet(zeta) => {
            let mut sim = free_sheet(scenes::SHEET_N, 1.0, Pins::TopCorners, integ, dt)?;
            let mut p = *sim.params();
            p.cloth.damping = zeta;
            sim.set_params(p)?;
            perturb(&mut sim, 1e-5, 7);
            Ok(sim)
        }
    }
}

/// Step `steps` substeps of exactly `dt` in frames of up to `per_frame`.
fn step_exact(
    sim: &mut Simulation,
    dt: f64,
    steps: usize,
    per_frame: usize,
) -> Result<(), StudyError> {
    let mut left = steps;
    while left > 0 {
        let m = left.min(per_frame);
        sim.step_frame(&zero_pose(), dt * m as f64)?;
        left -= m;
    }
    Ok(())
}

/// True when a trial at substep `dt` does not grow.
fn stable(system: System, integ: Integrator, dt: f64) -> Result<bool, StudyError> {
    let mut sim = build(system, integ, (dt * (1.0 + 1e-6)) as Real)?;
    let e0 = sim.energy().total();
    let (mut early, mut late) = (0.0f64, 0.0f64);
    let chunk = 10;
    for k in 0..TRIAL_STEPS / chunk {
        step_exact(&mut sim, dt, chunk, chunk)?;
        if sim.stats().non_finite_events > 0 {
            return Ok(false);
        }
        let e = sim.energy().total();
        if !e.is_finite() {
            return Ok(false);
        }
        if k * chunk < 1000 {
            early = early.max(e);
        } else if k * chunk >= TRIAL_STEPS - 1000 {
            late = late.max(e);
        }
    }
    // A blow-up that saturates (a spring folded through its pin oscillates at a huge but
    // bounded energy) must not pass: near the bound a stable run's energy peaks at most
    // 1/(1 − (z/2)²) times its start: under 10⁴ unless z is within 0.005 % of the bound.
    // A dissipative run (backward Euler) decays to the f32 round-off floor, where the energy
    // only jitters: growth is judged against at least 10⁻⁴ of the start.
    Ok(late < 2.0 * early.max(1e-4 * e0) && early < 1e4 * e0)
}

fn bisect(system: System, integ: Integrator, lo: f64, hi: f64) -> Result<f64, StudyError> {
    let (mut lo, mut hi) = (lo, hi);
    // Valid dt only (the engine accepts up to 0.05 s).
    hi = hi.min(0.05 / (1.0 + 2e-6));
    if stable(system, integ, hi)? {
        return Ok(hi);
    }
    if !stable(system, integ, lo)? {
        return Ok(0.0);
    }
    for _ in 0..BISECTIONS {
        let mid = (lo * hi).sqrt();
        if stable(system, integ, mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

/// λmax of `system` at its rest shape.
fn rest_lambda_max(system: System) -> Result<f64, StudyError> {
    let rest = match system {
        System::Oscillator => scenes::oscillator(
            scenes::OSC_MASS,
            scenes::OSC_STIFFNESS,
            Integrator::FbEuler,
            0.0,
        )?,
        System::Sheet(scale) => free_sheet(
            scenes::SHEET_N,
            scale,
            Pins::TopCorners,
            Integrator::FbEuler,
            0.0,
        )?,
        System::DampedSheet(_) => free_sheet(
            scenes::SHEET_N,
            1.0,
            Pins::TopCorners,
            Integrator::FbEuler,
            0.0,
        )?,
    };
    let s = rest.state();
    let lam = lambda_max(
        &rest.cloth().springs,
        rest.masses(),
        &s.x,
        &s.y,
        &s.z,
        0.0,
        2000,
    );
    Ok(lam)
}

/// The stable substep of `integ` on `system` by theory (from ω = √λmax, or the engine's damped
/// estimate) and measured by bisection.
fn theory_and_measured(
    system: System,
    integ: Integrator,
    w: f64,
    bound: &crate::sim::stability::Bound,
) -> Result<(f64, f64), StudyError> {
    let theory = match (integ, system) {
        // The damped system's exact bound needs the complex spectrum; the engine's
        // per-particle damped estimate stands in as "theory" here.
        (Integrator::FbEuler, System::DampedSheet(_)) => bound.dt_fb_euler as f64,
        (Integrator::FbEuler, _) => 2.0 / w,
        (Integrator::Rk4, _) => 8f64.sqrt() / w,
        (Integrator::Euler, _) => 0.0,
        (Integrator::ImplicitEuler | Integrator::FastImplicit, _) => f64::INFINITY,
    };
    let measured = match integ {
        Integrator::Euler => bisect(system, integ, 1e-3 / w, 4.0 / w)?,
        Integrator::ImplicitEuler | Integrator::FastImplicit => {
            bisect(system, integ, 1.0 / w, 0.05)?
        }
        _ => bisect(system, integ, 0.5 / w, 4.0 / w)?,
    };
    Ok((theory, measured))
}

/// The bisection table.
pub fn bounds(log: &mut dyn FnMut(&str)) -> Result<Vec<BoundRow>, StudyError> {
    let mut rows = Vec::new();
    let systems = [
        (System::Oscillator, "spring-mass"),
        (System::Sheet(1.0), "sheet 12x12"),
        (System::Sheet(10.0), "sheet 12x12"),
        (System::Sheet(100.0), "sheet 12x12"),
        (System::DampedSheet(0.3), "sheet 12x12, spring damping 0.3"),
    ];
    for (system, name) in systems {
        let probe = build(system, Integrator::FbEuler, 0.0)?;
        // λmax at the rest shape (before the perturbation: the same to 1e-5).
        let lam = rest_lambda_max(system)?;
        let w = lam.sqrt();
        let bound = probe.stability();
        let stretch = probe.params().cloth.stretch_stiffness as f64;
        let integrators: &[Integrator] = match system {
            System::DampedSheet(_) => &[Integrator::FbEuler],
            _ => &[
                Integrator::FbEuler,
                Integrator::Rk4,
                Integrator::Euler,
                Integrator::ImplicitEuler,
                Integrator::FastImplicit,
            ],
        };
        for &integ in integrators {
            let (theory, measured) = theory_and_measured(system, integ, w, &bound)?;
            let rel = if theory > 0.0 && theory.is_finite() {
                measured / theory - 1.0
            } else {
                f64::NAN
            };
            let row = BoundRow {
                system: name.into(),
                integrator: integ.name().into(),
                stretch_stiffness: stretch,
                lambda_max: lam,
                theory_dt: theory,
                measured_dt: measured,
                rel_diff: rel,
                per_particle_dt: bound.dt_for(integ) as f64,
            };
            log(&format!(
                "{name} k={stretch}: {} theory {:.4e} measured {:.4e} ({:+.2}%), per-particle {:.4e}",
                integ.name(),
                theory,
                measured,
                100.0 * rel,
                row.per_particle_dt
            ));
            rows.push(row);
        }
    }
    Ok(rows)
}

/// Log-spaced sample steps up to `total` (about 30 per decade).
fn sample_steps(total: usize) -> Vec<usize> {
    let mut v: Vec<usize> = Vec::new();
    let mut k = 0.0f64;
    loop {
        let s = 10f64.powf(k / 30.0).round() as usize;
        if s > total {
            break;
        }
        if v.last() != Some(&s) {
            v.push(s);
        }
        k += 1.0;
    }
    if v.last() != Some(&total) {
        v.push(total);
    }
    v
}

/// One long run: energy at log-spaced steps (stops at a rollback).
#[derive(Clone, Debug, Serialize)]
pub struct EnergyTrace {
    /// The system.
    pub system: String,
    /// Integrator.
    pub integrator: String,
    /// Substep, s.
    pub dt: f64,
    /// Substeps run (fewer than asked when the run blew up).
    pub steps: usize,
    /// (step, energy in J).
    pub samples: Vec<(usize, f64)>,
    /// Largest |E/E₀ − 1| over the run.
    pub max_drift: f64,
    /// |E/E₀ − 1| at the end.
    pub final_drift: f64,
    /// CPU seconds.
    pub cpu_seconds: f64,
}

fn trace(
    system: &str,
    mut sim: Simulation,
    integ: Integrator,
    dt: f64,
    total: usize,
) -> Result<EnergyTrace, StudyError> {
    let e0 = sim.energy().total();
    let mut samples = vec![(0, e0)];
    let mut done = 0;
    let c0 = output::cpu_seconds();
    for s in sample_steps(total) {
        step_exact(&mut sim, dt, s - done, 50_000)?;
        done = s;
        if sim.stats().non_finite_events > 0 {
            break;
        }
        samples.push((s, sim.energy().total()));
    }
    let drift = |e: f64| (e / e0 - 1.0).abs();
    let max_drift = samples.iter().map(|p| drift(p.1)).fold(0.0, f64::max);
    Ok(EnergyTrace {
        system: system.into(),
        integrator: integ.name().into(),
        dt,
        steps: samples.last().map_or(0, |p| p.0),
        final_drift: drift(samples.last().map_or(e0, |p| p.1)),
        max_drift,
        samples,
        cpu_seconds: output::cpu_seconds() - c0,
    })
}

/// The long runs.
pub fn long_runs(log: &mut dyn FnMut(&str)) -> Result<Vec<EnergyTrace>, StudyError> {
    let mut out = Vec::new();
    let omega = ((scenes::OSC_STIFFNESS / scenes::OSC_MASS) as f64).sqrt();
    let dt = 0.1 / omega;
    for integ in Integrator::ALL {
        let mut sim = scenes::oscillator(
            scenes::OSC_MASS,
            scenes::OSC_STIFFNESS,
            integ,
            (dt * (1.0 + 1e-6)) as Real,
        )?;
        scenes::displace(&mut sim, scenes::OSC_AMPLITUDE);
        let t = trace("spring-mass", sim, integ, dt, 1_000_000)?;
        log(&format!(
            "spring-mass {}: {} steps, max drift {:.3e}, final {:.3e}, {:.1} CPU s",
            integ.name(),
            t.steps,
            t.max_drift,
            t.final_drift,
            t.cpu_seconds
        ));
        out.push(t);
    }
    let n = 10;
    let probe = free_sheet(n, 1.0, Pins::None, Integrator::FbEuler, 0.0)?;
    let s = probe.state();
    let lam = lambda_max(
        &probe.cloth().springs,
        probe.masses(),
        &s.x,
        &s.y,
        &s.z,
        0.0,
        2000,
    );
    let dt = 0.5 * 2.0 / lam.sqrt();
    for integ in Integrator::ALL {
        // Backward Euler's solve and explicit Euler's blow-up need no million steps to show.
        let steps = match integ {
            Integrator::FbEuler | Integrator::Rk4 => 1_000_000,
            _ => 100_000,
        };
        let mut sim = free_sheet(n, 1.0, Pins::None, integ, (dt * (1.0 + 1e-6)) as Real)?;
        perturb(&mut sim, 2e-3, 11);
        let t = trace("free sheet 10x10", sim, integ, dt, steps)?;
        log(&format!(
            "free sheet {}: dt {:.3e} s, {} steps, max drift {:.3e}, final {:.3e}, {:.1} CPU s",
            integ.name(),
            dt,
            t.steps,
            t.max_drift,
            t.final_drift,
            t.cpu_seconds
        ));
        out.push(t);
    }
    Ok(out)
}

fn fmt_dt(v: f64) -> String {
    if v.is_infinite() {
        "inf".into()
    } else {
        format!("{v:.4e}")
    }
}

/// The bisection table (CSV and Markdown).
fn bounds_table(rows: &[BoundRow]) -> Table {
    let mut t = Table::new(&[
        "system",
        "integrator",
        "stretch_N_per_m",
        "lambda_max_per_s2",
        "theory_dt_s",
        "bisection_dt_s",
        "diff_percent",
        "per_particle_dt_s",
    ]);
    for r in rows {
        t.push(vec![
            r.system.clone(),
            r.integrator.clone(),
            format!("{}", r.stretch_stiffness),
            format!("{:.4e}", r.lambda_max),
            fmt_dt(r.theory_dt),
            fmt_dt(r.measured_dt),
            if r.rel_diff.is_finite() {
                format!("{:+.2}", 100.0 * r.rel_diff)
            } else {
                "-".into()
            },
            fmt_dt(r.per_particle_dt),
        ]);
    }
    t
}

/// The energy traces (every sample) and their summary (one row a run).
fn energy_tables(traces: &[EnergyTrace]) -> (Table, Table) {
    let mut e = Table::new(&[
        "system",
        "integrator",
        "dt_s",
        "step",
        "energy_J",
        "rel_drift",
    ]);
    let mut d = Table::new(&[
        "system",
        "integrator",
        "dt_s",
        "steps",
        "max_rel_drift",
        "final_rel_drift",
        "cpu_s",
    ]);
    for tr in traces {
        let e0 = tr.samples[0].1;
        for (s, en) in &tr.samples {
            e.push(vec![
                tr.system.clone(),
                tr.integrator.clone(),
                format!("{:.4e}", tr.dt),
                s.to_string(),
                format!("{en:.9e}"),
                format!("{:.3e}", en / e0 - 1.0),
            ]);
        }
        d.push(vec![
            tr.system.clone(),
            tr.integrator.clone(),
            format!("{:.4e}", tr.dt),
            tr.steps.to_string(),
            format!("{:.3e}", tr.max_drift),
            format!("{:.3e}", tr.final_drift),
            format!("{:.2}", tr.cpu_seconds),
        ]);
    }
    (e, d)
}

/// The log-log plots of the energy drift, one per system.
fn plot_energy(out: &Path, traces: &[EnergyTrace]) -> Result<(), StudyError> {
    for (system, file, title) in [
        (
            "spring-mass",
            "energy_drift_oscillator.svg",
            "Undamped spring–mass, ω·dt = 0.1: |E/E0 − 1|",
        ),
        (
            "free sheet 10x10",
            "energy_drift_sheet.svg",
            "Unpinned undamped sheet, dt = bound/2: |E/E0 − 1|",
        ),
    ] {
        let series: Vec<Series> = traces
            .iter()
            .filter(|t| t.system == system)
            .map(|t| {
                let e0 = t.samples[0].1;
                Series {
                    name: t.integrator.clone(),
                    points: t
                        .samples
                        .iter()
                        .skip(1)
                        .map(|(s, en)| (*s as f64, (en / e0 - 1.0).abs().max(1e-16)))
                        .collect(),
                    points_only: false,
                }
            })
            .collect();
        output::plot_loglog(&out.join(file), title, "substep", "|E/E0 - 1|", &series)?;
    }
    Ok(())
}

/// Run the study; write `stability_bounds.{csv,md,json}`, `energy_drift.{csv,json}` and the
/// plots `energy_drift_*.svg` into `out`. Returns the Markdown tables.
pub fn run(out: &Path, log: &mut dyn FnMut(&str)) -> Result<String, StudyError> {
    let rows = bounds(log)?;
    let t = bounds_table(&rows);
    output::write_text(&out.join("stability_bounds.csv"), &t.csv())?;
    output::write_text(&out.join("stability_bounds.md"), &t.markdown())?;
    let traces = long_runs(log)?;
    let (e, d) = energy_tables(&traces);
    output::write_text(&out.join("energy_drift.csv"), &e.csv())?;
    output::write_text(&out.join("energy_drift_summary.md"), &d.markdown())?;
    output::write_json(
        &out.join("stability.json"),
        &serde_json::json!({ "bounds": rows, "energy": traces }),
    )?;
    plot_energy(out, &traces)?;
    let mut text = String::new();
    let _ = writeln!(text, "{}", t.markdown());
    let _ = writeln!(text, "{}", d.markdown());
    Ok(text)
}
