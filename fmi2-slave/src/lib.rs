//! The FMI 2.0 Co-Simulation slave machinery shared by the rsddpg FMUs
//! (the plants in `fmu/` and `servo-fmu/`, the controller in
//! `controller-fmu/`): one implementation of everything that is FMI
//! rather than model.
//!
//! An FMU crate implements [`Model`] (its variables, what a set or a get
//! does, a step, its FMU-state payload) and emits the 34 `fmi2*` C symbols
//! with one line, `rsddpg_fmi2::export_fmi2!(MyModel);`. This crate itself
//! defines no `#[no_mangle]` item, so any crate may link it.
//!
//! Layers (dependencies point down):
//! - [`export`]: the C boundary. The body of every `fmi2*` function, generic
//!   over the model, each one delegation into the panic [`export::guard`]
//!   and an [`Instance`] method; the [`export_fmi2!`] macro that emits the
//!   `#[no_mangle]` wrappers in the FMU crate; the checked raw-pointer
//!   helpers.
//! - [`ffi`]: the FMI 2.0 C types (`fmi2TypesPlatform.h`,
//!   `fmi2FunctionTypes.h`) as Rust items.
//! - [`instance`]: one instance — the state machine of FMI 2.0 states,
//!   argument checks, logging and its categories, variable access by value
//!   reference, FMU-state snapshots — around a [`Model`].
//! - [`snapshot`]: the serialised FMU-state envelope (magic, version,
//!   interface hash, length, checksum) around the model's payload.
//! - [`model_description`]: `modelDescription.xml` from a variable table.
//! - [`table`]: a plant's variable table as data (the row type over the
//!   plant's id enum, lookups, hash and GUID, the plant's model
//!   description): a plant crate keeps only its rows.
//! - [`variables`]: the FMI attribute enums, the [`ScalarVariable`] view a
//!   table row gives, FNV-1a and the GUID derived from a table hash.
//! - [`params`]: a plant's parameter-range error and its check (not FMI,
//!   shared by the plant crates).
//! - [`noise`]: seeded counter-based Gaussian draws on a hold grid (the
//!   plants' sensor noise and random disturbance; not FMI, shared by the
//!   plant crates).
//! - `test_support` (feature `test-support`): the recording logger the FMU
//!   crates' in-process C API tests pass to `fmi2Instantiate`.
//!
//! # Policy (both FMUs)
//! - A call that is not allowed in the current state, an unknown value
//!   reference (or one of another type), a write to an output or to a fixed
//!   parameter after `fmi2ExitInitializationMode`, a value the model refuses,
//!   `h ≤ 0`, a communication point that is not the FMU's time (beyond
//!   [`time_tolerance`]), a step past the stop time, FMU-state bytes that
//!   fail the checks, an unsupported function: **fmi2Error**, a message in
//!   category `logStatusError` naming the function and the reason, **nothing
//!   is changed** (a multi-value set is all-or-nothing) and the instance
//!   **stays usable** in its state.
//! - A panic inside the FMU (a bug) is caught at the C boundary: fmi2Error,
//!   a message, and the instance enters [`MachineState::Error`], where only
//!   `fmi2Reset`, `fmi2SetFMUstate`, `fmi2SetDebugLogging` and
//!   `fmi2FreeInstance` are accepted. (The release profile keeps
//!   `panic = "unwind"` for this.)
//! - Logging: categories [`LOG_CATEGORIES`]. `logStatusError` and
//!   `logStatusWarning` start enabled whatever `loggingOn` says (a refusal
//!   must say why); `logEvents` and `logCalls` start as `loggingOn`.
//!   `fmi2SetDebugLogging` switches the named categories (all of them when
//!   none is named). The importer's variadic logger is always called as
//!   `(env, instanceName, status, category, "%s", message)`.

pub mod export;
pub mod export3;
pub mod ffi;
pub mod instance;
pub mod model_description;
pub mod noise;
#[cfg(feature = "package")]
pub mod package;
pub mod params;
pub mod snapshot;
pub mod table;
#[cfg(feature = "test-support")]
pub mod test_support;
pub mod variables;

pub use instance::{
    refuse, FmiResult, Instance, LogSink, MachineState, Model, NoLog, Refused, Status,
    LOG_CATEGORIES,
};
pub use params::ParamError;
pub use snapshot::Snapshot;
pub use variables::{
    Causality, Fnv64, Initial, ScalarVariable, VarType, Variability, VariableInfo,
};

/// Relative float tolerance used to recognise "the same time instant" when
/// times are accumulated by an importer (communication points, and the
/// plant's hold-grid boundaries and disturbance onset):
/// `1e-9 · max(1, |t|)` seconds. Importers accumulate drift (the compliance
/// checker sent 1.9720000000000015).
pub fn time_tolerance(t: f64) -> f64 {
    1e-9 * t.abs().max(1.0)
}

#[cfg(test)]
mod tests;
