//! The QuadrotorAttitude plant of SPEC §1 and its FMI 2.0 Co-Simulation C API.
//!
//! Layers (dependencies point down):
//! - [`fmi2`]: the 34 exported `fmi2*` functions, emitted by one
//!   `rsddpg_fmi2::export_fmi2!` invocation, and the FMI C types.
//! - [`instance`]: [`instance::Plant`], the plant as an FMI slave (the
//!   `rsddpg_fmi2::Model` implementation: sets, gets, the step, parameter
//!   checks, the FMU-state payload). The state machine, argument checks,
//!   logging, FMU-state envelope and panic guard are the shared crate
//!   `rsddpg-fmi2`'s.
//! - [`model_description`]: `modelDescription.xml`, generated from the
//!   variable table.
//! - [`variables`]: the one variable table (names, value references,
//!   causality, start values, units) and the GUID derived from it.
//! - [`model`]: the safe plant model (parameters, RK4, actuator clip,
//!   disturbance generator, Euler readout). Use it directly for in-process
//!   simulation: [`model::Model`], [`model::Params`].
//!
//! The crate builds as a `cdylib` (the FMU binary, packaged by
//! `cargo xtask fmu` into `target/fmu/QuadrotorAttitude.fmu`) and as an
//! `rlib` (for tests, the harness and xtask).

pub mod fmi2;
pub mod instance;
pub mod model;
pub mod model_description;
pub mod variables;

pub use model::{DisturbanceMode, Model, ModelError, ParamError, Params};
