//! `cloth_replay record` and `play` over DDS (loopback only, private domain): a bag played
//! onto `/tf` is recorded back with every message and stamp, and the recording replays.

mod replay_util;
mod support;

use std::collections::BTreeSet;
use std::process::{Command, Stdio};
use std::time::Duration;

use cloth_sim::bag::BagReader;
use cloth_sim::ros::msgs::from_cdr_bytes;
use cloth_sim::ros::msgs::tf2_msgs::TFMessage;
use replay_util::*;

fn dds(mut c: Command, domain: &support::Domain) -> Command {
    c.env("ROS_DOMAIN_ID", domain.id.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("ROS_LOCALHOST_ONLY", "1");
    c
}

fn stamps(bag: &std::path::Path) -> BTreeSet<i64> {
    BagReader::open(bag)
        .unwrap()
        .messages_on(&["/tf"])
        .map(|m| {
            from_cdr_bytes::<TFMessage>(&m.data).unwrap().transforms[0]
                .header
                .stamp
                .to_nanos()
        })
        .collect()
}

#[test]
fn a_played_bag_is_recorded_back_and_replays() {
    let domain = support::domain();
    let dir = scratch("live");
    let input = dancer_bag(&dir.join("input.mcap"), 100.0, 1.5);
    let recorded = dir.join("recorded.mcap");
    let recorder = dds(cloth_replay(), &domain)
        .args([
            "record",
            "--duration",
            "25",
            "--max-messages",
            "150",
            "--out",
        ])
        .arg(&recorded)
        .args(["/tf", "/tf_static"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let player = dds(cloth_replay(), &domain)
        .arg("play")
        .arg(&input)
        .args([
            "--wait-for-subscriber",
            "15",
            "--delay",
            "1.0",
            "--duration",
            "25",
        ])
        .output()
        .unwrap();
    assert!(player.status.success(), "play: {}", stderr(&player));
    assert!(
        stderr(&player).contains("published 150 messages"),
        "{}",
        stderr(&player)
    );
    let rec = recorder.wait_with_output().unwrap();
    assert!(rec.status.success(), "record: {}", stderr(&rec));

    let sent = stamps(&input);
    let got = stamps(&recorded);
    assert_eq!(sent.len(), 150);
    // Reliable /tf on loopback: every message arrives, stamps untouched.
    assert_eq!(got, sent, "recorded stamps differ from the played ones");
    let bag = BagReader::open(&recorded).unwrap();
    let tf = bag.topic("/tf").unwrap();
    assert_eq!(tf.type_name, "tf2_msgs/msg/TFMessage");
    assert!(tf.offered_qos_profiles.contains("reliable"));
    // Played at the recorded rate: not all in one burst.
    let (a, b) = bag.time_range().unwrap();
    let span = (b - a) as f64 * 1e-9;
    assert!((0.5..10.0).contains(&span), "recorded over {span} s");

    let s = replay(&recorded, &dir.join("replayed.mcap"), &[]);
    assert_eq!(s["samples"], 150, "{s}");
    assert!(s["frames"].as_u64().unwrap() >= 89, "{s}");
}

#[test]
fn record_and_play_refuse_bad_arguments_in_one_line() {
    let domain = support::domain();
    let dir = scratch("live-args");
    for (args, what) in [
        (vec!["record"], "missing --out"),
        (vec!["play"], "missing BAG"),
        (vec!["play", "nope.mcap", "--rate", "0"], "--rate"),
    ] {
        let o = dds(cloth_replay(), &domain)
            .args(&args)
            .current_dir(&dir)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains(what), "{args:?}: {}", stderr(&o));
    }
    let o = dds(cloth_replay(), &domain)
        .args(["play", "missing.mcap"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("no such file"), "{}", stderr(&o));
}
