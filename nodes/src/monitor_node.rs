//! `monitor`: computes the paper's indices from the graph's own messages (car state and
//! damper state of every step) and writes them to `<graph.result_dir>/indices.json` at the
//! end of the run. In lockstep it pairs the two by step and checks that none is lost or
//! out of order.

use anyhow::Result;
use dbw_msgs as msg;
use dbw_physics::indices::IndexAccumulator;
use dbw_physics::params::{Check, Validate};
use ros2_client::log::LogLevel;
use serde::{Deserialize, Serialize};

use crate::lockstep::{Shutdown, Stop, expect_step};
use crate::runtime::{Mode, NodeError, NodeRuntime, data_qos};
use crate::wire::{damper_from_wire, state_from_wire};

/// The monitor has no parameters of its own (an empty `monitor` section is allowed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonitorParams {}

impl Validate for MonitorParams {
    fn validate(&self, _: &mut Check) {}
}

fn live(_key: &str) -> bool {
    false
}

/// What the monitor writes.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MonitorResult {
    /// The indices.
    #[serde(flatten)]
    pub indices: dbw_physics::indices::Indices,
    /// Exchange steps seen.
    pub steps: u64,
    /// lockstep or realtime.
    pub mode: Mode,
}

/// Runs the node.
pub async fn run(args: Vec<String>) -> Result<()> {
    let (mut rt, cfg) = NodeRuntime::start::<MonitorParams>("monitor", args, live)?;
    let h = cfg.shared.control_period_s;
    let n = cfg.shared.steps();
    let states = rt.subscription::<msg::CarState>("car_state", &data_qos())?;
    let dampers = rt.subscription::<msg::DamperState>("damper_state", &data_qos())?;
    let mut shutdown = Shutdown::new()?;
    let t = cfg.graph.start_timeout_s;
    rt.wait_for_writers(&states, 1, t).await?;
    rt.wait_for_writers(&dampers, 1, t).await?;
    let mut acc = IndexAccumulator::new(cfg.shared.settle_time_s);
    let mut seen = 0u64;
    match cfg.graph.mode {
        Mode::Lockstep => {
            for k in 0..n {
                let timeout = cfg.graph.step_timeout_s;
                let state = match expect_step(&states, k, |m| m.step, timeout, &mut shutdown).await
                {
                    Ok(m) => m,
                    Err(Stop::Signal) => return interrupted(&rt, k),
                    Err(Stop::Error(e)) => return Err(e.into()),
                };
                let damper =
                    match expect_step(&dampers, k, |m| m.step, timeout, &mut shutdown).await {
                        Ok(m) => m,
                        Err(Stop::Signal) => return interrupted(&rt, k),
                        Err(Stop::Error(e)) => return Err(e.into()),
                    };
                acc.add(&state_from_wire(&state, h), &damper_from_wire(&damper, h)?);
                seen += 1;
            }
        }
        Mode::Realtime => {
            // Every car state counts, with the drive power of the latest damper state.
            let mut power = 0.0;
            let deadline = tokio::time::Instant::now()
                + std::time::Duration::from_secs_f64(
                    cfg.shared.duration_s + cfg.graph.step_timeout_s,
                );
            while seen < n {
                tokio::select! {
                    m = states.next() => {
                        let s = state_from_wire(&m?, h);
                        while let Some(d) = dampers.try_next()? {
                            power = damper_from_wire(&d, h)?.drive_power_w;
                        }
                        acc.add_values(s.time_s, s.sprung_acceleration_m_s2, s.tyre_deflection_m, s.suspension_deflection_m, power);
                        seen += 1;
                    }
                    _ = shutdown.recv() => return interrupted(&rt, seen),
                    _ = tokio::time::sleep_until(deadline) => break,
                }
            }
        }
    }
    let result = MonitorResult {
        indices: acc.indices(),
        steps: seen,
        mode: cfg.graph.mode,
    };
    let text = serde_json::to_string(&result)?;
    if !cfg.graph.result_dir.is_empty() {
        let path = std::path::Path::new(&cfg.graph.result_dir).join("indices.json");
        std::fs::write(&path, &text).map_err(|source| NodeError::Io { path, source })?;
    }
    rt.log(
        LogLevel::Info,
        &format!("indices over {seen} steps: {text}"),
    );
    Ok(())
}

fn interrupted(rt: &NodeRuntime, k: u64) -> Result<()> {
    rt.log(LogLevel::Info, &format!("interrupted at step {k}"));
    Ok(())
}
