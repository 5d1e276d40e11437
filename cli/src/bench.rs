//! `rsddpg bench train`: gradient updates per second on a filled replay
//! buffer (no environment), the counted FLOPs per update and the achieved
//! GFLOP/s, plus full training steps per second (act, FMU step, store,
//! update) through the FMU. One JSON line per kernel backend.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Subcommand;
use rsddpg_trainer::bench::{bench_env_steps, bench_updates};
use rsddpg_trainer::{Backend, Config};

/// Arguments of `rsddpg bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub what: What,
}

/// What to benchmark.
#[derive(Subcommand, Debug)]
pub enum What {
    /// Training throughput (updates/s, FLOPs, GFLOP/s, env steps/s)
    Train(TrainArgs),
}

/// Arguments of `rsddpg bench train`.
#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    /// Preset whose networks and update are timed
    #[arg(long, value_name = "NAME", default_value = "rs-ddpg")]
    pub preset: String,
    /// Gradient updates to time
    #[arg(long, value_name = "N", default_value_t = 3000)]
    pub updates: usize,
    /// Kernel backend: hand, portable, matrixmultiply, gemm, nalgebra, or
    /// all (one line each; the last three need `--features bench-backends`)
    #[arg(long, value_name = "NAME", default_value = "hand")]
    pub backend: String,
    /// Transitions in the replay buffer
    #[arg(long, value_name = "N", default_value_t = 100_000)]
    pub fill: usize,
    /// Full training steps through the FMU to time (0: skip)
    #[arg(long, value_name = "N", default_value_t = 3000)]
    pub env_steps: usize,
    /// Override a config key (repeatable)
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// The .fmu [default: target/fmu/QuadrotorAttitude.fmu, built if missing]
    #[arg(long, value_name = "PATH")]
    pub fmu: Option<PathBuf>,
}

/// Runs `rsddpg bench`.
pub fn run(args: Args) -> Result<()> {
    match args.what {
        What::Train(a) => train(a),
    }
}

fn train(a: TrainArgs) -> Result<()> {
    let backends: Vec<Backend> = if a.backend == "all" {
        Backend::ALL.to_vec()
    } else {
        match Backend::from_name(&a.backend) {
            Some(b) if b.is_compiled() => vec![b],
            Some(b) => bail!(
                "backend {:?} is not compiled in: build with `--features bench-backends`",
                b.name()
            ),
            None => bail!(
                "unknown backend {:?} (hand, portable, matrixmultiply, gemm, nalgebra, all)",
                a.backend
            ),
        }
    };
    if a.updates == 0 {
        bail!("--updates must be at least 1");
    }
    let base = Config::resolve(Some(&a.preset), None, &a.set)?;
    let mut env = if a.env_steps > 0 {
        Some(crate::train::open_env(a.fmu.as_deref())?)
    } else {
        None
    };
    for be in backends {
        let cfg = Config {
            backend: be,
            ..base.clone()
        };
        let ub = bench_updates(&cfg, cfg.obs_scale.len(), 3, a.updates, a.fill);
        let mut line = serde_json::to_value(&ub)?;
        if let Some(env) = env.as_mut() {
            let sb = bench_env_steps(&cfg, env, a.env_steps)?;
            line["env"] = "fmu".into();
            line["env_steps"] = sb.steps.into();
            line["env_steps_per_s"] = sb.env_steps_per_s.into();
            line["raw_env_steps_per_s"] = sb.raw_env_steps_per_s.into();
        }
        println!("{}", serde_json::to_string(&line)?);
    }
    Ok(())
}
