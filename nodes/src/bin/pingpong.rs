//! `pingpong`: a bare ros2-client round trip between two processes on the same machine,
//! the reference the lockstep graph's speed is measured against.
//!
//! `pingpong pong` echoes `/dbw_ping` onto `/dbw_pong`; `pingpong ping --count N` sends N
//! messages one at a time, each after the previous echo, and prints the round-trip times
//! as JSON. std_msgs/Float64, reliable, the graph's QoS.

use std::time::Instant;

use anyhow::{Context, Result, bail};
use dbw_nodes::runtime::{NodeRuntime, data_qos};
use serde::{Deserialize, Serialize};

/// std_msgs/Float64.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Float64 {
    data: f64,
}

impl dbw_msgs::RosMessage for Float64 {
    const PACKAGE: &'static str = "std_msgs";
    const NAME: &'static str = "Float64";
    const DEFINITION: &'static str = "float64 data\n";
    const FIELDS: &'static [&'static str] = &["data"];
}

/// No parameters of its own.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct NoParams {}

impl dbw_physics::params::Validate for NoParams {
    fn validate(&self, _: &mut dbw_physics::params::Check) {}
}

async fn run(args: Vec<String>) -> Result<()> {
    let role = args.first().cloned().unwrap_or_default();
    let mut count = 2000u64;
    let mut readers = 1usize;
    let mut stage = 1u32;
    let mut rest = args.iter().skip(1);
    let mut ros_args = Vec::new();
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--count" => count = rest.next().context("--count needs a value")?.parse()?,
            "--stage" => stage = rest.next().context("--stage needs a value")?.parse()?,
            "--readers" => readers = rest.next().context("--readers needs a value")?.parse()?,
            other => ros_args.push(other.to_string()),
        }
    }
    let name = format!("pingpong_{role}");
    let (mut rt, _cfg) = NodeRuntime::start::<NoParams>(&name, ros_args, |_| false)?;
    let qos = data_qos();
    match role.as_str() {
        "pong" => {
            let input = rt.subscription::<Float64>("/dbw_ping", &qos)?;
            let output = rt.publisher::<Float64>("/dbw_pong", &qos)?;
            rt.wait_for_readers(&output, 1, 30.0).await?;
            rt.wait_for_writers(&input, 1, 30.0).await?;
            loop {
                let m = input.next().await?;
                let done = m.data < 0.0;
                output.publish(m)?;
                if done {
                    // Let the last echo reach the pinger before exiting.
                    tokio::time::sleep(std::time::Duration::from_millis(500)).await;
                    return Ok(());
                }
            }
        }
        "relay" => {
            // /dbw_ping -> /dbw_mid -> ... : with `--hops 3`, ping publishes /dbw_ping, relay 1
            // forwards it to /dbw_mid, relay 2 (`--stage 2`) forwards /dbw_mid to /dbw_pong.
            let (from, to) = if stage == 1 {
                ("/dbw_ping", "/dbw_mid")
            } else {
                ("/dbw_mid", "/dbw_pong")
            };
            let input = rt.subscription::<Float64>(from, &qos)?;
            let output = rt.publisher::<Float64>(to, &qos)?;
            rt.wait_for_readers(&output, 1, 30.0).await?;
            rt.wait_for_writers(&input, 1, 30.0).await?;
            loop {
                let m = input.next().await?;
                let done = m.data < 0.0;
                output.publish(m)?;
                if done {
                    tokio::time::sleep(std::time::Duration::from_millis(500)).await;
                    return Ok(());
                }
            }
        }
        "listen" => {
            // A passive reader of /dbw_ping, to measure what fan-out costs.
            let input = rt.subscription::<Float64>("/dbw_ping", &qos)?;
            rt.wait_for_writers(&input, 1, 30.0).await?;
            loop {
                if input.next().await?.data < 0.0 {
                    return Ok(());
                }
            }
        }
        "ping" => {
            let output = rt.publisher::<Float64>("/dbw_ping", &qos)?;
            let input = rt.subscription::<Float64>("/dbw_pong", &qos)?;
            rt.wait_for_readers(&output, readers, 30.0).await?;
            rt.wait_for_writers(&input, 1, 30.0).await?;
            let mut rtt = Vec::with_capacity(count as usize);
            // A warm-up round trip, not counted.
            for i in 0..=count {
                let t0 = Instant::now();
                output.publish(Float64 { data: i as f64 })?;
                let echo = input.next().await?;
                if echo.data != i as f64 {
                    bail!("echo {} for ping {i}", echo.data);
                }
                if i > 0 {
                    rtt.push(t0.elapsed().as_secs_f64());
                }
            }
            output.publish(Float64 { data: -1.0 })?;
            let _ = input.next().await?;
            let total: f64 = rtt.iter().sum();
            rtt.sort_by(f64::total_cmp);
            let median = rtt[rtt.len() / 2];
            println!(
                "{}",
                serde_json::json!({
                    "round_trips": rtt.len(),
                    "mean_s": total / rtt.len() as f64,
                    "median_s": median,
                    "p99_s": rtt[(rtt.len() * 99) / 100],
                })
            );
            Ok(())
        }
        _ => bail!("usage: pingpong ping|pong|listen [--count N] [--readers N] [--ros-args ...]"),
    }
}

fn main() -> std::process::ExitCode {
    dbw_nodes::runtime::main_with("pingpong", run)
}
