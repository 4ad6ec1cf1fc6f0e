//! `cloth_replay CLIP.bvh`: a BVH file replayed directly, with the penetration statistics in
//! the summary, and damaged files refused with their line (fixtures: `tests/data/mocap/`, CMU's
//! acknowledgement in its README).

use std::path::{Path, PathBuf};
use std::process::Command;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/mocap")
        .join(name)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cloth_sim_replay_bvh_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn replay(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cloth_replay"))
        .args(args)
        .env("ROS_DOMAIN_ID", "141")
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .output()
        .unwrap()
}

#[test]
fn a_bvh_clip_replays_with_penetration_statistics() {
    let out = tmp("jumps.mcap");
    let summary = tmp("jumps.json");
    let clip = fixture("cmu_01_01_jumps_0-2s.bvh");
    let o = replay(&[
        clip.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--summary-json",
        summary.to_str().unwrap(),
        "--bvh-units",
        "cmu",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["storage"], "bvh");
    assert_eq!(s["preset"], "bvh");
    // 241 frames of .0083333 s (the file's frame time, a hair under 1/120 s) end at
    // 1.99999 s: the first placement plus 60 Hz frames at 1/60 ... 119/60 s.
    assert_eq!(s["frames"], 120, "{s}");
    let p = &s["penetration"];
    assert_eq!(p["frames"], 119);
    let (p50, p99, max) = (
        p["p50_m"].as_f64().unwrap(),
        p["p99_m"].as_f64().unwrap(),
        p["max_m"].as_f64().unwrap(),
    );
    assert!(p50 <= p99 && p99 <= max && max <= 0.010, "{p}");
    assert_eq!(s["max_penetration_m"].as_f64().unwrap(), max);
    assert_eq!(s["non_finite_events"], 0);
    assert!(std::fs::metadata(&out).unwrap().len() > 0);
}

#[test]
fn a_damaged_bvh_is_one_line_with_its_line_number_and_leaves_nothing() {
    let text = std::fs::read_to_string(fixture("cmu_01_01_jumps_0-2s.bvh")).unwrap();
    // Truncated motion: the last 40 frames cut off.
    let lines: Vec<&str> = text.lines().collect();
    let cut = lines[..lines.len() - 40].join("\n");
    let bad = tmp("cut.bvh");
    std::fs::write(&bad, cut).unwrap();
    let out = tmp("cut.mcap");
    let o = replay(&[bad.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    let expect = format!(
        "line {}: motion truncated: 201 of 241 frames",
        lines.len() - 39
    );
    assert!(err.contains(&expect), "{err}");
    assert!(!out.exists(), "nothing written");
    // A NaN in the first frame (the line after `Frame Time:`).
    let k = lines
        .iter()
        .position(|l| l.starts_with("Frame Time"))
        .unwrap()
        + 1;
    let mut nan_lines = lines.clone();
    let first = format!("nan {}", lines[k].split_once(' ').unwrap().1);
    nan_lines[k] = &first;
    let nan = nan_lines.join("\n");
    std::fs::write(&bad, nan).unwrap();
    let o = replay(&[bad.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("not a finite number"),
        "{err}"
    );
    // Unknown options are refused before anything is read.
    let o = replay(&[
        bad.to_str().unwrap(),
        "--out",
        "x.mcap",
        "--bvh-units",
        "furlong",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--bvh-units"));
}

/// `garment.texture` colours a BVH replay's mesh as it does a bag's (the BVH path once left
/// the print out), one colour a vertex, the same on every frame.
#[test]
fn a_bvh_replay_shows_the_garments_print() {
    use cloth_sim::bag::BagReader;
    use cloth_sim::ros::msgs::from_cdr_bytes;
    use cloth_sim::ros::msgs::visualization_msgs::MarkerArray;
    let out = tmp("print.mcap");
    let clip = fixture("cmu_01_01_jumps_0-2s.bvh");
    let o = replay(&[
        clip.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--bvh-units",
        "cmu",
        "--ros-args",
        "-p",
        "garment.texture:=hula",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bag = BagReader::open(&out).unwrap();
    let mut first: Option<Vec<[u32; 4]>> = None;
    let mut frames = 0;
    for m in bag.messages().filter(|m| m.topic == "/cloth/markers") {
        let a: MarkerArray = from_cdr_bytes(&m.data).unwrap();
        let mesh = a.markers.iter().find(|k| k.ns == "cloth").expect("mesh");
        assert_eq!(mesh.colors.len(), mesh.points.len(), "a colour a vertex");
        let colors: Vec<[u32; 4]> = mesh
            .colors
            .iter()
            .map(|c| [c.r, c.g, c.b, c.a].map(f32::to_bits))
            .collect();
        let distinct: std::collections::BTreeSet<_> = colors.iter().collect();
        assert!(
            distinct.len() > 4,
            "a print, not one colour: {}",
            distinct.len()
        );
        assert_eq!(first.get_or_insert_with(|| colors.clone()), &colors);
        frames += 1;
    }
    assert_eq!(frames, 120);
}
