//! The FMI 2.0 Co-Simulation C boundary, generic over the [`Model`]: the
//! body of each of the 34 `fmi2*` functions, and [`crate::export_fmi2!`],
//! which emits the `#[no_mangle] extern "C"` wrappers (each one call of the
//! body here) in the FMU crate that invokes it. This module defines no
//! symbol itself.
//!
//! Every body is one delegation into [`guard`] (or, for fmi2Instantiate and
//! fmi2FreeInstance, which have no instance yet or any more, an equivalent
//! `catch_unwind`): NULL component → fmi2Error; a refused call → fmi2Error
//! plus a log message; a panic → fmi2Error, a log message and the instance
//! marked unusable ([`MachineState::Error`](crate::MachineState::Error)).
//! No panic crosses the boundary.
//!
//! Invariants: a component pointer is a `Box<Instance<M>>` from
//! `fmi2Instantiate`, freed only by `fmi2FreeInstance`; an `fmi2FMUstate`
//! is a `Box<Snapshot<M>>` from `fmi2GetFMUstate` /
//! `fmi2DeSerializeFMUstate`, freed only by `fmi2FreeFMUstate`. Every raw
//! slice is built by [`slice()`] / [`slice_mut`], which check NULL and length
//! first.
//!
//! # Safety (every `unsafe fn` here)
//! The FMI 2.0 contract of the function of the same name: a component is
//! NULL or a live one from this FMU's `fmi2Instantiate`, not used by another
//! thread during the call; arrays hold the counts passed; strings are NULL
//! or NUL-terminated; an `fmi2FMUstate` is NULL or a live state of this FMU.

#![allow(non_snake_case)]

use std::any::Any;
use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;

use crate::ffi::*;
use crate::instance::{
    check_fmu_type, check_guid, FmiResult, Instance, LogSink, Model, Refused, Status,
};
use crate::snapshot::Snapshot;

/// The importer's logger and environment, as given to fmi2Instantiate.
struct CLogger {
    logger: unsafe extern "C" fn(
        fmi2ComponentEnvironment,
        fmi2String,
        fmi2Status,
        fmi2String,
        fmi2String,
        ...
    ),
    env: fmi2ComponentEnvironment,
}

impl LogSink for CLogger {
    fn log(&self, name: &CStr, status: Status, category: &CStr, message: &CStr) {
        // SAFETY: the logger is the importer's function from fmi2Instantiate;
        // every string is a valid NUL-terminated C string that outlives the
        // call; the message is passed as the "%s" argument, never as format.
        unsafe {
            (self.logger)(
                self.env,
                name.as_ptr(),
                status as fmi2Status,
                category.as_ptr(),
                c"%s".as_ptr(),
                message.as_ptr(),
            )
        }
    }
}

fn to_c(status: FmiResult) -> fmi2Status {
    match status {
        Ok(()) => fmi2OK,
        Err(_) => fmi2Error,
    }
}

pub(crate) fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        format!("panic: {s}")
    } else if let Some(s) = payload.downcast_ref::<String>() {
        format!("panic: {s}")
    } else {
        "panic".to_string()
    }
}

/// Runs `f` on the instance behind `c`: NULL → fmi2Error; `Err(Refused)` →
/// logged, fmi2Error; a panic → logged, instance unusable, fmi2Error.
pub fn guard<M: Model>(
    c: fmi2Component,
    fname: &'static str,
    f: impl FnOnce(&mut Instance<M>) -> FmiResult,
) -> fmi2Status {
    if c.is_null() {
        return fmi2Error;
    }
    let inst = c.cast::<Instance<M>>();
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `c` came from fmi2Instantiate (Box::into_raw) and has not
        // been freed (importer contract); FMI forbids concurrent calls on one
        // instance, so this is the only reference while the call runs.
        let inst = unsafe { &mut *inst };
        // (SetReal, SetInteger and DoStep log themselves, with their arguments)
        if inst.logs_calls() && !matches!(fname, "fmi2SetReal" | "fmi2SetInteger" | "fmi2DoStep") {
            inst.log_call(fname);
        }
        f(inst)
    }));
    let status = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: as above; the reference created in the first closure is dead.
        let inst = unsafe { &mut *inst };
        match result {
            Ok(r) => {
                if let Err(Refused(msg)) = &r {
                    inst.log_error(msg);
                }
                to_c(r)
            }
            Err(payload) => {
                inst.mark_unusable(fname, &panic_message(payload.as_ref()));
                fmi2Error
            }
        }
    }));
    status.unwrap_or(fmi2Error)
}

/// A checked view of `n` elements at `p` (`n == 0` allows NULL).
///
/// # Safety
/// If `p` is non-NULL it must point to `n` valid, initialised `T`s that stay
/// valid and unaliased by writes for `'a`.
pub unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> FmiResult<&'a [T]> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(Refused(format!("{what} is NULL but its length is {n}")));
    }
    if n.checked_mul(size_of::<T>())
        .is_none_or(|b| b > isize::MAX as usize)
        || !p.is_aligned()
    {
        return Err(Refused(format!(
            "{what}: invalid length {n} or misaligned pointer"
        )));
    }
    // SAFETY: non-NULL, aligned, length in range (checked above); validity
    // for `n` elements is the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// The mutable counterpart of [`slice()`].
///
/// # Safety
/// If `p` is non-NULL it must point to `n` writable `T`s, unaliased for `'a`.
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> FmiResult<&'a mut [T]> {
    if n == 0 {
        return Ok(&mut []);
    }
    // SAFETY: the same checks as `slice` (forwarded contract).
    unsafe { slice(p.cast_const(), n, what)? };
    // SAFETY: non-NULL, aligned, length in range (checked above); validity
    // and exclusivity for `n` elements is the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// Writes through an out-pointer after a NULL check.
///
/// # Safety
/// If non-NULL, `p` must be valid for a write of `T`.
pub(crate) unsafe fn write_out<T>(p: *mut T, v: T, what: &str) -> FmiResult {
    if p.is_null() {
        return Err(Refused(format!("{what} is NULL")));
    }
    // SAFETY: non-NULL; validity is the caller's contract.
    unsafe { p.write(v) };
    Ok(())
}

/// The snapshot behind an `fmi2FMUstate`.
///
/// # Safety
/// `s` must be NULL or a state from fmi2GetFMUstate / fmi2DeSerializeFMUstate
/// of this FMU that has not been freed.
pub(crate) unsafe fn snapshot<'a, M: Model>(
    s: fmi2FMUstate,
    fname: &str,
) -> FmiResult<&'a mut Snapshot<M>> {
    if s.is_null() {
        return Err(Refused(format!("{fname}: FMUstate is NULL")));
    }
    // SAFETY: per the function contract, `s` is a live Box<Snapshot<M>>.
    Ok(unsafe { &mut *s.cast::<Snapshot<M>>() })
}

/// Stores `snap` in `*out`: a new allocation when `*out` is NULL, otherwise
/// the existing state is overwritten (FMI 2.0 fmi2GetFMUstate semantics).
///
/// # Safety
/// `out` must be NULL or valid for reads and writes; `*out` must be NULL or
/// a live state of this FMU.
pub(crate) unsafe fn store_state<M: Model>(
    out: *mut fmi2FMUstate,
    snap: Snapshot<M>,
    fname: &str,
) -> FmiResult {
    if out.is_null() {
        return Err(Refused(format!("{fname}: the FMUstate pointer is NULL")));
    }
    // SAFETY: `out` is non-NULL and valid (contract).
    let cur = unsafe { *out };
    if cur.is_null() {
        // SAFETY: as above.
        unsafe { *out = Box::into_raw(Box::new(snap)).cast() };
    } else {
        // SAFETY: `cur` is a live Box<Snapshot<M>> of this FMU (contract).
        unsafe { *cur.cast::<Snapshot<M>>() = snap };
    }
    Ok(())
}

/// Borrowed C string → &str.
///
/// # Safety
/// If non-NULL, `s` must be a valid NUL-terminated string.
pub(crate) unsafe fn c_str<'a>(s: fmi2String, what: &str) -> FmiResult<&'a str> {
    if s.is_null() {
        return Err(Refused(format!("{what} is NULL")));
    }
    // SAFETY: non-NULL, NUL-terminated (contract).
    unsafe { CStr::from_ptr(s) }
        .to_str()
        .map_err(|_| Refused(format!("{what} is not valid UTF-8")))
}

// ===== Common functions ====================================================

/// `fmi2GetTypesPlatform`: `"default"`.
pub fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`: `"2.0"`.
pub fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2SetDebugLogging`.
///
/// # Safety
/// See the module docs; `categories` holds `n` C strings.
pub unsafe fn fmi2SetDebugLogging<M: Model>(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    n: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    // SAFETY: `categories` holds `n` C strings (FMI contract), checked by the helpers.
    guard::<M>(c, "fmi2SetDebugLogging", |i| unsafe {
        let ptrs = slice(categories, n, "fmi2SetDebugLogging: categories")?;
        let mut names = Vec::with_capacity(n);
        for &p in ptrs {
            names.push(c_str(p, "fmi2SetDebugLogging: a category")?);
        }
        i.set_debug_logging(loggingOn != fmi2False, &names)
    })
}

/// `fmi2Instantiate`: NULL for a wrong GUID, fmuType ≠ fmi2CoSimulation,
/// NULL callbacks or logger, a NULL instance name, or a model that refuses
/// its resources; every refusal with a logger is logged under the instance
/// name the importer gave (`"?"` only when it gave none).
///
/// # Safety
/// See the module docs; `functions` NULL or valid.
pub unsafe fn fmi2Instantiate<M: Model>(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    // SAFETY: forwarded contract.
    catch_unwind(|| unsafe {
        instantiate::<M>(
            instanceName,
            fmuType,
            fmuGUID,
            fmuResourceLocation,
            functions,
            loggingOn,
        )
    })
    .unwrap_or(ptr::null_mut())
}

/// # Safety
/// See [`fmi2Instantiate`].
unsafe fn instantiate<M: Model>(
    name: fmi2String,
    fmu_type: fmi2Type,
    guid: fmi2String,
    resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    if functions.is_null() {
        return ptr::null_mut();
    }
    // SAFETY: non-NULL and valid (contract); copied, not kept.
    let callbacks = unsafe { *functions };
    let Some(logger) = callbacks.logger else {
        return ptr::null_mut();
    };
    let sink = CLogger {
        logger,
        env: callbacks.componentEnvironment,
    };
    // The instance name the importer gave ("?" only when it gave none), so
    // that a refusal is reported under the name the importer knows.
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
        return fail("fmi2Instantiate: instanceName is NULL");
    }
    // SAFETY: NULL checked inside; NUL-terminated otherwise (contract).
    let guid = match unsafe { c_str(guid, "fmi2Instantiate: fmuGUID") } {
        Ok(g) => g,
        Err(Refused(m)) => return fail(&m),
    };
    if let Err(m) = check_fmu_type(fmu_type == fmi2CoSimulation) {
        return fail(&m);
    }
    let resources = if resource_location.is_null() {
        None
    } else {
        // SAFETY: non-NULL, NUL-terminated (contract).
        Some(unsafe { CStr::from_ptr(resource_location) })
    };
    let model = match M::instantiate(resources) {
        Ok(m) => m,
        Err(m) => return fail(&m),
    };
    // After the model: its resources may decide its table and so its GUID.
    if let Err(m) = check_guid(&model, guid) {
        return fail(&m);
    }
    let inst = Instance::new(given, logging_on != fmi2False, Box::new(sink), model);
    Box::into_raw(Box::new(inst)).cast()
}

/// `fmi2FreeInstance`.
///
/// # Safety
/// `c` is NULL or from fmi2Instantiate and not freed yet.
pub unsafe fn fmi2FreeInstance<M: Model>(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    // SAFETY: `c` is a live Box<Instance<M>> from fmi2Instantiate (contract),
    // freed exactly once here.
    let _ = catch_unwind(|| drop(unsafe { Box::from_raw(c.cast::<Instance<M>>()) }));
}

/// `fmi2SetupExperiment` (the tolerance is ignored).
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi2SetupExperiment<M: Model>(
    c: fmi2Component,
    _toleranceDefined: fmi2Boolean,
    _tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    guard::<M>(c, "fmi2SetupExperiment", |i| {
        i.setup_experiment(
            startTime,
            (stopTimeDefined != fmi2False).then_some(stopTime),
        )
    })
}

/// `fmi2EnterInitializationMode`.
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi2EnterInitializationMode<M: Model>(c: fmi2Component) -> fmi2Status {
    guard::<M>(
        c,
        "fmi2EnterInitializationMode",
        Instance::enter_initialization_mode,
    )
}

/// `fmi2ExitInitializationMode`.
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi2ExitInitializationMode<M: Model>(c: fmi2Component) -> fmi2Status {
    guard::<M>(
        c,
        "fmi2ExitInitializationMode",
        Instance::exit_initialization_mode,
    )
}

/// `fmi2Terminate`.
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi2Terminate<M: Model>(c: fmi2Component) -> fmi2Status {
    guard::<M>(c, "fmi2Terminate", Instance::terminate)
}

/// `fmi2Reset`.
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi2Reset<M: Model>(c: fmi2Component) -> fmi2Status {
    guard::<M>(c, "fmi2Reset", Instance::reset)
}

/// `fmi2GetReal`.
///
/// # Safety
/// See the module docs; `vr` holds `n` value references and `value` room for `n` values.
pub unsafe fn fmi2GetReal<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: array lengths per the FMI contract, checked by the helpers.
    guard::<M>(c, "fmi2GetReal", |i| unsafe {
        i.get_real(slice(vr, n, "vr")?, slice_mut(value, n, "value")?)
    })
}

/// `fmi2GetInteger`.
///
/// # Safety
/// As [`fmi2GetReal`].
pub unsafe fn fmi2GetInteger<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    // SAFETY: array lengths per the FMI contract, checked by the helpers.
    guard::<M>(c, "fmi2GetInteger", |i| unsafe {
        i.get_integer(slice(vr, n, "vr")?, slice_mut(value, n, "value")?)
    })
}

/// `fmi2GetBoolean`: no Boolean variables.
///
/// # Safety
/// As [`fmi2GetReal`].
pub unsafe fn fmi2GetBoolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    _value: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: array length per the FMI contract, checked by the helper.
    guard::<M>(c, "fmi2GetBoolean", |i| unsafe {
        i.no_variables_of_type("fmi2GetBoolean", slice(vr, n, "vr")?, false)
    })
}

/// `fmi2GetString`: no String variables.
///
/// # Safety
/// As [`fmi2GetReal`].
pub unsafe fn fmi2GetString<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    _value: *mut fmi2String,
) -> fmi2Status {
    // SAFETY: array length per the FMI contract, checked by the helper.
    guard::<M>(c, "fmi2GetString", |i| unsafe {
        i.no_variables_of_type("fmi2GetString", slice(vr, n, "vr")?, false)
    })
}

/// `fmi2SetReal`.
///
/// # Safety
/// See the module docs; `vr` and `value` hold `n` elements each.
pub unsafe fn fmi2SetReal<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    // SAFETY: array lengths per the FMI contract, checked by the helpers.
    guard::<M>(c, "fmi2SetReal", |i| unsafe {
        i.set_real(slice(vr, n, "vr")?, slice(value, n, "value")?)
    })
}

/// `fmi2SetInteger`.
///
/// # Safety
/// As [`fmi2SetReal`].
pub unsafe fn fmi2SetInteger<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    // SAFETY: array lengths per the FMI contract, checked by the helpers.
    guard::<M>(c, "fmi2SetInteger", |i| unsafe {
        i.set_integer(slice(vr, n, "vr")?, slice(value, n, "value")?)
    })
}

/// `fmi2SetBoolean`: no Boolean variables.
///
/// # Safety
/// As [`fmi2SetReal`].
pub unsafe fn fmi2SetBoolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    _value: *const fmi2Boolean,
) -> fmi2Status {
    // SAFETY: array length per the FMI contract, checked by the helper.
    guard::<M>(c, "fmi2SetBoolean", |i| unsafe {
        i.no_variables_of_type("fmi2SetBoolean", slice(vr, n, "vr")?, true)
    })
}

/// `fmi2SetString`: no String variables.
///
/// # Safety
/// As [`fmi2SetReal`].
pub unsafe fn fmi2SetString<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    _value: *const fmi2String,
) -> fmi2Status {
    // SAFETY: array length per the FMI contract, checked by the helper.
    guard::<M>(c, "fmi2SetString", |i| unsafe {
        i.no_variables_of_type("fmi2SetString", slice(vr, n, "vr")?, true)
    })
}

/// `fmi2GetFMUstate`.
///
/// # Safety
/// `state` valid for read/write; `*state` NULL or a live state of this FMU.
pub unsafe fn fmi2GetFMUstate<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    // SAFETY: pointer validity per the FMI contract, NULL checked inside.
    guard::<M>(c, "fmi2GetFMUstate", |i| unsafe {
        store_state(state, i.get_state()?, "fmi2GetFMUstate")
    })
}

/// `fmi2SetFMUstate`.
///
/// # Safety
/// `state` NULL or a live state of this FMU.
pub unsafe fn fmi2SetFMUstate<M: Model>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    // SAFETY: `state` is a live state of this FMU (contract), NULL checked inside.
    guard::<M>(c, "fmi2SetFMUstate", |i| unsafe {
        i.set_state(snapshot(state, "fmi2SetFMUstate")?)
    })
}

/// `fmi2FreeFMUstate`.
///
/// # Safety
/// `state` NULL or valid; `*state` NULL or a live state of this FMU.
pub unsafe fn fmi2FreeFMUstate<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    // SAFETY: pointer validity per the FMI contract, NULL checked inside.
    guard::<M>(c, "fmi2FreeFMUstate", |_| unsafe { free_state::<M>(state) })
}

/// # Safety
/// See [`fmi2FreeFMUstate`].
pub(crate) unsafe fn free_state<M: Model>(state: *mut fmi2FMUstate) -> FmiResult {
    if state.is_null() {
        return Ok(());
    }
    // SAFETY: non-NULL and valid (contract).
    let s = unsafe { *state };
    if !s.is_null() {
        // SAFETY: a live Box<Snapshot<M>> from this FMU (contract), freed once.
        drop(unsafe { Box::from_raw(s.cast::<Snapshot<M>>()) });
        // SAFETY: as above.
        unsafe { *state = ptr::null_mut() };
    }
    Ok(())
}

/// `fmi2SerializedFMUstateSize`.
///
/// # Safety
/// `state` a live state of this FMU; `size` valid for a write.
pub unsafe fn fmi2SerializedFMUstateSize<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    // SAFETY: pointer validity per the FMI contract, NULL checked inside.
    guard::<M>(c, "fmi2SerializedFMUstateSize", |i| unsafe {
        i.check_state_call("fmi2SerializedFMUstateSize")?;
        let len = i
            .serialize_state(snapshot::<M>(state, "fmi2SerializedFMUstateSize")?)
            .len();
        write_out(size, len, "fmi2SerializedFMUstateSize: size")
    })
}

/// `fmi2SerializeFMUstate`.
///
/// # Safety
/// `state` a live state of this FMU; `bytes` room for `size` bytes.
pub unsafe fn fmi2SerializeFMUstate<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    bytes: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    // SAFETY: pointer validity per the FMI contract, checked by the helpers.
    guard::<M>(c, "fmi2SerializeFMUstate", |i| unsafe {
        i.check_state_call("fmi2SerializeFMUstate")?;
        let data = i.serialize_state(snapshot::<M>(state, "fmi2SerializeFMUstate")?);
        if size < data.len() {
            return Err(Refused(format!(
                "fmi2SerializeFMUstate: buffer of {size} bytes is smaller than the {} needed",
                data.len()
            )));
        }
        slice_mut(
            bytes.cast::<u8>(),
            data.len(),
            "fmi2SerializeFMUstate: serializedState",
        )?
        .copy_from_slice(&data);
        Ok(())
    })
}

/// `fmi2DeSerializeFMUstate`.
///
/// # Safety
/// `bytes` holds `size` bytes; `state` as in [`fmi2GetFMUstate`].
pub unsafe fn fmi2DeSerializeFMUstate<M: Model>(
    c: fmi2Component,
    bytes: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: pointer validity per the FMI contract, checked by the helpers.
    guard::<M>(c, "fmi2DeSerializeFMUstate", |i| unsafe {
        let data = slice(
            bytes.cast::<u8>(),
            size,
            "fmi2DeSerializeFMUstate: serializedState",
        )?;
        store_state(state, i.deserialize_state(data)?, "fmi2DeSerializeFMUstate")
    })
}

/// `fmi2GetDirectionalDerivative`: not supported.
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi2GetDirectionalDerivative<M: Model>(c: fmi2Component) -> fmi2Status {
    guard::<M>(c, "fmi2GetDirectionalDerivative", |i| {
        i.unsupported(
            "fmi2GetDirectionalDerivative",
            "providesDirectionalDerivative is false",
        )
    })
}

// ===== Co-Simulation functions ============================================

/// `fmi2SetRealInputDerivatives`: not supported ([`Model::NO_INPUT_DERIVATIVES`]).
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi2SetRealInputDerivatives<M: Model>(c: fmi2Component) -> fmi2Status {
    guard::<M>(c, "fmi2SetRealInputDerivatives", |i| {
        i.unsupported("fmi2SetRealInputDerivatives", M::NO_INPUT_DERIVATIVES)
    })
}

/// `fmi2GetRealOutputDerivatives`: not supported.
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi2GetRealOutputDerivatives<M: Model>(c: fmi2Component) -> fmi2Status {
    guard::<M>(c, "fmi2GetRealOutputDerivatives", |i| {
        i.unsupported(
            "fmi2GetRealOutputDerivatives",
            "maxOutputDerivativeOrder is 0",
        )
    })
}

/// `fmi2DoStep` (synchronous; `noSetFMUStatePriorToCurrentPoint` ignored).
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi2DoStep<M: Model>(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
) -> fmi2Status {
    guard::<M>(c, "fmi2DoStep", |i| {
        i.do_step(currentCommunicationPoint, communicationStepSize)
    })
}

/// `fmi2CancelStep`: not supported.
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi2CancelStep<M: Model>(c: fmi2Component) -> fmi2Status {
    guard::<M>(c, "fmi2CancelStep", |i| {
        i.unsupported("fmi2CancelStep", "fmi2DoStep is synchronous, never pending")
    })
}

/// `fmi2GetStatus`: not supported.
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi2GetStatus<M: Model>(c: fmi2Component) -> fmi2Status {
    guard::<M>(c, "fmi2GetStatus", |i| {
        i.unsupported("fmi2GetStatus", "fmi2DoStep never returns fmi2Pending")
    })
}

/// `fmi2GetRealStatus`: fmi2LastSuccessfulTime only.
///
/// # Safety
/// `value` valid for a write.
pub unsafe fn fmi2GetRealStatus<M: Model>(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: `value` valid for a write (contract), NULL checked inside.
    guard::<M>(c, "fmi2GetRealStatus", |i| unsafe {
        write_out(value, i.get_real_status(s)?, "fmi2GetRealStatus: value")
    })
}

/// `fmi2GetIntegerStatus`: not supported.
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi2GetIntegerStatus<M: Model>(c: fmi2Component) -> fmi2Status {
    guard::<M>(c, "fmi2GetIntegerStatus", |i| {
        i.unsupported(
            "fmi2GetIntegerStatus",
            "no integer status is defined for Co-Simulation",
        )
    })
}

/// `fmi2GetBooleanStatus`: fmi2Terminated only.
///
/// # Safety
/// `value` valid for a write.
pub unsafe fn fmi2GetBooleanStatus<M: Model>(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: `value` valid for a write (contract), NULL checked inside.
    guard::<M>(c, "fmi2GetBooleanStatus", |i| unsafe {
        write_out(
            value,
            fmi2Boolean::from(i.get_boolean_status(s)?),
            "fmi2GetBooleanStatus: value",
        )
    })
}

/// `fmi2GetStringStatus`: not supported.
///
/// # Safety
/// See the module docs.
pub unsafe fn fmi2GetStringStatus<M: Model>(c: fmi2Component) -> fmi2Status {
    guard::<M>(c, "fmi2GetStringStatus", |i| {
        i.unsupported(
            "fmi2GetStringStatus",
            "fmi2DoStep never returns fmi2Pending",
        )
    })
}

/// Emits the 34 FMI 2.0 Co-Simulation functions as `#[no_mangle] extern
/// "C"` symbols for the [`Model`] type given, each a call of the generic
/// body in [`crate::export`]. Invoke it once, in the FMU crate's `fmi2`
/// module (a crate that invokes it defines the `fmi2*` symbols: no binary
/// may link two such crates). The module needs
/// `#![allow(non_snake_case)]` (the FMI names); the plant's `fmi2.rs` is:
///
/// ```text
/// #![allow(non_snake_case)]
/// pub use rsddpg_fmi2::ffi::*;
/// rsddpg_fmi2::export_fmi2!(crate::instance::Plant);
/// ```
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty) => {
        /// FMI 2.0 `fmi2GetTypesPlatform`: the types platform, `"default"`.
        #[no_mangle]
        pub extern "C" fn fmi2GetTypesPlatform() -> *const ::std::ffi::c_char {
            $crate::export::fmi2GetTypesPlatform()
        }

        /// FMI 2.0 `fmi2GetVersion`: the FMI version, `"2.0"`.
        #[no_mangle]
        pub extern "C" fn fmi2GetVersion() -> *const ::std::ffi::c_char {
            $crate::export::fmi2GetVersion()
        }

        /// FMI 2.0 `fmi2SetDebugLogging`.
        ///
        /// # Safety
        /// FMI 2.0 contract: `c` from fmi2Instantiate; `categories` holds `n` C strings.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SetDebugLogging(
            c: $crate::ffi::fmi2Component,
            loggingOn: $crate::ffi::fmi2Boolean,
            n: usize,
            categories: *const $crate::ffi::fmi2String,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2SetDebugLogging::<$model>(c, loggingOn, n, categories) }
        }

        /// FMI 2.0 `fmi2Instantiate`: NULL (with the reason logged) for a
        /// wrong GUID, a Model Exchange request, missing callbacks or
        /// resources the model refuses.
        ///
        /// # Safety
        /// FMI 2.0 contract: strings NULL or NUL-terminated; `functions` NULL or valid.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2Instantiate(
            instanceName: $crate::ffi::fmi2String,
            fmuType: $crate::ffi::fmi2Type,
            fmuGUID: $crate::ffi::fmi2String,
            fmuResourceLocation: $crate::ffi::fmi2String,
            functions: *const $crate::ffi::fmi2CallbackFunctions,
            visible: $crate::ffi::fmi2Boolean,
            loggingOn: $crate::ffi::fmi2Boolean,
        ) -> $crate::ffi::fmi2Component {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe {
                $crate::export::fmi2Instantiate::<$model>(
                    instanceName,
                    fmuType,
                    fmuGUID,
                    fmuResourceLocation,
                    functions,
                    visible,
                    loggingOn,
                )
            }
        }

        /// FMI 2.0 `fmi2FreeInstance`.
        ///
        /// # Safety
        /// `c` is NULL or from fmi2Instantiate and not freed yet.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2FreeInstance(c: $crate::ffi::fmi2Component) {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2FreeInstance::<$model>(c) }
        }

        /// FMI 2.0 `fmi2SetupExperiment` (the tolerance is ignored).
        ///
        /// # Safety
        /// `c` from fmi2Instantiate.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SetupExperiment(
            c: $crate::ffi::fmi2Component,
            toleranceDefined: $crate::ffi::fmi2Boolean,
            tolerance: $crate::ffi::fmi2Real,
            startTime: $crate::ffi::fmi2Real,
            stopTimeDefined: $crate::ffi::fmi2Boolean,
            stopTime: $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe {
                $crate::export::fmi2SetupExperiment::<$model>(
                    c,
                    toleranceDefined,
                    tolerance,
                    startTime,
                    stopTimeDefined,
                    stopTime,
                )
            }
        }

        /// FMI 2.0 `fmi2EnterInitializationMode`.
        ///
        /// # Safety
        /// `c` from fmi2Instantiate.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2EnterInitializationMode(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2EnterInitializationMode::<$model>(c) }
        }

        /// FMI 2.0 `fmi2ExitInitializationMode`.
        ///
        /// # Safety
        /// `c` from fmi2Instantiate.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2ExitInitializationMode(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2ExitInitializationMode::<$model>(c) }
        }

        /// FMI 2.0 `fmi2Terminate`.
        ///
        /// # Safety
        /// `c` from fmi2Instantiate.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2Terminate(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2Terminate::<$model>(c) }
        }

        /// FMI 2.0 `fmi2Reset`.
        ///
        /// # Safety
        /// `c` from fmi2Instantiate.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2Reset(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2Reset::<$model>(c) }
        }

        /// FMI 2.0 `fmi2GetReal`.
        ///
        /// # Safety
        /// `vr` holds `n` value references and `value` room for `n` values.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetReal(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            n: usize,
            value: *mut $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2GetReal::<$model>(c, vr, n, value) }
        }

        /// FMI 2.0 `fmi2GetInteger`.
        ///
        /// # Safety
        /// As [`fmi2GetReal`].
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetInteger(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            n: usize,
            value: *mut $crate::ffi::fmi2Integer,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2GetInteger::<$model>(c, vr, n, value) }
        }

        /// FMI 2.0 `fmi2GetBoolean`: the FMU has no Boolean variables.
        ///
        /// # Safety
        /// As [`fmi2GetReal`].
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetBoolean(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            n: usize,
            value: *mut $crate::ffi::fmi2Boolean,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2GetBoolean::<$model>(c, vr, n, value) }
        }

        /// FMI 2.0 `fmi2GetString`: the FMU has no String variables.
        ///
        /// # Safety
        /// As [`fmi2GetReal`].
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetString(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            n: usize,
            value: *mut $crate::ffi::fmi2String,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2GetString::<$model>(c, vr, n, value) }
        }

        /// FMI 2.0 `fmi2SetReal`.
        ///
        /// # Safety
        /// `vr` and `value` hold `n` elements each.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SetReal(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            n: usize,
            value: *const $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2SetReal::<$model>(c, vr, n, value) }
        }

        /// FMI 2.0 `fmi2SetInteger`.
        ///
        /// # Safety
        /// As [`fmi2SetReal`].
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SetInteger(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            n: usize,
            value: *const $crate::ffi::fmi2Integer,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2SetInteger::<$model>(c, vr, n, value) }
        }

        /// FMI 2.0 `fmi2SetBoolean`: the FMU has no Boolean variables.
        ///
        /// # Safety
        /// As [`fmi2SetReal`].
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SetBoolean(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            n: usize,
            value: *const $crate::ffi::fmi2Boolean,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2SetBoolean::<$model>(c, vr, n, value) }
        }

        /// FMI 2.0 `fmi2SetString`: the FMU has no String variables.
        ///
        /// # Safety
        /// As [`fmi2SetReal`].
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SetString(
            c: $crate::ffi::fmi2Component,
            vr: *const $crate::ffi::fmi2ValueReference,
            n: usize,
            value: *const $crate::ffi::fmi2String,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2SetString::<$model>(c, vr, n, value) }
        }

        /// FMI 2.0 `fmi2GetFMUstate`: a new state, or `*state` overwritten.
        ///
        /// # Safety
        /// `state` valid for read/write; `*state` NULL or a live state of this FMU.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetFMUstate(
            c: $crate::ffi::fmi2Component,
            state: *mut $crate::ffi::fmi2FMUstate,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2GetFMUstate::<$model>(c, state) }
        }

        /// FMI 2.0 `fmi2SetFMUstate` (also a recovery from the Error state).
        ///
        /// # Safety
        /// `state` NULL or a live state of this FMU.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SetFMUstate(
            c: $crate::ffi::fmi2Component,
            state: $crate::ffi::fmi2FMUstate,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2SetFMUstate::<$model>(c, state) }
        }

        /// FMI 2.0 `fmi2FreeFMUstate` (`*state` set to NULL).
        ///
        /// # Safety
        /// `state` NULL or valid; `*state` NULL or a live state of this FMU.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2FreeFMUstate(
            c: $crate::ffi::fmi2Component,
            state: *mut $crate::ffi::fmi2FMUstate,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2FreeFMUstate::<$model>(c, state) }
        }

        /// FMI 2.0 `fmi2SerializedFMUstateSize`.
        ///
        /// # Safety
        /// `state` a live state of this FMU; `size` valid for a write.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
            c: $crate::ffi::fmi2Component,
            state: $crate::ffi::fmi2FMUstate,
            size: *mut usize,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2SerializedFMUstateSize::<$model>(c, state, size) }
        }

        /// FMI 2.0 `fmi2SerializeFMUstate`.
        ///
        /// # Safety
        /// `state` a live state of this FMU; `bytes` room for `size` bytes.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SerializeFMUstate(
            c: $crate::ffi::fmi2Component,
            state: $crate::ffi::fmi2FMUstate,
            bytes: *mut $crate::ffi::fmi2Byte,
            size: usize,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2SerializeFMUstate::<$model>(c, state, bytes, size) }
        }

        /// FMI 2.0 `fmi2DeSerializeFMUstate`.
        ///
        /// # Safety
        /// `bytes` holds `size` bytes; `state` as in [`fmi2GetFMUstate`].
        #[no_mangle]
        pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
            c: $crate::ffi::fmi2Component,
            bytes: *const $crate::ffi::fmi2Byte,
            size: usize,
            state: *mut $crate::ffi::fmi2FMUstate,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2DeSerializeFMUstate::<$model>(c, bytes, size, state) }
        }

        /// FMI 2.0 `fmi2GetDirectionalDerivative`: not supported (fmi2Error).
        ///
        /// # Safety
        /// `c` from fmi2Instantiate.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
            c: $crate::ffi::fmi2Component,
            _vUnknown_ref: *const $crate::ffi::fmi2ValueReference,
            _nUnknown: usize,
            _vKnown_ref: *const $crate::ffi::fmi2ValueReference,
            _nKnown: usize,
            _dvKnown: *const $crate::ffi::fmi2Real,
            _dvUnknown: *mut $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2GetDirectionalDerivative::<$model>(c) }
        }

        /// FMI 2.0 `fmi2SetRealInputDerivatives`: not supported (fmi2Error).
        ///
        /// # Safety
        /// `c` from fmi2Instantiate.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
            c: $crate::ffi::fmi2Component,
            _vr: *const $crate::ffi::fmi2ValueReference,
            _n: usize,
            _order: *const $crate::ffi::fmi2Integer,
            _value: *const $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2SetRealInputDerivatives::<$model>(c) }
        }

        /// FMI 2.0 `fmi2GetRealOutputDerivatives`: not supported (fmi2Error).
        ///
        /// # Safety
        /// `c` from fmi2Instantiate.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
            c: $crate::ffi::fmi2Component,
            _vr: *const $crate::ffi::fmi2ValueReference,
            _n: usize,
            _order: *const $crate::ffi::fmi2Integer,
            _value: *mut $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2GetRealOutputDerivatives::<$model>(c) }
        }

        /// FMI 2.0 `fmi2DoStep` (synchronous).
        ///
        /// # Safety
        /// `c` from fmi2Instantiate.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2DoStep(
            c: $crate::ffi::fmi2Component,
            currentCommunicationPoint: $crate::ffi::fmi2Real,
            communicationStepSize: $crate::ffi::fmi2Real,
            _noSetFMUStatePriorToCurrentPoint: $crate::ffi::fmi2Boolean,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe {
                $crate::export::fmi2DoStep::<$model>(
                    c,
                    currentCommunicationPoint,
                    communicationStepSize,
                )
            }
        }

        /// FMI 2.0 `fmi2CancelStep`: not supported (fmi2Error).
        ///
        /// # Safety
        /// `c` from fmi2Instantiate.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2CancelStep(
            c: $crate::ffi::fmi2Component,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2CancelStep::<$model>(c) }
        }

        /// FMI 2.0 `fmi2GetStatus`: not supported (fmi2Error).
        ///
        /// # Safety
        /// `c` from fmi2Instantiate.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetStatus(
            c: $crate::ffi::fmi2Component,
            _s: $crate::ffi::fmi2StatusKind,
            _value: *mut $crate::ffi::fmi2Status,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2GetStatus::<$model>(c) }
        }

        /// FMI 2.0 `fmi2GetRealStatus`: fmi2LastSuccessfulTime only.
        ///
        /// # Safety
        /// `value` valid for a write.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetRealStatus(
            c: $crate::ffi::fmi2Component,
            s: $crate::ffi::fmi2StatusKind,
            value: *mut $crate::ffi::fmi2Real,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2GetRealStatus::<$model>(c, s, value) }
        }

        /// FMI 2.0 `fmi2GetIntegerStatus`: not supported (fmi2Error).
        ///
        /// # Safety
        /// `c` from fmi2Instantiate.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetIntegerStatus(
            c: $crate::ffi::fmi2Component,
            _s: $crate::ffi::fmi2StatusKind,
            _value: *mut $crate::ffi::fmi2Integer,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2GetIntegerStatus::<$model>(c) }
        }

        /// FMI 2.0 `fmi2GetBooleanStatus`: fmi2Terminated only (always false).
        ///
        /// # Safety
        /// `value` valid for a write.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetBooleanStatus(
            c: $crate::ffi::fmi2Component,
            s: $crate::ffi::fmi2StatusKind,
            value: *mut $crate::ffi::fmi2Boolean,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2GetBooleanStatus::<$model>(c, s, value) }
        }

        /// FMI 2.0 `fmi2GetStringStatus`: not supported (fmi2Error).
        ///
        /// # Safety
        /// `c` from fmi2Instantiate.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetStringStatus(
            c: $crate::ffi::fmi2Component,
            _s: $crate::ffi::fmi2StatusKind,
            _value: *mut $crate::ffi::fmi2String,
        ) -> $crate::ffi::fmi2Status {
            // SAFETY: forwarded FMI 2.0 contract (see rsddpg_fmi2::export).
            unsafe { $crate::export::fmi2GetStringStatus::<$model>(c) }
        }
    };
}
