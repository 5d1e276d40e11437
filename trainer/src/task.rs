//! The control task's pieces that live outside the environment (SPEC §2,
//! §4): the rewards, the observation scaling, and the settling time.
//!
//! For any environment the first half of the observation is taken as the
//! "angles" η and the second half as the "rates" ω (for the quadrotor
//! (φ, θ, ψ) and (p, q, r); for a 1-D double integrator position and
//! velocity).

use crate::config::{Config, RewardKind};

/// ‖η‖ and ‖ω‖ of an observation.
#[inline]
pub fn error_norms(obs: &[f64]) -> (f64, f64) {
    let h = obs.len() / 2;
    let n = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    (n(&obs[..h]), n(&obs[h..]))
}

/// ‖η‖ of an observation.
#[inline]
pub fn angle_error(obs: &[f64]) -> f64 {
    error_norms(obs).0
}

/// The reward for arriving at observation `obs` (SPEC §2):
/// exponential w_η·exp(−k_η‖η‖) + w_ω·exp(−k_ω‖ω‖) (+ w_p·exp(−k_p‖η‖),
/// the optional precision term), or quadratic −(q_η‖η‖² + q_ω‖ω‖²).
#[inline]
pub fn reward(cfg: &Config, obs: &[f64]) -> f64 {
    let (e, w) = error_norms(obs);
    match cfg.reward {
        RewardKind::Exponential => {
            let r = cfg.w_eta * (-cfg.k_eta * e).exp() + cfg.w_omega * (-cfg.k_omega * w).exp();
            if cfg.w_prec > 0.0 {
                r + cfg.w_prec * (-cfg.k_prec * e).exp()
            } else {
                r
            }
        }
        RewardKind::Quadratic => -(cfg.q_eta * e * e + cfg.q_omega * w * w),
    }
}

/// The setpoint observation: level hover, every output zero (SPEC §2).
/// The one place that names the setpoint: the actor's exact-zero correction
/// ([`crate::actor`]) is taken about [`setpoint_input`] of it.
pub fn setpoint(obs_dim: usize) -> Vec<f64> {
    vec![0.0; obs_dim]
}

/// The network input at the setpoint: [`scale_obs`] of [`setpoint`].
pub fn setpoint_input(cfg: &Config, obs_dim: usize) -> Vec<f32> {
    let mut x = vec![0.0f32; obs_dim];
    scale_obs(&setpoint(obs_dim), &cfg.obs_scale, &mut x);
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
