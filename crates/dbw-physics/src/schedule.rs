//! One block interface and one schedule: every block of the loop is a [`StepBlock`] (typed
//! input and output of one exchange step, its state inside), and one order of steps drives
//! them, in process ([`Schedule`]) and in the graph (each node steps its block in the same
//! order on the messages, `dbw-nodes`'s harness).
//!
//! One exchange step k (period h, the controller's sample period):
//!
//! | # | block | reads | gives |
//! |---|---|---|---|
//! | 1 | road | — | road sample k (z0 at t_k and its rate over the step) |
//! | 2 | plant | road sample k; the actuator's record of step k − 1 ([`Lag::ONE`]) | the sensors' car state k; the damper's stroke k |
//! | 3 | controller | car state k | command k |
//! | 4 | actuator | stroke k; command k − d (d = `simulation.command_delay_steps`) | its record of step k: mean force over [t_k, t_k + h] |
//!
//! The plant's step first advances from t_{k−1} to t_k with the force of step k − 1 held
//! and road k − 1's straight line, then reports at t_k; the actuator strokes on the car's
//! true relative motion (the stroke), never on the sensors' record, so a sensor effect
//! changes only what the controller and the log see. Each block sees only the values a
//! message would carry, so a graph that steps the same blocks in this order (every node
//! reads its inputs at these lags) reproduces these numbers bit for bit.
//!
//! The sensors are the plant block's output stage: a low-pass or a delay of the car state
//! is integrated within the plant's sub-steps, which need the trajectory inside the step.
//! Sensor noise in the loop is a block of its own ([`crate::measurement::Measurement`]),
//! between the plant and the controller.

use std::collections::VecDeque;
use std::sync::Arc;

use crate::controller::Controller;
use crate::damper::Damper;
use crate::idealised::IdealisedActuator;
use crate::measurement::Measurement;
use crate::params::{DamperKind, VehicleParams};
use crate::quarter_car::QuarterCar;
use crate::road::RoadGenerator;
use crate::signals::{CarState, DamperCommand, DamperOutput, DamperStroke, RoadSample};

/// A block of the loop, stepped once per exchange step.
pub trait StepBlock {
    /// What the block reads at step k.
    type Input;
    /// What it gives at step k.
    type Output;
    /// Steps the block: reads the inputs of step k, gives its outputs of step k.
    fn step(&mut self, input: &Self::Input) -> Self::Output;
}

/// How many steps late a block reads an input: at step k it reads the value of step
/// k − steps, and before that an idle value. The one model of the inputs' timing, for the
/// in-process schedule ([`LagLine`]) and the graph's nodes (which wait for the message of
/// that step) alike.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Lag {
    /// The lag [steps].
    pub steps: u64,
}

impl Lag {
    /// No lag: the value of the same step.
    pub const NONE: Lag = Lag { steps: 0 };
    /// One step: the value of the step before (the plant's force, which it applies over
    /// the step that ended).
    pub const ONE: Lag = Lag { steps: 1 };

    /// The step whose value is read at step k (None: the idle value).
    pub fn source(self, k: u64) -> Option<u64> {
        k.checked_sub(self.steps)
    }
}

/// An edge of the in-process schedule that delivers its values [`Lag`] steps late.
#[derive(Debug, Clone)]
pub struct LagLine<T> {
    lag: Lag,
    idle: T,
    held: VecDeque<T>,
}

impl<T: Clone> LagLine<T> {
    /// An edge of lag `lag` that gives `idle` until its first value is due.
    pub fn new(lag: Lag, idle: T) -> Self {
        LagLine {
            lag,
            idle,
            held: VecDeque::new(),
        }
    }

    /// Takes the value of step k and gives the one read at step k.
    pub fn pass(&mut self, k: u64, value: T) -> T {
        self.held.push_back(value);
        match self.lag.source(k) {
            None => self.idle.clone(),
            Some(_) => {
                while self.held.len() as u64 > self.lag.steps + 1 {
                    self.held.pop_front();
                }
                self.held.pop_front().unwrap_or_else(|| self.idle.clone())
            }
        }
    }
}

/// Where road samples come from.
#[derive(Debug, Clone)]
pub enum RoadBlock {
    /// The road generator.
    Generator(RoadGenerator),
    /// Samples made earlier (a recorded road, or one generated once for many runs), and
    /// the index of the next.
    Samples(Arc<[RoadSample]>, usize),
}

impl StepBlock for RoadBlock {
    type Input = ();
    /// None when recorded samples have run out.
    type Output = Option<RoadSample>;

    fn step(&mut self, _: &()) -> Option<RoadSample> {
        match self {
            RoadBlock::Generator(g) => Some(g.next_sample()),
            RoadBlock::Samples(s, i) => {
                let sample = s.get(*i).copied();
                *i += 1;
                sample
            }
        }
    }
}

/// The plant's input of step k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantInput {
    /// Road sample k.
    pub road: RoadSample,
    /// The actuator's record of step k − 1, whose mean force the plant holds over the step
    /// that ended (None at step 0, or in real time before the first arrives: no force).
    pub force: Option<DamperOutput>,
}

/// The plant's output of step k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantOutput {
    /// What the sensors give at t_k (`car_state`).
    pub state: CarState,
    /// The damper's stroke at t_k (`damper_stroke`).
    pub stroke: DamperStroke,
}

/// The quarter car as a block: at rest on the first road sample it is given.
#[derive(Debug, Clone)]
pub struct PlantBlock {
    params: VehicleParams,
    h_s: f64,
    car: Option<QuarterCar>,
    previous_road: Option<RoadSample>,
}

impl PlantBlock {
    /// The plant of `params`, exchanging every `h_s`.
    pub fn new(params: &VehicleParams, h_s: f64) -> Self {
        PlantBlock {
            params: params.clone(),
            h_s,
            car: None,
            previous_road: None,
        }
    }

    /// Applies new vehicle parameters, keeping the state (a parameter set while the graph
    /// runs).
    pub fn retune(&mut self, p: &VehicleParams) {
        self.params = p.clone();
        if let Some(car) = &mut self.car {
            car.retune(p);
        }
    }

    /// The car (None before the first step).
    pub fn car(&self) -> Option<&QuarterCar> {
        self.car.as_ref()
    }

    fn car_on(&mut self, road: &RoadSample) -> &mut QuarterCar {
        let params = &self.params;
        self.car
            .get_or_insert_with(|| QuarterCar::at_rest_on(params, road))
    }
}

/// No damper force (real time, before the first damper state).
fn no_force(road: &RoadSample) -> DamperOutput {
    DamperOutput {
        step: road.step,
        time_s: road.time_s,
        kind: DamperKind::Passive,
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

impl StepBlock for PlantBlock {
    type Input = PlantInput;
    type Output = PlantOutput;

    fn step(&mut self, input: &PlantInput) -> PlantOutput {
        let h = self.h_s;
        let previous = self.previous_road.replace(input.road);
        let car = self.car_on(&input.road);
        if let Some(road) = previous {
            let force = input.force.unwrap_or_else(|| no_force(&road));
            car.advance(&road, &force, h);
        }
        PlantOutput {
            state: car.output(&input.road),
            stroke: car.stroke(&input.road),
        }
    }
}

impl StepBlock for Controller {
    type Input = CarState;
    type Output = DamperCommand;

    fn step(&mut self, state: &CarState) -> DamperCommand {
        self.command(state)
    }
}

impl StepBlock for Measurement {
    type Input = CarState;
    type Output = CarState;

    fn step(&mut self, state: &CarState) -> CarState {
        self.state(state)
    }
}

/// The actuator's input of step k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorInput {
    /// The damper's stroke at t_k.
    pub stroke: DamperStroke,
    /// The command it applies over the step.
    pub command: DamperCommand,
    /// The step's length [s].
    pub h_s: f64,
}

impl StepBlock for Damper {
    type Input = ActuatorInput;
    type Output = DamperOutput;

    fn step(&mut self, input: &ActuatorInput) -> DamperOutput {
        Damper::step(self, &input.stroke, &input.command, input.h_s)
    }
}

impl StepBlock for IdealisedActuator {
    type Input = ActuatorInput;
    type Output = DamperOutput;

    fn step(&mut self, input: &ActuatorInput) -> DamperOutput {
        IdealisedActuator::step(self, &input.stroke, &input.command, input.h_s)
    }
}

/// The values of one exchange step, as the blocks exchanged them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    /// Road sample k.
    pub road: RoadSample,
    /// Car state at t_k, as the sensors gave it.
    pub state: CarState,
    /// The damper's stroke at t_k.
    pub stroke: DamperStroke,
    /// Command computed at step k.
    pub command: DamperCommand,
    /// The actuator's record for step k.
    pub damper: DamperOutput,
}

/// The blocks of a run in the schedule's order (see the module's notes), stepped one
/// exchange step at a time. `A` is the actuator: the damper block, or an idealised one.
#[derive(Debug, Clone)]
pub struct Schedule<A> {
    road: RoadBlock,
    plant: PlantBlock,
    noise: Option<Measurement>,
    controller: Controller,
    command_line: LagLine<DamperCommand>,
    actuator: A,
    h_s: f64,
    k: u64,
    last: Option<DamperOutput>,
    exchange_substeps: u32,
}

impl<A: StepBlock<Input = ActuatorInput, Output = DamperOutput>> Schedule<A> {
    /// The blocks, at rest before step 0; the controller's commands reach the actuator
    /// `command_delay` steps late (a zero demand of the damper's kind until then).
    pub fn new(
        road: RoadBlock,
        plant: PlantBlock,
        controller: Controller,
        actuator: A,
        command_delay: Lag,
        damper: DamperKind,
        h_s: f64,
    ) -> Self {
        Schedule {
            road,
            plant,
            noise: None,
            controller,
            command_line: LagLine::new(command_delay, DamperCommand::idle_for(damper)),
            actuator,
            h_s,
            k: 0,
            last: None,
            exchange_substeps: 1,
        }
    }

    /// The same blocks with noisy sensors in the loop: the controller (and the record) see
    /// the car state through `noise`; the actuator strokes on the car as ever.
    pub fn with_loop_noise(mut self, noise: Measurement) -> Self {
        self.noise = Some(noise);
        self
    }

    /// The same blocks with the plant and the actuator exchanging `substeps` times per
    /// control period (the controller and the sensors still at the period): the
    /// mechanical coupling of a continuous car, for a measured-like truth. The records are
    /// those of the period: the actuator's state at t_k and its mean force over the
    /// period, the car's mean accelerations over the period that ended.
    pub fn with_exchange_substeps(mut self, substeps: u32) -> Self {
        self.exchange_substeps = substeps.max(1);
        self
    }

    /// Runs exchange step k (the next one) and returns its record, or None when recorded
    /// road samples have run out.
    pub fn step(&mut self) -> Option<StepRecord> {
        let k = self.k;
        let road = self.road.step(&())?;
        let fine = self.exchange_substeps > 1;
        let out = if fine {
            // The fine exchange of the period before has advanced the car already.
            self.plant.previous_road = Some(road);
            let car = self.plant.car_on(&road);
            PlantOutput {
                state: car.output(&road),
                stroke: car.stroke(&road),
            }
        } else {
            self.plant.step(&PlantInput {
                road,
                force: self.last,
            })
        };
        let state = match &mut self.noise {
            Some(m) => m.step(&out.state),
            None => out.state,
        };
        let command = self.controller.step(&state);
        let applied = self.command_line.pass(k, command);
        let damper = if fine {
            self.exchange_finely(&road, &applied)
        } else {
            self.actuator.step(&ActuatorInput {
                stroke: out.stroke,
                command: applied,
                h_s: self.h_s,
            })
        };
        self.last = Some(damper);
        self.k += 1;
        Some(StepRecord {
            road,
            state,
            stroke: out.stroke,
            command,
            damper,
        })
    }

    /// The plant and the actuator over one period in `exchange_substeps` exchanges, the
    /// command held; the actuator's record of the period (its state at t_k, its mean force
    /// and power over the period).
    fn exchange_finely(&mut self, road: &RoadSample, command: &DamperCommand) -> DamperOutput {
        let m = self.exchange_substeps;
        let hs = self.h_s / f64::from(m);
        let mark = self.plant.car_on(road).interval_mark();
        let exchange = |j: u32, plant: &mut PlantBlock, actuator: &mut A| {
            let tau = f64::from(j) * hs;
            let sub = RoadSample {
                step: road.step,
                time_s: road.time_s + tau,
                z0_m: road.z0_m + road.z0_rate_m_s * tau,
                z0_rate_m_s: road.z0_rate_m_s,
            };
            let car = plant.car_on(road);
            let out = actuator.step(&ActuatorInput {
                stroke: car.stroke(&sub),
                command: *command,
                h_s: hs,
            });
            car.advance(&sub, &out, hs);
            out
        };
        let mut rec = exchange(0, &mut self.plant, &mut self.actuator);
        let (mut force, mut power) = (rec.force_n, rec.drive_power_w);
        for j in 1..m {
            let out = exchange(j, &mut self.plant, &mut self.actuator);
            force += out.force_n;
            power += out.drive_power_w;
        }
        self.plant.car_on(road).close_interval(mark, self.h_s);
        rec.step = road.step;
        rec.time_s = road.time_s;
        rec.force_n = force / f64::from(m);
        rec.drive_power_w = power / f64::from(m);
        rec
    }

    /// The actuator.
    pub fn actuator(&self) -> &A {
        &self.actuator
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signals::CommandKind;

    fn computed_at(k: u64) -> DamperCommand {
        DamperCommand {
            step: k,
            time_s: k as f64 * 0.001,
            kind: CommandKind::Current,
            current_demand_a: 0.1 * k as f64,
            ..Default::default()
        }
    }

    #[test]
    fn without_a_lag_a_command_acts_at_once_and_with_one_step_a_step_later() {
        let mut none = LagLine::new(Lag::NONE, DamperCommand::idle_for(DamperKind::Mrd));
        let mut one = LagLine::new(Lag::ONE, DamperCommand::idle_for(DamperKind::Mrd));
        assert_eq!(none.pass(0, computed_at(0)), computed_at(0));
        // Step 0 holds the idle demand: zero current.
        let first = one.pass(0, computed_at(0));
        assert_eq!(first.kind, CommandKind::Current);
        assert_eq!(first.current_demand_a, 0.0);
        for k in 1..5 {
            assert_eq!(none.pass(k, computed_at(k)), computed_at(k));
            assert_eq!(one.pass(k, computed_at(k)), computed_at(k - 1));
        }
    }

    #[test]
    fn a_longer_lag_reads_the_value_of_that_many_steps_before_and_idles_until_then() {
        let mut line = LagLine::new(Lag { steps: 3 }, -1i64);
        let got: Vec<i64> = (0..8).map(|k| line.pass(k, k as i64)).collect();
        assert_eq!(got, [-1, -1, -1, 0, 1, 2, 3, 4]);
        assert_eq!(Lag { steps: 3 }.source(2), None);
        assert_eq!(Lag { steps: 3 }.source(7), Some(4));
        assert_eq!(Lag::NONE.source(0), Some(0));
    }
}
