//! The RsddpgController FMU: any rsddpg controller — a trained policy
//! file for any task, or a named law of the controller crate — as an FMI
//! 2.0 / 3.0 Co-Simulation FMU, so that a co-simulation master (fmpy,
//! OMSimulator, OSP libcosim, …) can close the loop around the plant's FMU.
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
//! - [`variables`]: the [`Law`]s, the variable row, [`variables::FixedTable`]
//!   (the binary's own table, for an instance without a task io) and
//!   [`variables::IoTable`], the table generated from a policy's task io
//!   (any plant: inputs = the io's inputs, outputs = the plant inputs it
//!   drives, setpoints = tunable parameters), each with its GUID. Which one
//!   an instance has is decided by its `policy.json`.
//! - the plant module below: the fixed table this binary exports,
//!   [`Table`] (the plant's state in, its commands out, its named laws
//!   with their gains). The one place the crate names a plant.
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
pub mod quadrotor;
pub mod variables;

pub use variables::Law;

/// The fixed table the binary exports.
pub type Table = quadrotor::Table;
/// The controller the binary exports.
pub type Controller = instance::RsddpgController<Table>;
/// One instance of it.
pub type Instance = instance::Instance<Table>;
/// A saved state of it.
pub type Snapshot = instance::Snapshot<Table>;
