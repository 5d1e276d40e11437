//! The QuadrotorAttitude plant of SPEC §1 and its FMI 2.0 Co-Simulation C API.
//!
//! Layers (dependencies point down):
//! - [`fmi2`]: the 34 exported `fmi2*` functions and the FMI C types; each
//!   body is one delegation into a panic guard and an [`instance`] method.
//! - [`instance`]: one FMU instance — state machine, argument checks, logging,
//!   FMU-state snapshots and their serialisation.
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
