//! Every error kind of the importer, each from a deliberately broken FMU (or
//! model description), plus our own QuadrotorAttitude description parsed.

mod common;

use std::path::Path;

use rsddpg_harness::model_description::{Causality, Initial, Value, VarType, Variability};
use rsddpg_harness::{Error, Fmu, Instance, ModelDescription};

fn open_err(path: &Path) -> Error {
    Fmu::open(path).expect_err("opening should fail")
}

fn so_bytes(dir: &Path, defines: &[&str]) -> Vec<u8> {
    let so = dir.join(format!("lib-{}.so", defines.join("-")));
    common::compile_dahlquist(&so, defines);
    std::fs::read(so).unwrap()
}

#[test]
fn our_quadrotor_model_description_parses() {
    let xml = quadrotor_attitude::model_description::model_description_xml();
    let md = ModelDescription::parse(&xml, Path::new("QuadrotorAttitude")).unwrap();
    assert_eq!(md.model_name, "QuadrotorAttitude");
    assert_eq!(md.co_simulation.model_identifier, "QuadrotorAttitude");
    assert!(md.co_simulation.can_handle_variable_communication_step_size);
    assert!(md.co_simulation.can_get_and_set_fmu_state);
    assert!(md.co_simulation.can_serialize_fmu_state);
    assert!(md.co_simulation.can_not_use_memory_management_functions);
    let de = md.default_experiment.unwrap();
    assert_eq!(
        (de.start_time, de.stop_time, de.step_size),
        (Some(0.0), Some(10.0), Some(0.01))
    );

    // SPEC §1's table, name by name.
    for n in ["u_x", "u_y", "u_z", "d_x", "d_y", "d_z"] {
        let v = md.variable(n).unwrap();
        assert_eq!(
            (v.causality, v.variability, v.ty),
            (Causality::Input, Variability::Continuous, VarType::Real),
            "{n}"
        );
        assert_eq!(v.start, Some(Value::Real(0.0)), "{n}");
        assert_eq!(v.unit.as_deref(), Some("1"), "{n}");
    }
    for (n, unit) in [
        ("phi", "rad"),
        ("theta", "rad"),
        ("psi", "rad"),
        ("p", "rad/s"),
        ("q", "rad/s"),
        ("r", "rad/s"),
    ] {
        let v = md.variable(n).unwrap();
        assert_eq!(v.causality, Causality::Output, "{n}");
        assert_eq!(v.initial, Some(Initial::Calculated), "{n}");
        assert_eq!(v.start, None, "{n}");
        assert_eq!(v.unit.as_deref(), Some(unit), "{n}");
    }
    for n in ["tau_x", "tau_y", "tau_z"] {
        let v = md.variable(n).unwrap();
        assert_eq!(v.causality, Causality::Output, "{n}");
        assert_eq!(v.unit.as_deref(), Some("N.m"), "{n}");
    }
    let real = |n: &str| match md.variable(n).unwrap().start {
        Some(Value::Real(x)) => x,
        ref o => panic!("{n}: {o:?}"),
    };
    assert_eq!(
        (real("Ixx"), real("Iyy"), real("Izz")),
        (7.5e-3, 7.5e-3, 1.3e-2)
    );
    assert_eq!(
        (real("tau_max_x"), real("tau_max_y"), real("tau_max_z")),
        (0.2, 0.2, 0.1)
    );
    assert_eq!(real("internal_step"), 0.0025);
    assert_eq!(real("disturbance_std"), 0.1);
    assert_eq!(real("disturbance_hold"), 0.01);
    assert_eq!(real("periodic_amplitude"), 1.0);
    assert_eq!(real("periodic_frequency"), 1.0);
    for n in [
        "phi0",
        "theta0",
        "psi0",
        "p0",
        "q0",
        "r0",
        "Ixx",
        "tau_max_x",
        "internal_step",
        "disturbance_hold",
    ] {
        let v = md.variable(n).unwrap();
        assert_eq!(
            (v.causality, v.variability),
            (Causality::Parameter, Variability::Fixed),
            "{n}"
        );
    }
    for n in [
        "disturbance_std",
        "periodic_amplitude",
        "periodic_frequency",
        "disturbance_start",
    ] {
        assert_eq!(
            md.variable(n).unwrap().variability,
            Variability::Tunable,
            "{n}"
        );
    }
    for (n, var) in [
        ("disturbance_mode", Variability::Tunable),
        ("disturbance_seed", Variability::Fixed),
    ] {
        let v = md.variable(n).unwrap();
        assert_eq!((v.ty, v.variability), (VarType::Integer, var), "{n}");
        assert_eq!(v.start, Some(Value::Integer(0)), "{n}");
    }
    // ModelStructure: Outputs are exactly the outputs (1-based indices).
    let mut outs: Vec<usize> = md.model_structure.outputs.iter().map(|u| u.index).collect();
    outs.sort();
    let mut expect: Vec<usize> = md
        .variables
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect();
    expect.sort();
    assert_eq!(outs, expect);
    assert_eq!(expect.len(), 15, "phi..tau_z and phi_meas..r_meas");
    // Every unit used is defined.
    for v in &md.variables {
        if let Some(u) = &v.unit {
            assert!(md.unit(u).is_some(), "unit {u} of {} is defined", v.name);
        }
    }
}

#[test]
fn not_a_zip() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("text.fmu");
    std::fs::write(&p, "this is not a zip archive").unwrap();
    match open_err(&p) {
        Error::NotAZip { path, .. } => assert_eq!(path, p),
        e => panic!("{e:?}"),
    }
}

#[test]
fn missing_file_is_an_io_error_naming_the_path() {
    let p = Path::new("/nonexistent/dir/x.fmu");
    match open_err(p) {
        Error::Io { path, .. } => assert_eq!(path, p),
        e => panic!("{e:?}"),
    }
}

#[test]
fn no_model_description() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("empty.fmu");
    common::write_zip(
        &p,
        &[("binaries/linux64/Dahlquist.so", so_bytes(dir.path(), &[]))],
    );
    match open_err(&p) {
        Error::NoModelDescription { path } => assert_eq!(path, p),
        e => panic!("{e:?}"),
    }
}

fn fmu_with_xml(dir: &Path, name: &str, xml: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    common::write_zip(
        &p,
        &[
            ("modelDescription.xml", xml.as_bytes().to_vec()),
            ("binaries/linux64/Dahlquist.so", so_bytes(dir, &[])),
        ],
    );
    p
}

#[test]
fn malformed_xml() {
    let dir = tempfile::tempdir().unwrap();
    let good = common::dahlquist_xml();
    let cases: Vec<(&str, String, &str)> = vec![
        ("truncated", good[..good.len() / 2].to_string(), ""),
        ("not xml", "hello".into(), "root"),
        (
            "wrong root",
            r#"<model fmiVersion="2.0"/>"#.into(),
            "<model>",
        ),
        (
            "no guid",
            good.replace(r#"guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}""#, ""),
            "guid",
        ),
        (
            "bad number",
            good.replace(
                r#"<Real start="1" unit="1/s"/>"#,
                r#"<Real start="one" unit="1/s"/>"#,
            ),
            "variable \"k\"",
        ),
        (
            "bad causality",
            good.replace(r#"causality="input""#, r#"causality="sideways""#),
            "sideways",
        ),
        (
            "bad index",
            good.replace(r#"<Unknown index="4"/>"#, r#"<Unknown index="99"/>"#),
            "99",
        ),
        (
            "duplicate name",
            good.replace(r#"name="steps""#, r#"name="x""#),
            "not unique",
        ),
        (
            "bad identifier",
            good.replace(
                r#"modelIdentifier="Dahlquist""#,
                r#"modelIdentifier="Dahl quist""#,
            ),
            "C identifier",
        ),
    ];
    for (what, xml, needle) in cases {
        let p = fmu_with_xml(dir.path(), "m.fmu", &xml);
        match open_err(&p) {
            Error::MalformedXml { path, message } => {
                assert_eq!(path, p, "{what}");
                assert!(message.contains(needle), "{what}: {message}");
            }
            e => panic!("{what}: {e:?}"),
        }
    }
}

#[test]
fn wrong_fmi_version() {
    let dir = tempfile::tempdir().unwrap();
    for v in ["1.0", "4.0"] {
        let xml =
            common::dahlquist_xml().replace(r#"fmiVersion="2.0""#, &format!(r#"fmiVersion="{v}""#));
        let p = fmu_with_xml(dir.path(), "v.fmu", &xml);
        match open_err(&p) {
            Error::UnsupportedFmiVersion { path, version } => {
                assert_eq!((path, version.as_str()), (p, v));
            }
            e => panic!("{e:?}"),
        }
    }
    // A 2.0 document that calls itself 3.0 is read as 3.0, and what is
    // not 3.0 in it is named.
    let xml = common::dahlquist_xml().replace(r#"fmiVersion="2.0""#, r#"fmiVersion="3.0""#);
    let p = fmu_with_xml(dir.path(), "v3.fmu", &xml);
    let e = open_err(&p).to_string();
    assert!(e.contains("unknown variant `ScalarVariable`"), "{e}");
}

#[test]
fn no_co_simulation() {
    let dir = tempfile::tempdir().unwrap();
    let good = common::dahlquist_xml();
    let start = good.find("<CoSimulation").unwrap();
    let end = start + good[start..].find("/>").unwrap() + 2;
    let xml = format!(
        "{}<ModelExchange modelIdentifier=\"Dahlquist\"/>{}",
        &good[..start],
        &good[end..]
    );
    let p = fmu_with_xml(dir.path(), "me.fmu", &xml);
    match open_err(&p) {
        Error::NoCoSimulation { path } => assert_eq!(path, p),
        e => panic!("{e:?}"),
    }
}

#[test]
fn missing_binary() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nobin.fmu");
    common::write_zip(
        &p,
        &[
            ("modelDescription.xml", common::dahlquist_xml().into_bytes()),
            ("binaries/win64/Dahlquist.dll", b"MZ".to_vec()),
        ],
    );
    match open_err(&p) {
        Error::MissingBinary {
            fmu,
            platform,
            expected,
        } => {
            assert_eq!(fmu, p);
            assert_eq!(platform, "linux64");
            assert_eq!(expected, "binaries/linux64/Dahlquist.so");
        }
        e => panic!("{e:?}"),
    }
}

#[test]
fn binary_that_is_not_a_library() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("junk.fmu");
    common::write_zip(
        &p,
        &[
            ("modelDescription.xml", common::dahlquist_xml().into_bytes()),
            ("binaries/linux64/Dahlquist.so", b"not an ELF file".to_vec()),
        ],
    );
    match open_err(&p) {
        Error::LoadLibrary { path, .. } => assert!(path.ends_with("binaries/linux64/Dahlquist.so")),
        e => panic!("{e:?}"),
    }
}

#[test]
fn missing_symbol() {
    let dir = tempfile::tempdir().unwrap();
    let p = common::dahlquist_fmu_with(dir.path(), &common::dahlquist_xml(), &["OMIT_DO_STEP"]);
    match open_err(&p) {
        Error::MissingSymbol { path, symbol } => {
            assert_eq!(symbol, "fmi2DoStep");
            assert!(path.ends_with("binaries/linux64/Dahlquist.so"));
        }
        e => panic!("{e:?}"),
    }
}

#[test]
fn instantiate_returns_null() {
    let dir = tempfile::tempdir().unwrap();
    let xml =
        common::dahlquist_xml().replace("{8c4e810f-3df3-4a00-8276-176fa3c9f000}", "{not-the-guid}");
    let fmu = Fmu::open(fmu_with_xml(dir.path(), "guid.fmu", &xml)).unwrap();
    match Instance::new(&fmu, "inst1") {
        Err(Error::InstantiateFailed {
            model,
            instance,
            log,
        }) => {
            assert_eq!((model.as_str(), instance.as_str()), ("Dahlquist", "inst1"));
            assert_eq!(log.0[0].message, "wrong GUID \"{not-the-guid}\"");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn unknown_variable() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::dahlquist_fmu(dir.path())).unwrap();
    match fmu.model_description().variable("y") {
        Err(Error::UnknownVariable { name, model }) => {
            assert_eq!((name.as_str(), model.as_str()), ("y", "Dahlquist"));
        }
        other => panic!("{other:?}"),
    }
    let mut inst = Instance::new(&fmu, "i").unwrap();
    let e = inst.set_real_by_name("y", 1.0).unwrap_err();
    assert_eq!(e.to_string(), "unknown variable 'y' in Dahlquist");
}

#[test]
fn call_returning_error_carries_the_log() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::dahlquist_fmu(dir.path())).unwrap();
    let mut inst = Instance::new(&fmu, "early").unwrap();
    // fmi2GetReal before initialisation is not allowed (FMI 2.0 state machine).
    let e = inst.get_real_by_name("x").unwrap_err();
    match &e {
        Error::Call { function, log, .. } => {
            assert_eq!(*function, "fmi2GetReal");
            assert!(
                log.to_string()
                    .contains("not allowed before fmi2EnterInitializationMode"),
                "{log}"
            );
        }
        other => panic!("{other:?}"),
    }
}
