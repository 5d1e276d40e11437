//! `rsddpg study summarize DIR` on a study whose task (plan.json's `task`)
//! has no plant extension: the generic task evaluation of `rsddpg evaluate
//! --task` for every finished run, the task's baselines beside them.
//!
//! 1. Every finished run's selected policy (`policy.json`, which must have
//!    been trained on the task: its `io` is the task's) is evaluated with
//!    [`rsddpg_eval::evaluate_task`] on the task's nominal case and the
//!    study's `evaluation.mc_runs` Monte Carlo starts (initial states and
//!    setpoints, seed `evaluation.mc_seed`), through the task's FMU (or
//!    `--fmu`). The [`TaskSummary`] is cached in
//!    `DIR/eval/<variant>/seed<k>/monte-carlo.json` under the shared
//!    cache key (the policy file's FNV-1a hash, runs, seed) and a hash of the
//!    task file and the FMU's bytes: summarising again evaluates nothing
//!    unless the policy, the protocol, the task or its FMU changed.
//! 2. Each of the task's `baselines` (a built-in classical law, e.g.
//!    `servo-pid`) is evaluated once on the same starts, cached in
//!    `DIR/eval/baselines/<name>.json` (keyed on its name and the task
//!    hash): the reference rows of every table.
//! 3. `DIR/STUDY.md`: per variant mean ± sd over seeds, then one row per
//!    seed: success, median and p95 t_s, the nominal case's t_s, the
//!    tracking error (median over the starts of the mean ‖e‖ over the
//!    steady-state window), mean |u| and TV(u) over that window, the best
//!    training-evaluation return and the training's wall time;
//!    `DIR/study.csv` (one row per run and per baseline) and
//!    `DIR/study.png` (success and median t_s, one point per seed; a line
//!    per baseline).
//!
//! An extension's evaluation keys (the quadrotor's deployment, inertia,
//! sweep) are not part of a generic task's report: `study plan` refuses
//! them on a task without the extension (`rsddpg sweep --task … --param
//! NAME` sweeps any FMU parameter).

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use rsddpg_eval::task::evaluate_task_plan;
use rsddpg_eval::{EvalError, TaskProtocol, TaskSummary};
use rsddpg_trainer::train::files;
use serde::{Deserialize, Serialize};

use super::job::{self, JobRecord};
use super::plan::{Evaluation, Plan};
use super::summarize::{
    best_return_cell, cached_as, collect_entries, figure, finite_of, fmt_mean_sd, fmt_u, pct,
    render_header, render_missing, render_variants, revision, secs, sort_entries, variant_table,
    wall_cell, write_study_md, Args, Entry, FigureLook, FigurePoint, Key, EVAL_DIR,
};
use super::{fnv1a64, json_hash};
use crate::task::Loaded;

/// A run's cached task evaluation, in `eval/<variant>/seed<k>/`.
pub const MC_FILE: &str = "monte-carlo.json";
/// The baselines' cache folder, in `eval/`.
pub const BASELINES_DIR: &str = "baselines";
/// The cache key's scenario.
const SCENARIO: &str = "monte-carlo";

/// A cached task evaluation's payload.
#[derive(Debug, Serialize, Deserialize)]
struct TaskValue {
    summary: TaskSummary,
}

/// What the report shows of one finished run.
#[derive(Debug)]
pub(super) struct TaskResult {
    mc: TaskSummary,
    best_return: Option<f64>,
    best_episode: Option<usize>,
    episodes: usize,
    wall_seconds: Option<f64>,
}

/// The hash that ties a cached evaluation to the task: the task file (as
/// parsed) and the FMU's bytes.
fn task_hash(loaded: &Loaded) -> Result<String> {
    let fmu = std::fs::read(&loaded.fmu_path)
        .with_context(|| format!("reading {}", loaded.fmu_path.display()))?;
    json_hash(&serde_json::json!({ "task": loaded.task, "fmu": fnv1a64(&fmu) }))
}

/// Evaluates the controller `word` (a policy file or a baseline) on the
/// task's nominal case and the study's Monte Carlo starts.
fn evaluate(
    loaded: &Loaded,
    protocol: &TaskProtocol,
    ev: &Evaluation,
    workers: usize,
    word: &str,
    name: &str,
) -> Result<TaskSummary> {
    let invalid = |e: anyhow::Error| EvalError::Invalid(format!("{e:#}"));
    // The controller is checked (a policy's io against the task) before
    // any plant starts.
    loaded.controller(word)?;
    let (specs, randomized) =
        crate::evaluate::task_plan(loaded, protocol, ev.mc_seed, ev.mc_runs, ev.randomized)?;
    let evaluation = evaluate_task_plan(
        protocol,
        ev.mc_seed,
        specs,
        workers,
        &|_| false,
        || loaded.env().map_err(invalid),
        || loaded.controller(word).map_err(invalid),
    )
    .with_context(|| format!("evaluating {name} on task {}", loaded.task.name))?;
    let mut summary = TaskSummary::new(&loaded.task.name, name, protocol, &evaluation);
    summary.randomized = randomized;
    Ok(summary)
}

/// The cache key of a baseline: its word, and for a tuned baseline file
/// its bytes' hash (a re-tuned file is evaluated again).
fn baseline_key(loaded: &Loaded, b: &str) -> String {
    match std::fs::read(loaded.task.dir.join(b)) {
        Ok(bytes) if b.ends_with(".json") => format!("baseline {b} {}", fnv1a64(&bytes)),
        _ => format!("baseline {b}"),
    }
}

/// A baseline's name in tables: a built-in law's word, a tuned baseline
/// file's stem.
fn baseline_name(b: &str) -> &str {
    match std::path::Path::new(b).file_stem().and_then(|s| s.to_str()) {
        Some(stem) if b.ends_with(".json") => stem,
        _ => b,
    }
}

/// `v` as the cache gives it back: serde_json parses a float to within an
/// ulp of the shortest text it writes, not always to the same bits, so a
/// fresh evaluation goes through its JSON once; the first report and
/// every cached one then agree to the byte (a median of 1.215 s printed
/// as 1.22 s once and 1.21 s after).
fn through_json<T: Serialize + serde::de::DeserializeOwned>(v: T) -> Result<T> {
    Ok(serde_json::from_slice(&serde_json::to_vec(&v)?)?)
}

/// The cache key of every evaluation of the study.
fn key(ev: &Evaluation) -> Key {
    let scenario = if ev.randomized {
        format!("{SCENARIO}-randomized")
    } else {
        SCENARIO.to_owned()
    };
    (Some(scenario), ev.mc_runs, ev.mc_seed, 0)
}

fn took(hit: bool, start: Instant) -> String {
    if hit {
        "cached".into()
    } else {
        format!("evaluated in {:.1} s", start.elapsed().as_secs_f64())
    }
}

/// Runs `rsddpg study summarize` on a task study (module docs).
pub(super) fn run(args: &Args, plan: &Plan, loaded: &Loaded, command: &str) -> Result<()> {
    let dir = &args.dir;
    let ev = &plan.study.evaluation;
    let protocol = loaded.protocol(Vec::new());
    let thash = task_hash(loaded)?;

    // 1. Every run, and the evaluation of the finished ones.
    let mut entries: Vec<Entry<TaskResult>> = collect_entries(plan, dir);
    let total = entries.iter().filter(|e| e.missing.is_none()).count();
    let mut k = 0;
    for e in entries.iter_mut().filter(|e| e.missing.is_none()) {
        k += 1;
        let policy = e.run.join(files::POLICY);
        if !policy.is_file() {
            e.missing = Some("finished but has no policy.json".into());
            continue;
        }
        let word = policy
            .to_str()
            .with_context(|| format!("{}: not a UTF-8 path", policy.display()))?
            .to_owned();
        let bytes =
            std::fs::read(&policy).with_context(|| format!("reading {}", policy.display()))?;
        let name = format!("{} seed{}", e.variant, e.seed);
        let cache = dir
            .join(EVAL_DIR)
            .join(&e.variant)
            .join(format!("seed{}", e.seed))
            .join(MC_FILE);
        let start = Instant::now();
        let (v, hit) = cached_as(
            &fnv1a64(&bytes),
            Some(&thash),
            &cache,
            key(ev),
            |_: &TaskValue| true,
            || {
                through_json(TaskValue {
                    summary: evaluate(
                        loaded,
                        &protocol,
                        ev,
                        loaded.workers(args.workers),
                        &word,
                        &name,
                    )?,
                })
            },
        )?;
        eprintln!(
            "study summarize: [{k}/{total}] {name}: {}",
            took(hit, start)
        );
        let s = job::completed_summary(&e.run);
        let record = JobRecord::load(dir, &e.variant, e.seed);
        e.result = Some(TaskResult {
            mc: v.summary,
            best_return: s
                .as_ref()
                .and_then(|s| s.best_eval.as_ref().map(|b| b.mean_return)),
            best_episode: s.as_ref().and_then(|s| s.best_episode),
            episodes: s.as_ref().map_or(0, |s| s.episodes),
            wall_seconds: record.wall_seconds(),
        });
    }

    // 2. The task's baselines, once each.
    let mut baselines = Vec::new();
    for b in &loaded.task.baselines {
        let cache = dir
            .join(EVAL_DIR)
            .join(BASELINES_DIR)
            .join(format!("{}.json", baseline_name(b)));
        let start = Instant::now();
        let (v, hit) = cached_as(
            &baseline_key(loaded, b),
            Some(&thash),
            &cache,
            key(ev),
            |_: &TaskValue| true,
            || {
                through_json(TaskValue {
                    summary: evaluate(
                        loaded,
                        &protocol,
                        ev,
                        loaded.workers(args.workers),
                        b,
                        baseline_name(b),
                    )?,
                })
            },
        )?;
        eprintln!("study summarize: baseline {b}: {}", took(hit, start));
        baselines.push((baseline_name(b).to_owned(), v.summary));
    }

    sort_entries(plan, &mut entries);

    // 3. Outputs.
    write_csv(&dir.join("study.csv"), &entries, &baselines)?;
    let fig = dir.join("study.png");
    let t = &loaded.task;
    let success = format!(
        "Monte Carlo success (settled within {} s, floor {}; lines: baselines)",
        t.success.time, t.success.floor
    );
    let settling = format!(
        "Monte Carlo median t_s (floor {}; × at the top: never)",
        t.success.floor
    );
    let look = FigureLook {
        success: &success,
        settling: &settling,
        t_min: t.success.time,
    };
    let point = |s: &TaskSummary| -> FigurePoint {
        (s.success_rate.unwrap_or(0.0), None, s.settling_time_median)
    };
    let refs: Vec<(String, FigurePoint)> = baselines
        .iter()
        .map(|(b, s)| (format!("{b} (baseline)"), point(s)))
        .collect();
    figure(
        &fig,
        plan,
        &entries,
        &look,
        &|r: &TaskResult| point(&r.mc),
        &refs,
    )?;
    let (revision, dirty) = revision(dir);
    let md = render(&Report {
        plan,
        loaded,
        protocol: &protocol,
        entries: &entries,
        baselines: &baselines,
        command,
        revision: &revision,
        dirty,
    });
    write_study_md(dir, &md, &entries, Some(baselines.len()))?;
    Ok(())
}

/// A number in the tracked errors' units: 4 significant digits, or
/// scientific notation when very small or large.
fn fmt_sig(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 {
        "0".into()
    } else if (1e-3..1e4).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.digits$}")
    } else {
        format!("{x:.3e}")
    }
}

fn opt_sig(x: Option<f64>) -> String {
    x.filter(|v| v.is_finite()).map_or("—".into(), fmt_sig)
}

/// TV(u) per second (a classical law's is often far below 0.01 /s).
fn tv(x: f64) -> String {
    format!("{} /s", fmt_sig(x))
}

/// Everything the report is made of.
struct Report<'a> {
    plan: &'a Plan,
    loaded: &'a Loaded,
    protocol: &'a TaskProtocol,
    entries: &'a [Entry<TaskResult>],
    baselines: &'a [(String, TaskSummary)],
    command: &'a str,
    revision: &'a str,
    dirty: bool,
}

fn render(r: &Report<'_>) -> String {
    let (plan, t) = (r.plan, &r.loaded.task);
    let ev = &plan.study.evaluation;
    let mut s = String::new();
    render_header(&mut s, plan, r.command, r.revision, r.dirty);
    let _ = writeln!(s);
    let fmu = r.loaded.fmu_path.file_name().map_or_else(
        || r.loaded.fmu_path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let _ = writeln!(
        s,
        "Task **{}** (`{}`, relative to this folder; FMU `{fmu}`){}",
        t.name,
        plan.task.as_deref().unwrap_or("?"),
        if t.description.is_empty() {
            ".".to_owned()
        } else {
            format!(": {}", t.description)
        }
    );
    let _ = writeln!(s);
    let [w0, w1] = r.protocol.window;
    let baselines = if t.baselines.is_empty() {
        String::new()
    } else {
        format!(
            " The task's baselines ({}) are evaluated on the same starts: the reference rows.",
            t.baselines
                .iter()
                .map(|b| format!("`{b}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let _ = writeln!(
        s,
        "Each run's selected policy (`policy.json`) is evaluated through the task's FMU as `rsddpg evaluate --task` does, on the task's nominal case and {} Monte Carlo starts over its initial states and setpoints (seed {}, not the training evaluation states), {} steps each. Success: ‖e‖ (the tracked errors) settled within {} s, band max(2 % of ‖e(0)‖, {}); t_s: settling time over the Monte Carlo starts (\"never\" when too few settle); nominal t_s: the nominal case's; tracking error: the mean ‖e‖ over {w0}–{w1} s, median over the starts (the tracked variables' units); mean abs u and TV(u): the command's size (fraction of full range) and total variation per second over {w0}–{w1} s, means over the starts; best return: the mean return of the selected policy in its training evaluation (and its episode); wall time: the training's, summed over the attempts that ended (from `jobs/`).{baselines}",
        ev.mc_runs, ev.mc_seed, r.protocol.episode_steps, t.success.time, t.success.floor
    );
    let _ = writeln!(s);
    render_variants(&mut s, plan);
    let _ = writeln!(s);
    let _ = writeln!(s, "Mean ± sd over seeds:");
    let _ = writeln!(s);
    let headers = [
        "success",
        "median t_s",
        "p95 t_s",
        "nominal t_s",
        "tracking error",
        "mean abs u",
        "TV(u)",
        "best return",
        "wall time",
    ];
    variant_table(
        &mut s,
        plan,
        r.entries,
        &headers,
        &|rs: &[&TaskResult]| {
            // Mean ± sd of the finite per-seed values, saying how many seeds
            // have one when not all do.
            let col = |f: &dyn Fn(&TaskResult) -> Option<f64>, fmt: &dyn Fn(f64) -> String| {
                let xs = finite_of(rs, f);
                match xs.len() {
                    0 => "never".to_owned(),
                    n if n < rs.len() => {
                        format!("{} ({n} of {} seeds)", fmt_mean_sd(&xs, fmt), rs.len())
                    }
                    _ => fmt_mean_sd(&xs, fmt),
                }
            };
            let t = |x: f64| format!("{x:.2} s");
            let p = |x: f64| format!("{:.1} %", 100.0 * x);
            let other = |f: &dyn Fn(&TaskResult) -> Option<f64>, fmt: &dyn Fn(f64) -> String| {
                let xs = finite_of(rs, f);
                if xs.is_empty() {
                    "—".into()
                } else {
                    fmt_mean_sd(&xs, fmt)
                }
            };
            vec![
                other(&|r| r.mc.success_rate, &p),
                col(&|r| r.mc.settling_time_median, &t),
                col(&|r| r.mc.settling_time_p95, &t),
                col(&|r| r.mc.nominal.settling_time, &t),
                other(&|r| r.mc.tracking_error_median, &fmt_sig),
                other(&|r| r.mc.u_mean_abs_mean, &fmt_u),
                other(&|r| r.mc.u_tv_mean, &tv),
                other(&|r| r.best_return, &|x| format!("{x:.1}")),
                other(&|r| r.wall_seconds, &|x| format!("{x:.1} s")),
            ]
        },
    );
    for (b, m) in r.baselines {
        let _ = writeln!(
            s,
            "| {b} (baseline) | — | {} | {} | {} | {} | {} | {} | {} | — | — |",
            m.success_rate.map_or("—".into(), pct),
            secs(m.settling_time_median),
            secs(m.settling_time_p95),
            secs(m.nominal.settling_time),
            opt_sig(m.tracking_error_median),
            m.u_mean_abs_mean.map_or("—".into(), fmt_u),
            m.u_tv_mean.map_or("—".into(), tv),
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "![per-variant success and median t_s, one point per seed](study.png)"
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "## Runs");
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "| variant | seed | job | success | never settled | median t_s | p95 t_s | nominal t_s | tracking error | mean abs u | TV(u) | best return (episode) | episodes | wall time | run folder |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let row = |m: &TaskSummary| {
        format!(
            "{} | {} | {} | {} | {} | {} | {} | {}",
            m.success_rate.map_or("—".into(), pct),
            m.never_settled,
            secs(m.settling_time_median),
            secs(m.settling_time_p95),
            secs(m.nominal.settling_time),
            opt_sig(m.tracking_error_median),
            m.u_mean_abs_mean.map_or("—".into(), fmt_u),
            m.u_tv_mean.map_or("—".into(), tv),
        )
    };
    for e in r.entries {
        let folder = &e.rel;
        match &e.result {
            Some(x) => {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} | {} | `{folder}` |",
                    e.variant,
                    e.seed,
                    e.source,
                    row(&x.mc),
                    best_return_cell(x.best_return, x.best_episode),
                    x.episodes,
                    wall_cell(x.wall_seconds),
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | missing | | | | | | | | | | | `{folder}` |",
                    e.variant, e.seed, e.source
                );
            }
        }
    }
    for (b, m) in r.baselines {
        let _ = writeln!(
            s,
            "| {b} (baseline) | — | baseline | {} | — | — | — | `{EVAL_DIR}/{BASELINES_DIR}/{b}.json` |",
            row(m)
        );
    }
    render_missing(&mut s, r.entries);
    s
}

/// `study.csv`: one row per run (`status` complete or missing), then one
/// per baseline (`job` = baseline, no seed); an empty field where a value
/// is undefined or infinite.
fn write_csv(
    path: &Path,
    entries: &[Entry<TaskResult>],
    baselines: &[(String, TaskSummary)],
) -> Result<()> {
    let opt = |x: Option<f64>| {
        x.filter(|v| v.is_finite())
            .map_or(String::new(), |v| v.to_string())
    };
    let stats = |m: &TaskSummary| {
        [
            opt(m.success_rate),
            m.never_settled.to_string(),
            m.diverged.to_string(),
            opt(m.settling_time_median),
            opt(m.settling_time_p95),
            opt(m.settling_time_max),
            opt(m.nominal.settling_time),
            u8::from(m.nominal.success).to_string(),
            opt(m.tracking_error_median),
            opt(m.tracking_error_p95),
            opt(m.nominal.tracking_error),
            opt(m.u_mean_abs_mean),
            opt(m.u_tv_mean),
        ]
        .join(",")
    };
    let mut s = String::from(
        "variant,seed,job,status,success,never_settled,diverged,settling_median,settling_p95,settling_max,nominal_settling,nominal_success,tracking_error_median,tracking_error_p95,nominal_tracking_error,u_mean_abs,u_tv,best_return,best_episode,episodes,wall_seconds\n",
    );
    for e in entries {
        match &e.result {
            Some(r) => {
                let _ = writeln!(
                    s,
                    "{},{},{},complete,{},{},{},{},{}",
                    e.variant,
                    e.seed,
                    e.source,
                    stats(&r.mc),
                    opt(r.best_return),
                    r.best_episode.map_or(String::new(), |x| x.to_string()),
                    r.episodes,
                    opt(r.wall_seconds),
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "{},{},{},missing,,,,,,,,,,,,,,,,,",
                    e.variant, e.seed, e.source
                );
            }
        }
    }
    for (b, m) in baselines {
        let _ = writeln!(s, "{b},,baseline,complete,{},,,,", stats(m));
    }
    std::fs::write(path, s).with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fmt_sig_keeps_four_significant_digits() {
        assert_eq!(fmt_sig(0.0), "0");
        assert_eq!(fmt_sig(1.23456), "1.235");
        assert_eq!(fmt_sig(0.0123456), "0.01235");
        assert_eq!(fmt_sig(123.456), "123.5");
        assert_eq!(fmt_sig(1.5e-5), "1.500e-5");
    }
}
