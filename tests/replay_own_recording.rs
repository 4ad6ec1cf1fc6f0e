//! The fixture recorded by our own recorder (`cloth_replay record`) from the live demo node
//! replays like the rosbags-written ones: finite, on the body, nothing rejected.
//!
//! Re-record: start `cloth_node` (demo), then
//! `cloth_replay record --out tests/data/own_recorder_demo.mcap --duration 3 --compression zstd`.

mod support;

use std::process::Command;

#[test]
fn own_recording_of_the_demo_node_replays_cleanly() {
    let dir = support::scratch("own-rec");
    let out = dir.join("out.mcap");
    let summary = dir.join("summary.json");
    let input = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/own_recorder_demo.mcap"
    );
    let status = Command::new(env!("CARGO_BIN_EXE_cloth_replay"))
        .arg(input)
        .arg("--out")
        .arg(&out)
        .arg("--summary-json")
        .arg(&summary)
        .status()
        .unwrap();
    assert!(status.success());
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    // 173 /tf messages at the node's 60 Hz: one placement plus a frame per later sample.
    let frames = s["frames"].as_u64().unwrap();
    assert!((165..=175).contains(&frames), "frames {frames}");
    assert_eq!(s["non_finite_events"].as_u64(), Some(0));
    assert_eq!(s["samples_rejected"].as_u64(), Some(0));
    assert!(s["max_penetration_m"].as_f64().unwrap() < 0.01);
    assert!(out.metadata().unwrap().len() > 0);
}
