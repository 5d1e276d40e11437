//! The evaluation scenarios of SPEC §4: initial states, FMU parameters and
//! metric windows.
//!
//! | scenario | runs (default) | what varies | settling floor | "after" window |
//! |---|---|---|---|---|
//! | nominal | 1 | — (x0 = (30°, −20°, 45°, 0, 0, 0)) | 0.5° | 5–10 s |
//! | monte-carlo | 1000 | x0 ~ c ⊙ U(−1, 1)⁶, seeded | 0.5° | 5–10 s |
//! | random-disturbance | 20 | disturbance_seed = seed + i (mode 1, σ 0.1 from t = 0) | 2° | 5–10 s (steady state) |
//! | periodic-disturbance | 1 | — (mode 2, A 1, f 1 Hz from t = 5 s) | 0.5°, on 0–5 s | 5–10 s (after onset) |
//! | inertia | 4 + 10 | I × 0.5, 1.5, 2, 3, then `runs` draws of ±50 % per axis | 0.5° | 5–10 s |
//!
//! Every scenario except monte-carlo starts at the nominal state. User
//! overrides (`--set NAME=VALUE`) apply to every run and win over the
//! scenario's own values, except the inertia scenario's scales, which
//! multiply the (possibly overridden) base inertia.
//!
//! Seeds: the Monte Carlo states come from ChaCha8 seeded with `seed`
//! (run i is the i-th draw, so the first 100 of 1000 runs are the 100-run
//! set); the ±50 % inertia draws from ChaCha8 seeded with `seed + 1_000_003`.

use std::fmt;
use std::str::FromStr;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::metrics::{FLOOR_NOISY, FLOOR_NOMINAL};
use crate::runner::{EpisodeOptions, RunSpec};
use crate::EvalError;

/// The FMU's default inertia (Ixx, Iyy, Izz), kg·m² (SPEC §1): the task crate's.
pub use rsddpg_task::quadrotor::DEFAULT_INERTIA;
/// The inertia names of the FMU: the task crate's.
pub use rsddpg_task::quadrotor::INERTIA as INERTIA_NAMES;
/// The nominal initial state of SPEC §4 and the initial-state scale c of
/// SPEC §2: the task crate's.
pub use rsddpg_task::quadrotor::{NOMINAL_X0, STATE_SCALE};
/// The inertia scenario's uniform scales.
pub const INERTIA_SCALES: [f64; 4] = [0.5, 1.5, 2.0, 3.0];
/// Onset of the periodic disturbance, s.
pub const PERIODIC_ONSET: f64 = 5.0;

/// A named scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Scenario {
    /// The nominal state, 10 s (Figs 3–5).
    Nominal,
    /// Random initial states (Fig 6).
    MonteCarlo,
    /// Random torque disturbance from t = 0 (Figs 7–8).
    RandomDisturbance,
    /// Sinusoidal torque disturbance from t = 5 s (Fig 9).
    PeriodicDisturbance,
    /// Scaled and perturbed inertia (Figs 10–11).
    Inertia,
}

impl Scenario {
    /// Every scenario, in the report's order.
    pub const ALL: [Scenario; 5] = [
        Scenario::Nominal,
        Scenario::MonteCarlo,
        Scenario::RandomDisturbance,
        Scenario::PeriodicDisturbance,
        Scenario::Inertia,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Nominal => "nominal",
            Scenario::MonteCarlo => "monte-carlo",
            Scenario::RandomDisturbance => "random-disturbance",
            Scenario::PeriodicDisturbance => "periodic-disturbance",
            Scenario::Inertia => "inertia",
        }
    }

    /// The default number of runs (see the module table).
    pub fn default_runs(self) -> usize {
        match self {
            Scenario::Nominal | Scenario::PeriodicDisturbance => 1,
            Scenario::MonteCarlo => 1000,
            Scenario::RandomDisturbance => 20,
            Scenario::Inertia => 10,
        }
    }

    /// The settling floor of the scenario's headline numbers, rad.
    pub fn floor(self) -> f64 {
        match self {
            Scenario::RandomDisturbance => FLOOR_NOISY,
            _ => FLOOR_NOMINAL,
        }
    }

    /// Builds the runs of this scenario.
    pub fn plan(self, opts: &ScenarioOptions) -> ScenarioPlan {
        let runs = opts.runs.unwrap_or_else(|| self.default_runs());
        let nominal = |label: &str, params: Vec<(String, f64)>| RunSpec {
            label: label.to_owned(),
            x0: NOMINAL_X0,
            params: merge(params, &opts.overrides),
        };
        let mut episode = EpisodeOptions {
            duration: opts.duration,
            axis_floor: self.floor(),
            ..EpisodeOptions::default()
        };
        let specs = match self {
            Scenario::Nominal => vec![nominal("nominal", vec![])],
            Scenario::MonteCarlo => monte_carlo_states(opts.seed, runs)
                .into_iter()
                .enumerate()
                .map(|(i, x0)| RunSpec {
                    label: format!("mc{i}"),
                    x0,
                    params: opts.overrides.clone(),
                })
                .collect(),
            Scenario::RandomDisturbance => (0..runs)
                .map(|i| {
                    let dseed = (opts.seed.wrapping_add(i as u64) % (i32::MAX as u64)) as f64;
                    nominal(
                        &format!("seed{dseed}"),
                        vec![
                            ("disturbance_mode".into(), 1.0),
                            ("disturbance_std".into(), 0.1),
                            ("disturbance_start".into(), 0.0),
                            ("disturbance_seed".into(), dseed),
                        ],
                    )
                })
                .collect(),
            Scenario::PeriodicDisturbance => {
                episode.settle_until = PERIODIC_ONSET;
                episode.window_from = PERIODIC_ONSET;
                vec![nominal(
                    "periodic",
                    vec![
                        ("disturbance_mode".into(), 2.0),
                        ("periodic_amplitude".into(), 1.0),
                        ("periodic_frequency".into(), 1.0),
                        ("disturbance_start".into(), PERIODIC_ONSET),
                    ],
                )]
            }
            Scenario::Inertia => {
                let base = base_inertia(&opts.overrides);
                let mut cases: Vec<(String, [f64; 3])> = INERTIA_SCALES
                    .iter()
                    .map(|s| (format!("x{s}"), [*s; 3]))
                    .collect();
                let mut rng = ChaCha8Rng::seed_from_u64(opts.seed.wrapping_add(1_000_003));
                for i in 0..runs {
                    let s: [f64; 3] = std::array::from_fn(|_| rng.gen_range(0.5..=1.5));
                    cases.push((format!("rand{i} ({:.2},{:.2},{:.2})", s[0], s[1], s[2]), s));
                }
                cases
                    .into_iter()
                    .map(|(label, s)| RunSpec {
                        label,
                        x0: NOMINAL_X0,
                        params: with_inertia(&opts.overrides, base, s),
                    })
                    .collect()
            }
        };
        ScenarioPlan {
            scenario: self,
            specs,
            episode,
            floor: self.floor(),
        }
    }
}

impl fmt::Display for Scenario {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Scenario {
    type Err = EvalError;
    fn from_str(s: &str) -> Result<Self, EvalError> {
        Scenario::ALL
            .into_iter()
            .find(|sc| sc.name() == s)
            .ok_or_else(|| EvalError::UnknownScenario(s.to_owned()))
    }
}

/// Options shared by every scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioOptions {
    /// Number of runs (None: the scenario's default; ignored by nominal and
    /// periodic-disturbance, which are single deterministic runs).
    pub runs: Option<usize>,
    /// Seed of the scenario's random draws (initial states, disturbance
    /// seeds, inertia perturbations).
    pub seed: u64,
    /// FMU parameter overrides applied to every run.
    pub overrides: Vec<(String, f64)>,
    /// Episode length, s.
    pub duration: f64,
}

impl Default for ScenarioOptions {
    fn default() -> Self {
        Self {
            runs: None,
            seed: 0,
            overrides: Vec::new(),
            duration: 10.0,
        }
    }
}

/// The runs of one scenario and how to measure them.
#[derive(Debug, Clone)]
pub struct ScenarioPlan {
    /// Which scenario.
    pub scenario: Scenario,
    /// The runs, in order.
    pub specs: Vec<RunSpec>,
    /// Episode length and metric windows.
    pub episode: EpisodeOptions,
    /// The floor of the headline settling numbers, rad.
    pub floor: f64,
}

/// `runs` initial states x0 = c ⊙ U(−1, 1)⁶ from ChaCha8 seeded with `seed`.
pub fn monte_carlo_states(seed: u64, runs: usize) -> Vec<[f64; 6]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..runs)
        .map(|_| std::array::from_fn(|j| STATE_SCALE[j] * rng.gen_range(-1.0..1.0)))
        .collect()
}

/// `scenario` with every name in `overrides` replaced by (or added as) the
/// override's value, the overrides last.
pub fn merge(scenario: Vec<(String, f64)>, overrides: &[(String, f64)]) -> Vec<(String, f64)> {
    let mut out: Vec<(String, f64)> = scenario
        .into_iter()
        .filter(|(n, _)| !overrides.iter().any(|(o, _)| o == n))
        .collect();
    out.extend(overrides.iter().cloned());
    out
}

/// The inertia the overrides give (the FMU's default where not overridden).
pub fn base_inertia(overrides: &[(String, f64)]) -> [f64; 3] {
    std::array::from_fn(|i| {
        overrides
            .iter()
            .rev()
            .find(|(n, _)| n == INERTIA_NAMES[i])
            .map_or(DEFAULT_INERTIA[i], |(_, v)| *v)
    })
}

/// The overrides with the inertia set to `base ⊙ scale`.
pub fn with_inertia(
    overrides: &[(String, f64)],
    base: [f64; 3],
    scale: [f64; 3],
) -> Vec<(String, f64)> {
    let mut out: Vec<(String, f64)> = overrides
        .iter()
        .filter(|(n, _)| !INERTIA_NAMES.contains(&n.as_str()))
        .cloned()
        .collect();
    for i in 0..3 {
        out.push((INERTIA_NAMES[i].to_owned(), base[i] * scale[i]));
    }
    out
}

/// Parses `NAME=VALUE` (a `--set` argument).
pub fn parse_override(s: &str) -> Result<(String, f64), EvalError> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| EvalError::Invalid(format!("--set {s:?}: expected NAME=VALUE")))?;
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| EvalError::Invalid(format!("--set {s:?}: {value:?} is not a number")))?;
    Ok((name.trim().to_owned(), v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for s in Scenario::ALL {
            assert_eq!(s.name().parse::<Scenario>().unwrap(), s);
        }
        assert!("inertia-sweep".parse::<Scenario>().is_err());
    }

    #[test]
    fn monte_carlo_is_seeded_bounded_and_a_prefix_of_a_longer_set() {
        let a = monte_carlo_states(7, 100);
        let b = monte_carlo_states(7, 1000);
        assert_eq!(a[..], b[..100]);
        assert_ne!(monte_carlo_states(8, 1)[0], a[0]);
        for x in &b {
            for j in 0..6 {
                assert!(x[j].abs() <= STATE_SCALE[j]);
            }
        }
    }

    #[test]
    fn overrides_win_and_inertia_scales_the_overridden_base() {
        let ov = vec![
            ("disturbance_std".to_string(), 0.3),
            ("Ixx".to_string(), 0.01),
        ];
        let plan = Scenario::RandomDisturbance.plan(&ScenarioOptions {
            runs: Some(2),
            overrides: ov.clone(),
            ..Default::default()
        });
        assert_eq!(plan.specs.len(), 2);
        let p = &plan.specs[1].params;
        assert_eq!(p.iter().filter(|(n, _)| n == "disturbance_std").count(), 1);
        assert!(p.contains(&("disturbance_std".into(), 0.3)));
        assert!(p.contains(&("disturbance_seed".into(), 1.0)));
        assert_eq!(plan.floor, FLOOR_NOISY);

        let plan = Scenario::Inertia.plan(&ScenarioOptions {
            runs: Some(3),
            overrides: ov,
            ..Default::default()
        });
        assert_eq!(plan.specs.len(), 7);
        let x2 = &plan.specs[2];
        assert_eq!(x2.label, "x2");
        assert!(x2.params.contains(&("Ixx".into(), 0.02)));
        assert!(x2.params.contains(&("Izz".into(), 2.0 * 1.3e-2)));
        assert_eq!(x2.params.iter().filter(|(n, _)| n == "Ixx").count(), 1);
    }

    #[test]
    fn periodic_measures_settling_before_the_onset() {
        let plan = Scenario::PeriodicDisturbance.plan(&ScenarioOptions::default());
        assert_eq!(plan.specs.len(), 1);
        assert_eq!(plan.episode.settle_until, 5.0);
        assert_eq!(plan.episode.window_from, 5.0);
        assert_eq!(plan.specs[0].x0, NOMINAL_X0);
    }

    #[test]
    fn set_arguments_parse() {
        assert_eq!(parse_override("Ixx=0.01").unwrap(), ("Ixx".into(), 0.01));
        assert!(parse_override("Ixx").is_err());
        assert!(parse_override("Ixx=abc").is_err());
    }
}
