//! Invariants that must hold for any input: property tests.

mod common;

use common::scenario_with;
use dbw_physics::bouc_wen::BoucWen;
use dbw_physics::characteristics::{BenchSpec, dissipated_energy_j, run_bench};
use dbw_physics::controller::{Controller, fuzzy_fraction, vsc_force};
use dbw_physics::hydraulics;
use dbw_physics::numerics::rk4_step;
use dbw_physics::params::BoucWenParams;
use dbw_physics::signals::{CarState, CommandKind, DamperCommand};
use proptest::prelude::*;

fn bouc_wen_shape() -> impl Strategy<Value = BoucWenParams> {
    // Any shape the parameter checks accept: A > 0, γ > 0, −γ < β ≤ γ, n in [1, 4].
    (1.0f64..5000.0, 1.0f64..5000.0, -0.99f64..1.0, 1.0f64..4.0).prop_map(
        |(a, gamma, beta_ratio, n)| BoucWenParams {
            a_per_m: a,
            gamma_per_m: gamma,
            beta_per_m: beta_ratio * gamma,
            n,
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// From z(0) = 0, |z| never exceeds (A/(β+γ))^(1/n), whatever the velocity history.
    #[test]
    fn bouc_wen_z_stays_within_its_bound(
        shape in bouc_wen_shape(),
        velocities in prop::collection::vec(-1.0f64..1.0, 1..40),
    ) {
        let bw = BoucWen::new(&shape);
        let bound = bw.bound();
        let mut z = 0.0f64;
        // Each velocity is held for a stroke of at most a few pre-yield lengths 1/A; the
        // step resolves 1/A into 200 parts at the largest velocity.
        let dt = 1.0 / (shape.a_per_m * 200.0);
        for v in velocities {
            for k in 0..400 {
                z = rk4_step(&[z], k as f64 * dt, dt, |_, y| [bw.rate(y[0], v)])[0];
                prop_assert!(z.abs() <= bound * (1.0 + 1e-6), "|z| = {} > bound {}", z.abs(), bound);
            }
        }
    }

    /// Over a closed stroke cycle the damper dissipates energy: ∮ F dx > 0.
    #[test]
    fn dampers_dissipate_energy_over_every_cycle(
        freq in 0.2f64..8.0,
        amplitude_mm in 1.0f64..40.0,
        current in 0.0f64..2.0,
        pressure_fraction in 0.05f64..1.0,
        damper in prop::sample::select(vec!["mrd", "fd"]),
    ) {
        let sc = scenario_with(damper, "passive", &[], 1.0);
        let command = if damper == "mrd" {
            DamperCommand { kind: CommandKind::Current, current_demand_a: current, ..Default::default() }
        } else {
            DamperCommand {
                kind: CommandKind::Pressure,
                pressure_demand_pa: pressure_fraction * sc.damper.fd.supply.pressure_pa,
                ..Default::default()
            }
        };
        let spec = BenchSpec {
            frequency_hz: freq,
            amplitude_m: amplitude_mm * 1e-3,
            warmup_cycles: 2,
            samples_per_cycle: 800,
            command,
        };
        let energy = dissipated_energy_j(&run_bench(&sc.damper, &spec).expect("valid"));
        prop_assert!(energy > 0.0, "energy per cycle {energy} J");
    }

    /// The fuzzy output stays in [0, 1] of BIG and is continuous: it is Lipschitz with
    /// constant 1/2 in each normalised input, across the switching lines x = 0, ẋ = 0 too.
    #[test]
    fn fuzzy_output_is_bounded_and_continuous(
        xi in -1.5f64..1.5, eta in -1.5f64..1.5, dxi in -0.2f64..0.2, deta in -0.2f64..0.2,
    ) {
        let clip = |v: f64| v.clamp(-1.0, 1.0);
        let a = fuzzy_fraction(clip(xi), clip(eta));
        let b = fuzzy_fraction(clip(xi + dxi), clip(eta + deta));
        prop_assert!((0.0..=1.0).contains(&a));
        prop_assert!((a - b).abs() <= 0.5 * (dxi.abs() + deta.abs()) + 1e-12);
    }

    /// The crisp VSC is eq 10 and is dissipative (F·ẋ ≥ 0), so a semi-active damper can
    /// produce it.
    #[test]
    fn vsc_is_eq_10_and_dissipative(x in -0.05f64..0.05, v in -1.0f64..1.0, delta in 0.0f64..3.0) {
        let ks = 18_000.0;
        let f = vsc_force(delta, ks, x, v);
        let expected = if x * v <= 0.0 { delta * ks * x.abs() * v.signum() } else { 0.0 };
        prop_assert!((f - expected).abs() <= 1e-9 * (1.0 + expected.abs()));
        prop_assert!(f * v >= 0.0);
    }

    /// The inverse of eq 9 is monotonic and lands on the demanded pressure.
    #[test]
    fn eq9_inverse_is_monotonic(p1 in 0.0f64..1.0, p2 in 0.0f64..1.0) {
        let (u, ps) = (2e-5, 3e6);
        let s1 = hydraulics::spool_for_pressure(p1 * ps, u, ps);
        let s2 = hydraulics::spool_for_pressure(p2 * ps, u, ps);
        if p1 < p2 {
            prop_assert!(s1 <= s2);
        }
        prop_assert!((hydraulics::static_pressure(s1, u, ps) - p1 * ps).abs() < 1e-6 * ps);
    }

    /// The VSC's current command puts the MRD's post-yield force at the asked force when
    /// the current is inside [0, i_max].
    #[test]
    fn vsc_current_realises_the_force_on_the_post_yield_branch(x in -0.05f64..0.05, v in -1.0f64..1.0) {
        let sc = scenario_with("mrd", "vsc", &[], 1.0);
        let ctl = Controller::new(&sc.controller);
        let state = CarState { suspension_deflection_m: x, suspension_velocity_m_s: v, ..Default::default() };
        let cmd = ctl.command(&state);
        let cal = &sc.controller.vsc;
        let i = cmd.current_demand_a;
        prop_assert!((0.0..=sc.controller.max_current_a).contains(&i));
        let force = cmd.desired_force_n.abs();
        let realised = cal.mrd_force_n_at_0a + cal.mrd_force_n_per_a * i
            + (cal.mrd_viscous_n_s_per_m_at_0a + cal.mrd_viscous_n_s_per_m_per_a * i) * v.abs();
        if i > 0.0 && i < sc.controller.max_current_a {
            prop_assert!((realised - force).abs() < 1e-6 * (1.0 + force));
        } else if i == 0.0 {
            prop_assert!(realised >= force - 1e-9, "0 A gives {realised} N, more than the {force} N asked");
        } else {
            prop_assert!(realised <= force + 1e-9);
        }
    }
}

#[test]
fn fuzzy_controller_gives_table_1_at_the_corners() {
    // Table 1: (x neg, ẋ neg) SMALL; (neg, pos) BIG; (pos, neg) BIG; (pos, pos) SMALL;
    // SMALL = 0, BIG = i_max (MRD) or P_max (FD). Inputs beyond the scales saturate.
    for damper in ["mrd", "fd"] {
        let sc = scenario_with(damper, "fuzzy", &[], 1.0);
        // BIG is the paper's i_max = 2 A for the MRD and the supply pressure for the FD.
        let big = if damper == "mrd" {
            assert_eq!(sc.controller.max_current_a, 2.0);
            sc.controller.max_current_a
        } else {
            assert_eq!(
                sc.controller.max_pressure_pa,
                sc.damper.fd.supply.pressure_pa
            );
            sc.controller.max_pressure_pa
        };
        let ctl = Controller::new(&sc.controller);
        let xs = sc.controller.fuzzy.deflection_scale_m;
        let vs = sc.controller.fuzzy.velocity_scale_m_per_s;
        for scale in [1.0, 3.0] {
            for (sx, sv, expected) in [
                (-1.0, -1.0, 0.0),
                (-1.0, 1.0, big),
                (1.0, -1.0, big),
                (1.0, 1.0, 0.0),
            ] {
                let state = CarState {
                    suspension_deflection_m: sx * xs * scale,
                    suspension_velocity_m_s: sv * vs * scale,
                    ..Default::default()
                };
                let cmd = ctl.command(&state);
                let got = if damper == "mrd" {
                    cmd.current_demand_a
                } else {
                    cmd.pressure_demand_pa
                };
                assert!(
                    (got - expected).abs() < 1e-9 * big,
                    "{damper} corner ({sx}, {sv}) x{scale}: {got}, Table 1 says {expected}"
                );
                let kind = if damper == "mrd" {
                    CommandKind::Current
                } else {
                    CommandKind::Pressure
                };
                assert_eq!(cmd.kind, kind);
            }
        }
    }
}

#[test]
fn fuzzy_controller_is_continuous_across_the_switching_lines() {
    // Crossing x = 0 or ẋ = 0, where eq 10 switches, the fuzzy command moves by no more
    // than the inputs' change allows.
    let sc = scenario_with("mrd", "fuzzy", &[], 1.0);
    let ctl = Controller::new(&sc.controller);
    let xs = sc.controller.fuzzy.deflection_scale_m;
    let vs = sc.controller.fuzzy.velocity_scale_m_per_s;
    let eps = 1e-7;
    for t in [-0.9, -0.3, 0.4, 0.8] {
        let at = |x: f64, v: f64| {
            ctl.command(&CarState {
                suspension_deflection_m: x,
                suspension_velocity_m_s: v,
                ..Default::default()
            })
            .current_demand_a
        };
        let across_x = (at(eps * xs, t * vs) - at(-eps * xs, t * vs)).abs();
        let across_v = (at(t * xs, eps * vs) - at(t * xs, -eps * vs)).abs();
        assert!(
            across_x < 1e-6 && across_v < 1e-6,
            "jump {across_x} / {across_v} A"
        );
    }
}
