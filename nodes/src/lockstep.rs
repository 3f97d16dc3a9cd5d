//! Helpers of the step protocol: waiting for the message of one step on a topic, with a
//! timeout and SIGINT/SIGTERM, and the end of a node's run.

use std::time::Duration;

use dbw_msgs::Time;
use serde::de::DeserializeOwned;
use tokio::signal::unix::{Signal, SignalKind, signal};

use crate::runtime::{In, NodeError};

/// SIGINT and SIGTERM.
pub struct Shutdown {
    interrupt: Signal,
    terminate: Signal,
}

/// Why a wait ended without its message.
#[derive(Debug)]
pub enum Stop {
    /// SIGINT or SIGTERM: stop cleanly.
    Signal,
    /// An error.
    Error(NodeError),
}

impl From<NodeError> for Stop {
    fn from(e: NodeError) -> Self {
        Stop::Error(e)
    }
}

impl Shutdown {
    /// Installs the handlers.
    pub fn new() -> Result<Shutdown, NodeError> {
        let install = |kind| {
            signal(kind).map_err(|e| NodeError::Create {
                what: "a signal handler".into(),
                message: e.to_string(),
            })
        };
        Ok(Shutdown {
            interrupt: install(SignalKind::interrupt())?,
            terminate: install(SignalKind::terminate())?,
        })
    }

    /// Resolves at the first SIGINT or SIGTERM.
    pub async fn recv(&mut self) {
        tokio::select! {
            _ = self.interrupt.recv() => {}
            _ = self.terminate.recv() => {}
        }
    }
}

/// Waits for the message of step `k` on `input`: it must be the next one (no loss, no
/// reordering), within `timeout_s`.
pub async fn expect_step<M: DeserializeOwned + 'static>(
    input: &In<M>,
    k: u64,
    step_of: fn(&M) -> u64,
    timeout_s: f64,
    shutdown: &mut Shutdown,
) -> Result<M, Stop> {
    tokio::select! {
        m = input.next() => {
            let m = m?;
            let got = step_of(&m);
            if got != k {
                return Err(Stop::Error(NodeError::Protocol(format!(
                    "{}: expected step {k}, received step {got} (a message was lost or reordered)",
                    input.topic
                ))));
            }
            Ok(m)
        }
        _ = shutdown.recv() => Err(Stop::Signal),
        _ = tokio::time::sleep(Duration::from_secs_f64(timeout_s)) => Err(Stop::Error(NodeError::Protocol(format!(
            "no message for step {k} on {} within {timeout_s} s", input.topic
        )))),
    }
}

/// Waits for SIGTERM/SIGINT or `linger_s`, whichever comes first, so that readers still
/// catching up get the node's last messages.
pub async fn linger(shutdown: &mut Shutdown, linger_s: f64) {
    tokio::select! {
        _ = shutdown.recv() => {}
        _ = tokio::time::sleep(Duration::from_secs_f64(linger_s)) => {}
    }
}

/// Wall-clock time as a ROS time stamp.
pub fn wall_stamp() -> Time {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    Time {
        sec: i32::try_from(now.as_secs()).unwrap_or(i32::MAX),
        nanosec: now.subsec_nanos(),
    }
}

/// Seconds from stamp `a` to stamp `b`.
pub fn seconds_between(a: &Time, b: &Time) -> f64 {
    (b.as_nanos() - a.as_nanos()) as f64 * 1e-9
}
