//! The raw FMI 2.0 C ABI: types, the callback struct, and the table of
//! function pointers resolved from a loaded FMU binary.
//!
//! Nothing here is safe to call directly; `instance.rs` wraps every call and
//! turns its `fmi2Status` into a `Result` (once, at this boundary).

use std::os::raw::{c_char, c_int, c_void};

use libloading::Library;

use crate::error::Error;

// The FMI 2.0 C types and constants, named as the importer names them: the
// one definition is rsddpg-fmi2's (`fmi2TypesPlatform.h` written out).
pub use rsddpg_fmi2::ffi::{
    fmi2Boolean as Fmi2Boolean, fmi2Byte as Fmi2Byte, fmi2CoSimulation as FMI2_COSIMULATION,
    fmi2Component as Fmi2Component, fmi2ComponentEnvironment as Fmi2ComponentEnvironment,
    fmi2DoStepStatus as FMI2_DO_STEP_STATUS, fmi2FMUstate as Fmi2FmuState, fmi2False as FMI2_FALSE,
    fmi2Integer as Fmi2Integer, fmi2LastSuccessfulTime as FMI2_LAST_SUCCESSFUL_TIME,
    fmi2PendingStatus as FMI2_PENDING_STATUS, fmi2Real as Fmi2Real, fmi2Status as Fmi2StatusRaw,
    fmi2String as Fmi2String, fmi2Terminated as FMI2_TERMINATED, fmi2True as FMI2_TRUE,
    fmi2ValueReference as Fmi2ValueReference,
};

/// The variadic logger, as the FMU sees it. Defined in C (csrc/logger_shim.c).
pub type Fmi2CallbackLogger = unsafe extern "C" fn(
    Fmi2ComponentEnvironment,
    Fmi2String,
    Fmi2StatusRaw,
    Fmi2String,
    Fmi2String,
    ...
);

/// `fmi2CallbackFunctions`; must stay at a fixed address for the lifetime
/// of the instance (the FMU may keep the pointer).
#[repr(C)]
pub struct Fmi2CallbackFunctions {
    pub logger: Option<Fmi2CallbackLogger>,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(Fmi2ComponentEnvironment, Fmi2StatusRaw)>,
    pub component_environment: Fmi2ComponentEnvironment,
}

extern "C" {
    /// The C shim's variadic logger (formats, then calls the Rust sink).
    pub fn rsddpg_harness_logger(
        env: Fmi2ComponentEnvironment,
        instance_name: Fmi2String,
        status: Fmi2StatusRaw,
        category: Fmi2String,
        message: Fmi2String,
        ...
    );
    pub fn rsddpg_harness_calloc(nobj: usize, size: usize) -> *mut c_void;
    pub fn rsddpg_harness_free(obj: *mut c_void);
    #[cfg(test)]
    pub fn rsddpg_harness_logger_selftest(env: Fmi2ComponentEnvironment);
}

type Status0 = unsafe extern "C" fn(Fmi2Component) -> Fmi2StatusRaw;
type GetFn<T> =
    unsafe extern "C" fn(Fmi2Component, *const Fmi2ValueReference, usize, *mut T) -> Fmi2StatusRaw;
type SetFn<T> = unsafe extern "C" fn(
    Fmi2Component,
    *const Fmi2ValueReference,
    usize,
    *const T,
) -> Fmi2StatusRaw;
type StatusFn<T> = unsafe extern "C" fn(Fmi2Component, c_int, *mut T) -> Fmi2StatusRaw;

/// Every function of the FMI 2.0 Co-Simulation API. The ones an importer
/// cannot work without are plain pointers (a missing one fails
/// [`Api::load`]); the capability-dependent ones are `Option`s, checked when
/// called.
#[allow(missing_docs)]
pub struct Api {
    pub get_types_platform: unsafe extern "C" fn() -> *const c_char,
    pub get_version: unsafe extern "C" fn() -> *const c_char,
    pub set_debug_logging:
        unsafe extern "C" fn(Fmi2Component, Fmi2Boolean, usize, *const Fmi2String) -> Fmi2StatusRaw,
    pub instantiate: unsafe extern "C" fn(
        Fmi2String,
        c_int,
        Fmi2String,
        Fmi2String,
        *const Fmi2CallbackFunctions,
        Fmi2Boolean,
        Fmi2Boolean,
    ) -> Fmi2Component,
    pub free_instance: unsafe extern "C" fn(Fmi2Component),
    pub setup_experiment: unsafe extern "C" fn(
        Fmi2Component,
        Fmi2Boolean,
        Fmi2Real,
        Fmi2Real,
        Fmi2Boolean,
        Fmi2Real,
    ) -> Fmi2StatusRaw,
    pub enter_initialization_mode: Status0,
    pub exit_initialization_mode: Status0,
    pub terminate: Status0,
    pub reset: Status0,
    pub get_real: GetFn<Fmi2Real>,
    pub get_integer: GetFn<Fmi2Integer>,
    pub get_boolean: GetFn<Fmi2Boolean>,
    pub get_string: GetFn<Fmi2String>,
    pub set_real: SetFn<Fmi2Real>,
    pub set_integer: SetFn<Fmi2Integer>,
    pub set_boolean: SetFn<Fmi2Boolean>,
    pub set_string: SetFn<Fmi2String>,
    pub do_step:
        unsafe extern "C" fn(Fmi2Component, Fmi2Real, Fmi2Real, Fmi2Boolean) -> Fmi2StatusRaw,
    // Optional (capability flags in the model description).
    pub get_fmu_state:
        Option<unsafe extern "C" fn(Fmi2Component, *mut Fmi2FmuState) -> Fmi2StatusRaw>,
    pub set_fmu_state: Option<unsafe extern "C" fn(Fmi2Component, Fmi2FmuState) -> Fmi2StatusRaw>,
    pub free_fmu_state:
        Option<unsafe extern "C" fn(Fmi2Component, *mut Fmi2FmuState) -> Fmi2StatusRaw>,
    pub serialized_fmu_state_size:
        Option<unsafe extern "C" fn(Fmi2Component, Fmi2FmuState, *mut usize) -> Fmi2StatusRaw>,
    pub serialize_fmu_state: Option<
        unsafe extern "C" fn(Fmi2Component, Fmi2FmuState, *mut Fmi2Byte, usize) -> Fmi2StatusRaw,
    >,
    pub deserialize_fmu_state: Option<
        unsafe extern "C" fn(
            Fmi2Component,
            *const Fmi2Byte,
            usize,
            *mut Fmi2FmuState,
        ) -> Fmi2StatusRaw,
    >,
    pub get_directional_derivative: Option<
        unsafe extern "C" fn(
            Fmi2Component,
            *const Fmi2ValueReference,
            usize,
            *const Fmi2ValueReference,
            usize,
            *const Fmi2Real,
            *mut Fmi2Real,
        ) -> Fmi2StatusRaw,
    >,
    pub set_real_input_derivatives: Option<
        unsafe extern "C" fn(
            Fmi2Component,
            *const Fmi2ValueReference,
            usize,
            *const Fmi2Integer,
            *const Fmi2Real,
        ) -> Fmi2StatusRaw,
    >,
    pub get_real_output_derivatives: Option<
        unsafe extern "C" fn(
            Fmi2Component,
            *const Fmi2ValueReference,
            usize,
            *const Fmi2Integer,
            *mut Fmi2Real,
        ) -> Fmi2StatusRaw,
    >,
    pub cancel_step: Option<Status0>,
    pub get_status: Option<StatusFn<Fmi2StatusRaw>>,
    pub get_real_status: Option<StatusFn<Fmi2Real>>,
    // FMI 2.0 defines no status kind for it; resolved for completeness.
    #[allow(dead_code)]
    pub get_integer_status: Option<StatusFn<Fmi2Integer>>,
    pub get_boolean_status: Option<StatusFn<Fmi2Boolean>>,
    pub get_string_status: Option<StatusFn<Fmi2String>>,
}

impl Api {
    /// Resolves the functions from `lib` (loaded from `path`, for errors).
    ///
    /// # Safety
    /// `lib` must be an FMI 2.0 binary: each symbol found is trusted to have
    /// the standard's signature. The returned pointers are valid only while
    /// `lib` stays loaded (the caller keeps both together).
    pub unsafe fn load(lib: &Library, path: &std::path::Path) -> Result<Self, Error> {
        macro_rules! req {
            ($name:literal) => {{
                // SAFETY: the symbol is an FMI 2.0 function with this signature
                // (caller's contract); the pointer is copied out and kept
                // alongside the library.
                match unsafe { lib.get::<_>(concat!($name, "\0").as_bytes()) } {
                    Ok(sym) => *sym,
                    Err(_) => {
                        return Err(Error::MissingSymbol {
                            path: path.to_path_buf(),
                            symbol: $name.to_string(),
                        })
                    }
                }
            }};
        }
        macro_rules! opt {
            ($name:literal) => {{
                // SAFETY: as in `req!`.
                unsafe { lib.get::<_>(concat!($name, "\0").as_bytes()) }
                    .ok()
                    .map(|sym| *sym)
            }};
        }
        Ok(Api {
            get_types_platform: req!("fmi2GetTypesPlatform"),
            get_version: req!("fmi2GetVersion"),
            set_debug_logging: req!("fmi2SetDebugLogging"),
            instantiate: req!("fmi2Instantiate"),
            free_instance: req!("fmi2FreeInstance"),
            setup_experiment: req!("fmi2SetupExperiment"),
            enter_initialization_mode: req!("fmi2EnterInitializationMode"),
            exit_initialization_mode: req!("fmi2ExitInitializationMode"),
            terminate: req!("fmi2Terminate"),
            reset: req!("fmi2Reset"),
            get_real: req!("fmi2GetReal"),
            get_integer: req!("fmi2GetInteger"),
            get_boolean: req!("fmi2GetBoolean"),
            get_string: req!("fmi2GetString"),
            set_real: req!("fmi2SetReal"),
            set_integer: req!("fmi2SetInteger"),
            set_boolean: req!("fmi2SetBoolean"),
            set_string: req!("fmi2SetString"),
            do_step: req!("fmi2DoStep"),
            get_fmu_state: opt!("fmi2GetFMUstate"),
            set_fmu_state: opt!("fmi2SetFMUstate"),
            free_fmu_state: opt!("fmi2FreeFMUstate"),
            serialized_fmu_state_size: opt!("fmi2SerializedFMUstateSize"),
            serialize_fmu_state: opt!("fmi2SerializeFMUstate"),
            deserialize_fmu_state: opt!("fmi2DeSerializeFMUstate"),
            get_directional_derivative: opt!("fmi2GetDirectionalDerivative"),
            set_real_input_derivatives: opt!("fmi2SetRealInputDerivatives"),
            get_real_output_derivatives: opt!("fmi2GetRealOutputDerivatives"),
            cancel_step: opt!("fmi2CancelStep"),
            get_status: opt!("fmi2GetStatus"),
            get_real_status: opt!("fmi2GetRealStatus"),
            get_integer_status: opt!("fmi2GetIntegerStatus"),
            get_boolean_status: opt!("fmi2GetBooleanStatus"),
            get_string_status: opt!("fmi2GetStringStatus"),
        })
    }
}
