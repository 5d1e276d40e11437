//! The raw FMI 3.0 C ABI (the Co-Simulation subset the importer uses): the
//! types of `fmi3PlatformTypes.h`, the callback types and the table of
//! function pointers resolved from a loaded FMU binary.
//!
//! Written out from the standard's headers (fmi3FunctionTypes.h), as
//! `ffi.rs` is for 2.0. Nothing here is safe to call directly;
//! `instance/fmi3.rs` wraps every call and turns its `fmi3Status` into a
//! `Result`.

use std::os::raw::{c_char, c_int, c_void};

use libloading::Library;

use crate::error::Error;

/// `fmi3Instance`.
pub type Fmi3Instance = *mut c_void;
/// `fmi3InstanceEnvironment`.
pub type Fmi3InstanceEnvironment = *mut c_void;
/// `fmi3FMUState`.
pub type Fmi3FmuState = *mut c_void;
/// `fmi3ValueReference`.
pub type Vr = u32;
/// `fmi3Status` (an enum: OK, Warning, Discard, Error, Fatal).
pub type Fmi3Status = c_int;
/// `fmi3String`.
pub type Fmi3String = *const c_char;
/// `fmi3Binary`.
pub type Fmi3Binary = *const u8;

/// `fmi3LogMessageCallback`.
pub type Fmi3LogMessage =
    unsafe extern "C" fn(Fmi3InstanceEnvironment, Fmi3Status, Fmi3String, Fmi3String);

/// `fmi3IntermediateUpdateCallback` (never passed: the importer requests no
/// intermediate update).
pub type Fmi3IntermediateUpdate =
    unsafe extern "C" fn(Fmi3InstanceEnvironment, f64, bool, bool, bool, bool, *mut bool, *mut f64);

type Status0 = unsafe extern "C" fn(Fmi3Instance) -> Fmi3Status;
/// `fmi3Get<T>`: (instance, vrs, nvr, values, nValues).
pub type GetFn<T> =
    unsafe extern "C" fn(Fmi3Instance, *const Vr, usize, *mut T, usize) -> Fmi3Status;
/// `fmi3Set<T>`: (instance, vrs, nvr, values, nValues).
pub type SetFn<T> =
    unsafe extern "C" fn(Fmi3Instance, *const Vr, usize, *const T, usize) -> Fmi3Status;

/// The FMI 3.0 Co-Simulation functions the importer calls. The ones it
/// cannot work without are plain pointers (a missing one fails
/// [`Api3::load`]); the capability-dependent ones are `Option`s, checked
/// when called.
#[allow(missing_docs)]
pub struct Api3 {
    pub get_version: unsafe extern "C" fn() -> *const c_char,
    pub set_debug_logging:
        unsafe extern "C" fn(Fmi3Instance, bool, usize, *const Fmi3String) -> Fmi3Status,
    pub instantiate_co_simulation: unsafe extern "C" fn(
        Fmi3String,
        Fmi3String,
        Fmi3String,
        bool,
        bool,
        bool,
        bool,
        *const Vr,
        usize,
        Fmi3InstanceEnvironment,
        Option<Fmi3LogMessage>,
        Option<Fmi3IntermediateUpdate>,
    ) -> Fmi3Instance,
    pub free_instance: unsafe extern "C" fn(Fmi3Instance),
    pub enter_initialization_mode:
        unsafe extern "C" fn(Fmi3Instance, bool, f64, f64, bool, f64) -> Fmi3Status,
    pub exit_initialization_mode: Status0,
    pub terminate: Status0,
    pub reset: Status0,
    pub get_float32: GetFn<f32>,
    pub get_float64: GetFn<f64>,
    pub get_int8: GetFn<i8>,
    pub get_uint8: GetFn<u8>,
    pub get_int16: GetFn<i16>,
    pub get_uint16: GetFn<u16>,
    pub get_int32: GetFn<i32>,
    pub get_uint32: GetFn<u32>,
    pub get_int64: GetFn<i64>,
    pub get_uint64: GetFn<u64>,
    pub get_boolean: GetFn<bool>,
    pub get_string: GetFn<Fmi3String>,
    pub get_binary: unsafe extern "C" fn(
        Fmi3Instance,
        *const Vr,
        usize,
        *mut usize,
        *mut Fmi3Binary,
        usize,
    ) -> Fmi3Status,
    pub set_float32: SetFn<f32>,
    pub set_float64: SetFn<f64>,
    pub set_int8: SetFn<i8>,
    pub set_uint8: SetFn<u8>,
    pub set_int16: SetFn<i16>,
    pub set_uint16: SetFn<u16>,
    pub set_int32: SetFn<i32>,
    pub set_uint32: SetFn<u32>,
    pub set_int64: SetFn<i64>,
    pub set_uint64: SetFn<u64>,
    pub set_boolean: SetFn<bool>,
    pub set_string: SetFn<Fmi3String>,
    pub set_binary: unsafe extern "C" fn(
        Fmi3Instance,
        *const Vr,
        usize,
        *const usize,
        *const Fmi3Binary,
        usize,
    ) -> Fmi3Status,
    pub do_step: unsafe extern "C" fn(
        Fmi3Instance,
        f64,
        f64,
        bool,
        *mut bool,
        *mut bool,
        *mut bool,
        *mut f64,
    ) -> Fmi3Status,
    // Optional (capability flags in the model description).
    pub get_fmu_state: Option<unsafe extern "C" fn(Fmi3Instance, *mut Fmi3FmuState) -> Fmi3Status>,
    pub set_fmu_state: Option<unsafe extern "C" fn(Fmi3Instance, Fmi3FmuState) -> Fmi3Status>,
    pub free_fmu_state: Option<unsafe extern "C" fn(Fmi3Instance, *mut Fmi3FmuState) -> Fmi3Status>,
    pub serialized_fmu_state_size:
        Option<unsafe extern "C" fn(Fmi3Instance, Fmi3FmuState, *mut usize) -> Fmi3Status>,
    pub serialize_fmu_state:
        Option<unsafe extern "C" fn(Fmi3Instance, Fmi3FmuState, *mut u8, usize) -> Fmi3Status>,
    pub deserialize_fmu_state: Option<
        unsafe extern "C" fn(Fmi3Instance, *const u8, usize, *mut Fmi3FmuState) -> Fmi3Status,
    >,
    pub get_directional_derivative: Option<
        unsafe extern "C" fn(
            Fmi3Instance,
            *const Vr,
            usize,
            *const Vr,
            usize,
            *const f64,
            usize,
            *mut f64,
            usize,
        ) -> Fmi3Status,
    >,
}

impl Api3 {
    /// Resolves the functions from `lib` (loaded from `path`, for errors).
    ///
    /// # Safety
    /// `lib` must be an FMI 3.0 binary: each symbol found is trusted to have
    /// the standard's signature. The returned pointers are valid only while
    /// `lib` stays loaded (the caller keeps both together).
    pub unsafe fn load(lib: &Library, path: &std::path::Path) -> Result<Self, Error> {
        macro_rules! req {
            ($name:literal) => {{
                // SAFETY: the symbol is an FMI 3.0 function with this signature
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
        Ok(Api3 {
            get_version: req!("fmi3GetVersion"),
            set_debug_logging: req!("fmi3SetDebugLogging"),
            instantiate_co_simulation: req!("fmi3InstantiateCoSimulation"),
            free_instance: req!("fmi3FreeInstance"),
            enter_initialization_mode: req!("fmi3EnterInitializationMode"),
            exit_initialization_mode: req!("fmi3ExitInitializationMode"),
            terminate: req!("fmi3Terminate"),
            reset: req!("fmi3Reset"),
            get_float32: req!("fmi3GetFloat32"),
            get_float64: req!("fmi3GetFloat64"),
            get_int8: req!("fmi3GetInt8"),
            get_uint8: req!("fmi3GetUInt8"),
            get_int16: req!("fmi3GetInt16"),
            get_uint16: req!("fmi3GetUInt16"),
            get_int32: req!("fmi3GetInt32"),
            get_uint32: req!("fmi3GetUInt32"),
            get_int64: req!("fmi3GetInt64"),
            get_uint64: req!("fmi3GetUInt64"),
            get_boolean: req!("fmi3GetBoolean"),
            get_string: req!("fmi3GetString"),
            get_binary: req!("fmi3GetBinary"),
            set_float32: req!("fmi3SetFloat32"),
            set_float64: req!("fmi3SetFloat64"),
            set_int8: req!("fmi3SetInt8"),
            set_uint8: req!("fmi3SetUInt8"),
            set_int16: req!("fmi3SetInt16"),
            set_uint16: req!("fmi3SetUInt16"),
            set_int32: req!("fmi3SetInt32"),
            set_uint32: req!("fmi3SetUInt32"),
            set_int64: req!("fmi3SetInt64"),
            set_uint64: req!("fmi3SetUInt64"),
            set_boolean: req!("fmi3SetBoolean"),
            set_string: req!("fmi3SetString"),
            set_binary: req!("fmi3SetBinary"),
            do_step: req!("fmi3DoStep"),
            get_fmu_state: opt!("fmi3GetFMUState"),
            set_fmu_state: opt!("fmi3SetFMUState"),
            free_fmu_state: opt!("fmi3FreeFMUState"),
            serialized_fmu_state_size: opt!("fmi3SerializedFMUStateSize"),
            serialize_fmu_state: opt!("fmi3SerializeFMUState"),
            deserialize_fmu_state: opt!("fmi3DeserializeFMUState"),
            get_directional_derivative: opt!("fmi3GetDirectionalDerivative"),
        })
    }
}
