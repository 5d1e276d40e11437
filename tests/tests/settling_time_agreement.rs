//! The trainer records eval_success / eval_settling_time during training
//! with its own allocation-free settling-time function; `rsddpg evaluate`
//! uses rsddpg-eval's. Both implement SPEC §4, and the learning curves are
//! only comparable with the evaluation tables if they agree exactly.

use rsddpg_eval::metrics;
use rsddpg_trainer::task;

/// A deterministic pseudo-random stream (splitmix64), so the test needs no RNG crate.
fn next(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

#[test]
fn trainer_and_eval_settling_times_agree() {
    let dt = 0.01;
    let mut s = 7u64;
    for case in 0..500 {
        let n = 2 + (next(&mut s) * 300.0) as usize;
        let decay = 1.0 + 20.0 * next(&mut s);
        let noise = 0.02 * next(&mut s);
        let eta: Vec<[f64; 3]> = (0..n)
            .map(|k| {
                let env = (-decay * k as f64 * dt).exp();
                let mut a = [0.0; 3];
                for v in &mut a {
                    *v = 0.5 * (next(&mut s) - 0.5) * env + noise * (next(&mut s) - 0.5);
                }
                a
            })
            .collect();
        let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        let norms: Vec<f64> = eta
            .iter()
            .map(|e| (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt())
            .collect();
        for floor_deg in [0.5f64, 2.0] {
            let floor = floor_deg.to_radians();
            let ours = task::settling_time(&norms, dt, floor);
            let theirs = metrics::settling_time(&t, &eta, floor).unwrap_or(f64::INFINITY);
            // Same sample index; the trainer multiplies k·dt, eval reads t[k].
            assert!(
                ours == theirs || (ours - theirs).abs() < 1e-12,
                "case {case}, floor {floor_deg}°: trainer {ours} vs eval {theirs}"
            );
        }
    }
}

#[test]
fn a_nan_counts_as_outside_the_band_in_both() {
    let eta = [[0.1, 0.0, 0.0], [f64::NAN, 0.0, 0.0], [0.0, 0.0, 0.0]];
    let norms = [0.1, f64::NAN, 0.0];
    let t = [0.0, 0.01, 0.02];
    let floor = 0.5f64.to_radians();
    assert_eq!(task::settling_time(&norms, 0.01, floor), 0.02);
    assert_eq!(metrics::settling_time(&t, &eta, floor), Some(0.02));
}
