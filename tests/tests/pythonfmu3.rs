//! An FMI 3.0 FMU exported by another tool: `MassSpringDamper3.fmu`, built
//! by pythonfmu3 (PyPI) from tools/pythonfmu3/MassSpringDamper3.py — the
//! pythonfmu plant of tests/pythonfmu.rs behind the FMI 3.0 ABI — loaded
//! and stepped by our importer: its 3.0 model description as written, 1000
//! steps bit for bit the Rust reference (the same as the 2.0 FMU's), FMU
//! state get/set, and the same trace as fmpy's bit for bit.
//!
//! Like pythonfmu's, the binary calls the CPython C API without linking
//! libpython: the libpython3.X.so of the Python that built it is made
//! global first. One `#[test]` (the embedded interpreter is process-wide),
//! in its own test binary (apart from pythonfmu's interpreter). Needs
//! `cargo xtask test` (it builds the FMU into .venv-pythonfmu3 and sets
//! `RSDDPG_PYTHONFMU3_FMU`, `RSDDPG_PYTHONFMU3_PYTHON` and `RSDDPG_PYTHON`),
//! or `tools/pythonfmu/build.sh MassSpringDamper3` and the default paths.

mod support;
use support::msd::{libpython_of, real_params, steps_like_the_reference, P};

use std::path::PathBuf;
use std::process::Command;

use rsddpg_harness::fmu::preload_global;
use rsddpg_harness::model_description::{Causality, Fmi3Type};
use rsddpg_harness::{simulate, Fmu, Instance, SimOptions};

fn env_path(var: &str, default: &str) -> PathBuf {
    std::env::var_os(var)
        .map(PathBuf::from)
        .unwrap_or_else(|| support::root().join(default))
}

#[test]
#[ignore = "needs the pythonfmu3 FMU, its Python and fmpy: run by cargo xtask test"]
fn pythonfmu3_fmu_through_our_importer() {
    let path = env_path("RSDDPG_PYTHONFMU3_FMU", "target/fmu/MassSpringDamper3.fmu");
    assert!(
        path.is_file(),
        "{} missing: run tools/pythonfmu/build.sh MassSpringDamper3 (or cargo xtask test)",
        path.display()
    );
    let py = env_path("RSDDPG_PYTHONFMU3_PYTHON", ".venv-pythonfmu3/bin/python");
    preload_global(libpython_of(&py)).unwrap();
    let fmu = Fmu::open(&path).unwrap();

    // The model description as pythonfmu3 wrote it.
    let md = fmu.model_description();
    assert_eq!(md.fmi_version, "3.0");
    assert_eq!(fmu.version(), "3.0");
    assert_eq!(
        md.variable("time").unwrap().causality,
        Causality::Independent
    );
    for n in ["x", "v", "F_applied"] {
        let v = md.variable(n).unwrap();
        assert_eq!(v.causality, Causality::Output, "{n}");
        assert_eq!(v.fmi3.unwrap().ty, Fmi3Type::Float64);
    }
    assert_eq!(
        md.variable("n_substeps").unwrap().fmi3.unwrap().ty,
        Fmi3Type::Int32
    );
    assert!(md.co_simulation.can_get_and_set_fmu_state);

    // 1000 steps, bit for bit the Rust reference.
    steps_like_the_reference(&fmu, "pythonfmu3");

    // FMU state: get, step, set back, step again: the same values.
    let mut inst = Instance::new(&fmu, "state").unwrap();
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.set_real_by_name("x0", 0.4).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    inst.set_real_by_name("F", 2.0).unwrap();
    inst.do_step(0.0, 0.1, false).unwrap();
    let s = inst.get_fmu_state().unwrap();
    inst.do_step(0.1, 0.1, false).unwrap();
    let once = inst.get_real_by_name("x").unwrap();
    inst.set_fmu_state(&s).unwrap();
    inst.do_step(0.1, 0.1, false).unwrap();
    assert_eq!(
        inst.get_real_by_name("x").unwrap().to_bits(),
        once.to_bits()
    );
    inst.free_fmu_state(s).unwrap();
    drop(inst);

    // The same trace as fmpy's, bit for bit.
    let dir = tempfile::tempdir().unwrap();
    let mut start_values: Vec<(String, f64)> = real_params(&P)
        .iter()
        .map(|(n, v)| ((*n).to_owned(), *v))
        .collect();
    start_values.push(("n_substeps".into(), f64::from(P.n_substeps)));
    start_values.push(("F".into(), 3.5));
    let opts = SimOptions {
        t_end: 5.0,
        dt: 0.01,
        start_values: start_values.clone(),
        start_strings: Vec::new(),
        input: None,
        tolerance: None,
    };
    let csv = dir.path().join("msd3.csv");
    simulate(&fmu, &opts, None)
        .unwrap()
        .write_csv(&csv)
        .unwrap();
    let cases = serde_json::json!([{
        "name": "pythonfmu3-msd",
        "fmu": path.display().to_string(),
        "start_values": start_values.iter().map(|(n, v)| (n.clone(), serde_json::json!(*v))).collect::<serde_json::Map<_, _>>(),
        "dt": 0.01,
        "t_end": 5.0,
        "harness": csv.display().to_string(),
    }]);
    let cases_path = dir.path().join("cases.json");
    std::fs::write(&cases_path, cases.to_string()).unwrap();
    let python = support::python();
    let out = Command::new(&python)
        .arg(support::root().join("tests/fmpy/fmi3_compare.py"))
        .arg(&cases_path)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.contains(r#""ok": true"#),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
