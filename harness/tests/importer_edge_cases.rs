//! What FMUs written elsewhere do and the importer must follow (#12), each
//! shown with a variant of the C test FMU (tests/c-fmu/dahlquist.c):
//! - an FMU that asks to stop (fmi2Discard + fmi2Terminated, like the
//!   Reference FMUs' Stair at t = 9): the run ends there with its trace;
//! - String variables: set as start values and traced as outputs;
//! - canBeInstantiatedOnlyOncePerProcess="true": one live instance.

mod common;

use rsddpg_harness::{simulate, Error, Fmu, Instance, SimOptions};

fn options(t_end: f64, dt: f64) -> SimOptions {
    SimOptions {
        t_end,
        dt,
        start_values: vec![],
        start_strings: vec![],
        input: None,
        tolerance: None,
    }
}

#[test]
fn an_fmu_that_asks_to_stop_ends_the_run_with_its_trace() {
    let dir = tempfile::tempdir().unwrap();
    let path = common::dahlquist_fmu_with(dir.path(), &common::dahlquist_xml(), &["STOP_AT=0.45"]);
    let fmu = Fmu::open(path).unwrap();
    let trace = simulate(&fmu, &options(2.0, 0.1), None).expect("an early stop is no error");
    // Rows at 0, 0.1, …, 0.4; the step 0.4 → 0.5 passes STOP_AT and is
    // answered with Discard + Terminated; the last row is at
    // fmi2LastSuccessfulTime = 0.5, as fmpy records it.
    let t = trace.column("time").unwrap();
    assert_eq!(t.len(), 6, "{t:?}");
    assert_eq!(*t.last().unwrap(), 0.5);
    let stop = trace.stopped_early.as_ref().expect("stopped early");
    assert_eq!(stop.time, 0.5);
    assert!(stop.message.contains("fmi2Terminated"), "{}", stop.message);
    assert!(stop.message.contains("stop requested"), "{}", stop.message);
    let x = trace.column("x").unwrap();
    assert!((x[5] - (-0.5f64).exp()).abs() < 1e-10, "x(0.5) = {}", x[5]);
    // The trace is written, and the sidecar says why it is short.
    let csv = dir.path().join("stair.csv");
    trace.write(&csv).unwrap();
    assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), 7);
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(csv.with_extension("json")).unwrap())
            .unwrap();
    assert_eq!(side["stopped_early"]["time"], 0.5);
    assert_eq!(side["rows"], 6);
}

#[test]
fn a_failing_terminate_after_the_stop_keeps_the_trace() {
    let dir = tempfile::tempdir().unwrap();
    let path = common::dahlquist_fmu_with(
        dir.path(),
        &common::dahlquist_xml(),
        &["STOP_AT=0.45", "REFUSE_TERMINATE_AFTER_STOP"],
    );
    let trace = simulate(&Fmu::open(path).unwrap(), &options(2.0, 0.1), None).unwrap();
    assert_eq!(trace.n_rows(), 6);
    let stop = trace.stopped_early.unwrap();
    assert!(stop.message.contains("fmi2Terminate"), "{}", stop.message);
}

#[test]
fn a_run_that_ends_before_the_stop_is_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let path = common::dahlquist_fmu_with(dir.path(), &common::dahlquist_xml(), &["STOP_AT=5"]);
    let trace = simulate(&Fmu::open(path).unwrap(), &options(1.0, 0.1), None).unwrap();
    assert_eq!(trace.n_rows(), 11);
    assert!(trace.stopped_early.is_none());
}

/// The Dahlquist description plus a String output `phase` (vr 9).
fn xml_with_string_output() -> String {
    common::dahlquist_xml()
        .replace(
            "  </ModelVariables>",
            r#"    <!-- 9 -->
    <ScalarVariable name="phase" valueReference="9" causality="output" variability="discrete" initial="exact">
      <String start="high"/>
    </ScalarVariable>
  </ModelVariables>"#,
        )
        .replace(
            "      <Unknown index=\"4\"/>\n    </Outputs>",
            "      <Unknown index=\"4\"/>\n      <Unknown index=\"9\"/>\n    </Outputs>",
        )
}

#[test]
fn string_variables_are_set_and_traced() {
    let dir = tempfile::tempdir().unwrap();
    let path = common::dahlquist_fmu_with(dir.path(), &xml_with_string_output(), &[]);
    let fmu = Fmu::open(path).unwrap();
    let label = "run 7, \"quoted\"";
    let opts = SimOptions {
        start_strings: vec![("label".into(), label.into())],
        ..options(1.0, 0.1)
    };
    let trace = simulate(&fmu, &opts, None).unwrap();
    // The String parameter took the value (the sidecar lists it).
    let got = trace.parameters.iter().find(|(n, _)| n == "label").unwrap();
    assert_eq!(
        got.1,
        rsddpg_harness::model_description::Value::String(label.into())
    );
    // The String output is traced: x = exp(−t) falls below 0.5 at t ≈ 0.69.
    let phase = trace.string_column("phase").unwrap();
    assert_eq!(phase.len(), trace.n_rows());
    assert_eq!(phase[..7], ["high"; 7]);
    assert_eq!(phase[7..], ["low"; 4]);
    let csv = dir.path().join("strings.csv");
    trace.write(&csv).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert!(lines.next().unwrap().ends_with(",phase"));
    assert!(lines.next().unwrap().ends_with(",high"));
    let side = std::fs::read_to_string(csv.with_extension("json")).unwrap();
    assert!(side.contains("run 7, \\\"quoted\\\""), "{side}");
    // A text value for a numeric variable is refused, naming it.
    let bad = SimOptions {
        start_strings: vec![("k".into(), "fast".into())],
        ..options(1.0, 0.1)
    };
    match simulate(&fmu, &bad, None) {
        Err(Error::WrongType { name, .. }) => assert_eq!(name, "k"),
        other => panic!("expected WrongType, got {other:?}"),
    }
}

#[test]
fn an_fmu_that_can_be_instantiated_only_once_per_process_gets_one_instance() {
    let dir = tempfile::tempdir().unwrap();
    let xml = common::dahlquist_xml().replace(
        "modelIdentifier=\"Dahlquist\"",
        "modelIdentifier=\"Dahlquist\"\n    canBeInstantiatedOnlyOncePerProcess=\"true\"",
    );
    let path = common::dahlquist_fmu_with(dir.path(), &xml, &["ONCE_PER_PROCESS"]);
    let fmu = Fmu::open(&path).unwrap();
    assert!(
        fmu.model_description()
            .co_simulation
            .can_be_instantiated_only_once_per_process
    );
    let first = Instance::new(&fmu, "first").unwrap();
    // Refused by the importer, before the FMU is asked (whose global state
    // would otherwise be shared) — also through a second handle of the file.
    let other_handle = Fmu::open(&path).unwrap();
    for f in [&fmu, &other_handle] {
        match Instance::new(f, "second") {
            Err(Error::OncePerProcess { live, instance, .. }) => {
                assert_eq!((live.as_str(), instance.as_str()), ("first", "second"));
            }
            other => panic!("expected OncePerProcess, got {other:?}"),
        }
    }
    drop(first);
    let again = Instance::new(&fmu, "again").expect("the slot is free once the first is dropped");
    drop(again);
    // Simulations instantiate one at a time: fine.
    for _ in 0..2 {
        simulate(&fmu, &options(0.2, 0.1), None).unwrap();
    }
}

#[test]
fn instance_options_travel_with_the_fmu_handle() {
    use rsddpg_harness::InstanceOptions;
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::dahlquist_fmu(dir.path())).unwrap();
    // The library reads no environment variable: off unless asked.
    assert_eq!(fmu.instance_options(), InstanceOptions::default());
    let on = InstanceOptions {
        echo_log: true,
        ..InstanceOptions::default()
    };
    let fmu = fmu.with_instance_options(on);
    assert_eq!(fmu.instance_options(), on);
    assert_eq!(fmu.clone().instance_options(), on, "clones keep them");
    // Instance::new uses them (echoing to stderr does not change results).
    let trace = simulate(&fmu, &options(0.2, 0.1), None).unwrap();
    assert_eq!(trace.n_rows(), 3);
}
