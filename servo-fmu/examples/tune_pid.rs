//! The grid search behind the servo PID's default gains
//! (`rsddpg_controller::servo`): a 1 rad step from rest on the default
//! plant, driven directly (the FMU is this model behind the C ABI), dt =
//! 0.01 s, 3 s; prints the best gains by 2 % settling time (among those whose final
//! error is below 2e-3 rad, a tenth of the band: the integral must remove
//! the friction offset) and the
//! defaults' result.
//!
//! `cargo run --release -p rsddpg-servo-fmu --example tune_pid`

use rsddpg_controller::{Controller, ServoPid};
use servo_motor::model::{Model, Params};

/// (settling time [s] or +inf, max overshoot [rad], final |e| [rad]).
fn step(pid: &mut ServoPid, params: Params) -> (f64, f64, f64) {
    let mut m = Model::new(params).expect("valid");
    let (dt, n) = (0.01, 300);
    let mut last_out = None;
    let mut over: f64 = 0.0;
    let mut u = [0.0];
    pid.reset();
    for k in 0..=n {
        let e = 1.0 - m.theta();
        over = over.max(-e);
        if e.abs() > 0.02 {
            last_out = Some(k);
        }
        if k == n {
            break;
        }
        pid.act(&[e, m.omega()], &mut u);
        m.set_u(u[0]).expect("finite");
        m.do_step(dt).expect("valid step");
    }
    let ts = match last_out {
        Some(k) if k == n => f64::INFINITY,
        Some(k) => (k + 1) as f64 * dt,
        None => 0.0,
    };
    (ts, over, (1.0 - m.theta()).abs())
}

fn main() {
    let p = Params::default();
    let mut best = Vec::new();
    for kp in [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0] {
        for kd in [0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.8] {
            for ki in [0.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 40.0] {
                let mut c = ServoPid {
                    kp,
                    ki,
                    kd,
                    ..ServoPid::default()
                };
                let (ts, over, fin) = step(&mut c, p);
                // A good PID also removes the friction offset: the final
                // error must be a tenth of the band.
                if fin < 2e-3 {
                    best.push((ts, over, fin, kp, kd, ki));
                }
            }
        }
    }
    best.sort_by(|a, b| a.0.total_cmp(&b.0));
    println!("ts[s]  overshoot[rad]  final|e|[rad]  kp  kd  ki");
    for b in best.iter().take(15) {
        println!(
            "{:.2}  {:.4}  {:.2e}  {}  {}  {}",
            b.0, b.1, b.2, b.3, b.4, b.5
        );
    }
    let (ts, over, fin) = step(&mut ServoPid::default(), p);
    println!("default gains: ts = {ts:.2} s, overshoot {over:.4} rad, final |e| {fin:.2e} rad");
}
