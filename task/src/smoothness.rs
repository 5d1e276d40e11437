//! The command's smoothness (SPEC §4 "The real loop"), on every scenario:
//! a law that settles by chattering at full torque has not beaten classical
//! control.
//!
//! Both look at the commands u_k the controller issued (u_k held on
//! [t_k, t_k+1), fractions of full authority) with t_k in the window
//! [[`SMOOTHNESS_FROM`], [`SMOOTHNESS_TO`]) = [5, 10) s, the steady state
//! of a 10 s episode:
//! - [`u_mean_abs`]: the mean over those steps and the axes of |u_k,i|
//!   (steady-state effort; 0 for a settled noise-free loop);
//! - [`u_tv`]: the total variation Σ_k ‖u_k − u_(k−1)‖₁ over those k,
//!   divided by the window's length (the steps' total duration, 5 s for the
//!   full window): per second. The first term reaches back to the last
//!   command before the window.
//!
//! `None` when no command falls in the window (an episode shorter than
//! 5 s).

/// Start of the smoothness window, s.
pub const SMOOTHNESS_FROM: f64 = 5.0;
/// End (exclusive) of the smoothness window, s.
pub const SMOOTHNESS_TO: f64 = 10.0;

/// Whether a command issued at `t` (s) falls in the smoothness window
/// (with the 1e-9 s tolerance of [`u_mean_abs`] and [`u_tv`]).
pub fn in_window(t: f64) -> bool {
    (SMOOTHNESS_FROM - 1e-9..SMOOTHNESS_TO - 1e-9).contains(&t)
}

/// The steps k with t_k in the window (a 1e-9 s tolerance keeps grid times
/// like 4.999999999 inside), as a range over `u`.
fn window(t: &[f64], n: usize) -> std::ops::Range<usize> {
    let from = (0..n).find(|&k| in_window(t[k])).unwrap_or(n);
    let to = (from..n).find(|&k| !in_window(t[k])).unwrap_or(n);
    from..to
}

/// Mean |u_k,i| over the window's steps and the axes; `t` holds the sample
/// times (at least one per command), `u` the commands.
pub fn u_mean_abs<const A: usize>(t: &[f64], u: &[[f64; A]]) -> Option<f64> {
    let w = window(t, u.len().min(t.len()));
    if w.is_empty() || A == 0 {
        return None;
    }
    let n = (w.len() * A) as f64;
    Some(u[w].iter().flatten().map(|v| v.abs()).sum::<f64>() / n)
}

/// Σ_k ‖u_k − u_(k−1)‖₁ over the window's steps, per second of the window
/// (its steps' total duration t_(k+1) − t_k; the last step of a record
/// without a closing sample counts the previous step's length).
pub fn u_tv<const A: usize>(t: &[f64], u: &[[f64; A]]) -> Option<f64> {
    let w = window(t, u.len().min(t.len()));
    if w.is_empty() {
        return None;
    }
    let mut tv = 0.0;
    let mut span = 0.0;
    for k in w {
        if k > 0 {
            tv += u[k]
                .iter()
                .zip(&u[k - 1])
                .map(|(a, b)| (a - b).abs())
                .sum::<f64>();
        }
        span += match (t.get(k + 1), k.checked_sub(1)) {
            (Some(next), _) => next - t[k],
            (None, Some(prev)) => t[k] - t[prev],
            (None, None) => 0.0,
        };
    }
    (span > 0.0).then(|| tv / span)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|k| k as f64 * dt).collect()
    }

    #[test]
    fn a_constant_command_has_its_size_and_no_variation() {
        let t = grid(1001, 0.01);
        let u = vec![[0.1, -0.2, 0.0]; 1000];
        assert!((u_mean_abs(&t, &u).unwrap() - 0.1).abs() < 1e-15);
        assert_eq!(u_tv(&t, &u), Some(0.0));
    }

    #[test]
    fn chattering_counts_every_switch_in_the_window_only() {
        // ±1 on one axis, switching every step from t = 5 s: 500 steps in
        // [5, 10), 500 switches of size 2 (the first from the 0 before) →
        // TV = 1000 / 5 s = 200 /s; |u| = 1/3 (one axis of three). Before
        // 5 s the command is large but steady: it does not count.
        let t = grid(1001, 0.01);
        let u: Vec<[f64; 3]> = (0..1000)
            .map(|k| {
                if k < 500 {
                    [0.0, 0.9, 0.0]
                } else if k % 2 == 0 {
                    [1.0, 0.0, 0.0]
                } else {
                    [-1.0, 0.0, 0.0]
                }
            })
            .collect();
        assert!((u_mean_abs(&t, &u).unwrap() - 1.0 / 3.0).abs() < 1e-12);
        // The first step in the window: |1 − 0| + |0 − 0.9| = 1.9, then
        // 499 switches of 2.
        let tv = u_tv(&t, &u).unwrap();
        assert!((tv - (1.9 + 499.0 * 2.0) / 5.0).abs() < 1e-9, "{tv}");
    }

    #[test]
    fn a_short_record_has_no_window() {
        let t = grid(301, 0.01);
        let u = vec![[1.0, 0.0, 0.0]; 300];
        assert_eq!(u_mean_abs(&t, &u), None);
        assert_eq!(u_tv(&t, &u), None);
    }
}
