//! Bags written and read back; a killed recording recovered.

use std::collections::BTreeMap;

use dbw_bag::metadata::QosProfile;
use dbw_bag::{Bag, BagOptions, BagWriter, Compression, cdr, recover};
use dbw_msgs::{CarState, Clock, Header, RosMessage, Time};

fn state(k: u64) -> CarState {
    CarState {
        header: Header {
            stamp: Time::from_seconds(k as f64 * 1e-3),
            frame_id: String::new(),
        },
        step: k,
        sprung_acceleration_m_s2: (k as f64 * 0.01).sin(),
        tyre_deflection_m: 1e-3 * (k as f64 * 0.02).cos(),
        ..Default::default()
    }
}

fn write_bag(
    dir: &std::path::Path,
    steps: u64,
    flush_every: u64,
    compression: Compression,
) -> BagWriter {
    let options = BagOptions {
        compression,
        chunk_size_bytes: 1 << 30,
        ..Default::default()
    };
    let mut w = BagWriter::create(dir, &options).expect("creates");
    let qos = [QosProfile::reliable(10_000)];
    let s = w
        .add_topic(
            "/car_state",
            &CarState::type_name(),
            &CarState::schema_text(),
            &qos,
        )
        .expect("topic");
    let c = w
        .add_topic("/clock", &Clock::type_name(), &Clock::schema_text(), &qos)
        .expect("topic");
    for k in 0..steps {
        let t = k * 1_000_000;
        w.write(s, t, t, &cdr::encode(&state(k)).expect("encodes"))
            .expect("writes");
        let clock = Clock {
            clock: Time::from_seconds(k as f64 * 1e-3),
        };
        w.write(c, t, t, &cdr::encode(&clock).expect("encodes"))
            .expect("writes");
        if (k + 1) % flush_every == 0 {
            w.flush().expect("flushes");
        }
    }
    w
}

#[test]
fn a_bag_reads_back_what_was_written() {
    for compression in [Compression::None, Compression::Zstd] {
        let tmp = tempfile::tempdir().expect("tmp");
        let dir = tmp.path().join("run");
        let w = write_bag(&dir, 500, 100, compression);
        let mut custom = BTreeMap::new();
        custom.insert("control_period_s".to_string(), "0.001".to_string());
        let summary = w.finish(custom).expect("finishes");
        assert_eq!(summary.counts["/car_state"], 500);
        let bag = Bag::open(&dir).expect("opens");
        let info = &bag.metadata.rosbag2_bagfile_information;
        assert_eq!(info.version, 9);
        assert_eq!(info.storage_identifier, "mcap");
        assert_eq!(info.message_count, 1000);
        assert_eq!(info.relative_file_paths, vec!["run_0.mcap".to_string()]);
        assert_eq!(info.duration.nanoseconds, 499_000_000);
        assert_eq!(bag.custom("control_period_s"), Some("0.001"));
        let states: Vec<CarState> = bag.decode("/car_state").expect("decodes");
        assert_eq!(states.len(), 500);
        for (k, s) in states.iter().enumerate() {
            assert_eq!(*s, state(k as u64));
        }
        let topics: Vec<&str> = info
            .topics_with_message_count
            .iter()
            .map(|t| t.topic_metadata.type_name.as_str())
            .collect();
        assert_eq!(
            topics,
            vec!["suspension_msgs/msg/CarState", "rosgraph_msgs/msg/Clock"]
        );
    }
}

#[test]
fn the_same_messages_give_the_same_bytes() {
    let tmp = tempfile::tempdir().expect("tmp");
    let mut files = Vec::new();
    for name in ["one", "two"] {
        // Same bag name so that the file name inside the metadata agrees too.
        let dir = tmp.path().join(name).join("run");
        write_bag(&dir, 300, 50, Compression::Zstd)
            .finish(BTreeMap::new())
            .expect("finishes");
        files.push(std::fs::read(dir.join("run_0.mcap")).expect("reads"));
    }
    assert!(
        files[0] == files[1],
        "two writes of the same messages differ"
    );
}

#[test]
fn refuses_a_directory_that_is_not_empty_and_an_unwritable_one() {
    let tmp = tempfile::tempdir().expect("tmp");
    std::fs::write(tmp.path().join("x"), "x").expect("writes");
    let err = BagWriter::create(tmp.path(), &BagOptions::default())
        .err()
        .expect("refused");
    assert!(err.to_string().contains("not empty"), "{err}");
    let err = BagWriter::create(
        std::path::Path::new("/proc/no-such/bag"),
        &BagOptions::default(),
    )
    .err()
    .expect("refused");
    assert!(err.to_string().contains("/proc/no-such/bag"), "{err}");
}

#[test]
fn a_killed_recording_is_recovered_up_to_its_last_flushed_chunk() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path().join("killed");
    let w = write_bag(&dir, 1000, 100, Compression::Zstd);
    // Simulate SIGKILL: the process dies with the writer open; the file has 10 flushed
    // chunks and no summary, footer or metadata.yaml.
    std::mem::forget(w);
    assert!(!dir.join("metadata.yaml").exists());
    assert!(
        Bag::open(&dir)
            .expect_err("not a finished bag")
            .to_string()
            .contains("bag-recover")
    );
    let report = recover(&dir).expect("recovers");
    assert_eq!(report.counts["/car_state"], 1000);
    assert_eq!(report.last_log_time_ns, Some(999_000_000));
    let bag = Bag::open(&dir).expect("opens after recovery");
    let states: Vec<CarState> = bag.decode("/car_state").expect("decodes");
    assert_eq!(states.len(), 1000);
    assert_eq!(states[999], state(999));
    assert!(report.damaged_file.exists());
    // Regression: a second recovery overwrote the first one's damaged file.
    let first_damaged = std::fs::read(&report.damaged_file).expect("reads");
    let again = recover(&dir).expect("recovers a recovered bag");
    assert_ne!(again.damaged_file, report.damaged_file);
    assert_eq!(
        std::fs::read(&report.damaged_file).expect("still there"),
        first_damaged,
        "the first damaged file must be kept as it was"
    );
    assert_eq!(again.counts["/car_state"], 1000);

    // A file cut in the middle of a chunk keeps the complete chunks before it.
    let dir = tmp.path().join("cut");
    let w = write_bag(&dir, 1000, 100, Compression::Zstd);
    std::mem::forget(w);
    let file = dir.join("cut_0.mcap");
    let bytes = std::fs::read(&file).expect("reads");
    std::fs::write(&file, &bytes[..bytes.len() * 2 / 3]).expect("writes");
    let report = recover(&dir).expect("recovers");
    let n = report.counts["/car_state"];
    assert!(n > 0 && n < 1000 && n % 100 == 0, "recovered {n} states");
    let bag = Bag::open(&dir).expect("opens");
    let states: Vec<CarState> = bag.decode("/car_state").expect("decodes");
    for (k, s) in states.iter().enumerate() {
        assert_eq!(*s, state(k as u64));
    }
}
