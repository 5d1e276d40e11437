//! rsddpg-quadrotor: what is the quadrotor's own above the generic
//! evaluation ([`rsddpg_eval`]): the SPEC §4 scenarios and the evidence of
//! the paper's reproduction.
//!
//! Code map:
//! - [`runner`]: one episode of a controller on a [`runner::Plant`], and
//!   the lockstep runner (up to [`LANES`] plants per worker, one batched
//!   controller call per step) on [`rsddpg_eval::parallel::par_blocks`].
//! - [`scenario`]: the named scenarios (nominal, monte-carlo,
//!   random-disturbance, periodic-disturbance, inertia, and the real loop's
//!   sensor-noise, actuator-lag, latency, deployment): their initial
//!   states, FMU parameters, loop delays and metric windows.
//! - [`summary`]: the per-scenario JSON summary and the CSV tables.
//! - [`sweep`]: the inertia-uncertainty grid.
//! - [`figures`]: the paper's figures: `learning` (Figs 1–2 from training
//!   runs), `scenario` (Figs 3–11 from evaluation results), `latency`.
//! - [`pipeline`]: the evaluation half of `rsddpg reproduce`.
//! - [`report`]: `REPORT.md`, generated from a results folder (`layout`:
//!   the folder and its scan; `format`; `tables`; `claims` against
//!   [`report::Verdicts`]; `real_loop`).
//! - [`fmu`]: the QuadrotorAttitude FMU as a [`runner::Plant`].
//! - [`plant`]: the plant's names as the MDP sees them (observed, scored,
//!   actuated, initial-state variables; the step, the nominal state, the
//!   scale c), its `EnvSpec`, and the built-in task ([`plant::task`]).
//! - `testenv`: `ToyPlant`, a pure-Rust stand-in for the FMU in
//!   tests (this crate's unit tests, or the `testenv` feature).
//!
//! Invariants: every number in a table, JSON summary or report comes from
//! a simulation through [`runner::run_episode`], metrics on the plant's
//! true state, the controller on its observation; a run's result depends
//! only on its controller, its [`runner::RunSpec`] and the episode options,
//! never on the worker that ran it or the number of workers.

pub mod figures;
pub mod floor;
pub mod fmu;
pub mod pipeline;
pub mod plant;
pub mod report;
pub mod runner;
pub mod scenario;
pub mod summary;
pub mod sweep;
mod task_agreement;
#[cfg(any(test, feature = "testenv"))]
pub mod testenv;

pub use fmu::FmuPlant;
pub use plant::task;
pub use rsddpg_eval::{EvalError, RunMetrics};
pub use runner::{
    run_all, run_all_lanes, run_episode, run_lockstep, ControllerSource, EpisodeOptions, Plant,
    RunResult, RunSpec, Trace, LANES,
};
pub use scenario::{Scenario, ScenarioOptions, ScenarioPlan};
pub use summary::Summary;
