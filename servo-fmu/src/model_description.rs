//! Generates `modelDescription.xml` (FMI 2.0, Co-Simulation) from the one
//! variable table [`crate::variables::VARIABLES`] through the shared writer
//! [`rsddpg_fmi2::model_description`]. What is the servo's: its name and
//! description, its units, its default experiment and its dependencies.

// A 2 s step-response episode sampled every 10 ms.
rsddpg_fmi2::plant_description!(
    crate::variables,
    "ServoMotor",
    (0.0, 2.0, 0.01),
    "DC motor position servo: voltage saturation, command dead zone, Coulomb friction with stiction, load torque; RK4 with a stick/slip switch per sub-step",
);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::variables::guid;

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
