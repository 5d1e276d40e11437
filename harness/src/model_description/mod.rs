//! modelDescription.xml (FMI 2.0) parsed into typed structures.
//!
//! Parsing is two-stage: serde (quick-xml) reads the document into `Raw*`
//! mirrors whose attributes are all strings, then [`ModelDescription`] is
//! built from them with every number, boolean and enumeration checked, so a
//! bad value is reported with the variable's name. Defaults are the FMI 2.0
//! standard's (causality local, variability continuous, capability flags
//! false).
//!
//! Files: this one holds the public types and [`ModelDescription::parse`];
//! `raw` the serde mirror of the XML (and the root pre-scan); `build` the
//! checked conversion from raw to typed.

use std::collections::HashMap;
use std::path::Path;

use crate::error::{Error, Result};

mod build;
mod raw;

/// The parsed model description.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    /// Always "2.0" (anything else is rejected).
    pub fmi_version: String,
    /// modelName.
    pub model_name: String,
    /// guid, passed back to fmi2Instantiate.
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
    /// ModelVariables, in document order (ScalarVariable index i + 1).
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

/// A ScalarVariable.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarVariable {
    /// name (unique).
    pub name: String,
    /// valueReference.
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
    /// Parses an FMI 2.0 model description. `path` names the source in errors.
    pub fn parse(xml: &str, path: &Path) -> Result<Self> {
        let malformed = |message: String| Error::MalformedXml {
            path: path.to_path_buf(),
            message,
        };
        let version = raw::prescan_root(xml).map_err(&malformed)?;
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

    /// The unit definition named `name`.
    pub fn unit(&self, name: &str) -> Option<&Unit> {
        self.units.iter().find(|u| u.name == name)
    }
}
