//! Bench recovery: forces made by the damper model with one effect of the bench library
//! and measurement noise are diagnosed to that effect, its size within 10 %; forces made
//! without one give `none`.

use std::path::PathBuf;

use dbw_diagnose::Status;
use dbw_diagnose::bench::{BenchDiagnosis, BenchOptions, diagnose_bench};
use dbw_ident::data::{Drive, DriveQuantity, DriveTrace, Excitation, Family, Test, VelocitySource};
use dbw_ident::fd::FdIdent;
use dbw_ident::fit::FitConfig;
use dbw_ident::model::ForceModel;
use dbw_ident::mrd::MrdIdent;
use dbw_physics::effects::{EffectInfo, effect};
use dbw_physics::params::{DamperParams, default_param_files};
use rand::SeedableRng;
use rand_chacha::ChaCha20Rng;
use rand_distr::{Distribution, Normal};

fn template() -> DamperParams {
    dbw_ident::damper_template(&default_param_files()).expect("the project's parameters")
}

/// A sinusoid of `cycles` cycles at 1 kHz with its exact velocity.
fn sinusoid(name: &str, family: Family, amp: f64, freq: f64, drive: Drive, cycles: f64) -> Test {
    let dt = 1e-3;
    let n = (cycles / freq / dt).round() as usize + 1;
    let w = std::f64::consts::TAU * freq;
    let time_s: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
    Test {
        name: name.into(),
        file: PathBuf::from(name),
        family,
        dataset: "synthetic".into(),
        excitation: Excitation::Sinusoid {
            amplitude_m: amp,
            frequency_hz: freq,
        },
        drive,
        displacement_m: time_s.iter().map(|t| amp * (w * t).sin()).collect(),
        velocity_m_s: time_s.iter().map(|t| amp * w * (w * t).cos()).collect(),
        force_n: vec![0.0; n],
        time_s,
        velocity_source: VelocitySource::Column,
        force_smoothing_samples: 1,
        drive_trace: None,
    }
}

/// The MRD's bench tests: two strokes at five currents (trained at 0, 0.5 and 1 A: a
/// current dependence needs three currents to show its curvature; validated at 0.25 and
/// 0.75 A, as the real data's `current` rule), and (for drive effects) two strokes under a
/// stepped current command.
fn mrd_tests(commanded: bool) -> Vec<Test> {
    let mut v = Vec::new();
    for &(amp, f) in &[(0.01, 1.0), (0.005, 3.0)] {
        for &i in &[0.0, 0.25, 0.5, 0.75, 1.0] {
            v.push(sinusoid(
                &format!("{amp}m-{f}Hz-{i}A"),
                Family::Mrd,
                amp,
                f,
                Drive::CurrentA(i),
                3.0,
            ));
        }
    }
    if commanded {
        for (name, f) in [("stepped-a", 2.0), ("stepped-b", 1.0)] {
            let mut t = sinusoid(name, Family::Mrd, 0.01, f, Drive::CurrentA(0.0), 4.0);
            // A current command stepping every 80 ms between 0.1 and 1.1 A.
            let values: Vec<f64> = t
                .time_s
                .iter()
                .map(|s| {
                    if ((s / 0.08) as usize) % 2 == 0 {
                        0.1
                    } else {
                        1.1
                    }
                })
                .collect();
            t.drive = Drive::CurrentA(1.1);
            t.drive_trace = Some(DriveTrace {
                quantity: DriveQuantity::Current,
                values,
                commanded: true,
            });
            v.push(t);
        }
    }
    v
}

fn fd_tests() -> Vec<Test> {
    let lbf = dbw_ident::data::N_PER_LBF;
    let mut v = Vec::new();
    for &(amp, f) in &[(0.0254, 0.5), (0.0127, 1.0), (0.02, 2.0)] {
        for &t_lb in &[10.0, 30.0, 50.0] {
            v.push(sinusoid(
                &format!("{amp}m-{f}Hz-{t_lb}lb"),
                Family::Fd,
                amp,
                f,
                Drive::TensionN(t_lb * lbf),
                3.0,
            ));
        }
    }
    v
}

/// Fills each test's force with `model` at `p` plus 0.5 % white noise.
fn synthesise(model: &dyn ForceModel, p: &[f64], tests: &mut [Test]) {
    let mut rng = ChaCha20Rng::seed_from_u64(17);
    for t in tests.iter_mut() {
        let f = model.simulate(p, t, t.len());
        let rms = (f.iter().map(|x| x * x).sum::<f64>() / f.len() as f64).sqrt();
        let noise = Normal::new(0.0, 0.005 * rms.max(1.0)).expect("sigma");
        t.force_n = f.iter().map(|x| x + noise.sample(&mut rng)).collect();
    }
}

const MRD_TRUE: [f64; 10] = [
    120.0, 800.0, 900.0, 3000.0, 1500.0, 0.0, 20.0, 3000.0, -0.5, 1.2,
];
const FD_TRUE: [f64; 5] = [4.0, 60.0, 800.0, 0.0, 1.3];

fn diagnose(family: Family, tests: Vec<Test>, validate: &str) -> BenchDiagnosis {
    let opts = BenchOptions {
        family,
        tests,
        train: Some("name~-".to_string()),
        validate: Some(validate.into()),
        effects: None,
        max_effects: 1,
        fit: FitConfig {
            generations: 25,
            ..FitConfig::default()
        },
        param_files: default_param_files(),
    };
    diagnose_bench(&opts).expect("the diagnosis runs")
}

fn mrd_case(name: &str, values: &[f64]) {
    let info: &'static EffectInfo = effect(name).expect("an effect");
    let commanded = info.block == dbw_physics::effects::Block::Drive;
    let model = MrdIdent::new(&template().mrd).with_effects(&[info]);
    let mut p = MRD_TRUE.to_vec();
    p.extend_from_slice(values);
    let mut tests = mrd_tests(commanded);
    synthesise(&model, &p, &mut tests);
    // Validate at 0.25 and 0.75 A (and on the second stepped test).
    let d = diagnose(
        Family::Mrd,
        tests
            .into_iter()
            .map(|mut t| {
                if t.name.contains("-0.25A") || t.name.contains("-0.75A") || t.name == "stepped-b" {
                    t.name = t.name.replace('-', "_");
                }
                t
            })
            .collect(),
        "rest",
    );
    check(&d, info, values);
}

fn check(d: &BenchDiagnosis, info: &EffectInfo, values: &[f64]) {
    assert_eq!(
        d.status,
        Status::Explained,
        "{}: {} ({:?})",
        info.name,
        d.reason,
        d.candidates
    );
    let found = d.effects.first().expect("an effect");
    assert_eq!(found.info.name, info.name);
    for ((p, want), got) in info.parameters.iter().zip(values).zip(&found.values) {
        let rel = ((got - want) / want).abs();
        assert!(rel < 0.1, "{}: {} = {got}, true {want}", info.name, p.name);
    }
}

#[test]
fn bench_without_an_effect_is_none() {
    let model = MrdIdent::new(&template().mrd);
    let mut tests = mrd_tests(false);
    synthesise(&model, &MRD_TRUE, &mut tests);
    let d = diagnose(
        Family::Mrd,
        tests
            .into_iter()
            .map(|mut t| {
                if t.name.contains("-0.25A") || t.name.contains("-0.75A") {
                    t.name = t.name.replace('-', "_");
                }
                t
            })
            .collect(),
        "rest",
    );
    assert_eq!(d.status, Status::None, "{} {:?}", d.reason, d.candidates);
    assert!(d.effects.is_empty());
}

#[test]
fn bench_mount_compliance() {
    mrd_case("mount_compliance", &[3e5]);
}

#[test]
fn bench_magnetic_saturation() {
    mrd_case("magnetic_saturation", &[0.6]);
}

#[test]
fn bench_inner_dashpot() {
    mrd_case("inner_dashpot", &[8000.0, 6000.0]);
}

#[test]
fn bench_fluid_inertia() {
    mrd_case("fluid_inertia", &[20.0]);
}

#[test]
fn bench_current_exponent() {
    mrd_case("current_exponent", &[1.5]);
}

#[test]
fn bench_seal_friction() {
    mrd_case("seal_friction", &[60.0]);
}

#[test]
fn bench_asymmetric_damping() {
    mrd_case("asymmetric_damping", &[1.7]);
}

#[test]
fn bench_thermal_fade() {
    mrd_case("thermal_fade", &[60.0]);
}

#[test]
fn bench_yield_saturation() {
    mrd_case("yield_saturation", &[0.5]);
}

#[test]
fn bench_bouc_wen_current() {
    // A stiffer pre-yield at higher current, the exponent unchanged. The exponent's own
    // dependence trades off against the shape's β/A on data like these, so only the
    // slope of A is checked.
    let info = effect("bouc_wen_current").expect("an effect");
    let model = MrdIdent::new(&template().mrd).with_effects(&[info]);
    let mut p = MRD_TRUE.to_vec();
    p.extend_from_slice(&[2000.0, 0.0]);
    let mut tests = mrd_tests(false);
    synthesise(&model, &p, &mut tests);
    let d = diagnose(Family::Mrd, validation_renamed(tests), "rest");
    assert_eq!(
        d.status,
        Status::Explained,
        "{} {:?}",
        d.reason,
        d.candidates
    );
    let found = d.effects.first().expect("an effect");
    assert_eq!(found.info.name, "bouc_wen_current");
    let slope = found.values[0];
    assert!((slope / 2000.0 - 1.0).abs() < 0.1, "dA/di = {slope}");
}

/// The validation tests (0.25 and 0.75 A, the second stepped test) renamed so that the
/// training rule `name~-` leaves them out.
fn validation_renamed(tests: Vec<Test>) -> Vec<Test> {
    tests
        .into_iter()
        .map(|mut t| {
            if t.name.contains("-0.25A") || t.name.contains("-0.75A") || t.name == "stepped-b" {
                t.name = t.name.replace('-', "_");
            }
            t
        })
        .collect()
}

#[test]
fn bench_coil_lag_on_a_stepped_command() {
    mrd_case("coil_lag", &[0.02]);
}

/// The loader cannot tell a command column from a measured one, only read its label: the
/// diagnosis says which it took the stepped tests' current for, beside the lag it finds.
#[test]
fn bench_says_what_it_took_the_drive_column_for() {
    let info = effect("coil_lag").expect("an effect");
    let model = MrdIdent::new(&template().mrd).with_effects(&[info]);
    let mut p = MRD_TRUE.to_vec();
    p.push(0.02);
    let mut tests = mrd_tests(true);
    synthesise(&model, &p, &mut tests);
    let d = diagnose(Family::Mrd, validation_renamed(tests), "rest");
    check(&d, info, &[0.02]);
    let said = d
        .notes
        .iter()
        .find(|n| n.contains("read the varying drive column as the drive's command"))
        .unwrap_or_else(|| panic!("{:?}", d.notes));
    assert!(
        said.contains("stepped-a") && said.contains("stepped_b"),
        "{said}"
    );
}

#[test]
fn bench_command_delay_on_a_stepped_command() {
    mrd_case("command_delay", &[0.008]);
}

#[test]
fn bench_coil_slew_limit_on_a_stepped_command() {
    mrd_case("coil_slew_limit", &[40.0]);
}

fn fd_case(name: &str, values: &[f64]) {
    let info = effect(name).expect("an effect");
    let lbf = dbw_ident::data::N_PER_LBF;
    let model = FdIdent::new(true, &template().fd, 50.0 * lbf).with_effects(&[info]);
    let mut p = FD_TRUE.to_vec();
    p.extend_from_slice(values);
    let mut tests = fd_tests();
    synthesise(&model, &p, &mut tests);
    let d = diagnose(
        Family::Fd,
        tests
            .into_iter()
            .map(|mut t| {
                if t.name.contains("-30lb") {
                    t.name = t.name.replace('-', "_");
                }
                t
            })
            .collect(),
        "rest",
    );
    check(&d, info, values);
}

#[test]
fn bench_stribeck() {
    fd_case("stribeck", &[1.8, 0.02]);
}

#[test]
fn bench_presliding_stiffness() {
    fd_case("presliding_stiffness", &[-0.6]);
}

#[test]
fn bench_backlash() {
    fd_case("backlash", &[0.003]);
}

/// A force outside the bench library (a progressive spring k₃·x³ in parallel with the
/// damper) is never `explained`; the remainder is described: the sparse term holds x³ at
/// k₃'s size (refitted beside the nominal parameters, which absorbed part of it), and
/// adding it removes most of the held-out gap.
#[test]
fn bench_outside_the_library_has_its_form_pointed_at() {
    let k3_n_per_m3 = 2e8;
    let model = MrdIdent::new(&template().mrd);
    let mut tests = mrd_tests(false);
    synthesise(&model, &MRD_TRUE, &mut tests);
    for t in &mut tests {
        for (f, x) in t.force_n.iter_mut().zip(&t.displacement_m) {
            *f += k3_n_per_m3 * x.powi(3);
        }
    }
    let tests = tests
        .into_iter()
        .map(|mut t| {
            if t.name.contains("-0.25A") || t.name.contains("-0.75A") {
                t.name = t.name.replace('-', "_");
            }
            t
        })
        .collect();
    let d = diagnose(Family::Mrd, tests, "rest");
    assert_ne!(d.status, Status::Explained, "{}", d.reason);
    assert_ne!(d.status, Status::None, "{}", d.reason);
    let term = d.remainder_sparse_term.as_ref().expect("a sparse term");
    let k = term
        .terms
        .iter()
        .position(|t| t == "x³")
        .unwrap_or_else(|| panic!("x³ among {term:?}"));
    let rel = (term.coefficients[k] - k3_n_per_m3).abs() / k3_n_per_m3;
    assert!(
        rel < 0.15,
        "k₃ {} against {k3_n_per_m3}: {term:?}",
        term.coefficients[k]
    );
    assert!(term.holdout_removed_fraction > 0.5, "{term:?}");
    let found = d.remainder_where.as_ref().expect("where it lies");
    // A cubic spring acts at the ends of the stroke.
    let ends =
        found.position.first().expect("bins").share + found.position.last().expect("bins").share;
    assert!(ends > 0.5, "{:?}", found.position);
}
