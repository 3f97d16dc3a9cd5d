//! `damp-by-wire table2`: the paper's Table 2, with its optimisation, side by side with the
//! paper's numbers; the computation is [`dbw_table2`]'s, this module parses the flags and
//! writes the files (tables, JSON, plots, a parameter file per cell).
//!
//! For every cell (passive, MRD, FD; 50 and 90 km/h; poor road B and good road A) the
//! parameters that minimise the performance index are found first, as the paper did, on a
//! fixed set of training seeds, then measured on held-out seeds the optimiser never saw.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use dbw_physics::runner::Scenario;
use dbw_table2::capacity::{SCALES, Sweep};
use dbw_table2::{
    Car, Cell, CellTask, Config, Index, Road, Settings, System, Table2, TableSettings, assemble,
    collect_cells, compute_cell, parameter_file, render,
};

use crate::plot::bar_plot;

/// The seeds and durations of Table 2, shared by `table2` and `report`.
#[derive(Debug, Clone, Args)]
pub struct Table2Settings {
    /// Held-out seeds per cell for the reported indices.
    #[arg(long, default_value_t = 5)]
    pub seeds: u32,
    /// Training seeds per cell for the optimiser.
    #[arg(long = "train-seeds", default_value_t = 3)]
    pub train_seeds: u32,
    /// Simulated time of each training run [s].
    #[arg(long = "train-duration-s", default_value_t = 30.0)]
    pub train_duration_s: f64,
    /// Simulated time of each held-out run [s].
    #[arg(long = "duration-s", default_value_t = 60.0)]
    pub duration_s: f64,
}

impl Table2Settings {
    /// The library's settings.
    pub fn settings(&self) -> Settings {
        Settings {
            seeds: self.seeds,
            train_seeds: self.train_seeds,
            train_duration_s: self.train_duration_s,
            duration_s: self.duration_s,
        }
    }
}

/// Flags of `table2`.
#[derive(Debug, Clone, Args)]
pub struct Table2Args {
    /// Seeds and durations.
    #[command(flatten)]
    pub settings: Table2Settings,
    /// Write table2.csv, table2.json, the plots and a parameter file per cell here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Worker threads [default: the machine's cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// The index minimised: `combined` (the paper's "performance indices": σ(ẍ1) and
    /// σ(x2 − z0), each divided by its value for the reference passive damper of
    /// params/damper.yaml on the same road, summed) or `comfort` (σ(ẍ1) alone).
    #[arg(long, default_value = "combined")]
    pub index: Index,
    /// Also run the ladder from an ideal force actuator to the paper's system, with the
    /// classic semi-active laws beside it (`ladder` in the JSON; ladder.json and
    /// ladder.txt with `--out`).
    #[arg(long)]
    pub ladder: bool,
    /// The car: `typical` (params/) or `calibrated` (params/cars/calibrated.yaml after
    /// params/: the car and road A fitted to the paper's passive rows).
    #[arg(long, default_value = "typical")]
    pub car: Car,
    /// Also sweep the damper's force capacity on the poor road at 50 km/h (`capacity` in
    /// the JSON; capacity.json, capacity.txt and capacity.svg with `--out`).
    #[arg(long)]
    pub capacity: bool,
    /// Compute only cell N of the table (0-11, in the paper's order; a Slurm array's
    /// SLURM_ARRAY_TASK_ID with --array=0-11) into --results DIR.
    #[arg(long, requires = "results", conflicts_with_all = ["ladder", "capacity", "out"])]
    pub task: Option<usize>,
    /// The directory --task writes its cell-NN.json into (the cell, its parameter file and
    /// the table's settings).
    #[arg(long, requires = "task")]
    pub results: Option<PathBuf>,
    /// Assemble the table from the cells a cluster's array tasks wrote in DIR (every cell
    /// once, of one table's settings, which are then the table's; the settings flags are
    /// not read).
    #[arg(long = "from-results", conflicts_with_all = ["ladder", "capacity", "task"])]
    pub from_results: Option<PathBuf>,
}

fn cell_file(dir: &Path, index: usize) -> PathBuf {
    dir.join(format!("cell-{index:02}.json"))
}

impl Table2Args {
    /// What the library is to compute.
    pub fn config(&self) -> Config {
        Config {
            settings: self.settings.settings(),
            threads: self.threads,
            index: self.index,
            ladder: self.ladder,
            car: self.car,
            capacity: self.capacity,
        }
    }
}

/// Computes the table (and what the config asks for beside it) with a progress bar on a
/// terminal (none with `quiet`).
pub fn compute(config: &Config, quiet: bool) -> Result<(Table2, Vec<Scenario>)> {
    let bar = crate::progress::Bar::stages("Table 2", quiet);
    let out = dbw_table2::compute(config, &bar);
    bar.finish();
    Ok(out?)
}

/// Writes table2.csv, table2.json, table2.txt, the comparison plot and one parameter
/// file per cell into `dir`.
pub fn write(dir: &Path, t: &Table2, scenarios: &[Scenario]) -> Result<()> {
    let files: Vec<String> = t
        .cells
        .iter()
        .zip(scenarios)
        .map(|(c, sc)| parameter_file(c, sc))
        .collect();
    write_files(dir, t, &files)
}

/// [`write`], with each cell's parameter file already written out ([`parameter_file`]).
fn write_files(dir: &Path, t: &Table2, parameter_files: &[String]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut csv = String::from(
        "system,speed_kmh,road,law,comfort_ms2,comfort_spread_ms2,paper_comfort_ms2,road_holding_mm,road_holding_spread_mm,paper_road_holding_mm,travel_mm,power_w,optimised\n",
    );
    for c in &t.cells {
        csv.push_str(&format!(
            "{},{},{},{},{:?},{:?},{},{:?},{:?},{},{:?},{:?},{}\n",
            c.system.name(),
            c.speed_kmh,
            c.road.name(),
            c.law.name(),
            c.comfort_ms2,
            c.comfort_spread_ms2,
            c.paper_comfort_ms2,
            c.road_holding_mm,
            c.road_holding_spread_mm,
            c.paper_road_holding_mm,
            c.travel_mm,
            c.power_w,
            c.optimised
                .iter()
                .map(|(k, v)| format!("{k}={v:?}"))
                .collect::<Vec<_>>()
                .join(";")
        ));
    }
    std::fs::write(dir.join("table2.csv"), csv)?;
    std::fs::write(dir.join("table2.json"), serde_json::to_string_pretty(t)?)?;
    std::fs::write(dir.join("table2.txt"), render(t))?;
    if let Some(l) = &t.ladder {
        std::fs::write(dir.join("ladder.json"), serde_json::to_string_pretty(l)?)?;
        std::fs::write(dir.join("ladder.txt"), dbw_table2::ladder::render(l))?;
    }
    if let Some(c) = &t.capacity {
        write_capacity(dir, c)?;
    }
    for (c, text) in t.cells.iter().zip(parameter_files) {
        let name = format!(
            "{}-{}kmh-{}.yaml",
            c.system.name(),
            c.speed_kmh,
            c.road.name()
        );
        std::fs::write(dir.join(&name), text)
            .with_context(|| format!("writing {}", dir.join(&name).display()))?;
    }
    plots(dir, &t.cells)
}

/// A cell's label on the plots: system, then speed [km/h] and road below it ("MRD",
/// "50 poor"), so that twelve groups fit a page's width.
fn cell_label(c: &Cell) -> String {
    let system = match c.system {
        System::Passive => "passive",
        System::Mrd => "MRD",
        System::Fd => "FD",
    };
    let road = match c.road {
        Road::Poor => "poor",
        Road::Good => "good",
    };
    format!("{system}\n{} {road}", c.speed_kmh)
}

/// `table2-comfort.svg` and `table2-road-holding.svg`: per cell, our value beside the
/// paper's as two bars, the group labelled with the cell.
fn plots(dir: &Path, cells: &[Cell]) -> Result<()> {
    let groups = |ours: fn(&Cell) -> f64, paper: fn(&Cell) -> f64| -> Vec<(String, Vec<f64>)> {
        cells
            .iter()
            .map(|c| (cell_label(c), vec![ours(c), paper(c)]))
            .collect()
    };
    bar_plot(
        &dir.join("table2-comfort.svg"),
        "Table 2, comfort: ours beside the paper's (system, km/h, road)",
        "sigma(x1'') [m/s^2]",
        &["ours", "paper"],
        &groups(|c| c.comfort_ms2, |c| c.paper_comfort_ms2),
    )?;
    bar_plot(
        &dir.join("table2-road-holding.svg"),
        "Table 2, road holding: ours beside the paper's (system, km/h, road)",
        "sigma(x2-z0) [mm]",
        &["ours", "paper"],
        &groups(|c| c.road_holding_mm, |c| c.paper_road_holding_mm),
    )?;
    Ok(())
}

/// `table2`.
pub fn run(args: &Table2Args) -> Result<()> {
    if let Some(t) = args.task {
        let dir = args
            .results
            .as_deref()
            .context("--task needs --results DIR")?;
        let config = args.config();
        let started = std::time::Instant::now();
        let (cell, scenario) = compute_cell(&config, t)?;
        let task = CellTask {
            table: TableSettings::of(&config),
            index: t,
            parameter_file: parameter_file(&cell, &scenario),
            cell,
            wall_s: started.elapsed().as_secs_f64(),
        };
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let file = cell_file(dir, t);
        crate::diagnose_many::write_whole(&file, &serde_json::to_string_pretty(&task)?)?;
        eprintln!("table2: cell {t} written to {}", file.display());
        return Ok(());
    }
    let (t, parameter_files): (Table2, Vec<String>) = if let Some(dir) = &args.from_results {
        let tasks: Vec<CellTask> =
            crate::diagnose_many::read_results_as(dir, "cell-NN.json", "a table2 cell result")?;
        let (table, tasks) =
            collect_cells(tasks).with_context(|| format!("the cells in {}", dir.display()))?;
        // No wall time spans the tasks: the table's is the sum of its cells'.
        let wall_s = tasks.iter().map(|t| t.wall_s).sum();
        let files = tasks.iter().map(|t| t.parameter_file.clone()).collect();
        let cells = tasks.into_iter().map(|t| t.cell).collect();
        (assemble(&table.config(), cells, wall_s), files)
    } else {
        let (t, scenarios) = compute(&args.config(), args.json)?;
        let files = t
            .cells
            .iter()
            .zip(&scenarios)
            .map(|(c, sc)| parameter_file(c, sc))
            .collect();
        (t, files)
    };
    if let Some(dir) = &args.out {
        write_files(dir, &t, &parameter_files)?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&t)?);
    } else {
        print!("{}", render(&t));
        if let Some(l) = &t.ladder {
            print!("\n{}", dbw_table2::ladder::render(l));
        }
        if let Some(c) = &t.capacity {
            print!("\n{}", dbw_table2::capacity::render(c));
        }
    }
    Ok(())
}

/// capacity.json, capacity.txt and capacity.svg (the comfort ratio against s, log axis).
pub fn write_capacity(dir: &Path, s: &Sweep) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    std::fs::write(
        dir.join("capacity.json"),
        serde_json::to_string_pretty(s)? + "\n",
    )?;
    std::fs::write(dir.join("capacity.txt"), dbw_table2::capacity::render(s))?;
    let series = |system: System, crisp: bool| -> Vec<(f64, f64)> {
        s.points
            .iter()
            .filter(|p| p.damper == system)
            .map(|p| {
                (
                    p.scale,
                    if crisp {
                        p.crisp_vsc_comfort_ratio
                    } else {
                        p.comfort_ratio
                    },
                )
            })
            .collect()
    };
    let flat = |y: f64| vec![(SCALES[0], y), (SCALES[SCALES.len() - 1], y)];
    crate::plot::line_plot_log_x(
        &dir.join("capacity.svg"),
        &format!(
            "Comfort ratio against damper capacity, {} km/h, {} road",
            s.speed_kmh,
            s.road.name()
        ),
        "capacity factor s of the damper's controllable force [-]",
        "sigma(x1'') / passive [-]",
        &[
            crate::plot::Series {
                label: "MRD, Table 2's law",
                points: series(System::Mrd, false),
            },
            crate::plot::Series {
                label: "FD, Table 2's law",
                points: series(System::Fd, false),
            },
            crate::plot::Series {
                label: "MRD, crisp VSC",
                points: series(System::Mrd, true),
            },
            crate::plot::Series {
                label: "FD, crisp VSC",
                points: series(System::Fd, true),
            },
            crate::plot::Series {
                label: "paper, MRD",
                points: flat(s.paper_comfort_ratio.0),
            },
            crate::plot::Series {
                label: "paper, FD",
                points: flat(s.paper_comfort_ratio.1),
            },
        ],
    )?;
    Ok(())
}
