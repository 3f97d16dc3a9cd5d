//! The paper's performance indices over a run, after a settling time, and ISO 2631-1's
//! weighted comfort measures beside them.

use crate::iso2631::WeightedComfort;
use crate::signals::{CarState, DamperOutput};

/// The indices of one run.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Indices {
    /// Comfort σ(ẍ1): r.m.s. sprung-mass absolute acceleration [m/s²].
    pub comfort_ms2: f64,
    /// Road holding σ(x2 − z0): r.m.s. tyre deflection [mm].
    pub road_holding_mm: f64,
    /// r.m.s. suspension travel x1 − x2 [mm].
    pub travel_mm: f64,
    /// Mean drive power [W] (MRD electrical, FD hydraulic).
    pub power_w: f64,
    /// ISO 2631-1 comfort: r.m.s. of the Wk-weighted sprung-mass acceleration [m/s²].
    pub comfort_wk_ms2: f64,
    /// ISO 2631-1 vibration dose value of the Wk-weighted acceleration over the counted
    /// time [m/s^1.75] (it grows with the run's length as T^¼).
    pub vdv_m_s175: f64,
    /// Number of exchange steps that entered the indices.
    pub samples: u64,
}

/// Accumulates the indices over exchange steps; samples before the settling time are
/// skipped. The r.m.s. are about zero (displacements are from static equilibrium).
#[derive(Debug, Clone)]
pub struct IndexAccumulator {
    settle_time_s: f64,
    weighted: WeightedComfort,
    samples: u64,
    sum_accel_sq: f64,
    sum_tyre_sq: f64,
    sum_travel_sq: f64,
    sum_power: f64,
}

impl IndexAccumulator {
    /// An accumulator for steps `period_s` [s] apart that starts counting at
    /// `settle_time_s` (the Wk filter runs from the first step).
    pub fn new(settle_time_s: f64, period_s: f64) -> Self {
        IndexAccumulator {
            settle_time_s,
            weighted: WeightedComfort::new(period_s),
            samples: 0,
            sum_accel_sq: 0.0,
            sum_tyre_sq: 0.0,
            sum_travel_sq: 0.0,
            sum_power: 0.0,
        }
    }

    /// Adds the car state and damper record of one step.
    pub fn add(&mut self, state: &CarState, damper: &DamperOutput) {
        self.add_values(
            state.time_s,
            state.sprung_acceleration_m_s2,
            state.tyre_deflection_m,
            state.suspension_deflection_m,
            damper.drive_power_w,
        );
    }

    /// Adds one step's values: time [s], ẍ1 [m/s²], x2 − z0 [m], x1 − x2 [m], power [W].
    pub fn add_values(&mut self, time_s: f64, accel: f64, tyre: f64, travel: f64, power: f64) {
        // A step counts when it starts at or after the settling time; the small tolerance
        // keeps k·h = settle from being lost to rounding.
        let counted = time_s + 1e-12 >= self.settle_time_s;
        self.weighted.add(accel, counted);
        if !counted {
            return;
        }
        self.samples += 1;
        self.sum_accel_sq += accel * accel;
        self.sum_tyre_sq += tyre * tyre;
        self.sum_travel_sq += travel * travel;
        self.sum_power += power;
    }

    /// The indices so far (zeros before any sample).
    pub fn indices(&self) -> Indices {
        if self.samples == 0 {
            return Indices::default();
        }
        let n = self.samples as f64;
        Indices {
            comfort_ms2: (self.sum_accel_sq / n).sqrt(),
            road_holding_mm: 1e3 * (self.sum_tyre_sq / n).sqrt(),
            travel_mm: 1e3 * (self.sum_travel_sq / n).sqrt(),
            power_w: self.sum_power / n,
            comfort_wk_ms2: self.weighted.weighted_rms_m_s2(),
            vdv_m_s175: self.weighted.vdv_m_s175(),
            samples: self.samples,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rms_of_a_sampled_sine_is_amplitude_over_root_two() {
        let mut acc = IndexAccumulator::new(1.0, 1e-3);
        let n = 10_000;
        for k in 0..n {
            let t = k as f64 * 1e-3;
            let s = (std::f64::consts::TAU * 5.0 * t).sin();
            acc.add_values(t, 2.0 * s, 0.003 * s, 0.01 * s, 12.0);
        }
        let ix = acc.indices();
        assert_eq!(ix.samples, 9_000);
        assert!((ix.comfort_ms2 - 2.0 / 2f64.sqrt()).abs() < 1e-9);
        assert!((ix.road_holding_mm - 3.0 / 2f64.sqrt()).abs() < 1e-9);
        assert!((ix.travel_mm - 10.0 / 2f64.sqrt()).abs() < 1e-9);
        assert_eq!(ix.power_w, 12.0);
    }
}
