//! Writes `modelDescription.xml` (FMI 2.0 with [`ModelDescription::to_xml`],
//! FMI 3.0 with [`ModelDescription::to_xml3`], Co-Simulation) from an FMU's
//! variable table: each FMU fills a [`ModelDescription`] from its table, so
//! the XML and the binary cannot disagree (same table, same GUID, which 3.0
//! calls the instantiation token).
//!
//! Element order follows the FMI 2.0 schema: CoSimulation, UnitDefinitions,
//! LogCategories, DefaultExperiment, ModelVariables, ModelStructure
//! (Outputs, InitialUnknowns; an empty UnitDefinitions or InitialUnknowns
//! is omitted, the schema rejects it). The CoSimulation capability flags are those of this
//! crate's implementation: variable step size, FMU state get/set and
//! serialisation; no input interpolation, output derivatives, directional
//! derivatives or asynchronous steps.

use std::fmt::Write;

use crate::instance::LOG_CATEGORIES;
use crate::variables::ScalarVariable;

/// XML attribute escaping.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// One `<Unknown>` of `<ModelStructure>`: 1-based `ScalarVariable` indices.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unknown {
    /// The unknown's 1-based `ScalarVariable` index.
    pub index: usize,
    /// The indices it depends on, written in this order.
    pub dependencies: Vec<usize>,
}

/// What an FMU's `modelDescription.xml` says.
#[derive(Debug, Clone)]
pub struct ModelDescription<'a> {
    /// `modelName` and `modelIdentifier`.
    pub model_identifier: &'a str,
    /// The GUID.
    pub guid: &'a str,
    /// The root element's `description`.
    pub description: &'a str,
    /// `generationTool`, e.g. `"rsddpg-fmu 0.1.0"`.
    pub generation_tool: &'a str,
    /// `<UnitDefinitions>`: (name, SI base-unit exponents of kg, m, s, rad);
    /// omitted when empty.
    pub units: &'a [(&'a str, [i32; 4])],
    /// `<DefaultExperiment>` (start, stop, step) \[s\].
    pub default_experiment: (f64, f64, f64),
    /// `<ModelVariables>`, in `ScalarVariable` order (index = position + 1).
    pub variables: Vec<ScalarVariable<'a>>,
    /// `<Outputs>`.
    pub outputs: Vec<Unknown>,
    /// `<InitialUnknowns>` (omitted when empty).
    pub initial_unknowns: Vec<Unknown>,
}

fn joined(idx: &[usize]) -> String {
    idx.iter()
        .map(|i| i.to_string())
        .collect::<Vec<_>>()
        .join(" ")
}

impl ModelDescription<'_> {
    /// What FMI 2.0 and 3.0 write alike, in the same place (after the
    /// interface element): `<UnitDefinitions>` (omitted when empty),
    /// `<LogCategories>`, `<DefaultExperiment>`.
    fn write_common(&self, w: &mut String) {
        if !self.units.is_empty() {
            let _ = writeln!(w, "  <UnitDefinitions>");
            for (name, exps) in self.units {
                let mut base = String::new();
                for (attr, e) in ["kg", "m", "s", "rad"].iter().zip(exps) {
                    if *e != 0 {
                        let _ = write!(base, r#" {attr}="{e}""#);
                    }
                }
                if base.is_empty() {
                    let _ = writeln!(w, r#"    <Unit name="{}"/>"#, esc(name));
                } else {
                    let _ = writeln!(w, r#"    <Unit name="{}">"#, esc(name));
                    let _ = writeln!(w, "      <BaseUnit{base}/>");
                    let _ = writeln!(w, "    </Unit>");
                }
            }
            let _ = writeln!(w, "  </UnitDefinitions>");
        }
        let _ = writeln!(w, "  <LogCategories>");
        for (name, description) in LOG_CATEGORIES {
            let _ = writeln!(
                w,
                r#"    <Category name="{name}" description="{}"/>"#,
                esc(description)
            );
        }
        let _ = writeln!(w, "  </LogCategories>");
        let (t0, t1, dt) = self.default_experiment;
        let _ = writeln!(
            w,
            r#"  <DefaultExperiment startTime="{t0}" stopTime="{t1}" stepSize="{dt}"/>"#
        );
    }

    /// The complete `modelDescription.xml` text.
    pub fn to_xml(&self) -> String {
        let mut x = String::with_capacity(16 * 1024);
        let w = &mut x;
        let id = self.model_identifier;
        // `write!` into a String cannot fail.
        let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
        let _ = writeln!(
            w,
            r#"<fmiModelDescription
  fmiVersion="2.0"
  modelName="{id}"
  guid="{}"
  description="{}"
  generationTool="{}"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">"#,
            esc(self.guid),
            esc(self.description),
            esc(self.generation_tool)
        );
        let _ = writeln!(
            w,
            r#"  <CoSimulation
    modelIdentifier="{id}"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false"/>"#
        );
        self.write_common(w);
        let _ = writeln!(w, "  <ModelVariables>");
        for (i, v) in self.variables.iter().enumerate() {
            let _ = writeln!(w, "    <!-- {} -->", i + 1);
            let mut attrs = format!(
                r#"name="{}" valueReference="{}" description="{}" causality="{}" variability="{}""#,
                esc(v.name),
                v.value_reference,
                esc(v.description),
                v.causality.as_str(),
                v.variability.as_str()
            );
            if let Some(initial) = v.initial {
                let _ = write!(attrs, r#" initial="{}""#, initial.as_str());
            }
            let mut tattrs = String::new();
            if let Some(u) = v.unit {
                let _ = write!(tattrs, r#" unit="{}""#, esc(u));
            }
            if let Some(min) = v.min {
                let _ = write!(tattrs, r#" min="{min}""#);
            }
            if let Some(max) = v.max {
                let _ = write!(tattrs, r#" max="{max}""#);
            }
            if let Some(start) = v.start {
                let _ = write!(tattrs, r#" start="{start}""#);
            }
            let _ = writeln!(w, "    <ScalarVariable {attrs}>");
            let _ = writeln!(w, "      <{}{tattrs}/>", v.ty.as_str());
            let _ = writeln!(w, "    </ScalarVariable>");
        }
        let _ = writeln!(w, "  </ModelVariables>");
        let _ = writeln!(w, "  <ModelStructure>");
        let _ = writeln!(w, "    <Outputs>");
        for u in &self.outputs {
            let _ = writeln!(
                w,
                r#"      <Unknown index="{}" dependencies="{}"/>"#,
                u.index,
                joined(&u.dependencies)
            );
        }
        let _ = writeln!(w, "    </Outputs>");
        if !self.initial_unknowns.is_empty() {
            let _ = writeln!(w, "    <InitialUnknowns>");
            for u in &self.initial_unknowns {
                let _ = writeln!(
                    w,
                    r#"      <Unknown index="{}" dependencies="{}"/>"#,
                    u.index,
                    joined(&u.dependencies)
                );
            }
            let _ = writeln!(w, "    </InitialUnknowns>");
        }
        let _ = writeln!(w, "  </ModelStructure>");
        let _ = writeln!(w, "</fmiModelDescription>");
        x
    }

    /// The FMI 3.0 `modelDescription.xml` of the same FMU (the binary's
    /// `fmi3*` functions, [`crate::export3`]): a `<Float64>` per Real and an
    /// `<Int32>` per Integer (a continuous Integer is `discrete`, as 3.0
    /// requires), the independent variable `time` first
    /// ([`crate::export3::TIME_VALUE_REFERENCE`]), `<ModelStructure>` by
    /// value reference.
    pub fn to_xml3(&self) -> String {
        use crate::export3::TIME_VALUE_REFERENCE;
        use crate::variables::{VarType, Variability};
        assert!(
            self.variables
                .iter()
                .all(|v| v.value_reference != TIME_VALUE_REFERENCE),
            "a table variable uses the value reference of time"
        );
        let mut x = String::with_capacity(16 * 1024);
        let w = &mut x;
        let id = self.model_identifier;
        let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
        let _ = writeln!(
            w,
            r#"<fmiModelDescription
  fmiVersion="3.0"
  modelName="{id}"
  instantiationToken="{}"
  description="{}"
  generationTool="{}"
  variableNamingConvention="flat">"#,
            esc(self.guid),
            esc(self.description),
            esc(self.generation_tool)
        );
        let _ = writeln!(
            w,
            r#"  <CoSimulation
    modelIdentifier="{id}"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUState="true"
    canSerializeFMUState="true"
    providesDirectionalDerivatives="false"
    providesAdjointDerivatives="false"
    hasEventMode="false"/>"#
        );
        self.write_common(w);
        let _ = writeln!(w, "  <ModelVariables>");
        let _ = writeln!(
            w,
            r#"    <Float64 name="time" valueReference="{TIME_VALUE_REFERENCE}" causality="independent" variability="continuous" description="Simulation time"/>"#
        );
        for v in &self.variables {
            let (element, variability) = match (v.ty, v.variability) {
                (VarType::Real, var) => ("Float64", var.as_str()),
                (VarType::Integer, Variability::Continuous) => ("Int32", "discrete"),
                (VarType::Integer, var) => ("Int32", var.as_str()),
            };
            let mut attrs = format!(
                r#"name="{}" valueReference="{}" description="{}" causality="{}" variability="{variability}""#,
                esc(v.name),
                v.value_reference,
                esc(v.description),
                v.causality.as_str(),
            );
            if let Some(initial) = v.initial {
                let _ = write!(attrs, r#" initial="{}""#, initial.as_str());
            }
            if let (Some(u), VarType::Real) = (v.unit, v.ty) {
                let _ = write!(attrs, r#" unit="{}""#, esc(u));
            }
            if let Some(min) = v.min {
                let _ = write!(attrs, r#" min="{min}""#);
            }
            if let Some(max) = v.max {
                let _ = write!(attrs, r#" max="{max}""#);
            }
            if let Some(start) = v.start {
                let _ = write!(attrs, r#" start="{start}""#);
            }
            let _ = writeln!(w, "    <{element} {attrs}/>");
        }
        let _ = writeln!(w, "  </ModelVariables>");
        let vr_of = |idx: &[usize]| {
            idx.iter()
                .map(|&i| self.variables[i - 1].value_reference.to_string())
                .collect::<Vec<_>>()
                .join(" ")
        };
        let _ = writeln!(w, "  <ModelStructure>");
        for u in &self.outputs {
            let _ = writeln!(
                w,
                r#"    <Output valueReference="{}" dependencies="{}"/>"#,
                self.variables[u.index - 1].value_reference,
                vr_of(&u.dependencies)
            );
        }
        for u in &self.initial_unknowns {
            let _ = writeln!(
                w,
                r#"    <InitialUnknown valueReference="{}" dependencies="{}"/>"#,
                self.variables[u.index - 1].value_reference,
                vr_of(&u.dependencies)
            );
        }
        let _ = writeln!(w, "  </ModelStructure>");
        let _ = writeln!(w, "</fmiModelDescription>");
        x
    }
}
