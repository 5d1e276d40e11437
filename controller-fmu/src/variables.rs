//! The variable tables of the RsddpgController FMU.
//!
//! Two kinds of table, chosen per instance by its `policy.json`:
//! - the binary's own, a [`FixedTable`]: a plant's inputs and outputs, the
//!   `law` parameter ([`Law`]: the policy or a named law of the controller
//!   crate) and the named laws' gains. The crate root names the one the
//!   binary exports (`crate::Table`, the plant's own module).
//! - [`IoTable`], generated from a policy's task io (`PolicyFile::io`):
//!   the io's inputs (causality input), its outputs (the plant inputs they
//!   drive, in plant units, min/max the io's range), its setpoints
//!   (tunable parameters, start = the io's), value references in that
//!   order; no `law` and no gains. Its GUID and FMU-state hash are derived
//!   from the io, so an XML and a `policy.json` of different tasks do not
//!   instantiate together.
//!
//! `modelDescription.xml` ([`crate::model_description`]), the
//! value-reference dispatch of [`crate::instance`] and the GUIDs are all
//! derived from the tables, so they cannot drift apart. In both, the value
//! reference of a variable is its 0-based position and its 1-based
//! `ScalarVariable` index that plus one (tested).

use std::ops::Range;

use rsddpg_controller::{NamedLaw, Policy, TaskIo};

use rsddpg_fmi2::variables::{guid_from_hash, interface_hash, ScalarVariable, VariableInfo};
pub use rsddpg_fmi2::variables::{Causality, Initial, VarType, Variability};
use rsddpg_fmi2::Fnv64;

/// The control law (the `law` parameter's values): 0 the policy, then the
/// controller crate's named laws in [`NamedLaw::ALL`]'s order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Law {
    /// 0: the learned policy in `resources/policy.json`.
    Policy,
    /// 1, 2, …: a named law of the controller crate, its gains the table's.
    Named(NamedLaw),
}

impl Law {
    /// Every law, in the `law` parameter's order.
    pub fn all() -> impl Iterator<Item = Law> {
        std::iter::once(Law::Policy).chain(NamedLaw::ALL.map(Law::Named))
    }

    /// From the `law` parameter's integer value.
    pub fn from_i32(v: i32) -> Option<Law> {
        usize::try_from(v).ok().and_then(|i| Law::all().nth(i))
    }

    /// The `law` parameter's integer value.
    pub fn as_i32(self) -> i32 {
        let i = Law::all()
            .position(|l| l == self)
            .expect("every law is listed");
        i32::try_from(i).expect("a few laws")
    }

    /// The word used on the command line and in `resources/controller.json`.
    pub fn word(self) -> &'static str {
        match self {
            Law::Policy => "policy",
            Law::Named(l) => l.name(),
        }
    }

    /// From [`Law::word`].
    pub fn from_word(w: &str) -> Option<Law> {
        Law::all().find(|l| l.word() == w)
    }

    /// The laws as `0 (policy), 1 (…)`, for messages.
    pub fn listed() -> String {
        let all: Vec<String> = Law::all()
            .map(|l| format!("{} ({})", l.as_i32(), l.word()))
            .collect();
        all.join(", ")
    }

    /// The words, comma-separated, for messages.
    pub fn words() -> String {
        let all: Vec<&str> = Law::all().map(Law::word).collect();
        all.join(", ")
    }
}

/// One row of the variable table.
#[derive(Debug, Clone)]
pub struct Variable {
    /// The FMI variable name, e.g. `"Kp_x"`.
    pub name: String,
    /// The value reference (= 0-based position in the table).
    pub vr: u32,
    /// The FMI base type (`<Real>` or `<Integer>`).
    pub ty: VarType,
    /// The FMI `causality` attribute.
    pub causality: Causality,
    /// The FMI `variability` attribute.
    pub variability: Variability,
    /// Start value (`None` for the outputs, which are `initial="calculated"`).
    pub start: Option<f64>,
    /// Inclusive lower bound written as `min`, if any.
    pub min: Option<f64>,
    /// Inclusive upper bound written as `max`, if any.
    pub max: Option<f64>,
    /// Unit name (one of the table's [`FixedTable::units`]); `None` for the `law` Integer and an io table's values.
    pub unit: Option<&'static str>,
    /// The `description` attribute written to `modelDescription.xml`.
    pub description: String,
}

impl Variable {
    /// 1-based `ScalarVariable` index (what `<ModelStructure>` refers to).
    pub fn index(&self) -> usize {
        self.vr as usize + 1
    }
}

impl VariableInfo for Variable {
    /// Inputs have no `initial`, outputs are `calculated`, parameters `exact`.
    fn scalar(&self) -> ScalarVariable<'_> {
        ScalarVariable {
            name: &self.name,
            value_reference: self.vr,
            description: &self.description,
            ty: self.ty,
            causality: self.causality,
            variability: self.variability,
            initial: match self.causality {
                Causality::Input => None,
                Causality::Output => Some(Initial::Calculated),
                Causality::Parameter => Some(Initial::Exact),
            },
            start: self.start,
            min: self.min,
            max: self.max,
            unit: self.unit,
        }
    }
}

/// The binary's own table, for an instance without a task io: a plant's
/// inputs and outputs, the `law` parameter and the named laws' gains. The
/// instance, the XML writer and the packager reach it only through this
/// trait; the crate root names the one implementation the binary exports.
pub trait FixedTable: Clone + std::fmt::Debug + PartialEq + Send + 'static {
    /// The `law` start value of the template FMU (`cargo xtask fmu`).
    const DEFAULT_LAW: Law;
    /// (observations, commands) a policy without an io must map.
    const DIMS: (usize, usize);
    /// The floats of an FMU-state payload (inputs, gains, outputs).
    const FLOATS: usize;

    /// The table with the `law` parameter's start value `law_start` (the
    /// only entry that differs between exported FMUs; not in the GUID).
    fn table(law_start: Law) -> Vec<Variable>;
    /// The table of this binary (`law` start [`FixedTable::DEFAULT_LAW`]).
    fn variables() -> &'static [Variable];
    /// The units the table uses: (name, exponents of kg, m, s, rad).
    fn units() -> &'static [(&'static str, [i32; 4])];
    /// The FMU's description attribute for an export of `law`.
    fn description(law: Law) -> String;
    /// The README the archive carries.
    fn readme() -> &'static str;
    /// FNV-1a over the interface (not the `law` start).
    fn table_hash() -> u64;
    /// The GUID derived from [`FixedTable::table_hash`].
    fn guid() -> &'static str;

    /// Zero inputs, `law`, the default gains; outputs not yet computed.
    fn new(law: Law) -> Self;
    /// The current law.
    fn law(&self) -> Law;
    /// Sets the law (checked by the caller).
    fn set_law(&mut self, law: Law);
    /// The held outputs.
    fn outputs(&self) -> &[f64];
    /// Checks a finite value for a parameter `v` (not an input).
    fn check_parameter(&self, v: &Variable, x: f64) -> Result<(), String>;
    /// Stores checked inputs and parameters.
    fn set_real(&mut self, vrs: &[u32], values: &[f64]);
    /// The value of a Real with value reference `vr` of the table.
    fn get_real(&self, vr: u32) -> f64;
    /// Recomputes the outputs: the law of the inputs (`policy` for
    /// [`Law::Policy`], its history not advanced).
    fn act(&mut self, policy: Option<&mut Policy>);
    /// The payload's floats, [`FixedTable::FLOATS`] of them.
    fn floats(&self) -> Vec<f64>;
    /// The values of [`FixedTable::floats`] (finite, checked by the caller)
    /// and `law`; an error names what is out of range.
    fn from_floats(law: Law, x: &[f64]) -> Result<Self, String>;
}

/// The variable table of a policy with a task's io (see the module docs):
/// value references `0..n` the inputs, then the outputs, then the
/// setpoints.
#[derive(Debug, Clone)]
pub struct IoTable {
    vars: Vec<Variable>,
    inputs: Range<u32>,
    outputs: Range<u32>,
    setpoints: Range<u32>,
    hash: u64,
    guid: String,
}

impl IoTable {
    /// The table of `io` (validated by the policy file's loading: names
    /// unique and non-empty, ranges and trims sane).
    pub fn new(io: &TaskIo) -> IoTable {
        let mut vars = Vec::new();
        let mut push =
            |name: &str, causality, variability, start, range: Option<[f64; 2]>, description| {
                vars.push(Variable {
                    name: name.to_owned(),
                    vr: vars.len() as u32,
                    ty: VarType::Real,
                    causality,
                    variability,
                    start,
                    min: range.map(|r| r[0]),
                    max: range.map(|r| r[1]),
                    unit: None,
                    description,
                })
            };
        for inp in &io.inputs {
            let error = match inp.setpoint.and_then(|j| io.setpoints.get(j)) {
                Some(sp) => format!(" minus the setpoint {}", sp.name),
                None => String::new(),
            };
            let wrap = if inp.wrap {
                ", wrapped into (-pi, pi]"
            } else {
                ""
            };
            push(
                &inp.name,
                Causality::Input,
                Variability::Continuous,
                Some(0.0),
                None,
                format!(
                    "The plant's {} (the policy observes it{error}{wrap}), sampled at each communication point",
                    inp.plant
                ),
            );
        }
        for o in &io.outputs {
            let [lo, hi] = o.range;
            push(
                &o.name,
                Causality::Output,
                Variability::Continuous,
                None,
                Some(o.range),
                format!(
                    "Command for the plant's {}, in its units: the policy's a in [-1, 1] mapped onto [{lo}, {hi}] about the trim {} (a = 0), from the inputs set at the current communication point",
                    o.name, o.trim
                ),
            );
        }
        for sp in &io.setpoints {
            push(
                &sp.name,
                Causality::Parameter,
                Variability::Tunable,
                Some(sp.start),
                None,
                format!(
                    "Setpoint {} the policy tracks (tunable: may change between steps)",
                    sp.name
                ),
            );
        }
        let (n, k) = (io.inputs.len() as u32, io.outputs.len() as u32);
        let m = io.setpoints.len() as u32;
        // The interface (names, value references, kinds, starts) and the io
        // itself (plant names, setpoint indices, wraps, ranges, trims).
        let mut h = Fnv64::new();
        h.write(
            &interface_hash(
                b"RsddpgController/fmi2/cs/io/v1",
                vars.iter().map(VariableInfo::scalar),
                true,
                |_| true,
            )
            .to_le_bytes(),
        );
        h.write(
            serde_json::to_string(io)
                .expect("a TaskIo serialises")
                .as_bytes(),
        );
        let hash = h.finish();
        IoTable {
            vars,
            inputs: 0..n,
            outputs: n..n + k,
            setpoints: n + k..n + k + m,
            hash,
            guid: guid_from_hash(hash),
        }
    }

    /// The rows, in value-reference order.
    pub fn variables(&self) -> &[Variable] {
        &self.vars
    }

    /// The row with value reference `vr`.
    pub fn by_vr(&self, vr: u32) -> Option<&Variable> {
        self.vars.get(vr as usize)
    }

    /// The row named `name`.
    pub fn by_name(&self, name: &str) -> Option<&Variable> {
        self.vars.iter().find(|v| v.name == name)
    }

    /// The inputs' value references (the io's inputs, in order).
    pub fn inputs(&self) -> Range<u32> {
        self.inputs.clone()
    }

    /// The outputs' value references (the io's outputs, in order).
    pub fn outputs(&self) -> Range<u32> {
        self.outputs.clone()
    }

    /// The setpoints' value references (the io's setpoints, in order).
    pub fn setpoints(&self) -> Range<u32> {
        self.setpoints.clone()
    }

    /// The interface hash (the GUID's source and the FMU-state header's).
    pub fn hash(&self) -> u64 {
        self.hash
    }

    /// The GUID of an FMU with this table.
    pub fn guid(&self) -> &str {
        &self.guid
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn servo_io() -> TaskIo {
        serde_json::from_str(
            r#"{"inputs": [{"name": "theta_meas", "plant": "theta_meas", "setpoint": 0},
                           {"name": "omega_meas", "plant": "omega_meas"}],
                "setpoints": [{"name": "theta_ref", "start": 1.0}],
                "outputs": [{"name": "u", "range": [-2.0, 6.0], "trim": 0.5}]}"#,
        )
        .unwrap()
    }

    #[test]
    fn the_io_table_is_inputs_outputs_setpoints() {
        let t = IoTable::new(&servo_io());
        let names: Vec<&str> = t.variables().iter().map(|v| v.name.as_str()).collect();
        assert_eq!(names, ["theta_meas", "omega_meas", "u", "theta_ref"]);
        for (i, v) in t.variables().iter().enumerate() {
            assert_eq!(v.vr as usize, i);
            assert_eq!(t.by_name(&v.name).unwrap().vr, v.vr);
            assert_eq!(t.by_vr(v.vr).unwrap().name, v.name);
        }
        assert_eq!((t.inputs(), t.outputs(), t.setpoints()), (0..2, 2..3, 3..4));
        let u = t.by_name("u").unwrap();
        assert_eq!(
            (u.causality, u.min, u.max, u.start),
            (Causality::Output, Some(-2.0), Some(6.0), None)
        );
        let r = t.by_name("theta_ref").unwrap();
        assert_eq!(
            (r.causality, r.variability, r.start),
            (Causality::Parameter, Variability::Tunable, Some(1.0))
        );
        let y = t.by_name("theta_meas").unwrap();
        assert_eq!((y.causality, y.start), (Causality::Input, Some(0.0)));
        assert!(y.description.contains("minus the setpoint theta_ref"));
        assert!(t.by_vr(4).is_none());
    }

    #[test]
    fn the_io_guid_follows_the_io() {
        let a = IoTable::new(&servo_io());
        assert_eq!(a.guid(), IoTable::new(&servo_io()).guid());
        assert!(a.guid().starts_with('{') && a.guid().len() == 38);
        assert_ne!(a.guid(), crate::Table::guid());
        let mut io = servo_io();
        io.outputs[0].trim = 0.25;
        assert_ne!(IoTable::new(&io).guid(), a.guid(), "a trim");
        let mut io = servo_io();
        io.setpoints[0].start = 0.0;
        assert_ne!(IoTable::new(&io).guid(), a.guid(), "a setpoint start");
        let mut io = servo_io();
        io.inputs[0].plant = "theta".into();
        assert_ne!(IoTable::new(&io).guid(), a.guid(), "a plant variable");
    }
}
