//! `controller`: the fuzzy VSC, the crisp VSC or a passive command, as a block
//! ([`Controller`]) in the harness. Lockstep: on car state k it publishes command k. Real
//! time: one command per new car state, as soon as it arrives ([`Pace::Arrival`]),
//! stamped with that state's stamp.

use anyhow::Result;

use dbw_msgs as msg;
use dbw_msgs::convert::{command_to_wire, state_from_wire};
use dbw_physics::controller::Controller;
use dbw_physics::params::ControllerParams;
use dbw_physics::schedule::Lag;
use dbw_physics::signals::{CarState, DamperCommand};
use ros2_client::log::LogLevel;

use crate::harness::{self, NodeHooks, Pace, Port, Received, Tick};
use crate::lockstep::{Shutdown, linger};
use crate::runtime::{NodeRuntime, Out, data_qos, is_run_constant, loop_qos};
use crate::step_trace::Event;

fn live(key: &str) -> bool {
    !is_run_constant(key) && key != "actuator"
}

type States = Port<msg::CarState, CarState>;

struct Hooks<'a> {
    rt: &'a NodeRuntime,
    out: Out<msg::DamperCommand>,
}

impl NodeHooks<Controller, States> for Hooks<'_> {
    fn input(&mut self, _: Tick, _: &States, state: &Received<CarState>) -> Result<CarState> {
        Ok(state.value)
    }

    fn emit(
        &mut self,
        _: Tick,
        state: &Received<CarState>,
        _: &CarState,
        command: &DamperCommand,
    ) -> Result<()> {
        let stamp = state.stamp.unwrap_or_default();
        Ok(self.out.publish(command_to_wire(command, stamp))?)
    }

    fn pace(&self) -> Pace {
        Pace::Arrival
    }

    fn retune(&mut self, block: &mut Controller, k: u64) -> Result<()> {
        if let Some(new) = self.rt.take_changed::<ControllerParams>() {
            *block = Controller::new(&new.own);
            self.rt
                .log(LogLevel::Info, &format!("parameters changed at step {k}"));
        }
        Ok(())
    }
}

/// Runs the node.
pub async fn run(args: Vec<String>) -> Result<()> {
    let (mut rt, cfg) = NodeRuntime::start::<ControllerParams>("controller", args, live)?;
    let h = cfg.shared.control_period_s;
    let n = cfg.shared.steps();
    let out = rt.publisher::<msg::DamperCommand>("damper_command", &data_qos())?;
    let states = rt.subscription::<msg::CarState>("car_state", &loop_qos(cfg.graph.mode))?;
    let mut shutdown = Shutdown::new()?;
    rt.report_stalls_in(&cfg.graph.result_dir);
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
    let mut states = Port::new(
        states,
        state_from_wire,
        Lag::NONE,
        None,
        h,
        Event::StateReceived,
    );
    let mut hooks = Hooks { rt: &rt, out };
    let end = harness::run(
        &rt,
        &cfg.graph,
        n,
        h,
        &mut controller,
        &mut states,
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
