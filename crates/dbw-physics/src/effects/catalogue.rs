//! The declarations: one per effect, the whole library. See [`super::registry`] for what
//! each declaration gives, and `damper.rs` / `quarter_car.rs` for the equations.
//!
//! Ranges: `valid` is what a parameter file may hold (refused outside it), `fit` is the
//! physical range a diagnosis searches, `bench` the range the blind benchmark draws a
//! hidden size from (where the effect acts on these cars, narrower than the fit range).

use super::registry::effect_registry;
use super::{ALL_DAMPERS, DRIVEN, EffectContext, FD, MRD, VISCOUS, no_check, param};
use crate::params::Check;

/// `payload` must leave a positive sprung mass.
fn leaves_a_sprung_mass(e: &Payload, context: &EffectContext, c: &mut Check) {
    if let Some(m1) = context.sprung_mass_kg {
        c.that(
            "payload.mass_kg",
            m1 + e.mass_kg > 0.0,
            e.mass_kg,
            "a mass change that leaves a positive sprung mass (and below 1e5 kg)",
        );
    }
}

effect_registry! {
    /// The effects on the damper node's blocks: its drive and its force law.
    section DamperEffects for crate::params::node::DAMPER {
        /// `command_delay`: the drive acts on the command of t − delay (the MRD's coil
        /// input, the FD's valve demand).
        command_delay => CommandDelay {
            block: Drive,
            dampers: DRIVEN,
            acts_on: "the drive's input (MRD coil, FD valve)",
            library: Both,
            separable: true,
            drawn: true,
            footprint: [Drive],
            check: no_check,
            definition: "the drive acts on the command of t - delay (MRD coil input; FD valve demand)",
            parameters {
                /// The delay [s].
                delay_s: param("s", "the drive acts on the command of t - delay")
                    .valid(0.0, 1.0).fit_log(1e-4, 0.2).bench_log(0.002, 0.02),
            }
        }
        /// `coil_lag`: an extra first-order lag in series with the MRD coil's own.
        coil_lag => CoilLag {
            block: Drive,
            dampers: MRD,
            acts_on: "the MRD's coil",
            library: Both,
            separable: true,
            drawn: true,
            footprint: [Drive],
            check: no_check,
            definition: "an extra first-order lag in series with the MRD coil's own",
            parameters {
                /// Its time constant [s].
                time_constant_s: param("s", "time constant of a first-order lag in series with the coil's own")
                    .valid(1e-6, 10.0).fit_log(2e-4, 0.5).bench_log(0.005, 0.05),
            }
        }
        /// `coil_slew_limit`: |di/dt| of the MRD coil current is limited (by the driver's
        /// supply voltage).
        coil_slew_limit => CoilSlewLimit {
            block: Drive,
            dampers: MRD,
            acts_on: "the MRD's coil",
            library: Both,
            separable: true,
            drawn: true,
            footprint: [Drive],
            check: no_check,
            definition: "|di/dt| of the MRD coil current limited to this (supply voltage)",
            parameters {
                /// The largest |di/dt| [A/s].
                slew_a_per_s: param("A/s", "the largest |di/dt| of the coil current")
                    .valid(1e-3, 1e7).fit_log(1.0, 2e4).bench_log(20.0, 100.0),
            }
        }
        /// `nonlinear_hydraulics`: the FD's drive of eq 5-8 in place of the linearised one
        /// (as `fd.drive: nonlinear`).
        nonlinear_hydraulics => NonlinearHydraulics {
            block: Drive,
            dampers: FD,
            acts_on: "the FD's hydraulics",
            library: Both,
            separable: true,
            drawn: true,
            footprint: [Drive],
            check: no_check,
            definition: "the nonlinear drive of eq 5-8 where the nominal model has the linearised one",
            parameters {}
        }
        /// `magnetic_saturation`: α(i) and c0(i) are evaluated at i_s·tanh(i/i_s) instead
        /// of i.
        magnetic_saturation => MagneticSaturation {
            block: Damper,
            dampers: MRD,
            acts_on: "the MRD's yield force and viscous damping",
            library: Both,
            separable: true,
            drawn: true,
            footprint: [Damper],
            check: no_check,
            definition: "alpha(i) and c0(i) are evaluated at i_s tanh(i/i_s) instead of i",
            parameters {
                /// i_s [A].
                saturation_current_a: param("A", "i_s: alpha(i) and c0(i) are evaluated at i_s tanh(i/i_s)")
                    .valid(1e-3, 1e3).fit_log(0.05, 50.0).bench_log(0.5, 2.0),
            }
        }
        /// `current_exponent`: the MRD's yield force and viscous damping grow with the
        /// current as (i/i_r)^p, not linearly, i_r the damper's rated current
        /// (`mrd.max_current_a`): α(i) = α0 + α1·i_r·(i/i_r)^p and c0(i) likewise, so the
        /// law is unchanged at the rated current and p = 1 is the nominal model.
        current_exponent => CurrentExponent {
            block: Damper,
            dampers: MRD,
            acts_on: "the MRD's yield force and viscous damping",
            library: Both,
            separable: true,
            drawn: true,
            footprint: [Damper],
            check: no_check,
            definition: "alpha(i) = alpha0 + alpha1 i_r (i/i_r)^p and c0(i) likewise, i_r the rated current (mrd.max_current_a)",
            parameters {
                /// p [-].
                exponent: param("-", "p: the coefficients grow as (i/i_r)^p")
                    .valid(0.05, 10.0).fit_log(0.3, 3.0).bench(1.3, 2.0).reciprocal_with(0.5),
            }
        }
        /// `inner_dashpot` (Spencer, Dyke, Sain & Carlson 1997, the modified Bouc-Wen
        /// model): the MRD's Bouc-Wen element and its dashpot c0 act on an inner stroke y
        /// that a dashpot c1(i) = c1a + c1b·i joins to the body, c1·ẏ = α·z + c0·(ẋ − ẏ),
        /// the force c1·ẏ + k0·x + f0. It rolls the force off at low velocity inside the
        /// loop; the nominal model is the limit c1 → ∞.
        inner_dashpot => InnerDashpot {
            block: Damper,
            dampers: MRD,
            acts_on: "the MRD's hysteresis and viscous element",
            library: Both,
            separable: false,
            drawn: true,
            footprint: [Damper],
            check: no_check,
            definition: "the Bouc-Wen element and c0 act on an inner stroke y joined to the body by a dashpot c1(i) = c1a + c1b i: c1 y' = alpha z + c0 (x' - y'), F = c1 y' + k0 x + f0 (Spencer et al. 1997)",
            parameters {
                /// c1a [N s/m].
                damping_n_s_per_m: param("N s/m", "c1a: the inner dashpot at no current")
                    .valid(1.0, 1e9).fit_log(300.0, 3e6).bench_log(2e3, 2e4),
                /// c1b [N s/(m A)].
                damping_per_ampere_n_s_per_m_per_a: param("N s/(m A)", "c1b: its growth with current")
                    .valid(0.0, 1e9).fit_log(10.0, 1e5).bench_log(300.0, 5e3),
            }
        }
        /// `fluid_inertia` (bench library): the fluid and the rod move with the stroke and
        /// add m·ẍ to the force (what broadband strokes at 10-15 Hz show; the fluid's share
        /// is its mass times the square of the piston to orifice area ratio). Bench only for
        /// now: on a rig the stroke, and so ẍ, is prescribed, while in the car the force
        /// would feed back on the acceleration it depends on within the step, which the
        /// exchange (force of step k from the stroke of step k) can only take a step late;
        /// that lag is a numerical artefact, not the physics (docs/diagnosis.md).
        fluid_inertia => FluidInertia {
            block: Damper,
            dampers: ALL_DAMPERS,
            acts_on: "the damper's moving fluid and rod",
            library: Bench,
            separable: true,
            drawn: false,
            footprint: [Damper],
            check: no_check,
            definition: "the force gains m x'', x'' the stroke's acceleration (the fluid and rod that move with the stroke)",
            parameters {
                /// m [kg].
                mass_kg: param("kg", "the effective mass that moves with the stroke")
                    .valid(0.0, 1e3).fit_log(0.05, 200.0),
            }
        }
        /// `mount_compliance`: a rubber bush in series with the damper: the damper's own
        /// stroke is x − δ and the force through the mount is F = k_b·δ.
        mount_compliance => MountCompliance {
            block: Damper,
            dampers: ALL_DAMPERS,
            acts_on: "the damper's mounting",
            library: Both,
            separable: false,
            drawn: true,
            footprint: [Damper],
            check: no_check,
            definition: "a rubber bush in series: the damper's own stroke is x - delta, with F = k_b delta",
            parameters {
                /// k_b [N/m].
                stiffness_n_per_m: param("N/m", "k_b of a rubber bush in series with the damper")
                    .valid(1e2, 1e10).fit_log(1e4, 1e7).bench_log(5e4, 1e6),
            }
        }
        /// `seal_friction`: the force gains F_c·tanh(ẋ / 0.01 m/s), ẋ the damper's own
        /// stroke velocity.
        seal_friction => SealFriction {
            block: Damper,
            dampers: ALL_DAMPERS,
            acts_on: "the damper's force",
            library: Both,
            separable: true,
            drawn: true,
            footprint: [Damper],
            check: no_check,
            definition: "F gains F_c tanh(x' / 0.01 m/s)",
            parameters {
                /// F_c [N].
                force_n: param("N", "F_c: the force gains F_c tanh(v / 0.01 m/s)")
                    .valid(0.0, 1e5).fit_log(0.5, 2000.0).bench_log(15.0, 80.0),
            }
        }
        /// `asymmetric_damping`: the viscous part c0·ẋ is multiplied by the ratio when
        /// ẋ > 0 (extension, rebound).
        asymmetric_damping => AsymmetricDamping {
            block: Damper,
            dampers: VISCOUS,
            acts_on: "the damper's viscous part",
            library: Both,
            separable: true,
            drawn: true,
            footprint: [Damper],
            check: no_check,
            definition: "the viscous part c0 x' is multiplied by the ratio when x' > 0 (extension)",
            parameters {
                /// Rebound over compression damping [-].
                rebound_ratio: param("-", "the viscous part is multiplied by this in extension (x' > 0)")
                    .valid(1e-3, 1e3).fit_log(0.1, 10.0).bench(1.3, 2.5).reciprocal_with(0.4),
            }
        }
        /// `thermal_fade`: α and c0 are multiplied by exp(−E/E_f), E the energy the damper
        /// has dissipated since t = 0 (the work of its hysteretic, viscous and friction
        /// forces).
        thermal_fade => ThermalFade {
            block: Damper,
            dampers: ALL_DAMPERS,
            acts_on: "the damper's yield force and viscous damping",
            library: Both,
            separable: false,
            drawn: true,
            footprint: [Damper],
            check: no_check,
            definition: "alpha and c0 are multiplied by exp(-E/E_f), E the energy the damper has dissipated since t = 0",
            parameters {
                /// E_f [J].
                fade_energy_j: param("J", "E_f: alpha and c0 are multiplied by exp(-E/E_f)")
                    .valid(1e-3, 1e12).fit_log(20.0, 1e7).bench_log(2e3, 4e4),
            }
        }
        /// `yield_saturation` (bench library): the MRD's yield force alone saturates,
        /// α(i) = α0 + α1·i_s·tanh(i/i_s); c0(i) stays linear.
        yield_saturation => YieldSaturation {
            block: Damper,
            dampers: MRD,
            acts_on: "the MRD's yield force",
            library: Bench,
            separable: true,
            drawn: false,
            footprint: [Damper],
            check: no_check,
            definition: "alpha(i) = alpha0 + alpha1 i_s tanh(i/i_s); c0(i) stays linear",
            parameters {
                /// i_s [A].
                saturation_current_a: param("A", "i_s: alpha(i) = alpha0 + alpha1 i_s tanh(i/i_s)")
                    .valid(1e-3, 1e3).fit_log(0.05, 50.0),
            }
        }
        /// `bouc_wen_current` (bench library): the MRD's Bouc-Wen shape depends on the
        /// current, A(i) = A + a_per_m_per_a·i and n(i) = n + n_per_a·i, with β/A and γ/A
        /// kept (so |z| ≤ 1 still holds where A = β + γ).
        bouc_wen_current => BoucWenCurrent {
            block: Damper,
            dampers: MRD,
            acts_on: "the MRD's Bouc-Wen shape",
            library: Bench,
            separable: true,
            drawn: false,
            footprint: [Damper],
            check: no_check,
            definition: "A(i) = A + a_per_m_per_a i and n(i) = n + n_per_a i, beta/A and gamma/A kept",
            parameters {
                /// dA/di [1/(m A)].
                a_per_m_per_a: param("1/(m A)", "dA/di: A(i) = A + this i").fit(-2e4, 5e4),
                /// dn/di [1/A].
                n_per_a: param("1/A", "dn/di: n(i) = n + this i").fit(-2.0, 4.0),
            }
        }
        /// `stribeck` (bench library, FD): the sliding force rises towards rest,
        /// α_eff = α·(1 + (r − 1)·exp(−(ẋ/v_s)²)).
        stribeck => Stribeck {
            block: Damper,
            dampers: FD,
            acts_on: "the FD's sliding force",
            library: Bench,
            separable: true,
            drawn: false,
            footprint: [Damper],
            check: no_check,
            definition: "alpha_eff = alpha (1 + (r - 1) exp(-(x'/v_s)^2))",
            parameters {
                /// r: breakaway over sliding force [-].
                static_ratio: param("-", "r: breakaway over sliding force")
                    .valid(1.0, 100.0).fit(1.0, 4.0),
                /// v_s: the Stribeck velocity [m/s].
                velocity_m_s: param("m/s", "v_s: the Stribeck velocity")
                    .valid(1e-6, 10.0).fit_log(1e-4, 0.5),
            }
        }
        /// `backlash` (FD): the band's slack. After each reversal, once the brake has
        /// unloaded (its pre-sliding state z back at 0), the rod crosses a dead zone of total
        /// width `gap_m` with the brake at rest and no force through the band, then takes
        /// it up and drags the brake the other way.
        backlash => Backlash {
            block: Damper,
            dampers: FD,
            acts_on: "the FD's band",
            library: Both,
            separable: true,
            drawn: true,
            footprint: [Damper],
            check: no_check,
            definition: "after each reversal, once the brake has unloaded, the rod crosses a dead zone of total width gap with the brake at rest and no force, then drags it the other way",
            parameters {
                /// The slack's total width [m].
                gap_m: param("m", "the dead zone's total width")
                    .valid(0.0, 0.5).fit_log(1e-5, 0.05).bench_log(5e-4, 4e-3),
            }
        }
        /// `presliding_stiffness` (bench library, FD): the pre-sliding slope depends on the
        /// normal force, A(P) = A·(P/P_ref)^q with P_ref the nominal supply pressure (on a
        /// bench, the reference drive level), P taken at no less than 1 % of P_ref.
        presliding_stiffness => PreslidingStiffness {
            block: Damper,
            dampers: FD,
            acts_on: "the FD's pre-sliding slope",
            library: Bench,
            separable: true,
            drawn: false,
            footprint: [Damper],
            check: no_check,
            definition: "A(P) = A (P/P_ref)^q, P_ref the nominal supply pressure (a bench: the reference drive)",
            parameters {
                /// q [-] (a Hertzian contact has about −2/3 for A when α grows with the
                /// load).
                pressure_exponent: param("-", "q: A(P) = A (P/P_ref)^q")
                    .valid(-3.0, 3.0).fit(-2.0, 2.0),
            }
        }
    }

    /// The effects on the quarter-car node's blocks: the plant and its sensors.
    section PlantEffects for crate::params::node::PLANT {
        /// `payload`: the sprung mass is m1 + Δm; displacements are measured from the new
        /// static equilibrium.
        payload => Payload {
            block: Plant,
            dampers: ALL_DAMPERS,
            acts_on: "the sprung mass",
            library: Vehicle,
            separable: false,
            drawn: true,
            footprint: [Plant],
            check: leaves_a_sprung_mass,
            definition: "the sprung mass is m1 + delta m; displacements are measured from the new static equilibrium",
            parameters {
                /// Δm [kg].
                mass_kg: param("kg", "delta m: the sprung mass is m1 + delta m")
                    .valid(-1e5, 1e5).fit(-150.0, 1000.0).bench(20.0, 150.0)
                    .plausible(0.0, 1000.0, "a payload adds mass; a car lighter than its model says points at quarter_car.sprung_mass_kg or at an accelerometer's scale, not at a payload"),
            }
        }
        /// `bump_stop`: a force k_bs·(|x| − clearance)·sign(x) opposing the deflection
        /// beyond the clearance, acting in the plant (not part of the damper's measured
        /// force).
        bump_stop => BumpStop {
            block: Plant,
            dampers: ALL_DAMPERS,
            acts_on: "the suspension's travel",
            library: Vehicle,
            separable: false,
            drawn: true,
            footprint: [Plant],
            check: no_check,
            definition: "a force k_bs (|x| - clearance) sign(x) opposing the deflection beyond the clearance, acting in the plant (not part of the damper's measured force)",
            parameters {
                /// Free travel either side of static equilibrium [m].
                clearance_m: param("m", "free travel either side of static equilibrium")
                    .valid(0.0, 1.0).fit(0.0, 0.1).bench(0.008, 0.025),
                /// k_bs [N/m].
                stiffness_n_per_m: param("N/m", "k_bs beyond the clearance")
                    .valid(0.0, 1e9).fit_log(1e3, 1e7).bench_log(5e4, 5e5),
            }
        }
        /// `tyre_lift_off`: the tyre cannot pull: the tyre force is clipped at zero total
        /// contact force.
        tyre_lift_off => TyreLiftOff {
            block: Plant,
            dampers: ALL_DAMPERS,
            acts_on: "the tyre",
            library: Vehicle,
            separable: false,
            drawn: true,
            footprint: [Plant],
            check: no_check,
            definition: "the tyre cannot pull: the tyre force is clipped at zero total contact force",
            parameters {}
        }
        /// `tyre_damping`: c2 differs from the nominal value.
        tyre_damping => TyreDamping {
            block: Plant,
            dampers: ALL_DAMPERS,
            acts_on: "the tyre",
            library: Vehicle,
            separable: false,
            drawn: true,
            footprint: [Plant],
            check: no_check,
            definition: "c2 differs from the nominal value",
            parameters {
                /// The tyre's damping c2 [N s/m] (it replaces the nominal value).
                damping_n_s_per_m: param("N s/m", "c2, in place of the nominal value")
                    .valid(0.0, 1e6).fit(0.0, 5000.0).bench(600.0, 1500.0),
            }
        }
        /// `accel_lowpass`: the sensor's continuous sprung acceleration passes a
        /// first-order low-pass; `car_state` carries its mean over the step.
        accel_lowpass => AccelLowpass {
            block: Sensors,
            dampers: ALL_DAMPERS,
            acts_on: "the sprung accelerometer",
            library: Vehicle,
            separable: false,
            drawn: true,
            footprint: [Plant],
            check: no_check,
            definition: "the sensor's continuous sprung acceleration passes a first-order low-pass; car_state carries its mean over the step",
            parameters {
                /// The corner frequency [Hz].
                cutoff_hz: param("Hz", "corner frequency of a first-order low-pass")
                    .valid(1e-3, 1e6).fit_log(0.5, 1000.0).bench_log(3.0, 30.0),
            }
        }
        /// `accel_bias`: the sprung acceleration in `car_state` carries a constant offset.
        accel_bias => AccelBias {
            block: Sensors,
            dampers: ALL_DAMPERS,
            acts_on: "the sprung accelerometer",
            library: Vehicle,
            separable: false,
            drawn: true,
            footprint: [Plant],
            check: no_check,
            definition: "the sprung acceleration in car_state carries a constant offset",
            parameters {
                /// The offset [m/s²].
                bias_m_s2: param("m/s^2", "a constant offset of the sprung acceleration")
                    .valid(-100.0, 100.0).fit(-5.0, 5.0).bench(0.1, 0.5).negated_with(0.5),
            }
        }
        /// `state_delay`: `car_state` (every field) is the state of t − delay; the
        /// controller and the log see it late (the damper, mounted on the car, does not).
        state_delay => StateDelay {
            block: Sensors,
            dampers: ALL_DAMPERS,
            acts_on: "every car_state field",
            library: Vehicle,
            separable: false,
            drawn: true,
            footprint: [Damper, Plant],
            check: no_check,
            definition: "car_state (every field) is the state of t - delay: the controller and the log see it late",
            parameters {
                /// The delay [s].
                delay_s: param("s", "car_state is the state of t - delay")
                    .valid(0.0, 1.0).fit_log(1e-4, 0.2).bench_log(0.002, 0.02),
            }
        }
        /// `progressive_spring` (outside the diagnosis library): the main spring stiffens
        /// with travel, its force k_s·x + k3·x³.
        progressive_spring => ProgressiveSpring {
            block: Plant,
            dampers: ALL_DAMPERS,
            acts_on: "the main spring",
            library: OutsideLibrary,
            separable: false,
            drawn: false,
            footprint: [Plant],
            check: no_check,
            definition: "the main spring's force is k_s x + k3 x^3 (outside the diagnosis library)",
            parameters {
                /// k3 [N/m^3].
                cubic_n_per_m3: param("N/m^3", "k3: the spring's force is k_s x + k3 x^3")
                    .valid(0.0, 1e12).fit_log(1e5, 1e10).bench_log(1e7, 3e7),
            }
        }
        /// `accel_scale` (outside the diagnosis library): the sprung accelerometer's gain is
        /// off by a fraction, a calibration error. Its own identity against the velocity
        /// breaks (crate dbw-diagnose, `identity`), which no payload or spring does.
        accel_scale => AccelScale {
            block: Sensors,
            dampers: ALL_DAMPERS,
            acts_on: "the sprung accelerometer",
            library: OutsideLibrary,
            separable: false,
            drawn: false,
            footprint: [Plant],
            check: no_check,
            definition: "the sprung acceleration in car_state is (1 + e) times the true one (outside the diagnosis library)",
            parameters {
                /// e [-].
                scale_error: param("-", "e: the sprung accelerometer reports (1 + e) a")
                    .valid(-0.5, 0.5).fit(-0.2, 0.2).bench(0.05, 0.1),
            }
        }
        /// `tyre_stiffness` (outside the diagnosis library): k_t differs from the nominal
        /// value.
        tyre_stiffness => TyreStiffness {
            block: Plant,
            dampers: ALL_DAMPERS,
            acts_on: "the tyre",
            library: OutsideLibrary,
            separable: false,
            drawn: false,
            footprint: [Plant],
            check: no_check,
            definition: "k_t differs from the nominal value (outside the diagnosis library)",
            parameters {
                /// k_t, in place of the nominal value [N/m].
                stiffness_n_per_m: param("N/m", "k_t, in place of the nominal value")
                    .valid(1e3, 1e8).fit_log(5e4, 1e6).bench(150e3, 200e3),
            }
        }
    }
}
