//! Raw → typed: every number, boolean and enumeration of the raw mirror is
//! checked and converted, so a bad value is reported with the variable's
//! name; FMI 2.0 defaults fill what the document omits.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::raw::*;
use super::*;
use crate::error::{Error, Result};

pub(super) struct Ctx<'a> {
    pub(super) path: &'a Path,
}

impl Ctx<'_> {
    pub(super) fn err(&self, message: String) -> Error {
        Error::MalformedXml {
            path: PathBuf::from(self.path),
            message,
        }
    }

    pub(super) fn required(&self, v: Option<String>, what: &str) -> Result<String> {
        v.ok_or_else(|| self.err(format!("missing required attribute {what}")))
    }

    pub(super) fn bool(&self, v: &Option<String>, what: &str) -> Result<bool> {
        match v.as_deref().map(str::trim) {
            None => Ok(false),
            Some("true") | Some("1") => Ok(true),
            Some("false") | Some("0") => Ok(false),
            Some(other) => Err(self.err(format!("{what}=\"{other}\" is not a boolean"))),
        }
    }

    pub(super) fn f64(&self, v: &Option<String>, what: &str) -> Result<Option<f64>> {
        v.as_deref()
            .map(|s| {
                s.trim()
                    .parse::<f64>()
                    .map_err(|_| self.err(format!("{what}=\"{s}\" is not a number")))
            })
            .transpose()
    }

    pub(super) fn int<T: std::str::FromStr>(
        &self,
        v: &Option<String>,
        what: &str,
    ) -> Result<Option<T>> {
        v.as_deref()
            .map(|s| {
                s.trim()
                    .parse::<T>()
                    .map_err(|_| self.err(format!("{what}=\"{s}\" is not a valid integer")))
            })
            .transpose()
    }

    /// A modelIdentifier is a C identifier (it names the binary and, in
    /// 2.0 with a prefix, the symbols).
    pub(super) fn check_identifier(&self, id: &str) -> Result<()> {
        if id.is_empty()
            || !id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            || id.starts_with(|c: char| c.is_ascii_digit())
        {
            return Err(self.err(format!("modelIdentifier \"{id}\" is not a C identifier")));
        }
        Ok(())
    }
}

pub(super) fn build(raw: RawModelDescription, path: &Path) -> Result<ModelDescription> {
    let cx = Ctx { path };
    let model_name = cx.required(raw.model_name, "modelName")?;
    let guid = cx.required(raw.guid, "guid")?;

    let cs = raw.co_simulation.ok_or_else(|| Error::NoCoSimulation {
        path: path.to_path_buf(),
    })?;
    let model_identifier = cx.required(cs.model_identifier, "CoSimulation modelIdentifier")?;
    cx.check_identifier(&model_identifier)?;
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

    let units = units(&cx, raw.unit_definitions)?;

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

    let default_experiment = default_experiment(&cx, raw.default_experiment)?;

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

/// UnitDefinitions (the same element in FMI 2.0 and 3.0).
pub(super) fn units(cx: &Ctx<'_>, defs: Option<RawUnitDefinitions>) -> Result<Vec<Unit>> {
    let mut units = Vec::new();
    for u in defs.map(|d| d.units).unwrap_or_default() {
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

    Ok(units)
}

/// DefaultExperiment (the same element in FMI 2.0 and 3.0).
pub(super) fn default_experiment(
    cx: &Ctx<'_>,
    d: Option<RawDefaultExperiment>,
) -> Result<Option<DefaultExperiment>> {
    Ok(match d {
        None => None,
        Some(d) => Some(DefaultExperiment {
            start_time: cx.f64(&d.start_time, "DefaultExperiment startTime")?,
            stop_time: cx.f64(&d.stop_time, "DefaultExperiment stopTime")?,
            tolerance: cx.f64(&d.tolerance, "DefaultExperiment tolerance")?,
            step_size: cx.f64(&d.step_size, "DefaultExperiment stepSize")?,
        }),
    })
}

/// `causality` (default local); `structuralParameter` only in FMI 3.0
/// (`fmi3`).
pub(super) fn causality(
    cx: &Ctx<'_>,
    v: Option<&str>,
    fmi3: bool,
    what: &dyn Fn(&str) -> String,
) -> Result<Causality> {
    Ok(match v {
        None | Some("local") => Causality::Local,
        Some("parameter") => Causality::Parameter,
        Some("calculatedParameter") => Causality::CalculatedParameter,
        Some("structuralParameter") if fmi3 => Causality::StructuralParameter,
        Some("input") => Causality::Input,
        Some("output") => Causality::Output,
        Some("independent") => Causality::Independent,
        Some(o) => return Err(cx.err(what(&format!("unknown causality \"{o}\"")))),
    })
}

/// `variability` (`default` when absent: continuous in 2.0; in 3.0
/// continuous for floats, discrete otherwise).
pub(super) fn variability(
    cx: &Ctx<'_>,
    v: Option<&str>,
    default: Variability,
    what: &dyn Fn(&str) -> String,
) -> Result<Variability> {
    Ok(match v {
        None => default,
        Some("continuous") => Variability::Continuous,
        Some("constant") => Variability::Constant,
        Some("fixed") => Variability::Fixed,
        Some("tunable") => Variability::Tunable,
        Some("discrete") => Variability::Discrete,
        Some(o) => return Err(cx.err(what(&format!("unknown variability \"{o}\"")))),
    })
}

/// `initial`, as declared.
pub(super) fn initial(
    cx: &Ctx<'_>,
    v: Option<&str>,
    what: &dyn Fn(&str) -> String,
) -> Result<Option<Initial>> {
    Ok(match v {
        None => None,
        Some("exact") => Some(Initial::Exact),
        Some("approx") => Some(Initial::Approx),
        Some("calculated") => Some(Initial::Calculated),
        Some(o) => return Err(cx.err(what(&format!("unknown initial \"{o}\"")))),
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
    let causality = causality(cx, v.causality.as_deref(), false, &what)?;
    let variability = variability(cx, v.variability.as_deref(), Variability::Continuous, &what)?;
    let initial = initial(cx, v.initial.as_deref(), &what)?;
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
        fmi3: None,
        name,
    })
}
