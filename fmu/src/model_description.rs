//! Generates `modelDescription.xml` (FMI 2.0, Co-Simulation) from the one
//! variable table [`crate::variables::VARIABLES`], through the shared writer
//! [`rsddpg_fmi2::model_description`]; `cargo xtask fmu` writes the result
//! into the `.fmu`, so the XML and the binary cannot disagree (same table,
//! same GUID). What is the plant's: its name and description, its default
//! experiment (SPEC §1: 10 s at 0.01 s) and, in its table, its units and
//! the dependencies of its outputs.

rsddpg_fmi2::plant_description!(
    crate::variables,
    "QuadrotorAttitude",
    (0.0, 10.0, 0.01),
    "Quadrotor attitude plant: rigid-body rotation (quaternion RK4), torque-limited actuator, built-in disturbances (rsddpg SPEC 1)",
);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::variables::{guid, VarType, VARIABLES};
    use quick_xml::events::Event;
    use std::collections::BTreeMap;

    /// (element name, attributes) in document order.
    fn elements(xml: &str) -> Vec<(String, BTreeMap<String, String>)> {
        let mut r = quick_xml::Reader::from_str(xml);
        let mut out = Vec::new();
        loop {
            match r.read_event().expect("well-formed XML") {
                Event::Start(e) | Event::Empty(e) => {
                    let name = String::from_utf8(e.name().as_ref().to_vec()).unwrap();
                    let attrs = e
                        .attributes()
                        .map(|a| {
                            let a = a.unwrap();
                            (
                                String::from_utf8(a.key.as_ref().to_vec()).unwrap(),
                                a.unescape_value().unwrap().into_owned(),
                            )
                        })
                        .collect();
                    out.push((name, attrs));
                }
                Event::Eof => break,
                _ => {}
            }
        }
        out
    }

    #[test]
    fn structure_agrees_with_the_table() {
        let xml = model_description_xml();
        let els = elements(&xml);
        let find = |n: &str| {
            els.iter()
                .find(|(e, _)| e == n)
                .map(|(_, a)| a.clone())
                .unwrap()
        };

        let root = find("fmiModelDescription");
        assert_eq!(root["fmiVersion"], "2.0");
        assert_eq!(root["guid"], guid());
        let cs = find("CoSimulation");
        for flag in [
            "canHandleVariableCommunicationStepSize",
            "canGetAndSetFMUstate",
            "canSerializeFMUstate",
            "canNotUseMemoryManagementFunctions",
        ] {
            assert_eq!(cs[flag], "true", "{flag}");
        }
        assert_eq!(cs["modelIdentifier"], MODEL_IDENTIFIER);
        let de = find("DefaultExperiment");
        assert_eq!(
            (
                de["startTime"].as_str(),
                de["stopTime"].as_str(),
                de["stepSize"].as_str()
            ),
            ("0", "10", "0.01")
        );

        // top-level order (schema)
        let order: Vec<_> = els
            .iter()
            .map(|(e, _)| e.as_str())
            .filter(|e| {
                [
                    "CoSimulation",
                    "UnitDefinitions",
                    "LogCategories",
                    "DefaultExperiment",
                    "ModelVariables",
                    "ModelStructure",
                ]
                .contains(e)
            })
            .collect();
        assert_eq!(
            order,
            [
                "CoSimulation",
                "UnitDefinitions",
                "LogCategories",
                "DefaultExperiment",
                "ModelVariables",
                "ModelStructure"
            ]
        );

        let units: Vec<_> = els
            .iter()
            .filter(|(e, _)| e == "Unit")
            .map(|(_, a)| a["name"].clone())
            .collect();
        let cats: Vec<_> = els
            .iter()
            .filter(|(e, _)| e == "Category")
            .map(|(_, a)| a["name"].clone())
            .collect();
        assert_eq!(
            cats,
            [
                "logEvents",
                "logStatusWarning",
                "logStatusError",
                "logCalls"
            ]
        );

        // ScalarVariables in table order; each type element's unit is defined
        let mut svs = Vec::new();
        let mut in_vars = false;
        for (i, (e, a)) in els.iter().enumerate() {
            if e == "ModelVariables" {
                in_vars = true;
            }
            if e == "ModelStructure" {
                in_vars = false;
            }
            if in_vars && e == "ScalarVariable" {
                let (te, ta) = &els[i + 1];
                svs.push((a.clone(), te.clone(), ta.clone()));
            }
        }
        assert_eq!(svs.len(), VARIABLES.len());
        for ((a, te, ta), v) in svs.iter().zip(VARIABLES.iter()) {
            assert_eq!(a["name"], v.name);
            assert_eq!(a["valueReference"], v.vr().to_string());
            assert_eq!(
                te,
                if v.ty == VarType::Real {
                    "Real"
                } else {
                    "Integer"
                }
            );
            if let Some(u) = ta.get("unit") {
                assert!(units.contains(u), "{} uses undefined unit {u}", v.name);
            }
            assert_eq!(
                ta.contains_key("start"),
                a.get("initial").map(String::as_str) != Some("calculated")
            );
            if a["causality"] == "parameter" {
                assert!(["fixed", "tunable"].contains(&a["variability"].as_str()));
                assert_eq!(a["initial"], "exact");
            }
            if a["causality"] == "input" {
                assert!(!a.contains_key("initial"));
            }
        }

        // ModelStructure: 1-based indices
        let mut section = "";
        let mut outputs = Vec::new();
        let mut initial = Vec::new();
        for (e, a) in &els {
            match e.as_str() {
                "Outputs" => section = "o",
                "InitialUnknowns" => section = "i",
                "Unknown" if section == "o" => outputs.push(a.clone()),
                "Unknown" if section == "i" => initial.push(a.clone()),
                _ => {}
            }
        }
        let idx = |a: &BTreeMap<String, String>| a["index"].parse::<usize>().unwrap();
        let out_idx: Vec<_> = outputs.iter().map(idx).collect();
        let expected: Vec<_> = svs
            .iter()
            .enumerate()
            .filter(|(_, (a, _, _))| a["causality"] == "output")
            .map(|(i, _)| i + 1)
            .collect();
        assert_eq!(out_idx, expected);
        assert_eq!(out_idx, (7..=15).chain(42..=47).collect::<Vec<_>>());
        let init_idx: Vec<_> = initial.iter().map(idx).collect();
        assert_eq!(init_idx, expected, "all outputs are initial=calculated");
        // phi depends on phi0, theta0, psi0 (indices 22..24); p on p0 (25)
        assert_eq!(initial[0]["dependencies"], "22 23 24");
        assert_eq!(initial[3]["dependencies"], "25");
        assert_eq!(outputs[0]["dependencies"], "");
        assert_eq!(outputs[6]["dependencies"], "1 4");
        // every dependency of an initial unknown is an input or an initial="exact" variable
        for u in &initial {
            for d in u["dependencies"].split_whitespace() {
                let (a, _, _) = &svs[d.parse::<usize>().unwrap() - 1];
                assert!(
                    a["causality"] == "input"
                        || a.get("initial").map(String::as_str) == Some("exact")
                );
            }
        }
    }

    #[test]
    fn the_fmi3_description_states_the_same_table() {
        let els = elements(&model_description_xml3());
        let root = &els[0].1;
        assert_eq!(root["fmiVersion"], "3.0");
        assert_eq!(root["instantiationToken"], guid());
        let vars: Vec<&BTreeMap<String, String>> = els
            .iter()
            .filter(|(e, _)| e == "Float64" || e == "Int32")
            .map(|(_, a)| a)
            .collect();
        // time first, then the table in order, the same value references.
        assert_eq!(vars[0]["causality"], "independent");
        assert_eq!(vars.len(), VARIABLES.len() + 1);
        for (v, a) in VARIABLES.iter().zip(&vars[1..]) {
            assert_eq!(a["name"], v.name);
            assert_eq!(a["valueReference"], v.vr().to_string());
        }
        let ints = els.iter().filter(|(e, _)| e == "Int32").count();
        let table_ints = VARIABLES
            .iter()
            .filter(|v| v.ty == VarType::Integer)
            .count();
        assert_eq!(ints, table_ints);
        // Integers are never continuous in 3.0.
        assert!(els
            .iter()
            .filter(|(e, _)| e == "Int32")
            .all(|(_, a)| a["variability"] != "continuous"));
        let outputs = els.iter().filter(|(e, _)| e == "Output").count();
        let table_outputs = VARIABLES
            .iter()
            .filter(|v| v.causality == rsddpg_fmi2::Causality::Output)
            .count();
        assert_eq!(outputs, table_outputs);
    }
}
