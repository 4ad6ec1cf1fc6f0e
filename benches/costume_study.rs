//! costume_study: whether a layered garment's layers pass through each other, on the demo dance
//! or a real motion-capture clip.
//!
//! ```text
//! cargo bench --bench costume_study -- (--demo [--layer-pass] | CLIP.bvh) [--seconds S]
//!     [--every N] [--scale F] [--passages FILE] [--ros-args -p name:=value ...]
//! ```
//!
//! Runs the node's garment and parameters (`-p garment.type:=pau -p garment.layers:=3`, ...):
//! the demo dancer through the engine at 60 Hz, or every frame of a BVH clip through the node's
//! driver (body fit, filter). Every `N`-th frame (default 5) it measures, for each layer and the
//! one inside it, the signed separation both ways: the outer layer's particles to the inner
//! layer's surface, and the inner layer's to the outer surface
//! (`sim::self_contact::layer_crossing_distances`: triangles and pseudonormals, negative on the
//! wrong side). Prints one JSON object: the smallest separation, the most particles on the wrong
//! side at once, the samples with any, those particles by row, the deepest body penetration and the CPU time.
//! `passages_by_winding_number`: particles whose generalized winding number of the other
//! layer changed by more than ½ since the previous sample
//! (`sim::self_contact::layer_winding_numbers`; it jumps by 1 only where a particle goes
//! through that layer; use `--every 1`).
//! `crossing_onsets` classifies each particle found on the wrong side after the right side
//! at the previous sample (use `--every 1`): arriving from within 1 cm of the other layer
//! (it went through), with its distance unchanged to within 2 mm (the sign flipped at a
//! distance: the closest point jumped to another sheet of a folded layer), or other.
//! `--passages FILE` writes every passage as JSON (frame, the layer gone through, the
//! particle's layer and row, its distance to that layer and to its other neighbour at the last
//! sample, its speed and body penetration), to see where and how layers pass.
//! `--layer-pass` turns on the experimental point–triangle layer pass
//! (`sim::self_contact::LayerContact`; the node keeps it off).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{anyhow, bail, Result};
use cloth_sim::app::clip::ClipSource;
use cloth_sim::app::params;
use cloth_sim::app::Driver;
use cloth_sim::ros::args::RosArgs;
use cloth_sim::sim::self_contact::{layer_crossing_distances, layer_winding_numbers};
use cloth_sim::sim::{Real, Simulation};
use cloth_sim::skeleton::bvh::BvhOptions;
use cloth_sim::skeleton::demo::HulaDancer;

#[derive(Default)]
struct Layers {
    min_signed: Vec<Real>,
    most_inside: Vec<usize>,
    frames_crossed: u64,
    /// Particle-samples on the wrong side, by row (0 = waist).
    inside_by_row: Vec<u64>,
    samples: u64,
    max_penetration: Real,
    self_contacts: u64,
    rebuilds: u64,
    refreshes: u64,
    self_pairs: u64,
    layer_corrections: u64,
    layer_crossings: u64,
    frames: u64,
    /// The last sample's separations (all layer pairs, in order), to classify onsets.
    last: Vec<Option<Real>>,
    /// Particles found on the wrong side after the right side at the last sample: from
    /// within 1 cm of the other layer (going through it), with the distance unchanged to
    /// within 2 mm (the sign flipped at a distance), and the rest.
    onsets: [u64; 3],
    /// The last sample's winding numbers (`layer_winding_numbers`, all pairs in order), and
    /// the particles whose number changed by more than ½ since: passages through a layer.
    last_winding: Vec<f64>,
    passages: u64,
    /// Every passage (`--passages FILE`): what it went through and how it got there.
    events: Vec<Passage>,
}

/// One passage through a layer, with the last sample's state of the particle.
#[derive(serde::Serialize)]
struct Passage {
    /// Simulated frame.
    frame: u64,
    /// The layer the particle went through, and the particle's own layer (0 = inner).
    through: usize,
    layer: usize,
    particle: usize,
    /// Grid row (0 = waist).
    row: usize,
    /// Its signed distance to the layer it went through, at the last sample (m, positive on its
    /// side), and to its other neighbouring layer (the middle layer squeezed from both sides).
    was: Option<Real>,
    other_was: Option<Real>,
    /// Its speed now, m/s, and its deepest body penetration in the frame, m.
    speed: Real,
    penetration: Real,
    /// The nearest particle of the layer gone through now: its distance (m), row and whether
    /// it is pinned.
    nearest: (Real, usize, bool),
}

/// Onsets: a crossing seen arriving from within this of the surface, m.
const ONSET_NEAR: Real = 0.01;
/// Onsets: a crossing seen at a distance unchanged to within this, m (a particle going through
/// at speed lands this symmetric by chance only: 2 mm in the 3–10 cm these are seen at).
const ONSET_FLIP: Real = 0.002;

impl Layers {
    /// Passages since the last sample (`winding` and `self.last` in `layer_crossing_distances`'
    /// order: per pair, the outer layer's particles, then the inner layer's).
    fn record_events(&mut self, sim: &Simulation, winding: &[f64]) {
        let (c, s) = (sim.cloth(), sim.state());
        let m = c.piece_len;
        // Signed distance of particle `p` of layer `layer` to layer `to` at the last sample.
        let was = |layer: usize, to: usize, p: usize| -> Option<Real> {
            let (pair, half) = if to < layer { (to, 0) } else { (layer, 1) };
            let idx = 2 * m * pair + half * m + (p - layer * m);
            (to < c.pieces)
                .then(|| self.last.get(idx).copied().flatten())
                .flatten()
        };
        let mut found = Vec::new();
        for (q, (w, v)) in winding.iter().zip(&self.last_winding).enumerate() {
            if (*w - *v).abs() <= 0.5 {
                continue;
            }
            let (pair, i) = (q / (2 * m), q % (2 * m));
            let (layer, through) = if i < m {
                (pair + 1, pair)
            } else {
                (pair, pair + 1)
            };
            let p = layer * m + i % m;
            let other = (2 * layer).checked_sub(through);
            let speed = (s.vx[p].powi(2) + s.vy[p].powi(2) + s.vz[p].powi(2)).sqrt();
            let dist = |j: usize| {
                ((s.x[j] - s.x[p]).powi(2) + (s.y[j] - s.y[p]).powi(2) + (s.z[j] - s.z[p]).powi(2))
                    .sqrt()
            };
            let near = (through * m..(through + 1) * m)
                .min_by(|a, b| dist(*a).total_cmp(&dist(*b)))
                .unwrap_or(p);
            found.push(Passage {
                frame: self.frames,
                through,
                layer,
                particle: p,
                row: (p % m) % c.columns,
                was: was(layer, through, p),
                other_was: other.and_then(|o| was(layer, o, p)),
                speed,
                penetration: sim.penetration()[p],
                nearest: (dist(near), (near % m) % c.columns, c.pinned[near]),
            });
        }
        self.events.extend(found);
    }

    fn record(&mut self, sim: &Simulation, measure: bool) {
        self.frames += 1;
        let r = sim.last_report();
        self.max_penetration = self.max_penetration.max(r.max_penetration);
        self.self_contacts += r.self_contacts;
        self.rebuilds += r.self_list_rebuilds;
        self.refreshes += r.self_list_refreshes;
        self.self_pairs += r.self_pairs_tested;
        self.layer_corrections += r.layer_corrections;
        self.layer_crossings += r.layer_crossings;
        if !measure {
            return;
        }
        let c = sim.cloth();
        let s = sim.state();
        let pairs = c.pieces.saturating_sub(1);
        self.min_signed.resize(pairs, Real::MAX);
        self.most_inside.resize(pairs, 0);
        self.samples += 1;
        let mut crossed = false;
        // A tube's particles are around-major: the row is the index in the grid row.
        let rows = c.columns;
        self.inside_by_row.resize(rows, 0);
        let mut all = Vec::new();
        let mut winding = Vec::new();
        for k in 1..c.pieces {
            winding.extend(layer_winding_numbers(c, [&s.x, &s.y, &s.z], k - 1, k));
            let d = layer_crossing_distances(c, [&s.x, &s.y, &s.z], k - 1, k);
            all.extend_from_slice(&d);
            let mut inside = 0;
            for (q, d) in d.iter().enumerate() {
                let Some(d) = *d else { continue };
                self.min_signed[k - 1] = self.min_signed[k - 1].min(d);
                if d < 0.0 {
                    inside += 1;
                    self.inside_by_row[q % rows] += 1;
                }
            }
            self.most_inside[k - 1] = self.most_inside[k - 1].max(inside);
            crossed |= inside > 0;
        }
        self.frames_crossed += crossed as u64;
        let jumped = winding.iter().zip(&self.last_winding);
        self.passages += jumped.filter(|(w, v)| (*w - *v).abs() > 0.5).count() as u64;
        self.record_events(sim, &winding);
        self.last_winding = winding;
        for (now, was) in all.iter().zip(&self.last) {
            let (Some(now), Some(was)) = (*now, *was) else {
                continue;
            };
            if now < 0.0 && was >= 0.0 {
                let kind = if was < ONSET_NEAR {
                    0
                } else if (-now - was).abs() < ONSET_FLIP {
                    1
                } else {
                    2
                };
                self.onsets[kind] += 1;
            }
        }
        self.last = all;
    }
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let split = args.iter().position(|a| a == "--ros-args");
    let (own, ros) = match split {
        Some(k) => (&args[..k], &args[k..]),
        None => (&args[..], &[][..]),
    };
    let mut clip_path: Option<PathBuf> = None;
    let mut demo = false;
    let mut opts = BvhOptions::default();
    let mut seconds = f64::INFINITY;
    let mut every = 5usize;
    let mut layer_pass = false;
    let mut passages_out: Option<PathBuf> = None;
    let mut it = own.iter().filter(|a| *a != "--bench");
    while let Some(a) = it.next() {
        match a.as_str() {
            "--demo" => demo = true,
            "--layer-pass" => layer_pass = true,
            "--passages" => {
                passages_out = Some(it.next().ok_or(anyhow!("--passages FILE"))?.into())
            }
            "--scale" => opts.scale = it.next().ok_or(anyhow!("--scale F"))?.parse()?,
            "--seconds" => seconds = it.next().ok_or(anyhow!("--seconds S"))?.parse()?,
            "--every" => {
                every = it
                    .next()
                    .ok_or(anyhow!("--every N"))?
                    .parse::<usize>()?
                    .max(1)
            }
            f if f.starts_with('-') => bail!("unknown option {f}"),
            p => clip_path = Some(p.into()),
        }
    }
    // cargo bench appends `--bench`, after the ROS arguments too.
    let ros = ros.iter().filter(|a| *a != "--bench").cloned();
    let (ros, _) = RosArgs::parse(ros).map_err(|e| anyhow!("{e}"))?;
    let start = params::startup(&ros, "cloth_sim", "/cloth_sim")?;
    for name in &start.undeclared {
        eprintln!("costume_study: parameter '{name}' is not declared by cloth_sim; ignored");
    }
    let node = start.config;
    let mut layers = Layers::default();
    let mut particles = 0;
    let cpu = Instant::now();
    let source = if demo {
        let dancer = HulaDancer::default();
        let d = &node.driver;
        let mut sim = Simulation::new(&d.garment, d.body.clone(), d.sim, &dancer.pose_at(0.0))?;
        sim.set_layer_pass(layer_pass);
        particles = sim.particle_count();
        layers.record(&sim, true);
        let n = if seconds.is_finite() {
            (seconds * 60.0) as usize
        } else {
            600
        };
        for f in 1..=n {
            sim.step_frame(&dancer.pose_at(f as f64 / 60.0), 1.0 / 60.0)?;
            layers.record(&sim, f % every == 0);
        }
        "demo dance (60 Hz)".to_string()
    } else {
        let path = clip_path.ok_or(anyhow!("usage: costume_study (--demo | CLIP.bvh)"))?;
        let clip = ClipSource::open(&path, opts, &node.skeleton.naming)?;
        let mut config = node.driver.clone();
        config.layer_pass = layer_pass;
        let mut driver = Driver::new(config)?;
        let dt = clip.clip().frame_time();
        let n = if seconds.is_finite() {
            ((seconds / dt).floor() as usize + 1).min(clip.frames())
        } else {
            clip.frames()
        };
        let mut k_sim = 0usize;
        for k in 0..n {
            let t = k as f64 * dt;
            driver.push(&clip.sample(t, t), &mut |e, sim| {
                if e.report.substeps == 0 {
                    return;
                }
                particles = sim.particle_count();
                k_sim += 1;
                layers.record(sim, k_sim % every == 0);
            });
        }
        path.display().to_string()
    };
    let wall = cpu.elapsed().as_secs_f64();
    let out = serde_json::json!({
        "source": source,
        "garment": node.driver.garment.type_name(),
        "self_collision": node.driver.sim.cloth.self_collision.name(),
        "self_distance_m": node.driver.sim.cloth.self_distance,
        "particles": particles,
        "frames": layers.frames,
        "samples": layers.samples,
        "layer_min_signed_m": layers.min_signed,
        "layer_most_inside": layers.most_inside,
        "samples_with_a_crossing": layers.frames_crossed,
        "inside_by_row": layers.inside_by_row,
        "passages_by_winding_number": layers.passages,
        "crossing_onsets": {
            "from_within_1cm": layers.onsets[0],
            "sign_flip_same_distance_2mm": layers.onsets[1],
            "other": layers.onsets[2],
        },
        "max_penetration_m": layers.max_penetration,
        "self_contacts_per_frame": layers.self_contacts as f64 / layers.frames.max(1) as f64,
        "self_list_rebuilds_per_frame": layers.rebuilds as f64 / layers.frames.max(1) as f64,
        "self_list_refreshes_per_frame": layers.refreshes as f64 / layers.frames.max(1) as f64,
        "self_pairs_tested_per_frame": layers.self_pairs as f64 / layers.frames.max(1) as f64,
        "layer_corrections_per_frame": layers.layer_corrections as f64 / layers.frames.max(1) as f64,
        "layer_crossings_undone_per_frame": layers.layer_crossings as f64 / layers.frames.max(1) as f64,
        "wall_s_with_measuring": wall,
    });
    if let Some(path) = passages_out {
        // Through a temporary name: an interrupted study leaves no half-written file.
        cloth_sim::app::live::write_atomic(
            &path,
            serde_json::to_string(&layers.events)?.as_bytes(),
        )?;
    }
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}
