//! Benchmark (not a test): steps per second of a 10 s closed-loop PD episode
//! (1000 steps of 0.01 s) through the harness (`FmuEnv` on the packaged .fmu)
//! against the model crate called in-process, plus the cost of an episode
//! reset (fmi2Reset + initialisation vs FMU-state restore) and of a whole
//! `simulate()` run (instantiate, initialise, record a trace).
//!
//! ```text
//! cargo run --release -p rsddpg-harness --example bench_env [-- FMU] [--reps N]
//! ```
//!
//! (Without an FMU argument: the workspace's packaged FMU, built when
//! missing by `rsddpg_fixtures::plant_fmu`.) Prints medians over repetitions. The PD law is SPEC §4's (the same as
//! `rsddpg_controller::Pd`, inlined so the harness does not depend on the
//! controller crate).

use std::time::Instant;

use quadrotor_attitude::variables::VarId;
use quadrotor_attitude::{Model, Params};
use rsddpg_harness::{simulate, Env, Fmu, FmuEnv, SimOptions};

const KP: [f64; 3] = [2.4, 2.4, 8.32];
const KD: [f64; 3] = [0.6, 0.6, 2.08];
const STEPS: usize = 1000;

fn pd(obs: &[f64], u: &mut [f64]) {
    for i in 0..3 {
        u[i] = (-KP[i] * obs[i] - KD[i] * obs[i + 3]).clamp(-1.0, 1.0);
    }
}

fn x0() -> [f64; 6] {
    let d = std::f64::consts::PI / 180.0;
    [30.0 * d, -20.0 * d, 45.0 * d, 0.0, 0.0, 0.0]
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut fmu_path = None;
    let mut reps = 50usize;
    while let Some(a) = args.next() {
        if a == "--reps" {
            reps = args.next().and_then(|s| s.parse().ok()).expect("--reps N");
        } else {
            fmu_path = Some(std::path::PathBuf::from(a));
        }
    }
    // Default: the workspace's packaged FMU, built when missing.
    let fmu_path = fmu_path.unwrap_or_else(rsddpg_fixtures::plant_fmu);
    let fmu = Fmu::open(&fmu_path).unwrap_or_else(|e| panic!("{e}"));
    let mut env = FmuEnv::new(&fmu, rsddpg_quadrotor::plant::env_spec()).unwrap();
    let (mut obs, mut u) = ([0.0; 6], [0.0; 3]);

    // 1. Closed-loop episode through the harness (reset excluded).
    let mut harness = Vec::new();
    let mut check_h = 0.0;
    for _ in 0..reps {
        env.reset(&x0(), &[], &mut obs).unwrap();
        let t = Instant::now();
        for _ in 0..STEPS {
            pd(&obs, &mut u);
            env.step(&u, &mut obs).unwrap();
        }
        harness.push(STEPS as f64 / t.elapsed().as_secs_f64());
        check_h = obs[0];
    }

    // 2. The same episode on the model crate in-process.
    let mut direct = Vec::new();
    let mut check_d = 0.0;
    for _ in 0..reps {
        let x = x0();
        let params = Params {
            phi0: x[0],
            theta0: x[1],
            psi0: x[2],
            ..Params::default()
        };
        let mut m = Model::new(params).unwrap();
        let t = Instant::now();
        let mut o = [0.0; 6];
        let e = m.euler();
        let w = m.rates();
        o[..3].copy_from_slice(&e);
        o[3..].copy_from_slice(&w);
        for k in 0..STEPS {
            pd(&o, &mut u);
            m.set_u(u).unwrap();
            let h = (k + 1) as f64 * 0.01 - k as f64 * 0.01;
            m.do_step(h).unwrap();
            let e = m.euler();
            let w = m.rates();
            o[..3].copy_from_slice(&e);
            o[3..].copy_from_slice(&w);
        }
        direct.push(STEPS as f64 / t.elapsed().as_secs_f64());
        check_d = o[0];
    }
    assert_eq!(check_h, check_d, "harness and model crate disagree");

    // 2b. The model crate, reading the observation one variable at a time
    // through Model::get_real (what the FMU's fmi2GetReal does per value
    // reference): separates the FMU's per-variable work from the FFI.
    let ids = [
        VarId::Phi,
        VarId::Theta,
        VarId::Psi,
        VarId::P,
        VarId::Q,
        VarId::R,
    ];
    let mut per_var = Vec::new();
    for _ in 0..reps {
        let x = x0();
        let params = Params {
            phi0: x[0],
            theta0: x[1],
            psi0: x[2],
            ..Params::default()
        };
        let mut m = Model::new(params).unwrap();
        let t = Instant::now();
        let mut o = [0.0; 6];
        for (o, &id) in o.iter_mut().zip(&ids) {
            *o = m.get_real(id).unwrap();
        }
        for k in 0..STEPS {
            pd(&o, &mut u);
            m.set_u(u).unwrap();
            let h = (k + 1) as f64 * 0.01 - k as f64 * 0.01;
            m.do_step(h).unwrap();
            for (o, &id) in o.iter_mut().zip(&ids) {
                *o = m.get_real(id).unwrap();
            }
        }
        per_var.push(STEPS as f64 / t.elapsed().as_secs_f64());
        assert_eq!(o[0], check_d);
    }

    // 3. Episode reset: fmi2Reset + setup + parameters + init, vs restore.
    let n_resets = 2000;
    let mut reset_us = Vec::new();
    let mut restore_us = Vec::new();
    env.reset(&x0(), &[], &mut obs).unwrap();
    let snap = env.snapshot().unwrap();
    for _ in 0..reps.min(20) {
        let t = Instant::now();
        for _ in 0..n_resets {
            env.reset(&x0(), &[], &mut obs).unwrap();
        }
        reset_us.push(t.elapsed().as_secs_f64() / n_resets as f64 * 1e6);
        let t = Instant::now();
        for _ in 0..n_resets {
            env.restore(&snap, &mut obs).unwrap();
        }
        restore_us.push(t.elapsed().as_secs_f64() / n_resets as f64 * 1e6);
    }
    env.free_snapshot(snap).unwrap();

    // 4. A whole simulate() run (instantiate, init, 1000 steps, trace), open loop.
    let mut sim_ms = Vec::new();
    let opts = SimOptions {
        t_end: 10.0,
        dt: 0.01,
        start_values: vec![
            ("phi0".into(), x0()[0]),
            ("theta0".into(), x0()[1]),
            ("psi0".into(), x0()[2]),
        ],
        start_strings: Vec::new(),
        input: None,
        tolerance: None,
    };
    for _ in 0..reps.min(20) {
        let t = Instant::now();
        let tr = simulate(&fmu, &opts, None).unwrap();
        sim_ms.push(t.elapsed().as_secs_f64() * 1e3);
        assert_eq!(tr.n_rows(), 1001);
    }

    let (h, d) = (median(harness), median(direct));
    println!("closed-loop PD episode, 1000 steps of 0.01 s, median of {reps}:");
    println!(
        "  harness (FmuEnv, .fmu): {:>10.0} steps/s  ({:.2} us/step)",
        h,
        1e6 / h
    );
    println!(
        "  model crate in-process: {:>10.0} steps/s  ({:.2} us/step)",
        d,
        1e6 / d
    );
    let pv = median(per_var);
    println!(
        "  model crate, per-variable reads (as fmi2GetReal): {:>10.0} steps/s  ({:.2} us/step)",
        pv,
        1e6 / pv
    );
    println!(
        "  harness vs model crate: {:+.1} % time per step",
        (d / h - 1.0) * 100.0
    );
    println!(
        "  harness vs per-variable model reads (FFI + FMU boundary only): {:+.1} %",
        (pv / h - 1.0) * 100.0
    );
    println!("episode reset, median over batches of {n_resets}:");
    println!(
        "  fmi2Reset + setup + 6 parameters + init: {:.2} us",
        median(reset_us)
    );
    println!(
        "  fmi2SetFMUstate (restore a snapshot):    {:.2} us",
        median(restore_us)
    );
    println!(
        "simulate() open loop 10 s (instantiate .. terminate, trace): {:.2} ms",
        median(sim_ms)
    );
}
