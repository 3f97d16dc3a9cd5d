//! `bench_recorder`: the recorder's write path against the mcap crate writing the same
//! messages directly, in one run.
//!
//! Both write N `suspension_msgs/CarState` messages to an MCAP file with the same options
//! (profile ros2, zstd on one thread, 1 MiB chunks). "direct" hands the mcap crate the
//! serialised bytes; "recorder path" does what the recorder does per message after DDS
//! hands it over: decode from CDR (ros2-client's deserialisation), encode back to CDR, and
//! write through dbw-bag (with a flush every 1000 messages, one second of sim). Prints
//! messages and MB per second for both and their ratio. The DDS side of recording is
//! measured on a real graph run by scripts/bench-graph.sh.

use std::collections::BTreeMap;
use std::time::Instant;

use dbw_bag::metadata::QosProfile;
use dbw_bag::{BagOptions, BagWriter, cdr};
use dbw_msgs::{CarState, Header, RosMessage, Time};

fn messages(n: u64) -> Vec<Vec<u8>> {
    (0..n)
        .map(|k| {
            let m = CarState {
                header: Header {
                    stamp: Time::from_seconds(k as f64 * 1e-3),
                    frame_id: String::new(),
                },
                step: k,
                sprung_displacement_m: (k as f64 * 1e-3).sin() * 0.01,
                sprung_velocity_m_s: (k as f64 * 1.3e-3).cos() * 0.1,
                unsprung_displacement_m: (k as f64 * 7e-3).sin() * 0.005,
                unsprung_velocity_m_s: (k as f64 * 9e-3).cos() * 0.2,
                sprung_acceleration_m_s2: (k as f64 * 2e-3).sin(),
                unsprung_acceleration_m_s2: (k as f64 * 11e-3).sin() * 10.0,
                suspension_deflection_m: (k as f64 * 3e-3).cos() * 0.02,
                suspension_velocity_m_s: (k as f64 * 5e-3).sin() * 0.3,
                tyre_deflection_m: (k as f64 * 13e-3).sin() * 0.003,
            };
            cdr::encode(&m).expect("a CarState encodes")
        })
        .collect()
}

fn main() -> std::process::ExitCode {
    let n: u64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(300_000);
    let data = messages(n);
    let bytes: usize = data.iter().map(Vec::len).sum();
    let dir = std::env::temp_dir().join(format!("dbw-bench-recorder-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("bench_recorder: {}: {e}", dir.display());
        return std::process::ExitCode::FAILURE;
    }
    let result = (|| -> Result<(f64, f64), Box<dyn std::error::Error>> {
        // Direct: the mcap crate with pre-serialised bytes.
        let t0 = Instant::now();
        let file = std::io::BufWriter::with_capacity(
            1 << 16,
            std::fs::File::create(dir.join("direct.mcap"))?,
        );
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(1)
            .chunk_size(Some(1 << 20))
            .create(file)?;
        let schema = w.add_schema(
            &CarState::type_name(),
            "ros2msg",
            CarState::schema_text().as_bytes(),
        )?;
        let channel = w.add_channel(schema, "/car_state", "cdr", &BTreeMap::new())?;
        for (k, d) in data.iter().enumerate() {
            let t = k as u64 * 1_000_000;
            let header = mcap::records::MessageHeader {
                channel_id: channel,
                sequence: k as u32,
                log_time: t,
                publish_time: t,
            };
            w.write_to_known_channel(&header, d)?;
        }
        w.finish()?;
        let direct = t0.elapsed().as_secs_f64();

        // The recorder's path.
        let t0 = Instant::now();
        let mut bag = BagWriter::create(&dir.join("recorder"), &BagOptions::default())?;
        let topic = bag.add_topic(
            "/car_state",
            &CarState::type_name(),
            &CarState::schema_text(),
            &[QosProfile::reliable(10_000)],
        )?;
        for (k, d) in data.iter().enumerate() {
            let m: CarState = cdr::decode(d)?;
            let again = cdr::encode(&m)?;
            let t = k as u64 * 1_000_000;
            bag.write(topic, t, t, &again)?;
            if (k + 1) % 1000 == 0 {
                bag.flush()?;
            }
        }
        bag.finish(BTreeMap::new())?;
        Ok((direct, t0.elapsed().as_secs_f64()))
    })();
    let _ = std::fs::remove_dir_all(&dir);
    match result {
        Ok((direct, recorder)) => {
            let mb = bytes as f64 / 1e6;
            println!(
                "{{\"messages\":{n},\"payload_mb\":{mb:.3},\"direct_s\":{direct:.4},\"direct_msgs_per_s\":{:.0},\"direct_mb_per_s\":{:.1},\"recorder_path_s\":{recorder:.4},\"recorder_msgs_per_s\":{:.0},\"recorder_mb_per_s\":{:.1},\"ratio_recorder_to_direct\":{:.3}}}",
                n as f64 / direct,
                mb / direct,
                n as f64 / recorder,
                mb / recorder,
                direct / recorder
            );
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("bench_recorder: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
