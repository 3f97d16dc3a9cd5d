//! Shared helpers of the physics tests: the project's parameter files, loaded as a user
//! would load them.
#![allow(dead_code)]

use std::path::PathBuf;

use dbw_physics::runner::Scenario;

/// The project's parameter files, in the order the CLI reads them.
pub fn param_files() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../params");
    dbw_physics::params::DEFAULT_FILES
        .iter()
        .map(|f| dir.join(f))
        .collect()
}

/// The default scenario with `(node, "key:=value")` overrides.
pub fn scenario(overrides: &[(&str, &str)], duration_s: f64) -> Scenario {
    let mut owned: Vec<(&str, String)> =
        overrides.iter().map(|(n, t)| (*n, t.to_string())).collect();
    owned.push(("quarter_car", format!("duration_s:={duration_s:?}")));
    match Scenario::load(&param_files(), &owned) {
        Ok(s) => s,
        Err(e) => panic!("the project's parameters do not load: {e}"),
    }
}

/// Overrides that select a damper and a control law on both nodes.
pub fn damper_and_law(damper: &str, law: &str) -> Vec<(&'static str, String)> {
    vec![
        ("damper", format!("damper_type:={damper}")),
        ("controller", format!("actuator:={damper}")),
        ("controller", format!("law:={law}")),
    ]
}

/// [`scenario`] for a damper, a law and extra overrides.
pub fn scenario_with(damper: &str, law: &str, extra: &[(&str, &str)], duration_s: f64) -> Scenario {
    let mut all: Vec<(&str, String)> = damper_and_law(damper, law);
    all.extend(extra.iter().map(|(n, t)| (*n, t.to_string())));
    all.push(("quarter_car", format!("duration_s:={duration_s:?}")));
    match Scenario::load(&param_files(), &all) {
        Ok(s) => s,
        Err(e) => panic!("the project's parameters do not load: {e}"),
    }
}

/// Least-squares amplitude of the component at `f_hz` of samples `y` taken every `h`
/// seconds from time `t0` (fits a·sin + b·cos + c).
pub fn amplitude_at(y: &[f64], t0: f64, h: f64, f_hz: f64) -> f64 {
    let w = std::f64::consts::TAU * f_hz;
    // Normal equations of [sin, cos, 1].
    let mut ata = [[0.0f64; 3]; 3];
    let mut aty = [0.0f64; 3];
    for (k, &v) in y.iter().enumerate() {
        let t = t0 + k as f64 * h;
        let row = [(w * t).sin(), (w * t).cos(), 1.0];
        for i in 0..3 {
            aty[i] += row[i] * v;
            for j in 0..3 {
                ata[i][j] += row[i] * row[j];
            }
        }
    }
    let m = nalgebra::Matrix3::from_fn(|i, j| ata[i][j]);
    let b = nalgebra::Vector3::new(aty[0], aty[1], aty[2]);
    let x = m
        .lu()
        .solve(&b)
        .expect("the fit's normal equations are regular");
    (x[0] * x[0] + x[1] * x[1]).sqrt()
}
