//! The importer's hot loop — fmi2SetReal of the inputs, fmi2DoStep,
//! fmi2GetReal of the outputs — allocates nothing inside the FMU (with
//! logging off), counted by a global allocator in this test binary,
//! in-process through the exported C functions.
//!
//! Regression: fmi2SetReal used to collect its values into a `Vec` (and the
//! checked variables into another) on every call.

use quadrotor_attitude::fmi2::*;
use quadrotor_attitude::variables::{guid, VarId};
use rsddpg_fixtures::{allocations, CountingAlloc};
use rsddpg_fmi2::test_support::Recorder;

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[test]
fn set_real_do_step_get_real_do_not_allocate() {
    step_loop_does_not_allocate(&[]);
}

/// The real loop too: the delay line is allocated at initialisation, the
/// noise is a hash.
#[test]
fn the_real_loop_steps_without_allocating() {
    step_loop_does_not_allocate(&[
        (VarId::ActuatorDeadTime, 0.0237),
        (VarId::ActuatorTimeConstant, 0.03),
        (VarId::SensorNoiseAngle, 0.0035),
        (VarId::SensorNoiseRate, 0.01),
    ]);
}

fn step_loop_does_not_allocate(sets: &[(VarId, f64)]) {
    let log = Recorder::new();
    // SAFETY: the plant's fmi2Instantiate; the instance is freed before the recorder.
    let c = unsafe { log.instantiate(fmi2Instantiate, "no-alloc", guid(), None, false) };
    assert!(!c.is_null());
    // SAFETY: a live instance, valid arguments (one vr and one value per set).
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
        for (id, v) in sets {
            assert_eq!(fmi2SetReal(c, &id.vr(), 1, v), fmi2OK);
        }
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
        VarId::PhiMeas.vr(),
        VarId::ThetaMeas.vr(),
        VarId::PsiMeas.vr(),
        VarId::PMeas.vr(),
        VarId::QMeas.vr(),
        VarId::RMeas.vr(),
    ];
    let mut y = [0.0f64; 12];
    let dt = 0.01;
    let ((), n) = allocations(|| {
        for k in 0..200u32 {
            let u = [0.3, -0.2, f64::from(k % 7) * 0.1];
            // SAFETY: a live instance; 3 references and 3 values, 12 and 12.
            unsafe {
                assert_eq!(fmi2SetReal(c, inputs.as_ptr(), 3, u.as_ptr()), fmi2OK);
                assert_eq!(fmi2DoStep(c, f64::from(k) * dt, dt, 1), fmi2OK);
                assert_eq!(fmi2GetReal(c, outputs.as_ptr(), 12, y.as_mut_ptr()), fmi2OK);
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
    assert!(log.lock().unwrap().is_empty(), "nothing to log");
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
