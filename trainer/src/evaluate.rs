//! Evaluation during training (SPEC §3): deterministic episodes (no noise)
//! of the current actor from a fixed set of full-difficulty initial states,
//! scored by the run's reward and by the reward-independent task metrics of
//! SPEC §4 (success = settled within `success_time`; median settling time).

use crate::config::Config;
use crate::nn::Mlp;
use crate::task::{angle_error, clip_unit, median, reward, scale_obs, settling_time};
use crate::TrainError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rsddpg_harness::Env;
use serde::{Deserialize, Serialize};

/// The result of one evaluation. In JSON a non-finite number is `null`:
/// for a settling time that means "never settled" (infinite).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalResult {
    /// Mean episode return over the states (the run's reward).
    #[serde(with = "nonfinite::nan")]
    pub mean_return: f64,
    /// Fraction of states that settled within `success_time`.
    pub success: f64,
    /// Median settling time, s (infinite when most did not settle).
    #[serde(with = "nonfinite::inf")]
    pub median_settling_time: f64,
    /// Return per state.
    #[serde(with = "nonfinite::nan_vec")]
    pub returns: Vec<f64>,
    /// Settling time per state, s (infinite = never settled).
    #[serde(with = "nonfinite::inf_vec")]
    pub settling_times: Vec<f64>,
}

/// JSON has no infinities: non-finite values are written as `null` and read
/// back as +∞ (`inf`) or NaN (`nan`).
mod nonfinite {
    use serde::{Deserialize, Deserializer, Serializer};

    fn ser<S: Serializer>(x: f64, s: S) -> Result<S::Ok, S::Error> {
        if x.is_finite() {
            s.serialize_f64(x)
        } else {
            s.serialize_none()
        }
    }

    fn ser_vec<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        let o: Vec<Option<f64>> = v.iter().map(|x| x.is_finite().then_some(*x)).collect();
        serde::Serialize::serialize(&o, s)
    }

    macro_rules! module {
        ($name:ident, $vec:ident, $missing:expr) => {
            pub mod $name {
                use super::*;
                pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
                    ser(*x, s)
                }
                pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
                    Ok(Option::<f64>::deserialize(d)?.unwrap_or($missing))
                }
            }
            pub mod $vec {
                use super::*;
                pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
                    ser_vec(v, s)
                }
                pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
                    Ok(Vec::<Option<f64>>::deserialize(d)?
                        .into_iter()
                        .map(|x| x.unwrap_or($missing))
                        .collect())
                }
            }
        };
    }
    module!(inf, inf_vec, f64::INFINITY);
    module!(nan, nan_vec, f64::NAN);
}

/// The evaluation states: `eval_states` draws of c ⊙ U(−1, 1) from
/// `eval_seed` (the same for every variant and seed), then `eval_nominal`.
pub fn eval_states(cfg: &Config) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.eval_seed);
    let mut v: Vec<Vec<f64>> = (0..cfg.eval_states)
        .map(|_| {
            cfg.obs_scale
                .iter()
                .map(|c| c * rng.gen_range(-1.0..1.0))
                .collect()
        })
        .collect();
    if let Some(n) = &cfg.eval_nominal {
        v.push(n.clone());
    }
    v
}

/// Runs one deterministic `episode_steps`-long episode per state with the
/// actor's single-sample forward (the controller crate's `dense_raw`, so
/// exactly what the saved policy does).
pub fn evaluate<E: Env>(
    cfg: &Config,
    actor: &Mlp<f32>,
    env: &mut E,
    states: &[Vec<f64>],
) -> Result<EvalResult, TrainError> {
    let (od, ad) = (env.obs_dim(), env.act_dim());
    let mut obs = vec![0.0f64; od];
    let mut x = vec![0.0f32; od];
    let mut u = vec![0.0f64; ad];
    let mut bufs = [
        vec![0.0f32; actor.max_width()],
        vec![0.0f32; actor.max_width()],
    ];
    let mut eta = Vec::with_capacity(cfg.episode_steps + 1);
    let floor = cfg.settle_floor_deg.to_radians();
    let mut returns = Vec::with_capacity(states.len());
    let mut settling = Vec::with_capacity(states.len());
    for x0 in states {
        env.reset(x0, &[], &mut obs)
            .map_err(|e| TrainError::Env(Box::new(e)))?;
        eta.clear();
        eta.push(angle_error(&obs));
        let mut ret = 0.0;
        for _ in 0..cfg.episode_steps {
            scale_obs(&obs, &cfg.obs_scale, &mut x);
            let y = actor.forward_one(&x, &mut bufs);
            for (ui, yi) in u.iter_mut().zip(y) {
                *ui = clip_unit(f64::from(*yi));
            }
            env.step(&u, &mut obs)
                .map_err(|e| TrainError::Env(Box::new(e)))?;
            ret += reward(cfg, &obs);
            eta.push(angle_error(&obs));
        }
        returns.push(ret);
        settling.push(settling_time(&eta, env.dt(), floor));
    }
    let n = states.len().max(1) as f64;
    Ok(EvalResult {
        mean_return: returns.iter().sum::<f64>() / n,
        success: settling.iter().filter(|t| **t <= cfg.success_time).count() as f64 / n,
        median_settling_time: median(&settling),
        returns,
        settling_times: settling,
    })
}
