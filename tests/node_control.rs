//! `cloth_node` as a process: `~/reset` and `~/pause` from a ros2-client peer, an idle node
//! that sleeps until input instead of polling and still answers, two nodes in two namespaces
//! side by side without crossing, a remapped topic, a clean exit on SIGTERM, and one-line
//! errors on bad input. Loopback, a leased private domain per test, every wait
//! bounded.

mod node_support;
mod support;

use std::process::Command;
use std::time::{Duration, Instant};

use cloth_sim::ros::dds::qos;
use cloth_sim::ros::dds::services::{
    SetBoolRequest, SetBoolResponse, TriggerRequest, TriggerResponse,
};
use cloth_sim::ros::msgs::diagnostic_msgs::DiagnosticArray;
use cloth_sim::ros::msgs::sensor_msgs::PointCloud2;
use cloth_sim::ros::msgs::tf2_msgs::TFMessage;
use node_support::*;
use ros2_client::Client;

const WAIT: Duration = Duration::from_secs(20);

#[test]
fn reset_and_pause_services_act_on_the_cloth() {
    let domain = support::domain();
    let mut node = NodeProcess::start(&domain, &[]);
    let mut peer = Peer::new(&domain, "control_peer");
    let reset: Client<TriggerRequest, TriggerResponse> =
        peer.client(&node.fqn(), "reset", "std_srvs", "Trigger");
    let pause: Client<SetBoolRequest, SetBoolResponse> =
        peer.client(&node.fqn(), "pause", "std_srvs", "SetBool");
    let points = peer.subscribe::<PointCloud2>(&node.topic("cloth/points"), qos::reliable(5));
    let diagnostics = peer.subscribe::<DiagnosticArray>("/diagnostics", qos::reliable(10));
    node.wait_ready();
    // Dancing: the cloth moves (a cloth just placed on the body is at rest).
    let moving = |c: &PointCloud2| field(c, "speed").iter().any(|&v| v > 1e-3);
    next_where(&points, WAIT, moving).expect("a moving cloth before the calls");
    let before = node_diag(&diagnostics, &node.fqn(), WAIT, |_| true).expect("diagnostics");

    // Reset: the cloth is placed back on the body, at rest (every speed exactly 0), and the
    // node counts one reset more.
    let r = peer.call(&reset, TriggerRequest::default());
    assert!(r.success, "reset: {}", r.message);
    let placed = next_where(&points, WAIT, |c| {
        field(c, "speed").iter().all(|&v| v == 0.0)
    });
    assert!(
        placed.is_some(),
        "a cloud of the cloth placed at rest after ~/reset"
    );
    assert!(all_finite(&placed.unwrap()));
    let resets = count(&before, "resets") + 1;
    let after = node_diag(&diagnostics, &node.fqn(), WAIT, |d| {
        count(d, "resets") >= resets
    });
    assert_eq!(
        after.map(|d| count(&d, "resets")),
        Some(resets),
        "the resets counter rose by one"
    );

    let r = peer.call(&pause, SetBoolRequest { data: true });
    assert!(r.success, "pause: {}", r.message);
    // The paused diagnostics carry the stamp of the node's last frame: a cloud still in flight
    // is stamped at or before it, and no cloud may be stamped after it while paused.
    let (_, last_frame) = node_status(&diagnostics, &node.fqn(), WAIT, |d| d["paused"] == "true")
        .expect("diagnostics report the pause");
    let stamped_later = |c: &PointCloud2| c.header.stamp.as_secs_f64() > last_frame + 1e-6;
    assert!(
        next_where(&points, Duration::from_millis(1500), stamped_later).is_none(),
        "no frames stamped after {last_frame} while paused"
    );

    let r = peer.call(&pause, SetBoolRequest { data: false });
    assert!(r.success, "resume: {}", r.message);
    assert!(next(&points, WAIT).is_some(), "frames again after resuming");
}

/// Times the main thread of `pid` has gone to sleep (`voluntary_ctxt_switches`).
fn main_thread_sleeps(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/status")).unwrap();
    let line = status
        .lines()
        .find(|l| l.starts_with("voluntary_ctxt_switches:"))
        .expect("voluntary_ctxt_switches in /proc/PID/task/PID/status");
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

#[test]
fn an_idle_node_sleeps_until_input_and_still_answers() {
    let domain = support::domain();
    // Waiting for a skeleton on TF that never comes: nothing is due but diagnostics.
    let mut node = NodeProcess::start(&domain, &["-p", "skeleton.source:=tf"]);
    let mut peer = Peer::new(&domain, "idle_peer");
    let pause: Client<SetBoolRequest, SetBoolResponse> =
        peer.client(&node.fqn(), "pause", "std_srvs", "SetBool");
    node.wait_ready();
    let r = peer.call(&pause, SetBoolRequest { data: false });
    assert!(r.success, "resume: {}", r.message);

    // A loop that polled every 2 ms slept 500 times a second; one that waits on its readers
    // wakes for its idle bound (100 ms) and its diagnostics (1 s).
    let (before, t0) = (main_thread_sleeps(node.pid()), Instant::now());
    std::thread::sleep(Duration::from_secs(2));
    let per_s = (main_thread_sleeps(node.pid()) - before) as f64 / t0.elapsed().as_secs_f64();
    assert!(
        per_s < 30.0,
        "the idle node slept {per_s:.0} times a second"
    );

    // Requests still reach the waiting node, one after another.
    for k in 0..20 {
        let r = peer.call(&pause, SetBoolRequest { data: k % 2 == 0 });
        assert!(r.success, "pause {k}: {}", r.message);
    }
}

#[test]
fn two_namespaces_run_side_by_side_without_crossing() {
    let domain = support::domain();
    let (ns_one, ns_two) = (
        format!("__ns:={}", unique_ns("one")),
        format!("__ns:={}", unique_ns("two")),
    );
    let mut one = NodeProcess::start(&domain, &["-r", &ns_one]);
    let mut two = NodeProcess::start(
        &domain,
        &[
            "-r",
            &ns_two,
            "-p",
            "garment.columns:=16",
            "-p",
            "demo.origin_y:=2.0",
        ],
    );
    let mut peer = Peer::new(&domain, "ns_peer");
    let points_one = peer.subscribe::<PointCloud2>(&one.topic("cloth/points"), qos::reliable(5));
    let points_two = peer.subscribe::<PointCloud2>(&two.topic("cloth/points"), qos::reliable(5));
    let root = peer.subscribe::<PointCloud2>("/cloth/points", qos::reliable(5));
    let tf = peer.subscribe::<TFMessage>("/tf", qos::tf());
    let params_two = ParamClients::new(&mut peer, &two.fqn());
    one.wait_ready();
    two.wait_ready();

    // Each namespace carries its own node's cloud, and nothing lands in the root namespace.
    for _ in 0..5 {
        let a = next(&points_one, WAIT).expect("a cloud in /one");
        assert_eq!(a.width, 48 * 20);
        let b = next(&points_two, WAIT).expect("a cloud in /two");
        assert_eq!(b.width, 16 * 20);
        assert!(centroid(&b)[1] > 1.5, "the second dancer stands at y = 2");
    }
    assert_eq!(
        root.get_publisher_count(&peer.node),
        0,
        "a writer on /cloth/points in the root namespace"
    );
    assert!(next(&root, Duration::from_millis(500)).is_none());

    // Setting a parameter of one node leaves the other alone.
    params_two
        .set(
            &peer,
            "garment.columns",
            cloth_sim::ros::dds::parameters::ParameterValue::Integer(12),
        )
        .expect("12 columns");
    assert!(next_where(&points_two, WAIT, |c| c.width == 12 * 20).is_some());
    drain(&points_one);
    assert_eq!(
        next(&points_one, WAIT).expect("/one goes on").width,
        48 * 20
    );

    // The dancers' frames on /tf are prefixed with their namespace.
    let mut seen = (false, false);
    let start = Instant::now();
    while !(seen.0 && seen.1) && start.elapsed() < WAIT {
        if let Some(m) = next(&tf, Duration::from_secs(1)) {
            for t in &m.transforms {
                let (a, b) = (one.frame(""), two.frame(""));
                assert!(
                    t.child_frame_id.starts_with(&a) || t.child_frame_id.starts_with(&b),
                    "unprefixed frame {}",
                    t.child_frame_id
                );
                seen.0 |= t.child_frame_id == one.frame("pelvis");
                seen.1 |= t.child_frame_id == two.frame("pelvis");
            }
        }
    }
    assert!(seen.0 && seen.1, "both dancers on /tf: {seen:?}");
}

#[test]
fn sigterm_exits_cleanly_and_bad_input_exits_with_one_line() {
    let domain = support::domain();
    // A remapped output, to check `-r` on the way.
    let target = format!("{}/points", unique_ns("remapped"));
    let remap = format!("cloth/points:={target}");
    let mut node = NodeProcess::start(&domain, &["-r", &remap]);
    let mut peer = Peer::new(&domain, "lifecycle_peer");
    let remapped = peer.subscribe::<PointCloud2>(&target, qos::reliable(5));
    node.wait_ready();
    assert!(
        next(&remapped, WAIT).is_some(),
        "cloth/points remapped to /remapped/points"
    );
    // A generous bound (the machine may be loaded): the exit is the event, its time is printed.
    let (status, took) = node
        .terminate(Duration::from_secs(15))
        .expect("cloth_node exits after SIGTERM");
    assert!(status.success(), "exit status {status:?}");
    eprintln!("cloth_node exited {took:?} after SIGTERM");

    let bin = env!("CARGO_BIN_EXE_cloth_node");
    let help = Command::new(bin).arg("--help").output().unwrap();
    assert!(help.status.success());
    let text = String::from_utf8_lossy(&help.stdout);
    assert!(text.contains("--ros-args") && text.contains("collision.friction"));

    let run = |args: &[&str], env: &[(&str, &str)]| {
        let mut cmd = Command::new(bin);
        cmd.args(args)
            .env("ROS_DOMAIN_ID", domain.id.to_string())
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            .env("ROS_LOCALHOST_ONLY", "1");
        for (k, v) in env {
            cmd.env(k, v);
        }
        let out = cmd.output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr).trim().to_string();
        (out.status, err)
    };
    for (args, env, expect) in [
        (
            &["--ros-args", "-p", "collision.friction:=5.0"][..],
            &[][..],
            "collision.friction",
        ),
        (
            &["--ros-args", "-p", "integrator:=verlet"][..],
            &[][..],
            "integrator",
        ),
        (
            &["--ros-args", "--params-file", "/nonexistent/x.yaml"][..],
            &[][..],
            "/nonexistent/x.yaml",
        ),
        (&["--frobnicate"][..], &[][..], "--frobnicate"),
        (&[][..], &[("ROS_DOMAIN_ID", "999")][..], "ROS_DOMAIN_ID"),
    ] {
        let (status, err) = run(args, env);
        assert!(!status.success(), "{args:?} must fail");
        assert_eq!(err.lines().count(), 1, "one line for {args:?}: {err}");
        assert!(err.contains(expect), "{args:?}: {err}");
        assert!(
            err.matches("os error").count() <= 1,
            "a cause repeated: {err}"
        );
    }
}
