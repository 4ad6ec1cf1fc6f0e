//! rosbag2 storage: write then read back, determinism, atomic output, and damaged input.

mod support;

use std::fs;
use std::path::Path;

use cloth_sim::bag::{
    cdr, BagError, BagReader, BagWriter, Compression, QosProfile, StorageKind, TopicSpec,
    WriterOptions,
};
use support::scratch;

const POINT_DEF: &str = "float64 x\nfloat64 y\nfloat64 z\n";

fn point_topic(name: &str, qos: QosProfile) -> TopicSpec {
    TopicSpec::new(name, "geometry_msgs/msg/Point", POINT_DEF, qos)
        .with_type_hash(format!("RIHS01_{}", "ab".repeat(32)))
}

#[derive(serde::Serialize, serde::Deserialize, Debug, PartialEq)]
struct Point {
    x: f64,
    y: f64,
    z: f64,
}

/// Writes /a (4 messages) and /b (3 messages) with interleaved, out-of-order log times.
fn write_sample(
    out: &Path,
    options: WriterOptions,
) -> Result<cloth_sim::bag::WriteSummary, BagError> {
    let mut w = BagWriter::create(out, options)?;
    let a = w.add_topic(&point_topic("/a", QosProfile::reliable(10)))?;
    let b = w.add_topic(&point_topic("/b", QosProfile::transient_local(1)))?;
    let times_a = [30u64, 10, 20, 40];
    for (i, t) in times_a.iter().enumerate() {
        let p = Point {
            x: i as f64,
            y: *t as f64,
            z: 0.5,
        };
        w.write(a, 1_000 + t, 900 + t, &cdr::encode_cdr(&p).unwrap())?;
    }
    for t in [15u64, 25, 35] {
        let p = Point {
            x: -1.0,
            y: t as f64,
            z: 1.5,
        };
        w.write(b, 1_000 + t, 1_000 + t, &cdr::encode_cdr(&p).unwrap())?;
    }
    w.finish()
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn mcap_file_round_trip_keeps_topics_payloads_and_sorts_by_log_time() {
    let dir = scratch("rt_file");
    let out = dir.join("out.mcap");
    let summary = write_sample(&out, WriterOptions::default()).unwrap();
    assert_eq!(summary.message_count, 7);
    assert_eq!(summary.time_range, Some((1_010, 1_040)));
    assert_eq!(entries(&dir), vec!["out.mcap".to_string()]);

    let bag = BagReader::open(&out).unwrap();
    assert_eq!(bag.storage(), StorageKind::Mcap);
    let names: Vec<&str> = bag.topics().iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["/a", "/b"]);
    let a = bag.topic("/a").unwrap();
    assert_eq!(a.type_name, "geometry_msgs/msg/Point");
    assert_eq!(a.serialization_format, "cdr");
    assert_eq!(a.definition.as_deref(), Some(POINT_DEF));
    assert_eq!(a.definition_encoding.as_deref(), Some("ros2msg"));
    assert_eq!(a.message_count, 4);
    assert!(a.type_hash.as_deref().unwrap().starts_with("RIHS01_abab"));
    assert!(a.offered_qos_profiles.starts_with(
        "- history: keep_last\n  depth: 10\n  reliability: reliable\n  durability: volatile\n"
    ));
    let b = bag.topic("/b").unwrap();
    assert!(b
        .offered_qos_profiles
        .contains("durability: transient_local"));
    assert!(!b.offered_qos_profiles.ends_with('\n'));

    let times: Vec<u64> = bag.messages().map(|m| m.log_time_ns).collect();
    assert_eq!(times, [1_010, 1_015, 1_020, 1_025, 1_030, 1_035, 1_040]);
    let first = bag.messages().next().unwrap();
    assert_eq!(first.topic, "/a");
    assert_eq!(first.publish_time_ns, Some(910));
    assert_eq!(&first.data[..4], &cdr::CDR_LE_HEADER);
    let p: Point = cdr::decode_cdr(&first.data).unwrap();
    assert_eq!(
        p,
        Point {
            x: 1.0,
            y: 10.0,
            z: 0.5
        }
    );
    let only_b: Vec<u64> = bag.messages_on(&["/b"]).map(|m| m.log_time_ns).collect();
    assert_eq!(only_b, [1_015, 1_025, 1_035]);
    assert!(matches!(
        bag.require_topic("/nope"),
        Err(BagError::NoSuchTopic { .. })
    ));
}

#[test]
fn folder_output_has_version_9_metadata_matching_the_file() {
    let dir = scratch("rt_folder");
    let out = dir.join("run1");
    let summary = write_sample(&out, WriterOptions::default()).unwrap();
    assert_eq!(entries(&dir), vec!["run1".to_string()]);
    assert_eq!(
        entries(&out),
        vec!["metadata.yaml".to_string(), "run1_0.mcap".to_string()]
    );
    assert_eq!(summary.mcap_path, out.join("run1_0.mcap"));

    let text = fs::read_to_string(out.join("metadata.yaml")).unwrap();
    let y: serde_norway::Value = serde_norway::from_str(&text).unwrap();
    let info = &y["rosbag2_bagfile_information"];
    assert_eq!(info["version"].as_i64(), Some(9));
    assert_eq!(info["storage_identifier"].as_str(), Some("mcap"));
    assert_eq!(info["relative_file_paths"][0].as_str(), Some("run1_0.mcap"));
    assert_eq!(info["message_count"].as_i64(), Some(7));
    assert_eq!(info["duration"]["nanoseconds"].as_i64(), Some(30));
    assert_eq!(
        info["starting_time"]["nanoseconds_since_epoch"].as_i64(),
        Some(1_010)
    );
    assert_eq!(info["files"][0]["path"].as_str(), Some("run1_0.mcap"));
    assert_eq!(info["files"][0]["message_count"].as_i64(), Some(7));
    let t1 = &info["topics_with_message_count"][1];
    assert_eq!(t1["message_count"].as_i64(), Some(3));
    assert_eq!(t1["topic_metadata"]["name"].as_str(), Some("/b"));
    let q = &t1["topic_metadata"]["offered_qos_profiles"][0];
    assert_eq!(q["durability"].as_str(), Some("transient_local"));
    assert_eq!(q["depth"].as_i64(), Some(1));
    assert_eq!(q["deadline"]["sec"].as_i64(), Some(9_223_372_036));
    assert_eq!(info["compression_format"].as_str(), Some(""));
    assert_eq!(info["ros_distro"].as_str(), Some("jazzy"));

    let bag = BagReader::open(&out).unwrap();
    assert_eq!(bag.files(), [out.join("run1_0.mcap")]);
    assert_eq!(bag.message_count(), 7);
    assert_eq!(bag.topic("/b").unwrap().message_count, 3);
    // The lone file reads the same.
    let file = BagReader::open(out.join("run1_0.mcap")).unwrap();
    assert_eq!(file.into_messages(), bag.into_messages());
}

#[test]
fn same_input_gives_byte_identical_output() {
    let dir = scratch("determinism");
    for compression in [Compression::None, Compression::Zstd, Compression::Lz4] {
        let opts = WriterOptions {
            compression,
            chunk_size: 64, // several chunks
            ..WriterOptions::default()
        };
        // Same file name: the name is part of the recorded metadata.
        write_sample(&dir.join("x.mcap"), opts.clone()).unwrap();
        let first = fs::read(dir.join("x.mcap")).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(20));
        write_sample(&dir.join("x.mcap"), opts.clone()).unwrap();
        let second = fs::read(dir.join("x.mcap")).unwrap();
        assert!(first == second, "{compression:?}: two runs differ");
        write_sample(&dir.join("f"), opts.clone()).unwrap();
        let meta1 = fs::read(dir.join("f/metadata.yaml")).unwrap();
        let file1 = fs::read(dir.join("f/f_0.mcap")).unwrap();
        write_sample(&dir.join("f"), opts).unwrap();
        assert!(meta1 == fs::read(dir.join("f/metadata.yaml")).unwrap());
        assert!(file1 == fs::read(dir.join("f/f_0.mcap")).unwrap());
        // Chunked output still reads back whole.
        assert_eq!(
            BagReader::open(dir.join("x.mcap")).unwrap().message_count(),
            7
        );
    }
}

#[test]
fn dropped_writer_leaves_no_output_and_no_temp_file() {
    let dir = scratch("drop");
    for out in [dir.join("a.mcap"), dir.join("bagdir")] {
        let mut w = BagWriter::create(&out, WriterOptions::default()).unwrap();
        let t = w
            .add_topic(&point_topic("/a", QosProfile::reliable(10)))
            .unwrap();
        w.write(t, 1, 1, &[0, 1, 0, 0]).unwrap();
        assert_eq!(entries(&dir).len(), 1, "a temp file while writing");
        drop(w);
        assert!(entries(&dir).is_empty(), "left behind: {:?}", entries(&dir));
    }
}

#[test]
fn rewriting_replaces_a_previous_output_atomically() {
    let dir = scratch("replace");
    let out = dir.join("bag");
    write_sample(&out, WriterOptions::default()).unwrap();
    let mut w = BagWriter::create(&out, WriterOptions::default()).unwrap();
    let t = w
        .add_topic(&point_topic("/only", QosProfile::reliable(1)))
        .unwrap();
    w.write(t, 5, 5, &[0, 1, 0, 0]).unwrap();
    // The old bag is intact until finish().
    assert_eq!(BagReader::open(&out).unwrap().message_count(), 7);
    w.finish().unwrap();
    let bag = BagReader::open(&out).unwrap();
    assert_eq!(bag.message_count(), 1);
    assert_eq!(entries(&dir), vec!["bag".to_string()]);
    let refuse = WriterOptions {
        overwrite: false,
        ..WriterOptions::default()
    };
    assert!(matches!(
        BagWriter::create(&out, refuse),
        Err(BagError::Unwritable { .. })
    ));
}

#[test]
fn unwritable_outputs_fail_before_any_work() {
    let dir = scratch("unwritable");
    let missing = dir.join("no/such/dir/out.mcap");
    let e = BagWriter::create(&missing, WriterOptions::default()).unwrap_err();
    assert!(matches!(e, BagError::Unwritable { .. }), "{e}");
    assert!(e.to_string().contains("does not exist"), "{e}");
    // A regular file as the parent directory.
    fs::write(dir.join("plain"), b"x").unwrap();
    let e = BagWriter::create(dir.join("plain/out.mcap"), WriterOptions::default()).unwrap_err();
    assert!(matches!(e, BagError::Unwritable { .. }), "{e}");
    // A folder that is not a bag is never replaced.
    fs::create_dir(dir.join("photos")).unwrap();
    fs::write(dir.join("photos/cat.jpg"), b"meow").unwrap();
    let e = BagWriter::create(dir.join("photos"), WriterOptions::default()).unwrap_err();
    assert!(e.to_string().contains("not a rosbag2 folder"), "{e}");
    assert!(dir.join("photos/cat.jpg").exists());
    // Bad topics are refused with the name in the message.
    let mut w = BagWriter::create(dir.join("ok.mcap"), WriterOptions::default()).unwrap();
    let e = w
        .add_topic(&point_topic("relative", QosProfile::reliable(1)))
        .unwrap_err();
    assert!(e.to_string().contains("'relative'"), "{e}");
    w.add_topic(&point_topic("/a", QosProfile::reliable(1)))
        .unwrap();
    assert!(w
        .add_topic(&point_topic("/a", QosProfile::reliable(1)))
        .is_err());
}

#[test]
fn bad_inputs_give_typed_errors() {
    let dir = scratch("bad_inputs");
    assert!(matches!(
        BagReader::open(dir.join("nothing")),
        Err(BagError::NotFound { .. })
    ));
    assert!(matches!(
        BagReader::open(&dir),
        Err(BagError::NotABag { .. })
    ));
    fs::write(dir.join("notes.txt"), b"hello, not a bag").unwrap();
    assert!(matches!(
        BagReader::open(dir.join("notes.txt")),
        Err(BagError::NotABag { .. })
    ));
    fs::write(dir.join("empty.mcap"), b"").unwrap();
    let e = BagReader::open(dir.join("empty.mcap")).unwrap_err();
    assert!(
        matches!(e, BagError::NotABag { .. }) && e.to_string().contains("empty.mcap"),
        "{e}"
    );

    let bag = dir.join("bag");
    write_sample(&bag, WriterOptions::default()).unwrap();
    let meta = fs::read_to_string(bag.join("metadata.yaml")).unwrap();
    fs::write(
        bag.join("metadata.yaml"),
        meta.replace("version: 9", "version: 10"),
    )
    .unwrap();
    assert!(matches!(
        BagReader::open(&bag),
        Err(BagError::UnsupportedStorage { .. })
    ));
    fs::write(
        bag.join("metadata.yaml"),
        meta.replace("storage_identifier: mcap", "storage_identifier: rosbag_v1"),
    )
    .unwrap();
    assert!(matches!(
        BagReader::open(&bag),
        Err(BagError::UnsupportedStorage { .. })
    ));
    fs::write(
        bag.join("metadata.yaml"),
        meta.replace("- bag_0.mcap", "- gone_0.mcap"),
    )
    .unwrap();
    let e = BagReader::open(&bag).unwrap_err();
    assert!(
        matches!(e, BagError::BadMetadata { .. }) && e.to_string().contains("gone_0.mcap"),
        "{e}"
    );
    fs::write(bag.join("metadata.yaml"), "rosbag2_bagfile_information: [").unwrap();
    assert!(matches!(
        BagReader::open(&bag),
        Err(BagError::BadMetadata { .. })
    ));
}

#[test]
fn folder_with_several_files_merges_them_in_log_time_order() {
    let dir = scratch("multi");
    let bag = dir.join("split");
    fs::create_dir(&bag).unwrap();
    write_sample(&bag.join("split_0.mcap"), WriterOptions::default()).unwrap();
    let mut w = BagWriter::create(bag.join("split_1.mcap"), WriterOptions::default()).unwrap();
    let a = w
        .add_topic(&point_topic("/a", QosProfile::reliable(10)))
        .unwrap();
    for t in [1_012u64, 1_050] {
        w.write(
            a,
            t,
            t,
            &cdr::encode_cdr(&Point {
                x: 9.0,
                y: 9.0,
                z: 9.0,
            })
            .unwrap(),
        )
        .unwrap();
    }
    w.finish().unwrap();
    // A version-5 style metadata.yaml (offered_qos_profiles as a string).
    fs::write(
        bag.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n  relative_file_paths:\n    - split_0.mcap\n    - split_1.mcap\n  topics_with_message_count:\n    - topic_metadata:\n        name: /a\n        type: geometry_msgs/msg/Point\n        serialization_format: cdr\n        offered_qos_profiles: \"- history: 3\\n  depth: 0\\n\"\n      message_count: 6\n  compression_format: \"\"\n  compression_mode: \"\"\n",
    )
    .unwrap();
    let r = BagReader::open(&bag).unwrap();
    assert_eq!(r.files().len(), 2);
    assert_eq!(r.topic("/a").unwrap().message_count, 6);
    assert!(r
        .topic("/a")
        .unwrap()
        .offered_qos_profiles
        .starts_with("- history: 3"));
    let times: Vec<u64> = r.messages_on(&["/a"]).map(|m| m.log_time_ns).collect();
    assert_eq!(times, [1_010, 1_012, 1_020, 1_030, 1_040, 1_050]);
}

/// rosbag2's sqlite3 schema (Jazzy: with type_description_hash and message_definitions).
#[test]
fn sqlite3_bag_reads_in_timestamp_order_with_definitions() {
    let dir = scratch("sqlite");
    let path = dir.join("x.db3");
    {
        let c = rusqlite::Connection::open(&path).unwrap();
        c.execute_batch(
            "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
             INSERT INTO schema VALUES (4, 'jazzy');
             CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL,
                type_description_hash TEXT NOT NULL);
             CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
                timestamp INTEGER NOT NULL, data BLOB NOT NULL);
             CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL,
                encoding TEXT NOT NULL, encoded_message_definition TEXT NOT NULL,
                type_description_hash TEXT NOT NULL);
             INSERT INTO topics VALUES (1, '/p', 'geometry_msgs/msg/Point', 'cdr', '- history: keep_last', 'RIHS01_00');
             INSERT INTO message_definitions VALUES (1, 'geometry_msgs/msg/Point', 'ros2msg', 'float64 x', 'RIHS01_00');",
        )
        .unwrap();
        for (i, t) in [(1, 300i64), (2, 100), (3, 200)] {
            c.execute(
                "INSERT INTO messages VALUES (?1, 1, ?2, ?3)",
                rusqlite::params![
                    i,
                    t,
                    cdr::encode_cdr(&Point {
                        x: t as f64,
                        y: 0.0,
                        z: 0.0
                    })
                    .unwrap()
                ],
            )
            .unwrap();
        }
    }
    let r = BagReader::open(&path).unwrap();
    assert_eq!(r.storage(), StorageKind::Sqlite3);
    let p = r.topic("/p").unwrap();
    assert_eq!(p.definition.as_deref(), Some("float64 x"));
    assert_eq!(p.type_hash.as_deref(), Some("RIHS01_00"));
    let xs: Vec<f64> = r
        .messages()
        .map(|m| cdr::decode_cdr::<Point>(&m.data).unwrap().x)
        .collect();
    assert_eq!(xs, [100.0, 200.0, 300.0]);
    assert!(r.messages().all(|m| m.publish_time_ns.is_none()));
}

/// Truncating or flipping bytes anywhere gives an error or the original content, never a
/// panic and never silently different messages; damage inside an uncompressed chunk's records
/// is always caught (chunk CRC), and so is every truncation.
#[test]
fn damaged_mcap_files_are_errors_not_panics() {
    let dir = scratch("fuzz_mcap");
    for compression in [Compression::None, Compression::Zstd, Compression::Lz4] {
        let good = dir.join("good.mcap");
        let opts = WriterOptions {
            compression,
            chunk_size: 128,
            ..WriterOptions::default()
        };
        write_sample(&good, opts).unwrap();
        let bytes = fs::read(&good).unwrap();
        let original = BagReader::open(&good).unwrap();
        let summary = mcap::read::Summary::read(&bytes).unwrap().unwrap();
        let chunk = &summary.chunk_indexes[0];
        // Records start after the chunk header (opcode, length, times, sizes, crc, compression, length).
        let records_start = chunk.chunk_start_offset as usize
            + 1
            + 8
            + 8
            + 8
            + 8
            + 4
            + 4
            + chunk.compression.len()
            + 8;
        let records_end = (chunk.chunk_start_offset + chunk.chunk_length) as usize;
        let bad = dir.join("bad.mcap");
        for len in (0..bytes.len()).step_by(7) {
            fs::write(&bad, &bytes[..len]).unwrap();
            match BagReader::open(&bad) {
                Err(BagError::Corrupted { path, .. }) | Err(BagError::NotABag { path, .. }) => {
                    assert_eq!(path, bad)
                }
                other => panic!(
                    "truncated to {len}/{}: {:?}",
                    bytes.len(),
                    other.map(|b| b.message_count())
                ),
            }
        }
        let mut detected = 0;
        // Every byte of the uncompressed file; every third of the compressed ones (time).
        let step = if compression == Compression::None {
            1
        } else {
            3
        };
        for pos in (0..bytes.len()).step_by(step) {
            let mut b = bytes.clone();
            b[pos] ^= 0x5a;
            fs::write(&bad, &b).unwrap();
            match BagReader::open(&bad) {
                Err(_) => detected += 1,
                Ok(r) => {
                    assert!(
                        r.topics() == original.topics() && r.messages().eq(original.messages()),
                        "{compression:?}: flip at {pos} read as different content"
                    );
                    assert!(
                        compression != Compression::None
                            || !(records_start..records_end).contains(&pos),
                        "flip at {pos} inside chunk records not detected"
                    );
                }
            }
        }
        assert!(detected > 0);
    }
}

#[test]
fn damaged_sqlite_files_are_errors_not_panics() {
    let dir = scratch("fuzz_db3");
    let good = dir.join("good.db3");
    {
        let c = rusqlite::Connection::open(&good).unwrap();
        c.execute_batch(
            "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT, type TEXT, serialization_format TEXT, offered_qos_profiles TEXT);
             CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER, data BLOB);
             INSERT INTO topics VALUES (1, '/p', 'geometry_msgs/msg/Point', 'cdr', '');",
        )
        .unwrap();
        for i in 0..200i64 {
            c.execute(
                "INSERT INTO messages VALUES (?1, 1, ?1, ?2)",
                rusqlite::params![i, vec![7u8; 64]],
            )
            .unwrap();
        }
    }
    assert_eq!(BagReader::open(&good).unwrap().message_count(), 200);
    let bytes = fs::read(&good).unwrap();
    let bad = dir.join("bad.db3");
    let mut errors = 0;
    let mut tries = 0;
    for len in (0..bytes.len()).step_by(509) {
        fs::write(&bad, &bytes[..len]).unwrap();
        tries += 1;
        if BagReader::open(&bad).is_err() {
            errors += 1;
        }
    }
    // Every cut below the full size loses pages that sqlite's checks notice.
    assert_eq!(errors, tries, "some truncations read as valid");
    for pos in (0..bytes.len()).step_by(97) {
        let mut b = bytes.clone();
        b[pos] ^= 0xff;
        fs::write(&bad, &b).unwrap();
        let _ = BagReader::open(&bad); // must return, Ok or Err
    }
}

/// A recorder killed before its summary, or a minimal writer: no chunks, no indexes, no
/// summary section. The linear scan must read it all the same.
#[test]
fn unchunked_mcap_without_summary_reads_by_linear_scan() {
    let dir = scratch("no_summary");
    let path = dir.join("plain.mcap");
    {
        let f = std::io::BufWriter::new(fs::File::create(&path).unwrap());
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .use_chunks(false)
            .emit_summary_records(false)
            .emit_summary_offsets(false)
            .emit_statistics(false)
            .emit_message_indexes(false)
            .emit_chunk_indexes(false)
            .create(f)
            .unwrap();
        let sid = w
            .add_schema("geometry_msgs/msg/Point", "ros2msg", POINT_DEF.as_bytes())
            .unwrap();
        let cid = w
            .add_channel(sid, "/p", "cdr", &Default::default())
            .unwrap();
        // A channel without schema: its type must come from elsewhere.
        let bare = w
            .add_channel(0, "/bare", "cdr", &Default::default())
            .unwrap();
        for (seq, t) in [(1u32, 30u64), (2, 10), (3, 20)] {
            let data = cdr::encode_cdr(&Point {
                x: t as f64,
                y: 0.0,
                z: 0.0,
            })
            .unwrap();
            let header = mcap::records::MessageHeader {
                channel_id: cid,
                sequence: seq,
                log_time: t,
                publish_time: t,
            };
            w.write_to_known_channel(&header, &data).unwrap();
        }
        w.finish().unwrap();
        let _ = bare;
    }
    assert!(mcap::read::Summary::read(&fs::read(&path).unwrap())
        .unwrap()
        .is_none_or(|s| s.chunk_indexes.is_empty()));
    let bag = BagReader::open(&path).unwrap();
    let xs: Vec<f64> = bag
        .messages()
        .map(|m| cdr::decode_cdr::<Point>(&m.data).unwrap().x)
        .collect();
    assert_eq!(xs, [10.0, 20.0, 30.0]);
    assert_eq!(bag.topic("/bare").unwrap().type_name, "");
    assert_eq!(bag.topic("/bare").unwrap().message_count, 0);
}

#[test]
fn messages_on_a_channel_without_type_are_an_unknown_type_error() {
    let dir = scratch("no_type");
    let path = dir.join("bare.mcap");
    {
        let f = std::io::BufWriter::new(fs::File::create(&path).unwrap());
        let mut w = mcap::WriteOptions::new().profile("ros2").create(f).unwrap();
        let cid = w
            .add_channel(0, "/skeleton", "cdr", &Default::default())
            .unwrap();
        let header = mcap::records::MessageHeader {
            channel_id: cid,
            sequence: 1,
            log_time: 1,
            publish_time: 1,
        };
        w.write_to_known_channel(&header, &[0, 1, 0, 0]).unwrap();
        w.finish().unwrap();
    }
    let e = BagReader::open(&path).unwrap_err();
    assert!(
        matches!(&e, BagError::UnknownTopicType { topic, .. } if topic == "/skeleton"),
        "{e}"
    );
    // A metadata.yaml naming the type resolves it.
    let bag = dir.join("withmeta");
    fs::create_dir(&bag).unwrap();
    fs::rename(&path, bag.join("bare.mcap")).unwrap();
    fs::write(
        bag.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  relative_file_paths: [bare.mcap]\n  topics_with_message_count:\n    - topic_metadata: {name: /skeleton, type: cloth_sim/msg/Skeleton, serialization_format: cdr, offered_qos_profiles: [], type_description_hash: ''}\n      message_count: 1\n",
    )
    .unwrap();
    let r = BagReader::open(&bag).unwrap();
    assert_eq!(
        r.messages().next().unwrap().type_name,
        "cloth_sim/msg/Skeleton"
    );
}

/// 40 payloads of 300 kB on two topics (12 MB: past `SYNC_EVERY`, so the thread syncs while
/// writing), each filled from its index.
fn big_payloads() -> Vec<(usize, u64, Vec<u8>)> {
    (0..40usize)
        .map(|i| {
            let mut p = vec![0u8, 1, 0, 0];
            p.extend((0..300_000).map(|k| (k * 7 + i * 13) as u8));
            (i % 2, 1_000 + i as u64, p)
        })
        .collect()
}

fn two_topics(w: &mut BagWriter) -> [cloth_sim::bag::TopicId; 2] {
    [
        w.add_topic(&point_topic("/a", QosProfile::reliable(10)))
            .unwrap(),
        w.add_topic(&point_topic("/b", QosProfile::reliable(10)))
            .unwrap(),
    ]
}

#[test]
fn background_writer_gives_the_direct_writers_bytes() {
    use cloth_sim::bag::{background::SYNC_EVERY, BackgroundWriter};
    let dir = scratch("background");
    let msgs = big_payloads();
    let total: usize = msgs.iter().map(|m| m.2.len()).sum();
    assert!(
        total as u64 > SYNC_EVERY,
        "the syncs while writing are exercised"
    );
    for compression in [Compression::None, Compression::Zstd] {
        let opts = WriterOptions {
            compression,
            ..WriterOptions::default()
        };
        let out = dir.join("x.mcap");
        let mut w = BagWriter::create(&out, opts.clone()).unwrap();
        let ids = two_topics(&mut w);
        for (t, ns, p) in &msgs {
            w.write(ids[*t], *ns, *ns, p).unwrap();
        }
        w.finish().unwrap();
        let direct = fs::read(&out).unwrap();

        let mut w = BagWriter::create(&out, opts).unwrap();
        let ids = two_topics(&mut w);
        let mut bg = BackgroundWriter::spawn(w).unwrap();
        for (t, ns, p) in &msgs {
            // Recycled buffers come back empty, whatever they held.
            let mut b = bg.buffer(ids[*t]);
            assert!(b.is_empty());
            b.extend_from_slice(p);
            bg.write(ids[*t], *ns, *ns, b).unwrap();
        }
        let summary = bg.finish().unwrap();
        assert_eq!(summary.message_count, 40);
        assert!(
            fs::read(&out).unwrap() == direct,
            "{compression:?}: the background writer's file differs"
        );
        assert_eq!(
            entries(&dir),
            vec!["x.mcap".to_string()],
            "no temp file left"
        );
    }
}

#[test]
fn background_writer_reports_a_failed_write_and_leaves_no_output() {
    use cloth_sim::bag::BackgroundWriter;
    let dir = scratch("background-error");
    let out = dir.join("x.mcap");
    let mut w = BagWriter::create(&out, WriterOptions::default()).unwrap();
    let ids = two_topics(&mut w);
    let mut other = BagWriter::create(dir.join("other.mcap"), WriterOptions::default()).unwrap();
    let _ = two_topics(&mut other);
    let unknown = other
        .add_topic(&point_topic("/c", QosProfile::reliable(10)))
        .unwrap();
    drop(other);
    let mut bg = BackgroundWriter::spawn(w).unwrap();
    bg.write(ids[0], 1, 1, vec![0, 1, 0, 0]).unwrap();
    // A topic this writer never added: the thread stops on it; the error reaches a later
    // write or finish, naming the topic.
    let mut err = bg.write(unknown, 2, 2, vec![0, 1, 0, 0]).err();
    for k in 0..200 {
        if err.is_some() {
            break;
        }
        err = bg.write(ids[1], 3 + k, 3 + k, vec![0, 1, 0, 0]).err();
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let err = match err {
        Some(e) => e,
        None => bg.finish().expect_err("the unknown topic fails the output"),
    };
    assert!(err.to_string().contains("unknown topic id 2"), "{err}");
    assert!(entries(&dir).is_empty(), "left behind: {:?}", entries(&dir));
}

#[test]
fn dropped_background_writer_leaves_no_output_and_no_temp_file() {
    use cloth_sim::bag::BackgroundWriter;
    let dir = scratch("background-drop");
    let mut w = BagWriter::create(dir.join("a.mcap"), WriterOptions::default()).unwrap();
    let ids = two_topics(&mut w);
    let mut bg = BackgroundWriter::spawn(w).unwrap();
    bg.write(ids[0], 1, 1, vec![0, 1, 0, 0]).unwrap();
    drop(bg);
    assert!(entries(&dir).is_empty(), "left behind: {:?}", entries(&dir));
}
