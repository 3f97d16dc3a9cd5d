//! `quarter_car`: the plant of eq 11. It owns the step: in lockstep it waits for road
//! sample k, publishes car state k and `/clock` t_k, waits for damper state k and advances
//! to t_k+1. In real time it advances one period per wall-clock tick on the latest road
//! sample and damper force, and measures the loop latency (its car state's stamp, carried
//! back by the controller and the damper, against the time the damper state arrives).
//!
//! It also accumulates the paper's indices from the car states it publishes and the
//! damper states it receives, and writes them to `<graph.result_dir>/indices.json` at the
//! end of the run: the same samples, in the same order, as the in-process runner.

use anyhow::{Context, Result};

use crate::step_trace::{Event, StepTrace};
use crate::topics::{ON_DAMPER_STATE, ON_ROAD};
use dbw_msgs as msg;
use dbw_physics::indices::{IndexAccumulator, Indices};
use dbw_physics::params::{DamperParams, VehicleParams};
use dbw_physics::quarter_car::QuarterCar;
use dbw_physics::signals::{DamperOutput, RoadSample};
use ros2_client::log::LogLevel;
use serde::{Deserialize, Serialize};

use crate::lockstep::{Shutdown, expect_run_step, linger, seconds_between, wall_stamp};
use crate::runtime::{
    GraphParams, Mode, NodeError, NodeRuntime, clock_writer_qos, data_qos, is_run_constant,
};
use dbw_msgs::convert::{DamperForceBound, damper_from_wire, road_from_wire, state_to_wire};

fn live(key: &str) -> bool {
    // An effect sets up state at the start of the run (a delay line's memory, the static
    // equilibrium of a payload): switching one mid-run has no defined meaning.
    !is_run_constant(key) && !key.starts_with("effects.")
}

/// Refuses the plant effects the graph cannot run as the in-process model does.
///
/// `state_delay` delays every field of `car_state`; in process only the controller and
/// the log see the late state, but in the graph the damper node strokes on `car_state`
/// too, so it would stroke late: a different physical effect. (The acceleration effects
/// touch no field the damper reads.)
pub fn graph_refusal(p: &VehicleParams) -> Option<String> {
    p.effects.state_delay.as_ref().map(|d| {
        format!(
            "quarter_car.effects.state_delay (delay_s {}) cannot run in the graph: the damper node \
             strokes on car_state, so it would stroke late as well; run it with \
             `damp-by-wire simulate` or `make-measured`",
            d.delay_s
        )
    })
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

/// Runs the node.
pub async fn run(args: Vec<String>) -> Result<()> {
    let (mut rt, cfg) = NodeRuntime::start::<VehicleParams>("quarter_car", args, live)?;
    if let Some(why) = graph_refusal(&cfg.own) {
        anyhow::bail!(why);
    }
    let h = cfg.shared.control_period_s;
    let n = cfg.shared.steps();
    // The damper's capacity bounds the forces the plant accepts; its parameters come from
    // the same files and the launcher's `-p damper:key:=value` overrides.
    let force_bound = DamperForceBound {
        damper: rt.params_of::<DamperParams>("damper")?,
        multiple: cfg.graph.damper_force_bound_multiple,
    };
    let clock = rt.publisher::<msg::Clock>("/clock", &clock_writer_qos())?;
    let out = rt.publisher::<msg::CarState>("car_state", &data_qos())?;
    let roads = rt.subscription::<msg::RoadProfile>("road_profile", &data_qos())?;
    let dampers = rt.subscription::<msg::DamperState>("damper_state", &data_qos())?;
    let mut shutdown = Shutdown::new()?;
    rt.report_stalls_in(&cfg.graph.result_dir);
    let stall = rt.stall();
    let t = cfg.graph.start_timeout_s;
    rt.log(
        LogLevel::Info,
        &format!(
            "{n} steps of {h} s, {:?} mode; waiting for {} readers of {} and writers of {} and {}",
            cfg.graph.mode,
            cfg.graph.readers(cfg.graph.state_readers as usize),
            out.topic,
            roads.topic,
            dampers.topic
        ),
    );
    rt.wait_for_readers(&out, cfg.graph.readers(cfg.graph.state_readers as usize), t)
        .await?;
    // The nodes that pace on /clock must hear it from step 0 on (it is best effort, see
    // clock_qos); other readers of it are not waited for.
    rt.wait_for_readers(&clock, cfg.graph.clock_readers as usize, t)
        .await?;
    rt.wait_for_writers(&roads, 1, t).await?;
    rt.wait_for_writers(&dampers, 1, t).await?;
    rt.log(LogLevel::Info, "graph matched; step 0");
    let started = std::time::Instant::now();
    let mut plant: Option<QuarterCar> = None;
    let mut acc = IndexAccumulator::new(cfg.shared.settle_time_s, h);
    let mut progress = ProgressLog::new(started);
    match cfg.graph.mode {
        Mode::Lockstep => {
            // Best effort promises no delivery; what the plant can vouch for is that it
            // published one tick per step, and it says so in its log.
            let mut clock_published = 0u64;
            let clock_period = u64::from(cfg.graph.clock_period_steps);
            let mut trace =
                StepTrace::new(rt.name(), n, cfg.graph.trace_steps, &cfg.graph.result_dir);
            for k in 0..n {
                let timeout = cfg.graph.input_timeout_s(k);
                let stamp = msg::Time::from_seconds(k as f64 * h);
                let road_msg =
                    expect_run_step(&roads, k, n, timeout, &mut shutdown, &stall, |m| m.step)
                        .await?;
                trace.mark(k, Event::RoadReceived);
                let road = road_from_wire(&road_msg, h).context(ON_ROAD)?;
                let car = plant.get_or_insert_with(|| QuarterCar::at_rest_on(&cfg.own, &road));
                if let Some(new) = rt.take_changed::<VehicleParams>() {
                    car.retune(&new.own);
                    rt.log(LogLevel::Info, &format!("parameters changed at step {k}"));
                }
                let state = car.output(&road);
                // A diverging state stops the plant at once, as it stops simulate.
                dbw_physics::runner::check_step_finite(&state, None)?;
                trace.mark(k, Event::PublishBegin);
                out.publish(state_to_wire(&state, stamp))?;
                trace.mark(k, Event::PublishEnd);
                // After the car state, so that it is off the step's critical path.
                if k % clock_period == 0 {
                    clock.publish(msg::Clock { clock: stamp })?;
                    trace.mark(k, Event::ClockPublished);
                    clock_published += 1;
                }
                let damper_msg =
                    expect_run_step(&dampers, k, n, timeout, &mut shutdown, &stall, |m| m.step)
                        .await?;
                trace.mark(k, Event::DamperReceived);
                let damper = damper_from_wire(&damper_msg, h).context(ON_DAMPER_STATE)?;
                force_bound
                    .check(&damper, state.suspension_velocity_m_s)
                    .context(ON_DAMPER_STATE)?;
                acc.add(&state, &damper);
                car.advance(&road, &damper, h);
                progress.step(&rt, k, n, h);
            }
            rt.log(
                LogLevel::Info,
                &if clock_period == 1 {
                    format!("published {clock_published} /clock samples, one per step")
                } else {
                    format!(
                        "published {clock_published} /clock samples, one every {clock_period} steps"
                    )
                },
            );
            trace.write().context("writing the step trace")?;
        }
        Mode::Realtime => {
            let mut tick = tokio::time::interval(std::time::Duration::from_secs_f64(h));
            tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            let mut road: Option<RoadSample> = None;
            let mut damper: Option<DamperOutput> = None;
            // Fixed memory, however long the run (a soak found a sample per step growing).
            let mut latencies = crate::latency::LatencyHistogram::new();
            let mut k = 0u64;
            // Ticks the timer skipped because a step overran its period: the car's sim
            // time falls behind the wall clock by one period for each.
            let mut skipped_ticks = 0u64;
            let mut last_tick: Option<tokio::time::Instant> = None;
            // The stroke velocity of the last state published: the damper's forces answer it.
            let mut stroke_velocity = 0.0;
            while k < n {
                tokio::select! {
                    at = tick.tick() => {
                        if let Some(last) = last_tick {
                            let periods = (at - last).as_secs_f64() / h;
                            skipped_ticks += (periods.round() as u64).saturating_sub(1);
                        }
                        last_tick = Some(at);
                    }
                    _ = shutdown.recv() => return interrupted(&rt, k),
                }
                while let Some(m) = roads.try_next()? {
                    road = Some(road_from_wire(&m, h).context(ON_ROAD)?);
                }
                let now = wall_stamp();
                while let Some(m) = dampers.try_next()? {
                    latencies.add(seconds_between(&m.header.stamp, &now));
                    let d = damper_from_wire(&m, h).context(ON_DAMPER_STATE)?;
                    force_bound
                        .check(&d, stroke_velocity)
                        .context(ON_DAMPER_STATE)?;
                    damper = Some(d);
                }
                let Some(r) = road else { continue };
                // The plant's clock is its own step count; the road's sample is the latest.
                let here = RoadSample {
                    step: k,
                    time_s: k as f64 * h,
                    ..r
                };
                let car = plant.get_or_insert_with(|| QuarterCar::at_rest_on(&cfg.own, &here));
                if let Some(new) = rt.take_changed::<VehicleParams>() {
                    car.retune(&new.own);
                }
                let state = car.output(&here);
                dbw_physics::runner::check_step_finite(&state, None)?;
                out.publish(state_to_wire(&state, wall_stamp()))?;
                stroke_velocity = state.suspension_velocity_m_s;
                acc.add_values(
                    state.time_s,
                    state.sprung_acceleration_m_s2,
                    state.tyre_deflection_m,
                    state.suspension_deflection_m,
                    damper.map_or(0.0, |d| d.drive_power_w),
                );
                if let Some(d) = damper {
                    car.advance(&here, &d, h);
                } else {
                    car.advance(&here, &rest_force(&here), h);
                }
                progress.step(&rt, k, n, h);
                k += 1;
            }
            report_latency(&rt, &cfg.graph, &latencies, skipped_ticks)?;
        }
    }
    write_result(
        &rt,
        &cfg.graph,
        &RunResult {
            indices: acc.indices(),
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

/// No damper force yet (real time, before the first damper state).
fn rest_force(road: &RoadSample) -> DamperOutput {
    DamperOutput {
        step: road.step,
        time_s: road.time_s,
        kind: dbw_physics::params::DamperKind::Passive,
        force_n: 0.0,
        static_force_n: 0.0,
        hysteresis_z: 0.0,
        current_a: 0.0,
        spool_position_m: 0.0,
        actuator_pressure_pa: 0.0,
        supply_pressure_pa: 0.0,
        drive_power_w: 0.0,
    }
}

fn interrupted(rt: &NodeRuntime, k: u64) -> Result<()> {
    rt.log(LogLevel::Info, &format!("interrupted at step {k}"));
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
    use dbw_physics::effects::{AccelBias, StateDelay};

    fn defaults() -> VehicleParams {
        let files = dbw_physics::params::default_param_files();
        dbw_physics::runner::Scenario::load(&files, &[])
            .expect("the project's parameters")
            .vehicle
    }

    #[test]
    fn the_graph_refuses_a_state_delay_and_runs_the_other_sensor_effects() {
        let mut p = defaults();
        assert_eq!(graph_refusal(&p), None);
        p.effects.accel_bias = Some(AccelBias::new(0.1));
        assert_eq!(graph_refusal(&p), None);
        p.effects.state_delay = Some(StateDelay::new(0.004));
        let why = graph_refusal(&p).expect("refused");
        assert!(
            why.contains("state_delay") && why.contains("0.004"),
            "{why}"
        );
    }

    #[test]
    fn effects_are_not_changed_live() {
        assert!(!live("effects.payload.mass_kg"));
        assert!(live("sprung_mass_kg"));
    }
}
