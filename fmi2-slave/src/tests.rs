//! The machinery on a toy model (`x` input, `y = 2x` output, `n` a fixed
//! Integer parameter): the panic guard, NULL handling, the slice checks, the
//! write rules, FMU-state bytes and the model description; and a toy whose
//! table comes from its resources (the `instance_*` methods).

use std::ffi::CStr;
use std::ptr;

use crate::export::*;
use crate::ffi::*;
use crate::instance::{check_fmu_type, check_guid};
use crate::model_description::{ModelDescription, Unknown};
use crate::snapshot::stop_flag;
use crate::*;

#[derive(Debug, Clone, PartialEq)]
struct Row(ScalarVariable<'static>);

impl VariableInfo for Row {
    fn scalar(&self) -> ScalarVariable<'_> {
        self.0
    }
}

const fn row(
    name: &'static str,
    vr: u32,
    ty: VarType,
    causality: Causality,
    variability: Variability,
) -> Row {
    Row(ScalarVariable {
        name,
        value_reference: vr,
        description: "toy",
        ty,
        causality,
        variability,
        initial: None,
        start: None,
        min: None,
        max: None,
        unit: None,
    })
}

static ROWS: [Row; 3] = [
    row(
        "x",
        0,
        VarType::Real,
        Causality::Input,
        Variability::Continuous,
    ),
    row(
        "y",
        1,
        VarType::Real,
        Causality::Output,
        Variability::Continuous,
    ),
    row(
        "n",
        2,
        VarType::Integer,
        Causality::Parameter,
        Variability::Fixed,
    ),
];

#[derive(Debug, Clone, PartialEq)]
struct Toy {
    t: f64,
    x: f64,
    n: i32,
    /// With a resource location: this instance's own table (the static
    /// rows plus a tunable `k`), GUID and interface hash.
    own: Option<(Vec<Row>, String, u64)>,
}

impl Toy {
    fn new(own: Option<(Vec<Row>, String, u64)>) -> Toy {
        Toy {
            t: 0.0,
            x: 0.0,
            n: 0,
            own,
        }
    }
}

impl Model for Toy {
    const MODEL_IDENTIFIER: &'static str = "Toy";
    const STATE_MAGIC: [u8; 8] = *b"TOY--FMU";
    const STATE_FORMAT_VERSION: u32 = 1;
    const NO_INPUT_DERIVATIVES: &'static str = "a toy";
    type Var = Row;
    type State = Toy;

    fn guid() -> &'static str {
        "{toy}"
    }
    fn table_hash() -> u64 {
        42
    }
    fn variable(vr: u32) -> Option<&'static Row> {
        ROWS.get(vr as usize)
    }
    fn instance_variable(&self, vr: u32) -> Option<&Row> {
        match &self.own {
            Some((rows, ..)) => rows.get(vr as usize),
            None => Self::variable(vr),
        }
    }
    fn instance_guid(&self) -> &str {
        self.own.as_ref().map_or(Self::guid(), |(_, g, _)| g)
    }
    fn instance_table_hash(&self) -> u64 {
        self.own.as_ref().map_or(Self::table_hash(), |o| o.2)
    }
    fn instantiate(resources: Option<&CStr>) -> Result<Self, String> {
        Ok(Toy::new(resources.map(|_| {
            let mut rows = ROWS.to_vec();
            rows.push(row(
                "k",
                3,
                VarType::Real,
                Causality::Parameter,
                Variability::Tunable,
            ));
            (rows, "{toy-with-k}".to_string(), 43)
        })))
    }
    fn reset(&mut self) {
        *self = Toy::new(self.own.take());
    }
    fn time(&self) -> f64 {
        self.t
    }
    fn setup_experiment(&mut self, start_time: f64) {
        self.t = start_time;
    }
    fn exit_initialization_mode(&mut self) -> FmiResult {
        Ok(())
    }
    fn do_step(&mut self, h: f64) -> FmiResult {
        if self.x == 13.0 {
            panic!("unlucky input");
        }
        self.t += h;
        Ok(())
    }
    fn check_real(&self, _: &Row, x: f64) -> FmiResult {
        if x.is_finite() {
            Ok(())
        } else {
            refuse("not finite")
        }
    }
    fn set_real(&mut self, _: MachineState, _: &[u32], values: &[f64]) -> FmiResult {
        for &x in values {
            self.x = x;
        }
        Ok(())
    }
    fn check_integer(&self, _: &Row, _: i32) -> FmiResult {
        Ok(())
    }
    fn set_integer(&mut self, _: MachineState, _: &[u32], values: &[i32]) -> FmiResult {
        for &n in values {
            self.n = n;
        }
        Ok(())
    }
    fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> FmiResult {
        for (&vr, o) in vrs.iter().zip(out) {
            *o = if vr == 0 { self.x } else { 2.0 * self.x };
        }
        Ok(())
    }
    fn get_integer(&self, _: &[u32], out: &mut [i32]) -> FmiResult {
        out.fill(self.n);
        Ok(())
    }
    fn save_state(&self) -> Toy {
        self.clone()
    }
    fn restore_state(&mut self, s: &Toy) -> FmiResult {
        *self = s.clone();
        Ok(())
    }
    fn write_state(snap: &Snapshot<Self>, p: &mut Vec<u8>) {
        p.push(snap.state as u8);
        p.push(u8::from(snap.stop_time.is_some()));
        for x in [snap.stop_time.unwrap_or(0.0), snap.model.t, snap.model.x] {
            p.extend_from_slice(&x.to_le_bytes());
        }
        p.extend_from_slice(&snap.model.n.to_le_bytes());
    }
    fn read_state(p: &[u8]) -> Result<Snapshot<Self>, String> {
        if p.len() != 2 + 24 + 4 {
            return Err("payload has the wrong length".into());
        }
        let f = |k: usize| f64::from_le_bytes(p[2 + 8 * k..10 + 8 * k].try_into().unwrap());
        Ok(Snapshot {
            state: MachineState::from_byte(p[0])?,
            stop_time: stop_flag(p[1])?.then_some(f(0)),
            model: Toy {
                t: f(1),
                x: f(2),
                n: i32::from_le_bytes(p[26..30].try_into().unwrap()),
                own: None,
            },
        })
    }
}

fn toy() -> fmi2Component {
    let inst = Instance::new(
        c"p",
        false,
        Box::new(NoLog),
        Toy::instantiate(None).unwrap(),
    );
    Box::into_raw(Box::new(inst)).cast()
}

#[test]
fn a_panic_is_caught_and_makes_the_instance_unusable() {
    let c = toy();
    let st = guard::<Toy>(c, "test", |_| panic!("boom"));
    assert_eq!(st, fmi2Error);
    // SAFETY: `c` is the live box created above.
    let state = unsafe { &*c.cast::<Instance<Toy>>() }.state();
    assert_eq!(state, MachineState::Error);
    // SAFETY: `c` is live until freed at the end.
    unsafe {
        assert_eq!(fmi2EnterInitializationMode::<Toy>(c), fmi2Error);
        assert_eq!(fmi2Reset::<Toy>(c), fmi2OK);
        assert_eq!(fmi2EnterInitializationMode::<Toy>(c), fmi2OK);
        assert_eq!(fmi2ExitInitializationMode::<Toy>(c), fmi2OK);
        // a panic inside the model, through an exported body
        assert_eq!(fmi2SetReal::<Toy>(c, &0, 1, &13.0), fmi2OK);
        assert_eq!(fmi2DoStep::<Toy>(c, 0.0, 0.1), fmi2Error);
        assert_eq!(fmi2DoStep::<Toy>(c, 0.0, 0.1), fmi2Error, "unusable");
        fmi2FreeInstance::<Toy>(c);
    }
}

#[test]
fn null_component_is_an_error() {
    // SAFETY: NULL is handled before any dereference.
    unsafe {
        assert_eq!(fmi2DoStep::<Toy>(ptr::null_mut(), 0.0, 0.01), fmi2Error);
        assert_eq!(fmi2Reset::<Toy>(ptr::null_mut()), fmi2Error);
        fmi2FreeInstance::<Toy>(ptr::null_mut());
    }
}

#[test]
fn slices_check_null_and_length() {
    // SAFETY: NULL pointers with non-zero length are refused before use.
    unsafe {
        assert!(slice::<f64>(ptr::null(), 0, "x").unwrap().is_empty());
        assert!(slice::<f64>(ptr::null(), 3, "x").is_err());
        assert!(slice_mut::<f64>(ptr::null_mut(), 3, "x").is_err());
        let v = [1.0f64];
        assert!(slice(v.as_ptr(), usize::MAX / 4, "x").is_err());
    }
}

#[test]
fn write_rules_and_all_or_nothing() {
    let mut i = Instance::new(
        c"t",
        false,
        Box::new(NoLog),
        Toy::instantiate(None).unwrap(),
    );
    let e = i.set_real(&[0, 1], &[1.0, 1.0]).unwrap_err();
    assert!(e.0.contains("y is an output"), "{e:?}");
    let e = i.set_real(&[0, 5], &[1.0, 1.0]).unwrap_err();
    assert!(e.0.contains("unknown value reference 5"), "{e:?}");
    let e = i.set_real(&[2], &[1.0]).unwrap_err();
    assert!(e.0.contains("is n of type Integer, not Real"), "{e:?}");
    assert!(i.set_real(&[0, 0], &[1.0, f64::NAN]).is_err());
    i.enter_initialization_mode().unwrap();
    let mut y = [9.0];
    i.get_real(&[1], &mut y).unwrap();
    assert_eq!(y, [0.0], "nothing was stored");
    i.set_integer(&[2], &[3]).unwrap();
    i.exit_initialization_mode().unwrap();
    let e = i.set_integer(&[2], &[4]).unwrap_err();
    assert!(e.0.contains("fixed parameter"), "{e:?}");
}

#[test]
fn state_bytes_round_trip_and_reject_corruption() {
    let mut i = Instance::new(
        c"t",
        false,
        Box::new(NoLog),
        Toy::instantiate(None).unwrap(),
    );
    i.setup_experiment(0.0, Some(1.0)).unwrap();
    i.set_real(&[0], &[0.5]).unwrap();
    let s = i.get_state().unwrap();
    let b = s.to_bytes();
    assert_eq!(Snapshot::<Toy>::from_bytes(&b).unwrap(), s);
    for k in [0, 9, 13, 21, 30, b.len() - 1] {
        let mut c = b.clone();
        c[k] ^= 0x40;
        assert!(Snapshot::<Toy>::from_bytes(&c).is_err(), "byte {k}");
    }
    let e = Snapshot::<Toy>::from_bytes(&[0; 64]).unwrap_err();
    assert_eq!(e, "not a Toy FMU state (bad magic)");
}

#[test]
fn model_description_writes_the_table() {
    let vars: Vec<_> = ROWS.iter().map(|r| r.scalar()).collect();
    let md = ModelDescription {
        model_identifier: "Toy",
        guid: Toy::guid(),
        description: "a <toy>",
        generation_tool: "test",
        units: &[("1", [0, 0, 0, 0]), ("rad/s", [0, 0, -1, 1])],
        default_experiment: (0.0, 1.0, 0.1),
        variables: vars,
        outputs: vec![Unknown {
            index: 2,
            dependencies: vec![1],
        }],
        initial_unknowns: vec![],
    };
    let xml = md.to_xml();
    let mut r = quick_xml::Reader::from_str(&xml);
    let mut names = Vec::new();
    loop {
        match r.read_event().expect("well-formed XML") {
            quick_xml::events::Event::Start(e) | quick_xml::events::Event::Empty(e) => {
                names.push(String::from_utf8(e.name().as_ref().to_vec()).unwrap());
            }
            quick_xml::events::Event::Eof => break,
            _ => {}
        }
    }
    assert!(
        !names.contains(&"InitialUnknowns".to_string()),
        "empty: omitted"
    );
    assert_eq!(names.iter().filter(|n| *n == "ScalarVariable").count(), 3);
    assert!(xml.contains(r#"description="a &lt;toy&gt;""#));
    assert!(xml.contains(r#"<Unknown index="2" dependencies="1"/>"#));
}

#[test]
fn a_table_from_the_resources_is_the_instance_s() {
    let plain = Instance::new(
        c"p",
        false,
        Box::new(NoLog),
        Toy::instantiate(None).unwrap(),
    );
    let mut own = Instance::new(
        c"o",
        false,
        Box::new(NoLog),
        Toy::instantiate(Some(c"file:///r")).unwrap(),
    );
    // Lookups go through the instance's table: k exists only in `own`'s.
    own.set_real(&[3], &[2.0]).unwrap();
    let mut plain = plain;
    let e = plain.set_real(&[3], &[2.0]).unwrap_err();
    assert!(e.0.contains("unknown value reference 3"), "{e:?}");
    // The GUID checked is the instance's.
    assert!(check_guid(plain.model(), "{toy}").is_ok());
    let e = check_guid(own.model(), "{toy}").unwrap_err();
    assert_eq!(
        e,
        "fmi2Instantiate: GUID mismatch: got {toy}, this FMU is {toy-with-k}"
    );
    assert!(check_guid(own.model(), "{toy-with-k}").is_ok());
    assert!(check_fmu_type(false).is_err() && check_fmu_type(true).is_ok());
    // FMU-state bytes carry the instance's interface hash: each instance
    // reads its own and refuses the other's.
    let (sp, so) = (plain.get_state().unwrap(), own.get_state().unwrap());
    let (bp, bo) = (plain.serialize_state(&sp), own.serialize_state(&so));
    assert_eq!(bp, sp.to_bytes(), "the default is the binary's hash");
    assert_ne!(bp, bo);
    assert!(plain.deserialize_state(&bp).is_ok());
    assert!(own.deserialize_state(&bo).is_ok());
    for (i, b) in [(&plain, &bo), (&own, &bp)] {
        let e = i.deserialize_state(b).unwrap_err();
        assert!(e.0.contains("interface hash differs"), "{e:?}");
    }
}

#[test]
fn an_empty_unit_list_writes_no_unit_definitions() {
    let md = ModelDescription {
        model_identifier: "Toy",
        guid: Toy::guid(),
        description: "",
        generation_tool: "test",
        units: &[],
        default_experiment: (0.0, 1.0, 0.1),
        variables: ROWS.iter().map(|r| r.scalar()).collect(),
        outputs: vec![],
        initial_unknowns: vec![],
    };
    assert!(!md.to_xml().contains("UnitDefinitions"));
}
