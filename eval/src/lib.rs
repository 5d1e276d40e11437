//! rsddpg-eval: the evaluation protocol of SPEC §4 and the evidence it makes.
//!
//! Code map:
//! - [`metrics`]: settling time (the task crate's, applied to ‖η‖ and to
//!   single axes), overshoot, IAE/ITAE, effort, windowed RMS and peak —
//!   pure functions on sampled signals.
//! - [`stats`]: percentiles and means over runs (a never-settled run is
//!   +∞): `rsddpg_task::stats`, re-exported.
//! - [`runner`]: one episode of a controller on a [`runner::Plant`], and the
//!   parallel runner (one plant and one controller per worker thread).
//! - [`scenario`]: the named scenarios (nominal, monte-carlo,
//!   random-disturbance, periodic-disturbance, inertia, and the real loop's
//!   sensor-noise, actuator-lag, latency, deployment): their initial
//!   states, FMU parameters, loop delays and metric windows.
//! - [`summary`]: the per-scenario JSON summary and the CSV tables.
//! - [`task`]: the evaluation of any setpoint task on any `Env` (a task
//!   file's Monte Carlo over its initial states and setpoints, its nominal
//!   case): success, settling, tracking error, mean |u|, TV(u) per run, the
//!   summary and the per-run CSV.
//! - [`sweep`]: the inertia-uncertainty grid.
//! - [`curves`]: reading training runs (`curve.csv`, and the reward from
//!   `config.json`).
//! - [`figures`]: the paper's figures: `learning` (Figs 1–2 from training
//!   runs), `scenario` (Figs 3–11 from evaluation results).
//! - [`plot`]: the figure building blocks (figure, panel, heatmap) as PNG,
//!   drawn with a vendored font.
//! - [`pipeline`]: the evaluation half of `rsddpg reproduce`.
//! - [`report`]: `REPORT.md`, generated from a results folder (`layout`:
//!   the folder and its scan; `format`; `tables`; `claims` against
//!   [`report::Verdicts`]).
//! - [`fmu`]: the QuadrotorAttitude FMU as a [`runner::Plant`].
//! - `testenv`: small pure-Rust stand-in plants for tests, the quadrotor's
//!   and a one-axis setpoint task's (compiled for this crate's unit tests,
//!   or with the `testenv` feature).
//!
//! Invariants: every number in a table, JSON summary or report comes from a
//! simulation through [`runner::run_episode`] (the quadrotor's scenarios)
//! or [`task::run_task_episode`] (any task), metrics on the plant's true
//! state, the controller on its observation; a run's result depends only
//! on its controller, its [`runner::RunSpec`] or [`task::TaskSpec`] and the
//! episode options or [`task::TaskProtocol`], never on the worker that ran
//! it or the number of workers (both runners schedule through one
//! `par_blocks`).

pub mod curves;
pub mod figures;
pub mod fmu;
pub mod jobs;
pub mod metrics;
pub mod pipeline;
pub mod plot;
pub mod report;
pub mod runner;
pub mod scenario;
pub mod stats;
pub mod summary;
pub mod sweep;
pub mod task;
#[cfg(any(test, feature = "testenv"))]
pub mod testenv;

pub use fmu::FmuPlant;
pub use metrics::RunMetrics;
pub use runner::{
    run_all, run_all_lanes, run_episode, run_lockstep, ControllerSource, EpisodeOptions, Plant,
    RunResult, RunSpec, Trace, LANES,
};
pub use scenario::{Scenario, ScenarioOptions, ScenarioPlan};
pub use summary::Summary;
pub use task::{
    evaluate_task, run_task_all, run_task_episode, TaskEvaluation, TaskMetrics, TaskProtocol,
    TaskRun, TaskSpec, TaskSummary,
};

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
    /// A scenario name that is not one of [`Scenario::ALL`].
    #[error("unknown scenario {0:?} (known: nominal, monte-carlo, random-disturbance, periodic-disturbance, inertia, sensor-noise, actuator-lag, latency, deployment)")]
    UnknownScenario(String),
    /// Inconsistent options or inputs.
    #[error("{0}")]
    Invalid(String),
}

impl EvalError {
    /// Wraps a plant error.
    pub fn env(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        EvalError::Env(Box::new(e))
    }

    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| EvalError::Io { path, source }
    }

    pub(crate) fn csv(path: impl Into<PathBuf>) -> impl FnOnce(csv::Error) -> Self {
        let path = path.into();
        move |source| EvalError::Csv { path, source }
    }

    pub(crate) fn json(path: impl Into<PathBuf>) -> impl FnOnce(serde_json::Error) -> Self {
        let path = path.into();
        move |source| EvalError::Json { path, source }
    }
}
