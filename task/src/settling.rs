//! Settling time and success (SPEC §4), the one implementation.
//!
//! t_s is the first sample time after which the error stays within its
//! band, max(0.02·|e(0)|, floor), to the end of the record. A NaN counts
//! as outside the band (a diverged run never settles). "Never settles"
//! means outside the band at the last sample, or inside it only at the last
//! sample of a longer record (one sample shows no staying: such a run
//! would otherwise report the record's end as its settling time): `None`
//! in the `Option` forms, +∞ in [`settling_time_dt`] (statistics over runs
//! treat `None` as +∞, see [`crate::stats`]).

/// 0.5° in rad: the settling floor without noise (SPEC §4).
pub const FLOOR_NOMINAL: f64 = 0.5 * std::f64::consts::PI / 180.0;
/// 2° in rad: the settling floor under random disturbance, and the second
/// floor every table reports (SPEC §4).
pub const FLOOR_NOISY: f64 = 2.0 * std::f64::consts::PI / 180.0;
/// The relative settling band: 2 % of the initial error.
pub const SETTLING_FRACTION: f64 = 0.02;
/// A run succeeds when it settles within this time, s (SPEC §4).
pub const SUCCESS_TIME: f64 = 3.0;

/// The settling band for an initial size `initial`: max(2 % of |initial|, floor).
#[inline]
pub fn settling_band(initial: f64, floor: f64) -> f64 {
    (SETTLING_FRACTION * initial.abs()).max(floor)
}

/// The first sample index k with |e\[j\]| ≤ `band` for every j ≥ k; `None`
/// when the last sample is outside, when only the last sample of two or
/// more is inside (module docs), or when there are no samples. NaN is
/// outside.
#[inline]
pub fn settled_from(e: &[f64], band: f64) -> Option<usize> {
    // A NaN counts as outside.
    match e.iter().rposition(|x| x.is_nan() || x.abs() > band) {
        None if e.is_empty() => None,
        None => Some(0),
        Some(i) if i + 2 >= e.len() => None,
        Some(i) => Some(i + 1),
    }
}

/// The first sample time `t[k]` after which |e| stays ≤ `band` up to the
/// last sample; `None` when the last sample is outside (never settles). A
/// signal inside the band from the start settles at `t[0]`.
pub fn time_inside_band(t: &[f64], e: &[f64], band: f64) -> Option<f64> {
    assert_eq!(t.len(), e.len(), "time_inside_band: one value per sample");
    settled_from(e, band).map(|k| t[k])
}

/// Settling time (SPEC §4) of ‖η‖ sampled at the times `t`: the first t
/// after which ‖η(t)‖ stays ≤ max(0.02·‖η(0)‖, floor) to the end.
pub fn settling_time(t: &[f64], eta_norm: &[f64], floor: f64) -> Option<f64> {
    let initial = eta_norm.first().copied().unwrap_or(0.0);
    time_inside_band(t, eta_norm, settling_band(initial, floor))
}

/// [`settling_time`] of ‖η‖ sampled at 0, dt, 2dt, …, without a time
/// vector (the trainer's allocation-free form): k·dt, or `f64::INFINITY`
/// when it never settles.
pub fn settling_time_dt(eta_norm: &[f64], dt: f64, floor: f64) -> f64 {
    let initial = eta_norm.first().copied().unwrap_or(0.0);
    match settled_from(eta_norm, settling_band(initial, floor)) {
        Some(k) => k as f64 * dt,
        None => f64::INFINITY,
    }
}

/// A run succeeds when it settles within [`SUCCESS_TIME`] (SPEC §4).
#[inline]
pub fn success(settling_time: Option<f64>) -> bool {
    settling_time.is_some_and(|t| t <= SUCCESS_TIME)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|k| k as f64 * dt).collect()
    }

    #[test]
    fn settling_by_hand() {
        // Band max(0.02, 0.05) = 0.05: the last sample above it is index 2,
        // so it settles at sample 3.
        let e = [1.0, 0.5, 0.06, 0.04, 0.05, 0.01];
        assert!((settling_time_dt(&e, 0.1, 0.05) - 0.3).abs() < 1e-12);
        assert_eq!(
            settling_time(&grid(6, 0.1), &e, 0.05),
            Some(grid(6, 0.1)[3])
        );
        assert_eq!(settling_time_dt(&[1.0, 0.5, 0.2], 0.1, 0.05), f64::INFINITY);
        assert_eq!(settling_time(&grid(3, 0.1), &[1.0, 0.5, 0.2], 0.05), None);
        assert_eq!(settling_time_dt(&[0.01, 0.0], 0.1, 0.05), 0.0);
        assert_eq!(settling_time_dt(&[], 0.1, 0.05), f64::INFINITY);
        assert_eq!(settling_time(&[], &[], 0.05), None);
    }

    #[test]
    fn inside_only_at_the_last_sample_is_not_settled() {
        // The regression: a run that enters the band at its last sample
        // reported the record's end (here 0.4 s) as a settling time.
        let e = [1.0, 0.5, 0.3, 0.2, 0.01];
        assert_eq!(settling_time(&grid(5, 0.1), &e, 0.05), None);
        assert_eq!(settling_time_dt(&e, 0.1, 0.05), f64::INFINITY);
        // Two samples inside at the end do settle, at the first of them.
        let e2 = [1.0, 0.5, 0.3, 0.01, 0.01];
        assert_eq!(
            settling_time(&grid(5, 0.1), &e2, 0.05),
            Some(grid(5, 0.1)[3])
        );
        // A one-sample record inside the band settles at once.
        assert_eq!(settling_time(&[0.0], &[0.01], 0.05), Some(0.0));
    }

    #[test]
    fn leaving_the_band_again_resets_settling() {
        let t = grid(11, 1.0);
        // Inside at 2..4, out at 5, inside again from 6.
        let e = [1.0, 0.5, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(time_inside_band(&t, &e, 0.1), Some(6.0));
        // Outside at the last sample: never settles.
        let e2 = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5];
        assert_eq!(time_inside_band(&t, &e2, 0.1), None);
        // A signed channel is compared by its magnitude.
        let e3 = [1.0, -0.5, -0.05, 0.0];
        assert_eq!(time_inside_band(&t[..4], &e3, 0.1), Some(2.0));
    }

    #[test]
    fn a_nan_counts_as_outside_the_band() {
        // (The case the old trainer-vs-eval reconciling test covered.)
        let norms = [0.1, f64::NAN, 0.0, 0.0];
        let floor = 0.5f64.to_radians();
        assert_eq!(settling_time_dt(&norms, 0.01, floor), 0.02);
        assert_eq!(
            settling_time(&[0.0, 0.01, 0.02, 0.03], &norms, floor),
            Some(0.02)
        );
        assert_eq!(
            settling_time_dt(&[0.0, f64::NAN], 0.01, floor),
            f64::INFINITY
        );
        let t = grid(11, 1.0);
        let e = [0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(time_inside_band(&t, &e, 0.1), Some(3.0));
    }

    /// A deterministic pseudo-random stream (splitmix64).
    fn next(state: &mut u64) -> f64 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn the_dt_form_is_the_time_vector_form_on_a_uniform_grid() {
        // The trainer's learning curves (dt form) are comparable with the
        // evaluation tables (time-vector form) only if they agree exactly;
        // and both agree with a brute-force reading of the definition.
        let dt = 0.01;
        let mut s = 7u64;
        for case in 0..500 {
            let n = 2 + (next(&mut s) * 300.0) as usize;
            let decay = 1.0 + 20.0 * next(&mut s);
            let noise = 0.02 * next(&mut s);
            let norms: Vec<f64> = (0..n)
                .map(|k| {
                    let env = (-decay * k as f64 * dt).exp();
                    let mut a = [0.0f64; 3];
                    for v in &mut a {
                        *v = 0.5 * (next(&mut s) - 0.5) * env + noise * (next(&mut s) - 0.5);
                    }
                    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
                })
                .collect();
            let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
            for floor_deg in [0.5f64, 2.0] {
                let floor = floor_deg.to_radians();
                let a = settling_time_dt(&norms, dt, floor);
                let b = settling_time(&t, &norms, floor).unwrap_or(f64::INFINITY);
                assert!(a == b, "case {case}, floor {floor_deg}°: {a} vs {b}");
                let band = settling_band(norms[0], floor);
                let brute = (0..n)
                    .find(|&k| norms[k..].iter().all(|e| *e <= band))
                    .filter(|&k| k + 1 < n || n == 1)
                    .map_or(f64::INFINITY, |k| t[k]);
                assert_eq!(a, brute, "case {case}");
            }
        }
    }

    #[test]
    fn success_is_settling_within_three_seconds() {
        assert!(success(Some(3.0)));
        assert!(success(Some(0.0)));
        assert!(!success(Some(3.01)));
        assert!(!success(None));
    }
}
