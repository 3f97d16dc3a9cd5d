//! `damper`: the passive damper, the MRD or the FD (parameter `damper_type`) with its
//! drive. Lockstep: for step k it waits for car state k and command k, advances over the
//! step and publishes damper state k (its mean force over the step). Real time: one step
//! per wall-clock tick on the latest state and command.

use anyhow::{Context, Result};

use crate::step_trace::{Event, StepTrace};
use crate::topics::{ON_CAR_STATE, ON_COMMAND};
use dbw_msgs as msg;
use dbw_physics::damper::Damper;
use dbw_physics::params::DamperParams;
use dbw_physics::signals::DamperCommand;
use ros2_client::log::LogLevel;

use crate::lockstep::{Shutdown, expect_run_step, linger};
use crate::runtime::{Mode, NodeRuntime, data_qos, is_run_constant};
use dbw_msgs::convert::{command_from_wire, damper_to_wire, state_from_wire};

fn live(key: &str) -> bool {
    !is_run_constant(key) && key != "damper_type"
}

/// Runs the node.
pub async fn run(args: Vec<String>) -> Result<()> {
    let (mut rt, cfg) = NodeRuntime::start::<DamperParams>("damper", args, live)?;
    let h = cfg.shared.control_period_s;
    let n = cfg.shared.steps();
    let out = rt.publisher::<msg::DamperState>("damper_state", &data_qos())?;
    let states = rt.subscription::<msg::CarState>("car_state", &data_qos())?;
    let commands = rt.subscription::<msg::DamperCommand>("damper_command", &data_qos())?;
    let mut shutdown = Shutdown::new()?;
    rt.report_stalls_in(&cfg.graph.result_dir);
    let stall = rt.stall();
    let mut damper = Damper::new(&cfg.own)?;
    rt.log(
        LogLevel::Info,
        &format!(
            "{} damper, {n} steps of {h} s, {:?} mode; waiting for {} readers of {}",
            cfg.own.damper_type.as_str(),
            cfg.graph.mode,
            cfg.graph.readers(1),
            out.topic
        ),
    );
    let t = cfg.graph.start_timeout_s;
    rt.wait_for_readers(&out, cfg.graph.readers(1), t).await?;
    rt.wait_for_writers(&states, 1, t).await?;
    rt.wait_for_writers(&commands, 1, t).await?;
    let mut warned = false;
    match cfg.graph.mode {
        Mode::Lockstep => {
            let delay_steps = cfg.shared.command_delay_steps;
            let mut trace =
                StepTrace::new(rt.name(), n, cfg.graph.trace_steps, &cfg.graph.result_dir);
            for k in 0..n {
                let timeout = cfg.graph.input_timeout_s(k);
                let state =
                    expect_run_step(&states, k, n, timeout, &mut shutdown, &stall, |m| m.step)
                        .await?;
                trace.mark(k, Event::StateReceived);
                // The command applied over step k: the one of state k, or with a computation
                // delay of one step the one of state k-1 (idle over step 0), as
                // dbw_physics::signals::CommandDelay gives it in process.
                let cmd = if delay_steps == 0 || k > 0 {
                    let of = k - u64::from(delay_steps);
                    let command =
                        expect_run_step(&commands, of, n, timeout, &mut shutdown, &stall, |m| {
                            m.step
                        })
                        .await?;
                    command_from_wire(&command, h).context(ON_COMMAND)?
                } else {
                    DamperCommand::idle_for(cfg.own.damper_type)
                };
                trace.mark(k, Event::CommandReceived);
                if let Some(new) = rt.take_changed::<DamperParams>() {
                    retune(&rt, &mut damper, &new.own, k);
                }
                let record =
                    damper.step(&state_from_wire(&state, h).context(ON_CAR_STATE)?, &cmd, h);
                warn_mismatch(&rt, &damper, &mut warned);
                trace.mark(k, Event::PublishBegin);
                out.publish(damper_to_wire(&record, state.header.stamp))?;
                trace.mark(k, Event::PublishEnd);
            }
            trace.write().context("writing the step trace")?;
        }
        Mode::Realtime => {
            let mut tick = tokio::time::interval(std::time::Duration::from_secs_f64(h));
            tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            let mut state: Option<msg::CarState> = None;
            let mut command: Option<msg::DamperCommand> = None;
            let mut k = 0;
            while k < n {
                tokio::select! {
                    _ = tick.tick() => {}
                    _ = shutdown.recv() => return interrupted(&rt, k),
                }
                while let Some(m) = states.try_next()? {
                    state = Some(m);
                }
                while let Some(m) = commands.try_next()? {
                    command = Some(m);
                }
                let Some(s) = &state else { continue };
                if let Some(new) = rt.take_changed::<DamperParams>() {
                    retune(&rt, &mut damper, &new.own, k);
                }
                let (cmd, stamp) = match &command {
                    Some(c) => (command_from_wire(c, h).context(ON_COMMAND)?, c.header.stamp),
                    None => (DamperCommand::idle_for(cfg.own.damper_type), s.header.stamp),
                };
                let record = damper.step(&state_from_wire(s, h).context(ON_CAR_STATE)?, &cmd, h);
                warn_mismatch(&rt, &damper, &mut warned);
                // The stamp of the car state the command came from: the plant measures the
                // loop latency with it.
                out.publish(damper_to_wire(&record, stamp))?;
                k += 1;
            }
        }
    }
    rt.log(LogLevel::Info, &format!("finished {n} steps"));
    linger(&mut shutdown, cfg.graph.linger_s).await;
    Ok(())
}

fn retune(rt: &NodeRuntime, damper: &mut Damper, p: &DamperParams, k: u64) {
    match damper.retune(p) {
        Ok(_) => rt.log(LogLevel::Info, &format!("parameters changed at step {k}")),
        Err(e) => rt.log(
            LogLevel::Warn,
            &format!("parameters not applied at step {k}: {e}"),
        ),
    }
}

fn warn_mismatch(rt: &NodeRuntime, damper: &Damper, warned: &mut bool) {
    if !*warned && damper.mismatched_commands() > 0 {
        *warned = true;
        rt.log(
            LogLevel::Warn,
            "a command's kind does not fit this damper (current to an FD, pressure to an MRD, or any to the passive damper): it is taken as zero",
        );
    }
}

fn interrupted(rt: &NodeRuntime, k: u64) -> Result<()> {
    rt.log(LogLevel::Info, &format!("interrupted at step {k}"));
    Ok(())
}
