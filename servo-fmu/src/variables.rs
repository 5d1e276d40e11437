//! The one variable table of the ServoMotor FMU.
//!
//! Everything that names a variable — `modelDescription.xml`
//! ([`crate::model_description`]), the value-reference dispatch of the C API
//! ([`crate::instance`]), the by-name access and the defaults of
//! [`crate::model::Params`], and the GUID ([`guid`]) — is derived from
//! [`VARIABLES`], so they cannot drift apart.
//!
//! Invariants (tested below): `VARIABLES[i].id as usize == i`, the value
//! reference equals the 0-based position, and the 1-based `ScalarVariable`
//! index used in `<ModelStructure>` is `i + 1`.

pub use rsddpg_fmi2::variables::{Causality, Initial, VarType, Variability};

/// Identifies one variable; `id as usize` is its position in [`VARIABLES`]
/// and `id as u32` its value reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum VarId {
    /// `u`: voltage command, dimensionless (clipped to [−1, 1]; 1 = `v_max`).
    U = 0,
    /// `tau_load`: load torque disturbance [N·m], opposing positive motion.
    TauLoad,
    /// `theta`: shaft angle θ \[rad\] (multi-turn, not wrapped).
    Theta,
    /// `omega`: shaft speed ω [rad/s].
    Omega,
    /// `tau_motor`: applied motor torque K·(V − K·ω)/R [N·m] at the current time.
    TauMotor,
    /// `theta_meas`: measured angle θ + noise \[rad\].
    ThetaMeas,
    /// `omega_meas`: measured speed ω + noise [rad/s].
    OmegaMeas,
    /// `J`: rotor + load inertia [kg·m²], > 0.
    J,
    /// `b`: viscous friction coefficient [N·m·s/rad], ≥ 0.
    B,
    /// `tau_c`: Coulomb (and breakaway) friction torque [N·m], ≥ 0.
    TauC,
    /// `K`: motor torque / back-EMF constant [N·m/A = V·s/rad], > 0.
    K,
    /// `R`: armature resistance \[Ω\], > 0.
    R,
    /// `v_max`: supply voltage at |u| = 1 \[V\], > 0.
    VMax,
    /// `dead_zone`: command dead zone δ, in [0, 0.9].
    DeadZone,
    /// `theta0`: initial angle \[rad\].
    Theta0,
    /// `omega0`: initial speed [rad/s].
    Omega0,
    /// `internal_step`: longest RK4 sub-step \[s\], in [1e-5, 0.1].
    InternalStep,
    /// `sensor_noise_theta`: σ of the noise on `theta_meas` \[rad\], in [0, 1].
    SensorNoiseTheta,
    /// `sensor_noise_omega`: σ of the noise on `omega_meas` [rad/s], in [0, 100].
    SensorNoiseOmega,
    /// `sensor_noise_seed` (Integer): seed of the sensor noise.
    SensorNoiseSeed,
    /// `sensor_noise_hold`: sensor noise hold interval \[s\], in [1e-4, 1].
    SensorNoiseHold,
}

/// Number of variables.
pub const NUM_VARIABLES: usize = 21;

use VarId as Id;
use Variability as V;

/// A fixed Real parameter.
const fn param(
    id: VarId,
    name: &'static str,
    start: f64,
    min: Option<f64>,
    max: Option<f64>,
    unit: &'static str,
    description: &'static str,
) -> Variable {
    Variable::parameter(id, name, V::Fixed, start, min, max, unit, description)
}

/// What `tau_motor` depends on initially: the command, the speed's start
/// and the drive parameters.
const TAU0: &[VarId] = &[Id::U, Id::K, Id::R, Id::VMax, Id::DeadZone, Id::Omega0];
const THETA_MEAS0: &[VarId] = &[
    Id::Theta0,
    Id::SensorNoiseTheta,
    Id::SensorNoiseSeed,
    Id::SensorNoiseHold,
];
const OMEGA_MEAS0: &[VarId] = &[
    Id::Omega0,
    Id::SensorNoiseOmega,
    Id::SensorNoiseSeed,
    Id::SensorNoiseHold,
];

/// The variable table, in `ScalarVariable` order. The start values are the
/// model's defaults (a small lab servo; why each was chosen:
/// [`crate::model::Params`]).
pub static VARIABLES: [Variable; NUM_VARIABLES] = [
    Variable::input(Id::U, "u", "1", "Voltage command (clipped to [-1, 1]; 1 = v_max; dead zone |u| <= dead_zone gives no torque)"),
    Variable::input(Id::TauLoad, "tau_load", "N.m", "Load torque disturbance, opposing positive motion"),
    Variable::output(Id::Theta, "theta", "rad", "Shaft angle (multi-turn, not wrapped)", &[], &[Id::Theta0]),
    Variable::output(Id::Omega, "omega", "rad/s", "Shaft speed", &[], &[Id::Omega0]),
    Variable::output(
        Id::TauMotor,
        "tau_motor",
        "N.m",
        "Applied motor torque K (V - K omega) / R at the current time, V = v_max times the dead-zoned, clipped u last set",
        &[Id::U],
        TAU0,
    ),
    Variable::output(Id::ThetaMeas, "theta_meas", "rad", "Measured angle: theta + noise", &[], THETA_MEAS0),
    Variable::output(Id::OmegaMeas, "omega_meas", "rad/s", "Measured speed: omega + noise", &[], OMEGA_MEAS0),
    param(Id::J, "J", 4e-4, None, None, "kg.m2", "Rotor + load inertia (> 0)"),
    param(Id::B, "b", 1e-5, Some(0.0), None, "N.m.s/rad", "Viscous friction coefficient (>= 0)"),
    param(Id::TauC, "tau_c", 2e-3, Some(0.0), None, "N.m", "Coulomb friction torque, also the breakaway torque of stiction (>= 0)"),
    param(Id::K, "K", 0.02, None, None, "N.m/A", "Motor torque constant = back-EMF constant in V.s/rad (> 0)"),
    param(Id::R, "R", 4.0, None, None, "Ohm", "Armature resistance (> 0)"),
    param(Id::VMax, "v_max", 6.0, None, None, "V", "Supply voltage at |u| = 1 (> 0)"),
    param(Id::DeadZone, "dead_zone", 0.05, Some(0.0), Some(0.9), "1", "Command dead zone: |u| <= dead_zone gives 0 V; outside, the command is shifted by it (0 .. 0.9)"),
    param(Id::Theta0, "theta0", 0.0, None, None, "rad", "Initial angle"),
    param(Id::Omega0, "omega0", 0.0, None, None, "rad/s", "Initial speed"),
    param(Id::InternalStep, "internal_step", 0.001, Some(1e-5), Some(0.1), "s", "Longest RK4 sub-step (1e-5 .. 0.1)"),
    param(Id::SensorNoiseTheta, "sensor_noise_theta", 0.0, Some(0.0), Some(1.0), "rad", "Standard deviation of the Gaussian noise on theta_meas (0 .. 1)"),
    param(Id::SensorNoiseOmega, "sensor_noise_omega", 0.0, Some(0.0), Some(100.0), "rad/s", "Standard deviation of the Gaussian noise on omega_meas (0 .. 100)"),
    Variable::integer_parameter(Id::SensorNoiseSeed, "sensor_noise_seed", V::Fixed, 0, None, None, "Seed of the sensor noise"),
    param(Id::SensorNoiseHold, "sensor_noise_hold", 0.01, Some(1e-4), Some(1.0), "s", "Hold interval of the sensor noise, grid counted from t = 0 (1e-4 .. 1)"),
];

rsddpg_fmi2::plant_table!(VarId, VARIABLES, b"ServoMotor/fmi2/cs/v1");

/// Units used in the table: (name, SI base-unit exponents kg, m, s, rad).
/// The electrical units (V, Ohm, N.m/A) involve the ampere, which the
/// shared writer's four exponents do not carry: they are declared by name
/// only (a `<Unit>` without `<BaseUnit>`, which the schema allows).
pub const UNITS: &[(&str, [i32; 4])] = &[
    ("1", [0, 0, 0, 0]),
    ("rad", [0, 0, 0, 1]),
    ("rad/s", [0, 0, -1, 1]),
    ("N.m", [1, 2, -2, 0]),
    ("N.m.s/rad", [1, 2, -1, -1]),
    ("kg.m2", [1, 2, 0, 0]),
    ("s", [0, 0, 1, 0]),
    ("N.m/A", [0, 0, 0, 0]),
    ("Ohm", [0, 0, 0, 0]),
    ("V", [0, 0, 0, 0]),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_valid_and_parameters_are_fixed() {
        assert_eq!(
            rsddpg_fmi2::table::check_table(&VARIABLES, UNITS),
            Vec::<String>::new()
        );
        for v in &VARIABLES {
            if v.causality == Causality::Parameter {
                assert_eq!(v.variability, Variability::Fixed, "{}", v.name);
            }
        }
    }
}
