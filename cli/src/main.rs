//! `rsddpg`: the command-line front end.
//!
//! One module per subcommand; each exposes `Args` (clap) and `run(args) ->
//! anyhow::Result<()>`. Errors print as one line (with their context chain)
//! and exit non-zero; nothing here panics on bad input.
//!
//! A command that runs an FMU runs supervised (`supervise`): this
//! process re-runs itself as a child and waits. An FMU that crashes (a
//! segfault, an abort) kills only the child, and the supervisor says in one
//! line which FMU died from which signal where (the child's
//! [`rsddpg_harness::breadcrumb`]), and that a training run resumes from
//! its last checkpoint. `RSDDPG_NO_SUPERVISOR=1` runs in one process.

use clap::{Parser, Subcommand};

mod baseline;
mod bench;
mod evaluate;
mod export;
mod extension;
mod fmu_path;
mod plot;
mod quadrotor;
mod simulate;
mod study;
mod sweep;
mod task;
mod train;

#[derive(Parser)]
#[command(
    name = "rsddpg",
    version,
    about = "Learned control through FMI 2.0 and 3.0 Co-Simulation FMUs: train, evaluate and export a controller for any task file (the built-in task: quadrotor attitude)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Whether the FMU's instances may run on several threads at once
    /// (neither FMI 2.0 nor 3.0 promises it): `yes` lets --jobs / --workers
    /// run them in parallel, `no` keeps them on one thread [default: the
    /// task file's `thread_safe`, else yes for the project's own FMUs and
    /// no for any other]
    #[arg(long, global = true, value_name = "yes|no", value_parser = ["yes", "no"])]
    fmu_thread_safe: Option<String>,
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
    Reproduce(quadrotor::reproduce::Args),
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
    if runs_an_fmu(&cli.command) {
        if rsddpg_harness::breadcrumb::init() {
            // The supervised child: the file is open; a process this one
            // starts (a study's job) gets a supervisor of its own.
            std::env::remove_var(rsddpg_harness::breadcrumb::ENV);
        } else if std::env::var_os("RSDDPG_NO_SUPERVISOR").is_none() {
            std::process::exit(supervise());
        }
    }
    fmu_path::set_thread_safe_override(cli.fmu_thread_safe.as_deref().map(|v| v == "yes"));
    let result: anyhow::Result<()> = match cli.command {
        Command::Simulate(args) => simulate::run(args),
        Command::Evaluate(args) => evaluate::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Reproduce(args) => quadrotor::reproduce::run(args),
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

/// The commands that step an FMU in this process.
fn runs_an_fmu(c: &Command) -> bool {
    !matches!(
        c,
        Command::Plot(_) | Command::ExportFmu(_) | Command::ExportSsp(_)
    )
}

/// Runs this command again as a child process (its own process group, so
/// an interrupt reaches it once, forwarded from here) and waits. The
/// child's exit code is this one's; a child killed by a signal is reported
/// in one line: the FMU, the signal and what was running.
#[cfg(unix)]
fn supervise() -> i32 {
    use std::os::unix::process::{CommandExt, ExitStatusExt};
    let crumb = match tempfile::Builder::new().prefix("rsddpg-crumb-").tempfile() {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: the supervisor's breadcrumb file: {e}");
            return 1;
        }
    };
    let exe = match std::env::current_exe() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: the supervisor cannot find its own executable: {e}");
            return 1;
        }
    };
    let mut child = match std::process::Command::new(exe)
        .args(std::env::args_os().skip(1))
        .env(rsddpg_harness::breadcrumb::ENV, crumb.path())
        .process_group(0)
        .spawn()
    {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: starting the command's process: {e}");
            return 1;
        }
    };
    let pid = child.id() as libc::pid_t;
    // Ctrl-C and SIGTERM: the child's to handle (a training run saves a
    // checkpoint and stops), once each.
    let _ = ctrlc::set_handler(move || {
        // SAFETY: kill(2) on the child's pid; no memory is touched.
        unsafe { libc::kill(pid, libc::SIGINT) };
    });
    let status = match child.wait() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: waiting for the command's process: {e}");
            return 1;
        }
    };
    if let Some(code) = status.code() {
        return code;
    }
    let sig = status.signal().unwrap_or(0);
    let crumb = rsddpg_harness::breadcrumb::read(crumb.path());
    let fmu = if crumb.fmu.is_empty() {
        "the FMU".to_owned()
    } else {
        crumb.fmu
    };
    let at = if crumb.at.is_empty() {
        String::new()
    } else {
        format!(" during {}", crumb.at)
    };
    let command: Vec<String> = std::env::args().skip(1).take(2).collect();
    let kept = if command.first().is_some_and(|c| c == "train") {
        "what finished is kept: `rsddpg train --resume DIR` continues from the last checkpoint"
            .to_owned()
    } else if command == ["study", "run"] {
        "what finished is kept: `rsddpg study run DIR` again resumes the job from its last \
         checkpoint"
            .to_owned()
    } else if !crumb.kept.is_empty() {
        format!("what finished is kept, marked incomplete: {}", crumb.kept)
    } else {
        "nothing after that point was written".to_owned()
    };
    eprintln!(
        "error: the process running {fmu} died from signal {sig} ({}){at}: the FMU crashed (or \
         was killed); {kept}",
        signal_name(sig)
    );
    1
}

#[cfg(not(unix))]
fn supervise() -> i32 {
    std::env::set_var("RSDDPG_NO_SUPERVISOR", "1");
    main();
    0
}

/// The conventional name of a POSIX signal.
fn signal_name(sig: i32) -> &'static str {
    match sig {
        4 => "SIGILL",
        6 => "SIGABRT",
        7 => "SIGBUS",
        8 => "SIGFPE",
        9 => "SIGKILL",
        11 => "SIGSEGV",
        13 => "SIGPIPE",
        15 => "SIGTERM",
        _ => "a signal",
    }
}
