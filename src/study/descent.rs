//! Block descent against the solvers kept: issue 11 named two candidates for a fast implicit
//! integrator, the local/global method (`fast_implicit`) and Vertex Block Descent, to be chosen
//! by a measured comparison. This study runs block descent (`sim::descent`, VBD's parallel
//! form) on the dancing skirt over a sweep of substeps and iterations, beside FB Euler,
//! `fast_implicit` and Newton–CG, against the accuracy study's converged reference.
//!
//! Cost is given twice: CPU seconds, and force sweeps a frame (an explicit substep and a descent
//! iteration are one sweep each), which no machine's noise moves.

use std::path::Path;

use crate::sim::descent::DescentConfig;
use crate::sim::{Integrator, Real, Simulation};
use crate::skeleton::demo::HulaDancer;
use crate::study::accuracy;
use crate::study::scenes::{self, dt_for_substeps, FRAME};
use crate::study::{output, StudyError};

/// The descent runs, `(substeps a frame, iterations a substep, Chebyshev ρ)`: 8 to 512 force
/// sweeps a frame, 128 (FB Euler's count) split four ways. Runs of 8 iterations take ρ 0.9:
/// at the default 0.99 they blew up (Chebyshev's estimate has to suit the run's length); the
/// last row shows a ρ above the default blowing up at 16.
pub const SETTINGS: [(usize, usize, Real); 9] = [
    (1, 8, 0.9),
    (1, 32, 0.99),
    (1, 128, 0.99),
    (4, 8, 0.9),
    (4, 32, 0.99),
    (8, 16, 0.99),
    (16, 8, 0.9),
    (4, 128, 0.99),
    (8, 16, 0.995),
];

/// One method at one setting.
struct Method {
    name: String,
    integrator: Integrator,
    substeps: usize,
    descent: Option<DescentConfig>,
}

/// Every row: FB Euler at its automatic substep, fast_implicit, Newton–CG at 1 and 4 substeps,
/// and block descent at [`SETTINGS`] (the default relaxation).
fn methods() -> Vec<Method> {
    let plain = |integrator: Integrator, substeps| Method {
        name: integrator.name().to_string(),
        integrator,
        substeps,
        descent: None,
    };
    let mut list = vec![
        plain(Integrator::FbEuler, 0),
        plain(Integrator::FastImplicit, 1),
        plain(Integrator::ImplicitEuler, 1),
        plain(Integrator::ImplicitEuler, 4),
    ];
    let descent = |substeps, iterations, rho| Method {
        name: "block_descent".into(),
        integrator: Integrator::ImplicitEuler,
        substeps,
        descent: Some(DescentConfig {
            iterations,
            rho,
            ..Default::default()
        }),
    };
    list.extend(SETTINGS.iter().map(|&(n, it, rho)| descent(n, it, rho)));
    list
}

/// Force sweeps a frame (explicit substeps or descent iterations; `-` for the methods whose
/// iteration is not a sweep) and solver iterations a frame, of a finished run.
fn work_per_frame(sim: &Simulation, m: &Method) -> (String, String) {
    let f = sim.stats().frames.max(1) as f64;
    let per = |n: u64| format!("{:.1}", n as f64 / f);
    match (m.integrator, m.descent) {
        (_, Some(_)) => (per(sim.descent_stats().iterations), "-".into()),
        (Integrator::FastImplicit, _) => ("-".into(), per(sim.solver_stats().iterations)),
        (Integrator::ImplicitEuler, _) => ("-".into(), per(sim.implicit_stats().iterations)),
        _ => (per(sim.stats().substeps), "-".into()),
    }
}

/// Run the study and write `descent.csv` into `out`; returns the table as Markdown.
pub fn run(out: &Path, log: &mut dyn FnMut(&str)) -> Result<String, StudyError> {
    let dancer = HulaDancer::default();
    let (reference, r, _) = accuracy::skirt_reference(&dancer)?;
    log(&format!(
        "reference: {} (RMS {:.2e} m against half its substeps)",
        r.method, r.self_rms
    ));
    let mut t = output::Table::new(&[
        "method",
        "substeps/frame",
        "iterations/substep",
        "rho",
        "relaxation",
        "force sweeps/frame",
        "solver iterations/frame",
        "cpu s",
        "pointwise RMS m",
        "centroid RMS m",
        "hem height RMS m",
        "hem radius RMS m",
        "fallbacks",
        "non-finite rollbacks",
    ]);
    for m in methods() {
        let dt = if m.substeps == 0 {
            0.0
        } else {
            dt_for_substeps(FRAME, m.substeps)
        };
        let mut sim = scenes::skirt(&dancer, scenes::skirt_params(m.integrator, dt))?;
        sim.set_block_descent(m.descent);
        let run = accuracy::skirt_run_from(&dancer, sim)?;
        let (sweeps, iterations) = work_per_frame(&run.sim, &m);
        let e = accuracy::skirt_error(&run.samples, &reference);
        let sh = accuracy::skirt_shape_error(&run.samples, &reference);
        let substeps = run.sim.stats().substeps as f64 / run.sim.stats().frames.max(1) as f64;
        let row = vec![
            m.name,
            format!("{substeps:.0}"),
            m.descent.map_or("-".into(), |c| c.iterations.to_string()),
            m.descent.map_or("-".into(), |c| c.rho.to_string()),
            m.descent.map_or("-".into(), |c| c.relaxation.to_string()),
            sweeps,
            iterations,
            format!("{:.3}", run.cpu),
            format!("{:.3e}", e.rms()),
            format!("{:.3e}", sh.centroid_rms),
            format!("{:.3e}", sh.hem_height_rms),
            format!("{:.3e}", sh.hem_radius_rms),
            run.sim.descent_stats().fallbacks.to_string(),
            run.sim.stats().non_finite_events.to_string(),
        ];
        log(&row.join(" "));
        t.push(row);
    }
    output::write_text(&out.join("descent.csv"), &t.csv())?;
    Ok(t.markdown())
}
