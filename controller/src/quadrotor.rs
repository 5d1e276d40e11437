//! The quadrotor's classical laws (docs/spec.md §4): PD and a PX4-style
//! cascade on the attitude observation (φ, θ, ψ \[rad\], p, q, r
//! \[rad/s\]) to the command u ∈ [−1, 1]³, and [`Law`], their names as a
//! command-line word and as a residual policy's base law.

use serde::{Deserialize, Serialize};

use crate::{clip_unit, Controller};

/// A law of this module by name: `--controller pd|cascade`, a residual
/// policy's `"base": "pd"|"cascade"` (default gains).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Law {
    /// [`Pd`] with the default gains.
    Pd,
    /// [`Cascade`] with the default gains.
    Cascade,
}

impl Law {
    /// Every law, in the order messages list them.
    pub const ALL: [Law; 2] = [Law::Pd, Law::Cascade];
    /// The (observations, commands) the laws are written for.
    pub const DIMS: (usize, usize) = (6, 3);

    /// The law's word.
    pub fn name(self) -> &'static str {
        match self {
            Law::Pd => "pd",
            Law::Cascade => "cascade",
        }
    }

    /// The law a word names, if any.
    pub fn from_name(word: &str) -> Option<Law> {
        Law::ALL.into_iter().find(|l| l.name() == word)
    }

    /// The words, comma-separated (for messages).
    pub fn names() -> String {
        Law::ALL.map(Law::name).join(", ")
    }

    /// The law with its default gains, as a controller.
    pub fn controller(self) -> Box<dyn Controller + Send> {
        match self {
            Law::Pd => Box::new(Pd::default()),
            Law::Cascade => Box::new(Cascade::default()),
        }
    }

    /// The default-gain law's command for `obs` (no state: the same as
    /// [`Law::controller`]'s `act`).
    pub fn act(self, obs: &[f64], u: &mut [f64]) {
        match self {
            Law::Pd => Pd::default().act(obs, u),
            Law::Cascade => Cascade::default().act(obs, u),
        }
    }
}

/// PD on the Euler angles: u = clip(−Kp·η − Kd·ω, −1, 1), per axis.
///
/// The gains (SPEC §4) are in command units per rad and per rad/s; with the
/// default torque limits they settle the nominal state in about 0.7 / 0.87 /
/// 0.91 s per axis.
#[derive(Debug, Clone, Copy)]
pub struct Pd {
    /// Proportional gain per axis, 1/rad.
    pub kp: [f64; 3],
    /// Derivative gain per axis, s/rad.
    pub kd: [f64; 3],
}

impl Default for Pd {
    fn default() -> Self {
        Self {
            kp: [2.4, 2.4, 8.32],
            kd: [0.6, 0.6, 2.08],
        }
    }
}

impl Controller for Pd {
    fn name(&self) -> &str {
        Law::Pd.name()
    }
    fn act(&mut self, obs: &[f64], u: &mut [f64]) {
        for i in 0..3 {
            u[i] = clip_unit(-self.kp[i] * obs[i] - self.kd[i] * obs[i + 3]);
        }
    }
}

/// A PX4-style cascade: an outer angle P loop produces a rate setpoint
/// (limited to `rate_max`), an inner rate P loop turns the rate error into
/// the command.
///
/// ω_sp = clip(−K_angle·η, ±rate_max);  u = clip(K_rate·(ω_sp − ω), −1, 1).
#[derive(Debug, Clone, Copy)]
pub struct Cascade {
    /// Angle-loop gain per axis, (rad/s)/rad.
    pub k_angle: [f64; 3],
    /// Rate-loop gain per axis, command per rad/s.
    pub k_rate: [f64; 3],
    /// Rate-setpoint limit per axis, rad/s (PX4's MC_*RATE_MAX role).
    pub rate_max: [f64; 3],
}

impl Default for Cascade {
    fn default() -> Self {
        Self {
            k_angle: [6.5, 6.5, 4.5],
            k_rate: [0.6, 0.6, 2.08],
            rate_max: [3.8, 3.8, 3.5],
        }
    }
}

impl Controller for Cascade {
    fn name(&self) -> &str {
        Law::Cascade.name()
    }
    fn act(&mut self, obs: &[f64], u: &mut [f64]) {
        for i in 0..3 {
            let rate_sp = (-self.k_angle[i] * obs[i]).clamp(-self.rate_max[i], self.rate_max[i]);
            u[i] = clip_unit(self.k_rate[i] * (rate_sp - obs[i + 3]));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pd_is_the_spec_law_and_saturates() {
        let mut pd = Pd::default();
        let mut u = [0.0; 3];
        pd.act(&[0.1, -0.1, 0.01, 0.2, 0.0, -0.1], &mut u);
        assert!((u[0] - (-0.24 - 0.12)).abs() < 1e-15);
        assert!((u[1] - 0.24).abs() < 1e-15);
        assert!((u[2] - (-0.0832 + 0.208)).abs() < 1e-15);
        pd.act(&[3.0, -3.0, 0.0, 0.0, 0.0, 0.0], &mut u);
        assert_eq!(u, [-1.0, 1.0, 0.0]);
    }

    #[test]
    fn cascade_limits_the_rate_setpoint() {
        let mut c = Cascade::default();
        let mut u = [0.0; 3];
        // A huge angle error asks for at most rate_max; at that rate the
        // command is zero.
        let obs = [10.0, 0.0, 0.0, -c.rate_max[0], 0.0, 0.0];
        c.act(&obs, &mut u);
        assert!(u[0].abs() < 1e-12);
    }

    #[test]
    fn the_names_round_trip_and_the_laws_are_the_structs() {
        for l in Law::ALL {
            assert_eq!(Law::from_name(l.name()), Some(l));
            let (obs, mut a, mut b) = ([0.1, -0.2, 0.3, 0.4, -0.5, 0.6], [0.0; 3], [0.0; 3]);
            l.act(&obs, &mut a);
            l.controller().act(&obs, &mut b);
            assert_eq!(a, b);
        }
        assert_eq!(Law::from_name("zero"), None);
        assert_eq!(serde_json::to_string(&Law::Cascade).unwrap(), "\"cascade\"");
    }

    #[test]
    fn nan_observation_gives_a_valid_command() {
        let mut u = [9.0; 3];
        Pd::default().act(&[f64::NAN; 6], &mut u);
        assert_eq!(u, [0.0; 3]);
    }
}
