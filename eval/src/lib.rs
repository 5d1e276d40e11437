//! rsddpg-eval: the evaluation of any control task and the evidence it
//! makes, with no plant of its own.
//!
//! Code map:
//! - [`task`]: the evaluation of any setpoint task on any `Env` (a task
//!   file's Monte Carlo over its initial states and setpoints, its nominal
//!   case): success, settling, tracking error, mean |u|, TV(u) per run, the
//!   summary, the per-run CSV and the traces.
//! - [`parallel`]: the one scheduler of parallel runs (blocks of indices
//!   on the rayon pool, results in index order whatever the workers).
//! - [`metrics`]: settling time (the task crate's, applied to a norm and to
//!   single channels), overshoot, IAE/ITAE, effort, windowed RMS and peak —
//!   pure functions on sampled signals.
//! - [`stats`]: percentiles and means over runs (a never-settled run is
//!   +∞): `rsddpg_task::stats`, re-exported.
//! - [`curves`]: reading training runs (`curve.csv`, and the reward from
//!   `config.json`).
//! - [`jobs`]: a study job's attempt records and wall time.
//! - [`plot`]: the figure building blocks (figure, panel, heatmap) as PNG,
//!   drawn with a vendored font.
//! - `testenv`: a small pure-Rust one-axis setpoint plant behind `Env`
//!   for tests (this crate's unit tests, or the `testenv` feature).
//!
//! A plant's own scenarios, figures and report build on these, in a crate
//! of that plant's above this one.
//!
//! Invariants: every number in a task summary comes from a simulation
//! through [`task::run_task_episode`], metrics on the plant's true state,
//! the controller on its observation; a run's result depends only on its
//! controller, its [`task::TaskSpec`] and the [`task::TaskProtocol`],
//! never on the worker that ran it or the number of workers
//! ([`parallel::par_blocks`]).

pub mod curves;
pub mod jobs;
pub mod metrics;
pub mod parallel;
pub mod plot;
pub mod stats;
pub mod task;
#[cfg(any(test, feature = "testenv"))]
pub mod testenv;

pub use metrics::RunMetrics;
pub use task::{
    evaluate_task, run_task_all, run_task_episode, RunsJournal, TaskEvaluation, TaskMetrics,
    TaskProtocol, TaskRun, TaskSpec, TaskSummary,
};

use std::path::Path;
use std::path::PathBuf;

/// Why an evaluation, a figure or a report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The plant failed to start, reset or step.
    #[error("plant: {0}")]
    Env(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// A controller could not be built.
    #[error(transparent)]
    Controller(#[from] rsddpg_controller::PolicyError),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A CSV file could not be read or written.
    #[error("{path}: {source}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: csv::Error,
    },
    /// A JSON file could not be read or parsed.
    #[error("{path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: serde_json::Error,
    },
    /// A figure could not be drawn.
    #[error("figure {path}: {reason}")]
    Plot {
        /// The PNG file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// Inconsistent options or inputs.
    #[error("{0}")]
    Invalid(String),
}

impl EvalError {
    /// Wraps a plant error.
    pub fn env(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        EvalError::Env(Box::new(e))
    }

    /// The error of a failed read or write of `path`.
    pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| EvalError::Io { path, source }
    }

    /// The error of a failed CSV read or write of `path`.
    pub fn csv(path: impl Into<PathBuf>) -> impl FnOnce(csv::Error) -> Self {
        let path = path.into();
        move |source| EvalError::Csv { path, source }
    }

    /// The error of a failed JSON read or parse of `path`.
    pub fn json(path: impl Into<PathBuf>) -> impl FnOnce(serde_json::Error) -> Self {
        let path = path.into();
        move |source| EvalError::Json { path, source }
    }
}

/// A CSV writer on a new file at `path`, creating its folder.
pub fn csv_writer(path: &Path) -> Result<csv::Writer<std::fs::File>, EvalError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(EvalError::io(dir))?;
    }
    let f = std::fs::File::create(path).map_err(EvalError::io(path))?;
    Ok(csv::Writer::from_writer(f))
}

/// Writes `bytes` to `path`, creating its folder.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), EvalError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(EvalError::io(dir))?;
    }
    std::fs::write(path, bytes).map_err(EvalError::io(path))
}
