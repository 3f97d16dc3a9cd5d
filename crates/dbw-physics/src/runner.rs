//! The in-process runner: the scenario (every block's parameters), the same blocks the ROS
//! graph runs stepped in the schedule's order ([`crate::schedule`], where the order of a
//! step is written down once), and a monolithic reference that integrates all states
//! together.

// Start-up errors carry parameter provenance; see params::loader.
#![allow(clippy::result_large_err)]

use std::path::Path;

use crate::controller::Controller;
use crate::damper::{Damper, DamperModel, DamperState, STATES};
use crate::indices::{IndexAccumulator, Indices};
use crate::numerics::rk4_step;
use crate::params::loader::check_section_names;
use crate::params::{
    ControlLaw, ControllerParams, DamperKind, DamperParams, GRAPH_PREFIX, ParamError, ParamSet,
    RoadParams, SHARED_KEYS, SimulationParams, VehicleParams, node,
};
use crate::quarter_car::{QuarterCar, car_state, mean_accelerations};
use crate::road::RoadGenerator;
use crate::schedule::{ActuatorInput, Lag, LagLine, PlantBlock, RoadBlock, Schedule, StepBlock};
use crate::signals::{CarState, DamperCommand, DamperOutput, DamperStroke, RoadSample};

/// Why a run could not start or went wrong.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The parameters did not load.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// The scenario combines blocks that do not fit together.
    #[error("inconsistent scenario: {0}")]
    Inconsistent(String),
    /// The damper's effects cannot be combined.
    #[error("the damper cannot be built: {0}")]
    Damper(#[from] crate::damper::DamperError),
    /// A signal became NaN, infinite or larger than its physical bound.
    #[error(
        "the simulation diverged at step {step} (t = {time_s} s): {what} is {value}; expected a finite number of magnitude at most {bound} {unit}"
    )]
    Diverged {
        /// The step.
        step: u64,
        /// Its time [s].
        time_s: f64,
        /// Which signal.
        what: &'static str,
        /// Its value.
        value: f64,
        /// Its physical bound.
        bound: f64,
        /// Its unit.
        unit: &'static str,
    },
}

/// Everything one run needs: every block's parameters and the duration.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Shared parameters (`/**`).
    pub simulation: SimulationParams,
    /// The quarter car.
    pub vehicle: VehicleParams,
    /// The road.
    pub road: RoadParams,
    /// The damper.
    pub damper: DamperParams,
    /// The controller.
    pub controller: ControllerParams,
}

/// `-p`-style overrides for one node: `(node name, "key:=value")`.
pub type Override<'a> = (&'a str, String);

impl Scenario {
    /// Loads every node's section from `files` (in order) and applies `overrides`; the
    /// shared keys (`/**`) may be overridden through any node.
    pub fn load<P: AsRef<Path>>(
        files: &[P],
        overrides: &[Override<'_>],
    ) -> Result<Scenario, SimError> {
        let set_for = |name: &str| -> Result<ParamSet, ParamError> {
            let mut set = ParamSet::from_files(name, files)?;
            for (target, text) in overrides {
                if *target == name {
                    set.apply_override(text)?;
                }
            }
            Ok(set)
        };
        for file in files {
            check_section_names(file.as_ref(), &node::ALL)?;
        }
        // The shared section is read through the plant's set: `/**` applies to every node.
        let plant = set_for(node::PLANT)?;
        let scenario = Scenario {
            simulation: extract_shared(&plant)?,
            vehicle: extract_own(&plant)?,
            road: extract_own(&set_for(node::ROAD)?)?,
            damper: extract_own(&set_for(node::DAMPER)?)?,
            controller: extract_own(&set_for(node::CONTROLLER)?)?,
        };
        scenario.check()?;
        Ok(scenario)
    }

    /// Checks that the blocks fit together.
    pub fn check(&self) -> Result<(), SimError> {
        if self.controller.actuator != self.damper.damper_type {
            return Err(SimError::Inconsistent(format!(
                "controller.actuator is `{}` but damper.damper_type is `{}`",
                self.controller.actuator.as_str(),
                self.damper.damper_type.as_str()
            )));
        }
        if self.damper.damper_type == DamperKind::Passive
            && self.controller.law != ControlLaw::Passive
        {
            return Err(SimError::Inconsistent(format!(
                "the `{}` controller needs an mrd or fd damper; the passive damper takes no command",
                self.controller.law.as_str()
            )));
        }
        Ok(())
    }

    /// Where the controller's own model of the plant (its `vsc` calibration and its
    /// command limits) differs from the damper and the car it drives, one line each.
    ///
    /// Not an error: a controller calibrated for another damper is a legitimate study of
    /// model mismatch. But a changed damper or car file without the matching controller
    /// keys silently mis-scales the control law, so front ends should show these.
    pub fn calibration_mismatches(&self) -> Vec<String> {
        let vsc = &self.controller.vsc;
        let mrd = &self.damper.mrd;
        let fd = &self.damper.fd;
        let fd_gain = fd.force_per_pa();
        let mut pairs = vec![(
            "controller.vsc.suspension_stiffness_n_per_m",
            vsc.suspension_stiffness_n_per_m,
            "quarter_car.suspension_stiffness_n_per_m",
            self.vehicle.suspension_stiffness_n_per_m,
        )];
        match self.damper.damper_type {
            DamperKind::Mrd => pairs.extend([
                (
                    "controller.vsc.mrd_force_n_at_0a",
                    vsc.mrd_force_n_at_0a,
                    "damper.mrd.hysteretic_force_n_at_0a",
                    mrd.hysteretic_force_n_at_0a,
                ),
                (
                    "controller.vsc.mrd_force_n_per_a",
                    vsc.mrd_force_n_per_a,
                    "damper.mrd.hysteretic_force_n_per_a",
                    mrd.hysteretic_force_n_per_a,
                ),
                (
                    "controller.vsc.mrd_viscous_n_s_per_m_at_0a",
                    vsc.mrd_viscous_n_s_per_m_at_0a,
                    "damper.mrd.viscous_damping_n_s_per_m_at_0a",
                    mrd.viscous_damping_n_s_per_m_at_0a,
                ),
                (
                    "controller.vsc.mrd_viscous_n_s_per_m_per_a",
                    vsc.mrd_viscous_n_s_per_m_per_a,
                    "damper.mrd.viscous_damping_n_s_per_m_per_a",
                    mrd.viscous_damping_n_s_per_m_per_a,
                ),
                (
                    "controller.max_current_a",
                    self.controller.max_current_a,
                    "damper.mrd.max_current_a",
                    mrd.max_current_a,
                ),
            ]),
            DamperKind::Fd => pairs.extend([
                (
                    "controller.vsc.fd_force_n_per_pa",
                    vsc.fd_force_n_per_pa,
                    "damper.fd friction_coefficient x pad_count x pad_piston_area_m2",
                    fd_gain,
                ),
                (
                    "controller.max_pressure_pa",
                    self.controller.max_pressure_pa,
                    "damper.fd.supply.pressure_pa",
                    fd.supply.pressure_pa,
                ),
            ]),
            DamperKind::Passive => {}
        }
        pairs
            .into_iter()
            .filter(|(_, a, _, b)| (a - b).abs() > 1e-3 * a.abs().max(b.abs()))
            .map(|(ka, a, kb, b)| {
                format!(
                    "{ka} = {a} but {kb} = {b}: the controller's model of the plant differs from it"
                )
            })
            .collect()
    }

    /// The exchange period h [s].
    pub fn period_s(&self) -> f64 {
        self.simulation.control_period_s
    }

    /// Simulated time of the run [s].
    pub fn duration_s(&self) -> f64 {
        self.simulation.duration_s
    }

    /// The number of exchange steps in the run.
    pub fn steps(&self) -> u64 {
        self.simulation.steps()
    }
}

/// The shared parameters from any node's set: only the keys of [`SHARED_KEYS`].
pub fn extract_shared(set: &ParamSet) -> Result<SimulationParams, ParamError> {
    set.only_keys(&SHARED_KEYS).extract()
}

/// A node's own parameters from its set, without the shared keys and the graph's.
pub fn extract_own<T: serde::de::DeserializeOwned + crate::params::Validate>(
    set: &ParamSet,
) -> Result<T, ParamError> {
    set.without_keys(&SHARED_KEYS)
        .without_prefix(GRAPH_PREFIX)
        .extract()
}

pub use crate::schedule::StepRecord;

/// What a run produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSummary {
    /// The indices after the settling time.
    pub indices: Indices,
    /// Exchange steps run.
    pub steps: u64,
    /// Commands whose kind did not fit the damper.
    pub mismatched_commands: u64,
}

/// The road samples of a scenario, generated once: many runs on the same road (an
/// optimiser's) can then share them through [`BlockSet::on_road`].
pub fn road_samples(scenario: &Scenario) -> std::sync::Arc<[RoadSample]> {
    let mut g = RoadGenerator::new(&scenario.road, scenario.period_s());
    (0..=scenario.steps()).map(|_| g.next_sample()).collect()
}

/// The scenario's blocks in the schedule's order, with the damper block as the actuator.
pub type BlockSet = Schedule<Damper>;

impl Schedule<Damper> {
    /// The blocks of `scenario`, at rest at t = 0, on its road generator.
    pub fn of(scenario: &Scenario) -> Result<Self, SimError> {
        let road = RoadBlock::Generator(RoadGenerator::new(&scenario.road, scenario.period_s()));
        schedule_with(scenario, road, Damper::new(&scenario.damper)?)
    }

    /// The blocks of `scenario` on road samples made earlier (`samples[k]` is step k), in
    /// place of the road block.
    pub fn on_road(
        scenario: &Scenario,
        samples: std::sync::Arc<[RoadSample]>,
    ) -> Result<Self, SimError> {
        if samples.is_empty() {
            return Err(SimError::Inconsistent("no road samples".into()));
        }
        schedule_with(
            scenario,
            RoadBlock::Samples(samples, 0),
            Damper::new(&scenario.damper)?,
        )
    }

    /// The damper block.
    pub fn damper(&self) -> &Damper {
        self.actuator()
    }
}

/// The schedule of `scenario` on `road` with `actuator` in the damper's place.
pub fn schedule_with<A: StepBlock<Input = ActuatorInput, Output = DamperOutput>>(
    scenario: &Scenario,
    road: RoadBlock,
    actuator: A,
) -> Result<Schedule<A>, SimError> {
    scenario.check()?;
    Ok(Schedule::new(
        road,
        PlantBlock::new(&scenario.vehicle, scenario.period_s()),
        Controller::new(&scenario.controller),
        actuator,
        Lag {
            steps: u64::from(scenario.simulation.command_delay_steps),
        },
        scenario.damper.damper_type,
        scenario.period_s(),
    ))
}

/// Runs the blocks over the scenario, handing every step's record to `observer`.
pub fn run_blocks(
    scenario: &Scenario,
    observer: impl FnMut(&StepRecord),
) -> Result<RunSummary, SimError> {
    scenario.check()?;
    run_block_set(scenario, BlockSet::of(scenario)?, observer)
}

/// [`run_blocks`] on road samples made earlier (see [`road_samples`]); they must cover
/// the run (steps + 1 samples, for the last step's rate).
pub fn run_blocks_on_road(
    scenario: &Scenario,
    samples: std::sync::Arc<[RoadSample]>,
    observer: impl FnMut(&StepRecord),
) -> Result<RunSummary, SimError> {
    scenario.check()?;
    let needed = scenario.steps() + 1;
    if (samples.len() as u64) < needed {
        return Err(SimError::Inconsistent(format!(
            "{} road samples for a run of {} steps (it needs {needed})",
            samples.len(),
            scenario.steps()
        )));
    }
    let blocks = BlockSet::on_road(scenario, samples)?;
    run_block_set(scenario, blocks, observer)
}

/// Runs blocks made by the caller (on a road of its own, with noise in the loop) over the
/// scenario, handing every step's record to `observer`.
pub fn run_block_set(
    scenario: &Scenario,
    mut blocks: BlockSet,
    mut observer: impl FnMut(&StepRecord),
) -> Result<RunSummary, SimError> {
    scenario.check()?;
    let mut acc = IndexAccumulator::new(
        scenario.simulation.settle_time_s,
        scenario.simulation.control_period_s,
    );
    let steps = scenario.steps();
    for _ in 0..steps {
        let Some(rec) = blocks.step() else {
            return Err(SimError::Inconsistent("the road samples ran out".into()));
        };
        check_finite(&rec)?;
        acc.add(&rec.state, &rec.damper);
        observer(&rec);
    }
    Ok(RunSummary {
        indices: acc.indices(),
        steps,
        mismatched_commands: blocks.damper().mismatched_commands(),
    })
}

fn check_finite(rec: &StepRecord) -> Result<(), SimError> {
    check_step_finite(&rec.state, Some(rec.damper.force_n))
}

/// The divergence check of one exchange step, the in-process runner's and the plant
/// node's alike: the first signal of the car state (in its fields' order), then (when
/// known) the damper force, that is NaN, infinite, or beyond its physical bound
/// ([`crate::signals::PHYSICAL_BOUNDS`], the bounds the graph's receivers apply to the
/// same values on the wire).
pub fn check_step_finite(state: &CarState, damper_force_n: Option<f64>) -> Result<(), SimError> {
    let checks = [
        ("sprung displacement", "m", state.sprung_displacement_m),
        ("sprung velocity", "m/s", state.sprung_velocity_m_s),
        ("unsprung displacement", "m", state.unsprung_displacement_m),
        ("unsprung velocity", "m/s", state.unsprung_velocity_m_s),
        (
            "sprung acceleration",
            "m/s^2",
            state.sprung_acceleration_m_s2,
        ),
        (
            "unsprung acceleration",
            "m/s^2",
            state.unsprung_acceleration_m_s2,
        ),
        ("suspension deflection", "m", state.suspension_deflection_m),
        ("suspension velocity", "m/s", state.suspension_velocity_m_s),
        ("tyre deflection", "m", state.tyre_deflection_m),
        ("damper force", "N", damper_force_n.unwrap_or(0.0)),
    ];
    for (what, unit, value) in checks {
        let bound = crate::signals::physical_bound(unit);
        if !(value.is_finite() && value.abs() <= bound) {
            return Err(SimError::Diverged {
                step: state.step,
                time_s: state.time_s,
                what,
                value,
                bound,
                unit,
            });
        }
    }
    Ok(())
}

/// The monolithic reference: plant and damper states in one RK4 integrator at the plant's
/// sub-step, the damper force evaluated on the exact stroke at every stage. The road and
/// the controller are the same as in [`run_blocks`] (the controller samples the state at
/// t_k and holds its command over the step), so the difference between the two is the
/// coupling error of exchanging values once per step.
pub fn run_monolithic(
    scenario: &Scenario,
    mut observer: impl FnMut(&StepRecord),
) -> Result<RunSummary, SimError> {
    scenario.check()?;
    let h = scenario.period_s();
    let mut road_gen = RoadGenerator::new(&scenario.road, h);
    let mut road = road_gen.next_sample();
    let plant = QuarterCar::at_rest_on(&scenario.vehicle, &road);
    let controller = Controller::new(&scenario.controller);
    if !scenario.damper.effects.is_empty() || !scenario.vehicle.effects.is_empty() {
        return Err(SimError::Inconsistent(format!(
            "the monolithic reference runs the nominal model only; these effects are on: {}",
            scenario
                .damper
                .effects
                .names()
                .into_iter()
                .chain(scenario.vehicle.effects.names())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    let model = DamperModel::new(&scenario.damper)?;
    let static_force = model.static_force_n();
    let mut plant_state = *plant.state();
    let mut damper_state = model.rest_state();
    let n = scenario.vehicle.integration_substeps.max(1);
    let dt = h / f64::from(n);
    let mut acc = IndexAccumulator::new(
        scenario.simulation.settle_time_s,
        scenario.simulation.control_period_s,
    );
    let steps = scenario.steps();
    let mut mismatched = 0;
    // The accelerations are reported as the plant block reports them: the mean over the
    // step that ended at t_k (instantaneous at rest before the first step).
    let mut accel = plant.accelerations(&plant_state, 0.0, road.z0_m, road.z0_rate_m_s);
    let mut command_line = LagLine::new(
        Lag {
            steps: u64::from(scenario.simulation.command_delay_steps),
        },
        DamperCommand::idle_for(scenario.damper.damper_type),
    );
    const P: usize = 4;
    const N: usize = P + STATES + 2;
    for k in 0..steps {
        let y_damper = damper_state;
        let state = car_state(&road, &plant_state, accel.0, accel.1);
        let command = controller.command(&state);
        let demand = model.demand(&command_line.pass(k, command));
        if demand.mismatched {
            mismatched += 1;
        }
        let mut y = [0.0; N];
        y[..P].copy_from_slice(&plant_state);
        y[P..P + STATES].copy_from_slice(&damper_state.to_array());
        for j in 0..n {
            let t0 = f64::from(j) * dt;
            y = rk4_step(&y, t0, dt, |tau, y| {
                let ys: [f64; P] = [y[0], y[1], y[2], y[3]];
                let yd = DamperState::from_slice(&y[P..P + STATES]);
                let (x, v) = (ys[0] - ys[2], ys[1] - ys[3]);
                // No effect runs here (refused above): the force law needs no acceleration.
                let e = model.evaluate(&yd, x, v, 0.0, demand.value, None);
                let z0 = road.z0_m + road.z0_rate_m_s * tau;
                let rp = plant.rates(&ys, e.force_n - static_force, z0, road.z0_rate_m_s);
                let rd = e.rates.to_array();
                let mut out = [0.0; N];
                out[..P].copy_from_slice(&rp);
                out[P..P + STATES].copy_from_slice(&rd);
                out[P + STATES] = e.force_n;
                out[P + STATES + 1] = e.power_w;
                out
            });
        }
        let before = plant_state;
        plant_state.copy_from_slice(&y[..P]);
        accel = mean_accelerations(&before, &plant_state, h);
        damper_state = DamperState::from_slice(&y[P..P + STATES]);
        let damper = model.output(
            road.step,
            road.time_s,
            &y_damper,
            y[P + STATES] / h,
            y[P + STATES + 1] / h,
        );
        let rec = StepRecord {
            road,
            state,
            // No sensor effect runs here: the stroke is the car state's.
            stroke: DamperStroke::of_state(&state),
            command,
            damper,
        };
        check_finite(&rec)?;
        acc.add(&rec.state, &rec.damper);
        observer(&rec);
        road = road_gen.next_sample();
    }
    Ok(RunSummary {
        indices: acc.indices(),
        steps,
        mismatched_commands: mismatched,
    })
}
