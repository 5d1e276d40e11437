//! The FMI 3.0 Co-Simulation C boundary over the same [`Model`] and the
//! same [`Instance`] as FMI 2.0: one model, two ABIs. [`crate::export_fmi3!`]
//! emits the `#[no_mangle] extern "C"` `fmi3*` functions in the FMU crate
//! (every function of the standard: importers such as fmpy resolve them
//! all); a crate that invokes both macros ships one binary that a 2.0 and
//! a 3.0 model description can each package.
//!
//! What 3.0 changes at this boundary, and how it maps:
//! - `fmi3InstantiateCoSimulation` takes the instantiation token (the
//!   GUID) and `resourcePath`, a native path with a trailing separator: the
//!   model gets it as the `file://` URI its 2.0 instantiation takes. Event
//!   mode is refused (the FMU has no events); early return and intermediate
//!   update are never used.
//! - No fmi3SetupExperiment: `fmi3EnterInitializationMode` carries the start
//!   and stop time.
//! - `fmi3DoStep` reports `eventHandlingNeeded`, `terminateSimulation` and
//!   `earlyReturn` false and `lastSuccessfulTime` the time reached.
//! - Float64 is the table's Real, Int32 its Integer; scalars only
//!   (`nValues` must equal the number of value references). The
//!   independent variable `time` ([`TIME_VALUE_REFERENCE`], which 3.0
//!   requires and the 2.0 table does not have) reads the model's time.
//! - The logger takes no instance name and no format: messages arrive
//!   formatted, and the function names in them are the 3.0 ones.
//!
//! # Safety (every `unsafe fn` here)
//! The FMI 3.0 contract of the function of the same name, as for 2.0 in
//! [`crate::export`].

#![allow(non_snake_case, non_camel_case_types)]

use std::ffi::{c_char, c_void, CStr, CString};
use std::panic::catch_unwind;
use std::ptr;

use crate::export::{c_str, free_state, guard, slice, slice_mut, snapshot, store_state, write_out};
use crate::instance::{check_guid, FmiResult, Instance, LogSink, Model, NoLog, Refused, Status};

/// `fmi3Status` (the same values as `fmi2Status`, without Pending).
pub type fmi3Status = i32;
/// `fmi3Instance`.
pub type fmi3Instance = *mut c_void;
/// `fmi3InstanceEnvironment`.
pub type fmi3InstanceEnvironment = *mut c_void;
/// `fmi3FMUState`.
pub type fmi3FMUState = *mut c_void;
/// `fmi3ValueReference`.
pub type fmi3ValueReference = u32;
/// `fmi3String`.
pub type fmi3String = *const c_char;
/// `fmi3LogMessageCallback`.
pub type fmi3LogMessageCallback =
    Option<unsafe extern "C" fn(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String)>;

const FMI3_ERROR: fmi3Status = 3;

/// The value reference of the independent variable `time` in the 3.0
/// model description (no table uses it: the writer checks).
pub const TIME_VALUE_REFERENCE: u32 = 0x7fff_ffff;

/// The 3.0 names of the 2.0 functions the instance's messages name.
fn to_fmi3_names(msg: &str) -> String {
    msg.replace("fmi2GetReal", "fmi3GetFloat64")
        .replace("fmi2SetReal", "fmi3SetFloat64")
        .replace("fmi2GetInteger", "fmi3GetInt32")
        .replace("fmi2SetInteger", "fmi3SetInt32")
        .replace("fmi2SetupExperiment", "fmi3EnterInitializationMode")
        .replace("FMUstate", "FMUState")
        .replace("DeSerialize", "Deserialize")
        .replace("fmi2", "fmi3")
}

/// The importer's `fmi3LogMessageCallback` and environment.
struct CLogger3 {
    log: unsafe extern "C" fn(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String),
    env: fmi3InstanceEnvironment,
}

impl LogSink for CLogger3 {
    fn log(&self, _name: &CStr, status: Status, category: &CStr, message: &CStr) {
        let text = to_fmi3_names(&message.to_string_lossy());
        let m = CString::new(text.replace('\0', " ")).unwrap_or_default();
        // SAFETY: the callback is the importer's from instantiation; both
        // strings are valid NUL-terminated C strings for the call.
        unsafe {
            (self.log)(
                self.env,
                status as fmi3Status,
                category.as_ptr(),
                m.as_ptr(),
            )
        }
    }
}

/// A `file://` URI for a native path (what the model's instantiation takes).
fn file_uri(path: &str) -> String {
    let mut out = String::from("file://");
    if !path.starts_with('/') {
        out.push('/');
    }
    for b in path.replace('\\', "/").bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'.' | b'_' | b'~' | b'/' | b':' => {
                out.push(b as char)
            }
            _ => out.push_str(&format!("%{b:02X}")),
        }
    }
    out
}

/// `fmi3GetVersion`: `"3.0"`.
pub fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

/// `fmi3SetDebugLogging`.
///
/// # Safety
/// See the module docs; `categories` holds `n` C strings.
pub unsafe fn fmi3SetDebugLogging<M: Model>(
    c: fmi3Instance,
    loggingOn: bool,
    n: usize,
    categories: *const fmi3String,
) -> fmi3Status {
    // SAFETY: `categories` holds `n` C strings (FMI contract), checked by the helpers.
    guard::<M>(c, "fmi3SetDebugLogging", |i| unsafe {
        let ptrs = slice(categories, n, "fmi3SetDebugLogging: categories")?;
        let mut names = Vec::with_capacity(n);
        for &p in ptrs {
            names.push(c_str(p, "fmi3SetDebugLogging: a category")?);
        }
        i.set_debug_logging(loggingOn, &names)
    })
}

/// `fmi3InstantiateCoSimulation`: NULL (the reason logged when there is a
/// logger) for a wrong instantiation token, event mode, a NULL instance
/// name or resources the model refuses.
///
/// # Safety
/// See the module docs.
#[allow(clippy::too_many_arguments)]
pub unsafe fn fmi3InstantiateCoSimulation<M: Model>(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    _visible: bool,
    loggingOn: bool,
    eventModeUsed: bool,
    _earlyReturnAllowed: bool,
    logMessage: fmi3LogMessageCallback,
    env: fmi3InstanceEnvironment,
) -> fmi3Instance {
    // SAFETY: forwarded contract.
    catch_unwind(|| unsafe {
        instantiate::<M>(
            instanceName,
            instantiationToken,
            resourcePath,
            loggingOn,
            eventModeUsed,
            logMessage,
            env,
        )
    })
    .unwrap_or(ptr::null_mut())
}

/// # Safety
/// See [`fmi3InstantiateCoSimulation`].
unsafe fn instantiate<M: Model>(
    name: fmi3String,
    token: fmi3String,
    resource_path: fmi3String,
    logging_on: bool,
    event_mode_used: bool,
    log: fmi3LogMessageCallback,
    env: fmi3InstanceEnvironment,
) -> fmi3Instance {
    let sink: Box<dyn LogSink> = match log {
        Some(log) => Box::new(CLogger3 { log, env }),
        None => Box::new(NoLog),
    };
    let given = if name.is_null() {
        c"?"
    } else {
        // SAFETY: non-NULL, NUL-terminated (contract).
        unsafe { CStr::from_ptr(name) }
    };
    let fail = |msg: &str| {
        let m = CString::new(msg.replace('\0', " ")).unwrap_or_default();
        sink.log(given, Status::Error, c"logStatusError", &m);
        ptr::null_mut()
    };
    if name.is_null() {
        return fail("fmi3InstantiateCoSimulation: instanceName is NULL");
    }
    if event_mode_used {
        return fail(
            "fmi3InstantiateCoSimulation: eventModeUsed is not supported (hasEventMode is false)",
        );
    }
    // SAFETY: NULL checked inside; NUL-terminated otherwise (contract).
    let token = match unsafe { c_str(token, "fmi3InstantiateCoSimulation: instantiationToken") } {
        Ok(g) => g,
        Err(Refused(m)) => return fail(&m),
    };
    let uri = if resource_path.is_null() {
        None
    } else {
        // SAFETY: non-NULL, NUL-terminated (contract).
        let p = unsafe { CStr::from_ptr(resource_path) }.to_string_lossy();
        CString::new(file_uri(&p)).ok()
    };
    let model = match M::instantiate(uri.as_deref()) {
        Ok(m) => m,
        Err(m) => return fail(&m),
    };
    if let Err(m) = check_guid(&model, token) {
        return fail(&to_fmi3_names(&m).replace("GUID", "instantiation token"));
    }
    let inst = Instance::new(given, logging_on, sink, model);
    Box::into_raw(Box::new(inst)).cast()
}

/// `fmi3FreeInstance`.
///
/// # Safety
/// `c` is NULL or from fmi3InstantiateCoSimulation and not freed yet.
pub unsafe fn fmi3FreeInstance<M: Model>(c: fmi3Instance) {
    if c.is_null() {
        return;
    }
    // SAFETY: `c` is a live Box<Instance<M>> (contract), freed exactly once.
    let _ = catch_unwind(|| drop(unsafe { Box::from_raw(c.cast::<Instance<M>>()) }));
}

/// `fmi3EnterInitializationMode` (the tolerance is ignored).
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi3EnterInitializationMode<M: Model>(
    c: fmi3Instance,
    _toleranceDefined: bool,
    _tolerance: f64,
    startTime: f64,
    stopTimeDefined: bool,
    stopTime: f64,
) -> fmi3Status {
    guard::<M>(c, "fmi3EnterInitializationMode", |i| {
        i.setup_experiment(startTime, stopTimeDefined.then_some(stopTime))?;
        i.enter_initialization_mode()
    })
}

/// `fmi3ExitInitializationMode`.
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi3ExitInitializationMode<M: Model>(c: fmi3Instance) -> fmi3Status {
    guard::<M>(
        c,
        "fmi3ExitInitializationMode",
        Instance::exit_initialization_mode,
    )
}

/// `fmi3Terminate`.
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi3Terminate<M: Model>(c: fmi3Instance) -> fmi3Status {
    guard::<M>(c, "fmi3Terminate", Instance::terminate)
}

/// `fmi3Reset`.
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi3Reset<M: Model>(c: fmi3Instance) -> fmi3Status {
    guard::<M>(c, "fmi3Reset", Instance::reset)
}

fn scalars(fname: &str, nvr: usize, n_values: usize) -> FmiResult {
    if nvr != n_values {
        return Err(Refused(format!(
            "{fname}: {nvr} value references but nValues {n_values} (this FMU has no arrays)"
        )));
    }
    Ok(())
}

/// `fmi3GetFloat64`: the table's Real variables, and `time`.
///
/// # Safety
/// See the module docs; `vr` holds `nvr` value references, `values` room for `nValues`.
pub unsafe fn fmi3GetFloat64<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    values: *mut f64,
    nValues: usize,
) -> fmi3Status {
    // SAFETY: array lengths per the FMI contract, checked by the helpers.
    guard::<M>(c, "fmi3GetFloat64", |i| unsafe {
        scalars("fmi3GetFloat64", nvr, nValues)?;
        let vrs = slice(vr, nvr, "valueReferences")?;
        let out = slice_mut(values, nValues, "values")?;
        if !vrs.contains(&TIME_VALUE_REFERENCE) {
            return i.get_real(vrs, out);
        }
        for (o, &r) in out.iter_mut().zip(vrs) {
            if r == TIME_VALUE_REFERENCE {
                *o = i.model().time();
            } else {
                i.get_real(&[r], std::slice::from_mut(o))?;
            }
        }
        Ok(())
    })
}

/// `fmi3SetFloat64`: the table's Real variables.
///
/// # Safety
/// See the module docs; `vr` holds `nvr` value references, `values` `nValues` values.
pub unsafe fn fmi3SetFloat64<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    values: *const f64,
    nValues: usize,
) -> fmi3Status {
    // SAFETY: array lengths per the FMI contract, checked by the helpers.
    guard::<M>(c, "fmi3SetFloat64", |i| unsafe {
        scalars("fmi3SetFloat64", nvr, nValues)?;
        let vrs = slice(vr, nvr, "valueReferences")?;
        if vrs.contains(&TIME_VALUE_REFERENCE) {
            return Err(Refused(
                "fmi3SetFloat64: time is the independent variable, not settable".into(),
            ));
        }
        i.set_real(vrs, slice(values, nValues, "values")?)
    })
}

/// `fmi3GetInt32`: the table's Integer variables.
///
/// # Safety
/// As [`fmi3GetFloat64`].
pub unsafe fn fmi3GetInt32<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    values: *mut i32,
    nValues: usize,
) -> fmi3Status {
    // SAFETY: array lengths per the FMI contract, checked by the helpers.
    guard::<M>(c, "fmi3GetInt32", |i| unsafe {
        scalars("fmi3GetInt32", nvr, nValues)?;
        i.get_integer(
            slice(vr, nvr, "valueReferences")?,
            slice_mut(values, nValues, "values")?,
        )
    })
}

/// `fmi3SetInt32`: the table's Integer variables.
///
/// # Safety
/// As [`fmi3SetFloat64`].
pub unsafe fn fmi3SetInt32<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    values: *const i32,
    nValues: usize,
) -> fmi3Status {
    // SAFETY: array lengths per the FMI contract, checked by the helpers.
    guard::<M>(c, "fmi3SetInt32", |i| unsafe {
        scalars("fmi3SetInt32", nvr, nValues)?;
        i.set_integer(
            slice(vr, nvr, "valueReferences")?,
            slice(values, nValues, "values")?,
        )
    })
}

/// A getter or setter of a type the table has none of (Float32, the other
/// integer types, Boolean, String, Binary, Clock).
///
/// # Safety
/// `vr` holds `nvr` value references (FMI contract).
pub unsafe fn no_variables<M: Model>(
    c: fmi3Instance,
    fname: &'static str,
    vr: *const fmi3ValueReference,
    nvr: usize,
    is_set: bool,
) -> fmi3Status {
    // SAFETY: array length per the FMI contract, checked by the helper.
    guard::<M>(c, fname, |i| unsafe {
        i.no_variables_of_type(fname, slice(vr, nvr, "valueReferences")?, is_set)
    })
}

/// A function of an interface or capability this FMU does not have.
///
/// # Safety
/// See the module docs.
pub unsafe fn unsupported<M: Model>(
    c: fmi3Instance,
    fname: &'static str,
    why: &'static str,
) -> fmi3Status {
    guard::<M>(c, fname, |i| i.unsupported(fname, why))
}

/// `fmi3GetFMUState`.
///
/// # Safety
/// See the module docs; `state` valid for reads and writes.
pub unsafe fn fmi3GetFMUState<M: Model>(c: fmi3Instance, state: *mut fmi3FMUState) -> fmi3Status {
    // SAFETY: pointer validity per the FMI contract, NULL checked inside.
    guard::<M>(c, "fmi3GetFMUState", |i| unsafe {
        store_state(state, i.get_state()?, "fmi3GetFMUState")
    })
}

/// `fmi3SetFMUState`.
///
/// # Safety
/// See the module docs; `state` NULL or a live state of this FMU.
pub unsafe fn fmi3SetFMUState<M: Model>(c: fmi3Instance, state: fmi3FMUState) -> fmi3Status {
    // SAFETY: `state` is a live state of this FMU (contract), NULL checked inside.
    guard::<M>(c, "fmi3SetFMUState", |i| unsafe {
        i.set_state(snapshot(state, "fmi3SetFMUState")?)
    })
}

/// `fmi3FreeFMUState`.
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi3FreeFMUState<M: Model>(c: fmi3Instance, state: *mut fmi3FMUState) -> fmi3Status {
    // SAFETY: pointer validity per the FMI contract, NULL checked inside.
    guard::<M>(c, "fmi3FreeFMUState", |_| unsafe { free_state::<M>(state) })
}

/// `fmi3SerializedFMUStateSize`.
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi3SerializedFMUStateSize<M: Model>(
    c: fmi3Instance,
    state: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    // SAFETY: pointer validity per the FMI contract, NULL checked inside.
    guard::<M>(c, "fmi3SerializedFMUStateSize", |i| unsafe {
        i.check_state_call("fmi3SerializedFMUStateSize")?;
        let len = i
            .serialize_state(snapshot::<M>(state, "fmi3SerializedFMUStateSize")?)
            .len();
        write_out(size, len, "fmi3SerializedFMUStateSize: size")
    })
}

/// `fmi3SerializeFMUState`.
///
/// # Safety
/// See the module docs; `bytes` has room for `size` bytes.
pub unsafe fn fmi3SerializeFMUState<M: Model>(
    c: fmi3Instance,
    state: fmi3FMUState,
    bytes: *mut u8,
    size: usize,
) -> fmi3Status {
    // SAFETY: pointer validity per the FMI contract, checked by the helpers.
    guard::<M>(c, "fmi3SerializeFMUState", |i| unsafe {
        i.check_state_call("fmi3SerializeFMUState")?;
        let data = i.serialize_state(snapshot::<M>(state, "fmi3SerializeFMUState")?);
        if size < data.len() {
            return Err(Refused(format!(
                "fmi3SerializeFMUState: buffer of {size} bytes is smaller than the {} needed",
                data.len()
            )));
        }
        slice_mut(bytes, data.len(), "fmi3SerializeFMUState: serializedState")?
            .copy_from_slice(&data);
        Ok(())
    })
}

/// `fmi3DeserializeFMUState`.
///
/// # Safety
/// See the module docs; `bytes` holds `size` bytes.
pub unsafe fn fmi3DeserializeFMUState<M: Model>(
    c: fmi3Instance,
    bytes: *const u8,
    size: usize,
    state: *mut fmi3FMUState,
) -> fmi3Status {
    // SAFETY: pointer validity per the FMI contract, checked by the helpers.
    guard::<M>(c, "fmi3DeserializeFMUState", |i| unsafe {
        let data = slice(bytes, size, "fmi3DeserializeFMUState: serializedState")?;
        store_state(state, i.deserialize_state(data)?, "fmi3DeserializeFMUState")
    })
}

/// `fmi3DoStep`: no events, no early return, never a request to terminate.
///
/// # Safety
/// See the module docs; the four out-pointers valid for a write.
#[allow(clippy::too_many_arguments)]
pub unsafe fn fmi3DoStep<M: Model>(
    c: fmi3Instance,
    currentCommunicationPoint: f64,
    communicationStepSize: f64,
    _noSetFMUStatePriorToCurrentPoint: bool,
    eventHandlingNeeded: *mut bool,
    terminateSimulation: *mut bool,
    earlyReturn: *mut bool,
    lastSuccessfulTime: *mut f64,
) -> fmi3Status {
    // SAFETY: out-pointer validity per the FMI contract, NULL checked inside.
    guard::<M>(c, "fmi3DoStep", |i| unsafe {
        for (p, what) in [
            (eventHandlingNeeded, "eventHandlingNeeded"),
            (terminateSimulation, "terminateSimulation"),
            (earlyReturn, "earlyReturn"),
        ] {
            write_out(p, false, &format!("fmi3DoStep: {what}"))?;
        }
        let r = i.do_step(currentCommunicationPoint, communicationStepSize);
        write_out(
            lastSuccessfulTime,
            i.model().time(),
            "fmi3DoStep: lastSuccessfulTime",
        )?;
        r
    })
}

/// `fmi3InstantiateModelExchange` / `fmi3InstantiateScheduledExecution`:
/// this FMU has neither interface (NULL, logged when there is a logger).
///
/// # Safety
/// `name` NULL or NUL-terminated.
pub unsafe fn no_interface(
    fname: &str,
    name: fmi3String,
    log: fmi3LogMessageCallback,
    env: fmi3InstanceEnvironment,
) -> fmi3Instance {
    let _ = name;
    if let Some(log) = log {
        let m = CString::new(format!("{fname}: this FMU implements Co-Simulation only"))
            .unwrap_or_default();
        // SAFETY: the importer's callback; valid C strings for the call.
        let _ = catch_unwind(|| unsafe {
            log(env, FMI3_ERROR, c"logStatusError".as_ptr(), m.as_ptr())
        });
    }
    ptr::null_mut()
}

/// Emits the FMI 3.0 Co-Simulation C API of `$model` (every `fmi3*`
/// function of the standard) in the invoking crate; see the module docs.
#[macro_export]
macro_rules! export_fmi3 {
    ($model:ty) => {
        /// The FMI 3.0 C API of this FMU (`rsddpg_fmi2::export_fmi3!`):
        /// each function is the standard's of the same name, its body one
        /// call into `rsddpg_fmi2::export3` (see there).
        #[allow(
            non_snake_case,
            missing_docs,
            clippy::missing_safety_doc,
            clippy::too_many_arguments
        )]
        pub mod fmi3_api {
            use $crate::export3 as e3;
            use $crate::export3::{
                fmi3FMUState as St, fmi3Instance as I, fmi3InstanceEnvironment as Env,
                fmi3LogMessageCallback as Log, fmi3Status as S, fmi3String as Str,
                fmi3ValueReference as Vr,
            };
            type M = $model;

            #[no_mangle]
            pub extern "C" fn fmi3GetVersion() -> *const ::std::ffi::c_char {
                e3::fmi3GetVersion()
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetDebugLogging(c: I, on: bool, n: usize, cats: *const Str) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3SetDebugLogging::<M>(c, on, n, cats) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3InstantiateModelExchange(
                name: Str, _token: Str, _res: Str, _visible: bool, _log_on: bool, env: Env, log: Log,
            ) -> I {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::no_interface("fmi3InstantiateModelExchange", name, log, env) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
                name: Str, token: Str, res: Str, visible: bool, log_on: bool, event_mode: bool,
                early_return: bool, _required: *const Vr, _n_required: usize, env: Env, log: Log,
                _intermediate: *const ::std::ffi::c_void,
            ) -> I {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe {
                    e3::fmi3InstantiateCoSimulation::<M>(
                        name, token, res, visible, log_on, event_mode, early_return, log, env,
                    )
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
                name: Str, _token: Str, _res: Str, _visible: bool, _log_on: bool, env: Env, log: Log,
                _clock_update: *const ::std::ffi::c_void, _lock: *const ::std::ffi::c_void,
                _unlock: *const ::std::ffi::c_void,
            ) -> I {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::no_interface("fmi3InstantiateScheduledExecution", name, log, env) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3FreeInstance(c: I) {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3FreeInstance::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterInitializationMode(
                c: I, tol_defined: bool, tol: f64, start: f64, stop_defined: bool, stop: f64,
            ) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3EnterInitializationMode::<M>(c, tol_defined, tol, start, stop_defined, stop) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3ExitInitializationMode(c: I) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3ExitInitializationMode::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3Terminate(c: I) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3Terminate::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3Reset(c: I) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3Reset::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetFloat64(c: I, vr: *const Vr, nvr: usize, v: *mut f64, nv: usize) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3GetFloat64::<M>(c, vr, nvr, v, nv) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetFloat64(c: I, vr: *const Vr, nvr: usize, v: *const f64, nv: usize) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3SetFloat64::<M>(c, vr, nvr, v, nv) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetInt32(c: I, vr: *const Vr, nvr: usize, v: *mut i32, nv: usize) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3GetInt32::<M>(c, vr, nvr, v, nv) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetInt32(c: I, vr: *const Vr, nvr: usize, v: *const i32, nv: usize) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3SetInt32::<M>(c, vr, nvr, v, nv) }
            }
            // The types the table has none of.
            $crate::__fmi3_none!(
                fmi3GetFloat32 fmi3SetFloat32 f32,
                fmi3GetInt8 fmi3SetInt8 i8,
                fmi3GetUInt8 fmi3SetUInt8 u8,
                fmi3GetInt16 fmi3SetInt16 i16,
                fmi3GetUInt16 fmi3SetUInt16 u16,
                fmi3GetUInt32 fmi3SetUInt32 u32,
                fmi3GetInt64 fmi3SetInt64 i64,
                fmi3GetUInt64 fmi3SetUInt64 u64,
                fmi3GetBoolean fmi3SetBoolean bool,
                fmi3GetString fmi3SetString Str
            );
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetBinary(
                c: I, vr: *const Vr, nvr: usize, _sizes: *mut usize, _v: *mut *const u8, _nv: usize,
            ) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::no_variables::<M>(c, "fmi3GetBinary", vr, nvr, false) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetBinary(
                c: I, vr: *const Vr, nvr: usize, _sizes: *const usize, _v: *const *const u8, _nv: usize,
            ) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::no_variables::<M>(c, "fmi3SetBinary", vr, nvr, true) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetClock(c: I, vr: *const Vr, nvr: usize, _v: *mut bool) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::no_variables::<M>(c, "fmi3GetClock", vr, nvr, false) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetClock(c: I, vr: *const Vr, nvr: usize, _v: *const bool) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::no_variables::<M>(c, "fmi3SetClock", vr, nvr, true) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetFMUState(c: I, s: *mut St) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3GetFMUState::<M>(c, s) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetFMUState(c: I, s: St) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3SetFMUState::<M>(c, s) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3FreeFMUState(c: I, s: *mut St) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3FreeFMUState::<M>(c, s) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SerializedFMUStateSize(c: I, s: St, size: *mut usize) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3SerializedFMUStateSize::<M>(c, s, size) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SerializeFMUState(c: I, s: St, b: *mut u8, size: usize) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3SerializeFMUState::<M>(c, s, b, size) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3DeserializeFMUState(c: I, b: *const u8, size: usize, s: *mut St) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3DeserializeFMUState::<M>(c, b, size, s) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3DoStep(
                c: I, t: f64, h: f64, no_prior: bool, event: *mut bool, terminate: *mut bool,
                early: *mut bool, last: *mut f64,
            ) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::fmi3DoStep::<M>(c, t, h, no_prior, event, terminate, early, last) }
            }
            // Event mode, configuration, derivatives, dependencies, clocks,
            // Model Exchange and Scheduled Execution: not this FMU's.
            $crate::__fmi3_unsupported!(
                fmi3EnterEventMode() "hasEventMode is false";
                fmi3EnterStepMode() "hasEventMode is false";
                fmi3EnterConfigurationMode() "the FMU has no structural parameters";
                fmi3ExitConfigurationMode() "the FMU has no structural parameters";
                fmi3EvaluateDiscreteStates() "the FMU has no clocks";
                fmi3UpdateDiscreteStates(_a: *mut bool, _b: *mut bool, _g: *mut bool, _d: *mut bool, _e: *mut bool, _f: *mut f64) "hasEventMode is false";
                fmi3GetDirectionalDerivative(_u: *const Vr, _nu: usize, _k: *const Vr, _nk: usize, _s: *const f64, _ns: usize, _o: *mut f64, _no: usize) "providesDirectionalDerivatives is false";
                fmi3GetAdjointDerivative(_u: *const Vr, _nu: usize, _k: *const Vr, _nk: usize, _s: *const f64, _ns: usize, _o: *mut f64, _no: usize) "providesAdjointDerivatives is false";
                fmi3GetOutputDerivatives(_v: *const Vr, _n: usize, _o: *const i32, _x: *mut f64, _nx: usize) "maxOutputDerivativeOrder is 0";
                fmi3GetNumberOfVariableDependencies(_v: Vr, _n: *mut usize) "providesPerElementDependencies is false";
                fmi3GetVariableDependencies(_v: Vr, _a: *mut usize, _b: *mut Vr, _e: *mut usize, _d: *mut i32, _n: usize) "providesPerElementDependencies is false";
                fmi3GetIntervalDecimal(_v: *const Vr, _n: usize, _a: *mut f64, _q: *mut i32) "the FMU has no clocks";
                fmi3GetIntervalFraction(_v: *const Vr, _n: usize, _a: *mut u64, _b: *mut u64, _q: *mut i32) "the FMU has no clocks";
                fmi3GetShiftDecimal(_v: *const Vr, _n: usize, _a: *mut f64) "the FMU has no clocks";
                fmi3GetShiftFraction(_v: *const Vr, _n: usize, _a: *mut u64, _b: *mut u64) "the FMU has no clocks";
                fmi3SetIntervalDecimal(_v: *const Vr, _n: usize, _a: *const f64) "the FMU has no clocks";
                fmi3SetIntervalFraction(_v: *const Vr, _n: usize, _a: *const u64, _b: *const u64) "the FMU has no clocks";
                fmi3SetShiftDecimal(_v: *const Vr, _n: usize, _a: *const f64) "the FMU has no clocks";
                fmi3SetShiftFraction(_v: *const Vr, _n: usize, _a: *const u64, _b: *const u64) "the FMU has no clocks";
                fmi3ActivateModelPartition(_v: Vr, _t: f64) "Co-Simulation only";
                fmi3EnterContinuousTimeMode() "Co-Simulation only";
                fmi3CompletedIntegratorStep(_a: bool, _b: *mut bool, _e: *mut bool) "Co-Simulation only";
                fmi3SetTime(_t: f64) "Co-Simulation only";
                fmi3SetContinuousStates(_x: *const f64, _n: usize) "Co-Simulation only";
                fmi3GetContinuousStateDerivatives(_x: *mut f64, _n: usize) "Co-Simulation only";
                fmi3GetEventIndicators(_x: *mut f64, _n: usize) "Co-Simulation only";
                fmi3GetContinuousStates(_x: *mut f64, _n: usize) "Co-Simulation only";
                fmi3GetNominalsOfContinuousStates(_x: *mut f64, _n: usize) "Co-Simulation only";
                fmi3GetNumberOfEventIndicators(_n: *mut usize) "Co-Simulation only";
                fmi3GetNumberOfContinuousStates(_n: *mut usize) "Co-Simulation only"
            );
        }
    };
}

/// Getters and setters of types the table has none of (for
/// [`export_fmi3!`]).
#[doc(hidden)]
#[macro_export]
macro_rules! __fmi3_none {
    ($($get:ident $set:ident $t:ty),* $(,)?) => {
        $(
            #[no_mangle]
            pub unsafe extern "C" fn $get(c: I, vr: *const Vr, nvr: usize, _v: *mut $t, _nv: usize) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::no_variables::<M>(c, stringify!($get), vr, nvr, false) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn $set(c: I, vr: *const Vr, nvr: usize, _v: *const $t, _nv: usize) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::no_variables::<M>(c, stringify!($set), vr, nvr, true) }
            }
        )*
    };
}

/// Functions this FMU does not provide (for [`export_fmi3!`]).
#[doc(hidden)]
#[macro_export]
macro_rules! __fmi3_unsupported {
    ($($f:ident($($a:ident: $t:ty),*) $why:literal);* $(;)?) => {
        $(
            #[no_mangle]
            pub unsafe extern "C" fn $f(c: I, $($a: $t),*) -> S {
                // SAFETY: forwarded FMI 3.0 contract.
                unsafe { e3::unsupported::<M>(c, stringify!($f), $why) }
            }
        )*
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_3_0_functions() {
        assert_eq!(
            to_fmi3_names("fmi2SetReal: vr 7 is an output; fmi2GetFMUstate"),
            "fmi3SetFloat64: vr 7 is an output; fmi3GetFMUState"
        );
        assert_eq!(
            to_fmi3_names("fmi2DeSerializeFMUstate: bad bytes"),
            "fmi3DeserializeFMUState: bad bytes"
        );
    }

    #[test]
    fn resource_paths_become_file_uris() {
        assert_eq!(
            file_uri("/tmp/a b/resources/"),
            "file:///tmp/a%20b/resources/"
        );
    }
}
