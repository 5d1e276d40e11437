//! The task metrics of SPEC §4 as pure functions on sampled signals.
//!
//! Conventions, shared by every function here:
//! - `t` holds the sample times in s, strictly increasing; a signal has one
//!   value per sample time.
//! - Angles are in rad (the tables convert to degrees at the edge).
//! - Settling time, its band and floors, and success are the task crate's
//!   ([`rsddpg_task::settling`], their one home); this module applies them
//!   to ‖η‖ and to single channels.
//! - "Never settles" is `None`: the signal is outside its band at the last
//!   sample, so no time after which it stays inside exists in the record.
//!   Statistics over runs treat `None` as +∞ (see [`crate::stats`]).
//! - Integrals of the error (IAE, ITAE) use the trapezoidal rule on the
//!   samples; the effort integral treats the command as held over each step
//!   (zero-order hold, as the plant applies it), so `u[k]` acts on
//!   `[t[k], t[k+1])`.
//! - The smoothness of the command (mean |u|, total variation per second
//!   over 5–10 s) is the task crate's ([`rsddpg_task::smoothness`]).

pub use rsddpg_task::settling::{
    settling_band, time_inside_band, FLOOR_NOISY, FLOOR_NOMINAL, SETTLING_FRACTION, SUCCESS_TIME,
};

/// Euclidean norm of a 3-vector.
#[inline]
pub fn norm3(x: &[f64; 3]) -> f64 {
    (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt()
}

/// Settling time of the attitude error (SPEC §4): the first t after which
/// ‖η(t)‖ stays ≤ max(0.02·‖η(0)‖, floor) to the end of the record.
pub fn settling_time(t: &[f64], eta: &[[f64; 3]], floor: f64) -> Option<f64> {
    let norms: Vec<f64> = eta.iter().map(norm3).collect();
    rsddpg_task::settling_time(t, &norms, floor)
}

/// The reference size of one channel for its per-axis band and overshoot:
/// |x(0)|, or the channel's peak |x| where it starts at (exactly) 0.
pub fn channel_reference(x: &[f64]) -> f64 {
    match x.first() {
        Some(&x0) if x0 != 0.0 => x0.abs(),
        _ => x.iter().fold(0.0f64, |m, v| m.max(v.abs())),
    }
}

/// Per-axis settling time: the first t after which |x(t)| stays ≤
/// max(0.02·ref, floor), ref from [`channel_reference`].
pub fn settling_time_axis(t: &[f64], x: &[f64], floor: f64) -> Option<f64> {
    time_inside_band(t, x, settling_band(channel_reference(x), floor))
}

/// Overshoot of a channel, in the channel's unit (rad for an angle): the
/// largest excursion past zero to the side opposite its start, max over
/// the record of −sign(x0)·x(t), never negative. A channel that starts at
/// exactly 0 takes the side of its first nonzero sample as its start; one
/// that stays at 0 has none.
///
/// An absolute size rather than SPEC §4's "% of |x_i(0)|": in per cent a
/// channel that starts near 0 (any Monte Carlo start has one) divides a
/// small excursion by almost nothing (PD showed 59,158 %), so the number
/// meant nothing for exactly the channels that need it.
pub fn overshoot(x: &[f64]) -> f64 {
    let Some(&start) = x.iter().find(|v| **v != 0.0 && !v.is_nan()) else {
        return 0.0;
    };
    let s = start.signum();
    x.iter().fold(0.0f64, |m, v| m.max(-s * v))
}

/// Trapezoidal ∫ f dt over the samples.
fn trapezoid(t: &[f64], f: impl Fn(usize) -> f64) -> f64 {
    (1..t.len())
        .map(|k| 0.5 * (f(k - 1) + f(k)) * (t[k] - t[k - 1]))
        .sum()
}

/// IAE = ∫ Σ_i |η_i| dt, rad·s (trapezoidal).
pub fn iae(t: &[f64], eta: &[[f64; 3]]) -> f64 {
    assert_eq!(t.len(), eta.len(), "iae: one value per sample");
    trapezoid(t, |k| eta[k].iter().map(|v| v.abs()).sum())
}

/// ITAE = ∫ t · Σ_i |η_i| dt, rad·s² (trapezoidal).
pub fn itae(t: &[f64], eta: &[[f64; 3]]) -> f64 {
    assert_eq!(t.len(), eta.len(), "itae: one value per sample");
    trapezoid(t, |k| t[k] * eta[k].iter().map(|v| v.abs()).sum::<f64>())
}

/// Control effort ∫ ‖u‖² dt, s (command units are dimensionless), with `u[k]`
/// held over `[t[k], t[k+1])`; `u` has one value fewer than `t` (or the same
/// number, the last one then acting on nothing).
pub fn effort(t: &[f64], u: &[[f64; 3]]) -> f64 {
    assert!(
        u.len() + 1 == t.len() || u.len() == t.len(),
        "effort: one command per step"
    );
    (0..t.len().saturating_sub(1))
        .map(|k| {
            let n = norm3(&u[k]);
            n * n * (t[k + 1] - t[k])
        })
        .sum()
}

/// RMS and peak of ‖η‖ over the samples with `from ≤ t ≤ to` (rad); the RMS
/// is sqrt(mean over those samples of ‖η‖²) = sqrt(mean Σ η_i²). `None` when
/// no sample falls in the window.
pub fn rms_peak_window(t: &[f64], eta: &[[f64; 3]], from: f64, to: f64) -> Option<(f64, f64)> {
    assert_eq!(t.len(), eta.len(), "rms_peak_window: one value per sample");
    let mut n = 0usize;
    let mut sum_sq = 0.0;
    let mut peak = 0.0f64;
    // A tolerance of 1e-9 s keeps grid times like 5.000000000001 inside.
    for (tk, e) in t.iter().zip(eta) {
        if *tk >= from - 1e-9 && *tk <= to + 1e-9 {
            let v = norm3(e);
            n += 1;
            sum_sq += v * v;
            peak = peak.max(v);
        }
    }
    (n > 0).then(|| ((sum_sq / n as f64).sqrt(), peak))
}

/// The metrics of one run (one simulated episode), angles in rad.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunMetrics {
    /// t_s with the 0.5° floor, s (`None`: never settles).
    pub settling_time: Option<f64>,
    /// t_s with the 2° floor, s.
    pub settling_time_2deg: Option<f64>,
    /// Per-axis t_s (φ, θ, ψ) with the scenario's floor, s.
    pub settling_time_axis: [Option<f64>; 3],
    /// Per-axis overshoot (φ, θ, ψ), rad: the largest excursion past zero
    /// opposite to the start ([`overshoot`]).
    pub overshoot: [f64; 3],
    /// ∫ Σ|η_i| dt, rad·s.
    pub iae: f64,
    /// ∫ t Σ|η_i| dt, rad·s².
    pub itae: f64,
    /// ∫ ‖u‖² dt, s.
    pub effort: f64,
    /// RMS of ‖η‖ over the scenario's "after" window, rad.
    pub rms_after: f64,
    /// Peak of ‖η‖ over the scenario's "after" window, rad.
    pub peak_after: f64,
    /// Peak ‖η‖ over the whole record, rad.
    pub peak: f64,
    /// Mean |u_k,i| over the commands with t_k in [5, 10) s and the axes
    /// (steady-state effort, fraction of full authority;
    /// [`rsddpg_task::smoothness`]; `None`: no command in the window).
    pub u_mean_abs: Option<f64>,
    /// Total variation of the command over [5, 10) s, Σ‖Δu‖₁ per second
    /// ([`rsddpg_task::smoothness`]).
    pub u_tv: Option<f64>,
    /// Whether every true state stayed finite.
    pub finite: bool,
}

impl RunMetrics {
    /// Computes every metric of one record: `t` (n+1 samples), `eta` (n+1
    /// attitude errors), `u` (n commands); the settling times are measured
    /// on the samples with `t ≤ settle_until` (the whole record when it is
    /// ∞), the RMS and peak "after" on `t ≥ window_from`; the per-axis
    /// settling times use `axis_floor`.
    pub fn compute(
        t: &[f64],
        eta: &[[f64; 3]],
        u: &[[f64; 3]],
        settle_until: f64,
        window_from: f64,
        axis_floor: f64,
    ) -> Self {
        let finite = eta.iter().flatten().all(|v| v.is_finite());
        let m = t
            .iter()
            .take_while(|tk| **tk <= settle_until + 1e-9)
            .count();
        let (ts, es) = (&t[..m], &eta[..m]);
        let axis = |i: usize| -> Vec<f64> { es.iter().map(|e| e[i]).collect() };
        let axes = [axis(0), axis(1), axis(2)];
        let t_end = t.last().copied().unwrap_or(0.0);
        let (rms_after, peak_after) =
            rms_peak_window(t, eta, window_from, t_end).unwrap_or((f64::NAN, f64::NAN));
        let guard = |x: Option<f64>| if finite { x } else { None };
        Self {
            settling_time: guard(settling_time(ts, es, FLOOR_NOMINAL)),
            settling_time_2deg: guard(settling_time(ts, es, FLOOR_NOISY)),
            settling_time_axis: [0, 1, 2]
                .map(|i| guard(settling_time_axis(ts, &axes[i], axis_floor))),
            overshoot: [0, 1, 2].map(|i| overshoot(&axes[i])),
            iae: iae(t, eta),
            itae: itae(t, eta),
            effort: effort(t, u),
            rms_after,
            peak_after,
            peak: eta.iter().map(norm3).fold(0.0, f64::max),
            u_mean_abs: rsddpg_task::u_mean_abs(t, u),
            u_tv: rsddpg_task::u_tv(t, u),
            finite,
        }
    }

    /// Success with the 0.5° floor: t_s ≤ 3 s.
    pub fn success(&self) -> bool {
        rsddpg_task::success(self.settling_time)
    }

    /// Success with the 2° floor.
    pub fn success_2deg(&self) -> bool {
        rsddpg_task::success(self.settling_time_2deg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|k| k as f64 * dt).collect()
    }

    #[test]
    fn settling_of_an_exponential_decay() {
        // ‖η‖ = e^{−t}: stays below 2 % of the start from t = ln 50 on
        // (the floor 0.5° = 0.0087 rad is below 0.02·1 = 0.02).
        let t = grid(1001, 0.01);
        let eta: Vec<[f64; 3]> = t.iter().map(|tk| [(-tk).exp(), 0.0, 0.0]).collect();
        let ts = settling_time(&t, &eta, FLOOR_NOMINAL).unwrap();
        let exact = 50f64.ln(); // 3.912
        assert!(ts >= exact && ts - exact < 0.01 + 1e-12, "{ts}");
    }

    #[test]
    fn the_floor_wins_for_a_small_start() {
        // ‖η(0)‖ = 1° decays linearly to 0 at t = 1; the band is the 0.5°
        // floor (2 % of 1° is smaller), reached at t = 0.5.
        let t = grid(201, 0.01);
        let deg = std::f64::consts::PI / 180.0;
        let eta: Vec<[f64; 3]> = t
            .iter()
            .map(|tk| [0.0, (1.0 - tk).max(0.0) * deg, 0.0])
            .collect();
        let ts = settling_time(&t, &eta, FLOOR_NOMINAL).unwrap();
        assert!((ts - 0.5).abs() < 1e-9, "{ts}");
        // And with the 2° floor it is inside from the start.
        assert_eq!(settling_time(&t, &eta, FLOOR_NOISY), Some(0.0));
    }

    #[test]
    fn per_axis_settling_uses_the_peak_for_a_channel_starting_at_zero() {
        let t = grid(5, 1.0);
        // Starts at 0, peaks at 10 rad, back to 0.1 (= 1 % of the peak).
        let x = [0.0, 10.0, 5.0, 0.1, 0.1];
        assert_eq!(channel_reference(&x), 10.0);
        // band = 0.2: inside from t = 3.
        assert_eq!(settling_time_axis(&t, &x, 0.0), Some(3.0));
        // A channel that stays 0 is settled from the start.
        assert_eq!(settling_time_axis(&t, &[0.0; 5], FLOOR_NOMINAL), Some(0.0));
    }

    #[test]
    fn overshoot_is_the_excursion_past_zero_opposite_to_the_start() {
        // A hand-made signal in degrees: starts at +20°, swings to −3°,
        // back up through 0 to +1° (same side as the start: not overshoot).
        let deg = std::f64::consts::PI / 180.0;
        let x: Vec<f64> = [20.0, 8.0, -1.0, -3.0, -0.5, 1.0, 0.0]
            .iter()
            .map(|d| d * deg)
            .collect();
        assert!((overshoot(&x) / deg - 3.0).abs() < 1e-12);
        // Starting negative, the excursion above zero counts.
        assert_eq!(overshoot(&[-1.0, 0.3, 0.1]), 0.3);
        assert_eq!(overshoot(&[-2.0, -1.0, 0.0]), 0.0);
        assert_eq!(overshoot(&[2.0, 1.0, -0.5, 0.1, 0.0]), 0.5);
        // A channel that starts near 0 has a size, not a blown-up ratio
        // (in % of |x(0)| this was 2.5e7 %).
        assert_eq!(overshoot(&[1e-8, -0.25, 0.0]), 0.25);
        // Exactly 0 at the start: the first excursion is the start side.
        assert_eq!(overshoot(&[0.0, 1.0, -0.2, 0.0]), 0.2);
        assert_eq!(overshoot(&[0.0; 4]), 0.0);
        assert_eq!(overshoot(&[]), 0.0);
    }

    #[test]
    fn iae_itae_of_a_constant_and_a_ramp() {
        // |η| sums to 2 for 3 s: IAE = 6, ITAE = ∫ 2t dt = 9 (exact for the
        // trapezoid on a linear integrand).
        let t = grid(301, 0.01);
        let eta: Vec<[f64; 3]> = t.iter().map(|_| [1.0, -0.5, 0.5]).collect();
        assert!((iae(&t, &eta) - 6.0).abs() < 1e-9);
        assert!((itae(&t, &eta) - 9.0).abs() < 1e-9);
        // A ramp |η| = t over [0, 1]: IAE = 1/2 exactly, ITAE = ∫ t² dt = 1/3
        // (trapezoid error h²/6 · 1 = 1.7e-5).
        let t = grid(101, 0.01);
        let eta: Vec<[f64; 3]> = t.iter().map(|tk| [*tk, 0.0, 0.0]).collect();
        assert!((iae(&t, &eta) - 0.5).abs() < 1e-12);
        assert!((itae(&t, &eta) - 1.0 / 3.0).abs() < 2e-5);
    }

    #[test]
    fn effort_is_a_held_sum() {
        let t = grid(4, 0.5);
        // ‖u‖² = 1, 4, 9 over three steps of 0.5 s.
        let u = [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, -3.0]];
        assert!((effort(&t, &u) - 7.0).abs() < 1e-12);
    }

    #[test]
    fn rms_and_peak_over_a_window() {
        let t = grid(11, 1.0);
        // ‖η‖ = 3 before t = 5, then alternating 3/4-4-5 norms.
        let eta: Vec<[f64; 3]> = (0..11)
            .map(|k| {
                if k < 5 {
                    [3.0, 0.0, 0.0]
                } else if k % 2 == 0 {
                    [0.0, 3.0, 4.0]
                } else {
                    [1.0, 0.0, 0.0]
                }
            })
            .collect();
        // Window 5..10: norms 1, 5, 1, 5, 1, 5 → mean square 13.
        let (rms, peak) = rms_peak_window(&t, &eta, 5.0, 10.0).unwrap();
        assert!((rms - 13f64.sqrt()).abs() < 1e-12);
        assert_eq!(peak, 5.0);
        assert_eq!(rms_peak_window(&t, &eta, 20.0, 30.0), None);
    }

    #[test]
    fn run_metrics_of_a_decay() {
        let t = grid(1001, 0.01);
        let eta: Vec<[f64; 3]> = t
            .iter()
            .map(|tk| {
                let d = (-3.0 * tk).exp();
                [0.5 * d, -0.3 * d, 0.0]
            })
            .collect();
        let u = vec![[0.5, 0.0, 0.0]; 1000];
        let m = RunMetrics::compute(&t, &eta, &u, f64::INFINITY, 5.0, FLOOR_NOMINAL);
        // ‖η0‖ = 0.583 rad: band = max(0.02·0.583, 0.5°) = 0.0117 rad, so
        // e^{−3t} ≤ 0.02 at t = ln(50)/3 = 1.304 s; with the 2° floor
        // (0.0349 rad) e^{−3t} ≤ 0.0599 at t = 0.938 s.
        let ts = m.settling_time.unwrap();
        let exact = 50f64.ln() / 3.0;
        assert!((ts - exact).abs() < 0.011, "{ts} vs {exact}");
        assert!(m.success() && m.success_2deg());
        let exact2 = (0.34f64.sqrt() / FLOOR_NOISY).ln() / 3.0;
        assert!((m.settling_time_2deg.unwrap() - exact2).abs() < 0.011);
        assert_eq!(m.overshoot, [0.0; 3]);
        assert_eq!(m.settling_time_axis[2], Some(0.0));
        assert!((m.effort - 2.5).abs() < 1e-9);
        assert!(m.rms_after < 1e-6 && m.peak_after < 1e-6);
        assert!(m.finite);
        assert_eq!(m.u_mean_abs, Some(0.5 / 3.0));
        assert_eq!(m.u_tv, Some(0.0));
        // Settling measured only up to 1 s: at 1 s the error (0.029 rad)
        // is still outside the band, so it never settles in that window.
        let m1 = RunMetrics::compute(&t, &eta, &u, 1.0, 5.0, FLOOR_NOMINAL);
        assert_eq!(m1.settling_time, None);
    }

    #[test]
    fn a_diverging_run_never_settles() {
        let t = grid(3, 0.01);
        let eta = [[0.1, 0.0, 0.0], [f64::NAN, 0.0, 0.0], [0.0, 0.0, 0.0]];
        let m = RunMetrics::compute(&t, &eta, &[[0.0; 3]; 2], f64::INFINITY, 0.0, FLOOR_NOMINAL);
        assert!(!m.finite);
        assert_eq!(m.settling_time, None);
        assert!(!m.success());
    }
}
