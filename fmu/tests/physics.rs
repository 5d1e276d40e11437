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
