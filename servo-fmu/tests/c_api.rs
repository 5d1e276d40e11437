//! The exported FMI 2.0 functions called in-process, as an importer would:
//! instantiation checks, wrong-state calls, NULL pointers, unknown value
//! references, non-finite values, the fixed-parameter rule, parameter
//! checks at fmi2ExitInitializationMode (logged with the variable's name,
//! the instance stays usable), h / communication-point checks, FMU state
//! get/set and serialisation replaying bit for bit, reset, and the FMU
//! equal to the model driven directly.

use std::ptr;

use rsddpg_fmi2::test_support::{Recorder, Stepper};
use servo_motor::fmi2::*;
use servo_motor::model::{Model, Params, NUM_OUTPUTS, OUTPUT_IDS};
use servo_motor::variables::{guid, VarId};

/// This FMU's functions that step and read it.
const STEPPER: Stepper = rsddpg_fmi2::stepper!();

struct Fmu {
    c: fmi2Component,
    log: Recorder,
}

impl Fmu {
    fn new() -> Fmu {
        let log = Recorder::new();
        // SAFETY: the servo's fmi2Instantiate; freed in Drop before the recorder.
        let c = unsafe { log.instantiate(fmi2Instantiate, "servo", guid(), None, false) };
        assert!(!c.is_null(), "{}", log.text());
        Fmu { c, log }
    }

    fn set(&self, id: VarId, v: f64) -> fmi2Status {
        let vr = id.vr();
        // SAFETY: live instance, one value reference and one value.
        unsafe { fmi2SetReal(self.c, &vr, 1, &v) }
    }

    fn init(&self) -> fmi2Status {
        // SAFETY: live instance.
        unsafe {
            assert_eq!(fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
            assert_eq!(fmi2EnterInitializationMode(self.c), fmi2OK);
            fmi2ExitInitializationMode(self.c)
        }
    }

    fn outputs(&self) -> [f64; NUM_OUTPUTS] {
        // SAFETY: live instance.
        unsafe { STEPPER.reals(self.c, &OUTPUT_IDS.map(VarId::vr)) }
    }

    fn step(&self, h: f64) -> fmi2Status {
        // SAFETY: live instance.
        unsafe { STEPPER.step(self.c, h) }
    }

    /// `n` steps of 10 ms with a varying command and load; the outputs' bits.
    fn run(&self, n: usize) -> Vec<[u64; NUM_OUTPUTS]> {
        (0..n)
            .map(|k| {
                assert_eq!(self.set(VarId::U, (k as f64 * 0.05).sin()), fmi2OK);
                assert_eq!(self.set(VarId::TauLoad, 1e-3), fmi2OK);
                assert_eq!(self.step(0.01), fmi2OK);
                self.outputs().map(f64::to_bits)
            })
            .collect()
    }

    fn last_error(&self) -> String {
        let log = self.log.lock().unwrap();
        let l = log.last().expect("a message");
        assert_eq!(
            (l.status, l.category.as_str(), l.format.as_str()),
            (fmi2Error, "logStatusError", "%s")
        );
        l.message.clone()
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        // SAFETY: live, freed once.
        unsafe { fmi2FreeInstance(self.c) };
    }
}

#[test]
fn instantiate_refuses_a_wrong_guid_and_model_exchange() {
    let log = Recorder::new();
    // SAFETY: valid strings and callbacks that outlive the calls.
    unsafe {
        let c = log.instantiate(
            fmi2Instantiate,
            "x",
            "{00000000-0000-0000-0000-000000000000}",
            None,
            false,
        );
        assert!(c.is_null());
        assert!(log.text().contains("GUID mismatch"), "{}", log.text());
        let name = c"x";
        let g = std::ffi::CString::new(guid()).unwrap();
        let c = fmi2Instantiate(
            name.as_ptr(),
            fmi2ModelExchange,
            g.as_ptr(),
            ptr::null(),
            log.callbacks(),
            0,
            0,
        );
        assert!(c.is_null());
        assert!(log.text().contains("Co-Simulation only"));
    }
}

#[test]
fn wrong_state_null_pointers_unknown_references_and_nan_are_refused_and_the_instance_stays_usable()
{
    let f = Fmu::new();
    let vr = VarId::Theta.vr();
    let mut v = 0.0;
    // SAFETY: live instance; the NULL arguments are the point of the test.
    unsafe {
        assert_eq!(
            fmi2GetReal(f.c, &vr, 1, &mut v),
            fmi2Error,
            "no get before init mode"
        );
        assert_eq!(fmi2DoStep(f.c, 0.0, 0.01, 1), fmi2Error);
        assert_eq!(fmi2SetReal(f.c, ptr::null(), 1, &v), fmi2Error);
        let bad = 999;
        assert_eq!(fmi2SetReal(f.c, &bad, 1, &v), fmi2Error);
        assert!(f.last_error().contains("unknown value reference 999"));
        let seed = VarId::SensorNoiseSeed.vr();
        assert_eq!(
            fmi2SetReal(f.c, &seed, 1, &v),
            fmi2Error,
            "an Integer via SetReal"
        );
    }
    assert_eq!(f.set(VarId::U, f64::NAN), fmi2Error);
    assert!(f.last_error().contains("not finite"));
    assert_eq!(f.set(VarId::Theta, 1.0), fmi2Error, "an output");
    assert_eq!(f.init(), fmi2OK);
    assert_eq!(
        f.set(VarId::J, 1e-3),
        fmi2Error,
        "a fixed parameter after init"
    );
    assert_eq!(f.set(VarId::U, 0.5), fmi2OK);
    assert_eq!(f.step(0.0), fmi2Error);
    // SAFETY: live instance; a communication point off the FMU's time.
    assert_eq!(unsafe { fmi2DoStep(f.c, 0.5, 0.01, 1) }, fmi2Error);
    assert_eq!(f.step(0.01), fmi2OK, "still usable");
    assert!(f.outputs()[1] > 0.0);
}

#[test]
fn parameters_out_of_range_are_refused_at_exit_initialization_naming_them() {
    for (id, bad, good, needle) in [
        (VarId::J, 0.0, 1e-4, "J = 0"),
        (VarId::R, -1.0, 2.0, "R = -1"),
        (VarId::DeadZone, 0.95, 0.1, "dead_zone = 0.95"),
        (VarId::InternalStep, 1.0, 0.002, "internal_step = 1"),
        (
            VarId::SensorNoiseTheta,
            2.0,
            0.001,
            "sensor_noise_theta = 2",
        ),
        (VarId::TauC, -1e-3, 0.0, "tau_c = -0.001"),
    ] {
        let f = Fmu::new();
        assert_eq!(f.set(id, bad), fmi2OK, "stored, checked at exit");
        // SAFETY: live instance.
        unsafe {
            assert_eq!(fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
            assert_eq!(fmi2EnterInitializationMode(f.c), fmi2OK);
            assert_eq!(fmi2ExitInitializationMode(f.c), fmi2Error);
        }
        let msg = f.last_error();
        assert!(
            msg.contains("fmi2ExitInitializationMode") && msg.contains(needle),
            "{msg}"
        );
        assert_eq!(f.set(id, good), fmi2OK, "still in initialization mode");
        // SAFETY: live instance.
        assert_eq!(unsafe { fmi2ExitInitializationMode(f.c) }, fmi2OK);
        assert_eq!(f.step(0.01), fmi2OK);
    }
}

#[test]
fn fmu_state_save_restore_and_serialize_replay_bit_for_bit() {
    let f = Fmu::new();
    assert_eq!(f.set(VarId::SensorNoiseTheta, 1e-3), fmi2OK);
    assert_eq!(f.init(), fmi2OK);
    f.run(30);
    let mut s: fmi2FMUstate = ptr::null_mut();
    // SAFETY: live instance; `s` receives a state freed below.
    assert_eq!(unsafe { fmi2GetFMUstate(f.c, &mut s) }, fmi2OK);
    let mut size = 0;
    // SAFETY: a state of this instance.
    assert_eq!(
        // SAFETY: live instance(s) and states from them; pointers to live locals.
        unsafe { fmi2SerializedFMUstateSize(f.c, s, &mut size) },
        fmi2OK
    );
    let mut bytes = vec![0 as fmi2Byte; size];
    // SAFETY: a buffer of `size` bytes.
    assert_eq!(
        // SAFETY: live instance(s) and states from them; pointers to live locals.
        unsafe { fmi2SerializeFMUstate(f.c, s, bytes.as_mut_ptr(), size) },
        fmi2OK
    );
    let a = f.run(50);
    // SAFETY: the state saved above.
    assert_eq!(unsafe { fmi2SetFMUstate(f.c, s) }, fmi2OK);
    assert_eq!(f.run(50), a, "restored");

    // Into a fresh instance through the bytes.
    let g = Fmu::new();
    let mut t: fmi2FMUstate = ptr::null_mut();
    // SAFETY: `bytes` as serialised; `t` freed below.
    unsafe {
        assert_eq!(
            fmi2DeSerializeFMUstate(g.c, bytes.as_ptr(), size, &mut t),
            fmi2OK
        );
        assert_eq!(fmi2SetFMUstate(g.c, t), fmi2OK);
    }
    assert_eq!(g.run(50), a, "deserialised");
    // A flipped bit is refused.
    bytes[size / 2] ^= 1;
    let mut u: fmi2FMUstate = ptr::null_mut();
    // SAFETY: corrupted bytes of the right length.
    assert_eq!(
        // SAFETY: live instance(s) and states from them; pointers to live locals.
        unsafe { fmi2DeSerializeFMUstate(g.c, bytes.as_ptr(), size, &mut u) },
        fmi2Error
    );
    // SAFETY: the states obtained above, freed once.
    unsafe {
        fmi2FreeFMUstate(f.c, &mut s);
        fmi2FreeFMUstate(g.c, &mut t);
    }
}

#[test]
fn reset_replays_and_the_fmu_equals_the_model_driven_directly() {
    let f = Fmu::new();
    assert_eq!(f.init(), fmi2OK);
    let a = f.run(100);
    // SAFETY: live instance.
    assert_eq!(unsafe { fmi2Reset(f.c) }, fmi2OK);
    assert_eq!(f.init(), fmi2OK);
    assert_eq!(f.run(100), a);

    let mut m = Model::new(Params::default()).unwrap();
    for (k, row) in a.iter().enumerate() {
        m.set_u((k as f64 * 0.05).sin()).unwrap();
        m.set_tau_load(1e-3).unwrap();
        m.do_step(0.01).unwrap();
        assert_eq!(&m.outputs().map(f64::to_bits), row, "step {k}");
    }
}
