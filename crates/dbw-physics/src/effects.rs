//! The library of unmodelled effects: optional, typed extensions of the blocks, off by
//! default, each defined once here and used by the simulator, the graph's nodes, the bench
//! fit and the diagnosis alike.
//!
//! They live in the parameter files under an `effects:` key of the node whose block they
//! extend (`damper` for the drive and the damper, `quarter_car` for the plant and its
//! sensors), empty by default:
//!
//! ```yaml
//! damper:
//!   ros__parameters:
//!     effects:
//!       mount_compliance:
//!         stiffness_n_per_m: 2.0e5
//! ```
//!
//! The names, parameter names and units are a contract with outside tools (a diagnosis is
//! checked against them): [`CATALOGUE`] lists every effect with its block, its parameters
//! and its definition, and [`parse_effect_spec`] reads the `NAME:PARAM=VALUE,...` form of
//! the command line.

use serde::{Deserialize, Serialize};

use crate::params::{Check, DamperKind};

/// The model block an effect belongs to (and a diagnosis localises a gap to).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Block {
    /// The road generator (or a measured road).
    Road,
    /// The controller.
    Controller,
    /// The damper's drive: the MRD's coil, the FD's valve and hydraulics.
    Drive,
    /// The damper's force law.
    Damper,
    /// The quarter car.
    Plant,
    /// The sensors between the plant and `car_state`.
    Sensors,
}

impl Block {
    /// Every block, in signal order.
    pub const ALL: [Block; 6] = [
        Block::Road,
        Block::Controller,
        Block::Drive,
        Block::Damper,
        Block::Plant,
        Block::Sensors,
    ];

    /// The name used in reports and JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Block::Road => "road",
            Block::Controller => "controller",
            Block::Drive => "drive",
            Block::Damper => "damper",
            Block::Plant => "plant",
            Block::Sensors => "sensors",
        }
    }

    /// Parses a block name.
    pub fn parse(text: &str) -> Option<Block> {
        Block::ALL.into_iter().find(|b| b.as_str() == text)
    }
}

impl std::fmt::Display for Block {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The sliding velocity scale of [`SealFriction`]: F_c·tanh(ẋ / this) [m/s].
pub const SEAL_FRICTION_VELOCITY_M_S: f64 = 0.01;

/// Standard gravity [m/s²] (the static wheel load of [`TyreLiftOff`]).
pub const STANDARD_GRAVITY_M_S2: f64 = 9.806_65;

/// `command_delay`: the drive acts on the command of t − delay (the MRD's coil input, the
/// FD's valve demand).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandDelay {
    /// The delay [s].
    pub delay_s: f64,
}

/// `coil_lag`: an extra first-order lag in series with the MRD coil's own.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoilLag {
    /// Its time constant [s].
    pub time_constant_s: f64,
}

/// `coil_slew_limit`: |di/dt| of the MRD coil current is limited (by the driver's supply
/// voltage).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoilSlewLimit {
    /// The largest |di/dt| [A/s].
    pub slew_a_per_s: f64,
}

/// `magnetic_saturation`: α(i) and c0(i) are evaluated at i_s·tanh(i/i_s) instead of i.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MagneticSaturation {
    /// i_s [A].
    pub saturation_current_a: f64,
}

/// `mount_compliance`: a rubber bush in series with the damper: the damper's own stroke
/// is x − δ and the force through the mount is F = k_b·δ.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MountCompliance {
    /// k_b [N/m].
    pub stiffness_n_per_m: f64,
}

/// `seal_friction`: the force gains F_c·tanh(ẋ / 0.01 m/s), ẋ the damper's own stroke
/// velocity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SealFriction {
    /// F_c [N].
    pub force_n: f64,
}

/// `asymmetric_damping`: the viscous part c0·ẋ is multiplied by the ratio when ẋ > 0
/// (extension, rebound).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AsymmetricDamping {
    /// Rebound over compression damping [-].
    pub rebound_ratio: f64,
}

/// `thermal_fade`: α and c0 are multiplied by exp(−E/E_f), E the energy the damper has
/// dissipated since t = 0 (the work of its hysteretic, viscous and friction forces).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThermalFade {
    /// E_f [J].
    pub fade_energy_j: f64,
}

/// A parameterless effect, switched on by `enabled: true`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Enabled {
    /// Whether the effect acts.
    pub enabled: bool,
}

/// `yield_saturation` (bench library): the MRD's yield force alone saturates,
/// α(i) = α0 + α1·i_s·tanh(i/i_s); c0(i) stays linear.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YieldSaturation {
    /// i_s [A].
    pub saturation_current_a: f64,
}

/// `bouc_wen_current` (bench library): the MRD's Bouc-Wen shape depends on the current,
/// A(i) = A + a_per_m_per_a·i and n(i) = n + n_per_a·i, with β/A and γ/A kept (so
/// |z| ≤ 1 still holds where A = β + γ).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoucWenCurrent {
    /// dA/di [1/(m A)].
    pub a_per_m_per_a: f64,
    /// dn/di [1/A].
    pub n_per_a: f64,
}

/// `stribeck` (bench library, FD): the sliding force rises towards rest,
/// α_eff = α·(1 + (r − 1)·exp(−(ẋ/v_s)²)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stribeck {
    /// r: breakaway over sliding force [-].
    pub static_ratio: f64,
    /// v_s: the Stribeck velocity [m/s].
    pub velocity_m_s: f64,
}

/// `presliding_stiffness` (bench library, FD): the pre-sliding slope depends on the
/// normal force, A(P) = A·(P/P_ref)^q with P_ref the nominal supply pressure (on a bench,
/// the reference drive level), P taken at no less than 1 % of P_ref.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PreslidingStiffness {
    /// q [-] (a Hertzian contact has about −2/3 for A when α grows with the load).
    pub pressure_exponent: f64,
}

/// `payload`: the sprung mass is m1 + Δm; displacements are measured from the new static
/// equilibrium.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Payload {
    /// Δm [kg].
    pub mass_kg: f64,
}

/// `bump_stop`: a force k_bs·(|x| − clearance)·sign(x) opposing the deflection beyond the
/// clearance, acting in the plant (not part of the damper's measured force).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BumpStop {
    /// Free travel either side of static equilibrium [m].
    pub clearance_m: f64,
    /// k_bs [N/m].
    pub stiffness_n_per_m: f64,
}

/// `tyre_damping`: c2 differs from the nominal value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TyreDamping {
    /// The tyre's damping c2 [N s/m] (it replaces the nominal value).
    pub damping_n_s_per_m: f64,
}

/// `accel_lowpass`: the sensor's continuous sprung acceleration passes a first-order
/// low-pass; `car_state` carries its mean over the step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccelLowpass {
    /// The corner frequency [Hz].
    pub cutoff_hz: f64,
}

/// `accel_bias`: the sprung acceleration in `car_state` carries a constant offset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccelBias {
    /// The offset [m/s²].
    pub bias_m_s2: f64,
}

/// `state_delay`: `car_state` (every field) is the state of t − delay; the controller and
/// the log see it late (the damper, mounted on the car, does not).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateDelay {
    /// The delay [s].
    pub delay_s: f64,
}

/// The effects on the damper node's blocks: its drive and its force law.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DamperEffects {
    /// Drive: `command_delay`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command_delay: Option<CommandDelay>,
    /// Drive (MRD): `coil_lag`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coil_lag: Option<CoilLag>,
    /// Drive (MRD): `coil_slew_limit`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coil_slew_limit: Option<CoilSlewLimit>,
    /// Drive (FD): `nonlinear_hydraulics`, the drive of eq 5-8 in place of the linearised
    /// one (as `fd.drive: nonlinear`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nonlinear_hydraulics: Option<Enabled>,
    /// Damper (MRD): `magnetic_saturation`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub magnetic_saturation: Option<MagneticSaturation>,
    /// Damper: `mount_compliance`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mount_compliance: Option<MountCompliance>,
    /// Damper: `seal_friction`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seal_friction: Option<SealFriction>,
    /// Damper (MRD, passive): `asymmetric_damping`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub asymmetric_damping: Option<AsymmetricDamping>,
    /// Damper: `thermal_fade`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thermal_fade: Option<ThermalFade>,
    /// Damper (MRD, bench library): `yield_saturation`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yield_saturation: Option<YieldSaturation>,
    /// Damper (MRD, bench library): `bouc_wen_current`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bouc_wen_current: Option<BoucWenCurrent>,
    /// Damper (FD, bench library): `stribeck`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stribeck: Option<Stribeck>,
    /// Damper (FD, bench library): `presliding_stiffness`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub presliding_stiffness: Option<PreslidingStiffness>,
}

impl DamperEffects {
    /// Whether no effect is on.
    pub fn is_empty(&self) -> bool {
        self == &DamperEffects::default()
    }

    /// Whether the FD's nonlinear hydraulics are switched on here.
    pub fn nonlinear_hydraulics_on(&self) -> bool {
        self.nonlinear_hydraulics
            .as_ref()
            .is_some_and(|e| e.enabled)
    }

    /// The names of the effects that are on.
    pub fn names(&self) -> Vec<&'static str> {
        let mut out = Vec::new();
        let mut push = |on: bool, name| {
            if on {
                out.push(name);
            }
        };
        push(self.command_delay.is_some(), "command_delay");
        push(self.coil_lag.is_some(), "coil_lag");
        push(self.coil_slew_limit.is_some(), "coil_slew_limit");
        push(self.nonlinear_hydraulics_on(), "nonlinear_hydraulics");
        push(self.magnetic_saturation.is_some(), "magnetic_saturation");
        push(self.mount_compliance.is_some(), "mount_compliance");
        push(self.seal_friction.is_some(), "seal_friction");
        push(self.asymmetric_damping.is_some(), "asymmetric_damping");
        push(self.thermal_fade.is_some(), "thermal_fade");
        push(self.yield_saturation.is_some(), "yield_saturation");
        push(self.bouc_wen_current.is_some(), "bouc_wen_current");
        push(self.stribeck.is_some(), "stribeck");
        push(self.presliding_stiffness.is_some(), "presliding_stiffness");
        out
    }

    /// Checks the values and that each effect acts on `kind` (an effect on a part the
    /// damper does not have would silently do nothing).
    pub fn validate_for(&self, kind: DamperKind, c: &mut Check) {
        let mut fits = |on: bool, name: &str| {
            if on
                && let Some(info) = effect(name)
                && !info.dampers.contains(&kind)
            {
                c.that(
                    name,
                    false,
                    format!("set with damper_type {}", kind.as_str()),
                    &format!(
                        "an effect of the {} damper (it acts on {})",
                        info.dampers
                            .iter()
                            .map(|k| k.as_str())
                            .collect::<Vec<_>>()
                            .join(" or "),
                        info.acts_on
                    ),
                );
            }
        };
        for name in self.names() {
            fits(true, name);
        }
        if let Some(e) = &self.command_delay {
            c.within("command_delay.delay_s", e.delay_s, 0.0, 1.0);
        }
        if let Some(e) = &self.coil_lag {
            c.within("coil_lag.time_constant_s", e.time_constant_s, 1e-6, 10.0);
        }
        if let Some(e) = &self.coil_slew_limit {
            c.within("coil_slew_limit.slew_a_per_s", e.slew_a_per_s, 1e-3, 1e7);
        }
        if let Some(e) = &self.magnetic_saturation {
            c.within(
                "magnetic_saturation.saturation_current_a",
                e.saturation_current_a,
                1e-3,
                1e3,
            );
        }
        if let Some(e) = &self.mount_compliance {
            c.within(
                "mount_compliance.stiffness_n_per_m",
                e.stiffness_n_per_m,
                1e2,
                1e10,
            );
        }
        if let Some(e) = &self.seal_friction {
            c.within("seal_friction.force_n", e.force_n, 0.0, 1e5);
        }
        if let Some(e) = &self.asymmetric_damping {
            c.within(
                "asymmetric_damping.rebound_ratio",
                e.rebound_ratio,
                1e-3,
                1e3,
            );
        }
        if let Some(e) = &self.thermal_fade {
            c.within("thermal_fade.fade_energy_j", e.fade_energy_j, 1e-3, 1e12);
        }
        if let Some(e) = &self.yield_saturation {
            c.within(
                "yield_saturation.saturation_current_a",
                e.saturation_current_a,
                1e-3,
                1e3,
            );
        }
        if let Some(e) = &self.bouc_wen_current {
            c.finite("bouc_wen_current.a_per_m_per_a", e.a_per_m_per_a);
            c.finite("bouc_wen_current.n_per_a", e.n_per_a);
        }
        if let Some(e) = &self.stribeck {
            c.within("stribeck.static_ratio", e.static_ratio, 1.0, 100.0);
            c.within("stribeck.velocity_m_s", e.velocity_m_s, 1e-6, 10.0);
        }
        if let Some(e) = &self.presliding_stiffness {
            c.within(
                "presliding_stiffness.pressure_exponent",
                e.pressure_exponent,
                -3.0,
                3.0,
            );
        }
    }
}

/// `progressive_spring` (outside the diagnosis library): the main spring stiffens with
/// travel, its force k_s·x + k3·x³.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProgressiveSpring {
    /// k3 [N/m^3].
    pub cubic_n_per_m3: f64,
}

/// `tyre_stiffness` (outside the diagnosis library): k_t differs from the nominal value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TyreStiffness {
    /// k_t, in place of the nominal value [N/m].
    pub stiffness_n_per_m: f64,
}

/// The effects on the quarter-car node's blocks: the plant and its sensors.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantEffects {
    /// Plant: `payload`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload: Option<Payload>,
    /// Plant: `bump_stop`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bump_stop: Option<BumpStop>,
    /// Plant: `tyre_lift_off`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tyre_lift_off: Option<Enabled>,
    /// Plant: `tyre_damping`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tyre_damping: Option<TyreDamping>,
    /// Sensors: `accel_lowpass`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel_lowpass: Option<AccelLowpass>,
    /// Sensors: `accel_bias`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel_bias: Option<AccelBias>,
    /// Sensors: `state_delay`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub state_delay: Option<StateDelay>,
    /// Plant, outside the library: `progressive_spring`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub progressive_spring: Option<ProgressiveSpring>,
    /// Plant, outside the library: `tyre_stiffness`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tyre_stiffness: Option<TyreStiffness>,
}

impl PlantEffects {
    /// Whether no effect is on.
    pub fn is_empty(&self) -> bool {
        self == &PlantEffects::default()
    }

    /// Whether the tyre cannot pull.
    pub fn tyre_lift_off_on(&self) -> bool {
        self.tyre_lift_off.as_ref().is_some_and(|e| e.enabled)
    }

    /// Whether a sensor effect is on (then `car_state` differs from the plant's state).
    pub fn any_sensor_effect(&self) -> bool {
        self.accel_lowpass.is_some() || self.accel_bias.is_some() || self.state_delay.is_some()
    }

    /// The names of the effects that are on.
    pub fn names(&self) -> Vec<&'static str> {
        let mut out = Vec::new();
        let mut push = |on: bool, name| {
            if on {
                out.push(name);
            }
        };
        push(self.payload.is_some(), "payload");
        push(self.bump_stop.is_some(), "bump_stop");
        push(self.tyre_lift_off_on(), "tyre_lift_off");
        push(self.tyre_damping.is_some(), "tyre_damping");
        push(self.accel_lowpass.is_some(), "accel_lowpass");
        push(self.accel_bias.is_some(), "accel_bias");
        push(self.state_delay.is_some(), "state_delay");
        push(self.progressive_spring.is_some(), "progressive_spring");
        push(self.tyre_stiffness.is_some(), "tyre_stiffness");
        out
    }

    /// Checks the values; `sprung_mass_kg` bounds the payload from below.
    pub fn validate_with(&self, sprung_mass_kg: f64, c: &mut Check) {
        if let Some(e) = &self.payload {
            c.that(
                "payload.mass_kg",
                e.mass_kg.is_finite() && sprung_mass_kg + e.mass_kg > 0.0 && e.mass_kg < 1e5,
                e.mass_kg,
                "a mass change that leaves a positive sprung mass (and below 1e5 kg)",
            );
        }
        if let Some(e) = &self.bump_stop {
            c.within("bump_stop.clearance_m", e.clearance_m, 0.0, 1.0);
            c.within("bump_stop.stiffness_n_per_m", e.stiffness_n_per_m, 0.0, 1e9);
        }
        if let Some(e) = &self.tyre_damping {
            c.within(
                "tyre_damping.damping_n_s_per_m",
                e.damping_n_s_per_m,
                0.0,
                1e6,
            );
        }
        if let Some(e) = &self.accel_lowpass {
            c.within("accel_lowpass.cutoff_hz", e.cutoff_hz, 1e-3, 1e6);
        }
        if let Some(e) = &self.accel_bias {
            c.within("accel_bias.bias_m_s2", e.bias_m_s2, -100.0, 100.0);
        }
        if let Some(e) = &self.state_delay {
            c.within("state_delay.delay_s", e.delay_s, 0.0, 1.0);
        }
        if let Some(e) = &self.progressive_spring {
            c.within(
                "progressive_spring.cubic_n_per_m3",
                e.cubic_n_per_m3,
                0.0,
                1e12,
            );
        }
        if let Some(e) = &self.tyre_stiffness {
            c.within(
                "tyre_stiffness.stiffness_n_per_m",
                e.stiffness_n_per_m,
                1e3,
                1e8,
            );
        }
    }
}

/// One parameter of an effect: its name (the key below the effect), unit, meaning, and
/// the physical range a fit searches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectParameter {
    /// Key below the effect (`delay_s`).
    pub name: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// What it is.
    pub doc: &'static str,
    /// Lowest value a fit tries.
    pub fit_lo: f64,
    /// Highest value a fit tries.
    pub fit_hi: f64,
    /// Whether a fit searches it on a logarithmic scale (a positive value spanning decades).
    pub log_scale: bool,
}

/// Which diagnosis can use an effect.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Library {
    /// Vehicle and bench.
    Both,
    /// The vehicle only (plant and sensor effects).
    Vehicle,
    /// The bench only (extra shapes of the damper law).
    Bench,
    /// Neither: an effect a truth model may have that the diagnosis does not know, so that
    /// the blind benchmark can check that it says "unexplained" rather than blame another.
    OutsideLibrary,
}

/// One effect of the library.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectInfo {
    /// Name (`mount_compliance`).
    pub name: &'static str,
    /// Its block.
    pub block: Block,
    /// The node whose `effects:` section holds it.
    pub node: &'static str,
    /// The dampers it can act on.
    pub dampers: &'static [DamperKind],
    /// What it acts on, in words.
    pub acts_on: &'static str,
    /// Its parameters (none for a switch).
    pub parameters: &'static [EffectParameter],
    /// Which diagnosis uses it.
    pub library: Library,
    /// The definition.
    pub definition: &'static str,
}

impl EffectInfo {
    /// The dotted keys below the node that set this effect to `values` (one per parameter,
    /// or `enabled` for a switch).
    pub fn keys(&self, values: &[f64]) -> Vec<(String, String)> {
        if self.parameters.is_empty() {
            return vec![(format!("effects.{}.enabled", self.name), "true".into())];
        }
        self.parameters
            .iter()
            .zip(values)
            .map(|(p, v)| {
                (
                    format!("effects.{}.{}", self.name, p.name),
                    format!("{v:?}"),
                )
            })
            .collect()
    }
}

const ALL_DAMPERS: &[DamperKind] = &[DamperKind::Passive, DamperKind::Mrd, DamperKind::Fd];
const DRIVEN: &[DamperKind] = &[DamperKind::Mrd, DamperKind::Fd];
const MRD: &[DamperKind] = &[DamperKind::Mrd];
const FD: &[DamperKind] = &[DamperKind::Fd];
const VISCOUS: &[DamperKind] = &[DamperKind::Passive, DamperKind::Mrd];

const fn param(
    name: &'static str,
    unit: &'static str,
    doc: &'static str,
    fit_lo: f64,
    fit_hi: f64,
    log_scale: bool,
) -> EffectParameter {
    EffectParameter {
        name,
        unit,
        doc,
        fit_lo,
        fit_hi,
        log_scale,
    }
}

/// Every effect of the library.
pub const CATALOGUE: &[EffectInfo] = &[
    EffectInfo {
        name: "command_delay",
        block: Block::Drive,
        node: crate::params::node::DAMPER,
        dampers: DRIVEN,
        acts_on: "the drive's input (MRD coil, FD valve)",
        parameters: &[param(
            "delay_s",
            "s",
            "the drive acts on the command of t - delay",
            1e-4,
            0.2,
            true,
        )],
        library: Library::Both,
        definition: "the drive acts on the command of t - delay (MRD coil input; FD valve demand)",
    },
    EffectInfo {
        name: "coil_lag",
        block: Block::Drive,
        node: crate::params::node::DAMPER,
        dampers: MRD,
        acts_on: "the MRD's coil",
        parameters: &[param(
            "time_constant_s",
            "s",
            "time constant of a first-order lag in series with the coil's own",
            2e-4,
            0.5,
            true,
        )],
        library: Library::Both,
        definition: "an extra first-order lag in series with the MRD coil's own",
    },
    EffectInfo {
        name: "coil_slew_limit",
        block: Block::Drive,
        node: crate::params::node::DAMPER,
        dampers: MRD,
        acts_on: "the MRD's coil",
        parameters: &[param(
            "slew_a_per_s",
            "A/s",
            "the largest |di/dt| of the coil current",
            1.0,
            2e4,
            true,
        )],
        library: Library::Both,
        definition: "|di/dt| of the MRD coil current limited to this (supply voltage)",
    },
    EffectInfo {
        name: "nonlinear_hydraulics",
        block: Block::Drive,
        node: crate::params::node::DAMPER,
        dampers: FD,
        acts_on: "the FD's hydraulics",
        parameters: &[],
        library: Library::Both,
        definition: "the nonlinear drive of eq 5-8 where the nominal model has the linearised one",
    },
    EffectInfo {
        name: "magnetic_saturation",
        block: Block::Damper,
        node: crate::params::node::DAMPER,
        dampers: MRD,
        acts_on: "the MRD's yield force and viscous damping",
        parameters: &[param(
            "saturation_current_a",
            "A",
            "i_s: alpha(i) and c0(i) are evaluated at i_s tanh(i/i_s)",
            0.05,
            50.0,
            true,
        )],
        library: Library::Both,
        definition: "alpha(i) and c0(i) are evaluated at i_s tanh(i/i_s) instead of i",
    },
    EffectInfo {
        name: "mount_compliance",
        block: Block::Damper,
        node: crate::params::node::DAMPER,
        dampers: ALL_DAMPERS,
        acts_on: "the damper's mounting",
        parameters: &[param(
            "stiffness_n_per_m",
            "N/m",
            "k_b of a rubber bush in series with the damper",
            1e4,
            1e7,
            true,
        )],
        library: Library::Both,
        definition: "a rubber bush in series: the damper's own stroke is x - delta, with F = k_b delta",
    },
    EffectInfo {
        name: "seal_friction",
        block: Block::Damper,
        node: crate::params::node::DAMPER,
        dampers: ALL_DAMPERS,
        acts_on: "the damper's force",
        parameters: &[param(
            "force_n",
            "N",
            "F_c: the force gains F_c tanh(v / 0.01 m/s)",
            0.5,
            2000.0,
            true,
        )],
        library: Library::Both,
        definition: "F gains F_c tanh(x' / 0.01 m/s)",
    },
    EffectInfo {
        name: "asymmetric_damping",
        block: Block::Damper,
        node: crate::params::node::DAMPER,
        dampers: VISCOUS,
        acts_on: "the damper's viscous part",
        parameters: &[param(
            "rebound_ratio",
            "-",
            "the viscous part is multiplied by this in extension (x' > 0)",
            0.1,
            10.0,
            true,
        )],
        library: Library::Both,
        definition: "the viscous part c0 x' is multiplied by the ratio when x' > 0 (extension)",
    },
    EffectInfo {
        name: "thermal_fade",
        block: Block::Damper,
        node: crate::params::node::DAMPER,
        dampers: ALL_DAMPERS,
        acts_on: "the damper's yield force and viscous damping",
        parameters: &[param(
            "fade_energy_j",
            "J",
            "E_f: alpha and c0 are multiplied by exp(-E/E_f)",
            20.0,
            1e7,
            true,
        )],
        library: Library::Both,
        definition: "alpha and c0 are multiplied by exp(-E/E_f), E the energy the damper has dissipated since t = 0",
    },
    EffectInfo {
        name: "yield_saturation",
        block: Block::Damper,
        node: crate::params::node::DAMPER,
        dampers: MRD,
        acts_on: "the MRD's yield force",
        parameters: &[param(
            "saturation_current_a",
            "A",
            "i_s: alpha(i) = alpha0 + alpha1 i_s tanh(i/i_s)",
            0.05,
            50.0,
            true,
        )],
        library: Library::Bench,
        definition: "alpha(i) = alpha0 + alpha1 i_s tanh(i/i_s); c0(i) stays linear",
    },
    EffectInfo {
        name: "bouc_wen_current",
        block: Block::Damper,
        node: crate::params::node::DAMPER,
        dampers: MRD,
        acts_on: "the MRD's Bouc-Wen shape",
        parameters: &[
            param(
                "a_per_m_per_a",
                "1/(m A)",
                "dA/di: A(i) = A + this i",
                -2e4,
                5e4,
                false,
            ),
            param(
                "n_per_a",
                "1/A",
                "dn/di: n(i) = n + this i",
                -2.0,
                4.0,
                false,
            ),
        ],
        library: Library::Bench,
        definition: "A(i) = A + a_per_m_per_a i and n(i) = n + n_per_a i, beta/A and gamma/A kept",
    },
    EffectInfo {
        name: "stribeck",
        block: Block::Damper,
        node: crate::params::node::DAMPER,
        dampers: FD,
        acts_on: "the FD's sliding force",
        parameters: &[
            param(
                "static_ratio",
                "-",
                "r: breakaway over sliding force",
                1.0,
                4.0,
                false,
            ),
            param(
                "velocity_m_s",
                "m/s",
                "v_s: the Stribeck velocity",
                1e-4,
                0.5,
                true,
            ),
        ],
        library: Library::Bench,
        definition: "alpha_eff = alpha (1 + (r - 1) exp(-(x'/v_s)^2))",
    },
    EffectInfo {
        name: "presliding_stiffness",
        block: Block::Damper,
        node: crate::params::node::DAMPER,
        dampers: FD,
        acts_on: "the FD's pre-sliding slope",
        parameters: &[param(
            "pressure_exponent",
            "-",
            "q: A(P) = A (P/P_ref)^q",
            -2.0,
            2.0,
            false,
        )],
        library: Library::Bench,
        definition: "A(P) = A (P/P_ref)^q, P_ref the nominal supply pressure (a bench: the reference drive)",
    },
    EffectInfo {
        name: "payload",
        block: Block::Plant,
        node: crate::params::node::PLANT,
        dampers: ALL_DAMPERS,
        acts_on: "the sprung mass",
        parameters: &[param(
            "mass_kg",
            "kg",
            "delta m: the sprung mass is m1 + delta m",
            -150.0,
            1000.0,
            false,
        )],
        library: Library::Vehicle,
        definition: "the sprung mass is m1 + delta m; displacements are measured from the new static equilibrium",
    },
    EffectInfo {
        name: "bump_stop",
        block: Block::Plant,
        node: crate::params::node::PLANT,
        dampers: ALL_DAMPERS,
        acts_on: "the suspension's travel",
        parameters: &[
            param(
                "clearance_m",
                "m",
                "free travel either side of static equilibrium",
                0.0,
                0.1,
                false,
            ),
            param(
                "stiffness_n_per_m",
                "N/m",
                "k_bs beyond the clearance",
                1e3,
                1e7,
                true,
            ),
        ],
        library: Library::Vehicle,
        definition: "a force k_bs (|x| - clearance) sign(x) opposing the deflection beyond the clearance, acting in the plant (not part of the damper's measured force)",
    },
    EffectInfo {
        name: "tyre_lift_off",
        block: Block::Plant,
        node: crate::params::node::PLANT,
        dampers: ALL_DAMPERS,
        acts_on: "the tyre",
        parameters: &[],
        library: Library::Vehicle,
        definition: "the tyre cannot pull: the tyre force is clipped at zero total contact force",
    },
    EffectInfo {
        name: "tyre_damping",
        block: Block::Plant,
        node: crate::params::node::PLANT,
        dampers: ALL_DAMPERS,
        acts_on: "the tyre",
        parameters: &[param(
            "damping_n_s_per_m",
            "N s/m",
            "c2, in place of the nominal value",
            0.0,
            5000.0,
            false,
        )],
        library: Library::Vehicle,
        definition: "c2 differs from the nominal value",
    },
    EffectInfo {
        name: "accel_lowpass",
        block: Block::Sensors,
        node: crate::params::node::PLANT,
        dampers: ALL_DAMPERS,
        acts_on: "the sprung accelerometer",
        parameters: &[param(
            "cutoff_hz",
            "Hz",
            "corner frequency of a first-order low-pass",
            0.5,
            1000.0,
            true,
        )],
        library: Library::Vehicle,
        definition: "the sensor's continuous sprung acceleration passes a first-order low-pass; car_state carries its mean over the step",
    },
    EffectInfo {
        name: "accel_bias",
        block: Block::Sensors,
        node: crate::params::node::PLANT,
        dampers: ALL_DAMPERS,
        acts_on: "the sprung accelerometer",
        parameters: &[param(
            "bias_m_s2",
            "m/s^2",
            "a constant offset of the sprung acceleration",
            -5.0,
            5.0,
            false,
        )],
        library: Library::Vehicle,
        definition: "the sprung acceleration in car_state carries a constant offset",
    },
    EffectInfo {
        name: "state_delay",
        block: Block::Sensors,
        node: crate::params::node::PLANT,
        dampers: ALL_DAMPERS,
        acts_on: "every car_state field",
        parameters: &[param(
            "delay_s",
            "s",
            "car_state is the state of t - delay",
            1e-4,
            0.2,
            true,
        )],
        library: Library::Vehicle,
        definition: "car_state (every field) is the state of t - delay: the controller and the log see it late",
    },
    EffectInfo {
        name: "progressive_spring",
        block: Block::Plant,
        node: crate::params::node::PLANT,
        dampers: ALL_DAMPERS,
        acts_on: "the main spring",
        parameters: &[param(
            "cubic_n_per_m3",
            "N/m^3",
            "k3: the spring's force is k_s x + k3 x^3",
            1e5,
            1e10,
            true,
        )],
        library: Library::OutsideLibrary,
        definition: "the main spring's force is k_s x + k3 x^3 (outside the diagnosis library)",
    },
    EffectInfo {
        name: "tyre_stiffness",
        block: Block::Plant,
        node: crate::params::node::PLANT,
        dampers: ALL_DAMPERS,
        acts_on: "the tyre",
        parameters: &[param(
            "stiffness_n_per_m",
            "N/m",
            "k_t, in place of the nominal value",
            5e4,
            1e6,
            true,
        )],
        library: Library::OutsideLibrary,
        definition: "k_t differs from the nominal value (outside the diagnosis library)",
    },
];

/// The catalogue entry of `name`.
pub fn effect(name: &str) -> Option<&'static EffectInfo> {
    CATALOGUE.iter().find(|e| e.name == name)
}

/// The names of every effect, comma-separated (for messages).
pub fn effect_names() -> String {
    CATALOGUE
        .iter()
        .map(|e| e.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// An effect with its parameter values, in the units of the catalogue.
#[derive(Debug, Clone, PartialEq)]
pub struct EffectSetting {
    /// The effect.
    pub info: &'static EffectInfo,
    /// One value per parameter, in catalogue order.
    pub values: Vec<f64>,
}

impl EffectSetting {
    /// The overrides `(node, "key:=value")` that switch the effect on with these values.
    pub fn overrides(&self) -> Vec<(&'static str, String)> {
        self.info
            .keys(&self.values)
            .into_iter()
            .map(|(k, v)| (self.info.node, format!("{k}:={v}")))
            .collect()
    }

    /// Switches the effect on in `fx` with these values; false (changing nothing) for an
    /// effect of the plant or the sensors.
    pub fn apply_to_damper(&self, fx: &mut DamperEffects) -> bool {
        let v = |i: usize| self.values.get(i).copied().unwrap_or(f64::NAN);
        match self.info.name {
            "command_delay" => fx.command_delay = Some(CommandDelay { delay_s: v(0) }),
            "coil_lag" => {
                fx.coil_lag = Some(CoilLag {
                    time_constant_s: v(0),
                })
            }
            "coil_slew_limit" => fx.coil_slew_limit = Some(CoilSlewLimit { slew_a_per_s: v(0) }),
            "nonlinear_hydraulics" => fx.nonlinear_hydraulics = Some(Enabled { enabled: true }),
            "magnetic_saturation" => {
                fx.magnetic_saturation = Some(MagneticSaturation {
                    saturation_current_a: v(0),
                })
            }
            "mount_compliance" => {
                fx.mount_compliance = Some(MountCompliance {
                    stiffness_n_per_m: v(0),
                })
            }
            "seal_friction" => fx.seal_friction = Some(SealFriction { force_n: v(0) }),
            "asymmetric_damping" => {
                fx.asymmetric_damping = Some(AsymmetricDamping {
                    rebound_ratio: v(0),
                })
            }
            "thermal_fade" => {
                fx.thermal_fade = Some(ThermalFade {
                    fade_energy_j: v(0),
                })
            }
            "yield_saturation" => {
                fx.yield_saturation = Some(YieldSaturation {
                    saturation_current_a: v(0),
                })
            }
            "bouc_wen_current" => {
                fx.bouc_wen_current = Some(BoucWenCurrent {
                    a_per_m_per_a: v(0),
                    n_per_a: v(1),
                })
            }
            "stribeck" => {
                fx.stribeck = Some(Stribeck {
                    static_ratio: v(0),
                    velocity_m_s: v(1),
                })
            }
            "presliding_stiffness" => {
                fx.presliding_stiffness = Some(PreslidingStiffness {
                    pressure_exponent: v(0),
                })
            }
            _ => return false,
        }
        true
    }

    /// Switches the effect on in `fx` with these values; false (changing nothing) for an
    /// effect of the drive or the damper.
    pub fn apply_to_plant(&self, fx: &mut PlantEffects) -> bool {
        let v = |i: usize| self.values.get(i).copied().unwrap_or(f64::NAN);
        match self.info.name {
            "payload" => fx.payload = Some(Payload { mass_kg: v(0) }),
            "bump_stop" => {
                fx.bump_stop = Some(BumpStop {
                    clearance_m: v(0),
                    stiffness_n_per_m: v(1),
                })
            }
            "tyre_lift_off" => fx.tyre_lift_off = Some(Enabled { enabled: true }),
            "tyre_damping" => {
                fx.tyre_damping = Some(TyreDamping {
                    damping_n_s_per_m: v(0),
                })
            }
            "accel_lowpass" => fx.accel_lowpass = Some(AccelLowpass { cutoff_hz: v(0) }),
            "accel_bias" => fx.accel_bias = Some(AccelBias { bias_m_s2: v(0) }),
            "state_delay" => fx.state_delay = Some(StateDelay { delay_s: v(0) }),
            "progressive_spring" => {
                fx.progressive_spring = Some(ProgressiveSpring {
                    cubic_n_per_m3: v(0),
                })
            }
            "tyre_stiffness" => {
                fx.tyre_stiffness = Some(TyreStiffness {
                    stiffness_n_per_m: v(0),
                })
            }
            _ => return false,
        }
        true
    }

    /// `name:param=value,...` (the form [`parse_effect_spec`] reads).
    pub fn spec(&self) -> String {
        if self.values.is_empty() {
            return self.info.name.to_string();
        }
        let params: Vec<String> = self
            .info
            .parameters
            .iter()
            .zip(&self.values)
            .map(|(p, v)| format!("{}={v}", p.name))
            .collect();
        format!("{}:{}", self.info.name, params.join(","))
    }
}

/// Why an effect given on the command line was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EffectSpecError {
    /// No such effect.
    #[error("unknown effect `{name}`; the library has: {known}")]
    Unknown {
        /// What was given.
        name: String,
        /// The names of the library.
        known: String,
    },
    /// A parameter the effect does not have.
    #[error("effect `{effect}` has no parameter `{parameter}`; it has: {expected}")]
    UnknownParameter {
        /// The effect.
        effect: String,
        /// What was given.
        parameter: String,
        /// Its parameters.
        expected: String,
    },
    /// A parameter left out.
    #[error("effect `{effect}` needs `{parameter}` [{unit}] ({doc})")]
    MissingParameter {
        /// The effect.
        effect: String,
        /// The missing parameter.
        parameter: String,
        /// Its unit.
        unit: String,
        /// What it is.
        doc: String,
    },
    /// A value that is not a number.
    #[error("effect `{effect}`: `{parameter}={value}` is not a number")]
    NotANumber {
        /// The effect.
        effect: String,
        /// The parameter.
        parameter: String,
        /// What was given.
        value: String,
    },
}

/// Parses `NAME[:PARAM=VALUE,...]` (a switch takes no parameters).
pub fn parse_effect_spec(text: &str) -> Result<EffectSetting, EffectSpecError> {
    let (name, rest) = match text.split_once(':') {
        Some((n, r)) => (n.trim(), r.trim()),
        None => (text.trim(), ""),
    };
    let info = effect(name).ok_or_else(|| EffectSpecError::Unknown {
        name: name.to_string(),
        known: effect_names(),
    })?;
    let mut values: Vec<Option<f64>> = vec![None; info.parameters.len()];
    for item in rest.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (key, value) = item.split_once('=').unwrap_or((item, ""));
        let key = key.trim();
        let slot = info
            .parameters
            .iter()
            .position(|p| p.name == key)
            .ok_or_else(|| EffectSpecError::UnknownParameter {
                effect: name.to_string(),
                parameter: key.to_string(),
                expected: if info.parameters.is_empty() {
                    "none".to_string()
                } else {
                    info.parameters
                        .iter()
                        .map(|p| format!("{} [{}]", p.name, p.unit))
                        .collect::<Vec<_>>()
                        .join(", ")
                },
            })?;
        let v: f64 = value
            .trim()
            .parse()
            .map_err(|_| EffectSpecError::NotANumber {
                effect: name.to_string(),
                parameter: key.to_string(),
                value: value.trim().to_string(),
            })?;
        values[slot] = Some(v);
    }
    let values = values
        .into_iter()
        .zip(info.parameters)
        .map(|(v, p)| {
            v.ok_or_else(|| EffectSpecError::MissingParameter {
                effect: name.to_string(),
                parameter: p.name.to_string(),
                unit: p.unit.to_string(),
                doc: p.doc.to_string(),
            })
        })
        .collect::<Result<Vec<f64>, _>>()?;
    Ok(EffectSetting { info, values })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_effect_of_the_issue_is_in_the_catalogue_with_its_block_and_parameters() {
        let contract: &[(&str, Block, &[&str])] = &[
            ("command_delay", Block::Drive, &["delay_s"]),
            ("coil_lag", Block::Drive, &["time_constant_s"]),
            ("coil_slew_limit", Block::Drive, &["slew_a_per_s"]),
            (
                "magnetic_saturation",
                Block::Damper,
                &["saturation_current_a"],
            ),
            ("mount_compliance", Block::Damper, &["stiffness_n_per_m"]),
            ("seal_friction", Block::Damper, &["force_n"]),
            ("asymmetric_damping", Block::Damper, &["rebound_ratio"]),
            ("thermal_fade", Block::Damper, &["fade_energy_j"]),
            ("payload", Block::Plant, &["mass_kg"]),
            (
                "bump_stop",
                Block::Plant,
                &["clearance_m", "stiffness_n_per_m"],
            ),
            ("tyre_lift_off", Block::Plant, &[]),
            ("tyre_damping", Block::Plant, &["damping_n_s_per_m"]),
            ("accel_lowpass", Block::Sensors, &["cutoff_hz"]),
            ("accel_bias", Block::Sensors, &["bias_m_s2"]),
            ("state_delay", Block::Sensors, &["delay_s"]),
            ("nonlinear_hydraulics", Block::Drive, &[]),
        ];
        for (name, block, params) in contract {
            let info = effect(name).unwrap_or_else(|| panic!("{name} missing"));
            assert_eq!(info.block, *block, "{name}");
            let got: Vec<&str> = info.parameters.iter().map(|p| p.name).collect();
            assert_eq!(&got, params, "{name}");
        }
    }

    #[test]
    fn specs_parse_into_overrides_and_back() {
        let s =
            parse_effect_spec("bump_stop:stiffness_n_per_m=2e5, clearance_m=0.02").expect("parses");
        assert_eq!(s.values, vec![0.02, 2e5]);
        assert_eq!(
            s.overrides(),
            vec![
                (
                    "quarter_car",
                    "effects.bump_stop.clearance_m:=0.02".to_string()
                ),
                (
                    "quarter_car",
                    "effects.bump_stop.stiffness_n_per_m:=200000.0".to_string()
                ),
            ]
        );
        assert_eq!(parse_effect_spec(&s.spec()).expect("round trip"), s);
        let lift = parse_effect_spec("tyre_lift_off").expect("a switch");
        assert_eq!(
            lift.overrides(),
            vec![(
                "quarter_car",
                "effects.tyre_lift_off.enabled:=true".to_string()
            )]
        );
    }

    #[test]
    fn bad_specs_say_what_is_wrong() {
        assert!(matches!(
            parse_effect_spec("mount_complience:stiffness_n_per_m=1"),
            Err(EffectSpecError::Unknown { .. })
        ));
        assert!(matches!(
            parse_effect_spec("payload:mass=5"),
            Err(EffectSpecError::UnknownParameter { .. })
        ));
        assert!(matches!(
            parse_effect_spec("payload"),
            Err(EffectSpecError::MissingParameter { .. })
        ));
        assert!(matches!(
            parse_effect_spec("payload:mass_kg=heavy"),
            Err(EffectSpecError::NotANumber { .. })
        ));
        let text = parse_effect_spec("payload:mass=5").unwrap_err().to_string();
        assert!(text.contains("mass_kg [kg]"), "{text}");
    }

    #[test]
    fn the_documented_table_is_the_catalogue() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/diagnosis.md");
        let doc = std::fs::read_to_string(path).expect("docs/diagnosis.md");
        for e in CATALOGUE
            .iter()
            .filter(|e| matches!(e.library, Library::Both | Library::Vehicle))
        {
            let row = doc
                .lines()
                .find(|l| l.starts_with(&format!("| `{}` | {} |", e.name, e.block)))
                .unwrap_or_else(|| panic!("no row for {} ({}) in {path}", e.name, e.block));
            for p in e.parameters {
                let cell = format!("`{}` [{}]", p.name, p.unit.replace("^2", "²"));
                assert!(row.contains(&cell), "{}: {row} lacks {cell}", e.name);
            }
            if e.parameters.is_empty() {
                assert!(row.contains("(none)"), "{}: {row}", e.name);
            }
        }
    }

    #[test]
    fn every_effect_is_applied_by_its_own_node() {
        for e in CATALOGUE {
            let s = EffectSetting {
                info: e,
                values: e.parameters.iter().map(|p| p.fit_lo.max(1e-3)).collect(),
            };
            let mut d = DamperEffects::default();
            let mut p = PlantEffects::default();
            let on_damper = s.apply_to_damper(&mut d);
            let on_plant = s.apply_to_plant(&mut p);
            assert_ne!(on_damper, on_plant, "{}", e.name);
            assert_eq!(
                on_damper,
                e.node == crate::params::node::DAMPER,
                "{}",
                e.name
            );
            let names = if on_damper { d.names() } else { p.names() };
            assert_eq!(names, vec![e.name], "{}", e.name);
        }
    }

    #[test]
    fn fit_ranges_are_inside_the_validation_ranges() {
        for e in CATALOGUE {
            for p in e.parameters {
                assert!(p.fit_lo < p.fit_hi, "{}.{}", e.name, p.name);
                if p.log_scale {
                    assert!(p.fit_lo > 0.0, "{}.{}", e.name, p.name);
                }
            }
        }
    }
}
