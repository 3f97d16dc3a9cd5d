//! `damper`: the passive damper, the MRD or the FD (parameter `damper_type`) with its
//! drive, as a block ([`Damper`]) in the harness. It strokes on `damper_stroke`, the car's
//! true relative motion, never on the sensors' `car_state`. Lockstep: for step k it waits
//! for stroke k and command k − d (d = `simulation.command_delay_steps`; a zero demand
//! before step d), advances over the step and publishes damper state k (its mean force
//! over the step). Real time: one step per wall-clock tick on the newest stroke and
//! command, stamped with the stamp of the car state the command came from (the plant
//! measures the loop latency with it).

use anyhow::Result;

use dbw_msgs as msg;
use dbw_msgs::convert::{command_from_wire, damper_to_wire, stroke_from_wire};
use dbw_physics::damper::Damper;
use dbw_physics::params::DamperParams;
use dbw_physics::schedule::{ActuatorInput, Lag};
use dbw_physics::signals::{DamperCommand, DamperOutput, DamperStroke};
use ros2_client::log::LogLevel;

use crate::harness::{self, NodeHooks, Port, Received, Tick};
use crate::lockstep::{Shutdown, linger};
use crate::runtime::{Mode, NodeRuntime, Out, data_qos, is_run_constant};
use crate::step_trace::{Event, StepTrace};

fn live(key: &str) -> bool {
    !is_run_constant(key) && key != "damper_type"
}

type Ports = (
    Port<msg::DamperStroke, DamperStroke>,
    Port<msg::DamperCommand, DamperCommand>,
);
type Values = (Received<DamperStroke>, Received<DamperCommand>);

struct Hooks<'a> {
    rt: &'a NodeRuntime,
    out: Out<msg::DamperState>,
    h_s: f64,
    warned: bool,
}

impl NodeHooks<Damper, Ports> for Hooks<'_> {
    fn input(&mut self, _: Tick, _: &Ports, (stroke, command): &Values) -> Result<ActuatorInput> {
        Ok(ActuatorInput {
            stroke: stroke.value,
            command: command.value,
            h_s: self.h_s,
        })
    }

    fn emit(
        &mut self,
        tick: Tick,
        (stroke, command): &Values,
        _: &ActuatorInput,
        record: &DamperOutput,
    ) -> Result<()> {
        let stamp = match tick.mode {
            Mode::Lockstep => stroke.stamp,
            // The stamp of the car state the command came from: the plant measures the loop
            // latency with it.
            Mode::Realtime => command.stamp.or(stroke.stamp),
        };
        Ok(self
            .out
            .publish(damper_to_wire(record, stamp.unwrap_or_default()))?)
    }

    fn retune(&mut self, damper: &mut Damper, k: u64) -> Result<()> {
        if let Some(new) = self.rt.take_changed::<DamperParams>() {
            match damper.retune(&new.own) {
                Ok(_) => self
                    .rt
                    .log(LogLevel::Info, &format!("parameters changed at step {k}")),
                Err(e) => self.rt.log(
                    LogLevel::Warn,
                    &format!("parameters not applied at step {k}: {e}"),
                ),
            }
        }
        Ok(())
    }

    fn after_step(&mut self, damper: &Damper, _: Tick, _: &mut StepTrace) -> Result<()> {
        if !self.warned && damper.mismatched_commands() > 0 {
            self.warned = true;
            self.rt.log(
                LogLevel::Warn,
                "a command's kind does not fit this damper (current to an FD, pressure to an MRD, or any to the passive damper): it is taken as zero",
            );
        }
        Ok(())
    }
}

/// Runs the node.
pub async fn run(args: Vec<String>) -> Result<()> {
    let (mut rt, cfg) = NodeRuntime::start::<DamperParams>("damper", args, live)?;
    let h = cfg.shared.control_period_s;
    let n = cfg.shared.steps();
    let out = rt.publisher::<msg::DamperState>("damper_state", &data_qos())?;
    let strokes = rt.subscription::<msg::DamperStroke>("damper_stroke", &data_qos())?;
    let commands = rt.subscription::<msg::DamperCommand>("damper_command", &data_qos())?;
    let mut shutdown = Shutdown::new()?;
    rt.report_stalls_in(&cfg.graph.result_dir);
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
    rt.wait_for_writers(&strokes, 1, t).await?;
    rt.wait_for_writers(&commands, 1, t).await?;
    let mut ports = (
        Port::new(
            strokes,
            stroke_from_wire,
            Lag::NONE,
            None,
            h,
            Event::StrokeReceived,
        ),
        Port::new(
            commands,
            command_from_wire,
            Lag {
                steps: u64::from(cfg.shared.command_delay_steps),
            },
            Some(DamperCommand::idle_for(cfg.own.damper_type)),
            h,
            Event::CommandReceived,
        ),
    );
    let mut hooks = Hooks {
        rt: &rt,
        out,
        h_s: h,
        warned: false,
    };
    let end = harness::run(
        &rt,
        &cfg.graph,
        n,
        h,
        &mut damper,
        &mut ports,
        &mut hooks,
        &mut shutdown,
    )
    .await?;
    if !end.interrupted {
        rt.log(LogLevel::Info, &format!("finished {n} steps"));
        linger(&mut shutdown, cfg.graph.linger_s).await;
    }
    Ok(())
}
