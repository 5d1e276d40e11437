//! How the report writes numbers: percentages, returns, seconds, and
//! "mean ± sd" over seeds.

use std::fmt::Write as _;

use rsddpg_eval::stats::{mean, std_dev};

pub(super) fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:.1} %", 100.0 * x)
    } else {
        "—".into()
    }
}

/// A return: whole numbers, scientific beyond 1e5 in magnitude.
pub(super) fn big(v: f64) -> String {
    if v.abs() >= 1e5 {
        format!("{v:.2e}")
    } else {
        format!("{v:.0}")
    }
}

pub(super) fn secs(x: Option<f64>) -> String {
    x.map_or("never".into(), |v| format!("{v:.2} s"))
}

/// "mean ± sd" of the finite values, with the count of missing/∞ ones.
pub(super) fn mean_sd(values: &[Option<f64>], scale: f64, digits: usize, unit: &str) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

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
    }
}
