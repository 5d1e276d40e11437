//! The FMI 2.0 Co-Simulation C ABI: the 34 exported `fmi2*` functions and
//! the C types they use (`fmi2TypesPlatform.h` / `fmi2FunctionTypes.h`,
//! written out here as `repr(C)` items).
//!
//! Every exported body is one delegation into [`guard`] (or, for the few
//! functions without a component, an equivalent `catch_unwind`): NULL
//! component → fmi2Error; a refused call → fmi2Error plus a log message; a
//! panic → fmi2Error, a log message and the instance marked unusable
//! ([`crate::instance::MachineState::Error`]). No panic crosses the boundary
//! (the release profile keeps `panic = "unwind"` for this). The argument
//! policy is documented in [`crate::instance`].
//!
//! Invariants: a component pointer is a `Box<Instance>` from
//! `fmi2Instantiate`, freed only by `fmi2FreeInstance`; an `fmi2FMUstate` is
//! a `Box<Snapshot>` from `fmi2GetFMUstate` / `fmi2DeSerializeFMUstate`,
//! freed only by `fmi2FreeFMUstate`. Every raw slice is built by [`slice`] /
//! [`slice_mut`], which check NULL and length first.

#![allow(non_camel_case_types, non_snake_case, non_upper_case_globals)]

use std::any::Any;
use std::ffi::{c_char, c_int, c_uint, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;

use crate::instance::{FmiResult, Instance, LogSink, Refused, Snapshot, Status};

/// FMI 2.0 `fmi2Component`: an opaque pointer to one FMU instance.
pub type fmi2Component = *mut c_void;
/// FMI 2.0 `fmi2ComponentEnvironment`: the importer's opaque pointer, passed back to its callbacks.
pub type fmi2ComponentEnvironment = *mut c_void;
/// FMI 2.0 `fmi2FMUstate`: an opaque pointer to a saved FMU state.
pub type fmi2FMUstate = *mut c_void;
/// FMI 2.0 `fmi2ValueReference` (`unsigned int`): identifies a variable.
pub type fmi2ValueReference = c_uint;
/// FMI 2.0 `fmi2Real` (`double`).
pub type fmi2Real = f64;
/// FMI 2.0 `fmi2Integer` (`int`).
pub type fmi2Integer = c_int;
/// FMI 2.0 `fmi2Boolean` (`int`; [`fmi2True`] / [`fmi2False`]).
pub type fmi2Boolean = c_int;
/// FMI 2.0 `fmi2Char` (`char`).
pub type fmi2Char = c_char;
/// FMI 2.0 `fmi2String` (`const fmi2Char*`): a NUL-terminated C string.
pub type fmi2String = *const fmi2Char;
/// FMI 2.0 `fmi2Byte` (`char`): one byte of a serialized FMU state.
pub type fmi2Byte = c_char;
/// `fmi2Status` (an `int`-sized C enum; kept as an integer so that no
/// foreign value can be an invalid Rust enum).
pub type fmi2Status = c_int;
/// FMI 2.0 `fmi2OK`: the call succeeded.
pub const fmi2OK: fmi2Status = 0;
/// FMI 2.0 `fmi2Warning`: the call succeeded, but something may be off.
pub const fmi2Warning: fmi2Status = 1;
/// FMI 2.0 `fmi2Discard`: the step was not (fully) done; the instance is still usable.
pub const fmi2Discard: fmi2Status = 2;
/// FMI 2.0 `fmi2Error`: the call failed; the instance may still be usable after a reset.
pub const fmi2Error: fmi2Status = 3;
/// FMI 2.0 `fmi2Fatal`: the model computations of all instances are unusable.
pub const fmi2Fatal: fmi2Status = 4;
/// FMI 2.0 `fmi2Pending`: an asynchronous `fmi2DoStep` is still running.
pub const fmi2Pending: fmi2Status = 5;
/// `fmi2Type`.
pub type fmi2Type = c_int;
/// FMI 2.0 `fmi2ModelExchange`: instantiate for Model Exchange (not supported by this FMU).
pub const fmi2ModelExchange: fmi2Type = 0;
/// FMI 2.0 `fmi2CoSimulation`: instantiate for Co-Simulation.
pub const fmi2CoSimulation: fmi2Type = 1;
/// `fmi2StatusKind`.
pub type fmi2StatusKind = c_int;
/// FMI 2.0 `fmi2DoStepStatus`: ask for the status of an asynchronous `fmi2DoStep`.
pub const fmi2DoStepStatus: fmi2StatusKind = 0;
/// FMI 2.0 `fmi2PendingStatus`: ask for a description of a pending step.
pub const fmi2PendingStatus: fmi2StatusKind = 1;
/// FMI 2.0 `fmi2LastSuccessfulTime`: ask for the time up to which a discarded step got.
pub const fmi2LastSuccessfulTime: fmi2StatusKind = 2;
/// FMI 2.0 `fmi2Terminated`: ask whether the slave wants to end the simulation.
pub const fmi2Terminated: fmi2StatusKind = 3;
/// FMI 2.0 `fmi2True`.
pub const fmi2True: fmi2Boolean = 1;
/// FMI 2.0 `fmi2False`.
pub const fmi2False: fmi2Boolean = 0;

/// `fmi2CallbackLogger`: printf-style and variadic. The FMU calls it as
/// `logger(env, instanceName, status, category, "%s", message)`.
pub type fmi2CallbackLogger = Option<
    unsafe extern "C" fn(
        fmi2ComponentEnvironment,
        fmi2String,
        fmi2Status,
        fmi2String,
        fmi2String,
        ...
    ),
>;
/// FMI 2.0 `fmi2CallbackAllocateMemory`: `calloc`-like `(nobj, size)` allocator of the importer.
pub type fmi2CallbackAllocateMemory = Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>;
/// FMI 2.0 `fmi2CallbackFreeMemory`: frees memory from [`fmi2CallbackAllocateMemory`].
pub type fmi2CallbackFreeMemory = Option<unsafe extern "C" fn(*mut c_void)>;
/// FMI 2.0 `fmi2StepFinished`: notifies the importer that an asynchronous `fmi2DoStep` ended.
pub type fmi2StepFinished = Option<unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status)>;

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct fmi2CallbackFunctions {
    /// The importer's message logger (required).
    pub logger: fmi2CallbackLogger,
    /// The importer's allocator (FMI 2.0 requires one; unused: this FMU
    /// allocates with Rust's allocator).
    pub allocateMemory: fmi2CallbackAllocateMemory,
    /// The importer's deallocator, matching `allocateMemory`.
    pub freeMemory: fmi2CallbackFreeMemory,
    /// Asynchronous-step callback (may be NULL; this FMU steps synchronously).
    pub stepFinished: fmi2StepFinished,
    /// Passed back as the first argument of `logger`.
    pub componentEnvironment: fmi2ComponentEnvironment,
}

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

fn to_c(status: Result<(), Refused>) -> fmi2Status {
    match status {
        Ok(()) => fmi2OK,
        Err(_) => fmi2Error,
    }
}

fn panic_message(payload: &(dyn Any + Send)) -> String {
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
pub fn guard(
    c: fmi2Component,
    fname: &'static str,
    f: impl FnOnce(&mut Instance) -> FmiResult,
) -> fmi2Status {
    if c.is_null() {
        return fmi2Error;
    }
    let inst = c.cast::<Instance>();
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
unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> FmiResult<&'a [T]> {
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

/// The mutable counterpart of [`slice`].
///
/// # Safety
/// If `p` is non-NULL it must point to `n` writable `T`s, unaliased for `'a`.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> FmiResult<&'a mut [T]> {
    if n == 0 {
        return Ok(&mut []);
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
    // and exclusivity for `n` elements is the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// Writes through an out-pointer after a NULL check.
///
/// # Safety
/// If non-NULL, `p` must be valid for a write of `T`.
unsafe fn write_out<T>(p: *mut T, v: T, what: &str) -> FmiResult {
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
unsafe fn snapshot<'a>(s: fmi2FMUstate, fname: &str) -> FmiResult<&'a mut Snapshot> {
    if s.is_null() {
        return Err(Refused(format!("{fname}: FMUstate is NULL")));
    }
    // SAFETY: per the function contract, `s` is a live Box<Snapshot>.
    Ok(unsafe { &mut *s.cast::<Snapshot>() })
}

/// Stores `snap` in `*out`: a new allocation when `*out` is NULL, otherwise
/// the existing state is overwritten (FMI 2.0 fmi2GetFMUstate semantics).
///
/// # Safety
/// `out` must be NULL or valid for reads and writes; `*out` must be NULL or
/// a live state of this FMU.
unsafe fn store_state(out: *mut fmi2FMUstate, snap: Snapshot, fname: &str) -> FmiResult {
    if out.is_null() {
        return Err(Refused(format!("{fname}: the FMUstate pointer is NULL")));
    }
    // SAFETY: `out` is non-NULL and valid (contract).
    let cur = unsafe { *out };
    if cur.is_null() {
        // SAFETY: as above.
        unsafe { *out = Box::into_raw(Box::new(snap)).cast() };
    } else {
        // SAFETY: `cur` is a live Box<Snapshot> of this FMU (contract).
        unsafe { *cur.cast::<Snapshot>() = snap };
    }
    Ok(())
}

/// Borrowed C string → &str.
///
/// # Safety
/// If non-NULL, `s` must be a valid NUL-terminated string.
unsafe fn c_str<'a>(s: fmi2String, what: &str) -> FmiResult<&'a str> {
    if s.is_null() {
        return Err(Refused(format!("{what} is NULL")));
    }
    // SAFETY: non-NULL, NUL-terminated (contract).
    unsafe { CStr::from_ptr(s) }
        .to_str()
        .map_err(|_| Refused(format!("{what} is not valid UTF-8")))
}

// ===== Common functions ====================================================

/// FMI 2.0 `fmi2GetTypesPlatform`: the types platform, `"default"`.
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// FMI 2.0 `fmi2GetVersion`: the FMI version, `"2.0"`.
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// # Safety
/// FMI 2.0 contract: `c` from fmi2Instantiate; `categories` holds `n` C strings.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    n: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    // SAFETY: `categories` holds `n` C strings (FMI contract), checked by the helpers.
    guard(c, "fmi2SetDebugLogging", |i| unsafe {
        set_debug_logging(i, loggingOn, n, categories)
    })
}

/// # Safety
/// See [`fmi2SetDebugLogging`].
unsafe fn set_debug_logging(
    i: &mut Instance,
    on: fmi2Boolean,
    n: usize,
    cats: *const fmi2String,
) -> FmiResult {
    // SAFETY: forwarded contract.
    let ptrs = unsafe { slice(cats, n, "fmi2SetDebugLogging: categories")? };
    let mut names = Vec::with_capacity(n);
    for &p in ptrs {
        // SAFETY: each entry is a C string (contract), NULL checked inside.
        names.push(unsafe { c_str(p, "fmi2SetDebugLogging: a category")? });
    }
    i.set_debug_logging(on != fmi2False, &names)
}

/// # Safety
/// FMI 2.0 contract: string arguments are NULL or NUL-terminated;
/// `functions` is NULL or a valid `fmi2CallbackFunctions`.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    // SAFETY: forwarded contract.
    catch_unwind(|| unsafe {
        instantiate(
            instanceName,
            fmuType,
            fmuGUID,
            fmuResourceLocation,
            functions,
            visible,
            loggingOn,
        )
    })
    .unwrap_or(ptr::null_mut())
}

/// # Safety
/// See [`fmi2Instantiate`].
unsafe fn instantiate(
    name: fmi2String,
    fmu_type: fmi2Type,
    guid: fmi2String,
    _resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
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
        let m = std::ffi::CString::new(msg).unwrap_or_default();
        sink.log(given, Status::Error, c"logStatusError", &m);
        ptr::null_mut()
    };
    if name.is_null() {
        return fail("fmi2Instantiate: instanceName is NULL");
    }
    let name = given;
    // SAFETY: NULL checked inside; NUL-terminated otherwise (contract).
    let guid = match unsafe { c_str(guid, "fmi2Instantiate: fmuGUID") } {
        Ok(g) => g,
        Err(Refused(m)) => return fail(&m),
    };
    if let Err(m) = Instance::check_instantiate(guid, fmu_type == fmi2CoSimulation) {
        return fail(&m);
    }
    Box::into_raw(Box::new(Instance::new(
        name,
        logging_on != fmi2False,
        Box::new(sink),
    )))
    .cast()
}

/// # Safety
/// `c` is NULL or from fmi2Instantiate and not freed yet.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    // SAFETY: `c` is a live Box<Instance> from fmi2Instantiate (contract),
    // freed exactly once here.
    let _ = catch_unwind(|| drop(unsafe { Box::from_raw(c.cast::<Instance>()) }));
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    _toleranceDefined: fmi2Boolean,
    _tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    guard(c, "fmi2SetupExperiment", |i| {
        i.setup_experiment(
            startTime,
            (stopTimeDefined != fmi2False).then_some(stopTime),
        )
    })
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    guard(
        c,
        "fmi2EnterInitializationMode",
        Instance::enter_initialization_mode,
    )
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    guard(
        c,
        "fmi2ExitInitializationMode",
        Instance::exit_initialization_mode,
    )
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    guard(c, "fmi2Terminate", Instance::terminate)
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    guard(c, "fmi2Reset", Instance::reset)
}

/// # Safety
/// `vr` holds `n` value references and `value` room for `n` values.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: array lengths per the FMI contract, checked by the helpers.
    guard(c, "fmi2GetReal", |i| unsafe {
        i.get_real(slice(vr, n, "vr")?, slice_mut(value, n, "value")?)
    })
}

/// # Safety
/// As [`fmi2GetReal`].
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    // SAFETY: array lengths per the FMI contract, checked by the helpers.
    guard(c, "fmi2GetInteger", |i| unsafe {
        i.get_integer(slice(vr, n, "vr")?, slice_mut(value, n, "value")?)
    })
}

/// # Safety
/// As [`fmi2GetReal`].
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    _value: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: array length per the FMI contract, checked by the helper.
    guard(c, "fmi2GetBoolean", |i| unsafe {
        i.no_variables_of_type("fmi2GetBoolean", slice(vr, n, "vr")?, false)
    })
}

/// # Safety
/// As [`fmi2GetReal`].
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    _value: *mut fmi2String,
) -> fmi2Status {
    // SAFETY: array length per the FMI contract, checked by the helper.
    guard(c, "fmi2GetString", |i| unsafe {
        i.no_variables_of_type("fmi2GetString", slice(vr, n, "vr")?, false)
    })
}

/// # Safety
/// `vr` and `value` hold `n` elements each.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    // SAFETY: array lengths per the FMI contract, checked by the helpers.
    guard(c, "fmi2SetReal", |i| unsafe {
        i.set_real(slice(vr, n, "vr")?, slice(value, n, "value")?)
    })
}

/// # Safety
/// As [`fmi2SetReal`].
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    // SAFETY: array lengths per the FMI contract, checked by the helpers.
    guard(c, "fmi2SetInteger", |i| unsafe {
        i.set_integer(slice(vr, n, "vr")?, slice(value, n, "value")?)
    })
}

/// # Safety
/// As [`fmi2SetReal`].
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    _value: *const fmi2Boolean,
) -> fmi2Status {
    // SAFETY: array length per the FMI contract, checked by the helper.
    guard(c, "fmi2SetBoolean", |i| unsafe {
        i.no_variables_of_type("fmi2SetBoolean", slice(vr, n, "vr")?, true)
    })
}

/// # Safety
/// As [`fmi2SetReal`].
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    _value: *const fmi2String,
) -> fmi2Status {
    // SAFETY: array length per the FMI contract, checked by the helper.
    guard(c, "fmi2SetString", |i| unsafe {
        i.no_variables_of_type("fmi2SetString", slice(vr, n, "vr")?, true)
    })
}

/// # Safety
/// `state` valid for read/write; `*state` NULL or a live state of this FMU.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    // SAFETY: pointer validity per the FMI contract, NULL checked inside.
    guard(c, "fmi2GetFMUstate", |i| unsafe {
        store_state(state, i.get_state()?, "fmi2GetFMUstate")
    })
}

/// # Safety
/// `state` NULL or a live state of this FMU.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    // SAFETY: `state` is a live state of this FMU (contract), NULL checked inside.
    guard(c, "fmi2SetFMUstate", |i| unsafe {
        i.set_state(snapshot(state, "fmi2SetFMUstate")?)
    })
}

/// # Safety
/// `state` NULL or valid; `*state` NULL or a live state of this FMU.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: pointer validity per the FMI contract, NULL checked inside.
    guard(c, "fmi2FreeFMUstate", |_| unsafe { free_state(state) })
}

/// # Safety
/// See [`fmi2FreeFMUstate`].
unsafe fn free_state(state: *mut fmi2FMUstate) -> FmiResult {
    if state.is_null() {
        return Ok(());
    }
    // SAFETY: non-NULL and valid (contract).
    let s = unsafe { *state };
    if !s.is_null() {
        // SAFETY: a live Box<Snapshot> from this FMU (contract), freed once.
        drop(unsafe { Box::from_raw(s.cast::<Snapshot>()) });
        // SAFETY: as above.
        unsafe { *state = ptr::null_mut() };
    }
    Ok(())
}

/// # Safety
/// `state` a live state of this FMU; `size` valid for a write.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    // SAFETY: pointer validity per the FMI contract, NULL checked inside.
    guard(c, "fmi2SerializedFMUstateSize", |i| unsafe {
        i.check_state_call("fmi2SerializedFMUstateSize")?;
        let len = snapshot(state, "fmi2SerializedFMUstateSize")?
            .to_bytes()
            .len();
        write_out(size, len, "fmi2SerializedFMUstateSize: size")
    })
}

/// # Safety
/// `state` a live state of this FMU; `bytes` room for `size` bytes.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    state: fmi2FMUstate,
    bytes: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    // SAFETY: pointer validity per the FMI contract, checked by the helpers.
    guard(c, "fmi2SerializeFMUstate", |i| unsafe {
        serialize(i, state, bytes, size)
    })
}

/// # Safety
/// See [`fmi2SerializeFMUstate`].
unsafe fn serialize(
    i: &mut Instance,
    state: fmi2FMUstate,
    bytes: *mut fmi2Byte,
    size: usize,
) -> FmiResult {
    i.check_state_call("fmi2SerializeFMUstate")?;
    // SAFETY: forwarded contract.
    let data = unsafe { snapshot(state, "fmi2SerializeFMUstate")? }.to_bytes();
    if size < data.len() {
        return Err(Refused(format!(
            "fmi2SerializeFMUstate: buffer of {size} bytes is smaller than the {} needed",
            data.len()
        )));
    }
    // SAFETY: `bytes` has room for `size >= data.len()` bytes (contract).
    let out = unsafe {
        slice_mut(
            bytes.cast::<u8>(),
            data.len(),
            "fmi2SerializeFMUstate: serializedState",
        )?
    };
    out.copy_from_slice(&data);
    Ok(())
}

/// # Safety
/// `bytes` holds `size` bytes; `state` as in [`fmi2GetFMUstate`].
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    bytes: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: pointer validity per the FMI contract, checked by the helpers.
    guard(c, "fmi2DeSerializeFMUstate", |i| unsafe {
        let data = slice(
            bytes.cast::<u8>(),
            size,
            "fmi2DeSerializeFMUstate: serializedState",
        )?;
        store_state(state, i.deserialize_state(data)?, "fmi2DeSerializeFMUstate")
    })
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    _vUnknown_ref: *const fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    guard(c, "fmi2GetDirectionalDerivative", |i| {
        i.unsupported(
            "fmi2GetDirectionalDerivative",
            "providesDirectionalDerivative is false",
        )
    })
}

// ===== Co-Simulation functions ============================================

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _n: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    guard(c, "fmi2SetRealInputDerivatives", |i| {
        i.unsupported(
            "fmi2SetRealInputDerivatives",
            "canInterpolateInputs is false: inputs are held over a step",
        )
    })
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _n: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    guard(c, "fmi2GetRealOutputDerivatives", |i| {
        i.unsupported(
            "fmi2GetRealOutputDerivatives",
            "maxOutputDerivativeOrder is 0",
        )
    })
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    guard(c, "fmi2DoStep", |i| {
        i.do_step(currentCommunicationPoint, communicationStepSize)
    })
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    guard(c, "fmi2CancelStep", |i| {
        i.unsupported("fmi2CancelStep", "fmi2DoStep is synchronous, never pending")
    })
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    _s: fmi2StatusKind,
    _value: *mut fmi2Status,
) -> fmi2Status {
    guard(c, "fmi2GetStatus", |i| {
        i.unsupported("fmi2GetStatus", "fmi2DoStep never returns fmi2Pending")
    })
}

/// # Safety
/// `value` valid for a write.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: `value` valid for a write (contract), NULL checked inside.
    guard(c, "fmi2GetRealStatus", |i| unsafe {
        write_out(value, i.get_real_status(s)?, "fmi2GetRealStatus: value")
    })
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    _s: fmi2StatusKind,
    _value: *mut fmi2Integer,
) -> fmi2Status {
    guard(c, "fmi2GetIntegerStatus", |i| {
        i.unsupported(
            "fmi2GetIntegerStatus",
            "no integer status is defined for Co-Simulation",
        )
    })
}

/// # Safety
/// `value` valid for a write.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: `value` valid for a write (contract), NULL checked inside.
    guard(c, "fmi2GetBooleanStatus", |i| unsafe {
        write_out(
            value,
            fmi2Boolean::from(i.get_boolean_status(s)?),
            "fmi2GetBooleanStatus: value",
        )
    })
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    _s: fmi2StatusKind,
    _value: *mut fmi2String,
) -> fmi2Status {
    guard(c, "fmi2GetStringStatus", |i| {
        i.unsupported(
            "fmi2GetStringStatus",
            "fmi2DoStep never returns fmi2Pending",
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::instance::MachineState;

    struct Null;
    impl LogSink for Null {
        fn log(&self, _: &CStr, _: Status, _: &CStr, _: &CStr) {}
    }

    #[test]
    fn a_panic_is_caught_and_makes_the_instance_unusable() {
        let c: fmi2Component =
            Box::into_raw(Box::new(Instance::new(c"p", false, Box::new(Null)))).cast();
        let st = guard(c, "test", |_| panic!("boom"));
        assert_eq!(st, fmi2Error);
        // SAFETY: `c` is the live box created above.
        let state = unsafe { &*c.cast::<Instance>() }.state();
        assert_eq!(state, MachineState::Error);
        // SAFETY: `c` is live.
        unsafe {
            assert_eq!(fmi2EnterInitializationMode(c), fmi2Error);
            assert_eq!(fmi2Reset(c), fmi2OK);
            assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
            fmi2FreeInstance(c);
        }
    }

    #[test]
    fn null_component_is_an_error() {
        // SAFETY: NULL is handled before any dereference.
        unsafe {
            assert_eq!(fmi2DoStep(ptr::null_mut(), 0.0, 0.01, 1), fmi2Error);
            assert_eq!(fmi2Reset(ptr::null_mut()), fmi2Error);
            fmi2FreeInstance(ptr::null_mut());
        }
    }

    #[test]
    fn slices_check_null_and_length() {
        // SAFETY: NULL pointers with non-zero length are refused before use.
        unsafe {
            assert!(slice::<f64>(ptr::null(), 0, "x").unwrap().is_empty());
            assert!(slice::<f64>(ptr::null(), 3, "x").is_err());
            let v = [1.0f64];
            assert!(slice(v.as_ptr(), usize::MAX / 4, "x").is_err());
        }
    }
}
