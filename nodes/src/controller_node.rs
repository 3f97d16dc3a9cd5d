//! `controller`: the fuzzy VSC, the crisp VSC or a passive command. Lockstep: on car state
//! k it publishes command k. Real time: one command per wall-clock tick from the latest
//! state, stamped with that state's stamp.

use anyhow::{Context, Result};

use crate::step_trace::{Event, StepTrace};
use crate::topics::ON_CAR_STATE;
use dbw_msgs as msg;
use dbw_physics::controller::Controller;
use dbw_physics::params::ControllerParams;
use ros2_client::log::LogLevel;

use crate::lockstep::{Shutdown, expect_run_step, linger};
use crate::runtime::{Mode, NodeRuntime, data_qos, is_run_constant};
use dbw_msgs::convert::{command_to_wire, state_from_wire};

fn live(key: &str) -> bool {
    !is_run_constant(key) && key != "actuator"
}

/// Runs the node.
pub async fn run(args: Vec<String>) -> Result<()> {
    let (mut rt, cfg) = NodeRuntime::start::<ControllerParams>("controller", args, live)?;
    let h = cfg.shared.control_period_s;
    let n = cfg.shared.steps();
    let out = rt.publisher::<msg::DamperCommand>("damper_command", &data_qos())?;
    let states = rt.subscription::<msg::CarState>("car_state", &data_qos())?;
    let mut shutdown = Shutdown::new()?;
    rt.report_stalls_in(&cfg.graph.result_dir);
    let stall = rt.stall();
    let mut controller = Controller::new(&cfg.own);
    rt.log(
        LogLevel::Info,
        &format!(
            "{} law for the {} damper, {n} steps of {h} s, {:?} mode; waiting for a reader of {}",
            cfg.own.law.as_str(),
            cfg.own.actuator.as_str(),
            cfg.graph.mode,
            out.topic
        ),
    );
    let t = cfg.graph.start_timeout_s;
    rt.wait_for_readers(&out, cfg.graph.readers(1), t).await?;
    rt.wait_for_writers(&states, 1, t).await?;
    match cfg.graph.mode {
        Mode::Lockstep => {
            let mut trace =
                StepTrace::new(rt.name(), n, cfg.graph.trace_steps, &cfg.graph.result_dir);
            for k in 0..n {
                let state = expect_run_step(
                    &states,
                    k,
                    n,
                    cfg.graph.input_timeout_s(k),
                    &mut shutdown,
                    &stall,
                    |m| m.step,
                )
                .await?;
                trace.mark(k, Event::StateReceived);
                if let Some(new) = rt.take_changed::<ControllerParams>() {
                    controller = Controller::new(&new.own);
                    rt.log(LogLevel::Info, &format!("parameters changed at step {k}"));
                }
                let cmd = controller.command(&state_from_wire(&state, h).context(ON_CAR_STATE)?);
                trace.mark(k, Event::PublishBegin);
                out.publish(command_to_wire(&cmd, state.header.stamp))?;
                trace.mark(k, Event::PublishEnd);
            }
            trace.write().context("writing the step trace")?;
        }
        Mode::Realtime => {
            let mut tick = tokio::time::interval(std::time::Duration::from_secs_f64(h));
            tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            let mut latest: Option<msg::CarState> = None;
            let mut k = 0;
            while k < n {
                tokio::select! {
                    _ = tick.tick() => {}
                    _ = shutdown.recv() => return interrupted(&rt, k),
                }
                while let Some(m) = states.try_next()? {
                    latest = Some(m);
                }
                let Some(state) = &latest else { continue };
                if let Some(new) = rt.take_changed::<ControllerParams>() {
                    controller = Controller::new(&new.own);
                }
                let cmd = controller.command(&state_from_wire(state, h).context(ON_CAR_STATE)?);
                out.publish(command_to_wire(&cmd, state.header.stamp))?;
                k += 1;
            }
        }
    }
    rt.log(LogLevel::Info, &format!("finished {n} steps"));
    linger(&mut shutdown, cfg.graph.linger_s).await;
    Ok(())
}

fn interrupted(rt: &NodeRuntime, k: u64) -> Result<()> {
    rt.log(LogLevel::Info, &format!("interrupted at step {k}"));
    Ok(())
}
