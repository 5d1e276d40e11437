//! rsddpg-controller: attitude controllers for inference.
//!
//! Everything here maps an observation of the QuadrotorAttitude plant
//! (φ, θ, ψ [rad], p, q, r [rad/s]) to a command u ∈ [−1, 1]³ (SPEC §1–2):
//! the learned policy (an MLP loaded from a policy file, no trainer needed),
//! and the classical baselines of SPEC §4 (PD and a PX4-style cascade).
//!
//! Invariant: controllers never allocate in `act`, and every command they
//! return is finite and inside [−1, 1].

pub mod classical;
pub mod policy;

pub use classical::{Cascade, Pd, Zero};
pub use policy::{Activation, Layer, Policy, PolicyError, PolicyFile};

/// A feedback controller: observation in, command out.
pub trait Controller {
    /// A short name for tables and plots ("pd", "cascade", "rs-ddpg", ...).
    fn name(&self) -> &str;
    /// Writes the command for observation `obs` into `u`
    /// (`obs.len()` = 6 and `u.len()` = 3 for the quadrotor).
    fn act(&mut self, obs: &[f64], u: &mut [f64]);
    /// Clears any internal state before a new episode (default: none).
    fn reset(&mut self) {}
}

/// Builds a controller from a command-line word: `zero`, `pd`, `cascade`,
/// or a path to a policy JSON file.
pub fn from_spec(spec: &str) -> Result<Box<dyn Controller + Send>, PolicyError> {
    Ok(match spec {
        "zero" => Box::new(Zero),
        "pd" => Box::new(Pd::default()),
        "cascade" => Box::new(Cascade::default()),
        path => Box::new(Policy::load(path)?),
    })
}
