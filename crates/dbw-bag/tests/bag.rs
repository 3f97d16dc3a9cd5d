//! Bags written and read back; a killed recording recovered.

use std::collections::BTreeMap;

use dbw_bag::metadata::QosProfile;
use dbw_bag::{Bag, BagOptions, BagWriter, Compression, Recovery, cdr, recover};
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
    let report = rebuilt(recover(&dir).expect("recovers"));
    assert_eq!(report.counts["/car_state"], 1000);
    assert_eq!(report.last_log_time_ns, Some(999_000_000));
    let bag = Bag::open(&dir).expect("opens after recovery");
    let states: Vec<CarState> = bag.decode("/car_state").expect("decodes");
    assert_eq!(states.len(), 1000);
    assert_eq!(states[999], state(999));
    assert!(report.damaged_file.exists());
    // Regression: recovering an intact bag rewrote it and labelled the original damaged.
    let file = dir.join("killed_0.mcap");
    let before = std::fs::read(&file).expect("reads");
    match recover(&dir).expect("an intact bag") {
        Recovery::Intact { file: f, messages } => {
            assert_eq!(f, file);
            assert_eq!(messages, report.counts.values().sum::<u64>());
        }
        other => panic!("an intact bag was rebuilt: {other:?}"),
    }
    assert_eq!(std::fs::read(&file).expect("reads"), before, "untouched");
    assert!(!dir.join("killed_0.mcap.damaged.1").exists());
    // Regression: a second recovery overwrote the first one's damaged file. Damaged again
    // (its footer cut off), the bag is rebuilt and the first damaged file kept.
    let first_damaged = std::fs::read(&report.damaged_file).expect("reads");
    std::fs::write(&file, &before[..before.len() - 40]).expect("cuts");
    let again = rebuilt(recover(&dir).expect("recovers a bag damaged again"));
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
    let report = rebuilt(recover(&dir).expect("recovers"));
    let n = report.counts["/car_state"];
    assert!(n > 0 && n < 1000 && n % 100 == 0, "recovered {n} states");
    let bag = Bag::open(&dir).expect("opens");
    let states: Vec<CarState> = bag.decode("/car_state").expect("decodes");
    for (k, s) in states.iter().enumerate() {
        assert_eq!(*s, state(k as u64));
    }
}

fn rebuilt(r: Recovery) -> dbw_bag::RecoverReport {
    match r {
        Recovery::Rebuilt(report) => report,
        Recovery::Intact { file, .. } => panic!("{} was taken as intact", file.display()),
    }
}

/// Regression: bag-recover guessed the MCAP file's name from the folder's name; a renamed
/// folder (or a file named otherwise) was not found.
#[test]
fn the_mcap_file_is_found_from_the_folders_content_not_its_name() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path().join("original");
    let w = write_bag(&dir, 300, 100, Compression::Zstd);
    std::mem::forget(w);
    let renamed = tmp.path().join("renamed");
    std::fs::rename(&dir, &renamed).expect("renames");
    assert_eq!(
        dbw_bag::storage_file(&renamed).expect("found"),
        renamed.join("original_0.mcap")
    );
    let report = rebuilt(recover(&renamed).expect("recovers a renamed bag"));
    assert_eq!(report.counts["/car_state"], 300);
    let bag = Bag::open(&renamed).expect("opens");
    assert_eq!(
        bag.decode::<CarState>("/car_state").expect("decodes").len(),
        300
    );
    // Two candidate files without metadata.yaml: refused, naming both.
    let two = tmp.path().join("two");
    std::fs::create_dir(&two).expect("mkdir");
    std::fs::write(two.join("a.mcap"), b"x").expect("writes");
    std::fs::write(two.join("b.mcap"), b"x").expect("writes");
    let err = recover(&two).expect_err("ambiguous").to_string();
    assert!(err.contains("a.mcap") && err.contains("b.mcap"), "{err}");
}

/// Regression: an empty bag "recovered 0 messages" and exited 0.
#[test]
fn a_bag_with_no_complete_message_is_an_error_and_left_as_it_was() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path().join("empty");
    let w = write_bag(&dir, 0, 100, Compression::Zstd);
    std::mem::forget(w);
    let file = dir.join("empty_0.mcap");
    let before = std::fs::read(&file).expect("reads");
    let err = recover(&dir).expect_err("nothing to recover").to_string();
    assert!(
        err.contains("nothing to recover") && err.contains("empty_0.mcap"),
        "{err}"
    );
    assert_eq!(std::fs::read(&file).expect("reads"), before);
    assert!(!dir.join("empty_0.mcap.damaged").exists());
    assert!(!dir.join("metadata.yaml").exists());
    let none = tmp.path().join("nothing");
    std::fs::create_dir(&none).expect("mkdir");
    std::fs::write(none.join("notes.txt"), b"x").expect("writes");
    let err = recover(&none).expect_err("no bag").to_string();
    assert!(
        err.contains("no .mcap file") && err.contains("notes.txt"),
        "{err}"
    );
}

/// Regression: bag-info on a missing folder said "the recording did not finish", and on a
/// file printed a doubled OS error.
#[test]
fn a_missing_folder_or_a_file_is_named_as_such_with_what_to_pass() {
    let tmp = tempfile::tempdir().expect("tmp");
    let missing = tmp.path().join("no-such-bag");
    let err = Bag::open(&missing).expect_err("missing").to_string();
    assert!(
        err.contains("no such folder") && !err.contains("did not finish"),
        "{err}"
    );
    let dir = tmp.path().join("run");
    write_bag(&dir, 10, 100, Compression::Zstd)
        .finish(BTreeMap::new())
        .expect("finishes");
    let file = dir.join("run_0.mcap");
    let err = Bag::open(&file).expect_err("a file").to_string();
    assert!(
        err.contains("a file, not a bag folder") && err.contains(&dir.display().to_string()),
        "{err}"
    );
    let err = recover(&missing).expect_err("missing").to_string();
    assert!(err.contains("no such folder"), "{err}");
}
