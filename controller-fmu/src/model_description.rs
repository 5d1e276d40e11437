//! Generates `modelDescription.xml` (FMI 2.0 or 3.0, Co-Simulation) from the
//! binary's fixed table ([`crate::variables::FixedTable::table`]), through the shared writer
//! [`rsddpg_fmi2::model_description`]; the law's start value is the only
//! thing an export changes (the GUID stays the binary's).
//!
//! A policy with a task's io gets [`io_model_description_xml`] instead,
//! from its [`IoTable`] (its own GUID; no units: the io's values are in the
//! plant's units, which the io does not name).
//!
//! ModelStructure states the sampling semantics truthfully: every output
//! depends directly on every input (direct feedthrough, `u = law(y)` for the
//! inputs set at the current communication point), and the outputs are
//! `initial="calculated"` from the inputs and parameters.

use rsddpg_fmi2::model_description::{ModelDescription, Unknown};
use rsddpg_fmi2::VariableInfo;

use crate::variables::{Causality, FixedTable, IoTable, Law, Variable};
use crate::Table;

pub use rsddpg_fmi2::model_description::esc;

/// The model name and modelIdentifier (the library inside the .fmu is
/// `binaries/linux64/RsddpgController.so`).
pub const MODEL_IDENTIFIER: &str = "RsddpgController";

/// DefaultExperiment (start, stop, step) \[s\] of the fixed table's FMU
/// (a task io's FMU states its task's).
pub const DEFAULT_EXPERIMENT: (f64, f64, f64) = (0.0, 10.0, 0.01);

/// The complete `modelDescription.xml` for an FMU whose `law` starts at `law`.
pub fn model_description_xml(law: Law) -> String {
    model_description_xml_for(law, 2)
}

/// [`model_description_xml`] for FMI `version` 2 or 3 (the same table; the
/// binary exports both ABIs).
pub fn model_description_xml_for(law: Law, version: u8) -> String {
    xml(
        &Table::table(law),
        Table::guid(),
        &Table::description(law),
        Table::units(),
        DEFAULT_EXPERIMENT,
        version,
    )
}

/// The complete `modelDescription.xml` for a policy with a task's io: the
/// table `t` generated from it, its GUID, and `experiment` (start, stop,
/// step \[s\]: the task's episode and step) as the DefaultExperiment, else
/// [`DEFAULT_EXPERIMENT`].
pub fn io_model_description_xml(t: &IoTable, experiment: Option<(f64, f64, f64)>) -> String {
    io_model_description_xml_for(t, experiment, 2)
}

/// [`io_model_description_xml`] for FMI `version` 2 or 3.
pub fn io_model_description_xml_for(
    t: &IoTable,
    experiment: Option<(f64, f64, f64)>,
    version: u8,
) -> String {
    let names = |r: std::ops::Range<u32>| -> String {
        let v = t.variables();
        let n: Vec<&str> = v[r.start as usize..r.end as usize]
            .iter()
            .map(|v| v.name.as_str())
            .collect();
        n.join(", ")
    };
    let mut description = format!(
        "rsddpg policy controller for a task: a sampled law ({}) = policy(inputs {}",
        names(t.outputs()),
        names(t.inputs())
    );
    if !t.setpoints().is_empty() {
        description.push_str(&format!("; setpoints {}", names(t.setpoints())));
    }
    description.push_str(
        ") with direct feedthrough, the learned policy in resources/policy.json; values in the plant's units",
    );
    xml(
        t.variables(),
        t.guid(),
        &description,
        &[],
        experiment.unwrap_or(DEFAULT_EXPERIMENT),
        version,
    )
}

/// The XML of a table: outputs depending on every input, initial unknowns
/// on every input and parameter.
fn xml(
    vars: &[Variable],
    guid: &str,
    description: &str,
    units: &[(&str, [i32; 4])],
    default_experiment: (f64, f64, f64),
    version: u8,
) -> String {
    let of = |c: Causality| -> Vec<usize> {
        vars.iter()
            .filter(|v| v.causality == c)
            .map(Variable::index)
            .collect()
    };
    let inputs = of(Causality::Input);
    let knowns: Vec<usize> = inputs
        .iter()
        .copied()
        .chain(of(Causality::Parameter))
        .collect();
    let unknowns = |dependencies: &[usize]| -> Vec<Unknown> {
        of(Causality::Output)
            .into_iter()
            .map(|index| Unknown {
                index,
                dependencies: dependencies.to_vec(),
            })
            .collect()
    };
    let md = ModelDescription {
        model_identifier: MODEL_IDENTIFIER,
        guid,
        description,
        generation_tool: concat!("rsddpg-controller-fmu ", env!("CARGO_PKG_VERSION")),
        units,
        default_experiment,
        variables: vars.iter().map(VariableInfo::scalar).collect(),
        outputs: unknowns(&inputs),
        initial_unknowns: unknowns(&knowns),
    };
    if version == 3 {
        md.to_xml3()
    } else {
        md.to_xml()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn well_formed_with_the_law_start_and_feedthrough() {
        for law in Law::all() {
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
            assert_eq!(law_start, Some(law.as_i32().to_string()));
            assert_eq!(unknowns.len(), 6);
            assert_eq!(unknowns[0], (Some("7".into()), Some("1 2 3 4 5 6".into())));
            assert!(xml.contains(Table::guid()));
        }
    }

    #[test]
    fn an_io_table_writes_its_names_guid_and_feedthrough() {
        let io = serde_json::from_str(
            r#"{"inputs": [{"name": "theta_meas", "plant": "theta_meas", "setpoint": 0, "wrap": true},
                           {"name": "omega_meas", "plant": "omega_meas"}],
                "setpoints": [{"name": "theta_ref", "start": 1.0}],
                "outputs": [{"name": "u", "range": [-1.0, 1.0]}]}"#,
        )
        .unwrap();
        let t = IoTable::new(&io);
        let xml = io_model_description_xml(&t, None);
        assert!(xml.contains(t.guid()));
        assert!(!xml.contains("UnitDefinitions") && !xml.contains("unit="));
        assert!(!xml.contains(r#"name="law""#));
        for want in [
            r#"name="theta_meas" valueReference="0""#,
            r#"name="omega_meas" valueReference="1""#,
            r#"name="u" valueReference="2""#,
            r#"name="theta_ref" valueReference="3""#,
            r#"causality="parameter" variability="tunable" initial="exact">"#,
            r#"<Real min="-1" max="1"/>"#,
            r#"<Real start="1"/>"#,
            r#"<Unknown index="3" dependencies="1 2"/>"#,
            r#"<Unknown index="3" dependencies="1 2 4"/>"#,
            "(u) = policy(inputs theta_meas, omega_meas; setpoints theta_ref)",
        ] {
            assert!(xml.contains(want), "{want}\n{xml}");
        }
    }
}
