//! cloth_node: the ROS 2 node. A skeleton in (the built-in hula dancer, `/tf`, or the
//! `skeleton` topic), the simulated skirt out (`cloth/points`, `cloth/markers`,
//! `/diagnostics`), live parameters, `~/reset` and `~/pause`.
//!
//! This binary parses the command line and runs [`cloth_sim::app::node::Node`] on RustDDS.

use anyhow::{bail, Result};
use log::{info, warn, LevelFilter};

use cloth_sim::app::node::{self, dds, inputs, Node, NODE_NAME};
use cloth_sim::app::params;
use cloth_sim::ros::args::{NameResolver, RosArgs};

const HELP: &str = "\
cloth_node: mass-spring cloth skirt on a moving human body, as a ROS 2 node.

Usage: cloth_node [--help] [--ros-args [-r from:=to] [-r __node:=NAME] [-r __ns:=/NS]
                  [-p name:=value] [--params-file FILE] [--log-level LEVEL] [--]]

Inputs (parameter skeleton.source): demo (default, the built-in hula dancer, also
published on /tf), tf (/tf and /tf_static), topic (cloth_sim/msg/Skeleton on `skeleton`),
bvh (skeleton.bvh_file played in a loop at its frame rate, its joints also on /tf).
Outputs: cloth/points (sensor_msgs/PointCloud2), cloth/markers
(visualization_msgs/MarkerArray), /diagnostics (diagnostic_msgs/DiagnosticArray).
Services: the rcl_interfaces parameter services, ~/reset (std_srvs/Trigger),
~/pause (std_srvs/SetBool). Environment: ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE,
ROS_LOCALHOST_ONLY.

Parameters (name, type, default: description):
";

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(args) {
        Ok(()) => {}
        Err(e) => {
            // One line, as every executable of the crate reports bad input.
            eprintln!("cloth_node: error: {}", one_line(&e));
            std::process::exit(2);
        }
    }
}

/// The error and its causes on one line, each cause once (an error whose message already
/// quotes its source would otherwise repeat it: "...: No such file ...: No such file ...").
fn one_line(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1).map(|c| c.to_string()) {
        if !text.contains(&cause) {
            text = format!("{text}: {cause}");
        }
    }
    text.replace('\n', " ")
}

fn help_text() -> String {
    let mut text = HELP.to_string();
    for spec in params::specs() {
        text += &format!(
            "  {} ({}, {}): {}\n",
            spec.name, spec.kind, spec.default, spec.description
        );
    }
    text
}

fn run(args: Vec<String>) -> Result<()> {
    let (ros_args, rest) = RosArgs::parse(args)?;
    if rest.iter().any(|a| a == "--print-parameters") {
        print!("{}", params::markdown_table());
        return Ok(());
    }
    if rest.iter().any(|a| a == "--help" || a == "-h") {
        print!("{}", help_text());
        return Ok(());
    }
    if let Some(a) = rest.first() {
        bail!("unknown argument `{a}` (see --help; ROS arguments go after --ros-args)");
    }
    let level = ros_args
        .log_level
        .map_or(LevelFilter::Info, |l| l.to_level_filter());
    let logger = node::install_logger(level, ros_args.rosout_logs.unwrap_or(true), NODE_NAME);
    for w in &ros_args.warnings {
        warn!("{w}");
    }
    let resolver = NameResolver::new(NODE_NAME, "/", &ros_args)?;
    let fqn = resolver.fully_qualified_node_name();
    logger.set_node_name(&fqn);

    // Parameters: defaults, then files and -p; refused values stop the node with the reason.
    let params::Startup {
        store,
        config,
        undeclared,
    } = params::startup(&ros_args, NODE_NAME, &fqn)?;
    for name in undeclared {
        warn!("parameter '{name}' is not declared by this node; ignored");
    }

    let (transport, outlet, settings) = dds::connect(&resolver, store, &inputs::needs(&config))?;
    // No ros2-client spinner: all it would do here is keep match bookkeeping nothing reads,
    // and subscribe `/clock` as `builtin_interfaces/msg/Time` (ros2-client 0.12 always does),
    // which put a second type on `/clock` in the graph. Discovery, services and rosout run
    // in RustDDS's own threads and the node's loop.
    let shutdown = node::shutdown_flag()?;
    let mut node = Node::new(transport, outlet, config, resolver)?;
    node.forward_rosout(logger.rosout());
    let config = node.config();
    info!(
        "domain {}, discovery {:?}, skeleton source {}, fixed frame {}, {} Hz",
        settings.domain_id,
        settings.discovery_range,
        config.skeleton.source.name(),
        config.skeleton.fixed_frame,
        config.driver.rate_hz
    );
    node.announce();
    node.run(&shutdown)?;
    Ok(())
}
