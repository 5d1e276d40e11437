//! Physics of the safe model (SPEC §1): conservation laws of torque-free
//! motion, unit quaternion, small-angle double integrator, and agreement of
//! the quaternion integration with an independent Euler-angle integration.

use quadrotor_attitude::model::{Model, Params};

/// Rotates body vector `v` into the world frame: q v q*.
fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let r = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    std::array::from_fn(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn tumbling(omega0: [f64; 3]) -> Model {
    let p = Params {
        ixx: 7.5e-3,
        iyy: 1.0e-2,
        izz: 1.3e-2,
        phi0: 0.3,
        theta0: -0.4,
        psi0: 1.0,
        p0: omega0[0],
        q0: omega0[1],
        r0: omega0[2],
        ..Params::default()
    };
    Model::new(p).unwrap()
}

#[test]
fn torque_free_motion_conserves_energy_and_angular_momentum() {
    for omega0 in [[0.8, -0.4, 0.6], [1.0, 0.1, -0.9], [0.05, 1.0, 0.05]] {
        let mut m = tumbling(omega0);
        let pr = *m.params();
        let inertia = [pr.ixx, pr.iyy, pr.izz];
        let energy = |m: &Model| {
            let w = m.rates();
            0.5 * (0..3).map(|i| inertia[i] * w[i] * w[i]).sum::<f64>()
        };
        let l_world = |m: &Model| {
            let w = m.rates();
            rotate(
                m.quaternion(),
                [inertia[0] * w[0], inertia[1] * w[1], inertia[2] * w[2]],
            )
        };
        let (e0, l0) = (energy(&m), l_world(&m));
        let (mut max_de, mut max_dl, mut max_dlv) = (0.0f64, 0.0f64, 0.0f64);
        for _ in 0..1000 {
            m.do_step(0.01).unwrap();
            let (e, l) = (energy(&m), l_world(&m));
            max_de = max_de.max(((e - e0) / e0).abs());
            max_dl = max_dl.max(((norm(l) - norm(l0)) / norm(l0)).abs());
            let dv = [l[0] - l0[0], l[1] - l0[1], l[2] - l0[2]];
            max_dlv = max_dlv.max(norm(dv) / norm(l0));
        }
        println!("omega0 {omega0:?}: rel drift energy {max_de:.2e}, |L| {max_dl:.2e}, L_world {max_dlv:.2e}");
        assert!(max_de < 1e-9, "energy drift {max_de}");
        assert!(max_dl < 1e-9, "|L| drift {max_dl}");
        // The world-frame vector itself (tests the quaternion kinematics too).
        assert!(max_dlv < 1e-8, "L_world drift {max_dlv}");
    }
}

#[test]
fn quaternion_stays_unit() {
    let mut m = tumbling([3.0, -2.0, 5.0]);
    m.set_u([1.0, -0.7, 0.4]).unwrap();
    for k in 0..2000 {
        if k % 100 == 0 {
            m.set_u([(k as f64).sin(), (k as f64).cos(), -0.3]).unwrap();
        }
        m.do_step(0.01).unwrap();
        let q = m.quaternion();
        let n = (q.iter().map(|x| x * x).sum::<f64>()).sqrt();
        assert!((n - 1.0).abs() < 1e-14, "|q| = {n}");
    }
}

#[test]
fn single_axis_constant_torque_is_exactly_a_double_integrator() {
    let mut m = Model::new(Params::default()).unwrap();
    m.set_u([0.1, 0.0, 0.0]).unwrap();
    let alpha = 0.1 * 0.2 / 7.5e-3;
    let mut max_err = 0.0f64;
    for k in 1..=100 {
        m.do_step(0.01).unwrap();
        let t = k as f64 * 0.01;
        let [phi, theta, psi] = m.euler();
        assert!((m.rates()[0] - alpha * t).abs() < 1e-12);
        max_err = max_err.max(wrap(phi - 0.5 * alpha * t * t).abs());
        assert_eq!((theta, psi), (0.0, 0.0));
    }
    println!("single axis: max |phi - alpha t^2 / 2| = {max_err:.2e}");
    assert!(max_err < 1e-10, "{max_err}");
}

#[test]
fn small_angles_constant_torque_match_the_double_integrator() {
    let u = [0.002, -0.003, 0.004];
    let mut m = Model::new(Params::default()).unwrap();
    m.set_u(u).unwrap();
    let p = *m.params();
    let alpha = [
        p.tau_max_x * u[0] / p.ixx,
        p.tau_max_y * u[1] / p.iyy,
        p.tau_max_z * u[2] / p.izz,
    ];
    for k in 1..=100 {
        m.do_step(0.01).unwrap();
        let t = k as f64 * 0.01;
        let eta = m.euler();
        let w = m.rates();
        let x: [f64; 3] = std::array::from_fn(|i| 0.5 * alpha[i] * t * t);
        let v: [f64; 3] = std::array::from_fn(|i| alpha[i] * t);
        // What differs from the double integrator is second order in the
        // small quantities: Euler-angle composition (~ angle^2) and the
        // gyroscopic coupling (~ rate^2 · t).
        let (xn, vn) = (
            x.iter().map(|a| a * a).sum::<f64>(),
            v.iter().map(|a| a * a).sum::<f64>(),
        );
        for i in 0..3 {
            assert!(
                (eta[i] - x[i]).abs() <= xn,
                "axis {i} t={t}: {} vs {}",
                eta[i],
                x[i]
            );
            assert!(
                (w[i] - v[i]).abs() <= 2.0 * vn * t,
                "axis {i} t={t}: {} vs {}",
                w[i],
                v[i]
            );
            assert!((eta[i] - x[i]).abs() <= 0.05 * x[i].abs(), "axis {i} t={t}");
        }
    }
}

/// Independent reference: RK4 on the ZYX Euler-angle kinematics
/// (φ̇ = p + (q sφ + r cφ) tθ, θ̇ = q cφ − r sφ, ψ̇ = (q sφ + r cφ)/cθ) and
/// Euler's equations, with a much smaller step.
fn euler_rhs(x: [f64; 6], p: &Params, tau: [f64; 3]) -> [f64; 6] {
    let [phi, theta, _psi, wp, wq, wr] = x;
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    [
        wp + (wq * sf + wr * cf) * st / ct,
        wq * cf - wr * sf,
        (wq * sf + wr * cf) / ct,
        ((p.iyy - p.izz) * wq * wr + tau[0]) / p.ixx,
        ((p.izz - p.ixx) * wp * wr + tau[1]) / p.iyy,
        ((p.ixx - p.iyy) * wp * wq + tau[2]) / p.izz,
    ]
}

fn wrap(a: f64) -> f64 {
    let mut a = a % (2.0 * std::f64::consts::PI);
    if a > std::f64::consts::PI {
        a -= 2.0 * std::f64::consts::PI;
    }
    if a <= -std::f64::consts::PI {
        a += 2.0 * std::f64::consts::PI;
    }
    a
}

#[test]
fn euler_outputs_agree_with_independent_euler_angle_integration() {
    let p = Params {
        phi0: 0.3,
        theta0: -0.2,
        psi0: 0.5,
        p0: 0.4,
        q0: -0.6,
        r0: 0.8,
        ..Params::default()
    };
    let mut m = Model::new(p).unwrap();
    let mut x = [p.phi0, p.theta0, p.psi0, p.p0, p.q0, p.r0];
    let h = 1e-4;
    let mut max_err = 0.0f64;
    for k in 0..200 {
        // inputs change every communication step (held within it), beyond the clip at times
        let t = k as f64 * 0.01;
        let u = [0.3 * (3.0 * t).sin(), -0.2 + 0.1 * t, 1.4 * (2.0 * t).cos()];
        m.set_u(u).unwrap();
        let tau = [
            p.tau_max_x * u[0].clamp(-1.0, 1.0),
            p.tau_max_y * u[1].clamp(-1.0, 1.0),
            p.tau_max_z * u[2].clamp(-1.0, 1.0),
        ];
        m.do_step(0.01).unwrap();
        for _ in 0..100 {
            let k1 = euler_rhs(x, &p, tau);
            let k2 = euler_rhs(std::array::from_fn(|i| x[i] + 0.5 * h * k1[i]), &p, tau);
            let k3 = euler_rhs(std::array::from_fn(|i| x[i] + 0.5 * h * k2[i]), &p, tau);
            let k4 = euler_rhs(std::array::from_fn(|i| x[i] + h * k3[i]), &p, tau);
            x = std::array::from_fn(|i| {
                x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
        }
        let e = m.euler();
        let w = m.rates();
        for i in 0..3 {
            max_err = max_err.max(wrap(e[i] - x[i]).abs());
            max_err = max_err.max((w[i] - x[3 + i]).abs());
        }
    }
    println!("max |quaternion model - Euler-angle reference| over 2 s: {max_err:.2e}");
    assert!(max_err < 1e-7, "{max_err}");
}

#[test]
fn actuator_clip_and_external_disturbance() {
    let mut m = Model::new(Params::default()).unwrap();
    m.set_u([3.0, -3.0, 0.5]).unwrap();
    m.set_d([0.1, 0.0, -0.2]).unwrap();
    let tau = m.torque();
    assert_eq!(tau, [0.2 * (1.0 + 0.1), -0.2, 0.1 * (0.5 - 0.2)]);
    assert!(m.set_u([f64::NAN, 0.0, 0.0]).is_err());
    assert_eq!(m.u(), [3.0, -3.0, 0.5], "refused value is not stored");
    assert!(m.do_step(0.0).is_err() && m.do_step(-1.0).is_err() && m.do_step(f64::NAN).is_err());
    assert_eq!(m.time(), 0.0);
}

#[test]
fn step_size_does_not_change_the_trajectory_beyond_roundoff() {
    // The sub-step grid is the same for H = 0.005, 0.01, 0.02 (internal 0.0025).
    let run = |h: f64| {
        let mut m = tumbling([0.5, -0.5, 1.0]);
        m.set_u([0.3, -0.2, 0.1]).unwrap();
        let n = (1.0 / h).round() as usize;
        for _ in 0..n {
            m.do_step(h).unwrap();
        }
        m.outputs()
    };
    let a = run(0.02);
    for h in [0.005, 0.01] {
        let b = run(h);
        for i in 0..9 {
            assert!(
                (a[i] - b[i]).abs() < 1e-12,
                "h={h} output {i}: {} vs {}",
                a[i],
                b[i]
            );
        }
    }
}

/// FNV-1a over the bits of every output (phi..tau_z) at every communication
/// point of three 5 s runs that exercise every path of the ideal plant
/// (tumbling, inputs beyond the clip changing every step, an external
/// disturbance, random and periodic modes, a hold grid off the step grid).
fn ideal_plant_fingerprint() -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    use quadrotor_attitude::model::DisturbanceMode;
    let base = Params {
        phi0: 0.5,
        theta0: -0.3,
        psi0: 2.9,
        p0: 0.8,
        q0: -1.1,
        r0: 2.0,
        ..Params::default()
    };
    let variants = [
        base,
        Params {
            disturbance_mode: DisturbanceMode::Random,
            disturbance_std: 0.2,
            disturbance_hold: 0.013,
            disturbance_seed: 5,
            disturbance_start: 0.777,
            ..base
        },
        Params {
            disturbance_mode: DisturbanceMode::Periodic,
            periodic_amplitude: 0.4,
            periodic_frequency: 1.7,
            disturbance_start: 1.5,
            ..base
        },
    ];
    for (j, p) in variants.into_iter().enumerate() {
        let mut m = Model::new(p).unwrap();
        for k in 0..500 {
            let t = k as f64 * 0.01;
            m.set_u([1.7 * (3.0 * t).sin(), -0.4 + 0.1 * t, 0.9 * (5.0 * t).cos()])
                .unwrap();
            m.set_d([0.02 * j as f64, -0.01, 0.0]).unwrap();
            m.do_step(if j == 1 { 0.005 } else { 0.01 }).unwrap();
            if j == 1 {
                m.do_step(0.005).unwrap();
            }
            for y in &m.outputs()[..9] {
                eat(*y);
            }
        }
    }
    h
}

/// The new actuator and sensor parameters at their defaults leave the ideal
/// plant's trajectory bit for bit as before they existed (the fingerprint
/// was recorded with the model of commit f66f686).
#[test]
fn defaults_reproduce_the_ideal_plant_bit_for_bit() {
    assert_eq!(ideal_plant_fingerprint(), 0xe60b_722e_9260_41b8);
}

// ----- the real loop: dead time, lag, sensor noise ---------------------------

use quadrotor_attitude::model::{DisturbanceMode, OUT_PHI, OUT_PHI_MEAS, OUT_TAU_X};

/// The bits of the six true-state outputs.
fn state_bits(m: &Model) -> [u64; 6] {
    let y = m.outputs();
    std::array::from_fn(|i| y[OUT_PHI + i].to_bits())
}

/// A command sequence that changes every step, beyond the clip at times.
fn command(k: usize) -> [f64; 3] {
    let t = k as f64 * 0.01;
    [
        1.3 * (7.0 * t).sin(),
        0.5 * (3.0 * t).cos() - 0.2,
        0.8 * (11.0 * t).sin(),
    ]
}

#[test]
fn measured_outputs_equal_the_true_ones_bit_for_bit_without_noise() {
    let mut m = tumbling([0.5, -0.7, 2.0]);
    for k in 0..300 {
        m.set_u(command(k)).unwrap();
        m.do_step(0.01).unwrap();
        let y = m.outputs();
        for i in 0..6 {
            assert_eq!(y[OUT_PHI + i].to_bits(), y[OUT_PHI_MEAS + i].to_bits());
        }
    }
}

/// With T_d a multiple of the communication step, the delayed plant is the
/// undelayed plant driven by the command sequence shifted by T_d / dt steps
/// (zeros first), bit for bit: the same sub-steps, the same command on each.
#[test]
fn dead_time_shifts_the_command_sequence_bit_for_bit() {
    for (td, dt, shift) in [(0.02, 0.01, 2), (0.03, 0.005, 6), (0.01, 0.01, 1)] {
        let p = Params {
            phi0: 0.4,
            q0: -0.6,
            r0: 1.2,
            ..Params::default()
        };
        let mut delayed = Model::new(Params {
            actuator_dead_time: td,
            ..p
        })
        .unwrap();
        let mut reference = Model::new(p).unwrap();
        for k in 0..600 {
            delayed.set_u(command(k)).unwrap();
            reference
                .set_u(if k >= shift {
                    command(k - shift)
                } else {
                    [0.0; 3]
                })
                .unwrap();
            // the torque in force now: the command issued T_d ago
            assert_eq!(
                delayed.torque().map(f64::to_bits),
                reference.torque().map(f64::to_bits),
                "T_d {td}, dt {dt}, step {k}"
            );
            delayed.do_step(dt).unwrap();
            reference.do_step(dt).unwrap();
            assert_eq!(
                state_bits(&delayed),
                state_bits(&reference),
                "T_d {td}, step {k}"
            );
        }
    }
}

/// Single axis, piecewise-constant delayed command: p(t) = α ∫ u_d and
/// φ(t) = α ∫∫ u_d are polynomials of degree ≤ 2 between switch times, which
/// RK4 integrates exactly, so a dead time off every grid (0.0237 s: not a
/// multiple of the step, of the 0.0025 s internal step) is exact to round-off
/// only because the sub-steps are cut at the switch times t_k + T_d.
#[test]
fn dead_time_off_the_grid_is_exact() {
    let td = 0.0237;
    let dt = 0.01;
    let mut m = Model::new(Params {
        actuator_dead_time: td,
        ..Params::default()
    })
    .unwrap();
    let alpha = 0.2 / 7.5e-3;
    let u = |k: usize| 0.9 * (0.37 * k as f64).sin();
    // analytic: u_d switches to u(k) at k·dt + T_d
    let exact = |t: f64| {
        let (mut p, mut phi) = (0.0, 0.0);
        let mut k = 0;
        let mut s = td;
        while s < t {
            let e = ((k + 1) as f64 * dt + td).min(t);
            let h = e - s;
            phi += p * h + 0.5 * alpha * u(k) * h * h;
            p += alpha * u(k) * h;
            s = e;
            k += 1;
        }
        (phi, p)
    };
    let mut max_err = 0.0f64;
    for k in 0..200 {
        m.set_u([u(k), 0.0, 0.0]).unwrap();
        m.do_step(dt).unwrap();
        let (phi, p) = exact((k + 1) as f64 * dt);
        max_err = max_err.max((m.rates()[0] - p).abs());
        max_err = max_err.max((m.euler()[0] - phi).abs());
    }
    println!("dead time 0.0237 s: max |model - exact| = {max_err:.2e}");
    assert!(max_err < 1e-12, "{max_err}");
}

fn real_loop_run(p: Params, dt: f64, t_end: f64) -> Vec<(f64, [f64; 15])> {
    let mut m = Model::new(p).unwrap();
    let per = (0.01 / dt).round() as usize;
    let n = (t_end / dt).round() as usize;
    let mut out = vec![(m.time(), m.outputs())];
    for j in 0..n {
        // the command changes every 0.01 s whatever the communication step
        m.set_u(command(j / per)).unwrap();
        m.do_step(dt).unwrap();
        out.push((m.time(), m.outputs()));
    }
    out
}

fn deployment(p: Params) -> Params {
    Params {
        actuator_dead_time: 0.0237,
        actuator_time_constant: 0.03,
        sensor_noise_angle: 0.2 * std::f64::consts::PI / 180.0,
        sensor_noise_rate: 0.01,
        sensor_noise_seed: 17,
        ..p
    }
}

/// Dead time and lag off every grid: the same trajectory at communication
/// steps 0.01 and 0.005 (to round-off: the two accumulate time differently).
#[test]
fn dead_time_and_lag_do_not_depend_on_the_communication_step() {
    let p = deployment(Params {
        phi0: 0.5,
        theta0: -0.2,
        p0: 1.0,
        r0: -0.5,
        ..Params::default()
    });
    for p in [
        p,
        Params {
            actuator_time_constant: 0.0,
            ..p
        },
        Params {
            actuator_dead_time: 0.0,
            ..p
        },
    ] {
        let coarse = real_loop_run(p, 0.01, 3.0);
        let fine = real_loop_run(p, 0.005, 3.0);
        let mut max_d = 0.0f64;
        for (k, (t, y)) in coarse.iter().enumerate() {
            let (tf, yf) = &fine[2 * k];
            assert!((t - tf).abs() < 1e-12);
            for i in 0..15 {
                max_d = max_d.max((y[i] - yf[i]).abs());
            }
        }
        println!(
            "T_d {} T {}: max |dt 0.01 - dt 0.005| = {max_d:.2e}",
            p.actuator_dead_time, p.actuator_time_constant
        );
        assert!(max_d < 1e-11, "{max_d}");
    }
}

/// The lag's step response is the analytic first-order one: a(t) = u (1 −
/// e^{−t/T}) (the torque output, to round-off) and p(t) = α u (t − T (1 −
/// e^{−t/T})) (RK4 on the exact a, to integration accuracy); after a dead
/// time, the same response shifted by it.
#[test]
fn lag_step_response_is_the_analytic_first_order_one() {
    for td in [0.0, 0.0237] {
        let t_lag = 0.03;
        let mut m = Model::new(Params {
            actuator_time_constant: t_lag,
            actuator_dead_time: td,
            ..Params::default()
        })
        .unwrap();
        let u = 0.5;
        let alpha = 0.2 / 7.5e-3;
        m.set_u([u, 0.0, 0.0]).unwrap();
        assert_eq!(m.torque(), [0.0; 3], "a(0) = 0");
        let (mut err_a, mut err_p) = (0.0f64, 0.0f64);
        for k in 1..=100 {
            m.do_step(0.01).unwrap();
            let s = (k as f64 * 0.01 - td).max(0.0);
            let a = u * (1.0 - (-s / t_lag).exp());
            err_a = err_a.max((m.outputs()[OUT_TAU_X] / 0.2 - a).abs());
            err_p = err_p
                .max((m.rates()[0] - alpha * u * (s - t_lag * (1.0 - (-s / t_lag).exp()))).abs());
        }
        println!("lag T = 0.03, T_d {td}: max |a - exact| {err_a:.2e}, |p - exact| {err_p:.2e}");
        assert!(err_a < 1e-14, "{err_a}");
        // p reaches α u ≈ 13 rad/s·s: RK4 with dt/T = 0.08 keeps 1e-9 relative
        assert!(err_p < 1e-9 * alpha * u, "{err_p}");
    }
}

/// At rest the true state is exactly 0, so the measured outputs are the
/// noise itself: reproducible, the same at every communication step, held
/// on its own grid, with the right mean and σ, and unaffected by the
/// disturbance generator's seed.
#[test]
fn sensor_noise_is_reproducible_step_independent_and_gaussian() {
    let (sa, sr) = (0.003, 0.01);
    let p = Params {
        sensor_noise_angle: sa,
        sensor_noise_rate: sr,
        sensor_noise_seed: 99,
        ..Params::default()
    };
    let rest = |p: Params, dt: f64, t_end: f64| {
        let mut m = Model::new(p).unwrap();
        let n = (t_end / dt).round() as usize;
        let mut out = vec![m.outputs()];
        for _ in 0..n {
            m.do_step(dt).unwrap();
            out.push(m.outputs());
        }
        out
    };
    let a = rest(p, 0.01, 100.0);
    assert_eq!(
        a.iter().map(|y| y.map(f64::to_bits)).collect::<Vec<_>>(),
        rest(p, 0.01, 100.0)
            .iter()
            .map(|y| y.map(f64::to_bits))
            .collect::<Vec<_>>(),
        "reproducible"
    );
    let fine = rest(p, 0.005, 2.0);
    let coarse = rest(p, 0.02, 2.0);
    for (k, y) in coarse.iter().enumerate() {
        assert_eq!(
            y.map(f64::to_bits),
            fine[4 * k].map(f64::to_bits),
            "t = {}",
            0.02 * k as f64
        );
        assert_eq!(y.map(f64::to_bits), a[2 * k].map(f64::to_bits));
    }
    // held over a hold interval: t = 0.010 and 0.015 share one
    assert_eq!(fine[2][OUT_PHI_MEAS], fine[3][OUT_PHI_MEAS]);
    assert_ne!(fine[3][OUT_PHI_MEAS], fine[4][OUT_PHI_MEAS]);
    // statistics over 10001 samples per channel
    let n = a.len() as f64;
    let mut z = vec![[0.0; 6]; a.len()];
    for (k, y) in a.iter().enumerate() {
        for c in 0..6 {
            z[k][c] = y[OUT_PHI_MEAS + c] / if c < 3 { sa } else { sr };
        }
        assert_eq!(&y[..6], &[0.0; 6], "the true state stays at rest");
    }
    for c in 0..6 {
        let mean = z.iter().map(|r| r[c]).sum::<f64>() / n;
        let sd = (z.iter().map(|r| (r[c] - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        println!("channel {c}: mean {mean:+.4} σ, sd {sd:.4} σ");
        assert!(mean.abs() < 4.0 / n.sqrt(), "channel {c}: mean {mean}");
        assert!((sd - 1.0).abs() < 0.04, "channel {c}: sd {sd}");
        for c2 in 0..c {
            let r = z.iter().map(|r| r[c] * r[c2]).sum::<f64>() / n;
            assert!(
                r.abs() < 4.0 / n.sqrt(),
                "channels {c}, {c2} correlate: {r}"
            );
        }
    }
    // the disturbance generator's seed does not touch the noise; the same
    // seed in both generators gives unrelated streams
    let with_disturbance = |seed: i32| {
        let mut m = Model::new(Params {
            disturbance_mode: DisturbanceMode::Random,
            disturbance_std: 1.0,
            disturbance_seed: seed,
            sensor_noise_seed: 99,
            ..p
        })
        .unwrap();
        let mut noise = Vec::new();
        let mut dist = Vec::new();
        for _ in 0..2000 {
            m.do_step(0.01).unwrap();
            let y = m.outputs();
            noise.push(std::array::from_fn::<(f64, f64), 6, _>(|c| {
                (y[OUT_PHI_MEAS + c] - y[OUT_PHI + c], y[OUT_PHI + c])
            }));
            dist.push(m.disturbance(m.time()));
        }
        (noise, dist)
    };
    let (n1, d1) = with_disturbance(1);
    let (n2, _) = with_disturbance(2);
    let (_, d99) = with_disturbance(99);
    for k in 0..n1.len() {
        for c in 0..6 {
            // meas − true recovers σ·z to the round-off of the (different)
            // true states: a few ulps of them
            let ((x1, t1), (x2, t2)) = (n1[k][c], n2[k][c]);
            // (φ and ψ modulo 2π: the measured angle may wrap where the true one did not)
            let tol = 8.0 * f64::EPSILON * (1.0 + t1.abs() + t2.abs());
            let z = a[k + 1][OUT_PHI_MEAS + c];
            for d in [x1 - x2, x1 - z] {
                let d = if c == 0 || c == 2 { wrap(d) } else { d };
                assert!(d.abs() <= tol, "step {k} channel {c}: {d}");
            }
        }
    }
    assert_ne!(d1, d99);
    let r = (0..d99.len())
        .map(|k| d99[k][0] * a[k + 1][OUT_PHI_MEAS] / sa)
        .sum::<f64>()
        / d99.len() as f64;
    assert!(
        r.abs() < 0.1,
        "noise and disturbance of the same seed correlate: {r}"
    );
    assert!((0..d99.len()).all(|k| d99[k][0] != a[k + 1][OUT_PHI_MEAS] / sa));
}

#[test]
fn measured_angles_are_wrapped_like_the_true_ones() {
    let mut m = Model::new(Params {
        phi0: std::f64::consts::PI - 1e-4,
        psi0: -std::f64::consts::PI + 1e-4,
        sensor_noise_angle: 0.5,
        ..Params::default()
    })
    .unwrap();
    let mut wrapped = 0;
    for _ in 0..200 {
        m.do_step(0.01).unwrap();
        let y = m.outputs();
        for i in [0, 2] {
            let x = y[OUT_PHI_MEAS + i];
            assert!(
                x > -std::f64::consts::PI && x <= std::f64::consts::PI,
                "{x}"
            );
            if (x - y[OUT_PHI + i]).abs() > std::f64::consts::PI {
                wrapped += 1;
            }
        }
    }
    assert!(wrapped > 50, "{wrapped}");
}
