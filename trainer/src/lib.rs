//! rsddpg-trainer: RS-DDPG, DDPG and TD3 (SPEC §3) trained through an
//! [`rsddpg_harness::Env`] (the QuadrotorAttitude FMU, or any environment
//! of the same interface).

pub mod agent;
pub mod bench;
pub mod config;
pub mod kernel;
pub mod nn;
pub mod optim;
pub mod replay;
pub mod task;

pub use config::{Config, Preset, RewardKind};

/// Why training failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The configuration is invalid.
    #[error("config: {0}")]
    Config(String),
    /// The environment failed.
    #[error("environment: {0}")]
    Env(Box<dyn std::error::Error + Send + Sync>),
}
