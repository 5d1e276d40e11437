//! The control task's pieces that live outside the environment (SPEC §2,
//! §4): the rewards, the observation scaling, and the settling time.
//!
//! Every reward and metric is computed on the environment's TRUE state
//! ([`rsddpg_harness::Env::state`]), never on the observation a controller
//! sees (a plant's measured outputs, which may be noisy). For any
//! environment the first half of the state is taken as the "angles" η and
//! the second half as the "rates" ω (for an attitude the three angles and
//! the three body rates; for a 1-D double integrator position and velocity).
//!
//! The network input is [`network_input`]: the scaled observation, then the
//! action history (`action_history` = k: the last k commands sent, newest
//! first, [`push_command`]).

use crate::config::{Config, PrecShape, RewardKind};

/// ‖η‖ and ‖ω‖ of a true state whose first `n_err` values are the
/// tracked errors η ([`Env::error_dim`](rsddpg_harness::Env::error_dim)).
#[inline]
pub fn error_norms(state: &[f64], n_err: usize) -> (f64, f64) {
    let n = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    (n(&state[..n_err]), n(&state[n_err..]))
}

/// ‖η‖ of a true state (its first `n_err` values).
#[inline]
pub fn angle_error(state: &[f64], n_err: usize) -> f64 {
    error_norms(state, n_err).0
}

/// The reward for arriving at the true state `obs` (SPEC §2):
/// exponential w_η·exp(−k_η‖η‖) + w_ω·exp(−k_ω‖ω‖) (+ w_p·exp(−k_p‖η‖),
/// the optional precision term, or w_p·exp(−(k_p‖η‖)²) with `prec_shape`
/// gauss), or quadratic −(q_η‖η‖² + q_ω‖ω‖²).
/// η is the first half of `state` (the tracked errors; [`reward_split`]
/// for another split).
#[inline]
pub fn reward(cfg: &Config, state: &[f64]) -> f64 {
    reward_split(cfg, state, state.len() / 2)
}

/// [`reward`] with η the first `n_err` values of `state`.
#[inline]
pub fn reward_split(cfg: &Config, state: &[f64], n_err: usize) -> f64 {
    let (e, w) = error_norms(state, n_err);
    match cfg.reward {
        RewardKind::Exponential => {
            let r = cfg.w_eta * (-cfg.k_eta * e).exp() + cfg.w_omega * (-cfg.k_omega * w).exp();
            if cfg.w_prec > 0.0 {
                let x = cfg.k_prec * e;
                r + cfg.w_prec
                    * match cfg.prec_shape {
                        PrecShape::Exp => (-x).exp(),
                        PrecShape::Gauss => (-x * x).exp(),
                    }
            } else {
                r
            }
        }
        RewardKind::Quadratic => -(cfg.q_eta * e * e + cfg.q_omega * w * w),
    }
}

/// The smoothness penalties of one step, for every reward form:
/// w_du·Σᵢ (u_i − u_prev,i)² + w_u·‖u‖², `u` the command sent at this step
/// and `u_prev` the one before it (zeros at an episode's first step).
#[inline]
pub fn command_penalty(cfg: &Config, u: &[f64], u_prev: &[f64]) -> f64 {
    let mut p = 0.0;
    if cfg.w_du > 0.0 {
        let du: f64 = u.iter().zip(u_prev).map(|(a, b)| (a - b) * (a - b)).sum();
        p += cfg.w_du * du;
    }
    if cfg.w_u > 0.0 {
        p += cfg.w_u * u.iter().map(|a| a * a).sum::<f64>();
    }
    p
}

/// The reward of one step: [`reward`] of the true state the step arrived at,
/// minus the [`command_penalty`] of the command that led there (exactly
/// [`reward`] when both penalties are off).
#[inline]
pub fn step_reward(cfg: &Config, state: &[f64], n_err: usize, u: &[f64], u_prev: &[f64]) -> f64 {
    let r = reward_split(cfg, state, n_err);
    if cfg.w_du > 0.0 || cfg.w_u > 0.0 {
        r - command_penalty(cfg, u, u_prev)
    } else {
        r
    }
}

/// The network input `[obs / c, u_{t−1}, …, u_{t−k}]`: [`scale_obs`] of
/// the observation into `x[..obs.len()]`, then the action history `hist`
/// (k·act_dim values, newest first, unscaled) rounded to f32. With k = 0 it
/// is [`scale_obs`].
#[inline]
pub fn network_input(obs: &[f64], scale: &[f64], hist: &[f64], x: &mut [f32]) {
    rsddpg_controller::policy::network_input(scale, obs, hist, x)
}

/// Makes the command `u` just sent the newest entry of the action history
/// `hist` (k·act_dim values, newest first), dropping the oldest; nothing
/// for k = 0.
#[inline]
pub fn push_command(hist: &mut [f64], u: &[f64]) {
    rsddpg_controller::policy::push_history(hist, u)
}

/// The setpoint observation: level hover, every output zero (SPEC §2).
/// The one place that names the setpoint: the actor's exact-zero correction
/// ([`crate::actor`]) is taken about [`setpoint_input`] of it.
pub fn setpoint(obs_dim: usize) -> Vec<f64> {
    vec![0.0; obs_dim]
}

/// The network input at the setpoint ("error zero"): [`network_input`] of
/// [`setpoint`] with an all-zero action history (`act_dim` values per
/// history step).
pub fn setpoint_input(cfg: &Config, obs_dim: usize, act_dim: usize) -> Vec<f32> {
    let mut x = vec![0.0f32; cfg.input_dim(obs_dim, act_dim)];
    let hist = vec![0.0; cfg.action_history * act_dim];
    network_input(&setpoint(obs_dim), &cfg.obs_scale, &hist, &mut x);
    x
}

/// The network input: `obs / c` computed in f64 and rounded to f32, exactly
/// as the controller crate's `Policy::act` does.
#[inline]
pub fn scale_obs(obs: &[f64], scale: &[f64], x: &mut [f32]) {
    for ((xi, o), c) in x.iter_mut().zip(obs).zip(scale) {
        *xi = (o / c) as f32;
    }
}

/// Clips a command to [−1, 1], NaN to 0: the controller crate's rule for
/// turning a policy output into a command (`Policy::act`).
#[inline]
pub fn clip_unit(x: f64) -> f64 {
    if x.is_nan() {
        0.0
    } else {
        x.clamp(-1.0, 1.0)
    }
}

/// Settling time (SPEC §4) of a sampled trajectory of ‖η‖ at times
/// 0, dt, 2dt, …: the first t after which ‖η‖ stays within
/// max(0.02·‖η(0)‖, floor) until the end; `f64::INFINITY` if the last
/// sample is outside (a NaN counts as outside). The one implementation is
/// [`rsddpg_task::settling_time_dt`], shared with rsddpg-eval.
#[inline]
pub fn settling_time(eta_norm: &[f64], dt: f64, floor: f64) -> f64 {
    rsddpg_task::settling_time_dt(eta_norm, dt, floor)
}

/// The median (mean of the middle two for an even count); NaN if empty.
/// Infinite values (unsettled runs) sort last. [`rsddpg_task::stats::median`].
#[inline]
pub fn median(values: &[f64]) -> f64 {
    rsddpg_task::stats::median(values)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Preset;

    #[test]
    fn rewards_at_hover_and_away() {
        // The SPEC reward (without the default precision term).
        let c = Config {
            w_prec: 0.0,
            ..Preset::RsDdpg.config()
        };
        assert_eq!(reward(&c, &[0.0; 6]), 2.0);
        // With it (the default w_prec = 1): one more at hover.
        assert_eq!(reward(&Preset::RsDdpg.config(), &[0.0; 6]), 3.0);
        let r = reward(&c, &[0.1, 0.0, 0.0, 0.0, 0.5, 0.0]);
        assert!((r - ((-0.5f64).exp() + (-0.5f64).exp())).abs() < 1e-12);
        let q = Preset::Td3.config();
        assert_eq!(reward(&q, &[0.0; 6]), 0.0);
        assert!((reward(&q, &[0.1, 0.0, 0.0, 0.0, 0.5, 0.0]) + (0.1 + 0.25)).abs() < 1e-12);
    }

    #[test]
    fn precision_term_adds_a_narrow_peak_at_zero() {
        let c = Config {
            w_prec: 0.5,
            k_prec: 60.0,
            ..Preset::RsDdpg.config()
        };
        assert_eq!(reward(&c, &[0.0; 6]), 2.5);
        let r = reward(&c, &[0.01, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let want = (-0.05f64).exp() + 1.0 + 0.5 * (-0.6f64).exp();
        assert!((r - want).abs() < 1e-12);
        // The quadratic penalty (baselines, no-exp ablation) ignores it.
        let q = Config {
            w_prec: 0.5,
            ..Preset::Td3.config()
        };
        assert_eq!(reward(&q, &[0.0; 6]), 0.0);
    }

    #[test]
    fn a_gaussian_precision_term_is_flat_at_the_setpoint() {
        let g = Config {
            w_prec: 0.5,
            k_prec: 60.0,
            prec_shape: PrecShape::Gauss,
            ..Preset::RsDdpg.config()
        };
        assert_eq!(reward(&g, &[0.0; 6]), 2.5);
        let at = |c: &Config, x: f64| reward(c, &[x, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let want = (-0.05f64).exp() + 1.0 + 0.5 * (-0.36f64).exp();
        assert!((at(&g, 0.01) - want).abs() < 1e-12);
        // Slope at zero: the angle term's alone (−w_η·k_η = −5), where the
        // exp shape adds −w_p·k_p = −30.
        let h = 1e-7;
        let slope = |c: &Config| (at(c, h) - at(c, 0.0)) / h;
        assert!((slope(&g) + 5.0).abs() < 1e-3, "{}", slope(&g));
        let e = Config {
            prec_shape: PrecShape::Exp,
            ..g.clone()
        };
        assert!((slope(&e) + 35.0).abs() < 1e-3, "{}", slope(&e));
    }

    #[test]
    fn smoothness_penalties_by_hand_in_every_reward_form() {
        let s = [0.1, 0.0, 0.0, 0.0, 0.5, 0.0];
        let (u, up) = ([0.5, -0.25, 0.0], [0.25, 0.25, -1.0]);
        for base in [Preset::RsDdpg.config(), Preset::Td3.config()] {
            let base = Config { w_du: 0.0, ..base };
            let r = reward(&base, &s);
            // Off: exactly the state reward.
            assert_eq!(step_reward(&base, &s, 3, &u, &up), r);
            let c = Config {
                w_du: 2.0,
                w_u: 0.5,
                ..base
            };
            // Σ du² = 0.0625 + 0.25 + 1 = 1.3125; ‖u‖² = 0.3125.
            let want = r - (2.0 * 1.3125 + 0.5 * 0.3125);
            assert!((step_reward(&c, &s, 3, &u, &up) - want).abs() < 1e-12);
            // The first step: u_{−1} = 0.
            let first = r - (2.0 * 0.3125 + 0.5 * 0.3125);
            assert!((step_reward(&c, &s, 3, &u, &[0.0; 3]) - first).abs() < 1e-12);
        }
    }

    #[test]
    fn the_input_is_the_scaled_observation_then_the_newest_commands() {
        let mut hist = vec![0.0; 2 * 3];
        push_command(&mut hist, &[0.1, 0.2, 0.3]);
        push_command(&mut hist, &[0.4, 0.5, 0.6]);
        assert_eq!(hist, [0.4, 0.5, 0.6, 0.1, 0.2, 0.3]);
        push_command(&mut hist, &[0.7, 0.8, 0.9]);
        assert_eq!(hist, [0.7, 0.8, 0.9, 0.4, 0.5, 0.6]);
        let mut x = vec![0.0f32; 2 + 6];
        network_input(&[1.0, -3.0], &[2.0, 3.0], &hist, &mut x);
        assert_eq!(x, [0.5, -1.0, 0.7, 0.8, 0.9, 0.4, 0.5, 0.6]);
        // k = 0: the history is empty and push does nothing.
        let mut none: Vec<f64> = vec![];
        push_command(&mut none, &[1.0]);
        let mut x0 = vec![0.0f32; 2];
        network_input(&[1.0, -3.0], &[2.0, 3.0], &none, &mut x0);
        assert_eq!(x0, [0.5, -1.0]);
        // The setpoint input: zeros everywhere, history included.
        let c = Config {
            action_history: 2,
            ..Config::default()
        };
        assert_eq!(setpoint_input(&c, 6, 3), vec![0.0f32; 12]);
    }

    #[test]
    fn settling_by_hand() {
        // Band max(0.02, 0.05) = 0.05: last sample above it is index 2 → t = 3·dt.
        let e = [1.0, 0.5, 0.06, 0.04, 0.05, 0.01];
        assert!((settling_time(&e, 0.1, 0.05) - 0.3).abs() < 1e-12);
        assert_eq!(settling_time(&[1.0, 0.5, 0.2], 0.1, 0.05), f64::INFINITY);
        assert_eq!(settling_time(&[0.01, 0.0], 0.1, 0.05), 0.0);
        assert_eq!(median(&[3.0, f64::INFINITY, 1.0]), 3.0);
        assert_eq!(median(&[1.0, 2.0]), 1.5);
        assert_eq!(
            median(&[1.0, f64::INFINITY, f64::INFINITY, 2.0]),
            f64::INFINITY
        );
    }

    #[test]
    fn the_preset_enum_is_the_task_crates_list() {
        let names: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
        assert_eq!(names, rsddpg_task::PRESETS);
    }
}
