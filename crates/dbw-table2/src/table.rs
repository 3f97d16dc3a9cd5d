//! `damp-by-wire table2`: the paper's Table 2, with its optimisation, side by side with the
//! paper's numbers.
//!
//! For every cell (passive, MRD, FD; 50 and 90 km/h; poor road B and good road A) the
//! parameters that minimise the performance index (by default the combined index of
//! [`Index::Combined`]; `--index comfort` for σ(ẍ1) alone) are found first, as the paper did, on
//! a fixed set of training seeds: the passive damping coefficient (golden-section search
//! on log c), or the fuzzy controller's two normalisation scales (a coarse grid, then
//! Nelder-Mead on their logarithms). The indices are then measured on held-out seeds the
//! optimiser never saw. Vehicle, road and damper parameters are the project's, the same for
//! every cell.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use dbw_ident::optim::{golden_section, nelder_mead};
use dbw_physics::idealised::{Idealisation, run_idealised_on_road};
use dbw_physics::indices::Indices;
use dbw_physics::params::{ControlLaw, DamperKind, RoadKind, node};
use dbw_physics::progress::Progress;
use dbw_physics::runner::{Scenario, SimError, road_samples, run_blocks_on_road};
use dbw_physics::signals::RoadSample;
use serde::{Deserialize, Serialize};

use crate::Table2Error;

type Result<T, E = Table2Error> = std::result::Result<T, E>;

/// The seeds and durations of Table 2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Held-out seeds per cell for the reported indices (Table 2's: 5, seeds 101-105).
    pub seeds: u32,
    /// Training seeds per cell for the optimiser (Table 2's: 3, seeds 1-3).
    pub train_seeds: u32,
    /// Simulated time of each training run [s] (Table 2's: 30 s).
    pub train_duration_s: f64,
    /// Simulated time of each held-out run [s] (Table 2's: 60 s).
    pub duration_s: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            seeds: 5,
            train_seeds: 3,
            train_duration_s: 30.0,
            duration_s: 60.0,
        }
    }
}

/// What to compute, and how.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Seeds and durations.
    pub settings: Settings,
    /// Worker threads (None: the machine's cores).
    pub threads: Option<usize>,
    /// The index minimised.
    pub index: Index,
    /// Also run the ladder ([`crate::ladder`]).
    pub ladder: bool,
    /// The car.
    pub car: Car,
    /// Also sweep the damper's force capacity ([`crate::capacity`]).
    pub capacity: bool,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            settings: Settings::default(),
            threads: None,
            index: Index::Combined,
            ladder: false,
            car: Car::Typical,
            capacity: false,
        }
    }
}

/// What the optimiser minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Index {
    /// The paper's "performance indices": σ(ẍ1)/σ0(ẍ1) + σ(x2 − z0)/σ0(x2 − z0), σ0 of
    /// the reference passive damper of params/damper.yaml on the same road (`combined`).
    Combined,
    /// σ(ẍ1) (`comfort`).
    Comfort,
}

impl Index {
    /// The name the CLI and the JSON use.
    pub fn name(self) -> &'static str {
        match self {
            Index::Combined => "combined",
            Index::Comfort => "comfort",
        }
    }
}

impl std::str::FromStr for Index {
    type Err = String;
    fn from_str(text: &str) -> std::result::Result<Self, String> {
        match text {
            "combined" => Ok(Index::Combined),
            "comfort" => Ok(Index::Comfort),
            other => Err(format!("`{other}`: expected combined or comfort")),
        }
    }
}

/// The systems of Table 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum System {
    /// The optimised linear passive damper.
    Passive,
    /// The MRD with the fuzzy VSC.
    Mrd,
    /// The FD with the fuzzy VSC.
    Fd,
}

impl System {
    /// The name the CLI, the JSON and the file names use.
    pub fn name(self) -> &'static str {
        match self {
            System::Passive => "passive",
            System::Mrd => "mrd",
            System::Fd => "fd",
        }
    }
}

/// The roads of Table 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Road {
    /// Road B.
    Poor,
    /// Road A.
    Good,
}

impl Road {
    /// The name the JSON and the file names use.
    pub fn name(self) -> &'static str {
        match self {
            Road::Poor => "poor",
            Road::Good => "good",
        }
    }
}

/// The paper's Table 2: (system, speed, road) → (σ(ẍ1) m/s², σ(x2−z0) mm).
pub const PAPER: [(System, u32, Road, f64, f64); 12] = [
    (System::Passive, 50, Road::Poor, 1.40, 2.8),
    (System::Passive, 90, Road::Poor, 1.82, 3.5),
    (System::Passive, 50, Road::Good, 0.49, 0.9),
    (System::Passive, 90, Road::Good, 0.60, 1.1),
    (System::Mrd, 50, Road::Poor, 0.69, 2.4),
    (System::Mrd, 90, Road::Poor, 0.73, 3.4),
    (System::Mrd, 50, Road::Good, 0.36, 0.9),
    (System::Mrd, 90, Road::Good, 0.48, 1.1),
    (System::Fd, 50, Road::Poor, 0.65, 3.0),
    (System::Fd, 90, Road::Poor, 0.65, 4.1),
    (System::Fd, 50, Road::Good, 0.38, 0.9),
    (System::Fd, 90, Road::Good, 0.48, 1.1),
];

/// Which law a cell's numbers are of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CellLaw {
    /// The passive damper (no command).
    Passive,
    /// The fuzzy VSC of Table 1 at its optimised scales.
    Fuzzy,
    /// A constant input (current or pressure): it beat the fuzzy VSC on the training seeds.
    ConstantInput,
}

impl CellLaw {
    /// The name the JSON and the CSV use.
    pub fn name(self) -> &'static str {
        match self {
            CellLaw::Passive => "passive",
            CellLaw::Fuzzy => "fuzzy",
            CellLaw::ConstantInput => "constant_input",
        }
    }
}

/// A law's optimum in a cell: its parameters, training index and held-out means.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LawSummary {
    /// The optimised parameters, `node.key` → value.
    pub parameters: Vec<(String, f64)>,
    /// The minimised index, mean over the training seeds.
    pub training_index: f64,
    /// Mean σ(ẍ1) over the held-out seeds [m/s²].
    pub comfort_ms2: f64,
    /// Mean σ(x2 − z0) over the held-out seeds [mm].
    pub road_holding_mm: f64,
    /// The minimised index, mean over the held-out seeds.
    pub index: f64,
}

/// The best constant input of a semi-active cell's damper (optimised as the law is).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConstantInput {
    /// What is held: `controller.passive_current_a` [A] or `controller.passive_pressure_pa` [Pa].
    pub input_key: String,
    /// Its value, in the unit its key names.
    pub input: f64,
    /// The minimised index, mean over the training seeds.
    pub training_index: f64,
    /// Mean σ(ẍ1) over the held-out seeds [m/s²].
    pub comfort_ms2: f64,
    /// Mean σ(x2 − z0) over the held-out seeds [mm].
    pub road_holding_mm: f64,
    /// The minimised index, mean over the held-out seeds.
    pub index: f64,
}

/// One row of the output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// passive, mrd or fd.
    pub system: System,
    /// Speed [km/h].
    pub speed_kmh: u32,
    /// poor or good.
    pub road: Road,
    /// The law the numbers are of.
    pub law: CellLaw,
    /// Mean σ(ẍ1) over the held-out seeds [m/s²].
    pub comfort_ms2: f64,
    /// Mean σ(x2 − z0) [mm].
    pub road_holding_mm: f64,
    /// Standard deviation of σ(ẍ1) over the held-out seeds [m/s²].
    pub comfort_spread_ms2: f64,
    /// Standard deviation of σ(x2 − z0) [mm].
    pub road_holding_spread_mm: f64,
    /// Mean r.m.s. travel [mm].
    pub travel_mm: f64,
    /// Mean drive power [W].
    pub power_w: f64,
    /// Mean ISO 2631-1 Wk-weighted r.m.s. of ẍ1 [m/s²].
    pub comfort_wk_ms2: f64,
    /// Mean ISO 2631-1 vibration dose value over the counted time [m/s^1.75].
    pub vdv_m_s175: f64,
    /// The paper's σ(ẍ1) [m/s²].
    pub paper_comfort_ms2: f64,
    /// The paper's σ(x2 − z0) [mm].
    pub paper_road_holding_mm: f64,
    /// The optimised parameters, name → value.
    pub optimised: Vec<(String, f64)>,
    /// The minimised index at the optimum, mean over the training seeds.
    pub training_index: f64,
    /// The minimised index at the optimum, mean over the held-out seeds.
    pub held_out_index: f64,
    /// Runs the optimiser made.
    pub evaluations: u32,
    /// Of them, runs that failed (diverged) and so counted as no candidate.
    pub failed_runs: u32,
    /// Semi-active cells: the fuzzy VSC's own optimum (also when a constant input won).
    pub fuzzy_vsc: Option<LawSummary>,
    /// Semi-active cells: the damper's best constant input.
    pub best_constant_input: Option<ConstantInput>,
    /// Semi-active cells: whether the reported law's held-out index exceeds the best
    /// constant input's.
    pub worse_than_constant_input: Option<bool>,
}

impl Cell {
    /// Our semi-active/passive ratio of σ(ẍ1), given the passive cell of the same speed
    /// and road.
    fn ratios(&self, passive: &Cell) -> (f64, f64, f64, f64) {
        (
            self.comfort_ms2 / passive.comfort_ms2,
            self.paper_comfort_ms2 / passive.paper_comfort_ms2,
            self.road_holding_mm / passive.road_holding_mm,
            self.paper_road_holding_mm / passive.paper_road_holding_mm,
        )
    }
}

/// The scenario of a cell: the project's parameter files (and the car's), with the
/// system's damper and law, the road and the speed set as `simulate --damper .. --road ..
/// --speed-kmh ..` sets them.
pub fn cell_scenario(car: Car, system: System, speed: u32, road: Road) -> Result<Scenario> {
    let (damper, law) = match system {
        System::Passive => (DamperKind::Passive, ControlLaw::Passive),
        System::Mrd => (DamperKind::Mrd, ControlLaw::Fuzzy),
        System::Fd => (DamperKind::Fd, ControlLaw::Fuzzy),
    };
    let profile = match road {
        Road::Poor => RoadKind::B,
        Road::Good => RoadKind::A,
    };
    let mut files = dbw_physics::params::default_param_files();
    files.extend(car.files());
    let overrides = [
        (node::DAMPER, format!("damper_type:={}", damper.as_str())),
        (node::CONTROLLER, format!("actuator:={}", damper.as_str())),
        (node::CONTROLLER, format!("law:={}", law.as_str())),
        (node::ROAD, format!("profile:={}", profile.as_str())),
        (node::ROAD, format!("speed_kmh:={:?}", f64::from(speed))),
    ];
    Ok(Scenario::load(&files, &overrides)?)
}

/// Which car (and road A) the table runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Car {
    /// The documented typical saloon car of params/quarter_car.yaml and road A of
    /// params/road_generator.yaml.
    Typical,
    /// The car and road A that the paper's passive rows imply: params/cars/calibrated.yaml
    /// (`damp-by-wire calibrate-car --out params/cars` writes it), read after params/.
    Calibrated,
}

impl Car {
    /// The parameter files read after the project's own.
    pub fn files(self) -> Vec<PathBuf> {
        match self {
            Car::Typical => Vec::new(),
            Car::Calibrated => {
                vec![dbw_physics::params::default_params_dir().join(CALIBRATED_CAR_FILE)]
            }
        }
    }

    /// The name the CLI and the JSON use.
    pub fn name(self) -> &'static str {
        match self {
            Car::Typical => "typical",
            Car::Calibrated => "calibrated",
        }
    }
}

impl std::str::FromStr for Car {
    type Err = String;
    fn from_str(text: &str) -> std::result::Result<Self, String> {
        match text {
            "typical" => Ok(Car::Typical),
            "calibrated" => Ok(Car::Calibrated),
            other => Err(format!("`{other}`: expected typical or calibrated")),
        }
    }
}

/// The calibrated car's parameter file, in the project's params/ directory.
pub const CALIBRATED_CAR_FILE: &str = "cars/calibrated.yaml";

/// A parameter the optimiser varies, with its typed setter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Variable {
    /// The passive damper's coefficient [N s/m], searched on its logarithm.
    PassiveDamping,
    /// The fuzzy controller's deflection scale [m], on its logarithm.
    FuzzyDeflectionScale,
    /// The fuzzy controller's velocity scale [m/s], on its logarithm.
    FuzzyVelocityScale,
    /// The MRD's constant current [A] (the passive law), linear on [0, BIG].
    ConstantCurrent,
    /// The FD's constant pressure [Pa] (the passive law), linear on [0, BIG].
    ConstantPressure,
    /// The crisp VSC's gain δ of eq 10 [-], on its logarithm.
    VscGain,
    /// Skyhook's coefficient c_sky [N s/m], on its logarithm.
    SkyhookDamping,
    /// Groundhook's coefficient c_gnd [N s/m], on its logarithm.
    GroundhookDamping,
    /// ADD's and skyhook-ADD's hard damping [N s/m], on its logarithm.
    HardDamping,
}

impl Variable {
    /// The parameter's key, `node.key` as a parameter file spells it.
    fn key(self) -> &'static str {
        match self {
            Variable::PassiveDamping => "damper.passive.damping_n_s_per_m",
            Variable::FuzzyDeflectionScale => "controller.fuzzy.deflection_scale_m",
            Variable::FuzzyVelocityScale => "controller.fuzzy.velocity_scale_m_per_s",
            Variable::ConstantCurrent => "controller.passive_current_a",
            Variable::ConstantPressure => "controller.passive_pressure_pa",
            Variable::VscGain => "controller.vsc.gain_delta",
            Variable::SkyhookDamping => "controller.classic.skyhook_damping_n_s_per_m",
            Variable::GroundhookDamping => "controller.classic.groundhook_damping_n_s_per_m",
            Variable::HardDamping => "controller.classic.hard_damping_n_s_per_m",
        }
    }

    /// Whether the search runs on the logarithm (scales spanning decades) or on the
    /// value itself (an input whose range starts at zero).
    fn logarithmic(self) -> bool {
        !matches!(self, Variable::ConstantCurrent | Variable::ConstantPressure)
    }

    /// The searched range, in the parameter's own unit.
    fn range(self, scenario: &Scenario) -> (f64, f64) {
        match self {
            Variable::PassiveDamping => (300.0, 8000.0),
            Variable::FuzzyDeflectionScale => (5e-4, 0.2),
            Variable::FuzzyVelocityScale => (5e-3, 3.0),
            Variable::ConstantCurrent => (0.0, scenario.controller.max_current_a),
            Variable::ConstantPressure => (0.0, scenario.controller.max_pressure_pa),
            Variable::VscGain => (0.02, 50.0),
            Variable::SkyhookDamping | Variable::GroundhookDamping => (100.0, 30_000.0),
            Variable::HardDamping => (300.0, 60_000.0),
        }
    }

    /// The parameter's value in `scenario`.
    fn get(self, scenario: &Scenario) -> f64 {
        let c = &scenario.controller;
        match self {
            Variable::PassiveDamping => scenario.damper.passive.damping_n_s_per_m,
            Variable::FuzzyDeflectionScale => c.fuzzy.deflection_scale_m,
            Variable::FuzzyVelocityScale => c.fuzzy.velocity_scale_m_per_s,
            Variable::ConstantCurrent => c.passive_current_a,
            Variable::ConstantPressure => c.passive_pressure_pa,
            Variable::VscGain => c.vsc.gain_delta,
            Variable::SkyhookDamping => c.classic.skyhook_damping_n_s_per_m,
            Variable::GroundhookDamping => c.classic.groundhook_damping_n_s_per_m,
            Variable::HardDamping => c.classic.hard_damping_n_s_per_m,
        }
    }

    /// The searched range in search coordinates.
    fn bounds(self, scenario: &Scenario) -> (f64, f64) {
        let (lo, hi) = self.range(scenario);
        if self.logarithmic() {
            (lo.ln(), hi.ln())
        } else {
            (lo, hi)
        }
    }

    /// The parameter's value at search coordinate `u`.
    fn value(self, u: f64) -> f64 {
        if self.logarithmic() { u.exp() } else { u }
    }

    /// Sets the parameter (and, for a constant input, the law that holds it).
    fn set(self, scenario: &mut Scenario, value: f64) {
        match self {
            Variable::PassiveDamping => scenario.damper.passive.damping_n_s_per_m = value,
            Variable::FuzzyDeflectionScale => scenario.controller.fuzzy.deflection_scale_m = value,
            Variable::FuzzyVelocityScale => {
                scenario.controller.fuzzy.velocity_scale_m_per_s = value
            }
            Variable::ConstantCurrent => {
                scenario.controller.law = ControlLaw::Passive;
                scenario.controller.passive_current_a = value;
            }
            Variable::ConstantPressure => {
                scenario.controller.law = ControlLaw::Passive;
                scenario.controller.passive_pressure_pa = value;
            }
            Variable::VscGain => scenario.controller.vsc.gain_delta = value,
            Variable::SkyhookDamping => {
                scenario.controller.classic.skyhook_damping_n_s_per_m = value
            }
            Variable::GroundhookDamping => {
                scenario.controller.classic.groundhook_damping_n_s_per_m = value
            }
            Variable::HardDamping => scenario.controller.classic.hard_damping_n_s_per_m = value,
        }
    }
}

/// The variables of a system's own law.
fn variables(system: System) -> Vec<Variable> {
    match system {
        System::Passive => vec![Variable::PassiveDamping],
        System::Mrd | System::Fd => {
            vec![Variable::FuzzyDeflectionScale, Variable::FuzzyVelocityScale]
        }
    }
}

/// The constant input a semi-active system can always hold instead of its law.
fn constant_input(system: System) -> Option<Variable> {
    match system {
        System::Passive => None,
        System::Mrd => Some(Variable::ConstantCurrent),
        System::Fd => Some(Variable::ConstantPressure),
    }
}

/// The first held-out seed (the training seeds are 1, 2, ...).
pub const HELD_OUT_FIRST_SEED: u64 = 101;

/// A cell's training roads and the reference passive damper's indices on them.
pub(crate) struct Training {
    roads: Vec<(Scenario, Arc<[RoadSample]>)>,
    /// Comfort and road holding of the reference passive damper on each training road.
    reference: Vec<(f64, f64)>,
}

impl Training {
    /// The cell's training roads: seeds 1..=train_seeds of train_duration_s.
    pub(crate) fn of_training_seeds(
        args: &Config,
        base: &Scenario,
        speed: u32,
        road: Road,
    ) -> Result<Training> {
        Self::new(
            args.car,
            base,
            speed,
            road,
            1..=u64::from(args.settings.train_seeds),
            args.settings.train_duration_s,
        )
    }

    /// The cell's held-out roads: seeds from [`HELD_OUT_FIRST_SEED`], of duration_s.
    pub(crate) fn held_out(
        args: &Config,
        base: &Scenario,
        speed: u32,
        road: Road,
    ) -> Result<Training> {
        Self::new(
            args.car,
            base,
            speed,
            road,
            (HELD_OUT_FIRST_SEED..).take(args.settings.seeds as usize),
            args.settings.duration_s,
        )
    }

    pub(crate) fn new(
        car: Car,
        base: &Scenario,
        speed: u32,
        road: Road,
        seeds: impl Iterator<Item = u64>,
        duration_s: f64,
    ) -> Result<Training> {
        let roads: Vec<(Scenario, Arc<[RoadSample]>)> = seeds
            .map(|seed| {
                let mut sc = base.clone();
                sc.road.seed = seed;
                sc.simulation.duration_s = duration_s;
                let road = road_samples(&sc);
                (sc, road)
            })
            .collect();
        // The reference passive damper (params/damper.yaml) on the same roads.
        let reference_base = cell_scenario(car, System::Passive, speed, road)?;
        let mut reference = Vec::new();
        for (sc, road) in &roads {
            let mut r = reference_base.clone();
            r.road = sc.road.clone();
            r.simulation = sc.simulation.clone();
            let ix = run_blocks_on_road(&r, road.clone(), |_| {})
                .map_err(|source| Table2Error::Run {
                    what: format!("the reference passive damper on road seed {}", sc.road.seed),
                    source: Box::new(source),
                })?
                .indices;
            reference.push((ix.comfort_ms2, ix.road_holding_mm));
        }
        Ok(Training { roads, reference })
    }
}

/// The minimised index of one run, given the reference damper's comfort and road holding
/// on the same road.
fn index_of(index: Index, ix: &Indices, (c0, h0): (f64, f64)) -> f64 {
    match index {
        Index::Comfort => ix.comfort_ms2,
        Index::Combined => ix.comfort_ms2 / c0 + ix.road_holding_mm / h0,
    }
}

/// What runs one setting on one road: the blocks of the graph, or the road, car and
/// controller with an idealised actuator in place of the damper block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Runner {
    /// The in-process runner's blocks, as the graph runs them.
    Blocks,
    /// An idealised actuator ([`dbw_physics::idealised`]).
    Idealised(Idealisation),
}

impl Runner {
    // The runner's own error, which carries parameter provenance (see params::loader).
    #[allow(clippy::result_large_err)]
    fn run(self, sc: &Scenario, road: Arc<[RoadSample]>) -> Result<Indices, SimError> {
        match self {
            Runner::Blocks => run_blocks_on_road(sc, road, |_| {}).map(|s| s.indices),
            Runner::Idealised(stage) => run_idealised_on_road(sc, road, stage).map(|s| s.indices),
        }
    }
}

/// One search of a cell: a law's variables on the cell's training roads.
pub(crate) struct Search<'a> {
    cell: String,
    training: &'a Training,
    /// The law's scenario; each run takes its road and duration from the training road.
    base: Scenario,
    runner: Runner,
    /// Golden-section iterations of a one-variable search on a logarithm.
    golden_iterations: u32,
    keys: Vec<Variable>,
    evaluations: u32,
    index: Index,
    /// Runs that failed (a diverging setting), with the first one's error.
    failed: u32,
    first_failure: Option<String>,
}

impl<'a> Search<'a> {
    pub(crate) fn new(
        cell: String,
        training: &'a Training,
        base: Scenario,
        keys: Vec<Variable>,
        index: Index,
    ) -> Search<'a> {
        Search {
            cell,
            training,
            base,
            runner: Runner::Blocks,
            golden_iterations: 18,
            keys,
            evaluations: 0,
            index,
            failed: 0,
            first_failure: None,
        }
    }

    /// Runs made so far.
    pub(crate) fn evaluations(&self) -> u32 {
        self.evaluations
    }

    /// Of them, runs that failed.
    pub(crate) fn failed(&self) -> u32 {
        self.failed
    }

    /// The same search run by `runner`.
    pub(crate) fn with_runner(mut self, runner: Runner) -> Self {
        self.runner = runner;
        self
    }

    /// The same search with `n` golden-section iterations (18 by default: c to 0.03 % on
    /// [300, 8000] N s/m).
    pub(crate) fn with_golden_iterations(mut self, n: u32) -> Self {
        self.golden_iterations = n;
        self
    }

    /// The law's scenario on the road (and for the duration) of `road`.
    fn on(&self, road: &Scenario) -> Scenario {
        let mut sc = self.base.clone();
        sc.road = road.road.clone();
        sc.simulation = road.simulation.clone();
        sc
    }

    /// The scenario at search coordinates `u`.
    fn at(&self, base: &Scenario, u: &[f64]) -> Scenario {
        let mut sc = base.clone();
        for (v, x) in self.keys.iter().zip(u) {
            v.set(&mut sc, v.value(*x));
        }
        sc
    }

    /// Mean training index at the search point `u`; a setting whose run fails (diverges)
    /// is no candidate (infinite cost), and is counted.
    fn cost(&mut self, u: &[f64]) -> f64 {
        let mut total = 0.0;
        for ((sc, road), reference) in self.training.roads.iter().zip(&self.training.reference) {
            let sc = self.at(&self.on(sc), u);
            self.evaluations += 1;
            total += match self.runner.run(&sc, road.clone()) {
                Ok(ix) => index_of(self.index, &ix, *reference),
                Err(e) => {
                    self.failed += 1;
                    if self.first_failure.is_none() {
                        let at: Vec<String> = self
                            .keys
                            .iter()
                            .zip(u)
                            .map(|(v, x)| format!("{} = {:.4e}", v.key(), v.value(*x)))
                            .collect();
                        let message = format!("{} at {}: {e:#}", self.cell, at.join(", "));
                        eprintln!(
                            "damp-by-wire: warning: table2: a training run failed, {message}"
                        );
                        self.first_failure = Some(message);
                    }
                    f64::INFINITY
                }
            };
        }
        total / self.training.roads.len() as f64
    }

    fn bounds(&self) -> Vec<(f64, f64)> {
        self.keys.iter().map(|v| v.bounds(&self.base)).collect()
    }

    /// The parameters at `u`, key → value.
    fn named(&self, u: &[f64]) -> Vec<(String, f64)> {
        self.keys
            .iter()
            .zip(u)
            .map(|(v, x)| (v.key().to_string(), v.value(*x)))
            .collect()
    }

    /// Runs the search: golden section for one variable (on a coarse grid first when its
    /// range starts at zero, where the index need not be unimodal), a coarse grid then
    /// Nelder-Mead for two. Returns the optimum and its training index.
    pub(crate) fn optimise(&mut self) -> Result<(Vec<f64>, f64)> {
        let bounds = self.bounds();
        // The law's nominal point (the scenario as loaded) must run: a failure there is
        // the model's, not the optimiser's, and stops the table.
        let nominal: Vec<f64> = self
            .keys
            .iter()
            .map(|v| {
                let x = v.get(&self.base);
                if v.logarithmic() { x.ln() } else { x }
            })
            .collect();
        let nominal_cost = self.cost(&nominal);
        if !nominal_cost.is_finite() {
            return Err(Table2Error::NominalFails {
                cell: self.cell.clone(),
                failure: self.first_failure.clone().unwrap_or_default(),
            });
        }
        let mut best = (nominal, nominal_cost);
        let found = if bounds.len() == 1 {
            let (lo, hi) = bounds[0];
            if self.keys[0].logarithmic() {
                let n = self.golden_iterations;
                let (u, f) = golden_section(|u| self.cost(&[u]), lo, hi, n);
                (vec![u], f)
            } else {
                // A grid of nine inputs, then golden section between the best one's
                // neighbours.
                let n = 8;
                let step = (hi - lo) / f64::from(n);
                let mut grid = (lo, f64::INFINITY);
                for i in 0..=n {
                    let u = lo + step * f64::from(i);
                    let f = self.cost(&[u]);
                    if f < grid.1 {
                        grid = (u, f);
                    }
                }
                let (a, b) = ((grid.0 - step).max(lo), (grid.0 + step).min(hi));
                let (u, f) = golden_section(|u| self.cost(&[u]), a, b, 12);
                if f < grid.1 {
                    (vec![u], f)
                } else {
                    (vec![grid.0], grid.1)
                }
            }
        } else {
            // A coarse grid finds the basin; Nelder-Mead refines it.
            let mut start = (vec![0.0; bounds.len()], f64::INFINITY);
            let grid = 5;
            for i in 0..grid {
                for j in 0..grid {
                    let u = vec![
                        bounds[0].0 + (bounds[0].1 - bounds[0].0) * (i as f64 + 0.5) / grid as f64,
                        bounds[1].0 + (bounds[1].1 - bounds[1].0) * (j as f64 + 0.5) / grid as f64,
                    ];
                    let f = self.cost(&u);
                    if f < start.1 {
                        start = (u, f);
                    }
                }
            }
            nelder_mead(|u| self.cost(u), &start.0, 0.6, &bounds, 24)
        };
        if found.1 < best.1 {
            best = found;
        }
        Ok(best)
    }
}

/// A law's optimum measured on the held-out seeds.
pub(crate) struct Measured {
    optimum: Scenario,
    pub(crate) parameters: Vec<(String, f64)>,
    pub(crate) training_index: f64,
    runs: Vec<Indices>,
    /// The minimised index on each held-out road.
    held_out_index: Vec<f64>,
}

impl Measured {
    pub(crate) fn mean_index(&self) -> f64 {
        mean(&self.held_out_index)
    }
    pub(crate) fn mean(&self, f: fn(&Indices) -> f64) -> f64 {
        mean(&self.runs.iter().map(f).collect::<Vec<_>>())
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Optimises one law of a cell on the training roads and measures its optimum on the
/// held-out roads.
pub(crate) fn optimise_and_measure(
    index: Index,
    search: &mut Search,
    held_out: &Training,
) -> Result<Measured> {
    let (u, training_index) = search.optimise()?;
    let optimum = search.at(&search.base, &u);
    let mut runs = Vec::new();
    let mut held_out_index = Vec::new();
    for ((sc, road), reference) in held_out.roads.iter().zip(&held_out.reference) {
        let sc = search.at(&search.on(sc), &u);
        let ix = search
            .runner
            .run(&sc, road.clone())
            .map_err(|source| Table2Error::Run {
                what: format!(
                    "{}: the held-out run of road seed {}",
                    search.cell, sc.road.seed
                ),
                source: Box::new(source),
            })?;
        held_out_index.push(index_of(index, &ix, *reference));
        runs.push(ix);
    }
    Ok(Measured {
        optimum,
        parameters: search.named(&u),
        training_index,
        runs,
        held_out_index,
    })
}

/// Optimises one cell and measures it on the held-out seeds: the system's own law and, for
/// a semi-active damper, the best constant input it could hold instead; the cell reports
/// the better of the two on the training seeds.
fn run_cell(args: &Config, system: System, speed: u32, road: Road) -> Result<(Cell, Scenario)> {
    let base = cell_scenario(args.car, system, speed, road)?;
    run_cell_on(args, system, speed, road, base)
}

/// [`run_cell`] on a base scenario of the caller's (a resized damper, say): the passive
/// reference and the roads are the cell's own.
pub(crate) fn run_cell_on(
    args: &Config,
    system: System,
    speed: u32,
    road: Road,
    base: Scenario,
) -> Result<(Cell, Scenario)> {
    let name = format!("{system:?} {speed} km/h {road:?} road").to_lowercase();
    let training = Training::of_training_seeds(args, &base, speed, road)?;
    let held_out = Training::held_out(args, &base, speed, road)?;
    let mut own = Search::new(
        name.clone(),
        &training,
        base.clone(),
        variables(system),
        args.index,
    );
    let law = optimise_and_measure(args.index, &mut own, &held_out)?;
    let (mut evaluations, mut failed) = (own.evaluations, own.failed);
    let constant = match constant_input(system) {
        Some(v) => {
            let mut search =
                Search::new(name.clone(), &training, base.clone(), vec![v], args.index);
            let m = optimise_and_measure(args.index, &mut search, &held_out)?;
            evaluations += search.evaluations;
            failed += search.failed;
            Some((v, m))
        }
        None => None,
    };
    let holds_constant = constant
        .as_ref()
        .is_some_and(|(_, c)| c.training_index < law.training_index);
    let chosen = match &constant {
        Some((_, c)) if holds_constant => c,
        _ => &law,
    };
    let stat = |f: fn(&Indices) -> f64| {
        let v: Vec<f64> = chosen.runs.iter().map(f).collect();
        let m = mean(&v);
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len().max(2) - 1) as f64;
        (m, var.sqrt())
    };
    let (comfort, comfort_sd) = stat(|i| i.comfort_ms2);
    let (holding, holding_sd) = stat(|i| i.road_holding_mm);
    let paper = PAPER
        .iter()
        .find(|p| p.0 == system && p.1 == speed && p.2 == road)
        .ok_or_else(|| {
            Table2Error::Missing(format!("the paper's {system:?} cell at {speed} km/h"))
        })?;
    let summary = |m: &Measured| LawSummary {
        parameters: m.parameters.clone(),
        training_index: m.training_index,
        comfort_ms2: m.mean(|i| i.comfort_ms2),
        road_holding_mm: m.mean(|i| i.road_holding_mm),
        index: m.mean_index(),
    };
    let best_constant_input = constant.as_ref().map(|(v, m)| ConstantInput {
        input_key: v.key().to_string(),
        input: m.parameters[0].1,
        training_index: m.training_index,
        comfort_ms2: m.mean(|i| i.comfort_ms2),
        road_holding_mm: m.mean(|i| i.road_holding_mm),
        index: m.mean_index(),
    });
    let mut optimum = chosen.optimum.clone();
    optimum.simulation.duration_s = args.settings.duration_s;
    Ok((
        Cell {
            system,
            speed_kmh: speed,
            road,
            law: match system {
                System::Passive => CellLaw::Passive,
                _ if holds_constant => CellLaw::ConstantInput,
                _ => CellLaw::Fuzzy,
            },
            comfort_ms2: comfort,
            road_holding_mm: holding,
            comfort_spread_ms2: comfort_sd,
            road_holding_spread_mm: holding_sd,
            travel_mm: chosen.mean(|i| i.travel_mm),
            power_w: chosen.mean(|i| i.power_w),
            comfort_wk_ms2: chosen.mean(|i| i.comfort_wk_ms2),
            vdv_m_s175: chosen.mean(|i| i.vdv_m_s175),
            paper_comfort_ms2: paper.3,
            paper_road_holding_mm: paper.4,
            optimised: chosen.parameters.clone(),
            training_index: chosen.training_index,
            held_out_index: chosen.mean_index(),
            evaluations,
            failed_runs: failed,
            fuzzy_vsc: (system != System::Passive).then(|| summary(&law)),
            worse_than_constant_input: best_constant_input
                .as_ref()
                .map(|c| chosen.mean_index() > c.index),
            best_constant_input,
        },
        optimum,
    ))
}

/// What `table2` found, with how it was found.
#[derive(Debug, Clone, Serialize)]
pub struct Table2 {
    /// The cells, in the order of [`PAPER`].
    pub cells: Vec<Cell>,
    /// The car the table ran on.
    pub car: Car,
    /// The index minimised.
    pub minimised: String,
    /// Training seeds.
    pub training_seeds: Vec<u64>,
    /// Held-out seeds.
    pub held_out_seeds: Vec<u64>,
    /// Training run length [s].
    pub training_duration_s: f64,
    /// Held-out run length [s].
    pub duration_s: f64,
    /// The checks of the issue, each with its verdict.
    pub checks: Vec<Check>,
    /// Wall time [s].
    pub wall_s: f64,
    /// Simulated seconds in all (the table's; the ladder's wall time is its own).
    pub simulated_s: f64,
    /// The ladder, with `--ladder`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ladder: Option<crate::ladder::Ladder>,
    /// The capacity sweep, with `--capacity`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub capacity: Option<crate::capacity::Sweep>,
}

/// One requirement and whether it holds.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    /// What is required.
    pub requirement: String,
    /// What we have.
    pub measured: String,
    /// Whether it holds.
    pub holds: bool,
}

/// Where a worker leaves one cell's result.
type CellSlot = std::sync::Mutex<Option<Result<(Cell, Scenario)>>>;

/// Where a worker leaves one ladder row's result.
type RowSlot = std::sync::Mutex<Option<Result<crate::ladder::Found>>>;

/// Runs every cell (on `threads` threads) and returns the table with the optimised
/// scenario of each cell.
pub fn compute(args: &Config, progress: &dyn Progress) -> Result<(Table2, Vec<Scenario>)> {
    let started = std::time::Instant::now();
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()))
        .max(1);
    // The ladder's rows run on the same workers after the cells (the longest jobs first),
    // so that no worker idles while another finishes a cell.
    let work = if args.ladder {
        Some(crate::ladder::Work::new(args)?)
    } else {
        None
    };
    let rows = work.as_ref().map_or(0, |w| w.len());
    let next = AtomicUsize::new(0);
    let results: Vec<CellSlot> = PAPER.iter().map(|_| std::sync::Mutex::new(None)).collect();
    let row_results: Vec<RowSlot> = (0..rows).map(|_| std::sync::Mutex::new(None)).collect();
    let bar = progress;
    bar.stage(
        if args.ladder {
            "Table 2 and its ladder: optimising each cell and row, then its held-out seeds"
        } else {
            "Table 2: optimising each cell, then its held-out seeds"
        },
        (PAPER.len() + rows) as u64,
    );
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if let Some(&(system, speed, road, _, _)) = PAPER.get(i) {
                        let r = run_cell(args, system, speed, road);
                        bar.advance(1);
                        if let Ok(mut slot) = results[i].lock() {
                            *slot = Some(r);
                        }
                    } else if let (Some(w), Some(slot)) = (&work, row_results.get(i - PAPER.len()))
                    {
                        let r = w.run(args, i - PAPER.len());
                        bar.advance(1);
                        if let Ok(mut slot) = slot.lock() {
                            *slot = Some(r);
                        }
                    } else {
                        break;
                    }
                }
            });
        }
    });
    let mut cells = Vec::new();
    let mut scenarios = Vec::new();
    for slot in results {
        let (cell, sc) = slot
            .into_inner()
            .ok()
            .flatten()
            .ok_or_else(|| Table2Error::Missing("a cell was not computed".into()))??;
        cells.push(cell);
        scenarios.push(sc);
    }
    let mut found = Vec::new();
    for slot in row_results {
        found.push(
            slot.into_inner()
                .ok()
                .flatten()
                .ok_or_else(|| Table2Error::Missing("a ladder row was not computed".into()))??,
        );
    }
    let mut table = assemble(args, cells, started.elapsed().as_secs_f64());
    if let Some(w) = &work {
        table.ladder = Some(crate::ladder::assemble(
            args,
            &table,
            w,
            &found,
            started.elapsed().as_secs_f64(),
        )?);
    }
    if args.capacity {
        table.capacity = Some(crate::capacity::compute(args, &table, progress)?);
    }
    Ok((table, scenarios))
}

/// The table of `cells` (in the order of [`PAPER`]) computed with `args`: the counts, the
/// checks of the issue, `wall_s` as given; no ladder and no capacity sweep.
pub fn assemble(args: &Config, cells: Vec<Cell>, wall_s: f64) -> Table2 {
    let evaluations: u32 = cells.iter().map(|c| c.evaluations).sum();
    // Training runs, then per cell the held-out runs of each law searched and of the
    // reference damper (training and held-out roads).
    let laws: u32 = cells
        .iter()
        .map(|c| {
            if c.best_constant_input.is_some() {
                2
            } else {
                1
            }
        })
        .sum();
    let simulated_s = f64::from(evaluations) * args.settings.train_duration_s
        + f64::from(laws + cells.len() as u32)
            * f64::from(args.settings.seeds)
            * args.settings.duration_s
        + cells.len() as f64
            * f64::from(args.settings.train_seeds)
            * args.settings.train_duration_s;
    let checks = checks(&cells);
    Table2 {
            car: args.car,
            minimised: match args.index {
                Index::Comfort => "comfort sigma(x1'') [m/s^2], the mean over the training seeds".into(),
                Index::Combined => "sigma(x1'')/sigma0(x1'') + sigma(x2-z0)/sigma0(x2-z0), sigma0 of the reference passive damper (params/damper.yaml) on the same road, the mean over the training seeds: the paper minimised 'the performance indices' for every system without saying how it combined them".into(),
            },
            training_seeds: (1..=u64::from(args.settings.train_seeds)).collect(),
            held_out_seeds: (HELD_OUT_FIRST_SEED..HELD_OUT_FIRST_SEED + u64::from(args.settings.seeds)).collect(),
            training_duration_s: args.settings.train_duration_s,
            duration_s: args.settings.duration_s,
            checks,
            wall_s,
            simulated_s,
            cells,
            ladder: None,
            capacity: None,
    }
}

/// Computes cell `index` of [`PAPER`] alone (what one array task of a cluster runs), with
/// the optimised scenario.
pub fn compute_cell(args: &Config, index: usize) -> Result<(Cell, Scenario)> {
    let &(system, speed, road, _, _) = PAPER.get(index).ok_or_else(|| {
        Table2Error::Missing(format!(
            "cell {index}: Table 2 has {} cells (0 to {})",
            PAPER.len(),
            PAPER.len() - 1
        ))
    })?;
    run_cell(args, system, speed, road)
}

/// The parameter file of a cell's optimum (read after params/): what `table2 --out`
/// writes beside the table for each cell.
pub fn parameter_file(c: &Cell, sc: &Scenario) -> String {
    let head = "# Table 2 cell: the optimised parameters (read after params/).\n";
    let body = match c.law {
        CellLaw::Passive => format!(
            "damper:\n  ros__parameters:\n    passive:\n      damping_n_s_per_m: {:?}\n",
            sc.damper.passive.damping_n_s_per_m
        ),
        CellLaw::Fuzzy => format!(
            "controller:\n  ros__parameters:\n    fuzzy:\n      deflection_scale_m: {:?}\n      velocity_scale_m_per_s: {:?}\n",
            sc.controller.fuzzy.deflection_scale_m, sc.controller.fuzzy.velocity_scale_m_per_s
        ),
        CellLaw::ConstantInput => format!(
            "# A constant input beat the fuzzy VSC on the training seeds: the controller holds it.\n# Run it with --controller passive: --damper alone implies the fuzzy law, over this file.\ncontroller:\n  ros__parameters:\n    law: passive\n    passive_current_a: {:?}\n    passive_pressure_pa: {:?}\n",
            sc.controller.passive_current_a, sc.controller.passive_pressure_pa
        ),
    };
    format!("{head}{body}")
}

/// What a table is, for its cells computed apart: the settings every cell shares.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableSettings {
    /// The car.
    pub car: Car,
    /// The index minimised.
    pub index: Index,
    /// Seeds and durations.
    pub settings: Settings,
}

impl TableSettings {
    /// The settings of `args`.
    pub fn of(args: &Config) -> Self {
        TableSettings {
            car: args.car,
            index: args.index,
            settings: args.settings.clone(),
        }
    }

    /// The config that computes a table of these settings (no ladder, no sweep).
    pub fn config(&self) -> Config {
        Config {
            settings: self.settings.clone(),
            car: self.car,
            index: self.index,
            ..Config::default()
        }
    }
}

/// One cell as an array task writes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellTask {
    /// The table it is a cell of.
    pub table: TableSettings,
    /// Its place in [`PAPER`].
    pub index: usize,
    /// The cell.
    pub cell: Cell,
    /// Its parameter file ([`parameter_file`]).
    pub parameter_file: String,
    /// The task's wall time [s].
    pub wall_s: f64,
}

/// The cells of one table from its array tasks' results, in the order of [`PAPER`]; an
/// error naming what is wrong unless they are every cell of one table, once each.
pub fn collect_cells(tasks: Vec<CellTask>) -> Result<(TableSettings, Vec<CellTask>)> {
    let Some(first) = tasks.first() else {
        return Err(Table2Error::Missing("no cell result".into()));
    };
    let table = first.table.clone();
    let mut slots: Vec<Option<CellTask>> = vec![None; PAPER.len()];
    for t in tasks {
        if t.table != table {
            return Err(Table2Error::Missing(format!(
                "cell {} belongs to another table ({:?}) than the first result's ({table:?})",
                t.index, t.table
            )));
        }
        let &(system, speed, road, _, _) = PAPER.get(t.index).ok_or_else(|| {
            Table2Error::Missing(format!(
                "cell {} lies outside Table 2's {} cells",
                t.index,
                PAPER.len()
            ))
        })?;
        if (t.cell.system, t.cell.speed_kmh, t.cell.road) != (system, speed, road) {
            return Err(Table2Error::Missing(format!(
                "cell {} holds {:?} {} km/h {:?}, not Table 2's {system:?} {speed} km/h {road:?}",
                t.index, t.cell.system, t.cell.speed_kmh, t.cell.road
            )));
        }
        let i = t.index;
        if slots[i].replace(t).is_some() {
            return Err(Table2Error::Missing(format!("cell {i} has two results")));
        }
    }
    let missing: Vec<String> = (0..PAPER.len())
        .filter(|&i| slots[i].is_none())
        .map(|i| i.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(Table2Error::Missing(format!(
            "{} of {} cells have no result (cells {})",
            missing.len(),
            PAPER.len(),
            missing.join(", ")
        )));
    }
    Ok((table, slots.into_iter().flatten().collect()))
}

fn find(cells: &[Cell], system: System, speed: u32, road: Road) -> Option<&Cell> {
    cells
        .iter()
        .find(|c| c.system == system && c.speed_kmh == speed && c.road == road)
}

/// The requirements of the issue, checked on the held-out seeds.
fn checks(cells: &[Cell]) -> Vec<Check> {
    let mut out = Vec::new();
    for c in cells.iter().filter(|c| c.system == System::Passive) {
        let (ec, eh) = (
            c.comfort_ms2 / c.paper_comfort_ms2 - 1.0,
            c.road_holding_mm / c.paper_road_holding_mm - 1.0,
        );
        out.push(Check {
            requirement: format!(
                "passive, {} km/h, {:?} road: within 15 % of the paper",
                c.speed_kmh, c.road
            ),
            measured: format!(
                "comfort {:+.1} %, road holding {:+.1} %",
                100.0 * ec,
                100.0 * eh
            ),
            holds: ec.abs() <= 0.15 && eh.abs() <= 0.15,
        });
    }
    for c in cells.iter().filter(|c| c.system != System::Passive) {
        let Some(p) = find(cells, System::Passive, c.speed_kmh, c.road) else {
            continue;
        };
        let (ours, paper, ours_h, paper_h) = c.ratios(p);
        out.push(Check {
            requirement: format!(
                "{:?}, {} km/h, {:?} road: comfort ratio within 0.10 and road-holding ratio within 0.15 of the paper's",
                c.system, c.speed_kmh, c.road
            ),
            measured: format!(
                "comfort ratio {ours:.2} (paper {paper:.2}), road-holding ratio {ours_h:.2} (paper {paper_h:.2})"
            ),
            holds: (ours - paper).abs() <= 0.10 && (ours_h - paper_h).abs() <= 0.15,
        });
    }
    for c in cells {
        if let (Some(worse), Some(k)) = (c.worse_than_constant_input, &c.best_constant_input) {
            out.push(Check {
                requirement: format!(
                    "{:?}, {} km/h, {:?} road: no worse than its best constant input (held-out index)",
                    c.system, c.speed_kmh, c.road
                ),
                measured: format!(
                    "{} {:.3}, constant {} = {:.4}: {:.3}",
                    c.law.name(),
                    c.held_out_index,
                    k.input_key.rsplit('.').next().unwrap_or(&k.input_key),
                    k.input,
                    k.index
                ),
                holds: !worse,
            });
        }
    }
    for speed in [50, 90] {
        for system in [System::Mrd, System::Fd] {
            if let (Some(c), Some(p)) = (
                find(cells, system, speed, Road::Poor),
                find(cells, System::Passive, speed, Road::Poor),
            ) {
                let r = c.comfort_ms2 / p.comfort_ms2;
                out.push(Check {
                    requirement: format!(
                        "{system:?} about halves the comfort index on the poor road at {speed} km/h (ratio 0.4-0.6)"
                    ),
                    measured: format!("ratio {r:.2}"),
                    holds: (0.4..=0.6).contains(&r),
                });
            }
        }
        if let (Some(m), Some(f)) = (
            find(cells, System::Mrd, speed, Road::Poor),
            find(cells, System::Fd, speed, Road::Poor),
        ) {
            out.push(Check {
                requirement: format!(
                    "the MRD's road holding is better than the FD's (poor road, {speed} km/h)"
                ),
                measured: format!(
                    "MRD {:.2} mm, FD {:.2} mm",
                    m.road_holding_mm, f.road_holding_mm
                ),
                holds: m.road_holding_mm < f.road_holding_mm,
            });
        }
    }
    out
}

/// The table in the paper's layout, each cell with the paper's value beside ours.
pub fn render(t: &Table2) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "Table 2{}: ours (held-out seeds: mean ± s.d.) [paper]; semi-active/passive ratio ours [paper]\n",
        match t.car {
            Car::Typical => String::new(),
            car => format!(" on the {} car", car.name()),
        }
    ));
    s.push_str(&format!(
        "{:<8} {:>26} {:>23} {:>26} {:>23}\n",
        "speed",
        "poor: sigma(x1'') m/s^2",
        "sigma(x2-z0) mm",
        "good: sigma(x1'') m/s^2",
        "sigma(x2-z0) mm"
    ));
    for (system, title) in [
        (System::Passive, "Passive damper"),
        (System::Mrd, "Semi-active MRD (fuzzy VSC)"),
        (System::Fd, "Semi-active FD (fuzzy VSC)"),
    ] {
        s.push_str(&format!("{title}\n"));
        for speed in [50, 90] {
            let mut line = format!("{speed:<8}");
            let mut ratios = format!("{:<8}", "  ratio");
            for road in [Road::Poor, Road::Good] {
                if let Some(c) = find(&t.cells, system, speed, road) {
                    line.push_str(&format!(
                        // Every group as wide as its header, the paper's value in brackets
                        // at the same place in every row (the ratio rows too).
                        " {:>13}±{:<4.2} [{:>4.2}] {:>10.2}±{:<4.2} [{:>4.1}]",
                        format!(
                            "{}{:.2}",
                            if c.law == CellLaw::ConstantInput {
                                "*"
                            } else {
                                ""
                            },
                            c.comfort_ms2
                        ),
                        c.comfort_spread_ms2,
                        c.paper_comfort_ms2,
                        c.road_holding_mm,
                        c.road_holding_spread_mm,
                        c.paper_road_holding_mm
                    ));
                    if let Some(p) = find(&t.cells, System::Passive, speed, road)
                        && system != System::Passive
                    {
                        let (a, b, ch, dh) = c.ratios(p);
                        ratios.push_str(&format!(
                            " {:>13.2}{:5} [{:>4.2}] {:>10.2}{:5} [{:>4.2}]",
                            a, "", b, ch, "", dh
                        ));
                    }
                }
            }
            s.push_str(&line);
            s.push('\n');
            if system != System::Passive {
                s.push_str(&ratios);
                s.push('\n');
            }
        }
    }
    if t.cells.iter().any(|c| c.law == CellLaw::ConstantInput) {
        s.push_str("* the damper holds its best constant input there: it beat the fuzzy VSC on the training seeds\n");
    }
    s.push_str(&format!("\nindex minimised: {}\noptimised:\n", t.minimised));
    for c in &t.cells {
        s.push_str(&format!(
            "  {:<8} {} km/h {:<5} {} {}; training index {:.3} after {} runs{}; travel {:.1} mm; drive power {:.1} W; ISO 2631-1 a_w {:.3} m/s^2, VDV {:.2} m/s^1.75\n",
            c.system.name(),
            c.speed_kmh,
            c.road.name(),
            c.law.name(),
            c.optimised
                .iter()
                .map(|(k, v)| format!("{} = {:.4}", k.rsplit('.').next().unwrap_or(k), v))
                .collect::<Vec<_>>()
                .join(", "),
            c.training_index,
            c.evaluations,
            if c.failed_runs > 0 {
                format!(" ({} failed)", c.failed_runs)
            } else {
                String::new()
            },
            c.travel_mm,
            c.power_w,
            c.comfort_wk_ms2,
            c.vdv_m_s175
        ));
        if let (Some(f), Some(k)) = (&c.fuzzy_vsc, &c.best_constant_input) {
            s.push_str(&format!(
                "           fuzzy VSC: training index {:.3}, held out {:.3} (comfort {:.3} m/s^2, road holding {:.2} mm); best constant input {} = {:.4}: training {:.3}, held out {:.3} (comfort {:.3} m/s^2, road holding {:.2} mm)\n",
                f.training_index,
                f.index,
                f.comfort_ms2,
                f.road_holding_mm,
                k.input_key.rsplit('.').next().unwrap_or(&k.input_key),
                k.input,
                k.training_index,
                k.index,
                k.comfort_ms2,
                k.road_holding_mm
            ));
        }
    }
    s.push_str("\nchecks:\n");
    for c in &t.checks {
        s.push_str(&format!(
            "  [{}] {}: {}\n",
            if c.holds { "holds" } else { "FAILS" },
            c.requirement,
            c.measured
        ));
    }
    s.push_str(&format!(
        "\n{:.0} s simulated in {:.1} s wall; training seeds {:?} ({} s runs), held-out seeds {:?} ({} s runs)\n",
        t.simulated_s, t.wall_s, t.training_seeds, t.training_duration_s, t.held_out_seeds, t.duration_s
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 11, part 3: a semi-active damper can always hold a constant input, so no cell
    /// may report a law worse than that on the seeds it was optimised on; the scenario and
    /// the flags must say which law the numbers are of.
    #[test]
    fn no_semi_active_cell_is_worse_than_its_best_constant_input_on_the_training_seeds() {
        let args = Config {
            settings: Settings {
                seeds: 1,
                train_seeds: 1,
                train_duration_s: 5.0,
                duration_s: 5.0,
            },
            ..Config::default()
        };
        let (t, scenarios) =
            compute(&args, &dbw_physics::progress::Quiet).expect("the short table runs");
        assert_eq!(t.cells.len(), PAPER.len());
        for (c, sc) in t.cells.iter().zip(&scenarios) {
            if c.system == System::Passive {
                assert_eq!(c.law, CellLaw::Passive);
                assert!(c.best_constant_input.is_none() && c.fuzzy_vsc.is_none());
                assert!(c.worse_than_constant_input.is_none());
                continue;
            }
            let k = c.best_constant_input.as_ref().expect("a constant input");
            let f = c.fuzzy_vsc.as_ref().expect("the fuzzy VSC's optimum");
            let label = format!("{:?} {} {:?}", c.system, c.speed_kmh, c.road);
            assert!(c.training_index <= k.training_index, "{label}: {c:?}");
            assert!(c.training_index <= f.training_index, "{label}: {c:?}");
            assert_eq!(
                c.law == CellLaw::ConstantInput,
                k.training_index < f.training_index,
                "{label}"
            );
            let (key, max) = match c.system {
                System::Mrd => ("controller.passive_current_a", sc.controller.max_current_a),
                _ => (
                    "controller.passive_pressure_pa",
                    sc.controller.max_pressure_pa,
                ),
            };
            assert_eq!(k.input_key, key);
            assert!((0.0..=max).contains(&k.input), "{label}: {k:?}");
            match c.law {
                CellLaw::ConstantInput => {
                    assert_eq!(sc.controller.law, ControlLaw::Passive, "{label}");
                    let held = match c.system {
                        System::Mrd => sc.controller.passive_current_a,
                        _ => sc.controller.passive_pressure_pa,
                    };
                    assert_eq!(held, k.input, "{label}");
                }
                _ => assert_eq!(sc.controller.law, ControlLaw::Fuzzy, "{label}"),
            }
            assert_eq!(
                c.worse_than_constant_input,
                Some(c.held_out_index > k.index),
                "{label}"
            );
        }
    }

    #[test]
    fn a_variable_sets_what_its_key_names() {
        let mut sc = cell_scenario(Car::Typical, System::Mrd, 50, Road::Poor).expect("params/");
        Variable::ConstantCurrent.set(&mut sc, 0.75);
        assert_eq!(sc.controller.law, ControlLaw::Passive);
        assert_eq!(sc.controller.passive_current_a, 0.75);
        Variable::FuzzyVelocityScale.set(&mut sc, 0.3);
        assert_eq!(sc.controller.fuzzy.velocity_scale_m_per_s, 0.3);
        Variable::PassiveDamping.set(&mut sc, 1500.0);
        assert_eq!(sc.damper.passive.damping_n_s_per_m, 1500.0);
        // Scales are searched on their logarithms, inputs from zero on their values.
        let (lo, hi) = Variable::FuzzyDeflectionScale.bounds(&sc);
        assert!((Variable::FuzzyDeflectionScale.value(lo) - 5e-4).abs() < 1e-15 && hi < 0.0);
        assert_eq!(
            Variable::ConstantCurrent.bounds(&sc),
            (0.0, sc.controller.max_current_a)
        );
    }

    /// The library's cell scenario is the one `simulate --damper .. --controller ..
    /// --road .. --speed-kmh ..` loads (the committed report's cells are run that way).
    #[test]
    fn a_cell_scenario_is_what_simulates_flags_load() {
        let files = dbw_physics::params::default_param_files();
        for (system, damper, law) in [
            (System::Passive, "passive", "passive"),
            (System::Mrd, "mrd", "fuzzy"),
            (System::Fd, "fd", "fuzzy"),
        ] {
            for (road, profile) in [(Road::Poor, "B"), (Road::Good, "A")] {
                let flags = [
                    (node::DAMPER, format!("damper_type:={damper}")),
                    (node::CONTROLLER, format!("actuator:={damper}")),
                    (node::CONTROLLER, format!("law:={law}")),
                    (node::ROAD, format!("profile:={profile}")),
                    (node::ROAD, "speed_kmh:=90.0".to_string()),
                ];
                let by_flags = Scenario::load(&files, &flags).expect("params/");
                let cell = cell_scenario(Car::Typical, system, 90, road).expect("params/");
                assert_eq!(cell, by_flags, "{system:?} {road:?}");
                assert_eq!(cell.damper.damper_type.as_str(), damper);
                assert_eq!(cell.controller.law.as_str(), law);
            }
        }
    }

    #[test]
    fn the_paper_table_has_every_cell_once() {
        for system in [System::Passive, System::Mrd, System::Fd] {
            for speed in [50, 90] {
                for road in [Road::Poor, Road::Good] {
                    let n = PAPER
                        .iter()
                        .filter(|p| p.0 == system && p.1 == speed && p.2 == road)
                        .count();
                    assert_eq!(n, 1);
                }
            }
        }
    }
}
