//! The task file: a control task over any FMI 2.0 Co-Simulation FMU as
//! data (one JSON file next to its FMU), so that the trainer, evaluation,
//! studies and the controller FMU serve a plant nobody here wrote.
//!
//! A task says which FMU outputs a controller observes (each with a scale,
//! and optionally the setpoint it is compared with), which FMU inputs it
//! drives (each with its physical range: the actor's [−1, 1] maps onto it),
//! which outputs track a setpoint (fixed, or drawn per episode), which
//! are the rates, how each episode starts (FMU parameters drawn from
//! ranges), the reward's weights, the success metric, and defaults of the
//! trainer's config. The schema is [`Task`]; docs/tasks.md documents
//! it with the repository's task files as examples.
//!
//! # What a task defines
//! - **x0** (what [`crate::env::TaskEnv`]'s `reset` takes, and what the
//!   trainer's curriculum and the evaluation's Monte Carlo draw): the
//!   `initial` parameters in order, then the setpoints of the targets whose
//!   `setpoint` is a range, in target order. Each entry is drawn
//!   mid + λ·half·U(−1, 1) from its range (λ the curriculum factor; 1 in
//!   evaluation); the nominal x0 is the entries' `nominal` values. A fixed
//!   setpoint is a constant, not part of x0.
//! - **the observation** i: output `variable`, minus its target's setpoint
//!   when `target` is set, wrapped into (−π, π] when `wrap` (or its target
//!   wraps); the network sees it divided by `scale`.
//! - **the true state** (the reward and every metric): the tracked errors
//!   (each target's `variable` − setpoint, wrapped if the target wraps),
//!   then the `rates` variables. The settling time is on ‖errors‖ with the
//!   band max(2 %·‖e(0)‖, `success.floor`); success = settled within
//!   `success.time`.
//! - **the command**: the actor's a ∈ [−1, 1] per action maps onto
//!   [lo, hi] with a = 0 at `trim` ([`rsddpg_controller::io::TaskIo::actuate`]).
//! - **the learner's starting point** ([`Residual`]): with the integral on,
//!   a new run trains a residual on the task's tuned baseline unless the
//!   task says `"residual": false`.
//!
//! # Checks ([`Task::check`])
//! Every name is checked against the FMU's model description before
//! anything runs: an unknown variable, a non-Real one, an input observed or
//! an output actuated, an initial-state name that is not a parameter, a
//! range the declared min/max excludes, a setpoint the tracked variable's
//! declared range excludes, a target no observation sees…: one line each.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rsddpg_controller::io::{IoInput, IoIntegral, IoOutput, IoSetpoint, TaskIo};
use rsddpg_harness::model_description::{Causality, ModelDescription, VarType};
use rsddpg_harness::EnvSpec;
use serde::{Deserialize, Serialize};

/// The `format` of a task file.
pub const FORMAT: &str = "rsddpg-task/1";

/// The error term's width, in tracking observation scales
/// ([`Task::reward_widths`]).
pub const K_ETA_SCALES: f64 = 5.0;
/// The precision term's width, in success floors ([`Task::reward_widths`]).
pub const K_PREC_FLOORS: f64 = 5.0;
/// The residual gate's width, in success floors ([`Task::residual_gate`]).
pub const GATE_FLOORS: f64 = 3.0;
/// The rate term's weight on a task that scores rates
/// ([`Task::reward_widths`]).
pub const W_OMEGA_RATES: f64 = 0.5;

/// The trainer's reward keys a task's `reward` section may set.
pub const REWARD_KEYS: [&str; 12] = [
    "reward",
    "w_eta",
    "k_eta",
    "w_omega",
    "k_omega",
    "w_prec",
    "k_prec",
    "prec_shape",
    "q_eta",
    "q_omega",
    "w_du",
    "w_u",
];

/// A task file (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Task {
    /// [`FORMAT`].
    pub format: String,
    /// A short name (run folders, tables).
    pub name: String,
    /// What the task is, in a sentence.
    #[serde(default)]
    pub description: String,
    /// The FMU, relative to the task file's folder (a command's `--fmu`
    /// replaces it).
    pub fmu: String,
    /// The control (communication) step, s.
    pub step: f64,
    /// The episode length, s (a whole number of steps).
    pub episode_time: f64,
    /// What the controller observes, in observation order.
    pub observations: Vec<Observation>,
    /// The outputs that track a setpoint (the errors the task scores).
    #[serde(default)]
    pub targets: Vec<Target>,
    /// What the controller drives, in action order.
    pub actions: Vec<Action>,
    /// Outputs scored as the rates ω (the reward's second term).
    #[serde(default)]
    pub rates: Vec<String>,
    /// FMU parameters that receive the initial state, in x0 order.
    #[serde(default)]
    pub initial: Vec<Initial>,
    /// The trainer's reward keys ([`REWARD_KEYS`]) for this task.
    #[serde(default)]
    pub reward: serde_json::Map<String, serde_json::Value>,
    /// The success metric.
    pub success: Success,
    /// FMU parameters fixed for every episode (the trainer's `fmu_set`).
    #[serde(default)]
    pub fmu_set: BTreeMap<String, f64>,
    /// FMU parameters drawn per training episode (the trainer's
    /// `randomize` syntax).
    #[serde(default)]
    pub randomize: serde_json::Map<String, serde_json::Value>,
    /// Bounds whose violation ends an episode in a true terminal state
    /// (not a time limit: the TD target does not bootstrap through it, and
    /// the run counts as not settled).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub termination: Vec<Termination>,
    /// Built-in classical laws to evaluate beside a learned policy.
    #[serde(default)]
    pub baselines: Vec<String>,
    /// Defaults of any other trainer config key (episodes, …), applied over
    /// the preset and under the user's config file and `--set`.
    #[serde(default)]
    pub config: serde_json::Map<String, serde_json::Value>,
    /// Integral-of-error observations ([`Integral`]; default on).
    #[serde(default, skip_serializing_if = "Integral::is_default")]
    pub integral: Integral,
    /// A plant extension the tool adds to this task (its own scenarios,
    /// baselines, figures and report), by the name the tool registers it
    /// under; the tool checks that the task is one its extension serves.
    /// None: the generic task alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extension: Option<String>,
    /// Whether a new run trains a residual policy on the task's tuned
    /// baseline ([`Residual`]; default: on when the integral is).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual: Option<Residual>,
    /// Whether the FMU's instances may run on several threads at once.
    /// Neither FMI 2.0 nor 3.0 promises it (many exported FMUs keep
    /// process-global state); None: the tool decides (its own FMUs yes,
    /// others no, so their parallel work runs on one thread).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thread_safe: Option<bool>,
    /// The folder the task file was read from (paths are relative to it).
    #[serde(skip)]
    pub dir: PathBuf,
}

/// The task's integral-of-error observations
/// ([`rsddpg_controller::io::IoIntegral`]): one per target that an
/// observation tracks (the first observation with that target), after the
/// observations. `true` (the default) uses the defaults below, `false`
/// none; an object overrides any of them:
/// - `band`, per integral: it integrates while |e| ≤ band (default a
///   quarter of its observation's `scale`);
/// - `limit`, per integral: the clamp |z| ≤ limit (default band ×
///   `success.time`), the observation z / limit;
/// - `saturation`: a command |a| ≥ it freezes them (default 0.99).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Integral {
    /// On with the defaults (`true`) or off (`false`).
    Switch(bool),
    /// On, with overrides.
    Custom(IntegralOverrides),
}

/// The keys of an [`Integral`] object.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegralOverrides {
    /// Bands, one per integral.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub band: Option<Vec<f64>>,
    /// Limits, one per integral.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit: Option<Vec<f64>>,
    /// The freezing command level.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub saturation: Option<f64>,
}

impl Default for Integral {
    fn default() -> Self {
        Integral::Switch(true)
    }
}

impl Integral {
    fn is_default(&self) -> bool {
        *self == Integral::Switch(true)
    }
}

/// The default freezing level of the integrals.
pub const INTEGRAL_SATURATION: f64 = 0.99;

/// Whether a new run of the task trains a residual policy (the command
/// pid(obs) plus π(obs), clipped) on its tuned baseline (`rsddpg
/// baseline`): the run starts at
/// the baseline and keeps a correction only if it beats it on fresh
/// states (docs/tasks.md). Absent: on when the task's `integral` is (the
/// baseline's I terms read the integral observations), on the baseline
/// file [`Task::residual_file`] finds. `false`: the pure policy. A string:
/// that baseline file, relative to the task file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Residual {
    /// On (`true`, the baseline file found as by default) or off.
    Switch(bool),
    /// On, on this baseline file (relative to the task file).
    File(String),
}

/// Where `rsddpg baseline` writes a task's tuned baseline by default
/// (relative to the working folder), and where a residual looks for it
/// when the task's `baselines` name no baseline file.
pub fn default_baseline_file(task_name: &str) -> PathBuf {
    PathBuf::from("results")
        .join("baselines")
        .join(format!("{task_name}.json"))
}

/// One observed output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Observation {
    /// The FMU output.
    pub variable: String,
    /// The network input is (value − setpoint) / scale.
    pub scale: f64,
    /// The target whose setpoint is subtracted (none: the raw value).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<String>,
    /// Wrap the observed value into (−π, π] (an angle; a target that wraps
    /// wraps its observations too).
    #[serde(default, skip_serializing_if = "is_false")]
    pub wrap: bool,
    /// The controller FMU's input name for it (default: `variable`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller_input: Option<String>,
}

/// A tracked output and its setpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Target {
    /// The setpoint's name (the controller FMU's parameter for it).
    pub name: String,
    /// The TRUE output that tracks it (the error is variable − setpoint).
    pub variable: String,
    /// A fixed value, or a range [lo, hi] drawn per episode.
    pub setpoint: Setpoint,
    /// The nominal case's setpoint (a drawn setpoint needs one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nominal: Option<f64>,
    /// The error is an angle: wrap it into (−π, π].
    #[serde(default, skip_serializing_if = "is_false")]
    pub wrap: bool,
}

/// A setpoint: fixed, or drawn per episode from a range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Setpoint {
    /// A constant.
    Fixed(f64),
    /// Drawn mid + λ·half·U(−1, 1) per episode.
    Range([f64; 2]),
}

/// One driven input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Action {
    /// The FMU input.
    pub variable: String,
    /// The physical range the actor's [−1, 1] maps onto.
    pub range: [f64; 2],
    /// The command at a = 0 (the equilibrium the actor is exact at).
    #[serde(default)]
    pub trim: f64,
}

/// One initial-state parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// The FMU parameter.
    pub parameter: String,
    /// The range it is drawn from (mid + λ·half·U(−1, 1)).
    pub range: [f64; 2],
    /// Its value in the nominal case.
    pub nominal: f64,
}

/// A termination bound: the episode ends in a terminal state at the first
/// step after which `variable` is outside `range` (or not finite).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Termination {
    /// A task variable: a target's tracked variable or a rate (its TRUE
    /// value, not the error), or an observed output (as measured).
    pub variable: String,
    /// The allowed range [lo, hi] (inclusive).
    pub range: [f64; 2],
}

/// Where a termination bound's value comes from ([`Task::termination_sources`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TermSource {
    /// Index into the true state (targets' variables, then the rates),
    /// before the setpoints are subtracted.
    State(usize),
    /// Index into the observed outputs (raw, as measured).
    Obs(usize),
}

/// The success metric: settled (‖errors‖ inside max(2 %·‖e(0)‖, floor) from
/// then on) within `time`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Success {
    /// The band's floor, in the errors' units.
    pub floor: f64,
    /// Settled within this, s.
    pub time: f64,
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// Why a task file could not be used: every problem found, one line each.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", self.lines())]
pub struct TaskError {
    /// The task file (or the name of a built-in task).
    pub source_name: String,
    /// One message per problem.
    pub problems: Vec<String>,
}

impl TaskError {
    fn lines(&self) -> String {
        let mut s = format!("task {}:", self.source_name);
        for p in &self.problems {
            s.push_str("\n  ");
            s.push_str(p);
        }
        s
    }
}

impl Task {
    /// Reads and parses a task file (not yet checked against its FMU:
    /// [`Task::check`]).
    pub fn load(path: &Path) -> Result<Task, TaskError> {
        let err = |m: String| TaskError {
            source_name: path.display().to_string(),
            problems: vec![m],
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(format!("cannot read: {e}")))?;
        let dir = path.parent().unwrap_or(Path::new(".")).to_owned();
        Task::parse(&text, dir).map_err(err)
    }

    /// Parses a task file's text; `dir` is the folder its paths are
    /// relative to. Checks what needs no FMU ([`Task::check_self`]).
    pub fn parse(text: &str, dir: PathBuf) -> Result<Task, String> {
        let mut t: Task =
            serde_json::from_str(text).map_err(|e| format!("not a task file: {e}"))?;
        t.dir = dir;
        let p = t.check_self();
        if !p.is_empty() {
            return Err(p.join("\n  "));
        }
        Ok(t)
    }

    /// The FMU's path (`fmu` relative to the task file's folder).
    pub fn fmu_path(&self) -> PathBuf {
        self.dir.join(&self.fmu)
    }

    /// Control steps per episode.
    pub fn episode_steps(&self) -> usize {
        (self.episode_time / self.step).round() as usize
    }

    /// The targets whose setpoint is drawn per episode, in target order.
    pub fn drawn_targets(&self) -> impl Iterator<Item = (usize, &Target, [f64; 2])> {
        self.targets
            .iter()
            .enumerate()
            .filter_map(|(i, t)| match t.setpoint {
                Setpoint::Range(r) => Some((i, t, r)),
                Setpoint::Fixed(_) => None,
            })
    }

    /// The x0 ranges: the initial parameters', then the drawn setpoints'.
    pub fn x0_range(&self) -> Vec<[f64; 2]> {
        let mut v: Vec<[f64; 2]> = self.initial.iter().map(|i| i.range).collect();
        v.extend(self.drawn_targets().map(|(_, _, r)| r));
        v
    }

    /// The nominal x0.
    pub fn nominal_x0(&self) -> Vec<f64> {
        let mut v: Vec<f64> = self.initial.iter().map(|i| i.nominal).collect();
        v.extend(
            self.drawn_targets()
                .map(|(_, t, r)| t.nominal.unwrap_or(0.5 * (r[0] + r[1]))),
        );
        v
    }

    /// Each termination bound's source and range, in file order (a
    /// variable of the true state first, else an observation; `None` for a
    /// variable that is neither, which [`Task::check_self`] reports).
    pub fn termination_sources(&self) -> Vec<Option<(TermSource, [f64; 2])>> {
        let state: Vec<&str> = self
            .targets
            .iter()
            .map(|t| t.variable.as_str())
            .chain(self.rates.iter().map(String::as_str))
            .collect();
        self.termination
            .iter()
            .map(|b| {
                let src = state
                    .iter()
                    .position(|v| *v == b.variable)
                    .map(TermSource::State)
                    .or_else(|| {
                        self.observations
                            .iter()
                            .position(|o| o.variable == b.variable)
                            .map(TermSource::Obs)
                    });
                src.map(|s| (s, b.range))
            })
            .collect()
    }

    /// The harness spec: observe the observations' variables, score the
    /// targets' variables then the rates, drive the actions, start from
    /// the initial parameters.
    pub fn env_spec(&self) -> EnvSpec {
        EnvSpec {
            obs: self
                .observations
                .iter()
                .map(|o| o.variable.clone())
                .collect(),
            state: self
                .targets
                .iter()
                .map(|t| t.variable.clone())
                .chain(self.rates.iter().cloned())
                .collect(),
            act: self.actions.iter().map(|a| a.variable.clone()).collect(),
            x0_params: self.initial.iter().map(|i| i.parameter.clone()).collect(),
            dt: self.step,
        }
    }

    /// The controller's side of the task: what the controller FMU reads,
    /// the setpoints, what it drives (stored in the policy file).
    pub fn io(&self) -> TaskIo {
        let target_index = |name: &Option<String>| {
            name.as_ref()
                .and_then(|n| self.targets.iter().position(|t| &t.name == n))
        };
        TaskIo {
            inputs: self
                .observations
                .iter()
                .map(|o| {
                    let sp = target_index(&o.target);
                    IoInput {
                        name: o.controller_input.clone().unwrap_or(o.variable.clone()),
                        plant: o.variable.clone(),
                        setpoint: sp,
                        wrap: o.wrap || sp.is_some_and(|i| self.targets[i].wrap),
                    }
                })
                .collect(),
            setpoints: self
                .targets
                .iter()
                .map(|t| IoSetpoint {
                    name: t.name.clone(),
                    start: match t.setpoint {
                        Setpoint::Fixed(v) => v,
                        Setpoint::Range(r) => t.nominal.unwrap_or(0.5 * (r[0] + r[1])),
                    },
                })
                .collect(),
            outputs: self
                .actions
                .iter()
                .map(|a| IoOutput {
                    name: a.variable.clone(),
                    range: a.range,
                    trim: a.trim,
                })
                .collect(),
            integral: self.io_integral(),
        }
    }

    /// The observations the integrals integrate: for each target with an
    /// observation tracking it, the first such observation's index.
    pub fn integral_inputs(&self) -> Vec<usize> {
        if self.integral == Integral::Switch(false) {
            return Vec::new();
        }
        self.tracking_observations()
    }

    /// The gate a residual on this task's tuned baseline is trained with
    /// (the scale-free default): its correction fades inside a few success
    /// floors of the setpoint, over the tracking observations, width
    /// [`GATE_FLOORS`] × `success.floor`, so the settled loop is the
    /// baseline's. None when no observation tracks a target.
    pub fn residual_gate(&self) -> Option<rsddpg_controller::ResidualGate> {
        let inputs = self.tracking_observations();
        let width = GATE_FLOORS * self.success.floor;
        (!inputs.is_empty()).then_some(rsddpg_controller::ResidualGate { inputs, width })
    }

    /// For each target with an observation tracking it, the first such
    /// observation's index (the one whose scale is the target's error
    /// scale).
    fn tracking_observations(&self) -> Vec<usize> {
        self.targets
            .iter()
            .filter_map(|t| {
                self.observations
                    .iter()
                    .position(|o| o.target.as_deref() == Some(t.name.as_str()))
            })
            .collect()
    }

    /// The io's integrals ([`Integral`]; None when off or when no
    /// observation tracks a target).
    fn io_integral(&self) -> Option<IoIntegral> {
        let inputs = self.integral_inputs();
        if inputs.is_empty() {
            return None;
        }
        let o = match &self.integral {
            Integral::Custom(o) => o.clone(),
            Integral::Switch(_) => IntegralOverrides::default(),
        };
        let band = o.band.unwrap_or_else(|| {
            inputs
                .iter()
                .map(|&i| 0.25 * self.observations[i].scale)
                .collect()
        });
        let limit = o
            .limit
            .unwrap_or_else(|| band.iter().map(|b| b * self.success.time).collect());
        Some(IoIntegral {
            inputs,
            band,
            limit,
            saturation: o.saturation.unwrap_or(INTEGRAL_SATURATION),
            dt: self.step,
        })
    }

    /// The tuned baseline a new run trains its residual on ([`Residual`]),
    /// None for the pure policy: the `residual` file; else the first of
    /// the task's `baselines` that is a file (`.json`, relative to the
    /// task file); else [`default_baseline_file`]. The file may not exist
    /// yet (`rsddpg train` tunes it then).
    pub fn residual_file(&self) -> Option<PathBuf> {
        if self.integral_inputs().is_empty() {
            return None;
        }
        match &self.residual {
            Some(Residual::Switch(false)) => None,
            Some(Residual::File(f)) => Some(self.dir.join(f)),
            None | Some(Residual::Switch(true)) => Some(
                self.baselines
                    .iter()
                    .find(|b| b.ends_with(".json"))
                    .map_or_else(|| default_baseline_file(&self.name), |b| self.dir.join(b)),
            ),
        }
    }

    /// The trainer config keys the task sets (the layer between the preset
    /// and the user's config file): `obs_scale`, `x0_range`,
    /// `eval_nominal`, `episode_steps`, `settle_floor`, `success_time`,
    /// `io`, the reward keys, `fmu_set`, `randomize`, then `config`.
    pub fn config_defaults(&self) -> serde_json::Map<String, serde_json::Value> {
        use serde_json::{json, Value};
        let mut m = serde_json::Map::new();
        // The integrals' observations are z / limit, already in [−1, 1].
        let scales: Vec<f64> = self
            .observations
            .iter()
            .map(|o| o.scale)
            .chain(self.integral_inputs().iter().map(|_| 1.0))
            .collect();
        m.insert("obs_scale".into(), json!(scales));
        m.insert("x0_range".into(), json!(self.x0_range()));
        m.insert("eval_nominal".into(), json!(self.nominal_x0()));
        m.insert("episode_steps".into(), json!(self.episode_steps()));
        m.insert("settle_floor".into(), json!(self.success.floor));
        m.insert("success_time".into(), json!(self.success.time));
        m.insert(
            "io".into(),
            serde_json::to_value(self.io()).expect("TaskIo serialises"),
        );
        m.extend(self.reward_widths());
        for (k, v) in &self.reward {
            m.insert(k.clone(), v.clone());
        }
        if !self.fmu_set.is_empty() {
            m.insert("fmu_set".into(), json!(self.fmu_set));
        }
        if !self.randomize.is_empty() {
            m.insert("randomize".into(), Value::Object(self.randomize.clone()));
        }
        for (k, v) in &self.config {
            m.insert(k.clone(), v.clone());
        }
        m
    }

    /// The reward's widths derived from what the task states (the
    /// scale-free defaults, under the task's own `reward` and `config`
    /// keys), for the reward form the task names (default exponential):
    /// - `k_eta` = [`K_ETA_SCALES`] / s_η, s_η the norm of the tracking
    ///   observations' scales (one per target): the error term is e⁻⁵ at
    ///   an error of one scale;
    /// - `k_prec` = [`K_PREC_FLOORS`] / the success floor: the precision
    ///   term is e⁻⁵ at the settling band's floor, so it rewards being
    ///   inside the band and not merely near it;
    /// - `w_omega` 0.5 when the task scores rates, else 0, and `k_omega` =
    ///   1 / s_ω, s_ω the norm of the rates' scales: the scale of the
    ///   observation of that variable (by `variable` or `controller_input`),
    ///   else the rate that crosses s_η in a fifth of the success time;
    /// - quadratic: `q_eta` = 1 / s_η², `q_omega` = 1 / s_ω².
    ///
    /// Empty without targets (the preset's widths stay).
    pub fn reward_widths(&self) -> serde_json::Map<String, serde_json::Value> {
        let mut m = serde_json::Map::new();
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let eta: Vec<f64> = self
            .tracking_observations()
            .iter()
            .map(|&i| self.observations[i].scale)
            .collect();
        if eta.is_empty() {
            return m;
        }
        let s_eta = norm(&eta);
        let rate_fallback = 5.0 * s_eta / self.success.time;
        let omega: Vec<f64> = self
            .rates
            .iter()
            .map(|r| {
                self.observations
                    .iter()
                    .find(|o| &o.variable == r || o.controller_input.as_ref() == Some(r))
                    .map_or(rate_fallback, |o| o.scale)
            })
            .collect();
        let s_omega = norm(&omega);
        let kind = self
            .reward
            .get("reward")
            .or_else(|| self.config.get("reward"));
        let quadratic = kind.and_then(|v| v.as_str()) == Some("quadratic");
        if quadratic {
            m.insert("q_eta".into(), (1.0 / (s_eta * s_eta)).into());
            if !omega.is_empty() {
                m.insert("q_omega".into(), (1.0 / (s_omega * s_omega)).into());
            }
        } else {
            m.insert("k_eta".into(), (K_ETA_SCALES / s_eta).into());
            m.insert("k_prec".into(), (K_PREC_FLOORS / self.success.floor).into());
            if omega.is_empty() {
                m.insert("w_omega".into(), 0.0.into());
            } else {
                m.insert("w_omega".into(), W_OMEGA_RATES.into());
                m.insert("k_omega".into(), (1.0 / s_omega).into());
            }
        }
        m
    }

    /// The checks that need no FMU: the format, the numbers, the
    /// cross-references. One line per problem (empty: none).
    pub fn check_self(&self) -> Vec<String> {
        let mut p = Vec::new();
        if self.format != FORMAT {
            p.push(format!("format is {:?}, expected {FORMAT:?}", self.format));
        }
        if self.name.trim().is_empty() {
            p.push("name is empty".into());
        }
        if !(self.step.is_finite() && self.step > 0.0) {
            p.push(format!(
                "step must be a positive number of seconds, found {}",
                self.step
            ));
        } else {
            let n = self.episode_time / self.step;
            if !(self.episode_time.is_finite() && n >= 1.0 && (n - n.round()).abs() < 1e-9) {
                p.push(format!(
                    "episode_time {} s is not a whole number (≥ 1) of steps of {} s",
                    self.episode_time, self.step
                ));
            }
        }
        if self.observations.is_empty() {
            p.push("observations: none (the controller must see something)".into());
        }
        if self.actions.is_empty() {
            p.push("actions: none (the controller must drive an input)".into());
        }
        if self.targets.is_empty() {
            p.push("targets: none (a task tracks at least one output)".into());
        }
        for (i, o) in self.observations.iter().enumerate() {
            if !(o.scale.is_finite() && o.scale > 0.0) {
                p.push(format!(
                    "observations[{i}] {:?}: scale must be positive, found {}",
                    o.variable, o.scale
                ));
            }
            if let Some(t) = &o.target {
                if !self.targets.iter().any(|x| &x.name == t) {
                    p.push(format!(
                        "observations[{i}] {:?}: target {t:?} is not one of the targets",
                        o.variable
                    ));
                }
            }
        }
        for t in &self.targets {
            if !self
                .observations
                .iter()
                .any(|o| o.target.as_ref() == Some(&t.name))
            {
                p.push(format!(
                    "targets {:?}: no observation is compared with it (give one `\"target\": {:?}`), \
                     so the controller could not see its setpoint",
                    t.name, t.name
                ));
            }
            match t.setpoint {
                Setpoint::Fixed(v) if !v.is_finite() => {
                    p.push(format!("targets {:?}: setpoint {v} is not finite", t.name))
                }
                Setpoint::Range([lo, hi]) => {
                    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                        p.push(format!(
                            "targets {:?}: setpoint range [{lo}, {hi}] is not lo ≤ hi",
                            t.name
                        ));
                    }
                    if let Some(n) = t.nominal {
                        if !(lo..=hi).contains(&n) {
                            p.push(format!(
                                "targets {:?}: nominal {n} is outside the setpoint range [{lo}, {hi}]",
                                t.name
                            ));
                        }
                    }
                }
                Setpoint::Fixed(_) => {}
            }
        }
        let mut seen: Vec<&str> = Vec::new();
        for t in &self.targets {
            if seen.contains(&t.name.as_str()) {
                p.push(format!("targets {:?}: the name is used twice", t.name));
            }
            seen.push(&t.name);
        }
        for a in &self.actions {
            let [lo, hi] = a.range;
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                p.push(format!(
                    "actions {:?}: range [{lo}, {hi}] is not lo < hi",
                    a.variable
                ));
            } else if !(lo..=hi).contains(&a.trim) {
                p.push(format!(
                    "actions {:?}: trim {} is outside the range [{lo}, {hi}]",
                    a.variable, a.trim
                ));
            }
        }
        for i in &self.initial {
            let [lo, hi] = i.range;
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                p.push(format!(
                    "initial {:?}: range [{lo}, {hi}] is not lo ≤ hi",
                    i.parameter
                ));
            } else if !(lo..=hi).contains(&i.nominal) {
                p.push(format!(
                    "initial {:?}: nominal {} is outside the range [{lo}, {hi}]",
                    i.parameter, i.nominal
                ));
            }
        }
        for k in self.reward.keys() {
            if !REWARD_KEYS.contains(&k.as_str()) {
                p.push(format!(
                    "reward: {k:?} is not a reward key (one of {})",
                    REWARD_KEYS.join(", ")
                ));
            }
        }
        for (b, src) in self.termination.iter().zip(self.termination_sources()) {
            let [lo, hi] = b.range;
            if src.is_none() {
                p.push(format!(
                    "termination {:?}: not a variable of the task (a target's variable, a rate \
                     or an observation)",
                    b.variable
                ));
            }
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                p.push(format!(
                    "termination {:?}: range [{lo}, {hi}] is not lo < hi",
                    b.variable
                ));
            }
        }
        if !(self.success.floor.is_finite() && self.success.floor > 0.0) {
            p.push(format!(
                "success.floor must be positive, found {}",
                self.success.floor
            ));
        }
        if !(self.success.time > 0.0 && self.success.time <= self.episode_time) {
            p.push(format!(
                "success.time {} s must be in (0, episode_time = {} s]",
                self.success.time, self.episode_time
            ));
        }
        if let Some(ig) = self.io_integral() {
            let io = TaskIo {
                integral: None,
                ..self.io()
            };
            p.extend(
                ig.problems(&io)
                    .into_iter()
                    .map(|m| m.replace("io.integral", "integral")),
            );
        } else if matches!(self.integral, Integral::Custom(_)) {
            p.push(
                "integral: no observation tracks a target, so there is nothing to integrate".into(),
            );
        }
        let asks = matches!(
            self.residual,
            Some(Residual::Switch(true) | Residual::File(_))
        );
        if asks && self.integral_inputs().is_empty() {
            p.push(
                "residual: the baseline's I terms read the integral observations, and this task has none (turn \"integral\" on, or say \"residual\": false)".into(),
            );
        }
        p
    }

    /// Checks every name against the FMU's model description (module docs):
    /// all problems, one line each, or Ok.
    pub fn check(&self, md: &ModelDescription) -> Result<(), Vec<String>> {
        let mut p = self.check_self();
        let fmu = &md.model_name;
        // The variable `name` in `role`, Real and of one of `causalities`.
        let var = |role: &str, name: &str, causalities: &[Causality], p: &mut Vec<String>| {
            let Ok(v) = md.variable(name) else {
                p.push(format!("{role}: {name:?} is not a variable of {fmu}"));
                return None;
            };
            if v.ty != VarType::Real {
                p.push(format!("{role}: {name:?} is {:?}, not Real", v.ty));
                return None;
            }
            if !causalities.contains(&v.causality) {
                let what = match v.causality {
                    Causality::Input => "an input",
                    Causality::Output => "an output",
                    Causality::Parameter => "a parameter",
                    Causality::CalculatedParameter => "a calculated parameter",
                    Causality::StructuralParameter => "a structural parameter",
                    Causality::Local => "a local variable",
                    Causality::Independent => "the independent variable",
                };
                let want = match causalities[0] {
                    Causality::Input => "an input",
                    Causality::Parameter => "a parameter",
                    _ => "an output",
                };
                p.push(format!("{role}: {name:?} is {what} of {fmu}, not {want}"));
                return None;
            }
            Some((v.min, v.max))
        };
        let outside = |lo: f64, hi: f64, b: (Option<f64>, Option<f64>)| {
            b.0.is_some_and(|m| lo < m) || b.1.is_some_and(|m| hi > m)
        };
        let declared = |b: (Option<f64>, Option<f64>)| {
            format!(
                "[{}, {}]",
                b.0.map_or("-inf".into(), |v| v.to_string()),
                b.1.map_or("inf".into(), |v| v.to_string())
            )
        };
        let out = [Causality::Output];
        for o in &self.observations {
            var("observations", &o.variable, &out, &mut p);
        }
        for t in &self.targets {
            if let Some(b) = var(&format!("targets {:?}", t.name), &t.variable, &out, &mut p) {
                let (lo, hi) = match t.setpoint {
                    Setpoint::Fixed(v) => (v, v),
                    Setpoint::Range(r) => (r[0], r[1]),
                };
                if outside(lo, hi, b) {
                    p.push(format!(
                        "targets {:?}: setpoint [{lo}, {hi}] is outside {:?}'s declared range {}",
                        t.name,
                        t.variable,
                        declared(b)
                    ));
                }
            }
        }
        for r in &self.rates {
            var("rates", r, &out, &mut p);
        }
        for a in &self.actions {
            if let Some(b) = var("actions", &a.variable, &[Causality::Input], &mut p) {
                if outside(a.range[0], a.range[1], b) {
                    p.push(format!(
                        "actions {:?}: range [{}, {}] is outside the declared range {}",
                        a.variable,
                        a.range[0],
                        a.range[1],
                        declared(b)
                    ));
                }
            }
        }
        for i in &self.initial {
            if let Some(b) = var("initial", &i.parameter, &[Causality::Parameter], &mut p) {
                if outside(i.range[0], i.range[1], b) {
                    p.push(format!(
                        "initial {:?}: range [{}, {}] is outside the declared range {}",
                        i.parameter,
                        i.range[0],
                        i.range[1],
                        declared(b)
                    ));
                }
            }
        }
        for name in self.fmu_set.keys().chain(self.randomize.keys()) {
            match md.variable(name) {
                Err(_) => p.push(format!(
                    "fmu_set/randomize: {name:?} is not a variable of {fmu}"
                )),
                Ok(v) if v.causality != Causality::Parameter => p.push(format!(
                    "fmu_set/randomize: {name:?} is not a parameter of {fmu}"
                )),
                Ok(_) => {}
            }
        }
        if p.is_empty() {
            Ok(())
        } else {
            Err(p)
        }
    }
}

#[cfg(test)]
mod tests;
