//! In-process C API test support (feature `test-support`, enabled by the
//! FMU crates' dev-dependencies): a logger that records every message the
//! FMU sends, and the `fmi2CallbackFunctions` that hand it to
//! `fmi2Instantiate`.
//!
//! Stable Rust cannot define a C-variadic function, so the logger is
//! declared with exactly the arguments the FMU passes:
//! `(env, name, status, category, "%s", message)`. On x86_64 System V a
//! variadic call with one pointer argument after the format puts every
//! argument in the same integer registers as this non-variadic signature
//! (the extra `%al` vector count is ignored by a non-variadic callee), so
//! the transmute in [`Recorder::new`] is sound for this ABI.

use std::ffi::{c_char, c_void, CStr, CString};
use std::ops::Deref;
use std::sync::Mutex;

use crate::ffi::{
    fmi2Boolean, fmi2CallbackFunctions, fmi2CoSimulation, fmi2Component, fmi2ComponentEnvironment,
    fmi2InstantiateTYPE, fmi2LastSuccessfulTime, fmi2OK, fmi2Real, fmi2Status, fmi2StatusKind,
    fmi2String, fmi2ValueReference,
};

#[cfg(not(all(target_arch = "x86_64", unix)))]
compile_error!("the test logger's ABI argument is made for x86_64 System V only");

/// One message the FMU logged.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Logged {
    /// The instance name it was logged under.
    pub name: String,
    /// The `fmi2Status` passed.
    pub status: i32,
    /// The log category.
    pub category: String,
    /// The printf format (the FMU always passes `"%s"`).
    pub format: String,
    /// The message (the format's one argument).
    pub message: String,
}

/// Everything logged so far, in order.
pub type Log = Mutex<Vec<Logged>>;

extern "C" fn recording_logger(
    env: *mut c_void,
    name: *const c_char,
    status: i32,
    category: *const c_char,
    fmt: *const c_char,
    msg: *const c_char,
) {
    // SAFETY: env is the &Log a Recorder passed as componentEnvironment (it
    // outlives every instance using it); the strings are NUL-terminated and
    // live for the call.
    unsafe {
        let log = &*(env as *const Log);
        let s = |p: *const c_char| CStr::from_ptr(p).to_string_lossy().into_owned();
        assert!(!name.is_null() && !category.is_null() && !fmt.is_null() && !msg.is_null());
        log.lock().unwrap().push(Logged {
            name: s(name),
            status,
            category: s(category),
            format: s(fmt),
            message: s(msg),
        });
    }
}

/// A recording log and the callbacks that point the FMU's logger at it.
/// Keep it alive as long as any instance created with [`Recorder::callbacks`].
/// Derefs to the [`Log`].
#[derive(Debug)]
pub struct Recorder {
    log: Box<Log>,
    callbacks: Box<fmi2CallbackFunctions>,
}

impl Default for Recorder {
    fn default() -> Self {
        Recorder::new()
    }
}

impl Recorder {
    /// An empty log and its callbacks (no allocator, no stepFinished).
    pub fn new() -> Self {
        type Fixed = extern "C" fn(
            *mut c_void,
            *const c_char,
            i32,
            *const c_char,
            *const c_char,
            *const c_char,
        );
        type Variadic = unsafe extern "C" fn(
            fmi2ComponentEnvironment,
            fmi2String,
            fmi2Status,
            fmi2String,
            fmi2String,
            ...
        );
        let log: Box<Log> = Box::default();
        // SAFETY: see the module docs: the same calling convention for the
        // calls the FMU makes.
        let logger = unsafe { std::mem::transmute::<Fixed, Variadic>(recording_logger as Fixed) };
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: Some(logger),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: &*log as *const Log as *mut c_void,
        });
        Recorder { log, callbacks }
    }

    /// The callbacks to pass to `fmi2Instantiate` (valid while `self` lives).
    pub fn callbacks(&self) -> &fmi2CallbackFunctions {
        &self.callbacks
    }

    /// Calls `instantiate` (an FMU's `fmi2Instantiate`) for Co-Simulation,
    /// not visible, with these callbacks; `resource_location` NULL when
    /// `None`. The instance (NULL if refused: the reason is in the log) must
    /// be freed before `self` is dropped.
    ///
    /// # Safety
    /// `instantiate` must be an FMI 2.0 `fmi2Instantiate`.
    pub unsafe fn instantiate(
        &self,
        instantiate: fmi2InstantiateTYPE,
        name: &str,
        guid: &str,
        resource_location: Option<&str>,
        logging_on: bool,
    ) -> fmi2Component {
        let name = CString::new(name).expect("no NUL in the instance name");
        let guid = CString::new(guid).expect("no NUL in the GUID");
        let uri = resource_location.map(|u| CString::new(u).expect("no NUL in the URI"));
        // SAFETY: valid C strings that outlive the call and callbacks that
        // outlive the instance (caller's contract); `instantiate` is an
        // fmi2Instantiate (contract).
        unsafe {
            instantiate(
                name.as_ptr(),
                fmi2CoSimulation,
                guid.as_ptr(),
                uri.as_ref().map_or(std::ptr::null(), |u| u.as_ptr()),
                self.callbacks(),
                0,
                i32::from(logging_on),
            )
        }
    }

    /// The messages logged so far, one a line.
    pub fn text(&self) -> String {
        let log = self.log.lock().unwrap();
        let lines: Vec<&str> = log.iter().map(|l| l.message.as_str()).collect();
        lines.join("\n")
    }
}

impl Deref for Recorder {
    type Target = Log;

    fn deref(&self) -> &Log {
        &self.log
    }
}

/// `fmi2GetReal`, as an FMU exports it.
pub type GetReal = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *mut fmi2Real,
) -> fmi2Status;
/// `fmi2GetRealStatus`, as an FMU exports it.
pub type GetRealStatus =
    unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Real) -> fmi2Status;
/// `fmi2DoStep`, as an FMU exports it.
pub type DoStep =
    unsafe extern "C" fn(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2Status;

/// The functions a test of a plant's C API steps and reads it with (its own
/// exported `fmi2GetReal`, `fmi2GetRealStatus` and `fmi2DoStep`).
#[derive(Clone, Copy)]
pub struct Stepper {
    /// `fmi2GetReal`.
    pub get_real: GetReal,
    /// `fmi2GetRealStatus`.
    pub get_real_status: GetRealStatus,
    /// `fmi2DoStep`.
    pub do_step: DoStep,
}

/// The [`Stepper`] of the `fmi2GetReal`, `fmi2GetRealStatus` and
/// `fmi2DoStep` in scope where it is invoked (a test's `use my_fmu::fmi2::*`).
#[macro_export]
macro_rules! stepper {
    () => {
        $crate::test_support::Stepper {
            get_real: fmi2GetReal,
            get_real_status: fmi2GetRealStatus,
            do_step: fmi2DoStep,
        }
    };
}

impl Stepper {
    /// The values of `vrs`; asserts fmi2OK.
    ///
    /// # Safety
    /// `c` is a live instance of the FMU whose functions these are.
    pub unsafe fn reals<const N: usize>(&self, c: fmi2Component, vrs: &[u32; N]) -> [f64; N] {
        let mut out = [f64::NAN; N];
        // SAFETY: the caller's live instance; arrays of N elements.
        let st = unsafe { (self.get_real)(c, vrs.as_ptr(), N, out.as_mut_ptr()) };
        assert_eq!(st, fmi2OK, "fmi2GetReal");
        out
    }

    /// `fmi2LastSuccessfulTime`; asserts fmi2OK.
    ///
    /// # Safety
    /// As [`Stepper::reals`].
    pub unsafe fn time(&self, c: fmi2Component) -> f64 {
        let mut t = f64::NAN;
        // SAFETY: the caller's live instance; a local out-pointer.
        let st = unsafe { (self.get_real_status)(c, fmi2LastSuccessfulTime, &mut t) };
        assert_eq!(st, fmi2OK, "fmi2GetRealStatus");
        t
    }

    /// One step of `h` from the last successful time.
    ///
    /// # Safety
    /// As [`Stepper::reals`].
    pub unsafe fn step(&self, c: fmi2Component, h: f64) -> fmi2Status {
        // SAFETY: the caller's live instance.
        unsafe {
            let t = self.time(c);
            (self.do_step)(c, t, h, 1)
        }
    }
}
