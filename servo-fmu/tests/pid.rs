//! The classical baseline on the packaged FMU through the harness: the
//! servo PID (`rsddpg_controller::ServoPid`, default gains) settles a 1 rad
//! step from rest within its stated time
//! (`rsddpg_controller::servo::SERVO_PID_STEP_SETTLING`), overshooting by
//! no more than its stated overshoot (`SERVO_PID_STEP_OVERSHOOT`: the gains
//! are tuned on the servo task's distribution, whose 2 % band allows large
//! steps to overshoot), with the friction offset removed (final error a
//! tenth of the band), and the closed loop through the FMU equals the model
//! driven directly bit for bit.

use rsddpg_controller::servo::{SERVO_PID_STEP_OVERSHOOT, SERVO_PID_STEP_SETTLING};
use rsddpg_controller::{Controller, ServoPid};
use rsddpg_harness::{Fmu, Instance};
use servo_motor::model::{Model, Params};

const DT: f64 = 0.01;
const STEPS: usize = 200; // 2 s
const BAND: f64 = 0.02; // 2 % of the 1 rad step

/// θ after each step of the closed loop through the FMU, and the commands.
fn closed_loop_fmu() -> (Vec<f64>, Vec<f64>) {
    let fmu = Fmu::open(rsddpg_fixtures::servo_fmu()).expect("ServoMotor.fmu");
    let mut inst = Instance::new(&fmu, "pid").unwrap();
    let vr = |n: &str| inst.value_reference(n).unwrap();
    let (vu, vth, vw) = (vr("u"), vr("theta"), vr("omega"));
    inst.setup_experiment(None, 0.0, Some(STEPS as f64 * DT))
        .unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    let mut pid = ServoPid::default();
    let (mut thetas, mut cmds) = (Vec::new(), Vec::new());
    let mut y = [0.0; 2];
    let mut u = [0.0];
    for k in 0..STEPS {
        inst.get_real(&[vth, vw], &mut y).unwrap();
        pid.act(&[1.0 - y[0], y[1]], &mut u);
        inst.set_real(&[vu], &u).unwrap();
        inst.do_step(k as f64 * DT, DT, true).unwrap();
        cmds.push(u[0]);
        inst.get_real(&[vth], &mut y[..1]).unwrap();
        thetas.push(y[0]);
    }
    (thetas, cmds)
}

#[test]
fn pid_settles_a_1_rad_step_through_the_fmu() {
    let (thetas, cmds) = closed_loop_fmu();
    let last_out = thetas.iter().rposition(|th| (1.0 - th).abs() > BAND);
    // thetas[k] is the sample at (k + 1)·DT: settled from the next sample
    // on, as the task counts (rsddpg_task::settling_time_dt; θ(0) = 0 is
    // outside the band).
    let ts = last_out.map_or(DT, |k| (k + 2) as f64 * DT);
    let overshoot = thetas.iter().fold(0.0_f64, |m, th| m.max(th - 1.0));
    let final_err = (1.0 - thetas[STEPS - 1]).abs();
    println!(
        "servo PID, 1 rad step: settling {ts:.2} s (stated {SERVO_PID_STEP_SETTLING} s), \
         overshoot {overshoot:.4} rad (stated ≤ {SERVO_PID_STEP_OVERSHOOT} rad), \
         final |e| {final_err:.2e} rad, first command {}",
        cmds[0]
    );
    assert!(ts <= SERVO_PID_STEP_SETTLING, "settled at {ts} s");
    assert!(
        overshoot <= SERVO_PID_STEP_OVERSHOOT,
        "overshoot {overshoot}"
    );
    assert!(final_err < 2e-3, "final error {final_err}");
    assert_eq!(cmds[0], 1.0, "a 1 rad step starts saturated");

    // The same loop on the model directly: the FMU is this code.
    let mut m = Model::new(Params::default()).unwrap();
    let mut pid = ServoPid::default();
    let mut u = [0.0];
    for (k, th) in thetas.iter().enumerate() {
        pid.act(&[1.0 - m.theta(), m.omega()], &mut u);
        m.set_u(u[0]).unwrap();
        m.do_step(DT).unwrap();
        assert_eq!(m.theta().to_bits(), th.to_bits(), "step {k}");
    }
}
