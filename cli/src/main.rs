//! `rsddpg`: the command-line front end.
//!
//! One module per subcommand; each exposes `Args` (clap) and `run(args) ->
//! anyhow::Result<()>`. Errors print as one line (with their context chain)
//! and exit non-zero; nothing here panics on bad input.

use clap::{Parser, Subcommand};

/// Shared by every subcommand that takes `--fmu`: `fmu_path::resolve(args.fmu.as_deref())`.
mod fmu_path;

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
}

fn main() {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {};
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
