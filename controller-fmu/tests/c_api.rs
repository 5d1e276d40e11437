//! The exported FMI 2.0 functions called in-process, as an importer would:
//! resources read at fmi2Instantiate (NULL with the reason logged for a
//! missing or malformed policy), outputs equal to `Controller::act` bit for
//! bit on a grid, NaN inputs refused and recovered from, the state machine,
//! and FMU state get/set/serialise.

use std::f64::consts::{FRAC_PI_4, FRAC_PI_6};
use std::path::Path;
use std::ptr;

use rsddpg_controller::quadrotor::{Cascade, Pd};
use rsddpg_controller::{Controller, Policy};
use rsddpg_controller_fmu::fmi2::*;
use rsddpg_controller_fmu::quadrotor::{guid, vr};
use rsddpg_fmi2::test_support::Recorder;

/// An instance (or a failed instantiation) plus its log; freed on drop.
struct Fmu {
    c: fmi2Component,
    log: Recorder,
}

impl Fmu {
    fn new(resources: Option<&Path>, guid_: &str) -> Fmu {
        let log = Recorder::new();
        let uri = resources.map(|d| format!("file://{}/", d.display()));
        // SAFETY: this FMU's fmi2Instantiate; the instance is freed in Drop
        // before the recorder.
        let c = unsafe { log.instantiate(fmi2Instantiate, "ctrl", guid_, uri.as_deref(), false) };
        Fmu { c, log }
    }

    fn init(self) -> Fmu {
        // SAFETY: a live instance.
        unsafe {
            assert_eq!(fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
            assert_eq!(fmi2EnterInitializationMode(self.c), fmi2OK);
            assert_eq!(fmi2ExitInitializationMode(self.c), fmi2OK);
        }
        self
    }

    fn set(&self, vrs: &[u32], x: &[f64]) -> fmi2Status {
        // SAFETY: equal lengths, live instance.
        unsafe { fmi2SetReal(self.c, vrs.as_ptr(), vrs.len(), x.as_ptr()) }
    }

    fn get(&self, vrs: &[u32]) -> (fmi2Status, Vec<f64>) {
        let mut out = vec![f64::NAN; vrs.len()];
        // SAFETY: equal lengths, live instance.
        let st = unsafe { fmi2GetReal(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        (st, out)
    }

    fn act(&self, y: &[f64; 6]) -> [f64; 3] {
        assert_eq!(self.set(&[0, 1, 2, 3, 4, 5], y), fmi2OK);
        let (st, u) = self.get(&[vr::U_X, vr::U_X + 1, vr::U_X + 2]);
        assert_eq!(st, fmi2OK);
        [u[0], u[1], u[2]]
    }

    fn log_text(&self) -> String {
        self.log.text()
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        // SAFETY: NULL or a live instance, freed once.
        unsafe { fmi2FreeInstance(self.c) };
        if !std::thread::panicking() {
            for l in self.log.lock().unwrap().iter() {
                assert_eq!(
                    l.format, "%s",
                    "the message is the argument, never the format"
                );
            }
        }
    }
}

/// A resources directory holding `controller.json` for `law` and, if given,
/// `policy.json`.
fn resources(law: &str, policy: Option<&str>) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("controller.json"),
        format!("{{\"law\": \"{law}\"}}"),
    )
    .unwrap();
    if let Some(p) = policy {
        std::fs::write(d.path().join("policy.json"), p).unwrap();
    }
    d
}

/// A small deterministic policy (6 → 5 relu → 3 tanh), format /1.
fn tiny_policy() -> String {
    let w = |n: usize, s: f32| -> Vec<f32> {
        (0..n)
            .map(|i| ((i * 7919 % 23) as f32 / 11.5 - 1.0) * s)
            .collect()
    };
    serde_json::json!({
        "format": "rsddpg-policy/1",
        "obs_scale": [FRAC_PI_6, FRAC_PI_6, FRAC_PI_4, 1.0, 1.0, 1.0],
        "layers": [
            {"inputs": 6, "outputs": 5, "activation": "relu", "weights": w(30, 0.9), "bias": w(5, 0.1)},
            {"inputs": 5, "outputs": 3, "activation": "tanh", "weights": w(15, 1.3), "bias": w(3, 0.05)}
        ],
        "meta": {"preset": "tiny"}
    })
    .to_string()
}

fn grid() -> Vec<[f64; 6]> {
    let mut g = vec![[0.0; 6]];
    let mut s: u64 = 0x2545_f491_4f6c_dd1d;
    for i in 0..400 {
        let mut y = [0.0; 6];
        for (j, yj) in y.iter_mut().enumerate() {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let r = (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
            let c = [FRAC_PI_6, FRAC_PI_6, FRAC_PI_4, 1.0, 1.0, 1.0][j];
            *yj = r * c * if i % 4 == 0 { 5.0 } else { 1.0 };
        }
        g.push(y);
    }
    g
}

fn assert_bit_for_bit(fmu: &Fmu, c: &mut dyn Controller) {
    for y in grid() {
        let mut want = [0.0; 3];
        c.act(&y, &mut want);
        let got = fmu.act(&y);
        assert_eq!(
            got.map(f64::to_bits),
            want.map(f64::to_bits),
            "y = {y:?}: FMU {got:?} vs act {want:?}"
        );
    }
}

#[test]
fn outputs_equal_controller_act_bit_for_bit_for_every_law() {
    let d = resources("pd", None);
    assert_bit_for_bit(&Fmu::new(Some(d.path()), guid()).init(), &mut Pd::default());
    let d = resources("cascade", None);
    assert_bit_for_bit(
        &Fmu::new(Some(d.path()), guid()).init(),
        &mut Cascade::default(),
    );
    let p = tiny_policy();
    let d = resources("policy", Some(&p));
    let mut policy = Policy::load(d.path().join("policy.json")).unwrap();
    assert_bit_for_bit(&Fmu::new(Some(d.path()), guid()).init(), &mut policy);
    // A trained 64×64 policy without a task io (the ideal-loop default's):
    // the quadrotor table. (The reproduction's `rs-ddpg-policy.json` records
    // the quadrotor task's io, so its FMU carries the io table and GUID:
    // `rsddpg export-fmu` and tests/fmpy check it.)
    let trained = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../results/ideal-loop/rs-ddpg/seed0/policy.json");
    let d = resources("policy", Some(&std::fs::read_to_string(&trained).unwrap()));
    let mut policy = Policy::load(&trained).unwrap();
    assert_bit_for_bit(&Fmu::new(Some(d.path()), guid()).init(), &mut policy);
}

#[test]
fn the_law_and_gains_are_parameters() {
    let d = resources("pd", None);
    let fmu = Fmu::new(Some(d.path()), guid());
    // SAFETY: live instance; one value.
    unsafe {
        assert_eq!(
            fmi2SetInteger(fmu.c, [vr::LAW].as_ptr(), 1, [2].as_ptr()),
            fmi2OK
        );
        // law 0 without a policy: refused, nothing changed
        assert_eq!(
            fmi2SetInteger(fmu.c, [vr::LAW].as_ptr(), 1, [0].as_ptr()),
            fmi2Error
        );
    }
    assert!(fmu.log_text().contains("policy.json"), "{}", fmu.log_text());
    let mut c = Cascade::default();
    c.k_rate[1] = 1.5;
    assert_eq!(fmu.set(&[vr::K_ANGLE_X + 4], &[1.5]), fmi2OK);
    let fmu = fmu.init();
    assert_bit_for_bit(&fmu, &mut c);
    // law is fixed: no change after initialization
    // SAFETY: live instance; one value.
    let st = unsafe { fmi2SetInteger(fmu.c, [vr::LAW].as_ptr(), 1, [1].as_ptr()) };
    assert_eq!(st, fmi2Error);
    // gains are tunable, rate_max must stay > 0
    assert_eq!(fmu.set(&[vr::K_ANGLE_X + 6], &[0.0]), fmi2Error);
    assert_eq!(fmu.set(&[vr::KP_X], &[-1.0]), fmi2Error);
}

#[test]
fn missing_or_malformed_policy_gives_null_with_the_reason_logged() {
    let cases: [(Option<&str>, &str); 4] = [
        (None, "cannot read policy file"),
        (
            Some("{\"format\": \"rsddpg-policy/1\", \"layers\": ["),
            "is not a policy file",
        ),
        (
            Some("{\"format\": \"nope\", \"obs_scale\": [], \"layers\": []}"),
            "invalid policy",
        ),
        (
            Some(
                r#"{"format": "rsddpg-policy/1", "obs_scale": [1, 1],
                   "layers": [{"inputs": 2, "outputs": 3, "activation": "tanh",
                               "weights": [0, 0, 0, 0, 0, 0], "bias": [0, 0, 0]}]}"#,
            ),
            "this FMU needs 6 → 3",
        ),
    ];
    for (policy, reason) in cases {
        let d = resources("policy", policy);
        let fmu = Fmu::new(Some(d.path()), guid());
        assert!(fmu.c.is_null(), "{reason}");
        let log = fmu.log_text();
        assert!(
            log.contains("fmi2Instantiate") && log.contains(reason),
            "{reason}: {log}"
        );
    }
    let d = resources("pd", None);
    let fmu = Fmu::new(Some(d.path()), "{not-the-guid}");
    assert!(fmu.c.is_null() && fmu.log_text().contains("GUID mismatch"));
    let fmu = Fmu::new(None, guid()).init();
    assert_bit_for_bit(&fmu, &mut Pd::default());
}

#[test]
fn nan_input_is_an_error_and_a_good_set_recovers() {
    let fmu = Fmu::new(None, guid()).init();
    let y = [0.1, -0.2, 0.3, 0.05, 0.0, -0.1];
    let u = fmu.act(&y);
    assert_eq!(fmu.set(&[0, 4], &[0.5, f64::NAN]), fmi2Error);
    assert_eq!(fmu.set(&[2], &[f64::INFINITY]), fmi2Error);
    assert!(fmu.log_text().contains("not finite"));
    assert_eq!(fmu.get(&[6, 7, 8]).1, u);
    assert_eq!(fmu.get(&[0, 4]).1, vec![0.1, 0.0]);
    let y2 = [-0.3, 0.2, 0.0, 0.0, 0.4, 0.0];
    let mut want = [0.0; 3];
    Pd::default().act(&y2, &mut want);
    assert_eq!(fmu.act(&y2), want);
    // SAFETY: live instance.
    assert_eq!(unsafe { fmi2DoStep(fmu.c, 0.0, 0.01, 1) }, fmi2OK);
}

#[test]
fn state_machine_refusals_leave_the_instance_usable() {
    let fmu = Fmu::new(None, guid());
    assert_eq!(fmu.get(&[6]).0, fmi2Error, "GetReal before initialization");
    assert_eq!(fmu.set(&[6], &[0.5]), fmi2Error, "an output");
    assert_eq!(fmu.set(&[99], &[0.5]), fmi2Error, "unknown vr");
    let fmu = fmu.init();
    // SAFETY: live instance.
    unsafe {
        assert_eq!(fmi2DoStep(fmu.c, 0.5, 0.01, 1), fmi2Error, "wrong time");
        assert_eq!(fmi2DoStep(fmu.c, 0.0, 0.0, 1), fmi2Error, "h = 0");
        assert_eq!(fmi2DoStep(fmu.c, 0.0, 0.01, 1), fmi2OK);
        assert_eq!(
            fmi2DoStep(fmu.c, 0.01 + 1e-12, 0.01, 1),
            fmi2OK,
            "drift tolerated"
        );
        assert_eq!(fmi2Terminate(fmu.c), fmi2OK);
        assert_eq!(
            fmi2DoStep(fmu.c, 0.02, 0.01, 1),
            fmi2Error,
            "after terminate"
        );
        assert_eq!(fmi2Reset(fmu.c), fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), fmi2OK);
    }
}

#[test]
fn fmu_state_get_set_and_serialise_round_trip() {
    let fmu = Fmu::new(None, guid()).init();
    let y = [0.2, 0.1, -0.3, 0.0, 0.5, 0.0];
    let u = fmu.act(&y);
    // SAFETY: live instance; states created and freed here.
    unsafe {
        assert_eq!(fmi2DoStep(fmu.c, 0.0, 0.01, 1), fmi2OK);
        let mut s: fmi2FMUstate = ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), fmi2OK);
        let mut n = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(fmu.c, s, &mut n), fmi2OK);
        let mut bytes = vec![0 as fmi2Byte; n];
        assert_eq!(
            fmi2SerializeFMUstate(fmu.c, s, bytes.as_mut_ptr(), n),
            fmi2OK
        );
        fmu.act(&[0.0; 6]);
        assert_eq!(fmi2DoStep(fmu.c, 0.01, 0.01, 1), fmi2OK);
        assert_eq!(fmi2SetFMUstate(fmu.c, s), fmi2OK);
        assert_eq!(fmu.get(&[6, 7, 8]).1, u);
        fmu.act(&[0.0; 6]);
        let mut s2: fmi2FMUstate = ptr::null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(fmu.c, bytes.as_ptr(), n, &mut s2),
            fmi2OK
        );
        assert_eq!(fmi2SetFMUstate(fmu.c, s2), fmi2OK);
        assert_eq!(fmu.get(&[6, 7, 8]).1, u);
        assert_eq!(
            fmi2DoStep(fmu.c, 0.01, 0.01, 1),
            fmi2OK,
            "the time is restored"
        );
        bytes[30] ^= 1;
        let mut s3: fmi2FMUstate = ptr::null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(fmu.c, bytes.as_ptr(), n, &mut s3),
            fmi2Error
        );
        assert!(s3.is_null());
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), fmi2OK);
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s2), fmi2OK);
        assert!(s.is_null() && s2.is_null());
    }
}

/// A random 12 → 9 relu → 3 policy with an action history of 2 commands
/// and a setpoint correction (`form`), format /2.
fn history_policy(form: &str) -> String {
    let mut s: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut w = |n: usize, scale: f32| -> Vec<f32> {
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                ((s >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * scale
            })
            .collect()
    };
    serde_json::json!({
        "format": "rsddpg-policy/2",
        "obs_scale": [FRAC_PI_6, FRAC_PI_6, FRAC_PI_4, 1.0, 1.0, 1.0],
        "layers": [
            {"inputs": 12, "outputs": 9, "activation": "relu", "weights": w(108, 1.6), "bias": w(9, 0.2)},
            {"inputs": 9, "outputs": 3, "activation": "linear", "weights": w(27, 2.0), "bias": w(3, 0.2)}
        ],
        "actor_zero": {"form": form, "x_ref": vec![0.0; 12], "activation": "tanh"},
        "history": 2,
        "meta": {"preset": "tiny-history"}
    })
    .to_string()
}

/// One communication step as a Gauss-Seidel master does it: set y_k, read
/// u_k, step from `t`.
fn gs_step(fmu: &Fmu, t: f64, y: &[f64; 6]) -> [f64; 3] {
    let u = fmu.act(y);
    // SAFETY: live instance.
    assert_eq!(unsafe { fmi2DoStep(fmu.c, t, 0.01, 1) }, fmi2OK);
    u
}

fn bits(u: [f64; 3]) -> [u64; 3] {
    u.map(f64::to_bits)
}

#[test]
fn a_history_policy_acts_as_policy_act_once_per_step() {
    for form in ["subtract", "odd"] {
        let p = history_policy(form);
        let d = resources("policy", Some(&p));
        let mut policy = Policy::load(d.path().join("policy.json")).unwrap();
        assert_eq!(policy.history_len(), 2);
        let fmu = Fmu::new(Some(d.path()), guid()).init();
        let mut distinct = 0;
        for (k, y) in grid().iter().enumerate() {
            let got = gs_step(&fmu, k as f64 * 0.01, y);
            let mut want = [0.0; 3];
            policy.act(y, &mut want);
            assert_eq!(bits(got), bits(want), "{form}: step {k}");
            // The history matters: the same y with a zero history differs.
            let mut fresh = Policy::load(d.path().join("policy.json")).unwrap();
            let mut zero_h = [0.0; 3];
            fresh.act(y, &mut zero_h);
            distinct += usize::from(zero_h != want);
            // After the step the outputs hold the command (a Jacobi master reads it).
            assert_eq!(bits(fmu.get(&[6, 7, 8]).1.try_into().unwrap()), bits(want));
        }
        assert!(
            distinct > 300,
            "{form}: the history changed {distinct} commands"
        );
        // fmi2Reset clears the history: the FMU acts as a fresh policy again.
        // SAFETY: live instance.
        unsafe {
            assert_eq!(fmi2Reset(fmu.c), fmi2OK);
        }
        let fmu = fmu.init();
        policy.reset();
        for (k, y) in grid().iter().take(20).enumerate() {
            let mut want = [0.0; 3];
            policy.act(y, &mut want);
            assert_eq!(
                bits(gs_step(&fmu, k as f64 * 0.01, y)),
                bits(want),
                "after reset, step {k}"
            );
        }
    }
}

#[test]
fn a_history_policy_state_restored_mid_episode_continues_bit_for_bit() {
    let p = history_policy("subtract");
    let d = resources("policy", Some(&p));
    let fmu = Fmu::new(Some(d.path()), guid()).init();
    let g = grid();
    let (warm, rest) = g.split_at(150);
    let t0 = warm.len() as f64 * 0.01;
    for (k, y) in warm.iter().enumerate() {
        gs_step(&fmu, k as f64 * 0.01, y);
    }
    let held = fmu.get(&[6, 7, 8]).1;
    // SAFETY: live instance; states created and freed here.
    unsafe {
        let mut s: fmi2FMUstate = ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), fmi2OK);
        let mut n = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(fmu.c, s, &mut n), fmi2OK);
        let mut bytes = vec![0 as fmi2Byte; n];
        assert_eq!(
            fmi2SerializeFMUstate(fmu.c, s, bytes.as_mut_ptr(), n),
            fmi2OK
        );
        let run = |from: f64| -> Vec<[u64; 3]> {
            rest.iter()
                .enumerate()
                .map(|(k, y)| bits(gs_step(&fmu, from + k as f64 * 0.01, y)))
                .collect()
        };
        let first = run(t0);
        // A Jacobi read right after restoring gives the held command.
        assert_eq!(fmi2SetFMUstate(fmu.c, s), fmi2OK);
        assert_eq!(fmu.get(&[6, 7, 8]).1, held);
        assert_eq!(run(t0), first, "fmi2SetFMUstate");
        let mut s2: fmi2FMUstate = ptr::null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(fmu.c, bytes.as_ptr(), n, &mut s2),
            fmi2OK
        );
        assert_eq!(fmi2SetFMUstate(fmu.c, s2), fmi2OK);
        assert_eq!(fmu.get(&[6, 7, 8]).1, held);
        assert_eq!(run(t0), first, "deserialised");
        // A state of an FMU without history does not fit this one.
        let plain = Fmu::new(None, guid()).init();
        let mut s3: fmi2FMUstate = ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(plain.c, &mut s3), fmi2OK);
        let mut m = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(plain.c, s3, &mut m), fmi2OK);
        let mut other = vec![0 as fmi2Byte; m];
        assert_eq!(
            fmi2SerializeFMUstate(plain.c, s3, other.as_mut_ptr(), m),
            fmi2OK
        );
        let mut s4: fmi2FMUstate = ptr::null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(fmu.c, other.as_ptr(), m, &mut s4),
            fmi2OK
        );
        assert_eq!(fmi2SetFMUstate(fmu.c, s4), fmi2Error);
        assert!(
            fmu.log_text().contains("history values"),
            "{}",
            fmu.log_text()
        );
        for st in [&mut s, &mut s2, &mut s4] {
            assert_eq!(fmi2FreeFMUstate(fmu.c, st), fmi2OK);
        }
        assert_eq!(fmi2FreeFMUstate(plain.c, &mut s3), fmi2OK);
    }
}

/// The io table and GUID of the servo io fixture.
fn io_table(policy: &str) -> rsddpg_controller_fmu::variables::IoTable {
    let f: rsddpg_controller::PolicyFile = serde_json::from_str(policy).unwrap();
    rsddpg_controller_fmu::variables::IoTable::new(f.io.as_ref().unwrap())
}

#[test]
fn an_io_policy_fmu_has_its_own_guid_and_acts_as_act_raw() {
    let p = rsddpg_fixtures::servo_io_policy([-2.0, 6.0], 0.5, 2);
    let t = io_table(&p);
    let d = resources("policy", Some(&p));
    // The template's GUID is not this FMU's.
    let fmu = Fmu::new(Some(d.path()), guid());
    assert!(fmu.c.is_null(), "the quadrotor table's GUID");
    assert!(
        fmu.log_text().contains(&format!(
            "GUID mismatch: got {}, this FMU is {}",
            guid(),
            t.guid()
        )),
        "{}",
        fmu.log_text()
    );
    let fmu = Fmu::new(Some(d.path()), t.guid()).init();
    let mut policy = Policy::load(d.path().join("policy.json")).unwrap();
    // vr: theta_meas 0, omega_meas 1, u 2, theta_ref 3.
    for k in 0..200 {
        let raw = [
            ((k * 13) as f64 * 0.21).sin() * 3.5,
            ((k * 5) as f64 * 0.4).cos() * 8.0,
        ];
        let r = if k < 100 { 1.0 } else { -0.25 };
        assert_eq!(fmu.set(&[0, 1, 3], &[raw[0], raw[1], r]), fmi2OK);
        let (st, u) = fmu.get(&[2]);
        assert_eq!(st, fmi2OK);
        let mut want = [0.0];
        policy.act_raw(&raw, &[r], &mut want);
        assert_eq!(u[0].to_bits(), want[0].to_bits(), "step {k}");
        // SAFETY: live instance.
        let st = unsafe { fmi2DoStep(fmu.c, k as f64 * 0.01, 0.01, 1) };
        assert_eq!(st, fmi2OK);
    }
    // The quadrotor's references are not this table's.
    assert_eq!(fmu.set(&[vr::KP_X], &[1.0]), fmi2Error);
    assert!(fmu.log_text().contains("unknown value reference"));
    // SAFETY: live instance; states created and freed here.
    unsafe {
        let mut s: fmi2FMUstate = ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), fmi2OK);
        let mut n = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(fmu.c, s, &mut n), fmi2OK);
        let mut bytes = vec![0 as fmi2Byte; n];
        assert_eq!(
            fmi2SerializeFMUstate(fmu.c, s, bytes.as_mut_ptr(), n),
            fmi2OK
        );
        let held = fmu.get(&[2]).1;
        assert_eq!(fmu.set(&[0, 3], &[0.0, 0.0]), fmi2OK);
        let mut s2: fmi2FMUstate = ptr::null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(fmu.c, bytes.as_ptr(), n, &mut s2),
            fmi2OK
        );
        assert_eq!(fmi2SetFMUstate(fmu.c, s2), fmi2OK);
        assert_eq!(fmu.get(&[2]).1, held);
        // A quadrotor-table FMU refuses these bytes.
        let q = Fmu::new(None, guid());
        let mut s3: fmi2FMUstate = ptr::null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(q.c, bytes.as_ptr(), n, &mut s3),
            fmi2Error
        );
        assert!(
            q.log_text().contains("interface hash differs"),
            "{}",
            q.log_text()
        );
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), fmi2OK);
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s2), fmi2OK);
    }
}
