//! The results folder's layout (see [`super`]) and what [`scan`] finds in
//! it: the training runs by preset, their evaluations, the baselines', the
//! figures and sweeps; and the selection of the best run of a preset.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::scenario::Scenario;
use crate::summary::Summary;
use crate::EvalError;
use rsddpg_eval::curves::Curve;
use rsddpg_eval::jobs::JobRecord;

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
    /// Training wall time, s ([`JobRecord::wall_seconds`]; None without a
    /// record, e.g. a run trained outside the study runner).
    pub wall_s: Option<f64>,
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
            let curve = match rsddpg_eval::curves::curve_file(&dir) {
                Some(p) => Some(Curve::read(&p)?),
                None => None,
            };
            seeds.push(SeedRun {
                evals: read_evals(&root.join(EVAL_DIR).join(&preset).join(&seed))?,
                wall_s: seed
                    .strip_prefix("seed")
                    .and_then(|k| k.parse().ok())
                    .and_then(|k| JobRecord::load(root, &preset, k).wall_seconds()),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_sort_naturally() {
        assert_eq!(natural_key("seed10").1, 10);
        assert!(natural_key("seed2") < natural_key("seed10"));
    }
}
