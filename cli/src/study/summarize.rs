//! `rsddpg study summarize DIR`: evaluates every finished run of a study
//! and writes its report (`DIR/STUDY.md`, `DIR/study.csv`, `DIR/study.png`).
//!
//! The study's task decides the evaluation: a task with a plant extension
//! is summarised by the extension ([`crate::extension::Extension::summarize_study`];
//! the quadrotor's scenarios in `crate::quadrotor::study`), any other task by
//! [`super::summarize_task`] (its Monte Carlo starts, its baselines). What
//! both share lives here: the run list ([`collect_entries`]), the
//! evaluation cache ([`cached_as`]), the variants and missing-runs
//! sections, the number formats and the study figure ([`figure`]).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
pub(crate) use rsddpg_eval::plot::{StudyLook as FigureLook, StudyPoint as FigurePoint};
use rsddpg_trainer::train::files;
use serde::{Deserialize, Serialize};

use super::job::{self, State};
use super::plan::Plan;

/// The evaluation cache's folder in the study folder.
pub const EVAL_DIR: &str = "eval";

/// Arguments of `rsddpg study summarize`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The study folder (with plan.json).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// Parallel plants per evaluation (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub workers: usize,
    /// The FMU (default: the study's task's; without a task
    /// target/fmu/QuadrotorAttitude.fmu, built if missing).
    #[arg(long, value_name = "PATH")]
    pub fmu: Option<PathBuf>,
}

/// A cached result of a policy's evaluation, valid while the policy file's
/// hash, the scenario, the number of runs and the seed are the same.
#[derive(Debug, Serialize, Deserialize)]
struct Cached<T> {
    policy_hash: String,
    /// The scenario (absent for the inertia sweep).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    scenario: Option<String>,
    runs: usize,
    seed: u64,
    /// The controller's exchange delay, steps (absent: 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    controller_delay: usize,
    /// A task study's [`super::json_hash`] of the task and its FMU
    /// (absent: the built-in quadrotor's evaluation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    task_hash: Option<String>,
    #[serde(flatten)]
    value: T,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// A cache entry's key: the scenario (None: the sweep), runs, seed, the
/// controller's exchange delay.
pub(crate) type Key = (Option<String>, usize, u64, usize);

/// The cache itself: the value cached in `path` when its controller hash
/// (`hash`: a policy file's FNV-1a, or a built-in law's name), `task_hash`
/// and `key` are the same and it is still `current`, else `compute`'s,
/// written there atomically. The flag: true when it came from the cache.
pub(crate) fn cached_as<T: Serialize + serde::de::DeserializeOwned>(
    hash: &str,
    task_hash: Option<&str>,
    path: &Path,
    key: Key,
    current: impl Fn(&T) -> bool,
    compute: impl FnOnce() -> Result<T>,
) -> Result<(T, bool)> {
    let (scenario, runs, seed, controller_delay) = key;
    if let Some(c) = std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str::<Cached<T>>(&t).ok())
    {
        if c.policy_hash == hash
            && c.runs == runs
            && c.seed == seed
            && c.scenario == scenario
            && c.controller_delay == controller_delay
            && c.task_hash.as_deref() == task_hash
            && current(&c.value)
        {
            return Ok((c.value, true));
        }
    }
    let value = compute()?;
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let c = Cached {
        policy_hash: hash.to_owned(),
        scenario,
        runs,
        seed,
        controller_delay,
        task_hash: task_hash.map(str::to_owned),
        value,
    };
    let mut text = serde_json::to_vec_pretty(&c)?;
    text.push(b'\n');
    rsddpg_trainer::checkpoint::atomic_write(path, &text)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok((c.value, false))
}
/// One run of the study, finished or not, and its evaluation `R` (a
/// task's, or an extension's).
#[derive(Debug)]
pub(crate) struct Entry<R> {
    pub(crate) variant: String,
    pub(crate) seed: u64,
    /// `job I`, or `external`.
    pub(crate) source: String,
    pub(crate) run: PathBuf,
    /// The run folder as the plan names it (relative to the study folder).
    pub(crate) rel: String,
    pub(crate) result: Option<R>,
    /// Why there is no result.
    pub(crate) missing: Option<String>,
}

fn git(args: &[&str], dir: &Path) -> Option<String> {
    let out = std::process::Command::new("git")
        .args(args)
        .current_dir(dir)
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

/// Every run of the plan (the jobs, then the external runs), each with why
/// it has no result yet (`missing`: unfinished, unusable), unevaluated.
pub(crate) fn collect_entries<R>(plan: &Plan, dir: &Path) -> Vec<Entry<R>> {
    let mut entries = Vec::new();
    for j in &plan.jobs {
        let run = dir.join(&j.run);
        let (done, missing) = match j.config().and_then(|c| job::inspect(&run, &c)) {
            Ok(State::Complete(_)) => (true, None),
            Ok(State::Resumable { episode }) => (
                false,
                Some(format!(
                    "in progress: checkpoint after episode {episode} of {}",
                    j.config
                        .get("episodes")
                        .map_or("?".into(), |v| v.to_string())
                )),
            ),
            Ok(State::Fresh) => (false, Some("not started".into())),
            Err(e) => (false, Some(format!("cannot be used: {e:#}"))),
        };
        let _ = done;
        entries.push(Entry {
            variant: j.variant.clone(),
            seed: j.seed,
            source: format!("job {}", j.index),
            run,
            rel: j.run.clone(),
            result: None,
            missing,
        });
    }
    for x in &plan.external {
        let run = dir.join(&x.run);
        let missing = job::completed_summary(&run)
            .is_none()
            .then(|| "external run without a complete summary.json".to_owned());
        entries.push(Entry {
            variant: x.variant.clone(),
            seed: x.seed,
            source: "external".into(),
            run,
            rel: x.run.clone(),
            result: None,
            missing,
        });
    }
    entries
}

/// The note a compacted study folder keeps (`tools/results/compact.sh`).
pub(crate) const COMPACTED_NOTE: &str = "POLICIES.md";

/// A compacted study (its policies taken out of the tree, `POLICIES.md`
/// says so) keeps the STUDY.md, study.csv and study.png it was decided on:
/// summarising it without its policies would rewrite them with every
/// finished run missing. The error names the runs and the way back.
pub(crate) fn refuse_compacted(plan: &Plan, dir: &Path) -> Result<()> {
    if !dir.join(COMPACTED_NOTE).is_file() {
        return Ok(());
    }
    let gone: Vec<String> = collect_entries::<()>(plan, dir)
        .into_iter()
        .filter(|e| e.missing.is_none() && !e.run.join(files::POLICY).is_file())
        .map(|e| e.rel)
        .collect();
    if gone.is_empty() {
        return Ok(());
    }
    anyhow::bail!(
        "{} was compacted ({COMPACTED_NOTE}): {} finished run(s) have no {} ({}{}), so summarising \
         would rewrite STUDY.md, study.csv and study.png with them missing; these stay as written. \
         Bring the policies back as {COMPACTED_NOTE} says, then summarise",
        dir.display(),
        gone.len(),
        files::POLICY,
        gone.iter().take(3).cloned().collect::<Vec<_>>().join(", "),
        if gone.len() > 3 { ", …" } else { "" }
    )
}

/// Orders a study's runs: the plan's variants in order, then seeds.
pub(crate) fn sort_entries<R>(plan: &Plan, entries: &mut [Entry<R>]) {
    let order = |v: &str| {
        plan.variants
            .iter()
            .position(|n| n == v)
            .unwrap_or(usize::MAX)
    };
    entries.sort_by_key(|e| (order(&e.variant), e.seed));
}

/// The git revision of the study folder's checkout ("unknown" outside
/// one) and whether tracked files differ from it: the report's provenance.
pub(crate) fn revision(dir: &Path) -> (String, bool) {
    let revision = git(&["rev-parse", "HEAD"], dir).unwrap_or_else(|| "unknown".into());
    let dirty =
        git(&["status", "--porcelain", "--untracked-files=no"], dir).is_some_and(|s| !s.is_empty());
    (revision, dirty)
}

/// Writes `DIR/STUDY.md` and says what the summary covered (with the
/// number of `baselines` beside the runs where the report has them).
pub(crate) fn write_study_md<R>(
    dir: &Path,
    md: &str,
    entries: &[Entry<R>],
    baselines: Option<usize>,
) -> Result<()> {
    let md_path = dir.join("STUDY.md");
    std::fs::write(&md_path, md).with_context(|| format!("writing {}", md_path.display()))?;
    let missing = entries.iter().filter(|e| e.result.is_none()).count();
    eprintln!(
        "study summarize: {} of {} runs evaluated{}{} -> {}, study.csv, study.png",
        entries.len() - missing,
        entries.len(),
        if missing > 0 {
            format!(" ({missing} missing: see STUDY.md)")
        } else {
            String::new()
        },
        baselines.map_or(String::new(), |n| format!(", {n} baselines")),
        md_path.display()
    );
    Ok(())
}

/// Runs `rsddpg study summarize`.
pub fn run(args: Args) -> Result<()> {
    let command = std::iter::once("rsddpg".to_owned())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    let dir = args.dir.clone();
    let plan = Plan::load(&dir)?;
    refuse_compacted(&plan, &dir)?;
    // The study's task (without one the built-in quadrotor task, as
    // `study run` trained it), on its FMU or --fmu.
    let file = plan.task.as_ref().map(|t| dir.join(t));
    let loaded = crate::task::load(file.as_deref(), args.fmu.as_deref()).with_context(|| {
        match &plan.task {
            Some(t) => format!("the study's task {t} (relative to {})", dir.display()),
            None => "the study's task (the built-in quadrotor task)".to_owned(),
        }
    })?;
    match loaded.extension {
        Some(ext) => ext.summarize_study(&args, &plan, &loaded, &command),
        None => super::summarize_task::run(&args, &plan, &loaded, &command),
    }
}

pub(crate) fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:.1} %", 100.0 * x)
    } else {
        "—".into()
    }
}

/// A command magnitude (an exact 0 shown as 0).
pub(crate) fn fmt_u(u: f64) -> String {
    if u == 0.0 {
        "0".into()
    } else {
        format!("{u:.3}")
    }
}

/// The runs tables' "best return (episode)" cell.
pub(crate) fn best_return_cell(ret: Option<f64>, episode: Option<usize>) -> String {
    match (ret, episode) {
        (Some(x), Some(ep)) => format!("{x:.1} ({ep})"),
        (Some(x), None) => format!("{x:.1}"),
        _ => "—".into(),
    }
}

/// The runs tables' wall-time cell.
pub(crate) fn wall_cell(seconds: Option<f64>) -> String {
    seconds.map_or("—".into(), |w| format!("{w:.1} s"))
}

pub(crate) fn secs(x: Option<f64>) -> String {
    x.filter(|t| t.is_finite())
        .map_or("never".into(), |t| format!("{t:.2} s"))
}

/// Mean and sample standard deviation.
pub(crate) fn mean_sd(xs: &[f64]) -> Option<(f64, Option<f64>)> {
    if xs.is_empty() {
        return None;
    }
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let sd = (xs.len() > 1)
        .then(|| (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt());
    Some((m, sd))
}

pub(crate) fn fmt_mean_sd(xs: &[f64], f: impl Fn(f64) -> String) -> String {
    match mean_sd(xs) {
        None => "—".into(),
        Some((m, None)) => f(m),
        Some((m, Some(sd))) => format!("{} ± {}", f(m), f(sd)),
    }
}

/// The report's title, the study's description and the provenance line
/// (the command, the revision, the plan's jobs and external runs).
pub(crate) fn render_header(
    s: &mut String,
    plan: &Plan,
    command: &str,
    revision: &str,
    dirty: bool,
) {
    let _ = writeln!(s, "# Study: {}", plan.name);
    let _ = writeln!(s);
    if !plan.description.is_empty() {
        let _ = writeln!(s, "{}", plan.description);
        let _ = writeln!(s);
    }
    let _ = writeln!(
        s,
        "Generated by `{command}` at git revision `{revision}`{} from `{}` ({} jobs, {} external runs). Do not edit: run the command again.",
        if dirty { " (with uncommitted changes)" } else { "" },
        super::plan::PLAN_FILE,
        plan.jobs.len(),
        plan.external.len()
    );
}

/// The `## Variants` list: what each variant trains (or that it is
/// external).
pub(crate) fn render_variants(s: &mut String, plan: &Plan) {
    let _ = writeln!(s, "## Variants");
    let _ = writeln!(s);
    let base = if plan.study.set.is_empty() {
        String::new()
    } else {
        format!(", with {}", fmt_set(&plan.study.set))
    };
    for v in &plan.study.variants {
        let what = if v.runs.is_some() {
            "external runs, summarised as they are".to_owned()
        } else {
            let preset = v.preset.as_deref().unwrap_or(&plan.study.preset);
            let mut w = format!("`{preset}`{base}");
            if !v.set.is_empty() {
                w.push_str(&format!(", {}", fmt_set(&v.set)));
            }
            match plan.study.episodes {
                Some(e) => format!("{w}; {e} episodes"),
                None => w,
            }
        };
        let desc = if v.description.is_empty() {
            String::new()
        } else {
            format!("{} — ", v.description)
        };
        let _ = writeln!(s, "- **{}**: {desc}{what}", v.name);
    }
}

/// The closing lines: every job complete, or the missing runs and how to
/// finish them.
pub(crate) fn render_missing<R>(s: &mut String, entries: &[Entry<R>]) {
    let missing: Vec<&Entry<R>> = entries.iter().filter(|e| e.result.is_none()).collect();
    let _ = writeln!(s);
    if missing.is_empty() {
        let _ = writeln!(s, "Every job is complete.");
    } else {
        let _ = writeln!(s, "## Missing ({} of {})", missing.len(), entries.len());
        let _ = writeln!(s);
        for e in missing {
            let _ = writeln!(
                s,
                "- {} seed{} ({}): {}",
                e.variant,
                e.seed,
                e.source,
                e.missing.as_deref().unwrap_or("missing")
            );
        }
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "Run them with `rsddpg study run DIR --jobs N` (or `--index I`), then summarise again."
        );
    }
}

/// The per-variant table of a study report: `| variant | seeds | headers |`,
/// one row per variant of the plan, `cells` of its finished runs (in seed
/// order; a dash per column when none has finished, `n of m` seeds when
/// some have).
pub(crate) fn variant_table<R>(
    s: &mut String,
    plan: &Plan,
    entries: &[Entry<R>],
    headers: &[&str],
    cells: &dyn Fn(&[&R]) -> Vec<String>,
) {
    let _ = writeln!(s, "| variant | seeds | {} |", headers.join(" | "));
    let _ = writeln!(s, "|---|---|{}", "---|".repeat(headers.len()));
    for v in &plan.variants {
        let planned = entries.iter().filter(|e| &e.variant == v).count();
        let rs: Vec<&R> = entries
            .iter()
            .filter(|e| &e.variant == v)
            .filter_map(|e| e.result.as_ref())
            .collect();
        if rs.is_empty() {
            let dashes = vec!["—"; headers.len()].join(" | ");
            let _ = writeln!(s, "| {v} | 0 of {planned} | {dashes} |");
            continue;
        }
        let of = if rs.len() < planned {
            format!(" of {planned}")
        } else {
            String::new()
        };
        let _ = writeln!(s, "| {v} | {}{of} | {} |", rs.len(), cells(&rs).join(" | "));
    }
}

/// The finite values of `f` over `rs`.
pub(crate) fn finite_of<R>(rs: &[&R], f: &dyn Fn(&R) -> Option<f64>) -> Vec<f64> {
    rs.iter()
        .filter_map(|r| f(r))
        .filter(|x| x.is_finite())
        .collect()
}

/// `key = value` pairs of a config override map.
pub(crate) fn fmt_set(m: &serde_json::Map<String, serde_json::Value>) -> String {
    m.iter()
        .map(|(k, v)| format!("`{k} = {v}`"))
        .collect::<Vec<_>>()
        .join(", ")
}
/// The study figure ([`rsddpg_eval::plot::study_figure`]) of `entries`:
/// one point per run, `point` of its result (none while unfinished),
/// variants on x in the plan's order; `refs` the baselines' lines.
pub(crate) fn figure<R>(
    path: &Path,
    plan: &Plan,
    entries: &[Entry<R>],
    look: &FigureLook<'_>,
    point: &dyn Fn(&R) -> FigurePoint,
    refs: &[(String, FigurePoint)],
) -> Result<()> {
    let variant = |e: &Entry<R>| {
        plan.variants
            .iter()
            .position(|v| v == &e.variant)
            .unwrap_or(0)
    };
    let points: Vec<(usize, Option<FigurePoint>)> = entries
        .iter()
        .map(|e| (variant(e), e.result.as_ref().map(point)))
        .collect();
    let title = format!("Study {}: one point per seed", plan.name);
    rsddpg_eval::plot::study_figure(path, &title, &plan.variants, &points, look, refs)?;
    Ok(())
}
