//! Generates `modelDescription.xml` (FMI 2.0, Co-Simulation) from the
//! variable table [`crate::variables::table`]; the law's start value is the
//! only thing an export changes (the GUID stays the binary's).
//!
//! ModelStructure states the sampling semantics truthfully: every output
//! depends directly on every input (direct feedthrough, `u = law(y)` for the
//! inputs set at the current communication point), and the outputs are
//! `initial="calculated"` from the inputs and parameters.

use std::fmt::Write;

use crate::instance::LOG_CATEGORIES;
use crate::variables::{guid, table, Causality, Law, VarType, Variability, Variable, UNITS};

/// The model name and modelIdentifier (the library inside the .fmu is
/// `binaries/linux64/AttitudeController.so`).
pub const MODEL_IDENTIFIER: &str = "AttitudeController";

/// DefaultExperiment (start, stop, step) [s]: the plant's (SPEC §1).
pub const DEFAULT_EXPERIMENT: (f64, f64, f64) = (0.0, 10.0, 0.01);

/// XML attribute escaping.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn joined(idx: impl Iterator<Item = usize>) -> String {
    idx.map(|i| i.to_string()).collect::<Vec<_>>().join(" ")
}

/// The complete `modelDescription.xml` for an FMU whose `law` starts at `law`.
pub fn model_description_xml(law: Law) -> String {
    let vars = table(law);
    let mut x = String::with_capacity(12 * 1024);
    let w = &mut x;
    // `write!` into a String cannot fail.
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<fmiModelDescription
  fmiVersion="2.0"
  modelName="{MODEL_IDENTIFIER}"
  guid="{}"
  description="rsddpg attitude controller (law {}): a sampled law u = law(phi, theta, psi, p, q, r) with direct feedthrough; 0 a learned policy (resources/policy.json), 1 PD, 2 PX4-style cascade"
  generationTool="rsddpg-controller-fmu {}"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">"#,
        guid(),
        law.word(),
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        w,
        r#"  <CoSimulation
    modelIdentifier="{MODEL_IDENTIFIER}"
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
    let _ = writeln!(w, "  <UnitDefinitions>");
    for (name, exps) in UNITS {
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
    let _ = writeln!(w, "  <LogCategories>");
    for (name, d) in LOG_CATEGORIES {
        let _ = writeln!(
            w,
            r#"    <Category name="{name}" description="{}"/>"#,
            esc(d)
        );
    }
    let _ = writeln!(w, "  </LogCategories>");
    let (t0, t1, dt) = DEFAULT_EXPERIMENT;
    let _ = writeln!(
        w,
        r#"  <DefaultExperiment startTime="{t0}" stopTime="{t1}" stepSize="{dt}"/>"#
    );
    let _ = writeln!(w, "  <ModelVariables>");
    for v in &vars {
        let causality = match v.causality {
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Parameter => "parameter",
        };
        let variability = match v.variability {
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Continuous => "continuous",
        };
        let initial = match v.causality {
            Causality::Input => "",
            Causality::Output => r#" initial="calculated""#,
            Causality::Parameter => r#" initial="exact""#,
        };
        let mut t = String::new();
        if let Some(u) = v.unit {
            let _ = write!(t, r#" unit="{}""#, esc(u));
        }
        if let Some(m) = v.min {
            let _ = write!(t, r#" min="{m}""#);
        }
        if let Some(m) = v.max {
            let _ = write!(t, r#" max="{m}""#);
        }
        if let Some(s) = v.start {
            let _ = write!(t, r#" start="{s}""#);
        }
        let tag = match v.ty {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
        };
        let _ = writeln!(w, "    <!-- {} -->", v.index());
        let _ = writeln!(
            w,
            r#"    <ScalarVariable name="{}" valueReference="{}" description="{}" causality="{causality}" variability="{variability}"{initial}>"#,
            esc(v.name),
            v.vr,
            esc(&v.description)
        );
        let _ = writeln!(w, "      <{tag}{t}/>");
        let _ = writeln!(w, "    </ScalarVariable>");
    }
    let _ = writeln!(w, "  </ModelVariables>");
    let inputs = || {
        vars.iter()
            .filter(|v| v.causality == Causality::Input)
            .map(Variable::index)
    };
    let params = || {
        vars.iter()
            .filter(|v| v.causality == Causality::Parameter)
            .map(Variable::index)
    };
    let outputs: Vec<_> = vars
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .collect();
    let _ = writeln!(w, "  <ModelStructure>");
    let _ = writeln!(w, "    <Outputs>");
    for v in &outputs {
        let _ = writeln!(
            w,
            r#"      <Unknown index="{}" dependencies="{}"/>"#,
            v.index(),
            joined(inputs())
        );
    }
    let _ = writeln!(w, "    </Outputs>");
    let _ = writeln!(w, "    <InitialUnknowns>");
    for v in &outputs {
        let _ = writeln!(
            w,
            r#"      <Unknown index="{}" dependencies="{}"/>"#,
            v.index(),
            joined(inputs().chain(params()))
        );
    }
    let _ = writeln!(w, "    </InitialUnknowns>");
    let _ = writeln!(w, "  </ModelStructure>");
    let _ = writeln!(w, "</fmiModelDescription>");
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn well_formed_with_the_law_start_and_feedthrough() {
        for law in [Law::Policy, Law::Pd, Law::Cascade] {
            let xml = model_description_xml(law);
            let mut r = quick_xml::Reader::from_str(&xml);
            let mut law_start = None;
            let mut in_law = false;
            let mut unknowns = Vec::new();
            loop {
                match r.read_event().expect("well-formed") {
                    quick_xml::events::Event::Eof => break,
                    quick_xml::events::Event::Start(e) | quick_xml::events::Event::Empty(e) => {
                        let attr = |k: &str| {
                            e.try_get_attribute(k)
                                .unwrap()
                                .map(|a| a.unescape_value().unwrap().into_owned())
                        };
                        match e.name().as_ref() {
                            b"ScalarVariable" => in_law = attr("name").as_deref() == Some("law"),
                            b"Integer" if in_law => law_start = attr("start"),
                            b"Unknown" => unknowns.push((attr("index"), attr("dependencies"))),
                            _ => {}
                        }
                    }
                    _ => {}
                }
            }
            assert_eq!(law_start, Some((law as i32).to_string()));
            assert_eq!(unknowns.len(), 6);
            assert_eq!(unknowns[0], (Some("7".into()), Some("1 2 3 4 5 6".into())));
            assert!(xml.contains(guid()));
        }
    }
}
