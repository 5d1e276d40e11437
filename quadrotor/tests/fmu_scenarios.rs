//! Every scenario through the real QuadrotorAttitude FMU, for PD and for a
//! small saved policy; the summaries have the fields `evaluate --json`
//! promises.
//!
//! The FMU is [`rsddpg_fixtures::plant_fmu`] (`$RSDDPG_FMU`, else
//! `<workspace>/target/fmu/QuadrotorAttitude.fmu`, built when missing).

use rsddpg_controller::{Activation, Layer, PolicyFile};
use rsddpg_harness::Fmu;
use rsddpg_quadrotor::figures::{record_for_figures, scenario_figures};
use rsddpg_quadrotor::fmu::evaluate;
use rsddpg_quadrotor::scenario::STATE_SCALE;
use rsddpg_quadrotor::sweep::{run_sweep, SweepOptions};
use rsddpg_quadrotor::{ControllerSource, FmuPlant, Scenario, ScenarioOptions};

fn fmu() -> Fmu {
    FmuPlant::open_fmu(&rsddpg_fixtures::plant_fmu()).unwrap()
}

/// A one-layer policy u = tanh(W·(x/c)) with W = −(Kp, Kd)·c: PD through
/// a tanh, small enough to write by hand.
fn tiny_policy_file() -> PolicyFile {
    let kp = [2.4, 2.4, 8.32];
    let kd = [0.6, 0.6, 2.08];
    let mut w = vec![0.0f32; 3 * 6];
    for i in 0..3 {
        w[i * 6 + i] = (-kp[i] * STATE_SCALE[i]) as f32;
        w[i * 6 + i + 3] = (-kd[i] * STATE_SCALE[i + 3]) as f32;
    }
    PolicyFile {
        format: rsddpg_controller::policy::FORMAT.into(),
        obs_scale: STATE_SCALE.to_vec(),
        layers: vec![Layer {
            inputs: 6,
            outputs: 3,
            activation: Activation::Tanh,
            weights: w,
            bias: vec![0.0; 3],
        }],
        actor_zero: None,
        base: None,
        residual_bound: 1.0,
        residual_gate: None,
        history: 0,
        io: None,
        meta: serde_json::json!({"preset": "tiny-test"}),
    }
}

/// A 6 → 24 → 3 policy with fixed pseudo-random weights and the subtract
/// correction: enough width for the batched forward's blocks.
fn hidden_policy_file() -> PolicyFile {
    let w = |n: usize, k: f32| -> Vec<f32> { (0..n).map(|i| (i as f32 * k).sin() * 0.6).collect() };
    PolicyFile {
        format: rsddpg_controller::policy::FORMAT.into(),
        obs_scale: STATE_SCALE.to_vec(),
        layers: vec![
            Layer {
                inputs: 6,
                outputs: 24,
                activation: Activation::Relu,
                weights: w(6 * 24, 0.71),
                bias: w(24, 1.3),
            },
            Layer {
                inputs: 24,
                outputs: 3,
                activation: Activation::Linear,
                weights: w(24 * 3, 0.37),
                bias: w(3, 2.1),
            },
        ],
        actor_zero: Some(rsddpg_controller::ActorZero {
            form: rsddpg_controller::ZeroForm::Subtract,
            x_ref: vec![0.0; 6],
            activation: Activation::Tanh,
        }),
        base: None,
        residual_bound: 1.0,
        residual_gate: None,
        history: 0,
        io: None,
        meta: serde_json::json!({"preset": "hidden-test"}),
    }
}

#[test]
fn lockstep_evaluation_equals_one_plant_at_a_time_through_the_fmu() {
    let fmu = fmu();
    let ctrl = ControllerSource::from_policy_file(hidden_policy_file(), "hidden").unwrap();
    let plan = Scenario::MonteCarlo
        .plan(&ScenarioOptions {
            runs: Some(37),
            seed: 5,
            ..ScenarioOptions::default()
        })
        .unwrap();
    // Also behind two steps of the controller's exchange delay (each fill).
    for (delay, fill) in [
        (0, rsddpg_harness::DelayFill::Initial),
        (2, rsddpg_harness::DelayFill::Initial),
        (2, rsddpg_harness::DelayFill::Zero),
    ] {
        let episode = rsddpg_quadrotor::EpisodeOptions {
            controller_delay: delay,
            controller_delay_fill: fill,
            ..plan.episode
        };
        let go = |lanes| {
            rsddpg_quadrotor::run_all_lanes(
                &plan.specs,
                &episode,
                1,
                lanes,
                &|i| i == 3,
                || FmuPlant::new(&fmu),
                || Ok(ctrl.build()),
            )
            .unwrap()
        };
        let one = go(1);
        let batched = go(rsddpg_quadrotor::LANES);
        assert_eq!(one.len(), 37);
        for (a, b) in one.iter().zip(&batched) {
            assert_eq!(a.metrics, b.metrics, "delay {delay}, run {}", a.index);
            assert_eq!(a.trace, b.trace, "delay {delay}, run {}", a.index);
        }
        assert!(batched[3].trace.is_some());
    }
}

/// Whether the plant has the real loop's parameters (the plant work
/// package's FMU); the scenarios that need them are skipped on an older one.
fn has_real_loop(fmu: &Fmu) -> bool {
    fmu.model_description()
        .variable("actuator_dead_time")
        .is_ok()
}

fn small(sc: Scenario) -> ScenarioOptions {
    ScenarioOptions {
        runs: Some(match sc {
            Scenario::MonteCarlo => 16,
            Scenario::Latency => 3,
            _ => 2,
        }),
        ..ScenarioOptions::default()
    }
}

const FIELDS: [&str; 9] = [
    "scenario",
    "runs",
    "success_rate",
    "settling_time_median",
    "settling_time_p95",
    "settling_time_max",
    "rms_after",
    "peak_after",
    "success_rate_2deg",
];

#[test]
fn every_scenario_runs_for_pd_and_for_a_saved_policy() {
    let fmu = fmu();
    let dir = tempfile::tempdir().unwrap();
    let policy_path = dir.path().join("tiny.json");
    std::fs::write(
        &policy_path,
        serde_json::to_string(&tiny_policy_file()).unwrap(),
    )
    .unwrap();
    for spec in ["pd", policy_path.to_str().unwrap()] {
        let ctrl = ControllerSource::from_spec(spec).unwrap();
        for sc in Scenario::ALL {
            if !has_real_loop(&fmu) && sc.is_monte_carlo() && sc != Scenario::MonteCarlo {
                eprintln!("skipping {sc}: the FMU has no actuator_dead_time");
                continue;
            }
            let (s, results) = evaluate(&fmu, &ctrl, sc, &small(sc), 2, &|i| {
                record_for_figures(sc, i)
            })
            .unwrap();
            let v = serde_json::to_value(&s).unwrap();
            for f in FIELDS {
                assert!(v.get(f).is_some(), "{spec} {sc}: no {f}");
            }
            assert_eq!(v["scenario"], sc.name());
            let expect_runs = match sc {
                Scenario::Nominal | Scenario::PeriodicDisturbance => 1,
                Scenario::MonteCarlo => 16,
                Scenario::RandomDisturbance => 2,
                Scenario::Inertia => 4 + 2,
                Scenario::SensorNoise | Scenario::ActuatorLag | Scenario::Deployment => 2,
                Scenario::Latency => 5 * 3,
            };
            assert_eq!(s.runs, expect_runs, "{spec} {sc}");
            assert_eq!(results.len(), expect_runs);
            // Both controllers stabilise every case from these states.
            assert_eq!(s.success_rate, 1.0, "{spec} {sc}: {s:?}");
            assert!(s.settling_time_median.unwrap() < 2.0, "{spec} {sc}");
            assert!(s.u_mean_abs_median.is_some() && s.u_tv_median.is_some());
            let figs =
                scenario_figures(&dir.path().join(sc.name()), sc, &[("x", &results)]).unwrap();
            // The real loop's scenarios are drawn by the report from the
            // summaries (the latency figure), not from traces.
            assert_eq!(
                figs.is_empty(),
                sc.is_monte_carlo() && sc != Scenario::MonteCarlo,
                "{spec} {sc}: figures {figs:?}"
            );
        }
    }
}

#[test]
fn pd_matches_the_spec_on_the_nominal_state() {
    // SPEC §4: PD settles the nominal state in about 0.7 / 0.87 / 0.91 s per axis.
    let (s, _) = evaluate(
        &fmu(),
        &ControllerSource::from_spec("pd").unwrap(),
        Scenario::Nominal,
        &ScenarioOptions::default(),
        1,
        &|_| false,
    )
    .unwrap();
    let axes = s.settling_time_axis_median.map(Option::unwrap);
    for (got, want) in axes.iter().zip([0.7, 0.87, 0.91]) {
        assert!((got - want).abs() <= 0.03, "{axes:?}");
    }
}

#[test]
fn disturbances_and_inertia_reach_the_fmu() {
    let fmu = fmu();
    let pd = ControllerSource::from_spec("pd").unwrap();
    let quiet = evaluate(
        &fmu,
        &pd,
        Scenario::Nominal,
        &ScenarioOptions::default(),
        1,
        &|_| false,
    )
    .unwrap()
    .0;
    let noisy = evaluate(
        &fmu,
        &pd,
        Scenario::RandomDisturbance,
        &small(Scenario::RandomDisturbance),
        1,
        &|_| false,
    )
    .unwrap()
    .0;
    let periodic = evaluate(
        &fmu,
        &pd,
        Scenario::PeriodicDisturbance,
        &ScenarioOptions::default(),
        1,
        &|_| false,
    )
    .unwrap()
    .0;
    assert!(quiet.rms_after < 1e-3, "{}", quiet.rms_after);
    assert!(noisy.rms_after > 0.05, "{}", noisy.rms_after);
    assert!(periodic.peak_after > 1.0, "{}", periodic.peak_after);
    // The two random-disturbance runs have different seeds.
    assert_ne!(noisy.cases[0].rms_after, noisy.cases[1].rms_after);
    let inertia = evaluate(
        &fmu,
        &pd,
        Scenario::Inertia,
        &small(Scenario::Inertia),
        2,
        &|_| false,
    )
    .unwrap()
    .0;
    let x3 = inertia.cases.iter().find(|c| c.label == "x3").unwrap();
    assert!(x3.settling_time.unwrap() > quiet.settling_time_median.unwrap());
}

#[test]
fn a_small_sweep_runs_through_the_fmu() {
    let fmu = fmu();
    let pd = ControllerSource::from_spec("pd").unwrap();
    let opts = SweepOptions {
        ixx_iyy_scales: vec![1.0, 2.0],
        izz_scales: vec![1.0],
        runs: 4,
        ..SweepOptions::default()
    };
    let pts = run_sweep(&opts, 2, || FmuPlant::new(&fmu), || Ok(pd.build())).unwrap();
    assert_eq!(pts.len(), 2);
    assert!(pts.iter().all(|p| p.success_rate == 1.0));
    assert!(pts[1].settling_time_median > pts[0].settling_time_median);
}

#[test]
fn the_real_loop_reaches_the_fmu_and_the_metrics_use_the_true_state() {
    let fmu = fmu();
    if !has_real_loop(&fmu) {
        eprintln!("skipped: the FMU has no actuator_dead_time (the plant package not merged)");
        return;
    }
    let pd = ControllerSource::from_spec("pd").unwrap();
    let opts = |runs, delay| ScenarioOptions {
        runs: Some(runs),
        seed: 3,
        controller_delay: delay,
        ..ScenarioOptions::default()
    };
    let ideal = evaluate(&fmu, &pd, Scenario::MonteCarlo, &opts(8, 0), 2, &|_| true)
        .unwrap()
        .1;
    let (noise_s, noise) =
        evaluate(&fmu, &pd, Scenario::SensorNoise, &opts(8, 0), 2, &|_| true).unwrap();
    // The same starts; the controller saw noisy outputs, the metrics the
    // true state, which settles as without noise.
    for (a, b) in ideal.iter().zip(&noise) {
        let (ta, tb) = (a.trace.as_ref().unwrap(), b.trace.as_ref().unwrap());
        assert_eq!(ta.state[0], tb.state[0]);
        assert_eq!(
            ta.measured, ta.state,
            "no noise: measured = true bit for bit"
        );
        assert_ne!(tb.measured[100], tb.state[100]);
        assert!(b.metrics.success(), "{:?}", b.metrics);
        assert!(b.metrics.u_tv.unwrap() > a.metrics.u_tv.unwrap());
    }
    assert_eq!(noise_s.success_rate, 1.0);

    // A loop delay made of plant dead time or of the controller's exchange
    // delay is the same loop delay: 20 ms = 2 steps of dead time = 1 + 1 =
    // 2 exchange steps (fill law(y_0): the plant's zero-filled delay line
    // differs in the first steps, so compare the settling, not the bits).
    let dep = |delay| {
        evaluate(&fmu, &pd, Scenario::Deployment, &opts(8, delay), 2, &|_| {
            false
        })
        .unwrap()
        .0
    };
    let (d0, d1, d2) = (dep(0), dep(1), dep(2));
    for d in [&d0, &d1, &d2] {
        assert_eq!(d.success_rate, 1.0, "{d:?}");
        let (a, b) = (
            d.settling_time_median.unwrap(),
            d0.settling_time_median.unwrap(),
        );
        assert!((a - b).abs() < 0.05, "{a} vs {b}");
        assert!(d.u_mean_abs_median.unwrap() < 0.05);
    }
    assert_eq!(d2.controller_delay, 2);
    assert!(
        evaluate(&fmu, &pd, Scenario::Deployment, &opts(2, 3), 1, &|_| false).is_err(),
        "30 ms of exchange delay exceed the 20 ms loop delay"
    );

    // Latency: one group per level, the 0 ms level the ideal Monte Carlo.
    let (lat, _) = evaluate(&fmu, &pd, Scenario::Latency, &opts(8, 0), 2, &|_| false).unwrap();
    assert_eq!(lat.groups.len(), 5);
    let mc = evaluate(&fmu, &pd, Scenario::MonteCarlo, &opts(8, 0), 2, &|_| false)
        .unwrap()
        .0;
    assert_eq!(lat.groups[0].settling_time_median, mc.settling_time_median);
    assert_eq!(lat.groups[0].u_tv_median, mc.u_tv_median);
    assert!(lat.groups.iter().all(|g| g.runs == 8));
}

#[test]
fn the_floors_plant_constants_are_the_fmus_defaults() {
    // The time-optimal floor (rsddpg_quadrotor::floor) uses the plant's
    // default inertia and torque limits: they are the FMU's start values.
    use rsddpg_quadrotor::plant::{DEFAULT_INERTIA, DEFAULT_TAU_MAX};
    let fmu = fmu();
    let md = fmu.model_description();
    let start = |name: &str| {
        md.variable(name)
            .unwrap()
            .start
            .as_ref()
            .and_then(|v| v.as_f64())
            .unwrap()
    };
    for (i, (ixx, tau)) in [
        ("Ixx", "tau_max_x"),
        ("Iyy", "tau_max_y"),
        ("Izz", "tau_max_z"),
    ]
    .into_iter()
    .enumerate()
    {
        assert_eq!(start(ixx), DEFAULT_INERTIA[i], "{ixx}");
        assert_eq!(start(tau), DEFAULT_TAU_MAX[i], "{tau}");
    }
}
