//! The RsddpgController FMU: any rsddpg controller — a trained policy
//! file, PD or the cascade — as an FMI 2.0 Co-Simulation FMU, so that a
//! co-simulation master (fmpy, OMSimulator, OSP libcosim, …) can close the
//! loop around `QuadrotorAttitude.fmu`.
//!
//! Layers (dependencies point down):
//! - [`fmi2`]: the 34 exported `fmi2*` functions, emitted by one
//!   `rsddpg_fmi2::export_fmi2!` invocation, and the FMI C types.
//! - [`instance`]: [`instance::RsddpgController`], the controller as an
//!   FMI slave (the `rsddpg_fmi2::Model` implementation): the law (through
//!   `rsddpg_controller::Controller::act`), the resources (`controller.json`,
//!   `policy.json`) read at fmi2Instantiate, sets, gets, the FMU-state
//!   payload. The state machine, argument checks, logging, FMU-state
//!   envelope and panic guard are the shared crate `rsddpg-fmi2`'s.
//! - [`model_description`]: `modelDescription.xml` from the variable table.
//! - [`variables`]: the quadrotor's variable table (inputs `phi theta psi p
//!   q r`, outputs `u_x u_y u_z`, the `law` parameter and the classical
//!   gains, whose defaults are read from the controller crate) and its
//!   GUID; and [`variables::IoTable`], the table generated from a policy's
//!   task io (issue #18: any plant; inputs = the io's inputs, outputs = the
//!   plant inputs it drives, setpoints = tunable parameters), with its own
//!   GUID. Which one an instance has is decided by its `policy.json`.
//! - [`package`]: writing/reading the `.fmu` archive.
//!
//! Sampling semantics: [`instance`] (module docs).
//!
//! Builds as a `cdylib` (the FMU binary) and an `rlib`. Never link the rlib
//! into a binary that also links `rsddpg-fmu` (the plant): both export the
//! `fmi2*` symbols and the link fails with duplicate symbols.

pub mod fmi2;
pub mod instance;
pub mod model_description;
pub mod package;
pub mod variables;

pub use variables::Law;
