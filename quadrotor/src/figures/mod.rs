//! The paper's figures (SPEC §5) as PNG, drawn with [`rsddpg_eval::plot`]'s
//! building blocks: [`learning`] the learning curves (Figs 1–2) from
//! training runs, [`scenario`] the scenario figures (Figs 3–11) from
//! evaluation results, [`latency`] success and t_s against the loop delay
//! from the latency summaries. (The inertia-sweep heatmaps are
//! [`crate::sweep`]'s.)

pub mod latency;
pub mod learning;
pub mod scenario;

pub use latency::{latency_figure, LATENCY_FIGURE};
pub use learning::{fig_learning_curves, learning_curve_figures, FIG1_PRESETS, FIG2_PRESETS};
pub use scenario::{record_for_figures, scenario_figures, MC_OVERLAY_RUNS};
