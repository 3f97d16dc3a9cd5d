//! A node is a block and a harness. The block ([`dbw_physics::schedule::StepBlock`]) is
//! the physics of one step; the harness is everything a ROS process adds around it: its
//! input topics read at the schedule's lags ([`Port`]), the lockstep loop (wait for the
//! inputs of step k, step, publish) and the real-time loops (the plant's: step on the newest
//! inputs at each tick of a wall-clock timer; the controller's and the damper's: step on
//! each new message of the pacing input as it arrives, [`Pace`]), parameter changes
//! applied between steps, stall
//! reports, the step trace and the signals. The loops exist here once, for every node.
//!
//! The road generator is a source: it has no input and, in lockstep, publishes ahead of the
//! plant paced by `/clock` ([`lead`]).

use std::time::Duration;

use anyhow::{Context, Result};
use dbw_msgs::Time;
use dbw_msgs::convert::WireError;
use dbw_msgs::topics::GraphMessage;
use dbw_physics::schedule::{Lag, StepBlock};
use ros2_client::log::LogLevel;

use crate::lockstep::{Shutdown, StallReport, expect_run_step};
use crate::runtime::{GraphParams, In, Mode, NodeRuntime};
use crate::step_trace::{Event, StepTrace};

/// A value a port gives at a step, with where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Received<T> {
    /// The model value.
    pub value: T,
    /// The stamp of the message it came in (None: the idle value, no message).
    pub stamp: Option<Time>,
}

/// One input of a node: a topic, the model value its messages carry, and the lag at which
/// the node reads it (at step k, the message of step k − lag; before that, the idle
/// value).
pub struct Port<M: 'static, T> {
    input: In<M>,
    convert: fn(&M, f64) -> Result<T, WireError>,
    lag: Lag,
    idle: Option<T>,
    h_s: f64,
    refused: String,
    event: Event,
    latest: Option<Received<T>>,
    /// The newest message's step before the last drain, with its value.
    before: Option<(Option<u64>, Received<T>)>,
    held: Option<M>,
    arrivals: Vec<M>,
    arrived: Vec<(Option<u64>, Received<T>)>,
}

impl<M: GraphMessage, T: Clone> Port<M, T> {
    /// The port on `input`, whose messages become model values by `convert` (the wire
    /// checks), read `lag` steps late with `idle` before that, stamped `event` in the
    /// step trace on arrival.
    pub fn new(
        input: In<M>,
        convert: fn(&M, f64) -> Result<T, WireError>,
        lag: Lag,
        idle: Option<T>,
        h_s: f64,
        event: Event,
    ) -> Self {
        let refused = format!("refused a message on {}", input.topic);
        Port {
            input,
            convert,
            lag,
            idle,
            h_s,
            refused,
            event,
            latest: None,
            before: None,
            held: None,
            arrivals: Vec::new(),
            arrived: Vec::new(),
        }
    }

    /// The subscription.
    pub fn input(&self) -> &In<M> {
        &self.input
    }

    /// Lockstep: the value read at step `k` (the message of step k − lag, waited for and
    /// checked to be that step's, or the idle value before it is due).
    pub async fn at_step(&mut self, k: u64, w: &mut Waiter<'_>) -> Result<Received<T>> {
        let Some(source) = self.lag.source(k) else {
            return self
                .idle
                .clone()
                .map(|value| Received { value, stamp: None })
                .with_context(|| {
                    format!(
                        "{}: nothing is read before step {}",
                        self.input.topic, self.lag.steps
                    )
                });
        };
        let m = expect_run_step(
            &self.input,
            source,
            w.steps,
            w.graph.input_timeout_s(k),
            w.shutdown,
            w.stall,
            |m: &M| m.step().unwrap_or(u64::MAX),
        )
        .await?;
        w.trace.mark(k, self.event);
        let value = (self.convert)(&m, self.h_s).context(self.refused.clone())?;
        Ok(Received {
            value,
            stamp: Some(m.stamp()),
        })
    }

    /// Real time: takes every message waiting (each checked; the one [`Port::arrival`]
    /// waited for first), keeping the newest, and keeps them until the next drain
    /// ([`Port::arrivals`]).
    pub fn drain(&mut self) -> Result<()> {
        self.arrivals.clear();
        if let Some(last) = self.arrived.pop() {
            self.before = Some(last);
        }
        self.arrived.clear();
        let held = self.held.take();
        if let Some(m) = held {
            self.take(m)?;
        }
        while let Some(m) = self.input.try_next()? {
            self.take(m)?;
        }
        Ok(())
    }

    fn take(&mut self, m: M) -> Result<()> {
        let value = (self.convert)(&m, self.h_s).context(self.refused.clone())?;
        let received = Received {
            value,
            stamp: Some(m.stamp()),
        };
        self.arrived.push((m.step(), received.clone()));
        self.latest = Some(received);
        self.arrivals.push(m);
        Ok(())
    }

    /// Real time: waits for the next message and holds it for the next [`Port::drain`]
    /// (cancel-safe: a wait given up takes nothing).
    pub async fn arrival(&mut self) -> Result<()> {
        if self.held.is_none() {
            self.held = Some(self.input.next().await?);
        }
        Ok(())
    }

    /// Real time: the value as of step `k`: the newest taken whose message's step is at
    /// most k (a step in sim time sees no message of a later one); the oldest still held
    /// where every one is later; the idle value before any came.
    pub fn as_of(&self, k: u64) -> Option<Received<T>> {
        let held: Vec<&(Option<u64>, Received<T>)> =
            self.before.iter().chain(&self.arrived).collect();
        held.iter()
            .rev()
            .find(|(step, _)| step.is_none_or(|s| s <= k))
            .or_else(|| held.first())
            .map(|(_, r)| r.clone())
            .or_else(|| self.newest())
    }

    /// Real time: the newest value, or the idle one before any came (None: nothing yet
    /// and no idle value, the node waits for its first).
    pub fn newest(&self) -> Option<Received<T>> {
        self.latest.clone().or_else(|| {
            self.idle
                .clone()
                .map(|value| Received { value, stamp: None })
        })
    }

    /// The messages the last [`Port::drain`] took.
    pub fn arrivals(&self) -> &[M] {
        &self.arrivals
    }
}

/// The inputs of a node, read together: one [`Port`] or a tuple of them, in the order the
/// node waits for them.
pub trait Inputs {
    /// The values of one step.
    type Values: Clone;
    /// Lockstep: the values read at step `k`, waited for in order.
    fn at_step(
        &mut self,
        k: u64,
        w: &mut Waiter<'_>,
    ) -> impl std::future::Future<Output = Result<Self::Values>>;
    /// Real time: takes every message waiting on every port.
    fn drain(&mut self) -> Result<()>;
    /// Real time: the newest values (None until every port has one).
    fn newest(&self) -> Option<Self::Values>;
    /// Real time, paced by arrival: waits for the next message on the first port (the one
    /// that paces the node), held for the next [`Inputs::drain`].
    fn arrival(&mut self) -> impl std::future::Future<Output = Result<()>>;
    /// Real time, paced by arrival: per message the last [`Inputs::drain`] took on the
    /// first port, in order, its step and the values of a step on it (the other ports'
    /// values as of that step, [`Port::as_of`]).
    fn paced(&self) -> Vec<(Option<u64>, Self::Values)>;
    /// Real time: the values as of step `k` ([`Port::as_of`] on every port).
    fn as_of(&self, k: u64) -> Option<Self::Values>;
}

impl<M: GraphMessage, T: Clone> Inputs for Port<M, T> {
    type Values = Received<T>;

    async fn at_step(&mut self, k: u64, w: &mut Waiter<'_>) -> Result<Received<T>> {
        Port::at_step(self, k, w).await
    }

    fn drain(&mut self) -> Result<()> {
        Port::drain(self)
    }

    fn newest(&self) -> Option<Received<T>> {
        Port::newest(self)
    }

    async fn arrival(&mut self) -> Result<()> {
        Port::arrival(self).await
    }

    fn paced(&self) -> Vec<(Option<u64>, Received<T>)> {
        self.arrived.clone()
    }

    fn as_of(&self, k: u64) -> Option<Received<T>> {
        Port::as_of(self, k)
    }
}

impl<A: Inputs, B: Inputs> Inputs for (A, B) {
    type Values = (A::Values, B::Values);

    async fn at_step(&mut self, k: u64, w: &mut Waiter<'_>) -> Result<Self::Values> {
        let a = self.0.at_step(k, w).await?;
        let b = self.1.at_step(k, w).await?;
        Ok((a, b))
    }

    fn drain(&mut self) -> Result<()> {
        self.0.drain()?;
        self.1.drain()
    }

    fn newest(&self) -> Option<Self::Values> {
        Some((self.0.newest()?, self.1.newest()?))
    }

    async fn arrival(&mut self) -> Result<()> {
        self.0.arrival().await
    }

    fn paced(&self) -> Vec<(Option<u64>, Self::Values)> {
        self.0
            .paced()
            .into_iter()
            .filter_map(|(k, first)| {
                let rest = match k {
                    Some(k) => self.1.as_of(k),
                    None => self.1.newest(),
                }?;
                Some((k, (first, rest)))
            })
            .collect()
    }

    fn as_of(&self, k: u64) -> Option<Self::Values> {
        Some((self.0.as_of(k)?, self.1.as_of(k)?))
    }
}

/// What a lockstep wait needs: the run's length, its timeouts, the signals, where stalls
/// are reported and the step trace.
pub struct Waiter<'a> {
    /// Steps of the run.
    pub steps: u64,
    /// The graph's settings (timeouts).
    pub graph: &'a GraphParams,
    /// SIGINT/SIGTERM.
    pub shutdown: &'a mut Shutdown,
    /// Stall reports.
    pub stall: &'a StallReport,
    /// The step trace.
    pub trace: &'a mut StepTrace,
}

/// Where a step is: its index, the graph's mode, and the steps of sim time it covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// The step k.
    pub k: u64,
    /// How the graph keeps time.
    pub mode: Mode,
    /// The steps of sim time this step covers: 1, except for a real-time node paced by
    /// arrival whose pacing input skipped steps (samples lost under load, see
    /// [`Pace::Arrival`]): then it covers them all, so that its state keeps the plant's time.
    pub span_steps: u64,
}

/// How a node steps in real time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Pace {
    /// At each tick of a wall-clock timer at the step's period, on the newest inputs (the
    /// plant: it is the world, and the world's clock).
    #[default]
    Timer,
    /// Once per new step on the first port, as soon as it arrives, on the newest of the
    /// other ports (the controller on `car_state`, the damper on `damper_stroke`). A node
    /// on a timer of its own would step twice on one input, or skip one, whenever its
    /// timer and the plant's drift apart: its state (the coil's current, the hysteresis)
    /// would then run on a time of its own, a jitter no model of the car has. Paced by
    /// arrival it steps once per plant step, the command's age is the only lag it adds,
    /// and the run ends with the plant's last step (or, if that is lost, when the input
    /// has been silent for the step timeout).
    Arrival,
}

/// How a run of the harness ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RunEnd {
    /// Steps run.
    pub steps: u64,
    /// Real time: on a timer ([`Pace::Timer`]), ticks skipped because a step overran its
    /// period (each one period of sim time the node fell behind the wall clock); paced by
    /// arrival, steps of the pacing input that never arrived.
    pub skipped_ticks: u64,
    /// Ended before the last step (real time): by SIGINT/SIGTERM, or, paced by arrival,
    /// when its pacing input fell silent for the step timeout. In lockstep that is an error
    /// ([`crate::runtime::NodeError::StoppedMidRun`]).
    pub interrupted: bool,
}

impl RunEnd {
    /// What a node that ran to its end logs: its steps, and those of its pacing input that
    /// never reached it.
    pub fn finished(&self, steps: u64) -> String {
        if self.steps == steps {
            format!("finished {steps} steps")
        } else {
            format!(
                "finished with the last of {steps} steps: {} stepped on, {} never arrived",
                self.steps, self.skipped_ticks
            )
        }
    }
}

/// The node's side of a run: how its inputs become the block's input, what the node does
/// with the output (publish it), and how new parameters reach the block. Optional
/// extensions have no-op defaults.
pub trait NodeHooks<B: StepBlock, I: Inputs> {
    /// The block's input from the step's values (`inputs` for what else the ports saw).
    fn input(&mut self, tick: Tick, inputs: &I, values: &I::Values) -> Result<B::Input>;
    /// Publishes the step's output (and anything else the node does with a step).
    fn emit(
        &mut self,
        tick: Tick,
        values: &I::Values,
        input: &B::Input,
        output: &B::Output,
    ) -> Result<()>;
    /// Applies parameters set while the node runs, before a step (none by default).
    fn retune(&mut self, _block: &mut B, _k: u64) -> Result<()> {
        Ok(())
    }
    /// How the node steps in real time ([`Pace::Timer`] by default).
    fn pace(&self) -> Pace {
        Pace::Timer
    }
    /// After a step's output is published, with the block and the step trace (nothing
    /// by default).
    fn after_step(&mut self, _block: &B, _tick: Tick, _trace: &mut StepTrace) -> Result<()> {
        Ok(())
    }
}

/// Runs `block` for `steps` steps in the graph's mode: in lockstep on the inputs of each
/// step, waited for in order; in real time as [`NodeHooks::pace`] says, on a timer at the
/// period `h_s` on the newest inputs (a tick without every input is skipped; the step then
/// comes at a later tick), or once per new step of the first port as it arrives, until
/// the plant's last step.
#[allow(clippy::too_many_arguments)]
pub async fn run<B: StepBlock, I: Inputs>(
    rt: &NodeRuntime,
    graph: &GraphParams,
    steps: u64,
    h_s: f64,
    block: &mut B,
    inputs: &mut I,
    hooks: &mut impl NodeHooks<B, I>,
    shutdown: &mut Shutdown,
) -> Result<RunEnd> {
    let stall = rt.stall();
    match graph.mode {
        Mode::Lockstep => {
            let mut trace = StepTrace::new(rt.name(), steps, graph.trace_steps, &graph.result_dir);
            for k in 0..steps {
                let tick = Tick {
                    k,
                    mode: Mode::Lockstep,
                    span_steps: 1,
                };
                let values = {
                    let mut w = Waiter {
                        steps,
                        graph,
                        shutdown: &mut *shutdown,
                        stall: &stall,
                        trace: &mut trace,
                    };
                    inputs.at_step(k, &mut w).await?
                };
                hooks.retune(block, k)?;
                let input = hooks.input(tick, inputs, &values)?;
                let output = block.step(&input);
                trace.mark(k, Event::PublishBegin);
                hooks.emit(tick, &values, &input, &output)?;
                trace.mark(k, Event::PublishEnd);
                hooks.after_step(block, tick, &mut trace)?;
            }
            trace.write().context("writing the step trace")?;
            Ok(RunEnd {
                steps,
                ..RunEnd::default()
            })
        }
        Mode::Realtime if hooks.pace() == Pace::Arrival => {
            let mut end = RunEnd::default();
            let mut no_trace = StepTrace::new(rt.name(), 0, 0, "");
            let mut last: Option<u64> = None;
            let mut capped = 0u64;
            loop {
                // The plant publishes every period: a pacing input silent for the step
                // timeout (the start timeout before its first) means the plant has stopped,
                // or its last samples were lost. The run then ends here, short of its end.
                let timeout_s = graph.input_timeout_s(u64::from(last.is_some()));
                tokio::select! {
                    arrived = inputs.arrival() => arrived?,
                    _ = shutdown.recv() => {
                        rt.log(LogLevel::Info, &format!("interrupted after {} steps", end.steps));
                        end.interrupted = true;
                        break;
                    }
                    _ = tokio::time::sleep(Duration::from_secs_f64(timeout_s)) => {
                        rt.log(
                            LogLevel::Warn,
                            &format!(
                                "no new input for {timeout_s} s after {}: the plant has stopped or its last samples were lost; ending after {} of {steps} steps",
                                last.map_or_else(|| "the start".to_string(), |l| format!("step {l}")),
                                end.steps
                            ),
                        );
                        end.interrupted = true;
                        break;
                    }
                }
                inputs.drain()?;
                // One step per pacing message, in order: each stroke of the car's motion is
                // stepped on, late ones too (the QoS's depth bounds how late), each with the
                // other inputs as of its step.
                for (k, values) in inputs.paced() {
                    // A message without a step, a repeat, or one older than the last stepped
                    // on (best effort does not reorder, but nothing may step time back).
                    let Some(k) = k else { continue };
                    if last.is_some_and(|l| k <= l) {
                        continue;
                    }
                    // Steps lost before this one: the first ones, or a gap since the last.
                    let lost = last.map_or(k, |l| k - l - 1);
                    end.skipped_ticks += lost;
                    let span_steps = if last.is_some() {
                        (lost + 1).min(MAX_SPAN_STEPS)
                    } else {
                        1
                    };
                    capped += u64::from(last.is_some() && lost + 1 > MAX_SPAN_STEPS);
                    last = Some(k);
                    let tick = Tick {
                        k,
                        mode: Mode::Realtime,
                        span_steps,
                    };
                    step_once(block, inputs, hooks, tick, &values, &mut no_trace)?;
                    end.steps += 1;
                }
                if last.is_some_and(|l| l + 1 >= steps) {
                    break;
                }
            }
            if end.skipped_ticks > 0 {
                rt.log(
                    LogLevel::Warn,
                    &format!(
                        "{} steps of the pacing input never arrived (lost under load): the step after a gap covered it, up to {MAX_SPAN_STEPS} steps ({capped} longer gaps were not covered, and this node's time fell behind by their excess)",
                        end.skipped_ticks
                    ),
                );
            }
            Ok(end)
        }
        Mode::Realtime => {
            let mut timer = tokio::time::interval(Duration::from_secs_f64(h_s));
            timer.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            let mut end = RunEnd::default();
            let mut last_tick: Option<tokio::time::Instant> = None;
            let mut no_trace = StepTrace::new(rt.name(), 0, 0, "");
            while end.steps < steps {
                tokio::select! {
                    at = timer.tick() => {
                        if let Some(last) = last_tick {
                            let periods = (at - last).as_secs_f64() / h_s;
                            end.skipped_ticks += (periods.round() as u64).saturating_sub(1);
                        }
                        last_tick = Some(at);
                    }
                    _ = shutdown.recv() => {
                        rt.log(LogLevel::Info, &format!("interrupted at step {}", end.steps));
                        end.interrupted = true;
                        return Ok(end);
                    }
                }
                inputs.drain()?;
                let Some(values) = inputs.newest() else {
                    continue;
                };
                let tick = Tick {
                    k: end.steps,
                    mode: Mode::Realtime,
                    span_steps: 1,
                };
                step_once(block, inputs, hooks, tick, &values, &mut no_trace)?;
                end.steps += 1;
            }
            Ok(end)
        }
    }
}

/// The longest gap in its pacing input that one step of a node paced by arrival covers
/// [steps]: the loop QoS's depth. Over a longer step the stroke is extrapolated further
/// than a small correction; past it, the node's time falls behind (counted, warned).
pub const MAX_SPAN_STEPS: u64 = 5;

/// One real-time step: new parameters, the block's input, the step, its output published.
fn step_once<B: StepBlock, I: Inputs>(
    block: &mut B,
    inputs: &I,
    hooks: &mut impl NodeHooks<B, I>,
    tick: Tick,
    values: &I::Values,
    trace: &mut StepTrace,
) -> Result<()> {
    hooks.retune(block, tick.k)?;
    let input = hooks.input(tick, inputs, values)?;
    let output = block.step(&input);
    hooks.emit(tick, values, &input, &output)?;
    hooks.after_step(block, tick, trace)
}

/// A source's side of a run (the road generator): what it publishes of each value.
pub trait SourceHooks<T> {
    /// Publishes the value of step k.
    fn emit(&mut self, tick: Tick, value: &T) -> Result<()>;
}

/// Runs a source block for `steps` steps: in lockstep it publishes steps 0 .. L−1 (L =
/// `graph.road_lead_steps`) at once, then up to step k + L whenever `clock` shows t_k
/// (the values are fixed in advance, so leading the graph costs nothing and keeps the
/// source off the step's critical path); in real time one value per tick of a timer.
#[allow(clippy::too_many_arguments)]
pub async fn lead<B: StepBlock<Input = ()>>(
    rt: &NodeRuntime,
    graph: &GraphParams,
    steps: u64,
    h_s: f64,
    block: &mut B,
    clock: &In<dbw_msgs::Clock>,
    hooks: &mut impl SourceHooks<B::Output>,
    shutdown: &mut Shutdown,
) -> Result<RunEnd> {
    let stall = rt.stall();
    match graph.mode {
        Mode::Lockstep => {
            let lead = u64::from(graph.road_lead_steps);
            let mut trace = StepTrace::new(rt.name(), steps, graph.trace_steps, &graph.result_dir);
            let mut published = 0u64;
            let publish_until = |limit: u64,
                                 published: &mut u64,
                                 block: &mut B,
                                 hooks: &mut dyn SourceHooks<B::Output>|
             -> Result<()> {
                while *published < limit.min(steps) {
                    let value = block.step(&());
                    hooks.emit(
                        Tick {
                            k: *published,
                            mode: Mode::Lockstep,
                            span_steps: 1,
                        },
                        &value,
                    )?;
                    *published += 1;
                }
                Ok(())
            };
            publish_until(lead, &mut published, block, hooks)?;
            let mut ticked = false;
            let mut report = stall.guard();
            // The last tick (or the start): both the report and the timeout count from it.
            let mut last = tokio::time::Instant::now();
            while published < steps {
                let timeout_s = graph.input_timeout_s(u64::from(ticked));
                tokio::select! {
                    m = clock.next() => {
                        report.resumed();
                        last = tokio::time::Instant::now();
                        ticked = true;
                        let step = (m?.clock.as_seconds() / h_s).round() as u64;
                        trace.mark(step, Event::ClockReceived);
                        publish_until(step + 1 + lead, &mut published, block, hooks)?;
                        trace.mark(step, Event::PublishEnd);
                    }
                    _ = shutdown.recv() => {
                        return Err(crate::runtime::NodeError::StoppedMidRun { step: published, steps }.into());
                    }
                    // The tick that lets the next value out is the one of step
                    // published - lead (a later one does as well).
                    _ = tokio::time::sleep_until(last + Duration::from_secs_f64(crate::lockstep::STALL_REPORT_S)), if !report.reported() => {
                        report.waiting(&format!("step {} on {} (after {published} road samples)", published.saturating_sub(lead), clock.topic));
                    }
                    // Until the first tick the graph is still starting (see input_timeout_s).
                    _ = tokio::time::sleep_until(last + Duration::from_secs_f64(timeout_s)) => {
                        anyhow::bail!("no message for step {} on {} within {timeout_s} s (after {published} road samples)", published.saturating_sub(lead), clock.topic);
                    }
                }
            }
            trace.write().context("writing the step trace")?;
            Ok(RunEnd {
                steps,
                ..RunEnd::default()
            })
        }
        Mode::Realtime => {
            let mut timer = tokio::time::interval(Duration::from_secs_f64(h_s));
            timer.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            let mut end = RunEnd::default();
            while end.steps < steps {
                tokio::select! {
                    _ = timer.tick() => {}
                    _ = shutdown.recv() => {
                        end.interrupted = true;
                        return Ok(end);
                    }
                }
                let value = block.step(&());
                hooks.emit(
                    Tick {
                        k: end.steps,
                        mode: Mode::Realtime,
                        span_steps: 1,
                    },
                    &value,
                )?;
                end.steps += 1;
            }
            Ok(end)
        }
    }
}
