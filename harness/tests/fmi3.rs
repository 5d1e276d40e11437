//! The importer on an FMI 3.0 FMU that is not ours: Decay3 (c-fmu3/, built
//! from C here), der(x[i]) = -k x[i] + u for an array x of 3, with a
//! variable of each kind a task or a trace meets (Float32, Int8, UInt64,
//! an Int64 beyond i32, Boolean, String, Binary, a 2×2 matrix parameter),
//! FMU state, and terminateSimulation. What 3.0 features the importer does
//! not run (no Co-Simulation interface, clocks) are refused at load.

mod common;

use rsddpg_harness::model_description::{Causality, Fmi3Type, Value, VarType, Variability};
use rsddpg_harness::{simulate, Env, EnvSpec, Error, Fmu, FmuEnv, Instance, SimOptions};

fn exact(x0: f64, k: f64, u: f64, t: f64) -> f64 {
    u / k + (x0 - u / k) * (-k * t).exp()
}

fn opts(t_end: f64, dt: f64, start_values: &[(&str, f64)]) -> SimOptions {
    SimOptions {
        t_end,
        dt,
        start_values: start_values
            .iter()
            .map(|(n, v)| ((*n).to_owned(), *v))
            .collect(),
        start_strings: Vec::new(),
        input: None,
        tolerance: None,
    }
}

#[test]
fn parses_arrays_types_and_structure_of_a_3_0_description() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::decay3_fmu(dir.path())).unwrap();
    let md = fmu.model_description();
    assert!(md.is_fmi3());
    assert_eq!(md.fmi_version, "3.0");
    assert_eq!(md.guid, "{5b0f6a3e-2f4d-4c1e-9a57-3d0c0de30003}");
    assert_eq!(fmu.version(), "3.0");
    assert!(md.co_simulation.can_get_and_set_fmu_state);
    // x (Dimension from the structural parameter n = 3) becomes x[1..3].
    for (i, start) in [(1, 1.0), (2, 2.0), (3, 3.0)] {
        let v = md.variable(&format!("x[{i}]")).unwrap();
        assert_eq!(v.causality, Causality::Output);
        assert_eq!(v.ty, VarType::Real);
        assert_eq!(v.start, Some(Value::Real(start)));
        let f = v.fmi3.unwrap();
        assert_eq!(
            (f.ty, f.value_reference, f.element),
            (Fmi3Type::Float64, 3, Some((i - 1, 3)))
        );
    }
    assert!(
        md.variable("x").is_err(),
        "an array is addressed by element"
    );
    // der(x)[i] is the derivative of x[i] (1-based indices).
    let dx2 = md.variable("der(x)[2]").unwrap();
    let x2 = md.variables.iter().position(|v| v.name == "x[2]").unwrap();
    assert_eq!(dx2.derivative, Some(x2 + 1));
    // M: 2×2, row-major.
    assert_eq!(md.variable("M[2,1]").unwrap().start, Some(Value::Real(3.0)));
    assert_eq!(
        md.variable("M[1,2]").unwrap().fmi3.unwrap().element,
        Some((1, 4))
    );
    let n = md.variable("n").unwrap();
    assert_eq!(n.causality, Causality::StructuralParameter);
    assert_eq!(n.fmi3.unwrap().ty, Fmi3Type::UInt64);
    // The 2.0 categories, the exact types, the 3.0 defaults.
    let ty = |n: &str| {
        (
            md.variable(n).unwrap().ty,
            md.variable(n).unwrap().fmi3.unwrap().ty,
        )
    };
    assert_eq!(ty("y32"), (VarType::Real, Fmi3Type::Float32));
    assert_eq!(ty("i8_in"), (VarType::Integer, Fmi3Type::Int8));
    assert_eq!(ty("positive"), (VarType::Boolean, Fmi3Type::Boolean));
    assert_eq!(ty("blob_in"), (VarType::String, Fmi3Type::Binary));
    assert_eq!(
        md.variable("i8_in").unwrap().variability,
        Variability::Discrete
    );
    assert_eq!(
        md.variable("u").unwrap().variability,
        Variability::Continuous
    );
    assert_eq!(
        md.variable("i8_in").unwrap().start,
        Some(Value::Integer(-3))
    );
    assert_eq!(
        md.variable("big").unwrap().start,
        None,
        "5e9 is outside i32"
    );
    assert_eq!(
        md.variable("label").unwrap().start,
        Some(Value::String("decay".into()))
    );
    assert_eq!(md.variable("k").unwrap().unit.as_deref(), Some("1/s"));
    // ModelStructure by value reference → scalar indices: x's 3 elements,
    // then the other outputs.
    assert_eq!(md.model_structure.outputs.len(), 3 + 7);
    assert_eq!(md.model_structure.derivatives.len(), 3);
    // Importer references are scalar indices.
    for (i, v) in md.variables.iter().enumerate() {
        assert_eq!(v.value_reference as usize, i);
    }
}

#[test]
fn simulates_the_exact_solution_with_typed_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::decay3_fmu(dir.path())).unwrap();
    let (k, u) = (2.0, 0.5);
    let tr = simulate(
        &fmu,
        &opts(
            2.0,
            0.1,
            &[("k", k), ("u", u), ("x[2]", -1.0), ("i8_in", 100.0)],
        ),
        None,
    )
    .unwrap();
    let t = tr.column("time").unwrap();
    assert_eq!(t.len(), 21);
    for (i, x0) in [(1, 1.0), (2, -1.0), (3, 3.0)] {
        let x = tr.column(&format!("x[{i}]")).unwrap();
        let err = t
            .iter()
            .zip(&x)
            .map(|(&t, &x)| (x - exact(x0, k, u, t)).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-12, "x[{i}]: {err:e}");
    }
    let x1 = tr.column("x[1]").unwrap();
    let y32 = tr.column("y32").unwrap();
    assert_eq!(
        y32[5],
        f64::from(2.5f32 * x1[5] as f32),
        "Float32 arithmetic"
    );
    assert!(
        tr.column("i8_out").unwrap().iter().all(|&v| v == 127.0),
        "saturated Int8"
    );
    let steps = tr.column("steps").unwrap();
    assert_eq!((steps[0], steps[20]), (0.0, 20.0));
    let pos = tr.column("positive").unwrap();
    assert_eq!(pos[0], 1.0);
    assert_eq!(pos[20], 0.0, "x[1] → u/k = 0.25");
    assert_eq!(tr.string_column("echo").unwrap()[0], "decay");
    assert_eq!(tr.string_column("blob_out").unwrap()[3], "cafe");
    assert_eq!(tr.column("trace_M").unwrap()[0], 5.0);
    // A 64-bit parameter outside i32 is still reported.
    let big = tr
        .parameters
        .iter()
        .find(|(n, _)| n == "big")
        .map(|(_, v)| v.clone());
    assert_eq!(big, Some(Value::Real(5e9)));
}

#[test]
fn typed_access_by_name_arrays_and_fmu_state() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::decay3_fmu(dir.path())).unwrap();
    let mut inst = Instance::new(&fmu, "d3").unwrap();
    inst.setup_experiment(None, 0.0, None).unwrap();
    // An element write is a read-modify-write of its array.
    inst.set_number("M[2,2]", 10.0).unwrap();
    inst.set_number("x[3]", 7.0).unwrap();
    inst.set_number("gain", 0.5).unwrap();
    inst.set_number("i8_in", -100.0).unwrap();
    let e = inst.set_number("i8_in", 200.0).unwrap_err();
    assert!(matches!(e, Error::WrongType { .. }), "{e}");
    assert!(e.to_string().contains("out of range for Int8"), "{e}");
    inst.set_value("blob_in", &Value::String("00ff10".into()))
        .unwrap();
    inst.set_value("label", &Value::String("tuned".into()))
        .unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    assert_eq!(inst.get_number("trace_M").unwrap(), 11.0);
    assert_eq!(inst.get_number("x[3]").unwrap(), 7.0);
    assert_eq!(inst.get_number("x[2]").unwrap(), 2.0);
    assert_eq!(inst.get_number("i8_out").unwrap(), -128.0);
    assert_eq!(inst.get_number("y32").unwrap(), 0.5);
    assert!(inst.get_boolean_by_name("positive").unwrap());
    let vr = |inst: &Instance, n: &str| inst.value_reference(n).unwrap();
    let (blob, echo) = (vr(&inst, "blob_out"), vr(&inst, "echo"));
    assert_eq!(inst.get_string(&[blob, echo]).unwrap(), ["00ff10", "tuned"]);
    // Int64 beyond i32: exact as i64, an error as i32.
    let big = vr(&inst, "big");
    let mut i = [0i64];
    inst.get_int64(&[big], &mut i).unwrap();
    assert_eq!(i[0], 5_000_000_000);
    let e = inst.get_integer(&[big], &mut [0]).unwrap_err();
    assert!(e.to_string().contains("does not fit an i32"), "{e}");
    assert_eq!(inst.get_number("big").unwrap(), 5e9);
    // Reading the three elements of x in one call, mixed with a scalar.
    let refs: Vec<u32> = ["x[1]", "u", "x[3]"].iter().map(|n| vr(&inst, n)).collect();
    let mut v = [0.0; 3];
    inst.get_real(&refs, &mut v).unwrap();
    assert_eq!(v, [1.0, 0.0, 7.0]);
    // FMU state: get, step, set back, step again: the same values; and
    // through serialisation.
    let s = inst.get_fmu_state().unwrap();
    inst.do_step(0.0, 0.3, false).unwrap();
    let after = inst.get_number("x[1]").unwrap();
    inst.set_fmu_state(&s).unwrap();
    assert_eq!(inst.get_number("x[1]").unwrap(), 1.0);
    let bytes = inst.serialize_fmu_state(&s).unwrap();
    inst.do_step(0.0, 0.3, false).unwrap();
    assert_eq!(inst.get_number("x[1]").unwrap(), after);
    let s2 = inst.deserialize_fmu_state(&bytes).unwrap();
    inst.set_fmu_state(&s2).unwrap();
    assert_eq!(inst.get_number("steps").unwrap(), 0.0);
    inst.free_fmu_state(s).unwrap();
    // Calls that 3.0 has no counterpart of say so.
    let e = inst.do_step_status().unwrap_err();
    assert!(e.to_string().contains("FMI 2.0 only"), "{e}");
    // An output is the FMU's to refuse, with its log attached.
    let e = inst.set_number("steps", 1.0).unwrap_err();
    assert!(e.to_string().contains("nothing settable"), "{e}");
    drop(inst);
    // A structural parameter is not a start value a run may set.
    let e = simulate(&fmu, &opts(1.0, 0.1, &[("n", 4.0)]), None).unwrap_err();
    assert!(e.to_string().contains("structural parameter"), "{e}");
}

#[test]
fn terminate_simulation_ends_the_trace_and_the_episode() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(common::decay3_fmu(dir.path())).unwrap();
    let tr = simulate(&fmu, &opts(2.0, 0.1, &[("t_stop", 0.45)]), None).unwrap();
    let stop = tr.stopped_early.as_ref().expect("stopped early");
    assert!(
        stop.message.contains("terminateSimulation"),
        "{}",
        stop.message
    );
    let t = tr.column("time").unwrap();
    assert!((t[t.len() - 1] - 0.5).abs() < 1e-12, "{t:?}");
    // An environment over it: the step that reaches t_stop is terminal.
    let spec = EnvSpec {
        obs: vec!["x[1]".into(), "x[2]".into()],
        state: Vec::new(),
        act: vec!["u".into()],
        x0_params: vec!["x[1]".into(), "x[2]".into()],
        dt: 0.1,
    };
    let mut env = FmuEnv::new(&fmu, spec).unwrap();
    let mut obs = [0.0; 2];
    env.reset(&[0.5, -0.5], &[("t_stop", 0.25)], &mut obs)
        .unwrap();
    assert_eq!(obs, [0.5, -0.5]);
    let mut ended = Vec::new();
    for _ in 0..3 {
        env.step(&[1.0], &mut obs).unwrap();
        ended.push(env.terminated());
    }
    assert_eq!(ended, [false, false, true]);
    // A new episode starts fresh.
    env.reset(&[0.5, -0.5], &[], &mut obs).unwrap();
    env.step(&[0.0], &mut obs).unwrap();
    assert!(!env.terminated());
    assert!((obs[0] - exact(0.5, 1.0, 0.0, 0.1)).abs() < 1e-15);
}

#[test]
fn what_the_importer_does_not_run_is_refused_at_load_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let xml = common::decay3_xml();
    // Scheduled Execution only (like the Reference FMUs' Clocks).
    let se = xml.replace("<CoSimulation", "<ScheduledExecution");
    let e = Fmu::open(common::decay3_fmu_with(dir.path(), &se)).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("no Co-Simulation interface (it offers Scheduled Execution"),
        "{msg}"
    );
    assert_eq!(msg.lines().count(), 1);
    // A clock.
    let clock = xml.replace(
        "<Float64 name=\"u\"",
        "<Clock name=\"tick\" valueReference=\"99\" causality=\"input\" intervalVariability=\"constant\" intervalDecimal=\"1\"/>\n    <Float64 name=\"u\"",
    );
    let e = Fmu::open(common::decay3_fmu_with(dir.path(), &clock)).unwrap_err();
    assert!(e.to_string().contains("declares the Clock \"tick\""), "{e}");
    // A dimension nobody sizes.
    let undim = xml.replace(
        "<Dimension valueReference=\"1\"/>",
        "<Dimension valueReference=\"77\"/>",
    );
    let e = Fmu::open(common::decay3_fmu_with(dir.path(), &undim)).unwrap_err();
    assert!(e.to_string().contains("a Dimension without a start"), "{e}");
    // The 3.0 binary lives under the 3.0 platform tuple.
    let f = std::fs::File::open(common::decay3_fmu(dir.path())).unwrap();
    let names: Vec<String> = zip::ZipArchive::new(f)
        .unwrap()
        .file_names()
        .map(str::to_owned)
        .collect();
    assert!(names.iter().any(|n| n == "binaries/x86_64-linux/Decay3.so"));
}
