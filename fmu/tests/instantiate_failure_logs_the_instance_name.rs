//! Regression (#12): when fmi2Instantiate refuses (wrong GUID, wrong
//! fmuType), the message is logged under the instance name the importer
//! gave, not "?" (which is kept only for a NULL instanceName).

use std::ffi::CString;
use std::ptr;

use quadrotor_attitude::fmi2::*;
use quadrotor_attitude::variables::guid;
use rsddpg_fmi2::test_support::Recorder;

#[test]
fn instantiate_failure_logs_the_given_instance_name() {
    let log = Recorder::new();
    let cb = log.callbacks();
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
            cb,
            0,
            0,
        );
        assert!(c.is_null());
        let c = fmi2Instantiate(
            name.as_ptr(),
            fmi2ModelExchange,
            good.as_ptr(),
            ptr::null(),
            cb,
            0,
            0,
        );
        assert!(c.is_null());
        let c = fmi2Instantiate(
            name.as_ptr(),
            fmi2CoSimulation,
            ptr::null(),
            ptr::null(),
            cb,
            0,
            0,
        );
        assert!(c.is_null());
        let c = fmi2Instantiate(
            ptr::null(),
            fmi2CoSimulation,
            good.as_ptr(),
            ptr::null(),
            cb,
            0,
            0,
        );
        assert!(c.is_null());
    }
    let log = log.lock().unwrap();
    let names: Vec<&str> = log.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(names, ["plant-7", "plant-7", "plant-7", "?"], "{log:?}");
    assert!(log[0].message.contains("GUID"), "{log:?}");
}
