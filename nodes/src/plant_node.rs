//! `quarter_car`: the plant of eq 11 with its sensors, as a block ([`PlantBlock`]) in the
//! harness. It owns the step: in lockstep, for step k it waits for road sample k and the
//! damper state of step k − 1 (whose force it holds over the step that ended), advances to
//! t_k, and publishes car state k (what the sensors give), damper stroke k (the true
//! relative motion the damper strokes on) and `/clock` t_k. In real time it advances one
//! period per wall-clock tick on the newest road sample and damper force, and measures the
//! loop latency (its car state's stamp, carried back by the controller and the damper,
//! against the time the damper state arrives).
//!
//! It also accumulates the paper's indices from the car states it publishes and the
//! damper states it receives, and writes them to `<graph.result_dir>/indices.json` at the
//! end of the run: the same samples, in the same order, as the in-process runner.

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use dbw_msgs as msg;
use dbw_msgs::convert::{
    DamperForceBound, applied_damper_from_wire, road_from_wire, state_to_wire, stroke_to_wire,
};
use dbw_physics::indices::{IndexAccumulator, Indices};
use dbw_physics::params::{DamperParams, VehicleParams};
use dbw_physics::schedule::{Lag, PlantBlock, PlantInput, PlantOutput};
use dbw_physics::signals::{CarState, DamperOutput, RoadSample};
use ros2_client::log::LogLevel;

use crate::harness::{self, NodeHooks, Port, Received, Tick, Waiter};
use crate::lockstep::{Shutdown, linger, seconds_between, wall_stamp};
use crate::runtime::{
    GraphParams, Mode, NodeError, NodeRuntime, Out, clock_writer_qos, data_qos, is_run_constant,
    loop_qos,
};
use crate::step_trace::{Event, StepTrace};

fn live(key: &str) -> bool {
    // An effect sets up state at the start of the run (a delay line's memory, the static
    // equilibrium of a payload): switching one mid-run has no defined meaning.
    !is_run_constant(key) && !key.starts_with("effects.")
}

/// How often the plant logs its progress [s of wall time]: often enough to see a long run
/// move, rarely enough to stay out of its cost (the launcher shows these lines).
pub const PROGRESS_INTERVAL_S: f64 = 5.0;

/// Logs "progress: ..." lines every [`PROGRESS_INTERVAL_S`] of wall time.
struct ProgressLog {
    started: std::time::Instant,
    next_s: f64,
}

impl ProgressLog {
    fn new(started: std::time::Instant) -> Self {
        ProgressLog {
            started,
            next_s: PROGRESS_INTERVAL_S,
        }
    }

    /// After step `k` of `n` (period `h` s).
    fn step(&mut self, rt: &NodeRuntime, k: u64, n: u64, h: f64) {
        let wall = self.started.elapsed().as_secs_f64();
        if wall < self.next_s {
            return;
        }
        self.next_s = wall + PROGRESS_INTERVAL_S;
        let done = k + 1;
        let rate = done as f64 / wall;
        let eta = (n - done) as f64 / rate.max(1e-9);
        rt.log(
            LogLevel::Info,
            &format!(
                "progress: sim {:.1} s of {:.1} s ({:.0} %), {:.0} steps/s, about {:.0} s to go",
                done as f64 * h,
                n as f64 * h,
                100.0 * done as f64 / n as f64,
                rate,
                eta
            ),
        );
    }
}

/// What the plant writes to `indices.json` at the end of a run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunResult {
    /// The indices.
    #[serde(flatten)]
    pub indices: Indices,
    /// Exchange steps run.
    pub steps: u64,
    /// lockstep or realtime.
    pub mode: Mode,
}

type Ports = (
    Port<msg::RoadProfile, RoadSample>,
    Port<msg::DamperState, Option<DamperOutput>>,
);
type Values = (Received<RoadSample>, Received<Option<DamperOutput>>);

fn some_damper(
    m: &msg::DamperState,
    h_s: f64,
) -> Result<Option<DamperOutput>, dbw_msgs::convert::WireError> {
    applied_damper_from_wire(m, h_s).map(Some)
}

struct Hooks<'a> {
    rt: &'a NodeRuntime,
    graph: &'a GraphParams,
    h_s: f64,
    steps: u64,
    state_out: Out<msg::CarState>,
    stroke_out: Out<msg::DamperStroke>,
    clock: Out<msg::Clock>,
    clock_published: u64,
    force_bound: DamperForceBound,
    acc: IndexAccumulator,
    /// Lockstep: the car state of the step before, whose damper state comes with this
    /// step's inputs (the indices pair each state with the force over its step).
    previous_state: Option<CarState>,
    /// The stroke velocity of the last stroke published: the damper's forces answer it.
    stroke_velocity_m_s: f64,
    progress: ProgressLog,
    latencies: crate::latency::LatencyHistogram,
}

impl Hooks<'_> {
    fn check_force(&self, d: &DamperOutput) -> Result<()> {
        self.force_bound
            .check(d, self.stroke_velocity_m_s)
            .context("refused a message on damper_state")?;
        Ok(())
    }
}

impl NodeHooks<PlantBlock, Ports> for Hooks<'_> {
    fn input(&mut self, tick: Tick, ports: &Ports, (road, damper): &Values) -> Result<PlantInput> {
        if let Some(d) = &damper.value {
            self.check_force(d)?;
        }
        Ok(match tick.mode {
            Mode::Lockstep => {
                if let (Some(state), Some(d)) = (&self.previous_state, &damper.value) {
                    self.acc.add(state, d);
                }
                PlantInput {
                    road: road.value,
                    force: damper.value,
                }
            }
            Mode::Realtime => {
                let now = wall_stamp();
                // From the car state the command came from: the whole loop.
                for m in ports.1.arrivals() {
                    self.latencies.add(seconds_between(&m.command_stamp, &now));
                }
                // The plant's clock is its own step count; the road's sample is the newest.
                PlantInput {
                    road: RoadSample {
                        step: tick.k,
                        time_s: tick.k as f64 * self.h_s,
                        ..road.value
                    },
                    force: damper.value,
                }
            }
        })
    }

    fn emit(
        &mut self,
        tick: Tick,
        (_, damper): &Values,
        _: &PlantInput,
        out: &PlantOutput,
    ) -> Result<()> {
        let k = tick.k;
        // A diverging state stops the plant at once, as it stops simulate.
        dbw_physics::runner::check_step_finite(&out.state, None)?;
        let stamp = match tick.mode {
            Mode::Lockstep => msg::Time::from_seconds(k as f64 * self.h_s),
            Mode::Realtime => wall_stamp(),
        };
        self.stroke_out
            .publish(stroke_to_wire(&out.stroke, stamp))?;
        self.state_out.publish(state_to_wire(&out.state, stamp))?;
        self.stroke_velocity_m_s = out.stroke.velocity_m_s;
        match tick.mode {
            Mode::Lockstep => self.previous_state = Some(out.state),
            Mode::Realtime => {
                let s = &out.state;
                self.acc.add_values(
                    s.time_s,
                    s.sprung_acceleration_m_s2,
                    s.tyre_deflection_m,
                    s.suspension_deflection_m,
                    damper.value.map_or(0.0, |d| d.drive_power_w),
                );
            }
        }
        self.progress.step(self.rt, k, self.steps, self.h_s);
        Ok(())
    }

    fn after_step(&mut self, _: &PlantBlock, tick: Tick, trace: &mut StepTrace) -> Result<()> {
        // `/clock` after the step's data, so that it is off the step's critical path.
        let k = tick.k;
        if tick.mode == Mode::Lockstep && k % u64::from(self.graph.clock_period_steps) == 0 {
            let stamp = msg::Time::from_seconds(k as f64 * self.h_s);
            self.clock.publish(msg::Clock { clock: stamp })?;
            trace.mark(k, Event::ClockPublished);
            self.clock_published += 1;
        }
        Ok(())
    }

    fn retune(&mut self, plant: &mut PlantBlock, k: u64) -> Result<()> {
        if let Some(new) = self.rt.take_changed::<VehicleParams>() {
            plant.retune(&new.own);
            self.rt
                .log(LogLevel::Info, &format!("parameters changed at step {k}"));
        }
        Ok(())
    }
}

/// Runs the node.
pub async fn run(args: Vec<String>) -> Result<()> {
    let (mut rt, cfg) = NodeRuntime::start::<VehicleParams>("quarter_car", args, live)?;
    let h = cfg.shared.control_period_s;
    let n = cfg.shared.steps();
    // The damper's capacity bounds the forces the plant accepts; its parameters come from
    // the same files and the launcher's `-p damper:key:=value` overrides.
    let force_bound = DamperForceBound {
        damper: rt.params_of::<DamperParams>("damper")?,
        multiple: cfg.graph.damper_force_bound_multiple,
    };
    let clock = rt.publisher::<msg::Clock>("/clock", &clock_writer_qos())?;
    let state_out = rt.publisher::<msg::CarState>("car_state", &data_qos())?;
    let stroke_out = rt.publisher::<msg::DamperStroke>("damper_stroke", &data_qos())?;
    let roads = rt.subscription::<msg::RoadProfile>("road_profile", &loop_qos(cfg.graph.mode))?;
    let dampers = rt.subscription::<msg::DamperState>("damper_state", &loop_qos(cfg.graph.mode))?;
    let mut shutdown = Shutdown::new()?;
    rt.report_stalls_in(&cfg.graph.result_dir);
    let t = cfg.graph.start_timeout_s;
    rt.log(
        LogLevel::Info,
        &format!(
            "{n} steps of {h} s, {:?} mode; waiting for {} readers of {} and {} of {}, and writers of {} and {}",
            cfg.graph.mode,
            cfg.graph.readers(cfg.graph.state_readers as usize),
            state_out.topic,
            cfg.graph.readers(1),
            stroke_out.topic,
            roads.topic,
            dampers.topic
        ),
    );
    rt.wait_for_readers(
        &state_out,
        cfg.graph.readers(cfg.graph.state_readers as usize),
        t,
    )
    .await?;
    rt.wait_for_readers(&stroke_out, cfg.graph.readers(1), t)
        .await?;
    // The nodes that pace on /clock must hear it from step 0 on (it is best effort, see
    // clock_qos); other readers of it are not waited for.
    rt.wait_for_readers(&clock, cfg.graph.clock_readers as usize, t)
        .await?;
    rt.wait_for_writers(&roads, 1, t).await?;
    rt.wait_for_writers(&dampers, 1, t).await?;
    rt.log(LogLevel::Info, "graph matched; step 0");
    let started = std::time::Instant::now();
    let mut ports = (
        Port::new(
            roads,
            road_from_wire,
            Lag::NONE,
            None,
            h,
            Event::RoadReceived,
        ),
        Port::new(
            dampers,
            some_damper,
            Lag::ONE,
            Some(None),
            h,
            Event::DamperReceived,
        ),
    );
    let mut plant = PlantBlock::new(&cfg.own, h);
    let mut hooks = Hooks {
        rt: &rt,
        graph: &cfg.graph,
        h_s: h,
        steps: n,
        state_out,
        stroke_out,
        clock,
        clock_published: 0,
        force_bound,
        acc: IndexAccumulator::new(cfg.shared.settle_time_s, h),
        previous_state: None,
        stroke_velocity_m_s: 0.0,
        progress: ProgressLog::new(started),
        latencies: crate::latency::LatencyHistogram::new(),
    };
    let end = harness::run(
        &rt,
        &cfg.graph,
        n,
        h,
        &mut plant,
        &mut ports,
        &mut hooks,
        &mut shutdown,
    )
    .await?;
    if end.interrupted {
        return Ok(());
    }
    match cfg.graph.mode {
        Mode::Lockstep => {
            // The last damper state answers the last car state: the indices need it,
            // though no step follows to apply it.
            let mut trace = StepTrace::new(rt.name(), 0, 0, "");
            let stall = rt.stall();
            let last = {
                let mut w = Waiter {
                    steps: n,
                    graph: &cfg.graph,
                    shutdown: &mut shutdown,
                    stall: &stall,
                    trace: &mut trace,
                };
                ports.1.at_step(n, &mut w).await?
            };
            if let (Some(state), Some(d)) = (&hooks.previous_state, &last.value) {
                hooks.check_force(d)?;
                hooks.acc.add(state, d);
            }
            let clock_period = cfg.graph.clock_period_steps;
            let published = hooks.clock_published;
            rt.log(
                LogLevel::Info,
                &if clock_period == 1 {
                    format!("published {published} /clock samples, one per step")
                } else {
                    format!("published {published} /clock samples, one every {clock_period} steps")
                },
            );
        }
        Mode::Realtime => report_latency(&rt, &cfg.graph, &hooks.latencies, end.skipped_ticks)?,
    }
    write_result(
        &rt,
        &cfg.graph,
        &RunResult {
            indices: hooks.acc.indices(),
            steps: n,
            mode: cfg.graph.mode,
        },
    )?;
    let wall = started.elapsed().as_secs_f64();
    rt.log(
        LogLevel::Info,
        &format!(
            "finished {n} steps in {wall:.3} s wall ({:.0} steps/s, {:.1} us per step)",
            n as f64 / wall,
            wall / n as f64 * 1e6
        ),
    );
    linger(&mut shutdown, cfg.graph.linger_s).await;
    Ok(())
}

fn write_result(rt: &NodeRuntime, graph: &GraphParams, result: &RunResult) -> Result<()> {
    let text = serde_json::to_string(result)?;
    rt.log(LogLevel::Info, &format!("indices: {text}"));
    if !graph.result_dir.is_empty() {
        let path = std::path::Path::new(&graph.result_dir).join("indices.json");
        std::fs::write(&path, text).map_err(|source| NodeError::Io { path, source })?;
    }
    Ok(())
}

/// Loop latency in real time: median and 99th percentile (from the histogram, to within
/// 0.5 %) and the largest, logged and written to `<graph.result_dir>/latency.json`.
fn report_latency(
    rt: &NodeRuntime,
    graph: &GraphParams,
    latencies: &crate::latency::LatencyHistogram,
    skipped_ticks: u64,
) -> Result<()> {
    if skipped_ticks > 0 {
        rt.log(
            LogLevel::Warn,
            &format!(
                "{skipped_ticks} timer ticks skipped: steps overran their period, and sim time \
                 fell behind the wall clock by as many periods"
            ),
        );
    }
    let (Some(p50), Some(p99), Some(max)) = (
        latencies.quantile(0.5),
        latencies.quantile(0.99),
        latencies.max_s(),
    ) else {
        rt.log(
            LogLevel::Warn,
            "no damper state arrived: no loop latency to report",
        );
        return Ok(());
    };
    rt.log(
        LogLevel::Info,
        &format!(
            "loop latency (car state -> command -> damper state back at the plant) over {} samples: median {:.1} us, p99 {:.1} us, max {:.1} us",
            latencies.samples(),
            p50 * 1e6,
            p99 * 1e6,
            max * 1e6
        ),
    );
    if !graph.result_dir.is_empty() {
        let path = std::path::Path::new(&graph.result_dir).join("latency.json");
        let text = serde_json::json!({
            "samples": latencies.samples(),
            "median_s": p50,
            "p99_s": p99,
            "max_s": max,
            "skipped_ticks": skipped_ticks,
        })
        .to_string();
        std::fs::write(&path, text).map_err(|source| NodeError::Io { path, source })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn effects_are_not_changed_live() {
        assert!(!live("effects.payload.mass_kg"));
        assert!(live("sprung_mass_kg"));
    }
}
