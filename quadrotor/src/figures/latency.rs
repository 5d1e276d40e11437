//! The latency figure (issue 17): Monte Carlo success and median settling
//! time against the loop delay, one line per learned preset (success: the
//! mean over its seeds; t_s: the median over its seeds of each seed's
//! median) and per classical law, from the latency scenario's summaries.

use std::path::{Path, PathBuf};

use plotters::prelude::SeriesLabelPosition;

use crate::report::ResultsIndex;
use crate::scenario::Scenario;
use crate::summary::{GroupSummary, Summary};
use crate::EvalError;
use rsddpg_eval::plot::{color, Figure, Panel, Series};
use rsddpg_eval::stats::{mean, median};

/// One controller's curve: (loop delay ms, success %, median t_s s) per level.
type Curve = Vec<(f64, f64, f64)>;

/// The figure's file name under `figures/`.
pub const LATENCY_FIGURE: &str = "latency.png";

/// (loop delay in ms, success in %, median t_s in s) per level, combined
/// over the summaries of one controller's seeds.
pub fn latency_curve(summaries: &[&Summary]) -> Curve {
    let Some(first) = summaries.first() else {
        return Vec::new();
    };
    first
        .groups
        .iter()
        .map(|g| {
            let same: Vec<&GroupSummary> = summaries
                .iter()
                .filter_map(|s| s.groups.iter().find(|h| h.label == g.label))
                .collect();
            let success: Vec<f64> = same.iter().map(|h| h.success_rate).collect();
            let ts: Vec<f64> = same
                .iter()
                .map(|h| h.settling_time_median.unwrap_or(f64::INFINITY))
                .collect();
            (1000.0 * g.loop_delay, 100.0 * mean(&success), median(&ts))
        })
        .collect()
}

/// Draws [`LATENCY_FIGURE`] into `figdir` from the latency summaries of a
/// results folder; `None` (nothing drawn) when there are none.
pub fn latency_figure(idx: &ResultsIndex, figdir: &Path) -> Result<Option<PathBuf>, EvalError> {
    let mut curves: Vec<(String, Curve)> = Vec::new();
    for (p, runs) in &idx.presets {
        let s: Vec<&Summary> = runs
            .iter()
            .filter_map(|r| r.evals.get(&Scenario::Latency))
            .collect();
        if !s.is_empty() {
            let n = s.len();
            curves.push((
                format!("{p} ({n} seed{})", if n == 1 { "" } else { "s" }),
                latency_curve(&s),
            ));
        }
    }
    for (b, e) in &idx.baselines {
        if let Some(s) = e.get(&Scenario::Latency) {
            curves.push((b.clone(), latency_curve(&[s])));
        }
    }
    if curves.iter().all(|(_, c)| c.is_empty()) {
        return Ok(None);
    }
    let line = |i: usize, label: &str, pts: Vec<(f64, f64)>| {
        let mut s = Series::new(label, pts, color(i));
        if idx.baselines.iter().any(|(b, _)| b == label) {
            s.width = 3;
        }
        s
    };
    let success = Panel {
        title: "Monte Carlo success (t_s ≤ 3 s, 0.5° floor); learned presets: mean over seeds"
            .into(),
        y_label: "success, %".into(),
        series: curves
            .iter()
            .enumerate()
            .map(|(i, (l, c))| line(i, l, c.iter().map(|p| (p.0, p.1)).collect()))
            .collect(),
        y_range: Some((0.0, 105.0)),
        legend: Some(SeriesLabelPosition::LowerLeft),
        ..Panel::default()
    };
    let settle = Panel {
        title: "median t_s (0.5° floor); learned presets: median over seeds of the seeds' medians (a gap: never)".into(),
        y_label: "median t_s, s".into(),
        series: curves
            .iter()
            .enumerate()
            .map(|(i, (l, c))| line(i, l, c.iter().map(|p| (p.0, p.2)).collect()))
            .collect(),
        legend: Some(SeriesLabelPosition::UpperLeft),
        ..Panel::default()
    };
    let path = figdir.join(LATENCY_FIGURE);
    Figure::new(
        "Latency: the real loop's delay (plant dead time + the controller's exchange delay)",
        "loop delay, ms",
        vec![success, settle],
    )
    .draw(&path)?;
    Ok(Some(path))
}
