//! The built-in disturbance generator (SPEC §1): random mode independent of
//! the communication step, seeded; periodic mode per formula, zero before
//! disturbance_start.

use std::f64::consts::PI;

use quadrotor_attitude::model::{DisturbanceMode, Model, Params, NUM_OUTPUTS};

fn random_params(seed: i32) -> Params {
    Params {
        disturbance_mode: DisturbanceMode::Random,
        disturbance_std: 0.3,
        disturbance_seed: seed,
        ..Params::default()
    }
}

/// (time, torque, outputs) at every communication point up to 2 s.
fn run(p: Params, h: f64) -> Vec<(f64, [f64; 3], [f64; NUM_OUTPUTS])> {
    let mut m = Model::new(p).unwrap();
    let n = (2.0 / h).round() as usize;
    let mut out = vec![(m.time(), m.torque(), m.outputs())];
    for _ in 0..n {
        m.do_step(h).unwrap();
        out.push((m.time(), m.torque(), m.outputs()));
    }
    out
}

#[test]
fn random_mode_is_the_same_at_steps_0_005_0_01_0_02() {
    let p = random_params(11);
    same_at_all_steps(p);
    // a hold grid that is not aligned with any communication grid (sub-steps are cut at its boundaries)
    same_at_all_steps(Params {
        disturbance_hold: 0.013,
        disturbance_start: 0.4567,
        ..p
    });
    // the disturbance is really there and varies per hold interval (0.01 s)
    let fine = run(p, 0.005);
    let distinct: std::collections::BTreeSet<u64> =
        fine.iter().map(|(_, tau, _)| tau[0].to_bits()).collect();
    assert!(distinct.len() > 150, "{}", distinct.len());
    // within one hold interval the value is held
    assert_eq!(fine[2].1, fine[3].1); // t = 0.010 and 0.015
}

/// Same disturbance (bit for bit) and same trajectory at all three steps.
/// The trajectories agree to round-off only: the steps accumulate time
/// differently (1e-16 s), which the random torque amplifies to ~1e-12 by 2 s.
fn same_at_all_steps(p: Params) {
    let coarse = run(p, 0.02);
    for h in [0.005, 0.01] {
        let fine = run(p, h);
        let stride = (0.02 / h).round() as usize;
        for (k, (t, tau, y)) in coarse.iter().enumerate() {
            let (tf, tauf, yf) = &fine[k * stride];
            assert!((t - tf).abs() < 1e-12);
            assert_eq!(tau, tauf, "h={h}, t={t}: disturbance differs");
            for i in 0..9 {
                assert!(
                    (y[i] - yf[i]).abs() < 1e-10 * y[i].abs().max(1.0),
                    "h={h}, t={t}, output {i}: {} vs {}",
                    y[i],
                    yf[i]
                );
            }
        }
    }
}

#[test]
fn another_seed_gives_another_sequence() {
    let a = Model::new(random_params(1)).unwrap();
    let b = Model::new(random_params(2)).unwrap();
    let differ = (0..200)
        .filter(|k| a.disturbance(*k as f64 * 0.01) != b.disturbance(*k as f64 * 0.01))
        .count();
    assert_eq!(differ, 200);
    let a2 = Model::new(random_params(1)).unwrap();
    for k in 0..200 {
        assert_eq!(
            a.disturbance(k as f64 * 0.01),
            a2.disturbance(k as f64 * 0.01)
        );
    }
}

#[test]
fn random_values_depend_only_on_seed_interval_and_axis() {
    let p = random_params(5);
    let a = Model::new(p).unwrap();
    // a model started elsewhere sees the same grid anchored at t = 0
    let b = Model::with_start_time(p, 0.737).unwrap();
    for k in 74..300 {
        let t = k as f64 * 0.01 + 0.004;
        assert_eq!(a.disturbance(t), b.disturbance(t));
    }
    // axes are different streams; statistics match N(0, std^2)
    let n = 5000;
    let vals: Vec<[f64; 3]> = (0..n)
        .map(|k| a.disturbance(k as f64 * 0.01 + 0.005))
        .collect();
    for axis in 0..3 {
        let mean = vals.iter().map(|v| v[axis]).sum::<f64>() / n as f64;
        let var = vals.iter().map(|v| (v[axis] - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "axis {axis} mean {mean}");
        assert!(
            (var.sqrt() - 0.3).abs() < 0.02,
            "axis {axis} std {}",
            var.sqrt()
        );
    }
    assert!(vals.iter().filter(|v| v[0] == v[1]).count() == 0);
}

#[test]
fn random_mode_is_zero_before_disturbance_start() {
    let p = Params {
        disturbance_start: 0.5,
        ..random_params(3)
    };
    let m = Model::new(p).unwrap();
    for k in 0..50 {
        assert_eq!(m.disturbance(k as f64 * 0.01), [0.0; 3]);
    }
    assert_ne!(m.disturbance(0.5), [0.0; 3]);
    // and the state does not move before it (u = 0)
    let mut m = m;
    for _ in 0..50 {
        m.do_step(0.01).unwrap();
    }
    assert_eq!(m.rates(), [0.0; 3]);
    m.do_step(0.01).unwrap();
    assert_ne!(m.rates(), [0.0; 3]);
}

#[test]
fn periodic_mode_matches_its_formula_and_is_zero_before_onset() {
    let (a, f, t_on) = (0.7, 1.3, 0.5);
    let p = Params {
        disturbance_mode: DisturbanceMode::Periodic,
        periodic_amplitude: a,
        periodic_frequency: f,
        disturbance_start: t_on,
        ..Params::default()
    };
    let mut m = Model::new(p).unwrap();
    for _ in 0..300 {
        let t = m.time();
        let expect = if t >= t_on {
            a * (2.0 * PI * f * (t - t_on)).sin()
        } else {
            0.0
        };
        let d = m.disturbance(t);
        assert_eq!(d, [expect; 3], "t = {t}");
        let tau = m.torque();
        assert_eq!(tau, [0.2 * expect, 0.2 * expect, 0.1 * expect]);
        if t < t_on {
            assert_eq!(m.rates(), [0.0; 3], "no motion before the onset");
        }
        m.do_step(0.01).unwrap();
    }
    // the response after onset agrees with integrating the formula:
    // p(t) = tau_max_x/Ixx * A/(2 pi f) * (1 - cos(2 pi f (t - t_on))) for a single axis at rest
    let mut m = Model::new(Params {
        tau_max_y: 0.0,
        tau_max_z: 0.0,
        ..p
    })
    .unwrap();
    for _ in 0..300 {
        m.do_step(0.01).unwrap();
    }
    let t = m.time();
    let w = 2.0 * PI * f;
    let expect_p = 0.2 / 7.5e-3 * a / w * (1.0 - (w * (t - t_on)).cos());
    assert!(
        (m.rates()[0] - expect_p).abs() < 1e-9,
        "{} vs {expect_p}",
        m.rates()[0]
    );
}
