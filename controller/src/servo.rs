//! The classical baseline for the ServoMotor plant (`servo-fmu/`): a
//! sampled PID on the position error with derivative on the measured speed,
//! conditional-integration anti-windup and a feedforward of the plant's
//! command dead zone.
//!
//! Observation `[e, ω]`, e = r − θ \[rad\] the tracking error and ω [rad/s]
//! the shaft speed (the task tracks its reference outside the FMU); command
//! `u ∈ [−1, 1]` (the FMU's `u`, 1 = v_max).
//!
//! ```text
//! v(I)  = kp·e + ki·I − kd·ω                 the PID output
//! C(v)  = v + c·sign(v), C(0) = 0            dead-zone compensation (c = dead_zone_comp)
//! I_k+1 = I_k + e·dt                         unless |C(v(I_k + e·dt))| > 1 (saturated;
//!                                            with AntiWindup::SameSign only if e pushes it further)
//! u     = clip(C(v(I_k+1)), −1, 1)
//! ```
//!
//! # Tuning note
//! The default plant (J = 4e-4 kg·m², K = 0.02 N·m/A, R = 4 Ω,
//! v_max = 6 V, τ_c = 2e-3 N·m, dead zone δ = 0.05), linearised about
//! sliding, is θ/u_eff ≈ a/(s(s + c)) with a = K·v_max/(R·J) = 75 rad/s²
//! per unit of effective command and c = (b + K²/R)/J ≈ 0.28 s⁻¹.
//!
//! **Procedure** (`cargo run --release -p rsddpg-servo-fmu --example
//! tune_pid`, which prints every number below): the servo task's
//! distribution (`tasks/servo.json`): 300 episodes (θ0, r) drawn as the
//! evaluation's Monte Carlo draws them (θ0, r ~ U(−1, 1) rad, ω0 = 0) but
//! from seed 7, which no evaluation uses; the model driven directly (the
//! FMU's code), dt = 0.01 s, 3 s; score = the task's success rate (|θ − r|
//! settled within max(2 %·|e(0)|, 5 mrad) by 1 s), then the median, then
//! the mean settling time. A grid over kp ∈ [4, 40], kd ∈ [0.3, 2],
//! ki ∈ [0, 300], c ∈ {0, 0.025, 0.05} and both [`AntiWindup`] schemes
//! (12 936 candidates), then a pattern search on (kp, kd, ki) from the best
//! grid point of each of the six structural variants; the best refined
//! variant is the default. 1000 more draws (seed 8) only validate it.
//!
//! **Result**: kp = 15.5, kd = 0.8, ki = 11.5, c = 0.05 (= δ),
//! [`AntiWindup::Saturated`]: 100 % success (300/300), settling time median
//! 0.18 s, mean 0.251 s, p95 0.47 s, max 0.53 s; on the validation draws
//! 100 % (1000/1000), median 0.18 s. The earlier gains (kp = 8, kd = 0.8,
//! ki = 2, no compensation, SameSign; tuned on a single 1 rad step) reach
//! 71 % on the same draws: 68 of 300 never settle. A 1 rad step from rest
//! settles in 0.34 s ([`SERVO_PID_STEP_SETTLING`]) with an overshoot of
//! 0.107 rad ([`SERVO_PID_STEP_OVERSHOOT`]) and |e| = 1.3 mrad after 2 s.
//!
//! **Why**: success is decided by the stick zone. From rest the shaft moves
//! only when the effective command beats Coulomb friction,
//! τ_c·R/(K·v_max) ≈ 0.067, plus, uncompensated, the dead zone: P alone
//! stops anywhere within 0.117/kp of the setpoint, 15 mrad at kp = 8, three
//! times the 5 mrad floor that bands every step below 0.25 rad, and a small
//! integral needs seconds to break away. With c = δ the compensation
//! inverts the dead zone exactly (the effective command is v for
//! |v| ≤ 1 − δ) and at kp = 15.5 the stick zone is 0.067/15.5 = 4.3 mrad,
//! inside the floor. kd = 0.8 gives the velocity loop a time constant of
//! 1/(a·kd) ≈ 17 ms (kd·a·dt = 0.6 < 2: stable at dt = 0.01 s) and the
//! small-signal loop a damping ratio a·kd/(2·√(a·kp)) ≈ 0.88; in saturation
//! the switching line e = (kd/kp)·ω brakes late enough for medium steps to
//! be near time-optimal (the median |e(0)| is ≈ 0.6 rad) at the cost of an
//! overshoot on the largest ones, which their 2 % band absorbs. The
//! structure matters less than the gains: every variant reaches 100 % once
//! kp is high (without compensation at kp ≈ 20–23, median 0.19 s); the
//! compensation buys 10 ms of median, and Saturated (no integration while
//! braking at full reverse command) a lower mean and final error than
//! SameSign. A large integral does not help: the best grid points with
//! ki = 80, 150, 300 have medians of 0.28, 0.31, 0.30 s. The servo crate's
//! `pid_settles_a_1_rad_step_through_the_fmu` test checks the 1 rad step
//! through the packaged FMU and the harness.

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
    /// Dead-zone compensation c ≥ 0 (command units): the command is
    /// v + c·sign(v) for the PID output v ≠ 0 (v = 0: 0), before the clip.
    /// c = the plant's dead zone δ inverts it exactly: the effective command
    /// is then v for every |v| ≤ 1 − δ, with no jump at v = 0 (the step of
    /// ±c lands inside the dead zone). Default 0.05, the default plant's δ
    /// (the tuner's choice among 0, 0.025, 0.05); 0 is the plain PID.
    pub dead_zone_comp: f64,
    /// When the integral is held. Default [`AntiWindup::Saturated`] (the
    /// tuner's choice).
    pub anti_windup: AntiWindup,
    /// The sample time \[s\] the integral advances by per `act`.
    pub dt: f64,
    /// The error integral [rad·s].
    pub integral: f64,
}

/// The anti-windup scheme of [`ServoPid`] (conditional integration): when
/// the error integral is held instead of advanced. Either way it is decided
/// on the command with the advanced integral, before the clip.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AntiWindup {
    /// Hold while the command is saturated and the error drives it further
    /// into saturation (same sign); integrate when the error pulls it out
    /// (e.g. while braking at full reverse command).
    SameSign,
    /// Hold whenever the command is saturated, whatever the error's sign.
    Saturated,
}

/// The settling time \[s\] of a 1 rad step from rest the default gains
/// achieve on the default plant (2 % band, dt = 0.01 s; the first sample
/// from which the error stays in the band, as the task counts it:
/// `rsddpg evaluate --task tasks/servo.json`'s nominal run is this step):
/// stated here, checked by the servo crate's test through the FMU
/// (measured 0.34 s by the tuner and the test, whose output prints it).
pub const SERVO_PID_STEP_SETTLING: f64 = 0.34;

/// The largest overshoot \[rad\] of that 1 rad step the test accepts
/// (measured 0.107 rad: the task-tuned gains brake late on large steps,
/// module docs).
pub const SERVO_PID_STEP_OVERSHOOT: f64 = 0.11;

impl Default for ServoPid {
    /// The gains and options tuned on the servo task's distribution
    /// (module docs), dt = 0.01 s.
    fn default() -> Self {
        ServoPid {
            kp: 15.5,
            ki: 11.5,
            kd: 0.8,
            dead_zone_comp: 0.05,
            anti_windup: AntiWindup::Saturated,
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
        let raw = self.compensate(self.kp * e + self.ki * next - self.kd * w);
        // Conditional integration: hold the integral while the command is
        // saturated (and, for SameSign, the error would drive it deeper).
        let hold = raw.abs() > 1.0
            && match self.anti_windup {
                AntiWindup::SameSign => raw.signum() == e.signum(),
                AntiWindup::Saturated => true,
            };
        let integral = if hold { self.integral } else { next };
        let u = self.compensate(self.kp * e + self.ki * integral - self.kd * w);
        let u = if u.is_finite() {
            u.clamp(-1.0, 1.0)
        } else {
            0.0
        };
        (u, integral)
    }

    /// The dead-zone feedforward: v + c·sign(v), and 0 for v = 0.
    fn compensate(&self, v: f64) -> f64 {
        if v == 0.0 {
            v
        } else {
            v + self.dead_zone_comp.copysign(v)
        }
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
/// e = r − θ is −obs\[0\]. What `--controller servo-pid` runs on the servo task.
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

    /// A PID with these gains and options, the default dt.
    fn pid(kp: f64, ki: f64, kd: f64, c: f64, anti_windup: AntiWindup) -> ServoPid {
        ServoPid {
            kp,
            ki,
            kd,
            dead_zone_comp: c,
            anti_windup,
            ..ServoPid::default()
        }
    }

    #[test]
    fn anti_windup_holds_the_integral_while_saturated() {
        for aw in [AntiWindup::SameSign, AntiWindup::Saturated] {
            for c in [0.0, 0.05] {
                let mut pid = pid(8.0, 2.0, 0.8, c, aw);
                let mut u = [0.0];
                for _ in 0..100 {
                    pid.act(&[1.0, 0.0], &mut u);
                }
                assert_eq!(u[0], 1.0);
                assert_eq!(pid.integral, 0.0, "kp·e = 8 saturates: no integration");
                pid.act(&[0.05, 0.0], &mut u);
                assert!(pid.integral > 0.0 && u[0] < 1.0, "{aw:?}, c = {c}");
            }
        }
    }

    #[test]
    fn the_schemes_differ_while_braking() {
        // e > 0 but the speed term saturates the command negative (braking
        // at full reverse): SameSign integrates (the error pulls the
        // command out of saturation), Saturated holds.
        let obs = [0.1, 5.0]; // kp·e − kd·ω = 0.8 − 4 = −3.2
        let mut same = pid(8.0, 2.0, 0.8, 0.05, AntiWindup::SameSign);
        let mut sat = pid(8.0, 2.0, 0.8, 0.05, AntiWindup::Saturated);
        let (mut ua, mut ub) = ([0.0], [0.0]);
        same.act(&obs, &mut ua);
        sat.act(&obs, &mut ub);
        assert_eq!((ua[0], ub[0]), (-1.0, -1.0));
        assert!((same.integral - 0.1 * 0.01).abs() < 1e-15);
        assert_eq!(sat.integral, 0.0);
        // Unsaturated, both integrate alike.
        let (mut a, mut b) = (same, sat);
        a.integral = 0.0;
        b.integral = 0.0;
        a.act(&[0.01, 0.0], &mut ua);
        b.act(&[0.01, 0.0], &mut ub);
        assert_eq!((a.integral, ua), (b.integral, ub));
        assert!(a.integral > 0.0);
    }

    #[test]
    fn dead_zone_compensation_adds_c_in_the_direction_of_the_output() {
        let mut p = pid(2.0, 0.0, 0.0, 0.05, AntiWindup::Saturated);
        let mut u = [0.0];
        for (e, want) in [
            (0.01, 0.07),
            (-0.01, -0.07),
            (0.0, 0.0),
            (0.4, 0.85),
            (0.6, 1.0),
        ] {
            p.act(&[e, 0.0], &mut u);
            assert!((u[0] - want).abs() < 1e-15, "e = {e}: u = {}", u[0]);
        }
        // c = 0 is the plain PID.
        let mut q = pid(2.0, 0.0, 0.0, 0.0, AntiWindup::Saturated);
        q.act(&[0.01, 0.0], &mut u);
        assert!((u[0] - 0.02).abs() < 1e-15);
        // The saturation (anti-windup) is judged on the compensated command:
        // kp·e = 0.96 plus c = 0.05 saturates, so the integral holds.
        let mut r = pid(2.0, 1.0, 0.0, 0.05, AntiWindup::Saturated);
        r.act(&[0.48, 0.0], &mut u);
        assert_eq!((u[0], r.integral), (1.0, 0.0));
    }

    #[test]
    fn compensation_by_the_dead_zone_inverts_it() {
        // The plant's dead zone δ (servo_motor::model::Params::
        // effective_command): u_eff = 0 for |u| ≤ δ, else u − δ·sign(u).
        let delta = 0.05;
        let eff = |u: f64| {
            let u = u.clamp(-1.0, 1.0);
            if u.abs() <= delta {
                0.0
            } else {
                u - delta.copysign(u)
            }
        };
        let mut p = pid(1.0, 0.0, 0.0, delta, AntiWindup::SameSign);
        let mut u = [0.0];
        for k in -95..=95 {
            let v = k as f64 / 100.0; // the PID output kp·e, |v| ≤ 1 − δ
            p.act(&[v, 0.0], &mut u);
            assert!(
                (eff(u[0]) - v).abs() < 1e-12,
                "v = {v}: u_eff {}",
                eff(u[0])
            );
        }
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
