//! Evaluation during training (SPEC §3): deterministic episodes (no noise)
//! of the current actor from a fixed set of full-difficulty initial states,
//! scored by the run's reward and by the reward-independent task metrics of
//! SPEC §4 (success = settled within `success_time`; median settling time),
//! both on the environment's true state ([`Env::state`]); the actor sees the
//! observation and its action history, exactly as in training.

use crate::actor::{ActBuffers, ActorHead};
use crate::config::{Config, SelectOn};
use crate::nn::Mlp;
use crate::task::{angle_error, median, network_input, push_command, settling_time, step_reward};
use crate::TrainError;
use rand::SeedableRng;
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
    /// Return per state (absent in JSON when empty: a summary's
    /// confirmation keeps only the aggregates, [`EvalResult::aggregates`]).
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        with = "nonfinite::nan_vec"
    )]
    pub returns: Vec<f64>,
    /// Settling time per state, s (infinite = never settled; absent when
    /// empty, as `returns`).
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        with = "nonfinite::inf_vec"
    )]
    pub settling_times: Vec<f64>,
    /// Mean |u| over the smoothness window per state (SPEC §4), recorded
    /// when `eval_u_max` is set (NaN: the episode is shorter than the
    /// window, which then does not count against success).
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        with = "nonfinite::nan_vec"
    )]
    pub steady_u: Vec<f64>,
}

impl EvalResult {
    /// The mean return, success and median settling time alone, without
    /// the per-state values (what a run summary's confirmation keeps: its
    /// candidates on 100 states each would be most of the file).
    pub fn aggregates(&self) -> EvalResult {
        EvalResult {
            returns: Vec::new(),
            settling_times: Vec::new(),
            steady_u: Vec::new(),
            ..*self
        }
    }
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
            let mut x0 = vec![0.0; cfg.x0_dim()];
            cfg.draw_x0(None, &mut rng, &mut x0);
            x0
        })
        .collect();
    if let Some(n) = &cfg.eval_nominal {
        v.push(n.clone());
    }
    v
}

/// Whether two success rates differ by at most `z` standard errors of
/// their difference (the pooled two-proportion test over each
/// evaluation's number of states): a difference a few states would undo.
/// Never with `z` 0 or an evaluation without its per-state values.
pub fn success_tied(z: f64, a: &EvalResult, b: &EvalResult) -> bool {
    let (na, nb) = (a.settling_times.len(), b.settling_times.len());
    if z <= 0.0 || na == 0 || nb == 0 {
        return false;
    }
    let (na, nb) = (na as f64, nb as f64);
    let p = (a.success * na + b.success * nb) / (na + nb);
    let se = (p * (1.0 - p) * (1.0 / na + 1.0 / nb)).sqrt();
    (a.success - b.success).abs() <= z * se
}

/// Whether evaluation `new` should replace the selected `old` under the
/// rule `on` (SPEC §3): `task` — higher success, then lower median settling
/// time, then higher mean return; `return` — higher mean return. Success
/// rates within `z` standard errors of each other ([`success_tied`];
/// `select_tie_z`) count as equal; `z` 0 compares them exactly. A NaN
/// return never wins.
pub fn is_better(on: SelectOn, z: f64, new: &EvalResult, old: Option<&EvalResult>) -> bool {
    use std::cmp::Ordering::*;
    if !new.mean_return.is_finite() {
        return false;
    }
    let Some(old) = old else { return true };
    let higher_return = new.mean_return > old.mean_return;
    if on == SelectOn::Return {
        return higher_return;
    }
    // Task and TaskReturn: success first; on a tie, Task asks for the
    // lower median settling time before the return.
    let success = if success_tied(z, new, old) {
        Some(Equal)
    } else {
        new.success.partial_cmp(&old.success)
    };
    match success {
        Some(Greater) => true,
        Some(Less) | None => false,
        Some(Equal) if on == SelectOn::TaskReturn => higher_return,
        Some(Equal) => match old
            .median_settling_time
            .partial_cmp(&new.median_settling_time)
        {
            Some(Greater) => true,
            Some(Equal) => higher_return,
            _ => false,
        },
    }
}

/// The worse of two evaluations under the rule `on` and tolerance `z`
/// (`eval_both`): `b` when `a` is better ([`is_better`]), else `a` (a tie
/// keeps `a`; a NaN return is never better, so it is the worse one).
pub fn worse(on: SelectOn, z: f64, a: EvalResult, b: EvalResult) -> EvalResult {
    if is_better(on, z, &a, Some(&b)) {
        b
    } else {
        a
    }
}

/// One line on why `eval` (from `episode`) is the selected evaluation.
pub fn selection_reason(
    on: SelectOn,
    episode: usize,
    eval: &EvalResult,
    evaluations: usize,
) -> String {
    let ts = if eval.median_settling_time.is_finite() {
        format!("{:.2} s", eval.median_settling_time)
    } else {
        "never".into()
    };
    // eval_at_start's evaluation is episode 0: the actor before training.
    let episode = if episode == 0 {
        "episode 0 (before training)".to_owned()
    } else {
        format!("episode {episode}")
    };
    match on {
        SelectOn::Task => format!(
            "select_on = task: {episode} of {evaluations} evaluations has the highest \
             success ({:.1} %), then the lowest median settling time ({ts}), then the highest \
             return ({:.1})",
            100.0 * eval.success,
            eval.mean_return
        ),
        SelectOn::TaskReturn => format!(
            "select_on = task-return: {episode} of {evaluations} evaluations has the highest \
             success ({:.1} %), then the highest return ({:.1}; median settling time {ts})",
            100.0 * eval.success,
            eval.mean_return
        ),
        SelectOn::Return => format!(
            "select_on = return: {episode} of {evaluations} evaluations has the highest \
             mean return ({:.1}; success {:.1} %, median settling time {ts})",
            eval.mean_return,
            100.0 * eval.success
        ),
    }
}

/// The plant of the training evaluation's episodes ([`evaluate`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct EvalPlant<'a> {
    /// Overrides of every episode.
    pub params: &'a [(&'a str, f64)],
    /// Integer parameters episode i sets to i.
    pub seed_params: &'a [&'a str],
    /// Episode i's own overrides, before `params` (`eval_randomize`; empty:
    /// none).
    pub state_params: &'a [Vec<(String, f64)>],
}

/// Runs one deterministic `episode_steps`-long episode per state with the
/// policy's single-sample forward (the controller crate's `dense_raw` and
/// setpoint correction, so exactly what the saved policy does), on the
/// plant with the parameter overrides `params`, and in episode i every
/// parameter of `seed_params` set to i. The input is the observation and
/// the action history (zeros at each reset); the return (the run's reward,
/// with its command penalties) and the settling time are on the true state.
/// A run the environment ends in a terminal state ([`Env::terminated`])
/// stops there: its return is what it earned so far, and it has not
/// settled.
pub fn evaluate<E: Env>(
    cfg: &Config,
    actor: &Mlp<f32>,
    head: &ActorHead,
    env: &mut E,
    states: &[Vec<f64>],
    plant: EvalPlant<'_>,
) -> Result<EvalResult, TrainError> {
    let EvalPlant {
        params,
        seed_params,
        state_params,
    } = plant;
    let (od, ad, sd) = (env.obs_dim(), env.act_dim(), env.state_dim());
    let env_err = |e: E::Error| TrainError::Env(Box::new(e));
    let mut obs = vec![0.0f64; od];
    let mut state = vec![0.0f64; sd];
    let mut x = vec![0.0f32; cfg.input_dim(od, ad)];
    let mut hist = vec![0.0f64; cfg.action_history * ad];
    let mut u_prev = vec![0.0f64; ad];
    let mut p: Vec<(&str, f64)> = Vec::with_capacity(params.len() + seed_params.len());
    let mut u = vec![0.0f64; ad];
    let mut y = vec![0.0f32; ad];
    let mut buf = ActBuffers::new(actor);
    let offset = head.offset(actor, &mut buf);
    let mut eta = Vec::with_capacity(cfg.episode_steps + 1);
    let floor = cfg.floor();
    let n_err = env.error_dim();
    let mut returns = Vec::with_capacity(states.len());
    let mut settling = Vec::with_capacity(states.len());
    let mut steady_u = Vec::with_capacity(if cfg.eval_u_max.is_some() {
        states.len()
    } else {
        0
    });
    let dt = env.dt();
    for (i, x0) in states.iter().enumerate() {
        p.clear();
        if let Some(sp) = state_params.get(i) {
            p.extend(sp.iter().map(|(n, v)| (n.as_str(), *v)));
        }
        p.extend_from_slice(params);
        p.extend(seed_params.iter().map(|n| (*n, i as f64)));
        env.reset(x0, &p, &mut obs).map_err(env_err)?;
        env.state(&mut state).map_err(env_err)?;
        hist.fill(0.0);
        u_prev.fill(0.0);
        eta.clear();
        eta.push(angle_error(&state, n_err));
        let mut ret = 0.0;
        let mut terminal = false;
        let (mut u_abs, mut n_window) = (0.0, 0usize);
        for k in 0..cfg.episode_steps {
            network_input(&obs, &cfg.obs_scale, &hist, &mut x);
            head.act_one(actor, &x, &mut buf, offset.as_deref(), &mut y);
            cfg.command(&obs, &y, &mut u);
            if cfg.eval_u_max.is_some() && rsddpg_task::smoothness::in_window(k as f64 * dt) {
                u_abs += u.iter().map(|v| v.abs()).sum::<f64>();
                n_window += u.len();
            }
            env.step(&u, &mut obs).map_err(env_err)?;
            env.state(&mut state).map_err(env_err)?;
            ret += step_reward(cfg, &state, n_err, &u, &u_prev);
            push_command(&mut hist, &u);
            u_prev.copy_from_slice(&u);
            eta.push(angle_error(&state, n_err));
            if env.terminated() {
                terminal = true;
                break;
            }
        }
        returns.push(ret);
        // A run ended by a termination bound has not settled.
        settling.push(if terminal {
            f64::INFINITY
        } else {
            settling_time(&eta, dt, floor)
        });
        if cfg.eval_u_max.is_some() {
            steady_u.push(if n_window > 0 {
                u_abs / n_window as f64
            } else {
                f64::NAN
            });
        }
    }
    let n = states.len().max(1) as f64;
    let quiet = |i: usize| match (cfg.eval_u_max, steady_u.get(i)) {
        // NaN (no window) passes.
        (Some(max), Some(u)) => u.is_nan() || *u <= max,
        _ => true,
    };
    let successes = (0..settling.len())
        .filter(|&i| settling[i] <= cfg.success_time && quiet(i))
        .count();
    Ok(EvalResult {
        mean_return: returns.iter().sum::<f64>() / n,
        success: successes as f64 / n,
        median_settling_time: median(&settling),
        returns,
        settling_times: settling,
        steady_u,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(success: f64, median: f64, ret: f64) -> EvalResult {
        EvalResult {
            mean_return: ret,
            success,
            median_settling_time: median,
            returns: vec![],
            settling_times: vec![],
            steady_u: vec![],
        }
    }

    /// An evaluation on `n` states of which `settled` settle.
    fn ev_n(n: usize, settled: usize, median: f64, ret: f64) -> EvalResult {
        let mut e = ev(settled as f64 / n as f64, median, ret);
        e.settling_times = (0..n)
            .map(|i| if i < settled { median } else { f64::INFINITY })
            .collect();
        e
    }

    #[test]
    fn success_rates_within_the_tolerance_tie_and_speed_decides() {
        // 100 of 101 against 101 of 101: about one standard error apart.
        let (pid, surer) = (ev_n(101, 100, 2.75, 300.0), ev_n(101, 101, 2.95, 301.0));
        assert!(is_better(SelectOn::Task, 0.0, &surer, Some(&pid)));
        assert!(success_tied(2.0, &surer, &pid));
        assert!(!is_better(SelectOn::Task, 2.0, &surer, Some(&pid)));
        assert!(is_better(SelectOn::Task, 2.0, &pid, Some(&surer)));
        // 93 of 101 against 101 of 101 is not noise: success decides.
        let (weak, fast) = (ev_n(101, 93, 1.5, 300.0), ev_n(101, 101, 3.3, 290.0));
        assert!(!success_tied(2.0, &weak, &fast));
        assert!(is_better(SelectOn::Task, 2.0, &fast, Some(&weak)));
        // z 0, or evaluations without their per-state values: exact.
        assert!(!success_tied(0.0, &surer, &pid));
        assert!(!success_tied(
            2.0,
            &ev(1.0, 2.95, 1.0),
            &ev(0.99, 2.75, 1.0)
        ));
        assert_eq!(
            worse(SelectOn::Task, 2.0, surer.clone(), pid.clone()),
            surer
        );
    }

    /// The index a rule selects from a sequence of evaluations.
    fn select(on: SelectOn, seq: &[EvalResult]) -> usize {
        let mut best: Option<usize> = None;
        for (i, e) in seq.iter().enumerate() {
            if is_better(on, 0.0, e, best.map(|b| &seq[b])) {
                best = Some(i);
            }
        }
        best.unwrap()
    }

    #[test]
    fn task_selection_prefers_success_then_settling_then_return() {
        let inf = f64::INFINITY;
        let seq = [
            ev(0.0, inf, 1500.0),
            ev(0.6, 2.5, 1900.0), // best return
            ev(0.9, 1.8, 1700.0),
            ev(0.9, 1.2, 1650.0), // same success, faster: the task's pick
            ev(0.9, 1.2, 1640.0), // a full tie but a lower return: not it
            ev(0.8, 0.5, 1800.0), // faster but less successful
            ev(f64::NAN, 0.1, f64::NAN),
        ];
        assert_eq!(select(SelectOn::Task, &seq), 3);
        assert_eq!(select(SelectOn::Return, &seq), 1);
        // Success first, then the return, whatever the settling time.
        assert_eq!(select(SelectOn::TaskReturn, &seq), 2);
        // A full tie on success and settling goes to the higher return.
        let tie = [ev(1.0, 1.0, 10.0), ev(1.0, 1.0, 11.0), ev(1.0, 1.0, 10.5)];
        assert_eq!(select(SelectOn::Task, &tie), 1);
        // Never-settling medians tie, then the return decides.
        let never = [ev(0.2, inf, 5.0), ev(0.2, inf, 6.0)];
        assert_eq!(select(SelectOn::Task, &never), 1);
        assert!(selection_reason(SelectOn::Task, 30, &seq[3], 30).contains("episode 30"));
    }
}
