//! Closed loop through the packaged FMU: PD and the PX4-style cascade from
//! SPEC §4's nominal state settle (‖η‖ stays within max(2 %·‖η0‖, 0.5°) until
//! the end of 10 s) in under 1.5 s.

mod support;

use rsddpg_controller::quadrotor::{Cascade, Pd};
use rsddpg_controller::Controller;
use rsddpg_harness::{Env, Fmu, FmuEnv};
use rsddpg_quadrotor::plant as quadrotor;

fn settle(ctrl: &mut dyn Controller) -> f64 {
    let fmu = Fmu::open(support::quadrotor_fmu()).unwrap();
    let mut env = FmuEnv::new(&fmu, quadrotor::env_spec()).unwrap();
    let mut obs = [0.0; 6];
    let mut u = [0.0; 3];
    env.reset(&quadrotor::NOMINAL_X0, &[], &mut obs).unwrap();
    ctrl.reset();
    let (mut t, mut e) = (vec![0.0], vec![norm3(&obs)]);
    for _ in 0..1000 {
        ctrl.act(&obs, &mut u);
        env.step(&u, &mut obs).unwrap();
        t.push(env.time());
        e.push(norm3(&obs));
    }
    assert!((env.time() - 10.0).abs() < 1e-9);
    rsddpg_task::settling_time(&t, &e, rsddpg_task::FLOOR_NOMINAL).expect("never settles")
}

fn norm3(obs: &[f64]) -> f64 {
    (obs[0] * obs[0] + obs[1] * obs[1] + obs[2] * obs[2]).sqrt()
}

#[test]
fn pd_settles_from_the_nominal_state_in_under_1_5_s() {
    let ts = settle(&mut Pd::default());
    eprintln!("PD settling time (nominal x0): {ts:.2} s");
    assert!(ts < 1.5, "PD settles in {ts} s");
}

#[test]
fn cascade_settles_from_the_nominal_state_in_under_1_5_s() {
    let ts = settle(&mut Cascade::default());
    eprintln!("cascade settling time (nominal x0): {ts:.2} s");
    assert!(ts < 1.5, "cascade settles in {ts} s");
}

#[test]
fn parallel_environments_match_a_sequential_run() {
    // Each thread its own instance of one shared Fmu; results bit-identical
    // to running the same episodes one after another.
    let fmu = Fmu::open(support::quadrotor_fmu()).unwrap();
    let x0s: Vec<[f64; 6]> = (0..4)
        .map(|i| {
            let s = 0.2 * (i as f64 + 1.0);
            [s, -s, 0.5 * s, 0.3, -0.2, 0.1 * i as f64]
        })
        .collect();
    let run = |fmu: &Fmu, x0: [f64; 6]| {
        let mut env = FmuEnv::new(fmu, quadrotor::env_spec()).unwrap();
        let mut pd = Pd::default();
        let (mut obs, mut u) = ([0.0; 6], [0.0; 3]);
        env.reset(&x0, &[("Izz", 0.02)], &mut obs).unwrap();
        for _ in 0..300 {
            pd.act(&obs, &mut u);
            env.step(&u, &mut obs).unwrap();
        }
        obs
    };
    let sequential: Vec<[f64; 6]> = x0s.iter().map(|&x| run(&fmu, x)).collect();
    let parallel: Vec<[f64; 6]> = std::thread::scope(|s| {
        let hs: Vec<_> = x0s
            .iter()
            .map(|&x| {
                let fmu = fmu.clone();
                s.spawn(move || run(&fmu, x))
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(sequential, parallel);
}
