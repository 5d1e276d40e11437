//! modelDescription.xml (FMI 2.0 or 3.0) parsed into typed structures.
//!
//! Both versions give one [`ModelDescription`]: what the rest of the
//! importer, the task checks and the commands read. FMI 3.0's own facts —
//! the exact type of a variable, its value reference and its place in an
//! array — are in each scalar's [`Fmi3Scalar`] (`fmi3`, None for 2.0); see
//! `fmi3` for how 3.0 arrays become scalars.
//!
//! Parsing is two-stage: serde (quick-xml) reads the document into `Raw*`
//! mirrors whose attributes are all strings, then [`ModelDescription`] is
//! built from them with every number, boolean and enumeration checked, so a
//! bad value is reported with the variable's name. Defaults are the FMI 2.0
//! standard's (causality local, variability continuous, capability flags
//! false).
//!
//! Files: this one holds the public types and [`ModelDescription::parse`];
//! `raw` the serde mirror of the 2.0 XML (and the root pre-scan); `build` the
//! checked conversion from raw to typed; `fmi3` the 3.0 mirror and its
//! conversion.

use std::collections::HashMap;
use std::path::Path;

use crate::error::{Error, Result};

mod build;
mod fmi3;
mod raw;

/// The parsed model description.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    /// "2.0" or "3.0" (anything else is rejected).
    pub fmi_version: String,
    /// modelName.
    pub model_name: String,
    /// guid (2.0) or instantiationToken (3.0), passed back at instantiation.
    pub guid: String,
    /// description.
    pub description: Option<String>,
    /// author.
    pub author: Option<String>,
    /// version.
    pub version: Option<String>,
    /// generationTool.
    pub generation_tool: Option<String>,
    /// generationDateAndTime.
    pub generation_date_and_time: Option<String>,
    /// variableNamingConvention ("flat" by default).
    pub variable_naming_convention: String,
    /// numberOfEventIndicators.
    pub number_of_event_indicators: u32,
    /// The Co-Simulation capabilities.
    pub co_simulation: CoSimulation,
    /// Whether a ModelExchange element is present too.
    pub has_model_exchange: bool,
    /// UnitDefinitions.
    pub units: Vec<Unit>,
    /// TypeDefinitions.
    pub type_definitions: Vec<SimpleType>,
    /// LogCategories (name, description).
    pub log_categories: Vec<(String, Option<String>)>,
    /// DefaultExperiment, if any.
    pub default_experiment: Option<DefaultExperiment>,
    /// ModelVariables, in document order (ScalarVariable index i + 1); for
    /// 3.0 one entry per scalar, an array's elements in row-major order.
    pub variables: Vec<ScalarVariable>,
    /// ModelStructure.
    pub model_structure: ModelStructure,
    by_name: HashMap<String, usize>,
}

/// The CoSimulation element.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
#[allow(missing_docs)]
pub struct CoSimulation {
    pub model_identifier: String,
    pub needs_execution_tool: bool,
    pub can_handle_variable_communication_step_size: bool,
    pub can_interpolate_inputs: bool,
    pub max_output_derivative_order: u32,
    pub can_run_asynchronuously: bool,
    pub can_be_instantiated_only_once_per_process: bool,
    pub can_not_use_memory_management_functions: bool,
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
    pub provides_directional_derivative: bool,
}

/// A unit definition.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// The unit's name, e.g. "rad/s".
    pub name: String,
    /// The SI base-unit exponents, factor and offset, if given.
    pub base_unit: Option<BaseUnit>,
    /// Display units (name, factor, offset).
    pub display_units: Vec<(String, f64, f64)>,
}

/// SI exponents of a unit: value_SI = factor · value + offset.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[allow(missing_docs)]
pub struct BaseUnit {
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub a: i32,
    pub k: i32,
    pub mol: i32,
    pub cd: i32,
    pub rad: i32,
    pub factor: f64,
    pub offset: f64,
}

/// A SimpleType of TypeDefinitions.
#[derive(Debug, Clone, PartialEq)]
pub struct SimpleType {
    /// Its name (referenced by declaredType).
    pub name: String,
    /// The base type.
    pub ty: VarType,
    /// Its unit (Real only).
    pub unit: Option<String>,
}

/// DefaultExperiment.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DefaultExperiment {
    /// startTime, s.
    pub start_time: Option<f64>,
    /// stopTime, s.
    pub stop_time: Option<f64>,
    /// tolerance (relative).
    pub tolerance: Option<f64>,
    /// stepSize, s.
    pub step_size: Option<f64>,
}

/// causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[allow(missing_docs)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    /// FMI 3.0: a parameter that may change the structure (array sizes);
    /// the importer never changes one.
    StructuralParameter,
    Input,
    Output,
    Local,
    Independent,
}

/// variability.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[allow(missing_docs)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

/// initial.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[allow(missing_docs)]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

/// The type of a scalar variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[allow(missing_docs)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
    String,
    Enumeration,
}

/// A typed value (a start value).
#[derive(Debug, Clone, PartialEq)]
#[allow(missing_docs)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl Value {
    /// The value as a number (Boolean as 0/1), or None for a String.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Real(v) => Some(*v),
            Value::Integer(v) => Some(f64::from(*v)),
            Value::Boolean(v) => Some(if *v { 1.0 } else { 0.0 }),
            Value::String(_) => None,
        }
    }
}

/// The exact FMI 3.0 type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[allow(missing_docs)]
pub enum Fmi3Type {
    Float32,
    Float64,
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Int64,
    UInt64,
    Boolean,
    String,
    Binary,
    Enumeration,
    Clock,
}

impl Fmi3Type {
    /// Float32 or Float64.
    pub fn is_float(self) -> bool {
        matches!(self, Fmi3Type::Float32 | Fmi3Type::Float64)
    }

    /// One of the eight integer types (not Enumeration).
    pub fn is_integer(self) -> bool {
        use Fmi3Type::*;
        matches!(
            self,
            Int8 | UInt8 | Int16 | UInt16 | Int32 | UInt32 | Int64 | UInt64
        )
    }

    /// The 2.0-style category the rest of the importer works with: Real
    /// (both floats), Integer (every integer type, read as i32 where it
    /// fits), Boolean, String (Binary as hex text), Enumeration.
    pub fn category(self) -> VarType {
        match self {
            t if t.is_float() => VarType::Real,
            t if t.is_integer() => VarType::Integer,
            Fmi3Type::Boolean => VarType::Boolean,
            Fmi3Type::Enumeration => VarType::Enumeration,
            _ => VarType::String,
        }
    }
}

/// Where an FMI 3.0 scalar lives in the FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fmi3Scalar {
    /// The exact type.
    pub ty: Fmi3Type,
    /// The FMU's value reference (an array's, for an element).
    pub value_reference: u32,
    /// For an array element: (flat row-major index, the array's length).
    pub element: Option<(usize, usize)>,
}

/// A ScalarVariable (FMI 2.0), or one scalar of an FMI 3.0 variable.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarVariable {
    /// name (unique); an FMI 3.0 array element is `x[i]` / `A[i,j]`
    /// (1-based).
    pub name: String,
    /// What the importer's [`Instance`](crate::Instance) addresses it by:
    /// FMI 2.0's valueReference; for FMI 3.0 the scalar's index in
    /// `variables` (an array element has no value reference of its own;
    /// the FMU's is in `fmi3`).
    pub value_reference: u32,
    /// description.
    pub description: Option<String>,
    /// causality (default local).
    pub causality: Causality,
    /// variability (default continuous).
    pub variability: Variability,
    /// initial, as declared (None when the attribute is absent).
    pub initial: Option<Initial>,
    /// The type element (Real, Integer, ...).
    pub ty: VarType,
    /// declaredType.
    pub declared_type: Option<String>,
    /// start.
    pub start: Option<Value>,
    /// unit: the variable's own, else its declaredType's.
    pub unit: Option<String>,
    /// min (Real, Integer, Enumeration).
    pub min: Option<f64>,
    /// max (Real, Integer, Enumeration).
    pub max: Option<f64>,
    /// nominal (Real).
    pub nominal: Option<f64>,
    /// derivative: 1-based index of the state this is the derivative of.
    pub derivative: Option<usize>,
    /// FMI 3.0: the exact type and where the value lives (None for 2.0).
    pub fmi3: Option<Fmi3Scalar>,
}

/// ModelStructure: 1-based ScalarVariable indices.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ModelStructure {
    /// Outputs.
    pub outputs: Vec<Unknown>,
    /// Derivatives.
    pub derivatives: Vec<Unknown>,
    /// InitialUnknowns.
    pub initial_unknowns: Vec<Unknown>,
}

/// An Unknown of ModelStructure.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Unknown {
    /// 1-based ScalarVariable index.
    pub index: usize,
    /// dependencies (None: depends on everything, per the standard).
    pub dependencies: Option<Vec<usize>>,
    /// dependenciesKind.
    pub dependencies_kind: Option<Vec<String>>,
}

impl ModelDescription {
    /// Parses an FMI 2.0 or 3.0 model description. `path` names the source
    /// in errors.
    pub fn parse(xml: &str, path: &Path) -> Result<Self> {
        let malformed = |message: String| Error::MalformedXml {
            path: path.to_path_buf(),
            message,
        };
        let version = raw::prescan_root(xml).map_err(&malformed)?;
        if version.starts_with("3.") {
            return fmi3::parse(xml, path);
        }
        if version != "2.0" {
            return Err(Error::UnsupportedFmiVersion {
                path: path.to_path_buf(),
                version,
            });
        }
        let raw: raw::RawModelDescription =
            quick_xml::de::from_str(xml).map_err(|e| malformed(e.to_string()))?;
        build::build(raw, path)
    }

    /// Reads and parses a modelDescription.xml file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let xml = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&xml, path)
    }

    /// The variable named `name`.
    pub fn variable(&self, name: &str) -> Result<&ScalarVariable> {
        self.by_name
            .get(name)
            .map(|&i| &self.variables[i])
            .ok_or_else(|| Error::UnknownVariable {
                name: name.to_string(),
                model: self.model_name.clone(),
            })
    }

    /// The variables with the given causality, in document order.
    pub fn with_causality(&self, c: Causality) -> impl Iterator<Item = &ScalarVariable> {
        self.variables.iter().filter(move |v| v.causality == c)
    }

    /// Whether this is an FMI 3.0 FMU.
    pub fn is_fmi3(&self) -> bool {
        self.fmi_version.starts_with("3.")
    }

    /// The unit definition named `name`.
    pub fn unit(&self, name: &str) -> Option<&Unit> {
        self.units.iter().find(|u| u.name == name)
    }
}
