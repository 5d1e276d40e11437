//! rsddpg-task: the control task (SPEC §2 and §4), defined once for any
//! plant, below the trainer and the evaluation that both use it. A plant's
//! own tables live above it.
//!
//! Code map:
//! - [`taskfile`]: the task file (any FMU as a control task: observations,
//!   actions, targets and setpoints, rates, initial state, reward keys,
//!   success metric), its checks against the model description, and what
//!   it gives the trainer (config defaults), the harness (`EnvSpec`) and
//!   the controller (`TaskIo`); [`env::TaskEnv`], its MDP over any `Env`.
//! - [`settling`]: settling time (the band, the floors, NaN counts as
//!   outside) and success.
//! - [`smoothness`]: the command's steady-state effort (mean |u|) and
//!   total variation per second over 5–10 s (SPEC §4 "The real loop").
//! - [`stats`]: the statistics over runs and seeds (percentiles, median,
//!   mean, sample standard deviation; a never-settled run is +∞).
//! - [`presets`]: the preset names as data, and the groups the paper's
//!   figures compare.
//!
//! Invariant: these are the only definitions of these things in the
//! workspace; `rsddpg-trainer` (learning curves, selection) and
//! `rsddpg-eval` (tables, report) call the same functions, so a training
//! curve's success and settling time are the evaluation's, by construction.

pub mod dead_time;
pub mod env;
pub mod presets;
pub mod settling;
pub mod smoothness;
pub mod stats;
pub mod taskfile;

pub use dead_time::input_dead_time;
pub use env::TaskEnv;
pub use presets::PRESETS;
pub use settling::{
    settling_band, settling_time, settling_time_dt, success, time_inside_band, FLOOR_NOISY,
    FLOOR_NOMINAL, SETTLING_FRACTION, SUCCESS_TIME,
};
pub use smoothness::{u_mean_abs, u_tv};
pub use taskfile::{Residual, Task, TaskError};
