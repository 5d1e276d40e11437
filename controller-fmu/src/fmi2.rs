//! The FMI 2.0 Co-Simulation C ABI of the RsddpgController FMU: the 34
//! exported `fmi2*` functions, emitted by [`rsddpg_fmi2::export_fmi2!`] for
//! [`Controller`](crate::Controller) (each body
//! one delegation into the shared panic guard and an instance method, see
//! [`rsddpg_fmi2::export`]), and the FMI C types, re-exported from
//! [`rsddpg_fmi2::ffi`] for in-process importers and tests.
//!
//! (The plant crate `rsddpg-fmu` emits the same symbols for its own model:
//! no binary may link both crates — "duplicate symbol: fmi2DoStep".)

#![allow(non_snake_case)]

pub use rsddpg_fmi2::ffi::*;

rsddpg_fmi2::export_fmi2!(crate::Controller);
// The same model behind the FMI 3.0 ABI (one binary, a 2.0 and a 3.0
// package: `cargo xtask fmu`).
rsddpg_fmi2::export_fmi3!(crate::Controller);
