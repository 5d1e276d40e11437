//! `--task FILE`: which control task a command runs (the task file of
//! `rsddpg_task::taskfile`), its FMU, and the environment over it. Without
//! `--task` every command runs the built-in quadrotor task
//! (`tasks/quadrotor.json`, compiled into the binary), on
//! `target/fmu/QuadrotorAttitude.fmu` or `--fmu` as before.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use rsddpg_controller::{
    Controller, ControllerSpec, PidFile, PidLaw, Policy, ServoPid, ServoPidTask, TaskIo,
};
use rsddpg_eval::TaskProtocol;
use rsddpg_harness::{Fmu, FmuEnv};
use rsddpg_task::{Task, TaskEnv};

use crate::extension::Extension;
use crate::fmu_path;

/// The `--task` argument every task-aware command takes.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct TaskArg {
    /// The task file (JSON; docs/tasks.md) [default: the built-in
    /// quadrotor task, tasks/quadrotor.json]
    #[arg(long, value_name = "FILE")]
    pub task: Option<PathBuf>,
}

/// A task, checked against its opened FMU.
#[derive(Debug)]
pub struct Loaded {
    /// The task.
    pub task: Task,
    /// The task file as given (None: the built-in quadrotor task).
    pub file: Option<PathBuf>,
    /// The FMU's path.
    pub fmu_path: PathBuf,
    /// The opened FMU.
    pub fmu: Fmu,
    /// The plant extension the task declares (checked at load): its
    /// scenarios, laws and reports on top of the generic task's.
    pub extension: Option<&'static dyn Extension>,
    /// The tuned baseline a new run trains its residual on
    /// ([`Task::residual_file`]; None: the pure policy), whether or not
    /// it exists yet.
    pub residual: Option<PathBuf>,
    /// That baseline as the `base_law` config value (`{"pid": …}`), when
    /// its file exists (checked against the task at load).
    pub base: Option<serde_json::Value>,
    /// The plant's input dead time in steps ([`Loaded::measure_dead_time`]:
    /// [`rsddpg_task::input_dead_time`] from the nominal state with the
    /// task's `fmu_set`) when the task's `config` does not set
    /// `action_history`; None: not measured, or nothing showed.
    pub dead_time: Option<usize>,
}

/// The longest input dead time measured, in steps ([`Loaded::dead_time`]).
pub const DEAD_TIME_PROBE_STEPS: usize = 20;

impl Loaded {
    /// The task's environment: a fresh FMU instance as the task's MDP.
    pub fn env(&self) -> Result<TaskEnv<FmuEnv>> {
        let inner = FmuEnv::new(&self.fmu, self.task.env_spec())
            .with_context(|| format!("instantiating {}", self.fmu_path.display()))?;
        Ok(TaskEnv::new(&self.task, inner))
    }

    /// The parallel workers for `requested` (0: one per core) on the task's
    /// FMU: 1 unless it is known to be thread-safe
    /// ([`fmu_path::workers`]).
    pub fn workers(&self, requested: usize) -> usize {
        fmu_path::workers(&self.fmu, self.task.thread_safe, requested)
    }

    /// The evaluation protocol of the task (docs/tasks.md): Monte
    /// Carlo over the x0 ranges, the nominal x0, the success metric, the
    /// smoothness and tracking window (the episode's second half), with
    /// the task's `fmu_set` and the overrides on every run.
    pub fn protocol(&self, overrides: Vec<(String, f64)>) -> TaskProtocol {
        let t = &self.task;
        // The task's fixed parameters, then the command line's.
        let mut params: Vec<(String, f64)> = t
            .fmu_set
            .iter()
            .filter(|(n, _)| !overrides.iter().any(|(o, _)| o == *n))
            .map(|(n, v)| (n.clone(), *v))
            .collect();
        params.extend(overrides);
        let mut names: Vec<String> = t.initial.iter().map(|i| i.parameter.clone()).collect();
        names.extend(t.drawn_targets().map(|(_, t, _)| t.name.clone()));
        TaskProtocol {
            x0_range: t.x0_range(),
            nominal: t.nominal_x0(),
            x0_names: names,
            floor: t.success.floor,
            success_time: t.success.time,
            episode_steps: t.episode_steps(),
            window: TaskProtocol::last_half(t.episode_time),
            params,
        }
    }

    /// The controller a command-line word names on this task: `zero`, one
    /// of the task's `baselines`, or a policy file trained on this task
    /// (its `io` must be the task's).
    pub fn controller(&self, word: &str) -> Result<Box<dyn Controller + Send>> {
        let baselines = &self.task.baselines;
        if word == "zero" {
            return Ok(Box::new(rsddpg_controller::Zero));
        }
        if baselines.iter().any(|b| b == word) {
            if let Some(law) = self.extension.and_then(|e| e.baseline(word)) {
                return Ok(law);
            }
            return match word {
                "servo-pid" => Ok(Box::new(ServoPidTask(ServoPid {
                    dt: self.task.step,
                    ..ServoPid::default()
                }))),
                other if other.ends_with(".json") => self.pid_law(&self.task.dir.join(other)),
                other => bail!(
                    "the task's baseline {other:?} is not a built-in law (servo-pid, or its extension's) nor a tuned baseline file (.json, relative to the task file)"
                ),
            };
        }
        match rsddpg_controller::parse_spec(word) {
            Ok(ControllerSpec::PolicyFile(path)) if is_pid_file(Path::new(path)) => {
                self.pid_law(Path::new(path))
            }
            Ok(ControllerSpec::PolicyFile(path)) => {
                let policy = Policy::load(Path::new(path))?;
                let file = policy.file();
                let want = self.task.io();
                match &file.io {
                    Some(io) if *io == want => {}
                    Some(_) => bail!(
                        "{path} was trained on another task (its inputs/outputs are not {}'s)",
                        self.task.name
                    ),
                    // The extension's own policies read the plant as it is.
                    None if self.extension.is_some() => {}
                    None => bail!(
                        "{path} is a quadrotor policy (no task io); {} needs a policy trained on it",
                        self.task.name
                    ),
                }
                Ok(Box::new(policy))
            }
            _ => bail!(
                "unknown controller {word:?} for task {} (zero, {}a policy file)",
                self.task.name,
                baselines
                    .iter()
                    .map(|b| format!("{b}, "))
                    .collect::<String>()
            ),
        }
    }

    /// A tuned baseline file (`rsddpg baseline`) as this task's controller.
    fn pid_law(&self, path: &Path) -> Result<Box<dyn Controller + Send>> {
        Ok(Box::new(self.checked_pid(path)?))
    }

    /// A tuned baseline file read and checked against this task: its io
    /// must be the task's (integrals aside: the law keeps its own).
    fn checked_pid(&self, path: &Path) -> Result<PidLaw> {
        let mut file = PidFile::read(path)?;
        if file.is_stateless() && file.io.integral.is_some() && self.task.io().integral.is_none() {
            // On the task without its integral observations the law keeps
            // the same integrals itself (the same law: it alone commands, so
            // its own command is the one that freezes them).
            file.integral = file.io.integral.take();
        }
        let law = PidLaw::new(file)?;
        // A law that reads the observation's integrals needs this task's;
        // one with its own reads the inputs alone.
        let strip = |io: TaskIo| TaskIo {
            integral: if law.file().is_stateless() {
                io.integral
            } else {
                None
            },
            ..io
        };
        if strip(law.file().io.clone()) != strip(self.task.io()) {
            bail!(
                "{} is a baseline tuned on another task (its inputs/outputs are not {}'s)",
                path.display(),
                self.task.name
            );
        }
        Ok(law)
    }

    /// The column names of a task evaluation's traces
    /// (`rsddpg_eval::task::write_task_traces_csv`): the tracked errors
    /// `e_<target>`, the rates, the observations `obs_<variable>` and the
    /// integrals `int_<target>` (what the controller sees) and the commands `a_<input>` (in [−1, 1], before the
    /// task maps them onto the input's range).
    pub fn trace_columns(&self) -> rsddpg_eval::task::TraceColumns {
        let t = &self.task;
        rsddpg_eval::task::TraceColumns {
            state: t
                .targets
                .iter()
                .map(|g| format!("e_{}", g.name))
                .chain(t.rates.iter().cloned())
                .collect(),
            obs: t
                .observations
                .iter()
                .map(|o| format!("obs_{}", o.variable))
                .chain(t.integral_inputs().iter().map(|&i| {
                    format!("int_{}", t.observations[i].target.as_deref().unwrap_or("e"))
                }))
                .collect(),
            u: t.actions
                .iter()
                .map(|a| format!("a_{}", a.variable))
                .collect(),
        }
    }

    /// The trainer config layer the task sets (its defaults, the task
    /// file's path as `task`, `action_history` = the measured input dead
    /// time when it is not 0, and its residual: the baseline as
    /// `base_law`, the actor starting at zero and evaluated before the
    /// first episode, so that the baseline is the first candidate, its
    /// correction gated near the setpoint ([`rsddpg_task::Task::residual_gate`], unless
    /// the task's `config` sets `residual_gate`), and, when the task draws
    /// its plant, every evaluation on drawn plants).
    pub fn config_defaults(&self) -> serde_json::Map<String, serde_json::Value> {
        let mut m = self.task.config_defaults();
        if let Some(f) = &self.file {
            m.insert("task".into(), f.display().to_string().into());
        }
        if let Some(d) = self.dead_time.filter(|&d| d > 0) {
            m.insert("action_history".into(), d.into());
        }
        if let Some(base) = &self.base {
            m.insert("base_law".into(), base.clone());
            m.insert("actor_out_init".into(), 0.0.into());
            m.insert("eval_at_start".into(), true.into());
            if !self.task.randomize.is_empty() {
                m.insert("eval_randomize".into(), true.into());
            }
            if !self.task.config.contains_key("residual_gate") {
                if let Some(g) = self.task.residual_gate() {
                    m.insert(
                        "residual_gate".into(),
                        serde_json::to_value(g).expect("a gate serialises"),
                    );
                }
            }
        }
        m
    }

    /// Measures the plant's input dead time ([`Loaded::dead_time`]) when
    /// the task's `config` does not set `action_history`: what a command
    /// that resolves a training config (`train`, `study plan`, `bench`)
    /// calls before [`Loaded::config_defaults`]. It steps a fresh instance
    /// of the FMU (2 × 21 steps for one command).
    pub fn measure_dead_time(&mut self) {
        if self.task.config.contains_key("action_history") {
            return;
        }
        let params: Vec<(&str, f64)> = self
            .task
            .fmu_set
            .iter()
            .map(|(k, v)| (k.as_str(), *v))
            .collect();
        let x0 = self.task.nominal_x0();
        self.dead_time = self.env().ok().and_then(|mut env| {
            rsddpg_task::input_dead_time(&mut env, &x0, &params, DEAD_TIME_PROBE_STEPS)
        });
    }

    /// Trains the pure policy: no residual layer (`train --no-residual`).
    pub fn without_residual(&mut self) {
        (self.residual, self.base) = (None, None);
    }

    /// Trains the residual on the tuned baseline `path` (`train
    /// --residual`), checked against the task.
    pub fn set_residual(&mut self, path: &Path) -> Result<()> {
        let what = || format!("the residual's baseline {}", path.display());
        let law = self.checked_pid(path).with_context(what)?;
        self.base = Some(crate::train::base_law_of(&law)?);
        self.residual = Some(path.to_owned());
        Ok(())
    }

    /// The task's residual baseline file when it does not exist yet.
    pub fn missing_baseline(&self) -> Option<&Path> {
        self.residual.as_deref().filter(|_| self.base.is_none())
    }
}

/// Whether `path` holds a tuned baseline ([`PidFile`]) rather than a policy.
pub fn is_pid_file(path: &Path) -> bool {
    std::fs::read_to_string(path).is_ok_and(|t| PidFile::is_pid_json(&t))
}

/// The built-in quadrotor task, its paths relative to the workspace (the
/// task of every command run without `--task`).
pub fn builtin() -> Task {
    let root = fmu_path::workspace_root().unwrap_or_else(|| PathBuf::from("."));
    rsddpg_quadrotor::task(&root)
}

/// Loads the task (`file`, else the built-in quadrotor task), resolves and
/// opens its FMU (`fmu` replaces the task's), and checks every name of the
/// task against the FMU's model description (all problems, one line each;
/// nothing runs on a bad task).
pub fn load(file: Option<&Path>, fmu: Option<&Path>) -> Result<Loaded> {
    let (task, fmu_path) = match file {
        None => (builtin(), fmu_path::resolve(fmu)?),
        Some(f) => {
            let task = Task::load(f)?;
            let path = fmu_path::resolve_task_fmu(fmu, &task.fmu_path())?;
            (task, path)
        }
    };
    let opened = fmu_path::open(&fmu_path)?;
    let name = file.map_or("the built-in quadrotor task".into(), |f| {
        f.display().to_string()
    });
    let extension = crate::extension::of(&task).map_err(|e| anyhow::anyhow!("task {name}: {e}"))?;
    if let Err(problems) = task.check(opened.model_description()) {
        bail!(
            "task {name} does not fit {}:\n  {}",
            fmu_path.display(),
            problems.join("\n  ")
        );
    }
    let residual = task.residual_file();
    let mut loaded = Loaded {
        task,
        file: file.map(Path::to_owned),
        fmu_path,
        fmu: opened,
        extension,
        residual,
        base: None,
        dead_time: None,
    };
    if let Some(b) = loaded.residual.clone().filter(|b| b.is_file()) {
        loaded.set_residual(&b).with_context(|| {
            format!(
                "task {name} (tune its baseline again with `rsddpg baseline --task … --out {}`, or say \"residual\": false)",
                b.display()
            )
        })?;
        // The baseline a residual starts from is one the task is judged
        // beside (`evaluate`, `study summarize`), listed or not.
        let t = &mut loaded.task;
        if !t.baselines.iter().any(|x| t.dir.join(x) == b) {
            let abs = std::path::absolute(&b).unwrap_or(b);
            t.baselines.push(abs.display().to_string());
        }
    }
    Ok(loaded)
}

/// The task a run folder's config names (`task`, else the quadrotor).
pub fn of_config(cfg: &rsddpg_trainer::Config, fmu: Option<&Path>) -> Result<Loaded> {
    load(cfg.task.as_deref().map(Path::new), fmu)
}
