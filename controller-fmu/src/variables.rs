//! The variable tables of the RsddpgController FMU.
//!
//! `modelDescription.xml` ([`crate::model_description`]), the
//! value-reference dispatch of [`crate::instance`] and the GUID ([`guid`])
//! are all derived from [`variables`], so they cannot drift apart.
//!
//! A policy with a task's io (`PolicyFile::io`, issue #18) gets its own
//! table instead, [`IoTable`], generated from the io: the io's inputs
//! (causality input), its outputs (the plant inputs they drive, in plant
//! units, min/max the io's range), its setpoints (tunable parameters, start
//! = the io's), value references in that order; no `law` and no gains (the
//! classical laws are the quadrotor's). Its GUID and FMU-state hash are
//! derived from the io, so an XML and a `policy.json` of different tasks do
//! not instantiate together.
//!
//! Invariants (tested below): the value reference of a variable is its
//! 0-based position in the table and its 1-based `ScalarVariable` index is
//! that plus one; the classical gains' start values are the controller
//! crate's defaults ([`Pd::default`], [`Cascade::default`]): they are read
//! from there, not restated.

use std::ops::Range;
use std::sync::OnceLock;

use rsddpg_controller::quadrotor::{Cascade, Pd};
use rsddpg_controller::TaskIo;

use rsddpg_fmi2::variables::{guid_from_hash, interface_hash, ScalarVariable, VariableInfo};
pub use rsddpg_fmi2::variables::{Causality, Initial, VarType, Variability};
use rsddpg_fmi2::Fnv64;

/// The control law (the `law` parameter's values).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum Law {
    /// 0: the learned policy in `resources/policy.json`.
    Policy = 0,
    /// 1: PD on the Euler angles (gains `Kp_*`, `Kd_*`).
    Pd = 1,
    /// 2: the PX4-style cascade (gains `k_angle_*`, `k_rate_*`, `rate_max_*`).
    Cascade = 2,
}

impl Law {
    /// From the `law` parameter's integer value.
    pub fn from_i32(v: i32) -> Option<Law> {
        match v {
            0 => Some(Law::Policy),
            1 => Some(Law::Pd),
            2 => Some(Law::Cascade),
            _ => None,
        }
    }

    /// The word used on the command line and in `resources/controller.json`.
    pub fn word(self) -> &'static str {
        match self {
            Law::Policy => "policy",
            Law::Pd => "pd",
            Law::Cascade => "cascade",
        }
    }

    /// From [`Law::word`].
    pub fn from_word(w: &str) -> Option<Law> {
        [Law::Policy, Law::Pd, Law::Cascade]
            .into_iter()
            .find(|l| l.word() == w)
    }
}

/// The `law` parameter's start value in the template FMU (`cargo xtask fmu`).
pub const DEFAULT_LAW: Law = Law::Pd;

/// Value references (= table positions) of the variables the code names.
pub mod vr {
    /// First input (`phi`); the six inputs are `PHI..PHI + 6`.
    pub const PHI: u32 = 0;
    /// First output (`u_x`); the three outputs are `U_X..U_X + 3`.
    pub const U_X: u32 = 6;
    /// The `law` parameter (Integer).
    pub const LAW: u32 = 9;
    /// First PD gain: `Kp_x, Kp_y, Kp_z, Kd_x, Kd_y, Kd_z`.
    pub const KP_X: u32 = 10;
    /// First cascade gain: `k_angle_*`, `k_rate_*`, `rate_max_*` (x, y, z each).
    pub const K_ANGLE_X: u32 = 16;
    /// Number of variables.
    pub const COUNT: u32 = 25;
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
    /// Unit name (one of [`UNITS`]); `None` for the `law` Integer.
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

/// Units used by the table: (name, exponents of kg, m, s, rad).
pub const UNITS: &[(&str, [i32; 4])] = &[
    ("rad", [0, 0, 0, 1]),
    ("rad/s", [0, 0, -1, 1]),
    ("1", [0, 0, 0, 0]),
    ("1/rad", [0, 0, 0, -1]),
    ("s/rad", [0, 0, 1, -1]),
    ("1/s", [0, 0, -1, 0]),
];

const AXES: [&str; 3] = ["x", "y", "z"];
const INPUTS: [(&str, &str, &str); 6] = [
    ("phi", "rad", "Roll angle (the plant's phi)"),
    ("theta", "rad", "Pitch angle (the plant's theta)"),
    ("psi", "rad", "Yaw angle (the plant's psi)"),
    ("p", "rad/s", "Body roll rate (the plant's p)"),
    ("q", "rad/s", "Body pitch rate (the plant's q)"),
    ("r", "rad/s", "Body yaw rate (the plant's r)"),
];
const OUTPUTS: [&str; 3] = ["u_x", "u_y", "u_z"];
const GAIN_NAMES: [&str; 15] = [
    "Kp_x",
    "Kp_y",
    "Kp_z",
    "Kd_x",
    "Kd_y",
    "Kd_z",
    "k_angle_x",
    "k_angle_y",
    "k_angle_z",
    "k_rate_x",
    "k_rate_y",
    "k_rate_z",
    "rate_max_x",
    "rate_max_y",
    "rate_max_z",
];

/// The gains in table order (`Kp`, `Kd`, `k_angle`, `k_rate`, `rate_max`).
pub fn gains_of(pd: &Pd, cascade: &Cascade) -> [f64; 15] {
    let mut g = [0.0; 15];
    for (k, part) in [
        pd.kp,
        pd.kd,
        cascade.k_angle,
        cascade.k_rate,
        cascade.rate_max,
    ]
    .iter()
    .enumerate()
    {
        g[3 * k..3 * k + 3].copy_from_slice(part);
    }
    g
}

/// The inverse of [`gains_of`].
pub fn controllers_of(g: &[f64; 15]) -> (Pd, Cascade) {
    let mut pd = Pd::default();
    let mut c = Cascade::default();
    let axes = |k: usize| -> [f64; 3] { [g[3 * k], g[3 * k + 1], g[3 * k + 2]] };
    pd.kp = axes(0);
    pd.kd = axes(1);
    c.k_angle = axes(2);
    c.k_rate = axes(3);
    c.rate_max = axes(4);
    (pd, c)
}

fn build(law_start: Law) -> Vec<Variable> {
    let mut t = Vec::with_capacity(vr::COUNT as usize);
    let mut push =
        |name: &str, ty, causality, variability, start, min, max, unit, description: String| {
            let vr = t.len() as u32;
            t.push(Variable {
                name: name.to_owned(),
                vr,
                ty,
                causality,
                variability,
                start,
                min,
                max,
                unit,
                description,
            });
        };
    for (name, unit, d) in INPUTS {
        push(
            name,
            VarType::Real,
            Causality::Input,
            Variability::Continuous,
            Some(0.0),
            None,
            None,
            Some(unit),
            format!("{d}, sampled at each communication point"),
        );
    }
    for (i, name) in OUTPUTS.into_iter().enumerate() {
        push(
            name,
            VarType::Real,
            Causality::Output,
            Variability::Continuous,
            None,
            Some(-1.0),
            Some(1.0),
            Some("1"),
            format!(
                "Command for the plant's {name}, axis {}: law(inputs set at the current communication point), in [-1, 1]",
                AXES[i]
            ),
        );
    }
    push(
        "law",
        VarType::Integer,
        Causality::Parameter,
        Variability::Fixed,
        Some(f64::from(law_start as i32)),
        Some(0.0),
        Some(2.0),
        None,
        "Control law: 0 the policy in resources/policy.json, 1 PD, 2 cascade".into(),
    );
    let defaults = gains_of(&Pd::default(), &Cascade::default());
    for (k, name) in GAIN_NAMES.into_iter().enumerate() {
        let axis = AXES[k % 3];
        let (unit, description) = match k / 3 {
            0 => (
                "1/rad",
                format!("PD proportional gain, axis {axis} (law 1)"),
            ),
            1 => ("s/rad", format!("PD derivative gain, axis {axis} (law 1)")),
            2 => (
                "1/s",
                format!("Cascade angle-loop gain, axis {axis} (law 2)"),
            ),
            3 => (
                "s/rad",
                format!("Cascade rate-loop gain, axis {axis} (law 2)"),
            ),
            _ => (
                "rad/s",
                format!("Cascade rate-setpoint limit, axis {axis} (law 2), > 0"),
            ),
        };
        push(
            name,
            VarType::Real,
            Causality::Parameter,
            Variability::Tunable,
            Some(defaults[k]),
            Some(0.0),
            None,
            Some(unit),
            description,
        );
    }
    t
}

/// The variable table with the `law` parameter's start value `law_start`
/// (the only entry that differs between exported FMUs; not part of the GUID).
pub fn table(law_start: Law) -> Vec<Variable> {
    build(law_start)
}

/// The table of this binary (`law` start = [`DEFAULT_LAW`]).
pub fn variables() -> &'static [Variable] {
    static T: OnceLock<Vec<Variable>> = OnceLock::new();
    T.get_or_init(|| build(DEFAULT_LAW))
}

/// The variable with value reference `vr`.
pub fn by_vr(vr: u32) -> Option<&'static Variable> {
    variables().get(vr as usize)
}

/// The variable named `name`.
pub fn by_name(name: &str) -> Option<&'static Variable> {
    variables().iter().find(|v| v.name == name)
}

/// FNV-1a over the interface (names, value references, types, causalities,
/// variabilities, units, gain defaults; not the `law` start value, which
/// exports change). Feeds [`guid`] and the serialized-state header.
pub fn table_hash() -> u64 {
    static HASH: OnceLock<u64> = OnceLock::new();
    *HASH.get_or_init(|| {
        interface_hash(
            b"RsddpgController/fmi2/cs/v1",
            variables().iter().map(VariableInfo::scalar),
            false,
            |v| v.value_reference != vr::LAW,
        )
    })
}

/// The FMU's GUID, derived from [`table_hash`]: written into every
/// exported `modelDescription.xml` and checked by `fmi2Instantiate`.
pub fn guid() -> &'static str {
    static GUID: OnceLock<String> = OnceLock::new();
    GUID.get_or_init(|| guid_from_hash(table_hash()))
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

    #[test]
    fn positions_are_value_references_and_named_vrs_agree() {
        let t = variables();
        assert_eq!(t.len(), vr::COUNT as usize);
        for (i, v) in t.iter().enumerate() {
            assert_eq!(v.vr as usize, i);
            assert_eq!(by_name(&v.name).unwrap().vr, v.vr);
        }
        assert_eq!(t[vr::PHI as usize].name, "phi");
        assert_eq!(t[vr::U_X as usize].name, "u_x");
        assert_eq!(t[vr::LAW as usize].name, "law");
        assert_eq!(t[vr::KP_X as usize].name, "Kp_x");
        assert_eq!(t[vr::K_ANGLE_X as usize].name, "k_angle_x");
    }

    #[test]
    fn gain_starts_are_the_controller_crate_defaults() {
        let g = gains_of(&Pd::default(), &Cascade::default());
        for (k, gk) in g.iter().enumerate() {
            assert_eq!(variables()[vr::KP_X as usize + k].start, Some(*gk));
        }
        let (pd, c) = controllers_of(&g);
        assert_eq!(pd.kp, Pd::default().kp);
        assert_eq!(c.rate_max, Cascade::default().rate_max);
    }

    #[test]
    fn the_law_start_is_not_part_of_the_interface() {
        let h = table_hash();
        assert_eq!(table(Law::Policy)[vr::LAW as usize].start, Some(0.0));
        assert_eq!(table(Law::Cascade)[vr::LAW as usize].start, Some(2.0));
        assert_eq!(table_hash(), h);
        assert!(guid().starts_with('{') && guid().len() == 38);
    }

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
        assert_ne!(a.guid(), guid());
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
