//! The library of unmodelled effects: optional, typed extensions of the blocks, off by
//! default, each declared once ([`catalogue`]) and used by the simulator, the graph's
//! nodes, the bench fit and the diagnosis alike.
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
//! the command line. Every effect also takes `enabled: false`, which switches it off (a
//! later parameter file over an earlier one).
//!
//! Adding an effect is its declaration in [`catalogue`] plus its equations (`damper.rs`
//! for the drive and the damper, `quarter_car.rs` for the plant and the sensors): the
//! registry macro ([`registry`]) makes its struct, its slot, its validation, its catalogue
//! entry and the functions that set, read and clear it.

use serde::{Deserialize, Serialize};

use crate::params::{Check, DamperKind};

mod catalogue;
mod registry;

pub use catalogue::*;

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

fn enabled_by_default() -> bool {
    true
}

impl DamperEffects {
    /// Whether the FD's nonlinear hydraulics are switched on here.
    pub fn nonlinear_hydraulics_on(&self) -> bool {
        self.nonlinear_hydraulics
            .as_ref()
            .is_some_and(|e| e.enabled)
    }

    /// Checks the values and that each effect acts on `kind`.
    pub fn validate_for(&self, kind: DamperKind, c: &mut Check) {
        self.validate_in(
            &EffectContext {
                damper: Some(kind),
                sprung_mass_kg: None,
            },
            c,
        );
    }
}

impl PlantEffects {
    /// Whether the tyre cannot pull.
    pub fn tyre_lift_off_on(&self) -> bool {
        self.tyre_lift_off.as_ref().is_some_and(|e| e.enabled)
    }

    /// Whether a sensor effect acts (then `car_state` differs from the plant's state).
    pub fn any_sensor_effect(&self) -> bool {
        self.names()
            .iter()
            .filter_map(|n| effect(n))
            .any(|e| e.block == Block::Sensors)
    }

    /// Checks the values; `sprung_mass_kg` bounds the payload from below.
    pub fn validate_with(&self, sprung_mass_kg: f64, c: &mut Check) {
        self.validate_in(
            &EffectContext {
                damper: None,
                sprung_mass_kg: Some(sprung_mass_kg),
            },
            c,
        );
    }
}

/// What an effect's validation may know of the model it extends.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EffectContext {
    /// The damper it acts on (checked against the effect's `dampers`).
    pub damper: Option<DamperKind>,
    /// The nominal sprung mass [kg].
    pub sprung_mass_kg: Option<f64>,
}

/// The effect sections of a scenario, read-only: what an effect's reader looks in.
#[derive(Debug, Clone, Copy)]
pub struct EffectSections<'a> {
    /// The damper node's.
    pub damper: &'a DamperEffects,
    /// The quarter-car node's.
    pub plant: &'a PlantEffects,
}

/// The effect sections of a scenario, to change.
#[derive(Debug)]
pub struct EffectSectionsMut<'a> {
    /// The damper node's.
    pub damper: &'a mut DamperEffects,
    /// The quarter-car node's.
    pub plant: &'a mut PlantEffects,
}

/// A node's `effects:` section, picked out of both.
trait Section {
    fn of<'a>(sections: &'a EffectSections<'_>) -> &'a Self;
    fn of_mut<'a>(sections: &'a mut EffectSectionsMut<'_>) -> &'a mut Self;
}

impl Section for DamperEffects {
    fn of<'a>(sections: &'a EffectSections<'_>) -> &'a Self {
        sections.damper
    }
    fn of_mut<'a>(sections: &'a mut EffectSectionsMut<'_>) -> &'a mut Self {
        sections.damper
    }
}

impl Section for PlantEffects {
    fn of<'a>(sections: &'a EffectSections<'_>) -> &'a Self {
        sections.plant
    }
    fn of_mut<'a>(sections: &'a mut EffectSectionsMut<'_>) -> &'a mut Self {
        sections.plant
    }
}

/// An effect's own check beyond its declared ranges: none.
fn no_check<T>(_effect: &T, _context: &EffectContext, _c: &mut Check) {}

/// The declared checks of one effect: each value in its `valid` range, and the effect on
/// a damper it acts on.
fn check_declared(info: &EffectInfo, values: &[f64], context: &EffectContext, c: &mut Check) {
    if let Some(kind) = context.damper
        && !info.dampers.contains(&kind)
    {
        c.that(
            info.name,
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
    for (p, v) in info.parameters.iter().zip(values) {
        let key = format!("{}.{}", info.name, p.name);
        if p.valid_lo.is_finite() || p.valid_hi.is_finite() {
            c.within(&key, *v, p.valid_lo, p.valid_hi);
        } else {
            c.finite(&key, *v);
        }
    }
}

/// How the blind benchmark may mirror a drawn size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mirror {
    /// As drawn.
    None,
    /// Negated with this probability (an offset either way).
    Negate(f64),
    /// Inverted with this probability (a ratio either side of 1).
    Reciprocal(f64),
}

/// The range the blind benchmark draws a hidden size from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Draw {
    /// Lowest value.
    pub lo: f64,
    /// Highest value.
    pub hi: f64,
    /// Drawn uniformly in the logarithm (else uniformly).
    pub log_scale: bool,
    /// How the drawn value may be mirrored.
    pub mirror: Mirror,
}

/// One parameter of an effect: its name (the key below the effect), unit, meaning, and
/// its ranges: what a file may hold, what a fit searches, what the benchmark draws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectParameter {
    /// Key below the effect (`delay_s`).
    pub name: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// What it is.
    pub doc: &'static str,
    /// Lowest value a parameter file may hold (−∞: any finite value).
    pub valid_lo: f64,
    /// Highest value a parameter file may hold (+∞: any finite value).
    pub valid_hi: f64,
    /// Lowest value a fit tries.
    pub fit_lo: f64,
    /// Highest value a fit tries.
    pub fit_hi: f64,
    /// Whether a fit searches it on a logarithmic scale (a positive value spanning decades).
    pub log_scale: bool,
    /// The blind benchmark's range (None: never drawn).
    pub bench: Option<Draw>,
    /// Where the fit range deliberately spans values no physical cause gives (a payload
    /// that takes mass off the car), the range a cause of this name gives and why: a fit
    /// outside it is reported, never named as the effect.
    pub plausible: Option<Plausible>,
}

/// The range of values a physical cause of an effect's name gives (see
/// [`EffectParameter::plausible`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plausible {
    /// Lowest plausible value.
    pub lo: f64,
    /// Highest plausible value.
    pub hi: f64,
    /// What a value outside says instead, in words.
    pub otherwise: &'static str,
}

/// A parameter of `unit` meaning `doc`, any finite value, no fit range yet (NaN: a
/// declaration without one fails the catalogue's tests).
const fn param(unit: &'static str, doc: &'static str) -> EffectParameter {
    EffectParameter {
        name: "",
        unit,
        doc,
        valid_lo: f64::NEG_INFINITY,
        valid_hi: f64::INFINITY,
        fit_lo: f64::NAN,
        fit_hi: f64::NAN,
        log_scale: false,
        bench: None,
        plausible: None,
    }
}

impl EffectParameter {
    /// What a parameter file may hold: [lo, hi].
    const fn valid(mut self, lo: f64, hi: f64) -> Self {
        self.valid_lo = lo;
        self.valid_hi = hi;
        self
    }

    /// A fit searches [lo, hi] uniformly.
    const fn fit(mut self, lo: f64, hi: f64) -> Self {
        self.fit_lo = lo;
        self.fit_hi = hi;
        self.log_scale = false;
        self
    }

    /// A fit searches [lo, hi] in the logarithm.
    const fn fit_log(mut self, lo: f64, hi: f64) -> Self {
        self = self.fit(lo, hi);
        self.log_scale = true;
        self
    }

    /// The benchmark draws from [lo, hi] uniformly.
    const fn bench(mut self, lo: f64, hi: f64) -> Self {
        self.bench = Some(Draw {
            lo,
            hi,
            log_scale: false,
            mirror: Mirror::None,
        });
        self
    }

    /// The benchmark draws from [lo, hi] in the logarithm.
    const fn bench_log(mut self, lo: f64, hi: f64) -> Self {
        self.bench = Some(Draw {
            lo,
            hi,
            log_scale: true,
            mirror: Mirror::None,
        });
        self
    }

    /// A physical cause of this name gives a value in [lo, hi]; outside, the fit says
    /// `otherwise`.
    const fn plausible(mut self, lo: f64, hi: f64, otherwise: &'static str) -> Self {
        self.plausible = Some(Plausible { lo, hi, otherwise });
        self
    }

    /// Why `value` is not what a physical cause of this name gives (None: it is).
    pub fn implausible(&self, value: f64) -> Option<String> {
        let p = self.plausible?;
        (!(p.lo..=p.hi).contains(&value)).then(|| {
            format!(
                "{} = {value:.4} {} lies outside [{}, {}]: {}",
                self.name, self.unit, p.lo, p.hi, p.otherwise
            )
        })
    }

    const fn mirrored(mut self, mirror: Mirror) -> Self {
        if let Some(d) = &mut self.bench {
            d.mirror = mirror;
        }
        self
    }

    /// The drawn value is negated with probability `p`.
    const fn negated_with(self, p: f64) -> Self {
        self.mirrored(Mirror::Negate(p))
    }

    /// The drawn value is inverted with probability `p`.
    const fn reciprocal_with(self, p: f64) -> Self {
        self.mirrored(Mirror::Reciprocal(p))
    }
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

impl Library {
    /// Whether the car's diagnosis tries the effect.
    pub fn for_vehicle(self) -> bool {
        matches!(self, Library::Both | Library::Vehicle)
    }

    /// Whether the bench's diagnosis tries the effect.
    pub fn for_bench(self) -> bool {
        matches!(self, Library::Both | Library::Bench)
    }
}

/// The functions the registry makes for an effect.
#[derive(Debug, Clone, Copy)]
struct EffectOps {
    /// Its values where it acts.
    get: fn(&EffectSections<'_>) -> Option<Vec<f64>>,
    /// Switches it on with these values.
    set: fn(&mut EffectSectionsMut<'_>, &[f64]),
    /// Switches it off.
    clear: fn(&mut EffectSectionsMut<'_>),
}

/// One effect of the library: its declaration (see [`catalogue`]).
#[derive(Debug, Clone, Copy)]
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
    /// Whether the damper's force stays linear in the nominal parameters that enter it
    /// linearly (the MRD's α, c0, k0, f0; the FD's gain and offset) once the effect's own
    /// parameters and the shape are fixed, so that a fit may solve those by least squares.
    pub separable: bool,
    /// Whether the blind benchmark draws it as a hidden library effect.
    pub drawn: bool,
    /// The blocks whose replays it changes: its own, and for a sensor effect the blocks
    /// that read what the sensors give.
    pub footprint: &'static [Block],
    /// The definition.
    pub definition: &'static str,
    ops: EffectOps,
}

impl PartialEq for EffectInfo {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
    }
}

impl EffectInfo {
    /// Why `values` are not what a physical cause of this effect's name gives, one line per
    /// parameter outside its plausible range (empty: all plausible).
    pub fn implausible(&self, values: &[f64]) -> Vec<String> {
        self.parameters
            .iter()
            .zip(values)
            .filter_map(|(p, v)| p.implausible(*v).map(|why| format!("{}.{why}", self.name)))
            .collect()
    }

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

    /// Whether it can act on the damper `kind`.
    pub fn acts_on_damper(&self, kind: DamperKind) -> bool {
        self.dampers.contains(&kind)
    }

    /// Its values in `sections` where it acts there.
    pub fn values_in(&self, sections: &EffectSections<'_>) -> Option<Vec<f64>> {
        (self.ops.get)(sections)
    }

    /// Switches it off in `sections`.
    pub fn clear_in(&self, sections: &mut EffectSectionsMut<'_>) {
        (self.ops.clear)(sections)
    }
}

const ALL_DAMPERS: &[DamperKind] = &DamperKind::ALL;
const DRIVEN: &[DamperKind] = &[DamperKind::Mrd, DamperKind::Fd];
const MRD: &[DamperKind] = &[DamperKind::Mrd];
const FD: &[DamperKind] = &[DamperKind::Fd];
const VISCOUS: &[DamperKind] = &[DamperKind::Passive, DamperKind::Mrd];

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

    /// The effect with these values, or why they do not fit its parameters.
    pub fn new(info: &'static EffectInfo, values: Vec<f64>) -> Result<Self, EffectSpecError> {
        if values.len() != info.parameters.len() {
            return Err(EffectSpecError::WrongCount {
                effect: info.name.to_string(),
                given: values.len(),
                expected: info.parameters.len(),
            });
        }
        Ok(EffectSetting { info, values })
    }

    /// Switches the effect on in `sections` with these values.
    pub fn apply(&self, sections: &mut EffectSectionsMut<'_>) {
        (self.info.ops.set)(sections, &self.values)
    }

    /// Switches the effect on in `fx` with these values; false (changing nothing) for an
    /// effect of the plant or the sensors.
    pub fn apply_to_damper(&self, fx: &mut DamperEffects) -> bool {
        if self.info.node != crate::params::node::DAMPER {
            return false;
        }
        self.apply(&mut EffectSectionsMut {
            damper: fx,
            plant: &mut PlantEffects::default(),
        });
        true
    }

    /// Switches the effect on in `fx` with these values; false (changing nothing) for an
    /// effect of the drive or the damper.
    pub fn apply_to_plant(&self, fx: &mut PlantEffects) -> bool {
        if self.info.node != crate::params::node::PLANT {
            return false;
        }
        self.apply(&mut EffectSectionsMut {
            damper: &mut DamperEffects::default(),
            plant: fx,
        });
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
    /// A number of values that is not the effect's number of parameters.
    #[error("effect `{effect}` takes {expected} values; {given} were given")]
    WrongCount {
        /// The effect.
        effect: String,
        /// How many were given.
        given: usize,
        /// How many it takes.
        expected: usize,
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
    fn fit_ranges_are_inside_the_validation_ranges_and_bench_ranges_inside_the_fit_ranges() {
        for e in CATALOGUE {
            for p in e.parameters {
                let what = format!("{}.{}", e.name, p.name);
                assert!(p.fit_lo < p.fit_hi, "{what}: no fit range");
                assert!(
                    p.valid_lo <= p.fit_lo && p.fit_hi <= p.valid_hi,
                    "{what}: fit [{}, {}] outside valid [{}, {}]",
                    p.fit_lo,
                    p.fit_hi,
                    p.valid_lo,
                    p.valid_hi
                );
                if p.log_scale {
                    assert!(p.fit_lo > 0.0, "{what}");
                }
                if let Some(d) = p.bench {
                    assert!(d.lo < d.hi, "{what}: bench range");
                    let (lo, hi) = match d.mirror {
                        Mirror::None => (d.lo, d.hi),
                        Mirror::Negate(_) => (-d.hi, d.hi),
                        Mirror::Reciprocal(_) => (1.0 / d.hi, d.hi),
                    };
                    assert!(
                        p.fit_lo <= lo && hi <= p.fit_hi,
                        "{what}: the benchmark draws [{lo}, {hi}] outside the fit range"
                    );
                }
            }
            if e.drawn {
                assert!(
                    e.parameters.iter().all(|p| p.bench.is_some()),
                    "{} is drawn but a parameter has no benchmark range",
                    e.name
                );
            }
        }
    }

    fn midpoint_values(e: &EffectInfo) -> Vec<f64> {
        e.parameters
            .iter()
            .map(|p| {
                if p.log_scale {
                    (p.fit_lo * p.fit_hi).sqrt()
                } else {
                    0.5 * (p.fit_lo + p.fit_hi)
                }
            })
            .collect()
    }

    #[test]
    fn every_effect_is_set_read_back_and_cleared_through_its_declaration_alone() {
        for e in CATALOGUE {
            let values = midpoint_values(e);
            let setting = EffectSetting::new(e, values.clone()).expect("its own count");
            let (mut d, mut p) = (DamperEffects::default(), PlantEffects::default());
            setting.apply(&mut EffectSectionsMut {
                damper: &mut d,
                plant: &mut p,
            });
            let sections = EffectSections {
                damper: &d,
                plant: &p,
            };
            assert_eq!(e.values_in(&sections), Some(values), "{}", e.name);
            let mut on: Vec<&str> = d.names();
            on.extend(p.names());
            assert_eq!(on, vec![e.name]);
            // Every other effect reads as off.
            for other in CATALOGUE.iter().filter(|o| o.name != e.name) {
                assert_eq!(
                    other.values_in(&sections),
                    None,
                    "{} with {}",
                    other.name,
                    e.name
                );
            }
            e.clear_in(&mut EffectSectionsMut {
                damper: &mut d,
                plant: &mut p,
            });
            assert!(d.is_empty() && p.is_empty(), "{} not cleared", e.name);
        }
    }

    #[test]
    fn a_wrong_number_of_values_is_an_error_not_a_nan() {
        let bump = effect("bump_stop").expect("declared");
        assert!(matches!(
            EffectSetting::new(bump, vec![0.01]),
            Err(EffectSpecError::WrongCount {
                given: 1,
                expected: 2,
                ..
            })
        ));
    }

    #[test]
    fn an_effect_switched_off_does_not_act_but_its_values_are_still_checked() {
        let off: DamperEffects = serde_norway::from_str(
            "mount_compliance:\n  stiffness_n_per_m: 2.0e5\n  enabled: false\n",
        )
        .expect("parses");
        assert!(off.is_empty());
        assert!(!off.names().contains(&"mount_compliance"));
        let bad: DamperEffects = serde_norway::from_str(
            "mount_compliance:\n  stiffness_n_per_m: -1.0\n  enabled: false\n",
        )
        .expect("parses");
        let mut c = Check::default();
        bad.validate_for(DamperKind::Mrd, &mut c);
        assert_eq!(c.problems().len(), 1, "{:?}", c.problems());
        // A switch may leave `enabled` out: it is then on.
        let lift: PlantEffects = serde_norway::from_str("tyre_lift_off: {}\n").expect("parses");
        assert!(lift.tyre_lift_off_on());
    }

    #[test]
    fn a_declared_range_and_an_own_check_refuse_what_they_should() {
        let mut c = Check::default();
        let fx = PlantEffects {
            payload: Some(Payload::new(-400.0)),
            accel_bias: Some(AccelBias::new(200.0)),
            ..PlantEffects::default()
        };
        fx.validate_with(320.0, &mut c);
        let keys: Vec<&str> = c.problems().iter().map(|p| p.key.as_str()).collect();
        assert_eq!(keys, ["payload.mass_kg", "accel_bias.bias_m_s2"]);
        // An FD effect on the MRD.
        let mut c = Check::default();
        let fx = DamperEffects {
            stribeck: Some(Stribeck::new(1.5, 0.01)),
            ..DamperEffects::default()
        };
        fx.validate_for(DamperKind::Mrd, &mut c);
        assert_eq!(c.problems().len(), 1);
        assert_eq!(c.problems()[0].key, "stribeck");
    }

    #[test]
    fn a_negative_payload_is_implausible_and_says_what_it_points_at() {
        let payload = effect("payload").expect("in the library");
        assert!(payload.implausible(&[40.0]).is_empty());
        let why = payload.implausible(&[-23.7]);
        assert_eq!(why.len(), 1, "{why:?}");
        assert!(
            why[0].starts_with("payload.mass_kg = -23.7") && why[0].contains("sprung_mass_kg"),
            "{why:?}"
        );
        // An effect without a declared plausible range takes every fitted value.
        let delay = effect("command_delay").expect("in the library");
        assert!(delay.implausible(&[1e-9]).is_empty());
    }
}
