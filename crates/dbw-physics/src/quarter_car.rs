//! The quarter car of eq 11, with tyre damping c2:
//!
//! m1·ẍ1 + F + k_s·(x1 − x2) = 0,
//! m2·ẍ2 + m1·ẍ1 + c2·(ẋ2 − ż0) + k_t·(x2 − z0) = 0,
//!
//! in coordinates measured from static equilibrium (gravity and the damper's static force
//! cancel there), so F is the damper force less its static part.

use crate::numerics::rk4_step;
use crate::params::VehicleParams;
use crate::signals::{CarState, DamperOutput, RoadSample};

/// The plant's continuous state `[x1, ẋ1, x2, ẋ2]` [m, m/s, m, m/s].
pub type PlantStateVec = [f64; 4];

/// The quarter-car block.
#[derive(Debug, Clone)]
pub struct QuarterCar {
    m1: f64,
    m2: f64,
    ks: f64,
    kt: f64,
    c2: f64,
    substeps: u32,
    state: PlantStateVec,
    /// Mean absolute accelerations (ẍ1, ẍ2) over the step that ended at the current time
    /// [m/s²]: the velocity change over the step divided by its length.
    mean_accelerations: (f64, f64),
}

impl QuarterCar {
    /// The car at rest on a road at height `z0` [m] that is rising at `z0_rate` [m/s].
    pub fn at_rest_on(p: &VehicleParams, road: &RoadSample) -> Self {
        QuarterCar {
            m1: p.sprung_mass_kg,
            m2: p.unsprung_mass_kg,
            ks: p.suspension_stiffness_n_per_m,
            kt: p.tyre_stiffness_n_per_m,
            c2: p.tyre_damping_n_s_per_m,
            substeps: p.integration_substeps,
            state: [road.z0_m, 0.0, road.z0_m, 0.0],
            mean_accelerations: (0.0, 0.0),
        }
        .with_rest_accelerations(road)
    }

    /// Before the first step there is no step to average over: the accelerations at rest
    /// are the instantaneous ones, with no damper force.
    fn with_rest_accelerations(mut self, road: &RoadSample) -> Self {
        self.mean_accelerations = self.accelerations(&self.state, 0.0, road.z0_m, road.z0_rate_m_s);
        self
    }

    /// Applies new vehicle parameters, keeping the state (a parameter set while the graph
    /// runs).
    pub fn retune(&mut self, p: &VehicleParams) {
        self.m1 = p.sprung_mass_kg;
        self.m2 = p.unsprung_mass_kg;
        self.ks = p.suspension_stiffness_n_per_m;
        self.kt = p.tyre_stiffness_n_per_m;
        self.c2 = p.tyre_damping_n_s_per_m;
        self.substeps = p.integration_substeps;
    }

    /// The state `[x1, ẋ1, x2, ẋ2]`.
    pub fn state(&self) -> &PlantStateVec {
        &self.state
    }

    /// Replaces the state and the accelerations reported with it (replay from a recorded
    /// state).
    pub fn set_state(&mut self, state: PlantStateVec, mean_accelerations: (f64, f64)) {
        self.state = state;
        self.mean_accelerations = mean_accelerations;
    }

    /// Absolute accelerations (ẍ1, ẍ2) for state `y`, dynamic damper force `f` [N] and road
    /// height and rate.
    #[inline(always)]
    pub fn accelerations(&self, y: &PlantStateVec, f: f64, z0: f64, z0_rate: f64) -> (f64, f64) {
        let spring = self.ks * (y[0] - y[2]);
        let a1 = -(f + spring) / self.m1;
        let tyre = self.c2 * (y[3] - z0_rate) + self.kt * (y[2] - z0);
        let a2 = -(self.m1 * a1 + tyre) / self.m2;
        (a1, a2)
    }

    /// dy/dt.
    #[inline(always)]
    pub fn rates(&self, y: &PlantStateVec, f: f64, z0: f64, z0_rate: f64) -> PlantStateVec {
        let (a1, a2) = self.accelerations(y, f, z0, z0_rate);
        [y[1], a1, y[3], a2]
    }

    /// The state at t_k as sensors give it, with the road at t_k. The accelerations are
    /// the means over the step that ended at t_k, as an accelerometer that averages over
    /// its sample period reads them.
    pub fn output(&self, road: &RoadSample) -> CarState {
        let (a1, a2) = self.mean_accelerations;
        car_state(road, &self.state, a1, a2)
    }

    /// Advances from t_k to t_k + h with the damper's mean force held and the road
    /// z0_m + z0_rate·τ.
    pub fn advance(&mut self, road: &RoadSample, damper: &DamperOutput, h_s: f64) {
        let f = damper.dynamic_force_n();
        let n = self.substeps.max(1);
        let dt = h_s / f64::from(n);
        let mut y = self.state;
        for j in 0..n {
            let t0 = f64::from(j) * dt;
            y = rk4_step(&y, t0, dt, |tau, y| {
                self.rates(y, f, road.z0_m + road.z0_rate_m_s * tau, road.z0_rate_m_s)
            });
        }
        self.mean_accelerations = mean_accelerations(&self.state, &y, h_s);
        self.state = y;
    }

    /// Sprung mass m1 [kg].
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
