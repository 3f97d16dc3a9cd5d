//! `road_generator`: publishes the road profile (z0 and its rate over the coming step) for
//! the configured road, speed and seed.
//!
//! Lockstep: once its topic has a reader it publishes samples 0 .. L−1 (L =
//! `graph.road_lead_steps`), then up to sample k + L whenever `/clock` says t_k: the
//! samples are fixed in advance, so leading the plant costs nothing and keeps the road off
//! the step's critical path. Real time: one sample per period on a wall-clock timer.

use anyhow::{Context, Result};

use crate::step_trace::{Event, StepTrace};
use dbw_msgs as msg;
use dbw_physics::params::RoadParams;
use dbw_physics::road::RoadGenerator;
use ros2_client::log::LogLevel;

use crate::lockstep::{Shutdown, linger, wall_stamp};
use crate::runtime::{Mode, NodeRuntime, clock_qos, data_qos};
use dbw_msgs::convert::road_to_wire;

/// No road parameter changes while a road is being generated.
fn live(_key: &str) -> bool {
    false
}

/// Runs the node.
pub async fn run(args: Vec<String>) -> Result<()> {
    let (mut rt, cfg) = NodeRuntime::start::<RoadParams>("road_generator", args, live)?;
    let h = cfg.shared.control_period_s;
    let n = cfg.shared.steps();
    let out = rt.publisher::<msg::RoadProfile>("road_profile", &data_qos())?;
    let clock = rt.subscription::<msg::Clock>("/clock", &clock_qos())?;
    let mut shutdown = Shutdown::new()?;
    rt.report_stalls_in(&cfg.graph.result_dir);
    let stall = rt.stall();
    let mut road = RoadGenerator::new(&cfg.own, h);
    rt.log(
        LogLevel::Info,
        &format!(
            "road {} at {} km/h, seed {}, {n} steps of {h} s, {:?} mode; waiting for readers of {}",
            cfg.own.profile.as_str(),
            cfg.own.speed_kmh,
            cfg.own.seed,
            cfg.graph.mode,
            out.topic
        ),
    );
    rt.wait_for_readers(&out, cfg.graph.readers(1), cfg.graph.start_timeout_s)
        .await?;
    match cfg.graph.mode {
        Mode::Lockstep => {
            rt.wait_for_writers(&clock, 1, cfg.graph.start_timeout_s)
                .await?;
            let lead = u64::from(cfg.graph.road_lead_steps);
            let mut trace =
                StepTrace::new(rt.name(), n, cfg.graph.trace_steps, &cfg.graph.result_dir);
            let mut published = 0u64;
            let mut publish_until = |limit: u64, published: &mut u64| -> Result<()> {
                while *published < limit.min(n) {
                    let s = road.next_sample();
                    out.publish(road_to_wire(&s, msg::Time::from_seconds(s.time_s)))?;
                    *published += 1;
                }
                Ok(())
            };
            publish_until(lead, &mut published)?;
            let mut ticked = false;
            let mut report = stall.guard();
            // The last tick (or the start): both the report and the timeout count from it.
            let mut last = tokio::time::Instant::now();
            while published < n {
                let timeout_s = cfg.graph.input_timeout_s(u64::from(ticked));
                tokio::select! {
                    m = clock.next() => {
                        report.resumed();
                        last = tokio::time::Instant::now();
                        ticked = true;
                        let step = (m?.clock.as_seconds() / h).round() as u64;
                        trace.mark(step, Event::ClockReceived);
                        publish_until(step + 1 + lead, &mut published)?;
                        trace.mark(step, Event::PublishEnd);
                    }
                    _ = shutdown.recv() => {
                        return Err(crate::runtime::NodeError::StoppedMidRun { step: published, steps: n }.into());
                    }
                    // The tick that lets the next sample out is the one of step
                    // published - lead (a later one does as well).
                    _ = tokio::time::sleep_until(last + std::time::Duration::from_secs_f64(crate::lockstep::STALL_REPORT_S)), if !report.reported() => {
                        report.waiting(&format!("step {} on {} (after {published} road samples)", published.saturating_sub(lead), clock.topic));
                    }
                    // Until the first tick the graph is still starting (see input_timeout_s).
                    _ = tokio::time::sleep_until(last + std::time::Duration::from_secs_f64(timeout_s)) => {
                        anyhow::bail!("no message for step {} on {} within {timeout_s} s (after {published} road samples)", published.saturating_sub(lead), clock.topic);
                    }
                }
            }
            trace.write().context("writing the step trace")?;
        }
        Mode::Realtime => {
            let mut tick = tokio::time::interval(std::time::Duration::from_secs_f64(h));
            tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            for _ in 0..n {
                tokio::select! {
                    _ = tick.tick() => {}
                    _ = shutdown.recv() => return Ok(()),
                }
                let s = road.next_sample();
                out.publish(road_to_wire(&s, wall_stamp()))?;
            }
        }
    }
    rt.log(LogLevel::Info, &format!("published {n} road samples"));
    linger(&mut shutdown, cfg.graph.linger_s).await;
    Ok(())
}
