//! The paper's figures as PNG, drawn with plotters.
//!
//! Text is drawn with DejaVu Sans, vendored in `eval/assets/` (with its
//! license) and compiled into the binary, registered with plotters' ab_glyph
//! backend as the "sans-serif" family: no system font lookup, so the figures
//! render the same on a machine without any fonts.
//!
//! The building blocks are [`Figure`] (panels stacked vertically, sharing
//! the x axis label), [`Panel`] (lines, min–max bands, reference lines,
//! optionally a log y axis) and [`heatmaps`]; the `fig_*` functions make
//! the paper's figures from traces and curves.

use std::path::Path;
use std::sync::Once;

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

use crate::curves::{band, smooth, Curve, CurveColumn, Reward};
use crate::runner::Trace;
use crate::EvalError;

const FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const FONT: &str = "sans-serif";
const DEG: f64 = 180.0 / std::f64::consts::PI;

/// A qualitative palette (Tableau 10), for series in a fixed order.
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The i-th palette colour (wrapping).
pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Registers the vendored font (once per process).
pub fn init_font() -> Result<(), EvalError> {
    static ONCE: Once = Once::new();
    let mut ok = true;
    ONCE.call_once(|| {
        ok = plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
            && plotters::style::register_font(FONT, FontStyle::Bold, FONT_BYTES).is_ok();
    });
    if ok {
        Ok(())
    } else {
        Err(EvalError::Invalid(
            "the vendored font DejaVuSans.ttf does not load".into(),
        ))
    }
}

/// A line.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text (None: not in the legend).
    pub label: Option<String>,
    /// (x, y) points; non-finite ones are skipped.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Opacity in [0, 1].
    pub alpha: f64,
    /// Stroke width, px.
    pub width: u32,
}

impl Series {
    /// An opaque 2 px line in the legend.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self {
            label: Some(label.into()),
            points,
            color,
            alpha: 1.0,
            width: 2,
        }
    }
}

/// A shaded band between a lower and an upper curve.
#[derive(Debug, Clone)]
pub struct Band {
    /// (x, lower, upper) points.
    pub points: Vec<(f64, f64, f64)>,
    /// Colour (drawn at 20 % opacity).
    pub color: RGBColor,
}

/// One chart of a figure.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Caption above the chart.
    pub title: String,
    /// Y axis description, with its unit.
    pub y_label: String,
    /// Lines.
    pub series: Vec<Series>,
    /// Bands (drawn below the lines).
    pub bands: Vec<Band>,
    /// Dashed horizontal reference lines (y, legend text).
    pub hlines: Vec<(f64, String)>,
    /// Dashed vertical reference lines (x, legend text).
    pub vlines: Vec<(f64, String)>,
    /// Log-scale y axis (values ≤ 0 are clipped to the smallest positive).
    pub log_y: bool,
    /// Fixed y range instead of the data's.
    pub y_range: Option<(f64, f64)>,
    /// Where the legend goes (None: upper right).
    pub legend: Option<SeriesLabelPosition>,
}

/// Panels stacked vertically.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Title on top.
    pub title: String,
    /// X axis description, with its unit (shared by every panel).
    pub x_label: String,
    /// The panels, top first.
    pub panels: Vec<Panel>,
    /// Width in px.
    pub width: u32,
    /// Height per panel in px.
    pub panel_height: u32,
}

impl Figure {
    /// A figure 1000 px wide with 300 px per panel.
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, panels: Vec<Panel>) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            panels,
            width: 1000,
            panel_height: 300,
        }
    }

    /// Draws the figure into a PNG file.
    pub fn draw(&self, path: &Path) -> Result<(), EvalError> {
        init_font()?;
        ensure_parent(path)?;
        let pe = |e: String| EvalError::Plot {
            path: path.to_owned(),
            reason: e,
        };
        let n = self.panels.len().max(1);
        let height = 50 + self.panel_height * n as u32;
        let root = BitMapBackend::new(path, (self.width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| pe(e.to_string()))?;
        let root = root
            .titled(&self.title, (FONT, 24).into_font().style(FontStyle::Bold))
            .map_err(|e| pe(e.to_string()))?;
        let areas = root.split_evenly((n, 1));
        let (x0, x1) = x_extent(&self.panels);
        for (area, panel) in areas.iter().zip(&self.panels) {
            let r = if panel.log_y {
                let (lo, hi) = panel.y_range.unwrap_or_else(|| y_extent_log(panel));
                draw_panel(area, panel, &self.x_label, x0..x1, (lo..hi).log_scale())
            } else {
                let (lo, hi) = panel.y_range.unwrap_or_else(|| y_extent(panel));
                draw_panel(area, panel, &self.x_label, x0..x1, lo..hi)
            };
            r.map_err(pe)?;
        }
        root.present().map_err(|e| pe(e.to_string()))
    }
}

fn ensure_parent(path: &Path) -> Result<(), EvalError> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(EvalError::io(dir))?;
        }
    }
    Ok(())
}

fn finite_points(p: &[(f64, f64)]) -> impl Iterator<Item = (f64, f64)> + '_ {
    p.iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
}

fn x_extent(panels: &[Panel]) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for p in panels {
        for s in &p.series {
            for (x, _) in finite_points(&s.points) {
                lo = lo.min(x);
                hi = hi.max(x);
            }
        }
        for b in &p.bands {
            for (x, ..) in &b.points {
                lo = lo.min(*x);
                hi = hi.max(*x);
            }
        }
    }
    pad_range(lo, hi, 0.0)
}

fn pad_range(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 {
        let d = lo.abs().max(1.0) * 0.05;
        return (lo - d, hi + d);
    }
    let d = (hi - lo) * frac;
    (lo - d, hi + d)
}

fn y_values(panel: &Panel) -> Vec<f64> {
    let mut v: Vec<f64> = panel
        .series
        .iter()
        .flat_map(|s| finite_points(&s.points).map(|p| p.1))
        .collect();
    for b in &panel.bands {
        v.extend(
            b.points
                .iter()
                .flat_map(|p| [p.1, p.2])
                .filter(|y| y.is_finite()),
        );
    }
    v.extend(panel.hlines.iter().map(|h| h.0));
    v
}

fn y_extent(panel: &Panel) -> (f64, f64) {
    let v = y_values(panel);
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    pad_range(lo, hi, 0.05)
}

fn y_extent_log(panel: &Panel) -> (f64, f64) {
    let v: Vec<f64> = y_values(panel).into_iter().filter(|y| *y > 0.0).collect();
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !(lo.is_finite() && hi.is_finite()) {
        return (1e-3, 1.0);
    }
    let lo = 10f64.powf(lo.log10().floor());
    let hi = 10f64.powf(hi.log10().ceil()).max(lo * 10.0);
    (lo, hi)
}

fn fmt_tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.0e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else {
        // Shortest of a few fixed precisions that is exact enough.
        (0..=4)
            .map(|d| format!("{v:.d$}"))
            .find(|s| (s.parse::<f64>().unwrap_or(f64::NAN) - v).abs() <= 1e-9 * a.max(1.0))
            .unwrap_or_else(|| format!("{v:.3}"))
    }
}

fn draw_panel<DB, Y>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    panel: &Panel,
    x_label: &str,
    x: std::ops::Range<f64>,
    y: Y,
) -> Result<(), String>
where
    DB: DrawingBackend,
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, 18))
        .margin(10)
        .margin_right(25)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(x.clone(), y)
        .map_err(e)?;
    let (ylo, yhi) = {
        let r = chart.plotting_area().get_y_range();
        (r.start, r.end)
    };
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(&panel.y_label)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .x_label_formatter(&|v| fmt_tick(*v))
        .y_label_formatter(&|v| fmt_tick(*v))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(205, 205, 205))
        .draw()
        .map_err(e)?;
    let clip = |v: f64| v.clamp(ylo, yhi);
    for b in &panel.bands {
        let mut pts: Vec<(f64, f64)> = b.points.iter().map(|p| (p.0, clip(p.2))).collect();
        pts.extend(b.points.iter().rev().map(|p| (p.0, clip(p.1))));
        pts.retain(|p| p.0.is_finite() && p.1.is_finite());
        chart
            .draw_series(std::iter::once(Polygon::new(
                pts,
                b.color.mix(0.2).filled(),
            )))
            .map_err(e)?;
    }
    let mut legend = false;
    for s in &panel.series {
        let style = s.color.mix(s.alpha).stroke_width(s.width);
        let pts: Vec<(f64, f64)> = finite_points(&s.points)
            .map(|(x, y)| (x, clip(y)))
            .collect();
        let drawn = chart.draw_series(LineSeries::new(pts, style)).map_err(e)?;
        if let Some(l) = &s.label {
            legend = true;
            let c = s.color;
            drawn.label(l.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(3))
            });
        }
    }
    for (i, (yv, label)) in panel.hlines.iter().enumerate() {
        if *yv < ylo || *yv > yhi {
            continue;
        }
        let c = [BLACK, RGBColor(120, 120, 120), RED][i % 3];
        let seg = dashes((x.start, *yv), (x.end, *yv), 60);
        chart
            .draw_series(
                seg.into_iter()
                    .map(move |s| PathElement::new(s, c.stroke_width(1))),
            )
            .map_err(e)?
            .label(label.clone())
            .legend(move |(x, y)| {
                PathElement::new(
                    vec![(x, y), (x + 8, y), (x + 14, y), (x + 22, y)],
                    c.stroke_width(1),
                )
            });
        legend = true;
    }
    for (xv, label) in &panel.vlines {
        let seg = dashes_v(*xv, ylo, yhi, 30);
        chart
            .draw_series(
                seg.into_iter()
                    .map(|s| PathElement::new(s, BLACK.stroke_width(1))),
            )
            .map_err(e)?
            .label(label.clone())
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], BLACK.stroke_width(1)));
        legend = true;
    }
    if legend {
        chart
            .configure_series_labels()
            .position(
                panel
                    .legend
                    .clone()
                    .unwrap_or(SeriesLabelPosition::UpperRight),
            )
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FONT, 14))
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// A horizontal dashed line as `n` segments.
fn dashes(a: (f64, f64), b: (f64, f64), n: usize) -> Vec<Vec<(f64, f64)>> {
    (0..n)
        .map(|k| {
            let f0 = k as f64 / n as f64;
            let f1 = (k as f64 + 0.55) / n as f64;
            vec![(a.0 + (b.0 - a.0) * f0, a.1), (a.0 + (b.0 - a.0) * f1, b.1)]
        })
        .collect()
}

/// A vertical dashed line from `lo` to `hi`: evenly spaced in the data on a
/// linear axis (on a log axis the dashes just get uneven).
fn dashes_v(x: f64, lo: f64, hi: f64, n: usize) -> Vec<Vec<(f64, f64)>> {
    (0..n)
        .map(|k| {
            let f0 = k as f64 / n as f64;
            let f1 = (k as f64 + 0.55) / n as f64;
            vec![(x, lo + (hi - lo) * f0), (x, lo + (hi - lo) * f1)]
        })
        .collect()
}

/// What the three panels of a trace figure show.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TraceKind {
    /// φ, θ, ψ in degrees.
    Angles,
    /// p, q, r in deg/s.
    Rates,
    /// τx, τy, τz in N·m.
    Torques,
    /// u_x, u_y, u_z (dimensionless).
    Commands,
}

/// Three panels (one per axis) of one quantity, one line per labelled
/// trace, with an optional dashed marker at time `vline` (e.g. an onset).
pub fn fig_traces(
    path: &Path,
    title: &str,
    kind: TraceKind,
    traces: &[(&str, &Trace)],
    vline: Option<(f64, &str)>,
) -> Result<(), EvalError> {
    let (names, unit): ([&str; 3], &str) = match kind {
        TraceKind::Angles => (["roll φ", "pitch θ", "yaw ψ"], "deg"),
        TraceKind::Rates => (["roll rate p", "pitch rate q", "yaw rate r"], "deg/s"),
        TraceKind::Torques => (["torque τx", "torque τy", "torque τz"], "N·m"),
        TraceKind::Commands => (
            ["command u_x", "command u_y", "command u_z"],
            "1 (full authority)",
        ),
    };
    let panels = (0..3)
        .map(|i| Panel {
            title: names[i].to_string(),
            y_label: format!("{} [{unit}]", names[i].split(' ').next_back().unwrap_or("")),
            series: traces
                .iter()
                .enumerate()
                .map(|(j, (label, tr))| Series::new(*label, trace_channel(tr, kind, i), color(j)))
                .collect(),
            vlines: vline.map(|(x, l)| (x, l.to_owned())).into_iter().collect(),
            ..Panel::default()
        })
        .collect();
    Figure::new(title, "time t [s]", panels).draw(path)
}

/// One channel of a trace as (t, value) in the figure's units.
pub fn trace_channel(tr: &Trace, kind: TraceKind, i: usize) -> Vec<(f64, f64)> {
    match kind {
        TraceKind::Angles => {
            tr.t.iter()
                .zip(&tr.obs)
                .map(|(t, o)| (*t, o[i] * DEG))
                .collect()
        }
        TraceKind::Rates => {
            tr.t.iter()
                .zip(&tr.obs)
                .map(|(t, o)| (*t, o[i + 3] * DEG))
                .collect()
        }
        TraceKind::Torques => tr.t.iter().zip(&tr.tau).map(|(t, v)| (*t, v[i])).collect(),
        TraceKind::Commands => tr.t.iter().zip(&tr.u).map(|(t, v)| (*t, v[i])).collect(),
    }
}

/// ‖η(t)‖ in degrees (floored at 1e-4° so it fits a log axis).
pub fn eta_norm_deg(tr: &Trace) -> Vec<(f64, f64)> {
    tr.t.iter()
        .zip(&tr.obs)
        .map(|(t, o)| {
            (
                *t,
                ((o[0] * o[0] + o[1] * o[1] + o[2] * o[2]).sqrt() * DEG).max(1e-4),
            )
        })
        .collect()
}

/// The Monte Carlo overlay (Fig 6): ‖η(t)‖ of every run on a log axis, one
/// panel per controller, with the 0.5° and 2° floors.
pub fn fig_monte_carlo(
    path: &Path,
    title: &str,
    groups: &[(&str, Vec<&Trace>)],
) -> Result<(), EvalError> {
    let panels = groups
        .iter()
        .enumerate()
        .map(|(j, (label, traces))| Panel {
            title: format!("{label}: {} runs", traces.len()),
            y_label: "attitude error ‖η‖ [deg]".into(),
            series: traces
                .iter()
                .map(|tr| Series {
                    label: None,
                    points: eta_norm_deg(tr),
                    color: color(j),
                    alpha: 0.35,
                    width: 1,
                })
                .collect(),
            hlines: vec![(0.5, "0.5° floor".into()), (2.0, "2° floor".into())],
            log_y: true,
            y_range: Some((1e-3, 100.0)),
            ..Panel::default()
        })
        .collect();
    Figure::new(title, "time t [s]", panels).draw(path)
}

/// ‖η(t)‖ on a log axis, one panel per group (controller), one labelled
/// line per case (the inertia figures).
pub fn fig_norm_panels(
    path: &Path,
    title: &str,
    groups: &[(&str, Vec<(String, &Trace)>)],
) -> Result<(), EvalError> {
    let panels = groups
        .iter()
        .map(|(g, cases)| Panel {
            title: g.to_string(),
            y_label: "‖η‖ [deg]".into(),
            series: cases
                .iter()
                .enumerate()
                .map(|(j, (l, tr))| Series::new(l.clone(), eta_norm_deg(tr), color(j)))
                .collect(),
            hlines: vec![(0.5, "0.5° floor".into()), (2.0, "2° floor".into())],
            log_y: true,
            y_range: Some((1e-3, 100.0)),
            ..Panel::default()
        })
        .collect();
    let mut fig = Figure::new(title, "time t [s]", panels);
    fig.panel_height = 360;
    fig.draw(path)
}

/// ‖η(t)‖ of labelled traces, linear and log (a quick overview figure).
pub fn fig_error_norms(
    path: &Path,
    title: &str,
    traces: &[(&str, &Trace)],
    vline: Option<(f64, &str)>,
) -> Result<(), EvalError> {
    let series = traces
        .iter()
        .enumerate()
        .map(|(j, (l, tr))| Series::new(*l, eta_norm_deg(tr), color(j)))
        .collect();
    let mut panel = Panel {
        title: "attitude error norm".into(),
        y_label: "‖η‖ [deg]".into(),
        series,
        hlines: vec![(0.5, "0.5° floor".into()), (2.0, "2° floor".into())],
        log_y: true,
        y_range: Some((1e-3, 100.0)),
        ..Panel::default()
    };
    let mut lin = Panel {
        title: "attitude error norm (linear)".into(),
        y_label: "‖η‖ [deg]".into(),
        series: panel.series.clone(),
        ..Panel::default()
    };
    if let Some((x, l)) = vline {
        panel.vlines.push((x, l.to_owned()));
        lin.vlines.push((x, l.to_owned()));
    }
    Figure::new(title, "time t [s]", vec![lin, panel]).draw(path)
}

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
        title: "evaluation return, exponential reward (max 2000)".into(),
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

/// A grid of values over (x, y) labels; `None` cells are drawn grey.
#[derive(Debug, Clone)]
pub struct Heatmap {
    /// Caption.
    pub title: String,
    /// Column labels (x axis), left to right.
    pub x_labels: Vec<String>,
    /// Row labels (y axis), bottom to top.
    pub y_labels: Vec<String>,
    /// X axis description.
    pub x_desc: String,
    /// Y axis description.
    pub y_desc: String,
    /// `values[row][col]`.
    pub values: Vec<Vec<Option<f64>>>,
    /// Colour scale range (low, high).
    pub range: (f64, f64),
    /// True: high values are good (green); false: low values are good.
    pub high_is_good: bool,
    /// Cell text.
    pub format: fn(Option<f64>) -> String,
}

fn ramp(f: f64) -> RGBColor {
    // red → yellow → green
    let f = f.clamp(0.0, 1.0);
    let (r, g) = if f < 0.5 {
        (1.0, 2.0 * f)
    } else {
        (2.0 * (1.0 - f), 1.0)
    };
    RGBColor((60.0 + 190.0 * r) as u8, (60.0 + 170.0 * g) as u8, 70)
}

/// Draws heatmaps side by side into one PNG.
pub fn heatmaps(path: &Path, title: &str, maps: &[Heatmap]) -> Result<(), EvalError> {
    init_font()?;
    ensure_parent(path)?;
    let pe = |e: String| EvalError::Plot {
        path: path.to_owned(),
        reason: e,
    };
    let n = maps.len().max(1);
    let root = BitMapBackend::new(path, (620 * n as u32, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| pe(e.to_string()))?;
    let root = root
        .titled(title, (FONT, 22).into_font().style(FontStyle::Bold))
        .map_err(|e| pe(e.to_string()))?;
    for (area, m) in root.split_evenly((1, n)).iter().zip(maps) {
        let (nx, ny) = (m.x_labels.len(), m.y_labels.len());
        let mut chart = ChartBuilder::on(area)
            .caption(&m.title, (FONT, 18))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..nx as f64, 0.0..ny as f64)
            .map_err(|e| pe(e.to_string()))?;
        let xl = m.x_labels.clone();
        let yl = m.y_labels.clone();
        let xf = move |v: &f64| {
            let i = (*v - 0.5).round();
            if (v - 0.5 - i).abs() < 1e-6 && i >= 0.0 {
                xl.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        let yf = move |v: &f64| {
            let i = (*v - 0.5).round();
            if (v - 0.5 - i).abs() < 1e-6 && i >= 0.0 {
                yl.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(2 * nx + 1)
            .y_labels(2 * ny + 1)
            .x_label_formatter(&xf)
            .y_label_formatter(&yf)
            .x_desc(&m.x_desc)
            .y_desc(&m.y_desc)
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .draw()
            .map_err(|e| pe(e.to_string()))?;
        let (lo, hi) = m.range;
        for (r, row) in m.values.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                let fill = match v {
                    Some(v) if v.is_finite() => {
                        let f = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
                        ramp(if m.high_is_good { f } else { 1.0 - f })
                    }
                    _ => RGBColor(170, 170, 170),
                };
                let (x, y) = (c as f64, r as f64);
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x, y), (x + 1.0, y + 1.0)],
                        fill.filled(),
                    )))
                    .map_err(|e| pe(e.to_string()))?;
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x, y), (x + 1.0, y + 1.0)],
                        WHITE.stroke_width(2),
                    )))
                    .map_err(|e| pe(e.to_string()))?;
                let style = TextStyle::from((FONT, 15).into_font()).color(&BLACK).pos(
                    plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Center,
                        plotters::style::text_anchor::VPos::Center,
                    ),
                );
                chart
                    .draw_series(std::iter::once(Text::new(
                        (m.format)(*v),
                        (x + 0.5, y + 0.5),
                        style,
                    )))
                    .map_err(|e| pe(e.to_string()))?;
            }
        }
    }
    root.present().map_err(|e| pe(e.to_string()))
}

/// A histogram of settling times per controller (never-settled runs in
/// the last bin, labelled in the legend).
pub fn fig_settling_histogram(
    path: &Path,
    title: &str,
    groups: &[(&str, Vec<Option<f64>>)],
) -> Result<(), EvalError> {
    let bin = 0.05;
    let t_max = 3.5;
    let nb = (t_max / bin) as usize;
    let series = groups
        .iter()
        .enumerate()
        .map(|(j, (label, ts))| {
            let mut counts = vec![0usize; nb];
            let mut never = 0;
            for t in ts {
                match t {
                    Some(t) if *t < t_max => counts[((t / bin) as usize).min(nb - 1)] += 1,
                    _ => never += 1,
                }
            }
            let n = ts.len().max(1) as f64;
            // A step outline of the histogram, in % of runs.
            let mut pts = vec![(0.0, 0.0)];
            for (k, c) in counts.iter().enumerate() {
                let y = 100.0 * *c as f64 / n;
                pts.push((k as f64 * bin, y));
                pts.push(((k + 1) as f64 * bin, y));
            }
            pts.push((t_max, 0.0));
            Series::new(
                format!(
                    "{label} ({never} of {} beyond {t_max} s or never)",
                    ts.len()
                ),
                pts,
                color(j),
            )
        })
        .collect();
    let panel = Panel {
        title: format!("settling time distribution ({bin} s bins)"),
        y_label: "runs [%]".into(),
        series,
        vlines: vec![(3.0, "success limit 3 s".into())],
        ..Panel::default()
    };
    let mut fig = Figure::new(title, "settling time t_s [s] (0.5° floor)", vec![panel]);
    fig.panel_height = 420;
    fig.draw(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace(k: f64) -> Trace {
        let t: Vec<f64> = (0..=500).map(|i| i as f64 * 0.01).collect();
        let obs = t
            .iter()
            .map(|tk| {
                let d = (-k * tk).exp();
                [
                    0.5 * d,
                    -0.3 * d * (3.0 * tk).cos(),
                    0.7 * d,
                    -k * 0.5 * d,
                    0.1,
                    0.0,
                ]
            })
            .collect();
        let u = t[..500]
            .iter()
            .map(|tk| [-(tk * 2.0).cos(), 0.2, 0.0])
            .collect();
        let tau = t[..500]
            .iter()
            .map(|tk| [0.2 * (tk * 2.0).sin(), 0.0, -0.05])
            .collect();
        Trace { t, obs, u, tau }
    }

    /// A temp folder, or RSDDPG_TEST_PLOT_DIR to keep the PNGs for a look.
    fn out_dir() -> (Option<tempfile::TempDir>, std::path::PathBuf) {
        match std::env::var_os("RSDDPG_TEST_PLOT_DIR") {
            Some(d) => (None, d.into()),
            None => {
                let t = tempfile::tempdir().unwrap();
                let p = t.path().to_owned();
                (Some(t), p)
            }
        }
    }

    fn is_png(p: &Path) -> bool {
        let b = std::fs::read(p).unwrap();
        b.len() > 1000 && b[..8] == [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a]
    }

    #[test]
    fn figures_render_to_png() {
        let (_keep, dir) = out_dir();
        let (a, b) = (trace(3.0), trace(5.0));
        let p = dir.join("angles.png");
        fig_traces(
            &p,
            "Nominal: angles",
            TraceKind::Angles,
            &[("pd", &a), ("cascade", &b)],
            Some((1.0, "onset")),
        )
        .unwrap();
        assert!(is_png(&p));
        let p = dir.join("tau.png");
        fig_traces(
            &p,
            "Nominal: torques",
            TraceKind::Torques,
            &[("pd", &a)],
            None,
        )
        .unwrap();
        let p = dir.join("cases.png");
        fig_norm_panels(
            &p,
            "Inertia",
            &[("pd", vec![("x2".into(), &a), ("x3".into(), &b)])],
        )
        .unwrap();
        assert!(is_png(&p));
        assert!(is_png(&p));
        let p = dir.join("mc.png");
        fig_monte_carlo(
            &p,
            "Monte Carlo",
            &[("pd", vec![&a, &b]), ("cascade", vec![&b])],
        )
        .unwrap();
        assert!(is_png(&p));
        let p = dir.join("norms.png");
        fig_error_norms(
            &p,
            "Inertia",
            &[("x1", &a), ("x2", &b)],
            Some((2.0, "onset")),
        )
        .unwrap();
        assert!(is_png(&p));
        let p = dir.join("hist.png");
        fig_settling_histogram(&p, "t_s", &[("pd", vec![Some(0.8), Some(0.9), None])]).unwrap();
        assert!(is_png(&p));
    }

    #[test]
    fn learning_curves_and_heatmaps_render() {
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
        let p = dir.join("heat.png");
        let m = Heatmap {
            title: "success".into(),
            x_labels: vec!["0.5".into(), "1".into()],
            y_labels: vec!["1".into(), "2".into(), "3".into()],
            x_desc: "Izz scale".into(),
            y_desc: "Ixx = Iyy scale".into(),
            values: vec![
                vec![Some(1.0), Some(0.5)],
                vec![Some(0.0), None],
                vec![Some(1.0), Some(1.0)],
            ],
            range: (0.0, 1.0),
            high_is_good: true,
            format: |v| v.map_or("—".into(), |v| format!("{:.0}%", 100.0 * v)),
        };
        heatmaps(&p, "Sweep", &[m.clone(), m]).unwrap();
        assert!(is_png(&p));
    }

    #[test]
    fn ticks_are_short() {
        assert_eq!(fmt_tick(0.5), "0.5");
        assert_eq!(fmt_tick(2.0), "2");
        assert_eq!(fmt_tick(1500.0), "1500");
        assert_eq!(fmt_tick(1e-4), "1e-4");
        assert_eq!(fmt_tick(0.25), "0.25");
    }
}
