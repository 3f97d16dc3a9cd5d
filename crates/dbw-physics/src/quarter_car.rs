//! The quarter car of eq 11, with tyre damping c2:
//!
//! m1·ẍ1 + F + k_s·(x1 − x2) = 0,
//! m2·ẍ2 + m1·ẍ1 + c2·(ẋ2 − ż0) + k_t·(x2 − z0) = 0,
//!
//! in coordinates measured from static equilibrium (gravity and the damper's static force
//! cancel there), so F is the damper force less its static part.
//!
//! With the plant effects of [`crate::effects::PlantEffects`]: a payload on the sprung
//! mass, a bump stop beyond a clearance (a force in the plant, not in the damper's), a
//! tyre that cannot pull, another tyre damping. Its sensors, which make `car_state`, may
//! low-pass or bias the sprung acceleration and delay every field; the damper, mounted on
//! the car, sees the true stroke ([`QuarterCar::true_output`]).

use std::collections::VecDeque;

use crate::effects::STANDARD_GRAVITY_M_S2;
use crate::numerics::rk4_step;
use crate::params::VehicleParams;
use crate::signals::{CarState, DamperOutput, DamperStroke, RoadSample};

/// The plant's continuous state `[x1, ẋ1, x2, ẋ2]` [m, m/s, m, m/s].
pub type PlantStateVec = [f64; 4];

/// One point of the sensors' memory for `state_delay`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Recorded {
    time_s: f64,
    state: PlantStateVec,
    z0_m: f64,
    /// ∫ of the low-passed sprung acceleration since t = 0 [m/s].
    filtered_velocity_m_s: f64,
}

/// The sensors between the plant and `car_state`.
#[derive(Debug, Clone, PartialEq)]
struct Sensors {
    /// `accel_lowpass`: 2π·f_c [rad/s].
    lowpass_rad_s: Option<f64>,
    /// `accel_bias` [m/s²].
    bias_m_s2: f64,
    /// `accel_scale`: the sprung accelerometer's gain error [-].
    scale_error: f64,
    /// `state_delay` [s].
    delay_s: Option<f64>,
    /// The low-pass's output a_f at the current time [m/s²].
    filtered_m_s2: f64,
    /// Its mean over the step that ended at the current time [m/s²].
    filtered_mean_m_s2: f64,
    /// ∫ a_f dt since t = 0 [m/s].
    filtered_velocity_m_s: f64,
    /// What the delayed sensors can still report, oldest first.
    memory: VecDeque<Recorded>,
}

impl Sensors {
    fn any(&self) -> bool {
        self.lowpass_rad_s.is_some()
            || self.bias_m_s2 != 0.0
            || self.scale_error != 0.0
            || self.delay_s.is_some()
    }
}

/// The quarter-car block.
#[derive(Debug, Clone)]
pub struct QuarterCar {
    m1: f64,
    m2: f64,
    ks: f64,
    kt: f64,
    c2: f64,
    substeps: u32,
    bump: Option<(f64, f64)>,
    /// `progressive_spring`: k3 [N/m^3].
    cubic_n_per_m3: Option<f64>,
    /// `tyre_lift_off`: the static wheel load (m1 + m2)·g the tyre force cannot exceed [N].
    lift_off_load_n: Option<f64>,
    state: PlantStateVec,
    time_s: f64,
    /// The length of the last exchange step [s] (None before the first).
    last_step_s: Option<f64>,
    /// The sensors' reporting period, when it spans several exchange steps [s].
    report_period_s: f64,
    /// Mean absolute accelerations (ẍ1, ẍ2) over the step that ended at the current time
    /// [m/s²]: the velocity change over the step divided by its length.
    mean_accelerations: (f64, f64),
    /// The accelerations at rest, before the first step.
    rest_accelerations: (f64, f64),
    sensors: Sensors,
}

impl QuarterCar {
    /// The car at rest on a road at height `z0` [m] that is rising at `z0_rate` [m/s].
    pub fn at_rest_on(p: &VehicleParams, road: &RoadSample) -> Self {
        let mut car = QuarterCar {
            m1: 0.0,
            m2: 0.0,
            ks: 0.0,
            kt: 0.0,
            c2: 0.0,
            substeps: 1,
            bump: None,
            cubic_n_per_m3: None,
            lift_off_load_n: None,
            state: [road.z0_m, 0.0, road.z0_m, 0.0],
            time_s: road.time_s,
            last_step_s: None,
            report_period_s: 0.0,
            mean_accelerations: (0.0, 0.0),
            rest_accelerations: (0.0, 0.0),
            sensors: Sensors {
                lowpass_rad_s: None,
                bias_m_s2: 0.0,
                scale_error: 0.0,
                delay_s: None,
                filtered_m_s2: 0.0,
                filtered_mean_m_s2: 0.0,
                filtered_velocity_m_s: 0.0,
                memory: VecDeque::new(),
            },
        };
        car.retune(p);
        car.with_rest_accelerations(road)
    }

    /// Before the first step there is no step to average over: the accelerations at rest
    /// are the instantaneous ones, with no damper force.
    fn with_rest_accelerations(mut self, road: &RoadSample) -> Self {
        self.mean_accelerations = self.accelerations(&self.state, 0.0, road.z0_m, road.z0_rate_m_s);
        self.rest_accelerations = self.mean_accelerations;
        self.sensors.filtered_m_s2 = self.mean_accelerations.0;
        self.sensors.filtered_mean_m_s2 = self.mean_accelerations.0;
        self.remember(road.z0_m);
        self
    }

    /// Applies new vehicle parameters, keeping the state (a parameter set while the graph
    /// runs).
    pub fn retune(&mut self, p: &VehicleParams) {
        let fx = &p.effects;
        self.m1 = p.sprung_mass_kg + fx.payload.as_ref().map_or(0.0, |e| e.mass_kg);
        self.m2 = p.unsprung_mass_kg;
        self.ks = p.suspension_stiffness_n_per_m;
        self.kt = fx
            .tyre_stiffness
            .as_ref()
            .map_or(p.tyre_stiffness_n_per_m, |e| e.stiffness_n_per_m);
        self.cubic_n_per_m3 = fx.progressive_spring.as_ref().map(|e| e.cubic_n_per_m3);
        self.c2 = fx
            .tyre_damping
            .as_ref()
            .map_or(p.tyre_damping_n_s_per_m, |e| e.damping_n_s_per_m);
        self.substeps = p.integration_substeps;
        self.bump = fx
            .bump_stop
            .as_ref()
            .map(|e| (e.clearance_m, e.stiffness_n_per_m));
        self.lift_off_load_n = fx
            .tyre_lift_off_on()
            .then_some((self.m1 + self.m2) * STANDARD_GRAVITY_M_S2);
        self.sensors.lowpass_rad_s = fx
            .accel_lowpass
            .as_ref()
            .map(|e| std::f64::consts::TAU * e.cutoff_hz);
        self.sensors.bias_m_s2 = fx.accel_bias.as_ref().map_or(0.0, |e| e.bias_m_s2);
        self.sensors.scale_error = fx.accel_scale.as_ref().map_or(0.0, |e| e.scale_error);
        self.sensors.delay_s = fx.state_delay.as_ref().map(|e| e.delay_s);
    }

    /// The state `[x1, ẋ1, x2, ẋ2]`.
    pub fn state(&self) -> &PlantStateVec {
        &self.state
    }

    /// Replaces the state and the accelerations reported with it (replay from a recorded
    /// state). The sensors' memory restarts from it.
    pub fn set_state(&mut self, state: PlantStateVec, mean_accelerations: (f64, f64)) {
        self.state = state;
        self.mean_accelerations = mean_accelerations;
        self.sensors.memory.clear();
        self.sensors.filtered_m_s2 = mean_accelerations.0;
        self.sensors.filtered_mean_m_s2 = mean_accelerations.0;
    }

    /// Where the current reporting interval starts: the velocities and the low-passed
    /// acceleration's integral now. With [`QuarterCar::close_interval`] the reported mean
    /// accelerations span several advances (a plant exchanging with its damper faster than
    /// its sensors report).
    pub fn interval_mark(&self) -> (f64, f64, f64) {
        (
            self.state[1],
            self.state[3],
            self.sensors.filtered_velocity_m_s,
        )
    }

    /// Reports the mean accelerations over the interval of length `h_s` since `mark`.
    pub fn close_interval(&mut self, mark: (f64, f64, f64), h_s: f64) {
        self.mean_accelerations = (
            (self.state[1] - mark.0) / h_s,
            (self.state[3] - mark.1) / h_s,
        );
        self.sensors.filtered_mean_m_s2 = (self.sensors.filtered_velocity_m_s - mark.2) / h_s;
        self.last_step_s = Some(h_s);
        self.report_period_s = h_s;
    }

    /// Replaces the mechanical state only, keeping the sensors' low-pass state: a replay
    /// that restarts the plant from each recorded state while its accelerometer runs on.
    pub fn reinit_mechanics(&mut self, state: PlantStateVec) {
        self.state = state;
    }

    /// The bump stop's force for deflection x [N]: k_bs·(|x| − clearance)·sign(x) beyond the
    /// clearance, in the direction of the spring's.
    #[inline(always)]
    pub fn bump_force(&self, x: f64) -> f64 {
        match self.bump {
            Some((clearance, k)) if x.abs() > clearance => k * (x.abs() - clearance) * x.signum(),
            _ => 0.0,
        }
    }

    /// The tyre's dynamic force k_t·(x2 − z0) + c2·(ẋ2 − ż0), pulling the wheel down when
    /// positive, clipped at the static wheel load when the tyre cannot pull [N].
    #[inline(always)]
    pub fn tyre_force(&self, x2: f64, v2: f64, z0: f64, z0_rate: f64) -> f64 {
        let tyre = self.c2 * (v2 - z0_rate) + self.kt * (x2 - z0);
        match self.lift_off_load_n {
            None => tyre,
            Some(load) => tyre.min(load),
        }
    }

    /// Absolute accelerations (ẍ1, ẍ2) for state `y`, dynamic damper force `f` [N] and road
    /// height and rate.
    #[inline(always)]
    pub fn accelerations(&self, y: &PlantStateVec, f: f64, z0: f64, z0_rate: f64) -> (f64, f64) {
        let x = y[0] - y[2];
        let spring = match self.cubic_n_per_m3 {
            None => self.ks * x,
            Some(k3) => self.ks * x + k3 * x * x * x,
        };
        let a1 = match self.bump {
            None => -(f + spring) / self.m1,
            Some(_) => -(f + spring + self.bump_force(x)) / self.m1,
        };
        let tyre = self.tyre_force(y[2], y[3], z0, z0_rate);
        let a2 = -(self.m1 * a1 + tyre) / self.m2;
        (a1, a2)
    }

    /// dy/dt.
    #[inline(always)]
    pub fn rates(&self, y: &PlantStateVec, f: f64, z0: f64, z0_rate: f64) -> PlantStateVec {
        let (a1, a2) = self.accelerations(y, f, z0, z0_rate);
        [y[1], a1, y[3], a2]
    }

    /// The state at t_k as the sensors give it (`car_state`), with the road at t_k. The
    /// accelerations are the means over the step that ended at t_k, as an accelerometer
    /// that averages over its sample period reads them.
    pub fn output(&self, road: &RoadSample) -> CarState {
        if !self.sensors.any() {
            return self.true_output(road);
        }
        let mut out = match self.sensors.delay_s {
            None => {
                let a1 = if self.sensors.lowpass_rad_s.is_some() {
                    self.sensors.filtered_mean_m_s2
                } else {
                    self.mean_accelerations.0
                };
                car_state(road, &self.state, a1, self.mean_accelerations.1)
            }
            Some(d) => self.delayed_output(road, d),
        };
        out.sprung_acceleration_m_s2 = (1.0 + self.sensors.scale_error)
            * out.sprung_acceleration_m_s2
            + self.sensors.bias_m_s2;
        out
    }

    /// The true state at t_k with the true mean accelerations (no sensor between).
    pub fn true_output(&self, road: &RoadSample) -> CarState {
        let (a1, a2) = self.mean_accelerations;
        car_state(road, &self.state, a1, a2)
    }

    /// The damper's stroke at t_k: the true relative motion of its mounts, what the
    /// damper, mounted on the car, strokes with whatever its sensors report.
    pub fn stroke(&self, road: &RoadSample) -> DamperStroke {
        DamperStroke::of_state(&self.true_output(road))
    }

    /// The sensors' record for t_k: the state of t_k − d, interpolated in the memory.
    fn delayed_output(&self, road: &RoadSample, d: f64) -> CarState {
        let h = self.step_length();
        let t = road.time_s - d;
        let now = self.recalled(t);
        let before = self.recalled(t - h);
        let a1 = if self.sensors.lowpass_rad_s.is_some() {
            (now.filtered_velocity_m_s - before.filtered_velocity_m_s) / h
        } else {
            (now.state[1] - before.state[1]) / h
        };
        let a2 = (now.state[3] - before.state[3]) / h;
        let sample = RoadSample {
            step: road.step,
            time_s: road.time_s,
            z0_m: now.z0_m,
            z0_rate_m_s: 0.0,
        };
        car_state(&sample, &now.state, a1, a2)
    }

    /// The exchange step the memory was recorded with (1 ms before the first step).
    fn step_length(&self) -> f64 {
        self.last_step_s.unwrap_or(1e-3)
    }

    /// The sensors' memory at time `t`, linear between recorded points; before the first
    /// point, the car at rest (velocities changing with the rest accelerations).
    fn recalled(&self, t: f64) -> Recorded {
        let mem = &self.sensors.memory;
        let Some(first) = mem.front() else {
            return Recorded {
                time_s: t,
                state: self.state,
                z0_m: 0.0,
                filtered_velocity_m_s: 0.0,
            };
        };
        if t <= first.time_s {
            let dt = t - first.time_s;
            let (a1, a2) = self.rest_accelerations;
            let mut state = first.state;
            state[1] += a1 * dt;
            state[3] += a2 * dt;
            return Recorded {
                time_s: t,
                state,
                z0_m: first.z0_m,
                filtered_velocity_m_s: first.filtered_velocity_m_s + a1 * dt,
            };
        }
        let idx = mem.partition_point(|r| r.time_s <= t);
        if idx >= mem.len() {
            return mem[mem.len() - 1];
        }
        let (a, b) = (&mem[idx - 1], &mem[idx]);
        let w = (t - a.time_s) / (b.time_s - a.time_s);
        let lerp = |p: f64, q: f64| p + w * (q - p);
        let mut state = a.state;
        for (s, q) in state.iter_mut().zip(&b.state) {
            *s = lerp(*s, *q);
        }
        Recorded {
            time_s: t,
            state,
            z0_m: lerp(a.z0_m, b.z0_m),
            filtered_velocity_m_s: lerp(a.filtered_velocity_m_s, b.filtered_velocity_m_s),
        }
    }

    /// Records the current state for the delayed sensors, dropping what they can no longer
    /// need.
    fn remember(&mut self, z0_m: f64) {
        let Some(d) = self.sensors.delay_s else {
            return;
        };
        let point = Recorded {
            time_s: self.time_s,
            state: self.state,
            z0_m,
            filtered_velocity_m_s: self.sensors.filtered_velocity_m_s,
        };
        let mem = &mut self.sensors.memory;
        mem.push_back(point);
        // The delayed record needs the state of t − d and of one reporting period before.
        let period = self.last_step_s.unwrap_or(1e-3).max(self.report_period_s);
        let horizon = self.time_s - d - 2.0 * period;
        while mem.len() > 2 && mem[1].time_s < horizon {
            mem.pop_front();
        }
    }

    /// Advances from t_k to t_k + h with the damper's mean force held and the road
    /// z0_m + z0_rate·τ.
    pub fn advance(&mut self, road: &RoadSample, damper: &DamperOutput, h_s: f64) {
        self.last_step_s = Some(h_s);
        let f = damper.dynamic_force_n();
        let n = self.substeps.max(1);
        let dt = h_s / f64::from(n);
        let start = self.state;
        let z0 = |tau: f64| road.z0_m + road.z0_rate_m_s * tau;
        match self.sensors.lowpass_rad_s {
            None => {
                let mut y = self.state;
                for j in 0..n {
                    let t0 = f64::from(j) * dt;
                    y = rk4_step(&y, t0, dt, |tau, y| {
                        self.rates(y, f, z0(tau), road.z0_rate_m_s)
                    });
                    if self.sensors.delay_s.is_some() {
                        self.state = y;
                        self.time_s = road.time_s + f64::from(j + 1) * dt;
                        self.remember(z0(f64::from(j + 1) * dt));
                    }
                }
                self.state = y;
            }
            Some(wc) => {
                // The low-pass a_f' = ω_c (ẍ1 − a_f) integrated with the plant, and
                // ∫a_f over the step for its mean.
                let mut y = [
                    self.state[0],
                    self.state[1],
                    self.state[2],
                    self.state[3],
                    self.sensors.filtered_m_s2,
                    0.0,
                ];
                for j in 0..n {
                    let t0 = f64::from(j) * dt;
                    y = rk4_step(&y, t0, dt, |tau, y| {
                        let p = [y[0], y[1], y[2], y[3]];
                        let (a1, a2) = self.accelerations(&p, f, z0(tau), road.z0_rate_m_s);
                        [y[1], a1, y[3], a2, wc * (a1 - y[4]), y[4]]
                    });
                    if self.sensors.delay_s.is_some() {
                        self.state = [y[0], y[1], y[2], y[3]];
                        self.sensors.filtered_velocity_m_s += y[5];
                        y[5] = 0.0;
                        self.time_s = road.time_s + f64::from(j + 1) * dt;
                        self.remember(z0(f64::from(j + 1) * dt));
                    }
                }
                self.state = [y[0], y[1], y[2], y[3]];
                self.sensors.filtered_m_s2 = y[4];
                if self.sensors.delay_s.is_none() {
                    self.sensors.filtered_mean_m_s2 = y[5] / h_s;
                    self.sensors.filtered_velocity_m_s += y[5];
                }
            }
        }
        self.time_s = road.time_s + h_s;
        self.mean_accelerations = mean_accelerations(&start, &self.state, h_s);
    }

    /// Sprung mass m1 (with any payload) [kg].
    pub fn sprung_mass_kg(&self) -> f64 {
        self.m1
    }
}

/// The mean accelerations (ẍ1, ẍ2) between two states `h_s` apart [m/s²].
pub fn mean_accelerations(before: &PlantStateVec, after: &PlantStateVec, h_s: f64) -> (f64, f64) {
    ((after[1] - before[1]) / h_s, (after[3] - before[3]) / h_s)
}

/// The sensor record for state `y` with accelerations a1, a2 at the road sample's time.
pub fn car_state(road: &RoadSample, y: &PlantStateVec, a1: f64, a2: f64) -> CarState {
    CarState {
        step: road.step,
        time_s: road.time_s,
        sprung_displacement_m: y[0],
        sprung_velocity_m_s: y[1],
        unsprung_displacement_m: y[2],
        unsprung_velocity_m_s: y[3],
        sprung_acceleration_m_s2: a1,
        unsprung_acceleration_m_s2: a2,
        suspension_deflection_m: y[0] - y[2],
        suspension_velocity_m_s: y[1] - y[3],
        tyre_deflection_m: y[2] - road.z0_m,
    }
}
