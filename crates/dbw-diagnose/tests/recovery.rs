//! Recovery: a measured-like run with one effect of the library at one size (the truth
//! exchanging ten times per period, default sensor noise) is diagnosed, without being told,
//! to that effect's block, the effect, and its size within 10 %; a run without an effect is
//! diagnosed `none`; one with an effect outside the library `unexplained`.

use dbw_diagnose::Status;
use dbw_diagnose::diagnose::{Diagnosis, Options, Parts, diagnose};
use dbw_diagnose::measured::{MeasuredOptions, make_measured};
use dbw_diagnose::series::Series;
use dbw_physics::effects::{Block, parse_effect_spec};
use dbw_physics::measurement::SensorNoise;
use dbw_physics::params::{default_param_files, default_params_dir};
use dbw_physics::runner::Scenario;
use dbw_physics::trace::Trace;

fn scenario(damper: &str, extra: &[(&str, String)]) -> Scenario {
    let law = if damper == "passive" {
        "passive"
    } else {
        "fuzzy"
    };
    let mut ov: Vec<(&str, String)> = vec![
        ("damper", format!("damper_type:={damper}")),
        ("controller", format!("actuator:={damper}")),
        ("controller", format!("law:={law}")),
        ("quarter_car", "duration_s:=30.0".into()),
        ("road_generator", "seed:=11".into()),
    ];
    ov.extend(extra.iter().cloned());
    Scenario::load(&default_param_files(), &ov).expect("the scenario loads")
}

fn noise() -> SensorNoise {
    SensorNoise::from_file(&default_params_dir().join("sensor-noise.yaml")).expect("noise")
}

/// Diagnoses a run of `damper` with the effects `specs` (and scenario overrides `extra`)
/// against the nominal model.
fn diagnosed(damper: &str, specs: &[&str], extra: &[(&str, String)]) -> Diagnosis {
    let nominal = scenario(damper, extra);
    let mut ov: Vec<(&str, String)> = extra.to_vec();
    for s in specs {
        ov.extend(parse_effect_spec(s).expect("a valid spec").overrides());
    }
    let truth = scenario(damper, &ov);
    let records = make_measured(&truth, &MeasuredOptions::new(noise(), 5)).expect("the truth runs");
    let trace = Trace::from_records(&records, truth.period_s(), "test");
    let opts = Options::default();
    let parts = Parts::split(Series::of(&trace), opts.holdout_fraction, opts.warmup_s);
    diagnose(&nominal, &parts, &opts)
}

fn assert_found(damper: &str, spec: &str, block: Block) {
    assert_found_with(damper, spec, block, &[]);
}

fn assert_found_with(damper: &str, spec: &str, block: Block, extra: &[(&str, String)]) {
    let truth = parse_effect_spec(spec).expect("a valid spec");
    let d = diagnosed(damper, &[spec], extra);
    assert_eq!(
        d.verdict.status,
        Status::Explained,
        "{damper} {spec}: {} ({:?})",
        d.verdict.reason,
        d.notes
    );
    assert_eq!(d.located_block, Some(block), "{damper} {spec}");
    let found = d.chosen.first().expect("an effect");
    assert_eq!(found.info.name, truth.info.name, "{damper} {spec}");
    for ((p, want), got) in truth
        .info
        .parameters
        .iter()
        .zip(&truth.values)
        .zip(&found.values)
    {
        let rel = ((got - want) / want).abs();
        assert!(
            rel < 0.10,
            "{damper} {spec}: {} = {got}, true {want} ({:.1} %)",
            p.name,
            100.0 * rel
        );
    }
    assert!(
        d.shrink.fraction > 0.5,
        "{damper} {spec}: the closed-loop gap shrinks by {:.2} only",
        d.shrink.fraction
    );
}

#[test]
fn no_effect_is_none() {
    for damper in ["mrd", "fd", "passive"] {
        let d = diagnosed(damper, &[], &[]);
        assert_eq!(
            d.verdict.status,
            Status::None,
            "{damper}: {}",
            d.verdict.reason
        );
        assert_eq!(d.located_block, None);
        assert!(d.chosen.is_empty());
    }
}

#[test]
fn command_delay() {
    assert_found("mrd", "command_delay:delay_s=0.006", Block::Drive);
    assert_found("fd", "command_delay:delay_s=0.004", Block::Drive);
}

#[test]
fn coil_lag() {
    assert_found("mrd", "coil_lag:time_constant_s=0.015", Block::Drive);
}

#[test]
fn coil_slew_limit() {
    assert_found("mrd", "coil_slew_limit:slew_a_per_s=50", Block::Drive);
}

#[test]
fn nonlinear_hydraulics() {
    let d = diagnosed("fd", &["nonlinear_hydraulics"], &[]);
    assert_eq!(d.verdict.status, Status::Explained, "{}", d.verdict.reason);
    assert_eq!(d.located_block, Some(Block::Drive));
    assert_eq!(d.chosen[0].info.name, "nonlinear_hydraulics");
}

#[test]
fn magnetic_saturation() {
    assert_found(
        "mrd",
        "magnetic_saturation:saturation_current_a=0.9",
        Block::Damper,
    );
}

#[test]
fn inner_dashpot() {
    assert_found(
        "mrd",
        "inner_dashpot:damping_n_s_per_m=5000,damping_per_ampere_n_s_per_m_per_a=2000",
        Block::Damper,
    );
}

#[test]
fn backlash() {
    assert_found("fd", "backlash:gap_m=0.002", Block::Damper);
}

#[test]
fn current_exponent() {
    assert_found("mrd", "current_exponent:exponent=1.6", Block::Damper);
}

#[test]
fn mount_compliance() {
    assert_found(
        "mrd",
        "mount_compliance:stiffness_n_per_m=1.5e5",
        Block::Damper,
    );
    assert_found(
        "fd",
        "mount_compliance:stiffness_n_per_m=3e5",
        Block::Damper,
    );
}

#[test]
fn seal_friction() {
    assert_found("passive", "seal_friction:force_n=40", Block::Damper);
}

#[test]
fn asymmetric_damping() {
    assert_found("mrd", "asymmetric_damping:rebound_ratio=1.6", Block::Damper);
}

#[test]
fn thermal_fade() {
    assert_found("mrd", "thermal_fade:fade_energy_j=4000", Block::Damper);
}

#[test]
fn payload() {
    assert_found("fd", "payload:mass_kg=70", Block::Plant);
}

#[test]
fn bump_stop() {
    assert_found(
        "mrd",
        "bump_stop:clearance_m=0.015,stiffness_n_per_m=1.5e5",
        Block::Plant,
    );
}

#[test]
fn tyre_lift_off() {
    // The wheel leaves the poor road at 90 km/h now and then.
    let d = diagnosed(
        "mrd",
        &["tyre_lift_off"],
        &[("road_generator", "speed_kmh:=90.0".into())],
    );
    assert_eq!(d.verdict.status, Status::Explained, "{}", d.verdict.reason);
    assert_eq!(d.located_block, Some(Block::Plant));
    assert_eq!(d.chosen[0].info.name, "tyre_lift_off");
}

#[test]
fn tyre_damping() {
    assert_found("mrd", "tyre_damping:damping_n_s_per_m=1000", Block::Plant);
}

#[test]
fn accel_lowpass() {
    assert_found("mrd", "accel_lowpass:cutoff_hz=10", Block::Sensors);
}

#[test]
fn accel_bias() {
    assert_found("passive", "accel_bias:bias_m_s2=-0.25", Block::Sensors);
}

#[test]
fn state_delay() {
    assert_found("mrd", "state_delay:delay_s=0.005", Block::Sensors);
}

/// An effect outside the library is never `explained` (issue 19): the verdict is
/// `unexplained`, or `partial` when an effect of the library removes a clear share of the
/// gap, and then it says what remains and where (a bump stop stands in for most of a
/// progressive spring's stiffening: partial, the rest in the plant).
#[test]
fn outside_the_library_is_never_explained_and_its_remainder_is_said() {
    for spec in [
        "progressive_spring:cubic_n_per_m3=2.5e7",
        "tyre_stiffness:stiffness_n_per_m=170000",
    ] {
        let d = diagnosed("mrd", &[spec], &[]);
        assert_eq!(d.located_block, Some(Block::Plant), "{spec}");
        match d.verdict.status {
            Status::Unexplained => assert!(d.chosen.is_empty(), "{spec}: {:?}", d.chosen),
            Status::Partial => {
                let left = d.verdict.remaining_fraction;
                assert!((0.05..1.0).contains(&left), "{spec}: remaining {left}");
                assert!(
                    d.verdict.reason.contains("remains, in plant"),
                    "{spec}: {}",
                    d.verdict.reason
                );
                assert!(!d.verdict.effects.is_empty());
            }
            other => panic!("{spec}: {other}: {}", d.verdict.reason),
        }
    }
}

#[test]
fn two_effects_are_found_one_after_the_other() {
    let d = diagnosed(
        "mrd",
        &["coil_lag:time_constant_s=0.02", "payload:mass_kg=80"],
        &[],
    );
    assert_eq!(d.verdict.status, Status::Explained, "{}", d.verdict.reason);
    let mut names: Vec<&str> = d.chosen.iter().map(|s| s.info.name).collect();
    names.sort();
    assert_eq!(names, ["coil_lag", "payload"]);
}

/// Regression for the false attribution a tester's suite found: an accelerometer scale error
/// of +8 % was named a payload of −23.7 kg, explained. The sprung accelerometer's identity
/// against its velocity breaks at the error's size, so nothing read from the accelerometers
/// is named, and the verdict is never explained (the error is outside the library).
#[test]
fn an_accelerometer_scale_error_is_no_payload() {
    for damper in ["mrd", "fd"] {
        let d = diagnosed(damper, &["accel_scale:scale_error=0.08"], &[]);
        let id = d
            .identities
            .iter()
            .find(|i| i.channel == "car_state.sprung_acceleration_m_s2")
            .expect("the sprung accelerometer is checked");
        assert!(
            !id.agrees && (id.gain - 1.08).abs() < 0.01,
            "{damper}: {id:?}"
        );
        assert_ne!(
            d.verdict.status,
            Status::Explained,
            "{damper}: {}",
            d.verdict.reason
        );
        assert_ne!(
            d.verdict.status,
            Status::None,
            "{damper}: {}",
            d.verdict.reason
        );
        assert!(
            d.verdict
                .effects
                .iter()
                .all(|e| !matches!(e.block, Block::Plant | Block::Sensors)),
            "{damper}: {:?}",
            d.verdict.effects
        );
    }
}

/// And its other side: a payload leaves every identity intact, and is still named.
#[test]
fn a_payload_keeps_the_accelerometers_identities() {
    let d = diagnosed("mrd", &["payload:mass_kg=40"], &[]);
    assert_eq!(d.identities.len(), 2, "{:?}", d.identities);
    assert!(d.identities.iter().all(|i| i.agrees), "{:?}", d.identities);
    assert_eq!(d.verdict.status, Status::Explained, "{}", d.verdict.reason);
    assert_eq!(d.chosen.first().map(|s| s.info.name), Some("payload"));
}

/// A car lighter than its model fits as a negative payload, which no payload is: the fit is
/// reported with what it points at (the model's sprung mass), and no effect is named.
#[test]
fn a_car_lighter_than_its_model_is_no_negative_payload() {
    let d = diagnosed("mrd", &["payload:mass_kg=-40"], &[]);
    let payload = d
        .candidates
        .iter()
        .find(|c| c.effect == "payload")
        .expect("payload is tried on a plant gap");
    let fitted = payload.parameters["mass_kg"].as_f64().expect("a number");
    assert!(
        fitted < -30.0,
        "the fit still measures the change: {fitted}"
    );
    assert!(!payload.implausible.is_empty(), "{payload:?}");
    assert!(
        d.chosen.iter().all(|s| s.info.name != "payload"),
        "{:?}",
        d.chosen
    );
    assert_ne!(d.verdict.status, Status::Explained, "{}", d.verdict.reason);
    assert!(
        d.verdict.reason.contains("not named: payload")
            && d.verdict.reason.contains("sprung_mass_kg"),
        "{}",
        d.verdict.reason
    );
}

/// A damper effect outside the car's library (a yield force that saturates with current,
/// a bench effect) is never `explained`; the damper's remainder is described: the held-out
/// residual is largest at the highest coil currents, and a sparse term in the current
/// removes a clear share of it.
#[test]
fn a_damper_effect_outside_the_car_library_has_its_remainder_described() {
    let d = diagnosed("mrd", &["yield_saturation:saturation_current_a=0.8"], &[]);
    assert_ne!(d.verdict.status, Status::Explained, "{}", d.verdict.reason);
    assert_ne!(d.verdict.status, Status::None, "{}", d.verdict.reason);
    let r = d.remainder.as_ref().expect("the damper's remainder");
    let found = r.located.as_ref().expect("where it lies");
    let top = found
        .drive
        .iter()
        .filter(|b| b.samples > 0)
        .max_by(|a, b| a.nrmse.total_cmp(&b.nrmse))
        .expect("drive bins");
    let highest = found
        .drive
        .iter()
        .filter(|b| b.samples > 0)
        .map(|b| b.lo)
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(top.lo, highest, "{:?}", found.drive);
    assert_eq!(found.drive_unit, "A");
    let term = r.sparse_term.as_ref().expect("a sparse term");
    assert!(term.terms.iter().any(|t| t.contains('u')), "{term:?}");
    assert!(term.holdout_removed_fraction > 0.3, "{term:?}");
}
