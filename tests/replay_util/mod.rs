//! Shared helpers for the `cloth_replay` tests: running the binary, scratch folders, test
//! bags written with our own writer, and the Python `rosbags` check. The root, scratch folders
//! and the Python are `support`'s (a test crate using this declares `mod support;` too).
#![allow(dead_code)]

#[allow(unused_imports)]
pub use crate::support::{python, root, scratch, Scratch};

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use cloth_sim::bag::{BagWriter, QosProfile, TopicSpec, WriterOptions};
use cloth_sim::ros::msgs::builtin_interfaces::Time;
use cloth_sim::ros::msgs::geometry_msgs::TransformStamped;
use cloth_sim::ros::msgs::tf2_msgs::TFMessage;
use cloth_sim::ros::msgs::{to_cdr_bytes, RosMessage};
use cloth_sim::skeleton::demo::HulaDancer;
use cloth_sim::skeleton::Joint;

/// A committed fixture bag (`tests/data/NAME`).
pub fn fixture(name: &str) -> PathBuf {
    root().join("tests/data").join(name)
}

/// The `cloth_replay` command.
pub fn cloth_replay() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cloth_replay"));
    // RustDDS warns a lot on loopback; a piped, unread stderr must not fill up and stall.
    c.env("RUST_LOG", "warn,rustdds=off,ros2_client=off");
    c
}

/// Runs `cloth_replay` with `args`.
pub fn run(args: &[&str]) -> Output {
    cloth_replay().args(args).output().unwrap()
}

/// stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Replays `input` into `out` with extra args and returns the summary JSON.
pub fn replay(input: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let summary = out.with_extension("json");
    let o = cloth_replay()
        .arg(input)
        .arg("--out")
        .arg(out)
        .arg("--summary-json")
        .arg(&summary)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "cloth_replay {} failed: {}",
        input.display(),
        stderr(&o)
    );
    serde_json::from_slice(&std::fs::read(&summary).unwrap()).unwrap()
}

/// Names in a folder (sorted).
pub fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn transform(parent: &str, child: &str, ns: i64, p: [f32; 3]) -> TransformStamped {
    TransformStamped::translation(parent, child, Time::from_nanos(ns), p.map(f64::from))
}

/// The demo dancer on `/tf` (canonical frames under `world`), `rate` Hz for `seconds`,
/// stamps from `t0_ns`, log time = stamp.
pub fn dancer_tf_messages(rate: f64, seconds: f64, t0_ns: i64) -> Vec<(i64, TFMessage)> {
    let dancer = HulaDancer::default();
    let n = (rate * seconds).round() as usize;
    (0..n)
        .map(|k| {
            let t = k as f64 / rate;
            let ns = t0_ns + (t * 1e9).round() as i64;
            let pose = dancer.pose_at(t);
            let msg = TFMessage {
                transforms: Joint::ALL
                    .iter()
                    .map(|j| transform("world", j.name(), ns, pose.positions[j.index()]))
                    .collect(),
            };
            (ns, msg)
        })
        .collect()
}

/// Writes a bag with one topic of `type_name` holding `payloads` at the given log times.
pub fn write_bag(
    path: &Path,
    topics: &[(&str, &str, &str)],
    messages: &[(usize, i64, Vec<u8>)],
) -> PathBuf {
    let mut w = BagWriter::create(path, WriterOptions::default()).unwrap();
    let ids: Vec<_> = topics
        .iter()
        .map(|(name, ty, def)| {
            w.add_topic(&TopicSpec::new(*name, *ty, *def, QosProfile::reliable(10)))
                .unwrap()
        })
        .collect();
    for (topic, ns, bytes) in messages {
        w.write(ids[*topic], *ns as u64, *ns as u64, bytes).unwrap();
    }
    w.finish().unwrap().path
}

/// A `/tf` bag of the demo dancer written by our own writer.
pub fn dancer_bag(path: &Path, rate: f64, seconds: f64) -> PathBuf {
    let msgs: Vec<(usize, i64, Vec<u8>)> = dancer_tf_messages(rate, seconds, 1_000_000_000_000)
        .into_iter()
        .map(|(ns, m)| (0, ns, to_cdr_bytes(&m).unwrap()))
        .collect();
    write_bag(
        path,
        &[("/tf", TFMessage::TYPE_NAME, TFMessage::definition())],
        &msgs,
    )
}

/// `tests/python/rosbags_read_check.py BAG` as JSON.
pub fn rosbags_read(py: &Path, bag: &Path) -> serde_json::Value {
    crate::support::python_json(py, "rosbags_read_check.py", bag)
}
