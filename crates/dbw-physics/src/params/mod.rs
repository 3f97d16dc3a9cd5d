//! Typed parameters of every block, one struct per ROS node, with units in the names.
//!
//! The values live in the YAML files of `params/` (ROS 2 parameter-file layout); nothing
//! here holds a default. See [`loader`] for how files, overrides and checks combine.

pub mod loader;

use serde::{Deserialize, Serialize};

use crate::effects::{DamperEffects, PlantEffects};

pub use loader::{Check, Origin, ParamError, ParamSet, Validate};

/// Node names, which are also the section names in the parameter files.
pub mod node {
    /// The road generator.
    pub const ROAD: &str = "road_generator";
    /// The quarter-car plant.
    pub const PLANT: &str = "quarter_car";
    /// The damper with its drive.
    pub const DAMPER: &str = "damper";
    /// The controller.
    pub const CONTROLLER: &str = "controller";
    /// The bag recorder.
    pub const RECORDER: &str = "recorder";
    /// The bag player.
    pub const PLAYER: &str = "player";
    /// Every node of the graph: a section of a parameter file that names none of them
    /// (nor the wildcard `/**`) is a typing mistake that would otherwise go unnoticed.
    pub const ALL: [&str; 6] = [ROAD, PLANT, DAMPER, CONTROLLER, RECORDER, PLAYER];
}

/// The project's parameter files in `params/`, in the order they are read.
pub const DEFAULT_FILES: [&str; 6] = [
    "simulation.yaml",
    "graph.yaml",
    "quarter_car.yaml",
    "road_generator.yaml",
    "damper.yaml",
    "controller.yaml",
];

/// Where the project's `params/` directory is: `DBW_PARAMS_DIR`, else the one in the
/// source tree this crate was built from.
pub fn default_params_dir() -> std::path::PathBuf {
    std::env::var_os("DBW_PARAMS_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params"))
}

/// The project's parameter files, in [`DEFAULT_FILES`] order.
pub fn default_param_files() -> Vec<std::path::PathBuf> {
    let dir = default_params_dir();
    DEFAULT_FILES.iter().map(|f| dir.join(f)).collect()
}

/// The keys of [`SimulationParams`]: every node's parameter set holds them (they come
/// from the `/**` section), and a node's own struct is extracted without them.
pub const SHARED_KEYS: [&str; 4] = [
    "control_period_s",
    "settle_time_s",
    "duration_s",
    "command_delay_steps",
];

/// Keys under this prefix belong to the ROS graph's runtime (`graph.mode`, timeouts, ...),
/// which the physics does not read; they are set in the `/**` section too.
pub const GRAPH_PREFIX: &str = "graph.";

/// Parameters shared by every node (the `/**` section).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationParams {
    /// The exchange step of all blocks, which is the controller's sample period [s].
    pub control_period_s: f64,
    /// Time from the start of a run before the indices start accumulating [s], so that the
    /// start-up transient does not count.
    pub settle_time_s: f64,
    /// Simulated time of a run [s].
    pub duration_s: f64,
    /// Exchange steps from the car state a command is computed from to the step over
    /// which the damper applies it [steps]. 0: the command of state k acts over step k
    /// (the paper's continuous controller, sampled without delay; Table 2's). 1: a sampled
    /// controller with one period of computation delay: it acts over step k+1, and the
    /// drive holds a zero demand over step 0. In the lockstep graph 1 takes the controller
    /// off the step's critical path (plant, damper, plant).
    #[serde(default)]
    pub command_delay_steps: u32,
}

impl SimulationParams {
    /// The number of exchange steps in a run.
    pub fn steps(&self) -> u64 {
        (self.duration_s / self.control_period_s).round() as u64
    }
}

impl Validate for SimulationParams {
    fn validate(&self, c: &mut Check) {
        c.within("control_period_s", self.control_period_s, 1e-5, 0.1);
        c.non_negative("settle_time_s", self.settle_time_s);
        c.count_within("command_delay_steps", self.command_delay_steps.into(), 0, 1);
        c.that(
            "duration_s",
            self.duration_s.is_finite() && self.duration_s >= self.control_period_s,
            self.duration_s,
            "a duration of at least one control period",
        );
    }
}

/// The quarter car of eq 11 (node `quarter_car`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// Sprung mass m1 [kg].
    pub sprung_mass_kg: f64,
    /// Unsprung mass m2 [kg].
    pub unsprung_mass_kg: f64,
    /// Suspension spring stiffness k_s [N/m].
    pub suspension_stiffness_n_per_m: f64,
    /// Tyre vertical stiffness k_t [N/m].
    pub tyre_stiffness_n_per_m: f64,
    /// Tyre damping c2 [N s/m].
    pub tyre_damping_n_s_per_m: f64,
    /// RK4 sub-steps per exchange step [-].
    pub integration_substeps: u32,
    /// Unmodelled effects on the plant and its sensors (none by default).
    #[serde(default, skip_serializing_if = "PlantEffects::is_empty")]
    pub effects: PlantEffects,
}

impl Validate for VehicleParams {
    fn validate(&self, c: &mut Check) {
        c.positive("sprung_mass_kg", self.sprung_mass_kg);
        c.positive("unsprung_mass_kg", self.unsprung_mass_kg);
        c.positive(
            "suspension_stiffness_n_per_m",
            self.suspension_stiffness_n_per_m,
        );
        c.positive("tyre_stiffness_n_per_m", self.tyre_stiffness_n_per_m);
        c.non_negative("tyre_damping_n_s_per_m", self.tyre_damping_n_s_per_m);
        c.count_within(
            "integration_substeps",
            self.integration_substeps.into(),
            1,
            10_000,
        );
        c.nested("effects", |c| {
            self.effects.validate_with(self.sprung_mass_kg, c)
        });
    }
}

/// Which road profile the road generator produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum RoadKind {
    /// Road A of eq 13-14 (harmonic superposition), the "good" road (`A`, `good`).
    A,
    /// Road B of eq 15 (shaping filter), the "poor" road (`B`, `poor`).
    B,
    /// A single sinusoid (bench and frequency-response tests) (`sine`).
    Sine,
    /// An ISO 8608 road class, A (0) to H (7) (`iso8608:C`).
    Iso8608(Iso8608Class),
}

/// An ISO 8608 road class: A (smoothest) to H.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Iso8608Class(u8);

impl Iso8608Class {
    /// Every class, A to H.
    pub const ALL: [Iso8608Class; 8] = [
        Iso8608Class(0),
        Iso8608Class(1),
        Iso8608Class(2),
        Iso8608Class(3),
        Iso8608Class(4),
        Iso8608Class(5),
        Iso8608Class(6),
        Iso8608Class(7),
    ];

    /// The class of a letter A-H (case-insensitive).
    pub fn parse(letter: &str) -> Option<Self> {
        let mut chars = letter.chars();
        let c = chars.next()?.to_ascii_uppercase();
        if chars.next().is_some() || !('A'..='H').contains(&c) {
            return None;
        }
        Some(Iso8608Class(c as u8 - b'A'))
    }

    /// Its letter.
    pub fn letter(self) -> char {
        (b'A' + self.0) as char
    }

    /// G_d(n0): the geometric mean of the class's displacement PSD at the reference
    /// wavenumber n0 = 0.1 cycles/m [m³]: 16·10⁻⁶ for A, four times more per class.
    pub fn reference_psd_m3(self) -> f64 {
        16e-6 * 4f64.powi(i32::from(self.0))
    }

    /// The class whose band (a factor 2 either side of its geometric mean) holds G_d(n0);
    /// None above H's upper bound.
    pub fn of_reference_psd(gd_n0_m3: f64) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|c| gd_n0_m3 < 2.0 * c.reference_psd_m3())
    }
}

impl RoadKind {
    /// Parses `A`, `B`, `good`, `poor`, `sine` or `iso8608:X` for a class X in A-H
    /// (case-insensitive).
    pub fn parse(text: &str) -> Option<RoadKind> {
        let lower = text.to_ascii_lowercase();
        if let Some(class) = lower.strip_prefix("iso8608:") {
            return Iso8608Class::parse(class).map(RoadKind::Iso8608);
        }
        match lower.as_str() {
            "a" | "good" => Some(RoadKind::A),
            "b" | "poor" => Some(RoadKind::B),
            "sine" => Some(RoadKind::Sine),
            _ => None,
        }
    }

    /// The name used in parameter files.
    pub fn as_str(self) -> &'static str {
        const ISO: [&str; 8] = [
            "iso8608:A",
            "iso8608:B",
            "iso8608:C",
            "iso8608:D",
            "iso8608:E",
            "iso8608:F",
            "iso8608:G",
            "iso8608:H",
        ];
        match self {
            RoadKind::A => "A",
            RoadKind::B => "B",
            RoadKind::Sine => "sine",
            RoadKind::Iso8608(c) => ISO[usize::from(c.0)],
        }
    }
}

impl TryFrom<String> for RoadKind {
    type Error = String;
    fn try_from(text: String) -> Result<Self, String> {
        RoadKind::parse(&text).ok_or_else(|| {
            format!(
                "unknown road `{text}`: expected A, B, good, poor, sine or iso8608:A to iso8608:H"
            )
        })
    }
}

impl From<RoadKind> for String {
    fn from(k: RoadKind) -> String {
        k.as_str().to_string()
    }
}

/// The checks of a harmonic superposition's wavenumber grid (road A's, the ISO 8608
/// roads'), under the keys both sections use.
fn validate_harmonic_grid(c: &mut Check, min: f64, max: f64, step: f64) {
    c.positive("min_wavenumber_cycles_per_m", min);
    c.that(
        "max_wavenumber_cycles_per_m",
        max > min,
        max,
        "a wavenumber above min_wavenumber_cycles_per_m",
    );
    let cells = (max - min) / step;
    c.that(
        "wavenumber_step_cycles_per_m",
        step > 0.0 && (1.0..=200_000.0).contains(&cells),
        step,
        "a step > 0 giving 1 to 200000 harmonics over the band",
    );
}

/// Road A, eq 13-14: G(f) = (C/v)·(f0/f)^n_j with f0 = v·n0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadAParams {
    /// Roughness coefficient C of eq 13 [m^3], the spatial PSD at the break wavenumber.
    pub roughness_coefficient_m3: f64,
    /// Spatial break wavenumber n0 [cycles/m]; the temporal break frequency is f0 = v·n0.
    pub break_wavenumber_cycles_per_m: f64,
    /// Exponent n1 below the break [-].
    pub exponent_below_break: f64,
    /// Exponent n2 above the break [-].
    pub exponent_above_break: f64,
    /// Lowest wavenumber of the harmonic grid [cycles/m].
    pub min_wavenumber_cycles_per_m: f64,
    /// Highest wavenumber of the harmonic grid [cycles/m].
    pub max_wavenumber_cycles_per_m: f64,
    /// Spacing of the harmonic grid [cycles/m]; each harmonic's wavenumber is jittered
    /// uniformly inside its cell so that the profile does not repeat.
    pub wavenumber_step_cycles_per_m: f64,
}

impl Validate for RoadAParams {
    fn validate(&self, c: &mut Check) {
        c.positive("roughness_coefficient_m3", self.roughness_coefficient_m3);
        c.positive(
            "break_wavenumber_cycles_per_m",
            self.break_wavenumber_cycles_per_m,
        );
        // The paper: 2 >= n1 > n2 > 1.
        c.within("exponent_below_break", self.exponent_below_break, 1.0, 2.0);
        c.that(
            "exponent_above_break",
            self.exponent_above_break > 1.0
                && self.exponent_above_break < self.exponent_below_break,
            self.exponent_above_break,
            "a number in (1, exponent_below_break) (the paper: 2 >= n1 > n2 > 1)",
        );
        validate_harmonic_grid(
            c,
            self.min_wavenumber_cycles_per_m,
            self.max_wavenumber_cycles_per_m,
            self.wavenumber_step_cycles_per_m,
        );
    }
}

/// An ISO 8608 road: displacement PSD G_d(n) = G_d(n0)·(n/n0)^(−w) with n0 = 0.1
/// cycles/m and waviness w = 2, G_d(n0) from the class (`profile: iso8608:C`), made as road
/// A is (harmonic superposition with random phases) over this band of wavenumbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Iso8608Params {
    /// Lowest wavenumber of the harmonic grid [cycles/m] (ISO 8608 classifies over
    /// 0.011-2.83 cycles/m).
    pub min_wavenumber_cycles_per_m: f64,
    /// Highest wavenumber of the harmonic grid [cycles/m].
    pub max_wavenumber_cycles_per_m: f64,
    /// Spacing of the harmonic grid [cycles/m] (each harmonic jittered inside its cell).
    pub wavenumber_step_cycles_per_m: f64,
}

impl Default for Iso8608Params {
    fn default() -> Self {
        Iso8608Params {
            min_wavenumber_cycles_per_m: 0.011,
            max_wavenumber_cycles_per_m: 5.0,
            wavenumber_step_cycles_per_m: 0.0014,
        }
    }
}

impl Iso8608Params {
    /// ISO 8608 reference wavenumber n0 [cycles/m].
    pub const REFERENCE_WAVENUMBER_CYCLES_PER_M: f64 = 0.1;
    /// ISO 8608 waviness w of the classes [-].
    pub const WAVINESS: f64 = 2.0;

    /// The class's road as a road A spectrum: C = G_d(n0), the break at n0 and both
    /// exponents w (one straight line in log-log), on this grid.
    pub fn as_road_a(&self, class: Iso8608Class) -> RoadAParams {
        RoadAParams {
            roughness_coefficient_m3: class.reference_psd_m3(),
            break_wavenumber_cycles_per_m: Self::REFERENCE_WAVENUMBER_CYCLES_PER_M,
            exponent_below_break: Self::WAVINESS,
            exponent_above_break: Self::WAVINESS,
            min_wavenumber_cycles_per_m: self.min_wavenumber_cycles_per_m,
            max_wavenumber_cycles_per_m: self.max_wavenumber_cycles_per_m,
            wavenumber_step_cycles_per_m: self.wavenumber_step_cycles_per_m,
        }
    }
}

impl Validate for Iso8608Params {
    fn validate(&self, c: &mut Check) {
        validate_harmonic_grid(
            c,
            self.min_wavenumber_cycles_per_m,
            self.max_wavenumber_cycles_per_m,
            self.wavenumber_step_cycles_per_m,
        );
    }
}

/// Road B, eq 15 (corrected): correlation σ²·e^(−a|τ|)·cos(bτ) in space.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadBParams {
    /// Profile r.m.s. σ [m].
    pub rms_m: f64,
    /// Spatial decay rate a [1/m].
    pub decay_per_m: f64,
    /// Spatial oscillation rate b [1/m].
    pub oscillation_per_m: f64,
}

impl Validate for RoadBParams {
    fn validate(&self, c: &mut Check) {
        c.positive("rms_m", self.rms_m);
        c.positive("decay_per_m", self.decay_per_m);
        c.non_negative("oscillation_per_m", self.oscillation_per_m);
    }
}

/// A sinusoidal road z0 = amplitude·sin(2π f t).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SineRoadParams {
    /// Amplitude [m].
    pub amplitude_m: f64,
    /// Temporal frequency [Hz] (independent of the speed).
    pub frequency_hz: f64,
}

impl Validate for SineRoadParams {
    fn validate(&self, c: &mut Check) {
        c.non_negative("amplitude_m", self.amplitude_m);
        c.positive("frequency_hz", self.frequency_hz);
    }
}

/// The road generator (node `road_generator`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadParams {
    /// Which profile: `A` (good), `B` (poor) or `sine`.
    pub profile: RoadKind,
    /// Vehicle speed [km/h].
    pub speed_kmh: f64,
    /// Seed of the random phases (road A) or of the white noise (road B).
    pub seed: u64,
    /// Road A.
    pub road_a: RoadAParams,
    /// Road B.
    pub road_b: RoadBParams,
    /// The sinusoid.
    pub sine: SineRoadParams,
    /// The ISO 8608 roads' grid (defaults when the file has no `iso8608` section).
    #[serde(default)]
    pub iso8608: Iso8608Params,
}

impl Validate for RoadParams {
    fn validate(&self, c: &mut Check) {
        c.within("speed_kmh", self.speed_kmh, 1.0, 400.0);
        c.nested("road_a", |c| self.road_a.validate(c));
        c.nested("road_b", |c| self.road_b.validate(c));
        c.nested("sine", |c| self.sine.validate(c));
        c.nested("iso8608", |c| self.iso8608.validate(c));
    }
}

/// Which damper the damper node simulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DamperKind {
    /// A linear passive damper.
    Passive,
    /// The magnetorheological damper of eq 1-2.
    Mrd,
    /// The friction damper of eq 3-4.
    Fd,
}

impl DamperKind {
    /// Every damper.
    pub const ALL: [DamperKind; 3] = [DamperKind::Passive, DamperKind::Mrd, DamperKind::Fd];

    /// Parses `passive`, `mrd` or `fd` (case-insensitive).
    pub fn parse(text: &str) -> Option<DamperKind> {
        match text.to_ascii_lowercase().as_str() {
            "passive" => Some(DamperKind::Passive),
            "mrd" => Some(DamperKind::Mrd),
            "fd" => Some(DamperKind::Fd),
            _ => None,
        }
    }

    /// The name used in parameter files.
    pub fn as_str(self) -> &'static str {
        match self {
            DamperKind::Passive => "passive",
            DamperKind::Mrd => "mrd",
            DamperKind::Fd => "fd",
        }
    }
}

/// Bouc-Wen hysteresis, eq 2: ż = −γ|v|z|z|^(n−1) − βv|z|^n + A·v.
///
/// z is dimensionless here, so A, β and γ are all in 1/m whatever n is; with A = β + γ the
/// bound (A/(β+γ))^(1/n) is 1 and the gain α multiplying z is the hysteretic force in N.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoucWenParams {
    /// A [1/m]: the initial slope dz/dx; 1/A is the pre-yield (pre-sliding) stroke.
    pub a_per_m: f64,
    /// β [1/m].
    pub beta_per_m: f64,
    /// γ [1/m].
    pub gamma_per_m: f64,
    /// n [-], the sharpness of the transition.
    pub n: f64,
}

impl Validate for BoucWenParams {
    fn validate(&self, c: &mut Check) {
        c.positive("a_per_m", self.a_per_m);
        // Bounded, dissipative hysteresis with the bound (A/(β+γ))^(1/n) needs γ > 0 and
        // −γ < β ≤ γ (Ikhouane, Mañosa and Rodellar, 2007, in the paper's naming of β, γ).
        c.positive("gamma_per_m", self.gamma_per_m);
        c.that(
            "beta_per_m",
            self.beta_per_m.is_finite()
                && self.beta_per_m > -self.gamma_per_m
                && self.beta_per_m <= self.gamma_per_m,
            self.beta_per_m,
            "a number in (-gamma_per_m, gamma_per_m] (bounded, dissipative hysteresis)",
        );
        c.within("n", self.n, 1.0, 20.0);
    }
}

/// The MRD of eq 1-2 with its solenoid drive.
///
/// Current dependence, linear in the actual coil current i (as in Spencer et al. 1997):
/// α(i) = α0 + α1·i, c0(i) = c00 + c01·i, k0(i) = k00 + k01·i.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MrdParams {
    /// α0: hysteretic force gain at 0 A [N].
    pub hysteretic_force_n_at_0a: f64,
    /// α1: its growth with current [N/A].
    pub hysteretic_force_n_per_a: f64,
    /// c00: viscous damping at 0 A [N s/m].
    pub viscous_damping_n_s_per_m_at_0a: f64,
    /// c01: its growth with current [N s/(m A)].
    pub viscous_damping_n_s_per_m_per_a: f64,
    /// k00: stiffness at 0 A [N/m].
    pub stiffness_n_per_m_at_0a: f64,
    /// k01: its growth with current [N/(m A)].
    pub stiffness_n_per_m_per_a: f64,
    /// f0: gas-accumulator force [N] (balanced at static equilibrium in the car).
    pub gas_force_n: f64,
    /// Bouc-Wen shape.
    pub bouc_wen: BoucWenParams,
    /// Solenoid time constant from commanded to actual current [s] (paper: 10 ms).
    pub coil_time_constant_s: f64,
    /// Highest current the driver delivers [A]; commands are clipped to [0, this].
    pub max_current_a: f64,
    /// Supply voltage of the current driver [V]; drive power = voltage × current.
    pub supply_voltage_v: f64,
}

impl Validate for MrdParams {
    fn validate(&self, c: &mut Check) {
        c.non_negative("hysteretic_force_n_at_0a", self.hysteretic_force_n_at_0a);
        c.non_negative("hysteretic_force_n_per_a", self.hysteretic_force_n_per_a);
        c.non_negative(
            "viscous_damping_n_s_per_m_at_0a",
            self.viscous_damping_n_s_per_m_at_0a,
        );
        c.non_negative(
            "viscous_damping_n_s_per_m_per_a",
            self.viscous_damping_n_s_per_m_per_a,
        );
        c.non_negative("stiffness_n_per_m_at_0a", self.stiffness_n_per_m_at_0a);
        c.finite("stiffness_n_per_m_per_a", self.stiffness_n_per_m_per_a);
        c.finite("gas_force_n", self.gas_force_n);
        c.nested("bouc_wen", |c| self.bouc_wen.validate(c));
        c.positive("coil_time_constant_s", self.coil_time_constant_s);
        c.positive("max_current_a", self.max_current_a);
        c.non_negative("supply_voltage_v", self.supply_voltage_v);
    }
}

/// Which model of the FD's electro-hydraulic drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FdDriveFidelity {
    /// Spool second order, hydraulics first order towards eq 9.
    Linearised,
    /// Flow continuity of eqs 5-8 with orifice flows, compressibility, pump and relief.
    Nonlinear,
}

/// The FD's proportional underlapped valve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValveParams {
    /// Valve bore diameter D [m].
    pub bore_diameter_m: f64,
    /// Underlap u [m]: the spool travels over −u ≤ s ≤ u.
    pub underlap_m: f64,
    /// Discharge coefficient C_q [-].
    pub discharge_coefficient: f64,
    /// Spool natural frequency [Hz] (paper: 105 Hz).
    pub spool_natural_frequency_hz: f64,
    /// Spool damping ratio [-] (paper: 0.60).
    pub spool_damping_ratio: f64,
}

impl Validate for ValveParams {
    fn validate(&self, c: &mut Check) {
        c.positive("bore_diameter_m", self.bore_diameter_m);
        c.positive("underlap_m", self.underlap_m);
        c.within(
            "discharge_coefficient",
            self.discharge_coefficient,
            0.01,
            1.0,
        );
        c.positive(
            "spool_natural_frequency_hz",
            self.spool_natural_frequency_hz,
        );
        c.positive("spool_damping_ratio", self.spool_damping_ratio);
    }
}

/// The pump and relief valve that supply the FD's valve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupplyParams {
    /// Nominal supply pressure P_s [Pa]: the pressure eq 9 and its inverse use, and the
    /// pressure the relief valve holds when the valve draws no flow.
    pub pressure_pa: f64,
    /// Fixed-displacement pump flow Q_P [m^3/s].
    pub pump_flow_m3_per_s: f64,
}

impl Validate for SupplyParams {
    fn validate(&self, c: &mut Check) {
        c.positive("pressure_pa", self.pressure_pa);
        c.positive("pump_flow_m3_per_s", self.pump_flow_m3_per_s);
    }
}

/// Linearised FD hydraulics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearisedHydraulicsParams {
    /// Hydraulic time constant [s] (paper: 40 ms).
    pub time_constant_s: f64,
}

impl Validate for LinearisedHydraulicsParams {
    fn validate(&self, c: &mut Check) {
        c.positive("time_constant_s", self.time_constant_s);
    }
}

/// Nonlinear FD hydraulics, eqs 5-8.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NonlinearHydraulicsParams {
    /// Oil density ρ [kg/m^3].
    pub oil_density_kg_per_m3: f64,
    /// Effective bulk modulus B of oil and hoses [Pa].
    pub bulk_modulus_pa: f64,
    /// Actuator chamber volume V_t, pad pistons and the line through the rod [m^3].
    pub actuator_volume_m3: f64,
    /// Volume of the supply line between pump and valve [m^3] (its compressibility flow
    /// is Q_c of eq 8).
    pub supply_line_volume_m3: f64,
    /// Relief-valve flow gain [m^3/(s Pa)]: Q_rv = gain·(P_s − P_crack) above cracking,
    /// with P_crack chosen so that P_s equals the nominal pressure at zero valve flow.
    pub relief_gain_m3_per_s_per_pa: f64,
    /// Pressure difference below which orifice flow is taken as laminar [Pa]; it keeps
    /// the square-root law's infinite slope at zero difference out of the integrator.
    pub laminar_transition_pa: f64,
}

impl Validate for NonlinearHydraulicsParams {
    fn validate(&self, c: &mut Check) {
        c.positive("oil_density_kg_per_m3", self.oil_density_kg_per_m3);
        c.positive("bulk_modulus_pa", self.bulk_modulus_pa);
        c.positive("actuator_volume_m3", self.actuator_volume_m3);
        c.positive("supply_line_volume_m3", self.supply_line_volume_m3);
        c.positive(
            "relief_gain_m3_per_s_per_pa",
            self.relief_gain_m3_per_s_per_pa,
        );
        c.positive("laminar_transition_pa", self.laminar_transition_pa);
    }
}

/// The friction damper of eq 3-4 with its electro-hydraulic drive.
///
/// α(P_A) = μ·N_pads·A_pad·P_A, the sliding friction force [N] at actuator pressure P_A.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FdParams {
    /// Friction coefficient μ of pad on plate [-].
    pub friction_coefficient: f64,
    /// Number of friction pads pressed by the actuator [-].
    pub pad_count: u32,
    /// Piston area behind each pad [m^2].
    pub pad_piston_area_m2: f64,
    /// Bouc-Wen shape of the frictional memory.
    pub bouc_wen: BoucWenParams,
    /// Drive model: `linearised` or `nonlinear`.
    pub drive: FdDriveFidelity,
    /// Pump and relief valve.
    pub supply: SupplyParams,
    /// The control valve.
    pub valve: ValveParams,
    /// Linearised hydraulics.
    pub linearised: LinearisedHydraulicsParams,
    /// Nonlinear hydraulics.
    pub nonlinear: NonlinearHydraulicsParams,
}

impl FdParams {
    /// The friction force per pascal of actuator pressure, μ · pads · pad area [N/Pa]:
    /// α(P_A) = this · P_A (eq 3).
    pub fn force_per_pa(&self) -> f64 {
        self.friction_coefficient * f64::from(self.pad_count) * self.pad_piston_area_m2
    }
}

impl Validate for FdParams {
    fn validate(&self, c: &mut Check) {
        c.within("friction_coefficient", self.friction_coefficient, 0.0, 2.0);
        c.count_within("pad_count", self.pad_count.into(), 1, 64);
        c.positive("pad_piston_area_m2", self.pad_piston_area_m2);
        c.nested("bouc_wen", |c| self.bouc_wen.validate(c));
        c.nested("supply", |c| self.supply.validate(c));
        c.nested("valve", |c| self.valve.validate(c));
        c.nested("linearised", |c| self.linearised.validate(c));
        c.nested("nonlinear", |c| self.nonlinear.validate(c));
        // The relief valve must crack at or above zero: the pump flow across it at the
        // nominal pressure may not need more than that pressure.
        c.that(
            "nonlinear.relief_gain_m3_per_s_per_pa",
            self.supply.pump_flow_m3_per_s / self.nonlinear.relief_gain_m3_per_s_per_pa
                <= self.supply.pressure_pa,
            self.nonlinear.relief_gain_m3_per_s_per_pa,
            "a gain >= supply.pump_flow_m3_per_s / supply.pressure_pa (cracking pressure >= 0)",
        );
    }
}

/// The linear passive damper.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PassiveDamperParams {
    /// Damping coefficient c [N s/m].
    pub damping_n_s_per_m: f64,
}

impl Validate for PassiveDamperParams {
    fn validate(&self, c: &mut Check) {
        c.non_negative("damping_n_s_per_m", self.damping_n_s_per_m);
    }
}

/// The damper node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DamperParams {
    /// Which damper: `passive`, `mrd` or `fd`.
    pub damper_type: DamperKind,
    /// RK4 sub-steps per exchange step [-].
    pub integration_substeps: u32,
    /// The passive damper.
    pub passive: PassiveDamperParams,
    /// The MRD.
    pub mrd: MrdParams,
    /// The FD.
    pub fd: FdParams,
    /// Unmodelled effects on the drive and the damper (none by default).
    #[serde(default, skip_serializing_if = "DamperEffects::is_empty")]
    pub effects: DamperEffects,
}

impl Validate for DamperParams {
    fn validate(&self, c: &mut Check) {
        c.count_within(
            "integration_substeps",
            self.integration_substeps.into(),
            1,
            10_000,
        );
        c.nested("passive", |c| self.passive.validate(c));
        c.nested("mrd", |c| self.mrd.validate(c));
        c.nested("fd", |c| self.fd.validate(c));
        c.nested("effects", |c| {
            self.effects.validate_for(self.damper_type, c)
        });
        if let Err(e) = crate::damper::DamperModel::new(self) {
            c.that(
                "effects",
                false,
                self.effects.names().join(", "),
                &format!("effects this damper can combine: {e}"),
            );
        }
    }
}

/// Which control law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlLaw {
    /// A constant command (the damper's passive setting).
    Passive,
    /// The crisp variable-structure controller of eq 10.
    Vsc,
    /// The fuzzified VSC of Table 1.
    Fuzzy,
    /// Skyhook (Karnopp): F = c_sky·ẋ1, held to the dissipative side by the damper.
    Skyhook,
    /// Groundhook: F = −c_gnd·ẋ2, held to the dissipative side by the damper.
    Groundhook,
    /// The acceleration-driven damper (ADD, Savaresi et al. 2005): F = c·ẋ with c hard
    /// when ẍ1·ẋ > 0, soft otherwise.
    Add,
    /// The mixed skyhook-ADD law (Savaresi and Spelta 2007): ADD's switching where the
    /// body motion is faster than the crossover frequency, skyhook's where it is slower.
    SkyhookAdd,
}

impl ControlLaw {
    /// Parses `passive`, `vsc` or `fuzzy` (case-insensitive).
    pub fn parse(text: &str) -> Option<ControlLaw> {
        match text.to_ascii_lowercase().as_str() {
            "passive" => Some(ControlLaw::Passive),
            "vsc" => Some(ControlLaw::Vsc),
            "fuzzy" => Some(ControlLaw::Fuzzy),
            "skyhook" => Some(ControlLaw::Skyhook),
            "groundhook" => Some(ControlLaw::Groundhook),
            "add" => Some(ControlLaw::Add),
            "skyhook_add" => Some(ControlLaw::SkyhookAdd),
            _ => None,
        }
    }

    /// The name used in parameter files.
    pub fn as_str(self) -> &'static str {
        match self {
            ControlLaw::Passive => "passive",
            ControlLaw::Vsc => "vsc",
            ControlLaw::Fuzzy => "fuzzy",
            ControlLaw::Skyhook => "skyhook",
            ControlLaw::Groundhook => "groundhook",
            ControlLaw::Add => "add",
            ControlLaw::SkyhookAdd => "skyhook_add",
        }
    }
}

/// The crisp VSC of eq 10 and the controller's calibration of the damper, which turns the
/// force the law asks for into a current or a pressure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VscParams {
    /// Gain δ of eq 10 [-].
    pub gain_delta: f64,
    /// The controller's value of the suspension stiffness k_s in eq 10 [N/m].
    pub suspension_stiffness_n_per_m: f64,
    /// MRD calibration: force at 0 A on the post-yield branch [N] (α0 of the damper).
    pub mrd_force_n_at_0a: f64,
    /// MRD calibration: force per ampere on the post-yield branch [N/A] (α1).
    pub mrd_force_n_per_a: f64,
    /// MRD calibration: viscous coefficient at 0 A [N s/m] (c00).
    pub mrd_viscous_n_s_per_m_at_0a: f64,
    /// MRD calibration: viscous coefficient per ampere [N s/(m A)] (c01).
    pub mrd_viscous_n_s_per_m_per_a: f64,
    /// FD calibration: sliding friction force per pascal of actuator pressure [N/Pa]
    /// (μ·N_pads·A_pad).
    pub fd_force_n_per_pa: f64,
}

impl Validate for VscParams {
    fn validate(&self, c: &mut Check) {
        c.non_negative("gain_delta", self.gain_delta);
        c.positive(
            "suspension_stiffness_n_per_m",
            self.suspension_stiffness_n_per_m,
        );
        c.non_negative("mrd_force_n_at_0a", self.mrd_force_n_at_0a);
        c.positive("mrd_force_n_per_a", self.mrd_force_n_per_a);
        c.non_negative(
            "mrd_viscous_n_s_per_m_at_0a",
            self.mrd_viscous_n_s_per_m_at_0a,
        );
        c.non_negative(
            "mrd_viscous_n_s_per_m_per_a",
            self.mrd_viscous_n_s_per_m_per_a,
        );
        c.positive("fd_force_n_per_pa", self.fd_force_n_per_pa);
    }
}

/// The fuzzified VSC of Table 1 and Fig 9.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FuzzyParams {
    /// Normalisation scale of the suspension deflection x [m]: x/scale = ±1 is fully
    /// `pos` or `neg`.
    pub deflection_scale_m: f64,
    /// Normalisation scale of the deflection rate ẋ [m/s].
    pub velocity_scale_m_per_s: f64,
}

/// The classic semi-active laws set beside the paper's: their damping coefficients. Each
/// law asks for a force; the controller turns it into a current or a pressure with the
/// `vsc` calibration, as it does for eq 10, and commands the least input when the force
/// asked for is not dissipative (F·ẋ < 0), which no semi-active damper can give.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassicParams {
    /// Skyhook: F = c_sky·ẋ1, ẋ1 the body's absolute velocity [N s/m].
    pub skyhook_damping_n_s_per_m: f64,
    /// Groundhook: F = −c_gnd·ẋ2, ẋ2 the wheel's absolute velocity [N s/m].
    pub groundhook_damping_n_s_per_m: f64,
    /// ADD and skyhook-ADD: the damping of the hard state [N s/m].
    pub hard_damping_n_s_per_m: f64,
    /// ADD and skyhook-ADD: the damping of the soft state [N s/m].
    pub soft_damping_n_s_per_m: f64,
    /// Skyhook-ADD: the crossover frequency f_c [Hz]; the law switches as ADD where
    /// |ẍ1| ≥ 2π·f_c·|ẋ1| (body motion faster than f_c) and as skyhook elsewhere
    /// (Savaresi and Spelta's α = 1/(2π·f_c)).
    pub mix_crossover_hz: f64,
}

impl Default for ClassicParams {
    /// Coefficients of the order of a saloon car's passive damper; the Table 2 ladder
    /// optimises them per cell.
    fn default() -> Self {
        ClassicParams {
            skyhook_damping_n_s_per_m: 2500.0,
            groundhook_damping_n_s_per_m: 1500.0,
            hard_damping_n_s_per_m: 4000.0,
            soft_damping_n_s_per_m: 0.0,
            mix_crossover_hz: 2.0,
        }
    }
}

impl Validate for ClassicParams {
    fn validate(&self, c: &mut Check) {
        c.non_negative("skyhook_damping_n_s_per_m", self.skyhook_damping_n_s_per_m);
        c.non_negative(
            "groundhook_damping_n_s_per_m",
            self.groundhook_damping_n_s_per_m,
        );
        c.non_negative("hard_damping_n_s_per_m", self.hard_damping_n_s_per_m);
        c.within(
            "soft_damping_n_s_per_m",
            self.soft_damping_n_s_per_m,
            0.0,
            self.hard_damping_n_s_per_m,
        );
        c.positive("mix_crossover_hz", self.mix_crossover_hz);
    }
}

impl Validate for FuzzyParams {
    fn validate(&self, c: &mut Check) {
        c.positive("deflection_scale_m", self.deflection_scale_m);
        c.positive("velocity_scale_m_per_s", self.velocity_scale_m_per_s);
    }
}

/// The controller node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerParams {
    /// Control law: `passive`, `vsc`, `fuzzy`, or one of the classic semi-active laws
    /// `skyhook`, `groundhook`, `add`, `skyhook_add`.
    pub law: ControlLaw,
    /// The damper being commanded: `mrd` (current), `fd` (pressure) or `passive` (none).
    pub actuator: DamperKind,
    /// Largest current command, BIG of Table 1 for the MRD [A] (paper: 2 A).
    pub max_current_a: f64,
    /// Largest pressure command, BIG for the FD [Pa].
    pub max_pressure_pa: f64,
    /// Current commanded by the passive law [A].
    pub passive_current_a: f64,
    /// Pressure commanded by the passive law [Pa].
    pub passive_pressure_pa: f64,
    /// The crisp VSC.
    pub vsc: VscParams,
    /// The fuzzy VSC.
    pub fuzzy: FuzzyParams,
    /// The classic semi-active laws (optional in a file: the defaults below).
    #[serde(default)]
    pub classic: ClassicParams,
}

impl Validate for ControllerParams {
    fn validate(&self, c: &mut Check) {
        c.positive("max_current_a", self.max_current_a);
        c.positive("max_pressure_pa", self.max_pressure_pa);
        c.within(
            "passive_current_a",
            self.passive_current_a,
            0.0,
            self.max_current_a,
        );
        c.within(
            "passive_pressure_pa",
            self.passive_pressure_pa,
            0.0,
            self.max_pressure_pa,
        );
        c.nested("vsc", |c| self.vsc.validate(c));
        c.nested("fuzzy", |c| self.fuzzy.validate(c));
        c.nested("classic", |c| self.classic.validate(c));
    }
}
