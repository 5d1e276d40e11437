//! rsddpg-trainer: RS-DDPG, DDPG and TD3 (SPEC §3) trained through an
//! [`rsddpg_harness::Env`] (the QuadrotorAttitude FMU, or any environment
//! of the same interface).

pub mod agent;
pub mod config;
pub mod kernel;
pub mod nn;
pub mod optim;
pub mod replay;

pub use config::{Config, Preset, RewardKind};

/// Why training failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The configuration is invalid.
    #[error("config: {0}")]
    Config(String),
}
