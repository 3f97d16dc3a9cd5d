//! Recovery: forces made by our own MRD and FD models with known parameters and noise are
//! fitted back to within 2 % of every parameter; the same seed gives the same parameters.

use std::path::PathBuf;

use dbw_ident::data::{Drive, Excitation, Family, Test, VelocitySource};
use dbw_ident::fd::FdIdent;
use dbw_ident::fit::{FitConfig, fit};
use dbw_ident::model::ForceModel;
use dbw_ident::mrd::MrdIdent;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;

/// The project's damper parameters (the coil and hydraulics a bench fit does not touch).
fn template() -> dbw_physics::params::DamperParams {
    dbw_ident::damper_template(&dbw_physics::params::default_param_files())
        .expect("the project's parameters load")
}

/// A displacement-controlled sinusoid sampled at `dt_s`, four cycles long, with its exact
/// velocity and a zero force (filled in by the caller).
fn sinusoid(
    name: &str,
    family: Family,
    amplitude_m: f64,
    frequency_hz: f64,
    drive: Drive,
    dt_s: f64,
) -> Test {
    let n = (4.0 / frequency_hz / dt_s).round() as usize + 1;
    let w = std::f64::consts::TAU * frequency_hz;
    let time_s: Vec<f64> = (0..n).map(|k| k as f64 * dt_s).collect();
    Test {
        name: name.into(),
        file: PathBuf::from(name),
        family,
        dataset: "synthetic".into(),
        excitation: Excitation::Sinusoid {
            amplitude_m,
            frequency_hz,
        },
        drive,
        displacement_m: time_s.iter().map(|t| amplitude_m * (w * t).sin()).collect(),
        velocity_m_s: time_s
            .iter()
            .map(|t| amplitude_m * w * (w * t).cos())
            .collect(),
        force_n: vec![0.0; n],
        time_s,
        velocity_source: VelocitySource::Column,
        force_smoothing_samples: 1,
        drive_trace: None,
    }
}

/// Fills each test's force with the model's plus white Gaussian noise of `noise` times the
/// test's r.m.s. force (Box-Muller on a seeded ChaCha20).
fn synthesise(model: &dyn ForceModel, p: &[f64], tests: &mut [Test], noise: f64, seed: u64) {
    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    for t in tests.iter_mut() {
        let f = model.simulate(p, t, t.len());
        let rms = (f.iter().map(|x| x * x).sum::<f64>() / f.len() as f64).sqrt();
        t.force_n = f
            .iter()
            .map(|x| {
                let (u1, u2) = (rng.random::<f64>().max(1e-300), rng.random::<f64>());
                let g = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                x + noise * rms * g
            })
            .collect();
    }
}

fn assert_recovered(model: &dyn ForceModel, truth: &[f64], fitted: &[f64]) {
    for (s, (t, f)) in model.params().iter().zip(truth.iter().zip(fitted)) {
        if s.is_fixed() {
            assert_eq!(t, f, "{} is fixed", s.name);
            continue;
        }
        let rel = (f - t).abs() / t.abs();
        assert!(
            rel < 0.02,
            "{}: fitted {f}, true {t} ({:.2} %)",
            s.name,
            100.0 * rel
        );
    }
}

#[test]
fn mrd_parameters_are_recovered_from_noisy_synthetic_tests() {
    let model = MrdIdent::new(&template().mrd);
    // Every parameter has a visible effect: α0, α1 on the yield force; c00, c01 on the
    // post-yield slope; k00, k01 on the loop's tilt; f0 the offset; A, β/A, n the shape.
    let truth = [
        150.0, 900.0, 1200.0, 2500.0, 3000.0, 4000.0, 40.0, 1500.0, 0.2, 1.6,
    ];
    let mut tests = Vec::new();
    for &(amp, freq) in &[(0.010, 1.0), (0.025, 0.5), (0.005, 3.0)] {
        for &i in &[0.0, 0.5, 1.0] {
            tests.push(sinusoid(
                &format!("{amp}m{freq}Hz{i}A"),
                Family::Mrd,
                amp,
                freq,
                Drive::CurrentA(i),
                2e-3,
            ));
        }
    }
    synthesise(&model, &truth, &mut tests, 0.005, 11);
    let refs: Vec<&Test> = tests.iter().collect();
    let cfg = FitConfig {
        seed: 3,
        ..FitConfig::default()
    };
    let a = fit(&model, &refs, &cfg).expect("fit");
    assert_recovered(&model, &truth, &a.params);
    // Each fitted value lies within four of its standard errors of the truth.
    for (e, t) in a.estimates.iter().zip(&truth) {
        let se = e
            .standard_error
            .expect("every parameter is inside its bounds");
        assert!(
            (e.value - t).abs() < 4.0 * se,
            "{}: {} ± {se}, true {t}",
            e.name,
            e.value
        );
    }
    let b = fit(&model, &refs, &FitConfig { threads: 1, ..cfg }).expect("refit");
    assert_eq!(
        a.params, b.params,
        "the same seed must give the same parameters"
    );
}

#[test]
fn fd_parameters_are_recovered_with_the_offset_across_tensions() {
    let model = FdIdent::new(true, &template().fd, 36.0 * dbw_ident::data::N_PER_LBF);
    let lbf = dbw_ident::data::N_PER_LBF;
    let truth = [60.0, 1500.0, 400.0, -0.5, 1.3];
    let mut tests = Vec::new();
    for &(amp, freq) in &[(0.0254, 0.5), (0.0127, 1.0)] {
        for &t_lb in &[0.0, 30.0, 36.0] {
            tests.push(sinusoid(
                &format!("{amp}m{freq}Hz{t_lb}lb"),
                Family::Fd,
                amp,
                freq,
                Drive::TensionN(t_lb * lbf),
                1.0 / 256.0,
            ));
        }
    }
    synthesise(&model, &truth, &mut tests, 0.005, 5);
    let refs: Vec<&Test> = tests.iter().collect();
    let out = fit(&model, &refs, &FitConfig::default()).expect("fit");
    assert_recovered(&model, &truth, &out.params);
}

/// Regression (the publishers' smoothing): forces recorded through a moving average over a
/// tenth of a period are fitted back within 2 % only when the model's force goes through
/// the same filter; compared unsmoothed, the fit is biased (the filter blunts the Bouc-Wen
/// knee, which the fit then reads as a softer shape).
#[test]
fn mrd_parameters_are_recovered_through_the_publishers_smoothing() {
    let model = MrdIdent::new(&template().mrd);
    let truth = [
        150.0, 900.0, 1200.0, 2500.0, 3000.0, 4000.0, 40.0, 1500.0, 0.2, 1.6,
    ];
    let dt = 2e-3;
    let mut tests = Vec::new();
    for &(amp, freq) in &[(0.010, 1.0), (0.025, 0.5), (0.005, 3.0)] {
        for &i in &[0.0, 0.5, 1.0] {
            let mut t = sinusoid(
                &format!("{amp}m{freq}Hz{i}A"),
                Family::Mrd,
                amp,
                freq,
                Drive::CurrentA(i),
                dt,
            );
            t.force_smoothing_samples = dbw_ident::data::smoothing_window(freq, dt);
            tests.push(t);
        }
    }
    synthesise(&model, &truth, &mut tests, 0.005, 12);
    for t in tests.iter_mut() {
        t.force_n = t.as_measured(&t.force_n);
    }
    let cfg = FitConfig {
        seed: 4,
        ..FitConfig::default()
    };
    let refs: Vec<&Test> = tests.iter().collect();
    let with_filter = fit(&model, &refs, &cfg).expect("fit");
    assert_recovered(&model, &truth, &with_filter.params);

    let unfiltered: Vec<Test> = tests
        .iter()
        .map(|t| Test {
            force_smoothing_samples: 1,
            ..t.clone()
        })
        .collect();
    let refs: Vec<&Test> = unfiltered.iter().collect();
    let without = fit(&model, &refs, &cfg).expect("fit without the filter");
    let worst = model
        .params()
        .iter()
        .zip(truth.iter().zip(&without.params))
        .map(|(s, (t, f))| (s.name.clone(), (f - t).abs() / t.abs()))
        .fold(
            ("".to_string(), 0.0f64),
            |a, b| if b.1 > a.1 { b } else { a },
        );
    assert!(
        worst.1 > 0.05,
        "ignoring the smoothing should bias the fit; worst parameter error {} {:.2} %",
        worst.0,
        100.0 * worst.1
    );
    assert!(
        without.cost > 2.0 * with_filter.cost,
        "cost without the filter {} vs with {}",
        without.cost,
        with_filter.cost
    );
}
