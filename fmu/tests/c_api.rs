//! The exported FMI 2.0 functions called in-process, as an importer would:
//! instantiation checks, the state machine, argument refusals (each gives
//! fmi2Error and leaves the instance usable), FMU state and serialisation
//! round trips, reset, two instances in two threads, and the logger ABI.

use std::ffi::{c_char, CStr, CString};
use std::ptr;

use quadrotor_attitude::fmi2::*;
use quadrotor_attitude::model::{Model, Params, NUM_OUTPUTS, OUTPUT_IDS};
use quadrotor_attitude::variables::{guid, VarId};
use rsddpg_fmi2::test_support::{Logged, Recorder, Stepper};

/// This FMU's functions that step and read it.
const STEPPER: Stepper = rsddpg_fmi2::stepper!();

/// An instance plus its log; freed on drop.
struct Fmu {
    c: fmi2Component,
    log: Recorder,
}

impl Fmu {
    fn new(logging_on: bool) -> Fmu {
        let log = Recorder::new();
        // SAFETY: the plant's fmi2Instantiate; the instance is freed in Drop
        // before the recorder.
        let c = unsafe { log.instantiate(fmi2Instantiate, "test", guid(), None, logging_on) };
        assert!(!c.is_null());
        Fmu { c, log }
    }

    fn initialized(sets: &[(VarId, f64)]) -> Fmu {
        let f = Fmu::new(false);
        // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
        f.ok(|c| unsafe { fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) });
        for &(id, v) in sets {
            f.set(id, v).unwrap();
        }
        // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
        f.ok(|c| unsafe { fmi2EnterInitializationMode(c) });
        // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
        f.ok(|c| unsafe { fmi2ExitInitializationMode(c) });
        f
    }

    fn call(&self, f: impl FnOnce(fmi2Component) -> fmi2Status) -> fmi2Status {
        f(self.c)
    }

    fn ok(&self, f: impl FnOnce(fmi2Component) -> fmi2Status) {
        let st = self.call(f);
        assert_eq!(st, fmi2OK, "log: {:?}", self.log.lock().unwrap().last());
    }

    /// Asserts fmi2Error and that an error message containing `needle` was logged.
    fn refused(&self, needle: &str, f: impl FnOnce(fmi2Component) -> fmi2Status) {
        let n = self.log.lock().unwrap().len();
        assert_eq!(
            self.call(f),
            fmi2Error,
            "expected a refusal mentioning {needle:?}"
        );
        let log = self.log.lock().unwrap();
        let Logged {
            status,
            category: cat,
            format: fmt,
            message: msg,
            ..
        } = log.get(n).cloned().expect("a message was logged");
        assert_eq!(
            (status, cat.as_str(), fmt.as_str()),
            (fmi2Error, "logStatusError", "%s")
        );
        assert!(msg.contains(needle), "message {msg:?} lacks {needle:?}");
    }

    fn set(&self, id: VarId, v: f64) -> Result<(), ()> {
        let vr = id.vr();
        // SAFETY: one value reference and one value.
        let st = unsafe { fmi2SetReal(self.c, &vr, 1, &v) };
        if st == fmi2OK {
            Ok(())
        } else {
            Err(())
        }
    }

    fn get(&self, id: VarId) -> f64 {
        let vr = id.vr();
        let mut v = f64::NAN;
        // SAFETY: one value reference and room for one value.
        assert_eq!(unsafe { fmi2GetReal(self.c, &vr, 1, &mut v) }, fmi2OK);
        v
    }

    fn outputs(&self) -> [f64; NUM_OUTPUTS] {
        // SAFETY: `self.c` came from fmi2Instantiate and is not yet freed.
        unsafe { STEPPER.reals(self.c, &OUTPUT_IDS.map(VarId::vr)) }
    }

    fn time(&self) -> f64 {
        // SAFETY: as in `outputs`.
        unsafe { STEPPER.time(self.c) }
    }

    fn step(&self, h: f64) -> fmi2Status {
        // SAFETY: as in `outputs`.
        unsafe { STEPPER.step(self.c, h) }
    }

    /// Runs `n` steps of 0.01 s with a varying command; returns all outputs.
    fn run(&self, n: usize) -> Vec<[f64; NUM_OUTPUTS]> {
        (0..n)
            .map(|k| {
                self.set(VarId::UX, (k as f64 * 0.1).sin()).unwrap();
                self.set(VarId::UZ, 0.3).unwrap();
                assert_eq!(self.step(0.01), fmi2OK);
                self.outputs()
            })
            .collect()
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        // SAFETY: `c` is live and freed once.
        unsafe { fmi2FreeInstance(self.c) };
    }
}

fn bits(v: &[[f64; NUM_OUTPUTS]]) -> Vec<[u64; NUM_OUTPUTS]> {
    v.iter().map(|r| r.map(f64::to_bits)).collect()
}

#[test]
fn platform_and_version() {
    // SAFETY: static strings.
    unsafe {
        assert_eq!(
            CStr::from_ptr(fmi2GetTypesPlatform()).to_str().unwrap(),
            "default"
        );
        assert_eq!(CStr::from_ptr(fmi2GetVersion()).to_str().unwrap(), "2.0");
    }
}

#[test]
fn instantiate_refuses_bad_arguments() {
    let log = Recorder::new();
    let cb = *log.callbacks();
    let name = CString::new("x").unwrap();
    let good = CString::new(guid()).unwrap();
    let bad = CString::new("{00000000-0000-0000-0000-000000000000}").unwrap();
    // SAFETY: valid or NULL arguments, as each case states.
    unsafe {
        assert!(fmi2Instantiate(
            name.as_ptr(),
            fmi2CoSimulation,
            bad.as_ptr(),
            ptr::null(),
            &cb,
            0,
            0
        )
        .is_null());
        assert!(log
            .lock()
            .unwrap()
            .last()
            .unwrap()
            .message
            .contains("GUID mismatch"));
        assert!(fmi2Instantiate(
            name.as_ptr(),
            fmi2ModelExchange,
            good.as_ptr(),
            ptr::null(),
            &cb,
            0,
            0
        )
        .is_null());
        assert!(log
            .lock()
            .unwrap()
            .last()
            .unwrap()
            .message
            .contains("Co-Simulation only"));
        assert!(fmi2Instantiate(
            ptr::null(),
            fmi2CoSimulation,
            good.as_ptr(),
            ptr::null(),
            &cb,
            0,
            0
        )
        .is_null());
        assert!(log
            .lock()
            .unwrap()
            .last()
            .unwrap()
            .message
            .contains("instanceName is NULL"));
        assert!(fmi2Instantiate(
            name.as_ptr(),
            fmi2CoSimulation,
            ptr::null(),
            ptr::null(),
            &cb,
            0,
            0
        )
        .is_null());
        assert!(fmi2Instantiate(
            name.as_ptr(),
            fmi2CoSimulation,
            good.as_ptr(),
            ptr::null(),
            ptr::null(),
            0,
            0
        )
        .is_null());
        let no_logger = fmi2CallbackFunctions { logger: None, ..cb };
        assert!(fmi2Instantiate(
            name.as_ptr(),
            fmi2CoSimulation,
            good.as_ptr(),
            ptr::null(),
            &no_logger,
            0,
            0
        )
        .is_null());
        // and the good call works
        let c = fmi2Instantiate(
            name.as_ptr(),
            fmi2CoSimulation,
            good.as_ptr(),
            ptr::null(),
            &cb,
            0,
            0,
        );
        assert!(!c.is_null());
        fmi2FreeInstance(c);
    }
    for l in log.lock().unwrap().iter() {
        assert_eq!(l.format, "%s");
    }
}

#[test]
fn wrong_state_calls_are_refused_and_the_instance_stays_usable() {
    let f = Fmu::new(false);
    let vr = VarId::Phi.vr();
    let mut v = 0.0;
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to one
    // live value (n = 1).
    f.refused("not allowed in state Instantiated", |c| unsafe {
        fmi2GetReal(c, &vr, 1, &mut v)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.refused("fmi2DoStep", |c| unsafe { fmi2DoStep(c, 0.0, 0.01, 1) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.refused("fmi2ExitInitializationMode", |c| unsafe {
        fmi2ExitInitializationMode(c)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.refused("fmi2Terminate", |c| unsafe { fmi2Terminate(c) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2EnterInitializationMode(c) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.refused("fmi2SetupExperiment", |c| unsafe {
        fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.refused("fmi2EnterInitializationMode", |c| unsafe {
        fmi2EnterInitializationMode(c)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.refused("fmi2DoStep", |c| unsafe { fmi2DoStep(c, 0.0, 0.01, 1) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2ExitInitializationMode(c) });
    assert_eq!(f.step(0.01), fmi2OK);
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2Terminate(c) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.refused("fmi2DoStep", |c| unsafe { fmi2DoStep(c, 0.01, 0.01, 1) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to one
    // live value (n = 1).
    f.refused("fmi2SetReal", |c| unsafe {
        fmi2SetReal(c, &VarId::UX.vr(), 1, &0.5)
    });
    // outputs can still be read after terminate
    assert!(f.get(VarId::P).is_finite());
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2Reset(c) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2EnterInitializationMode(c) });
}

#[test]
fn null_pointers_are_refused() {
    let f = Fmu::initialized(&[]);
    let vr = VarId::Phi.vr();
    let mut v = 0.0;
    let mut n = 0usize;
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; the NULL vr array is refused
    // first; the value pointer is live.
    f.refused("vr is NULL", |c| unsafe {
        fmi2GetReal(c, ptr::null(), 1, &mut v)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; the NULL value array is refused
    // first; the vr pointer is live.
    f.refused("value is NULL", |c| unsafe {
        fmi2GetReal(c, &vr, 1, ptr::null_mut())
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; the NULL value array is refused
    // first; the vr pointer is live.
    f.refused("value is NULL", |c| unsafe {
        fmi2SetReal(c, &vr, 1, ptr::null())
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; the NULL value array is refused
    // first; the vr pointer is live.
    f.refused("value is NULL", |c| unsafe {
        fmi2GetInteger(c, &VarId::DisturbanceMode.vr(), 1, ptr::null_mut())
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; the NULL out-pointer is refused
    // before any write.
    f.refused("FMUstate pointer is NULL", |c| unsafe {
        fmi2GetFMUstate(c, ptr::null_mut())
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; the NULL FMUstate is refused
    // before use.
    f.refused("FMUstate is NULL", |c| unsafe {
        fmi2SetFMUstate(c, ptr::null_mut())
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; the NULL FMUstate is refused
    // first; `n` is a live out-pointer.
    f.refused("FMUstate is NULL", |c| unsafe {
        fmi2SerializedFMUstateSize(c, ptr::null_mut(), &mut n)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; a live one-element array whose
    // NULL entry is refused before use.
    f.refused("category is NULL", |c| unsafe {
        fmi2SetDebugLogging(c, 1, 1, [ptr::null()].as_ptr())
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; the NULL out-pointer is refused
    // before any write.
    f.refused("value is NULL", |c| unsafe {
        fmi2GetRealStatus(c, fmi2LastSuccessfulTime, ptr::null_mut())
    });
    // zero-length calls accept NULL arrays
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; n = 0, so the NULL arrays are
    // never read.
    f.ok(|c| unsafe { fmi2GetReal(c, ptr::null(), 0, ptr::null_mut()) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; n = 0, so the NULL arrays are
    // never read.
    f.ok(|c| unsafe { fmi2SetReal(c, ptr::null(), 0, ptr::null()) });
    // FreeFMUstate of NULL is a no-op; NULL component is an error without a crash
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; freeing a NULL FMUstate is a
    // no-op.
    f.ok(|c| unsafe { fmi2FreeFMUstate(c, ptr::null_mut()) });
    // SAFETY: NULL component is handled first.
    unsafe {
        assert_eq!(fmi2GetReal(ptr::null_mut(), &vr, 1, &mut v), fmi2Error);
        assert_eq!(
            fmi2SetupExperiment(ptr::null_mut(), 0, 0.0, 0.0, 0, 0.0),
            fmi2Error
        );
    }
    assert_eq!(f.step(0.01), fmi2OK, "still usable");
}

#[test]
fn unknown_and_mistyped_value_references_are_refused() {
    let f = Fmu::initialized(&[]);
    let mut v = 0.0;
    let mut i = 0;
    let b = 0;
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to one
    // live value (n = 1).
    f.refused("unknown value reference 999", |c| unsafe {
        fmi2SetReal(c, &999, 1, &0.5)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to one
    // live value (n = 1).
    f.refused("unknown value reference 47", |c| unsafe {
        fmi2GetReal(c, &47, 1, &mut v)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to one
    // live value (n = 1).
    f.refused("is u_x of type Real, not Integer", |c| unsafe {
        fmi2GetInteger(c, &0, 1, &mut i)
    });
    f.refused(
        "is disturbance_mode of type Integer, not Real",
        // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to
        // one live value (n = 1).
        |c| unsafe { fmi2GetReal(c, &VarId::DisturbanceMode.vr(), 1, &mut v) },
    );
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to one
    // live value (n = 1).
    f.refused("no variables of this type", |c| unsafe {
        fmi2SetBoolean(c, &0, 1, &b)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to one
    // live value (n = 1).
    f.refused("output and cannot be set", |c| unsafe {
        fmi2SetReal(c, &VarId::Phi.vr(), 1, &0.5)
    });
    // all-or-nothing: a bad reference in a batch stores nothing
    let vrs = [VarId::UX.vr(), 999];
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value point to live arrays
    // of n = 2 elements.
    f.refused("unknown value reference 999", |c| unsafe {
        fmi2SetReal(c, vrs.as_ptr(), 2, [0.7, 0.7].as_ptr())
    });
    assert_eq!(f.get(VarId::UX), 0.0);
    assert_eq!(f.step(0.01), fmi2OK);
}

#[test]
fn non_finite_values_are_refused_and_not_stored() {
    let f = Fmu::initialized(&[]);
    f.set(VarId::UX, 0.25).unwrap();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        // SAFETY: one value reference, one value.
        f.refused("not finite", |c| unsafe {
            fmi2SetReal(c, &VarId::UX.vr(), 1, &bad)
        });
        // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to
        // one live value (n = 1).
        f.refused("not finite", |c| unsafe {
            fmi2SetReal(c, &VarId::DisturbanceStd.vr(), 1, &bad)
        });
    }
    assert_eq!(f.get(VarId::UX), 0.25);
    assert_eq!(f.get(VarId::DisturbanceStd), 0.1);
    assert_eq!(f.step(0.01), fmi2OK);
}

#[test]
fn parameter_rules() {
    let f = Fmu::new(false);
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2EnterInitializationMode(c) });
    // fixed parameters out of range are refused at ExitInitializationMode, naming the variable
    f.set(VarId::InternalStep, 0.5).unwrap();
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.refused("internal_step", |c| unsafe {
        fmi2ExitInitializationMode(c)
    });
    f.set(VarId::InternalStep, 0.0025).unwrap();
    f.set(VarId::Izz, -1.0).unwrap();
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.refused("Izz", |c| unsafe { fmi2ExitInitializationMode(c) });
    f.set(VarId::Izz, 0.013).unwrap();
    // tunable parameters are checked on every write
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to one
    // live value (n = 1).
    f.refused("disturbance_std", |c| unsafe {
        fmi2SetReal(c, &VarId::DisturbanceStd.vr(), 1, &-0.1)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to one
    // live value (n = 1).
    f.refused("disturbance_mode", |c| unsafe {
        fmi2SetInteger(c, &VarId::DisturbanceMode.vr(), 1, &3)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2ExitInitializationMode(c) });
    // after initialization: fixed refused, tunable and inputs accepted
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to one
    // live value (n = 1).
    f.refused("fixed parameter", |c| unsafe {
        fmi2SetReal(c, &VarId::Ixx.vr(), 1, &0.01)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to one
    // live value (n = 1).
    f.refused("fixed parameter", |c| unsafe {
        fmi2SetInteger(c, &VarId::DisturbanceSeed.vr(), 1, &4)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to one
    // live value (n = 1).
    f.ok(|c| unsafe { fmi2SetInteger(c, &VarId::DisturbanceMode.vr(), 1, &2) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to one
    // live value (n = 1).
    f.ok(|c| unsafe { fmi2SetReal(c, &VarId::PeriodicFrequency.vr(), 1, &2.0) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to one
    // live value (n = 1).
    f.refused("periodic_frequency", |c| unsafe {
        fmi2SetReal(c, &VarId::PeriodicFrequency.vr(), 1, &-2.0)
    });
    assert_eq!(f.get(VarId::Ixx), 7.5e-3);
    assert_eq!(f.get(VarId::PeriodicFrequency), 2.0);
    let mut mode = 0;
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; vr and value each point to one
    // live value (n = 1).
    f.ok(|c| unsafe { fmi2GetInteger(c, &VarId::DisturbanceMode.vr(), 1, &mut mode) });
    assert_eq!(mode, 2);
    assert_eq!(f.step(0.01), fmi2OK);
}

#[test]
fn step_size_and_communication_point_are_checked() {
    let f = Fmu::new(false);
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 0.05) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2EnterInitializationMode(c) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2ExitInitializationMode(c) });
    for h in [0.0, -0.01, f64::NAN, f64::INFINITY] {
        // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
        f.refused("communicationStepSize", |c| unsafe {
            fmi2DoStep(c, 0.0, h, 1)
        });
    }
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.refused("is not the FMU's time", |c| unsafe {
        fmi2DoStep(c, 0.5, 0.01, 1)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.refused("is not the FMU's time", |c| unsafe {
        fmi2DoStep(c, f64::NAN, 0.01, 1)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2DoStep(c, 0.0, 0.01, 1) });
    // importer float drift is tolerated
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2DoStep(c, 0.010000000000000002, 0.01, 1) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2DoStep(c, 0.019999999999999997, 0.03, 1) });
    // past the stop time (0.05)
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.refused("past the stop time", |c| unsafe {
        fmi2DoStep(c, 0.05, 0.01, 1)
    });
    assert!((f.time() - 0.05).abs() < 1e-15);
}

#[test]
fn fmu_state_save_restore_and_serialize_replay_bit_for_bit() {
    let f = Fmu::initialized(&[(VarId::Phi0, 0.4), (VarId::R0, 1.5)]);
    f.run(37);
    let mut s: fmi2FMUstate = ptr::null_mut();
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `&mut s` is a live out-pointer,
    // `s` NULL or a live state of this FMU.
    f.ok(|c| unsafe { fmi2GetFMUstate(c, &mut s) });
    assert!(!s.is_null());
    let a = f.run(60);
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `s` came from fmi2GetFMUstate on
    // it and is not yet freed.
    f.ok(|c| unsafe { fmi2SetFMUstate(c, s) });
    let b = f.run(60);
    assert_eq!(bits(&a), bits(&b));
    // overwrite in place (non-NULL *state)
    let s_before = s;
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `&mut s` is a live out-pointer,
    // `s` NULL or a live state of this FMU.
    f.ok(|c| unsafe { fmi2GetFMUstate(c, &mut s) });
    assert_eq!(s, s_before);

    // serialize → deserialize into a fresh state → replay
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `s` came from fmi2GetFMUstate on
    // it and is not yet freed.
    f.ok(|c| unsafe { fmi2SetFMUstate(c, s) });
    let mut size = 0usize;
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `s` is its live FMUstate; `size`
    // is a live out-pointer.
    f.ok(|c| unsafe { fmi2SerializedFMUstateSize(c, s, &mut size) });
    let mut bytes = vec![0 as c_char; size];
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `s` is its live FMUstate; `bytes`
    // holds `size` bytes, no fewer than passed.
    f.refused("smaller than", |c| unsafe {
        fmi2SerializeFMUstate(c, s, bytes.as_mut_ptr(), size - 1)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `s` is its live FMUstate; `bytes`
    // holds `size` bytes, no fewer than passed.
    f.ok(|c| unsafe { fmi2SerializeFMUstate(c, s, bytes.as_mut_ptr(), size) });
    let reference = f.run(60);
    let mut s2: fmi2FMUstate = ptr::null_mut();
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `bytes` holds at least the `size`
    // bytes passed; `s2` is a live out-pointer.
    f.ok(|c| unsafe { fmi2DeSerializeFMUstate(c, bytes.as_ptr(), size, &mut s2) });
    // restore into a *different* instance
    let g = Fmu::new(false);
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `s2` came from
    // fmi2DeSerializeFMUstate and is not yet freed.
    g.ok(|c| unsafe { fmi2SetFMUstate(c, s2) });
    assert_eq!(bits(&g.run(60)), bits(&reference));

    // foreign or corrupted bytes are refused
    let mut s3: fmi2FMUstate = ptr::null_mut();
    let mut corrupt = bytes.clone();
    corrupt[40] ^= 1;
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `corrupt` holds at least the
    // `size` bytes passed; `s3` is a live out-pointer.
    f.refused("checksum", |c| unsafe {
        fmi2DeSerializeFMUstate(c, corrupt.as_ptr(), size, &mut s3)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; the 200-byte temporary array
    // lives for the call; `s3` is a live out-pointer.
    f.refused("bad magic", |c| unsafe {
        fmi2DeSerializeFMUstate(c, [7 as c_char; 200].as_ptr(), 200, &mut s3)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `bytes` holds at least the `10`
    // bytes passed; `s3` is a live out-pointer.
    f.refused("too short", |c| unsafe {
        fmi2DeSerializeFMUstate(c, bytes.as_ptr(), 10, &mut s3)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `bytes` holds at least the
    // `size - 8` bytes passed; `s3` is a live out-pointer.
    f.refused("length mismatch", |c| unsafe {
        fmi2DeSerializeFMUstate(c, bytes.as_ptr(), size - 8, &mut s3)
    });
    assert!(s3.is_null());
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `s` is its live FMUstate, freed
    // once here (set to NULL).
    f.ok(|c| unsafe { fmi2FreeFMUstate(c, &mut s) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `s2` is its live FMUstate, freed
    // once here (set to NULL).
    f.ok(|c| unsafe { fmi2FreeFMUstate(c, &mut s2) });
    assert!(s.is_null() && s2.is_null());
    assert_eq!(f.step(0.01), fmi2OK);
}

#[test]
fn reset_replays_a_run() {
    let sets = [(VarId::Theta0, -0.3), (VarId::P0, 0.7), (VarId::Ixx, 0.009)];
    let f = Fmu::initialized(&sets);
    let a = f.run(100);
    // SAFETY: live instance.
    f.ok(|c| unsafe { fmi2Reset(c) });
    assert_eq!(f.get_after_reset_default(), 7.5e-3);
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) });
    for &(id, v) in &sets {
        f.set(id, v).unwrap();
    }
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2EnterInitializationMode(c) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2ExitInitializationMode(c) });
    assert_eq!(bits(&f.run(100)), bits(&a));
}

impl Fmu {
    /// Ixx read in initialization mode after a reset (then back to Instantiated).
    fn get_after_reset_default(&self) -> f64 {
        // SAFETY: live instance.
        self.ok(|c| unsafe { fmi2EnterInitializationMode(c) });
        let v = self.get(VarId::Ixx);
        // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
        self.ok(|c| unsafe { fmi2Reset(c) });
        v
    }
}

#[test]
fn fmu_equals_the_model_driven_directly() {
    let f = Fmu::initialized(&[(VarId::Psi0, 3.0), (VarId::Q0, -2.0)]);
    let mut m = Model::new(Params {
        psi0: 3.0,
        q0: -2.0,
        ..Params::default()
    })
    .unwrap();
    let y = f.run(300);
    for (k, row) in y.iter().enumerate() {
        m.set_u([(k as f64 * 0.1).sin(), 0.0, 0.3]).unwrap();
        m.do_step(0.01).unwrap();
        assert_eq!(
            row.map(f64::to_bits),
            m.outputs().map(f64::to_bits),
            "step {k}"
        );
    }
}

#[test]
fn two_instances_in_two_threads_are_independent_and_identical() {
    let run = |phi0: f64| {
        std::thread::spawn(move || {
            let f = Fmu::initialized(&[(VarId::Phi0, phi0), (VarId::Iyy, 0.008)]);
            bits(&f.run(500))
        })
    };
    let (a, b, c) = (run(0.1), run(0.1), run(0.2));
    let (a, b, c) = (a.join().unwrap(), b.join().unwrap(), c.join().unwrap());
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn logger_gets_env_format_and_categories() {
    let f = Fmu::new(true);
    {
        let log = f.log.lock().unwrap();
        assert_eq!(
            (
                log[0].status,
                log[0].category.as_str(),
                log[0].format.as_str(),
                log[0].message.as_str()
            ),
            (fmi2OK, "logEvents", "%s", "instantiated")
        );
    }
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.ok(|c| unsafe { fmi2EnterInitializationMode(c) });
    assert!(f
        .log
        .lock()
        .unwrap()
        .iter()
        .any(|e| e.category == "logCalls" && e.message == "fmi2EnterInitializationMode"));
    // all off: nothing more is logged, not even errors
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; nCategories = 0, so the NULL
    // array is never read.
    f.ok(|c| unsafe { fmi2SetDebugLogging(c, 0, 0, ptr::null()) });
    let n = f.log.lock().unwrap().len();
    assert_eq!(
        // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
        f.call(|c| unsafe { fmi2EnterInitializationMode(c) }),
        fmi2Error
    );
    assert_eq!(f.log.lock().unwrap().len(), n);
    // one category back on
    let cat = CString::new("logStatusError").unwrap();
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; a live one-element array holding
    // the NUL-terminated `cat`.
    f.ok(|c| unsafe { fmi2SetDebugLogging(c, 1, 1, [cat.as_ptr()].as_ptr()) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.refused("fmi2EnterInitializationMode", |c| unsafe {
        fmi2EnterInitializationMode(c)
    });
    let unknown = CString::new("logNonsense").unwrap();
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; a live one-element array holding
    // the NUL-terminated `unknown`.
    f.refused("unknown log category", |c| unsafe {
        fmi2SetDebugLogging(c, 1, 1, [unknown.as_ptr()].as_ptr())
    });
    // with loggingOn = false, errors are still explained, debug events are not
    let g = Fmu::new(false);
    assert!(g.log.lock().unwrap().is_empty());
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    g.refused("fmi2DoStep", |c| unsafe { fmi2DoStep(c, 0.0, 0.01, 1) });
    for e in f
        .log
        .lock()
        .unwrap()
        .iter()
        .chain(g.log.lock().unwrap().iter())
    {
        assert_eq!(e.format, "%s");
    }
}

#[test]
fn unsupported_functions_return_error_with_a_reason() {
    let f = Fmu::initialized(&[]);
    let mut st = 0;
    let mut i = 0;
    let mut b = 0;
    let mut s: fmi2String = ptr::null();
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; the call is refused (unsupported)
    // before any array is read.
    f.refused("providesDirectionalDerivative", |c| unsafe {
        fmi2GetDirectionalDerivative(
            c,
            ptr::null(),
            0,
            ptr::null(),
            0,
            ptr::null(),
            ptr::null_mut(),
        )
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; the call is refused (unsupported)
    // before any array is read.
    f.refused("canInterpolateInputs", |c| unsafe {
        fmi2SetRealInputDerivatives(c, ptr::null(), 0, ptr::null(), ptr::null())
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; the call is refused (unsupported)
    // before any array is read.
    f.refused("maxOutputDerivativeOrder", |c| unsafe {
        fmi2GetRealOutputDerivatives(c, ptr::null(), 0, ptr::null(), ptr::null_mut())
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.refused("not supported", |c| unsafe { fmi2CancelStep(c) });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `st` is a live local out-pointer.
    f.refused("not supported", |c| unsafe {
        fmi2GetStatus(c, fmi2DoStepStatus, &mut st)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `i` is a live local out-pointer.
    f.refused("not supported", |c| unsafe {
        fmi2GetIntegerStatus(c, fmi2DoStepStatus, &mut i)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `s` is a live local out-pointer.
    f.refused("not supported", |c| unsafe {
        fmi2GetStringStatus(c, fmi2PendingStatus, &mut s)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `b` is a live local out-pointer.
    f.refused("only fmi2Terminated", |c| unsafe {
        fmi2GetBooleanStatus(c, fmi2DoStepStatus, &mut b)
    });
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `b` is a live local out-pointer.
    f.ok(|c| unsafe { fmi2GetBooleanStatus(c, fmi2Terminated, &mut b) });
    assert_eq!(b, fmi2False);
    assert_eq!(f.step(0.01), fmi2OK);
}

// ----- the real loop: dead time, lag, sensor noise ---------------------------

/// The deployment scenario's plant, with a dead time off every grid.
fn real_loop_sets() -> Vec<(VarId, f64)> {
    vec![
        (VarId::Phi0, 0.4),
        (VarId::R0, 1.5),
        (VarId::ActuatorDeadTime, 0.0237),
        (VarId::ActuatorTimeConstant, 0.03),
        (VarId::SensorNoiseAngle, 0.2f64.to_radians()),
        (VarId::SensorNoiseRate, 0.01),
    ]
}

#[test]
fn real_loop_parameters_out_of_range_are_refused_at_exit_initialization_naming_them() {
    let cases = [
        (VarId::ActuatorDeadTime, -0.01),
        (VarId::ActuatorDeadTime, 0.51),
        (VarId::ActuatorTimeConstant, -0.03),
        (VarId::ActuatorTimeConstant, 1.5),
        (VarId::SensorNoiseAngle, -1e-3),
        (VarId::SensorNoiseAngle, 2.0),
        (VarId::SensorNoiseRate, -0.01),
        (VarId::SensorNoiseRate, 11.0),
        (VarId::SensorNoiseHold, 1e-5),
        (VarId::SensorNoiseHold, 0.0),
        (VarId::SensorNoiseHold, 2.0),
    ];
    for (id, bad) in cases {
        let f = Fmu::new(false);
        // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
        f.ok(|c| unsafe { fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) });
        // SAFETY: as above.
        f.ok(|c| unsafe { fmi2EnterInitializationMode(c) });
        f.set(id, bad).unwrap();
        // SAFETY: as above.
        f.refused(id.name(), |c| unsafe { fmi2ExitInitializationMode(c) });
        // the importer may correct the value and go on
        f.set(id, id.var().start.unwrap()).unwrap();
        // SAFETY: as above.
        f.ok(|c| unsafe { fmi2ExitInitializationMode(c) });
        assert_eq!(f.step(0.01), fmi2OK);
    }
    // non-finite values are refused when written
    let f = Fmu::new(false);
    for id in [VarId::ActuatorDeadTime, VarId::SensorNoiseRate] {
        for bad in [f64::NAN, f64::INFINITY] {
            // SAFETY: `c` came from fmi2Instantiate and is not yet freed; one vr, one value.
            f.refused("not finite", |c| unsafe {
                fmi2SetReal(c, &id.vr(), 1, &bad)
            });
        }
    }
    // fixed: refused after initialisation
    let f = Fmu::initialized(&[]);
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; one vr, one value.
    f.refused("fixed parameter", |c| unsafe {
        fmi2SetReal(c, &VarId::ActuatorDeadTime.vr(), 1, &0.01)
    });
    // SAFETY: as above.
    f.refused("fixed parameter", |c| unsafe {
        fmi2SetInteger(c, &VarId::SensorNoiseSeed.vr(), 1, &3)
    });
}

/// The delay line is sized at initialisation for steps of ≥ 1e-4 s on
/// average over one dead time; an importer stepping faster with a changing
/// command is refused (fmi2Error, logged, nothing changed), and may go on
/// with a repeated command (no new switch) or longer steps.
#[test]
fn a_step_that_would_overflow_the_delay_line_is_refused() {
    let f = Fmu::initialized(&[(VarId::ActuatorDeadTime, 0.001)]);
    let capacity = 12; // ceil(0.001 / 1e-4) + 2
    for k in 0..capacity {
        f.set(VarId::UX, 0.01 * k as f64 + 0.01).unwrap();
        assert_eq!(f.step(1e-6), fmi2OK, "step {k}");
    }
    let t = f.time();
    let before = f.outputs();
    f.set(VarId::UX, -0.5).unwrap();
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; no other pointers.
    f.refused("delay line is full", |c| unsafe {
        fmi2DoStep(c, t, 1e-6, 1)
    });
    assert_eq!(f.time(), t);
    assert_eq!(f.outputs().map(f64::to_bits), before.map(f64::to_bits));
    // a repeated command adds no entry
    f.set(VarId::UX, 0.01 * capacity as f64).unwrap();
    assert_eq!(f.step(0.002), fmi2OK);
    // past the dead time the line has drained
    f.set(VarId::UX, -0.5).unwrap();
    assert_eq!(f.step(0.01), fmi2OK);
}

#[test]
fn real_loop_fmu_equals_the_model_driven_directly() {
    let sets = real_loop_sets();
    let f = Fmu::initialized(&sets);
    let mut p = Params::default();
    for &(id, v) in &sets {
        p.set_real(id, v).unwrap();
    }
    let mut m = Model::new(p).unwrap();
    let y = f.run(300);
    for (k, row) in y.iter().enumerate() {
        m.set_u([(k as f64 * 0.1).sin(), 0.0, 0.3]).unwrap();
        m.do_step(0.01).unwrap();
        assert_eq!(
            row.map(f64::to_bits),
            m.outputs().map(f64::to_bits),
            "step {k}"
        );
    }
    // the loop's imperfections are there: noisy measurements, a lagging torque
    let last = y.last().unwrap();
    assert_ne!(last[0], last[9]);
    assert_ne!(last[6], 0.2 * (299.0f64 * 0.1).sin());
}

/// Mid-flight — commands pending in the delay line, the lag moving, noise
/// on — an FMU state saved, restored and serialised into another instance
/// continues bit for bit.
#[test]
fn real_loop_fmu_state_save_restore_and_serialize_continue_bit_for_bit() {
    let f = Fmu::initialized(&real_loop_sets());
    f.run(37);
    let mut s: fmi2FMUstate = ptr::null_mut();
    // SAFETY: `c` came from fmi2Instantiate and is not yet freed; `&mut s` is a live out-pointer.
    f.ok(|c| unsafe { fmi2GetFMUstate(c, &mut s) });
    let a = f.run(60);
    // SAFETY: `s` came from fmi2GetFMUstate on this instance and is not yet freed.
    f.ok(|c| unsafe { fmi2SetFMUstate(c, s) });
    assert_eq!(bits(&f.run(60)), bits(&a));

    // SAFETY: as above.
    f.ok(|c| unsafe { fmi2SetFMUstate(c, s) });
    let mut size = 0usize;
    // SAFETY: `s` is this instance's live FMUstate; `size` a live out-pointer.
    f.ok(|c| unsafe { fmi2SerializedFMUstateSize(c, s, &mut size) });
    let mut bytes = vec![0 as c_char; size];
    // SAFETY: `bytes` holds `size` bytes.
    f.ok(|c| unsafe { fmi2SerializeFMUstate(c, s, bytes.as_mut_ptr(), size) });
    // the ideal plant's state has no pending command: the delay line is in the bytes
    let ideal = Fmu::initialized(&[]);
    let mut si: fmi2FMUstate = ptr::null_mut();
    let mut size_ideal = 0usize;
    // SAFETY: live instance, live out-pointers.
    ideal.ok(|c| unsafe { fmi2GetFMUstate(c, &mut si) });
    // SAFETY: as above.
    ideal.ok(|c| unsafe { fmi2SerializedFMUstateSize(c, si, &mut size_ideal) });
    // two commands pending at t_k: those issued at t_{k-1} and t_{k-2} (T_d 0.0237, dt 0.01)
    assert_eq!(size, size_ideal + 2 * 32);
    // SAFETY: `si` is `ideal`'s live FMUstate, freed once.
    ideal.ok(|c| unsafe { fmi2FreeFMUstate(c, &mut si) });

    let reference = f.run(60);
    let g = Fmu::new(false);
    let mut s2: fmi2FMUstate = ptr::null_mut();
    // SAFETY: `bytes` holds `size` bytes; `s2` a live out-pointer.
    g.ok(|c| unsafe { fmi2DeSerializeFMUstate(c, bytes.as_ptr(), size, &mut s2) });
    // SAFETY: `s2` came from fmi2DeSerializeFMUstate on `g`.
    g.ok(|c| unsafe { fmi2SetFMUstate(c, s2) });
    assert_eq!(bits(&g.run(60)), bits(&reference));
    // SAFETY: live states, each freed once.
    f.ok(|c| unsafe { fmi2FreeFMUstate(c, &mut s) });
    // SAFETY: as above.
    g.ok(|c| unsafe { fmi2FreeFMUstate(c, &mut s2) });
}
