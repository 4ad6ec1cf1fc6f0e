//! Independence check of the bag code against the Python `rosbags` package: we read what
//! rosbags writes, and rosbags reads (and deserializes every message of) what we write.
//!
//! Python: `$CLOTH_SIM_PYTHON`, else `.venv/bin/python` at the repository root (made by
//! launch_scripts/setup_python.sh). Without a Python that imports `rosbags` the tests FAIL,
//! unless `CLOTH_SIM_ALLOW_NO_PYTHON=1` says skipping is intended.

mod support;

use std::fs;
use std::path::Path;

use cloth_sim::bag::{
    cdr, BagReader, BagWriter, Compression, QosProfile, StorageKind, TopicSpec, WriterOptions,
};
use serde::{Deserialize, Serialize};
use support::{python, python_json as run_json, root, scratch};

// Wire mirrors of the few message types used here (field order is the .msg order).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
struct Time {
    sec: i32,
    nanosec: u32,
}
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
struct Header {
    stamp: Time,
    frame_id: String,
}
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
struct Vector3 {
    x: f64,
    y: f64,
    z: f64,
}
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
struct Quaternion {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
struct Transform {
    translation: Vector3,
    rotation: Quaternion,
}
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
struct TransformStamped {
    header: Header,
    child_frame_id: String,
    transform: Transform,
}
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
struct TfMessage {
    transforms: Vec<TransformStamped>,
}
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
struct Skeleton {
    header: Header,
    joint_names: Vec<String>,
    positions: Vec<Vector3>,
    confidences: Vec<f32>,
}

const SEP: &str =
    "================================================================================";

fn tf_definition() -> String {
    [
        "geometry_msgs/TransformStamped[] transforms\n",
        &format!("{SEP}\nMSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\nTransform transform\n"),
        &format!("{SEP}\nMSG: geometry_msgs/Transform\nVector3 translation\nQuaternion rotation\n"),
        &format!("{SEP}\nMSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"),
        &format!("{SEP}\nMSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"),
        &format!("{SEP}\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"),
        &format!("{SEP}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"),
    ]
    .concat()
}

fn skeleton_definition() -> String {
    let own = fs::read_to_string(root().join("msg/Skeleton.msg")).unwrap();
    [
        own.as_str(),
        &format!("{SEP}\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"),
        &format!("{SEP}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"),
        &format!("{SEP}\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"),
    ]
    .concat()
}

fn stamp(ns: u64) -> Time {
    Time {
        sec: (ns / 1_000_000_000) as i32,
        nanosec: (ns % 1_000_000_000) as u32,
    }
}

fn tf(ns: u64, child: &str, x: f64) -> TfMessage {
    TfMessage {
        transforms: vec![TransformStamped {
            header: Header {
                stamp: stamp(ns),
                frame_id: "world".into(),
            },
            child_frame_id: child.into(),
            transform: Transform {
                translation: Vector3 { x, y: 0.0, z: 1.0 },
                rotation: Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    w: 1.0,
                },
            },
        }],
    }
}

#[test]
fn we_read_bags_written_by_rosbags() {
    let Some(py) = python() else { return };
    let dir = scratch("read");
    let written = run_json(&py, "rosbags_write_sample.py", &dir);
    for (name, kind, file) in [
        ("sample_mcap", StorageKind::Mcap, "sample_mcap.mcap"),
        ("sample_db3", StorageKind::Sqlite3, "sample_db3.db3"),
    ] {
        let folder = dir.join(name);
        for path in [folder.clone(), folder.join(file)] {
            let bag = BagReader::open(&path).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(bag.storage(), kind);
            let counts = written[name]["counts"].as_object().unwrap();
            assert_eq!(bag.topics().len(), counts.len(), "{}", path.display());
            for (topic, n) in counts {
                let t = bag.require_topic(topic).unwrap();
                assert_eq!(
                    t.message_count,
                    n.as_u64().unwrap(),
                    "{topic} in {}",
                    path.display()
                );
                assert_eq!(
                    bag.messages_on(&[topic.as_str()]).count() as u64,
                    t.message_count
                );
            }
            assert_eq!(
                bag.topic("/tf").unwrap().type_name,
                "tf2_msgs/msg/TFMessage"
            );
            let skel = bag.topic("/skeleton").unwrap();
            assert_eq!(skel.type_name, "cloth_sim/msg/Skeleton");
            let def = skel
                .definition
                .as_deref()
                .unwrap_or_else(|| panic!("no definition in {}", path.display()));
            assert!(def.contains("geometry_msgs/Point[] positions"), "{def}");
            assert!(bag
                .topic("/tf_static")
                .unwrap()
                .offered_qos_profiles
                .contains("transient_local"));

            let times: Vec<u64> = bag.messages().map(|m| m.log_time_ns).collect();
            assert!(
                times.windows(2).all(|w| w[0] <= w[1]),
                "not in log-time order: {times:?}"
            );
            // rosbags wrote /tf out of order: pelvis_2, _0, _1, _4, _3. Sorted, _0 comes first.
            let first_tf = bag.messages_on(&["/tf"]).next().unwrap();
            assert_eq!(
                first_tf.log_time_ns,
                written[name]["first_tf_log_time_ns"].as_u64().unwrap()
            );
            let msg: TfMessage = cdr::decode_cdr(&first_tf.data).unwrap();
            assert_eq!(msg.transforms[0].child_frame_id, "pelvis_0");
            assert_eq!(msg.transforms[0].transform.rotation.w, 1.0);
            let sk: Vec<Skeleton> = bag
                .messages_on(&["/skeleton"])
                .map(|m| cdr::decode_cdr(&m.data).unwrap())
                .collect();
            assert_eq!(sk[2].positions[1].z, 1.7 + 2.0);
            assert_eq!(sk[0].confidences, [1.0, 0.5]);
        }
    }
}

/// Writes /tf, /tf_static and /skeleton the way cloth_replay would, as a file or a folder.
fn write_ours(out: &Path, compression: Compression) {
    let mut w = BagWriter::create(
        out,
        WriterOptions {
            compression,
            chunk_size: 4096,
            ..Default::default()
        },
    )
    .unwrap();
    let spec = |name: &str, type_name: &str, definition: String, qos| TopicSpec {
        name: name.into(),
        type_name: type_name.into(),
        definition,
        type_hash: None,
        qos: vec![qos],
    };
    let t_static = w
        .add_topic(&spec(
            "/tf_static",
            "tf2_msgs/msg/TFMessage",
            tf_definition(),
            QosProfile::transient_local(1),
        ))
        .unwrap();
    let t_tf = w
        .add_topic(&spec(
            "/tf",
            "tf2_msgs/msg/TFMessage",
            tf_definition(),
            QosProfile::reliable(100),
        ))
        .unwrap();
    let t_sk = w
        .add_topic(&spec(
            "/skeleton",
            "cloth_sim/msg/Skeleton",
            skeleton_definition(),
            QosProfile::reliable(10),
        ))
        .unwrap();
    let base = 1_700_000_000_000_000_000u64;
    w.write(
        t_static,
        base,
        base,
        &cdr::encode_cdr(&tf(base, "body", 0.0)).unwrap(),
    )
    .unwrap();
    for i in 0..200u64 {
        let ns = base + 10_000_000 * i;
        w.write(
            t_tf,
            ns + 1_000,
            ns,
            &cdr::encode_cdr(&tf(ns, "pelvis", i as f64)).unwrap(),
        )
        .unwrap();
        let sk = Skeleton {
            header: Header {
                stamp: stamp(ns),
                frame_id: "world".into(),
            },
            joint_names: vec!["pelvis".into(), "head".into()],
            positions: vec![
                Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: 1.0,
                },
                Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: 1.7,
                },
            ],
            confidences: vec![],
        };
        w.write(t_sk, ns + 2_000, ns, &cdr::encode_cdr(&sk).unwrap())
            .unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn rosbags_reads_and_deserializes_bags_we_write() {
    let Some(py) = python() else { return };
    let dir = scratch("write");
    for (i, compression) in [Compression::None, Compression::Zstd, Compression::Lz4]
        .into_iter()
        .enumerate()
    {
        let file = dir.join(format!("ours{i}.mcap"));
        let folder = dir.join(format!("ours{i}"));
        write_ours(&file, compression);
        write_ours(&folder, compression);
        for (path, storage) in [(file, "McapReader"), (folder, "DirectoryReader")] {
            let r = run_json(&py, "rosbags_read_check.py", &path);
            let at = path.display();
            assert_eq!(r["storage"], storage, "{at}");
            assert_eq!(r["message_count"], 401, "{at}");
            assert_eq!(r["metadata_message_count"], 401, "{at}");
            assert_eq!(r["log_time_ordered"], true, "{at}");
            assert_eq!(r["start_ns"], 1_700_000_000_000_000_000u64, "{at}");
            assert_eq!(
                r["end_ns"],
                1_700_000_000_000_000_000u64 + 1_990_000_000 + 2_000,
                "{at}"
            );
            let topics = &r["topics"];
            assert_eq!(topics["/tf"]["count"], 200, "{at}");
            assert_eq!(
                topics["/skeleton"]["type"], "cloth_sim/msg/Skeleton",
                "{at}"
            );
            assert_eq!(
                topics["/tf_static"]["qos"],
                serde_json::json!([["reliable", "transient_local", 1]]),
                "{at}"
            );
            assert_eq!(
                topics["/tf"]["qos"],
                serde_json::json!([["reliable", "volatile", 100]]),
                "{at}"
            );
            assert_eq!(
                r["first"]["/skeleton"]["stamp_ns"], 1_700_000_000_000_000_000u64,
                "{at}"
            );
            assert_eq!(r["first"]["/skeleton"]["joint_names_len"], 2, "{at}");
        }
    }
}
