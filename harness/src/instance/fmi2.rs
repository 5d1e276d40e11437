//! The FMI 2.0 Co-Simulation instance: RAII over fmi2Instantiate /
//! fmi2FreeInstance, with every fmi2* call wrapped so that its status becomes
//! a `Result` here and nowhere else.
//!
//! fmi2OK and fmi2Warning are success (a warning's messages stay in the log,
//! see [`Instance::take_log`](super::Instance::take_log)); fmi2Discard,
//! fmi2Error, fmi2Fatal and fmi2Pending become [`Error::Call`] carrying the
//! messages the FMU logged.

use std::ffi::{CStr, CString};
use std::os::raw::c_void;
use std::sync::atomic::Ordering;

use super::{same_len, FmuState, InstanceOptions, OncePerProcessSlot, NEXT_ID};
use crate::error::{Error, Result, Status};
use crate::ffi::{self, Api, Fmi2CallbackFunctions, Fmi2Component, Fmi2FmuState, Fmi2StatusRaw};
use crate::fmu::Fmu;
use crate::logger::{LogEnv, LogMessage, LogMessages};

/// One FMI 2.0 Co-Simulation instance.
pub(crate) struct Instance2 {
    fmu: Fmu,
    component: Fmi2Component,
    name: String,
    id: u64,
    live_states: Vec<Fmi2FmuState>,
    bool_scratch: Vec<ffi::Fmi2Boolean>,
    int_scratch: Vec<i32>,
    /// loggingOn as last told to the FMU (fmi2Instantiate,
    /// fmi2SetDebugLogging), for [`Error::Call`].
    logging_on: bool,
    // The FMU may keep pointers to both until fmi2FreeInstance: boxed (fixed
    // addresses) and dropped after it (see Drop).
    _callbacks: Box<Fmi2CallbackFunctions>,
    log: Box<LogEnv>,
    // Released after fmi2FreeInstance (fields drop after `Drop::drop`).
    _once: Option<OncePerProcessSlot>,
}

// SAFETY: FMI 2.0 allows an instance to be used from any thread as long as
// calls on it are not concurrent; `Instance` is not `Sync` and every call takes
// `&mut self` (or `&self` only for functions without FMU side effects on
// shared data). The library stays loaded through the `Fmu` handle.
unsafe impl Send for Instance2 {}

impl std::fmt::Debug for Instance2 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Instance2")
            .field("name", &self.name)
            .field("model", &self.fmu.inner.md.model_name)
            .finish()
    }
}

impl Instance2 {
    /// fmi2Instantiate as Co-Simulation. An FMU that declares
    /// canBeInstantiatedOnlyOncePerProcess="true" gets at most one live
    /// instance per process ([`Error::OncePerProcess`] otherwise).
    pub(crate) fn new(fmu: &Fmu, name: &str, options: InstanceOptions) -> Result<Self> {
        let md = &fmu.inner.md;
        let cname = CString::new(name)
            .map_err(|_| Error::InvalidArgument(format!("instance name {name:?} contains NUL")))?;
        let guid = CString::new(md.guid.as_str())
            .map_err(|_| Error::InvalidArgument("the GUID contains NUL".into()))?;
        let resources = CString::new(fmu.inner.resource_uri.as_str())
            .map_err(|_| Error::InvalidArgument("the resource path contains NUL".into()))?;
        let once = OncePerProcessSlot::take(fmu, name)?;
        let log = LogEnv::new(options.echo_log);
        let callbacks = Box::new(Fmi2CallbackFunctions {
            logger: Some(ffi::rsddpg_harness_logger),
            allocate_memory: Some(ffi::rsddpg_harness_calloc),
            free_memory: Some(ffi::rsddpg_harness_free),
            step_finished: None,
            component_environment: &*log as *const LogEnv as *mut c_void,
        });
        // SAFETY: all strings are NUL-terminated and outlive the call (the
        // FMU must copy what it keeps); callbacks and log are boxed and live
        // until after fmi2FreeInstance.
        let component = unsafe {
            (fmu.inner.api2().instantiate)(
                cname.as_ptr(),
                ffi::FMI2_COSIMULATION,
                guid.as_ptr(),
                resources.as_ptr(),
                &*callbacks,
                fmi_bool(options.visible),
                fmi_bool(options.logging_on),
            )
        };
        if component.is_null() {
            return Err(Error::InstantiateFailed {
                model: md.model_name.clone(),
                instance: name.to_string(),
                log: LogMessages(log.buffer().take()),
            });
        }
        Ok(Instance2 {
            fmu: fmu.clone(),
            component,
            name: name.to_string(),
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            live_states: Vec::new(),
            bool_scratch: Vec::new(),
            int_scratch: Vec::new(),
            logging_on: options.logging_on,
            _callbacks: callbacks,
            log,
            _once: once,
        })
    }

    fn api(&self) -> &Api {
        self.fmu.inner.api2()
    }

    /// The FMU this is an instance of.
    pub fn fmu(&self) -> &Fmu {
        &self.fmu
    }

    /// The instance name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Takes the messages the FMU logged since the last take (or the last
    /// failed call, whose error carried them).
    pub fn take_log(&self) -> Vec<LogMessage> {
        self.log.buffer().take()
    }

    fn check(&self, function: &'static str, raw: Fmi2StatusRaw) -> Result<()> {
        match Status::from_raw(raw) {
            Status::Ok | Status::Warning => Ok(()),
            status => Err(Error::Call {
                function,
                status,
                instance: self.name.clone(),
                log: LogMessages(self.log.buffer().take()),
                logging_on: self.logging_on,
            }),
        }
    }

    fn unsupported(&self, function: &'static str) -> Error {
        Error::Unsupported {
            model: self.fmu.inner.md.model_name.clone(),
            function,
        }
    }

    /// fmi2SetDebugLogging.
    pub fn set_debug_logging(&mut self, logging_on: bool, categories: &[&str]) -> Result<()> {
        let owned = categories
            .iter()
            .map(|c| CString::new(*c))
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|_| Error::InvalidArgument("a log category contains NUL".into()))?;
        let ptrs: Vec<ffi::Fmi2String> = owned.iter().map(|c| c.as_ptr()).collect();
        // SAFETY: live component; ptrs has categories.len() valid C strings.
        let s = unsafe {
            (self.api().set_debug_logging)(
                self.component,
                fmi_bool(logging_on),
                ptrs.len(),
                if ptrs.is_empty() {
                    std::ptr::null()
                } else {
                    ptrs.as_ptr()
                },
            )
        };
        self.check("fmi2SetDebugLogging", s)?;
        self.logging_on = logging_on;
        Ok(())
    }

    /// fmi2SetupExperiment: `tolerance` and `stop_time` are passed as
    /// "defined" when `Some`.
    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<()> {
        // SAFETY: live component; plain values.
        let s = unsafe {
            (self.api().setup_experiment)(
                self.component,
                fmi_bool(tolerance.is_some()),
                tolerance.unwrap_or(0.0),
                start_time,
                fmi_bool(stop_time.is_some()),
                stop_time.unwrap_or(0.0),
            )
        };
        self.check("fmi2SetupExperiment", s)
    }

    /// fmi2EnterInitializationMode.
    pub fn enter_initialization_mode(&mut self) -> Result<()> {
        // SAFETY: live component.
        let s = unsafe { (self.api().enter_initialization_mode)(self.component) };
        self.check("fmi2EnterInitializationMode", s)
    }

    /// fmi2ExitInitializationMode.
    pub fn exit_initialization_mode(&mut self) -> Result<()> {
        // SAFETY: live component.
        let s = unsafe { (self.api().exit_initialization_mode)(self.component) };
        self.check("fmi2ExitInitializationMode", s)
    }

    /// fmi2Terminate.
    pub fn terminate(&mut self) -> Result<()> {
        // SAFETY: live component.
        let s = unsafe { (self.api().terminate)(self.component) };
        self.check("fmi2Terminate", s)
    }

    /// fmi2Reset: back to the state right after instantiation (start values
    /// from the model description).
    pub fn reset(&mut self) -> Result<()> {
        // SAFETY: live component.
        let s = unsafe { (self.api().reset)(self.component) };
        self.check("fmi2Reset", s)
    }

    /// fmi2DoStep from `t` over `h`.
    pub fn do_step(&mut self, t: f64, h: f64, no_set_fmu_state_prior: bool) -> Result<()> {
        // SAFETY: live component; plain values.
        let s =
            unsafe { (self.api().do_step)(self.component, t, h, fmi_bool(no_set_fmu_state_prior)) };
        self.check("fmi2DoStep", s)
    }

    /// fmi2CancelStep.
    pub fn cancel_step(&mut self) -> Result<()> {
        let f = self
            .api()
            .cancel_step
            .ok_or_else(|| self.unsupported("fmi2CancelStep"))?;
        // SAFETY: live component.
        let s = unsafe { f(self.component) };
        self.check("fmi2CancelStep", s)
    }

    /// fmi2GetRealStatus(fmi2LastSuccessfulTime).
    pub fn last_successful_time(&mut self) -> Result<f64> {
        let f = self
            .api()
            .get_real_status
            .ok_or_else(|| self.unsupported("fmi2GetRealStatus"))?;
        let mut v = 0.0;
        // SAFETY: live component; v is a valid out pointer.
        let s = unsafe { f(self.component, ffi::FMI2_LAST_SUCCESSFUL_TIME, &mut v) };
        self.check("fmi2GetRealStatus", s)?;
        Ok(v)
    }

    /// fmi2GetBooleanStatus(fmi2Terminated).
    pub fn terminated(&mut self) -> Result<bool> {
        let f = self
            .api()
            .get_boolean_status
            .ok_or_else(|| self.unsupported("fmi2GetBooleanStatus"))?;
        let mut v = ffi::FMI2_FALSE;
        // SAFETY: live component; v is a valid out pointer.
        let s = unsafe { f(self.component, ffi::FMI2_TERMINATED, &mut v) };
        self.check("fmi2GetBooleanStatus", s)?;
        Ok(v != ffi::FMI2_FALSE)
    }

    /// fmi2GetStatus(fmi2DoStepStatus) as a [`Status`].
    pub fn do_step_status(&mut self) -> Result<Status> {
        let f = self
            .api()
            .get_status
            .ok_or_else(|| self.unsupported("fmi2GetStatus"))?;
        let mut v: Fmi2StatusRaw = 0;
        // SAFETY: live component; v is a valid out pointer.
        let s = unsafe { f(self.component, ffi::FMI2_DO_STEP_STATUS, &mut v) };
        self.check("fmi2GetStatus", s)?;
        Ok(Status::from_raw(v))
    }

    /// fmi2GetStringStatus(fmi2PendingStatus): the description of a
    /// pending asynchronous step.
    pub fn pending_status(&mut self) -> Result<String> {
        let f = self
            .api()
            .get_string_status
            .ok_or_else(|| self.unsupported("fmi2GetStringStatus"))?;
        let mut v: ffi::Fmi2String = std::ptr::null();
        // SAFETY: live component; v is a valid out pointer.
        let s = unsafe { f(self.component, ffi::FMI2_PENDING_STATUS, &mut v) };
        self.check("fmi2GetStringStatus", s)?;
        Ok(if v.is_null() {
            String::new()
        } else {
            // SAFETY: NUL-terminated string owned by the FMU; copied now.
            unsafe { CStr::from_ptr(v) }.to_string_lossy().into_owned()
        })
    }

    /// fmi2GetDirectionalDerivative: dv_unknown = J(unknown, known) · dv_known.
    pub fn get_directional_derivative(
        &mut self,
        unknown: &[u32],
        known: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> Result<()> {
        same_len(known.len(), dv_known.len())?;
        same_len(unknown.len(), dv_unknown.len())?;
        let f = self
            .api()
            .get_directional_derivative
            .ok_or_else(|| self.unsupported("fmi2GetDirectionalDerivative"))?;
        // SAFETY: live component; each pointer/length pair matches (checked).
        let s = unsafe {
            f(
                self.component,
                unknown.as_ptr(),
                unknown.len(),
                known.as_ptr(),
                known.len(),
                dv_known.as_ptr(),
                dv_unknown.as_mut_ptr(),
            )
        };
        self.check("fmi2GetDirectionalDerivative", s)
    }

    /// fmi2SetRealInputDerivatives.
    pub fn set_real_input_derivatives(
        &mut self,
        vrs: &[u32],
        order: &[i32],
        values: &[f64],
    ) -> Result<()> {
        same_len(vrs.len(), order.len())?;
        same_len(vrs.len(), values.len())?;
        let f = self
            .api()
            .set_real_input_derivatives
            .ok_or_else(|| self.unsupported("fmi2SetRealInputDerivatives"))?;
        // SAFETY: live component; three slices of vrs.len() elements.
        let s = unsafe {
            f(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                order.as_ptr(),
                values.as_ptr(),
            )
        };
        self.check("fmi2SetRealInputDerivatives", s)
    }

    /// fmi2GetRealOutputDerivatives.
    pub fn get_real_output_derivatives(
        &mut self,
        vrs: &[u32],
        order: &[i32],
        values: &mut [f64],
    ) -> Result<()> {
        same_len(vrs.len(), order.len())?;
        same_len(vrs.len(), values.len())?;
        let f = self
            .api()
            .get_real_output_derivatives
            .ok_or_else(|| self.unsupported("fmi2GetRealOutputDerivatives"))?;
        // SAFETY: live component; three slices of vrs.len() elements.
        let s = unsafe {
            f(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                order.as_ptr(),
                values.as_mut_ptr(),
            )
        };
        self.check("fmi2GetRealOutputDerivatives", s)
    }

    // ------------------------------------------------ values by reference

    /// fmi2GetReal.
    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<()> {
        same_len(vrs.len(), values.len())?;
        // SAFETY: live component; both slices have vrs.len() elements.
        let s = unsafe {
            (self.api().get_real)(self.component, vrs.as_ptr(), vrs.len(), values.as_mut_ptr())
        };
        self.check("fmi2GetReal", s)
    }

    /// fmi2SetReal.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        same_len(vrs.len(), values.len())?;
        // SAFETY: live component; both slices have vrs.len() elements.
        let s = unsafe {
            (self.api().set_real)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr())
        };
        self.check("fmi2SetReal", s)
    }

    /// fmi2GetInteger.
    pub fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Result<()> {
        same_len(vrs.len(), values.len())?;
        // SAFETY: live component; both slices have vrs.len() elements.
        let s = unsafe {
            (self.api().get_integer)(self.component, vrs.as_ptr(), vrs.len(), values.as_mut_ptr())
        };
        self.check("fmi2GetInteger", s)
    }

    /// fmi2GetInteger, widened.
    pub fn get_int64(&mut self, vrs: &[u32], values: &mut [i64]) -> Result<()> {
        same_len(vrs.len(), values.len())?;
        let mut scratch = std::mem::take(&mut self.int_scratch);
        scratch.clear();
        scratch.resize(vrs.len(), 0);
        let r = self.get_integer(vrs, &mut scratch);
        for (v, &x) in values.iter_mut().zip(&scratch) {
            *v = i64::from(x);
        }
        self.int_scratch = scratch;
        r
    }

    /// fmi2SetInteger.
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<()> {
        same_len(vrs.len(), values.len())?;
        // SAFETY: live component; both slices have vrs.len() elements.
        let s = unsafe {
            (self.api().set_integer)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr())
        };
        self.check("fmi2SetInteger", s)
    }

    /// fmi2GetBoolean.
    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [bool]) -> Result<()> {
        same_len(vrs.len(), values.len())?;
        self.bool_scratch.clear();
        self.bool_scratch.resize(vrs.len(), ffi::FMI2_FALSE);
        // SAFETY: live component; scratch has vrs.len() elements.
        let s = unsafe {
            (self.api().get_boolean)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                self.bool_scratch.as_mut_ptr(),
            )
        };
        self.check("fmi2GetBoolean", s)?;
        for (v, &b) in values.iter_mut().zip(&self.bool_scratch) {
            *v = b != ffi::FMI2_FALSE;
        }
        Ok(())
    }

    /// fmi2SetBoolean.
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<()> {
        same_len(vrs.len(), values.len())?;
        self.bool_scratch.clear();
        self.bool_scratch
            .extend(values.iter().map(|&b| fmi_bool(b)));
        // SAFETY: live component; scratch has vrs.len() elements.
        let s = unsafe {
            (self.api().set_boolean)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                self.bool_scratch.as_ptr(),
            )
        };
        self.check("fmi2SetBoolean", s)
    }

    /// fmi2GetString (copied out).
    pub fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>> {
        let mut ptrs: Vec<ffi::Fmi2String> = vec![std::ptr::null(); vrs.len()];
        // SAFETY: live component; ptrs has vrs.len() elements.
        let s = unsafe {
            (self.api().get_string)(self.component, vrs.as_ptr(), vrs.len(), ptrs.as_mut_ptr())
        };
        self.check("fmi2GetString", s)?;
        Ok(ptrs
            .iter()
            .map(|&p| {
                if p.is_null() {
                    String::new()
                } else {
                    // SAFETY: the FMU returns NUL-terminated strings valid
                    // until the next call on this instance; copied now.
                    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
                }
            })
            .collect())
    }

    /// fmi2SetString.
    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<()> {
        same_len(vrs.len(), values.len())?;
        let owned = values
            .iter()
            .map(|v| CString::new(*v))
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|_| Error::InvalidArgument("a string value contains NUL".into()))?;
        let ptrs: Vec<ffi::Fmi2String> = owned.iter().map(|c| c.as_ptr()).collect();
        // SAFETY: live component; ptrs has vrs.len() valid C strings.
        let s = unsafe {
            (self.api().set_string)(self.component, vrs.as_ptr(), vrs.len(), ptrs.as_ptr())
        };
        self.check("fmi2SetString", s)
    }

    // ------------------------------------------------------------ FMU state

    /// fmi2GetFMUstate into a new state.
    pub fn get_fmu_state(&mut self) -> Result<FmuState> {
        let f = self
            .api()
            .get_fmu_state
            .ok_or_else(|| self.unsupported("fmi2GetFMUstate"))?;
        let mut ptr: Fmi2FmuState = std::ptr::null_mut();
        // SAFETY: live component; ptr is NULL, so the FMU allocates a new state.
        let s = unsafe { f(self.component, &mut ptr) };
        self.check("fmi2GetFMUstate", s)?;
        Ok(self.adopt(ptr))
    }

    /// fmi2GetFMUstate into an existing state (overwrites it, no allocation
    /// for FMUs that reuse it).
    pub fn update_fmu_state(&mut self, state: &mut FmuState) -> Result<()> {
        self.owns(state)?;
        let f = self
            .api()
            .get_fmu_state
            .ok_or_else(|| self.unsupported("fmi2GetFMUstate"))?;
        let old = state.ptr;
        // SAFETY: live component; state.ptr is a state of this instance.
        let s = unsafe { f(self.component, &mut state.ptr) };
        if state.ptr != old {
            self.live_states.retain(|&p| p != old);
            self.live_states.push(state.ptr);
        }
        self.check("fmi2GetFMUstate", s)
    }

    /// fmi2SetFMUstate: restores a state taken from this instance.
    pub fn set_fmu_state(&mut self, state: &FmuState) -> Result<()> {
        self.owns(state)?;
        let f = self
            .api()
            .set_fmu_state
            .ok_or_else(|| self.unsupported("fmi2SetFMUstate"))?;
        // SAFETY: live component; state.ptr is a live state of this instance.
        let s = unsafe { f(self.component, state.ptr) };
        self.check("fmi2SetFMUstate", s)
    }

    /// fmi2FreeFMUstate.
    pub fn free_fmu_state(&mut self, state: FmuState) -> Result<()> {
        self.owns(&state)?;
        self.live_states.retain(|&p| p != state.ptr);
        self.free_raw_state(state.ptr)
    }

    /// fmi2SerializedFMUstateSize + fmi2SerializeFMUstate.
    pub fn serialize_fmu_state(&mut self, state: &FmuState) -> Result<Vec<u8>> {
        self.owns(state)?;
        let api = self.api();
        let size_fn = api
            .serialized_fmu_state_size
            .ok_or_else(|| self.unsupported("fmi2SerializedFMUstateSize"))?;
        let ser_fn = api
            .serialize_fmu_state
            .ok_or_else(|| self.unsupported("fmi2SerializeFMUstate"))?;
        let mut size = 0usize;
        // SAFETY: live component and state; size is a valid out pointer.
        let s = unsafe { size_fn(self.component, state.ptr, &mut size) };
        self.check("fmi2SerializedFMUstateSize", s)?;
        let mut buf = vec![0u8; size];
        // SAFETY: buf has `size` bytes.
        let s = unsafe { ser_fn(self.component, state.ptr, buf.as_mut_ptr().cast(), size) };
        self.check("fmi2SerializeFMUstate", s)?;
        Ok(buf)
    }

    /// fmi2DeSerializeFMUstate into a new state of this instance.
    pub fn deserialize_fmu_state(&mut self, bytes: &[u8]) -> Result<FmuState> {
        let f = self
            .api()
            .deserialize_fmu_state
            .ok_or_else(|| self.unsupported("fmi2DeSerializeFMUstate"))?;
        let mut ptr: Fmi2FmuState = std::ptr::null_mut();
        // SAFETY: live component; bytes is a valid buffer of its length.
        let s = unsafe { f(self.component, bytes.as_ptr().cast(), bytes.len(), &mut ptr) };
        self.check("fmi2DeSerializeFMUstate", s)?;
        Ok(self.adopt(ptr))
    }

    fn adopt(&mut self, ptr: Fmi2FmuState) -> FmuState {
        self.live_states.push(ptr);
        FmuState {
            ptr,
            owner: self.id,
        }
    }

    fn owns(&self, state: &FmuState) -> Result<()> {
        if state.owner != self.id {
            return Err(Error::InvalidArgument(format!(
                "FMU state belongs to another instance than '{}'",
                self.name
            )));
        }
        Ok(())
    }

    fn free_raw_state(&mut self, mut ptr: Fmi2FmuState) -> Result<()> {
        let f = self
            .api()
            .free_fmu_state
            .ok_or_else(|| self.unsupported("fmi2FreeFMUstate"))?;
        // SAFETY: live component; ptr is a state of this instance not yet freed.
        let s = unsafe { f(self.component, &mut ptr) };
        self.check("fmi2FreeFMUstate", s)
    }
}

impl Drop for Instance2 {
    fn drop(&mut self) {
        for ptr in std::mem::take(&mut self.live_states) {
            let _ = self.free_raw_state(ptr);
        }
        // SAFETY: the component is live and freed exactly once; fmi2FreeInstance
        // is allowed in every state. The callbacks and the log environment are
        // dropped after this (fields drop after `drop` returns).
        unsafe { (self.api().free_instance)(self.component) };
    }
}

fn fmi_bool(b: bool) -> ffi::Fmi2Boolean {
    if b {
        ffi::FMI2_TRUE
    } else {
        ffi::FMI2_FALSE
    }
}
