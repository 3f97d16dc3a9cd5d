//! Idealised actuators: the steps between a perfect force actuator and a real semi-active
//! damper, for the Table 2 ladder that finds where the semi-active gain is lost.
//!
//! Each [`Idealisation`] adds one limitation to the one before:
//! 1. [`Idealisation::ForceActuator`]: the force the law asks for, exactly, held over the
//!    exchange step (a force actuator without limits, lag or hysteresis);
//! 2. [`Idealisation::SemiActive`]: only where it is dissipative (F·ẋ ≥ 0), 0 elsewhere;
//! 3. [`Idealisation::ForceLimited`]: and within the damper's force range at this stroke
//!    velocity, between its least and its largest input (MRD: the Bingham force at 0 A
//!    and at i_max; FD: the Coulomb force at 0 and at the supply pressure);
//! 4. [`Idealisation::StaticLawWithDrive`]: the damper's static force law (Bingham or
//!    Coulomb, [`crate::characteristics`]) at its drive's output, the drive (the coil, or
//!    the spool and the hydraulics) running on the controller's current or pressure
//!    demand exactly as in the damper block.
//!
//! The next step, the damper's own force law with its Bouc-Wen pre-yield, is the damper
//! block itself ([`crate::damper`]), run by [`crate::runner`].
//!
//! The drive is not modelled twice: stage 4 steps the damper block's own model and reads
//! its coil current or actuator pressure; only the force law is replaced.

// Start-up errors carry parameter provenance; see params::loader.
#![allow(clippy::result_large_err)]

use std::sync::Arc;

use crate::characteristics::{bingham_dissipative_force_n, coulomb_force_n};
use crate::damper::{Damper, DamperError, StrokeExtrapolation};
use crate::indices::IndexAccumulator;
use crate::numerics::sign_or_zero;
use crate::params::{ControlLaw, DamperKind, DamperParams};
use crate::runner::{RunSummary, Scenario, SimError, check_step_finite, schedule_with};
use crate::schedule::RoadBlock;
use crate::signals::{CarState, DamperCommand, DamperOutput, DamperStroke, RoadSample};

/// How far an actuator is from a perfect force actuator (see the module's notes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Idealisation {
    /// The force asked for, exactly.
    ForceActuator,
    /// Only dissipative forces: 0 where F·ẋ < 0.
    SemiActive,
    /// Dissipative and within the damper's force range at the stroke velocity.
    ForceLimited,
    /// The damper's static force law at its drive's output.
    StaticLawWithDrive,
}

impl Idealisation {
    /// All stages, in the ladder's order.
    pub const ALL: [Idealisation; 4] = [
        Idealisation::ForceActuator,
        Idealisation::SemiActive,
        Idealisation::ForceLimited,
        Idealisation::StaticLawWithDrive,
    ];

    /// The name the JSON uses.
    pub fn name(self) -> &'static str {
        match self {
            Idealisation::ForceActuator => "force_actuator",
            Idealisation::SemiActive => "semi_active",
            Idealisation::ForceLimited => "force_limited",
            Idealisation::StaticLawWithDrive => "static_law_with_drive",
        }
    }

    /// Whether the stage depends on which damper it idealises (stages 1 and 2 do not).
    pub fn depends_on_damper(self) -> bool {
        self >= Idealisation::ForceLimited
    }
}

/// The damper's force range at stroke velocity v, signed as v: (least, largest) [N].
pub fn force_range_n(p: &DamperParams, v_m_s: f64) -> (f64, f64) {
    match p.damper_type {
        DamperKind::Mrd => (
            bingham_dissipative_force_n(&p.mrd, 0.0, v_m_s),
            bingham_dissipative_force_n(&p.mrd, p.mrd.max_current_a, v_m_s),
        ),
        DamperKind::Fd => (0.0, coulomb_force_n(&p.fd, p.fd.supply.pressure_pa, v_m_s)),
        DamperKind::Passive => {
            let f = p.passive.damping_n_s_per_m * v_m_s;
            (f, f)
        }
    }
}

/// The stroke velocity below which [`capacity_n`] is taken at this one instead [m/s]: the
/// top of the usual damper-dyno range, so that a damper near rest still has a capacity.
pub const CAPACITY_FLOOR_VELOCITY_M_S: f64 = 1.0;

/// The damper's capacity at stroke velocity v [N]: the magnitude of its force at its
/// largest input (the MRD at its maximum current, the FD at the supply pressure; the
/// passive damper's own force) at |v|, or at [`CAPACITY_FLOOR_VELOCITY_M_S`] if slower.
pub fn capacity_n(p: &DamperParams, v_m_s: f64) -> f64 {
    force_range_n(p, v_m_s.abs().max(CAPACITY_FLOOR_VELOCITY_M_S))
        .1
        .abs()
}

/// The force of `stage` for the force `asked` [N] at stroke velocity `v` [m/s] (stages 1-3;
/// stage 4's force comes from the drive's state).
pub fn shaped_force_n(stage: Idealisation, p: &DamperParams, asked: f64, v_m_s: f64) -> f64 {
    let dissipative = if asked * v_m_s < 0.0 || sign_or_zero(v_m_s) == 0.0 {
        0.0
    } else {
        asked
    };
    match stage {
        Idealisation::ForceActuator => asked,
        Idealisation::SemiActive => dissipative,
        Idealisation::ForceLimited | Idealisation::StaticLawWithDrive => {
            let (least, most) = force_range_n(p, v_m_s);
            // The range is signed as v; clamp the magnitude.
            let (lo, hi) = (least.abs(), most.abs());
            dissipative.abs().clamp(lo, hi) * sign_or_zero(v_m_s)
        }
    }
}

/// An idealised actuator in place of the damper block.
#[derive(Debug, Clone)]
pub struct IdealisedActuator {
    stage: Idealisation,
    params: DamperParams,
    /// The damper block, stepped for its drive's state (stage 4).
    drive: Damper,
}

impl IdealisedActuator {
    /// The actuator of `stage` for the damper of `p` (its force range and drive), or why
    /// the damper's effects cannot be combined.
    pub fn new(stage: Idealisation, p: &DamperParams) -> Result<Self, DamperError> {
        Ok(IdealisedActuator {
            stage,
            params: p.clone(),
            drive: Damper::new(p)?,
        })
    }

    /// The stage.
    pub fn stage(&self) -> Idealisation {
        self.stage
    }

    /// The drive's output in the damper block's state: coil current [A] or actuator
    /// pressure [Pa].
    fn drive_output(&self) -> f64 {
        let s = self.drive.state();
        match self.params.damper_type {
            DamperKind::Mrd => s.current_a,
            DamperKind::Fd => s.actuator_pressure_pa,
            DamperKind::Passive => 0.0,
        }
    }

    /// One exchange step over [t_k, t_k + h] on the damper's stroke: the force held over
    /// it, as the damper block's record (force, and for stage 4 the drive's state at t_k
    /// and its power).
    pub fn step(&mut self, stroke: &DamperStroke, cmd: &DamperCommand, h_s: f64) -> DamperOutput {
        let v = stroke.velocity_m_s;
        let mut out = DamperOutput {
            step: stroke.step,
            time_s: stroke.time_s,
            kind: self.params.damper_type,
            force_n: 0.0,
            static_force_n: 0.0,
            hysteresis_z: 0.0,
            current_a: 0.0,
            spool_position_m: 0.0,
            actuator_pressure_pa: 0.0,
            supply_pressure_pa: 0.0,
            drive_power_w: 0.0,
        };
        match self.stage {
            Idealisation::StaticLawWithDrive => {
                let start = self.drive_output();
                let record = self.drive.step(stroke, cmd, h_s);
                let end = self.drive_output();
                // The drive's mean output over the step (trapezoid) and the stroke
                // velocity at its middle, on the same stroke the damper block integrates.
                let output = 0.5 * (start + end);
                let (_, v_mid) = StrokeExtrapolation::from_stroke(stroke).at(0.5 * h_s);
                out.force_n = match self.params.damper_type {
                    DamperKind::Mrd => bingham_dissipative_force_n(&self.params.mrd, output, v_mid),
                    DamperKind::Fd => coulomb_force_n(&self.params.fd, output, v_mid),
                    DamperKind::Passive => self.params.passive.damping_n_s_per_m * v_mid,
                };
                out.current_a = record.current_a;
                out.spool_position_m = record.spool_position_m;
                out.actuator_pressure_pa = record.actuator_pressure_pa;
                out.supply_pressure_pa = record.supply_pressure_pa;
                out.drive_power_w = record.drive_power_w;
            }
            stage => out.force_n = shaped_force_n(stage, &self.params, cmd.desired_force_n, v),
        }
        out
    }
}

/// Runs the scenario's road, car and controller with the idealised actuator of `stage` in
/// place of the damper block, on road samples made earlier (see
/// [`crate::runner::road_samples`]), in the runner's order of blocks. The controller must
/// ask for a force (the crisp VSC or a classic law).
pub fn run_idealised_on_road(
    scenario: &Scenario,
    samples: Arc<[RoadSample]>,
    stage: Idealisation,
) -> Result<RunSummary, SimError> {
    run_idealised_with(scenario, samples, stage, |_, _, _| {})
}

/// [`run_idealised_on_road`], handing every step's car state, command and actuator
/// record to `observer`.
pub fn run_idealised_with(
    scenario: &Scenario,
    samples: Arc<[RoadSample]>,
    stage: Idealisation,
    mut observer: impl FnMut(&CarState, &DamperCommand, &DamperOutput),
) -> Result<RunSummary, SimError> {
    scenario.check()?;
    if matches!(
        scenario.controller.law,
        ControlLaw::Passive | ControlLaw::Fuzzy
    ) {
        return Err(SimError::Inconsistent(format!(
            "an idealised actuator needs a law that asks for a force; `{}` asks for an input",
            scenario.controller.law.as_str()
        )));
    }
    let steps = scenario.steps();
    if (samples.len() as u64) < steps + 1 {
        return Err(SimError::Inconsistent(format!(
            "{} road samples for a run of {steps} steps (it needs {})",
            samples.len(),
            steps + 1
        )));
    }
    let actuator = IdealisedActuator::new(stage, &scenario.damper)?;
    let mut schedule = schedule_with(scenario, RoadBlock::Samples(samples, 0), actuator)?;
    let mut acc = IndexAccumulator::new(
        scenario.simulation.settle_time_s,
        scenario.simulation.control_period_s,
    );
    for _ in 0..steps {
        let Some(rec) = schedule.step() else {
            return Err(SimError::Inconsistent("the road samples ran out".into()));
        };
        check_step_finite(&rec.state, Some(rec.damper.force_n))?;
        acc.add(&rec.state, &rec.damper);
        observer(&rec.state, &rec.command, &rec.damper);
    }
    Ok(RunSummary {
        indices: acc.indices(),
        steps,
        mismatched_commands: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::DamperParams;

    fn project() -> Scenario {
        Scenario::load(&crate::params::default_param_files(), &[])
            .expect("the project's parameters")
    }

    fn mrd() -> DamperParams {
        project().damper
    }

    #[test]
    fn the_capacity_is_the_largest_input_s_force_and_never_below_the_floor_velocity_s() {
        let p = mrd();
        let m = &p.mrd;
        let i = m.max_current_a;
        // Bingham at the maximum current: alpha(i) + c0(i) |v|.
        let at = |v: f64| {
            m.hysteretic_force_n_at_0a
                + m.hysteretic_force_n_per_a * i
                + (m.viscous_damping_n_s_per_m_at_0a + m.viscous_damping_n_s_per_m_per_a * i) * v
        };
        assert!((capacity_n(&p, 2.0) - at(2.0)).abs() < 1e-9);
        assert!((capacity_n(&p, -2.0) - at(2.0)).abs() < 1e-9);
        assert!((capacity_n(&p, 0.01) - at(1.0)).abs() < 1e-9);
        let mut passive = p.clone();
        passive.damper_type = DamperKind::Passive;
        passive.passive.damping_n_s_per_m = 1500.0;
        assert_eq!(capacity_n(&passive, 0.2), 1500.0);
        assert_eq!(capacity_n(&passive, -3.0), 4500.0);
    }

    #[test]
    fn a_force_actuator_gives_what_is_asked_whatever_its_sign() {
        let p = mrd();
        assert_eq!(
            shaped_force_n(Idealisation::ForceActuator, &p, -500.0, 0.2),
            -500.0
        );
        assert_eq!(
            shaped_force_n(Idealisation::ForceActuator, &p, 500.0, 0.2),
            500.0
        );
    }

    #[test]
    fn a_semi_active_actuator_gives_nothing_that_would_push() {
        let p = mrd();
        assert_eq!(
            shaped_force_n(Idealisation::SemiActive, &p, -500.0, 0.2),
            0.0
        );
        assert_eq!(
            shaped_force_n(Idealisation::SemiActive, &p, 500.0, -0.2),
            0.0
        );
        assert_eq!(
            shaped_force_n(Idealisation::SemiActive, &p, 500.0, 0.0),
            0.0
        );
        assert_eq!(
            shaped_force_n(Idealisation::SemiActive, &p, -500.0, -0.2),
            -500.0
        );
    }

    #[test]
    fn the_mrd_force_range_is_the_bingham_force_at_no_and_at_full_current() {
        let p = mrd();
        let m = &p.mrd;
        let v = 0.3;
        // z_max = (A/(β+γ))^(1/n) of the project's shape.
        let z_max = (m.bouc_wen.a_per_m / (m.bouc_wen.beta_per_m + m.bouc_wen.gamma_per_m))
            .powf(1.0 / m.bouc_wen.n);
        let least = m.hysteretic_force_n_at_0a * z_max + m.viscous_damping_n_s_per_m_at_0a * v;
        let i = m.max_current_a;
        let most = (m.hysteretic_force_n_at_0a + m.hysteretic_force_n_per_a * i) * z_max
            + (m.viscous_damping_n_s_per_m_at_0a + m.viscous_damping_n_s_per_m_per_a * i) * v;
        let (lo, hi) = force_range_n(&p, v);
        assert!((lo - least).abs() < 1e-9 && (hi - most).abs() < 1e-9);
        // A small demand is lifted to the least force, a large one cut to the largest,
        // both with the sign of v; a pushing demand is the least force.
        let f = |asked, v| shaped_force_n(Idealisation::ForceLimited, &p, asked, v);
        assert!((f(1.0, v) - least).abs() < 1e-9);
        assert!((f(1e6, v) - most).abs() < 1e-9);
        assert!((f(-1e6, -v) + most).abs() < 1e-9);
        assert!((f(-300.0, v) - least).abs() < 1e-9);
    }

    #[test]
    fn the_fd_force_range_starts_at_zero_and_ends_at_the_supply_pressure() {
        let mut p = mrd();
        p.damper_type = DamperKind::Fd;
        let bw = crate::bouc_wen::BoucWen::new(&p.fd.bouc_wen);
        let most = p.fd.force_per_pa() * p.fd.supply.pressure_pa * bw.bound();
        let (lo, hi) = force_range_n(&p, -0.1);
        assert_eq!(lo, 0.0);
        assert!((hi + most).abs() < 1e-9, "{hi} against −{most}");
    }

    #[test]
    fn the_static_law_reaches_the_commanded_force_once_the_coil_has_settled() {
        // A held current demand: after ten coil time constants the force of stage 4 is
        // the Bingham force at that current (e^-10 of the step left).
        let p = mrd();
        let mut a = IdealisedActuator::new(Idealisation::StaticLawWithDrive, &p).expect("valid");
        let state = CarState {
            step: 0,
            time_s: 0.0,
            sprung_displacement_m: 0.0,
            sprung_velocity_m_s: 0.0,
            unsprung_displacement_m: 0.0,
            unsprung_velocity_m_s: 0.0,
            sprung_acceleration_m_s2: 0.0,
            unsprung_acceleration_m_s2: 0.0,
            suspension_deflection_m: 0.0,
            suspension_velocity_m_s: 0.25,
            tyre_deflection_m: 0.0,
        };
        let cmd = DamperCommand {
            step: 0,
            time_s: 0.0,
            kind: crate::signals::CommandKind::Current,
            current_demand_a: 1.2,
            pressure_demand_pa: 0.0,
            desired_force_n: f64::NAN,
        };
        let h = 1e-3;
        let steps = (10.0 * p.mrd.coil_time_constant_s / h).round() as usize;
        let mut last = 0.0;
        let stroke = DamperStroke::of_state(&state);
        for _ in 0..steps {
            last = a.step(&stroke, &cmd, h).force_n;
        }
        let expected = bingham_dissipative_force_n(&p.mrd, 1.2, 0.25);
        assert!(
            (last - expected).abs() < 1e-3 * expected,
            "{last} against {expected}"
        );
    }

    #[test]
    fn an_input_law_is_refused() {
        let sc = project();
        assert_eq!(sc.controller.law, ControlLaw::Fuzzy);
        let road = crate::runner::road_samples(&sc);
        let e = run_idealised_on_road(&sc, road, Idealisation::ForceActuator)
            .expect_err("fuzzy asks for a current");
        assert!(e.to_string().contains("asks for an input"), "{e}");
    }
}
