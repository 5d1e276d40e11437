//! The quadrotor's table of the RsddpgController FMU: what an instance
//! without a task io is. Inputs `phi theta psi p q r` (the plant's true
//! state), outputs `u_x u_y u_z`, the `law` parameter (0 the policy, then
//! PD and the cascade) and the two laws' gains as tunable parameters, whose
//! defaults are read from the controller crate ([`Pd::default`],
//! [`Cascade::default`]), not restated. [`Table`] implements
//! [`FixedTable`], the one door the generic instance, XML writer and
//! packager use; the crate root makes it the binary's table.

use std::sync::OnceLock;

use rsddpg_controller::quadrotor::{Cascade, Pd};
use rsddpg_controller::{Controller, NamedLaw, Policy};
use rsddpg_fmi2::variables::{guid_from_hash, interface_hash, VariableInfo};

use crate::variables::{Causality, FixedTable, Law, VarType, Variability, Variable};

/// The `law` parameter's start value in the template FMU (`cargo xtask fmu`).
pub const DEFAULT_LAW: Law = Law::Named(NamedLaw::Pd);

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
        Some(f64::from(law_start.as_i32())),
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

/// The quadrotor table's values: the inputs as set, the law, the gains
/// (the two laws are made from them when they act), the held outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    inputs: [f64; 6],
    law: Law,
    gains: [f64; 15],
    outputs: [f64; 3],
}

impl FixedTable for Table {
    const DEFAULT_LAW: Law = DEFAULT_LAW;
    const DIMS: (usize, usize) = NamedLaw::DIMS;
    const FLOATS: usize = 6 + 15 + 3;

    fn table(law_start: Law) -> Vec<Variable> {
        table(law_start)
    }

    fn variables() -> &'static [Variable] {
        variables()
    }

    fn units() -> &'static [(&'static str, [i32; 4])] {
        UNITS
    }

    fn description(law: Law) -> String {
        format!(
            "rsddpg attitude controller (law {}): a sampled law u = law(phi, theta, psi, p, q, r) with direct feedthrough; 0 a learned policy (resources/policy.json), 1 PD, 2 PX4-style cascade",
            law.word()
        )
    }

    fn readme() -> &'static str {
        README
    }

    fn table_hash() -> u64 {
        table_hash()
    }

    fn guid() -> &'static str {
        guid()
    }

    fn new(law: Law) -> Table {
        Table {
            inputs: [0.0; 6],
            law,
            gains: gains_of(&Pd::default(), &Cascade::default()),
            outputs: [0.0; 3],
        }
    }

    fn law(&self) -> Law {
        self.law
    }

    fn set_law(&mut self, law: Law) {
        self.law = law;
    }

    fn outputs(&self) -> &[f64] {
        &self.outputs
    }

    /// A gain: ≥ 0, a rate limit > 0.
    fn check_parameter(&self, v: &Variable, x: f64) -> Result<(), String> {
        let k = (v.vr - vr::KP_X) as usize;
        let ok = if k >= 12 { x > 0.0 } else { x >= 0.0 };
        if ok {
            return Ok(());
        }
        Err(format!(
            "fmi2SetReal: {} = {x} is out of range ({})",
            v.name,
            if k >= 12 { "> 0" } else { ">= 0" }
        ))
    }

    fn set_real(&mut self, vrs: &[u32], values: &[f64]) {
        for (&r, &x) in vrs.iter().zip(values) {
            if r < vr::U_X {
                self.inputs[(r - vr::PHI) as usize] = x;
            } else {
                self.gains[(r - vr::KP_X) as usize] = x;
            }
        }
    }

    fn get_real(&self, r: u32) -> f64 {
        match r {
            0..6 => self.inputs[r as usize],
            6..9 => self.outputs[(r - vr::U_X) as usize],
            _ => self.gains[(r - vr::KP_X) as usize],
        }
    }

    fn act(&mut self, policy: Option<&mut Policy>) {
        let mut u = [0.0; 3];
        let (mut pd, mut cascade) = controllers_of(&self.gains);
        match (self.law, policy) {
            (Law::Named(NamedLaw::Pd), _) => pd.act(&self.inputs, &mut u),
            (Law::Named(NamedLaw::Cascade), _) => cascade.act(&self.inputs, &mut u),
            (Law::Policy, Some(p)) => p.peek(&self.inputs, &mut u),
            // Unreachable: law 0 is refused without a policy.
            (Law::Policy, None) => {}
        }
        self.outputs = u;
    }

    /// Inputs, gains, outputs.
    fn floats(&self) -> Vec<f64> {
        self.inputs
            .iter()
            .chain(&self.gains)
            .chain(&self.outputs)
            .copied()
            .collect()
    }

    fn from_floats(law: Law, x: &[f64]) -> Result<Table, String> {
        let mut t = Table::new(law);
        t.inputs.copy_from_slice(&x[..6]);
        t.gains.copy_from_slice(&x[6..21]);
        t.outputs.copy_from_slice(&x[21..24]);
        if t.outputs.iter().any(|u| u.abs() > 1.0) {
            return Err("output out of range in payload".into());
        }
        if t.gains[..12].iter().any(|g| *g < 0.0) || t.gains[12..].iter().any(|g| *g <= 0.0) {
            return Err("gain out of range in payload".into());
        }
        Ok(t)
    }
}

const README: &str = "\
RsddpgController FMU (FMI 2.0 or 3.0 Co-Simulation, as modelDescription.xml
says: the binary exports both), built from Rust by the rsddpg project. A sampled attitude law u = law(phi, theta, psi, p, q, r) with direct
feedthrough. controller.json names the law this export selects (the `law`
parameter's start value); policy.json, when present, is the learned policy
(rsddpg-policy JSON) read by fmi2Instantiate. License: MIT OR Apache-2.0.
";

#[cfg(test)]
mod tests {
    use super::*;
    use crate::instance::{Instance, Resources, RsddpgController, Snapshot};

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
        assert_eq!(
            table(Law::Named(NamedLaw::Cascade))[vr::LAW as usize].start,
            Some(2.0)
        );
        assert_eq!(table_hash(), h);
        assert!(guid().starts_with('{') && guid().len() == 38);
    }

    fn inst(law: Law) -> Instance<Table> {
        let resources = Resources { law, policy: None };
        let mut i = Instance::new(
            c"t",
            false,
            Box::new(rsddpg_fmi2::NoLog),
            RsddpgController::new(resources),
        );
        i.enter_initialization_mode().unwrap();
        i
    }

    #[test]
    fn outputs_are_the_law_of_the_inputs_set() {
        let mut i = inst(Law::Named(NamedLaw::Pd));
        let y = [0.1, -0.2, 0.05, 0.3, -0.1, 0.02];
        i.set_real(&[0, 1, 2, 3, 4, 5], &y).unwrap();
        let mut u = [0.0; 3];
        Pd::default().act(&y, &mut u);
        assert_eq!(i.model().outputs(), u);
        i.set_integer(&[vr::LAW], &[2]).unwrap();
        Cascade::default().act(&y, &mut u);
        assert_eq!(i.model().outputs(), u);
    }

    #[test]
    fn nan_is_refused_all_or_nothing_and_the_instance_recovers() {
        let mut i = inst(Law::Named(NamedLaw::Pd));
        i.set_real(&[0], &[0.2]).unwrap();
        let before = i.model().outputs().to_vec();
        let e = i.set_real(&[1, 0], &[0.1, f64::NAN]).unwrap_err();
        assert!(e.0.contains("phi = NaN is not finite"), "{e:?}");
        assert_eq!(i.model().outputs(), before);
        let mut y = [0.0; 2];
        i.get_real(&[0, 1], &mut y).unwrap();
        assert_eq!(y, [0.2, 0.0]);
        i.set_real(&[0], &[-0.2]).unwrap();
        assert_eq!(i.model().outputs()[0], -before[0]);
    }

    #[test]
    fn law_policy_without_a_policy_is_refused() {
        let mut i = inst(Law::Named(NamedLaw::Pd));
        assert!(i.set_integer(&[vr::LAW], &[0]).is_err());
        assert!(i.set_integer(&[vr::LAW], &[3]).is_err());
        assert_eq!(i.model().law(), Law::Named(NamedLaw::Pd));
    }

    #[test]
    fn snapshots_round_trip_and_reject_corruption() {
        let mut i = inst(Law::Named(NamedLaw::Cascade));
        i.set_real(&[0, vr::KP_X + 12], &[0.3, 2.0]).unwrap();
        let s = i.get_state().unwrap();
        let b = s.to_bytes();
        assert_eq!(Snapshot::<Table>::from_bytes(&b).unwrap(), s);
        for k in [0, 9, 13, 21, 30, b.len() - 1] {
            let mut c = b.clone();
            c[k] ^= 0x40;
            assert!(Snapshot::<Table>::from_bytes(&c).is_err(), "byte {k}");
        }
        let out = i.model().outputs().to_vec();
        i.reset().unwrap();
        assert_ne!(i.model().outputs(), out);
        i.set_state(&s).unwrap();
        assert_eq!(i.model().outputs(), out);
    }
}
