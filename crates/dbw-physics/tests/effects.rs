//! Each effect of the library against its definition: a closed form or a hand-worked case.

// Start-up errors carry parameter provenance (see params::loader).
#![allow(clippy::result_large_err)]

mod common;

use common::{amplitude_at, scenario_with};
use dbw_physics::damper::{Damper, DamperState, StrokeExtrapolation};
use dbw_physics::effects::{SEAL_FRICTION_VELOCITY_M_S, STANDARD_GRAVITY_M_S2};
use dbw_physics::linear;
use dbw_physics::params::DamperParams;
use dbw_physics::quarter_car::QuarterCar;
use dbw_physics::runner::{StepRecord, run_blocks};
use dbw_physics::signals::{CommandKind, DamperCommand, DamperOutput, RoadSample};

const TAU: f64 = std::f64::consts::TAU;

const STILL: StrokeExtrapolation = StrokeExtrapolation {
    x_m: 0.0,
    v_m_s: 0.0,
    a_m_s2: 0.0,
};

fn damper_params(damper: &str, extra: &[(&str, &str)]) -> DamperParams {
    scenario_with(damper, "passive", extra, 1.0).damper
}

fn current(a: f64) -> DamperCommand {
    DamperCommand {
        kind: CommandKind::Current,
        current_demand_a: a,
        ..Default::default()
    }
}

/// The coil current of an MRD at rest after a step of the demand to `amp` at t = 0,
/// sampled at the start of every step of `h`.
fn coil_step(p: &DamperParams, amp: f64, h: f64, steps: u64) -> Vec<f64> {
    let mut d = Damper::new(p).expect("valid parameters");
    (0..steps)
        .map(|k| {
            d.step_on_stroke(k, k as f64 * h, &STILL, &current(amp), h)
                .current_a
        })
        .collect()
}

#[test]
fn command_delay_shifts_the_coil_step_response_by_exactly_the_delay() {
    let h = 1e-3;
    let nominal = damper_params("mrd", &[("damper", "integration_substeps:=20")]);
    let tau = nominal.mrd.coil_time_constant_s;
    // A delay of a whole number of steps and one that is not.
    for delay in [0.004, 0.0035] {
        let p = damper_params(
            "mrd",
            &[
                ("damper", "integration_substeps:=20"),
                ("damper", &format!("effects.command_delay.delay_s:={delay}")),
            ],
        );
        let i = coil_step(&p, 1.0, h, 40);
        for (k, got) in i.iter().enumerate() {
            let t = k as f64 * h;
            let want = if t <= delay {
                0.0
            } else {
                1.0 - (-(t - delay) / tau).exp()
            };
            assert!(
                (got - want).abs() < 2e-6,
                "delay {delay}: t = {t}: i = {got}, expected {want}"
            );
        }
    }
}

#[test]
fn coil_lag_puts_a_second_first_order_lag_in_series() {
    let h = 1e-3;
    let tau2 = 0.025;
    let p = damper_params(
        "mrd",
        &[
            ("damper", "integration_substeps:=20"),
            (
                "damper",
                &format!("effects.coil_lag.time_constant_s:={tau2}"),
            ),
        ],
    );
    let tau1 = p.mrd.coil_time_constant_s;
    let i = coil_step(&p, 1.5, h, 200);
    for (k, got) in i.iter().enumerate() {
        let t = k as f64 * h;
        // Two lags in series: 1 − (τ1 e^{−t/τ1} − τ2 e^{−t/τ2}) / (τ1 − τ2).
        let want =
            1.5 * (1.0 - (tau1 * (-t / tau1).exp() - tau2 * (-t / tau2).exp()) / (tau1 - tau2));
        assert!(
            (got - want).abs() < 2e-6,
            "t = {t}: i = {got}, expected {want}"
        );
    }
}

#[test]
fn coil_slew_limit_ramps_the_current_then_joins_the_lag() {
    let h = 1e-4;
    let slew = 50.0;
    let p = damper_params(
        "mrd",
        &[
            ("damper", "integration_substeps:=10"),
            (
                "damper",
                &format!("effects.coil_slew_limit.slew_a_per_s:={slew}"),
            ),
        ],
    );
    let tau = p.mrd.coil_time_constant_s;
    let demand = 2.0;
    // The lag asks for (d − i)/τ = 200 A/s at first: the limit holds until d − i = S·τ,
    // at t1 = (d − Sτ)/S; then the free lag from there.
    let t1 = (demand - slew * tau) / slew;
    let i = coil_step(&p, demand, h, 600);
    for (k, got) in i.iter().enumerate() {
        let t = k as f64 * h;
        let want = if t <= t1 {
            slew * t
        } else {
            demand - slew * tau * (-(t - t1) / tau).exp()
        };
        assert!(
            (got - want).abs() < 1e-4,
            "t = {t}: i = {got}, expected {want}"
        );
    }
}

#[test]
fn magnetic_saturation_evaluates_alpha_and_c0_at_the_saturated_current() {
    let is = 0.8;
    let p = damper_params(
        "mrd",
        &[(
            "damper",
            &format!("effects.magnetic_saturation.saturation_current_a:={is}"),
        )],
    );
    let m = &p.mrd;
    let d = Damper::new(&p).expect("valid parameters");
    for (i, z, x, v) in [(0.3, 0.7, 0.01, 0.2), (1.7, -0.4, -0.02, -0.5)] {
        let s = DamperState {
            z,
            current_a: i,
            ..Default::default()
        };
        let ie = is * (i / is).tanh();
        let want = (m.hysteretic_force_n_at_0a + m.hysteretic_force_n_per_a * ie) * z
            + (m.viscous_damping_n_s_per_m_at_0a + m.viscous_damping_n_s_per_m_per_a * ie) * v
            + (m.stiffness_n_per_m_at_0a + m.stiffness_n_per_m_per_a * i) * x
            + m.gas_force_n;
        let got = d.model().force_at(&s, x, v, 0.0);
        assert!((got - want).abs() < 1e-9 * want.abs(), "{got} vs {want}");
    }
}

/// The amplitude and phase (against the stroke velocity) of the force of `p` on a
/// sinusoidal stroke of amplitude `x` [m] at `f` [Hz], from the last of 12 cycles.
fn force_response(p: &DamperParams, x: f64, f: f64) -> (f64, f64) {
    let mut d = Damper::new(p).expect("valid parameters");
    let w = TAU * f;
    let n = 400u64;
    let h = 1.0 / f / n as f64;
    let cycles = 12;
    let (mut s, mut c) = (0.0, 0.0);
    for k in 0..cycles * n {
        let t = k as f64 * h;
        let stroke = StrokeExtrapolation {
            x_m: x * (w * t).sin(),
            v_m_s: x * w * (w * t).cos(),
            a_m_s2: -x * w * w * (w * t).sin(),
        };
        let out = d.step_on_stroke(
            k,
            t,
            &stroke,
            &DamperCommand {
                kind: CommandKind::None,
                ..Default::default()
            },
            h,
        );
        if k >= (cycles - 1) * n {
            // The mean force over [t, t + h] sits at t + h/2.
            let tm = t + 0.5 * h;
            s += out.force_n * (w * tm).cos();
            c += out.force_n * (w * tm).sin();
        }
    }
    let (a_cos, a_sin) = (2.0 * s / n as f64, 2.0 * c / n as f64);
    // The velocity is cos: phase of the force relative to it.
    // F = A cos(ωt + φ) = A cos φ cos ωt − A sin φ sin ωt.
    (
        (a_cos * a_cos + a_sin * a_sin).sqrt(),
        (-a_sin).atan2(a_cos),
    )
}

#[test]
fn a_bush_in_series_with_a_viscous_damper_is_a_maxwell_element() {
    let c = 1500.0;
    let kb = 6.0e4;
    let p = damper_params(
        "passive",
        &[
            ("damper", &format!("passive.damping_n_s_per_m:={c}")),
            (
                "damper",
                &format!("effects.mount_compliance.stiffness_n_per_m:={kb}"),
            ),
        ],
    );
    let corner_hz = kb / c / TAU;
    for f in [0.3 * corner_hz, corner_hz, 3.0 * corner_hz] {
        let w = TAU * f;
        let x = 0.005;
        let (amp, phase) = force_response(&p, x, f);
        // F/ẋ = c / (1 + iωc/k_b): gain c/√(1 + (ωc/k_b)²), phase −atan(ωc/k_b).
        let r = w * c / kb;
        let want_amp = c * w * x / (1.0 + r * r).sqrt();
        let want_phase = -r.atan();
        assert!(
            (amp / want_amp - 1.0).abs() < 2e-3,
            "f = {f:.2} Hz: amplitude {amp} vs {want_amp}"
        );
        assert!(
            (phase - want_phase).abs() < 2e-3,
            "f = {f:.2} Hz: phase {phase} vs {want_phase}"
        );
    }
}

#[test]
fn a_bush_in_series_with_the_friction_damper_softens_its_pre_sliding_stiffness() {
    let kb = 2.0e5;
    let base = damper_params("fd", &[]);
    let with_bush = damper_params(
        "fd",
        &[(
            "damper",
            &format!("effects.mount_compliance.stiffness_n_per_m:={kb}"),
        )],
    );
    // Hold the actuator pressure and stroke slowly from rest: dF/dx at x = 0 is α·A alone,
    // and k_b·αA/(k_b + αA) with the bush in series.
    let pa = 0.5 * base.fd.supply.pressure_pa;
    let slope = |p: &DamperParams| {
        let mut d = Damper::new(p).expect("valid parameters");
        let mut s = *d.state();
        s.actuator_pressure_pa = pa;
        s.spool_m = dbw_physics::hydraulics::spool_for_pressure(
            pa,
            p.fd.valve.underlap_m,
            p.fd.supply.pressure_pa,
        );
        d.set_state(s);
        let v = 1e-4;
        let h = 1e-4;
        let cmd = DamperCommand {
            kind: CommandKind::Pressure,
            pressure_demand_pa: pa,
            ..Default::default()
        };
        let stroke = StrokeExtrapolation {
            x_m: 0.0,
            v_m_s: v,
            a_m_s2: 0.0,
        };
        let out = d.step_on_stroke(0, 0.0, &stroke, &cmd, h);
        // Mean force over [0, h] of a force rising with slope k: k·v·h/2.
        out.force_n / (0.5 * v * h)
    };
    let alpha = base.fd.force_per_pa() * pa;
    let pre = alpha * base.fd.bouc_wen.a_per_m;
    let got = slope(&base);
    assert!((got / pre - 1.0).abs() < 1e-3, "rigid: {got} vs {pre}");
    let series = kb * pre / (kb + pre);
    let got = slope(&with_bush);
    assert!((got / series - 1.0).abs() < 1e-3, "bush: {got} vs {series}");
}

#[test]
fn seal_friction_adds_a_smoothed_coulomb_force_and_asymmetry_scales_rebound() {
    let c = 1200.0;
    let fc = 80.0;
    let ratio = 1.6;
    let p = damper_params(
        "passive",
        &[
            ("damper", &format!("passive.damping_n_s_per_m:={c}")),
            ("damper", &format!("effects.seal_friction.force_n:={fc}")),
            (
                "damper",
                &format!("effects.asymmetric_damping.rebound_ratio:={ratio}"),
            ),
        ],
    );
    let d = Damper::new(&p).expect("valid parameters");
    let s = DamperState::default();
    for v in [-0.3, -0.004, 0.004, 0.3] {
        let viscous = if v > 0.0 { c * ratio * v } else { c * v };
        let want = viscous + fc * (v / SEAL_FRICTION_VELOCITY_M_S).tanh();
        let got = d.model().force_at(&s, 0.0, v, 0.0);
        assert!((got - want).abs() < 1e-9, "v = {v}: {got} vs {want}");
    }
}

#[test]
fn thermal_fade_at_constant_velocity_follows_its_closed_form() {
    let c = 2000.0;
    let ef = 500.0;
    let v = 0.3;
    let p = damper_params(
        "passive",
        &[
            ("damper", &format!("passive.damping_n_s_per_m:={c}")),
            (
                "damper",
                &format!("effects.thermal_fade.fade_energy_j:={ef}"),
            ),
        ],
    );
    let mut d = Damper::new(&p).expect("valid parameters");
    let h = 1e-3;
    let none = DamperCommand::default();
    for k in 0..3000u64 {
        let t = k as f64 * h;
        let stroke = StrokeExtrapolation {
            x_m: v * t,
            v_m_s: v,
            a_m_s2: 0.0,
        };
        let out = d.step_on_stroke(k, t, &stroke, &none, h);
        // Ė = c v² e^{−E/E_f} gives E = E_f ln(1 + c v² t / E_f) and F = c v / (1 + c v² t/E_f);
        // the step's mean force is the integral over it.
        let e = |t: f64| ef * (1.0 + c * v * v * t / ef).ln();
        let want = (e(t + h) - e(t)) / (v * h);
        assert!(
            (out.force_n / want - 1.0).abs() < 1e-9,
            "t = {t}: {} vs {want}",
            out.force_n
        );
    }
}

fn car(extra: &[(&str, &str)]) -> dbw_physics::params::VehicleParams {
    scenario_with("passive", "passive", extra, 1.0).vehicle
}

#[test]
fn payload_moves_the_body_mode_as_the_heavier_sprung_mass_does() {
    let dm = 80.0;
    let with = car(&[("quarter_car", &format!("effects.payload.mass_kg:={dm}"))]);
    let mut heavier = car(&[]);
    heavier.sprung_mass_kg += dm;
    let f_heavier = linear::undamped_natural_frequencies_hz(&heavier);
    // The plant's free response with the payload, from a body displacement: the period of
    // its slow mode, from its zero crossings (tyre damping off so the mode rings).
    let mut p = with.clone();
    p.tyre_damping_n_s_per_m = 0.0;
    let road = RoadSample::default();
    let mut q = QuarterCar::at_rest_on(&p, &road);
    // Start on the slow mode's shape so the fast mode stays out.
    let (m1, m2, ks, kt) = (
        p.sprung_mass_kg + dm,
        p.unsprung_mass_kg,
        p.suspension_stiffness_n_per_m,
        p.tyre_stiffness_n_per_m,
    );
    let w2 = (TAU * f_heavier.0).powi(2);
    // (k_s − m1 ω²) x1 = k_s x2 for the mode shape.
    let x1 = 0.01;
    let x2 = (ks - m1 * w2) * x1 / ks;
    let _ = (m2, kt);
    q.set_state([x1, 0.0, x2, 0.0], (0.0, 0.0));
    let h = 1e-4;
    let zero = DamperOutput {
        step: 0,
        time_s: 0.0,
        kind: dbw_physics::params::DamperKind::Passive,
        force_n: 0.0,
        static_force_n: 0.0,
        hysteresis_z: 0.0,
        current_a: 0.0,
        spool_position_m: 0.0,
        actuator_pressure_pa: 0.0,
        supply_pressure_pa: 0.0,
        drive_power_w: 0.0,
    };
    let mut crossings = Vec::new();
    let mut prev = x1;
    for k in 0..40_000 {
        q.advance(&road, &zero, h);
        let now = q.state()[0];
        if prev > 0.0 && now <= 0.0 {
            let frac = prev / (prev - now);
            crossings.push((k as f64 + frac) * h);
        }
        prev = now;
    }
    let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let f = 1.0 / period;
    assert!(
        (f / f_heavier.0 - 1.0).abs() < 1e-4,
        "body mode {f} Hz vs {} Hz for m1 + {dm} kg",
        f_heavier.0
    );
    let nominal = linear::undamped_natural_frequencies_hz(&car(&[]));
    assert!(f < 0.95 * nominal.0, "the payload must lower the body mode");
}

#[test]
fn bump_stop_tyre_lift_off_and_tyre_damping_act_in_the_plant() {
    let clearance = 0.02;
    let kbs = 1.0e5;
    let c2 = 900.0;
    let p = car(&[
        (
            "quarter_car",
            &format!("effects.bump_stop.clearance_m:={clearance}"),
        ),
        (
            "quarter_car",
            &format!("effects.bump_stop.stiffness_n_per_m:={kbs}"),
        ),
        ("quarter_car", "effects.tyre_lift_off.enabled:=true"),
        (
            "quarter_car",
            &format!("effects.tyre_damping.damping_n_s_per_m:={c2}"),
        ),
    ]);
    let q = QuarterCar::at_rest_on(&p, &RoadSample::default());
    let (m1, m2, ks, kt) = (
        p.sprung_mass_kg,
        p.unsprung_mass_kg,
        p.suspension_stiffness_n_per_m,
        p.tyre_stiffness_n_per_m,
    );
    // Bump stop: beyond the clearance in compression and in extension, not inside it.
    for x in [-0.03f64, -0.01, 0.01, 0.025] {
        let bump = if x.abs() > clearance {
            kbs * (x.abs() - clearance) * f64::signum(x)
        } else {
            0.0
        };
        let (a1, _) = q.accelerations(&[x, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0);
        let want = -(ks * x + bump) / m1;
        assert!((a1 - want).abs() < 1e-9, "x = {x}: {a1} vs {want}");
    }
    // Tyre damping replaces c2; lift-off clips the tyre's pull at the static wheel load.
    let (v2, rate) = (0.1, -0.05);
    let (a1, a2) = q.accelerations(&[0.0, 0.0, 0.001, v2], 0.0, 0.0, rate);
    let tyre = c2 * (v2 - rate) + kt * 0.001;
    assert!((a2 - (-(m1 * a1 + tyre) / m2)).abs() < 1e-9);
    let lifted = 0.05; // 50 mm above the road: k_t·x far beyond the wheel load
    let (a1, a2) = q.accelerations(&[0.0, 0.0, lifted, 0.0], 0.0, 0.0, 0.0);
    let load = (m1 + m2) * STANDARD_GRAVITY_M_S2;
    assert!(kt * lifted > load);
    assert!((a2 - (-(m1 * a1 + load) / m2)).abs() < 1e-9);
}

/// A run's records with a passive (constant) command, so that what the sensors report
/// cannot change what the car does.
fn passive_mrd_run(extra: &[(&str, &str)], duration: f64) -> Vec<StepRecord> {
    let sc = scenario_with("mrd", "passive", extra, duration);
    let mut out = Vec::new();
    run_blocks(&sc, |r| out.push(*r)).expect("the run completes");
    out
}

#[test]
fn state_delay_reports_the_state_of_t_minus_delay_while_the_car_runs_on() {
    let nominal = passive_mrd_run(&[("controller", "passive_current_a:=0.8")], 2.0);
    for delay in [0.005f64, 0.00725] {
        let delayed = passive_mrd_run(
            &[
                ("controller", "passive_current_a:=0.8"),
                (
                    "quarter_car",
                    &format!("effects.state_delay.delay_s:={delay}"),
                ),
            ],
            2.0,
        );
        // The damper strokes with the true state: its force is that of the nominal run.
        for (a, b) in nominal.iter().zip(&delayed) {
            assert_eq!(a.damper.force_n, b.damper.force_n, "step {}", a.state.step);
        }
        // Every field of car_state is the nominal one of t − delay. For a whole number of
        // steps that is a record of the nominal run; otherwise the model interpolates
        // linearly between the plant's 0.1 ms sub-steps (an error up to |ẍ|·dt²/8, 1.3e-7 m
        // for the 100 m/s² of relative acceleration a wheel reaches here), checked against
        // the cubic through the neighbouring records' displacements and velocities.
        let h = 1e-3;
        let m = (delay / h + 1e-9).floor() as usize;
        let r = delay / h - m as f64;
        for k in 100..delayed.len() - 1 {
            let got = &delayed[k].state;
            let (a, b) = (&nominal[k - m].state, &nominal[k - m - 1].state);
            if r < 1e-9 {
                let close = |g: f64, w: f64, what: &str| {
                    assert!(
                        (g - w).abs() <= 1e-9 * w.abs().max(1e-3),
                        "delay {delay}, step {k}, {what}: {g} vs {w}"
                    );
                };
                close(
                    got.suspension_deflection_m,
                    a.suspension_deflection_m,
                    "deflection",
                );
                close(
                    got.tyre_deflection_m,
                    a.tyre_deflection_m,
                    "tyre deflection",
                );
                close(
                    got.sprung_velocity_m_s,
                    a.sprung_velocity_m_s,
                    "sprung velocity",
                );
                close(
                    got.sprung_acceleration_m_s2,
                    a.sprung_acceleration_m_s2,
                    "sprung acceleration",
                );
            } else {
                // Hermite from b (at t − (m+1)h) to a (at t − mh), at 1 − r of the way.
                let s = 1.0 - r;
                let hermite = |x0: f64, v0: f64, x1: f64, v1: f64| {
                    let (s2, s3) = (s * s, s * s * s);
                    (2.0 * s3 - 3.0 * s2 + 1.0) * x0
                        + (s3 - 2.0 * s2 + s) * h * v0
                        + (-2.0 * s3 + 3.0 * s2) * x1
                        + (s3 - s2) * h * v1
                };
                let want = hermite(
                    b.suspension_deflection_m,
                    b.suspension_velocity_m_s,
                    a.suspension_deflection_m,
                    a.suspension_velocity_m_s,
                );
                assert!(
                    (got.suspension_deflection_m - want).abs() < 2e-7,
                    "delay {delay}, step {k}: deflection {} vs {want}",
                    got.suspension_deflection_m
                );
                let want = hermite(
                    b.sprung_displacement_m,
                    b.sprung_velocity_m_s,
                    a.sprung_displacement_m,
                    a.sprung_velocity_m_s,
                );
                assert!(
                    (got.sprung_displacement_m - want).abs() < 2e-7,
                    "delay {delay}, step {k}: body {} vs {want}",
                    got.sprung_displacement_m
                );
            }
            assert_eq!(got.step, k as u64);
        }
    }
}

#[test]
fn accel_bias_offsets_and_accel_lowpass_filters_only_the_sprung_acceleration() {
    let nominal = passive_mrd_run(&[], 6.0);
    let biased = passive_mrd_run(
        &[("quarter_car", "effects.accel_bias.bias_m_s2:=0.25")],
        6.0,
    );
    for (a, b) in nominal.iter().zip(&biased) {
        assert_eq!(a.damper.force_n, b.damper.force_n);
        let d = b.state.sprung_acceleration_m_s2 - a.state.sprung_acceleration_m_s2;
        assert!((d - 0.25).abs() < 1e-12);
        assert_eq!(
            a.state.unsprung_acceleration_m_s2,
            b.state.unsprung_acceleration_m_s2
        );
    }
    // The low-pass on a sinusoid at its corner: gain 1/√2 against the true acceleration.
    let fc = 2.0;
    let lowpassed = passive_mrd_run(
        &[
            ("road_generator", "profile:=sine"),
            ("road_generator", &format!("sine.frequency_hz:={fc}")),
            (
                "quarter_car",
                &format!("effects.accel_lowpass.cutoff_hz:={fc}"),
            ),
        ],
        6.0,
    );
    let truth = passive_mrd_run(
        &[
            ("road_generator", "profile:=sine"),
            ("road_generator", &format!("sine.frequency_hz:={fc}")),
        ],
        6.0,
    );
    let from = 3000;
    let a: Vec<f64> = truth[from..]
        .iter()
        .map(|r| r.state.sprung_acceleration_m_s2)
        .collect();
    let b: Vec<f64> = lowpassed[from..]
        .iter()
        .map(|r| r.state.sprung_acceleration_m_s2)
        .collect();
    let (ga, gb) = (
        amplitude_at(&a, 3.0, 1e-3, fc),
        amplitude_at(&b, 3.0, 1e-3, fc),
    );
    assert!(
        (gb / ga - 0.5f64.sqrt()).abs() < 2e-3,
        "low-pass gain at its corner {} (amplitudes {gb}, {ga})",
        gb / ga
    );
}

#[test]
fn effects_on_a_part_the_damper_lacks_and_clashing_effects_are_refused() {
    let files = common::param_files();
    let load = |extra: &[(&str, String)]| dbw_physics::runner::Scenario::load(&files, extra);
    let err = load(&[
        ("damper", "damper_type:=fd".into()),
        ("controller", "actuator:=fd".into()),
        ("damper", "effects.coil_lag.time_constant_s:=0.02".into()),
    ])
    .expect_err("coil_lag on the FD");
    let text = err.to_string();
    assert!(text.contains("effects.coil_lag"), "{text}");
    let err = load(&[
        ("damper", "damper_type:=fd".into()),
        ("controller", "actuator:=fd".into()),
        (
            "damper",
            "effects.mount_compliance.stiffness_n_per_m:=1e5".into(),
        ),
        ("damper", "effects.seal_friction.force_n:=20".into()),
    ])
    .expect_err("bush and seal friction on the FD");
    assert!(err.to_string().contains("seal_friction"), "{err}");
    let err = load(&[("quarter_car", "effects.payload.mass_kg:=-400".into())])
        .expect_err("a negative sprung mass");
    assert!(err.to_string().contains("effects.payload.mass_kg"), "{err}");
    let err = load(&[(
        "damper",
        "effects.mount_complience.stiffness_n_per_m:=1e5".into(),
    )])
    .expect_err("a misspelt effect");
    assert!(err.to_string().contains("mount_complience"), "{err}");
}

/// The force split into its linear coefficients (what a bench fit solves by least squares)
/// is the force the damper block evaluates, for each damper with every effect the registry
/// declares separable, at states across the stroke; and it is refused where a non-separable
/// effect is on.
#[test]
fn the_linear_split_of_the_force_is_the_evaluated_force_for_every_separable_effect() {
    use dbw_physics::damper::DamperModel;
    use dbw_physics::effects::CATALOGUE;
    for kind in ["mrd", "fd"] {
        for e in CATALOGUE {
            let base = damper_params(kind, &[]);
            if !e.acts_on_damper(base.damper_type) {
                continue;
            }
            let values: Vec<String> = e
                .parameters
                .iter()
                .map(|p| {
                    let v = if p.log_scale {
                        (p.fit_lo * p.fit_hi).sqrt()
                    } else {
                        0.5 * (p.fit_lo + p.fit_hi)
                    };
                    format!("{v:?}")
                })
                .collect();
            let keys: Vec<(String, String)> = if e.parameters.is_empty() {
                vec![(format!("effects.{}.enabled:=true", e.name), String::new())]
            } else {
                e.parameters
                    .iter()
                    .zip(&values)
                    .map(|(p, v)| (format!("effects.{}.{}:={v}", e.name, p.name), String::new()))
                    .collect()
            };
            let extra: Vec<(&str, &str)> =
                keys.iter().map(|(k, _)| ("damper", k.as_str())).collect();
            if e.node != "damper" {
                continue;
            }
            let p = damper_params(kind, &extra);
            let model = DamperModel::new(&p).expect("one effect builds");
            for (x, v, z, drive) in [
                (0.01, 0.2, 0.7, 0.8),
                (-0.02, -0.35, -0.9, 1.6),
                (0.0, 0.004, 0.1, 0.1),
                (0.005, -0.01, 0.95, 0.0),
            ] {
                // The drive output as the block holds it: MRD current [A], FD pressure [Pa].
                let drive = if kind == "fd" { drive * 5e5 } else { drive };
                let mut s = model.rest_state();
                s.z = z;
                s.current_a = drive;
                s.actuator_pressure_pa = drive;
                let evaluated = model
                    .evaluate(&s, x, v, 0.0, 0.0, Some((drive, 0.0)))
                    .force_n;
                match model.linear_terms(x, v, 0.0, z, drive) {
                    Some(t) => {
                        assert!(
                            e.separable,
                            "{kind} {}: split but not declared separable",
                            e.name
                        );
                        let theta: Vec<f64> = match kind {
                            "mrd" => {
                                let m = &p.mrd;
                                vec![
                                    m.hysteretic_force_n_at_0a,
                                    m.hysteretic_force_n_per_a,
                                    m.viscous_damping_n_s_per_m_at_0a,
                                    m.viscous_damping_n_s_per_m_per_a,
                                    m.stiffness_n_per_m_at_0a,
                                    m.stiffness_n_per_m_per_a,
                                    m.gas_force_n,
                                ]
                            }
                            _ => vec![p.fd.force_per_pa(), 0.0],
                        };
                        let split: f64 = t.rest
                            + theta
                                .iter()
                                .zip(t.columns())
                                .map(|(a, b)| a * b)
                                .sum::<f64>();
                        assert!(
                            (split - evaluated).abs() <= 1e-9 * evaluated.abs().max(1.0),
                            "{kind} {}: split {split} against evaluated {evaluated}",
                            e.name
                        );
                    }
                    None => assert!(
                        !e.separable,
                        "{kind} {}: declared separable but the physics does not split it",
                        e.name
                    ),
                }
            }
        }
    }
}

/// `inner_dashpot` against its definition (Spencer's model with the inner spring left out):
/// at a state z and stroke velocity v the force is c1·(α·z + c0·v)/(c0 + c1) + k0·x + f0 and
/// z is driven at w = (c1·v − α·z)/(c0 + c1); at rest the force relaxes with z; and a very
/// stiff c1 is the nominal model.
#[test]
fn an_inner_dashpot_is_spencers_series_element_and_its_stiff_limit_is_the_nominal_model() {
    use dbw_physics::damper::DamperModel;
    let (c1a, c1b) = (3000.0, 2000.0);
    let p = damper_params(
        "mrd",
        &[
            (
                "damper",
                &format!("effects.inner_dashpot.damping_n_s_per_m:={c1a}"),
            ),
            (
                "damper",
                &format!("effects.inner_dashpot.damping_per_ampere_n_s_per_m_per_a:={c1b}"),
            ),
        ],
    );
    let model = DamperModel::new(&p).expect("builds");
    let nominal = DamperModel::new(&damper_params("mrd", &[])).expect("builds");
    let m = &p.mrd;
    let (i, z, x, v) = (0.8, 0.6, 0.004, 0.05);
    let alpha = m.hysteretic_force_n_at_0a + m.hysteretic_force_n_per_a * i;
    let c0 = m.viscous_damping_n_s_per_m_at_0a + m.viscous_damping_n_s_per_m_per_a * i;
    let k0 = m.stiffness_n_per_m_at_0a + m.stiffness_n_per_m_per_a * i;
    let c1 = c1a + c1b * i;
    let mut s = model.rest_state();
    s.z = z;
    s.current_a = i;
    let e = model.evaluate(&s, x, v, 0.0, 0.0, Some((i, 0.0)));
    let expected = c1 * (alpha * z + c0 * v) / (c0 + c1) + k0 * x + m.gas_force_n;
    assert!(
        (e.force_n - expected).abs() < 1e-9 * expected.abs(),
        "{} vs {expected}",
        e.force_n
    );
    // z is driven at w: the nominal model's rate at velocity w.
    let w = (c1 * v - alpha * z) / (c0 + c1);
    let at_w = nominal.evaluate(&s, x, w, 0.0, 0.0, Some((i, 0.0)));
    assert!((e.rates.z - at_w.rates.z).abs() < 1e-12 * at_w.rates.z.abs().max(1.0));
    // At rest the element still moves: z relaxes towards zero (w = −α z/(c0 + c1) < 0).
    let rest = model.evaluate(&s, x, 0.0, 0.0, 0.0, Some((i, 0.0)));
    assert!(rest.rates.z < 0.0, "{}", rest.rates.z);
    assert_eq!(
        nominal
            .evaluate(&s, x, 0.0, 0.0, 0.0, Some((i, 0.0)))
            .rates
            .z,
        0.0
    );
    // A very stiff inner dashpot is the nominal model.
    let stiff = DamperModel::new(&damper_params(
        "mrd",
        &[
            ("damper", "effects.inner_dashpot.damping_n_s_per_m:=1e9"),
            (
                "damper",
                "effects.inner_dashpot.damping_per_ampere_n_s_per_m_per_a:=0.0",
            ),
        ],
    ))
    .expect("builds");
    let a = stiff.evaluate(&s, x, v, 0.0, 0.0, Some((i, 0.0))).force_n;
    let b = nominal.evaluate(&s, x, v, 0.0, 0.0, Some((i, 0.0))).force_n;
    assert!((a - b).abs() < 1e-5 * b.abs(), "{a} vs {b}");
}

/// `backlash` against its definition: on a slow sinusoid at a constant pressure, once the
/// brake has unloaded after a reversal the force stays at zero while the rod crosses the
/// gap, then builds to the sliding force the other way; without it the force never rests
/// at zero.
#[test]
fn backlash_leaves_no_force_across_its_gap_after_each_reversal() {
    let gap = 0.004;
    let amplitude = 0.02;
    let run = |p: &DamperParams| -> Vec<(f64, f64)> {
        let mut d = Damper::new(p).expect("valid parameters");
        let f = 0.5;
        let w = TAU * f;
        let n = 4000u64;
        let h = 1.0 / f / n as f64;
        let cmd = DamperCommand {
            kind: CommandKind::Pressure,
            pressure_demand_pa: p.fd.supply.pressure_pa,
            ..Default::default()
        };
        let mut out = Vec::new();
        for k in 0..3 * n {
            let t = k as f64 * h;
            let stroke = StrokeExtrapolation {
                x_m: amplitude * (w * t).sin(),
                v_m_s: amplitude * w * (w * t).cos(),
                a_m_s2: -amplitude * w * w * (w * t).sin(),
            };
            let rec = d.step_on_stroke(k, t, &stroke, &cmd, h);
            if k >= 2 * n {
                out.push((stroke.x_m, rec.force_n));
            }
        }
        out
    };
    let with = damper_params(
        "fd",
        &[("damper", &format!("effects.backlash.gap_m:={gap}"))],
    );
    let without = damper_params("fd", &[]);
    let peak = |v: &[(f64, f64)]| v.iter().map(|(_, f)| f.abs()).fold(0.0, f64::max);
    let a = run(&with);
    let b = run(&without);
    let sliding = peak(&b);
    assert!(sliding > 100.0, "{sliding}");
    // The stroke over which the force stays within 1 % of the sliding force: about the gap
    // on each of the cycle's two crossings with backlash, next to nothing without.
    let resting = |v: &[(f64, f64)]| -> f64 {
        v.windows(2)
            .filter(|w| w[0].1.abs() < 0.01 * sliding && w[1].1.abs() < 0.01 * sliding)
            .map(|w| (w[1].0 - w[0].0).abs())
            .sum()
    };
    let rest_with = resting(&a);
    let rest_without = resting(&b);
    assert!(
        (rest_with - 2.0 * gap).abs() < 0.15 * gap,
        "resting stroke {rest_with} m per cycle, expected two gaps of {gap} m"
    );
    assert!(rest_without < 0.1 * gap, "{rest_without}");
    // And the sliding force is reached once the slack is taken up.
    assert!(
        (peak(&a) - sliding).abs() < 0.02 * sliding,
        "{} vs {sliding}",
        peak(&a)
    );
}

/// `fluid_inertia` against its definition: the force gains m·ẍ at an instant, and over a
/// step of constant stroke acceleration the mean force gains exactly m·a, whatever the
/// damper's own state does.
#[test]
fn fluid_inertia_adds_the_mass_times_the_stroke_acceleration() {
    let m = 12.0;
    let with = damper_params(
        "mrd",
        &[("damper", &format!("effects.fluid_inertia.mass_kg:={m}"))],
    );
    let without = damper_params("mrd", &[]);
    let (a_model, b_model) = (
        dbw_physics::damper::DamperModel::new(&with).expect("builds"),
        dbw_physics::damper::DamperModel::new(&without).expect("builds"),
    );
    let s = a_model.rest_state();
    let (x, v, acc) = (0.003, -0.2, 7.5);
    let diff = a_model.force_at(&s, x, v, acc) - b_model.force_at(&s, x, v, acc);
    assert!((diff - m * acc).abs() < 1e-9, "{diff}");
    // Over a step: the same stroke for both, the mean forces differ by m·a.
    let stroke = StrokeExtrapolation {
        x_m: x,
        v_m_s: v,
        a_m_s2: acc,
    };
    let h = 1e-3;
    let (mut d1, mut d2) = (
        Damper::new(&with).expect("valid"),
        Damper::new(&without).expect("valid"),
    );
    let f1 = d1.step_on_stroke(0, 0.0, &stroke, &current(0.5), h).force_n;
    let f2 = d2.step_on_stroke(0, 0.0, &stroke, &current(0.5), h).force_n;
    assert!(
        ((f1 - f2) - m * acc).abs() < 1e-9,
        "{} against {}",
        f1 - f2,
        m * acc
    );
    // And the states evolve alike: the inertia does no work on them.
    assert_eq!(d1.state(), d2.state());
}
