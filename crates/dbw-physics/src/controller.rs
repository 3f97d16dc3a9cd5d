//! The controllers: the crisp variable-structure controller of eq 10, its fuzzified form of
//! Table 1 and Fig 9, a passive (constant) command, and the classic semi-active laws the
//! paper's controller is measured against (skyhook, groundhook, the acceleration-driven
//! damper and the mixed skyhook-ADD; see [`law_force`]).
//!
//! Fuzzy controller, as read here from the paper:
//! - inputs: the normalised deflection ξ = x/x_s and rate η = ẋ/v_s, clipped to [−1, 1];
//! - membership functions (Fig 9): two complementary straight ramps per input,
//!   pos(ξ) = (1 + ξ)/2 and neg(ξ) = (1 − ξ)/2, crossing at 0.5 at ξ = 0 and saturating at
//!   ±1 (outside ±1 the input is fully pos or fully neg);
//! - rules (Table 1): (neg, neg) SMALL, (neg, pos) BIG, (pos, neg) BIG, (pos, pos) SMALL,
//!   with the product as AND;
//! - output singletons SMALL = 0 and BIG = the largest command, weighted-average
//!   defuzzification: command/BIG = Σ w·out / Σ w = (1 − ξη)/2.
//!
//! The output is the BIG command (i_max or P_max) when x·ẋ < 0 far from the switching lines
//! and 0 when x·ẋ > 0, as eq 10 switches, and it passes between the two continuously.

// sign(0) = 0, as eq 10 needs (no force when ẋ = 0).
use crate::numerics::sign_or_zero as sign;
use crate::params::{ControlLaw, ControllerParams, DamperKind, VscParams};
use crate::signals::{CarState, CommandKind, DamperCommand};

/// Eq 10: F = δ·k_s·|x|·sign(ẋ) if x·ẋ ≤ 0, else 0 [N].
#[inline]
pub fn vsc_force(delta: f64, ks: f64, x: f64, v: f64) -> f64 {
    if x * v <= 0.0 {
        delta * ks * x.abs() * sign(v)
    } else {
        0.0
    }
}

/// Membership of ξ in `pos`: (1 + ξ)/2 on [−1, 1], 0 below, 1 above.
#[inline]
pub fn membership_pos(xi: f64) -> f64 {
    (0.5 * (1.0 + xi)).clamp(0.0, 1.0)
}

/// Membership of ξ in `neg`: 1 − pos(ξ).
#[inline]
pub fn membership_neg(xi: f64) -> f64 {
    1.0 - membership_pos(xi)
}

/// The fuzzy controller's output as a fraction of BIG, for normalised ξ and η, by
/// evaluating the four rules of Table 1 and the weighted average.
pub fn fuzzy_fraction(xi: f64, eta: f64) -> f64 {
    const SMALL: f64 = 0.0;
    const BIG: f64 = 1.0;
    let (xn, xp) = (membership_neg(xi), membership_pos(xi));
    let (vn, vp) = (membership_neg(eta), membership_pos(eta));
    let rules = [
        (xn * vn, SMALL),
        (xn * vp, BIG),
        (xp * vn, BIG),
        (xp * vp, SMALL),
    ];
    let weight: f64 = rules.iter().map(|(w, _)| w).sum();
    let weighted: f64 = rules.iter().map(|(w, out)| w * out).sum();
    weighted / weight
}

/// The controller block.
#[derive(Debug, Clone)]
pub struct Controller {
    p: ControllerParams,
}

impl Controller {
    /// The controller with the given parameters.
    pub fn new(p: &ControllerParams) -> Self {
        Controller { p: p.clone() }
    }

    /// The parameters.
    pub fn params(&self) -> &ControllerParams {
        &self.p
    }

    /// The command for the state at t_k.
    pub fn command(&self, state: &CarState) -> DamperCommand {
        let x = state.suspension_deflection_m;
        let v = state.suspension_velocity_m_s;
        let p = &self.p;
        let kind = match p.actuator {
            DamperKind::Passive => CommandKind::None,
            DamperKind::Mrd => CommandKind::Current,
            DamperKind::Fd => CommandKind::Pressure,
        };
        let mut cmd = DamperCommand {
            step: state.step,
            time_s: state.time_s,
            kind,
            current_demand_a: 0.0,
            pressure_demand_pa: 0.0,
            desired_force_n: f64::NAN,
        };
        match (p.law, p.actuator) {
            (_, DamperKind::Passive) => {}
            (ControlLaw::Passive, DamperKind::Mrd) => cmd.current_demand_a = p.passive_current_a,
            (ControlLaw::Passive, DamperKind::Fd) => cmd.pressure_demand_pa = p.passive_pressure_pa,
            (ControlLaw::Fuzzy, actuator) => {
                let xi = (x / p.fuzzy.deflection_scale_m).clamp(-1.0, 1.0);
                let eta = (v / p.fuzzy.velocity_scale_m_per_s).clamp(-1.0, 1.0);
                let fraction = fuzzy_fraction(xi, eta);
                match actuator {
                    DamperKind::Mrd => cmd.current_demand_a = fraction * p.max_current_a,
                    _ => cmd.pressure_demand_pa = fraction * p.max_pressure_pa,
                }
            }
            (law, actuator) => {
                let force = law_force(p, state);
                cmd.desired_force_n = force;
                // A semi-active damper can only dissipate: a force of the other sign is
                // asked as the least input (eq 10's force is dissipative by construction).
                let force = if force * v < 0.0 { 0.0 } else { force };
                debug_assert!(law != ControlLaw::Passive && law != ControlLaw::Fuzzy);
                match actuator {
                    DamperKind::Mrd => {
                        cmd.current_demand_a = current_for_force(&p.vsc, force, v, p.max_current_a)
                    }
                    _ => {
                        cmd.pressure_demand_pa =
                            pressure_for_force(&p.vsc, force, p.max_pressure_pa)
                    }
                }
            }
        }
        cmd
    }
}

/// The force a force-asking law (the crisp VSC and the classic laws) asks for at `state`
/// [N], positive in the sense of a passive damper's c·ẋ (it pushes the body up and the
/// wheel down when the suspension extends). It may be non-dissipative (skyhook,
/// groundhook): an actuator that can only dissipate is to clip it. 0 for the laws that ask
/// for an input rather than a force (passive, fuzzy).
pub fn law_force(p: &ControllerParams, state: &CarState) -> f64 {
    let x = state.suspension_deflection_m;
    let v = state.suspension_velocity_m_s;
    let body_v = state.sprung_velocity_m_s;
    let body_a = state.sprung_acceleration_m_s2;
    let c = &p.classic;
    let two_state = |hard: bool| {
        let damping = if hard {
            c.hard_damping_n_s_per_m
        } else {
            c.soft_damping_n_s_per_m
        };
        damping * v
    };
    match p.law {
        ControlLaw::Passive | ControlLaw::Fuzzy => 0.0,
        ControlLaw::Vsc => vsc_force(p.vsc.gain_delta, p.vsc.suspension_stiffness_n_per_m, x, v),
        ControlLaw::Skyhook => c.skyhook_damping_n_s_per_m * body_v,
        ControlLaw::Groundhook => -c.groundhook_damping_n_s_per_m * state.unsprung_velocity_m_s,
        // m1·ẍ1 = −k_s·x − F: more damping force c·ẋ lowers ẍ1 toward zero when ẍ1 and ẋ
        // have the same sign.
        ControlLaw::Add => two_state(body_a * v > 0.0),
        ControlLaw::SkyhookAdd => {
            let alpha = 1.0 / (2.0 * std::f64::consts::PI * c.mix_crossover_hz);
            let fast = body_v * body_v - alpha * alpha * body_a * body_a <= 0.0;
            if fast {
                two_state(body_a * v > 0.0)
            } else {
                two_state(body_v * v > 0.0)
            }
        }
    }
}

/// The current at which the MRD's post-yield force α(i) + c0(i)|ẋ| equals |F|, clipped to
/// [0, i_max] [A].
pub fn current_for_force(cal: &VscParams, force_n: f64, v: f64, i_max: f64) -> f64 {
    let v = v.abs();
    let at_zero = cal.mrd_force_n_at_0a + cal.mrd_viscous_n_s_per_m_at_0a * v;
    let per_amp = cal.mrd_force_n_per_a + cal.mrd_viscous_n_s_per_m_per_a * v;
    ((force_n.abs() - at_zero) / per_amp).clamp(0.0, i_max)
}

/// The pressure at which the FD slides with force |F|, clipped to [0, P_max] [Pa].
pub fn pressure_for_force(cal: &VscParams, force_n: f64, p_max: f64) -> f64 {
    (force_n.abs() / cal.fd_force_n_per_pa).clamp(0.0, p_max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fuzzy_matches_the_closed_form_of_the_rule_base() {
        for i in -10..=10 {
            for j in -10..=10 {
                let (xi, eta) = (i as f64 / 10.0, j as f64 / 10.0);
                let f = fuzzy_fraction(xi, eta);
                assert!((f - 0.5 * (1.0 - xi * eta)).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn sign_of_zero_is_zero() {
        assert_eq!(vsc_force(1.5, 20_000.0, 0.01, 0.0), 0.0);
        assert_eq!(vsc_force(1.5, 20_000.0, 0.0, 0.3), 0.0);
    }

    fn params(law: ControlLaw) -> ControllerParams {
        let sc = crate::runner::Scenario::load(&crate::params::default_param_files(), &[])
            .expect("the project's parameters");
        let mut p = sc.controller;
        p.law = law;
        p
    }

    /// A state with body velocity `v1`, wheel velocity `v2` and body acceleration `a1`.
    fn moving(v1: f64, v2: f64, a1: f64) -> CarState {
        CarState {
            step: 0,
            time_s: 0.0,
            sprung_displacement_m: 0.0,
            sprung_velocity_m_s: v1,
            unsprung_displacement_m: 0.0,
            unsprung_velocity_m_s: v2,
            sprung_acceleration_m_s2: a1,
            unsprung_acceleration_m_s2: 0.0,
            suspension_deflection_m: 0.0,
            suspension_velocity_m_s: v1 - v2,
            tyre_deflection_m: 0.0,
        }
    }

    #[test]
    fn skyhook_asks_for_the_body_velocity_times_its_coefficient() {
        let p = params(ControlLaw::Skyhook);
        let c = p.classic.skyhook_damping_n_s_per_m;
        // Body up at 0.2 m/s, wheel up faster: the suspension closes (ẋ < 0) and the
        // skyhook force c·ẋ1 > 0 would push: asked for, but commanded as the least input.
        let s = moving(0.2, 0.5, 0.0);
        assert_eq!(law_force(&p, &s), c * 0.2);
        let cmd = Controller::new(&p).command(&s);
        assert_eq!(cmd.desired_force_n, c * 0.2);
        assert_eq!(cmd.current_demand_a, 0.0);
        // Body up, wheel down: dissipative, so a current that gives that force.
        let s = moving(0.2, -0.1, 0.0);
        let cmd = Controller::new(&p).command(&s);
        let expected = current_for_force(&p.vsc, c * 0.2, 0.3, p.max_current_a);
        assert_eq!(cmd.current_demand_a, expected);
        assert!(expected > 0.0);
    }

    #[test]
    fn groundhook_asks_against_the_wheel_velocity() {
        let p = params(ControlLaw::Groundhook);
        let c = p.classic.groundhook_damping_n_s_per_m;
        assert_eq!(law_force(&p, &moving(0.0, 0.4, 0.0)), -c * 0.4);
    }

    #[test]
    fn add_is_hard_when_body_acceleration_and_stroke_velocity_agree() {
        let p = params(ControlLaw::Add);
        let (hard, soft) = (
            p.classic.hard_damping_n_s_per_m,
            p.classic.soft_damping_n_s_per_m,
        );
        // ẋ = 0.3 m/s.
        assert_eq!(law_force(&p, &moving(0.3, 0.0, 2.0)), hard * 0.3);
        assert_eq!(law_force(&p, &moving(0.3, 0.0, -2.0)), soft * 0.3);
        assert_eq!(law_force(&p, &moving(-0.3, 0.0, -2.0)), hard * -0.3);
    }

    #[test]
    fn skyhook_add_switches_at_its_crossover_frequency() {
        let mut p = params(ControlLaw::SkyhookAdd);
        p.classic.mix_crossover_hz = 1.0;
        let hard = p.classic.hard_damping_n_s_per_m;
        let w = 2.0 * std::f64::consts::PI;
        // A body motion at 2 Hz (|ẍ1| = 4π|ẋ1|): ADD decides. ẍ1·ẋ > 0 but ẋ1·ẋ < 0.
        let fast = moving(-0.1, -0.4, 2.0 * w * 0.1);
        assert_eq!(law_force(&p, &fast), hard * fast.suspension_velocity_m_s);
        // The same velocities at 0.5 Hz: skyhook decides, and ẋ1·ẋ < 0 means soft.
        let slow = moving(-0.1, -0.4, 0.5 * w * 0.1);
        assert_eq!(
            law_force(&p, &slow),
            p.classic.soft_damping_n_s_per_m * slow.suspension_velocity_m_s
        );
    }

    #[test]
    fn the_classic_laws_are_read_from_a_parameter_file_by_name() {
        for (name, law) in [
            ("skyhook", ControlLaw::Skyhook),
            ("groundhook", ControlLaw::Groundhook),
            ("add", ControlLaw::Add),
            ("skyhook_add", ControlLaw::SkyhookAdd),
        ] {
            assert_eq!(ControlLaw::parse(name), Some(law));
            assert_eq!(law.as_str(), name);
            let sc = crate::runner::Scenario::load(
                &crate::params::default_param_files(),
                &[("controller", format!("law:={name}"))],
            )
            .expect("the law loads");
            assert_eq!(sc.controller.law, law);
        }
    }
}
