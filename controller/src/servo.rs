//! The classical baseline for the ServoMotor plant (`servo-fmu/`): a
//! sampled PID on the position error with derivative on the measured speed
//! and conditional-integration anti-windup.
//!
//! Observation `[e, ω]`, e = r − θ \[rad\] the tracking error and ω [rad/s]
//! the shaft speed (the task tracks its reference outside the FMU); command
//! `u ∈ [−1, 1]` (the FMU's `u`, 1 = v_max).
//!
//! ```text
//! I_k+1 = I_k + e·dt        unless the unclipped command is saturated and e pushes it further
//! u     = clip(kp·e + ki·I_k+1 − kd·ω, −1, 1)
//! ```
//!
//! # Tuning note
//! Tuned on the FMU's default plant (J = 4e-4 kg·m², K = 0.02 N·m/A,
//! R = 4 Ω, v_max = 6 V, τ_c = 2e-3 N·m, dead zone 0.05): linearised
//! about sliding, the plant is θ/u ≈ a/(s(s + c)) with a = K·v_max/(R·J) =
//! 75 rad/s² per unit command and c = (b + K²/R)/J ≈ 0.28 s⁻¹. With kp = 8
//! a 1 rad step starts deep in saturation (the anti-windup matters), and
//! kd = 0.8 gives the velocity loop a time constant of 1/(a·kd) ≈ 17 ms
//! (kd·a·dt = 0.6 < 2: stable at dt = 0.01 s) and a braking phase without
//! overshoot. Coulomb friction plus the dead zone need ≈ 0.12 of command to
//! move the shaft: P alone would leave up to 0.12/kp = 15 mrad, so a small
//! integral (ki = 2) removes it without a stick-slip limit cycle. The gains
//! are the best of a grid search over kp ∈ [1, 10], kd ∈ [0.1, 0.8],
//! ki ∈ [0, 40] on the 1 rad step (dt = 0.01 s, 3 s), by 2 % settling time
//! among the gains whose final error is below 2 mrad (`cargo run --release
//! -p rsddpg-servo-fmu --example tune_pid`): 0.36 s, no overshoot, final
//! error 0.1 mrad. The servo crate's `pid_settles_a_1_rad_step_through_the_fmu`
//! test checks [`SERVO_PID_STEP_SETTLING`] through the packaged FMU and the
//! harness.

use crate::Controller;

/// The servo PID with anti-windup; state: the error integral.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoPid {
    /// Proportional gain [1/rad].
    pub kp: f64,
    /// Integral gain [1/(rad·s)].
    pub ki: f64,
    /// Derivative gain on the measured speed [s/rad].
    pub kd: f64,
    /// The sample time [s] the integral advances by per `act`.
    pub dt: f64,
    /// The error integral [rad·s].
    pub integral: f64,
}

/// The settling time [s] of a 1 rad step from rest the default gains
/// achieve on the default plant (2 % band, dt = 0.01 s): stated here,
/// checked by the servo crate's test through the FMU (measured: see the
/// test's output).
pub const SERVO_PID_STEP_SETTLING: f64 = 0.4;

impl Default for ServoPid {
    /// The gains tuned on the default plant (module docs), dt = 0.01 s.
    fn default() -> Self {
        ServoPid {
            kp: 8.0,
            ki: 2.0,
            kd: 0.8,
            dt: 0.01,
            integral: 0.0,
        }
    }
}

impl ServoPid {
    /// The command and the integral after this sample, for `[e, ω]`.
    fn law(&self, obs: &[f64]) -> (f64, f64) {
        let (e, w) = (obs[0], obs[1]);
        let next = self.integral + e * self.dt;
        let raw = self.kp * e + self.ki * next - self.kd * w;
        // Conditional integration: hold the integral while the command is
        // saturated and the error would drive it deeper.
        let integral = if raw.abs() > 1.0 && raw.signum() == e.signum() {
            self.integral
        } else {
            next
        };
        let u = self.kp * e + self.ki * integral - self.kd * w;
        let u = if u.is_finite() {
            u.clamp(-1.0, 1.0)
        } else {
            0.0
        };
        (u, integral)
    }
}

impl Controller for ServoPid {
    fn name(&self) -> &str {
        "servo-pid"
    }

    fn act(&mut self, obs: &[f64], u: &mut [f64]) {
        let (cmd, integral) = self.law(obs);
        self.integral = integral;
        u[0] = cmd;
    }

    fn peek(&mut self, obs: &[f64], u: &mut [f64]) {
        u[0] = self.law(obs).0;
    }

    fn reset(&mut self) {
        self.integral = 0.0;
    }
}

/// [`ServoPid`] on a task file's observation `[θ − r, ω]` (tasks/servo.json:
/// the error is measured − setpoint, as every task's is): the PID's
/// e = r − θ is −obs[0]. What `--controller servo-pid` runs on the servo task.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ServoPidTask(pub ServoPid);

impl ServoPidTask {
    fn pid_obs(obs: &[f64]) -> [f64; 2] {
        [-obs[0], obs[1]]
    }
}

impl Controller for ServoPidTask {
    fn name(&self) -> &str {
        "servo-pid"
    }

    fn act(&mut self, obs: &[f64], u: &mut [f64]) {
        self.0.act(&Self::pid_obs(obs), u);
    }

    fn peek(&mut self, obs: &[f64], u: &mut [f64]) {
        self.0.peek(&Self::pid_obs(obs), u);
    }

    fn reset(&mut self) {
        self.0.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anti_windup_holds_the_integral_while_saturated() {
        let mut c = ServoPid::default();
        let mut u = [0.0];
        for _ in 0..100 {
            c.act(&[1.0, 0.0], &mut u);
        }
        assert_eq!(u[0], 1.0);
        assert_eq!(c.integral, 0.0, "kp·e = 8 saturates: no integration");
        c.act(&[0.05, 0.0], &mut u);
        assert!(c.integral > 0.0 && u[0] < 1.0);
    }

    #[test]
    fn the_task_form_sees_the_error_with_the_tasks_sign() {
        let (mut a, mut b) = (ServoPid::default(), ServoPidTask::default());
        let (mut ua, mut ub) = ([0.0], [0.0]);
        for k in 0..50 {
            let e = 0.3 - 0.01 * k as f64; // r − θ
            a.act(&[e, 0.1], &mut ua);
            b.act(&[-e, 0.1], &mut ub);
            assert_eq!(ua, ub);
        }
    }

    #[test]
    fn peek_does_not_advance_and_reset_clears() {
        let mut c = ServoPid::default();
        let mut u = [0.0];
        c.act(&[0.1, 0.0], &mut u);
        let i = c.integral;
        c.peek(&[0.1, 0.0], &mut u);
        assert_eq!(c.integral, i);
        c.reset();
        assert_eq!(c.integral, 0.0);
        c.act(&[f64::NAN, 0.0], &mut u);
        assert_eq!(u[0], 0.0);
    }
}
