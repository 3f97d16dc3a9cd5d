//! Where a lockstep step's time goes: each node stamps the moments it receives and
//! publishes a step's messages on the machine's monotonic clock (shared by all processes
//! on a host), for a window of steps in the middle of the run, and writes them at the end
//! to `RESULT_DIR/NODE.trace.csv`. `scripts/bench-graph.sh` joins the four files into the
//! per-hop breakdown of a step.
//!
//! Off unless `graph.trace_steps` is above zero; then it holds a fixed buffer (four events
//! per step and node at most) and costs a clock read per event.

use std::io::Write;
use std::path::{Path, PathBuf};

/// What happened at a stamped moment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event {
    /// The node is about to publish its message of the step.
    PublishBegin,
    /// The publish call returned.
    PublishEnd,
    /// The plant published `/clock` for the step.
    ClockPublished,
    /// The node's wait for the step's car state returned.
    StateReceived,
    /// The node's wait for the step's damper stroke returned.
    StrokeReceived,
    /// The node's wait for the step's command returned.
    CommandReceived,
    /// The node's wait for the step's damper state returned.
    DamperReceived,
    /// The node's wait for the step's road sample returned.
    RoadReceived,
    /// The road generator saw `/clock` at the step.
    ClockReceived,
}

impl Event {
    fn name(self) -> &'static str {
        match self {
            Event::PublishBegin => "publish_begin",
            Event::PublishEnd => "publish_end",
            Event::ClockPublished => "clock_published",
            Event::StateReceived => "state_received",
            Event::StrokeReceived => "stroke_received",
            Event::CommandReceived => "command_received",
            Event::DamperReceived => "damper_received",
            Event::RoadReceived => "road_received",
            Event::ClockReceived => "clock_received",
        }
    }
}

/// The monotonic clock [ns] (CLOCK_MONOTONIC: one clock for every process of the host).
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec it is given; CLOCK_MONOTONIC always exists.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// The stamps of one node over a window of steps.
#[derive(Debug)]
pub struct StepTrace {
    first: u64,
    end: u64,
    events: Vec<(u64, Event, u64)>,
    path: Option<PathBuf>,
}

impl StepTrace {
    /// A trace of `window` steps centred in a run of `steps`, written to
    /// `result_dir/node.trace.csv`; inactive when `window` is 0 or `result_dir` empty.
    pub fn new(node: &str, steps: u64, window: u32, result_dir: &str) -> Self {
        let window = u64::from(window).min(steps);
        let first = (steps - window) / 2;
        let active = window > 0 && !result_dir.is_empty();
        StepTrace {
            first,
            end: if active { first + window } else { first },
            events: Vec::with_capacity(if active { 4 * window as usize } else { 0 }),
            path: active.then(|| Path::new(result_dir).join(format!("{node}.trace.csv"))),
        }
    }

    /// Stamps `event` of step `k` now, if `k` is in the window.
    #[inline]
    pub fn mark(&mut self, k: u64, event: Event) {
        if k >= self.first && k < self.end {
            self.events.push((k, event, monotonic_ns()));
        }
    }

    /// Writes the stamps (`step,event,ns` lines); nothing when inactive.
    pub fn write(&self) -> std::io::Result<()> {
        let Some(path) = &self.path else {
            return Ok(());
        };
        let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
        writeln!(out, "step,event,ns")?;
        for (k, e, ns) in &self.events {
            writeln!(out, "{k},{},{ns}", e.name())?;
        }
        out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_window_in_the_middle_is_kept_and_written() {
        let dir = std::env::temp_dir().join(format!("step-trace-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut t = StepTrace::new("plant", 100, 10, dir.to_str().unwrap());
        for k in 0..100 {
            t.mark(k, Event::PublishBegin);
        }
        t.write().unwrap();
        let text = std::fs::read_to_string(dir.join("plant.trace.csv")).unwrap();
        let steps: Vec<u64> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap().parse().unwrap())
            .collect();
        assert_eq!(steps, (45..55).collect::<Vec<_>>());
        assert!(text.lines().nth(1).unwrap().contains(",publish_begin,"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_inactive_trace_keeps_and_writes_nothing() {
        let mut t = StepTrace::new("plant", 100, 0, "/nonexistent-dir");
        t.mark(50, Event::PublishEnd);
        assert!(t.events.is_empty());
        assert!(t.write().is_ok());
    }
}
