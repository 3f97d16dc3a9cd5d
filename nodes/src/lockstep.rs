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

/// How long a wait lasts before the node says what it waits for [s]: long against a step
/// (about 0.3 ms), short against the step timeout (10 s by default).
pub const STALL_REPORT_S: f64 = 1.0;

/// Where a node says what it waits for, once a wait has lasted [`STALL_REPORT_S`]:
/// `<graph.result_dir>/<node>.waiting`, one line, removed when the wait ends. When the
/// graph stops, the launcher follows these from the node that failed to the one that
/// stalled (a stopped process, a missing replacement, a crashed node). Writing it is
/// best effort: a report that cannot be written never stops the node.
#[derive(Debug, Clone)]
pub struct StallReport {
    path: Option<std::path::PathBuf>,
}

impl StallReport {
    /// The report of node `node` in `result_dir` (none when `result_dir` is empty).
    pub fn new(result_dir: &str, node: &str) -> StallReport {
        StallReport {
            path: (!result_dir.is_empty())
                .then(|| std::path::Path::new(result_dir).join(format!("{node}.waiting"))),
        }
    }

    /// Says what the node waits for (`what`, e.g. "step 12 on /car_state").
    pub fn waiting(&self, what: &str) {
        if let Some(p) = &self.path {
            let _ = std::fs::write(p, format!("waiting for {what}\n"));
        }
    }

    /// The wait is over.
    pub fn resumed(&self) {
        if let Some(p) = &self.path {
            let _ = std::fs::remove_file(p);
        }
    }

    /// A guard that withdraws the report when the wait ends in any way (the message, a
    /// timeout, a signal or an error: the node's fatal log line then says what it waited
    /// for), so that no report outlives its wait.
    pub fn guard(&self) -> StallGuard<'_> {
        StallGuard {
            stall: self,
            reported: false,
        }
    }
}

/// See [`StallReport::guard`].
pub struct StallGuard<'a> {
    stall: &'a StallReport,
    reported: bool,
}

impl StallGuard<'_> {
    /// Says what the node waits for (once).
    pub fn waiting(&mut self, what: &str) {
        if !self.reported {
            self.reported = true;
            self.stall.waiting(what);
        }
    }

    /// Whether the wait was reported.
    pub fn reported(&self) -> bool {
        self.reported
    }

    /// The wait is over (the report, if any, is withdrawn).
    pub fn resumed(&mut self) {
        if self.reported {
            self.reported = false;
            self.stall.resumed();
        }
    }
}

impl Drop for StallGuard<'_> {
    fn drop(&mut self) {
        self.resumed();
    }
}

/// Waits for the message of step `k` on `input`: it must be the next one (no loss, no
/// reordering), within `timeout_s`. A wait longer than [`STALL_REPORT_S`] is reported to
/// `stall` (and the report withdrawn when the message comes).
pub async fn expect_step<M: DeserializeOwned + 'static>(
    input: &In<M>,
    k: u64,
    step_of: fn(&M) -> u64,
    timeout_s: f64,
    shutdown: &mut Shutdown,
    stall: &StallReport,
) -> Result<M, Stop> {
    let message = input.next();
    tokio::pin!(message);
    let deadline = tokio::time::sleep(Duration::from_secs_f64(timeout_s));
    tokio::pin!(deadline);
    let report_at = tokio::time::sleep(Duration::from_secs_f64(STALL_REPORT_S.min(timeout_s)));
    tokio::pin!(report_at);
    let mut report = stall.guard();
    let received = loop {
        tokio::select! {
            m = &mut message => break m?,
            _ = shutdown.recv() => return Err(Stop::Signal),
            _ = &mut deadline => return Err(Stop::Error(NodeError::Protocol(format!(
                "no message for step {k} on {} within {timeout_s} s", input.topic
            )))),
            _ = &mut report_at, if !report.reported() => {
                report.waiting(&format!("step {k} on {}", input.topic));
            }
        }
    };
    drop(report);
    let got = step_of(&received);
    if got != k {
        return Err(Stop::Error(NodeError::Protocol(format!(
            "{}: expected step {k}, received step {got} (a message was lost or reordered)",
            input.topic
        ))));
    }
    Ok(received)
}

/// [`expect_step`] in a node's lockstep loop of `steps` steps: a signal while waiting is
/// the run stopped at step `k` ([`NodeError::StoppedMidRun`]), any other stop the error
/// that ended the wait.
pub async fn expect_run_step<M: DeserializeOwned + 'static>(
    input: &In<M>,
    k: u64,
    steps: u64,
    timeout_s: f64,
    shutdown: &mut Shutdown,
    stall: &StallReport,
    step_of: fn(&M) -> u64,
) -> Result<M, NodeError> {
    match expect_step(input, k, step_of, timeout_s, shutdown, stall).await {
        Ok(m) => Ok(m),
        Err(Stop::Signal) => Err(NodeError::StoppedMidRun { step: k, steps }),
        Err(Stop::Error(e)) => Err(e),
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
