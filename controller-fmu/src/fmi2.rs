//! The FMI 2.0 Co-Simulation C ABI of the AttitudeController FMU: the 34
//! exported `fmi2*` functions and the C types they use.
//!
//! Every exported body is one delegation into [`guard`] (fmi2Instantiate
//! and fmi2FreeInstance use `catch_unwind` directly): NULL component →
//! fmi2Error; a refused call → fmi2Error plus a log message; a panic →
//! fmi2Error, a log message and the instance unusable. No panic crosses the
//! boundary (the release profile keeps `panic = "unwind"`).
//!
//! Invariants: a component is a `Box<Instance>` from fmi2Instantiate, freed
//! only by fmi2FreeInstance; an `fmi2FMUstate` is a `Box<Snapshot>` freed
//! only by fmi2FreeFMUstate; raw slices are built only by [`slice`] /
//! [`slice_mut`] after NULL and length checks.
//!
//! (The plant crate `rsddpg-fmu` has the same boundary for its own
//! instance type. It cannot be shared by depending on that crate: its
//! `#[no_mangle]` symbols would be linked into this library too and
//! collide with these — "duplicate symbol: fmi2DoStep".)

#![allow(non_camel_case_types, non_snake_case, non_upper_case_globals)]

use std::any::Any;
use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;

use crate::instance::{
    resource_dir, FmiResult, Instance, LogSink, Refused, Resources, Snapshot, Status,
};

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
/// FMI 2.0 `fmi2Boolean` (`int`; `fmi2True` = 1, `fmi2False` = 0).
pub type fmi2Boolean = c_int;
/// FMI 2.0 `fmi2String` (`const char*`): a NUL-terminated C string.
pub type fmi2String = *const c_char;
/// FMI 2.0 `fmi2Byte` (`char`): one byte of a serialized FMU state.
pub type fmi2Byte = c_char;
/// `fmi2Status`, kept as an integer so no foreign value is an invalid enum.
pub type fmi2Status = c_int;
/// FMI 2.0 `fmi2OK`: the call succeeded.
pub const fmi2OK: fmi2Status = 0;
/// FMI 2.0 `fmi2Error`: the call failed; the instance may still be usable after a reset.
pub const fmi2Error: fmi2Status = 3;
/// `fmi2Type`: 1 = fmi2CoSimulation.
pub type fmi2Type = c_int;
/// FMI 2.0 `fmi2CoSimulation`: instantiate for Co-Simulation.
pub const fmi2CoSimulation: fmi2Type = 1;
/// FMI 2.0 `fmi2StatusKind` (an `int`-sized C enum): what `fmi2Get*Status` asks about.
pub type fmi2StatusKind = c_int;

/// `fmi2CallbackLogger` (printf-style, variadic): called as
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

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct fmi2CallbackFunctions {
    /// The importer's message logger (required).
    pub logger: fmi2CallbackLogger,
    /// The importer's `calloc`-like allocator (FMI 2.0 requires one; unused:
    /// this FMU allocates with Rust's allocator).
    pub allocateMemory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// The importer's deallocator, matching `allocateMemory`.
    pub freeMemory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// Asynchronous-step callback (may be NULL; this FMU steps synchronously).
    pub stepFinished: Option<unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status)>,
    /// Passed back as the first argument of `logger`.
    pub componentEnvironment: fmi2ComponentEnvironment,
}

/// The importer's logger and environment from fmi2Instantiate.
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
        // SAFETY: the importer's logger from fmi2Instantiate; all strings are
        // NUL-terminated and outlive the call; the message is the "%s"
        // argument, never the format.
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

fn panic_message(payload: &(dyn Any + Send)) -> String {
    match (
        payload.downcast_ref::<&str>(),
        payload.downcast_ref::<String>(),
    ) {
        (Some(s), _) => format!("panic: {s}"),
        (_, Some(s)) => format!("panic: {s}"),
        _ => "panic".into(),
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
        // SAFETY: `c` is a live Box<Instance> from fmi2Instantiate (importer
        // contract) and FMI forbids concurrent calls on one instance.
        let inst = unsafe { &mut *inst };
        if inst.logs_calls() && !matches!(fname, "fmi2SetReal" | "fmi2SetInteger" | "fmi2DoStep") {
            inst.log_call(fname);
        }
        f(inst)
    }));
    catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: as above; the first closure's reference is dead.
        let inst = unsafe { &mut *inst };
        match result {
            Ok(Ok(())) => fmi2OK,
            Ok(Err(Refused(msg))) => {
                inst.log_error(&msg);
                fmi2Error
            }
            Err(payload) => {
                inst.mark_unusable(fname, &panic_message(payload.as_ref()));
                fmi2Error
            }
        }
    }))
    .unwrap_or(fmi2Error)
}

/// A checked view of `n` elements at `p` (`n == 0` allows NULL).
///
/// # Safety
/// A non-NULL `p` must point to `n` valid `T`s, unaliased by writes for `'a`.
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
    // SAFETY: non-NULL, aligned, length in range; validity is the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// The mutable counterpart of [`slice`].
///
/// # Safety
/// A non-NULL `p` must point to `n` writable `T`s, unaliased for `'a`.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> FmiResult<&'a mut [T]> {
    if n == 0 {
        return Ok(&mut []);
    }
    // SAFETY: the same checks as `slice` (forwarded contract).
    unsafe { slice(p.cast_const(), n, what)? };
    // SAFETY: checked above; exclusivity is the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// Writes through an out-pointer after a NULL check.
///
/// # Safety
/// A non-NULL `p` must be valid for a write of `T`.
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
/// `s` is NULL or a live state of this FMU.
unsafe fn snapshot<'a>(s: fmi2FMUstate, fname: &str) -> FmiResult<&'a mut Snapshot> {
    if s.is_null() {
        return Err(Refused(format!("{fname}: FMUstate is NULL")));
    }
    // SAFETY: a live Box<Snapshot> (contract).
    Ok(unsafe { &mut *s.cast::<Snapshot>() })
}

/// Stores `snap` in `*out` (new allocation when `*out` is NULL, else overwritten).
///
/// # Safety
/// `out` NULL or valid for read/write; `*out` NULL or a live state of this FMU.
unsafe fn store_state(out: *mut fmi2FMUstate, snap: Snapshot, fname: &str) -> FmiResult {
    if out.is_null() {
        return Err(Refused(format!("{fname}: the FMUstate pointer is NULL")));
    }
    // SAFETY: non-NULL and valid (contract).
    let cur = unsafe { *out };
    if cur.is_null() {
        // SAFETY: as above.
        unsafe { *out = Box::into_raw(Box::new(snap)).cast() };
    } else {
        // SAFETY: `cur` is a live Box<Snapshot> (contract).
        unsafe { *cur.cast::<Snapshot>() = snap };
    }
    Ok(())
}

/// Borrowed C string → &str.
///
/// # Safety
/// A non-NULL `s` must be NUL-terminated.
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
/// `c` from fmi2Instantiate; `categories` holds `n` C strings.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    n: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    // SAFETY: `categories` holds `n` C strings (contract), checked by the helpers.
    guard(c, "fmi2SetDebugLogging", |i| unsafe {
        let ptrs = slice(categories, n, "fmi2SetDebugLogging: categories")?;
        let names = ptrs
            .iter()
            .map(|&p| c_str(p, "fmi2SetDebugLogging: a category"))
            .collect::<FmiResult<Vec<_>>>()?;
        i.set_debug_logging(loggingOn != 0, &names)
    })
}

/// # Safety
/// Strings NULL or NUL-terminated; `functions` NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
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
        instantiate(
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
unsafe fn instantiate(
    name: fmi2String,
    fmu_type: fmi2Type,
    guid: fmi2String,
    resources: fmi2String,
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
    let name_c: CString = if name.is_null() {
        c"?".into()
    } else {
        // SAFETY: non-NULL, NUL-terminated (contract).
        unsafe { CStr::from_ptr(name) }.into()
    };
    let fail = |msg: &str| {
        let m = CString::new(msg.replace('\0', " ")).unwrap_or_default();
        sink.log(&name_c, Status::Error, c"logStatusError", &m);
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
    if let Err(m) = Instance::check_instantiate(guid, fmu_type == fmi2CoSimulation) {
        return fail(&m);
    }
    let res = if resources.is_null() {
        Ok(Resources::none())
    } else {
        // SAFETY: non-NULL, NUL-terminated (contract).
        match unsafe { c_str(resources, "fmi2Instantiate: fmuResourceLocation") } {
            Ok(uri) => resource_dir(uri).and_then(|dir| Resources::load(&dir)),
            Err(Refused(m)) => Err(m),
        }
    };
    let res = match res {
        Ok(r) => r,
        Err(m) => return fail(&format!("fmi2Instantiate: {m}")),
    };
    let inst = Instance::new(&name_c, logging_on != 0, Box::new(sink), res);
    Box::into_raw(Box::new(inst)).cast()
}

/// # Safety
/// `c` NULL or from fmi2Instantiate and not freed yet.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    // SAFETY: a live Box<Instance> (contract), freed exactly once here.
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
        i.setup_experiment(startTime, (stopTimeDefined != 0).then_some(stopTime))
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
/// `vr` holds `n` value references, `value` room for `n` values.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: lengths per the FMI contract, checked by the helpers.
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
    // SAFETY: lengths per the FMI contract, checked by the helpers.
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
    // SAFETY: length per the FMI contract, checked by the helper.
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
    // SAFETY: length per the FMI contract, checked by the helper.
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
    // SAFETY: lengths per the FMI contract, checked by the helpers.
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
    // SAFETY: lengths per the FMI contract, checked by the helpers.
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
    // SAFETY: length per the FMI contract, checked by the helper.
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
    // SAFETY: length per the FMI contract, checked by the helper.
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
    // SAFETY: a live state (contract), NULL checked inside.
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
    guard(c, "fmi2FreeFMUstate", |_| {
        if state.is_null() {
            return Ok(());
        }
        // SAFETY: non-NULL and valid (contract).
        let s = unsafe { *state };
        if !s.is_null() {
            // SAFETY: a live Box<Snapshot> of this FMU (contract), freed once.
            drop(unsafe { Box::from_raw(s.cast::<Snapshot>()) });
            // SAFETY: as above.
            unsafe { *state = ptr::null_mut() };
        }
        Ok(())
    })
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
        i.check_state_call("fmi2SerializeFMUstate")?;
        let data = snapshot(state, "fmi2SerializeFMUstate")?.to_bytes();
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
    _u: *const fmi2ValueReference,
    _nu: usize,
    _k: *const fmi2ValueReference,
    _nk: usize,
    _dk: *const fmi2Real,
    _du: *mut fmi2Real,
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
            "canInterpolateInputs is false: a sampled law",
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
    _v: *mut fmi2Status,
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
    _v: *mut fmi2Integer,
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
    _v: *mut fmi2String,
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
        let inst = Instance::new(c"p", false, Box::new(Null), Resources::none());
        let c: fmi2Component = Box::into_raw(Box::new(inst)).cast();
        assert_eq!(guard(c, "test", |_| panic!("boom")), fmi2Error);
        assert_eq!(
            // SAFETY: `c` is the live box created above.
            unsafe { &*c.cast::<Instance>() }.state(),
            MachineState::Error
        );
        // SAFETY: `c` is live until freed at the end.
        unsafe {
            assert_eq!(fmi2EnterInitializationMode(c), fmi2Error);
            assert_eq!(fmi2Reset(c), fmi2OK);
            assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
            fmi2FreeInstance(c);
        }
    }

    #[test]
    fn null_component_and_null_slices_are_errors() {
        // SAFETY: NULL pointers are refused before any dereference.
        unsafe {
            assert_eq!(fmi2DoStep(ptr::null_mut(), 0.0, 0.01, 1), fmi2Error);
            fmi2FreeInstance(ptr::null_mut());
            assert!(slice::<f64>(ptr::null(), 3, "x").is_err());
            assert!(slice::<f64>(ptr::null(), 0, "x").unwrap().is_empty());
        }
    }
}
