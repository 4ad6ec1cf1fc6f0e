//! The node's logic on the in-memory transport: no processes, no DDS. Each test drives
//! [`Node::turn`] with queued messages and requests and reads what was published.

use super::fake::{FakeOutlet, FakeTransport};
use super::inputs::{demo_frames, needs};
use super::*;
use crate::app::params;
use crate::ros::args::RosArgs;
use crate::ros::dds::parameters::ParameterValue;
use crate::ros::dds::services::ControlRequest;
use crate::ros::msgs::builtin_interfaces::Time;
use crate::ros::msgs::cloth_sim::Skeleton;
use crate::ros::msgs::geometry_msgs::Point;
use crate::ros::msgs::std_msgs::Header;
use crate::skeleton::demo::HulaDancer;
use crate::skeleton::Joint;

type FakeNode = Node<FakeTransport, FakeOutlet>;

/// Stamps start here (any time works: the node steps in the samples' time).
const T0: f64 = 1000.0;
const PERIOD: f64 = 1.0 / 60.0;

fn node_with(overrides: &[(&str, ParameterValue)]) -> FakeNode {
    let mut store = params::store().unwrap();
    let overrides = overrides
        .iter()
        .map(|(n, v)| (n.to_string(), v.clone()))
        .collect();
    params::apply_startup(&mut store, overrides).unwrap();
    let config = params::node_config(store.values()).unwrap();
    let resolver = NameResolver::new(NODE_NAME, "/", &RosArgs::default()).unwrap();
    Node::new(
        FakeTransport::new(store),
        FakeOutlet::default(),
        config,
        resolver,
    )
    .unwrap()
}

fn topic_node() -> FakeNode {
    node_with(&[("skeleton.source", "topic".into())])
}

/// The demo dancer's pose at `t - T0`, as a Skeleton stamped `t` in `world`.
fn skeleton(t: f64) -> Skeleton {
    let pose = HulaDancer::default().pose_at(t - T0);
    Skeleton {
        header: Header {
            stamp: Time::from_secs_f64(t),
            frame_id: "world".into(),
        },
        joint_names: Joint::ALL.iter().map(|j| j.name().to_string()).collect(),
        positions: Joint::ALL
            .iter()
            .map(|&j| {
                let p = pose.get(j);
                Point {
                    x: p[0] as f64,
                    y: p[1] as f64,
                    z: p[2] as f64,
                }
            })
            .collect(),
        confidences: Vec::new(),
    }
}

/// Queues `msg` and runs one turn; returns the clouds it published.
fn feed(node: &mut FakeNode, msg: Skeleton) -> usize {
    let before = node.outlet().points.len();
    node.transport_mut().skeleton.push_back(Ok(msg));
    node.turn().unwrap();
    node.outlet().points.len() - before
}

/// Feeds `n` samples at 60 Hz from stamp `from`.
fn feed_run(node: &mut FakeNode, from: f64, n: usize) -> usize {
    (0..n)
        .map(|k| feed(node, skeleton(from + k as f64 * PERIOD)))
        .sum()
}

/// The node's diagnostics, now, as key/value pairs.
fn diagnostics(node: &mut FakeNode) -> std::collections::BTreeMap<String, String> {
    node.publish_diagnostics();
    let msg = node.outlet().diagnostics.last().unwrap();
    assert_eq!(msg.status[0].name, "/cloth_sim: cloth");
    msg.status[0]
        .values
        .iter()
        .map(|kv| (kv.key.clone(), kv.value.clone()))
        .collect()
}

fn stamp_of(node: &FakeNode, k: usize) -> f64 {
    node.outlet().points[k].header.stamp.as_secs_f64()
}

// ---------------------------------------------------------------- inputs

#[test]
fn a_topic_node_follows_skeleton_samples_at_the_frame_rate() {
    let mut node = topic_node();
    assert_eq!(
        feed(&mut node, skeleton(T0)),
        1,
        "the first pose places the cloth"
    );
    let clouds = feed_run(&mut node, T0 + PERIOD, 59);
    assert_eq!(clouds, 59, "one frame per sample at the frame rate");
    let n = node.outlet().points.len();
    assert!((stamp_of(&node, n - 1) - (T0 + 59.0 * PERIOD)).abs() < 1e-6);
    assert_eq!(node.outlet().markers.len(), n);
    let d = diagnostics(&mut node);
    assert_eq!(d["frames_published"], "60");
    assert_eq!(d["skeleton_source"], "topic");
    assert_eq!(d["samples"], "60");
}

#[test]
fn a_non_finite_joint_is_dropped_and_the_cloth_stays_finite() {
    let mut node = topic_node();
    feed_run(&mut node, T0, 10);
    let mut bad = skeleton(T0 + 10.0 * PERIOD);
    bad.positions[Joint::LeftKnee.index()].x = f64::NAN;
    feed(&mut node, bad);
    let d = diagnostics(&mut node);
    assert_eq!(d["input_joints_non_finite"], "1");
    let s = node.driver().sim().unwrap().state();
    assert!(s.x.iter().chain(&s.y).chain(&s.z).all(|v| v.is_finite()));
    assert_eq!(feed(&mut node, skeleton(T0 + 11.0 * PERIOD)), 1);
}

#[test]
fn an_unusable_sample_is_rejected_and_publishes_nothing() {
    let mut node = topic_node();
    feed_run(&mut node, T0, 10);
    let mut bad = skeleton(T0 + 10.0 * PERIOD);
    bad.confidences = vec![0.01; bad.joint_names.len()];
    assert_eq!(feed(&mut node, bad), 0);
    let d = diagnostics(&mut node);
    assert_eq!(d["samples_rejected"], "1");
    assert_eq!(d["input_rejected_unusable"], "1");
    // The next good sample is followed again (the frame the rejected one left due, and its own).
    assert_eq!(feed(&mut node, skeleton(T0 + 11.0 * PERIOD)), 2);
}

#[test]
fn a_backward_stamp_is_rejected_and_the_stamps_never_go_back() {
    let mut node = topic_node();
    feed_run(&mut node, T0, 10);
    assert_eq!(feed(&mut node, skeleton(T0 + 5.0 * PERIOD)), 0);
    let d = diagnostics(&mut node);
    assert_eq!(d["input_rejected_backward_stamp"], "1");
    let stamps: Vec<f64> = (0..node.outlet().points.len())
        .map(|k| stamp_of(&node, k))
        .collect();
    assert!(stamps.windows(2).all(|w| w[1] > w[0]), "{stamps:?}");
}

#[test]
fn malformed_and_undecodable_skeletons_are_counted_as_decode_errors() {
    let mut node = topic_node();
    feed_run(&mut node, T0, 5);
    let mut short = skeleton(T0 + 5.0 * PERIOD);
    short.positions.truncate(3);
    assert_eq!(feed(&mut node, short), 0);
    node.transport_mut()
        .skeleton
        .push_back(Err("bad CDR".into()));
    node.turn().unwrap();
    let d = diagnostics(&mut node);
    assert_eq!(d["input_decode_errors"], "2");
    assert_eq!(d["samples"], "5", "neither reached the filter");
}

#[test]
fn a_skeleton_in_an_unknown_frame_is_refused() {
    let mut node = topic_node();
    let mut msg = skeleton(T0);
    msg.header.frame_id = "camera".into();
    assert_eq!(feed(&mut node, msg), 0);
    assert_eq!(diagnostics(&mut node)["input_decode_errors"], "1");
    assert!(
        node.driver().sim().is_none(),
        "no cloth from a refused sample"
    );
}

#[test]
fn only_what_the_source_needs_is_subscribed() {
    let mut node = node_with(&[]);
    node.turn().unwrap();
    let demo = node.transport_mut().needs.clone().unwrap();
    assert_eq!((demo.tf, demo.skeleton, demo.clock), (false, None, false));
    let mut topic = topic_node();
    topic.turn().unwrap();
    let n = topic.transport_mut().needs.clone().unwrap();
    assert_eq!((n.tf, n.skeleton.as_deref()), (true, Some("skeleton")));
    let sim = node_with(&[
        ("use_sim_time", true.into()),
        ("skeleton.source", "tf".into()),
    ]);
    assert_eq!(
        needs(sim.config()),
        InputNeeds {
            tf: true,
            skeleton: None,
            clock: true
        }
    );
}

#[test]
fn a_demo_node_publishes_its_dancer_on_tf_and_a_cloth_on_it() {
    let mut node = node_with(&[]);
    node.turn().unwrap();
    let out = node.outlet();
    assert_eq!(out.points.len(), 1, "the first pose places the cloth");
    let tf = out.tf[0].clone();
    assert!(tf.transforms.iter().any(|t| t.child_frame_id == "pelvis"));
    assert!(tf.transforms.iter().all(|t| t.header.frame_id == "world"));
    // Its /tf is its own: a demo node does not read /tf back.
    node.transport_mut().tf.push_back(Ok(tf));
    node.turn().unwrap();
    assert_eq!(node.transport_mut().tf.len(), 1, "/tf left unread");
}

#[test]
fn demo_frames_take_the_namespace_when_no_prefix_is_set() {
    let node = node_with(&[]);
    let frames = demo_frames(node.config(), "/two");
    assert!(frames.contains(&(Joint::Pelvis, "two/pelvis".to_string())));
    let plain = demo_frames(node.config(), "/");
    assert!(plain.contains(&(Joint::Pelvis, "pelvis".to_string())));
}

// ---------------------------------------------------------------- parameters

fn request(node: &mut FakeNode, set: &[(&str, ParameterValue)]) -> Result<(), String> {
    let set = set
        .iter()
        .map(|(n, v)| (n.to_string(), v.clone()))
        .collect();
    node.transport_mut().parameter_requests.push_back(set);
    node.turn().unwrap();
    node.transport_mut().parameter_results.pop().unwrap()
}

#[test]
fn an_accepted_rate_change_steps_at_the_new_rate() {
    let mut node = topic_node();
    feed_run(&mut node, T0, 10);
    request(&mut node, &[("sim.rate_hz", 30.0.into())]).unwrap();
    assert_eq!(node.config().driver.rate_hz, 30.0);
    assert!((node.driver().period() - 1.0 / 30.0).abs() < 1e-12);
    // One second of 60 Hz samples now gives 30 frames (give or take the edge).
    let clouds = feed_run(&mut node, T0 + 10.0 * PERIOD, 60);
    assert!((29..=31).contains(&clouds), "{clouds} frames");
}

#[test]
fn a_rejected_set_changes_nothing() {
    let mut node = topic_node();
    feed_run(&mut node, T0, 10);
    let values = node.transport_mut().parameters().clone();
    let width = node.outlet().points[0].width;
    // All or nothing: the good half of an atomic set is not applied either.
    let r = request(
        &mut node,
        &[("sim.rate_hz", 30.0.into()), ("cloth.mass", (-1.0).into())],
    );
    assert!(r.unwrap_err().contains("cloth.mass"));
    let r = request(&mut node, &[("sim.rate_hz", "fast".into())]);
    assert!(r.is_err());
    assert_eq!(node.transport_mut().parameters(), &values);
    assert_eq!(node.config().driver.rate_hz, 60.0);
    assert_eq!(feed_run(&mut node, T0 + 10.0 * PERIOD, 30), 30);
    assert_eq!(node.outlet().points.last().unwrap().width, width);
}

#[test]
fn a_garment_change_rebuilds_the_cloth_on_the_current_body() {
    let mut node = topic_node();
    feed_run(&mut node, T0, 5);
    let before = node.outlet().points.last().unwrap().width;
    let columns = node
        .transport_mut()
        .parameters()
        .i64("garment.columns")
        .unwrap();
    request(&mut node, &[("garment.columns", (columns + 8).into())]).unwrap();
    assert_eq!(feed(&mut node, skeleton(T0 + 5.0 * PERIOD)), 1);
    let after = node.outlet().points.last().unwrap().width;
    assert!(after > before, "{before} -> {after} particles");
}

#[test]
fn a_fixed_frame_change_reframes_the_outputs_and_the_input() {
    let mut node = topic_node();
    feed_run(&mut node, T0, 5);
    request(&mut node, &[("skeleton.fixed_frame", "map".into())]).unwrap();
    // A Skeleton still in `world` cannot be placed in `map` (no TF): refused.
    assert_eq!(feed(&mut node, skeleton(T0 + 5.0 * PERIOD)), 0);
    let mut msg = skeleton(T0 + 6.0 * PERIOD);
    msg.header.frame_id = "map".into();
    // The frames due since the last one: the refused sample's and this one's.
    assert_eq!(feed(&mut node, msg), 2);
    assert_eq!(node.outlet().points.last().unwrap().header.frame_id, "map");
}

#[test]
fn a_material_sets_the_cloth_parameters_from_the_fabric() {
    let mut node = topic_node();
    let wool = params::material_values(node.transport_mut().parameters(), "heavy_wool").unwrap();
    request(&mut node, &[("cloth.material", "heavy_wool".into())]).unwrap();
    // The fabric's values are set by the node, and applied with the next turn.
    node.turn().unwrap();
    for (name, value) in &wool {
        assert_eq!(
            node.transport_mut().parameters().get(name),
            Some(value),
            "{name}"
        );
    }
    let mass = wool.iter().find(|(n, _)| n == "cloth.mass").unwrap();
    let mass = mass.1.as_f64().unwrap();
    assert!((node.config().driver.sim.cloth.mass as f64 - mass).abs() < 1e-6 * mass);
}

// ---------------------------------------------------------------- services

fn control(node: &mut FakeNode, request: ControlRequest) -> crate::ros::dds::services::Reply {
    node.transport_mut().control_requests.push_back(request);
    node.turn().unwrap();
    node.transport_mut().control_replies.pop().unwrap().1
}

#[test]
fn reset_before_any_skeleton_fails_and_after_one_places_the_cloth() {
    let mut node = topic_node();
    let r = control(&mut node, ControlRequest::Reset);
    assert!(!r.success);
    assert_eq!(r.message, "no skeleton received yet: nothing to reset onto");
    assert!(node.outlet().points.is_empty());
    feed_run(&mut node, T0, 20);
    let n = node.outlet().points.len();
    let resets: u64 = diagnostics(&mut node)["resets"].parse().unwrap();
    let r = control(&mut node, ControlRequest::Reset);
    assert!(r.success, "{}", r.message);
    assert_eq!(
        node.outlet().points.len(),
        n + 1,
        "the placement is published"
    );
    let placed = node.out.last_event.unwrap();
    assert!(placed.reset);
    assert_eq!(placed.report.substeps, 0, "placed, not stepped");
    assert_eq!(diagnostics(&mut node)["resets"], (resets + 1).to_string());
}

#[test]
fn pause_stops_the_frames_and_resume_restarts_them_without_a_burst() {
    let mut node = topic_node();
    feed_run(&mut node, T0, 10);
    let r = control(&mut node, ControlRequest::Pause(true));
    assert_eq!((r.success, r.message.as_str()), (true, "paused"));
    assert_eq!(feed_run(&mut node, T0 + 10.0 * PERIOD, 30), 0);
    let d = diagnostics(&mut node);
    assert_eq!(d["paused"], "true");
    assert_eq!(
        d["samples"], "40",
        "samples are still filtered while paused"
    );
    let r = control(&mut node, ControlRequest::Pause(false));
    assert_eq!(r.message, "running");
    // Half a second paused: no catch-up, the frames go on from the newest sample.
    let n = node.outlet().points.len();
    let clouds = feed_run(&mut node, T0 + 40.0 * PERIOD, 2);
    assert!((1..=3).contains(&clouds), "{clouds} frames after resuming");
    let paused_at = T0 + 39.0 * PERIOD - 1e-6;
    assert!(
        stamp_of(&node, n) >= paused_at,
        "a frame of the paused time"
    );
    assert_eq!(diagnostics(&mut node)["paused"], "false");
}

// ---------------------------------------------------------------- pacing

#[test]
fn a_late_sample_is_caught_up_when_frames_are_cheap() {
    let mut node = topic_node();
    feed_run(&mut node, T0, 10);
    node.pacer.frame_cost_s = 1e-5;
    // One second late: 60 frames due, 0.6 ms of work.
    let clouds = feed(&mut node, skeleton(T0 + 69.0 * PERIOD));
    assert!((59..=61).contains(&clouds), "{clouds} frames");
    assert_eq!(diagnostics(&mut node)["frames_skipped"], "0");
}

#[test]
fn a_late_sample_skips_its_frames_when_they_would_overrun_the_budget() {
    let mut node = topic_node();
    feed_run(&mut node, T0, 10);
    node.pacer.frame_cost_s = 0.02;
    let late = T0 + 69.0 * PERIOD;
    assert_eq!(feed(&mut node, skeleton(late)), 0, "skipped, not stepped");
    let skipped: u64 = diagnostics(&mut node)["frames_skipped"].parse().unwrap();
    assert!((59..=61).contains(&skipped), "{skipped} frames skipped");
    // The cloth was carried to the late sample; the frame clock restarts one period after it,
    // so the next sample makes exactly its own frame (none at the skipped stamp).
    let n = node.outlet().points.len();
    assert_eq!(feed(&mut node, skeleton(late + PERIOD)), 1);
    assert!((stamp_of(&node, n) - (late + PERIOD)).abs() < 1e-6);
    assert!(
        stamp_of(&node, n - 1) < T0 + 10.0 * PERIOD,
        "no frame in the gap"
    );
}

#[test]
fn a_full_window_drops_frames_and_counts_them() {
    let mut node = topic_node();
    feed_run(&mut node, T0, 5);
    node.outlet_mut().window_full = true;
    feed_run(&mut node, T0 + 5.0 * PERIOD, 3);
    let d = diagnostics(&mut node);
    assert_eq!(
        (d["points_dropped"].as_str(), d["markers_dropped"].as_str()),
        ("3", "3")
    );
    assert_eq!(d["frames_published"], "8", "a dropped frame was still made");
}

#[test]
fn rosout_lines_are_forwarded_each_turn() {
    static QUEUE: RosoutQueue = std::sync::Mutex::new(Vec::new());
    let mut node = topic_node();
    node.forward_rosout(Some(&QUEUE));
    QUEUE
        .lock()
        .unwrap()
        .push((::log::Level::Warn, "careful".into()));
    node.turn().unwrap();
    let lines = &node.transport_mut().rosout_lines;
    assert_eq!(
        lines.as_slice(),
        &[(::log::Level::Warn, "careful".to_string())]
    );
    assert!(QUEUE.lock().unwrap().is_empty());
}
