//! `cloth_replay` is deterministic: the same bag and parameters give byte-identical output,
//! run after run and with two replays competing for the CPU at once.

mod replay_util;
mod support;

use std::process::Stdio;

use replay_util::*;

#[test]
fn repeated_and_concurrent_replays_are_byte_identical() {
    // Same output names in different folders: the bag metadata names its files.
    let dirs: Vec<_> = (0..3).map(|_| scratch("determinism")).collect();
    let input = fixture("demo_100hz_sqlite3");
    let s = replay(&input, &dirs[0].join("out.mcap"), &[]);
    assert!(s["frames"].as_u64().unwrap() > 50);
    replay(&input, &dirs[0].join("out"), &[]);
    // Two at once, loading both cores.
    let spawn = |out: std::path::PathBuf| {
        cloth_replay()
            .arg(&input)
            .arg("--out")
            .arg(out)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let children = [spawn(dirs[1].join("out.mcap")), spawn(dirs[2].join("out"))];
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let read = |p: std::path::PathBuf| std::fs::read(p).unwrap();
    let file = read(dirs[0].join("out.mcap"));
    assert_eq!(
        file,
        read(dirs[1].join("out.mcap")),
        "concurrent run differs"
    );
    for f in ["out_0.mcap", "metadata.yaml"] {
        assert_eq!(
            read(dirs[0].join("out").join(f)),
            read(dirs[2].join("out").join(f)),
            "folder output {f} differs"
        );
    }
}

#[test]
fn a_parameter_changes_the_output() {
    // The determinism test above could pass on an output that ignored its input; this one
    // shows the bytes do depend on the parameters.
    let dir = scratch("params-matter");
    let input = fixture("demo_100hz_sqlite3");
    let (a, b) = (dir.join("a.mcap"), dir.join("b.mcap"));
    replay(&input, &a, &[]);
    let s = replay(
        &input,
        &b,
        &[
            "--ros-args",
            "-p",
            "collision.friction:=0.05",
            "-p",
            "sim.rate_hz:=30.0",
        ],
    );
    assert_eq!(s["rate_hz"], 30.0);
    assert_eq!(s["frames"], 30, "{s}");
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}
