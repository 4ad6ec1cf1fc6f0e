//! Model only what a scene needs: on the skirt scene, what capsule culling, the broad phase and
//! the automatic substep save, and what (if anything) they cost in accuracy.
//!
//! Every configuration runs the accuracy study's skirt scene (FB Euler, 3 s of dance) and is
//! compared with the converged reference run and with the brute-force configuration (every
//! capsule, every pair, automatic substep). Culling and the broad phase are conservative by
//! design, so their difference from brute force should be zero or at the level of `f32`
//! round-off; the fixed substeps and the one-capsule-per-bone body change the answer.

use std::path::Path;

use serde::Serialize;

use crate::sim::{BodyModel, Integrator, Real, SimParams};
use crate::skeleton::demo::HulaDancer;
use crate::study::accuracy::{self, skirt_error, SKIRT_SECONDS};
use crate::study::output::{self, Table};
use crate::study::scenes::{self, FRAME};
use crate::study::StudyError;

/// One configuration's result.
#[derive(Clone, Debug, Serialize)]
pub struct CullRow {
    /// What was switched.
    pub config: String,
    /// Substep, s.
    pub dt: f64,
    /// Capsules in the scene.
    pub capsules_total: usize,
    /// Mean capsules active per frame.
    pub capsules_active: f64,
    /// Particle–capsule pairs tested per substep.
    pub pairs_per_substep: f64,
    /// CPU seconds per simulated second.
    pub cpu_per_sim_second: f64,
    /// Brute force's CPU time over this one's.
    pub speedup: f64,
    /// RMS error against the converged reference, m.
    pub err_rms: f64,
    /// Max error against the converged reference, m.
    pub err_max: f64,
    /// RMS difference from brute force, m.
    pub diff_rms: f64,
    /// Max difference from brute force, m.
    pub diff_max: f64,
    /// Deepest penetration into the body, m.
    pub max_penetration: f64,
    /// No rollback.
    pub stable: bool,
}

/// Run the study; write `culling.{csv,md,json}` into `out`; return the Markdown table.
pub fn run(out: &Path, log: &mut dyn FnMut(&str)) -> Result<String, StudyError> {
    let dancer = HulaDancer::default();
    let (reference, r, bound) = accuracy::skirt_reference(&dancer)?;
    log(&format!(
        "skirt reference: {} (self-difference RMS {:.2e} m, max {:.2e} m)",
        r.method, r.self_rms, r.self_max
    ));
    let configs = configs();
    let mut rows: Vec<CullRow> = Vec::new();
    let mut brute: Option<(Vec<Vec<[f64; 3]>>, f64)> = None;
    for (name, params, body) in configs {
        let out_run = match body {
            None => accuracy::skirt_run(&dancer, params)?,
            Some(b) => {
                let mut sim = scenes::skirt(&dancer, params)?;
                sim.set_body(b);
                // Re-dress on the new body so both start alike.
                sim.reset_on_body(&dancer.pose_at(scenes::SKIRT_START));
                accuracy::skirt_run_from(&dancer, sim)?
            }
        };
        let err = skirt_error(&out_run.samples, &reference);
        let cpu_per = out_run.cpu / SKIRT_SECONDS;
        let (diff, speedup) = match &brute {
            None => {
                brute = Some((out_run.samples.clone(), cpu_per));
                (output::ErrorAcc::default(), 1.0)
            }
            Some((b, c)) => (skirt_error(&out_run.samples, b), c / cpu_per),
        };
        let st = out_run.sim.stats();
        let frames = st.frames.max(1) as f64;
        let row = CullRow {
            config: name,
            dt: out_run.sim.substep_dt() as f64,
            capsules_total: out_run.sim.capsules().len(),
            capsules_active: out_run.capsules_active as f64 / frames,
            pairs_per_substep: out_run.pairs_tested as f64 / st.substeps.max(1) as f64,
            cpu_per_sim_second: cpu_per,
            speedup,
            err_rms: err.rms(),
            err_max: err.max(),
            diff_rms: diff.rms(),
            diff_max: diff.max(),
            max_penetration: out_run.max_penetration,
            // (Re-dressing on another body counts as a reset; only rollbacks mean instability.)
            stable: st.non_finite_events == 0,
        };
        log(&format!(
            "{}: {:.3} CPU s/s ({:.2}x), err RMS {:.2e} m, diff from brute force max {:.2e} m",
            row.config, row.cpu_per_sim_second, row.speedup, row.err_rms, row.diff_max
        ));
        rows.push(row);
    }
    let _ = bound;
    let t = table(&rows);
    output::write_text(&out.join("culling.csv"), &t.csv())?;
    output::write_text(&out.join("culling.md"), &t.markdown())?;
    output::write_json(
        &out.join("culling.json"),
        &serde_json::json!({"reference": r, "rows": rows}),
    )?;
    Ok(t.markdown())
}

/// The configurations compared, brute force first: (name, parameters, another body).
fn configs() -> Vec<(String, SimParams, Option<BodyModel>)> {
    let base = scenes::skirt_params(Integrator::FbEuler, 0.0);
    let with = |cull: bool, broad: bool, dt: Real| SimParams {
        cull_capsules: cull,
        broad_phase: broad,
        dt,
        ..base
    };
    let fixed_safe: Real = 1.0e-4;
    let fixed_32 = scenes::dt_for_substeps(FRAME, 32);
    vec![
        (
            "all capsules, no broad phase, auto dt".into(),
            with(false, false, 0.0),
            None,
        ),
        (
            "all capsules, broad phase, auto dt".into(),
            with(false, true, 0.0),
            None,
        ),
        (
            "culled capsules, no broad phase, auto dt".into(),
            with(true, false, 0.0),
            None,
        ),
        (
            "culled + broad phase, auto dt (default)".into(),
            with(true, true, 0.0),
            None,
        ),
        (
            format!("culled + broad phase, fixed dt {fixed_safe:.0e} s"),
            with(true, true, fixed_safe),
            None,
        ),
        (
            "culled + broad phase, fixed dt 1/1920 s (32/frame)".into(),
            with(true, true, fixed_32),
            None,
        ),
        (
            "one capsule per bone (unsplit body), default".into(),
            with(true, true, 0.0),
            Some(BodyModel::default_adult().unsplit()),
        ),
    ]
}

/// The rows as a table (CSV and Markdown).
fn table(rows: &[CullRow]) -> Table {
    let mut t = Table::new(&[
        "configuration",
        "dt_s",
        "capsules",
        "active_per_frame",
        "pairs_per_substep",
        "cpu_s_per_sim_s",
        "speedup",
        "err_rms_m",
        "err_max_m",
        "diff_vs_brute_max_m",
        "max_penetration_m",
        "stable",
    ]);
    for r in rows {
        t.push(vec![
            r.config.clone(),
            format!("{:.3e}", r.dt),
            r.capsules_total.to_string(),
            format!("{:.1}", r.capsules_active),
            format!("{:.0}", r.pairs_per_substep),
            format!("{:.3}", r.cpu_per_sim_second),
            format!("{:.2}", r.speedup),
            format!("{:.2e}", r.err_rms),
            format!("{:.2e}", r.err_max),
            format!("{:.2e}", r.diff_max),
            format!("{:.2e}", r.max_penetration),
            r.stable.to_string(),
        ]);
    }
    t
}
