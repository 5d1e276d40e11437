//! One AttitudeController instance: the FMI 2.0 Co-Simulation state
//! machine, argument checks, logging, the control law and FMU-state
//! snapshots. Safe code only; [`crate::fmi2`] is the C boundary.
//!
//! # Sampling semantics
//! The controller is a sampled law with direct feedthrough: the outputs are
//! `u = law(y)` for the inputs `y` last set, recomputed on every accepted
//! fmi2SetReal (and on a change of law or gains). fmi2DoStep only advances
//! the time. A master that sets `y_k` at `t_k` and reads `u` before stepping
//! the plant gets `u_k = law(y_k)` held on `[t_k, t_k+1)` (what `rsddpg
//! simulate --controller` does); a Jacobi master reads `u` after the step
//! and feeds the plant `law(y_k)` on `[t_k+1, t_k+2)`: one step late.
//!
//! # Refused-argument policy (as the plant's)
//! A call not allowed in the current state, an unknown value reference (or
//! one of another type), a write to an output or to a fixed parameter after
//! fmi2ExitInitializationMode, a NaN/±inf value, a gain out of range (< 0,
//! `rate_max` ≤ 0), `law = 0` when the FMU holds no policy, `h ≤ 0`, a
//! communication point that is not the FMU's time, a step past the stop
//! time, FMU-state bytes that fail the checks: **fmi2Error**, a message in
//! `logStatusError`, **nothing is changed** (a multi-value set is
//! all-or-nothing) and the instance **stays usable**: after a refused NaN
//! input the outputs still hold the last good command, and the next good
//! fmi2SetReal updates them. A caught panic puts the instance into
//! [`MachineState::Error`] (only fmi2Reset, fmi2SetFMUstate,
//! fmi2SetDebugLogging and fmi2FreeInstance are accepted there).

use std::ffi::{CStr, CString};
use std::path::{Path, PathBuf};

use rsddpg_controller::{Cascade, Controller, Pd, Policy};

use crate::variables::{self, controllers_of, gains_of, vr, Causality, Law, VarType, Variability};

/// FMI 2.0 status codes.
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

/// The Co-Simulation states this FMU distinguishes.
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

/// The resource file naming the exported law (`{"law": "policy"|"pd"|"cascade"}`).
pub const MANIFEST: &str = "controller.json";
/// The policy file inside `resources/`.
pub const POLICY_FILE: &str = "policy.json";

/// Receives log messages (the importer's logger, or a recorder in tests).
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

/// `|t| ≤ tolerance` for communication points: importers accumulate drift.
pub fn time_tolerance(t: f64) -> f64 {
    1e-9 * t.abs().max(1.0)
}

/// What the FMU's `resources/` provide: the law the export selected and,
/// for a policy export, the loaded policy.
#[derive(Debug, Clone)]
pub struct Resources {
    /// The `law` default of this export (the binary's [`variables::DEFAULT_LAW`]
    /// when there is no manifest).
    pub law: Law,
    /// The policy from `resources/policy.json`, if the FMU carries one.
    pub policy: Option<Policy>,
}

impl Resources {
    /// No resources: the template's default law, no policy.
    pub fn none() -> Self {
        Resources {
            law: variables::DEFAULT_LAW,
            policy: None,
        }
    }

    /// Reads `dir/controller.json` (if present) and `dir/policy.json` (if
    /// present, or required by the manifest). Errors say which file and why.
    pub fn load(dir: &Path) -> Result<Self, String> {
        let mut law = variables::DEFAULT_LAW;
        let manifest = dir.join(MANIFEST);
        if manifest.is_file() {
            let text = std::fs::read_to_string(&manifest)
                .map_err(|e| format!("cannot read {}: {e}", manifest.display()))?;
            let json: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| format!("{} is not JSON: {e}", manifest.display()))?;
            let word = json["law"]
                .as_str()
                .ok_or_else(|| format!("{}: no \"law\" string", manifest.display()))?;
            law = Law::from_word(word).ok_or_else(|| {
                format!(
                    "{}: unknown law {word:?} (policy, pd, cascade)",
                    manifest.display()
                )
            })?;
        }
        let policy_path = dir.join(POLICY_FILE);
        let policy = if policy_path.is_file() || law == Law::Policy {
            let p = Policy::load(&policy_path).map_err(|e| {
                let mut msg = e.to_string();
                let mut src = std::error::Error::source(&e);
                while let Some(s) = src {
                    msg.push_str(&format!(": {s}"));
                    src = s.source();
                }
                msg
            })?;
            if p.obs_dim() != 6 || p.act_dim() != 3 {
                return Err(format!(
                    "{}: the policy maps {} observations to {} actions; this FMU needs 6 → 3",
                    policy_path.display(),
                    p.obs_dim(),
                    p.act_dim()
                ));
            }
            Some(p)
        } else {
            None
        };
        Ok(Resources { law, policy })
    }
}

/// `fmuResourceLocation` (a `file://` URI) → a directory path.
pub fn resource_dir(uri: &str) -> Result<PathBuf, String> {
    let rest = uri
        .strip_prefix("file://")
        .or_else(|| uri.strip_prefix("file:"))
        .ok_or_else(|| format!("fmuResourceLocation {uri:?} is not a file:// URI"))?;
    // file://host/path is not supported; file:///path and file:/path are.
    let path = if rest.starts_with('/') {
        rest.to_string()
    } else if let Some(i) = rest.find('/') {
        let host = &rest[..i];
        if !host.is_empty() && host != "localhost" {
            return Err(format!("fmuResourceLocation {uri:?}: remote host {host:?}"));
        }
        rest[i..].to_string()
    } else {
        return Err(format!("fmuResourceLocation {uri:?} has no path"));
    };
    Ok(PathBuf::from(percent_decode(&path)?))
}

fn percent_decode(s: &str) -> Result<String, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = s
                .get(i + 1..i + 3)
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| format!("bad percent escape in {s:?}"))?;
            out.push(hex);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| format!("{s:?} is not UTF-8 after decoding"))
}

/// Everything an FMU state holds (the policy is not part of it: it comes
/// from the resources and never changes).
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    state: MachineState,
    time: f64,
    stop_time: Option<f64>,
    inputs: [f64; 6],
    law: Law,
    gains: [f64; 15],
}

/// One FMU instance.
pub struct Instance {
    name: CString,
    sink: Box<dyn LogSink>,
    logging_on_at_instantiate: bool,
    categories: [bool; 4],
    state: MachineState,
    resources: Resources,
    time: f64,
    stop_time: Option<f64>,
    inputs: [f64; 6],
    law: Law,
    gains: [f64; 15],
    pd: Pd,
    cascade: Cascade,
    /// `law(inputs)`, kept current by every accepted write.
    outputs: [f64; 3],
}

impl std::fmt::Debug for Instance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Instance")
            .field("name", &self.name)
            .field("state", &self.state)
            .field("law", &self.law)
            .field("inputs", &self.inputs)
            .field("outputs", &self.outputs)
            .finish_non_exhaustive()
    }
}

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
    /// The fmi2Instantiate checks that decide between an instance and NULL.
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

    /// A new instance in state Instantiated, with the export's law and the
    /// default gains.
    pub fn new(
        name: &CStr,
        logging_on: bool,
        sink: Box<dyn LogSink>,
        resources: Resources,
    ) -> Self {
        let (pd, cascade) = (Pd::default(), Cascade::default());
        let mut inst = Instance {
            name: name.to_owned(),
            sink,
            logging_on_at_instantiate: logging_on,
            categories: [logging_on, true, true, logging_on],
            state: MachineState::Instantiated,
            law: resources.law,
            resources,
            time: 0.0,
            stop_time: None,
            inputs: [0.0; 6],
            gains: gains_of(&pd, &cascade),
            pd,
            cascade,
            outputs: [0.0; 3],
        };
        inst.recompute();
        inst.event(&format!("instantiated (law {})", inst.law.word()));
        inst
    }

    /// The current state.
    pub fn state(&self) -> MachineState {
        self.state
    }

    /// The current law.
    pub fn law(&self) -> Law {
        self.law
    }

    /// The current outputs `law(inputs)`.
    pub fn outputs(&self) -> [f64; 3] {
        self.outputs
    }

    /// Re-evaluates the law for the current inputs.
    fn recompute(&mut self) {
        let mut u = [0.0; 3];
        match self.law {
            Law::Pd => self.pd.act(&self.inputs, &mut u),
            Law::Cascade => self.cascade.act(&self.inputs, &mut u),
            Law::Policy => match self.resources.policy.as_mut() {
                Some(p) => p.act(&self.inputs, &mut u),
                // Unreachable: law 0 is refused without a policy.
                None => u = [0.0; 3],
            },
        }
        self.outputs = u;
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

    /// Whether `logCalls` is on.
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

    /// fmi2SetDebugLogging (every state).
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

    /// fmi2SetupExperiment (the tolerance is ignored: nothing is integrated).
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
        self.time = start_time;
        self.stop_time = stop_time;
        Ok(())
    }

    /// fmi2EnterInitializationMode.
    pub fn enter_initialization_mode(&mut self) -> FmiResult {
        self.require("fmi2EnterInitializationMode", SETUP)?;
        self.state = MachineState::InitializationMode;
        self.event("entered initialization mode");
        Ok(())
    }

    /// fmi2ExitInitializationMode (every value was checked when it was set).
    pub fn exit_initialization_mode(&mut self) -> FmiResult {
        self.require(
            "fmi2ExitInitializationMode",
            &[MachineState::InitializationMode],
        )?;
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

    /// fmi2Reset: back to the state right after fmi2Instantiate (any state).
    pub fn reset(&mut self) -> FmiResult {
        let on = self.logging_on_at_instantiate;
        self.categories = [on, true, true, on];
        self.state = MachineState::Instantiated;
        self.time = 0.0;
        self.stop_time = None;
        self.inputs = [0.0; 6];
        self.law = self.resources.law;
        self.pd = Pd::default();
        self.cascade = Cascade::default();
        self.gains = gains_of(&self.pd, &self.cascade);
        self.recompute();
        self.event("reset");
        Ok(())
    }

    // ----- variables -------------------------------------------------------

    fn lookup(fname: &str, r: u32, ty: VarType) -> FmiResult<&'static variables::Variable> {
        match variables::by_vr(r) {
            Some(v) if v.ty == ty => Ok(v),
            Some(v) => refuse(format!(
                "{fname}: value reference {r} is {} of type {:?}, not {ty:?}",
                v.name, v.ty
            )),
            None => refuse(format!("{fname}: unknown value reference {r}")),
        }
    }

    fn check_writable(&self, fname: &str, v: &variables::Variable) -> FmiResult {
        match (v.causality, v.variability) {
            (Causality::Output, _) => refuse(format!("{fname}: {} is an output and cannot be set", v.name)),
            (Causality::Parameter, Variability::Fixed) if !BEFORE_INIT_DONE.contains(&self.state) => refuse(format!(
                "{fname}: {} is a fixed parameter; it can only be set before fmi2ExitInitializationMode",
                v.name
            )),
            _ => Ok(()),
        }
    }

    /// fmi2SetReal: inputs and gains; all-or-nothing.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> FmiResult {
        self.require("fmi2SetReal", SET_STATES)?;
        if self.logs_calls() {
            self.log_call(&format!("fmi2SetReal(vr={vrs:?}, value={values:?})"));
        }
        let mut inputs = self.inputs;
        let mut gains = self.gains;
        for (&r, &x) in vrs.iter().zip(values) {
            let v = Self::lookup("fmi2SetReal", r, VarType::Real)?;
            self.check_writable("fmi2SetReal", v)?;
            if !x.is_finite() {
                return refuse(format!(
                    "fmi2SetReal: {} = {x} is not finite; nothing was set (the outputs keep law(last good inputs))",
                    v.name
                ));
            }
            match v.causality {
                Causality::Input => inputs[(r - vr::PHI) as usize] = x,
                _ => {
                    let k = (r - vr::KP_X) as usize;
                    let ok = if k >= 12 { x > 0.0 } else { x >= 0.0 };
                    if !ok {
                        return refuse(format!(
                            "fmi2SetReal: {} = {x} is out of range ({})",
                            v.name,
                            if k >= 12 { "> 0" } else { ">= 0" }
                        ));
                    }
                    gains[k] = x;
                }
            }
        }
        self.inputs = inputs;
        if gains != self.gains {
            self.gains = gains;
            (self.pd, self.cascade) = controllers_of(&gains);
        }
        self.recompute();
        Ok(())
    }

    /// fmi2SetInteger: the `law` parameter.
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> FmiResult {
        self.require("fmi2SetInteger", SET_STATES)?;
        if self.logs_calls() {
            self.log_call(&format!("fmi2SetInteger(vr={vrs:?}, value={values:?})"));
        }
        let mut law = self.law;
        for (&r, &x) in vrs.iter().zip(values) {
            let v = Self::lookup("fmi2SetInteger", r, VarType::Integer)?;
            self.check_writable("fmi2SetInteger", v)?;
            law = match Law::from_i32(x) {
                None => return refuse(format!("fmi2SetInteger: law = {x} is not 0 (policy), 1 (pd) or 2 (cascade)")),
                Some(Law::Policy) if self.resources.policy.is_none() => {
                    return refuse(format!(
                        "fmi2SetInteger: law = 0 (policy) needs resources/{POLICY_FILE}, which this FMU does not carry (export one with `rsddpg export-fmu --controller POLICY.json`)"
                    ))
                }
                Some(l) => l,
            };
        }
        self.law = law;
        self.recompute();
        Ok(())
    }

    /// fmi2GetReal.
    pub fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> FmiResult {
        self.require("fmi2GetReal", GET_STATES)?;
        for &r in vrs {
            Self::lookup("fmi2GetReal", r, VarType::Real)?;
        }
        for (&r, o) in vrs.iter().zip(out.iter_mut()) {
            *o = match r {
                0..6 => self.inputs[r as usize],
                6..9 => self.outputs[(r - vr::U_X) as usize],
                _ => self.gains[(r - vr::KP_X) as usize],
            };
        }
        Ok(())
    }

    /// fmi2GetInteger.
    pub fn get_integer(&self, vrs: &[u32], out: &mut [i32]) -> FmiResult {
        self.require("fmi2GetInteger", GET_STATES)?;
        for &r in vrs {
            Self::lookup("fmi2GetInteger", r, VarType::Integer)?;
        }
        for o in out.iter_mut().take(vrs.len()) {
            *o = self.law as i32;
        }
        Ok(())
    }

    /// fmi2Get/SetBoolean and fmi2Get/SetString: no such variables.
    pub fn no_variables_of_type(&self, fname: &str, vrs: &[u32], is_set: bool) -> FmiResult {
        self.require(fname, if is_set { SET_STATES } else { GET_STATES })?;
        match vrs.first() {
            None => Ok(()),
            Some(r) => refuse(format!(
                "{fname}: unknown value reference {r} (this FMU has no variables of this type)"
            )),
        }
    }

    // ----- stepping --------------------------------------------------------

    /// fmi2DoStep: advances the time; the outputs stay `law(inputs)`.
    pub fn do_step(&mut self, t: f64, h: f64) -> FmiResult {
        self.require("fmi2DoStep", &[MachineState::StepComplete])?;
        if self.logs_calls() {
            self.log_call(&format!("fmi2DoStep(t={t}, h={h})"));
        }
        if !(h.is_finite() && h > 0.0) {
            return refuse(format!(
                "fmi2DoStep: communicationStepSize {h} must be finite and > 0"
            ));
        }
        if !t.is_finite() || (t - self.time).abs() > time_tolerance(self.time) {
            return refuse(format!(
                "fmi2DoStep: currentCommunicationPoint {t} is not the FMU's time {}",
                self.time
            ));
        }
        if let Some(stop) = self.stop_time {
            if self.time + h > stop + time_tolerance(stop) {
                return refuse(format!(
                    "fmi2DoStep: step to {} is past the stop time {stop}",
                    self.time + h
                ));
            }
        }
        self.time += h;
        Ok(())
    }

    /// fmi2GetRealStatus: fmi2LastSuccessfulTime (kind 2) only.
    pub fn get_real_status(&self, kind: i32) -> FmiResult<f64> {
        self.require(
            "fmi2GetRealStatus",
            &[MachineState::StepComplete, MachineState::Terminated],
        )?;
        if kind == 2 {
            Ok(self.time)
        } else {
            refuse(format!("fmi2GetRealStatus: status kind {kind} is not provided (only fmi2LastSuccessfulTime)"))
        }
    }

    /// fmi2GetBooleanStatus: fmi2Terminated (kind 3) only: never requested.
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

    /// A function this FMU does not support.
    pub fn unsupported(&self, fname: &str, why: &str) -> FmiResult {
        refuse(format!("{fname}: not supported ({why})"))
    }

    // ----- FMU state -------------------------------------------------------

    /// fmi2GetFMUstate.
    pub fn get_state(&self) -> FmiResult<Snapshot> {
        self.require("fmi2GetFMUstate", STATE_STATES)?;
        Ok(Snapshot {
            state: self.state,
            time: self.time,
            stop_time: self.stop_time,
            inputs: self.inputs,
            law: self.law,
            gains: self.gains,
        })
    }

    /// fmi2SetFMUstate (also accepted in Error state: a recovery).
    pub fn set_state(&mut self, s: &Snapshot) -> FmiResult {
        if !STATE_STATES.contains(&self.state) && self.state != MachineState::Error {
            return self.require("fmi2SetFMUstate", STATE_STATES);
        }
        if s.law == Law::Policy && self.resources.policy.is_none() {
            return refuse(
                "fmi2SetFMUstate: the state uses law 0 (policy) but this FMU carries no policy",
            );
        }
        self.state = s.state;
        self.time = s.time;
        self.stop_time = s.stop_time;
        self.inputs = s.inputs;
        self.law = s.law;
        self.gains = s.gains;
        (self.pd, self.cascade) = controllers_of(&s.gains);
        self.recompute();
        self.event(&format!("FMU state restored (t = {})", self.time));
        Ok(())
    }

    /// State checks for fmi2FreeFMUstate and the serialisation calls.
    pub fn check_state_call(&self, fname: &str) -> FmiResult {
        self.require(fname, STATE_STATES)
    }

    /// fmi2DeSerializeFMUstate.
    pub fn deserialize_state(&self, bytes: &[u8]) -> FmiResult<Snapshot> {
        self.require("fmi2DeSerializeFMUstate", STATE_STATES)?;
        Snapshot::from_bytes(bytes).map_err(|e| Refused(format!("fmi2DeSerializeFMUstate: {e}")))
    }
}

// ----- serialisation ------------------------------------------------------

/// `magic | version u32 | table hash u64 | payload length u32 | payload |
/// FNV-1a-64 of everything before` (little endian).
const MAGIC: [u8; 8] = *b"ACTL-FMU";
const FORMAT_VERSION: u32 = 1;
const HEADER_LEN: usize = 8 + 4 + 8 + 4;

impl Snapshot {
    /// The serialised bytes (fixed length).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut p = Vec::with_capacity(256);
        p.push(self.state as u8);
        p.push(self.law as u8);
        p.push(u8::from(self.stop_time.is_some()));
        for x in [self.time, self.stop_time.unwrap_or(0.0)]
            .iter()
            .chain(&self.inputs)
            .chain(&self.gains)
        {
            p.extend_from_slice(&x.to_le_bytes());
        }
        let mut out = Vec::with_capacity(HEADER_LEN + p.len() + 8);
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&variables::table_hash().to_le_bytes());
        out.extend_from_slice(&(p.len() as u32).to_le_bytes());
        out.extend_from_slice(&p);
        let mut h = variables::Fnv64::default();
        h.write(&out);
        out.extend_from_slice(&h.finish().to_le_bytes());
        out
    }

    /// Parses bytes from [`Snapshot::to_bytes`]; rejects anything else.
    pub fn from_bytes(bytes: &[u8]) -> Result<Snapshot, String> {
        if bytes.len() < HEADER_LEN + 8 {
            return Err(format!(
                "{} bytes is too short for an FMU state",
                bytes.len()
            ));
        }
        if bytes[..8] != MAGIC {
            return Err("not an AttitudeController FMU state (bad magic)".into());
        }
        let word = |a: usize, b: usize| bytes[a..b].to_vec();
        let version = u32::from_le_bytes(word(8, 12).try_into().expect("4 bytes"));
        if version != FORMAT_VERSION {
            return Err(format!("unsupported FMU state format version {version}"));
        }
        if u64::from_le_bytes(word(12, 20).try_into().expect("8 bytes")) != variables::table_hash()
        {
            return Err(
                "FMU state from another version of this FMU (interface hash differs)".into(),
            );
        }
        let len = u32::from_le_bytes(word(20, 24).try_into().expect("4 bytes")) as usize;
        if bytes.len() != HEADER_LEN + len + 8 {
            return Err(format!(
                "length mismatch: header says {len} payload bytes, got {}",
                bytes.len()
            ));
        }
        let (body, sum) = bytes.split_at(HEADER_LEN + len);
        let mut h = variables::Fnv64::default();
        h.write(body);
        if h.finish().to_le_bytes() != sum {
            return Err("checksum mismatch: the FMU state bytes are corrupted".into());
        }
        let p = &body[HEADER_LEN..];
        const N: usize = 2 + 6 + 15;
        if p.len() != 3 + 8 * N {
            return Err("payload has the wrong length".into());
        }
        let state = match p[0] {
            0 => MachineState::Instantiated,
            1 => MachineState::InitializationMode,
            2 => MachineState::StepComplete,
            3 => MachineState::Terminated,
            s => return Err(format!("invalid machine state {s}")),
        };
        let law = Law::from_i32(i32::from(p[1])).ok_or("invalid law")?;
        let stop_defined = match p[2] {
            0 => false,
            1 => true,
            _ => return Err("invalid stop-time flag".into()),
        };
        let mut x = [0.0; N];
        for (i, xi) in x.iter_mut().enumerate() {
            let o = 3 + 8 * i;
            *xi = f64::from_le_bytes(p[o..o + 8].try_into().expect("8 bytes"));
            if !xi.is_finite() {
                return Err("non-finite value in payload".into());
            }
        }
        let mut inputs = [0.0; 6];
        inputs.copy_from_slice(&x[2..8]);
        let mut gains = [0.0; 15];
        gains.copy_from_slice(&x[8..]);
        if gains[..12].iter().any(|g| *g < 0.0) || gains[12..].iter().any(|g| *g <= 0.0) {
            return Err("gain out of range in payload".into());
        }
        Ok(Snapshot {
            state,
            time: x[0],
            stop_time: stop_defined.then_some(x[1]),
            inputs,
            law,
            gains,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::RefCell;
    use std::rc::Rc;

    #[derive(Default, Clone)]
    struct Rec(Rc<RefCell<Vec<String>>>);
    impl LogSink for Rec {
        fn log(&self, _n: &CStr, _s: Status, _c: &CStr, m: &CStr) {
            self.0.borrow_mut().push(m.to_string_lossy().into_owned());
        }
    }

    fn inst(law: Law) -> Instance {
        let mut r = Resources::none();
        r.law = law;
        let mut i = Instance::new(c"t", false, Box::new(Rec::default()), r);
        i.enter_initialization_mode().unwrap();
        i
    }

    #[test]
    fn outputs_are_the_law_of_the_inputs_set() {
        let mut i = inst(Law::Pd);
        let y = [0.1, -0.2, 0.05, 0.3, -0.1, 0.02];
        i.set_real(&[0, 1, 2, 3, 4, 5], &y).unwrap();
        let mut u = [0.0; 3];
        Pd::default().act(&y, &mut u);
        assert_eq!(i.outputs(), u);
        i.set_integer(&[vr::LAW], &[2]).unwrap();
        Cascade::default().act(&y, &mut u);
        assert_eq!(i.outputs(), u);
    }

    #[test]
    fn nan_is_refused_all_or_nothing_and_the_instance_recovers() {
        let mut i = inst(Law::Pd);
        i.set_real(&[0], &[0.2]).unwrap();
        let before = i.outputs();
        let e = i.set_real(&[1, 0], &[0.1, f64::NAN]).unwrap_err();
        assert!(e.0.contains("phi = NaN is not finite"), "{e:?}");
        assert_eq!(i.outputs(), before);
        let mut y = [0.0; 2];
        i.get_real(&[0, 1], &mut y).unwrap();
        assert_eq!(y, [0.2, 0.0]);
        i.set_real(&[0], &[-0.2]).unwrap();
        assert_eq!(i.outputs()[0], -before[0]);
    }

    #[test]
    fn law_policy_without_a_policy_is_refused() {
        let mut i = inst(Law::Pd);
        assert!(i.set_integer(&[vr::LAW], &[0]).is_err());
        assert!(i.set_integer(&[vr::LAW], &[3]).is_err());
        assert_eq!(i.law(), Law::Pd);
    }

    #[test]
    fn snapshots_round_trip_and_reject_corruption() {
        let mut i = inst(Law::Cascade);
        i.set_real(&[0, vr::KP_X + 12], &[0.3, 2.0]).unwrap();
        let s = i.get_state().unwrap();
        let b = s.to_bytes();
        assert_eq!(Snapshot::from_bytes(&b).unwrap(), s);
        for k in [0, 9, 13, 21, 30, b.len() - 1] {
            let mut c = b.clone();
            c[k] ^= 0x40;
            assert!(Snapshot::from_bytes(&c).is_err(), "byte {k}");
        }
        let out = i.outputs();
        i.reset().unwrap();
        assert_ne!(i.outputs(), out);
        i.set_state(&s).unwrap();
        assert_eq!(i.outputs(), out);
    }

    #[test]
    fn resource_uris() {
        assert_eq!(
            resource_dir("file:///tmp/a%20b/resources").unwrap(),
            PathBuf::from("/tmp/a b/resources")
        );
        assert_eq!(
            resource_dir("file:/tmp/x").unwrap(),
            PathBuf::from("/tmp/x")
        );
        assert_eq!(
            resource_dir("file://localhost/tmp/x").unwrap(),
            PathBuf::from("/tmp/x")
        );
        assert!(resource_dir("http://x/y").is_err());
        assert!(resource_dir("file://host/x").is_err());
    }
}
