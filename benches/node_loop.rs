//! node_loop: the node's loop in memory, on the built-in dancer, with no DDS: how the pacer
//! and the engine keep up with the demo's 60 Hz by themselves.
//!
//! ```text
//! cargo bench --bench node_loop -- [--seconds S] [--ros-args -p NAME:=VALUE ...]
//! ```
//!
//! Runs the real [`Node`] on the in-memory transport (`app::node::fake`) for `--seconds` of
//! wall time (default 12), sleeping between turns as `cloth_node` does, and prints one JSON
//! object: clouds delivered a second, frames skipped, the fraction of wall time the loop was
//! busy, the pacer's frame cost, and the engine's counters (substeps, and for fast_implicit its
//! factorizations and fallbacks). Publications are dropped as they come, so memory stays flat.

use std::time::{Duration, Instant};

use anyhow::{anyhow, Result};
use cloth_sim::app::node::fake::{FakeOutlet, FakeTransport};
use cloth_sim::app::node::Node;
use cloth_sim::app::params;
use cloth_sim::ros::args::{NameResolver, RosArgs};

fn main() -> Result<()> {
    // cargo bench appends `--bench`, after the ROS arguments too.
    let args = std::env::args().skip(1).filter(|a| a != "--bench");
    let (ros, own) = RosArgs::parse(args).map_err(|e| anyhow!("{e}"))?;
    let mut seconds = 12.0f64;
    let mut it = own.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--seconds" => {
                let v = it.next().ok_or(anyhow!("--seconds S"))?;
                seconds = v
                    .parse()
                    .ok()
                    .filter(|s: &f64| s.is_finite() && *s > 0.0 && *s <= 3600.0)
                    .ok_or(anyhow!("--seconds {v:?}: a number of seconds in (0, 3600]"))?;
            }
            other => return Err(anyhow!("unknown option {other}")),
        }
    }
    // As cloth_node starts: defaults, then the files and `-p`; an undeclared name is named.
    let resolver = NameResolver::new("cloth_sim", "/", &ros).map_err(|e| anyhow!("{e}"))?;
    let fqn = resolver.fully_qualified_node_name();
    let params::Startup {
        store,
        config,
        undeclared,
    } = params::startup(&ros, "cloth_sim", &fqn)?;
    for name in undeclared {
        eprintln!("node_loop: parameter '{name}' is not declared by cloth_sim; ignored");
    }
    let transport = FakeTransport::new(store);
    let mut node = Node::new(transport, FakeOutlet::default(), config, resolver)?;
    let start = Instant::now();
    let (mut clouds, mut busy) = (0usize, Duration::ZERO);
    while start.elapsed().as_secs_f64() < seconds {
        let t = Instant::now();
        let wake = node.turn()?;
        busy += t.elapsed();
        let out = node.outlet_mut();
        clouds += out.points.len();
        out.points.clear();
        out.markers.clear();
        out.tf.clear();
        out.diagnostics.clear();
        std::thread::sleep(wake.saturating_duration_since(Instant::now()));
    }
    let wall = start.elapsed().as_secs_f64();
    let sim = node.driver().sim().ok_or(anyhow!("no pose arrived"))?;
    let (st, fs) = (sim.stats(), sim.solver_stats());
    let out = serde_json::json!({
        "seconds": wall,
        "integrator": node.config().driver.sim.integrator.name(),
        "particles": sim.particle_count(),
        "clouds_hz": clouds as f64 / wall,
        "frames": st.frames,
        "frames_skipped": node.pacer().frames_skipped,
        "busy_fraction": busy.as_secs_f64() / wall,
        "frame_cost_ms": 1e3 * node.pacer().frame_cost_s,
        "substeps": st.substeps,
        "factorizations": fs.factorizations,
        "fallbacks": fs.fallbacks,
    });
    println!("{out}");
    Ok(())
}
