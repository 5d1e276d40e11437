//! One FMU instance: the FMI 2.0 Co-Simulation state machine, argument
//! checks, logging and FMU-state snapshots around a [`Model`]. Safe code
//! only; [`crate::export`] is the C boundary that delegates every `fmi2*`
//! call to one method here. The refused-argument and logging policy is in
//! the crate docs.
//!
//! What is the model's: its variables ([`Model::variable`]), what a set
//! stores and a get reads, a step, its reset and initialization, and its
//! FMU-state payload. Everything else — which call is allowed in which
//! state, value-reference lookup and type checks, the output / fixed
//! parameter write rules, `h` and communication-point checks, the stop
//! time, the log categories — is here, once.

use std::ffi::{CStr, CString};
use std::fmt::Debug;

use crate::snapshot::Snapshot;
use crate::variables::{lookup, Causality, VarType, Variability, VariableInfo};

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

/// The FMI 2.0 Co-Simulation states an instance distinguishes (the
/// discriminant is the byte in a serialised FMU state).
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

impl MachineState {
    /// The state a serialised FMU state may hold (never `Error`).
    pub fn from_byte(b: u8) -> Result<MachineState, String> {
        match b {
            0 => Ok(MachineState::Instantiated),
            1 => Ok(MachineState::InitializationMode),
            2 => Ok(MachineState::StepComplete),
            3 => Ok(MachineState::Terminated),
            s => Err(format!("invalid machine state {s}")),
        }
    }

    /// Before fmi2ExitInitializationMode: fixed parameters may still be set.
    pub fn before_init_done(self) -> bool {
        BEFORE_INIT_DONE.contains(&self)
    }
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

/// A sink that drops every message (an importer without a logger; tests).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoLog;

impl LogSink for NoLog {
    fn log(&self, _: &CStr, _: Status, _: &CStr, _: &CStr) {}
}

/// A refused call: the reason, logged by the boundary as fmi2Error.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refused(pub String);

/// Result of an instance or model method.
pub type FmiResult<T = ()> = Result<T, Refused>;

/// `Err(Refused(msg))`.
pub fn refuse<T>(msg: impl Into<String>) -> FmiResult<T> {
    Err(Refused(msg.into()))
}

/// What an FMU is: its variable table, what its variables do, its step and
/// its FMU-state payload. [`Instance`] runs the FMI state machine around it
/// and [`crate::export_fmi2!`] emits its C API.
///
/// Contracts the instance keeps: `set_*` is called only after every value
/// reference was looked up (known, of the call's type, writable in the
/// current state) and every value passed `check_*`, in order, so a model's
/// set may assume valid arguments and only has to be all-or-nothing for
/// what it can still refuse; `get_*` is called only with known value
/// references of the call's type, in a state where reading is allowed.
pub trait Model: Sized + 'static {
    /// The modelIdentifier (a C identifier; also names the FMU in messages
    /// about foreign FMU-state bytes).
    const MODEL_IDENTIFIER: &'static str;
    /// The first 8 bytes of a serialised FMU state of this FMU.
    const STATE_MAGIC: [u8; 8];
    /// The serialised FMU-state format version.
    const STATE_FORMAT_VERSION: u32;
    /// Why `fmi2SetRealInputDerivatives` is not supported
    /// (`canInterpolateInputs` is false); a plant holds its inputs.
    const NO_INPUT_DERIVATIVES: &'static str =
        "canInterpolateInputs is false: inputs are held over a step";

    /// A row of the variable table.
    type Var: VariableInfo + Debug + 'static;
    /// Everything an FMU state holds besides the machine state and stop time.
    type State: Clone + Debug + PartialEq;

    /// The GUID of the binary's own table (written into its XML).
    fn guid() -> &'static str;
    /// The hash of the binary's own interface.
    fn table_hash() -> u64;
    /// The row of the binary's own table with value reference `vr`, if any.
    fn variable(vr: u32) -> Option<&'static Self::Var>;

    /// This instance's row with value reference `vr` (what every set and
    /// get looks up). Default: [`Model::variable`]. A model whose variable
    /// table comes from its resources (read by [`Model::instantiate`], as
    /// the controller FMU's table from a task's io) overrides this and the
    /// three `instance_*` methods below together; the static ones then
    /// describe the binary's default table.
    fn instance_variable(&self, vr: u32) -> Option<&Self::Var> {
        Self::variable(vr)
    }
    /// The GUID fmi2Instantiate checks (the model exists by then: its
    /// resources decide its table). Default: [`Model::guid`].
    fn instance_guid(&self) -> &str {
        Self::guid()
    }
    /// The interface hash in this instance's serialised FMU states.
    /// Default: [`Model::table_hash`].
    fn instance_table_hash(&self) -> u64 {
        Self::table_hash()
    }
    /// Parses a payload for this instance. Default: [`Model::read_state`].
    fn instance_read_state(&self, payload: &[u8]) -> Result<Snapshot<Self>, String> {
        Self::read_state(payload)
    }

    /// A new model at fmi2Instantiate, given `fmuResourceLocation` (`None`
    /// when NULL). `Err` = NULL from fmi2Instantiate, the text logged.
    fn instantiate(resource_location: Option<&CStr>) -> Result<Self, String>;
    /// The `logEvents` message after instantiation.
    fn instantiated_event(&self) -> String {
        "instantiated".into()
    }
    /// fmi2Reset: back to what [`Model::instantiate`] gave.
    fn reset(&mut self);
    /// The FMU's current time \[s\].
    fn time(&self) -> f64;
    /// fmi2SetupExperiment (start time checked finite).
    fn setup_experiment(&mut self, start_time: f64);
    /// fmi2ExitInitializationMode: the model's own checks.
    fn exit_initialization_mode(&mut self) -> FmiResult;
    /// fmi2DoStep from [`Model::time`] by `h > 0` (arguments checked).
    fn do_step(&mut self, h: f64) -> FmiResult;

    /// Checks one value of an fmi2SetReal before anything is stored.
    fn check_real(&self, var: &Self::Var, value: f64) -> FmiResult;
    /// Stores checked values (fmi2SetReal); `state` is the instance's.
    fn set_real(&mut self, state: MachineState, vrs: &[u32], values: &[f64]) -> FmiResult;
    /// Checks one value of an fmi2SetInteger before anything is stored.
    fn check_integer(&self, var: &Self::Var, value: i32) -> FmiResult;
    /// Stores checked values (fmi2SetInteger); `state` is the instance's.
    fn set_integer(&mut self, state: MachineState, vrs: &[u32], values: &[i32]) -> FmiResult;
    /// fmi2GetReal: fills `out` (as long as `vrs`).
    fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> FmiResult;
    /// fmi2GetInteger: fills `out` (as long as `vrs`).
    fn get_integer(&self, vrs: &[u32], out: &mut [i32]) -> FmiResult;

    /// The model's part of fmi2GetFMUstate.
    fn save_state(&self) -> Self::State;
    /// The model's part of fmi2SetFMUstate; may refuse before changing anything.
    fn restore_state(&mut self, state: &Self::State) -> FmiResult;
    /// The serialised payload of `snap` (fixed layout per format version).
    fn write_state(snap: &Snapshot<Self>, payload: &mut Vec<u8>);
    /// Parses and checks a payload from [`Model::write_state`].
    fn read_state(payload: &[u8]) -> Result<Snapshot<Self>, String>;
}

/// One FMU instance around a model `M`.
pub struct Instance<M: Model> {
    name: CString,
    sink: Box<dyn LogSink>,
    logging_on_at_instantiate: bool,
    categories: [bool; 4],
    state: MachineState,
    stop_time: Option<f64>,
    model: M,
}

impl<M: Model + Debug> Debug for Instance<M> {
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
const STATUS_STATES: &[MachineState] = &[MachineState::StepComplete, MachineState::Terminated];

/// The fmi2Instantiate check before the model is made: Co-Simulation only.
/// The error text is logged by the caller (fmi2Instantiate returns NULL).
pub fn check_fmu_type(is_co_simulation: bool) -> Result<(), String> {
    if !is_co_simulation {
        return Err("fmi2Instantiate: this FMU supports Co-Simulation only (fmuType must be fmi2CoSimulation)".into());
    }
    Ok(())
}

/// The fmi2Instantiate check once the model is made: the importer's GUID
/// is the instance's ([`Model::instance_guid`]).
pub fn check_guid<M: Model>(model: &M, guid: &str) -> Result<(), String> {
    if guid != model.instance_guid() {
        return Err(format!(
            "fmi2Instantiate: GUID mismatch: got {guid}, this FMU is {}",
            model.instance_guid()
        ));
    }
    Ok(())
}

impl<M: Model> Instance<M> {
    /// A new instance of `model` in state Instantiated.
    pub fn new(name: &CStr, logging_on: bool, sink: Box<dyn LogSink>, model: M) -> Self {
        let inst = Instance {
            name: name.to_owned(),
            sink,
            logging_on_at_instantiate: logging_on,
            categories: [logging_on, true, true, logging_on],
            state: MachineState::Instantiated,
            stop_time: None,
            model,
        };
        inst.event(&inst.model.instantiated_event());
        inst
    }

    /// The current state.
    pub fn state(&self) -> MachineState {
        self.state
    }

    /// The model (read-only; for tests and diagnostics).
    pub fn model(&self) -> &M {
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

    /// Logs a state-machine event (category logEvents).
    pub fn event(&self, msg: &str) {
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
            "{fname}: not allowed in state {:?} (allowed in: {allowed:?})",
            self.state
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

    /// fmi2SetupExperiment (the tolerance is accepted and ignored).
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
        self.model.setup_experiment(start_time);
        Ok(())
    }

    /// fmi2EnterInitializationMode.
    pub fn enter_initialization_mode(&mut self) -> FmiResult {
        self.require("fmi2EnterInitializationMode", SETUP)?;
        self.state = MachineState::InitializationMode;
        self.event("entered initialization mode");
        Ok(())
    }

    /// fmi2ExitInitializationMode: the model's checks, then step mode. A
    /// refusal leaves the instance in initialization mode, so the importer
    /// may correct a value and call it again.
    pub fn exit_initialization_mode(&mut self) -> FmiResult {
        self.require(
            "fmi2ExitInitializationMode",
            &[MachineState::InitializationMode],
        )?;
        self.model.exit_initialization_mode()?;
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
        self.stop_time = None;
        self.model.reset();
        self.event("reset");
        Ok(())
    }

    // ----- variables -------------------------------------------------------

    /// Whether `var` may be written now (causality/variability rules).
    fn check_writable(&self, fname: &str, var: &M::Var) -> FmiResult {
        let v = var.scalar();
        match (v.causality, v.variability) {
            (Causality::Output, _) => refuse(format!("{fname}: {} is an output and cannot be set", v.name)),
            (Causality::Parameter, Variability::Fixed) if !self.state.before_init_done() => refuse(format!(
                "{fname}: {} is a fixed parameter; it can only be set before fmi2ExitInitializationMode",
                v.name
            )),
            _ => Ok(()),
        }
    }

    /// The common part of a set: state, call logging, and every value
    /// reference and value checked (in order) before the model stores any.
    /// Allocation-free unless call logging is on or the write is refused
    /// (the importer's hot loop sets inputs every step).
    fn check_set<T: Copy + Debug>(
        &self,
        fname: &str,
        vrs: &[u32],
        values: &[T],
        ty: VarType,
        check: impl Fn(&M, &M::Var, T) -> FmiResult,
    ) -> FmiResult {
        self.require(fname, SET_STATES)?;
        if self.logs_calls() {
            self.log_call(&format!("{fname}(vr={vrs:?}, value={values:?})"));
        }
        for (&vr, &x) in vrs.iter().zip(values) {
            let var = lookup(&self.model, fname, vr, ty)?;
            self.check_writable(fname, var)?;
            check(&self.model, var, x)?;
        }
        Ok(())
    }

    /// fmi2SetReal: all or nothing.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> FmiResult {
        self.check_set("fmi2SetReal", vrs, values, VarType::Real, M::check_real)?;
        self.model.set_real(self.state, vrs, values)
    }

    /// fmi2SetInteger: all or nothing.
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> FmiResult {
        self.check_set(
            "fmi2SetInteger",
            vrs,
            values,
            VarType::Integer,
            M::check_integer,
        )?;
        self.model.set_integer(self.state, vrs, values)
    }

    fn check_get(&self, fname: &str, vrs: &[u32], ty: VarType) -> FmiResult {
        self.require(fname, GET_STATES)?;
        for &vr in vrs {
            lookup(&self.model, fname, vr, ty)?;
        }
        Ok(())
    }

    /// fmi2GetReal: fills `out` (same length as `vrs`) or nothing.
    pub fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> FmiResult {
        self.check_get("fmi2GetReal", vrs, VarType::Real)?;
        self.model.get_real(vrs, out)
    }

    /// fmi2GetInteger: fills `out` (same length as `vrs`) or nothing.
    pub fn get_integer(&self, vrs: &[u32], out: &mut [i32]) -> FmiResult {
        self.check_get("fmi2GetInteger", vrs, VarType::Integer)?;
        self.model.get_integer(vrs, out)
    }

    /// fmi2Get/SetBoolean and fmi2Get/SetString: a table holds Real and
    /// Integer variables only, so any value reference is unknown (an empty
    /// call succeeds).
    pub fn no_variables_of_type(&self, fname: &str, vrs: &[u32], is_set: bool) -> FmiResult {
        self.require(fname, if is_set { SET_STATES } else { GET_STATES })?;
        match vrs.first() {
            None => Ok(()),
            Some(vr) => refuse(format!(
                "{fname}: unknown value reference {vr} (this FMU has no variables of this type)"
            )),
        }
    }

    // ----- stepping --------------------------------------------------------

    /// fmi2DoStep: `h` finite and > 0, the communication point the FMU's
    /// time (within [`crate::time_tolerance`]), not past the stop time.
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
            || (current_communication_point - t).abs() > crate::time_tolerance(t)
        {
            return refuse(format!(
                "fmi2DoStep: currentCommunicationPoint {current_communication_point} is not the FMU's time {t}"
            ));
        }
        if let Some(stop) = self.stop_time {
            if t + h > stop + crate::time_tolerance(stop) {
                return refuse(format!(
                    "fmi2DoStep: step to {} is past the stop time {stop}",
                    t + h
                ));
            }
        }
        self.model.do_step(h)
    }

    /// fmi2GetRealStatus: only fmi2LastSuccessfulTime (kind 2) is provided.
    pub fn get_real_status(&self, kind: i32) -> FmiResult<f64> {
        self.require("fmi2GetRealStatus", STATUS_STATES)?;
        if kind == 2 {
            Ok(self.model.time())
        } else {
            refuse(format!("fmi2GetRealStatus: status kind {kind} is not provided (only fmi2LastSuccessfulTime)"))
        }
    }

    /// fmi2GetBooleanStatus: only fmi2Terminated (kind 3): never requested.
    pub fn get_boolean_status(&self, kind: i32) -> FmiResult<bool> {
        self.require("fmi2GetBooleanStatus", STATUS_STATES)?;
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
    pub fn get_state(&self) -> FmiResult<Snapshot<M>> {
        self.require("fmi2GetFMUstate", STATE_STATES)?;
        Ok(Snapshot {
            state: self.state,
            stop_time: self.stop_time,
            model: self.model.save_state(),
        })
    }

    /// fmi2SetFMUstate (also accepted in Error state: a recovery).
    pub fn set_state(&mut self, snap: &Snapshot<M>) -> FmiResult {
        if !STATE_STATES.contains(&self.state) && self.state != MachineState::Error {
            return self.require("fmi2SetFMUstate", STATE_STATES);
        }
        self.model.restore_state(&snap.model)?;
        self.state = snap.state;
        self.stop_time = snap.stop_time;
        self.event(&format!("FMU state restored (t = {})", self.model.time()));
        Ok(())
    }

    /// fmi2FreeFMUstate / the size and serialise calls: allowed states.
    pub fn check_state_call(&self, fname: &str) -> FmiResult {
        self.require(fname, STATE_STATES)
    }

    /// The serialised bytes of `snap` (fmi2SerializeFMUstate), under this
    /// instance's interface hash.
    pub fn serialize_state(&self, snap: &Snapshot<M>) -> Vec<u8> {
        snap.to_bytes_with_hash(self.model.instance_table_hash())
    }

    /// fmi2DeSerializeFMUstate: parses and checks bytes from
    /// [`Instance::serialize_state`] (this instance's interface hash and
    /// payload layout).
    pub fn deserialize_state(&self, bytes: &[u8]) -> FmiResult<Snapshot<M>> {
        self.require("fmi2DeSerializeFMUstate", STATE_STATES)?;
        Snapshot::from_bytes_with(bytes, self.model.instance_table_hash(), |p| {
            self.model.instance_read_state(p)
        })
        .map_err(|e| Refused(format!("fmi2DeSerializeFMUstate: {e}")))
    }
}
