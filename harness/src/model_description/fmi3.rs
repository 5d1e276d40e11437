//! An FMI 3.0 modelDescription.xml into the same [`ModelDescription`] as
//! 2.0: the serde mirror of the 3.0 schema (one element per type, arrays
//! with `<Dimension>`, `<ModelStructure>` by value reference) and the
//! checked conversion.
//!
//! The importer addresses scalars. A 3.0 array has one value reference for
//! all its elements, so every scalar — a scalar variable, or one element
//! `x[i]` / `A[i,j]` (1-based, row-major) of an array — becomes one
//! [`ScalarVariable`] whose `value_reference` is its index in `variables`,
//! and whose [`Fmi3Scalar`] holds the FMU's value reference, exact type and
//! place in its array. Array sizes come from `<Dimension start>` or the
//! start of the structural parameter a `<Dimension valueReference>` names
//! (the importer does not enter Configuration Mode, so they stay fixed).
//!
//! An `<Alias>` is another name of the same scalars ([`ModelDescription::variable`]
//! finds it; it is not a variable of its own).
//!
//! Refused here, with one line each: no `<CoSimulation>` (Model Exchange or
//! Scheduled Execution only), and Clock variables.

use std::collections::HashMap;
use std::path::Path;

use serde::Deserialize;

use super::build::Ctx;
use super::raw::{RawCategory, RawDefaultExperiment, RawIgnored, RawUnitDefinitions};
use super::*;
use crate::error::{Error, Result};

#[derive(Deserialize)]
struct Raw3 {
    #[serde(rename = "@modelName")]
    model_name: Option<String>,
    #[serde(rename = "@instantiationToken")]
    instantiation_token: Option<String>,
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
    #[serde(rename = "ModelExchange")]
    model_exchange: Option<RawIgnored>,
    #[serde(rename = "ScheduledExecution")]
    scheduled_execution: Option<RawIgnored>,
    #[serde(rename = "CoSimulation")]
    co_simulation: Option<RawCoSimulation3>,
    #[serde(rename = "UnitDefinitions")]
    unit_definitions: Option<RawUnitDefinitions>,
    #[serde(rename = "TypeDefinitions")]
    type_definitions: Option<RawTypeDefinitions3>,
    #[serde(rename = "LogCategories")]
    log_categories: Option<RawLogCategories3>,
    #[serde(rename = "DefaultExperiment")]
    default_experiment: Option<RawDefaultExperiment>,
    #[serde(rename = "ModelVariables")]
    model_variables: Option<RawModelVariables3>,
    #[serde(rename = "ModelStructure")]
    model_structure: Option<RawModelStructure3>,
}

#[derive(Deserialize)]
struct RawLogCategories3 {
    #[serde(rename = "Category", default)]
    categories: Vec<RawCategory>,
}

#[derive(Deserialize)]
struct RawCoSimulation3 {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: Option<String>,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: Option<String>,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    can_handle_variable_communication_step_size: Option<String>,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    max_output_derivative_order: Option<String>,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    can_be_instantiated_only_once_per_process: Option<String>,
    #[serde(rename = "@canGetAndSetFMUState")]
    can_get_and_set_fmu_state: Option<String>,
    #[serde(rename = "@canSerializeFMUState")]
    can_serialize_fmu_state: Option<String>,
    #[serde(rename = "@providesDirectionalDerivatives")]
    provides_directional_derivatives: Option<String>,
}

#[derive(Deserialize)]
struct RawTypeDefinitions3 {
    #[serde(rename = "$value", default)]
    types: Vec<RawType3>,
}

/// A type definition: `<Float64Type name unit …/>` and the like (the
/// variants are the element names).
#[derive(Deserialize)]
#[allow(clippy::enum_variant_names)]
enum RawType3 {
    Float32Type(RawTypeDef3),
    Float64Type(RawTypeDef3),
    Int8Type(RawTypeDef3),
    UInt8Type(RawTypeDef3),
    Int16Type(RawTypeDef3),
    UInt16Type(RawTypeDef3),
    Int32Type(RawTypeDef3),
    UInt32Type(RawTypeDef3),
    Int64Type(RawTypeDef3),
    UInt64Type(RawTypeDef3),
    BooleanType(RawTypeDef3),
    StringType(RawTypeDef3),
    BinaryType(RawTypeDef3),
    EnumerationType(RawTypeDef3),
    ClockType(RawTypeDef3),
}

#[derive(Deserialize)]
struct RawTypeDef3 {
    #[serde(rename = "@name")]
    name: Option<String>,
    #[serde(rename = "@unit")]
    unit: Option<String>,
}

#[derive(Deserialize)]
struct RawModelVariables3 {
    #[serde(rename = "$value", default)]
    variables: Vec<RawVar3>,
}

/// A variable, by its type element.
#[derive(Deserialize)]
enum RawVar3 {
    Float32(RawVarAttrs3),
    Float64(RawVarAttrs3),
    Int8(RawVarAttrs3),
    UInt8(RawVarAttrs3),
    Int16(RawVarAttrs3),
    UInt16(RawVarAttrs3),
    Int32(RawVarAttrs3),
    UInt32(RawVarAttrs3),
    Int64(RawVarAttrs3),
    UInt64(RawVarAttrs3),
    Boolean(RawVarAttrs3),
    String(RawVarAttrs3),
    Binary(RawVarAttrs3),
    Enumeration(RawVarAttrs3),
    Clock(RawVarAttrs3),
}

#[derive(Deserialize)]
struct RawVarAttrs3 {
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
    #[serde(rename = "Dimension", default)]
    dimensions: Vec<RawDimension>,
    /// String and Binary start values (`<Start value=…/>`, one per element).
    #[serde(rename = "Start", default)]
    starts: Vec<RawStart>,
    /// Other names of the same variable.
    #[serde(rename = "Alias", default)]
    aliases: Vec<RawAlias>,
}

#[derive(Deserialize)]
struct RawAlias {
    #[serde(rename = "@name")]
    name: Option<String>,
}

#[derive(Deserialize)]
struct RawDimension {
    #[serde(rename = "@start")]
    start: Option<String>,
    #[serde(rename = "@valueReference")]
    value_reference: Option<String>,
}

#[derive(Deserialize)]
struct RawStart {
    #[serde(rename = "@value")]
    value: Option<String>,
}

#[derive(Deserialize)]
struct RawModelStructure3 {
    #[serde(rename = "$value", default)]
    unknowns: Vec<RawUnknown3>,
}

#[derive(Deserialize)]
enum RawUnknown3 {
    Output(RawUnknownAttrs3),
    ContinuousStateDerivative(RawUnknownAttrs3),
    ClockedState(RawUnknownAttrs3),
    InitialUnknown(RawUnknownAttrs3),
    EventIndicator(RawUnknownAttrs3),
}

#[derive(Deserialize)]
struct RawUnknownAttrs3 {
    #[serde(rename = "@valueReference")]
    value_reference: Option<String>,
    #[serde(rename = "@dependencies")]
    dependencies: Option<String>,
    #[serde(rename = "@dependenciesKind")]
    dependencies_kind: Option<String>,
}

impl RawVar3 {
    fn split(self) -> (Fmi3Type, RawVarAttrs3) {
        use Fmi3Type as T;
        match self {
            RawVar3::Float32(a) => (T::Float32, a),
            RawVar3::Float64(a) => (T::Float64, a),
            RawVar3::Int8(a) => (T::Int8, a),
            RawVar3::UInt8(a) => (T::UInt8, a),
            RawVar3::Int16(a) => (T::Int16, a),
            RawVar3::UInt16(a) => (T::UInt16, a),
            RawVar3::Int32(a) => (T::Int32, a),
            RawVar3::UInt32(a) => (T::UInt32, a),
            RawVar3::Int64(a) => (T::Int64, a),
            RawVar3::UInt64(a) => (T::UInt64, a),
            RawVar3::Boolean(a) => (T::Boolean, a),
            RawVar3::String(a) => (T::String, a),
            RawVar3::Binary(a) => (T::Binary, a),
            RawVar3::Enumeration(a) => (T::Enumeration, a),
            RawVar3::Clock(a) => (T::Clock, a),
        }
    }
}

impl RawType3 {
    fn def(self) -> (VarType, RawTypeDef3) {
        match self {
            RawType3::Float32Type(d) | RawType3::Float64Type(d) => (VarType::Real, d),
            RawType3::Int8Type(d)
            | RawType3::UInt8Type(d)
            | RawType3::Int16Type(d)
            | RawType3::UInt16Type(d)
            | RawType3::Int32Type(d)
            | RawType3::UInt32Type(d)
            | RawType3::Int64Type(d)
            | RawType3::UInt64Type(d) => (VarType::Integer, d),
            RawType3::BooleanType(d) => (VarType::Boolean, d),
            RawType3::StringType(d) | RawType3::BinaryType(d) | RawType3::ClockType(d) => {
                (VarType::String, d)
            }
            RawType3::EnumerationType(d) => (VarType::Enumeration, d),
        }
    }
}

/// Parses an FMI 3.0 model description (the root was checked by the caller).
pub(super) fn parse(xml: &str, path: &Path) -> Result<ModelDescription> {
    let raw: Raw3 = quick_xml::de::from_str(xml).map_err(|e| Error::MalformedXml {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    build(raw, path)
}

fn build(raw: Raw3, path: &Path) -> Result<ModelDescription> {
    let cx = Ctx { path };
    let model_name = cx.required(raw.model_name, "modelName")?;
    let guid = cx.required(raw.instantiation_token, "instantiationToken")?;
    let cs = match raw.co_simulation {
        Some(cs) => cs,
        None => {
            let offers = match (
                raw.model_exchange.is_some(),
                raw.scheduled_execution.is_some(),
            ) {
                (true, true) => "Model Exchange and Scheduled Execution",
                (true, false) => "Model Exchange",
                (false, true) => "Scheduled Execution",
                (false, false) => "no interface",
            };
            return Err(Error::Unsupported3 {
                path: path.to_path_buf(),
                what: format!(
                    "{model_name} has no Co-Simulation interface (it offers {offers}; the \
                     importer runs FMI 3.0 Co-Simulation only)"
                ),
            });
        }
    };
    let model_identifier = cx.required(cs.model_identifier, "CoSimulation modelIdentifier")?;
    cx.check_identifier(&model_identifier)?;
    let co_simulation = CoSimulation {
        model_identifier,
        needs_execution_tool: cx.bool(&cs.needs_execution_tool, "needsExecutionTool")?,
        can_handle_variable_communication_step_size: cx.bool(
            &cs.can_handle_variable_communication_step_size,
            "canHandleVariableCommunicationStepSize",
        )?,
        can_interpolate_inputs: false,
        max_output_derivative_order: cx
            .int(&cs.max_output_derivative_order, "maxOutputDerivativeOrder")?
            .unwrap_or(0),
        can_run_asynchronuously: false,
        can_be_instantiated_only_once_per_process: cx.bool(
            &cs.can_be_instantiated_only_once_per_process,
            "canBeInstantiatedOnlyOncePerProcess",
        )?,
        can_not_use_memory_management_functions: false,
        can_get_and_set_fmu_state: cx
            .bool(&cs.can_get_and_set_fmu_state, "canGetAndSetFMUState")?,
        can_serialize_fmu_state: cx.bool(&cs.can_serialize_fmu_state, "canSerializeFMUState")?,
        provides_directional_derivative: cx.bool(
            &cs.provides_directional_derivatives,
            "providesDirectionalDerivatives",
        )?,
    };
    let units = super::build::units(&cx, raw.unit_definitions)?;
    let mut type_definitions = Vec::new();
    for t in raw.type_definitions.map(|d| d.types).unwrap_or_default() {
        let (ty, d) = t.def();
        type_definitions.push(SimpleType {
            name: cx.required(d.name, "type definition name")?,
            ty,
            unit: d.unit,
        });
    }
    let log_categories = raw
        .log_categories
        .map(|c| c.categories)
        .unwrap_or_default()
        .into_iter()
        .map(|c| Ok((cx.required(c.name, "Category name")?, c.description)))
        .collect::<Result<Vec<_>>>()?;
    let default_experiment = super::build::default_experiment(&cx, raw.default_experiment)?;

    let raw_vars: Vec<(Fmi3Type, RawVarAttrs3)> = raw
        .model_variables
        .map(|m| m.variables)
        .unwrap_or_default()
        .into_iter()
        .map(RawVar3::split)
        .collect();
    // The structural parameters' starts, for <Dimension valueReference>.
    let mut sizes: HashMap<u32, usize> = HashMap::new();
    for (ty, a) in &raw_vars {
        if ty.is_integer() && a.dimensions.is_empty() {
            if let (Some(vr), Some(n)) = (
                a.value_reference
                    .as_deref()
                    .and_then(|s| s.trim().parse().ok()),
                a.start.as_deref().and_then(|s| s.trim().parse().ok()),
            ) {
                sizes.insert(vr, n);
            }
        }
    }

    let mut variables = Vec::new();
    let mut by_name = HashMap::new();
    // FMU value reference → the scalar indices of its elements.
    let mut by_vr: HashMap<u32, Vec<usize>> = HashMap::new();
    let mut derivative_of: Vec<(usize, u32)> = Vec::new();
    for (ty, a) in raw_vars {
        let name = cx.required(a.name.clone(), "variable name")?;
        let what = |s: &str| format!("variable \"{name}\": {s}");
        if ty == Fmi3Type::Clock {
            return Err(Error::Unsupported3 {
                path: path.to_path_buf(),
                what: format!(
                    "{model_name} declares the Clock \"{name}\" (clocks are not supported by \
                     the importer)"
                ),
            });
        }
        let vr: u32 = cx
            .int(&a.value_reference, &what("valueReference"))?
            .ok_or_else(|| cx.err(what("missing valueReference")))?;
        let causality = super::build::causality(&cx, a.causality.as_deref(), true, &what)?;
        let default = if ty.is_float() {
            Variability::Continuous
        } else {
            Variability::Discrete
        };
        let variability = super::build::variability(&cx, a.variability.as_deref(), default, &what)?;
        let initial = super::build::initial(&cx, a.initial.as_deref(), &what)?;
        let mut dims = Vec::new();
        for d in &a.dimensions {
            let n = match (&d.start, &d.value_reference) {
                (Some(_), _) => cx.int::<usize>(&d.start, &what("Dimension start"))?,
                (None, Some(_)) => {
                    let r: Option<u32> = cx.int(&d.value_reference, &what("Dimension"))?;
                    r.and_then(|r| sizes.get(&r).copied())
                }
                (None, None) => None,
            };
            dims.push(n.ok_or_else(|| {
                cx.err(what(
                    "a Dimension without a start or a structural parameter with one",
                ))
            })?);
        }
        let len: usize = dims.iter().product();
        // Start values, one per element (String and Binary: <Start> children).
        let starts: Vec<String> = if matches!(ty, Fmi3Type::String | Fmi3Type::Binary) {
            a.starts.iter().filter_map(|s| s.value.clone()).collect()
        } else {
            a.start
                .as_deref()
                .map(|s| s.split_whitespace().map(str::to_owned).collect())
                .unwrap_or_default()
        };
        let vtype = ty.category();
        let unit = a.unit.clone().or_else(|| {
            a.declared_type
                .as_ref()
                .and_then(|d| type_definitions.iter().find(|t| &t.name == d))
                .and_then(|t| t.unit.clone())
        });
        let start_of = |i: usize| -> Result<Option<Value>> {
            let s = match starts.len() {
                0 => return Ok(None),
                1 => &starts[0],
                _ => starts.get(i).ok_or_else(|| {
                    cx.err(what(&format!(
                        "{} start values for {len} elements",
                        starts.len()
                    )))
                })?,
            };
            let v = Some(s.clone());
            Ok(Some(match vtype {
                VarType::Real => Value::Real(cx.f64(&v, &what("start"))?.unwrap_or(0.0)),
                VarType::Integer | VarType::Enumeration => {
                    // Outside i32 (a 64-bit integer): no start value here.
                    match cx.int::<i64>(&v, &what("start"))?.map(i32::try_from) {
                        Some(Ok(i)) => Value::Integer(i),
                        _ => return Ok(None),
                    }
                }
                VarType::Boolean => Value::Boolean(cx.bool(&v, &what("start"))?),
                VarType::String => Value::String(s.clone()),
            }))
        };
        let derivative: Option<u32> = cx.int(&a.derivative, &what("derivative"))?;
        let scalars: Vec<(String, Option<(usize, usize)>)> = if dims.is_empty() {
            vec![(name.clone(), None)]
        } else {
            (0..len)
                .map(|i| (element_name(&name, &dims, i), Some((i, len))))
                .collect()
        };
        let aliases: Vec<String> = a.aliases.iter().filter_map(|x| x.name.clone()).collect();
        for (sname, element) in scalars {
            let index = variables.len();
            // An alias names the same scalar (`alias[i]` for an element).
            for alias in &aliases {
                let aname = match element {
                    None => alias.clone(),
                    Some((i, _)) => element_name(alias, &dims, i),
                };
                if by_name.insert(aname.clone(), index).is_some() {
                    return Err(cx.err(format!("variable name \"{aname}\" is not unique")));
                }
            }
            let i = element.map_or(0, |e| e.0);
            let sv = ScalarVariable {
                name: sname,
                value_reference: index as u32,
                description: a.description.clone(),
                causality,
                variability,
                initial,
                ty: vtype,
                declared_type: a.declared_type.clone(),
                start: start_of(i)?,
                unit: unit.clone(),
                min: cx.f64(&a.min, &what("min"))?,
                max: cx.f64(&a.max, &what("max"))?,
                nominal: cx.f64(&a.nominal, &what("nominal"))?,
                derivative: None,
                fmi3: Some(Fmi3Scalar {
                    ty,
                    value_reference: vr,
                    element,
                }),
            };
            if let Some(d) = derivative {
                derivative_of.push((index, d));
            }
            if by_name.insert(sv.name.clone(), index).is_some() {
                return Err(cx.err(format!("variable name \"{}\" is not unique", sv.name)));
            }
            by_vr.entry(vr).or_default().push(index);
            variables.push(sv);
        }
    }
    // derivative="vr": element k of the derivative is the derivative of
    // element k of the state.
    let mut seen: HashMap<u32, usize> = HashMap::new();
    for (index, state_vr) in derivative_of {
        let k = {
            let own = variables[index]
                .fmi3
                .as_ref()
                .map_or(0, |f| f.value_reference);
            let c = seen.entry(own).or_insert(0);
            *c += 1;
            *c - 1
        };
        let target = by_vr.get(&state_vr).and_then(|v| v.get(k)).ok_or_else(|| {
            cx.err(format!(
                "variable \"{}\": derivative=\"{state_vr}\" is no variable's value reference",
                variables[index].name
            ))
        })?;
        variables[index].derivative = Some(target + 1);
    }

    let mut model_structure = ModelStructure::default();
    for u in raw.model_structure.map(|m| m.unknowns).unwrap_or_default() {
        let (list, a) = match u {
            RawUnknown3::Output(a) => (Some(&mut model_structure.outputs), a),
            RawUnknown3::ContinuousStateDerivative(a) => {
                (Some(&mut model_structure.derivatives), a)
            }
            RawUnknown3::InitialUnknown(a) => (Some(&mut model_structure.initial_unknowns), a),
            RawUnknown3::ClockedState(a) | RawUnknown3::EventIndicator(a) => (None, a),
        };
        let Some(list) = list else { continue };
        let vr: u32 = cx
            .int(&a.value_reference, "ModelStructure valueReference")?
            .ok_or_else(|| cx.err("a ModelStructure entry without valueReference".into()))?;
        let indices = by_vr.get(&vr).ok_or_else(|| {
            cx.err(format!(
                "ModelStructure names valueReference {vr}, which no variable has"
            ))
        })?;
        let dependencies = match a.dependencies.as_deref() {
            None => None,
            Some(s) => {
                let mut deps = Vec::new();
                for d in s.split_whitespace() {
                    let r: u32 = d.parse().map_err(|_| {
                        cx.err(format!("ModelStructure {vr}: bad dependency \"{d}\""))
                    })?;
                    let of = by_vr.get(&r).ok_or_else(|| {
                        cx.err(format!(
                            "ModelStructure {vr}: dependency {r} is no variable's value reference"
                        ))
                    })?;
                    deps.extend(of.iter().map(|i| i + 1));
                }
                Some(deps)
            }
        };
        let dependencies_kind: Option<Vec<String>> = a
            .dependencies_kind
            .map(|s| s.split_whitespace().map(str::to_string).collect());
        for &i in indices {
            list.push(Unknown {
                index: i + 1,
                dependencies: dependencies.clone(),
                dependencies_kind: dependencies_kind.clone(),
            });
        }
    }

    Ok(ModelDescription {
        fmi_version: "3.0".into(),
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
        number_of_event_indicators: 0,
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

/// `name[i]` or `name[i,j,…]` (1-based) of flat element `k` (row-major).
fn element_name(name: &str, dims: &[usize], mut k: usize) -> String {
    let mut idx = vec![0; dims.len()];
    for (d, &n) in dims.iter().enumerate().rev() {
        idx[d] = k % n + 1;
        k /= n;
    }
    let idx: Vec<String> = idx.iter().map(usize::to_string).collect();
    format!("{name}[{}]", idx.join(","))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn element_names_are_one_based_row_major() {
        assert_eq!(element_name("x", &[3], 0), "x[1]");
        assert_eq!(element_name("x", &[3], 2), "x[3]");
        assert_eq!(element_name("A", &[2, 3], 0), "A[1,1]");
        assert_eq!(element_name("A", &[2, 3], 4), "A[2,2]");
        assert_eq!(element_name("A", &[2, 3], 5), "A[2,3]");
    }
}
