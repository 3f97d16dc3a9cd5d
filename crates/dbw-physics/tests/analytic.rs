//! The models against answers known in closed form.

mod common;

use common::{amplitude_at, scenario, scenario_with};
use dbw_physics::damper::{Damper, DamperState, FdModel, StrokeExtrapolation};
use dbw_physics::hydraulics::{self, NonlinearHydraulics};
use dbw_physics::linear;
use dbw_physics::numerics::rk4_step;
use dbw_physics::params::{DamperKind, FdDriveFidelity};
use dbw_physics::quarter_car::QuarterCar;
use dbw_physics::runner::run_blocks;
use dbw_physics::signals::{CommandKind, DamperCommand, DamperOutput, RoadSample};
use nalgebra::{Matrix2, Matrix4};

const TAU: f64 = std::f64::consts::TAU;

#[test]
fn natural_frequencies_match_the_eigenvalues_of_the_mass_and_stiffness_matrices() {
    let mut vehicle = scenario(&[], 1.0).vehicle;
    vehicle.tyre_damping_n_s_per_m = 0.0;
    let (m1, m2) = (vehicle.sprung_mass_kg, vehicle.unsprung_mass_kg);
    let (ks, kt) = (
        vehicle.suspension_stiffness_n_per_m,
        vehicle.tyre_stiffness_n_per_m,
    );
    // M^-1 K of the undamped car.
    let mk = Matrix2::new(ks / m1, -ks / m1, -ks / m2, (ks + kt) / m2);
    let mut w2: Vec<f64> = mk.complex_eigenvalues().iter().map(|e| e.re).collect();
    w2.sort_by(f64::total_cmp);
    let from_matrices = (w2[0].sqrt() / TAU, w2[1].sqrt() / TAU);
    let closed_form = linear::undamped_natural_frequencies_hz(&vehicle);
    assert!((from_matrices.0 / closed_form.0 - 1.0).abs() < 1e-12);
    assert!((from_matrices.1 / closed_form.1 - 1.0).abs() < 1e-12);

    // The plant's own equations, linearised by finite differences, have eigenvalues ±iω
    // at the same frequencies.
    let road = RoadSample::default();
    let car = QuarterCar::at_rest_on(&vehicle, &road);
    let mut jac = Matrix4::<f64>::zeros();
    let eps = 1e-6;
    for j in 0..4 {
        let mut up = [0.0; 4];
        let mut down = [0.0; 4];
        up[j] = eps;
        down[j] = -eps;
        let ru = car.rates(&up, 0.0, 0.0, 0.0);
        let rd = car.rates(&down, 0.0, 0.0, 0.0);
        for i in 0..4 {
            jac[(i, j)] = (ru[i] - rd[i]) / (2.0 * eps);
        }
    }
    let mut omegas: Vec<f64> = jac
        .complex_eigenvalues()
        .iter()
        .filter(|e| e.im > 0.0)
        .map(|e| {
            assert!(e.re.abs() < 1e-6, "undamped mode with real part {}", e.re);
            e.im / TAU
        })
        .collect();
    omegas.sort_by(f64::total_cmp);
    assert_eq!(omegas.len(), 2);
    assert!((omegas[0] / closed_form.0 - 1.0).abs() < 1e-6);
    assert!((omegas[1] / closed_form.1 - 1.0).abs() < 1e-6);
}

#[test]
fn undamped_car_started_on_a_mode_shape_oscillates_at_that_mode() {
    let mut vehicle = scenario(&[], 1.0).vehicle;
    vehicle.tyre_damping_n_s_per_m = 0.0;
    let (f_body, f_wheel) = linear::undamped_natural_frequencies_hz(&vehicle);
    let (m1, ks) = (vehicle.sprung_mass_kg, vehicle.suspension_stiffness_n_per_m);
    let h = 1e-3;
    for f in [f_body, f_wheel] {
        let w = TAU * f;
        // Mode shape from the first equation: (ks − m1 ω²) x1 = ks x2.
        let x1 = 0.01;
        let x2 = x1 * (ks - m1 * w * w) / ks;
        let road = RoadSample::default();
        let mut car = QuarterCar::at_rest_on(&vehicle, &road);
        car.set_state([x1, 0.0, x2, 0.0], (0.0, 0.0));
        let no_force = DamperOutput {
            step: 0,
            time_s: 0.0,
            kind: DamperKind::Passive,
            force_n: 0.0,
            static_force_n: 0.0,
            hysteresis_z: 0.0,
            current_a: 0.0,
            spool_position_m: 0.0,
            actuator_pressure_pa: 0.0,
            supply_pressure_pa: 0.0,
            drive_power_w: 0.0,
        };
        let steps = 2000;
        for _ in 0..steps {
            car.advance(&road, &no_force, h);
        }
        let t = steps as f64 * h;
        let y = car.state();
        let scale = x1.abs().max(x2.abs());
        assert!(
            (y[0] - x1 * (w * t).cos()).abs() < 1e-7 * scale,
            "mode at {f} Hz: x1 {} expected {}",
            y[0],
            x1 * (w * t).cos()
        );
        assert!(
            (y[2] - x2 * (w * t).cos()).abs() < 1e-7 * scale,
            "mode at {f} Hz: x2 {} expected {}",
            y[2],
            x2 * (w * t).cos()
        );
    }
}

#[test]
fn passive_car_sprung_acceleration_gain_matches_the_transfer_function() {
    let c = 1500.0;
    for f_hz in [1.0, 4.0, 12.0] {
        let amplitude = 0.005;
        let sc = scenario_with(
            "passive",
            "passive",
            &[
                ("damper", &format!("passive.damping_n_s_per_m:={c}")),
                ("road_generator", "profile:=sine"),
                ("road_generator", &format!("sine.amplitude_m:={amplitude}")),
                ("road_generator", &format!("sine.frequency_hz:={f_hz}")),
            ],
            12.0,
        );
        let h = sc.period_s();
        let mut accel = Vec::new();
        let t_fit = 6.0;
        run_blocks(&sc, |r| {
            if r.state.time_s >= t_fit - 1e-9 {
                accel.push(r.state.sprung_acceleration_m_s2);
            }
        })
        .expect("the run completes");
        // The reported acceleration is the mean over the step that ends at t_k: its
        // component at f is the instantaneous one times sinc(f h), centred h/2 earlier.
        let boxcar = (std::f64::consts::PI * f_hz * h).sin() / (std::f64::consts::PI * f_hz * h);
        let measured = amplitude_at(&accel, t_fit, h, f_hz);
        let expected = amplitude * linear::passive_acceleration_gain(&sc.vehicle, c, f_hz) * boxcar;
        let err = measured / expected - 1.0;
        assert!(
            err.abs() < 0.01,
            "{f_hz} Hz: simulated {measured:.5} m/s², transfer function {expected:.5} ({:+.3} %)",
            100.0 * err
        );
    }
}

#[test]
fn passive_car_on_road_b_matches_the_spectral_integral() {
    // The r.m.s. over a long run against ∫|H|² G df of the corrected eq 15: a check of
    // road, plant and indices together. 1200 s gives a sampling error of about 1 %.
    let c = 1500.0;
    let sc = scenario_with(
        "passive",
        "passive",
        &[
            ("damper", &format!("passive.damping_n_s_per_m:={c}")),
            ("road_generator", "profile:=B"),
            ("road_generator", "seed:=11"),
        ],
        1200.0,
    );
    let summary = run_blocks(&sc, |_| {}).expect("the run completes");
    let v = dbw_physics::road::speed_m_s(sc.road.speed_kmh);
    let (acc, tyre, travel) = linear::passive_variances(
        &sc.vehicle,
        c,
        |f| dbw_physics::road::road_b_psd(&sc.road.road_b, v, f),
        1e-3,
        500.0,
        200_000,
    );
    let ix = summary.indices;
    for (name, sim, theory) in [
        ("comfort", ix.comfort_ms2, acc.sqrt()),
        ("road holding", ix.road_holding_mm, 1e3 * tyre.sqrt()),
        ("travel", ix.travel_mm, 1e3 * travel.sqrt()),
    ] {
        let err = sim / theory - 1.0;
        assert!(
            err.abs() < 0.05,
            "{name}: simulated {sim:.4}, spectral integral {theory:.4} ({:+.2} %)",
            100.0 * err
        );
    }
}

fn command(kind: CommandKind, value: f64) -> DamperCommand {
    DamperCommand {
        kind,
        current_demand_a: if kind == CommandKind::Current {
            value
        } else {
            0.0
        },
        pressure_demand_pa: if kind == CommandKind::Pressure {
            value
        } else {
            0.0
        },
        desired_force_n: f64::NAN,
        ..Default::default()
    }
}

const STILL: StrokeExtrapolation = StrokeExtrapolation {
    x_m: 0.0,
    v_m_s: 0.0,
    a_m_s2: 0.0,
};

#[test]
fn mrd_coil_follows_a_first_order_lag_of_10_ms() {
    let sc = scenario_with("mrd", "passive", &[], 1.0);
    let tau = sc.damper.mrd.coil_time_constant_s;
    assert_eq!(tau, 0.010, "the paper's 10 ms");
    let mut damper = Damper::new(&sc.damper).expect("valid parameters");
    let h = 1e-3;
    let demand = 1.5;
    for k in 0..60u64 {
        let t = k as f64 * h;
        let out = damper.step_on_stroke(k, t, &STILL, &command(CommandKind::Current, demand), h);
        let exact = demand * (1.0 - (-t / tau).exp());
        assert!(
            (out.current_a - exact).abs() < 1e-7,
            "t {t}: current {} exact {exact}",
            out.current_a
        );
    }
}

fn fd_scenario(fidelity: &str) -> dbw_physics::runner::Scenario {
    scenario_with(
        "fd",
        "passive",
        &[("damper", &format!("fd.drive:={fidelity}"))],
        1.0,
    )
}

#[test]
fn fd_spool_follows_the_105_hz_second_order() {
    let sc = fd_scenario("linearised");
    let valve = &sc.damper.fd.valve;
    assert_eq!(valve.spool_natural_frequency_hz, 105.0);
    assert_eq!(valve.spool_damping_ratio, 0.60);
    let (wn, zeta) = (
        TAU * valve.spool_natural_frequency_hz,
        valve.spool_damping_ratio,
    );
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let u = valve.underlap_m;
    let ps = sc.damper.fd.supply.pressure_pa;
    let mut damper = Damper::new(&sc.damper).expect("valid parameters");
    let pressure = 0.7 * ps;
    let target = hydraulics::spool_for_pressure(pressure, u, ps);
    let start = -u;
    let h = 1e-4;
    for k in 0..400u64 {
        let t = k as f64 * h;
        let out = damper.step_on_stroke(k, t, &STILL, &command(CommandKind::Pressure, pressure), h);
        let envelope = (-zeta * wn * t).exp();
        let exact = target
            + (start - target)
                * envelope
                * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin());
        assert!(
            (out.spool_position_m - exact).abs() < 1e-6 * u,
            "t {t}: spool {} exact {exact}",
            out.spool_position_m
        );
    }
}

#[test]
fn fd_linearised_hydraulics_follow_a_first_order_lag_of_40_ms() {
    let sc = fd_scenario("linearised");
    let tau = sc.damper.fd.linearised.time_constant_s;
    assert_eq!(tau, 0.040, "the paper's 40 ms");
    let u = sc.damper.fd.valve.underlap_m;
    let ps = sc.damper.fd.supply.pressure_pa;
    let pressure = 0.4 * ps;
    let spool = hydraulics::spool_for_pressure(pressure, u, ps);
    let mut damper = Damper::new(&sc.damper).expect("valid parameters");
    // The spool already at its demand and at rest: the pressure alone moves.
    damper.set_state(DamperState {
        spool_m: spool,
        supply_pressure_pa: ps,
        ..DamperState::default()
    });
    let h = 1e-3;
    for k in 0..200u64 {
        let t = k as f64 * h;
        let out = damper.step_on_stroke(k, t, &STILL, &command(CommandKind::Pressure, pressure), h);
        let exact = pressure * (1.0 - (-t / tau).exp());
        assert!(
            (out.actuator_pressure_pa - exact).abs() < 1e-6 * ps,
            "t {t}: pressure {} exact {exact}",
            out.actuator_pressure_pa
        );
    }
}

#[test]
fn nonlinear_hydraulics_settle_to_eq_9_across_the_spool_range() {
    let sc = fd_scenario("nonlinear");
    let fd = &sc.damper.fd;
    let hyd = NonlinearHydraulics::new(fd);
    let u = fd.valve.underlap_m;
    let dt = 2e-5;
    for i in 0..=10 {
        let s = -u + 2.0 * u * i as f64 / 10.0;
        let mut y = [0.0, fd.supply.pressure_pa];
        for k in 0..100_000 {
            y = rk4_step(&y, k as f64 * dt, dt, |_, y| {
                let r = hyd.rates(s, y[0], y[1]);
                [r.actuator_pressure_rate, r.supply_pressure_rate]
            });
        }
        let rates = hyd.rates(s, y[0], y[1]);
        assert!(
            rates.actuator_pressure_rate.abs() < 1.0,
            "not settled at s = {s}"
        );
        let eq9 = hydraulics::static_pressure(s, u, y[1]);
        assert!(
            (y[0] - eq9).abs() < 2e-3 * y[1],
            "s/u = {:.1}: P_A {:.0} Pa, eq 9 {:.0} Pa",
            s / u,
            y[0],
            eq9
        );
    }
}

#[test]
fn nonlinear_hydraulics_linearised_at_mid_spool_have_the_papers_40_ms() {
    // The actuator volume was chosen for this; the test keeps the two drive fidelities
    // consistent when the valve or oil parameters change.
    let sc = fd_scenario("nonlinear");
    let hyd = NonlinearHydraulics::new(&sc.damper.fd);
    let tau = hyd.linearised_time_constant(0.0, sc.damper.fd.supply.pressure_pa);
    assert!((tau / 0.040 - 1.0).abs() < 0.10, "time constant {tau} s");
}

#[test]
fn fd_force_tends_to_alpha_times_the_sign_of_velocity() {
    let sc = fd_scenario("linearised");
    let model = FdModel::new(&sc.damper.fd);
    let ps = sc.damper.fd.supply.pressure_pa;
    let demand = 2.0e6;
    // The spool settled at its demand and the pressure at eq 9 there: the drive holds it.
    let spool = model.spool_demand(demand);
    let pa = hydraulics::static_pressure(spool, model.underlap_m(), ps);
    let alpha = model.alpha(pa);
    for v in [0.5_f64, -0.5, 2.0, -2.0] {
        let mut damper = Damper::new(&sc.damper).expect("valid parameters");
        damper.set_state(DamperState {
            spool_m: spool,
            actuator_pressure_pa: pa,
            supply_pressure_pa: ps,
            ..DamperState::default()
        });
        // 20 mm of stroke, 40 times the pre-sliding stroke 1/A.
        let h = 0.02 / v.abs() / 200.0;
        let mut force = f64::NAN;
        for k in 0..200u64 {
            let stroke = StrokeExtrapolation {
                x_m: v * k as f64 * h,
                v_m_s: v,
                a_m_s2: 0.0,
            };
            force = damper
                .step_on_stroke(
                    k,
                    k as f64 * h,
                    &stroke,
                    &command(CommandKind::Pressure, demand),
                    h,
                )
                .force_n;
        }
        assert!(
            (force / (alpha * v.signum()) - 1.0).abs() < 1e-6,
            "v {v}: force {force}, alpha {alpha}"
        );
    }
}

#[test]
fn road_b_spectrum_integrates_to_the_variance_and_a_and_b_scale_with_speed() {
    let road = scenario(&[], 1.0).road.road_b;
    for kmh in [50.0, 90.0] {
        let v = kmh / 3.6;
        // ∫₀^∞ G df by a substitution-free dense log grid.
        let n = 400_000;
        let (lo, hi): (f64, f64) = (1e-5, 1e4);
        let r = (hi / lo).ln() / n as f64;
        let mut total = 0.0;
        for i in 0..n {
            let f0 = lo * (r * i as f64).exp();
            let f1 = lo * (r * (i + 1) as f64).exp();
            total += 0.5
                * (dbw_physics::road::road_b_psd(&road, v, f0)
                    + dbw_physics::road::road_b_psd(&road, v, f1))
                * (f1 - f0);
        }
        assert!(
            (total / road.rms_m.powi(2) - 1.0).abs() < 1e-3,
            "{kmh} km/h: ∫G df = {total}, σ² = {}",
            road.rms_m.powi(2)
        );
    }
}

#[test]
fn mrd_force_is_eq_1() {
    let sc = scenario_with("mrd", "passive", &[], 1.0);
    let p = &sc.damper.mrd;
    let model = dbw_physics::damper::MrdModel::new(p);
    for (x, v, z, i) in [
        (0.01, 0.2, 0.5, 0.6),
        (-0.02, -0.1, -0.9, 1.7),
        (0.0, 0.0, 0.0, 0.0),
    ] {
        let expected = (p.hysteretic_force_n_at_0a + p.hysteretic_force_n_per_a * i) * z
            + (p.viscous_damping_n_s_per_m_at_0a + p.viscous_damping_n_s_per_m_per_a * i) * v
            + (p.stiffness_n_per_m_at_0a + p.stiffness_n_per_m_per_a * i) * x
            + p.gas_force_n;
        assert!((model.force(x, v, z, i) - expected).abs() < 1e-9);
    }
}

#[test]
fn fd_drive_fidelity_is_selectable() {
    assert_eq!(
        fd_scenario("linearised").damper.fd.drive,
        FdDriveFidelity::Linearised
    );
    assert_eq!(
        fd_scenario("nonlinear").damper.fd.drive,
        FdDriveFidelity::Nonlinear
    );
}

/// Regression: a stroke faster than the configured sub-steps can follow (4 m/s; RK4 at
/// 0.1 ms is stable on the MRD's hysteresis to about 1.3 m/s) diverged in a real-time soak
/// (z 4e9, a force of 3.9e10 N). The block now sub-steps as the stroke needs: z stays within
/// its bound and the force is the Bingham force at the coil's current, alpha(i) + c0(i) v,
/// plus the accumulator.
#[test]
fn a_fast_stroke_keeps_the_mrd_hysteresis_bounded() {
    let sc = scenario_with("mrd", "passive", &[], 1.0);
    let m = &sc.damper.mrd;
    let mut damper = Damper::new(&sc.damper).expect("valid parameters");
    let h = 1e-3;
    let v = 4.0;
    let mut last = None;
    for k in 0..20u64 {
        let stroke = StrokeExtrapolation {
            x_m: -0.04 + v * k as f64 * h,
            v_m_s: v,
            a_m_s2: 0.0,
        };
        let out = damper.step_on_stroke(
            k,
            k as f64 * h,
            &stroke,
            &command(CommandKind::Current, 0.0),
            h,
        );
        assert!(
            out.hysteresis_z.abs() <= 1.0 + 1e-9,
            "step {k}: z {}",
            out.hysteresis_z
        );
        assert!(out.force_n.is_finite());
        last = Some((out, stroke));
    }
    let (out, stroke) = last.unwrap();
    // At 0 A after 20 ms of stroke z has saturated at 1: the force over the last step is
    // the Bingham force plus the accumulator's spring and preload at mid-step.
    let x_mid = stroke.x_m + 0.5 * v * h;
    let bingham = m.hysteretic_force_n_at_0a + m.viscous_damping_n_s_per_m_at_0a * v;
    let expected = bingham + m.stiffness_n_per_m_at_0a * x_mid + m.gas_force_n;
    assert!(
        (out.force_n - expected).abs() < 0.01 * expected.abs(),
        "force {} expected {expected}",
        out.force_n
    );
}

/// The divergence check of the runners and the plant node: the first car-state signal in
/// field order, then the damper force, that is non-finite or beyond its physical bound.
#[test]
fn the_divergence_check_names_the_first_signal_beyond_its_bound() {
    use dbw_physics::runner::{SimError, check_step_finite};
    use dbw_physics::signals::CarState;
    let state = CarState {
        step: 10,
        time_s: 0.01,
        unsprung_acceleration_m_s2: -2e4,
        suspension_deflection_m: f64::NAN,
        ..Default::default()
    };
    match check_step_finite(&state, Some(1.0)) {
        Err(SimError::Diverged {
            step: 10,
            what,
            value,
            bound,
            unit,
            ..
        }) => {
            assert_eq!(
                (what, value, bound, unit),
                ("unsprung acceleration", -2e4, 1e4, "m/s^2")
            );
        }
        other => panic!("{other:?}"),
    }
    let calm = CarState {
        step: 3,
        sprung_acceleration_m_s2: 9999.0,
        ..Default::default()
    };
    assert!(check_step_finite(&calm, Some(-1e6)).is_ok());
    match check_step_finite(&calm, Some(f64::INFINITY)) {
        Err(SimError::Diverged {
            what: "damper force",
            unit: "N",
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
}
