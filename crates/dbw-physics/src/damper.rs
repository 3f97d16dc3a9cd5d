//! The damper block: passive, MRD (eq 1-2 with the solenoid lag) or FD (eq 3-4 with its
//! electro-hydraulic drive), with the unmodelled effects of [`crate::effects`] on its drive
//! and its force law, advanced over one exchange step on the values a message carries.
//!
//! This is the one damper model of the project: the in-process runner, the graph's damper
//! node, the bench fit ([`crate::stroke`]) and the diagnosis all step it. Its continuous
//! state is [`DamperState`]; [`DamperModel::evaluate`] gives the state's rates, the force
//! and the drive power at one instant, and [`DamperModel::advance`] integrates them over a
//! step on any stroke ([`StrokeSource`]), optionally with the drive's output prescribed
//! (a replay on a measured current or pressure, [`DriveOverride`]).

use crate::bouc_wen::BoucWen;
use crate::effects::{DamperEffects, SEAL_FRICTION_VELOCITY_M_S};
use crate::hydraulics::{self, NonlinearHydraulics};
use crate::numerics::rk4_step;
use crate::params::{
    BoucWenParams, DamperKind, DamperParams, FdDriveFidelity, FdParams, MrdParams,
};
use crate::signals::{CommandKind, DamperCommand, DamperOutput, DamperStroke};

/// The continuous state of a damper with its drive and its effects. Fields a damper does
/// not have stay at zero.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DamperState {
    /// Bouc-Wen z [-].
    pub z: f64,
    /// MRD coil current [A].
    pub current_a: f64,
    /// MRD, `coil_lag`: the extra lag's output, which is the coil's input [A].
    pub lagged_demand_a: f64,
    /// FD valve spool position [m].
    pub spool_m: f64,
    /// FD spool velocity [m/s].
    pub spool_rate_m_s: f64,
    /// FD actuator pressure P_A [Pa].
    pub actuator_pressure_pa: f64,
    /// FD supply pressure P_s [Pa] (the nonlinear drive's state).
    pub supply_pressure_pa: f64,
    /// `mount_compliance`: deflection δ of the series bush [m].
    pub bush_deflection_m: f64,
    /// `thermal_fade`: energy dissipated since t = 0 [J].
    pub dissipated_energy_j: f64,
    /// `backlash`: where the rod is in the band's slack, x − x_b (x_b the brake's own
    /// stroke) [m], within ± gap/2; at ± gap/2 the band is taut.
    pub slack_m: f64,
}

/// The number of continuous states in [`DamperState`].
pub const STATES: usize = 10;

impl DamperState {
    /// As an array, in field order.
    #[inline(always)]
    pub fn to_array(&self) -> [f64; STATES] {
        [
            self.z,
            self.current_a,
            self.lagged_demand_a,
            self.spool_m,
            self.spool_rate_m_s,
            self.actuator_pressure_pa,
            self.supply_pressure_pa,
            self.bush_deflection_m,
            self.dissipated_energy_j,
            self.slack_m,
        ]
    }

    /// From an array in field order (the first [`STATES`] entries).
    #[inline(always)]
    pub fn from_slice(y: &[f64]) -> DamperState {
        DamperState {
            z: y[0],
            current_a: y[1],
            lagged_demand_a: y[2],
            spool_m: y[3],
            spool_rate_m_s: y[4],
            actuator_pressure_pa: y[5],
            supply_pressure_pa: y[6],
            bush_deflection_m: y[7],
            dissipated_energy_j: y[8],
            slack_m: y[9],
        }
    }
}

/// The damper's stroke over a step: (x, ẋ) at τ after the step's start [m, m/s].
pub trait StrokeSource {
    /// Stroke and its rate at τ [s] into the step.
    fn at(&self, tau: f64) -> (f64, f64);

    /// The stroke's acceleration ẍ at τ [m/s²]: by default the central difference of the
    /// rate over a microsecond (exact for the polynomial strokes, which override it).
    fn acceleration(&self, tau: f64) -> f64 {
        let e = 1e-6;
        (self.at(tau + e).1 - self.at(tau - e).1) / (2.0 * e)
    }
}

/// The drive's output given from outside over a step (a measured coil current or actuator
/// pressure), in place of the drive's own dynamics.
pub trait DriveOverride {
    /// The prescribed output and its rate at τ into the step (MRD: current [A], [A/s];
    /// FD: actuator pressure [Pa], [Pa/s]); None to simulate the drive.
    fn at(&self, tau: f64) -> Option<(f64, f64)>;
}

/// No override: the drive is simulated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SimulatedDrive;

impl DriveOverride for SimulatedDrive {
    #[inline(always)]
    fn at(&self, _tau: f64) -> Option<(f64, f64)> {
        None
    }
}

/// A drive output that moves linearly from `start` to `end` over a step of `h_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearDrive {
    /// Output at the step's start.
    pub start: f64,
    /// Output at its end.
    pub end: f64,
    /// The step [s].
    pub h_s: f64,
}

impl DriveOverride for LinearDrive {
    #[inline(always)]
    fn at(&self, tau: f64) -> Option<(f64, f64)> {
        let rate = (self.end - self.start) / self.h_s;
        Some((self.start + rate * tau, rate))
    }
}

/// The current dependence of the MRD's Bouc-Wen shape (`bouc_wen_current`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct ShapeWithCurrent {
    a_per_m: f64,
    beta_fraction: f64,
    gamma_fraction: f64,
    n: f64,
    a_per_m_per_a: f64,
    n_per_a: f64,
}

impl ShapeWithCurrent {
    fn at(&self, i: f64) -> BoucWen {
        let a = (self.a_per_m + self.a_per_m_per_a * i).max(1e-6);
        BoucWen::new(&BoucWenParams {
            a_per_m: a,
            beta_per_m: self.beta_fraction * a,
            gamma_per_m: self.gamma_fraction * a,
            n: (self.n + self.n_per_a * i).max(1.0),
        })
    }
}

/// The MRD model of eq 1 with its coil, and its effects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MrdModel {
    alpha0: f64,
    alpha1: f64,
    c00: f64,
    c01: f64,
    k00: f64,
    k01: f64,
    f0: f64,
    bw: BoucWen,
    shape: BoucWenParams,
    inv_tau: f64,
    i_max: f64,
    supply_voltage: f64,
    extra_lag_inv_tau: Option<f64>,
    slew_a_per_s: Option<f64>,
    saturation_current_a: Option<f64>,
    current_exponent: Option<f64>,
    inner_dashpot: Option<(f64, f64)>,
    yield_saturation_current_a: Option<f64>,
    shape_with_current: Option<ShapeWithCurrent>,
}

impl MrdModel {
    /// The model with the given parameters and no effects.
    pub fn new(p: &MrdParams) -> Self {
        Self::with_effects(p, &DamperEffects::default())
    }

    /// The model with the effects of `fx` that act on the MRD.
    pub fn with_effects(p: &MrdParams, fx: &DamperEffects) -> Self {
        let shape = p.bouc_wen;
        MrdModel {
            alpha0: p.hysteretic_force_n_at_0a,
            alpha1: p.hysteretic_force_n_per_a,
            c00: p.viscous_damping_n_s_per_m_at_0a,
            c01: p.viscous_damping_n_s_per_m_per_a,
            k00: p.stiffness_n_per_m_at_0a,
            k01: p.stiffness_n_per_m_per_a,
            f0: p.gas_force_n,
            bw: BoucWen::new(&p.bouc_wen),
            inv_tau: 1.0 / p.coil_time_constant_s,
            i_max: p.max_current_a,
            supply_voltage: p.supply_voltage_v,
            extra_lag_inv_tau: fx.coil_lag.as_ref().map(|e| 1.0 / e.time_constant_s),
            slew_a_per_s: fx.coil_slew_limit.as_ref().map(|e| e.slew_a_per_s),
            saturation_current_a: fx
                .magnetic_saturation
                .as_ref()
                .map(|e| e.saturation_current_a),
            current_exponent: fx.current_exponent.as_ref().map(|e| e.exponent),
            inner_dashpot: fx
                .inner_dashpot
                .as_ref()
                .map(|e| (e.damping_n_s_per_m, e.damping_per_ampere_n_s_per_m_per_a)),
            yield_saturation_current_a: fx
                .yield_saturation
                .as_ref()
                .map(|e| e.saturation_current_a),
            shape_with_current: fx.bouc_wen_current.as_ref().map(|e| ShapeWithCurrent {
                a_per_m: shape.a_per_m,
                beta_fraction: shape.beta_per_m / shape.a_per_m,
                gamma_fraction: shape.gamma_per_m / shape.a_per_m,
                n: shape.n,
                a_per_m_per_a: e.a_per_m_per_a,
                n_per_a: e.n_per_a,
            }),
            shape,
        }
    }

    /// Eq 1 without effects: F = α(i)·z + c0(i)·ẋ + k0(i)·x + f0 [N].
    #[inline(always)]
    pub fn force(&self, x: f64, v: f64, z: f64, i: f64) -> f64 {
        (self.alpha0 + self.alpha1 * i) * z
            + (self.c00 + self.c01 * i) * v
            + (self.k00 + self.k01 * i) * x
            + self.f0
    }

    /// The Bouc-Wen law of this damper (at zero current when its shape depends on it).
    pub fn bouc_wen(&self) -> &BoucWen {
        &self.bw
    }

    /// The Bouc-Wen shape's parameters (at zero current).
    pub fn bouc_wen_params(&self) -> &BoucWenParams {
        &self.shape
    }

    /// The Bouc-Wen law at coil current `i`.
    #[inline(always)]
    pub fn bouc_wen_at(&self, i: f64) -> BoucWen {
        match &self.shape_with_current {
            None => self.bw,
            Some(s) => s.at(i),
        }
    }

    /// The gas force f0 [N].
    pub fn gas_force_n(&self) -> f64 {
        self.f0
    }

    /// The current demand as the driver delivers it: clipped to [0, i_max], 0 for NaN.
    pub fn clip_current(&self, demand_a: f64) -> f64 {
        if demand_a.is_finite() {
            demand_a.clamp(0.0, self.i_max)
        } else {
            0.0
        }
    }

    /// di/dt of the first-order coil [A/s] (without the slew limit).
    #[inline(always)]
    pub fn coil_rate(&self, i: f64, demand_a: f64) -> f64 {
        (demand_a - i) * self.inv_tau
    }

    /// Electrical power drawn from the supply at coil current i [W].
    #[inline(always)]
    pub fn power(&self, i: f64) -> f64 {
        self.supply_voltage * i.abs()
    }

    /// The current the yield force and viscous damping respond to (saturated, then shaped
    /// by `current_exponent`: i_r·(i/i_r)^p, i_r the rated current), at coil current i.
    #[inline(always)]
    fn field_current(&self, i: f64) -> f64 {
        let i_mag = match self.saturation_current_a {
            None => i,
            Some(is) => is * (i / is).tanh(),
        };
        match self.current_exponent {
            None => i_mag,
            Some(p) => self.i_max * (i_mag.max(0.0) / self.i_max).powf(p),
        }
    }

    /// `inner_dashpot`: c1(i) = c1a + c1b·i [N s/m] at coil current i (None without it).
    #[inline(always)]
    fn inner_damping(&self, i: f64) -> Option<f64> {
        self.inner_dashpot
            .map(|(c1a, c1b)| (c1a + c1b * i.max(0.0)).max(1e-9))
    }

    /// α, c0 and k0 at coil current i, before fade [N, N s/m, N/m].
    #[inline(always)]
    fn coefficients(&self, i: f64) -> (f64, f64, f64) {
        let i_mag = self.field_current(i);
        let alpha = match self.yield_saturation_current_a {
            None => self.alpha0 + self.alpha1 * i_mag,
            Some(is) => self.alpha0 + self.alpha1 * (is * (i_mag / is).tanh()),
        };
        (alpha, self.c00 + self.c01 * i_mag, self.k00 + self.k01 * i)
    }
}

/// The share of the gap over which a band with `backlash` takes up its slack.
pub const BACKLASH_TRANSITION: f64 = 0.05;

/// The FD model of eq 3 with its drive, and its effects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FdModel {
    force_per_pa: f64,
    alpha_offset_n: f64,
    bw: BoucWen,
    shape: BoucWenParams,
    fidelity: FdDriveFidelity,
    underlap: f64,
    supply_nominal: f64,
    pump_flow: f64,
    omega_n: f64,
    zeta: f64,
    inv_tau_hydraulic: f64,
    nonlinear: NonlinearHydraulics,
    stribeck: Option<(f64, f64)>,
    presliding_exponent: Option<f64>,
    /// `backlash`: half the band's slack [m].
    half_gap_m: Option<f64>,
}

impl FdModel {
    /// The model with the given parameters and no effects.
    pub fn new(p: &FdParams) -> Self {
        Self::with_effects(p, &DamperEffects::default())
    }

    /// The model with the effects of `fx` that act on the FD.
    pub fn with_effects(p: &FdParams, fx: &DamperEffects) -> Self {
        FdModel {
            force_per_pa: p.force_per_pa(),
            alpha_offset_n: 0.0,
            bw: BoucWen::new(&p.bouc_wen),
            shape: p.bouc_wen,
            fidelity: if fx.nonlinear_hydraulics_on() {
                FdDriveFidelity::Nonlinear
            } else {
                p.drive
            },
            underlap: p.valve.underlap_m,
            supply_nominal: p.supply.pressure_pa,
            pump_flow: p.supply.pump_flow_m3_per_s,
            omega_n: 2.0 * std::f64::consts::PI * p.valve.spool_natural_frequency_hz,
            zeta: p.valve.spool_damping_ratio,
            inv_tau_hydraulic: 1.0 / p.linearised.time_constant_s,
            nonlinear: NonlinearHydraulics::new(p),
            stribeck: fx
                .stribeck
                .as_ref()
                .map(|e| (e.static_ratio, e.velocity_m_s)),
            presliding_exponent: fx
                .presliding_stiffness
                .as_ref()
                .map(|e| e.pressure_exponent),
            half_gap_m: fx
                .backlash
                .as_ref()
                .map(|e| 0.5 * e.gap_m)
                .filter(|h| *h > 0.0),
        }
    }

    /// The same model with α(P) = gain·P + offset: a bench friction damper whose normal
    /// force is set by another drive input (a band tension in newtons, say) in place of
    /// the pads' pressure. The car's FD has gain = μ·pads·area and no offset.
    pub fn with_linear_alpha(mut self, gain: f64, offset_n: f64) -> Self {
        self.force_per_pa = gain;
        self.alpha_offset_n = offset_n;
        self
    }

    /// α(P_A) = μ·N_pads·A_pad·P_A: the sliding friction force at P_A [N].
    #[inline(always)]
    pub fn alpha(&self, pa: f64) -> f64 {
        let a = self.force_per_pa * pa.max(0.0);
        if self.alpha_offset_n != 0.0 {
            a + self.alpha_offset_n
        } else {
            a
        }
    }

    /// Friction force per pascal of actuator pressure [N/Pa].
    pub fn force_per_pa(&self) -> f64 {
        self.force_per_pa
    }

    /// The Bouc-Wen law of this damper (at the reference pressure).
    pub fn bouc_wen(&self) -> &BoucWen {
        &self.bw
    }

    /// The Bouc-Wen shape's parameters (at the reference pressure).
    pub fn bouc_wen_params(&self) -> &BoucWenParams {
        &self.shape
    }

    /// The Bouc-Wen law at actuator pressure `pa`.
    #[inline(always)]
    pub fn bouc_wen_at(&self, pa: f64) -> BoucWen {
        match self.presliding_exponent {
            None => self.bw,
            Some(q) => {
                let r = (pa / self.supply_nominal).max(0.01);
                let scale = r.powf(q);
                BoucWen::new(&BoucWenParams {
                    a_per_m: self.shape.a_per_m * scale,
                    beta_per_m: self.shape.beta_per_m * scale,
                    gamma_per_m: self.shape.gamma_per_m * scale,
                    n: self.shape.n,
                })
            }
        }
    }

    /// The spool position demanded for a pressure demand: the inverse of eq 9.
    pub fn spool_demand(&self, pressure_pa: f64) -> f64 {
        hydraulics::spool_for_pressure(pressure_pa, self.underlap, self.supply_nominal)
    }

    /// The valve underlap u [m].
    pub fn underlap_m(&self) -> f64 {
        self.underlap
    }

    /// The nominal supply pressure [Pa].
    pub fn supply_nominal_pa(&self) -> f64 {
        self.supply_nominal
    }

    /// The nonlinear hydraulics.
    pub fn nonlinear(&self) -> &NonlinearHydraulics {
        &self.nonlinear
    }

    /// The drive fidelity.
    pub fn fidelity(&self) -> FdDriveFidelity {
        self.fidelity
    }

    /// Rates of the drive states `[s, ṡ, P_A, P_s]` for spool demand `s_demand`.
    #[inline(always)]
    pub fn drive_rates(&self, s: f64, s_dot: f64, pa: f64, ps: f64, s_demand: f64) -> [f64; 4] {
        let s_ddot =
            self.omega_n * self.omega_n * (s_demand - s) - 2.0 * self.zeta * self.omega_n * s_dot;
        match self.fidelity {
            FdDriveFidelity::Linearised => {
                let target = hydraulics::static_pressure(s, self.underlap, self.supply_nominal);
                [s_dot, s_ddot, (target - pa) * self.inv_tau_hydraulic, 0.0]
            }
            FdDriveFidelity::Nonlinear => {
                let r = self.nonlinear.rates(s, pa, ps);
                [
                    s_dot,
                    s_ddot,
                    r.actuator_pressure_rate,
                    r.supply_pressure_rate,
                ]
            }
        }
    }

    /// Hydraulic power delivered by the fixed-displacement pump, P_s·Q_P [W].
    #[inline(always)]
    pub fn power(&self, ps: f64) -> f64 {
        ps * self.pump_flow
    }

    /// `backlash`: how taut the band is (0 slack, 1 taut), the rod at `slack` in the gap
    /// moving at `v` with the brake's pre-sliding state z. Taut at an end of the gap while
    /// the rod pushes outwards, or while it unloads the brake (z of the end's sign); slack
    /// otherwise, when the brake stands still and carries no force. The band takes up its
    /// slack over the last [`BACKLASH_TRANSITION`] of the gap (at least 10 µm), and lets go
    /// as z falls through the last 2 % of its range: a smooth switch, so that a fit's
    /// derivative in the gap is not lost between two integration sub-steps.
    #[inline(always)]
    fn band_tautness(&self, slack: f64, v: f64, z: f64) -> f64 {
        let Some(h) = self.half_gap_m else {
            return 1.0;
        };
        let eps = (BACKLASH_TRANSITION * 2.0 * h).max(1e-5);
        let near = |d: f64| ((d - (h - eps)) / eps).clamp(0.0, 1.0);
        let held = |zs: f64| if zs > 0.0 { (zs / 0.02).min(1.0) } else { 0.0 };
        let positive = near(slack) * if v > 0.0 { 1.0 } else { held(z) };
        let negative = near(-slack) * if v < 0.0 { 1.0 } else { held(-z) };
        positive.max(negative)
    }

    /// The Stribeck factor on α at sliding velocity u [-].
    #[inline(always)]
    fn stribeck_factor(&self, u: f64) -> f64 {
        match self.stribeck {
            None => 1.0,
            Some((r, vs)) => {
                let q = u / vs;
                1.0 + (r - 1.0) * (-q * q).exp()
            }
        }
    }
}

/// Which damper, with its force law and drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DamperLaw {
    /// F = c·ẋ.
    Passive {
        /// c [N s/m].
        damping_n_s_per_m: f64,
    },
    /// Eq 1-2 with the coil.
    Mrd(MrdModel),
    /// Eq 3-4 with the electro-hydraulic drive.
    Fd(FdModel),
}

/// How the series bush of `mount_compliance` is solved.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Mount {
    /// No bush.
    Rigid,
    /// The damper has a viscous part: δ is a state, and the damper's own velocity u solves
    /// k_b·δ = F_damper(x − δ, u, z, i) (monotonic in u).
    Viscous { stiffness_n_per_m: f64 },
    /// No viscous part (the FD): δ = F/k_b is algebraic and u follows from differentiating
    /// it, u·(k_b + α·Φ) = k_b·ẋ − α̇·z, with ż = u·Φ.
    Algebraic { stiffness_n_per_m: f64 },
}

/// Why a damper with these effects cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DamperError {
    /// Two effects that this model cannot combine.
    #[error("{0}")]
    Unsupported(String),
}

/// The damper's force law and drive with its effects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DamperModel {
    law: DamperLaw,
    mount: Mount,
    seal_friction_n: Option<f64>,
    rebound_ratio: Option<f64>,
    fade_energy_j: Option<f64>,
    command_delay_s: Option<f64>,
    /// `fluid_inertia`: the mass that moves with the stroke [kg].
    fluid_mass_kg: Option<f64>,
}

/// A command reduced to what the drive acts on during one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Demand {
    /// MRD: clipped current demand [A]; FD: spool position demand [m]; passive: 0.
    pub value: f64,
    /// Whether the command's kind did not fit this damper (it is then taken as zero).
    pub mismatched: bool,
}

/// What [`DamperModel::evaluate`] gives at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// d(state)/dt.
    pub rates: DamperState,
    /// The force through the damper's mounting [N].
    pub force_n: f64,
    /// The drive's power [W].
    pub power_w: f64,
    /// The damper's own stroke velocity [m/s] (ẋ without a bush).
    pub own_velocity_m_s: f64,
}

/// See [`DamperModel::linear_terms`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearTerms {
    columns: [f64; 7],
    count: usize,
    /// The part of the force not multiplied by a linear coefficient [N].
    pub rest: f64,
}

impl LinearTerms {
    /// The multiplier of each linear coefficient, in the law's order.
    pub fn columns(&self) -> &[f64] {
        &self.columns[..self.count]
    }
}

/// A piece of a step over which the drive's demand is constant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Start, from the step's start [s].
    pub from_s: f64,
    /// Length [s].
    pub length_s: f64,
    /// The demand (as [`Demand::value`]).
    pub demand: f64,
}

/// The result of [`DamperModel::advance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Advanced {
    /// The state at the step's end.
    pub state: DamperState,
    /// ∫F dt over the step [N s].
    pub force_integral: f64,
    /// ∫P dt over the step [J].
    pub power_integral: f64,
}

#[inline(always)]
fn viscous(c: f64, rebound: Option<f64>, u: f64) -> f64 {
    match rebound {
        Some(r) if u > 0.0 => c * r * u,
        _ => c * u,
    }
}

/// The viscous coefficient at velocity u: c, or c·rebound in extension.
#[inline(always)]
fn rebound_scaled(c: f64, rebound: Option<f64>, u: f64) -> f64 {
    match rebound {
        Some(r) if u > 0.0 => c * r,
        _ => c,
    }
}

#[inline(always)]
fn seal(force_n: Option<f64>, u: f64) -> f64 {
    match force_n {
        None => 0.0,
        Some(fc) => fc * (u / SEAL_FRICTION_VELOCITY_M_S).tanh(),
    }
}

impl DamperModel {
    /// The model selected by `damper_type`, with the effects of `p.effects`, or why those
    /// effects cannot be combined (parameters that passed validation always give one:
    /// validation asks this function).
    pub fn new(p: &DamperParams) -> Result<Self, DamperError> {
        let fx = &p.effects;
        let law = match p.damper_type {
            DamperKind::Passive => DamperLaw::Passive {
                damping_n_s_per_m: p.passive.damping_n_s_per_m,
            },
            DamperKind::Mrd => DamperLaw::Mrd(MrdModel::with_effects(&p.mrd, fx)),
            DamperKind::Fd => DamperLaw::Fd(FdModel::with_effects(&p.fd, fx)),
        };
        Self::from_law(law, fx)
    }

    /// The model of `law` with the force and drive effects of `fx` (those that act on every
    /// damper: the bush, seal friction, asymmetry, fade and the command delay).
    pub fn from_law(law: DamperLaw, fx: &DamperEffects) -> Result<Self, DamperError> {
        let mount = match (&fx.mount_compliance, &law) {
            (None, _) => Mount::Rigid,
            (Some(m), DamperLaw::Passive { damping_n_s_per_m }) => {
                if *damping_n_s_per_m <= 0.0 {
                    return Err(DamperError::Unsupported(
                        "mount_compliance on a passive damper without damping transmits no force"
                            .into(),
                    ));
                }
                Mount::Viscous {
                    stiffness_n_per_m: m.stiffness_n_per_m,
                }
            }
            (Some(m), DamperLaw::Mrd(mrd)) => {
                if mrd.c00 > 0.0 {
                    Mount::Viscous {
                        stiffness_n_per_m: m.stiffness_n_per_m,
                    }
                } else {
                    Mount::Algebraic {
                        stiffness_n_per_m: m.stiffness_n_per_m,
                    }
                }
            }
            (Some(m), DamperLaw::Fd(_)) => Mount::Algebraic {
                stiffness_n_per_m: m.stiffness_n_per_m,
            },
        };
        if matches!(mount, Mount::Algebraic { .. }) {
            let clash: Vec<&str> = [
                (fx.seal_friction.is_some(), "seal_friction"),
                (fx.thermal_fade.is_some(), "thermal_fade"),
                (fx.stribeck.is_some(), "stribeck"),
                (fx.asymmetric_damping.is_some(), "asymmetric_damping"),
                (fx.inner_dashpot.is_some(), "inner_dashpot"),
                (fx.backlash.is_some(), "backlash"),
            ]
            .into_iter()
            .filter_map(|(on, n)| on.then_some(n))
            .collect();
            if !clash.is_empty() {
                return Err(DamperError::Unsupported(format!(
                    "mount_compliance on a damper without a viscous part cannot be combined with {} (the bush's deflection is then algebraic and these make it depend on its own rate)",
                    clash.join(", ")
                )));
            }
        }
        Ok(DamperModel {
            law,
            mount,
            seal_friction_n: fx.seal_friction.as_ref().map(|e| e.force_n),
            rebound_ratio: fx.asymmetric_damping.as_ref().map(|e| e.rebound_ratio),
            fade_energy_j: fx.thermal_fade.as_ref().map(|e| e.fade_energy_j),
            command_delay_s: fx
                .command_delay
                .as_ref()
                .map(|e| e.delay_s)
                .filter(|d| *d > 0.0),
            fluid_mass_kg: fx.fluid_inertia.as_ref().map(|e| e.mass_kg),
        })
    }

    /// The force law and drive.
    pub fn law(&self) -> &DamperLaw {
        &self.law
    }

    /// Which damper.
    pub fn kind(&self) -> DamperKind {
        match self.law {
            DamperLaw::Passive { .. } => DamperKind::Passive,
            DamperLaw::Mrd(_) => DamperKind::Mrd,
            DamperLaw::Fd(_) => DamperKind::Fd,
        }
    }

    /// The command delay of `command_delay` [s] (None without it).
    pub fn command_delay_s(&self) -> Option<f64> {
        self.command_delay_s
    }

    /// The bush stiffness of `mount_compliance` [N/m] (None without it).
    pub fn mount_stiffness_n_per_m(&self) -> Option<f64> {
        match self.mount {
            Mount::Rigid => None,
            Mount::Viscous { stiffness_n_per_m } | Mount::Algebraic { stiffness_n_per_m } => {
                Some(stiffness_n_per_m)
            }
        }
    }

    /// The state at rest: z = 0, no current, FD spool at −u with no actuator pressure and
    /// the supply at its nominal pressure. A bush's deflection is counted from its static
    /// value (where it carries the static force), so it is 0 at rest too.
    pub fn rest_state(&self) -> DamperState {
        match &self.law {
            DamperLaw::Passive { .. } | DamperLaw::Mrd(_) => DamperState::default(),
            DamperLaw::Fd(fd) => DamperState {
                spool_m: -fd.underlap,
                supply_pressure_pa: fd.supply_nominal,
                ..DamperState::default()
            },
        }
    }

    /// The force balanced at static equilibrium [N].
    pub fn static_force_n(&self) -> f64 {
        match &self.law {
            DamperLaw::Mrd(m) => m.f0,
            _ => 0.0,
        }
    }

    /// The demand the drive holds before any command (a zero command).
    pub fn idle_demand(&self) -> f64 {
        match &self.law {
            DamperLaw::Fd(fd) => fd.spool_demand(0.0),
            _ => 0.0,
        }
    }

    /// What the drive acts on for `cmd`. A command of another kind counts as zero.
    pub fn demand(&self, cmd: &DamperCommand) -> Demand {
        match (&self.law, cmd.kind) {
            (DamperLaw::Passive { .. }, CommandKind::None) => Demand {
                value: 0.0,
                mismatched: false,
            },
            (DamperLaw::Passive { .. }, _) => Demand {
                value: 0.0,
                mismatched: true,
            },
            (DamperLaw::Mrd(m), CommandKind::Current) => Demand {
                value: m.clip_current(cmd.current_demand_a),
                mismatched: false,
            },
            (DamperLaw::Mrd(_), _) => Demand {
                value: 0.0,
                mismatched: true,
            },
            (DamperLaw::Fd(fd), CommandKind::Pressure) => Demand {
                value: fd.spool_demand(cmd.pressure_demand_pa),
                mismatched: false,
            },
            (DamperLaw::Fd(fd), _) => Demand {
                value: fd.spool_demand(0.0),
                mismatched: true,
            },
        }
    }

    /// The force at state `s` for stroke x [m], velocity v [m/s] and acceleration a
    /// [m/s²] [N] (drive simulated).
    #[inline(always)]
    pub fn force_at(&self, s: &DamperState, x: f64, v: f64, a: f64) -> f64 {
        self.evaluate(s, x, v, a, 0.0, None).force_n
    }

    /// The drive power at state `s` [W].
    #[inline(always)]
    pub fn power(&self, s: &DamperState) -> f64 {
        match &self.law {
            DamperLaw::Passive { .. } => 0.0,
            DamperLaw::Mrd(m) => m.power(s.current_a),
            DamperLaw::Fd(fd) => match fd.fidelity {
                FdDriveFidelity::Linearised => fd.power(fd.supply_nominal),
                FdDriveFidelity::Nonlinear => fd.power(s.supply_pressure_pa),
            },
        }
    }

    /// Rates, force and power at state `s`, stroke x [m], stroke velocity v [m/s], stroke
    /// acceleration a [m/s²], drive demand `demand` (as [`Demand::value`]) and, when
    /// `prescribed` is given, the drive's output and its rate in place of the drive's own
    /// state (current [A] for the MRD, actuator pressure [Pa] for the FD).
    #[inline(always)]
    pub fn evaluate(
        &self,
        s: &DamperState,
        x: f64,
        v: f64,
        a: f64,
        demand: f64,
        prescribed: Option<(f64, f64)>,
    ) -> Evaluation {
        let mut r = DamperState::default();
        let fade = match self.fade_energy_j {
            None => 1.0,
            Some(ef) => (-s.dissipated_energy_j / ef).exp(),
        };
        // The damper's own force law as (α, bw, c, k, f0, α̇) at this instant.
        let mut inner: Option<f64> = None;
        let (alpha, bw, c, k, f0, alpha_rate, power) = match &self.law {
            DamperLaw::Passive { damping_n_s_per_m } => {
                (0.0, None, *damping_n_s_per_m, 0.0, 0.0, 0.0, 0.0)
            }
            DamperLaw::Mrd(m) => {
                let (i, i_rate) = match prescribed {
                    Some(p) => p,
                    None => {
                        let input = match m.extra_lag_inv_tau {
                            None => demand,
                            Some(inv) => {
                                r.lagged_demand_a = (demand - s.lagged_demand_a) * inv;
                                s.lagged_demand_a
                            }
                        };
                        let di = m.coil_rate(s.current_a, input);
                        r.current_a = match m.slew_a_per_s {
                            None => di,
                            Some(sl) => di.clamp(-sl, sl),
                        };
                        (s.current_a, r.current_a)
                    }
                };
                let (alpha, c, k) = m.coefficients(i);
                inner = m.inner_damping(i);
                // α̇ matters only to the algebraic bush (an MRD without a viscous part).
                let alpha_rate = match self.mount {
                    Mount::Algebraic { .. } => {
                        let e = 1e-6;
                        (m.coefficients(i + e).0 - m.coefficients(i - e).0) / (2.0 * e) * i_rate
                    }
                    _ => 0.0,
                };
                (
                    alpha,
                    Some(m.bouc_wen_at(i)),
                    c,
                    k,
                    m.f0,
                    alpha_rate,
                    m.power(i),
                )
            }
            DamperLaw::Fd(fd) => {
                let (pa, pa_rate) = match prescribed {
                    Some(p) => p,
                    None => {
                        let d = fd.drive_rates(
                            s.spool_m,
                            s.spool_rate_m_s,
                            s.actuator_pressure_pa,
                            s.supply_pressure_pa,
                            demand,
                        );
                        r.spool_m = d[0];
                        r.spool_rate_m_s = d[1];
                        r.actuator_pressure_pa = d[2];
                        r.supply_pressure_pa = d[3];
                        (s.actuator_pressure_pa, d[2])
                    }
                };
                let alpha_rate = if pa > 0.0 {
                    fd.force_per_pa * pa_rate
                } else {
                    0.0
                };
                let power = match fd.fidelity {
                    FdDriveFidelity::Linearised => fd.power(fd.supply_nominal),
                    FdDriveFidelity::Nonlinear => fd.power(s.supply_pressure_pa),
                };
                (
                    fd.alpha(pa),
                    Some(fd.bouc_wen_at(pa)),
                    0.0,
                    0.0,
                    0.0,
                    alpha_rate,
                    power,
                )
            }
        };
        let (alpha, c) = if self.fade_energy_j.is_some() {
            (alpha * fade, c * fade)
        } else {
            (alpha, c)
        };
        let stribeck = |u: f64| match &self.law {
            DamperLaw::Fd(fd) => fd.stribeck_factor(u),
            _ => 1.0,
        };
        let (force, u, x_own) = match self.mount {
            Mount::Rigid => match inner {
                None => {
                    // The brake strokes with the rod, but not while the band is slack.
                    let v_brake = match &self.law {
                        DamperLaw::Fd(fd) if fd.half_gap_m.is_some() => {
                            let v_brake = v * fd.band_tautness(s.slack_m, v, s.z);
                            r.slack_m = v - v_brake;
                            v_brake
                        }
                        _ => v,
                    };
                    let hyst = match &bw {
                        Some(b) => {
                            r.z = b.rate(s.z, v_brake);
                            alpha * stribeck(v) * s.z
                        }
                        None => 0.0,
                    };
                    let f = hyst + viscous(c, self.rebound_ratio, v) + k * x + f0;
                    let f = match self.seal_friction_n {
                        None => f,
                        Some(_) => f + seal(self.seal_friction_n, v),
                    };
                    (f, v, x)
                }
                Some(c1) => {
                    // Spencer et al. (1997): the Bouc-Wen element and the dashpot c0 act on
                    // an inner stroke y that the dashpot c1 joins to the body, so
                    // c1·ẏ = α·z + c0·(ẋ − ẏ): the element strokes at w = ẋ − ẏ and the
                    // force through it is c1·ẏ.
                    let c0 = rebound_scaled(c, self.rebound_ratio, v);
                    let w = (c1 * v - alpha * s.z) / (c0 + c1);
                    if let Some(b) = &bw {
                        r.z = b.rate(s.z, w);
                    }
                    let f = c1 * (alpha * s.z + c0 * v) / (c0 + c1) + k * x + f0;
                    (f + seal(self.seal_friction_n, v), v, x)
                }
            },
            Mount::Viscous { stiffness_n_per_m } => {
                // δ counts from the bush's static deflection, so the force through it is
                // f0 + k_b·δ and the damper's own stroke x − δ (both from static
                // equilibrium): f0 cancels from the balance.
                let delta = s.bush_deflection_m;
                let x_own = x - delta;
                // With an inner dashpot the damper's force is still linear in its own
                // velocity u: α·z and c0 scaled by c1/(c0 + c1), the element stroking at
                // (c1·u − α·z)/(c0 + c1).
                let (alpha_u, c_u) = match inner {
                    None => (alpha, c),
                    Some(c1) => (alpha * c1 / (c + c1), c * c1 / (c + c1)),
                };
                let target = stiffness_n_per_m * delta - (alpha_u * s.z + k * x_own);
                let u = solve_own_velocity(c_u, self.rebound_ratio, self.seal_friction_n, target);
                r.bush_deflection_m = v - u;
                if let Some(b) = &bw {
                    let w = match inner {
                        None => u,
                        Some(c1) => {
                            let c0 = rebound_scaled(c, self.rebound_ratio, u);
                            (c1 * u - alpha * s.z) / (c0 + c1)
                        }
                    };
                    r.z = b.rate(s.z, w);
                }
                (f0 + stiffness_n_per_m * delta, u, x_own)
            }
            Mount::Algebraic { stiffness_n_per_m } => {
                // f0 + k_b δ = α z + k0 (x − δ) + f0 gives δ; differentiating it,
                // u (k_b + k0 + α Φ) = k_b ẋ − α̇ z with ż = u Φ.
                let b = bw.unwrap_or(BoucWen::new(&BoucWenParams {
                    a_per_m: 1.0,
                    beta_per_m: 0.0,
                    gamma_per_m: 1.0,
                    n: 1.0,
                }));
                let delta = (alpha * s.z + k * x) / (stiffness_n_per_m + k);
                let numerator = stiffness_n_per_m * v - alpha_rate * s.z;
                let phi = b.slope(s.z, numerator);
                let denominator = (stiffness_n_per_m + k + alpha * phi).max(stiffness_n_per_m);
                let u = numerator / denominator;
                r.z = b.rate(s.z, u);
                (f0 + stiffness_n_per_m * delta, u, x - delta)
            }
        };
        if self.fade_energy_j.is_some() {
            // The work done on the dissipative parts: all but the elastic and gas forces.
            r.dissipated_energy_j = (force - k * x_own - f0) * u;
        }
        // `fluid_inertia`: the fluid and rod moved with the stroke (conservative: no part
        // of the fade's energy).
        let force = match self.fluid_mass_kg {
            None => force,
            Some(m) => force + m * a,
        };
        Evaluation {
            rates: r,
            force_n: force,
            power_w: power,
            own_velocity_m_s: u,
        }
    }

    /// The damper's force at one instant split into the coefficients of its law that it is
    /// linear in, and the rest: F = Σ θ_j·columns[j] + rest, at stroke x [m], stroke
    /// velocity v [m/s], stroke acceleration a [m/s²], Bouc-Wen z and drive output `drive` (MRD current [A], FD actuator
    /// pressure [Pa] or whatever its α is linear in). θ is, for the MRD, (α0, α1, c00, c01,
    /// k00, k01, f0); for the FD, (gain, offset) of α = gain·P + offset. None where the
    /// force is not linear in them (a series bush, a fade, the passive damper).
    ///
    /// The same equations as [`DamperModel::evaluate`]'s rigid mount, term by term (a test
    /// checks that the two agree): a fit solves θ by least squares from these.
    pub fn linear_terms(&self, x: f64, v: f64, a: f64, z: f64, drive: f64) -> Option<LinearTerms> {
        if !matches!(self.mount, Mount::Rigid) || self.fade_energy_j.is_some() {
            return None;
        }
        let rest = seal(self.seal_friction_n, v) + self.fluid_mass_kg.map_or(0.0, |m| m * a);
        match &self.law {
            DamperLaw::Passive { .. } => None,
            // In series with an inner dashpot the element's force is not linear in α, c0.
            DamperLaw::Mrd(m) if m.inner_dashpot.is_some() => None,
            DamperLaw::Mrd(m) => {
                let i = drive;
                let i_mag = m.field_current(i);
                let i_alpha = match m.yield_saturation_current_a {
                    None => i_mag,
                    Some(is) => is * (i_mag / is).tanh(),
                };
                let v_eff = viscous(1.0, self.rebound_ratio, v);
                Some(LinearTerms {
                    columns: [z, i_alpha * z, v_eff, i_mag * v_eff, x, i * x, 1.0],
                    count: 7,
                    rest,
                })
            }
            DamperLaw::Fd(fd) => {
                let zs = z * fd.stribeck_factor(v);
                Some(LinearTerms {
                    columns: [drive.max(0.0) * zs, zs, 0.0, 0.0, 0.0, 0.0, 0.0],
                    count: 2,
                    rest,
                })
            }
        }
    }

    /// The largest rate of the bush's deflection dynamics at state `s` [1/s] (0 without a
    /// viscous bush): (k_b + k0 + α·Φ_max)/c, which an explicit integrator must resolve.
    pub fn mount_stiffness_rate(&self, s: &DamperState) -> f64 {
        self.mount_stiffness_rate_at(s, None)
    }

    /// As [`DamperModel::mount_stiffness_rate`], over a step in which the MRD's current
    /// stays at or below `current_a` (the coil's reach over the step: the larger of its
    /// current and its demand, or a prescribed current); None takes the coil's maximum.
    pub fn mount_stiffness_rate_at(&self, s: &DamperState, current_a: Option<f64>) -> f64 {
        let Mount::Viscous { stiffness_n_per_m } = self.mount else {
            return 0.0;
        };
        let fade = match self.fade_energy_j {
            None => 1.0,
            Some(ef) => (-s.dissipated_energy_j / ef).exp(),
        };
        let (alpha, c, k, shape_slope) = match &self.law {
            DamperLaw::Passive { damping_n_s_per_m } => (0.0, *damping_n_s_per_m, 0.0, 0.0),
            DamperLaw::Mrd(m) => {
                // The largest yield force the current reaches over the step, over the
                // smallest viscous slope (at the lowest current it can have then); an
                // inner dashpot in series lowers that slope to c0·c1/(c0 + c1).
                let top = current_a.map_or(m.i_max, |i| i.abs().min(m.i_max));
                let low = s.current_a.abs().min(top);
                let (a, _, k) = m.coefficients(top);
                let (_, c0, _) = m.coefficients(low);
                let c0 = match m.inner_damping(low) {
                    None => c0,
                    Some(c1) => c0 * c1 / (c0 + c1),
                };
                (a, c0, k, m.bouc_wen_at(s.current_a).max_slope())
            }
            DamperLaw::Fd(_) => return 0.0,
        };
        let c_min = c * fade * self.rebound_ratio.map_or(1.0, |r| r.min(1.0));
        (stiffness_n_per_m + k.abs() + alpha.abs() * fade * shape_slope) / c_min.max(1e-9)
    }

    /// The bound on |∂ż/∂z| of the hysteresis (Bouc-Wen) per metre of stroke, at the state
    /// `s` with stroke velocities from `v0` to `v1` [1/m] (0 for the passive damper): ż
    /// relaxes at this times |v|, the stiffest rate an explicit integrator of the damper
    /// must resolve.
    pub fn hysteresis_stiffness_per_m(&self, s: &DamperState, v0: f64, v1: f64) -> f64 {
        let bw = match &self.law {
            DamperLaw::Mrd(m) => m.bouc_wen_at(s.current_a),
            DamperLaw::Fd(fd) => fd.bouc_wen_at(s.actuator_pressure_pa),
            DamperLaw::Passive { .. } => return 0.0,
        };
        bw.stroke_stiffness(s.z, v0)
            .max(bw.stroke_stiffness(s.z, v1))
            .max(bw.a_per_m())
    }

    /// The rate at which an inner dashpot lets z relax with the stroke at rest [1/s] (0
    /// without one): ż = Φ·w with w = −α·z/(c0 + c1), so |∂ż/∂z| ≤ Φ_max·α/(c0 + c1), the
    /// largest over the coil's current now and at its maximum.
    pub fn relaxation_rate_per_s(&self, s: &DamperState) -> f64 {
        let DamperLaw::Mrd(m) = &self.law else {
            return 0.0;
        };
        if m.inner_dashpot.is_none() {
            return 0.0;
        }
        let slope = m.bouc_wen_at(s.current_a).max_slope();
        [s.current_a.abs().min(m.i_max), m.i_max]
            .into_iter()
            .map(|i| {
                let (a, c0, _) = m.coefficients(i);
                let c1 = m.inner_damping(i).unwrap_or(f64::INFINITY);
                slope * a.abs() / (c0 + c1).max(1e-9)
            })
            .fold(0.0, f64::max)
    }

    /// The output fields that describe the state `s` (force and power are the caller's).
    fn describe(&self, s: &DamperState) -> (f64, f64, f64, f64, f64) {
        match &self.law {
            DamperLaw::Passive { .. } => (0.0, 0.0, 0.0, 0.0, 0.0),
            DamperLaw::Mrd(_) => (s.z, s.current_a, 0.0, 0.0, 0.0),
            DamperLaw::Fd(fd) => {
                let ps = match fd.fidelity {
                    FdDriveFidelity::Linearised => fd.supply_nominal,
                    FdDriveFidelity::Nonlinear => s.supply_pressure_pa,
                };
                (s.z, 0.0, s.spool_m, s.actuator_pressure_pa, ps)
            }
        }
    }

    /// The output record for state `s` with the step's mean force and power.
    pub fn output(
        &self,
        step: u64,
        time_s: f64,
        s: &DamperState,
        mean_force_n: f64,
        mean_power_w: f64,
    ) -> DamperOutput {
        let (z, i, sp, pa, ps) = self.describe(s);
        DamperOutput {
            step,
            time_s,
            kind: self.kind(),
            force_n: mean_force_n,
            static_force_n: self.static_force_n(),
            hysteresis_z: z,
            current_a: i,
            spool_position_m: sp,
            actuator_pressure_pa: pa,
            supply_pressure_pa: ps,
            drive_power_w: mean_power_w,
        }
    }

    /// Integrates over the segments of one step (contiguous, from τ = 0) with RK4, in
    /// `substeps` sub-steps over the whole step (shared among the segments by length, at
    /// least one each), on `stroke`, with the drive's output from `prescribed` when it
    /// gives one. A prescribed output also replaces the drive's state at the step's end.
    pub fn advance<S: StrokeSource, P: DriveOverride>(
        &self,
        start: &DamperState,
        segments: &[Segment],
        stroke: &S,
        prescribed: &P,
        substeps: u32,
    ) -> Advanced {
        let total: f64 = segments.iter().map(|s| s.length_s).sum();
        // Slots STATES and STATES + 1 integrate force and power, so that the step's means
        // use the same quadrature as the states.
        let mut y = [0.0; STATES + 2];
        y[..STATES].copy_from_slice(&start.to_array());
        for seg in segments {
            let n = if segments.len() == 1 {
                substeps.max(1)
            } else {
                ((f64::from(substeps) * seg.length_s / total).round() as u32).max(1)
            };
            let dt = seg.length_s / f64::from(n);
            for j in 0..n {
                let t0 = if segments.len() == 1 {
                    f64::from(j) * dt
                } else {
                    seg.from_s + f64::from(j) * dt
                };
                y = rk4_step(&y, t0, dt, |tau, y| {
                    let (x, v) = stroke.at(tau);
                    let a = stroke.acceleration(tau);
                    let s = DamperState::from_slice(y);
                    let e = self.evaluate(&s, x, v, a, seg.demand, prescribed.at(tau));
                    let r = e.rates.to_array();
                    [
                        r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[9], e.force_n,
                        e.power_w,
                    ]
                });
            }
        }
        let mut state = DamperState::from_slice(&y);
        if let Some((value, _)) = prescribed.at(total) {
            match self.law {
                DamperLaw::Mrd(_) => state.current_a = value,
                DamperLaw::Fd(_) => state.actuator_pressure_pa = value,
                DamperLaw::Passive { .. } => {}
            }
        }
        Advanced {
            state,
            force_integral: y[STATES],
            power_integral: y[STATES + 1],
        }
    }
}

/// The damper's own stroke velocity u that solves c(u)·u + F_c·tanh(u/v_s) = target,
/// c(u) = c·rebound for u > 0: the left side increases strictly with u, so the root is
/// unique; Newton's method from the viscous root, kept inside a bracket.
#[inline]
fn solve_own_velocity(c: f64, rebound: Option<f64>, seal_n: Option<f64>, target: f64) -> f64 {
    let c_of = |u: f64| match rebound {
        Some(r) if u > 0.0 => c * r,
        _ => c,
    };
    let guess = target / c_of(target);
    let Some(fc) = seal_n else {
        return guess;
    };
    if fc == 0.0 {
        return guess;
    }
    let g = |u: f64| c_of(u) * u + fc * (u / SEAL_FRICTION_VELOCITY_M_S).tanh() - target;
    // Bracket: the root lies between the viscous roots with the friction at ±F_c.
    let mut lo = (target - fc) / c_of(target - fc);
    let mut hi = (target + fc) / c_of(target + fc);
    if lo > hi {
        std::mem::swap(&mut lo, &mut hi);
    }
    let mut u = guess.clamp(lo, hi);
    for _ in 0..60 {
        let gu = g(u);
        if gu > 0.0 {
            hi = u;
        } else {
            lo = u;
        }
        let t = (u / SEAL_FRICTION_VELOCITY_M_S).tanh();
        let slope = c_of(u) + fc * (1.0 - t * t) / SEAL_FRICTION_VELOCITY_M_S;
        let mut next = u - gu / slope;
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - u).abs() <= 1e-15 * (1.0 + u.abs()) {
            return next;
        }
        u = next;
    }
    u
}

/// The stroke the damper block assumes over a step, from what the car state carries:
/// x(τ) = x + ẋτ + ẍτ²/2, ẋ(τ) = ẋ + ẍτ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokeExtrapolation {
    /// x at the start of the step [m].
    pub x_m: f64,
    /// ẋ at the start [m/s].
    pub v_m_s: f64,
    /// ẍ at the start [m/s²].
    pub a_m_s2: f64,
}

impl StrokeExtrapolation {
    /// From the damper's stroke at t_k.
    pub fn from_stroke(stroke: &DamperStroke) -> Self {
        StrokeExtrapolation {
            x_m: stroke.deflection_m,
            v_m_s: stroke.velocity_m_s,
            a_m_s2: stroke.acceleration_m_s2,
        }
    }

    /// (x, ẋ) at τ after the start.
    #[inline(always)]
    pub fn at(&self, tau: f64) -> (f64, f64) {
        (
            self.x_m + self.v_m_s * tau + 0.5 * self.a_m_s2 * tau * tau,
            self.v_m_s + self.a_m_s2 * tau,
        )
    }
}

impl StrokeSource for StrokeExtrapolation {
    #[inline(always)]
    fn at(&self, tau: f64) -> (f64, f64) {
        StrokeExtrapolation::at(self, tau)
    }

    #[inline(always)]
    fn acceleration(&self, _tau: f64) -> f64 {
        self.a_m_s2
    }
}

/// The stroke between two recorded samples h apart: the cubic that matches x and ẋ at
/// both ends (Hermite), as a replay on recorded data interpolates it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokeHermite {
    /// x at the start [m].
    pub x0: f64,
    /// ẋ at the start [m/s].
    pub v0: f64,
    /// x at the end [m].
    pub x1: f64,
    /// ẋ at the end [m/s].
    pub v1: f64,
    /// The step [s].
    pub h_s: f64,
}

impl StrokeSource for StrokeHermite {
    #[inline(always)]
    fn at(&self, tau: f64) -> (f64, f64) {
        let h = self.h_s;
        let s = tau / h;
        let (s2, s3) = (s * s, s * s * s);
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = s3 - 2.0 * s2 + s;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = s3 - s2;
        let x = h00 * self.x0 + h10 * h * self.v0 + h01 * self.x1 + h11 * h * self.v1;
        let d00 = (6.0 * s2 - 6.0 * s) / h;
        let d10 = 3.0 * s2 - 4.0 * s + 1.0;
        let d01 = (-6.0 * s2 + 6.0 * s) / h;
        let d11 = 3.0 * s2 - 2.0 * s;
        let v = d00 * self.x0 + d10 * self.v0 + d01 * self.x1 + d11 * self.v1;
        (x, v)
    }

    #[inline(always)]
    fn acceleration(&self, tau: f64) -> f64 {
        let h = self.h_s;
        let s = tau / h;
        let dd00 = (12.0 * s - 6.0) / (h * h);
        let dd10 = (6.0 * s - 4.0) / h;
        let dd01 = (-12.0 * s + 6.0) / (h * h);
        let dd11 = (6.0 * s - 2.0) / h;
        dd00 * self.x0 + dd10 * self.v0 + dd01 * self.x1 + dd11 * self.v1
    }
}

/// The demands of the steps before the current one, for `command_delay`.
#[derive(Debug, Clone, PartialEq, Default)]
struct DelayLine {
    /// Past demands, the newest last.
    past: std::collections::VecDeque<f64>,
}

impl DelayLine {
    /// The segments of the step that starts now, with the new demand `current`, for a
    /// delay of `delay_s` and a step `h_s`; `idle` stands in before the first command.
    fn segments(&mut self, current: f64, delay_s: f64, h_s: f64, idle: f64) -> [Segment; 2] {
        self.past.push_back(current);
        // delay = m·h + r, 0 ≤ r < h: over [0, r) the drive acts on the demand of step
        // k − m − 1, over [r, h) on that of step k − m.
        let ratio = delay_s / h_s;
        let mut m = (ratio + 1e-9).floor();
        let mut r = delay_s - m * h_s;
        if r < 1e-9 * h_s {
            r = 0.0;
        }
        if r >= h_s {
            m += 1.0;
            r = 0.0;
        }
        let m = m as usize;
        let keep = m + 2;
        while self.past.len() > keep {
            self.past.pop_front();
        }
        let back = |n: usize| -> f64 {
            // n = 0 is the current step's demand.
            if n < self.past.len() {
                self.past[self.past.len() - 1 - n]
            } else {
                idle
            }
        };
        [
            Segment {
                from_s: 0.0,
                length_s: r,
                demand: back(m + 1),
            },
            Segment {
                from_s: r,
                length_s: h_s - r,
                demand: back(m),
            },
        ]
    }
}

/// The largest h·λ the damper block lets a sub-step take on the hysteresis's fast mode:
/// inside RK4's real-axis stability bound (2.78), where a mode is still damped (by a
/// factor 0.65 per sub-step at 2.5). Only a stroke faster than the configured sub-steps
/// can follow reaches it; below, the block integrates as configured.
pub const HYSTERESIS_STEP_STIFFNESS: f64 = 2.5;

/// The damper block: a model, its state, and how finely it integrates a step.
#[derive(Debug, Clone)]
pub struct Damper {
    model: DamperModel,
    state: DamperState,
    substeps: u32,
    mismatched_commands: u64,
    delay_line: DelayLine,
}

impl Damper {
    /// The damper at rest, or why its effects cannot be combined.
    pub fn new(p: &DamperParams) -> Result<Self, DamperError> {
        Ok(Self::from_model(
            DamperModel::new(p)?,
            p.integration_substeps,
        ))
    }

    /// The damper at rest with a model built elsewhere.
    pub fn from_model(model: DamperModel, substeps: u32) -> Self {
        Damper {
            state: model.rest_state(),
            model,
            substeps,
            mismatched_commands: 0,
            delay_line: DelayLine::default(),
        }
    }

    /// Applies new parameters of the same damper type, keeping the state (a parameter set
    /// while the graph runs). Returns false, changing nothing, for another damper type;
    /// an error, changing nothing, for effects that cannot be combined.
    pub fn retune(&mut self, p: &DamperParams) -> Result<bool, DamperError> {
        let model = DamperModel::new(p)?;
        if model.kind() != self.model.kind() {
            return Ok(false);
        }
        self.model = model;
        self.substeps = p.integration_substeps;
        Ok(true)
    }

    /// The model.
    pub fn model(&self) -> &DamperModel {
        &self.model
    }

    /// The current state.
    pub fn state(&self) -> &DamperState {
        &self.state
    }

    /// Replaces the state (for replay from a recorded state).
    pub fn set_state(&mut self, state: DamperState) {
        self.state = state;
    }

    /// Sets the RK4 sub-steps per step (a stiff bush may ask for more).
    pub fn set_substeps(&mut self, substeps: u32) {
        self.substeps = substeps.max(1);
    }

    /// How many commands so far had a kind that does not fit this damper.
    pub fn mismatched_commands(&self) -> u64 {
        self.mismatched_commands
    }

    /// Advances over one exchange step of length `h_s` on the stroke and the command of
    /// step k, and returns the damper's record for step k: its state at t_k and its mean
    /// force and drive power over [t_k, t_k + h]. The stroke over the step is extrapolated
    /// from t_k ([`StrokeExtrapolation`]).
    pub fn step(&mut self, stroke: &DamperStroke, cmd: &DamperCommand, h_s: f64) -> DamperOutput {
        let s = StrokeExtrapolation::from_stroke(stroke);
        self.step_on_stroke(stroke.step, stroke.time_s, &s, cmd, h_s)
    }

    /// As [`Damper::step`], on an explicit stroke (bench tests drive the damper alone).
    pub fn step_on_stroke<S: StrokeSource>(
        &mut self,
        step: u64,
        time_s: f64,
        stroke: &S,
        cmd: &DamperCommand,
        h_s: f64,
    ) -> DamperOutput {
        self.step_with(step, time_s, stroke, cmd, &SimulatedDrive, h_s)
    }

    /// As [`Damper::step_on_stroke`], with the drive's output prescribed by `drive` (a
    /// replay of the force law on a measured current or pressure).
    pub fn step_with<S: StrokeSource, P: DriveOverride>(
        &mut self,
        step: u64,
        time_s: f64,
        stroke: &S,
        cmd: &DamperCommand,
        drive: &P,
        h_s: f64,
    ) -> DamperOutput {
        let demand = self.model.demand(cmd);
        if demand.mismatched {
            self.mismatched_commands += 1;
        }
        let start = self.state;
        // The coil's reach over the step: a prescribed current's, or the larger of the
        // current and its demand (a first-order coil moves between them).
        let reach = match (drive.at(0.0), drive.at(h_s)) {
            (Some((a, _)), Some((b, _))) => Some(a.abs().max(b.abs())),
            _ => match self.model.law {
                DamperLaw::Mrd(_) => Some(
                    start
                        .current_a
                        .abs()
                        .max(start.lagged_demand_a.abs())
                        .max(demand.value.abs()),
                ),
                _ => None,
            },
        };
        let substeps = self
            .substeps_for(&start, h_s, reach)
            .max(self.hysteresis_substeps(&start, stroke, h_s));
        let advanced = match self.model.command_delay_s {
            None => self.model.advance(
                &start,
                &[Segment {
                    from_s: 0.0,
                    length_s: h_s,
                    demand: demand.value,
                }],
                stroke,
                drive,
                substeps,
            ),
            Some(d) => {
                let idle = self.model.idle_demand();
                let segs = self.delay_line.segments(demand.value, d, h_s, idle);
                let used: &[Segment] = if segs[0].length_s > 0.0 {
                    &segs
                } else {
                    &segs[1..]
                };
                self.model.advance(&start, used, stroke, drive, substeps)
            }
        };
        self.state = advanced.state;
        let mut shown = start;
        if let Some((value, _)) = drive.at(0.0) {
            match self.model.law {
                DamperLaw::Mrd(_) => shown.current_a = value,
                DamperLaw::Fd(_) => shown.actuator_pressure_pa = value,
                DamperLaw::Passive { .. } => {}
            }
        }
        self.model.output(
            step,
            time_s,
            &shown,
            advanced.force_integral / h_s,
            advanced.power_integral / h_s,
        )
    }

    /// The sub-steps the hysteresis needs to stay inside RK4's stability bound over a step
    /// of `h_s` on `stroke` (h·λ ≤ [`HYSTERESIS_STEP_STIFFNESS`], λ the Bouc-Wen rate at
    /// the step's faster stroke velocity). At the configured 10 sub-steps of 0.1 ms it asks
    /// for more only above about 1.2 m/s (the MRD's shape), where the configured number
    /// diverged: a real-time run held a stale force for seconds, the stroke reached 4 m/s
    /// and z grew to 4e9 (a force of 3.9e10 N, which the plant refused).
    fn hysteresis_substeps<S: StrokeSource>(
        &self,
        state: &DamperState,
        stroke: &S,
        h_s: f64,
    ) -> u32 {
        let (v0, v1) = (stroke.at(0.0).1, stroke.at(h_s).1);
        let rate = self.model.hysteresis_stiffness_per_m(state, v0, v1) * v0.abs().max(v1.abs())
            + self.model.relaxation_rate_per_s(state);
        ((h_s * rate / HYSTERESIS_STEP_STIFFNESS).ceil().min(4000.0) as u32).max(1)
    }

    /// The sub-steps for a step of `h_s` from `state`: the configured number, more when a
    /// stiff bush needs them. The bush's fast mode relaxes at the rate λ of
    /// [`DamperModel::mount_stiffness_rate`]; RK4 is stable to h·λ = 2.78 on the real axis,
    /// and at h·λ ≤ 2 it damps that mode by at least a factor 3 per sub-step (at most 4000).
    fn substeps_for(&self, state: &DamperState, h_s: f64, current_a: Option<f64>) -> u32 {
        let rate = self.model.mount_stiffness_rate_at(state, current_a);
        if rate <= 0.0 {
            return self.substeps;
        }
        let needed = (h_s * rate / 2.0).ceil().min(4000.0) as u32;
        self.substeps.max(needed)
    }
}
