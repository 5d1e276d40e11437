//! The importer's hot loop — fmi2SetReal of the inputs, fmi2DoStep,
//! fmi2GetReal of the outputs — allocates nothing inside the FMU (with
//! logging off), counted by a global allocator in this test binary,
//! in-process through the exported C functions.
//!
//! Regression: fmi2SetReal used to collect its values into a `Vec` (and the
//! checked variables into another) on every call.

use std::ffi::{c_char, c_void, CString};
use std::ptr;

use quadrotor_attitude::fmi2::*;
use quadrotor_attitude::variables::{guid, VarId};
use rsddpg_fixtures::{allocations, CountingAlloc};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

/// A logger with the arguments the FMU passes (`env, name, status,
/// category, "%s", message`); see fmu/tests/c_api.rs for why this
/// non-variadic signature is sound on x86_64 System V. Counts calls.
extern "C" fn counting_logger(
    env: *mut c_void,
    _name: *const c_char,
    _status: i32,
    _category: *const c_char,
    _fmt: *const c_char,
    _msg: *const c_char,
) {
    // SAFETY: env is the &AtomicUsize passed as componentEnvironment.
    let n = unsafe { &*(env as *const std::sync::atomic::AtomicUsize) };
    n.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
}

#[cfg(not(all(target_arch = "x86_64", unix)))]
compile_error!("the test logger's ABI argument is made for x86_64 System V only");

#[test]
fn set_real_do_step_get_real_do_not_allocate() {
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
    let logged = Box::new(std::sync::atomic::AtomicUsize::new(0));
    // SAFETY: same calling convention for the calls the FMU makes (above).
    let logger = unsafe { std::mem::transmute::<Fixed, Variadic>(counting_logger as Fixed) };
    let cb = Box::new(fmi2CallbackFunctions {
        logger: Some(logger),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: &*logged as *const _ as *mut c_void,
    });
    let name = CString::new("no-alloc").unwrap();
    let g = CString::new(guid()).unwrap();
    // SAFETY: valid strings and callbacks that outlive the instance.
    let c = unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            fmi2CoSimulation,
            g.as_ptr(),
            ptr::null(),
            &*cb,
            0,
            0,
        )
    };
    assert!(!c.is_null());
    // SAFETY: a live instance, valid arguments.
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
    }
    let inputs = [VarId::UX.vr(), VarId::UY.vr(), VarId::UZ.vr()];
    let outputs = [
        VarId::Phi.vr(),
        VarId::Theta.vr(),
        VarId::Psi.vr(),
        VarId::P.vr(),
        VarId::Q.vr(),
        VarId::R.vr(),
    ];
    let mut y = [0.0f64; 6];
    let dt = 0.01;
    let ((), n) = allocations(|| {
        for k in 0..200u32 {
            let u = [0.3, -0.2, f64::from(k % 7) * 0.1];
            // SAFETY: a live instance; 3 references and 3 values, 6 and 6.
            unsafe {
                assert_eq!(fmi2SetReal(c, inputs.as_ptr(), 3, u.as_ptr()), fmi2OK);
                assert_eq!(fmi2DoStep(c, f64::from(k) * dt, dt, 1), fmi2OK);
                assert_eq!(fmi2GetReal(c, outputs.as_ptr(), 6, y.as_mut_ptr()), fmi2OK);
            }
        }
    });
    assert_eq!(n, 0, "the step loop allocated {n} times");
    assert!(y.iter().all(|v| v.is_finite()));
    // A tunable parameter written between steps: no allocation either.
    let vr = VarId::DisturbanceStd.vr();
    let ((), n) = allocations(|| {
        // SAFETY: a live instance; one reference and one value.
        unsafe { assert_eq!(fmi2SetReal(c, &vr, 1, &0.05), fmi2OK) };
    });
    assert_eq!(n, 0, "setting a tunable parameter allocated {n} times");
    assert_eq!(
        logged.load(std::sync::atomic::Ordering::Relaxed),
        0,
        "nothing to log"
    );
    // A refused write may allocate (it formats its message): the counter
    // works.
    let bad = f64::NAN;
    let ((), n) = allocations(|| {
        // SAFETY: a live instance; one reference and one value.
        unsafe { assert_eq!(fmi2SetReal(c, &inputs[0], 1, &bad), fmi2Error) };
    });
    assert!(n > 0, "the counting allocator counts");
    // SAFETY: freed once.
    unsafe { fmi2FreeInstance(c) };
}
