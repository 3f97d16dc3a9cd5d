//! Each block of the model replayed open loop on the recorded inputs of that block, its
//! output set beside the recorded output:
//!
//! | block | inputs (recorded) | output compared |
//! |---|---|---|
//! | controller | car state | the command's demand |
//! | drive | commands | MRD coil current; FD actuator pressure and spool |
//! | damper | stroke (car state), drive output (current or pressure) | mean force over the step |
//! | plant | its state at t_k, the damper's force, the road | mean accelerations over the next step |
//!
//! The plant is restarted from the recorded state at every step (one-step prediction), so
//! that the undamped body mode of a plant driven by a recorded force cannot drift; its
//! sensors (a low-pass, a bias) run on through the restarts. A sensor delay is undone by
//! advancing the recorded car state before the replays ([`Series::with_state_advanced`]).
//! The damper and the drive run from rest over the whole record, since their states (the
//! Bouc-Wen z, the coil, a fade's energy) are not measured.

use dbw_physics::controller::Controller;
use dbw_physics::damper::{
    Damper, DamperLaw, DamperModel, LinearDrive, SimulatedDrive, StrokeExtrapolation,
    StrokeHermite, StrokeSource,
};
use dbw_physics::effects::Block;
use dbw_physics::params::{ControllerParams, VehicleParams};
use dbw_physics::quarter_car::QuarterCar;
use dbw_physics::signals::{CommandKind, DamperCommand};

use crate::series::Series;

/// One output channel of a replay: the recorded values and the model's, index by index
/// (NaN where either cannot be had).
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelReplay {
    /// The channel (`damper_state.force_n`, ...).
    pub name: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// Recorded.
    pub measured: Vec<f64>,
    /// Replayed.
    pub model: Vec<f64>,
}

/// A block's replay.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockReplay {
    /// The block.
    pub block: Block,
    /// Its output channels.
    pub channels: Vec<ChannelReplay>,
}

/// How the damper's stroke between two recorded samples is rebuilt.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StrokeFrom {
    /// The cubic through both samples' deflections and rates.
    Hermite,
    /// The recorded rate, linear between the samples, integrated from the first sample's
    /// deflection: the choice when the deflection sensor is the noisier (a Bouc-Wen law
    /// stiff before yield turns deflection noise into force).
    Velocity,
    /// The first sample's deflection, rate and relative acceleration extrapolated over the
    /// step, as the graph's damper node does it: what a run of the lockstep graph holds.
    Extrapolation,
}

impl StrokeFrom {
    /// Every way, in the order they are tried.
    pub const ALL: [StrokeFrom; 3] = [
        StrokeFrom::Hermite,
        StrokeFrom::Velocity,
        StrokeFrom::Extrapolation,
    ];

    /// A description for reports.
    pub fn describe(self) -> &'static str {
        match self {
            StrokeFrom::Hermite => "cubic through the deflections and rates at both ends",
            StrokeFrom::Velocity => "rate linear between the samples, integrated",
            StrokeFrom::Extrapolation => {
                "extrapolated from the first sample (deflection, rate, acceleration), as the graph's damper node does"
            }
        }
    }
}

/// x(τ) = x0 + v0 τ + (v1 − v0) τ²/(2h).
#[derive(Debug, Clone, Copy, PartialEq)]
struct StrokeVelocity {
    x0: f64,
    v0: f64,
    v1: f64,
    h_s: f64,
}

impl StrokeSource for StrokeVelocity {
    #[inline(always)]
    fn at(&self, tau: f64) -> (f64, f64) {
        let slope = (self.v1 - self.v0) / self.h_s;
        (
            self.x0 + self.v0 * tau + 0.5 * slope * tau * tau,
            self.v0 + slope * tau,
        )
    }

    #[inline(always)]
    fn acceleration(&self, _tau: f64) -> f64 {
        (self.v1 - self.v0) / self.h_s
    }
}

enum Stroke {
    Hermite(StrokeHermite),
    Velocity(StrokeVelocity),
    Extrapolation(StrokeExtrapolation),
}

impl StrokeSource for Stroke {
    #[inline(always)]
    fn at(&self, tau: f64) -> (f64, f64) {
        match self {
            Stroke::Hermite(s) => s.at(tau),
            Stroke::Velocity(s) => s.at(tau),
            Stroke::Extrapolation(s) => s.at(tau),
        }
    }

    #[inline(always)]
    fn acceleration(&self, tau: f64) -> f64 {
        match self {
            Stroke::Hermite(s) => s.acceleration(tau),
            Stroke::Velocity(s) => s.acceleration(tau),
            Stroke::Extrapolation(s) => s.acceleration(tau),
        }
    }
}

fn finite_or(v: f64, fallback: f64) -> f64 {
    if v.is_finite() { v } else { fallback }
}

fn stroke_at(s: &Series, i: usize, from: StrokeFrom) -> Stroke {
    let h = s.period_s;
    let x0 = finite_or(s.deflection[i], 0.0);
    let v0 = finite_or(s.deflection_rate[i], 0.0);
    let (x1, v1) = if i + 1 < s.len() {
        (
            finite_or(s.deflection[i + 1], x0 + v0 * h),
            finite_or(s.deflection_rate[i + 1], v0),
        )
    } else {
        (x0 + v0 * h, v0)
    };
    match from {
        StrokeFrom::Hermite => Stroke::Hermite(StrokeHermite {
            x0,
            v0,
            x1,
            v1,
            h_s: h,
        }),
        StrokeFrom::Velocity => Stroke::Velocity(StrokeVelocity { x0, v0, v1, h_s: h }),
        StrokeFrom::Extrapolation => Stroke::Extrapolation(StrokeExtrapolation {
            x_m: x0,
            v_m_s: v0,
            a_m_s2: finite_or(s.a1[i] - s.a2[i], 0.0),
        }),
    }
}

/// The controller on the recorded car states.
pub fn controller(s: &Series, params: &ControllerParams, until: usize) -> Option<BlockReplay> {
    let ctrl = Controller::new(params);
    let pressure = s
        .command_kind
        .iter()
        .flatten()
        .any(|k| *k == CommandKind::Pressure);
    let mut measured = Vec::with_capacity(s.len());
    let mut model = Vec::with_capacity(s.len());
    let mut any = false;
    for i in 0..s.len() {
        let st = s.state(i);
        let ok = i < until
            && st.suspension_deflection_m.is_finite()
            && st.suspension_velocity_m_s.is_finite();
        let recorded = if pressure {
            s.pressure_demand[i]
        } else {
            s.current_demand[i]
        };
        if ok && recorded.is_finite() {
            let c = ctrl.command(&st);
            model.push(if pressure {
                c.pressure_demand_pa
            } else {
                c.current_demand_a
            });
            measured.push(recorded);
            any = true;
        } else {
            model.push(f64::NAN);
            measured.push(f64::NAN);
        }
    }
    any.then(|| BlockReplay {
        block: Block::Controller,
        channels: vec![ChannelReplay {
            name: if pressure {
                "damper_command.pressure_demand_pa"
            } else {
                "damper_command.current_demand_a"
            },
            unit: if pressure { "Pa" } else { "A" },
            measured,
            model,
        }],
    })
}

fn idle_command(model: &DamperModel) -> DamperCommand {
    DamperCommand {
        kind: match model.law() {
            DamperLaw::Mrd(_) => CommandKind::Current,
            DamperLaw::Fd(_) => CommandKind::Pressure,
            DamperLaw::Passive { .. } => CommandKind::None,
        },
        ..Default::default()
    }
}

/// The drive (with its effects) on the recorded commands, from rest. None for a passive
/// damper or a run without commands.
pub fn drive(
    s: &Series,
    model: &DamperModel,
    substeps: u32,
    from: StrokeFrom,
    until: usize,
) -> Option<BlockReplay> {
    let fd = match model.law() {
        DamperLaw::Passive { .. } => return None,
        DamperLaw::Mrd(_) => false,
        DamperLaw::Fd(_) => true,
    };
    if s.command_kind.iter().all(Option::is_none) {
        return None;
    }
    let mut damper = Damper::from_model(*model, substeps);
    let mut last = idle_command(model);
    let n = s.len();
    let (mut a, mut b) = (vec![f64::NAN; n], vec![f64::NAN; n]);
    for i in 0..n.min(until) {
        if let Some(c) = s.command(i) {
            last = c;
        }
        let stroke = stroke_at(s, i, from);
        let out = damper.step_on_stroke(
            s.first_step + i as u64,
            s.time_s(i),
            &stroke,
            &last,
            s.period_s,
        );
        if fd {
            a[i] = out.actuator_pressure_pa;
            b[i] = out.spool_position_m;
        } else {
            a[i] = out.current_a;
        }
    }
    let channels = if fd {
        vec![
            ChannelReplay {
                name: "damper_state.actuator_pressure_pa",
                unit: "Pa",
                measured: s.pressure.clone(),
                model: a,
            },
            ChannelReplay {
                name: "damper_state.spool_position_m",
                unit: "m",
                measured: s.spool.clone(),
                model: b,
            },
        ]
    } else {
        vec![ChannelReplay {
            name: "damper_state.current_a",
            unit: "A",
            measured: s.current.clone(),
            model: a,
        }]
    };
    Some(BlockReplay {
        block: Block::Drive,
        channels,
    })
}

/// Whether the damper's drive output (coil current or actuator pressure) is recorded, so
/// that the damper's force law can be replayed apart from its drive.
pub fn drive_output_recorded(s: &Series, model: &DamperModel) -> bool {
    let ch = match model.law() {
        DamperLaw::Passive { .. } => return true,
        DamperLaw::Mrd(_) => &s.current,
        DamperLaw::Fd(_) => &s.pressure,
    };
    ch.iter().filter(|v| v.is_finite()).count() * 2 > ch.len()
}

/// The damper's force law on the recorded stroke and the recorded drive output (or, when
/// that is not recorded, on its own drive from the recorded commands), from rest. None
/// without a recorded force.
pub fn damper(
    s: &Series,
    model: &DamperModel,
    substeps: u32,
    from: StrokeFrom,
    until: usize,
) -> Option<BlockReplay> {
    if s.force.iter().all(|f| !f.is_finite()) {
        return None;
    }
    let drive_channel: Option<&Vec<f64>> = match model.law() {
        DamperLaw::Passive { .. } => None,
        DamperLaw::Mrd(_) => Some(&s.current),
        DamperLaw::Fd(_) => Some(&s.pressure),
    };
    let prescribe = drive_output_recorded(s, model);
    let mut damper = Damper::from_model(*model, substeps);
    let mut last = idle_command(model);
    let n = s.len();
    let mut out_force = vec![f64::NAN; n];
    let mut previous_drive = 0.0;
    for i in 0..n.min(until) {
        if let Some(c) = s.command(i) {
            last = c;
        }
        let stroke = stroke_at(s, i, from);
        let t = s.time_s(i);
        let k = s.first_step + i as u64;
        let rec = match (drive_channel, prescribe) {
            (Some(ch), true) => {
                let start = finite_or(ch[i], previous_drive);
                let end = if i + 1 < n {
                    finite_or(ch[i + 1], start)
                } else {
                    start
                };
                previous_drive = start;
                let d = LinearDrive {
                    start,
                    end,
                    h_s: s.period_s,
                };
                damper.step_with(k, t, &stroke, &last, &d, s.period_s)
            }
            _ => damper.step_with(k, t, &stroke, &last, &SimulatedDrive, s.period_s),
        };
        let valid = s.deflection[i].is_finite()
            && s.deflection_rate[i].is_finite()
            && (i + 1 >= n
                || (s.deflection[i + 1].is_finite() && s.deflection_rate[i + 1].is_finite()));
        if valid {
            out_force[i] = rec.force_n;
        }
    }
    Some(BlockReplay {
        block: Block::Damper,
        channels: vec![ChannelReplay {
            name: "damper_state.force_n",
            unit: "N",
            measured: s.force.clone(),
            model: out_force,
        }],
    })
}

/// The plant (with its plant and sensor effects, but not a sensor delay: the caller
/// advances the series instead) restarted from each recorded state, advanced one step
/// with the recorded force and road; its accelerations over the step set beside the
/// recorded ones of the next step. None without the states, the road or the force.
pub fn plant(
    s: &Series,
    vehicle: &VehicleParams,
    from: usize,
    until: usize,
) -> Option<BlockReplay> {
    let n = s.len();
    if n < 2 {
        return None;
    }
    let mut p = vehicle.clone();
    p.effects.state_delay = None;
    let first_road = (0..n).map(|i| s.road(i)).find(|r| r.z0_m.is_finite())?;
    if s.force.iter().all(|f| !f.is_finite()) || s.x1.iter().all(|x| !x.is_finite()) {
        return None;
    }
    let mut car = QuarterCar::at_rest_on(&p, &first_road);
    let mut a1 = vec![f64::NAN; n];
    let mut a2 = vec![f64::NAN; n];
    // One-step predictions need no history, except the accelerometer's low-pass: start a
    // second early so that it has forgotten its start.
    let lead = (1.0 / s.period_s).round() as usize;
    let start = if vehicle.effects.accel_lowpass.is_some() {
        from.saturating_sub(lead)
    } else {
        from.saturating_sub(1)
    };
    for i in start..(n - 1).min(until) {
        let road = s.road(i);
        let next = s.road(i + 1);
        let damper = s.applied_damper(i);
        let ok = road.z0_m.is_finite()
            && road.z0_rate_m_s.is_finite()
            && next.z0_m.is_finite()
            && s.tyre[i].is_finite()
            && s.deflection[i].is_finite()
            && s.v1[i].is_finite()
            && s.v2[i].is_finite()
            && damper.is_some();
        let Some(d) = damper.filter(|_| ok) else {
            continue;
        };
        // The tyre and the spring act on the measured deflections; the road is the
        // recorded one.
        let x2 = road.z0_m + s.tyre[i];
        let x1 = x2 + s.deflection[i];
        car.reinit_mechanics([x1, s.v1[i], x2, s.v2[i]]);
        car.advance(&road, &d, s.period_s);
        let o = car.output(&next);
        a1[i + 1] = o.sprung_acceleration_m_s2;
        a2[i + 1] = o.unsprung_acceleration_m_s2;
    }
    Some(BlockReplay {
        block: Block::Plant,
        channels: vec![
            ChannelReplay {
                name: "car_state.sprung_acceleration_m_s2",
                unit: "m/s^2",
                measured: s.a1.clone(),
                model: a1,
            },
            ChannelReplay {
                name: "car_state.unsprung_acceleration_m_s2",
                unit: "m/s^2",
                measured: s.a2.clone(),
                model: a2,
            },
        ],
    })
}
