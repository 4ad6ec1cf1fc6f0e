//! cloth_bench: throughput, speed-versus-error and stability studies of the cloth engine.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Result};
use clap::{Parser, Subcommand};
use cloth_sim::sim::{scene, Integrator};
use cloth_sim::skeleton::{Pose, JOINT_COUNT};
use cloth_sim::study;

#[derive(Parser)]
#[command(
    name = "cloth_bench",
    about = "Speed, accuracy and stability studies of the cloth_sim engine"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Particle-substeps per second on the standard hanging-sheet scene (INTERFACE.md).
    Throughput {
        /// Grid side N (N×N particles).
        #[arg(long, default_value_t = 64)]
        grid: usize,
        /// Number of capsules.
        #[arg(long, default_value_t = 16)]
        capsules: usize,
        /// Integrator: fb_euler, euler, rk4, implicit_euler, fast_implicit.
        #[arg(long, default_value = "fb_euler")]
        integrator: String,
        /// Worker threads (0 = chosen from the particle count).
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Minimum measured wall time, s.
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Wall and CPU time of one frame of the default skirt (960 particles) on the built-in
    /// dancer, as the node runs it at `sim.rate_hz`: its default parameters (`body.fit`,
    /// `collision.projection`; FB Euler: ≈125 substeps at 60 Hz) and the cloud and mesh built
    /// from every frame. `--engine` times the engine's defaults alone (no fit, no projection,
    /// no output: ≈127 substeps), as wave 1 did.
    Frame {
        /// Integrator: fb_euler, euler, rk4, implicit_euler, fast_implicit.
        #[arg(long, default_value = "fb_euler")]
        integrator: String,
        /// Worker threads (0 = chosen from the particle count).
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Frames per second of dance.
        #[arg(long, default_value_t = 60.0)]
        rate: f64,
        /// Frames timed (after 60 frames of warm-up).
        #[arg(long, default_value_t = 600)]
        frames: usize,
        /// The engine's defaults alone instead of the node's configuration and output.
        #[arg(long)]
        engine: bool,
        /// One frame every 1/rate s of wall time, sleeping between frames as the node does,
        /// instead of back to back.
        #[arg(long)]
        paced: bool,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Error against cost for every integrator over a sweep of substeps (spring–mass, settling
    /// sheets, skirt on the dancer): CSV, JSON and SVG plots.
    Accuracy {
        /// Output directory [default: target/cloth_bench/<study>; `--out benches/results`
        /// rewrites the committed results].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Largest stable substep by bisection beside 2/√λmax, and energy over 10⁶ steps.
    Stability {
        /// Output directory [default: target/cloth_bench/<study>; `--out benches/results`
        /// rewrites the committed results].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// The dancing skirt: milliseconds per 60 Hz frame against particle count for FB Euler and
    /// fast_implicit (median and spread of repeats), solver counters, SVG plot.
    Skirt {
        /// Skirt sizes as COLUMNSxROWS.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "48x20,64x32,96x40,128x64,128x128"
        )]
        sizes: Vec<String>,
        /// Integrators.
        #[arg(long, value_delimiter = ',', default_value = "fb_euler,fast_implicit")]
        integrators: Vec<String>,
        /// Simulated seconds per repeat (FB Euler runs are capped at 40 frames above 4k particles).
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
        /// Repeats per point.
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Output directory.
        #[arg(long, default_value = "benches/results")]
        out: PathBuf,
    },
    /// Skirt scene: all capsules vs culled, broad phase on/off, fixed vs automatic substeps.
    Culling {
        /// Output directory [default: target/cloth_bench/<study>; `--out benches/results`
        /// rewrites the committed results].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// The dancing skirt by block descent (Vertex Block Descent's parallel form) over substeps
    /// and iterations, beside FB Euler, fast_implicit and Newton–CG: error against cost.
    Descent {
        /// Output directory [default: target/cloth_bench/<study>; `--out benches/results`
        /// rewrites the committed results].
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

fn main() {
    if let Err(e) = run(Cli::parse()) {
        eprintln!("cloth_bench: {e:#}");
        std::process::exit(2);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Throughput {
            grid,
            capsules,
            integrator,
            threads,
            seconds,
            json,
        } => {
            let Some(integ) = Integrator::from_name(&integrator) else {
                bail!("--integrator {integrator}: expected one of euler, fb_euler, rk4, implicit_euler");
            };
            if !(2..=1024).contains(&grid) {
                bail!("--grid {grid}: expected 2..=1024");
            }
            if capsules > 4096 {
                bail!("--capsules {capsules}: expected 0..=4096");
            }
            if threads > 64 {
                bail!("--threads {threads}: expected 0..=64 (0 = from the particle count)");
            }
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()?;
            pool.install(|| throughput(grid, capsules, integ, threads, seconds, json))
        }
        Command::Frame {
            integrator,
            threads,
            rate,
            frames,
            engine,
            paced,
            json,
        } => {
            let Some(integ) = Integrator::from_name(&integrator) else {
                bail!("--integrator {integrator}: expected one of euler, fb_euler, rk4, implicit_euler");
            };
            if threads > 64 {
                bail!("--threads {threads}: expected 0..=64 (0 = from the particle count)");
            }
            if !(rate.is_finite() && (1.0..=1000.0).contains(&rate)) {
                bail!("--rate {rate}: expected 1..=1000 Hz");
            }
            if !(1..=1_000_000).contains(&frames) {
                bail!("--frames {frames}: expected 1..=1000000");
            }
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()?;
            let run = study::frame::FrameRun {
                integrator: integ,
                threads,
                rate_hz: rate,
                frames,
                engine,
                paced,
            };
            pool.install(|| skirt_frames(&run, json))
        }
        Command::Accuracy { out } => accuracy(out),
        Command::Stability { out } => timed_study("stability", out, |o| {
            Ok(study::stability::run(o, &mut |m| eprintln!("{m}"))?)
        }),
        Command::Skirt {
            sizes,
            integrators,
            seconds,
            repeats,
            out,
        } => skirt_bench(&sizes, &integrators, seconds, repeats, &out),
        Command::Culling { out } => timed_study("culling", out, |o| {
            Ok(study::culling::run(o, &mut |m| eprintln!("{m}"))?)
        }),
        Command::Descent { out } => timed_study("descent", out, |o| {
            Ok(study::descent::run(o, &mut |m| eprintln!("{m}"))?)
        }),
    }
}

/// `accuracy`: the study, its table and references.
fn accuracy(out: Option<PathBuf>) -> Result<()> {
    let out = output_dir(out, "accuracy")?;
    let c0 = study::output::cpu_seconds();
    let r = study::accuracy::run(&out, &mut |m| eprintln!("{m}"))?;
    print!("{}", study::output::runs_table(&r.runs).markdown());
    for x in &r.references {
        println!(
            "reference {}: {} (self RMS {:.3e} m, max {:.3e} m, residual {:.3e} N)",
            x.scene, x.method, x.self_rms, x.self_max, x.residual
        );
    }
    eprintln!(
        "accuracy: {:.1} CPU s; results in {}",
        study::output::cpu_seconds() - c0,
        out.display()
    );
    Ok(())
}

/// A study that writes into `out` and returns its text: printed, with its CPU time.
fn timed_study(
    name: &str,
    out: Option<PathBuf>,
    run: impl FnOnce(&Path) -> Result<String>,
) -> Result<()> {
    let out = output_dir(out, name)?;
    let c0 = study::output::cpu_seconds();
    let text = run(&out)?;
    print!("{text}");
    eprintln!(
        "{name}: {:.1} CPU s; results in {}",
        study::output::cpu_seconds() - c0,
        out.display()
    );
    Ok(())
}

/// The default skirt on the demo dancer's first pose.
/// Prints the frame study (`study::frame`).
fn skirt_frames(run: &study::frame::FrameRun, json: bool) -> Result<()> {
    let s = study::frame::run(run)?;
    if json {
        println!("{}", serde_json::to_string(&s)?);
    } else {
        println!(
            "default skirt ({} configuration), {}, {} particles, {:.1} substeps/frame: median {:.3} ms (p10 {:.3}, p90 {:.3}, min {:.3}; step {:.3}, output {:.3} mean), CPU {:.3} ms/frame = {:.1} % of a core at {} Hz, {:.3e} particle-substeps/s",
            s.config,
            s.integrator,
            s.particles,
            s.substeps_per_frame,
            s.frame_ms_median,
            s.frame_ms_p10,
            s.frame_ms_p90,
            s.frame_ms_min,
            s.step_ms_mean,
            s.output_ms_mean,
            s.cpu_ms_per_frame,
            s.core_share_at_rate * 100.0,
            s.rate_hz,
            s.particle_substeps_per_s,
        );
    }
    Ok(())
}

/// The study's output folder, made and proved writable before any work: the default is a
/// fresh folder in the build tree, so following README never overwrites the committed results.
fn output_dir(out: Option<PathBuf>, study: &str) -> Result<PathBuf> {
    let out = out.unwrap_or_else(|| PathBuf::from("target/cloth_bench").join(study));
    std::fs::create_dir_all(&out)
        .map_err(|e| anyhow::anyhow!("--out {}: cannot create the folder: {e}", out.display()))?;
    let probe = out.join(format!(".cloth_bench-probe-{}", std::process::id()));
    std::fs::write(&probe, b"")
        .map_err(|e| anyhow::anyhow!("--out {}: cannot write there: {e}", out.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(out)
}

fn throughput(
    grid: usize,
    capsules: usize,
    integ: Integrator,
    threads: usize,
    min_seconds: f64,
    json: bool,
) -> Result<()> {
    let mut sim = scene::throughput(grid, capsules, integ)?;
    let mut p = *sim.params();
    p.threads = threads;
    sim.set_params(p)?;
    let pose = Pose {
        time: 0.0,
        positions: [[0.0; 3]; JOINT_COUNT],
    };
    let dt = sim.substep_dt() as f64;
    // Frames of 20 substeps; warm up for 0.1 simulated s so contacts are established.
    let frame = 20.0 * dt;
    for _ in 0..(0.1 / frame) as usize {
        sim.step_frame(&pose, frame)?;
    }
    let start_substeps = sim.stats().substeps;
    let cpu0 = study::output::cpu_seconds();
    let start = Instant::now();
    let mut elapsed;
    loop {
        for _ in 0..10 {
            sim.step_frame(&pose, frame)?;
        }
        elapsed = start.elapsed().as_secs_f64();
        if elapsed >= min_seconds {
            break;
        }
    }
    let cpu = study::output::cpu_seconds() - cpu0;
    let substeps = sim.stats().substeps - start_substeps;
    let particles = sim.particle_count();
    let rate = particles as f64 * substeps as f64 / elapsed;
    // Per CPU second (all threads): what holds when the machine is shared.
    let rate_cpu = particles as f64 * substeps as f64 / cpu.max(1e-9);
    let springs = sim.cloth().springs.count();
    if sim.stats().non_finite_events > 0 {
        bail!(
            "the scene blew up ({} non-finite events)",
            sim.stats().non_finite_events
        );
    }
    if json {
        let out = serde_json::json!({
            "grid": grid,
            "particles": particles,
            "springs": springs,
            "capsules": capsules,
            "integrator": integ.name(),
            "threads": threads,
            "force_threads": sim.force_threads(),
            "dt": dt,
            "substeps": substeps,
            "seconds": elapsed,
            "cpu_seconds": cpu,
            "particle_substeps_per_s": rate,
            "particle_substeps_per_cpu_s": rate_cpu,
            "max_penetration_m": sim.last_report().max_penetration,
            "pair_tests_per_substep": sim.last_report().pairs_tested as f64 / sim.last_report().substeps.max(1) as f64,
        });
        println!("{out}");
    } else {
        println!(
            "{grid}x{grid} sheet, {springs} springs, {capsules} capsules, {}, {threads} thread(s): {substeps} substeps in {elapsed:.2} s = {rate:.3e} particle-substeps/s ({rate_cpu:.3e} per CPU s)",
            integ.name()
        );
    }
    Ok(())
}

/// One skirt measurement: CPU ms per frame of each repeat and the last run's counters.
struct SkirtPoint {
    integrator: String,
    particles: usize,
    frames: usize,
    ms: Vec<f64>,
    substeps_per_frame: f64,
    iterations_per_substep: f64,
    fallbacks: u64,
    factorizations: u64,
    contact_updates: u64,
    max_penetration: f64,
    rollbacks: u64,
}

fn skirt_point(
    columns: usize,
    rows: usize,
    integ: Integrator,
    seconds: f64,
    repeats: usize,
) -> Result<SkirtPoint> {
    use cloth_sim::sim::{BodyModel, GarmentSpec, SimParams, Simulation, SkirtSpec};
    use cloth_sim::skeleton::demo::HulaDancer;
    let dancer = HulaDancer::default();
    let frame = 1.0 / 60.0;
    let start = study::scenes::SKIRT_START;
    let mut frames = (seconds / frame).round() as usize;
    if integ == Integrator::FbEuler && columns * rows > 4096 {
        frames = frames.min(40);
    }
    let poses: Vec<_> = (1..=frames)
        .map(|f| dancer.pose_at(start + f as f64 * frame))
        .collect();
    let mut point = SkirtPoint {
        integrator: integ.name().into(),
        particles: columns * rows,
        frames,
        ms: vec![],
        substeps_per_frame: 0.0,
        iterations_per_substep: 0.0,
        fallbacks: 0,
        factorizations: 0,
        contact_updates: 0,
        max_penetration: 0.0,
        rollbacks: 0,
    };
    for _ in 0..repeats {
        let spec = GarmentSpec::Skirt(SkirtSpec {
            columns,
            rows,
            ..Default::default()
        });
        let params = SimParams {
            integrator: integ,
            ..Default::default()
        };
        let mut sim = Simulation::new(
            &spec,
            BodyModel::default_adult(),
            params,
            &dancer.pose_at(start),
        )?;
        let mut pen: f64 = 0.0;
        let c0 = study::output::cpu_seconds();
        for p in &poses {
            pen = pen.max(sim.step_frame(p, frame)?.max_penetration as f64);
        }
        let cpu = study::output::cpu_seconds() - c0;
        point.ms.push(cpu * 1e3 / frames as f64);
        let st = sim.stats();
        let fs = sim.solver_stats();
        point.substeps_per_frame = st.substeps as f64 / frames as f64;
        // fast_implicit's local/global iterations; implicit_euler's CG iterations.
        point.iterations_per_substep = match integ {
            Integrator::ImplicitEuler => {
                let cg = sim.implicit_stats();
                cg.iterations as f64 / cg.solves.max(1) as f64
            }
            _ => fs.iterations as f64 / fs.solves.max(1) as f64,
        };
        point.fallbacks = fs.fallbacks;
        point.factorizations = fs.factorizations;
        point.contact_updates = fs.contact_updates;
        point.max_penetration = pen;
        point.rollbacks = st.non_finite_events;
    }
    point.ms.sort_by(f64::total_cmp);
    Ok(point)
}

fn skirt_bench(
    sizes: &[String],
    integrators: &[String],
    seconds: f64,
    repeats: usize,
    out: &std::path::Path,
) -> Result<()> {
    let mut table = study::output::Table::new(&[
        "integrator",
        "particles",
        "frames",
        "ms/frame median",
        "min",
        "max",
        "substeps/frame",
        "iterations/substep",
        "fallbacks",
        "factorizations",
        "contact updates",
        "max penetration m",
        "rollbacks",
    ]);
    let mut series: Vec<study::output::Series> = vec![];
    for name in integrators {
        let Some(integ) = Integrator::from_name(name) else {
            bail!("--integrators {name}: not an integrator");
        };
        let mut pts = vec![];
        for size in sizes {
            let Some((c, r)) = size.split_once('x') else {
                bail!("--sizes {size}: expected COLUMNSxROWS");
            };
            let (c, r): (usize, usize) = (c.parse()?, r.parse()?);
            let p = skirt_point(c, r, integ, seconds, repeats.max(1))?;
            let med = p.ms[p.ms.len() / 2];
            eprintln!("{} {}: {med:.3} ms/frame", p.integrator, p.particles);
            table.push(vec![
                p.integrator.clone(),
                p.particles.to_string(),
                p.frames.to_string(),
                format!("{med:.3}"),
                format!("{:.3}", p.ms[0]),
                format!("{:.3}", p.ms[p.ms.len() - 1]),
                format!("{:.1}", p.substeps_per_frame),
                format!("{:.2}", p.iterations_per_substep),
                p.fallbacks.to_string(),
                p.factorizations.to_string(),
                p.contact_updates.to_string(),
                format!("{:.2e}", p.max_penetration),
                p.rollbacks.to_string(),
            ]);
            pts.push((p.particles as f64, med));
        }
        series.push(study::output::Series {
            name: name.clone(),
            points: pts,
            points_only: false,
        });
    }
    series.push(study::output::Series {
        name: "60 Hz real time (16.7 ms)".into(),
        points: vec![(900.0, 1000.0 / 60.0), (17000.0, 1000.0 / 60.0)],
        points_only: false,
    });
    study::output::write_text(&out.join("skirt_scaling.csv"), &table.csv())?;
    study::output::plot_loglog(
        &out.join("skirt_scaling.svg"),
        "Dancing skirt: CPU ms per 60 Hz frame vs particles",
        "particles",
        "CPU ms per frame (median)",
        &series,
    )?;
    print!("{}", table.markdown());
    Ok(())
}
