//! rsddpg-trainer: RS-DDPG, DDPG and TD3 (SPEC §3) trained through an
//! [`rsddpg_harness::Env`]: a task over an FMU, or any environment of the
//! same interface (the tests use [`toy::DoubleIntegrator`]).
//!
//! # Use
//! ```no_run
//! use rsddpg_trainer::{train, Config, Preset, TrainOptions};
//! # fn main() -> Result<(), rsddpg_trainer::TrainError> {
//! let cfg = Config::resolve(Some("rs-ddpg"), None, &["episodes=20".into()])?;
//! let mut env = rsddpg_trainer::toy::DoubleIntegrator::default();
//! # let cfg = Config { obs_scale: vec![1.0, 1.0], eval_nominal: None, ..cfg };
//! let summary = train(&cfg, &mut env, "results/runs/demo".as_ref(), TrainOptions::default())?;
//! println!("best eval return {:?}", summary.best_eval.map(|e| e.mean_return));
//! # Ok(()) }
//! ```
//!
//! # Code map
//! - [`config`]: `Config` (every hyperparameter, SPEC defaults) and the presets.
//! - [`train`](mod@train): the loop (numbered steps), run directory, resume.
//! - [`agent`]: networks, targets, optimisers, one update.
//! - [`actor`]: the actor's output head (exact at the setpoint).
//! - [`nn`]: MLP parameters, batched forward/backward, single-sample forward.
//! - [`kernel`]: the matrix-product backends (AVX-512 kernel by default).
//! - [`optim`]: Adam, gradient clipping, Polyak averaging.
//! - [`replay`]: the ring buffer and minibatch sampling.
//! - [`task`]: rewards, observation scaling, settling time.
//! - [`plant`]: training on a variant of the plant (fixed and randomised FMU parameters).
//! - [`evaluate`]: evaluation episodes and the task metrics.
//! - [`checkpoint`]: the binary checkpoint format and atomic writes.
//! - [`bench`](mod@bench): throughput measurements for `rsddpg bench train`.
//! - [`toy`]: a 1-D double integrator behind the `Env` trait.
//!
//! Invariants: the actor acts and is evaluated through the controller
//! crate's `dense_raw`, so a saved policy behaves bit for bit as in
//! training; a run is a pure function of its config and seed (no clock,
//! deterministic single-threaded kernels).

pub mod actor;
pub mod agent;
pub mod bench;
pub mod checkpoint;
pub mod config;
pub mod evaluate;
pub mod kernel;
pub mod nn;
pub mod optim;
pub mod plant;
pub mod replay;
pub mod task;
pub mod toy;
pub mod train;

pub use config::{Config, Confirm, PrecShape, Preset, RewardKind, SelectOn};
pub use evaluate::EvalResult;
pub use kernel::Backend;
pub use train::{resume, run_config, train, Progress, RunSummary, TrainOptions};

use std::path::PathBuf;

/// Why training failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The configuration is invalid.
    #[error("config: {0}")]
    Config(String),
    /// The environment failed.
    #[error("environment: {0}")]
    Env(Box<dyn std::error::Error + Send + Sync>),
    /// A file could not be written or read. (The cause is in the message,
    /// not chained as a `source`, so `{:#}` prints it once.)
    #[error("{}: {cause}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
    /// A checkpoint is unreadable or inconsistent.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// A loss became NaN or infinite.
    #[error(
        "training diverged: {what} is {value} at episode {episode}, step {step}; \
         the run directory keeps the last good checkpoint (lower the learning rates or enable grad_clip)"
    )]
    Diverged {
        /// Episode (1-based).
        episode: usize,
        /// Step within the episode (1-based).
        step: usize,
        /// Which loss.
        what: String,
        /// Its value.
        value: f64,
    },
}
