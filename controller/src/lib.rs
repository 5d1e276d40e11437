//! rsddpg-controller: controllers for inference.
//!
//! Every controller maps an observation to a command in [−1, 1] per input:
//! the learned policy (an MLP loaded from a policy file, no trainer
//! needed), a tuned PID ([`pid`], `rsddpg baseline`), and the plants' own
//! classical laws by name ([`NamedLaw`]; their module is the plant's).
//! [`servo`] holds the servo's hand-made baseline (the ServoMotor FMU's PID
//! with anti-windup and dead-zone compensation: observation [e, ω], one
//! command). [`io`] is the controller side of a task (issue #18): which
//! plant values a policy reads (raw, minus a setpoint, wrapped) and what its
//! commands mean physically (range and trim), stored in the policy file and
//! shared by the task environment and the controller FMU.
//!
//! Invariant: controllers never allocate in `act`, and every command they
//! return is finite and inside [−1, 1] (`Policy::act_raw`'s physical
//! command: inside its io's output ranges).

pub mod io;
pub mod pid;
pub mod policy;
pub mod quadrotor;
pub mod servo;

pub use io::{wrap_angle, IoInput, IoOutput, IoSetpoint, TaskIo};
pub use pid::{PidFile, PidLaw};
pub use policy::{
    network_input, push_history, Activation, ActorZero, BaseLaw, Layer, Policy, PolicyError,
    PolicyFile, ResidualGate, ZeroForm,
};
/// The classical laws a command-line word or a residual's base names.
pub use quadrotor::Law as NamedLaw;
pub use servo::{AntiWindup, ServoPid, ServoPidTask};

/// The zero command (open loop).
#[derive(Debug, Clone, Copy, Default)]
pub struct Zero;

impl Controller for Zero {
    fn name(&self) -> &str {
        "zero"
    }
    fn act(&mut self, _obs: &[f64], u: &mut [f64]) {
        u.fill(0.0);
    }
}

/// Clips to [−1, 1]; a NaN (which a well-formed observation never gives)
/// becomes 0 so that a controller's output is always a valid command.
pub(crate) fn clip_unit(x: f64) -> f64 {
    if x.is_nan() {
        0.0
    } else {
        x.clamp(-1.0, 1.0)
    }
}

/// A feedback controller: observation in, command out.
pub trait Controller {
    /// A short name for tables and plots ("pd", "servo-pid", "rs-ddpg", ...).
    fn name(&self) -> &str;
    /// Writes the command for observation `obs` into `u` (the lengths are
    /// the controller's io: its task's, or its law's).
    fn act(&mut self, obs: &[f64], u: &mut [f64]);
    /// Writes the commands for `n` observations at once, as for `n`
    /// independent plants stepped in lockstep: `obs` holds the n
    /// observations one after the other, `u` the n commands. Each command is
    /// bit for bit what [`Controller::act`] writes for its observation (a
    /// controller with state across steps keeps it per plant). The default
    /// calls `act` on each; [`Policy`] runs one batched forward pass.
    fn act_batch(&mut self, n: usize, obs: &[f64], u: &mut [f64]) {
        if n == 0 {
            return;
        }
        let (od, ad) = (obs.len() / n, u.len() / n);
        assert!(
            od * n == obs.len() && ad * n == u.len(),
            "act_batch: batch shapes"
        );
        for (o, ui) in obs.chunks_exact(od).zip(u.chunks_exact_mut(ad)) {
            self.act(o, ui);
        }
    }
    /// The command [`Controller::act`] would write for `obs` now, without
    /// advancing the controller's state (a policy's action history): what a
    /// sampled controller's output reads before its first step, e.g. in a
    /// master's initial exchange. Default: `act` (a controller without
    /// state across steps).
    fn peek(&mut self, obs: &[f64], u: &mut [f64]) {
        self.act(obs, u);
    }
    /// Clears any internal state before a new episode (default: none).
    fn reset(&mut self) {}
}

/// Builds a controller from a command-line word: `zero`, a [`NamedLaw`],
/// or a path to a policy JSON file. A word that cannot be meant as a path
/// (no path separator, no `.json`, no such file) is an unknown controller
/// name, not an I/O error: `--controller cascde` says so.
pub fn from_spec(spec: &str) -> Result<Box<dyn Controller + Send>, PolicyError> {
    Ok(match parse_spec(spec)? {
        ControllerSpec::Zero => Box::new(Zero),
        ControllerSpec::Law(law) => law.controller(),
        ControllerSpec::PolicyFile(path) => Box::new(Policy::load(path)?),
    })
}

/// What a command-line controller word names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerSpec<'a> {
    /// `zero`.
    Zero,
    /// A named law.
    Law(NamedLaw),
    /// A policy file's path.
    PolicyFile(&'a str),
}

/// The one rule for a controller word (every tool that takes
/// `--controller` uses it): `zero`, a [`NamedLaw`], or a path; a bare word
/// that is none of these, has no path separator, does not end in `.json`
/// and is not an existing file is [`PolicyError::UnknownController`], not
/// an I/O error.
pub fn parse_spec(spec: &str) -> Result<ControllerSpec<'_>, PolicyError> {
    if let Some(law) = NamedLaw::from_name(spec) {
        return Ok(ControllerSpec::Law(law));
    }
    Ok(match spec {
        "zero" => ControllerSpec::Zero,
        word if !word.contains(std::path::is_separator)
            && !word.to_ascii_lowercase().ends_with(".json")
            && !std::path::Path::new(word).exists() =>
        {
            return Err(PolicyError::UnknownController(word.to_owned()))
        }
        path => ControllerSpec::PolicyFile(path),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_misspelt_controller_name_is_unknown_not_an_io_error() {
        let err = from_spec("zeor").err().expect("zeor is no controller");
        let msg = err.to_string();
        let want = format!(
            "unknown controller 'zeor' ({}, zero, or a policy file)",
            NamedLaw::names()
        );
        assert!(msg.contains(&want), "{msg}");
        assert!(matches!(err, PolicyError::UnknownController(ref w) if w == "zeor"));
        assert!(!msg.starts_with("invalid policy"), "{msg}");
    }

    #[test]
    fn a_missing_policy_path_is_still_an_io_error() {
        for spec in ["no-such-dir/policy", "missing-policy.json"] {
            let err = from_spec(spec).err().expect("no such file");
            assert!(matches!(err, PolicyError::Io { .. }), "{spec}: {err}");
        }
    }

    #[test]
    fn the_builtin_names_build() {
        for spec in std::iter::once("zero").chain(NamedLaw::ALL.map(NamedLaw::name)) {
            assert!(from_spec(spec).is_ok(), "{spec}");
        }
    }
}
