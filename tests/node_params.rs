//! `cloth_node`'s parameters over the rcl_interfaces services, from a ros2-client peer: list,
//! get, describe (with ranges), a refused set and its reason leaving the value unchanged, a
//! live integrator switch, a garment rebuild (DELETEALL, new point count), start-up values
//! from `-p` and `--params-file`. Loopback, a leased private domain per test, every wait
//! bounded.

mod node_support;
mod support;

use std::time::Duration;

use cloth_sim::ros::dds::parameters::ParameterValue;
use cloth_sim::ros::dds::qos;
use cloth_sim::ros::msgs::diagnostic_msgs::DiagnosticArray;
use cloth_sim::ros::msgs::sensor_msgs::PointCloud2;
use cloth_sim::ros::msgs::visualization_msgs::{Marker, MarkerArray};
use node_support::*;
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, ListParametersRequest,
    ListParametersResponse,
};

const WAIT: Duration = Duration::from_secs(20);

#[test]
fn parameters_are_listed_described_refused_and_applied_live() {
    let domain = support::domain();
    let mut node = NodeProcess::start(&domain, &[]);
    let mut peer = Peer::new(&domain, "params_peer");
    let fqn = node.fqn();
    let list: ros2_client::Client<ListParametersRequest, ListParametersResponse> =
        peer.client(&fqn, "list_parameters", "rcl_interfaces", "ListParameters");
    let describe: ros2_client::Client<DescribeParametersRequest, DescribeParametersResponse> = peer
        .client(
            &fqn,
            "describe_parameters",
            "rcl_interfaces",
            "DescribeParameters",
        );
    let params = ParamClients::new(&mut peer, &fqn);
    let points = peer.subscribe::<PointCloud2>(&node.topic("cloth/points"), qos::reliable(5));
    let markers = peer.subscribe::<MarkerArray>(&node.topic("cloth/markers"), qos::reliable(5));
    let diagnostics = peer.subscribe::<DiagnosticArray>("/diagnostics", qos::reliable(10));
    node.wait_ready();

    // list: every name INTERFACE.md promises.
    let listed = peer.call(
        &list,
        ListParametersRequest {
            prefixes: vec![],
            depth: 0,
        },
    );
    for name in cloth_sim::app::params::INTERFACE_PARAMETERS {
        assert!(
            listed.result.names.iter().any(|n| n == name),
            "{name} not listed"
        );
    }

    // get
    assert_eq!(
        params.get(&peer, "sim.rate_hz"),
        Some(ParameterValue::Double(60.0))
    );
    assert_eq!(
        params.get(&peer, "integrator"),
        Some(ParameterValue::String("fb_euler".into()))
    );
    assert_eq!(
        params.get(&peer, "skeleton.fixed_frame"),
        Some(ParameterValue::String("world".into()))
    );
    assert_eq!(params.get(&peer, "no.such.parameter"), None);

    // describe: description and range served.
    let d = peer.call(
        &describe,
        DescribeParametersRequest {
            names: vec!["collision.friction".into(), "integrator".into()],
        },
    );
    assert_eq!(d.values.len(), 2);
    assert!(!d.values[0].description.is_empty());
    assert_eq!(d.values[0].floating_point_range.len(), 1);
    assert_eq!(d.values[0].floating_point_range[0].to_value, 2.0);
    assert!(d.values[1].additional_constraints.contains("rk4"));

    // A refused set names the parameter and its range, and changes nothing.
    let reason = params
        .set(&peer, "collision.friction", ParameterValue::Double(5.0))
        .expect_err("friction 5 is out of range");
    assert!(
        reason.contains("collision.friction") && reason.contains("[0, 2]"),
        "{reason}"
    );
    assert_eq!(
        params.get(&peer, "collision.friction"),
        Some(ParameterValue::Double(0.3))
    );
    let reason = params
        .set(&peer, "cloth.mass", ParameterValue::Double(0.0))
        .expect_err("a massless cloth");
    assert!(reason.contains("cloth.mass"), "{reason}");
    let reason = params
        .set(&peer, "integrator", ParameterValue::String("verlet".into()))
        .expect_err("no such integrator");
    assert!(reason.contains("integrator"), "{reason}");

    // Live integrator switch, seen in diagnostics.
    params
        .set(&peer, "integrator", ParameterValue::String("rk4".into()))
        .expect("rk4 is allowed");
    assert_eq!(
        params.get(&peer, "integrator"),
        Some(ParameterValue::String("rk4".into()))
    );
    let diag = node_diag(&diagnostics, &fqn, WAIT, |d| d["integrator"] == "rk4");
    assert!(diag.is_some(), "diagnostics report the new integrator");

    // A garment change rebuilds the cloth: DELETEALL first, then fewer points.
    next(&points, WAIT).expect("clouds before the rebuild");
    params
        .set(&peer, "garment.columns", ParameterValue::Integer(24))
        .expect("24 columns are allowed");
    let rebuilt = next_where(&markers, WAIT, |m| {
        m.markers
            .first()
            .is_some_and(|k| k.action == Marker::DELETEALL)
    });
    assert!(rebuilt.is_some(), "a DELETEALL after the rebuild");
    let cloud = next_where(&points, WAIT, |c| c.width == 24 * 20);
    assert!(cloud.is_some(), "the cloud has the new point count");
}

#[test]
fn startup_values_come_from_params_files_and_p() {
    let domain = support::domain();
    let dir = support::scratch("node-params");
    let file = dir.join("params.yaml");
    let ns = unique_ns("dancer");
    std::fs::write(
        &file,
        format!(
            "/**:\n  ros__parameters:\n    sim:\n      rate_hz: 30.0\n    cloth:\n      \
             material: silk\n{ns}/cloth_sim:\n  ros__parameters:\n    collision:\n      \
             friction: 0.5\n/other/cloth_sim:\n  ros__parameters:\n    collision:\n      \
             friction: 0.9\n"
        ),
    )
    .unwrap();
    let ns_arg = format!("__ns:={ns}");
    let mut node = NodeProcess::start(
        &domain,
        &[
            "-r",
            &ns_arg,
            "--params-file",
            file.to_str().unwrap(),
            "-p",
            "integrator:=rk4",
            "-p",
            "cloth.bend_stiffness:=0.5",
        ],
    );
    let mut peer = Peer::new(&domain, "startup_peer");
    let params = ParamClients::new(&mut peer, &node.fqn());
    node.wait_ready();
    assert_eq!(
        params.get(&peer, "sim.rate_hz"),
        Some(ParameterValue::Double(30.0))
    );
    assert_eq!(
        params.get(&peer, "collision.friction"),
        Some(ParameterValue::Double(0.5))
    );
    assert_eq!(
        params.get(&peer, "integrator"),
        Some(ParameterValue::String("rk4".into()))
    );
    // The material preset filled cloth.*, the explicit -p won.
    assert_eq!(
        params.get(&peer, "cloth.bend_stiffness"),
        Some(ParameterValue::Double(0.5))
    );
    let mass = params.get(&peer, "cloth.mass").and_then(|v| v.as_f64());
    let cotton_default = cloth_sim::app::params::specs()
        .into_iter()
        .find(|s| s.name == "cloth.mass")
        .and_then(|s| s.default.as_f64())
        .unwrap();
    assert!(
        mass.is_some_and(|m| m < cotton_default * 0.8),
        "silk is lighter than the cotton default: {mass:?}"
    );
}

#[test]
fn use_sim_time_takes_the_demo_clock_from_clock() {
    use cloth_sim::ros::msgs::builtin_interfaces::Time;
    use cloth_sim::ros::msgs::rosgraph_msgs::Clock;
    let domain = support::domain();
    let mut node = NodeProcess::start(&domain, &["-p", "use_sim_time:=true"]);
    let mut peer = Peer::new(&domain, "clock_peer");
    let clock = peer.advertise::<Clock>("/clock", qos::reliable(10));
    let points = peer.subscribe::<PointCloud2>(&node.topic("cloth/points"), qos::reliable(5));
    node.wait_ready();
    // Simulated time from 500 s, advancing at the wall rate: the demo's stamps follow it.
    let start = std::time::Instant::now();
    let mut found = None;
    while found.is_none() && start.elapsed() < WAIT {
        let t = 500.0 + start.elapsed().as_secs_f64();
        let _ = clock.publish(Clock {
            clock: Time::from_secs_f64(t),
        });
        std::thread::sleep(Duration::from_millis(10));
        if let Ok(Some((c, _))) = points.take() {
            let s = c.header.stamp.as_secs_f64();
            if (500.0..600.0).contains(&s) {
                found = Some(s);
            }
        }
    }
    assert!(found.is_some(), "cloud stamps follow /clock");
}
