use super::*;
use rsddpg_harness::Fmu;

fn servo() -> (Task, Fmu) {
    let root = rsddpg_fixtures::workspace_root();
    let t = Task::load(&root.join("tasks/servo.json")).expect("tasks/servo.json parses");
    let fmu = Fmu::open(rsddpg_fixtures::servo_fmu()).expect("the servo FMU opens");
    (t, fmu)
}

/// The problems `edit` of the servo task causes, checked against its FMU.
fn problems(edit: impl FnOnce(&mut serde_json::Value)) -> Vec<String> {
    let root = rsddpg_fixtures::workspace_root();
    let text = std::fs::read_to_string(root.join("tasks/servo.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    edit(&mut v);
    let (_, fmu) = servo();
    match Task::parse(&v.to_string(), root.join("tasks")) {
        Err(e) => e.split("\n  ").map(str::to_owned).collect(),
        Ok(t) => t.check(fmu.model_description()).err().unwrap_or_default(),
    }
}

#[test]
fn the_servo_task_checks_against_its_fmu() {
    let (t, fmu) = servo();
    assert_eq!(t.check(fmu.model_description()), Ok(()), "{}", t.name);
}

#[test]
fn the_servo_task_draws_its_setpoint_after_the_initial_state() {
    let (t, _) = servo();
    assert_eq!(t.x0_range(), vec![[-1.0, 1.0], [0.0, 0.0], [-1.0, 1.0]]);
    assert_eq!(t.nominal_x0(), vec![0.0, 0.0, 1.0]);
    let spec = t.env_spec();
    assert_eq!(spec.obs, ["theta_meas", "omega_meas"]);
    assert_eq!(spec.state, ["theta", "omega"]);
    assert_eq!(spec.x0_params, ["theta0", "omega0"]);
    let io = t.io();
    assert_eq!(io.inputs[0].setpoint, Some(0));
    assert_eq!(io.inputs[1].setpoint, None);
    assert_eq!(io.setpoints[0].name, "theta_ref");
    let d = t.config_defaults();
    assert_eq!(d["episode_steps"], 300);
    assert_eq!(d["settle_floor"], 0.005);
    assert_eq!(d["k_prec"], 1000.0);
    assert_eq!(d["episodes"], 300);
}

/// One edit of the servo task file.
type Edit = Box<dyn FnOnce(&mut serde_json::Value)>;

#[test]
fn every_bad_name_or_range_is_one_line() {
    use serde_json::json;
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|v| v["observations"][0]["variable"] = json!("thet_meas")),
            "\"thet_meas\" is not a variable of ServoMotor",
        ),
        (
            Box::new(|v| v["observations"][1]["variable"] = json!("u")),
            "\"u\" is an input of ServoMotor, not an output",
        ),
        (
            Box::new(|v| v["actions"][0]["variable"] = json!("theta")),
            "\"theta\" is an output of ServoMotor, not an input",
        ),
        (
            Box::new(|v| v["initial"][0]["parameter"] = json!("theta")),
            "\"theta\" is an output of ServoMotor, not a parameter",
        ),
        (
            Box::new(|v| {
                v["initial"][1] =
                    json!({"parameter": "dead_zone", "range": [0.0, 2.0], "nominal": 0.0})
            }),
            "range [0, 2] is outside the declared range [0, 0.9]",
        ),
        (
            Box::new(|v| v["actions"][0]["range"] = json!([1.0, -1.0])),
            "range [1, -1] is not lo < hi",
        ),
        (
            Box::new(|v| v["targets"][0]["nominal"] = json!(3.0)),
            "nominal 3 is outside the setpoint range",
        ),
        (
            Box::new(|v| v["observations"][1]["target"] = json!("theta_sp")),
            "target \"theta_sp\" is not one of the targets",
        ),
        (
            Box::new(|v| v["observations"][1]["scale"] = json!(0.0)),
            "scale must be positive",
        ),
        (
            Box::new(|v| v["episode_time"] = json!(3.005)),
            "is not a whole number",
        ),
        (
            Box::new(|v| v["reward"]["k_eat"] = json!(1.0)),
            "\"k_eat\" is not a reward key",
        ),
        (
            Box::new(|v| v["randomize"] = json!({"J2": {"scale": [0.5, 2.0]}})),
            "\"J2\" is not a variable",
        ),
        (
            Box::new(|v| v["termination"] = json!([{"variable": "speed", "range": [-5.0, 5.0]}])),
            "termination \"speed\": not a variable of the task",
        ),
        (
            Box::new(|v| v["termination"] = json!([{"variable": "omega", "range": [5.0, -5.0]}])),
            "termination \"omega\": range [5, -5] is not lo < hi",
        ),
        (
            Box::new(|v| v["format"] = json!("rsddpg-task/9")),
            "format is \"rsddpg-task/9\"",
        ),
        (
            Box::new(|v| v["colour"] = json!("red")),
            "unknown field `colour`",
        ),
    ];
    for (edit, want) in cases {
        let p = problems(edit);
        assert_eq!(p.len(), 1, "want one problem ({want}), got {p:?}");
        assert!(p[0].contains(want), "{:?} does not say {want:?}", p[0]);
    }
    // Two mistakes: two lines.
    let p = problems(|v| {
        v["observations"][0]["variable"] = json!("nope");
        v["rates"] = json!(["omega", "speed"]);
    });
    assert_eq!(p.len(), 2, "{p:?}");
}

#[test]
fn termination_bounds_read_the_true_state_first_then_the_observations() {
    use serde_json::json;
    let root = rsddpg_fixtures::workspace_root();
    let text = std::fs::read_to_string(root.join("tasks/servo.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["termination"] = json!([
        {"variable": "omega", "range": [-40.0, 40.0]},
        {"variable": "theta", "range": [-3.0, 3.0]},
        {"variable": "theta_meas", "range": [-3.5, 3.5]},
    ]);
    let t = Task::parse(&v.to_string(), root.join("tasks")).unwrap();
    let (_, fmu) = servo();
    assert_eq!(t.check(fmu.model_description()), Ok(()));
    // The true state is [theta (the target's variable), omega (the rate)].
    assert_eq!(
        t.termination_sources(),
        vec![
            Some((TermSource::State(1), [-40.0, 40.0])),
            Some((TermSource::State(0), [-3.0, 3.0])),
            Some((TermSource::Obs(0), [-3.5, 3.5])),
        ]
    );
    // Without bounds the file serialises as before (no `termination` key).
    let (plain, _) = servo();
    assert!(!serde_json::to_string(&plain)
        .unwrap()
        .contains("termination"));
}

/// The servo task parsed after `edit`.
fn edited(edit: impl FnOnce(&mut serde_json::Value)) -> Task {
    let root = rsddpg_fixtures::workspace_root();
    let text = std::fs::read_to_string(root.join("tasks/servo.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    edit(&mut v);
    Task::parse(&v.to_string(), root.join("tasks")).expect("parses")
}

#[test]
fn integrals_are_on_by_default_off_by_false_and_overridable() {
    // The servo file says false: no integral, the observation is the inputs.
    let (off, _) = servo();
    assert_eq!(off.integral, Integral::Switch(false));
    assert_eq!(off.io().integral, None);
    assert_eq!(off.io().obs_dim(), 2);
    // Left out (a new task file): one integral per tracked target, band a
    // quarter of its observation's scale, limit band × success time.
    let on = edited(|v| {
        v.as_object_mut().unwrap().remove("integral");
    });
    let ig = on.io().integral.expect("on by default");
    assert_eq!(ig.inputs, [0]);
    assert_eq!(ig.band, [0.25]);
    assert_eq!(ig.limit, [0.25 * on.success.time]);
    assert_eq!((ig.saturation, ig.dt), (INTEGRAL_SATURATION, on.step));
    assert_eq!(on.io().obs_dim(), 3);
    assert_eq!(
        on.config_defaults()["obs_scale"],
        serde_json::json!([1.0, 10.0, 1.0])
    );
    // Overrides.
    let custom = edited(|v| {
        v["integral"] = serde_json::json!({"band": [0.1], "saturation": 0.95});
    });
    let ig = custom.io().integral.unwrap();
    assert_eq!(
        (ig.band[0], ig.limit[0], ig.saturation),
        (0.1, 0.1 * custom.success.time, 0.95)
    );
    // A bad override is one line of the task's problems.
    let p = problems(|v| {
        v["integral"] = serde_json::json!({"band": [0.1, 0.2], "limit": [-1.0]});
    });
    assert!(
        p.iter()
            .any(|l| l.contains("integral: 1 inputs but 2 bands and 1 limits")),
        "{p:?}"
    );
    assert!(
        p.iter()
            .any(|l| l.contains("integral.limit: -1 is not finite and > 0")),
        "{p:?}"
    );
}

/// The servo task without its reward section (what a new task file says).
fn servo_without_reward() -> Task {
    let (mut t, _) = servo();
    t.reward.clear();
    t
}

#[test]
fn the_reward_widths_derive_from_the_scales_and_the_success_band() {
    let t = servo_without_reward();
    let w = t.reward_widths();
    // k_eta: e⁻⁵ at one observation scale (1 rad); k_prec: e⁻⁵ at the
    // floor (5 mrad) — the 1000 /rad the servo study found; the rate
    // (omega, observed only as omega_meas) crosses the error scale in a
    // fifth of the success time: 5 rad/s, so k_omega 0.2 (the studied one).
    assert_eq!(w["k_eta"], 5.0);
    assert_eq!(w["k_prec"], 1000.0);
    assert_eq!(w["w_omega"], 0.5);
    assert_eq!(w["k_omega"], 0.2);
    let d = t.config_defaults();
    assert_eq!(
        (d["k_eta"].clone(), d["k_prec"].clone()),
        (w["k_eta"].clone(), w["k_prec"].clone())
    );
}

#[test]
fn the_derived_widths_scale_with_the_units() {
    // The same task in units 1000× smaller (mrad): every width is 1000×
    // larger, so the reward of a state is the same number in either unit.
    let t = servo_without_reward();
    let mut milli = t.clone();
    for o in &mut milli.observations {
        o.scale *= 1000.0;
    }
    milli.success.floor *= 1000.0;
    let (a, b) = (t.reward_widths(), milli.reward_widths());
    for k in ["k_eta", "k_prec", "k_omega"] {
        let (x, y) = (a[k].as_f64().unwrap(), b[k].as_f64().unwrap());
        assert!((x / y - 1000.0).abs() < 1e-9, "{k}: {x} against {y}");
    }
    assert_eq!(a["w_omega"], b["w_omega"]);
}

#[test]
fn a_rate_takes_the_scale_of_its_observation_and_a_task_without_rates_has_no_rate_term() {
    let mut t = servo_without_reward();
    t.rates = vec!["omega_meas".into()];
    assert_eq!(
        t.reward_widths()["k_omega"],
        0.1,
        "omega_meas is observed at scale 10"
    );
    t.rates.clear();
    let w = t.reward_widths();
    assert_eq!(w["w_omega"], 0.0);
    assert!(!w.contains_key("k_omega"));
}

#[test]
fn the_task_files_reward_keys_and_config_override_the_derived_widths() {
    let (t, _) = servo();
    // tasks/servo.json types w_prec 2 and the same k_prec: the file wins.
    assert_eq!(t.config_defaults()["w_prec"], 2.0);
    let mut t = servo_without_reward();
    t.config.insert("k_eta".into(), 2.0.into());
    assert_eq!(t.config_defaults()["k_eta"], 2.0);
    // The quadratic form derives its own weights instead.
    t.reward.insert("reward".into(), "quadratic".into());
    let w = t.reward_widths();
    assert_eq!(
        (w["q_eta"].clone(), w["q_omega"].clone()),
        (1.0.into(), 0.04.into())
    );
    assert!(!w.contains_key("k_eta"));
}
