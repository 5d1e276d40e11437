//! The serde mirror of modelDescription.xml: every attribute a string
//! (checked later, in `build`), unknown elements ignored; and the pre-scan
//! that checks the root element and reads fmiVersion before serde runs.

use serde::Deserialize;

/// Checks that the root element is fmiModelDescription and returns its
/// fmiVersion attribute.
pub(super) fn prescan_root(xml: &str) -> std::result::Result<String, String> {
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

#[derive(Deserialize)]
pub(super) struct RawModelDescription {
    #[serde(rename = "@modelName")]
    pub(super) model_name: Option<String>,
    #[serde(rename = "@guid")]
    pub(super) guid: Option<String>,
    #[serde(rename = "@description")]
    pub(super) description: Option<String>,
    #[serde(rename = "@author")]
    pub(super) author: Option<String>,
    #[serde(rename = "@version")]
    pub(super) version: Option<String>,
    #[serde(rename = "@generationTool")]
    pub(super) generation_tool: Option<String>,
    #[serde(rename = "@generationDateAndTime")]
    pub(super) generation_date_and_time: Option<String>,
    #[serde(rename = "@variableNamingConvention")]
    pub(super) variable_naming_convention: Option<String>,
    #[serde(rename = "@numberOfEventIndicators")]
    pub(super) number_of_event_indicators: Option<String>,
    #[serde(rename = "ModelExchange")]
    pub(super) model_exchange: Option<RawIgnored>,
    #[serde(rename = "CoSimulation")]
    pub(super) co_simulation: Option<RawCoSimulation>,
    #[serde(rename = "UnitDefinitions")]
    pub(super) unit_definitions: Option<RawUnitDefinitions>,
    #[serde(rename = "TypeDefinitions")]
    pub(super) type_definitions: Option<RawTypeDefinitions>,
    #[serde(rename = "LogCategories")]
    pub(super) log_categories: Option<RawLogCategories>,
    #[serde(rename = "DefaultExperiment")]
    pub(super) default_experiment: Option<RawDefaultExperiment>,
    #[serde(rename = "ModelVariables")]
    pub(super) model_variables: Option<RawModelVariables>,
    #[serde(rename = "ModelStructure")]
    pub(super) model_structure: Option<RawModelStructure>,
}

#[derive(Deserialize)]
pub(super) struct RawIgnored {}

#[derive(Deserialize)]
pub(super) struct RawCoSimulation {
    #[serde(rename = "@modelIdentifier")]
    pub(super) model_identifier: Option<String>,
    #[serde(rename = "@needsExecutionTool")]
    pub(super) needs_execution_tool: Option<String>,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    pub(super) can_handle_variable_communication_step_size: Option<String>,
    #[serde(rename = "@canInterpolateInputs")]
    pub(super) can_interpolate_inputs: Option<String>,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    pub(super) max_output_derivative_order: Option<String>,
    #[serde(rename = "@canRunAsynchronuously")]
    pub(super) can_run_asynchronuously: Option<String>,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    pub(super) can_be_instantiated_only_once_per_process: Option<String>,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    pub(super) can_not_use_memory_management_functions: Option<String>,
    #[serde(rename = "@canGetAndSetFMUstate")]
    pub(super) can_get_and_set_fmu_state: Option<String>,
    #[serde(rename = "@canSerializeFMUstate")]
    pub(super) can_serialize_fmu_state: Option<String>,
    #[serde(rename = "@providesDirectionalDerivative")]
    pub(super) provides_directional_derivative: Option<String>,
}

#[derive(Deserialize)]
pub(super) struct RawUnitDefinitions {
    #[serde(rename = "Unit", default)]
    pub(super) units: Vec<RawUnit>,
}

#[derive(Deserialize)]
pub(super) struct RawUnit {
    #[serde(rename = "@name")]
    pub(super) name: Option<String>,
    #[serde(rename = "BaseUnit")]
    pub(super) base_unit: Option<RawBaseUnit>,
    #[serde(rename = "DisplayUnit", default)]
    pub(super) display_units: Vec<RawDisplayUnit>,
}

#[derive(Deserialize)]
pub(super) struct RawBaseUnit {
    #[serde(rename = "@kg")]
    pub(super) kg: Option<String>,
    #[serde(rename = "@m")]
    pub(super) m: Option<String>,
    #[serde(rename = "@s")]
    pub(super) s: Option<String>,
    #[serde(rename = "@A")]
    pub(super) a: Option<String>,
    #[serde(rename = "@K")]
    pub(super) k: Option<String>,
    #[serde(rename = "@mol")]
    pub(super) mol: Option<String>,
    #[serde(rename = "@cd")]
    pub(super) cd: Option<String>,
    #[serde(rename = "@rad")]
    pub(super) rad: Option<String>,
    #[serde(rename = "@factor")]
    pub(super) factor: Option<String>,
    #[serde(rename = "@offset")]
    pub(super) offset: Option<String>,
}

#[derive(Deserialize)]
pub(super) struct RawDisplayUnit {
    #[serde(rename = "@name")]
    pub(super) name: Option<String>,
    #[serde(rename = "@factor")]
    pub(super) factor: Option<String>,
    #[serde(rename = "@offset")]
    pub(super) offset: Option<String>,
}

#[derive(Deserialize)]
pub(super) struct RawTypeDefinitions {
    #[serde(rename = "SimpleType", default)]
    pub(super) types: Vec<RawSimpleType>,
}

#[derive(Deserialize)]
pub(super) struct RawSimpleType {
    #[serde(rename = "@name")]
    pub(super) name: Option<String>,
    #[serde(rename = "Real")]
    pub(super) real: Option<RawTypeAttrs>,
    #[serde(rename = "Integer")]
    pub(super) integer: Option<RawTypeAttrs>,
    #[serde(rename = "Boolean")]
    pub(super) boolean: Option<RawTypeAttrs>,
    #[serde(rename = "String")]
    pub(super) string: Option<RawTypeAttrs>,
    #[serde(rename = "Enumeration")]
    pub(super) enumeration: Option<RawTypeAttrs>,
}

#[derive(Deserialize)]
pub(super) struct RawLogCategories {
    #[serde(rename = "Category", default)]
    pub(super) categories: Vec<RawCategory>,
}

#[derive(Deserialize)]
pub(super) struct RawCategory {
    #[serde(rename = "@name")]
    pub(super) name: Option<String>,
    #[serde(rename = "@description")]
    pub(super) description: Option<String>,
}

#[derive(Deserialize)]
pub(super) struct RawDefaultExperiment {
    #[serde(rename = "@startTime")]
    pub(super) start_time: Option<String>,
    #[serde(rename = "@stopTime")]
    pub(super) stop_time: Option<String>,
    #[serde(rename = "@tolerance")]
    pub(super) tolerance: Option<String>,
    #[serde(rename = "@stepSize")]
    pub(super) step_size: Option<String>,
}

#[derive(Deserialize)]
pub(super) struct RawModelVariables {
    #[serde(rename = "ScalarVariable", default)]
    pub(super) variables: Vec<RawScalarVariable>,
}

#[derive(Deserialize)]
pub(super) struct RawScalarVariable {
    #[serde(rename = "@name")]
    pub(super) name: Option<String>,
    #[serde(rename = "@valueReference")]
    pub(super) value_reference: Option<String>,
    #[serde(rename = "@description")]
    pub(super) description: Option<String>,
    #[serde(rename = "@causality")]
    pub(super) causality: Option<String>,
    #[serde(rename = "@variability")]
    pub(super) variability: Option<String>,
    #[serde(rename = "@initial")]
    pub(super) initial: Option<String>,
    #[serde(rename = "Real")]
    pub(super) real: Option<RawTypeAttrs>,
    #[serde(rename = "Integer")]
    pub(super) integer: Option<RawTypeAttrs>,
    #[serde(rename = "Boolean")]
    pub(super) boolean: Option<RawTypeAttrs>,
    #[serde(rename = "String")]
    pub(super) string: Option<RawTypeAttrs>,
    #[serde(rename = "Enumeration")]
    pub(super) enumeration: Option<RawTypeAttrs>,
}

/// The attributes of a type element (the union over Real, Integer, ...).
#[derive(Deserialize)]
pub(super) struct RawTypeAttrs {
    #[serde(rename = "@declaredType")]
    pub(super) declared_type: Option<String>,
    #[serde(rename = "@start")]
    pub(super) start: Option<String>,
    #[serde(rename = "@unit")]
    pub(super) unit: Option<String>,
    #[serde(rename = "@min")]
    pub(super) min: Option<String>,
    #[serde(rename = "@max")]
    pub(super) max: Option<String>,
    #[serde(rename = "@nominal")]
    pub(super) nominal: Option<String>,
    #[serde(rename = "@derivative")]
    pub(super) derivative: Option<String>,
}

#[derive(Deserialize)]
pub(super) struct RawModelStructure {
    #[serde(rename = "Outputs")]
    pub(super) outputs: Option<RawUnknowns>,
    #[serde(rename = "Derivatives")]
    pub(super) derivatives: Option<RawUnknowns>,
    #[serde(rename = "InitialUnknowns")]
    pub(super) initial_unknowns: Option<RawUnknowns>,
}

#[derive(Deserialize)]
pub(super) struct RawUnknowns {
    #[serde(rename = "Unknown", default)]
    pub(super) unknowns: Vec<RawUnknown>,
}

#[derive(Deserialize)]
pub(super) struct RawUnknown {
    #[serde(rename = "@index")]
    pub(super) index: Option<String>,
    #[serde(rename = "@dependencies")]
    pub(super) dependencies: Option<String>,
    #[serde(rename = "@dependenciesKind")]
    pub(super) dependencies_kind: Option<String>,
}
