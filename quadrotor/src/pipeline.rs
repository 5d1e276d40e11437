//! The evaluation half of `rsddpg reproduce`: every trained policy of a
//! results folder and the classical baselines on every scenario, the
//! selected rs-ddpg policy, the figures, the sweeps and the summary table
//! (the layout is in [`crate::report`]). Training is the caller's.
//!
//! Steps of [`evaluate_results`]:
//! 1. Scan `runs/` for training runs with a `policy.json`.
//! 2. Evaluate each of them, and pd and cascade, on every scenario
//!    (summaries and per-run CSVs under `eval/`).
//! 3. Select the best rs-ddpg run ([`ResultsIndex::select_best`]) and copy
//!    its policy to `rs-ddpg-policy.json`.
//! 4. Re-run the selected policy and the baselines with traces and draw
//!    Figs 3–11 (`figures/`), the learning curves (Figs 1–2), and the
//!    latency figure from every latency summary.
//! 5. The inertia sweep of the selected policy and the baselines (`sweep/`).
//! 6. `eval/summary.csv`: one row per controller and scenario.

use std::path::Path;

use rsddpg_harness::Fmu;

use crate::figures::{
    latency_figure, learning_curve_figures, record_for_figures, scenario_figures,
};
use crate::fmu::{evaluate, FmuPlant};
use crate::report::{scan, ResultsIndex, BASELINES, EVAL_DIR, FIG_DIR, SWEEP_DIR};
use crate::runner::{ControllerSource, RunResult};
use crate::scenario::{Scenario, ScenarioOptions};
use crate::summary::{write_runs_csv, write_traces_csv, Summary};
use crate::sweep::{plot_sweep, run_sweep, write_sweep_csv, SweepOptions};
use crate::EvalError;

/// Options of [`evaluate_results`].
#[derive(Debug, Clone)]
pub struct PipelineOptions {
    /// Monte Carlo runs per policy (SPEC §4 bar: 1000).
    pub mc_runs: usize,
    /// Seed of every scenario's draws.
    pub seed: u64,
    /// Parallel plants (0: one per rayon thread).
    pub workers: usize,
    /// The sweep grid (None: no sweep).
    pub sweep: Option<SweepOptions>,
}

impl Default for PipelineOptions {
    fn default() -> Self {
        Self {
            mc_runs: 1000,
            seed: 0,
            workers: 0,
            sweep: Some(SweepOptions::default()),
        }
    }
}

/// Each scenario's results of one controller.
type PerScenario = Vec<(Scenario, Vec<RunResult>)>;

fn options(sc: Scenario, o: &PipelineOptions) -> ScenarioOptions {
    ScenarioOptions {
        runs: sc.is_monte_carlo().then_some(o.mc_runs),
        seed: o.seed,
        ..ScenarioOptions::default()
    }
}

fn write_eval(
    dir: &Path,
    sc: Scenario,
    s: &Summary,
    results: &[RunResult],
    traces: bool,
) -> Result<(), EvalError> {
    s.write_json(&dir.join(format!("{sc}.json")))?;
    write_runs_csv(&dir.join(format!("{sc}-runs.csv")), results)?;
    if traces && !sc.is_monte_carlo() {
        write_traces_csv(&dir.join(format!("{sc}-traces.csv")), results)?;
    }
    Ok(())
}

/// Every scenario of one controller; returns the results per scenario
/// (traces recorded for the figures when `traces`).
fn evaluate_all(
    fmu: &Fmu,
    ctrl: &ControllerSource,
    dir: &Path,
    o: &PipelineOptions,
    traces: bool,
) -> Result<PerScenario, EvalError> {
    let mut out = Vec::new();
    for sc in Scenario::ALL {
        let rec = |i: usize| traces && record_for_figures(sc, i);
        let (s, results) = evaluate(fmu, ctrl, sc, &options(sc, o), o.workers, &rec)?;
        write_eval(dir, sc, &s, &results, traces)?;
        out.push((sc, results));
    }
    Ok(out)
}

/// Runs steps 1–6 (see the module doc) on the results folder `root`,
/// reporting progress lines through `progress`.
pub fn evaluate_results(
    root: &Path,
    fmu: &Fmu,
    o: &PipelineOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<ResultsIndex, EvalError> {
    // 1–2. Learned policies.
    let idx = scan(root)?;
    let total: usize = idx
        .presets
        .iter()
        .map(|(_, r)| r.iter().filter(|s| s.has_policy).count())
        .sum();
    let mut k = 0;
    for (preset, runs) in &idx.presets {
        for r in runs.iter().filter(|r| r.has_policy) {
            k += 1;
            let name = format!("{preset}/{}", r.seed);
            progress(&format!("evaluating {name} ({k} of {total})"));
            let ctrl = ControllerSource::from_policy_file(
                rsddpg_controller::PolicyFile::read(r.policy_path())?,
                name.clone(),
            )?;
            evaluate_all(
                fmu,
                &ctrl,
                &root.join(EVAL_DIR).join(preset).join(&r.seed),
                o,
                false,
            )?;
        }
    }
    // 2 (baselines) and their traces for the figures.
    let mut traced: Vec<(String, PerScenario)> = Vec::new();
    let mut sweep_ctrls: Vec<(String, ControllerSource)> = Vec::new();
    let baselines: Vec<(String, ControllerSource)> = BASELINES
        .iter()
        .map(|b| Ok((b.to_string(), ControllerSource::from_spec(b)?)))
        .collect::<Result<_, EvalError>>()?;
    // 3. Selection (needs the fresh summaries).
    let idx = scan(root)?;
    if let Some(best) = idx.select_best("rs-ddpg") {
        let dest = root.join("rs-ddpg-policy.json");
        std::fs::copy(best.policy_path(), &dest).map_err(EvalError::io(&dest))?;
        progress(&format!(
            "selected rs-ddpg policy: {}/{} -> {}",
            best.preset,
            best.seed,
            dest.display()
        ));
        let label = format!("rs-ddpg ({})", best.seed);
        let ctrl = ControllerSource::from_policy_file(
            rsddpg_controller::PolicyFile::read(best.policy_path())?,
            label.clone(),
        )?;
        // 4. Traces of the selected policy (written beside its summaries).
        progress("tracing the selected policy");
        let dir = root.join(EVAL_DIR).join("rs-ddpg").join(&best.seed);
        traced.push((label.clone(), evaluate_all(fmu, &ctrl, &dir, o, true)?));
        sweep_ctrls.push(("rs-ddpg".into(), ctrl));
    }
    for (b, ctrl) in baselines {
        progress(&format!("evaluating {b}"));
        traced.push((
            b.clone(),
            evaluate_all(fmu, &ctrl, &root.join(EVAL_DIR).join(&b), o, true)?,
        ));
        sweep_ctrls.push((b, ctrl));
    }
    // 4. Figures.
    let figdir = root.join(FIG_DIR);
    progress(&format!("drawing figures into {}", figdir.display()));
    for sc in Scenario::ALL {
        let groups: Vec<(&str, &[RunResult])> = traced
            .iter()
            .filter_map(|(l, per)| {
                per.iter()
                    .find(|(s, _)| *s == sc)
                    .map(|(_, r)| (l.as_str(), r.as_slice()))
            })
            .collect();
        scenario_figures(&figdir, sc, &groups)?;
    }
    learning_curve_figures(&idx, &figdir)?;
    // 5. Sweeps.
    if let Some(sw) = &o.sweep {
        for (name, ctrl) in &sweep_ctrls {
            progress(&format!(
                "inertia sweep of {name}: {} points × {} runs",
                sw.ixx_iyy_scales.len() * sw.izz_scales.len(),
                sw.runs
            ));
            let pts = run_sweep(sw, o.workers, || FmuPlant::new(fmu), || Ok(ctrl.build()))?;
            write_sweep_csv(&root.join(SWEEP_DIR).join(format!("{name}.csv")), &pts)?;
            plot_sweep(
                &figdir.join(format!("sweep_{name}.png")),
                &ctrl.name(),
                sw,
                &pts,
            )?;
        }
    }
    // 4 (the latency figure, from every summary) and 6. The summary table.
    let idx = scan(root)?;
    if latency_figure(&idx, &figdir)?.is_some() {
        progress("drawing the latency figure");
    }
    let idx = scan(root)?;
    write_summary_csv(&root.join(EVAL_DIR).join("summary.csv"), &idx)?;
    Ok(idx)
}

/// One row per (controller, scenario) with the headline numbers.
pub fn write_summary_csv(path: &Path, idx: &ResultsIndex) -> Result<(), EvalError> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(EvalError::io(d))?;
    }
    let mut w = csv::Writer::from_path(path).map_err(EvalError::csv(path))?;
    w.write_record([
        "controller",
        "preset",
        "seed",
        "scenario",
        "runs",
        "floor_deg",
        "success_rate",
        "success_rate_2deg",
        "settling_time_median",
        "settling_time_p95",
        "settling_time_max",
        "rms_after_deg",
        "peak_after_deg",
        "iae_mean",
        "effort_mean",
        "u_mean_abs_mean",
        "u_tv_mean",
    ])
    .map_err(EvalError::csv(path))?;
    let o = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_default();
    let mut row = |ctrl: &str, preset: &str, seed: &str, s: &Summary| {
        w.write_record([
            ctrl.to_owned(),
            preset.to_owned(),
            seed.to_owned(),
            s.scenario.clone(),
            s.runs.to_string(),
            s.floor_deg.to_string(),
            s.success_rate.to_string(),
            s.success_rate_2deg.to_string(),
            o(s.settling_time_median),
            o(s.settling_time_p95),
            o(s.settling_time_max),
            s.rms_after.to_string(),
            s.peak_after.to_string(),
            s.iae_mean.to_string(),
            s.effort_mean.to_string(),
            o(s.u_mean_abs_mean),
            o(s.u_tv_mean),
        ])
        .map_err(EvalError::csv(path))
    };
    for (preset, runs) in &idx.presets {
        for r in runs {
            for s in r.evals.values() {
                row(&format!("{preset}/{}", r.seed), preset, &r.seed, s)?;
            }
        }
    }
    for (b, e) in &idx.baselines {
        for s in e.values() {
            row(b, "", "", s)?;
        }
    }
    w.flush().map_err(EvalError::io(path))
}
