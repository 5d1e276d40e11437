//! The safe ServoMotor model: a DC motor position servo with the three
//! nonlinearities that make it hard for a linear controller — actuator
//! saturation, an input dead zone and Coulomb friction with stiction — plus
//! a load-torque input and sensor noise on the measured outputs. No FFI
//! here; [`crate::instance`] wraps it for the C API.
//!
//! ```
//! use servo_motor::model::{Model, Params};
//! let mut m = Model::new(Params::default()).unwrap();
//! m.set_u(0.5).unwrap();
//! for _ in 0..100 {
//!     m.do_step(0.01).unwrap();
//! }
//! assert!(m.theta() > 0.0 && m.omega() > 0.0);
//! ```
//!
//! # Equations
//! State θ \[rad\], ω [rad/s] (the armature inductance is neglected: the
//! electrical time constant L/R is far below the mechanical one, so the
//! current is algebraic, i = (V − K·ω)/R).
//!
//! ```text
//! e      = clip(u, −1, 1)                                   saturation
//! u_eff  = 0                       if |e| ≤ δ               dead zone
//!        = e − δ·sign(e)           otherwise (continuous at |e| = δ)
//! V      = v_max · u_eff
//! τ_m    = K · (V − K·ω) / R                                motor torque (output tau_motor)
//! τ_d    = τ_m − b·ω − τ_load                               everything but Coulomb friction
//! θ̇      = ω
//! J ω̇    = τ_d − τ_c · sign(ω)                              sliding (ω ≠ 0)
//! ```
//!
//! # Stiction: a stick/slip switch per sub-step
//! The shaft is *stuck* exactly when ω = 0.0. At the start of every RK4
//! piece the mode is decided once: stuck with |τ_d(0)| ≤ τ_c → it stays
//! stuck for the whole piece (θ held, ω = 0 exactly, no integration);
//! stuck with |τ_d(0)| > τ_c → it breaks away in the direction s =
//! sign(τ_d(0)); sliding → s = sign(ω). Within a piece the friction torque
//! is the constant τ_c·s, so the right-hand side is smooth and RK4 keeps
//! its order. If ω reaches zero or changes sign inside a piece, the
//! crossing time is located by bisection (52 halvings of the piece, each an
//! RK4 step from the piece's start), the state is put there with ω = 0.0
//! (stuck), and the rest of the sub-step starts a new piece from that
//! state. With the inputs held over a step, τ_d decreases strictly with ω
//! (dτ_d/dω = −(K²/R + b) < 0), so after a breakaway ω moves away from zero
//! toward its terminal speed and cannot cross back within the same held
//! inputs: the integrator never chatters around ω = 0, and a sub-step has at
//! most three pieces (slide to a stop, stuck or break away the other way).
//! Sub-step boundaries are a split of the communication step into equal
//! parts no longer than `internal_step`, so the trajectory depends on the
//! importer's step only through round-off (tested).

use std::fmt;

use rsddpg_fmi2::noise::{self, hold_index};

use crate::variables::{Causality, VarId, VarType, VARIABLES};

// The outputs in the FMU's output order: `OUT_X` is the position of X in
// [`Model::outputs`].
rsddpg_fmi2::plant_outputs! { VarId:
    OUT_THETA = Theta, OUT_OMEGA = Omega, OUT_TAU_MOTOR = TauMotor,
    OUT_THETA_MEAS = ThetaMeas, OUT_OMEGA_MEAS = OmegaMeas,
}

/// The hash domain of the servo's sensor noise ("SERV" in the high word):
/// its own stream, distinct from the quadrotor's domains.
pub const SENSOR_DOMAIN: u64 = 0x5345_5256_0000_0000;

/// Bisection halvings that locate a stop inside an RK4 piece (the piece
/// length shrinks to 2⁻⁵² of itself: below the round-off of the time).
const STOP_BISECTIONS: u32 = 52;

/// All plant parameters. `Default` is the variable table's start values
/// (the one home of the defaults): a small lab servo — a 6 V motor with
/// K = 0.02 N·m/A, R = 4 Ω driving J = 4e-4 kg·m² (rotor + load disc), so
/// the stall torque is 0.03 N·m (75 rad/s² of authority), the no-load
/// speed 300 rad/s and the mechanical time constant J·R/K² = 4 s; Coulomb
/// friction 2e-3 N·m (6.7 % of the stall torque: the shaft sticks when the
/// command is within ≈ 0.12 of zero, dead zone included) and a 5 % dead
/// zone. A 1 rad step is then a saturating manoeuvre (bang-bang needs
/// ≈ 0.25 s) that the task-tuned PID (`rsddpg_controller::ServoPid`)
/// settles in 0.34 s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Inertia J [kg·m²], > 0. Default 4e-4.
    pub j: f64,
    /// Viscous friction b [N·m·s/rad], ≥ 0. Default 1e-5 (a tenth of the
    /// back-EMF damping K²/R = 1e-4).
    pub b: f64,
    /// Coulomb friction τ_c [N·m], ≥ 0; also the breakaway torque. Default 2e-3.
    pub tau_c: f64,
    /// Motor constant K [N·m/A = V·s/rad], > 0. Default 0.02.
    pub k: f64,
    /// Armature resistance R \[Ω\], > 0. Default 4.
    pub r: f64,
    /// Supply voltage at |u| = 1 \[V\], > 0. Default 6.
    pub v_max: f64,
    /// Command dead zone δ, in [0, 0.9]. Default 0.05.
    pub dead_zone: f64,
    /// Initial angle θ0 \[rad\]. Default 0.
    pub theta0: f64,
    /// Initial speed ω0 [rad/s]. Default 0 (stuck).
    pub omega0: f64,
    /// Longest RK4 sub-step \[s\], in [1e-5, 0.1]. Default 1e-3 (10 per
    /// 0.01 s control step; the mechanical dynamics are ≥ 20 ms).
    pub internal_step: f64,
    /// σ of the noise on `theta_meas` \[rad\], in [0, 1]. Default 0.
    pub sensor_noise_theta: f64,
    /// σ of the noise on `omega_meas` [rad/s], in [0, 100]. Default 0.
    pub sensor_noise_omega: f64,
    /// Seed of the sensor noise.
    pub sensor_noise_seed: i32,
    /// Sensor noise hold interval \[s\], in [1e-4, 1]: one draw per
    /// interval [k·hold, (k+1)·hold). Default 0.01 (one control step).
    pub sensor_noise_hold: f64,
}

pub use rsddpg_fmi2::params::ParamError;

/// Why a [`Model`] or [`Params`] operation was refused; nothing is changed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModelError {
    /// A parameter value outside its range.
    Param(ParamError),
    /// A NaN or infinite value for the named variable.
    NotFinite {
        /// The FMI variable name.
        name: &'static str,
    },
    /// The variable is not of this type or kind (e.g. a Real set on an output).
    NotSettable {
        /// The FMI variable name.
        name: &'static str,
    },
    /// `do_step` with a step size that is not finite and > 0.
    BadStepSize(f64),
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::Param(e) => e.fmt(f),
            ModelError::NotFinite { name } => write!(f, "value for {name} is not finite"),
            ModelError::NotSettable { name } => write!(f, "variable {name} cannot be set here"),
            ModelError::BadStepSize(h) => write!(f, "step size {h} must be finite and > 0"),
        }
    }
}

impl std::error::Error for ModelError {}

impl From<ParamError> for ModelError {
    fn from(e: ParamError) -> Self {
        ModelError::Param(e)
    }
}

/// [`rsddpg_fmi2::params::require`] for the variable `id`.
fn require(ok: bool, id: VarId, value: f64, requirement: &'static str) -> Result<(), ParamError> {
    rsddpg_fmi2::params::require(ok, id.name(), value, requirement)
}

impl Default for Params {
    fn default() -> Self {
        let mut p = Params {
            j: 0.0,
            b: 0.0,
            tau_c: 0.0,
            k: 0.0,
            r: 0.0,
            v_max: 0.0,
            dead_zone: 0.0,
            theta0: 0.0,
            omega0: 0.0,
            internal_step: 0.0,
            sensor_noise_theta: 0.0,
            sensor_noise_omega: 0.0,
            sensor_noise_seed: 0,
            sensor_noise_hold: 0.0,
        };
        for v in VARIABLES
            .iter()
            .filter(|v| v.causality == Causality::Parameter)
        {
            let start = v.start.expect("every parameter has a start value");
            match v.ty {
                VarType::Real => p.set_real(v.id, start),
                VarType::Integer => p.set_integer(v.id, start as i32),
            }
            .expect("the table's starts are settable");
        }
        p
    }
}

impl Params {
    fn real_field(&mut self, id: VarId) -> Option<&mut f64> {
        Some(match id {
            VarId::J => &mut self.j,
            VarId::B => &mut self.b,
            VarId::TauC => &mut self.tau_c,
            VarId::K => &mut self.k,
            VarId::R => &mut self.r,
            VarId::VMax => &mut self.v_max,
            VarId::DeadZone => &mut self.dead_zone,
            VarId::Theta0 => &mut self.theta0,
            VarId::Omega0 => &mut self.omega0,
            VarId::InternalStep => &mut self.internal_step,
            VarId::SensorNoiseTheta => &mut self.sensor_noise_theta,
            VarId::SensorNoiseOmega => &mut self.sensor_noise_omega,
            VarId::SensorNoiseHold => &mut self.sensor_noise_hold,
            _ => return None,
        })
    }

    /// The value of Real parameter `id` (`None` if it is not one).
    pub fn real(&self, id: VarId) -> Option<f64> {
        let mut p = *self;
        p.real_field(id).map(|x| *x)
    }

    /// The value of Integer parameter `id` (`None` if it is not one).
    pub fn integer(&self, id: VarId) -> Option<i32> {
        (id == VarId::SensorNoiseSeed).then_some(self.sensor_noise_seed)
    }

    /// Sets Real parameter `id`; refuses non-finite values and
    /// non-parameters. Ranges are checked by [`Params::validate`].
    pub fn set_real(&mut self, id: VarId, value: f64) -> Result<(), ModelError> {
        let name = id.name();
        let slot = self
            .real_field(id)
            .ok_or(ModelError::NotSettable { name })?;
        if !value.is_finite() {
            return Err(ModelError::NotFinite { name });
        }
        *slot = value;
        Ok(())
    }

    /// Sets Integer parameter `id` (`sensor_noise_seed`).
    pub fn set_integer(&mut self, id: VarId, value: i32) -> Result<(), ModelError> {
        if id != VarId::SensorNoiseSeed {
            return Err(ModelError::NotSettable { name: id.name() });
        }
        self.sensor_noise_seed = value;
        Ok(())
    }

    /// Checks the range of one parameter value.
    pub fn check(id: VarId, v: f64) -> Result<(), ParamError> {
        match id {
            VarId::J | VarId::K | VarId::R | VarId::VMax => require(v > 0.0, id, v, "> 0"),
            VarId::B | VarId::TauC => require(v >= 0.0, id, v, ">= 0"),
            VarId::DeadZone => require((0.0..=0.9).contains(&v), id, v, "in [0, 0.9]"),
            VarId::InternalStep => require((1e-5..=0.1).contains(&v), id, v, "in [1e-5, 0.1] s"),
            VarId::SensorNoiseTheta => require((0.0..=1.0).contains(&v), id, v, "in [0, 1] rad"),
            VarId::SensorNoiseOmega => {
                require((0.0..=100.0).contains(&v), id, v, "in [0, 100] rad/s")
            }
            VarId::SensorNoiseHold => require((1e-4..=1.0).contains(&v), id, v, "in [1e-4, 1] s"),
            _ => require(true, id, v, "finite"),
        }
    }

    /// Checks every parameter; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        for v in VARIABLES
            .iter()
            .filter(|v| v.causality == Causality::Parameter)
        {
            let x = match v.ty {
                VarType::Real => self.real(v.id).unwrap_or(f64::NAN),
                VarType::Integer => f64::from(self.integer(v.id).unwrap_or(0)),
            };
            Params::check(v.id, x)?;
        }
        Ok(())
    }

    /// The effective (clipped, dead-zoned) command for input `u`:
    /// 0 for |clip(u)| ≤ δ, else clip(u) − δ·sign(u).
    pub fn effective_command(&self, u: f64) -> f64 {
        let e = u.clamp(-1.0, 1.0);
        if e.abs() <= self.dead_zone {
            0.0
        } else {
            e - self.dead_zone.copysign(e)
        }
    }

    /// The motor torque K·(V − K·ω)/R [N·m] at terminal voltage `v` \[V\].
    pub fn motor_torque(&self, v: f64, omega: f64) -> f64 {
        self.k * (v - self.k * omega) / self.r
    }
}

/// The plant: θ, ω, the inputs as set and the time. `Clone` is a complete
/// snapshot (the FMU state is a clone).
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    params: Params,
    theta: f64,
    /// ω; exactly 0.0 means stuck (see the module docs).
    omega: f64,
    /// The command as set (unclipped).
    u: f64,
    tau_load: f64,
    time: f64,
    start_time: f64,
}

impl Model {
    /// A model at t = 0 in the state θ0, ω0 of `params`, inputs 0. Fails
    /// if a parameter is out of range.
    pub fn new(params: Params) -> Result<Self, ParamError> {
        Self::with_start_time(params, 0.0)
    }

    /// Like [`Model::new`], starting at `start_time` \[s\] (finite). The
    /// noise hold grid stays anchored at t = 0.
    pub fn with_start_time(params: Params, start_time: f64) -> Result<Self, ParamError> {
        params.validate()?;
        require(true, VarId::Theta0, start_time, "a finite start time")?;
        Ok(Self::new_unchecked(params, start_time))
    }

    /// Builds without validating (the FMU's pre-initialisation view). The
    /// caller must not step it unless `params.validate()` holds.
    pub(crate) fn new_unchecked(params: Params, start_time: f64) -> Self {
        Model {
            params,
            theta: params.theta0,
            omega: params.omega0,
            u: 0.0,
            tau_load: 0.0,
            time: start_time,
            start_time,
        }
    }

    /// Back to θ0, ω0 at the start time; the inputs are kept.
    pub fn reset(&mut self) {
        self.theta = self.params.theta0;
        self.omega = self.params.omega0;
        self.time = self.start_time;
    }

    rsddpg_fmi2::plant_model_accessors!(Params);

    /// The angle θ \[rad\].
    pub fn theta(&self) -> f64 {
        self.theta
    }

    /// The speed ω [rad/s] (exactly 0.0 while stuck).
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// The command as set.
    pub fn u(&self) -> f64 {
        self.u
    }

    /// The load torque as set [N·m].
    pub fn tau_load(&self) -> f64 {
        self.tau_load
    }

    /// Sets the command u (held; clipped and dead-zoned when applied).
    pub fn set_u(&mut self, u: f64) -> Result<(), ModelError> {
        self.set_real(VarId::U, u)
    }

    /// Sets the load torque [N·m].
    pub fn set_tau_load(&mut self, tau: f64) -> Result<(), ModelError> {
        self.set_real(VarId::TauLoad, tau)
    }

    /// Sets an input by id (parameters are fixed: build a new model).
    pub fn set_real(&mut self, id: VarId, value: f64) -> Result<(), ModelError> {
        let name = id.name();
        let slot = match id {
            VarId::U => &mut self.u,
            VarId::TauLoad => &mut self.tau_load,
            _ => return Err(ModelError::NotSettable { name }),
        };
        if !value.is_finite() {
            return Err(ModelError::NotFinite { name });
        }
        *slot = value;
        Ok(())
    }

    /// The value of any Real variable.
    pub fn get_real(&self, id: VarId) -> Option<f64> {
        match id {
            VarId::U => Some(self.u),
            VarId::TauLoad => Some(self.tau_load),
            _ => match output_index(id) {
                Some(k) => Some(self.outputs()[k]),
                None => self.params.real(id),
            },
        }
    }

    /// The terminal voltage V = v_max · u_eff \[V\] for the command as set.
    pub fn voltage(&self) -> f64 {
        self.params.v_max * self.params.effective_command(self.u)
    }

    /// The applied motor torque K·(V − K·ω)/R [N·m] now.
    pub fn motor_torque(&self) -> f64 {
        self.params.motor_torque(self.voltage(), self.omega)
    }

    /// `[theta_meas, omega_meas]` now: true + σ·z, z standard normal on the
    /// hold interval containing the time, a pure function of
    /// (sensor_noise_seed, interval, channel); with σ = 0 the true value.
    pub fn measured(&self) -> [f64; 2] {
        let p = &self.params;
        let noisy = |x: f64, sigma: f64, ch: u64| {
            if sigma == 0.0 {
                x
            } else {
                let k = hold_index(self.time, p.sensor_noise_hold);
                x + sigma * noise::gaussian(SENSOR_DOMAIN, p.sensor_noise_seed, k, ch)
            }
        };
        [
            noisy(self.theta, p.sensor_noise_theta, 0),
            noisy(self.omega, p.sensor_noise_omega, 1),
        ]
    }

    /// The outputs in [`OUTPUT_IDS`] order.
    pub fn outputs(&self) -> [f64; NUM_OUTPUTS] {
        let [tm, wm] = self.measured();
        [self.theta, self.omega, self.motor_torque(), tm, wm]
    }

    /// Advances by one communication step of `h` seconds with the inputs
    /// held: `n = ceil(h / internal_step − 1e-9)` equal sub-steps, each
    /// integrated by `Model::substep` (RK4 pieces with the stick/slip
    /// switch). Afterwards `time() == old time + h`. Refused, nothing
    /// changed, for a bad `h`.
    pub fn do_step(&mut self, h: f64) -> Result<(), ModelError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(ModelError::BadStepSize(h));
        }
        let t0 = self.time;
        let n = ((h / self.params.internal_step - 1e-9).ceil()).max(1.0) as u64;
        let dt = h / n as f64;
        let v = self.voltage();
        let mut a = t0;
        for i in 1..=n {
            let b = if i == n { t0 + h } else { t0 + i as f64 * dt };
            self.substep(v, b - a);
            a = b;
        }
        self.time = t0 + h;
        Ok(())
    }

    /// τ_d(ω) = τ_m − b·ω − τ_load: every torque but Coulomb friction.
    fn drive(&self, v: f64, omega: f64) -> f64 {
        let p = &self.params;
        p.motor_torque(v, omega) - p.b * omega - self.tau_load
    }

    /// One sub-step of `dt` at voltage `v`: the stick/slip switch and up to
    /// three RK4 pieces (module docs).
    fn substep(&mut self, v: f64, dt: f64) {
        let mut rem = dt;
        for _ in 0..3 {
            if rem <= 0.0 {
                return;
            }
            let s = if self.omega == 0.0 {
                let d = self.drive(v, 0.0);
                if d.abs() <= self.params.tau_c {
                    return; // stuck for the rest of the sub-step
                }
                d.signum()
            } else {
                self.omega.signum()
            };
            let (th, w) = self.rk4(v, s, self.theta, self.omega, rem);
            if w * s > 0.0 {
                self.theta = th;
                self.omega = w;
                return;
            }
            // ω reached zero inside the piece: find where, stop there.
            let (mut lo, mut hi) = (0.0, rem);
            let mut at_hi = (th, w);
            for _ in 0..STOP_BISECTIONS {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                let x = self.rk4(v, s, self.theta, self.omega, mid);
                if x.1 * s > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                    at_hi = x;
                }
            }
            self.theta = at_hi.0;
            self.omega = 0.0;
            rem -= hi;
        }
    }

    /// One classic RK4 step of length `dt` from (θ, ω) with the friction
    /// direction `s` (±1) held.
    fn rk4(&self, v: f64, s: f64, theta: f64, omega: f64, dt: f64) -> (f64, f64) {
        let p = &self.params;
        let f = |w: f64| (self.drive(v, w) - p.tau_c * s) / p.j;
        let k1 = f(omega);
        let w2 = omega + 0.5 * dt * k1;
        let k2 = f(w2);
        let w3 = omega + 0.5 * dt * k2;
        let k3 = f(w3);
        let w4 = omega + dt * k3;
        let k4 = f(w4);
        (
            theta + dt / 6.0 * (omega + 2.0 * w2 + 2.0 * w3 + w4),
            omega + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4),
        )
    }

    /// All state parts (params, θ, ω, u, τ_load, time, start time), for
    /// serialisation.
    #[allow(clippy::type_complexity)]
    pub(crate) fn parts(&self) -> (&Params, [f64; 6]) {
        (
            &self.params,
            [
                self.theta,
                self.omega,
                self.u,
                self.tau_load,
                self.time,
                self.start_time,
            ],
        )
    }

    /// The inverse of [`Model::parts`] (the caller checked the values).
    pub(crate) fn from_parts(params: Params, x: [f64; 6]) -> Self {
        let [theta, omega, u, tau_load, time, start_time] = x;
        Model {
            params,
            theta,
            omega,
            u,
            tau_load,
            time,
            start_time,
        }
    }

    /// Moves the start time (and the current time) to `t0`.
    pub(crate) fn set_start_time(&mut self, t0: f64) {
        self.start_time = t0;
        self.time = t0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_documented() {
        let p = Params::default();
        p.validate().unwrap();
        assert_eq!((p.j, p.k, p.r, p.v_max), (4e-4, 0.02, 4.0, 6.0));
        assert_eq!((p.tau_c, p.dead_zone, p.internal_step), (2e-3, 0.05, 1e-3));
    }

    #[test]
    fn validate_names_the_variable() {
        let p = Params {
            r: 0.0,
            ..Params::default()
        };
        let e = p.validate().unwrap_err();
        assert_eq!(e.name, "R");
        assert!(e.to_string().contains("> 0"), "{e}");
        let p = Params {
            dead_zone: 0.95,
            ..Params::default()
        };
        assert_eq!(p.validate().unwrap_err().name, "dead_zone");
    }

    #[test]
    fn effective_command_is_continuous_and_clipped() {
        let p = Params::default();
        assert_eq!(p.effective_command(0.05), 0.0);
        assert_eq!(p.effective_command(-0.03), 0.0);
        assert!((p.effective_command(0.05 + 1e-12)).abs() < 1e-11);
        assert!((p.effective_command(0.5) - 0.45).abs() < 1e-15);
        assert_eq!(p.effective_command(7.0), p.effective_command(1.0));
        assert!((p.effective_command(-1.0) + 0.95).abs() < 1e-15);
    }
}
