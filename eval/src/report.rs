//! `REPORT.md`, generated from a results folder — never hand-edited.
//!
//! # Results folder layout (written by `rsddpg reproduce`)
//!
//! ```text
//! results/
//!   REPORT.md                          this report
//!   rs-ddpg-policy.json                the selected rs-ddpg policy
//!   runs/<preset>/seed<k>/             one training run: config.json,
//!                                      curve.csv, policy.json, final_policy.json
//!   eval/<preset>/seed<k>/<scenario>.json   summaries of that run's policy
//!   eval/<baseline>/<scenario>.json    summaries of pd and cascade
//!   eval/**/<scenario>-runs.csv        per-run tables
//!   eval/summary.csv                   every summary as one row
//!   sweep/<controller>.csv             inertia sweep grids
//!   figures/*.png                      the figures
//! ```
//!
//! Everything in the report is computed from those files by [`scan`] and
//! [`render`]; the verdicts beside the paper's claims come from the numbers
//! and the thresholds named in [`Verdicts`], so the text follows the data.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::curves::Curve;
use crate::scenario::Scenario;
use crate::stats::{mean, std_dev};
use crate::summary::Summary;
use crate::EvalError;

/// Training runs, under the results folder.
pub const RUNS_DIR: &str = "runs";
/// Evaluation summaries, under the results folder.
pub const EVAL_DIR: &str = "eval";
/// Figures, under the results folder.
pub const FIG_DIR: &str = "figures";
/// Sweep grids, under the results folder.
pub const SWEEP_DIR: &str = "sweep";
/// The classical baselines evaluated beside the learned policies.
pub const BASELINES: [&str; 2] = ["pd", "cascade"];
/// The presets in the report's order (others follow alphabetically): the
/// task crate's [`rsddpg_task::presets::table_order`].
pub fn preset_order() -> Vec<&'static str> {
    rsddpg_task::presets::table_order()
}
/// One training run and the evaluations of its selected policy.
#[derive(Debug, Clone)]
pub struct SeedRun {
    /// Preset name.
    pub preset: String,
    /// Seed folder name ("seed0").
    pub seed: String,
    /// The run folder.
    pub dir: PathBuf,
    /// Its learning curve, if `curve.csv` exists.
    pub curve: Option<Curve>,
    /// Whether `policy.json` exists.
    pub has_policy: bool,
    /// Its evaluations by scenario.
    pub evals: BTreeMap<Scenario, Summary>,
}

impl SeedRun {
    /// The run's selected policy file.
    pub fn policy_path(&self) -> PathBuf {
        self.dir.join("policy.json")
    }

    /// The Monte Carlo summary, if evaluated.
    pub fn mc(&self) -> Option<&Summary> {
        self.evals.get(&Scenario::MonteCarlo)
    }

    /// Episodes trained (rows of the curve).
    pub fn episodes(&self) -> Option<usize> {
        self.curve.as_ref().map(|c| c.episode.len())
    }
}

/// What [`scan`] found in a results folder.
#[derive(Debug, Clone, Default)]
pub struct ResultsIndex {
    /// The folder.
    pub root: PathBuf,
    /// Training runs per preset, presets in [`preset_order`].
    pub presets: Vec<(String, Vec<SeedRun>)>,
    /// Baseline evaluations by controller name.
    pub baselines: Vec<(String, BTreeMap<Scenario, Summary>)>,
    /// Figures found (file names under figures/), sorted.
    pub figures: Vec<String>,
    /// Sweep CSVs found (file names under sweep/), sorted.
    pub sweeps: Vec<String>,
}

fn read_evals(dir: &Path) -> Result<BTreeMap<Scenario, Summary>, EvalError> {
    let mut out = BTreeMap::new();
    for sc in Scenario::ALL {
        let p = dir.join(format!("{}.json", sc.name()));
        if p.is_file() {
            out.insert(sc, Summary::read_json(&p)?);
        }
    }
    Ok(out)
}

fn sorted_names(dir: &Path, keep: impl Fn(&Path) -> bool) -> Result<Vec<String>, EvalError> {
    if !dir.is_dir() {
        return Ok(Vec::new());
    }
    let mut v = Vec::new();
    for e in std::fs::read_dir(dir).map_err(EvalError::io(dir))? {
        let e = e.map_err(EvalError::io(dir))?;
        if keep(&e.path()) {
            v.push(e.file_name().to_string_lossy().into_owned());
        }
    }
    v.sort_by_key(|a| natural_key(a));
    Ok(v)
}

/// Sort key that puts "seed2" before "seed10".
fn natural_key(s: &str) -> (String, u64) {
    let digits: String = s.chars().rev().take_while(|c| c.is_ascii_digit()).collect();
    let num = digits
        .chars()
        .rev()
        .collect::<String>()
        .parse()
        .unwrap_or(0);
    (s[..s.len() - digits.len()].to_owned(), num)
}

/// Reads a results folder (see the module doc).
pub fn scan(root: &Path) -> Result<ResultsIndex, EvalError> {
    let runs = root.join(RUNS_DIR);
    let mut names = sorted_names(&runs, |p| p.is_dir())?;
    let order = preset_order();
    names.sort_by_key(|n| {
        (
            order.iter().position(|p| p == n).unwrap_or(order.len()),
            n.clone(),
        )
    });
    let mut presets = Vec::new();
    for preset in names {
        let mut seeds = Vec::new();
        for seed in sorted_names(&runs.join(&preset), |p| p.is_dir())? {
            let dir = runs.join(&preset).join(&seed);
            let curve_path = dir.join("curve.csv");
            let curve = if curve_path.is_file() {
                Some(Curve::read(&curve_path)?)
            } else {
                None
            };
            seeds.push(SeedRun {
                evals: read_evals(&root.join(EVAL_DIR).join(&preset).join(&seed))?,
                has_policy: dir.join("policy.json").is_file(),
                preset: preset.clone(),
                seed,
                dir,
                curve,
            });
        }
        presets.push((preset, seeds));
    }
    let mut baselines = Vec::new();
    for b in BASELINES {
        let evals = read_evals(&root.join(EVAL_DIR).join(b))?;
        if !evals.is_empty() {
            baselines.push((b.to_owned(), evals));
        }
    }
    Ok(ResultsIndex {
        root: root.to_owned(),
        presets,
        baselines,
        figures: sorted_names(&root.join(FIG_DIR), |p| {
            p.extension().is_some_and(|e| e == "png")
        })?,
        sweeps: sorted_names(&root.join(SWEEP_DIR), |p| {
            p.extension().is_some_and(|e| e == "csv")
        })?,
    })
}

impl ResultsIndex {
    /// The runs of one preset (empty if none).
    pub fn preset(&self, name: &str) -> &[SeedRun] {
        self.presets
            .iter()
            .find(|(p, _)| p == name)
            .map_or(&[], |(_, v)| v.as_slice())
    }

    /// A baseline's evaluations.
    pub fn baseline(&self, name: &str) -> Option<&BTreeMap<Scenario, Summary>> {
        self.baselines
            .iter()
            .find(|(b, _)| b == name)
            .map(|(_, e)| e)
    }

    /// The best run of a preset by its Monte Carlo evaluation: highest
    /// success (0.5° floor), then highest 2° success, then lowest median
    /// settling time, then highest best evaluation return.
    pub fn select_best(&self, preset: &str) -> Option<&SeedRun> {
        let key = |r: &SeedRun| {
            let mc = r.mc();
            (
                mc.map_or(-1.0, |s| s.success_rate),
                mc.map_or(-1.0, |s| s.success_rate_2deg),
                -mc.and_then(|s| s.settling_time_median)
                    .unwrap_or(f64::INFINITY),
                r.curve
                    .as_ref()
                    .and_then(Curve::best_eval_return)
                    .unwrap_or(f64::NEG_INFINITY),
            )
        };
        self.preset(preset)
            .iter()
            .filter(|r| r.has_policy)
            .max_by(|a, b| {
                key(a)
                    .partial_cmp(&key(b))
                    .unwrap_or(std::cmp::Ordering::Equal)
            })
    }
}

/// Provenance written at the top of the report.
#[derive(Debug, Clone, Default)]
pub struct ReportMeta {
    /// The command line that made the results.
    pub command: String,
    /// `git rev-parse HEAD` (or "unknown").
    pub git_revision: String,
    /// Whether the work tree had uncommitted changes.
    pub git_dirty: bool,
    /// Free-form lines (what was skipped, resumed, ...).
    pub notes: Vec<String>,
}

/// The thresholds behind the verdicts (the issue's goals).
#[derive(Debug, Clone, Copy)]
pub struct Verdicts;

impl Verdicts {
    /// Monte Carlo success the selected rs-ddpg policy should reach.
    pub const SUCCESS_GOAL: f64 = 0.999;
    /// Below this Monte Carlo success (2° floor), a preset "fails to learn".
    pub const FAILS_BELOW: f64 = 0.10;
    /// "≈ 1 s": a median settling time within this of 1 s.
    pub const ABOUT_ONE_SECOND: f64 = 0.3;
    /// "Bounded" under the periodic disturbance: no divergence and a peak
    /// ‖η‖ after onset below this, deg (beyond 90° the vehicle flips).
    pub const BOUNDED_PEAK_DEG: f64 = 90.0;
}

// ---------------------------------------------------------------- numbers

fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:.1} %", 100.0 * x)
    } else {
        "—".into()
    }
}

/// A return: whole numbers, scientific beyond 1e5 in magnitude.
fn big(v: f64) -> String {
    if v.abs() >= 1e5 {
        format!("{v:.2e}")
    } else {
        format!("{v:.0}")
    }
}

fn secs(x: Option<f64>) -> String {
    x.map_or("never".into(), |v| format!("{v:.2} s"))
}

/// "mean ± sd" of the finite values, with the count of missing/∞ ones.
fn mean_sd(values: &[Option<f64>], scale: f64, digits: usize, unit: &str) -> String {
    let finite: Vec<f64> = values
        .iter()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    let missing = values.len() - finite.len();
    if finite.is_empty() {
        return if values.is_empty() {
            "—".into()
        } else {
            "never".into()
        };
    }
    let m = mean(&finite) * scale;
    let sd = std_dev(&finite) * scale;
    let num = |v: f64| {
        if v.abs() >= 1e5 {
            format!("{v:.2e}")
        } else {
            format!("{v:.digits$}")
        }
    };
    let mut s = if finite.len() > 1 {
        format!("{} ± {}{unit}", num(m), num(sd))
    } else {
        format!("{}{unit}", num(m))
    };
    if missing > 0 {
        let _ = write!(s, " ({missing} of {} never)", values.len());
    }
    s
}

fn of_seeds<'a>(
    runs: &'a [SeedRun],
    sc: Scenario,
    f: impl Fn(&Summary) -> Option<f64> + 'a,
) -> Vec<Option<f64>> {
    runs.iter()
        .filter_map(|r| r.evals.get(&sc))
        .map(f)
        .collect()
}

/// Inertia cases by kind: (uniformly scaled ones, ±50 % draws).
fn inertia_split(
    s: &Summary,
) -> (
    Vec<&crate::summary::CaseSummary>,
    Vec<&crate::summary::CaseSummary>,
) {
    s.cases.iter().partition(|c| c.label.starts_with('x'))
}

fn inertia_x2(s: &Summary) -> Option<f64> {
    s.cases
        .iter()
        .find(|c| c.label == "x2")
        .and_then(|c| c.settling_time)
}

fn inertia_scaled_ok(s: &Summary) -> Option<f64> {
    let (scaled, _) = inertia_split(s);
    (!scaled.is_empty())
        .then(|| scaled.iter().filter(|c| c.success).count() as f64 / scaled.len() as f64)
}

fn inertia_random_ok(s: &Summary) -> Option<f64> {
    let (_, random) = inertia_split(s);
    (!random.is_empty())
        .then(|| random.iter().filter(|c| c.success).count() as f64 / random.len() as f64)
}

/// A row source: a preset's seeds or one baseline.
enum Row<'a> {
    Preset(&'a str, &'a [SeedRun]),
    Baseline(&'a str, &'a BTreeMap<Scenario, Summary>),
}

impl Row<'_> {
    fn name(&self) -> String {
        match self {
            Row::Preset(p, runs) => {
                let n = runs.len();
                format!("{p} ({n} seed{})", if n == 1 { "" } else { "s" })
            }
            Row::Baseline(b, _) => format!("{b} (classical)"),
        }
    }

    fn values(&self, sc: Scenario, f: &dyn Fn(&Summary) -> Option<f64>) -> Vec<Option<f64>> {
        match self {
            Row::Preset(_, runs) => of_seeds(runs, sc, f),
            Row::Baseline(_, e) => e.get(&sc).map(f).into_iter().collect(),
        }
    }

    fn cell(
        &self,
        sc: Scenario,
        f: &dyn Fn(&Summary) -> Option<f64>,
        scale: f64,
        digits: usize,
        unit: &str,
    ) -> String {
        mean_sd(&self.values(sc, f), scale, digits, unit)
    }
}

// ---------------------------------------------------------------- render

/// Renders the report.
pub fn render(idx: &ResultsIndex, meta: &ReportMeta) -> String {
    let mut o = String::new();
    let w = &mut o;
    let _ = writeln!(w, "# RS-DDPG reproduction: results\n");
    let _ = writeln!(
        w,
        "Generated by `rsddpg reproduce` from the files in this folder; do not edit by hand (re-run \
         `rsddpg reproduce --skip-train` to regenerate it).\n"
    );
    let _ = writeln!(w, "- Command: `{}`", meta.command);
    let _ = writeln!(
        w,
        "- Git revision: `{}`{}",
        meta.git_revision,
        if meta.git_dirty {
            " (work tree had uncommitted changes)"
        } else {
            ""
        }
    );
    for n in &meta.notes {
        let _ = writeln!(w, "- {n}");
    }
    let _ = writeln!(w);

    what_was_run(w, idx);
    claims(w, idx);
    main_tables(w, idx);
    per_seed_tables(w, idx);
    baseline_details(w, idx);
    figures(w, idx);
    definitions(w);
    o
}

fn rows(idx: &ResultsIndex) -> Vec<Row<'_>> {
    let mut v: Vec<Row> = idx.presets.iter().map(|(p, r)| Row::Preset(p, r)).collect();
    v.extend(idx.baselines.iter().map(|(b, e)| Row::Baseline(b, e)));
    v
}

fn what_was_run(w: &mut String, idx: &ResultsIndex) {
    let _ = writeln!(w, "## What was run\n");
    if idx.presets.is_empty() {
        let _ = writeln!(w, "No training runs were found under `{RUNS_DIR}/`.\n");
    }
    for (p, runs) in &idx.presets {
        let eps: Vec<String> = runs
            .iter()
            .map(|r| r.episodes().map_or("no curve".into(), |e| format!("{e}")))
            .collect();
        let missing = runs.iter().filter(|r| !r.has_policy).count();
        let _ = writeln!(
            w,
            "- `{p}`: {} seed(s) ({}), episodes per seed: {}{}",
            runs.len(),
            runs.iter()
                .map(|r| r.seed.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            eps.join(", "),
            if missing > 0 {
                format!("; {missing} without a policy (not evaluated)")
            } else {
                String::new()
            }
        );
    }
    let mc_runs: Vec<usize> = rows(idx)
        .iter()
        .flat_map(|r| r.values(Scenario::MonteCarlo, &|s| Some(s.runs as f64)))
        .flatten()
        .map(|v| v as usize)
        .collect();
    if let (Some(lo), Some(hi)) = (mc_runs.iter().min(), mc_runs.iter().max()) {
        let n = if lo == hi {
            format!("{lo}")
        } else {
            format!("{lo}–{hi}")
        };
        let _ = writeln!(w, "- Monte Carlo evaluation: {n} random initial states per policy (the same states for every controller).");
    }
    let _ = writeln!(w);
}

fn claims(w: &mut String, idx: &ResultsIndex) {
    let _ = writeln!(w, "## The paper's claims beside our measurements\n");
    let _ = writeln!(
        w,
        "| the paper says | we measured | verdict |\n|---|---|---|"
    );
    let best = idx.select_best("rs-ddpg");
    let mc_of = |p: &str| -> Vec<Option<f64>> {
        of_seeds(idx.preset(p), Scenario::MonteCarlo, |s| {
            Some(s.success_rate_2deg)
        })
    };
    let mc05_of = |p: &str| -> Vec<Option<f64>> {
        of_seeds(idx.preset(p), Scenario::MonteCarlo, |s| {
            Some(s.success_rate)
        })
    };
    let fmt_seeds = |v: &[Option<f64>]| -> String {
        v.iter()
            .map(|x| x.map_or("—".into(), pct))
            .collect::<Vec<_>>()
            .join(", ")
    };
    // Baselines fail.
    for (p, name) in [("ddpg", "DDPG"), ("td3", "TD3")] {
        let v = mc_of(p);
        if v.is_empty() {
            let _ = writeln!(w, "| {name} fails to learn | not evaluated | — |");
            continue;
        }
        let m = mean(&v.iter().flatten().copied().collect::<Vec<_>>());
        let verdict = if m < Verdicts::FAILS_BELOW {
            format!("consistent: {name} fails here too")
        } else {
            format!(
                "**not reproduced: {name} learns here** (mean {} success)",
                pct(m)
            )
        };
        let _ = writeln!(
            w,
            "| {name} fails to learn an effective policy | Monte Carlo success (2° floor) per seed: {}; 0.5° floor: {} | {verdict} |",
            fmt_seeds(&v),
            fmt_seeds(&mc05_of(p))
        );
    }
    let td3e = mc_of("td3-exp");
    if !td3e.is_empty() {
        let m = mean(&td3e.iter().flatten().copied().collect::<Vec<_>>());
        let _ = writeln!(
            w,
            "| (not in the paper) TD3 with the exponential reward, to separate reward from algorithm | success (2°) per seed: {} | {} |",
            fmt_seeds(&td3e),
            if m < Verdicts::FAILS_BELOW { "the reward alone does not rescue TD3".to_owned() } else { format!("with the exponential reward TD3 learns (mean {})", pct(m)) }
        );
    }
    // Return ≈ 2000.
    let rets: Vec<Option<f64>> = idx
        .preset("rs-ddpg")
        .iter()
        .map(|r| r.curve.as_ref().and_then(Curve::best_eval_return))
        .collect();
    if !rets.is_empty() {
        let m = mean(&rets.iter().flatten().copied().collect::<Vec<_>>());
        let _ = writeln!(
            w,
            "| RS-DDPG reaches a return of ≈ 2000 (the maximum) | best evaluation return {} (per seed: {}) | {} |",
            mean_sd(&rets, 1.0, 0, ""),
            rets.iter().map(|r| r.map_or("—".into(), big)).collect::<Vec<_>>().join(", "),
            if m >= 1900.0 { "reproduced" } else if m >= 1500.0 { "close, below 2000" } else { "not reproduced" }
        );
    }
    // no-delay stagnates.
    let nd: Vec<Option<f64>> = idx
        .preset("rs-ddpg-no-delay")
        .iter()
        .map(|r| r.curve.as_ref().and_then(Curve::best_eval_return))
        .collect();
    if !nd.is_empty() && !rets.is_empty() {
        let m_nd = mean(&nd.iter().flatten().copied().collect::<Vec<_>>());
        let m = mean(&rets.iter().flatten().copied().collect::<Vec<_>>());
        let _ = writeln!(
            w,
            "| Without the delayed update the return stagnates near 300 | best evaluation return {} (full: {}) | {} |",
            mean_sd(&nd, 1.0, 0, ""),
            mean_sd(&rets, 1.0, 0, ""),
            if m_nd < 0.5 * m { "consistent: much lower" } else if m_nd < m { "lower, but not stagnating at 300" } else { "**not reproduced: no worse than the full method**" }
        );
    }
    // Ablations worse on the task metric.
    for ab in [
        "rs-ddpg-no-delay",
        "rs-ddpg-no-exp",
        "rs-ddpg-no-curriculum",
    ] {
        let v = mc_of(ab);
        let full = mc_of("rs-ddpg");
        if v.is_empty() || full.is_empty() {
            continue;
        }
        let (ma, mf) = (
            mean(&v.iter().flatten().copied().collect::<Vec<_>>()),
            mean(&full.iter().flatten().copied().collect::<Vec<_>>()),
        );
        let _ = writeln!(
            w,
            "| Every component is needed: `{ab}` is worse | Monte Carlo success (2°) {} vs full {} | {} |",
            pct(ma),
            pct(mf),
            if mf < Verdicts::FAILS_BELOW && ma < Verdicts::FAILS_BELOW {
                "inconclusive: neither reaches the setpoint"
            } else if ma + 0.01 < mf {
                "consistent"
            } else {
                "**not reproduced on the task metric**"
            }
        );
    }
    // Selected policy claims.
    match best {
        None => {
            let _ = writeln!(
                w,
                "| RS-DDPG: 100 % success, settling ≈ 1 s | no evaluated rs-ddpg policy | — |"
            );
        }
        Some(b) => {
            let id = format!("{}/{}", b.preset, b.seed);
            if let Some(n) = b.evals.get(&Scenario::Nominal) {
                let ts = n.settling_time_median;
                let ok = ts.is_some_and(|t| (t - 1.0).abs() <= Verdicts::ABOUT_ONE_SECOND);
                let _ = writeln!(
                    w,
                    "| Nominal state: settles in ≈ 1.0 s | selected policy ({id}): {} (2° floor: {}); per axis {} / {} / {} | {} |",
                    secs(ts),
                    secs(n.settling_time_2deg_median),
                    secs(n.settling_time_axis_median[0]),
                    secs(n.settling_time_axis_median[1]),
                    secs(n.settling_time_axis_median[2]),
                    if ok { "reproduced".to_owned() } else if ts.is_some_and(|t| t < 1.0) { "faster than claimed".to_owned() } else { "**not reproduced**".to_owned() }
                );
            }
            if let Some(mc) = b.mc() {
                let _ = writeln!(
                    w,
                    "| 100 % of random initial states succeed (100 runs) | selected policy: {} over {} runs (2° floor: {}); median t_s {}, p95 {} | {} |",
                    pct(mc.success_rate),
                    mc.runs,
                    pct(mc.success_rate_2deg),
                    secs(mc.settling_time_median),
                    secs(mc.settling_time_p95),
                    if mc.success_rate >= 1.0 { "reproduced" } else if mc.success_rate_2deg >= 1.0 { "reproduced with the 2° floor only" } else { "**not reproduced**" }
                );
            }
            if let Some(r) = b.evals.get(&Scenario::RandomDisturbance) {
                let _ = writeln!(
                    w,
                    "| Random disturbance: convergence nearly as without it, small fluctuations | success (2° floor) {}, median t_s {}; steady-state RMS ‖η‖ {:.2}° (5–10 s) | {} |",
                    pct(r.success_rate),
                    secs(r.settling_time_median),
                    r.rms_after,
                    if r.success_rate >= 1.0 { "reproduced" } else { "**not reproduced**" }
                );
            }
            if let Some(p) = b.evals.get(&Scenario::PeriodicDisturbance) {
                let _ = writeln!(
                    w,
                    "| Periodic disturbance (A = 1, from 5 s): error stays bounded | peak ‖η‖ after onset {:.2}°, RMS {:.2}° | {} |",
                    p.peak_after,
                    p.rms_after,
                    if p.diverged == 0 && p.peak_after < Verdicts::BOUNDED_PEAK_DEG { "bounded" } else { "**unbounded / diverged**" }
                );
            }
            if let Some(s) = b.evals.get(&Scenario::Inertia) {
                let _ = writeln!(
                    w,
                    "| Perturbed inertia: settles in 2–2.5 s | ×2: {}; scaled cases succeeding {}; ±50 % draws succeeding {} | {} |",
                    secs(inertia_x2(s)),
                    inertia_scaled_ok(s).map_or("—".into(), pct),
                    inertia_random_ok(s).map_or("—".into(), pct),
                    if s.success_rate >= 1.0 { "robust (every case settles within 3 s)" } else { "**not every case settles within 3 s**" }
                );
            }
        }
    }
    let _ = writeln!(w);
    goals(w, idx, best);
}

fn goals(w: &mut String, idx: &ResultsIndex, best: Option<&SeedRun>) {
    let _ = writeln!(
        w,
        "### The project's goals for the selected rs-ddpg policy\n"
    );
    let Some(b) = best else {
        let _ = writeln!(w, "No evaluated rs-ddpg policy.\n");
        return;
    };
    let _ = writeln!(
        w,
        "The selected policy is `{}/{}` (best Monte Carlo success, then 2° success, then median settling time, \
         over the seeds; copied to `rs-ddpg-policy.json`). It is chosen on the same Monte Carlo states it is \
         scored on, so its row is optimistic by the spread between seeds; the per-preset rows are not.\n",
        b.preset, b.seed
    );
    let yes = |ok: bool| if ok { "met" } else { "**not met**" };
    let cascade_median = idx
        .baseline("cascade")
        .and_then(|e| e.get(&Scenario::MonteCarlo))
        .and_then(|s| s.settling_time_median);
    if let Some(mc) = b.mc() {
        let _ = writeln!(
            w,
            "- ≥ 99.9 % success over {} Monte Carlo runs: {} (0.5° floor; {} with 2°) — {}",
            mc.runs,
            pct(mc.success_rate),
            pct(mc.success_rate_2deg),
            yes(mc.success_rate >= Verdicts::SUCCESS_GOAL)
        );
        let _ = writeln!(
            w,
            "- Median settling time no worse than the cascade's: {} vs {} — {}",
            secs(mc.settling_time_median),
            secs(cascade_median),
            yes(matches!((mc.settling_time_median, cascade_median), (Some(a), Some(c)) if a <= c))
        );
    }
    if let Some(s) = b.evals.get(&Scenario::Inertia) {
        let x2 = s
            .cases
            .iter()
            .find(|c| c.label == "x2")
            .is_some_and(|c| c.success);
        let rnd = inertia_random_ok(s);
        let _ = writeln!(
            w,
            "- Still successful with inertia ×2 and ±50 % per axis: ×2 {}; ±50 % draws {} — {}",
            if x2 { "succeeds" } else { "fails" },
            rnd.map_or("—".into(), pct),
            yes(x2 && rnd == Some(1.0))
        );
    }
    if let Some(p) = b.evals.get(&Scenario::PeriodicDisturbance) {
        let _ = writeln!(
            w,
            "- Bounded error under the periodic disturbance of amplitude 1: peak {:.2}° after onset — {}",
            p.peak_after,
            yes(p.diverged == 0 && p.peak_after < Verdicts::BOUNDED_PEAK_DEG)
        );
    }
    let _ = writeln!(w);
}

fn main_tables(w: &mut String, idx: &ResultsIndex) {
    let rows = rows(idx);
    if rows.is_empty() {
        return;
    }
    let mc = Scenario::MonteCarlo;
    let _ = writeln!(w, "## Results by preset (mean ± sd over seeds)\n");
    let _ = writeln!(
        w,
        "Monte Carlo over random initial states x0 ~ c ⊙ U(−1, 1)⁶. Success: settled (t_s) within 3 s. \
         A learned preset's row is the mean ± sample standard deviation over its seeds (one policy per seed, \
         the trainer's selected one); \"never\" counts seeds whose statistic is infinite (too many runs never settled).\n"
    );
    let _ = writeln!(
        w,
        "| controller | best eval return | MC success (0.5°) | MC success (2°) | median t_s (0.5°) | p95 t_s (0.5°) | median t_s (2°) | residual RMS ‖η‖ 5–10 s |\n|---|---|---|---|---|---|---|---|"
    );
    for r in &rows {
        let ret = match r {
            Row::Preset(_, runs) => mean_sd(
                &runs
                    .iter()
                    .map(|s| s.curve.as_ref().and_then(Curve::best_eval_return))
                    .collect::<Vec<_>>(),
                1.0,
                0,
                "",
            ),
            Row::Baseline(..) => "—".into(),
        };
        let _ = writeln!(
            w,
            "| {} | {ret} | {} | {} | {} | {} | {} | {} |",
            r.name(),
            r.cell(mc, &|s| Some(s.success_rate), 100.0, 1, " %"),
            r.cell(mc, &|s| Some(s.success_rate_2deg), 100.0, 1, " %"),
            r.cell(mc, &|s| s.settling_time_median, 1.0, 2, " s"),
            r.cell(mc, &|s| s.settling_time_p95, 1.0, 2, " s"),
            r.cell(mc, &|s| s.settling_time_2deg_median, 1.0, 2, " s"),
            r.cell(mc, &|s| Some(s.rms_after), 1.0, 3, "°"),
        );
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "### Nominal state and robustness\n");
    let _ = writeln!(
        w,
        "Nominal: x0 = (30°, −20°, 45°, 0, 0, 0). Random disturbance: σ = 0.1 of full authority per axis, t_s with \
         the 2° floor, RMS of ‖η‖ over 5–10 s. Periodic: A = 1 (full authority), 1 Hz, from t = 5 s; peak and RMS \
         of ‖η‖ after onset. Inertia: I × 0.5, 1.5, 2, 3 and random ±50 % per axis.\n"
    );
    let _ = writeln!(
        w,
        "| controller | nominal t_s | rand. dist. success (2°) | rand. dist. RMS | periodic peak | periodic RMS | inertia ×2 t_s | inertia ×0.5–×3 success | ±50 % success |\n|---|---|---|---|---|---|---|---|---|"
    );
    for r in &rows {
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.name(),
            r.cell(Scenario::Nominal, &|s| s.settling_time_median, 1.0, 2, " s"),
            r.cell(
                Scenario::RandomDisturbance,
                &|s| Some(s.success_rate),
                100.0,
                1,
                " %"
            ),
            r.cell(
                Scenario::RandomDisturbance,
                &|s| Some(s.rms_after),
                1.0,
                3,
                "°"
            ),
            r.cell(
                Scenario::PeriodicDisturbance,
                &|s| Some(s.peak_after),
                1.0,
                2,
                "°"
            ),
            r.cell(
                Scenario::PeriodicDisturbance,
                &|s| Some(s.rms_after),
                1.0,
                2,
                "°"
            ),
            r.cell(Scenario::Inertia, &inertia_x2, 1.0, 2, " s"),
            r.cell(Scenario::Inertia, &inertia_scaled_ok, 100.0, 0, " %"),
            r.cell(Scenario::Inertia, &inertia_random_ok, 100.0, 0, " %"),
        );
    }
    let _ = writeln!(w);
}

fn per_seed_tables(w: &mut String, idx: &ResultsIndex) {
    if idx.presets.is_empty() {
        return;
    }
    let _ = writeln!(w, "## Per preset, per seed\n");
    for (p, runs) in &idx.presets {
        let _ = writeln!(w, "### `{p}`\n");
        let _ = writeln!(
            w,
            "| seed | episodes | best eval return | MC success (0.5°) | MC success (2°) | median t_s | p95 t_s | max t_s | nominal t_s | rand. dist. RMS | periodic peak | inertia success |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
        );
        for r in runs {
            let mc = r.mc();
            let g = |sc: Scenario| r.evals.get(&sc);
            let _ = writeln!(
                w,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                r.seed,
                r.episodes().map_or("—".into(), |e| e.to_string()),
                r.curve
                    .as_ref()
                    .and_then(Curve::best_eval_return)
                    .map_or("—".into(), big),
                mc.map_or("—".into(), |s| pct(s.success_rate)),
                mc.map_or("—".into(), |s| pct(s.success_rate_2deg)),
                mc.map_or("—".into(), |s| secs(s.settling_time_median)),
                mc.map_or("—".into(), |s| secs(s.settling_time_p95)),
                mc.map_or("—".into(), |s| secs(s.settling_time_max)),
                g(Scenario::Nominal).map_or("—".into(), |s| secs(s.settling_time_median)),
                g(Scenario::RandomDisturbance)
                    .map_or("—".into(), |s| format!("{:.3}°", s.rms_after)),
                g(Scenario::PeriodicDisturbance)
                    .map_or("—".into(), |s| format!("{:.2}°", s.peak_after)),
                g(Scenario::Inertia).map_or("—".into(), |s| pct(s.success_rate)),
            );
        }
        let _ = writeln!(w);
    }
}

fn baseline_details(w: &mut String, idx: &ResultsIndex) {
    let best = idx.select_best("rs-ddpg");
    let mut list: Vec<(String, &BTreeMap<Scenario, Summary>)> = Vec::new();
    if let Some(b) = best {
        list.push((format!("rs-ddpg (selected, {})", b.seed), &b.evals));
    }
    for (n, e) in &idx.baselines {
        list.push((n.clone(), e));
    }
    if list.is_empty() {
        return;
    }
    let _ = writeln!(w, "## Case by case: inertia\n");
    let _ = writeln!(w, "Settling time (0.5° floor) of each inertia case.\n");
    let labels: Vec<String> = list
        .iter()
        .filter_map(|(_, e)| e.get(&Scenario::Inertia))
        .max_by_key(|s| s.cases.len())
        .map(|s| s.cases.iter().map(|c| c.label.clone()).collect())
        .unwrap_or_default();
    if labels.is_empty() {
        return;
    }
    let _ = write!(w, "| case |");
    for (n, _) in &list {
        let _ = write!(w, " {n} |");
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "|---|{}", "---|".repeat(list.len()));
    for l in &labels {
        let _ = write!(w, "| {l} |");
        for (_, e) in &list {
            let c = e
                .get(&Scenario::Inertia)
                .and_then(|s| s.cases.iter().find(|c| &c.label == l));
            let _ = write!(w, " {} |", c.map_or("—".into(), |c| secs(c.settling_time)));
        }
        let _ = writeln!(w);
    }
    let _ = writeln!(w);
}

/// Captions of the figures `rsddpg reproduce` writes, by file-name prefix.
pub const FIGURE_CAPTIONS: [(&str, &str); 14] = [
    ("fig01", "Fig 1: learning curves of rs-ddpg, ddpg, td3 (and td3-exp): mean and min–max over seeds"),
    ("fig02", "Fig 2: rs-ddpg against its ablations"),
    ("fig03", "Fig 3: nominal state, attitude angles"),
    ("fig04", "Fig 4: nominal state, body rates"),
    ("fig05", "Fig 5: nominal state, torques"),
    ("fig06", "Fig 6: Monte Carlo, ‖η(t)‖ of every run"),
    ("fig06b", "Fig 6b: Monte Carlo settling-time distribution"),
    ("fig07", "Fig 7: random disturbance, attitude angles"),
    ("fig08", "Fig 8: random disturbance, body rates"),
    ("fig08b", "Fig 8b: random disturbance, torques"),
    ("fig09", "Fig 9: periodic disturbance from t = 5 s"),
    ("fig10", "Fig 10: inertia scaled ×0.5 … ×3"),
    ("fig11", "Fig 11: inertia perturbed ±50 % per axis"),
    ("sweep", "Inertia sweep: success and median settling time over (Ixx = Iyy scale, Izz scale), controller"),
];

fn figures(w: &mut String, idx: &ResultsIndex) {
    if idx.figures.is_empty() && idx.sweeps.is_empty() {
        return;
    }
    let _ = writeln!(w, "## Figures\n");
    for f in &idx.figures {
        let caption = FIGURE_CAPTIONS
            .iter()
            .filter(|(p, _)| f.starts_with(p))
            .max_by_key(|(p, _)| p.len())
            .map_or(f.to_owned(), |(p, c)| {
                if *p == "sweep" {
                    format!(
                        "{c} {}",
                        f.trim_start_matches("sweep_").trim_end_matches(".png")
                    )
                } else {
                    (*c).to_owned()
                }
            });
        let _ = writeln!(w, "### {caption}\n\n![{caption}]({FIG_DIR}/{f})\n");
    }
    for s in &idx.sweeps {
        let _ = writeln!(w, "- Sweep grid: [`{SWEEP_DIR}/{s}`]({SWEEP_DIR}/{s})");
    }
    let _ = writeln!(w);
}

fn definitions(w: &mut String) {
    let _ = writeln!(
        w,
        "## Definitions\n\n\
         - Settling time t_s: the first t after which ‖η(t)‖ stays ≤ max(0.02·‖η(0)‖, floor) to the end of the \
         10 s episode (floor 0.5°, or 2°); a run outside the band at the end never settles. Per axis the same with \
         |x_i(0)| (or the channel's peak where it starts at 0).\n\
         - Success: t_s ≤ 3 s. Both floors are reported: residual errors of 0.2–0.6° fail the 0.5° floor while \
         being good control.\n\
         - Overshoot (in the per-run tables `runs.csv` and the JSON summaries): per axis, the largest excursion \
         past zero to the side opposite the start, in degrees — not SPEC §4's % of |x_i(0)|, which divides by \
         almost nothing for a channel that starts near 0 (PD's Monte Carlo maximum read 59,158 %).\n\
         - Returns of presets trained on different rewards (exponential, max 2000; quadratic penalty, ≤ 0) are \
         not comparable with each other; the success rate and settling time are.\n\
         - Statistics over runs count a never-settled run as +∞; a median or p95 that is infinite is shown as \"never\".\n"
    );
}

/// Writes `REPORT.md` into the results folder.
pub fn write_report(root: &Path, meta: &ReportMeta) -> Result<PathBuf, EvalError> {
    let idx = scan(root)?;
    let text = render(&idx, meta);
    let path = root.join("REPORT.md");
    crate::summary::write_file(&path, text.as_bytes())?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::summary::CaseSummary;

    fn summary(sc: Scenario, controller: &str, success: f64, median: Option<f64>) -> Summary {
        let case = |label: &str, ok: bool| CaseSummary {
            label: label.into(),
            settling_time: ok.then_some(1.2),
            settling_time_2deg: Some(1.0),
            settling_time_axis: [Some(1.0); 3],
            overshoot_deg: [1.0; 3],
            success: ok,
            rms_after: 0.1,
            peak_after: 0.3,
            iae: 0.5,
            effort: 1.0,
            params: vec![],
        };
        Summary {
            scenario: sc.name().into(),
            controller: controller.into(),
            runs: if sc == Scenario::MonteCarlo { 1000 } else { 1 },
            seed: 0,
            floor_deg: 0.5,
            success_time: 3.0,
            success_rate: success,
            success_rate_2deg: (success * 1.05).min(1.0),
            settling_time_median: median,
            settling_time_p95: median.map(|m| m * 1.5),
            settling_time_max: median.map(|m| m * 2.0),
            settling_time_2deg_median: median,
            settling_time_2deg_p95: median,
            settling_time_2deg_max: median,
            never_settled: 0,
            diverged: 0,
            after_from: 5.0,
            rms_after: 0.2,
            rms_after_max: 0.3,
            peak_after: 4.0,
            iae_mean: 1.0,
            itae_mean: 1.0,
            effort_mean: 1.0,
            settling_time_axis_median: [median; 3],
            overshoot_max_deg: [Some(3.0); 3],
            overrides: vec![],
            cases: if sc == Scenario::Inertia {
                vec![
                    case("x0.5", true),
                    case("x2", true),
                    case("rand0 (1,1,1)", success > 0.5),
                ]
            } else {
                vec![]
            },
        }
    }

    fn synthetic(root: &Path) {
        let curve = "episode,train_return,lambda,critic_loss,actor_loss,eval_return,eval_success,eval_settling_time\n0,1,0.1,0,0,,,\n9,2,0.1,0,0,SCORE,0.5,2\n";
        for (preset, scores, success) in [
            ("rs-ddpg", [1800.0, 1900.0], [0.99, 1.0]),
            ("ddpg", [-1e6, -2e6], [0.0, 0.0]),
            ("td3", [-5e5, -1e6], [0.6, 0.8]),
        ] {
            for (k, (score, ok)) in scores.iter().zip(success).enumerate() {
                let dir = root.join(RUNS_DIR).join(preset).join(format!("seed{k}"));
                std::fs::create_dir_all(&dir).unwrap();
                std::fs::write(
                    dir.join("curve.csv"),
                    curve.replace("SCORE", &score.to_string()),
                )
                .unwrap();
                std::fs::write(dir.join("policy.json"), "{}").unwrap();
                let ev = root.join(EVAL_DIR).join(preset).join(format!("seed{k}"));
                for sc in Scenario::ALL {
                    let median = (ok > 0.0).then_some(1.5 - ok);
                    summary(sc, preset, ok, median)
                        .write_json(&ev.join(format!("{}.json", sc.name())))
                        .unwrap();
                }
            }
        }
        for (b, median) in [("pd", 0.79), ("cascade", 0.64)] {
            for sc in Scenario::ALL {
                summary(sc, b, 1.0, Some(median))
                    .write_json(
                        &root
                            .join(EVAL_DIR)
                            .join(b)
                            .join(format!("{}.json", sc.name())),
                    )
                    .unwrap();
            }
        }
        std::fs::create_dir_all(root.join(FIG_DIR)).unwrap();
        std::fs::write(root.join(FIG_DIR).join("fig03_nominal_angles.png"), b"png").unwrap();
    }

    #[test]
    fn the_report_of_a_synthetic_results_folder_has_its_tables() {
        let dir = tempfile::tempdir().unwrap();
        synthetic(dir.path());
        let idx = scan(dir.path()).unwrap();
        assert_eq!(idx.presets.len(), 3);
        assert_eq!(idx.presets[0].0, "rs-ddpg");
        assert_eq!(idx.baselines.len(), 2);
        let best = idx.select_best("rs-ddpg").unwrap();
        assert_eq!(best.seed, "seed1");
        let meta = ReportMeta {
            command: "rsddpg reproduce --seeds 2".into(),
            git_revision: "abc123".into(),
            git_dirty: true,
            notes: vec![],
        };
        let path = write_report(dir.path(), &meta).unwrap();
        let text = std::fs::read_to_string(path).unwrap();
        for needle in [
            "rsddpg reproduce --seeds 2",
            "`abc123` (work tree had uncommitted changes)",
            "| rs-ddpg (2 seeds) | 1850 ± 71 | 99.5 ± 0.7 % |",
            "| pd (classical) | — | 100.0 % |",
            "| cascade (classical) |",
            "consistent: DDPG fails here too",
            "**not reproduced: TD3 learns here**",
            "### `ddpg`",
            "| seed1 | 2 | 1900 | 100.0 % |",
            "rs-ddpg/seed1",
            "fig03_nominal_angles.png",
            "Fig 3: nominal state, attitude angles",
            "| x2 |",
        ] {
            assert!(text.contains(needle), "missing {needle:?} in\n{text}");
        }
        // Goals: the median 0.5 s of the selected policy beats the cascade's 0.64 s.
        assert!(
            text.contains(
                "Median settling time no worse than the cascade's: 0.50 s vs 0.64 s — met"
            ),
            "{text}"
        );
    }

    #[test]
    fn an_empty_folder_gives_a_short_report() {
        let dir = tempfile::tempdir().unwrap();
        let text = render(&scan(dir.path()).unwrap(), &ReportMeta::default());
        assert!(text.contains("No training runs were found"));
        assert!(text.contains("No evaluated rs-ddpg policy"));
    }

    #[test]
    fn mean_sd_formats() {
        assert_eq!(
            mean_sd(&[Some(1.0), Some(3.0)], 1.0, 1, " s"),
            "2.0 ± 1.4 s"
        );
        assert_eq!(
            mean_sd(&[Some(1.0), None], 1.0, 2, " s"),
            "1.00 s (1 of 2 never)"
        );
        assert_eq!(mean_sd(&[None], 1.0, 2, " s"), "never");
        assert_eq!(mean_sd(&[], 1.0, 2, " s"), "—");
        assert_eq!(natural_key("seed10").1, 10);
    }
}
