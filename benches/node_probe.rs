//! node_probe: measures a running `cloth_node` from outside, as a subscriber would see it.
//!
//! ```text
//! cargo bench --bench node_probe -- --seconds 60 [--ns /NS] [--pid PID] [--no-markers]
//! ```
//!
//! Subscribes to `cloth/points`, `cloth/markers` (unless `--no-markers`) and `/diagnostics`
//! for `--seconds`, then prints one JSON object: delivered rates, the end-to-end latency of
//! each cloud (receive wall time minus its stamp, which on the demo dancer is the wall time of
//! the skeleton sample: sample -> step -> publish -> DDS -> here), the node's own figures from
//! its last diagnostics, and with `--pid` the node's CPU use over the window (utime + stime
//! from `/proc/PID/stat`). Domain and discovery come from the environment, as for the node.

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{bail, Context as _, Result};
use cloth_sim::ros::dds::{context, qos};
use cloth_sim::ros::msgs::diagnostic_msgs::DiagnosticArray;
use cloth_sim::ros::msgs::sensor_msgs::PointCloud2;
use cloth_sim::ros::msgs::visualization_msgs::MarkerArray;
use cloth_sim::ros::msgs::RosMessage;
use ros2_client::{Name, NodeName, NodeOptions, Subscription};

struct Args {
    seconds: f64,
    ns: String,
    pid: Option<u32>,
    markers: bool,
}

fn parse() -> Result<Args> {
    let mut a = Args {
        seconds: 60.0,
        ns: String::new(),
        pid: None,
        markers: true,
    };
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().all(|a| a == "--bench") {
        // Plain `cargo bench` runs every bench: this one needs a running node, so it only says how.
        println!("node_probe: start cloth_node, then `cargo bench --bench node_probe -- --seconds 60 --pid PID`");
        std::process::exit(0);
    }
    let mut it = args.into_iter().filter(|a| a != "--bench");
    while let Some(arg) = it.next() {
        match arg.as_str() {
            "--seconds" => a.seconds = it.next().context("--seconds needs a value")?.parse()?,
            "--ns" => a.ns = it.next().context("--ns needs a value")?,
            "--pid" => a.pid = Some(it.next().context("--pid needs a value")?.parse()?),
            "--no-markers" => a.markers = false,
            "--help" | "-h" => {
                println!(
                    "node_probe [--seconds S] [--ns /NS] [--pid PID] [--no-markers]: rates, \
                     latency and CPU of a running cloth_node, as JSON"
                );
                std::process::exit(0);
            }
            other => bail!("unknown argument `{other}`"),
        }
    }
    a.ns = a.ns.trim_end_matches('/').to_string();
    Ok(a)
}

/// utime + stime of `pid` in seconds.
fn cpu_seconds(pid: u32) -> Result<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat"))?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')').context("malformed stat")?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f[11].parse::<f64>()? + f[12].parse::<f64>()?;
    // CLK_TCK is 100 on Linux.
    Ok(ticks / 100.0)
}

fn wall_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn main() -> Result<()> {
    let args = parse()?;
    let (ctx, _) = context::context_from_env()?;
    let mut node = ctx.new_node(
        NodeName::new("/", "node_probe")?,
        NodeOptions::new().start_parameter_services(false),
    )?;
    fn subscribe<M: RosMessage + 'static>(
        node: &mut ros2_client::Node,
        name: &str,
        q: ros2_client::QosProfile,
    ) -> Result<Subscription<M>> {
        let topic = node.create_topic(&Name::parse(name)?, M::message_type_name(), &q)?;
        Ok(node.create_subscription(&topic, Some(q))?)
    }
    let points: Subscription<PointCloud2> = subscribe(
        &mut node,
        &format!("{}/cloth/points", args.ns),
        qos::reliable(5),
    )?;
    let markers: Option<Subscription<MarkerArray>> = if args.markers {
        Some(subscribe(
            &mut node,
            &format!("{}/cloth/markers", args.ns),
            qos::reliable(5),
        )?)
    } else {
        None
    };
    let diagnostics: Subscription<DiagnosticArray> =
        subscribe(&mut node, "/diagnostics", qos::reliable(10))?;
    let spinner = node.spinner()?;
    std::thread::spawn(move || futures::executor::block_on(spinner.spin()));

    // Wait for the first cloud, then measure.
    let wait = Instant::now();
    while points.take()?.is_none() {
        if wait.elapsed() > Duration::from_secs(30) {
            bail!("no cloud on {}/cloth/points within 30 s", args.ns);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let cpu0 = args.pid.map(cpu_seconds).transpose()?;
    let start = Instant::now();
    let (mut n_points, mut n_markers, mut bytes_points, mut bytes_markers) = (0u64, 0u64, 0, 0);
    let mut latency = Vec::new();
    let mut last_diag: Option<DiagnosticArray> = None;
    while start.elapsed().as_secs_f64() < args.seconds {
        let mut idle = true;
        while let Some((c, _)) = points.take()? {
            latency.push(wall_now() - c.header.stamp.as_secs_f64());
            n_points += 1;
            bytes_points = c.data.len();
            idle = false;
        }
        if let Some(m) = &markers {
            while let Some((a, _)) = m.take()? {
                n_markers += 1;
                bytes_markers = a.markers.iter().map(|k| 24 * k.points.len()).sum();
                idle = false;
            }
        }
        while let Some((d, _)) = diagnostics.take()? {
            if d.status.iter().any(|s| s.name.contains("cloth")) {
                last_diag = Some(d);
            }
        }
        if idle {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let cpu = match (args.pid, cpu0) {
        (Some(pid), Some(c0)) => Some((cpu_seconds(pid)? - c0) / wall),
        _ => None,
    };
    let node_values: Vec<String> = last_diag
        .iter()
        .flat_map(|d| d.status.iter().flat_map(|s| s.values.iter()))
        .filter(|kv| {
            [
                "step_time_ms",
                "substeps",
                "frame_cost_ms",
                "latency_ms_mean",
                "latency_ms_max",
                "publish_rate_hz",
                "points_dropped",
                "markers_dropped",
                "frames_skipped",
                "particles",
                "solver_iterations",
                "solver_factorizations",
                "solver_fallbacks",
                "frames_published",
                "max_penetration_m",
                "penetration_max_m",
            ]
            .contains(&kv.key.as_str())
        })
        .map(|kv| format!("\"node_{}\": \"{}\"", kv.key, kv.value))
        .collect();
    let p50 = percentile(&mut latency, 0.5);
    let p95 = percentile(&mut latency, 0.95);
    let max = percentile(&mut latency, 1.0);
    println!(
        "{{\"seconds\": {wall:.2}, \"points_hz\": {:.2}, \"markers_hz\": {:.2}, \
         \"points_bytes\": {bytes_points}, \"mesh_bytes\": {bytes_markers}, \
         \"latency_ms_p50\": {:.2}, \"latency_ms_p95\": {:.2}, \"latency_ms_max\": {:.2}, \
         \"cpu_fraction_of_one_core\": {}, {}}}",
        n_points as f64 / wall,
        n_markers as f64 / wall,
        1e3 * p50,
        1e3 * p95,
        1e3 * max,
        cpu.map_or("null".to_string(), |c| format!("{c:.4}")),
        node_values.join(", ")
    );
    Ok(())
}
