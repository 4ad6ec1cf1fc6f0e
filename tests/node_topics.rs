//! `cloth_node` as a process, seen by a ros2-client peer: the outputs' types and layouts on
//! the demo dancer, and the `skeleton` topic and `/tf` inputs moving the cloth with the body,
//! bad samples included, each counted under its own reason. Loopback, a leased private domain
//! per test, every wait bounded.

mod node_support;
mod support;

use std::time::{Duration, Instant};

use cloth_sim::ros::dds::qos;
use cloth_sim::ros::msgs::builtin_interfaces::Time;
use cloth_sim::ros::msgs::cloth_sim::Skeleton;
use cloth_sim::ros::msgs::diagnostic_msgs::DiagnosticArray;
use cloth_sim::ros::msgs::geometry_msgs::{
    Point, Quaternion, Transform, TransformStamped, Vector3,
};
use cloth_sim::ros::msgs::sensor_msgs::{PointCloud2, PointField};
use cloth_sim::ros::msgs::std_msgs::Header;
use cloth_sim::ros::msgs::tf2_msgs::TFMessage;
use cloth_sim::ros::msgs::visualization_msgs::{Marker, MarkerArray};
use cloth_sim::skeleton::demo::HulaDancer;
use cloth_sim::skeleton::Joint;
use node_support::*;

const WAIT: Duration = Duration::from_secs(20);

#[test]
fn demo_outputs_have_their_types_and_layouts() {
    let domain = support::domain();
    let mut node = NodeProcess::start(&domain, &[]);
    let mut peer = Peer::new(&domain, "topics_peer");
    let points = peer.subscribe::<PointCloud2>(&node.topic("cloth/points"), qos::reliable(5));
    let markers = peer.subscribe::<MarkerArray>(&node.topic("cloth/markers"), qos::reliable(5));
    let diagnostics = peer.subscribe::<DiagnosticArray>("/diagnostics", qos::reliable(10));
    let tf = peer.subscribe::<TFMessage>("/tf", qos::tf());
    node.wait_ready();

    let cloud = next(&points, WAIT).expect("a cloud on /cloth/points");
    // The default skirt: 48 columns x 20 rows, float32 x y z first, packed.
    assert_eq!((cloud.height, cloud.width), (1, 48 * 20));
    assert_eq!(cloud.header.frame_id, "world");
    assert!(!cloud.header.stamp.is_zero());
    let names: Vec<&str> = cloud.fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(&names[..3], ["x", "y", "z"]);
    for (i, f) in cloud.fields.iter().take(3).enumerate() {
        assert_eq!(f.datatype, PointField::FLOAT32, "{}", f.name);
        assert_eq!((f.offset, f.count), (4 * i as u32, 1), "{}", f.name);
    }
    assert_eq!(cloud.data.len() as u32, cloud.point_step * cloud.width);
    assert_eq!(cloud.row_step, cloud.data.len() as u32);
    assert!(!cloud.is_bigendian);
    assert!(all_finite(&cloud));
    // On the dancer's hips, about a metre up.
    let c = centroid(&cloud);
    assert!(c[2] > 0.4 && c[2] < 1.3, "cloth centroid {c:?}");

    let array = next_where(&markers, WAIT, |m| {
        m.markers.iter().any(|k| k.ns == "cloth")
    })
    .expect("markers with the cloth mesh");
    let mesh = array.markers.iter().find(|k| k.ns == "cloth").unwrap();
    assert_eq!(mesh.type_, Marker::TRIANGLE_LIST);
    assert_eq!(mesh.action, Marker::ADD);
    assert_eq!(mesh.header.frame_id, "world");
    assert!(mesh.points.len() % 3 == 0 && !mesh.points.is_empty());
    assert!(mesh.color.a > 0.0, "the mesh must be visible");
    assert_eq!(mesh.pose.orientation.w, 1.0);
    assert_eq!((mesh.scale.x, mesh.scale.y, mesh.scale.z), (1.0, 1.0, 1.0));
    assert!(array.markers.iter().any(|k| k.ns == "body"));

    let diag =
        node_diag(&diagnostics, &node.fqn(), WAIT, |_| true).expect("the node's diagnostics");
    assert_eq!(diag.get("particles").map(String::as_str), Some("960"));
    for key in [
        "step_time_ms",
        "substeps",
        "capsules",
        "max_penetration_m",
        "energy_j",
        "samples_rejected",
        "points_dropped",
        "latency_ms_mean",
    ] {
        assert!(diag.contains_key(key), "diagnostics lack {key}");
    }

    let pelvis_frame = node.frame("pelvis");
    let frames = next_where(&tf, WAIT, |m| {
        m.transforms
            .iter()
            .any(|t| t.child_frame_id == pelvis_frame)
    })
    .expect("the dancer on /tf");
    let pelvis = frames
        .transforms
        .iter()
        .find(|t| t.child_frame_id == pelvis_frame)
        .unwrap();
    assert_eq!(pelvis.header.frame_id, "world");
    assert!(pelvis.transform.translation.z > 0.5);

    // Frames keep coming, in increasing stamps.
    let mut last = cloud.header.stamp;
    let mut count = 0;
    let start = Instant::now();
    while count < 10 && start.elapsed() < WAIT {
        if let Some(c) = next(&points, Duration::from_secs(2)) {
            assert!(c.header.stamp > last, "stamps must increase");
            last = c.header.stamp;
            count += 1;
        }
    }
    assert_eq!(count, 10, "clouds stopped arriving");
}

/// A standing pose from the demo dancer at `t`, moved by `dx` along x.
fn joints(t: f64, dx: f64) -> Vec<(Joint, [f64; 3])> {
    let pose = HulaDancer::default().pose_at(t);
    Joint::ALL
        .iter()
        .map(|&j| {
            let p = pose.get(j);
            (j, [p[0] as f64 + dx, p[1] as f64, p[2] as f64])
        })
        .collect()
}

fn skeleton(t: f64, dx: f64) -> Skeleton {
    let js = joints(t, dx);
    Skeleton {
        header: Header {
            stamp: Time::from_secs_f64(1000.0 + t),
            frame_id: "world".into(),
        },
        joint_names: js.iter().map(|(j, _)| j.name().to_string()).collect(),
        positions: js
            .iter()
            .map(|(_, p)| Point {
                x: p[0],
                y: p[1],
                z: p[2],
            })
            .collect(),
        confidences: vec![],
    }
}

/// Publishes samples at 60 Hz of stamp time for `seconds`, with `dx(t)`, each through `edit`.
fn stream_skeleton(
    publisher: &ros2_client::Publisher<Skeleton>,
    t0: f64,
    seconds: f64,
    dx: f64,
    mut edit: impl FnMut(usize, &mut Skeleton),
) {
    let n = (seconds * 60.0) as usize;
    for k in 0..n {
        let mut msg = skeleton(t0 + k as f64 / 60.0, dx);
        edit(k, &mut msg);
        let _ = publisher.publish(msg);
        std::thread::sleep(Duration::from_millis(16));
    }
}

#[test]
fn skeleton_topic_moves_the_cloth_and_bad_samples_leave_it_finite() {
    let domain = support::domain();
    let mut node = NodeProcess::start(&domain, &["-p", "skeleton.source:=topic"]);
    let mut peer = Peer::new(&domain, "skeleton_peer");
    let points = peer.subscribe::<PointCloud2>(&node.topic("cloth/points"), qos::reliable(5));
    let diagnostics = peer.subscribe::<DiagnosticArray>("/diagnostics", qos::reliable(10));
    let publisher = peer.advertise::<Skeleton>(&node.topic("skeleton"), qos::reliable(10));
    node.wait_ready();

    // Nothing is published before a skeleton arrives: once the cloud reader has matched the
    // node's writer (before that, reliable volatile delivery would drop a cloud unseen) and
    // two diagnostics later (the node is running), no cloud came and the node counts none.
    assert!(
        wait_matched(&peer, &points, WAIT),
        "the cloud reader matched"
    );
    let mut seen = 0;
    let idle = node_diag(&diagnostics, &node.fqn(), WAIT, |_| {
        seen += 1;
        seen == 2
    })
    .expect("the node's diagnostics");
    assert_eq!(count(&idle, "frames_published"), 0);
    assert!(
        next(&points, Duration::from_millis(200)).is_none(),
        "a cloud before any skeleton"
    );

    // Until the node hears us (discovery), then half a second of samples at x = 0.
    let start = Instant::now();
    let mut t = 0.0;
    let mut first = None;
    while first.is_none() && start.elapsed() < WAIT {
        stream_skeleton(&publisher, t, 0.2, 0.0, |_, _| {});
        t += 0.2;
        first = next(&points, Duration::from_millis(100));
    }
    let first = first.expect("a cloud once skeletons arrive");
    let c0 = centroid(&first);
    assert!(c0[0].abs() < 0.3, "cloth at the body (x = 0): {c0:?}");

    // The body walks to x = 3 (a teleport, confirmed by the following samples): the cloth follows.
    stream_skeleton(&publisher, t, 1.0, 3.0, |_, _| {});
    t += 1.0;
    // (A debug build may lag behind the stream: wait for the frames to catch up.)
    let moved = next_where(&points, Duration::from_secs(10), |c| {
        (centroid(c)[0] - 3.0).abs() < 0.3
    });
    assert!(moved.is_some(), "the cloth follows the body to x = 3");

    // Bad samples: NaN joints, absurd values, mismatched arrays, a stamp far back (a loop),
    // bad confidences, unknown names. The node keeps publishing finite points and counts each
    // under its reason.
    let before = node_diag(&diagnostics, &node.fqn(), WAIT, |_| true).expect("diagnostics");
    stream_skeleton(&publisher, t, 1.0, 3.0, |k, m| match k % 7 {
        0 => m.positions[0].x = f64::NAN,
        1 => m.positions[3].z = 1e30,
        2 => {
            m.positions.pop();
        }
        3 => m.header.stamp = Time::from_secs_f64(1000.0),
        4 => m.confidences = vec![0.5; 3],
        5 => m.joint_names[1] = "tail".into(),
        _ => m.confidences = vec![0.0; m.joint_names.len()],
    });
    drain(&points);
    let after = next(&points, Duration::from_secs(5)).expect("still publishing");
    assert!(all_finite(&after), "points stay finite");
    let reasons = [
        "input_joints_non_finite",
        "input_joints_absurd",
        "input_decode_errors",
        "input_reset_loop",
        "input_unknown_names",
        "input_rejected_unusable", // every joint below min_confidence: no usable joint
    ];
    let raised = |d: &std::collections::HashMap<String, String>| {
        reasons
            .iter()
            .filter(|k| count(d, k) <= count(&before, k))
            .copied()
            .collect::<Vec<_>>()
    };
    let after = node_diag(&diagnostics, &node.fqn(), Duration::from_secs(10), |d| {
        raised(d).is_empty()
    });
    assert!(
        after.is_some(),
        "every bad kind counted under its reason; not raised: {:?}",
        node_diag(&diagnostics, &node.fqn(), WAIT, |_| true).map(|d| raised(&d))
    );

    // Input stops: the cloth settles on the last pose, still published.
    drain(&points);
    let held = next(&points, Duration::from_secs(3)).expect("frames while input is stopped");
    assert!(all_finite(&held));
}

fn tf_message(t: f64, dx: f64) -> TFMessage {
    // ROS4HRI-like: a deep tree would need the preset; flat canonical frames under world here.
    TFMessage {
        transforms: joints(t, dx)
            .into_iter()
            .map(|(j, p)| TransformStamped {
                header: Header {
                    stamp: Time::from_secs_f64(2000.0 + t),
                    frame_id: "world".into(),
                },
                child_frame_id: format!("h1_{}", j.name()),
                transform: Transform {
                    translation: Vector3 {
                        x: p[0],
                        y: p[1],
                        z: p[2],
                    },
                    rotation: Quaternion::IDENTITY,
                },
            })
            .collect(),
    }
}

#[test]
fn tf_input_moves_the_cloth_with_the_body() {
    let domain = support::domain();
    let mut node = NodeProcess::start(
        &domain,
        &[
            "-p",
            "skeleton.source:=tf",
            "-p",
            "skeleton.frame_prefix:=h1_",
        ],
    );
    let mut peer = Peer::new(&domain, "tf_peer");
    let points = peer.subscribe::<PointCloud2>(&node.topic("cloth/points"), qos::reliable(5));
    let publisher = peer.advertise::<TFMessage>("/tf", qos::tf());
    node.wait_ready();

    let start = Instant::now();
    let mut t = 0.0;
    let mut first = None;
    while first.is_none() && start.elapsed() < WAIT {
        for _ in 0..12 {
            let _ = publisher.publish(tf_message(t, -2.0));
            t += 1.0 / 60.0;
            std::thread::sleep(Duration::from_millis(16));
        }
        first = next(&points, Duration::from_millis(100));
    }
    let first = first.expect("a cloud once TF arrives");
    let c0 = centroid(&first);
    assert!(
        (c0[0] + 2.0).abs() < 0.3,
        "cloth on the body at x = -2: {c0:?}"
    );
    assert_eq!(first.header.frame_id, "world");
    // Stamped with the TF sample's time.
    let stamp = first.header.stamp.as_secs_f64();
    assert!((2000.0..2000.0 + t + 1.0).contains(&stamp), "stamp {stamp}");
}
