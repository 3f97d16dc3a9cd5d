//! What a measured run looks like: the simulation's records as a car's sensors would log
//! them, with white Gaussian noise on every measured channel and the model's internal
//! states (the Bouc-Wen z) blanked, since no sensor gives them.

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha20Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::runner::StepRecord;

/// The standard deviation of each sensor's noise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorNoise {
    /// Accelerometers, sprung and unsprung [m/s²].
    pub acceleration_m_s2: f64,
    /// Displacement sensors: body, wheel, suspension deflection, tyre deflection [m].
    pub displacement_m: f64,
    /// Velocity estimates: body, wheel, suspension [m/s].
    pub velocity_m_s: f64,
    /// The damper's load cell [N].
    pub force_n: f64,
    /// The coil current sensor [A].
    pub current_a: f64,
    /// Pressure transducers, actuator and supply [Pa].
    pub pressure_pa: f64,
    /// The valve spool's position sensor [m].
    pub spool_m: f64,
    /// The road profile's height [m].
    pub road_m: f64,
    /// The road profile's rate [m/s].
    pub road_rate_m_s: f64,
}

/// Why a noise file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum NoiseError {
    /// The file could not be read.
    #[error("{file}: cannot read the noise file: {source}")]
    Read {
        /// The file.
        file: std::path::PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The file does not hold a noise description.
    #[error("{file}: {message}")]
    Invalid {
        /// The file.
        file: std::path::PathBuf,
        /// What is wrong (the key, what was expected).
        message: String,
    },
}

impl SensorNoise {
    /// No noise at all.
    pub fn none() -> SensorNoise {
        SensorNoise {
            acceleration_m_s2: 0.0,
            displacement_m: 0.0,
            velocity_m_s: 0.0,
            force_n: 0.0,
            current_a: 0.0,
            pressure_pa: 0.0,
            spool_m: 0.0,
            road_m: 0.0,
            road_rate_m_s: 0.0,
        }
    }

    /// Reads a YAML mapping of the fields above (every one, in the units of its name).
    pub fn from_file(path: &Path) -> Result<SensorNoise, NoiseError> {
        let text = std::fs::read_to_string(path).map_err(|source| NoiseError::Read {
            file: path.to_path_buf(),
            source,
        })?;
        let noise: SensorNoise =
            serde_norway::from_str(&text).map_err(|e| NoiseError::Invalid {
                file: path.to_path_buf(),
                message: e.to_string(),
            })?;
        for (key, v) in noise.fields() {
            if !(v.is_finite() && v >= 0.0) {
                return Err(NoiseError::Invalid {
                    file: path.to_path_buf(),
                    message: format!("`{key}` is {v}; expected a standard deviation >= 0"),
                });
            }
        }
        Ok(noise)
    }

    /// Every field with its name.
    pub fn fields(&self) -> [(&'static str, f64); 9] {
        [
            ("acceleration_m_s2", self.acceleration_m_s2),
            ("displacement_m", self.displacement_m),
            ("velocity_m_s", self.velocity_m_s),
            ("force_n", self.force_n),
            ("current_a", self.current_a),
            ("pressure_pa", self.pressure_pa),
            ("spool_m", self.spool_m),
            ("road_m", self.road_m),
            ("road_rate_m_s", self.road_rate_m_s),
        ]
    }
}

/// Adds the sensors' noise to records, from a seeded generator.
#[derive(Debug, Clone)]
pub struct Measurement {
    noise: SensorNoise,
    rng: ChaCha20Rng,
    quantised: Vec<(&'static str, f64)>,
}

/// The car-state fields a logger may quantise, by name.
pub const QUANTISABLE: [&str; 9] = [
    "sprung_displacement_m",
    "sprung_velocity_m_s",
    "unsprung_displacement_m",
    "unsprung_velocity_m_s",
    "sprung_acceleration_m_s2",
    "unsprung_acceleration_m_s2",
    "suspension_deflection_m",
    "suspension_velocity_m_s",
    "tyre_deflection_m",
];

fn field_mut<'a>(s: &'a mut crate::signals::CarState, name: &str) -> Option<&'a mut f64> {
    Some(match name {
        "sprung_displacement_m" => &mut s.sprung_displacement_m,
        "sprung_velocity_m_s" => &mut s.sprung_velocity_m_s,
        "unsprung_displacement_m" => &mut s.unsprung_displacement_m,
        "unsprung_velocity_m_s" => &mut s.unsprung_velocity_m_s,
        "sprung_acceleration_m_s2" => &mut s.sprung_acceleration_m_s2,
        "unsprung_acceleration_m_s2" => &mut s.unsprung_acceleration_m_s2,
        "suspension_deflection_m" => &mut s.suspension_deflection_m,
        "suspension_velocity_m_s" => &mut s.suspension_velocity_m_s,
        "tyre_deflection_m" => &mut s.tyre_deflection_m,
        _ => return None,
    })
}

impl Measurement {
    /// The sensors with `noise`, their noise drawn from `seed`.
    pub fn new(noise: SensorNoise, seed: u64) -> Measurement {
        Measurement {
            noise,
            rng: ChaCha20Rng::seed_from_u64(seed),
            quantised: Vec::new(),
        }
    }

    /// The same sensors with the car-state field `field` (one of [`QUANTISABLE`]) logged
    /// quantised in steps of `step` after its noise (an ADC of coarse resolution); None for
    /// an unknown field.
    pub fn with_quantised(mut self, field: &str, step: f64) -> Option<Self> {
        let name = QUANTISABLE.iter().find(|n| **n == field)?;
        self.quantised.push((name, step));
        Some(self)
    }

    fn draw(&mut self, sigma: f64) -> f64 {
        if sigma > 0.0 {
            Normal::new(0.0, sigma).map_or(0.0, |n| n.sample(&mut self.rng))
        } else {
            0.0
        }
    }

    /// The car state as the sensors log it.
    pub fn state(&mut self, s: &crate::signals::CarState) -> crate::signals::CarState {
        let n = self.noise;
        let mut out = *s;
        out.sprung_displacement_m += self.draw(n.displacement_m);
        out.sprung_velocity_m_s += self.draw(n.velocity_m_s);
        out.unsprung_displacement_m += self.draw(n.displacement_m);
        out.unsprung_velocity_m_s += self.draw(n.velocity_m_s);
        out.sprung_acceleration_m_s2 += self.draw(n.acceleration_m_s2);
        out.unsprung_acceleration_m_s2 += self.draw(n.acceleration_m_s2);
        out.suspension_deflection_m += self.draw(n.displacement_m);
        out.suspension_velocity_m_s += self.draw(n.velocity_m_s);
        out.tyre_deflection_m += self.draw(n.displacement_m);
        for (name, step) in &self.quantised {
            if let Some(v) = field_mut(&mut out, name)
                && *step > 0.0
            {
                *v = (*v / step).round() * step;
            }
        }
        out
    }

    /// A record as a car's logger holds it: noise on every measured channel (the car state
    /// only if `state_too`: a state that went through [`Measurement::state`] in the loop
    /// already has it), no Bouc-Wen z (NaN: nothing measures it).
    pub fn record(&mut self, r: &StepRecord, state_too: bool) -> StepRecord {
        let n = self.noise;
        let mut out = *r;
        if state_too {
            out.state = self.state(&r.state);
        }
        out.road.z0_m += self.draw(n.road_m);
        out.road.z0_rate_m_s += self.draw(n.road_rate_m_s);
        out.damper.force_n += self.draw(n.force_n);
        out.damper.hysteresis_z = f64::NAN;
        match out.damper.kind {
            crate::params::DamperKind::Mrd => {
                out.damper.current_a += self.draw(n.current_a);
            }
            crate::params::DamperKind::Fd => {
                out.damper.spool_position_m += self.draw(n.spool_m);
                out.damper.actuator_pressure_pa += self.draw(n.pressure_pa);
                out.damper.supply_pressure_pa += self.draw(n.pressure_pa);
            }
            crate::params::DamperKind::Passive => {}
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_project_noise_file_loads_and_the_noise_has_its_size() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/sensor-noise.yaml");
        let noise = SensorNoise::from_file(&path).expect("params/sensor-noise.yaml loads");
        assert!(noise.force_n > 0.0);
        let mut m = Measurement::new(noise, 7);
        let s = crate::signals::CarState::default();
        let n = 20_000;
        let var: f64 = (0..n)
            .map(|_| m.state(&s).sprung_acceleration_m_s2.powi(2))
            .sum::<f64>()
            / n as f64;
        let rel = var.sqrt() / noise.acceleration_m_s2 - 1.0;
        assert!(rel.abs() < 0.03, "sample sigma off by {rel}");
    }

    #[test]
    fn a_bad_noise_file_names_the_key() {
        let dir = std::env::temp_dir().join(format!("dbw-noise-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("tmp");
        let path = dir.join("noise.yaml");
        std::fs::write(&path, "acceleration_m_s2: 0.02\n").expect("write");
        let err = SensorNoise::from_file(&path).expect_err("missing keys");
        assert!(err.to_string().contains("missing field"), "{err}");
        let text = "acceleration_m_s2: -1\ndisplacement_m: 0\nvelocity_m_s: 0\nforce_n: 0\ncurrent_a: 0\npressure_pa: 0\nspool_m: 0\nroad_m: 0\nroad_rate_m_s: 0\n";
        std::fs::write(&path, text).expect("write");
        let err = SensorNoise::from_file(&path).expect_err("negative");
        assert!(err.to_string().contains("acceleration_m_s2"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
