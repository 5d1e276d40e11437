//! What an FMU's variable table says about a variable, in FMI 2.0 terms:
//! the attribute enums, [`ScalarVariable`] (the view of one row that the
//! model description and the instance read), and the hash and GUID derived
//! from a table.
//!
//! Each FMU keeps its own table (its names, value references and starts);
//! a row implements [`VariableInfo`]. The enums' discriminants feed the FMUs'
//! table hashes (and so their GUIDs): do not reorder them.

use crate::Model;

/// FMI base type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    /// `<Real>`: an `fmi2Real` (f64).
    Real,
    /// `<Integer>`: an `fmi2Integer` (i32).
    Integer,
}

/// FMI 2.0 causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// `causality="input"`: set by the importer before each step.
    Input,
    /// `causality="output"`: computed by the FMU.
    Output,
    /// `causality="parameter"`: set by the importer, constant or tunable.
    Parameter,
}

/// FMI 2.0 variability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    /// `variability="fixed"`: settable only before initialization ends.
    Fixed,
    /// `variability="tunable"`: settable between steps too.
    Tunable,
    /// `variability="continuous"`: may change at any time (inputs, outputs).
    Continuous,
}

/// FMI 2.0 `initial` attribute (`None` in [`ScalarVariable::initial`] = not
/// written, as for inputs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Initial {
    /// `initial="exact"`: the start value is the initial value.
    Exact,
    /// `initial="calculated"`: computed by the FMU during initialization.
    Calculated,
}

impl Causality {
    /// The attribute value written to `modelDescription.xml`.
    pub fn as_str(self) -> &'static str {
        match self {
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Parameter => "parameter",
        }
    }
}

impl Variability {
    /// The attribute value written to `modelDescription.xml`.
    pub fn as_str(self) -> &'static str {
        match self {
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Continuous => "continuous",
        }
    }
}

impl Initial {
    /// The attribute value written to `modelDescription.xml`.
    pub fn as_str(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Calculated => "calculated",
        }
    }
}

impl VarType {
    /// The type element's name in `modelDescription.xml`.
    pub fn as_str(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
        }
    }
}

/// Everything `modelDescription.xml` says about one `ScalarVariable`: a
/// borrowed view of a row of an FMU's variable table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalarVariable<'a> {
    /// The FMI variable name, e.g. `"phi"`.
    pub name: &'a str,
    /// The FMI `valueReference`.
    pub value_reference: u32,
    /// The `description` attribute.
    pub description: &'a str,
    /// The FMI base type (`<Real>` or `<Integer>`).
    pub ty: VarType,
    /// The FMI `causality` attribute.
    pub causality: Causality,
    /// The FMI `variability` attribute.
    pub variability: Variability,
    /// The FMI `initial` attribute; `None` = not written (inputs).
    pub initial: Option<Initial>,
    /// Start value (Integer starts are whole numbers); `None` for
    /// `initial="calculated"` variables.
    pub start: Option<f64>,
    /// Inclusive lower bound written as `min`, if any.
    pub min: Option<f64>,
    /// Inclusive upper bound written as `max`, if any.
    pub max: Option<f64>,
    /// Unit name (defined in `<UnitDefinitions>`), if any.
    pub unit: Option<&'a str>,
}

/// A row of an FMU's variable table.
pub trait VariableInfo {
    /// The row's FMI attributes.
    fn scalar(&self) -> ScalarVariable<'_>;
}

/// The row of `model`'s table ([`Model::instance_variable`]) with value
/// reference `vr` if it has type `ty`; otherwise a refusal naming `fname`,
/// the reference and why.
pub fn lookup<'m, M: Model>(
    model: &'m M,
    fname: &str,
    vr: u32,
    ty: VarType,
) -> crate::FmiResult<&'m M::Var> {
    match model.instance_variable(vr) {
        Some(v) if v.scalar().ty == ty => Ok(v),
        Some(v) => {
            let s = v.scalar();
            crate::refuse(format!(
                "{fname}: value reference {vr} is {} of type {:?}, not {ty:?}",
                s.name, s.ty
            ))
        }
        None => crate::refuse(format!("{fname}: unknown value reference {vr}")),
    }
}

/// 64-bit FNV-1a (the FMUs' table hashes and the serialized-state checksum).
#[derive(Debug, Clone, Copy)]
pub struct Fnv64(u64);

impl Default for Fnv64 {
    fn default() -> Self {
        Fnv64::new()
    }
}

impl Fnv64 {
    /// The empty hash (the FNV-1a offset basis).
    pub fn new() -> Self {
        Fnv64(0xcbf2_9ce4_8422_2325)
    }

    /// Feeds `bytes` into the hash.
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// The hash of everything written so far.
    pub fn finish(self) -> u64 {
        self.0
    }
}

/// FNV-1a over an interface: `tag`, then for each row its name, value
/// reference, type, causality, variability, (`with_initial`: its `initial`,
/// 9 for none), its start (where `hashes_start` says so; `u64::MAX` for
/// none) and its unit. Feeds an FMU's GUID ([`guid_from_hash`]) and its
/// serialized-state header, so a changed interface gets a new GUID.
pub fn interface_hash<'a>(
    tag: &[u8],
    rows: impl IntoIterator<Item = ScalarVariable<'a>>,
    with_initial: bool,
    hashes_start: impl Fn(&ScalarVariable<'a>) -> bool,
) -> u64 {
    let mut h = Fnv64::new();
    h.write(tag);
    for v in rows {
        h.write(v.name.as_bytes());
        h.write(&v.value_reference.to_le_bytes());
        h.write(&[v.ty as u8, v.causality as u8, v.variability as u8]);
        if with_initial {
            h.write(&[v.initial.map_or(9, |i| i as u8)]);
        }
        if hashes_start(&v) {
            h.write(&v.start.map_or(u64::MAX, f64::to_bits).to_le_bytes());
        }
        h.write(v.unit.unwrap_or("").as_bytes());
        h.write(&[0]);
    }
    h.finish()
}

/// The GUID string `{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}` derived from an
/// FMU's table hash: the same string goes into `modelDescription.xml` and is
/// checked by `fmi2Instantiate`, so a changed interface gets a new GUID.
pub fn guid_from_hash(a: u64) -> String {
    let mut h = Fnv64::new();
    h.write(&a.to_le_bytes());
    h.write(b"guid");
    let b = h.finish();
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_of_known_inputs() {
        // FNV-1a-64 reference values.
        assert_eq!(Fnv64::new().finish(), 0xcbf2_9ce4_8422_2325);
        let mut h = Fnv64::default();
        h.write(b"a");
        assert_eq!(h.finish(), 0xaf63_dc4c_8601_ec8c);
    }

    #[test]
    fn guid_format() {
        let g = guid_from_hash(0x0123_4567_89ab_cdef);
        assert_eq!(g.len(), 38, "{g}");
        assert!(g.starts_with("{01234567-89ab-cdef-") && g.ends_with('}'));
    }
}
