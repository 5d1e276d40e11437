//! Seeded, counter-based noise on a hold grid, shared by the plants' real
//! loop (sensor noise, random disturbances). Not FMI machinery, but the one home of what every rsddpg
//! plant draws, so that a plant crate keeps one dependency and no FMU
//! re-implements it.
//!
//! A draw is a pure function of `(domain, seed, k, channel)`: `k` is the
//! index of the hold interval `[k·hold, (k+1)·hold)` of the time axis
//! ([`hold_index`], a boundary within [`time_tolerance`] belonging to the
//! interval it starts), so the value at a time does not depend on how an
//! importer chose its communication steps, and an FMU state needs no
//! generator state. Each plant stream has its own `domain` word, so no two
//! streams replay each other's draws.

use std::f64::consts::PI;

use crate::time_tolerance;

/// Index k of the hold interval [k·hold, (k+1)·hold) containing `t`; a time
/// within [`time_tolerance`] of a boundary is taken as that boundary.
pub fn hold_index(t: f64, hold: f64) -> i64 {
    let x = t / hold;
    let r = x.round();
    if (t - r * hold).abs() <= time_tolerance(t) {
        r as i64
    } else {
        x.floor() as i64
    }
}

/// splitmix64's finaliser: a bijective 64-bit mixer.
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Counter-based uniform bits for (domain, seed, k, stream).
pub fn hash3(domain: u64, seed: i32, k: i64, stream: u64) -> u64 {
    const GOLDEN: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut h = mix64((seed as u32 as u64).wrapping_add(GOLDEN) ^ domain);
    h = mix64(h ^ (k as u64).wrapping_mul(GOLDEN));
    mix64(h ^ stream.wrapping_add(1).wrapping_mul(0xd6e8_feb8_6659_fd93))
}

/// Standard normal for (domain, seed, k, channel) by Box–Muller on two
/// hashed uniforms (streams `2·channel` and `2·channel + 1`).
pub fn gaussian(domain: u64, seed: i32, k: i64, channel: u64) -> f64 {
    const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
    let u1 = ((hash3(domain, seed, k, 2 * channel) >> 11) + 1) as f64 * SCALE; // (0, 1]
    let u2 = (hash3(domain, seed, k, 2 * channel + 1) >> 11) as f64 * SCALE; // [0, 1)
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hold_index_boundaries_belong_to_the_interval_they_start() {
        assert_eq!(hold_index(0.03, 0.01), 3);
        assert_eq!(hold_index(0.01 + 0.01 + 0.01, 0.01), 3);
        assert_eq!(hold_index(0.0295, 0.01), 2);
        assert_eq!(hold_index(-0.005, 0.01), -1);
    }

    #[test]
    fn gaussian_moments_and_domains() {
        let n = 20_000;
        let z: Vec<f64> = (0..n).map(|k| gaussian(7, 1, k, 0)).collect();
        let mean = z.iter().sum::<f64>() / n as f64;
        let var = z.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(
            mean.abs() < 0.03 && (var - 1.0).abs() < 0.05,
            "{mean} {var}"
        );
        assert_ne!(gaussian(0, 1, 5, 0), gaussian(1, 1, 5, 0));
    }
}
