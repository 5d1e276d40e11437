//! The time-optimal floor of a Monte Carlo start: the least settling time
//! any controller could reach under the torque limits, so that every
//! median in the report stands beside the physical limit (issue 26).
//!
//! The model is the plant's small-angle approximation: three decoupled
//! double integrators, angle error e_i with rate ω_i (the body rate) and
//! |ė_i| ≤ α_i = τ_max,i / I_i. It leaves out the gyroscopic coupling and
//! the Euler kinematics (both small near level, neither a help the
//! decoupled law could count on), so it is a reference, not a proof.
//! Settling in the band ‖η‖ ≤ δ needs every |e_i| ≤ δ, and staying there
//! needs each axis at rest inside it; so the floor of a start is the
//! largest over the axes of the time-optimal (bang-bang) time from
//! (e_i, ω_i) to a state of rest within [−δ, δ].

use rsddpg_eval::stats::sorted;

use crate::plant::{DEFAULT_INERTIA, DEFAULT_TAU_MAX};

/// The time-optimal time of ẍ = u, |u| ≤ a, from (x, v) to the origin at
/// rest: one switch on the curve x = −v·|v| / (2a).
pub fn double_integrator_time(x: f64, v: f64, a: f64) -> f64 {
    // s > 0: above the switching curve, brake with −a first.
    let s = x + v * v.abs() / (2.0 * a);
    if s > 0.0 {
        (v + 2.0 * (0.5 * v * v + a * x).sqrt()) / a
    } else if s < 0.0 {
        (-v + 2.0 * (0.5 * v * v - a * x).sqrt()) / a
    } else {
        v.abs() / a
    }
}

/// The least time from (e, w) to rest somewhere in [−band, band] (the
/// target sampled on 201 points and at e clamped into the band: the time
/// varies smoothly with it).
pub fn band_time(e: f64, w: f64, a: f64, band: f64) -> f64 {
    (0..=200)
        .map(|k| -band + 2.0 * band * f64::from(k) / 200.0)
        .chain([e.clamp(-band, band)])
        .map(|target| double_integrator_time(e - target, w, a))
        .fold(f64::INFINITY, f64::min)
}

/// The floor of one start x0 = (φ, θ, ψ, p, q, r) with the default
/// inertia and torque limits, band `band` rad.
pub fn floor_time(x0: &[f64; 6], band: f64) -> f64 {
    (0..3)
        .map(|i| {
            let a = DEFAULT_TAU_MAX[i] / DEFAULT_INERTIA[i];
            band_time(x0[i], x0[3 + i], a, band)
        })
        .fold(0.0, f64::max)
}

/// The floors of `states` for the band `band` rad, sorted.
pub fn floors(states: &[[f64; 6]], band: f64) -> Vec<f64> {
    sorted(states.iter().map(|x| floor_time(x, band)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bang-bang on ẍ = u from (x, v): −a·sign(s) until the switching
    /// curve, then the other sign to rest; the time it took (fine steps).
    fn simulate(mut x: f64, mut v: f64, a: f64) -> f64 {
        let h = 1e-5;
        let mut t = 0.0;
        let u0 = if x + v * v.abs() / (2.0 * a) > 0.0 {
            -a
        } else {
            a
        };
        let mut switched = false;
        while t < 10.0 {
            let s = x + v * v.abs() / (2.0 * a);
            if !switched && s * u0.signum() >= 0.0 && t > 0.0 {
                switched = true;
            }
            let u = if switched { -u0 } else { u0 };
            if switched && v.signum() != (v + u * h).signum() {
                return t + v.abs() / a;
            }
            x += v * h + 0.5 * u * h * h;
            v += u * h;
            t += h;
        }
        t
    }

    #[test]
    fn the_closed_form_is_the_bang_bang_time() {
        for (x, v, a) in [
            (0.5, 0.0, 26.7),
            (-0.5, 0.0, 26.7),
            (0.3, 1.0, 7.7),
            (0.3, -1.0, 7.7),
            (-0.2, 0.8, 10.0),
        ] {
            let t = double_integrator_time(x, v, a);
            let sim = simulate(x, v, a);
            assert!((t - sim).abs() < 1e-3, "({x}, {v}, {a}): {t} vs {sim}");
        }
        // From rest: 2·sqrt(|x| / a).
        let t = double_integrator_time(0.785, 0.0, 7.69);
        assert!((t - 2.0 * (0.785f64 / 7.69).sqrt()).abs() < 1e-12);
        assert_eq!(double_integrator_time(0.0, 0.0, 1.0), 0.0);
    }

    #[test]
    fn the_floor_is_the_slowest_axis_and_the_band_shortens_it() {
        let deg = std::f64::consts::PI / 180.0;
        let nominal = [30.0 * deg, -20.0 * deg, 45.0 * deg, 0.0, 0.0, 0.0];
        let yaw = DEFAULT_TAU_MAX[2] / DEFAULT_INERTIA[2];
        let t = floor_time(&nominal, 0.5 * deg);
        let want = double_integrator_time(44.5 * deg, 0.0, yaw);
        assert!((t - want).abs() < 1e-9, "{t} vs {want}");
        assert!(floor_time(&nominal, 2.0 * deg) < t);
        assert_eq!(floor_time(&[0.0; 6], 0.5 * deg), 0.0);
        // Inside the band at rest: already settled; moving: time to stop.
        assert_eq!(band_time(0.001, 0.0, 1.0, 0.01), 0.0);
        assert!(band_time(0.0, 1.0, 1.0, 0.01) > 0.9);
    }
}
