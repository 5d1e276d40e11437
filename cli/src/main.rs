//! `rsddpg`: the command-line front end.
//!
//! One module per subcommand; each exposes `Args` (clap) and `run(args) ->
//! anyhow::Result<()>`. Errors print as one line (with their context chain)
//! and exit non-zero; nothing here panics on bad input.

use clap::{Parser, Subcommand};

/// Shared by every subcommand that takes `--fmu`: `fmu_path::resolve(args.fmu.as_deref())`.
mod evaluate;
mod fmu_path;
mod simulate;

#[derive(Parser)]
#[command(name = "rsddpg", version, about = "Learned quadrotor attitude control through an FMI 2.0 FMU")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    // Subcommands are added here by their issues (simulate, train, bench,
    // evaluate, sweep, reproduce).
    /// Simulate an FMU (open loop or with a controller) and write a trace CSV
    Simulate(simulate::Args),
    /// Evaluate a controller on a SPEC §4 scenario through the FMU
    Evaluate(evaluate::Args),
}

fn main() {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {
        Command::Simulate(args) => simulate::run(args),
        Command::Evaluate(args) => evaluate::run(args),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
