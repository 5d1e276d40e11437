//! modelDescription.xml (FMI 2.0) parsed into typed structures.
//!
//! Parsing is two-stage: serde (quick-xml) reads the document into `Raw*`
//! mirrors whose attributes are all strings, then [`ModelDescription`] is
//! built from them with every number, boolean and enumeration checked, so a
//! bad value is reported with the variable's name. Defaults are the FMI 2.0
//! standard's (causality local, variability continuous, capability flags
//! false).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{Error, Result};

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
        let version = prescan_root(xml).map_err(&malformed)?;
        if version != "2.0" {
            return Err(Error::UnsupportedFmiVersion {
                path: path.to_path_buf(),
                version,
            });
        }
        let raw: RawModelDescription =
            quick_xml::de::from_str(xml).map_err(|e| malformed(e.to_string()))?;
        build(raw, path)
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

/// Checks that the root element is fmiModelDescription and returns its
/// fmiVersion attribute.
fn prescan_root(xml: &str) -> std::result::Result<String, String> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(xml);
    loop {
        match reader.read_event() {
            Ok(Event::Start(e)) | Ok(Event::Empty(e)) => {
                let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                if name != "fmiModelDescription" {
                    return Err(format!(
                        "root element is <{name}>, expected <fmiModelDescription>"
                    ));
                }
                for a in e.attributes() {
                    let a = a.map_err(|e| e.to_string())?;
                    if a.key.as_ref() == b"fmiVersion" {
                        return a
                            .unescape_value()
                            .map(|v| v.into_owned())
                            .map_err(|e| e.to_string());
                    }
                }
                return Err("<fmiModelDescription> has no fmiVersion attribute".into());
            }
            Ok(Event::Eof) => return Err("no root element (empty document)".into()),
            Ok(_) => {}
            Err(e) => return Err(e.to_string()),
        }
    }
}

// ---------------------------------------------------------------- raw mirror

#[derive(Deserialize)]
struct RawModelDescription {
    #[serde(rename = "@modelName")]
    model_name: Option<String>,
    #[serde(rename = "@guid")]
    guid: Option<String>,
    #[serde(rename = "@description")]
    description: Option<String>,
    #[serde(rename = "@author")]
    author: Option<String>,
    #[serde(rename = "@version")]
    version: Option<String>,
    #[serde(rename = "@generationTool")]
    generation_tool: Option<String>,
    #[serde(rename = "@generationDateAndTime")]
    generation_date_and_time: Option<String>,
    #[serde(rename = "@variableNamingConvention")]
    variable_naming_convention: Option<String>,
    #[serde(rename = "@numberOfEventIndicators")]
    number_of_event_indicators: Option<String>,
    #[serde(rename = "ModelExchange")]
    model_exchange: Option<RawIgnored>,
    #[serde(rename = "CoSimulation")]
    co_simulation: Option<RawCoSimulation>,
    #[serde(rename = "UnitDefinitions")]
    unit_definitions: Option<RawUnitDefinitions>,
    #[serde(rename = "TypeDefinitions")]
    type_definitions: Option<RawTypeDefinitions>,
    #[serde(rename = "LogCategories")]
    log_categories: Option<RawLogCategories>,
    #[serde(rename = "DefaultExperiment")]
    default_experiment: Option<RawDefaultExperiment>,
    #[serde(rename = "ModelVariables")]
    model_variables: Option<RawModelVariables>,
    #[serde(rename = "ModelStructure")]
    model_structure: Option<RawModelStructure>,
}

#[derive(Deserialize)]
struct RawIgnored {}

#[derive(Deserialize)]
struct RawCoSimulation {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: Option<String>,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: Option<String>,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    can_handle_variable_communication_step_size: Option<String>,
    #[serde(rename = "@canInterpolateInputs")]
    can_interpolate_inputs: Option<String>,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    max_output_derivative_order: Option<String>,
    #[serde(rename = "@canRunAsynchronuously")]
    can_run_asynchronuously: Option<String>,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    can_be_instantiated_only_once_per_process: Option<String>,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    can_not_use_memory_management_functions: Option<String>,
    #[serde(rename = "@canGetAndSetFMUstate")]
    can_get_and_set_fmu_state: Option<String>,
    #[serde(rename = "@canSerializeFMUstate")]
    can_serialize_fmu_state: Option<String>,
    #[serde(rename = "@providesDirectionalDerivative")]
    provides_directional_derivative: Option<String>,
}

#[derive(Deserialize)]
struct RawUnitDefinitions {
    #[serde(rename = "Unit", default)]
    units: Vec<RawUnit>,
}

#[derive(Deserialize)]
struct RawUnit {
    #[serde(rename = "@name")]
    name: Option<String>,
    #[serde(rename = "BaseUnit")]
    base_unit: Option<RawBaseUnit>,
    #[serde(rename = "DisplayUnit", default)]
    display_units: Vec<RawDisplayUnit>,
}

#[derive(Deserialize)]
struct RawBaseUnit {
    #[serde(rename = "@kg")]
    kg: Option<String>,
    #[serde(rename = "@m")]
    m: Option<String>,
    #[serde(rename = "@s")]
    s: Option<String>,
    #[serde(rename = "@A")]
    a: Option<String>,
    #[serde(rename = "@K")]
    k: Option<String>,
    #[serde(rename = "@mol")]
    mol: Option<String>,
    #[serde(rename = "@cd")]
    cd: Option<String>,
    #[serde(rename = "@rad")]
    rad: Option<String>,
    #[serde(rename = "@factor")]
    factor: Option<String>,
    #[serde(rename = "@offset")]
    offset: Option<String>,
}

#[derive(Deserialize)]
struct RawDisplayUnit {
    #[serde(rename = "@name")]
    name: Option<String>,
    #[serde(rename = "@factor")]
    factor: Option<String>,
    #[serde(rename = "@offset")]
    offset: Option<String>,
}

#[derive(Deserialize)]
struct RawTypeDefinitions {
    #[serde(rename = "SimpleType", default)]
    types: Vec<RawSimpleType>,
}

#[derive(Deserialize)]
struct RawSimpleType {
    #[serde(rename = "@name")]
    name: Option<String>,
    #[serde(rename = "Real")]
    real: Option<RawTypeAttrs>,
    #[serde(rename = "Integer")]
    integer: Option<RawTypeAttrs>,
    #[serde(rename = "Boolean")]
    boolean: Option<RawTypeAttrs>,
    #[serde(rename = "String")]
    string: Option<RawTypeAttrs>,
    #[serde(rename = "Enumeration")]
    enumeration: Option<RawTypeAttrs>,
}

#[derive(Deserialize)]
struct RawLogCategories {
    #[serde(rename = "Category", default)]
    categories: Vec<RawCategory>,
}

#[derive(Deserialize)]
struct RawCategory {
    #[serde(rename = "@name")]
    name: Option<String>,
    #[serde(rename = "@description")]
    description: Option<String>,
}

#[derive(Deserialize)]
struct RawDefaultExperiment {
    #[serde(rename = "@startTime")]
    start_time: Option<String>,
    #[serde(rename = "@stopTime")]
    stop_time: Option<String>,
    #[serde(rename = "@tolerance")]
    tolerance: Option<String>,
    #[serde(rename = "@stepSize")]
    step_size: Option<String>,
}

#[derive(Deserialize)]
struct RawModelVariables {
    #[serde(rename = "ScalarVariable", default)]
    variables: Vec<RawScalarVariable>,
}

#[derive(Deserialize)]
struct RawScalarVariable {
    #[serde(rename = "@name")]
    name: Option<String>,
    #[serde(rename = "@valueReference")]
    value_reference: Option<String>,
    #[serde(rename = "@description")]
    description: Option<String>,
    #[serde(rename = "@causality")]
    causality: Option<String>,
    #[serde(rename = "@variability")]
    variability: Option<String>,
    #[serde(rename = "@initial")]
    initial: Option<String>,
    #[serde(rename = "Real")]
    real: Option<RawTypeAttrs>,
    #[serde(rename = "Integer")]
    integer: Option<RawTypeAttrs>,
    #[serde(rename = "Boolean")]
    boolean: Option<RawTypeAttrs>,
    #[serde(rename = "String")]
    string: Option<RawTypeAttrs>,
    #[serde(rename = "Enumeration")]
    enumeration: Option<RawTypeAttrs>,
}

/// The attributes of a type element (the union over Real, Integer, ...).
#[derive(Deserialize)]
struct RawTypeAttrs {
    #[serde(rename = "@declaredType")]
    declared_type: Option<String>,
    #[serde(rename = "@start")]
    start: Option<String>,
    #[serde(rename = "@unit")]
    unit: Option<String>,
    #[serde(rename = "@min")]
    min: Option<String>,
    #[serde(rename = "@max")]
    max: Option<String>,
    #[serde(rename = "@nominal")]
    nominal: Option<String>,
    #[serde(rename = "@derivative")]
    derivative: Option<String>,
}

#[derive(Deserialize)]
struct RawModelStructure {
    #[serde(rename = "Outputs")]
    outputs: Option<RawUnknowns>,
    #[serde(rename = "Derivatives")]
    derivatives: Option<RawUnknowns>,
    #[serde(rename = "InitialUnknowns")]
    initial_unknowns: Option<RawUnknowns>,
}

#[derive(Deserialize)]
struct RawUnknowns {
    #[serde(rename = "Unknown", default)]
    unknowns: Vec<RawUnknown>,
}

#[derive(Deserialize)]
struct RawUnknown {
    #[serde(rename = "@index")]
    index: Option<String>,
    #[serde(rename = "@dependencies")]
    dependencies: Option<String>,
    #[serde(rename = "@dependenciesKind")]
    dependencies_kind: Option<String>,
}

// ------------------------------------------------------------ raw -> typed

struct Ctx<'a> {
    path: &'a Path,
}

impl Ctx<'_> {
    fn err(&self, message: String) -> Error {
        Error::MalformedXml {
            path: PathBuf::from(self.path),
            message,
        }
    }

    fn required(&self, v: Option<String>, what: &str) -> Result<String> {
        v.ok_or_else(|| self.err(format!("missing required attribute {what}")))
    }

    fn bool(&self, v: &Option<String>, what: &str) -> Result<bool> {
        match v.as_deref().map(str::trim) {
            None => Ok(false),
            Some("true") | Some("1") => Ok(true),
            Some("false") | Some("0") => Ok(false),
            Some(other) => Err(self.err(format!("{what}=\"{other}\" is not a boolean"))),
        }
    }

    fn f64(&self, v: &Option<String>, what: &str) -> Result<Option<f64>> {
        v.as_deref()
            .map(|s| {
                s.trim()
                    .parse::<f64>()
                    .map_err(|_| self.err(format!("{what}=\"{s}\" is not a number")))
            })
            .transpose()
    }

    fn int<T: std::str::FromStr>(&self, v: &Option<String>, what: &str) -> Result<Option<T>> {
        v.as_deref()
            .map(|s| {
                s.trim()
                    .parse::<T>()
                    .map_err(|_| self.err(format!("{what}=\"{s}\" is not a valid integer")))
            })
            .transpose()
    }
}

fn build(raw: RawModelDescription, path: &Path) -> Result<ModelDescription> {
    let cx = Ctx { path };
    let model_name = cx.required(raw.model_name, "modelName")?;
    let guid = cx.required(raw.guid, "guid")?;

    let cs = raw.co_simulation.ok_or_else(|| Error::NoCoSimulation {
        path: path.to_path_buf(),
    })?;
    let model_identifier = cx.required(cs.model_identifier, "CoSimulation modelIdentifier")?;
    if model_identifier.is_empty()
        || !model_identifier
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_')
        || model_identifier.starts_with(|c: char| c.is_ascii_digit())
    {
        return Err(cx.err(format!(
            "modelIdentifier \"{model_identifier}\" is not a C identifier"
        )));
    }
    let co_simulation = CoSimulation {
        model_identifier,
        needs_execution_tool: cx.bool(&cs.needs_execution_tool, "needsExecutionTool")?,
        can_handle_variable_communication_step_size: cx.bool(
            &cs.can_handle_variable_communication_step_size,
            "canHandleVariableCommunicationStepSize",
        )?,
        can_interpolate_inputs: cx.bool(&cs.can_interpolate_inputs, "canInterpolateInputs")?,
        max_output_derivative_order: cx
            .int(&cs.max_output_derivative_order, "maxOutputDerivativeOrder")?
            .unwrap_or(0),
        can_run_asynchronuously: cx.bool(&cs.can_run_asynchronuously, "canRunAsynchronuously")?,
        can_be_instantiated_only_once_per_process: cx.bool(
            &cs.can_be_instantiated_only_once_per_process,
            "canBeInstantiatedOnlyOncePerProcess",
        )?,
        can_not_use_memory_management_functions: cx.bool(
            &cs.can_not_use_memory_management_functions,
            "canNotUseMemoryManagementFunctions",
        )?,
        can_get_and_set_fmu_state: cx
            .bool(&cs.can_get_and_set_fmu_state, "canGetAndSetFMUstate")?,
        can_serialize_fmu_state: cx.bool(&cs.can_serialize_fmu_state, "canSerializeFMUstate")?,
        provides_directional_derivative: cx.bool(
            &cs.provides_directional_derivative,
            "providesDirectionalDerivative",
        )?,
    };

    let mut units = Vec::new();
    for u in raw.unit_definitions.map(|d| d.units).unwrap_or_default() {
        let name = cx.required(u.name, "Unit name")?;
        let what = |a: &str| format!("Unit \"{name}\" BaseUnit {a}");
        let base_unit = match u.base_unit {
            None => None,
            Some(b) => Some(BaseUnit {
                kg: cx.int(&b.kg, &what("kg"))?.unwrap_or(0),
                m: cx.int(&b.m, &what("m"))?.unwrap_or(0),
                s: cx.int(&b.s, &what("s"))?.unwrap_or(0),
                a: cx.int(&b.a, &what("A"))?.unwrap_or(0),
                k: cx.int(&b.k, &what("K"))?.unwrap_or(0),
                mol: cx.int(&b.mol, &what("mol"))?.unwrap_or(0),
                cd: cx.int(&b.cd, &what("cd"))?.unwrap_or(0),
                rad: cx.int(&b.rad, &what("rad"))?.unwrap_or(0),
                factor: cx.f64(&b.factor, &what("factor"))?.unwrap_or(1.0),
                offset: cx.f64(&b.offset, &what("offset"))?.unwrap_or(0.0),
            }),
        };
        let mut display_units = Vec::new();
        for d in u.display_units {
            let dname = cx.required(d.name, "DisplayUnit name")?;
            display_units.push((
                dname,
                cx.f64(&d.factor, "DisplayUnit factor")?.unwrap_or(1.0),
                cx.f64(&d.offset, "DisplayUnit offset")?.unwrap_or(0.0),
            ));
        }
        units.push(Unit {
            name,
            base_unit,
            display_units,
        });
    }

    let mut type_definitions = Vec::new();
    for t in raw.type_definitions.map(|d| d.types).unwrap_or_default() {
        let name = cx.required(t.name, "SimpleType name")?;
        let (ty, attrs) = one_type(t.real, t.integer, t.boolean, t.string, t.enumeration)
            .ok_or_else(|| cx.err(format!("SimpleType \"{name}\" has no type element")))?;
        type_definitions.push(SimpleType {
            name,
            ty,
            unit: attrs.unit,
        });
    }

    let log_categories = raw
        .log_categories
        .map(|c| c.categories)
        .unwrap_or_default()
        .into_iter()
        .map(|c| Ok((cx.required(c.name, "Category name")?, c.description)))
        .collect::<Result<Vec<_>>>()?;

    let default_experiment = match raw.default_experiment {
        None => None,
        Some(d) => Some(DefaultExperiment {
            start_time: cx.f64(&d.start_time, "DefaultExperiment startTime")?,
            stop_time: cx.f64(&d.stop_time, "DefaultExperiment stopTime")?,
            tolerance: cx.f64(&d.tolerance, "DefaultExperiment tolerance")?,
            step_size: cx.f64(&d.step_size, "DefaultExperiment stepSize")?,
        }),
    };

    let mut variables = Vec::new();
    let mut by_name = HashMap::new();
    for v in raw.model_variables.map(|m| m.variables).unwrap_or_default() {
        let sv = build_variable(&cx, v, &type_definitions)?;
        if by_name.insert(sv.name.clone(), variables.len()).is_some() {
            return Err(cx.err(format!("variable name \"{}\" is not unique", sv.name)));
        }
        variables.push(sv);
    }

    let n = variables.len();
    let unknowns = |u: Option<RawUnknowns>, what: &str| -> Result<Vec<Unknown>> {
        let mut out = Vec::new();
        for k in u.map(|u| u.unknowns).unwrap_or_default() {
            let index: usize = cx
                .int(&k.index, &format!("{what} Unknown index"))?
                .ok_or_else(|| cx.err(format!("{what} Unknown without index")))?;
            if index == 0 || index > n {
                return Err(cx.err(format!(
                    "{what} Unknown index {index} is not a ScalarVariable index (1..={n})"
                )));
            }
            let dependencies = match k.dependencies.as_deref() {
                None => None,
                Some(s) => Some(
                    s.split_whitespace()
                        .map(|d| {
                            d.parse::<usize>()
                                .ok()
                                .filter(|&i| i >= 1 && i <= n)
                                .ok_or_else(|| {
                                    cx.err(format!(
                                        "{what} Unknown {index}: bad dependency \"{d}\""
                                    ))
                                })
                        })
                        .collect::<Result<Vec<_>>>()?,
                ),
            };
            let dependencies_kind = k
                .dependencies_kind
                .map(|s| s.split_whitespace().map(str::to_string).collect());
            out.push(Unknown {
                index,
                dependencies,
                dependencies_kind,
            });
        }
        Ok(out)
    };
    let ms = raw
        .model_structure
        .ok_or_else(|| cx.err("missing <ModelStructure>".into()))?;
    let model_structure = ModelStructure {
        outputs: unknowns(ms.outputs, "Outputs")?,
        derivatives: unknowns(ms.derivatives, "Derivatives")?,
        initial_unknowns: unknowns(ms.initial_unknowns, "InitialUnknowns")?,
    };

    Ok(ModelDescription {
        fmi_version: "2.0".into(),
        model_name,
        guid,
        description: raw.description,
        author: raw.author,
        version: raw.version,
        generation_tool: raw.generation_tool,
        generation_date_and_time: raw.generation_date_and_time,
        variable_naming_convention: raw
            .variable_naming_convention
            .unwrap_or_else(|| "flat".into()),
        number_of_event_indicators: cx
            .int(&raw.number_of_event_indicators, "numberOfEventIndicators")?
            .unwrap_or(0),
        co_simulation,
        has_model_exchange: raw.model_exchange.is_some(),
        units,
        type_definitions,
        log_categories,
        default_experiment,
        variables,
        model_structure,
        by_name,
    })
}

fn one_type(
    real: Option<RawTypeAttrs>,
    integer: Option<RawTypeAttrs>,
    boolean: Option<RawTypeAttrs>,
    string: Option<RawTypeAttrs>,
    enumeration: Option<RawTypeAttrs>,
) -> Option<(VarType, RawTypeAttrs)> {
    real.map(|a| (VarType::Real, a))
        .or(integer.map(|a| (VarType::Integer, a)))
        .or(boolean.map(|a| (VarType::Boolean, a)))
        .or(string.map(|a| (VarType::String, a)))
        .or(enumeration.map(|a| (VarType::Enumeration, a)))
}

fn build_variable(
    cx: &Ctx<'_>,
    v: RawScalarVariable,
    types: &[SimpleType],
) -> Result<ScalarVariable> {
    let name = cx.required(v.name, "ScalarVariable name")?;
    let what = |a: &str| format!("variable \"{name}\": {a}");
    let value_reference: u32 = cx
        .int(&v.value_reference, &what("valueReference"))?
        .ok_or_else(|| cx.err(what("missing valueReference")))?;
    let causality = match v.causality.as_deref() {
        None | Some("local") => Causality::Local,
        Some("parameter") => Causality::Parameter,
        Some("calculatedParameter") => Causality::CalculatedParameter,
        Some("input") => Causality::Input,
        Some("output") => Causality::Output,
        Some("independent") => Causality::Independent,
        Some(o) => return Err(cx.err(what(&format!("unknown causality \"{o}\"")))),
    };
    let variability = match v.variability.as_deref() {
        None | Some("continuous") => Variability::Continuous,
        Some("constant") => Variability::Constant,
        Some("fixed") => Variability::Fixed,
        Some("tunable") => Variability::Tunable,
        Some("discrete") => Variability::Discrete,
        Some(o) => return Err(cx.err(what(&format!("unknown variability \"{o}\"")))),
    };
    let initial = match v.initial.as_deref() {
        None => None,
        Some("exact") => Some(Initial::Exact),
        Some("approx") => Some(Initial::Approx),
        Some("calculated") => Some(Initial::Calculated),
        Some(o) => return Err(cx.err(what(&format!("unknown initial \"{o}\"")))),
    };
    let (ty, a) =
        one_type(v.real, v.integer, v.boolean, v.string, v.enumeration).ok_or_else(|| {
            cx.err(what(
                "no type element (Real, Integer, Boolean, String, Enumeration)",
            ))
        })?;
    let start = match &a.start {
        None => None,
        Some(s) => Some(match ty {
            VarType::Real => Value::Real(cx.f64(&a.start, &what("start"))?.unwrap_or(0.0)),
            VarType::Integer | VarType::Enumeration => {
                Value::Integer(cx.int(&a.start, &what("start"))?.unwrap_or(0))
            }
            VarType::Boolean => Value::Boolean(cx.bool(&a.start, &what("start"))?),
            VarType::String => Value::String(s.clone()),
        }),
    };
    let unit = a.unit.clone().or_else(|| {
        a.declared_type
            .as_ref()
            .and_then(|d| types.iter().find(|t| &t.name == d))
            .and_then(|t| t.unit.clone())
    });
    Ok(ScalarVariable {
        value_reference,
        description: v.description,
        causality,
        variability,
        initial,
        ty,
        declared_type: a.declared_type.clone(),
        start,
        unit,
        min: cx.f64(&a.min, &what("min"))?,
        max: cx.f64(&a.max, &what("max"))?,
        nominal: cx.f64(&a.nominal, &what("nominal"))?,
        derivative: cx.int(&a.derivative, &what("derivative"))?,
        name,
    })
}
