//! carry_probe: what a skip costs the frames after it. The node's driver steps the built-in
//! dancer at 60 Hz; every half second it skips `--gap` frames as the node does when it falls
//! behind (paused, the samples taken, then resumed: the cloth is carried to the newest pose),
//! and the next `--after` frames are counted.
//!
//! ```text
//! cargo bench --bench carry_probe -- [--gap N] [--after N] [--trials N] [--ros-args -p NAME:=VALUE ...]
//! ```
//!
//! Prints one JSON object: for the frames after a carry and for all the others, the numeric
//! factorizations and rank-one contact updates a frame (fast_implicit's counters), the CPU
//! milliseconds a frame, and the deepest penetration. The counters are deterministic; the
//! milliseconds are this machine's.

use std::time::Instant;

use anyhow::{anyhow, Result};
use cloth_sim::app::driver::Driver;
use cloth_sim::app::params;
use cloth_sim::ros::args::{NameResolver, RosArgs};
use cloth_sim::skeleton::demo::HulaDancer;
use cloth_sim::skeleton::filter::RawSample;
use serde_json::json;

/// Frames before the first skip (the cloth settles on the dancer).
const SETTLE_FRAMES: usize = 60;
/// Frames between two skips.
const SPACING: usize = 30;

/// Sums over a set of frames.
#[derive(Default)]
struct Tally {
    frames: u64,
    factorizations: u64,
    updates: u64,
    seconds: f64,
    penetration: f32,
}

impl Tally {
    fn json(&self) -> serde_json::Value {
        let n = self.frames.max(1) as f64;
        json!({
            "frames": self.frames,
            "factorizations_per_frame": self.factorizations as f64 / n,
            "updates_per_frame": self.updates as f64 / n,
            "ms_per_frame": 1e3 * self.seconds / n,
            "max_penetration_m": self.penetration,
        })
    }
}

struct Options {
    gap: usize,
    after: usize,
    trials: usize,
}

fn number(it: &mut dyn Iterator<Item = &String>, name: &str, max: usize) -> Result<usize> {
    let v = it.next().ok_or(anyhow!("{name} N"))?;
    v.parse()
        .ok()
        .filter(|n| (1..=max).contains(n))
        .ok_or(anyhow!("{name} {v:?}: a whole number in 1..={max}"))
}

fn main() -> Result<()> {
    // cargo bench appends `--bench`, after the ROS arguments too.
    let args = std::env::args().skip(1).filter(|a| a != "--bench");
    let (ros, own) = RosArgs::parse(args).map_err(|e| anyhow!("{e}"))?;
    let mut o = Options {
        gap: 4,
        after: 2,
        trials: 16,
    };
    let mut it = own.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--gap" => o.gap = number(&mut it, "--gap", SPACING - 1)?,
            "--after" => o.after = number(&mut it, "--after", SPACING - 1)?,
            "--trials" => o.trials = number(&mut it, "--trials", 1000)?,
            other => return Err(anyhow!("unknown option {other}")),
        }
    }
    if o.gap + o.after >= SPACING {
        return Err(anyhow!("--gap + --after must be below {SPACING}"));
    }
    let resolver = NameResolver::new("cloth_sim", "/", &ros).map_err(|e| anyhow!("{e}"))?;
    let fqn = resolver.fully_qualified_node_name();
    let start = params::startup(&ros, "cloth_sim", &fqn)?;
    if let Some(name) = start.undeclared.first() {
        return Err(anyhow!("parameter '{name}' is not declared by cloth_sim"));
    }
    let config = start.config;
    let dancer = HulaDancer::new(config.demo.dancer.clone()).map_err(|e| anyhow!("{e}"))?;
    let mut driver = Driver::new(config.driver).map_err(|e| anyhow!("{e}"))?;
    let (after, others) = run(&mut driver, &dancer, &o);
    let particles = driver.sim().map_or(0, |s| s.particle_count());
    println!(
        "{}",
        json!({
            "particles": particles,
            "gap": o.gap,
            "trials": o.trials,
            "after_carry": after.json(),
            "other_frames": others.json(),
        })
    );
    Ok(())
}

/// Steps the dance with the skips; the frames within `after` of a carry, and the others.
fn run(driver: &mut Driver, dancer: &HulaDancer, o: &Options) -> (Tally, Tally) {
    let (mut after, mut others) = (Tally::default(), Tally::default());
    let frames = SETTLE_FRAMES + o.trials * SPACING;
    let mut since_carry = usize::MAX;
    for k in 0..=frames {
        let sample = RawSample::from_pose(&dancer.pose_at(k as f64 / 60.0));
        let phase = k.checked_sub(SETTLE_FRAMES).map(|j| j % SPACING);
        if phase.is_some_and(|p| p > 0 && p <= o.gap) {
            // Skipped, as the node skips: the samples taken, the frames not stepped.
            driver.set_paused(true);
            driver.push(&sample, &mut |_, _| {});
            if phase == Some(o.gap) {
                driver.set_paused(false);
                since_carry = 0;
            }
            continue;
        }
        let before = counters(driver);
        let t = Instant::now();
        let mut stepped = 0;
        driver.push(&sample, &mut |_, _| stepped += 1);
        let seconds = t.elapsed().as_secs_f64();
        let (f1, u1) = counters(driver);
        let tally = if since_carry < o.after {
            &mut after
        } else {
            &mut others
        };
        since_carry = since_carry.saturating_add(1);
        tally.frames += stepped;
        tally.factorizations += f1 - before.0;
        tally.updates += u1 - before.1;
        tally.seconds += seconds;
        let pen = driver
            .sim()
            .map_or(0.0, |s| s.last_report().max_penetration);
        tally.penetration = tally.penetration.max(pen);
    }
    (after, others)
}

fn counters(driver: &Driver) -> (u64, u64) {
    driver.sim().map_or((0, 0), |s| {
        let st = s.solver_stats();
        (st.factorizations, st.contact_updates)
    })
}
