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
//! | sensor-noise | 1000 | Monte Carlo x0; σ 0.2° on the measured angles, 0.01 rad/s on the rates, sensor_noise_seed = seed + i | 0.5° | 5–10 s |
//! | actuator-lag | 1000 | Monte Carlo x0; a first-order actuator lag of 30 ms | 0.5° | 5–10 s |
//! | latency | 5 × 1000 | Monte Carlo x0 (the same `runs` starts at each level) at a loop delay of 0, 10, 20, 30, 40 ms | 0.5° | 5–10 s |
//! | deployment | 1000 | Monte Carlo x0; 20 ms loop delay, 30 ms lag, the sensor noise (SPEC §4 "The real loop") | 0.5° | 5–10 s |
//!
//! Loop delay L = the plant's `actuator_dead_time` + the controller's
//! exchange delay (`controller_delay` steps of dt, [`ScenarioOptions`]): a
//! scenario that asks for L sets actuator_dead_time = L − controller_delay·dt
//! (an error where that is negative; the latency scenario leaves out the
//! levels below the exchange delay). Metrics use the true state; the
//! smoothness of the command (mean |u|, TV per second over 5–10 s) is in
//! every scenario's summary.
//!
//! Every scenario except the Monte Carlo ones starts at the nominal state. User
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

use crate::runner::{EpisodeOptions, RunSpec};
use crate::EvalError;
use rsddpg_eval::metrics::{FLOOR_NOISY, FLOOR_NOMINAL};
use rsddpg_harness::DelayFill;

/// The FMU's default inertia (Ixx, Iyy, Izz), kg·m² (SPEC §1): the task crate's.
pub use crate::plant::DEFAULT_INERTIA;
/// The inertia names of the FMU: the task crate's.
pub use crate::plant::INERTIA as INERTIA_NAMES;
/// The nominal initial state of SPEC §4 and the initial-state scale c of
/// SPEC §2: the task crate's.
pub use crate::plant::{NOMINAL_X0, STATE_SCALE};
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
    /// Monte Carlo starts under sensor noise, ideal loop otherwise.
    SensorNoise,
    /// Monte Carlo starts through a 30 ms actuator lag.
    ActuatorLag,
    /// Monte Carlo starts at each loop delay of [`LATENCY_MS`].
    Latency,
    /// The real loop: delay, lag and noise together (SPEC §4).
    Deployment,
}

impl Scenario {
    /// Every scenario, in the report's order.
    pub const ALL: [Scenario; 9] = [
        Scenario::Nominal,
        Scenario::MonteCarlo,
        Scenario::RandomDisturbance,
        Scenario::PeriodicDisturbance,
        Scenario::Inertia,
        Scenario::SensorNoise,
        Scenario::ActuatorLag,
        Scenario::Latency,
        Scenario::Deployment,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Nominal => "nominal",
            Scenario::MonteCarlo => "monte-carlo",
            Scenario::RandomDisturbance => "random-disturbance",
            Scenario::PeriodicDisturbance => "periodic-disturbance",
            Scenario::Inertia => "inertia",
            Scenario::SensorNoise => "sensor-noise",
            Scenario::ActuatorLag => "actuator-lag",
            Scenario::Latency => "latency",
            Scenario::Deployment => "deployment",
        }
    }

    /// The default number of runs (see the module table).
    pub fn default_runs(self) -> usize {
        match self {
            Scenario::Nominal | Scenario::PeriodicDisturbance => 1,
            Scenario::MonteCarlo
            | Scenario::SensorNoise
            | Scenario::ActuatorLag
            | Scenario::Latency
            | Scenario::Deployment => 1000,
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

    /// Whether the scenario's runs start at Monte Carlo states.
    pub fn is_monte_carlo(self) -> bool {
        matches!(
            self,
            Scenario::MonteCarlo
                | Scenario::SensorNoise
                | Scenario::ActuatorLag
                | Scenario::Latency
                | Scenario::Deployment
        )
    }

    /// Builds the runs of this scenario; an error where a loop delay it
    /// asks for is shorter than the controller's exchange delay.
    pub fn plan(self, opts: &ScenarioOptions) -> Result<ScenarioPlan, EvalError> {
        let runs = opts.runs.unwrap_or_else(|| self.default_runs());
        let nominal = |label: &str, params: Vec<(String, f64)>| RunSpec {
            label: label.to_owned(),
            x0: NOMINAL_X0,
            params: merge(params, &opts.overrides),
        };
        let mut episode = EpisodeOptions {
            duration: opts.duration,
            axis_floor: self.floor(),
            controller_delay: opts.controller_delay,
            controller_delay_fill: opts.controller_delay_fill,
            ..EpisodeOptions::default()
        };
        // Monte Carlo starts with per-run parameters (before the overrides).
        let mc = |label: &dyn Fn(usize) -> String,
                  params: &dyn Fn(usize) -> Vec<(String, f64)>|
         -> Vec<RunSpec> {
            monte_carlo_states(opts.seed, runs)
                .into_iter()
                .enumerate()
                .map(|(i, x0)| RunSpec {
                    label: label(i),
                    x0,
                    params: merge(params(i), &opts.overrides),
                })
                .collect()
        };
        let mut groups = Vec::new();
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
            Scenario::SensorNoise => mc(&|i| format!("mc{i}"), &|i| sensor_noise(opts.seed, i)),
            Scenario::ActuatorLag => mc(&|i| format!("mc{i}"), &|_| {
                vec![("actuator_time_constant".into(), DEPLOYMENT_ACTUATOR_LAG)]
            }),
            Scenario::Deployment => {
                let dead = dead_time(DEPLOYMENT_LOOP_DELAY_MS, opts.controller_delay)?;
                mc(&|i| format!("mc{i}"), &|i| {
                    let mut p = vec![
                        ("actuator_dead_time".into(), dead),
                        ("actuator_time_constant".into(), DEPLOYMENT_ACTUATOR_LAG),
                    ];
                    p.extend(sensor_noise(opts.seed, i));
                    p
                })
            }
            Scenario::Latency => {
                let mut specs = Vec::new();
                for ms in LATENCY_MS {
                    // Levels below the exchange delay cannot be made.
                    let Ok(dead) = dead_time(ms, opts.controller_delay) else {
                        continue;
                    };
                    let from = specs.len();
                    specs.extend(mc(&|i| format!("{ms}ms mc{i}"), &|_| {
                        vec![("actuator_dead_time".into(), dead)]
                    }));
                    groups.push(Group {
                        label: format!("{ms} ms"),
                        loop_delay: f64::from(ms) / 1000.0,
                        runs: from..specs.len(),
                    });
                }
                if groups.is_empty() {
                    return Err(EvalError::Invalid(format!(
                        "latency: every loop delay ({LATENCY_MS:?} ms) is shorter than the controller's exchange delay of {} steps",
                        opts.controller_delay
                    )));
                }
                specs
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
        Ok(ScenarioPlan {
            scenario: self,
            specs,
            episode,
            floor: self.floor(),
            groups,
        })
    }
}

/// The latency scenario's loop delays, ms.
pub const LATENCY_MS: [u32; 5] = [0, 10, 20, 30, 40];
/// The deployment scenario's loop delay, ms (2 control steps).
pub const DEPLOYMENT_LOOP_DELAY_MS: u32 = 20;
/// The deployment scenario's (and actuator-lag's) actuator time constant, s.
pub const DEPLOYMENT_ACTUATOR_LAG: f64 = 0.03;
/// σ of the sensor noise on the measured angles, rad (0.2°).
pub const SENSOR_NOISE_ANGLE: f64 = 0.2 * std::f64::consts::PI / 180.0;
/// σ of the sensor noise on the measured rates, rad/s.
pub const SENSOR_NOISE_RATE: f64 = 0.01;

/// The plant's `actuator_dead_time` for a loop delay of `loop_ms` with the
/// controller `controller_delay` steps of dt behind: L − n·dt, s (computed
/// in ms, so 20 ms − 1 step is exactly 0.01); an error when negative.
pub fn dead_time(loop_ms: u32, controller_delay: usize) -> Result<f64, EvalError> {
    let dt_ms = crate::plant::DT * 1000.0;
    let dead_ms = f64::from(loop_ms) - controller_delay as f64 * dt_ms;
    if dead_ms < -1e-9 {
        return Err(EvalError::Invalid(format!(
            "a loop delay of {loop_ms} ms is shorter than the controller's exchange delay ({controller_delay} steps of {dt_ms} ms)"
        )));
    }
    Ok(dead_ms.max(0.0) / 1000.0)
}

/// The sensor-noise parameters of run i: σ on the angles and the rates,
/// sensor_noise_seed = seed + i (in the FMU's Integer range).
fn sensor_noise(seed: u64, i: usize) -> Vec<(String, f64)> {
    let nseed = (seed.wrapping_add(i as u64) % (i32::MAX as u64)) as f64;
    vec![
        ("sensor_noise_angle".into(), SENSOR_NOISE_ANGLE),
        ("sensor_noise_rate".into(), SENSOR_NOISE_RATE),
        ("sensor_noise_seed".into(), nseed),
    ]
}

/// A named block of a plan's runs (the latency scenario's delay levels),
/// summarised on its own.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Its label in tables ("20 ms").
    pub label: String,
    /// The loop delay, s.
    pub loop_delay: f64,
    /// Its runs (indices into the plan's specs).
    pub runs: std::ops::Range<usize>,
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
            .ok_or_else(|| EvalError::Invalid(format!("unknown scenario {s:?} (known: nominal, monte-carlo, random-disturbance, periodic-disturbance, inertia, sensor-noise, actuator-lag, latency, deployment)")))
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
    /// The controller's exchange delay, steps ([`EpisodeOptions::controller_delay`]).
    pub controller_delay: usize,
    /// What the delayed controller sends first.
    pub controller_delay_fill: DelayFill,
}

impl Default for ScenarioOptions {
    fn default() -> Self {
        Self {
            runs: None,
            seed: 0,
            overrides: Vec::new(),
            duration: 10.0,
            controller_delay: 0,
            controller_delay_fill: DelayFill::Initial,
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
    /// Blocks of runs summarised on their own (the latency levels; empty
    /// for the other scenarios).
    pub groups: Vec<Group>,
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
        let plan = Scenario::RandomDisturbance
            .plan(&ScenarioOptions {
                runs: Some(2),
                overrides: ov.clone(),
                ..Default::default()
            })
            .unwrap();
        assert_eq!(plan.specs.len(), 2);
        let p = &plan.specs[1].params;
        assert_eq!(p.iter().filter(|(n, _)| n == "disturbance_std").count(), 1);
        assert!(p.contains(&("disturbance_std".into(), 0.3)));
        assert!(p.contains(&("disturbance_seed".into(), 1.0)));
        assert_eq!(plan.floor, FLOOR_NOISY);

        let plan = Scenario::Inertia
            .plan(&ScenarioOptions {
                runs: Some(3),
                overrides: ov,
                ..Default::default()
            })
            .unwrap();
        assert_eq!(plan.specs.len(), 7);
        let x2 = &plan.specs[2];
        assert_eq!(x2.label, "x2");
        assert!(x2.params.contains(&("Ixx".into(), 0.02)));
        assert!(x2.params.contains(&("Izz".into(), 2.0 * 1.3e-2)));
        assert_eq!(x2.params.iter().filter(|(n, _)| n == "Ixx").count(), 1);
    }

    #[test]
    fn periodic_measures_settling_before_the_onset() {
        let plan = Scenario::PeriodicDisturbance
            .plan(&ScenarioOptions::default())
            .unwrap();
        assert_eq!(plan.specs.len(), 1);
        assert_eq!(plan.episode.settle_until, 5.0);
        assert_eq!(plan.episode.window_from, 5.0);
        assert_eq!(plan.specs[0].x0, NOMINAL_X0);
    }

    #[test]
    fn the_real_loop_scenarios_set_their_parameters() {
        let o = ScenarioOptions {
            runs: Some(3),
            seed: 5,
            ..Default::default()
        };
        let mc = Scenario::MonteCarlo.plan(&o).unwrap();
        let dep = Scenario::Deployment.plan(&o).unwrap();
        assert_eq!(dep.specs.len(), 3);
        let p = &dep.specs[2].params;
        assert!(p.contains(&("actuator_dead_time".into(), 0.02)));
        assert!(p.contains(&("actuator_time_constant".into(), 0.03)));
        assert!(p.contains(&("sensor_noise_seed".into(), 7.0)));
        assert!(p.contains(&("sensor_noise_rate".into(), 0.01)));
        // The same starts as the Monte Carlo scenario.
        assert_eq!(dep.specs[1].x0, mc.specs[1].x0);
        let noise = Scenario::SensorNoise.plan(&o).unwrap();
        assert!(!noise.specs[0]
            .params
            .iter()
            .any(|(n, _)| n.starts_with("actuator")));
        let lag = Scenario::ActuatorLag.plan(&o).unwrap();
        assert_eq!(
            lag.specs[0].params,
            [("actuator_time_constant".into(), 0.03)]
        );

        // One exchange step: the plant delays the other 10 ms.
        let o1 = ScenarioOptions {
            controller_delay: 1,
            ..o.clone()
        };
        let dep1 = Scenario::Deployment.plan(&o1).unwrap();
        assert!(dep1.specs[0]
            .params
            .contains(&("actuator_dead_time".into(), 0.01)));
        assert_eq!(dep1.episode.controller_delay, 1);
        let o3 = ScenarioOptions {
            controller_delay: 3,
            ..o.clone()
        };
        assert!(Scenario::Deployment.plan(&o3).is_err());

        let lat = Scenario::Latency.plan(&o).unwrap();
        assert_eq!(lat.specs.len(), 15);
        assert_eq!(lat.groups.len(), 5);
        assert_eq!(lat.groups[3].label, "30 ms");
        assert_eq!(lat.groups[3].runs, 9..12);
        assert!(lat.specs[10]
            .params
            .contains(&("actuator_dead_time".into(), 0.03)));
        assert_eq!(lat.specs[10].x0, mc.specs[1].x0);
        // Levels below the exchange delay are left out.
        let lat3 = Scenario::Latency.plan(&o3).unwrap();
        assert_eq!(lat3.groups.len(), 2);
        assert!(lat3.specs[0]
            .params
            .contains(&("actuator_dead_time".into(), 0.0)));
        assert_eq!(dead_time(30, 1).unwrap(), 0.02);
    }

    #[test]
    fn set_arguments_parse() {
        assert_eq!(parse_override("Ixx=0.01").unwrap(), ("Ixx".into(), 0.01));
        assert!(parse_override("Ixx").is_err());
        assert!(parse_override("Ixx=abc").is_err());
    }
}
