//! An opened FMU: the extracted archive, its model description and the loaded
//! binary with its resolved fmi2* or fmi3* functions.
//!
//! [`Fmu`] is a cheap, clonable, thread-safe handle (`Arc` inside): every
//! [`Instance`](crate::Instance) keeps one, so the library stays loaded and the
//! extracted files stay on disk until the last instance is gone. The
//! temporary directory is removed when the last handle drops.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::error::{Error, Result};
use crate::ffi::Api;
use crate::ffi3::Api3;
use crate::instance::InstanceOptions;
use crate::model_description::ModelDescription;

/// The binaries/ folder of this platform (FMI 2.0 §2.3).
pub const PLATFORM: &str = if cfg!(all(target_os = "linux", target_pointer_width = "64")) {
    "linux64"
} else if cfg!(all(target_os = "linux", target_pointer_width = "32")) {
    "linux32"
} else if cfg!(all(target_os = "macos", target_pointer_width = "64")) {
    "darwin64"
} else if cfg!(all(target_os = "windows", target_pointer_width = "64")) {
    "win64"
} else {
    "win32"
};

/// The binaries/ folder of this platform for FMI 3.0 (its platform tuple,
/// FMI 3.0 §2.5.1.1).
pub const PLATFORM3: &str = if cfg!(all(target_os = "linux", target_arch = "x86_64")) {
    "x86_64-linux"
} else if cfg!(all(target_os = "linux", target_arch = "aarch64")) {
    "aarch64-linux"
} else if cfg!(all(target_os = "macos", target_arch = "aarch64")) {
    "aarch64-darwin"
} else if cfg!(target_os = "macos") {
    "x86_64-darwin"
} else if cfg!(target_pointer_width = "64") {
    "x86_64-windows"
} else {
    "x86-windows"
};

/// The shared-library extension of this platform.
pub const LIB_EXT: &str = if cfg!(target_os = "windows") {
    "dll"
} else if cfg!(target_os = "macos") {
    "dylib"
} else {
    "so"
};

/// The resolved functions of the FMU's ABI.
pub(crate) enum Binding {
    V2(Api),
    V3(Api3),
}

pub(crate) struct FmuInner {
    pub(crate) api: Binding,
    // Declared before `_dir`: fields drop in order, so the library is unloaded
    // before the extracted files are removed.
    _lib: libloading::Library,
    pub(crate) md: ModelDescription,
    pub(crate) source: PathBuf,
    pub(crate) library_path: PathBuf,
    pub(crate) resource_uri: String,
    pub(crate) extracted: PathBuf,
    _dir: tempfile::TempDir,
}

impl FmuInner {
    /// The FMI 2.0 functions. Only a 2.0 instance calls this, and one is
    /// made only for a 2.0 FMU ([`crate::Instance::with_options`]).
    pub(crate) fn api2(&self) -> &Api {
        match &self.api {
            Binding::V2(a) => a,
            Binding::V3(_) => unreachable!("an FMI 2.0 call on an FMI 3.0 FMU"),
        }
    }

    /// The FMI 3.0 functions (as [`FmuInner::api2`], for 3.0).
    pub(crate) fn api3(&self) -> &Api3 {
        match &self.api {
            Binding::V3(a) => a,
            Binding::V2(_) => unreachable!("an FMI 3.0 call on an FMI 2.0 FMU"),
        }
    }
}

/// A loaded FMI 2.0 or 3.0 Co-Simulation FMU.
#[derive(Clone)]
pub struct Fmu {
    pub(crate) inner: Arc<FmuInner>,
    /// What [`Instance::new`](crate::Instance::new) instantiates with.
    options: InstanceOptions,
}

impl std::fmt::Debug for Fmu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Fmu")
            .field("source", &self.inner.source)
            .field("model_name", &self.inner.md.model_name)
            .field("guid", &self.inner.md.guid)
            .finish()
    }
}

// SAFETY: the API table holds plain function pointers into the library, which
// `Fmu` keeps loaded; FMI 2.0 functions that take no component
// (GetTypesPlatform, GetVersion, Instantiate) may be called from any thread,
// and per-component calls go through `Instance`, which is not `Sync`.
unsafe impl Send for FmuInner {}
// SAFETY: as above; nothing in FmuInner is mutated after `open`.
unsafe impl Sync for FmuInner {}

impl Fmu {
    /// Opens a .fmu: extracts it into a fresh temporary directory, parses
    /// modelDescription.xml, loads `binaries/<platform>/<modelIdentifier>.<ext>`
    /// (the platform is [`PLATFORM`] for FMI 2.0, [`PLATFORM3`] for 3.0) and
    /// resolves the FMI 2.0 or 3.0 functions.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        crate::breadcrumb::fmu(|| path.display().to_string());
        let file = std::fs::File::open(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut archive = zip::ZipArchive::new(file).map_err(|e| Error::NotAZip {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;

        // The model description first: nothing is extracted for an FMU that
        // cannot be used.
        let xml = {
            let mut entry =
                archive
                    .by_name("modelDescription.xml")
                    .map_err(|_| Error::NoModelDescription {
                        path: path.to_path_buf(),
                    })?;
            let mut bytes = Vec::new();
            entry.read_to_end(&mut bytes).map_err(|e| Error::NotAZip {
                path: path.to_path_buf(),
                message: format!("modelDescription.xml: {e}"),
            })?;
            String::from_utf8(bytes).map_err(|_| Error::MalformedXml {
                path: path.to_path_buf(),
                message: "modelDescription.xml is not UTF-8".into(),
            })?
        };
        let md = ModelDescription::parse(&xml, path)?;

        let platform = if md.is_fmi3() { PLATFORM3 } else { PLATFORM };
        let expected = format!(
            "binaries/{platform}/{}.{LIB_EXT}",
            md.co_simulation.model_identifier
        );
        if archive.by_name(&expected).is_err() {
            return Err(Error::MissingBinary {
                fmu: path.to_path_buf(),
                platform: platform.into(),
                expected,
            });
        }

        let dir = tempfile::Builder::new()
            .prefix("rsddpg-fmu-")
            .tempdir()
            .map_err(|source| Error::Io {
                path: std::env::temp_dir(),
                source,
            })?;
        // `extract` rejects entries that would escape the directory.
        archive.extract(dir.path()).map_err(|e| Error::NotAZip {
            path: path.to_path_buf(),
            message: format!("extracting: {e}"),
        })?;
        let extracted = dir.path().to_path_buf();
        let library_path = extracted.join(&expected);
        let resources = extracted.join("resources");
        let resource_uri = file_uri(&resources);

        let lib = load_library(&library_path)?;
        let api = if md.is_fmi3() {
            // SAFETY: an FMI 3.0 binary (its model description says so); the
            // pointers are kept together with `lib` in FmuInner.
            Binding::V3(unsafe { Api3::load(&lib, &library_path) }?)
        } else {
            // SAFETY: as above, for FMI 2.0.
            Binding::V2(unsafe { Api::load(&lib, &library_path) }?)
        };

        Ok(Fmu {
            inner: Arc::new(FmuInner {
                api,
                _lib: lib,
                md,
                source: path.to_path_buf(),
                library_path,
                resource_uri,
                extracted,
                _dir: dir,
            }),
            options: InstanceOptions::default(),
        })
    }

    /// This handle with `options` for every [`Instance::new`](crate::Instance::new)
    /// made from it (and so every [`FmuEnv`](crate::FmuEnv) and
    /// [`simulate`](crate::simulate()) run): e.g. a command-line tool turns on
    /// `echo_log` once, where it opens the FMU.
    pub fn with_instance_options(mut self, options: InstanceOptions) -> Self {
        self.options = options;
        self
    }

    /// The options [`Instance::new`](crate::Instance::new) uses.
    pub fn instance_options(&self) -> InstanceOptions {
        self.options
    }

    /// The parsed model description.
    pub fn model_description(&self) -> &ModelDescription {
        &self.inner.md
    }

    /// The .fmu this was opened from.
    pub fn source(&self) -> &Path {
        &self.inner.source
    }

    /// The directory the archive was extracted to (removed when the last
    /// handle and instance are dropped).
    pub fn extracted_dir(&self) -> &Path {
        &self.inner.extracted
    }

    /// The loaded shared library's path.
    pub fn library_path(&self) -> &Path {
        &self.inner.library_path
    }

    /// The file:// URI of the resources folder, as passed to fmi2Instantiate.
    pub fn resource_uri(&self) -> &str {
        &self.inner.resource_uri
    }

    /// fmi2GetTypesPlatform() ("default" for a standard FMU); FMI 3.0 has
    /// none: "default".
    pub fn types_platform(&self) -> String {
        match &self.inner.api {
            // SAFETY: takes no arguments; returns a static string or NULL.
            Binding::V2(a) => cstr_or_empty(unsafe { (a.get_types_platform)() }),
            Binding::V3(_) => "default".into(),
        }
    }

    /// fmi2GetVersion() ("2.0") or fmi3GetVersion() ("3.0").
    pub fn version(&self) -> String {
        // SAFETY: takes no arguments; returns a static string or NULL.
        cstr_or_empty(unsafe {
            match &self.inner.api {
                Binding::V2(a) => (a.get_version)(),
                Binding::V3(a) => (a.get_version)(),
            }
        })
    }
}

fn cstr_or_empty(p: *const std::os::raw::c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        // SAFETY: non-null, NUL-terminated static string from the FMU.
        unsafe { std::ffi::CStr::from_ptr(p) }
            .to_string_lossy()
            .into_owned()
    }
}

#[cfg(unix)]
fn load_library(path: &Path) -> Result<libloading::Library> {
    use libloading::os::unix::{Library, RTLD_LOCAL, RTLD_NOW};
    // SAFETY: loading runs the library's initialisers; an FMU binary is
    // trusted code by the nature of FMI. RTLD_NOW reports unresolved
    // dependencies here rather than at the first call; RTLD_LOCAL keeps two
    // FMUs' symbols apart.
    unsafe { Library::open(Some(path), RTLD_NOW | RTLD_LOCAL) }
        .map(libloading::Library::from)
        .map_err(|e| {
            let mut message = e.to_string();
            if let Some(hint) = load_error_hint(&message) {
                message = format!("{message}; {hint}");
            }
            Error::LoadLibrary {
                path: path.to_path_buf(),
                message,
            }
        })
}

/// Loads a shared library into the process's global symbol scope and keeps
/// it loaded for the life of the process, for FMU binaries that expect
/// their host to provide symbols they do not link themselves.
///
/// pythonfmu's Linux binary (pythonfmu ≥ 0.6, by design) is such a binary:
/// it calls the CPython C API without a `DT_NEEDED` entry for libpython,
/// since a Python host (fmpy) has those symbols already. Any other host must
/// make them global before [`Fmu::open`], e.g. with the `libpython3.X.so` of
/// the interpreter that built the FMU (`sysconfig`: `LIBDIR`/`LDLIBRARY`);
/// without it the load fails with "undefined symbol: _Py_NoneStruct" (or
/// another `Py` symbol) and [`Error::LoadLibrary`] says what to preload.
/// (`LD_PRELOAD=…/libpython3.X.so` before the process starts does the same.)
///
/// Idempotent: loading the same library again only bumps the loader's
/// reference count. The library is never unloaded.
#[cfg(unix)]
pub fn preload_global(path: impl AsRef<Path>) -> Result<()> {
    use libloading::os::unix::{Library, RTLD_GLOBAL, RTLD_NOW};
    let path = path.as_ref();
    // SAFETY: loading runs the library's initialisers; the caller names a
    // library it trusts (as it trusts the FMU binary that needs it).
    let lib = unsafe { Library::open(Some(path), RTLD_NOW | RTLD_GLOBAL) }.map_err(|e| {
        Error::LoadLibrary {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    })?;
    python::remember(&lib);
    // Never unloaded: the FMU binaries resolved against it keep pointers in.
    std::mem::forget(lib);
    Ok(())
}

/// Gives the calling thread a CPython thread state that outlives each FMU
/// call, when a libpython was made global by [`preload_global`] and the
/// interpreter is running (an FMU instantiated it). pythonfmu wraps every
/// FMI call in `PyGILState_Ensure` / `PyGILState_Release`: on a thread with
/// no thread state of its own each call creates one and destroys it again
/// (an mmap, page faults and a munmap for its frame stack), which costs
/// more than the model's Python code (two thirds of a pythonfmu plant's
/// time was kernel time). With one kept per thread those calls only take
/// and release the GIL. Called by every instantiation and every step
/// ([`crate::Instance`]); once per thread, a thread-local flag after that;
/// a no-op without a preloaded libpython, before the interpreter starts, and
/// on a thread that holds the GIL already (a Python host's).
pub fn pin_python_thread() {
    #[cfg(unix)]
    python::pin();
}

#[cfg(unix)]
mod python {
    use std::cell::Cell;
    use std::os::raw::{c_int, c_void};
    use std::sync::OnceLock;

    /// The CPython entry points [`pin`] calls.
    struct Api {
        is_initialized: unsafe extern "C" fn() -> c_int,
        gil_check: unsafe extern "C" fn() -> c_int,
        ensure: unsafe extern "C" fn() -> c_int,
        save_thread: unsafe extern "C" fn() -> *mut c_void,
    }

    static API: OnceLock<Api> = OnceLock::new();

    thread_local! {
        static PINNED: Cell<bool> = const { Cell::new(false) };
    }

    /// Records `lib`'s entry points when it is a libpython (the library is
    /// never unloaded, so the pointers stay valid).
    pub(super) fn remember(lib: &libloading::os::unix::Library) {
        // SAFETY: the four are CPython's stable C API with these
        // signatures (PyGILState_STATE is a C enum, an int).
        let api = unsafe {
            (|| {
                Some(Api {
                    is_initialized: *lib.get(b"Py_IsInitialized\0").ok()?,
                    gil_check: *lib.get(b"PyGILState_Check\0").ok()?,
                    ensure: *lib.get(b"PyGILState_Ensure\0").ok()?,
                    save_thread: *lib.get(b"PyEval_SaveThread\0").ok()?,
                })
            })()
        };
        if let Some(api) = api {
            let _ = API.set(api);
        }
    }

    pub(super) fn pin() {
        if PINNED.get() {
            return;
        }
        let Some(api) = API.get() else { return };
        // SAFETY: Py_IsInitialized and PyGILState_Check may be called at
        // any time; Ensure then SaveThread on a running interpreter, from a
        // thread without the GIL, creates this thread's state, takes the
        // GIL and releases it, keeping the state (its gilstate counter
        // stays 1, so the FMU's Ensure / Release pairs never delete it).
        unsafe {
            if (api.is_initialized)() == 0 || (api.gil_check)() != 0 {
                return;
            }
            (api.ensure)();
            (api.save_thread)();
        }
        PINNED.set(true);
    }
}

/// Whether a loader's `message` is a missing CPython symbol: the binary
/// expects its host to provide the CPython C API (a pythonfmu FMU outside
/// a Python host; [`preload_global`] a libpython first).
pub fn needs_host_python(message: &str) -> bool {
    message
        .split("undefined symbol: ")
        .nth(1)
        .is_some_and(|s| s.starts_with("Py") || s.starts_with("_Py"))
}

/// What to do when the loader's `message` is a missing host symbol of a
/// known kind (CPython's: a pythonfmu FMU outside a Python host).
#[cfg(unix)]
fn load_error_hint(message: &str) -> Option<&'static str> {
    needs_host_python(message).then_some(
        "the binary expects its host to provide the CPython C API \
         (a pythonfmu FMU): load the libpython3.X.so of the Python that built \
         it into the global scope first (rsddpg_harness::fmu::preload_global, \
         or LD_PRELOAD)",
    )
}

#[cfg(not(unix))]
fn load_library(path: &Path) -> Result<libloading::Library> {
    // SAFETY: as above.
    unsafe { libloading::Library::new(path) }.map_err(|e| Error::LoadLibrary {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// A file:// URI for an absolute path (RFC 8089; percent-encodes what is not
/// unreserved or '/').
pub(crate) fn file_uri(path: &Path) -> String {
    let s = path.to_string_lossy();
    let mut out = String::from("file://");
    if !s.starts_with('/') {
        out.push('/');
    }
    for b in s.replace('\\', "/").bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'.' | b'_' | b'~' | b'/' | b':' => {
                out.push(b as char)
            }
            _ => out.push_str(&format!("%{b:02X}")),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn a_missing_cpython_symbol_says_what_to_preload() {
        let msg = "/tmp/x/binaries/linux64/M.so: undefined symbol: _Py_NoneStruct";
        assert!(load_error_hint(msg).unwrap().contains("libpython3.X.so"));
        assert!(load_error_hint("M.so: undefined symbol: PyFloat_AsDouble").is_some());
        assert_eq!(load_error_hint("M.so: undefined symbol: foo"), None);
        assert_eq!(load_error_hint("cannot open shared object file"), None);
    }

    #[cfg(unix)]
    #[test]
    fn preload_global_reports_a_missing_library() {
        let e = preload_global("/nonexistent/libnothing.so").unwrap_err();
        assert!(matches!(e, Error::LoadLibrary { .. }), "{e}");
    }

    #[test]
    fn file_uri_encodes_spaces() {
        assert_eq!(
            file_uri(Path::new("/tmp/a b/resources")),
            "file:///tmp/a%20b/resources"
        );
    }
}
