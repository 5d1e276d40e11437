//! `rsddpg`: the command-line front end.
//!
//! One module per subcommand; each exposes `Args` (clap) and `run(args) ->
//! anyhow::Result<()>`. Errors print as one line (with their context chain)
//! and exit non-zero; nothing here panics on bad input.

use clap::{Parser, Subcommand};

mod baseline;
mod bench;
mod evaluate;
mod export;
mod fmu_path;
mod plot;
mod reproduce;
mod simulate;
mod study;
mod sweep;
mod task;
mod train;

#[derive(Parser)]
#[command(
    name = "rsddpg",
    version,
    about = "Learned control through FMI 2.0 Co-Simulation FMUs: train, evaluate and export a controller for any task file (the built-in task: quadrotor attitude)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate an FMU (open loop or with a controller) and write a trace CSV
    Simulate(simulate::Args),
    /// Evaluate a controller on a task through its FMU (Monte Carlo; the quadrotor's SPEC §4 scenarios)
    Evaluate(evaluate::Args),
    /// Robustness sweep: Monte Carlo per value of any FMU parameter (--param, any task), or the quadrotor's inertia grid → CSV + figure
    Sweep(sweep::Args),
    /// Train every preset × seed, evaluate everything, write results/ (figures, REPORT.md)
    Reproduce(reproduce::Args),
    /// Figures from existing files (`plot curves RUN_DIR...`: learning curves)
    Plot(plot::Args),
    /// Train RS-DDPG / DDPG / TD3 (a preset) on a task through its FMU into a run folder
    Train(train::Args),
    /// Tune a classical baseline (a saturated PID with anti-windup) for a task on its own distribution
    Baseline(baseline::Args),
    /// Benchmarks (`bench train`: updates/s, FLOPs, GFLOP/s, env steps/s; `bench eval`: Monte Carlo evaluation time)
    Bench(bench::Args),
    /// Export a controller (a policy file; pd, cascade on the quadrotor) as an FMI 2.0 CS FMU
    ExportFmu(export::FmuArgs),
    /// Export the closed loop (plant + controller FMUs) as an SSP 1.0 archive
    ExportSsp(export::SspArgs),
    /// Configs × seeds as independent jobs: `study plan`, `study run`, `study summarize`
    Study(study::Args),
}

fn main() {
    let cli = Cli::try_parse().unwrap_or_else(|e| {
        use clap::error::ErrorKind;
        if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion)
            || matches!(
                e.kind(),
                ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            )
        {
            e.exit();
        }
        // Bad arguments: clap's first line only ("error: ..."), no usage block.
        let text = e.render().to_string();
        eprintln!("{}", text.lines().next().unwrap_or("error: bad arguments"));
        std::process::exit(2);
    });
    let result: anyhow::Result<()> = match cli.command {
        Command::Simulate(args) => simulate::run(args),
        Command::Evaluate(args) => evaluate::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Reproduce(args) => reproduce::run(args),
        Command::Plot(args) => plot::run(args),
        Command::Train(args) => train::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Baseline(args) => baseline::run(args),
        Command::ExportFmu(args) => export::run_fmu(args),
        Command::ExportSsp(args) => export::run_ssp(args),
        Command::Study(args) => study::run(args),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
