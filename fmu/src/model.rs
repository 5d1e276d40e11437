//! The safe plant model of SPEC §1: parameters, quaternion + body-rate state,
//! RK4 with the SPEC sub-step split, actuator clip, disturbance generator and
//! the ZYX Euler readout. No FFI here; [`crate::instance`] wraps it for the C
//! API, and other crates (the harness benchmark, tests) may drive it directly:
//!
//! ```
//! use quadrotor_attitude::model::{Model, Params, OUT_PHI};
//! let mut m = Model::new(Params { phi0: 0.3, ..Params::default() }).unwrap();
//! m.set_u([-0.5, 0.0, 0.0]).unwrap();
//! for _ in 0..100 {
//!     m.do_step(0.01).unwrap();
//! }
//! let y = m.outputs(); // [phi, theta, psi, p, q, r, tau_x, tau_y, tau_z]
//! assert!(y[OUT_PHI] < 0.3);
//! ```
//!
//! Driving the model directly and driving the packaged FMU with the same
//! sequence of inputs and step sizes gives bit-identical outputs (the FMU is
//! this code behind a C ABI; `tests/fmpy` checks it through fmpy).
//!
//! Invariants: the quaternion is renormalised after every RK4 sub-step; the
//! parameters held by a [`Model`] built with [`Model::new`] are always valid
//! ([`Params::validate`]); the random disturbance on hold interval `k` is a
//! pure function of `(disturbance_seed, k, axis)`.

use std::f64::consts::PI;
use std::fmt;

use rsddpg_fmi2::noise::{self, hold_index};

use crate::variables::{VarId, VarType, Variability};

// The outputs in the FMU's output order: `OUT_X` is the position of X in
// [`Model::outputs`].
rsddpg_fmi2::plant_outputs! { VarId:
    OUT_PHI = Phi, OUT_THETA = Theta, OUT_PSI = Psi,
    OUT_P = P, OUT_Q = Q, OUT_R = R,
    OUT_TAU_X = TauX, OUT_TAU_Y = TauY, OUT_TAU_Z = TauZ,
    OUT_PHI_MEAS = PhiMeas, OUT_THETA_MEAS = ThetaMeas, OUT_PSI_MEAS = PsiMeas,
    OUT_P_MEAS = PMeas, OUT_Q_MEAS = QMeas, OUT_R_MEAS = RMeas,
}

/// The shortest average communication step \[s\] over one dead time that the
/// actuator delay line is sized for: it holds `ceil(actuator_dead_time /
/// DELAY_LINE_MIN_STEP) + 2` pending commands (allocated when the model is
/// built, at most 5002), and a step that would push one more is refused
/// ([`ModelError::DelayLineFull`]).
pub const DELAY_LINE_MIN_STEP: f64 = 1e-4;

/// The largest supported `actuator_dead_time` \[s\].
pub const MAX_DEAD_TIME: f64 = 0.5;

/// Relative float tolerance used to recognise "the same time instant" when
/// times are accumulated by an importer (hold-grid boundaries, the
/// disturbance onset, communication points): `1e-9 · max(1, |t|)` seconds;
/// the one definition is the FMI crate's.
pub use rsddpg_fmi2::time_tolerance;

/// Built-in disturbance generator mode (`disturbance_mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DisturbanceMode {
    /// 0: no built-in disturbance.
    #[default]
    None = 0,
    /// 1: per-axis Gaussian N(0, std²), held on a `disturbance_hold` grid.
    Random = 1,
    /// 2: `A sin(2π f (t − t_on))` on every axis for `t ≥ t_on`.
    Periodic = 2,
}

impl DisturbanceMode {
    /// The mode with FMI Integer code `code`, if valid.
    pub fn from_code(code: i32) -> Option<Self> {
        match code {
            0 => Some(Self::None),
            1 => Some(Self::Random),
            2 => Some(Self::Periodic),
            _ => None,
        }
    }
}

/// All plant parameters; `Default` is SPEC §1. Field `x` is FMI variable
/// `x` (inertias keep their SPEC capitalisation in FMI: `Ixx`, ...).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Roll inertia [kg·m²], > 0. Default 7.5e-3 (Bouabdallah's OS4).
    pub ixx: f64,
    /// Pitch inertia [kg·m²], > 0. Default 7.5e-3.
    pub iyy: f64,
    /// Yaw inertia [kg·m²], > 0. Default 1.3e-2.
    pub izz: f64,
    /// Roll torque authority [N·m], ≥ 0: τ = τ_max ⊙ (clip(u) + d) per axis.
    /// Default 0.2 (26.7 rad/s² of authority with the default `ixx`).
    pub tau_max_x: f64,
    /// Pitch torque authority [N·m], ≥ 0. Default 0.2 (26.7 rad/s² with the
    /// default `iyy`).
    pub tau_max_y: f64,
    /// Yaw torque authority [N·m], ≥ 0. Default 0.1 (7.7 rad/s² with the
    /// default `izz`).
    pub tau_max_z: f64,
    /// Initial roll angle φ0 \[rad\]; the initial ZYX Euler angles take any
    /// value (read back wrapped).
    pub phi0: f64,
    /// Initial pitch angle θ0 \[rad\].
    pub theta0: f64,
    /// Initial yaw angle ψ0 \[rad\].
    pub psi0: f64,
    /// Initial body roll rate p0 [rad/s].
    pub p0: f64,
    /// Initial body pitch rate q0 [rad/s].
    pub q0: f64,
    /// Initial body yaw rate r0 [rad/s].
    pub r0: f64,
    /// Longest RK4 sub-step \[s\], in [1e-5, 0.1]. Default 0.0025 (4 sub-steps
    /// per 0.01 s control step: RK4 error far below anything a controller sees).
    pub internal_step: f64,
    /// Built-in disturbance mode (tunable).
    pub disturbance_mode: DisturbanceMode,
    /// Random-mode standard deviation [command units], ≥ 0 (tunable). Default 0.1.
    pub disturbance_std: f64,
    /// Random-mode hold interval \[s\], ≥ 1e-4. Default 0.01 (one control step).
    pub disturbance_hold: f64,
    /// Random-mode seed.
    pub disturbance_seed: i32,
    /// Periodic-mode amplitude A [command units] (tunable). Default 1.0.
    pub periodic_amplitude: f64,
    /// Periodic-mode frequency f \[Hz\], ≥ 0 (tunable). Default 1.0.
    pub periodic_frequency: f64,
    /// Onset t_on \[s\] of modes 1 and 2 (tunable). Default 0.
    pub disturbance_start: f64,
    /// Actuator dead time T_d \[s\], in [0, 0.5]: the clipped command reaches
    /// the actuator T_d later, u_d(t) = clip(u)(t − T_d), 0 before the start
    /// time + T_d. Exact for any value (sub-steps are cut at every switch
    /// time of u_d). Default 0 (none).
    pub actuator_dead_time: f64,
    /// Actuator lag time constant T \[s\], in [0, 1]: ȧ = (u_d − a)/T, a(0) = 0,
    /// solved exactly on each sub-step; 0 = no lag (a = u_d). Default 0.
    pub actuator_time_constant: f64,
    /// σ of the Gaussian noise on `phi_meas, theta_meas, psi_meas` \[rad\],
    /// in [0, 1]. Default 0 (measured = true, bit for bit).
    pub sensor_noise_angle: f64,
    /// σ of the Gaussian noise on `p_meas, q_meas, r_meas` [rad/s], in [0, 10].
    /// Default 0.
    pub sensor_noise_rate: f64,
    /// Seed of the sensor noise (its own stream, independent of
    /// `disturbance_seed`'s).
    pub sensor_noise_seed: i32,
    /// Sensor noise hold interval \[s\], in [1e-4, 1]: one sample per interval
    /// [k·hold, (k+1)·hold) of the time axis. Default 0.01 (one control step).
    pub sensor_noise_hold: f64,
}

/// Which field holds each Real parameter: the one map from [`VarId`] to a
/// [`Params`] field, used for reading ([`Params::real`]), writing
/// ([`Params::set_real`]) and the defaults. (The two Integer parameters are
/// [`Params::integer`] / [`Params::set_integer`]: `disturbance_mode` is held
/// as an enum.)
macro_rules! real_param_fields {
    ($($rid:ident => $rf:ident),* $(,)?) => {
        impl Params {
            /// The field of Real parameter `id` (`None` if `id` is not a Real parameter).
            fn real_field(&mut self, id: VarId) -> Option<&mut f64> {
                match id {
                    $(VarId::$rid => Some(&mut self.$rf),)*
                    _ => None,
                }
            }

            /// The value of Real parameter `id` (`None` if `id` is not a Real parameter).
            pub fn real(&self, id: VarId) -> Option<f64> {
                match id {
                    $(VarId::$rid => Some(self.$rf),)*
                    _ => None,
                }
            }
        }
    };
}

real_param_fields! {
        Ixx => ixx,
        Iyy => iyy,
        Izz => izz,
        TauMaxX => tau_max_x,
        TauMaxY => tau_max_y,
        TauMaxZ => tau_max_z,
        Phi0 => phi0,
        Theta0 => theta0,
        Psi0 => psi0,
        P0 => p0,
        Q0 => q0,
        R0 => r0,
        InternalStep => internal_step,
        DisturbanceStd => disturbance_std,
        DisturbanceHold => disturbance_hold,
        PeriodicAmplitude => periodic_amplitude,
        PeriodicFrequency => periodic_frequency,
        DisturbanceStart => disturbance_start,
        ActuatorDeadTime => actuator_dead_time,
        ActuatorTimeConstant => actuator_time_constant,
        SensorNoiseAngle => sensor_noise_angle,
        SensorNoiseRate => sensor_noise_rate,
        SensorNoiseHold => sensor_noise_hold,
}

/// The defaults are the variable table's start values
/// ([`crate::variables::VARIABLES`], the one home of SPEC §1's defaults).
impl Default for Params {
    fn default() -> Self {
        let mut p = Params {
            ixx: 0.0,
            iyy: 0.0,
            izz: 0.0,
            tau_max_x: 0.0,
            tau_max_y: 0.0,
            tau_max_z: 0.0,
            phi0: 0.0,
            theta0: 0.0,
            psi0: 0.0,
            p0: 0.0,
            q0: 0.0,
            r0: 0.0,
            internal_step: 0.0,
            disturbance_mode: DisturbanceMode::None,
            disturbance_std: 0.0,
            disturbance_hold: 0.0,
            disturbance_seed: 0,
            periodic_amplitude: 0.0,
            periodic_frequency: 0.0,
            disturbance_start: 0.0,
            actuator_dead_time: 0.0,
            actuator_time_constant: 0.0,
            sensor_noise_angle: 0.0,
            sensor_noise_rate: 0.0,
            sensor_noise_seed: 0,
            sensor_noise_hold: 0.0,
        };
        for v in crate::variables::VARIABLES.iter() {
            if v.causality != crate::variables::Causality::Parameter {
                continue;
            }
            let start = v.start.expect("every parameter has a start value");
            match v.ty {
                VarType::Real => {
                    *p.real_field(v.id)
                        .expect("every Real parameter has a field") = start;
                }
                VarType::Integer => p
                    .set_integer(v.id, start as i32)
                    .expect("the table's Integer starts are valid"),
            }
        }
        p
    }
}

use rsddpg_fmi2::params::require;
pub use rsddpg_fmi2::params::ParamError;

/// Why a [`Model`] or [`Params`] operation was refused. Nothing is changed
/// when an error is returned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModelError {
    /// A parameter value outside its range.
    Param(ParamError),
    /// A NaN or infinite value for the named variable.
    NotFinite {
        /// The FMI variable name.
        name: &'static str,
    },
    /// The variable does not have this type (e.g. `set_real` on an Integer).
    WrongType {
        /// The FMI variable name.
        name: &'static str,
    },
    /// The variable cannot be set here (an output; a fixed parameter on a
    /// constructed model: build a new one from [`Params`] instead).
    NotSettable {
        /// The FMI variable name.
        name: &'static str,
    },
    /// `do_step` with a step size that is not finite and > 0.
    BadStepSize(f64),
    /// `do_step` would push one more command into a full actuator delay
    /// line (see [`DELAY_LINE_MIN_STEP`]); nothing was done.
    DelayLineFull {
        /// The number of pending commands the line holds.
        capacity: usize,
        /// `actuator_dead_time` \[s\].
        dead_time: f64,
    },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::Param(e) => e.fmt(f),
            ModelError::NotFinite { name } => write!(f, "value for {name} is not finite"),
            ModelError::WrongType { name } => write!(f, "variable {name} has another type"),
            ModelError::NotSettable { name } => write!(f, "variable {name} cannot be set here"),
            ModelError::BadStepSize(h) => write!(f, "step size {h} must be finite and > 0"),
            ModelError::DelayLineFull {
                capacity,
                dead_time,
            } => write!(
                f,
                "the actuator delay line is full: {capacity} commands are pending within \
                 actuator_dead_time = {dead_time} s (it is sized for communication steps of \
                 at least {DELAY_LINE_MIN_STEP} s on average); step refused, nothing changed"
            ),
        }
    }
}

impl std::error::Error for ModelError {}

impl From<ParamError> for ModelError {
    fn from(e: ParamError) -> Self {
        ModelError::Param(e)
    }
}

impl Params {
    /// Checks the range of one parameter value (SPEC §1 ranges; every Real
    /// must also be finite). Inputs and outputs are accepted when finite.
    pub fn check(id: VarId, value: f64) -> Result<(), ParamError> {
        let name = id.name();
        match id {
            VarId::Ixx | VarId::Iyy | VarId::Izz => require(value > 0.0, name, value, "> 0"),
            VarId::TauMaxX | VarId::TauMaxY | VarId::TauMaxZ => {
                require(value >= 0.0, name, value, ">= 0")
            }
            VarId::InternalStep => {
                require((1e-5..=0.1).contains(&value), name, value, "in [1e-5, 0.1]")
            }
            VarId::DisturbanceMode => require(
                DisturbanceMode::from_code(value as i32).is_some() && value.fract() == 0.0,
                name,
                value,
                "0 (none), 1 (random) or 2 (periodic)",
            ),
            VarId::DisturbanceStd => require(value >= 0.0, name, value, ">= 0"),
            VarId::DisturbanceHold => require(value >= 1e-4, name, value, ">= 1e-4"),
            VarId::PeriodicFrequency => require(value >= 0.0, name, value, ">= 0"),
            VarId::ActuatorDeadTime => require(
                (0.0..=MAX_DEAD_TIME).contains(&value),
                name,
                value,
                "in [0, 0.5] s",
            ),
            VarId::ActuatorTimeConstant => {
                require((0.0..=1.0).contains(&value), name, value, "in [0, 1] s")
            }
            VarId::SensorNoiseAngle => {
                require((0.0..=1.0).contains(&value), name, value, "in [0, 1] rad")
            }
            VarId::SensorNoiseRate => require(
                (0.0..=10.0).contains(&value),
                name,
                value,
                "in [0, 10] rad/s",
            ),
            VarId::SensorNoiseHold => {
                require((1e-4..=1.0).contains(&value), name, value, "in [1e-4, 1] s")
            }
            _ => require(true, name, value, "finite"),
        }
    }

    /// Checks every parameter; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        for v in crate::variables::VARIABLES.iter() {
            if v.causality == crate::variables::Causality::Parameter {
                let value = match v.ty {
                    VarType::Real => self.real(v.id).unwrap_or(f64::NAN),
                    VarType::Integer => f64::from(self.integer(v.id).unwrap_or(i32::MIN)),
                };
                Params::check(v.id, value)?;
            }
        }
        Ok(())
    }

    /// The value of Integer parameter `id` (`None` if not an Integer parameter).
    pub fn integer(&self, id: VarId) -> Option<i32> {
        match id {
            VarId::DisturbanceMode => Some(self.disturbance_mode as i32),
            VarId::DisturbanceSeed => Some(self.disturbance_seed),
            VarId::SensorNoiseSeed => Some(self.sensor_noise_seed),
            _ => None,
        }
    }

    /// Sets Real parameter `id`. Refuses non-finite values (and the wrong
    /// type / non-parameters); ranges are *not* checked here (fixed
    /// parameters are checked together by [`Params::validate`]).
    pub fn set_real(&mut self, id: VarId, value: f64) -> Result<(), ModelError> {
        let name = id.name();
        if !value.is_finite() && self.real(id).is_some() {
            return Err(ModelError::NotFinite { name });
        }
        match self.real_field(id) {
            Some(slot) => {
                *slot = value;
                Ok(())
            }
            None if id.var().ty == VarType::Integer => Err(ModelError::WrongType { name }),
            None => Err(ModelError::NotSettable { name }),
        }
    }

    /// Sets Integer parameter `id`; `disturbance_mode` must be 0, 1 or 2
    /// (it is stored as an enum, so an unknown mode cannot be held).
    pub fn set_integer(&mut self, id: VarId, value: i32) -> Result<(), ModelError> {
        let name = id.name();
        match id {
            VarId::DisturbanceMode => {
                self.disturbance_mode = DisturbanceMode::from_code(value).ok_or(ParamError {
                    name,
                    value: f64::from(value),
                    requirement: "0 (none), 1 (random) or 2 (periodic)",
                })?;
                Ok(())
            }
            VarId::DisturbanceSeed => {
                self.disturbance_seed = value;
                Ok(())
            }
            VarId::SensorNoiseSeed => {
                self.sensor_noise_seed = value;
                Ok(())
            }
            _ if id.var().ty == VarType::Real => Err(ModelError::WrongType { name }),
            _ => Err(ModelError::NotSettable { name }),
        }
    }

    fn tau_max(&self) -> [f64; 3] {
        [self.tau_max_x, self.tau_max_y, self.tau_max_z]
    }

    /// The initial quaternion (w, x, y, z) from `phi0, theta0, psi0` (ZYX).
    fn initial_quaternion(&self) -> [f64; 4] {
        quat_from_euler(self.phi0, self.theta0, self.psi0)
    }

    /// How many pending commands the actuator delay line holds for this
    /// `actuator_dead_time`: `ceil(T_d / DELAY_LINE_MIN_STEP) + 2` (2 for a
    /// dead time outside its range, which validation refuses anyway).
    pub fn delay_line_capacity(&self) -> usize {
        let td = self.actuator_dead_time;
        if (0.0..=MAX_DEAD_TIME).contains(&td) {
            (td / DELAY_LINE_MIN_STEP - 1e-9).ceil().max(0.0) as usize + 2
        } else {
            2
        }
    }
}

/// The actuator delay line: the commands issued but not yet in force, as
/// (switch time, clipped command), oldest first, in a ring of fixed
/// capacity (allocated once; a clone keeps the capacity, so a restored
/// state steps without allocating).
#[derive(Debug, Clone)]
struct DelayLine {
    buf: Vec<(f64, [f64; 3])>,
    head: usize,
    len: usize,
}

impl DelayLine {
    fn with_capacity(n: usize) -> Self {
        DelayLine {
            buf: vec![(0.0, [0.0; 3]); n.max(1)],
            head: 0,
            len: 0,
        }
    }

    fn capacity(&self) -> usize {
        self.buf.len()
    }

    fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    fn get(&self, i: usize) -> Option<&(f64, [f64; 3])> {
        (i < self.len).then(|| &self.buf[(self.head + i) % self.buf.len()])
    }

    fn front(&self) -> Option<&(f64, [f64; 3])> {
        self.get(0)
    }

    fn back(&self) -> Option<&(f64, [f64; 3])> {
        self.len.checked_sub(1).and_then(|i| self.get(i))
    }

    /// Appends an entry; `false` (and nothing changed) when full.
    fn push(&mut self, e: (f64, [f64; 3])) -> bool {
        if self.len == self.buf.len() {
            return false;
        }
        let i = (self.head + self.len) % self.buf.len();
        self.buf[i] = e;
        self.len += 1;
        true
    }

    fn pop_front(&mut self) -> Option<(f64, [f64; 3])> {
        let e = *self.front()?;
        self.head = (self.head + 1) % self.buf.len();
        self.len -= 1;
        Some(e)
    }

    fn iter(&self) -> impl Iterator<Item = (f64, [f64; 3])> + '_ {
        (0..self.len).filter_map(|i| self.get(i).copied())
    }
}

/// Equal when they hold the same capacity and the same entries (wherever in
/// the ring they sit).
impl PartialEq for DelayLine {
    fn eq(&self, other: &Self) -> bool {
        self.capacity() == other.capacity()
            && self.len == other.len
            && self
                .iter()
                .zip(other.iter())
                .all(|(a, b)| bits4(a) == bits4(b))
    }
}

fn bits4((t, v): (f64, [f64; 3])) -> [u64; 4] {
    [t.to_bits(), v[0].to_bits(), v[1].to_bits(), v[2].to_bits()]
}

/// The actuator's state, for FMU-state serialisation: the delayed command
/// u_d in force, the lag state a, and the pending delay-line entries
/// (switch time [s], clipped command), oldest first.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ActuatorState {
    pub ud: [f64; 3],
    pub lag: [f64; 3],
    pub pending: Vec<(f64, [f64; 3])>,
}

/// The plant: state (unit quaternion body→world, body rates), inputs and time.
///
/// `Clone` is a complete snapshot (the FMU state is a clone).
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    params: Params,
    /// Attitude, unit quaternion (w, x, y, z), body → world.
    quat: [f64; 4],
    /// Body rates (p, q, r) [rad/s].
    omega: [f64; 3],
    /// Command input u (unclipped, as set).
    u: [f64; 3],
    /// External disturbance input d.
    d: [f64; 3],
    time: f64,
    start_time: f64,
    /// The delayed (clipped) command u_d in force at `time`.
    ud: [f64; 3],
    /// The actuator lag state a (used when `actuator_time_constant` > 0).
    lag: [f64; 3],
    /// The commands issued but not yet in force (dead time).
    line: DelayLine,
}

impl Model {
    /// A model at time 0 in the initial state given by `params` (phi0..r0),
    /// inputs 0. Fails if a parameter is out of range.
    pub fn new(params: Params) -> Result<Self, ParamError> {
        Self::with_start_time(params, 0.0)
    }

    /// Like [`Model::new`], starting at time `start_time` \[s\] (must be finite).
    /// The random hold grid stays anchored at t = 0.
    pub fn with_start_time(params: Params, start_time: f64) -> Result<Self, ParamError> {
        params.validate()?;
        require(true, "startTime", start_time, "finite")?;
        Ok(Self::new_unchecked(params, start_time))
    }

    /// Builds without validating (the FMU's pre-initialisation view, where
    /// fixed parameters are only checked at ExitInitializationMode). The
    /// caller must not step it unless `params.validate()` holds.
    pub(crate) fn new_unchecked(params: Params, start_time: f64) -> Self {
        Model {
            params,
            quat: params.initial_quaternion(),
            omega: [params.p0, params.q0, params.r0],
            u: [0.0; 3],
            d: [0.0; 3],
            time: start_time,
            start_time,
            ud: [0.0; 3],
            lag: [0.0; 3],
            line: DelayLine::with_capacity(params.delay_line_capacity()),
        }
    }

    /// Back to the initial state (from the parameters) at the start time,
    /// the actuator at rest (empty delay line, u_d = a = 0); inputs are kept.
    pub fn reset(&mut self) {
        self.quat = self.params.initial_quaternion();
        self.omega = [self.params.p0, self.params.q0, self.params.r0];
        self.time = self.start_time;
        self.ud = [0.0; 3];
        self.lag = [0.0; 3];
        let cap = self.params.delay_line_capacity();
        if self.line.capacity() == cap {
            self.line.clear();
        } else {
            self.line = DelayLine::with_capacity(cap);
        }
    }

    /// Sets a new initial state (Euler angles \[rad\], body rates [rad/s]),
    /// i.e. `phi0..r0`, and [`reset`](Self::reset)s to it: the cheap episode
    /// reset for in-process users.
    pub fn set_initial_state(
        &mut self,
        eta0: [f64; 3],
        omega0: [f64; 3],
    ) -> Result<(), ModelError> {
        let ids = [
            VarId::Phi0,
            VarId::Theta0,
            VarId::Psi0,
            VarId::P0,
            VarId::Q0,
            VarId::R0,
        ];
        let vals = [eta0[0], eta0[1], eta0[2], omega0[0], omega0[1], omega0[2]];
        if let Some(i) = vals.iter().position(|v| !v.is_finite()) {
            return Err(ModelError::NotFinite {
                name: ids[i].name(),
            });
        }
        let mut p = self.params;
        for (id, v) in ids.into_iter().zip(vals) {
            p.set_real(id, v)?;
        }
        self.params = p;
        self.reset();
        Ok(())
    }

    rsddpg_fmi2::plant_model_accessors!(Params);

    /// Sets the command u (held over following steps; clipped to [−1, 1]
    /// when applied). Non-finite values are refused and nothing is stored.
    pub fn set_u(&mut self, u: [f64; 3]) -> Result<(), ModelError> {
        check_finite3(&u, [VarId::UX, VarId::UY, VarId::UZ])?;
        self.u = u;
        Ok(())
    }

    /// Sets the external disturbance d [command units], added after the clip.
    pub fn set_d(&mut self, d: [f64; 3]) -> Result<(), ModelError> {
        check_finite3(&d, [VarId::DX, VarId::DY, VarId::DZ])?;
        self.d = d;
        Ok(())
    }

    /// The command input as set.
    pub fn u(&self) -> [f64; 3] {
        self.u
    }

    /// The external disturbance input as set.
    pub fn d(&self) -> [f64; 3] {
        self.d
    }

    /// Sets a Real input or tunable parameter by id (range-checked). Fixed
    /// parameters are refused ([`ModelError::NotSettable`]): construct a new
    /// model from [`Params`] for those.
    pub fn set_real(&mut self, id: VarId, value: f64) -> Result<(), ModelError> {
        let var = id.var();
        let name = var.name;
        if var.ty != VarType::Real {
            return Err(ModelError::WrongType { name });
        }
        if !value.is_finite() {
            return Err(ModelError::NotFinite { name });
        }
        match id {
            VarId::UX | VarId::UY | VarId::UZ => self.u[id as usize - VarId::UX as usize] = value,
            VarId::DX | VarId::DY | VarId::DZ => self.d[id as usize - VarId::DX as usize] = value,
            _ if var.variability == Variability::Tunable => {
                Params::check(id, value)?;
                self.params.set_real(id, value)?;
            }
            _ => return Err(ModelError::NotSettable { name }),
        }
        Ok(())
    }

    /// Sets an Integer tunable parameter (`disturbance_mode`).
    pub fn set_integer(&mut self, id: VarId, value: i32) -> Result<(), ModelError> {
        let var = id.var();
        if var.ty != VarType::Integer {
            return Err(ModelError::WrongType { name: var.name });
        }
        if var.variability != Variability::Tunable {
            return Err(ModelError::NotSettable { name: var.name });
        }
        self.params.set_integer(id, value)
    }

    /// The value of any Real variable.
    pub fn get_real(&self, id: VarId) -> Result<f64, ModelError> {
        let i = id as usize;
        Ok(match id {
            VarId::UX | VarId::UY | VarId::UZ => self.u[i - VarId::UX as usize],
            VarId::DX | VarId::DY | VarId::DZ => self.d[i - VarId::DX as usize],
            VarId::Phi | VarId::Theta | VarId::Psi => self.euler()[i - VarId::Phi as usize],
            VarId::P | VarId::Q | VarId::R => self.omega[i - VarId::P as usize],
            VarId::TauX | VarId::TauY | VarId::TauZ => self.torque()[i - VarId::TauX as usize],
            _ if output_index(id).is_some() => self.outputs()[output_index(id).expect("an output")],
            _ => self
                .params
                .real(id)
                .ok_or(ModelError::WrongType { name: id.name() })?,
        })
    }

    /// The value of any Integer variable.
    pub fn get_integer(&self, id: VarId) -> Result<i32, ModelError> {
        self.params
            .integer(id)
            .ok_or(ModelError::WrongType { name: id.name() })
    }

    /// The attitude quaternion (w, x, y, z), unit norm, body → world.
    pub fn quaternion(&self) -> [f64; 4] {
        self.quat
    }

    /// ZYX Euler angles (φ, θ, ψ) \[rad\]: φ, ψ ∈ (−π, π], θ ∈ [−π/2, π/2].
    pub fn euler(&self) -> [f64; 3] {
        euler_from_quat(self.quat)
    }

    /// Body rates (p, q, r) [rad/s].
    pub fn rates(&self) -> [f64; 3] {
        self.omega
    }

    /// The torque command a(t) at the current time (command units): the lag
    /// state when `actuator_time_constant` > 0, else the delayed command
    /// u_d(t) — with no dead time that is the clipped input last set.
    pub fn actuator_command(&self) -> [f64; 3] {
        let p = &self.params;
        if p.actuator_time_constant > 0.0 {
            self.lag
        } else if p.actuator_dead_time > 0.0 {
            self.ud
        } else {
            self.u.map(|x| x.clamp(-1.0, 1.0))
        }
    }

    /// Applied torque τ = τ_max ⊙ (a + d + d_gen) [N·m] at the current time
    /// (a from [`Model::actuator_command`]; d the input last set).
    pub fn torque(&self) -> [f64; 3] {
        let g = self.disturbance(self.time);
        let tm = self.params.tau_max();
        let a = self.actuator_command();
        std::array::from_fn(|i| tm[i] * (a[i] + self.d[i] + g[i]))
    }

    /// The measured outputs `[phi_meas, theta_meas, psi_meas, p_meas,
    /// q_meas, r_meas]` at the current time: true + σ·z, z standard normal
    /// on the sensor hold interval containing the time (a pure function of
    /// (sensor_noise_seed, interval, channel)); φ and ψ wrapped into
    /// (−π, π]. With σ = 0 the true value itself.
    pub fn measured(&self, euler: [f64; 3], rates: [f64; 3]) -> [f64; 6] {
        let p = &self.params;
        let (sa, sr) = (p.sensor_noise_angle, p.sensor_noise_rate);
        if sa == 0.0 && sr == 0.0 {
            return [euler[0], euler[1], euler[2], rates[0], rates[1], rates[2]];
        }
        let k = hold_index(self.time, p.sensor_noise_hold);
        let noisy = |x: f64, sigma: f64, ch: u64| {
            if sigma == 0.0 {
                x
            } else {
                x + sigma * sensor_gaussian(p.sensor_noise_seed, k, ch)
            }
        };
        [
            wrap_angle(noisy(euler[0], sa, 0)),
            noisy(euler[1], sa, 1),
            wrap_angle(noisy(euler[2], sa, 2)),
            noisy(rates[0], sr, 3),
            noisy(rates[1], sr, 4),
            noisy(rates[2], sr, 5),
        ]
    }

    /// The outputs in [`OUTPUT_IDS`] order: `[phi, theta, psi, p, q, r,
    /// tau_x, tau_y, tau_z, phi_meas, …, r_meas]` (indices `OUT_*`).
    pub fn outputs(&self) -> [f64; NUM_OUTPUTS] {
        let e = self.euler();
        let t = self.torque();
        let w = self.omega;
        let m = self.measured(e, w);
        [
            e[0], e[1], e[2], w[0], w[1], w[2], t[0], t[1], t[2], m[0], m[1], m[2], m[3], m[4],
            m[5],
        ]
    }

    /// The built-in disturbance d_gen(t) [command units] (per axis).
    /// Random mode: the value of the hold interval containing `t` (a
    /// boundary, within [`time_tolerance`], belongs to the interval it
    /// starts), zero before `disturbance_start`.
    pub fn disturbance(&self, t: f64) -> [f64; 3] {
        let p = &self.params;
        match p.disturbance_mode {
            DisturbanceMode::None => [0.0; 3],
            DisturbanceMode::Random => {
                if t >= p.disturbance_start - time_tolerance(p.disturbance_start) {
                    random_disturbance(p, hold_index(t, p.disturbance_hold))
                } else {
                    [0.0; 3]
                }
            }
            DisturbanceMode::Periodic => [periodic(p, t); 3],
        }
    }

    /// Advances by one communication step of `h` seconds with the inputs
    /// held. The clipped command enters the delay line, to be in force from
    /// `time + actuator_dead_time` on. The step is cut into `n = ceil(h /
    /// internal_step − 1e-9)` equal sub-steps, each further cut at
    /// random-hold boundaries, at `disturbance_start` and at the switch
    /// times of the delayed command, so the trajectory does not depend on how
    /// the importer chooses `h`. Afterwards `time() == old time + h`. Refused
    /// with nothing changed for a bad `h` or a full delay line.
    pub fn do_step(&mut self, h: f64) -> Result<(), ModelError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(ModelError::BadStepSize(h));
        }
        let t0 = self.time;
        // 1. The command of this step enters the delay line (unless it
        //    repeats the last command issued: no switch, no cut).
        let c = self.u.map(|x| x.clamp(-1.0, 1.0));
        let last = self.line.back().map_or(self.ud, |e| e.1);
        if c.map(f64::to_bits) != last.map(f64::to_bits)
            && !self.line.push((t0 + self.params.actuator_dead_time, c))
        {
            return Err(ModelError::DelayLineFull {
                capacity: self.line.capacity(),
                dead_time: self.params.actuator_dead_time,
            });
        }
        // 2. Integrate over the sub-steps, the delayed command switched at
        //    the start of each.
        let t_end = t0 + h;
        let n = ((h / self.params.internal_step - 1e-9).ceil()).max(1.0) as u64;
        let dt = h / n as f64;
        let mut a = t0;
        for i in 1..=n {
            let b = if i == n { t_end } else { t0 + i as f64 * dt };
            let mut s = a;
            while let Some(c) = self.next_cut(s, b) {
                self.advance_delay_line(s);
                self.rk4(s, c - s);
                s = c;
            }
            self.advance_delay_line(s);
            self.rk4(s, b - s);
            a = b;
        }
        self.time = t_end;
        // 3. The delayed command in force at the new time (a switch at it
        //    belongs to the interval it starts).
        self.advance_delay_line(t_end);
        Ok(())
    }

    /// Puts every pending command whose switch time is at or before `s`
    /// (within the time tolerance) in force.
    fn advance_delay_line(&mut self, s: f64) {
        let lim = s + time_tolerance(s);
        while let Some(&(ts, v)) = self.line.front() {
            if ts > lim {
                break;
            }
            self.ud = v;
            self.line.pop_front();
        }
    }

    /// The first cut point in (s, b), away from both ends by more than the
    /// time tolerance: a random-hold boundary, the disturbance onset or the
    /// next switch time of the delayed command.
    fn next_cut(&self, s: f64, b: f64) -> Option<f64> {
        let p = &self.params;
        let lo = s + time_tolerance(s);
        let hi = b - time_tolerance(b);
        let mut best: Option<f64> = None;
        if let Some(&(ts, _)) = self.line.front() {
            if ts > lo && ts < hi {
                best = Some(ts);
            }
        }
        if p.disturbance_mode == DisturbanceMode::Random {
            let hold = p.disturbance_hold;
            let mut k = hold_index(s, hold) + 1;
            let mut c = k as f64 * hold;
            if c <= lo {
                k += 1;
                c = k as f64 * hold;
            }
            if c < hi && best.is_none_or(|x| c < x) {
                best = Some(c);
            }
        }
        if p.disturbance_mode != DisturbanceMode::None {
            let t_on = p.disturbance_start;
            if t_on > lo && t_on < hi && best.is_none_or(|x| t_on < x) {
                best = Some(t_on);
            }
        }
        best
    }

    /// One classic RK4 sub-step [s, s + dt], then renormalise the quaternion.
    fn rk4(&mut self, s: f64, dt: f64) {
        if dt <= 0.0 {
            return;
        }
        let p = &self.params;
        // The torque command without the periodic part, at the stage times
        // s, s + dt/2, s + dt: actuator command a + external disturbance +
        // held random value (the sub-step lies inside one hold interval, the
        // one `s` starts, and inside one interval of the delayed command u_d,
        // so a is the exact lag solution a(t) = u_d + (a(s) − u_d)·e^{−(t−s)/T}).
        let rand = match p.disturbance_mode {
            DisturbanceMode::Random => self.disturbance(s),
            _ => [0.0; 3],
        };
        let ud = self.ud;
        let base_of =
            |a: [f64; 3]| -> [f64; 3] { std::array::from_fn(|i| a[i] + self.d[i] + rand[i]) };
        let t_lag = p.actuator_time_constant;
        let (b1, b2, b4, a_end) = if t_lag > 0.0 {
            let a0 = self.lag;
            let (eh, ef) = ((-0.5 * dt / t_lag).exp(), (-dt / t_lag).exp());
            let ah: [f64; 3] = std::array::from_fn(|i| ud[i] + (a0[i] - ud[i]) * eh);
            let af: [f64; 3] = std::array::from_fn(|i| ud[i] + (a0[i] - ud[i]) * ef);
            (base_of(a0), base_of(ah), base_of(af), af)
        } else {
            let b = base_of(ud);
            (b, b, b, self.lag)
        };
        let x0 = State {
            q: self.quat,
            w: self.omega,
        };
        let k1 = self.deriv(s, &x0, &b1);
        let k2 = self.deriv(s + 0.5 * dt, &x0.add(&k1, 0.5 * dt), &b2);
        let k3 = self.deriv(s + 0.5 * dt, &x0.add(&k2, 0.5 * dt), &b2);
        let k4 = self.deriv(s + dt, &x0.add(&k3, dt), &b4);
        self.lag = a_end;
        let mut q = [0.0; 4];
        for (i, qi) in q.iter_mut().enumerate() {
            *qi = x0.q[i] + dt / 6.0 * (k1.q[i] + 2.0 * k2.q[i] + 2.0 * k3.q[i] + k4.q[i]);
        }
        let mut w = [0.0; 3];
        for (i, wi) in w.iter_mut().enumerate() {
            *wi = x0.w[i] + dt / 6.0 * (k1.w[i] + 2.0 * k2.w[i] + 2.0 * k3.w[i] + k4.w[i]);
        }
        let norm = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
        for qi in &mut q {
            *qi /= norm;
        }
        self.quat = q;
        self.omega = w;
    }

    /// Time derivative of (quaternion, rates) at stage time `t`.
    fn deriv(&self, t: f64, x: &State, base: &[f64; 3]) -> State {
        let p = &self.params;
        let per = if p.disturbance_mode == DisturbanceMode::Periodic {
            periodic(p, t)
        } else {
            0.0
        };
        let tm = p.tau_max();
        let tau: [f64; 3] = std::array::from_fn(|i| tm[i] * (base[i] + per));
        let [wp, wq, wr] = x.w;
        let dw = [
            ((p.iyy - p.izz) * wq * wr + tau[0]) / p.ixx,
            ((p.izz - p.ixx) * wp * wr + tau[1]) / p.iyy,
            ((p.ixx - p.iyy) * wp * wq + tau[2]) / p.izz,
        ];
        // q̇ = ½ q ⊗ (0, ω)
        let [qw, qx, qy, qz] = x.q;
        let dq = [
            0.5 * (-qx * wp - qy * wq - qz * wr),
            0.5 * (qw * wp + qy * wr - qz * wq),
            0.5 * (qw * wq + qz * wp - qx * wr),
            0.5 * (qw * wr + qx * wq - qy * wp),
        ];
        State { q: dq, w: dw }
    }

    /// Restores a complete state (used by FMU-state deserialisation; the
    /// caller has validated the parameters and the attitude). Refuses an
    /// actuator state this model could not have reached: more pending
    /// commands than the delay line holds, switch times not increasing or
    /// not after `time`, commands outside [−1, 1].
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn from_parts(
        params: Params,
        quat: [f64; 4],
        omega: [f64; 3],
        u: [f64; 3],
        d: [f64; 3],
        time: f64,
        start_time: f64,
        actuator: &ActuatorState,
    ) -> Result<Self, String> {
        let mut line = DelayLine::with_capacity(params.delay_line_capacity());
        let in_range = |v: &[f64; 3]| v.iter().all(|x| (-1.0..=1.0).contains(x));
        if !in_range(&actuator.ud) {
            return Err("delayed actuator command outside [-1, 1]".into());
        }
        let mut prev = time;
        for &(ts, v) in &actuator.pending {
            if ts <= prev || !in_range(&v) {
                return Err("delay-line entry out of order, in the past or outside [-1, 1]".into());
            }
            if !line.push((ts, v)) {
                return Err(format!(
                    "{} pending commands: the delay line holds {}",
                    actuator.pending.len(),
                    line.capacity()
                ));
            }
            prev = ts;
        }
        Ok(Model {
            params,
            quat,
            omega,
            u,
            d,
            time,
            start_time,
            ud: actuator.ud,
            lag: actuator.lag,
            line,
        })
    }

    /// The actuator's state (delayed command, lag, pending delay line), for
    /// serialisation.
    pub(crate) fn actuator_state(&self) -> ActuatorState {
        ActuatorState {
            ud: self.ud,
            lag: self.lag,
            pending: self.line.iter().collect(),
        }
    }

    /// All state parts, for serialisation: (params, quat, omega, u, d, time, start_time).
    #[allow(clippy::type_complexity)]
    pub(crate) fn parts(&self) -> (&Params, [f64; 4], [f64; 3], [f64; 3], [f64; 3], f64, f64) {
        (
            &self.params,
            self.quat,
            self.omega,
            self.u,
            self.d,
            self.time,
            self.start_time,
        )
    }

    /// Replaces the parameters without validation (pre-initialisation use by
    /// the instance) and resets the state from them.
    pub(crate) fn replace_params_unchecked(&mut self, params: Params) {
        self.params = params;
        self.reset();
    }

    /// Undoes a refused write: restores the parameters and the inputs (with
    /// `reset`, the pre-initialisation model, also the reset state they
    /// define).
    pub(crate) fn restore_settable(
        &mut self,
        reset: bool,
        params: Params,
        u: [f64; 3],
        d: [f64; 3],
    ) {
        if reset {
            self.replace_params_unchecked(params);
        } else {
            self.params = params;
        }
        self.u = u;
        self.d = d;
    }

    /// Moves the start time (and the current time) to `t0`.
    pub(crate) fn set_start_time(&mut self, t0: f64) {
        self.start_time = t0;
        self.time = t0;
    }
}

#[derive(Debug, Clone, Copy)]
struct State {
    q: [f64; 4],
    w: [f64; 3],
}

impl State {
    fn add(&self, k: &State, h: f64) -> State {
        State {
            q: std::array::from_fn(|i| self.q[i] + h * k.q[i]),
            w: std::array::from_fn(|i| self.w[i] + h * k.w[i]),
        }
    }
}

fn check_finite3(v: &[f64; 3], ids: [VarId; 3]) -> Result<(), ModelError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(ModelError::NotFinite {
            name: ids[i].name(),
        }),
        None => Ok(()),
    }
}

/// `A sin(2π f (t − t_on))` for `t ≥ t_on`, else 0.
fn periodic(p: &Params, t: f64) -> f64 {
    if t >= p.disturbance_start {
        p.periodic_amplitude * (2.0 * PI * p.periodic_frequency * (t - p.disturbance_start)).sin()
    } else {
        0.0
    }
}

/// The random disturbance on hold interval `k`: per axis `std · z` with `z`
/// a standard normal that is a pure function of (seed, k, axis).
fn random_disturbance(p: &Params, k: i64) -> [f64; 3] {
    std::array::from_fn(|axis| p.disturbance_std * gaussian(p.disturbance_seed, k, axis as u64))
}

/// The hash domain of the random disturbance (0: its original stream).
const DISTURBANCE_DOMAIN: u64 = 0;
/// The hash domain of the sensor noise: XORed into the seeded word before
/// the first mix; its high 32 bits ("SENS") make the mixer's input differ
/// from every disturbance input (whose high word is GOLDEN's or GOLDEN's + 1),
/// so no (seed, k, channel) of the noise replays a disturbance draw.
const SENSOR_DOMAIN: u64 = 0x5345_4e53_0000_0000;

/// The random disturbance's standard normal for (seed, k, axis).
fn gaussian(seed: i32, k: i64, axis: u64) -> f64 {
    noise::gaussian(DISTURBANCE_DOMAIN, seed, k, axis)
}

/// The sensor noise's standard normal for (seed, k, channel), channel 0..6
/// = phi, theta, psi, p, q, r.
fn sensor_gaussian(seed: i32, k: i64, channel: u64) -> f64 {
    noise::gaussian(SENSOR_DOMAIN, seed, k, channel)
}

/// Unit quaternion (w, x, y, z) of the ZYX Euler angles: R = Rz(ψ) Ry(θ) Rx(φ).
pub fn quat_from_euler(phi: f64, theta: f64, psi: f64) -> [f64; 4] {
    let (sf, cf) = (0.5 * phi).sin_cos();
    let (st, ct) = (0.5 * theta).sin_cos();
    let (sp, cp) = (0.5 * psi).sin_cos();
    [
        cf * ct * cp + sf * st * sp,
        sf * ct * cp - cf * st * sp,
        cf * st * cp + sf * ct * sp,
        cf * ct * sp - sf * st * cp,
    ]
}

/// ZYX Euler angles of a unit quaternion, φ, ψ ∈ (−π, π], θ ∈ [−π/2, π/2].
pub fn euler_from_quat(q: [f64; 4]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let phi = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let theta = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let psi = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    [wrap_pi(phi), theta, wrap_pi(psi)]
}

/// Any angle into (−π, π] (unchanged when already there).
fn wrap_angle(a: f64) -> f64 {
    if a > -PI && a <= PI {
        a
    } else {
        let r = a - 2.0 * PI * (a / (2.0 * PI)).round();
        if r > PI {
            r - 2.0 * PI
        } else {
            wrap_pi(r)
        }
    }
}

/// Maps atan2's −π to π, so the range is (−π, π].
fn wrap_pi(a: f64) -> f64 {
    if a <= -PI {
        a + 2.0 * PI
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_spec() {
        let p = Params::default();
        p.validate().unwrap();
        assert_eq!((p.ixx, p.iyy, p.izz), (7.5e-3, 7.5e-3, 1.3e-2));
        assert_eq!(p.internal_step, 0.0025);
        // Every parameter of the table has a field, whose default is the
        // table's start value (Default reads them from the table).
        for v in crate::variables::VARIABLES.iter() {
            let is_param = v.causality == crate::variables::Causality::Parameter;
            assert_eq!(
                is_param,
                p.real(v.id).is_some() || p.integer(v.id).is_some(),
                "{}",
                v.name
            );
            if let Some(x) = p.real(v.id) {
                assert_eq!(Some(x), v.start, "{}", v.name);
            }
            if let Some(x) = p.integer(v.id) {
                assert_eq!(Some(f64::from(x)), v.start, "{}", v.name);
            }
        }
    }

    #[test]
    fn validate_names_the_variable() {
        let p = Params {
            izz: 0.0,
            ..Params::default()
        };
        assert_eq!(p.validate().unwrap_err().name, "Izz");
        let p = Params {
            internal_step: 0.2,
            ..Params::default()
        };
        assert_eq!(p.validate().unwrap_err().name, "internal_step");
        let p = Params {
            disturbance_hold: 1e-5,
            ..Params::default()
        };
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("disturbance_hold"));
        let p = Params {
            tau_max_y: -0.1,
            ..Params::default()
        };
        assert_eq!(p.validate().unwrap_err().name, "tau_max_y");
        let mut p = Params::default();
        assert!(p.set_integer(VarId::DisturbanceMode, 3).is_err());
        assert!(p.set_real(VarId::Ixx, f64::NAN).is_err());
    }

    #[test]
    fn real_loop_parameters_are_checked_naming_them() {
        for (p, name) in [
            (
                Params {
                    actuator_dead_time: 0.5001,
                    ..Params::default()
                },
                "actuator_dead_time",
            ),
            (
                Params {
                    actuator_dead_time: -1e-9,
                    ..Params::default()
                },
                "actuator_dead_time",
            ),
            (
                Params {
                    actuator_time_constant: -0.1,
                    ..Params::default()
                },
                "actuator_time_constant",
            ),
            (
                Params {
                    sensor_noise_angle: -0.1,
                    ..Params::default()
                },
                "sensor_noise_angle",
            ),
            (
                Params {
                    sensor_noise_rate: 10.5,
                    ..Params::default()
                },
                "sensor_noise_rate",
            ),
            (
                Params {
                    sensor_noise_hold: 5e-5,
                    ..Params::default()
                },
                "sensor_noise_hold",
            ),
        ] {
            let e = p.validate().unwrap_err();
            assert_eq!(e.name, name);
            assert!(Model::new(p).is_err());
        }
        let p = Params {
            actuator_dead_time: 0.5,
            actuator_time_constant: 1.0,
            sensor_noise_angle: 1.0,
            sensor_noise_rate: 10.0,
            sensor_noise_hold: 1e-4,
            ..Params::default()
        };
        p.validate().unwrap();
        assert_eq!(p.delay_line_capacity(), 5002);
        assert_eq!(Params::default().delay_line_capacity(), 2);
        assert_eq!(
            Params {
                actuator_dead_time: 0.02,
                ..Params::default()
            }
            .delay_line_capacity(),
            202
        );
    }

    #[test]
    fn delay_line_is_a_bounded_fifo_equal_by_contents() {
        let mut a = DelayLine::with_capacity(3);
        assert!(a.push((1.0, [0.1; 3])) && a.push((2.0, [0.2; 3])) && a.push((3.0, [0.3; 3])));
        assert!(!a.push((4.0, [0.4; 3])), "full");
        assert_eq!(a.pop_front(), Some((1.0, [0.1; 3])));
        assert!(a.push((4.0, [0.4; 3])), "wraps around");
        assert_eq!(a.back(), Some(&(4.0, [0.4; 3])));
        let mut b = DelayLine::with_capacity(3);
        for e in a.iter() {
            b.push(e);
        }
        assert_eq!(a, b, "the same entries at another ring position");
        assert_ne!(a, DelayLine::with_capacity(4));
        assert_eq!(a.iter().map(|e| e.0).collect::<Vec<_>>(), [2.0, 3.0, 4.0]);
    }

    #[test]
    fn an_impossible_actuator_state_is_refused() {
        let p = Params {
            actuator_dead_time: 0.0003,
            ..Params::default()
        };
        let m = Model::new(p).unwrap();
        let parts = |pending: Vec<(f64, [f64; 3])>, ud: [f64; 3]| {
            Model::from_parts(
                p,
                m.quat,
                m.omega,
                m.u,
                m.d,
                0.0,
                0.0,
                &ActuatorState {
                    ud,
                    lag: [0.0; 3],
                    pending,
                },
            )
        };
        assert!(parts(vec![(1e-4, [0.5; 3]), (2e-4, [0.1; 3])], [0.0; 3]).is_ok());
        assert!(parts(vec![(2e-4, [0.5; 3]), (1e-4, [0.1; 3])], [0.0; 3]).is_err());
        assert!(
            parts(vec![(0.0, [0.5; 3])], [0.0; 3]).is_err(),
            "in the past"
        );
        assert!(parts(vec![(1e-4, [1.5; 3])], [0.0; 3]).is_err());
        assert!(parts(vec![], [-1.01; 3]).is_err());
        let six = (1..=6).map(|i| (f64::from(i) * 1e-5, [0.0; 3])).collect();
        assert!(parts(six, [0.0; 3]).is_err(), "more than the 5 it holds");
    }

    #[test]
    fn noise_streams_have_their_own_domain() {
        for k in 0..100 {
            for ch in 0..6 {
                assert_ne!(gaussian(3, k, ch), sensor_gaussian(3, k, ch));
            }
        }
        assert_eq!(wrap_angle(1.0), 1.0);
        assert!((wrap_angle(PI + 0.5) - (0.5 - PI)).abs() < 1e-15);
        assert!((wrap_angle(-PI - 0.5) - (PI - 0.5)).abs() < 1e-15);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(7.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-13);
    }

    #[test]
    fn euler_roundtrip_and_ranges() {
        for &(f, t, s) in &[(0.3, -0.2, 0.7), (-3.0, 1.2, 3.1), (2.0, -1.5, -2.5)] {
            let e = euler_from_quat(quat_from_euler(f, t, s));
            assert!(
                (e[0] - f).abs() < 1e-12 && (e[1] - t).abs() < 1e-12 && (e[2] - s).abs() < 1e-12
            );
        }
        // phi0 beyond pi comes back wrapped; -pi reads as +pi
        let e = euler_from_quat(quat_from_euler(4.0, 0.0, 0.0));
        assert!((e[0] - (4.0 - 2.0 * PI)).abs() < 1e-12);
        let e = euler_from_quat(quat_from_euler(-PI, 0.0, -PI));
        assert!(e[0] > 0.0 && e[2] > 0.0);
    }

    #[test]
    fn hold_index_boundaries_belong_to_the_interval_they_start() {
        assert_eq!(hold_index(0.03, 0.01), 3);
        assert_eq!(hold_index(0.01 + 0.01 + 0.01, 0.01), 3); // 0.030000000000000002
        assert_eq!(hold_index(0.0299999999999, 0.01), 3);
        assert_eq!(hold_index(0.0295, 0.01), 2);
        assert_eq!(hold_index(-0.005, 0.01), -1);
    }

    #[test]
    fn gaussian_moments() {
        let n = 20000;
        let (mut s, mut s2) = (0.0, 0.0);
        for k in 0..n {
            let z = gaussian(7, k, 1);
            s += z;
            s2 += z * z;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
    }

    #[test]
    fn substeps_split_at_hold_boundaries() {
        let p = Params {
            disturbance_mode: DisturbanceMode::Random,
            disturbance_hold: 0.004,
            ..Params::default()
        };
        let m = Model::new(p).unwrap();
        assert_eq!(m.next_cut(0.0, 0.0025), None);
        assert_eq!(m.next_cut(0.0025, 0.005), Some(0.004));
        assert_eq!(m.next_cut(0.004, 0.005), None);
    }
}
