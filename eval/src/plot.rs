//! The figure building blocks, drawn as PNG with plotters (a plant's
//! figures are drawn with them in that plant's crate).
//!
//! Text is drawn with DejaVu Sans, vendored in `eval/assets/` (with its
//! license) and compiled into the binary, registered with plotters' ab_glyph
//! backend as the "sans-serif" family: no system font lookup, so the figures
//! render the same on a machine without any fonts.
//!
//! The building blocks are [`Figure`] (panels stacked vertically, sharing
//! the x axis label), [`Panel`] (lines, min–max bands, reference lines,
//! optionally a log y axis), [`heatmaps`] and [`study_figure`] (a study's
//! success and settling time, one point per seed).

use std::path::Path;
use std::sync::Once;

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

use crate::EvalError;

const FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const FONT: &str = "sans-serif";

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

/// Re-encodes the PNG file at `path` in place at the best compression with
/// adaptive filtering (the pixels unchanged): plotters' bitmap encoder
/// writes fast-compressed files about 3× larger. Every figure writer calls
/// it after `present()`.
pub fn compress_png(path: &Path) -> Result<(), EvalError> {
    use std::io::{BufReader, BufWriter};
    let pe = |e: String| EvalError::Plot {
        path: path.to_owned(),
        reason: format!("re-encoding the PNG: {e}"),
    };
    let file = std::fs::File::open(path).map_err(|e| pe(e.to_string()))?;
    let mut reader = png::Decoder::new(BufReader::new(file))
        .read_info()
        .map_err(|e| pe(e.to_string()))?;
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).map_err(|e| pe(e.to_string()))?;
    let tmp = path.with_extension("png.tmp");
    {
        let out = std::fs::File::create(&tmp).map_err(|e| pe(e.to_string()))?;
        let mut enc = png::Encoder::new(BufWriter::new(out), info.width, info.height);
        enc.set_color(info.color_type);
        enc.set_depth(info.bit_depth);
        enc.set_compression(png::Compression::Best);
        enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        let mut w = enc.write_header().map_err(|e| pe(e.to_string()))?;
        w.write_image_data(&buf[..info.buffer_size()])
            .map_err(|e| pe(e.to_string()))?;
        w.finish().map_err(|e| pe(e.to_string()))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| pe(e.to_string()))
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
        root.present().map_err(|e| pe(e.to_string()))?;
        drop(root);
        compress_png(path)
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
    root.present().map_err(|e| pe(e.to_string()))?;
    compress_png(path)
}

#[cfg(any(test, feature = "testenv"))]
pub mod testing {
    //! Shared by the figure tests (this crate's, and with the `testenv`
    //! feature other crates').
    use std::path::Path;

    /// A temp folder, or RSDDPG_TEST_PLOT_DIR to keep the PNGs for a look.
    pub fn out_dir() -> (Option<tempfile::TempDir>, std::path::PathBuf) {
        match std::env::var_os("RSDDPG_TEST_PLOT_DIR") {
            Some(d) => (None, d.into()),
            None => {
                let t = tempfile::tempdir().unwrap();
                let p = t.path().to_owned();
                (Some(t), p)
            }
        }
    }

    /// Whether `p` is a PNG file of some size.
    pub fn is_png(p: &Path) -> bool {
        let b = std::fs::read(p).unwrap();
        b.len() > 1000 && b[..8] == [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a]
    }
}

/// A chart on a bitmap with f64 axes.
type StudyPanel<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// What drawing on a bitmap fails with.
type PanelError<'b> = DrawingAreaErrorKind<<BitMapBackend<'b> as DrawingBackend>::ErrorType>;

/// A panel of the study figure: `variants.0` variants on x (labelled by
/// `variants.1`), 0..`ymax` on y.
fn study_panel<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>,
    caption: &str,
    variants: (usize, &dyn Fn(&f64) -> String),
    ymax: f64,
    y_desc: &str,
) -> Result<StudyPanel<'a, 'b>, PanelError<'b>> {
    let (n, label) = variants;
    let mut c = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .caption(caption, (FONT, 16))
        .build_cartesian_2d(-0.6f64..(n as f64 - 0.4), 0f64..ymax)?;
    c.configure_mesh()
        .x_labels(n + 1)
        .x_label_formatter(label)
        .disable_x_mesh()
        .y_desc(y_desc)
        .label_style((FONT, 13))
        .draw()?;
    Ok(c)
}

/// The captions and time scale of the study figure.
pub struct StudyLook<'a> {
    /// The success panel's caption.
    pub success: &'a str,
    /// The settling panel's caption.
    pub settling: &'a str,
    /// The settling axis reaches at least this, s (the success time).
    pub t_min: f64,
}

/// A point of the study figure: (success, second success (a hollow
/// circle), median t_s) of one run.
pub type StudyPoint = (f64, Option<f64>, Option<f64>);

/// Two panels: Monte Carlo success (filled; a second success, e.g. the 2°
/// floor, hollow) and median t_s (a cross at the top: never settled), one
/// point per seed, variants on x; `refs` (name, success, median t_s): a
/// horizontal line each across both panels (the baselines).
///
/// `points` are (variant index into `variants`, the run's point or none
/// while it is unfinished), each variant's runs in seed order: they spread
/// across its slot in that order.
pub fn study_figure(
    path: &Path,
    title: &str,
    variants: &[String],
    points: &[(usize, Option<StudyPoint>)],
    look: &StudyLook<'_>,
    refs: &[(String, StudyPoint)],
) -> Result<(), EvalError> {
    init_font()?;
    let n = variants.len().max(1);
    let width = (220 * n as u32).clamp(700, 1800);
    let root = BitMapBackend::new(path, (width, 760)).into_drawing_area();
    let pe = |e: String| EvalError::Plot {
        path: path.to_owned(),
        reason: e,
    };
    root.fill(&WHITE).map_err(|e| pe(e.to_string()))?;
    let root = root
        .titled(title, (FONT, 22))
        .map_err(|e| pe(e.to_string()))?;
    let panels = root.split_evenly((2, 1));
    // The x of point i: its variant's slot, spread by its rank there.
    let x_of = |i: usize| {
        let vi = points[i].0;
        let k = points[..i].iter().filter(|p| p.0 == vi).count();
        let m = points.iter().filter(|p| p.0 == vi).count().max(1);
        vi as f64
            + if m > 1 {
                -0.25 + 0.5 * k as f64 / (m - 1) as f64
            } else {
                0.0
            }
    };
    let label = |x: &f64| {
        let i = x.round();
        if (x - i).abs() < 1e-9 && i >= 0.0 {
            variants.get(i as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    let variant_color = |i: usize| color(points[i].0);
    let finished = || {
        points
            .iter()
            .enumerate()
            .filter_map(|(i, (_, p))| Some((i, (*p)?)))
    };
    let (xlo, xhi) = (-0.6f64, n as f64 - 0.4);
    let ref_color = |i: usize| [BLACK, RGBColor(120, 120, 120), RED][i % 3];
    let mut c = study_panel(&panels[0], look.success, (n, &label), 105.0, "success, %")
        .map_err(|e| pe(e.to_string()))?;
    for (e, (ok, ok2, _)) in finished() {
        let (col, x) = (variant_color(e), x_of(e));
        c.draw_series([Circle::new((x, 100.0 * ok), 6, col.filled())])
            .map_err(|e| pe(e.to_string()))?;
        if let Some(ok2) = ok2 {
            c.draw_series([Circle::new((x, 100.0 * ok2), 6, col.stroke_width(2))])
                .map_err(|e| pe(e.to_string()))?;
        }
    }
    for (i, (name, (ok, _, _))) in refs.iter().enumerate() {
        let col = ref_color(i);
        c.draw_series([PathElement::new(
            vec![(xlo, 100.0 * ok), (xhi, 100.0 * ok)],
            col.stroke_width(1),
        )])
        .map_err(|e| pe(e.to_string()))?
        .label(name.clone())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], col.stroke_width(1)));
    }
    if !refs.is_empty() {
        c.configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FONT, 13))
            .draw()
            .map_err(|e| pe(e.to_string()))?;
    }
    let tmax = finished()
        .filter_map(|(_, (_, _, t))| t)
        .chain(refs.iter().filter_map(|(_, (_, _, t))| *t))
        .filter(|t| t.is_finite())
        .fold(look.t_min, f64::max)
        * 1.15;
    let mut c = study_panel(
        &panels[1],
        look.settling,
        (n, &label),
        tmax,
        "median t_s, s",
    )
    .map_err(|e| pe(e.to_string()))?;
    for (e, (_, _, t)) in finished() {
        let (col, x) = (variant_color(e), x_of(e));
        match t.filter(|t| t.is_finite()) {
            Some(t) => c
                .draw_series([Circle::new((x, t), 6, col.filled())])
                .map(|_| ()),
            None => c
                .draw_series([Cross::new((x, tmax * 0.97), 7, col.stroke_width(2))])
                .map(|_| ()),
        }
        .map_err(|e| pe(e.to_string()))?;
    }
    for (i, (_, (_, _, t))) in refs.iter().enumerate() {
        if let Some(t) = t.filter(|t| t.is_finite()) {
            c.draw_series([PathElement::new(
                vec![(xlo, t), (xhi, t)],
                ref_color(i).stroke_width(1),
            )])
            .map_err(|e| pe(e.to_string()))?;
        }
    }
    root.present().map_err(|e| pe(e.to_string()))?;
    compress_png(path)
}

#[cfg(test)]
mod tests {
    use super::testing::{is_png, out_dir};
    use super::*;

    #[test]
    fn heatmaps_render() {
        let (_keep, dir) = out_dir();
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

    /// The decoded pixels of a PNG file (8-bit RGB as plotters writes it).
    fn pixels(path: &Path) -> (u32, u32, Vec<u8>) {
        let f = std::fs::File::open(path).unwrap();
        let mut r = png::Decoder::new(std::io::BufReader::new(f))
            .read_info()
            .unwrap();
        let mut buf = vec![0; r.output_buffer_size()];
        let info = r.next_frame(&mut buf).unwrap();
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    #[test]
    fn compressing_a_figure_keeps_every_pixel_and_shrinks_the_file() {
        let (_keep, dir) = out_dir();
        let p = dir.join("plain.png");
        {
            let root = BitMapBackend::new(&p, (400, 300)).into_drawing_area();
            root.fill(&WHITE).unwrap();
            let mut c = ChartBuilder::on(&root)
                .margin(10)
                .build_cartesian_2d(0.0..10.0, -1.0..1.0)
                .unwrap();
            c.draw_series(LineSeries::new(
                (0..200).map(|i| (i as f64 / 20.0, (i as f64 / 10.0).sin())),
                &BLUE,
            ))
            .unwrap();
            root.present().unwrap();
        }
        let before = (pixels(&p), std::fs::metadata(&p).unwrap().len());
        compress_png(&p).unwrap();
        let after = (pixels(&p), std::fs::metadata(&p).unwrap().len());
        assert_eq!(before.0, after.0, "the same pixels");
        assert!(after.1 < before.1, "{} -> {} bytes", before.1, after.1);
        assert!(!p.with_extension("png.tmp").exists());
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
