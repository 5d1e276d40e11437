//! Order statistics and means over runs and seeds (SPEC §4's tables, and
//! the trainer's median settling time of an evaluation).
//!
//! A settling time that never happened (`None`) enters the statistics as +∞,
//! so a median of ∞ says "more than half the runs never settled".

/// Sorts a copy of `values` (NaN last) for the percentile functions.
pub fn sorted(values: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.into_iter().collect();
    v.sort_by(|a, b| a.total_cmp(b));
    v
}

/// The settling times of runs as numbers, a never-settled run as +∞, sorted.
pub fn settling_values(ts: impl IntoIterator<Item = Option<f64>>) -> Vec<f64> {
    sorted(ts.into_iter().map(|t| t.unwrap_or(f64::INFINITY)))
}

/// The p-th percentile (0 ≤ p ≤ 100) of sorted values with linear
/// interpolation between the closest ranks (numpy's default); +∞ where the
/// interpolation touches an infinite value; NaN for no values.
pub fn percentile_sorted(v: &[f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let pos = (p / 100.0).clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    let frac = pos - lo as f64;
    if lo == hi || frac == 0.0 {
        v[lo]
    } else if v[hi].is_infinite() || v[lo].is_infinite() {
        f64::INFINITY
    } else {
        v[lo] + (v[hi] - v[lo]) * frac
    }
}

/// Median of sorted values (the mean of the middle two for an even count).
pub fn median_sorted(v: &[f64]) -> f64 {
    percentile_sorted(v, 50.0)
}

/// Median of unsorted values: [`median_sorted`] of [`sorted`]; NaN if empty.
pub fn median(values: &[f64]) -> f64 {
    median_sorted(&sorted(values.iter().copied()))
}

/// Mean (NaN for no values).
pub fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// Sample standard deviation (n − 1); 0 for a single value, NaN for none.
pub fn std_dev(v: &[f64]) -> f64 {
    match v.len() {
        0 => f64::NAN,
        1 => 0.0,
        n => {
            let m = mean(v);
            (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1) as f64).sqrt()
        }
    }
}

/// A finite number as itself, anything else as `None` (JSON `null`).
pub fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_like_numpy() {
        let v = sorted([4.0, 1.0, 3.0, 2.0]);
        assert_eq!(median_sorted(&v), 2.5);
        assert_eq!(percentile_sorted(&v, 0.0), 1.0);
        assert_eq!(percentile_sorted(&v, 100.0), 4.0);
        assert!((percentile_sorted(&v, 95.0) - 3.85).abs() < 1e-12);
        assert!(median_sorted(&[]).is_nan());
    }

    #[test]
    fn never_settled_runs_count_as_infinite() {
        let v = settling_values([Some(1.0), None, Some(2.0)]);
        assert_eq!(v, vec![1.0, 2.0, f64::INFINITY]);
        assert_eq!(median_sorted(&v), 2.0);
        assert_eq!(percentile_sorted(&v, 95.0), f64::INFINITY);
        assert_eq!(finite(percentile_sorted(&v, 95.0)), None);
    }

    #[test]
    fn median_of_unsorted_values() {
        assert_eq!(median(&[3.0, f64::INFINITY, 1.0]), 3.0);
        assert_eq!(median(&[1.0, 2.0]), 1.5);
        assert_eq!(median(&[2.0, 1.0, 4.0, 3.0]), 2.5);
        assert_eq!(
            median(&[1.0, f64::INFINITY, f64::INFINITY, 2.0]),
            f64::INFINITY
        );
        assert_eq!(median(&[f64::INFINITY, f64::INFINITY]), f64::INFINITY);
        assert_eq!(median(&[1.0, f64::INFINITY]), f64::INFINITY);
        assert!(median(&[]).is_nan());
    }

    #[test]
    fn mean_and_std() {
        assert_eq!(mean(&[1.0, 2.0, 3.0]), 2.0);
        assert_eq!(std_dev(&[1.0, 2.0, 3.0]), 1.0);
        assert_eq!(std_dev(&[5.0]), 0.0);
        assert!(mean(&[]).is_nan() && std_dev(&[]).is_nan());
    }
}
