//! A plant FMU's variable table as data: the row type [`Variable`] over the
//! FMU's own identifier enum, the lookups, the interface hash and GUID, and
//! the plant's `modelDescription.xml` ([`plant_model_description_xml`]).
//!
//! A plant crate declares `enum VarId` (discriminant = position = value
//! reference), implements [`VarKey`] for it, and writes its table as a
//! `static [Variable<VarId>; N]`. Its model description, GUID and
//! value-reference lookup then come from here.

use crate::model_description::{ModelDescription, Unknown};
use crate::variables::{
    guid_from_hash, interface_hash, Causality, Initial, ScalarVariable, VarType, Variability,
    VariableInfo,
};

/// A plant's variable identifier: an enum whose discriminant is the row's
/// position in the table, which is also its value reference.
pub trait VarKey: Copy + Eq + std::fmt::Debug + Send + Sync + 'static {
    /// The row's 0-based position in the table (= its value reference).
    fn position(self) -> usize;
}

/// One row of a plant's variable table: everything `modelDescription.xml`
/// says about a `ScalarVariable`.
#[derive(Debug, Clone, Copy)]
pub struct Variable<Id: 'static> {
    /// Which variable this row describes (also its position and value reference).
    pub id: Id,
    /// The FMI variable name.
    pub name: &'static str,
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
    /// Inclusive lower bound written as `min` (documentation for tools; the
    /// model checks its ranges itself, strict ones too).
    pub min: Option<f64>,
    /// Inclusive upper bound written as `max`.
    pub max: Option<f64>,
    /// Unit name (defined in `<UnitDefinitions>`); Integers have none.
    pub unit: Option<&'static str>,
    /// The `description` attribute.
    pub description: &'static str,
    /// For outputs: the inputs it depends on directly (`<Outputs>`
    /// `dependencies`).
    pub output_dependencies: &'static [Id],
    /// For `initial="calculated"` outputs: the knowns its initial value
    /// depends on (`<InitialUnknowns>` `dependencies`).
    pub initial_dependencies: &'static [Id],
}

impl<Id: VarKey> Variable<Id> {
    /// The value reference.
    pub fn vr(&self) -> u32 {
        self.id.position() as u32
    }

    /// 1-based `ScalarVariable` index (what `<ModelStructure>` refers to).
    pub fn index(&self) -> usize {
        self.id.position() + 1
    }
}

impl<Id> Variable<Id> {
    /// A continuous Real input, start 0, no direct dependencies.
    pub const fn input(
        id: Id,
        name: &'static str,
        unit: &'static str,
        description: &'static str,
    ) -> Self {
        Variable {
            id,
            name,
            ty: VarType::Real,
            causality: Causality::Input,
            variability: Variability::Continuous,
            initial: None,
            start: Some(0.0),
            min: None,
            max: None,
            unit: Some(unit),
            description,
            output_dependencies: &[],
            initial_dependencies: &[],
        }
    }

    /// A continuous Real output, `initial="calculated"`: it depends directly
    /// on `output_dependencies` and initially on `initial_dependencies`.
    pub const fn output(
        id: Id,
        name: &'static str,
        unit: &'static str,
        description: &'static str,
        output_dependencies: &'static [Id],
        initial_dependencies: &'static [Id],
    ) -> Self {
        Variable {
            id,
            name,
            ty: VarType::Real,
            causality: Causality::Output,
            variability: Variability::Continuous,
            initial: Some(Initial::Calculated),
            start: None,
            min: None,
            max: None,
            unit: Some(unit),
            description,
            output_dependencies,
            initial_dependencies,
        }
    }

    /// A Real parameter, `initial="exact"`, with `variability` fixed or
    /// tunable.
    #[allow(clippy::too_many_arguments)] // a table row, read as one line
    pub const fn parameter(
        id: Id,
        name: &'static str,
        variability: Variability,
        start: f64,
        min: Option<f64>,
        max: Option<f64>,
        unit: &'static str,
        description: &'static str,
    ) -> Self {
        Variable {
            id,
            name,
            ty: VarType::Real,
            causality: Causality::Parameter,
            variability,
            initial: Some(Initial::Exact),
            start: Some(start),
            min,
            max,
            unit: Some(unit),
            description,
            output_dependencies: &[],
            initial_dependencies: &[],
        }
    }

    /// An Integer parameter (no unit), `initial="exact"`.
    pub const fn integer_parameter(
        id: Id,
        name: &'static str,
        variability: Variability,
        start: i32,
        min: Option<f64>,
        max: Option<f64>,
        description: &'static str,
    ) -> Self {
        Variable {
            id,
            name,
            ty: VarType::Integer,
            causality: Causality::Parameter,
            variability,
            initial: Some(Initial::Exact),
            start: Some(start as f64),
            min,
            max,
            unit: None,
            description,
            output_dependencies: &[],
            initial_dependencies: &[],
        }
    }
}

impl<Id: VarKey> VariableInfo for Variable<Id> {
    fn scalar(&self) -> ScalarVariable<'_> {
        ScalarVariable {
            name: self.name,
            value_reference: self.vr(),
            description: self.description,
            ty: self.ty,
            causality: self.causality,
            variability: self.variability,
            initial: self.initial,
            start: self.start,
            min: self.min,
            max: self.max,
            unit: self.unit,
        }
    }
}

/// The row of `table` with value reference `vr`, if any.
pub fn by_vr<Id>(table: &'static [Variable<Id>], vr: u32) -> Option<&'static Variable<Id>> {
    table.get(vr as usize)
}

/// The row of `table` named `name` (exact, case-sensitive), if any.
pub fn by_name<Id>(table: &'static [Variable<Id>], name: &str) -> Option<&'static Variable<Id>> {
    table.iter().find(|v| v.name == name)
}

/// The interface hash of a plant's table: FNV-1a over `tag` and every row
/// (names, value references, types, causalities, variabilities, initials,
/// starts, units; [`interface_hash`]). Feeds the GUID and the serialised
/// FMU-state header.
pub fn table_hash<Id: VarKey>(tag: &[u8], table: &[Variable<Id>]) -> u64 {
    interface_hash(tag, table.iter().map(VariableInfo::scalar), true, |_| true)
}

/// The GUID of a plant's table hash ([`guid_from_hash`]).
pub fn table_guid(hash: u64) -> String {
    guid_from_hash(hash)
}

/// Checks a plant table's invariants, one message per problem (empty =
/// valid): each row's id is its position, names are unique, every unit is
/// defined in `units`, `initial="calculated"` rows have no start and the
/// others have one.
pub fn check_table<Id: VarKey>(table: &[Variable<Id>], units: &[(&str, [i32; 4])]) -> Vec<String> {
    let mut problems = Vec::new();
    for (i, v) in table.iter().enumerate() {
        if v.id.position() != i {
            problems.push(format!("{}: id {:?} at position {i}", v.name, v.id));
        }
        if table[..i].iter().any(|w| w.name == v.name) {
            problems.push(format!("{}: name used twice", v.name));
        }
        if let Some(u) = v.unit {
            if !units.iter().any(|(n, _)| *n == u) {
                problems.push(format!("{}: unit {u} is not defined", v.name));
            }
        }
        let calculated = v.initial == Some(Initial::Calculated);
        if calculated == v.start.is_some() {
            problems.push(format!(
                "{}: a start value goes with every variable but a calculated one",
                v.name
            ));
        }
    }
    problems
}

/// A plant's table plumbing, as items of the invoking module: the row type
/// `Variable` (= [`Variable`]`<$id>`), [`VarKey`] for `$id` and its
/// `vr()`, `var()` and `name()`, and the public functions `by_vr(u32)`,
/// `by_name(&str)`, `table_hash()` (FNV-1a under `$tag`, computed once) and
/// `guid()` (derived from it; the string written into
/// `modelDescription.xml` and checked by `fmi2Instantiate`).
///
/// `plant_table!(VarId, VARIABLES, b"MyPlant/fmi2/cs/v1");` next to the
/// `#[repr(u32)] enum VarId` (discriminant = position) and the table
/// `static VARIABLES: [Variable; N]`.
#[macro_export]
macro_rules! plant_table {
    ($id:ident, $table:ident, $tag:expr) => {
        /// One row of the variable table ([`rsddpg_fmi2::table::Variable`]).
        pub type Variable = $crate::table::Variable<$id>;

        impl $crate::table::VarKey for $id {
            fn position(self) -> usize {
                self as usize
            }
        }

        impl $id {
            /// The value reference (FMI `valueReference`).
            pub const fn vr(self) -> u32 {
                self as u32
            }

            /// The table row of this variable.
            pub fn var(self) -> &'static Variable {
                &$table[self as usize]
            }

            /// The variable's FMI name.
            pub fn name(self) -> &'static str {
                self.var().name
            }
        }

        /// The row with value reference `vr`, if any.
        pub fn by_vr(vr: u32) -> Option<&'static Variable> {
            $crate::table::by_vr(&$table, vr)
        }

        /// The row named `name` (exact, case-sensitive), if any.
        pub fn by_name(name: &str) -> Option<&'static Variable> {
            $crate::table::by_name(&$table, name)
        }

        /// 64-bit FNV-1a over the variable table (names, types,
        /// causalities, variabilities, initials, starts, units): feeds
        /// [`guid`] and the serialised-state header, so a changed interface
        /// gets a new GUID.
        pub fn table_hash() -> u64 {
            static HASH: std::sync::OnceLock<u64> = std::sync::OnceLock::new();
            *HASH.get_or_init(|| $crate::table::table_hash($tag, &$table))
        }

        /// The FMU's GUID, derived from [`table_hash`]; the same string is
        /// written into `modelDescription.xml` and checked by
        /// `fmi2Instantiate`.
        pub fn guid() -> &'static str {
            static GUID: std::sync::OnceLock<String> = std::sync::OnceLock::new();
            GUID.get_or_init(|| $crate::table::table_guid(table_hash()))
        }
    };
}

/// The [`crate::Model`] items every plant writes the same way, inside
/// `impl rsddpg_fmi2::Model for MyPlant { … }`: `MODEL_IDENTIFIER` (the
/// crate's `model_description::MODEL_IDENTIFIER`, see
/// [`crate::plant_description!`]), `STATE_MAGIC` and `STATE_FORMAT_VERSION`
/// (`$magic`, `$version`), `Var` (the table's row) and `State` (the plant
/// itself); `guid`, `table_hash` and
/// `variable` from the module `$vars` where [`plant_table!`] was invoked;
/// `instantiate` / `reset` as the plant's `new()` (a plant reads no
/// resources); `save_state` / `restore_state` as a clone (the plant is its
/// own FMU-state payload, `type State = Self`); `time` /
/// `setup_experiment` and `do_step` (an error is the message after
/// "fmi2DoStep: ") from its field `$model`.
// `crate::` is the invoking plant crate's on purpose: its
// `model_description` module, made by `plant_description!`.
#[allow(clippy::crate_in_macro_def)]
#[macro_export]
macro_rules! plant_model_table {
    ($vars:ident, $model:ident, $magic:literal, $version:literal) => {
        const MODEL_IDENTIFIER: &'static str = crate::model_description::MODEL_IDENTIFIER;
        const STATE_MAGIC: [u8; 8] = *$magic;
        const STATE_FORMAT_VERSION: u32 = $version;
        type Var = $vars::Variable;
        type State = Self;

        fn time(&self) -> f64 {
            self.$model.time()
        }

        fn setup_experiment(&mut self, start_time: f64) {
            self.$model.set_start_time(start_time);
        }

        fn do_step(&mut self, h: f64) -> $crate::FmiResult {
            (self.$model.do_step(h)).map_err(|e| $crate::Refused(format!("fmi2DoStep: {e}")))
        }

        fn instantiate(_resource_location: Option<&std::ffi::CStr>) -> Result<Self, String> {
            Ok(Self::new())
        }

        fn reset(&mut self) {
            *self = Self::new();
        }

        fn save_state(&self) -> Self {
            self.clone()
        }

        fn restore_state(&mut self, state: &Self) -> $crate::FmiResult {
            *self = state.clone();
            Ok(())
        }

        fn guid() -> &'static str {
            $vars::guid()
        }

        fn table_hash() -> u64 {
            $vars::table_hash()
        }

        fn variable(vr: u32) -> Option<&'static Self::Var> {
            $vars::by_vr(vr)
        }
    };
}

/// The items every plant's `instance.rs` declares around its model type
/// `$plant` (which has a `new()`): the re-exported FMI types, `Instance`
/// and `Snapshot` (the shared [`crate::Instance`] and [`crate::Snapshot`]
/// of it) and `Default` as `new()`.
#[macro_export]
macro_rules! plant_instance {
    ($plant:ident) => {
        pub use $crate::{FmiResult, LogSink, MachineState, Refused, Status, LOG_CATEGORIES};

        /// One FMU instance of this plant.
        pub type Instance = $crate::Instance<$plant>;
        /// A saved FMU state of this plant (an `fmi2FMUstate`).
        pub type Snapshot = $crate::Snapshot<$plant>;

        impl Default for $plant {
            fn default() -> Self {
                Self::new()
            }
        }
    };
}

/// The accessors every plant model writes over its fields `params`, `time`
/// and `start_time`, inside `impl Model { … }`: `params()`, `time()` and
/// `start_time()` (what [`plant_model_table!`] reads).
#[macro_export]
macro_rules! plant_model_accessors {
    ($params:ty) => {
        /// The parameters.
        pub fn params(&self) -> &$params {
            &self.params
        }

        /// Current time \[s\].
        pub fn time(&self) -> f64 {
            self.time
        }

        /// The start time \[s\].
        pub fn start_time(&self) -> f64 {
            self.start_time
        }
    };
}

/// The output half of a plant's model, in `model.rs`: `pub const OUT_X:
/// usize` for each output (its position in `Model::outputs`, the FMU's
/// output order), `NUM_OUTPUTS`, `OUTPUT_IDS` (the table ids in that
/// order) and `output_index(id)`.
///
/// ```
/// #[derive(Debug, Clone, Copy, PartialEq, Eq)]
/// pub enum VarId { U, Theta, Omega }
///
/// rsddpg_fmi2::plant_outputs! { VarId: OUT_THETA = Theta, OUT_OMEGA = Omega, }
///
/// assert_eq!((OUT_THETA, OUT_OMEGA, NUM_OUTPUTS), (0, 1, 2));
/// assert_eq!(OUTPUT_IDS, [VarId::Theta, VarId::Omega]);
/// assert_eq!((output_index(VarId::Omega), output_index(VarId::U)), (Some(1), None));
/// ```
#[macro_export]
macro_rules! plant_outputs {
    ($id:ident: $($out:ident = $var:ident),+ $(,)?) => {
        #[allow(non_camel_case_types, clippy::upper_case_acronyms, dead_code)]
        enum OutputPosition {
            $($out),+
        }
        $(
            #[doc = concat!(
                "The position of the output `", stringify!($id), "::", stringify!($var),
                "` in [`Model::outputs`] (the FMU's output order)."
            )]
            pub const $out: usize = OutputPosition::$out as usize;
        )+
        /// Number of outputs.
        pub const NUM_OUTPUTS: usize = [$(OutputPosition::$out),+].len();
        /// The outputs in [`Model::outputs`] order (the FMU's output order).
        pub const OUTPUT_IDS: [$id; NUM_OUTPUTS] = [$($id::$var),+];

        /// The position of output `id` in [`Model::outputs`], if it is an
        /// output.
        pub fn output_index(id: $id) -> Option<usize> {
            OUTPUT_IDS.iter().position(|&o| o == id)
        }
    };
}

/// A plant's `modelDescription.xml`, in `model_description.rs`:
/// `MODEL_IDENTIFIER`, `DEFAULT_EXPERIMENT`, `INFO` (a [`PlantInfo`]: the
/// generation tool is the crate's name and version, the units the table
/// module's `UNITS`) and `model_description_xml()` /
/// `model_description_xml3()` from the table module `$vars` (its `guid()`
/// and `VARIABLES`).
#[macro_export]
macro_rules! plant_description {
    ($vars:path, $identifier:literal, $experiment:expr, $description:literal $(,)?) => {
        use $vars as table_module;

        /// The FMU's model name and modelIdentifier (the shared library in
        /// the `.fmu` is `binaries/<platform>/` this name).
        pub const MODEL_IDENTIFIER: &str = $identifier;

        /// DefaultExperiment (start, stop, step) \[s\].
        pub const DEFAULT_EXPERIMENT: (f64, f64, f64) = $experiment;

        /// What the plant says about itself besides its variables.
        pub const INFO: $crate::table::PlantInfo<'static> = $crate::table::PlantInfo {
            model_identifier: MODEL_IDENTIFIER,
            description: $description,
            generation_tool: concat!(env!("CARGO_PKG_NAME"), " ", env!("CARGO_PKG_VERSION")),
            units: table_module::UNITS,
            default_experiment: DEFAULT_EXPERIMENT,
        };

        /// The complete FMI 2.0 `modelDescription.xml` text.
        pub fn model_description_xml() -> String {
            $crate::table::plant_model_description_xml(
                &INFO,
                table_module::guid(),
                &table_module::VARIABLES,
            )
        }

        /// The FMI 3.0 `modelDescription.xml` of the same binary (its
        /// `fmi3*` functions).
        pub fn model_description_xml3() -> String {
            $crate::table::plant_model_description_xml3(
                &INFO,
                table_module::guid(),
                &table_module::VARIABLES,
            )
        }
    };
}

/// fmi2GetReal of a plant: each value reference of `table` is an output
/// (position `output_index`, the outputs computed once per call however
/// many are asked for, by `outputs`) or another Real (`real`, whose error
/// is the message after "fmi2GetReal: ").
pub fn get_reals<Id: VarKey, O: AsRef<[f64]>>(
    table: &'static [Variable<Id>],
    vrs: &[u32],
    out: &mut [f64],
    output_index: impl Fn(Id) -> Option<usize>,
    outputs: impl Fn() -> O,
    real: impl Fn(Id) -> Result<f64, String>,
) -> crate::FmiResult {
    let mut computed: Option<O> = None;
    for (&vr, o) in vrs.iter().zip(out.iter_mut()) {
        let id = by_vr(table, vr).expect("checked by the instance").id;
        *o = match output_index(id) {
            Some(k) => computed.get_or_insert_with(&outputs).as_ref()[k],
            None => real(id).map_err(|e| crate::Refused(format!("fmi2GetReal: {e}")))?,
        };
    }
    Ok(())
}

/// fmi2GetInteger of a plant: `integer` of each value reference's id (its
/// error is the message after "fmi2GetInteger: ").
pub fn get_integers<Id: VarKey>(
    table: &'static [Variable<Id>],
    vrs: &[u32],
    out: &mut [i32],
    integer: impl Fn(Id) -> Result<i32, String>,
) -> crate::FmiResult {
    for (&vr, o) in vrs.iter().zip(out.iter_mut()) {
        let id = by_vr(table, vr).expect("checked by the instance").id;
        *o = integer(id).map_err(|e| crate::Refused(format!("fmi2GetInteger: {e}")))?;
    }
    Ok(())
}

/// A value an importer writes to a plant variable (fmi2SetReal or
/// fmi2SetInteger).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Written {
    /// An `fmi2Real`.
    Real(f64),
    /// An `fmi2Integer`.
    Integer(i32),
}

/// What a plant says about itself in `modelDescription.xml` besides its
/// variables.
#[derive(Debug, Clone, Copy)]
pub struct PlantInfo<'a> {
    /// The model name and modelIdentifier.
    pub model_identifier: &'a str,
    /// The `description` attribute.
    pub description: &'a str,
    /// The `generationTool` attribute.
    pub generation_tool: &'a str,
    /// `<UnitDefinitions>`: (name, SI exponents kg, m, s, rad).
    pub units: &'a [(&'a str, [i32; 4])],
    /// `<DefaultExperiment>` (start, stop, step) \[s\].
    pub default_experiment: (f64, f64, f64),
}

/// Sorted 1-based indices of `ids`.
fn indices<Id: VarKey>(ids: &[Id]) -> Vec<usize> {
    let mut idx: Vec<usize> = ids.iter().map(|id| id.position() + 1).collect();
    idx.sort_unstable();
    idx
}

/// A plant's complete `modelDescription.xml`: its table's variables, every
/// output in `<Outputs>` with its direct dependencies, and the calculated
/// outputs in `<InitialUnknowns>` with theirs.
pub fn plant_model_description_xml<Id: VarKey>(
    info: &PlantInfo<'_>,
    guid: &str,
    table: &[Variable<Id>],
) -> String {
    plant_model_description(info, guid, table).to_xml()
}

/// The FMI 3.0 counterpart of [`plant_model_description_xml`] (the same
/// variables, outputs and dependencies; [`ModelDescription::to_xml3`]).
pub fn plant_model_description_xml3<Id: VarKey>(
    info: &PlantInfo<'_>,
    guid: &str,
    table: &[Variable<Id>],
) -> String {
    plant_model_description(info, guid, table).to_xml3()
}

fn plant_model_description<'a, Id: VarKey>(
    info: &PlantInfo<'a>,
    guid: &'a str,
    table: &'a [Variable<Id>],
) -> ModelDescription<'a> {
    let outputs = table.iter().filter(|v| v.causality == Causality::Output);
    ModelDescription {
        model_identifier: info.model_identifier,
        guid,
        description: info.description,
        generation_tool: info.generation_tool,
        units: info.units,
        default_experiment: info.default_experiment,
        variables: table.iter().map(VariableInfo::scalar).collect(),
        outputs: outputs
            .clone()
            .map(|v| Unknown {
                index: v.index(),
                dependencies: indices(v.output_dependencies),
            })
            .collect(),
        initial_unknowns: outputs
            .filter(|v| v.initial == Some(Initial::Calculated))
            .map(|v| Unknown {
                index: v.index(),
                dependencies: indices(v.initial_dependencies),
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    enum Id {
        U,
        X,
        X0,
    }

    impl VarKey for Id {
        fn position(self) -> usize {
            self as usize
        }
    }

    static TABLE: [Variable<Id>; 3] = [
        Variable::input(Id::U, "u", "1", "command"),
        Variable::output(Id::X, "x", "1", "state", &[], &[Id::X0]),
        Variable::parameter(
            Id::X0,
            "x0",
            Variability::Fixed,
            0.0,
            None,
            None,
            "1",
            "x(0)",
        ),
    ];

    #[test]
    fn a_table_gives_lookups_checks_and_its_model_description() {
        assert_eq!(by_vr(&TABLE, 1).unwrap().name, "x");
        assert!(by_vr(&TABLE, 3).is_none());
        assert_eq!(by_name(&TABLE, "x0").unwrap().index(), 3);
        assert!(check_table(&TABLE, &[("1", [0; 4])]).is_empty());
        let g = table_guid(table_hash(b"t", &TABLE));
        assert!(
            g.len() == 38 && g.starts_with('{') && g.ends_with('}'),
            "{g}"
        );
        assert_eq!(check_table(&TABLE, &[]).len(), 3, "no unit defined");
        let hash = table_hash(b"t", &TABLE);
        assert_ne!(hash, table_hash(b"other", &TABLE));
        let info = PlantInfo {
            model_identifier: "Tiny",
            description: "a tiny plant",
            generation_tool: "test",
            units: &[("1", [0; 4])],
            default_experiment: (0.0, 1.0, 0.1),
        };
        let xml = plant_model_description_xml(&info, &table_guid(hash), &TABLE);
        assert!(xml.contains(r#"<InitialUnknowns>"#), "{xml}");
        assert!(
            xml.contains(r#"<Unknown index="2" dependencies="3"/>"#),
            "{xml}"
        );
    }
}
