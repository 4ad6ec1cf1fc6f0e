//! cloth_replay: the cloth simulation driven from a recorded rosbag2 bag, offline and
//! deterministic; plus `record` and `play` to move skeleton input between DDS and bags
//! without the ROS CLI. See `cloth_replay --help`. The work is the library's
//! ([`cloth_sim::app::replay`], [`cloth_sim::app::live`]); this binary parses and reports.

use std::io::IsTerminal;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

use anyhow::{anyhow, Context as _};
use cloth_sim::app::cli::{self, ReplayArgs};
use cloth_sim::app::live::{self, probe_writable, same_path, write_atomic, LiveError};
use cloth_sim::app::replay::{
    node_config, replay, Progress, ReplayConfig, ReplayError, ReplayHooks, ReplaySummary, NODE_NAME,
};
use cloth_sim::ros::args::{NameResolver, RosArgs};

const HELP: &str = "\
cloth_replay: the cloth_sim simulation driven from a recorded rosbag2 bag

USAGE:
  cloth_replay INPUT --out OUTPUT [OPTIONS] [--ros-args ...]
  cloth_replay record --out BAG.mcap [--duration S] [TOPIC ...] [--ros-args ...]
  cloth_replay play BAG [--rate R] [--loop] [--wait-for-subscriber S] [--delay S]
                    [--duration S] [--ros-args ...]

REPLAY (offline, deterministic: the same input and parameters give byte-identical output)
  INPUT                 a rosbag2 folder (metadata.yaml) or a single .mcap or .db3 file holding
                        /tf and /tf_static (tf2_msgs/msg/TFMessage) and/or skeleton
                        (cloth_sim/msg/Skeleton)
  -o, --out OUTPUT      output bag: OUTPUT.mcap is a single MCAP file; any other name is a rosbag2
                        folder (OUTPUT/metadata.yaml + OUTPUT/OUTPUT_0.mcap). It holds
                        cloth/points, cloth/markers and /diagnostics for every frame, stamped
                        (and logged) at the frame's simulated time. Written to a temporary name
                        and renamed at the end: a failed or interrupted run leaves nothing.
  --summary-json FILE   write a JSON summary (frames, max_penetration_m, non_finite_events,
                        wall_s, realtime_factor, rejected samples per reason, resets, ...)
  --settle S            keep simulating S seconds on the last pose after the input ends [0]
  --compression C       chunk compression: none, zstd, lz4 [none]
  --progress            print a progress line on stderr (default: only on a terminal, for runs
                        longer than 2 s)
  --ros-args ...        the node's arguments: -p name:=value, --params-file FILE, -r from:=to,
                        -r __ns:=/NS, -r __node:=NAME. The node's parameters apply (sim.rate_hz,
                        integrator, cloth.*, collision.*, skeleton.source, skeleton.fixed_frame,
                        skeleton.preset, skeleton.frame_prefix, skeleton.frame_suffix, ...).
                        Topic names resolve as the node's (node cloth_sim): under __ns:=/NS the
                        input is /tf, /tf_static, /NS/skeleton and the output /NS/cloth/points,
                        /NS/cloth/markers, /diagnostics. With skeleton.source demo (the default)
                        a bag is read from /tf if it has any, else from skeleton.
                        INPUT may also be a BVH file (CLIP.bvh): one sample per frame of the
                        file, joints named by skeleton.preset (auto: the preset whose names the
                        file has; canonical, the default, falls back to auto when the file
                        lacks its names).
  --bvh-units U         BVH length unit: auto, m, cm, inch, cmu (1/0.45 inch) [auto: the unit
                        that makes the rest skeleton closest to 1.7 m tall]
  --bvh-up A            BVH up axis: y (Y up, Z forward) or z (Z up, Y forward) [y]
  --bvh-scale F         scale the performer by F about the ground under the root [1]
  --bvh-mirror          mirror the motion left to right

RECORD (live DDS -> MCAP bag; ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE from the environment)
  --out BAG             output bag (.mcap file or rosbag2 folder, as above)
  --duration S          stop after S seconds (default: until Ctrl-C / SIGTERM)
  --max-messages N      stop after N messages
  --compression C       chunk compression: none, zstd, lz4 [none]
  --best-effort         subscribe /tf and skeleton best effort (default: reliable, tf2's QoS;
                        /tf_static is always reliable transient local, as tf2's listener)
  TOPIC ...             topics to record [/tf /tf_static skeleton]; a name ending in tf or
                        tf_static is tf2_msgs/msg/TFMessage, any other cloth_sim/msg/Skeleton.
                        Log time is the receive time, as ros2 bag record writes it.

PLAY (MCAP/sqlite3 bag -> live DDS)
  BAG                   a bag as for INPUT; its /tf, /tf_static and skeleton messages are
                        published on those topics (remappable with -r) at their recorded log-time
                        spacing. Stamps are not rewritten (as ros2 bag play).
  --rate R              playback speed factor [1.0]
  --loop                start again at the end (until Ctrl-C, or --duration)
  --wait-for-subscriber S  first wait up to S seconds for a subscriber to match
  --delay S             then wait S seconds more, for discovery [0.5]
  --duration S          stop after S wall seconds

  -h, --help            this text

EXIT STATUS: 0 on success; 1 with a one-line reason on bad input, unreadable bags or
unwritable output; 2 on a bad command line; 130 when interrupted (no output left behind).
";

/// A failure with its exit code.
struct Failure {
    code: u8,
    error: anyhow::Error,
}

impl From<anyhow::Error> for Failure {
    fn from(error: anyhow::Error) -> Self {
        Failure { code: 1, error }
    }
}

fn usage(msg: impl std::fmt::Display) -> Failure {
    Failure {
        code: 2,
        error: anyhow!("{msg} (see cloth_replay --help)"),
    }
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(
        env_logger::Env::default().default_filter_or("warn,rustdds=off,ros2_client=off"),
    )
    .format_timestamp(None)
    .init();
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            // One line: the error and its causes.
            let line = format!("{:#}", f.error).replace('\n', " ");
            eprintln!("cloth_replay: {line}");
            ExitCode::from(f.code)
        }
    }
}

fn run() -> Result<(), Failure> {
    let (ros, rest) = RosArgs::parse(std::env::args().skip(1)).map_err(usage)?;
    for w in &ros.warnings {
        log::warn!("{w}");
    }
    if rest.iter().any(|a| a == "-h" || a == "--help") || rest.is_empty() {
        print!("{HELP}");
        if rest.is_empty() {
            return Err(usage("missing INPUT"));
        }
        return Ok(());
    }
    let stop = cli::stop_flag().context("signal handling")?;
    let live_failure = |e: LiveError| match e {
        LiveError::Interrupted => Failure {
            code: 130,
            error: anyhow!(e),
        },
        e => Failure::from(anyhow!(e)),
    };
    match rest[0].as_str() {
        "record" => live::record(&ros, &cli::record_args(&rest[1..]).map_err(usage)?, stop)
            .map_err(live_failure),
        "play" => live::play(&ros, &cli::play_args(&rest[1..]).map_err(usage)?, stop)
            .map_err(live_failure),
        _ => replay_cmd(&ros, &cli::replay_args(&rest).map_err(usage)?, stop),
    }
}

fn replay_cmd(ros: &RosArgs, args: &ReplayArgs, stop: &'static AtomicBool) -> Result<(), Failure> {
    let resolver = NameResolver::new(NODE_NAME, "/", ros).map_err(|e| anyhow!(e))?;
    let node = node_config(ros, &resolver).map_err(|e| anyhow!(e))?;
    let config = ReplayConfig::for_node(node, &resolver, args).map_err(|e| anyhow!(e))?;
    let (input, output) = (&args.input, &args.output);
    // Refuse to overwrite the input with the output.
    if same_path(input, output) {
        return Err(anyhow!("{}: the output would overwrite the input", output.display()).into());
    }
    // Every output path is checked before the work starts (the bag's own folder by the writer).
    if let Some(path) = &args.summary {
        probe_writable(path)
            .map_err(|e| anyhow!("--summary-json {}: cannot write there: {e}", path.display()))?;
    }
    let tty = std::io::stderr().is_terminal();
    let mut printer = cli::ProgressPrinter::new(args.progress, tty);
    let mut on_progress = |p: &Progress| printer.print(p);
    let hooks = ReplayHooks {
        cancel: Some(stop),
        progress: Some(&mut on_progress),
    };
    let result = replay(input, output, &config, hooks);
    if printer.printed && tty {
        eprintln!();
    }
    let s = match result {
        Ok(s) => s,
        Err(ReplayError::Cancelled) => {
            return Err(Failure {
                code: 130,
                error: anyhow!("interrupted; no output written"),
            })
        }
        Err(e) => return Err(anyhow!(e).into()),
    };
    report(&s, args)
}

/// Writes the summary file, if asked for, and the one-line report.
fn report(s: &ReplaySummary, args: &ReplayArgs) -> Result<(), Failure> {
    let json = serde_json::to_string_pretty(s).map_err(|e| anyhow!(e))?;
    if let Some(path) = &args.summary {
        if let Err(e) = write_atomic(path, json.as_bytes()) {
            // All or nothing: no output bag without its summary.
            let output = &args.output;
            let _ = std::fs::remove_file(output).or_else(|_| std::fs::remove_dir_all(output));
            return Err(anyhow!(
                "--summary-json {}: cannot write the summary: {e}",
                path.display()
            )
            .into());
        }
    }
    eprintln!(
        "cloth_replay: {} frames ({:.2} s simulated) into {} in {:.2} s ({:.1}x real time); \
         max penetration {:.4} m, {} non-finite events, {} samples rejected, {} resets",
        s.frames,
        s.sim_duration_s,
        args.output.display(),
        s.wall_s,
        s.realtime_factor,
        s.max_penetration_m,
        s.non_finite_events,
        s.samples_rejected,
        s.resets
    );
    Ok(())
}
