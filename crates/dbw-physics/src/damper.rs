//! The damper block: passive, MRD (eq 1-2 with the solenoid lag) or FD (eq 3-4 with its
//! electro-hydraulic drive), advanced over one exchange step on the values a message
//! carries.

use crate::bouc_wen::BoucWen;
use crate::hydraulics::{self, NonlinearHydraulics};
use crate::numerics::rk4_step;
use crate::params::{DamperKind, DamperParams, FdDriveFidelity, FdParams, MrdParams};
use crate::signals::{CarState, CommandKind, DamperCommand, DamperOutput};

/// Number of continuous states of any damper: z and up to four drive states.
pub const STATES: usize = 5;

/// The continuous state of a damper. Slot 0 is the Bouc-Wen z; the rest depend on the
/// damper: MRD `[z, i, -, -, -]`; FD `[z, s, ṡ, P_A, P_s]`; passive unused.
pub type DamperStateVec = [f64; STATES];

/// The MRD model of eq 1 with its coil.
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
    inv_tau: f64,
    i_max: f64,
    supply_voltage: f64,
}

impl MrdModel {
    /// The model with the given parameters.
    pub fn new(p: &MrdParams) -> Self {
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
        }
    }

    /// Eq 1: F = α(i)·z + c0(i)·ẋ + k0(i)·x + f0 [N].
    #[inline(always)]
    pub fn force(&self, x: f64, v: f64, z: f64, i: f64) -> f64 {
        (self.alpha0 + self.alpha1 * i) * z
            + (self.c00 + self.c01 * i) * v
            + (self.k00 + self.k01 * i) * x
            + self.f0
    }

    /// The Bouc-Wen law of this damper.
    pub fn bouc_wen(&self) -> &BoucWen {
        &self.bw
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

    /// di/dt of the first-order coil [A/s].
    #[inline(always)]
    pub fn coil_rate(&self, i: f64, demand_a: f64) -> f64 {
        (demand_a - i) * self.inv_tau
    }

    /// Electrical power drawn from the supply at coil current i [W].
    #[inline(always)]
    pub fn power(&self, i: f64) -> f64 {
        self.supply_voltage * i.abs()
    }
}

/// The FD model of eq 3 with its drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FdModel {
    force_per_pa: f64,
    bw: BoucWen,
    fidelity: FdDriveFidelity,
    underlap: f64,
    supply_nominal: f64,
    pump_flow: f64,
    omega_n: f64,
    zeta: f64,
    inv_tau_hydraulic: f64,
    nonlinear: NonlinearHydraulics,
}

impl FdModel {
    /// The model with the given parameters.
    pub fn new(p: &FdParams) -> Self {
        FdModel {
            force_per_pa: p.force_per_pa(),
            bw: BoucWen::new(&p.bouc_wen),
            fidelity: p.drive,
            underlap: p.valve.underlap_m,
            supply_nominal: p.supply.pressure_pa,
            pump_flow: p.supply.pump_flow_m3_per_s,
            omega_n: 2.0 * std::f64::consts::PI * p.valve.spool_natural_frequency_hz,
            zeta: p.valve.spool_damping_ratio,
            inv_tau_hydraulic: 1.0 / p.linearised.time_constant_s,
            nonlinear: NonlinearHydraulics::new(p),
        }
    }

    /// α(P_A) = μ·N_pads·A_pad·P_A: the sliding friction force at P_A [N].
    #[inline(always)]
    pub fn alpha(&self, pa: f64) -> f64 {
        self.force_per_pa * pa.max(0.0)
    }

    /// Friction force per pascal of actuator pressure [N/Pa].
    pub fn force_per_pa(&self) -> f64 {
        self.force_per_pa
    }

    /// The Bouc-Wen law of this damper.
    pub fn bouc_wen(&self) -> &BoucWen {
        &self.bw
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
}

/// Which damper, with its model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DamperModel {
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

/// A command reduced to what the drive acts on during one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Demand {
    /// MRD: clipped current demand [A]; FD: spool position demand [m]; passive: 0.
    pub value: f64,
    /// Whether the command's kind did not fit this damper (it is then taken as zero).
    pub mismatched: bool,
}

impl DamperModel {
    /// The model selected by `damper_type`.
    pub fn new(p: &DamperParams) -> Self {
        match p.damper_type {
            DamperKind::Passive => DamperModel::Passive {
                damping_n_s_per_m: p.passive.damping_n_s_per_m,
            },
            DamperKind::Mrd => DamperModel::Mrd(MrdModel::new(&p.mrd)),
            DamperKind::Fd => DamperModel::Fd(FdModel::new(&p.fd)),
        }
    }

    /// Which damper.
    pub fn kind(&self) -> DamperKind {
        match self {
            DamperModel::Passive { .. } => DamperKind::Passive,
            DamperModel::Mrd(_) => DamperKind::Mrd,
            DamperModel::Fd(_) => DamperKind::Fd,
        }
    }

    /// The state at rest: z = 0, no current, FD spool at −u with no actuator pressure and
    /// the supply at its nominal pressure.
    pub fn rest_state(&self) -> DamperStateVec {
        match self {
            DamperModel::Passive { .. } | DamperModel::Mrd(_) => [0.0; STATES],
            DamperModel::Fd(fd) => [0.0, -fd.underlap, 0.0, 0.0, fd.supply_nominal],
        }
    }

    /// The force balanced at static equilibrium [N].
    pub fn static_force_n(&self) -> f64 {
        match self {
            DamperModel::Mrd(m) => m.f0,
            _ => 0.0,
        }
    }

    /// What the drive acts on for `cmd`. A command of another kind counts as zero.
    pub fn demand(&self, cmd: &DamperCommand) -> Demand {
        match (self, cmd.kind) {
            (DamperModel::Passive { .. }, CommandKind::None) => Demand {
                value: 0.0,
                mismatched: false,
            },
            (DamperModel::Passive { .. }, _) => Demand {
                value: 0.0,
                mismatched: true,
            },
            (DamperModel::Mrd(m), CommandKind::Current) => Demand {
                value: m.clip_current(cmd.current_demand_a),
                mismatched: false,
            },
            (DamperModel::Mrd(_), _) => Demand {
                value: 0.0,
                mismatched: true,
            },
            (DamperModel::Fd(fd), CommandKind::Pressure) => Demand {
                value: fd.spool_demand(cmd.pressure_demand_pa),
                mismatched: false,
            },
            (DamperModel::Fd(fd), _) => Demand {
                value: fd.spool_demand(0.0),
                mismatched: true,
            },
        }
    }

    /// The force at state `y` for stroke x [m] and velocity v [m/s] [N].
    #[inline(always)]
    pub fn force(&self, y: &DamperStateVec, x: f64, v: f64) -> f64 {
        match self {
            DamperModel::Passive { damping_n_s_per_m } => damping_n_s_per_m * v,
            DamperModel::Mrd(m) => m.force(x, v, y[0], y[1]),
            DamperModel::Fd(fd) => fd.alpha(y[3]) * y[0],
        }
    }

    /// The drive power at state `y` [W].
    #[inline(always)]
    pub fn power(&self, y: &DamperStateVec) -> f64 {
        match self {
            DamperModel::Passive { .. } => 0.0,
            DamperModel::Mrd(m) => m.power(y[1]),
            DamperModel::Fd(fd) => match fd.fidelity {
                FdDriveFidelity::Linearised => fd.power(fd.supply_nominal),
                FdDriveFidelity::Nonlinear => fd.power(y[4]),
            },
        }
    }

    /// dy/dt at state `y` with relative velocity v [m/s] and demand `demand`.
    #[inline(always)]
    pub fn rates(&self, y: &DamperStateVec, v: f64, demand: f64) -> DamperStateVec {
        match self {
            DamperModel::Passive { .. } => [0.0; STATES],
            DamperModel::Mrd(m) => [m.bw.rate(y[0], v), m.coil_rate(y[1], demand), 0.0, 0.0, 0.0],
            DamperModel::Fd(fd) => {
                let d = fd.drive_rates(y[1], y[2], y[3], y[4], demand);
                [fd.bw.rate(y[0], v), d[0], d[1], d[2], d[3]]
            }
        }
    }

    /// The output fields that describe the state `y` at `time_s` (force and power are the
    /// caller's).
    fn describe(&self, y: &DamperStateVec) -> (f64, f64, f64, f64, f64) {
        match self {
            DamperModel::Passive { .. } => (0.0, 0.0, 0.0, 0.0, 0.0),
            DamperModel::Mrd(_) => (y[0], y[1], 0.0, 0.0, 0.0),
            DamperModel::Fd(fd) => {
                let ps = match fd.fidelity {
                    FdDriveFidelity::Linearised => fd.supply_nominal,
                    FdDriveFidelity::Nonlinear => y[4],
                };
                (y[0], 0.0, y[1], y[3], ps)
            }
        }
    }

    /// The output record for state `y` with the step's mean force and power.
    pub fn output(
        &self,
        step: u64,
        time_s: f64,
        y: &DamperStateVec,
        mean_force_n: f64,
        mean_power_w: f64,
    ) -> DamperOutput {
        let (z, i, s, pa, ps) = self.describe(y);
        DamperOutput {
            step,
            time_s,
            kind: self.kind(),
            force_n: mean_force_n,
            static_force_n: self.static_force_n(),
            hysteresis_z: z,
            current_a: i,
            spool_position_m: s,
            actuator_pressure_pa: pa,
            supply_pressure_pa: ps,
            drive_power_w: mean_power_w,
        }
    }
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
    /// From the car state at t_k.
    pub fn from_state(state: &CarState) -> Self {
        StrokeExtrapolation {
            x_m: state.suspension_deflection_m,
            v_m_s: state.suspension_velocity_m_s,
            a_m_s2: state.suspension_acceleration_m_s2(),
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

/// The damper block: a model, its state, and how finely it integrates a step.
#[derive(Debug, Clone)]
pub struct Damper {
    model: DamperModel,
    state: DamperStateVec,
    substeps: u32,
    mismatched_commands: u64,
}

impl Damper {
    /// The damper at rest.
    pub fn new(p: &DamperParams) -> Self {
        let model = DamperModel::new(p);
        Damper {
            state: model.rest_state(),
            model,
            substeps: p.integration_substeps,
            mismatched_commands: 0,
        }
    }

    /// Applies new parameters of the same damper type, keeping the state (a parameter set
    /// while the graph runs). Returns false, changing nothing, for another damper type.
    pub fn retune(&mut self, p: &DamperParams) -> bool {
        let model = DamperModel::new(p);
        if model.kind() != self.model.kind() {
            return false;
        }
        self.model = model;
        self.substeps = p.integration_substeps;
        true
    }

    /// The model.
    pub fn model(&self) -> &DamperModel {
        &self.model
    }

    /// The current state.
    pub fn state(&self) -> &DamperStateVec {
        &self.state
    }

    /// Replaces the state (for replay from a recorded state).
    pub fn set_state(&mut self, state: DamperStateVec) {
        self.state = state;
    }

    /// How many commands so far had a kind that does not fit this damper.
    pub fn mismatched_commands(&self) -> u64 {
        self.mismatched_commands
    }

    /// Advances over one exchange step of length `h_s` on the car state and command of
    /// step k, and returns the damper's record for step k: its state at t_k and its mean
    /// force and drive power over [t_k, t_k + h].
    pub fn step(&mut self, state: &CarState, cmd: &DamperCommand, h_s: f64) -> DamperOutput {
        let stroke = StrokeExtrapolation::from_state(state);
        self.step_on_stroke(state.step, state.time_s, &stroke, cmd, h_s)
    }

    /// As [`Damper::step`], on an explicit stroke (bench tests drive the damper alone).
    pub fn step_on_stroke(
        &mut self,
        step: u64,
        time_s: f64,
        stroke: &StrokeExtrapolation,
        cmd: &DamperCommand,
        h_s: f64,
    ) -> DamperOutput {
        let demand = self.model.demand(cmd);
        if demand.mismatched {
            self.mismatched_commands += 1;
        }
        let start = self.state;
        let n = self.substeps.max(1);
        let dt = h_s / f64::from(n);
        let model = self.model;
        // Slots 5 and 6 integrate force and power, so that the step's means use the same
        // quadrature as the states.
        let mut y = [0.0; STATES + 2];
        y[..STATES].copy_from_slice(&self.state);
        for j in 0..n {
            let t0 = f64::from(j) * dt;
            y = rk4_step(&y, t0, dt, |tau, y| {
                let (x, v) = stroke.at(tau);
                let s: DamperStateVec = [y[0], y[1], y[2], y[3], y[4]];
                let r = model.rates(&s, v, demand.value);
                [
                    r[0],
                    r[1],
                    r[2],
                    r[3],
                    r[4],
                    model.force(&s, x, v),
                    model.power(&s),
                ]
            });
        }
        self.state.copy_from_slice(&y[..STATES]);
        self.model
            .output(step, time_s, &start, y[STATES] / h_s, y[STATES + 1] / h_s)
    }
}
