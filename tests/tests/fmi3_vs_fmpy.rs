//! The Rust importer against fmpy on FMI 3.0 FMUs: the same start values
//! and communication step give the same numbers, bit for bit (every
//! numeric output, every row, the same time stamps; an array output
//! element by element).
//!
//! Subjects: our own plant and servo behind their FMI 3.0 ABI
//! (`target/fmu/fmi3/`), Decay3 (an FMI 3.0 FMU written in C, built here:
//! arrays, Float32, Int8, UInt64, Boolean outputs, terminateSimulation),
//! and every .fmu in `$RSDDPG_REFERENCE_FMUS3` when it is set (e.g. a
//! build of the Modelica Association's FMI 3.0 Reference FMUs; each is
//! simulated over its DefaultExperiment). Each case is simulated here
//! with `rsddpg_harness::simulate`, written as a trace CSV, and
//! tests/fmpy/fmi3_compare.py runs `fmpy.simulate_fmu` on it and compares.

mod support;

use std::path::{Path, PathBuf};
use std::process::Command;

use rsddpg_harness::{simulate, Fmu, SimOptions};

struct Case {
    name: String,
    fmu: PathBuf,
    start_values: Vec<(String, f64)>,
    dt: f64,
    t_end: f64,
}

fn case(name: &str, fmu: &Path, start_values: &[(&str, f64)], dt: f64, t_end: f64) -> Case {
    Case {
        name: name.to_owned(),
        fmu: fmu.to_owned(),
        start_values: start_values
            .iter()
            .map(|(n, v)| ((*n).to_owned(), *v))
            .collect(),
        dt,
        t_end,
    }
}

/// The Reference FMUs (or any 3.0 FMUs) in `$RSDDPG_REFERENCE_FMUS3`, over
/// their default experiments (those the importer runs: a Co-Simulation
/// interface, no clocks).
fn outside_fmus() -> Vec<Case> {
    let Some(dir) = std::env::var_os("RSDDPG_REFERENCE_FMUS3") else {
        return Vec::new();
    };
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("RSDDPG_REFERENCE_FMUS3={}: {e}", Path::new(&dir).display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "fmu"))
        .collect();
    paths.sort();
    paths
        .into_iter()
        .filter_map(|p| {
            let fmu = Fmu::open(&p).ok()?;
            let de = fmu
                .model_description()
                .default_experiment
                .unwrap_or_default();
            let t_end = de.stop_time.unwrap_or(1.0);
            let dt = de.step_size.unwrap_or(t_end / 100.0);
            let name = p.file_stem().unwrap().to_string_lossy().into_owned();
            Some(case(&name, &p, &[], dt, t_end))
        })
        .collect()
}

#[test]
#[ignore = "needs Python with fmpy: run by cargo xtask test"]
fn the_fmi3_importer_equals_fmpy_bit_for_bit() {
    let python = support::python();
    let dir = tempfile::tempdir().unwrap();
    let decay3 = rsddpg_fixtures::decay3_fmu(dir.path(), None);
    let mut cases = vec![
        case("decay3-defaults", &decay3, &[], 0.1, 2.0),
        case(
            "decay3-set",
            &decay3,
            &[
                ("k", 3.0),
                ("u", -0.25),
                ("x[2]", 0.75),
                ("gain", 1.5),
                ("i8_in", 9.0),
            ],
            0.01,
            3.0,
        ),
        case("decay3-terminates", &decay3, &[("t_stop", 0.55)], 0.1, 2.0),
    ];
    let plant = rsddpg_fixtures::fmi3_fmu("QuadrotorAttitude.fmu");
    let servo = rsddpg_fixtures::fmi3_fmu("ServoMotor.fmu");
    cases.push(case(
        "quadrotor-fmi3",
        &plant,
        &[
            ("phi0", 0.5),
            ("q0", -0.7),
            ("r0", 1.1),
            ("disturbance_mode", 1.0),
        ],
        0.01,
        3.0,
    ));
    cases.push(case("servo-fmi3", &servo, &[("theta0", 1.0)], 0.01, 2.0));
    cases.extend(outside_fmus());
    let mut json_cases = Vec::new();
    for c in &cases {
        let fmu = Fmu::open(&c.fmu).unwrap();
        let opts = SimOptions {
            t_end: c.t_end,
            dt: c.dt,
            start_values: c.start_values.clone(),
            start_strings: Vec::new(),
            input: None,
            tolerance: None,
        };
        let trace = simulate(&fmu, &opts, None).unwrap_or_else(|e| panic!("{}: {e}", c.name));
        let csv = dir.path().join(format!("{}.csv", c.name));
        trace.write_csv(&csv).unwrap();
        json_cases.push(serde_json::json!({
            "name": c.name,
            "fmu": c.fmu.display().to_string(),
            "start_values": c.start_values.iter().map(|(n, v)| (n.clone(), serde_json::json!(*v))).collect::<serde_json::Map<_, _>>(),
            "dt": c.dt,
            "t_end": c.t_end,
            "harness": csv.display().to_string(),
        }));
    }
    let cases_path = dir.path().join("cases.json");
    std::fs::write(
        &cases_path,
        serde_json::to_string_pretty(&json_cases).unwrap(),
    )
    .unwrap();
    let script = support::root().join("tests/fmpy/fmi3_compare.py");
    let out = Command::new(&python)
        .arg(&script)
        .arg(&cases_path)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()));
    let stdout = String::from_utf8_lossy(&out.stdout);
    eprintln!("{stdout}");
    assert!(
        out.status.success(),
        "the importer and fmpy disagree (or the script failed):\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(stdout.lines().count(), json_cases.len());
    // The terminating case really ended early, in both.
    assert!(
        stdout.contains(r#""name": "decay3-terminates", "rows": 7,"#),
        "{stdout}"
    );
    // And fmpy finds nothing wrong with our 3.0 FMUs or the test FMU.
    for fmu in [&plant, &servo, &decay3] {
        let out = Command::new(&python)
            .args(["-m", "fmpy", "validate"])
            .arg(fmu)
            .output()
            .unwrap();
        assert!(
            out.status.success()
                && String::from_utf8_lossy(&out.stdout).contains("No problems found"),
            "fmpy validate {}: {}{}",
            fmu.display(),
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
