//! A Co-Simulation instance of an [`Fmu`], FMI 2.0 or 3.0: one type with
//! one set of methods, whichever ABI the FMU speaks. Each ABI's calls live in
//! its own file (`fmi2`, `fmi3`), where every status becomes a `Result`;
//! this one holds what both share (options, saved states, the
//! once-per-process slot) and the by-name helpers built on the typed calls.
//!
//! OK and Warning are success (a warning's messages stay in the log, see
//! [`Instance::take_log`]); Discard, Error, Fatal (and 2.0's Pending) become
//! [`Error::Call`] carrying the messages the FMU logged.
//!
//! Value references: FMI 2.0's own; for FMI 3.0 the scalar's index in the
//! model description's `variables` (see
//! [`ScalarVariable::value_reference`]).

use std::os::raw::c_void;
use std::sync::atomic::AtomicU64;
use std::sync::Mutex;

use crate::error::{Error, Result, Status};
use crate::fmu::Fmu;
use crate::logger::LogMessage;
use crate::model_description::{ScalarVariable, Value, VarType};

mod fmi2;
mod fmi3;

/// Options for instantiation (fmi2Instantiate, fmi3InstantiateCoSimulation) and the importer's side of the instance
/// (all false by default). [`Instance::new`] takes them from the [`Fmu`]
/// handle ([`Fmu::with_instance_options`]), so a tool sets them once where
/// it opens the FMU.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct InstanceOptions {
    /// `visible`: false (no GUI; batch simulation).
    pub visible: bool,
    /// `loggingOn`: false by default. Most FMUs (ours, the Reference-FMUs)
    /// still report errors and warnings through the logger (the status
    /// categories), which is what [`Error::Call`] attaches; loggingOn adds
    /// debug categories (every call, every event), which costs time on
    /// every step. Some log nothing at all with it off — pythonfmu's binary
    /// drops even the Python exception behind an fmi2Fatal —, and then
    /// [`Error::Call`] says so. Messages go to a bounded per-instance
    /// buffer, not to the terminal (see `echo_log`).
    pub logging_on: bool,
    /// Also print every message the FMU logs to stderr as it arrives
    /// (`rsddpg` sets it from `RSDDPG_FMU_LOG=1`; the library reads no
    /// environment variable).
    pub echo_log: bool,
}

/// A saved FMU state (fmi2GetFMUstate / fmi3GetFMUState). Belongs to the
/// instance that made it; freed by [`Instance::free_fmu_state`] or, at the
/// latest, when that instance is dropped.
#[derive(Debug)]
pub struct FmuState {
    pub(crate) ptr: *mut c_void,
    pub(crate) owner: u64,
}

// SAFETY: an opaque pointer that is only ever passed back to the instance
// that owns it (checked by `owner`), which is used from one thread at a time.
unsafe impl Send for FmuState {}

pub(crate) static NEXT_ID: AtomicU64 = AtomicU64::new(1);

/// (GUID, instance name) of every live instance of an FMU that declares
/// canBeInstantiatedOnlyOncePerProcess="true" (such FMUs keep global state:
/// a second instance would corrupt the first).
static ONCE_PER_PROCESS: Mutex<Vec<(String, String)>> = Mutex::new(Vec::new());

/// Holds an FMU's once-per-process slot; frees it on drop (after
/// fmi2FreeInstance / fmi3FreeInstance: it is a field of the instance).
#[derive(Debug)]
pub(crate) struct OncePerProcessSlot {
    guid: String,
}

impl OncePerProcessSlot {
    pub(crate) fn take(fmu: &Fmu, name: &str) -> Result<Option<Self>> {
        let md = &fmu.inner.md;
        if !md.co_simulation.can_be_instantiated_only_once_per_process {
            return Ok(None);
        }
        let mut live = ONCE_PER_PROCESS.lock().unwrap_or_else(|p| p.into_inner());
        if let Some((_, other)) = live.iter().find(|(g, _)| *g == md.guid) {
            return Err(Error::OncePerProcess {
                model: md.model_name.clone(),
                instance: name.to_string(),
                live: other.clone(),
            });
        }
        live.push((md.guid.clone(), name.to_string()));
        Ok(Some(Self {
            guid: md.guid.clone(),
        }))
    }
}

impl Drop for OncePerProcessSlot {
    fn drop(&mut self) {
        let mut live = ONCE_PER_PROCESS.lock().unwrap_or_else(|p| p.into_inner());
        live.retain(|(g, _)| *g != self.guid);
    }
}

enum Backend {
    V2(fmi2::Instance2),
    V3(fmi3::Instance3),
}

/// One Co-Simulation instance (FMI 2.0 or 3.0).
pub struct Instance {
    inner: Backend,
}

impl std::fmt::Debug for Instance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Instance")
            .field("name", &self.name())
            .field("model", &self.fmu().model_description().model_name)
            .field("fmi_version", &self.fmu().model_description().fmi_version)
            .finish()
    }
}

/// The same call on either backend.
macro_rules! on {
    ($inner:expr, $i:ident => $call:expr) => {
        match $inner {
            Backend::V2($i) => $call,
            Backend::V3($i) => $call,
        }
    };
}

impl Instance {
    /// Instantiates as Co-Simulation with the options of the `fmu` handle
    /// ([`Fmu::instance_options`]; default: all off).
    pub fn new(fmu: &Fmu, name: &str) -> Result<Self> {
        Self::with_options(fmu, name, fmu.instance_options())
    }

    /// fmi2Instantiate / fmi3InstantiateCoSimulation (no event mode, no
    /// early return, no intermediate update). An FMU that declares
    /// canBeInstantiatedOnlyOncePerProcess="true" gets at most one live
    /// instance per process ([`Error::OncePerProcess`] otherwise).
    pub fn with_options(fmu: &Fmu, name: &str, options: InstanceOptions) -> Result<Self> {
        let inner = if fmu.model_description().is_fmi3() {
            Backend::V3(fmi3::Instance3::new(fmu, name, options)?)
        } else {
            Backend::V2(fmi2::Instance2::new(fmu, name, options)?)
        };
        crate::fmu::pin_python_thread();
        Ok(Instance { inner })
    }

    /// The variable named `name`, or [`Error::UnknownVariable`].
    pub fn variable(&self, name: &str) -> Result<&ScalarVariable> {
        self.fmu().model_description().variable(name)
    }

    /// The value reference of `name` (what the typed calls take).
    pub fn value_reference(&self, name: &str) -> Result<u32> {
        Ok(self.variable(name)?.value_reference)
    }

    /// Reads Integer or Enumeration scalars as i64: FMI 2.0's i32 widened;
    /// FMI 3.0 every integer type exactly (a UInt64 above i64::MAX is an
    /// error).
    pub fn get_int64(&mut self, vrs: &[u32], values: &mut [i64]) -> Result<()> {
        on!(&mut self.inner, i => i.get_int64(vrs, values))
    }

    /// FMI 3.0: Some(lastSuccessfulTime) when the last fmi3DoStep set
    /// terminateSimulation (the FMU asks to end the simulation there).
    /// Always None for FMI 2.0, whose FMUs say it with fmi2Discard and
    /// fmi2Terminated ([`Instance::terminated`]).
    pub fn terminate_requested(&self) -> Option<f64> {
        match &self.inner {
            Backend::V2(_) => None,
            Backend::V3(i) => i.terminate_requested(),
        }
    }

    /// The FMU this is an instance of.
    pub fn fmu(&self) -> &Fmu {
        on!(&self.inner, i => i.fmu())
    }

    /// The instance name.
    pub fn name(&self) -> &str {
        on!(&self.inner, i => i.name())
    }

    /// Takes the messages the FMU logged since the last take (or the last
    /// failed call, whose error carried them).
    pub fn take_log(&self) -> Vec<LogMessage> {
        on!(&self.inner, i => i.take_log())
    }

    /// fmi2SetDebugLogging / fmi3SetDebugLogging.
    pub fn set_debug_logging(&mut self, logging_on: bool, categories: &[&str]) -> Result<()> {
        on!(&mut self.inner, i => i.set_debug_logging(logging_on, categories))
    }

    /// fmi2SetupExperiment: `tolerance` and `stop_time` are passed as
    /// "defined" when `Some`. FMI 3.0 has no such call: the values are kept
    /// for fmi3EnterInitializationMode.
    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<()> {
        on!(&mut self.inner, i => i.setup_experiment(tolerance, start_time, stop_time))
    }

    /// fmi2EnterInitializationMode / fmi3EnterInitializationMode (with the
    /// experiment of [`Instance::setup_experiment`]).
    pub fn enter_initialization_mode(&mut self) -> Result<()> {
        on!(&mut self.inner, i => i.enter_initialization_mode())
    }

    /// fmi2ExitInitializationMode / fmi3ExitInitializationMode.
    pub fn exit_initialization_mode(&mut self) -> Result<()> {
        on!(&mut self.inner, i => i.exit_initialization_mode())
    }

    /// fmi2Terminate / fmi3Terminate.
    pub fn terminate(&mut self) -> Result<()> {
        on!(&mut self.inner, i => i.terminate())
    }

    /// fmi2Reset / fmi3Reset: back to the state right after instantiation
    /// (start values from the model description).
    pub fn reset(&mut self) -> Result<()> {
        on!(&mut self.inner, i => i.reset())
    }

    /// fmi2DoStep / fmi3DoStep from `t` over `h`. An FMI 3.0 FMU that asks to
    /// end the simulation in the step says so in
    /// [`Instance::terminate_requested`].
    pub fn do_step(&mut self, t: f64, h: f64, no_set_fmu_state_prior: bool) -> Result<()> {
        crate::fmu::pin_python_thread();
        on!(&mut self.inner, i => i.do_step(t, h, no_set_fmu_state_prior))
    }

    /// fmi2CancelStep (FMI 2.0 only).
    pub fn cancel_step(&mut self) -> Result<()> {
        on!(&mut self.inner, i => i.cancel_step())
    }

    /// fmi2GetRealStatus(fmi2LastSuccessfulTime); FMI 3.0: the last
    /// fmi3DoStep's lastSuccessfulTime.
    pub fn last_successful_time(&mut self) -> Result<f64> {
        on!(&mut self.inner, i => i.last_successful_time())
    }

    /// fmi2GetBooleanStatus(fmi2Terminated); FMI 3.0: the last fmi3DoStep's
    /// terminateSimulation.
    pub fn terminated(&mut self) -> Result<bool> {
        on!(&mut self.inner, i => i.terminated())
    }

    /// fmi2GetStatus(fmi2DoStepStatus) as a [`Status`] (FMI 2.0 only).
    pub fn do_step_status(&mut self) -> Result<Status> {
        on!(&mut self.inner, i => i.do_step_status())
    }

    /// fmi2GetStringStatus(fmi2PendingStatus): the description of a
    /// pending asynchronous step (FMI 2.0 only).
    pub fn pending_status(&mut self) -> Result<String> {
        on!(&mut self.inner, i => i.pending_status())
    }

    /// fmi2GetDirectionalDerivative / fmi3GetDirectionalDerivative:
    /// dv_unknown = J(unknown, known) · dv_known.
    pub fn get_directional_derivative(
        &mut self,
        unknown: &[u32],
        known: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> Result<()> {
        on!(&mut self.inner, i => i.get_directional_derivative(unknown, known, dv_known, dv_unknown))
    }

    /// fmi2SetRealInputDerivatives (FMI 2.0 only).
    pub fn set_real_input_derivatives(
        &mut self,
        vrs: &[u32],
        order: &[i32],
        values: &[f64],
    ) -> Result<()> {
        on!(&mut self.inner, i => i.set_real_input_derivatives(vrs, order, values))
    }

    /// fmi2GetRealOutputDerivatives (FMI 2.0 only).
    pub fn get_real_output_derivatives(
        &mut self,
        vrs: &[u32],
        order: &[i32],
        values: &mut [f64],
    ) -> Result<()> {
        on!(&mut self.inner, i => i.get_real_output_derivatives(vrs, order, values))
    }

    /// Reads Real scalars (fmi2GetReal; FMI 3.0: fmi3GetFloat64 / Float32,
    /// one call when all are scalar Float64).
    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<()> {
        on!(&mut self.inner, i => i.get_real(vrs, values))
    }

    /// Writes Real scalars (fmi2SetReal; FMI 3.0: fmi3SetFloat64 / Float32).
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        on!(&mut self.inner, i => i.set_real(vrs, values))
    }

    /// Reads Integer or Enumeration scalars (fmi2GetInteger; FMI 3.0: its
    /// integer type, an error for a value outside i32).
    pub fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Result<()> {
        on!(&mut self.inner, i => i.get_integer(vrs, values))
    }

    /// Writes Integer or Enumeration scalars (fmi2SetInteger; FMI 3.0: its
    /// integer type, an error for a value outside it).
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<()> {
        on!(&mut self.inner, i => i.set_integer(vrs, values))
    }

    /// Reads Boolean scalars.
    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [bool]) -> Result<()> {
        on!(&mut self.inner, i => i.get_boolean(vrs, values))
    }

    /// Writes Boolean scalars.
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<()> {
        on!(&mut self.inner, i => i.set_boolean(vrs, values))
    }

    /// Reads String scalars (copied out; an FMI 3.0 Binary as lowercase hex).
    pub fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>> {
        on!(&mut self.inner, i => i.get_string(vrs))
    }

    /// Writes String scalars (an FMI 3.0 Binary from hex).
    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<()> {
        on!(&mut self.inner, i => i.set_string(vrs, values))
    }

    /// fmi2GetFMUstate / fmi3GetFMUState into a new state.
    pub fn get_fmu_state(&mut self) -> Result<FmuState> {
        on!(&mut self.inner, i => i.get_fmu_state())
    }

    /// fmi2GetFMUstate / fmi3GetFMUState into an existing state (overwrites
    /// it, no allocation for FMUs that reuse it).
    pub fn update_fmu_state(&mut self, state: &mut FmuState) -> Result<()> {
        on!(&mut self.inner, i => i.update_fmu_state(state))
    }

    /// fmi2SetFMUstate / fmi3SetFMUState: restores a state taken from this
    /// instance.
    pub fn set_fmu_state(&mut self, state: &FmuState) -> Result<()> {
        on!(&mut self.inner, i => i.set_fmu_state(state))
    }

    /// fmi2FreeFMUstate / fmi3FreeFMUState.
    pub fn free_fmu_state(&mut self, state: FmuState) -> Result<()> {
        on!(&mut self.inner, i => i.free_fmu_state(state))
    }

    /// The serialised bytes of a state (…SerializedFMUstateSize + …SerializeFMUstate).
    pub fn serialize_fmu_state(&mut self, state: &FmuState) -> Result<Vec<u8>> {
        on!(&mut self.inner, i => i.serialize_fmu_state(state))
    }

    /// …DeSerializeFMUstate into a new state of this instance.
    pub fn deserialize_fmu_state(&mut self, bytes: &[u8]) -> Result<FmuState> {
        on!(&mut self.inner, i => i.deserialize_fmu_state(bytes))
    }

    // ------------------------------------------------------ values by name

    fn typed(&self, name: &str, ty: VarType) -> Result<u32> {
        let v = self.variable(name)?;
        let ok = v.ty == ty || (ty == VarType::Integer && v.ty == VarType::Enumeration);
        if !ok {
            return Err(Error::WrongType {
                name: name.into(),
                message: format!("is {:?}, not {:?}", v.ty, ty),
            });
        }
        Ok(v.value_reference)
    }

    /// Reads the Real variable `name`.
    pub fn get_real_by_name(&mut self, name: &str) -> Result<f64> {
        let vr = self.typed(name, VarType::Real)?;
        let mut v = [0.0];
        self.get_real(&[vr], &mut v)?;
        Ok(v[0])
    }

    /// Writes the Real variable `name`.
    pub fn set_real_by_name(&mut self, name: &str, value: f64) -> Result<()> {
        let vr = self.typed(name, VarType::Real)?;
        self.set_real(&[vr], &[value])
    }

    /// Reads the Integer (or Enumeration) variable `name`.
    pub fn get_integer_by_name(&mut self, name: &str) -> Result<i32> {
        let vr = self.typed(name, VarType::Integer)?;
        let mut v = [0];
        self.get_integer(&[vr], &mut v)?;
        Ok(v[0])
    }

    /// Writes the Integer (or Enumeration) variable `name`.
    pub fn set_integer_by_name(&mut self, name: &str, value: i32) -> Result<()> {
        let vr = self.typed(name, VarType::Integer)?;
        self.set_integer(&[vr], &[value])
    }

    /// Reads the Boolean variable `name`.
    pub fn get_boolean_by_name(&mut self, name: &str) -> Result<bool> {
        let vr = self.typed(name, VarType::Boolean)?;
        let mut v = [false];
        self.get_boolean(&[vr], &mut v)?;
        Ok(v[0])
    }

    /// Writes the Boolean variable `name`.
    pub fn set_boolean_by_name(&mut self, name: &str, value: bool) -> Result<()> {
        let vr = self.typed(name, VarType::Boolean)?;
        self.set_boolean(&[vr], &[value])
    }

    /// Reads a Real, Integer, Enumeration or Boolean variable as a number
    /// (Boolean as 0/1).
    pub fn get_number(&mut self, name: &str) -> Result<f64> {
        let v = self.variable(name)?;
        let (ty, vr) = (v.ty, v.value_reference);
        match ty {
            VarType::Real => {
                let mut x = [0.0];
                self.get_real(&[vr], &mut x)?;
                Ok(x[0])
            }
            VarType::Integer | VarType::Enumeration => {
                let mut x = [0];
                self.get_int64(&[vr], &mut x)?;
                Ok(x[0] as f64)
            }
            VarType::Boolean => {
                let mut x = [false];
                self.get_boolean(&[vr], &mut x)?;
                Ok(if x[0] { 1.0 } else { 0.0 })
            }
            VarType::String => Err(Error::WrongType {
                name: name.into(),
                message: "is a String, not a number".into(),
            }),
        }
    }

    /// Writes a number to a Real, Integer, Enumeration or Boolean variable,
    /// converted to its type: an Integer must be integral and in range, a
    /// Boolean must be 0 or 1.
    pub fn set_number(&mut self, name: &str, value: f64) -> Result<()> {
        let v = self.variable(name)?;
        let (ty, vr) = (v.ty, v.value_reference);
        match ty {
            VarType::Real => self.set_real(&[vr], &[value]),
            VarType::Integer | VarType::Enumeration => {
                let i = number_to_i32(name, value)?;
                self.set_integer(&[vr], &[i])
            }
            VarType::Boolean => {
                let b = if value == 0.0 {
                    false
                } else if value == 1.0 {
                    true
                } else {
                    return Err(Error::WrongType {
                        name: name.into(),
                        message: format!("is a Boolean; {value} is neither 0 nor 1"),
                    });
                };
                self.set_boolean(&[vr], &[b])
            }
            VarType::String => Err(Error::WrongType {
                name: name.into(),
                message: "is a String, not a number".into(),
            }),
        }
    }

    /// Writes a typed value to the variable `name` (a String to a String
    /// variable, a number via [`Instance::set_number`]).
    pub fn set_value(&mut self, name: &str, value: &Value) -> Result<()> {
        match value {
            Value::String(s) => {
                let vr = self.typed(name, VarType::String)?;
                self.set_string(&[vr], &[s.as_str()])
            }
            other => self.set_number(name, other.as_f64().unwrap_or(0.0)),
        }
    }
}

pub(crate) fn same_len(vrs: usize, values: usize) -> Result<()> {
    if vrs != values {
        return Err(Error::InvalidArgument(format!(
            "{vrs} value references but {values} values"
        )));
    }
    Ok(())
}

pub(crate) fn number_to_i32(name: &str, value: f64) -> Result<i32> {
    if value.fract() != 0.0 || !(f64::from(i32::MIN)..=f64::from(i32::MAX)).contains(&value) {
        return Err(Error::WrongType {
            name: name.into(),
            message: format!("is an Integer; {value} is not an integer in range"),
        });
    }
    Ok(value as i32)
}
