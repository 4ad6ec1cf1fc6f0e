//! clip_study: the skirt on real motion capture, and where it goes inside the body.
//!
//! ```text
//! cargo bench --bench clip_study -- CLIP.bvh [--scale F] [--mirror] [--seconds S]
//!     [--ros-args -p name:=value ...]
//! ```
//!
//! Runs the node's driver (parameters from the node's table, `-p` overrides) on every frame of
//! a BVH clip and prints one JSON object: the per-frame penetration statistics, the engine's
//! CPU time, and for every particle-frame deeper than 5 mm which body part it is deepest in,
//! which skirt row it is on, and whether it is *pinched*: also within the contact skin of a
//! capsule of another limb (cloth between an arm and a leg, or between the legs).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{anyhow, bail, Result};
use cloth_sim::app::clip::ClipSource;
use cloth_sim::app::params;
use cloth_sim::app::Driver;
use cloth_sim::ros::args::RosArgs;
use cloth_sim::sim::contact::point_capsule;
use cloth_sim::sim::penetration::{PenetrationStats, DEEP_M};
use cloth_sim::sim::Simulation;
use cloth_sim::skeleton::bvh::BvhOptions;

/// Which limb a bone belongs to (pinching is between limbs).
fn limb(bone: &str) -> &'static str {
    if bone.contains("arm") {
        if bone.starts_with("left") {
            "left_arm"
        } else {
            "right_arm"
        }
    } else if bone.starts_with("left") {
        "left_leg"
    } else if bone.starts_with("right") {
        "right_leg"
    } else {
        "trunk"
    }
}

#[derive(Default)]
struct Attribution {
    by_bone: BTreeMap<String, u64>,
    by_row: BTreeMap<usize, u64>,
    pinched: u64,
    pinched_by_pair: BTreeMap<String, u64>,
    deep: u64,
}

impl Attribution {
    fn record(&mut self, sim: &Simulation, rows: usize) {
        let pen = sim.penetration();
        let caps = sim.capsules();
        let bones = sim.body().capsule_bones();
        let skin = sim.params().collision.thickness;
        let s = sim.state();
        let frames: Vec<_> = caps.iter().map(|c| c.frame()).collect();
        for (i, &p) in pen.iter().enumerate() {
            if p <= DEEP_M {
                continue;
            }
            self.deep += 1;
            let x = [s.x[i], s.y[i], s.z[i]];
            let mut d: Vec<(f32, usize)> = frames
                .iter()
                .enumerate()
                .map(|(c, f)| (point_capsule(f, x).distance - skin, c))
                .collect();
            d.sort_by(|a, b| a.0.total_cmp(&b.0));
            let name = |c: usize| sim.body().bones[bones[c]].name.as_str();
            let deepest = name(d[0].1);
            *self.by_bone.entry(deepest.to_string()).or_default() += 1;
            *self.by_row.entry(i % rows).or_default() += 1;
            if let Some(other) = d
                .iter()
                .find(|(dist, c)| *dist < skin && limb(name(*c)) != limb(deepest))
            {
                self.pinched += 1;
                let mut pair = [limb(deepest), limb(name(other.1))];
                pair.sort();
                *self
                    .pinched_by_pair
                    .entry(format!("{}+{}", pair[0], pair[1]))
                    .or_default() += 1;
            }
        }
    }
}

/// One trace line's extra: projections and pinches of the frame.
fn driver_stats_line(sim: &Simulation) -> String {
    let r = sim.last_report();
    format!("projected {} pinched {}", r.projected, r.pinched)
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let split = args.iter().position(|a| a == "--ros-args");
    let (own, ros) = match split {
        Some(k) => (&args[..k], &args[k..]),
        None => (&args[..], &[][..]),
    };
    let mut clip_path: Option<PathBuf> = None;
    let mut opts = BvhOptions::default();
    let mut seconds = f64::INFINITY;
    let mut trace = false;
    let mut it = own.iter().filter(|a| *a != "--bench");
    while let Some(a) = it.next() {
        match a.as_str() {
            "--scale" => opts.scale = it.next().ok_or(anyhow!("--scale F"))?.parse()?,
            "--mirror" => opts.mirror = true,
            "--trace" => trace = true,
            "--seconds" => seconds = it.next().ok_or(anyhow!("--seconds S"))?.parse()?,
            f if f.starts_with('-') => bail!("unknown option {f}"),
            p => clip_path = Some(p.into()),
        }
    }
    let clip_path = clip_path.ok_or(anyhow!("usage: clip_study CLIP.bvh [options]"))?;
    let (ros, _) = RosArgs::parse(ros.iter().cloned()).map_err(|e| anyhow!("{e}"))?;
    let start = params::startup(&ros, "cloth_sim", "/cloth_sim")?;
    for name in &start.undeclared {
        eprintln!("clip_study: parameter '{name}' is not declared by cloth_sim; ignored");
    }
    let node = start.config;
    // The skirt's index layout is around-major: p = around·rows + down (sim::garment).
    let rows = match &node.driver.garment {
        cloth_sim::sim::GarmentSpec::Skirt(s) => s.rows,
        _ => 1,
    };
    let clip = ClipSource::open(&clip_path, opts, &node.skeleton.naming)?;
    let mut driver = Driver::new(node.driver.clone())?;
    let mut stats = PenetrationStats::default();
    let mut attribution = Attribution::default();
    let mut non_finite = 0u64;
    let mut max_dist: f32 = 0.0;
    let mut substeps = 0u64;
    let dt = clip.clip().frame_time();
    let n = if seconds.is_finite() {
        ((seconds / dt).floor() as usize + 1).min(clip.frames())
    } else {
        clip.frames()
    };
    let cpu = Instant::now();
    for k in 0..n {
        let t = k as f64 * dt;
        driver.push(&clip.sample(t, t), &mut |e, sim| {
            if e.report.substeps == 0 {
                return;
            }
            substeps += e.report.substeps as u64;
            stats.record(sim.penetration());
            if trace {
                let pen = sim.penetration();
                let (i, m) = pen.iter().copied().enumerate().fold((0, 0.0), |a, (i, p)| {
                    if p > a.1 {
                        (i, p)
                    } else {
                        a
                    }
                });
                let filter = driver_stats_line(sim);
                let pinned = sim.masses()[i] == 0.0;
                eprintln!(
                    "t {:.3} max {:.4} row {} around {} pinned {pinned} {filter}",
                    e.time,
                    m,
                    i % rows,
                    i / rows
                );
            }
            attribution.record(sim, rows);
            non_finite = sim.stats().non_finite_events;
            let p = sim.pose().get(cloth_sim::skeleton::Joint::Pelvis);
            let s = sim.state();
            for i in 0..s.x.len() {
                let d =
                    ((s.x[i] - p[0]).powi(2) + (s.y[i] - p[1]).powi(2) + (s.z[i] - p[2]).powi(2))
                        .sqrt();
                max_dist = max_dist.max(d);
            }
        });
    }
    let wall = cpu.elapsed().as_secs_f64();
    if trace {
        eprintln!("filter: {}", driver.filter().stats().describe());
    }
    let summary = stats.summary();
    let frames_within = summary.frames - summary.frames_over_5mm;
    let out = serde_json::json!({
        "clip": clip_path.display().to_string(),
        "preset": clip.preset().name(),
        "scale": opts.scale,
        "mirror": opts.mirror,
        "rest_height_m": clip.clip().rest_height_m(opts.up),
        "penetration": summary,
        "frames_within_5mm_fraction": frames_within as f64 / summary.frames.max(1) as f64,
        "non_finite_events": non_finite,
        "max_distance_from_pelvis_m": max_dist,
        "resets": driver.filter().stats().resets(),
        "fit_scale": driver.fit_scale(),
        "substeps": substeps,
        "wall_s": wall,
        "wall_ms_per_frame": 1e3 * wall / summary.frames.max(1) as f64,
        "deep_particle_frames": attribution.deep,
        "deep_by_bone": attribution.by_bone,
        "deep_by_row": attribution.by_row,
        "pinched_particle_frames": attribution.pinched,
        "pinched_by_limbs": attribution.pinched_by_pair,
    });
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}
