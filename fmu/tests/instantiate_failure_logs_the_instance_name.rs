//! Regression (#12): when fmi2Instantiate refuses (wrong GUID, wrong
//! fmuType), the message is logged under the instance name the importer
//! gave, not "?" (which is kept only for a NULL instanceName).

use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr;
use std::sync::Mutex;

use quadrotor_attitude::fmi2::*;
use quadrotor_attitude::variables::guid;

/// (instance name, message) of every call.
type Log = Mutex<Vec<(String, String)>>;

/// Declared with exactly the arguments the FMU passes (`env, name, status,
/// category, "%s", message`); sound on x86_64 System V, see c_api.rs.
extern "C" fn logger(
    env: *mut c_void,
    name: *const c_char,
    _status: i32,
    _category: *const c_char,
    _fmt: *const c_char,
    msg: *const c_char,
) {
    // SAFETY: env is the &Log passed as componentEnvironment; the strings
    // are NUL-terminated and live for the call.
    unsafe {
        let log = &*(env as *const Log);
        let s = |p: *const c_char| CStr::from_ptr(p).to_string_lossy().into_owned();
        log.lock().unwrap().push((s(name), s(msg)));
    }
}

#[cfg(not(all(target_arch = "x86_64", unix)))]
compile_error!("the test logger's ABI argument is made for x86_64 System V only");

fn callbacks(log: &Log) -> fmi2CallbackFunctions {
    type Fixed =
        extern "C" fn(*mut c_void, *const c_char, i32, *const c_char, *const c_char, *const c_char);
    type Variadic = unsafe extern "C" fn(
        fmi2ComponentEnvironment,
        fmi2String,
        fmi2Status,
        fmi2String,
        fmi2String,
        ...
    );
    // SAFETY: same calling convention for the calls the FMU makes.
    let logger = unsafe { std::mem::transmute::<Fixed, Variadic>(logger as Fixed) };
    fmi2CallbackFunctions {
        logger: Some(logger),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: log as *const Log as *mut c_void,
    }
}

#[test]
fn instantiate_failure_logs_the_given_instance_name() {
    let log: Box<Log> = Box::default();
    let cb = callbacks(&log);
    let name = CString::new("plant-7").unwrap();
    let good = CString::new(guid()).unwrap();
    let bad = CString::new("{00000000-0000-0000-0000-000000000000}").unwrap();
    // SAFETY: valid (or NULL, where the case says) arguments.
    unsafe {
        let c = fmi2Instantiate(
            name.as_ptr(),
            fmi2CoSimulation,
            bad.as_ptr(),
            ptr::null(),
            &cb,
            0,
            0,
        );
        assert!(c.is_null());
        let c = fmi2Instantiate(
            name.as_ptr(),
            fmi2ModelExchange,
            good.as_ptr(),
            ptr::null(),
            &cb,
            0,
            0,
        );
        assert!(c.is_null());
        let c = fmi2Instantiate(
            name.as_ptr(),
            fmi2CoSimulation,
            ptr::null(),
            ptr::null(),
            &cb,
            0,
            0,
        );
        assert!(c.is_null());
        let c = fmi2Instantiate(
            ptr::null(),
            fmi2CoSimulation,
            good.as_ptr(),
            ptr::null(),
            &cb,
            0,
            0,
        );
        assert!(c.is_null());
    }
    let log = log.lock().unwrap();
    let names: Vec<&str> = log.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["plant-7", "plant-7", "plant-7", "?"], "{log:?}");
    assert!(log[0].1.contains("GUID"), "{log:?}");
}
