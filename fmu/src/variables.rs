//! The one variable table of the QuadrotorAttitude FMU (SPEC §1).
//!
//! Everything that names a variable — `modelDescription.xml`
//! ([`crate::model_description`]), the value-reference dispatch of the C API
//! ([`crate::instance`]), the by-name access of [`crate::model::Params`] and the
//! GUID ([`guid`]) — is derived from [`VARIABLES`], so they cannot drift apart.
//!
//! Invariants (tested below):
//! - `VARIABLES[i].id as usize == i`, and the value reference equals the
//!   0-based position in the table, so `vr` is unique across all types;
//! - the 1-based `ScalarVariable` index used in `<ModelStructure>` is `i + 1`;
//! - names are exactly SPEC §1's.

pub use rsddpg_fmi2::variables::{Causality, Initial, VarType, Variability};

/// Identifies one variable; `id as usize` is its position in [`VARIABLES`]
/// and `id as u32` its value reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum VarId {
    /// `u_x`: roll torque command, dimensionless (clipped to [-1, 1]; 1 = `tau_max_x`).
    UX = 0,
    /// `u_y`: pitch torque command, dimensionless (clipped to [-1, 1]; 1 = `tau_max_y`).
    UY,
    /// `u_z`: yaw torque command, dimensionless (clipped to [-1, 1]; 1 = `tau_max_z`).
    UZ,
    /// `d_x`: external roll disturbance [command units], added after the clip.
    DX,
    /// `d_y`: external pitch disturbance [command units], added after the clip.
    DY,
    /// `d_z`: external yaw disturbance [command units], added after the clip.
    DZ,
    /// `phi`: roll angle φ (ZYX Euler) \[rad\], in (−π, π].
    Phi,
    /// `theta`: pitch angle θ (ZYX Euler) \[rad\], in [−π/2, π/2].
    Theta,
    /// `psi`: yaw angle ψ (ZYX Euler) \[rad\], in (−π, π].
    Psi,
    /// `p`: body roll rate [rad/s].
    P,
    /// `q`: body pitch rate [rad/s].
    Q,
    /// `r`: body yaw rate [rad/s].
    R,
    /// `tau_x`: applied roll torque τx [N·m] at the current time.
    TauX,
    /// `tau_y`: applied pitch torque τy [N·m] at the current time.
    TauY,
    /// `tau_z`: applied yaw torque τz [N·m] at the current time.
    TauZ,
    /// `Ixx`: roll moment of inertia [kg·m²], > 0.
    Ixx,
    /// `Iyy`: pitch moment of inertia [kg·m²], > 0.
    Iyy,
    /// `Izz`: yaw moment of inertia [kg·m²], > 0.
    Izz,
    /// `tau_max_x`: roll torque authority [N·m], ≥ 0.
    TauMaxX,
    /// `tau_max_y`: pitch torque authority [N·m], ≥ 0.
    TauMaxY,
    /// `tau_max_z`: yaw torque authority [N·m], ≥ 0.
    TauMaxZ,
    /// `phi0`: initial roll angle \[rad\].
    Phi0,
    /// `theta0`: initial pitch angle \[rad\].
    Theta0,
    /// `psi0`: initial yaw angle \[rad\].
    Psi0,
    /// `p0`: initial body roll rate [rad/s].
    P0,
    /// `q0`: initial body pitch rate [rad/s].
    Q0,
    /// `r0`: initial body yaw rate [rad/s].
    R0,
    /// `internal_step`: longest RK4 sub-step \[s\], in [1e-5, 0.1].
    InternalStep,
    /// `disturbance_mode` (Integer, tunable): 0 none, 1 random, 2 periodic.
    DisturbanceMode,
    /// `disturbance_std` (tunable): random-mode standard deviation [command units], ≥ 0.
    DisturbanceStd,
    /// `disturbance_hold`: random-mode hold interval \[s\], ≥ 1e-4.
    DisturbanceHold,
    /// `disturbance_seed` (Integer): random-mode seed.
    DisturbanceSeed,
    /// `periodic_amplitude` (tunable): periodic-mode amplitude A [command units].
    PeriodicAmplitude,
    /// `periodic_frequency` (tunable): periodic-mode frequency f \[Hz\], ≥ 0.
    PeriodicFrequency,
    /// `disturbance_start` (tunable): onset t_on of disturbance modes 1 and 2 \[s\].
    DisturbanceStart,
    /// `actuator_dead_time`: the clipped command reaches the actuator this
    /// much later \[s\], in [0, 0.5].
    ActuatorDeadTime,
    /// `actuator_time_constant`: first-order actuator lag T \[s\], in [0, 1] (0 = none).
    ActuatorTimeConstant,
    /// `sensor_noise_angle`: σ of the noise on the measured angles \[rad\], in [0, 1].
    SensorNoiseAngle,
    /// `sensor_noise_rate`: σ of the noise on the measured rates [rad/s], in [0, 10].
    SensorNoiseRate,
    /// `sensor_noise_seed` (Integer): seed of the sensor noise.
    SensorNoiseSeed,
    /// `sensor_noise_hold`: sensor noise hold interval \[s\], in [1e-4, 1].
    SensorNoiseHold,
    /// `phi_meas`: measured roll angle \[rad\] (φ + noise, wrapped into (−π, π]).
    PhiMeas,
    /// `theta_meas`: measured pitch angle \[rad\] (θ + noise).
    ThetaMeas,
    /// `psi_meas`: measured yaw angle \[rad\] (ψ + noise, wrapped into (−π, π]).
    PsiMeas,
    /// `p_meas`: measured body roll rate [rad/s].
    PMeas,
    /// `q_meas`: measured body pitch rate [rad/s].
    QMeas,
    /// `r_meas`: measured body yaw rate [rad/s].
    RMeas,
}

/// Number of variables.
pub const NUM_VARIABLES: usize = 47;

use VarId as Id;
use Variability as V;

/// A command-unit input.
const fn input(id: VarId, name: &'static str, description: &'static str) -> Variable {
    Variable::input(id, name, "1", description)
}

/// A state output: no direct feedthrough, its initial value from parameters.
const fn state_output(
    id: VarId,
    name: &'static str,
    unit: &'static str,
    description: &'static str,
    initial_dependencies: &'static [VarId],
) -> Variable {
    Variable::output(id, name, unit, description, &[], initial_dependencies)
}

/// A measured output: the true value plus sensor noise, no direct feedthrough.
const fn meas_output(
    id: VarId,
    name: &'static str,
    unit: &'static str,
    description: &'static str,
    initial_dependencies: &'static [VarId],
) -> Variable {
    state_output(id, name, unit, description, initial_dependencies)
}

/// A torque output (direct feedthrough from its command and disturbance).
const fn torque_output(
    id: VarId,
    name: &'static str,
    description: &'static str,
    output_dependencies: &'static [VarId],
    initial_dependencies: &'static [VarId],
) -> Variable {
    Variable::output(
        id,
        name,
        "N.m",
        description,
        output_dependencies,
        initial_dependencies,
    )
}

/// A parameter of either type (an Integer one has no unit).
#[allow(clippy::too_many_arguments)]
const fn param(
    id: VarId,
    name: &'static str,
    ty: VarType,
    variability: Variability,
    start: f64,
    min: Option<f64>,
    max: Option<f64>,
    unit: Option<&'static str>,
    description: &'static str,
) -> Variable {
    Variable {
        ty,
        unit,
        ..Variable::parameter(id, name, variability, start, min, max, "", description)
    }
}

const EULER0: &[VarId] = &[Id::Phi0, Id::Theta0, Id::Psi0];
/// Parameters of the built-in disturbance generator (tau_* depends on them).
macro_rules! tau_init_deps {
    ($u:expr, $d:expr, $tmax:expr) => {
        &[
            $u,
            $d,
            $tmax,
            Id::DisturbanceMode,
            Id::DisturbanceStd,
            Id::DisturbanceHold,
            Id::DisturbanceSeed,
            Id::PeriodicAmplitude,
            Id::PeriodicFrequency,
            Id::DisturbanceStart,
            Id::ActuatorDeadTime,
            Id::ActuatorTimeConstant,
        ]
    };
}

/// What a measured angle's initial value depends on.
const ANGLE_MEAS0: &[VarId] = &[
    Id::Phi0,
    Id::Theta0,
    Id::Psi0,
    Id::SensorNoiseAngle,
    Id::SensorNoiseSeed,
    Id::SensorNoiseHold,
];
/// What a measured rate's initial value depends on (its rate's start, then
/// the noise parameters).
macro_rules! rate_meas0 {
    ($w0:expr) => {
        &[
            $w0,
            Id::SensorNoiseRate,
            Id::SensorNoiseSeed,
            Id::SensorNoiseHold,
        ]
    };
}

const R: VarType = VarType::Real;
const I: VarType = VarType::Integer;

/// The variable table, in `ScalarVariable` order. Defaults are SPEC §1's.
pub static VARIABLES: [Variable; NUM_VARIABLES] = [
    input(
        Id::UX,
        "u_x",
        "Roll torque command (clipped to [-1, 1]; 1 = tau_max_x)",
    ),
    input(
        Id::UY,
        "u_y",
        "Pitch torque command (clipped to [-1, 1]; 1 = tau_max_y)",
    ),
    input(
        Id::UZ,
        "u_z",
        "Yaw torque command (clipped to [-1, 1]; 1 = tau_max_z)",
    ),
    input(
        Id::DX,
        "d_x",
        "External roll disturbance, command units, added after the clip",
    ),
    input(
        Id::DY,
        "d_y",
        "External pitch disturbance, command units, added after the clip",
    ),
    input(
        Id::DZ,
        "d_z",
        "External yaw disturbance, command units, added after the clip",
    ),
    state_output(
        Id::Phi,
        "phi",
        "rad",
        "Roll angle (ZYX Euler), in (-pi, pi]",
        EULER0,
    ),
    state_output(
        Id::Theta,
        "theta",
        "rad",
        "Pitch angle (ZYX Euler), in [-pi/2, pi/2]",
        EULER0,
    ),
    state_output(
        Id::Psi,
        "psi",
        "rad",
        "Yaw angle (ZYX Euler), in (-pi, pi]",
        EULER0,
    ),
    state_output(Id::P, "p", "rad/s", "Body roll rate", &[Id::P0]),
    state_output(Id::Q, "q", "rad/s", "Body pitch rate", &[Id::Q0]),
    state_output(Id::R, "r", "rad/s", "Body yaw rate", &[Id::R0]),
    torque_output(
        Id::TauX,
        "tau_x",
        "Applied roll torque at the current time: tau_max_x (a_x + d_x + built-in disturbance), a the delayed, lagged command (with neither: u_x last set, clipped)",
        &[Id::UX, Id::DX],
        tau_init_deps!(Id::UX, Id::DX, Id::TauMaxX),
    ),
    torque_output(
        Id::TauY,
        "tau_y",
        "Applied pitch torque at the current time: tau_max_y (a_y + d_y + built-in disturbance), a the delayed, lagged command (with neither: u_y last set, clipped)",
        &[Id::UY, Id::DY],
        tau_init_deps!(Id::UY, Id::DY, Id::TauMaxY),
    ),
    torque_output(
        Id::TauZ,
        "tau_z",
        "Applied yaw torque at the current time: tau_max_z (a_z + d_z + built-in disturbance), a the delayed, lagged command (with neither: u_z last set, clipped)",
        &[Id::UZ, Id::DZ],
        tau_init_deps!(Id::UZ, Id::DZ, Id::TauMaxZ),
    ),
    param(
        Id::Ixx,
        "Ixx",
        R,
        V::Fixed,
        7.5e-3,
        None,
        None,
        Some("kg.m2"),
        "Roll moment of inertia (> 0)",
    ),
    param(
        Id::Iyy,
        "Iyy",
        R,
        V::Fixed,
        7.5e-3,
        None,
        None,
        Some("kg.m2"),
        "Pitch moment of inertia (> 0)",
    ),
    param(
        Id::Izz,
        "Izz",
        R,
        V::Fixed,
        1.3e-2,
        None,
        None,
        Some("kg.m2"),
        "Yaw moment of inertia (> 0)",
    ),
    param(
        Id::TauMaxX,
        "tau_max_x",
        R,
        V::Fixed,
        0.2,
        Some(0.0),
        None,
        Some("N.m"),
        "Roll torque authority (>= 0)",
    ),
    param(
        Id::TauMaxY,
        "tau_max_y",
        R,
        V::Fixed,
        0.2,
        Some(0.0),
        None,
        Some("N.m"),
        "Pitch torque authority (>= 0)",
    ),
    param(
        Id::TauMaxZ,
        "tau_max_z",
        R,
        V::Fixed,
        0.1,
        Some(0.0),
        None,
        Some("N.m"),
        "Yaw torque authority (>= 0)",
    ),
    param(
        Id::Phi0,
        "phi0",
        R,
        V::Fixed,
        0.0,
        None,
        None,
        Some("rad"),
        "Initial roll angle",
    ),
    param(
        Id::Theta0,
        "theta0",
        R,
        V::Fixed,
        0.0,
        None,
        None,
        Some("rad"),
        "Initial pitch angle",
    ),
    param(
        Id::Psi0,
        "psi0",
        R,
        V::Fixed,
        0.0,
        None,
        None,
        Some("rad"),
        "Initial yaw angle",
    ),
    param(
        Id::P0,
        "p0",
        R,
        V::Fixed,
        0.0,
        None,
        None,
        Some("rad/s"),
        "Initial roll rate",
    ),
    param(
        Id::Q0,
        "q0",
        R,
        V::Fixed,
        0.0,
        None,
        None,
        Some("rad/s"),
        "Initial pitch rate",
    ),
    param(
        Id::R0,
        "r0",
        R,
        V::Fixed,
        0.0,
        None,
        None,
        Some("rad/s"),
        "Initial yaw rate",
    ),
    param(
        Id::InternalStep,
        "internal_step",
        R,
        V::Fixed,
        0.0025,
        Some(1e-5),
        Some(0.1),
        Some("s"),
        "Longest RK4 sub-step (1e-5 .. 0.1)",
    ),
    param(
        Id::DisturbanceMode,
        "disturbance_mode",
        I,
        V::Tunable,
        0.0,
        Some(0.0),
        Some(2.0),
        None,
        "Built-in disturbance: 0 none, 1 random (held Gaussian), 2 periodic (sine)",
    ),
    param(
        Id::DisturbanceStd,
        "disturbance_std",
        R,
        V::Tunable,
        0.1,
        Some(0.0),
        None,
        Some("1"),
        "Standard deviation of the random disturbance, command units (>= 0)",
    ),
    param(
        Id::DisturbanceHold,
        "disturbance_hold",
        R,
        V::Fixed,
        0.01,
        Some(1e-4),
        None,
        Some("s"),
        "Hold interval of the random disturbance, grid counted from t = 0 (>= 1e-4)",
    ),
    param(
        Id::DisturbanceSeed,
        "disturbance_seed",
        I,
        V::Fixed,
        0.0,
        None,
        None,
        None,
        "Seed of the random disturbance",
    ),
    param(
        Id::PeriodicAmplitude,
        "periodic_amplitude",
        R,
        V::Tunable,
        1.0,
        None,
        None,
        Some("1"),
        "Amplitude of the periodic disturbance, command units",
    ),
    param(
        Id::PeriodicFrequency,
        "periodic_frequency",
        R,
        V::Tunable,
        1.0,
        Some(0.0),
        None,
        Some("Hz"),
        "Frequency of the periodic disturbance (>= 0)",
    ),
    param(
        Id::DisturbanceStart,
        "disturbance_start",
        R,
        V::Tunable,
        0.0,
        None,
        None,
        Some("s"),
        "Time from which the built-in disturbance is active",
    ),
    param(
        Id::ActuatorDeadTime,
        "actuator_dead_time",
        R,
        V::Fixed,
        0.0,
        Some(0.0),
        Some(0.5),
        Some("s"),
        "Actuator dead time: the clipped command reaches the actuator this much later (0 .. 0.5; exact for any value)",
    ),
    param(
        Id::ActuatorTimeConstant,
        "actuator_time_constant",
        R,
        V::Fixed,
        0.0,
        Some(0.0),
        Some(1.0),
        Some("s"),
        "First-order actuator lag between the delayed command and the torque command (0 .. 1; 0 = none)",
    ),
    param(
        Id::SensorNoiseAngle,
        "sensor_noise_angle",
        R,
        V::Fixed,
        0.0,
        Some(0.0),
        Some(1.0),
        Some("rad"),
        "Standard deviation of the Gaussian noise on phi_meas, theta_meas, psi_meas (0 .. 1)",
    ),
    param(
        Id::SensorNoiseRate,
        "sensor_noise_rate",
        R,
        V::Fixed,
        0.0,
        Some(0.0),
        Some(10.0),
        Some("rad/s"),
        "Standard deviation of the Gaussian noise on p_meas, q_meas, r_meas (0 .. 10)",
    ),
    param(
        Id::SensorNoiseSeed,
        "sensor_noise_seed",
        I,
        V::Fixed,
        0.0,
        None,
        None,
        None,
        "Seed of the sensor noise (independent of disturbance_seed)",
    ),
    param(
        Id::SensorNoiseHold,
        "sensor_noise_hold",
        R,
        V::Fixed,
        0.01,
        Some(1e-4),
        Some(1.0),
        Some("s"),
        "Hold interval of the sensor noise, grid counted from t = 0 (1e-4 .. 1)",
    ),
    meas_output(
        Id::PhiMeas,
        "phi_meas",
        "rad",
        "Measured roll angle: phi + noise, wrapped into (-pi, pi]",
        ANGLE_MEAS0,
    ),
    meas_output(
        Id::ThetaMeas,
        "theta_meas",
        "rad",
        "Measured pitch angle: theta + noise",
        ANGLE_MEAS0,
    ),
    meas_output(
        Id::PsiMeas,
        "psi_meas",
        "rad",
        "Measured yaw angle: psi + noise, wrapped into (-pi, pi]",
        ANGLE_MEAS0,
    ),
    meas_output(
        Id::PMeas,
        "p_meas",
        "rad/s",
        "Measured body roll rate: p + noise",
        rate_meas0!(Id::P0),
    ),
    meas_output(
        Id::QMeas,
        "q_meas",
        "rad/s",
        "Measured body pitch rate: q + noise",
        rate_meas0!(Id::Q0),
    ),
    meas_output(
        Id::RMeas,
        "r_meas",
        "rad/s",
        "Measured body yaw rate: r + noise",
        rate_meas0!(Id::R0),
    ),
];

rsddpg_fmi2::plant_table!(VarId, VARIABLES, b"QuadrotorAttitude/fmi2/cs/v1");

/// Units used in the table: (name, SI base-unit exponents kg, m, s, rad).
pub const UNITS: &[(&str, [i32; 4])] = &[
    ("1", [0, 0, 0, 0]),
    ("rad", [0, 0, 0, 1]),
    ("rad/s", [0, 0, -1, 1]),
    ("N.m", [1, 2, -2, 0]),
    ("kg.m2", [1, 2, 0, 0]),
    ("s", [0, 0, 1, 0]),
    ("Hz", [0, 0, -1, 0]),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_the_spec_names() {
        let names: Vec<_> = VARIABLES.iter().map(|v| v.name).collect();
        let spec = [
            "u_x",
            "u_y",
            "u_z",
            "d_x",
            "d_y",
            "d_z",
            "phi",
            "theta",
            "psi",
            "p",
            "q",
            "r",
            "tau_x",
            "tau_y",
            "tau_z",
            "Ixx",
            "Iyy",
            "Izz",
            "tau_max_x",
            "tau_max_y",
            "tau_max_z",
            "phi0",
            "theta0",
            "psi0",
            "p0",
            "q0",
            "r0",
            "internal_step",
            "disturbance_mode",
            "disturbance_std",
            "disturbance_hold",
            "disturbance_seed",
            "periodic_amplitude",
            "periodic_frequency",
            "disturbance_start",
            "actuator_dead_time",
            "actuator_time_constant",
            "sensor_noise_angle",
            "sensor_noise_rate",
            "sensor_noise_seed",
            "sensor_noise_hold",
            "phi_meas",
            "theta_meas",
            "psi_meas",
            "p_meas",
            "q_meas",
            "r_meas",
        ];
        assert_eq!(names, spec);
    }

    #[test]
    fn the_table_is_valid_and_integers_are_whole() {
        assert_eq!(
            rsddpg_fmi2::table::check_table(&VARIABLES, UNITS),
            Vec::<String>::new()
        );
        assert_eq!(by_vr(NUM_VARIABLES as u32 - 1).unwrap().id, VarId::RMeas);
        for v in VARIABLES.iter().filter(|v| v.ty == VarType::Integer) {
            assert!(v.unit.is_none());
            assert_eq!(v.start.unwrap().fract(), 0.0);
        }
    }
}
