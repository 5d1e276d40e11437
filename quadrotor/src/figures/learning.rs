//! The learning-curve figures (Figs 1–2) from the training runs of a
//! results folder: evaluation return per reward family, the
//! reward-independent success rate, the training return.

use std::path::{Path, PathBuf};

use plotters::prelude::SeriesLabelPosition;

use crate::report::ResultsIndex;
use crate::EvalError;
use rsddpg_eval::curves::{band, smooth, Curve, CurveColumn, Reward};
use rsddpg_eval::plot::{color, Band, Figure, Panel, Series};

/// Presets of Fig 1 (the paper's comparison, plus td3-exp).
pub const FIG1_PRESETS: [&str; 4] = rsddpg_task::presets::ALGORITHMS;
/// Presets of Fig 2: rs-ddpg and its ablations.
pub const FIG2_PRESETS: [&str; 4] = {
    let a = rsddpg_task::presets::ABLATIONS;
    [rsddpg_task::presets::RS_DDPG, a[0], a[1], a[2]]
};

/// Whether a group of runs was trained on the quadratic penalty: the
/// `reward` of their config.json ([`Curve::reward`]); for curves without
/// one, whether a return is negative (the exponential reward is never
/// negative, the quadratic penalty never positive).
pub fn quadratic_reward(curves: &[Curve]) -> bool {
    match curves.iter().find_map(|c| c.reward) {
        Some(r) => r == Reward::Quadratic,
        None => curves
            .iter()
            .flat_map(|c| c.eval_return.iter().chain(&c.train_return))
            .flatten()
            .any(|v| *v < 0.0),
    }
}

/// Learning curves (Figs 1–2): evaluation return per reward family (the
/// exponential reward on a linear axis, the quadratic penalty as a cost on
/// a log axis), and the reward-independent evaluation success rate; mean
/// over seeds with the min–max band.
pub fn fig_learning_curves(
    path: &Path,
    title: &str,
    presets: &[(&str, Vec<Curve>)],
) -> Result<(), EvalError> {
    let mut exp = Panel {
        title: "evaluation return, exponential reward (max 2000, + 1000 with the precision term)"
            .into(),
        y_label: "return".into(),
        legend: Some(SeriesLabelPosition::LowerRight),
        ..Panel::default()
    };
    let mut quad = Panel {
        title: "evaluation cost, quadratic penalty (−return, log scale)".into(),
        y_label: "−return".into(),
        log_y: true,
        ..Panel::default()
    };
    let mut success = Panel {
        title: "evaluation success (t_s ≤ 3 s, 0.5° floor), reward-independent".into(),
        y_label: "success [%]".into(),
        y_range: Some((-2.0, 102.0)),
        legend: Some(SeriesLabelPosition::UpperLeft),
        ..Panel::default()
    };
    let mut train = Panel {
        title: "training return, exponential-reward presets (smoothed over 10 episodes)".into(),
        y_label: "return".into(),
        legend: Some(SeriesLabelPosition::LowerRight),
        ..Panel::default()
    };
    for (j, (preset, curves)) in presets.iter().enumerate() {
        let c = color(j);
        let n = curves.len();
        let label = format!("{preset} ({n} seed{})", if n == 1 { "" } else { "s" });
        let b = band(curves, CurveColumn::EvalReturn);
        let quadratic = quadratic_reward(curves);
        let target = if quadratic { &mut quad } else { &mut exp };
        let sign = if quadratic { -1.0 } else { 1.0 };
        let fix = |v: f64| if sign < 0.0 { (-v).max(1e-3) } else { v };
        let lo_hi: Vec<(f64, f64, f64)> = b
            .iter()
            .map(|(e, _, lo, hi)| {
                let (a, z) = (fix(*lo), fix(*hi));
                (*e, a.min(z), a.max(z))
            })
            .collect();
        let mean: Vec<(f64, f64)> = b.iter().map(|(e, m, ..)| (*e, fix(*m))).collect();
        target.bands.push(Band {
            points: lo_hi,
            color: c,
        });
        target.series.push(Series::new(label.clone(), mean, c));
        let s = band(curves, CurveColumn::EvalSuccess);
        success.bands.push(Band {
            points: s
                .iter()
                .map(|(e, _, lo, hi)| (*e, 100.0 * lo, 100.0 * hi))
                .collect(),
            color: c,
        });
        success.series.push(Series::new(
            label.clone(),
            s.iter().map(|(e, m, ..)| (*e, 100.0 * m)).collect(),
            c,
        ));
        if !quadratic {
            let tb: Vec<(f64, f64)> = band(curves, CurveColumn::TrainReturn)
                .iter()
                .map(|(e, m, ..)| (*e, *m))
                .collect();
            train.series.push(Series::new(label, smooth(&tb, 10), c));
        }
    }
    let panels: Vec<Panel> = [exp, quad, success, train]
        .into_iter()
        .filter(|p| !p.series.is_empty())
        .collect();
    Figure::new(title, "episode", panels).draw(path)
}

/// Figs 1 and 2 from the curves of a results folder (presets without runs
/// are left out; a figure without any is not drawn).
pub fn learning_curve_figures(
    idx: &ResultsIndex,
    figdir: &Path,
) -> Result<Vec<PathBuf>, EvalError> {
    let mut out = Vec::new();
    for (file, title, presets) in [
        (
            "fig01_learning_curves.png",
            "Fig 1: learning curves, RS-DDPG against DDPG and TD3",
            &FIG1_PRESETS,
        ),
        (
            "fig02_ablations.png",
            "Fig 2: learning curves, RS-DDPG against its ablations",
            &FIG2_PRESETS,
        ),
    ] {
        let groups: Vec<(&str, Vec<Curve>)> = presets
            .iter()
            .map(|p| {
                (
                    *p,
                    idx.preset(p)
                        .iter()
                        .filter_map(|r| r.curve.clone())
                        .collect::<Vec<_>>(),
                )
            })
            .filter(|(_, c)| !c.is_empty())
            .collect();
        if groups.is_empty() {
            continue;
        }
        let p = figdir.join(file);
        fig_learning_curves(&p, title, &groups)?;
        out.push(p);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rsddpg_eval::plot::testing::{is_png, out_dir};

    #[test]
    fn learning_curves_render_and_the_reward_is_the_runs() {
        let (_keep, dir) = out_dir();
        let curve = |scale: f64, neg: bool| {
            let mut c = Curve::default();
            for e in 0..30 {
                let v = scale * (1.0 - (-(e as f64) / 10.0).exp());
                c.episode.push(e as f64);
                c.train_return
                    .push(Some(if neg { -1e4 / (1.0 + v) } else { v }));
                c.lambda.push(Some(0.5));
                let ev = e % 10 == 9;
                c.eval_return
                    .push(ev.then_some(if neg { -1e5 / (1.0 + v) } else { v }));
                c.eval_success.push(ev.then_some(v / scale));
                c.eval_settling_time.push(ev.then_some(1.0));
            }
            c.reward = Some(if neg {
                Reward::Quadratic
            } else {
                Reward::Exponential
            });
            c
        };
        let p = dir.join("curves.png");
        fig_learning_curves(
            &p,
            "Fig 1",
            &[
                ("rs-ddpg", vec![curve(1800.0, false), curve(1900.0, false)]),
                ("ddpg", vec![curve(10.0, true), curve(20.0, true)]),
            ],
        )
        .unwrap();
        assert!(is_png(&p));
        // The reward is the run's (its config.json), not its preset's name;
        // without one, the sign of the returns tells.
        let mut renamed = curve(1800.0, false);
        assert!(!quadratic_reward(std::slice::from_ref(&renamed)));
        renamed.reward = Some(Reward::Quadratic);
        assert!(quadratic_reward(&[renamed]));
        let mut bare = curve(10.0, true);
        bare.reward = None;
        assert!(quadratic_reward(&[bare]));
    }
}
