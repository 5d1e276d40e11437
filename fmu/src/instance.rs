//! One FMU instance: the FMI 2.0 Co-Simulation state machine, argument
//! validation and logging around a [`Model`], FMU-state snapshots and their
//! serialisation. Safe code only; [`crate::fmi2`] is the C boundary that
//! delegates every `fmi2*` call to one method here.
//!
//! # Refused-argument policy
//! - A call that is not allowed in the current state, an unknown value
//!   reference (or one of another type), a write to an output or to a fixed
//!   parameter after `fmi2ExitInitializationMode`, a NaN/±inf value, a
//!   tunable parameter outside its range, `h ≤ 0`, a communication point
//!   that is not the FMU's time (beyond [`time_tolerance`]), a step past the
//!   stop time, FMU-state bytes that fail the checks, an unsupported
//!   function: **fmi2Error**, a message in category `logStatusError` naming
//!   the function and the reason, **nothing is changed** (a multi-value set
//!   is all-or-nothing) and the instance **stays usable** in its state.
//! - Fixed parameters out of range are refused at
//!   `fmi2ExitInitializationMode` (fmi2Error, the message names the
//!   variable); the instance stays in initialization mode, so the importer
//!   may correct the value and call it again.
//! - A panic inside the FMU (a bug) is caught at the C boundary: fmi2Error,
//!   a message, and the instance enters [`MachineState::Error`], where only
//!   `fmi2Reset`, `fmi2SetFMUstate`, `fmi2SetDebugLogging` and
//!   `fmi2FreeInstance` are accepted.
//!
//! # Logging
//! Categories: [`LOG_CATEGORIES`]. `logStatusError` and `logStatusWarning`
//! start enabled whatever `loggingOn` says (a refusal must say why);
//! `logEvents` and `logCalls` start as `loggingOn`. `fmi2SetDebugLogging`
//! switches the named categories (all of them when none is named).

use std::ffi::{CStr, CString};

use crate::model::{time_tolerance, Model, Params};
use crate::variables::{self, Causality, VarId, VarType, Variability, VARIABLES};

/// FMI 2.0 status codes (`fmi2Status`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum Status {
    /// `fmi2OK` (0): the call succeeded.
    Ok = 0,
    /// `fmi2Warning` (1): succeeded, with something worth a message (not returned here).
    Warning = 1,
    /// `fmi2Discard` (2): the step was not done, the instance still usable (not returned here).
    Discard = 2,
    /// `fmi2Error` (3): the call failed (refused or a caught panic).
    Error = 3,
    /// `fmi2Fatal` (4): all instances of the FMU are unusable (not returned here).
    Fatal = 4,
    /// `fmi2Pending` (5): an asynchronous step is still running (never returned here).
    Pending = 5,
}

/// The FMI 2.0 Co-Simulation states this FMU distinguishes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MachineState {
    /// After fmi2Instantiate or fmi2Reset: parameters and start values may be set.
    Instantiated = 0,
    /// Between fmi2EnterInitializationMode and fmi2ExitInitializationMode.
    InitializationMode = 1,
    /// Initialized and ready for fmi2DoStep (and after each successful step).
    StepComplete = 2,
    /// After fmi2Terminate: no more steps; values can still be read, fmi2Reset starts over.
    Terminated = 3,
    /// Unusable after an internal error (a caught panic).
    Error = 4,
}

/// Log categories declared in `modelDescription.xml`: (name, description).
pub const LOG_CATEGORIES: [(&str, &str); 4] = [
    (
        "logEvents",
        "State-machine transitions, resets, FMU-state restores",
    ),
    ("logStatusWarning", "Warnings"),
    (
        "logStatusError",
        "Refused calls and errors, with the reason",
    ),
    ("logCalls", "Every fmi2* call"),
];
const CAT_EVENTS: usize = 0;
const CAT_ERROR: usize = 2;
const CAT_CALLS: usize = 3;
const CATEGORY_CSTR: [&CStr; 4] = [
    c"logEvents",
    c"logStatusWarning",
    c"logStatusError",
    c"logCalls",
];

/// Receives log messages (the importer's logger in the FMU, a recorder in tests).
pub trait LogSink {
    /// Delivers `message` from instance `instance_name` with `status`, under the
    /// log category `category` (one of [`LOG_CATEGORIES`]).
    fn log(&self, instance_name: &CStr, status: Status, category: &CStr, message: &CStr);
}

/// A refused call: the reason, logged by the boundary as fmi2Error.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refused(pub String);

/// Result of an instance method.
pub type FmiResult<T = ()> = Result<T, Refused>;

fn refuse<T>(msg: impl Into<String>) -> FmiResult<T> {
    Err(Refused(msg.into()))
}

/// A complete copy of an instance's simulation state (an `fmi2FMUstate`).
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    state: MachineState,
    params: Params,
    model: Model,
    stop_time: Option<f64>,
}

/// One FMU instance.
pub struct Instance {
    name: CString,
    sink: Box<dyn LogSink>,
    logging_on_at_instantiate: bool,
    categories: [bool; 4],
    state: MachineState,
    /// Parameter values as set (checked at ExitInitializationMode).
    params: Params,
    model: Model,
    stop_time: Option<f64>,
}

impl std::fmt::Debug for Instance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Instance")
            .field("name", &self.name)
            .field("state", &self.state)
            .field("model", &self.model)
            .finish_non_exhaustive()
    }
}

/// Allowed states, named for log messages.
const SETUP: &[MachineState] = &[MachineState::Instantiated];
const BEFORE_INIT_DONE: &[MachineState] =
    &[MachineState::Instantiated, MachineState::InitializationMode];
const SET_STATES: &[MachineState] = &[
    MachineState::Instantiated,
    MachineState::InitializationMode,
    MachineState::StepComplete,
];
const GET_STATES: &[MachineState] = &[
    MachineState::InitializationMode,
    MachineState::StepComplete,
    MachineState::Terminated,
];
const STATE_STATES: &[MachineState] = &[
    MachineState::Instantiated,
    MachineState::InitializationMode,
    MachineState::StepComplete,
    MachineState::Terminated,
];

impl Instance {
    /// Checks the fmi2Instantiate arguments that decide between an instance
    /// and NULL; the error text is logged by the caller.
    pub fn check_instantiate(guid: &str, is_co_simulation: bool) -> Result<(), String> {
        if !is_co_simulation {
            return Err("fmi2Instantiate: this FMU supports Co-Simulation only (fmuType must be fmi2CoSimulation)".into());
        }
        if guid != variables::guid() {
            return Err(format!(
                "fmi2Instantiate: GUID mismatch: got {guid}, this binary is {}",
                variables::guid()
            ));
        }
        Ok(())
    }

    /// A new instance in state Instantiated with default parameters.
    pub fn new(name: &CStr, logging_on: bool, sink: Box<dyn LogSink>) -> Self {
        let params = Params::default();
        let inst = Instance {
            name: name.to_owned(),
            sink,
            logging_on_at_instantiate: logging_on,
            categories: [logging_on, true, true, logging_on],
            state: MachineState::Instantiated,
            params,
            model: Model::new_unchecked(params, 0.0),
            stop_time: None,
        };
        inst.event("instantiated");
        inst
    }

    /// The current state.
    pub fn state(&self) -> MachineState {
        self.state
    }

    /// The model (read-only; for tests and diagnostics).
    pub fn model(&self) -> &Model {
        &self.model
    }

    // ----- logging ---------------------------------------------------------

    fn emit(&self, status: Status, cat: usize, msg: &str) {
        if !self.categories[cat] {
            return;
        }
        let msg = CString::new(msg.replace('\0', " ")).unwrap_or_default();
        self.sink.log(&self.name, status, CATEGORY_CSTR[cat], &msg);
    }

    /// Logs a refusal (status Error, category logStatusError).
    pub fn log_error(&self, msg: &str) {
        self.emit(Status::Error, CAT_ERROR, msg);
    }

    fn event(&self, msg: &str) {
        self.emit(Status::Ok, CAT_EVENTS, msg);
    }

    /// Whether `logCalls` is on (the boundary checks before formatting).
    pub fn logs_calls(&self) -> bool {
        self.categories[CAT_CALLS]
    }

    /// Logs a call (category logCalls).
    pub fn log_call(&self, msg: &str) {
        self.emit(Status::Ok, CAT_CALLS, msg);
    }

    /// Called by the boundary after a caught panic: logs and enters Error.
    pub fn mark_unusable(&mut self, fname: &str, what: &str) {
        self.state = MachineState::Error;
        self.log_error(&format!(
            "{fname}: internal error ({what}); the instance is unusable until fmi2Reset, fmi2SetFMUstate or fmi2FreeInstance"
        ));
    }

    fn require(&self, fname: &str, allowed: &[MachineState]) -> FmiResult {
        if allowed.contains(&self.state) {
            return Ok(());
        }
        if self.state == MachineState::Error {
            return refuse(format!(
                "{fname}: the instance is unusable after an internal error; call fmi2Reset or fmi2FreeInstance"
            ));
        }
        refuse(format!(
            "{fname}: not allowed in state {:?} (allowed in: {:?})",
            self.state, allowed
        ))
    }

    // ----- logging control, setup, state machine ---------------------------

    /// fmi2SetDebugLogging. Allowed in every state.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> FmiResult {
        if categories.is_empty() {
            self.categories = [on; 4];
            return Ok(());
        }
        let mut idx = Vec::with_capacity(categories.len());
        for c in categories {
            match LOG_CATEGORIES.iter().position(|(n, _)| n == c) {
                Some(i) => idx.push(i),
                None => {
                    let known: Vec<_> = LOG_CATEGORIES.iter().map(|c| c.0).collect();
                    return refuse(format!(
                        "fmi2SetDebugLogging: unknown log category {c:?} (known: {known:?})"
                    ));
                }
            }
        }
        for i in idx {
            self.categories[i] = on;
        }
        Ok(())
    }

    /// fmi2SetupExperiment (tolerance is accepted and ignored: RK4 is fixed-step).
    pub fn setup_experiment(&mut self, start_time: f64, stop_time: Option<f64>) -> FmiResult {
        self.require("fmi2SetupExperiment", SETUP)?;
        if !start_time.is_finite() {
            return refuse(format!(
                "fmi2SetupExperiment: startTime {start_time} is not finite"
            ));
        }
        if let Some(stop) = stop_time {
            if !stop.is_finite() || stop < start_time {
                return refuse(format!(
                    "fmi2SetupExperiment: stopTime {stop} must be finite and >= startTime {start_time}"
                ));
            }
        }
        self.stop_time = stop_time;
        self.model.set_start_time(start_time);
        Ok(())
    }

    /// fmi2EnterInitializationMode.
    pub fn enter_initialization_mode(&mut self) -> FmiResult {
        self.require("fmi2EnterInitializationMode", SETUP)?;
        self.state = MachineState::InitializationMode;
        self.event("entered initialization mode");
        Ok(())
    }

    /// fmi2ExitInitializationMode: validates every parameter.
    pub fn exit_initialization_mode(&mut self) -> FmiResult {
        self.require(
            "fmi2ExitInitializationMode",
            &[MachineState::InitializationMode],
        )?;
        let model = match Model::with_start_time(self.params, self.model.start_time()) {
            Ok(m) => m,
            Err(e) => return refuse(format!("fmi2ExitInitializationMode: {e}")),
        };
        let (u, d) = (self.model.u(), self.model.d());
        self.model = model;
        self.model.set_u(u).map_err(|e| Refused(e.to_string()))?;
        self.model.set_d(d).map_err(|e| Refused(e.to_string()))?;
        self.state = MachineState::StepComplete;
        self.event("initialized: step mode");
        Ok(())
    }

    /// fmi2Terminate.
    pub fn terminate(&mut self) -> FmiResult {
        self.require("fmi2Terminate", &[MachineState::StepComplete])?;
        self.state = MachineState::Terminated;
        self.event("terminated");
        Ok(())
    }

    /// fmi2Reset: back to the state right after fmi2Instantiate (any state,
    /// including Error).
    pub fn reset(&mut self) -> FmiResult {
        let on = self.logging_on_at_instantiate;
        self.categories = [on, true, true, on];
        self.state = MachineState::Instantiated;
        self.params = Params::default();
        self.model = Model::new_unchecked(self.params, 0.0);
        self.stop_time = None;
        self.event("reset");
        Ok(())
    }

    // ----- variables -------------------------------------------------------

    fn lookup(fname: &str, vr: u32, ty: VarType) -> FmiResult<&'static variables::Variable> {
        match variables::by_vr(vr) {
            Some(v) if v.ty == ty => Ok(v),
            Some(v) => refuse(format!(
                "{fname}: value reference {vr} is {} of type {:?}, not {ty:?}",
                v.name, v.ty
            )),
            None => refuse(format!("{fname}: unknown value reference {vr}")),
        }
    }

    /// Whether `var` may be written now (causality/variability rules).
    fn check_writable(&self, fname: &str, var: &variables::Variable) -> FmiResult {
        match (var.causality, var.variability) {
            (Causality::Output, _) => refuse(format!("{fname}: {} is an output and cannot be set", var.name)),
            (Causality::Parameter, Variability::Fixed) if !BEFORE_INIT_DONE.contains(&self.state) => refuse(format!(
                "{fname}: {} is a fixed parameter; it can only be set before fmi2ExitInitializationMode",
                var.name
            )),
            _ => Ok(()),
        }
    }

    /// Applies one validated write.
    fn store(
        &mut self,
        var: &variables::Variable,
        value: Value,
    ) -> Result<(), crate::model::ModelError> {
        let pre_init = BEFORE_INIT_DONE.contains(&self.state);
        match (var.causality, value) {
            (Causality::Input, Value::Real(x)) => self.model.set_real(var.id, x),
            (Causality::Parameter, v) if pre_init => {
                let mut p = self.params;
                match v {
                    Value::Real(x) => p.set_real(var.id, x)?,
                    Value::Integer(n) => p.set_integer(var.id, n)?,
                }
                self.params = p;
                let (u, d) = (self.model.u(), self.model.d());
                self.model.replace_params_unchecked(p);
                self.model.set_u(u)?;
                self.model.set_d(d)
            }
            (_, Value::Real(x)) => self.model.set_real(var.id, x),
            (_, Value::Integer(n)) => self.model.set_integer(var.id, n),
        }
    }

    /// Writes `values` (converted by `value`) to `vrs`: all or nothing.
    /// Allocation-free unless call logging is on or the write is refused
    /// (the importer's hot loop sets inputs every step).
    fn set_values<T: Copy + std::fmt::Debug>(
        &mut self,
        fname: &str,
        vrs: &[u32],
        values: &[T],
        ty: VarType,
        value: fn(T) -> Value,
    ) -> FmiResult {
        self.require(fname, SET_STATES)?;
        if self.logs_calls() {
            self.log_call(&format!("{fname}(vr={vrs:?}, value={values:?})"));
        }
        // Validate everything first: all-or-nothing.
        for (&vr, &v) in vrs.iter().zip(values) {
            let var = Self::lookup(fname, vr, ty)?;
            self.check_writable(fname, var)?;
            let x = match value(v) {
                Value::Real(x) => x,
                Value::Integer(n) => f64::from(n),
            };
            if !x.is_finite() {
                return refuse(format!(
                    "{fname}: value {x} for {} is not finite; not stored",
                    var.name
                ));
            }
            if var.causality == Causality::Parameter && var.variability == Variability::Tunable {
                if let Err(e) = Params::check(var.id, x) {
                    return refuse(format!("{fname}: {e}; not stored"));
                }
            }
        }
        let backup = (self.params, self.model.clone());
        for (&vr, &v) in vrs.iter().zip(values) {
            // Looked up (and checked) in the loop above.
            let var = Self::lookup(fname, vr, ty)?;
            if let Err(e) = self.store(var, value(v)) {
                (self.params, self.model) = backup;
                return refuse(format!("{fname}: {e}; nothing stored"));
            }
        }
        Ok(())
    }

    /// fmi2SetReal.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> FmiResult {
        self.set_values("fmi2SetReal", vrs, values, VarType::Real, Value::Real)
    }

    /// fmi2SetInteger.
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> FmiResult {
        self.set_values(
            "fmi2SetInteger",
            vrs,
            values,
            VarType::Integer,
            Value::Integer,
        )
    }

    /// fmi2GetReal: fills `out` (same length as `vrs`) or nothing.
    pub fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> FmiResult {
        self.require("fmi2GetReal", GET_STATES)?;
        for &vr in vrs {
            Self::lookup("fmi2GetReal", vr, VarType::Real)?;
        }
        // The outputs (Euler angles from the quaternion, torques) are computed
        // once per call, however many of them are asked for.
        let mut outputs: Option<[f64; 9]> = None;
        let first_output = VarId::Phi as usize;
        for (&vr, o) in vrs.iter().zip(out.iter_mut()) {
            let id = variables::by_vr(vr).map(|v| v.id).expect("checked above");
            let k = (id as usize).wrapping_sub(first_output);
            *o = if k < 9 {
                outputs.get_or_insert_with(|| self.model.outputs())[k]
            } else {
                self.model
                    .get_real(id)
                    .map_err(|e| Refused(format!("fmi2GetReal: {e}")))?
            };
        }
        Ok(())
    }

    /// fmi2GetInteger.
    pub fn get_integer(&self, vrs: &[u32], out: &mut [i32]) -> FmiResult {
        self.require("fmi2GetInteger", GET_STATES)?;
        for &vr in vrs {
            Self::lookup("fmi2GetInteger", vr, VarType::Integer)?;
        }
        for (&vr, o) in vrs.iter().zip(out.iter_mut()) {
            let id = variables::by_vr(vr).map(|v| v.id).expect("checked above");
            *o = self
                .model
                .get_integer(id)
                .map_err(|e| Refused(format!("fmi2GetInteger: {e}")))?;
        }
        Ok(())
    }

    /// fmi2Get/SetBoolean and fmi2Get/SetString: the FMU has no such
    /// variables, so any value reference is unknown (an empty call succeeds).
    pub fn no_variables_of_type(&self, fname: &str, vrs: &[u32], allowed_set: bool) -> FmiResult {
        self.require(fname, if allowed_set { SET_STATES } else { GET_STATES })?;
        match vrs.first() {
            None => Ok(()),
            Some(vr) => refuse(format!(
                "{fname}: unknown value reference {vr} (this FMU has no variables of this type)"
            )),
        }
    }

    // ----- stepping --------------------------------------------------------

    /// fmi2DoStep.
    pub fn do_step(&mut self, current_communication_point: f64, h: f64) -> FmiResult {
        self.require("fmi2DoStep", &[MachineState::StepComplete])?;
        if self.logs_calls() {
            self.log_call(&format!(
                "fmi2DoStep(t={current_communication_point}, h={h})"
            ));
        }
        if !(h.is_finite() && h > 0.0) {
            return refuse(format!(
                "fmi2DoStep: communicationStepSize {h} must be finite and > 0"
            ));
        }
        let t = self.model.time();
        if !current_communication_point.is_finite()
            || (current_communication_point - t).abs() > time_tolerance(t)
        {
            return refuse(format!(
                "fmi2DoStep: currentCommunicationPoint {current_communication_point} is not the FMU's time {t}"
            ));
        }
        if let Some(stop) = self.stop_time {
            if t + h > stop + time_tolerance(stop) {
                return refuse(format!(
                    "fmi2DoStep: step to {} is past the stop time {stop}",
                    t + h
                ));
            }
        }
        self.model
            .do_step(h)
            .map_err(|e| Refused(format!("fmi2DoStep: {e}")))
    }

    /// fmi2GetRealStatus: only fmi2LastSuccessfulTime (kind 2) is provided.
    pub fn get_real_status(&self, kind: i32) -> FmiResult<f64> {
        self.require(
            "fmi2GetRealStatus",
            &[MachineState::StepComplete, MachineState::Terminated],
        )?;
        if kind == 2 {
            Ok(self.model.time())
        } else {
            refuse(format!("fmi2GetRealStatus: status kind {kind} is not provided (only fmi2LastSuccessfulTime)"))
        }
    }

    /// fmi2GetBooleanStatus: only fmi2Terminated (kind 3): never requested.
    pub fn get_boolean_status(&self, kind: i32) -> FmiResult<bool> {
        self.require(
            "fmi2GetBooleanStatus",
            &[MachineState::StepComplete, MachineState::Terminated],
        )?;
        if kind == 3 {
            Ok(false)
        } else {
            refuse(format!(
                "fmi2GetBooleanStatus: status kind {kind} is not provided (only fmi2Terminated)"
            ))
        }
    }

    /// A function this FMU does not support: always refused with a reason.
    pub fn unsupported(&self, fname: &str, why: &str) -> FmiResult {
        refuse(format!("{fname}: not supported ({why})"))
    }

    // ----- FMU state -------------------------------------------------------

    /// fmi2GetFMUstate: a copy of everything but the logger settings.
    pub fn get_state(&self) -> FmiResult<Snapshot> {
        self.require("fmi2GetFMUstate", STATE_STATES)?;
        Ok(Snapshot {
            state: self.state,
            params: self.params,
            model: self.model.clone(),
            stop_time: self.stop_time,
        })
    }

    /// Overwrites `snap` in place (fmi2GetFMUstate with a non-NULL state).
    pub fn get_state_into(&self, snap: &mut Snapshot) -> FmiResult {
        *snap = self.get_state()?;
        Ok(())
    }

    /// fmi2SetFMUstate (also accepted in Error state: a recovery).
    pub fn set_state(&mut self, snap: &Snapshot) -> FmiResult {
        if !STATE_STATES.contains(&self.state) && self.state != MachineState::Error {
            return self.require("fmi2SetFMUstate", STATE_STATES);
        }
        self.state = snap.state;
        self.params = snap.params;
        self.model = snap.model.clone();
        self.stop_time = snap.stop_time;
        self.event(&format!("FMU state restored (t = {})", self.model.time()));
        Ok(())
    }

    /// fmi2FreeFMUstate / the size and serialise calls: allowed states.
    pub fn check_state_call(&self, fname: &str) -> FmiResult {
        self.require(fname, STATE_STATES)
    }

    /// fmi2DeSerializeFMUstate: parses and checks bytes from `serialize`.
    pub fn deserialize_state(&self, bytes: &[u8]) -> FmiResult<Snapshot> {
        self.require("fmi2DeSerializeFMUstate", STATE_STATES)?;
        Snapshot::from_bytes(bytes).map_err(|e| Refused(format!("fmi2DeSerializeFMUstate: {e}")))
    }
}

/// A value being written.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Value {
    Real(f64),
    Integer(i32),
}

// ----- serialisation ------------------------------------------------------

/// `magic | version u32 | table hash u64 | payload length u32 | payload |
/// FNV-1a-64 checksum of everything before` (little endian).
const MAGIC: [u8; 8] = *b"QATT-FMU";
const FORMAT_VERSION: u32 = 1;
const HEADER_LEN: usize = 8 + 4 + 8 + 4;

fn write_params(out: &mut Vec<u8>, p: &Params) {
    for v in VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
    {
        match v.ty {
            VarType::Real => out.extend_from_slice(&p.real(v.id).unwrap_or(f64::NAN).to_le_bytes()),
            VarType::Integer => {
                out.extend_from_slice(&p.integer(v.id).unwrap_or(i32::MIN).to_le_bytes())
            }
        }
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let end = self.pos + N;
        let s = self.bytes.get(self.pos..end).ok_or("truncated payload")?;
        self.pos = end;
        Ok(s.try_into().expect("length N"))
    }
    fn f64(&mut self) -> Result<f64, String> {
        let x = f64::from_le_bytes(self.take()?);
        if x.is_finite() {
            Ok(x)
        } else {
            Err("non-finite value in payload".into())
        }
    }
    fn arr<const N: usize>(&mut self) -> Result<[f64; N], String> {
        let mut a = [0.0; N];
        for x in &mut a {
            *x = self.f64()?;
        }
        Ok(a)
    }
    fn params(&mut self) -> Result<Params, String> {
        let mut p = Params::default();
        for v in VARIABLES
            .iter()
            .filter(|v| v.causality == Causality::Parameter)
        {
            match v.ty {
                VarType::Real => p.set_real(v.id, self.f64()?),
                VarType::Integer => p.set_integer(v.id, i32::from_le_bytes(self.take()?)),
            }
            .map_err(|e| e.to_string())?;
        }
        Ok(p)
    }
}

impl Snapshot {
    /// The serialised bytes (fixed length for this FMU version).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut payload = Vec::with_capacity(512);
        payload.push(self.state as u8);
        payload.push(u8::from(self.stop_time.is_some()));
        payload.extend_from_slice(&self.stop_time.unwrap_or(0.0).to_le_bytes());
        write_params(&mut payload, &self.params);
        let (mp, quat, omega, u, d, time, start) = self.model.parts();
        write_params(&mut payload, mp);
        for x in quat
            .iter()
            .chain(&omega)
            .chain(&u)
            .chain(&d)
            .chain(&[time, start])
        {
            payload.extend_from_slice(&x.to_le_bytes());
        }
        let mut out = Vec::with_capacity(HEADER_LEN + payload.len() + 8);
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&variables::table_hash().to_le_bytes());
        out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        out.extend_from_slice(&payload);
        let mut h = variables::Fnv64::new();
        h.write(&out);
        out.extend_from_slice(&h.finish().to_le_bytes());
        out
    }

    /// Parses bytes written by [`Snapshot::to_bytes`]; rejects anything
    /// else (wrong magic, version, FMU interface, length, checksum, or
    /// contents that could not have come from this FMU).
    pub fn from_bytes(bytes: &[u8]) -> Result<Snapshot, String> {
        if bytes.len() < HEADER_LEN + 8 {
            return Err(format!(
                "{} bytes is too short for an FMU state",
                bytes.len()
            ));
        }
        if bytes[..8] != MAGIC {
            return Err("not a QuadrotorAttitude FMU state (bad magic)".into());
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version != FORMAT_VERSION {
            return Err(format!("unsupported FMU state format version {version}"));
        }
        let hash = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
        if hash != variables::table_hash() {
            return Err(
                "FMU state from another version of this FMU (interface hash differs)".into(),
            );
        }
        let len = u32::from_le_bytes(bytes[20..24].try_into().expect("4 bytes")) as usize;
        if bytes.len() != HEADER_LEN + len + 8 {
            return Err(format!(
                "length mismatch: header says {len} payload bytes, got {}",
                bytes.len()
            ));
        }
        let (body, sum) = bytes.split_at(HEADER_LEN + len);
        let mut h = variables::Fnv64::new();
        h.write(body);
        if h.finish().to_le_bytes() != sum {
            return Err("checksum mismatch: the FMU state bytes are corrupted".into());
        }
        let mut r = Reader {
            bytes: &body[HEADER_LEN..],
            pos: 0,
        };
        let state = match r.take::<1>()?[0] {
            0 => MachineState::Instantiated,
            1 => MachineState::InitializationMode,
            2 => MachineState::StepComplete,
            3 => MachineState::Terminated,
            s => return Err(format!("invalid machine state {s}")),
        };
        let stop_defined = match r.take::<1>()?[0] {
            0 => false,
            1 => true,
            _ => return Err("invalid stop-time flag".into()),
        };
        let stop = r.f64()?;
        let params = r.params()?;
        let model_params = r.params()?;
        let quat: [f64; 4] = r.arr()?;
        let omega: [f64; 3] = r.arr()?;
        let u: [f64; 3] = r.arr()?;
        let d: [f64; 3] = r.arr()?;
        let [time, start]: [f64; 2] = r.arr()?;
        if r.pos != r.bytes.len() {
            return Err("trailing bytes in payload".into());
        }
        let norm = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > 1e-9 {
            return Err("attitude quaternion is not a unit quaternion".into());
        }
        if matches!(state, MachineState::StepComplete | MachineState::Terminated) {
            model_params.validate().map_err(|e| e.to_string())?;
        }
        Ok(Snapshot {
            state,
            params,
            model: Model::from_parts(model_params, quat, omega, u, d, time, start),
            stop_time: stop_defined.then_some(stop),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::variables::VarId;
    use std::cell::RefCell;
    use std::rc::Rc;

    #[derive(Default, Clone)]
    struct Rec(Rc<RefCell<Vec<(Status, String, String)>>>);
    impl LogSink for Rec {
        fn log(&self, _n: &CStr, s: Status, c: &CStr, m: &CStr) {
            self.0.borrow_mut().push((
                s,
                c.to_string_lossy().into_owned(),
                m.to_string_lossy().into_owned(),
            ));
        }
    }

    fn inst() -> (Instance, Rec) {
        let rec = Rec::default();
        (Instance::new(c"t", false, Box::new(rec.clone())), rec)
    }

    #[test]
    fn set_is_all_or_nothing() {
        let (mut i, rec) = inst();
        i.enter_initialization_mode().unwrap();
        let e = i.set_real(&[0, 1, 99], &[0.5, 0.5, 0.5]).unwrap_err();
        assert!(e.0.contains("unknown value reference 99"), "{e:?}");
        let mut out = [9.0; 2];
        i.get_real(&[0, 1], &mut out).unwrap();
        assert_eq!(out, [0.0, 0.0]);
        assert!(
            rec.0.borrow().is_empty(),
            "the boundary logs refusals, not the method"
        );
    }

    #[test]
    fn initial_outputs_follow_parameters_in_init_mode() {
        let (mut i, _) = inst();
        i.set_real(&[VarId::Phi0.vr(), VarId::P0.vr()], &[0.25, -1.0])
            .unwrap();
        i.enter_initialization_mode().unwrap();
        let mut out = [0.0; 2];
        i.get_real(&[VarId::Phi.vr(), VarId::P.vr()], &mut out)
            .unwrap();
        assert!((out[0] - 0.25).abs() < 1e-15 && out[1] == -1.0);
    }

    #[test]
    fn serialization_rejects_corruption() {
        let (i, _) = inst();
        let bytes = i.get_state().unwrap().to_bytes();
        assert_eq!(
            Snapshot::from_bytes(&bytes).unwrap(),
            i.get_state().unwrap()
        );
        for k in [0, 9, 13, 21, 30, bytes.len() - 1] {
            let mut b = bytes.clone();
            b[k] ^= 0x40;
            assert!(Snapshot::from_bytes(&b).is_err(), "byte {k}");
        }
        assert!(Snapshot::from_bytes(&bytes[..bytes.len() - 1]).is_err());
        assert!(Snapshot::from_bytes(&[]).is_err());
    }
}
