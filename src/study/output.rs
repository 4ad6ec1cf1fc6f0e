//! Measuring and writing: process CPU time, error metrics, CSV/JSON/Markdown files, SVG plots.

use std::fmt::Write as _;
use std::path::Path;

use plotters::prelude::*;
use serde::Serialize;

use crate::sim::{Simulation, Stats};
use crate::study::StudyError;

/// CPU time of the whole process so far, s (user + system, all threads).
pub fn cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant the kernel knows.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return 0.0;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// Particle positions in `f64`.
pub fn positions(sim: &Simulation) -> Vec<[f64; 3]> {
    let s = sim.state();
    (0..s.x.len())
        .map(|i| [s.x[i] as f64, s.y[i] as f64, s.z[i] as f64])
        .collect()
}

/// Running RMS and max of particle distances to a reference (over particles and samples).
#[derive(Clone, Copy, Debug, Default)]
pub struct ErrorAcc {
    sum2: f64,
    count: u64,
    max: f64,
}

impl ErrorAcc {
    /// Add the distances between two position sets (same length).
    pub fn add(&mut self, got: &[[f64; 3]], want: &[[f64; 3]]) {
        for (a, b) in got.iter().zip(want) {
            let d2 = (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2);
            let d2 = if d2.is_finite() { d2 } else { f64::INFINITY };
            self.sum2 += d2;
            self.count += 1;
            self.max = self.max.max(d2.sqrt());
        }
    }
    /// Root mean square distance, m.
    pub fn rms(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            (self.sum2 / self.count as f64).sqrt()
        }
    }
    /// Largest distance, m.
    pub fn max(&self) -> f64 {
        self.max
    }
}

/// One run of a sweep: a scene, an integrator, a substep; its error, cost and stability.
#[derive(Clone, Debug, Serialize)]
pub struct Run {
    /// Scene name.
    pub scene: String,
    /// Integrator name.
    pub integrator: String,
    /// Substep, s.
    pub dt: f64,
    /// `dt` over FB Euler's per-particle bound (with the safety factor 1).
    pub dt_over_bound: f64,
    /// Substeps taken.
    pub substeps: u64,
    /// Particles.
    pub particles: usize,
    /// Simulated time, s.
    pub sim_seconds: f64,
    /// Process CPU time of the run, s.
    pub cpu_seconds: f64,
    /// CPU seconds per simulated second.
    pub cpu_per_sim_second: f64,
    /// Particle-substeps per CPU second.
    pub particle_substeps_per_s: f64,
    /// RMS particle distance to the reference, m.
    pub err_rms: f64,
    /// Largest particle distance to the reference, m.
    pub err_max: f64,
    /// Stable: no rollback, finite, within the scene's plausibility bound.
    pub stable: bool,
    /// Frames rolled back by the engine's non-finite guard.
    pub rollbacks: u64,
}

impl Run {
    /// Fill the cost fields from the CPU time and the engine's counters.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        scene: &str,
        integrator: &str,
        dt: f64,
        bound: f64,
        stats: Stats,
        particles: usize,
        sim_seconds: f64,
        cpu: f64,
        err: &ErrorAcc,
        plausible: bool,
    ) -> Run {
        let cpu = cpu.max(1e-9);
        let stable =
            stats.non_finite_events == 0 && stats.resets == 0 && err.max().is_finite() && plausible;
        Run {
            scene: scene.into(),
            integrator: integrator.into(),
            dt,
            dt_over_bound: dt / bound,
            substeps: stats.substeps,
            particles,
            sim_seconds,
            cpu_seconds: cpu,
            cpu_per_sim_second: cpu / sim_seconds,
            particle_substeps_per_s: particles as f64 * stats.substeps as f64 / cpu,
            err_rms: err.rms(),
            err_max: err.max(),
            stable,
            rollbacks: stats.non_finite_events,
        }
    }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> StudyError + '_ {
    move |source| StudyError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Write a text file, creating its directory.
pub fn write_text(path: &Path, text: &str) -> Result<(), StudyError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    }
    std::fs::write(path, text).map_err(io_err(path))
}

/// Write serialisable rows as pretty JSON.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), StudyError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| StudyError::Io {
        path: path.display().to_string(),
        source: std::io::Error::other(e),
    })?;
    write_text(path, &(text + "\n"))
}

/// A table: header and rows of cells, for CSV and Markdown.
#[derive(Clone, Debug, Default)]
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// Rows.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these columns.
    pub fn new(header: &[&str]) -> Table {
        Table {
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }
    /// Add a row.
    pub fn push(&mut self, row: Vec<String>) {
        self.rows.push(row);
    }
    /// Comma-separated values (cells never contain commas here).
    pub fn csv(&self) -> String {
        let mut s = self.header.join(",") + "\n";
        for r in &self.rows {
            s += &(r.join(",") + "\n");
        }
        s
    }
    /// A GitHub Markdown table.
    pub fn markdown(&self) -> String {
        let mut s = format!("| {} |\n", self.header.join(" | "));
        let _ = writeln!(s, "|{}", "---|".repeat(self.header.len()));
        for r in &self.rows {
            let _ = writeln!(s, "| {} |", r.join(" | "));
        }
        s
    }
}

/// The sweep table of [`Run`]s.
pub fn runs_table(runs: &[Run]) -> Table {
    let mut t = Table::new(&[
        "scene",
        "integrator",
        "dt_s",
        "dt_over_bound",
        "substeps",
        "cpu_s",
        "cpu_per_sim_s",
        "particle_substeps_per_s",
        "err_rms_m",
        "err_max_m",
        "stable",
    ]);
    for r in runs {
        t.push(vec![
            r.scene.clone(),
            r.integrator.clone(),
            format!("{:.4e}", r.dt),
            format!("{:.3}", r.dt_over_bound),
            r.substeps.to_string(),
            format!("{:.4}", r.cpu_seconds),
            format!("{:.4e}", r.cpu_per_sim_second),
            format!("{:.3e}", r.particle_substeps_per_s),
            format!("{:.3e}", r.err_rms),
            format!("{:.3e}", r.err_max),
            r.stable.to_string(),
        ]);
    }
    t
}

/// One line of a plot.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend.
    pub name: String,
    /// Points (x, y); non-positive or non-finite points are left out (log axes).
    pub points: Vec<(f64, f64)>,
    /// Draw points only (no line).
    pub points_only: bool,
}

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// A point a log-log plot can show: both coordinates positive and finite.
fn plottable(p: &&(f64, f64)) -> bool {
    p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite()
}

/// The plotted ranges (x0, x1, y0, y1) in log10 units; None without a plottable point.
fn log_bounds(series: &[Series]) -> Option<(f64, f64, f64, f64)> {
    let all: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().filter(plottable).copied())
        .collect();
    if all.is_empty() {
        return None;
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in &all {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    // Drawn on linear axes of log10 values (plotters labels only whole decades on its log axes,
    // which leaves a plot spanning less than one decade unlabelled); padded so the extreme
    // points are not on the frame.
    Some((
        x0.log10() - 0.15,
        x1.log10() + 0.15,
        y0.log10() - 0.2,
        y1.log10() + 0.2,
    ))
}

/// A log–log plot of several series as an SVG file.
pub fn plot_loglog(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), StudyError> {
    let perr = |e: String| StudyError::Plot {
        path: path.display().to_string(),
        what: e,
    };
    let (x0, x1, y0, y1) =
        log_bounds(series).ok_or_else(|| perr("no positive finite points".into()))?;
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    }
    let root = SVGBackend::new(path, (800, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(e.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| perr(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_labels(12)
        .y_labels(12)
        .x_label_formatter(&|v| format!("{:.1e}", 10f64.powf(*v)))
        .y_label_formatter(&|v| format!("{:.1e}", 10f64.powf(*v)))
        .draw()
        .map_err(|e| perr(e.to_string()))?;
    for (k, s) in series.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(plottable)
            .map(|p| (p.0.log10(), p.1.log10()))
            .collect();
        if !s.points_only {
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(|e| perr(e.to_string()))?;
        }
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
            .map_err(|e| perr(e.to_string()))?
            .label(s.name.clone())
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| perr(e.to_string()))?;
    root.present().map_err(|e| perr(e.to_string()))?;
    Ok(())
}

/// Error against cost of a sweep, one series per integrator (stable runs only), as SVG.
/// A positive `floor` is drawn as a flat line across the cost range (the predictability floor).
pub fn plot_error_vs_cost(
    path: &Path,
    title: &str,
    runs: &[Run],
    floor: f64,
) -> Result<(), StudyError> {
    let mut names: Vec<&str> = Vec::new();
    for r in runs {
        if !names.contains(&r.integrator.as_str()) {
            names.push(&r.integrator);
        }
    }
    let mut series: Vec<Series> = names
        .iter()
        .map(|n| {
            let mut pts: Vec<(f64, f64)> = runs
                .iter()
                .filter(|r| r.integrator == *n && r.stable)
                .map(|r| (r.cpu_per_sim_second, r.err_rms))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            Series {
                name: n.to_string(),
                points: pts,
                points_only: false,
            }
        })
        .filter(|s| !s.points.is_empty())
        .collect();
    if floor > 0.0 {
        let xs = runs
            .iter()
            .filter(|r| r.stable)
            .map(|r| r.cpu_per_sim_second);
        let (lo, hi) = xs.fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
        series.push(Series {
            name: "predictability floor (1 µm nudge)".into(),
            points: vec![(lo, floor), (hi, floor)],
            points_only: false,
        });
    }
    plot_loglog(
        path,
        title,
        "CPU seconds per simulated second",
        "RMS particle error (m)",
        &series,
    )
}
