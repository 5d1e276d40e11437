//! The QuadrotorAttitude plant as the MDP of SPEC §2 sees it: which FMU
//! variables are observed, actuated and initialised, and the control step.
//! (The generic FMI importer, `rsddpg-harness`, knows no quadrotor: this is
//! where its [`EnvSpec`] for this plant is made.)

use rsddpg_harness::EnvSpec;

/// 1° in rad.
pub const DEG: f64 = std::f64::consts::PI / 180.0;

/// Observed outputs, in observation order: the plant's measured attitude
/// η = (φ, θ, ψ) rad and rates ω = (p, q, r) rad/s — the true values plus
/// the sensor noise (`sensor_noise_angle`, `sensor_noise_rate`; at the
/// defaults, σ = 0, they equal [`STATE`] bit for bit). What a controller sees.
pub const OBS: [&str; 6] = [
    "phi_meas",
    "theta_meas",
    "psi_meas",
    "p_meas",
    "q_meas",
    "r_meas",
];
/// The true state, in observation order: what the reward and every metric
/// score ([`OBS`] without the sensor noise).
pub const STATE: [&str; 6] = ["phi", "theta", "psi", "p", "q", "r"];
/// Actuated inputs, in action order (dimensionless, [−1, 1]).
pub const ACT: [&str; 3] = ["u_x", "u_y", "u_z"];
/// The parameters that receive the initial state x0, in x0 (= observation) order.
pub const X0_PARAMS: [&str; 6] = ["phi0", "theta0", "psi0", "p0", "q0", "r0"];
/// The applied-torque outputs τ (N·m), in axis order.
pub const TORQUE: [&str; 3] = ["tau_x", "tau_y", "tau_z"];
/// The inertia parameters (kg·m²), in axis order.
pub const INERTIA: [&str; 3] = ["Ixx", "Iyy", "Izz"];
/// The plant's default inertia (Ixx, Iyy, Izz), kg·m² (SPEC §1).
pub const DEFAULT_INERTIA: [f64; 3] = [7.5e-3, 7.5e-3, 1.3e-2];
/// The control (communication) step of the MDP, s.
pub const DT: f64 = 0.01;
/// The episode length, s (1000 control steps; no early termination).
pub const EPISODE_TIME: f64 = 10.0;

/// The nominal initial state (30°, −20°, 45°, 0, 0, 0) of SPEC §4.
pub const NOMINAL_X0: [f64; 6] = [30.0 * DEG, -20.0 * DEG, 45.0 * DEG, 0.0, 0.0, 0.0];
/// The initial-state scale c = (30°, 30°, 45°, 1, 1, 1 rad/s) of SPEC §2:
/// x0 = λ · c ⊙ U(−1, 1)⁶, and the network input is obs / c.
pub const STATE_SCALE: [f64; 6] = [30.0 * DEG, 30.0 * DEG, 45.0 * DEG, 1.0, 1.0, 1.0];

/// SPEC §2 on QuadrotorAttitude as an [`EnvSpec`]: observe [`OBS`],
/// actuate [`ACT`], start from [`X0_PARAMS`], step [`DT`].
pub fn env_spec() -> EnvSpec {
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    EnvSpec {
        obs: s(&OBS),
        state: s(&STATE),
        act: s(&ACT),
        x0_params: s(&X0_PARAMS),
        dt: DT,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spec_is_the_tables() {
        let s = env_spec();
        assert_eq!(s.obs, OBS);
        assert_eq!(s.state, STATE);
        for (o, x) in OBS.iter().zip(STATE) {
            assert_eq!(*o, format!("{x}_meas"), "the measured value of each state");
        }
        assert_eq!(s.act, ACT);
        assert_eq!(s.x0_params.len(), s.obs.len());
        assert_eq!(s.dt, 0.01);
        assert!((EPISODE_TIME / DT - 1000.0).abs() < 1e-9);
    }
}
