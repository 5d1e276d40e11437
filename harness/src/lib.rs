//! rsddpg-harness: a Rust FMI 2.0 and 3.0 Co-Simulation importer, and the
//! environment that training and evaluation run through.
//!
//! Code map:
//! - [`model_description`]: modelDescription.xml → typed structures.
//! - [`fmu`]: [`Fmu`] — the extracted archive, its description, the loaded
//!   binary (shared by every instance; removed when the last one drops).
//! - `ffi`, `ffi3`: the raw FMI 2.0 and 3.0 C ABIs and their resolved
//!   function tables (private).
//! - `logger` + csrc/logger_shim.c: the variadic logger callback, formatted
//!   in C, collected per instance in Rust.
//! - [`instance`]: [`Instance`] — RAII over one component, one type for
//!   both ABIs (`instance/fmi2.rs`, `instance/fmi3.rs`); FMI status becomes
//!   `Result` there, once.
//! - [`env`](mod@env): the [`Env`] trait; [`fmu_env`]: [`FmuEnv`], an `Env` over an
//!   instance, configured by [`EnvSpec`].
//! - [`breadcrumb`]: where the process is (the FMU, the run), for a
//!   supervisor that reports a crash.
//! - [`delay`]: a co-simulation master's exchange delay ([`DelayLine`]),
//!   shared by `simulate --controller-delay` and the evaluation.
//! - [`simulate`](mod@simulate): whole runs with feedback, a zero-order-hold
//!   input table and start values → a [`Trace`] (CSV + JSON sidecar).
//!
//! Invariants: no fmi2* / fmi3* function is called outside `instance/` /
//! `fmu.rs`;
//! an `Instance` never outlives its library (it holds an `Fmu`); the logger
//! environment and callback struct outlive fmi2FreeInstance.

pub mod breadcrumb;
pub mod delay;
pub mod env;
pub mod error;
mod ffi;
mod ffi3;
pub mod fmu;
pub mod fmu_env;
pub mod instance;
mod logger;
pub mod model_description;
pub mod simulate;

pub use delay::{DelayFill, DelayLine, Exchange};
pub use env::{Env, ParamInfo};
pub use error::{Error, Result, Status};
pub use fmu::Fmu;
pub use fmu_env::{EnvSnapshot, EnvSpec, FmuEnv};
pub use instance::{FmuState, Instance, InstanceOptions};
pub use logger::{LogMessage, LogMessages};
pub use model_description::{Fmi3Scalar, Fmi3Type, ModelDescription};
pub use simulate::{
    simulate, simulate_instance, simulate_instance_on_grid, simulate_on_grid, EarlyStop, Feedback,
    InputTable, Law, SimOptions, StepGrid, Trace,
};
