//! `cloth_replay` on every committed fixture bag (`tests/data/`, written by the Python
//! `rosbags` package): invariants that must hold for any input (finite, the cloth stays on
//! the body, one frame per period of input) and golden figures that depend on the input and
//! the filter only (frames, samples, rejections per reason), never on the physics' last digit.
//! The outputs are read back with our reader and, where Python is available, with `rosbags`.

mod replay_util;
mod support;

use std::path::Path;

use cloth_sim::bag::BagReader;
use cloth_sim::ros::msgs::diagnostic_msgs::DiagnosticArray;
use cloth_sim::ros::msgs::from_cdr_bytes;
use cloth_sim::ros::msgs::sensor_msgs::PointCloud2;
use cloth_sim::ros::msgs::visualization_msgs::{Marker, MarkerArray};
use replay_util::*;
use serde_json::Value;

/// What a fixture must give.
struct Golden {
    bag: &'static str,
    args: &'static [&'static str],
    source: &'static str,
    storage: &'static str,
    frames: u64,
    samples: u64,
    /// Non-zero `rejected` counters; every other reason must be 0.
    rejected: &'static [(&'static str, u64)],
}

/// Invariants of any replay summary.
fn check_invariants(s: &Value) {
    let f = |k: &str| {
        s[k].as_f64()
            .unwrap_or_else(|| panic!("summary lacks {k}: {s}"))
    };
    let u = |k: &str| {
        s[k].as_u64()
            .unwrap_or_else(|| panic!("summary lacks {k}: {s}"))
    };
    assert_eq!(u("non_finite_events"), 0, "{s}");
    assert_eq!(u("capped_frames"), 0, "{s}");
    // The cloth stays on the body: shallow contacts, and no particle farther from the pelvis
    // than the skirt reaches (waist offset 0.08 m + length 0.55 m + flare, with slack).
    assert!(f("max_penetration_m") < 0.01, "{s}");
    assert!(f("max_distance_from_pelvis_m") < 0.9, "{s}");
    assert!(f("max_distance_from_pelvis_m") > 0.3, "{s}");
    // One frame per period of input, the first on the first pose.
    let expected = f("input_duration_s") * f("rate_hz") + 1.0;
    assert!(
        (u("frames") as f64 - expected).abs() <= 1.0,
        "frames {} for {expected:.1} expected: {s}",
        u("frames")
    );
    assert_eq!(u("output_messages"), 3 * u("frames"));
    assert!(f("wall_s") > 0.0 && f("realtime_factor") > 0.0, "{s}");
    assert!(u("particles") > 0 && u("springs") > 0 && u("capsules") > 0);
}

/// Reads the output back: three topics, a message each per frame, log time = stamp,
/// finite points, a mesh on every frame.
fn check_output(out: &Path, frames: u64) {
    let bag = BagReader::open(out).unwrap();
    let names: Vec<&str> = bag.topics().iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["/cloth/points", "/cloth/markers", "/diagnostics"]);
    for t in bag.topics() {
        assert_eq!(t.message_count, frames, "{}", t.name);
        assert!(t.definition.as_deref().is_some_and(|d| !d.is_empty()));
    }
    let mut last = 0;
    for m in bag.messages() {
        assert!(m.log_time_ns >= last);
        last = m.log_time_ns;
        let stamp = match m.topic.as_str() {
            "/cloth/points" => {
                let c: PointCloud2 = from_cdr_bytes(&m.data).unwrap();
                assert_eq!(c.header.frame_id, "world");
                assert_eq!(c.data.len(), (c.width * c.point_step) as usize);
                let floats = c
                    .data
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes(b.try_into().unwrap()));
                assert!(floats.clone().all(f32::is_finite), "non-finite point");
                c.header.stamp
            }
            "/cloth/markers" => {
                let a: MarkerArray = from_cdr_bytes(&m.data).unwrap();
                let mesh = a.markers.iter().find(|k| k.ns == "cloth").expect("mesh");
                assert_eq!(mesh.type_, Marker::TRIANGLE_LIST);
                assert!(mesh
                    .points
                    .iter()
                    .all(|p| p.x.is_finite() && p.z.is_finite()));
                a.markers[0].header.stamp
            }
            _ => {
                let d: DiagnosticArray = from_cdr_bytes(&m.data).unwrap();
                assert!(d.status[0]
                    .values
                    .iter()
                    .any(|kv| kv.key == "max_penetration_m"));
                d.header.stamp
            }
        };
        assert_eq!(stamp.to_nanos() as u64, m.log_time_ns, "{}", m.topic);
    }
}

fn replay_fixture(g: &Golden) -> Value {
    let dir = scratch(g.bag);
    let out = dir.join(format!("{}.mcap", g.bag));
    let s = replay(&fixture(g.bag), &out, g.args);
    check_invariants(&s);
    assert_eq!(s["source"], g.source, "{s}");
    assert_eq!(s["storage"], g.storage, "{s}");
    assert_eq!(s["frames"], g.frames, "{s}");
    assert_eq!(s["samples"], g.samples, "{s}");
    assert_eq!(s["resets"], 1, "one reset: the first pose ({s})");
    for (reason, n) in s["rejected"].as_object().unwrap() {
        let want = g
            .rejected
            .iter()
            .find(|(r, _)| r == reason)
            .map_or(0, |(_, n)| *n);
        assert_eq!(n.as_u64(), Some(want), "rejected {reason}: {s}");
    }
    check_output(&out, g.frames);
    s
}

#[test]
fn demo_100hz_replays_with_one_frame_per_period() {
    replay_fixture(&Golden {
        bag: "demo_100hz",
        args: &[],
        source: "tf",
        storage: "mcap",
        frames: 240,
        samples: 400,
        rejected: &[],
    });
}

#[test]
fn mocap_jitter_and_dropout_keep_the_frame_clock() {
    let s = replay_fixture(&Golden {
        bag: "mocap_120hz_jitter",
        args: &[],
        source: "tf",
        storage: "mcap",
        frames: 180,
        samples: 324,
        rejected: &[],
    });
    // The 0.3 s dropout is bridged by interpolation, not a reset.
    assert_eq!(s["filter"]["reset_gap"], 0);
}

#[test]
fn glitches_are_dropped_or_held_and_counted() {
    // As the node's TF input does: the repeated and the backward stamp make no sample, and
    // the NaN knee (refused by TF) leaves its message's stamp incomplete, so the next
    // message's stamp is sampled instead. 200 messages, 197 samples, none rejected.
    let s = replay_fixture(&Golden {
        bag: "glitches",
        args: &[],
        source: "tf",
        storage: "mcap",
        frames: 120,
        samples: 197,
        rejected: &[],
    });
    assert_eq!(s["tf_refused_transforms"], 1, "{s}");
    // The one-frame +1 m jump does not move the body: every joint held as too fast, or the
    // sample rejected as a teleport, never a reset.
    let f = &s["filter"];
    let held = f["joints_too_fast"].as_u64().unwrap();
    let teleport = f["rejected_teleport"].as_u64().unwrap();
    assert!(held == 19 || teleport == 1, "{s}");
    assert_eq!(f["reset_teleport"], 0, "{s}");
}

/// The joints of `demo_100hz` (flat `world` -> joint transforms, the same body as every
/// fixture) by stamp (ns): the independent reference of where the body is.
fn demo_joints() -> std::collections::HashMap<i64, Vec<(String, [f64; 3])>> {
    use cloth_sim::ros::msgs::tf2_msgs::TFMessage;
    BagReader::open(fixture("demo_100hz"))
        .unwrap()
        .messages_on(&["/tf"])
        .map(|m| {
            let tf: TFMessage = from_cdr_bytes(&m.data).unwrap();
            let joints = tf
                .transforms
                .iter()
                .map(|t| {
                    let v = t.transform.translation;
                    (t.child_frame_id.clone(), [v.x, v.y, v.z])
                })
                .collect();
            (tf.transforms[0].header.stamp.to_nanos(), joints)
        })
        .collect()
}

#[test]
fn ros4hri_tree_composes_through_the_camera() {
    let dir = scratch("ros4hri-where");
    let out = dir.join("out.mcap");
    replay(
        &fixture("ros4hri_tf"),
        &out,
        &[
            "--ros-args",
            "-p",
            "skeleton.source:=tf",
            "-p",
            "skeleton.preset:=ros4hri",
            "-p",
            "skeleton.body_id:=k3f9q",
        ],
    );
    // Where the body is: at the frames that fall on a sample of both bags (every 0.1 s), each
    // joint the ROS4HRI tree has is a capsule end (a body sphere marker) within 1 mm of the
    // same joint in demo_100hz. In another fixed frame (camera_link) they are metres apart.
    let reference = demo_joints();
    let tree_joints = [
        "pelvis",
        "left_hip",
        "left_knee",
        "left_ankle",
        "right_hip",
        "right_knee",
        "right_ankle",
        "left_shoulder",
        "left_elbow",
        "left_wrist",
        "right_shoulder",
        "right_elbow",
        "right_wrist",
    ];
    let mut frames = 0;
    for m in BagReader::open(&out)
        .unwrap()
        .messages_on(&["/cloth/markers"])
    {
        let a: MarkerArray = from_cdr_bytes(&m.data).unwrap();
        // Frame times are sums of 1/60 s in f64 near 1.7e9 s: on a 0.1 s mark within 0.1 ms.
        let t = m.log_time_ns as i64 - 1_700_000_000_000_000_000;
        let mark = (t + 50_000_000) / 100_000_000 * 100_000_000;
        if (t - mark).abs() > 100_000 {
            continue;
        }
        let Some(joints) = reference.get(&(1_700_000_000_000_000_000 + mark)) else {
            continue;
        };
        let spheres: Vec<[f64; 3]> = a
            .markers
            .iter()
            .filter(|k| k.ns == "body" && k.type_ == Marker::SPHERE)
            .map(|k| [k.pose.position.x, k.pose.position.y, k.pose.position.z])
            .collect();
        for name in tree_joints {
            let p = joints.iter().find(|(n, _)| n == name).unwrap().1;
            let nearest = spheres
                .iter()
                .map(|q| (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f64>().sqrt())
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest < 1e-3,
                "{name} at t {} ns: nearest capsule end {nearest:.4} m from {p:?}",
                m.log_time_ns
            );
        }
        frames += 1;
    }
    assert!(frames >= 25, "only {frames} frames compared");

    replay_fixture(&Golden {
        bag: "ros4hri_tf",
        args: &[
            "--ros-args",
            "-p",
            "skeleton.source:=tf",
            "-p",
            "skeleton.preset:=ros4hri",
            "-p",
            "skeleton.body_id:=k3f9q",
        ],
        source: "tf",
        storage: "mcap",
        frames: 179,
        samples: 90,
        rejected: &[],
    });
}

#[test]
fn ros4hri_tree_without_the_preset_fails_naming_the_parameters() {
    let dir = scratch("ros4hri-bad");
    let out = dir.join("out.mcap");
    let o = cloth_replay()
        .arg(fixture("ros4hri_tf"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("skeleton.preset") && e.lines().count() == 1,
        "{e}"
    );
    assert!(listing(&dir).is_empty(), "{:?}", listing(&dir));
}

#[test]
fn skeleton_topic_is_used_when_the_bag_has_no_tf() {
    let s = replay_fixture(&Golden {
        bag: "skeleton_topic",
        args: &[],
        source: "topic",
        storage: "mcap",
        frames: 180,
        samples: 180,
        rejected: &[],
    });
    // The unknown `nose` in every message is ignored and counted.
    assert_eq!(s["filter"]["unknown_names"], 180, "{s}");
}

#[test]
fn sqlite3_bag_replays_and_the_output_opens_with_rosbags() {
    let s = replay_fixture(&Golden {
        bag: "demo_100hz_sqlite3",
        args: &[],
        source: "tf",
        storage: "sqlite3",
        frames: 60,
        samples: 100,
        rejected: &[],
    });
    // Also as a rosbag2 folder, namespaced.
    let dir = scratch("folder");
    let out = dir.join("replayed");
    let f = replay(
        &fixture("demo_100hz_sqlite3"),
        &out,
        &["--ros-args", "-r", "__ns:=/dancer"],
    );
    assert_eq!(f["frames"], s["frames"]);
    assert!(out.join("metadata.yaml").is_file() && out.join("replayed_0.mcap").is_file());
    let bag = BagReader::open(&out).unwrap();
    let names: Vec<&str> = bag.topics().iter().map(|t| t.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "/dancer/cloth/points",
            "/dancer/cloth/markers",
            "/diagnostics"
        ]
    );

    let Some(py) = python() else { return };
    let dir = scratch("rosbags");
    let file = dir.join("out.mcap");
    replay(&fixture("demo_100hz_sqlite3"), &file, &[]);
    for bag in [file.as_path(), out.as_path()] {
        let r = rosbags_read(&py, bag);
        assert_eq!(r["message_count"], 3 * 60, "{r}");
        assert_eq!(r["log_time_ordered"], true, "{r}");
        let topics = r["topics"].as_object().unwrap();
        assert_eq!(topics.len(), 3, "{r}");
        for (name, t) in topics {
            assert_eq!(t["count"], 60, "{name}: {r}");
        }
        let points = topics
            .iter()
            .find(|(n, _)| n.ends_with("/cloth/points"))
            .unwrap()
            .1;
        assert_eq!(points["type"], "sensor_msgs/msg/PointCloud2");
        let first = r["first"].as_object().unwrap();
        let cloud = first
            .iter()
            .find(|(n, _)| n.ends_with("/cloth/points"))
            .unwrap()
            .1;
        assert_eq!(cloud["width"], s["particles"], "{r}");
        assert_eq!(cloud["frame_id"], "world", "{r}");
    }
}

#[test]
fn settle_holds_the_last_pose_and_progress_is_reported() {
    let dir = scratch("settle");
    let input = dancer_bag(&dir.join("input.mcap"), 100.0, 0.5);
    let out = dir.join("out.mcap");
    let o = cloth_replay()
        .arg(&input)
        .arg("--out")
        .arg(&out)
        .args(["--settle", "1.0", "--progress", "--summary-json"])
        .arg(dir.join("s.json"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let s: Value = serde_json::from_slice(&std::fs::read(dir.join("s.json")).unwrap()).unwrap();
    // 0.49 s of input: 30 frames, then one second of frames on the last pose.
    assert_eq!(s["held_frames"], 60, "{s}");
    assert_eq!(s["frames"], 90, "{s}");
    assert!(
        (s["sim_duration_s"].as_f64().unwrap() - 1.483).abs() < 0.01,
        "{s}"
    );
    assert_eq!(s["non_finite_events"], 0);
    check_output(&out, 90);
    // The final line always; progress lines when the run is long enough to need them.
    assert!(stderr(&o).contains("90 frames"), "{}", stderr(&o));
}
