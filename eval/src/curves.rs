//! Reading training runs: `curve.csv` (one row per episode) and the
//! aggregation of several seeds into mean and min–max band (Figs 1–2).
//!
//! `curve.csv` columns (the trainer's contract): episode, train_return,
//! lambda, critic_loss, actor_loss, eval_return, eval_success,
//! eval_settling_time; evaluation columns are empty on episodes without an
//! evaluation. Columns are found by name, so extra or reordered columns are
//! fine, and a missing column reads as empty. The run's reward family is
//! read from the `config.json` beside `curve.csv` (its `reward` field,
//! "exponential" or "quadratic").

use std::path::{Path, PathBuf};

use crate::EvalError;

/// One training run's learning curve.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Curve {
    /// Episode index per row.
    pub episode: Vec<f64>,
    /// Training return per row.
    pub train_return: Vec<Option<f64>>,
    /// Curriculum λ per row.
    pub lambda: Vec<Option<f64>>,
    /// Evaluation return (rows with an evaluation).
    pub eval_return: Vec<Option<f64>>,
    /// Evaluation success rate in [0, 1].
    pub eval_success: Vec<Option<f64>>,
    /// Evaluation settling time, s.
    pub eval_settling_time: Vec<Option<f64>>,
    /// The reward the run was trained on (`None`: no config.json beside
    /// the curve, or no `reward` in it).
    pub reward: Option<Reward>,
}

/// The reward family of a run (SPEC §2), as its config.json names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reward {
    /// "exponential": returns in [0, 2000] (more is better).
    Exponential,
    /// "quadratic": a penalty, returns ≤ 0.
    Quadratic,
}

/// The `reward` field of a run's config.json; `None` when the file or the
/// field is missing.
pub fn read_reward(config: &Path) -> Result<Option<Reward>, EvalError> {
    let text = match std::fs::read_to_string(config) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(EvalError::io(config)(e)),
    };
    let v: serde_json::Value = serde_json::from_str(&text).map_err(EvalError::json(config))?;
    match v.get("reward").and_then(|r| r.as_str()) {
        None => Ok(None),
        Some("exponential") => Ok(Some(Reward::Exponential)),
        Some("quadratic") => Ok(Some(Reward::Quadratic)),
        Some(other) => Err(EvalError::Invalid(format!(
            "{}: unknown reward {other:?} (exponential or quadratic)",
            config.display()
        ))),
    }
}

/// A run folder's learning curve: `curve.csv`, else `curve.csv.gz` (a
/// decided study's curves, gzipped to keep `results/` small); `None` when
/// the folder has neither.
pub fn curve_file(run_dir: &Path) -> Option<PathBuf> {
    let plain = run_dir.join("curve.csv");
    let gz = run_dir.join("curve.csv.gz");
    [plain, gz].into_iter().find(|p| p.is_file())
}

impl Curve {
    /// Reads a `curve.csv` (gzipped when the name ends in `.gz`; a missing
    /// `curve.csv` is read from `curve.csv.gz` beside it when that exists),
    /// and the reward from the `config.json` beside it.
    pub fn read(path: &Path) -> Result<Self, EvalError> {
        let gz = path.with_file_name(format!(
            "{}.gz",
            path.file_name().map_or("".into(), |n| n.to_string_lossy())
        ));
        let path = if !path.exists() && gz.is_file() {
            gz.as_path()
        } else {
            path
        };
        let file = std::fs::File::open(path).map_err(EvalError::io(path))?;
        let input: Box<dyn std::io::Read> = if path.extension().is_some_and(|e| e == "gz") {
            Box::new(flate2::read::GzDecoder::new(file))
        } else {
            Box::new(file)
        };
        let mut r = csv::ReaderBuilder::new().flexible(true).from_reader(input);
        let headers = r.headers().map_err(EvalError::csv(path))?.clone();
        let col = |name: &str| headers.iter().position(|h| h.trim() == name);
        let (ep, tr, la, er, es, et) = (
            col("episode"),
            col("train_return"),
            col("lambda"),
            col("eval_return"),
            col("eval_success"),
            col("eval_settling_time"),
        );
        if ep.is_none() {
            return Err(EvalError::Invalid(format!(
                "{}: no episode column",
                path.display()
            )));
        }
        let mut c = Curve::default();
        for rec in r.records() {
            let rec = rec.map_err(EvalError::csv(path))?;
            let get = |i: Option<usize>| -> Option<f64> {
                let s = rec.get(i?)?.trim();
                if s.is_empty() {
                    None
                } else {
                    s.parse().ok()
                }
            };
            let Some(e) = get(ep) else { continue };
            c.episode.push(e);
            c.train_return.push(get(tr));
            c.lambda.push(get(la));
            c.eval_return.push(get(er));
            c.eval_success.push(get(es));
            c.eval_settling_time.push(get(et));
        }
        if let Some(dir) = path.parent() {
            c.reward = read_reward(&dir.join("config.json"))?;
        }
        Ok(c)
    }

    /// The best evaluation return of the run (the trainer's selection
    /// criterion), if it evaluated at all.
    pub fn best_eval_return(&self) -> Option<f64> {
        self.eval_return
            .iter()
            .flatten()
            .copied()
            .filter(|v| v.is_finite())
            .reduce(f64::max)
    }

    /// The (episode, value) points of one column that have a value.
    pub fn points(&self, column: CurveColumn) -> Vec<(f64, f64)> {
        let v = match column {
            CurveColumn::TrainReturn => &self.train_return,
            CurveColumn::EvalReturn => &self.eval_return,
            CurveColumn::EvalSuccess => &self.eval_success,
            CurveColumn::EvalSettlingTime => &self.eval_settling_time,
        };
        self.episode
            .iter()
            .zip(v)
            .filter_map(|(e, v)| v.map(|v| (*e, v)))
            .collect()
    }
}

/// A plottable column of a curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CurveColumn {
    /// Training return.
    TrainReturn,
    /// Evaluation return.
    EvalReturn,
    /// Evaluation success rate.
    EvalSuccess,
    /// Evaluation settling time.
    EvalSettlingTime,
}

/// Mean and min–max band over seeds at each episode where every seed has
/// a value: (episode, mean, min, max).
pub fn band(curves: &[Curve], column: CurveColumn) -> Vec<(f64, f64, f64, f64)> {
    let series: Vec<Vec<(f64, f64)>> = curves.iter().map(|c| c.points(column)).collect();
    let Some(first) = series.first() else {
        return Vec::new();
    };
    first
        .iter()
        .filter_map(|(e, _)| {
            let vals: Vec<f64> = series
                .iter()
                .map(|s| s.iter().find(|(x, _)| x == e).map(|(_, v)| *v))
                .collect::<Option<Vec<f64>>>()?;
            let mean = vals.iter().sum::<f64>() / vals.len() as f64;
            let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            Some((*e, mean, lo, hi))
        })
        .collect()
}

/// A smoothed copy of a series: the running mean over a window of `w`
/// points (centred where possible), for noisy training returns.
pub fn smooth(points: &[(f64, f64)], w: usize) -> Vec<(f64, f64)> {
    if w <= 1 {
        return points.to_vec();
    }
    (0..points.len())
        .map(|i| {
            let lo = i.saturating_sub(w / 2);
            let hi = (i + w - w / 2).min(points.len());
            let s: f64 = points[lo..hi].iter().map(|p| p.1).sum();
            (points[i].0, s / (hi - lo) as f64)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gzipped_curve_reads_as_the_plain_one() {
        use std::io::Write;
        let text = "episode,train_return,lambda,critic_loss,actor_loss,eval_return,eval_success,eval_settling_time\n\
                    1,10,0.1,1,1,,,\n\
                    2,20,0.2,1,1,100,0.5,2.5\n";
        let plain = tempfile::tempdir().unwrap();
        std::fs::write(plain.path().join("curve.csv"), text).unwrap();
        std::fs::write(
            plain.path().join("config.json"),
            r#"{"reward":"quadratic"}"#,
        )
        .unwrap();
        let packed = tempfile::tempdir().unwrap();
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        gz.write_all(text.as_bytes()).unwrap();
        std::fs::write(packed.path().join("curve.csv.gz"), gz.finish().unwrap()).unwrap();
        std::fs::write(
            packed.path().join("config.json"),
            r#"{"reward":"quadratic"}"#,
        )
        .unwrap();

        let want = Curve::read(&plain.path().join("curve.csv")).unwrap();
        assert_eq!(want.reward, Some(Reward::Quadratic));
        assert_eq!(
            curve_file(packed.path()),
            Some(packed.path().join("curve.csv.gz"))
        );
        // By its own name, and by the plain name it stands in for.
        assert_eq!(
            Curve::read(&packed.path().join("curve.csv.gz")).unwrap(),
            want
        );
        assert_eq!(Curve::read(&packed.path().join("curve.csv")).unwrap(), want);
        assert_eq!(curve_file(&packed.path().join("none")), None);
    }

    #[test]
    fn reads_sparse_evaluation_columns_and_aggregates_seeds() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("curve.csv");
        std::fs::write(
            &p,
            "episode,train_return,lambda,critic_loss,actor_loss,eval_return,eval_success,eval_settling_time\n\
             0,10,0.1,1,1,,,\n\
             9,20,0.2,1,1,100,0.5,2.5\n\
             19,30,0.3,1,1,300,1.0,1.5\n",
        )
        .unwrap();
        let c = Curve::read(&p).unwrap();
        assert_eq!(c.episode.len(), 3);
        assert_eq!(
            c.points(CurveColumn::EvalReturn),
            vec![(9.0, 100.0), (19.0, 300.0)]
        );
        assert_eq!(c.best_eval_return(), Some(300.0));
        let mut c2 = c.clone();
        c2.eval_return = vec![None, Some(50.0), Some(500.0)];
        let b = band(&[c, c2], CurveColumn::EvalReturn);
        assert_eq!(
            b,
            vec![(9.0, 75.0, 50.0, 100.0), (19.0, 400.0, 300.0, 500.0)]
        );
    }

    #[test]
    fn the_reward_comes_from_the_config_beside_the_curve() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("curve.csv");
        std::fs::write(&p, "episode,train_return\n0,1\n").unwrap();
        assert_eq!(Curve::read(&p).unwrap().reward, None);
        let cfg = dir.path().join("config.json");
        std::fs::write(&cfg, r#"{"preset": "rs-ddpg", "reward": "quadratic"}"#).unwrap();
        assert_eq!(Curve::read(&p).unwrap().reward, Some(Reward::Quadratic));
        std::fs::write(&cfg, r#"{"preset": "ddpg", "reward": "exponential"}"#).unwrap();
        assert_eq!(Curve::read(&p).unwrap().reward, Some(Reward::Exponential));
        std::fs::write(&cfg, r#"{"preset": "ddpg"}"#).unwrap();
        assert_eq!(Curve::read(&p).unwrap().reward, None);
        std::fs::write(&cfg, r#"{"reward": "cubic"}"#).unwrap();
        assert!(Curve::read(&p).is_err());
    }

    #[test]
    fn a_missing_column_reads_as_empty() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("curve.csv");
        std::fs::write(&p, "episode,train_return\n0,1\n1,2\n").unwrap();
        let c = Curve::read(&p).unwrap();
        assert_eq!(c.best_eval_return(), None);
        assert_eq!(
            smooth(&c.points(CurveColumn::TrainReturn), 2),
            vec![(0.0, 1.0), (1.0, 1.5)]
        );
    }
}
