//! Speed against error: every integrator over a sweep of substeps on three scenes with known
//! answers.
//!
//! - `oscillator`: one undamped spring–mass (ω = 100 rad/s) for 2 s against `A cos ωt`, the
//!   error sampled at every frame;
//! - `sheet` and `stiff_sheet`: a sheet pinned at two corners settling under gravity for
//!   [`SETTLE_SECONDS`] from its flat rest shape, against the static equilibrium of the same
//!   spring net ([`crate::study::equilibrium`], to 1e-9); the stiff one has 50× cotton's
//!   stiffness, where an explicit substep must be 7× shorter;
//! - `skirt`: the default skirt on the default body dancing the demo hula for
//!   [`SKIRT_SECONDS`], against a converged FB Euler run (its own difference from a run at half
//!   its substep is reported as the reference's error), sampled every 0.1 s.
//!
//! Every run is one process-CPU-time measurement of the whole run (building excluded).

use std::path::Path;

use serde::Serialize;

use crate::sim::{Integrator, Real, SimParams, Simulation};
use crate::skeleton::demo::HulaDancer;
use crate::study::output::{self, positions, ErrorAcc, Run};
use crate::study::scenes::{self, dt_for_substeps, zero_pose, FRAME};
use crate::study::{equilibrium, StudyError};

/// Simulated time of the oscillator runs, s.
pub const OSC_SECONDS: f64 = 2.0;
/// Simulated time of the settling sheet runs, s.
pub const SETTLE_SECONDS: f64 = 1.0;
/// Simulated time of the skirt runs, s.
pub const SKIRT_SECONDS: f64 = 3.0;
/// Spring damping ratio of the settling sheets.
pub const SHEET_DAMPING: Real = 0.3;
/// Stiffness factor of the stiff sheet.
pub const STIFF_SCALE: Real = 50.0;
/// Settling time of the run the equilibrium solve starts from, s.
pub const SETTLE_REFERENCE_SECONDS: f64 = 8.0;
/// Most substeps per frame of an explicit sheet run.
pub const MAX_EXPLICIT_SUBSTEPS: usize = 1500;
/// Most substeps per frame of a backward Euler run.
pub const MAX_IMPLICIT_SUBSTEPS: usize = 64;
/// Frames between skirt error samples (0.1 s).
const SKIRT_SAMPLE_FRAMES: usize = 6;

/// What the reference of a scene is and how good it is.
#[derive(Clone, Debug, Serialize)]
pub struct Reference {
    /// Scene.
    pub scene: String,
    /// How it was made.
    pub method: String,
    /// Its own error estimate, m (RMS), and max.
    pub self_rms: f64,
    /// Its own error estimate, m (max).
    pub self_max: f64,
    /// Newton residual (N) for an equilibrium, else 0.
    pub residual: f64,
    /// Predictability floor, m (RMS): how far the reference itself moves when one particle is
    /// nudged by 1 µm at the start (0 for a non-chaotic scene).
    pub floor_rms: f64,
    /// Predictability floor, m (max).
    pub floor_max: f64,
}

/// Everything the accuracy study measured.
#[derive(Clone, Debug, Serialize)]
pub struct AccuracyResult {
    /// All runs.
    pub runs: Vec<Run>,
    /// The references.
    pub references: Vec<Reference>,
}

/// Frames of [`FRAME`] in `seconds`.
pub fn frames(seconds: f64) -> usize {
    (seconds / FRAME).round() as usize
}

/// Substeps per frame to sweep, from `lo` up to `hi`, doubling.
fn doubling(lo: usize, hi: usize) -> Vec<usize> {
    let mut v = vec![];
    let mut n = lo.max(1);
    while n <= hi {
        v.push(n);
        n *= 2;
    }
    v
}

/// `n_bound` (the fewest substeps per frame within FB Euler's bound) times 1/2, 1, 2, 4, …
/// up to `hi_factor`, and at most `cap`; 1/2 is over the bound on purpose.
fn around_bound(n_bound: usize, hi_factor: usize, cap: usize) -> Vec<usize> {
    let mut v = vec![(n_bound / 2).max(1)];
    let mut f = 1;
    while f <= hi_factor && n_bound * f <= cap {
        v.push(n_bound * f);
        f *= 2;
    }
    v.dedup();
    v
}

/// The spring–mass sweep.
pub fn oscillator(runs: &mut Vec<Run>, log: &mut dyn FnMut(&str)) -> Result<(), StudyError> {
    let omega = ((scenes::OSC_STIFFNESS / scenes::OSC_MASS) as f64).sqrt();
    let a = scenes::OSC_AMPLITUDE as f64;
    for integ in Integrator::ALL {
        for n in doubling(1, 1024) {
            let mut sim = scenes::oscillator(
                scenes::OSC_MASS,
                scenes::OSC_STIFFNESS,
                integ,
                dt_for_substeps(FRAME, n),
            )?;
            let rest = sim.state().x[1] as f64;
            scenes::displace(&mut sim, scenes::OSC_AMPLITUDE);
            let pose = zero_pose();
            let mut err = ErrorAcc::default();
            let mut worst: f64 = 0.0;
            let c0 = output::cpu_seconds();
            for f in 1..=frames(OSC_SECONDS) {
                sim.step_frame(&pose, FRAME)?;
                let t = f as f64 * FRAME;
                let want = [rest + a * (omega * t).cos(), 0.0, 0.0];
                let s = sim.state();
                let got = [s.x[1] as f64, s.y[1] as f64, s.z[1] as f64];
                worst = worst.max((got[0] - rest).abs());
                err.add(&[got], &[want]);
            }
            let cpu = output::cpu_seconds() - c0;
            let run = Run::new(
                "oscillator",
                integ.name(),
                sim.substep_dt() as f64,
                sim.stability().dt_fb_euler as f64,
                sim.stats(),
                1,
                OSC_SECONDS,
                cpu,
                &err,
                // FB Euler's discrete orbit is an ellipse up to 1/√(1 − (ωdt/2)²) wider than
                // the circle; beyond 3× the amplitude the energy has grown.
                worst <= 3.0 * a,
            );
            runs.push(run);
        }
    }
    log(&format!("oscillator: {} runs", runs.len()));
    Ok(())
}

/// The settling-sheet sweep for one stiffness; returns its reference.
pub fn sheet(
    name: &str,
    scale: Real,
    runs: &mut Vec<Run>,
    log: &mut dyn FnMut(&str),
) -> Result<Reference, StudyError> {
    // Reference: settle with FB Euler for a long time, then Newton on the spring energy.
    let probe = scenes::pinned_sheet(scale, SHEET_DAMPING, Integrator::FbEuler, 0.0)?;
    let bound = probe.stability().dt_fb_euler as f64;
    let n_bound = (FRAME / bound).ceil() as usize;
    let mut settle = scenes::pinned_sheet(
        scale,
        SHEET_DAMPING,
        Integrator::FbEuler,
        dt_for_substeps(FRAME, (5 * n_bound).div_ceil(4)),
    )?;
    for _ in 0..frames(SETTLE_REFERENCE_SECONDS) {
        settle.step_frame(&zero_pose(), FRAME)?;
    }
    let eq = equilibrium::solve(&settle, 1e-9, 200)?;
    let mut settled_err = ErrorAcc::default();
    settled_err.add(&positions(&settle), &eq.x);
    log(&format!(
        "{name}: FB Euler bound {bound:.3e} s ({n_bound} substeps/frame); equilibrium in {} Newton steps, residual {:.2e} N; {SETTLE_REFERENCE_SECONDS} s FB Euler run is {:.2e} m from it",
        eq.iterations,
        eq.residual,
        settled_err.max()
    ));
    for integ in Integrator::ALL {
        // Explicit schemes from just over their bound to 8× below it (at most
        // `MAX_EXPLICIT_SUBSTEPS` per frame); backward Euler from one substep per frame up to
        // `MAX_IMPLICIT_SUBSTEPS` (its substep costs ~200× an explicit one here).
        let list = match integ {
            Integrator::ImplicitEuler => doubling(1, MAX_IMPLICIT_SUBSTEPS.min(n_bound)),
            Integrator::FastImplicit => doubling(1, 16),
            _ => around_bound(n_bound, 8, MAX_EXPLICIT_SUBSTEPS),
        };
        for n in list {
            let mut sim =
                scenes::pinned_sheet(scale, SHEET_DAMPING, integ, dt_for_substeps(FRAME, n))?;
            let c0 = output::cpu_seconds();
            for _ in 0..frames(SETTLE_SECONDS) {
                sim.step_frame(&zero_pose(), FRAME)?;
            }
            let cpu = output::cpu_seconds() - c0;
            let mut err = ErrorAcc::default();
            err.add(&positions(&sim), &eq.x);
            let plausible = err.max() < scenes::SHEET_SIZE as f64;
            runs.push(Run::new(
                name,
                integ.name(),
                sim.substep_dt() as f64,
                bound,
                sim.stats(),
                sim.particle_count(),
                SETTLE_SECONDS,
                cpu,
                &err,
                plausible,
            ));
        }
    }
    Ok(Reference {
        scene: name.into(),
        method: format!(
            "static equilibrium by damped Newton (f64, dense Hessian), {} iterations from a {SETTLE_REFERENCE_SECONDS} s FB Euler settle",
            eq.iterations
        ),
        self_rms: 0.0,
        self_max: eq.last_step,
        residual: eq.residual,
        floor_rms: 0.0,
        floor_max: 0.0,
    })
}

/// Particle positions at each sample time.
pub type Samples = Vec<Vec<[f64; 3]>>;

/// Positions of a skirt run at every sample, and its run record.
pub struct SkirtRun {
    /// Positions at each sample.
    pub samples: Samples,
    /// The simulation at the end.
    pub sim: Simulation,
    /// CPU seconds of the stepping.
    pub cpu: f64,
    /// Active capsules summed over frames.
    pub capsules_active: u64,
    /// Particle–capsule pairs tested, summed over frames.
    pub pairs_tested: u64,
    /// Deepest penetration over all frames, m.
    pub max_penetration: f64,
}

/// Run the skirt scene with these parameters for [`SKIRT_SECONDS`].
pub fn skirt_run(dancer: &HulaDancer, params: SimParams) -> Result<SkirtRun, StudyError> {
    skirt_run_from(dancer, scenes::skirt(dancer, params)?)
}

/// Run a skirt simulation already dressed at [`scenes::SKIRT_START`] for [`SKIRT_SECONDS`].
pub fn skirt_run_from(dancer: &HulaDancer, mut sim: Simulation) -> Result<SkirtRun, StudyError> {
    let mut samples = Vec::new();
    let (mut active, mut pairs, mut pen) = (0u64, 0u64, 0.0f64);
    // Poses first, so the measured CPU time is the engine's alone.
    let poses: Vec<_> = (1..=frames(SKIRT_SECONDS))
        .map(|f| dancer.pose_at(scenes::SKIRT_START + f as f64 * FRAME))
        .collect();
    let c0 = output::cpu_seconds();
    for (k, pose) in poses.iter().enumerate() {
        let r = sim.step_frame(pose, FRAME)?;
        active += r.capsules_active as u64;
        pairs += r.pairs_tested;
        pen = pen.max(r.max_penetration as f64);
        if (k + 1) % SKIRT_SAMPLE_FRAMES == 0 {
            samples.push(positions(&sim));
        }
    }
    let cpu = output::cpu_seconds() - c0;
    Ok(SkirtRun {
        samples,
        sim,
        cpu,
        capsules_active: active,
        pairs_tested: pairs,
        max_penetration: pen,
    })
}

/// Error of a skirt run against reference samples.
pub fn skirt_error(run: &[Vec<[f64; 3]>], reference: &[Vec<[f64; 3]>]) -> ErrorAcc {
    let mut e = ErrorAcc::default();
    for (a, b) in run.iter().zip(reference) {
        e.add(a, b);
    }
    e
}

/// RMS over the samples of the skirt's shape aggregates against the reference, m: the
/// centroid (distance), the hem's mean height and the hem's mean radius about its own
/// centroid. The skirt is chaotic (see [`skirt_reference`]), so these, not particle
/// distances, say whether a run moves like the reference.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct ShapeError {
    /// Centroid of all particles.
    pub centroid_rms: f64,
    /// Mean hem height.
    pub hem_height_rms: f64,
    /// Mean hem radius (horizontal, about the hem centroid).
    pub hem_radius_rms: f64,
}

/// Centroid, hem height and hem radius of one sample (the skirt's hem is its last row:
/// particles `p` with `p % rows == rows − 1`, around-major layout).
fn shape(x: &[[f64; 3]], rows: usize) -> ([f64; 3], f64, f64) {
    let n = x.len().max(1) as f64;
    let mut c = [0.0; 3];
    for p in x {
        for a in 0..3 {
            c[a] += p[a] / n;
        }
    }
    let hem: Vec<&[f64; 3]> = x.iter().skip(rows - 1).step_by(rows).collect();
    let m = hem.len().max(1) as f64;
    let (hx, hy) = hem
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p[0] / m, b + p[1] / m));
    let height = hem.iter().map(|p| p[2]).sum::<f64>() / m;
    let radius = hem
        .iter()
        .map(|p| (p[0] - hx).hypot(p[1] - hy))
        .sum::<f64>()
        / m;
    (c, height, radius)
}

/// [`ShapeError`] of a skirt run (default skirt rows) against reference samples.
pub fn skirt_shape_error(run: &[Vec<[f64; 3]>], reference: &[Vec<[f64; 3]>]) -> ShapeError {
    let rows = crate::sim::SkirtSpec::default().rows.max(1);
    let (mut c2, mut h2, mut r2, mut k) = (0.0, 0.0, 0.0, 0.0);
    for (a, b) in run.iter().zip(reference) {
        let ((ca, ha, ra), (cb, hb, rb)) = (shape(a, rows), shape(b, rows));
        c2 += (0..3).map(|i| (ca[i] - cb[i]).powi(2)).sum::<f64>();
        h2 += (ha - hb).powi(2);
        r2 += (ra - rb).powi(2);
        k += 1.0;
    }
    let k: f64 = if k > 0.0 { k } else { 1.0 };
    ShapeError {
        centroid_rms: (c2 / k).sqrt(),
        hem_height_rms: (h2 / k).sqrt(),
        hem_radius_rms: (r2 / k).sqrt(),
    }
}

/// Substeps per frame of the skirt reference (the finer of the pair).
pub fn skirt_reference_substeps(bound: f64) -> usize {
    8 * (FRAME / bound).ceil() as usize
}

/// The skirt reference: FB Euler at 8× the bound's substeps per frame; its difference from the
/// run at half that many (convergence) and from itself with one particle nudged by 1 µm at the
/// start (the predictability floor: the skirt buckles into folds and its contacts amplify any
/// difference, so no run can be pointwise closer to "the" solution than this). Returns the
/// reference samples, the description and FB Euler's bound.
pub fn skirt_reference(dancer: &HulaDancer) -> Result<(Samples, Reference, f64), StudyError> {
    let probe = scenes::skirt(dancer, scenes::skirt_params(Integrator::FbEuler, 0.0))?;
    let bound = probe.stability().dt_fb_euler as f64;
    let n = skirt_reference_substeps(bound);
    let fine = skirt_run(
        dancer,
        scenes::skirt_params(Integrator::FbEuler, dt_for_substeps(FRAME, n)),
    )?;
    let half = skirt_run(
        dancer,
        scenes::skirt_params(Integrator::FbEuler, dt_for_substeps(FRAME, n / 2)),
    )?;
    let e = skirt_error(&half.samples, &fine.samples);
    let mut nudged = scenes::skirt(
        dancer,
        scenes::skirt_params(Integrator::FbEuler, dt_for_substeps(FRAME, n)),
    )?;
    let mut s = nudged.state().clone();
    let mid = s.x.len() / 2;
    s.x[mid] += 1e-6;
    nudged.set_state(&s);
    let nudged = skirt_run_from(dancer, nudged)?;
    let floor = skirt_error(&nudged.samples, &fine.samples);
    let reference = Reference {
        scene: "skirt".into(),
        method: format!(
            "FB Euler at {n} substeps/frame (dt {:.3e} s); the run at {} substeps/frame differs from it by the figures given",
            FRAME / n as f64,
            n / 2
        ),
        self_rms: e.rms(),
        self_max: e.max(),
        residual: 0.0,
        floor_rms: floor.rms(),
        floor_max: floor.max(),
    };
    Ok((fine.samples, reference, bound))
}

/// The skirt sweep.
pub fn skirt(
    runs: &mut Vec<Run>,
    shape_table: &mut Option<output::Table>,
    log: &mut dyn FnMut(&str),
) -> Result<Reference, StudyError> {
    let dancer = HulaDancer::default();
    let (reference, r, bound) = skirt_reference(&dancer)?;
    let n_bound = (FRAME / bound).ceil() as usize;
    log(&format!(
        "skirt: FB Euler bound {bound:.3e} s ({n_bound} substeps/frame); reference vs half its substeps RMS {:.2e} m, max {:.2e} m; vs itself nudged 1 µm RMS {:.2e} m, max {:.2e} m",
        r.self_rms, r.self_max, r.floor_rms, r.floor_max
    ));
    let mut shapes = output::Table::new(&[
        "integrator",
        "substeps/frame",
        "cpu s",
        "pointwise RMS m",
        "centroid RMS m",
        "hem height RMS m",
        "hem radius RMS m",
    ]);
    for integ in Integrator::ALL {
        // Budget: backward Euler up to 16 substeps per frame, RK4 up to 2× below the bound.
        let list = match integ {
            Integrator::ImplicitEuler => doubling(1, 16),
            Integrator::FastImplicit => doubling(1, 8),
            Integrator::Euler => around_bound(n_bound, 8, usize::MAX)[1..].to_vec(),
            Integrator::Rk4 => around_bound(n_bound, 2, usize::MAX),
            // (8× is the reference itself.)
            Integrator::FbEuler => around_bound(n_bound, 4, usize::MAX),
        };
        for n in list {
            let out = skirt_run(
                &dancer,
                scenes::skirt_params(integ, dt_for_substeps(FRAME, n)),
            )?;
            let err = skirt_error(&out.samples, &reference);
            let sh = skirt_shape_error(&out.samples, &reference);
            shapes.push(vec![
                integ.name().to_string(),
                n.to_string(),
                format!("{:.4}", out.cpu),
                format!("{:.3e}", err.rms()),
                format!("{:.3e}", sh.centroid_rms),
                format!("{:.3e}", sh.hem_height_rms),
                format!("{:.3e}", sh.hem_radius_rms),
            ]);
            runs.push(Run::new(
                "skirt",
                integ.name(),
                out.sim.substep_dt() as f64,
                bound,
                out.sim.stats(),
                out.sim.particle_count(),
                SKIRT_SECONDS,
                out.cpu,
                &err,
                err.max() < 0.5,
            ));
        }
    }
    *shape_table = Some(shapes);
    Ok(r)
}

/// Run the whole study and write `accuracy.{csv,json}` and one SVG plot per scene into `out`.
pub fn run(out: &Path, log: &mut dyn FnMut(&str)) -> Result<AccuracyResult, StudyError> {
    let mut runs = Vec::new();
    let mut references = vec![Reference {
        scene: "oscillator".into(),
        method: "analytic A cos(ωt)".into(),
        self_rms: 0.0,
        self_max: 0.0,
        residual: 0.0,
        floor_rms: 0.0,
        floor_max: 0.0,
    }];
    oscillator(&mut runs, log)?;
    references.push(sheet("sheet", 1.0, &mut runs, log)?);
    references.push(sheet("stiff_sheet", STIFF_SCALE, &mut runs, log)?);
    let mut shapes = None;
    references.push(skirt(&mut runs, &mut shapes, log)?);
    let result = AccuracyResult { runs, references };
    write(out, &result)?;
    if let Some(t) = shapes {
        output::write_text(&out.join("accuracy_skirt_shape.csv"), &t.csv())?;
    }
    Ok(result)
}

/// Write the result files of the study.
pub fn write(out: &Path, result: &AccuracyResult) -> Result<(), StudyError> {
    let table = output::runs_table(&result.runs);
    output::write_text(&out.join("accuracy.csv"), &table.csv())?;
    output::write_json(&out.join("accuracy.json"), result)?;
    let titles = [
        ("oscillator", "Spring–mass (ω = 100 rad/s, 2 s) vs analytic"),
        ("sheet", "Pinned sheet settling 1 s vs static equilibrium"),
        (
            "stiff_sheet",
            "Stiff pinned sheet (50× cotton) settling 1 s vs equilibrium",
        ),
        (
            "skirt",
            "Skirt on the hula dancer, 3 s, vs FB Euler at dt/8",
        ),
    ];
    for (scene, title) in titles {
        let runs: Vec<Run> = result
            .runs
            .iter()
            .filter(|r| r.scene == scene)
            .cloned()
            .collect();
        let floor = result
            .references
            .iter()
            .find(|r| r.scene == scene)
            .map_or(0.0, |r| r.floor_rms);
        if runs.iter().any(|r| r.stable) {
            output::plot_error_vs_cost(
                &out.join(format!("accuracy_{scene}.svg")),
                title,
                &runs,
                floor,
            )?;
        }
    }
    Ok(())
}
