//! rsddpg-harness: loads FMI 2.0 Co-Simulation FMUs and drives them.
//!
//! (Importer, simulation and `FmuEnv` land with issue #3; `Env` is the
//! interface the trainer and the evaluation code are written against.)

pub mod env;

pub use env::Env;
