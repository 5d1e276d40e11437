//! The control-environment interface that training and evaluation run through.
//!
//! `Env` is deliberately small: an episode starts from an initial state (one
//! value per observation, in SI units, not scaled) plus parameter overrides,
//! and each `step` applies one action for one control step `dt()`. Rewards are
//! not part of the environment: they are a function of the observation chosen
//! by the trainer (SPEC §2), so the same environment serves every preset.
//!
//! Invariant: implementations write into caller-provided slices, so a training
//! loop can run without allocating per step.

/// What an environment says about a parameter that an episode reset may
/// override ([`Env::param_info`]): enough to check a value before training.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamInfo {
    /// A Real parameter (else Integer, Enumeration or Boolean: whole
    /// numbers only).
    pub real: bool,
    /// The default value (the model description's start).
    pub start: Option<f64>,
    /// The declared minimum.
    pub min: Option<f64>,
    /// The declared maximum.
    pub max: Option<f64>,
}

/// A fixed-size, deterministic control environment.
pub trait Env {
    /// The error type of a failed reset or step.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Number of observation values.
    fn obs_dim(&self) -> usize;
    /// Number of action values (each in [-1, 1]).
    fn act_dim(&self) -> usize;
    /// Control (communication) step, s.
    fn dt(&self) -> f64;

    /// Starts a new episode at `x0` (`x0_dim()` values, SI units) with the
    /// given parameter overrides (name, value), which replace the defaults for
    /// this episode only. Writes the first observation into `obs`.
    fn reset(
        &mut self,
        x0: &[f64],
        params: &[(&str, f64)],
        obs: &mut [f64],
    ) -> Result<(), Self::Error>;

    /// Holds `action` (`act_dim()` values) for one step of `dt()` and writes
    /// the next observation into `obs`.
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<(), Self::Error>;

    /// Number of true-state values ([`Env::state`]). Default: the
    /// observation is the true state (`obs_dim()`).
    fn state_dim(&self) -> usize {
        self.obs_dim()
    }

    /// Writes the true state after the last reset or step (`state_dim()`
    /// values, SI units): what a task scores (reward, settling, every
    /// metric), as opposed to the observation, which is what a controller
    /// sees (through a sensor that may be noisy). An environment whose
    /// observation is its state writes the observation again.
    fn state(&mut self, out: &mut [f64]) -> Result<(), Self::Error>;

    /// Number of values [`Env::reset`] takes as `x0`. Default: one per
    /// observation (a plant whose initial state is its observation). A task
    /// over an FMU (rsddpg-task's `TaskEnv`) takes its initial-state
    /// parameters followed by its setpoints.
    fn x0_dim(&self) -> usize {
        self.obs_dim()
    }

    /// How many of the leading [`Env::state`] values are the tracked errors
    /// (the "angles" η the settling metric and the reward's first term
    /// score); the rest are the rates ω. Default: the first half.
    fn error_dim(&self) -> usize {
        self.state_dim() / 2
    }

    /// Whether the last [`Env::step`] ended the episode in a true terminal
    /// state (a task's termination bounds: the plant left the region the
    /// task allows). Not a time limit: a learner must not bootstrap
    /// through it, and a run that ends so has not settled. False after
    /// [`Env::reset`]; after a terminal step the episode must not go on.
    /// Default: never (episodes end only at their time limit).
    fn terminated(&self) -> bool {
        false
    }

    /// Describes the parameter `name` that [`Env::reset`] may override, or
    /// says why it cannot be overridden (unknown, not a parameter, …). The
    /// default: an environment without parameters.
    fn param_info(&self, name: &str) -> Result<ParamInfo, String> {
        Err(format!("the environment has no parameter {name:?}"))
    }
}
