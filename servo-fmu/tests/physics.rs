//! The servo's physics against closed forms: free deceleration under
//! viscous + back-EMF damping (the exact exponential), Coulomb deceleration
//! to a stop at the analytic time and angle, stiction holding below τ_c and
//! breaking away above it (to the analytic terminal-speed approach), the
//! dead zone, the saturation; step-size independence; the sensor noise.

use servo_motor::model::{Model, Params, OUT_TAU_MOTOR};

/// The total linear damping rate c = (b + K²/R)/J [1/s].
fn rate(p: &Params) -> f64 {
    (p.b + p.k * p.k / p.r) / p.j
}

fn run(m: &mut Model, h: f64, t: f64) {
    let n = (t / h).round() as usize;
    for _ in 0..n {
        m.do_step(h).unwrap();
    }
}

#[test]
fn free_deceleration_is_the_exact_exponential() {
    let p = Params {
        tau_c: 0.0,
        omega0: 20.0,
        theta0: 0.5,
        ..Params::default()
    };
    let c = rate(&p);
    let mut m = Model::new(p).unwrap();
    for k in 1..=10 {
        run(&mut m, 0.01, 0.1);
        let t = 0.1 * k as f64;
        let w = 20.0 * (-c * t).exp();
        let th = 0.5 + 20.0 / c * (1.0 - (-c * t).exp());
        assert!(
            (m.omega() - w).abs() < 1e-10 * 20.0,
            "t={t}: {} vs {w}",
            m.omega()
        );
        assert!(
            (m.theta() - th).abs() < 1e-10,
            "t={t}: {} vs {th}",
            m.theta()
        );
    }
}

#[test]
fn coulomb_friction_stops_the_shaft_at_the_analytic_time_and_angle_and_it_stays_stuck() {
    let p = Params {
        omega0: 5.0,
        ..Params::default()
    };
    let c = rate(&p);
    let a = p.tau_c / (p.j * c); // ω offset of the friction term
                                 // ω(t) = (ω0 + a) e^{−ct} − a, zero at t* = ln(1 + ω0/a)/c
    let t_stop = (1.0 + 5.0 / a).ln() / c;
    let th_stop = (5.0 + a) / c * (1.0 - (-c * t_stop).exp()) - a * t_stop;
    let mut m = Model::new(p).unwrap();
    let mut stopped_at = None;
    for k in 1..=300 {
        m.do_step(0.01).unwrap();
        if m.omega() == 0.0 && stopped_at.is_none() {
            stopped_at = Some(k as f64 * 0.01);
        }
        if stopped_at.is_some() {
            assert_eq!(m.omega(), 0.0, "stuck shafts stay stuck (no chatter)");
        }
    }
    let s = stopped_at.expect("the shaft stops");
    assert!(
        s >= t_stop && s < t_stop + 0.01,
        "stopped in the step containing {t_stop}: {s}"
    );
    assert!(
        (m.theta() - th_stop).abs() < 1e-10,
        "{} vs {th_stop}",
        m.theta()
    );
}

#[test]
fn stiction_holds_below_tau_c_and_breaks_away_above() {
    // Load torque 0.9 τ_c, no command: the shaft does not move at all.
    let p = Params {
        theta0: 0.25,
        ..Params::default()
    };
    let mut m = Model::new(p).unwrap();
    m.set_tau_load(0.9 * p.tau_c).unwrap();
    run(&mut m, 0.01, 1.0);
    assert_eq!((m.theta(), m.omega()), (0.25, 0.0));
    // A motor torque just below τ_c (above the dead zone) holds as well.
    let v_hold = 0.99 * p.tau_c * p.r / p.k; // K·V/R = 0.99 τ_c
    let u = v_hold / p.v_max + p.dead_zone;
    m.set_tau_load(0.0).unwrap();
    m.set_u(u).unwrap();
    assert!((m.outputs()[OUT_TAU_MOTOR] - 0.99 * p.tau_c).abs() < 1e-15);
    run(&mut m, 0.01, 1.0);
    assert_eq!((m.theta(), m.omega()), (0.25, 0.0));

    // Load torque 1.5 τ_c: breaks away backwards, ω → ω∞(1 − e^{−ct}).
    let mut m = Model::new(p).unwrap();
    m.set_tau_load(1.5 * p.tau_c).unwrap();
    let c = rate(&p);
    let w_inf = -(0.5 * p.tau_c) / (p.j * c);
    for k in 1..=10 {
        run(&mut m, 0.01, 0.1);
        let t = 0.1 * k as f64;
        let w = w_inf * (1.0 - (-c * t).exp());
        assert!((m.omega() - w).abs() < 1e-10, "t={t}: {} vs {w}", m.omega());
        let th = 0.25 + w_inf * (t - (1.0 - (-c * t).exp()) / c);
        assert!((m.theta() - th).abs() < 1e-10);
    }
}

#[test]
fn dead_zone_gives_no_torque_and_is_continuous_outside() {
    let p = Params {
        tau_c: 0.0,
        ..Params::default()
    };
    let mut m = Model::new(p).unwrap();
    for u in [0.05, -0.05, 0.02, 0.0] {
        m.set_u(u).unwrap();
        assert_eq!(m.outputs()[OUT_TAU_MOTOR], 0.0, "u = {u}");
    }
    m.set_u(0.05).unwrap();
    run(&mut m, 0.01, 1.0);
    assert_eq!((m.theta(), m.omega()), (0.0, 0.0));
    m.set_u(0.3).unwrap();
    let expect = p.k * p.v_max * (0.3 - p.dead_zone) / p.r;
    assert!((m.outputs()[OUT_TAU_MOTOR] - expect).abs() < 1e-15);
    m.set_u(-0.3).unwrap();
    assert!((m.outputs()[OUT_TAU_MOTOR] + expect).abs() < 1e-15);
}

#[test]
fn saturation_clips_the_command() {
    let trace = |u: f64| {
        let mut m = Model::new(Params::default()).unwrap();
        m.set_u(u).unwrap();
        let mut th = Vec::new();
        for _ in 0..100 {
            m.do_step(0.01).unwrap();
            th.push(m.theta().to_bits());
        }
        (th, m.outputs()[OUT_TAU_MOTOR])
    };
    assert_eq!(trace(1.0), trace(7.5));
    assert_eq!(trace(-1.0), trace(-1e9));
    let p = Params::default();
    let mut m = Model::new(p).unwrap();
    m.set_u(3.0).unwrap();
    assert_eq!(m.motor_torque(), p.k * p.v_max * (1.0 - p.dead_zone) / p.r);
}

#[test]
fn step_size_does_not_change_the_trajectory_beyond_roundoff() {
    // A drive, a braking command too weak to reverse the shaft (it stops
    // and sticks), a breakaway under load.
    let schedule = |t: f64| -> (f64, f64) {
        match t {
            t if t < 0.1 => (0.6, 0.0),
            t if t < 0.7 => (-0.1, 0.0),
            _ => (0.1, 4e-3),
        }
    };
    let trace = |h: f64| {
        let mut m = Model::new(Params::default()).unwrap();
        let n = (1.2 / h).round() as usize;
        let every = (0.1 / h).round() as usize;
        let mut out = Vec::new();
        for k in 0..n {
            let (u, tl) = schedule(k as f64 * h + 1e-12);
            m.set_u(u).unwrap();
            m.set_tau_load(tl).unwrap();
            m.do_step(h).unwrap();
            if (k + 1) % every == 0 {
                out.push((m.theta(), m.omega()));
            }
        }
        out
    };
    let a = trace(0.01);
    for h in [0.002, 0.005, 0.05, 0.1] {
        let b = trace(h);
        assert_eq!(a.len(), b.len());
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            assert!(
                (x.0 - y.0).abs() < 1e-9 && (x.1 - y.1).abs() < 1e-7,
                "h = {h}, sample {i}: {x:?} vs {y:?}"
            );
        }
    }
    // the braking really stopped the shaft before the breakaway, and the
    // load then turned it backwards
    assert!(a[6].1 == 0.0 && a[11].1 < 0.0, "{a:?}");
}

#[test]
fn sensor_noise_has_its_sigma_its_seed_and_no_step_dependence() {
    let p = Params {
        sensor_noise_theta: 0.01,
        sensor_noise_omega: 0.5,
        sensor_noise_seed: 7,
        ..Params::default()
    };
    let noise = |p: Params, h: f64| {
        let mut m = Model::new(p).unwrap();
        let n = (20.0 / h).round() as usize;
        let every = (0.01 / h).round() as usize;
        let mut out = Vec::new();
        for k in 0..n {
            m.do_step(h).unwrap();
            if (k + 1) % every == 0 {
                let [tm, wm] = m.measured();
                out.push((tm - m.theta(), wm - m.omega()));
            }
        }
        out
    };
    let a = noise(p, 0.01);
    let sd = |v: Vec<f64>| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let s_th = sd(a.iter().map(|x| x.0).collect());
    let s_w = sd(a.iter().map(|x| x.1).collect());
    assert!((s_th / 0.01 - 1.0).abs() < 0.05, "{s_th}");
    assert!((s_w / 0.5 - 1.0).abs() < 0.05, "{s_w}");
    assert_eq!(a, noise(p, 0.005), "the draw is the hold interval's");
    let other = noise(
        Params {
            sensor_noise_seed: 8,
            ..p
        },
        0.01,
    );
    assert_ne!(a, other);
    let quiet = Model::new(Params::default()).unwrap();
    assert_eq!(quiet.measured(), [quiet.theta(), quiet.omega()]);
}
