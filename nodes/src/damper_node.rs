//! `damper`: the passive damper, the MRD or the FD (parameter `damper_type`) with its
//! drive, as a block ([`Damper`]) in the harness. It strokes on `damper_stroke`, the car's
//! true relative motion, never on the sensors' `car_state`. Lockstep: for step k it waits
//! for stroke k and command k − d (d = `simulation.command_delay_steps`; a zero demand
//! before step d), advances over the step and publishes damper state k (its mean force
//! over the step). Real time: one step per new stroke, as soon as it arrives, on the
//! newest command ([`Pace::Arrival`]). Either way the record carries the step and stamp of the stroke it was computed
//! from, and the step and stamp of the car state its command came from (`command_step`,
//! `command_stamp`: the plant measures the loop latency with it).

use anyhow::Result;

use dbw_msgs as msg;
use dbw_msgs::convert::{CommandSource, command_from_wire, damper_to_wire, stroke_from_wire};
use dbw_physics::damper::Damper;
use dbw_physics::params::DamperParams;
use dbw_physics::schedule::{ActuatorInput, Lag};
use dbw_physics::signals::{DamperCommand, DamperOutput, DamperStroke};
use ros2_client::log::LogLevel;

use crate::harness::{self, NodeHooks, Pace, Port, Received, Tick};
use crate::lockstep::{Shutdown, linger};
use crate::runtime::{NodeRuntime, Out, data_qos, is_run_constant, loop_qos};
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
    fn input(
        &mut self,
        tick: Tick,
        _: &Ports,
        (stroke, command): &Values,
    ) -> Result<ActuatorInput> {
        Ok(ActuatorInput {
            stroke: stroke.value,
            command: command.value,
            // A stroke lost under load: this step covers its time too (see Pace::Arrival).
            h_s: self.h_s * tick.span_steps as f64,
        })
    }

    fn pace(&self) -> Pace {
        Pace::Arrival
    }

    fn emit(
        &mut self,
        _: Tick,
        (stroke, command): &Values,
        _: &ActuatorInput,
        record: &DamperOutput,
    ) -> Result<()> {
        // Stamped with the stroke the force was computed from (its step is the record's),
        // answering the command it applied; before the first command, the idle demand
        // answers nothing but the stroke's own step.
        let stamp = stroke.stamp.unwrap_or_default();
        let answered = match command.stamp {
            Some(command_stamp) => CommandSource {
                step: command.value.step,
                stamp: command_stamp,
            },
            None => CommandSource {
                step: record.step,
                stamp,
            },
        };
        Ok(self.out.publish(damper_to_wire(record, stamp, answered))?)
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
    let strokes =
        rt.subscription::<msg::DamperStroke>("damper_stroke", &loop_qos(cfg.graph.mode))?;
    let commands =
        rt.subscription::<msg::DamperCommand>("damper_command", &loop_qos(cfg.graph.mode))?;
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
        rt.log(LogLevel::Info, &end.finished(n));
        linger(&mut shutdown, cfg.graph.linger_s).await;
    }
    Ok(())
}
