//! The models against the simulator's own functions, the sub-step's convergence, and the
//! parameter file's round trip through the project's loader.

use std::path::{Path, PathBuf};

use dbw_ident::data::{Test, load_mrd};
use dbw_ident::fd::FdIdent;
use dbw_ident::model::{ForceModel, MAX_STEP_STIFFNESS};
use dbw_ident::mrd::MrdIdent;
use dbw_physics::damper::MrdModel;
use dbw_physics::params::DamperKind;

/// The project's damper parameters (the coil and hydraulics a bench fit does not touch).
fn template() -> dbw_physics::params::DamperParams {
    dbw_ident::damper_template(&dbw_physics::params::default_param_files())
        .expect("the project's parameters load")
}

/// A fitted-looking MRD point, with a fast-flipping shape (β/A = −2) to stress the sub-step.
const P: [f64; 10] = [
    90.0, 730.0, 1500.0, 8800.0, 650.0, 60.0, 0.5, 5000.0, -2.0, 1.3,
];

fn mrd_tests() -> Vec<Test> {
    load_mrd(&dbw_ident::default_data_dir()).expect("the published data load")
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn the_separable_form_equals_the_simulators_force() {
    let model = MrdIdent::new(&template().mrd);
    let tests = mrd_tests();
    let t = tests
        .iter()
        .find(|t| t.name == "5mm3Hz0x75A")
        .expect("test");
    let f = model.simulate(&P, t, t.len());
    let b = model.basis(&P, t, t.len()).expect("separable");
    let lin = model.linear_params();
    let worst = (0..t.len())
        .map(|k| {
            let g: f64 = b.rest[k]
                + lin
                    .iter()
                    .enumerate()
                    .map(|(a, &i)| P[i] * b.columns[a][k])
                    .sum::<f64>();
            (g - f[k]).abs()
        })
        .fold(0.0, f64::max);
    assert!(worst < 1e-9 * rms(&f), "worst difference {worst} N");
    // And simulate is MrdModel::force on the same z: at z = 0 the force is the elastic,
    // viscous and constant part alone.
    let m = MrdModel::new(&model.mrd_params(&P));
    let (x, v) = (t.displacement_m[0], t.velocity_m_s[0]);
    assert!((f[0] - m.force(x, v, 0.0, 0.75)).abs() < 1e-12);
}

#[test]
fn a_four_times_finer_substep_changes_the_trace_by_less_than_a_thousandth() {
    let coarse = MrdIdent::new(&template().mrd);
    let fine = MrdIdent::new(&template().mrd).with_max_step(MAX_STEP_STIFFNESS / 4.0);
    let tests = mrd_tests();
    for name in ["2mm5Hz1A", "25mm0x5Hz1A", "10mm1Hz0A"] {
        let t = tests.iter().find(|t| t.name == name).expect("test");
        let a = coarse.simulate(&P, t, t.len());
        let b = fine.simulate(&P, t, t.len());
        let diff: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
        assert!(
            rms(&diff) < 1e-3 * rms(&b),
            "{name}: {} of {}",
            rms(&diff),
            rms(&b)
        );
    }
    let fd = FdIdent::new(false, &template().fd, 36.0 * dbw_ident::data::N_PER_LBF);
    let fd_fine = FdIdent::new(false, &template().fd, 36.0 * dbw_ident::data::N_PER_LBF)
        .with_max_step(MAX_STEP_STIFFNESS / 4.0);
    let fd_tests = dbw_ident::data::load_fd(&dbw_ident::default_data_dir()).expect("fd data");
    let t = fd_tests
        .iter()
        .find(|t| t.name == "dataset-3__1Hz30lbtension1amplitude")
        .expect("fd test");
    let q = [70.0, 0.0, 300.0, -1.0, 1.5];
    let (a, b) = (
        fd.simulate(&q, t, t.len()),
        fd_fine.simulate(&q, t, t.len()),
    );
    let diff: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
    assert!(rms(&diff) < 1e-3 * rms(&b));
}

fn project_param_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params");
    dbw_physics::params::DEFAULT_FILES
        .iter()
        .map(|f| dir.join(f))
        .collect()
}

#[test]
fn the_parameter_file_loads_after_the_projects_files_with_the_fitted_values() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("mrd-params.yaml");
    let model = MrdIdent::new(&template().mrd);
    // A value that prints in exponent form must still read back as a float.
    let mut p = P;
    p[dbw_ident::mrd::K01] = 1e-5;
    let keys = model.file_keys(&p);
    let header = vec!["test header".to_string()];
    let params =
        dbw_ident::paramfile::write_and_verify(&path, &header, &keys, &project_param_files())
            .expect("the written file loads");
    assert_eq!(
        params.damper_type,
        DamperKind::Mrd,
        "damper_type is not a key the fit changes"
    );
    assert_eq!(params.mrd.hysteretic_force_n_per_a, 730.0);
    assert_eq!(params.mrd.stiffness_n_per_m_per_a, 1e-5);
    assert_eq!(params.mrd.bouc_wen.a_per_m, 5000.0);
    assert!((params.mrd.bouc_wen.beta_per_m + 10000.0).abs() < 1e-9);
    assert!((params.mrd.bouc_wen.gamma_per_m - 15000.0).abs() < 1e-9);
    // Only the fitted keys are in the file: the coil and f0 keep the project's values.
    let text = std::fs::read_to_string(&path).expect("read");
    assert!(
        text.starts_with("# test header\ndamper:\n  ros__parameters:\n    mrd:\n"),
        "{text}"
    );
    assert!(!text.contains("coil_time_constant_s") && !text.contains("gas_force_n"));
    assert_eq!(params.mrd.coil_time_constant_s, 0.010);

    let fd_path = dir.path().join("fd-params.yaml");
    let fd = FdIdent::new(false, &template().fd, 36.0 * dbw_ident::data::N_PER_LBF);
    let q = [70.0, 0.0, 300.0, -1.0, 1.5];
    let loaded = dbw_ident::paramfile::write_and_verify(
        &fd_path,
        &header,
        &fd.file_keys(&q),
        &project_param_files(),
    )
    .expect("the FD file loads");
    assert_eq!(loaded.fd.bouc_wen.a_per_m, 300.0);
    assert_eq!(loaded.fd.bouc_wen.n, 1.5);

    // A shape the simulator refuses (β > γ) is caught on writing, naming the file.
    let mut bad = P;
    bad[dbw_ident::mrd::BETA_FRACTION] = 0.8;
    let err = dbw_ident::paramfile::write_and_verify(
        &path,
        &header,
        &model.file_keys(&bad),
        &project_param_files(),
    )
    .expect_err("beta > gamma must not load");
    assert!(err.to_string().contains("mrd-params.yaml"), "{err}");
}
