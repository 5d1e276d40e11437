//! Generates `modelDescription.xml` (FMI 2.0, Co-Simulation) from the one
//! variable table [`crate::variables::VARIABLES`] through the shared writer
//! [`rsddpg_fmi2::model_description`]. What is the servo's: its name and
//! description, its units, its default experiment and its dependencies.

use rsddpg_fmi2::table::{plant_model_description_xml, plant_model_description_xml3, PlantInfo};

use crate::variables::{guid, UNITS, VARIABLES};

/// The FMU's model name and modelIdentifier (the library inside the `.fmu`
/// is `binaries/linux64/ServoMotor.so`).
pub const MODEL_IDENTIFIER: &str = "ServoMotor";

/// DefaultExperiment (start, stop, step) \[s\]: a 2 s step-response episode
/// sampled every 10 ms.
pub const DEFAULT_EXPERIMENT: (f64, f64, f64) = (0.0, 2.0, 0.01);

/// What the servo says about itself besides its variables.
pub const INFO: PlantInfo<'static> = PlantInfo {
    model_identifier: MODEL_IDENTIFIER,
    description: "DC motor position servo: voltage saturation, command dead zone, Coulomb friction with stiction, load torque; RK4 with a stick/slip switch per sub-step",
    generation_tool: concat!("rsddpg-servo-fmu ", env!("CARGO_PKG_VERSION")),
    units: UNITS,
    default_experiment: DEFAULT_EXPERIMENT,
};

/// The complete `modelDescription.xml` text.
pub fn model_description_xml() -> String {
    plant_model_description_xml(&INFO, guid(), &VARIABLES)
}

/// The FMI 3.0 `modelDescription.xml` of the same binary (its `fmi3*`
/// functions).
pub fn model_description_xml3() -> String {
    plant_model_description_xml3(&INFO, guid(), &VARIABLES)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_and_initial_unknowns_are_the_table_outputs() {
        let xml = model_description_xml();
        assert!(xml.contains(&format!(r#"guid="{}""#, guid())));
        assert!(xml.contains(r#"modelIdentifier="ServoMotor""#));
        assert!(xml.contains(r#"<DefaultExperiment startTime="0" stopTime="2" stepSize="0.01"/>"#));
        // theta, omega, tau_motor, theta_meas, omega_meas: indices 3..=7
        for i in 3..=7 {
            assert!(xml.contains(&format!(r#"<Unknown index="{i}""#)), "{i}");
        }
        // tau_motor depends directly on u (index 1)
        assert!(xml.contains(r#"<Unknown index="5" dependencies="1"/>"#));
        assert!(xml.contains(r#"<Unit name="V"/>"#));
        let parsed = quick_xml::Reader::from_str(&xml);
        drop(parsed);
    }
}
