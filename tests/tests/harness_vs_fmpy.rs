//! The Rust harness against fmpy on the same packaged FMU: the same start
//! values, inputs and communication step give outputs that agree to 1e-12
//! (max abs difference, every output, every grid point of 10 s).
//!
//! Each case is simulated here with `rsddpg_harness::simulate` and written
//! as a trace CSV (with its zero-order-hold input table); then
//! tests/fmpy/harness_compare.py runs `fmpy.simulate_fmu` on every case and
//! compares. Needs a python with fmpy: `RSDDPG_PYTHON` (set by `cargo xtask
//! test`) or `<root>/.venv/bin/python`.

mod support;

use std::process::Command;

use rsddpg_harness::{simulate, Fmu, InputTable, SimOptions};

struct Case {
    name: &'static str,
    start_values: Vec<(&'static str, f64)>,
    input: Option<InputTable>,
}

fn x0() -> Vec<(&'static str, f64)> {
    vec![
        ("phi0", 0.5235987755982988),
        ("theta0", -0.3490658503988659),
        ("psi0", std::f64::consts::FRAC_PI_4),
        ("p0", 0.4),
        ("q0", -0.7),
        ("r0", 1.1),
    ]
}

/// Steps on every input at times off the 0.01 and 0.005 grids, values
/// beyond the clip included; one edge exactly on the grid (t = 5).
fn staircase() -> InputTable {
    let names = ["u_x", "u_y", "u_z", "d_x", "d_y", "d_z"]
        .map(String::from)
        .to_vec();
    let times = vec![0.0, 0.1234, 0.98765, 2.00031, 3.3333, 5.0, 6.54321, 8.0017];
    let rows = vec![
        vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        vec![0.5, -0.3, 0.2, 0.0, 0.0, 0.0],
        vec![1.5, 0.7, -0.9, 0.05, 0.0, 0.0],
        vec![-2.0, -1.0, 0.4, 0.0, -0.1, 0.02],
        vec![0.1, 0.25, -0.6, 0.0, 0.0, 0.0],
        vec![-0.4, 0.0, 1.0, 0.3, 0.1, -0.2],
        vec![0.0, -0.8, 0.0, 0.0, 0.0, 0.0],
        vec![0.2, 0.2, 0.2, -0.05, 0.05, 0.0],
    ];
    InputTable::new(names, times, rows).unwrap()
}

fn cases() -> Vec<Case> {
    let with = |extra: &[(&'static str, f64)]| {
        let mut v = x0();
        v.extend_from_slice(extra);
        v
    };
    vec![
        Case {
            name: "zero-input",
            start_values: x0(),
            input: None,
        },
        Case {
            name: "staircase",
            start_values: x0(),
            input: Some(staircase()),
        },
        Case {
            name: "inertia",
            start_values: with(&[("Ixx", 0.015), ("Iyy", 0.004), ("Izz", 0.03)]),
            input: Some(staircase()),
        },
        Case {
            name: "random-disturbance",
            start_values: with(&[
                ("disturbance_mode", 1.0),
                ("disturbance_seed", 12345.0),
                ("disturbance_std", 0.1),
            ]),
            input: None,
        },
        Case {
            name: "periodic-disturbance",
            start_values: with(&[
                ("disturbance_mode", 2.0),
                ("periodic_amplitude", 1.0),
                ("periodic_frequency", 1.3),
                ("disturbance_start", 4.321),
            ]),
            input: Some(staircase()),
        },
        Case {
            // SPEC §4's deployment plant: dead time, lag, sensor noise
            name: "deployment",
            start_values: with(&[
                ("actuator_dead_time", 0.02),
                ("actuator_time_constant", 0.03),
                ("sensor_noise_angle", 0.2f64.to_radians()),
                ("sensor_noise_rate", 0.01),
                ("sensor_noise_seed", 3.0),
            ]),
            input: Some(staircase()),
        },
    ]
}

fn write_zoh_csv(path: &std::path::Path, t: &InputTable) {
    let mut s = format!("time,{}\n", t.names().join(","));
    for &ti in t.times() {
        let vals: Vec<String> = t.values_at(ti).iter().map(|x| format!("{x:?}")).collect();
        s += &format!("{ti:?},{}\n", vals.join(","));
    }
    std::fs::write(path, s).unwrap();
}

#[test]
#[ignore = "needs Python with fmpy: run by cargo xtask test"]
fn harness_matches_fmpy_to_1e_12() {
    let fmu_path = support::quadrotor_fmu();
    let python = support::python();
    let fmu = Fmu::open(&fmu_path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut json_cases = Vec::new();
    for dt in [0.01, 0.005] {
        for case in cases() {
            let name = format!("{}-dt{dt}", case.name);
            let opts = SimOptions {
                t_end: 10.0,
                dt,
                start_values: case
                    .start_values
                    .iter()
                    .map(|(n, v)| (n.to_string(), *v))
                    .collect(),
                start_strings: Vec::new(),
                input: case.input.clone(),
                tolerance: None,
            };
            let trace = simulate(&fmu, &opts, None).unwrap();
            assert_eq!(trace.n_rows(), (10.0 / dt).round() as usize + 1, "{name}");
            let csv = dir.path().join(format!("{name}.csv"));
            trace.write_csv(&csv).unwrap();
            let input = case.input.as_ref().map(|t| {
                let p = dir.path().join(format!("{name}-input.csv"));
                write_zoh_csv(&p, t);
                p.display().to_string()
            });
            json_cases.push(serde_json::json!({
                "name": name,
                "fmu": fmu_path.display().to_string(),
                "start_values": case.start_values.iter().map(|(n, v)| (n.to_string(), serde_json::json!(*v))).collect::<serde_json::Map<_, _>>(),
                "input": input,
                "dt": dt,
                "t_end": 10.0,
                "harness": csv.display().to_string(),
            }));
        }
    }
    let cases_path = dir.path().join("cases.json");
    std::fs::write(
        &cases_path,
        serde_json::to_string_pretty(&json_cases).unwrap(),
    )
    .unwrap();
    let script = support::root().join("tests/fmpy/harness_compare.py");
    let out = Command::new(&python)
        .arg(&script)
        .arg(&cases_path)
        .arg("1e-12")
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()));
    let stdout = String::from_utf8_lossy(&out.stdout);
    eprintln!("{stdout}");
    assert!(
        out.status.success(),
        "harness and fmpy disagree (or the script failed):\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(stdout.lines().count(), json_cases.len());
}
