//! `rsddpg study plan STUDY.json --out DIR`: the study file and the plan.
//!
//! A study file (JSON):
//!
//! ```json
//! {
//!   "name": "k-eta",
//!   "description": "the exponential reward's angle decay",
//!   "preset": "rs-ddpg",
//!   "set": {"episode_steps": 1000},
//!   "episodes": 300,
//!   "seeds": [0, 1, 2, 3, 4],
//!   "variants": [
//!     {"name": "k_eta-5", "set": {"k_eta": 5}},
//!     {"name": "k_eta-20", "set": {"k_eta": 20}},
//!     {"name": "old-k_eta-20", "runs": {"0": "runs/old/seed0"}}
//!   ],
//!   "evaluation": {"mc_runs": 1000, "mc_seed": 2027}
//! }
//! ```
//!
//! A variant's config is the preset (the variant's `"preset"`, else the
//! study's), then the study's `set`, then the variant's `set` (the keys of
//! `rsddpg train --set`, with exact JSON types), then `seed` and `episodes`.
//! A variant with `"runs"` (seed → run folder, relative to the study file)
//! is *external*: already trained elsewhere, summarised as it is, never
//! trained (how runs made under older defaults join a study honestly).
//!
//! Jobs are numbered seed-major (all variants of the first seed, then the
//! next seed), so a study stopped part-way has every variant at the same
//! number of seeds. `plan.json` holds each job's full resolved config: the
//! runners train exactly that, whatever the defaults are when they run.
//!
//! # A task
//! `"task": "path/to/task.json"` (relative to the study file, as external
//! runs are) makes every job train and be evaluated on that task file
//! (docs/tasks.md) instead of the built-in quadrotor task. The plan
//! loads it and checks it against its FMU, and every job's config is
//! resolved with the task's layer between the preset and the study's sets:
//! preset → the task's `config_defaults` → the study's `set` → the
//! variant's `set` → `seed`, `episodes` (as `rsddpg train --task`). The
//! task file's path is stored **relative to the study folder** (or
//! absolute when the two share no ancestor but the root), in `plan.json`'s
//! `task` and in every job's config `task`: the folder `study run` trains
//! from (it changes into the study folder), so the path is usable there
//! whichever machine made the plan. (`rsddpg train --resume` of such a
//! run folder must run from the study folder too, or be given the run's
//! config with an absolute `task`.) A study without `task` plans exactly
//! as before: its `plan.json` has no `task` key. On a task other than the
//! quadrotor, the summary evaluates the task's Monte Carlo starts and
//! nominal case only: the quadrotor's evaluation options (`inertia_draws`,
//! `sweep_runs`, `deployment`, `controller_delay`) are refused.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use rsddpg_trainer::train::files;
use rsddpg_trainer::Config;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::json_hash;

/// The plan's format tag.
pub const FORMAT: &str = "rsddpg-study-plan/1";
/// The plan's file name in the study folder.
pub const PLAN_FILE: &str = "plan.json";
/// The run folders' parent in the study folder (the same as a results
/// folder's, so `reproduce` is a study).
pub const RUNS_DIR: &str = rsddpg_quadrotor::report::RUNS_DIR;
/// The default Monte Carlo seed of a study's summary: not the trainer's
/// evaluation seed (12345), so the summary's starts are not the states the
/// policy was selected on.
pub const DEFAULT_MC_SEED: u64 = 2027;

/// Arguments of `rsddpg study plan`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The study file (JSON).
    #[arg(value_name = "STUDY.json")]
    pub study: PathBuf,
    /// The study folder (plan.json, runs/, jobs/, eval/, STUDY.md).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// A study file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// The study's name (the report's title).
    pub name: String,
    /// What the study asks.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// The task file of every job, relative to the study file (None: the
    /// built-in quadrotor task).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<PathBuf>,
    /// The base preset of every variant (default rs-ddpg).
    #[serde(default = "default_preset")]
    pub preset: String,
    /// Config overrides of every variant (the keys of `--set`).
    #[serde(default, skip_serializing_if = "Map::is_empty")]
    pub set: Map<String, Value>,
    /// Training episodes per job (default: the preset's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub episodes: Option<usize>,
    /// The seeds of every trained variant.
    #[serde(default)]
    pub seeds: Vec<u64>,
    /// The variants.
    pub variants: Vec<Variant>,
    /// How `study summarize` evaluates the selected policies.
    #[serde(default)]
    pub evaluation: Evaluation,
}

fn default_preset() -> String {
    "rs-ddpg".into()
}

/// One variant: a name and its config overrides, or external runs.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    /// The variant's name (a folder name: letters, digits, `-`, `_`, `.`).
    pub name: String,
    /// What the variant changes.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// The variant's preset (default: the study's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// Config overrides, applied after the study's.
    #[serde(default, skip_serializing_if = "Map::is_empty")]
    pub set: Map<String, Value>,
    /// External runs, seed → run folder (relative to the study file):
    /// summarised, never trained.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runs: Option<BTreeMap<String, PathBuf>>,
    /// `false`: the pure policy on a task that trains a residual on its
    /// tuned baseline by default (as `train --no-residual`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual: Option<bool>,
}

/// The summary's evaluation protocol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Evaluation {
    /// Monte Carlo runs per policy (SPEC §4: 1000 as our bar).
    #[serde(default = "default_mc_runs")]
    pub mc_runs: usize,
    /// Seed of the Monte Carlo starts; must differ from every job's
    /// `eval_seed` (the training evaluation states).
    #[serde(default = "default_mc_seed")]
    pub mc_seed: u64,
    /// Also evaluate the inertia scenario (the nominal start with I ×0.5,
    /// ×1.5, ×2, ×3 and this many random ±50 % per-axis draws, seed
    /// `mc_seed`); None: not evaluated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia_draws: Option<usize>,
    /// Also run the inertia sweep (Ixx = Iyy and Izz scales 0.5…3, SPEC §4)
    /// with this many Monte Carlo starts per grid point; None: not run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep_runs: Option<usize>,
    /// Also evaluate the deployment scenario (SPEC §4 "The real loop":
    /// `mc_runs` starts from `mc_seed` behind 20 ms of loop delay, a 30 ms
    /// actuator lag and sensor noise); the report gains its success, t_s
    /// and smoothness.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub deployment: bool,
    /// The controller's exchange delay in every evaluation, steps (as
    /// `rsddpg evaluate --controller-delay`; the deployment scenario's loop
    /// delay stays 20 ms in total).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub controller_delay: usize,
    /// A task study: draw the task's `randomize` parameters for every Monte
    /// Carlo run (`rsddpg evaluate --randomized`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub randomized: bool,
}

impl Evaluation {
    /// The keys set that a plant extension reads (the quadrotor's
    /// scenarios: [`crate::extension::Extension::check_study`]); a generic
    /// task takes none of them.
    pub fn extension_keys(&self) -> Vec<&'static str> {
        let set = [
            ("inertia_draws", self.inertia_draws.is_some()),
            ("sweep_runs", self.sweep_runs.is_some()),
            ("deployment", self.deployment),
            ("controller_delay", self.controller_delay > 0),
        ];
        set.into_iter()
            .filter(|(_, on)| *on)
            .map(|(k, _)| k)
            .collect()
    }
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

fn default_mc_runs() -> usize {
    1000
}

fn default_mc_seed() -> u64 {
    DEFAULT_MC_SEED
}

impl Default for Evaluation {
    fn default() -> Self {
        Evaluation {
            mc_runs: default_mc_runs(),
            mc_seed: default_mc_seed(),
            inertia_draws: None,
            sweep_runs: None,
            deployment: false,
            controller_delay: 0,
            randomized: false,
        }
    }
}

/// The resolved study (`DIR/plan.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Plan {
    /// [`FORMAT`].
    pub format: String,
    /// The study's name.
    pub name: String,
    /// The study's description.
    #[serde(default)]
    pub description: String,
    /// The study's task file, relative to the study folder (or absolute):
    /// the `task` of every job's config (None: the built-in quadrotor
    /// task).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<String>,
    /// The study file as it was read.
    pub study: StudyFile,
    /// The variants in order (trained and external).
    pub variants: Vec<String>,
    /// The jobs to train, by index.
    pub jobs: Vec<Job>,
    /// The external runs (summarised, never trained).
    #[serde(default)]
    pub external: Vec<ExternalRun>,
}

/// One trained job.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Job {
    /// Position in `jobs` (the `--index` of `study run`).
    pub index: usize,
    /// Variant name.
    pub variant: String,
    /// Seed.
    pub seed: u64,
    /// The run folder, relative to the study folder.
    pub run: String,
    /// [`super::json_hash`] of the resolved config when planned.
    pub config_hash: String,
    /// The resolved config (as JSON; parsed through `Config` when used).
    pub config: Value,
}

/// A run trained outside the study.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ExternalRun {
    /// Variant name.
    pub variant: String,
    /// Seed.
    pub seed: u64,
    /// The run folder: relative to the study folder when inside it, else
    /// absolute.
    pub run: String,
    /// Hash of the run's config.json as JSON (not parsed through `Config`:
    /// runs made under older defaults stay readable).
    pub config_hash: String,
}

impl Job {
    /// The job's config, parsed through today's `Config`.
    pub fn config(&self) -> Result<Config> {
        serde_json::from_value(self.config.clone()).with_context(|| {
            format!(
                "job {} ({} seed{}): its planned config no longer parses as a Config (the config keys changed since the plan was made; plan the study again)",
                self.index, self.variant, self.seed
            )
        })
    }

    /// A short label: `variant seedK`.
    pub fn label(&self) -> String {
        format!("{} seed{}", self.variant, self.seed)
    }
}

impl Plan {
    /// Reads `DIR/plan.json`.
    pub fn load(dir: &Path) -> Result<Plan> {
        let p = dir.join(PLAN_FILE);
        let text = std::fs::read_to_string(&p).with_context(|| {
            format!(
                "reading {} (make it with `rsddpg study plan STUDY.json --out {}`)",
                p.display(),
                dir.display()
            )
        })?;
        let plan: Plan =
            serde_json::from_str(&text).with_context(|| format!("parsing {}", p.display()))?;
        if plan.format != FORMAT {
            bail!(
                "{}: format {:?}, expected {FORMAT:?}",
                p.display(),
                plan.format
            );
        }
        Ok(plan)
    }

    /// Writes `DIR/plan.json` (atomically).
    pub fn write(&self, dir: &Path) -> Result<PathBuf> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let p = dir.join(PLAN_FILE);
        let mut text = serde_json::to_vec_pretty(self)?;
        text.push(b'\n');
        rsddpg_trainer::checkpoint::atomic_write(&p, &text)
            .with_context(|| format!("writing {}", p.display()))?;
        Ok(p)
    }
}

/// The run folder of (variant, seed), relative to the study folder.
pub fn run_folder(variant: &str, seed: u64) -> String {
    format!("{RUNS_DIR}/{variant}/seed{seed}")
}

fn check_name(name: &str) -> Result<()> {
    let ok = !name.is_empty()
        && name != "."
        && name != ".."
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if !ok {
        bail!("variant name {name:?}: use letters, digits, '-', '_' or '.' (it names a folder)");
    }
    Ok(())
}

/// `path` relative to `base` (with `..` steps when it lies beside it, so a
/// committed plan names no machine's folders), or absolute when the two
/// share no ancestor but the root.
fn relative_to(path: &Path, base: &Path) -> Result<String> {
    let p = path
        .canonicalize()
        .with_context(|| format!("{}", path.display()))?;
    let b = base
        .canonicalize()
        .with_context(|| format!("{}", base.display()))?;
    let common = p
        .components()
        .zip(b.components())
        .take_while(|(x, y)| x == y)
        .count();
    if common <= 1 {
        return Ok(p.to_string_lossy().into_owned());
    }
    let mut rel = std::path::PathBuf::new();
    for _ in b.components().skip(common) {
        rel.push("..");
    }
    for c in p.components().skip(common) {
        rel.push(c);
    }
    Ok(rel.to_string_lossy().into_owned())
}

/// Resolves a study into its plan. `study_dir` is the folder external run
/// paths are relative to; `out` the study folder (it must exist when there
/// are external runs).
pub fn resolve(study: &StudyFile, study_dir: &Path, out: &Path) -> Result<Plan> {
    if study.name.trim().is_empty() {
        bail!("the study has no name");
    }
    if study.variants.is_empty() {
        bail!("the study has no variants");
    }
    for key in ["preset", "seed", "episodes", "task"] {
        if study.set.contains_key(key) {
            bail!("study \"set\" must not hold {key:?}: use the study's own \"{key}\"");
        }
    }
    let mut names = BTreeSet::new();
    for v in &study.variants {
        check_name(&v.name)?;
        if !names.insert(v.name.as_str()) {
            bail!("two variants are named {:?}", v.name);
        }
    }
    let mut seen = BTreeSet::new();
    for s in &study.seeds {
        if !seen.insert(*s) {
            bail!("seed {s} is listed twice");
        }
    }
    if study.evaluation.mc_runs == 0 {
        bail!("evaluation.mc_runs must be at least 1");
    }
    let trained: Vec<&Variant> = study.variants.iter().filter(|v| v.runs.is_none()).collect();
    if !trained.is_empty() && study.seeds.is_empty() {
        bail!("the study has no seeds");
    }
    // The task: loaded and checked against its FMU now; its config layer
    // names it relative to the study folder (where `study run` trains).
    // Without one, the built-in quadrotor task's layer, as `rsddpg train`
    // takes it (its real-loop training: docs/deviations.md).
    let residual = |v: &Variant| v.residual != Some(false);
    let (task, task_layer, pure_layer) = match &study.task {
        None => {
            let layer = crate::task::builtin().config_defaults();
            (None, Some(layer.clone()), Some(layer))
        }
        Some(t) => {
            let file = study_dir.join(t);
            let mut loaded = crate::task::load(Some(&file), None)
                .with_context(|| format!("the study's task {}", t.display()))?;
            let ev = &study.evaluation;
            match loaded.extension {
                Some(ext) => ext.check_study(ev)?,
                None => {
                    let keys = ev.extension_keys();
                    if !keys.is_empty() {
                        bail!(
                            "evaluation {} {} the quadrotor's; task {} is evaluated on its Monte Carlo starts and nominal case (mc_runs, mc_seed); sweep one of its FMU parameters with `rsddpg sweep --task`",
                            keys.join(", "),
                            if keys.len() == 1 { "is" } else { "are" },
                            loaded.task.name
                        );
                    }
                }
            }
            match loaded.missing_baseline() {
                Some(b) if trained.iter().any(|v| residual(v)) => bail!(
                    "task {}: it trains a residual on its tuned baseline {}, which does not exist yet: tune it first (`rsddpg baseline --task {} --out {}`), or say \"residual\": false in the task file",
                    loaded.task.name,
                    b.display(),
                    file.display(),
                    b.display()
                ),
                _ => {}
            }
            let rel = relative_to(&file, out)?;
            loaded.measure_dead_time();
            let layer_of = |l: &crate::task::Loaded| {
                let mut m = l.config_defaults();
                m.insert("task".into(), Value::from(rel.clone()));
                m
            };
            let layer = layer_of(&loaded);
            loaded.without_residual();
            let pure = layer_of(&loaded);
            (Some(rel), Some(layer), Some(pure))
        }
    };
    // Resolve every trained variant × seed; errors name the variant.
    let mut configs: BTreeMap<(usize, u64), Config> = BTreeMap::new();
    for (vi, v) in trained.iter().enumerate() {
        for key in ["preset", "seed", "episodes", "task"] {
            if v.set.contains_key(key) {
                bail!(
                    "variant {:?}: \"set\" must not hold {key:?} (use the variant's \"preset\", the study's \"seeds\", \"episodes\" and \"task\")",
                    v.name
                );
            }
        }
        let preset = v.preset.as_deref().unwrap_or(&study.preset);
        for &seed in &study.seeds {
            let mut file = study.set.clone();
            file.extend(v.set.clone());
            // A tuned baseline named by its file (relative to the study
            // folder) is copied in: the config holds the law itself.
            if let Some(Value::String(b)) = file.get("base_law") {
                if b.ends_with(".json") {
                    let path = study_dir.join(b);
                    let law = crate::train::residual_base(&path)
                        .with_context(|| format!("variant {:?}: base_law {b}", v.name))?;
                    file.insert("base_law".into(), law);
                }
            }
            file.insert("seed".into(), Value::from(seed));
            if let Some(e) = study.episodes {
                file.insert("episodes".into(), Value::from(e));
            }
            let layer = if residual(v) {
                &task_layer
            } else {
                &pure_layer
            };
            let cfg = Config::resolve_task(
                Some(preset),
                layer.as_ref(),
                Some(&Value::Object(file)),
                &[],
            )
            .with_context(|| format!("variant {:?}", v.name))?;
            if cfg.eval_seed == study.evaluation.mc_seed {
                bail!(
                    "variant {:?}: evaluation.mc_seed {} equals the training evaluation seed (eval_seed): the summary must use other states than the ones the policy was selected on",
                    v.name,
                    cfg.eval_seed
                );
            }
            configs.insert((vi, seed), cfg);
        }
    }
    let mut jobs = Vec::new();
    for &seed in &study.seeds {
        for (vi, v) in trained.iter().enumerate() {
            let cfg = &configs[&(vi, seed)];
            jobs.push(Job {
                index: jobs.len(),
                variant: v.name.clone(),
                seed,
                run: run_folder(&v.name, seed),
                config_hash: json_hash(cfg)?,
                config: serde_json::to_value(cfg)?,
            });
        }
    }
    let mut external = Vec::new();
    for v in &study.variants {
        let Some(runs) = &v.runs else { continue };
        if v.preset.is_some() || !v.set.is_empty() {
            bail!(
                "variant {:?}: external runs (\"runs\") take their config from their folders; drop \"preset\" and \"set\"",
                v.name
            );
        }
        if runs.is_empty() {
            bail!("variant {:?}: \"runs\" is empty", v.name);
        }
        let mut by_seed = BTreeMap::new();
        for (s, p) in runs {
            let seed: u64 = s
                .parse()
                .with_context(|| format!("variant {:?}: runs key {s:?} is not a seed", v.name))?;
            if by_seed.insert(seed, p).is_some() {
                bail!("variant {:?}: seed {seed} is listed twice", v.name);
            }
        }
        for (seed, p) in by_seed {
            let dir = study_dir.join(p);
            let cfg_path = dir.join(files::CONFIG);
            let text = std::fs::read_to_string(&cfg_path).with_context(|| {
                format!(
                    "variant {:?} seed {seed}: reading {}",
                    v.name,
                    cfg_path.display()
                )
            })?;
            let cfg: Value = serde_json::from_str(&text)
                .with_context(|| format!("parsing {}", cfg_path.display()))?;
            if cfg.get("eval_seed").and_then(Value::as_u64) == Some(study.evaluation.mc_seed) {
                bail!(
                    "variant {:?} seed {seed}: evaluation.mc_seed equals the run's eval_seed",
                    v.name
                );
            }
            external.push(ExternalRun {
                variant: v.name.clone(),
                seed,
                run: relative_to(&dir, out)?,
                config_hash: json_hash(&cfg)?,
            });
        }
    }
    Ok(Plan {
        format: FORMAT.into(),
        name: study.name.clone(),
        description: study.description.clone(),
        task,
        study: study.clone(),
        variants: study.variants.iter().map(|v| v.name.clone()).collect(),
        jobs,
        external,
    })
}

/// Reads a study file.
pub fn read_study(path: &Path) -> Result<StudyFile> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("parsing the study file {}", path.display()))
}

/// Runs `rsddpg study plan`.
pub fn run(args: Args) -> Result<()> {
    let study = read_study(&args.study)?;
    let study_dir = args
        .study
        .parent()
        .map(Path::to_owned)
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or_else(|| PathBuf::from("."));
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let plan = resolve(&study, &study_dir, &args.out)
        .with_context(|| format!("study {}", args.study.display()))?;
    let p = plan.write(&args.out)?;
    eprintln!(
        "study {}{}: {} jobs ({} trained variants × {} seeds){} -> {}",
        plan.name,
        study
            .task
            .as_ref()
            .map_or(String::new(), |t| format!(" on task {}", t.display())),
        plan.jobs.len(),
        plan.jobs.len() / study.seeds.len().max(1),
        study.seeds.len(),
        if plan.external.is_empty() {
            String::new()
        } else {
            format!(", {} external runs", plan.external.len())
        },
        p.display()
    );
    if !plan.jobs.is_empty() {
        eprintln!(
            "run them with `rsddpg study run {dir} --jobs N`, or one by one with `rsddpg study run {dir} --index I` (I = 0..{})",
            plan.jobs.len() - 1,
            dir = args.out.display()
        );
    }
    Ok(())
}
