//! `rsddpg plot curves RUN_DIR...`: learning curves (mean and min–max band
//! over seeds, as Figs 1–2) of any training runs, grouped by the preset in
//! each run's config.json (else the name of the run folder's parent).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use rsddpg_eval::curves::Curve;
use rsddpg_quadrotor::figures::fig_learning_curves;

/// Arguments of `rsddpg plot`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub what: What,
}

/// What to plot.
#[derive(clap::Subcommand, Debug)]
pub enum What {
    /// Learning curves of training runs (folders holding curve.csv).
    Curves {
        /// Run folders (as written by `rsddpg train`).
        #[arg(required = true)]
        runs: Vec<PathBuf>,
        /// The PNG to write.
        #[arg(long, default_value = "curves.png")]
        out: PathBuf,
        /// Figure title.
        #[arg(long, default_value = "Learning curves")]
        title: String,
    },
}

fn preset_of(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("config.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v.get("preset").and_then(|p| p.as_str()).map(str::to_owned))
        .or_else(|| {
            dir.canonicalize().ok().and_then(|d| {
                d.parent()
                    .and_then(|p| p.file_name())
                    .map(|n| n.to_string_lossy().into_owned())
            })
        })
        .unwrap_or_else(|| "run".into())
}

/// Runs `rsddpg plot`.
pub fn run(args: Args) -> Result<()> {
    match args.what {
        What::Curves { runs, out, title } => {
            let mut groups: Vec<(String, Vec<Curve>)> = Vec::new();
            for dir in &runs {
                // Curve::read takes curve.csv.gz in a missing curve.csv's place.
                let path = dir.join("curve.csv");
                let c =
                    Curve::read(&path).with_context(|| format!("reading {}", path.display()))?;
                let p = preset_of(dir);
                match groups.iter_mut().find(|(g, _)| *g == p) {
                    Some((_, v)) => v.push(c),
                    None => groups.push((p, vec![c])),
                }
            }
            if groups.is_empty() {
                bail!("no runs");
            }
            let refs: Vec<(&str, Vec<Curve>)> = groups
                .iter()
                .map(|(p, c)| (p.as_str(), c.clone()))
                .collect();
            fig_learning_curves(&out, &title, &refs)?;
            eprintln!(
                "wrote {} ({})",
                out.display(),
                groups
                    .iter()
                    .map(|(p, c)| format!("{p}: {} runs", c.len()))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            Ok(())
        }
    }
}
