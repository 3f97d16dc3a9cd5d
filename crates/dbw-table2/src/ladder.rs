//! `table2 --ladder`: where the semi-active gain of the paper is lost (issue 11, part 1).
//!
//! For every speed and road of Table 2, one row per step from a perfect force actuator to
//! the paper's system, each row one change from the row above:
//! 1. an ideal force actuator running the crisp VSC of eq 10;
//! 2. with the semi-active constraint added (only dissipative forces);
//! 3. and the damper's force range (MRD: 0 to 2 A; FD: 0 to the supply pressure);
//! 4. and the drive's dynamics (the 10 ms coil; the 105 Hz spool and 40 ms hydraulics),
//!    with the damper's static force law (Bingham, Coulomb) at the drive's output;
//! 5. and the damper's own force law (eq 1-2, eq 3-4: the Bouc-Wen pre-yield), that is
//!    the damper block, with the crisp VSC;
//! 6. the fuzzified VSC of Table 1 instead of the crisp one: the table's own fuzzy optimum.
//!
//! Beside them, reference rows of the classic semi-active laws (skyhook, groundhook, the
//! acceleration-driven damper and the mixed skyhook-ADD), on the ideal semi-active
//! actuator and on each damper. Every row is optimised as Table 2's cells are (a
//! golden-section search of its one coefficient on the logarithm, on the training seeds,
//! minimising the table's index) and measured on the held-out seeds, on the same roads as
//! the table. Ratios are against two passive baselines on the same roads: the table's
//! passive cell (optimised for the table's index) and a passive damper optimised for
//! comfort alone.

use crate::{OrMissing, Table2Error};

type Result<T, E = Table2Error> = std::result::Result<T, E>;
use dbw_physics::idealised::Idealisation;
use dbw_physics::params::{ControlLaw, DamperKind};
use serde::Serialize;

use crate::table::{
    Config, Index, PAPER, Road, Runner, Search, System, Table2, Training, Variable, cell_scenario,
    optimise_and_measure,
};

/// Where a row's actuator stands between a force actuator and the damper block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Actuator {
    /// An idealised actuator.
    Idealised(#[serde(serialize_with = "stage_name")] Idealisation),
    /// The damper block itself (eq 1-2 or 3-4 with its drive).
    Damper,
}

fn stage_name<S: serde::Serializer>(stage: &Idealisation, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(stage.name())
}

impl Actuator {
    fn runner(self) -> Runner {
        match self {
            Actuator::Idealised(stage) => Runner::Idealised(stage),
            Actuator::Damper => Runner::Blocks,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Actuator::Idealised(stage) => stage.name(),
            Actuator::Damper => "damper",
        }
    }

    /// Whether the actuator is the same for both dampers (rungs 1 and 2).
    fn shared(self) -> bool {
        matches!(self, Actuator::Idealised(s) if !s.depends_on_damper())
    }
}

/// What one row changes, in words (for the table and the JSON).
fn change(rung: u8) -> &'static str {
    match rung {
        1 => "ideal force actuator, crisp VSC (eq 10)",
        2 => "+ semi-active: only dissipative forces",
        3 => "+ the damper's force range at 0 and full input",
        4 => "+ the drive's dynamics (static force law at its output)",
        5 => "+ the damper's own force law (Bouc-Wen pre-yield)",
        _ => "the fuzzified VSC of Table 1 instead of the crisp one",
    }
}

/// The ratios of one row to the two passive baselines.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Ratios {
    /// Against the table's passive cell (optimised for the table's index).
    pub vs_passive_optimised_for_index: f64,
    /// Against the passive damper optimised for comfort alone.
    pub vs_passive_optimised_for_comfort: f64,
}

/// One row: a law on an actuator, optimised on the training seeds, measured on the
/// held-out seeds.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// The ladder's rung (1-6); None for a reference row (a classic law).
    pub rung: Option<u8>,
    /// What the row changes from the row above (rungs), or which law it is (references).
    pub change: String,
    /// The control law, as `controller.law` spells it.
    pub law: ControlLaw,
    /// The actuator: `force_actuator`, `semi_active`, `force_limited`,
    /// `static_law_with_drive`, or `damper` (the damper block).
    pub actuator: String,
    /// The damper it stands for: `mrd`, `fd`, or `any` (rungs 1-2 need no damper).
    pub damper: String,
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
    /// σ(ẍ1) over each passive baseline's.
    pub comfort_ratio: Ratios,
    /// σ(x2 − z0) over each passive baseline's.
    pub road_holding_ratio: Ratios,
    /// Runs the optimiser made (0: taken from the table).
    pub evaluations: u32,
    /// Of them, runs that failed (diverged) and so counted as no candidate.
    pub failed_runs: u32,
}

/// A passive baseline of a speed and road.
#[derive(Debug, Clone, Serialize)]
pub struct Baseline {
    /// What it was optimised for.
    pub optimised_for: String,
    /// Its damping coefficient [N s/m].
    pub damping_n_s_per_m: f64,
    /// Mean σ(ẍ1) over the held-out seeds [m/s²].
    pub comfort_ms2: f64,
    /// Mean σ(x2 − z0) over the held-out seeds [mm].
    pub road_holding_mm: f64,
}

/// The rung whose change cost most: in the comfort ratio (the paper's semi-active gain),
/// or in the index every rung minimises.
#[derive(Debug, Clone, Serialize)]
pub struct Loss {
    /// The rung (2-6).
    pub rung: u8,
    /// Its change.
    pub change: String,
    /// The comfort ratio (against the passive baseline of the table's index) before it.
    pub comfort_ratio_before: f64,
    /// And after it.
    pub comfort_ratio_after: f64,
    /// The minimised index (held-out mean) before it.
    pub index_before: f64,
    /// And after it.
    pub index_after: f64,
}

/// The ladder of one damper at one speed and road.
#[derive(Debug, Clone, Serialize)]
pub struct DamperLadder {
    /// `mrd` or `fd`.
    pub damper: System,
    /// The paper's comfort ratio of this damper in this cell.
    pub paper_comfort_ratio: f64,
    /// Rungs 1-6.
    pub rungs: Vec<Row>,
    /// The classic laws on the ideal semi-active actuator and on this damper.
    pub references: Vec<Row>,
    /// The rung that raises the comfort ratio most.
    pub largest_loss: Option<Loss>,
    /// The rung that raises the minimised index most (a rung may trade comfort for road
    /// holding: this is the loss in what every rung is optimised for).
    pub largest_index_loss: Option<Loss>,
}

/// The ladder at one speed and road.
#[derive(Debug, Clone, Serialize)]
pub struct LadderCell {
    /// Speed [km/h].
    pub speed_kmh: u32,
    /// poor or good.
    pub road: Road,
    /// The passive damper optimised for the table's index (the table's passive cell).
    pub passive_optimised_for_index: Baseline,
    /// The passive damper optimised for comfort alone.
    pub passive_optimised_for_comfort: Baseline,
    /// The MRD's and the FD's ladders.
    pub dampers: Vec<DamperLadder>,
}

/// The whole ladder.
#[derive(Debug, Clone, Serialize)]
pub struct Ladder {
    /// Per speed and road, in the order of Table 2's passive cells.
    pub cells: Vec<LadderCell>,
    /// Skyhook-ADD's crossover frequency, held (not optimised) [Hz].
    pub mix_crossover_hz: f64,
    /// Wall time of the table and the ladder together [s] (their runs share the workers).
    pub wall_s: f64,
}

/// Golden-section iterations of a ladder row's search.
const LADDER_GOLDEN_ITERATIONS: u32 = 12;

/// One optimisation to run.
#[derive(Debug, Clone)]
struct Job {
    cell: usize,
    /// None: a passive baseline.
    law: Option<ControlLaw>,
    actuator: Actuator,
    damper: DamperKind,
    rung: Option<u8>,
}

/// The variable a law's row optimises.
fn variable(law: ControlLaw) -> Variable {
    match law {
        ControlLaw::Skyhook => Variable::SkyhookDamping,
        ControlLaw::Groundhook => Variable::GroundhookDamping,
        ControlLaw::Add | ControlLaw::SkyhookAdd => Variable::HardDamping,
        _ => Variable::VscGain,
    }
}

const CLASSIC: [ControlLaw; 4] = [
    ControlLaw::Skyhook,
    ControlLaw::Groundhook,
    ControlLaw::Add,
    ControlLaw::SkyhookAdd,
];

/// The optimisations of the ladder, rows shared by both dampers once.
fn jobs(cells: usize) -> Vec<Job> {
    let mut out = Vec::new();
    for cell in 0..cells {
        out.push(Job {
            cell,
            law: None,
            actuator: Actuator::Damper,
            damper: DamperKind::Passive,
            rung: None,
        });
        for (rung, stage) in [
            (1, Idealisation::ForceActuator),
            (2, Idealisation::SemiActive),
        ] {
            out.push(Job {
                cell,
                law: Some(ControlLaw::Vsc),
                actuator: Actuator::Idealised(stage),
                damper: DamperKind::Mrd,
                rung: Some(rung),
            });
        }
        for law in CLASSIC {
            out.push(Job {
                cell,
                law: Some(law),
                actuator: Actuator::Idealised(Idealisation::SemiActive),
                damper: DamperKind::Mrd,
                rung: None,
            });
        }
        for damper in [DamperKind::Mrd, DamperKind::Fd] {
            for (rung, actuator) in [
                (3, Actuator::Idealised(Idealisation::ForceLimited)),
                (4, Actuator::Idealised(Idealisation::StaticLawWithDrive)),
                (5, Actuator::Damper),
            ] {
                out.push(Job {
                    cell,
                    law: Some(ControlLaw::Vsc),
                    actuator,
                    damper,
                    rung: Some(rung),
                });
            }
            for law in CLASSIC {
                out.push(Job {
                    cell,
                    law: Some(law),
                    actuator: Actuator::Damper,
                    damper,
                    rung: None,
                });
            }
        }
    }
    out
}

/// What a job found (before the ratios, which need the baselines).
pub(crate) struct Found {
    parameters: Vec<(String, f64)>,
    training_index: f64,
    comfort_ms2: f64,
    road_holding_mm: f64,
    index: f64,
    evaluations: u32,
    failed_runs: u32,
}

/// One speed and road: its roads and its base scenario.
struct Place {
    speed: u32,
    road: Road,
    training: Training,
    held_out: Training,
}

fn run_job(args: &Config, job: &Job, place: &Place) -> Result<Found> {
    let system = match job.damper {
        DamperKind::Passive => System::Passive,
        DamperKind::Mrd => System::Mrd,
        DamperKind::Fd => System::Fd,
    };
    let mut base = cell_scenario(args.car, system, place.speed, place.road)?;
    let (keys, index) = match job.law {
        None => (vec![Variable::PassiveDamping], Index::Comfort),
        Some(law) => {
            base.controller.law = law;
            (vec![variable(law)], args.index)
        }
    };
    let label = format!(
        "ladder {} km/h {} road: {} on {} ({})",
        place.speed,
        place.road.name(),
        job.law.map_or("passive", |l| l.as_str()),
        job.actuator.name(),
        job.damper.as_str()
    );
    // 12 iterations narrow the coefficient to 0.3 % of its log range (2 % in the value):
    // finer than the held-out seeds resolve, at two thirds of the table's runs.
    let mut search = Search::new(label, &place.training, base, keys, index)
        .with_runner(job.actuator.runner())
        .with_golden_iterations(LADDER_GOLDEN_ITERATIONS);
    let m = optimise_and_measure(index, &mut search, &place.held_out)?;
    Ok(Found {
        parameters: m.parameters.clone(),
        training_index: m.training_index,
        comfort_ms2: m.mean(|i| i.comfort_ms2),
        road_holding_mm: m.mean(|i| i.road_holding_mm),
        index: m.mean_index(),
        evaluations: search.evaluations(),
        failed_runs: search.failed(),
    })
}

/// The ladder's optimisations and the roads they run on, to be run by Table 2's workers
/// beside its cells.
pub(crate) struct Work {
    places: Vec<Place>,
    jobs: Vec<Job>,
}

impl Work {
    /// The roads of every speed and road of Table 2 (those of the table's cells) and the
    /// rows to optimise on them.
    pub(crate) fn new(args: &Config) -> Result<Work> {
        let passive: Vec<(u32, Road)> = PAPER
            .iter()
            .filter(|p| p.0 == System::Passive)
            .map(|p| (p.1, p.2))
            .collect();
        let mut places = Vec::new();
        for &(speed, road) in &passive {
            let base = cell_scenario(args.car, System::Passive, speed, road)?;
            places.push(Place {
                speed,
                road,
                training: Training::of_training_seeds(args, &base, speed, road)?,
                held_out: Training::held_out(args, &base, speed, road)?,
            });
        }
        let jobs = jobs(places.len());
        Ok(Work { places, jobs })
    }

    /// How many rows to optimise.
    pub(crate) fn len(&self) -> usize {
        self.jobs.len()
    }

    /// Optimises and measures row `i`.
    pub(crate) fn run(&self, args: &Config, i: usize) -> Result<Found> {
        let job = self.jobs.get(i).or_missing("no such ladder row")?;
        run_job(args, job, &self.places[job.cell])
    }
}

/// The ladder from its rows (`found[i]` of `work`'s row i), Table 2's passive cells (the
/// baseline of its index) and its fuzzy optima (rung 6).
pub(crate) fn assemble(
    args: &Config,
    table: &Table2,
    work: &Work,
    found: &[Found],
    wall_s: f64,
) -> Result<Ladder> {
    let (places, jobs) = (&work.places, &work.jobs);
    let mut cells = Vec::new();
    for (ci, place) in places.iter().enumerate() {
        let table_cell = |system: System| {
            table
                .cells
                .iter()
                .find(|c| c.system == system && c.speed_kmh == place.speed && c.road == place.road)
                .or_missing(format!(
                    "Table 2 has no {system:?} cell at {} km/h",
                    place.speed
                ))
        };
        let p = table_cell(System::Passive)?;
        let by_index = Baseline {
            optimised_for: format!("the table's index ({})", index_name(args.index)),
            damping_n_s_per_m: p.optimised.first().map_or(f64::NAN, |(_, v)| *v),
            comfort_ms2: p.comfort_ms2,
            road_holding_mm: p.road_holding_mm,
        };
        let ji = jobs
            .iter()
            .position(|j| j.cell == ci && j.law.is_none())
            .or_missing("the comfort baseline's job")?;
        let fc = &found[ji];
        let by_comfort = Baseline {
            optimised_for: "comfort alone".into(),
            damping_n_s_per_m: fc.parameters.first().map_or(f64::NAN, |(_, v)| *v),
            comfort_ms2: fc.comfort_ms2,
            road_holding_mm: fc.road_holding_mm,
        };
        let ratios = |comfort: f64, holding: f64| {
            (
                Ratios {
                    vs_passive_optimised_for_index: comfort / by_index.comfort_ms2,
                    vs_passive_optimised_for_comfort: comfort / by_comfort.comfort_ms2,
                },
                Ratios {
                    vs_passive_optimised_for_index: holding / by_index.road_holding_mm,
                    vs_passive_optimised_for_comfort: holding / by_comfort.road_holding_mm,
                },
            )
        };
        let row = |job: &Job, f: &Found| {
            let (comfort_ratio, road_holding_ratio) = ratios(f.comfort_ms2, f.road_holding_mm);
            let law = job.law.unwrap_or(ControlLaw::Passive);
            Row {
                rung: job.rung,
                change: match job.rung {
                    Some(r) => change(r).into(),
                    None => format!(
                        "{} on the {}",
                        law_title(law),
                        match job.actuator {
                            Actuator::Damper => "damper",
                            _ => "ideal semi-active actuator",
                        }
                    ),
                },
                law,
                actuator: job.actuator.name().into(),
                damper: if job.actuator.shared() {
                    "any".into()
                } else {
                    job.damper.as_str().into()
                },
                parameters: f.parameters.clone(),
                training_index: f.training_index,
                comfort_ms2: f.comfort_ms2,
                road_holding_mm: f.road_holding_mm,
                index: f.index,
                comfort_ratio,
                road_holding_ratio,
                evaluations: f.evaluations,
                failed_runs: f.failed_runs,
            }
        };
        let mut dampers = Vec::new();
        for (system, kind) in [(System::Mrd, DamperKind::Mrd), (System::Fd, DamperKind::Fd)] {
            let mine = |j: &Job| {
                j.cell == ci && j.law.is_some() && (j.actuator.shared() || j.damper == kind)
            };
            let mut rungs: Vec<Row> = jobs
                .iter()
                .zip(found)
                .filter(|(j, _)| mine(j) && j.rung.is_some())
                .map(|(j, f)| row(j, f))
                .collect();
            let cell = table_cell(system)?;
            let fuzzy = cell
                .fuzzy_vsc
                .as_ref()
                .or_missing(format!("Table 2's {system:?} cell has no fuzzy optimum"))?;
            let (comfort_ratio, road_holding_ratio) =
                ratios(fuzzy.comfort_ms2, fuzzy.road_holding_mm);
            rungs.push(Row {
                rung: Some(6),
                change: change(6).into(),
                law: ControlLaw::Fuzzy,
                actuator: Actuator::Damper.name().into(),
                damper: kind.as_str().into(),
                parameters: fuzzy.parameters.clone(),
                training_index: fuzzy.training_index,
                comfort_ms2: fuzzy.comfort_ms2,
                road_holding_mm: fuzzy.road_holding_mm,
                index: fuzzy.index,
                comfort_ratio,
                road_holding_ratio,
                evaluations: 0,
                failed_runs: 0,
            });
            rungs.sort_by_key(|r| r.rung);
            let references = jobs
                .iter()
                .zip(found)
                .filter(|(j, _)| mine(j) && j.rung.is_none())
                .map(|(j, f)| row(j, f))
                .collect();
            let steps: Vec<Loss> = rungs
                .windows(2)
                .map(|w| Loss {
                    rung: w[1].rung.unwrap_or(0),
                    change: w[1].change.clone(),
                    comfort_ratio_before: w[0].comfort_ratio.vs_passive_optimised_for_index,
                    comfort_ratio_after: w[1].comfort_ratio.vs_passive_optimised_for_index,
                    index_before: w[0].index,
                    index_after: w[1].index,
                })
                .collect();
            let largest =
                |by: fn(&Loss) -> f64| steps.iter().max_by(|a, b| by(a).total_cmp(&by(b))).cloned();
            let largest_loss = largest(|l| l.comfort_ratio_after - l.comfort_ratio_before);
            let largest_index_loss = largest(|l| l.index_after - l.index_before);
            let paper_ratio = paper_comfort_ratio(system, place.speed, place.road)?;
            dampers.push(DamperLadder {
                damper: system,
                paper_comfort_ratio: paper_ratio,
                rungs,
                references,
                largest_loss,
                largest_index_loss,
            });
        }
        cells.push(LadderCell {
            speed_kmh: place.speed,
            road: place.road,
            passive_optimised_for_index: by_index,
            passive_optimised_for_comfort: by_comfort,
            dampers,
        });
    }
    let mix_crossover_hz = cell_scenario(args.car, System::Mrd, 50, Road::Poor)?
        .controller
        .classic
        .mix_crossover_hz;
    Ok(Ladder {
        cells,
        mix_crossover_hz,
        wall_s,
    })
}

fn index_name(index: Index) -> &'static str {
    match index {
        Index::Combined => "combined",
        Index::Comfort => "comfort",
    }
}

fn law_title(law: ControlLaw) -> &'static str {
    match law {
        ControlLaw::Skyhook => "skyhook",
        ControlLaw::Groundhook => "groundhook",
        ControlLaw::Add => "acceleration-driven damper",
        ControlLaw::SkyhookAdd => "mixed skyhook-ADD",
        ControlLaw::Vsc => "crisp VSC",
        ControlLaw::Fuzzy => "fuzzy VSC",
        ControlLaw::Passive => "passive",
    }
}

/// The paper's semi-active/passive comfort ratio of a cell.
fn paper_comfort_ratio(system: System, speed: u32, road: Road) -> Result<f64> {
    let of = |s: System| {
        PAPER
            .iter()
            .find(|p| p.0 == s && p.1 == speed && p.2 == road)
            .map(|p| p.3)
            .or_missing(format!("the paper's {s:?} cell at {speed} km/h"))
    };
    Ok(of(system)? / of(System::Passive)?)
}

/// The ladder as text: per speed and road, the rungs with both dampers side by side, then
/// the reference laws.
pub fn render(l: &Ladder) -> String {
    let mut s = String::from(
        "Ladder: where the semi-active gain is lost. Comfort ratio sigma(x1'') / passive, and road-holding ratio sigma(x2-z0) / passive, on the held-out seeds; each ratio against the passive damper optimised for the table's index / for comfort alone\n",
    );
    for c in &l.cells {
        s.push_str(&format!(
            "\n{} km/h, {} road: passive c = {:.0} N s/m (table's index: {:.3} m/s^2, {:.2} mm), c = {:.0} N s/m (comfort: {:.3} m/s^2, {:.2} mm)\n",
            c.speed_kmh,
            c.road.name(),
            c.passive_optimised_for_index.damping_n_s_per_m,
            c.passive_optimised_for_index.comfort_ms2,
            c.passive_optimised_for_index.road_holding_mm,
            c.passive_optimised_for_comfort.damping_n_s_per_m,
            c.passive_optimised_for_comfort.comfort_ms2,
            c.passive_optimised_for_comfort.road_holding_mm,
        ));
        s.push_str(&format!(
            "  {:<58} {:>24} {:>24}\n",
            "rung", "MRD comfort | holding", "FD comfort | holding"
        ));
        let cols = |r: &Row| {
            format!(
                "{:>5.2}/{:<5.2}|{:>5.2}/{:<5.2}",
                r.comfort_ratio.vs_passive_optimised_for_index,
                r.comfort_ratio.vs_passive_optimised_for_comfort,
                r.road_holding_ratio.vs_passive_optimised_for_index,
                r.road_holding_ratio.vs_passive_optimised_for_comfort
            )
        };
        let (Some(m), Some(f)) = (c.dampers.first(), c.dampers.get(1)) else {
            continue;
        };
        for (a, b) in m.rungs.iter().zip(&f.rungs) {
            s.push_str(&format!(
                "  {} {:<56} {:>24} {:>24}\n",
                a.rung.unwrap_or(0),
                a.change,
                cols(a),
                cols(b)
            ));
        }
        s.push_str(&format!(
            "  {:<58} {:>24} {:>24}\n",
            "  paper (fuzzy VSC)",
            format!("{:.2}", m.paper_comfort_ratio),
            format!("{:.2}", f.paper_comfort_ratio)
        ));
        for (a, b) in m.references.iter().zip(&f.references) {
            s.push_str(&format!(
                "  - {:<56} {:>24} {:>24}\n",
                if a.damper == "any" {
                    a.change.clone()
                } else {
                    format!("{} on the damper (MRD | FD)", law_title(a.law))
                },
                cols(a),
                cols(b)
            ));
        }
        for d in &c.dampers {
            if let (Some(loss), Some(ix)) = (&d.largest_loss, &d.largest_index_loss) {
                s.push_str(&format!(
                    "  {:?}: the largest loss of comfort is rung {} ({}): comfort ratio {:.2} -> {:.2}; of the minimised index rung {}: {:.3} -> {:.3}\n",
                    d.damper,
                    loss.rung,
                    loss.change,
                    loss.comfort_ratio_before,
                    loss.comfort_ratio_after,
                    ix.rung,
                    ix.index_before,
                    ix.index_after
                ));
            }
        }
    }
    s.push_str(&format!(
        "\nrungs 1-5 and the classic laws optimised on one coefficient each (12 golden-section steps on its logarithm); rung 6 is the table's fuzzy optimum; skyhook-ADD's crossover held at {:.1} Hz. {:.1} s wall for the table and the ladder\n",
        l.mix_crossover_hz, l.wall_s
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::table::Settings;

    fn short() -> Config {
        Config {
            settings: Settings {
                seeds: 1,
                train_seeds: 1,
                train_duration_s: 4.0,
                duration_s: 4.0,
            },
            ladder: true,
            ..Config::default()
        }
    }

    #[test]
    fn the_ladder_has_every_rung_and_reference_for_both_dampers_in_every_cell() {
        let args = short();
        let (table, _) = crate::table::compute(&args, &dbw_physics::progress::Quiet)
            .expect("the short table runs");
        let l = table.ladder.as_ref().expect("the ladder was asked for");
        assert_eq!(l.cells.len(), 4);
        for c in &l.cells {
            let label = format!("{} km/h {:?}", c.speed_kmh, c.road);
            assert_eq!(c.dampers.len(), 2, "{label}");
            let p = table
                .cells
                .iter()
                .find(|t| {
                    t.system == System::Passive && t.speed_kmh == c.speed_kmh && t.road == c.road
                })
                .expect("the table's passive cell");
            assert_eq!(
                c.passive_optimised_for_index.comfort_ms2, p.comfort_ms2,
                "{label}"
            );
            // The comfort-optimal passive damper is no worse in comfort than the one
            // optimised for the combined index (up to the held-out seeds' noise).
            assert!(
                c.passive_optimised_for_comfort.comfort_ms2
                    <= 1.05 * c.passive_optimised_for_index.comfort_ms2,
                "{label}: {:?}",
                c.passive_optimised_for_comfort
            );
            for d in &c.dampers {
                let rungs: Vec<u8> = d.rungs.iter().filter_map(|r| r.rung).collect();
                assert_eq!(rungs, vec![1, 2, 3, 4, 5, 6], "{label}");
                assert_eq!(d.references.len(), 8, "{label}");
                for r in d.rungs.iter().chain(&d.references) {
                    assert!(
                        r.comfort_ms2.is_finite() && r.comfort_ms2 > 0.0,
                        "{label}: {r:?}"
                    );
                    let expected = r.comfort_ms2 / c.passive_optimised_for_index.comfort_ms2;
                    assert!(
                        (r.comfort_ratio.vs_passive_optimised_for_index - expected).abs() < 1e-12
                    );
                }
                // Eq 10 asks only for dissipative forces, so the semi-active constraint
                // changes nothing: rungs 1 and 2 are the same runs.
                assert_eq!(d.rungs[0].comfort_ms2, d.rungs[1].comfort_ms2, "{label}");
                assert_eq!(d.rungs[0].parameters, d.rungs[1].parameters, "{label}");
                let ix = d.largest_index_loss.as_ref().expect("a largest index loss");
                let most_ix = d
                    .rungs
                    .windows(2)
                    .map(|w| w[1].index - w[0].index)
                    .fold(f64::NEG_INFINITY, f64::max);
                assert_eq!(ix.index_after - ix.index_before, most_ix, "{label}");
                let loss = d.largest_loss.as_ref().expect("a largest loss");
                let most = d
                    .rungs
                    .windows(2)
                    .map(|w| {
                        w[1].comfort_ratio.vs_passive_optimised_for_index
                            - w[0].comfort_ratio.vs_passive_optimised_for_index
                    })
                    .fold(f64::NEG_INFINITY, f64::max);
                assert_eq!(
                    loss.comfort_ratio_after - loss.comfort_ratio_before,
                    most,
                    "{label}"
                );
            }
            // Rungs 1-2 and the references on the ideal actuator need no damper: the MRD's
            // and the FD's are the same rows.
            let (m, f) = (&c.dampers[0], &c.dampers[1]);
            for i in 0..2 {
                assert_eq!(m.rungs[i].comfort_ms2, f.rungs[i].comfort_ms2, "{label}");
                assert_eq!(m.rungs[i].damper, "any");
            }
            let shared = |d: &DamperLadder| -> Vec<f64> {
                d.references
                    .iter()
                    .filter(|r| r.damper == "any")
                    .map(|r| r.comfort_ms2)
                    .collect()
            };
            assert_eq!(shared(m).len(), 4);
            assert_eq!(shared(m), shared(f), "{label}");
        }
        let text = render(l);
        assert!(
            text.contains("the largest loss of comfort is rung"),
            "{text}"
        );
    }
}
