//! The friction damper's electro-hydraulic drive: the underlapped valve (eq 6-9, eq 6
//! corrected), the spool, and the actuator and supply nodes (eq 5, 7, 8).

use crate::params::{FdParams, NonlinearHydraulicsParams};

/// Eq 9: the static actuator pressure of the underlapped valve at spool position `s` [m],
/// underlap `u` [m] and supply pressure `ps` [Pa]: P_A = P_s·(s+u)²/(2(s²+u²)).
/// Outside −u ≤ s ≤ u one orifice is shut and P_A is 0 or P_s.
#[inline]
pub fn static_pressure(s: f64, u: f64, ps: f64) -> f64 {
    let s = s.clamp(-u, u);
    ps * (s + u) * (s + u) / (2.0 * (s * s + u * u))
}

/// The inverse of eq 9: the spool position in [−u, u] at which the static pressure is `p`
/// (clipped to [0, P_s]).
///
/// With r = 2p/P_s and q = 1 − r, (s+u)² = r(s²+u²) has the root s = u(−1 + √(1−q²))/q in
/// [−u, u], written as −u·q/(1 + √(1−q²)) so that it stays exact at q = 0.
#[inline]
pub fn spool_for_pressure(p: f64, u: f64, ps: f64) -> f64 {
    let r = if p.is_finite() {
        (2.0 * p / ps).clamp(0.0, 2.0)
    } else {
        0.0
    };
    let q = 1.0 - r;
    -u * q / (1.0 + (1.0 - q * q).max(0.0).sqrt())
}

/// Turbulent orifice flow C_q·A·√(2|Δp|/ρ)·sign(Δp), blended into a laminar law below
/// `transition_pa` so that its slope stays finite at Δp = 0:
/// Q = C_q·A·√(2/ρ)·Δp / (Δp² + p_t²)^(1/4).
#[inline]
pub fn orifice_flow(cq_area_m2: f64, dp: f64, rho: f64, transition_pa: f64) -> f64 {
    cq_area_m2 * (2.0 / rho).sqrt() * dp / (dp * dp + transition_pa * transition_pa).sqrt().sqrt()
}

/// The nonlinear hydraulic model of eqs 5-8.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonlinearHydraulics {
    /// C_q·π·D [m]: orifice area per metre of opening, times the discharge coefficient.
    cq_pi_d: f64,
    underlap: f64,
    rho: f64,
    transition: f64,
    actuator_capacitance: f64,
    line_capacitance: f64,
    pump_flow: f64,
    relief_gain: f64,
    relief_cracking: f64,
}

/// The flows and pressure rates at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HydraulicRates {
    /// dP_A/dt [Pa/s].
    pub actuator_pressure_rate: f64,
    /// dP_s/dt [Pa/s].
    pub supply_pressure_rate: f64,
    /// Q1, supply to actuator [m^3/s].
    pub q1: f64,
    /// Q3, actuator to tank [m^3/s].
    pub q3: f64,
    /// Q_rv, through the relief valve [m^3/s].
    pub q_relief: f64,
}

impl NonlinearHydraulics {
    /// The model for the FD's valve, supply and hydraulic parameters.
    pub fn new(fd: &FdParams) -> Self {
        let nl: &NonlinearHydraulicsParams = &fd.nonlinear;
        NonlinearHydraulics {
            cq_pi_d: fd.valve.discharge_coefficient
                * std::f64::consts::PI
                * fd.valve.bore_diameter_m,
            underlap: fd.valve.underlap_m,
            rho: nl.oil_density_kg_per_m3,
            transition: nl.laminar_transition_pa,
            actuator_capacitance: nl.actuator_volume_m3 / nl.bulk_modulus_pa,
            line_capacitance: nl.supply_line_volume_m3 / nl.bulk_modulus_pa,
            pump_flow: fd.supply.pump_flow_m3_per_s,
            relief_gain: nl.relief_gain_m3_per_s_per_pa,
            // At zero valve flow the whole pump flow crosses the relief valve at P_s nominal.
            relief_cracking: fd.supply.pressure_pa
                - fd.supply.pump_flow_m3_per_s / nl.relief_gain_m3_per_s_per_pa,
        }
    }

    /// Flow continuity at the actuator node (eq 5: Q1 = Q2 + Q3, Q2 = (V_t/B)·dP_A/dt) and
    /// at the supply node (eq 8: Q_P = Q1 + Q_c + Q_rv, Q_c = (V_line/B)·dP_s/dt).
    #[inline]
    pub fn rates(&self, s: f64, pa: f64, ps: f64) -> HydraulicRates {
        let open_supply = (self.underlap + s).max(0.0);
        let open_tank = (self.underlap - s).max(0.0);
        // Eq 6 (corrected) and eq 7: the tank is at zero gauge pressure.
        let q1 = orifice_flow(
            self.cq_pi_d * open_supply,
            ps - pa,
            self.rho,
            self.transition,
        );
        let q3 = orifice_flow(self.cq_pi_d * open_tank, pa, self.rho, self.transition);
        let q_relief = self.relief_gain * (ps - self.relief_cracking).max(0.0);
        HydraulicRates {
            actuator_pressure_rate: (q1 - q3) / self.actuator_capacitance,
            supply_pressure_rate: (self.pump_flow - q1 - q_relief) / self.line_capacitance,
            q1,
            q3,
            q_relief,
        }
    }

    /// The time constant of the actuator node linearised at spool `s` and the static
    /// pressure of eq 9 there, with the supply held at `ps` [s].
    pub fn linearised_time_constant(&self, s: f64, ps: f64) -> f64 {
        let pa = static_pressure(s, self.underlap, ps);
        let dp = 1.0;
        let up = self.rates(s, pa + dp, ps).actuator_pressure_rate;
        let down = self.rates(s, pa - dp, ps).actuator_pressure_rate;
        let slope = (up - down) / (2.0 * dp);
        -1.0 / slope
    }

    /// The relief valve's cracking pressure [Pa].
    pub fn relief_cracking_pa(&self) -> f64 {
        self.relief_cracking
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq9_end_points_and_centre() {
        let (u, ps) = (2e-5, 3e6);
        assert_eq!(static_pressure(-u, u, ps), 0.0);
        assert!((static_pressure(u, u, ps) - ps).abs() < 1e-6);
        assert!((static_pressure(0.0, u, ps) - ps / 2.0).abs() < 1e-6);
        assert_eq!(static_pressure(-3.0 * u, u, ps), 0.0);
        assert!((static_pressure(3.0 * u, u, ps) - ps).abs() < 1e-6);
    }

    #[test]
    fn inverse_of_eq9_round_trips_over_the_whole_range() {
        let (u, ps) = (2e-5, 3e6);
        for i in 0..=100 {
            let p = ps * i as f64 / 100.0;
            let s = spool_for_pressure(p, u, ps);
            assert!((-u..=u).contains(&s));
            let back = static_pressure(s, u, ps);
            assert!((back - p).abs() < 1e-6 * ps, "p {p} s {s} back {back}");
        }
        assert_eq!(spool_for_pressure(-5.0, u, ps), -u);
        assert_eq!(spool_for_pressure(f64::NAN, u, ps), -u);
        assert!((spool_for_pressure(2.0 * ps, u, ps) - u).abs() < 1e-18);
    }

    #[test]
    fn orifice_flow_is_turbulent_far_from_zero_and_odd() {
        let (a, rho) = (1e-6, 870.0_f64);
        let dp = 1e6_f64;
        let turbulent = a * (2.0 * dp / rho).sqrt();
        let q = orifice_flow(a, dp, rho, 1e3);
        assert!((q / turbulent - 1.0).abs() < 1e-6);
        assert_eq!(orifice_flow(a, -dp, rho, 1e3), -q);
        assert_eq!(orifice_flow(a, 0.0, rho, 1e3), 0.0);
    }
}
