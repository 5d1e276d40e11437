//! Training on a variant of the plant: FMU parameters fixed for a run
//! (`fmu_set`), drawn afresh at every training episode (`randomize`), and
//! the evaluation's own overrides (`eval_fmu_set`, default none: the nominal
//! plant, so selection stays comparable across variants; `eval_seed_params`:
//! Integer parameters set to the evaluation state's index).
//!
//! # Draws
//! `randomize` maps a parameter name to one of
//! - `{"uniform": [lo, hi]}`: U(lo, hi);
//! - `{"scale": [lo, hi]}`: the nominal value (its `fmu_set` value, else the
//!   model description's start) times U(lo, hi);
//! - `{"integer": [lo, hi]}`: a whole number uniform on lo..=hi (both
//!   inclusive), for an Integer parameter (e.g. `sensor_noise_seed`);
//! - `{"same_as": "Ixx"}`: the value drawn for another randomised parameter
//!   (linked draws, e.g. Iyy = Ixx).
//!
//! Episode k's draws come from `ChaCha8Rng::seed_from_u64(seed)` on stream
//! [`DRAW_STREAM_BASE`] + k (their own stream, independent of the
//! initialisation, exploration and minibatch streams): one
//! `gen_range(lo..hi)` (`gen_range(lo..=hi)` on i64 for `integer`) per
//! non-linked parameter with lo < hi, in name order. So every
//! episode's values follow from the config and seed alone (and a resumed
//! run draws exactly what it would have); `curve.csv` records them.
//!
//! Every name is checked against the environment ([`Env::param_info`]: the
//! FMU's model description) before the first episode: an unknown name, an
//! output or input, a Real draw (`uniform`, `scale`) on a non-Real
//! parameter or an `integer` draw on a Real one, a non-whole value for an
//! Integer, or a value outside the declared [min, max] (for an Integer also
//! outside the 32-bit range) is an error. Then
//! [`PlantVariant::probe`] lets the FMU itself judge the extremes (its own
//! checks at initialisation, e.g. Ixx > 0, which a model description cannot
//! declare): one reset with every range at its low end, one at its high
//! end, one with the evaluation's overrides (and `eval_seed_params` at the
//! last state's index), all from the nominal initial state
//! ([`Config::probe_x0`]).

use crate::config::Config;
use crate::TrainError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rsddpg_harness::Env;
use serde::{Deserialize, Serialize};

/// The first ChaCha stream of the per-episode draws (episode k uses this + k).
pub const DRAW_STREAM_BASE: u64 = 1 << 32;

/// The seed offset of the training evaluation's plant draws
/// (`eval_randomize`), apart from the training runs' seeds and from
/// `rsddpg evaluate --randomized`'s.
pub const EVAL_DRAW_SEED: u64 = 3 << 40;

/// How a randomised parameter is drawn at each training episode's reset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Draw {
    /// U(lo, hi).
    Uniform([f64; 2]),
    /// nominal · U(lo, hi).
    Scale([f64; 2]),
    /// A whole number uniform on lo..=hi (Integer parameters).
    Integer([i64; 2]),
    /// The value drawn for the named parameter.
    SameAs(String),
}

/// The resolved, checked overrides of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantVariant {
    /// Fixed training overrides, in name order.
    fixed: Vec<(String, f64)>,
    /// Randomised parameters in name order: (name, range, linked index).
    random: Vec<(String, [f64; 2], Option<usize>)>,
    /// Which of `random` are whole-number (`integer`) draws.
    integer: Vec<bool>,
    /// The evaluation's overrides.
    eval: Vec<(String, f64)>,
    /// Integer parameters set to the evaluation state's index, and the
    /// largest index.
    eval_seeds: Vec<String>,
    eval_last: usize,
}

impl PlantVariant {
    /// Resolves and checks the config's `fmu_set`, `randomize` and
    /// `eval_fmu_set` against `env`.
    pub fn resolve<E: Env>(cfg: &Config, env: &E) -> Result<Self, TrainError> {
        let bad = |m: String| TrainError::Config(m);
        // The name and type (`need`: Some(true) a Real, Some(false) a
        // non-Real), then (with a range) the values.
        let check = |key: &str, name: &str, range: Option<(f64, f64)>, need: Option<bool>| {
            let info = env
                .param_info(name)
                .map_err(|e| bad(format!("{key}: {e}")))?;
            match need {
                Some(true) if !info.real => {
                    return Err(bad(format!(
                        "{key}: {name:?} is not a Real parameter (draw an Integer with {{\"integer\": [lo, hi]}})"
                    )))
                }
                Some(false) if info.real => {
                    return Err(bad(format!(
                        "{key}: {name:?} is a Real parameter (draw it with uniform or scale)"
                    )))
                }
                _ => {}
            }
            let Some((lo, hi)) = range else {
                return Ok(info);
            };
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(bad(format!("{key}: {name:?}: {lo}..{hi} is not finite")));
            }
            if !info.real && (lo.fract() != 0.0 || hi.fract() != 0.0) {
                return Err(bad(format!(
                    "{key}: {name:?} is an Integer parameter; {} is not a whole number",
                    if lo.fract() != 0.0 { lo } else { hi }
                )));
            }
            let i32_range = f64::from(i32::MIN)..=f64::from(i32::MAX);
            let fits = i32_range.contains(&lo) && i32_range.contains(&hi);
            if !info.real && !fits {
                return Err(bad(format!(
                    "{key}: {name:?} = {lo}..{hi} is outside an Integer's 32-bit range"
                )));
            }
            let below = info.min.filter(|m| lo < *m);
            let above = info.max.filter(|m| hi > *m);
            if below.is_some() || above.is_some() {
                return Err(bad(format!(
                    "{key}: {name:?} = {} is outside its declared range [{}, {}]",
                    if below.is_some() { lo } else { hi },
                    info.min.map_or("-inf".into(), |v| v.to_string()),
                    info.max.map_or("inf".into(), |v| v.to_string()),
                )));
            }
            Ok(info)
        };
        let mut fixed = Vec::new();
        for (name, &v) in &cfg.fmu_set {
            check("fmu_set", name, Some((v, v)), None)?;
            fixed.push((name.clone(), v));
        }
        let mut eval = Vec::new();
        for (name, &v) in &cfg.eval_fmu_set {
            check("eval_fmu_set", name, Some((v, v)), None)?;
            eval.push((name.clone(), v));
        }
        let n_states = cfg.eval_states + usize::from(cfg.eval_nominal.is_some());
        let eval_last = n_states.saturating_sub(1);
        let mut eval_seeds: Vec<String> = Vec::new();
        for name in &cfg.eval_seed_params {
            if cfg.eval_fmu_set.contains_key(name) || eval_seeds.contains(name) {
                return Err(bad(format!(
                    "eval_seed_params: {name:?} is set twice (also in eval_fmu_set, or listed twice)"
                )));
            }
            check(
                "eval_seed_params",
                name,
                Some((0.0, eval_last as f64)),
                Some(false),
            )?;
            eval_seeds.push(name.clone());
        }
        // Pass 1: the ranges of the parameters drawn themselves.
        let names: Vec<&String> = cfg.randomize.keys().collect();
        let mut ranges: Vec<Option<[f64; 2]>> = Vec::with_capacity(names.len());
        let mut integer: Vec<bool> = Vec::with_capacity(names.len());
        for (name, draw) in &cfg.randomize {
            integer.push(matches!(draw, Draw::Integer(_)));
            let range = match draw {
                Draw::Uniform([lo, hi]) => Some([*lo, *hi]),
                Draw::Integer([lo, hi]) => Some([*lo as f64, *hi as f64]),
                Draw::Scale([lo, hi]) => {
                    let nominal = match cfg.fmu_set.get(name) {
                        Some(v) => *v,
                        None => check("randomize", name, None, Some(true))?
                            .start
                            .ok_or_else(|| {
                                bad(format!("randomize: {name:?} has no start value to scale"))
                            })?,
                    };
                    let (a, b) = (nominal * lo, nominal * hi);
                    Some([a.min(b), a.max(b)])
                }
                Draw::SameAs(_) => None,
            };
            if let Some([lo, hi]) = range {
                if lo > hi {
                    return Err(bad(format!(
                        "randomize: {name:?}: the range [{lo}, {hi}] is empty"
                    )));
                }
            }
            ranges.push(range);
        }
        // Pass 2: links, and every value against its declared range (a
        // linked parameter takes its target's values).
        let mut random = Vec::with_capacity(names.len());
        for (k, (name, draw)) in cfg.randomize.iter().enumerate() {
            let (range, link) = match draw {
                Draw::SameAs(other) => {
                    let i = names.iter().position(|n| *n == other).ok_or_else(|| {
                        bad(format!(
                            "randomize: {name:?} is the same as {other:?}, which is not randomised"
                        ))
                    })?;
                    let r = ranges[i].ok_or_else(|| {
                        bad(format!(
                            "randomize: {name:?} links to {other:?}, which is itself linked"
                        ))
                    })?;
                    integer[k] = integer[i];
                    (r, Some(i))
                }
                _ => (ranges[k].expect("pass 1 set every drawn range"), None),
            };
            check(
                "randomize",
                name,
                Some((range[0], range[1])),
                Some(!integer[k]),
            )?;
            random.push((name.clone(), range, link));
        }
        Ok(PlantVariant {
            fixed,
            random,
            integer,
            eval,
            eval_seeds,
            eval_last,
        })
    }

    /// Resets `env` from the initial state `x0` (the nominal one: a task's
    /// absolute temperature is no more valid at 0 than a negative mass)
    /// with the extremes of the training overrides and with the
    /// evaluation's, so that the FMU refuses a bad variant before anything
    /// is trained (see the module docs).
    pub fn probe<E: Env>(&self, env: &mut E, x0: &[f64]) -> Result<(), TrainError> {
        let mut obs = vec![0.0; env.obs_dim()];
        let mut try_reset = |what: &str, params: &[(&str, f64)]| {
            env.reset(x0, params, &mut obs).map_err(|e| {
                TrainError::Config(format!("the FMU refuses the plant variant ({what}): {e}"))
            })
        };
        if !self.fixed.is_empty() || !self.random.is_empty() {
            let mut params = Vec::new();
            for (end, what) in [(0, "every range at its low end"), (1, "at its high end")] {
                let drawn: Vec<f64> = self.random.iter().map(|(_, r, _)| r[end]).collect();
                self.training_params(&drawn, &mut params);
                try_reset(what, &params)?;
            }
        }
        if !self.eval.is_empty() || !self.eval_seeds.is_empty() {
            let mut params = self.eval_params();
            params.extend(self.eval_seed_params().map(|n| (n, self.eval_last as f64)));
            try_reset("eval_fmu_set, eval_seed_params", &params)?;
        }
        Ok(())
    }

    /// Whether a training episode draws any parameter.
    pub fn is_randomized(&self) -> bool {
        !self.random.is_empty()
    }

    /// The names of the randomised parameters, in draw (name) order.
    pub fn random_names(&self) -> impl Iterator<Item = &str> {
        self.random.iter().map(|(n, _, _)| n.as_str())
    }

    /// The draws of training episode `k` (0-based), one value per
    /// randomised parameter in name order.
    pub fn draw(&self, seed: u64, k: usize, out: &mut Vec<f64>) {
        out.clear();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(DRAW_STREAM_BASE + k as u64);
        for ((_, [lo, hi], link), &int) in self.random.iter().zip(&self.integer) {
            out.push(match link {
                Some(_) => f64::NAN,
                None if lo == hi => *lo,
                None if int => rng.gen_range(*lo as i64..=*hi as i64) as f64,
                None => rng.gen_range(*lo..*hi),
            });
        }
        for (k, (_, _, link)) in self.random.iter().enumerate() {
            if let Some(i) = link {
                out[k] = out[*i];
            }
        }
    }

    /// How many values [`PlantVariant::privileged`] writes: one per
    /// randomised Real parameter with a range (not the whole-number draws).
    pub fn privileged_dim(&self) -> usize {
        self.random
            .iter()
            .zip(&self.integer)
            .filter(|((_, [lo, hi], _), &int)| !int && lo < hi)
            .count()
    }

    /// The privileged critic's view of an episode's draws `drawn` (from
    /// [`PlantVariant::draw`]): each randomised Real parameter mapped onto
    /// [−1, 1] over its range, in name order.
    pub fn privileged(&self, drawn: &[f64], out: &mut [f32]) {
        let kept = self
            .random
            .iter()
            .zip(&self.integer)
            .zip(drawn)
            .filter(|(((_, [lo, hi], _), &int), _)| !int && lo < hi);
        for ((((_, [lo, hi], _), _), &v), o) in kept.zip(out.iter_mut()) {
            *o = (2.0 * (v - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0) as f32;
        }
    }

    /// The draws of evaluation episode `i` under `eval_randomize`: the
    /// stream of [`PlantVariant::draw`] for seed [`EVAL_DRAW_SEED`] +
    /// `eval_seed` and episode `i`, apart from every training episode's.
    pub fn eval_draw(&self, eval_seed: u64, i: usize, out: &mut Vec<f64>) {
        self.draw(EVAL_DRAW_SEED.wrapping_add(eval_seed), i, out);
    }

    /// The overrides of a training episode: the fixed ones, then the
    /// `drawn` values (which win over a fixed value of the same name).
    pub fn training_params<'a>(&'a self, drawn: &[f64], out: &mut Vec<(&'a str, f64)>) {
        out.clear();
        out.extend(
            self.fixed
                .iter()
                .filter(|(n, _)| !self.random.iter().any(|(r, _, _)| r == n))
                .map(|(n, v)| (n.as_str(), *v)),
        );
        out.extend(
            self.random
                .iter()
                .zip(drawn)
                .map(|((n, _, _), v)| (n.as_str(), *v)),
        );
    }

    /// The evaluation's overrides.
    pub fn eval_params(&self) -> Vec<(&str, f64)> {
        self.eval.iter().map(|(n, v)| (n.as_str(), *v)).collect()
    }

    /// The Integer parameters an evaluation episode sets to its state's
    /// index (`eval_seed_params`).
    pub fn eval_seed_params(&self) -> impl Iterator<Item = &str> {
        self.eval_seeds.iter().map(String::as_str)
    }
}
