//! A run as recorded: the values the blocks exchanged at each step, from the in-process
//! runner, a bag, or a measured car. Any block can be replayed on it open loop.
//!
//! A measured run may lack a topic (no damper force sensor, say) or a field (no Bouc-Wen
//! variable: a sensor cannot measure it); a missing field is NaN, a missing message
//! `None`. The message semantics are those of `msgs/`: accelerations are means over the
//! step that ends at t_k, the damper's force the mean over the step that starts at t_k,
//! currents, pressures and z values at t_k.

use crate::params::DamperKind;
use crate::runner::StepRecord;
use crate::signals::{CarState, DamperCommand, DamperOutput, RoadSample};

/// One exchange step as recorded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceStep {
    /// Step k.
    pub step: u64,
    /// t_k [s].
    pub time_s: f64,
    /// The road sample of step k.
    pub road: Option<RoadSample>,
    /// The car state at t_k (as the sensors gave it).
    pub state: Option<CarState>,
    /// The command for step k.
    pub command: Option<DamperCommand>,
    /// The damper's record for step k: the one it computed from the stroke of step k.
    pub damper: Option<DamperOutput>,
    /// The damper record the plant applied over step k, where that is not `damper`: in a
    /// real-time run the latest that had reached the plant (computed from an earlier
    /// stroke); None where it is `damper` (lockstep, in process).
    pub applied: Option<DamperOutput>,
}

/// A recorded run: consecutive steps of one period.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// The exchange period h [s].
    pub period_s: f64,
    /// The steps, consecutive from the first recorded one.
    pub steps: Vec<TraceStep>,
    /// Where it came from (a bag's path, `in-process`).
    pub source: String,
}

/// Which topics a trace holds, step by step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Coverage {
    /// Steps.
    pub steps: usize,
    /// Steps with a road sample.
    pub road: usize,
    /// Steps with a car state.
    pub state: usize,
    /// Steps with a command.
    pub command: usize,
    /// Steps with a damper record.
    pub damper: usize,
}

impl Trace {
    /// The trace of an in-process run's records.
    pub fn from_records(records: &[StepRecord], period_s: f64, source: &str) -> Trace {
        Trace {
            period_s,
            steps: records
                .iter()
                .map(|r| TraceStep {
                    step: r.state.step,
                    time_s: r.state.time_s,
                    road: Some(r.road),
                    state: Some(r.state),
                    command: Some(r.command),
                    damper: Some(r.damper),
                    applied: None,
                })
                .collect(),
            source: source.to_string(),
        }
    }

    /// Number of steps.
    pub fn len(&self) -> usize {
        self.steps.len()
    }

    /// Whether there is no step.
    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }

    /// Duration covered by the steps [s].
    pub fn duration_s(&self) -> f64 {
        self.steps.len() as f64 * self.period_s
    }

    /// How many steps carry each topic.
    pub fn coverage(&self) -> Coverage {
        let mut c = Coverage {
            steps: self.steps.len(),
            ..Coverage::default()
        };
        for s in &self.steps {
            c.road += usize::from(s.road.is_some());
            c.state += usize::from(s.state.is_some());
            c.command += usize::from(s.command.is_some());
            c.damper += usize::from(s.damper.is_some());
        }
        c
    }

    /// The damper's kind, from its records (or None without any).
    pub fn damper_kind(&self) -> Option<DamperKind> {
        self.steps.iter().find_map(|s| s.damper.map(|d| d.kind))
    }

    /// The road samples, when every step has one.
    pub fn road_samples(&self) -> Option<Vec<RoadSample>> {
        self.steps.iter().map(|s| s.road).collect()
    }
}
