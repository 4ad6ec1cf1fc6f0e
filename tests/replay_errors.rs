//! `cloth_replay` on bad input: every failure is one line naming what was wrong, a non-zero
//! exit, and no output (nor temporary file) left behind; an interrupt (SIGINT) too.

mod replay_util;
mod support;

use std::path::Path;
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

use cloth_sim::ros::msgs::cloth_sim::Skeleton;
use cloth_sim::ros::msgs::tf2_msgs::TFMessage;
use cloth_sim::ros::msgs::{to_cdr_bytes, RosMessage};
use replay_util::*;

/// Runs a replay of `input` into `dir/out.mcap` that must fail with a line containing `what`,
/// leaving `dir` as it was.
fn fails(input: &Path, dir: &Path, extra: &[&str], what: &str) -> String {
    let before = listing(dir);
    let o: Output = cloth_replay()
        .arg(input)
        .arg("--out")
        .arg(dir.join("out.mcap"))
        .arg("--summary-json")
        .arg(dir.join("summary.json"))
        .args(extra)
        .output()
        .unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    let lines: Vec<&str> = e.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line: {e}");
    assert!(lines[0].starts_with("cloth_replay: "), "{e}");
    assert!(e.contains(what), "expected `{what}` in: {e}");
    assert_eq!(listing(dir), before, "output left behind: {e}");
    e
}

/// A copy of a fixture's MCAP file, cut or damaged by `f`.
fn damaged(dir: &Path, f: impl FnOnce(&mut Vec<u8>)) -> std::path::PathBuf {
    let mut bytes = std::fs::read(fixture("demo_100hz/demo_100hz.mcap")).unwrap();
    f(&mut bytes);
    let p = dir.join("input").join("bad.mcap");
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn a_truncated_bag_is_refused() {
    let dir = scratch("truncated");
    let bad = damaged(&dir, |b| b.truncate(b.len() / 2));
    fails(&bad, &dir, &[], "truncated or corrupted");
}

#[test]
fn a_corrupted_bag_is_refused() {
    let dir = scratch("corrupted");
    let bad = damaged(&dir, |b| {
        let mid = b.len() / 2;
        for x in &mut b[mid..mid + 64] {
            *x ^= 0x5a;
        }
    });
    fails(&bad, &dir, &[], "bad.mcap");
}

#[test]
fn a_missing_input_and_a_non_bag_are_refused() {
    let dir = scratch("missing");
    fails(&dir.join("nope.mcap"), &dir, &[], "no such file");
    let text = dir.join("input.txt");
    std::fs::write(&text, "hello").unwrap();
    fails(&text, &dir, &[], "not a rosbag2 bag");
}

#[test]
fn an_unknown_type_on_the_skeleton_topic_is_refused() {
    let dir = scratch("wrong-type");
    let bag = write_bag(
        &dir.join("input.mcap"),
        &[(
            "/skeleton",
            "mocap4r2_msgs/msg/Markers",
            "std_msgs/Header header\nuint32 frame_number\n",
        )],
        &[(0, 1_000_000_000, vec![0, 1, 0, 0, 0, 0, 0, 0])],
    );
    let e = fails(&bag, &dir, &[], "'/skeleton'");
    assert!(e.contains("mocap4r2_msgs/msg/Markers") && e.contains(Skeleton::TYPE_NAME));
}

#[test]
fn a_bag_without_input_topics_is_refused() {
    let dir = scratch("no-topics");
    let bag = write_bag(
        &dir.join("input.mcap"),
        &[("/other", TFMessage::TYPE_NAME, TFMessage::definition())],
        &[(
            0,
            1_000_000_000,
            to_cdr_bytes(&TFMessage::default()).unwrap(),
        )],
    );
    let e = fails(&bag, &dir, &[], "no input for skeleton.source=demo");
    assert!(e.contains("/other"), "names the topics it has: {e}");
    // A source that the bag cannot serve.
    fails(
        &fixture("skeleton_topic"),
        &dir,
        &["--ros-args", "-p", "skeleton.source:=tf"],
        "no messages on /tf",
    );
}

#[test]
fn undecodable_messages_only_are_no_frames() {
    let dir = scratch("garbage");
    let bag = write_bag(
        &dir.join("input.mcap"),
        &[("/tf", TFMessage::TYPE_NAME, TFMessage::definition())],
        &[
            (0, 1_000_000_000, vec![0, 1, 0, 0, 0xff, 0xff, 0xff, 0x7f]),
            (0, 1_010_000_000, vec![1, 2]),
        ],
    );
    fails(&bag, &dir, &[], "no frames");
}

#[test]
fn an_unwritable_output_is_refused() {
    let dir = scratch("unwritable");
    let input = fixture("demo_100hz_sqlite3");
    let o = run(&[
        input.to_str().unwrap(),
        "--out",
        dir.join("no/such/dir/out.mcap").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
    // A folder that is not a bag is not replaced.
    let folder = dir.join("precious");
    std::fs::create_dir(&folder).unwrap();
    std::fs::write(folder.join("thesis.txt"), "keep me").unwrap();
    let o = run(&[input.to_str().unwrap(), "--out", folder.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("not a rosbag2 folder"),
        "{}",
        stderr(&o)
    );
    assert_eq!(listing(&folder), ["thesis.txt"]);
    assert_eq!(listing(&dir), ["precious"]);
}

#[test]
fn an_unwritable_summary_path_is_refused_before_the_work_and_leaves_nothing() {
    let dir = scratch("summary-path");
    let out = dir.join("out.mcap");
    let o = run(&[
        fixture("demo_100hz").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--summary-json",
        "/nonexistent/s.json",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("--summary-json /nonexistent/s.json") && e.lines().count() == 1,
        "{e}"
    );
    assert!(listing(&dir).is_empty(), "left behind: {:?}", listing(&dir));
}

#[test]
fn a_study_with_an_unwritable_out_fails_before_it_runs() {
    // The culling study takes seconds; refused at once, with no study output on stderr.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_cloth_bench"))
        .args(["culling", "--out", "/proc/nope"])
        .output()
        .unwrap();
    let e = stderr(&o);
    assert!(!o.status.success());
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(e.contains("--out /proc/nope"), "{e}");
}

#[test]
fn bad_parameters_and_arguments_are_one_line_errors() {
    let dir = scratch("params");
    let input = fixture("demo_100hz_sqlite3");
    fails(
        &input,
        &dir,
        &["--ros-args", "-p", "integrator:=leapfrog"],
        "'integrator'",
    );
    fails(
        &input,
        &dir,
        &["--ros-args", "-p", "skeleton.preset:=klingon"],
        "klingon",
    );
    fails(
        &input,
        &dir,
        &["--ros-args", "-p", "cloth.mass:=-1.0"],
        "mass",
    );
    // A fixed substep over FB Euler's bound (146 µs on the default skirt) is refused with the
    // bound in the reason; an implicit integrator carries it.
    let e = fails(
        &input,
        &dir,
        &["--ros-args", "-p", "sim.dt:=0.001"],
        "fb_euler's stability bound",
    );
    assert!(
        e.contains("1.46") || e.contains("1.45") || e.contains("1.47"),
        "{e}"
    );
    for args in [
        vec![input.to_str().unwrap()],
        vec![input.to_str().unwrap(), "--out", "x.mcap", "--bogus"],
        vec![
            input.to_str().unwrap(),
            "--out",
            "x.mcap",
            "--settle",
            "soon",
        ],
    ] {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(
            stderr(&o).contains("see cloth_replay --help"),
            "{}",
            stderr(&o)
        );
    }
    let h = run(&["--help"]);
    assert!(h.status.success());
    let text = String::from_utf8_lossy(&h.stdout);
    for word in [
        "--out",
        "--summary-json",
        "record",
        "play",
        "--rate",
        "--loop",
        "--ros-args",
    ] {
        assert!(text.contains(word), "--help lacks {word}");
    }
}

#[test]
fn an_interrupted_replay_leaves_nothing_behind() {
    let dir = scratch("sigint");
    // Long enough to be interrupted mid-way in any build.
    let input = dancer_bag(&dir.join("input.mcap"), 100.0, 30.0);
    let out_dir = dir.join("out");
    std::fs::create_dir(&out_dir).unwrap();
    let mut child = cloth_replay()
        .arg(&input)
        .arg("--out")
        .arg(out_dir.join("out.mcap"))
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the temporary output to appear, then interrupt.
    let start = Instant::now();
    while listing(&out_dir).is_empty() && start.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        !listing(&out_dir).is_empty(),
        "no temporary output appeared"
    );
    std::thread::sleep(Duration::from_millis(200));
    let kill = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "did not stop");
        std::thread::sleep(Duration::from_millis(20));
    };
    let out = child.wait_with_output().unwrap();
    assert_eq!(status.code(), Some(130), "{}", stderr(&out));
    assert!(stderr(&out).contains("interrupted"), "{}", stderr(&out));
    assert!(listing(&out_dir).is_empty(), "{:?}", listing(&out_dir));
}
