//! `damp-by-wire`: the in-process front end of the damp-by-wire toolkit.

mod bag_cmd;
mod bench;
mod bench_convert;
mod calibrate_car;
mod characteristics;
mod coupling;
mod diagnose_cmd;
mod diagnose_many;
mod effects_cmd;
mod graph_report;
mod identify;
mod plot;
mod progress;
mod report;
mod scenario_args;
mod simulate;
mod table2;

use clap::{Parser, Subcommand};

/// Semi-active suspension with MR and friction dampers (Guglielmino et al., IFAC 2005).
#[derive(Debug, Parser)]
#[command(name = "damp-by-wire", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// One run of the quarter car in process; prints the indices.
    Simulate(simulate::SimulateArgs),
    /// The damper alone on a sinusoidal stroke; writes CSV and SVG plots.
    Characteristics(characteristics::CharacteristicsArgs),
    /// In-process speed.
    Bench(bench::BenchArgs),
    /// The coupling error of exchanging values once per step, against the exchange rate.
    Coupling(coupling::CouplingArgs),
    /// What a recorded bag holds: topics, types, counts, duration, and the indices.
    BagInfo(bag_cmd::BagInfoArgs),
    /// Rebuilds a bag whose recorder was killed (summary, indexes, metadata.yaml).
    BagRecover(bag_cmd::BagRecoverArgs),
    /// Writes report/: Table 2, the characteristics, the drives and the choices, for a person.
    Report(report::ReportArgs),
    /// The paper's Table 2 with its optimisation, beside the paper's numbers.
    Table2(table2::Table2Args),
    /// Fits the car and road A to the paper's passive rows of Table 2 (for `table2 --car
    /// calibrated`).
    CalibrateCar(calibrate_car::CalibrateCarArgs),
    /// Prints a graph run's indices (the plant's file) with its scenario, like simulate.
    GraphReport(graph_report::GraphReportArgs),
    /// Fits the MRD or FD model to measured bench data and validates it on held-out tests.
    Identify(identify::IdentifyArgs),
    /// Writes a measured-like bag: the model with effects as the truth, sensor noise added.
    MakeMeasured(diagnose_cmd::MakeMeasuredArgs),
    /// Diagnoses the gap between a measured bag and the model: where, which effect, how far.
    Diagnose(diagnose_cmd::DiagnoseArgs),
    /// Many bags as one study: each diagnosed (on the machine's cores, or one per cluster
    /// array task), then the effects across them: kept where, one value for all or not,
    /// drifting with the bags' metadata, and what remains per bag.
    DiagnoseMany(diagnose_many::DiagnoseManyArgs),
    /// The blind benchmark of the diagnosis: hidden effects, hidden sizes, scored.
    DiagnoseBenchmark(diagnose_cmd::BenchmarkArgs),
    /// Diagnoses the damper's own gap on bench tests: which effect, how large, how far it
    /// shrinks on the validation tests.
    DiagnoseBench(diagnose_cmd::DiagnoseBenchArgs),
    /// Converts a bench data set into the generic format (one CSV per test, tests.yaml).
    BenchConvert(bench_convert::BenchConvertArgs),
    /// Validates the parameter files and overrides as simulate loads them (the launcher
    /// runs it before any node starts); silent when they are valid.
    CheckParams(scenario_args::ScenarioArgs),
    /// The library of unmodelled effects: names, blocks, parameters with their units and
    /// ranges, definitions (`--json`: every declaration).
    Effects(effects_cmd::EffectsArgs),
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Simulate(args) => simulate::run(&args),
        Command::Characteristics(args) => characteristics::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Coupling(args) => coupling::run(&args),
        Command::GraphReport(args) => graph_report::run(&args),
        Command::Table2(args) => table2::run(&args),
        Command::CalibrateCar(args) => calibrate_car::run(&args),
        Command::Report(args) => report::run(&args),
        Command::BagInfo(args) => bag_cmd::info(&args),
        Command::BagRecover(args) => bag_cmd::recover(&args),
        Command::Identify(args) => identify::run(&args),
        Command::MakeMeasured(args) => diagnose_cmd::make_measured_cmd(&args),
        Command::Diagnose(args) => diagnose_cmd::diagnose_cmd(&args),
        Command::DiagnoseMany(args) => diagnose_many::run(&args),
        Command::DiagnoseBenchmark(args) => diagnose_cmd::benchmark_cmd(&args),
        Command::DiagnoseBench(args) => diagnose_cmd::diagnose_bench_cmd(&args),
        Command::BenchConvert(args) => bench_convert::run(&args),
        Command::CheckParams(args) => args.scenario().map(|_| ()),
        Command::Effects(args) => effects_cmd::run(&args),
    }
}

fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("damp-by-wire: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
