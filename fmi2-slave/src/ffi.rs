//! The FMI 2.0 C types the `fmi2*` functions use (`fmi2TypesPlatform.h` /
//! `fmi2FunctionTypes.h`, written out here as Rust items). The FMU crates
//! re-export them from their `fmi2` module, so an in-process test or
//! importer names them as `my_fmu::fmi2::fmi2OK` and so on.

#![allow(non_camel_case_types, non_snake_case, non_upper_case_globals)]

use std::ffi::{c_char, c_int, c_uint, c_void};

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

/// FMI 2.0 `fmi2InstantiateTYPE`: the signature of `fmi2Instantiate`.
pub type fmi2InstantiateTYPE = unsafe extern "C" fn(
    fmi2String,
    fmi2Type,
    fmi2String,
    fmi2String,
    *const fmi2CallbackFunctions,
    fmi2Boolean,
    fmi2Boolean,
) -> fmi2Component;
